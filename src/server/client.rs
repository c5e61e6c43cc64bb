//! Clients of the relay for tests and `selftouch bench-relay`: room
//! creation and stats over HTTP/1 (hyper), publisher and viewer WebSockets
//! (tokio-tungstenite), and [`spawn_local`] to start a relay in-process.

use std::net::SocketAddr;
use std::sync::Arc;

use axum::serve::ListenerExt as _;
use axum::Router;
use http_body_util::{BodyExt as _, Empty};
use hyper::body::Bytes;
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::http::StatusCode;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

use super::{router, Relay, RelayConfig, RelayStats, RoomStats, RoomTicket};

/// A client WebSocket to the relay.
pub type Socket = WebSocketStream<MaybeTlsStream<TcpStream>>;

/// Starts `app` on `127.0.0.1:0` (TCP_NODELAY on every connection) in a
/// task of the current runtime; returns its address.
pub async fn spawn_local(app: Router) -> std::io::Result<SocketAddr> {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
    let addr = listener.local_addr()?;
    let listener = listener.tap_io(|tcp| {
        let _ = tcp.set_nodelay(true);
    });
    tokio::spawn(async move {
        let _ = axum::serve(listener, app).await;
    });
    Ok(addr)
}

/// Starts a relay with `config` on loopback; returns it and its address.
pub async fn spawn_relay(config: RelayConfig) -> std::io::Result<(Arc<Relay>, SocketAddr)> {
    let relay = Relay::new(config);
    let addr = spawn_local(router(relay.clone())).await?;
    Ok((relay, addr))
}

/// An HTTP/1 request with an empty body; returns status and body text.
pub async fn http(addr: SocketAddr, method: &str, path: &str) -> Result<(u16, String), String> {
    let tcp = TcpStream::connect(addr)
        .await
        .map_err(|e| format!("connect {addr}: {e}"))?;
    let io = hyper_util::rt::TokioIo::new(tcp);
    let (mut sender, conn) = hyper::client::conn::http1::handshake(io)
        .await
        .map_err(|e| format!("HTTP handshake: {e}"))?;
    tokio::spawn(conn);
    let req = hyper::Request::builder()
        .method(method)
        .uri(path)
        .header("host", addr.to_string())
        .body(Empty::<Bytes>::new())
        .map_err(|e| e.to_string())?;
    let res = sender
        .send_request(req)
        .await
        .map_err(|e| format!("{method} {path}: {e}"))?;
    let status = res.status().as_u16();
    let body = res
        .into_body()
        .collect()
        .await
        .map_err(|e| format!("{method} {path} body: {e}"))?
        .to_bytes();
    Ok((status, String::from_utf8_lossy(&body).into_owned()))
}

/// `POST /api/rooms`.
pub async fn create_room(addr: SocketAddr) -> Result<RoomTicket, String> {
    let (status, body) = http(addr, "POST", "/api/rooms").await?;
    if status != 201 {
        return Err(format!("POST /api/rooms: {status} {body}"));
    }
    serde_json::from_str(&body).map_err(|e| format!("ticket: {e}: {body}"))
}

/// `GET /api/rooms/{room}/stats`.
pub async fn room_stats(addr: SocketAddr, room: &str) -> Result<RoomStats, String> {
    let (status, body) = http(addr, "GET", &format!("/api/rooms/{room}/stats")).await?;
    if status != 200 {
        return Err(format!("stats: {status} {body}"));
    }
    serde_json::from_str(&body).map_err(|e| format!("stats: {e}: {body}"))
}

/// `GET /api/stats`.
pub async fn relay_stats(addr: SocketAddr) -> Result<RelayStats, String> {
    let (status, body) = http(addr, "GET", "/api/stats").await?;
    if status != 200 {
        return Err(format!("stats: {status} {body}"));
    }
    serde_json::from_str(&body).map_err(|e| format!("stats: {e}: {body}"))
}

/// Why a WebSocket connection failed: the HTTP status when the relay
/// refused the upgrade.
#[derive(Debug)]
pub struct ConnectError {
    /// The refusal's status (403, 404, 409…), `None` for other failures.
    pub status: Option<u16>,
    /// What happened.
    pub message: String,
}

async fn connect(addr: SocketAddr, path: &str) -> Result<Socket, ConnectError> {
    let url = format!("ws://{addr}{path}");
    match tokio_tungstenite::connect_async_with_config(url.as_str(), None, true).await {
        Ok((ws, _)) => Ok(ws),
        Err(tokio_tungstenite::tungstenite::Error::Http(res)) => {
            let status: StatusCode = res.status();
            Err(ConnectError {
                status: Some(status.as_u16()),
                message: format!("{path}: refused with {status}"),
            })
        }
        Err(e) => Err(ConnectError {
            status: None,
            message: format!("{path}: {e}"),
        }),
    }
}

/// Opens the publisher WebSocket of `room` with `token`.
pub async fn publisher(addr: SocketAddr, room: &str, token: &str) -> Result<Socket, ConnectError> {
    connect(addr, &format!("/ws/rooms/{room}/publish?token={token}")).await
}

/// Opens a viewer WebSocket of `room`.
pub async fn viewer(addr: SocketAddr, room: &str) -> Result<Socket, ConnectError> {
    connect(addr, &format!("/ws/rooms/{room}/view")).await
}

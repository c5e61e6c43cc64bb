//! `selftouch serve --vmc-port P [--vmc-send ADDR]`: VMC in and out beside
//! the static server (kept in this file so `cmd_serve.rs` only gains a few
//! lines).
//!
//! - `--vmc-port P` receives VMC on UDP `P` (`--vmc-bind` address, default
//!   `0.0.0.0`: VMC senders usually run on another machine of the LAN) and
//!   poses each frame on the generated `performer` skeleton (joint `i` is
//!   `HumanBone::ALL[i]`, identity rest rotations, T-pose facing +Z).
//! - `GET /vmc/ws` (WebSocket, server → page only) streams those frames to
//!   the page in the remote view's wire format ([`selftouch::remote`], one
//!   format for both): first a hello (subject 3: the performer skeleton and
//!   its calibration, with the stream epoch in Unix milliseconds), then one
//!   performer frame (kind 2, `30 + 6·N` bytes) per VMC frame, stamped with
//!   the time the server *received* it, so the page's
//!   `latency = arrival − (epoch + time)` is UDP receipt → page. The page
//!   feeds them to the same path as a remote performer
//!   (`Session::remote_receive`). Each client reads from a bounded
//!   broadcast queue ([`CLIENT_QUEUE`] frames): the UDP loop never waits for
//!   a client; a client that falls that far behind, that does not answer
//!   a ping (sent every [`PING_EVERY`]) within [`PONG_TIMEOUT`], whose send
//!   does not complete in [`SEND_TIMEOUT`], or that sends data on this
//!   receive-only socket is dropped (counted in `ws.dropped`, the reason in
//!   `ws.last_drop`). At most [`MAX_CLIENTS`] at once.
//! - `GET /vmc/latest` returns the latest performer frame as JSON (below),
//!   for tools that poll.
//! - `--vmc-send HOST:PORT` enables `POST /vmc/pose`: a JSON body
//!   `{"time_s": 1.5, "hips_position_m": [x, y, z], "rotations": {"leftUpperArm": [x, y, z, w], …}}`
//!   (normalised local rotations per VRM 1.0 bone name, right-handed,
//!   identity = canonical T-pose; the hips position in metres above the
//!   floor) is sent as VMC bundles to that address (the page posts its
//!   retargeted avatar there, `www/vmc.js`).
//!
//! `GET /vmc/latest` body: `{"enabled", "port", "send": "HOST:PORT" | null,
//! "stats": {…}, "ws": {"clients", "connected", "dropped", "frames",
//! "last_drop", "last_sequence"}, "warnings": [last 16], "last_error",
//! "sender", "frame": null | {"sequence", "time_s", "tracking": {"hands",
//! "fingers", "feet", "head"}, "bones": {vrmName: {"rotation": [x,y,z,w],
//! "position_m": [x,y,z]}}, "pose": {"local_rotations": [[x,y,z,w]…],
//! "root_translation": [x,y,z]}}}`.

use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use axum::body::Bytes;
use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::{json, Value};
use tokio::sync::broadcast;

use selftouch::generate::morphology::Morphology;
use selftouch::generate::skeleton::BodyLayout;
use selftouch::remote::stream::Sender;
use selftouch::remote::{Hello, PerformerDescription};
use selftouch::skeleton::rest::CanonicalPose;
use selftouch::skeleton::{map_humanoid, HumanBone, Pose, Skeleton, HUMAN_BONE_COUNT};
use selftouch::solve::PerformerFrame;
use selftouch::vmc::udp::{VmcReceiver, VmcSender};
use selftouch::vmc::{VmcFrame, VmcPerformer, VmcPoseEncoder, VmcStats};

use crate::args::Args;

/// Options `serve` takes for VMC.
pub const OPTIONS: [&str; 3] = ["vmc-port", "vmc-bind", "vmc-send"];

/// Frames a WebSocket client may be behind before it is dropped.
pub const CLIENT_QUEUE: usize = 64;
/// Longest a send to one client may take before it is dropped.
pub const SEND_TIMEOUT: Duration = Duration::from_secs(2);
/// Most `/vmc/ws` clients at once (more get 503).
pub const MAX_CLIENTS: u64 = 32;
/// How often a client is pinged.
pub const PING_EVERY: Duration = Duration::from_secs(1);
/// A client that has not answered a ping for this long is not reading
/// (browsers answer pings in their network stack, whatever the page does):
/// it is dropped. This finds a stuck reader long before the kernel's
/// socket buffers (megabytes on loopback) would make a send stall.
pub const PONG_TIMEOUT: Duration = Duration::from_secs(3);

/// Parsed VMC options.
#[derive(Clone, Debug, Default)]
pub struct VmcOptions {
    port: Option<u16>,
    bind: Option<IpAddr>,
    send: Option<SocketAddr>,
}

impl VmcOptions {
    /// Reads `--vmc-port`, `--vmc-bind`, `--vmc-send`.
    pub fn parse(args: &Args) -> Result<Self, String> {
        let port = args
            .value(&["vmc-port"])
            .map(|p| {
                p.parse::<u16>()
                    .map_err(|_| format!("--vmc-port '{p}' is not a port number (0–65535)"))
            })
            .transpose()?;
        let bind = args
            .value(&["vmc-bind"])
            .map(|b| {
                b.parse::<IpAddr>()
                    .map_err(|_| format!("--vmc-bind '{b}' is not an IP address"))
            })
            .transpose()?;
        let send = args
            .value(&["vmc-send"])
            .map(|a| {
                use std::net::ToSocketAddrs;
                a.to_socket_addrs()
                    .ok()
                    .and_then(|mut it| it.next())
                    .ok_or_else(|| format!("--vmc-send '{a}' is not HOST:PORT"))
            })
            .transpose()?;
        if bind.is_some() && port.is_none() {
            return Err("--vmc-bind needs --vmc-port".into());
        }
        Ok(Self { port, bind, send })
    }
}

#[derive(Default)]
struct Live {
    port: Option<u16>,
    frame: Option<Value>,
    stats: VmcStats,
    warnings: Vec<String>,
    last_error: Option<String>,
    sender: Option<String>,
}

struct Out {
    sender: VmcSender,
    encoder: VmcPoseEncoder,
    canonical: CanonicalPose,
}

/// The page stream: the hello every client gets first, the broadcast of
/// performer frames, and its counters.
struct Stream {
    hello: Bytes,
    tx: broadcast::Sender<Bytes>,
    /// Clients connected now.
    connected: AtomicU64,
    /// Clients accepted since start.
    clients: AtomicU64,
    /// Clients dropped (slow, stuck or hostile).
    dropped: AtomicU64,
    /// Frames broadcast.
    frames: AtomicU64,
    /// Wire sequence number of the last frame broadcast.
    last_sequence: AtomicU64,
    last_drop: Mutex<Option<String>>,
}

#[derive(Clone)]
struct VmcState {
    live: Arc<Mutex<Live>>,
    out: Option<Arc<tokio::sync::Mutex<Out>>>,
    stream: Option<Arc<Stream>>,
    send_to: Option<SocketAddr>,
}

fn frame_json(vmc: &VmcFrame, pf: &PerformerFrame) -> Value {
    let bones: serde_json::Map<String, Value> = HumanBone::ALL
        .iter()
        .filter_map(|b| {
            vmc.bones[b.index()].map(|p| {
                (
                    b.name().to_string(),
                    json!({"rotation": p.rotation.to_array(), "position_m": p.position_m.to_array()}),
                )
            })
        })
        .collect();
    let t = pf.tracking;
    json!({
        "sequence": vmc.sequence,
        "time_s": pf.time_s,
        "tracking": {"hands": t.hands, "fingers": t.fingers, "feet": t.feet, "head": t.head},
        "bones": bones,
        "pose": {
            "local_rotations": pf.pose.local_rotations.iter().map(|q| q.to_array()).collect::<Vec<_>>(),
            "root_translation": pf.pose.root_translation.to_array(),
        },
    })
}

/// The hello of the page stream: the performer skeleton and the
/// calibration of its body (the generated performer's, as the page builds
/// for a take on this skeleton), epoch `epoch_unix_ms`.
fn performer_hello(
    skeleton: &Skeleton,
    hints: &[(HumanBone, usize)],
    sender: &mut Sender,
    epoch_unix_ms: f64,
) -> Result<Bytes, String> {
    // The performer body every driver builds for this skeleton.
    let calibration = selftouch::build::performer(skeleton, hints, None, &Default::default())
        .map_err(|e| e.to_string())?
        .calibration;
    let hello = Hello::performer_description(&PerformerDescription {
        skeleton: skeleton.clone(),
        calibration,
        epoch_unix_ms: Some(epoch_unix_ms),
    });
    Ok(Bytes::copy_from_slice(
        sender.hello(&hello).map_err(|e| e.to_string())?,
    ))
}

/// The `/vmc/*` routes, starting the UDP receiver task when `--vmc-port`
/// was given. Errors name the address that could not be bound.
pub async fn router(opts: VmcOptions) -> Result<Router, String> {
    let layout = BodyLayout::new(&Morphology::preset("performer").ok_or("no performer preset")?);
    let (skeleton, hints) = layout.skeleton();
    let map = map_humanoid(&skeleton, &hints, None).map_err(|e| e.to_string())?;
    let live = Arc::new(Mutex::new(Live::default()));
    let mut stream = None;
    if let Some(port) = opts.port {
        let ip = opts.bind.unwrap_or(IpAddr::from([0, 0, 0, 0]));
        let mut rx = VmcReceiver::bind(SocketAddr::new(ip, port))
            .await
            .map_err(|e| e.to_string())?;
        let local = rx.local_addr().map_err(|e| e.to_string())?;
        println!(
            "selftouch serve: VMC in on udp://{local} (page stream at /vmc/ws, latest frame at /vmc/latest)"
        );
        live.lock().map_err(|_| "lock")?.port = Some(local.port());
        let mut perf = VmcPerformer::new(skeleton.clone(), &map).map_err(|e| e.to_string())?;
        // Stream clock: milliseconds since `t0`; its Unix epoch for the hello.
        let t0 = Instant::now();
        let unix0_ms = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64() * 1000.0);
        let mut wire = Sender::new();
        wire.start(0.0);
        let hello = performer_hello(&skeleton, &hints, &mut wire, unix0_ms)?;
        let (tx, _) = broadcast::channel(CLIENT_QUEUE);
        let st = Arc::new(Stream {
            hello,
            tx,
            connected: AtomicU64::new(0),
            clients: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            frames: AtomicU64::new(0),
            last_sequence: AtomicU64::new(0),
            last_drop: Mutex::new(None),
        });
        stream = Some(st.clone());
        let live2 = live.clone();
        let mut pf = PerformerFrame::tracked(Pose::rest(&skeleton), 0.0);
        tokio::spawn(async move {
            loop {
                let r = rx.recv_frame().await;
                let now_ms = t0.elapsed().as_secs_f64() * 1000.0;
                let json = match &r {
                    Ok(f) => {
                        perf.frame_into(f, now_ms / 1000.0, &mut pf);
                        // Never waits: a full queue makes the slowest client lag.
                        match wire.frame(&pf.pose, pf.tracking, now_ms) {
                            Ok(bytes) => {
                                let seq = u16::from_le_bytes([bytes[4], bytes[5]]);
                                let _ = st.tx.send(Bytes::copy_from_slice(bytes));
                                st.frames.fetch_add(1, Ordering::Relaxed);
                                st.last_sequence.store(seq as u64, Ordering::Relaxed);
                            }
                            Err(e) => {
                                if let Ok(mut l) = live2.lock() {
                                    l.last_error = Some(format!("VMC frame {}: {e}", f.sequence));
                                }
                            }
                        }
                        Some(frame_json(f, &pf))
                    }
                    Err(_) => None,
                };
                let Ok(mut l) = live2.lock() else { return };
                match (r, json) {
                    (Ok(_), Some(j)) => l.frame = Some(j),
                    (Err(e), _) => l.last_error = Some(e.to_string()),
                    _ => {}
                }
                l.stats = rx.stats();
                for w in rx.take_warnings() {
                    if l.warnings.len() >= 16 {
                        l.warnings.remove(0);
                    }
                    l.warnings.push(w.to_string());
                }
                if let Some(e) = rx.last_error() {
                    l.last_error = Some(e.to_string());
                }
                l.sender = rx.last_sender().map(|s| s.to_string());
            }
        });
    }
    let out = match opts.send {
        Some(addr) => {
            let sender = VmcSender::new(addr).await.map_err(|e| e.to_string())?;
            println!("selftouch serve: VMC out to udp://{addr} (POST /vmc/pose)");
            let encoder = VmcPoseEncoder::new(&skeleton, &map).map_err(|e| e.to_string())?;
            Some(Arc::new(tokio::sync::Mutex::new(Out {
                sender,
                encoder,
                canonical: CanonicalPose::t_pose(1.0),
            })))
        }
        None => None,
    };
    let state = VmcState {
        live,
        out,
        stream,
        send_to: opts.send,
    };
    Ok(Router::new()
        .route("/vmc/latest", get(latest))
        .route("/vmc/ws", get(ws))
        .route("/vmc/pose", post(send_pose))
        .with_state(state))
}

async fn ws(State(s): State<VmcState>, upgrade: WebSocketUpgrade) -> Response {
    let Some(st) = s.stream else {
        return (
            StatusCode::NOT_FOUND,
            "VMC is off: start serve with --vmc-port P",
        )
            .into_response();
    };
    if st.connected.load(Ordering::Relaxed) >= MAX_CLIENTS {
        return (
            StatusCode::SERVICE_UNAVAILABLE,
            format!("{MAX_CLIENTS} VMC page clients already"),
        )
            .into_response();
    }
    // Clients send nothing but control frames: a small limit.
    upgrade
        .max_message_size(4096)
        .on_upgrade(move |socket| client(socket, st))
}

/// Drops a client: counts it, keeps the reason, tries to say it (bounded).
async fn drop_client(socket: &mut WebSocket, st: &Stream, id: u64, code: u16, reason: String) {
    let reason = format!("client {id}: {reason}");
    st.dropped.fetch_add(1, Ordering::Relaxed);
    eprintln!("selftouch serve: VMC page client dropped: {reason}");
    if let Ok(mut d) = st.last_drop.lock() {
        *d = Some(reason.clone());
    }
    let close = Message::Close(Some(CloseFrame {
        code,
        reason: reason.chars().take(100).collect::<String>().into(),
    }));
    let _ = tokio::time::timeout(Duration::from_millis(200), socket.send(close)).await;
}

async fn client(mut socket: WebSocket, st: Arc<Stream>) {
    st.connected.fetch_add(1, Ordering::Relaxed);
    // Clients are numbered from 1 in the order they connected.
    let id = st.clients.fetch_add(1, Ordering::Relaxed) + 1;
    let mut rx = st.tx.subscribe();
    let hello = tokio::time::timeout(SEND_TIMEOUT, socket.send(Message::Binary(st.hello.clone())));
    let mut ping = tokio::time::interval(PING_EVERY);
    ping.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    // When the unanswered ping was sent.
    let mut waiting_since: Option<Instant> = None;
    if matches!(hello.await, Ok(Ok(()))) {
        loop {
            tokio::select! {
                _ = ping.tick() => match waiting_since {
                    Some(t) if t.elapsed() >= PONG_TIMEOUT => {
                        let r = format!("no pong in {} s: not reading", PONG_TIMEOUT.as_secs());
                        drop_client(&mut socket, &st, id, 1008, r).await;
                        break;
                    }
                    Some(_) => {}
                    None => {
                        let sent = tokio::time::timeout(SEND_TIMEOUT, socket.send(Message::Ping(Bytes::from_static(b"vmc")))).await;
                        if !matches!(sent, Ok(Ok(()))) {
                            break;
                        }
                        waiting_since = Some(Instant::now());
                    }
                },
                m = rx.recv() => match m {
                    Ok(b) => match tokio::time::timeout(SEND_TIMEOUT, socket.send(Message::Binary(b))).await {
                        Ok(Ok(())) => {}
                        Ok(Err(_)) => break,
                        Err(_) => {
                            let r = format!("send stalled over {} s", SEND_TIMEOUT.as_secs_f32());
                            drop_client(&mut socket, &st, id, 1008, r).await;
                            break;
                        }
                    },
                    Err(broadcast::error::RecvError::Lagged(n)) => {
                        let r = format!("slow client: {n} frames behind (queue {CLIENT_QUEUE})");
                        drop_client(&mut socket, &st, id, 1008, r).await;
                        break;
                    }
                    Err(broadcast::error::RecvError::Closed) => break,
                },
                m = socket.recv() => match m {
                    None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                    Some(Ok(Message::Pong(_))) => waiting_since = None,
                    Some(Ok(Message::Ping(_))) => {}
                    Some(Ok(_)) => {
                        let r = "sent data on the receive-only /vmc/ws".to_string();
                        drop_client(&mut socket, &st, id, 1008, r).await;
                        break;
                    }
                },
            }
        }
    }
    st.connected.fetch_sub(1, Ordering::Relaxed);
}

fn ws_json(st: &Option<Arc<Stream>>) -> Value {
    match st {
        None => Value::Null,
        Some(st) => json!({
            "connected": st.connected.load(Ordering::Relaxed),
            "clients": st.clients.load(Ordering::Relaxed),
            "dropped": st.dropped.load(Ordering::Relaxed),
            "frames": st.frames.load(Ordering::Relaxed),
            "last_sequence": st.last_sequence.load(Ordering::Relaxed),
            "last_drop": st.last_drop.lock().ok().and_then(|d| d.clone()),
        }),
    }
}

async fn latest(State(s): State<VmcState>) -> Json<Value> {
    let Ok(l) = s.live.lock() else {
        return Json(json!({"enabled": false, "last_error": "state lock poisoned"}));
    };
    Json(json!({
        "enabled": l.port.is_some(),
        "port": l.port,
        "send": s.send_to.map(|a| a.to_string()),
        "ws": ws_json(&s.stream),
        "stats": l.stats,
        "warnings": l.warnings,
        "last_error": l.last_error,
        "sender": l.sender,
        "frame": l.frame,
    }))
}

fn quat4(v: &Value) -> Option<glam::Quat> {
    let a = v.as_array()?;
    let f: Option<Vec<f32>> = a.iter().map(|x| x.as_f64().map(|x| x as f32)).collect();
    let f = f.filter(|f| f.len() == 4)?;
    let q = glam::Quat::from_xyzw(f[0], f[1], f[2], f[3]);
    (q.is_finite() && q.length() > 1e-3).then(|| q.normalize())
}

async fn send_pose(
    State(s): State<VmcState>,
    Json(body): Json<Value>,
) -> (StatusCode, Json<Value>) {
    let bad = |m: String| (StatusCode::BAD_REQUEST, Json(json!({"error": m})));
    let Some(out) = s.out else {
        return (
            StatusCode::CONFLICT,
            Json(json!({"error": "start serve with --vmc-send HOST:PORT to send VMC"})),
        );
    };
    let mut out = out.lock().await;
    let c = &mut out.canonical;
    c.local = vec![glam::Quat::IDENTITY; HUMAN_BONE_COUNT];
    if let Some(rot) = body.get("rotations").and_then(Value::as_object) {
        for (name, v) in rot {
            let Some(b) = HumanBone::from_vrm1_name(name) else {
                return bad(format!("rotations: '{name}' is not a VRM 1.0 bone name"));
            };
            let Some(q) = quat4(v) else {
                return bad(format!(
                    "rotations.{name}: expected [x, y, z, w], finite, non-zero"
                ));
            };
            c.local[b.index()] = q;
        }
    }
    if let Some(h) = body.get("hips_position_m") {
        let v: Option<Vec<f32>> = h.as_array().map(|a| {
            a.iter()
                .filter_map(|x| x.as_f64().map(|x| x as f32))
                .collect()
        });
        match v.filter(|v| v.len() == 3 && v.iter().all(|x| x.is_finite())) {
            Some(v) => c.hips_position = glam::Vec3::new(v[0], v[1], v[2]),
            None => return bad("hips_position_m: expected [x, y, z], finite".into()),
        }
    }
    let time_s = body.get("time_s").and_then(Value::as_f64).unwrap_or(0.0);
    let canonical = out.canonical.clone();
    let Out {
        sender, encoder, ..
    } = &mut *out;
    let packets = encoder.encode_canonical(&canonical, time_s).to_vec();
    match sender.send_packets(&packets).await {
        Ok(n) => (
            StatusCode::OK,
            Json(
                json!({"sent_bytes": n, "packets": packets.len(), "to": sender.target().to_string()}),
            ),
        ),
        Err(e) => (
            StatusCode::BAD_GATEWAY,
            Json(json!({"error": e.to_string()})),
        ),
    }
}

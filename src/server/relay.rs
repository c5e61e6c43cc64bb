//! The HTTP and WebSocket handlers: room creation, stats, publish, view.

use std::collections::HashMap;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use futures_util::{SinkExt, StreamExt};

use super::room::{new_secret, secrets_equal, Bucket, Room, ViewerCounters};
use super::{Relay, RoomTicket};
use crate::remote::{self, Kind, HEADER_BYTES};

fn refuse(status: StatusCode, msg: impl Into<String>) -> Response {
    (status, Json(serde_json::json!({ "error": msg.into() }))).into_response()
}

/// `POST /api/rooms`.
pub(crate) async fn create_room(State(relay): State<Arc<Relay>>, headers: HeaderMap) -> Response {
    let (id, token) = match (new_secret(), new_secret()) {
        (Ok(i), Ok(t)) => (i, t),
        (Err(e), _) | (_, Err(e)) => return refuse(StatusCode::INTERNAL_SERVER_ERROR, e),
    };
    {
        let mut rooms = relay.rooms.lock().expect("not poisoned");
        if rooms.len() >= relay.config.max_rooms {
            return refuse(
                StatusCode::SERVICE_UNAVAILABLE,
                format!(
                    "the relay holds its maximum of {} rooms",
                    relay.config.max_rooms
                ),
            );
        }
        rooms.insert(id.clone(), Arc::new(Room::new(id.clone(), token.clone())));
    }
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .filter(|h| !h.is_empty() && h.bytes().all(|c| c.is_ascii_graphic()));
    let scheme = if relay.config.tls { "https" } else { "http" };
    let ticket = RoomTicket::new(&id, &token, host.map(|h| format!("{scheme}://{h}")));
    (StatusCode::CREATED, Json(ticket)).into_response()
}

/// `GET /api/rooms/{room}/stats`.
pub(crate) async fn room_stats(
    State(relay): State<Arc<Relay>>,
    Path(id): Path<String>,
) -> Response {
    match relay.room(&id) {
        Some(room) => Json(room.stats()).into_response(),
        None => refuse(StatusCode::NOT_FOUND, "no such room"),
    }
}

/// `GET /api/stats`.
pub(crate) async fn relay_stats(State(relay): State<Arc<Relay>>) -> Response {
    Json(relay.stats()).into_response()
}

/// `GET /ws/rooms/{room}/publish?token=…` (WebSocket).
pub(crate) async fn publish(
    State(relay): State<Arc<Relay>>,
    Path(id): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    ws: WebSocketUpgrade,
) -> Response {
    let Some(room) = relay.room(&id) else {
        return refuse(StatusCode::NOT_FOUND, "no such room");
    };
    let token = q.get("token").map(String::as_str).unwrap_or("");
    if !secrets_equal(token, &room.token) {
        room.counters.publishers_refused.fetch_add(1, Relaxed);
        return refuse(StatusCode::FORBIDDEN, "wrong publish token");
    }
    if room.publisher.swap(true, Relaxed) {
        room.counters.publishers_refused.fetch_add(1, Relaxed);
        return refuse(
            StatusCode::CONFLICT,
            "a publisher is already connected to this room",
        );
    }
    let cap = relay.config.max_message_bytes();
    ws.max_message_size(cap)
        .max_frame_size(cap)
        .on_failed_upgrade({
            let room = room.clone();
            move |_| room.publisher.store(false, Relaxed)
        })
        .on_upgrade(move |socket| publisher_loop(relay, room, socket))
}

async fn publisher_loop(relay: Arc<Relay>, room: Arc<Room>, mut socket: WebSocket) {
    room.counters.publish_sessions.fetch_add(1, Relaxed);
    room.touch();
    room.latest.send_modify(|l| l.online = true);
    let cfg = &relay.config;
    let mut bucket = Bucket::new(cfg.max_frames_per_s, cfg.burst_frames);
    while let Some(msg) = socket.recv().await {
        let data = match msg {
            Ok(Message::Binary(b)) => b,
            Ok(Message::Text(_)) => {
                room.counters.frames_in.fetch_add(1, Relaxed);
                drop_malformed(&room, "a text message (frames are binary)".into());
                continue;
            }
            Ok(Message::Ping(_) | Message::Pong(_)) => continue,
            Ok(Message::Close(_)) | Err(_) => break,
        };
        accept_frame(&relay, &room, &mut bucket, data);
    }
    room.touch();
    room.latest.send_modify(|l| l.online = false);
    room.publisher.store(false, Relaxed);
}

fn drop_malformed(room: &Room, why: String) {
    room.counters.dropped_malformed.fetch_add(1, Relaxed);
    *room.last_error.lock().expect("not poisoned") = Some(why);
}

/// The publisher's checks, in order: rate, size, wire validity.
fn accept_frame(relay: &Relay, room: &Room, bucket: &mut Bucket, data: Bytes) {
    let c = &room.counters;
    c.frames_in.fetch_add(1, Relaxed);
    c.bytes_in.fetch_add(data.len() as u64, Relaxed);
    if !bucket.take(Instant::now()) {
        c.dropped_rate.fetch_add(1, Relaxed);
        return;
    }
    let is_hello = data.len() >= HEADER_BYTES && data[3] == Kind::Hello as u8;
    let limit = if is_hello {
        relay.config.max_hello_bytes
    } else {
        relay.config.max_frame_bytes
    };
    if data.len() > limit {
        c.dropped_oversize.fetch_add(1, Relaxed);
        return;
    }
    let header = match remote::validate(&data) {
        Ok(h) => h,
        Err(e) => return drop_malformed(room, e.to_string()),
    };
    c.accepted.fetch_add(1, Relaxed);
    if header.kind == Kind::Hello {
        *room.hello.lock().expect("not poisoned") = Some(data);
        room.latest.send_modify(|l| l.hello_no += 1);
    } else {
        room.latest.send_modify(|l| {
            l.frame = Some(data);
            l.frame_no += 1;
        });
    }
}

/// `GET /ws/rooms/{room}/view` (WebSocket).
pub(crate) async fn view(
    State(relay): State<Arc<Relay>>,
    Path(id): Path<String>,
    ws: WebSocketUpgrade,
) -> Response {
    let Some(room) = relay.room(&id) else {
        return refuse(StatusCode::NOT_FOUND, "no such room");
    };
    if room.viewers.lock().expect("not poisoned").len() >= relay.config.max_viewers_per_room {
        return refuse(
            StatusCode::SERVICE_UNAVAILABLE,
            "this room has its maximum of viewers",
        );
    }
    // Viewers only listen: small incoming messages.
    ws.max_message_size(4096)
        .on_upgrade(move |socket| viewer_loop(relay, room, socket))
}

/// The status text message viewers get when the publisher comes or goes.
pub fn status_message(online: bool) -> String {
    format!("{{\"type\":\"status\",\"publisher\":{online}}}")
}

async fn viewer_loop(relay: Arc<Relay>, room: Arc<Room>, socket: WebSocket) {
    let id = room.next_viewer.fetch_add(1, Relaxed);
    let me = Arc::new(ViewerCounters::default());
    room.viewers
        .lock()
        .expect("not poisoned")
        .insert(id, me.clone());
    room.touch();
    let (mut tx, mut rx) = socket.split();
    let mut sub = room.latest.subscribe();
    sub.mark_changed();
    let stall = Duration::from_secs_f64(relay.config.viewer_stall_s);
    let (mut seen_hello, mut seen_frame, mut seen_online) = (0u64, 0u64, None::<bool>);
    'run: loop {
        tokio::select! {
            changed = sub.changed() => {
                if changed.is_err() {
                    break;
                }
                let latest = sub.borrow_and_update().clone();
                let mut out: Vec<(Message, bool)> = Vec::with_capacity(3);
                if seen_online != Some(latest.online) {
                    seen_online = Some(latest.online);
                    out.push((Message::Text(status_message(latest.online).into()), false));
                }
                if latest.hello_no != seen_hello {
                    seen_hello = latest.hello_no;
                    if let Some(h) = room.hello.lock().expect("not poisoned").clone() {
                        out.push((Message::Binary(h), false));
                    }
                }
                if latest.frame_no != seen_frame {
                    if let Some(f) = latest.frame {
                        if seen_frame > 0 {
                            let skipped = latest.frame_no - seen_frame - 1;
                            me.skipped.fetch_add(skipped, Relaxed);
                            room.counters.skipped_for_slow_viewers.fetch_add(skipped, Relaxed);
                        }
                        seen_frame = latest.frame_no;
                        me.last_sent_no.store(seen_frame, Relaxed);
                        out.push((Message::Binary(f), true));
                    }
                }
                for (msg, is_pose) in out {
                    let n = match &msg { Message::Binary(b) => b.len(), Message::Text(t) => t.len(), _ => 0 };
                    me.in_flight_bytes.store(n, Relaxed);
                    let sent = tokio::time::timeout(stall, tx.send(msg)).await;
                    me.in_flight_bytes.store(0, Relaxed);
                    match sent {
                        Ok(Ok(())) => {}
                        Ok(Err(_)) => break 'run,
                        Err(_) => {
                            room.counters.viewers_stalled_out.fetch_add(1, Relaxed);
                            break 'run;
                        }
                    }
                    room.counters.frames_out.fetch_add(1, Relaxed);
                    room.counters.bytes_out.fetch_add(n as u64, Relaxed);
                    if is_pose {
                        me.sent.fetch_add(1, Relaxed);
                    }
                }
            }
            msg = rx.next() => match msg {
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                Some(Ok(Message::Ping(_) | Message::Pong(_))) => {}
                Some(Ok(_)) => {
                    room.counters.viewer_messages_ignored.fetch_add(1, Relaxed);
                }
            },
        }
    }
    room.viewers.lock().expect("not poisoned").remove(&id);
    room.touch();
}

//! The relay of the shared remote view (feature `server`): performers
//! publish [wire frames](crate::remote) to a room, viewers subscribe.
//! `selftouch serve` mounts [`router`] beside the static page; tests and
//! `selftouch bench-relay` start it on `127.0.0.1:0`.
//!
//! # Endpoints
//! | method, path | what |
//! |---|---|
//! | `POST /api/rooms` | creates a room: `201` with a [`RoomTicket`] (JSON: `room`, `token`, `viewer_url`, `publish_path`, `view_path`, `stats_path`); `503` at [`RelayConfig::max_rooms`] |
//! | `GET /ws/rooms/{room}/publish?token={token}` | WebSocket, performer: binary wire frames in. `403` wrong token, `404` no room, `409` a publisher is already on |
//! | `GET /ws/rooms/{room}/view` | WebSocket, viewer: the room's hello first, then the newest pose frames (binary); text `{"type":"status","publisher":true\|false}` when the performer comes or goes. `404` no room |
//! | `GET /api/rooms/{room}/stats` | [`RoomStats`] JSON: frames in/accepted/out, drops per reason, per-viewer sent/skipped/queued/bytes buffered |
//! | `GET /api/stats` | [`RelayStats`] JSON: rooms, viewers, the process's resident memory |
//!
//! Room ids and publish tokens are 128-bit secrets from the OS (getrandom),
//! base64url (22 characters); knowing the room id lets one watch, only the
//! token lets one publish. The viewer link is `{origin}/?view={room}`.
//!
//! # What the relay protects itself against
//! Every publisher message goes through, in order: a token bucket
//! ([`RelayConfig::max_frames_per_s`], [`RelayConfig::burst_frames`]) →
//! dropped `rate`; a size limit ([`RelayConfig::max_frame_bytes`] for poses,
//! [`RelayConfig::max_hello_bytes`] for hellos) → dropped `oversize`; the
//! wire reader ([`crate::remote::validate`]) → dropped `malformed` (also text
//! messages). Dropped frames are counted, the connection stays open.
//! Messages past [`RelayConfig::max_message_bytes`] are refused by the
//! WebSocket layer itself, which closes that connection (the relay keeps
//! running). Each viewer has one slot (a `tokio::sync::watch` of the newest
//! frame): a viewer slower than the performer gets the newest frame and
//! skips the others, so the relay holds at most one waiting frame plus the
//! one being written per viewer, whatever the viewer does; a single send
//! blocked past [`RelayConfig::viewer_stall_s`] disconnects the viewer.
//! Rooms with neither publisher nor viewer for [`RelayConfig::room_idle_s`]
//! are removed.
//!
//! # Scale (design note)
//! **What limits one process.** The work per frame is one validation (≈ 1 µs
//! for 55 joints) and one WebSocket write per viewer; the cost is the
//! fan-out: `viewers × 90 Hz` writes, each a syscall on its TCP socket, plus
//! `360 B × 90 Hz = 32 KB/s` per viewer of egress. Memory is a few tens of
//! KB per viewer (task, socket buffers in user space) — measured figures in
//! the README's remote section (`selftouch bench-relay`). On a 2-core
//! machine the measured ceiling is the CPU spent in those writes, well
//! before memory or bandwidth (1000 viewers are 32 MB/s).
//!
//! **Many processes.** Rooms are independent, so the relay scales out by
//! room: (1) any relay process accepts `POST /api/rooms` and picks the
//! room's *home* process by hashing the room id over the live processes
//! (rendezvous hashing; membership in Redis or NATS KV with a TTL
//! heartbeat); the ticket's URLs point at the home. (2) The performer
//! publishes to the home; the home validates once and publishes each
//! accepted frame on a pub/sub subject `room.{id}` (NATS core subject, or
//! Redis `PUBLISH`), and stores the hello under `room.{id}.hello` (NATS KV /
//! Redis `SET` with TTL) so it survives the home. (3) Viewers connect to
//! whichever edge process is nearest or least loaded; the edge subscribes to
//! `room.{id}` once for all its local viewers of that room (fan-out stays
//! local: one pub/sub message per edge per frame, not per viewer), reads the
//! hello from the KV for each new viewer, and feeds its local one-slot
//! watch exactly as here. Lossy at-most-once delivery (NATS core, Redis
//! pub/sub) fits: only the newest pose matters, and sequence numbers let
//! viewers see gaps. Rate limits and counters stay per process; room stats
//! are summed over edges from the pub/sub (`room.{id}.stats`). When the
//! home dies, the performer reconnects to the new home the hash gives; the
//! viewers do not move.

mod relay;
mod room;

pub mod bench;
pub mod client;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use axum::routing::{get, post};
use axum::Router;

pub use relay::status_message;
pub use room::{new_secret, Dropped, Room, RoomStats, ViewerStats};

/// The relay's limits. [`RelayConfig::default`] suits one performer at up
/// to 120 Hz per room.
#[derive(Clone, Debug)]
pub struct RelayConfig {
    /// Largest pose frame, bytes (default 16 KiB: 2700 joints' worth, far
    /// above the 1024 the wire carries… at 6 bytes each plus 30).
    pub max_frame_bytes: usize,
    /// Largest hello, bytes (default 1 MiB; a calibration is ~30–60 KB).
    pub max_hello_bytes: usize,
    /// Sustained frames per second per publisher (default 200).
    pub max_frames_per_s: f64,
    /// Frames a publisher may send at once above the rate (default 60).
    pub burst_frames: f64,
    /// Rooms the relay holds at most (default 1000).
    pub max_rooms: usize,
    /// Viewers per room at most (default 2000).
    pub max_viewers_per_room: usize,
    /// Seconds a single send to a viewer may block before the viewer is
    /// disconnected (default 20).
    pub viewer_stall_s: f64,
    /// Seconds an empty room lives (default 600).
    pub room_idle_s: u64,
    /// Whether the relay is served over TLS (the viewer URL's scheme).
    pub tls: bool,
}

impl Default for RelayConfig {
    fn default() -> Self {
        RelayConfig {
            max_frame_bytes: 16 * 1024,
            max_hello_bytes: 1024 * 1024,
            max_frames_per_s: 200.0,
            burst_frames: 60.0,
            max_rooms: 1000,
            max_viewers_per_room: 2000,
            viewer_stall_s: 20.0,
            room_idle_s: 600,
            tls: false,
        }
    }
}

impl RelayConfig {
    /// The WebSocket layer's own message cap: twice the largest accepted
    /// frame, so oversize frames up to that are dropped and counted with
    /// the connection kept.
    pub fn max_message_bytes(&self) -> usize {
        2 * self.max_frame_bytes.max(self.max_hello_bytes)
    }
}

/// What `POST /api/rooms` returns.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RoomTicket {
    /// The room id (22 base64url characters; knowing it lets one watch).
    pub room: String,
    /// The publish token (22 base64url characters; keep it secret).
    pub token: String,
    /// The link to give viewers: `{origin}/?view={room}` (relative `/?view=…`
    /// when the request had no `Host`).
    pub viewer_url: String,
    /// The performer's WebSocket path, token included.
    pub publish_path: String,
    /// The viewers' WebSocket path.
    pub view_path: String,
    /// The room's stats path.
    pub stats_path: String,
}

impl RoomTicket {
    fn new(room: &str, token: &str, origin: Option<String>) -> RoomTicket {
        RoomTicket {
            room: room.into(),
            token: token.into(),
            viewer_url: format!("{}/?view={room}", origin.unwrap_or_default()),
            publish_path: format!("/ws/rooms/{room}/publish?token={token}"),
            view_path: format!("/ws/rooms/{room}/view"),
            stats_path: format!("/api/rooms/{room}/stats"),
        }
    }
}

/// The whole relay's figures (`GET /api/stats`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RelayStats {
    /// Rooms held.
    pub rooms: usize,
    /// Viewers connected over all rooms.
    pub viewers: usize,
    /// Publishers connected.
    pub publishers: usize,
    /// Resident memory of the process, bytes (`VmRSS`; `None` off Linux).
    pub rss_bytes: Option<u64>,
    /// Peak resident memory, bytes (`VmHWM`; `None` off Linux).
    pub peak_rss_bytes: Option<u64>,
}

/// The relay's state: its rooms and limits. Share it as `Arc<Relay>`.
#[derive(Debug, Default)]
pub struct Relay {
    pub(crate) config: RelayConfig,
    pub(crate) rooms: Mutex<HashMap<String, Arc<Room>>>,
}

impl Relay {
    /// An empty relay with `config`.
    pub fn new(config: RelayConfig) -> Arc<Relay> {
        Arc::new(Relay {
            config,
            rooms: Mutex::new(HashMap::new()),
        })
    }

    /// The room with id `id`.
    pub fn room(&self, id: &str) -> Option<Arc<Room>> {
        self.rooms.lock().expect("not poisoned").get(id).cloned()
    }

    /// The relay's figures now.
    pub fn stats(&self) -> RelayStats {
        use std::sync::atomic::Ordering::Relaxed;
        let rooms = self.rooms.lock().expect("not poisoned");
        RelayStats {
            rooms: rooms.len(),
            viewers: rooms
                .values()
                .map(|r| r.viewers.lock().expect("not poisoned").len())
                .sum(),
            publishers: rooms.values().filter(|r| r.publisher.load(Relaxed)).count(),
            rss_bytes: proc_status_kb("VmRSS").map(|k| k * 1024),
            peak_rss_bytes: proc_status_kb("VmHWM").map(|k| k * 1024),
        }
    }

    /// Removes rooms empty for longer than [`RelayConfig::room_idle_s`];
    /// returns how many.
    pub fn reap_idle(&self) -> usize {
        let mut rooms = self.rooms.lock().expect("not poisoned");
        let before = rooms.len();
        rooms.retain(|_, r| r.idle_s().is_none_or(|s| s < self.config.room_idle_s));
        before - rooms.len()
    }

    /// Spawns a task on the current tokio runtime calling
    /// [`Relay::reap_idle`] every 30 s for as long as the relay lives.
    pub fn spawn_reaper(self: &Arc<Self>) {
        let weak = Arc::downgrade(self);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(std::time::Duration::from_secs(30));
            loop {
                tick.tick().await;
                match weak.upgrade() {
                    Some(r) => {
                        r.reap_idle();
                    }
                    None => break,
                }
            }
        });
    }
}

/// A field of `/proc/self/status` in kB (Linux); `None` elsewhere.
pub fn proc_status_kb(field: &str) -> Option<u64> {
    proc_status_kb_of("self", field)
}

/// A field of `/proc/{pid}/status` in kB (Linux); `None` elsewhere.
pub fn proc_status_kb_of(pid: &str, field: &str) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// The relay's routes (see the module docs), to merge into an app.
pub fn router(relay: Arc<Relay>) -> Router {
    Router::new()
        .route("/api/rooms", post(relay::create_room))
        .route("/api/stats", get(relay::relay_stats))
        .route("/api/rooms/{room}/stats", get(relay::room_stats))
        .route("/ws/rooms/{room}/publish", get(relay::publish))
        .route("/ws/rooms/{room}/view", get(relay::view))
        .with_state(relay)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticket_forms() {
        let t = RoomTicket::new("R", "T", Some("https://h:1".into()));
        assert_eq!(t.viewer_url, "https://h:1/?view=R");
        assert_eq!(t.publish_path, "/ws/rooms/R/publish?token=T");
        assert_eq!(RoomTicket::new("R", "T", None).viewer_url, "/?view=R");
    }

    #[test]
    fn proc_status_reads_rss() {
        if cfg!(target_os = "linux") {
            let kb = proc_status_kb("VmRSS").unwrap();
            assert!(kb > 100, "a test process is larger than 100 kB: {kb}");
        }
    }

    #[test]
    fn empty_rooms_are_reaped_after_the_idle_time() {
        let relay = Relay::new(RelayConfig {
            room_idle_s: 0,
            ..RelayConfig::default()
        });
        relay
            .rooms
            .lock()
            .unwrap()
            .insert("a".into(), Arc::new(Room::new("a".into(), "t".into())));
        // Idle 0 s ≥ limit 0 s: removed.
        assert_eq!(relay.reap_idle(), 1);
        let relay = Relay::new(RelayConfig::default());
        relay
            .rooms
            .lock()
            .unwrap()
            .insert("a".into(), Arc::new(Room::new("a".into(), "t".into())));
        assert_eq!(relay.reap_idle(), 0);
    }
}

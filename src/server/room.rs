//! A room: its secrets, its latest frames, its counters.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use axum::body::Bytes;
use base64::Engine as _;
use tokio::sync::watch;

/// Random bytes of a room id and of a publish token (128 bits each).
pub const SECRET_BYTES: usize = 16;

/// A fresh 128-bit secret from the operating system, base64url without
/// padding (22 characters). Errors when the OS has no randomness to give.
pub fn new_secret() -> Result<String, String> {
    let mut b = [0u8; SECRET_BYTES];
    getrandom::fill(&mut b).map_err(|e| format!("no OS randomness: {e}"))?;
    Ok(base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(b))
}

/// Equality of two secrets in time independent of where they differ.
pub fn secrets_equal(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// What viewers watch: the newest pose frame, and change counters for the
/// hello and the publisher's presence. One slot: a newer frame replaces an
/// unsent one (a slow viewer skips frames, its queue never grows).
#[derive(Clone, Debug, Default)]
pub(crate) struct Latest {
    /// The newest pose frame (wire bytes), `None` before the first.
    pub frame: Option<Bytes>,
    /// Number of pose frames accepted so far (the newest is number `frame_no`).
    pub frame_no: u64,
    /// Number of hellos accepted so far.
    pub hello_no: u64,
    /// Whether a publisher is connected.
    pub online: bool,
}

/// Per-room counters (relaxed atomics: figures, not synchronisation).
#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub frames_in: AtomicU64,
    pub bytes_in: AtomicU64,
    pub accepted: AtomicU64,
    pub frames_out: AtomicU64,
    pub bytes_out: AtomicU64,
    pub dropped_oversize: AtomicU64,
    pub dropped_rate: AtomicU64,
    pub dropped_malformed: AtomicU64,
    pub skipped_for_slow_viewers: AtomicU64,
    pub viewers_stalled_out: AtomicU64,
    pub viewer_messages_ignored: AtomicU64,
    pub publishers_refused: AtomicU64,
    pub publish_sessions: AtomicU64,
}

/// Per-viewer counters.
#[derive(Debug, Default)]
pub(crate) struct ViewerCounters {
    pub sent: AtomicU64,
    pub skipped: AtomicU64,
    /// `frame_no` of the last frame handed to the socket.
    pub last_sent_no: AtomicU64,
    /// Bytes of the message being written to the socket (0 when idle).
    pub in_flight_bytes: AtomicUsize,
}

/// One room of the relay.
#[derive(Debug)]
pub struct Room {
    pub(crate) id: String,
    pub(crate) token: String,
    pub(crate) created: Instant,
    pub(crate) latest: watch::Sender<Latest>,
    pub(crate) hello: Mutex<Option<Bytes>>,
    pub(crate) publisher: AtomicBool,
    pub(crate) counters: Counters,
    pub(crate) viewers: Mutex<HashMap<u64, Arc<ViewerCounters>>>,
    pub(crate) next_viewer: AtomicU64,
    pub(crate) last_error: Mutex<Option<String>>,
    pub(crate) last_active: Mutex<Instant>,
}

/// A room's figures, as the stats endpoint returns them.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RoomStats {
    /// The room id.
    pub room: String,
    /// Seconds since the room was created.
    pub age_s: u64,
    /// Whether a publisher is connected.
    pub publisher_online: bool,
    /// Whether a hello (calibration or avatar description) is held.
    pub has_hello: bool,
    /// Bytes of the held hello.
    pub hello_bytes: usize,
    /// Viewers connected.
    pub viewers: usize,
    /// Messages received from publishers.
    pub frames_in: u64,
    /// Bytes received from publishers.
    pub bytes_in: u64,
    /// Frames accepted (valid, within size and rate).
    pub frames_accepted: u64,
    /// Messages sent to viewers (hellos, frames, status).
    pub frames_out: u64,
    /// Bytes sent to viewers.
    pub bytes_out: u64,
    /// Drops per reason.
    pub dropped: Dropped,
    /// Frames a viewer never got because a newer one replaced them while it
    /// was busy (summed over viewers).
    pub skipped_for_slow_viewers: u64,
    /// Viewers disconnected because one send blocked past the stall limit.
    pub viewers_stalled_out: u64,
    /// Messages from viewers (ignored: viewers only listen).
    pub viewer_messages_ignored: u64,
    /// Publish attempts refused (wrong token, or a publisher already on).
    pub publishers_refused: u64,
    /// Publisher connections accepted so far.
    pub publish_sessions: u64,
    /// The reason of the last malformed frame, if any.
    pub last_error: Option<String>,
    /// Per-viewer figures, by connection order.
    pub per_viewer: Vec<ViewerStats>,
}

/// Frames dropped, per reason.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Dropped {
    /// Over the size limit.
    pub oversize: u64,
    /// Over the rate limit.
    pub rate: u64,
    /// Refused by the wire reader, or not binary.
    pub malformed: u64,
}

/// One viewer's figures.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ViewerStats {
    /// Viewer number in the room.
    pub id: u64,
    /// Pose frames sent.
    pub sent: u64,
    /// Pose frames replaced before this viewer could take them.
    pub skipped: u64,
    /// Frames waiting for this viewer: 0 or 1 by construction (the one slot).
    pub queued_frames: u64,
    /// Bytes the relay holds for this viewer: the message being written
    /// plus the waiting frame (shared with all viewers, counted per viewer).
    pub bytes_buffered: usize,
}

impl Room {
    pub(crate) fn new(id: String, token: String) -> Room {
        let now = Instant::now();
        Room {
            id,
            token,
            created: now,
            latest: watch::Sender::new(Latest::default()),
            hello: Mutex::new(None),
            publisher: AtomicBool::new(false),
            counters: Counters::default(),
            viewers: Mutex::new(HashMap::new()),
            next_viewer: AtomicU64::new(0),
            last_error: Mutex::new(None),
            last_active: Mutex::new(now),
        }
    }

    pub(crate) fn touch(&self) {
        *self.last_active.lock().expect("not poisoned") = Instant::now();
    }

    /// Seconds since the last publisher or viewer activity, when the room
    /// has neither.
    pub(crate) fn idle_s(&self) -> Option<u64> {
        if self.publisher.load(Relaxed) || !self.viewers.lock().expect("not poisoned").is_empty() {
            return None;
        }
        Some(
            self.last_active
                .lock()
                .expect("not poisoned")
                .elapsed()
                .as_secs(),
        )
    }

    /// The room's figures now.
    pub fn stats(&self) -> RoomStats {
        let c = &self.counters;
        let latest = self.latest.borrow().clone();
        let frame_len = latest.frame.as_ref().map_or(0, |f| f.len());
        let hello_bytes = self
            .hello
            .lock()
            .expect("not poisoned")
            .as_ref()
            .map_or(0, |h| h.len());
        let mut per_viewer: Vec<ViewerStats> = self
            .viewers
            .lock()
            .expect("not poisoned")
            .iter()
            .map(|(&id, v)| {
                let queued = (latest.frame_no > v.last_sent_no.load(Relaxed)) as u64;
                ViewerStats {
                    id,
                    sent: v.sent.load(Relaxed),
                    skipped: v.skipped.load(Relaxed),
                    queued_frames: queued,
                    bytes_buffered: v.in_flight_bytes.load(Relaxed) + queued as usize * frame_len,
                }
            })
            .collect();
        per_viewer.sort_by_key(|v| v.id);
        RoomStats {
            room: self.id.clone(),
            age_s: self.created.elapsed().as_secs(),
            publisher_online: latest.online,
            has_hello: hello_bytes > 0,
            hello_bytes,
            viewers: per_viewer.len(),
            frames_in: c.frames_in.load(Relaxed),
            bytes_in: c.bytes_in.load(Relaxed),
            frames_accepted: c.accepted.load(Relaxed),
            frames_out: c.frames_out.load(Relaxed),
            bytes_out: c.bytes_out.load(Relaxed),
            dropped: Dropped {
                oversize: c.dropped_oversize.load(Relaxed),
                rate: c.dropped_rate.load(Relaxed),
                malformed: c.dropped_malformed.load(Relaxed),
            },
            skipped_for_slow_viewers: c.skipped_for_slow_viewers.load(Relaxed),
            viewers_stalled_out: c.viewers_stalled_out.load(Relaxed),
            viewer_messages_ignored: c.viewer_messages_ignored.load(Relaxed),
            publishers_refused: c.publishers_refused.load(Relaxed),
            publish_sessions: c.publish_sessions.load(Relaxed),
            last_error: self.last_error.lock().expect("not poisoned").clone(),
            per_viewer,
        }
    }
}

/// A token bucket: `rate` tokens per second, at most `burst` held.
#[derive(Debug)]
pub(crate) struct Bucket {
    rate: f64,
    burst: f64,
    tokens: f64,
    at: Instant,
}

impl Bucket {
    pub fn new(rate: f64, burst: f64) -> Bucket {
        Bucket {
            rate,
            burst,
            tokens: burst,
            at: Instant::now(),
        }
    }

    /// Takes one token at `now`; false when empty.
    pub fn take(&mut self, now: Instant) -> bool {
        let dt = now.saturating_duration_since(self.at).as_secs_f64();
        self.at = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.burst);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn secrets_are_22_url_safe_chars_and_differ() {
        let a = new_secret().unwrap();
        let b = new_secret().unwrap();
        // 16 bytes = 128 bits → ceil(128 / 6) = 22 base64 characters.
        assert_eq!(a.len(), 22);
        assert!(a
            .bytes()
            .all(|c| c.is_ascii_alphanumeric() || c == b'-' || c == b'_'));
        assert_ne!(a, b);
        assert!(secrets_equal(&a, &a.clone()));
        assert!(!secrets_equal(&a, &b));
        assert!(!secrets_equal(&a, &a[..21]));
    }

    #[test]
    fn bucket_allows_burst_then_rate() {
        // Burst 3, 10/s: three at once, then one per 100 ms.
        let t0 = Instant::now();
        let mut b = Bucket::new(10.0, 3.0);
        b.at = t0;
        assert!(b.take(t0) && b.take(t0) && b.take(t0));
        assert!(!b.take(t0));
        assert!(!b.take(t0 + Duration::from_millis(50)));
        assert!(b.take(t0 + Duration::from_millis(101)));
        assert!(!b.take(t0 + Duration::from_millis(102)));
        // A long pause refills only up to the burst.
        let later = t0 + Duration::from_secs(60);
        assert!(b.take(later) && b.take(later) && b.take(later));
        assert!(!b.take(later));
    }
}

//! Both ends of a performer stream, pure (no clock, no socket: the caller
//! passes times): [`Sender`] numbers and stamps the frames and keeps a short
//! history of what it sent; [`JitterBuffer`] orders what arrives and plays
//! it out a little behind, interpolated.
//!
//! # The jitter buffer
//! Frames are kept sorted by their performer time `time_s`. The buffer maps
//! performer time to receiver time with the smallest `arrival − time` seen
//! over the last [`OFFSET_WINDOW`] frames (the fastest path: a frame that
//! took longer shows up as a larger difference), and plays out at
//!
//! `t_play = now − offset − delay`,
//!
//! `delay = clamp(max(100 ms, 2·Δ + 4·J), 100 ms, 1 s)`, where `Δ` is the
//! mean performer interval between frames and `J` the inter-arrival jitter
//! (RFC 3550 §6.4.1: `J += (|D| − J) / 16` with `D` the change of
//! `arrival − time` between consecutive frames), both exponential means
//! over about 16 frames. So at 60 Hz on a quiet link the view is 100 ms
//! behind the newest frame; at 10 Hz (a loaded machine) 200 ms; irregular
//! arrival adds four times the jitter.
//!
//! At `t_play` the pose is interpolated between the two frames around it:
//! rotations by slerp (shortest arc), the root translation linearly, the
//! tracking flags of the earlier frame. Before the first frame the buffer
//! holds the first pose ([`Playout::Buffering`]); past the newest frame it
//! holds the newest pose and reports [`Playout::Stalled`] until frames come
//! again.
//!
//! # What is dropped
//! A frame whose sequence number is already buffered, or equals the newest
//! seen, is a duplicate; one whose time is not after the last playout time
//! is late (it would move the view backwards). Everything else is inserted
//! in time order — also a frame older than the newest (reordered). Sequence
//! numbers compare with [`seq_delta`], so they may wrap.

use std::collections::VecDeque;

use glam::Quat;

use super::wire::{seq_delta, Frame, Hello, Message};
use crate::error::Result;
use crate::skeleton::Pose;
use crate::solve::{PerformerFrame, Tracking};

/// Frames over which the clock offset is the minimum of `arrival − time`.
pub const OFFSET_WINDOW: usize = 128;
/// Smallest playout delay, seconds.
pub const MIN_DELAY_S: f64 = 0.1;
/// Largest playout delay, seconds.
pub const MAX_DELAY_S: f64 = 1.0;
/// Frames the buffer holds at most (the oldest go first).
pub const CAPACITY: usize = 64;
/// Frames of history a [`Sender`] keeps for [`Sender::pose_at`].
pub const HISTORY: usize = 512;

/// Interpolates two poses: rotations by slerp (shortest arc), the root
/// translation linearly, at `u ∈ [0, 1]` (0 gives `a`, 1 gives `b`), into
/// `out` (its buffer reused). Over the joints both poses have.
pub fn interpolate(a: &Pose, b: &Pose, u: f32, out: &mut Pose) {
    out.local_rotations.clear();
    out.local_rotations.extend(
        a.local_rotations
            .iter()
            .zip(&b.local_rotations)
            .map(|(qa, qb)| slerp(*qa, *qb, u)),
    );
    out.root_translation = a.root_translation.lerp(b.root_translation, u);
}

fn empty_pose() -> Pose {
    Pose {
        local_rotations: Vec::new(),
        root_translation: glam::Vec3::ZERO,
    }
}

/// Slerp along the shortest arc (`q` and `−q` are one rotation).
fn slerp(a: Quat, b: Quat, u: f32) -> Quat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    a.slerp(b, u).normalize()
}

/// The sending end: sequence numbers, stream time, and the history of the
/// poses sent (for comparing what a viewer shows with what was sent).
#[derive(Clone, Debug, Default)]
pub struct Sender {
    seq: u16,
    start_ms: Option<f64>,
    history: VecDeque<(f64, Pose)>,
    sent: u64,
    buf: Vec<u8>,
}

impl Sender {
    /// A sender with nothing sent; the first frame gets sequence number 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// Starts the stream clock at `now_ms` (the caller's clock,
    /// milliseconds) if not started yet; stream time is seconds since then.
    pub fn start(&mut self, now_ms: f64) {
        if self.start_ms.is_none() {
            self.start_ms = Some(now_ms);
        }
    }

    /// When the stream clock started, in the caller's clock (ms), if it has.
    pub fn start_ms(&self) -> Option<f64> {
        self.start_ms
    }

    /// Frames written so far (hellos included).
    pub fn sent(&self) -> u64 {
        self.sent
    }

    fn next_seq(&mut self) -> u16 {
        let s = self.seq;
        self.seq = self.seq.wrapping_add(1);
        self.sent += 1;
        s
    }

    /// The bytes of `hello` with the next sequence number.
    pub fn hello(&mut self, hello: &Hello) -> Result<&[u8]> {
        let seq = self.next_seq();
        self.buf.clear();
        Frame {
            seq,
            message: Message::Hello(hello.clone()),
        }
        .write(&mut self.buf)?;
        Ok(&self.buf)
    }

    /// The bytes of a performer frame of `pose` with `tracking`, stamped
    /// with stream time `(now_ms − start) / 1000` s (the clock starts here
    /// if [`Sender::start`] was not called), and keeps the pose in the
    /// history. Errors as [`Frame::write`] (a non-finite pose); nothing is
    /// counted then.
    pub fn frame(&mut self, pose: &Pose, tracking: Tracking, now_ms: f64) -> Result<&[u8]> {
        self.start(now_ms);
        let time_s = (now_ms - self.start_ms.unwrap_or(now_ms)) / 1000.0;
        let frame = Frame {
            seq: self.seq,
            message: Message::Performer(PerformerFrame {
                pose: pose.clone(),
                tracking,
                time_s,
            }),
        };
        self.buf.clear();
        frame.write(&mut self.buf)?;
        self.next_seq();
        let mut slot = if self.history.len() == HISTORY {
            self.history.pop_front().expect("full").1
        } else {
            empty_pose()
        };
        slot.clone_from(pose);
        self.history.push_back((time_s, slot));
        Ok(&self.buf)
    }

    /// The pose sent at stream time `time_s`, interpolated like the
    /// viewer's [`JitterBuffer`] does between the two frames around it,
    /// into `out`; `false` when `time_s` is outside the history.
    pub fn pose_at(&self, time_s: f64, out: &mut Pose) -> bool {
        let h = &self.history;
        let Some(k) = h.iter().position(|(t, _)| *t >= time_s) else {
            return false;
        };
        if h[k].0 == time_s {
            out.clone_from(&h[k].1);
            return true;
        }
        if k == 0 {
            return false;
        }
        let (ta, a) = &h[k - 1];
        let (tb, b) = &h[k];
        interpolate(a, b, ((time_s - ta) / (tb - ta)) as f32, out);
        true
    }
}

/// What [`JitterBuffer::push`] did with a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Push {
    /// Inserted (in order, or between older frames when reordered).
    Accepted,
    /// Its sequence number is already buffered or the newest seen.
    Duplicate,
    /// Its time is not after the last playout time.
    Late,
}

/// What the playout of [`JitterBuffer::sample`] is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Playout {
    /// No frame yet: nothing written.
    Empty,
    /// The playout time is before the first frame: its pose is held.
    Buffering,
    /// Interpolating between two frames.
    Live,
    /// The buffer ran dry: the newest pose is held.
    Stalled,
}

/// Counters and estimates of a [`JitterBuffer`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct JitterStats {
    /// Frames inserted.
    pub accepted: u64,
    /// Of them, frames older than the newest (reordered).
    pub reordered: u64,
    /// Frames dropped as duplicates.
    pub duplicate: u64,
    /// Frames dropped as late.
    pub late: u64,
    /// Frames dropped because the buffer was full (oldest first).
    pub overflow: u64,
    /// Frames buffered now.
    pub buffered: usize,
    /// Current playout delay, milliseconds.
    pub delay_ms: f64,
    /// Inter-arrival jitter `J`, milliseconds.
    pub jitter_ms: f64,
    /// Mean performer interval between frames `Δ`, milliseconds.
    pub interval_ms: f64,
}

struct Slot {
    seq: u16,
    time_s: f64,
    tracking: Tracking,
    pose: Pose,
}

/// The receiving end (see the [module docs](self)). Times are seconds on the
/// receiver's clock; performer times are the frames' `time_s`.
pub struct JitterBuffer {
    frames: VecDeque<Slot>,
    free: Vec<Pose>,
    newest_seq: Option<u16>,
    /// `(arrival − time)` of the last [`OFFSET_WINDOW`] accepted frames.
    diffs: VecDeque<f64>,
    offset_s: f64,
    last_diff: Option<f64>,
    last_time_s: Option<f64>,
    jitter_s: f64,
    interval_s: f64,
    /// Performer time of the last sample (frames not after it are late).
    played_s: f64,
    stats: JitterStats,
}

impl Default for JitterBuffer {
    fn default() -> Self {
        Self::new()
    }
}

impl JitterBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self {
            frames: VecDeque::with_capacity(CAPACITY),
            free: Vec::new(),
            newest_seq: None,
            diffs: VecDeque::with_capacity(OFFSET_WINDOW),
            offset_s: 0.0,
            last_diff: None,
            last_time_s: None,
            jitter_s: 0.0,
            interval_s: 0.0,
            played_s: f64::NEG_INFINITY,
            stats: JitterStats::default(),
        }
    }

    /// Forgets every frame and estimate (a new stream: a new hello).
    /// Counters are kept.
    pub fn reset(&mut self) {
        let stats = self.stats;
        while let Some(s) = self.frames.pop_front() {
            self.free.push(s.pose);
        }
        let free = std::mem::take(&mut self.free);
        *self = Self::new();
        self.free = free;
        self.stats = stats;
        self.stats.buffered = 0;
    }

    /// The playout delay, seconds (see the [module docs](self)).
    pub fn delay_s(&self) -> f64 {
        (2.0 * self.interval_s + 4.0 * self.jitter_s).clamp(MIN_DELAY_S, MAX_DELAY_S)
    }

    /// The performer-to-receiver clock offset, seconds (min `arrival − time`).
    pub fn offset_s(&self) -> f64 {
        self.offset_s
    }

    /// Counters and estimates.
    pub fn stats(&self) -> JitterStats {
        JitterStats {
            buffered: self.frames.len(),
            delay_ms: self.delay_s() * 1000.0,
            jitter_ms: self.jitter_s * 1000.0,
            interval_ms: self.interval_s * 1000.0,
            ..self.stats
        }
    }

    /// Offers frame `seq` of `frame` that arrived at `arrival_s` (receiver
    /// clock, seconds). See the [module docs](self) for what is dropped.
    pub fn push(&mut self, seq: u16, frame: &PerformerFrame, arrival_s: f64) -> Push {
        if self.newest_seq == Some(seq) || self.frames.iter().any(|s| s.seq == seq) {
            self.stats.duplicate += 1;
            return Push::Duplicate;
        }
        if frame.time_s <= self.played_s {
            self.stats.late += 1;
            return Push::Late;
        }
        let newer = self.newest_seq.is_none_or(|n| seq_delta(seq, n) > 0);
        if newer {
            self.newest_seq = Some(seq);
        } else {
            self.stats.reordered += 1;
        }
        // Clock estimates (from frames in arrival order).
        let diff = arrival_s - frame.time_s;
        if self.diffs.len() == OFFSET_WINDOW {
            self.diffs.pop_front();
        }
        self.diffs.push_back(diff);
        self.offset_s = self.diffs.iter().copied().fold(f64::INFINITY, f64::min);
        if let Some(d0) = self.last_diff {
            self.jitter_s += ((diff - d0).abs() - self.jitter_s) / 16.0;
        }
        self.last_diff = Some(diff);
        if newer {
            if let Some(t0) = self.last_time_s {
                let dt = (frame.time_s - t0).max(0.0);
                self.interval_s = if self.interval_s == 0.0 {
                    dt
                } else {
                    self.interval_s + (dt - self.interval_s) / 16.0
                };
            }
            self.last_time_s = Some(frame.time_s);
        }
        // Insert in time order.
        if self.frames.len() == CAPACITY {
            let s = self.frames.pop_front().expect("full");
            self.free.push(s.pose);
            self.stats.overflow += 1;
        }
        let mut pose = self.free.pop().unwrap_or_else(empty_pose);
        pose.clone_from(&frame.pose);
        let at = self
            .frames
            .iter()
            .rposition(|s| s.time_s < frame.time_s)
            .map_or(0, |k| k + 1);
        self.frames.insert(
            at,
            Slot {
                seq,
                time_s: frame.time_s,
                tracking: frame.tracking,
                pose,
            },
        );
        self.stats.accepted += 1;
        Push::Accepted
    }

    /// The pose to show at receiver time `now_s` into `out` (pose, tracking,
    /// and `time_s` = the performer time it shows); frames wholly before it
    /// are released. `Empty` leaves `out` untouched.
    pub fn sample(&mut self, now_s: f64, out: &mut PerformerFrame) -> Playout {
        if self.frames.is_empty() {
            return Playout::Empty;
        }
        let t = now_s - self.offset_s - self.delay_s();
        while self.frames.len() >= 2 && self.frames[1].time_s <= t {
            let s = self.frames.pop_front().expect("two");
            self.free.push(s.pose);
        }
        let first = &self.frames[0];
        let state = if t < first.time_s {
            out.pose.clone_from(&first.pose);
            out.tracking = first.tracking;
            out.time_s = first.time_s;
            Playout::Buffering
        } else if self.frames.len() >= 2 {
            let b = &self.frames[1];
            let u = ((t - first.time_s) / (b.time_s - first.time_s)) as f32;
            interpolate(&first.pose, &b.pose, u, &mut out.pose);
            out.tracking = first.tracking;
            out.time_s = t;
            Playout::Live
        } else {
            out.pose.clone_from(&first.pose);
            out.tracking = first.tracking;
            out.time_s = first.time_s;
            if t > first.time_s {
                Playout::Stalled
            } else {
                Playout::Live
            }
        };
        self.played_s = self.played_s.max(out.time_s);
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A one-joint pose rotated by `angle` about +Y, root at `x` on +X.
    fn pose(angle: f32, x: f32) -> Pose {
        Pose {
            local_rotations: vec![Quat::from_rotation_y(angle), Quat::IDENTITY],
            root_translation: Vec3::new(x, 0.0, 0.0),
        }
    }

    fn frame(angle: f32, time_s: f64) -> PerformerFrame {
        PerformerFrame::tracked(pose(angle, time_s as f32), time_s)
    }

    fn angle_of(q: Quat) -> f32 {
        // Rotation about +Y by θ is (0, sin θ/2, 0, cos θ/2).
        2.0 * q.y.atan2(q.w)
    }

    /// A buffer fed 60 Hz frames 0..n (angle 0.1·k rad), each arriving 5 ms
    /// after it was made, receiver clock = performer clock + 10 s.
    fn fed(n: u16) -> JitterBuffer {
        let mut b = JitterBuffer::new();
        for k in 0..n {
            let t = k as f64 / 60.0;
            assert_eq!(
                b.push(k, &frame(0.1 * k as f32, t), 10.0 + t + 0.005),
                Push::Accepted
            );
        }
        b
    }

    #[test]
    fn interpolation_is_slerp_closed_form() {
        // Rotations about one axis slerp to the linear blend of the angles:
        // halfway between 0.2 and 1.0 rad is 0.6 rad; the root blends linearly.
        let mut out = empty_pose();
        interpolate(&pose(0.2, 0.0), &pose(1.0, 2.0), 0.5, &mut out);
        assert!((angle_of(out.local_rotations[0]) - 0.6).abs() < 1e-6);
        assert!((out.root_translation.x - 1.0).abs() < 1e-6);
        // At u = 0.25 between 0.2 and 1.0: 0.4 rad.
        interpolate(&pose(0.2, 0.0), &pose(1.0, 2.0), 0.25, &mut out);
        assert!((angle_of(out.local_rotations[0]) - 0.4).abs() < 1e-6);
        // q and −q are the same rotation: the shortest arc from 0.2 rad to
        // −(rotation 1.0) is still through 0.6 rad, not the long way round.
        let mut b = pose(1.0, 2.0);
        b.local_rotations[0] = -b.local_rotations[0];
        interpolate(&pose(0.2, 0.0), &b, 0.5, &mut out);
        let q = out.local_rotations[0];
        let q = if q.w < 0.0 { -q } else { q };
        assert!((angle_of(q) - 0.6).abs() < 1e-6, "{}", angle_of(q));
    }

    #[test]
    fn in_order_frames_play_out_delay_behind_interpolated() {
        let mut b = fed(30);
        // Offset = 10.005 s (every frame 5 ms late); Δ = 16.7 ms, J = 0, so
        // delay = max(0.1, 2·Δ) = 0.1 s. At receiver time 10.005 + 0.4 + 0.1
        // the playout is at performer time 0.4 s = frame 24 exactly; 1/120 s
        // later it is halfway between frames 24 and 25: angle 2.45 rad.
        assert!((b.offset_s() - 10.005).abs() < 1e-9);
        assert!((b.delay_s() - 0.1).abs() < 1e-9);
        let mut out = frame(0.0, 0.0);
        let now = 10.005 + 0.1 + 0.4 + 1.0 / 120.0;
        assert_eq!(b.sample(now, &mut out), Playout::Live);
        assert!((out.time_s - (0.4 + 1.0 / 120.0)).abs() < 1e-9);
        assert!((angle_of(out.local_rotations_first()) - 2.45).abs() < 1e-4);
        // Frames before 24 are released: 24..29 stay.
        assert_eq!(b.stats().buffered, 6);
        assert_eq!(b.stats().accepted, 30);
    }

    trait First {
        fn local_rotations_first(&self) -> Quat;
    }
    impl First for PerformerFrame {
        fn local_rotations_first(&self) -> Quat {
            self.pose.local_rotations[0]
        }
    }

    #[test]
    fn before_the_first_frame_it_buffers_holding_the_first_pose() {
        let mut b = fed(1);
        let mut out = frame(9.0, 9.0);
        // Right after arrival the playout is 100 ms before frame 0.
        assert_eq!(b.sample(10.005, &mut out), Playout::Buffering);
        assert_eq!(out.time_s, 0.0);
        assert!(angle_of(out.local_rotations_first()).abs() < 1e-6);
        assert_eq!(JitterBuffer::new().sample(0.0, &mut out), Playout::Empty);
    }

    #[test]
    fn duplicates_and_late_frames_are_dropped_reordered_inserted() {
        let mut b = JitterBuffer::new();
        let mut out = frame(0.0, 0.0);
        for k in [0u16, 1, 2, 4] {
            let t = k as f64 / 60.0;
            assert_eq!(
                b.push(k, &frame(0.1 * k as f32, t), 10.0 + t),
                Push::Accepted
            );
        }
        // The newest again, and a buffered one again: duplicates.
        assert_eq!(b.push(4, &frame(0.4, 4.0 / 60.0), 10.1), Push::Duplicate);
        assert_eq!(b.push(1, &frame(0.1, 1.0 / 60.0), 10.1), Push::Duplicate);
        // Frame 3 comes after 4 but is still ahead of the playout: inserted
        // between 2 and 4.
        assert_eq!(b.push(3, &frame(0.3, 3.0 / 60.0), 10.07), Push::Accepted);
        assert_eq!(b.stats().reordered, 1);
        // Play out to performer time 2.5/60: between frames 2 and 3 (so 3
        // sits in order): angle 0.25.
        let now = 10.0 + 0.1 + 2.5 / 60.0;
        assert_eq!(b.sample(now, &mut out), Playout::Live);
        assert!((angle_of(out.local_rotations_first()) - 0.25).abs() < 1e-4);
        // A frame from before the playout time is late, whatever its seq.
        assert_eq!(b.push(100, &frame(1.0, 2.0 / 60.0), 10.2), Push::Late);
        let s = b.stats();
        assert_eq!((s.accepted, s.duplicate, s.late), (5, 2, 1));
    }

    #[test]
    fn wrapped_sequence_numbers_stay_in_order() {
        // 65534, 65535, 0, 1: each newer than the one before (seq_delta).
        let mut b = JitterBuffer::new();
        for (i, seq) in [65534u16, 65535, 0, 1].into_iter().enumerate() {
            let t = i as f64 / 60.0;
            assert_eq!(
                b.push(seq, &frame(0.1 * i as f32, t), 5.0 + t),
                Push::Accepted
            );
        }
        assert_eq!(b.stats().reordered, 0);
        // 65535 again after the wrap is a duplicate (still buffered).
        assert_eq!(b.push(65535, &frame(0.1, 1.0 / 60.0), 5.1), Push::Duplicate);
        // A genuinely old one from before the wrap, not buffered: counted
        // reordered if ahead of the playout (nothing sampled yet), so it is
        // inserted at its time.
        assert_eq!(
            b.push(65533, &frame(-0.1, -1.0 / 60.0), 5.1),
            Push::Accepted
        );
        assert_eq!(b.stats().reordered, 1);
    }

    #[test]
    fn a_gap_stalls_holding_the_newest_pose_then_recovers() {
        let mut b = fed(10); // frames 0..9, newest at performer time 0.15 s
        let mut out = frame(0.0, 0.0);
        // Receiver time 10.005 + 0.1 + 0.145 plays between frames 8 and 9: live.
        assert_eq!(b.sample(10.25, &mut out), Playout::Live);
        // Half a second later nothing came: stalled, holding frame 9's pose.
        assert_eq!(b.sample(10.755, &mut out), Playout::Stalled);
        assert!((angle_of(out.local_rotations_first()) - 0.9).abs() < 1e-5);
        assert_eq!(out.time_s, 9.0 / 60.0);
        // The performer resumes at performer time 0.6 s (frames 36, 37...),
        // arriving 5 ms after they were made again.
        for k in 36u16..40 {
            let t = k as f64 / 60.0;
            b.push(k, &frame(0.1 * k as f32, t), 10.005 + t);
        }
        // Δ grew (one 0.45 s interval in the mean: Δ = 16.7 + (450 − 16.7)/16
        // = 43.8 ms, then decays to 38.8 ms over frames 37..39), so 2Δ stays
        // under 100 ms and the delay is still 100 ms; 60 ms after frame 39
        // arrives the playout is at 0.65 + 0.06 − 0.1 = 0.61 s, between
        // frames 36 and 37: live again, 60 % of the way (angle 3.66 rad).
        assert!((b.delay_s() - 0.1).abs() < 1e-12);
        let now = 10.005 + 39.0 / 60.0 + 0.06;
        assert_eq!(b.sample(now, &mut out), Playout::Live);
        assert!((out.time_s - 0.61).abs() < 1e-9);
        assert!((angle_of(out.local_rotations_first()) - 3.66).abs() < 1e-4);
    }

    #[test]
    fn jitter_raises_the_delay() {
        // Frames every 10 ms that alternate 0 and 40 ms late: |D| = 40 ms
        // every frame, so J → 40 ms and delay → 2·10 + 4·40 = 180 ms.
        let mut b = JitterBuffer::new();
        for k in 0..200u16 {
            let t = k as f64 * 0.01;
            let late = if k % 2 == 0 { 0.0 } else { 0.04 };
            b.push(k, &frame(0.0, t), t + late);
        }
        let s = b.stats();
        assert!((s.jitter_ms - 40.0).abs() < 0.1, "{s:?}");
        assert!((s.delay_ms - 180.0).abs() < 0.5, "{s:?}");
        assert!(b.offset_s().abs() < 1e-9, "fastest path is 0 late");
    }

    #[test]
    fn sender_numbers_stamps_and_remembers() {
        let mut s = Sender::new();
        s.start(1000.0);
        let h = s
            .hello(&Hello::avatar(&crate::remote::AvatarDescription {
                asset: "a".into(),
                joint_names: vec![],
            }))
            .unwrap()
            .to_vec();
        assert_eq!(Frame::read(&h).unwrap().seq, 0);
        let f = s
            .frame(&pose(0.2, 0.0), Tracking::ALL, 1500.0)
            .unwrap()
            .to_vec();
        let f = Frame::read(&f).unwrap();
        assert_eq!(f.seq, 1);
        let Message::Performer(p) = f.message else {
            panic!()
        };
        assert_eq!(p.time_s, 0.5, "(1500 − 1000) ms after the start");
        s.frame(&pose(1.0, 2.0), Tracking::ALL, 2500.0).unwrap();
        assert_eq!(s.sent(), 3);
        // Halfway between the two frames: 0.6 rad (as the closed-form test).
        let mut out = empty_pose();
        assert!(s.pose_at(1.0, &mut out));
        assert!((angle_of(out.local_rotations[0]) - 0.6).abs() < 1e-6);
        assert!(!s.pose_at(0.4, &mut out) && !s.pose_at(1.6, &mut out));
    }
}

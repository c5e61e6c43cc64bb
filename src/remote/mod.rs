//! The remote-view wire format: compact, versioned binary frames that carry
//! a performer's motion (or an already retargeted avatar pose) from the
//! performer's page through the relay (`selftouch serve`) to viewers.
//!
//! Pure: no async runtime, no network; [`Frame::write`] / [`Frame::read`]
//! and the allocation-free [`validate`] and [`read_pose`].
//!
//! # Stream
//! One WebSocket binary message is one frame. A publisher sends a
//! [`Kind::Hello`] frame first (the performer calibration, so each viewer
//! retargets onto an avatar of its own choice — the egocentric
//! representation is morphology-independent; with the performer skeleton
//! too ([`PerformerDescription`]) for viewers that have no copy of it, as
//! the page's remote view — or an [`AvatarDescription`] for avatar poses),
//! then pose frames. [`stream`] has both ends: the sender's numbering and
//! the viewer's jitter buffer. The relay keeps the latest hello per
//! room and sends it to each new viewer before any pose.
//!
//! # Layout (all integers and floats little-endian)
//! Common header, 6 bytes:
//!
//! | byte | size | field                                                   |
//! |------|------|---------------------------------------------------------|
//! | 0    | 2    | magic `"ST"` (`0x53 0x54`)                              |
//! | 2    | 1    | wire version, [`WIRE_VERSION`] = 1                      |
//! | 3    | 1    | kind: 1 hello, 2 performer frame, 3 avatar pose         |
//! | 4    | 2    | sequence number, u16, wraps 65535 → 0 ([`seq_delta`])   |
//!
//! Hello (kind 1), `12 + n` bytes:
//!
//! | byte | size | field                                                    |
//! |------|------|----------------------------------------------------------|
//! | 6    | 1    | subject: 1 performer calibration JSON, 2 avatar description JSON, 3 performer skeleton + calibration JSON ([`PerformerDescription`]) |
//! | 7    | 1    | reserved, 0                                              |
//! | 8    | 4    | `n`, JSON length in bytes, u32 (must equal what follows) |
//! | 12   | n    | UTF-8 JSON: a `selftouch-calibration` document (subject 1), `{"asset": "...", "joint_names": [...]}` (subject 2) or `{"skeleton": {...}, "calibration": {...}, "epoch_unix_ms": ...}` (subject 3) |
//!
//! Performer frame (kind 2) and avatar pose (kind 3), `30 + 6·N` bytes:
//!
//! | byte | size | field                                                    |
//! |------|------|----------------------------------------------------------|
//! | 6    | 8    | time, seconds, f64, finite                               |
//! | 14   | 1    | tracking bits (kind 2): 0 left hand, 1 right hand, 2 left fingers, 3 right fingers, 4 left foot, 5 right foot, 6 head; bit 7 reserved 0. Kind 3: 0 |
//! | 15   | 1    | reserved, 0                                              |
//! | 16   | 2    | `N`, joint count, u16, ≤ [`MAX_JOINTS`] = 1024 (fewer than the skeleton's: trailing joints missing) |
//! | 18   | 12   | root translation x, y, z, f32, metres, finite            |
//! | 30   | 6·N  | local rotations, joint order of the hello, 48-bit smallest-three each ([`quat`]) |
//!
//! A 55-bone humanoid frame is 360 bytes (32 KB/s at 90 Hz).
//!
//! # Precision
//! Rotations: 15 bits per kept component, step 4.3·10⁻⁵; the worst angular
//! error measured over 250 000 random and adversarial unit quaternions is
//! printed by `quat::tests::worst_angular_error_is_bounded`: 1.49·10⁻⁴ rad
//! (0.0085°), at the analytic bound (see [`quat`]); the test asserts
//! < 1.6·10⁻⁴ rad. Root translation and time
//! are not quantised (f32 metres, f64 seconds).
//!
//! # Sequence numbers and time
//! `seq` increments by one per frame sent (hello included) and wraps; a
//! receiver keeps the newest seen and drops a frame with
//! `seq_delta(seq, newest) <= 0` (late or duplicated). Gaps are lost frames
//! (the relay drops frames for slow viewers on purpose). `time` is the
//! performer clock of the frame, seconds since the stream's start, for
//! interpolation (a jitter buffer sorts by it).
//!
//! # Errors
//! A malformed frame gives an [`Error`](crate::Error) of kind `Parse`
//! (`Unsupported` for another wire version) with context `remote frame byte
//! N`: truncated, bad magic, bad version, unknown kind or hello subject,
//! reserved bits set, a count that disagrees with the size, a non-finite
//! time or root, an invalid rotation code, JSON that is not UTF-8.

pub mod quat;
pub mod stream;
mod wire;

pub use wire::{
    read_pose, seq_delta, tracking_of_frame, validate, AvatarDescription, AvatarFrame, Frame,
    Header, Hello, HelloSubject, Kind, Message, PerformerDescription, HEADER_BYTES,
    HELLO_FIXED_BYTES, MAGIC, MAX_JOINTS, POSE_FIXED_BYTES, WIRE_VERSION,
};

#[cfg(test)]
mod tests;

#[cfg(test)]
pub(crate) mod test_rng {
    use glam::Quat;

    /// A small deterministic generator (xorshift64*), so the test is
    /// reproducible without a dependency.
    pub(crate) struct Rng(pub u64);
    impl Rng {
        pub fn next_u64(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }
        /// Uniform in [-1, 1).
        pub fn unit(&mut self) -> f32 {
            (self.next_u64() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        }
        /// A uniformly distributed unit quaternion (rejection in the 4-ball).
        pub fn quat(&mut self) -> Quat {
            loop {
                let v = [self.unit(), self.unit(), self.unit(), self.unit()];
                let n2: f32 = v.iter().map(|x| x * x).sum();
                if n2 > 1e-4 && n2 <= 1.0 {
                    return Quat::from_array(v).normalize();
                }
            }
        }
    }
}

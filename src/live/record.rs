//! Recorded live sessions: the raw XR samples with their timestamps plus
//! the performer calibration, in a versioned binary take file; replay
//! (bit-identical performer frames) and export to BVH and VRMA.
//!
//! # Format `selftouch-live-take`, version 2 (all numbers little-endian)
//! | bytes | content |
//! |---|---|
//! | 8 | magic `STLIVE\0\0` |
//! | 4 | `u32` version = 2 (version 1 is read too) |
//! | 4 | `u32` length `L` of the calibration JSON |
//! | L | [`PerformerCalibration`] as UTF-8 JSON ([`PerformerCalibration::to_json`]) |
//! | 4 | `u32` sample count `N` |
//! | N × 1712 | samples (1696 in version 1) |
//!
//! One sample, 1712 bytes: `f64` time (s); `u8` flags (bit 0 head tracked,
//! bit 1 left grip present, bit 2 right grip present, bit 3 left hand
//! tracked, bit 4 right hand tracked; other bits must be 0); 3 zero bytes;
//! head pose, left grip, right grip (each 7 `f32`: position x y z,
//! orientation x y z w; an absent grip is written as zeros); the
//! controller buttons, 4 `f32`: left trigger, left squeeze, right trigger,
//! right squeeze (not in version 1, where they read as 0); then per hand,
//! left then right, 25 × (position x y z, orientation x y z w, radius) `f32`
//! in `XRHandJoint` order. Floats are stored bit for bit (NaN included:
//! replay must see exactly what the runtime gave). The file ends after the
//! last sample; trailing bytes are an error.

use glam::{Quat, Vec3};

use super::calibration::PerformerCalibration;
use super::estimate::Estimator;
use super::xr::{XrHand, XrPose, XrSample, HAND_JOINT_COUNT};
use crate::error::{Error, Result};
use crate::io::bvh;
use crate::io::gltf_write::write_vrma;
use crate::solve::PerformerFrame;
use crate::{SourceFormat, Take};

/// File magic.
pub const MAGIC: &[u8; 8] = b"STLIVE\0\0";
/// Format version written (versions 1 and 2 are read).
pub const VERSION: u32 = 2;
/// Bytes per sample of a version-1 file (no controller buttons).
pub const SAMPLE_BYTES_V1: usize = 8 + 4 + 3 * 7 * 4 + 2 * HAND_JOINT_COUNT * 8 * 4;
/// Bytes per sample (version 2: the four button values added).
pub const SAMPLE_BYTES: usize = SAMPLE_BYTES_V1 + 4 * 4;

/// A recorded live session.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveTake {
    /// The performer calibration in force while recording.
    pub calibration: PerformerCalibration,
    /// The raw samples, in order.
    pub samples: Vec<XrSample>,
}

fn put_f32s(out: &mut Vec<u8>, v: &[f32]) {
    for x in v {
        out.extend_from_slice(&x.to_bits().to_le_bytes());
    }
}

fn pose_f32(p: &XrPose) -> [f32; 7] {
    let (t, q) = (p.position, p.orientation);
    [t.x, t.y, t.z, q.x, q.y, q.z, q.w]
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    sample: Option<usize>,
}

impl Reader<'_> {
    fn where_(&self) -> String {
        match self.sample {
            Some(i) => format!("live take byte {} (sample {i})", self.at),
            None => format!("live take byte {}", self.at),
        }
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&[u8]> {
        if self.bytes.len() - self.at < n {
            return Err(Error::parse(
                self.where_(),
                format!(
                    "file ends inside {what} ({} of {n} bytes left)",
                    self.bytes.len() - self.at
                ),
            ));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self, what: &str) -> Result<u32> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f32(&mut self, what: &str) -> Result<f32> {
        Ok(f32::from_bits(self.u32(what)?))
    }
    fn pose(&mut self, what: &str) -> Result<XrPose> {
        let mut v = [0.0; 7];
        for x in v.iter_mut() {
            *x = self.f32(what)?;
        }
        Ok(XrPose {
            position: Vec3::new(v[0], v[1], v[2]),
            orientation: Quat::from_xyzw(v[3], v[4], v[5], v[6]),
        })
    }
}

impl LiveTake {
    /// The file bytes (see the module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let json = self.calibration.to_json();
        let mut out = Vec::with_capacity(24 + json.len() + self.samples.len() * SAMPLE_BYTES);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(json.as_bytes());
        out.extend_from_slice(&(self.samples.len() as u32).to_le_bytes());
        for s in &self.samples {
            out.extend_from_slice(&s.time_s.to_bits().to_le_bytes());
            let flags = u8::from(s.head_tracked)
                | u8::from(s.grips[0].is_some()) << 1
                | u8::from(s.grips[1].is_some()) << 2
                | u8::from(s.hands[0].tracked) << 3
                | u8::from(s.hands[1].tracked) << 4;
            out.extend_from_slice(&[flags, 0, 0, 0]);
            put_f32s(&mut out, &pose_f32(&s.head));
            for g in &s.grips {
                put_f32s(&mut out, &g.map_or([0.0; 7], |g| pose_f32(&g)));
            }
            put_f32s(
                &mut out,
                &[
                    s.buttons[0][0],
                    s.buttons[0][1],
                    s.buttons[1][0],
                    s.buttons[1][1],
                ],
            );
            for h in &s.hands {
                for j in 0..HAND_JOINT_COUNT {
                    let (p, q) = (h.positions[j], h.orientations[j]);
                    put_f32s(&mut out, &[p.x, p.y, p.z, q.x, q.y, q.z, q.w, h.radii[j]]);
                }
            }
        }
        debug_assert_eq!(
            out.len(),
            8 + 4 + 4 + json.len() + 4 + self.samples.len() * SAMPLE_BYTES
        );
        out
    }

    /// Reads a take file. Errors (never panics) name the byte offset and
    /// sample: wrong magic, another version, a bad calibration, a sample
    /// count that does not match the length, unknown flag bits, trailing
    /// bytes.
    pub fn read(bytes: &[u8]) -> Result<LiveTake> {
        let mut r = Reader {
            bytes,
            at: 0,
            sample: None,
        };
        if r.take(8, "the magic")? != MAGIC {
            return Err(Error::parse(
                "live take byte 0",
                "not a selftouch live take (bad magic)",
            ));
        }
        let version = r.u32("the version")?;
        if version != 1 && version != VERSION {
            return Err(Error::unsupported(
                "live take byte 8",
                format!("format version {version} (this build reads versions 1 and {VERSION})"),
            ));
        }
        let sample_bytes = if version == 1 {
            SAMPLE_BYTES_V1
        } else {
            SAMPLE_BYTES
        };
        let len = r.u32("the calibration length")? as usize;
        let at = r.at;
        let json = r.take(len, "the calibration")?;
        let text = std::str::from_utf8(json).map_err(|e| {
            Error::parse(
                format!("live take byte {at}"),
                format!("calibration is not UTF-8: {e}"),
            )
        })?;
        let calibration = PerformerCalibration::from_json(text).map_err(|e| {
            Error::parse(format!("live take byte {at} (calibration)"), e.to_string())
        })?;
        let n = r.u32("the sample count")? as usize;
        let left = bytes.len() - r.at;
        if left != n.saturating_mul(sample_bytes) {
            return Err(Error::parse(
                r.where_(),
                format!(
                    "{n} samples need {} bytes, {left} remain",
                    n.saturating_mul(sample_bytes)
                ),
            ));
        }
        let mut samples = Vec::with_capacity(n);
        for i in 0..n {
            r.sample = Some(i);
            let t = r.take(8, "the time")?;
            let time_s = f64::from_bits(u64::from_le_bytes(t.try_into().expect("8 bytes")));
            let f = r.u32("the flags")?.to_le_bytes();
            if f[0] & !0x1f != 0 || f[1..] != [0, 0, 0] {
                r.at -= 4;
                return Err(Error::parse(
                    r.where_(),
                    format!("unknown flag bits {:#04x}", f[0]),
                ));
            }
            let flags = f[0];
            let head = r.pose("the head pose")?;
            let gl = r.pose("the left grip")?;
            let gr = r.pose("the right grip")?;
            let mut buttons = [[0.0; 2]; 2];
            if version >= 2 {
                for b in buttons.iter_mut().flatten() {
                    *b = r.f32("the controller buttons")?;
                }
            }
            let mut hands = [XrHand::untracked(), XrHand::untracked()];
            for (k, h) in hands.iter_mut().enumerate() {
                h.tracked = flags & (1 << (3 + k)) != 0;
                for j in 0..HAND_JOINT_COUNT {
                    let mut v = [0.0; 8];
                    for x in v.iter_mut() {
                        *x = r.f32("a hand joint")?;
                    }
                    h.positions[j] = Vec3::new(v[0], v[1], v[2]);
                    h.orientations[j] = Quat::from_xyzw(v[3], v[4], v[5], v[6]);
                    h.radii[j] = v[7];
                }
            }
            samples.push(XrSample {
                time_s,
                head,
                head_tracked: flags & 1 != 0,
                grips: [
                    (flags & 2 != 0).then_some(gl),
                    (flags & 4 != 0).then_some(gr),
                ],
                buttons,
                hands,
            });
        }
        Ok(LiveTake {
            calibration,
            samples,
        })
    }

    /// The estimator this take replays through (its calibration's body).
    pub fn estimator(&self) -> Result<Estimator> {
        Ok(Estimator::new(self.calibration.body()?))
    }

    /// Replays the samples through a fresh [`Estimator`]: the performer
    /// frames a live session with the same calibration produced.
    pub fn replay(&self) -> Result<Vec<PerformerFrame>> {
        let mut e = self.estimator()?;
        Ok(self
            .samples
            .iter()
            .map(|s| e.estimate(s).frame.clone())
            .collect())
    }

    /// The replayed motion as a [`Take`] sampled at `fps` from the first
    /// sample's time: each output frame is the last performer frame at or
    /// before its time (no interpolation). Errors when `fps` is not
    /// positive or there are no samples.
    pub fn to_take(&self, name: &str, fps: f32) -> Result<Take> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(Error::invalid(
                "live take export",
                format!("frame rate {fps} is not positive"),
            ));
        }
        let frames = self.replay()?;
        let (Some(first), Some(last)) = (frames.first(), frames.last()) else {
            return Err(Error::invalid(
                "live take export",
                "the take has no samples",
            ));
        };
        let body = self.calibration.body()?;
        let dt = 1.0 / fps as f64;
        let count = ((last.time_s - first.time_s) / dt).floor() as usize + 1;
        let mut out = Vec::with_capacity(count);
        let mut k = 0;
        for i in 0..count {
            let t = first.time_s + i as f64 * dt;
            while k + 1 < frames.len() && frames[k + 1].time_s <= t + 1e-9 {
                k += 1;
            }
            out.push(frames[k].pose.clone());
        }
        Ok(Take {
            name: name.to_string(),
            format: SourceFormat::Generated,
            humanoid_hints: crate::skeleton::HumanBone::ALL
                .iter()
                .map(|b| (*b, body.joint(*b)))
                .collect(),
            skeleton: body.skeleton,
            frame_time_s: 1.0 / fps,
            frames: out,
            warnings: Vec::new(),
        })
    }

    /// BVH text (metres) of [`LiveTake::to_take`].
    pub fn to_bvh(&self, name: &str, fps: f32) -> Result<String> {
        Ok(bvh::write(&self.to_take(name, fps)?))
    }

    /// VRM Animation (`.vrma`) bytes of [`LiveTake::to_take`].
    pub fn to_vrma(&self, name: &str, fps: f32) -> Result<Vec<u8>> {
        let take = self.to_take(name, fps)?;
        let body = self.calibration.body()?;
        write_vrma(&take, &body.map)
    }
}

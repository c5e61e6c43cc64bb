//! Assembling VMC frames from OSC packets: per-bone latest values, a frame
//! emitted on `/VMC/Ext/OK` (or, from senders that never send it, at the end
//! of each top-level bundle once [`BUNDLES_BEFORE_FALLBACK`] bundles came
//! without one).
//!
//! Messages read (VMC protocol, Marionette side,
//! <https://protocol.vmc.info/english>, "Performer → Marionette"):
//! - `/VMC/Ext/Root/Pos (s)name (f)px py pz (f)qx qy qz qw [(f)sx sy sz (f)ox oy oz]`:
//!   the avatar root's pose (v2.1 adds scale and offset; scale is applied to
//!   the hips offset, the offset is ignored);
//! - `/VMC/Ext/Bone/Pos (s)name (f)px py pz (f)qx qy qz qw`: a humanoid
//!   bone's *local* position and rotation (relative to its humanoid parent),
//!   Unity bone name, Unity coordinates;
//! - `/VMC/Ext/OK (i)loaded [(i)calibration state (i)calibration mode] [(i)tracking status]`:
//!   the end of a frame; `tracking status` 0 means the sender lost tracking;
//! - `/VMC/Ext/T (f)time`: the sender's time, seconds.
//!
//! Other `/VMC/…` messages (blend shapes, trackers, HMD, camera, …) are
//! counted and ignored. Malformed packets are dropped whole (nothing of
//! them is applied) and returned as errors; bad values inside a well-formed
//! packet (unknown bones, NaN, zero quaternions, missing arguments) become
//! [`Warning`]s naming the message and the bone, and the previous value is
//! kept.

use glam::{Quat, Vec3};

use super::bones::{from_unity_name, position_from_unity, rotation_from_unity};
use super::osc::{decode_packet, OscArg, OscEvent, OscMessage};
use crate::error::{Result, Warning};
use crate::skeleton::HUMAN_BONE_COUNT;

/// Address of the root pose message.
pub const ADDR_ROOT: &str = "/VMC/Ext/Root/Pos";
/// Address of the bone pose message.
pub const ADDR_BONE: &str = "/VMC/Ext/Bone/Pos";
/// Address of the frame-end / status message.
pub const ADDR_OK: &str = "/VMC/Ext/OK";
/// Address of the time message.
pub const ADDR_TIME: &str = "/VMC/Ext/T";
/// The port VMC Marionettes (receivers) conventionally listen on.
pub const DEFAULT_PORT: u16 = 39539;

/// A sender that has sent this many top-level bundles and no `/VMC/Ext/OK`
/// is taken to end its frames with its bundles (the spec has every frame end
/// with OK; a frame split over several bundles must not be emitted half
/// done, so bundle ends count only after this many).
pub const BUNDLES_BEFORE_FALLBACK: u32 = 8;

/// Most warnings kept between two [`VmcAssembler::take_warnings`] (the rest
/// are counted in [`VmcStats::warnings_dropped`]): a hostile stream cannot
/// grow memory.
pub const MAX_WARNINGS: usize = 64;

/// A bone's pose as VMC sent it, converted to right-handed coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VmcBonePose {
    /// Local position relative to the humanoid parent (for `Hips`, relative
    /// to the avatar root), metres, right-handed.
    pub position_m: Vec3,
    /// Local rotation relative to the humanoid parent, unit quaternion,
    /// right-handed; identity = the sender's (normalised VRM) T-pose.
    pub rotation: Quat,
}

/// The avatar root's pose (`/VMC/Ext/Root/Pos`), right-handed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VmcRootPose {
    /// World position of the root, metres.
    pub position_m: Vec3,
    /// World rotation of the root (unit).
    pub rotation: Quat,
    /// Scale (v2.1; `Vec3::ONE` when not sent).
    pub scale: Vec3,
}

impl Default for VmcRootPose {
    fn default() -> Self {
        Self {
            position_m: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        }
    }
}

/// The sender's status from `/VMC/Ext/OK`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct VmcStatus {
    /// Whether the sender has an avatar loaded (`loaded` = 1).
    pub loaded: bool,
    /// Calibration state (v2.5: 0 uncalibrated, 1 waiting, 2 calibrating, 3 calibrated), if sent.
    pub calibration_state: Option<i32>,
    /// Calibration mode (v2.5), if sent.
    pub calibration_mode: Option<i32>,
    /// Tracking status (v2.7: 0 lost, 1 good), if sent.
    pub tracking_ok: Option<bool>,
}

/// The latest state of a VMC stream: one entry per humanoid bone.
#[derive(Clone, Debug, PartialEq)]
pub struct VmcFrame {
    /// Per [`crate::HumanBone`] (index order of `HumanBone::ALL`), the latest
    /// pose received, `None` if the sender never sent that bone.
    pub bones: [Option<VmcBonePose>; HUMAN_BONE_COUNT],
    /// The root pose, if received.
    pub root: Option<VmcRootPose>,
    /// The sender's time (`/VMC/Ext/T`), seconds, if received.
    pub time_s: Option<f64>,
    /// The sender's last status, if received.
    pub status: Option<VmcStatus>,
    /// Number of frames emitted before this one (0 for the first).
    pub sequence: u64,
}

impl Default for VmcFrame {
    fn default() -> Self {
        Self {
            bones: [None; HUMAN_BONE_COUNT],
            root: None,
            time_s: None,
            status: None,
            sequence: 0,
        }
    }
}

/// Counters of what a [`VmcAssembler`] has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct VmcStats {
    /// Packets given to [`VmcAssembler::push_packet`].
    pub packets: u64,
    /// Packets dropped as malformed.
    pub bad_packets: u64,
    /// Messages read from good packets.
    pub messages: u64,
    /// Frames emitted.
    pub frames: u64,
    /// Bone messages naming a bone that is not a Unity humanoid bone.
    pub unknown_bones: u64,
    /// Messages with bad values (NaN, too few arguments, zero quaternion).
    pub bad_values: u64,
    /// `/VMC/…` messages this reader does not use (blend shapes, trackers…).
    pub ignored: u64,
    /// Warnings not kept because [`MAX_WARNINGS`] were pending.
    pub warnings_dropped: u64,
}

/// Turns a stream of OSC packets into [`VmcFrame`]s. Pure (no I/O).
#[derive(Clone, Debug, Default)]
pub struct VmcAssembler {
    frame: VmcFrame,
    /// Something changed since the last emitted frame.
    dirty: bool,
    /// The sender sends `/VMC/Ext/OK`: from then on only OK ends a frame.
    seen_ok: bool,
    /// Top-level bundles ended before any OK was seen.
    bundles_without_ok: u32,
    warnings: Vec<Warning>,
    /// Names already warned about (capped), so a stream does not repeat them.
    warned: Vec<String>,
    stats: VmcStats,
}

fn finite_args(m: &OscMessage<'_>, from: usize, n: usize) -> Option<Vec<f32>> {
    let v: Option<Vec<f32>> = m
        .args
        .get(from..from + n)?
        .iter()
        .map(OscArg::as_f32)
        .collect();
    v.filter(|v| v.iter().all(|x| x.is_finite()))
}

impl VmcAssembler {
    /// A fresh assembler (no bone known).
    pub fn new() -> Self {
        Self::default()
    }

    /// The current state (latest value of every bone).
    pub fn current(&self) -> &VmcFrame {
        &self.frame
    }

    /// Counters.
    pub fn stats(&self) -> VmcStats {
        self.stats
    }

    /// Takes the pending warnings (at most [`MAX_WARNINGS`]).
    pub fn take_warnings(&mut self) -> Vec<Warning> {
        std::mem::take(&mut self.warnings)
    }

    fn warn(&mut self, key: &str, context: String, message: String) {
        if self.warned.iter().any(|k| k == key) {
            return;
        }
        if self.warned.len() < 256 {
            self.warned.push(key.to_string());
        }
        if self.warnings.len() < MAX_WARNINGS {
            self.warnings.push(Warning::new(context, message));
        } else {
            self.stats.warnings_dropped += 1;
        }
    }

    /// Reads one packet (one UDP datagram); calls `on_frame` for every frame
    /// it completes (usually 0 or 1).
    ///
    /// A malformed packet changes nothing and returns the decoder's error
    /// (its context names the byte offset). Never panics.
    pub fn push_packet(&mut self, bytes: &[u8], mut on_frame: impl FnMut(&VmcFrame)) -> Result<()> {
        self.stats.packets += 1;
        let mut events = Vec::new();
        if let Err(e) = decode_packet(bytes, |e| events.push(e)) {
            self.stats.bad_packets += 1;
            return Err(e);
        }
        for e in events {
            match e {
                OscEvent::Message(m) => {
                    self.stats.messages += 1;
                    if self.apply(&m) {
                        self.emit(&mut on_frame);
                    }
                }
                OscEvent::BundleEnd { depth: 1 } if !self.seen_ok => {
                    self.bundles_without_ok = self.bundles_without_ok.saturating_add(1);
                    if self.bundles_without_ok == BUNDLES_BEFORE_FALLBACK {
                        self.warn(
                            "no OK",
                            "VMC stream".into(),
                            format!("no /VMC/Ext/OK in {BUNDLES_BEFORE_FALLBACK} bundles: frames now end at each bundle's end"),
                        );
                    }
                    if self.bundles_without_ok >= BUNDLES_BEFORE_FALLBACK && self.dirty {
                        self.emit(&mut on_frame)
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn emit(&mut self, on_frame: &mut impl FnMut(&VmcFrame)) {
        on_frame(&self.frame);
        self.stats.frames += 1;
        self.frame.sequence += 1;
        self.dirty = false;
    }

    /// Applies one message; true when it ends a frame.
    fn apply(&mut self, m: &OscMessage<'_>) -> bool {
        match m.address {
            ADDR_BONE => {
                self.bone(m);
                false
            }
            ADDR_ROOT => {
                self.root(m);
                false
            }
            ADDR_TIME => {
                match m
                    .args
                    .first()
                    .and_then(OscArg::as_f32)
                    .filter(|t| t.is_finite())
                {
                    Some(t) => {
                        self.frame.time_s = Some(t as f64);
                        self.dirty = true;
                    }
                    None => self.bad_value(m, "", "expected one finite time in seconds".into()),
                }
                false
            }
            ADDR_OK => {
                let int = |k: usize| m.args.get(k).and_then(OscArg::as_i32);
                let Some(loaded) = int(0) else {
                    self.bad_value(m, "", "expected (i)loaded".into());
                    return false;
                };
                self.frame.status = Some(VmcStatus {
                    loaded: loaded != 0,
                    calibration_state: int(1),
                    calibration_mode: int(2),
                    tracking_ok: int(3).map(|t| t != 0),
                });
                self.seen_ok = true;
                true
            }
            a if a.starts_with("/VMC/") => {
                self.stats.ignored += 1;
                false
            }
            a => {
                self.stats.ignored += 1;
                let key = format!("address {a}");
                self.warn(
                    &key,
                    format!("VMC message '{a}'"),
                    "not a VMC address; ignored".into(),
                );
                false
            }
        }
    }

    fn bad_value(&mut self, m: &OscMessage<'_>, name: &str, what: String) {
        self.stats.bad_values += 1;
        let key = format!("{} {name} {what}", m.address);
        let ctx = if name.is_empty() {
            format!("VMC message '{}'", m.address)
        } else {
            format!("VMC message '{}' bone '{name}'", m.address)
        };
        self.warn(&key, ctx, format!("{what}; previous value kept"));
    }

    /// Position and normalised rotation from args `1..8`, or a warning.
    fn pose_args(&mut self, m: &OscMessage<'_>, name: &str) -> Option<(Vec3, Quat)> {
        let Some(v) = finite_args(m, 1, 7) else {
            let what = if m.args.len() < 8 {
                format!(
                    "expected a name and 7 numbers, got {} arguments",
                    m.args.len()
                )
            } else {
                "position or rotation is not 7 finite numbers (NaN, infinity or a non-number)"
                    .into()
            };
            self.bad_value(m, name, what);
            return None;
        };
        let q = Quat::from_xyzw(v[3], v[4], v[5], v[6]);
        let l = q.length();
        if !(l > 1e-3) || !l.is_finite() {
            self.bad_value(m, name, format!("rotation quaternion has length {l}"));
            return None;
        }
        Some((
            position_from_unity(Vec3::new(v[0], v[1], v[2])),
            rotation_from_unity(q / l),
        ))
    }

    fn bone(&mut self, m: &OscMessage<'_>) {
        let Some(name) = m.args.first().and_then(OscArg::as_str) else {
            self.bad_value(m, "", "first argument is not the bone name".into());
            return;
        };
        let Some(bone) = from_unity_name(name) else {
            self.stats.unknown_bones += 1;
            let key = format!("bone {name}");
            self.warn(
                &key,
                format!("VMC message '{}' bone '{name}'", m.address),
                "not a Unity humanoid bone name; ignored".into(),
            );
            return;
        };
        if let Some((position_m, rotation)) = self.pose_args(m, name) {
            self.frame.bones[bone.index()] = Some(VmcBonePose {
                position_m,
                rotation,
            });
            self.dirty = true;
        }
    }

    fn root(&mut self, m: &OscMessage<'_>) {
        let name = m.args.first().and_then(OscArg::as_str).unwrap_or("");
        let name = name.to_string();
        if let Some((position_m, rotation)) = self.pose_args(m, &name) {
            let scale = finite_args(m, 8, 3)
                .map(|s| Vec3::new(s[0], s[1], s[2]))
                .filter(|s| s.min_element() > 0.0)
                .unwrap_or(Vec3::ONE);
            self.frame.root = Some(VmcRootPose {
                position_m,
                rotation,
                scale,
            });
            self.dirty = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vmc::osc::OscWriter;

    fn hips_bundle(w: &mut OscWriter, y: f32, ok: bool) {
        w.clear();
        w.begin_bundle(1);
        let f = OscArg::Float;
        w.message(
            ADDR_BONE,
            &[
                OscArg::Str("Hips"),
                f(0.0),
                f(y),
                f(0.0),
                f(0.0),
                f(0.0),
                f(0.0),
                f(1.0),
            ],
        );
        if ok {
            w.message(ADDR_OK, &[OscArg::Int(1)]);
        }
        w.end_bundle();
    }

    #[test]
    fn without_ok_frames_end_at_bundles_only_after_the_fallback_count() {
        let mut w = OscWriter::new();
        let mut asm = VmcAssembler::new();
        let mut ys = Vec::new();
        for k in 0..10 {
            hips_bundle(&mut w, k as f32, false);
            asm.push_packet(w.bytes(), |f| ys.push(f.bones[0].unwrap().position_m.y))
                .unwrap();
        }
        // Bundles 8, 9 and 10 (y = 7, 8, 9) end frames.
        assert_eq!(ys, vec![7.0, 8.0, 9.0]);
        assert!(asm.take_warnings()[0].message.contains("no /VMC/Ext/OK"));
    }

    #[test]
    fn with_ok_only_ok_ends_frames() {
        let mut w = OscWriter::new();
        let mut asm = VmcAssembler::new();
        let mut n = 0;
        for k in 0..20 {
            // A frame split in two bundles, OK in the second.
            hips_bundle(&mut w, k as f32, k % 2 == 1);
            asm.push_packet(w.bytes(), |_| n += 1).unwrap();
        }
        assert_eq!(n, 10);
        assert!(asm.take_warnings().is_empty());
    }
}

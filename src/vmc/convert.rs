//! VMC frames ↔ poses: [`VmcPerformer`] turns a [`VmcFrame`] into the one
//! performer-frame type ([`PerformerFrame`]) on any humanoid performer
//! skeleton; [`VmcPoseEncoder`] turns an avatar's pose into VMC packets.
//!
//! # What VMC rotations mean
//! VMC senders (VirtualMotionCapture, XR Animator, SlimeVR, VSeeFace, …) run
//! a VRM model, which UniVRM loads *normalised*: every humanoid bone's rest
//! rotation is the identity and the rest pose is a T-pose facing +Z. A
//! `/VMC/Ext/Bone/Pos` rotation is therefore the bone's rotation relative to
//! that T-pose, in its humanoid parent's frame, which is exactly a
//! normalised local rotation of selftouch's canonical humanoid
//! ([`crate::skeleton::rest`]: canonical T-pose facing +Z, +Y up) once the
//! handedness is converted. So a VMC frame is a
//! [`CanonicalPose`], and
//! [`RestFrames::apply_canonical`] puts it on any performer rig, whatever
//! its own rest pose and joint axes.
//!
//! Assumptions, stated because a sender can break them: humanoid bones are
//! each other's direct children in the sender's model (intermediate
//! non-humanoid joints would carry rotations VMC does not send); a bone the
//! sender never sent keeps its rest (identity) rotation; the hips position
//! is `root · (scale ⊙ hips offset)`, in metres above the sender's floor.
//! Thumbs: the sender's thumb rest direction is its model's, and the
//! canonical one is `(±X + Z)/√2`; a different thumb rest shows up as a
//! constant thumb offset.

use glam::{Quat, Vec3};

use super::bones::{position_to_unity, rotation_to_unity, unity_name};
use super::osc::{OscArg, OscWriter, TIME_IMMEDIATELY};
use super::receive::{VmcFrame, ADDR_BONE, ADDR_OK, ADDR_ROOT, ADDR_TIME};
use crate::error::Result;
use crate::skeleton::rest::{CanonicalPose, RestFrames, RestScratch};
use crate::skeleton::{HumanBone, HumanoidMap, Pose, Side, Skeleton, HUMAN_BONE_COUNT};
use crate::solve::performer::{PerformerFrame, Tracking};

/// Puts VMC frames on a performer skeleton. Allocation-free per frame.
#[derive(Clone, Debug)]
pub struct VmcPerformer {
    skeleton: Skeleton,
    /// The lowest rest joint height, metres (the canonical pose's ground).
    ground_y: f32,
    rest: RestFrames,
    scratch: RestScratch,
    canonical: CanonicalPose,
}

impl VmcPerformer {
    /// A converter onto `skeleton` mapped by `map` (e.g. the generated
    /// `performer` skeleton, or a calibrated performer's).
    ///
    /// Errors (kind `Invalid`) as [`RestFrames::new`]: the map does not fit
    /// the skeleton or the hips are unmapped.
    pub fn new(skeleton: Skeleton, map: &HumanoidMap) -> Result<Self> {
        let rest = RestFrames::new(&skeleton, map)?;
        let mut canonical = CanonicalPose::t_pose(rest.rest_hips_height());
        canonical.present = vec![false; HUMAN_BONE_COUNT];
        Ok(Self {
            scratch: RestScratch::new(skeleton.len()),
            ground_y: lowest_joint_y(&skeleton),
            skeleton,
            rest,
            canonical,
        })
    }

    /// The performer skeleton the frames are posed on.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The last canonical pose built by [`VmcPerformer::frame_into`].
    pub fn canonical(&self) -> &CanonicalPose {
        &self.canonical
    }

    /// Writes into `out` the performer frame of `vmc`: the pose (one local
    /// rotation per joint of the performer skeleton and the root
    /// translation), tracking flags and time (the sender's `/VMC/Ext/T` if
    /// it sent one, else `fallback_time_s`).
    ///
    /// Tracking: a part is tracked when the sender has sent its bones (a
    /// hand when any bone of that arm came, a foot, the head; fingers when
    /// any finger bone of that hand came), and
    /// nothing is tracked when `/VMC/Ext/OK` said tracking was lost.
    /// Allocation-free when `out.pose` already has one rotation per joint.
    pub fn frame_into(&mut self, vmc: &VmcFrame, fallback_time_s: f64, out: &mut PerformerFrame) {
        let c = &mut self.canonical;
        for b in HumanBone::ALL {
            let k = b.index();
            match vmc.bones[k] {
                Some(p) => {
                    c.local[k] = p.rotation;
                    c.present[k] = true;
                }
                None => {
                    c.local[k] = Quat::IDENTITY;
                    c.present[k] = false;
                }
            }
        }
        let root = vmc.root.unwrap_or_default();
        let h = HumanBone::Hips.index();
        c.local[h] = (root.rotation * c.local[h]).normalize();
        c.present[h] = true;
        // No scaling onto the performer: its hips go where the sender's went.
        c.rest_hips_height = self.rest.rest_hips_height();
        // VMC's hips are above the sender's floor (model-space y = 0); the
        // canonical hips are above the lowest rest joint.
        c.hips_position = match vmc.bones[h] {
            Some(p) => {
                root.position_m + root.rotation * (root.scale * p.position_m)
                    - Vec3::new(0.0, self.ground_y, 0.0)
            }
            None => Vec3::new(0.0, c.rest_hips_height, 0.0) + root.position_m,
        };
        let n = self.skeleton.len();
        out.pose.local_rotations.resize(n, Quat::IDENTITY);
        self.rest
            .apply_canonical(&self.skeleton, c, &mut self.scratch, &mut out.pose);
        let has = |b: HumanBone| vmc.bones[b.index()].is_some();
        let fingers = |s: Side| {
            HumanBone::ALL
                .iter()
                .any(|b| b.finger().is_some_and(|(fs, _, _)| fs == s) && has(*b))
        };
        let ok = vmc.status.and_then(|s| s.tracking_ok).unwrap_or(true);
        let arm = |s: Side| {
            let [a, b, c] = match s {
                Side::Left => [
                    HumanBone::LeftUpperArm,
                    HumanBone::LeftLowerArm,
                    HumanBone::LeftHand,
                ],
                Side::Right => [
                    HumanBone::RightUpperArm,
                    HumanBone::RightLowerArm,
                    HumanBone::RightHand,
                ],
            };
            has(a) || has(b) || has(c)
        };
        out.tracking = Tracking {
            hands: [ok && arm(Side::Left), ok && arm(Side::Right)],
            fingers: [ok && fingers(Side::Left), ok && fingers(Side::Right)],
            feet: [
                ok && has(HumanBone::LeftFoot),
                ok && has(HumanBone::RightFoot),
            ],
            head: ok && has(HumanBone::Head),
        };
        out.time_s = vmc.time_s.unwrap_or(fallback_time_s);
    }

    /// [`VmcPerformer::frame_into`] into a new frame (allocates).
    pub fn frame(&mut self, vmc: &VmcFrame, fallback_time_s: f64) -> PerformerFrame {
        let mut out = PerformerFrame::tracked(Pose::rest(&self.skeleton), fallback_time_s);
        self.frame_into(vmc, fallback_time_s, &mut out);
        out
    }
}

/// Largest packet [`VmcPoseEncoder`] writes by default: bundles are split so
/// that a datagram fits an Ethernet MTU (1500 − IP and UDP headers) and is
/// never fragmented.
pub const DEFAULT_MAX_PACKET_BYTES: usize = 1400;

/// Encodes an avatar's pose as VMC (`/VMC/Ext/Root/Pos`, one
/// `/VMC/Ext/Bone/Pos` per mapped humanoid bone, `/VMC/Ext/T`, then
/// `/VMC/Ext/OK 1`), in bundles of at most `max_packet_bytes`; the OK comes
/// last, in the last bundle, so receivers see a whole frame.
///
/// Rotations sent are the avatar's normalised local rotations (identity in
/// the canonical T-pose, what a VRM-normalised receiver expects); positions
/// are the canonical rest offsets from each bone's humanoid parent, and for
/// the hips its position in the canonical frame above the avatar's floor
/// (model-space `y = 0`).
#[derive(Clone, Debug)]
pub struct VmcPoseEncoder {
    rest: RestFrames,
    scratch: RestScratch,
    canonical: CanonicalPose,
    /// Per human bone: the canonical-frame rest offset from its nearest
    /// mapped humanoid parent, metres (`None` for unmapped bones).
    offsets_m: [Option<Vec3>; HUMAN_BONE_COUNT],
    /// The lowest rest joint height, metres (added back to the hips).
    ground_y: f32,
    max_packet_bytes: usize,
    writer: OscWriter,
    packets: Vec<Vec<u8>>,
}

impl VmcPoseEncoder {
    /// An encoder for poses of `skeleton` under `map`.
    ///
    /// Errors as [`RestFrames::new`].
    pub fn new(skeleton: &Skeleton, map: &HumanoidMap) -> Result<Self> {
        let rest = RestFrames::new(skeleton, map)?;
        let pos = skeleton.rest_positions();
        // The facing fix F is the rotation about +Y that T_b already holds
        // for the hips' direction; recompute it from the rig's facing.
        let facing = crate::skeleton::rest::facing(skeleton, map);
        let fix = Quat::from_rotation_arc(facing, Vec3::Z);
        let mut offsets_m = [None; HUMAN_BONE_COUNT];
        for b in HumanBone::ALL {
            let Some(j) = map.joint(b) else { continue };
            let off = match b.parent_in(|x| map.has(x)).and_then(|p| map.joint(p)) {
                Some(pj) => fix * (pos[j] - pos[pj]),
                None => Vec3::ZERO,
            };
            offsets_m[b.index()] = Some(off);
        }
        let mut canonical = CanonicalPose::t_pose(rest.rest_hips_height());
        canonical.present = vec![false; HUMAN_BONE_COUNT];
        Ok(Self {
            scratch: RestScratch::new(skeleton.len()),
            rest,
            canonical,
            offsets_m,
            ground_y: lowest_joint_y(skeleton),
            max_packet_bytes: DEFAULT_MAX_PACKET_BYTES,
            writer: OscWriter::new(),
            packets: Vec::new(),
        })
    }

    /// Sets the largest packet size in bytes (at least 256: one bone message
    /// is about 90 bytes).
    pub fn with_max_packet_bytes(mut self, bytes: usize) -> Self {
        self.max_packet_bytes = bytes.max(256);
        self
    }

    /// Encodes `pose` of `skeleton` (the skeleton given to
    /// [`VmcPoseEncoder::new`]) at `time_s` seconds; returns the packets to
    /// send in order (their buffers are reused by the next call).
    ///
    /// # Panics
    /// If `pose` does not have one rotation per joint of `skeleton`.
    pub fn encode(&mut self, skeleton: &Skeleton, pose: &Pose, time_s: f64) -> &[Vec<u8>] {
        self.rest
            .to_canonical(skeleton, pose, &mut self.scratch, &mut self.canonical);
        self.write_canonical(time_s)
    }

    /// Encodes a pose already on the canonical humanoid (normalised local
    /// rotations per [`HumanBone`], hips position above the floor, metres)
    /// at `time_s` seconds. Bones the encoder's rig lacks are not sent;
    /// `canonical.present` is not consulted (absent bones carry identity).
    ///
    /// # Panics
    /// If `canonical.local` does not have one entry per human bone.
    pub fn encode_canonical(&mut self, canonical: &CanonicalPose, time_s: f64) -> &[Vec<u8>] {
        assert_eq!(
            canonical.local.len(),
            HUMAN_BONE_COUNT,
            "one rotation per human bone"
        );
        self.canonical.local.copy_from_slice(&canonical.local);
        self.canonical.hips_position = canonical.hips_position;
        self.write_canonical(time_s)
    }

    fn write_canonical(&mut self, time_s: f64) -> &[Vec<u8>] {
        let mut used = 0;
        let mut open = false;
        let limit = self.max_packet_bytes;
        let root = [
            OscArg::Str("root"),
            OscArg::Float(0.0),
            OscArg::Float(0.0),
            OscArg::Float(0.0),
            OscArg::Float(0.0),
            OscArg::Float(0.0),
            OscArg::Float(0.0),
            OscArg::Float(1.0),
        ];
        let mut push = |enc: &mut Self, addr: &str, args: &[OscArg<'_>]| {
            let n = OscWriter::message_len(addr, args) + 4;
            if open && enc.writer.bytes().len() + n > limit {
                enc.writer.end_bundle();
                finish(&mut enc.packets, &mut used, enc.writer.bytes());
                open = false;
            }
            if !open {
                enc.writer.clear();
                enc.writer.begin_bundle(TIME_IMMEDIATELY);
                open = true;
            }
            enc.writer.message(addr, args);
        };
        push(self, ADDR_ROOT, &root);
        for b in HumanBone::ALL {
            let k = b.index();
            let Some(off) = self.offsets_m[k] else {
                continue;
            };
            let p = position_to_unity(if b == HumanBone::Hips {
                self.canonical.hips_position + Vec3::new(0.0, self.ground_y, 0.0)
            } else {
                off
            });
            let q = rotation_to_unity(self.canonical.local[k].normalize());
            let args = [
                OscArg::Str(unity_name(b)),
                OscArg::Float(p.x),
                OscArg::Float(p.y),
                OscArg::Float(p.z),
                OscArg::Float(q.x),
                OscArg::Float(q.y),
                OscArg::Float(q.z),
                OscArg::Float(q.w),
            ];
            push(self, ADDR_BONE, &args);
        }
        push(self, ADDR_TIME, &[OscArg::Float(time_s as f32)]);
        push(self, ADDR_OK, &[OscArg::Int(1)]);
        self.writer.end_bundle();
        finish(&mut self.packets, &mut used, self.writer.bytes());
        &self.packets[..used]
    }
}

/// The lowest rest joint height of `skeleton`, metres (the ground of
/// [`crate::skeleton::rest`]).
fn lowest_joint_y(skeleton: &Skeleton) -> f32 {
    skeleton
        .rest_positions()
        .iter()
        .map(|p| p.y)
        .fold(f32::INFINITY, f32::min)
}

/// Copies `bytes` into the `used`-th reused packet buffer.
fn finish(packets: &mut Vec<Vec<u8>>, used: &mut usize, bytes: &[u8]) {
    if packets.len() <= *used {
        packets.push(Vec::new());
    }
    packets[*used].clear();
    packets[*used].extend_from_slice(bytes);
    *used += 1;
}

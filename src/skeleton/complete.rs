//! Completing a partial-body skeleton (an upper-body or legs-only take, arms
//! without hands) with the chains it lacks, at rest, so that the performer
//! side of the solver always has a full body.
//!
//! The added joints are appended after the file's joints (parents first is
//! kept), with identity rest rotations, and named [`SYNTHESIZED_PREFIX`] +
//! the VRM 1.0 bone name (`selftouch:rest:leftUpperLeg`): every consumer can
//! tell them from the file's joints ([`is_synthesized`]). A take's frames
//! give them their rest rotation, so they hold the rest pose; the performer
//! encoder marks a part made only of added joints as not tracked, so the
//! avatar's part is solved `direct` from that rest: it holds its own rest.
//!
//! Geometry (metres, the rig's frame, +Y up): lengths are fractions of the
//! stature (Drillis & Contini, as in [`stature_from_chains`]);
//! a missing limb mirrors the other side's when present, else it is placed
//! in a T-pose along the rig's left axis (from its arms or legs).

use glam::{Affine3A, Vec3};

use super::humanoid::{HumanBone, Side};
use super::mapping::HumanoidMap;
use super::rig::{Skeleton, Transform};
use crate::error::Result;

/// Name prefix of the joints [`complete`] adds.
pub const SYNTHESIZED_PREFIX: &str = "selftouch:rest:";

/// Whether a joint name is one [`complete`] added.
pub fn is_synthesized(name: &str) -> bool {
    name.starts_with(SYNTHESIZED_PREFIX)
}

/// A skeleton completed by [`complete`].
#[derive(Clone, Debug)]
pub struct Completed {
    /// The file's joints, then the added ones.
    pub skeleton: Skeleton,
    /// The added bones → their joints, to declare as hints (with the file's
    /// own) for the completed skeleton: the mapper leaves the added joints
    /// out of its search, so the file's joints map as before.
    pub hints: Vec<(HumanBone, usize)>,
    /// The bones added, in the order they were added.
    pub added: Vec<HumanBone>,
}

struct Builder<'a> {
    names: Vec<String>,
    parents: Vec<Option<usize>>,
    rest: Vec<Transform>,
    world: Vec<Affine3A>,
    joint_of: Vec<Option<usize>>,
    added: Vec<HumanBone>,
    _src: &'a Skeleton,
}

impl Builder<'_> {
    fn pos(&self, b: HumanBone) -> Option<Vec3> {
        self.joint_of[b.index()].map(|j| Vec3::from(self.world[j].translation))
    }
    /// Adds `b` at world position `p` below the joint of `parent`.
    fn add(&mut self, b: HumanBone, parent: HumanBone, p: Vec3) {
        let Some(pj) = self.joint_of[parent.index()] else {
            return;
        };
        let pw = self.world[pj];
        let t = pw.inverse().transform_point3(p);
        self.names.push(format!("{SYNTHESIZED_PREFIX}{}", b.name()));
        self.parents.push(Some(pj));
        self.rest.push(Transform::from_translation(t));
        // Identity local rotation and unit scale: the world frame is the
        // parent's, moved to `p`.
        let mut w = pw;
        w.translation = p.into();
        self.world.push(w);
        self.joint_of[b.index()] = Some(self.names.len() - 1);
        self.added.push(b);
    }
    fn has(&self, b: HumanBone) -> bool {
        self.joint_of[b.index()].is_some()
    }
}

/// Completes `skeleton` (mapped by `map`) with the chains it lacks: spine
/// and chest, neck and head, each arm (upper arm, lower arm, hand), each leg
/// (upper leg, lower leg, foot, and toes, which give the foot its rest
/// direction), and a hand or foot after a limb whose chain stops at the
/// forearm or shin. `stature_m` sizes what is added. Returns `None` when
/// nothing is missing. Fingers, eyes and the clavicles are never added.
///
/// # Errors
/// When the completed skeleton is invalid (cannot happen for a valid input;
/// reported rather than panicking).
pub fn complete(
    skeleton: &Skeleton,
    map: &HumanoidMap,
    stature_m: f32,
) -> Result<Option<Completed>> {
    use HumanBone as H;
    let h = if stature_m.is_finite() && stature_m > 0.1 {
        stature_m
    } else {
        1.7
    };
    let mut b = Builder {
        names: skeleton.names.clone(),
        parents: skeleton.parents.clone(),
        rest: skeleton.rest_local.clone(),
        world: skeleton.rest_world_vec(),
        joint_of: map.joint_of.clone(),
        added: Vec::new(),
        _src: skeleton,
    };
    let Some(hips) = b.pos(H::Hips) else {
        return Ok(None);
    };
    // The rig's left axis (horizontal), from its arms or legs, else +X.
    let horiz = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
    let pair = |b: &Builder, l: H, r: H| Some(horiz(b.pos(l)? - b.pos(r)?));
    let left = pair(&b, H::LeftUpperArm, H::RightUpperArm)
        .or_else(|| pair(&b, H::LeftUpperLeg, H::RightUpperLeg))
        .and_then(|v| v.try_normalize())
        .or_else(|| {
            // One limb: its side of the hips.
            [
                (H::LeftUpperArm, 1.0),
                (H::RightUpperArm, -1.0),
                (H::LeftUpperLeg, 1.0),
                (H::RightUpperLeg, -1.0),
            ]
            .iter()
            .find_map(|&(l, s)| (horiz(b.pos(l)? - hips) * s).try_normalize())
        })
        .unwrap_or(Vec3::X);
    let facing = left.cross(Vec3::Y);
    let mirror = |p: Vec3| p - 2.0 * (p - hips).dot(left) * left;
    let up = Vec3::Y;

    // Trunk: spine and chest straight up from the hips.
    if !b.has(H::Spine) {
        b.add(H::Spine, H::Hips, hips + up * 0.10 * h);
        b.add(H::Chest, H::Spine, hips + up * 0.20 * h);
    }
    let top = [H::UpperChest, H::Chest, H::Spine]
        .into_iter()
        .find(|&x| b.has(x))
        .unwrap_or(H::Spine);
    // Neck and head above the top of the spine (or the neck the file has).
    if !b.has(H::Head) {
        if !b.has(H::Neck) {
            let base = b.pos(top).unwrap_or(hips);
            let y = (hips.y + 0.29 * h).max(base.y + 0.04 * h);
            b.add(H::Neck, top, Vec3::new(base.x, y, base.z));
        }
        let neck = b.pos(H::Neck).unwrap_or(hips);
        b.add(H::Head, H::Neck, neck + up * 0.05 * h);
    }
    // Arms: mirrored from the other side, else a T-pose at shoulder height.
    let arm = |s: Side| match s {
        Side::Left => [H::LeftUpperArm, H::LeftLowerArm, H::LeftHand],
        Side::Right => [H::RightUpperArm, H::RightLowerArm, H::RightHand],
    };
    let leg = |s: Side| match s {
        Side::Left => [H::LeftUpperLeg, H::LeftLowerLeg, H::LeftFoot],
        Side::Right => [H::RightUpperLeg, H::RightLowerLeg, H::RightFoot],
    };
    for side in Side::BOTH {
        let [ua, la, hand] = arm(side);
        let opp = if side == Side::Left {
            Side::Right
        } else {
            Side::Left
        };
        let other = arm(opp);
        let sign = if side == Side::Left { 1.0 } else { -1.0 };
        let out = left * sign;
        if !b.has(ua) {
            let pts: Option<Vec<Vec3>> = other.iter().map(|&o| b.pos(o).map(mirror)).collect();
            let pts = pts.unwrap_or_else(|| {
                let s = hips + up * 0.27 * h + out * 0.13 * h;
                vec![s, s + out * 0.186 * h, s + out * 0.332 * h]
            });
            let parent = b.joint_of[H::LeftShoulder.index()]
                .filter(|_| side == Side::Left)
                .map(|_| H::LeftShoulder)
                .or(b.joint_of[H::RightShoulder.index()]
                    .filter(|_| side == Side::Right)
                    .map(|_| H::RightShoulder))
                .unwrap_or(top);
            b.add(ua, parent, pts[0]);
            b.add(la, ua, pts[1]);
            b.add(hand, la, pts[2]);
        } else if !b.has(la) {
            // A broken chain is the mapper's business, not completion's.
        } else if !b.has(hand) {
            let (pu, pl) = (b.pos(ua).unwrap_or(hips), b.pos(la).unwrap_or(hips));
            let dir = (pl - pu).try_normalize().unwrap_or(out);
            b.add(hand, la, pl + dir * 0.146 * h);
        }
        let [ul, ll, foot] = leg(side);
        let other = leg(opp);
        if !b.has(ul) {
            let pts: Option<Vec<Vec3>> = other.iter().map(|&o| b.pos(o).map(mirror)).collect();
            let pts = pts.unwrap_or_else(|| {
                let s = hips + out * 0.09 * h - up * 0.03 * h;
                vec![s, s - up * 0.245 * h, s - up * 0.491 * h]
            });
            b.add(ul, H::Hips, pts[0]);
            b.add(ll, ul, pts[1]);
            b.add(foot, ll, pts[2]);
            // Toes give the foot its rest direction (forward and level, the
            // canonical foot of `rest`), as the file's
            // own feet have from their toes or end sites.
            let toes = if side == Side::Left {
                H::LeftToes
            } else {
                H::RightToes
            };
            let other_toes = if side == Side::Left {
                H::RightToes
            } else {
                H::LeftToes
            };
            let tp = b
                .pos(other_toes)
                .map(mirror)
                .unwrap_or(pts[2] + facing * 0.10 * h);
            b.add(toes, foot, tp);
        } else if b.has(ll) && !b.has(foot) {
            let (pu, pl) = (b.pos(ul).unwrap_or(hips), b.pos(ll).unwrap_or(hips));
            let dir = (pl - pu).try_normalize().unwrap_or(-up);
            b.add(foot, ll, pl + dir * 0.246 * h);
        }
    }
    if b.added.is_empty() {
        return Ok(None);
    }
    let hints = b
        .added
        .iter()
        .filter_map(|&x| b.joint_of[x.index()].map(|j| (x, j)))
        .collect();
    let skeleton = Skeleton::new(b.names, b.parents, b.rest)?;
    Ok(Some(Completed {
        skeleton,
        hints,
        added: b.added,
    }))
}

/// Segment lengths as fractions of stature (Drillis & Contini 1966, as
/// tabulated by Winter, *Biomechanics and Motor Control of Human Movement*):
/// upper arm 0.186, forearm 0.146, thigh 0.245, shank 0.246; and the head
/// joint's height above the hip joints, 0.861 − 0.530 = 0.331 (the head
/// joint at 0.861 of stature, as [`crate::egocentric`]'s anthropometric
/// model assumes).
const SEGMENT_FRACTIONS: [(HumanBone, HumanBone, f32); 8] = [
    (HumanBone::LeftUpperArm, HumanBone::LeftLowerArm, 0.186),
    (HumanBone::RightUpperArm, HumanBone::RightLowerArm, 0.186),
    (HumanBone::LeftLowerArm, HumanBone::LeftHand, 0.146),
    (HumanBone::RightLowerArm, HumanBone::RightHand, 0.146),
    (HumanBone::LeftUpperLeg, HumanBone::LeftLowerLeg, 0.245),
    (HumanBone::RightUpperLeg, HumanBone::RightLowerLeg, 0.245),
    (HumanBone::LeftLowerLeg, HumanBone::LeftFoot, 0.246),
    (HumanBone::RightLowerLeg, HumanBone::RightFoot, 0.246),
];

/// The stature of a partial-body rig (no head, or no foot), in its own
/// units, estimated from the chains it carries: the median over its limb
/// segments of length / fraction of stature ([`SEGMENT_FRACTIONS`]), and,
/// without limbs, the head's height above the upper legs (or hips) / 0.331.
/// `None` for a full body (head and a foot: its height is the stature) or
/// when no segment is mapped. Scale-free: the same rig in another unit gives
/// the same estimate in that unit.
pub fn stature_from_chains(skeleton: &Skeleton, map: &HumanoidMap) -> Option<f32> {
    let full =
        map.has(HumanBone::Head) && (map.has(HumanBone::LeftFoot) || map.has(HumanBone::RightFoot));
    if full {
        return None;
    }
    let pos = skeleton.rest_positions();
    let at = |b: HumanBone| map.joint(b).map(|j| pos[j]);
    let mut est: Vec<f32> = SEGMENT_FRACTIONS
        .iter()
        .filter_map(|&(a, b, f)| Some(at(a)?.distance(at(b)?) / f))
        .filter(|h| h.is_finite() && *h > 0.0)
        .collect();
    if est.is_empty() {
        let base = at(HumanBone::Hips)?;
        let head = at(HumanBone::Head)?;
        est.push((head.y - base.y) / 0.331);
    }
    est.retain(|h| h.is_finite() && *h > 0.0);
    est.sort_by(f32::total_cmp);
    est.get(est.len() / 2).copied()
}

//! The two baselines behind the same API as the egocentric solver:
//!
//! - **direct** (the paper's baseline): the captured local rotations through
//!   the rest-pose normalised transfer, root by Equation 2 — exactly
//!   [`super::init::initialise`]. Keeps the performer's joint angles, so a
//!   hand on a flat belly sinks into a big one and a clap on a short-armed
//!   child opens.
//! - **scaled-ik** (what engine retargeters do): direct, then each hand and
//!   foot is moved by two-bone IK to the performer's effector position
//!   relative to the hips, scaled by the standing-height ratio; effector
//!   rotations and the bend planes stay the direct ones.

use glam::{Quat, Vec3};

use super::limbs::{apply_goals, AvatarScratch, EffectorGoal};
use super::rig::{rotation_of, CharacterSetup, SolverRig, LIMB_COUNT};
use crate::skeleton::rest::{CanonicalPose, RestScratch};
use crate::skeleton::Pose;

/// The direct transfer (see the module docs). Allocation-free.
pub fn direct(
    avatar: &CharacterSetup,
    canonical: &CanonicalPose,
    scratch: &mut RestScratch,
    out: &mut Pose,
) {
    super::init::initialise(&avatar.skeleton, &avatar.rest, canonical, scratch, out);
}

/// The scaled-IK baseline on top of a direct pose in `pose`: limb `l` with
/// `active[l]` moves its effector to `hips + F⁻¹ · k · effector_rel[l]`,
/// where `effector_rel` is the performer's effector position relative to its
/// hips in the canonical frame (facing +Z), `k = avatar standing height /
/// performer_height_m` and `F` the avatar's facing correction.
/// Allocation-free.
pub fn scaled_ik(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    performer_height_m: f32,
    effector_rel: &[Vec3; LIMB_COUNT],
    active: [bool; LIMB_COUNT],
    s: &mut AvatarScratch,
    pose: &mut Pose,
) {
    avatar.skeleton.world_transforms(pose, &mut s.world);
    let k = rig.standing_height_m / performer_height_m.max(1e-3);
    let hips = Vec3::from(s.world[rig.hips].translation);
    let unfix: Quat = rig.facing_fix.inverse();
    for (l, limb) in rig.limbs.iter().enumerate() {
        let Some(limb) = limb else {
            s.goals[l].active = false;
            continue;
        };
        let target = hips + unfix * (effector_rel[l] * k);
        s.goals[l] = EffectorGoal {
            position_ws: target,
            rotation_ws: rotation_of(&s.world[limb.chain.end]),
            pole_ws: s.world[limb.chain.mid].translation.into(),
            active: active[l] && target.is_finite(),
            soft_start: 1.0,
        };
    }
    apply_goals(avatar, rig, &s.goals, &mut s.world, pose);
}

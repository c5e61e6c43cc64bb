//! The finger convergence loop (paper §3.3.3). Fingers start from the
//! captured finger pose (the direct transfer, saved by [`save_direct`]).
//! Per iteration: pose the coarse body, retro-project the fingertips,
//! attract each fingertip target (`a ← a + α (p' − a)`), solve each finger's
//! IK ([`solve_finger`], thumb limits for the thumb; flexion from the
//! base–target distance, realignment by MCP yaw–pitch) towards it, and blend
//! the finger's local rotations from direct to IK by the fingertip's
//! selection ratio `r = max_λ · ramp(d)`, `ramp` reaching 0 at one finger
//! length (a fingertip farther than its finger can curl keeps the captured
//! pose; one touching a surface follows the IK).
//!
//! The fingertip target is the pad of the distal segment, off the IK
//! chain's axis: the chain is aimed at `a − R_dip · pad_ls` with the DIP
//! rotation of the previous iteration, which the loop refines.

use glam::{Affine3A, Quat, Vec3};

use super::limbs::AvatarScratch;
use super::reach::{reach_with_wrists, ReachParams, ReachState};
use super::rig::{rotation_of, CharacterSetup, SolverRig};
use crate::egocentric::{decode_targets, EgoFrame, ALL_TARGETS, FINGERTIP_TARGETS};
use crate::geometry::solve_finger;
use crate::skeleton::{Pose, Skeleton};

/// Parameters of the finger loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerParams {
    /// Attraction per iteration, in (0, 1].
    pub attraction: f32,
    /// Stop when no fingertip target moved more than this, metres.
    pub tolerance_m: f32,
    /// Iteration cap (≥ 1).
    pub max_iterations: u8,
    /// The wrist reach step run before the first bend (see [`super::reach`]).
    pub wrist_reach: ReachParams,
}

impl FingerParams {
    /// α = 0.8, 0.5 mm, 3 iterations: fingertip gaps are centimetres, so
    /// `1 − 0.2³ ≈ 99 %` of them closes within the cap (each iteration costs
    /// a decode and up to ten finger IK solves, the solver's largest cost).
    pub const DEFAULT: FingerParams = FingerParams {
        attraction: 0.8,
        tolerance_m: 5e-4,
        max_iterations: 3,
        wrist_reach: ReachParams::DEFAULT,
    };
}

impl Default for FingerParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Per-finger state of the loop.
#[derive(Clone, Copy, Debug)]
pub struct FingerScratch {
    /// The captured (direct) local rotations of each finger's three joints.
    pub direct: [[Quat; 3]; 10],
    /// Attracted fingertip targets, world, metres.
    pub attracted: [Vec3; 10],
    /// Selection ratio per finger.
    pub ratio: [f32; 10],
    /// The wrist reach step's memory across frames.
    pub reach: ReachState,
}

impl Default for FingerScratch {
    fn default() -> Self {
        Self {
            direct: [[Quat::IDENTITY; 3]; 10],
            attracted: [Vec3::ZERO; 10],
            ratio: [0.0; 10],
            reach: ReachState::default(),
        }
    }
}

/// Saves the current (direct) finger rotations of `pose`.
pub fn save_direct(rig: &SolverRig, pose: &Pose, s: &mut FingerScratch) {
    for (f, finger) in rig.fingers.iter().enumerate() {
        if let Some(fr) = finger {
            s.direct[f] = fr.joints.map(|j| pose.local_rotations[j]);
        }
    }
}

/// Sets each finger of a side with `active[side]` from its direct pose,
/// attracted target and ratio (IK + blend), without updating `world`
/// (read for the fingers' bases and DIP rotations). Returns the fingers
/// whose local rotations changed (bit `f` for finger `f`, compared as
/// bits), whose subtrees the forward kinematics must then update.
pub fn pose_fingers(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    active: [bool; 2],
    scratch: &AvatarScratch,
    s: &FingerScratch,
    pose: &mut Pose,
) -> u16 {
    let sk = &avatar.skeleton;
    let mut changed = 0u16;
    let mut set = |f: usize, joint: usize, q: Quat, pose: &mut Pose| {
        let old = &mut pose.local_rotations[joint];
        if old.to_array().map(f32::to_bits) != q.to_array().map(f32::to_bits) {
            *old = q;
            changed |= 1 << f;
        }
    };
    for (f, finger) in rig.fingers.iter().enumerate() {
        let Some(fr) = finger else { continue };
        let r = s.ratio[f];
        // Below 1 % the blend is invisible: keep the captured pose and skip the IK.
        if !active[f / 5] || r < 0.01 {
            for k in 0..3 {
                set(f, fr.joints[k], s.direct[f][k], pose);
            }
            continue;
        }
        let w = &scratch.world;
        if scratch.posed.targets_ws[fr.tip_target].distance(s.attracted[f]) < 1e-4 {
            // Already there (e.g. avatar = performer): keep the current rotations.
            continue;
        }
        let [j0, _, j2] = fr.joints;
        let world_from_base = match sk.parents[j0] {
            Some(p) => w[p] * sk.rest_local[j0].to_affine(),
            None => sk.rest_local[j0].to_affine(),
        };
        let target = s.attracted[f] - rotation_of(&w[j2]) * fr.pad_ls;
        let sol = solve_finger(&world_from_base, &fr.chain, &fr.limits, target);
        let ik = sol.pose_local_rotations(fr.rest_local);
        for k in 0..3 {
            let d = s.direct[f][k];
            let q = if d.dot(ik[k]) < 0.0 { -ik[k] } else { ik[k] };
            set(f, fr.joints[k], d.slerp(q, r).normalize(), pose);
        }
    }
    changed
}

/// Forward kinematics of the subtrees of the fingers in `changed` (bit `f`
/// for finger `f`), the rest of `world` being current.
fn update_fingers_world(
    sk: &Skeleton,
    rig: &SolverRig,
    changed: u16,
    pose: &Pose,
    world: &mut [Affine3A],
) {
    for (f, joints) in rig.finger_subtrees.iter().enumerate() {
        if changed >> f & 1 == 1 {
            sk.update_world_transforms(pose, joints, world);
        }
    }
}

/// Runs the finger loop from `pose` (after the limb loop; its finger
/// rotations must be the direct ones, saved in `s` by [`save_direct`]) for
/// the frame at time `time_s` (seconds; the wrist reach step's low-pass).
/// Returns the iterations run. Allocation-free.
#[allow(clippy::too_many_arguments)]
pub fn converge(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    frame: &EgoFrame,
    time_s: f64,
    params: &FingerParams,
    active: [bool; 2],
    scratch: &mut AvatarScratch,
    s: &mut FingerScratch,
    pose: &mut Pose,
) -> u8 {
    if !active[0] && !active[1] || rig.fingers.iter().all(Option::is_none) {
        return 0;
    }
    let sk = &avatar.skeleton;
    let alpha = params.attraction.clamp(1e-3, 1.0);
    let mut iterations = 0;
    // Fingers whose rotations changed since the last forward kinematics.
    let mut changed = 0u16;
    for it in 0..params.max_iterations.max(1) {
        if it == 0 {
            // Whatever ran before (the limb loop, the offline pass) left
            // `world` in any state: one full pass.
            sk.world_transforms(pose, &mut scratch.world);
        } else {
            update_fingers_world(sk, rig, changed, pose, &mut scratch.world);
        }
        scratch
            .posing
            .pose(&avatar.body, &scratch.world, &mut scratch.posed);
        // The first pass decodes every target (the body-level ones on the
        // limb loop's final pose, for the contact report); finger moves do
        // not change the body-level targets' decode (their weight set has
        // no finger capsule), so later passes decode the fingertips only.
        let targets = if it == 0 {
            ALL_TARGETS
        } else {
            FINGERTIP_TARGETS
        };
        decode_targets(
            frame,
            &avatar.body,
            &scratch.posed,
            targets,
            &mut scratch.retargeted,
        );
        // Fingertip contacts beyond the fingers' reach move the wrists
        // first (then this pose is decoded again).
        if it == 0
            && reach_with_wrists(
                avatar,
                rig,
                &params.wrist_reach,
                active,
                &mut s.reach,
                time_s,
                scratch,
                pose,
            )
        {
            scratch
                .posing
                .pose(&avatar.body, &scratch.world, &mut scratch.posed);
            decode_targets(
                frame,
                &avatar.body,
                &scratch.posed,
                ALL_TARGETS,
                &mut scratch.retargeted,
            );
        }
        let ret = &scratch.retargeted;
        let mut displacement = 0.0f32;
        for (f, finger) in rig.fingers.iter().enumerate() {
            let Some(fr) = finger else { continue };
            let j = fr.tip_target;
            if it == 0 {
                s.attracted[f] = scratch.posed.targets_ws[j];
            }
            if !ret.is_valid(j) || !active[f / 5] {
                s.ratio[f] = 0.0;
                continue;
            }
            let step = (ret.position_ws[j] - s.attracted[f]) * alpha;
            if step.is_finite() {
                s.attracted[f] += step;
                displacement = displacement.max(step.length());
            }
            s.ratio[f] = (ret.max_weight[j] * super::ramp(ret.nearest_distance[j], fr.length_m))
                .clamp(0.0, 1.0);
        }
        changed = pose_fingers(avatar, rig, active, scratch, s, pose);
        iterations = it + 1;
        if displacement < params.tolerance_m {
            break;
        }
    }
    update_fingers_world(sk, rig, changed, pose, &mut scratch.world);
    iterations
}

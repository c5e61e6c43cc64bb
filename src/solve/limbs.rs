//! The limb convergence loop (paper §3.3.2). Per iteration:
//! 1. pose the avatar's coarse body from its current forward kinematics and
//!    retro-project every target (Equation 1, [`decode`]);
//! 2. attract the avatar's targets towards the retro-projections,
//!    `a_j ← a_j + α (p'_j − a_j)`;
//! 3. per arm and leg: fit the rigid body of the effector's targets
//!    (rest-pose calibrated, [`fit_rigid`]), blend its orientation with the
//!    performer's by the selection ratio (Markley average), place the
//!    effector so the targets' centroid lands on the attracted centroid, and
//!    solve the two-bone IK with the elbow/knee target as the swivel hint;
//!
//! until the largest target displacement falls below the tolerance or the
//! iteration cap is reached.
//!
//! **Attraction** `α` ([`LimbParams::DEFAULT`] = 0.6): the loop re-decodes
//! after every step, so each target sees the other limbs move (a hand
//! resting on the other forearm follows it), which an α of 1 would skip;
//! 0.6 still closes `1 − 0.4⁶ = 99.6 %` of a constant gap within the
//! 6-iteration cap (a 10 cm initial gap ends under 0.5 mm), and the
//! 1 mm displacement criterion stops it after 2–4 iterations on typical
//! frames.
//!
//! **Selection ratio** (§3.3.2.2): `r = max_λ · ramp(d)`, `max_λ` the
//! largest normalised weight over the effector's targets and `d` their
//! nearest distance to an avatar element, `ramp` 1 at contact and 0 beyond
//! 10 cm scaled by the avatar's hand length over 0.19 m ([`super::ramp`]).
//! `r = 0` keeps the performer's effector orientation (from the direct
//! transfer), `r = 1` lays the effector flat as its retro-projected targets
//! say.

use glam::{Affine3A, Quat, Vec3};

use super::rig::{rotation_of, CharacterSetup, LimbRig, SolverRig, LIMB_COUNT};
use super::rigid::fit_rigid;
use crate::egocentric::layout::{BODY_TARGET_COUNT, TARGET_COUNT};
use crate::egocentric::{decode_targets, EgoFrame, PosedBody, Retargeted, BODY_TARGETS};
use crate::geometry::{apply_two_bone, average_two, solve_two_bone, TwoBoneInput, TwoBoneOptions};
use crate::skeleton::Pose;

/// Parameters of the limb loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimbParams {
    /// Attraction `α` per iteration, in (0, 1].
    pub attraction: f32,
    /// Convergence: stop when no target moved more than this, metres.
    pub tolerance_m: f32,
    /// Iteration cap (≥ 1).
    pub max_iterations: u8,
}

impl LimbParams {
    /// α = 0.6, 1 mm, 6 iterations (see the module docs).
    pub const DEFAULT: LimbParams = LimbParams {
        attraction: 0.6,
        tolerance_m: 1e-3,
        max_iterations: 6,
    };
}

impl Default for LimbParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Where one effector should go on this iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectorGoal {
    /// Effector joint (wrist, ankle) position, world, metres.
    pub position_ws: Vec3,
    /// Effector joint world rotation.
    pub rotation_ws: Quat,
    /// Swivel hint for the elbow / knee, world, metres.
    pub pole_ws: Vec3,
    /// Whether to solve this limb (false: degraded or unmapped, keep direct).
    pub active: bool,
}

impl Default for EffectorGoal {
    fn default() -> Self {
        Self {
            position_ws: Vec3::ZERO,
            rotation_ws: Quat::IDENTITY,
            pole_ws: Vec3::ZERO,
            active: false,
        }
    }
}

/// Preallocated buffers of the avatar side (shared by the limb and finger loops).
#[derive(Clone, Debug)]
pub struct AvatarScratch {
    /// World transforms of the current pose.
    pub world: Vec<Affine3A>,
    /// The posed coarse body.
    pub posed: PosedBody,
    /// The retro-projected targets.
    pub retargeted: Retargeted,
    /// The attracted targets `a_j`, world, metres.
    pub attracted: [Vec3; TARGET_COUNT],
    /// Effector world rotations of the initial (direct) pose.
    pub performer_rotation: [Quat; LIMB_COUNT],
    /// Selection ratio per limb.
    pub ratio: [f32; LIMB_COUNT],
    /// The goals last applied.
    pub goals: [EffectorGoal; LIMB_COUNT],
}

impl AvatarScratch {
    /// Buffers for `avatar`.
    pub fn new(avatar: &CharacterSetup) -> Self {
        Self {
            world: vec![Affine3A::IDENTITY; avatar.skeleton.len()],
            posed: PosedBody::new(&avatar.body),
            retargeted: Retargeted::new(),
            attracted: [Vec3::ZERO; TARGET_COUNT],
            performer_rotation: [Quat::IDENTITY; LIMB_COUNT],
            ratio: [0.0; LIMB_COUNT],
            goals: [EffectorGoal::default(); LIMB_COUNT],
        }
    }
}

/// The selection ratio of `limb` from the retro-projection (see the module docs).
pub fn selection_ratio(limb: &LimbRig, ret: &Retargeted) -> f32 {
    let (mut lambda, mut d) = (0.0f32, f32::INFINITY);
    for &j in &limb.targets[..limb.target_count] {
        if ret.is_valid(j) {
            lambda = lambda.max(ret.max_weight[j]);
            d = d.min(ret.nearest_distance[j]);
        }
    }
    (lambda * super::ramp(d, limb.ramp_m)).clamp(0.0, 1.0)
}

/// The goal of `limb` for the targets `attracted`, the performer's effector
/// rotation `performer_ws` and the selection ratio `ratio`; `mid_ws` is the
/// current elbow/knee (pole fallback).
pub fn effector_goal(
    limb: &LimbRig,
    attracted: &[Vec3; TARGET_COUNT],
    performer_ws: Quat,
    ratio: f32,
    mid_ws: Vec3,
) -> EffectorGoal {
    let n = limb.target_count;
    let mut obs = [Vec3::ZERO; 4];
    for k in 0..n {
        obs[k] = attracted[limb.targets[k]];
    }
    let weights = [1.0f32; 4];
    let fit = fit_rigid(&limb.model_es[..n], &obs[..n], &weights[..n]);
    let rotation_ws = if fit.well_posed {
        average_two(performer_ws, 1.0 - ratio, fit.rotation, ratio)
    } else {
        performer_ws
    };
    // Place the effector so the targets' centroid lands on the attracted centroid.
    let (mut qc, mut ac) = (Vec3::ZERO, Vec3::ZERO);
    for k in 0..n {
        qc += limb.model_es[k];
        ac += obs[k];
    }
    let position_ws = if n > 0 {
        (ac - rotation_ws * qc) / n as f32
    } else {
        mid_ws
    };
    let pole = attracted[limb.mid_target];
    EffectorGoal {
        position_ws,
        rotation_ws,
        pole_ws: if pole.is_finite() { pole } else { mid_ws },
        active: n > 0,
    }
}

/// Solves every active goal's two-bone IK and sets its effector's world
/// rotation, writing `pose` and leaving `world` as its forward kinematics.
/// Limbs are independent subtrees, so one FK pass serves all four IK solves.
pub fn apply_goals(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    goals: &[EffectorGoal; LIMB_COUNT],
    world: &mut [Affine3A],
    pose: &mut Pose,
) {
    let sk = &avatar.skeleton;
    let mut any = false;
    for (limb, goal) in rig.limbs.iter().zip(goals) {
        let (Some(limb), true) = (limb, goal.active) else {
            continue;
        };
        let c = limb.chain;
        let input = TwoBoneInput {
            root_ws: world[c.root].translation.into(),
            mid_ws: world[c.mid].translation.into(),
            end_ws: world[c.end].translation.into(),
            target_ws: goal.position_ws,
            pole_ws: goal.pole_ws,
        };
        let sol = solve_two_bone(&input, &TwoBoneOptions::default());
        apply_two_bone(sk, world, c, &sol, pose);
        any = true;
    }
    if !any {
        return;
    }
    sk.world_transforms(pose, world);
    for (limb, goal) in rig.limbs.iter().zip(goals) {
        let (Some(limb), true) = (limb, goal.active) else {
            continue;
        };
        let end = limb.chain.end;
        let parent = sk.parents[end].map_or(Quat::IDENTITY, |p| rotation_of(&world[p]));
        pose.local_rotations[end] = (parent.inverse() * goal.rotation_ws).normalize();
    }
    sk.world_transforms(pose, world);
}

/// Result of [`converge`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoopResult {
    /// Iterations run.
    pub iterations: u8,
    /// Whether the displacement criterion was met.
    pub converged: bool,
}

/// Runs the limb loop from `pose` (the initial pose, updated in place) for
/// the performer frame `frame`. `active[l]` switches limbs (a degraded limb
/// keeps its initial pose). With `warm` the attraction starts from those
/// targets (the previous frame's) instead of the initial pose's.
/// Allocation-free.
#[allow(clippy::too_many_arguments)]
pub fn converge(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    frame: &EgoFrame,
    params: &LimbParams,
    active: [bool; LIMB_COUNT],
    warm: Option<&[Vec3; TARGET_COUNT]>,
    s: &mut AvatarScratch,
    pose: &mut Pose,
) -> LoopResult {
    avatar.skeleton.world_transforms(pose, &mut s.world);
    for (l, limb) in rig.limbs.iter().enumerate() {
        if let Some(limb) = limb {
            s.performer_rotation[l] = rotation_of(&s.world[limb.chain.end]);
        }
    }
    avatar.body.pose(&s.world, &mut s.posed);
    s.attracted = s.posed.targets_ws;
    if let Some(w) = warm {
        for j in 0..BODY_TARGET_COUNT {
            if w[j].is_finite() {
                s.attracted[j] = w[j];
            }
        }
    }
    let alpha = params.attraction.clamp(1e-3, 1.0);
    let mut result = LoopResult {
        iterations: 0,
        converged: false,
    };
    for it in 0..params.max_iterations.max(1) {
        if it > 0 {
            avatar.body.pose(&s.world, &mut s.posed);
        }
        // The limb loop reads the body-level targets only (the fingertips,
        // decoded by the finger loop, are most of the cost: they weigh all
        // 65 elements).
        decode_targets(
            frame,
            &avatar.body,
            &s.posed,
            BODY_TARGETS,
            &mut s.retargeted,
        );
        let mut displacement = 0.0f32;
        for (l, limb) in rig.limbs.iter().enumerate() {
            let (Some(limb), true) = (limb, active[l]) else {
                continue;
            };
            for &j in limb.targets[..limb.target_count]
                .iter()
                .chain(std::iter::once(&limb.mid_target))
            {
                if s.retargeted.is_valid(j) {
                    let step = (s.retargeted.position_ws[j] - s.attracted[j]) * alpha;
                    if step.is_finite() {
                        s.attracted[j] += step;
                        displacement = displacement.max(step.length());
                    }
                }
            }
        }
        for (l, limb) in rig.limbs.iter().enumerate() {
            let Some(limb) = limb else { continue };
            s.ratio[l] = selection_ratio(limb, &s.retargeted);
            let mid_ws = s.world[limb.chain.mid].translation.into();
            let mut g = effector_goal(
                limb,
                &s.attracted,
                s.performer_rotation[l],
                s.ratio[l],
                mid_ws,
            );
            g.active &= active[l];
            s.goals[l] = g;
        }
        apply_goals(avatar, rig, &s.goals, &mut s.world, pose);
        result.iterations = it + 1;
        if displacement < params.tolerance_m {
            result.converged = true;
            break;
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::TwoBoneChain;
    use crate::skeleton::Side;

    fn limb() -> LimbRig {
        LimbRig {
            side: Side::Right,
            leg: false,
            chain: TwoBoneChain {
                root: 0,
                mid: 1,
                end: 2,
            },
            mid_target: 14,
            targets: [0, 1, 2, 6],
            target_count: 3,
            model_es: [
                Vec3::new(0.0, -0.02, 0.0),
                Vec3::new(0.08, -0.02, 0.03),
                Vec3::new(0.08, -0.02, -0.03),
                Vec3::ZERO,
            ],
            ramp_m: 0.1,
        }
    }

    #[test]
    fn ratio_zero_keeps_the_performer_rotation_and_the_centroid() {
        // Targets rigidly rotated by 90° about Y and moved: with r = 0 the
        // rotation is the performer's, and the wrist is placed so that the
        // model centroid (rotated by it) lands on the attracted centroid.
        let l = limb();
        let q_rb = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let t = Vec3::new(0.1, 1.0, 0.3);
        let mut a = [Vec3::ZERO; TARGET_COUNT];
        for k in 0..3 {
            a[l.targets[k]] = q_rb * l.model_es[k] + t;
        }
        a[14] = Vec3::new(0.0, 1.2, -0.2);
        let perf = Quat::from_rotation_x(0.3);
        let g = effector_goal(&l, &a, perf, 0.0, Vec3::ZERO);
        assert!(g.rotation_ws.dot(perf).abs() > 1.0 - 1e-6);
        let qc = (l.model_es[0] + l.model_es[1] + l.model_es[2]) / 3.0;
        let ac = (a[0] + a[1] + a[2]) / 3.0;
        assert!((g.position_ws + perf * qc).distance(ac) < 1e-5);
        assert_eq!(g.pole_ws, a[14]);
        // r = 1: the rigid body's rotation and translation exactly.
        let g1 = effector_goal(&l, &a, perf, 1.0, Vec3::ZERO);
        assert!(g1.rotation_ws.dot(q_rb).abs() > 1.0 - 1e-5);
        assert!(g1.position_ws.distance(t) < 1e-5);
    }

    #[test]
    fn selection_ratio_is_max_lambda_gated_by_the_ramp() {
        // λ = 0.8 at contact → 0.8; the same λ at half the ramp → 0.4
        // (smoothstep(1/2) = 1/2); beyond the ramp → 0.
        let l = limb();
        let mut ret = Retargeted::new();
        ret.valid = 0b111;
        ret.max_weight[0] = 0.8;
        ret.max_weight[1] = 0.3;
        for d in [0.0f32, 0.05, 0.2] {
            ret.nearest_distance = [f32::INFINITY; TARGET_COUNT];
            ret.nearest_distance[2] = d;
            let expected = 0.8 * super::super::ramp(d, 0.1);
            assert!((selection_ratio(&l, &ret) - expected).abs() < 1e-6, "d={d}");
        }
    }
}

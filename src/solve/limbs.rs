//! The limb convergence loop (paper §3.3.2). Per iteration: pose the avatar's
//! coarse body and retro-project every target (Equation 1); attract the
//! avatar's targets towards the retro-projections (secant-accelerated); per
//! arm and leg, fit the effector's rest-calibrated rigid body, blend its
//! orientation with the performer's by the selection ratio and solve the
//! two-bone IK from the frame's initial pose. Stops when no target moved more
//! than 1 mm, or at the iteration cap. Positions are world metres. The feet
//! anchor removes the legs' common horizontal mode, a near-null mode of the
//! fixed point. Why each choice, with the figures measured: `docs/limbs.md`.

use glam::{Affine3A, Quat, Vec3};

use super::kinematics::PoseTracker;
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
    /// Secant (Anderson) acceleration of the attraction (`attract_limb`;
    /// off by default, see the module docs).
    pub accelerate: bool,
    /// Iteration cap of a cold start (no warm start: the first frame, after
    /// a reset, or with warm start off), where the loop starts from the
    /// direct pose, centimetres from its fixed point.
    pub cold_max_iterations: u8,
    /// Anchor the legs' common horizontal mode to the initial pose's feet
    /// ([`anchor_feet`], see the module docs).
    pub anchor_feet: bool,
    /// Soft-reach start of the arms' two-bone IK, fraction of full reach in
    /// (0, 1] (1 = off; see the module docs, "Soft reach").
    pub arm_soft_reach: f32,
    /// Soft-reach start of the legs' two-bone IK (1 = off).
    pub leg_soft_reach: f32,
    /// Solve the legs first (arms held at the initial pose), then the arms
    /// on the solved legs, instead of all four limbs together (see the
    /// module docs, "Legs, then arms").
    pub legs_then_arms: bool,
}

impl LimbParams {
    /// α = 0.6, 1 mm, 6 iterations (also from a cold start), feet
    /// anchored, not accelerated (see the module docs: with the anchor the
    /// accelerated, warm-started loop converges without drifting, but its
    /// output jitters more), arms' soft reach from 95 % of the reach, legs
    /// exact, all limbs together.
    pub const DEFAULT: LimbParams = LimbParams {
        attraction: 0.6,
        tolerance_m: 1e-3,
        max_iterations: 6,
        accelerate: false,
        cold_max_iterations: 6,
        anchor_feet: true,
        arm_soft_reach: 0.95,
        leg_soft_reach: 1.0,
        legs_then_arms: false,
    };
}

impl LimbParams {
    /// The two-bone IK soft-reach start of a leg or an arm, in (0, 1].
    pub fn soft_start(&self, leg: bool) -> f32 {
        let s = if leg {
            self.leg_soft_reach
        } else {
            self.arm_soft_reach
        };
        if s > 0.0 && s <= 1.0 {
            s
        } else {
            1.0
        }
    }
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
    /// Soft-reach start of the two-bone IK as a fraction of the limb's full
    /// reach ([`TwoBoneOptions::soft_start`]; 1 = off, the target met
    /// exactly where reachable). See [`LimbParams::arm_soft_reach`].
    pub soft_start: f32,
}

impl Default for EffectorGoal {
    fn default() -> Self {
        Self {
            position_ws: Vec3::ZERO,
            rotation_ws: Quat::IDENTITY,
            pole_ws: Vec3::ZERO,
            active: false,
            soft_start: 1.0,
        }
    }
}

/// Preallocated buffers of the avatar side (shared by the limb and finger loops).
#[derive(Clone, Debug)]
pub struct AvatarScratch {
    /// World transforms of the current pose.
    pub world: Vec<Affine3A>,
    /// The posed coarse body (written through `posing` only).
    pub posed: PosedBody,
    /// What `posed` was posed with: re-poses only what moved.
    pub posing: PoseTracker,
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
    /// Targets of the initial (direct) pose of this frame, world, metres.
    pub initial: [Vec3; TARGET_COUNT],
    /// Each limb's effector joint (wrist, ankle) in the initial pose,
    /// world, metres ([`save_initial_limbs`]): the foot lock's guide.
    pub initial_effector_ws: [Vec3; LIMB_COUNT],
    /// Hips world rotation of the initial pose (the warm start's frame).
    pub world_from_hips: Quat,
    /// Local rotations of each limb's root and mid joints in the initial
    /// pose: every IK pass starts from them ([`apply_goals_from_initial`]).
    pub initial_limb_rotations: [[Quat; 2]; LIMB_COUNT],
    /// Each limb's elbow/knee target offset from its mid joint, in the mid
    /// joint's frame, metres (from the initial pose; the target is rigid on
    /// that joint): the IK's pole is the attracted target minus it.
    pub mid_offset_ls: [Vec3; LIMB_COUNT],
}

/// Where the limb loop starts, carried from the previous frame (the warm
/// start of [`super::temporal`]). The retargeting offset (a bigger belly,
/// shorter arms) persists from frame to frame while the motion between
/// frames is millimetres, so the converged targets are carried as offsets
/// from the frame's initial-pose targets, in the hips frame: they follow the
/// performer's motion of this frame, and the loop starts near its fixed
/// point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarmStart {
    /// Converged target minus initial-pose target, hips frame, metres.
    pub offset_hs: [Vec3; TARGET_COUNT],
    /// Selection ratio per limb at convergence.
    pub ratio: [f32; LIMB_COUNT],
}

impl WarmStart {
    /// The warm start of the converged state `s` (after [`converge`]);
    /// `None` when a body-level offset is not finite.
    pub fn of(s: &AvatarScratch) -> Option<WarmStart> {
        let hips_from_world = s.world_from_hips.inverse();
        let mut offset_hs = [Vec3::ZERO; TARGET_COUNT];
        for j in 0..BODY_TARGET_COUNT {
            offset_hs[j] = hips_from_world * (s.attracted[j] - s.initial[j]);
            if !offset_hs[j].is_finite() {
                return None;
            }
        }
        Some(WarmStart {
            offset_hs,
            ratio: s.ratio,
        })
    }
}

impl AvatarScratch {
    /// Buffers for `avatar`.
    pub fn new(avatar: &CharacterSetup) -> Self {
        Self {
            world: vec![Affine3A::IDENTITY; avatar.skeleton.len()],
            posed: {
                let mut p = PosedBody::new(&avatar.body);
                p.floor_y = avatar.rest.floor_y();
                p
            },
            posing: PoseTracker::new(avatar.skeleton.len()),
            retargeted: Retargeted::new(),
            attracted: [Vec3::ZERO; TARGET_COUNT],
            performer_rotation: [Quat::IDENTITY; LIMB_COUNT],
            ratio: [0.0; LIMB_COUNT],
            goals: [EffectorGoal::default(); LIMB_COUNT],
            initial: [Vec3::ZERO; TARGET_COUNT],
            world_from_hips: Quat::IDENTITY,
            initial_limb_rotations: [[Quat::IDENTITY; 2]; LIMB_COUNT],
            initial_effector_ws: [Vec3::ZERO; LIMB_COUNT],
            mid_offset_ls: [Vec3::ZERO; LIMB_COUNT],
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
/// current elbow/knee (pole fallback) and `mid_offset_ws` the elbow/knee
/// target's offset from that joint (world, metres).
///
/// The pole is the joint the attracted elbow/knee target implies,
/// `attracted − mid_offset_ws`, not the target itself: the target lies on
/// the skin (behind the elbow, in front of the knee), so on a nearly
/// straight limb it is on the far side of the root–end line from the bend,
/// and a pole there flips the bend plane (measured: 170° of upper-arm twist
/// on a T-pose of a Mixamo rig retargeted onto itself).
pub fn effector_goal(
    limb: &LimbRig,
    attracted: &[Vec3; TARGET_COUNT],
    performer_ws: Quat,
    ratio: f32,
    mid_ws: Vec3,
    mid_offset_ws: Vec3,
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
    let pole = attracted[limb.mid_target] - mid_offset_ws;
    EffectorGoal {
        position_ws,
        rotation_ws,
        pole_ws: if pole.is_finite() { pole } else { mid_ws },
        active: n > 0,
        soft_start: 1.0,
    }
}

/// Weight floor of a leg in [`anchor_feet`]: with both feet in contact
/// (`r = 1`) the common mode is still anchored, with equal weights.
const ANCHOR_WEIGHT_FLOOR: f32 = 0.05;

/// Anchors the legs' common horizontal mode of the retro-projection `ret`
/// to the initial (direct) pose's targets `initial` (see the module docs):
/// the legs' targets (soles and knees) are shifted horizontally by one
/// common vector so that the weighted mean, over the active legs, of each
/// leg's mean sole offset `p'_j − initial_j` has no horizontal component.
/// Leg `l` weighs `1 − r_l + 0.05` (`r_l` its selection ratio on `ret`): a
/// foot in contact (on the other shin, under a hand) leaves the anchoring
/// to the planted one. What the egocentric coordinates say about the feet
/// relative to each other, and every height, is kept. Returns the shift
/// applied, metres (zero with fewer than one valid leg).
/// Identity: on a retro-projection whose soles sit on the initial ones
/// horizontally, nothing moves.
pub fn anchor_feet(
    limbs: &[Option<LimbRig>; LIMB_COUNT],
    active: [bool; LIMB_COUNT],
    initial: &[Vec3; TARGET_COUNT],
    ret: &mut Retargeted,
) -> Vec3 {
    let (mut sum, mut weight) = (Vec3::ZERO, 0.0f32);
    for (l, limb) in limbs.iter().enumerate() {
        let (Some(limb), true) = (limb, active[l]) else {
            continue;
        };
        if !limb.leg {
            continue;
        }
        let (mut d, mut n) = (Vec3::ZERO, 0u32);
        for &j in &limb.targets[..limb.target_count] {
            let o = ret.position_ws[j] - initial[j];
            if ret.is_valid(j) && o.is_finite() {
                d += o;
                n += 1;
            }
        }
        if n == 0 {
            continue;
        }
        let w = 1.0 - selection_ratio(limb, ret) + ANCHOR_WEIGHT_FLOOR;
        sum += d * (w / n as f32);
        weight += w;
    }
    if weight <= 0.0 {
        return Vec3::ZERO;
    }
    let shift = Vec3::new(sum.x / weight, 0.0, sum.z / weight);
    if !shift.is_finite() {
        return Vec3::ZERO;
    }
    for (l, limb) in limbs.iter().enumerate() {
        let (Some(limb), true) = (limb, active[l]) else {
            continue;
        };
        if !limb.leg {
            continue;
        }
        for &j in limb.targets[..limb.target_count]
            .iter()
            .chain(std::iter::once(&limb.mid_target))
        {
            ret.position_ws[j] -= shift;
        }
    }
    shift
}

/// The previous iterate of one limb's targets, for the accelerated step.
#[derive(Clone, Copy, Debug)]
struct AttractionHistory {
    /// Targets `a` and residuals `f = p' − a` of the previous iteration,
    /// in the limb's target order (palm/sole targets, then the mid target).
    a: [Vec3; 5],
    f: [Vec3; 5],
    /// `Σ |f|²` of the previous iteration (∞: no history).
    norm2: f32,
}

impl AttractionHistory {
    const EMPTY: AttractionHistory = AttractionHistory {
        a: [Vec3::ZERO; 5],
        f: [Vec3::ZERO; 5],
        norm2: f32::INFINITY,
    };
}

/// Largest secant coefficient |γ| of the accelerated step (see
/// [`attract_limb`]): a mode that shrinks by `ρ` per plain step is
/// extrapolated by `γ ≈ ρ / (1 − ρ)`; 20 covers `ρ ≤ 0.95`.
const MAX_SECANT: f32 = 20.0;

/// Attracts the targets of `limb` (effector targets and mid target)
/// towards their retro-projections and returns the largest displacement,
/// metres. Plain step `a ← a + α f`, `f = p' − a`. With `accelerate`, the
/// step is Anderson's (type II, depth 1, one coefficient per limb):
/// `a ← a + α f − γ (Δa + α Δf)`, `γ = ⟨Δf, f⟩ / ⟨Δf, Δf⟩`, Δ = change
/// since the previous iteration — the secant step along the direction the
/// last two iterations moved in. It matters because a target's
/// retro-projection follows the *other* limbs (a sole is placed mostly from
/// the other leg): the common motion of two coupled limbs shrinks by only
/// ≈ 0.93 per plain step, which the secant step removes in one. Where the
/// residual grew (a nonlinearity: a new dominant element, the IK at reach)
/// the history is dropped and the plain step taken. Identity: for a
/// constant `p'` (no coupling) the first step is the plain one and the
/// second lands on `p'` exactly.
fn attract_limb(
    limb: &LimbRig,
    ret: &Retargeted,
    alpha: f32,
    accelerate: bool,
    attracted: &mut [Vec3; TARGET_COUNT],
    h: &mut AttractionHistory,
) -> f32 {
    let n = limb.target_count;
    let index = |k: usize| {
        if k < n {
            limb.targets[k]
        } else {
            limb.mid_target
        }
    };
    let mut f = [Vec3::ZERO; 5];
    let mut norm2 = 0.0f32;
    for (k, fk) in f.iter_mut().enumerate().take(n + 1) {
        let j = index(k);
        if ret.is_valid(j) {
            let r = ret.position_ws[j] - attracted[j];
            if r.is_finite() {
                *fk = r;
                norm2 += r.length_squared();
            }
        }
    }
    let mut gamma = 0.0f32;
    if accelerate && norm2 <= h.norm2 && h.norm2.is_finite() {
        let (mut num, mut den) = (0.0f32, 0.0f32);
        for k in 0..=n {
            let df = f[k] - h.f[k];
            num += df.dot(f[k]);
            den += df.length_squared();
        }
        if den > 1e-14 {
            gamma = (num / den).clamp(-MAX_SECANT, MAX_SECANT);
        }
    }
    let mut displacement = 0.0f32;
    for k in 0..=n {
        let j = index(k);
        let a = attracted[j];
        let step = alpha * f[k] - gamma * ((a - h.a[k]) + alpha * (f[k] - h.f[k]));
        h.a[k] = a;
        h.f[k] = f[k];
        if step.is_finite() {
            attracted[j] = a + step;
            displacement = displacement.max(step.length());
        }
    }
    h.norm2 = if accelerate && norm2 > h.norm2 {
        // Residual grew: restart the secant from this iterate.
        f32::INFINITY
    } else {
        norm2
    };
    displacement
}

/// The soft-reach ease of a root–target distance `d` for a limb of full
/// reach `reach`, easing from `start · reach`:
/// `f(d) = d` below, `ds + span (1 − e^(−(d − ds)/span))` above
/// (`ds = start · reach`, `span = reach − ds`), which approaches the reach
/// asymptotically with slope 1 at `ds`.
pub fn soft_distance(d: f32, reach: f32, start: f32) -> f32 {
    let ds = start * reach;
    let span = reach - ds;
    if d <= ds || span <= 0.0 {
        d
    } else {
        ds + span * (1.0 - (-(d - ds) / span).exp())
    }
}

/// Goal-to-initial distance over which [`soft_target`] fades in, metres.
pub const SOFT_FADE_M: f32 = 0.005;

/// The IK target of `input` after the soft reach from `start` (fraction of
/// the reach; ≥ 1: unchanged), faded in by the distance from the target to
/// the end joint of the pose the IK starts from (`input.end_ws`, the
/// frame's initial pose) over [`SOFT_FADE_M`]: a goal where the initial
/// pose already puts the effector is met exactly (avatar = performer stays
/// the identity: a straight T-pose arm stays straight), a goal the loop
/// moved by 5 mm or more gets the full ease (measured: a 2 cm fade left the
/// ogre's walk at 1.82 against 1.30, its elbows hanging within centimetres
/// of their initial place). Within the fade the slope gains at most
/// `(d − f(d)) / 5 mm` (≤ 1.84 % of the reach over 5 mm). Targets nearer
/// than the soft start are exact.
pub fn soft_target(input: &TwoBoneInput, start: f32) -> Vec3 {
    let (a, t) = (input.root_ws, input.target_ws);
    let reach = (input.mid_ws - a).length() + (input.end_ws - input.mid_ws).length();
    let to = t - a;
    let d = to.length();
    if !(start < 1.0 && reach > 0.0 && d > start * reach && to.is_finite()) {
        return t;
    }
    let fade = ((t - input.end_ws).length() / SOFT_FADE_M).clamp(0.0, 1.0);
    let d_eff = d + fade * (soft_distance(d, reach, start) - d);
    a + to * (d_eff / d)
}

/// Solves every active goal's two-bone IK and sets its effector's world
/// rotation, writing `pose` and leaving `world` as its forward kinematics.
/// Limbs are independent subtrees, so one FK pass serves all four IK solves.
///
/// Precondition: `world` is the forward kinematics of `pose` (only the
/// active limbs' subtrees are recomputed, [`SolverRig::limb_subtrees`]).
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
        let mut input = input;
        input.target_ws = soft_target(&input, goal.soft_start);
        let sol = solve_two_bone(&input, &TwoBoneOptions::default());
        apply_two_bone(sk, world, c, &sol, pose);
        any = true;
    }
    if !any {
        return;
    }
    // Incremental FK (bit for bit the full passes, see
    // `Skeleton::update_world_transforms`): the IK moved the active limbs'
    // root and mid joints only, and the end rotation reads its parent on
    // the root → end chain.
    for (l, goal) in goals.iter().enumerate() {
        if rig.limbs[l].is_some() && goal.active {
            sk.update_world_transforms(pose, &rig.limb_paths[l], world);
        }
    }
    for (limb, goal) in rig.limbs.iter().zip(goals) {
        let (Some(limb), true) = (limb, goal.active) else {
            continue;
        };
        let end = limb.chain.end;
        let parent = sk.parents[end].map_or(Quat::IDENTITY, |p| rotation_of(&world[p]));
        pose.local_rotations[end] = (parent.inverse() * goal.rotation_ws).normalize();
    }
    for (l, goal) in goals.iter().enumerate() {
        if rig.limbs[l].is_some() && goal.active {
            sk.update_world_transforms(pose, &rig.limb_subtrees[l], world);
        }
    }
}

/// Saves the initial local rotations of every limb's root and mid joints
/// into `s` (see [`apply_goals_from_initial`]).
pub fn save_initial_limbs(rig: &SolverRig, pose: &Pose, s: &mut AvatarScratch) {
    for (l, limb) in rig.limbs.iter().enumerate() {
        if let Some(limb) = limb {
            let c = limb.chain;
            s.initial_limb_rotations[l] =
                [pose.local_rotations[c.root], pose.local_rotations[c.mid]];
            if let Some(m) = s.world.get(c.end) {
                s.initial_effector_ws[l] = m.translation.into();
            }
        }
    }
}

/// [`apply_goals`] from the initial pose: every active limb's root and mid
/// joints are first reset to `s.initial_limb_rotations` (saved by
/// [`save_initial_limbs`]), so the limbs' pose is a function of the goals
/// and the frame's initial pose only. Applying the two-bone IK's deltas on
/// top of the previous iteration instead makes the bones' twist (which the
/// IK leaves free: a shortest-arc delta) depend on how many passes ran and
/// on the path, and the twist turns the thigh, shin and arm capsules that
/// the other limbs' retro-projections read: the loop then does not settle
/// below ~0.1 mm and the output trembles.
pub fn apply_goals_from_initial(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    s: &mut AvatarScratch,
    pose: &mut Pose,
) {
    for (l, (limb, goal)) in rig.limbs.iter().zip(&s.goals).enumerate() {
        let (Some(limb), true) = (limb, goal.active) else {
            continue;
        };
        let c = limb.chain;
        let [root, mid] = s.initial_limb_rotations[l];
        pose.local_rotations[c.root] = root;
        pose.local_rotations[c.mid] = mid;
        // The IK reads the chain only (its subtree is updated after it).
        avatar
            .skeleton
            .update_world_transforms(pose, &rig.limb_paths[l], &mut s.world);
    }
    apply_goals(avatar, rig, &s.goals, &mut s.world, pose);
}

/// Result of [`converge`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoopResult {
    /// Iterations run.
    pub iterations: u8,
    /// Whether the displacement criterion was met.
    pub converged: bool,
}

/// Each present limb's effector goal from the attracted targets and its
/// selection ratio `s.ratio[l]` (the elbow/knee as swivel hint), inactive
/// where `active` says so.
pub fn set_goals(
    rig: &SolverRig,
    params: &LimbParams,
    active: [bool; LIMB_COUNT],
    s: &mut AvatarScratch,
) {
    for (l, limb) in rig.limbs.iter().enumerate() {
        let Some(limb) = limb else { continue };
        let mid = &s.world[limb.chain.mid];
        let mid_ws = mid.translation.into();
        let mid_offset_ws = rotation_of(mid) * s.mid_offset_ls[l];
        let mut g = effector_goal(
            limb,
            &s.attracted,
            s.performer_rotation[l],
            s.ratio[l],
            mid_ws,
            mid_offset_ws,
        );
        g.active &= active[l];
        g.soft_start = params.soft_start(limb.leg);
        s.goals[l] = g;
    }
}

/// Runs the limb loop from `pose` (the initial pose, updated in place) for
/// the performer frame `frame`. `active[l]` switches limbs (a degraded limb
/// keeps its initial pose). With `warm` (the previous frame's
/// [`WarmStart`]) the attraction starts from its targets and the limbs are
/// posed on them before the first retro-projection, instead of starting
/// from the initial pose.
/// Allocation-free.
#[allow(clippy::too_many_arguments)]
pub fn converge(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    frame: &EgoFrame,
    params: &LimbParams,
    active: [bool; LIMB_COUNT],
    warm: Option<&WarmStart>,
    s: &mut AvatarScratch,
    pose: &mut Pose,
) -> LoopResult {
    avatar.skeleton.world_transforms(pose, &mut s.world);
    save_initial_limbs(rig, pose, s);
    for (l, limb) in rig.limbs.iter().enumerate() {
        if let Some(limb) = limb {
            s.performer_rotation[l] = rotation_of(&s.world[limb.chain.end]);
        }
    }
    s.posing.pose(&avatar.body, &s.world, &mut s.posed);
    s.initial = s.posed.targets_ws;
    for (l, limb) in rig.limbs.iter().enumerate() {
        if let Some(limb) = limb {
            let m = &s.world[limb.chain.mid];
            let off = s.posed.targets_ws[limb.mid_target] - Vec3::from(m.translation);
            s.mid_offset_ls[l] = if off.is_finite() {
                rotation_of(m).inverse() * off
            } else {
                Vec3::ZERO
            };
        }
    }
    s.attracted = s.posed.targets_ws;
    s.world_from_hips = rotation_of(&s.world[rig.hips]);
    let mut posed_is_current = true;
    if let Some(w) = warm {
        for j in 0..BODY_TARGET_COUNT {
            let p = s.initial[j] + s.world_from_hips * w.offset_hs[j];
            if p.is_finite() {
                s.attracted[j] = p;
            }
        }
        // Pose the limbs on the carried targets before the first decode, so
        // that it sees every other limb where it converged last frame (the
        // decode of a hand depends on the other arm and the legs): the loop
        // then starts at last frame's fixed point moved by this frame's
        // motion instead of at the direct pose.
        for (l, limb) in rig.limbs.iter().enumerate() {
            if limb.is_some() {
                s.ratio[l] = w.ratio[l].clamp(0.0, 1.0);
            }
        }
        set_goals(rig, params, active, s);
        apply_goals_from_initial(avatar, rig, s, pose);
        posed_is_current = false;
    }
    let cap = if warm.is_some() {
        params.max_iterations
    } else {
        params.max_iterations.max(params.cold_max_iterations)
    }
    .max(1);
    if !params.legs_then_arms {
        return iterate(
            avatar,
            rig,
            frame,
            params,
            active,
            active,
            true,
            cap,
            posed_is_current,
            s,
            pose,
        );
    }
    let mut legs = active;
    for (l, limb) in rig.limbs.iter().enumerate() {
        legs[l] &= limb.is_some_and(|limb| limb.leg);
    }
    let first = iterate(
        avatar,
        rig,
        frame,
        params,
        legs,
        legs,
        false,
        cap,
        posed_is_current,
        s,
        pose,
    );
    let mut arms = active;
    for l in 0..LIMB_COUNT {
        arms[l] &= !legs[l];
    }
    let second = iterate(
        avatar, rig, frame, params, arms, active, false, cap, false, s, pose,
    );
    LoopResult {
        iterations: first.iterations.saturating_add(second.iterations),
        converged: first.converged && second.converged,
    }
}

/// The decode mask of the limbs in `block`: their effector and mid targets.
fn block_targets(rig: &SolverRig, block: [bool; LIMB_COUNT]) -> u32 {
    let mut bits = 0u32;
    for (l, limb) in rig.limbs.iter().enumerate() {
        let (Some(limb), true) = (limb, block[l]) else {
            continue;
        };
        for &j in &limb.targets[..limb.target_count] {
            bits |= 1 << j;
        }
        bits |= 1 << limb.mid_target;
    }
    bits & BODY_TARGETS
}

/// Iterates the limbs of `block` (decode, attract, goals, IK) up to `cap`
/// times; the limbs of `posed` outside the block keep their current goals
/// (posed again from them, unchanged) or, when not in `posed`, their
/// initial pose. `posed_is_current`: `s.posed` is the body of `s.world`.
/// `all`: the block is every limb (decode every body-level target).
#[allow(clippy::too_many_arguments)]
fn iterate(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    frame: &EgoFrame,
    params: &LimbParams,
    block: [bool; LIMB_COUNT],
    posed: [bool; LIMB_COUNT],
    all: bool,
    cap: u8,
    mut posed_is_current: bool,
    s: &mut AvatarScratch,
    pose: &mut Pose,
) -> LoopResult {
    let alpha = params.attraction.clamp(1e-3, 1.0);
    let mut history = [AttractionHistory::EMPTY; LIMB_COUNT];
    let mut result = LoopResult {
        iterations: 0,
        converged: false,
    };
    // `all` (every limb together): every body target is decoded and every
    // present limb's ratio refreshed; a block decodes and refreshes its own.
    let targets = if all {
        BODY_TARGETS
    } else {
        block_targets(rig, block)
    };
    let anchor = params.anchor_feet
        && rig
            .limbs
            .iter()
            .zip(block)
            .any(|(l, b)| b && l.is_some_and(|l| l.leg));
    for it in 0..cap {
        if !posed_is_current {
            // The body-level targets weigh no finger capsule: those are
            // posed by the finger loop.
            s.posing.pose_except(
                &avatar.body,
                &s.world,
                &rig.finger_only_joints,
                &mut s.posed,
            );
        }
        posed_is_current = false;
        // The limb loop reads the body-level targets only (the fingertips,
        // decoded by the finger loop, are most of the cost: they weigh all
        // 65 elements).
        decode_targets(frame, &avatar.body, &s.posed, targets, &mut s.retargeted);
        if anchor {
            anchor_feet(&rig.limbs, block, &s.initial, &mut s.retargeted);
        }
        let mut displacement = 0.0f32;
        for (l, limb) in rig.limbs.iter().enumerate() {
            let (Some(limb), true) = (limb, block[l]) else {
                continue;
            };
            displacement = displacement.max(attract_limb(
                limb,
                &s.retargeted,
                alpha,
                params.accelerate,
                &mut s.attracted,
                &mut history[l],
            ));
        }
        for (l, limb) in rig.limbs.iter().enumerate() {
            if let (Some(limb), true) = (limb, all || block[l]) {
                s.ratio[l] = selection_ratio(limb, &s.retargeted);
            }
        }
        set_goals(rig, params, posed, s);
        apply_goals_from_initial(avatar, rig, s, pose);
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
        let g = effector_goal(&l, &a, perf, 0.0, Vec3::ZERO, Vec3::ZERO);
        assert!(g.rotation_ws.dot(perf).abs() > 1.0 - 1e-6);
        let qc = (l.model_es[0] + l.model_es[1] + l.model_es[2]) / 3.0;
        let ac = (a[0] + a[1] + a[2]) / 3.0;
        assert!((g.position_ws + perf * qc).distance(ac) < 1e-5);
        assert_eq!(g.pole_ws, a[14]);
        // r = 1: the rigid body's rotation and translation exactly.
        let g1 = effector_goal(&l, &a, perf, 1.0, Vec3::ZERO, Vec3::ZERO);
        assert!(g1.rotation_ws.dot(q_rb).abs() > 1.0 - 1e-5);
        assert!(g1.position_ws.distance(t) < 1e-5);
    }

    /// Runs two attraction steps of `limb()` with `p' = c + k a` per target.
    fn two_steps(k: f32, accelerate: bool) -> ([Vec3; TARGET_COUNT], [Vec3; 4]) {
        let l = limb();
        let mut ret = Retargeted::new();
        let ids = [0usize, 1, 2, 14];
        for &j in &ids {
            ret.valid |= 1 << j;
        }
        let c = [
            Vec3::new(0.1, 0.9, 0.2),
            Vec3::new(0.2, 0.9, 0.2),
            Vec3::new(0.2, 0.9, 0.1),
            Vec3::new(0.0, 1.2, 0.0),
        ];
        let mut a = [Vec3::ZERO; TARGET_COUNT];
        let mut h = AttractionHistory::EMPTY;
        for _ in 0..2 {
            for (n, &j) in ids.iter().enumerate() {
                ret.position_ws[j] = c[n] + a[j] * k;
            }
            attract_limb(&l, &ret, 0.6, accelerate, &mut a, &mut h);
        }
        let fixed = c.map(|c| c / (1.0 - k));
        (a, fixed)
    }

    #[test]
    fn the_secant_step_lands_on_a_linear_fixed_point_in_two_steps() {
        // p' = c + k a has the fixed point a* = c / (1 − k). The first step
        // is the plain one; the second is the secant through the two
        // residuals of an affine map, which is exact (see attract_limb's
        // docs). With k = 0.9 (a sole placed from the other leg) plain
        // steps close only 1 − 0.94² ≈ 12 % of the gap in two steps.
        let (a, fixed) = two_steps(0.9, true);
        for (n, &j) in [0usize, 1, 2, 14].iter().enumerate() {
            assert!(
                a[j].distance(fixed[n]) < 1e-4,
                "{j}: {} vs {}",
                a[j],
                fixed[n]
            );
        }
        let (plain, fixed) = two_steps(0.9, false);
        assert!(plain[0].distance(fixed[0]) > 0.5 * fixed[0].length());
        // No coupling (k = 0): the second step lands on p' = c exactly.
        let (a, fixed) = two_steps(0.0, true);
        assert!(a[1].distance(fixed[1]) < 1e-6);
    }

    #[test]
    fn the_feet_anchor_removes_the_legs_common_horizontal_mode_only() {
        // Two legs whose retro-projections sit at the initial targets moved
        // by (0.1, 0.02, −0.04) for the left leg and (0.3, −0.01, 0.0) for
        // the right one, both far from every element (r = 0, equal
        // weights): the common horizontal offset is the mean,
        // (0.2, ·, −0.02); it is removed from both legs' soles and knees,
        // heights untouched, so the feet keep their relative placement
        // (0.2, ·, −0.04) and the weighted mean offset becomes 0.
        let leg = |side: Side, targets: [usize; 4], mid: usize| LimbRig {
            side,
            leg: true,
            mid_target: mid,
            targets,
            ..limb()
        };
        let mut limbs = [None; LIMB_COUNT];
        limbs[0] = Some(limb()); // an arm: untouched
        limbs[2] = Some(leg(Side::Left, [6, 7, 8, 0], 16));
        limbs[3] = Some(leg(Side::Right, [9, 10, 11, 0], 17));
        let mut initial = [Vec3::ZERO; TARGET_COUNT];
        for (j, p) in initial.iter_mut().enumerate() {
            *p = Vec3::new(0.01 * j as f32, 0.1, -0.02 * j as f32);
        }
        let mut ret = Retargeted::new();
        let (dl, dr) = (Vec3::new(0.1, 0.02, -0.04), Vec3::new(0.3, -0.01, 0.0));
        for j in 0..TARGET_COUNT {
            ret.valid |= 1 << j;
            ret.position_ws[j] = initial[j] + Vec3::splat(0.5);
        }
        for j in [6, 7, 8, 16] {
            ret.position_ws[j] = initial[j] + dl;
        }
        for j in [9, 10, 11, 17] {
            ret.position_ws[j] = initial[j] + dr;
        }
        let before = ret.position_ws;
        let shift = anchor_feet(&limbs, [true; LIMB_COUNT], &initial, &mut ret);
        assert!(shift.distance(Vec3::new(0.2, 0.0, -0.02)) < 1e-6, "{shift}");
        for j in [6, 7, 8, 16] {
            let o = ret.position_ws[j] - initial[j];
            assert!(o.distance(Vec3::new(-0.1, 0.02, -0.02)) < 1e-6, "{j}: {o}");
        }
        for j in [9, 10, 11, 17] {
            let o = ret.position_ws[j] - initial[j];
            assert!(o.distance(Vec3::new(0.1, -0.01, 0.02)) < 1e-6, "{j}: {o}");
        }
        // The arm's targets (0, 1, 2, 14) are not moved.
        for j in [0, 1, 2, 14] {
            assert_eq!(ret.position_ws[j], before[j]);
        }
        // A foot in contact (r = 1 on the right leg) leaves the anchor to
        // the other: weights 1.05 and 0.05.
        let mut ret2 = Retargeted::new();
        ret2.valid = u32::MAX >> (32 - TARGET_COUNT as u32);
        ret2.position_ws = before;
        ret2.max_weight[9] = 1.0;
        ret2.nearest_distance[9] = 0.0;
        let shift = anchor_feet(&limbs, [true; LIMB_COUNT], &initial, &mut ret2);
        let expected = (dl * 1.05 + dr * 0.05) / 1.1;
        assert!(shift.distance(Vec3::new(expected.x, 0.0, expected.z)) < 1e-6);
        // Identity: retro-projections on the initial targets do not move.
        let mut ret3 = Retargeted::new();
        ret3.valid = u32::MAX >> (32 - TARGET_COUNT as u32);
        ret3.position_ws = initial;
        assert_eq!(
            anchor_feet(&limbs, [true; LIMB_COUNT], &initial, &mut ret3),
            Vec3::ZERO
        );
        assert_eq!(ret3.position_ws, initial);
    }

    /// Elbow displacement per metre of wrist-target motion along the reach
    /// direction, for a 0.3 + 0.3 m arm with the target at `d` metres.
    fn elbow_gain(d: f32, soft_start: f32) -> f32 {
        let at = |d: f32| {
            let input = TwoBoneInput {
                root_ws: Vec3::ZERO,
                mid_ws: Vec3::new(0.3, 0.0, 0.0),
                end_ws: Vec3::new(0.3, 0.0, 0.3),
                target_ws: Vec3::new(d, 0.0, 0.0),
                pole_ws: Vec3::new(0.3, 0.0, 0.5),
            };
            solve_two_bone(&input, &TwoBoneOptions { soft_start }).mid_ws
        };
        let h = 1e-4;
        at(d + h).distance(at(d - h)) / (2.0 * h)
    }

    #[test]
    fn the_arms_soft_reach_bounds_the_elbow_gain_near_full_extension() {
        // Hard reach: with both bones l, the elbow's offset from the
        // shoulder–wrist line is √(l² − d²/4), whose derivative
        // d / (4 √(l² − d²/4)) grows without bound as d → 2l: at d = 0.599 m
        // (1 mm short of the 0.6 m reach) it is 0.599 / (4 · 0.0173) ≈ 8.7,
        // so millimetres of target noise become centimetres at the elbow
        // (the ogre's walking elbows jittered 16× the input's). The soft
        // reach from 0.95 L eases the distance exponentially: with
        // ε = L − d_eff = span·e^(−(d − 0.95 L)/span), span = 0.05 L, the
        // offset is ≈ √(l ε) and the gain ≈ L √ε / (4 √l · span), largest
        // at ε = span: L / (4 √(l · span)) = 0.6 / (4 √0.009) ≈ 1.58 (plus
        // the small motion along the axis), so ≤ 1.7 for every d.
        let p = LimbParams::DEFAULT;
        assert_eq!(p.soft_start(false), 0.95);
        assert_eq!(p.soft_start(true), 1.0);
        let hard = elbow_gain(0.599, 1.0);
        assert!(
            (hard - 0.599 / (4.0 * (0.09f32 - 0.599 * 0.599 / 4.0).sqrt())).abs() < 0.5,
            "{hard}"
        );
        let mut worst = 0.0f32;
        for k in 0..200 {
            let d = 0.45 + 0.2 * k as f32 / 200.0;
            worst = worst.max(elbow_gain(d, p.soft_start(false)));
        }
        assert!(worst < 1.7, "soft gain {worst}");
        assert!(hard > 5.0 * worst);
        // Below the soft start nothing changes: the target is met exactly.
        assert!((elbow_gain(0.5, 0.95) - elbow_gain(0.5, 1.0)).abs() < 1e-3);
        // Out-of-range settings mean "off".
        let off = LimbParams {
            arm_soft_reach: 0.0,
            leg_soft_reach: 1.5,
            ..p
        };
        assert_eq!((off.soft_start(false), off.soft_start(true)), (1.0, 1.0));
    }

    #[test]
    fn the_soft_target_is_exact_at_the_initial_wrist_and_fully_eased_beyond_the_fade() {
        // A straight 0.3 + 0.3 m arm along x (the T-pose): a goal on its own
        // wrist is unchanged (identity), whatever the soft start. A goal
        // 1 cm farther out (d = 0.61 m, ≥ 5 mm from the wrist) gets the full
        // ease: ds = 0.57, span = 0.03, f = 0.57 + 0.03 (1 − e^(−4/3)).
        let input = TwoBoneInput {
            root_ws: Vec3::ZERO,
            mid_ws: Vec3::new(0.3, 0.0, 0.0),
            end_ws: Vec3::new(0.6, 0.0, 0.0),
            target_ws: Vec3::new(0.6, 0.0, 0.0),
            pole_ws: Vec3::new(0.3, 0.0, -0.5),
        };
        assert_eq!(soft_target(&input, 0.95), input.target_ws);
        let far = TwoBoneInput {
            target_ws: Vec3::new(0.61, 0.0, 0.0),
            ..input
        };
        let f = 0.57 + 0.03 * (1.0 - (-(0.04f32 / 0.03)).exp());
        assert!((soft_target(&far, 0.95).x - f).abs() < 1e-5);
        assert_eq!(soft_target(&far, 1.0), far.target_ws);
        // Halfway through the fade (2.5 mm from the wrist): half the ease.
        let half = TwoBoneInput {
            target_ws: Vec3::new(0.6, 0.0025, 0.0),
            ..input
        };
        let d = half.target_ws.length();
        let expected = d + 0.5 * (soft_distance(d, 0.6, 0.95) - d);
        assert!((soft_target(&half, 0.95).length() - expected).abs() < 1e-5);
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

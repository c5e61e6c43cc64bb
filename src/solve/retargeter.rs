//! The per-frame API. [`Retargeter`] = one [`PerformerEncoder`] (the
//! performer's work: input repair, egocentric encoding, canonical pose) +
//! one [`AvatarSolver`] (the avatar's: initialisation, loops, filters).
//! To drive several avatars from one performer, use the two halves
//! directly: `let s = encoder.encode(&frame); for a in &mut solvers { a.solve(s); }`.
//!
//! [`Retargeter::solve_take`] is the batch call; with
//! [`SolveOptions::offline`] it looks ahead (see [`super::temporal`] for the
//! live switches and [`offline`](Retargeter::solve_take) below).

use std::str::FromStr;

use glam::Vec3;

pub use super::avatar_solver::{AvatarPose, AvatarSolver};
use super::clearance::{self, ClearanceParams};
use super::fingers::{self, FingerParams};
use super::limbs::{apply_goals, effector_goal, EffectorGoal, LimbParams};
pub use super::performer::{PerformerEncoder, PerformerFrame, PerformerState, Tracking};
use super::rig::{limb_index, AvatarSetup, PerformerSetup, LIMB_COUNT};
use crate::egocentric::layout::BODY_TARGET_COUNT;
use crate::error::{Error, Result};
use crate::filter::{lock_offline, plan_offline, smooth_vec3, DEFAULT_CUTOFF_HZ};
use crate::skeleton::{Pose, Side};
use crate::take::Take;

/// Retargeting method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// The paper's method: egocentric coordinates and convergence loops.
    Egocentric,
    /// The paper's baseline: normalised local-rotation transfer, Equation 2 root.
    Direct,
    /// Direct plus hand/foot IK to height-scaled effector positions.
    ScaledIk,
}

impl Method {
    /// Every method, egocentric first.
    pub const ALL: [Method; 3] = [Method::Egocentric, Method::Direct, Method::ScaledIk];

    /// The method's command-line name: `egocentric`, `direct`, `scaled-ik`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Egocentric => "egocentric",
            Method::Direct => "direct",
            Method::ScaledIk => "scaled-ik",
        }
    }
}

impl FromStr for Method {
    type Err = Error;
    /// Parses [`Method::name`] (case-insensitive; `scaled_ik` also accepted).
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "egocentric" | "ego" => Ok(Method::Egocentric),
            "direct" => Ok(Method::Direct),
            "scaled-ik" | "scaled_ik" | "scaledik" => Ok(Method::ScaledIk),
            _ => Err(Error::invalid(
                "method",
                format!("unknown method '{s}' (known: egocentric, direct, scaled-ik)"),
            )),
        }
    }
}

/// Options of the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Which method.
    pub method: Method,
    /// Limb loop parameters.
    pub limbs: LimbParams,
    /// Finger loop parameters.
    pub finger_params: FingerParams,
    /// Run the finger loop (egocentric only).
    pub fingers: bool,
    /// Turn the arms' elbows out of the avatar's own trunk, head and legs
    /// after the limb loop (egocentric only; [`super::clearance`]; off by
    /// default).
    pub clearance: bool,
    /// Parameters of the arm clearance.
    pub clearance_params: ClearanceParams,
    /// Live: One Euro filtering of the converged targets.
    pub filter_targets: bool,
    /// Live / offline: foot locking.
    pub foot_lock: bool,
    /// Live: warm start from the previous frame's targets.
    pub warm_start: bool,
    /// Batch: look ahead (zero-phase smoothing of the targets, offline foot
    /// locking) in [`Retargeter::solve_take`]. Ignored by `solve`.
    pub offline: bool,
    /// Cut-off of the offline smoothing, Hz.
    pub offline_cutoff_hz: f32,
    /// Targets nearer than this to an avatar element are reported as
    /// contacts, metres.
    pub contact_distance_m: f32,
    /// Measure the solve's wall time into [`super::SolveStatus::solve_us`].
    pub measure_time: bool,
}

impl Default for SolveOptions {
    /// Egocentric, fingers, live filtering and foot lock on, warm start and
    /// the arm clearance off (the clearance: measured it breaks the crossed
    /// arms' contacts, see [`super::clearance`])
    /// (see [`super::temporal`]: carrying the loop's state from frame to
    /// frame lets the legs' near-null mode drift); contacts within 1 cm.
    fn default() -> Self {
        Self {
            method: Method::Egocentric,
            limbs: LimbParams::DEFAULT,
            finger_params: FingerParams::DEFAULT,
            fingers: true,
            clearance: false,
            clearance_params: ClearanceParams::DEFAULT,
            filter_targets: true,
            foot_lock: true,
            warm_start: false,
            offline: false,
            offline_cutoff_hz: DEFAULT_CUTOFF_HZ,
            contact_distance_m: 0.01,
            measure_time: false,
        }
    }
}

impl SolveOptions {
    /// `method` with every temporal switch off: each frame solved on its
    /// own (the paper's behaviour; what the exactness tests use). The arm
    /// clearance (beyond the paper) is off too, whatever the default: on
    /// the generated performer's own hand-on-belly pose its coarse trunk
    /// proxy reads the forearm as in and turns the elbow by ~5 cm, so
    /// avatar = performer is the identity only without it.
    pub fn stateless(method: Method) -> Self {
        Self {
            method,
            clearance: false,
            filter_targets: false,
            foot_lock: false,
            warm_start: false,
            ..Self::default()
        }
    }
}

/// One performer retargeted onto one avatar.
#[derive(Clone, Debug)]
pub struct Retargeter {
    encoder: PerformerEncoder,
    solver: AvatarSolver,
}

impl Retargeter {
    /// Builds both halves. Errors when a set-up lacks hips, arms or legs.
    pub fn new(performer: PerformerSetup, avatar: AvatarSetup, opts: SolveOptions) -> Result<Self> {
        Ok(Self {
            encoder: PerformerEncoder::new(performer)?,
            solver: AvatarSolver::new(avatar, opts)?,
        })
    }

    /// Solves one frame. Allocation-free.
    pub fn solve(&mut self, frame: &PerformerFrame) -> &AvatarPose {
        let state = self.encoder.encode(frame);
        self.solver.solve(state)
    }

    /// Both halves, mutable: `let (e, s) = r.parts_mut(); s.solve(e.encode(&f))`
    /// is [`Retargeter::solve`] (for timing the halves apart).
    pub fn parts_mut(&mut self) -> (&mut PerformerEncoder, &mut AvatarSolver) {
        (&mut self.encoder, &mut self.solver)
    }

    /// The performer half.
    pub fn encoder(&self) -> &PerformerEncoder {
        &self.encoder
    }
    /// The avatar half.
    pub fn solver(&self) -> &AvatarSolver {
        &self.solver
    }
    /// The avatar half, mutable (options).
    pub fn solver_mut(&mut self) -> &mut AvatarSolver {
        &mut self.solver
    }

    /// Sets the performer's floor from a whole take
    /// ([`crate::skeleton::rest::frames_floor_y`]: CMU-style BVH hang their
    /// rest pose below the origin while their frames stand on y = 0).
    /// [`Retargeter::solve_take`] calls it; a driver that solves a known
    /// take frame by frame ([`Retargeter::solve`]) calls it first, or the
    /// avatar stands at the take's rest-pose floor (measured: 1.1 m above
    /// the ground on `dme_cmu_example`, where no foot lock can engage).
    /// Returns the floor used, metres (`None`: no frames, floor unchanged).
    pub fn use_take_floor(&mut self, take: &Take) -> Option<f32> {
        let y = crate::skeleton::rest::frames_floor_y(
            &take.skeleton,
            &self.encoder.setup().map,
            &take.frames,
        )?;
        self.encoder.set_floor_y(y);
        Some(y)
    }

    /// Forgets all history.
    pub fn reset(&mut self) {
        self.encoder.reset();
        self.solver.reset();
    }

    /// Retargets a whole take (frames at `i · take.frame_time_s`), from a
    /// fresh history. Live options run frame by frame; with
    /// [`SolveOptions::offline`] and the egocentric method:
    /// 1. every frame is solved without filters or foot lock, keeping its
    ///    converged targets and selection ratios;
    /// 2. the ratios and the leg targets' tracks are smoothed zero-phase
    ///    ([`smooth_vec3`], `offline_cutoff_hz`); every other body target
    ///    is split as the live filter splits it (see [`super::temporal`]):
    ///    its initial-pose track at `offline_cutoff_hz`, its hips-frame
    ///    offset from it at [`super::temporal::OFFLINE_OFFSET_CUTOFF_HZ`];
    /// 3. the ankles' goals are foot-locked with look-ahead
    ///    ([`plan_offline`] / [`lock_offline`]) when `foot_lock` is on;
    /// 4. every frame is re-posed from its initial pose onto the smoothed
    ///    goals, then its finger loop runs.
    ///
    /// Errors when the take's skeleton is not the performer's (joint count).
    pub fn solve_take(&mut self, take: &Take) -> Result<Vec<Pose>> {
        let n = self.encoder.setup().skeleton.len();
        if take.skeleton.len() != n {
            return Err(Error::invalid(
                format!("take '{}'", take.name),
                format!(
                    "skeleton has {} joints, the performer has {n}",
                    take.skeleton.len()
                ),
            ));
        }
        self.reset();
        self.use_take_floor(take);
        let dt = take.frame_time_s.max(1e-4);
        let opts = self.solver.opts;
        let mut frame = PerformerFrame::tracked(Pose::rest(&take.skeleton), 0.0);
        let offline = opts.offline && opts.method == super::Method::Egocentric;
        if !offline {
            let mut out = Vec::with_capacity(take.frames.len());
            for (i, p) in take.frames.iter().enumerate() {
                frame.pose.clone_from(p);
                frame.time_s = i as f64 * dt as f64;
                out.push(self.solve(&frame).pose.clone());
            }
            return Ok(out);
        }
        // Pass 1: independent frames.
        self.solver.opts = SolveOptions {
            filter_targets: false,
            foot_lock: false,
            fingers: false,
            ..opts
        };
        let frames = take.frames.len();
        let mut tracks: Vec<Vec<_>> = (0..BODY_TARGET_COUNT)
            .map(|_| Vec::with_capacity(frames))
            .collect();
        let mut ratios = [Vec::with_capacity(frames), Vec::with_capacity(frames)];
        // The split of the live filter (see `super::temporal`): initial-pose
        // targets and hips-frame offsets, smoothed apart.
        let mut bases: Vec<Vec<_>> = (0..BODY_TARGET_COUNT)
            .map(|_| Vec::with_capacity(frames))
            .collect();
        let mut hips = Vec::with_capacity(frames);
        for (i, p) in take.frames.iter().enumerate() {
            frame.pose.clone_from(p);
            frame.time_s = i as f64 * dt as f64;
            self.solve(&frame);
            let s = &self.solver.scratch;
            for (j, t) in tracks.iter_mut().enumerate() {
                t.push(s.attracted[j]);
                bases[j].push(s.initial[j]);
            }
            hips.push(s.world_from_hips);
            ratios[0].push(Vec3::new(s.ratio[0], s.ratio[1], s.ratio[2]));
            ratios[1].push(Vec3::new(s.ratio[3], 0.0, 0.0));
        }
        self.solver.opts = opts;
        // Pass 2: smoothing.
        let cutoff = opts.offline_cutoff_hz;
        let legs = super::temporal::leg_targets(&self.solver.rig);
        for (j, (t, b)) in tracks.iter_mut().zip(&bases).enumerate() {
            if legs[j] {
                *t = smooth_vec3(t, dt, cutoff)?;
                continue;
            }
            let offsets: Vec<Vec3> = t
                .iter()
                .zip(b)
                .zip(&hips)
                .map(|((a, i), h)| h.inverse() * (*a - *i))
                .collect();
            let offsets = smooth_vec3(&offsets, dt, super::temporal::OFFLINE_OFFSET_CUTOFF_HZ)?;
            let b = smooth_vec3(b, dt, cutoff)?;
            for (k, a) in t.iter_mut().enumerate() {
                *a = b[k] + hips[k] * offsets[k];
            }
        }
        for r in ratios.iter_mut() {
            *r = smooth_vec3(r, dt, cutoff)?;
        }
        // The smoothed ratios per frame, in limb order, clamped to [0, 1]
        // (the goals of pass 3 and the wrist reach of pass 5 read them).
        let frame_ratios: Vec<[f32; LIMB_COUNT]> = (0..frames)
            .map(|i| {
                [
                    ratios[0][i].x,
                    ratios[0][i].y,
                    ratios[0][i].z,
                    ratios[1][i].x,
                ]
                .map(|r| r.clamp(0.0, 1.0))
            })
            .collect();
        // Pass 3: goals per frame from the smoothed targets.
        self.reset();
        let mut goals: Vec<[EffectorGoal; LIMB_COUNT]> = Vec::with_capacity(frames);
        let mut initial: Vec<Pose> = Vec::with_capacity(frames);
        for (i, p) in take.frames.iter().enumerate() {
            frame.pose.clone_from(p);
            frame.time_s = i as f64 * dt as f64;
            let state = self.encoder.encode(&frame);
            let sv = &mut self.solver;
            let (mut limbs_on, _) = AvatarSolver::active(state.degraded);
            for (on, a) in limbs_on.iter_mut().zip(sv.attached) {
                *on &= a;
            }
            super::init::initialise(
                &sv.setup.skeleton,
                &sv.setup.rest,
                &state.canonical,
                &mut sv.rest_scratch,
                &mut sv.out.pose,
            );
            sv.setup
                .skeleton
                .world_transforms(&sv.out.pose, &mut sv.scratch.world);
            for (j, t) in tracks.iter().enumerate() {
                sv.scratch.attracted[j] = t[i];
            }
            let r = frame_ratios[i];
            let mut g = [EffectorGoal::default(); LIMB_COUNT];
            for (l, limb) in sv.rig.limbs.iter().enumerate() {
                let Some(limb) = limb else { continue };
                let w = &sv.scratch.world;
                let perf_rot = super::rig::rotation_of(&w[limb.chain.end]);
                let mid = &w[limb.chain.mid];
                g[l] = effector_goal(
                    limb,
                    &sv.scratch.attracted,
                    perf_rot,
                    r[l],
                    mid.translation.into(),
                    super::rig::rotation_of(mid) * sv.scratch.mid_offset_ls[l],
                );
                g[l].active &= limbs_on[l];
                g[l].soft_start = sv.opts.limbs.soft_start(limb.leg);
            }
            goals.push(g);
            initial.push(sv.out.pose.clone());
        }
        // Pass 4: offline foot lock on the ankle goals.
        if opts.foot_lock && frames > 1 {
            for side in Side::BOTH {
                let l = limb_index(side, true);
                let params = super::temporal::foot_lock_params(
                    &self.solver.rig,
                    self.solver.setup.rest.floor_y(),
                    side,
                );
                let track: Vec<Vec3> = goals.iter().map(|g| g[l].position_ws).collect();
                let spans = plan_offline(&track, dt, &params);
                let locked = lock_offline(&track, dt, &spans, &params);
                for (g, p) in goals.iter_mut().zip(locked) {
                    if p.is_finite() {
                        g[l].position_ws = p;
                    }
                }
            }
        }
        // Pass 5: pose every frame, then its fingers.
        let mut out = Vec::with_capacity(frames);
        for (i, p) in take.frames.iter().enumerate() {
            frame.pose.clone_from(p);
            frame.time_s = i as f64 * dt as f64;
            let state = self.encoder.encode(&frame);
            let sv = &mut self.solver;
            let (_, hands_on) = AvatarSolver::active(state.degraded);
            let pose = &mut sv.out.pose;
            pose.clone_from(&initial[i]);
            fingers::save_direct(&sv.rig, pose, &mut sv.fingers);
            sv.setup
                .skeleton
                .world_transforms(pose, &mut sv.scratch.world);
            apply_goals(&sv.setup, &sv.rig, &goals[i], &mut sv.scratch.world, pose);
            if opts.clearance {
                let limbs_on = goals[i].map(|g| g.active);
                let (prev, dt) = clearance::previous(sv.swivels, frame.time_s);
                let out = clearance::clear_arms(
                    &sv.setup,
                    &sv.rig,
                    &opts.clearance_params,
                    limbs_on,
                    prev,
                    dt,
                    &mut sv.scratch.world,
                    pose,
                );
                sv.swivels = (out, Some(frame.time_s));
            }
            // What the finger loop's wrist reach step re-solves the arms
            // from: this frame's initial limbs, goals and smoothed ratios.
            super::limbs::save_initial_limbs(&sv.rig, &initial[i], &mut sv.scratch);
            sv.scratch.goals = goals[i];
            sv.scratch.ratio = frame_ratios[i];
            if opts.fingers {
                fingers::converge(
                    &sv.setup,
                    &sv.rig,
                    &state.ego,
                    frame.time_s,
                    &opts.finger_params,
                    hands_on,
                    &mut sv.scratch,
                    &mut sv.fingers,
                    pose,
                );
            }
            if !pose.is_finite() {
                pose.clone_from(&initial[i]);
            }
            out.push(pose.clone());
        }
        Ok(out)
    }
}

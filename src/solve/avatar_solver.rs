//! The avatar side of one frame: initialisation, then the method's
//! adaptation (egocentric loops, scaled-ik or nothing), the temporal
//! switches, the arm clearance, contact reporting and the final finiteness
//! guard.
//! Allocation-free per frame.

use glam::Vec3;

use super::clearance;
use super::fingers::{self, FingerScratch};
use super::limbs::{self, AvatarScratch};
use super::performer::PerformerState;
use super::retargeter::{Method, SolveOptions};
use super::rig::{limb_index, AvatarSetup, SolverRig, LIMB_COUNT};
use super::status::{Contact, Degraded, SolveStatus};
use super::temporal::Temporal;
use super::{baselines, init};
use crate::egocentric::layout::TARGET_COUNT;
use crate::egocentric::{decode_targets, Retargeted, FINGERTIP_TARGETS};
use crate::error::Result;
use crate::skeleton::rest::RestScratch;
use crate::skeleton::{HumanBone, Pose, Side};

/// A solved avatar frame.
#[derive(Clone, Debug)]
pub struct AvatarPose {
    /// The avatar skeleton's pose.
    pub pose: Pose,
    /// What happened on this frame.
    pub status: SolveStatus,
}

/// Retargets performer states onto one avatar. Allocation-free per frame.
#[derive(Clone, Debug)]
pub struct AvatarSolver {
    pub(super) setup: AvatarSetup,
    pub(super) rig: SolverRig,
    pub(super) opts: SolveOptions,
    pub(super) scratch: AvatarScratch,
    pub(super) fingers: FingerScratch,
    pub(super) temporal: Temporal,
    pub(super) rest_scratch: RestScratch,
    pub(super) direct: Pose,
    pub(super) out: AvatarPose,
    pub(super) last_good: Pose,
    /// The arm clearance's last swivels and the time they were solved at
    /// (its continuity term, [`super::clearance`]).
    pub(super) swivels: (clearance::Swivels, Option<f64>),
    /// Per performer part (order of [`super::Tracking::to_bits`]), the
    /// avatar joints held at their rest rotation when the performer lacks
    /// the part ([`super::PerformerState::absent`]): a whole arm with its
    /// fingers, a whole leg with its toes, the neck and head.
    pub(super) rest_parts: [Vec<usize>; 7],
    /// Per limb: whether its effector joint descends from its mid joint,
    /// so that the two-bone IK can move it ([`attached_limbs`]).
    pub(super) attached: [bool; LIMB_COUNT],
}

/// The bones an absent performer part holds at rest on the avatar (see
/// [`AvatarSolver`]'s `rest_parts`): part 0/1 the left/right arm and its
/// fingers, 2/3 the fingers, 4/5 the left/right leg and toes, 6 neck, head,
/// eyes and jaw.
fn rest_part_bones(part: usize) -> Vec<HumanBone> {
    use HumanBone as H;
    let side = if part % 2 == 0 {
        Side::Left
    } else {
        Side::Right
    };
    let on_side = |b: &H| b.side() == Some(side);
    let left_of = |b: H| if side == Side::Left { b } else { b.mirror() };
    HumanBone::ALL
        .into_iter()
        .filter(|b| match part {
            0 | 1 => {
                on_side(b)
                    && (b.is_finger()
                        || [
                            H::LeftShoulder,
                            H::LeftUpperArm,
                            H::LeftLowerArm,
                            H::LeftHand,
                        ]
                        .iter()
                        .any(|&x| left_of(x) == *b))
            }
            2 | 3 => on_side(b) && b.is_finger(),
            4 | 5 => {
                on_side(b)
                    && [H::LeftUpperLeg, H::LeftLowerLeg, H::LeftFoot, H::LeftToes]
                        .iter()
                        .any(|&x| left_of(x) == *b)
            }
            _ => matches!(b, H::Neck | H::Head | H::LeftEye | H::RightEye | H::Jaw),
        })
        .collect()
}

/// Per limb of `rig`: whether the effector joint (wrist, ankle) descends
/// from the mid joint (elbow, knee) in `setup`'s skeleton. IK-style game
/// rigs parent the feet at the armature root (their animation moves them by
/// translation): the two-bone IK turns the thigh and shin but cannot move
/// such a foot, so the limb loop would keep pulling the leg towards a goal
/// the foot never reaches (measured: 110° of knee bend on a T-pose).
/// Those limbs keep their direct pose.
pub fn attached_limbs(setup: &AvatarSetup, rig: &SolverRig) -> [bool; LIMB_COUNT] {
    std::array::from_fn(|l| {
        rig.limbs[l].is_some_and(|limb| {
            setup.skeleton.is_ancestor(limb.chain.mid, limb.chain.end)
                && setup.skeleton.is_ancestor(limb.chain.root, limb.chain.mid)
        })
    })
}

/// The foot lock's guides (see [`Temporal::lock_feet`]): per leg, the
/// performer's ankle ([`PerformerState::ankle_plant`]) scaled by the
/// standing heights, its clearance put above the lock's contact height.
/// Plants are then detected in the performer's terms (as the eval's skate
/// metric finds them), not on a direct pose that may hover or slide (a
/// take and an avatar whose proportions differ) or on a solve that slides.
/// Without a performer leg, the direct pose's ankle.
fn foot_guides(
    rig: &SolverRig,
    temporal: &Temporal,
    performer: &PerformerState,
    s: &AvatarScratch,
) -> [Vec3; LIMB_COUNT] {
    let mut guides = s.initial_effector_ws;
    let k = rig.standing_height_m / performer.standing_height_m.max(1e-6);
    for side in Side::BOTH {
        let a = performer.ankle_plant[crate::egocentric::layout::side_index(side)] * k;
        if a.is_finite() {
            guides[limb_index(side, true)] =
                Vec3::new(a.x, temporal.foot_contact_y(side) + a.y, a.z);
        }
    }
    guides
}

impl AvatarSolver {
    /// A solver for `setup` with `opts` (allocates its buffers once).
    pub fn new(setup: AvatarSetup, opts: SolveOptions) -> Result<Self> {
        let rig = SolverRig::new(&setup)?;
        let rest = Pose::rest(&setup.skeleton);
        let rest_parts = std::array::from_fn(|p| {
            rest_part_bones(p)
                .into_iter()
                .filter_map(|b| setup.map.joint(b))
                .collect()
        });
        let attached = attached_limbs(&setup, &rig);
        Ok(Self {
            rest_parts,
            attached,
            scratch: AvatarScratch::new(&setup),
            fingers: FingerScratch::default(),
            temporal: Temporal::new(&rig, setup.rest.floor_y()),
            rest_scratch: RestScratch::new(setup.skeleton.len()),
            direct: rest.clone(),
            out: AvatarPose {
                pose: rest.clone(),
                status: SolveStatus::default(),
            },
            last_good: rest,
            swivels: ([0.0; 2], None),
            rig,
            opts,
            setup,
        })
    }

    /// The avatar set-up.
    pub fn setup(&self) -> &AvatarSetup {
        &self.setup
    }
    /// The derived rig (chains, effector calibration, scale references).
    pub fn rig(&self) -> &SolverRig {
        &self.rig
    }
    /// The options.
    pub fn options(&self) -> &SolveOptions {
        &self.opts
    }
    /// Changes the options (takes effect on the next frame).
    pub fn set_options(&mut self, opts: SolveOptions) {
        self.opts = opts;
    }
    /// The last frame's attracted targets `a_j` (world, metres).
    pub fn targets(&self) -> &[Vec3; TARGET_COUNT] {
        &self.scratch.attracted
    }
    /// The last retro-projection (Equation 1) on the avatar.
    pub fn retargeted(&self) -> &Retargeted {
        &self.scratch.retargeted
    }
    /// The last output.
    pub fn output(&self) -> &AvatarPose {
        &self.out
    }
    /// Forgets the temporal history (filters, foot locks, warm start).
    pub fn reset(&mut self) {
        self.temporal.reset();
        self.swivels = ([0.0; 2], None);
        self.fingers.reach = Default::default();
    }

    pub(super) fn active(degraded: Degraded) -> ([bool; LIMB_COUNT], [bool; 2]) {
        let mut limbs = [true; LIMB_COUNT];
        let mut hands = [true; 2];
        for side in Side::BOTH {
            let s = crate::egocentric::layout::side_index(side);
            limbs[super::rig::limb_index(side, false)] = !degraded.contains(Degraded::hand(side));
            limbs[super::rig::limb_index(side, true)] = !degraded.contains(Degraded::foot(side));
            hands[s] = !degraded.contains(Degraded::fingers(side))
                && !degraded.contains(Degraded::hand(side));
        }
        (limbs, hands)
    }

    /// Solves one frame for `performer` (from [`super::PerformerEncoder::encode`]).
    pub fn solve(&mut self, performer: &PerformerState) -> &AvatarPose {
        #[cfg(not(target_arch = "wasm32"))]
        let t0 = self.opts.measure_time.then(std::time::Instant::now);
        let mut status = SolveStatus::default();
        status.degraded = performer.degraded;
        status.repaired_values = performer.repaired_values;
        let (mut limbs_on, hands_on) = Self::active(performer.degraded);
        for (on, a) in limbs_on.iter_mut().zip(self.attached) {
            *on &= a;
        }
        let pose = &mut self.out.pose;
        init::initialise(
            &self.setup.skeleton,
            &self.setup.rest,
            &performer.canonical,
            &mut self.rest_scratch,
            pose,
        );
        self.direct
            .local_rotations
            .copy_from_slice(&pose.local_rotations);
        self.direct.root_translation = pose.root_translation;
        match self.opts.method {
            Method::Direct => {}
            Method::ScaledIk => baselines::scaled_ik(
                &self.setup,
                &self.rig,
                performer.standing_height_m,
                &performer.effector_rel,
                limbs_on,
                &mut self.scratch,
                pose,
            ),
            Method::Egocentric => {
                let t = performer.time_s;
                let s = &mut self.scratch;
                fingers::save_direct(&self.rig, pose, &mut self.fingers);
                let warm = if self.opts.warm_start {
                    self.temporal.warm().copied()
                } else {
                    None
                };
                let r = limbs::converge(
                    &self.setup,
                    &self.rig,
                    &performer.ego,
                    &self.opts.limbs,
                    limbs_on,
                    warm.as_ref(),
                    s,
                    pose,
                );
                status.iterations = r.iterations;
                status.converged = r.converged;
                self.temporal.remember(limbs::WarmStart::of(s));
                if self.opts.filter_targets || self.opts.foot_lock {
                    if self.opts.filter_targets {
                        self.temporal.filter_targets(
                            &mut s.attracted,
                            &s.initial,
                            s.world_from_hips,
                            t,
                        );
                        self.temporal.filter_ratios(&mut s.ratio, t);
                    }
                    limbs::set_goals(&self.rig, &self.opts.limbs, limbs_on, s);
                    if self.opts.foot_lock {
                        let guides = foot_guides(&self.rig, &self.temporal, performer, s);
                        self.temporal.lock_feet(&mut s.goals, &guides, t);
                    }
                    limbs::apply_goals_from_initial(&self.setup, &self.rig, s, pose);
                }
                if self.opts.clearance {
                    let (prev, dt) = clearance::previous(self.swivels, t);
                    let out = clearance::clear_arms(
                        &self.setup,
                        &self.rig,
                        &self.opts.clearance_params,
                        limbs_on,
                        prev,
                        dt,
                        &mut s.world,
                        pose,
                    );
                    self.swivels = (out, Some(t));
                }
                if self.opts.fingers {
                    status.finger_iterations = fingers::converge(
                        &self.setup,
                        &self.rig,
                        &performer.ego,
                        t,
                        &self.opts.finger_params,
                        hands_on,
                        s,
                        &mut self.fingers,
                        pose,
                    );
                } else {
                    // The limb loop decodes the body-level targets only;
                    // the contact report needs the fingertips too.
                    s.posing.pose(&self.setup.body, &s.world, &mut s.posed);
                    decode_targets(
                        &performer.ego,
                        &self.setup.body,
                        &s.posed,
                        FINGERTIP_TARGETS,
                        &mut s.retargeted,
                    );
                }
                let ret = &s.retargeted;
                for j in 0..TARGET_COUNT {
                    if ret.is_valid(j) && ret.nearest_distance[j] <= self.opts.contact_distance_m {
                        status.push_contact(Contact {
                            target: j as u8,
                            element: ret.dominant[j],
                            distance_m: ret.nearest_distance[j],
                        });
                    }
                }
            }
        }
        for (part, joints) in self.rest_parts.iter().enumerate() {
            if performer.absent[part] {
                for &j in joints {
                    pose.local_rotations[j] = self.setup.skeleton.rest_local[j].rotation;
                }
            }
        }
        if !pose.is_finite() {
            status.degraded.insert(Degraded::SOLVER_FALLBACK);
            let src = if self.direct.is_finite() {
                &self.direct
            } else {
                &self.last_good
            };
            pose.local_rotations.copy_from_slice(&src.local_rotations);
            pose.root_translation = src.root_translation;
        }
        self.last_good
            .local_rotations
            .copy_from_slice(&pose.local_rotations);
        self.last_good.root_translation = pose.root_translation;
        #[cfg(not(target_arch = "wasm32"))]
        {
            status.solve_us = t0.map(|t| t.elapsed().as_secs_f32() * 1e6);
        }
        self.out.status = status;
        &self.out
    }
}

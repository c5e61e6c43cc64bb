//! Per-character set-up read by the solver jobs: the skeleton, its humanoid
//! map, its coarse body model and rest frames ([`CharacterSetup`], used for
//! both sides), and what the jobs derive from them once ([`SolverRig`]):
//! limb chains, the effector rigid bodies calibrated in the rest pose,
//! finger chains and the scale references of Equation 2.

use glam::{Affine3A, Quat, Vec3};

use crate::egocentric::layout::{self, TARGETS};
use crate::egocentric::BodyModel;
use crate::error::{Error, Result};
use crate::geometry::{FingerChain, FingerLimits, TwoBoneChain, DIP_PER_PIP};
use crate::skeleton::rest::{facing, standing_height, RestFrames};
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side, Skeleton};

/// One character (performer or avatar) as the solver needs it.
#[derive(Clone, Debug)]
pub struct CharacterSetup {
    /// The skeleton (parents first).
    pub skeleton: Skeleton,
    /// Its humanoid map.
    pub map: HumanoidMap,
    /// Its coarse body surface (calibrated on this skeleton).
    pub body: BodyModel,
    /// Its rest frames for the normalised rotation transfer.
    pub rest: RestFrames,
}

/// The performer side (same representation as the avatar side).
pub type PerformerSetup = CharacterSetup;
/// The avatar side.
pub type AvatarSetup = CharacterSetup;

impl CharacterSetup {
    /// Bundles a skeleton, its map and its body model, building the rest
    /// frames. Errors when the body model was not built for this skeleton
    /// (joint count differs, invalid model) or the map does not fit it.
    ///
    /// Drivers do not call this: they build characters with the library's
    /// one builder (`crate::build`), which decides where the body comes
    /// from and calls this last.
    pub fn new(skeleton: Skeleton, map: HumanoidMap, body: BodyModel) -> Result<Self> {
        body.validate()?;
        if body.joint_count != skeleton.len() {
            return Err(Error::invalid(
                "solver set-up",
                format!(
                    "body model has {} joints, skeleton has {}",
                    body.joint_count,
                    skeleton.len()
                ),
            ));
        }
        let rest = RestFrames::new(&skeleton, &map)?;
        Ok(Self {
            skeleton,
            map,
            body,
            rest,
        })
    }
}

/// Limb order in [`SolverRig::limbs`]: left arm, right arm, left leg, right leg.
pub const LIMB_COUNT: usize = 4;

/// Index of a limb in [`SolverRig::limbs`].
pub const fn limb_index(side: Side, leg: bool) -> usize {
    layout::side_index(side) + if leg { 2 } else { 0 }
}

/// One arm or leg: its two-bone chain and its effector's rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimbRig {
    /// Side.
    pub side: Side,
    /// Whether this is a leg.
    pub leg: bool,
    /// Shoulder–elbow–wrist or hip–knee–ankle joints.
    pub chain: TwoBoneChain,
    /// The elbow or knee target (the pole / swivel hint).
    pub mid_target: usize,
    /// The effector's targets (palm heel, index MCP, little MCP, dorsum; or
    /// heel, ball inner, ball outer), first `target_count` used.
    pub targets: [usize; 4],
    /// How many of `targets` the body model has.
    pub target_count: usize,
    /// The targets' rest positions in the effector joint's frame, metres:
    /// the rest-pose calibration of the effector offset.
    pub model_es: [Vec3; 4],
    /// Distance of the orientation ramp (§3.3.2.2), metres.
    pub ramp_m: f32,
}

/// One finger: joints, IK chain, limits, the pad offset of its tip target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerRig {
    /// Side.
    pub side: Side,
    /// Digit.
    pub digit: Digit,
    /// MCP (thumb: metacarpal), PIP (thumb: proximal), DIP (thumb: distal) joints.
    pub joints: [usize; 3],
    /// The fingertip target id.
    pub tip_target: usize,
    /// IK chain in the MCP's rest frame (straight rest finger).
    pub chain: FingerChain,
    /// Joint limits (thumb limits for the thumb).
    pub limits: FingerLimits,
    /// Fingertip pad minus the chain's axis tip, in the DIP joint's frame, metres.
    pub pad_ls: Vec3,
    /// Rest local rotations of the three joints.
    pub rest_local: [Quat; 3],
    /// Finger length MCP → tip, metres (the fingertip ramp distance).
    pub length_m: f32,
}

/// What the solver jobs derive from a [`CharacterSetup`] once.
#[derive(Clone, Debug)]
pub struct SolverRig {
    /// Arms and legs ([`limb_index`] order); `None` where a bone is unmapped.
    pub limbs: [Option<LimbRig>; LIMB_COUNT],
    /// Fingers, `5 × side + digit`; `None` where absent.
    pub fingers: [Option<FingerRig>; 10],
    /// Hand length per side, metres.
    pub hand_length_m: [f32; 2],
    /// Estimated standing height, metres.
    pub standing_height_m: f32,
    /// Standing sacrum (hips joint) height above the ground, metres.
    pub sacrum_height_m: f32,
    /// Hips joint.
    pub hips: usize,
    /// Rest ankle (foot joint) height above the ground per side, metres.
    pub ankle_height_m: [f32; 2],
    /// Rotation about +Y taking the rig's facing to +Z.
    pub facing_fix: Quat,
    /// Per limb: its chain from root to end joint (parents first; empty
    /// where the limb is absent), for
    /// [`Skeleton::update_world_transforms`] between the IK steps.
    pub limb_paths: [Vec<usize>; LIMB_COUNT],
    /// Per limb: its root joint's subtree (parents first; empty where the
    /// limb is absent): the joints an IK step on the limb moves.
    pub limb_subtrees: [Vec<usize>; LIMB_COUNT],
    /// Per finger: its first joint's subtree (parents first; empty where
    /// the finger is absent): the joints the finger loop moves.
    pub finger_subtrees: [Vec<usize>; 10],
    /// Per joint: whether it lies in a finger's subtree and carries only
    /// finger capsules and fingertip targets, which the body-level targets
    /// give no weight (their weight set): the limb loop does not re-pose
    /// them ([`super::kinematics::PoseTracker::pose_except`]).
    pub finger_only_joints: Vec<bool>,
}

impl SolverRig {
    /// Derives the rig of `setup`. Errors when hips, arms or legs are unmapped.
    pub fn new(setup: &CharacterSetup) -> Result<Self> {
        let (sk, map, body) = (&setup.skeleton, &setup.map, &setup.body);
        let ctx = "solver rig";
        let joint = |b: HumanBone| {
            map.joint(b)
                .filter(|&j| j < sk.len())
                .ok_or_else(|| Error::invalid(ctx, format!("'{b}' is not mapped")))
        };
        let world = sk.rest_world_vec();
        let rot = |j: usize| world[j].to_scale_rotation_translation().1;
        let pos = |j: usize| Vec3::from(world[j].translation);
        let posed = body.posed(&world);
        let hips = joint(HumanBone::Hips)?;
        let height = standing_height(sk, map);
        let mut hand_length_m = [0.19 * height / 1.75; 2];
        let mut limbs = [None; LIMB_COUNT];
        let mut fingers = [None; 10];
        for side in Side::BOTH {
            let si = layout::side_index(side);
            let pick = |l: HumanBone| if side == Side::Left { l } else { l.mirror() };
            let hand = joint(pick(HumanBone::LeftHand))?;
            if let Some(m) = map
                .joint(pick(HumanBone::LeftMiddleProximal))
                .filter(|&j| j < sk.len())
            {
                hand_length_m[si] = 2.0 * pos(m).distance(pos(hand));
            }
            for leg in [false, true] {
                let (a, b, c) = if leg {
                    (
                        HumanBone::LeftUpperLeg,
                        HumanBone::LeftLowerLeg,
                        HumanBone::LeftFoot,
                    )
                } else {
                    (
                        HumanBone::LeftUpperArm,
                        HumanBone::LeftLowerArm,
                        HumanBone::LeftHand,
                    )
                };
                let chain = TwoBoneChain {
                    root: joint(pick(a))?,
                    mid: joint(pick(b))?,
                    end: joint(pick(c))?,
                };
                let mut all = [0usize; 4];
                let n_all = if leg {
                    all[..3].copy_from_slice(&layout::sole_targets(side));
                    3
                } else {
                    all[..3].copy_from_slice(&layout::palm_targets(side));
                    all[3] = layout::dorsum_target(side);
                    4
                };
                // Rigid (unscaled) frame of the effector: the goals place it
                // with a pure rotation, so a rig whose nodes carry a scale
                // (Mixamo's 0.01 armature) must not put it in `model_es`.
                let e = &world[chain.end];
                let inv_end =
                    Affine3A::from_rotation_translation(rotation_of(e), e.translation.into())
                        .inverse();
                let mut targets = [0usize; 4];
                let mut model_es = [Vec3::ZERO; 4];
                let mut count = 0;
                for &t in &all[..n_all] {
                    if posed.has_target(t) {
                        targets[count] = t;
                        model_es[count] = inv_end.transform_point3(posed.targets_ws[t]);
                        count += 1;
                    }
                }
                let mid_target = if leg {
                    layout::knee_target(side)
                } else {
                    layout::elbow_target(side)
                };
                let ramp_m =
                    super::EFFECTOR_RAMP_REF_M * hand_length_m[si] / super::HAND_LENGTH_REF_M;
                limbs[limb_index(side, leg)] = Some(LimbRig {
                    side,
                    leg,
                    chain,
                    mid_target,
                    targets,
                    target_count: count,
                    model_es,
                    ramp_m,
                });
            }
            let palm_n_ws = posed.triangles[layout::palm(side)[0]].face_normal();
            for digit in Digit::ALL {
                let j = |s: usize| {
                    map.joint(layout::finger_bone(side, digit, s))
                        .filter(|&j| j < sk.len())
                };
                let (Some(j0), Some(j1), Some(j2)) = (j(0), j(1), j(2)) else {
                    continue;
                };
                let tip_target = layout::fingertip(side, digit);
                if !posed.has_target(tip_target) {
                    continue;
                }
                let pad = posed.targets_ws[tip_target];
                let (p0, p1, p2) = (pos(j0), pos(j1), pos(j2));
                let Some(r_ws) = (pad - p0).try_normalize() else {
                    continue;
                };
                let l2 = (pad - p2).dot(r_ws).max(0.0);
                let axis_tip = p2 + r_ws * l2;
                let r_bs = (rot(j0).inverse() * r_ws).normalize();
                let n_bs = rot(j0).inverse() * palm_n_ws;
                let n_bs =
                    (n_bs - r_bs * n_bs.dot(r_bs)).normalize_or(r_bs.any_orthonormal_vector());
                let a_bs = r_bs.cross(n_bs).normalize();
                let chain = FingerChain {
                    segment_lengths_m: [p0.distance(p1), p1.distance(p2), l2],
                    flexion_axis_bs: a_bs,
                    rest_direction_bs: r_bs,
                    dip_per_pip: DIP_PER_PIP,
                };
                let limits = if digit == Digit::Thumb {
                    FingerLimits::thumb()
                } else {
                    FingerLimits::default()
                };
                let pad_ls = rot(j2).inverse() * (pad - axis_tip);
                let rest_local = [
                    sk.rest_local[j0].rotation,
                    sk.rest_local[j1].rotation,
                    sk.rest_local[j2].rotation,
                ];
                fingers[5 * si + digit.index()] = Some(FingerRig {
                    side,
                    digit,
                    joints: [j0, j1, j2],
                    tip_target,
                    chain,
                    limits,
                    pad_ls,
                    rest_local,
                    length_m: p0.distance(pad),
                });
            }
        }
        debug_assert!(TARGETS.len() == layout::TARGET_COUNT);
        let facing_fix = Quat::from_rotation_arc(facing(sk, map), Vec3::Z);
        let ground = (0..sk.len())
            .map(|j| pos(j).y)
            .fold(f32::INFINITY, f32::min);
        let ankle_height_m = Side::BOTH.map(|side| {
            let b = if side == Side::Left {
                HumanBone::LeftFoot
            } else {
                HumanBone::RightFoot
            };
            map.joint(b).map_or(0.0, |j| pos(j).y - ground)
        });
        // The incremental FK needs each limb's end below its root and the
        // limbs in disjoint subtrees (true of any humanoid); otherwise every
        // list is the whole skeleton (a full pass, as exact).
        let well_formed = limbs.iter().flatten().all(|a: &LimbRig| {
            sk.is_ancestor(a.chain.root, a.chain.end)
                && limbs.iter().flatten().all(|b: &LimbRig| {
                    a.chain.root == b.chain.root || !sk.is_ancestor(a.chain.root, b.chain.root)
                })
        });
        let all: Vec<usize> = (0..sk.len()).collect();
        let limb_list = |l: usize, subtree: bool| match limbs[l] {
            None => Vec::new(),
            Some(_) if !well_formed => all.clone(),
            Some(limb) if subtree => sk.subtree(limb.chain.root),
            Some(limb) => sk.path(limb.chain.root, limb.chain.end),
        };
        let limb_paths = std::array::from_fn(|l| limb_list(l, false));
        let limb_subtrees = std::array::from_fn(|l| limb_list(l, true));
        let finger_subtrees = std::array::from_fn(|f| {
            fingers[f].map_or(Vec::new(), |finger: FingerRig| sk.subtree(finger.joints[0]))
        });
        let mut finger_only_joints = vec![false; sk.len()];
        for &j in finger_subtrees.iter().flatten() {
            finger_only_joints[j] = true;
        }
        let mut keep = |j: u32| {
            if let Some(f) = finger_only_joints.get_mut(j as usize) {
                *f = false;
            }
        };
        body.anchor_joint.iter().for_each(|&j| keep(j));
        keep(body.head_joint);
        for (&j, &id) in body.capsule_joint.iter().zip(&body.capsule_layout) {
            if !layout::is_finger_capsule(id as usize) {
                keep(j);
            }
        }
        for (&j, &id) in body.target_joint.iter().zip(&body.target_layout) {
            if matches!(layout::weight_set(id as usize), layout::WeightSet::Body) {
                keep(j);
            }
        }
        Ok(Self {
            limbs,
            fingers,
            finger_only_joints,
            limb_paths,
            limb_subtrees,
            finger_subtrees,
            hand_length_m,
            standing_height_m: height,
            sacrum_height_m: setup.rest.rest_hips_height(),
            hips,
            ankle_height_m,
            facing_fix,
        })
    }
}

/// World rotation of a joint from its world transform (uniform scale assumed).
#[inline]
pub(crate) fn rotation_of(m: &Affine3A) -> Quat {
    let (_, r, _) = m.to_scale_rotation_translation();
    r.normalize()
}

//! The estimator: one [`XrSample`] → one [`PerformerFrame`] of a
//! [`PerformerBody`], plus a [`LiveStatus`]. Deterministic: the same
//! sample sequence from the same start gives bit-identical frames (replay
//! relies on it). Allocation-free per frame after construction.
//!
//! # Per frame
//! 1. **Head** from the headset: `Δ_head = q_hmd · R_y(π)` (the headset
//!    looks along −Z, the skeleton faces +Z); the head joint sits the rest
//!    eye→head offset behind the headset.
//! 2. **Heading** ψ of the pelvis follows the head's yaw, lagging with a
//!    0.5 s time constant and never more than 45° behind.
//! 3. **Neck base** one neck length below the head joint, along the mean of
//!    world up and the head's up. **Spine bend** θ: the trunk (hips → neck,
//!    rest length `L`) bends forward about the pelvis' lateral axis when the
//!    neck is lower than `hips rest height + L`: `cos θ = (y_neck − y_hips) / L`,
//!    θ ≤ 50°, the rest of any drop lowering the pelvis (knees bend).
//!    Bend and the head's yaw relative to ψ (**twist**) are distributed
//!    over hips/spine/chest/upperChest (bend 0.2/0.45/0.7/0.9 of θ
//!    cumulative, twist 0/0.25/0.5/0.75 of the relative yaw); the neck
//!    aims at the head joint. The hips are then translated so that the
//!    neck lands exactly on the neck base.
//! 4. **Clavicles** swing towards the wrist target by 30 % of the angle,
//!    at most 0.35 rad (≈ 20°).
//! 5. **Arms**: two-bone IK ([`solve_two_bone`]) from the upper-arm joint
//!    to the wrist target (the XR `wrist` joint, else the controller grip
//!    moved by [`GRIP_TO_WRIST`]). Elbow **swivel**: the pole is the mean
//!    of a default (out, down and back from the shoulder–wrist midpoint)
//!    and the elbow the hand's orientation implies (one forearm length
//!    back from the wrist along the hand's direction).
//! 6. **Hands and fingers** from the XR joints ([`super::hand`]).
//! 7. **Legs**: each foot stays planted until the pelvis' standing foot
//!    place moves more than [`STEP_TRIGGER`] × height away from it (or its
//!    heading differs by more than 40°); then it steps there in
//!    [`STEP_TIME_S`] on a 6 cm arc, one foot at a time. Two-bone IK from
//!    the hip to the ankle, knee towards the foot's heading; feet flat.
//! 8. **Loss**: per hand, when the hand (and grip) stop being usable, the
//!    hand's joints (clavicle, arm, hand, fingers) blend from what was last
//!    shown to the relaxed pose (arm hanging, fingers straight) over
//!    [`FADE_S`] with a smoothstep; when tracking returns they blend from
//!    what is shown to the live estimate the same way. Both blends start
//!    from the last output, so the motion is continuous, and go to a fixed
//!    goal (loss) monotonically.
//!
//! The frame's [`Tracking`] says `hands[h]` (and `fingers[h]`) are
//! tracked unless the hand is fully faded out (then it holds the relaxed
//! pose, which the performer encoder's "hold last good" keeps: the frame
//! on which the fade completes is still flagged tracked, so the last good
//! pose is the relaxed one even when a slow frame finishes the fade); fingers
//! driven by a grip only (no hand joints) are reported untracked. Feet are
//! never tracked (procedural); the head follows the headset's validity.

use glam::{Quat, Vec3};

use super::body::PerformerBody;
use super::hand::{digit_world_rotations, hand_frame, HandFrame};
use super::xr::{hand_status, side_index, PartStatus, XrPose, XrSample, HAND_JOINT_COUNT};
use crate::geometry::{rotation_between, rotation_from_frames, solve_two_bone, try_unit};
use crate::geometry::{TwoBoneInput, TwoBoneOptions};
use crate::skeleton::{Digit, HumanBone, Pose, Side};
use crate::solve::{PerformerFrame, Tracking};

/// Duration of the fade to or from the relaxed pose, seconds.
pub const FADE_S: f32 = 0.3;
/// Duration of one procedural step, seconds.
pub const STEP_TIME_S: f32 = 0.35;
/// A foot steps when its standing place moved this fraction of the body
/// height away (≈ 0.17 m for 1.72 m).
pub const STEP_TRIGGER: f32 = 0.1;
/// The wrist in the grip space (metres): behind the grip point along +Z.
/// An approximation for common controllers (the WebXR grip space puts the
/// origin in the closed hand with −Z along the handle).
pub const GRIP_TO_WRIST: Vec3 = Vec3::new(0.0, 0.01, 0.07);

const TRUNK: [HumanBone; 4] = [
    HumanBone::Hips,
    HumanBone::Spine,
    HumanBone::Chest,
    HumanBone::UpperChest,
];
const BEND: [f32; 4] = [0.2, 0.45, 0.7, 0.9];
const TWIST: [f32; 4] = [0.0, 0.25, 0.5, 0.75];
const MAX_BEND: f32 = 50.0 * std::f32::consts::PI / 180.0;
const MAX_LAG: f32 = 45.0 * std::f32::consts::PI / 180.0;

/// What happened to each part of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveStatus {
    /// The headset pose.
    pub head: PartStatus,
    /// Hand joints, left then right.
    pub hands: [PartStatus; 2],
    /// Controller grips, left then right.
    pub grips: [PartStatus; 2],
    /// Per hand, how much of the live estimate is shown: 1 live, 0 relaxed.
    pub hand_weight: [f32; 2],
    /// Per foot, whether it is stepping.
    pub stepping: [bool; 2],
    /// Output values replaced because they came out non-finite (should stay 0).
    pub repaired: u32,
}

/// The estimator's output for one sample.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveFrame {
    /// The performer frame for the solver.
    pub frame: PerformerFrame,
    /// Per-part status.
    pub status: LiveStatus,
    /// Per hand, the last valid `XRJointPose.radius` of each joint, metres
    /// (0 until the hand has been seen).
    pub joint_radii_m: [[f32; HAND_JOINT_COUNT]; 2],
}

impl LiveFrame {
    /// Radius of the capsule of finger bone `segment` of `digit` on `side`,
    /// metres: the mean of the radii of the two XR joints it spans (0 when
    /// the hand has not been seen).
    pub fn finger_radius(&self, side: Side, digit: Digit, segment: usize) -> f32 {
        let r = &self.joint_radii_m[side_index(side)];
        let a = super::xr::bone_start_joint(digit, segment.min(2));
        let b = if segment >= 2 {
            super::xr::digit_tip(digit)
        } else {
            a + 1
        };
        0.5 * (r[a] + r[b])
    }
}

#[derive(Clone, Copy, Debug)]
struct Foot {
    planted: Vec3,
    yaw: f32,
    from: Vec3,
    from_yaw: f32,
    to: Vec3,
    to_yaw: f32,
    /// Step progress 0..1; `None` when planted.
    step: Option<f32>,
}

#[derive(Clone, Debug)]
struct Fade {
    live: bool,
    u: f32,
    from: Vec<Quat>,
}

/// Turns XR samples into performer frames (see the module docs).
#[derive(Clone, Debug)]
pub struct Estimator {
    body: PerformerBody,
    w: Vec<Quat>,
    set: Vec<bool>,
    pos: Vec<Vec3>,
    root: Vec3,
    out: LiveFrame,
    last_head: XrPose,
    psi: f32,
    last_time: Option<f64>,
    feet: [Foot; 2],
    feet_init: bool,
    fades: [Fade; 2],
    hand_joints: [Vec<usize>; 2],
    relaxed: Vec<Quat>,
    last_hand: [Option<([Vec3; HAND_JOINT_COUNT], HandFrame)>; 2],
    scratch_digit: [Quat; 3],
    prev_out: Vec<Quat>,
}

fn yaw_of(q: Quat) -> f32 {
    let f = q * Vec3::Z;
    f.x.atan2(f.z)
}

fn wrap(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI
}

fn smoothstep(u: f32) -> f32 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// Rotation by at most `max` radians of the way `q` goes, scaled by `frac`.
fn partial(q: Quat, frac: f32, max: f32) -> Quat {
    let (axis, angle) = q.to_axis_angle();
    let a = wrap(angle) * frac;
    if !axis.is_finite() || a.abs() < 1e-9 {
        return Quat::IDENTITY;
    }
    Quat::from_axis_angle(axis.normalize(), a.clamp(-max, max))
}

impl Estimator {
    /// An estimator for `body`, at the relaxed pose.
    pub fn new(body: PerformerBody) -> Self {
        let n = body.skeleton.len();
        let hand_joints = Side::BOTH.map(|side| {
            HumanBone::ALL
                .into_iter()
                .filter(|b| {
                    b.side() == Some(side)
                        && (b.is_finger()
                            || matches!(
                                if side == Side::Right { b.mirror() } else { *b },
                                HumanBone::LeftShoulder
                                    | HumanBone::LeftUpperArm
                                    | HumanBone::LeftLowerArm
                                    | HumanBone::LeftHand
                            ))
                })
                .map(|b| body.joint(b))
                .collect::<Vec<_>>()
        });
        let rest = Pose::rest(&body.skeleton);
        let mut e = Self {
            w: body.rest_rot_ws.clone(),
            set: vec![false; n],
            pos: body.rest_pos_ws.clone(),
            root: rest.root_translation,
            out: LiveFrame {
                frame: PerformerFrame {
                    pose: rest.clone(),
                    tracking: Tracking {
                        hands: [false; 2],
                        fingers: [false; 2],
                        feet: [false; 2],
                        head: false,
                    },
                    time_s: 0.0,
                },
                status: LiveStatus {
                    head: PartStatus::Untracked,
                    hands: [PartStatus::Untracked; 2],
                    grips: [PartStatus::Untracked; 2],
                    hand_weight: [0.0; 2],
                    stepping: [false; 2],
                    repaired: 0,
                },
                joint_radii_m: [[0.0; HAND_JOINT_COUNT]; 2],
            },
            last_head: XrPose::IDENTITY,
            psi: 0.0,
            last_time: None,
            feet: [Foot {
                planted: Vec3::ZERO,
                yaw: 0.0,
                from: Vec3::ZERO,
                from_yaw: 0.0,
                to: Vec3::ZERO,
                to_yaw: 0.0,
                step: None,
            }; 2],
            feet_init: false,
            fades: std::array::from_fn(|h| Fade {
                live: false,
                u: 1.0,
                from: vec![Quat::IDENTITY; hand_joints[h].len()],
            }),
            relaxed: rest.local_rotations.clone(),
            hand_joints,
            last_hand: [None, None],
            scratch_digit: [Quat::IDENTITY; 3],
            prev_out: rest.local_rotations.clone(),
            body,
        };
        e.relaxed = e.relaxed_locals();
        e.out.frame.pose.local_rotations.clone_from(&e.relaxed);
        e.prev_out.clone_from(&e.relaxed);
        let head_y = e.body.rest_pos_ws[HumanBone::Head.index()].y;
        e.last_head = XrPose {
            position: Vec3::new(0.0, head_y + 0.08, 0.1),
            orientation: Quat::from_rotation_y(std::f32::consts::PI),
        };
        e
    }

    /// The performer body.
    pub fn body(&self) -> &PerformerBody {
        &self.body
    }

    /// The last output.
    pub fn last(&self) -> &LiveFrame {
        &self.out
    }

    /// Local rotations of the relaxed pose: the rest pose with the arms
    /// hanging (the wrists 2 % short of full reach below the shoulders,
    /// slightly out and forward), fingers straight.
    fn relaxed_locals(&mut self) -> Vec<Quat> {
        self.w.clone_from(&self.body.rest_rot_ws);
        self.pos.clone_from(&self.body.rest_pos_ws);
        for side in Side::BOTH {
            let ua = self.bone(HumanBone::LeftUpperArm, side);
            let reach = self
                .body
                .rest_distance(HumanBone::LeftUpperArm, HumanBone::LeftLowerArm)
                + self
                    .body
                    .rest_distance(HumanBone::LeftLowerArm, HumanBone::LeftHand);
            let root = self.pos[ua];
            let target =
                root + Vec3::new(0.1 * side.sign(), -0.98, 0.05).normalize() * 0.98 * reach;
            let pole = root + Vec3::new(0.3 * side.sign(), -0.5, -1.0);
            self.solve_arm(side, target, pole);
        }
        let sk = &self.body.skeleton;
        let mut locals = vec![Quat::IDENTITY; sk.len()];
        for j in 0..sk.len() {
            locals[j] = match sk.parents[j] {
                Some(p) => (self.w[p].inverse() * self.w[j]).normalize(),
                None => self.w[j],
            };
        }
        locals
    }

    fn bone(&self, left: HumanBone, side: Side) -> usize {
        let b = if side == Side::Right {
            left.mirror()
        } else {
            left
        };
        self.body.joint(b)
    }

    /// Recomputes world rotations of joints not explicitly set (parent ·
    /// rest local) and all positions, parents first.
    fn fk(&mut self) {
        let sk = &self.body.skeleton;
        for j in 0..sk.len() {
            match sk.parents[j] {
                Some(p) => {
                    if !self.set[j] {
                        self.w[j] = (self.w[p] * sk.rest_local[j].rotation).normalize();
                    }
                    self.pos[j] = self.pos[p] + self.w[p] * sk.rest_local[j].translation;
                }
                None => {
                    if !self.set[j] {
                        self.w[j] = sk.rest_local[j].rotation;
                    }
                    self.pos[j] = self.root;
                }
            }
        }
    }

    fn put(&mut self, j: usize, w: Quat) {
        self.w[j] = w.normalize();
        self.set[j] = true;
    }

    /// Two-bone IK of one arm onto `target` with `pole` (world positions
    /// must be current, see [`Estimator::fk`]); leaves `w` updated for the
    /// upper and lower arm and positions recomputed.
    fn solve_arm(&mut self, side: Side, target: Vec3, pole: Vec3) {
        let (ua, la, hd) = (
            self.bone(HumanBone::LeftUpperArm, side),
            self.bone(HumanBone::LeftLowerArm, side),
            self.bone(HumanBone::LeftHand, side),
        );
        let sol = solve_two_bone(
            &TwoBoneInput {
                root_ws: self.pos[ua],
                mid_ws: self.pos[la],
                end_ws: self.pos[hd],
                target_ws: target,
                pole_ws: pole,
            },
            &TwoBoneOptions::default(),
        );
        let w_ua = sol.root_delta_ws * self.w[ua];
        let w_la = sol.mid_delta_ws * sol.root_delta_ws * self.w[la];
        let w_hd = sol.mid_delta_ws * sol.root_delta_ws * self.w[hd];
        self.put(ua, w_ua);
        self.put(la, w_la);
        self.put(hd, w_hd);
        self.fk();
    }

    fn solve_leg(&mut self, side: Side, ankle: Vec3, yaw: f32) {
        let (ul, ll, ft) = (
            self.bone(HumanBone::LeftUpperLeg, side),
            self.bone(HumanBone::LeftLowerLeg, side),
            self.bone(HumanBone::LeftFoot, side),
        );
        let fwd = Quat::from_rotation_y(yaw) * Vec3::Z;
        let pole = self.pos[ll] + fwd;
        let sol = solve_two_bone(
            &TwoBoneInput {
                root_ws: self.pos[ul],
                mid_ws: self.pos[ll],
                end_ws: self.pos[ft],
                target_ws: ankle,
                pole_ws: pole,
            },
            &TwoBoneOptions::default(),
        );
        self.put(ul, sol.root_delta_ws * self.w[ul]);
        self.put(ll, sol.mid_delta_ws * sol.root_delta_ws * self.w[ll]);
        self.put(ft, Quat::from_rotation_y(yaw) * self.body.rest_rot_ws[ft]);
        self.fk();
    }

    /// Estimates the performer frame of `sample` (see the module docs).
    pub fn estimate(&mut self, sample: &XrSample) -> &LiveFrame {
        let dt = match (self.last_time, sample.time_s.is_finite()) {
            (Some(t0), true) => ((sample.time_s - t0) as f32).clamp(0.0, 0.5),
            _ => 0.0,
        };
        let first = self.last_time.is_none();
        if sample.time_s.is_finite() {
            self.last_time = Some(sample.time_s);
        }
        let time_s = self.last_time.unwrap_or(0.0);
        self.set.iter_mut().for_each(|s| *s = false);
        self.w.clone_from(&self.body.rest_rot_ws);

        // 1. Head.
        let head_status = if !sample.head_tracked {
            PartStatus::Untracked
        } else if sample.head.is_valid() {
            self.last_head = XrPose {
                position: sample.head.position,
                orientation: sample.head.orientation.normalize(),
            };
            PartStatus::Ok
        } else {
            PartStatus::Rejected
        };
        let hmd = self.last_head;
        let d_head = (hmd.orientation * Quat::from_rotation_y(std::f32::consts::PI)).normalize();
        let b = &self.body;
        let j_head = b.joint(HumanBone::Head);
        let eye_mid = 0.5
            * (b.rest_pos_ws[HumanBone::LeftEye.index()]
                + b.rest_pos_ws[HumanBone::RightEye.index()]);
        let p_head = hmd.position - d_head * (eye_mid - b.rest_pos_ws[j_head]);

        // 2. Heading.
        let yaw_head = yaw_of(d_head);
        if first {
            self.psi = yaw_head;
        } else {
            let alpha = 1.0 - (-dt / 0.5).exp();
            self.psi = wrap(self.psi + alpha * wrap(yaw_head - self.psi));
            let lag = wrap(yaw_head - self.psi);
            if lag.abs() > MAX_LAG {
                self.psi = wrap(yaw_head - MAX_LAG * lag.signum());
            }
        }
        let psi = self.psi;
        let rel = wrap(yaw_head - psi);

        // 3. Neck base and spine.
        let b = &self.body;
        let j_neck = b.joint(HumanBone::Neck);
        let l_neck = b.rest_distance(HumanBone::Neck, HumanBone::Head);
        let up_mean = (Vec3::Y + d_head * Vec3::Y).normalize_or(Vec3::Y);
        let p_neck = p_head - l_neck * up_mean;
        let l_trunk = b.rest_distance(HumanBone::Hips, HumanBone::Neck);
        let hips_h = b.rest_pos_ws[0].y;
        let cos_t = ((p_neck.y - hips_h) / l_trunk).clamp(MAX_BEND.cos(), 1.0);
        let theta = cos_t.acos();
        for (k, bone) in TRUNK.iter().enumerate() {
            let j = self.body.joint(*bone);
            let q = Quat::from_rotation_y(psi + TWIST[k] * rel)
                * Quat::from_rotation_x(BEND[k] * theta)
                * self.body.rest_rot_ws[j];
            self.put(j, q);
        }
        self.root = Vec3::ZERO;
        self.fk();
        let offset = p_neck - self.pos[j_neck];
        self.root = offset;
        self.fk();
        let neck_unposed = Quat::from_rotation_y(psi + 0.9 * rel)
            * Quat::from_rotation_x(theta)
            * self.body.rest_rot_ws[j_neck];
        let cur = neck_unposed * self.body.rest_dir_ls[j_neck];
        self.put(
            j_neck,
            rotation_between(cur, p_head - p_neck) * neck_unposed,
        );
        self.put(j_head, d_head * self.body.rest_rot_ws[j_head]);
        self.fk();

        // 4–6. Arms, hands, fingers.
        let mut status = LiveStatus {
            head: head_status,
            hands: [PartStatus::Untracked; 2],
            grips: [PartStatus::Untracked; 2],
            hand_weight: [0.0; 2],
            stepping: [false; 2],
            repaired: 0,
        };
        let mut live = [false; 2];
        let mut fingers_live = [false; 2];
        for side in Side::BOTH {
            let h = side_index(side);
            let hand = &sample.hands[h];
            let hs = hand_status(hand);
            let frame = if hs == PartStatus::Ok {
                hand_frame(&hand.positions, side)
            } else {
                None
            };
            status.hands[h] = if hs == PartStatus::Ok && frame.is_none() {
                PartStatus::Rejected
            } else {
                hs
            };
            let grip = sample.grips[h];
            status.grips[h] = match grip {
                None => PartStatus::Untracked,
                Some(g) if g.is_valid() => PartStatus::Ok,
                Some(_) => PartStatus::Rejected,
            };
            // Wrist target and hand frame.
            let target = match (frame, grip) {
                (Some(f), _) => {
                    self.out.joint_radii_m[h] = hand.radii;
                    self.last_hand[h] = Some((hand.positions, f));
                    fingers_live[h] = true;
                    Some(f)
                }
                (None, Some(g)) if g.is_valid() => {
                    let q = g.orientation.normalize();
                    let dir = q * -Vec3::Z;
                    let x = q * Vec3::X * -side.sign();
                    let dorsal = try_unit(x - dir * x.dot(dir)).unwrap_or(Vec3::Y);
                    Some(HandFrame {
                        origin: g.position + q * GRIP_TO_WRIST,
                        dir,
                        dorsal,
                    })
                }
                _ => None,
            };
            let Some(f) = target else { continue };
            live[h] = true;
            self.arm_to(side, &f, psi);
            if fingers_live[h] {
                let hd = self.bone(HumanBone::LeftHand, side);
                let w_hd = self.w[hd];
                for digit in Digit::ALL {
                    let bones = self.body.fingers[h][digit.index()];
                    digit_world_rotations(
                        w_hd,
                        digit,
                        &bones,
                        &hand.positions,
                        &mut self.scratch_digit,
                    );
                    for s in 0..3 {
                        self.put(bones[s].joint, self.scratch_digit[s]);
                    }
                }
            }
        }
        self.fk();

        // 7. Legs.
        self.legs(psi, dt, first, &mut status);

        // Local rotations, then the fades.
        let sk = &self.body.skeleton;
        let pose = &mut self.out.frame.pose;
        for j in 0..sk.len() {
            pose.local_rotations[j] = match sk.parents[j] {
                Some(p) => (self.w[p].inverse() * self.w[j]).normalize(),
                None => self.w[j],
            };
        }
        pose.root_translation = self.root;
        for h in 0..2 {
            let fade = &mut self.fades[h];
            if fade.live != live[h] {
                fade.live = live[h];
                fade.u = if first { 1.0 } else { 0.0 };
                for (k, &j) in self.hand_joints[h].iter().enumerate() {
                    fade.from[k] = self.prev_out[j];
                }
            }
            fade.u = (fade.u + if FADE_S > 0.0 { dt / FADE_S } else { 1.0 }).min(1.0);
            let s = smoothstep(fade.u);
            for (k, &j) in self.hand_joints[h].iter().enumerate() {
                let goal = if fade.live {
                    self.out.frame.pose.local_rotations[j]
                } else {
                    self.relaxed[j]
                };
                self.out.frame.pose.local_rotations[j] = fade.from[k].slerp(goal, s).normalize();
            }
            status.hand_weight[h] = if fade.live { s } else { 1.0 - s };
        }
        // Never NaN out.
        let mut repaired = 0;
        for (j, q) in self.out.frame.pose.local_rotations.iter_mut().enumerate() {
            if !q.is_finite() {
                *q = self.relaxed[j];
                repaired += 1;
            }
        }
        if !self.out.frame.pose.root_translation.is_finite() {
            self.out.frame.pose.root_translation = self.body.skeleton.rest_local[0].translation;
            repaired += 1;
        }
        status.repaired = repaired;
        self.prev_locals_store();
        self.out.frame.time_s = time_s;
        // A hand stays flagged tracked on the frame its fade-out completes
        // (weight 0 now, > 0 before): the encoder's "hold last good" then
        // holds the relaxed pose. Without it, a fade finished within one
        // frame (dt ≥ FADE_S, a slow page) would hold the last live pose.
        let prev_w = self.out.status.hand_weight;
        let shown = [0, 1].map(|h| status.hand_weight[h] > 0.0 || prev_w[h] > 0.0);
        self.out.frame.tracking = Tracking {
            hands: [0, 1].map(|h| live[h] || shown[h]),
            // Grip-only hands leave the fingers untracked; a fading hand keeps them.
            fingers: [0, 1].map(|h| fingers_live[h] || (!live[h] && shown[h])),
            feet: [false; 2],
            head: head_status == PartStatus::Ok,
        };
        self.out.status = status;
        &self.out
    }

    fn prev_locals_store(&mut self) {
        self.prev_out
            .copy_from_slice(&self.out.frame.pose.local_rotations);
    }

    /// Clavicle, arm and hand of `side` onto the hand frame `f` (its origin
    /// is the wrist target).
    fn arm_to(&mut self, side: Side, f: &HandFrame, psi: f32) {
        let h = side_index(side);
        let sh = self.bone(HumanBone::LeftShoulder, side);
        let cur = self.w[sh] * self.body.rest_dir_ls[sh];
        let swing = partial(rotation_between(cur, f.origin - self.pos[sh]), 0.3, 0.35);
        self.put(sh, swing * self.w[sh]);
        self.fk();
        let (ua, la, hd) = (
            self.bone(HumanBone::LeftUpperArm, side),
            self.bone(HumanBone::LeftLowerArm, side),
            self.bone(HumanBone::LeftHand, side),
        );
        let l1 = self.pos[ua].distance(self.pos[la]);
        let l2 = self.pos[la].distance(self.pos[hd]);
        let mid = 0.5 * (self.pos[ua] + f.origin);
        let out_down_back = Vec3::new(0.5 * side.sign(), -1.0, -0.4).normalize();
        let default = mid + Quat::from_rotation_y(psi) * out_down_back * (0.5 * (l1 + l2));
        let from_hand = f.origin - f.dir * l2;
        let pole = 0.5 * (default + from_hand);
        self.solve_arm(side, f.origin, pole);
        let rf = self.body.rest_hand[h];
        let d = rotation_from_frames(rf.dir, rf.dorsal, f.dir, f.dorsal);
        self.put(hd, d * self.body.rest_rot_ws[hd]);
        self.fk();
    }

    fn legs(&mut self, psi: f32, dt: f32, first: bool, status: &mut LiveStatus) {
        let hips = self.pos[0];
        let heading = Quat::from_rotation_y(psi);
        let desired = Side::BOTH.map(|side| {
            let ul = self.bone(HumanBone::LeftUpperLeg, side);
            let ft = self.bone(HumanBone::LeftFoot, side);
            let rest = self.body.rest_pos_ws[ft] - self.body.rest_pos_ws[0];
            let lateral = self.body.rest_pos_ws[ul].x - self.body.rest_pos_ws[0].x;
            let p = hips + heading * Vec3::new(lateral, 0.0, rest.z);
            Vec3::new(p.x, self.body.rest_pos_ws[ft].y, p.z)
        });
        if first || !self.feet_init {
            for h in 0..2 {
                let f = &mut self.feet[h];
                f.planted = desired[h];
                f.yaw = psi;
                f.step = None;
            }
            self.feet_init = true;
        }
        let height = self.body.morphology.height_m;
        if self.feet.iter().all(|f| f.step.is_none()) {
            let err = [0, 1].map(|h| {
                let f = &self.feet[h];
                let d = (f.planted - desired[h]).with_y(0.0).length() / (STEP_TRIGGER * height);
                let y = wrap(psi - f.yaw).abs() / (40f32.to_radians());
                d.max(y)
            });
            let h = if err[0] >= err[1] { 0 } else { 1 };
            if err[h] > 1.0 {
                let f = &mut self.feet[h];
                f.from = f.planted;
                f.from_yaw = f.yaw;
                f.to = desired[h];
                f.to_yaw = psi;
                f.step = Some(0.0);
            }
        }
        for side in Side::BOTH {
            let h = side_index(side);
            let f = &mut self.feet[h];
            let (p, yaw) = match f.step {
                Some(u) => {
                    let u = (u + dt / STEP_TIME_S).min(1.0);
                    let s = smoothstep(u);
                    let p =
                        f.from.lerp(f.to, s) + Vec3::Y * (0.06 * (std::f32::consts::PI * u).sin());
                    let yaw = f.from_yaw + wrap(f.to_yaw - f.from_yaw) * s;
                    if u >= 1.0 {
                        f.planted = f.to;
                        f.yaw = f.to_yaw;
                        f.step = None;
                    } else {
                        f.step = Some(u);
                    }
                    status.stepping[h] = true;
                    (p, yaw)
                }
                None => (f.planted, f.yaw),
            };
            self.solve_leg(side, p, yaw);
        }
    }
}

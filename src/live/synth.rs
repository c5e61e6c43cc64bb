//! Synthetic XR input from a posed performer: the `XRHand` joints a
//! runtime would report for a skeleton's hand, and a whole [`XrSample`]
//! for a pose. For tests, the calibration flow's self-checks and the
//! desktop emulation; the inverse of the estimator's mapping.

use glam::{Affine3A, Quat, Vec3};

use super::body::PerformerBody;
use super::hand::{HandFrame, HandGeometry};
use super::xr::{
    bone_start_joint, digit_tip, side_index, XrHand, XrPose, XrSample, HAND_JOINT_COUNT,
};
use crate::skeleton::{Digit, HumanBone, Pose, Side};

/// Fraction of the wrist → knuckle segment at which a finger's XR
/// metacarpal joint is placed.
pub const METACARPAL_FRACTION: f32 = 0.3;

/// The orientation the spec gives a joint whose bone points along `dir`
/// with the back of the hand towards `dorsal`: −Z = `dir`, +Y = `dorsal`.
pub fn joint_orientation(dir: Vec3, dorsal: Vec3) -> Quat {
    crate::geometry::rotation_from_frames(Vec3::NEG_Z, Vec3::Y, dir, dorsal)
}

/// The XR hand of `side` of `body` posed by world transforms `world`
/// (FK of a pose): the wrist at the hand joint, knuckles and phalanx joints
/// at the finger joints, each tip one distal length past the distal joint,
/// finger metacarpals at [`METACARPAL_FRACTION`] of wrist → knuckle; every
/// joint oriented by its bone and the hand's back; radii `radius_m`.
pub fn xr_hand_from_world(
    body: &PerformerBody,
    world: &[Affine3A],
    side: Side,
    radius_m: [f32; HAND_JOINT_COUNT],
) -> XrHand {
    let h = side_index(side);
    let hand_b = if side == Side::Left {
        HumanBone::LeftHand
    } else {
        HumanBone::RightHand
    };
    let pos = |b: HumanBone| Vec3::from(world[b.index()].translation);
    let rot = |b: HumanBone| world[b.index()].to_scale_rotation_translation().1;
    let mut p = [Vec3::ZERO; HAND_JOINT_COUNT];
    let mut q = [Quat::IDENTITY; HAND_JOINT_COUNT];
    let w_hand = rot(hand_b);
    let rf = body.rest_hand[h];
    let dorsal_of = |r: Quat| (r * body.rest_rot_ws[hand_b.index()].inverse()) * rf.dorsal;
    p[0] = pos(hand_b);
    q[0] = joint_orientation(
        (w_hand * body.rest_rot_ws[hand_b.index()].inverse()) * rf.dir,
        dorsal_of(w_hand),
    );
    for digit in Digit::ALL {
        let bones = body.fingers[h][digit.index()];
        for s in 0..3 {
            let b = HumanBone::finger_bone(side, digit, s);
            let j = bone_start_joint(digit, s);
            p[j] = pos(b);
            let r = rot(b);
            let dir = r * bones[s].dir_ls;
            let dorsal = dorsal_of(r);
            q[j] = joint_orientation(dir, (dorsal - dir * dorsal.dot(dir)).normalize_or(Vec3::Y));
        }
        let distal = HumanBone::finger_bone(side, digit, 2);
        let t = digit_tip(digit);
        p[t] = pos(distal) + rot(distal) * bones[2].dir_ls * bones[2].length_m;
        q[t] = q[t - 1];
        if digit != Digit::Thumb {
            let k = pos(HumanBone::finger_bone(side, digit, 0));
            p[t - 4] = p[0].lerp(k, METACARPAL_FRACTION);
            q[t - 4] = q[0];
        }
    }
    XrHand {
        tracked: true,
        positions: p,
        orientations: q,
        radii: radius_m,
    }
}

/// Typical joint radii of an adult hand, metres (the emulator's relaxed
/// hand, rounded): wrist and palm 2 cm down to 5 mm at the little tip.
pub fn typical_radii() -> [f32; HAND_JOINT_COUNT] {
    let mut r = [0.0; HAND_JOINT_COUNT];
    r[0] = 0.021;
    r[1] = 0.019;
    r[2] = 0.012;
    r[3] = 0.010;
    r[4] = 0.009;
    for d in 0..4 {
        let b = 5 + 5 * d;
        let k = 1.0 - 0.08 * d as f32;
        r[b] = 0.021 * k;
        r[b + 1] = 0.011 * k;
        r[b + 2] = 0.009 * k;
        r[b + 3] = 0.008 * k;
        r[b + 4] = 0.007 * k;
    }
    r
}

/// The XR hand of geometry `g` placed at hand frame `f` (every joint
/// oriented like the hand).
pub fn xr_hand_from_geometry(g: &HandGeometry, f: &HandFrame) -> XrHand {
    let q = joint_orientation(f.dir, f.dorsal);
    XrHand {
        tracked: true,
        positions: g.joints_hs.map(|l| f.to_space(l)),
        orientations: [q; HAND_JOINT_COUNT],
        radii: g.radii_m,
    }
}

/// The sample a runtime would report for `body` in `pose`: the headset at
/// the eye midpoint looking where the head looks, both hands tracked, no
/// grips.
pub fn sample_from_pose(body: &PerformerBody, pose: &Pose, time_s: f64) -> XrSample {
    let mut world = vec![Affine3A::IDENTITY; body.skeleton.len()];
    body.skeleton.world_transforms(pose, &mut world);
    let head = world[HumanBone::Head.index()];
    let eye = 0.5
        * (Vec3::from(world[HumanBone::LeftEye.index()].translation)
            + Vec3::from(world[HumanBone::RightEye.index()].translation));
    let head_rot = head.to_scale_rotation_translation().1
        * body.rest_rot_ws[HumanBone::Head.index()].inverse();
    XrSample {
        time_s,
        head: XrPose {
            position: eye,
            orientation: (head_rot * Quat::from_rotation_y(std::f32::consts::PI)).normalize(),
        },
        head_tracked: true,
        grips: [None, None],
        buttons: [[0.0; 2]; 2],
        hands: Side::BOTH.map(|s| xr_hand_from_world(body, &world, s, typical_radii())),
    }
}

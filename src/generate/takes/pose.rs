//! Posing helpers for the take generator: the relaxed standing pose, the
//! deterministic secondary motion (breathing, sway, weight shift), hand
//! shapes, and arm placement by two-bone IK with a prescribed hand
//! orientation.

use glam::{Affine3A, Quat, Vec3};

use crate::generate::GeneratedBody;
use crate::geometry::{
    apply_two_bone, rotation_from_frames, solve_two_bone, TwoBoneChain, TwoBoneInput,
    TwoBoneOptions,
};
use crate::skeleton::{Digit, HumanBone, Pose, Side};

/// Joint index of `b` in the generated skeleton.
pub fn j(b: HumanBone) -> usize {
    b.index()
}

/// A left-side bone's counterpart on `side`.
pub fn sided(left: HumanBone, side: Side) -> HumanBone {
    if side == Side::Left {
        left
    } else {
        left.mirror()
    }
}

/// World transforms of `pose`.
pub fn fk(body: &GeneratedBody, pose: &Pose) -> Vec<Affine3A> {
    let mut out = vec![Affine3A::IDENTITY; body.avatar.skeleton.len()];
    body.avatar.skeleton.world_transforms(pose, &mut out);
    out
}

/// Rotation part of an affine transform (unit scale).
pub fn rot(m: &Affine3A) -> Quat {
    Quat::from_mat3a(&m.matrix3).normalize()
}

/// Smoothstep `3u² − 2u³` of `u` clamped to [0, 1].
pub fn smooth(u: f32) -> f32 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// Relaxed standing pose: arms down 70° from the T-pose with slightly bent
/// elbows, relaxed fingers.
pub fn relaxed(body: &GeneratedBody) -> Pose {
    let mut p = Pose::rest(&body.avatar.skeleton);
    // Slightly soft knees, so the planted legs can follow the hip sway.
    p.root_translation.y -= RELAXED_HIP_DROP_M;
    for side in [Side::Left, Side::Right] {
        let s = side.sign(); // +1 left
        p.local_rotations[j(sided(HumanBone::LeftUpperArm, side))] =
            Quat::from_rotation_z(-s * 1.22);
        p.local_rotations[j(sided(HumanBone::LeftLowerArm, side))] =
            Quat::from_rotation_y(-s * 0.25);
        set_hand_shape(&mut p, side, HandShape::Relaxed, 1.0);
    }
    p
}

/// How much lower the hips are in [`relaxed`] than in the bind pose, metres.
pub const RELAXED_HIP_DROP_M: f32 = 0.02;

/// Keeps both feet where they are in the bind pose (flat on the floor) by
/// two-bone IK on the legs, knees bending forward.
pub fn plant_feet(body: &GeneratedBody, p: &mut Pose) {
    for side in [Side::Left, Side::Right] {
        let bones = [
            sided(HumanBone::LeftUpperLeg, side),
            sided(HumanBone::LeftLowerLeg, side),
            sided(HumanBone::LeftFoot, side),
        ];
        let ankle = body.layout.joint(bones[2]);
        let knee = body.layout.joint(bones[1]);
        place_chain(
            body,
            p,
            bones,
            ankle,
            knee + Vec3::new(0.0, 0.0, 1.0),
            Some(Quat::IDENTITY),
        );
        p.local_rotations[j(sided(HumanBone::LeftToes, side))] = Quat::IDENTITY;
    }
}

/// Adds the secondary motion at time `t_s` (seconds): a slow lateral weight
/// shift and sway of the hips, breathing on the spine and chest, a slight
/// head drift. Deterministic, a few millimetres and milliradians. `amount`
/// scales it (1 normal).
pub fn add_secondary(p: &mut Pose, t_s: f32, amount: f32) {
    use std::f32::consts::TAU;
    let a = amount;
    p.root_translation += Vec3::new(
        0.012 * (TAU * 0.23 * t_s).sin(),
        0.002 * (TAU * 0.46 * t_s).sin(),
        0.006 * (TAU * 0.17 * t_s + 0.7).sin(),
    ) * a;
    let breathe = (TAU * 0.28 * t_s).sin();
    let sway = (TAU * 0.23 * t_s).sin();
    let m = |q: &mut Quat, d: Quat| *q = (*q * d).normalize();
    m(
        &mut p.local_rotations[j(HumanBone::Hips)],
        Quat::from_rotation_z(-0.015 * sway * a),
    );
    m(
        &mut p.local_rotations[j(HumanBone::Spine)],
        Quat::from_rotation_z(0.012 * sway * a) * Quat::from_rotation_x(-0.008 * breathe * a),
    );
    m(
        &mut p.local_rotations[j(HumanBone::Chest)],
        Quat::from_rotation_x(-0.012 * breathe * a),
    );
    m(
        &mut p.local_rotations[j(HumanBone::UpperChest)],
        Quat::from_rotation_x(-0.008 * breathe * a),
    );
    m(
        &mut p.local_rotations[j(HumanBone::Head)],
        Quat::from_rotation_y(0.02 * (TAU * 0.13 * t_s).sin() * a),
    );
}

/// A hand shape (finger flexion per segment).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HandShape {
    /// Slightly curled fingers.
    Relaxed,
    /// Straight fingers together.
    Flat,
    /// Index extended, the other fingers curled.
    Point,
    /// Fingers spread and curled as if scratching.
    Claw,
    /// Index curled to meet the thumb, the other fingers loosely curled.
    Pinch,
    /// Fingers bent at the knuckles to close over the back of the other hand
    /// (interlaced fingers), thumb relaxed.
    Interlace,
    /// Fingers loosely curled round a limb, the thumb lifted away from the
    /// palm (extended by [`GRIP_THUMB_RAD`]) so that it rests beside a
    /// convex surface the palm lies on instead of pressing into it (a hand
    /// on the other upper arm, arms crossed).
    Grip,
}

/// Thumb segment flexions of [`HandShape::Grip`], radians (negative lifts
/// the thumb off the palmar side).
pub const GRIP_THUMB_RAD: [f32; 3] = [-0.4, 0.0, 0.0];

/// Finger segment flexions (not the thumb) of [`HandShape::Grip`], radians.
pub const GRIP_FINGERS_RAD: [f32; 3] = [0.1, 0.15, 0.1];

fn shape_angles(shape: HandShape, d: Digit) -> [f32; 3] {
    use Digit::*;
    match (shape, d) {
        (HandShape::Relaxed, Thumb) => [0.15, 0.15, 0.1],
        (HandShape::Relaxed, _) => [0.2, 0.3, 0.2],
        (HandShape::Flat, _) => [0.0, 0.02, 0.02],
        (HandShape::Point, Index) => [0.03, 0.03, 0.02],
        (HandShape::Point, Thumb) => [0.5, 0.5, 0.4],
        (HandShape::Point, _) => [1.45, 1.6, 1.0],
        (HandShape::Claw, Thumb) => [0.3, 0.3, 0.2],
        (HandShape::Claw, _) => [0.5, 0.9, 0.6],
        (HandShape::Pinch, Thumb) => [0.15, 0.15, 0.1],
        (HandShape::Pinch, Index) => [0.85, 0.9, 0.5],
        (HandShape::Pinch, _) => [0.7, 0.9, 0.6],
        (HandShape::Interlace, Thumb) => [0.15, 0.15, 0.1],
        (HandShape::Interlace, _) => INTERLACE_FLEX,
        (HandShape::Grip, Thumb) => GRIP_THUMB_RAD,
        (HandShape::Grip, _) => GRIP_FINGERS_RAD,
    }
}

/// Flexion of the fingers (not the thumb) in [`HandShape::Interlace`]:
/// bent at the knuckles so the two hands' fingers converge into one layer
/// between the palms by the end of the proximal phalanges, then curled.
pub const INTERLACE_FLEX: [f32; 3] = [0.3, 0.45, 0.3];

/// Abduction of the index, middle, ring and little fingers in
/// [`HandShape::Interlace`], radians towards the index side: about 0.3 rad
/// between neighbours (the little finger, thinner, 0.25), so the fingers
/// fan out and a finger of the other hand fits between two of them.
pub const INTERLACE_SPREAD_RAD: [f32; 4] = [0.45, 0.15, -0.15, -0.4];

/// Extra abduction of the index, middle, ring and little fingers in
/// [`HandShape::Interlace`], radians towards the index on the right hand
/// and towards the little finger on the left: the two fans turned against
/// each other so each right finger is centred between two left ones
/// (tuned on the measured gaps of the adjacent proximal pairs, which were
/// +6.6 … −3.6 mm without it; the little fingers, thinner and shorter, need more).
pub const INTERLACE_TILT_RAD: [f32; 4] = [0.025, 0.025, 0.025, 0.08];

/// Abduction of digit `d`'s proximal segment on `side` in `shape`, radians
/// towards the index side (0 for the thumb and every shape but `Interlace`).
fn shape_spread(shape: HandShape, side: Side, d: Digit) -> f32 {
    if shape != HandShape::Interlace || d == Digit::Thumb {
        return 0.0;
    }
    INTERLACE_SPREAD_RAD[d.index() - 1] - side.sign() * INTERLACE_TILT_RAD[d.index() - 1]
}

/// Local rotation of segment `seg` of digit `d` on `side`: abduction
/// `spread` (radians towards the index, about the palm normal, proximal
/// segment only) after flexion `flex`.
fn digit_rotation(side: Side, d: Digit, seg: usize, flex: f32, spread: f32) -> Quat {
    let f = Quat::from_axis_angle(flex_axis(side, d), flex);
    if seg == 0 && spread != 0.0 {
        // Bind: fingers along ±X (left +X), the index at +Z, palm normal Y:
        // turning about Y by −sign·a moves the finger towards +Z.
        Quat::from_rotation_y(-side.sign() * spread) * f
    } else {
        f
    }
}

/// Flexion axis (local = world in the bind pose) of digit `d` on `side`:
/// positive rotation curls the tip towards the palm (−Y).
pub fn flex_axis(side: Side, d: Digit) -> Vec3 {
    match d {
        Digit::Thumb => Vec3::X,
        _ => -side.sign() * Vec3::Z,
    }
}

/// Sets the fingers of `side` to `shape`, blended from straight by `w` ∈ [0, 1].
pub fn set_hand_shape(p: &mut Pose, side: Side, shape: HandShape, w: f32) {
    for d in Digit::ALL {
        let a = shape_angles(shape, d);
        let spread = shape_spread(shape, side, d) * w;
        for (seg, ang) in a.iter().enumerate() {
            p.local_rotations[j(HumanBone::finger_bone(side, d, seg))] =
                digit_rotation(side, d, seg, ang * w, spread);
        }
    }
}

/// Blends the fingers of `side` from shape `a` to `b` by `w`.
pub fn blend_hand_shape(p: &mut Pose, side: Side, a: HandShape, b: HandShape, w: f32) {
    for d in Digit::ALL {
        let (x, y) = (shape_angles(a, d), shape_angles(b, d));
        let (sa, sb) = (shape_spread(a, side, d), shape_spread(b, side, d));
        let spread = sa + (sb - sa) * w;
        for seg in 0..3 {
            let ang = x[seg] + (y[seg] - x[seg]) * w;
            p.local_rotations[j(HumanBone::finger_bone(side, d, seg))] =
                digit_rotation(side, d, seg, ang, spread);
        }
    }
}

/// The hand's world rotation making its finger direction `fingers_ws` and
/// its palmar direction `palm_ws` (orthogonalised: the palm direction wins).
pub fn hand_rotation(side: Side, fingers_ws: Vec3, palm_ws: Vec3) -> Quat {
    let palm = palm_ws.normalize();
    let fingers = (fingers_ws - palm * fingers_ws.dot(palm)).normalize();
    // Bind: fingers along ±X (left +X), palmar −Y.
    rotation_from_frames(Vec3::X * side.sign(), -Vec3::Y, fingers, palm)
}

/// Places the arm of `side` so that the wrist reaches `wrist_ws` with the
/// elbow bending towards `pole_ws`, then gives the hand the world rotation
/// `hand_ws`. Returns the IK residual (metres).
pub fn place_arm(
    body: &GeneratedBody,
    p: &mut Pose,
    side: Side,
    wrist_ws: Vec3,
    pole_ws: Vec3,
    hand_ws: Quat,
) -> f32 {
    place_chain(
        body,
        p,
        [
            sided(HumanBone::LeftUpperArm, side),
            sided(HumanBone::LeftLowerArm, side),
            sided(HumanBone::LeftHand, side),
        ],
        wrist_ws,
        pole_ws,
        Some(hand_ws),
    )
}

/// Two-bone IK on `bones` = (root, mid, end) towards `end_ws`, then the end
/// bone's world rotation set to `end_rot_ws` if given. Returns the residual.
pub fn place_chain(
    body: &GeneratedBody,
    p: &mut Pose,
    bones: [HumanBone; 3],
    end_ws: Vec3,
    pole_ws: Vec3,
    end_rot_ws: Option<Quat>,
) -> f32 {
    let sk = &body.avatar.skeleton;
    let w = fk(body, p);
    let pos = |b: HumanBone| Vec3::from(w[j(b)].translation);
    let input = TwoBoneInput {
        root_ws: pos(bones[0]),
        mid_ws: pos(bones[1]),
        end_ws: pos(bones[2]),
        target_ws: end_ws,
        pole_ws,
    };
    let sol = solve_two_bone(&input, &TwoBoneOptions::default());
    apply_two_bone(
        sk,
        &w,
        TwoBoneChain {
            root: j(bones[0]),
            mid: j(bones[1]),
            end: j(bones[2]),
        },
        &sol,
        p,
    );
    if let Some(r) = end_rot_ws {
        let w = fk(body, p);
        let parent = rot(&w[j(bones[1])]);
        p.local_rotations[j(bones[2])] = (parent.inverse() * r).normalize();
    }
    sol.residual_m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothstep_closed_form() {
        // 3u² − 2u³ at u = ½ is 3/4 − 1/4 = ½; clamped outside [0, 1].
        assert_eq!(smooth(0.5), 0.5);
        assert_eq!(smooth(-1.0), 0.0);
        assert_eq!(smooth(2.0), 1.0);
    }

    #[test]
    fn hand_rotation_maps_bind_axes_to_the_goal() {
        // The left hand's bind fingers (+X) and palm (−Y) go exactly where asked
        // when the two goal directions are already orthogonal.
        for side in [Side::Left, Side::Right] {
            let q = hand_rotation(side, Vec3::Z, Vec3::X);
            assert!((q * (Vec3::X * side.sign())).abs_diff_eq(Vec3::Z, 1e-5));
            assert!((q * -Vec3::Y).abs_diff_eq(Vec3::X, 1e-5));
        }
        // A non-orthogonal finger hint is projected: the palm direction wins.
        let q = hand_rotation(Side::Left, Vec3::new(1.0, 1.0, 0.0), Vec3::Y);
        assert!(
            (q * -Vec3::Y).abs_diff_eq(Vec3::Y, 1e-5) && (q * Vec3::X).abs_diff_eq(Vec3::X, 1e-5)
        );
    }

    #[test]
    fn flexion_curls_towards_the_palm() {
        // Positive flexion about the flexion axis turns the finger's rest
        // direction towards the palmar side (−Y) on both hands.
        for side in [Side::Left, Side::Right] {
            let tip =
                Quat::from_axis_angle(flex_axis(side, Digit::Index), 0.5) * (Vec3::X * side.sign());
            assert!(tip.y < -0.4, "{side:?}: {tip}");
        }
    }

    #[test]
    fn interlace_spread_fans_towards_the_index() {
        // Rotating about the palm normal (Y) by −sign·a turns a finger's
        // bind direction (±X) by a towards +Z (the index side): the index
        // (0.45 rad plus the tilt) tips by its sine towards +Z, the little
        // finger (−0.4 rad plus the tilt) towards −Z; flexion 0 keeps both in
        // the palm plane.
        for side in [Side::Left, Side::Right] {
            let dir = |d| {
                digit_rotation(side, d, 0, 0.0, shape_spread(HandShape::Interlace, side, d))
                    * (Vec3::X * side.sign())
            };
            let (i, l) = (dir(Digit::Index), dir(Digit::Little));
            // The tilt adds towards the index on the right hand and takes
            // away on the left (sign −1 on the right).
            let tilt = |k: usize| -side.sign() * INTERLACE_TILT_RAD[k];
            assert!((i.z - (0.45 + tilt(0)).sin()).abs() < 1e-5, "{side:?} {i}");
            assert!((l.z - (-0.4 + tilt(3)).sin()).abs() < 1e-5, "{side:?} {l}");
            assert!(i.y.abs() < 1e-6 && l.y.abs() < 1e-6);
        }
        assert_eq!(shape_spread(HandShape::Flat, Side::Left, Digit::Index), 0.0);
    }

    #[test]
    fn place_arm_reaches_a_reachable_wrist_target() {
        let body = super::super::test_performer();
        let mut p = relaxed(&body);
        let shoulder = body.layout.joint(HumanBone::RightUpperArm);
        let target = shoulder + Vec3::new(0.1, -0.3, 0.25);
        let hand_ws = hand_rotation(Side::Right, Vec3::Z, -Vec3::X);
        let residual = place_arm(
            &body,
            &mut p,
            Side::Right,
            target,
            shoulder + Vec3::new(-0.3, -0.3, -0.2),
            hand_ws,
        );
        let w = fk(&body, &p);
        let wrist = Vec3::from(w[j(HumanBone::RightHand)].translation);
        assert!(
            residual < 1e-4 && wrist.distance(target) < 1e-4,
            "{wrist} vs {target}"
        );
        assert!(rot(&w[j(HumanBone::RightHand)]).dot(hand_ws).abs() > 1.0 - 1e-5);
    }
}

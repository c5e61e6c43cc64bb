//! Unity humanoid bone names (as VMC sends them) ↔ VRM 1.0 [`HumanBone`],
//! and Unity's left-handed coordinates ↔ selftouch's right-handed ones.
//!
//! # Bone names
//! VMC `/VMC/Ext/Bone/Pos` names bones by Unity's `HumanBodyBones` enum
//! (<https://docs.unity3d.com/ScriptReference/HumanBodyBones.html>). Those are
//! the VRM 1.0 names with a capital first letter, except the thumb: Unity's
//! (and VRM 0.x's) `ThumbProximal / ThumbIntermediate / ThumbDistal` are VRM
//! 1.0's `thumbMetacarpal / thumbProximal / thumbDistal` (VRM 1.0 renamed the
//! thumb segments to the anatomical ones; `VRMC_vrm-1.0/humanoid.md`).
//!
//! # Coordinates
//! Unity is left-handed, +Y up, +Z forward, +X right; a humanoid faces +Z,
//! so its left hand is at −X. selftouch is right-handed, +Y up, the
//! character facing +Z with its left at +X (VRM 1.0 / glTF). The change of
//! basis is the mirror `M = diag(−1, 1, 1)` (UniVRM's glTF ↔ Unity
//! conversion for VRM 1.0 is the same X flip):
//! - positions: `(x, y, z)_unity → (−x, y, z)`;
//! - rotations: `R_rh = M · R_unity · M`. A mirror reverses orientation, so
//!   a rotation by θ about axis `a` becomes a rotation by −θ about `M·a`,
//!   i.e. by θ about `−M·a`; for a quaternion `(x, y, z, w)` that is
//!   `(x, −y, −z, w)`.
//!
//! Both maps are involutions (applying twice gives the input back), and they
//! commute with composition: `conv(q₁·q₂) = conv(q₁)·conv(q₂)`, so local
//! rotations stay local rotations.

use glam::{Quat, Vec3};

use crate::skeleton::{HumanBone, HUMAN_BONE_COUNT};

/// Unity `HumanBodyBones` name of each VRM 1.0 bone, in [`HumanBone::ALL`] order.
pub const UNITY_BONE_NAMES: [&str; HUMAN_BONE_COUNT] = [
    "Hips",
    "Spine",
    "Chest",
    "UpperChest",
    "Neck",
    "Head",
    "LeftEye",
    "RightEye",
    "Jaw",
    "LeftUpperLeg",
    "LeftLowerLeg",
    "LeftFoot",
    "LeftToes",
    "RightUpperLeg",
    "RightLowerLeg",
    "RightFoot",
    "RightToes",
    "LeftShoulder",
    "LeftUpperArm",
    "LeftLowerArm",
    "LeftHand",
    "RightShoulder",
    "RightUpperArm",
    "RightLowerArm",
    "RightHand",
    "LeftThumbProximal",
    "LeftThumbIntermediate",
    "LeftThumbDistal",
    "LeftIndexProximal",
    "LeftIndexIntermediate",
    "LeftIndexDistal",
    "LeftMiddleProximal",
    "LeftMiddleIntermediate",
    "LeftMiddleDistal",
    "LeftRingProximal",
    "LeftRingIntermediate",
    "LeftRingDistal",
    "LeftLittleProximal",
    "LeftLittleIntermediate",
    "LeftLittleDistal",
    "RightThumbProximal",
    "RightThumbIntermediate",
    "RightThumbDistal",
    "RightIndexProximal",
    "RightIndexIntermediate",
    "RightIndexDistal",
    "RightMiddleProximal",
    "RightMiddleIntermediate",
    "RightMiddleDistal",
    "RightRingProximal",
    "RightRingIntermediate",
    "RightRingDistal",
    "RightLittleProximal",
    "RightLittleIntermediate",
    "RightLittleDistal",
];

/// The Unity `HumanBodyBones` name of `bone` (e.g. `LeftThumbProximal` for
/// VRM 1.0 `leftThumbMetacarpal`).
pub fn unity_name(bone: HumanBone) -> &'static str {
    UNITY_BONE_NAMES[bone.index()]
}

/// The bone Unity calls `name` (exact, case-sensitive as Unity's enum), if
/// it is a humanoid bone. `LastBone` and non-humanoid names give `None`.
pub fn from_unity_name(name: &str) -> Option<HumanBone> {
    UNITY_BONE_NAMES
        .iter()
        .position(|n| *n == name)
        .and_then(HumanBone::from_index)
}

/// A Unity (left-handed) position to right-handed: `(x, y, z) → (−x, y, z)`.
/// Involution.
pub fn position_from_unity(p: Vec3) -> Vec3 {
    Vec3::new(-p.x, p.y, p.z)
}

/// A right-handed position to Unity: the same mirror as [`position_from_unity`].
pub fn position_to_unity(p: Vec3) -> Vec3 {
    position_from_unity(p)
}

/// A Unity rotation to right-handed: `(x, y, z, w) → (x, −y, −z, w)`
/// (`M·R·M` with `M = diag(−1, 1, 1)`; see the module docs). Involution, and
/// a homomorphism: `rotation_from_unity(a * b) = rotation_from_unity(a) * rotation_from_unity(b)`.
pub fn rotation_from_unity(q: Quat) -> Quat {
    Quat::from_xyzw(q.x, -q.y, -q.z, q.w)
}

/// A right-handed rotation to Unity: the same map as [`rotation_from_unity`].
pub fn rotation_to_unity(q: Quat) -> Quat {
    rotation_from_unity(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    fn same_rotation(a: Quat, b: Quat) -> bool {
        a.dot(b).abs() > 1.0 - 1e-6
    }

    #[test]
    fn names_are_vrm_names_capitalised_except_the_thumb() {
        for b in HumanBone::ALL {
            let u = unity_name(b);
            assert_eq!(from_unity_name(u), Some(b));
            let vrm = b.name();
            let capital = format!("{}{}", vrm[..1].to_uppercase(), &vrm[1..]);
            if b.finger()
                .is_some_and(|(_, d, _)| d == crate::skeleton::Digit::Thumb)
            {
                // Unity Proximal/Intermediate/Distal = VRM 1.0 Metacarpal/Proximal/Distal.
                let seg = b.finger().unwrap().2;
                let expect = ["Proximal", "Intermediate", "Distal"][seg];
                assert!(u.ends_with(&format!("Thumb{expect}")), "{b} → {u}");
            } else {
                assert_eq!(u, capital);
            }
        }
        assert_eq!(from_unity_name("LastBone"), None);
        assert_eq!(from_unity_name("hips"), None);
    }

    #[test]
    fn unity_yaw_right_is_a_right_turn_here() {
        // Unity Quaternion.Euler(0, 90, 0) = (0, sin45°, 0, cos45°) turns a
        // character's forward +Z to Unity +X, which is its right. Here its
        // right is −X; a right turn of a character facing +Z is −90° about +Y.
        let q_unity = Quat::from_rotation_y(FRAC_PI_2);
        assert!(q_unity.mul_vec3(Vec3::Z).abs_diff_eq(Vec3::X, 1e-6));
        let q = rotation_from_unity(q_unity);
        assert!(same_rotation(q, Quat::from_rotation_y(-FRAC_PI_2)));
        assert!(q.mul_vec3(Vec3::Z).abs_diff_eq(Vec3::NEG_X, 1e-6));
    }

    #[test]
    fn unity_arm_down_is_arm_down_here() {
        // The left arm points along Unity −X in a T-pose. +90° about Unity Z
        // takes (−1, 0, 0) to (0, −1, 0): arm down. Here the left arm points
        // +X and lowering it is −90° about +Z.
        let q_unity = Quat::from_rotation_z(FRAC_PI_2);
        assert!(q_unity.mul_vec3(Vec3::NEG_X).abs_diff_eq(Vec3::NEG_Y, 1e-6));
        let q = rotation_from_unity(q_unity);
        assert!(same_rotation(q, Quat::from_rotation_z(-FRAC_PI_2)));
        assert!(q.mul_vec3(Vec3::X).abs_diff_eq(Vec3::NEG_Y, 1e-6));
    }

    #[test]
    fn conversion_is_the_mirror_conjugation_for_any_rotation() {
        // For arbitrary q and v: M(q_u · v_u) = conv(q_u) · (M v_u).
        let mut rng = crate::geometry::test_rng::Rng(7);
        for _ in 0..200 {
            let q = rng.quat();
            let v = rng.unit();
            let lhs = position_from_unity(q.mul_vec3(v));
            let rhs = rotation_from_unity(q).mul_vec3(position_from_unity(v));
            assert!(lhs.abs_diff_eq(rhs, 1e-5), "{q:?} {v:?}");
            let q2 = rng.quat();
            assert!(same_rotation(
                rotation_from_unity(q * q2),
                rotation_from_unity(q) * rotation_from_unity(q2)
            ));
            assert_eq!(rotation_to_unity(rotation_from_unity(q)), q);
        }
    }
}

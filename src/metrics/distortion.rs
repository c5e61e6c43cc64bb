//! Pose distortion: how far the retargeted local rotations are from the
//! source's.
//!
//! For two sets of local joint rotations (canonical local frames, so the
//! same rotation means the same anatomical pose on both rigs) the deviation
//! of joint `j` is the angle of `a_j⁻¹ b_j`, `2·acos(|a_j · b_j|)` — the
//! absolute value makes q and −q equal — in degrees, in [0, 180]. The
//! distortion is the mean over joints (and, for flattened frame-major
//! slices, over frames).
//!
//! Between two [`CanonicalPose`]s of rigs with different bone sets
//! ([`canonical_distortion_deg`]) a bone's rotation is taken relative to
//! its nearest humanoid ancestor that *both* rigs have: a rig without
//! `upperChest` carries the source's chest-to-neck turn in its neck, which
//! is the same joint angle, not a distortion (see `docs/restid.md`).

use glam::Quat;

use crate::error::{Error, Result};
use crate::skeleton::rest::CanonicalPose;
use crate::skeleton::{HumanBone, HUMAN_BONE_COUNT};

/// Angle between two rotations, degrees in [0, 180], sign-invariant.
/// Inputs are normalised first; a zero or non-finite quaternion gives NaN
/// (callers validate).
pub fn rotation_angle_deg(a: Quat, b: Quat) -> f32 {
    // 2·atan2(|v|, |w|) of the relative rotation: accurate near 0° (acos of
    // a dot product near 1 loses half the digits).
    let r = (a.normalize().conjugate() * b.normalize()).as_dquat();
    let v = glam::DVec3::new(r.x, r.y, r.z).length();
    (2.0 * v.atan2(r.w.abs())).to_degrees() as f32
}

/// Mean joint-angle deviation, degrees (see the module docs), between
/// `a_ls` and `b_ls` (same length, matching joints; frame-major when they
/// hold several frames).
///
/// # Errors
/// When the lengths differ or are 0, or a quaternion is not finite and
/// non-zero (the message gives its index).
pub fn pose_distortion_deg(a_ls: &[Quat], b_ls: &[Quat]) -> Result<f32> {
    if a_ls.len() != b_ls.len() || a_ls.is_empty() {
        return Err(Error::invalid(
            "pose distortion",
            format!(
                "rotation counts differ or are empty: {} vs {}",
                a_ls.len(),
                b_ls.len()
            ),
        ));
    }
    let mut sum = 0.0f64;
    for (i, (a, b)) in a_ls.iter().zip(b_ls).enumerate() {
        let ok = |q: &Quat| q.is_finite() && q.length_squared() > 1e-12;
        if !ok(a) || !ok(b) {
            return Err(Error::invalid(
                format!("pose distortion, rotation {i}"),
                "not a finite non-zero quaternion",
            ));
        }
        sum += rotation_angle_deg(*a, *b) as f64;
    }
    Ok((sum / a_ls.len() as f64) as f32)
}

/// Normalised world rotations `N_b` of `c` (the product of the locals down
/// the humanoid tree; an absent bone's local is the identity).
fn normalised_world(c: &CanonicalPose) -> [Quat; HUMAN_BONE_COUNT] {
    let mut n = [Quat::IDENTITY; HUMAN_BONE_COUNT];
    for b in HumanBone::ALL {
        let p = b.parent().map_or(Quat::IDENTITY, |p| n[p.index()]);
        n[b.index()] = if c.present[b.index()] {
            (p * c.local[b.index()]).normalize()
        } else {
            p
        };
    }
    n
}

/// The rotation of every bone both `a` and `b` have, relative to its
/// nearest humanoid ancestor both have, as `(a, b)` pairs (bone order of
/// [`HumanBone::ALL`], restricted to `bones`).
fn common_pairs(a: &CanonicalPose, b: &CanonicalPose, bones: &[HumanBone]) -> Vec<(Quat, Quat)> {
    let both = |x: HumanBone| a.present[x.index()] && b.present[x.index()];
    let (na, nb) = (normalised_world(a), normalised_world(b));
    bones
        .iter()
        .filter(|&&x| both(x))
        .map(|&x| {
            let mut p = x.parent();
            while let Some(q) = p {
                if both(q) {
                    break;
                }
                p = q.parent();
            }
            let rel = |n: &[Quat; HUMAN_BONE_COUNT]| {
                p.map_or(Quat::IDENTITY, |q| n[q.index()]).inverse() * n[x.index()]
            };
            (rel(&na), rel(&nb))
        })
        .collect()
}

/// Mean joint-angle deviation, degrees, between two canonical poses of
/// possibly different rigs over the bones both have, each relative to its
/// nearest ancestor both have (see the module docs).
///
/// Identity: `direct` onto any rig gives 0 against its input (the transfer
/// composes the source's bones the target lacks into the next bone down).
///
/// # Errors
/// When the two share no bone, a table is not one entry per human bone, or
/// a rotation is not finite and non-zero.
pub fn canonical_pose_distortion_deg(a: &CanonicalPose, b: &CanonicalPose) -> Result<f32> {
    canonical_distortion_bones_deg(a, b, &HumanBone::ALL)
}

/// [`canonical_pose_distortion_deg`] restricted to `bones` (a joint group).
///
/// # Errors
/// As [`canonical_pose_distortion_deg`]; also when none of `bones` is in both.
pub fn canonical_distortion_bones_deg(
    a: &CanonicalPose,
    b: &CanonicalPose,
    bones: &[HumanBone],
) -> Result<f32> {
    for c in [a, b] {
        if c.local.len() != HUMAN_BONE_COUNT || c.present.len() != HUMAN_BONE_COUNT {
            return Err(Error::invalid(
                "pose distortion",
                format!(
                    "canonical pose has {} rotations, expected {HUMAN_BONE_COUNT}",
                    c.local.len()
                ),
            ));
        }
    }
    let (qa, qb): (Vec<Quat>, Vec<Quat>) = common_pairs(a, b, bones).into_iter().unzip();
    pose_distortion_deg(&qa, &qb)
}

/// [`canonical_pose_distortion_deg`] over matching frames of two takes:
/// the mean over every (frame, common bone) pair, degrees.
///
/// # Errors
/// When the frame counts differ or are 0, or as [`canonical_pose_distortion_deg`].
pub fn canonical_distortion_deg(a: &[CanonicalPose], b: &[CanonicalPose]) -> Result<f32> {
    if a.len() != b.len() || a.is_empty() {
        return Err(Error::invalid(
            "pose distortion",
            format!(
                "frame counts differ or are empty: {} vs {}",
                a.len(),
                b.len()
            ),
        ));
    }
    let (mut qa, mut qb) = (Vec::new(), Vec::new());
    for (x, y) in a.iter().zip(b) {
        for c in [x, y] {
            if c.local.len() != HUMAN_BONE_COUNT || c.present.len() != HUMAN_BONE_COUNT {
                return Err(Error::invalid(
                    "pose distortion",
                    "canonical pose is not one rotation per human bone",
                ));
            }
        }
        for (p, q) in common_pairs(x, y, &HumanBone::ALL) {
            qa.push(p);
            qb.push(q);
        }
    }
    pose_distortion_deg(&qa, &qb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn ten_degrees_is_ten() {
        // b = a · R(10° about any axis): the relative rotation is 10°.
        let a = [
            Quat::from_rotation_y(0.7),
            Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 2.0),
        ];
        let r = Quat::from_axis_angle(Vec3::new(0.0, 0.6, 0.8), 10f32.to_radians());
        let b = [a[0] * r, -(a[1] * r)];
        let d = pose_distortion_deg(&a, &b).unwrap();
        assert!((d - 10.0).abs() < 1e-2, "{d}");
        // q vs −q: zero.
        assert!(pose_distortion_deg(&a, &[-a[0], -a[1]]).unwrap() < 1e-3);
        // Mean: one joint 10°, one 0° → 5°.
        assert!((pose_distortion_deg(&a, &[a[0] * r, a[1]]).unwrap() - 5.0).abs() < 1e-2);
        // A half turn is 180°.
        assert!(
            (rotation_angle_deg(Quat::IDENTITY, Quat::from_rotation_x(std::f32::consts::PI))
                - 180.0)
                .abs()
                < 1e-3
        );
        assert!(pose_distortion_deg(&a, &b[..1]).is_err());
        assert!(
            pose_distortion_deg(&[Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)], &[Quat::IDENTITY]).is_err()
        );
        assert!(rotation_angle_deg(a[1], -a[1]) < 1e-3);
    }
}

//! Pose distortion: how far the retargeted local rotations are from the
//! source's.
//!
//! For two sets of local joint rotations (canonical local frames, so the
//! same rotation means the same anatomical pose on both rigs) the deviation
//! of joint `j` is the angle of `a_j⁻¹ b_j`, `2·acos(|a_j · b_j|)` — the
//! absolute value makes q and −q equal — in degrees, in [0, 180]. The
//! distortion is the mean over joints (and, for flattened frame-major
//! slices, over frames).

use glam::Quat;

use crate::error::{Error, Result};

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

//! Small rotation helpers: the shortest rotation between two directions
//! (robust for antiparallel and zero vectors), the rotation aligning one
//! orthonormal pair to another, and swing–twist decomposition.

use glam::{Mat3, Quat, Vec3};

/// Squared length under which a vector is treated as zero (no direction).
const TINY_SQ: f32 = 1e-20;

/// The shortest-arc unit rotation taking the direction of `from` to the
/// direction of `to` (the inputs need not be unit length).
///
/// Identity: `rotation_between(a, b) * a.normalize() ≈ b.normalize()`.
/// Antiparallel inputs give a half turn about an axis perpendicular to
/// `from` (any such axis is equally short; the one chosen is
/// `from.any_orthonormal_vector()`); a zero-length input gives the identity.
/// Never returns NaN for finite inputs.
pub fn rotation_between(from: Vec3, to: Vec3) -> Quat {
    let (Some(a), Some(b)) = (try_unit(from), try_unit(to)) else {
        return Quat::IDENTITY;
    };
    let d = a.dot(b);
    if d < -1.0 + 1e-6 {
        // Half turn: q = (axis, 0) for any axis ⟂ a.
        let axis = a.any_orthonormal_vector();
        return Quat::from_xyzw(axis.x, axis.y, axis.z, 0.0);
    }
    // q = (a × b, 1 + a·b) normalised is the half-angle rotation
    // (|a × b| = sin θ, 1 + cos θ = 2cos²(θ/2)).
    let c = a.cross(b);
    Quat::from_xyzw(c.x, c.y, c.z, 1.0 + d).normalize()
}

/// The rotation taking the orthonormal pair (`from_x`, `from_y`) onto
/// (`to_x`, `to_y`): `r * from_x = to_x`, `r * from_y = to_y`.
///
/// Precondition: each pair is orthonormal (checked by `debug_assert!`).
/// The third axes are completed with `x × y`, so the result is a proper
/// rotation.
pub fn rotation_from_frames(from_x: Vec3, from_y: Vec3, to_x: Vec3, to_y: Vec3) -> Quat {
    debug_assert!(
        from_x.dot(from_y).abs() < 1e-3 && to_x.dot(to_y).abs() < 1e-3,
        "pairs must be orthogonal"
    );
    let from = Mat3::from_cols(from_x, from_y, from_x.cross(from_y));
    let to = Mat3::from_cols(to_x, to_y, to_x.cross(to_y));
    // For an orthonormal matrix the inverse is the transpose.
    Quat::from_mat3(&(to * from.transpose())).normalize()
}

/// Splits `q` into `(swing, twist)` with `q = swing * twist`, where `twist`
/// is a rotation about `twist_axis` (unit, in the frame `q` acts on) and
/// `swing` is a rotation about an axis perpendicular to `twist_axis`.
///
/// Identity: `swing * twist ≈ q` (up to sign). When `q` is a half turn
/// about an axis perpendicular to `twist_axis` the twist is undefined and
/// the identity is returned as twist. A zero `twist_axis` gives
/// `(q, IDENTITY)`.
pub fn swing_twist(q: Quat, twist_axis: Vec3) -> (Quat, Quat) {
    let Some(axis) = try_unit(twist_axis) else {
        return (q, Quat::IDENTITY);
    };
    let v = Vec3::new(q.x, q.y, q.z);
    let p = axis * v.dot(axis);
    let t = Quat::from_xyzw(p.x, p.y, p.z, q.w);
    let l2 = t.length_squared();
    let twist = if l2 > 1e-12 {
        t / l2.sqrt()
    } else {
        Quat::IDENTITY
    };
    let swing = (q * twist.conjugate()).normalize();
    (swing, twist)
}

/// The unit vector along `v`, or `None` when `v` is (almost) zero or not
/// finite.
pub fn try_unit(v: Vec3) -> Option<Vec3> {
    let l2 = v.length_squared();
    (l2 > TINY_SQ && l2.is_finite()).then(|| v / l2.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;
    use std::f32::consts::{FRAC_PI_2, PI};

    #[test]
    fn between_closed_form() {
        // X to Y is +90° about Z (right-handed).
        let q = rotation_between(Vec3::X * 3.0, Vec3::Y * 0.5);
        assert!(q.abs_diff_eq(Quat::from_rotation_z(FRAC_PI_2), 1e-6));
        // Same direction: identity.
        assert!(rotation_between(Vec3::Z, Vec3::Z * 2.0).abs_diff_eq(Quat::IDENTITY, 1e-7));
    }

    #[test]
    fn between_antiparallel_and_zero() {
        // Opposite directions: a half turn taking a to -a, finite.
        for a in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(1.0, -2.0, 0.5)] {
            let q = rotation_between(a, -a);
            assert!(q.is_finite());
            assert!((q * a.normalize()).abs_diff_eq(-a.normalize(), 1e-5), "{a}");
        }
        assert_eq!(rotation_between(Vec3::ZERO, Vec3::X), Quat::IDENTITY);
        assert_eq!(rotation_between(Vec3::X, Vec3::ZERO), Quat::IDENTITY);
    }

    #[test]
    fn between_random() {
        let mut r = Rng(1);
        for _ in 0..1000 {
            let (a, b) = (r.vec3(2.0), r.vec3(2.0));
            let q = rotation_between(a, b);
            assert!((q * a.normalize()).abs_diff_eq(b.normalize(), 1e-4));
            // Shortest arc: the rotation angle equals the angle between them.
            assert!((q.angle_between(Quat::IDENTITY) - a.angle_between(b)).abs() < 1e-3);
        }
    }

    #[test]
    fn frames_map_pairs() {
        let mut r = Rng(2);
        for _ in 0..200 {
            let q = r.quat();
            let (x, y) = (Vec3::X, Vec3::Y);
            let got = rotation_from_frames(x, y, q * x, q * y);
            // The rotation mapping X, Y onto q·X, q·Y is q itself.
            assert!(got.dot(q).abs() > 1.0 - 1e-5);
        }
    }

    #[test]
    fn swing_twist_closed_form() {
        // q = Rx(0.7) * Ry(0.4): twist about Y is Ry(0.4), swing Rx(0.7).
        let q = Quat::from_rotation_x(0.7) * Quat::from_rotation_y(0.4);
        let (s, t) = swing_twist(q, Vec3::Y);
        assert!(t.dot(Quat::from_rotation_y(0.4)).abs() > 1.0 - 1e-6);
        assert!(s.dot(Quat::from_rotation_x(0.7)).abs() > 1.0 - 1e-6);
        // A half turn about X has no defined twist about Y: identity twist.
        let (s, t) = swing_twist(Quat::from_rotation_x(PI), Vec3::Y);
        assert!(t.abs_diff_eq(Quat::IDENTITY, 1e-6) && s.is_finite());
    }

    #[test]
    fn swing_twist_random_recomposes() {
        let mut r = Rng(3);
        for _ in 0..500 {
            let (q, axis) = (r.quat(), r.unit());
            let (s, t) = swing_twist(q, axis);
            assert!((s * t).dot(q).abs() > 1.0 - 1e-5);
            // Twist axis is `axis`; swing axis is perpendicular to it.
            let tv = Vec3::new(t.x, t.y, t.z);
            assert!(tv.cross(axis).length() < 1e-4);
            assert!(Vec3::new(s.x, s.y, s.z).dot(axis).abs() < 1e-4);
        }
    }
}

//! Rigid transform of a few points (the effector's "rigid body composed of
//! the three reprojected target points", §3.3.2.2): Horn's closed-form
//! quaternion method (J. Opt. Soc. Am. A 4(4), 1987).
//!
//! Given model points `q_k` (in a joint's frame) and observed points `a_k`
//! (world), the rotation `R` and translation `t` minimising
//! `Σ w_k |R q_k + t − a_k|²` are: `t = ā − R q̄` with weighted centroids,
//! and `R` the unit quaternion eigenvector of the largest eigenvalue of
//! Horn's symmetric 4×4 matrix `N(S)`, `S = Σ w_k (q_k − q̄)(a_k − ā)ᵀ`.

use glam::{Quat, Vec3};

use crate::geometry::quat_average::largest_eigenvector;

/// Result of [`fit_rigid`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidFit {
    /// `world_from_model` rotation.
    pub rotation: Quat,
    /// `world_from_model` translation, metres: where the model origin goes.
    pub translation: Vec3,
    /// Root-mean-square residual `√(Σ w |R q + t − a|² / Σ w)`, metres.
    pub rms_m: f32,
    /// False when the points do not fix a rotation (fewer than 3 points or
    /// collinear within 1e-6 m²); then `rotation` is the eigen solver's
    /// best guess and callers should keep their own orientation.
    pub well_posed: bool,
}

/// Fits `world_from_model` to the pairs `(model[k], observed[k])` with
/// weights `weights[k] ≥ 0` (non-positive entries are ignored).
/// Allocation-free.
///
/// Identity: for `observed[k] = R·model[k] + t` (any rotation `R`, three or
/// more non-collinear points) the fit returns `R` (up to sign) and `t` to
/// f32 rounding, with `rms_m ≈ 0`.
///
/// # Panics
/// If the three slices differ in length.
pub fn fit_rigid(model: &[Vec3], observed: &[Vec3], weights: &[f32]) -> RigidFit {
    assert!(
        model.len() == observed.len() && model.len() == weights.len(),
        "one weight per point pair"
    );
    let (mut wsum, mut qc, mut ac, mut count) = (0.0f32, Vec3::ZERO, Vec3::ZERO, 0usize);
    for k in 0..model.len() {
        let w = weights[k];
        if w > 0.0 && w.is_finite() {
            wsum += w;
            qc += model[k] * w;
            ac += observed[k] * w;
            count += 1;
        }
    }
    if wsum <= 0.0 {
        return RigidFit {
            rotation: Quat::IDENTITY,
            translation: Vec3::ZERO,
            rms_m: 0.0,
            well_posed: false,
        };
    }
    qc /= wsum;
    ac /= wsum;
    // S[r][c] = Σ w q_r a_c (centred), in f64 for the eigen solve.
    let mut s = [[0.0f64; 3]; 3];
    let mut spread = [[0.0f64; 3]; 3];
    for k in 0..model.len() {
        let w = weights[k];
        if !(w > 0.0 && w.is_finite()) {
            continue;
        }
        let q = (model[k] - qc).to_array();
        let a = (observed[k] - ac).to_array();
        for r in 0..3 {
            for c in 0..3 {
                s[r][c] += (w * q[r] * a[c]) as f64;
                spread[r][c] += (w * q[r] * q[c]) as f64;
            }
        }
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    // Horn's N in (x, y, z, w) order (the eigen solver's quaternion layout).
    let n = [
        [sxx - syy - szz, sxy + syx, szx + sxz, syz - szy],
        [sxy + syx, -sxx + syy - szz, syz + szy, szx - sxz],
        [szx + sxz, syz + szy, -sxx - syy + szz, sxy - syx],
        [syz - szy, szx - sxz, sxy - syx, sxx + syy + szz],
    ];
    // Shift by the Frobenius norm so every eigenvalue is ≥ 0 (the solver
    // then picks the algebraically largest one).
    let norm = n.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    let mut shifted = n;
    for (i, row) in shifted.iter_mut().enumerate() {
        row[i] += norm;
    }
    let v = largest_eigenvector(shifted);
    let rotation = Quat::from_xyzw(v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32).normalize();
    let translation = ac - rotation * qc;
    let mut err = 0.0f32;
    for k in 0..model.len() {
        let w = weights[k];
        if w > 0.0 && w.is_finite() {
            err += w * (rotation * model[k] + translation - observed[k]).length_squared();
        }
    }
    // Rank of the model spread: the second-largest principal variance must be > 0.
    let tr = spread[0][0] + spread[1][1] + spread[2][2];
    let minor = spread[0][0] * spread[1][1] - spread[0][1] * spread[1][0]
        + spread[1][1] * spread[2][2]
        - spread[1][2] * spread[2][1]
        + spread[0][0] * spread[2][2]
        - spread[0][2] * spread[2][0];
    let well_posed = count >= 3 && minor > 1e-12 * tr.max(1e-12) && minor > 1e-12;
    RigidFit {
        rotation,
        translation,
        rms_m: (err / wsum).sqrt(),
        well_posed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts() -> [Vec3; 4] {
        [
            Vec3::new(0.0, -0.02, 0.01),
            Vec3::new(0.09, -0.02, 0.03),
            Vec3::new(0.08, -0.02, -0.04),
            Vec3::new(0.05, 0.02, 0.0),
        ]
    }

    #[test]
    fn recovers_a_known_rigid_motion() {
        // Observed = R q + t exactly, so the least-squares optimum is (R, t) with zero residual.
        let r = Quat::from_euler(glam::EulerRot::YXZ, 1.1, -0.4, 2.3);
        let t = Vec3::new(0.3, 1.2, -0.5);
        let q = pts();
        let a = q.map(|p| r * p + t);
        let fit = fit_rigid(&q, &a, &[1.0; 4]);
        assert!(fit.well_posed);
        assert!(
            fit.rotation.dot(r).abs() > 1.0 - 1e-6,
            "{:?} vs {:?}",
            fit.rotation,
            r
        );
        assert!(fit.translation.distance(t) < 1e-5);
        assert!(fit.rms_m < 1e-5);
    }

    #[test]
    fn three_points_suffice_and_two_are_ill_posed() {
        let r = Quat::from_rotation_z(0.7);
        let q = pts();
        let a = q.map(|p| r * p);
        let fit = fit_rigid(&q[..3], &a[..3], &[1.0; 3]);
        assert!(fit.well_posed && fit.rotation.dot(r).abs() > 1.0 - 1e-6);
        // Two points leave the rotation about their line free.
        let fit2 = fit_rigid(&q[..2], &a[..2], &[1.0; 2]);
        assert!(!fit2.well_posed);
        // Zero weights: nothing to fit.
        assert!(!fit_rigid(&q, &a, &[0.0; 4]).well_posed);
    }

    #[test]
    fn noisy_points_give_the_translation_of_the_centroids() {
        // With R = I the optimum translation is ā − q̄ (mean of the offsets).
        let q = pts();
        let off = [
            Vec3::new(0.001, 0.0, 0.0),
            Vec3::new(-0.001, 0.0, 0.0),
            Vec3::new(0.0, 0.001, 0.0),
            Vec3::new(0.0, -0.001, 0.0),
        ];
        let a: Vec<Vec3> = q
            .iter()
            .zip(off)
            .map(|(p, o)| *p + Vec3::new(1.0, 0.0, 0.0) + o)
            .collect();
        let fit = fit_rigid(&q, &a, &[1.0; 4]);
        assert!(fit.translation.distance(Vec3::new(1.0, 0.0, 0.0)) < 2e-3);
        assert!(fit.rms_m > 0.0 && fit.rms_m < 2e-3);
    }
}

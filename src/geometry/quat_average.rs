//! Weighted quaternion average after Markley, Cheng, Crassidis & Oshman,
//! "Averaging Quaternions", J. Guidance, Control and Dynamics 30(4), 2007.
//!
//! The average of unit quaternions `q_i` with weights `w_i ≥ 0` is the unit
//! `q` maximising `Σ w_i (q · q_i)²`, i.e. the eigenvector of the symmetric
//! 4×4 matrix `M = Σ w_i q_i q_iᵀ` with the largest eigenvalue. The cost is
//! invariant under `q_i → −q_i`, so the average does not depend on the sign
//! of the inputs (unlike a normalised sum). The result's own sign is
//! chosen so that it has a non-negative dot product with the input of
//! largest weight.
//!
//! The general case uses a cyclic Jacobi eigen solver on a fixed 4×4 `f64`
//! matrix (allocation-free, unconditionally convergent for symmetric
//! matrices); two quaternions use the closed form of [`average_two`].

use glam::Quat;

/// Accumulates `M = Σ w_i q_i q_iᵀ` without allocating; read the average
/// with [`QuatAccumulator::average`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuatAccumulator {
    /// Upper triangle used; the matrix is kept full for simplicity.
    m: [[f64; 4]; 4],
    /// The input of largest weight so far (sign reference) and its weight.
    reference: Option<(Quat, f32)>,
}

impl QuatAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `q` (unit, any sign) with weight `w`. Non-positive or non-finite
    /// weights and non-finite quaternions are ignored.
    pub fn add(&mut self, q: Quat, w: f32) {
        if !(w > 0.0 && w.is_finite() && q.is_finite()) {
            return;
        }
        let v = [q.x as f64, q.y as f64, q.z as f64, q.w as f64];
        for (r, row) in self.m.iter_mut().enumerate() {
            for (c, e) in row.iter_mut().enumerate() {
                *e += w as f64 * v[r] * v[c];
            }
        }
        if self.reference.is_none_or(|(_, rw)| w > rw) {
            self.reference = Some((q, w));
        }
    }

    /// The weighted average (unit), or `None` when nothing with a positive
    /// weight was added.
    ///
    /// Accuracy: the Jacobi solver runs until the off-diagonal mass is below
    /// 1e-24 of the matrix norm (at most 12 sweeps), giving the eigenvector to
    /// about f32 precision.
    pub fn average(&self) -> Option<Quat> {
        let (reference, _) = self.reference?;
        let v = largest_eigenvector(self.m);
        let q = Quat::from_xyzw(v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32).normalize();
        Some(if q.dot(reference) < 0.0 { -q } else { q })
    }
}

/// Weighted average of `quats` with `weights` (see the module docs); the
/// identity when no weight is positive.
///
/// Two inputs take the closed form of [`average_two`]; more use the Jacobi
/// eigen solver.
///
/// # Panics
/// If `quats.len() != weights.len()`.
pub fn weighted_average(quats: &[Quat], weights: &[f32]) -> Quat {
    assert_eq!(quats.len(), weights.len(), "one weight per quaternion");
    if quats.len() == 2 {
        return average_two(quats[0], weights[0], quats[1], weights[1]);
    }
    let mut acc = QuatAccumulator::new();
    for (&q, &w) in quats.iter().zip(weights) {
        acc.add(q, w);
    }
    acc.average().unwrap_or(Quat::IDENTITY)
}

/// Closed-form Markley average of two unit quaternions with weights `w1`,
/// `w2 ≥ 0` (negative weights count as 0; both zero gives `q1`).
///
/// Derivation: the top eigenvector of `M = w1 q1 q1ᵀ + w2 q2 q2ᵀ` lies in
/// span{q1, q2}. Writing it `a q1 + b q2` and `c = q1·q2`, `M x = λ x` gives
/// `w1 (a + b c) = λ a`, `w2 (a c + b) = λ b`, so
/// `λ = (w1 + w2 + z) / 2` with `z = √((w1 − w2)² + 4 w1 w2 c²)` and
/// `(a, b) ∝ (2 w1 c, w2 − w1 + z) ∝ (w1 − w2 + z, 2 w2 c)` (the two forms are
/// equal because `(z + w1 − w2)(z − w1 + w2) = 4 w1 w2 c²`; the one with the
/// larger norm is used, which stays well defined when a weight or `c` is 0).
/// This is Markley's eq. (19) up to normalisation.
///
/// Relation to slerp: the result lies on the great arc from `q1` to `±q2`
/// (the sign making `c ≥ 0`), at angle `φ` from `q1` where, with `θ` the
/// arc angle, `tan 2φ = w2 sin 2θ / (w1 + w2 cos 2θ)` (maximise
/// `w1 cos²φ + w2 cos²(θ−φ)`). So it equals `slerp(q1, ±q2, t)` with
/// `t = φ/θ`, which is `w2/(w1+w2)` only for equal weights or to first order
/// in `θ`; for unequal weights and large angles the average leans further
/// towards the heavier input than the weight-proportional slerp.
pub fn average_two(q1: Quat, w1: f32, q2: Quat, w2: f32) -> Quat {
    let (w1, w2) = (w1.max(0.0) as f64, w2.max(0.0) as f64);
    if w1 + w2 <= 0.0 {
        return q1;
    }
    let c = q1.dot(q2) as f64;
    let z = ((w1 - w2) * (w1 - w2) + 4.0 * w1 * w2 * c * c).sqrt();
    let norm2 = |a: f64, b: f64| a * a + b * b + 2.0 * a * b * c;
    let (a1, b1) = (2.0 * w1 * c, w2 - w1 + z);
    let (a2, b2) = (w1 - w2 + z, 2.0 * w2 * c);
    let (n1, n2) = (norm2(a1, b1), norm2(a2, b2));
    let (a, b, n) = if n1 >= n2 { (a1, b1, n1) } else { (a2, b2, n2) };
    let reference = if w1 >= w2 { q1 } else { q2 };
    if n <= 1e-24 {
        // Equal weights and orthogonal inputs (rotations a half turn
        // apart): every unit vector of the span is optimal; return the
        // reference input.
        return reference;
    }
    let s = 1.0 / n.sqrt();
    let (a, b) = ((a * s) as f32, (b * s) as f32);
    let q = (q1 * a + q2 * b).normalize();
    if q.dot(reference) < 0.0 {
        -q
    } else {
        q
    }
}

/// Eigenvector of the largest eigenvalue of the symmetric `m` by cyclic
/// Jacobi rotations. Returns a unit vector; for the zero matrix, e₃ (w).
// Index loops mirror the Jacobi textbook formulas (rows and columns p, q).
#[allow(clippy::needless_range_loop)]
pub(crate) fn largest_eigenvector(mut a: [[f64; 4]; 4]) -> [f64; 4] {
    let mut v = [[0.0f64; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let norm2: f64 = a.iter().flatten().map(|x| x * x).sum();
    if norm2 == 0.0 {
        return [0.0, 0.0, 0.0, 1.0];
    }
    for _sweep in 0..12 {
        let off: f64 = (0..4)
            .flat_map(|p| ((p + 1)..4).map(move |q| (p, q)))
            .map(|(p, q)| a[p][q] * a[p][q])
            .sum();
        if off <= 1e-24 * norm2 {
            break;
        }
        for p in 0..3 {
            for q in (p + 1)..4 {
                let apq = a[p][q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                // Rotation angle zeroing a[p][q] (Golub & Van Loan 8.4).
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A ← Jᵀ A J on rows/cols p, q.
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let mut best = 0;
    for i in 1..4 {
        if a[i][i] > a[best][best] {
            best = i;
        }
    }
    let mut out = [v[0][best], v[1][best], v[2][best], v[3][best]];
    let n = out.iter().map(|x| x * x).sum::<f64>().sqrt();
    for x in &mut out {
        *x /= n;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;
    use glam::Vec3;
    use std::f32::consts::FRAC_PI_2;

    /// q and −q are the same rotation.
    fn same_rotation(a: Quat, b: Quat, tol: f32) -> bool {
        a.dot(b).abs() > 1.0 - tol
    }

    /// Cost Markley maximises.
    fn cost(q: Quat, qs: &[Quat], ws: &[f32]) -> f32 {
        qs.iter()
            .zip(ws)
            .map(|(qi, w)| w * q.dot(*qi).powi(2))
            .sum()
    }

    /// The general (Jacobi) path, forced even for two inputs.
    fn jacobi(qs: &[Quat], ws: &[f32]) -> Quat {
        let mut acc = QuatAccumulator::new();
        qs.iter().zip(ws).for_each(|(q, w)| acc.add(*q, *w));
        acc.average().unwrap()
    }

    #[test]
    fn equal_weights_same_axis_is_half_angle() {
        // Rz(0) and Rz(90°) with equal weight: by symmetry the optimum is
        // midway on the arc, Rz(45°) (both closed form and Jacobi).
        let (a, b) = (Quat::IDENTITY, Quat::from_rotation_z(FRAC_PI_2));
        let want = Quat::from_rotation_z(FRAC_PI_2 / 2.0);
        assert!(same_rotation(average_two(a, 1.0, b, 1.0), want, 1e-6));
        assert!(same_rotation(jacobi(&[a, b], &[1.0, 1.0]), want, 1e-6));
        // Three-quarters of a turn apart about Y, equal weight: Ry(0.6)/Ry(2.2) → Ry(1.4).
        let got = weighted_average(
            &[Quat::from_rotation_y(0.6), Quat::from_rotation_y(2.2)],
            &[2.0, 2.0],
        );
        assert!(same_rotation(got, Quat::from_rotation_y(1.4), 1e-6));
    }

    #[test]
    fn weights_zero_and_one_give_inputs() {
        // With one weight zero M = w q qᵀ, whose top eigenvector is q itself.
        let mut r = Rng(10);
        for _ in 0..100 {
            let (a, b) = (r.quat(), r.quat());
            assert!(same_rotation(average_two(a, 1.0, b, 0.0), a, 1e-6));
            assert!(same_rotation(average_two(a, 0.0, b, 1.0), b, 1e-6));
            assert!(same_rotation(jacobi(&[a, b], &[1.0, 0.0]), a, 1e-6));
            assert!(same_rotation(
                weighted_average(&[a, b, r.quat()], &[0.0, 1.0, 0.0]),
                b,
                1e-6
            ));
        }
    }

    #[test]
    fn antipodal_signs_do_not_matter() {
        // The cost uses (q·q_i)², invariant under q_i → −q_i.
        let mut r = Rng(11);
        for _ in 0..100 {
            let qs = [r.quat(), r.quat(), r.quat()];
            let ws = [r.f32() + 0.1, r.f32() + 0.1, r.f32() + 0.1];
            let flipped = [-qs[0], qs[1], -qs[2]];
            assert!(same_rotation(
                weighted_average(&qs, &ws),
                weighted_average(&flipped, &ws),
                1e-5
            ));
            assert!(same_rotation(
                average_two(qs[0], ws[0], qs[1], ws[1]),
                average_two(-qs[0], ws[0], qs[1], ws[1]),
                1e-6
            ));
        }
    }

    #[test]
    fn closed_form_matches_jacobi_and_arc_formula() {
        let mut r = Rng(12);
        for _ in 0..300 {
            let (a, b) = (r.quat(), r.quat());
            let (w1, w2) = (r.f32(), r.f32());
            let closed = average_two(a, w1, b, w2);
            assert!(same_rotation(closed, jacobi(&[a, b], &[w1, w2]), 1e-5));
            // Arc angle from `a`: tan 2φ = w2 sin 2θ / (w1 + w2 cos 2θ)
            // (documented on `average_two`), θ the arc to the aligned b.
            let b = if a.dot(b) < 0.0 { -b } else { b };
            let theta = a.dot(b).clamp(-1.0, 1.0).acos();
            if theta > 0.05 && (w1 - w2).abs() > 0.05 {
                let phi = 0.5 * (w2 * (2.0 * theta).sin()).atan2(w1 + w2 * (2.0 * theta).cos());
                let want = a.slerp(b, phi / theta);
                assert!(same_rotation(closed, want, 1e-4), "θ {theta} w {w1} {w2}");
            }
        }
    }

    #[test]
    fn not_weight_proportional_slerp() {
        // Documented: for unequal weights and a large arc the average differs
        // from slerp(t = w2/(w1+w2)). θ = 60° (quaternion arc; 120° rotation),
        // w = (3, 1): φ = ½·atan2(sin120°, 3 + cos120°) = ½·atan2(0.866, 2.5) ≈ 9.56°,
        // whereas slerp at t = 1/4 would be at 15°.
        let a = Quat::IDENTITY;
        let b = Quat::from_axis_angle(Vec3::X, 2.0 * 60f32.to_radians());
        let got = average_two(a, 3.0, b, 1.0);
        let phi = got.dot(a).acos();
        assert!(
            (phi.to_degrees() - 9.5533).abs() < 1e-2,
            "{}",
            phi.to_degrees()
        );
    }

    #[test]
    fn three_or_more_beats_random_search() {
        // The eigenvector maximises Σ w (q·q_i)² over unit q, so no random
        // candidate (nor a local perturbation) may do better.
        let mut r = Rng(13);
        for case in 0..20 {
            let n = 3 + case % 4;
            let centre = r.quat();
            let qs: Vec<Quat> = (0..n)
                .map(|_| (centre * Quat::from_scaled_axis(r.vec3(0.8))).normalize())
                .collect();
            let ws: Vec<f32> = (0..n).map(|_| r.f32() + 0.05).collect();
            let avg = weighted_average(&qs, &ws);
            let best = cost(avg, &qs, &ws);
            for _ in 0..2000 {
                assert!(cost(r.quat(), &qs, &ws) <= best + 1e-5);
            }
            for _ in 0..500 {
                let near = (avg * Quat::from_scaled_axis(r.vec3(0.05))).normalize();
                assert!(cost(near, &qs, &ws) <= best + 1e-5);
            }
        }
    }

    #[test]
    fn empty_and_degenerate() {
        assert_eq!(weighted_average(&[], &[]), Quat::IDENTITY);
        assert!(QuatAccumulator::new().average().is_none());
        // All weights non-positive: identity.
        assert_eq!(
            weighted_average(&[Quat::from_rotation_x(1.0); 3], &[0.0, -1.0, f32::NAN]),
            Quat::IDENTITY
        );
        // Equal weights, half a turn apart: any point on the arc is optimal;
        // the result is finite and unit.
        let q = average_two(
            Quat::IDENTITY,
            1.0,
            Quat::from_rotation_x(std::f32::consts::PI),
            1.0,
        );
        assert!(q.is_finite() && (q.length() - 1.0).abs() < 1e-6);
        // Identical inputs average to themselves.
        let a = Quat::from_rotation_y(0.3);
        assert!(same_rotation(
            weighted_average(&[a, a, a], &[1.0, 2.0, 3.0]),
            a,
            1e-6
        ));
    }
}

//! Skin height fields of the large triangles: where the body's mesh lies
//! relative to each coarse trunk and face triangle (issue #5: a hand on the
//! belly lands *on* the skin, not inside it).
//!
//! # Why
//! A coarse triangle is a flat chord between anchors; the skin bulges out in
//! front of it (a round belly between two band levels) or falls away behind
//! it (the flanks, in front of which a band fitted to the belly's centre
//! floats). Equation 1 carries a target's distance *to the triangle* over to
//! the avatar, so a palm touching the performer's skin lands at the right
//! distance from the avatar's triangle — and inside the avatar's skin
//! wherever its skin bulges out more than the performer's (measured on the
//! mesh-calibrated ogre: 19 palm vertices inside, up to 15 mm, all on the
//! belly's midline where the skin stands 5–8 mm in front of the band).
//!
//! # What is stored
//! Per triangle, the signed height `h` (metres, along the triangle's outward
//! normal; positive = skin in front of the plane) of the skin above
//! [`SKIN_SAMPLES`] points of a triangular lattice with [`SKIN_DIVISIONS`]
//! divisions per edge: barycentrics `(i, j, N − i − j) / N`, `i, j ≥ 0`,
//! `i + j ≤ N` (`N = 4`: 15 points, the vertices, three points per edge and
//! three inside). Sample `s` of triangle `t` is at `t · SKIN_SAMPLES + s`, `s`
//! in [`lattice_index`] order. Between samples `h` is piecewise linear on the
//! lattice's sub-triangles ([`skin_height`]), so it is continuous over the
//! triangle, and, because calibration gives a point shared by neighbouring
//! triangles (same anchors, same lattice fraction) one value, continuous
//! across their common edges in every pose. The field is attached to the
//! triangle's barycentrics, so it bends with the triangle.
//!
//! The field is stored signed (what the mesh says); encode and decode use
//! its positive part (below). An empty field means `h = 0` everywhere: a body with no mesh (a performer
//! from a skeleton and measurements, an anthropometric avatar), and every
//! document written before the field existed.
//!
//! # How it enters Equation 1
//! For a triangle entry `(j, i)` with projection `x_ij` at barycentrics `x̂`
//! and `v_ij` in the triangle's frame `[t₁ t₂ n]`, [`super::encode()`] also
//! stores the encoding body's *lift* `l(x̂) = max(h(x̂), 0)` and a contact
//! blend `b = ` [`skin_blend`]`(v_ij, l)` (1 on the skin, 0 from
//! [`SKIN_CONTACT_RANGE`] off it), and [`super::decode()`] uses
//!
//! `x'_ij + R'_i ((v_ij − b l(x̂) n̂) τ'/τ + b l'(x̂) n̂)`, `n̂ = (0, 0, 1)`,
//!
//! with `l'` the avatar's lift: near contact, the target's offset from the
//! *skin* (not the chord) is scaled by τ'/τ and re-applied on the avatar's
//! skin. Identities: no field (or `h ≤ 0` everywhere) is Equation 1 as
//! before, bit for bit; avatar = performer (`l' = l`, τ' = τ) gives back
//! `x + R v` = the target, whatever the field.
//! Cost: none per decode — `l'(x̂)` depends only on the encoded
//! coordinates, so it is folded into the decode plan's per-entry vector
//! (built once per encoded frame and avatar); per encode, one lattice
//! lookup per active triangle entry.
//!
//! # Two choices, both measured (mesh-calibrated ogre, `hand_on_belly`)
//! - **Only the skin in front of the chord** (`max(h, 0)`). The full signed
//!   field also pulls targets *behind* the chord where the skin falls away
//!   (the ogre's navel band floats 14–22 cm in front of its flanks at the
//!   corners): a palm heel 2 cm off the performer's flank went 13 cm back,
//!   the three palm targets no longer fitted the rigid palm, and its
//!   least-squares fit put 80 palm vertices up to 25 mm into the belly
//!   (eval: the take's palm penetration 0.84 → 1.73 cm). Skin behind a flat
//!   chord only opens a gap, which a rigid palm on a convex body has anyway.
//! - **Only near contact** ([`skin_blend`]): far from the skin, the skin's
//!   detail says nothing about the contact and Equation 1 keeps the paper's
//!   element-relative offsets.
//!
//! Weights (Λ from `|v|`) and [`super::EgoFrame::distance`] stay distances
//! to the triangle, so contact detection and the weights are unchanged.

/// Lattice divisions per triangle edge (`N`).
pub const SKIN_DIVISIONS: usize = 4;

/// Distance from the skin at which a target stops following it, metres:
/// [`skin_blend`] falls from 1 at contact to 0 here.
pub const SKIN_CONTACT_RANGE: f32 = 0.02;

/// The share of the skin heights a triangle entry uses, from its vector
/// `v_ls` (triangle frame, metres) and the encoding body's skin height `h`
/// there: `1 − |v − h n̂| / SKIN_CONTACT_RANGE`, clamped to `[0, 1]`. In
/// `[0, 1]`; 1 at contact; continuous.
#[inline]
pub fn skin_blend(v_ls: glam::Vec3, h: f32) -> f32 {
    let d = glam::Vec3::new(v_ls.x, v_ls.y, v_ls.z - h).length();
    (1.0 - d / SKIN_CONTACT_RANGE).clamp(0.0, 1.0)
}

/// Lattice points per triangle: `(N + 1)(N + 2) / 2`.
pub const SKIN_SAMPLES: usize = (SKIN_DIVISIONS + 1) * (SKIN_DIVISIONS + 2) / 2;
/// Largest skin height a calibration may store, metres (validation bound:
/// a skin half a metre off its coarse triangle is a broken fit).
pub const MAX_SKIN_HEIGHT: f32 = 0.5;

/// Index in a triangle's samples of lattice point `(i, j)` (`i` steps of
/// the first vertex's barycentric, `j` of the second's; `i + j ≤ N`):
/// rows of constant `i`, `j` increasing.
///
/// # Panics
/// In debug builds if `i + j > N`.
#[inline]
pub const fn lattice_index(i: usize, j: usize) -> usize {
    debug_assert!(i + j <= SKIN_DIVISIONS);
    // Rows 0..i hold N + 1, N, …, N + 2 − i points.
    i * (2 * SKIN_DIVISIONS + 3 - i) / 2 + j
}

/// Barycentrics `[u, v, w]` of every lattice point, in sample order.
pub fn lattice_barycentrics() -> [[f32; 3]; SKIN_SAMPLES] {
    let n = SKIN_DIVISIONS as f32;
    let mut out = [[0.0; 3]; SKIN_SAMPLES];
    for i in 0..=SKIN_DIVISIONS {
        for j in 0..=SKIN_DIVISIONS - i {
            let k = SKIN_DIVISIONS - i - j;
            out[lattice_index(i, j)] = [i as f32 / n, j as f32 / n, k as f32 / n];
        }
    }
    out
}

/// The skin height at barycentrics `uvw` (`u + v + w = 1`, each in
/// `[0, 1]`; values slightly outside are clamped) of one triangle's samples
/// `h` (metres): linear interpolation on the lattice sub-triangle holding
/// the point. Exact at the lattice points; continuous; along an edge it
/// depends only on that edge's samples. Allocation-free, no branches on
/// data beyond the sub-triangle choice.
///
/// # Panics
/// If `h.len() < SKIN_SAMPLES`.
#[inline]
pub fn skin_height(h: &[f32], uvw: [f32; 3]) -> f32 {
    let n = SKIN_DIVISIONS as f32;
    let s = (uvw[0] * n).clamp(0.0, n);
    let t = (uvw[1] * n).clamp(0.0, n - s);
    // Cell (i, j): the lower sub-triangle (i, j), (i+1, j), (i, j+1) and,
    // when i + j ≤ N − 2, the upper one (i+1, j+1), (i+1, j), (i, j+1).
    let i = (s as usize).min(SKIN_DIVISIONS - 1);
    let j = (t as usize).min(SKIN_DIVISIONS - 1 - i);
    let (fs, ft) = (s - i as f32, t - j as f32);
    let h00 = h[lattice_index(i, j)];
    let h10 = h[lattice_index(i + 1, j)];
    let h01 = h[lattice_index(i, j + 1)];
    if fs + ft <= 1.0 || i + j + 2 > SKIN_DIVISIONS {
        h00 + (h10 - h00) * fs + (h01 - h00) * ft
    } else {
        let h11 = h[lattice_index(i + 1, j + 1)];
        h11 * (fs + ft - 1.0) + h10 * (1.0 - ft) + h01 * (1.0 - fs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lattice: 15 points, indices dense and unique, barycentrics
    /// summing to 1, the three vertices at the right indices.
    #[test]
    fn lattice_is_dense_and_barycentric() {
        assert_eq!(SKIN_SAMPLES, 15);
        let mut seen = [false; SKIN_SAMPLES];
        for i in 0..=SKIN_DIVISIONS {
            for j in 0..=SKIN_DIVISIONS - i {
                let k = lattice_index(i, j);
                assert!(!seen[k], "{i} {j}");
                seen[k] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
        let b = lattice_barycentrics();
        for p in b {
            assert!((p[0] + p[1] + p[2] - 1.0).abs() < 1e-6);
        }
        assert_eq!(b[lattice_index(SKIN_DIVISIONS, 0)], [1.0, 0.0, 0.0]);
        assert_eq!(b[lattice_index(0, SKIN_DIVISIONS)], [0.0, 1.0, 0.0]);
        assert_eq!(b[lattice_index(0, 0)], [0.0, 0.0, 1.0]);
    }

    /// Exact at the samples; an affine field `h = α u + β v + γ w` (what a
    /// flat skin tilted against the triangle gives) is reproduced
    /// everywhere, since the interpolant is linear on each sub-triangle;
    /// on a bump, values stay within the samples' range and vary
    /// continuously (no jump larger than the slope allows across
    /// sub-triangle borders along dense lines).
    #[test]
    fn interpolation_exact_affine_and_continuous() {
        let b = lattice_barycentrics();
        let affine = |p: [f32; 3]| 0.03 * p[0] - 0.01 * p[1] + 0.02 * p[2];
        let h: Vec<f32> = b.iter().map(|&p| affine(p)).collect();
        for &p in &b {
            assert!((skin_height(&h, p) - affine(p)).abs() < 1e-7);
        }
        for k in 0..=200 {
            for m in 0..=(200 - k) {
                let p = [k as f32 / 200.0, m as f32 / 200.0, 0.0];
                let p = [p[0], p[1], 1.0 - p[0] - p[1]];
                assert!((skin_height(&h, p) - affine(p)).abs() < 1e-6, "{p:?}");
            }
        }
        // A bump at the centre sample (1, 1) of height 1 cm: peaks there,
        // 0 at every vertex, and a dense walk across the triangle changes by
        // at most the cell slope (1 cm per 1/N) times the step.
        let mut bump = vec![0.0; SKIN_SAMPLES];
        bump[lattice_index(1, 1)] = 0.01;
        assert_eq!(skin_height(&bump, b[lattice_index(1, 1)]), 0.01);
        let steps = 400;
        let mut last = skin_height(&bump, [0.0, 0.0, 1.0]);
        for k in 1..=steps {
            let u = 0.6 * k as f32 / steps as f32;
            let p = [u, 0.5 * u, 1.0 - 1.5 * u];
            let x = skin_height(&bump, p);
            assert!((x - last).abs() <= 0.01 * 4.0 * 1.5 * 0.6 / steps as f32 + 1e-7);
            assert!((0.0..=0.01).contains(&x));
            last = x;
        }
        // Slightly outside (rounding of a closest point): clamped, finite.
        assert!(skin_height(&bump, [1.0000001, -1e-7, 0.0]).is_finite());
    }

    /// Along an edge the value depends on that edge's samples only: two
    /// fields equal on the `w = 0` edge and different inside agree there.
    #[test]
    fn edge_values_depend_on_the_edge_only() {
        let mut a = vec![0.0; SKIN_SAMPLES];
        let mut b = vec![0.0; SKIN_SAMPLES];
        for (k, (x, y)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
            *x = 0.001 * k as f32;
            *y = -0.002 * k as f32;
        }
        for i in 0..=SKIN_DIVISIONS {
            let k = lattice_index(i, SKIN_DIVISIONS - i);
            b[k] = a[k];
        }
        for s in 0..=100 {
            let u = s as f32 / 100.0;
            let p = [u, 1.0 - u, 0.0];
            assert!(
                (skin_height(&a, p) - skin_height(&b, p)).abs() < 1e-7,
                "{u}"
            );
        }
    }
}

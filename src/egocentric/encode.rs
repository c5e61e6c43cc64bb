//! Egocentric coordinates of one frame (paper §3.2.1–3.2.2): for every target
//! `j` and every contributing element `i`, the projection `x_ij`, its
//! normalised coordinates `x̂_ij`, the vector `v_ij` in the element's local
//! frame at `x_ij`, τ_ij, and the weights Λ_ij / λ_ij; plus the floor term.
//!
//! # The element's local frame at `x` ([`element_frame`])
//! `v_ij` is stored in an orthonormal frame `R_i(x̂) = [t₁ t₂ n]` attached to
//! the element at the projection, so that on the avatar it is re-applied as
//! `R'_i(x̂) v` and turns with the element:
//! - triangle: `n` = face normal, `t₁` = the edge `a → b` direction (in the
//!   plane), `t₂ = n × t₁` (constant over the triangle; for a trunk triangle
//!   the edge runs across the body at one level, so `t₁` is the body's
//!   lateral direction there);
//! - capsule: `n` = outward normal at `x̂`, `t₁ = axis × ρ(θ)` (the
//!   circumferential direction, defined everywhere, caps and poles
//!   included since canonical `θ` is defined there), `t₂ = n × t₁` (the axis
//!   on the cylinder). The reference direction `ref_dir` enters through `θ`;
//! - sphere: `n` = outward normal, `t₁` = the azimuthal direction
//!   `−sin θ ref + cos θ side`, `t₂ = n × t₁`.
//!
//! # Weights
//! `Λ_ij = (0.25 + 0.75·max(0, cos α)) / (d² + ε²)` with `d = |v_ij|`,
//! `α` the angle between `v_ij` and the outward normal at `x_ij` (`cos α = 1`
//! when `d = 0`), ε = 1 mm; zero for the target's own chain and, for
//! body-level targets, for finger capsules ([`layout::ELIGIBLE`]). Each
//! target uses its own weight set ([`layout::weight_set`]): the body set for
//! the 18 body-level targets, the full set for the 10 fingertips; λ_ij =
//! Λ_ij / Σ_i Λ_ij (Σ λ = 1 over elements). The floor: `h_j` = target height,
//! `Λ_floor = 1/(h² + ε²)`, `λ_floor = Λ_floor / (Σ Λ + Λ_floor)` (it enters
//! the vertical axis only, see [`super::decode`]). Entries with λ < 10⁻⁴
//! are left out of [`EgoFrame::active`].

use glam::{Mat3, Vec3};

use super::body::{BodyModel, PosedBody};
use super::layout::{self, CAPSULE_BASE, ELEMENT_COUNT, TARGET_COUNT, TRIANGLE_COUNT};
use crate::surface::{Capsule, CapsuleCoords, Sphere, SphereCoords, SurfacePrimitive, Triangle, TriangleCoords};

/// ε of the proximity kernel, metres (1 mm).
pub const EPSILON: f32 = 1e-3;
/// Normalised weights below this are skipped in decode.
pub const NEGLIGIBLE_WEIGHT: f32 = 1e-4;

/// Proximity kernel `1 / (d² + ε²)`, 1/m².
#[inline]
pub fn proximity(d: f32) -> f32 {
    1.0 / (d * d + EPSILON * EPSILON)
}

/// Alignment factor `0.25 + 0.75·max(0, cos α)`, in `[0.25, 1]`.
#[inline]
pub fn alignment(cos_alpha: f32) -> f32 {
    0.25 + 0.75 * cos_alpha.max(0.0)
}

/// The egocentric coordinates of one frame, in layout space: per-entry
/// arrays are row-major `[target][element]` (`j * 65 + i`), f32.
///
/// Entries outside [`EgoFrame::active`] are meaningless except `weight` and
/// `raw_weight`, which are 0 for non-contributing elements.
#[derive(Clone, Debug)]
pub struct EgoFrame {
    /// Normalised coordinates `x̂_ij`: triangle `[u, v, w]`, capsule
    /// `[t, θ, elevation]`, sphere `[azimuth, elevation, 0]` (radians).
    pub coords: Vec<[f32; 3]>,
    /// `v_ij` in the element's local frame at `x_ij` (`[t₁, t₂, n]`
    /// components), metres.
    pub vector_ls: Vec<Vec3>,
    /// `|v_ij|`, metres.
    pub distance: Vec<f32>,
    /// τ_ij of the encoding body, metres.
    pub tau: Vec<f32>,
    /// Raw weight Λ_ij (0 if excluded or zeroed by the weight set), 1/m².
    pub raw_weight: Vec<f32>,
    /// Normalised weight λ_ij (Σ over elements = 1 for each present target).
    pub weight: Vec<f32>,
    /// Per target, bit `i` set when element `i` contributes (present,
    /// eligible, λ ≥ [`NEGLIGIBLE_WEIGHT`]).
    pub active: [u128; TARGET_COUNT],
    /// Bit `j` set when target `j` was encoded.
    pub target_present: u32,
    /// Height `h_j` of each target above the floor `y = 0`, metres.
    pub floor_height: [f32; TARGET_COUNT],
    /// Raw floor weight `1/(h² + ε²)`.
    pub floor_raw_weight: [f32; TARGET_COUNT],
    /// Normalised floor weight λ_floor (over elements + floor).
    pub floor_weight: [f32; TARGET_COUNT],
    /// Leg length of the encoding body, metres (for the floor term).
    pub leg_length: f32,
    /// Scratch: per-triangle local frames of the current pose.
    triangle_frames: [Mat3; TRIANGLE_COUNT],
}

impl Default for EgoFrame {
    fn default() -> Self {
        Self::new()
    }
}

impl EgoFrame {
    /// An empty frame with all buffers allocated (the only allocation).
    pub fn new() -> Self {
        let n = TARGET_COUNT * ELEMENT_COUNT;
        Self {
            coords: vec![[0.0; 3]; n],
            vector_ls: vec![Vec3::ZERO; n],
            distance: vec![0.0; n],
            tau: vec![0.0; n],
            raw_weight: vec![0.0; n],
            weight: vec![0.0; n],
            active: [0; TARGET_COUNT],
            target_present: 0,
            floor_height: [0.0; TARGET_COUNT],
            floor_raw_weight: [0.0; TARGET_COUNT],
            floor_weight: [0.0; TARGET_COUNT],
            leg_length: 1.0,
            triangle_frames: [Mat3::IDENTITY; TRIANGLE_COUNT],
        }
    }

    /// Flat index of target `j`, element `i`.
    #[inline]
    pub fn at(j: usize, i: usize) -> usize {
        j * ELEMENT_COUNT + i
    }

    /// Whether target `j` was encoded.
    #[inline]
    pub fn has_target(&self, j: usize) -> bool {
        j < TARGET_COUNT && self.target_present >> j & 1 == 1
    }
}

/// Local frame `[t₁ t₂ n]` of a triangle (see the module docs).
#[inline]
pub fn triangle_frame(tri: &Triangle) -> Mat3 {
    let n = tri.face_normal();
    let t1 = crate::surface::perpendicular_unit(tri.b - tri.a, n);
    Mat3::from_cols(t1, n.cross(t1), n)
}

/// Local frame `[t₁ t₂ n]` of a capsule at `c` (see the module docs).
#[inline]
pub fn capsule_frame(cap: &Capsule, c: &CapsuleCoords) -> Mat3 {
    let (s, co) = c.theta.sin_cos();
    let rho = cap.ref_dir() * co + cap.binormal() * s;
    let n = cap.normal_at(c);
    let t1 = cap.axis().cross(rho);
    Mat3::from_cols(t1, n.cross(t1), n)
}

/// Local frame `[t₁ t₂ n]` of a sphere at `c` (see the module docs).
#[inline]
pub fn sphere_frame(s: &Sphere, c: &SphereCoords) -> Mat3 {
    let (sa, ca) = c.azimuth.sin_cos();
    let t1 = s.side() * ca - s.ref_dir() * sa;
    let n = s.normal_at(c);
    Mat3::from_cols(t1, n.cross(t1), n)
}

/// The surface point at `coords` on element `i` of `posed`, and the local
/// frame there (the transposition `x̂ → x'` and `R'`). `triangle_frames`
/// holds the posed triangles' frames.
#[inline]
pub(crate) fn element_point_frame(posed: &PosedBody, triangle_frames: &[Mat3; TRIANGLE_COUNT], i: usize, coords: [f32; 3]) -> (Vec3, Mat3) {
    if i < TRIANGLE_COUNT {
        let c = TriangleCoords::from_array(coords);
        (posed.triangles[i].point_at(&c), triangle_frames[i])
    } else if i < layout::HEAD {
        let cap = &posed.capsules[i - CAPSULE_BASE];
        let c = CapsuleCoords { t: coords[0], theta: coords[1], elevation: coords[2] };
        (cap.point_at(&c), capsule_frame(cap, &c))
    } else {
        let c = SphereCoords { azimuth: coords[0], elevation: coords[1] };
        (posed.head.point_at(&c), sphere_frame(&posed.head, &c))
    }
}

/// Projects `p` on element `i`: (point, coords, frame).
#[inline]
fn project(posed: &PosedBody, triangle_frames: &[Mat3; TRIANGLE_COUNT], i: usize, p: Vec3) -> (Vec3, [f32; 3], Mat3) {
    if i < TRIANGLE_COUNT {
        let q = posed.triangles[i].project(p);
        (q.point, q.coords.to_array(), triangle_frames[i])
    } else if i < layout::HEAD {
        let cap = &posed.capsules[i - CAPSULE_BASE];
        let q = cap.project(p);
        (q.point, [q.coords.t, q.coords.theta, q.coords.elevation], capsule_frame(cap, &q.coords))
    } else {
        let q = posed.head.project(p);
        (q.point, [q.coords.azimuth, q.coords.elevation, 0.0], sphere_frame(&posed.head, &q.coords))
    }
}

/// Fills `frames` with the local frames of `posed`'s triangles.
#[inline]
pub(crate) fn fill_triangle_frames(posed: &PosedBody, frames: &mut [Mat3; TRIANGLE_COUNT]) {
    for (f, t) in frames.iter_mut().zip(posed.triangles.iter()) {
        *f = triangle_frame(t);
    }
}

/// Encodes the targets of `posed` (a pose of `model`) against its own
/// surface into `out`. Allocation-free.
///
/// Postconditions, for every present target `j`: `Σ_i weight[j][i] = 1`
/// (to rounding); `weight[j][i] = 0` for excluded elements and, for
/// body-level targets, for finger capsules; the identity
/// `x_ij + R_i v_ij = p_j` holds for every active entry.
pub fn encode(model: &BodyModel, posed: &PosedBody, out: &mut EgoFrame) {
    debug_assert_eq!(model.tau.len(), TARGET_COUNT * ELEMENT_COUNT);
    fill_triangle_frames(posed, &mut out.triangle_frames);
    out.target_present = posed.target_present;
    out.leg_length = model.leg_length;
    for j in 0..TARGET_COUNT {
        let row = j * ELEMENT_COUNT..(j + 1) * ELEMENT_COUNT;
        out.weight[row.clone()].fill(0.0);
        out.raw_weight[row].fill(0.0);
        out.active[j] = 0;
        if !posed.has_target(j) {
            continue;
        }
        let p = posed.targets_ws[j];
        let eligible = layout::ELIGIBLE[j] & posed.element_present;
        let mut sum = 0.0f32;
        let mut bits = eligible;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let (x, coords, frame) = project(posed, &out.triangle_frames, i, p);
            let v = p - x;
            let d = v.length();
            let v_ls = frame.transpose() * v;
            let cos_alpha = if d > 1e-9 { v_ls.z / d } else { 1.0 };
            let raw = alignment(cos_alpha) * proximity(d);
            let k = EgoFrame::at(j, i);
            out.coords[k] = coords;
            out.vector_ls[k] = v_ls;
            out.distance[k] = d;
            out.tau[k] = model.tau[k];
            out.raw_weight[k] = raw;
            sum += raw;
        }
        let h = p.y;
        let floor_raw = proximity(h);
        out.floor_height[j] = h;
        out.floor_raw_weight[j] = floor_raw;
        out.floor_weight[j] = floor_raw / (sum + floor_raw);
        if sum <= 0.0 {
            continue;
        }
        let inv = 1.0 / sum;
        let mut active = 0u128;
        let mut bits = eligible;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let k = EgoFrame::at(j, i);
            let w = out.raw_weight[k] * inv;
            out.weight[k] = w;
            if w >= NEGLIGIBLE_WEIGHT {
                active |= 1u128 << i;
            }
        }
        out.active[j] = active;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::SurfacePrimitive;

    /// The frames are orthonormal and right-handed, with `n` the outward
    /// normal: checked on a triangle, on a capsule's cylinder, cap and pole
    /// and on a sphere's equator and pole.
    #[test]
    fn frames_are_orthonormal_with_normal_last() {
        let check = |m: Mat3, n: Vec3| {
            assert!((m.transpose() * m - Mat3::IDENTITY).abs_diff_eq(Mat3::ZERO, 1e-5), "{m}");
            assert!((m.determinant() - 1.0).abs() < 1e-5);
            assert!(m.z_axis.abs_diff_eq(n, 1e-6));
        };
        let tri = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
        check(triangle_frame(&tri), Vec3::Z);
        // The x axis of a triangle's frame is its a → b edge.
        assert!(triangle_frame(&tri).x_axis.abs_diff_eq(Vec3::X, 1e-6));
        let cap = Capsule::new(Vec3::ZERO, Vec3::Y, 0.1, Vec3::Z);
        for c in [
            CapsuleCoords { t: 0.5, theta: 0.3, elevation: 0.0 },
            CapsuleCoords { t: 1.0, theta: -2.0, elevation: 0.7 },
            CapsuleCoords { t: 0.0, theta: 0.0, elevation: std::f32::consts::FRAC_PI_2 },
        ] {
            check(capsule_frame(&cap, &c), cap.normal_at(&c));
        }
        // On the cylinder t₂ is the axis.
        let f = capsule_frame(&cap, &CapsuleCoords { t: 0.5, theta: 1.0, elevation: 0.0 });
        assert!(f.y_axis.abs_diff_eq(Vec3::Y, 1e-6));
        let s = Sphere::new(Vec3::ONE, 0.2);
        for c in [SphereCoords { azimuth: 1.0, elevation: 0.0 }, SphereCoords { azimuth: 0.0, elevation: 1.5707964 }] {
            check(sphere_frame(&s, &c), s.normal_at(&c));
        }
    }

    /// Kernel values by hand: at contact 1/ε² = 10⁶; at 1 cm, 1/(10⁻⁴ + 10⁻⁶) ≈ 9901.
    #[test]
    fn kernel_closed_form() {
        assert!((proximity(0.0) - 1e6).abs() < 1.0);
        assert!((proximity(0.01) - 1.0 / 1.01e-4).abs() < 1e-1);
        assert_eq!(alignment(1.0), 1.0);
        assert_eq!(alignment(-1.0), 0.25);
        assert_eq!(alignment(0.0), 0.25);
    }
}

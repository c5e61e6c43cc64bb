//! Egocentric coordinates of one frame (paper §3.2.1–3.2.2): for every target
//! `j` and every contributing element `i`, the projection `x_ij`, its
//! normalised coordinates `x̂_ij`, the vector `v_ij` in the element's local
//! frame at `x_ij`, τ_ij, and the weights Λ_ij / λ_ij; plus the floor term.
//!
//! # The element's local frame at `x` ([`triangle_frame`], [`capsule_frame`], [`sphere_frame`])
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
//! the vertical axis only, see [`super::decode()`]). Entries with λ < 10⁻⁴
//! are left out of [`EgoFrame::active`].
//!
//! # Skin
//! Active triangle entries also get the encoding body's skin lift at the
//! projection and its contact blend ([`EgoFrame::skin_height`], [`super::skin`]); weights and
//! distances stay relative to the triangle.

use glam::{Mat3, Vec3};

use super::body::{BodyModel, PosedBody};
use super::kernel::{ElementCache, Unit};
use super::layout::{self, CAPSULE_BASE, CAPSULE_COUNT, ELEMENT_COUNT, TARGET_COUNT};
use crate::surface::{Capsule, CapsuleCoords, Sphere, SphereCoords, SurfacePrimitive, Triangle};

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
    ///
    /// Written by [`encode()`] for inspection; for capsule and sphere
    /// entries [`super::decode()`] reads the same angles from a private
    /// cosine/sine copy made at encode time (no trigonometry per entry), so
    /// editing the angles here by hand does not change a decode.
    pub coords: Vec<[f32; 3]>,
    /// `v_ij` in the element's local frame at `x_ij` (`[t₁, t₂, n]`
    /// components), metres.
    pub vector_ls: Vec<Vec3>,
    /// `|v_ij|`, metres.
    pub distance: Vec<f32>,
    /// The encoding body's skin lift `max(h(x̂_ij), 0)` above the triangle
    /// at the projection ([`super::skin`]), metres, for active triangle
    /// entries (0 on a body without a skin field); the target's offset from
    /// the skin there is `vector_ls − (0, 0, lift)`. Meaningless for other
    /// entries.
    pub skin_height: Vec<f32>,
    /// How much of the skin height enters decode, in `[0, 1]`, for active
    /// triangle entries: 1 at contact, falling to 0 at
    /// [`super::skin::SKIN_CONTACT_RANGE`] from the skin
    /// ([`super::skin::skin_blend`]).
    pub skin_blend: Vec<f32>,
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
    /// The angular coordinates of each active capsule/sphere entry as unit
    /// cosines and sines (what decode reads instead of `coords`' angles,
    /// see `kernel`).
    unit: Vec<Unit>,
    /// Scratch: per-element data of the current pose.
    cache: ElementCache,
    /// Identifies the [`encode()`] call that wrote this frame (0: never
    /// encoded); decode caches its per-frame work on it.
    stamp: u64,
}

/// Source of [`EgoFrame`] encode stamps (unique per process, never 0).
static NEXT_STAMP: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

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
            skin_height: vec![0.0; n],
            skin_blend: vec![0.0; n],
            tau: vec![0.0; n],
            raw_weight: vec![0.0; n],
            weight: vec![0.0; n],
            active: [0; TARGET_COUNT],
            target_present: 0,
            floor_height: [0.0; TARGET_COUNT],
            floor_raw_weight: [0.0; TARGET_COUNT],
            floor_weight: [0.0; TARGET_COUNT],
            leg_length: 1.0,
            unit: vec![[1.0, 0.0, 1.0, 0.0]; n],
            cache: ElementCache::new(),
            stamp: 0,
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

    /// The encode stamp (see the field).
    #[inline]
    pub(crate) fn stamp(&self) -> u64 {
        self.stamp
    }

    /// The unit cosines and sines of entry `k` (active capsule/sphere entries).
    #[inline]
    pub(crate) fn unit_at(&self, k: usize) -> Unit {
        self.unit[k]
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

/// Bits of the triangle layout ids in an element mask.
const TRIANGLE_MASK: u128 = (1u128 << CAPSULE_BASE) - 1;
/// Bits of the capsule slots (layout id − 26) after shifting a mask by 26.
const CAPSULE_MASK: u128 = (1u128 << CAPSULE_COUNT) - 1;

/// `cos α` of a capsule or sphere pair from the `n` component `vz` of `v`
/// (`v` is parallel to the normal there, so `cos α = ±1`; 1 at contact).
#[inline]
fn cos_alpha_round(vz: f32) -> f32 {
    if vz.abs() > 1e-9 {
        vz.signum()
    } else {
        1.0
    }
}

/// Encodes the targets of `posed` (a pose of `model`) against its own
/// surface into `out`. Allocation-free.
///
/// Postconditions, for every present target `j`: `Σ_i weight[j][i] = 1`
/// (to rounding); `weight[j][i] = 0` for excluded elements and, for
/// body-level targets, for finger capsules; the identity
/// `x_ij + R_i v_ij = p_j` holds for every active entry.
///
/// Cost: every eligible pair gets its weight from a closest-point distance
/// (no angles); coordinates and `v_ls` of capsule and sphere pairs are
/// computed for the active entries only (others are left stale, as
/// [`EgoFrame`] allows).
pub fn encode(model: &BodyModel, posed: &PosedBody, out: &mut EgoFrame) {
    debug_assert_eq!(model.tau.len(), TARGET_COUNT * ELEMENT_COUNT);
    out.cache.fill(posed);
    out.stamp = NEXT_STAMP.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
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
        let base = j * ELEMENT_COUNT;
        let mut sum = 0.0f32;
        // Pass 1, every eligible pair: the raw weight from |v| and cos α.
        let mut bits = eligible & TRIANGLE_MASK;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let (coords, v_ls, d) = out.cache.triangle_pair(posed, i, p);
            let cos_alpha = if d > 1e-9 { v_ls.z / d } else { 1.0 };
            let raw = alignment(cos_alpha) * proximity(d);
            let k = base + i;
            out.coords[k] = coords;
            out.vector_ls[k] = v_ls;
            out.distance[k] = d;
            out.raw_weight[k] = raw;
            sum += raw;
        }
        let mut bits = eligible >> CAPSULE_BASE & CAPSULE_MASK;
        while bits != 0 {
            let c = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let vz = out.cache.capsule_offset(c, p);
            let d = vz.abs();
            let raw = alignment(cos_alpha_round(vz)) * proximity(d);
            let k = base + CAPSULE_BASE + c;
            out.distance[k] = d;
            out.raw_weight[k] = raw;
            sum += raw;
        }
        let head = eligible >> layout::HEAD & 1 == 1;
        if head {
            let vz = out.cache.sphere_offset(p);
            let d = vz.abs();
            let raw = alignment(cos_alpha_round(vz)) * proximity(d);
            let k = base + layout::HEAD;
            out.distance[k] = d;
            out.raw_weight[k] = raw;
            sum += raw;
        }
        let h = p.y - posed.floor_y;
        let floor_raw = proximity(h);
        out.floor_height[j] = h;
        out.floor_raw_weight[j] = floor_raw;
        out.floor_weight[j] = floor_raw / (sum + floor_raw);
        if sum <= 0.0 {
            continue;
        }
        // Pass 2: normalise; the active entries get τ, and capsule/sphere
        // entries their coordinates and v_ls.
        let inv = 1.0 / sum;
        let mut active = 0u128;
        let mut bits = eligible;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let k = base + i;
            let w = out.raw_weight[k] * inv;
            out.weight[k] = w;
            if w < NEGLIGIBLE_WEIGHT {
                continue;
            }
            active |= 1u128 << i;
            out.tau[k] = model.tau[k];
            if i < CAPSULE_BASE {
                let h = model.skin_lift_at(i, out.coords[k]);
                out.skin_height[k] = h;
                out.skin_blend[k] = super::skin::skin_blend(out.vector_ls[k], h);
                continue;
            }
            let (coords, unit, v_ls) = if i < layout::HEAD {
                out.cache.capsule_coords(i - CAPSULE_BASE, p)
            } else {
                out.cache.sphere_coords(p)
            };
            out.coords[k] = coords;
            out.unit[k] = unit;
            out.vector_ls[k] = v_ls;
        }
        out.active[j] = active;
    }
}

/// The point of element `i` of `posed` (whose cache is `cache`) at entry
/// `k` of `frame` (the transposition `x̂ → x'`) and the local frame `R'`
/// there; the same as `point_at` and `*_frame` of the coordinates. The
/// frame-by-frame form of Equation 1 that `super::plan` replaces, kept as
/// its test reference.
#[cfg(test)]
pub(crate) fn entry_point_frame(
    frame: &EgoFrame,
    posed: &PosedBody,
    cache: &ElementCache,
    i: usize,
    k: usize,
) -> (Vec3, Mat3) {
    let c = &frame.coords[k];
    if i < CAPSULE_BASE {
        let t = &posed.triangles[i];
        (
            t.a * c[0] + t.b * c[1] + t.c * c[2],
            cache.triangle_frames[i],
        )
    } else if i < layout::HEAD {
        cache.capsule_point_frame(i - CAPSULE_BASE, c[0], &frame.unit[k])
    } else {
        cache.sphere_point_frame(&frame.unit[k])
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
            assert!(
                (m.transpose() * m - Mat3::IDENTITY).abs_diff_eq(Mat3::ZERO, 1e-5),
                "{m}"
            );
            assert!((m.determinant() - 1.0).abs() < 1e-5);
            assert!(m.z_axis.abs_diff_eq(n, 1e-6));
        };
        let tri = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
        check(triangle_frame(&tri), Vec3::Z);
        // The x axis of a triangle's frame is its a → b edge.
        assert!(triangle_frame(&tri).x_axis.abs_diff_eq(Vec3::X, 1e-6));
        let cap = Capsule::new(Vec3::ZERO, Vec3::Y, 0.1, Vec3::Z);
        for c in [
            CapsuleCoords {
                t: 0.5,
                theta: 0.3,
                elevation: 0.0,
            },
            CapsuleCoords {
                t: 1.0,
                theta: -2.0,
                elevation: 0.7,
            },
            CapsuleCoords {
                t: 0.0,
                theta: 0.0,
                elevation: std::f32::consts::FRAC_PI_2,
            },
        ] {
            check(capsule_frame(&cap, &c), cap.normal_at(&c));
        }
        // On the cylinder t₂ is the axis.
        let f = capsule_frame(
            &cap,
            &CapsuleCoords {
                t: 0.5,
                theta: 1.0,
                elevation: 0.0,
            },
        );
        assert!(f.y_axis.abs_diff_eq(Vec3::Y, 1e-6));
        let s = Sphere::new(Vec3::ONE, 0.2);
        for c in [
            SphereCoords {
                azimuth: 1.0,
                elevation: 0.0,
            },
            SphereCoords {
                azimuth: 0.0,
                elevation: 1.5707964,
            },
        ] {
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

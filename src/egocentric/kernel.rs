//! The per-pair kernels of [`super::encode()`] and [`super::decode()`], over a
//! per-call [`ElementCache`] of the posed body (contiguous per kind).
//!
//! Why this exists: the straightforward path (`Capsule::project` → angles →
//! `capsule_frame` → `sin_cos` of the angles just produced by `atan2`, five
//! `sin_cos` per capsule pair in decode) spent most of its time in
//! trigonometry. Here
//! - encode computes each pair's weight from the distance alone (for a
//!   capsule or the sphere, `v` is parallel to the outward normal, so
//!   `|v| = |dist − r|` and `cos α = ±1`: no angle is needed), and only for
//!   the *active* pairs (λ ≥ 10⁻⁴) the coordinates, frame and `v_ls`;
//! - the angular coordinates are also stored as unit cosines and sines
//!   ([`Unit`]), built from the direction that the arctangent was taken of,
//!   so decode rebuilds the frame with no trigonometry at all;
//! - per-element data (capsule binormal and length, triangle frames) is
//!   computed once per call, not once per pair.
//!
//! The cache is rebuilt from the public [`PosedBody`] fields at the start of
//! every encode/decode call (a few hundred instructions), so editing a posed
//! body by hand stays safe.

use glam::{Mat3, Vec3};

use super::body::PosedBody;
use super::encode::triangle_frame;
use super::layout::{CAPSULE_COUNT, TRIANGLE_COUNT};
use crate::surface::TINY_LENGTH_SQUARED;

/// `atan2(y, x)` in radians, `(−π, π]`, to within 3·10⁻⁷ rad of the exact
/// value (about one f32 ulp at π; libm's `atan2f` is within one half) (Cephes `atanf`: octant reduction, degree-9 odd
/// polynomial). Used for the angular coordinates of
/// [`super::EgoFrame::coords`], which are for inspection only (decode
/// reads the unit cosines and sines), so it changes no decode; about a
/// third of libm's cost. `atan2(0, 0) = 0`; NaN in, NaN out.
#[inline]
pub(crate) fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (ax, ay) = (x.abs(), y.abs());
    if !(ax > 0.0 || ay > 0.0) {
        // Both zero (or NaN): libm's convention for ±0 is not needed here.
        return if x.is_nan() || y.is_nan() {
            f32::NAN
        } else {
            0.0
        };
    }
    // atan(ay / ax) in [0, π/2] by the octant reduction of Cephes.
    let (t, base) = if ay > ax {
        (-ax / ay, FRAC_PI_2)
    } else {
        (ay / ax, 0.0)
    };
    // t in [−1, 1]; reduce once more about tan(π/8).
    let (u, base) = if t > 0.414_213_57 {
        ((t - 1.0) / (t + 1.0), base + FRAC_PI_4)
    } else if t < -0.414_213_57 {
        ((t + 1.0) / (1.0 - t), base - FRAC_PI_4)
    } else {
        (t, base)
    };
    let z = u * u;
    let poly =
        (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * u
            + u;
    let a = base + poly;
    let a = if x < 0.0 { PI - a } else { a };
    if y < 0.0 {
        -a
    } else {
        a
    }
}

/// Unit cosines and sines of a pair's angular coordinates: capsule
/// `[cos θ, sin θ, cos φ, sin φ]` (φ the cap elevation), sphere
/// `[cos azimuth, sin azimuth, cos elevation, sin elevation]`; unused for
/// triangles.
pub(crate) type Unit = [f32; 4];

/// A posed capsule with its derived data.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CapsuleGeom {
    a: Vec3,
    b: Vec3,
    axis: Vec3,
    ref_dir: Vec3,
    binormal: Vec3,
    length: f32,
    radius: f32,
}

/// The posed head sphere with its derived data.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SphereGeom {
    center: Vec3,
    pole: Vec3,
    ref_dir: Vec3,
    side: Vec3,
    radius: f32,
}

/// Per-element data of one posed body, contiguous per kind.
#[derive(Clone, Debug)]
pub(crate) struct ElementCache {
    /// Local frames `[t₁ t₂ n]` of the triangles.
    pub triangle_frames: [Mat3; TRIANGLE_COUNT],
    /// Bit `t` set when triangle `t` is not degenerate (its fast
    /// closest-point path applies).
    triangle_regular: u32,
    /// Capsules, index = layout id − 26.
    capsules: [CapsuleGeom; CAPSULE_COUNT],
    head: SphereGeom,
}

impl ElementCache {
    /// A cache of placeholders (filled by [`ElementCache::fill`]).
    pub fn new() -> Self {
        let z = Vec3::ZERO;
        Self {
            triangle_frames: [Mat3::IDENTITY; TRIANGLE_COUNT],
            triangle_regular: 0,
            capsules: [CapsuleGeom {
                a: z,
                b: z,
                axis: Vec3::Y,
                ref_dir: Vec3::Z,
                binormal: Vec3::X,
                length: 0.0,
                radius: 0.0,
            }; CAPSULE_COUNT],
            head: SphereGeom {
                center: z,
                pole: Vec3::Y,
                ref_dir: Vec3::Z,
                side: Vec3::X,
                radius: 0.0,
            },
        }
    }

    /// Derives the cache from `posed`.
    pub fn fill(&mut self, posed: &PosedBody) {
        self.triangle_regular = 0;
        for (t, tri) in posed.triangles.iter().enumerate() {
            self.triangle_frames[t] = triangle_frame(tri);
            if !tri.is_degenerate() {
                self.triangle_regular |= 1 << t;
            }
        }
        for (g, c) in self.capsules.iter_mut().zip(posed.capsules.iter()) {
            *g = CapsuleGeom {
                a: c.a(),
                b: c.b(),
                axis: c.axis(),
                ref_dir: c.ref_dir(),
                binormal: c.binormal(),
                length: c.length(),
                radius: c.radius(),
            };
        }
        let h = &posed.head;
        self.head = SphereGeom {
            center: h.center(),
            pole: h.pole(),
            ref_dir: h.ref_dir(),
            side: h.side(),
            radius: h.radius(),
        };
    }

    /// Triangle `t` (layout id) against `p`: coordinates `[u, v, w]`, `v_ls`
    /// and `|v|`. Same as `Triangle::project` then `frameᵀ v`.
    #[inline]
    pub fn triangle_pair(&self, posed: &PosedBody, t: usize, p: Vec3) -> ([f32; 3], Vec3, f32) {
        let tri = &posed.triangles[t];
        let (x, loc) = if self.triangle_regular >> t & 1 == 1 {
            tri.locate_regular(p)
        } else {
            tri.locate(p)
        };
        let v = p - x;
        (
            loc.barycentrics().to_array(),
            self.triangle_frames[t].transpose() * v,
            v.length(),
        )
    }

    /// Signed distance `|p − segment| − r` of `p` to capsule slot `c` (the
    /// `n` component of `v`; `|v|` is its absolute value).
    #[inline]
    pub fn capsule_offset(&self, c: usize, p: Vec3) -> f32 {
        let g = &self.capsules[c];
        let rel = p - g.a;
        let s = rel.dot(g.axis).clamp(0.0, g.length);
        (rel - g.axis * s).length() - g.radius
    }

    /// Full projection of `p` on capsule slot `c`: canonical coordinates
    /// `[t, θ, elevation]` (as `Capsule::project`), their [`Unit`] form and
    /// `v_ls` in the frame at the projection.
    #[inline]
    pub fn capsule_coords(&self, c: usize, p: Vec3) -> ([f32; 3], Unit, Vec3) {
        let g = &self.capsules[c];
        let rel = p - g.a;
        let s = rel.dot(g.axis);
        let (foot, t, cap) = if s <= 0.0 {
            (g.a, 0.0, true)
        } else if s >= g.length {
            (g.b, 1.0, true)
        } else {
            (g.a + g.axis * s, (s / g.length).clamp(0.0, 1.0), false)
        };
        let d = p - foot;
        let h = d.dot(g.axis);
        let x = d.dot(g.ref_dir);
        let y = d.dot(g.binormal);
        let r2 = x * x + y * y;
        let mut coords = [t, 0.0, 0.0];
        let mut unit = [1.0, 0.0, 1.0, 0.0];
        // Same thresholds as `Capsule::project`: below them θ (and φ) are 0.
        let len2 = if cap { d.length_squared() } else { r2 };
        if len2 > TINY_LENGTH_SQUARED {
            let radial_len = r2.sqrt();
            if r2 > TINY_LENGTH_SQUARED {
                coords[1] = fast_atan2(y, x);
                unit[0] = x / radial_len;
                unit[1] = y / radial_len;
            }
            if cap {
                let up = (if t == 0.0 { -h } else { h }).max(0.0);
                coords[2] = fast_atan2(up, radial_len);
                let hyp = (up * up + r2).sqrt();
                if hyp > 0.0 {
                    unit[2] = radial_len / hyp;
                    unit[3] = up / hyp;
                }
            }
        }
        let (x_ws, frame) = self.capsule_point_frame(c, t, &unit);
        (coords, unit, frame.transpose() * (p - x_ws))
    }

    /// The point of capsule slot `c` at axial fraction `t` and angles `unit`,
    /// and the local frame `[t₁ t₂ n]` there (as `Capsule::point_at` and
    /// `capsule_frame`, without trigonometry).
    #[inline]
    pub fn capsule_point_frame(&self, c: usize, t: f32, unit: &Unit) -> (Vec3, Mat3) {
        let g = &self.capsules[c];
        let [ct, st, ce, se] = *unit;
        let rho = g.ref_dir * ct + g.binormal * st;
        let (center, n) = if se > 0.0 {
            if t < 0.5 {
                (g.a, rho * ce - g.axis * se)
            } else {
                (g.b, rho * ce + g.axis * se)
            }
        } else {
            (g.a + g.axis * (g.length * t.clamp(0.0, 1.0)), rho)
        };
        let t1 = g.axis.cross(rho);
        (center + n * g.radius, Mat3::from_cols(t1, n.cross(t1), n))
    }

    /// Signed distance `|p − center| − r` of `p` to the head sphere.
    #[inline]
    pub fn sphere_offset(&self, p: Vec3) -> f32 {
        (p - self.head.center).length() - self.head.radius
    }

    /// Full projection of `p` on the head sphere: `[azimuth, elevation, 0]`
    /// (as `Sphere::project`), the [`Unit`] form and `v_ls`.
    #[inline]
    pub fn sphere_coords(&self, p: Vec3) -> ([f32; 3], Unit, Vec3) {
        let g = &self.head;
        let d = p - g.center;
        let len2 = d.length_squared();
        let mut coords = [0.0; 3];
        let mut unit = [1.0, 0.0, 1.0, 0.0];
        if len2 > TINY_LENGTH_SQUARED {
            let len = len2.sqrt();
            let x = d.dot(g.ref_dir);
            let z = d.dot(g.side);
            let y = d.dot(g.pole);
            let h2 = x * x + z * z;
            let h = h2.sqrt();
            if h2 > TINY_LENGTH_SQUARED {
                coords[0] = fast_atan2(z, x);
                unit[0] = x / h;
                unit[1] = z / h;
            }
            coords[1] = fast_atan2(y, h);
            unit[2] = h / len;
            unit[3] = y / len;
        }
        let (x_ws, frame) = self.sphere_point_frame(&unit);
        (coords, unit, frame.transpose() * (p - x_ws))
    }

    /// The head sphere's point at angles `unit` and the frame there (as
    /// `Sphere::point_at` and `sphere_frame`, without trigonometry).
    #[inline]
    pub fn sphere_point_frame(&self, unit: &Unit) -> (Vec3, Mat3) {
        let g = &self.head;
        let [ca, sa, ce, se] = *unit;
        let n = (g.ref_dir * ca + g.side * sa) * ce + g.pole * se;
        let t1 = g.side * ca - g.ref_dir * sa;
        (g.center + n * g.radius, Mat3::from_cols(t1, n.cross(t1), n))
    }
}

#[cfg(test)]
mod tests {
    use super::fast_atan2;
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    /// Closed-form angles (axes, diagonals, 30°), the sign conventions of
    /// `atan2` in every quadrant, and a dense sweep of directions and
    /// magnitudes against the f64 libm value: within 3·10⁻⁷ rad (one f32
    /// ulp at π is 2.4·10⁻⁷).
    #[test]
    fn fast_atan2_matches_libm() {
        assert_eq!(fast_atan2(0.0, 1.0), 0.0);
        assert!((fast_atan2(1.0, 0.0) - FRAC_PI_2).abs() < 1e-7);
        assert!((fast_atan2(-1.0, 0.0) + FRAC_PI_2).abs() < 1e-7);
        assert!((fast_atan2(0.0, -1.0) - PI).abs() < 1e-7);
        assert!((fast_atan2(1.0, 1.0) - FRAC_PI_4).abs() < 1e-7);
        assert!((fast_atan2(-1.0, -1.0) + 3.0 * FRAC_PI_4).abs() < 2e-7);
        // tan 30° = 1/√3.
        assert!((fast_atan2(1.0, 3f32.sqrt()) - PI / 6.0).abs() < 1e-7);
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
        assert!(fast_atan2(f32::NAN, 1.0).is_nan());
        let mut worst = 0.0f64;
        for k in 0..200_000 {
            let a = -PI + 2.0 * PI * (k as f32 + 0.5) / 200_000.0;
            for r in [1e-6f32, 0.03, 1.0, 250.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                let want = (y as f64).atan2(x as f64);
                worst = worst.max((fast_atan2(y, x) as f64 - want).abs());
            }
        }
        assert!(worst < 3e-7, "{worst}");
    }
}

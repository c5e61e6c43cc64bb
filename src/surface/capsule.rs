//! [`Capsule`]: a segment `ab` swept by a ball of radius `r` (limb and finger
//! bones), with cylindrical normalised coordinates that include the caps.
//!
//! # Parametrisation
//! The capsule carries an orthonormal frame: `axis` (unit, from `a` towards
//! `b`), `ref_dir` (unit, ⊥ `axis`) and `binormal = axis × ref_dir`. The
//! radial direction at angle `θ` is `ρ(θ) = cos θ · ref_dir + sin θ ·
//! binormal` (θ grows right-handedly about `axis`). With `L = |b − a|`, a
//! [`CapsuleCoords`] `{ t, theta, elevation }` names the surface point
//! - cylinder (`elevation = 0`): `a + t L axis + r ρ(θ)`, `t ∈ [0, 1]`;
//! - cap at `a` (`t = 0`, `elevation = φ ∈ (0, π/2]`): `a + r (cos φ ρ(θ) − sin φ axis)`;
//! - cap at `b` (`t = 1`, `elevation = φ ∈ (0, π/2]`): `b + r (cos φ ρ(θ) + sin φ axis)`.
//!
//! `elevation` is the angle from the cap's rim circle towards its pole, so
//! the three pieces meet continuously (`φ = 0` on a cap is the rim of the
//! cylinder) and `t`, `θ`, `φ` keep their anatomical meaning on a capsule
//! of any length and radius. Canonical coordinates (what
//! [`Capsule::project`](SurfacePrimitive::project) returns) have
//! `θ ∈ (−π, π]`, `elevation = 0` unless `t ∈ {0, 1}`, and `θ = 0` at the
//! two poles (`φ = π/2`) where the angle is undefined. [`Capsule::point_at`]
//! accepts any values: `t` is clamped to `[0, 1]`, `elevation` to `[0, π/2]`,
//! and a positive elevation picks the cap nearer to `t` (`t < 0.5` → the cap
//! at `a`).
//!
//! Because `ref_dir` is stored with the capsule and posed with it, `θ` is an
//! angle in the bone's frame: store the capsule in its bone's local frame
//! with `ref_dir` a fixed local direction (e.g. the bone's palm-facing axis)
//! and pose it with [`Capsule::transformed`].

use glam::{Affine3A, Vec3};
use serde::{Deserialize, Serialize};

use super::{perpendicular_unit, uniform_scale, Projection, SurfacePrimitive, TINY_LENGTH_SQUARED};

/// A capsule surface element with its reference frame (see the module docs).
///
/// Invariants (kept by the constructors): `axis` and `ref_dir` are unit and
/// orthogonal, `b = a + axis · length` with `length ≥ 0`, `radius ≥ 0`.
/// Serialised as `{ a, b, radius, axis, ref_dir }`; deserialising repairs
/// the invariants as [`Capsule::new`] does (the axis from `b − a` when it is
/// non-zero, else the stored one).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "CapsuleRepr", into = "CapsuleRepr")]
pub struct Capsule {
    a: Vec3,
    b: Vec3,
    radius: f32,
    axis: Vec3,
    ref_dir: Vec3,
}

/// Normalised coordinates on a [`Capsule`] (see the module docs for the
/// parametrisation and canonical form).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CapsuleCoords {
    /// Axial fraction along `ab`, in `[0, 1]`; 0 on the cap at `a`, 1 on the cap at `b`.
    pub t: f32,
    /// Angle around the axis from `ref_dir` towards `binormal`, radians, in `(−π, π]`.
    pub theta: f32,
    /// On a cap, the angle from the rim towards the pole, radians, in `[0, π/2]`; 0 on the cylinder.
    pub elevation: f32,
}

/// The serialised form of a [`Capsule`] (fields as stored, unchecked).
#[derive(Serialize, Deserialize)]
struct CapsuleRepr {
    a: Vec3,
    b: Vec3,
    radius: f32,
    axis: Vec3,
    ref_dir: Vec3,
}

impl From<CapsuleRepr> for Capsule {
    fn from(r: CapsuleRepr) -> Self {
        let d = r.b - r.a;
        let valid = r.radius >= 0.0
            && super::is_unit(r.axis)
            && super::is_unit(r.ref_dir)
            && r.axis.dot(r.ref_dir).abs() <= 1e-6
            && d.dot(r.axis) >= 0.0
            && (d - r.axis * d.dot(r.axis)).length_squared() <= 1e-12;
        if valid {
            // Already consistent (e.g. written by this crate): keep it bit for bit.
            return Capsule {
                a: r.a,
                b: r.b,
                radius: r.radius,
                axis: r.axis,
                ref_dir: r.ref_dir,
            };
        }
        let axis = if d.length_squared() > TINY_LENGTH_SQUARED {
            d
        } else {
            r.axis
        };
        Capsule::from_axis(r.a, axis, d.length(), r.radius, r.ref_dir)
    }
}

impl From<Capsule> for CapsuleRepr {
    fn from(c: Capsule) -> Self {
        Self {
            a: c.a,
            b: c.b,
            radius: c.radius,
            axis: c.axis,
            ref_dir: c.ref_dir,
        }
    }
}

/// Which piece of the capsule surface a projection lands on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Region {
    CapA,
    Side,
    CapB,
}

impl Capsule {
    /// A capsule from `a` to `b` with `radius` (metres) whose angle `θ = 0`
    /// points along `ref_hint` made perpendicular to the axis.
    ///
    /// If `ref_hint` is (nearly) parallel to the axis, a fixed perpendicular
    /// is used instead. If `a == b` (a sphere-like capsule) the axis is
    /// undefined and a fixed perpendicular of `ref_hint` is taken; use
    /// [`Capsule::from_axis`] to choose it. A negative or NaN radius becomes 0.
    #[inline]
    pub fn new(a: Vec3, b: Vec3, radius: f32, ref_hint: Vec3) -> Self {
        let d = b - a;
        let axis = if d.length_squared() > TINY_LENGTH_SQUARED {
            d.normalize()
        } else {
            ref_hint
                .try_normalize()
                .unwrap_or(Vec3::X)
                .any_orthonormal_vector()
        };
        let length = d.length();
        Self::from_axis(a, axis, length, radius, ref_hint)
    }

    /// A capsule starting at `a`, going `length` metres along `axis`, with
    /// `radius` and reference direction `ref_hint` (made perpendicular to
    /// the axis). Keeps a defined axis even when `length = 0`. A zero or
    /// non-finite `axis` becomes `+Y`; negative or NaN `length`/`radius` become 0.
    #[inline]
    pub fn from_axis(a: Vec3, axis: Vec3, length: f32, radius: f32, ref_hint: Vec3) -> Self {
        let axis = axis.try_normalize().unwrap_or(Vec3::Y);
        let length = length.max(0.0);
        Self {
            a,
            b: a + axis * length,
            radius: radius.max(0.0),
            axis,
            ref_dir: perpendicular_unit(ref_hint, axis),
        }
    }

    /// Start of the axis segment (centre of the cap with `t = 0`), metres.
    #[inline]
    pub fn a(&self) -> Vec3 {
        self.a
    }
    /// End of the axis segment (centre of the cap with `t = 1`), metres.
    #[inline]
    pub fn b(&self) -> Vec3 {
        self.b
    }
    /// Radius, metres.
    #[inline]
    pub fn radius(&self) -> f32 {
        self.radius
    }
    /// Unit axis direction from `a` towards `b`.
    #[inline]
    pub fn axis(&self) -> Vec3 {
        self.axis
    }
    /// Unit reference direction (`θ = 0`), perpendicular to the axis.
    #[inline]
    pub fn ref_dir(&self) -> Vec3 {
        self.ref_dir
    }
    /// `axis × ref_dir`: the direction of `θ = π/2`.
    #[inline]
    pub fn binormal(&self) -> Vec3 {
        self.axis.cross(self.ref_dir)
    }
    /// Segment length `|b − a|`, metres.
    #[inline]
    pub fn length(&self) -> f32 {
        (self.b - self.a).dot(self.axis).max(0.0)
    }

    /// The capsule posed by `world_from_bone`.
    ///
    /// The endpoints are transformed as points, `axis` and `ref_dir` as
    /// vectors (then re-normalised and re-orthogonalised), and the radius is
    /// multiplied by the transform's uniform scale (`cbrt |det|`). Exact for
    /// rigid motions and uniform scales; a non-uniform scale does not map a
    /// capsule to a capsule and gives a mean radius. A reflection (negative
    /// determinant) reverses the sense of `θ` relative to the geometry.
    #[inline]
    pub fn transformed(&self, world_from_bone: &Affine3A) -> Self {
        let a = world_from_bone.transform_point3(self.a);
        let b = world_from_bone.transform_point3(self.b);
        let axis = world_from_bone
            .transform_vector3(self.axis)
            .try_normalize()
            .unwrap_or(self.axis);
        let ref_dir = perpendicular_unit(world_from_bone.transform_vector3(self.ref_dir), axis);
        Self {
            a,
            b,
            radius: self.radius * uniform_scale(world_from_bone),
            axis,
            ref_dir,
        }
    }

    /// Unit radial direction `ρ(θ) = cos θ · ref_dir + sin θ · binormal`.
    #[inline]
    fn radial(&self, theta: f32) -> Vec3 {
        let (s, c) = theta.sin_cos();
        self.ref_dir * c + self.binormal() * s
    }

    /// Closest point of the axis segment to `p`, its axial coordinate
    /// `s = (p − a) · axis` (unclamped) and the region of the surface.
    #[inline]
    fn segment_foot(&self, p: Vec3) -> (Vec3, f32, Region) {
        let s = (p - self.a).dot(self.axis);
        let length = self.length();
        if s <= 0.0 {
            (self.a, s, Region::CapA)
        } else if s >= length {
            (self.b, s, Region::CapB)
        } else {
            (self.a + self.axis * s, s, Region::Side)
        }
    }

    /// Angle of a vector around the axis (its component along the axis is
    /// ignored), 0 when it is (nearly) parallel to the axis.
    #[inline]
    fn angle_of(&self, d: Vec3) -> f32 {
        let x = d.dot(self.ref_dir);
        let y = d.dot(self.binormal());
        if x * x + y * y > TINY_LENGTH_SQUARED {
            y.atan2(x)
        } else {
            0.0
        }
    }
}

impl SurfacePrimitive for Capsule {
    type Coords = CapsuleCoords;

    /// Closest point of the capsule surface to `p`, from outside or inside.
    ///
    /// The closest point of the axis segment is found; the surface point is
    /// `radius` away from it towards `p`. Points on the axis segment
    /// (distance below about 10⁻⁸ m, where every direction is equally close)
    /// project along `ref_dir`: `θ = 0`, `elevation = 0`. The normal is the
    /// unit direction from the segment to the surface point; the signed
    /// distance is `|p − segment| − radius` (negative inside).
    #[inline]
    fn project(&self, p: Vec3) -> Projection<CapsuleCoords> {
        let (foot, s, region) = self.segment_foot(p);
        let d = p - foot;
        let h = d.dot(self.axis);
        let (normal, dist, coords) = match region {
            Region::Side => {
                let radial = d - self.axis * h;
                let len2 = radial.length_squared();
                let t = (s / self.length()).clamp(0.0, 1.0);
                if len2 > TINY_LENGTH_SQUARED {
                    let len = len2.sqrt();
                    (
                        radial / len,
                        len,
                        CapsuleCoords {
                            t,
                            theta: self.angle_of(radial),
                            elevation: 0.0,
                        },
                    )
                } else {
                    (
                        self.ref_dir,
                        0.0,
                        CapsuleCoords {
                            t,
                            theta: 0.0,
                            elevation: 0.0,
                        },
                    )
                }
            }
            Region::CapA | Region::CapB => {
                let t = if region == Region::CapA { 0.0 } else { 1.0 };
                let len2 = d.length_squared();
                if len2 > TINY_LENGTH_SQUARED {
                    let len = len2.sqrt();
                    let radial_len = (d - self.axis * h).length();
                    // Height above the rim plane, towards the pole of this cap.
                    let up = if region == Region::CapA { -h } else { h };
                    let elevation = up.max(0.0).atan2(radial_len);
                    (
                        d / len,
                        len,
                        CapsuleCoords {
                            t,
                            theta: self.angle_of(d),
                            elevation,
                        },
                    )
                } else {
                    (
                        self.ref_dir,
                        0.0,
                        CapsuleCoords {
                            t,
                            theta: 0.0,
                            elevation: 0.0,
                        },
                    )
                }
            }
        };
        Projection {
            point: foot + normal * self.radius,
            coords,
            normal,
            signed_distance: dist - self.radius,
        }
    }

    /// The surface point at `c` (see the module docs); non-canonical inputs
    /// are clamped as documented there. Exact inverse of `project` on
    /// canonical coordinates, away from the poles' undefined `θ`.
    #[inline]
    fn point_at(&self, c: &CapsuleCoords) -> Vec3 {
        let e = c.elevation.clamp(0.0, std::f32::consts::FRAC_PI_2);
        if e > 0.0 {
            let center = if c.t < 0.5 { self.a } else { self.b };
            center + self.normal_at(c) * self.radius
        } else {
            self.a
                + self.axis * (self.length() * c.t.clamp(0.0, 1.0))
                + self.radial(c.theta) * self.radius
        }
    }

    /// Unit outward normal at `c`: `ρ(θ)` on the cylinder, tilted by the
    /// elevation towards `−axis` on the cap at `a` and `+axis` on the cap at `b`.
    #[inline]
    fn normal_at(&self, c: &CapsuleCoords) -> Vec3 {
        let e = c.elevation.clamp(0.0, std::f32::consts::FRAC_PI_2);
        let radial = self.radial(c.theta);
        if e > 0.0 {
            let (se, ce) = e.sin_cos();
            let pole = if c.t < 0.5 { -self.axis } else { self.axis };
            radial * ce + pole * se
        } else {
            radial
        }
    }

    /// `|p − closest point of ab| − radius`, metres.
    #[inline]
    fn signed_distance(&self, p: Vec3) -> f32 {
        let s = (p - self.a).dot(self.axis).clamp(0.0, self.length());
        (p - (self.a + self.axis * s)).length() - self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::*;
    use super::*;
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

    /// Axis +Y from the origin, length 2, radius 0.5, θ = 0 along +X, so the
    /// binormal (θ = π/2) is Y × X = −Z.
    fn y_capsule() -> Capsule {
        Capsule::new(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0), 0.5, Vec3::X)
    }

    fn random_capsule(rng: &mut Rng) -> Capsule {
        let a = rng.vec3(-1.0, 1.0);
        let len = rng.range(0.0, 1.5);
        Capsule::from_axis(
            a,
            rng.unit_vec3(),
            len,
            rng.range(0.05, 0.5),
            rng.unit_vec3(),
        )
    }

    /// Canonical coordinates: a third on the cylinder, a third on each cap,
    /// with a few exact poles and rims.
    fn random_coords(rng: &mut Rng) -> CapsuleCoords {
        let theta = rng.range(-PI, PI);
        match rng.next_u64() % 8 {
            0..=2 => CapsuleCoords {
                t: rng.f32(),
                theta,
                elevation: 0.0,
            },
            3 | 4 => CapsuleCoords {
                t: 0.0,
                theta,
                elevation: rng.range(0.0, FRAC_PI_2),
            },
            5 | 6 => CapsuleCoords {
                t: 1.0,
                theta,
                elevation: rng.range(0.0, FRAC_PI_2),
            },
            _ => CapsuleCoords {
                t: (rng.next_u64() % 2) as f32,
                theta: 0.0,
                elevation: FRAC_PI_2,
            },
        }
    }

    /// Compares canonical coordinates; θ only where it is defined (tolerance
    /// grows as 1/cos φ towards a pole, since the circle there shrinks).
    #[track_caller]
    fn assert_coords_close(a: CapsuleCoords, b: CapsuleCoords, tol: f32) {
        assert_near(a.t, b.t, tol);
        assert_near(a.elevation, b.elevation, tol);
        let c = a.elevation.cos();
        if c > 1e-2 {
            assert!(
                angle_diff(a.theta, b.theta).abs() <= tol / c,
                "{a:?} vs {b:?}"
            );
        }
    }

    /// Hand-worked cases on the +Y capsule: the projection is `radius` from
    /// the nearest axis point towards the query.
    #[test]
    fn closed_form_cases() {
        let c = y_capsule();
        assert_close(c.binormal(), -Vec3::Z, 1e-7);
        let s2 = 2f32.sqrt();
        #[rustfmt::skip]
        let cases = [
            // Beside the middle along +X: θ = 0, t = 0.5, 2 − 0.5 away.
            (Vec3::new(2.0, 1.0, 0.0), Vec3::new(0.5, 1.0, 0.0), CapsuleCoords { t: 0.5, theta: 0.0, elevation: 0.0 }, 1.5),
            // Along −Z = binormal: θ = π/2.
            (Vec3::new(0.0, 1.0, -3.0), Vec3::new(0.0, 1.0, -0.5), CapsuleCoords { t: 0.5, theta: FRAC_PI_2, elevation: 0.0 }, 2.5),
            // Above b on the axis: the pole of cap b, θ reported 0.
            (Vec3::new(0.0, 5.0, 0.0), Vec3::new(0.0, 2.5, 0.0), CapsuleCoords { t: 1.0, theta: 0.0, elevation: FRAC_PI_2 }, 2.5),
            // Below-right of a at 45°: cap a, elevation π/4, distance √2 − 0.5.
            (Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.5 / s2, -0.5 / s2, 0.0), CapsuleCoords { t: 0.0, theta: 0.0, elevation: FRAC_PI_4 }, s2 - 0.5),
            // On the axis inside: along ref_dir (documented), depth −radius.
            (Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.5, 1.0, 0.0), CapsuleCoords { t: 0.5, theta: 0.0, elevation: 0.0 }, -0.5),
            // Inside, 0.2 from the axis along −X: θ = π, depth 0.2 − 0.5.
            (Vec3::new(-0.2, 0.5, 0.0), Vec3::new(-0.5, 0.5, 0.0), CapsuleCoords { t: 0.25, theta: PI, elevation: 0.0 }, -0.3),
        ];
        for (p, x, coords, sd) in cases {
            let q = c.project(p);
            assert_close(q.point, x, 1e-6);
            assert_coords_close(q.coords, coords, 1e-6);
            assert_near(q.signed_distance, sd, 1e-6);
            assert_near(c.signed_distance(p), sd, 1e-6);
            assert_close(c.point_at(&q.coords), x, 1e-6);
        }
    }

    /// The projection is no farther than any of ~25k surface samples built
    /// from the capsule's definition (cylinder grid + two hemisphere grids),
    /// lies on the surface (radius from the segment), and is within one grid
    /// spacing of the best sample.
    #[test]
    fn projection_beats_brute_force_sampling() {
        let mut rng = Rng::new(21);
        let (nt, nth, ne) = (60, 120, 40);
        for _ in 0..5 {
            let cap = random_capsule(&mut rng);
            let (a, b, r, ax) = (cap.a(), cap.b(), cap.radius(), cap.axis());
            let (u, v) = (cap.ref_dir(), cap.binormal());
            let mut samples = Vec::new();
            for j in 0..nth {
                let th = TAU * j as f32 / nth as f32;
                let rho = u * th.cos() + v * th.sin();
                for i in 0..=nt {
                    samples.push(a.lerp(b, i as f32 / nt as f32) + rho * r);
                }
                for k in 0..=ne {
                    let e = FRAC_PI_2 * k as f32 / ne as f32;
                    samples.push(a + (rho * e.cos() - ax * e.sin()) * r);
                    samples.push(b + (rho * e.cos() + ax * e.sin()) * r);
                }
            }
            let spacing =
                cap.length() / nt as f32 + r * TAU / nth as f32 + r * FRAC_PI_2 / ne as f32;
            for _ in 0..40 {
                let p = rng.vec3(-2.0, 2.0);
                let q = cap.project(p);
                let d = (p - q.point).length();
                let best = samples
                    .iter()
                    .map(|s| (p - *s).length())
                    .fold(f32::INFINITY, f32::min);
                assert!(d <= best + 1e-5, "projection {d} worse than sample {best}");
                assert!(
                    best - d <= spacing,
                    "projection {d} suspiciously better than {best}"
                );
                assert_near(cap.signed_distance(q.point), 0.0, 1e-5);
                assert_near(q.signed_distance.abs(), d, 1e-5);
            }
        }
    }

    /// Normalised → point → normalised over cylinder, both caps, rims and
    /// poles, on random capsules including zero-length ones.
    #[test]
    fn coords_round_trip() {
        let mut rng = Rng::new(22);
        for _ in 0..5000 {
            let cap = random_capsule(&mut rng);
            let c = random_coords(&mut rng);
            let x = cap.point_at(&c);
            let q = cap.project(x);
            assert_close(q.point, x, 2e-6);
            assert_near(q.signed_distance, 0.0, 2e-6);
            if cap.length() < 1e-3 && c.elevation < 1e-3 {
                // Sphere-like capsule at its equator: t (which cap) is not
                // recoverable from the point, only the point is.
                continue;
            }
            assert_coords_close(q.coords, c, 2e-4);
            assert_close(q.normal, cap.normal_at(&c), 1e-4);
        }
    }

    /// Point → normalised → point gives back the projection.
    #[test]
    fn point_round_trip() {
        let mut rng = Rng::new(23);
        for _ in 0..5000 {
            let cap = random_capsule(&mut rng);
            let p = rng.vec3(-2.0, 2.0);
            let q = cap.project(p);
            assert_close(cap.point_at(&q.coords), q.point, 2e-6);
            assert_close(cap.normal_at(&q.coords), q.normal, 1e-5);
        }
    }

    /// Transposition onto a longer, thicker, displaced and rotated capsule:
    /// the same (t, θ, φ) land at the same axial fraction and angle measured
    /// independently in the target's own frame, on its surface.
    #[test]
    fn transposition_keeps_fraction_and_angle() {
        let mut rng = Rng::new(24);
        let src = y_capsule();
        let dst = Capsule::new(Vec3::ZERO, Vec3::new(0.0, 3.0, 0.0), 0.8, Vec3::X)
            .transformed(&rng.rigid());
        for _ in 0..2000 {
            let c = random_coords(&mut rng);
            let x = dst.point_at(&src.project(src.point_at(&c)).coords);
            let rel = x - dst.a();
            let along = rel.dot(dst.axis());
            let radial = rel - dst.axis() * along;
            assert_near(dst.signed_distance(x), 0.0, 1e-5);
            if c.elevation == 0.0 {
                // Cylinder: t = (x − a)·axis / L, θ = atan2(·binormal, ·ref).
                assert_near(along / dst.length(), c.t, 1e-5);
                assert_near(radial.length(), dst.radius(), 1e-5);
            } else {
                // Cap: the point sits at elevation φ beyond the right end.
                let h = if c.t < 0.5 {
                    -along
                } else {
                    along - dst.length()
                };
                assert_near(h, dst.radius() * c.elevation.sin(), 1e-5);
            }
            if c.elevation.cos() > 1e-2 {
                let th = radial.dot(dst.binormal()).atan2(radial.dot(dst.ref_dir()));
                assert!(angle_diff(th, c.theta).abs() < 1e-4 / c.elevation.cos());
            }
        }
    }

    /// Inside points have negative signed distance, outside positive; the
    /// normal is unit and points from the projection towards outside points.
    #[test]
    fn signed_distance_and_normals() {
        let mut rng = Rng::new(25);
        for _ in 0..3000 {
            let cap = random_capsule(&mut rng);
            let x = cap.point_at(&random_coords(&mut rng));
            let n = cap.normal_at(&random_coords(&mut rng));
            assert_near(n.length(), 1.0, 1e-5);
            let p = rng.vec3(-2.0, 2.0);
            let q = cap.project(p);
            assert_near(q.normal.length(), 1.0, 1e-5);
            // The cheap path agrees with the projection's distance.
            assert_near(cap.signed_distance(p), q.signed_distance, 1e-6);
            if q.signed_distance > 0.0 {
                assert!(q.normal.dot(p - q.point) >= 0.0);
                assert_close(q.direction_to(p), q.normal, 1e-4);
            }
            let f = rng.range(0.0, 0.95);
            let inside = cap.a().lerp(cap.b(), rng.f32());
            let sd_in = cap.signed_distance(inside + cap.ref_dir() * cap.radius() * f);
            assert!(sd_in < 0.0, "{sd_in}");
            assert!(cap.signed_distance(x + cap.project(x).normal * 0.01) > 0.0);
        }
    }

    /// Sweeps across the cylinder/cap boundary. Outside, the projection onto
    /// the (convex) solid is 1-Lipschitz, so a step δ moves it by ≤ δ. Inside
    /// at distance ρ from the axis it moves by ≤ δ r/ρ (here ρ = r/2: 2δ).
    /// The coordinates move continuously too: |Δt|·L + r|Δφ| ≤ the same bound.
    #[test]
    fn continuity_across_cap_boundary() {
        let c = y_capsule();
        let steps = 20_000;
        for (from, to, lipschitz) in [
            (Vec3::new(1.0, 0.6, 0.3), Vec3::new(1.0, -0.6, 0.3), 1.0),
            (Vec3::new(0.9, 2.5, -0.4), Vec3::new(0.9, 1.5, -0.4), 1.0),
            (Vec3::new(0.25, 0.3, 0.0), Vec3::new(0.25, -0.1, 0.0), 2.0),
        ] {
            let delta = (to - from).length() / steps as f32;
            let mut prev = c.project(from);
            for k in 1..=steps {
                let p = from.lerp(to, k as f32 / steps as f32);
                let q = c.project(p);
                let bound = lipschitz * delta * 1.01 + 1e-6;
                assert!((q.point - prev.point).length() <= bound, "jump at {p}");
                let dc = (q.coords.t - prev.coords.t).abs() * c.length()
                    + c.radius() * (q.coords.elevation - prev.coords.elevation).abs();
                assert!(dc <= 2.0 * bound + 1e-5, "coords jump at {p}: {dc}");
                prev = q;
            }
        }
    }

    /// Projection commutes with rigid motions, coordinates included (θ is
    /// measured in the bone frame that moves with the capsule).
    #[test]
    fn invariant_under_rigid_transforms() {
        let mut rng = Rng::new(26);
        for _ in 0..2000 {
            let cap = random_capsule(&mut rng);
            let m = rng.rigid();
            let p = rng.vec3(-2.0, 2.0);
            let q = cap.project(p);
            let qw = cap.transformed(&m).project(m.transform_point3(p));
            assert_close(qw.point, m.transform_point3(q.point), 2e-5);
            assert_close(qw.normal, m.transform_vector3(q.normal), 1e-4);
            assert_near(qw.signed_distance, q.signed_distance, 2e-5);
            if q.signed_distance.abs() > 1e-3 {
                assert_coords_close(qw.coords, q.coords, 1e-3);
            }
        }
        // A uniform scale by 2 doubles the radius and the distances.
        let s = Affine3A::from_scale(Vec3::splat(2.0));
        let c2 = y_capsule().transformed(&s);
        assert_near(c2.radius(), 1.0, 1e-6);
        assert_near(c2.signed_distance(Vec3::new(4.0, 2.0, 0.0)), 3.0, 1e-6);
    }

    /// JSON round trip is exact; a hand-edited file with a non-unit,
    /// non-perpendicular reference direction is repaired on load.
    #[test]
    fn serde_round_trip_and_repair() {
        let mut rng = Rng::new(27);
        for _ in 0..100 {
            let c = random_capsule(&mut rng).transformed(&rng.rigid());
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(serde_json::from_str::<Capsule>(&json).unwrap(), c);
        }
        let edited = r#"{"a":[0,0,0],"b":[0,2,0],"radius":0.5,"axis":[1,0,0],"ref_dir":[2,1,0]}"#;
        let e: Capsule = serde_json::from_str(edited).unwrap();
        assert_close(e.axis(), Vec3::Y, 1e-7);
        assert_close(e.ref_dir(), Vec3::X, 1e-7);
        assert_near(e.length(), 2.0, 1e-7);
    }

    /// Degenerate inputs stay finite: a zero-length capsule is a sphere (its
    /// hemispheres split by the stored axis), points on the axis and at the
    /// endpoints use ref_dir, a zero radius is the bare segment.
    #[test]
    fn degenerate_inputs_are_finite() {
        let ball = Capsule::new(Vec3::ONE, Vec3::ONE, 0.5, Vec3::Z);
        assert_eq!(ball.length(), 0.0);
        assert_near(ball.axis().dot(ball.ref_dir()), 0.0, 1e-6);
        let q = ball.project(Vec3::new(1.0, 1.0, 4.0));
        assert_close(q.point, Vec3::new(1.0, 1.0, 1.5), 1e-6);
        assert_near(q.signed_distance, 2.5, 1e-6);
        let q = ball.project(Vec3::ONE);
        assert_close(q.point, Vec3::ONE + ball.ref_dir() * 0.5, 1e-6);
        assert_near(q.signed_distance, -0.5, 1e-6);
        assert_eq!(
            q.coords,
            CapsuleCoords {
                t: 0.0,
                theta: 0.0,
                elevation: 0.0
            }
        );

        let c = y_capsule();
        for p in [
            Vec3::ZERO,
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.0, 1.3, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
        ] {
            let q = c.project(p);
            assert!(q.point.is_finite() && q.normal.is_finite() && q.signed_distance.is_finite());
            assert!(
                q.coords.t.is_finite()
                    && q.coords.theta.is_finite()
                    && q.coords.elevation.is_finite()
            );
            assert_near(c.signed_distance(q.point), 0.0, 1e-6);
        }
        let seg = Capsule::new(Vec3::ZERO, Vec3::X, -1.0, Vec3::Y);
        assert_eq!(seg.radius(), 0.0);
        assert_close(
            seg.project(Vec3::new(0.5, 2.0, 0.0)).point,
            Vec3::new(0.5, 0.0, 0.0),
            1e-6,
        );
        // Reference hint parallel to the axis and NaN radius.
        let odd = Capsule::new(Vec3::ZERO, Vec3::Y, f32::NAN, Vec3::Y);
        assert!(odd.ref_dir().is_finite() && odd.radius() == 0.0);
        assert_near(odd.ref_dir().dot(Vec3::Y), 0.0, 1e-6);
    }
}

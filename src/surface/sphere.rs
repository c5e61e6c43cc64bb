//! [`Sphere`]: the head element, with spherical normalised coordinates
//! (azimuth, elevation) in its own frame.
//!
//! # Parametrisation
//! The sphere carries an orthonormal frame: `pole` (unit, elevation +π/2;
//! the head's up), `ref_dir` (unit, ⊥ `pole`, azimuth 0 on the equator; the
//! head's forward) and `side = pole × ref_dir` (azimuth +π/2). The point at
//! [`SphereCoords`] `{ azimuth: θ, elevation: φ }` is
//! `center + r (cos φ (cos θ ref_dir + sin θ side) + sin φ pole)`,
//! with `θ ∈ (−π, π]` and `φ ∈ [−π/2, π/2]`. At the poles (`|φ| = π/2`) the
//! azimuth is undefined and reported as 0. With the defaults of
//! [`Sphere::new`] (`pole = +Y`, `ref_dir = +Z`), `side = +X`.

use glam::{Affine3A, Vec3};
use serde::{Deserialize, Serialize};

use super::{perpendicular_unit, uniform_scale, Projection, SurfacePrimitive, TINY_LENGTH_SQUARED};

/// A sphere surface element with its frame (see the module docs).
///
/// Invariants (kept by the constructors): `pole` and `ref_dir` are unit and
/// orthogonal, `radius ≥ 0`. Serialised as `{ center, radius, pole,
/// ref_dir }`; deserialising repairs the invariants as
/// [`Sphere::with_frame`] does.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "SphereRepr", into = "SphereRepr")]
pub struct Sphere {
    center: Vec3,
    radius: f32,
    pole: Vec3,
    ref_dir: Vec3,
}

/// The serialised form of a [`Sphere`] (fields as stored, unchecked).
#[derive(Serialize, Deserialize)]
struct SphereRepr {
    center: Vec3,
    radius: f32,
    pole: Vec3,
    ref_dir: Vec3,
}

impl From<SphereRepr> for Sphere {
    fn from(r: SphereRepr) -> Self {
        let valid = r.radius >= 0.0
            && super::is_unit(r.pole)
            && super::is_unit(r.ref_dir)
            && r.pole.dot(r.ref_dir).abs() <= 1e-6;
        if valid {
            // Already consistent (e.g. written by this crate): keep it bit for bit.
            return Sphere {
                center: r.center,
                radius: r.radius,
                pole: r.pole,
                ref_dir: r.ref_dir,
            };
        }
        Sphere::with_frame(r.center, r.radius, r.pole, r.ref_dir)
    }
}

impl From<Sphere> for SphereRepr {
    fn from(s: Sphere) -> Self {
        Self {
            center: s.center,
            radius: s.radius,
            pole: s.pole,
            ref_dir: s.ref_dir,
        }
    }
}

/// Normalised coordinates on a [`Sphere`]: two angles in its frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SphereCoords {
    /// Angle around `pole` from `ref_dir` towards `side`, radians, in `(−π, π]`.
    pub azimuth: f32,
    /// Angle from the equator towards `pole`, radians, in `[−π/2, π/2]`.
    pub elevation: f32,
}

impl Sphere {
    /// A sphere at `center` with `radius` (metres), pole `+Y` and reference
    /// direction `+Z`. A negative or NaN radius becomes 0.
    #[inline]
    pub fn new(center: Vec3, radius: f32) -> Self {
        Self::with_frame(center, radius, Vec3::Y, Vec3::Z)
    }

    /// A sphere with an explicit frame: `pole_hint` is normalised (`+Y` if
    /// zero or not finite), `ref_hint` is made perpendicular to it (a fixed
    /// perpendicular if parallel). A negative or NaN radius becomes 0.
    #[inline]
    pub fn with_frame(center: Vec3, radius: f32, pole_hint: Vec3, ref_hint: Vec3) -> Self {
        let pole = pole_hint.try_normalize().unwrap_or(Vec3::Y);
        Self {
            center,
            radius: radius.max(0.0),
            pole,
            ref_dir: perpendicular_unit(ref_hint, pole),
        }
    }

    /// Centre, metres.
    #[inline]
    pub fn center(&self) -> Vec3 {
        self.center
    }
    /// Radius, metres.
    #[inline]
    pub fn radius(&self) -> f32 {
        self.radius
    }
    /// Unit pole direction (elevation +π/2).
    #[inline]
    pub fn pole(&self) -> Vec3 {
        self.pole
    }
    /// Unit reference direction (azimuth 0, elevation 0).
    #[inline]
    pub fn ref_dir(&self) -> Vec3 {
        self.ref_dir
    }
    /// `pole × ref_dir`: the direction of azimuth +π/2 on the equator.
    #[inline]
    pub fn side(&self) -> Vec3 {
        self.pole.cross(self.ref_dir)
    }

    /// The sphere posed by `world_from_bone`: the centre as a point, the
    /// frame as vectors (re-orthonormalised), the radius times the uniform
    /// scale `cbrt |det|`. Exact for rigid motions and uniform scales; a
    /// reflection reverses the sense of the azimuth.
    #[inline]
    pub fn transformed(&self, world_from_bone: &Affine3A) -> Self {
        let pole = world_from_bone
            .transform_vector3(self.pole)
            .try_normalize()
            .unwrap_or(self.pole);
        Self {
            center: world_from_bone.transform_point3(self.center),
            radius: self.radius * uniform_scale(world_from_bone),
            pole,
            ref_dir: perpendicular_unit(world_from_bone.transform_vector3(self.ref_dir), pole),
        }
    }
}

impl SurfacePrimitive for Sphere {
    type Coords = SphereCoords;

    /// Closest point of the sphere to `p`: `radius` from the centre towards
    /// `p`. At the centre (closer than about 10⁻⁸ m) every point is equally
    /// close and `ref_dir` is used (azimuth 0, elevation 0). Signed distance
    /// `|p − center| − radius`.
    #[inline]
    fn project(&self, p: Vec3) -> Projection<SphereCoords> {
        let d = p - self.center;
        let len2 = d.length_squared();
        let (normal, dist, coords) = if len2 > TINY_LENGTH_SQUARED {
            let len = len2.sqrt();
            let x = d.dot(self.ref_dir);
            let z = d.dot(self.side());
            let y = d.dot(self.pole);
            let horizontal2 = x * x + z * z;
            let azimuth = if horizontal2 > TINY_LENGTH_SQUARED {
                z.atan2(x)
            } else {
                0.0
            };
            (
                d / len,
                len,
                SphereCoords {
                    azimuth,
                    elevation: y.atan2(horizontal2.sqrt()),
                },
            )
        } else {
            (
                self.ref_dir,
                0.0,
                SphereCoords {
                    azimuth: 0.0,
                    elevation: 0.0,
                },
            )
        };
        Projection {
            point: self.center + normal * self.radius,
            coords,
            normal,
            signed_distance: dist - self.radius,
        }
    }

    /// `center + radius · normal_at(c)`; any angles are accepted (elevation
    /// is clamped to `[−π/2, π/2]`).
    #[inline]
    fn point_at(&self, c: &SphereCoords) -> Vec3 {
        self.center + self.normal_at(c) * self.radius
    }

    /// `cos φ (cos θ ref_dir + sin θ side) + sin φ pole` (unit).
    #[inline]
    fn normal_at(&self, c: &SphereCoords) -> Vec3 {
        let e = c
            .elevation
            .clamp(-std::f32::consts::FRAC_PI_2, std::f32::consts::FRAC_PI_2);
        let (sa, ca) = c.azimuth.sin_cos();
        let (se, ce) = e.sin_cos();
        (self.ref_dir * ca + self.side() * sa) * ce + self.pole * se
    }

    #[inline]
    fn signed_distance(&self, p: Vec3) -> f32 {
        (p - self.center).length() - self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::*;
    use super::*;
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn random_sphere(rng: &mut Rng) -> Sphere {
        Sphere::with_frame(
            rng.vec3(-1.0, 1.0),
            rng.range(0.05, 0.5),
            rng.unit_vec3(),
            rng.unit_vec3(),
        )
    }

    /// Random angles, with exact poles, equator and the azimuth seam ±π.
    fn random_coords(rng: &mut Rng) -> SphereCoords {
        match rng.next_u64() % 10 {
            0 => SphereCoords {
                azimuth: 0.0,
                elevation: FRAC_PI_2,
            },
            1 => SphereCoords {
                azimuth: 0.0,
                elevation: -FRAC_PI_2,
            },
            2 => SphereCoords {
                azimuth: PI,
                elevation: rng.range(-FRAC_PI_2, FRAC_PI_2),
            },
            3 => SphereCoords {
                azimuth: rng.range(-PI, PI),
                elevation: 0.0,
            },
            // Uniform on the sphere: elevation = asin(uniform).
            _ => SphereCoords {
                azimuth: rng.range(-PI, PI),
                elevation: rng.range(-1.0, 1.0).asin(),
            },
        }
    }

    #[track_caller]
    fn assert_coords_close(a: SphereCoords, b: SphereCoords, tol: f32) {
        assert_near(a.elevation, b.elevation, tol);
        let c = a.elevation.cos();
        if c > 1e-2 {
            assert!(
                angle_diff(a.azimuth, b.azimuth).abs() <= tol / c,
                "{a:?} vs {b:?}"
            );
        }
    }

    /// With the default head frame (up +Y, forward +Z, side +X): forward is
    /// (0, 0), +X is azimuth π/2, up is the pole; the projection is `radius`
    /// from the centre towards the query.
    #[test]
    fn closed_form_cases() {
        let s = Sphere::new(Vec3::new(0.0, 1.6, 0.0), 0.1);
        assert_close(s.side(), Vec3::X, 1e-7);
        let cases = [
            (
                Vec3::new(0.0, 1.6, 1.0),
                Vec3::new(0.0, 1.6, 0.1),
                SphereCoords {
                    azimuth: 0.0,
                    elevation: 0.0,
                },
                0.9,
            ),
            (
                Vec3::new(2.0, 1.6, 0.0),
                Vec3::new(0.1, 1.6, 0.0),
                SphereCoords {
                    azimuth: FRAC_PI_2,
                    elevation: 0.0,
                },
                1.9,
            ),
            (
                Vec3::new(0.0, 3.0, 0.0),
                Vec3::new(0.0, 1.7, 0.0),
                SphereCoords {
                    azimuth: 0.0,
                    elevation: FRAC_PI_2,
                },
                1.3,
            ),
            // Behind and 45° down: azimuth π, elevation −π/4.
            (
                Vec3::new(0.0, 1.55, -0.05),
                Vec3::new(0.0, 1.6 - 0.1 / 2f32.sqrt(), -0.1 / 2f32.sqrt()),
                SphereCoords {
                    azimuth: PI,
                    elevation: -FRAC_PI_4,
                },
                0.05 * 2f32.sqrt() - 0.1,
            ),
        ];
        for (p, x, coords, sd) in cases {
            let q = s.project(p);
            assert_close(q.point, x, 1e-6);
            assert_coords_close(q.coords, coords, 1e-5);
            assert_near(q.signed_distance, sd, 1e-6);
            assert_close(s.point_at(&coords), x, 1e-6);
        }
    }

    /// The projection is no farther than any of ~20k samples on a
    /// latitude/longitude grid (built directly from the frame) and lies on
    /// the sphere.
    #[test]
    fn projection_beats_brute_force_sampling() {
        let mut rng = Rng::new(31);
        let (na, ne) = (200, 100);
        for _ in 0..5 {
            let s = random_sphere(&mut rng);
            let mut samples = Vec::new();
            for i in 0..na {
                let az = 2.0 * PI * i as f32 / na as f32;
                for j in 0..=ne {
                    let el = -FRAC_PI_2 + PI * j as f32 / ne as f32;
                    let dir = (s.ref_dir() * az.cos() + s.side() * az.sin()) * el.cos()
                        + s.pole() * el.sin();
                    samples.push(s.center() + dir * s.radius());
                }
            }
            let spacing = s.radius() * (2.0 * PI / na as f32 + PI / ne as f32);
            for _ in 0..40 {
                let p = rng.vec3(-2.0, 2.0);
                let q = s.project(p);
                let d = (p - q.point).length();
                let best = samples
                    .iter()
                    .map(|x| (p - *x).length())
                    .fold(f32::INFINITY, f32::min);
                assert!(d <= best + 1e-5, "projection {d} worse than sample {best}");
                assert!(best - d <= spacing);
                assert_near((q.point - s.center()).length(), s.radius(), 1e-5);
            }
        }
    }

    /// Angles → point → angles, poles included (where only the point is
    /// compared, the azimuth being undefined).
    #[test]
    fn coords_round_trip() {
        let mut rng = Rng::new(32);
        for _ in 0..5000 {
            let s = random_sphere(&mut rng);
            let c = random_coords(&mut rng);
            let x = s.point_at(&c);
            let q = s.project(x);
            assert_close(q.point, x, 2e-6);
            assert_coords_close(q.coords, c, 2e-4);
            assert_close(s.normal_at(&q.coords), s.normal_at(&c), 1e-4);
        }
    }

    /// Point → angles → point gives back the projection.
    #[test]
    fn point_round_trip() {
        let mut rng = Rng::new(33);
        for _ in 0..5000 {
            let s = random_sphere(&mut rng);
            let p = rng.vec3(-2.0, 2.0);
            let q = s.project(p);
            assert_close(s.point_at(&q.coords), q.point, 2e-6);
        }
    }

    /// The same angles on a bigger, moved, rotated head land at the same
    /// direction in that head's frame: (x − c)/r = R · (x₀ − c₀)/r₀.
    #[test]
    fn transposition_keeps_angles() {
        let mut rng = Rng::new(34);
        let src = Sphere::new(Vec3::ZERO, 0.1);
        let m = rng.rigid();
        let dst = Sphere::new(Vec3::new(0.3, 0.2, 0.1), 0.14).transformed(&m);
        for _ in 0..1000 {
            let c = random_coords(&mut rng);
            let dir_src = (src.point_at(&c) - src.center()) / src.radius();
            let dir_dst = (dst.point_at(&c) - dst.center()) / dst.radius();
            assert_close(dir_dst, m.transform_vector3(dir_src), 1e-5);
        }
    }

    /// Signed distance sign, unit outward normals.
    #[test]
    fn signed_distance_and_normals() {
        let mut rng = Rng::new(35);
        for _ in 0..2000 {
            let s = random_sphere(&mut rng);
            let p = rng.vec3(-2.0, 2.0);
            let q = s.project(p);
            assert_near(q.normal.length(), 1.0, 1e-5);
            let r = (p - s.center()).length();
            assert_eq!(q.signed_distance > 0.0, r > s.radius());
            assert_near(s.signed_distance(p), q.signed_distance, 1e-6);
            if q.signed_distance > 0.0 {
                assert!(q.normal.dot(p - q.point) >= 0.0);
            }
        }
    }

    /// Projection commutes with rigid motions, angles included.
    #[test]
    fn invariant_under_rigid_transforms() {
        let mut rng = Rng::new(36);
        for _ in 0..2000 {
            let s = random_sphere(&mut rng);
            let m = rng.rigid();
            let p = rng.vec3(-2.0, 2.0);
            let q = s.project(p);
            let qw = s.transformed(&m).project(m.transform_point3(p));
            assert_close(qw.point, m.transform_point3(q.point), 2e-5);
            assert_near(qw.signed_distance, q.signed_distance, 2e-5);
            if q.signed_distance.abs() > 1e-3 {
                assert_coords_close(qw.coords, q.coords, 1e-3);
            }
        }
    }

    /// JSON round trip is exact; a degenerate stored frame is repaired.
    #[test]
    fn serde_round_trip_and_repair() {
        let mut rng = Rng::new(37);
        for _ in 0..100 {
            let s = random_sphere(&mut rng).transformed(&rng.rigid());
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(serde_json::from_str::<Sphere>(&json).unwrap(), s);
        }
        let e: Sphere = serde_json::from_str(
            r#"{"center":[0,0,0],"radius":0.1,"pole":[0,3,0],"ref_dir":[0,1,1]}"#,
        )
        .unwrap();
        assert_close(e.pole(), Vec3::Y, 1e-7);
        assert_close(e.ref_dir(), Vec3::Z, 1e-7);
    }

    /// A uniform scale by 3 about the origin triples centre and radius
    /// and keeps the angles of corresponding points.
    #[test]
    fn uniform_scale_scales_radius() {
        let s = Sphere::new(Vec3::new(0.0, 1.0, 0.0), 0.1);
        let s3 = s.transformed(&Affine3A::from_scale(Vec3::splat(3.0)));
        assert_close(s3.center(), Vec3::new(0.0, 3.0, 0.0), 1e-6);
        assert_near(s3.radius(), 0.3, 1e-6);
        let p = Vec3::new(0.2, 1.1, -0.3);
        assert_coords_close(s3.project(p * 3.0).coords, s.project(p).coords, 1e-5);
    }

    /// The centre, a zero radius and a degenerate frame give finite output.
    #[test]
    fn degenerate_inputs_are_finite() {
        let s = Sphere::new(Vec3::ONE, 0.2);
        let q = s.project(Vec3::ONE);
        assert_close(q.point, Vec3::new(1.0, 1.0, 1.2), 1e-6);
        assert_eq!(
            q.coords,
            SphereCoords {
                azimuth: 0.0,
                elevation: 0.0
            }
        );
        assert_near(q.signed_distance, -0.2, 1e-7);
        let dot = Sphere::with_frame(Vec3::ZERO, -3.0, Vec3::ZERO, Vec3::Y);
        assert_eq!(dot.radius(), 0.0);
        assert_close(dot.pole(), Vec3::Y, 0.0);
        assert_near(dot.ref_dir().dot(Vec3::Y), 0.0, 1e-6);
        let q = dot.project(Vec3::new(0.0, 0.0, 2.0));
        assert_close(q.point, Vec3::ZERO, 0.0);
        assert_near(q.signed_distance, 2.0, 1e-6);
        assert!(q.coords.azimuth.is_finite() && q.coords.elevation.is_finite());
    }
}

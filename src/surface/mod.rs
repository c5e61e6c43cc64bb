//! The coarse body surface (paper §3.2.1): the primitives that target points
//! are projected onto to form egocentric coordinates.
//!
//! One file per primitive, each with closed-form tests at its bottom:
//! [`Triangle`] (trunk, face, hands, feet), [`Capsule`] (limb and finger
//! bones), [`Sphere`] (the head) and the [`Floor`] plane `y = 0` (whose only
//! contribution is the height `h_j`).
//!
//! # Frames
//! Every element is defined in its bone's local frame (`_ls`) and posed into
//! the world (`_ws`, the model space) with the bone's world transform:
//! `element_ws = element_ls.transformed(&world_from_bone)`. Because the
//! element's reference directions ride along with the bone, its normalised
//! coordinates ([`SurfacePrimitive::Coords`]) are anatomical: the same
//! coordinates on the performer's and on the avatar's element name the same
//! place of the body (the paper's `x̂_i`, transposed into `x'_i`).
//!
//! # Identities every primitive satisfies
//! For any query point `p` and its projection `q = s.project(p)`:
//! - `q.point` is the closest point of the surface to `p` (ties on the
//!   medial axis are broken as each primitive documents);
//! - `s.point_at(&q.coords) ≈ q.point` (point → normalised → point);
//! - for canonical coordinates `c`, `s.project(s.point_at(&c)).coords ≈ c`
//!   (normalised → point → normalised), up to each primitive's singular set
//!   (a pole, where the angle around it is undefined and reported as 0);
//! - `q.signed_distance = ±|p − q.point|`, positive on the outward side;
//! - `q.normal` is unit length and outward.
//!
//! Everything here is `Copy`, allocation-free and `#[inline]` so the
//! egocentric encoder can keep elements in contiguous per-kind arrays.

pub mod capsule;
pub mod floor;
pub mod sphere;
pub mod triangle;

#[cfg(test)]
pub(crate) mod testutil;

use glam::{Affine3A, Vec3};
use serde::{Deserialize, Serialize};

pub use capsule::{Capsule, CapsuleCoords};
pub use floor::{Floor, FloorCoords};
pub use sphere::{Sphere, SphereCoords};
pub use triangle::{Triangle, TriangleCoords, TrianglePointLocation};

/// Squared length below which a direction is treated as zero (metres², so
/// about 10⁻⁸ m): such directions fall back to a documented default instead
/// of producing NaN.
pub(crate) const TINY_LENGTH_SQUARED: f32 = 1e-16;

/// The result of projecting a point onto a surface primitive.
///
/// All positions and directions are in the frame the primitive is expressed
/// in (world for a posed element).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection<C> {
    /// Closest point of the surface to the query point, metres.
    pub point: Vec3,
    /// Normalised coordinates of [`Projection::point`] on the primitive
    /// (the paper's `x̂_i`).
    pub coords: C,
    /// Unit outward surface normal at [`Projection::point`].
    pub normal: Vec3,
    /// Distance from the surface to the query point, metres: positive on the
    /// outward side, negative inside (or behind a triangle).
    pub signed_distance: f32,
}

impl<C> Projection<C> {
    /// The egocentric vector `v = p − point` from the projection to the query
    /// point `p` (the paper's `v_{i,j}`), metres.
    #[inline]
    pub fn vector_to(&self, p: Vec3) -> Vec3 {
        p - self.point
    }

    /// Unit direction from the projection to the query point `p`.
    ///
    /// Outside a capsule or sphere this equals [`Projection::normal`]; near a
    /// triangle's edges and vertices it is the direction that varies
    /// continuously (the face normal jumps there), which makes it the robust
    /// choice for the egocentric vector. When `p` lies on the surface (closer
    /// than about 10⁻⁸ m) it falls back to the outward normal.
    #[inline]
    pub fn direction_to(&self, p: Vec3) -> Vec3 {
        let d = p - self.point;
        let len2 = d.length_squared();
        if len2 > TINY_LENGTH_SQUARED {
            d / len2.sqrt()
        } else {
            self.normal
        }
    }
}

/// A surface element that target points are projected onto.
///
/// Implementors are small `Copy` values in some frame (see the module docs);
/// none of these functions allocate or panic, and all return finite values
/// for finite inputs, degenerate shapes included.
pub trait SurfacePrimitive {
    /// Normalised coordinates of a point on the surface (barycentrics,
    /// cylindrical or spherical angles), independent of the element's size.
    type Coords: Copy;

    /// Closest point of the surface to `p`, with its coordinates, outward
    /// normal and the signed distance of `p`.
    fn project(&self, p: Vec3) -> Projection<Self::Coords>;

    /// The surface point with coordinates `c` (the inverse of
    /// [`SurfacePrimitive::project`] restricted to the surface). Applied to
    /// another element of the same kind this is the paper's transposition
    /// `x̂_i → x'_i`.
    fn point_at(&self, c: &Self::Coords) -> Vec3;

    /// Unit outward normal at the surface point with coordinates `c`.
    fn normal_at(&self, c: &Self::Coords) -> Vec3;

    /// Signed distance from the surface to `p`, metres (positive outside);
    /// equals `self.project(p).signed_distance` but may be cheaper.
    fn signed_distance(&self, p: Vec3) -> f32;
}

/// Which kind of primitive an [`Element`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ElementKind {
    /// A [`Triangle`].
    Triangle,
    /// A [`Capsule`].
    Capsule,
    /// A [`Sphere`].
    Sphere,
}

/// Any bone-attached surface element (the paper's `s_i`).
///
/// Convenient for heterogeneous lists; hot loops should prefer per-kind
/// arrays of the concrete primitives.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Element {
    /// A triangle (trunk, face, palm, sole).
    Triangle(Triangle),
    /// A capsule (limb or finger bone).
    Capsule(Capsule),
    /// A sphere (the head).
    Sphere(Sphere),
}

/// Normalised coordinates of a point on any [`Element`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NormalisedCoords {
    /// Barycentrics on a [`Triangle`].
    Triangle(TriangleCoords),
    /// Axial fraction, angle and cap elevation on a [`Capsule`].
    Capsule(CapsuleCoords),
    /// Azimuth and elevation on a [`Sphere`].
    Sphere(SphereCoords),
}

impl NormalisedCoords {
    /// The kind of element these coordinates belong to.
    #[inline]
    pub fn kind(&self) -> ElementKind {
        match self {
            NormalisedCoords::Triangle(_) => ElementKind::Triangle,
            NormalisedCoords::Capsule(_) => ElementKind::Capsule,
            NormalisedCoords::Sphere(_) => ElementKind::Sphere,
        }
    }
}

impl Element {
    /// The kind of this element.
    #[inline]
    pub fn kind(&self) -> ElementKind {
        match self {
            Element::Triangle(_) => ElementKind::Triangle,
            Element::Capsule(_) => ElementKind::Capsule,
            Element::Sphere(_) => ElementKind::Sphere,
        }
    }

    /// Projects `p` onto the element (see [`SurfacePrimitive::project`]).
    #[inline]
    pub fn project(&self, p: Vec3) -> Projection<NormalisedCoords> {
        fn wrap<C>(q: Projection<C>, f: fn(C) -> NormalisedCoords) -> Projection<NormalisedCoords> {
            Projection {
                point: q.point,
                coords: f(q.coords),
                normal: q.normal,
                signed_distance: q.signed_distance,
            }
        }
        match self {
            Element::Triangle(s) => wrap(s.project(p), NormalisedCoords::Triangle),
            Element::Capsule(s) => wrap(s.project(p), NormalisedCoords::Capsule),
            Element::Sphere(s) => wrap(s.project(p), NormalisedCoords::Sphere),
        }
    }

    /// The surface point at `c`, or `None` when `c` belongs to another kind
    /// of element.
    #[inline]
    pub fn point_at(&self, c: &NormalisedCoords) -> Option<Vec3> {
        match (self, c) {
            (Element::Triangle(s), NormalisedCoords::Triangle(c)) => Some(s.point_at(c)),
            (Element::Capsule(s), NormalisedCoords::Capsule(c)) => Some(s.point_at(c)),
            (Element::Sphere(s), NormalisedCoords::Sphere(c)) => Some(s.point_at(c)),
            _ => None,
        }
    }

    /// The unit outward normal at `c`, or `None` when `c` belongs to another
    /// kind of element.
    #[inline]
    pub fn normal_at(&self, c: &NormalisedCoords) -> Option<Vec3> {
        match (self, c) {
            (Element::Triangle(s), NormalisedCoords::Triangle(c)) => Some(s.normal_at(c)),
            (Element::Capsule(s), NormalisedCoords::Capsule(c)) => Some(s.normal_at(c)),
            (Element::Sphere(s), NormalisedCoords::Sphere(c)) => Some(s.normal_at(c)),
            _ => None,
        }
    }

    /// Signed distance from the element's surface to `p`, metres.
    #[inline]
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        match self {
            Element::Triangle(s) => s.signed_distance(p),
            Element::Capsule(s) => s.signed_distance(p),
            Element::Sphere(s) => s.signed_distance(p),
        }
    }

    /// The element posed by `world_from_bone` (see each primitive's
    /// `transformed` for what non-rigid transforms do).
    #[inline]
    pub fn transformed(&self, world_from_bone: &Affine3A) -> Self {
        match self {
            Element::Triangle(s) => Element::Triangle(s.transformed(world_from_bone)),
            Element::Capsule(s) => Element::Capsule(s.transformed(world_from_bone)),
            Element::Sphere(s) => Element::Sphere(s.transformed(world_from_bone)),
        }
    }
}

impl From<Triangle> for Element {
    fn from(s: Triangle) -> Self {
        Element::Triangle(s)
    }
}
impl From<Capsule> for Element {
    fn from(s: Capsule) -> Self {
        Element::Capsule(s)
    }
}
impl From<Sphere> for Element {
    fn from(s: Sphere) -> Self {
        Element::Sphere(s)
    }
}

/// Uniform scale factor of a linear map: the cube root of `|det|` (1 for a
/// rigid transform, `s` for a uniform scale by `s`). For a non-uniform scale
/// this is the geometric mean of the axis scales.
#[inline]
pub(crate) fn uniform_scale(world_from_bone: &Affine3A) -> f32 {
    let s = world_from_bone.matrix3.determinant().abs().cbrt();
    if s.is_finite() {
        s
    } else {
        1.0
    }
}

/// Whether `v` is finite and unit length to within 10⁻⁶.
#[inline]
pub(crate) fn is_unit(v: Vec3) -> bool {
    v.is_finite() && (v.length_squared() - 1.0).abs() <= 2e-6
}

/// Unit `v` made perpendicular to unit `axis` (Gram–Schmidt); when `v` is
/// (nearly) parallel to `axis` or not finite, a fixed perpendicular of
/// `axis` instead.
#[inline]
pub(crate) fn perpendicular_unit(v: Vec3, axis: Vec3) -> Vec3 {
    let w = v - axis * v.dot(axis);
    match w.try_normalize() {
        Some(u) if w.length_squared() > 1e-12 => u,
        _ => axis.any_orthonormal_vector(),
    }
}

// The encoder keeps these in contiguous per-kind arrays: keep them small.
const _: () = assert!(std::mem::size_of::<Triangle>() == 36);
const _: () = assert!(std::mem::size_of::<Capsule>() == 52);
const _: () = assert!(std::mem::size_of::<Sphere>() == 40);

#[cfg(test)]
mod tests {
    use super::testutil::*;
    use super::*;

    /// The enum dispatches to the concrete primitive and refuses coordinates
    /// of another kind.
    #[test]
    fn element_dispatch_and_kind_mismatch() {
        let tri = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
        let cap = Capsule::new(Vec3::ZERO, Vec3::Y, 0.1, Vec3::X);
        let e_tri = Element::from(tri);
        let e_cap = Element::from(cap);
        let p = Vec3::new(0.2, 0.2, 0.5);
        let q = e_tri.project(p);
        assert_eq!(q.coords.kind(), ElementKind::Triangle);
        assert_close(q.point, tri.project(p).point, 0.0);
        assert_close(e_tri.point_at(&q.coords).unwrap(), q.point, 1e-6);
        assert!(e_cap.point_at(&q.coords).is_none());
        assert!(e_cap.normal_at(&q.coords).is_none());
        assert_eq!(e_cap.signed_distance(p), cap.signed_distance(p));
        // (0.2, 0.2, 0.5) is 0.5 above the z = 0 triangle, on its CCW side.
        assert!((e_tri.signed_distance(p) - 0.5).abs() < 1e-6);
    }

    /// Posing an element poses the concrete primitive, and the coordinates
    /// of a posed point are unchanged (sphere: angles ride with the frame).
    #[test]
    fn element_transformed_matches_primitive() {
        let mut rng = Rng::new(2);
        let m = rng.rigid();
        let s = Sphere::new(Vec3::new(0.0, 1.6, 0.0), 0.1);
        let e = Element::from(s).transformed(&m);
        assert_eq!(e, Element::Sphere(s.transformed(&m)));
        let p = Vec3::new(0.3, 1.7, 0.2);
        let (c0, c1) = (
            Element::from(s).project(p).coords,
            e.project(m.transform_point3(p)).coords,
        );
        let (NormalisedCoords::Sphere(c0), NormalisedCoords::Sphere(c1)) = (c0, c1) else {
            panic!("kind")
        };
        assert_near(c0.elevation, c1.elevation, 1e-5);
        assert_near(angle_diff(c0.azimuth, c1.azimuth), 0.0, 1e-5);
    }

    /// `direction_to` is the unit egocentric vector, and the normal on the surface.
    #[test]
    fn projection_direction_falls_back_to_normal() {
        let s = Sphere::new(Vec3::ZERO, 1.0);
        let p = Vec3::new(0.0, 3.0, 0.0);
        let q = s.project(p);
        assert_close(q.vector_to(p), Vec3::new(0.0, 2.0, 0.0), 1e-6);
        assert_close(q.direction_to(p), Vec3::Y, 1e-6);
        assert_close(q.direction_to(q.point), q.normal, 0.0);
    }

    /// A rigid transform has unit scale; a uniform scale by 2 has scale 2 (det = 8).
    #[test]
    fn uniform_scale_of_transforms() {
        let mut rng = Rng::new(1);
        assert!((uniform_scale(&rng.rigid()) - 1.0).abs() < 1e-5);
        let m = Affine3A::from_scale(Vec3::splat(2.0)) * rng.rigid();
        assert!((uniform_scale(&m) - 2.0).abs() < 1e-5);
    }
}

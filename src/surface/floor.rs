//! [`Floor`]: the ground plane `y = 0` of the world (paper §3.2.1: only the
//! vertical component `h_j` of a target's vector to the floor is used).

use glam::{Vec2, Vec3};

use super::{Projection, SurfacePrimitive};

/// The floor plane `y = 0` in world space (`_ws`), outward normal `+Y`.
///
/// It is not attached to a bone, so it has no `transformed`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Floor;

/// A point of the floor: its world `(x, z)` in metres (not normalised: the
/// floor is the same plane for the performer and the avatar).
pub type FloorCoords = Vec2;

impl Floor {
    /// Height of `p_ws` above the floor, metres (the paper's `h_j`):
    /// `p_ws.y`, negative below the floor.
    #[inline]
    pub fn height(&self, p_ws: Vec3) -> f32 {
        p_ws.y
    }
}

impl SurfacePrimitive for Floor {
    type Coords = FloorCoords;

    /// `(x, 0, z)` with coordinates `(x, z)`, normal `+Y`, signed distance `y`.
    #[inline]
    fn project(&self, p_ws: Vec3) -> Projection<FloorCoords> {
        Projection {
            point: Vec3::new(p_ws.x, 0.0, p_ws.z),
            coords: Vec2::new(p_ws.x, p_ws.z),
            normal: Vec3::Y,
            signed_distance: p_ws.y,
        }
    }

    /// `(x, 0, z)`.
    #[inline]
    fn point_at(&self, c: &FloorCoords) -> Vec3 {
        Vec3::new(c.x, 0.0, c.y)
    }

    /// `+Y` everywhere.
    #[inline]
    fn normal_at(&self, _c: &FloorCoords) -> Vec3 {
        Vec3::Y
    }

    /// The height `p_ws.y`.
    #[inline]
    fn signed_distance(&self, p_ws: Vec3) -> f32 {
        self.height(p_ws)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The floor is y = 0: a point's height is its y, its projection drops y.
    #[test]
    fn height_and_projection() {
        let p = Vec3::new(0.3, 1.2, -0.4);
        assert_eq!(Floor.height(p), 1.2);
        assert_eq!(Floor.height(Vec3::new(0.0, -0.05, 0.0)), -0.05);
        let q = Floor.project(p);
        assert_eq!(q.point, Vec3::new(0.3, 0.0, -0.4));
        assert_eq!(q.signed_distance, 1.2);
        assert_eq!(q.normal, Vec3::Y);
        assert_eq!(Floor.point_at(&q.coords), q.point);
        assert_eq!(q.vector_to(p), Vec3::new(0.0, 1.2, 0.0));
    }
}

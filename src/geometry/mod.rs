//! Pure geometric primitives shared by the solver, the avatar generator and
//! the evaluation: rotations between vectors and swing–twist
//! ([`rotation`]), weighted quaternion averaging ([`quat_average`]),
//! analytic two-bone IK ([`ik_two_bone`]), limited finger IK
//! ([`ik_finger`]), linear blend skinning ([`skinning`]), point–triangle and
//! point–mesh distance with a BVH ([`point_mesh`]) and generalised winding
//! numbers ([`winding`]), and the first-person / mirror views of an avatar
//! in a WebXR session ([`first_person`]).
//!
//! Everything here is allocation-free in its per-frame entry points (set-up
//! functions that allocate say so), never panics on degenerate geometry
//! (zero-length vectors, coincident points) and returns finite values for
//! finite inputs. Conventions: metres, radians, right-handed, +Y up.

pub mod first_person;
pub mod ik_finger;
pub mod ik_two_bone;
pub mod point_mesh;
pub mod quat_average;
pub mod rotation;
pub mod skinning;
pub mod winding;

#[cfg(test)]
pub(crate) mod test_rng;

pub use ik_finger::{
    finger_tip_bs, solve_finger, FingerAngles, FingerChain, FingerLimits, FingerSolution,
    DIP_PER_PIP,
};
pub use ik_two_bone::{
    apply_two_bone, solve_two_bone, TwoBoneChain, TwoBoneInput, TwoBoneOptions, TwoBoneSolution,
};
pub use point_mesh::{
    closest_point_brute_force, closest_point_on_triangle, line_triangle, MeshHit, TriangleBvh,
};
pub use quat_average::{average_two, weighted_average, QuatAccumulator};
pub use rotation::{rotation_between, rotation_from_frames, swing_twist, try_unit};
pub use skinning::{inverse_rest_world, skin_matrices, skin_mesh, skin_normals, skin_positions};
pub use winding::{triangle_solid_angle, winding_number};

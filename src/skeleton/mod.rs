//! The skeleton model: the humanoid bone table, [`Skeleton`], [`Pose`],
//! forward kinematics, mapping onto the humanoid, rest-pose normalisation.

pub mod complete;
pub mod humanoid;
pub mod mapping;
pub mod names;
pub mod rest;
pub mod rig;

pub use humanoid::{Digit, HumanBone, Side, HUMAN_BONE_COUNT, REQUIRED_BONES};
pub use mapping::{map_humanoid, HumanoidMap, MapOverrides};
pub use rig::{Pose, Skeleton, Transform};

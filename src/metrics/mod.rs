//! Evaluation metrics (the maths only; the `eval` command drives them).
//! Each is defined with its units in its module:
//!
//! - [`jitter`]: mean joint jerk (m/s³) and the output/input jitter ratio.
//! - [`skate`]: foot skate, cm/s on a 1.75 m reference body, over frames
//!   planted in the input.
//! - [`distortion`]: mean joint-angle deviation between two poses, degrees.
//! - [`contact`]: region-to-region distances on skinned meshes, contact
//!   (≤ 1.5 cm), contact recall, false contacts with an adjacency rule.
//! - [`penetration`](mod@penetration): share and depth (cm) of vertices inside other body
//!   parts by generalised winding number.

pub mod contact;
pub mod distortion;
pub mod jitter;
pub mod penetration;
pub mod skate;

pub use contact::{
    bones_adjacent, contact_recall, false_contacts, triangle_region, RegionMeshes,
    CONTACT_DISTANCE_M,
};
pub use distortion::{
    canonical_distortion_bones_deg, canonical_distortion_deg, canonical_pose_distortion_deg,
    pose_distortion_deg, rotation_angle_deg,
};
pub use jitter::{jitter_ratio, mean_jerk, JITTER_EPSILON_PER_S3};
pub use penetration::{
    finger_penetration, is_inside, penetration, region_penetration, PenetrationReport,
};
pub use skate::{foot_skate, SkateReport};

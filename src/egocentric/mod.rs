//! Egocentric coordinates (paper §3.2, §3.3.2.1): the calibrated coarse body surface
//! ([`BodyModel`], [`layout`] for its fixed element/target tables), the
//! coordinates of one frame's target points relative to it ([`encode()`] →
//! [`EgoFrame`]) and their retro-projection onto another body (Equation 1,
//! [`decode()`] → [`Retargeted`]).
//!
//! Per frame: `model.pose(world_from_joint, &mut posed)`, `encode(&model,
//! &posed, &mut frame)` on the performer; `avatar.pose(...)`, `decode(&frame,
//! &avatar, &avatar_posed, &mut out)` on the avatar. All three are
//! allocation-free once their outputs exist.
//!
//! Large triangles (trunk, face) carry a skin height field when calibrated
//! on a mesh ([`skin`]): targets are encoded relative to the skin, not the
//! flat chord, and decoded onto the avatar's skin.

pub mod anthropometric;
pub mod body;
pub mod decode;
pub mod encode;
mod kernel;
pub mod layout;
mod plan;
pub mod skin;

#[cfg(test)]
mod prelude {
    pub use crate::{HumanBone, HumanoidMap, Skeleton, Transform};
}
/// The test humanoid shared with the integration tests.
#[cfg(test)]
#[path = "../../tests/common/humanoid.rs"]
pub(crate) mod test_humanoid;

pub use anthropometric::Measurements;
pub use body::{tau_table, BodyModel, PosedBody};
pub use decode::{
    decode, decode_targets, Retargeted, ALL_TARGETS, BODY_TARGETS, FINGERTIP_TARGETS, NO_ELEMENT,
};
pub use encode::{encode, EgoFrame};

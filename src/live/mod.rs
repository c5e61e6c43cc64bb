//! Live input: WebXR headset and hands → performer frames, the performer
//! calibration flow, and recorded live takes.
//!
//! # One path into the solver
//! Every source of performer motion becomes the one type
//! [`crate::solve::PerformerFrame`] (a pose of a performer skeleton plus
//! [`crate::solve::Tracking`] flags and a time), which
//! [`crate::solve::PerformerEncoder`] / [`crate::solve::Retargeter::solve`]
//! consume:
//! - **live WebXR**: [`XrSample`] → [`Estimator::estimate`] →
//!   [`LiveFrame::frame`];
//! - **replayed recordings**: [`LiveTake::read`] → the same samples →
//!   [`LiveTake::replay`] (a fresh [`Estimator`] over the recorded
//!   calibration) → the same frames, bit for bit;
//! - **uploaded BVH / glTF / VRMA**: [`crate::Take`] frames →
//!   `PerformerFrame::tracked(pose, i · frame_time)`
//!   ([`crate::solve::Retargeter::solve_take`] does exactly that);
//! - a recording exported with [`LiveTake::to_take`] is such a `Take`.
//!
//! The performer skeleton of the live path is [`PerformerBody`] (the
//! generated performer humanoid, or one laid out from a [`PerformerCalibration`]);
//! its [`crate::solve::PerformerSetup`] comes from
//! [`PerformerCalibration::setup`].

pub mod body;
pub mod calibration;
pub mod estimate;
pub mod hand;
pub mod record;
pub mod synth;
pub mod xr;

#[cfg(test)]
mod tests;

pub use body::PerformerBody;
pub use calibration::{CalibrationFlow, CalibrationStep, PerformerCalibration, StepState};
pub use estimate::{Estimator, LiveFrame, LiveStatus};
pub use hand::{HandFrame, HandGeometry};
pub use record::LiveTake;

pub use xr::{PartStatus, XrHand, XrPose, XrSample, HAND_JOINT_COUNT, HAND_JOINT_NAMES};

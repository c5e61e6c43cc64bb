//! The VMC protocol (Virtual Motion Capture: OSC over UDP, the common stream
//! of VTuber and body-tracking tools such as SlimeVR, mocopi, XR Animator,
//! Warudo): receiving humanoid bone poses as performer frames, and sending
//! an avatar's retargeted bones out.
//!
//! Specification: "VMC Protocol specification", <https://protocol.vmc.info/english>
//! (message list: `/VMC/Ext/Root/Pos`, `/VMC/Ext/Bone/Pos`, `/VMC/Ext/OK`,
//! `/VMC/Ext/T`; bone names are Unity `HumanBodyBones`, coordinates are
//! Unity's left-handed ones; Marionettes listen on UDP port 39539 by
//! default), over OSC 1.0 (<https://opensoundcontrol.stanford.edu/spec-1_0.html>).
//!
//! Layers, each usable alone:
//! - [`osc`]: OSC packet and bundle codec (pure, borrowing decode);
//! - [`bones`]: Unity bone names ↔ [`crate::HumanBone`], left-handed ↔
//!   right-handed conversion (with the closed forms);
//! - [`receive`]: [`VmcAssembler`], packets → [`VmcFrame`]s (per-bone
//!   latest values, frame ends at `/VMC/Ext/OK`);
//! - [`convert`]: [`VmcPerformer`] (VMC frame → the one performer-frame type
//!   [`crate::solve::performer::PerformerFrame`]) and [`VmcPoseEncoder`]
//!   (avatar pose → VMC packets);
//! - `udp` (feature `server`): a tokio receiver and sender.
//!
//! Nothing here panics on network input: malformed packets are errors
//! naming the byte offset, bad values are warnings naming the bone.

pub mod bones;
pub mod convert;
pub mod osc;
pub mod receive;
#[cfg(feature = "server")]
pub mod udp;

pub use convert::{VmcPerformer, VmcPoseEncoder};
pub use receive::{VmcAssembler, VmcBonePose, VmcFrame, VmcRootPose, VmcStats, VmcStatus};

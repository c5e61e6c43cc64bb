//! The avatar posture adaptation of paper §3.3 (Figure 4) and its
//! baselines, as jobs over preallocated buffers:
//!
//! - [`init`]: pose initialisation (§3.3.1): root by Equation 2, sacrum,
//!   spine twist, limbs and head from the captured local rotations through
//!   the rest-pose normalised transfer.
//! - [`limbs`]: the limb convergence loop (§3.3.2): retro-projection
//!   (Equation 1), progressive attraction, two-bone IK, effector
//!   orientation by a Markley average with the selection ratio.
//! - [`fingers`]: the finger convergence loop (§3.3.3).
//! - [`baselines`]: `direct` (the paper's baseline) and `scaled-ik` (what
//!   engine retargeters do).
//! - [`temporal`]: beyond the paper (§5.1.1): warm start, One Euro filtering
//!   of the retro-projected targets, foot locking, offline smoothing.
//! - [`retargeter`]: the per-frame API ([`Retargeter`], [`PerformerEncoder`]
//!   and [`AvatarSolver`] to share the performer's work across avatars),
//!   robust input handling and the batch call for takes.
//! - [`rig`]: the per-skeleton set-up the jobs read (limb chains, effector
//!   rigid bodies calibrated in the rest pose, finger chains).
//! - [`reach`]: beyond the paper: wrist goals moved so fingertip contacts
//!   the fingers cannot reach are reached (before the finger loop).
//! - [`rigid`]: the rigid transform of a few points (Horn's quaternion method).
//! - [`kinematics`]: incremental forward kinematics and surface posing for
//!   the loops (only the chains that changed; bit for bit the full passes).
//!
//! Conventions: metres, seconds, radians, +Y up, floor at y = 0.
//! Everything called per frame is allocation-free after construction.

pub mod avatar_solver;
pub mod baselines;
pub mod clearance;
pub mod fingers;
pub mod init;
pub mod kinematics;
pub mod limbs;
pub mod performer;
pub mod reach;
pub mod retargeter;
pub mod rig;
pub mod rigid;
pub mod status;
pub mod temporal;

pub use retargeter::{
    AvatarPose, AvatarSolver, Method, PerformerEncoder, PerformerFrame, PerformerState, Retargeter,
    SolveOptions, Tracking,
};
pub use rig::{AvatarSetup, PerformerSetup, SolverRig};
pub use status::{Contact, Degraded, SolveStatus};

/// Reference adult hand length (wrist crease to middle fingertip), metres:
/// the paper's 10 cm "average hand width" distance ramp is scaled by
/// `avatar hand length / HAND_LENGTH_REF_M`.
pub const HAND_LENGTH_REF_M: f32 = 0.19;

/// Distance at which a hand's orientation stops being driven by the
/// surface (paper §3.3.2.2: "10 cm, corresponding to an average hand's
/// width"), metres, for a hand of [`HAND_LENGTH_REF_M`].
pub const EFFECTOR_RAMP_REF_M: f32 = 0.10;

/// The distance ramp gating a selection ratio: 1 at contact (`d ≤ 0`), 0 at
/// and beyond `range_m`, a smoothstep in between (C¹, so a hand approaching
/// a surface turns smoothly). `range_m ≤ 0` gives 1 only at contact.
/// Non-finite `d` gives 0.
///
/// Identity: `ramp(0, r) = 1`, `ramp(r, r) = 0`, `ramp(r/2, r) = 1/2`.
pub fn ramp(d_m: f32, range_m: f32) -> f32 {
    if !d_m.is_finite() {
        return 0.0;
    }
    if range_m <= 0.0 {
        return if d_m <= 0.0 { 1.0 } else { 0.0 };
    }
    let x = (d_m / range_m).clamp(0.0, 1.0);
    1.0 - x * x * (3.0 - 2.0 * x)
}

#[cfg(test)]
mod tests {
    use super::ramp;

    #[test]
    fn ramp_is_one_at_contact_and_zero_beyond_range() {
        // Smoothstep: s(0)=0, s(1/2)=1/2, s(1)=1, so ramp = 1 − s.
        assert_eq!(ramp(0.0, 0.1), 1.0);
        assert_eq!(ramp(-0.01, 0.1), 1.0);
        assert!((ramp(0.05, 0.1) - 0.5).abs() < 1e-6);
        assert_eq!(ramp(0.1, 0.1), 0.0);
        assert_eq!(ramp(0.3, 0.1), 0.0);
        assert_eq!(ramp(f32::NAN, 0.1), 0.0);
        assert_eq!(ramp(f32::INFINITY, 0.1), 0.0);
    }
}

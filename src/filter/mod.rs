//! Temporal stability for the solver's outputs (§5.1.1 of the paper: each
//! frame is solved independently, so the result jitters and the feet slide).
//!
//! - [`one_euro`]: the causal One Euro filter for scalars, points and unit
//!   quaternions (live use; allocation-free).
//! - [`foot_lock`]: planted-foot detection with hysteresis and a foot lock
//!   with a release blend, live ([`FootLock`]) and offline ([`plan_offline`],
//!   [`lock_offline`]).
//! - [`offline`]: zero-phase Gaussian smoothing of whole takes.
//!
//! Conventions: metres, seconds, radians; +Y up, floor at y = 0.

pub mod foot_lock;
pub mod offline;
pub mod one_euro;

pub use foot_lock::{
    lock_offline, plan_offline, FootLock, FootLockOutput, FootLockParams, FootState, PlantedSpan,
    REFERENCE_HEIGHT_M,
};
pub use offline::{gaussian_kernel, smooth_quat, smooth_vec3, DEFAULT_CUTOFF_HZ};
pub use one_euro::{
    smoothing_alpha, FilterStep, Filtered, OneEuro, OneEuroBank, OneEuroF32, OneEuroParams,
    OneEuroQuat, OneEuroSignal, OneEuroVec3,
};

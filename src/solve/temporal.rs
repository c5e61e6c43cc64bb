//! Beyond the paper (§5.1.1: "each frame is generated independently of the
//! previous one … nothing prevents the characters' feet from sliding"):
//! causal stabilisation for live mode, each switch in
//! [`super::SolveOptions`].
//!
//! - **Warm start** (`warm_start`): the limb loop starts from the previous
//!   frame's converged state ([`WarmStart`]): its targets, carried as
//!   offsets from the initial-pose targets in the hips frame (so they follow
//!   this frame's motion), and the limbs posed on them before the first
//!   retro-projection. The retargeting offset (a bigger belly, shorter arms)
//!   persists from frame to frame while the motion between frames is
//!   millimetres, so the loop starts near its fixed point and meets the
//!   1 mm criterion in one to three iterations. **Off by default**:
//!   without the feet anchor the carried state carried the legs' near-null
//!   mode (see [`super::limbs`]), which drifted from frame to frame (feet
//!   skating 19–56 cm/s on a standing ogre); with the anchor (on by
//!   default) the feet hold, but the output still jitters more than the
//!   capped cold loop's (measured in [`super::limbs`]).
//! - **Target filtering** (`filter_targets`): a One Euro filter per target on
//!   the converged attracted targets, once per frame (the filter is a
//!   function of time: running it inside the iteration loop would count
//!   iterations as time steps), followed by one more IK pass onto the
//!   filtered targets. Parameters: [`OneEuroParams::POSITION_90HZ`]
//!   (min cutoff 1 Hz, β = 3 /m, derivative cutoff 1 Hz): the targets are
//!   body points at mocap rate with millimetre noise, plus the small
//!   frame-to-frame jumps of the retro-projection when the dominant element
//!   changes; 1 Hz at rest removes most of that (noise std ≈ 5× lower on a
//!   still hand), while a hand moving at 2 m/s sees a 7 Hz cutoff (≈ 23 ms
//!   lag), so reaching for a contact is not visibly late.
//!   The limbs' selection ratios (the orientation blend of §3.3.2.2) go
//!   through a 1 Hz first-order low-pass ([`RATIO_FILTER`]) at the same
//!   time: a ratio is a max over weights and a distance ramp, which jumps
//!   when the dominant element changes, and a jump turns the hand and,
//!   through the palm-to-wrist offset, moves the wrist. Measured live on
//!   the ogre: shush 1.71 → 1.11, hand_touches_foot 3.17 → 2.73,
//!   hand_on_belly 0.90 → 0.83 (jitter ratio), recall unchanged.
//!   Tuning the target filter per avatar size was measured and not kept:
//!   β scaled by 1.75 m / height gave the ogre 1.16 → 1.13 with foot skate
//!   0.081 → 0.087 cm/s; β = 1.5 /m gave 1.00 but recall 0.829 → 0.819 and
//!   skate 0.149 cm/s (the filter's lag).
//! - **Foot lock** (`foot_lock`): each ankle goal goes through a
//!   [`FootLock`] with the reference thresholds scaled to the avatar's
//!   standing height and its contact height set to the avatar's rest ankle
//!   height: a foot low and slow is pinned where it was planted until it
//!   lifts or drifts, then blended back (no pop).

use glam::Vec3;

use super::limbs::{EffectorGoal, WarmStart};
use super::rig::{limb_index, SolverRig, LIMB_COUNT};
use crate::egocentric::layout::TARGET_COUNT;
use crate::filter::{FootLock, FootLockParams, OneEuroBank, OneEuroParams};
use crate::skeleton::Side;

/// The low-pass on the limbs' selection ratios (see the module docs): a
/// plain first-order low-pass at 1 Hz (β = 0: a ratio has no "speed" that
/// should open the filter; the time constant is 0.16 s).
pub const RATIO_FILTER: OneEuroParams = OneEuroParams {
    min_cutoff_hz: 1.0,
    beta: 0.0,
    d_cutoff_hz: 1.0,
};

/// Causal temporal state of one avatar.
#[derive(Clone, Debug)]
pub struct Temporal {
    bank: OneEuroBank<Vec3>,
    ratios: OneEuroBank<f32>,
    feet: [FootLock; 2],
    warm: Option<WarmStart>,
}

impl Temporal {
    /// State for an avatar with `rig` (allocates the filter bank once).
    pub fn new(rig: &SolverRig) -> Self {
        let mut params = FootLockParams::REFERENCE.scaled(rig.standing_height_m);
        let mut feet = [FootLock::new(params); 2];
        for side in Side::BOTH {
            params.contact_y_m = rig.ankle_height_m[crate::egocentric::layout::side_index(side)];
            feet[crate::egocentric::layout::side_index(side)] = FootLock::new(params);
        }
        Self {
            bank: OneEuroBank::new(TARGET_COUNT, OneEuroParams::POSITION_90HZ),
            ratios: OneEuroBank::new(LIMB_COUNT, RATIO_FILTER),
            feet,
            warm: None,
        }
    }

    /// Forgets all history (a new take, a jump in time).
    pub fn reset(&mut self) {
        self.bank.reset();
        self.ratios.reset();
        self.feet.iter_mut().for_each(FootLock::reset);
        self.warm = None;
    }

    /// Filters `targets` in place at time `t_s` (seconds, increasing);
    /// returns how many samples were held (bad value or time).
    pub fn filter_targets(&mut self, targets: &mut [Vec3; TARGET_COUNT], t_s: f64) -> usize {
        self.bank.filter_in_place(targets, t_s)
    }

    /// Filters the limbs' selection ratios in place at time `t_s`
    /// ([`RATIO_FILTER`]), clamped to [0, 1]; returns how many samples were
    /// held (bad value or time).
    pub fn filter_ratios(&mut self, ratios: &mut [f32; LIMB_COUNT], t_s: f64) -> usize {
        let n = self.ratios.filter_in_place(ratios, t_s);
        for r in ratios.iter_mut() {
            *r = r.clamp(0.0, 1.0);
        }
        n
    }

    /// Passes both ankle goals through their foot locks at time `t_s`.
    pub fn lock_feet(&mut self, goals: &mut [EffectorGoal; LIMB_COUNT], t_s: f64) {
        for side in Side::BOTH {
            let g = &mut goals[limb_index(side, true)];
            if !g.active {
                continue;
            }
            let out =
                self.feet[crate::egocentric::layout::side_index(side)].update(t_s, g.position_ws);
            if out.position_ws.is_finite() {
                g.position_ws = out.position_ws;
            }
        }
    }

    /// Stores this frame's converged state for the next warm start
    /// (`None`: nothing usable, the next frame starts cold).
    pub fn remember(&mut self, warm: Option<WarmStart>) {
        self.warm = warm;
    }

    /// The previous frame's converged state, if any.
    pub fn warm(&self) -> Option<&WarmStart> {
        self.warm.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::smoothing_alpha;

    #[test]
    fn the_ratio_filter_is_a_one_hertz_low_pass_clamped_to_the_unit_range() {
        // A first-order low-pass with cutoff 1 Hz at 90 Hz moves a fraction
        // a = 1 / (1 + τ/dt), τ = 1/(2π), dt = 1/90, i.e. a ≈ 0.066, of the
        // way to a step per frame: after n frames 1 − (1 − a)ⁿ (0.16 s, 14
        // frames: ≈ 62 %). β = 0, so a fast step does not open the filter.
        let mut bank = OneEuroBank::new(LIMB_COUNT, RATIO_FILTER);
        let dt = 1.0 / 90.0;
        let mut r = [0.0f32, 1.0, 0.5, 0.0];
        bank.filter_in_place(&mut r, 0.0);
        let a = smoothing_alpha(1.0, dt as f32);
        assert!((a - 1.0 / (1.0 + 90.0 / (2.0 * std::f32::consts::PI))).abs() < 1e-6);
        let mut out = [0.0f32; LIMB_COUNT];
        for n in 1..=14 {
            out = [1.0, 1.0, 0.5, 0.0];
            bank.filter_in_place(&mut out, n as f64 * dt);
        }
        let expected = 1.0 - (1.0 - a).powi(14);
        assert!((out[0] - expected).abs() < 1e-3, "{} vs {expected}", out[0]);
        // Constant ratios pass unchanged.
        assert!((out[1] - 1.0).abs() < 1e-6 && (out[2] - 0.5).abs() < 1e-6 && out[3] == 0.0);
    }
}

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

/// Causal temporal state of one avatar.
#[derive(Clone, Debug)]
pub struct Temporal {
    bank: OneEuroBank<Vec3>,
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
            feet,
            warm: None,
        }
    }

    /// Forgets all history (a new take, a jump in time).
    pub fn reset(&mut self) {
        self.bank.reset();
        self.feet.iter_mut().for_each(FootLock::reset);
        self.warm = None;
    }

    /// Filters `targets` in place at time `t_s` (seconds, increasing);
    /// returns how many samples were held (bad value or time).
    pub fn filter_targets(&mut self, targets: &mut [Vec3; TARGET_COUNT], t_s: f64) -> usize {
        self.bank.filter_in_place(targets, t_s)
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

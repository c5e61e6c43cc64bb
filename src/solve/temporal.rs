//! Beyond the paper (§5.1.1: "each frame is generated independently of the
//! previous one … nothing prevents the characters' feet from sliding"):
//! causal stabilisation for live mode, each switch in [`super::SolveOptions`].
//! - Warm start (off by default): the limb loop starts from the previous
//!   frame's targets, carried as hips-frame offsets.
//! - Target filtering: leg targets through a One Euro filter; every other
//!   target split into its direct-pose part (the same One Euro) and the loop's
//!   hips-frame offset (two first-order stages, [`OFFSET_FILTER`],
//!   [`OFFSET_STAGE`]), added back. Offline: the same split, zero-phase.
//! - Foot lock: a foot planted on the performer is pinned on the avatar's
//!   floor until it lifts or drifts, then blended back.
//!
//! World metres, seconds. Why each choice, with the figures measured:
//! `docs/temporal.md`.

use glam::{Quat, Vec3};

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

/// The first stage of the low-pass on the limb loop's target offsets (see
/// the module docs): One Euro, min cut-off 2 Hz (τ ≈ 80 ms), β = 1 /m (an
/// offset moving at 0.3 m/s opens it to 2.3 Hz), derivative cut-off 1 Hz.
pub const OFFSET_FILTER: OneEuroParams = OneEuroParams {
    min_cutoff_hz: 2.0,
    beta: 1.0,
    d_cutoff_hz: 1.0,
};

/// The second stage on the target offsets: a plain first-order low-pass at
/// [`OFFSET_FILTER`]'s min cut-off (β = 0). Two stages in series fall as
/// `(f_c/f)²` above the cut-off, the jerk of broadband noise (weighted by
/// `f³`) then falls too.
pub const OFFSET_STAGE: OneEuroParams = OneEuroParams {
    min_cutoff_hz: OFFSET_FILTER.min_cutoff_hz,
    beta: 0.0,
    d_cutoff_hz: 1.0,
};

/// The offline counterpart of [`OFFSET_FILTER`]: the zero-phase Gaussian
/// cut-off (−3 dB, Hz) of the split targets' offsets in
/// [`super::Retargeter::solve_take`] (the direct targets keep
/// `offline_cutoff_hz`, 6 Hz). Zero-phase, so the lower cut-off delays
/// nothing; a Gaussian's gain falls as `2^(−(f/f_c)²/2)`, far
/// steeper than the live stages.
pub const OFFLINE_OFFSET_CUTOFF_HZ: f32 = 1.0;

/// Which targets are a leg's (soles, knee) on `rig`: those the split
/// filter leaves absolute (see the module docs).
pub fn leg_targets(rig: &SolverRig) -> [bool; TARGET_COUNT] {
    let mut leg_target = [false; TARGET_COUNT];
    for limb in rig.limbs.iter().flatten().filter(|l| l.leg) {
        for &j in limb.targets[..limb.target_count]
            .iter()
            .chain([&limb.mid_target])
        {
            leg_target[j] = true;
        }
    }
    leg_target
}

/// Causal temporal state of one avatar.
#[derive(Clone, Debug)]
pub struct Temporal {
    /// The leg targets (absolute).
    bank: OneEuroBank<Vec3>,
    /// The initial (direct) targets of the split ones.
    base: OneEuroBank<Vec3>,
    /// The offsets of the split targets: first and second stage.
    offsets: [OneEuroBank<Vec3>; 2],
    /// Whether target `j` is a leg's (filtered absolute, not split).
    leg_target: [bool; TARGET_COUNT],
    ratios: OneEuroBank<f32>,
    feet: [FootLock; 2],
    warm: Option<WarmStart>,
}

/// The foot lock's parameters for one ankle of `rig` (live and offline):
/// the reference thresholds scaled to the avatar's standing height, and the
/// contact height at the *world* height of the rest ankle when the avatar
/// stands on `floor_y` (its floor, world y, metres): the detector measures
/// `y − contact_y_m`, so a rig whose floor is not y = 0 (rest poses hung
/// below the origin) would otherwise read every frame as planted, or
/// none.
pub fn foot_lock_params(rig: &SolverRig, floor_y: f32, side: Side) -> FootLockParams {
    let mut params = FootLockParams::REFERENCE.scaled(rig.standing_height_m);
    let floor = if floor_y.is_finite() { floor_y } else { 0.0 };
    params.contact_y_m = floor + rig.ankle_height_m[crate::egocentric::layout::side_index(side)];
    params
}

impl Temporal {
    /// State for an avatar with `rig` standing on `floor_y` (world y of
    /// its floor, metres; allocates the filter bank once).
    pub fn new(rig: &SolverRig, floor_y: f32) -> Self {
        let feet = Side::BOTH.map(|side| FootLock::new(foot_lock_params(rig, floor_y, side)));
        Self::with_parts(feet, leg_targets(rig))
    }

    fn with_parts(feet: [FootLock; 2], leg_target: [bool; TARGET_COUNT]) -> Self {
        Self {
            bank: OneEuroBank::new(TARGET_COUNT, OneEuroParams::POSITION_90HZ),
            base: OneEuroBank::new(TARGET_COUNT, OneEuroParams::POSITION_90HZ),
            offsets: [
                OneEuroBank::new(TARGET_COUNT, OFFSET_FILTER),
                OneEuroBank::new(TARGET_COUNT, OFFSET_STAGE),
            ],
            leg_target,
            ratios: OneEuroBank::new(LIMB_COUNT, RATIO_FILTER),
            feet,
            warm: None,
        }
    }

    /// Forgets all history (a new take, a jump in time).
    pub fn reset(&mut self) {
        self.bank.reset();
        self.base.reset();
        self.offsets.iter_mut().for_each(OneEuroBank::reset);
        self.ratios.reset();
        self.feet.iter_mut().for_each(FootLock::reset);
        self.warm = None;
    }

    /// Filters the limb loop's converged `targets` in place at time `t_s`
    /// (seconds, increasing), split as the module docs say: the leg targets
    /// by the One Euro [`OneEuroParams::POSITION_90HZ`]; every other target
    /// as its initial-pose target `initial[j]` (same One Euro) plus its
    /// offset from it in the hips frame (`world_from_hips`), low-passed by
    /// [`OFFSET_FILTER`] then [`OFFSET_STAGE`]. Returns how many samples
    /// were held (bad value or time). Allocation-free.
    ///
    /// Identity: targets that sit on the initial ones (zero offsets) come
    /// out as the filtered initial targets, and constant targets come out
    /// unchanged.
    pub fn filter_targets(
        &mut self,
        targets: &mut [Vec3; TARGET_COUNT],
        initial: &[Vec3; TARGET_COUNT],
        world_from_hips: Quat,
        t_s: f64,
    ) -> usize {
        let hips_from_world = world_from_hips.inverse();
        let mut offset_hs = [Vec3::ZERO; TARGET_COUNT];
        for j in 0..TARGET_COUNT {
            offset_hs[j] = hips_from_world * (targets[j] - initial[j]);
        }
        let mut base = *initial;
        let mut held = self.bank.filter_in_place(targets, t_s);
        held += self.base.filter_in_place(&mut base, t_s);
        for stage in self.offsets.iter_mut() {
            held += stage.filter_in_place(&mut offset_hs, t_s);
        }
        for j in 0..TARGET_COUNT {
            if !self.leg_target[j] {
                targets[j] = base[j] + world_from_hips * offset_hs[j];
            }
        }
        held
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

    /// The foot lock's contact height for `side` (world y, metres).
    pub fn foot_contact_y(&self, side: Side) -> f32 {
        self.feet[crate::egocentric::layout::side_index(side)]
            .params
            .contact_y_m
    }

    /// Passes both ankle goals through their foot locks at time `t_s`,
    /// each detected on its guide (`guides_ws[l]`: the ankle of the direct
    /// pose, [`FootLock::update_guided`]).
    pub fn lock_feet(
        &mut self,
        goals: &mut [EffectorGoal; LIMB_COUNT],
        guides_ws: &[Vec3; LIMB_COUNT],
        t_s: f64,
    ) {
        for side in Side::BOTH {
            let l = limb_index(side, true);
            let g = &mut goals[l];
            if !g.active {
                continue;
            }
            let out = self.feet[crate::egocentric::layout::side_index(side)].update_guided(
                t_s,
                guides_ws[l],
                g.position_ws,
            );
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

    fn split_filter(leg: &[usize]) -> Temporal {
        let mut leg_target = [false; TARGET_COUNT];
        for &j in leg {
            leg_target[j] = true;
        }
        Temporal::with_parts([FootLock::new(FootLockParams::REFERENCE); 2], leg_target)
    }

    #[test]
    fn the_target_offsets_go_through_two_first_order_stages() {
        // Initial targets still, the offset of target 0 steps by 1 mm after
        // frame 0: the output offset is the step response of two identical
        // first-order stages, y₂(n) = 1 − bⁿ − n·a·bⁿ (b = 1 − a, a the
        // per-frame factor of 2 Hz at 90 Hz; derived from y₁(n) = 1 − bⁿ and
        // y₂(n) = b·y₂(n−1) + a·y₁(n), y₂(0) = 0). The One Euro's β barely
        // opens the first stage (1 mm in one frame is a filtered speed of
        // ≈ 6 mm/s, +0.006 Hz), hence the 1 % tolerance; one stage would be
        // 1 − bⁿ (0.48 at n = 5 against 0.16). Target 1, a leg's, goes
        // through the plain One Euro on its absolute position instead.
        let mut f = split_filter(&[1]);
        let dt = 1.0 / 90.0;
        let initial = [Vec3::new(0.1, 1.0, 0.2); TARGET_COUNT];
        let mut t = initial;
        f.filter_targets(&mut t, &initial, Quat::IDENTITY, 0.0);
        assert_eq!(t, initial);
        let a = crate::filter::smoothing_alpha(OFFSET_FILTER.min_cutoff_hz, dt as f32);
        let b = 1.0 - a;
        let step = 1e-3;
        let mut leg = crate::filter::OneEuroVec3::new(OneEuroParams::POSITION_90HZ);
        leg.filter(initial[1], 0.0);
        for n in 1..=20 {
            let mut t = initial;
            t[0].x += step;
            t[1].x += step;
            let t_s = n as f64 * dt;
            f.filter_targets(&mut t, &initial, Quat::IDENTITY, t_s);
            let got = (t[0].x - initial[0].x) / step;
            let bn = b.powi(n);
            let expected = 1.0 - bn - n as f32 * a * bn;
            assert!((got - expected).abs() < 0.01, "n {n}: {got} vs {expected}");
            let leg_expected = leg.filter(initial[1] + Vec3::X * step, t_s).value;
            assert!((t[1] - leg_expected).length() < 1e-7, "n {n}");
            // The other targets (no offset) stay where they are.
            assert!((t[5] - initial[5]).length() < 1e-6);
        }
    }

    #[test]
    fn an_offset_fixed_to_the_hips_follows_their_turn_without_lag() {
        // Initial targets still, every target 10 cm in front of its initial
        // one in the hips frame while the hips turn at 2 rad/s: the offset
        // in the hips frame is constant, so it passes both stages unchanged
        // and the output is the input on every frame (a world-frame filter
        // would lag the turn by ≈ 0.16 s, ≈ 3 cm here).
        let mut f = split_filter(&[]);
        let initial = [Vec3::new(0.0, 1.0, 0.0); TARGET_COUNT];
        let offset_hs = Vec3::new(0.0, 0.0, 0.1);
        for n in 0..90 {
            let t_s = n as f64 / 90.0;
            let hips = Quat::from_rotation_y(2.0 * t_s as f32);
            let input = [initial[0] + hips * offset_hs; TARGET_COUNT];
            let mut t = input;
            f.filter_targets(&mut t, &initial, hips, t_s);
            for j in 0..TARGET_COUNT {
                assert!((t[j] - input[j]).length() < 1e-6, "frame {n} target {j}");
            }
        }
    }

    #[test]
    fn the_direct_motion_of_split_targets_sees_the_one_euro_only() {
        // Zero offsets, the initial targets moving: the output is the plain
        // One Euro of the initial targets (no lag added by the offset
        // stages), e.g. a clap that the direct pose already makes.
        let mut f = split_filter(&[]);
        let mut reference = crate::filter::OneEuroVec3::new(OneEuroParams::POSITION_90HZ);
        for n in 0..60 {
            let t_s = n as f64 / 90.0;
            let p = Vec3::new((6.0 * t_s as f32).sin() * 0.3, 1.2, 0.1);
            let initial = [p; TARGET_COUNT];
            let mut t = initial;
            f.filter_targets(&mut t, &initial, Quat::from_rotation_y(0.3), t_s);
            let expected = reference.filter(p, t_s).value;
            assert!((t[3] - expected).length() < 1e-6, "frame {n}");
        }
    }
}

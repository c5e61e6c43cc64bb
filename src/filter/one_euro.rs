//! The One Euro filter (Casiez, Roussel & Vogel, "1€ Filter: A Simple
//! Speed-based Low-pass Filter for Noisy Input in Interactive Systems",
//! CHI 2012) for `f32`, [`Vec3`] and unit [`Quat`] signals.
//!
//! # Why One Euro
//! The live solver needs a filter that is *causal* (it sees only the past),
//! adds little lag when the performer moves fast (a lagging hand misses the
//! face it should touch) and smooths strongly when the performer holds still
//! (where jitter is most visible). A fixed low-pass must trade one for the
//! other: a cutoff low enough to hide tracker noise on a still hand lags by
//! `v / (2π f_c)` metres on a moving one. A Kalman filter can do better but
//! needs a motion model and noise covariances per signal, which are hard to
//! tune for human motion and break down on the sudden starts and stops that
//! contacts produce. One Euro is a first-order low-pass whose cutoff rises
//! with the (low-passed) speed, `f_c = min_cutoff_hz + beta · |ẋ|`; it has
//! two intuitive parameters (the cutoff at rest, and how fast the cutoff
//! opens with speed), no model, constant cost and no allocation.
//!
//! # Definition (per sample, timestamps `t` in seconds)
//! With `Δt = t − t_prev`, `α(f) = 1 / (1 + τ/Δt)`, `τ = 1/(2π f)`:
//! `ẋ = (x − x_prev_raw)/Δt`, `ẋ̂ = ẋ̂_prev + α(d_cutoff_hz)(ẋ − ẋ̂_prev)`,
//! `f_c = min_cutoff_hz + beta·|ẋ̂|`, `x̂ = x̂_prev + α(f_c)(x − x̂_prev)`.
//! The derivative is taken on the raw input (so a ramp of slope `v` gives
//! `ẋ̂ → v` exactly and the steady-state lag is `v / (2π(min_cutoff_hz +
//! beta·v))` metres, i.e. a time lag `1/(2π f_c)`).
//!
//! For unit quaternions the input is first flipped to the hemisphere of the
//! previous output (q and −q are the same rotation), the low-pass step is
//! `slerp(x̂_prev, x, α)`, and the derivative is the angular velocity vector
//! (rad/s) between consecutive raw inputs, whose magnitude drives `f_c`.
//!
//! # Bad samples
//! A sample whose time step is not > 0 (repeated or backwards timestamp, NaN)
//! or whose value is not finite (or a zero quaternion) is not filtered: the
//! last output is returned again and [`FilterStep`] says why. The state is
//! left untouched, so the next good sample continues as if the bad one had
//! never arrived.

use glam::{Quat, Vec3};

/// The two tuning parameters of the One Euro filter plus the derivative
/// cutoff. Units: Hz for cutoffs; `beta` in Hz per unit of signal speed
/// (1/m for positions in metres, 1/rad for rotations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuroParams {
    /// Cutoff frequency at rest, Hz (> 0). Lower = smoother when still, more
    /// lag at low speed. The step-response time constant at rest is
    /// `τ = 1/(2π·min_cutoff_hz)` seconds.
    pub min_cutoff_hz: f32,
    /// How fast the cutoff rises with speed, Hz per (unit/s) (≥ 0). Higher =
    /// less lag when moving fast. 0 gives a plain first-order low-pass.
    pub beta: f32,
    /// Cutoff of the low-pass on the derivative, Hz (> 0). 1 Hz as in the
    /// paper; rarely needs changing.
    pub d_cutoff_hz: f32,
}

impl OneEuroParams {
    /// Defaults for joint positions in metres sampled at about 90 Hz
    /// (optical or inside-out mocap with ~1 mm noise): `min_cutoff_hz = 1`
    /// (τ ≈ 0.16 s at rest, noise std reduced ≈ 5× on a still joint),
    /// `beta = 3 /m` (at 1 m/s the cutoff is 4 Hz, at 2 m/s — a fast hand —
    /// 7 Hz, i.e. ≈ 23 ms of lag), `d_cutoff_hz = 1`.
    pub const POSITION_90HZ: OneEuroParams = OneEuroParams {
        min_cutoff_hz: 1.0,
        beta: 3.0,
        d_cutoff_hz: 1.0,
    };

    /// Defaults for joint rotations (radians) at about 90 Hz:
    /// `min_cutoff_hz = 1`, `beta = 0.5 /rad` (at 2π rad/s — one turn per
    /// second — the cutoff is ≈ 4 Hz), `d_cutoff_hz = 1`.
    pub const ROTATION_90HZ: OneEuroParams = OneEuroParams {
        min_cutoff_hz: 1.0,
        beta: 0.5,
        d_cutoff_hz: 1.0,
    };

    /// The time constant at rest, seconds: `1/(2π·min_cutoff_hz)`.
    pub fn rest_time_constant_s(&self) -> f32 {
        1.0 / (std::f32::consts::TAU * self.min_cutoff_hz)
    }
}

impl Default for OneEuroParams {
    /// [`OneEuroParams::POSITION_90HZ`].
    fn default() -> Self {
        Self::POSITION_90HZ
    }
}

/// Smoothing factor of a first-order low-pass with cutoff `cutoff_hz` for a
/// step of `dt_s` seconds: `1/(1 + τ/dt)`, `τ = 1/(2π f)`. In (0, 1] for
/// `dt_s > 0`; a non-positive cutoff is treated as a tiny one (α → 0).
pub fn smoothing_alpha(cutoff_hz: f32, dt_s: f32) -> f32 {
    let tau = 1.0 / (std::f32::consts::TAU * cutoff_hz.max(1e-6));
    1.0 / (1.0 + tau / dt_s)
}

/// What happened to one sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterStep {
    /// First good sample after construction or [`OneEuro::reset`]: the output
    /// is the input.
    Initialized,
    /// The sample was filtered.
    Filtered,
    /// The time step was ≤ 0 or not finite: last output held.
    HeldBadTime,
    /// The value was not finite (or a zero quaternion): last output held
    /// (the neutral value — 0, `Vec3::ZERO`, identity — before any good
    /// sample).
    HeldBadValue,
}

impl FilterStep {
    /// Whether the sample was rejected and the last output held.
    pub fn is_held(self) -> bool {
        matches!(self, FilterStep::HeldBadTime | FilterStep::HeldBadValue)
    }
}

/// One filter output: the value and what happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filtered<T> {
    /// The filtered value (the held last output when `step.is_held()`).
    pub value: T,
    /// How the sample was treated.
    pub step: FilterStep,
}

/// A signal type the One Euro filter can smooth: `f32`, [`Vec3`] or unit
/// [`Quat`]. Sealed: the three implementations are the only ones.
pub trait OneEuroSignal: Copy + std::fmt::Debug + sealed::Sealed {
    /// Derivative type (the same for scalars and vectors, an angular velocity
    /// vector in rad/s for quaternions).
    type Deriv: Copy + std::fmt::Debug;
    /// Value output before any good sample.
    const NEUTRAL: Self;
    /// Zero derivative.
    const ZERO_DERIV: Self::Deriv;
    /// Whether the value can be filtered (finite; non-zero quaternion).
    fn is_valid(self) -> bool;
    /// The value made ready for filtering against the previous output:
    /// identity for scalars/vectors; normalised and flipped to the hemisphere
    /// of `prev_out` for quaternions.
    fn prepare(self, prev_out: Self) -> Self;
    /// `(self − prev) / dt`.
    fn derivative(self, prev: Self, dt_s: f32) -> Self::Deriv;
    /// Low-pass step on a derivative.
    fn lerp_deriv(a: Self::Deriv, b: Self::Deriv, alpha: f32) -> Self::Deriv;
    /// Magnitude of a derivative.
    fn deriv_norm(d: Self::Deriv) -> f32;
    /// Low-pass step on the value.
    fn lerp_value(a: Self, b: Self, alpha: f32) -> Self;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for glam::Vec3 {}
    impl Sealed for glam::Quat {}
}

/// The linear signals (a scalar, a vector): the derivative is the difference
/// quotient, both lerps are plain, and the speed is the derivative's
/// magnitude (`$norm`).
macro_rules! linear_signal {
    ($t:ty, $zero:expr, $norm:expr) => {
        impl OneEuroSignal for $t {
            type Deriv = $t;
            const NEUTRAL: $t = $zero;
            const ZERO_DERIV: $t = $zero;
            fn is_valid(self) -> bool {
                self.is_finite()
            }
            fn prepare(self, _: $t) -> $t {
                self
            }
            fn derivative(self, prev: $t, dt_s: f32) -> $t {
                (self - prev) / dt_s
            }
            fn lerp_deriv(a: $t, b: $t, alpha: f32) -> $t {
                a + alpha * (b - a)
            }
            fn deriv_norm(d: $t) -> f32 {
                $norm(d)
            }
            fn lerp_value(a: $t, b: $t, alpha: f32) -> $t {
                a + alpha * (b - a)
            }
        }
    };
}

linear_signal!(f32, 0.0, f32::abs);
linear_signal!(Vec3, Vec3::ZERO, Vec3::length);

impl OneEuroSignal for Quat {
    type Deriv = Vec3;
    const NEUTRAL: Quat = Quat::IDENTITY;
    const ZERO_DERIV: Vec3 = Vec3::ZERO;
    fn is_valid(self) -> bool {
        self.is_finite() && self.length_squared() > 1e-12
    }
    fn prepare(self, prev_out: Quat) -> Quat {
        let q = self.normalize();
        if q.dot(prev_out) < 0.0 {
            -q
        } else {
            q
        }
    }
    /// World-frame angular velocity taking `prev` to `self` in `dt_s`:
    /// `log(self · prev⁻¹) · 2 / dt` (shortest way, sign-invariant).
    fn derivative(self, prev: Quat, dt_s: f32) -> Vec3 {
        let mut d = self * prev.conjugate();
        if d.w < 0.0 {
            d = -d;
        }
        let (axis, angle) = d.normalize().to_axis_angle();
        if angle.is_finite() && axis.is_finite() {
            axis * (angle / dt_s)
        } else {
            Vec3::ZERO
        }
    }
    fn lerp_deriv(a: Vec3, b: Vec3, alpha: f32) -> Vec3 {
        a + alpha * (b - a)
    }
    fn deriv_norm(d: Vec3) -> f32 {
        d.length()
    }
    fn lerp_value(a: Quat, b: Quat, alpha: f32) -> Quat {
        // `b` is already in `a`'s hemisphere (see `prepare`).
        a.slerp(b, alpha).normalize()
    }
}

/// A One Euro filter over one signal of type `T` (see the module docs).
/// Allocation-free, `Copy`; one per joint channel.
#[derive(Clone, Copy, Debug)]
pub struct OneEuro<T: OneEuroSignal> {
    /// Parameters (may be changed between samples).
    pub params: OneEuroParams,
    state: Option<State<T>>,
}

#[derive(Clone, Copy, Debug)]
struct State<T: OneEuroSignal> {
    t_s: f64,
    raw: T,
    out: T,
    deriv: T::Deriv,
}

/// One Euro filter on a scalar.
pub type OneEuroF32 = OneEuro<f32>;
/// One Euro filter on a 3-vector (e.g. a joint position in metres).
pub type OneEuroVec3 = OneEuro<Vec3>;
/// One Euro filter on a unit quaternion (e.g. a joint rotation).
pub type OneEuroQuat = OneEuro<Quat>;

impl<T: OneEuroSignal> OneEuro<T> {
    /// A filter with `params` and no history.
    pub fn new(params: OneEuroParams) -> Self {
        Self {
            params,
            state: None,
        }
    }

    /// Forgets the history: the next good sample is passed through.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// The last output (the neutral value before any good sample).
    pub fn last(&self) -> T {
        self.state.map_or(T::NEUTRAL, |s| s.out)
    }

    /// Filters sample `x` taken at time `t_s` (seconds, any origin, must
    /// increase). See the module docs for the formula and for bad samples.
    pub fn filter(&mut self, x: T, t_s: f64) -> Filtered<T> {
        let last = self.last();
        if !x.is_valid() {
            return Filtered {
                value: last,
                step: FilterStep::HeldBadValue,
            };
        }
        let Some(s) = self.state else {
            if !t_s.is_finite() {
                return Filtered {
                    value: last,
                    step: FilterStep::HeldBadTime,
                };
            }
            let x = x.prepare(T::NEUTRAL);
            self.state = Some(State {
                t_s,
                raw: x,
                out: x,
                deriv: T::ZERO_DERIV,
            });
            return Filtered {
                value: x,
                step: FilterStep::Initialized,
            };
        };
        let dt = (t_s - s.t_s) as f32;
        if !(dt > 0.0 && dt.is_finite()) {
            return Filtered {
                value: last,
                step: FilterStep::HeldBadTime,
            };
        }
        let x = x.prepare(s.out);
        let p = self.params;
        let d = T::lerp_deriv(
            s.deriv,
            x.derivative(s.raw, dt),
            smoothing_alpha(p.d_cutoff_hz, dt),
        );
        let cutoff = p.min_cutoff_hz + p.beta.max(0.0) * T::deriv_norm(d);
        let out = T::lerp_value(s.out, x, smoothing_alpha(cutoff, dt));
        self.state = Some(State {
            t_s,
            raw: x,
            out,
            deriv: d,
        });
        Filtered {
            value: out,
            step: FilterStep::Filtered,
        }
    }
}

/// One [`OneEuro`] filter per channel (e.g. per joint) sharing one
/// parameter set, for filtering a whole pose per frame. Allocates once in
/// [`OneEuroBank::new`]; [`OneEuroBank::filter_in_place`] does not allocate.
#[derive(Clone, Debug)]
pub struct OneEuroBank<T: OneEuroSignal> {
    filters: Vec<OneEuro<T>>,
}

impl<T: OneEuroSignal> OneEuroBank<T> {
    /// `channels` filters with `params`.
    pub fn new(channels: usize, params: OneEuroParams) -> Self {
        Self {
            filters: vec![OneEuro::new(params); channels],
        }
    }

    /// Number of channels.
    pub fn len(&self) -> usize {
        self.filters.len()
    }

    /// Whether the bank has no channel.
    pub fn is_empty(&self) -> bool {
        self.filters.is_empty()
    }

    /// Sets the parameters of every channel.
    pub fn set_params(&mut self, params: OneEuroParams) {
        self.filters.iter_mut().for_each(|f| f.params = params);
    }

    /// Resets every channel.
    pub fn reset(&mut self) {
        self.filters.iter_mut().for_each(OneEuro::reset);
    }

    /// Replaces each `values[i]` by the output of channel `i` at time `t_s`
    /// and returns how many samples were held (bad value or time, see
    /// [`FilterStep`]). Extra values beyond [`OneEuroBank::len`] are left
    /// untouched and counted as held.
    pub fn filter_in_place(&mut self, values: &mut [T], t_s: f64) -> usize {
        let mut held = values.len().saturating_sub(self.filters.len());
        for (v, f) in values.iter_mut().zip(&mut self.filters) {
            let r = f.filter(*v, t_s);
            held += r.step.is_held() as usize;
            *v = r.value;
        }
        held
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;

    const DT: f64 = 1.0 / 90.0;

    fn std_dev(v: &[Vec3]) -> f32 {
        let m = v.iter().copied().sum::<Vec3>() / v.len() as f32;
        (v.iter().map(|x| x.distance_squared(m)).sum::<f32>() / v.len() as f32).sqrt()
    }

    #[test]
    fn constant_passes_unchanged() {
        // A constant input has zero derivative and every low-pass step is
        // x̂ + α(x − x̂) with x̂ = x: the output is the input exactly.
        let c = Vec3::new(0.3, 1.2, -0.7);
        let mut f = OneEuroVec3::new(OneEuroParams::default());
        for i in 0..200 {
            assert_eq!(f.filter(c, i as f64 * DT).value, c);
        }
        let q = Quat::from_rotation_y(0.8);
        let mut fq = OneEuroQuat::new(OneEuroParams::ROTATION_90HZ);
        for i in 0..200 {
            assert!(fq.filter(q, i as f64 * DT).value.dot(q) > 1.0 - 1e-6);
        }
    }

    #[test]
    fn step_follows_the_time_constant() {
        // With beta = 0 the filter is a first-order low-pass: after n samples
        // of a unit step the remaining error is exactly (1 − α)^n, and
        // (1 − α)^(τ/dt) ≈ e^{-1} (within the discretisation error
        // dt/(2τ) ≈ 3.5 % at 90 Hz, 1 Hz).
        let p = OneEuroParams {
            min_cutoff_hz: 1.0,
            beta: 0.0,
            d_cutoff_hz: 1.0,
        };
        let mut f = OneEuroF32::new(p);
        f.filter(0.0, 0.0);
        let a = smoothing_alpha(1.0, DT as f32);
        let mut y = 0.0;
        for n in 1..=300 {
            y = f.filter(1.0, n as f64 * DT).value;
            let expected = 1.0 - (1.0 - a).powi(n);
            assert!(
                (y - expected).abs() < 1e-5,
                "n={n} y={y} expected={expected}"
            );
            if n as f64 * DT >= p.rest_time_constant_s() as f64
                && n as f64 * DT < p.rest_time_constant_s() as f64 + DT
            {
                // One time constant: ≈ 1 − 1/e = 0.632.
                assert!((y - 0.632).abs() < 0.03, "y(τ) = {y}");
            }
        }
        assert!((y - 1.0).abs() < 1e-4);
        // With beta > 0 the cutoff only rises, so the step converges at
        // least as fast as the beta = 0 curve.
        let mut g = OneEuroF32::new(OneEuroParams::default());
        g.filter(0.0, 0.0);
        for n in 1..=60 {
            let y = g.filter(1.0, n as f64 * DT).value;
            assert!(1.0 - y <= (1.0 - a).powi(n) + 1e-6);
        }
    }

    #[test]
    fn noise_on_still_signal_is_reduced() {
        // 90 Hz, uniform noise of half-width 2 mm per axis (std 1.15 mm) on
        // a still joint. A plain low-pass at 1 Hz would reduce the std by
        // sqrt(α/(2 − α)) ≈ 0.18 (α = 0.065); the speed term could open the
        // cutoff on noise, but the derivative low-pass keeps |ẋ̂| ≈ 0.01 m/s
        // here (cutoff +3 %). Measured 0.180; stated bound: ratio ≤ 0.22
        // (≥ 4.5× less).
        let mut r = Rng(42);
        let c = Vec3::new(0.1, 0.9, 0.2);
        let mut f = OneEuroVec3::new(OneEuroParams::default());
        let (mut raw, mut out) = (Vec::new(), Vec::new());
        for i in 0..2000 {
            let x = c + r.vec3(0.002);
            let y = f.filter(x, i as f64 * DT).value;
            if i >= 200 {
                raw.push(x);
                out.push(y);
            }
        }
        let ratio = std_dev(&out) / std_dev(&raw);
        assert!(ratio < 0.22, "std ratio {ratio}");
    }

    #[test]
    fn fast_ramp_lag_is_bounded() {
        // A ramp at v = 2 m/s: the derivative converges to v, the cutoff to
        // f = 1 + 3·2 = 7 Hz and the lag to v·τ = v/(2π f) ≈ 4.55 cm
        // (22.7 ms). Stated bound: lag ≤ 1.05 × that once settled (0.5 s).
        let v = Vec3::new(2.0, 0.0, 0.0);
        let p = OneEuroParams::default();
        let mut f = OneEuroVec3::new(p);
        let bound =
            v.length() / (std::f32::consts::TAU * (p.min_cutoff_hz + p.beta * v.length())) * 1.05;
        for i in 0..180 {
            let t = i as f64 * DT;
            let x = v * t as f32;
            let y = f.filter(x, t).value;
            if t > 0.5 {
                let lag = (x - y).length();
                assert!(
                    lag < bound && lag > 0.8 * bound / 1.05,
                    "lag {lag} bound {bound}"
                );
            }
        }
    }

    #[test]
    fn bank_matches_single_filters() {
        // Channel i of the bank is exactly a lone filter fed channel i.
        let mut bank = OneEuroBank::<Vec3>::new(2, OneEuroParams::default());
        let mut lone = OneEuroVec3::new(OneEuroParams::default());
        for i in 0..20 {
            let t = i as f64 * DT;
            let x = Vec3::new(t as f32, 0.0, 0.0);
            let mut v = [x, if i == 5 { Vec3::NAN } else { Vec3::Y }, Vec3::ZERO];
            let held = bank.filter_in_place(&mut v, t);
            assert_eq!(held, if i == 5 { 2 } else { 1 });
            assert_eq!(v[0], lone.filter(x, t).value);
            assert_eq!(v[1], Vec3::Y);
        }
    }

    #[test]
    fn variable_dt_and_bad_samples() {
        let mut f = OneEuroF32::new(OneEuroParams::default());
        assert_eq!(
            f.filter(f32::NAN, 0.0),
            Filtered {
                value: 0.0,
                step: FilterStep::HeldBadValue
            }
        );
        assert_eq!(f.filter(1.0, 0.0).step, FilterStep::Initialized);
        let y1 = f.filter(2.0, 0.01).value;
        // Repeated and backwards timestamps, NaN time and NaN value: held.
        assert_eq!(
            f.filter(5.0, 0.01),
            Filtered {
                value: y1,
                step: FilterStep::HeldBadTime
            }
        );
        assert_eq!(
            f.filter(5.0, 0.0),
            Filtered {
                value: y1,
                step: FilterStep::HeldBadTime
            }
        );
        assert_eq!(
            f.filter(5.0, f64::NAN),
            Filtered {
                value: y1,
                step: FilterStep::HeldBadTime
            }
        );
        assert_eq!(
            f.filter(f32::INFINITY, 0.02),
            Filtered {
                value: y1,
                step: FilterStep::HeldBadValue
            }
        );
        // The state was untouched: the same as a fresh filter fed the good
        // samples only.
        let mut g = OneEuroF32::new(OneEuroParams::default());
        g.filter(1.0, 0.0);
        g.filter(2.0, 0.01);
        assert_eq!(f.filter(3.0, 0.05).value, g.filter(3.0, 0.05).value);
        // Larger dt → larger alpha: a step is followed further in one sample.
        let (mut a, mut b) = (
            OneEuroF32::new(OneEuroParams::default()),
            OneEuroF32::new(OneEuroParams::default()),
        );
        a.filter(0.0, 0.0);
        b.filter(0.0, 0.0);
        assert!(a.filter(1.0, 0.05).value > b.filter(1.0, 0.01).value);
        f.reset();
        assert_eq!(f.filter(7.0, 9.0).value, 7.0);
    }

    #[test]
    fn quaternion_step_follows_the_time_constant() {
        // beta = 0: slerp(x̂, x, α) shortens the remaining angle by exactly
        // (1 − α) each sample, so after n samples of a 1 rad step about X
        // the angle left is (1 − α)^n rad.
        let p = OneEuroParams {
            beta: 0.0,
            ..OneEuroParams::ROTATION_90HZ
        };
        let a = smoothing_alpha(p.min_cutoff_hz, DT as f32);
        let mut f = OneEuroQuat::new(p);
        f.filter(Quat::IDENTITY, 0.0);
        let target = Quat::from_rotation_x(1.0);
        for n in 1..200 {
            let y = f.filter(target, n as f64 * DT).value;
            let left = y.angle_between(target);
            assert!((left - (1.0 - a).powi(n)).abs() < 2e-3, "n={n}: {left}");
        }
    }

    #[test]
    fn quaternion_never_flips_and_ignores_sign() {
        // Inputs alternate between q and −q (the same rotation) while slowly
        // turning: the output must stay continuous in sign (dot with the
        // previous output > 0), finite, unit, and equal the filter fed a
        // sign-consistent stream.
        let mut r = Rng(7);
        let mut f = OneEuroQuat::new(OneEuroParams::ROTATION_90HZ);
        let mut g = OneEuroQuat::new(OneEuroParams::ROTATION_90HZ);
        let mut prev: Option<Quat> = None;
        for i in 0..500 {
            let t = i as f64 * DT;
            let q = Quat::from_rotation_y(t as f32 * 1.5)
                * Quat::from_rotation_x(0.01 * r.range(-1.0, 1.0));
            let signed = if i % 2 == 0 { q } else { -q };
            let y = f.filter(signed, t).value;
            let z = g.filter(q, t).value;
            assert!(y.is_finite() && (y.length() - 1.0).abs() < 1e-4);
            assert!(y.dot(z).abs() > 1.0 - 1e-5);
            if let Some(p) = prev {
                assert!(y.dot(p) > 0.0, "sign flip at {i}");
            }
            prev = Some(y);
        }
        // Zero and NaN quaternions are held.
        let last = f.last();
        assert_eq!(
            f.filter(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0), 100.0).value,
            last
        );
        assert_eq!(
            f.filter(Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0), 100.0)
                .value,
            last
        );
        // A half-turn step converges to the target without NaN.
        let mut h = OneEuroQuat::new(OneEuroParams::ROTATION_90HZ);
        h.filter(Quat::IDENTITY, 0.0);
        let target = Quat::from_rotation_z(std::f32::consts::PI);
        let mut y = Quat::IDENTITY;
        for n in 1..400 {
            y = h.filter(target, n as f64 * DT).value;
            assert!(y.is_finite());
        }
        assert!(y.dot(target).abs() > 1.0 - 1e-4);
    }
}

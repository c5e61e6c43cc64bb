//! Planted-foot detection and foot locking (removes foot skate, §5.1.1 of
//! the paper: only the feet's height is constrained, so they slide).
//!
//! # Detector
//! A foot point (ankle, ball or toe joint, world space, metres) is
//! *planted* when its height above its floor contact height is below
//! `h_on_m` **and** its horizontal (x, z) speed is below `v_on_mps`; it
//! stays planted until the height exceeds `h_off_m` **or** the speed
//! exceeds `v_off_mps` (`h_off > h_on`, `v_off > v_on`: hysteresis, so
//! noise around one threshold cannot make it chatter). "Height above the
//! floor" is `y − contact_y_m`, where `contact_y_m` is the height this foot
//! point has when the foot stands flat on the floor (about 0.08 m for an
//! ankle of a 1.75 m adult, ≈ 0 for a toe tip); the floor is `y = 0` in
//! the conventions of the crate.
//!
//! # Scaling by standing height
//! [`FootLockParams::REFERENCE`] is tuned for a performer of standing height
//! [`REFERENCE_HEIGHT_M`] = 1.75 m. [`FootLockParams::scaled`] multiplies
//! every length and speed threshold (and `contact_y_m`, `max_offset_m`) by
//! `height_m / 1.75`: a child's steps are shorter and slower in metres at the
//! same cadence, and its ankle is lower. (Time constants — blend, speed
//! filter — are not scaled.)
//!
//! # Lock
//! While planted the output is the *anchor*: the foot's position when it was
//! planted (x and z locked, y held at the planted height), even if the input
//! slides slowly. On unlock the output blends from the anchor back to the
//! input with a smoothstep over `blend_s` seconds, so there is no pop: the
//! per-frame jump is at most `|Δinput| + 1.5 · |input − anchor| · Δt /
//! blend_s`. A lock also releases when the input drifts more than
//! `max_offset_m` horizontally from the anchor (a missed lift), so the
//! locked foot cannot stay arbitrarily far from the performer's. A release
//! always runs its whole blend before the foot can lock again (then at the
//! input position, where the blended output has arrived), so a slow slide
//! longer than `max_offset_m` becomes a few short locked steps, never a
//! re-lock at the old anchor.
//!
//! Live use: [`FootLock::update`] (causal, allocation-free, one per foot).
//! Offline use: [`plan_offline`] (non-causal: median-filtered speeds and
//! heights, short spans dropped) then [`lock_offline`].

use glam::Vec3;

use super::one_euro::smoothing_alpha;

/// Standing height, metres, at which [`FootLockParams::REFERENCE`] applies.
pub const REFERENCE_HEIGHT_M: f32 = 1.75;

/// Thresholds of the planted-foot detector and the lock (see the module
/// docs). Lengths in metres, speeds in m/s, times in seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootLockParams {
    /// Height of the foot point when the foot stands flat, metres.
    pub contact_y_m: f32,
    /// Plant when the height above `contact_y_m` is below this, metres.
    pub h_on_m: f32,
    /// Unplant when the height above `contact_y_m` exceeds this (> `h_on_m`).
    pub h_off_m: f32,
    /// Plant when the horizontal speed is below this, m/s.
    pub v_on_mps: f32,
    /// Unplant when the horizontal speed exceeds this (> `v_on_mps`), m/s.
    pub v_off_mps: f32,
    /// Duration of the blend back to the input after an unlock, s.
    pub blend_s: f32,
    /// Release when the input is this far (x, z) from the anchor, metres.
    pub max_offset_m: f32,
    /// Cutoff of the first-order low-pass on the live horizontal speed, Hz
    /// (the raw finite difference of a 1 mm-noise tracker at 90 Hz is
    /// ±0.1 m/s, as large as `v_on`).
    pub speed_cutoff_hz: f32,
    /// Offline only: planted spans shorter than this are dropped, s.
    pub min_span_s: f32,
}

impl FootLockParams {
    /// Values for a 1.75 m adult, ankle joint as the foot point:
    /// contact 0.08 m, h_on 0.03 m, h_off 0.05 m, v_on 0.15 m/s,
    /// v_off 0.30 m/s, blend 0.15 s, max offset 0.10 m, speed filter 4 Hz,
    /// minimum span 0.1 s. A walking foot in swing moves at 1–4 m/s and
    /// rises 5–15 cm; a planted one slides < 5 cm/s in clean data.
    pub const REFERENCE: FootLockParams = FootLockParams {
        contact_y_m: 0.08,
        h_on_m: 0.03,
        h_off_m: 0.05,
        v_on_mps: 0.15,
        v_off_mps: 0.30,
        blend_s: 0.15,
        max_offset_m: 0.10,
        speed_cutoff_hz: 4.0,
        min_span_s: 0.1,
    };

    /// These parameters with lengths and speeds scaled by
    /// `height_m / REFERENCE_HEIGHT_M` (see the module docs). A non-finite
    /// or non-positive `height_m` leaves them unchanged.
    pub fn scaled(&self, height_m: f32) -> FootLockParams {
        let s = if height_m.is_finite() && height_m > 0.0 {
            height_m / REFERENCE_HEIGHT_M
        } else {
            1.0
        };
        FootLockParams {
            contact_y_m: self.contact_y_m * s,
            h_on_m: self.h_on_m * s,
            h_off_m: self.h_off_m * s,
            v_on_mps: self.v_on_mps * s,
            v_off_mps: self.v_off_mps * s,
            max_offset_m: self.max_offset_m * s,
            ..*self
        }
    }

    /// The hysteresis rule: the next planted state given the current one,
    /// the height above contact (m) and the horizontal speed (m/s).
    /// Non-finite measurements keep the current state.
    pub fn next_planted(&self, planted: bool, height_m: f32, speed_mps: f32) -> bool {
        if !(height_m.is_finite() && speed_mps.is_finite()) {
            return planted;
        }
        if planted {
            height_m <= self.h_off_m && speed_mps <= self.v_off_mps
        } else {
            height_m < self.h_on_m && speed_mps < self.v_on_mps
        }
    }
}

impl Default for FootLockParams {
    /// [`FootLockParams::REFERENCE`].
    fn default() -> Self {
        Self::REFERENCE
    }
}

/// State of one foot's lock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FootState {
    /// Not planted; output = input.
    Free,
    /// Planted; output = `anchor_ws`.
    Planted {
        /// Locked position, world space, metres.
        anchor_ws: Vec3,
    },
    /// Just unlocked; output blends from `anchor_ws` to the input.
    Releasing {
        /// The position released from, world space, metres.
        anchor_ws: Vec3,
        /// Seconds since the release.
        elapsed_s: f32,
    },
}

/// Output of one [`FootLock::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootLockOutput {
    /// Foot position to use, world space, metres.
    pub position_ws: Vec3,
    /// Whether the detector says the foot is planted this frame (the lock
    /// may still be finishing a release blend).
    pub planted: bool,
    /// Weight of the anchor in the output: 1 planted, 0 free, in between
    /// while releasing.
    pub lock_weight: f32,
}

/// Causal planted-foot detector and lock for one foot (see the module
/// docs). Allocation-free, `Copy`.
#[derive(Clone, Copy, Debug)]
pub struct FootLock {
    /// Thresholds (already scaled to the performer).
    pub params: FootLockParams,
    state: FootState,
    detector_planted: bool,
    last_t_s: Option<f64>,
    prev_input_ws: Vec3,
    speed_mps: f32,
    last_output: Vec3,
    /// The guide's position when the current plant began (the drift
    /// release compares the guide with it, [`FootLock::update_guided`]).
    guide_anchor_ws: Vec3,
}

/// `3s² − 2s³` on [0, 1] (clamped): C¹ ease with maximum slope 1.5.
fn smoothstep(s: f32) -> f32 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

fn horizontal(v: Vec3) -> f32 {
    (v.x * v.x + v.z * v.z).sqrt()
}

impl FootLock {
    /// A lock with `params` (scale them first with
    /// [`FootLockParams::scaled`]), in the free state.
    pub fn new(params: FootLockParams) -> Self {
        Self {
            params,
            state: FootState::Free,
            detector_planted: false,
            last_t_s: None,
            prev_input_ws: Vec3::ZERO,
            speed_mps: 0.0,
            last_output: Vec3::ZERO,
            guide_anchor_ws: Vec3::ZERO,
        }
    }

    /// Back to the free state with no history.
    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }

    /// The current state.
    pub fn state(&self) -> FootState {
        self.state
    }

    /// Feeds the foot position `foot_ws` (world, metres) at time `t_s`
    /// (seconds, increasing). The first sample only initialises the speed
    /// estimate (speed 0). A sample with a non-finite position or a time step
    /// ≤ 0 is ignored and the last output returned.
    pub fn update(&mut self, t_s: f64, foot_ws: Vec3) -> FootLockOutput {
        self.update_guided(t_s, foot_ws, foot_ws)
    }

    /// [`FootLock::update`] with the detector fed by another track of the
    /// same foot: `guide_ws` decides planted or not (its height above
    /// `contact_y_m` and its filtered horizontal speed), `foot_ws` is the
    /// point locked and returned. The solver passes the foot of the direct
    /// pose as the guide (it follows the performer's foot, whose plants
    /// are clean) and the solved goal as the foot: a goal that slides
    /// because the solve moves it is still pinned, where a detector on the
    /// goal itself would read the slide as a step. The drift release
    /// (`max_offset_m`) also watches the guide: the performer's foot
    /// sliding away is a missed lift, the solve's goal sliding away is
    /// what the lock removes. With `guide_ws == foot_ws` this is
    /// [`FootLock::update`].
    pub fn update_guided(&mut self, t_s: f64, guide_ws: Vec3, foot_ws: Vec3) -> FootLockOutput {
        let p = self.params;
        let held = FootLockOutput {
            position_ws: self.last_output,
            planted: self.detector_planted,
            lock_weight: self.lock_weight(),
        };
        if !foot_ws.is_finite() || !guide_ws.is_finite() || !t_s.is_finite() {
            return held;
        }
        let dt = match self.last_t_s {
            None => 0.0,
            Some(t0) => {
                let dt = (t_s - t0) as f32;
                if !(dt > 0.0) {
                    return held;
                }
                dt
            }
        };
        if dt > 0.0 {
            let raw = horizontal(guide_ws - self.prev_input_ws) / dt;
            self.speed_mps += smoothing_alpha(p.speed_cutoff_hz, dt) * (raw - self.speed_mps);
        }
        self.last_t_s = Some(t_s);
        self.prev_input_ws = guide_ws;
        self.detector_planted = p.next_planted(
            self.detector_planted,
            guide_ws.y - p.contact_y_m,
            self.speed_mps,
        );
        let planted = self.detector_planted;
        let was_planted = matches!(self.state, FootState::Planted { .. });
        self.state = match self.state {
            FootState::Free if planted => FootState::Planted { anchor_ws: foot_ws },
            FootState::Free => FootState::Free,
            FootState::Planted { anchor_ws } => {
                if !planted || horizontal(guide_ws - self.guide_anchor_ws) > p.max_offset_m {
                    FootState::Releasing {
                        anchor_ws,
                        elapsed_s: 0.0,
                    }
                } else {
                    FootState::Planted { anchor_ws }
                }
            }
            // A release always completes its blend (so a forced release by
            // `max_offset_m` cannot re-lock at the old anchor); at its end
            // the weight is 1 and the output is the input, so planting there
            // again does not pop.
            FootState::Releasing {
                anchor_ws,
                elapsed_s,
            } => {
                let e = elapsed_s + dt;
                match (e >= p.blend_s, planted) {
                    (false, _) => FootState::Releasing {
                        anchor_ws,
                        elapsed_s: e,
                    },
                    (true, true) => FootState::Planted { anchor_ws: foot_ws },
                    (true, false) => FootState::Free,
                }
            }
        };
        if !was_planted && matches!(self.state, FootState::Planted { .. }) {
            self.guide_anchor_ws = guide_ws;
        }
        let out = match self.state {
            FootState::Free => foot_ws,
            FootState::Planted { anchor_ws } => anchor_ws,
            FootState::Releasing {
                anchor_ws,
                elapsed_s,
            } => {
                let w = smoothstep(elapsed_s / p.blend_s.max(1e-6));
                anchor_ws.lerp(foot_ws, w)
            }
        };
        self.last_output = out;
        FootLockOutput {
            position_ws: out,
            planted,
            lock_weight: self.lock_weight(),
        }
    }

    fn lock_weight(&self) -> f32 {
        match self.state {
            FootState::Free => 0.0,
            FootState::Planted { .. } => 1.0,
            FootState::Releasing { elapsed_s, .. } => {
                1.0 - smoothstep(elapsed_s / self.params.blend_s.max(1e-6))
            }
        }
    }
}

/// A planted span of a take: frames `start..end` (end exclusive) and the
/// anchor the foot is locked to over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantedSpan {
    /// First planted frame.
    pub start: usize,
    /// One past the last planted frame.
    pub end: usize,
    /// Locked position, world, metres: the per-axis median of the input
    /// over the span (non-causal, so the lock sits in the middle of any slow
    /// slide instead of at its start).
    pub anchor_ws: Vec3,
}

fn median_in_place(v: &mut [f32]) -> f32 {
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

/// Median filter with a centred window of `2·half + 1` samples (shrunk at
/// the edges).
fn median_filter(x: &[f32], half: usize) -> Vec<f32> {
    let mut buf = Vec::with_capacity(2 * half + 1);
    (0..x.len())
        .map(|i| {
            buf.clear();
            buf.extend(
                x[i.saturating_sub(half)..(i + half + 1).min(x.len())]
                    .iter()
                    .copied()
                    .filter(|v| v.is_finite()),
            );
            if buf.is_empty() {
                f32::NAN
            } else {
                median_in_place(&mut buf)
            }
        })
        .collect()
}

/// Finds the planted spans of one foot over a whole take (non-causal).
///
/// `positions_ws[i]` is the foot point at frame `i` (world, metres), frames
/// `dt_s` seconds apart; `params` already scaled. Horizontal speed is the
/// central difference (one-sided at the ends); speed and height are
/// median-filtered over a centred 0.1 s window (which removes tracker spikes
/// without the lag of a causal filter); then the hysteresis rule of
/// [`FootLockParams::next_planted`] runs forward; spans shorter than
/// `min_span_s` are dropped. Non-finite samples never start a span.
/// Returns no span for fewer than 2 frames or `dt_s` not > 0.
pub fn plan_offline(positions_ws: &[Vec3], dt_s: f32, params: &FootLockParams) -> Vec<PlantedSpan> {
    let n = positions_ws.len();
    if n < 2 || !(dt_s > 0.0 && dt_s.is_finite()) {
        return Vec::new();
    }
    let speed: Vec<f32> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            horizontal(positions_ws[b] - positions_ws[a]) / ((b - a) as f32 * dt_s)
        })
        .collect();
    let height: Vec<f32> = positions_ws
        .iter()
        .map(|p| p.y - params.contact_y_m)
        .collect();
    let half = ((0.05 / dt_s).round() as usize).max(1);
    let (speed, height) = (median_filter(&speed, half), median_filter(&height, half));
    let min_len = (params.min_span_s / dt_s).ceil() as usize;
    let mut spans = Vec::new();
    let mut planted = false;
    let mut start = 0;
    for i in 0..=n {
        let now = i < n
            && positions_ws[i].is_finite()
            && params.next_planted(planted, height[i], speed[i]);
        if now && !planted {
            start = i;
        }
        if !now && planted && i - start >= min_len.max(1) {
            spans.push(span_with_anchor(positions_ws, start, i));
        }
        planted = now;
    }
    spans
}

fn span_with_anchor(positions_ws: &[Vec3], start: usize, end: usize) -> PlantedSpan {
    let mut buf: Vec<f32> = Vec::with_capacity(end - start);
    let mut axis = |k: usize| {
        buf.clear();
        buf.extend(positions_ws[start..end].iter().map(|p| p[k]));
        median_in_place(&mut buf)
    };
    let anchor_ws = Vec3::new(axis(0), axis(1), axis(2));
    PlantedSpan {
        start,
        end,
        anchor_ws,
    }
}

/// Applies planted spans (from [`plan_offline`]) to a take: inside a span the
/// output is the span's anchor; within `params.blend_s` before a span starts
/// and after it ends the output blends (smoothstep) between the input and the
/// anchor, so there is no pop on either side (non-causal: the blend-in looks
/// ahead). Where two blends overlap the stronger lock wins. Output has the
/// length of `positions_ws`; spans out of range are clipped.
pub fn lock_offline(
    positions_ws: &[Vec3],
    dt_s: f32,
    spans: &[PlantedSpan],
    params: &FootLockParams,
) -> Vec<Vec3> {
    let n = positions_ws.len();
    let mut weight = vec![0.0f32; n];
    let mut anchor = positions_ws.to_vec();
    let blend_frames = if dt_s > 0.0 && dt_s.is_finite() {
        params.blend_s / dt_s
    } else {
        0.0
    };
    let mut put = |i: usize, w: f32, a: Vec3, weight: &mut [f32]| {
        if w > weight[i] {
            weight[i] = w;
            anchor[i] = a;
        }
    };
    for s in spans {
        let (start, end) = (s.start.min(n), s.end.min(n));
        for i in start..end {
            put(i, 1.0, s.anchor_ws, &mut weight);
        }
        let b = blend_frames.ceil() as usize;
        for k in 1..=b {
            let w = 1.0 - smoothstep(k as f32 / blend_frames.max(1e-6));
            if k <= start && start < n + k {
                put(start - k, w, s.anchor_ws, &mut weight);
            }
            if end > start && end - 1 + k < n {
                put(end - 1 + k, w, s.anchor_ws, &mut weight);
            }
        }
    }
    (0..n)
        .map(|i| {
            if weight[i] > 0.0 {
                positions_ws[i].lerp(anchor[i], weight[i])
            } else {
                positions_ws[i]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;

    const DT: f32 = 1.0 / 90.0;

    fn run(lock: &mut FootLock, xs: &[Vec3]) -> Vec<FootLockOutput> {
        xs.iter()
            .enumerate()
            .map(|(i, &x)| lock.update(i as f64 * DT as f64, x))
            .collect()
    }

    #[test]
    fn still_planted_foot_stays_exactly_locked() {
        // Foot at contact height, not moving: planted from the first frames,
        // and the output is the anchor bit for bit.
        let p = FootLockParams::REFERENCE;
        let x = Vec3::new(0.1, p.contact_y_m, 0.3);
        let out = run(&mut FootLock::new(p), &vec![x; 300]);
        assert!(out[1..].iter().all(|o| o.planted && o.position_ws == x));
    }

    #[test]
    fn slow_slide_is_held() {
        // Sliding at 5 cm/s (< v_on = 15 cm/s) at floor height: planted
        // throughout; the output stays where the foot was planted, so the
        // skate is removed. Over 1 s the input moves 5 cm (< max_offset).
        let p = FootLockParams::REFERENCE;
        let xs: Vec<Vec3> = (0..90)
            .map(|i| Vec3::new(0.05 * i as f32 * DT, p.contact_y_m + 0.005, 0.0))
            .collect();
        let out = run(&mut FootLock::new(p), &xs);
        for o in &out[1..] {
            assert!(o.planted);
            assert_eq!(o.position_ws, xs[0]);
        }
        // Offline: one span over the whole take, locked at the median.
        let spans = plan_offline(&xs, DT, &p);
        assert_eq!(spans.len(), 1);
        assert_eq!((spans[0].start, spans[0].end), (0, 90));
        let locked = lock_offline(&xs, DT, &spans, &p);
        assert!(locked.iter().all(|&y| y == spans[0].anchor_ws));
        assert!((spans[0].anchor_ws.x - xs[45].x).abs() < 1e-6);
    }

    #[test]
    fn lift_unlocks_with_continuous_blend() {
        // 0.5 s planted while sliding slowly (input drifts 2.5 cm from the
        // anchor), then the foot lifts at 0.5 m/s and moves forward at 1 m/s.
        // Bound per frame: |Δinput| + 1.5·|input − anchor|·dt/blend.
        let p = FootLockParams::REFERENCE;
        let mut xs = Vec::new();
        for i in 0..45 {
            xs.push(Vec3::new(0.05 * i as f32 * DT, p.contact_y_m, 0.0));
        }
        let lift0 = *xs.last().unwrap();
        for k in 1..60 {
            let t = k as f32 * DT;
            xs.push(lift0 + Vec3::new(1.0 * t, 0.5 * t, 0.0));
        }
        let out = run(&mut FootLock::new(p), &xs);
        assert!(out[44].planted && !out.last().unwrap().planted);
        let anchor = out[44].position_ws;
        let mut max_ratio = 0.0f32;
        for i in 1..xs.len() {
            let jump = out[i].position_ws.distance(out[i - 1].position_ws);
            let bound = xs[i].distance(xs[i - 1])
                + 1.5 * horizontal(xs[i] - anchor).max((xs[i] - anchor).length()) * DT / p.blend_s;
            assert!(
                jump <= bound * 1.001 + 1e-6,
                "frame {i}: jump {jump} > {bound}"
            );
            max_ratio = max_ratio.max(jump);
        }
        // After the blend the output is the input again.
        assert_eq!(out.last().unwrap().position_ws, *xs.last().unwrap());
        assert!(max_ratio < 0.03, "largest per-frame step {max_ratio} m");
    }

    /// How many times the planted state changes along `out`.
    fn toggles(out: &[FootLockOutput]) -> usize {
        out.windows(2)
            .filter(|w| w[0].planted != w[1].planted)
            .count()
    }

    #[test]
    fn hysteresis_does_not_chatter() {
        // Height noise ±1 cm around h_on (3 cm), well inside [h_on − 1 cm,
        // h_off = 5 cm): once planted, the height never exceeds h_off, so the
        // state changes at most once.
        let p = FootLockParams::REFERENCE;
        let mut r = Rng(11);
        let xs: Vec<Vec3> = (0..900)
            .map(|_| Vec3::new(0.0, p.contact_y_m + p.h_on_m + r.range(-0.01, 0.01), 0.0))
            .collect();
        let out = run(&mut FootLock::new(p), &xs);
        let n = toggles(&out);
        assert!(n <= 1, "{n} toggles");
        assert!(out.last().unwrap().planted);
        // A rule without hysteresis (h_off = h_on) would toggle many times.
        let q = FootLockParams {
            h_off_m: p.h_on_m,
            ..p
        };
        let out = run(&mut FootLock::new(q), &xs);
        assert!(toggles(&out) > 10);
    }

    #[test]
    fn speed_hysteresis_does_not_chatter() {
        // Horizontal speed around v_on: the foot moves 0.15 m/s ± 0.1 m/s
        // (v_on = 0.15, v_off = 0.30) at floor height. After the speed
        // low-pass the speed stays well below v_off, so once planted it stays
        // planted (within max_offset over 0.5 s: 7.5 cm).
        let p = FootLockParams::REFERENCE;
        let mut r = Rng(12);
        let mut x = Vec3::new(0.0, p.contact_y_m, 0.0);
        let mut xs = Vec::new();
        for _ in 0..45 {
            x.x += (0.15 + r.range(-0.1, 0.1)) * DT;
            xs.push(x);
        }
        let out = run(&mut FootLock::new(p), &xs);
        let n = toggles(&out);
        assert!(n <= 1, "{n} toggles");
        assert!(out.last().unwrap().planted);
        // Control: without speed hysteresis (v_off = v_on) it chatters.
        let q = FootLockParams {
            v_off_mps: p.v_on_mps,
            ..p
        };
        let out = run(&mut FootLock::new(q), &xs);
        assert!(toggles(&out) > 3);
    }

    #[test]
    fn drift_beyond_max_offset_releases_then_relocks() {
        // 12 cm/s slide (planted: < v_on) for 2 s = 24 cm: the lock releases
        // each time the input is 10 cm from the anchor, blends, and locks
        // again at the input; the output never jumps and never lags the
        // input by more than max_offset.
        let p = FootLockParams::REFERENCE;
        let xs: Vec<Vec3> = (0..180)
            .map(|i| Vec3::new(0.12 * i as f32 * DT, p.contact_y_m, 0.0))
            .collect();
        let out = run(&mut FootLock::new(p), &xs);
        let anchors: std::collections::BTreeSet<u32> = out
            .iter()
            .filter(|o| o.lock_weight == 1.0)
            .map(|o| o.position_ws.x.to_bits())
            .collect();
        assert!(anchors.len() >= 2, "{anchors:?}");
        for i in 1..out.len() {
            assert!(out[i].position_ws.distance(out[i - 1].position_ws) < 0.02);
            assert!(horizontal(xs[i] - out[i].position_ws) <= p.max_offset_m + 0.12 * DT + 1e-6);
        }
    }

    #[test]
    fn scaling_and_bad_samples() {
        let s = FootLockParams::REFERENCE.scaled(0.875);
        assert!(
            (s.h_on_m - 0.015).abs() < 1e-7
                && (s.v_on_mps - 0.075).abs() < 1e-7
                && s.blend_s == 0.15
        );
        assert_eq!(
            FootLockParams::REFERENCE.scaled(f32::NAN),
            FootLockParams::REFERENCE
        );
        let mut l = FootLock::new(FootLockParams::REFERENCE);
        let a = l.update(0.0, Vec3::new(0.0, 0.08, 0.0));
        assert_eq!(l.update(0.0, Vec3::new(1.0, 0.08, 0.0)), a);
        assert_eq!(l.update(0.1, Vec3::NAN), a);
        assert!(plan_offline(&[Vec3::ZERO; 10], 0.0, &FootLockParams::REFERENCE).is_empty());
    }

    #[test]
    fn offline_blends_both_sides() {
        // Swing (high, moving) – plant (still) – swing: the output is
        // continuous, equals the anchor inside the span and the input far
        // from it.
        let p = FootLockParams::REFERENCE;
        let mut xs = Vec::new();
        for i in 0..60 {
            let t = i as f32 * DT;
            xs.push(Vec3::new(
                1.0 * t,
                p.contact_y_m + 0.15 * (1.0 - t / (60.0 * DT)),
                0.0,
            ));
        }
        let plant = Vec3::new(xs[59].x + 0.01, p.contact_y_m, 0.0);
        xs.extend(std::iter::repeat_n(plant, 60));
        for k in 1..60 {
            xs.push(plant + Vec3::new(k as f32 * DT, 0.1 * k as f32 * DT * 3.0, 0.0));
        }
        let spans = plan_offline(&xs, DT, &p);
        assert_eq!(spans.len(), 1, "{spans:?}");
        let out = lock_offline(&xs, DT, &spans, &p);
        for i in spans[0].start..spans[0].end {
            assert_eq!(out[i], spans[0].anchor_ws);
        }
        assert_eq!(out[0], xs[0]);
        assert_eq!(out[xs.len() - 1], xs[xs.len() - 1]);
        for i in 1..xs.len() {
            assert!(out[i].distance(out[i - 1]) < 0.03, "jump at {i}");
        }
    }
}

#[cfg(test)]
mod guided_tests {
    use super::*;

    const DT: f64 = 1.0 / 120.0;

    /// The guide stands still on the floor (planted) while the locked point
    /// slides at 0.5 m/s: the output is pinned where the point was when the
    /// plant began, for longer than the point takes to drift `max_offset_m`
    /// (a detector on the point itself never plants: 0.5 m/s > `v_off`).
    /// Reference: the anchor is the first sample, known by construction.
    #[test]
    fn a_planted_guide_pins_a_sliding_point() {
        let p = FootLockParams::REFERENCE;
        let guide = Vec3::new(0.1, p.contact_y_m, 0.2);
        let mut lock = FootLock::new(p);
        let mut plain = FootLock::new(p);
        let start = Vec3::new(0.0, p.contact_y_m, 0.0);
        let mut last = Vec3::ZERO;
        for i in 0..120 {
            let foot = start + Vec3::X * (0.5 * i as f32 * DT as f32);
            let out = lock.update_guided(i as f64 * DT, guide, foot);
            last = out.position_ws;
            let free = plain.update(i as f64 * DT, foot);
            // (the detector's 4 Hz speed filter starts at 0: past its rise)
            if i > 30 {
                assert!(!free.planted, "a 0.5 m/s point plants on its own");
            }
        }
        // 1 s at 0.5 m/s: 0.5 m of slide, five times max_offset, removed.
        assert!(last.distance(start) < 1e-6, "{last}");
        assert!(matches!(lock.state(), FootState::Planted { .. }));
    }

    /// The guide lifting (a step of the performer) releases the lock and the
    /// output blends back to the point; the guide drifting beyond
    /// `max_offset_m` while low (a missed lift) releases it too.
    #[test]
    fn the_guide_releases_on_lift_and_on_drift() {
        let p = FootLockParams::REFERENCE;
        let low = Vec3::new(0.0, p.contact_y_m, 0.0);
        let foot = Vec3::new(0.3, p.contact_y_m, 0.0);
        let mut lock = FootLock::new(p);
        for i in 0..30 {
            lock.update_guided(i as f64 * DT, low, foot);
        }
        assert!(matches!(lock.state(), FootState::Planted { .. }));
        let lifted = low + Vec3::Y * (p.h_off_m + 0.01);
        let out = lock.update_guided(30.0 * DT, lifted, foot + Vec3::X);
        assert!(matches!(lock.state(), FootState::Releasing { .. }));
        assert!(out.lock_weight > 0.9);
        let mut t = 31.0 * DT;
        let mut out = out;
        while t < 31.0 * DT + p.blend_s as f64 + 0.05 {
            out = lock.update_guided(t, lifted, foot + Vec3::X);
            t += DT;
        }
        assert!(out.position_ws.distance(foot + Vec3::X) < 1e-5);
        // Drift: a slow guide slide (below v_off) beyond max_offset.
        let mut lock = FootLock::new(p);
        let mut released_at = None;
        for i in 0..400 {
            let g = low + Vec3::Z * (0.1 * i as f32 * DT as f32);
            lock.update_guided(i as f64 * DT, g, foot);
            if released_at.is_none() && matches!(lock.state(), FootState::Releasing { .. }) {
                released_at = Some(g.z);
            }
        }
        let z = released_at.expect("a drifting guide releases");
        assert!((z - p.max_offset_m).abs() < 0.01, "released at {z} m");
    }
}

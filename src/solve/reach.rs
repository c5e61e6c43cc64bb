//! Wrist reach for fingertip contacts (beyond the paper's §3.3.3).
//!
//! The paper's coarse-to-fine loop places each hand from its palm targets
//! (the limb loop) and then bends the fingers towards their fingertip
//! targets (the finger loop). A finger cannot reach beyond its length, so
//! a fingertip contact whose retro-projected target `p'` lies farther from
//! the finger's base than the finger is long is lost, however well the
//! finger bends. That is what happens when the avatar's fingers are shorter
//! relative to its palms than the performer's: with index touching index
//! (`fingertip_to_fingertip`), the ogre's retro-projected index tips were
//! 4.7 mm apart while its straight fingers ended 75 mm apart, because the
//! palms, decoded from the body-level elements (which carry no finger
//! capsule), kept the performer's palm-to-palm distance scaled by the hands.
//!
//! **The step.** After the limb stage and before the finger loop bends the
//! fingers, each hand's wrist goal is moved by the part of its fingertip
//! targets that the fingers cannot reach:
//!
//! - per finger `f` of the hand with a valid target: the *reach deficit*
//!   `δ_f = max(0, |p'_f − b_f| − κ·L_f) · (p'_f − b_f)/|p'_f − b_f|`,
//!   `b_f` the finger's base (MCP) joint, `L_f` its length to the pad and
//!   `κ` ([`ReachParams::reach_fraction`], 0.95) the share of its length a
//!   finger is allowed to stretch to (a straight finger is the IK's
//!   singular pose, as a straight arm is: see the limb loop's soft reach);
//! - gated by contact: `g_f = ramp(d_f, L_f)`, `d_f` the target's distance
//!   to its nearest element on the avatar (1 in contact, 0 at one finger
//!   length, as the finger loop's ratio), and only for a target whose
//!   dominant element is *not on the same hand* (a pinch is closed by the
//!   fingers: moving the wrist moves both its thumb and its index);
//! - the hand's shift `Δ = (1 − r) · Σ g_f δ_f / max(1, Σ g_f)`, `r` the
//!   arm's selection ratio: a palm in contact keeps its place (the palm's
//!   contact wins over its fingertips');
//! - `Δ` passes through a one-pole low-pass over frames ([`ReachState`],
//!   1.5 Hz: the fingertip targets are raw retro-projections, while the
//!   limb stage's are One Euro filtered).
//!
//! The arm is then re-solved with the two-bone IK from the frame's initial
//! pose (as the limb loop does) towards the shifted goal, the hand keeping
//! its goal orientation, and the finger loop bends the fingers from there.
//! Nothing moves when no fingertip is near an element of another body part
//! or when every finger can reach (`κ = 1`: a performer's straight finger
//! has no deficit), so avatar = performer stays the identity.
//!
//! **Measured** (before the split target filter of [`super::temporal`]; live
//! eval, 18 takes × 4 avatars, egocentric, profiling
//! build): contact recall 0.939 → 0.976 (fingertip_to_fingertip 0 → 1.0 on
//! the ogre and the child, 0.91 / 0.95 → 1.0 on man / woman; hands_on_hips
//! on the ogre 0.30 → 0.50), penetration 3.03 → 3.06 %, jitter ratio 0.830
//! → 0.863 (ogre 1.235 → 1.278). Variants: `κ = 0.95` moved the wrists of
//! every straight finger near a surface by 5 % of its length and, with the
//! shift re-applied at each finger iteration and no low-pass, took the
//! jitter to 2.5; a 3 Hz cut-off gave 0.887. When both hands touch each
//! other (index to index), each hand taking *half* its deficit (so that the
//! two would close the gap once) left the ogre's tips apart (recall 0): the
//! targets are decoded only partly from the other hand (λ ≈ 0.47 there), so
//! they move with it, and each hand taking its whole deficit lands near the
//! pair's fixed point (recall 1.0; 1.3 % of the finger vertices inside the
//! other finger).
//!
//! With the split target filter merged (final main, release): recall 0.976
//! live / 0.977 offline, jitter ratio 0.744 / 0.673 (ogre 0.92 / 0.80).

use glam::Vec3;

use super::limbs::{apply_goals_from_initial, AvatarScratch, EffectorGoal};
use super::rig::{limb_index, CharacterSetup, SolverRig, LIMB_COUNT};
use crate::egocentric::layout::{side_index, BodyPart, ELEMENTS};
use crate::egocentric::Retargeted;
use crate::skeleton::{Pose, Side};

/// Parameters of the wrist reach step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachParams {
    /// Whether the step runs.
    pub enabled: bool,
    /// The share of a finger's length (base to pad) it may stretch to
    /// before the wrist is moved, in (0, 1].
    pub reach_fraction: f32,
    /// Cut-off of the one-pole low-pass on each hand's shift over frames,
    /// Hz (≤ 0: unfiltered).
    pub cutoff_hz: f32,
}

impl ReachParams {
    /// On, κ = 1, 1.5 Hz (see the module docs for the measurements).
    pub const DEFAULT: ReachParams = ReachParams {
        enabled: true,
        reach_fraction: 1.0,
        cutoff_hz: 1.5,
    };
    /// Off.
    pub const OFF: ReachParams = ReachParams {
        enabled: false,
        ..Self::DEFAULT
    };
}

impl Default for ReachParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The step's memory across frames: each hand's low-passed shift.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReachState {
    /// The last output shift per hand (world, metres).
    pub shift_ws: [Vec3; 2],
    /// Time of the last output, seconds (`None`: no history).
    pub time_s: Option<f64>,
}

impl ReachState {
    /// Passes `raw` through the one-pole low-pass `y ← y + (1 − e^{−2π f_c
    /// Δt})(x − y)` at time `t_s` (first sample, time going backwards or a
    /// gap over 1 s: output = input; non-finite input: held).
    pub fn smooth(&mut self, raw: [Vec3; 2], t_s: f64, cutoff_hz: f32) -> [Vec3; 2] {
        let dt = self.time_s.map(|t0| t_s - t0);
        let gain = match dt {
            Some(dt) if dt > 0.0 && dt <= 1.0 && cutoff_hz > 0.0 => {
                1.0 - (-std::f64::consts::TAU * cutoff_hz as f64 * dt).exp() as f32
            }
            Some(0.0) => 0.0,
            _ => 1.0,
        };
        for h in 0..2 {
            if raw[h].is_finite() {
                self.shift_ws[h] += (raw[h] - self.shift_ws[h]) * gain;
            }
        }
        if t_s.is_finite() {
            self.time_s = Some(t_s);
        }
        self.shift_ws
    }
}

/// What the step reads of one finger.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerReach {
    /// The hand.
    pub side: Side,
    /// The fingertip target id.
    pub tip_target: usize,
    /// Length from the base (MCP) joint to the pad, metres.
    pub length_m: f32,
}

impl FingerReach {
    /// The fingers of `rig` (`5 × side + digit`).
    pub fn of(rig: &SolverRig) -> [Option<FingerReach>; 10] {
        rig.fingers.each_ref().map(|f| {
            f.as_ref().map(|fr| FingerReach {
                side: fr.side,
                tip_target: fr.tip_target,
                length_m: fr.length_m,
            })
        })
    }
}

/// The hand an element belongs to (its palm or one of its finger segments),
/// `None` for any other element or an out-of-range id.
pub fn element_hand(element: u8) -> Option<Side> {
    match ELEMENTS.get(element as usize)?.part {
        BodyPart::Palm(side) | BodyPart::Finger(side, _, _) => Some(side),
        _ => None,
    }
}

/// Each hand's wrist shift (world, metres; index [`side_index`]) from the
/// retro-projected fingertip targets `ret` for `fingers` with their bases
/// at `base_ws` (both per finger, `5 × side + digit`), and the arms'
/// selection ratios `arm_ratio` (per side). See the module docs. Zero for
/// a hand with no finger, when disabled, and wherever a value is not finite.
pub fn wrist_shifts(
    fingers: &[Option<FingerReach>; 10],
    ret: &Retargeted,
    base_ws: &[Vec3; 10],
    arm_ratio: [f32; 2],
    params: &ReachParams,
) -> [Vec3; 2] {
    let mut out = [Vec3::ZERO; 2];
    if !params.enabled {
        return out;
    }
    let kappa = params.reach_fraction.clamp(1e-3, 1.0);
    // Per hand: Σ g δ and Σ g.
    let mut sum = [Vec3::ZERO; 2];
    let mut gate = [0.0f32; 2];
    for (f, finger) in fingers.iter().enumerate() {
        let Some(fr) = finger else { continue };
        let h = side_index(fr.side);
        let j = fr.tip_target;
        if !ret.is_valid(j) {
            continue;
        }
        let hand = element_hand(ret.dominant[j]);
        if hand == Some(fr.side) {
            continue;
        }
        let g = super::ramp(ret.nearest_distance[j], fr.length_m);
        if g <= 0.0 {
            continue;
        }
        let to_target = ret.position_ws[j] - base_ws[f];
        let d = to_target.length();
        let excess = d - kappa * fr.length_m;
        if !(excess > 0.0) || !to_target.is_finite() {
            continue;
        }
        sum[h] += to_target * (g * excess / d);
        gate[h] += g;
    }
    for h in 0..2 {
        if gate[h] <= 0.0 {
            continue;
        }
        let keep = (1.0 - arm_ratio[h]).clamp(0.0, 1.0);
        let shift = sum[h] * (keep / gate[h].max(1.0));
        if shift.is_finite() {
            out[h] = shift;
        }
    }
    out
}

/// Runs the step on the limb stage's pose (`s.world` current for the whole
/// skeleton, `s.retargeted` holding this pose's fingertip decode, `s.goals`
/// the limb stage's final goals) at time `t_s`: passes [`wrist_shifts`]
/// through `state`'s low-pass and re-solves the arms towards their goals
/// moved by the result. Returns whether an arm
/// moved (then `s.world` is current again but `s.posed` and the decode are
/// not). `s.goals` is left as it was. Allocation-free.
#[allow(clippy::too_many_arguments)]
pub fn reach_with_wrists(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    params: &ReachParams,
    hands_on: [bool; 2],
    state: &mut ReachState,
    t_s: f64,
    s: &mut AvatarScratch,
    pose: &mut Pose,
) -> bool {
    if !params.enabled {
        return false;
    }
    let mut base_ws = [Vec3::ZERO; 10];
    for (f, finger) in rig.fingers.iter().enumerate() {
        if let Some(fr) = finger {
            base_ws[f] = s.world[fr.joints[0]].translation.into();
        }
    }
    let arm = |side: Side| limb_index(side, false);
    let ratio = [s.ratio[arm(Side::Left)], s.ratio[arm(Side::Right)]];
    let raw = wrist_shifts(
        &FingerReach::of(rig),
        &s.retargeted,
        &base_ws,
        ratio,
        params,
    );
    let shifts = state.smooth(raw, t_s, params.cutoff_hz);
    let saved: [EffectorGoal; LIMB_COUNT] = s.goals;
    let mut any = false;
    for l in 0..LIMB_COUNT {
        s.goals[l].active = false;
    }
    for side in Side::BOTH {
        let h = side_index(side);
        let l = arm(side);
        // Below 0.1 mm the move is invisible: skip the IK.
        if !hands_on[h] || !saved[l].active || shifts[h].length_squared() < 1e-8 {
            continue;
        }
        s.goals[l] = saved[l];
        s.goals[l].position_ws += shifts[h];
        any = true;
    }
    if any {
        apply_goals_from_initial(avatar, rig, s, pose);
    }
    // The goals stay the limb stage's: the shift is recomputed from the
    // pose whenever the finger loop runs again (e.g. after offline smoothing).
    s.goals = saved;
    any
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Digit;

    const L: f32 = 0.08;

    fn element(part: BodyPart) -> u8 {
        ELEMENTS.iter().position(|e| e.part == part).unwrap() as u8
    }

    fn finger(side: Side, digit: Digit, segment: usize) -> u8 {
        crate::egocentric::layout::finger_capsule(side, digit, segment) as u8
    }

    fn trunk() -> u8 {
        element(BodyPart::TrunkFront)
    }

    /// Right and left index fingers of length `L`, bases at ±x 0.2 m.
    fn fingers() -> ([Option<FingerReach>; 10], [Vec3; 10]) {
        let mut f = [None; 10];
        let mut b = [Vec3::ZERO; 10];
        for (side, x) in [(Side::Left, -0.2), (Side::Right, 0.2)] {
            let i = 5 * side_index(side) + 1;
            f[i] = Some(FingerReach {
                side,
                tip_target: crate::egocentric::layout::fingertip(side, Digit::Index),
                length_m: L,
            });
            b[i] = Vec3::new(x, 1.0, 0.0);
        }
        (f, b)
    }

    fn set(ret: &mut Retargeted, j: usize, p: Vec3, nearest_m: f32, dominant: u8) {
        ret.position_ws[j] = p;
        ret.valid |= 1 << j;
        ret.nearest_distance[j] = nearest_m;
        ret.dominant[j] = dominant;
        ret.max_weight[j] = 0.5;
    }

    fn right_tip() -> usize {
        crate::egocentric::layout::fingertip(Side::Right, Digit::Index)
    }

    fn left_tip() -> usize {
        crate::egocentric::layout::fingertip(Side::Left, Digit::Index)
    }

    const P: ReachParams = ReachParams {
        reach_fraction: 0.95,
        ..ReachParams::DEFAULT
    };

    #[test]
    fn a_target_within_reach_moves_nothing() {
        let (f, b) = fingers();
        let mut ret = Retargeted::new();
        // 0.95 L from the base: exactly the allowed stretch.
        set(
            &mut ret,
            right_tip(),
            b[6] - Vec3::X * (0.95 * L),
            0.0,
            trunk(),
        );
        assert_eq!(wrist_shifts(&f, &ret, &b, [0.0; 2], &P), [Vec3::ZERO; 2]);
    }

    #[test]
    fn a_contact_beyond_reach_moves_the_wrist_by_the_deficit() {
        let (f, b) = fingers();
        let mut ret = Retargeted::new();
        // 5 cm beyond the stretch along −x, in contact (gate 1, Σg = 1).
        set(
            &mut ret,
            right_tip(),
            b[6] - Vec3::X * (0.95 * L + 0.05),
            0.0,
            trunk(),
        );
        let s = wrist_shifts(&f, &ret, &b, [0.0; 2], &P);
        assert!((s[1] - Vec3::new(-0.05, 0.0, 0.0)).length() < 1e-6, "{s:?}");
        assert_eq!(s[0], Vec3::ZERO);
        // A palm in contact (arm ratio 0.6) keeps 60 % of its place.
        let s = wrist_shifts(&f, &ret, &b, [0.0, 0.6], &P);
        assert!((s[1] - Vec3::new(-0.02, 0.0, 0.0)).length() < 1e-6, "{s:?}");
        // Half-way to one finger length from the element: smoothstep gate
        // 0.5, so half the deficit (Σg = 0.5 is not renormalised up).
        set(
            &mut ret,
            right_tip(),
            b[6] - Vec3::X * (0.95 * L + 0.05),
            0.5 * L,
            trunk(),
        );
        let s = wrist_shifts(&f, &ret, &b, [0.0; 2], &P);
        assert!(
            (s[1] - Vec3::new(-0.025, 0.0, 0.0)).length() < 1e-6,
            "{s:?}"
        );
        // One finger length away: no contact, no move.
        set(
            &mut ret,
            right_tip(),
            b[6] - Vec3::X * (0.95 * L + 0.05),
            L,
            trunk(),
        );
        assert_eq!(wrist_shifts(&f, &ret, &b, [0.0; 2], &P), [Vec3::ZERO; 2]);
    }

    #[test]
    fn a_contact_on_the_same_hand_is_left_to_the_fingers() {
        let (f, b) = fingers();
        let mut ret = Retargeted::new();
        let own = finger(Side::Right, Digit::Thumb, 2);
        set(&mut ret, right_tip(), b[6] - Vec3::X * 0.2, 0.0, own);
        assert_eq!(wrist_shifts(&f, &ret, &b, [0.0; 2], &P), [Vec3::ZERO; 2]);
        let palm = element(BodyPart::Palm(Side::Right));
        set(&mut ret, right_tip(), b[6] - Vec3::X * 0.2, 0.0, palm);
        assert_eq!(wrist_shifts(&f, &ret, &b, [0.0; 2], &P), [Vec3::ZERO; 2]);
    }

    #[test]
    fn hands_touching_each_other_each_take_their_deficit() {
        let (f, b) = fingers();
        let mut ret = Retargeted::new();
        // Bases 0.4 m apart, both targets at the midpoint: each hand moves
        // by its own deficit, 0.2 − 0.95 L (the targets are decoded partly
        // from the other hand, so they move with it: see the module docs).
        let mid = Vec3::new(0.0, 1.0, 0.0);
        set(
            &mut ret,
            right_tip(),
            mid,
            0.0,
            finger(Side::Left, Digit::Index, 2),
        );
        set(
            &mut ret,
            left_tip(),
            mid,
            0.0,
            finger(Side::Right, Digit::Index, 2),
        );
        let s = wrist_shifts(&f, &ret, &b, [0.0; 2], &P);
        let d = 0.2 - 0.95 * L;
        assert!((s[1] - Vec3::new(-d, 0.0, 0.0)).length() < 1e-6, "{s:?}");
        assert!((s[0] - Vec3::new(d, 0.0, 0.0)).length() < 1e-6, "{s:?}");
        // On the other hand's palm: the same.
        let mut ret = Retargeted::new();
        set(
            &mut ret,
            right_tip(),
            mid,
            0.0,
            element(BodyPart::Palm(Side::Left)),
        );
        let s = wrist_shifts(&f, &ret, &b, [0.0; 2], &P);
        assert!((s[1] - Vec3::new(-d, 0.0, 0.0)).length() < 1e-6, "{s:?}");
        assert_eq!(s[0], Vec3::ZERO);
    }

    #[test]
    fn the_low_pass_follows_a_step_as_its_closed_form() {
        // One pole at f_c: after n samples at Δt the step response is
        // 1 − e^{−2π f_c n Δt}.
        let mut st = ReachState::default();
        let x = [Vec3::new(0.01, 0.0, 0.0), Vec3::ZERO];
        assert_eq!(st.smooth([Vec3::ZERO; 2], 0.0, 3.0), [Vec3::ZERO; 2]);
        let dt = 1.0 / 90.0;
        let mut y = [Vec3::ZERO; 2];
        for n in 1..=30 {
            y = st.smooth(x, n as f64 * dt, 3.0);
        }
        let want = 0.01 * (1.0 - (-std::f64::consts::TAU * 3.0 * 30.0 * dt).exp()) as f32;
        assert!((y[0].x - want).abs() < 1e-6, "{} vs {want}", y[0].x);
        // Non-finite input holds; a repeated time changes nothing; a jump
        // back in time restarts on the input.
        assert_eq!(st.smooth([Vec3::NAN; 2], 31.0 * dt, 3.0), y);
        assert_eq!(st.smooth([Vec3::ONE; 2], 31.0 * dt, 3.0), y);
        assert_eq!(st.smooth([Vec3::ONE; 2], 0.0, 3.0), [Vec3::ONE; 2]);
    }

    #[test]
    fn off_or_broken_input_moves_nothing() {
        let (f, b) = fingers();
        let mut ret = Retargeted::new();
        set(&mut ret, right_tip(), b[6] - Vec3::X * 0.3, 0.0, trunk());
        assert_eq!(
            wrist_shifts(&f, &ret, &b, [0.0; 2], &ReachParams::OFF),
            [Vec3::ZERO; 2]
        );
        for bad in [f32::NAN, f32::INFINITY] {
            set(
                &mut ret,
                right_tip(),
                Vec3::new(bad, 1.0, 0.0),
                0.0,
                trunk(),
            );
            assert_eq!(wrist_shifts(&f, &ret, &b, [0.0; 2], &P), [Vec3::ZERO; 2]);
            set(&mut ret, right_tip(), b[6] - Vec3::X * 0.3, bad, trunk());
            assert_eq!(wrist_shifts(&f, &ret, &b, [bad; 2], &P), [Vec3::ZERO; 2]);
        }
    }
}

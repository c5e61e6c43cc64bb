//! Native tests of the session's live source: synthetic XR samples
//! (`crate::live::synth`, the inverse of the estimator's mapping) in the
//! flat form the page hands over, through `Session::xr_frame`.

use glam::Quat;

use super::super::Session;
use super::*;
use crate::live::synth::sample_from_pose;
use crate::live::{CalibrationStep, PerformerBody};
use crate::skeleton::Pose;

const DT: f64 = 1.0 / 90.0;

fn clock() -> f64 {
    0.0
}

/// The flat form of a sample: head (7), left and right (200 each, empty
/// when untracked).
fn flat(s: &XrSample) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let pose = |p: &XrPose| {
        let mut v = p.position.to_array().to_vec();
        v.extend(p.orientation.to_array());
        v
    };
    let hand = |h: &XrHand| {
        if !h.tracked {
            return Vec::new();
        }
        let mut v = Vec::with_capacity(HAND_FLOATS);
        for j in 0..HAND_JOINT_COUNT {
            v.extend(h.positions[j].to_array());
            v.extend(h.orientations[j].to_array());
            v.push(h.radii[j]);
        }
        v
    };
    (pose(&s.head), hand(&s.hands[0]), hand(&s.hands[1]))
}

fn feed(s: &mut Session, sample: &XrSample) {
    let (h, l, r) = flat(sample);
    s.xr_frame(sample.time_s, &h, &l, &r, &[], &clock).unwrap();
}

/// The performer's T-pose with the right hand's fingers (all but the
/// thumb) flexed by `angle` radians at each of their three joints. The
/// generated performer has identity rest rotations and its right fingers
/// point along −X with the palm down (−Y), so flexion is a rotation about
/// +Z (it turns −X towards −Y).
fn right_fist_pose(body: &PerformerBody, angle: f32) -> Pose {
    let mut pose = Pose::rest(&body.skeleton);
    for d in [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little] {
        for seg in 0..3 {
            let j = body.joint(HumanBone::finger_bone(Side::Right, d, seg));
            pose.local_rotations[j] = Quat::from_rotation_z(angle);
        }
    }
    pose
}

fn live_session() -> (Session, PerformerBody) {
    let mut s = Session::new();
    s.load_preset_avatar("ogre").unwrap();
    s.xr_begin().unwrap();
    // The live performer of an uncalibrated session is the preset's.
    (s, PerformerBody::preset())
}

const RIGHT: usize = 1;
const INDEX: usize = 1;
const THUMB: usize = 0;

/// A synthetic right hand flexed 50° at every finger joint (150° per
/// finger) bends the performer's fingers that much (the estimator
/// inverts the synthesis) and the ogre's egocentric solve follows: its
/// right index bends by well over half of it, while the straight left
/// index and the unflexed thumbs stay near rest; straightening the hand
/// again straightens the avatar's.
#[test]
fn synthetic_fist_bends_the_avatar_fingers() {
    let (mut s, body) = live_session();
    let angle = 50f32.to_radians();
    for i in 0..10 {
        let sample = sample_from_pose(&body, &right_fist_pose(&body, angle), i as f64 * DT);
        feed(&mut s, &sample);
    }
    let st = s.status("none");
    assert!(st.xr.active && st.xr.hands.right.tracked && st.xr.hands.left.tracked);
    assert_eq!(st.xr.hands.right.joints.len(), 25);
    assert_eq!(st.solved_frames, 10);
    let perf = st.xr.performer_fingers[RIGHT][INDEX];
    let av = st.xr.avatar_fingers[RIGHT][INDEX];
    eprintln!(
        "fist: performer right index {:.0}°, avatar {:.0}°, avatar left index {:.0}°, right thumb {:.0}°",
        perf.to_degrees(),
        av.to_degrees(),
        st.xr.avatar_fingers[0][INDEX].to_degrees(),
        st.xr.avatar_fingers[RIGHT][THUMB].to_degrees()
    );
    assert!((perf - 3.0 * angle).abs() < 0.1, "performer {perf}");
    assert!(av > 0.6 * 3.0 * angle, "avatar right index bends {av}");
    assert!(
        st.xr.avatar_fingers[0][INDEX] < 0.35,
        "left index stays straight"
    );
    let solve = s.series("xr-solve");
    assert_eq!(solve.len(), 10);
    for i in 10..20 {
        let sample = sample_from_pose(&body, &right_fist_pose(&body, 0.0), i as f64 * DT);
        feed(&mut s, &sample);
    }
    let straight = s.status("none").xr.avatar_fingers[RIGHT][INDEX];
    assert!(straight < 0.35, "straightened: {straight}");
}

/// Losing the right hand fades the avatar's bent index to rest over
/// `FADE_S` (0.3 s) with a smoothstep: after 0.1 s it has moved (not
/// frozen) but is far from done (not snapped: smoothstep(1/3) = 0.26 of
/// the way), every frame moves it less than 1.7 / 27 frames of the total
/// (the smoothstep's peak slope of 1.5 over 0.3 s at 90 Hz, plus the live
/// filter's catch-up), the
/// values fall monotonically, and after 0.4 s it is at rest.
#[test]
fn lost_hand_fades_to_rest() {
    let (mut s, body) = live_session();
    let fist = right_fist_pose(&body, 50f32.to_radians());
    let mut t = 0.0;
    // Held 0.6 s: the live solver's target filters (two 2 Hz stages) have
    // settled on the fist before the loss, so what follows is the fade.
    for _ in 0..54 {
        feed(&mut s, &sample_from_pose(&body, &fist, t));
        t += DT;
    }
    let a0 = s.status("none").xr.avatar_fingers[RIGHT][INDEX];
    let mut series = vec![a0];
    for _ in 0..36 {
        let mut sample = sample_from_pose(&body, &fist, t);
        sample.hands[RIGHT].tracked = false;
        feed(&mut s, &sample);
        t += DT;
        series.push(s.status("none").xr.avatar_fingers[RIGHT][INDEX]);
    }
    let st = s.status("none");
    assert!(!st.xr.hands.right.tracked);
    assert_eq!(st.xr.hands.right.input, "untracked");
    let a_end = *series.last().unwrap();
    let after_01 = series[9];
    eprintln!(
        "fade: {:.0}° → {:.0}° after 0.1 s → {:.0}° after 0.4 s",
        a0.to_degrees(),
        after_01.to_degrees(),
        a_end.to_degrees()
    );
    assert!(a0 > 1.5, "bent before the loss: {a0}");
    assert!(a_end < 0.3, "at rest after the fade: {a_end}");
    let total = a0 - a_end;
    let moved = (a0 - after_01) / total;
    assert!(moved > 0.1 && moved < 0.5, "after 0.1 s {moved} of the way");
    for w in series.windows(2) {
        // Monotone up to the solver's own frame-to-frame wobble (< 0.6°).
        assert!(w[1] <= w[0] + 0.01, "not monotone: {w:?}");
        // The live solver's One Euro lags the start of the fade and catches
        // up in its middle: its steepest frame is a little above the
        // smoothstep's (measured 0.163 rad of 2.53 against 0.161 allowed at
        // 1.5): 1.7 / 27 still fails any snap (the whole fade in one frame).
        assert!(
            w[0] - w[1] < total * 1.7 / 27.0 + 0.02,
            "jump {w:?} in {series:?}"
        );
    }
}

/// A slow page (frames 0.4 s apart, longer than `FADE_S`) finishes the fade
/// within one frame; the avatar's hand must still end at rest, not frozen
/// in the last live pose (the estimator flags the frame that completes the
/// fade tracked, so the encoder's "hold last good" keeps the relaxed pose).
#[test]
fn lost_hand_fades_to_rest_at_a_low_frame_rate() {
    let (mut s, body) = live_session();
    let fist = right_fist_pose(&body, 50f32.to_radians());
    let mut t = 0.0;
    for _ in 0..3 {
        feed(&mut s, &sample_from_pose(&body, &fist, t));
        t += 0.4;
    }
    let a0 = s.status("none").xr.avatar_fingers[RIGHT][INDEX];
    for _ in 0..3 {
        let mut sample = sample_from_pose(&body, &fist, t);
        sample.hands[RIGHT].tracked = false;
        feed(&mut s, &sample);
        t += 0.4;
    }
    let a = s.status("none").xr.avatar_fingers[RIGHT][INDEX];
    eprintln!(
        "slow fade: {:.0}° → {:.0}°",
        a0.to_degrees(),
        a.to_degrees()
    );
    assert!(a0 > 1.5 && a < 0.3, "{a0} → {a}");
}

/// Bad input: wrong lengths are errors naming the array; NaN joints
/// reject that hand (reported, untracked, no panic) and NaN head means
/// untracked; without a live source `xr_frame` errors.
#[test]
fn bad_input_is_reported_not_panicking() {
    let mut s = Session::new();
    let head = [0.0, 1.6, 0.0, 0.0, 1.0, 0.0, 0.0];
    let e = s.xr_frame(0.0, &head, &[], &[], &[], &clock).unwrap_err();
    assert!(e.to_string().contains("xr_begin"), "{e}");
    s.load_preset_avatar("child").unwrap();
    s.xr_begin().unwrap();
    let e = s
        .xr_frame(0.0, &head[..6], &[], &[], &[], &clock)
        .unwrap_err();
    assert!(e.to_string().contains("head"), "{e}");
    let e = s
        .xr_frame(0.0, &head, &[0.0; 199], &[], &[], &clock)
        .unwrap_err();
    assert!(
        e.to_string().contains("left hand") && e.to_string().contains("199"),
        "{e}"
    );
    let e = s
        .xr_frame(0.0, &head, &[], &[], &[0.0; 3], &clock)
        .unwrap_err();
    assert!(e.to_string().contains("grips"), "{e}");
    let e = s
        .xr_frame(f64::NAN, &head, &[], &[], &[], &clock)
        .unwrap_err();
    assert!(e.to_string().contains("time"), "{e}");
    let body = PerformerBody::preset();
    let sample = sample_from_pose(&body, &Pose::rest(&body.skeleton), 0.0);
    let (h, mut l, r) = flat(&sample);
    l[3 * 8 + 1] = f32::NAN;
    s.xr_frame(0.0, &h, &l, &r, &[], &clock).unwrap();
    let st = s.status("none");
    assert_eq!(st.xr.hands.left.input, "rejected");
    assert!(!st.xr.hands.left.tracked && st.xr.hands.right.tracked);
    s.xr_frame(DT, &[f32::NAN; 7], &l, &r, &[], &clock).unwrap();
    assert_eq!(s.status("none").xr.head, "untracked");
    assert!(s
        .view_world(1)
        .iter()
        .all(|a| a.translation.is_finite() && a.matrix3.is_finite()));
    s.xr_end();
    assert!(!s.status("none").xr.active);
}

/// The calibration flow runs on live frames: it starts at "stand
/// straight", accepting before the end is an error naming the open step,
/// holding the T-pose for over a second moves it to "arms out".
#[test]
fn calibration_flow_advances_on_live_frames() {
    let (mut s, body) = live_session();
    assert!(s.xr_calibration_accept().is_err());
    s.xr_calibration_start().unwrap();
    let c = s.status("none").xr.calibration.unwrap();
    assert_eq!(
        (c.step, c.index, c.count),
        (CalibrationStep::StandStraight, 0, 7)
    );
    let e = s.xr_calibration_accept().unwrap_err();
    assert!(e.to_string().contains("step 1 of 7"), "{e}");
    let tpose = Pose::rest(&body.skeleton);
    let mut t = 0.0;
    for _ in 0..45 {
        feed(&mut s, &sample_from_pose(&body, &tpose, t));
        t += DT;
    }
    let c = s.status("none").xr.calibration.unwrap();
    assert!(c.holding && c.progress > 0.4 && c.progress < 0.6, "{c:?}");
    for _ in 0..50 {
        feed(&mut s, &sample_from_pose(&body, &tpose, t));
        t += DT;
    }
    let c = s.status("none").xr.calibration.unwrap();
    assert_eq!(c.step, CalibrationStep::ArmsOut, "{c:?}");
    // Skipping the rest finishes the flow; accepting relays the performer out.
    for _ in 0..6 {
        s.xr_calibration_skip().unwrap();
    }
    let json = s.xr_calibration_accept().unwrap();
    let cal = PerformerCalibration::from_json(&json).unwrap();
    // The preset performer's eye height gives back its stature (1.72 m).
    assert!((cal.height_m - 1.72).abs() < 0.01, "{}", cal.height_m);
    assert!(s.status("none").xr.performer_calibrated);
    assert!(s
        .performer_calibration_document()
        .unwrap()
        .contains("version"));
    feed(&mut s, &sample_from_pose(&body, &tpose, t));
    let mut fresh = Session::new();
    fresh.set_performer_calibration(&json).unwrap();
    assert!(fresh.set_performer_calibration("{\"version\":99}").is_err());
}

/// A controller alone (no hand joints) through the flat form: the status
/// says `input: "controller"` and tracked for that hand, the performer's
/// wrist is where the grip puts it (`grip_hand_frame`), and the 18-float
/// form carries the trigger: pressing it bends the avatar's index more.
/// A 15-float grips array is refused, naming the array.
#[test]
fn controller_grip_in_the_flat_form() {
    let (mut s, body) = live_session();
    let sample = sample_from_pose(&body, &Pose::rest(&body.skeleton), 0.0);
    let (head, left, _) = flat(&sample);
    let grip = XrPose {
        position: glam::Vec3::new(-0.25, 1.15, 0.35),
        orientation: Quat::from_rotation_y(std::f32::consts::PI) * Quat::from_rotation_x(-0.8),
    };
    let mut grips = vec![f32::NAN; 7];
    grips.extend(grip.position.to_array());
    grips.extend(grip.orientation.to_array());
    let mut with_buttons = grips.clone();
    with_buttons.extend([0.0, 0.0, 1.0, 0.0]); // right trigger pressed
    for i in 0..6 {
        s.xr_frame(i as f64 * DT, &head, &left, &[], &grips, &clock)
            .unwrap();
    }
    let st = s.status("none");
    let right = &st.xr.hands.right;
    assert_eq!((right.input, right.tracked), ("controller", true));
    assert_eq!(st.xr.hands.left.input, "ok");
    let wrist = glam::Vec3::from(st.xr.performer_points.right_wrist);
    let expect = crate::live::estimate::grip_hand_frame(Side::Right, &grip)
        .unwrap()
        .origin;
    assert!(wrist.distance(expect) < 0.01, "wrist {wrist} vs {expect}");
    let released = st.xr.avatar_fingers[RIGHT][INDEX];
    for i in 6..12 {
        s.xr_frame(i as f64 * DT, &head, &left, &[], &with_buttons, &clock)
            .unwrap();
    }
    let pressed = s.status("none").xr.avatar_fingers[RIGHT][INDEX];
    eprintln!(
        "controller: avatar right index {:.0}° released, {:.0}° with the trigger",
        released.to_degrees(),
        pressed.to_degrees()
    );
    assert!(pressed > released + 0.3, "{pressed} vs {released}");
    let e = s
        .xr_frame(1.0, &head, &left, &[], &with_buttons[..15], &clock)
        .unwrap_err();
    assert!(e.to_string().contains("grips"), "{e}");
}

/// A WebHID tracker assigned to a bone the headset does not give (the
/// left thigh) sets it on live frames as it does on takes: the recorded
/// DualShock 4 fixture turns 90° about +Y (tests/hid.rs), so the live
/// performer's left upper leg, at rest before, ends turned by about 90°,
/// and the tracker counts one applied frame per live frame.
#[test]
fn hid_trackers_apply_to_live_frames() {
    let (mut s, body) = live_session();
    let rest = Pose::rest(&body.skeleton);
    feed(&mut s, &sample_from_pose(&body, &rest, 0.0));
    let j = body.joint(HumanBone::LeftUpperLeg);
    let thigh = |s: &Session| {
        s.live
            .as_ref()
            .unwrap()
            .encoder
            .clean_pose()
            .local_rotations[j]
    };
    let before = thigh(&s);
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/hid/ds4_usb.bin"
    );
    let bytes = std::fs::read(path).expect("tests/fixtures/hid/ds4_usb.bin");
    for r in bytes.chunks(64) {
        s.hid_report("pad", 0x054c, 0x09cc, r[0], &r[1..]).unwrap();
    }
    s.hid_assign("pad", "leftUpperLeg").unwrap();
    feed(&mut s, &sample_from_pose(&body, &rest, DT));
    feed(&mut s, &sample_from_pose(&body, &rest, 2.0 * DT));
    let turned = before.angle_between(thigh(&s));
    assert!(
        (turned - std::f32::consts::FRAC_PI_2).abs() < 0.05,
        "left thigh turned {:.1}°",
        turned.to_degrees()
    );
    assert_eq!(s.hid_status().applied_frames, 2);
}

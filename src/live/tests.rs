//! Tests of the live path: the XRHand mapping on recorded hands, the
//! upper-body estimate, loss fades, NaN input, steps, calibration and
//! recordings.

use glam::{Affine3A, Mat4, Quat, Vec3};

use super::calibration::{CalibrationFlow, CalibrationStep, PerformerCalibration};
use super::estimate::{
    grip_hand_frame, Estimator, CONTROLLER_CURL, CONTROLLER_CURL_PRESSED, GRIP_TO_WRIST_RIGHT,
};
use super::hand::{hand_frame, HandFrame, HandGeometry, MIDDLE_KNUCKLE};
use super::synth::{sample_from_pose, typical_radii, xr_hand_from_geometry};
use super::xr::{digit_tip, PartStatus, XrHand, XrPose, XrSample, HAND_JOINT_NAMES};
use super::{LiveTake, PerformerBody};
use crate::skeleton::{Digit, HumanBone, Pose, Side};

fn read_json(name: &str) -> Option<serde_json::Value> {
    let Some(dir) = crate::shared_data_dir() else {
        eprintln!("skipped: ../shared/data is absent");
        return None;
    };
    let text = std::fs::read_to_string(dir.join("xr").join(name)).expect("shared xr file");
    Some(serde_json::from_str(&text).expect("json"))
}

/// An iwer hand pose (left): 4×4 column-major joint matrices and radii.
fn iwer_hand(name: &str) -> Option<XrHand> {
    let v = read_json(name)?;
    let mut h = XrHand::untracked();
    h.tracked = true;
    for (i, n) in HAND_JOINT_NAMES.iter().enumerate() {
        let j = &v["joints"][n];
        let m: Vec<f32> = j["offsetMatrix"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        let m = Mat4::from_cols_slice(&m);
        let (_, q, t) = m.to_scale_rotation_translation();
        h.positions[i] = t;
        h.orientations[i] = q;
        h.radii[i] = j["radius"].as_f64().unwrap() as f32;
    }
    Some(h)
}

/// A handy.js left-hand pose by name: positions in mm relative to the
/// wrist; orientations are not recorded (identity), radii typical.
fn handy_hand(name: &str) -> Option<XrHand> {
    let v = read_json("handyjs_poses_left.json")?;
    let pose = v["poses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["names"].as_array().unwrap().iter().any(|n| n == name))
        .unwrap_or_else(|| panic!("pose {name}"));
    let mut h = XrHand::untracked();
    h.tracked = true;
    for (i, p) in pose["jointPositions"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let c: Vec<f32> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32 * 1e-3)
            .collect();
        h.positions[i] = Vec3::new(c[0], c[1], c[2]);
    }
    h.radii = typical_radii();
    Some(h)
}

/// `hand` moved rigidly so that its wrist is at `wrist` (orientation kept).
fn moved(hand: &XrHand, wrist: Vec3) -> XrHand {
    let mut h = hand.clone();
    let d = wrist - hand.positions[0];
    for p in h.positions.iter_mut() {
        *p += d;
    }
    h
}

fn standing_head(body: &PerformerBody) -> XrPose {
    let b = |x: HumanBone| body.rest_pos_ws[x.index()];
    XrPose {
        position: 0.5 * (b(HumanBone::LeftEye) + b(HumanBone::RightEye)),
        // Looking along +Z (the skeleton's facing): XR looks along −Z, so turn half round.
        orientation: Quat::from_rotation_y(std::f32::consts::PI),
    }
}

fn world(body: &PerformerBody, pose: &Pose) -> Vec<Affine3A> {
    let mut w = vec![Affine3A::IDENTITY; body.skeleton.len()];
    body.skeleton.world_transforms(pose, &mut w);
    w
}

fn pos(w: &[Affine3A], b: HumanBone) -> Vec3 {
    w[b.index()].translation.into()
}

fn tip(body: &PerformerBody, w: &[Affine3A], side: Side, digit: Digit) -> Vec3 {
    let h = super::xr::side_index(side);
    let bone = body.fingers[h][digit.index()][2];
    let r = w[bone.joint].to_scale_rotation_translation().1;
    Vec3::from(w[bone.joint].translation) + r * bone.dir_ls * bone.length_m
}

/// The spec's joint axes (−Z along the bone, +Y out of the back of the
/// hand) agree with the position-derived hand frame on the emulator's
/// recorded hands: this checks our reading of the spec on real data.
#[test]
fn iwer_wrist_axes_match_position_frame() {
    for name in [
        "iwer_hand_relaxed.json",
        "iwer_hand_pinch.json",
        "iwer_hand_point.json",
    ] {
        let Some(h) = iwer_hand(name) else { return };
        let f = hand_frame(&h.positions, Side::Left).unwrap();
        let q = h.orientations[0];
        let a_dir = (q * Vec3::NEG_Z).angle_between(f.dir).to_degrees();
        let a_dorsal = (q * Vec3::Y).angle_between(f.dorsal).to_degrees();
        eprintln!("{name}: wrist −Z vs dir {a_dir:.1}°, +Y vs dorsal {a_dorsal:.1}°");
        assert!(
            a_dir < 25.0 && a_dorsal < 30.0,
            "{name}: {a_dir} {a_dorsal}"
        );
        // Each phalanx joint's −Z points at the next joint.
        let j = 7; // index intermediate
        let d = (h.positions[j + 1] - h.positions[j]).normalize();
        let a = (h.orientations[j] * Vec3::NEG_Z)
            .angle_between(d)
            .to_degrees();
        assert!(a < 20.0, "{name}: index intermediate −Z off by {a}°");
    }
}

fn estimate_hand(body: PerformerBody, hand: &XrHand) -> (PerformerBody, Pose) {
    let head = standing_head(&body);
    let wrist = body.rest_pos_ws[HumanBone::LeftUpperArm.index()] + Vec3::new(0.15, -0.2, 0.35);
    let mut e = Estimator::new(body);
    let mut s = XrSample::head_only(0.0, head);
    s.hands[0] = moved(hand, wrist);
    let f = e.estimate(&s).clone();
    assert_eq!(f.status.hands[0], PartStatus::Ok);
    (e.body().clone(), f.frame.pose)
}

/// Sum over a digit's three bones of their local rotation angles.
fn digit_bend(pose: &Pose, side: Side, digit: Digit) -> f32 {
    (0..3)
        .map(|s| {
            let q = pose.local_rotations[HumanBone::finger_bone(side, digit, s).index()];
            2.0 * q.w.abs().min(1.0).acos()
        })
        .sum()
}

/// Real recorded hands (handy.js, Quest): in a fist each finger bends
/// through more than 150° in total over its three bones (a closed fist is
/// about 90° + 100° + 70° at MCP, PIP, DIP), flat less than 45° (the
/// recorded "flat" hand is not perfectly straight: 35–41° measured).
#[test]
fn fist_and_flat_flexion_on_recorded_hands() {
    let (Some(fist), Some(flat)) = (handy_hand("fist"), handy_hand("flat")) else {
        return;
    };
    let body = PerformerBody::preset();
    let (_, p_fist) = estimate_hand(body.clone(), &fist);
    let (_, p_flat) = estimate_hand(body, &flat);
    for d in [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little] {
        let (a, b) = (
            digit_bend(&p_fist, Side::Left, d).to_degrees(),
            digit_bend(&p_flat, Side::Left, d).to_degrees(),
        );
        eprintln!("{}: fist {a:.0}°, flat {b:.0}°", d.name());
        assert!(a > 150.0, "{} fist bends {a}°", d.name());
        assert!(b < 45.0, "{} flat bends {b}°", d.name());
    }
}

/// Pinch (emulator and Quest recordings): with the performer's hands built
/// from the same hand's geometry, FK puts the thumb and index tips within
/// 1.5 cm, as in the input.
#[test]
fn pinch_brings_tips_together_after_fk() {
    let hands = [iwer_hand("iwer_hand_pinch.json"), handy_hand("pinch")];
    for h in hands {
        let Some(h) = h else { return };
        let raw =
            h.positions[digit_tip(Digit::Thumb)].distance(h.positions[digit_tip(Digit::Index)]);
        let g = HandGeometry::measure(&h, Side::Left).unwrap();
        let m = crate::generate::Morphology::preset("performer").unwrap();
        let body = PerformerBody::new(&m, Some(&[g, g.mirrored()])).unwrap();
        let (body, pose) = estimate_hand(body, &h);
        let w = world(&body, &pose);
        let d = tip(&body, &w, Side::Left, Digit::Thumb).distance(tip(
            &body,
            &w,
            Side::Left,
            Digit::Index,
        ));
        eprintln!(
            "pinch: input tips {:.1} mm apart, after FK {:.1} mm",
            raw * 1e3,
            d * 1e3
        );
        assert!(d < 0.015, "{d}");
    }
}

fn open_hand(body: &PerformerBody, side: Side, f: HandFrame) -> XrHand {
    let s = sample_from_pose(body, &Pose::rest(&body.skeleton), 0.0);
    let g = HandGeometry::measure(&s.hands[super::xr::side_index(side)], side).unwrap();
    xr_hand_from_geometry(&g, &f)
}

/// Head at standing eye height, hands at reachable places: wrists land
/// within 1 cm, elbows bend between 20° and 150° and point down-ish, the
/// spine stays straight; lowering and pushing the head forward bends it.
#[test]
fn upper_body_reaches_and_bends_plausibly() {
    let body = PerformerBody::preset();
    let sh = |s: Side| {
        body.rest_pos_ws[if s == Side::Left {
            HumanBone::LeftUpperArm
        } else {
            HumanBone::RightUpperArm
        }
        .index()]
    };
    let targets = [
        (Side::Left, sh(Side::Left) + Vec3::new(0.05, -0.25, 0.35)),
        (Side::Right, sh(Side::Right) + Vec3::new(0.10, -0.10, 0.30)),
    ];
    let mut e = Estimator::new(body.clone());
    let mut s = XrSample::head_only(0.0, standing_head(&body));
    for (side, t) in targets {
        let f = HandFrame {
            origin: t,
            dir: Vec3::new(0.0, 0.0, 1.0),
            dorsal: Vec3::Y,
        };
        s.hands[super::xr::side_index(side)] = open_hand(&body, side, f);
    }
    let out = e.estimate(&s).clone();
    let w = world(&body, &out.frame.pose);
    for (side, t) in targets {
        let b = |l: HumanBone| if side == Side::Left { l } else { l.mirror() };
        let wrist = pos(&w, b(HumanBone::LeftHand));
        let elbow = pos(&w, b(HumanBone::LeftLowerArm));
        let shoulder = pos(&w, b(HumanBone::LeftUpperArm));
        let bend = (elbow - shoulder).angle_between(wrist - elbow).to_degrees();
        eprintln!(
            "{side:?}: wrist error {:.2} mm, elbow bend {bend:.0}°, elbow y − shoulder y {:.3} m",
            wrist.distance(t) * 1e3,
            elbow.y - shoulder.y
        );
        assert!(wrist.distance(t) < 0.01);
        assert!((20.0..150.0).contains(&bend), "{bend}");
        assert!(elbow.y < shoulder.y, "elbow above the shoulder");
        assert!(
            (elbow.x - shoulder.x) * side.sign() > -0.05,
            "elbow crosses the body"
        );
    }
    let spine = pos(&w, HumanBone::Neck) - pos(&w, HumanBone::Hips);
    let lean = spine.angle_between(Vec3::Y).to_degrees();
    assert!(lean < 3.0, "standing lean {lean}°");
    // Head 0.3 m lower and 0.25 m forward, looking down 40°: the trunk bends forward.
    let mut s2 = s.clone();
    s2.time_s = 1.0 / 90.0;
    s2.head.position += Vec3::new(0.0, -0.3, 0.25);
    s2.head.orientation =
        Quat::from_rotation_y(std::f32::consts::PI) * Quat::from_rotation_x(-40f32.to_radians());
    let out = e.estimate(&s2).clone();
    let w = world(&body, &out.frame.pose);
    let spine = pos(&w, HumanBone::Neck) - pos(&w, HumanBone::Hips);
    let lean = spine.angle_between(Vec3::Y).to_degrees();
    eprintln!("bent: trunk lean {lean:.0}°, forward {:.3}", spine.z);
    assert!((15.0..55.0).contains(&lean) && spine.z > 0.0, "{lean}");
}

fn tracked_sequence(body: &PerformerBody, n: usize, lost: std::ops::Range<usize>) -> Vec<XrSample> {
    let sh = body.rest_pos_ws[HumanBone::LeftUpperArm.index()];
    (0..n)
        .map(|i| {
            let t = i as f64 / 90.0;
            let mut s = XrSample::head_only(t, standing_head(body));
            let wrist = sh + Vec3::new(0.1, -0.2 + 0.05 * (t as f32 * 3.0).sin(), 0.35);
            let f = HandFrame {
                origin: wrist,
                dir: Vec3::Z,
                dorsal: Vec3::Y,
            };
            s.hands[0] = open_hand(body, Side::Left, f);
            s.hands[1] = open_hand(
                body,
                Side::Right,
                HandFrame {
                    origin: wrist * Vec3::new(-1.0, 1.0, 1.0),
                    dir: Vec3::Z,
                    dorsal: Vec3::Y,
                },
            );
            if lost.contains(&i) {
                s.hands[0].tracked = false;
            }
            s
        })
        .collect()
}

/// Losing the left hand: the arm's distance to the relaxed pose falls
/// monotonically to 0 within 0.3 s (+1 frame), each frame's change is at
/// most 1.5/0.3 s of the total (smoothstep's peak slope) — continuous; on
/// return it blends back just as smoothly. The right arm is untouched.
#[test]
fn hand_loss_fades_monotone_and_continuous() {
    let body = PerformerBody::preset();
    let seq = tracked_sequence(&body, 180, 60..120);
    let mut e = Estimator::new(body.clone());
    let relaxed = {
        let mut e2 = Estimator::new(body.clone());
        e2.estimate(&XrSample::head_only(0.0, standing_head(&body)))
            .frame
            .pose
            .clone()
    };
    let ua = HumanBone::LeftUpperArm.index();
    let mut dist = Vec::new();
    let mut outs = Vec::new();
    for s in &seq {
        let f = e.estimate(s).clone();
        dist.push(f.frame.pose.local_rotations[ua].angle_between(relaxed.local_rotations[ua]));
        outs.push(f);
    }
    let total = dist[59];
    assert!(
        total > 0.3,
        "the tracked arm differs from relaxed ({total})"
    );
    for i in 60..120 {
        assert!(dist[i] <= dist[i - 1] + 1e-5, "not monotone at {i}");
        let step = outs[i].frame.pose.local_rotations[ua]
            .angle_between(outs[i - 1].frame.pose.local_rotations[ua]);
        assert!(
            step <= 1.5 * total / (0.3 * 90.0) + 1e-3,
            "jump {step} at {i}"
        );
    }
    assert!(dist[60 + 28] < 1e-3, "faded out after 0.3 s: {}", dist[88]);
    assert!(!outs[100].frame.tracking.hands[0] && outs[100].frame.tracking.hands[1]);
    for i in 120..180 {
        let step = outs[i].frame.pose.local_rotations[ua]
            .angle_between(outs[i - 1].frame.pose.local_rotations[ua]);
        assert!(step < 0.06, "jump {step} on return at {i}");
    }
    assert!(outs[179].status.hand_weight[0] == 1.0);
}

/// NaN in a part is rejected for that part with a status; nothing NaN
/// comes out, and the other parts are still estimated.
#[test]
fn nan_input_rejected_per_part() {
    let body = PerformerBody::preset();
    let seq = tracked_sequence(&body, 3, 0..0);
    let mut e = Estimator::new(body);
    e.estimate(&seq[0]);
    let mut s = seq[1].clone();
    s.hands[0].positions[7].x = f32::NAN;
    s.head.orientation = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
    s.grips[1] = Some(XrPose {
        position: Vec3::splat(f32::INFINITY),
        orientation: Quat::IDENTITY,
    });
    let f = e.estimate(&s).clone();
    assert_eq!(f.status.hands[0], PartStatus::Rejected);
    assert_eq!(f.status.head, PartStatus::Rejected);
    assert_eq!(f.status.grips[1], PartStatus::Rejected);
    assert_eq!(f.status.hands[1], PartStatus::Ok);
    assert!(f.frame.pose.local_rotations.iter().all(|q| q.is_finite()));
    assert!(f.frame.pose.root_translation.is_finite());
    assert!(!f.frame.tracking.head);
    // The right grip was rejected but its hand is tracked: fingers follow the hand.
    assert!(f.frame.tracking.fingers[1]);
    // Grip only (no hand joints): the arm is tracked, the fingers hold the controller.
    let mut g = seq[2].clone();
    g.hands[1] = XrHand::untracked();
    g.grips[1] = Some(XrPose {
        position: Vec3::new(-0.2, 1.1, 0.35),
        orientation: Quat::IDENTITY,
    });
    let f = e.estimate(&g).clone();
    assert_eq!(f.status.grips[1], PartStatus::Ok);
    assert!(f.frame.tracking.hands[1] && f.frame.tracking.fingers[1]);
    let mut t = seq[2].clone();
    t.time_s = f64::NAN;
    let f = e.estimate(&t);
    assert!(
        f.frame.pose.local_rotations.iter().all(|q| q.is_finite()) && f.frame.time_s.is_finite()
    );
}

/// Walking the head 0.6 m sideways over a second makes the feet step
/// (one at a time) and end under the new place; swaying 3 cm does not.
#[test]
fn feet_stay_planted_then_step() {
    let body = PerformerBody::preset();
    let mut e = Estimator::new(body.clone());
    let head = standing_head(&body);
    let mut stepped = false;
    let mut both = false;
    let first = e.estimate(&XrSample::head_only(0.0, head)).clone();
    let foot0 = pos(&world(&body, &first.frame.pose), HumanBone::LeftFoot);
    for i in 1..90 {
        let mut h = head;
        h.position.x += 0.03 * (i as f32 * 0.2).sin();
        let f = e.estimate(&XrSample::head_only(i as f64 / 90.0, h)).clone();
        assert!(
            !f.status.stepping[0] && !f.status.stepping[1],
            "sway made a step"
        );
        let foot = pos(&world(&body, &f.frame.pose), HumanBone::LeftFoot);
        // Straight standing legs lose < 1 mm of reach when the pelvis sways 3 cm.
        assert!(
            foot.distance(foot0) < 2e-3,
            "planted foot slid {}",
            foot.distance(foot0)
        );
    }
    let mut last = None;
    for i in 0..300 {
        let mut h = head;
        h.position.x += 0.6 * (i as f32 / 90.0).min(1.0);
        let f = e
            .estimate(&XrSample::head_only(1.0 + i as f64 / 90.0, h))
            .clone();
        stepped |= f.status.stepping.iter().any(|s| *s);
        both |= f.status.stepping[0] && f.status.stepping[1];
        last = Some(f);
    }
    let w = world(&body, &last.unwrap().frame.pose);
    let hips = pos(&w, HumanBone::Hips);
    for b in [HumanBone::LeftFoot, HumanBone::RightFoot] {
        let d = (pos(&w, b) - hips).with_y(0.0).length();
        assert!(d < 0.2, "{b:?} {d} m from under the hips");
    }
    assert!(stepped && !both);
}

/// The same samples give bit-identical frames (replay depends on it).
#[test]
fn estimator_is_deterministic() {
    let body = PerformerBody::preset();
    let seq = tracked_sequence(&body, 60, 20..40);
    let run = || {
        let mut e = Estimator::new(body.clone());
        seq.iter()
            .map(|s| e.estimate(s).frame.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

/// Places a hand of geometry `g` so that its palm skin point is at
/// `contact` with the back of the hand towards `dorsal`.
fn palm_at(g: &HandGeometry, dir: Vec3, dorsal: Vec3, contact: Vec3) -> XrHand {
    let f0 = HandFrame {
        origin: Vec3::ZERO,
        dir,
        dorsal,
    };
    let c = 0.5
        * (f0.to_space(g.joints_hs[MIDDLE_KNUCKLE - 1]) + f0.to_space(g.joints_hs[MIDDLE_KNUCKLE]));
    let origin = contact + dorsal * g.radii_m[MIDDLE_KNUCKLE - 1] - c;
    xr_hand_from_geometry(
        g,
        &HandFrame {
            origin,
            dir,
            dorsal,
        },
    )
}

fn feed_for(flow: &mut CalibrationFlow, s: &XrSample, t0: &mut f64) -> CalibrationStep {
    let step = flow.step();
    for i in 0..110 {
        let mut s = s.clone();
        s.time_s = *t0 + i as f64 / 90.0;
        let st = flow.feed(&s);
        assert!(st.need.is_empty(), "{:?}: {}", step, st.need);
        if flow.step() != step {
            *t0 = s.time_s + 0.1;
            return flow.step();
        }
    }
    panic!("step {step:?} did not finish");
}

/// The whole flow on synthetic touches of a performer 8 % taller than the
/// preset with a deeper chest and belly, wider hips and a thicker
/// forearm: every size comes back within 5 mm (finger lengths within
/// 1 mm), and the result makes a valid calibration document.
#[test]
fn calibration_recovers_synthetic_sizes() {
    use crate::generate::Morphology;
    let p = Morphology::preset("performer").unwrap();
    let mut m = p.clone();
    let k = 1.08;
    for v in [
        &mut m.height_m,
        &mut m.head_height_m,
        &mut m.head_width_m,
        &mut m.head_depth_m,
        &mut m.neck_length_m,
        &mut m.shoulder_width_m,
        &mut m.upper_arm_length_m,
        &mut m.forearm_length_m,
        &mut m.upper_leg_length_m,
        &mut m.lower_leg_length_m,
        &mut m.ankle_height_m,
        &mut m.palm_length_m,
        &mut m.palm_width_m,
    ] {
        *v *= k;
    }
    for f in m.finger_length_m.iter_mut() {
        *f *= k;
    }
    m.chest_depth_m = 0.27;
    m.waist_depth_m = 0.25;
    m.hip_width_m = 0.36;
    m.forearm_radius_m = 0.041;
    let truth = PerformerBody::new(&m, None).unwrap();
    let rest = Pose::rest(&truth.skeleton);
    let tpose = sample_from_pose(&truth, &rest, 0.0);
    let g = HandGeometry::measure(&tpose.hands[1], Side::Right).unwrap();
    let gl = HandGeometry::measure(&tpose.hands[0], Side::Left).unwrap();
    let head = tpose.head;
    let mut none = XrSample::head_only(0.0, head);
    let hips_y = m.hips_y_m();
    let t = m.trunk_length_m();
    let mut flow = CalibrationFlow::new();
    let mut t0 = 0.0;
    // 1–2: stand (T-pose) twice.
    assert_eq!(
        feed_for(&mut flow, &tpose, &mut t0),
        CalibrationStep::ArmsOut
    );
    assert_eq!(
        feed_for(&mut flow, &tpose, &mut t0),
        CalibrationStep::PalmOnChest
    );
    // 3: right palm on the chest, fingers towards the left.
    none.hands[1] = palm_at(
        &g,
        Vec3::X,
        Vec3::Z,
        Vec3::new(0.0, hips_y + 0.6 * t, 0.5 * m.chest_depth_m),
    );
    assert_eq!(
        feed_for(&mut flow, &none, &mut t0),
        CalibrationStep::PalmOnBelly
    );
    none.hands[1] = palm_at(
        &g,
        Vec3::X,
        Vec3::Z,
        Vec3::new(0.0, hips_y + 0.2 * t, 0.5 * m.waist_depth_m),
    );
    assert_eq!(
        feed_for(&mut flow, &none, &mut t0),
        CalibrationStep::HandsOnHips
    );
    let mut hips = none.clone();
    hips.hands[0] = palm_at(
        &gl,
        Vec3::NEG_Y,
        Vec3::X,
        Vec3::new(0.5 * m.hip_width_m, hips_y, 0.0),
    );
    hips.hands[1] = palm_at(
        &g,
        Vec3::NEG_Y,
        Vec3::NEG_X,
        Vec3::new(-0.5 * m.hip_width_m, hips_y, 0.0),
    );
    assert_eq!(
        feed_for(&mut flow, &hips, &mut t0),
        CalibrationStep::HandOnForearm
    );
    // 6: left arm forward (palm down), right palm on its forearm, 12 cm behind the wrist.
    let mut fore = none.clone();
    let wl = Vec3::new(0.15, 1.2, 0.45);
    fore.hands[0] = xr_hand_from_geometry(
        &gl,
        &HandFrame {
            origin: wl,
            dir: Vec3::Z,
            dorsal: Vec3::Y,
        },
    );
    fore.hands[1] = palm_at(
        &g,
        Vec3::X,
        Vec3::Y,
        wl - Vec3::Z * 0.12 + Vec3::Y * m.forearm_radius_m,
    );
    assert_eq!(
        feed_for(&mut flow, &fore, &mut t0),
        CalibrationStep::FingertipToFingertip
    );
    // 7: index tips 1.2 × their radii apart.
    let mut tips = none.clone();
    let ti = digit_tip(Digit::Index);
    let place = |hand: &XrHand, at: Vec3| moved(hand, hand.positions[0] + at - hand.positions[ti]);
    let lh = xr_hand_from_geometry(
        &gl,
        &HandFrame {
            origin: Vec3::ZERO,
            dir: Vec3::NEG_X,
            dorsal: Vec3::Y,
        },
    );
    let rh = xr_hand_from_geometry(
        &g,
        &HandFrame {
            origin: Vec3::ZERO,
            dir: Vec3::X,
            dorsal: Vec3::Y,
        },
    );
    let gap = 1.2 * (lh.radii[ti] + rh.radii[ti]);
    tips.hands[0] = place(&lh, Vec3::new(0.5 * gap, 1.2, 0.4));
    tips.hands[1] = place(&rh, Vec3::new(-0.5 * gap, 1.2, 0.4));
    assert_eq!(feed_for(&mut flow, &tips, &mut t0), CalibrationStep::Done);

    let c = flow.result().unwrap().clone();
    let wrist_span = m.shoulder_width_m + 2.0 * (m.upper_arm_length_m + m.forearm_length_m);
    let eye = m.chin_y_m() + 0.52 * m.head_height_m;
    let checks = [
        ("height", c.height_m, m.height_m),
        ("eye height", c.eye_height_m, eye),
        ("wrist span", c.wrist_span_m, wrist_span),
        ("arm span", c.arm_span_m, m.arm_span_m()),
        ("shoulder width", c.shoulder_width_m, m.shoulder_width_m),
        ("chest depth", c.chest_depth_m, m.chest_depth_m),
        ("waist depth", c.waist_depth_m, m.waist_depth_m),
        ("hip width", c.hip_width_m, m.hip_width_m),
        ("forearm radius", c.forearm_radius_m, m.forearm_radius_m),
        ("radius scale", c.radius_scale, 1.2),
    ];
    for (name, got, want) in checks {
        eprintln!(
            "{name}: {got:.4} (true {want:.4}, error {:.1} mm)",
            (got - want).abs() * 1e3
        );
        assert!((got - want).abs() < 0.005, "{name}: {got} vs {want}");
    }
    for (side, h) in c.hands.iter().enumerate() {
        let h = h.unwrap();
        for d in Digit::ALL {
            let (got, want) = (h.digit_length(d), m.finger_length_m[d.index()]);
            assert!(
                (got - want).abs() < 0.001,
                "side {side} {}: {got} vs {want}",
                d.name()
            );
        }
    }
    // The calibration document round-trips through the shared JSON format.
    let doc = c.calibration().unwrap();
    let back = crate::calibrate::Calibration::from_json(&doc.to_json()).unwrap();
    assert_eq!(back.subject, crate::calibrate::Subject::Performer);
    assert!((back.standing_height - m.height_m).abs() < 0.005);
    assert!(c.setup().is_ok());
    let again = PerformerCalibration::from_json(&c.to_json()).unwrap();
    assert_eq!(again, c);
}

/// The step machine: a step does not start without its posture (and says
/// what is needed), moving restarts the hold, progress grows with time.
#[test]
fn calibration_steps_hold_still() {
    let body = PerformerBody::preset();
    let mut flow = CalibrationFlow::new();
    let mut s = XrSample::head_only(0.0, standing_head(&body));
    s.head_tracked = false;
    let st = flow.feed(&s);
    assert!(!st.holding && st.need.contains("headset"));
    s.head_tracked = true;
    let st = flow.feed(&s);
    assert!(st.holding && st.progress == 0.0);
    s.time_s = 0.5;
    let st = flow.feed(&s);
    assert!((st.progress - 0.5).abs() < 1e-6);
    s.time_s = 0.6;
    s.head.position.z += 0.05;
    let st = flow.feed(&s);
    assert_eq!(st.progress, 0.0, "moving restarts the hold");
    s.time_s = 1.7;
    let st = flow.feed(&s);
    assert_eq!(st.progress, 1.0);
    assert_eq!(flow.step(), CalibrationStep::ArmsOut);
    let st = flow.feed(&s);
    assert!(st.need.contains("both hands"));
}

fn take_for_test() -> LiveTake {
    let body = PerformerBody::preset();
    let mut samples = tracked_sequence(&body, 45, 10..20);
    samples[5].hands[1].positions[3] = Vec3::NAN;
    samples[7].grips[0] = Some(XrPose {
        position: Vec3::new(0.1, 1.0, 0.3),
        orientation: Quat::from_rotation_x(0.3),
    });
    samples[7].buttons[0] = [0.25, 0.75];
    LiveTake {
        calibration: PerformerCalibration::preset(),
        samples,
    }
}

/// A version-1 file (no button values: the version-2 file with each
/// sample's 16 button bytes cut and the version set to 1) reads as the
/// same take with the buttons at 0.
#[test]
fn live_take_version_1_still_reads() {
    use super::record::{SAMPLE_BYTES, SAMPLE_BYTES_V1};
    let take = take_for_test();
    let v2 = take.to_bytes();
    let json_len = u32::from_le_bytes(v2[12..16].try_into().unwrap()) as usize;
    let head = 16 + json_len + 4;
    let mut v1 = v2[..head].to_vec();
    v1[8..12].copy_from_slice(&1u32.to_le_bytes());
    let buttons_at = 8 + 4 + 3 * 7 * 4; // after time, flags, head and grips
    for s in v2[head..].chunks_exact(SAMPLE_BYTES) {
        v1.extend_from_slice(&s[..buttons_at]);
        v1.extend_from_slice(&s[buttons_at + 16..]);
    }
    assert_eq!(v1.len(), head + take.samples.len() * SAMPLE_BYTES_V1);
    let back = LiveTake::read(&v1).unwrap();
    let mut expect = take.clone();
    expect
        .samples
        .iter_mut()
        .for_each(|s| s.buttons = [[0.0; 2]; 2]);
    assert_eq!(back.to_bytes(), expect.to_bytes());
}

/// Write → read is exact (NaN payloads included: compared bit for bit);
/// replaying the read take gives the frames of the live run.
#[test]
fn live_take_round_trip_and_replay() {
    let take = take_for_test();
    let bytes = take.to_bytes();
    assert_eq!(&bytes[..8], b"STLIVE\0\0");
    let back = LiveTake::read(&bytes).unwrap();
    assert_eq!(back.to_bytes(), bytes, "bit-exact round trip");
    assert_eq!(back.calibration, take.calibration);
    let mut live = Estimator::new(take.calibration.body().unwrap());
    let frames: Vec<_> = take
        .samples
        .iter()
        .map(|s| live.estimate(s).frame.clone())
        .collect();
    assert_eq!(back.replay().unwrap(), frames);
}

/// Malformed files fail with the place named, never panic: every
/// truncation, a bad magic, another version, a bad flag, trailing bytes.
#[test]
fn live_take_malformed_rejected() {
    let bytes = take_for_test().to_bytes();
    for n in (0..bytes.len()).step_by(97) {
        let e = LiveTake::read(&bytes[..n]).unwrap_err();
        assert!(e.to_string().contains("live take byte"), "{e}");
    }
    let mut b = bytes.clone();
    b[0] = b'X';
    assert!(LiveTake::read(&b)
        .unwrap_err()
        .to_string()
        .contains("magic"));
    let mut b = bytes.clone();
    b[8] = 3;
    let e = LiveTake::read(&b).unwrap_err().to_string();
    assert!(e.contains("version 3"), "{e}");
    let mut b = bytes.clone();
    let json_len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let first = 16 + json_len + 4;
    b[first + 8] = 0x80;
    let e = LiveTake::read(&b).unwrap_err().to_string();
    assert!(e.contains("sample 0") && e.contains("flag"), "{e}");
    let mut b = bytes.clone();
    b.push(0);
    assert!(LiveTake::read(&b)
        .unwrap_err()
        .to_string()
        .contains("remain"));
    let mut b = bytes.clone();
    b[20] = b'#';
    assert!(LiveTake::read(&b)
        .unwrap_err()
        .to_string()
        .contains("calibration"));
}

/// Export: the BVH re-reads with the live skeleton's joints and the
/// replayed poses (sample-and-hold at 30 fps); the VRMA writer accepts it.
#[test]
fn live_take_exports() {
    let take = take_for_test();
    let t = take.to_take("live", 30.0).unwrap();
    assert_eq!(
        t.frames.len(),
        ((44.0 / 90.0) * 30.0f64).floor() as usize + 1
    );
    let text = take.to_bvh("live", 30.0).unwrap();
    let back = crate::io::bvh::parse(&text, &Default::default()).unwrap();
    assert_eq!(back.frames.len(), t.frames.len());
    assert_eq!(back.skeleton.len(), t.skeleton.len());
    let vrma = take.to_vrma("live", 30.0).unwrap();
    assert_eq!(&vrma[..4], b"glTF");
    assert!(take.to_take("x", 0.0).is_err());
}

/// One path: a replayed live frame goes into the retargeter like any other.
#[test]
fn live_frames_reach_the_solver() {
    let take = take_for_test();
    let setup = take.calibration.setup().unwrap();
    let avatar = crate::build::preset("ogre").unwrap().1.setup;
    let mut r = crate::solve::Retargeter::new(setup, avatar, Default::default()).unwrap();
    for f in take.replay().unwrap().iter().take(5) {
        let out = r.solve(f);
        assert!(out.pose.local_rotations.iter().all(|q| q.is_finite()));
    }
}

/// Prints the estimation time per frame (run with `--ignored
/// --nocapture`; a figure for the report, never asserted).
#[test]
#[ignore]
fn bench_estimate_per_frame() {
    let body = PerformerBody::preset();
    let seq = tracked_sequence(&body, 900, 300..400);
    let mut e = Estimator::new(body);
    for s in &seq[..90] {
        e.estimate(s);
    }
    let t = std::time::Instant::now();
    let mut n = 0;
    for _ in 0..3 {
        for s in &seq {
            std::hint::black_box(e.estimate(s));
            n += 1;
        }
    }
    let per = t.elapsed().as_secs_f64() / n as f64;
    eprintln!("estimate: {n} frames, {:.1} µs per frame", per * 1e6);
}

/// The grip → wrist mapping in closed form: the identity grip gives the
/// constant itself (right hand) and its mirror (left); a grip turned and
/// moved carries the wrist rigidly (wrist = p + q·offset, axes turned by q).
#[test]
fn grip_to_wrist_closed_form() {
    let id = XrPose {
        position: Vec3::ZERO,
        orientation: Quat::IDENTITY,
    };
    let r = grip_hand_frame(Side::Right, &id).unwrap();
    assert!(r.origin.abs_diff_eq(GRIP_TO_WRIST_RIGHT, 1e-6), "{r:?}");
    assert!(r.dir.abs_diff_eq(Vec3::NEG_Y, 1e-6) && r.dorsal.abs_diff_eq(Vec3::X, 1e-6));
    let l = grip_hand_frame(Side::Left, &id).unwrap();
    let mirrored = GRIP_TO_WRIST_RIGHT * Vec3::new(-1.0, 1.0, 1.0);
    assert!(l.origin.abs_diff_eq(mirrored, 1e-6), "{l:?}");
    assert!(l.dir.abs_diff_eq(Vec3::NEG_Y, 1e-6) && l.dorsal.abs_diff_eq(Vec3::NEG_X, 1e-6));
    // A controller held level, pointing ahead (−Z world): the grip is the
    // target ray turned 45° about X (thumb up and forward, as on the Quest),
    // so the wrist is behind (+Z) and above the fist, the hand pointing
    // forward and down by 45°: q·(0, 0.065, 0) with q = R_x(45°) (which
    // turns the grip's −Z to (0, sin 45°, −cos 45°), forward and up).
    let q = Quat::from_rotation_x(std::f32::consts::FRAC_PI_4);
    let g = XrPose {
        position: Vec3::new(0.2, 1.1, -0.4),
        orientation: q,
    };
    let f = grip_hand_frame(Side::Right, &g).unwrap();
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let expect = g.position + Vec3::new(0.035, 0.065 * s, 0.065 * s);
    assert!(
        f.origin.abs_diff_eq(expect, 1e-5),
        "{:?} vs {expect:?}",
        f.origin
    );
    assert!(
        f.dir.abs_diff_eq(Vec3::new(0.0, -s, -s), 1e-5),
        "{:?}",
        f.dir
    );
    assert!(f.dorsal.abs_diff_eq(Vec3::X, 1e-5));
    // Not a pose: refused.
    let bad = XrPose {
        position: Vec3::new(f32::NAN, 0.0, 0.0),
        orientation: Quat::IDENTITY,
    };
    assert!(grip_hand_frame(Side::Left, &bad).is_none());
}

/// On the emulator's data (iwer's relaxed left hand, Meta Quest hand
/// tracking: its grip pose and its joints in one parent space) the wrist
/// the grip implies is within 1.5 cm of the tracked wrist joint, and the
/// hand direction and back-of-hand normal within 15° / 25° of the ones the
/// joints give. The numbers are iwer 2.5.0's `oculusHandConfig` left
/// `default` pose (gripOffsetMatrix, column-major; joint translations).
#[test]
fn grip_to_wrist_matches_emulated_hand_data() {
    let grip = Mat4::from_cols_slice(&[
        -0.0005, -0.8649, -0.502, 0.0, -0.2741, -0.4827, 0.8318, 0.0, -0.9617, 0.1381, -0.2368,
        0.0, -0.0288, 0.0017, 0.0454, 1.0,
    ]);
    let (_, q, t) = grip.to_scale_rotation_translation();
    let wrist = Vec3::new(-0.0491, 0.0021, 0.117);
    let knuckle = Vec3::new(-0.0213, 0.0459, 0.0366);
    let index = Vec3::new(-0.0002, 0.0389, 0.0391);
    let pinky = Vec3::new(-0.0615, 0.0327, 0.0371);
    let f = grip_hand_frame(
        Side::Left,
        &XrPose {
            position: t,
            orientation: q,
        },
    )
    .unwrap();
    let dir = (knuckle - wrist).normalize();
    let dorsal = (index - wrist).cross(pinky - wrist); // side sign +1 (left), see hand_frame
    let dorsal = (dorsal - dir * dorsal.dot(dir)).normalize();
    let (d_mm, a_dir, a_dorsal) = (
        1000.0 * f.origin.distance(wrist),
        f.dir.angle_between(dir).to_degrees(),
        f.dorsal.angle_between(dorsal).to_degrees(),
    );
    eprintln!("grip → wrist on iwer's relaxed left hand: {d_mm:.1} mm, dir {a_dir:.1}°, dorsal {a_dorsal:.1}°");
    assert!(
        d_mm < 15.0 && a_dir < 15.0 && a_dorsal < 25.0,
        "{d_mm} mm {a_dir}° {a_dorsal}°"
    );
}

/// A controller alone drives the arm: the performer's wrist lands on the
/// wrist the grip implies, follows the grip when it moves (10 cm right →
/// 10 cm right), and the fingers hold the controller (bent by about the
/// curl's sum), reported as tracked fingers.
#[test]
fn controller_grip_drives_the_wrist_and_curls_the_fingers() {
    let body = PerformerBody::preset();
    let head = standing_head(&body);
    let mut e = Estimator::new(body.clone());
    let grip_at = |x: f32| XrPose {
        position: body.rest_pos_ws[HumanBone::RightUpperArm.index()] + Vec3::new(x, -0.3, 0.3),
        orientation: Quat::from_rotation_y(std::f32::consts::PI) * Quat::from_rotation_x(-0.8),
    };
    let mut frames = Vec::new();
    for (i, x) in [0.0, 0.0, 0.1, 0.1].into_iter().enumerate() {
        let mut s = XrSample::head_only(i as f64 / 72.0, head);
        s.grips[1] = Some(grip_at(x));
        frames.push(e.estimate(&s).clone());
    }
    for (k, f) in [(1, &frames[1]), (3, &frames[3])] {
        assert_eq!(f.status.grips[1], PartStatus::Ok);
        assert!(
            f.frame.tracking.hands[1] && f.frame.tracking.fingers[1],
            "frame {k}"
        );
        let w = world(&body, &f.frame.pose);
        let target =
            grip_hand_frame(Side::Right, &grip_at(if k == 1 { 0.0 } else { 0.1 })).unwrap();
        let d = pos(&w, HumanBone::RightHand).distance(target.origin);
        assert!(d < 0.01, "frame {k}: wrist {d} m from the grip's wrist");
    }
    let w1 = pos(&world(&body, &frames[1].frame.pose), HumanBone::RightHand);
    let w3 = pos(&world(&body, &frames[3].frame.pose), HumanBone::RightHand);
    let moved = w3 - w1;
    assert!(
        (moved.x - 0.1).abs() < 0.01 && moved.y.abs() < 0.01 && moved.z.abs() < 0.01,
        "{moved:?}"
    );
    let rest = Pose::rest(&body.skeleton);
    let fingers = [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little];
    let bends = |pose: &Pose| {
        fingers.map(|d| digit_bend(pose, Side::Right, d) - digit_bend(&rest, Side::Right, d))
    };
    let released = bends(&frames[3].frame.pose);
    for k in 0..4 {
        let sum: f32 = CONTROLLER_CURL[k].iter().sum();
        assert!(
            (released[k] - sum).abs() < 0.2,
            "{:?}: bent {} rad, curl {sum} rad",
            fingers[k],
            released[k]
        );
    }
    // The trigger closes the index only; the squeeze the other three: each
    // to the pressed curl's sum (the difference of the sums: the same
    // swing-about-one-axis composition).
    let mut s = XrSample::head_only(4.0 / 72.0, head);
    s.grips[1] = Some(grip_at(0.1));
    s.buttons[1] = [1.0, 0.0];
    let trigger = bends(&e.estimate(&s).frame.pose);
    s.time_s = 5.0 / 72.0;
    s.buttons[1] = [0.0, 1.0];
    let squeeze = bends(&e.estimate(&s).frame.pose);
    let more = |k: usize| -> f32 {
        CONTROLLER_CURL_PRESSED[k].iter().sum::<f32>() - CONTROLLER_CURL[k].iter().sum::<f32>()
    };
    eprintln!("controller curl (rad, index/middle/ring/little): released {released:?}, trigger {trigger:?}, squeeze {squeeze:?}");
    assert!(
        (trigger[0] - released[0] - more(0)).abs() < 0.1 && (trigger[1] - released[1]).abs() < 0.02
    );
    assert!((squeeze[0] - released[0]).abs() < 0.02);
    for k in 1..4 {
        assert!(
            (squeeze[k] - released[k] - more(k)).abs() < 0.1,
            "{k}: {} vs {}",
            squeeze[k],
            released[k]
        );
    }
}

//! The kinds of rig real files bring that the mapping must handle, each as
//! a small generated fixture whose joint names vary (prefixes, case,
//! separators, side markers: `rigs::STYLES`), so no test can pass by
//! matching one spelling: textbook (Mixamo) names with end joints in an
//! A-pose in centimetres; partial-body takes (bento upper body, arms
//! without hands, legs only) and their units; control and IK nodes mixed
//! into the skeleton; a mech without a head; an IK-style robot with feet at
//! the root and three fingers off metacarpals named as the palm.
//!
//! The expected joints are those the builders place (an independent
//! reference: the builder's own layout), not the mapper's output.

#[path = "mapping_kinds/rigs.rs"]
mod rigs;

use glam::{Quat, Vec3};
use rigs::{bento_upper, legs_only, robot, textbook, with_controls, Parts, Rig, Style, STYLES};
use selftouch::io::bvh::{self, BvhOptions, BvhUnits};
use selftouch::skeleton::{map_humanoid, Digit, HumanBone as B, HumanoidMap, Side};
use selftouch::Skeleton;

fn map(s: &Skeleton) -> HumanoidMap {
    map_humanoid(s, &[], None).unwrap_or_else(|e| panic!("{e}\n{:?}", s.names))
}

/// Asserts that each bone maps to the joint named `name(side, words)`.
fn expect(rig: &Rig, m: &HumanoidMap, style: &Style, pairs: &[(B, Option<bool>, &[&str])]) {
    for &(b, side, words) in pairs {
        let want = style.name(side, words);
        let got = m.joint(b).map(|j| rig.names[j].clone());
        assert_eq!(
            got.as_deref(),
            Some(want.as_str()),
            "{b} ({style:?})\nnotes {:?}",
            m.notes
        );
    }
}

fn fingers(m: &HumanoidMap) -> usize {
    B::ALL
        .iter()
        .filter(|b| b.is_finger() && m.has(**b))
        .count()
}

/// The rig's world positions rotated by `q` about +Y and scaled.
fn turned(rig: &Rig, q: Quat, scale: f32) -> Rig {
    let mut r = rig.clone();
    for p in &mut r.world {
        *p = q * *p * scale;
    }
    r
}

#[test]
fn textbook_names_are_trusted_over_the_topology_in_every_style() {
    for style in &STYLES {
        for (q, scale) in [
            (Quat::IDENTITY, 1.0),
            (Quat::from_rotation_y(std::f32::consts::PI), 0.01),
            (Quat::from_rotation_y(1.1), 2.54),
        ] {
            let rig = turned(&textbook(style, 40.0, Parts::FULL), q, scale);
            let m = map(&rig.skeleton(1.0));
            expect(
                &rig,
                &m,
                style,
                &[
                    (B::Hips, None, &["Hips"]),
                    (B::Spine, None, &["Spine"]),
                    (B::Chest, None, &["Spine", "2"]),
                    (B::UpperChest, None, &["Spine", "3"]),
                    (B::Neck, None, &["Neck", "1"]),
                    (B::Head, None, &["Head"]),
                    (B::RightShoulder, Some(false), &["Shoulder"]),
                    (B::RightUpperArm, Some(false), &["Arm"]),
                    (B::RightLowerArm, Some(false), &["Fore", "Arm"]),
                    (B::RightHand, Some(false), &["Hand"]),
                    (B::LeftHand, Some(true), &["Hand"]),
                    (B::LeftUpperLeg, Some(true), &["Up", "Leg"]),
                    (B::RightFoot, Some(false), &["Foot"]),
                    (B::LeftToes, Some(true), &["Toe", "Base"]),
                    (
                        B::RightThumbMetacarpal,
                        Some(false),
                        &["Hand", "Thumb", "1"],
                    ),
                    (B::RightThumbDistal, Some(false), &["Hand", "Thumb", "3"]),
                    (B::LeftIndexProximal, Some(true), &["Hand", "Index", "1"]),
                    (B::LeftLittleDistal, Some(true), &["Hand", "Pinky", "3"]),
                ],
            );
            assert_eq!(fingers(&m), 30, "{style:?}");
            for end in [
                style.name(None, &["Head", "End"]),
                style.name(Some(false), &["Arm", "End"]),
                style.name(Some(false), &["Fore", "Arm", "End"]),
            ] {
                assert!(m.unmapped.contains(&rig.j(&end)), "{end} is mapped");
            }
        }
    }
}

#[test]
fn partial_upper_body_maps_what_it_carries() {
    for style in &STYLES {
        for hands in [true, false] {
            let rig = bento_upper(style, hands);
            let m = map(&rig.skeleton(0.0254));
            expect(
                &rig,
                &m,
                style,
                &[
                    (B::Hips, None, &["Hip"]),
                    (B::Head, None, &["Head"]),
                    (B::Neck, None, &["Neck"]),
                    (B::LeftShoulder, Some(true), &["Collar"]),
                    (B::LeftUpperArm, Some(true), &["Shldr"]),
                    (B::RightLowerArm, Some(false), &["Fore", "Arm"]),
                ],
            );
            // The folded mSpine joints are not the spine.
            let spine = m.joint(B::Spine).map(|j| rig.names[j].clone());
            assert!(
                spine.as_deref() == Some(style.name(None, &["Abdomen"]).as_str()),
                "{spine:?} {style:?}"
            );
            assert_eq!(m.has(B::LeftHand), hands, "{style:?}");
            assert!(!m.has(B::LeftUpperLeg) && !m.has(B::RightFoot));
            assert!(!m.is_full_body());
        }
    }
}

#[test]
fn legs_only_maps_hips_and_legs() {
    for style in &STYLES {
        let rig = legs_only(style);
        let m = map(&rig.skeleton(0.0254));
        expect(
            &rig,
            &m,
            style,
            &[
                (B::Hips, None, &["Hip"]),
                (B::LeftUpperLeg, Some(true), &["Thigh"]),
                (B::LeftLowerLeg, Some(true), &["Shin"]),
                (B::RightFoot, Some(false), &["Foot"]),
            ],
        );
        assert!(!m.has(B::Spine) && !m.has(B::Head) && !m.has(B::LeftUpperArm));
    }
}

#[test]
fn a_rig_without_limbs_is_still_an_error() {
    // Hips and a spine only: nothing to retarget.
    let mut r = Rig::default();
    let h = r.add("Hips".into(), None, Vec3::new(0.0, 1.0, 0.0));
    let s = r.add("Spine".into(), Some(h), Vec3::new(0.0, 1.2, 0.0));
    r.add("Head".into(), Some(s), Vec3::new(0.0, 1.6, 0.0));
    let e = map_humanoid(&r.skeleton(1.0), &[], None).unwrap_err();
    assert!(e.to_string().contains("leftUpperArm"), "{e}");
}

#[test]
fn units_of_a_partial_take_come_from_its_chains() {
    // Without the chains, the rest heights (24–27 in upper body, 38 in legs
    // only) fall in the CMU range (21–39 units) and would be guessed so.
    for style in &STYLES[..3] {
        for (rig, what) in [
            (bento_upper(style, true), "upper body"),
            (bento_upper(style, false), "arms without hands"),
            (legs_only(style), "legs only"),
        ] {
            let text = rig.bvh(1.0, 2);
            let (_, d) = bvh::parse_with_units(&text, &BvhOptions::default()).unwrap();
            assert_eq!(
                d.units,
                BvhUnits::Inches,
                "{what} {style:?}: {}",
                d.describe()
            );
            assert!(d.stature_file_units.is_some());
        }
        // A full body keeps the height rule: the same textbook in cm.
        let text = textbook(style, 40.0, Parts::FULL).bvh(1.0, 2);
        let (_, d) = bvh::parse_with_units(&text, &BvhOptions::default()).unwrap();
        assert_eq!(d.units, BvhUnits::Centimetres, "{}", d.describe());
        assert_eq!(d.stature_file_units, None);
    }
}

#[test]
fn control_and_ik_nodes_are_left_out() {
    for style in &STYLES {
        let base = textbook(style, 30.0, Parts::FULL);
        let (rig, controls) = with_controls(&base, style);
        let m = map(&rig.skeleton(1.0));
        let m0 = map(&base.skeleton(1.0));
        for b in B::ALL {
            // The same joints (shifted by the control root inserted first).
            assert_eq!(
                m.joint(b),
                m0.joint(b).map(|j| j + 1),
                "{b} {style:?} {:?}",
                m.notes
            );
        }
        for c in controls {
            assert!(m.bone_of_joint(c).is_none(), "{} mapped", rig.names[c]);
        }
    }
}

#[test]
fn a_mech_without_a_head_maps_with_the_head_absent() {
    for style in &STYLES {
        let parts = Parts {
            head: false,
            ..Parts::FULL
        };
        let rig = textbook(style, 0.0, parts);
        let m = map(&rig.skeleton(0.01));
        assert!(!m.has(B::Head) && !m.has(B::Neck), "{style:?}");
        assert!(m.missing.contains(&B::Head));
        expect(&rig, &m, style, &[(B::LeftHand, Some(true), &["Hand"])]);
        // Anonymous names: the topology alone maps it too.
        let mut anon = rig.clone();
        for (i, n) in anon.names.iter_mut().enumerate() {
            *n = format!("j{i}");
        }
        let m = map(&anon.skeleton(0.01));
        assert!(!m.has(B::Head) && m.has(B::LeftHand) && m.has(B::RightFoot));
    }
}

#[test]
fn an_ik_style_robot_maps_feet_at_the_root_and_fingers_across_the_palm() {
    for style in &STYLES {
        for digit_names in [true, false] {
            let rig = robot(style, digit_names);
            let m = map(&rig.skeleton(1.0));
            expect(
                &rig,
                &m,
                style,
                &[
                    (B::Hips, None, &["Body"]),
                    (B::LeftFoot, Some(true), &["Foot"]),
                    (B::RightFoot, Some(false), &["Foot"]),
                    (B::LeftUpperLeg, Some(true), &["Upper", "Leg"]),
                    (B::LeftLowerArm, Some(true), &["Lower", "Arm"]),
                    (B::RightThumbMetacarpal, Some(false), &["Thumb"]),
                ],
            );
            for left in [true, false] {
                let pole = rig.j(&style.name(Some(left), &["Pole", "Target"]));
                assert!(m.bone_of_joint(pole).is_none(), "{style:?}");
            }
            // Three fingers plus the thumb on each hand, in order across the
            // palm: the front finger (+Z) is the index, then the middle.
            for side in Side::BOTH {
                let d = m.digits(side);
                assert_eq!(d.len(), 4, "{side:?} {d:?} {style:?} {:?}", m.notes);
                assert_eq!(&d[..3], &[Digit::Thumb, Digit::Index, Digit::Middle]);
                let z = |dg: Digit| {
                    let j = m.joint(B::finger_bone(side, dg, 1)).unwrap();
                    rig.world[j].z
                };
                let third = d[3];
                assert!(z(Digit::Index) > z(Digit::Middle) && z(Digit::Middle) > z(third));
            }
        }
    }
}

#[test]
fn random_renamings_of_the_kinds_never_panic() {
    // Names shuffled between joints: the mapper may fail, never panic.
    let rigs = [
        textbook(&STYLES[0], 40.0, Parts::FULL),
        bento_upper(&STYLES[1], false),
        legs_only(&STYLES[2]),
        robot(&STYLES[3], true),
    ];
    for rig in rigs {
        let mut r = rig.clone();
        let n = r.names.len();
        for k in 0..n {
            r.names.swap(k, (k * 7 + 3) % n);
        }
        let _ = map_humanoid(&r.skeleton(1.0), &[], None);
    }
}

/// Largest angle, degrees, between two poses' local rotations over `joints`.
fn max_angle_deg(a: &selftouch::Pose, b: &selftouch::Pose, joints: &[usize]) -> f32 {
    joints
        .iter()
        .map(|&j| {
            a.local_rotations[j]
                .angle_between(b.local_rotations[j])
                .to_degrees()
        })
        .fold(0.0, f32::max)
}

/// Retargets `text` (a partial-body BVH) onto the generated `woman` with
/// `method`: the avatar's pose per frame, its map and rest pose.
fn retarget_partial(
    text: &str,
    method: selftouch::solve::Method,
) -> (Vec<selftouch::Pose>, HumanoidMap, selftouch::Pose) {
    use selftouch::solve::{Retargeter, SolveOptions};
    let takes = selftouch::io::read_takes_bytes(
        text.as_bytes(),
        None,
        "partial.bvh",
        &BvhOptions::default(),
    )
    .unwrap();
    let report = selftouch::inspect::takes_report("partial.bvh", &takes, None);
    let m = report.mapping.as_ref().expect("maps");
    assert!(m.missing_required.is_empty(), "{:?}", m.missing_required);
    assert!(!m.added_at_rest.is_empty());
    let take = &takes[0];
    let performer = selftouch::build::performer_of_take(take, &Default::default())
        .unwrap()
        .setup;
    let morph = selftouch::generate::Morphology::preset("woman").unwrap();
    let body = selftouch::generate::generate(&morph, "woman").unwrap();
    let avatar = selftouch::build::avatar(&body.avatar, &Default::default())
        .unwrap()
        .setup;
    let (map, rest) = (avatar.map.clone(), selftouch::Pose::rest(&avatar.skeleton));
    let opts = SolveOptions {
        method,
        ..SolveOptions::default()
    };
    let mut r = Retargeter::new(performer, avatar, opts).unwrap();
    (r.solve_take(take).unwrap(), map, rest)
}

fn joints_of(map: &HumanoidMap, bones: &[B]) -> Vec<usize> {
    bones.iter().filter_map(|&b| map.joint(b)).collect()
}

#[test]
fn a_partial_take_drives_what_it_carries_and_the_avatar_holds_its_rest_elsewhere() {
    use selftouch::solve::Method;
    const LEGS: [B; 6] = [
        B::LeftUpperLeg,
        B::LeftLowerLeg,
        B::LeftFoot,
        B::RightUpperLeg,
        B::RightLowerLeg,
        B::RightFoot,
    ];
    const ARMS: [B; 6] = [
        B::LeftUpperArm,
        B::LeftLowerArm,
        B::LeftHand,
        B::RightUpperArm,
        B::RightLowerArm,
        B::RightHand,
    ];
    let style = &STYLES[2];
    // Upper body: the left upper arm lowered 50° on frames 1.., legs absent.
    let upper = bento_upper(style, true);
    let shldr = upper.j(&style.name(Some(true), &["Shldr"]));
    let text = upper.bvh_posed(1.0, 3, &[(shldr, [-50.0, 0.0, 0.0])]);
    // Legs only: the left thigh raised 40° forward, arms absent.
    let legs = legs_only(style);
    let thigh = legs.j(&style.name(Some(true), &["Thigh"]));
    let legs_text = legs.bvh_posed(1.0, 3, &[(thigh, [0.0, -40.0, 0.0])]);
    for method in [Method::Direct, Method::Egocentric] {
        let (out, map, rest) = retarget_partial(&text, method);
        let legs_j = joints_of(&map, &LEGS);
        for (f, p) in out.iter().enumerate() {
            let d = max_angle_deg(p, &rest, &legs_j);
            assert!(
                d < 1.0,
                "{method:?} frame {f}: avatar legs {d:.2}° off rest"
            );
        }
        let arm = joints_of(&map, &[B::LeftUpperArm]);
        let moved = max_angle_deg(&out[2], &out[0], &arm);
        assert!(
            moved > 25.0,
            "{method:?}: the carried arm moved only {moved:.1}°"
        );

        let (out, map, rest) = retarget_partial(&legs_text, method);
        let arms_j = joints_of(&map, &ARMS);
        for (f, p) in out.iter().enumerate() {
            let d = max_angle_deg(p, &rest, &arms_j);
            assert!(
                d < 1.0,
                "{method:?} frame {f}: avatar arms {d:.2}° off rest"
            );
        }
        let leg = joints_of(&map, &[B::LeftUpperLeg]);
        let moved = max_angle_deg(&out[2], &out[0], &leg);
        assert!(
            moved > 20.0,
            "{method:?}: the carried leg moved only {moved:.1}°"
        );
    }
}

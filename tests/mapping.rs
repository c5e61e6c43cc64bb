//! Automatic humanoid mapping on rigs derived from real files
//! (`tests/fixtures/rigs/`), overrides, and invariance to facing, scale and names.

mod common;
use common::{anonymous, fixture, j, rotated_scaled};
use glam::Quat;
use selftouch::skeleton::{map_humanoid, Digit, HumanBone as B, HumanoidMap, MapOverrides, Side};
use selftouch::Skeleton;

fn name_of(s: &Skeleton, m: &HumanoidMap, b: B) -> Option<String> {
    m.joint(b).map(|j| s.names[j].clone())
}

fn dump(s: &Skeleton, m: &HumanoidMap) -> String {
    let mut out = String::new();
    for b in B::ALL {
        out.push_str(&format!("{b}={:?} ", name_of(s, m, b)));
    }
    out.push_str(&format!(
        "\nnotes: {:?} confidence {}",
        m.notes, m.confidence
    ));
    out
}

/// Expects `pairs` of (bone, joint name).
fn expect(s: &Skeleton, m: &HumanoidMap, pairs: &[(B, &str)]) {
    for &(b, n) in pairs {
        assert_eq!(name_of(s, m, b).as_deref(), Some(n), "{b}\n{}", dump(s, m));
    }
}

fn map(f: &str) -> (Skeleton, HumanoidMap) {
    let fx = fixture(f);
    let m = map_humanoid(&fx.skeleton, &[], None).unwrap_or_else(|e| panic!("{f}: {e}"));
    (fx.skeleton, m)
}

fn finger_count(m: &HumanoidMap) -> usize {
    B::ALL
        .iter()
        .filter(|b| b.is_finger() && m.has(**b))
        .count()
}

#[test]
fn mixamo_bvh_maps_all_30_fingers_and_clavicles() {
    let (s, m) = map("mixamo_freebvh");
    expect(
        &s,
        &m,
        &[
            (B::Hips, "mixamorig:Hips"),
            (B::Spine, "mixamorig:Spine"),
            (B::Chest, "mixamorig:Spine1"),
            (B::UpperChest, "mixamorig:Spine2"),
            (B::Neck, "mixamorig:Neck"),
            (B::Head, "mixamorig:Head"),
            (B::LeftShoulder, "mixamorig:LeftShoulder"),
            (B::LeftUpperArm, "mixamorig:LeftArm"),
            (B::LeftLowerArm, "mixamorig:LeftForeArm"),
            (B::RightHand, "mixamorig:RightHand"),
            (B::LeftUpperLeg, "mixamorig:LeftUpLeg"),
            (B::RightToes, "mixamorig:RightToeBase"),
            (B::LeftThumbMetacarpal, "mixamorig:LeftHandThumb1"),
            (B::LeftLittleDistal, "mixamorig:LeftHandPinky3"),
            (B::RightIndexProximal, "mixamorig:RightHandIndex1"),
        ],
    );
    assert_eq!(finger_count(&m), 30);
    // The head-top nub is not the head.
    assert!(m.unmapped.contains(&j(&s, "mixamorig:HeadTop_End")));
    assert_eq!(m.confidence, 1.0, "{:?}", m.notes);
}

#[test]
fn cmu_bvh_has_hands_but_no_fingers() {
    let (s, m) = map("cmu_rest");
    expect(
        &s,
        &m,
        &[
            (B::Hips, "Hips"),
            (B::LeftUpperLeg, "LeftUpLeg"),
            (B::LeftLowerLeg, "LeftLeg"),
            (B::LeftFoot, "LeftFoot"),
            (B::LeftToes, "LeftToeBase"),
            (B::LeftShoulder, "LeftShoulder"),
            (B::LeftUpperArm, "LeftArm"),
            (B::LeftLowerArm, "LeftForeArm"),
            (B::LeftHand, "LeftHand"),
            (B::RightHand, "RightHand"),
            (B::Head, "Head"),
        ],
    );
    // LThumb and LeftHandIndex1 are single coarse joints: not digits.
    assert_eq!(finger_count(&m), 0);
    assert!(m.digits(Side::Left).is_empty());
    // LHipJoint is a pelvis offset, left unmapped.
    assert!(m.unmapped.contains(&j(&s, "LHipJoint")));
}

#[test]
fn second_life_collar_is_shoulder_and_shldr_is_upper_arm() {
    let (s, m) = map("sl_stand_boy03");
    expect(
        &s,
        &m,
        &[
            (B::Hips, "hip"),
            (B::Spine, "abdomen"),
            (B::Chest, "chest"),
            (B::Neck, "neck"),
            (B::Head, "head"),
            (B::LeftShoulder, "lCollar"),
            (B::LeftUpperArm, "lShldr"),
            (B::LeftLowerArm, "lForeArm"),
            (B::LeftHand, "lHand"),
            (B::RightShoulder, "rCollar"),
            (B::RightUpperArm, "rShldr"),
            (B::LeftUpperLeg, "lThigh"),
            (B::LeftLowerLeg, "lShin"),
            (B::LeftFoot, "lFoot"),
        ],
    );
    assert!(!m.has(B::LeftToes));
}

#[test]
fn rigify_orangejuice_a_pose_facing_x_with_30_fingers() {
    let (s, m) = map("rigify_orangejuice");
    expect(
        &s,
        &m,
        &[
            (B::Hips, "spine"),
            (B::Spine, "spine.001"),
            (B::Neck, "spine.004"),
            (B::Head, "spine.005"),
            (B::LeftShoulder, "shoulder.L"),
            (B::LeftUpperArm, "upper_arm.L"),
            (B::LeftLowerArm, "forearm.L"),
            (B::LeftHand, "hand.L"),
            (B::LeftUpperLeg, "thigh.L"),
            (B::LeftToes, "toe.L"),
            (B::LeftThumbMetacarpal, "thumb.01.L"),
            (B::LeftIndexProximal, "f_index.01.L"),
            (B::LeftLittleDistal, "f_pinky.03.L"),
            (B::RightRingIntermediate, "f_ring.02.R"),
        ],
    );
    assert_eq!(finger_count(&m), 30);
    // The heel and the leaf pelvis bones are not mapped.
    assert!(m.unmapped.contains(&j(&s, "heel.02.L")) && m.unmapped.contains(&j(&s, "pelvis.L")));
}

#[test]
fn mannequiny_has_four_digits_and_no_little_finger() {
    let (s, m) = map("mannequiny");
    expect(
        &s,
        &m,
        &[
            (B::Hips, "pelvis"),
            (B::Spine, "spine_01"),
            (B::Chest, "spine_02"),
            (B::Neck, "neck_01"),
            (B::Head, "head"),
            (B::LeftShoulder, "clavicle.l"),
            (B::LeftUpperArm, "upperarm.l"),
            (B::LeftLowerArm, "lowerarm.l"),
            (B::LeftUpperLeg, "thigh.l"),
            (B::LeftLowerLeg, "calf.l"),
            (B::LeftToes, "ball.l"),
            (B::LeftThumbMetacarpal, "thumb_01.l"),
            (B::LeftRingDistal, "ring_03.l"),
            (B::RightIndexProximal, "index_01.r"),
        ],
    );
    for side in Side::BOTH {
        assert_eq!(
            m.digits(side),
            [Digit::Thumb, Digit::Index, Digit::Middle, Digit::Ring]
        );
    }
}

/// Compares the topology-only mapping with the file's own VRM declaration.
fn agrees_with_declaration(f: &str) -> (Skeleton, HumanoidMap) {
    let fx = fixture(f);
    let m = map_humanoid(&fx.skeleton, &[], None).unwrap();
    assert!(!fx.declared.is_empty());
    for (b, name) in &fx.declared {
        assert_eq!(
            name_of(&fx.skeleton, &m, *b).as_deref(),
            Some(name.as_str()),
            "{f}: {b}\n{}",
            dump(&fx.skeleton, &m)
        );
    }
    (fx.skeleton, m)
}

#[test]
fn godette_topology_matches_its_vrm0_declaration_four_digits_no_ring() {
    let (_, m) = agrees_with_declaration("godette_vrm0");
    for side in Side::BOTH {
        assert_eq!(
            m.digits(side),
            [Digit::Thumb, Digit::Index, Digit::Middle, Digit::Little]
        );
    }
}

#[test]
fn vrm1_robot_topology_matches_its_declaration() {
    let (_, m) = agrees_with_declaration("vrm1_debug_robot");
    assert_eq!(finger_count(&m), 30);
}

#[test]
fn declared_hints_are_trusted_and_checked() {
    let fx = fixture("godette_vrm0");
    let s = &fx.skeleton;
    let hints: Vec<(B, usize)> = fx.declared.iter().map(|(b, n)| (*b, j(s, n))).collect();
    let m = map_humanoid(s, &hints, None).unwrap();
    assert_eq!(m.confidence, 1.0, "{:?}", m.notes);
    let e = map_humanoid(s, &[(B::Hips, 999)], None).unwrap_err();
    assert!(
        e.to_string().contains("hips") && e.to_string().contains("999"),
        "{e}"
    );
    let e = map_humanoid(s, &[(B::Hips, 1), (B::Spine, 1)], None).unwrap_err();
    assert!(e.to_string().contains("spine"), "{e}");
    // Swapped arm declarations are kept but lower the confidence.
    let mut swapped = hints.clone();
    for h in swapped.iter_mut() {
        if h.0.name().contains("Arm") || h.0.name().contains("Hand") {
            h.0 = h.0.mirror();
        }
    }
    let m = map_humanoid(s, &swapped, None).unwrap();
    assert!(m.confidence < 1.0, "{:?}", m.notes);
}

#[test]
fn knight_finds_its_ik_feet_then_maps_thumb_and_one_merged_finger() {
    let fx = fixture("quaternius_knight");
    let s = &fx.skeleton;
    // The knight's feet hang off the floor root `Bone` (IK style), not off
    // the lower legs: found by position (below the knee along the thigh,
    // on the leg's side), the pole targets are not feet.
    let m = map_humanoid(s, &[], None).unwrap();
    expect(
        s,
        &m,
        &[
            (B::LeftFoot, "Foot.L"),
            (B::RightFoot, "Foot.R"),
            (B::LeftLowerLeg, "LowerLeg.L"),
        ],
    );
    // Detached: the feet, and the thumbs (children of the lower arm, not the hand).
    let det = m.detached_bones(s);
    assert!(
        det.contains(&B::LeftFoot) && det.contains(&B::RightFoot),
        "{det:?}"
    );
    assert!(
        det.iter()
            .all(|b| b.name().ends_with("Foot") || b.name().contains("Thumb")),
        "{det:?}"
    );
    assert!(
        m.notes
            .iter()
            .any(|n| n.contains("left foot") && n.contains("IK-style")),
        "{:?}",
        m.notes
    );
    assert!(m.confidence < 0.9);
    // Overrides still take precedence and give the same feet.
    let o = MapOverrides::from_json(r#"{"leftFoot": "Foot.L", "rightFoot": "Foot.R", "ignore": ["PoleTarget.L", "PoleTarget.R"]}"#).unwrap();
    let m = map_humanoid(s, &[], Some(&o)).unwrap();
    expect(
        s,
        &m,
        &[
            (B::Hips, "Body"),
            (B::Spine, "Abdomen"),
            (B::Chest, "Torso"),
            (B::Head, "Head"),
            (B::LeftFoot, "Foot.L"),
            (B::LeftUpperArm, "UpperArm.L"),
            (B::LeftHand, "Palm.L"),
            // The knight's file names its thumbs on the wrong side: topology wins.
            (B::LeftThumbMetacarpal, "Thumb.R"),
            (B::LeftThumbProximal, "Thumb2.R"),
            (B::LeftIndexProximal, "MiddleHand.L"),
            (B::LeftIndexIntermediate, "Fingers.L"),
        ],
    );
    for side in Side::BOTH {
        assert_eq!(m.digits(side), [Digit::Thumb, Digit::Index]);
    }
    assert!(m.confidence < 1.0);
    assert!(m.unmapped.contains(&j(s, "PoleTarget.L")));
}

#[test]
fn overrides_apply_and_bad_ones_are_named() {
    let (s, _) = map("mixamo_freebvh");
    let o = MapOverrides::from_json(
        r#"{"leftToes": null, "upperChest": "mixamorig:Spine1", "chest": null}"#,
    )
    .unwrap();
    let m = map_humanoid(&s, &[], Some(&o)).unwrap();
    assert!(!m.has(B::LeftToes) && !m.has(B::Chest));
    assert_eq!(
        name_of(&s, &m, B::UpperChest).as_deref(),
        Some("mixamorig:Spine1")
    );
    assert!(m.missing.contains(&B::LeftToes));
    let o = MapOverrides::from_json(r#"{"leftHand": "NoSuchJoint"}"#).unwrap();
    let e = map_humanoid(&s, &[], Some(&o)).unwrap_err();
    assert!(
        e.to_string().contains("'leftHand'") && e.to_string().contains("NoSuchJoint"),
        "{e}"
    );
    let e = MapOverrides::from_json(r#"{"leftHnd": "x"}"#).unwrap_err();
    assert!(e.to_string().contains("'leftHnd'"), "{e}");
    // Overriding a required bone away is an error naming it.
    let o = MapOverrides::from_json(r#"{"rightFoot": null}"#).unwrap();
    let e = map_humanoid(&s, &[], Some(&o)).unwrap_err();
    assert!(e.message.contains("rightFoot"), "{e}");
}

/// Renames joints of a fixture (old → new) to build another convention's rig.
fn renamed(s: &Skeleton, f: impl Fn(&str) -> String) -> Skeleton {
    let mut out = s.clone();
    for n in out.names.iter_mut() {
        *n = f(n);
    }
    out
}

#[test]
fn left_shoulder_followed_by_left_arm_is_a_clavicle_in_every_convention() {
    // Mixamo (prefixed), Ready Player Me (same names, no prefix), CMU.
    let (mix, _) = map("mixamo_freebvh");
    let rpm = renamed(&mix, |n| n.trim_start_matches("mixamorig:").to_string());
    let (cmu, _) = map("cmu_rest");
    for s in [&mix, &rpm, &cmu] {
        let m = map_humanoid(s, &[], None).unwrap();
        let sh = s.names[m.joint(B::LeftShoulder).unwrap()].clone();
        let ua = s.names[m.joint(B::LeftUpperArm).unwrap()].clone();
        assert!(
            sh.ends_with("LeftShoulder") && ua.ends_with("LeftArm"),
            "{sh} {ua}"
        );
    }
    // Second Life bento names: mShoulderLeft follows mCollarLeft and is the upper arm.
    let (sl, _) = map("sl_stand_boy03");
    let bento = renamed(&sl, |n| match n {
        "lCollar" => "mCollarLeft".into(),
        "lShldr" => "mShoulderLeft".into(),
        "lForeArm" => "mElbowLeft".into(),
        "lHand" => "mWristLeft".into(),
        o => o.to_string(),
    });
    let m = map_humanoid(&bento, &[], None).unwrap();
    assert_eq!(
        name_of(&bento, &m, B::LeftShoulder).as_deref(),
        Some("mCollarLeft")
    );
    assert_eq!(
        name_of(&bento, &m, B::LeftUpperArm).as_deref(),
        Some("mShoulderLeft")
    );
    assert_eq!(
        name_of(&bento, &m, B::LeftHand).as_deref(),
        Some("mWristLeft")
    );
}

#[test]
fn mapping_is_invariant_to_facing_scale_and_names() {
    for f in [
        "mixamo_freebvh",
        "cmu_rest",
        "rigify_orangejuice",
        "vrm1_debug_robot",
        "godette_vrm0",
        "mannequiny",
    ] {
        let fx = fixture(f);
        let base = map_humanoid(&fx.skeleton, &[], None).unwrap().joint_of;
        for (deg, scale) in [(90.0f32, 1.0), (180.0, 1.0), (-90.0, 100.0), (0.0, 0.01)] {
            let s = rotated_scaled(&fx.skeleton, Quat::from_rotation_y(deg.to_radians()), scale);
            let m = map_humanoid(&s, &[], None).unwrap();
            assert_eq!(m.joint_of, base, "{f} rotated {deg}° scaled {scale}");
        }
        // Names stripped: topology alone still finds the body and its sides.
        let anon = anonymous(&fx.skeleton);
        let m = map_humanoid(&anon, &[], None).unwrap_or_else(|e| panic!("{f} anonymous: {e}"));
        for b in [
            B::Hips,
            B::Head,
            B::LeftUpperArm,
            B::LeftHand,
            B::RightLowerArm,
            B::LeftUpperLeg,
            B::RightFoot,
            B::Spine,
        ] {
            assert_eq!(m.joint(b), base[b.index()], "{f} anonymous: {b}");
        }
    }
}

#[test]
fn second_life_bento_folded_spine_maps_like_the_classic_rig() {
    // mSpine1..4 fold back onto hip/abdomen/chest (zero net offset): skipped.
    let (s, m) = map("sl_bento_tower");
    expect(
        &s,
        &m,
        &[
            (B::Hips, "hip"),
            (B::Spine, "abdomen"),
            (B::Chest, "chest"),
            (B::Neck, "neck"),
            (B::Head, "head"),
            (B::LeftEye, "mEyeLeft"),
            (B::RightEye, "mEyeRight"),
            (B::LeftShoulder, "lCollar"),
            (B::LeftUpperArm, "lShldr"),
            (B::RightHand, "rHand"),
            (B::LeftFoot, "lFoot"),
        ],
    );
    assert!(!m.has(B::UpperChest));
    for n in ["mSpine1", "mSpine2", "mSpine3", "mSpine4"] {
        assert!(m.unmapped.contains(&j(&s, n)), "{n}");
    }
}

#[test]
fn quaternius_four_joint_fingers_skip_the_metacarpal() {
    let fx = fixture("quaternius_adventurer");
    let s = &fx.skeleton;
    let o = MapOverrides::from_json(r#"{"leftFoot": "Foot.L", "rightFoot": "Foot.R"}"#).unwrap();
    let m = map_humanoid(s, &[], Some(&o)).unwrap();
    // Index1.L sits at the wrist (a metacarpal): proximal..distal = Index2..4.
    expect(
        s,
        &m,
        &[
            (B::LeftHand, "Wrist.L"),
            (B::LeftIndexProximal, "Index2.L"),
            (B::LeftIndexDistal, "Index4.L"),
            (B::RightLittleProximal, "Pinky2.R"),
            (B::LeftThumbMetacarpal, "Thumb1.L"),
            (B::LeftThumbDistal, "Thumb3.L"),
            (B::LeftUpperArm, "UpperArm.L"),
            (B::Head, "Head"),
        ],
    );
    assert_eq!(finger_count(&m), 30);
    assert!(m.unmapped.contains(&j(s, "Index1.L")));
}

#[test]
fn random_skeletons_never_panic() {
    // Fuzz-style: random trees with random offsets (including zero-length
    // and coincident joints) either map or fail with an Invalid error; when
    // they map, rest frames and a transfer stay finite.
    use selftouch::skeleton::rest::{CanonicalPose, RestFrames, RestScratch};
    let mut seed = 12345u32;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        (seed % 10_000) as f32 / 10_000.0
    };
    let (mut ok, mut err) = (0, 0);
    for case in 0..300 {
        let n = 1 + (next() * 60.0) as usize;
        let mut names = Vec::new();
        let mut parents = Vec::new();
        let mut rest = Vec::new();
        for i in 0..n {
            names.push(format!("j{i}"));
            parents.push(if i == 0 {
                None
            } else {
                Some((next() * i as f32) as usize)
            });
            let t = if next() < 0.1 {
                glam::Vec3::ZERO
            } else {
                glam::Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5)
            };
            rest.push(selftouch::Transform::from_translation(t));
        }
        let s = Skeleton::new(names, parents, rest).unwrap();
        match map_humanoid(&s, &[], None) {
            Ok(m) => {
                ok += 1;
                let rf = RestFrames::new(&s, &m).unwrap();
                let mut c = CanonicalPose::t_pose(1.0);
                let mut sc = RestScratch::new(s.len());
                let mut pose = selftouch::Pose::rest(&s);
                rf.to_canonical(&s, &pose, &mut sc, &mut c);
                rf.apply_canonical(&s, &c, &mut sc, &mut pose);
                assert!(pose.is_finite(), "case {case}");
            }
            Err(e) => {
                err += 1;
                assert_eq!(e.kind, selftouch::ErrorKind::Invalid, "case {case}: {e}");
            }
        }
    }
    assert!(err > 0, "random trees are rarely humanoids ({ok} mapped)");
}

//! Tests of the BVH reader and writer on small hand-written files.

use glam::{Affine3A, Quat, Vec3};

use super::*;
use crate::skeleton::Pose;

/// A root with one rotating joint `a` and a child end site 1 unit along `child`.
fn two_joint(channels_a: &str, values_a: &str, child: Vec3) -> String {
    format!(
        "HIERARCHY\nROOT root\n{{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xposition Yposition Zposition\n\tJOINT a\n\t{{\n\t\tOFFSET 0 1 0\n\t\tCHANNELS 3 {channels_a}\n\t\tEnd Site\n\t\t{{\n\t\t\tOFFSET {} {} {}\n\t\t}}\n\t}}\n}}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 {values_a}\n",
        child.x, child.y, child.z
    )
}

fn metres() -> BvhOptions {
    BvhOptions {
        units: BvhUnits::Metres,
        ..Default::default()
    }
}

fn world_positions(t: &Take, frame: usize) -> Vec<Vec3> {
    let n = t.skeleton.len();
    let mut scratch = vec![Affine3A::IDENTITY; n];
    let mut p = vec![Vec3::ZERO; n];
    t.skeleton
        .joint_positions(&t.frames[frame], &mut scratch, &mut p);
    p
}

#[test]
fn rotation_channels_compose_intrinsically_in_listed_order() {
    // Joint `a` at (0,1,0); its end site 1 unit along local +Y.
    // "Zrotation 90 Xrotation 90": R = Rz(90)·Rx(90). Rx(90) takes +Y to +Z,
    // then Rz(90) leaves +Z alone: the tip is at a + (0,0,1) = (0,1,1).
    let t = parse(
        &two_joint("Zrotation Xrotation Yrotation", "90 90 0", Vec3::Y),
        &metres(),
    )
    .unwrap();
    assert!(
        world_positions(&t, 0)[2].abs_diff_eq(Vec3::new(0.0, 1.0, 1.0), 1e-6),
        "{:?}",
        world_positions(&t, 0)
    );
    // "Xrotation 90 Zrotation 90": R = Rx(90)·Rz(90). Rz(90) takes +Y to -X,
    // then Rx(90) leaves -X alone: the tip is at (-1,1,0).
    let t = parse(
        &two_joint("Xrotation Zrotation Yrotation", "90 90 0", Vec3::Y),
        &metres(),
    )
    .unwrap();
    assert!(world_positions(&t, 0)[2].abs_diff_eq(Vec3::new(-1.0, 1.0, 0.0), 1e-6));
    // Child along +X, "Xrotation 90 Yrotation 90 Zrotation 0": R = Rx(90)·Ry(90).
    // Ry(90) takes +X to -Z, Rx(90) takes -Z to +Y: tip at (0,2,0).
    let t = parse(
        &two_joint("Xrotation Yrotation Zrotation", "90 90 0", Vec3::X),
        &metres(),
    )
    .unwrap();
    assert!(world_positions(&t, 0)[2].abs_diff_eq(Vec3::new(0.0, 2.0, 0.0), 1e-6));
    // The stored local rotation is the matrix product itself.
    let want =
        Quat::from_rotation_x(90f32.to_radians()) * Quat::from_rotation_y(90f32.to_radians());
    assert!(t.frames[0].local_rotations[1].dot(want).abs() > 1.0 - 1e-6);
}

#[test]
fn rest_pose_is_offsets_with_identity_rotations_and_end_sites_are_joints() {
    let t = parse(
        &two_joint(
            "Zrotation Xrotation Yrotation",
            "10 20 30",
            Vec3::new(0.0, 0.5, 0.0),
        ),
        &metres(),
    )
    .unwrap();
    assert_eq!(t.format, SourceFormat::Bvh);
    assert_eq!(t.skeleton.names, vec!["root", "a", "a_end"]);
    assert_eq!(t.skeleton.parents, vec![None, Some(0), Some(1)]);
    assert!(t
        .skeleton
        .rest_local
        .iter()
        .all(|r| r.rotation == Quat::IDENTITY));
    assert_eq!(
        t.skeleton.rest_local[2].translation,
        Vec3::new(0.0, 0.5, 0.0)
    );
    assert_eq!(t.frames[0].local_rotations[2], Quat::IDENTITY);
    assert_eq!(t.frame_time_s, 0.1);
}

#[test]
fn root_position_channels_replace_offset_components() {
    // Only Y is a channel: X and Z keep the OFFSET (2, _, 3).
    let text = "HIERARCHY\nROOT r\n{\nOFFSET 2 0 3\nCHANNELS 2 Yposition Zrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n7 0\n";
    let t = parse(text, &metres()).unwrap();
    assert_eq!(t.frames[0].root_translation, Vec3::new(2.0, 7.0, 3.0));
}

#[test]
fn units_scale_offsets_and_root_translation_and_are_reported() {
    let text = two_joint("Zrotation Xrotation Yrotation", "0 0 0", Vec3::Y)
        .replace("0 0 0 0 0 0\n", "1 2 3 0 0 0\n");
    let opts = BvhOptions {
        units: BvhUnits::Centimetres,
        ..Default::default()
    };
    let (t, d) = parse_with_units(&text, &opts).unwrap();
    assert_eq!(d.metres_per_unit, 0.01);
    assert!(t.frames[0]
        .root_translation
        .abs_diff_eq(Vec3::new(0.01, 0.02, 0.03), 1e-7));
    assert!((t.skeleton.rest_local[1].translation.y - 0.01).abs() < 1e-7);
    assert_eq!(t.warnings[0].context, "BVH units");
    // Auto on a 2-unit-tall rig: inside the metres range.
    let (_, d) = parse_with_units(&text, &BvhOptions::default()).unwrap();
    assert_eq!(d.units, BvhUnits::Metres);
    assert_eq!(d.rest_height_file_units, 2.0);
    let bad = BvhOptions {
        units: BvhUnits::Scale(-1.0),
        ..Default::default()
    };
    assert_eq!(parse(&text, &bad).unwrap_err().context, "BVH options");
}

/// A small deterministic PRNG (xorshift64*), for tests only.
pub(super) struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn synthetic_take() -> Take {
    // Chain root → spine → head → head_end, plus a leaf `hand` off the spine
    // (a leaf that is not an end site, written as a childless JOINT).
    // A leg reaching 0.8 m below the hips makes the rig 1.7 m tall.
    let names = ["hips", "spine", "head", "head_end", "hand", "leg"]
        .map(String::from)
        .to_vec();
    let parents = vec![None, Some(0), Some(1), Some(2), Some(1), Some(0)];
    let offs = [
        Vec3::new(0.0, 0.9, 0.0),
        Vec3::new(0.0, 0.2, -0.01),
        Vec3::new(0.0, 0.5, 0.0),
        Vec3::new(0.0, 0.2, 0.0),
        Vec3::new(0.3, 0.4, 0.0),
        Vec3::new(0.1, -0.8, 0.0),
    ];
    let rest = offs
        .iter()
        .map(|&o| Transform::from_translation(o))
        .collect();
    let skeleton = Skeleton::new(names, parents, rest).unwrap();
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let frames = (0..40)
        .map(|f| {
            let mut local_rotations: Vec<Quat> = (0..6)
                .map(|_| {
                    let axis = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5)
                        .normalize_or(Vec3::Y);
                    Quat::from_axis_angle(axis, (rng.unit() * 2.0 - 1.0) * std::f32::consts::PI)
                })
                .collect();
            local_rotations[3] = Quat::IDENTITY; // end site
            if f == 0 {
                // Exact gimbal lock in ZXY (x = 90°) on the spine.
                local_rotations[1] = Quat::from_rotation_z(0.4)
                    * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)
                    * Quat::from_rotation_y(-1.0);
            }
            Pose {
                local_rotations,
                root_translation: Vec3::new(rng.unit(), 0.9 + rng.unit() * 0.1, -rng.unit()),
            }
        })
        .collect();
    Take {
        name: "synthetic".into(),
        format: SourceFormat::Generated,
        skeleton,
        frame_time_s: 1.0 / 60.0,
        frames,
        humanoid_hints: Vec::new(),
        warnings: Vec::new(),
    }
}

/// Asserts two takes have the same skeleton layout, rest translations and
/// poses within `tol` (quaternions compared up to sign).
pub(super) fn assert_same_motion(a: &Take, b: &Take, tol: f32) {
    assert_eq!(a.skeleton.names, b.skeleton.names);
    assert_eq!(a.skeleton.parents, b.skeleton.parents);
    assert_eq!(a.frames.len(), b.frames.len());
    assert!((a.frame_time_s - b.frame_time_s).abs() <= 1e-9 * a.frame_time_s.max(1.0));
    for (ra, rb) in a.skeleton.rest_local.iter().zip(&b.skeleton.rest_local) {
        assert!(
            ra.translation.abs_diff_eq(rb.translation, tol),
            "{:?} vs {:?}",
            ra.translation,
            rb.translation
        );
    }
    for (f, (fa, fb)) in a.frames.iter().zip(&b.frames).enumerate() {
        assert!(
            fa.root_translation.abs_diff_eq(fb.root_translation, tol),
            "frame {f}"
        );
        for (j, (qa, qb)) in fa
            .local_rotations
            .iter()
            .zip(&fb.local_rotations)
            .enumerate()
        {
            let d = (*qa - *qb).length().min((*qa + *qb).length());
            assert!(d <= tol, "frame {f} joint {j}: {qa} vs {qb}");
        }
    }
}

#[test]
fn write_then_parse_round_trips_a_synthetic_take() {
    let t = synthetic_take();
    let text = write(&t);
    assert!(
        text.contains("End Site") && text.contains("JOINT hand"),
        "{text}"
    );
    let back = parse(&text, &metres()).unwrap();
    assert_same_motion(&t, &back, 1e-5);
    // In inches, read back with Auto: 1.7 m → 66.9 in, detected as inches.
    let text = write_with_units(&t, BvhUnits::Inches).unwrap();
    let (back, d) = parse_with_units(&text, &BvhOptions::default()).unwrap();
    assert_eq!(d.units, BvhUnits::Inches);
    assert_same_motion(&t, &back, 1e-5);
}

#[test]
fn tolerates_crlf_tabs_case_and_header_variants() {
    let base = two_joint("zROTATION xrotation Yrotation", "1 2 3", Vec3::Y);
    let variants = [
        base.replace('\n', "\r\n"),
        base.replace("\n\t", "\n   \t  ")
            .replace("Frame Time: 0.1", "FRAME TIME:0.1"),
        base.replace("Frames: 1", "frames:\t1")
            .replace("Frame Time: 0.1", "FrameTime 0.1"),
        base.replace("MOTION", "motion")
            .replace("HIERARCHY", "hierarchy")
            .replace("End Site", "end site"),
        format!("\u{feff}{base}\n\n"),
    ];
    let want = parse(&base, &metres()).unwrap();
    for v in &variants {
        let t = parse(v, &metres()).unwrap_or_else(|e| panic!("{e}\n{v}"));
        assert_eq!(t.frames, want.frames);
        assert_eq!(t.frame_time_s, 0.1);
    }
}

#[test]
fn lines_after_the_last_frame_are_ignored_with_a_warning() {
    let text = format!(
        "{}1 1\n1 1\n",
        two_joint("Zrotation Xrotation Yrotation", "1 2 3", Vec3::Y)
    );
    let t = parse(&text, &metres()).unwrap();
    assert_eq!(t.frames.len(), 1);
    let w = t
        .warnings
        .iter()
        .find(|w| w.message.contains("after the last declared frame"))
        .unwrap();
    assert_eq!(
        w.to_string(),
        "BVH line 20: 2 non-empty line(s) after the last declared frame ignored"
    );
}

#[test]
fn non_root_position_channels_keep_the_offset_and_warn_when_they_move() {
    let text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\nJOINT a\n{\nOFFSET 0 1 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0 0 1 0 0 0 0\n0 0 0 0 1.5 0 0 0 0\n";
    let t = parse(text, &metres()).unwrap();
    assert_eq!(t.skeleton.rest_local[1].translation, Vec3::Y);
    let w = t
        .warnings
        .iter()
        .find(|w| w.message.contains("non-root joint 'a'"))
        .unwrap();
    assert_eq!(w.context, "BVH line 6");
    assert!(w.message.contains("0.5000 m"), "{w}");
    // Constant values equal to the OFFSET: no warning.
    let t = parse(&text.replace("1.5", "1"), &metres()).unwrap();
    assert!(!t.warnings.iter().any(|w| w.message.contains("non-root")));
}

#[test]
fn malformed_motion_errors_name_the_line() {
    let ok = two_joint("Zrotation Xrotation Yrotation", "1 2 3", Vec3::Y);
    let cases: Vec<(String, &str)> = vec![
        (
            ok.replace("0 0 0 1 2 3", "0 0 0 1 2"),
            "BVH line 19: frame 0 has 5 values, the hierarchy declares 6 channels (too few)",
        ),
        (
            ok.replace("0 0 0 1 2 3", "0 0 0 1 2 3 4"),
            "BVH line 19: frame 0 has 7 values",
        ),
        (
            ok.replace("0 0 0 1 2 3", "0 0 0 1 x 3"),
            "BVH line 19: channel value 'x' is not a number",
        ),
        (
            ok.replace("0 0 0 1 2 3", "0 0 0 1 NaN 3"),
            "BVH line 19: channel value 'NaN' is not a finite number",
        ),
        (
            ok.replace("0 0 0 1 2 3", "0 0 0 1 -inf 3"),
            "BVH line 19: channel value '-inf' is not a finite number",
        ),
        (
            ok.replace("0 0 0 1 2 3", "1e300 0 0 1 2 3"),
            "BVH line 19: root position does not fit",
        ),
        (
            ok.replace("Frames: 1", "Frames: 99999999999999"),
            "BVH line 19: file ends after 1 of the 99999999999999 frames",
        ),
        (
            ok.replace("Frames: 1", "Frames: -3"),
            "BVH line 17: frame count '-3' is not a whole number",
        ),
        (
            ok.replace("Frame Time: 0.1", "Frame Time: 0"),
            "BVH line 18: Frame Time must be positive",
        ),
        (
            ok.replace("Frame Time: 0.1", "Frame Time: -0.1"),
            "BVH line 18: Frame Time must be positive",
        ),
        (
            ok.replace("Frame Time: 0.1", "Frame Time: nan"),
            "BVH line 18: Frame Time 'nan' is not a finite",
        ),
        (
            ok.replace("Frame Time: 0.1", "Frame Time: 1e-50"),
            "BVH line 18: Frame Time must be positive",
        ),
        (
            ok.replace("Frame Time: 0.1", "Frame Time: 1e300"),
            "BVH line 18: Frame Time must be positive",
        ),
        (
            ok.replace("Frame Time: 0.1\n", ""),
            "BVH line 18: expected 'Frames:' or 'Frame Time:', found '0 0 0 1 2 3'",
        ),
        (
            ok.replace("Frame Time: 0.1\n0 0 0 1 2 3\n", ""),
            "BVH line 17: file ends before the 'Frame Time:' line",
        ),
        (
            ok.replace("Frame Time: 0.1", "Speed: 0.1"),
            "BVH line 18: expected 'Frames:' or 'Frame Time:'",
        ),
        (
            ok.replace("MOTION", "MOTION 3"),
            "BVH line 16: unexpected text after MOTION",
        ),
        (
            ok.split("MOTION").next().unwrap().to_string(),
            "BVH line 15: file ends without a MOTION section",
        ),
        (
            ok.replace("CHANNELS 3 Xposition Yposition Zposition", ""),
            "BVH line 19: frame 0 has 6 values, the hierarchy declares 3 channels (too many)",
        ),
    ];
    for (text, want) in &cases {
        let e = parse(text, &metres()).unwrap_err().to_string();
        assert!(e.starts_with(want), "want {want}\n got {e}");
    }
}

#[test]
fn every_line_truncation_is_an_error_naming_a_line() {
    let ok = two_joint("Zrotation Xrotation Yrotation", "1 2 3", Vec3::Y)
        .replace("Frames: 1", "Frames: 2")
        + "0 0 0 4 5 6\n";
    assert!(parse(&ok, &metres()).is_ok());
    let lines: Vec<&str> = ok.lines().collect();
    for cut in 0..lines.len() {
        let text = lines[..cut].join("\n");
        let e = parse(&text, &metres()).expect_err(&format!("cut at {cut}"));
        assert!(e.context.starts_with("BVH line "), "cut at {cut}: {e}");
    }
}

#[test]
fn parse_bytes_refuses_binary_and_non_utf8() {
    let ok = two_joint("Zrotation Xrotation Yrotation", "1 2 3", Vec3::Y);
    assert!(parse_bytes(ok.as_bytes(), &metres()).is_ok());
    let mut bin = ok.clone().into_bytes();
    bin[30] = 0;
    assert!(parse_bytes(&bin, &metres())
        .unwrap_err()
        .to_string()
        .contains("binary"));
    let mut latin1 = ok.into_bytes();
    latin1.splice(0..0, b"\n\n\xe9\n".iter().copied());
    assert_eq!(
        parse_bytes(&latin1, &metres()).unwrap_err().to_string(),
        "BVH line 3: not UTF-8 text: BVH files are plain text"
    );
}

#[test]
fn drop_tpose_frame0_and_detection() {
    let text = two_joint("Zrotation Xrotation Yrotation", "0 0 0", Vec3::Y)
        .replace("Frames: 1", "Frames: 2")
        + "0 0 0 40 0 0\n";
    let t = parse(&text, &metres()).unwrap();
    assert!(frame0_looks_like_tpose(&t));
    let dropped = parse(
        &text,
        &BvhOptions {
            drop_tpose_frame0: true,
            ..metres()
        },
    )
    .unwrap();
    assert_eq!(dropped.frames.len(), 1);
    assert_eq!(dropped.frames[0], t.frames[1]);
    assert!(
        !frame0_looks_like_tpose(&dropped),
        "a single frame has nothing to differ from"
    );
}

#[test]
fn duplicate_names_are_renamed_with_a_warning() {
    let text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nJOINT a\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n0 0\n";
    let t = parse(text, &metres()).unwrap();
    assert_eq!(t.skeleton.names, vec!["a", "a_2"]);
    assert!(t
        .warnings
        .iter()
        .any(|w| w.context == "BVH line 6" && w.message.contains("renamed")));
}

#[test]
fn zero_channels_and_deep_nesting_do_not_panic() {
    let text =
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\nMOTION\nFrames: 1000000000000\nFrame Time: 1\n";
    assert!(parse(text, &metres())
        .unwrap_err()
        .message
        .contains("no channels"));
    // 9 000 nested joints: no recursion, so no stack overflow (the writer
    // caps indentation, so its output stays linear in size).
    let mut s = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n");
    for i in 0..9000 {
        s.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\n"));
    }
    s.push_str(&"}\n".repeat(9001));
    s.push_str("MOTION\nFrames: 1\nFrame Time: 1\n5\n");
    let t = parse(&s, &BvhOptions::default()).unwrap();
    assert_eq!(t.skeleton.len(), 9001);
    let out = write(&t);
    assert_eq!(
        parse(
            &out,
            &BvhOptions {
                units: BvhUnits::Metres,
                ..Default::default()
            }
        )
        .unwrap()
        .skeleton
        .len(),
        9001
    );
}

#[test]
fn detected_units_matches_parse_and_needs_only_the_hierarchy() {
    // 70 units tall (hips at 40 above the feet, head tip 30 above the hips): inches.
    let text = "HIERARCHY\nROOT hip\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\nJOINT head\n{\nOFFSET 0 30 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 0 0 0\n}\n}\nJOINT leg\n{\nOFFSET 0 -40 0\nCHANNELS 1 Xrotation\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 40 0 0 0\n";
    let hierarchy_only = text.split("MOTION").next().unwrap();
    let d = detected_units(hierarchy_only, BvhUnits::Auto).unwrap();
    assert_eq!(d.units, BvhUnits::Inches);
    assert_eq!(d.rest_height_file_units, 70.0);
    assert!(d.confident && d.detected);
    let (t, d2) = parse_with_units(text, &BvhOptions::default()).unwrap();
    assert_eq!(d, d2);
    assert!((t.frames[0].root_translation.y - 40.0 * 0.0254).abs() < 1e-6);
    assert!(
        t.warnings[0].message.starts_with("units detected: inches"),
        "{}",
        t.warnings[0]
    );
    let given = detected_units(hierarchy_only, BvhUnits::Centimetres).unwrap();
    assert!(!given.detected && given.metres_per_unit == 0.01);
}

#[test]
fn a_second_root_keeps_its_offset_and_frames_zero_is_an_empty_take() {
    let text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\nROOT b\n{\nOFFSET 1 2 3\nCHANNELS 4 Xposition Yposition Zposition Yrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n5 6 7 1 2 3 90\n";
    let t = parse(text, &metres()).unwrap();
    assert_eq!(t.skeleton.parents, vec![None, None]);
    assert_eq!(t.frames[0].root_translation, Vec3::new(5.0, 6.0, 7.0));
    assert_eq!(
        t.skeleton.rest_local[1].translation,
        Vec3::new(1.0, 2.0, 3.0)
    );
    assert!(
        !t.warnings.iter().any(|w| w.message.contains("non-root")),
        "values equal the OFFSET"
    );
    let t = parse(&text.replace("Frames: 1", "Frames: 0"), &metres()).unwrap();
    assert!(t.frames.is_empty());
    assert!(t.warnings.iter().any(|w| w.context == "BVH line 15"));
}

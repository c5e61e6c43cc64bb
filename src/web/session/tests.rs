use super::*;
use crate::web::demo::{demo_take, preset_avatar, DEFAULT_TAKE};
use crate::HumanBone;

fn clock() -> f64 {
    0.0
}

fn session(avatar: &str) -> Session {
    let mut s = Session::new();
    s.load_preset_avatar(avatar).unwrap();
    s.set_take(demo_take(DEFAULT_TAKE).unwrap()).unwrap();
    s.set_method("direct").unwrap();
    s
}

fn avatar_joint_ws(s: &Session, bone: HumanBone) -> Vec3 {
    let a = s.avatar.as_ref().unwrap();
    s.view_world(1)[a.setup.map.joint(bone).unwrap()]
        .translation
        .into()
}

#[test]
fn direct_onto_the_performer_itself_reproduces_the_take() {
    // apply_canonical(to_canonical(p)) on the same rig gives back p's world
    // transforms, and the hips scale is 1: every joint lands where the take has it.
    let mut s = session("performer");
    for f in [0, 37, 60, 119] {
        s.seek(f).unwrap();
        s.solve(&clock).unwrap();
        for (j, (a, p)) in s.view_world(1).iter().zip(s.performer_world()).enumerate() {
            assert!(
                (a.translation - p.translation).length() < 1e-4,
                "frame {f} joint {j}"
            );
        }
    }
}

#[test]
fn direct_onto_the_ogre_keeps_the_arm_raise() {
    // Bone directions are kept in the body frame, so the ogre's left hand is
    // above its shoulder at mid-take (upper arm 60° above horizontal) and below at frame 0.
    let mut s = session("ogre");
    s.seek(60).unwrap();
    s.solve(&clock).unwrap();
    assert!(
        avatar_joint_ws(&s, HumanBone::LeftHand).y
            > avatar_joint_ws(&s, HumanBone::LeftUpperArm).y + 0.2
    );
    s.seek(0).unwrap();
    s.solve(&clock).unwrap();
    assert!(
        avatar_joint_ws(&s, HumanBone::LeftHand).y
            < avatar_joint_ws(&s, HumanBone::LeftUpperArm).y - 0.2
    );
    assert_eq!(s.status("none").solved_frames, 2);
}

#[test]
fn rest_avatar_without_take_has_identity_skin() {
    // skin = world · rest_world⁻¹ is the identity in the rest pose.
    let mut s = Session::new();
    s.set_avatar(preset_avatar("child").unwrap()).unwrap();
    s.solve(&clock).unwrap();
    for m in s.skin_matrices(1) {
        assert!(m.abs_diff_eq(Mat4::IDENTITY, 1e-5));
    }
}

#[test]
fn playhead_loops_and_checks_its_input() {
    let mut s = session("ogre");
    let dt = s.take().unwrap().frame_time_s as f64;
    // 120 frames: stepping 121.5 frames from 0 lands in frame 1.
    s.step(121.5 * dt).unwrap();
    assert_eq!(s.frame(), 1);
    s.step(-2.0 * dt).unwrap();
    assert_eq!(s.frame(), 119);
    assert!(s.step(f64::NAN).is_err());
    let e = s.seek(120).unwrap_err().to_string();
    assert!(e.contains("0..=119"), "{e}");
    assert!(Session::new().seek(0).is_err());
}

#[test]
fn methods_parse_and_unknown_ones_are_refused() {
    let mut s = session("ogre");
    s.set_method("egocentric").unwrap();
    assert_eq!(s.method(), Method::Egocentric);
    assert_eq!(s.view_method(0), Some(Method::Direct));
    assert_eq!(s.view_method(1), Some(Method::Egocentric));
    let e = s.set_method("magic").unwrap_err().to_string();
    assert!(e.contains("known: egocentric"), "{e}");
    assert_eq!(s.method(), Method::Egocentric);
    let st = s.status("webgl2");
    assert_eq!(st.methods.iter().filter(|m| m.available).count(), 3);
    assert!(s.set_layout(0, true).is_err());
    s.set_layout(8, false).unwrap();
    assert_eq!(s.view_count(), 9);
    assert!(!s.view_visible(0) && s.view_visible(8));
}

#[test]
fn status_is_plain_json_with_the_documented_keys() {
    let mut s = session("ogre");
    s.solve(&|| 1.0).unwrap();
    let v = serde_json::to_value(s.status("webgpu")).unwrap();
    for k in [
        "backend",
        "avatar",
        "take",
        "frame",
        "method",
        "solveMicros",
        "contacts",
        "errors",
        "frameCount",
    ] {
        assert!(v.get(k).is_some(), "missing {k}: {v}");
    }
    assert_eq!(v["backend"], "webgpu");
    assert_eq!(v["take"]["frames"], 120);
    assert_eq!(v["avatar"]["name"], "ogre");
    assert_eq!(v["solveMicros"], 0.0); // the clock did not move
}

#[test]
fn bad_files_are_errors_and_keep_the_previous_state() {
    let mut s = session("ogre");
    let e = s
        .load_avatar_bytes(b"not a model", "junk.glb", None)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("junk.glb"), "{e}");
    let e = s
        .load_take_bytes(b"HIERARCHY\nROOT", "broken.bvh")
        .unwrap_err()
        .to_string();
    assert!(e.contains("broken.bvh") || e.contains("BVH"), "{e}");
    assert_eq!(s.status("none").avatar.unwrap().name, "ogre");
    assert_eq!(s.frame_count(), 120);
}

#[test]
fn exports_read_back_with_the_same_motion() {
    let s = session("ogre");
    let retargeted = s.retargeted_take().unwrap();
    let bvh = s.export("bvh").unwrap();
    let back = crate::io::read_takes_bytes(&bvh, None, "x", &crate::io::bvh::BvhOptions::default())
        .unwrap();
    assert_eq!(back[0].frames.len(), 120);
    let glb = s.export("glb").unwrap();
    let takes =
        crate::io::read_takes_bytes(&glb, None, "x.glb", &crate::io::bvh::BvhOptions::default())
            .unwrap();
    assert_eq!(takes[0].frames.len(), 120);
    // FK of the re-read BVH's frame 60 puts the left hand where the retargeted take has it.
    let hand = |t: &Take| {
        let j = t
            .skeleton
            .find("leftHand")
            .or_else(|| t.skeleton.find("LeftHand"))
            .unwrap();
        let mut w = vec![Affine3A::IDENTITY; t.skeleton.len()];
        t.skeleton.world_transforms(&t.frames[60], &mut w);
        w[j].translation
    };
    assert!((hand(&back[0]) - hand(&retargeted)).length() < 1e-3);
    let vrma = s.export("vrma").unwrap();
    assert_eq!(&vrma[..4], b"glTF");
    assert!(s
        .export("fbx")
        .unwrap_err()
        .to_string()
        .contains("known: bvh"));
    assert!(Session::new().export("bvh").is_err());
}

/// The repository's own assets (assets/ is part of the repository).
fn asset(path: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets")
            .join(path),
    )
    .unwrap_or_else(|e| panic!("assets/{path}: {e}"))
}

fn belly_on_ogre_file() -> Session {
    let mut s = Session::new();
    s.load_avatar_bytes(&asset("avatars/ogre.glb"), "ogre.glb", None)
        .unwrap();
    s.load_take_bytes(&asset("takes/hand_on_belly.bvh"), "hand_on_belly.bvh")
        .unwrap();
    s
}

#[test]
fn calibration_round_trips_through_its_json_and_is_keyed_to_the_file() {
    let mut s = belly_on_ogre_file();
    let sha = s.avatar_sha256().unwrap().to_string();
    assert_eq!(
        sha,
        crate::calibrate::content_hash(&asset("avatars/ogre.glb"))
    );
    // Loaded as every driver builds it: already fitted to its mesh.
    assert_eq!(
        s.status("none").avatar.unwrap().body,
        BodySource::Calibrated
    );
    let json = s.calibrate().unwrap();
    assert_eq!(
        s.status("none").avatar.unwrap().body,
        BodySource::Calibrated
    );
    assert!(json.contains(&sha));
    // The document is the load's own fit: building the avatar from it
    // gives the body the CLI builds for the same file.
    let (_, cli) = {
        let bytes = asset("avatars/ogre.glb");
        let a = crate::io::read_avatar_bytes(&bytes, None, "ogre.glb").unwrap();
        let c = crate::build::avatar(&a, &Default::default()).unwrap();
        (a, c)
    };
    assert_eq!(
        crate::calibrate::Calibration::from_json(&json)
            .unwrap()
            .body,
        cli.setup.body
    );
    // A second visit: the cached document is accepted and gives the same body.
    let mut again = belly_on_ogre_file();
    again.apply_calibration(&json).unwrap();
    assert_eq!(
        again.status("none").avatar.unwrap().body,
        BodySource::Cached
    );
    for f in [0, 60] {
        s.seek(f).unwrap();
        again.seek(f).unwrap();
        s.solve(&clock).unwrap();
        again.solve(&clock).unwrap();
        assert_eq!(s.view_world(1), again.view_world(1), "frame {f}");
    }
    // Another file's hash is refused and the body stays.
    let other = json.replace(&sha, &"0".repeat(64));
    let e = again.apply_calibration(&other).unwrap_err().to_string();
    assert!(e.contains("recalibrate"), "{e}");
    assert_eq!(
        again.status("none").avatar.unwrap().body,
        BodySource::Cached
    );
    assert!(again.apply_calibration("{").is_err());
    // A cached document from before skin heights is stale: refused (the
    // page then recalibrates), before its hash is even compared.
    let v1 = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/golden/calibration_child_v1.json"),
    )
    .unwrap();
    let e = again.apply_calibration(&v1).unwrap_err().to_string();
    assert!(e.contains("version 1") && e.contains("recalibrate"), "{e}");
    assert_eq!(
        again.status("none").avatar.unwrap().body,
        BodySource::Cached
    );
    // "Recalibrate" on a cached body fits the mesh again.
    assert_eq!(again.calibrate().unwrap(), json);
    assert_eq!(
        again.status("none").avatar.unwrap().body,
        BodySource::Calibrated
    );
}

#[test]
fn egocentric_keeps_the_hand_on_the_ogres_belly_better_than_direct() {
    // hand_on_belly: the performer's palm rests on the belly for the middle of
    // the take. On the ogre (a much larger belly) direct copies the arm's
    // rotations, so the palm ends up inside the belly or off it; the
    // egocentric solver retro-projects the palm onto the ogre's surface.
    let mut s = belly_on_ogre_file();
    s.calibrate().unwrap();
    let n = s.frame_count();
    let (mut ego_sum, mut direct_sum, mut frames) = (0.0f32, 0.0f32, 0);
    for f in 0..n {
        s.seek(f).unwrap();
        s.solve(&clock).unwrap();
        let st = s.status("none");
        if st.contacts.is_empty() {
            continue;
        }
        frames += 1;
        if frames == 1 || f == n / 2 {
            eprintln!("frame {f}: {:?}", st.contacts);
        }
        ego_sum += st
            .contacts
            .iter()
            .map(|c| c.distance_m.abs())
            .fold(0.0, f32::max);
        direct_sum += st
            .contacts
            .iter()
            .map(|c| c.direct_distance_m.unwrap().abs())
            .fold(0.0, f32::max);
    }
    assert!(
        frames > n / 4,
        "the performer touches on {frames} of {n} frames"
    );
    let (ego, direct) = (ego_sum / frames as f32, direct_sum / frames as f32);
    eprintln!(
        "mean contact error over {frames} frames: egocentric {ego:.4} m, direct {direct:.4} m"
    );
    assert!(ego < 0.02, "egocentric mean contact error {ego} m");
    assert!(
        ego < 0.5 * direct,
        "egocentric {ego} m vs direct {direct} m"
    );
    let series = s.series("contact");
    assert_eq!(series.len(), n);
    assert!(s.series("solve").iter().all(|t| t.is_finite()));
    assert!(s.series("nonsense").is_empty());
}

/// The evaluation's poses of the default take on the child, prepared as
/// `selftouch eval` prepares them (performer.glb beside the generated takes).
fn eval_poses(offline: bool) -> (Vec<Pose>, crate::Skeleton) {
    use crate::eval::{solved_poses, EvalOptions, PerformerSource, PreparedAvatar, PreparedTake};
    let take =
        crate::io::first_take_of_bytes(&asset("takes/hand_on_belly.bvh"), "hand_on_belly.bvh")
            .unwrap();
    let perf = crate::io::read_avatar_bytes(&asset("avatars/performer.glb"), None, "performer.glb")
        .unwrap();
    let avatar =
        crate::io::read_avatar_bytes(&asset("avatars/child.glb"), None, "child.glb").unwrap();
    let skeleton = avatar.skeleton.clone();
    let pa = PreparedAvatar::new("child", avatar).unwrap();
    let source = PerformerSource::Avatar {
        avatar: &perf,
        generated: None,
    };
    let pt = PreparedTake::new(take, None, source, 1000).unwrap();
    let opts = EvalOptions {
        method: Method::Egocentric,
        offline,
        clearance: false,
    };
    (solved_poses(&pt, &pa, &opts).unwrap(), skeleton)
}

/// Largest difference between two pose sequences (q and −q equal).
fn max_pose_diff(a: &[Pose], b: &[Pose]) -> f32 {
    assert_eq!(a.len(), b.len(), "frame counts");
    let mut worst = 0.0f32;
    for (p, q) in a.iter().zip(b) {
        for (x, y) in p.local_rotations.iter().zip(&q.local_rotations) {
            worst = worst.max((*x - *y).length().min((*x + *y).length()));
        }
        worst = worst.max((p.root_translation - q.root_translation).length());
    }
    worst
}

/// What users run is what is measured: the page shows and exports the
/// frames the evaluation measures (the reference: `eval::solved_poses`),
/// live and offline, also when scrubbing back.
#[test]
fn the_page_shows_and_exports_the_evaluations_frames() {
    for offline in [false, true] {
        let (want, _) = eval_poses(offline);
        let mut s = Session::new();
        s.load_avatar_bytes(&asset("avatars/child.glb"), "child.glb", None)
            .unwrap();
        s.load_take_bytes(&asset("takes/hand_on_belly.bvh"), "hand_on_belly.bvh")
            .unwrap();
        s.set_solve_mode(if offline { "offline" } else { "live" })
            .unwrap();
        s.set_method("egocentric").unwrap();
        let export = s.retargeted_take().unwrap();
        let d = max_pose_diff(&export.frames, &want);
        assert!(
            d < 1e-5,
            "offline {offline}: export differs from eval by {d}"
        );
        // Shown frames: the views' world transforms, scrubbing backwards
        // after playing (the kept frames), against the eval's poses.
        let clock = || 0.0;
        let n = s.frame_count();
        let sk = s.avatar().unwrap().skeleton.clone();
        let mut world = vec![glam::Affine3A::IDENTITY; sk.len()];
        for f in (0..n).chain([n / 2, 3]) {
            s.seek(f).unwrap();
            s.solve(&clock).unwrap();
            sk.world_transforms(&want[f], &mut world);
            let shown = s.view_world(1);
            let worst = shown
                .iter()
                .zip(&world)
                .map(|(a, b)| glam::Vec3::from(a.translation - b.translation).length())
                .fold(0.0, f32::max);
            assert!(
                worst < 1e-5,
                "offline {offline}, frame {f}: shown joints {worst} m off"
            );
        }
    }
}

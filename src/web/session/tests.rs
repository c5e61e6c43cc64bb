use super::*;
use crate::web::demo::{demo_take, preset_avatar, DEFAULT_TAKE};
use crate::HumanBone;

fn clock() -> f64 {
    0.0
}

fn session(avatar: &str) -> Session {
    let mut s = Session::new();
    s.set_avatar(preset_avatar(avatar).unwrap()).unwrap();
    s.set_take(demo_take(DEFAULT_TAKE).unwrap()).unwrap();
    s
}

fn avatar_joint_ws(s: &Session, bone: HumanBone) -> Vec3 {
    let a = s.avatar.as_ref().unwrap();
    s.avatar_world[a.map.joint(bone).unwrap()]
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
        for (j, (a, p)) in s.avatar_world.iter().zip(s.performer_world()).enumerate() {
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
    for m in s.skin_matrices() {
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
fn methods_not_yet_available_are_refused() {
    let mut s = session("ogre");
    let e = s.set_method("egocentric").unwrap_err().to_string();
    assert!(e.contains("not available yet"), "{e}");
    assert!(s
        .set_method("magic")
        .unwrap_err()
        .to_string()
        .contains("known: direct"));
    assert_eq!(s.method(), Method::Direct);
    s.set_method("direct").unwrap();
    let st = s.status("webgl2");
    assert_eq!(st.methods.iter().filter(|m| m.available).count(), 1);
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
        .load_avatar_bytes(b"not a model", "junk.glb")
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
    let back = crate::io::read_takes_bytes(&bvh, None, "x", &BvhOptions::default()).unwrap();
    assert_eq!(back[0].frames.len(), 120);
    let glb = s.export("glb").unwrap();
    let takes = crate::io::read_takes_bytes(&glb, None, "x.glb", &BvhOptions::default()).unwrap();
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

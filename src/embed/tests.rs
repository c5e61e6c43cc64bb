//! The embedding against the native solver on the repository's assets, and
//! its errors.

use super::*;
use crate::calibrate::{calibration_of_body, Subject};

fn asset(path: &str) -> Option<Vec<u8>> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    match std::fs::read(&p) {
        Ok(b) => Some(b),
        Err(_) => {
            eprintln!("skipping: {} not found", p.display());
            None
        }
    }
}

/// The default take's bytes and first take, and the child avatar's bytes
/// (the inputs of the bit-for-bit tests), or `None` when the assets are absent.
fn default_take_and_child() -> Option<(Vec<u8>, Vec<u8>, Take)> {
    let take_bytes = asset("assets/takes/hand_on_belly.bvh")?;
    let glb = asset("assets/avatars/child.glb")?;
    let take = first_take(&take_bytes, "hand_on_belly.bvh").unwrap();
    Some((take_bytes, glb, take))
}

fn no_clock() -> f64 {
    0.0
}

fn calibration_json(setup: &CharacterSetup, subject: Subject) -> String {
    calibration_of_body(
        subject,
        "test",
        &setup.skeleton,
        &setup.map,
        &setup.body,
        crate::skeleton::rest::standing_height(&setup.skeleton, &setup.map),
    )
    .unwrap()
    .to_json()
}

/// The embedding builds what the native builder builds, and with the
/// performer and avatar body models handed over as calibration JSON its
/// output is the native `Retargeter`'s, bit for bit (the JSON round trip is
/// exact and the solve is the same code): checked on the first frames of
/// the default take onto the child, egocentric, both loaded from bytes
/// alone and from documents.
#[test]
fn same_output_as_the_native_solver() {
    let Some((take_bytes, glb, take)) = default_take_and_child() else {
        return;
    };
    let avatar = crate::io::read_avatar_bytes(&glb, None, "child.glb").unwrap();
    let p = build::performer_of_take(&take, &BuildOptions::default())
        .unwrap()
        .setup;
    let a = build::avatar(&avatar, &BuildOptions::default())
        .unwrap()
        .setup;
    // Built inside the embedding from the bytes alone: the same builder.
    let mut bare = SolverCore::new();
    bare.load_performer(&take_bytes, "hand_on_belly.bvh", None)
        .unwrap();
    bare.load_avatar(&glb, "child.glb", None).unwrap();
    let mut core = SolverCore::new();
    let pi = core
        .load_performer(
            &take_bytes,
            "hand_on_belly.bvh",
            Some(&calibration_json(&p, Subject::Performer)),
        )
        .unwrap();
    assert_eq!(pi.body_source, "calibration");
    assert_eq!(pi.joints, take.skeleton.len());
    let ai = core
        .load_avatar(
            &glb,
            "child.glb",
            Some(&calibration_json(&a, Subject::Avatar)),
        )
        .unwrap();
    assert_eq!(ai.joints, avatar.skeleton.len());
    assert_eq!(core.avatar_joint_names(), &avatar.skeleton.names[..]);
    assert_eq!(core.take_info().unwrap().frames, take.frames.len());
    let mut native = Retargeter::new(p, a, SolveOptions::default()).unwrap();
    let mut frame = PerformerFrame::tracked(take.frames[0].clone(), 0.0);
    for i in 0..20 {
        core.solve_take_frame(i, &no_clock).unwrap();
        bare.solve_take_frame(i, &no_clock).unwrap();
        assert_eq!(
            core.avatar_rotations(),
            bare.avatar_rotations(),
            "frame {i}"
        );
        frame.pose.clone_from(&take.frames[i]);
        frame.time_s = i as f64 * take.frame_time_s as f64;
        let out = native.solve(&frame);
        let want: Vec<f32> = out
            .pose
            .local_rotations
            .iter()
            .flat_map(|q| q.to_array())
            .collect();
        assert_eq!(core.avatar_rotations(), &want[..], "frame {i}");
        assert_eq!(core.avatar_root(), out.pose.root_translation.to_array());
        assert_eq!(core.status().iterations, out.status.iterations);
    }
    // The same frame fed as arrays gives the same output as from the take
    // (after a reset, from the same history).
    core.reset();
    core.solve_take_frame(0, &no_clock).unwrap();
    let from_take = core.avatar_rotations().to_vec();
    core.reset();
    let rot: Vec<f32> = take.frames[0]
        .local_rotations
        .iter()
        .flat_map(|q| q.to_array())
        .collect();
    let root = take.frames[0].root_translation.to_array();
    core.solve_frame(&rot, &root, 0.0, &no_clock).unwrap();
    assert_eq!(core.avatar_rotations(), &from_take[..]);
    // Offline: as many frames as the take, readable one by one.
    core.set_options(Options {
        fingers: false,
        ..Options::default()
    });
    assert_eq!(core.solve_take_offline().unwrap(), take.frames.len());
    core.offline_frame(3).unwrap();
    assert!(core.avatar_rotations().iter().all(|x| x.is_finite()));
    assert!(core.offline_frame(take.frames.len()).is_err());
}

/// Every bad input is an `Err` with a message saying what, never a panic.
#[test]
fn bad_inputs_are_errors() {
    let mut core = SolverCore::new();
    let e = core.solve_take_frame(0, &no_clock).unwrap_err();
    assert!(e.to_string().contains("no performer"), "{e}");
    assert!(core
        .load_avatar(b"not a model", "x.glb", None)
        .unwrap_err()
        .to_string()
        .contains("x.glb"));
    assert!(core.load_performer(&[], "empty.bvh", None).is_err());
    let e = core.set_method("fastest").unwrap_err();
    assert!(e.to_string().contains("unknown method"), "{e}");
    assert!(core.offline_frame(0).is_err());
    let Some(take_bytes) = asset("assets/takes/hand_on_belly.bvh") else {
        return;
    };
    core.load_performer(&take_bytes, "t.bvh", None).unwrap();
    let e = core
        .solve_frame(&[0.0; 4], &[0.0; 3], 0.0, &no_clock)
        .unwrap_err();
    assert!(e.to_string().contains("no avatar"), "{e}");
    // A calibration for another skeleton is refused, naming the mismatch.
    let e = core
        .load_performer(&take_bytes, "t.bvh", Some("{}"))
        .unwrap_err();
    assert!(e.to_string().contains("performer calibration"), "{e}");
    let Some(glb) = asset("assets/avatars/child.glb") else {
        return;
    };
    let avatar = crate::io::read_avatar_bytes(&glb, None, "child.glb").unwrap();
    let a = build::avatar(&avatar, &BuildOptions::default())
        .unwrap()
        .setup;
    let cal = calibration_json(&a, Subject::Avatar);
    // The same document with two joints swapped no longer fits the skeleton.
    let mut v: serde_json::Value = serde_json::from_str(&cal).unwrap();
    v["joint_names"].as_array_mut().unwrap().swap(1, 2);
    let e = core
        .load_performer(&take_bytes, "t.bvh", Some(&v.to_string()))
        .unwrap_err();
    assert!(e.to_string().contains("performer calibration"), "{e}");
    core.load_avatar(&glb, "child.glb", Some(&cal)).unwrap();
    let n = core.performer_joint_names().len();
    let e = core
        .solve_frame(&vec![0.0; 4 * n - 1], &[0.0; 3], 0.0, &no_clock)
        .unwrap_err();
    assert!(e.to_string().contains("4 per performer joint"), "{e}");
    let e = core
        .solve_frame(&vec![0.0; 4 * n], &[0.0; 2], 0.0, &no_clock)
        .unwrap_err();
    assert!(e.to_string().contains("expected 3"), "{e}");
    assert!(core
        .solve_frame(&vec![0.0; 4 * n], &[0.0; 3], f64::NAN, &no_clock)
        .is_err());
    let e = core.solve_take_frame(1_000_000, &no_clock).unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");
    // NaN quaternions are repaired, not errors, and say so.
    let mut rot = vec![f32::NAN; 4 * n];
    rot[3] = 1.0;
    core.solve_frame(&rot, &[0.0, 1.0, 0.0], 0.1, &no_clock)
        .unwrap();
    assert!(core.avatar_rotations().iter().all(|x| x.is_finite()));
    assert!(core
        .status()
        .degraded
        .iter()
        .any(|d| d.contains("repaired")));
    // A take of another skeleton is refused.
    let Some(other) = asset("assets/avatars/ogre.glb") else {
        return;
    };
    assert!(core.load_take(&other, "ogre.glb").is_err());
}

/// `avatar_joint_nodes` names the glTF node of each output joint: the
/// node at that index in the file's own JSON carries the joint's name (read
/// here straight from the GLB's JSON chunk, independently of the reader), and
/// the rest rotation the solver starts from is that node's `rotation` (the
/// outputs are in raw node space; VRM files are authored in their bind pose).
#[test]
fn joint_nodes_are_the_files_nodes() {
    let Some(glb) = asset("assets/avatars/child.glb") else {
        return;
    };
    // GLB: 12-byte header, then chunk 0 = (length u32, type u32, JSON).
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + len]).unwrap();
    let nodes = doc["nodes"].as_array().unwrap();
    let mut core = SolverCore::new();
    assert!(core.avatar_joint_nodes().is_empty());
    core.load_avatar(&glb, "child.glb", None).unwrap();
    let names = core.avatar_joint_names().to_vec();
    let idx = core.avatar_joint_nodes().to_vec();
    assert_eq!(idx.len(), names.len());
    let rest = &core.avatar.as_ref().unwrap().setup.skeleton.rest_local;
    for (j, (&n, name)) in idx.iter().zip(&names).enumerate() {
        assert_eq!(nodes[n]["name"].as_str(), Some(name.as_str()), "joint {j}");
        let r = nodes[n].get("rotation").map_or([0.0, 0.0, 0.0, 1.0], |r| {
            let v: Vec<f32> = r
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            [v[0], v[1], v[2], v[3]]
        });
        let q = Quat::from_array(r);
        assert!(
            rest[j].rotation.dot(q).abs() > 1.0 - 1e-5,
            "joint {j} '{name}': rest {:?} vs node {:?}",
            rest[j].rotation,
            q
        );
    }
}

/// A wire frame (the remote view's performer frame) solves to exactly what
/// the same rotations fed as arrays give, once quantised: the wire decoder
/// is the only difference. Avatar poses, hellos, truncated frames and frames
/// with too many joints are errors that leave the output as it was.
#[test]
fn wire_frames_solve_like_arrays() {
    use crate::remote::{Frame, Message};
    let Some((take_bytes, glb, take)) = default_take_and_child() else {
        return;
    };
    let mut core = SolverCore::new();
    core.load_performer(&take_bytes, "t.bvh", None).unwrap();
    core.load_avatar(&glb, "child.glb", None).unwrap();
    let frame = PerformerFrame::tracked(take.frames[5].clone(), 0.5);
    let bytes = Frame {
        seq: 7,
        message: Message::Performer(frame),
    }
    .to_bytes()
    .unwrap();
    // What the viewer receives: the quantised rotations.
    let mut decoded = Pose::rest(&take.skeleton);
    crate::remote::read_pose(&bytes, &mut decoded).unwrap();
    let rot: Vec<f32> = decoded
        .local_rotations
        .iter()
        .flat_map(|q| q.to_array())
        .collect();
    core.solve_frame(&rot, &decoded.root_translation.to_array(), 0.5, &no_clock)
        .unwrap();
    let from_arrays = core.avatar_rotations().to_vec();
    core.reset();
    core.solve_wire_frame(&bytes, &no_clock).unwrap();
    assert_eq!(core.avatar_rotations(), &from_arrays[..]);
    // The array entry point still works at full length afterwards.
    core.solve_frame(&rot, &decoded.root_translation.to_array(), 0.6, &no_clock)
        .unwrap();
    let before = core.avatar_rotations().to_vec();
    let e = core
        .solve_wire_frame(&bytes[..bytes.len() - 1], &no_clock)
        .unwrap_err();
    assert!(e.to_string().contains("remote frame byte"), "{e}");
    let avatar_pose = Frame {
        seq: 8,
        message: Message::Avatar(crate::remote::AvatarFrame {
            pose: decoded.clone(),
            time_s: 0.7,
        }),
    }
    .to_bytes()
    .unwrap();
    let e = core.solve_wire_frame(&avatar_pose, &no_clock).unwrap_err();
    assert!(e.to_string().contains("not a performer frame"), "{e}");
    let mut long = decoded.clone();
    long.local_rotations.push(glam::Quat::IDENTITY);
    let too_many = Frame {
        seq: 9,
        message: Message::Performer(PerformerFrame::tracked(long, 0.8)),
    }
    .to_bytes()
    .unwrap();
    let e = core.solve_wire_frame(&too_many, &no_clock).unwrap_err();
    assert!(e.to_string().contains("the performer has"), "{e}");
    assert_eq!(core.avatar_rotations(), &before[..]);
}

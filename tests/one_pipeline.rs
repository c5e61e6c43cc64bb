//! What users run is what is measured: the CLI's output and the npm
//! package's `SolverCore` give the same frames as the evaluation's solve,
//! for the same take and avatar, live and offline (the page's `Session`:
//! `web::session::tests::the_page_shows_and_exports_the_evaluations_frames`). The reference is the evaluation
//! (`eval::solved_poses`); the others are separate drivers built from the
//! file bytes alone.

use std::path::{Path, PathBuf};
use std::process::Command;

use selftouch::embed::SolverCore;
use selftouch::eval::{solved_poses, EvalOptions, PerformerSource, PreparedAvatar, PreparedTake};
use selftouch::solve::Method;
use selftouch::Pose;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(p: &str) -> Vec<u8> {
    std::fs::read(root().join(p)).unwrap_or_else(|e| panic!("{p}: {e}"))
}

const TAKE: &str = "assets/takes/hand_on_belly.bvh";
const AVATAR: &str = "assets/avatars/child.glb";
const PERFORMER: &str = "assets/avatars/performer.glb";

/// The evaluation's poses, prepared as `selftouch eval` prepares them
/// (performer.glb beside the generated takes).
fn eval_poses(offline: bool) -> (Vec<Pose>, selftouch::Skeleton) {
    let take = selftouch::io::first_take_of_bytes(&read(TAKE), "hand_on_belly.bvh").unwrap();
    let perf = selftouch::io::read_avatar_bytes(&read(PERFORMER), None, "performer.glb").unwrap();
    let avatar = selftouch::io::read_avatar_bytes(&read(AVATAR), None, "child.glb").unwrap();
    let skeleton = avatar.skeleton.clone();
    let pa = PreparedAvatar::new("child", avatar).unwrap();
    let pt = PreparedTake::new(
        take,
        None,
        PerformerSource::Avatar {
            avatar: &perf,
            generated: None,
        },
        1000,
    )
    .unwrap();
    let opts = EvalOptions {
        method: Method::Egocentric,
        offline,
        clearance: false,
    };
    (solved_poses(&pt, &pa, &opts).unwrap(), skeleton)
}

/// Largest difference between two pose sequences: quaternion components
/// (q and −q equal) and root translation, over every frame.
fn max_diff(a: &[Pose], b: &[Pose]) -> f32 {
    assert_eq!(a.len(), b.len(), "frame counts");
    let mut worst = 0.0f32;
    for (p, q) in a.iter().zip(b) {
        for (x, y) in p.local_rotations.iter().zip(&q.local_rotations) {
            let d = (*x - *y).length().min((*x + *y).length());
            worst = worst.max(d);
        }
        worst = worst.max((p.root_translation - q.root_translation).length());
    }
    worst
}

#[test]
fn the_npm_package_gives_the_evaluations_frames() {
    for offline in [false, true] {
        let (want, _) = eval_poses(offline);
        let mut core = SolverCore::new();
        core.load_performer(&read(TAKE), "hand_on_belly.bvh", None)
            .unwrap();
        core.load_avatar(&read(AVATAR), "child.glb", None).unwrap();
        let got: Vec<Pose> = if offline {
            let n = core.solve_take_offline().unwrap();
            (0..n)
                .map(|i| {
                    core.offline_frame(i).unwrap();
                    rotations_pose(core.avatar_rotations(), &core.avatar_root())
                })
                .collect()
        } else {
            (0..want.len())
                .map(|i| {
                    core.solve_take_frame(i, &|| 0.0).unwrap();
                    rotations_pose(core.avatar_rotations(), &core.avatar_root())
                })
                .collect()
        };
        let d = max_diff(&got, &want);
        assert!(
            d < 1e-5,
            "offline {offline}: npm package differs from eval by {d}"
        );
    }
}

fn rotations_pose(r: &[f32], root: &[f32]) -> Pose {
    Pose {
        local_rotations: r
            .chunks_exact(4)
            .map(|q| glam::Quat::from_xyzw(q[0], q[1], q[2], q[3]))
            .collect(),
        root_translation: glam::Vec3::new(root[0], root[1], root[2]),
    }
}

#[test]
fn the_cli_writes_the_evaluations_frames() {
    let exe = env!("CARGO_BIN_EXE_selftouch");
    let dir = std::env::temp_dir().join(format!("selftouch-one-pipeline-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for offline in [false, true] {
        let (want, _) = eval_poses(offline);
        let out = dir.join(format!("out-{offline}.glb"));
        let mut cmd = Command::new(exe);
        cmd.current_dir(root()).args([
            "retarget",
            "--take",
            TAKE,
            "--avatar",
            AVATAR,
            "-o",
            out.to_str().unwrap(),
        ]);
        if offline {
            cmd.arg("--offline");
        }
        let st = cmd.output().unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let glb = selftouch::io::read_avatar_path(Path::new(&out)).unwrap();
        let got = &glb.animations[0].frames;
        // GLB animation samplers hold f32 rotations as written: exact up
        // to the writer's quaternion normalisation.
        let d = max_diff(got, &want);
        assert!(
            d < 1e-4,
            "offline {offline}: CLI output differs from eval by {d}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

//! Foot skate of a real locomotion take on the real shared avatars (issue
//! 16): the egocentric solve's live foot lock must pin the feet the
//! performer plants. Reads `../shared/data` and skips with a printed reason
//! when it is absent. Figures and causes: `docs/skate.md`.
//!
//! Take: `bvhpython_test_freebvh` (a walk, 120 fps, CMU-style rest pose
//! hung below the origin). Avatars: every shared humanoid avatar whose
//! feet descend from their shins; rigs whose feet hang at the armature
//! root (IK-style game rigs) are left out, since a pose of joint rotations
//! and one root translation cannot move such a foot by any method (their
//! skate is the same for every method, `docs/skate.md`).
//!
//! Reference: `direct` (the take's rotations copied, root translation
//! scaled by Eq. 2), run on the same records, whose feet are not locked.
//! Measured: direct 15.8 cm/s mean (5.5–37.7), egocentric 32.4 before the
//! fixes (6.6–70.1) and 4.8 after (1.8–8.9). The bounds — egocentric mean
//! ≤ 10 cm/s and ≤ direct's mean, no avatar above 15 cm/s — fail on the
//! old code and leave room for the solve's own variation between builds.

use std::path::{Path, PathBuf};

use selftouch::eval::{evaluate, EvalOptions, PerformerSource, PreparedAvatar, PreparedTake};
use selftouch::skeleton::HumanBone;
use selftouch::solve::Method;

fn shared() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        println!("skipped: {} is absent", p.display());
        None
    }
}

/// Whether both feet descend from their shins (see the module docs).
fn feet_on_legs(a: &PreparedAvatar) -> bool {
    let (sk, map) = (&a.setup.skeleton, &a.setup.map);
    [
        (HumanBone::LeftLowerLeg, HumanBone::LeftFoot),
        (HumanBone::RightLowerLeg, HumanBone::RightFoot),
    ]
    .iter()
    .all(|&(shin, foot)| match (map.joint(shin), map.joint(foot)) {
        (Some(s), Some(f)) => sk.is_ancestor(s, f),
        _ => false,
    })
}

#[test]
fn a_walk_on_real_avatars_keeps_its_planted_feet() {
    let Some(root) = shared() else { return };
    let take_path = root.join("takes/bvhpython_test_freebvh.bvh");
    if !take_path.is_file() {
        println!("skipped: {} is absent", take_path.display());
        return;
    }
    let take = selftouch::io::read_takes_path(&take_path, &Default::default())
        .expect("the walk reads")
        .swap_remove(0);
    let take = PreparedTake::new(take, None, PerformerSource::Skeleton, 1000).expect("prepared");
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("avatars"))
        .expect("avatars folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("glb" | "gltf" | "vrm")
            )
        })
        .collect();
    files.sort();
    let (mut ego, mut direct) = (Vec::new(), Vec::new());
    for f in &files {
        let stem = f.file_stem().unwrap().to_string_lossy().to_string();
        let Ok(a) = selftouch::io::read_avatar_path(f) else {
            println!("{stem}: not read, left out");
            continue;
        };
        let Ok(a) = PreparedAvatar::new(&stem, a) else {
            println!("{stem}: not prepared, left out");
            continue;
        };
        if !feet_on_legs(&a) {
            println!("{stem}: feet not below the shins, left out");
            continue;
        }
        let skate = |method| {
            let o = EvalOptions {
                method,
                offline: false,
                clearance: false,
            };
            evaluate(&take, &a, &o)
                .expect("evaluates")
                .foot_skate_cm_s
                .expect("the walk plants its feet")
        };
        let (e, d) = (skate(Method::Egocentric), skate(Method::Direct));
        println!("{stem}: egocentric {e:.1} cm/s, direct {d:.1} cm/s");
        assert!(e <= 15.0, "{stem}: egocentric skates {e:.1} cm/s");
        ego.push(e);
        direct.push(d);
    }
    assert!(ego.len() >= 3, "too few avatars measured: {}", ego.len());
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let (e, d) = (mean(&ego), mean(&direct));
    println!("mean: egocentric {e:.2} cm/s, direct {d:.2} cm/s");
    assert!(e <= 10.0 && e <= d, "egocentric {e:.2} cm/s, direct {d:.2}");
}

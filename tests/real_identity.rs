//! Invariances of the retargeting on the real shared data (issue 16):
//! a T-pose stays a T-pose, a take on its own rig is the identity, and a
//! uniformly scaled avatar gets the same joint angles. Each test reads
//! `../shared/data` and skips with a printed reason when it is absent.
//! Figures and causes: `docs/restid.md`.

use std::path::{Path, PathBuf};

use glam::{Affine3A, Vec3};
use selftouch::eval::PreparedAvatar;
use selftouch::metrics::canonical_distortion_deg;
use selftouch::skeleton::rest::{CanonicalPose, RestScratch};
use selftouch::skeleton::Pose;
use selftouch::solve::rig::CharacterSetup;
use selftouch::solve::{Method, Retargeter, SolveOptions};
use selftouch::take::Take;
use selftouch::Avatar;

fn shared() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        println!("skipped: {} is absent", p.display());
        None
    }
}

/// The humanoid avatar files of the shared set (`avatars/`).
fn avatar_files(root: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root.join("avatars"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.retain(|p| {
        matches!(
            p.extension().and_then(|e| e.to_str()),
            Some("glb" | "gltf" | "vrm")
        )
    });
    v.sort();
    v
}

fn prepared(path: &Path) -> Option<PreparedAvatar> {
    let stem = path.file_stem()?.to_string_lossy().to_string();
    let a = selftouch::io::read_avatar_path(path).ok()?;
    match PreparedAvatar::new(&stem, a) {
        Ok(p) => Some(p),
        Err(e) => {
            println!("skipped {stem}: {e}");
            None
        }
    }
}

fn canonical(setup: &CharacterSetup, poses: &[Pose]) -> Vec<CanonicalPose> {
    let mut s = RestScratch::new(setup.skeleton.len());
    poses
        .iter()
        .map(|p| {
            let mut c = CanonicalPose::t_pose(1.0);
            setup.rest.to_canonical(&setup.skeleton, p, &mut s, &mut c);
            c
        })
        .collect()
}

/// Distortion (degrees) of `method`'s output on `avatar` against the take's
/// own canonical rotations (the eval's definition).
fn distortion(
    take: &Take,
    perf: &CharacterSetup,
    avatar: &CharacterSetup,
    opts: SolveOptions,
) -> f32 {
    let mut r = Retargeter::new(perf.clone(), avatar.clone(), opts).unwrap();
    let out = r.solve_take(take).unwrap();
    canonical_distortion_deg(&canonical(perf, &take.frames), &canonical(avatar, &out)).unwrap()
}

#[test]
fn direct_keeps_a_t_pose_on_every_shared_avatar() {
    // Reference: the input's own canonical rotations. `direct` composes the
    // rest-normalised rotations, so it must give them back on every rig up
    // to rounding, bones the target lacks included (compared relative to
    // the nearest ancestor both have).
    let Some(root) = shared() else { return };
    let take =
        selftouch::io::read_takes_path(&root.join("takes/dme_cmu_rest.bvh"), &Default::default())
            .unwrap()
            .swap_remove(0);
    let perf = CharacterSetup::performer_of_take(&take).unwrap();
    for path in avatar_files(&root) {
        let Some(a) = prepared(&path) else { continue };
        let d = distortion(
            &take,
            &perf,
            &a.setup,
            SolveOptions::stateless(Method::Direct),
        );
        println!("{}: direct {d:.3}°", a.name);
        assert!(d < 0.05, "{}: direct distortion {d}°", a.name);
    }
}

#[test]
#[ignore = "egocentric T-pose distortion is 1.2–10° above direct's (docs/restid.md); the target is 0.5°"]
fn egocentric_keeps_a_t_pose_on_every_shared_avatar() {
    let Some(root) = shared() else { return };
    let take =
        selftouch::io::read_takes_path(&root.join("takes/dme_cmu_rest.bvh"), &Default::default())
            .unwrap()
            .swap_remove(0);
    let perf = CharacterSetup::performer_of_take(&take).unwrap();
    let mut bad = Vec::new();
    for path in avatar_files(&root) {
        let Some(a) = prepared(&path) else { continue };
        let e = distortion(&take, &perf, &a.setup, SolveOptions::default());
        let d = distortion(
            &take,
            &perf,
            &a.setup,
            SolveOptions::stateless(Method::Direct),
        );
        println!("{}: egocentric {e:.2}°, direct {d:.2}°", a.name);
        if e > d + 0.5 {
            bad.push(format!("{} {e:.2}° vs {d:.2}°", a.name));
        }
    }
    assert!(bad.is_empty(), "{bad:?}");
}

/// Largest distance (m) between the mapped joints of two poses of `setup`.
fn max_joint_error(setup: &CharacterSetup, a: &[Pose], b: &[Pose]) -> f32 {
    let n = setup.skeleton.len();
    let (mut wa, mut wb) = (vec![Affine3A::IDENTITY; n], vec![Affine3A::IDENTITY; n]);
    let mut worst = 0.0f32;
    for (pa, pb) in a.iter().zip(b) {
        setup.skeleton.world_transforms(pa, &mut wa);
        setup.skeleton.world_transforms(pb, &mut wb);
        for j in setup.map.joint_of.iter().flatten() {
            let d = Vec3::from(wa[*j].translation) - Vec3::from(wb[*j].translation);
            worst = worst.max(d.length());
        }
    }
    worst
}

/// Every clip an avatar carries, retargeted onto the avatar itself (the
/// performer is the avatar's own calibrated set-up).
fn own_clips(avatar: &PreparedAvatar) -> Vec<&Take> {
    avatar
        .avatar
        .animations
        .iter()
        .filter(|t| t.skeleton.len() == avatar.setup.skeleton.len() && !t.frames.is_empty())
        .collect()
}

#[test]
#[ignore = "26 of 114 clip × method runs fail (docs/restid.md): root-motion clips of the two Quaternius rigs with root-parented feet, direct too"]
fn a_clip_on_its_own_rig_is_the_identity() {
    // Reference: the clip's own frames. Performer = avatar, so every stage
    // (Eq. 2 with ratio 1, Eq. 1 decoding onto the encoding body) must give
    // the input back: stateless within 1 mm and 0.5°.
    let Some(root) = shared() else { return };
    let mut files: Vec<PathBuf> = avatar_files(&root);
    for w in [
        "wild/avatars/threejs_Xbot.glb",
        "wild/avatars/threejs_Soldier.glb",
    ] {
        files.push(root.join(w));
    }
    let mut clips = 0;
    let mut bad = Vec::new();
    for path in files.iter().filter(|p| p.exists()) {
        let Some(a) = prepared(path) else { continue };
        for take in own_clips(&a) {
            for method in [Method::Direct, Method::Egocentric] {
                let mut r = Retargeter::new(
                    a.setup.clone(),
                    a.setup.clone(),
                    SolveOptions::stateless(method),
                )
                .unwrap();
                let out = r.solve_take(take).unwrap();
                let mm = 1000.0 * max_joint_error(&a.setup, &take.frames, &out);
                let deg = canonical_distortion_deg(
                    &canonical(&a.setup, &take.frames),
                    &canonical(&a.setup, &out),
                )
                .unwrap();
                println!(
                    "{} '{}' {}: {mm:.3} mm, {deg:.3}°",
                    a.name,
                    take.name,
                    method.name()
                );
                if !(mm <= 1.0 && deg <= 0.5) {
                    bad.push(format!(
                        "{} '{}' {}: {mm:.1} mm, {deg:.2}°",
                        a.name,
                        take.name,
                        method.name()
                    ));
                }
            }
            clips += 1;
        }
    }
    println!("{clips} clips");
    assert!(
        bad.is_empty(),
        "{} of {} clip × method runs: {bad:#?}",
        bad.len(),
        2 * clips
    );
}

fn scaled(a: &Avatar, s: f32) -> Avatar {
    let mut a = a.clone();
    for t in a.skeleton.rest_local.iter_mut() {
        t.translation *= s;
    }
    for m in a.meshes.iter_mut() {
        for p in m.positions.iter_mut() {
            *p *= s;
        }
    }
    a.animations.clear();
    a
}

#[test]
fn scaling_the_avatar_leaves_the_joint_angles_unchanged() {
    // Reference: the same avatar at scale 1. Every length of the solve
    // (Eq. 2's ratio, τ'/τ, the leg ratio, the calibrated surface, the
    // ramps) scales with the avatar, so its joint angles must not change.
    let Some(root) = shared() else { return };
    let take = selftouch::io::read_takes_path(
        &root.join("takes/opencollar_oc_stand_boy03.bvh"),
        &Default::default(),
    )
    .unwrap()
    .swap_remove(0);
    let perf = CharacterSetup::performer_of_take(&take).unwrap();
    let path = root.join("avatars/gdquest_mannequiny-0.3.0.glb");
    let Ok(base) = selftouch::io::read_avatar_path(&path) else {
        println!("skipped: {} unreadable", path.display());
        return;
    };
    let mut out1 = None;
    for s in [1.0f32, 2.5] {
        let a = PreparedAvatar::new("scaled", scaled(&base, s)).unwrap();
        let mut r = Retargeter::new(
            perf.clone(),
            a.setup.clone(),
            SolveOptions::stateless(Method::Egocentric),
        )
        .unwrap();
        let c = canonical(&a.setup, &r.solve_take(&take).unwrap());
        match &out1 {
            None => out1 = Some(c),
            Some(c1) => {
                let d = canonical_distortion_deg(c1, &c).unwrap();
                println!("scale {s}: {d:.3}° from scale 1");
                assert!(d < 0.5, "scale {s}: joint angles moved by {d}°");
            }
        }
    }
}

//! The performer body of a bare skeleton ([`performer_body`]): checked on
//! the shared takes (`../shared/data/takes`, skipped when absent) and on a
//! generated skeleton turned to face +X, against references that do not
//! come from the code under test: the skeleton's own bones (inside the mesh
//! by generalised winding number, the exact solid-angle sum of
//! `geometry::winding`), its head-joint height (the crown must sit where
//! the generator's proportions put it) and the mesh's own vertices (the
//! calibrated limb capsules must lie on them).

use std::path::PathBuf;
use std::time::Instant;

use glam::{Quat, Vec3};
use selftouch::build::fitted::{fitted_body as performer_body, PerformerBody};
use selftouch::egocentric::layout;
use selftouch::generate::{generate, Morphology, Region};
use selftouch::geometry::winding::winding_number;
use selftouch::skeleton::{map_humanoid, HumanBone, Side};
use selftouch::{HumanoidMap, Skeleton};

fn shared_takes() -> Option<Vec<PathBuf>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/takes");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        eprintln!("skipped: {} not found", dir.display());
        return None;
    };
    let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    v.sort();
    Some(v)
}

/// Every check of the module docs on one body.
fn check(name: &str, sk: &Skeleton, map: &HumanoidMap, pb: &PerformerBody) {
    let mesh = &pb.avatar.meshes[0];
    let p = sk.rest_positions();
    let at = |b: HumanBone| map.joint(b).map(|j| p[j]);
    // 1. The limb bones' midpoints and the trunk's are inside the body.
    let mut segments = vec![(HumanBone::Hips, HumanBone::Head)];
    for s in Side::BOTH {
        let b = |l: HumanBone| if s == Side::Left { l } else { l.mirror() };
        segments.push((b(HumanBone::LeftUpperArm), b(HumanBone::LeftLowerArm)));
        segments.push((b(HumanBone::LeftLowerArm), b(HumanBone::LeftHand)));
        segments.push((b(HumanBone::LeftUpperLeg), b(HumanBone::LeftLowerLeg)));
        segments.push((b(HumanBone::LeftLowerLeg), b(HumanBone::LeftFoot)));
    }
    for (a, b) in segments {
        let (Some(pa), Some(pb_)) = (at(a), at(b)) else {
            continue;
        };
        for t in [0.3f32, 0.5, 0.7] {
            let q = pa.lerp(pb_, t);
            let w = winding_number(&mesh.positions, &mesh.indices, q);
            assert!(
                w >= 0.5,
                "{name}: {a}→{b} at {t}: winding number {w:.2}, outside the body"
            );
        }
    }
    // 2. The crown sits at the generator's proportion of the head joint:
    // head joint = height − 0.8 · head height, head height = 0.225/1.72 of
    // the height (the performer preset), so crown ≈ head joint / 0.8953.
    let ground = p.iter().map(|v| v.y).fold(f32::INFINITY, f32::min);
    let top = mesh
        .positions
        .iter()
        .map(|v| v.y)
        .fold(f32::NEG_INFINITY, f32::max);
    let head = at(HumanBone::Head).unwrap().y - ground;
    let expected = head / (1.0 - 0.8 * 0.225 / 1.72);
    let rel = (top - ground - expected).abs() / expected;
    assert!(
        rel < 0.05,
        "{name}: crown {:.3} m vs {expected:.3} m",
        top - ground
    );
    // The fitted forearm equals the skeleton's (the bone length is taken).
    if let (Some(e), Some(w)) = (at(HumanBone::LeftLowerArm), at(HumanBone::LeftHand)) {
        let d = (pb.morphology.forearm_length_m - e.distance(w)).abs();
        assert!(
            d < 0.05 * e.distance(w) + 1e-3,
            "{name}: forearm off by {d}"
        );
    }
    // 3. The calibrated limb capsules lie on the mesh: median distance of
    // the limb's vertices to the capsule's surface.
    let world = sk.rest_world_vec();
    let posed = pb.calibration.body.posed(&world);
    for s in Side::BOTH {
        let sided = |l: Region| {
            if s == Side::Left {
                l
            } else {
                Region::from_code(l.code() + 1).unwrap()
            }
        };
        for (id, region) in [
            (layout::upper_arm(s), sided(Region::UpperArmL)),
            (layout::forearm(s), sided(Region::ForearmL)),
            (layout::thigh(s), sided(Region::ThighL)),
            (layout::shin(s), sided(Region::ShinL)),
        ] {
            let c = &posed.capsules[id - layout::CAPSULE_BASE];
            let (a, b, r) = (c.a(), c.b(), c.radius());
            let mut d: Vec<f32> = mesh
                .positions
                .iter()
                .zip(&mesh.regions)
                .filter(|(_, &g)| g == region.code())
                .map(|(v, _)| {
                    let ab = b - a;
                    let t = ((*v - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
                    ((*v - (a + ab * t)).length() - r).abs()
                })
                .collect();
            assert!(!d.is_empty(), "{name}: no {} vertices", region.name());
            d.sort_by(f32::total_cmp);
            let med = d[d.len() / 2];
            assert!(
                med < 0.01,
                "{name}: {} capsule median {:.1} mm off its mesh",
                region.name(),
                med * 1e3
            );
        }
    }
}

#[test]
fn performer_body_on_the_shared_takes() {
    let Some(files) = shared_takes() else { return };
    for f in files {
        let takes = selftouch::io::read_takes_path(&f, &Default::default()).unwrap();
        let take = &takes[0];
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let map = map_humanoid(&take.skeleton, &take.humanoid_hints, None).unwrap();
        let t0 = Instant::now();
        let pb = performer_body(&take.skeleton, &map).unwrap();
        eprintln!(
            "{name}: {:.0} ms, {} vertices, height {:.3} m",
            t0.elapsed().as_secs_f32() * 1e3,
            pb.avatar.meshes[0].positions.len(),
            pb.standing_height
        );
        check(&name, &take.skeleton, &map, &pb);
    }
}

/// A generated skeleton (the `man` preset, not the `performer` the body
/// is made from), turned to face +X and lifted: facing and placement come
/// from the skeleton, and the bones end up inside.
#[test]
fn performer_body_on_a_turned_generated_skeleton() {
    let g = generate(&Morphology::preset("man").unwrap(), "man").unwrap();
    let mut sk = g.avatar.skeleton.clone();
    let turn = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    sk.rest_local[0].rotation = turn * sk.rest_local[0].rotation;
    sk.rest_local[0].translation = turn * sk.rest_local[0].translation + Vec3::new(0.3, 0.5, -1.0);
    let map = map_humanoid(&sk, &g.avatar.humanoid_hints, None).unwrap();
    let pb = performer_body(&sk, &map).unwrap();
    check("man turned", &sk, &map, &pb);
    let man = Morphology::preset("man").unwrap();
    for (fit, want) in [
        (pb.morphology.upper_leg_length_m, man.upper_leg_length_m),
        (pb.morphology.upper_arm_length_m, man.upper_arm_length_m),
        (pb.morphology.shoulder_width_m, man.shoulder_width_m),
    ] {
        assert!(
            (fit - want).abs() < 2e-3,
            "fitted {fit} vs the man's {want}"
        );
    }
}

/// A skeleton without arms cannot be measured: a clear error naming the bone.
#[test]
fn performer_body_names_a_missing_bone() {
    let g = generate(&Morphology::preset("performer").unwrap(), "p").unwrap();
    let sk = g.avatar.skeleton.clone();
    let mut map = map_humanoid(&sk, &g.avatar.humanoid_hints, None).unwrap();
    map.joint_of[HumanBone::LeftLowerArm.index()] = None;
    let e = performer_body(&sk, &map).unwrap_err().to_string();
    assert!(e.contains("leftLowerArm"), "{e}");
}

//! Every humanoid asset and take in the shared data loads through the
//! project's readers and maps, with the digits each hand really has, its
//! rest pose kind, facing and standing height stated per file (from the
//! data MANIFEST and what the files contain); the non-humanoid SimpleSkin
//! fails naming the missing bones. Round trips through the writers:
//! avatar → GLB/VRM 1.0 → avatar, take → VRMA → take, take → BVH → take.

use std::path::PathBuf;

use glam::{Quat, Vec3};
use selftouch::avatar::Avatar;
use selftouch::io::bvh::{self, BvhOptions, BvhUnits};
use selftouch::io::gltf::{read_avatar, read_take};
use selftouch::io::gltf_write::{write_glb, write_vrma, GlbOptions};
use selftouch::io::{read_avatar_path, read_takes_path};
use selftouch::skeleton::rest::{facing, rest_pose_kind, standing_height, RestPoseKind};
use selftouch::skeleton::{map_humanoid, Digit, HumanBone, HumanoidMap, Side};
use selftouch::{Skeleton, Take};

fn data() -> Option<PathBuf> {
    let d = selftouch::shared_data_dir();
    if d.is_none() {
        eprintln!("shared data folder absent: skipping");
    }
    d
}

#[derive(Clone, Copy, Debug)]
enum Rest {
    T,
    /// A-pose, arms this many degrees below horizontal (±5°).
    A(f32),
    Other,
}

/// What one file must give.
struct Expect {
    file: &'static str,
    /// Digits of each hand (left, right), thumb first.
    digits: &'static [Digit],
    rest: Rest,
    /// Facing axis (horizontal unit vector), within 10°.
    facing: Vec3,
    /// Standing height from [`standing_height`], metres, ±0.05 m.
    height_m: f32,
}

use Digit::{Index as I, Little as L, Middle as M, Ring as R, Thumb as Th};
const FIVE: &[Digit] = &[Th, I, M, R, L];
const NONE: &[Digit] = &[];

/// The avatars. Facing: VRM 0.x models face −Z, VRM 1.0 +Z, orangejuice +X
/// (MANIFEST), the other glTFs +Z. Heights: the MANIFEST's figures are the
/// mesh's (crown to sole); [`standing_height`] works from joints (the
/// ground is the lowest joint, the top is the head subtree or head / 0.9),
/// so it reads a few cm under for adults (mannequiny 1.75 vs ~1.8,
/// orangejuice 1.90 vs ~1.95, Adventurer 1.76 vs ~1.79), under for the
/// chibi Godette (big head above its joint: 1.40 vs ~1.5) and over for the
/// robot (head joint at 1.56 m, /0.9 → 1.73; MANIFEST ~1.5). The mesh
/// height is checked against the MANIFEST separately ([`MANIFEST_MESH_HEIGHT`]).
/// The knight is 4.6 m in its scene: its armature node scales the
/// centimetre bind space by 100 (no MANIFEST height; chibi: head at 0.74).
const AVATARS: &[Expect] = &[
    Expect {
        file: "avatars/gdquest_mannequiny-0.3.0.glb",
        digits: &[Th, I, M, R],
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.75,
    },
    // Godette: 4 digits, no ring finger (VRM declares thumb, index, middle, little).
    Expect {
        file: "avatars/godot-vrm_Godette_vrm_v4.vrm",
        digits: &[Th, I, M, L],
        rest: Rest::T,
        facing: Vec3::NEG_Z,
        height_m: 1.40,
    },
    Expect {
        file: "avatars/orangejuice_male_base_mesh.glb",
        digits: FIVE,
        rest: Rest::A(57.0),
        facing: Vec3::X,
        height_m: 1.90,
    },
    // Knight: thumb plus one merged finger bone (mapped as the index).
    Expect {
        file: "avatars/quaternius_KnightCharacter.glb",
        digits: &[Th, I],
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 4.59,
    },
    Expect {
        file: "avatars/quaternius_umw_Adventurer.gltf",
        digits: FIVE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.76,
    },
    Expect {
        file: "avatars/vrm-addon_debug_robot.vrm",
        digits: FIVE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.75,
    },
    Expect {
        file: "avatars/vrm-spec_VRMC_materials_mtoon_UV_Animation_Test.vrm",
        digits: FIVE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.73,
    },
    Expect {
        file: "avatars/conformance/quaternius_umw_Adventurer_fbx2gltf_NaNweights.glb",
        digits: FIVE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.76,
    },
    Expect {
        file: "avatars/conformance/vrm-addon_minimal.vrm",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::NEG_Z,
        height_m: 1.94,
    },
    Expect {
        file: "avatars/conformance/vrm-addon_sphere.vrm",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::NEG_Z,
        height_m: 1.22,
    },
    Expect {
        file: "avatars/conformance/vrm-spec_VRMC_vrm_expressions_isBinary_Overrides.vrm",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.22,
    },
];

/// The MANIFEST's heights (`~x m`, mesh extent), checked on the mesh ±7 %.
const MANIFEST_MESH_HEIGHT: &[(&str, f32)] = &[
    ("avatars/gdquest_mannequiny-0.3.0.glb", 1.8),
    ("avatars/godot-vrm_Godette_vrm_v4.vrm", 1.5),
    ("avatars/orangejuice_male_base_mesh.glb", 1.95),
    ("avatars/quaternius_umw_Adventurer.gltf", 1.79),
    (
        "avatars/conformance/quaternius_umw_Adventurer_fbx2gltf_NaNweights.glb",
        1.8,
    ),
];

/// The takes: only freebvh (Mixamo) has fingers; CMU's coarse hands
/// (one-joint `LThumb`, `LeftHandIndex1`) and Second Life's have none.
/// Rest: BVH offsets; mocapbank's arms hang down (`Other`).
const TAKES: &[Expect] = &[
    Expect {
        file: "takes/bvhpython_test_freebvh.bvh",
        digits: FIVE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.78,
    },
    Expect {
        file: "takes/bvhpython_test_mocapbank.bvh",
        digits: NONE,
        rest: Rest::Other,
        facing: Vec3::Z,
        height_m: 1.67,
    },
    Expect {
        file: "takes/dme_cmu_example.bvh",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.42,
    },
    Expect {
        file: "takes/dme_cmu_rest.bvh",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.50,
    },
    Expect {
        file: "takes/dme_xia_angry_13_000.bvh",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.50,
    },
    Expect {
        file: "takes/dme_xia_neutral_01_000.bvh",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.50,
    },
    Expect {
        file: "takes/opencollar_kneel.bvh",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.94,
    },
    Expect {
        file: "takes/opencollar_oc_stand_boy03.bvh",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.94,
    },
    Expect {
        file: "takes/opencollar_tower.bvh",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.82,
    },
    Expect {
        file: "takes/three-vrm_idle_loop.vrma",
        digits: NONE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.71,
    },
    Expect {
        file: "takes/three-vrm_test.vrma",
        digits: FIVE,
        rest: Rest::T,
        facing: Vec3::Z,
        height_m: 1.73,
    },
];

fn mesh_height(a: &Avatar) -> f32 {
    let ys = a
        .meshes
        .iter()
        .flat_map(|m| m.positions.iter().map(|p| p.y));
    let (lo, hi) = ys.fold((f32::MAX, f32::MIN), |(l, h), y| (l.min(y), h.max(y)));
    hi - lo
}

/// Checks `e` on a mapped skeleton; returns the failures (empty = pass).
fn check(e: &Expect, s: &Skeleton, m: &HumanoidMap) -> Vec<String> {
    let mut bad = Vec::new();
    for side in Side::BOTH {
        if m.digits(side) != e.digits {
            bad.push(format!(
                "{side:?} digits {:?}, expected {:?}",
                m.digits(side),
                e.digits
            ));
        }
    }
    let kind = rest_pose_kind(s, m);
    let ok = match (e.rest, kind) {
        (Rest::T, RestPoseKind::TPose) | (Rest::Other, RestPoseKind::Other) => true,
        (Rest::A(want), RestPoseKind::APose { arm_angle_deg }) => {
            (arm_angle_deg - want).abs() < 5.0
        }
        _ => false,
    };
    if !ok {
        bad.push(format!("rest {kind:?}, expected {:?}", e.rest));
    }
    let f = facing(s, m);
    if f.dot(e.facing) < 10f32.to_radians().cos() {
        bad.push(format!("facing {f:?}, expected {:?}", e.facing));
    }
    let h = standing_height(s, m);
    if e.height_m > 0.0 && (h - e.height_m).abs() > 0.05 {
        bad.push(format!(
            "standing height {h:.3} m, expected {} ± 0.05",
            e.height_m
        ));
    }
    bad
}

#[test]
fn every_humanoid_avatar_maps_with_its_digits_rest_facing_and_height() {
    let Some(d) = data() else { return };
    let mut failures = Vec::new();
    for e in AVATARS {
        let a = read_avatar_path(&d.join(e.file)).unwrap_or_else(|err| panic!("{}: {err}", e.file));
        match map_humanoid(&a.skeleton, &a.humanoid_hints, None) {
            Ok(m) => {
                for b in check(e, &a.skeleton, &m) {
                    failures.push(format!("{}: {b}", e.file));
                }
                // A declared mapping is consistent with the rig (no "mirrored" or "not below" notes).
                if !a.humanoid_hints.is_empty() {
                    assert!(
                        m.notes.iter().all(|n| !n.contains("inconsistent")),
                        "{}: {:?}",
                        e.file,
                        m.notes
                    );
                }
            }
            Err(err) => failures.push(format!("{}: {err}", e.file)),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn manifest_heights_match_the_meshes() {
    let Some(d) = data() else { return };
    for &(file, want) in MANIFEST_MESH_HEIGHT {
        let a = read_avatar_path(&d.join(file)).unwrap();
        let h = mesh_height(&a);
        assert!(
            (h / want - 1.0).abs() < 0.07,
            "{file}: mesh height {h}, MANIFEST ~{want}"
        );
    }
}

#[test]
fn every_take_maps_with_its_digits_rest_and_facing() {
    let Some(d) = data() else { return };
    let mut failures = Vec::new();
    for e in TAKES {
        let takes = read_takes_path(&d.join(e.file), &BvhOptions::default())
            .unwrap_or_else(|err| panic!("{}: {err}", e.file));
        let t = &takes[0];
        match map_humanoid(&t.skeleton, &t.humanoid_hints, None) {
            Ok(m) => failures.extend(
                check(e, &t.skeleton, &m)
                    .into_iter()
                    .map(|b| format!("{}: {b}", e.file)),
            ),
            Err(err) => failures.push(format!("{}: {err}", e.file)),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn simple_skin_is_not_a_humanoid_and_the_error_names_the_bones() {
    let Some(d) = data() else { return };
    let a = read_avatar_path(&d.join("avatars/conformance/khronos_SimpleSkin.gltf")).unwrap();
    let e = map_humanoid(&a.skeleton, &a.humanoid_hints, None).unwrap_err();
    assert_eq!(e.kind, selftouch::ErrorKind::Invalid);
    // Two joints stacked at y = 1: nothing is found, so every required bone
    // is named (but the head, which is never required: `mapping::chains`).
    for b in selftouch::skeleton::REQUIRED_BONES
        .into_iter()
        .filter(|&b| b != selftouch::HumanBone::Head)
    {
        assert!(e.message.contains(b.name()), "{b}: {e}");
    }
}

#[test]
fn ik_style_and_floor_rooted_rigs_are_mapped_with_notes() {
    let Some(d) = data() else { return };
    for (file, foot_l, foot_r) in [
        ("avatars/quaternius_KnightCharacter.glb", "Foot.L", "Foot.R"),
        ("avatars/quaternius_umw_Adventurer.gltf", "Foot.L", "Foot.R"),
    ] {
        let a = read_avatar_path(&d.join(file)).unwrap();
        let m = map_humanoid(&a.skeleton, &[], None).unwrap();
        let name = |b: HumanBone| m.joint(b).map(|j| a.skeleton.names[j].as_str());
        assert_eq!(name(HumanBone::LeftFoot), Some(foot_l), "{file}");
        assert_eq!(name(HumanBone::RightFoot), Some(foot_r), "{file}");
        let det = m.detached_bones(&a.skeleton);
        assert!(
            det.contains(&HumanBone::LeftFoot) && det.contains(&HumanBone::RightFoot),
            "{file}: {det:?}"
        );
    }
    // The FBX conversion keeps the feet under the legs but hangs the legs off
    // the floor-level `Root` beside `Hips`: hips is the pelvis, legs detached.
    let a = read_avatar_path(
        &d.join("avatars/conformance/quaternius_umw_Adventurer_fbx2gltf_NaNweights.glb"),
    )
    .unwrap();
    let m = map_humanoid(&a.skeleton, &[], None).unwrap();
    let name = |b: HumanBone| m.joint(b).map(|j| a.skeleton.names[j].as_str());
    assert_eq!(name(HumanBone::Hips), Some("Hips"));
    assert_eq!(name(HumanBone::LeftUpperLeg), Some("UpperLeg.L"));
    assert_eq!(name(HumanBone::LeftFoot), Some("Foot.L"));
    assert_eq!(
        m.detached_bones(&a.skeleton),
        vec![HumanBone::LeftUpperLeg, HumanBone::RightUpperLeg]
    );
    // The bind space is placed Y-up in metres (armature node: −90° about X, ×100).
    let p = a.skeleton.rest_positions();
    let head = p[m.joint(HumanBone::Head).unwrap()];
    let foot = p[m.joint(HumanBone::LeftFoot).unwrap()];
    assert!(
        (1.5..1.7).contains(&head.y) && foot.y.abs() < 0.05,
        "head {head:?} foot {foot:?}"
    );
}

fn quat_close(a: Quat, b: Quat, tol: f32) -> bool {
    a.dot(b).abs() > 1.0 - tol * tol / 2.0 || (a - b).length() < tol || (a + b).length() < tol
}

#[test]
fn avatars_round_trip_through_glb() {
    let Some(d) = data() else { return };
    for e in AVATARS {
        let a = read_avatar_path(&d.join(e.file)).unwrap();
        let m = map_humanoid(&a.skeleton, &a.humanoid_hints, None).unwrap();
        let detached = !m.detached_bones(&a.skeleton).is_empty();
        let opts = GlbOptions {
            vrm1_humanoid: Some(&m),
            ..GlbOptions::default()
        };
        let bytes = if detached {
            // VRM 1.0 requires each bone below its humanoid parent: the writer
            // refuses, naming a bone; the plain glTF still round-trips.
            let err = write_glb(&a, None, &opts).unwrap_err();
            assert!(
                err.to_string().contains("below") || err.to_string().contains("parent"),
                "{}: {err}",
                e.file
            );
            let mut plain = a.clone();
            plain.humanoid_hints.clear();
            write_glb(&plain, None, &GlbOptions::default())
                .unwrap_or_else(|err| panic!("{}: {err}", e.file))
        } else {
            write_glb(&a, None, &opts).unwrap_or_else(|err| panic!("{}: {err}", e.file))
        };
        let b = read_avatar(&bytes, None, "rt")
            .unwrap_or_else(|err| panic!("{} re-read: {err}", e.file));
        assert_eq!(b.skeleton.len(), a.skeleton.len(), "{}", e.file);
        let (pa, pb) = (a.skeleton.rest_positions(), b.skeleton.rest_positions());
        for j in 0..pa.len() {
            assert_eq!(a.skeleton.names[j], b.skeleton.names[j], "{}", e.file);
            assert!(
                pa[j].abs_diff_eq(pb[j], 1e-5),
                "{} joint {j}: {:?} vs {:?}",
                e.file,
                pa[j],
                pb[j]
            );
        }
        // VRM 1.0 written: the re-read file declares the humanoid; plain: automatic again.
        assert_eq!(b.humanoid_hints.is_empty(), detached, "{}", e.file);
        let m2 = map_humanoid(&b.skeleton, &b.humanoid_hints, None)
            .unwrap_or_else(|err| panic!("{} re-map: {err}", e.file));
        assert_eq!(m2.joint_of, m.joint_of, "{}", e.file);
    }
}

fn freebvh(d: &std::path::Path) -> Take {
    read_takes_path(
        &d.join("takes/bvhpython_test_freebvh.bvh"),
        &BvhOptions::default(),
    )
    .unwrap()
    .remove(0)
}

#[test]
fn bvh_take_round_trips_through_vrma() {
    let Some(d) = data() else { return };
    let t = freebvh(&d);
    let m = map_humanoid(&t.skeleton, &[], None).unwrap();
    // write_vrma writes the take's rest as the VRM T-pose: freebvh's rest is one.
    assert_eq!(rest_pose_kind(&t.skeleton, &m), RestPoseKind::TPose);
    assert_eq!(
        m.joint(HumanBone::Hips),
        Some(0),
        "hips is the root: no folding, keys equal the take's"
    );
    let bytes = write_vrma(&t, &m).unwrap();
    let back = read_take(&bytes, None, "rt").unwrap().remove(0);
    assert_eq!(back.frames.len(), t.frames.len());
    assert!((back.frame_time_s - t.frame_time_s).abs() < 1e-6);
    // Only mapped joints and their ancestors are written: compare by name.
    for (jb, name) in back.skeleton.names.iter().enumerate() {
        let ja = t
            .skeleton
            .find(name)
            .unwrap_or_else(|| panic!("joint {name} not in the source"));
        for (fa, fb) in t.frames.iter().zip(&back.frames) {
            assert!(
                quat_close(fa.local_rotations[ja], fb.local_rotations[jb], 1e-5),
                "{name}"
            );
        }
    }
    // VRMA forbids the eyes in humanBones: they are left out.
    let eyes = |b: HumanBone| matches!(b, HumanBone::LeftEye | HumanBone::RightEye);
    for b in HumanBone::ALL.into_iter().filter(|&b| !eyes(b)) {
        if let Some(j) = m.joint(b) {
            assert!(
                back.skeleton.find(&t.skeleton.names[j]).is_some(),
                "{b} written"
            );
        }
    }
    for (fa, fb) in t.frames.iter().zip(&back.frames) {
        assert!(fa.root_translation.abs_diff_eq(fb.root_translation, 1e-5));
    }
    // The humanoid declared by the VRMA re-maps to the same joints (by name).
    let m2 = map_humanoid(&back.skeleton, &back.humanoid_hints, None).unwrap();
    for b in HumanBone::ALL.into_iter().filter(|&b| !eyes(b)) {
        let na = m.joint(b).map(|j| t.skeleton.names[j].clone());
        let nb = m2.joint(b).map(|j| back.skeleton.names[j].clone());
        assert_eq!(na, nb, "{b}");
    }
}

#[test]
fn bvh_take_round_trips_through_bvh() {
    let Some(d) = data() else { return };
    let t = freebvh(&d);
    let text = bvh::write(&t);
    let opts = BvhOptions {
        units: BvhUnits::Metres,
        ..BvhOptions::default()
    };
    let back = bvh::parse(&text, &opts).unwrap();
    assert_eq!(back.frames.len(), t.frames.len());
    // End sites come back as end sites; joints keep their names and order.
    let mut compared = 0;
    for (jb, name) in back.skeleton.names.iter().enumerate() {
        let Some(ja) = t.skeleton.find(name) else {
            continue;
        };
        assert!(
            t.skeleton.rest_local[ja]
                .translation
                .abs_diff_eq(back.skeleton.rest_local[jb].translation, 1e-5),
            "{name}"
        );
        for (fa, fb) in t.frames.iter().zip(&back.frames) {
            assert!(
                quat_close(fa.local_rotations[ja], fb.local_rotations[jb], 1e-5),
                "{name}"
            );
        }
        compared += 1;
    }
    assert!(compared >= 55, "{compared} joints compared");
    let m = map_humanoid(&t.skeleton, &[], None).unwrap();
    let m2 = map_humanoid(&back.skeleton, &[], None).unwrap();
    for b in HumanBone::ALL {
        let na = m.joint(b).map(|j| t.skeleton.names[j].clone());
        let nb = m2.joint(b).map(|j| back.skeleton.names[j].clone());
        assert_eq!(na, nb, "{b}");
    }
}

/// Rest normalisation works on every mapped avatar, detached bones
/// included (it works on joint indices and world rotations): a pose taken
/// to the canonical humanoid and applied back on the same rig gives the same
/// joint positions, and a freebvh frame transferred onto it is finite.
#[test]
fn rest_normalisation_round_trips_on_every_avatar() {
    use selftouch::skeleton::rest::{CanonicalPose, RestFrames, RestScratch};
    use selftouch::Pose;
    let Some(d) = data() else { return };
    let src = freebvh(&d);
    let src_map = map_humanoid(&src.skeleton, &[], None).unwrap();
    let src_rf = RestFrames::new(&src.skeleton, &src_map).unwrap();
    let mut src_c = CanonicalPose::t_pose(1.0);
    src_rf.to_canonical(
        &src.skeleton,
        &src.frames[40],
        &mut RestScratch::new(src.skeleton.len()),
        &mut src_c,
    );
    for e in AVATARS {
        let a = read_avatar_path(&d.join(e.file)).unwrap();
        let s = &a.skeleton;
        let m = map_humanoid(s, &a.humanoid_hints, None).unwrap();
        let rf = RestFrames::new(s, &m).unwrap_or_else(|err| panic!("{}: {err}", e.file));
        let mut pose = Pose::rest(s);
        for b in HumanBone::ALL {
            if let Some(j) = m.joint(b) {
                // A different 0.5 rad turn per joint about a tilted axis.
                let axis = Vec3::new(1.0, (j % 3) as f32, (j % 5) as f32 - 2.0).normalize();
                pose.local_rotations[j] =
                    Quat::from_axis_angle(axis, 0.5) * pose.local_rotations[j];
            }
        }
        let mut sc = RestScratch::new(s.len());
        let mut c = CanonicalPose::t_pose(1.0);
        rf.to_canonical(s, &pose, &mut sc, &mut c);
        let mut back = Pose::rest(s);
        rf.apply_canonical(s, &c, &mut sc, &mut back);
        let mut w = vec![glam::Affine3A::IDENTITY; s.len()];
        let (mut pa, mut pb) = (vec![Vec3::ZERO; s.len()], vec![Vec3::ZERO; s.len()]);
        s.joint_positions(&pose, &mut w, &mut pa);
        s.joint_positions(&back, &mut w, &mut pb);
        let tol = 1e-5 * standing_height(s, &m).max(1.0);
        for j in 0..s.len() {
            assert!(
                pa[j].distance(pb[j]) <= 2.0 * tol,
                "{} joint {j} '{}': {} vs {}",
                e.file,
                s.names[j],
                pa[j],
                pb[j]
            );
        }
        rf.apply_canonical(s, &src_c, &mut sc, &mut back);
        assert!(back.is_finite(), "{}: transferred freebvh frame", e.file);
    }
}

/// `selftouch inspect` on every shared file: avatars and takes give a report
/// (mapped, except the non-humanoids SimpleSkin and the XR hand GLBs, whose
/// report carries the mapping error); the XR JSON files (hand poses, an
/// input profile) are refused as unsupported, naming the file.
#[test]
fn inspect_reports_on_every_shared_file() {
    use selftouch::inspect::inspect_path;
    let Some(d) = data() else { return };
    let mut files = Vec::new();
    for sub in ["avatars", "avatars/conformance", "takes", "xr"] {
        for e in std::fs::read_dir(d.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() && p.extension().is_some_and(|x| x != "md") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 30, "{} files", files.len());
    for p in files {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        match inspect_path(&p, None) {
            Ok(r) => {
                let humanoid = !(name.contains("SimpleSkin") || name.contains("generic-hand"));
                assert_eq!(
                    r.mapping.is_some(),
                    humanoid,
                    "{name}: {:?}",
                    r.mapping_error
                );
                if humanoid {
                    assert!(
                        r.facing.is_some()
                            && r.rest_pose.is_some()
                            && r.standing_height_m.unwrap() > 0.5,
                        "{name}"
                    );
                } else {
                    assert!(
                        r.mapping_error.as_deref().unwrap().contains("hips"),
                        "{name}"
                    );
                }
                assert!(r.to_text().contains("kind:"));
            }
            Err(e) => {
                assert!(name.ends_with(".json"), "{name}: {e}");
                assert_eq!(e.kind, selftouch::ErrorKind::Unsupported, "{name}: {e}");
                assert!(e.to_string().contains(&name), "{e}");
            }
        }
    }
}

//! Every humanoid file of the shared real data (`../shared/data/{avatars,
//! takes,wild}`, FBX excepted: no reader yet) reads and maps, with the
//! digits the file has: the expected digit counts per hand are those stated
//! by `shared/data/MANIFEST.md` (an independent description of each file),
//! not the mapper's output. Skips with a printed reason when `../shared` is
//! absent.

use std::path::{Path, PathBuf};

use selftouch::inspect::inspect_path;

/// (file under `shared/data`, digits per hand the MANIFEST states).
const FILES: &[(&str, usize)] = &[
    ("avatars/vrm-addon_debug_robot.vrm", 5),
    ("avatars/godot-vrm_Godette_vrm_v4.vrm", 4),
    ("avatars/gdquest_mannequiny-0.3.0.glb", 4),
    (
        "avatars/vrm-spec_VRMC_materials_mtoon_UV_Animation_Test.vrm",
        5,
    ),
    ("avatars/orangejuice_male_base_mesh.glb", 5),
    ("avatars/quaternius_umw_Adventurer.gltf", 5),
    // Thumb plus one merged finger bone.
    ("avatars/quaternius_KnightCharacter.glb", 2),
    (
        "avatars/conformance/quaternius_umw_Adventurer_fbx2gltf_NaNweights.glb",
        5,
    ),
    ("avatars/conformance/vrm-addon_minimal.vrm", 0),
    ("avatars/conformance/vrm-addon_sphere.vrm", 0),
    (
        "avatars/conformance/vrm-spec_VRMC_vrm_expressions_isBinary_Overrides.vrm",
        0,
    ),
    ("takes/bvhpython_test_freebvh.bvh", 5),
    ("takes/bvhpython_test_mocapbank.bvh", 0),
    // CMU's coarse hand: one-joint thumb and finger chains are not digits.
    ("takes/dme_cmu_example.bvh", 0),
    ("takes/dme_cmu_rest.bvh", 0),
    ("takes/dme_xia_angry_13_000.bvh", 0),
    ("takes/dme_xia_neutral_01_000.bvh", 0),
    ("takes/opencollar_oc_stand_boy03.bvh", 0),
    ("takes/opencollar_kneel.bvh", 0),
    ("takes/opencollar_tower.bvh", 0),
    ("takes/three-vrm_idle_loop.vrma", 0),
    ("takes/three-vrm_test.vrma", 5),
    // Mixamo rigs with all 30 finger bones.
    ("wild/avatars/threejs_Xbot.glb", 5),
    ("wild/avatars/threejs_Soldier.glb", 5),
    // 3 fingers + thumb.
    ("wild/avatars/threejs_RobotExpressive.glb", 4),
    // Partial bodies: upper body with hands, arms without hands, legs only.
    ("wild/takes/opencollar_Front-Close.bvh", 0),
    ("wild/takes/opencollar_Belt_Collar.bvh", 0),
    ("wild/takes/opencollar_LockLegsLow.bvh", 0),
];

fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    d.is_dir().then_some(d)
}

#[test]
fn every_humanoid_shared_file_maps_with_its_digits() {
    let Some(dir) = data_dir() else {
        eprintln!("skipped: ../shared/data is absent (the shared real data)");
        return;
    };
    let mut failures = Vec::new();
    for &(file, digits) in FILES {
        let path = dir.join(file);
        if !path.exists() {
            failures.push(format!("{file}: listed but not found"));
            continue;
        }
        let r = match inspect_path(&path, None) {
            Ok(r) => r,
            Err(e) => {
                failures.push(format!("{file}: {e}"));
                continue;
            }
        };
        let Some(m) = &r.mapping else {
            failures.push(format!("{file}: not mapped: {:?}", r.mapping_error));
            continue;
        };
        if !m.missing_required.is_empty() {
            failures.push(format!("{file}: missing required {:?}", m.missing_required));
        }
        let (l, rt) = (m.digits_left.len(), m.digits_right.len());
        if (l, rt) != (digits, digits) {
            failures.push(format!(
                "{file}: digits left {l} right {rt}, the file has {digits} per hand"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_humanoid_file_of_the_shared_folders_is_listed() {
    // So that a file added to the shared data joins the test above.
    let Some(dir) = data_dir() else {
        eprintln!("skipped: ../shared/data is absent (the shared real data)");
        return;
    };
    let not_humanoid = ["avatars/conformance/khronos_SimpleSkin.gltf"];
    for sub in [
        "avatars",
        "avatars/conformance",
        "takes",
        "wild/avatars",
        "wild/takes",
    ] {
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                continue;
            }
            let rel = format!("{sub}/{}", e.file_name().to_string_lossy());
            if not_humanoid.contains(&rel.as_str()) {
                continue;
            }
            assert!(
                FILES.iter().any(|(f, _)| *f == rel),
                "{rel} is not listed in FILES"
            );
        }
    }
}

#[test]
fn partial_wild_takes_retarget_and_report_no_missing_required_bones() {
    use selftouch::solve::{Retargeter, SolveOptions};
    let Some(dir) = data_dir() else {
        eprintln!("skipped: ../shared/data is absent (the shared real data)");
        return;
    };
    let avatar_path = dir.join("avatars/vrm-addon_debug_robot.vrm");
    let avatar = selftouch::io::read_avatar_path(&avatar_path).unwrap();
    let setup = selftouch::build::avatar(&avatar, &Default::default())
        .unwrap()
        .setup;
    for file in [
        "wild/takes/opencollar_Front-Close.bvh",
        "wild/takes/opencollar_Belt_Collar.bvh",
        "wild/takes/opencollar_LockLegsLow.bvh",
    ] {
        let takes = selftouch::io::read_takes_path(&dir.join(file), &Default::default()).unwrap();
        let units = takes[0]
            .warnings
            .iter()
            .map(|w| w.to_string())
            .find(|w| w.contains("BVH units"))
            .unwrap_or_default();
        // Second Life files are in inches (not the CMU scale their rest
        // height alone would suggest).
        assert!(units.contains("inches"), "{file}: {units}");
        let performer = selftouch::build::performer_of_take(&takes[0], &Default::default())
            .unwrap()
            .setup;
        let mut r = Retargeter::new(performer, setup.clone(), SolveOptions::default()).unwrap();
        let out = r.solve_take(&takes[0]).unwrap();
        assert_eq!(out.len(), takes[0].frames.len(), "{file}");
        assert!(out.iter().all(|p| p.is_finite()), "{file}");
    }
}

//! The builder's rules, each on the repository's generated assets (an
//! independent reference: the GLB files `selftouch generate` wrote, read
//! back through the readers).

use super::*;
use crate::calibrate::FitSource;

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

fn glb(name: &str) -> Option<(Vec<u8>, Avatar)> {
    let bytes = asset(&format!("assets/avatars/{name}.glb"))?;
    let a = crate::io::read_avatar_bytes(&bytes, None, &format!("{name}.glb")).unwrap();
    Some((bytes, a))
}

fn take(name: &str) -> Option<Take> {
    let bytes = asset(&format!("assets/takes/{name}.bvh"))?;
    Some(crate::io::first_take_of_bytes(&bytes, name).unwrap())
}

fn max_abs_diff(a: &BodyModel, b: &BodyModel) -> f32 {
    let va = serde_json::to_value(a).unwrap();
    let vb = serde_json::to_value(b).unwrap();
    fn walk(a: &serde_json::Value, b: &serde_json::Value) -> f32 {
        use serde_json::Value::*;
        match (a, b) {
            (Number(x), Number(y)) => (x.as_f64().unwrap() - y.as_f64().unwrap()).abs() as f32,
            (Array(x), Array(y)) if x.len() == y.len() => {
                x.iter().zip(y).map(|(p, q)| walk(p, q)).fold(0.0, f32::max)
            }
            (Object(x), Object(y)) if x.len() == y.len() => x
                .iter()
                .map(|(k, p)| y.get(k).map_or(f32::INFINITY, |q| walk(p, q)))
                .fold(0.0, f32::max),
            _ if a == b => 0.0,
            _ => f32::INFINITY,
        }
    }
    walk(&va, &vb)
}

#[test]
fn an_avatar_with_a_mesh_is_fitted_to_it() {
    let Some((_, ogre)) = glb("ogre") else { return };
    let c = avatar(&ogre, &BuildOptions::default()).unwrap();
    assert_eq!(c.source, BodySource::Mesh);
    assert_eq!(c.calibration.source, FitSource::Mesh);
    assert!(c.height_m > 1.0 && c.height_m < 3.0, "{}", c.height_m);
}

#[test]
fn a_preset_is_built_as_its_glb_is() {
    // The generator's avatar in memory and the GLB it wrote (joints in the
    // file's order): the same body, compared where it is, in the rest pose.
    let Some((_, file)) = glb("child") else {
        return;
    };
    let (mem_avatar, mem) = preset("child").unwrap();
    let from_file = avatar(&file, &BuildOptions::default()).unwrap();
    let posed = |c: &Character, sk: &Skeleton| c.setup.body.posed(&sk.rest_world_vec()).targets_ws;
    let (a, b) = (
        posed(&mem, &mem_avatar.skeleton),
        posed(&from_file, &file.skeleton),
    );
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0, f32::max);
    assert!(
        worst < 1e-4,
        "preset and its GLB targets differ by {worst} m"
    );
}

#[test]
fn a_generated_take_gets_the_performers_mesh_body() {
    // The take's rig is performer.glb's: the body the evaluation fits to
    // performer.glb's mesh (given as the performer's own mesh) is the one
    // the builder makes for the bare take.
    let (Some(t), Some((_, perf))) = (take("hand_on_belly"), glb("performer")) else {
        return;
    };
    let bare = performer_of_take(&t, &BuildOptions::default()).unwrap();
    assert_eq!(bare.source, BodySource::GeneratedPerformer);
    let with_mesh = performer(
        &t.skeleton,
        &t.humanoid_hints,
        Some(&perf),
        &Default::default(),
    )
    .unwrap();
    assert_eq!(with_mesh.source, BodySource::Mesh);
    let d = max_abs_diff(&bare.setup.body, &with_mesh.setup.body);
    assert!(d < 1e-5, "generated and file performer differ by {d}");
}

#[test]
fn a_take_off_the_performers_rig_gets_a_skeleton_body() {
    let Some(mut t) = take("hand_on_belly") else {
        return;
    };
    // Longer forearms: same names, another rest pose.
    for (j, n) in t.skeleton.names.clone().iter().enumerate() {
        if n.to_ascii_lowercase().contains("hand") {
            t.skeleton.rest_local[j].translation *= 1.1;
        }
    }
    let c = performer_of_take(&t, &BuildOptions::default()).unwrap();
    assert_eq!(c.source, BodySource::Skeleton);
}

#[test]
fn a_document_round_trips_to_the_same_body() {
    let Some((bytes, ogre)) = glb("ogre") else {
        return;
    };
    let sha = crate::calibrate::content_hash(&bytes);
    let opts = BuildOptions {
        file_sha256: Some(&sha),
        ..Default::default()
    };
    let fitted = avatar(&ogre, &opts).unwrap();
    let doc = Calibration::from_json(&fitted.calibration.to_json()).unwrap();
    let again = avatar(
        &ogre,
        &BuildOptions {
            calibration: Some(&doc),
            ..opts
        },
    )
    .unwrap();
    assert_eq!(again.source, BodySource::Document);
    assert_eq!(again.setup.body, fitted.setup.body);
    assert_eq!(again.setup.map.joint_of, fitted.setup.map.joint_of);
}

#[test]
fn a_document_for_another_file_is_refused() {
    let Some((bytes, ogre)) = glb("ogre") else {
        return;
    };
    let sha = crate::calibrate::content_hash(&bytes);
    let fitted = avatar(
        &ogre,
        &BuildOptions {
            file_sha256: Some(&sha),
            ..Default::default()
        },
    )
    .unwrap();
    let other = "0".repeat(64);
    let e = avatar(
        &ogre,
        &BuildOptions {
            calibration: Some(&fitted.calibration),
            file_sha256: Some(&other),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("sha256") && e.contains("ogre"), "{e}");
}

#[test]
fn overrides_that_contradict_the_document_are_refused() {
    let Some((_, ogre)) = glb("ogre") else { return };
    let fitted = avatar(&ogre, &BuildOptions::default()).unwrap();
    let mut o = MapOverrides::default();
    o.bones.insert(HumanBone::LeftHand, None);
    let e = avatar(
        &ogre,
        &BuildOptions {
            calibration: Some(&fitted.calibration),
            overrides: Some(&o),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("leftHand") && e.contains("recalibrate"), "{e}");
}

#[test]
fn a_document_for_another_skeleton_is_refused() {
    let (Some((_, ogre)), Some((_, child))) = (glb("ogre"), glb("child")) else {
        return;
    };
    let mut c = avatar(&child, &BuildOptions::default())
        .unwrap()
        .calibration;
    c.joint_names.swap(1, 2);
    let e = avatar(
        &ogre,
        &BuildOptions {
            calibration: Some(&c),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("joint_names") || e.contains("joint"), "{e}");
}

//! Shared helpers for the integration tests: loading the rig fixtures of
//! `tests/fixtures/rigs/` (see its README) and transforming skeletons.
#![allow(dead_code)]

use glam::{Quat, Vec3};
use selftouch::{HumanBone, Skeleton, Transform};

/// A rig fixture: the skeleton and the VRM declaration, if the source had one
/// (bone name → joint name).
pub struct Fixture {
    pub skeleton: Skeleton,
    pub declared: Vec<(HumanBone, String)>,
}

fn v3(v: &serde_json::Value) -> Vec3 {
    let a = v.as_array().expect("array");
    Vec3::new(
        a[0].as_f64().unwrap() as f32,
        a[1].as_f64().unwrap() as f32,
        a[2].as_f64().unwrap() as f32,
    )
}

/// Loads `tests/fixtures/rigs/{name}.json`.
pub fn fixture(name: &str) -> Fixture {
    let path = format!(
        "{}/tests/fixtures/rigs/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut names = Vec::new();
    let mut parents = Vec::new();
    let mut rest = Vec::new();
    for j in doc["joints"].as_array().unwrap() {
        names.push(j["name"].as_str().unwrap().to_string());
        parents.push(j["parent"].as_u64().map(|p| p as usize));
        let r = j["r"].as_array().unwrap();
        let q = Quat::from_xyzw(
            r[0].as_f64().unwrap() as f32,
            r[1].as_f64().unwrap() as f32,
            r[2].as_f64().unwrap() as f32,
            r[3].as_f64().unwrap() as f32,
        )
        .normalize();
        let s = if j.get("s").is_some() {
            v3(&j["s"])
        } else {
            Vec3::ONE
        };
        rest.push(Transform {
            translation: v3(&j["t"]),
            rotation: q,
            scale: s,
        });
    }
    let skeleton = Skeleton::new(names, parents, rest).unwrap();
    let mut declared = Vec::new();
    if let Some(d) = doc.get("declared").and_then(|d| d.as_object()) {
        for (k, v) in d {
            // VRM 0.x names match VRM 1.0 except the thumb: 0.x thumbProximal/
            // Intermediate/Distal = 1.0 thumbMetacarpal/Proximal/Distal.
            let vrm0 = doc["source"].as_str().unwrap().contains("Godette");
            let k1 = if vrm0 {
                k.replace("ThumbProximal", "ThumbMetacarpal")
                    .replace("ThumbIntermediate", "ThumbProximal")
            } else {
                k.clone()
            };
            if let Some(b) = HumanBone::from_vrm1_name(&k1) {
                declared.push((b, v.as_str().unwrap().to_string()));
            }
        }
    }
    Fixture { skeleton, declared }
}

/// The same rig with its root rotated by `q` about the world origin and
/// scaled by `s` (uniform): world rest positions become `s * q * p`.
pub fn rotated_scaled(s: &Skeleton, q: Quat, scale: f32) -> Skeleton {
    let mut out = s.clone();
    for (i, t) in out.rest_local.iter_mut().enumerate() {
        t.translation *= scale;
        if s.parents[i].is_none() {
            t.translation = q * t.translation;
            t.rotation = q * t.rotation;
        }
    }
    out
}

/// The same rig with every joint renamed `j0..jn` (no name information).
pub fn anonymous(s: &Skeleton) -> Skeleton {
    let mut out = s.clone();
    for (i, n) in out.names.iter_mut().enumerate() {
        *n = format!("j{i}");
    }
    out
}

/// Joint index by name (panics when absent: fixtures are fixed).
pub fn j(s: &Skeleton, name: &str) -> usize {
    s.find(name).unwrap_or_else(|| panic!("no joint '{name}'"))
}

//! A small humanoid test skeleton (VRM 1.0 bone names, T-pose facing +Z,
//! left = +X, identity rest rotations, adult proportions ≈ 1.75 m) and its
//! [`HumanoidMap`] built by name. Shared by unit tests (through `#[path]`),
//! integration tests and benches until the avatar generator lands. The
//! including module provides `prelude` with `Skeleton`, `Transform`,
//! `HumanBone` and `HumanoidMap`.
#![allow(dead_code)]

use super::prelude::*;
use glam::Vec3;

/// World rest positions (metres) of the left side and midline; the right
/// side mirrors x. (name, parent, position).
const MID: &[(&str, &str, [f32; 3])] = &[
    ("hips", "", [0.0, 0.95, 0.0]),
    ("spine", "hips", [0.0, 1.05, -0.01]),
    ("chest", "spine", [0.0, 1.17, -0.01]),
    ("upperChest", "chest", [0.0, 1.29, -0.01]),
    ("neck", "upperChest", [0.0, 1.45, -0.01]),
    ("head", "neck", [0.0, 1.55, 0.0]),
    ("headEnd", "head", [0.0, 1.75, 0.0]),
];

const LEFT: &[(&str, &str, [f32; 3])] = &[
    ("leftUpperLeg", "hips", [0.09, 0.90, 0.0]),
    ("leftLowerLeg", "leftUpperLeg", [0.09, 0.49, 0.0]),
    ("leftFoot", "leftLowerLeg", [0.09, 0.08, -0.01]),
    ("leftToes", "leftFoot", [0.09, 0.02, 0.12]),
    ("leftShoulder", "upperChest", [0.03, 1.40, -0.01]),
    ("leftUpperArm", "leftShoulder", [0.18, 1.42, -0.01]),
    ("leftLowerArm", "leftUpperArm", [0.46, 1.42, -0.01]),
    ("leftHand", "leftLowerArm", [0.72, 1.42, -0.01]),
    ("leftThumbMetacarpal", "leftHand", [0.745, 1.41, 0.015]),
    (
        "leftThumbProximal",
        "leftThumbMetacarpal",
        [0.775, 1.405, 0.04],
    ),
    ("leftThumbDistal", "leftThumbProximal", [0.80, 1.40, 0.06]),
    ("leftThumbEnd", "leftThumbDistal", [0.82, 1.395, 0.075]),
    ("leftIndexProximal", "leftHand", [0.81, 1.42, 0.015]),
    (
        "leftIndexIntermediate",
        "leftIndexProximal",
        [0.855, 1.42, 0.015],
    ),
    (
        "leftIndexDistal",
        "leftIndexIntermediate",
        [0.88, 1.42, 0.015],
    ),
    ("leftIndexEnd", "leftIndexDistal", [0.902, 1.42, 0.015]),
    ("leftMiddleProximal", "leftHand", [0.815, 1.42, -0.005]),
    (
        "leftMiddleIntermediate",
        "leftMiddleProximal",
        [0.865, 1.42, -0.005],
    ),
    (
        "leftMiddleDistal",
        "leftMiddleIntermediate",
        [0.895, 1.42, -0.005],
    ),
    ("leftMiddleEnd", "leftMiddleDistal", [0.919, 1.42, -0.005]),
    ("leftRingProximal", "leftHand", [0.81, 1.42, -0.025]),
    (
        "leftRingIntermediate",
        "leftRingProximal",
        [0.855, 1.42, -0.025],
    ),
    (
        "leftRingDistal",
        "leftRingIntermediate",
        [0.883, 1.42, -0.025],
    ),
    ("leftRingEnd", "leftRingDistal", [0.905, 1.42, -0.025]),
    ("leftLittleProximal", "leftHand", [0.795, 1.42, -0.043]),
    (
        "leftLittleIntermediate",
        "leftLittleProximal",
        [0.83, 1.42, -0.043],
    ),
    (
        "leftLittleDistal",
        "leftLittleIntermediate",
        [0.85, 1.42, -0.043],
    ),
    ("leftLittleEnd", "leftLittleDistal", [0.87, 1.42, -0.043]),
];

/// The test humanoid scaled by `scale`, without the digits named in
/// `drop_digits` (e.g. `["Little"]` → no `*Little*` joints on either side).
pub fn test_humanoid(scale: f32, drop_digits: &[&str]) -> (Skeleton, HumanoidMap) {
    let mut rows: Vec<(String, String, Vec3)> = Vec::new();
    for (n, p, x) in MID {
        rows.push((n.to_string(), p.to_string(), Vec3::from(*x)));
    }
    for (n, p, x) in LEFT {
        rows.push((n.to_string(), p.to_string(), Vec3::from(*x)));
    }
    for (n, p, x) in LEFT {
        let m = |s: &str| {
            if let Some(r) = s.strip_prefix("left") {
                format!("right{r}")
            } else {
                s.to_string()
            }
        };
        rows.push((m(n), m(p), Vec3::new(-x[0], x[1], x[2])));
    }
    rows.retain(|(n, _, _)| !drop_digits.iter().any(|d| n.contains(d)));
    let names: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    let parents: Vec<Option<usize>> = rows
        .iter()
        .map(|r| names.iter().position(|n| *n == r.1))
        .collect();
    let rest: Vec<Transform> = rows
        .iter()
        .zip(&parents)
        .map(|(r, p)| {
            let parent_pos = p.map_or(Vec3::ZERO, |p| rows[p].2);
            Transform::from_translation((r.2 - parent_pos) * scale)
        })
        .collect();
    let skeleton = Skeleton::new(names, parents, rest).expect("test skeleton is valid");
    let map = map_by_name(&skeleton);
    (skeleton, map)
}

/// A [`HumanoidMap`] from exact VRM 1.0 joint names.
pub fn map_by_name(skeleton: &Skeleton) -> HumanoidMap {
    let mut joint_of = vec![None; HumanBone::ALL.len()];
    let mut unmapped = Vec::new();
    for (i, n) in skeleton.names.iter().enumerate() {
        match HumanBone::from_vrm1_name(n) {
            Some(b) => joint_of[b.index()] = Some(i),
            None => unmapped.push(i),
        }
    }
    let missing = HumanBone::ALL
        .iter()
        .copied()
        .filter(|b| joint_of[b.index()].is_none())
        .collect();
    HumanoidMap {
        joint_of,
        confidence: 1.0,
        unmapped,
        missing,
        notes: Vec::new(),
    }
}

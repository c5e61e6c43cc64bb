//! Automatic humanoid mapping on rigs derived from real files
//! (`tests/fixtures/rigs/`), overrides, and invariance to facing, scale and names.

mod common;
use common::{anonymous, fixture, j, rotated_scaled};
use glam::Quat;
use selftouch::skeleton::{map_humanoid, Digit, HumanBone as B, HumanoidMap, MapOverrides, Side};
use selftouch::Skeleton;

fn name_of(s: &Skeleton, m: &HumanoidMap, b: B) -> Option<String> {
    m.joint(b).map(|j| s.names[j].clone())
}

fn dump(s: &Skeleton, m: &HumanoidMap) -> String {
    let mut out = String::new();
    for b in B::ALL {
        out.push_str(&format!("{b}={:?} ", name_of(s, m, b)));
    }
    out.push_str(&format!("\nnotes: {:?} confidence {}", m.notes, m.confidence));
    out
}

/// Expects `pairs` of (bone, joint name).
fn expect(s: &Skeleton, m: &HumanoidMap, pairs: &[(B, &str)]) {
    for &(b, n) in pairs {
        assert_eq!(name_of(s, m, b).as_deref(), Some(n), "{b}\n{}", dump(s, m));
    }
}

#[test]
fn dump_all() {
    for f in ["mixamo_freebvh", "cmu_rest", "sl_stand_boy03", "rigify_orangejuice", "mannequiny", "godette_vrm0", "quaternius_knight", "vrm1_debug_robot", "quaternius_adventurer"] {
        let fx = fixture(f);
        match map_humanoid(&fx.skeleton, &[], None) {
            Ok(m) => println!("{f}: {}\n", dump(&fx.skeleton, &m)),
            Err(e) => println!("{f}: ERR {e}\n"),
        }
    }
}

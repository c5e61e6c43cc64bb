//! Properties of every generated preset: skeleton, heights, skin weights,
//! regions, closed shells, proportions, ground truth, determinism.

use glam::Vec3;

use super::shell::{check_closed_manifold, signed_volume};
use super::*;
use crate::avatar::MeshBinding;
use crate::skeleton::{Digit, Side, HUMAN_BONE_COUNT};

fn body(name: &str) -> GeneratedBody {
    generate(&Morphology::preset(name).unwrap(), name).unwrap()
}

fn all() -> Vec<GeneratedBody> {
    PRESETS.iter().map(|n| body(n)).collect()
}

fn weights(b: &GeneratedBody) -> (&[[u16; 4]], &[[f32; 4]]) {
    match &b.mesh().binding {
        MeshBinding::Skinned { joints, weights } => (joints, weights),
        other => panic!("expected a skinned mesh, got {other:?}"),
    }
}

#[test]
fn every_preset_has_the_full_named_humanoid() {
    for b in all() {
        let a = &b.avatar;
        assert_eq!(a.format, SourceFormat::Generated);
        assert_eq!(a.skeleton.len(), HUMAN_BONE_COUNT);
        assert_eq!(a.humanoid_hints.len(), HUMAN_BONE_COUNT);
        for (bone, j) in &a.humanoid_hints {
            assert_eq!(a.skeleton.names[*j], bone.name());
        }
        for bone in HumanBone::ALL {
            assert_eq!(
                a.skeleton.find(bone.name()),
                Some(bone.index()),
                "{} lacks {bone}",
                a.name
            );
        }
        assert_eq!(a.node_of_joint.len(), HUMAN_BONE_COUNT);
    }
}

#[test]
fn heights_and_feet_on_the_floor() {
    for b in all() {
        let m = &b.morphology;
        let p = &b.mesh().positions;
        let top = p.iter().map(|v| v.y).fold(f32::MIN, f32::max);
        let bottom = p.iter().map(|v| v.y).fold(f32::MAX, f32::min);
        // The head shell's top pole is placed at the crown, height_m.
        assert!(
            (top - m.height_m).abs() < 0.01,
            "{}: top {top} vs {}",
            b.avatar.name,
            m.height_m
        );
        // Foot cross-sections are ellipses whose bottom touches y = 0.
        assert!(
            bottom.abs() < 1e-3,
            "{}: lowest vertex at {bottom}",
            b.avatar.name
        );
    }
    let h: Vec<f32> = all().iter().map(|b| b.morphology.height_m).collect();
    assert_eq!(h, vec![1.88, 1.65, 1.15, 1.95, 1.72]);
}

#[test]
fn skin_weights_are_normalised_and_valid() {
    for b in all() {
        let (joints, w) = weights(&b);
        let n = b.mesh().positions.len();
        assert_eq!(joints.len(), n);
        assert_eq!(w.len(), n);
        for (j, w) in joints.iter().zip(w) {
            assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0), "{w:?}");
            let sum: f32 = w.iter().sum();
            assert!(
                (sum - 1.0).abs() <= 1e-6,
                "{}: weights {w:?} sum {sum}",
                b.avatar.name
            );
            for k in 0..4 {
                assert!((j[k] as usize) < HUMAN_BONE_COUNT);
                if w[k] > 0.0 {
                    let bone = HumanBone::ALL[j[k] as usize];
                    assert!(!matches!(
                        bone,
                        HumanBone::LeftEye | HumanBone::RightEye | HumanBone::Jaw
                    ));
                }
            }
        }
        // Blending really happens: some vertices have two or more influences.
        let blended = w.iter().filter(|w| w[1] > 0.05).count();
        assert!(
            blended > n / 10,
            "{}: only {blended} blended vertices",
            b.avatar.name
        );
    }
}

#[test]
fn every_vertex_has_a_region_and_every_region_is_used() {
    for b in all() {
        let m = b.mesh();
        assert_eq!(m.regions.len(), m.positions.len());
        assert!(m.regions.iter().all(|r| Region::from_code(*r).is_some()));
        for r in Region::ALL {
            assert!(
                m.regions.contains(&r.code()),
                "{}: no vertex labelled {r}",
                b.avatar.name
            );
        }
    }
}

#[test]
fn shells_are_closed_outward_and_partition_the_mesh() {
    for b in all() {
        let m = b.mesh();
        let mut next_v = 0;
        let mut next_t = 0;
        for s in &b.shells {
            assert_eq!(s.vertices.start, next_v);
            assert_eq!(s.triangles.start, next_t);
            next_v = s.vertices.end;
            next_t = s.triangles.end;
            let idx = &m.indices[3 * s.triangles.start..3 * s.triangles.end];
            assert!(
                idx.iter().all(|i| s.vertices.contains(&(*i as usize))),
                "{} shares vertices",
                s.name
            );
            check_closed_manifold(idx)
                .unwrap_or_else(|e| panic!("{} {}: {e}", b.avatar.name, s.name));
            let v = signed_volume(&m.positions, idx);
            assert!(v > 0.0, "{} {}: signed volume {v}", b.avatar.name, s.name);
        }
        assert_eq!(next_v, m.positions.len());
        assert_eq!(next_t * 3, m.indices.len());
        assert_eq!(b.shells.len(), 3 + 2 * (2 + 2 + 1 + 5 + 1));
    }
}

#[test]
fn triangle_budget() {
    for b in all() {
        let tris = b.mesh().indices.len() / 3;
        assert!(tris < 40_000, "{}: {tris} triangles", b.avatar.name);
    }
}

#[test]
fn child_head_is_relatively_bigger() {
    let head_ratio = |b: &GeneratedBody| {
        let p: Vec<f32> = (0..b.mesh().positions.len())
            .filter(|&i| b.vertex_bone[i] == HumanBone::Head)
            .map(|i| b.mesh().positions[i].y)
            .collect();
        let h =
            p.iter().copied().fold(f32::MIN, f32::max) - p.iter().copied().fold(f32::MAX, f32::min);
        h / b.morphology.height_m
    };
    let (child, man) = (head_ratio(&body("child")), head_ratio(&body("man")));
    // Measured on the head shell: 0.20/1.15 = 0.174 against 0.235/1.88 = 0.125.
    assert!(child > man * 1.3, "child {child} man {man}");
    assert!((man - 0.125).abs() < 0.002, "{man}");
}

#[test]
fn ogre_belly_protrudes_by_belly_size() {
    let front = |b: &GeneratedBody| {
        (0..b.mesh().positions.len())
            .filter(|&i| b.region(i) == Region::Belly)
            .map(|i| b.mesh().positions[i].z)
            .fold(f32::MIN, f32::max)
    };
    let ogre_m = Morphology::preset("ogre").unwrap();
    let mut flat = ogre_m.clone();
    flat.belly_size_m = 0.0;
    let ogre = body("ogre");
    let flat = generate(&flat, "flat ogre").unwrap();
    // Same trunk with and without the bump: the difference is the bump's
    // height at its centre ring (a ring lies within half a ring spacing of
    // the bump centre, where the Gaussian is > 0.99 of its peak).
    let bump = front(&ogre) - front(&flat);
    assert!((bump - ogre_m.belly_size_m).abs() < 0.01, "bump {bump}");
    // And the ogre's belly sticks out further than the man's by at least the bump.
    let man = body("man");
    assert!(
        front(&ogre) - front(&man) > ogre_m.belly_size_m,
        "{} vs {}",
        front(&ogre),
        front(&man)
    );
}

#[test]
fn arm_span_is_about_height_for_man_and_woman() {
    for name in ["man", "woman", "performer"] {
        let b = body(name);
        let xs = b.mesh().positions.iter().map(|p| p.x);
        let span = xs.clone().fold(f32::MIN, f32::max) - xs.fold(f32::MAX, f32::min);
        let h = b.morphology.height_m;
        assert!(
            (span / h - 1.0).abs() < 0.1,
            "{name}: span {span} height {h}"
        );
        // The mesh's span is the fingertip-to-fingertip span of the morphology.
        assert!(
            (span - b.morphology.arm_span_m()).abs() < 0.005,
            "{name}: {span} vs {}",
            b.morphology.arm_span_m()
        );
    }
}

#[test]
fn tube_radii_match_the_segment_truth() {
    for b in all() {
        for bone in regions::tube_bones() {
            let t = b.segment_truth(bone).unwrap();
            let axis = (t.end_ms - t.start_ms) / t.length_m;
            // Distal segments end in the tip's rounded cap (radius = distal radius).
            let is_tip = bone.finger().is_some_and(|f| f.2 == 2);
            let u_max = if is_tip {
                (t.length_m - t.radius_distal_m) / t.length_m
            } else {
                0.9
            };
            // Vertices of this bone's own segment in the middle 80 % of its axis.
            let mut sum = 0.0;
            let mut n = 0;
            for (i, p) in b.mesh().positions.iter().enumerate() {
                // Only the bone's own tube: its region belongs to the bone (this
                // excludes the trunk's top, whose heaviest bone can be the neck).
                if b.vertex_bone[i] != bone || b.region(i).bone() != bone {
                    continue;
                }
                let u = (*p - t.start_ms).dot(axis) / t.length_m;
                if !(0.1..=u_max).contains(&u) {
                    continue;
                }
                let radial = (*p - t.start_ms - axis * (u * t.length_m)).length();
                sum += radial;
                n += 1;
            }
            assert!(n >= 8, "{} {bone}: {n} vertices", b.avatar.name);
            let mean = sum / n as f32;
            // Rings are inscribed polygons (≥ 10 sides: cos(π/10) = 0.951 at
            // edge midpoints, vertices exactly on the circle), the distal
            // finger tube is shortened by its cap: within 3 %.
            assert!(
                (mean / t.radius_m - 1.0).abs() < 0.03,
                "{} {bone}: mean radial {mean} vs truth {}",
                b.avatar.name,
                t.radius_m
            );
        }
    }
}

#[test]
fn lips_are_on_the_front_of_the_face_at_mouth_height() {
    for b in all() {
        let m = &b.morphology;
        let lips = b.region_centroid(Region::Lips).unwrap();
        let chin = m.chin_y_m();
        let f = (lips.y - chin) / m.head_height_m;
        assert!(
            (0.13..0.30).contains(&f),
            "{}: lips at {f} of the head height",
            b.avatar.name
        );
        assert!(lips.x.abs() < 1e-3);
        assert!(
            lips.z > b.layout.head_center_ms.z + 0.3 * m.head_depth_m,
            "{}: lips z {}",
            b.avatar.name,
            lips.z
        );
        // Fingertip pads lie beyond the distal joints.
        for side in Side::BOTH {
            let tip = b
                .region_centroid(Region::finger_segment(side, Digit::Index, 2))
                .unwrap();
            let dip = b
                .layout
                .joint(HumanBone::finger_bone(side, Digit::Index, 2));
            assert!((tip.x - dip.x) * side.sign() > 0.0);
        }
        // Left is +X.
        assert!(b.region_centroid(Region::PalmL).unwrap().x > 0.0);
        assert!(b.region_centroid(Region::EarR).unwrap().x < 0.0);
        // Palms face down.
        assert!(
            b.region_centroid(Region::PalmL).unwrap().y
                < b.region_centroid(Region::BackOfHandL).unwrap().y
        );
    }
}

#[test]
fn region_relative_locations_on_the_upper_arm() {
    let b = body("man");
    let t = b.segment_truth(HumanBone::LeftUpperArm).unwrap();
    // The top of the left upper arm, half-way: reference is +Y, so angle 0,
    // fraction 0.5, radial = the truth radius at mid-length (its mean).
    let top = (t.start_ms + t.end_ms) * 0.5 + Vec3::Y * t.radius_m;
    let l = b.region_relative(HumanBone::LeftUpperArm, top);
    assert!(
        (l.fraction_along - 0.5).abs() < 1e-5
            && l.angle_rad.abs() < 1e-5
            && (l.radial_m - t.radius_m).abs() < 1e-5
    );
    // The front (+Z) of the left arm is at +90° (axis +X × reference +Y = +Z).
    let front = (t.start_ms + t.end_ms) * 0.5 + Vec3::Z * t.radius_m;
    let l = b.region_relative(HumanBone::LeftUpperArm, front);
    assert!((l.angle_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-5);
    // Every upper-arm vertex lies in the rounded-capsule range of fractions.
    for i in 0..b.mesh().positions.len() {
        if b.region(i) == Region::UpperArmL {
            let l = b.vertex_location(i);
            assert_eq!(l.bone, HumanBone::LeftUpperArm);
            assert!(l.fraction_along > -0.25 && l.fraction_along < 1.0, "{l:?}");
        }
    }
}

#[test]
fn left_and_right_are_mirror_images() {
    let b = body("woman");
    let m = b.mesh();
    for name in ["upper_arm", "palm", "thumb", "index", "foot"] {
        let l = b
            .shells
            .iter()
            .find(|s| s.name == format!("{name}_l"))
            .unwrap();
        let r = b
            .shells
            .iter()
            .find(|s| s.name == format!("{name}_r"))
            .unwrap();
        for i in l.vertices.clone() {
            let mirrored = m.positions[i] * Vec3::new(-1.0, 1.0, 1.0);
            let j = r
                .vertices
                .clone()
                .min_by(|&a, &c| {
                    m.positions[a]
                        .distance(mirrored)
                        .total_cmp(&m.positions[c].distance(mirrored))
                })
                .unwrap();
            assert!(
                m.positions[j].distance(mirrored) < 1e-5,
                "{name}: no mirror for vertex {i}"
            );
            let ri = Region::from_code(m.regions[i]).unwrap();
            assert_eq!(
                Region::sided(ri, Side::Right),
                Region::from_code(m.regions[j]).unwrap(),
                "{name} vertex {i}"
            );
        }
    }
}

#[test]
fn generation_is_bit_deterministic() {
    for name in PRESETS {
        let m = Morphology::preset(name).unwrap();
        let (a, b) = (build_avatar(&m, name), build_avatar(&m, name));
        let bits = |a: &Avatar| {
            let mesh = &a.meshes[0];
            let mut v: Vec<u32> = mesh
                .positions
                .iter()
                .chain(&mesh.normals)
                .flat_map(|p| p.to_array().map(f32::to_bits))
                .collect();
            if let MeshBinding::Skinned { weights, .. } = &mesh.binding {
                v.extend(weights.iter().flat_map(|w| w.map(f32::to_bits)));
            }
            v.extend(
                a.skeleton
                    .rest_local
                    .iter()
                    .flat_map(|t| t.translation.to_array().map(f32::to_bits)),
            );
            v
        };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a, b);
    }
}

#[test]
fn invalid_morphology_is_an_error_not_a_panic() {
    let mut m = Morphology::preset("child").unwrap();
    m.height_m = -1.0;
    let e = try_build_avatar(&m, "bad").unwrap_err();
    assert!(e.to_string().contains("height_m"), "{e}");
}

#[test]
fn skinning_a_bent_elbow_moves_the_forearm_rigidly() {
    // Rotating leftLowerArm by 90° about +Y must carry every vertex fully
    // weighted to it or to a bone below it (hand, fingers) rigidly about the
    // elbow, v' = elbow + R·(v − elbow), and leave every vertex fully
    // weighted to other bones in place: this checks the joint indices and the
    // hierarchy the weights refer to.
    let b = body("performer");
    let s = &b.avatar.skeleton;
    let mut pose = crate::Pose::rest(s);
    let elbow_j = HumanBone::LeftLowerArm.index();
    let r = glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    pose.local_rotations[elbow_j] = r;
    let mut world = vec![glam::Affine3A::IDENTITY; s.len()];
    s.world_transforms(&pose, &mut world);
    let rest = s.rest_world_vec();
    let elbow = b.layout.joint(HumanBone::LeftLowerArm);
    let (joints, weights) = weights(&b);
    let (mut moved, mut kept) = (0, 0);
    for (i, v) in b.mesh().positions.iter().enumerate() {
        let skinned: Vec3 = (0..4)
            .filter(|&k| weights[i][k] > 0.0)
            .map(|k| {
                let j = joints[i][k] as usize;
                weights[i][k] * (world[j] * rest[j].inverse()).transform_point3(*v)
            })
            .sum();
        if weights[i][0] == 1.0 {
            let j = joints[i][0] as usize;
            let expected = if s.is_ancestor(elbow_j, j) {
                moved += 1;
                elbow + r * (*v - elbow)
            } else {
                kept += 1;
                *v
            };
            assert!(
                skinned.abs_diff_eq(expected, 1e-4),
                "vertex {i} ({}): {skinned} vs {expected}",
                b.region(i)
            );
        }
    }
    assert!(moved > 300 && kept > 1000, "moved {moved} kept {kept}");
}

#[test]
fn ordered_par_map_keeps_the_order_and_reraises_panics() {
    // Uneven work per item (the later items finish first on another core):
    // the results must still come back in the items' order.
    let items: Vec<u64> = (0..37).collect();
    let slow_square = |&x: &u64| {
        let mut acc = 0u64;
        for k in 0..(37 - x) * 2000 {
            acc = acc.wrapping_add(k ^ x);
        }
        (x * x, acc)
    };
    let seq: Vec<_> = items.iter().map(slow_square).collect();
    assert_eq!(ordered_par_map(&items, slow_square), seq);
    assert!(ordered_par_map(&[] as &[u64], |&x| x).is_empty());
    let r = std::panic::catch_unwind(|| {
        ordered_par_map(&items, |&x| {
            assert!(x != 20, "item 20 fails");
            x
        })
    });
    assert!(r.is_err(), "a worker's panic reaches the caller");
}

//! [`write_vrma`]: a [`Take`] as VRM Animation 1.0 (`VRMC_vrm_animation`).
//! Conventions and the spec's rules are in the [module docs](super).

use glam::{Affine3A, Quat, Vec3};
use serde_json::{json, Value};

use super::anim::{
    check_frames, continuous_unit, frame_times, node_trs, push_channel, same_rotation,
};
use super::asset;
use super::bin::{pack_glb, BinBuilder};
use super::humanoid::check_humanoid;
use crate::error::{Error, Result};
use crate::skeleton::{HumanBone, HumanoidMap};
use crate::take::Take;

/// Writes `take` as a VRM Animation 1.0 GLB, with `map` (on `take.skeleton`)
/// naming the humanoid bones.
///
/// Nodes are the mapped joints and their ancestors, in skeleton order, named
/// after the joints, with the take's rest as node TRS (which VRMA readers
/// take as a VRM T-pose: see the [module docs](super)). One animation
/// (named after the take, keys at `f · frame_time_s`): a LINEAR rotation
/// channel for every mapped bone, a translation channel for `hips`, rotation
/// channels for moving unmapped joints between mapped ones. `leftEye` and
/// `rightEye` are left out (VRMA forbids them in `humanBones`).
///
/// Identity: for a frame, the world transform of every node at or below
/// `hips` computed from the written file equals the take's FK (within f32
/// rounding); when `hips` is joint 0 every key equals the take's value.
///
/// Errors (never panics) when the take has no frames, a bad frame time, a
/// pose of the wrong size or a NaN (naming the joint and frame); when the map
/// breaks VRM 1.0's humanoid rules (a required bone missing, a joint out of
/// range or used twice, a bone not below its humanoid parent…).
pub fn write_vrma(take: &Take, map: &HumanoidMap) -> Result<Vec<u8>> {
    let sk = &take.skeleton;
    let n = sk.len();
    if n == 0 {
        return Err(Error::invalid(
            format!("take '{}'", take.name),
            "skeleton has no joints",
        ));
    }
    for (j, t) in sk.rest_local.iter().enumerate() {
        if !t.is_finite() {
            return Err(Error::invalid(
                format!("skeleton joint {j} '{}'", sk.names[j]),
                "rest transform is not finite",
            ));
        }
    }
    check_frames(
        &format!("take '{}'", take.name),
        sk,
        take.frame_time_s,
        &take.frames,
    )?;

    // Humanoid bones (without the eyes, which VRMA forbids), checked.
    let bones: Vec<(HumanBone, usize)> = HumanBone::ALL
        .iter()
        .filter(|b| !matches!(b, HumanBone::LeftEye | HumanBone::RightEye))
        .filter_map(|&b| map.joint(b).map(|j| (b, j)))
        .collect();
    let joint_of = check_humanoid("VRMA humanoid", &bones, sk)?;
    let hips = joint_of[HumanBone::Hips.index()].unwrap_or(0); // present: checked
    let mut bone_of_joint: Vec<Option<HumanBone>> = vec![None; n];
    for &(bone, j) in &bones {
        bone_of_joint[j] = Some(bone);
    }

    // Kept joints: mapped ones and all their ancestors; new node indices in
    // skeleton order (still parents-first).
    let mut keep = vec![false; n];
    for &(_, j) in &bones {
        let mut k = Some(j);
        while let Some(i) = k {
            if keep[i] {
                break;
            }
            keep[i] = true;
            k = sk.parents[i];
        }
    }
    let mut node_of = vec![usize::MAX; n];
    let mut joint_of_node = Vec::new();
    for j in (0..n).filter(|&j| keep[j]) {
        node_of[j] = joint_of_node.len();
        joint_of_node.push(j);
    }
    let mut nodes: Vec<Value> = Vec::with_capacity(joint_of_node.len());
    let mut scene_nodes = Vec::new();
    for &j in &joint_of_node {
        let mut v = node_trs(&sk.rest_local[j]);
        v["name"] = json!(sk.names[j]);
        let kids: Vec<usize> = (j + 1..n)
            .filter(|&c| keep[c] && sk.parents[c] == Some(j))
            .map(|c| node_of[c])
            .collect();
        if !kids.is_empty() {
            v["children"] = json!(kids);
        }
        if sk.parents[j].is_none() {
            scene_nodes.push(node_of[j]);
        }
        nodes.push(v);
    }

    // Animation.
    let mut b = BinBuilder::default();
    let input = b.scalars_with_bounds(&frame_times(take.frames.len(), take.frame_time_s));
    let (mut samplers, mut channels) = (Vec::new(), Vec::new());
    let (hips_rot, hips_pos) = hips_track(take, hips);
    let out = b.quats(&continuous_unit(hips_rot));
    push_channel(
        &mut samplers,
        &mut channels,
        input,
        out,
        node_of[hips],
        "rotation",
    );
    let out = b.vec3(&hips_pos, None, false);
    push_channel(
        &mut samplers,
        &mut channels,
        input,
        out,
        node_of[hips],
        "translation",
    );
    for &j in &joint_of_node {
        if j == hips || !sk.is_ancestor(hips, j) {
            continue; // hips done; joints above hips are folded into it
        }
        let rest = sk.rest_local[j].rotation;
        let mapped = bone_of_joint[j].is_some();
        if !mapped
            && take
                .frames
                .iter()
                .all(|f| same_rotation(f.local_rotations[j], rest))
        {
            continue;
        }
        let out = b.quats(&continuous_unit(
            take.frames.iter().map(|f| f.local_rotations[j]),
        ));
        push_channel(
            &mut samplers,
            &mut channels,
            input,
            out,
            node_of[j],
            "rotation",
        );
    }

    let mut human_bones = serde_json::Map::new();
    for &(bone, j) in &bones {
        human_bones.insert(bone.name().to_string(), json!({ "node": node_of[j] }));
    }
    let mut doc = json!({
        "asset": asset(),
        "scene": 0,
        "scenes": [{ "nodes": scene_nodes }],
        "nodes": nodes,
        "animations": [{ "name": take.name, "samplers": samplers, "channels": channels }],
        "extensionsUsed": ["VRMC_vrm_animation"],
        "extensions": { "VRMC_vrm_animation": { "specVersion": "1.0", "humanoid": { "humanBones": human_bones } } },
    });
    let bin = b.finish(&mut doc);
    Ok(pack_glb(&doc, &bin))
}

/// Local rotation and translation keys of `hips` in its parent's *rest*
/// frame: `rest_world(parent)⁻¹ · world(hips)` per frame, which carries the
/// motion of every joint above hips. When hips has no parent these are the
/// pose's values (its rotation, and the root translation for joint 0).
fn hips_track(take: &Take, hips: usize) -> (Vec<Quat>, Vec<Vec3>) {
    let sk = &take.skeleton;
    let Some(parent) = sk.parents[hips] else {
        let rot = take
            .frames
            .iter()
            .map(|f| f.local_rotations[hips])
            .collect();
        let pos = take
            .frames
            .iter()
            .map(|f| {
                if hips == 0 {
                    f.root_translation
                } else {
                    sk.rest_local[hips].translation
                }
            })
            .collect();
        return (rot, pos);
    };
    let parent_from_world = sk.rest_world_vec()[parent].inverse();
    let mut world = vec![Affine3A::IDENTITY; sk.len()];
    let (mut rot, mut pos) = (
        Vec::with_capacity(take.frames.len()),
        Vec::with_capacity(take.frames.len()),
    );
    let mut unit = crate::skeleton::Pose::rest(sk);
    for f in &take.frames {
        // FK of unit quaternions: a non-unit key would scale the matrices.
        for (u, q) in unit.local_rotations.iter_mut().zip(&f.local_rotations) {
            *u = q.normalize();
        }
        unit.root_translation = f.root_translation;
        sk.world_transforms(&unit, &mut world);
        let local = parent_from_world * world[hips];
        let (_, r, t) = local.to_scale_rotation_translation();
        rot.push(r);
        pos.push(t);
    }
    (rot, pos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Pose, Skeleton, Transform, HUMAN_BONE_COUNT, REQUIRED_BONES};
    use crate::take::SourceFormat;

    /// Root → hips (1 m up), then every required bone 0.1 m along +X from its
    /// humanoid parent (the geometry is irrelevant to these tests).
    fn rig() -> (Take, HumanoidMap) {
        let mut names = vec!["Root".to_string(), "hips".to_string()];
        let mut parents = vec![None, Some(0)];
        let mut rest = vec![Transform::IDENTITY, Transform::from_translation(Vec3::Y)];
        let mut joint_of = vec![None; HUMAN_BONE_COUNT];
        joint_of[HumanBone::Hips.index()] = Some(1);
        for b in REQUIRED_BONES.iter().skip(1) {
            // REQUIRED_BONES lists parents first, so the parent is mapped already.
            let parent = b
                .parent_in(|p| joint_of[p.index()].is_some())
                .and_then(|p| joint_of[p.index()]);
            joint_of[b.index()] = Some(names.len());
            names.push(b.name().to_string());
            parents.push(parent);
            rest.push(Transform::from_translation(Vec3::X * 0.1));
        }
        let skeleton = Skeleton::new(names, parents, rest).unwrap();
        let take = Take {
            name: "t".into(),
            format: SourceFormat::Generated,
            frames: vec![Pose::rest(&skeleton)],
            skeleton,
            frame_time_s: 0.1,
            humanoid_hints: vec![],
            warnings: vec![],
        };
        (
            take,
            HumanoidMap {
                joint_of,
                confidence: 1.0,
                unmapped: vec![],
                missing: vec![],
                notes: vec![],
            },
        )
    }

    #[test]
    fn hips_track_folds_the_root_closed_form() {
        // Root turned 90° about Y and moved to (1, 0, 0); hips 1 m above Root,
        // turned 0.3 rad about X. Root's rest frame is the world, so the hips
        // key is its world transform: translation (1, 0, 0) + Ry(90°)·(0, 1, 0)
        // = (1, 1, 0), rotation Ry(90°)·Rx(0.3).
        let (mut take, _) = rig();
        let ry = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        take.frames[0].local_rotations[0] = ry;
        take.frames[0].local_rotations[1] = Quat::from_rotation_x(0.3);
        take.frames[0].root_translation = Vec3::X;
        let (r, t) = hips_track(&take, 1);
        assert!(t[0].abs_diff_eq(Vec3::new(1.0, 1.0, 0.0), 1e-6), "{}", t[0]);
        let want = ry * Quat::from_rotation_x(0.3);
        assert!(
            r[0].abs_diff_eq(want, 1e-6) || r[0].abs_diff_eq(-want, 1e-6),
            "{}",
            r[0]
        );
    }

    #[test]
    fn minimal_rig_writes() {
        let (take, map) = rig();
        assert_eq!(&write_vrma(&take, &map).unwrap()[..4], b"glTF");
    }

    #[test]
    fn bone_not_below_hips_is_an_error() {
        // Mapping the neck onto Root (hips' parent) breaks the humanoid tree.
        let (take, mut map) = rig();
        map.joint_of[HumanBone::Neck.index()] = Some(0);
        let e = write_vrma(&take, &map).unwrap_err().to_string();
        assert!(
            e.contains("'neck'") && e.contains("not below its parent bone 'spine'"),
            "{e}"
        );
    }

    #[test]
    fn joint_used_twice_is_an_error() {
        let (take, mut map) = rig();
        map.joint_of[HumanBone::Neck.index()] = map.joint(HumanBone::Head);
        let e = write_vrma(&take, &map).unwrap_err().to_string();
        assert!(e.contains("already"), "{e}");
    }

    #[test]
    fn bad_frame_time_and_wrong_pose_size_are_errors() {
        let (mut take, map) = rig();
        take.frame_time_s = 0.0;
        assert!(write_vrma(&take, &map)
            .unwrap_err()
            .to_string()
            .contains("frame time"));
        let (mut take, map) = rig();
        take.frames[0].local_rotations.pop();
        let e = write_vrma(&take, &map).unwrap_err().to_string();
        assert!(e.contains("frame 0") && e.contains("rotations"), "{e}");
    }
}

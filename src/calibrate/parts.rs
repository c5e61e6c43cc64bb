//! The avatar's meshes as one bind-pose triangle soup whose vertices are
//! labelled with the humanoid bone that dominates them, plus the two
//! queries the fit needs: vertex sets of bones and line casts against the
//! triangles of bones.
//!
//! # Ownership rule
//! A vertex's weights are summed per humanoid bone (a joint's own bone, or
//! the bone it passes its vertices to, below); it belongs to the bone with
//! the largest sum when the humanoid bones together carry at least half of
//! its weight. (Asking for one weight ≥ 0.5 left a chest skinned smoothly
//! over chest, upper chest and shoulders, 0.3–0.45 each, owned by nobody:
//! holes in the torso that the trunk's line casts went through.) Capsule
//! radii still measure only the vertices one joint dominates (weight ≥ 0.5,
//! [`Soup::dominant`]): the skin that follows the limb, not the blends at
//! its joints. A rigid mesh attached to a joint counts as skinned
//! to it with weight 1; static meshes belong to no bone. A joint the map
//! leaves unmapped passes its vertices to its nearest mapped ancestor when
//! it is an intermediate link of the humanoid chain (it has a mapped
//! descendant: an extra spine segment), or when that ancestor is a limb bone (upper arm, forearm, thigh, shin) and
//! the joint lies on the limb's segment (distance < 25 % of the segment
//! length): twist bones count, accessories (skirt, hair, cape, weapon
//! joints) do not.

use glam::{Affine3A, Vec3};

use crate::avatar::{Avatar, MeshBinding};
use crate::skeleton::{HumanBone, HumanoidMap};

/// No bone owns the vertex.
pub(crate) const NO_BONE: u8 = u8::MAX;

/// All meshes of an avatar in the bind pose (model space, metres), one
/// index space, each vertex labelled with its owning bone index
/// ([`HumanBone::index`]) or [`NO_BONE`].
pub(crate) struct Soup {
    pub positions: Vec<Vec3>,
    /// Bind-pose unit vertex normals (as read), one per position.
    pub normals: Vec<Vec3>,
    pub bone: Vec<u8>,
    /// The bone whose joint alone carries ≥ 0.5 of the vertex's weight
    /// ([`NO_BONE`] for a blend): the skin that follows one bone, for
    /// measuring a limb's thickness away from the joint blends.
    pub dominant: Vec<u8>,
    pub indices: Vec<u32>,
}

/// The limb bones that may adopt unmapped joints on their segment.
fn is_limb(b: HumanBone) -> bool {
    use HumanBone as H;
    matches!(
        b,
        H::LeftUpperArm
            | H::RightUpperArm
            | H::LeftLowerArm
            | H::RightLowerArm
            | H::LeftUpperLeg
            | H::RightUpperLeg
            | H::LeftLowerLeg
            | H::RightLowerLeg
    )
}

/// The humanoid child joint ending `b`'s segment (the next limb joint).
fn limb_end(b: HumanBone) -> HumanBone {
    use HumanBone as H;
    match b {
        H::LeftUpperArm => H::LeftLowerArm,
        H::RightUpperArm => H::RightLowerArm,
        H::LeftLowerArm => H::LeftHand,
        H::RightLowerArm => H::RightHand,
        H::LeftUpperLeg => H::LeftLowerLeg,
        H::RightUpperLeg => H::RightLowerLeg,
        H::LeftLowerLeg => H::LeftFoot,
        _ => H::RightFoot,
    }
}

/// Distance from `p` to segment `[a, b]`, metres.
fn segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// For each skeleton joint, the bone index its dominated vertices go to
/// (see the module docs), or [`NO_BONE`].
pub(crate) fn bone_of_joints(avatar: &Avatar, map: &HumanoidMap, world: &[Affine3A]) -> Vec<u8> {
    let sk = &avatar.skeleton;
    let pos = |j: usize| -> Vec3 { world[j].translation.into() };
    let mut out = vec![NO_BONE; sk.len()];
    for b in HumanBone::ALL {
        if let Some(j) = map.joint(b).filter(|&j| j < sk.len()) {
            out[j] = b.index() as u8;
        }
    }
    // Joints with a mapped descendant: intermediate links of the humanoid
    // chain (an extra spine segment), never accessories.
    let mut chain = vec![false; sk.len()];
    for j in (0..sk.len()).rev() {
        if let Some(p) = sk.parents[j] {
            if out[j] != NO_BONE || chain[j] {
                chain[p] = true;
            }
        }
    }
    for j in 0..sk.len() {
        if out[j] != NO_BONE {
            continue;
        }
        // Nearest mapped ancestor.
        let mut p = sk.parents[j];
        while let Some(k) = p {
            if map.bone_of_joint(k).is_some() {
                break;
            }
            p = sk.parents[k];
        }
        let Some(k) = p else { continue };
        let Some(b) = map.bone_of_joint(k) else {
            continue;
        };
        if chain[j] {
            out[j] = b.index() as u8;
            continue;
        }
        if !is_limb(b) {
            continue;
        }
        if let Some(e) = map.joint(limb_end(b)).filter(|&e| e < sk.len()) {
            let len = pos(k).distance(pos(e));
            if len > 0.0 && segment_distance(pos(j), pos(k), pos(e)) < 0.25 * len {
                out[j] = b.index() as u8;
            }
        }
    }
    out
}

/// The bone owning a skinned vertex (see the module docs): weights summed
/// per bone over the joints that pass their vertices to it; the largest
/// sum wins when the humanoid bones together carry at least half the
/// weight, else [`NO_BONE`].
fn owner(joints: &[u16; 4], weights: &[f32; 4], of_joint: &impl Fn(usize) -> u8) -> u8 {
    let mut sums: [(u8, f32); 4] = [(NO_BONE, 0.0); 4];
    let mut humanoid = 0.0;
    for (&j, &w) in joints.iter().zip(weights) {
        if !(w.is_finite() && w > 0.0) {
            continue;
        }
        let b = of_joint(j as usize);
        if b == NO_BONE {
            continue;
        }
        humanoid += w;
        if let Some(e) = sums.iter_mut().find(|e| e.0 == b || e.0 == NO_BONE) {
            *e = (b, e.1 + w);
        }
    }
    let (b, _) = sums
        .iter()
        .copied()
        .fold((NO_BONE, 0.0), |m, e| if e.1 > m.1 { e } else { m });
    if humanoid >= 0.5 {
        b
    } else {
        NO_BONE
    }
}

impl Soup {
    /// Builds the labelled soup of every mesh of `avatar` (allocates).
    /// Non-finite vertices are kept but owned by no bone.
    pub fn new(avatar: &Avatar, map: &HumanoidMap, world: &[Affine3A]) -> Self {
        let joint_bone = bone_of_joints(avatar, map, world);
        let of_joint = |j: usize| joint_bone.get(j).copied().unwrap_or(NO_BONE);
        let mut s = Soup {
            positions: Vec::new(),
            normals: Vec::new(),
            bone: Vec::new(),
            dominant: Vec::new(),
            indices: Vec::new(),
        };
        for mesh in &avatar.meshes {
            let base = s.positions.len() as u32;
            s.positions.extend_from_slice(&mesh.positions);
            s.normals.extend(
                (0..mesh.positions.len())
                    .map(|v| mesh.normals.get(v).copied().unwrap_or(Vec3::ZERO)),
            );
            match &mesh.binding {
                MeshBinding::Skinned { joints, weights } => {
                    for v in 0..mesh.positions.len() {
                        let (Some(js), Some(ws)) = (joints.get(v), weights.get(v)) else {
                            s.bone.push(NO_BONE);
                            s.dominant.push(NO_BONE);
                            continue;
                        };
                        s.bone.push(owner(js, ws, &of_joint));
                        let (k, w) =
                            ws.iter()
                                .enumerate()
                                .fold(
                                    (0, f32::NEG_INFINITY),
                                    |m, (k, &w)| {
                                        if w > m.1 {
                                            (k, w)
                                        } else {
                                            m
                                        }
                                    },
                                );
                        s.dominant.push(if w.is_finite() && w >= 0.5 {
                            of_joint(js[k] as usize)
                        } else {
                            NO_BONE
                        });
                    }
                }
                MeshBinding::Rigid { joint } => s
                    .bone
                    .extend(std::iter::repeat_n(of_joint(*joint), mesh.positions.len())),
                MeshBinding::Static => s
                    .bone
                    .extend(std::iter::repeat_n(NO_BONE, mesh.positions.len())),
            }
            if s.dominant.len() < s.bone.len() {
                let from = s.dominant.len();
                s.dominant.extend_from_slice(&s.bone[from..]);
            }
            for (k, p) in s.positions[base as usize..].iter().enumerate() {
                if !p.is_finite() {
                    s.bone[base as usize + k] = NO_BONE;
                    s.dominant[base as usize + k] = NO_BONE;
                }
            }
            let n = mesh.positions.len() as u32;
            for tri in mesh.indices.chunks_exact(3) {
                if tri.iter().all(|&i| i < n) {
                    s.indices.extend(tri.iter().map(|&i| base + i));
                }
            }
        }
        s
    }

    /// Number of vertices owned by some bone.
    pub fn owned_count(&self) -> usize {
        self.bone.iter().filter(|&&b| b != NO_BONE).count()
    }

    /// Positions of the vertices owned by any of `bones`.
    pub fn vertices_of(&self, bones: &[HumanBone]) -> Vec<Vec3> {
        let mask = mask_of(bones);
        self.positions
            .iter()
            .zip(&self.bone)
            .filter(|(_, &b)| in_mask(mask, b))
            .map(|(p, _)| *p)
            .collect()
    }

    /// Positions of the vertices dominated by one of `bones` (one joint's
    /// weight ≥ 0.5; see [`Soup::dominant`]).
    pub fn vertices_dominated_by(&self, bones: &[HumanBone]) -> Vec<Vec3> {
        let mask = mask_of(bones);
        self.positions
            .iter()
            .zip(&self.dominant)
            .filter(|(_, &b)| in_mask(mask, b))
            .map(|(p, _)| *p)
            .collect()
    }

    /// The triangles at least two of whose vertices are owned by `bones`,
    /// as an index list into [`Soup::positions`].
    pub fn triangles_of(&self, bones: &[HumanBone]) -> Vec<u32> {
        let mask = mask_of(bones);
        let mut out = Vec::new();
        for t in self.indices.chunks_exact(3) {
            if t.iter()
                .filter(|&&i| in_mask(mask, self.bone[i as usize]))
                .count()
                >= 2
            {
                out.extend_from_slice(t);
            }
        }
        out
    }
}

fn mask_of(bones: &[HumanBone]) -> u64 {
    bones.iter().fold(0u64, |m, b| m | 1u64 << b.index())
}

fn in_mask(mask: u64, b: u8) -> bool {
    b != NO_BONE && (b as u32) < 64 && mask >> b & 1 == 1
}

/// Parameters `t` (any sign) where the line `origin + t·dir` crosses the
/// triangles `indices` of `positions` (Möller–Trumbore, both faces).
/// Triangles parallel to the line are skipped.
pub(crate) fn line_hits(positions: &[Vec3], indices: &[u32], origin: Vec3, dir: Vec3) -> Vec<f32> {
    let mut out = Vec::new();
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / det;
        let s = origin - a;
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(e1);
        let v = dir.dot(q) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let tt = e2.dot(q) * inv;
        if tt.is_finite() {
            out.push(tt);
        }
    }
    out
}

/// The `q`-quantile (0..=1) of `values` (sorts them; nearest rank).
/// `None` when empty.
pub(crate) fn quantile(values: &mut [f32], q: f32) -> Option<f32> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f32::total_cmp);
    let k = ((values.len() - 1) as f32 * q.clamp(0.0, 1.0)).round() as usize;
    Some(values[k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Skeleton, Transform};

    /// The ownership rule on a small rig: an unmapped link between hips and
    /// spine and a twist joint on the upper arm's segment adopt their
    /// ancestor's bone; a skirt joint under the hips and a prop joint off the
    /// arm's segment own nothing.
    #[test]
    fn ownership_of_unmapped_joints() {
        let t = |x: f32, y: f32, z: f32| Transform::from_translation(Vec3::new(x, y, z));
        let names = [
            "hips", "extra", "spine", "skirt", "upperArm", "twist", "lowerArm", "hand", "prop",
        ]
        .map(String::from)
        .to_vec();
        let parents = vec![
            None,
            Some(0),
            Some(1),
            Some(0),
            Some(2),
            Some(4),
            Some(4),
            Some(6),
            Some(4),
        ];
        let rest = vec![
            t(0.0, 1.0, 0.0),
            t(0.0, 0.1, 0.0),
            t(0.0, 0.1, 0.0),
            t(0.0, -0.1, 0.1),
            t(0.2, 0.2, 0.0),
            t(0.1, 0.0, 0.0),
            t(0.25, 0.0, 0.0),
            t(0.25, 0.0, 0.0),
            t(0.1, 0.3, 0.0),
        ];
        let skeleton = Skeleton::new(names, parents, rest).unwrap();
        let mut joint_of = vec![None; crate::skeleton::HUMAN_BONE_COUNT];
        for (b, j) in [
            (HumanBone::Hips, 0),
            (HumanBone::Spine, 2),
            (HumanBone::LeftUpperArm, 4),
            (HumanBone::LeftLowerArm, 6),
            (HumanBone::LeftHand, 7),
        ] {
            joint_of[b.index()] = Some(j);
        }
        let map = HumanoidMap {
            joint_of,
            confidence: 1.0,
            unmapped: vec![1, 3, 5, 8],
            missing: Vec::new(),
            notes: Vec::new(),
        };
        let avatar = Avatar {
            name: "rig".into(),
            format: crate::SourceFormat::Generated,
            node_of_joint: (0..9).collect(),
            skeleton,
            meshes: Vec::new(),
            materials: Vec::new(),
            images: Vec::new(),
            humanoid_hints: Vec::new(),
            animations: Vec::new(),
            warnings: Vec::new(),
            first_person: Default::default(),
        };
        let world = avatar.skeleton.rest_world_vec();
        let got = bone_of_joints(&avatar, &map, &world);
        let b = |h: HumanBone| h.index() as u8;
        let want = [
            b(HumanBone::Hips),
            b(HumanBone::Hips),
            b(HumanBone::Spine),
            NO_BONE,
            b(HumanBone::LeftUpperArm),
            b(HumanBone::LeftUpperArm),
            b(HumanBone::LeftLowerArm),
            b(HumanBone::LeftHand),
            NO_BONE,
        ];
        assert_eq!(got, want);
    }

    /// Weights are summed per bone: a chest vertex blended 0.4 / 0.35 / 0.25
    /// over chest, upper chest and shoulder (no single weight ≥ 0.5) goes
    /// to the chest; two joints passing to the same bone (0.3 + 0.3) beat
    /// a third (0.4); a vertex mostly on an accessory joint (0.7) is owned
    /// by nobody; NaN and zero weights are ignored.
    #[test]
    fn owner_sums_weights_per_bone() {
        // Joints 0, 1 → bone 3; joint 2 → bone 4; joint 3 → bone 5; joint 4: accessory.
        let of = |j: usize| [3u8, 3, 4, 5, NO_BONE][j];
        assert_eq!(owner(&[2, 0, 3, 0], &[0.4, 0.35, 0.25, 0.0], &of), 4);
        assert_eq!(owner(&[0, 1, 2, 0], &[0.3, 0.3, 0.4, 0.0], &of), 3);
        assert_eq!(owner(&[4, 2, 0, 0], &[0.7, 0.3, 0.0, 0.0], &of), NO_BONE);
        assert_eq!(owner(&[2, 3, 0, 0], &[f32::NAN, 0.6, 0.0, 0.0], &of), 5);
    }

    /// A unit square in the z = 0 plane (two triangles) is crossed once by a
    /// line along z through its inside, at t = −origin.z, and missed outside.
    #[test]
    fn line_hits_square() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let idx = [0, 1, 2, 0, 2, 3];
        let h = line_hits(&p, &idx, Vec3::new(0.3, 0.6, 2.0), Vec3::Z);
        assert_eq!(h.len(), 1);
        assert!((h[0] + 2.0).abs() < 1e-6);
        assert!(line_hits(&p, &idx, Vec3::new(1.3, 0.6, 2.0), Vec3::Z).is_empty());
        // Parallel line: no hit.
        assert!(line_hits(&p, &idx, Vec3::new(0.3, 0.6, 0.0), Vec3::X).is_empty());
    }

    /// Nearest-rank quantiles of 0..=10: the median is 5, the 0.7-quantile 7.
    #[test]
    fn quantiles() {
        let mut v: Vec<f32> = (0..=10).rev().map(|x| x as f32).collect();
        assert_eq!(quantile(&mut v, 0.5), Some(5.0));
        assert_eq!(quantile(&mut v, 0.7), Some(7.0));
        assert_eq!(quantile(&mut [], 0.5), None);
    }
}

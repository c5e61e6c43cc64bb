//! An avatar's meshes as the evaluation poses them: every skinned or rigid
//! mesh concatenated into one vertex array with one [`Region`] label per
//! vertex (the file's `_REGION` labels, or transferred from the skinning,
//! see [`super::regions`]), skinned per frame into world positions with the
//! per-region BVHs of [`RegionMeshes`] rebuilt in place.
//!
//! Static meshes (not following any joint) are left out, as are meshes
//! whose skinning gives non-finite positions in the bind pose (e.g. NaN
//! weights): each is named in [`EvalMesh::notes`].
//!
//! [`Region`]: crate::generate::Region

use glam::{Affine3A, Vec3};

use crate::avatar::{Avatar, MeshBinding};
use crate::error::{Error, Result};
use crate::geometry::{inverse_rest_world, skin_matrices, skin_positions};
use crate::metrics::RegionMeshes;
use crate::skeleton::{HumanoidMap, Skeleton};

use super::regions::transfer_regions;

/// The posable, region-labelled mesh of one character.
#[derive(Clone, Debug)]
pub struct EvalMesh {
    /// Indices into the avatar's meshes of those kept, with their first
    /// vertex in the concatenation.
    parts: Vec<(usize, usize)>,
    meshes: Vec<crate::avatar::Mesh>,
    /// One [`crate::generate::Region`] code per vertex.
    pub labels: Vec<u16>,
    /// Concatenated triangle list.
    pub indices: Vec<u32>,
    /// World positions of the last [`EvalMesh::pose`], metres.
    pub positions: Vec<Vec3>,
    /// Per-region BVHs for the last pose.
    pub regions: RegionMeshes,
    /// Bind-pose positions (model space), metres.
    pub bind: Vec<Vec3>,
    /// Whether the labels came from the file (`true`) or the transfer.
    pub labels_from_file: bool,
    /// What was left out and why.
    pub notes: Vec<String>,
    inv_rest: Vec<Affine3A>,
    skin: Vec<Affine3A>,
}

fn dominant(binding: &MeshBinding, v: usize) -> Option<usize> {
    match binding {
        MeshBinding::Skinned { joints, weights } => {
            let (j, w) = (joints.get(v)?, weights.get(v)?);
            let k = (0..4).max_by(|&a, &b| w[a].total_cmp(&w[b]))?;
            Some(j[k] as usize)
        }
        MeshBinding::Rigid { joint } => Some(*joint),
        MeshBinding::Static => None,
    }
}

impl EvalMesh {
    /// Builds the mesh of `avatar` (mapped by `map`) in its bind pose.
    ///
    /// # Errors
    /// When no mesh follows the skeleton (nothing to measure on), naming the
    /// avatar.
    pub fn new(avatar: &Avatar, map: &HumanoidMap) -> Result<Self> {
        let sk = &avatar.skeleton;
        let inv_rest = inverse_rest_world(sk);
        let mut rest_world = vec![Affine3A::IDENTITY; sk.len()];
        sk.rest_world(&mut rest_world);
        let mut skin = vec![Affine3A::IDENTITY; sk.len()];
        skin_matrices(&rest_world, &inv_rest, &mut skin);
        let mut notes = Vec::new();
        let mut kept = Vec::new();
        let mut scratch = Vec::new();
        for (k, m) in avatar.meshes.iter().enumerate() {
            if matches!(m.binding, MeshBinding::Static) {
                notes.push(format!("mesh '{}' follows no joint: left out", m.name));
                continue;
            }
            scratch.resize(m.positions.len(), Vec3::ZERO);
            let ok = skin_positions(m, &skin, &mut scratch).is_ok()
                && scratch.iter().all(|p| p.is_finite());
            if !ok {
                notes.push(format!(
                    "mesh '{}': skinning gives non-finite or invalid positions: left out",
                    m.name
                ));
                continue;
            }
            kept.push(k);
        }
        if kept.is_empty() {
            return Err(Error::invalid(
                format!("avatar '{}'", avatar.name),
                "no mesh follows the skeleton: the mesh metrics need a skinned or rigid mesh",
            ));
        }
        let mut parts = Vec::new();
        let (mut bind, mut indices, mut dom, mut file_labels) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let all_labelled = kept.iter().all(|&k| {
            let m = &avatar.meshes[k];
            m.regions.len() == m.positions.len()
        });
        for &k in &kept {
            let m = &avatar.meshes[k];
            let base = bind.len();
            parts.push((k, base));
            bind.extend_from_slice(&m.positions);
            indices.extend(m.indices.iter().map(|i| i + base as u32));
            dom.extend((0..m.positions.len()).map(|v| dominant(&m.binding, v)));
            if all_labelled {
                file_labels.extend_from_slice(&m.regions);
            }
        }
        let labels_from_file = all_labelled
            && file_labels
                .iter()
                .all(|&l| crate::generate::Region::from_code(l).is_some());
        let labels = if labels_from_file {
            file_labels
        } else {
            transfer_regions(sk, map, &bind, &dom)
        };
        let regions = RegionMeshes::new(&indices, &labels)?;
        let meshes = kept.iter().map(|&k| avatar.meshes[k].clone()).collect();
        let mut s = Self {
            parts,
            meshes,
            positions: bind.clone(),
            labels,
            indices,
            regions,
            bind,
            labels_from_file,
            notes,
            inv_rest,
            skin,
        };
        s.regions.update(&s.positions)?;
        Ok(s)
    }

    /// Skins every kept mesh for `world_from_joint` (one per skeleton
    /// joint, world) and rebuilds the region BVHs. Allocation-free once
    /// warm.
    ///
    /// # Errors
    /// When `world_from_joint` does not have one transform per joint.
    pub fn pose(&mut self, world_from_joint: &[Affine3A]) -> Result<()> {
        if world_from_joint.len() != self.inv_rest.len() {
            return Err(Error::invalid(
                "eval mesh",
                format!(
                    "{} joint transforms for {} joints",
                    world_from_joint.len(),
                    self.inv_rest.len()
                ),
            ));
        }
        skin_matrices(world_from_joint, &self.inv_rest, &mut self.skin);
        for (m, &(_, base)) in self.meshes.iter().zip(&self.parts) {
            let n = m.positions.len();
            skin_positions(m, &self.skin, &mut self.positions[base..base + n])?;
        }
        self.regions.update(&self.positions)
    }

    /// Poses the mesh for `pose` of `skeleton` (FK then [`EvalMesh::pose`]);
    /// `world` is scratch with one entry per joint.
    ///
    /// # Errors
    /// As [`EvalMesh::pose`].
    pub fn pose_skeleton(
        &mut self,
        skeleton: &Skeleton,
        pose: &crate::skeleton::Pose,
        world: &mut Vec<Affine3A>,
    ) -> Result<()> {
        world.resize(skeleton.len(), Affine3A::IDENTITY);
        skeleton.world_transforms(pose, world);
        self.pose(world)
    }

    /// Whether region `code` has any vertex.
    pub fn has_region(&self, code: u16) -> bool {
        !self.regions.region_vertices(code).is_empty()
    }
}

//! The deterministic avatar generator: from a [`Morphology`] to a rigged,
//! skinned humanoid [`Avatar`] whose every vertex carries an anatomical
//! [`Region`].
//!
//! - Skeleton: the full VRM 1.0 humanoid (55 bones), see [`skeleton`] for the
//!   rest-pose conventions (T-pose facing +Z, left = +X, +Y up, feet on
//!   `y = 0`, identity rest rotations, palms down).
//! - Mesh: one skinned [`Mesh`] made of closed shells (see [`shell`]), one per
//!   body segment: trunk, neck, head, 8 limb tubes, 2 palms, 10 digit tubes,
//!   2 feet. Shells overlap at joints; the body is their union (inside =
//!   winding number ≥ 0.5). Shells share no vertices; [`GeneratedBody::shells`]
//!   lists their vertex and triangle ranges.
//! - Skinning: joint `i` is `HumanBone::ALL[i]`; along each shell the two
//!   bones meeting at a joint are blended with a smoothstep over a band
//!   around the joint; at most 4 influences (3 in practice), weights sum to 1.
//!   Eyes and jaw have no skin influence.
//! - Determinism: pure `f32` arithmetic in a fixed order; no hashing, time or
//!   randomness: the same morphology gives bit-identical output.

mod assets;
mod body;
pub mod fit;
pub mod morphology;
pub mod regions;
pub mod shell;
pub mod skeleton;
pub mod takes;

#[cfg(test)]
mod tests;

use std::ops::Range;

use glam::Vec3;

pub use assets::{asset_files, write_assets};
pub use fit::{fit_morphology, FittedMorphology};
pub use morphology::{Morphology, PRESETS};
pub use regions::{
    locate, segment_truth, true_segment_radius, Region, RegionLocation, SegmentTruth,
};
pub use skeleton::{BodyLayout, BoneFrame};

use crate::avatar::{Avatar, Material, Mesh, MeshBinding};
use crate::error::Result;
use crate::skeleton::HumanBone;
use crate::take::SourceFormat;

/// `f` applied to every item, the results in the items' order, spread over
/// the machine's cores (scoped threads pulling the next index). Each call of
/// `f` is independent and pure, so the output is the sequential map's, bit
/// for bit; on wasm (no threads) and on one core it is that map. A panic in
/// `f` is re-raised on the caller's thread.
pub(crate) fn ordered_par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let workers = if cfg!(target_arch = "wasm32") {
        1
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    }
    .min(items.len());
    if workers <= 1 {
        return items.iter().map(f).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut slots: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(item) = items.get(k) else { break };
                        done.push((k, f(item)));
                    }
                    done
                })
            })
            .collect();
        for h in handles {
            let done = h.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
            for (k, r) in done {
                slots[k] = Some(r);
            }
        }
    });
    slots
        .into_iter()
        .map(|r| r.expect("every index is taken by exactly one worker"))
        .collect()
}

/// One closed shell of the generated mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct ShellInfo {
    /// Name, e.g. `"trunk"`, `"upper_arm_l"`, `"index_r"`.
    pub name: String,
    /// The bone the shell is built around (the first bone of a digit).
    pub bone: HumanBone,
    /// Range of the shell's vertices in the mesh.
    pub vertices: Range<usize>,
    /// Range of the shell's triangles (triangle `t` uses indices `3t..3t+3`).
    pub triangles: Range<usize>,
}

/// The generator's full output: the avatar plus what tests and ground truth need.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedBody {
    /// The morphology it was built from.
    pub morphology: Morphology,
    /// Joint positions and bone frames in the bind pose.
    pub layout: BodyLayout,
    /// The avatar: skeleton, one skinned mesh (`meshes[0]`), one material.
    pub avatar: Avatar,
    /// The closed shells making up `avatar.meshes[0]`, in vertex order.
    pub shells: Vec<ShellInfo>,
    /// For each vertex, the bone of the segment it belongs to (the finger
    /// segment for digit vertices, the most-weighted bone on the trunk).
    pub vertex_bone: Vec<HumanBone>,
}

impl GeneratedBody {
    /// The body mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.avatar.meshes[0]
    }

    /// The region of vertex `i`.
    ///
    /// # Panics
    /// If `i` is out of range.
    pub fn region(&self, i: usize) -> Region {
        Region::from_code(self.mesh().regions[i]).expect("the generator writes valid region codes")
    }

    /// Location of `point_ms` (bind pose, model space) relative to `bone`.
    pub fn region_relative(&self, bone: HumanBone, point_ms: Vec3) -> RegionLocation {
        locate(bone, self.layout.frame(bone), point_ms)
    }

    /// Location of vertex `i` relative to its segment's bone ([`GeneratedBody::vertex_bone`]).
    ///
    /// # Panics
    /// If `i` is out of range.
    pub fn vertex_location(&self, i: usize) -> RegionLocation {
        self.region_relative(self.vertex_bone[i], self.mesh().positions[i])
    }

    /// Mean bind-pose position of the vertices labelled `region`, metres;
    /// `None` if no vertex has it.
    pub fn region_centroid(&self, region: Region) -> Option<Vec3> {
        let m = self.mesh();
        let (sum, n) = m
            .regions
            .iter()
            .zip(&m.positions)
            .filter(|(r, _)| **r == region.code())
            .fold((Vec3::ZERO, 0usize), |(s, n), (_, p)| (s + *p, n + 1));
        (n > 0).then(|| sum / n as f32)
    }

    /// The true tube of `bone` (see [`segment_truth`]).
    pub fn segment_truth(&self, bone: HumanBone) -> Option<SegmentTruth> {
        regions::segment_truth_in(&self.morphology, &self.layout, bone)
    }
}

/// Builds the avatar of `m` named `name` ([`SourceFormat::Generated`]).
///
/// # Panics
/// If `m` fails [`Morphology::validate`] (every preset passes); use
/// [`try_build_avatar`] for user-supplied measurements.
pub fn build_avatar(m: &Morphology, name: &str) -> Avatar {
    match generate(m, name) {
        Ok(b) => b.avatar,
        Err(e) => panic!("invalid morphology for avatar '{name}': {e}"),
    }
}

/// [`build_avatar`] returning an error (naming the bad field) instead of panicking.
pub fn try_build_avatar(m: &Morphology, name: &str) -> Result<Avatar> {
    generate(m, name).map(|b| b.avatar)
}

/// Generates the body of `m`: avatar, shells, per-vertex segment bones.
pub fn generate(m: &Morphology, name: &str) -> Result<GeneratedBody> {
    m.validate()?;
    let layout = BodyLayout::new(m);
    let (skeleton, hints) = layout.skeleton();
    let b = body::build(m, &layout);
    let mesh = Mesh {
        name: "body".into(),
        positions: b.positions,
        normals: b.normals,
        uvs: Vec::new(),
        indices: b.indices,
        binding: MeshBinding::Skinned {
            joints: b.joints,
            weights: b.weights,
        },
        material: Some(0),
        regions: b.regions,
    };
    let avatar = Avatar {
        name: name.to_string(),
        format: SourceFormat::Generated,
        node_of_joint: (0..skeleton.len()).collect(),
        skeleton,
        meshes: vec![mesh],
        materials: vec![Material {
            name: "skin".into(),
            base_color: m.skin_color,
            ..Material::default()
        }],
        images: Vec::new(),
        humanoid_hints: hints,
        animations: Vec::new(),
        warnings: Vec::new(),
        first_person: Default::default(),
    };
    Ok(GeneratedBody {
        morphology: m.clone(),
        layout,
        avatar,
        shells: b.shells,
        vertex_bone: b.vertex_bone,
    })
}

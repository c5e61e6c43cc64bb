//! What `selftouch inspect` reports about an avatar or a take: format, bone
//! count, the humanoid mapping with missing bones, digits per hand, rest pose
//! kind, facing, standing height, meshes, frames and frame rate. A plain data
//! [`Report`] (serde), so the CLI, the page and tests share one description.

use glam::Vec3;
use serde::Serialize;

use crate::error::Result;
use crate::skeleton::rest::{facing, rest_pose_kind, standing_height, RestPoseKind};
use crate::skeleton::{map_humanoid, HumanBone, HumanoidMap, MapOverrides, Side, Skeleton};
use crate::{Avatar, Take};

/// The humanoid mapping part of a report.
#[derive(Clone, Debug, Serialize)]
pub struct MappingReport {
    /// Number of humanoid bones mapped (of 55).
    pub mapped: usize,
    /// Mapping confidence in 0..=1.
    pub confidence: f32,
    /// Whether the mapping came from bones declared by the file (VRM, VRMA).
    pub declared_by_file: bool,
    /// Human bone name → joint name, in [`HumanBone::ALL`] order.
    pub bones: Vec<(String, String)>,
    /// Human bones the rig lacks (VRM 1.0 names).
    pub missing: Vec<String>,
    /// Required human bones the rig lacks (non-empty only if mapping failed).
    pub missing_required: Vec<String>,
    /// Number of joints no human bone uses.
    pub unmapped_joints: usize,
    /// Human bones whose joint is not below their humanoid parent's joint
    /// ([`HumanoidMap::detached_bones`]: IK-style feet, legs off a floor root).
    pub detached: Vec<String>,
    /// Digits present on the left hand (`thumb` … `little`).
    pub digits_left: Vec<String>,
    /// Digits present on the right hand.
    pub digits_right: Vec<String>,
    /// Bones the file lacks that retargeting adds at rest (a partial-body
    /// take: [`crate::Take::complete_partial_body`]); the avatar holds its
    /// rest pose there. Also listed in `missing`.
    pub added_at_rest: Vec<String>,
    /// Notes from the mapper.
    pub notes: Vec<String>,
}

/// Mesh statistics of an avatar.
#[derive(Clone, Debug, Serialize)]
pub struct MeshReport {
    /// Number of meshes (glTF primitives).
    pub meshes: usize,
    /// Vertices over all meshes.
    pub vertices: usize,
    /// Triangles over all meshes.
    pub triangles: usize,
    /// Meshes with linear blend skinning.
    pub skinned: usize,
    /// Meshes attached rigidly to one joint.
    pub rigid: usize,
    /// Meshes that follow no joint.
    pub static_meshes: usize,
    /// Materials.
    pub materials: usize,
    /// Embedded images.
    pub images: usize,
}

/// Frames of a take.
#[derive(Clone, Debug, Serialize)]
pub struct TakeReport {
    /// Take name.
    pub name: String,
    /// Number of frames.
    pub frames: usize,
    /// Frames per second.
    pub frame_rate_hz: f32,
    /// Duration, seconds.
    pub duration_s: f32,
}

/// Everything `inspect` prints about one file.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The file as given.
    pub file: String,
    /// `avatar` or `take`.
    pub kind: &'static str,
    /// Format label (`BVH`, `VRM 0.x`, …).
    pub format: String,
    /// Joints in the skeleton.
    pub joints: usize,
    /// The humanoid mapping, or `None` when it failed (then `mapping_error` says why).
    pub mapping: Option<MappingReport>,
    /// Why mapping failed.
    pub mapping_error: Option<String>,
    /// `T-pose`, `A-pose (NN° down)` or `other`.
    pub rest_pose: Option<String>,
    /// Arms' angle below horizontal in the rest pose, degrees (A-pose only).
    pub rest_arm_angle_deg: Option<f32>,
    /// Facing axis label (`+Z`, `-Z`, `+X`, …, or a vector when oblique).
    pub facing: Option<String>,
    /// Facing as a unit vector (world, horizontal).
    pub facing_vector: Option<[f32; 3]>,
    /// Estimated standing height from the skeleton, metres.
    pub standing_height_m: Option<f32>,
    /// Height of the meshes in the bind pose (highest minus lowest vertex), metres.
    pub mesh_height_m: Option<f32>,
    /// Mesh statistics (avatars only).
    pub mesh: Option<MeshReport>,
    /// Takes in the file (a BVH or VRMA has one; a glTF one per animation).
    pub takes: Vec<TakeReport>,
    /// Warnings from the reader and the mapper.
    pub warnings: Vec<String>,
}

/// Label for a horizontal facing vector: the axis within 10°, else the vector.
pub fn facing_label(f: Vec3) -> String {
    for (v, name) in [
        (Vec3::Z, "+Z"),
        (-Vec3::Z, "-Z"),
        (Vec3::X, "+X"),
        (-Vec3::X, "-X"),
    ] {
        if f.dot(v) > 10f32.to_radians().cos() {
            return name.to_string();
        }
    }
    format!("({:.2}, {:.2}, {:.2})", f.x, f.y, f.z)
}

fn mapping_report(skeleton: &Skeleton, map: &HumanoidMap, declared: bool) -> MappingReport {
    let bones = HumanBone::ALL
        .iter()
        .filter_map(|b| {
            map.joint(*b)
                .map(|j| (b.name().to_string(), skeleton.names[j].clone()))
        })
        .collect::<Vec<_>>();
    let digits = |s: Side| map.digits(s).iter().map(|d| d.name().to_string()).collect();
    MappingReport {
        mapped: bones.len(),
        confidence: map.confidence,
        declared_by_file: declared,
        bones,
        missing: map.missing.iter().map(|b| b.name().to_string()).collect(),
        missing_required: Vec::new(),
        unmapped_joints: map.unmapped.len(),
        detached: map
            .detached_bones(skeleton)
            .iter()
            .map(|b| b.name().to_string())
            .collect(),
        digits_left: digits(Side::Left),
        digits_right: digits(Side::Right),
        added_at_rest: Vec::new(),
        notes: map.notes.clone(),
    }
}

fn skeleton_part(
    report: &mut Report,
    skeleton: &Skeleton,
    hints: &[(HumanBone, usize)],
    overrides: Option<&MapOverrides>,
) {
    report.joints = skeleton.len();
    match map_humanoid(skeleton, hints, overrides) {
        Ok(map) => {
            let kind = rest_pose_kind(skeleton, &map);
            let (label, angle) = match kind {
                RestPoseKind::TPose => ("T-pose".to_string(), None),
                RestPoseKind::APose { arm_angle_deg } => (
                    format!("A-pose ({arm_angle_deg:.0}° down)"),
                    Some(arm_angle_deg),
                ),
                RestPoseKind::Other => ("other".to_string(), None),
            };
            let f = facing(skeleton, &map);
            report.rest_pose = Some(label);
            report.rest_arm_angle_deg = angle;
            report.facing = Some(facing_label(f));
            report.facing_vector = Some(f.to_array());
            // A partial body has no stature of its own: estimate it from the
            // chains it carries.
            report.standing_height_m = Some(if map.is_full_body() {
                standing_height(skeleton, &map)
            } else {
                crate::io::bvh::stature_from_chains(skeleton, &map)
                    .unwrap_or_else(|| standing_height(skeleton, &map))
            });
            report.mapping = Some(mapping_report(
                skeleton,
                &map,
                !hints.is_empty() && overrides.is_none(),
            ));
        }
        Err(e) => report.mapping_error = Some(e.to_string()),
    }
}

fn empty(file: &str, kind: &'static str, format: String) -> Report {
    Report {
        file: file.to_string(),
        kind,
        format,
        joints: 0,
        mapping: None,
        mapping_error: None,
        rest_pose: None,
        rest_arm_angle_deg: None,
        facing: None,
        facing_vector: None,
        standing_height_m: None,
        mesh_height_m: None,
        mesh: None,
        takes: Vec::new(),
        warnings: Vec::new(),
    }
}

fn take_report(t: &Take) -> TakeReport {
    TakeReport {
        name: t.name.clone(),
        frames: t.frames.len(),
        frame_rate_hz: t.frame_rate(),
        duration_s: t.duration_s(),
    }
}

/// Describes an avatar (and the animations it carries).
pub fn avatar_report(file: &str, avatar: &Avatar, overrides: Option<&MapOverrides>) -> Report {
    use crate::avatar::MeshBinding;
    let mut r = empty(file, "avatar", avatar.format.label().to_string());
    skeleton_part(&mut r, &avatar.skeleton, &avatar.humanoid_hints, overrides);
    let m = &avatar.meshes;
    r.mesh = Some(MeshReport {
        meshes: m.len(),
        vertices: m.iter().map(|x| x.positions.len()).sum(),
        triangles: m.iter().map(|x| x.indices.len() / 3).sum(),
        skinned: m
            .iter()
            .filter(|x| matches!(x.binding, MeshBinding::Skinned { .. }))
            .count(),
        rigid: m
            .iter()
            .filter(|x| matches!(x.binding, MeshBinding::Rigid { .. }))
            .count(),
        static_meshes: m
            .iter()
            .filter(|x| matches!(x.binding, MeshBinding::Static))
            .count(),
        materials: avatar.materials.len(),
        images: avatar.images.len(),
    });
    let (lo, hi) = m
        .iter()
        .flat_map(|x| x.positions.iter())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    r.mesh_height_m = (hi > lo).then_some(hi - lo);
    r.takes = avatar.animations.iter().map(take_report).collect();
    r.warnings = avatar.warnings.iter().map(|w| w.to_string()).collect();
    r
}

/// Describes the takes of one file (they share a skeleton; the first is mapped).
pub fn takes_report(file: &str, takes: &[Take], overrides: Option<&MapOverrides>) -> Report {
    let first = &takes[0];
    let mut r = empty(file, "take", first.format.label().to_string());
    // Report the file's own skeleton, not the joints added at rest.
    let added: Vec<String> = first
        .skeleton
        .names
        .iter()
        .filter_map(|n| n.strip_prefix(crate::skeleton::complete::SYNTHESIZED_PREFIX))
        .map(str::to_string)
        .collect();
    match first.without_added_joints() {
        Ok(own) => skeleton_part(&mut r, &own.skeleton, &own.humanoid_hints, overrides),
        Err(_) => skeleton_part(&mut r, &first.skeleton, &first.humanoid_hints, overrides),
    }
    if let Some(m) = r.mapping.as_mut() {
        m.added_at_rest = added;
    }
    r.takes = takes.iter().map(take_report).collect();
    r.warnings = takes
        .iter()
        .flat_map(|t| t.warnings.iter().map(|w| w.to_string()))
        .collect();
    r
}

/// Reads `path` (avatar or take, decided from its content) and describes it.
pub fn inspect_path(path: &std::path::Path, overrides: Option<&MapOverrides>) -> Result<Report> {
    use crate::io::{self, FileKind};
    let bytes =
        std::fs::read(path).map_err(|e| crate::Error::io(path.display().to_string(), &e))?;
    let file = path.display().to_string();
    let kind = io::detect(&bytes, &file)?;
    let is_take = matches!(
        kind,
        FileKind::Bvh | FileKind::Gltf(crate::SourceFormat::Vrma)
    );
    if is_take {
        let takes = io::read_takes_of_file(&bytes, path, &io::bvh::BvhOptions::default())?;
        Ok(takes_report(&file, &takes, overrides))
    } else {
        let avatar = io::read_avatar_of_file(&bytes, path)?;
        Ok(avatar_report(&file, &avatar, overrides))
    }
}

impl Report {
    /// The human-readable form `selftouch inspect` prints.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(s, "file:            {}", self.file);
        let _ = writeln!(s, "kind:            {} ({})", self.kind, self.format);
        let _ = writeln!(s, "joints:          {}", self.joints);
        match (&self.mapping, &self.mapping_error) {
            (Some(m), _) => {
                let src = if m.declared_by_file {
                    "declared by the file"
                } else {
                    "automatic"
                };
                let _ = writeln!(
                    s,
                    "humanoid:        {} of 55 bones mapped ({src}, confidence {:.2})",
                    m.mapped, m.confidence
                );
                let _ = writeln!(
                    s,
                    "digits:          left {} ({}), right {} ({})",
                    m.digits_left.len(),
                    m.digits_left.join(", "),
                    m.digits_right.len(),
                    m.digits_right.join(", ")
                );
                if !m.missing.is_empty() {
                    let _ = writeln!(s, "missing bones:   {}", m.missing.join(", "));
                }
                if !m.added_at_rest.is_empty() {
                    let _ = writeln!(
                        s,
                        "added at rest:   {} (a partial body: the avatar holds its rest pose there)",
                        m.added_at_rest.join(", ")
                    );
                }
                let _ = writeln!(s, "unmapped joints: {}", m.unmapped_joints);
                if !m.detached.is_empty() {
                    let _ = writeln!(
                        s,
                        "detached bones:  {} (not below their humanoid parent)",
                        m.detached.join(", ")
                    );
                }
            }
            (None, Some(e)) => {
                let _ = writeln!(s, "humanoid:        not mapped: {e}");
            }
            _ => {}
        }
        if let Some(rp) = &self.rest_pose {
            let _ = writeln!(s, "rest pose:       {rp}");
        }
        if let Some(f) = &self.facing {
            let _ = writeln!(s, "facing:          {f}");
        }
        match (self.standing_height_m, self.mesh_height_m) {
            (Some(h), Some(m)) => {
                let _ = writeln!(
                    s,
                    "standing height: {h:.2} m from the skeleton, {m:.2} m from the mesh"
                );
            }
            (Some(h), None) => {
                let _ = writeln!(s, "standing height: {h:.2} m from the skeleton");
            }
            _ => {}
        }
        if let Some(m) = &self.mesh {
            let _ = writeln!(
                s,
                "meshes:          {} ({} skinned, {} rigid, {} static), {} vertices, {} triangles, {} materials, {} images",
                m.meshes, m.skinned, m.rigid, m.static_meshes, m.vertices, m.triangles, m.materials, m.images
            );
        }
        if self.takes.is_empty() && self.kind == "avatar" {
            let _ = writeln!(s, "frames:          none (no animation)");
        }
        for t in &self.takes {
            let _ = writeln!(
                s,
                "frames:          {} at {:.2} fps ({:.2} s) '{}'",
                t.frames, t.frame_rate_hz, t.duration_s, t.name
            );
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning:         {w}");
        }
        if let Some(m) = &self.mapping {
            for n in &m.notes {
                let _ = writeln!(s, "note:            {n}");
            }
        }
        s
    }
}

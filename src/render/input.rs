//! [`AvatarGpuInput`]: the plain data the renderer uploads for one avatar,
//! built from a [`crate::Avatar`] without any GPU (so it is testable and
//! reusable from the wasm side).
//!
//! Joint palettes: the vertex shader reads at most [`MAX_PALETTE_JOINTS`]
//! joint matrices per draw from a uniform buffer. Each mesh gets a palette,
//! the sorted list of skeleton joints it uses, and its vertex joint indices
//! are rewritten into that list; meshes with equal palettes share one. A mesh
//! using more than [`MAX_PALETTE_JOINTS`] distinct joints is an error (no
//! triangle splitting).

use glam::Vec3;

use crate::avatar::{AlphaMode, Avatar, MeshBinding, Toon};
use crate::error::{Error, Result};
use crate::skeleton::HumanBone;

/// Joint matrices per draw (per palette). 256 affine matrices stored as three
/// `vec4` rows take 12 KiB, within WebGL2's guaranteed 16 KiB uniform block.
pub const MAX_PALETTE_JOINTS: usize = 256;

/// One vertex as uploaded (56 bytes, `#[repr(C)]`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MeshVertex {
    /// Bind-pose position, model space, metres.
    pub position: [f32; 3],
    /// Bind-pose unit normal, model space.
    pub normal: [f32; 3],
    /// Texture coordinates (0 when the mesh has none).
    pub uv: [f32; 2],
    /// Indices into the mesh's palette (not skeleton joints).
    pub joints: [u16; 4],
    /// Skin weights; all zero for a static mesh (the shader then uses the
    /// identity), `[1, 0, 0, 0]` for a rigid one.
    pub weights: [f32; 4],
}

/// One mesh ready for upload.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuMeshInput {
    /// Name, for debugging.
    pub name: String,
    /// Vertices.
    pub vertices: Vec<MeshVertex>,
    /// Triangle list, indices into `vertices`.
    pub indices: Vec<u32>,
    /// Index into [`AvatarGpuInput::materials`].
    pub material: usize,
    /// Index into [`AvatarGpuInput::palettes`].
    pub palette: usize,
    /// Centre of the bind-pose bounding box, model space, metres: with
    /// `anchor_joint` it places the mesh for back-to-front sorting of
    /// blended meshes.
    pub centre_ms: Vec3,
    /// The skeleton joint carrying the largest total skin weight (the
    /// rigid joint for a rigid mesh, `None` for a static one): the mesh's
    /// centre follows its skin matrix.
    pub anchor_joint: Option<usize>,
}

/// A material reduced to what the shader uses.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuMaterialInput {
    /// Linear RGBA base colour factor.
    pub base_color: [f32; 4],
    /// Index into the avatar's images of the base colour texture; the texture
    /// is white until [`super::Renderer::set_texture_rgba`] provides pixels.
    pub image: Option<usize>,
    /// Alpha mode.
    pub alpha_mode: AlphaMode,
    /// Whether back faces are drawn (and lit with the flipped normal).
    pub double_sided: bool,
    /// MToon shading terms (`None`: Lambert with the scene's toon step).
    pub toon: Option<Toon>,
}

/// Everything the renderer needs from an avatar, as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct AvatarGpuInput {
    /// Number of skeleton joints: the length `set_avatar_pose` expects.
    pub joint_count: usize,
    /// Joint palettes: skeleton joint indices, at most [`MAX_PALETTE_JOINTS`] each.
    pub palettes: Vec<Vec<u32>>,
    /// Meshes.
    pub meshes: Vec<GpuMeshInput>,
    /// Materials (at least one: a default grey is added when the avatar has none).
    pub materials: Vec<GpuMaterialInput>,
    /// Number of images the materials may reference.
    pub image_count: usize,
    /// Joints that cast a contact shadow on the floor (feet, toes, hands,
    /// hips when the avatar declares them; else the lowest joints), with
    /// their bind-pose model-space positions (metres) and blob radius (metres).
    pub shadow_joints: Vec<(usize, Vec3, f32)>,
}

impl AvatarGpuInput {
    /// Converts `avatar`. Errors (naming the mesh) on a mesh whose arrays
    /// disagree, whose indices or joints are out of range, or whose palette
    /// would exceed [`MAX_PALETTE_JOINTS`].
    pub fn from_avatar(avatar: &Avatar) -> Result<Self> {
        let n_joints = avatar.skeleton.len();
        let mut materials: Vec<GpuMaterialInput> = avatar
            .materials
            .iter()
            .map(|m| GpuMaterialInput {
                base_color: m.base_color,
                image: m.base_color_image.filter(|&i| i < avatar.images.len()),
                alpha_mode: m.alpha_mode,
                double_sided: m.double_sided,
                toon: m.toon,
            })
            .collect();
        let default_material = materials.len();
        materials.push(GpuMaterialInput {
            base_color: [0.8, 0.8, 0.8, 1.0],
            image: None,
            alpha_mode: AlphaMode::Opaque,
            double_sided: false,
            toon: None,
        });
        let mut palettes: Vec<Vec<u32>> = Vec::new();
        let mut meshes = Vec::with_capacity(avatar.meshes.len());
        for (mi, mesh) in avatar.meshes.iter().enumerate() {
            let ctx = format!("render: mesh {mi} '{}'", mesh.name);
            let nv = mesh.positions.len();
            if mesh.normals.len() != nv || (!mesh.uvs.is_empty() && mesh.uvs.len() != nv) {
                return Err(Error::invalid(
                    ctx,
                    "positions, normals and uvs differ in length",
                ));
            }
            if mesh.indices.len() % 3 != 0 || mesh.indices.iter().any(|&i| i as usize >= nv) {
                return Err(Error::invalid(
                    ctx,
                    "index count not a multiple of 3 or index out of range",
                ));
            }
            // Skeleton joints used by the mesh, and per vertex (joints, weights) in skeleton indices.
            /// Up to four (skeleton joint, weight) influences of one vertex.
            type Influences = ([u32; 4], [f32; 4]);
            let (used, per_vertex): (Vec<u32>, Vec<Influences>) = match &mesh.binding {
                MeshBinding::Skinned { joints, weights } => {
                    if joints.len() != nv || weights.len() != nv {
                        return Err(Error::invalid(
                            ctx,
                            "skin joints/weights not one per vertex",
                        ));
                    }
                    let mut used = Vec::new();
                    let mut pv = Vec::with_capacity(nv);
                    for (j, w) in joints.iter().zip(weights) {
                        let mut jj = [0u32; 4];
                        let mut ww = [0f32; 4];
                        for k in 0..4 {
                            if w[k] != 0.0 {
                                if j[k] as usize >= n_joints {
                                    return Err(Error::invalid(
                                        ctx,
                                        format!(
                                            "skin joint {} out of range ({n_joints} joints)",
                                            j[k]
                                        ),
                                    ));
                                }
                                jj[k] = j[k] as u32;
                                ww[k] = w[k];
                                used.push(j[k] as u32);
                            }
                        }
                        pv.push((jj, ww));
                    }
                    used.sort_unstable();
                    used.dedup();
                    (used, pv)
                }
                MeshBinding::Rigid { joint } => {
                    if *joint >= n_joints {
                        return Err(Error::invalid(
                            ctx,
                            format!("rigid joint {joint} out of range ({n_joints} joints)"),
                        ));
                    }
                    (
                        vec![*joint as u32],
                        vec![([*joint as u32, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]); nv],
                    )
                }
                MeshBinding::Static => (Vec::new(), vec![([0; 4], [0.0; 4]); nv]),
            };
            if used.len() > MAX_PALETTE_JOINTS {
                return Err(Error::invalid(
                    ctx,
                    format!(
                        "uses {} joints; the renderer draws at most {MAX_PALETTE_JOINTS} per mesh",
                        used.len()
                    ),
                ));
            }
            let palette = match palettes.iter().position(|p| *p == used) {
                Some(p) => p,
                None => {
                    palettes.push(used.clone());
                    palettes.len() - 1
                }
            };
            let vertices = (0..nv)
                .map(|v| {
                    let (jj, ww) = per_vertex[v];
                    let mut slots = [0u16; 4];
                    for k in 0..4 {
                        if ww[k] != 0.0 {
                            // `used` is sorted and contains jj[k].
                            slots[k] = used.binary_search(&jj[k]).unwrap_or(0) as u16;
                        }
                    }
                    MeshVertex {
                        position: mesh.positions[v].to_array(),
                        normal: mesh.normals[v].to_array(),
                        uv: mesh.uvs.get(v).map_or([0.0; 2], |t| t.to_array()),
                        joints: slots,
                        weights: ww,
                    }
                })
                .collect();
            let anchor_joint = match &mesh.binding {
                MeshBinding::Skinned { weights, .. } => {
                    let mut total = vec![0.0f32; used.len()];
                    for (&(jj, ww), _) in per_vertex.iter().zip(weights) {
                        for k in 0..4 {
                            if ww[k] != 0.0 {
                                if let Ok(slot) = used.binary_search(&jj[k]) {
                                    total[slot] += ww[k];
                                }
                            }
                        }
                    }
                    (0..used.len())
                        .max_by(|&a, &b| total[a].total_cmp(&total[b]))
                        .map(|slot| used[slot] as usize)
                }
                MeshBinding::Rigid { joint } => Some(*joint),
                MeshBinding::Static => None,
            };
            let (lo, hi) = mesh.positions.iter().fold(
                (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), &p| (lo.min(p), hi.max(p)),
            );
            let centre_ms = if nv > 0 { 0.5 * (lo + hi) } else { Vec3::ZERO };
            let material = mesh
                .material
                .filter(|&m| m < default_material)
                .unwrap_or(default_material);
            meshes.push(GpuMeshInput {
                name: mesh.name.clone(),
                vertices,
                indices: mesh.indices.clone(),
                material,
                palette,
                centre_ms,
                anchor_joint,
            });
        }
        if palettes.is_empty() {
            palettes.push(Vec::new());
        }
        Ok(Self {
            joint_count: n_joints,
            palettes,
            meshes,
            materials,
            image_count: avatar.images.len(),
            shadow_joints: shadow_joints(avatar),
        })
    }
}

/// Contact-shadow casters: declared feet, toes, hands and hips; for an
/// avatar without humanoid hints, the two lowest joints in the bind pose.
fn shadow_joints(avatar: &Avatar) -> Vec<(usize, Vec3, f32)> {
    if avatar.skeleton.is_empty() {
        return Vec::new();
    }
    let rest = avatar.skeleton.rest_positions();
    let height = rest.iter().map(|p| p.y).fold(0.0f32, f32::max).max(0.5);
    let casters = [
        (HumanBone::Hips, 0.16),
        (HumanBone::LeftFoot, 0.07),
        (HumanBone::RightFoot, 0.07),
        (HumanBone::LeftToes, 0.05),
        (HumanBone::RightToes, 0.05),
        (HumanBone::LeftHand, 0.06),
        (HumanBone::RightHand, 0.06),
    ];
    let mut out: Vec<(usize, Vec3, f32)> = casters
        .iter()
        .filter_map(|&(bone, r)| {
            avatar
                .humanoid_hints
                .iter()
                .find(|(b, _)| *b == bone)
                .map(|&(_, j)| (j, rest[j], r * height / 1.7))
        })
        .filter(|&(j, _, _)| j < rest.len())
        .collect();
    if out.is_empty() {
        let mut order: Vec<usize> = (0..rest.len()).collect();
        order.sort_by(|&a, &b| rest[a].y.total_cmp(&rest[b].y));
        out = order
            .into_iter()
            .take(2)
            .map(|j| (j, rest[j], 0.08 * height / 1.7))
            .collect();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::{Material, Mesh};
    use crate::generate::{build_avatar, Morphology};

    #[test]
    fn generated_avatar_converts_with_one_palette() {
        let a = build_avatar(&Morphology::preset("ogre").unwrap(), "ogre");
        let g = AvatarGpuInput::from_avatar(&a).unwrap();
        assert_eq!(g.joint_count, a.skeleton.len());
        assert_eq!(g.meshes.len(), 1);
        assert_eq!(g.meshes[0].vertices.len(), a.meshes[0].positions.len());
        // Palette slots map back to the original skeleton joints with the same weights.
        let pal = &g.palettes[g.meshes[0].palette];
        let MeshBinding::Skinned { joints, weights } = &a.meshes[0].binding else {
            panic!()
        };
        for (v, (j, w)) in g.meshes[0].vertices.iter().zip(joints.iter().zip(weights)) {
            for k in 0..4 {
                assert_eq!(v.weights[k], w[k]);
                if w[k] != 0.0 {
                    assert_eq!(pal[v.joints[k] as usize], j[k] as u32);
                }
            }
        }
        // The anchor is the joint with the largest summed weight.
        let mut total = vec![0.0f32; a.skeleton.len()];
        for (j, w) in joints.iter().zip(weights) {
            for k in 0..4 {
                total[j[k] as usize] += w[k];
            }
        }
        let best = (0..total.len()).max_by(|&x, &y| total[x].total_cmp(&total[y]));
        assert_eq!(g.meshes[0].anchor_joint, best);
        // Feet, toes, hands and hips declared: 7 shadow casters.
        assert_eq!(g.shadow_joints.len(), 7);
    }

    fn one_triangle(binding: MeshBinding) -> Avatar {
        let mut a = build_avatar(&Morphology::preset("man").unwrap(), "man");
        a.meshes = vec![Mesh {
            name: "tri".into(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![Vec3::Z; 3],
            uvs: vec![],
            indices: vec![0, 1, 2],
            binding,
            material: None,
            regions: vec![],
        }];
        a.materials = vec![Material::default()];
        a
    }

    #[test]
    fn rigid_and_static_bindings() {
        let g =
            AvatarGpuInput::from_avatar(&one_triangle(MeshBinding::Rigid { joint: 7 })).unwrap();
        assert_eq!(g.palettes[g.meshes[0].palette], vec![7]);
        assert_eq!(g.meshes[0].anchor_joint, Some(7));
        // Bounding-box centre of (0,0,0), (1,0,0), (0,1,0).
        assert_eq!(g.meshes[0].centre_ms, Vec3::new(0.5, 0.5, 0.0));
        assert!(g.meshes[0]
            .vertices
            .iter()
            .all(|v| v.weights == [1.0, 0.0, 0.0, 0.0] && v.joints[0] == 0));
        // Mesh without material: the appended default one.
        assert_eq!(g.meshes[0].material, 1);
        let g = AvatarGpuInput::from_avatar(&one_triangle(MeshBinding::Static)).unwrap();
        assert!(g.meshes[0].vertices.iter().all(|v| v.weights == [0.0; 4]));
        assert_eq!(g.meshes[0].anchor_joint, None);
    }

    #[test]
    fn bad_meshes_are_errors() {
        let e = AvatarGpuInput::from_avatar(&one_triangle(MeshBinding::Rigid { joint: 9999 }))
            .unwrap_err();
        assert!(
            e.to_string().contains("tri") && e.to_string().contains("9999"),
            "{e}"
        );
        let mut a = one_triangle(MeshBinding::Static);
        a.meshes[0].indices = vec![0, 1, 3];
        assert!(AvatarGpuInput::from_avatar(&a).is_err());
        let mut a = one_triangle(MeshBinding::Skinned {
            joints: vec![[0; 4]; 2],
            weights: vec![[1.0, 0.0, 0.0, 0.0]; 2],
        });
        assert!(AvatarGpuInput::from_avatar(&a).is_err());
        a.meshes[0].binding = MeshBinding::Skinned {
            joints: vec![[0; 4]; 3],
            weights: vec![[1.0, 0.0, 0.0, 0.0]; 3],
        };
        assert!(AvatarGpuInput::from_avatar(&a).is_ok());
    }

    #[test]
    fn too_many_joints_in_one_mesh_is_an_error() {
        // 300 joints each weighting one vertex: palette of 300 > 256.
        let mut a = one_triangle(MeshBinding::Static);
        let n = 300;
        let sk = &mut a.skeleton;
        let extra: Vec<_> = (sk.len()..n).collect();
        for i in extra {
            sk.names.push(format!("extra{i}"));
            sk.parents.push(Some(0));
            sk.rest_local.push(crate::Transform::default());
        }
        let m = &mut a.meshes[0];
        m.positions = (0..n).map(|i| Vec3::splat(i as f32)).collect();
        m.normals = vec![Vec3::Z; n];
        m.indices = (0..(n as u32 / 3) * 3).collect();
        m.binding = MeshBinding::Skinned {
            joints: (0..n).map(|i| [i as u16, 0, 0, 0]).collect(),
            weights: vec![[1.0, 0.0, 0.0, 0.0]; n],
        };
        let e = AvatarGpuInput::from_avatar(&a).unwrap_err();
        assert!(e.to_string().contains("300 joints"), "{e}");
    }
}

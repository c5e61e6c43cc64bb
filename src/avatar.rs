//! [`Avatar`]: a rigged character read from glTF / GLB / VRM (or generated):
//! its skeleton in the bind pose, its meshes already in model space, its
//! materials and images (kept encoded: the core never decodes pixels).

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::Warning;
use crate::skeleton::{HumanBone, Skeleton};
use crate::take::{SourceFormat, Take};

/// How a mesh follows the skeleton.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum MeshBinding {
    /// Linear blend skinning: per vertex four skeleton joint indices and weights
    /// (weights sum to 1; unused slots have weight 0).
    Skinned {
        /// Skeleton joint indices (into [`Avatar::skeleton`]), one set per vertex.
        joints: Vec<[u16; 4]>,
        /// Weights, one set per vertex, normalised to sum 1.
        weights: Vec<[f32; 4]>,
    },
    /// The mesh moves rigidly with one joint (robots, props attached to a bone node).
    Rigid {
        /// The skeleton joint the mesh is attached to.
        joint: usize,
    },
    /// The mesh does not move with any joint (attached to the scene root).
    Static,
}

/// How a material's alpha is used (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum AlphaMode {
    /// Fully opaque.
    Opaque,
    /// Discard fragments whose alpha is below the cutoff.
    Mask {
        /// Alpha cutoff (glTF default 0.5).
        cutoff: f32,
    },
    /// Alpha blending.
    Blend,
}

/// MToon's toon shading, reduced to what the renderer approximates (VRM 1.0
/// `VRMC_materials_mtoon` terms; VRM 0.x properties are migrated to them).
///
/// Shading of a lit point with unit normal `n` and light direction `l`:
/// `s = linearstep(−1 + toony, 1 − toony, n·l + shift)`, colour
/// `mix(shade_color · base_texture, base, s)` (MToon 1.0 "Lighting").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Toon {
    /// `shadeColorFactor`: linear RGB of the shaded side.
    pub shade_color: [f32; 3],
    /// `shadingShiftFactor`, added to `n·l` (−1..1; 0 = boundary at the terminator).
    pub shading_shift: f32,
    /// `shadingToonyFactor`, 0..1 (1 = a hard step, 0 = smooth over −1..1).
    pub shading_toony: f32,
}

impl Default for Toon {
    /// The MToon 1.0 defaults: black shade, shift 0, toony 0.9.
    fn default() -> Self {
        Self {
            shade_color: [0.0; 3],
            shading_shift: 0.0,
            shading_toony: 0.9,
        }
    }
}

/// A material, reduced to what the renderer uses (MToon is approximated by its
/// base colour, texture and [`Toon`] shading terms).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Name in the file.
    pub name: String,
    /// Linear RGBA base colour factor.
    pub base_color: [f32; 4],
    /// Index into [`Avatar::images`] of the base-colour texture.
    pub base_color_image: Option<usize>,
    /// Alpha mode.
    pub alpha_mode: AlphaMode,
    /// Whether back faces are drawn.
    pub double_sided: bool,
    /// MToon shading terms when the file declares an MToon material (VRM),
    /// `None` for plain glTF materials.
    #[serde(default)]
    pub toon: Option<Toon>,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            name: String::new(),
            base_color: [0.8, 0.8, 0.8, 1.0],
            base_color_image: None,
            alpha_mode: AlphaMode::Opaque,
            double_sided: false,
            toon: None,
        }
    }
}

/// An encoded image (PNG, JPEG…) as stored in the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// MIME type, e.g. `image/png`.
    pub mime: String,
    /// The encoded bytes.
    pub bytes: Vec<u8>,
}

/// One triangle mesh (one glTF primitive) in the avatar's bind pose.
///
/// Invariants: `positions`, `normals` (and `uvs`, when not empty) have one
/// entry per vertex; `indices.len()` is a multiple of 3 and every index is in
/// range; a [`MeshBinding::Skinned`] binding has one entry per vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    /// Name (mesh name, or node name when the mesh has none).
    pub name: String,
    /// Bind-pose vertex positions in model space, metres.
    pub positions: Vec<Vec3>,
    /// Bind-pose unit normals in model space.
    pub normals: Vec<Vec3>,
    /// Texture coordinates (`TEXCOORD_0`), empty if absent.
    pub uvs: Vec<Vec2>,
    /// Triangle list.
    pub indices: Vec<u32>,
    /// How the mesh follows the skeleton.
    pub binding: MeshBinding,
    /// Index into [`Avatar::materials`].
    pub material: Option<usize>,
    /// Anatomical region of each vertex (see [`crate::generate`]), empty
    /// when the file carries none (any real asset).
    pub regions: Vec<u16>,
}

/// A rigged character.
///
/// Skinning convention: a vertex `v` (model space, bind pose) of a skinned mesh
/// moves to `Σ_k w_k · world_from_joint_k(pose) · rest_world(joint_k)⁻¹ · v`;
/// the bind pose *is* the skeleton's rest pose (readers take it from the
/// inverse bind matrices), so no separate inverse bind matrices are stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Avatar {
    /// Name (VRM meta name, else the file stem).
    pub name: String,
    /// File format.
    pub format: SourceFormat,
    /// The skeleton in its bind pose, model space (metres, +Y up, as in the file).
    pub skeleton: Skeleton,
    /// For each skeleton joint, the glTF node index it came from (writers use it).
    pub node_of_joint: Vec<usize>,
    /// Meshes in the bind pose.
    pub meshes: Vec<Mesh>,
    /// Materials referenced by meshes.
    pub materials: Vec<Material>,
    /// Encoded images referenced by materials.
    pub images: Vec<Image>,
    /// Humanoid bones declared by the file (VRM extensions): bone → joint index.
    pub humanoid_hints: Vec<(HumanBone, usize)>,
    /// Animations stored in the file, on this skeleton.
    pub animations: Vec<Take>,
    /// Repairs and oddities found while reading.
    pub warnings: Vec<Warning>,
    /// First-person settings (VRM `firstPerson` / `lookAt`); the default
    /// (every mesh [`FirstPersonFlag::Auto`], no eye point) for files that
    /// declare none.
    #[serde(default)]
    pub first_person: FirstPerson,
}

/// How a mesh shows in first and third person (VRM 1.0
/// `firstPerson.meshAnnotations[].type`, VRM 0.x `firstPersonFlag`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FirstPersonFlag {
    /// Drawn in both views, but in first person without the triangles
    /// skinned mainly to the head (what VRM calls `auto`; the default for a
    /// mesh with no annotation).
    #[default]
    Auto,
    /// Drawn whole in both views.
    Both,
    /// Only in third person (a mirror, the page): hidden in first person.
    ThirdPersonOnly,
    /// Only in first person: hidden in third person.
    FirstPersonOnly,
}

impl FirstPersonFlag {
    /// Parses a VRM 1.0 type (`auto`, `both`, `thirdPersonOnly`,
    /// `firstPersonOnly`) or a VRM 0.x flag (`Auto`, `Both`,
    /// `ThirdPersonOnly`, `FirstPersonOnly`); `None` for anything else.
    pub fn from_vrm(name: &str) -> Option<Self> {
        match name {
            "auto" | "Auto" => Some(Self::Auto),
            "both" | "Both" => Some(Self::Both),
            "thirdPersonOnly" | "ThirdPersonOnly" => Some(Self::ThirdPersonOnly),
            "firstPersonOnly" | "FirstPersonOnly" => Some(Self::FirstPersonOnly),
            _ => None,
        }
    }
}

/// What a first-person view of an avatar needs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FirstPerson {
    /// One flag per entry of [`Avatar::meshes`]; empty means every mesh is
    /// [`FirstPersonFlag::Auto`]. Use [`FirstPerson::flag`].
    pub mesh_flags: Vec<FirstPersonFlag>,
    /// The point between the eyes in the bind pose, as the skeleton joint
    /// it moves with and its model-space position (metres): VRM 1.0
    /// `lookAt.offsetFromHeadBone` on the head bone, VRM 0.x
    /// `firstPerson.firstPersonBone` + `firstPersonBoneOffset` (z negated:
    /// 0.x offsets are stored in Unity axes). `None` when the file declares
    /// neither (see `geometry::first_person::eye_point`).
    pub eye: Option<(usize, Vec3)>,
}

impl FirstPerson {
    /// The flag of mesh `i` ([`FirstPersonFlag::Auto`] when not annotated).
    pub fn flag(&self, i: usize) -> FirstPersonFlag {
        self.mesh_flags.get(i).copied().unwrap_or_default()
    }
}

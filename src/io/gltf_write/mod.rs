//! Writers for glTF 2.0 binary output: avatars as GLB (optionally VRM 1.0)
//! and takes as VRM Animation 1.0 (`.vrma`).
//!
//! The JSON is built with `serde_json` and the GLB container is written here
//! (module `bin`): 12-byte header, JSON chunk padded with spaces, BIN chunk
//! padded with zeros, every buffer view on a 4-byte boundary.
//!
//! # What [`write_glb`] writes
//! - Nodes `0..n` are the skeleton's joints in skeleton order, each with its
//!   rest `parent_from_joint` as node TRS (rotation normalised); roots are
//!   scene nodes. [`Avatar::node_of_joint`](crate::Avatar::node_of_joint) is not used: nodes are renumbered.
//! - One skin over all joints; its inverse bind matrices are the inverses of
//!   the rest world transforms, so `IBM_j · world_rest_j = I`.
//! - One glTF mesh (one triangle primitive) per [`Mesh`](crate::avatar::Mesh):
//!   `POSITION` (with min/max), `NORMAL`, `TEXCOORD_0` (when present),
//!   `JOINTS_0` (u16) / `WEIGHTS_0` (f32) for skinned meshes, `_REGION` (u16
//!   scalar, one view with `byteStride` 4 since glTF aligns every vertex
//!   attribute element to 4 bytes) when the mesh has regions, and u32
//!   indices. Skinned and static meshes hang from the scene root; a rigid
//!   mesh is a child node of its joint with positions and normals converted
//!   into that joint's rest frame.
//! - Materials (base colour factor and texture, alpha mode, double-sided;
//!   metallic 0, roughness 1), images embedded in the BIN chunk with their
//!   MIME type (PNG or JPEG, the two core glTF allows), textures referencing them.
//! - With [`GlbOptions::vrm1_humanoid`] or non-empty `humanoid_hints`, the
//!   `VRMC_vrm` extension: `specVersion` `"1.0"`, `meta` (name, authors,
//!   licenseUrl, and the licence fields at the spec's most restrictive
//!   defaults, written out), `humanoid.humanBones.{bone}.node`. The
//!   humanoid must follow VRM 1.0's rules (all 15 required bones, each bone
//!   below its humanoid parent, `upperChest` only with `chest`, outer finger
//!   segments only with inner ones), or writing fails. The writer does not rotate the model:
//!   VRM 1.0 expects it to face +Z and its rest pose to be the VRM T-pose.
//! - An optional [`AvatarAnimation`]: one animation, one shared time input
//!   (with min/max), LINEAR rotation channels for the joints whose rotation
//!   differs from the rest in some frame, and a translation channel on joint 0.
//!
//! # VRM Animation (what the spec and the files say, and what [`write_vrma`] does)
//! From `vrm-c/vrm-specification`, `specification/VRMC_vrm_animation-1.0`
//! (README, `how_to_transform_human_pose.md`) and the two VRMA files in the
//! shared data (three-vrm's `idle_loop.vrma` and `test.vrma`, both
//! `specVersion` `"1.0"`):
//! - The extension sits at the glTF root: `specVersion` (required; `"1.0"`,
//!   older drafts wrote `"1.0-draft"`) and `humanoid.humanBones` (required),
//!   mapping VRM 1.0 bone names to `{ "node": index }`. Bones VRM requires
//!   are required here too. `leftEye` / `rightEye` may not appear (gaze is
//!   `lookAt`'s job), so the writer leaves them out.
//! - The animation data is core glTF animation; readers use the first
//!   animation. Humanoid channels may not scale, and only `hips` may translate.
//! - The rest pose *is* the node TRS (no animation applied), and the humanoid
//!   nodes in that rest pose must follow the VRM T-pose. Rest rotations need
//!   not be identity (VRM 1.0 dropped VRM 0.x's no-rotation rule; `test.vrma`
//!   has rotated rests): players convert each bone's local rotation through
//!   the rest world rotations (`W · L⁻¹ · local · W⁻¹`, three-vrm and UniVRM
//!   do this), and three-vrm scales the hips translation by the ratio of the
//!   model's hips height to the VRMA's rest hips height.
//! - So [`write_vrma`] writes the take's rest as node TRS **as is**: the
//!   caller must pass a take whose rest is a T-pose (normalise an A-pose rest
//!   first), or players will misread every rotation.
//! - Nodes: the mapped joints and all their ancestors (so the hierarchy and
//!   rest world transforms stay exact), in skeleton order. Channels: a
//!   rotation for every mapped bone, and a translation for `hips`. Joints
//!   above `hips` get no channels: their motion is folded into `hips`
//!   (`hips_local = rest_world(parent)⁻¹ · world(hips)`), which keeps every
//!   world transform below `hips` exact. Unmapped joints between mapped bones
//!   (twist bones…) get a rotation channel only when they move; three-vrm
//!   ignores those channels, so their motion is lost there. three-vrm also
//!   takes a bone's parent frame from its *humanoid* parent bone's rest world
//!   rotation, so such joints should have identity rest rotations.
//!
//! # Checked outside `cargo test`
//! `tests/external/check_gltf_write.mjs` (how to run it is in its header)
//! runs the Khronos glTF validator on the files the integration tests write
//! (no errors, no warnings: only "unsupported extension" and "empty node"
//! infos) and loads them with three-vrm 3.5: the VRM opens as VRM 1.0, and a
//! VRMA bone's normalised rotation equals the spec's `W · L⁻¹ · local · W⁻¹`.

mod anim;
mod bin;
mod glb;
mod humanoid;
mod vrma;

pub use glb::write_glb;
pub use vrma::write_vrma;

use crate::skeleton::{HumanoidMap, Pose};

/// Options for [`write_glb`].
#[derive(Clone, Debug)]
pub struct GlbOptions<'a> {
    /// Humanoid map (on the avatar's skeleton) to write as the `VRMC_vrm` 1.0
    /// extension. `None`: use [`Avatar::humanoid_hints`](crate::Avatar::humanoid_hints)
    /// when not empty, else write plain glTF.
    pub vrm1_humanoid: Option<&'a HumanoidMap>,
    /// VRM `meta.authors` (at least one when VRM is written). Default `["selftouch"]`.
    pub authors: Vec<String>,
    /// VRM `meta.licenseUrl`. Default the VRM Public License 1.0, `https://vrm.dev/licenses/1.0/`.
    pub license_url: String,
}

impl Default for GlbOptions<'_> {
    fn default() -> Self {
        Self {
            vrm1_humanoid: None,
            authors: vec!["selftouch".into()],
            license_url: "https://vrm.dev/licenses/1.0/".into(),
        }
    }
}

/// A motion on an avatar's own skeleton, to embed in a GLB.
///
/// Invariants checked by [`write_glb`]: at least one frame, `frame_time_s > 0`,
/// every pose has one finite, non-zero rotation per joint of
/// `avatar.skeleton` and a finite root translation.
#[derive(Clone, Debug, PartialEq)]
pub struct AvatarAnimation {
    /// Animation name in the file.
    pub name: String,
    /// Seconds between frames; frame `f` is keyed at `f · frame_time_s`.
    pub frame_time_s: f32,
    /// Poses on `avatar.skeleton`, in order.
    pub frames: Vec<Pose>,
}

/// The `asset` object every file carries.
fn asset() -> serde_json::Value {
    serde_json::json!({ "version": "2.0", "generator": concat!("selftouch ", env!("CARGO_PKG_VERSION")) })
}

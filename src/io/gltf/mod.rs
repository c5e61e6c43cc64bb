//! glTF 2.0 / GLB / VRM 0.x / VRM 1.0 / VRM Animation reader.
//!
//! [`read_avatar`] turns a file into an [`Avatar`] in its bind pose (skeleton
//! from the skins' inverse bind matrices, meshes in model space, materials,
//! encoded images, VRM humanoid hints, animations as takes); [`read_take`]
//! returns a file's animations; [`detect_format`] tells the flavours apart.
//!
//! The `gltf` crate (without its `import` feature) parses and validates the
//! JSON; this module resolves buffers itself (GLB binary chunk, `data:`
//! base64 URIs, files relative to an optional base directory) and decodes
//! accessors with checked arithmetic, so malformed input gives an [`Error`]
//! naming the node, mesh or accessor and never a panic.
//!
//! What the `gltf` crate 1.4 does on malformed input, and why it is kept at
//! arm's length: `Glb::from_slice` subtracts 12 from the declared length
//! unchecked (a length below 12 panics in debug builds), so GLB is split
//! here; the validation hook for primitives indexes the POSITION accessor
//! without a bounds check (an out-of-range index panics), so that is checked
//! before validation; validation does not check animation channel target
//! nodes, so those (and, defensively, skin joints) are checked here; and its accessor reader subtracts 1
//! from the count and slices unchecked, so accessors are decoded in
//! `read.rs`. Required extensions are checked before the crate sees them.
//!
//! Facing: VRM 0.x models face −Z and VRM 1.0 models +Z; the data is kept as
//! in the file and `Avatar::format` records the version, which the mapping
//! code uses.

mod anim;
mod mesh;
mod read;
mod skin;
mod vrm;

use std::path::Path;

use ::gltf::json;
use serde_json::Value;

pub use anim::Sampler;
pub use vrm::vrm0_bone;

use crate::avatar::Avatar;
use crate::error::{Error, Result, Warning};
use crate::take::{SourceFormat, Take};

/// Required extensions this reader can honour: they change only material
/// appearance, which selftouch approximates anyway, or are VRM's own.
const TOLERATED_REQUIRED: &[&str] = &[
    "KHR_materials_unlit",
    "KHR_texture_transform",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    "VRMC_materials_mtoon",
    "VRMC_vrm",
    "VRMC_springBone",
    "VRMC_node_constraint",
    "VRMC_vrm_animation",
    "VRM",
];

/// The format of `bytes`, from the GLB magic and the root extensions
/// (`VRMC_vrm_animation` → VRMA, `VRMC_vrm` → VRM 1.0, `VRM` → VRM 0.x, else
/// GLB or glTF). `None` if the bytes are neither GLB nor a JSON object.
pub fn detect_format(bytes: &[u8]) -> Option<SourceFormat> {
    let c = read::split_container(bytes).ok()?;
    let raw: Value = serde_json::from_slice(c.json).ok()?;
    if !raw.is_object() {
        return None;
    }
    Some(vrm::vrm_format(&raw).unwrap_or(if c.is_glb {
        SourceFormat::Glb
    } else {
        SourceFormat::Gltf
    }))
}

/// A parsed, validated document with its resolved buffers.
struct Doc {
    raw: Value,
    root: json::Root,
    buffers: Vec<Vec<u8>>,
    format: SourceFormat,
}

/// Fills in fields the glTF 2.0 schema makes optional but gltf-json 1.4
/// requires, before parsing: `scenes[i].nodes` (a scene without nodes is
/// valid glTF: `{"asset":{"version":"2.0"},"scenes":[{}]}`) becomes `[]`.
fn fill_optional_fields(raw: &mut Value) {
    if let Some(scenes) = raw.get_mut("scenes").and_then(Value::as_array_mut) {
        for scene in scenes.iter_mut().filter_map(Value::as_object_mut) {
            scene
                .entry("nodes")
                .or_insert_with(|| Value::Array(Vec::new()));
        }
    }
}

fn parse(bytes: &[u8], base_dir: Option<&Path>, warnings: &mut Vec<Warning>) -> Result<Doc> {
    let c = read::split_container(bytes)?;
    let raw: Value =
        serde_json::from_slice(c.json).map_err(|e| Error::parse("glTF JSON", e.to_string()))?;
    if !raw.is_object() {
        return Err(Error::parse(
            "glTF JSON",
            "the document is not a JSON object",
        ));
    }
    let mut raw = raw;
    fill_optional_fields(&mut raw);
    let mut root: json::Root = serde_json::from_value(raw.clone())
        .map_err(|e| Error::parse("glTF JSON", e.to_string()))?;
    for (i, ext) in root.extensions_required.iter().enumerate() {
        if !TOLERATED_REQUIRED.contains(&ext.as_str()) {
            return Err(Error::unsupported(
                format!("glTF extensionsRequired[{i}]"),
                format!("the file requires the extension '{ext}', which selftouch cannot decode"),
            ));
        }
    }
    let used_unknown: Vec<&str> = root
        .extensions_used
        .iter()
        .map(String::as_str)
        .filter(|e| !TOLERATED_REQUIRED.contains(e))
        .collect();
    if !used_unknown.is_empty() {
        warnings.push(Warning::new(
            "glTF extensionsUsed",
            format!("extensions ignored: {}", used_unknown.join(", ")),
        ));
    }
    // The extensions were checked above; the crate itself knows none of them.
    root.extensions_required.clear();
    // gltf-json 1.4's validation indexes the POSITION accessor without a
    // bounds check (it would panic): check it first.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (sem, acc) in &prim.attributes {
                if acc.value() >= root.accessors.len() {
                    return Err(Error::invalid(
                        format!("glTF mesh {m} primitive {p} attribute {sem:?}"),
                        format!(
                            "accessor {} is out of range ({} accessors)",
                            acc.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    let doc = ::gltf::Document::from_json(root).map_err(|e| match e {
        ::gltf::Error::Validation(errs) => {
            let (path, err) = &errs[0];
            Error::invalid(
                format!("glTF {}", path),
                format!(
                    "{err}{}",
                    if errs.len() > 1 {
                        format!(" (and {} more problems)", errs.len() - 1)
                    } else {
                        String::new()
                    }
                ),
            )
        }
        other => Error::parse("glTF JSON", other.to_string()),
    })?;
    let root = doc.into_json();
    let buffers = read::resolve_buffers(&root, c.bin, base_dir)?;
    let format = vrm::vrm_format(&raw).unwrap_or(if c.is_glb {
        SourceFormat::Glb
    } else {
        SourceFormat::Gltf
    });
    Ok(Doc {
        raw,
        root,
        buffers,
        format,
    })
}

/// Reads an avatar from glTF / GLB / VRM / VRMA bytes.
///
/// `base_dir` is where relative buffer and image URIs are looked up (`None`:
/// only embedded data is allowed; unresolvable images become warnings,
/// unresolvable buffers errors). `name` is used when the file has no VRM meta
/// name (typically the file stem).
///
/// Every field of [`Avatar`] is filled: the skeleton in the bind pose (see
/// `skin.rs`: joints are all skins' joints, the VRM humanoid nodes and their
/// ancestors), meshes in model space in the bind pose with normalised,
/// repaired weights, materials, encoded images (same indices as the file's
/// images), humanoid hints, and one take per animation.
///
/// Errors: [`crate::ErrorKind::Unsupported`] for a required extension it
/// cannot decode (named); `Parse`/`Invalid` for malformed data, naming the
/// node, mesh, skin or accessor.
pub fn read_avatar(bytes: &[u8], base_dir: Option<&Path>, name: &str) -> Result<Avatar> {
    let mut warnings = Vec::new();
    let d = parse(bytes, base_dir, &mut warnings)?;
    let hier = skin::hierarchy(&d.root)?;
    let humanoid_nodes = vrm::humanoid_nodes(&d.raw, d.root.nodes.len(), &mut warnings)?;
    let info = skin::build_skeleton(&d.root, &d.buffers, &hier, &humanoid_nodes, &mut warnings)?;
    let humanoid_hints: Vec<_> = humanoid_nodes
        .iter()
        .filter_map(|&(b, node)| info.joint_of_node[node].map(|j| (b, j)))
        .collect();
    let mctx = mesh::MeshCtx {
        root: &d.root,
        buffers: &d.buffers,
        h: &hier,
        info: &info,
    };
    let (meshes, mesh_nodes) = mesh::read_meshes(&mctx, &mut warnings)?;
    let first_person = vrm::first_person(
        &d.raw,
        &d.root,
        &mesh_nodes,
        &info.joint_of_node,
        &info.skeleton,
        &humanoid_hints,
        &mut warnings,
    );
    let materials = mesh::read_materials(&d.root, &d.raw, &mut warnings);
    let images = read::read_images(&d.root, &d.buffers, base_dir, &mut warnings);
    let actx = anim::AnimCtx {
        root: &d.root,
        buffers: &d.buffers,
        info: &info,
        hints: &humanoid_hints,
        format: d.format,
        file_name: name,
    };
    let animations = anim::read_takes(&actx)?;
    Ok(Avatar {
        name: vrm::meta_name(&d.raw).unwrap_or_else(|| name.to_string()),
        format: d.format,
        skeleton: info.skeleton,
        node_of_joint: info.node_of_joint,
        meshes,
        materials,
        images,
        humanoid_hints,
        animations,
        warnings,
        first_person,
    })
}

/// Reads the animations of a file as takes: a VRMA's one animation (with the
/// humanoid hints of `VRMC_vrm_animation`, format [`SourceFormat::Vrma`]),
/// or one take per animation of a glTF / GLB / VRM file, all on the skeleton
/// [`read_avatar`] builds. Warnings from reading the file are added to each
/// take's own.
///
/// Errors as [`read_avatar`], and [`crate::ErrorKind::Invalid`] when the file
/// has no animation.
pub fn read_take(bytes: &[u8], base_dir: Option<&Path>, name: &str) -> Result<Vec<Take>> {
    let avatar = read_avatar(bytes, base_dir, name)?;
    if avatar.animations.is_empty() {
        return Err(Error::invalid(
            format!("glTF file '{name}'"),
            "has no animations",
        ));
    }
    let mut takes = avatar.animations;
    for t in &mut takes {
        let mut w = avatar.warnings.clone();
        w.append(&mut t.warnings);
        t.warnings = w;
    }
    Ok(takes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::MeshBinding;
    use base64::Engine as _;
    use glam::{Quat, Vec3};

    /// A two-node glTF: `root` (at y = 1, carrying a triangle whose third
    /// vertex comes from a sparse accessor) and `child` (animated by a STEP
    /// rotation sampler keyed at 0 s and 1 s).
    fn tiny_gltf() -> serde_json::Value {
        let mut b: Vec<u8> = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            b.extend(v.to_le_bytes()); // 0..36 base positions
        }
        b.extend(2u16.to_le_bytes()); // 36..38 sparse index
        b.extend([0, 0]);
        for v in [0.0f32, 0.0, 5.0] {
            b.extend(v.to_le_bytes()); // 40..52 sparse value
        }
        for v in [0.0f32, 1.0] {
            b.extend(v.to_le_bytes()); // 52..60 key times
        }
        let h = std::f32::consts::FRAC_1_SQRT_2;
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, h, h] {
            b.extend(v.to_le_bytes()); // 60..92 key rotations
        }
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&b)
        );
        serde_json::json!({
            "asset": {"version": "2.0"},
            "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [
                {"name": "root", "mesh": 0, "translation": [0.0, 1.0, 0.0], "children": [1]},
                {"name": "child", "translation": [1.0, 0.0, 0.0]}
            ],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "buffers": [{"byteLength": b.len(), "uri": uri}],
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": 36},
                {"buffer": 0, "byteOffset": 36, "byteLength": 2},
                {"buffer": 0, "byteOffset": 40, "byteLength": 12},
                {"buffer": 0, "byteOffset": 52, "byteLength": 8},
                {"buffer": 0, "byteOffset": 60, "byteLength": 32}
            ],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 5.0],
                 "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 2}}},
                {"bufferView": 3, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
                {"bufferView": 4, "componentType": 5126, "count": 2, "type": "VEC4"}
            ],
            "animations": [{"name": "turn", "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}],
                            "samplers": [{"input": 1, "output": 2, "interpolation": "STEP"}]}]
        })
    }

    #[test]
    fn tiny_file_end_to_end() {
        let bytes = serde_json::to_vec(&tiny_gltf()).unwrap();
        assert_eq!(detect_format(&bytes), Some(SourceFormat::Gltf));
        let a = read_avatar(&bytes, None, "tiny").unwrap();
        assert_eq!(a.name, "tiny");
        assert_eq!(a.skeleton.names, vec!["root", "child"]);
        assert_eq!(a.node_of_joint, vec![0, 1]);
        let m = &a.meshes[0];
        assert_eq!(m.binding, MeshBinding::Rigid { joint: 0 });
        // Node transform (+1 in y) applied; vertex 2 replaced by the sparse value (0, 0, 5).
        assert_eq!(
            m.positions,
            vec![
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 5.0)
            ]
        );
        assert_eq!(m.indices, vec![0, 1, 2], "indices generated");
        // (1,0,0) × (0,0,5) = (0,−5,0): the computed normal is −Y.
        assert!(m.normals.iter().all(|n| n.abs_diff_eq(-Vec3::Y, 1e-6)));
        let t = &a.animations[0];
        assert_eq!(t.name, "turn");
        // Keys 1 s apart → 30 Hz, 31 frames; STEP holds key 0 until 1 s.
        assert_eq!(t.frames.len(), 31);
        assert_eq!(t.frames[29].local_rotations[1], Quat::IDENTITY);
        assert!(t.frames[30].local_rotations[1]
            .abs_diff_eq(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2), 1e-6));
    }

    #[test]
    fn a_scene_without_nodes_is_read() {
        // The schema makes `scenes[i].nodes` optional; gltf-json requires it.
        let e = read_avatar(
            br#"{"asset":{"version":"2.0"},"scenes":[{}]}"#,
            None,
            "empty",
        )
        .unwrap_err();
        assert!(!e.to_string().contains("missing field"), "{e}");
        // With nodes in the file but none listed by the scene, the nodes are
        // read as when the scene lists them.
        let mut j = tiny_gltf();
        j["scenes"] = serde_json::json!([{}]);
        let a = read_avatar(&serde_json::to_vec(&j).unwrap(), None, "tiny").unwrap();
        let b = read_avatar(&serde_json::to_vec(&tiny_gltf()).unwrap(), None, "tiny").unwrap();
        assert_eq!(a.skeleton, b.skeleton);
        assert_eq!(a.meshes[0].positions, b.meshes[0].positions);
    }

    #[test]
    fn trunk_translation_folds_into_the_root() {
        // Root rotated 90° about Y; the child (the unbranched trunk) gets a STEP
        // translation channel: (0,0,0) from 0 s, (1,0,0) (its rest offset) from 1 s.
        // Frame 0: the displacement −X, rotated by Ry(90°) to +Z, moves the root
        // from (0,1,0) to (0,1,1), so the child lands at root_rest · (0,0,0) = (0,1,0).
        let mut j = tiny_gltf();
        j["nodes"][0]["rotation"] = serde_json::json!([
            0.0,
            std::f32::consts::FRAC_1_SQRT_2,
            0.0,
            std::f32::consts::FRAC_1_SQRT_2
        ]);
        j["accessors"][2]["type"] = serde_json::json!("VEC3");
        j["animations"][0]["channels"][0]["target"]["path"] = serde_json::json!("translation");
        let a = read_avatar(&serde_json::to_vec(&j).unwrap(), None, "t").unwrap();
        let t = &a.animations[0];
        assert!(t.warnings.is_empty(), "{:?}", t.warnings);
        assert!(
            t.frames[0]
                .root_translation
                .abs_diff_eq(Vec3::new(0.0, 1.0, 1.0), 1e-6),
            "{:?}",
            t.frames[0].root_translation
        );
        let mut w = vec![glam::Affine3A::IDENTITY; 2];
        a.skeleton.world_transforms(&t.frames[0], &mut w);
        assert!(Vec3::from(w[1].translation).abs_diff_eq(Vec3::new(0.0, 1.0, 0.0), 1e-6));
        assert!(
            t.frames[30].root_translation.abs_diff_eq(Vec3::Y, 1e-6),
            "back at rest from 1 s"
        );
    }

    #[test]
    fn tiny_file_errors_name_where() {
        let mut j = tiny_gltf();
        j["buffers"][0]["uri"] = serde_json::json!("tiny.bin");
        let e = read_avatar(&serde_json::to_vec(&j).unwrap(), None, "t").unwrap_err();
        assert!(
            e.to_string().contains("buffer 0") && e.to_string().contains("tiny.bin"),
            "{e}"
        );
        let mut j = tiny_gltf();
        j["accessors"][0]["sparse"]["indices"]["byteOffset"] = serde_json::json!(0);
        j["accessors"][0]["sparse"]["count"] = serde_json::json!(5);
        let e = read_avatar(&serde_json::to_vec(&j).unwrap(), None, "t").unwrap_err();
        assert!(e.to_string().contains("accessor 0"), "{e}");
        let mut j = tiny_gltf();
        j["nodes"][1]["children"] = serde_json::json!([0]);
        assert!(
            read_avatar(&serde_json::to_vec(&j).unwrap(), None, "t").is_err(),
            "cycle"
        );
        let mut j = tiny_gltf();
        j["nodes"][0]["matrix"] =
            serde_json::json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
        j["nodes"][0]["translation"] = serde_json::Value::Null;
        j["animations"][0]["channels"][0]["target"]["node"] = serde_json::json!(7);
        let e = read_avatar(&serde_json::to_vec(&j).unwrap(), None, "t").unwrap_err();
        assert!(e.to_string().contains("animation 0 channel 0"), "{e}");
        let mut j = tiny_gltf();
        j["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
        let e = read_avatar(&serde_json::to_vec(&j).unwrap(), None, "t").unwrap_err();
        assert_eq!(e.kind, crate::ErrorKind::Unsupported);
    }
}

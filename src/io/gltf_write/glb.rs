//! [`write_glb`]: an [`Avatar`] (and optionally one animation) as GLB / VRM 1.0.

use glam::{Mat4, Vec3};
use serde_json::{json, Value};

use super::anim::{
    check_frames, continuous_unit, frame_times, node_trs, push_channel, same_rotation,
};
use super::bin::{pack_glb, BinBuilder, ARRAY_BUFFER};
use super::humanoid::check_humanoid;
use super::{asset, AvatarAnimation, GlbOptions};
use crate::avatar::{AlphaMode, Avatar, Mesh, MeshBinding};
use crate::error::{Error, Result};
use crate::skeleton::HumanBone;

/// Writes `avatar` (and `animation`, if any) as a GLB file; with a humanoid
/// (from `opts.vrm1_humanoid`, else `avatar.humanoid_hints`) it is a VRM 1.0
/// file. See the [module docs](super) for the exact layout.
///
/// Repairs that keep the file valid glTF: a zero-length normal is written as
/// +Y and other normals are renormalised (glTF requires unit normals); skin
/// weights are renormalised to sum 1 and zero-weight joint slots written as
/// joint 0 (glTF requires both). Takes in `avatar.animations` are not written:
/// pass the one to embed as `animation`.
///
/// Errors (never panics) on: a mesh breaking the [`Mesh`] invariants (counts,
/// index range, joint range, non-finite values), a material or image index out
/// of range, an image that is neither PNG nor JPEG, a humanoid lacking a
/// required bone or naming a joint out of range or twice, and an animation
/// that is empty, has a bad frame time, or holds NaN (the error names the
/// joint and frame).
pub fn write_glb(
    avatar: &Avatar,
    animation: Option<&AvatarAnimation>,
    opts: &GlbOptions,
) -> Result<Vec<u8>> {
    let skeleton = &avatar.skeleton;
    let n = skeleton.len();
    if n == 0 {
        return Err(Error::invalid("avatar skeleton", "has no joints"));
    }
    for (j, t) in skeleton.rest_local.iter().enumerate() {
        if !t.is_finite() {
            return Err(Error::invalid(
                format!("skeleton joint {j} '{}'", skeleton.names[j]),
                "rest transform is not finite",
            ));
        }
    }
    let rest_world = skeleton.rest_world_vec();
    let mut b = BinBuilder::default();

    // Joint nodes 0..n, then mesh nodes.
    let mut nodes: Vec<Value> = (0..n)
        .map(|j| {
            let mut v = node_trs(&skeleton.rest_local[j]);
            v["name"] = json!(skeleton.names[j]);
            v
        })
        .collect();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for j in 0..n {
        if let Some(p) = skeleton.parents[j] {
            children[p].push(j);
        }
    }
    let mut scene_nodes: Vec<usize> = (0..n).filter(|&j| skeleton.parents[j].is_none()).collect();

    // Skin.
    let ibms: Vec<Mat4> = rest_world.iter().map(|w| Mat4::from(w.inverse())).collect();
    let ibm_accessor = b.mat4(&ibms);
    let mut skin =
        json!({ "joints": (0..n).collect::<Vec<_>>(), "inverseBindMatrices": ibm_accessor });
    if scene_nodes.len() == 1 {
        skin["skeleton"] = json!(scene_nodes[0]);
    }

    // Meshes.
    let mut meshes = Vec::with_capacity(avatar.meshes.len());
    for (m, mesh) in avatar.meshes.iter().enumerate() {
        let ctx = format!("mesh {m} '{}'", mesh.name);
        check_mesh(&ctx, mesh, n, avatar.materials.len())?;
        let (positions, normals): (Vec<Vec3>, Vec<Vec3>) = match mesh.binding {
            MeshBinding::Rigid { joint } => {
                let joint_from_world = rest_world[joint].inverse();
                // Normals go by the inverse transpose of joint_from_world, i.e. the
                // transpose of world_from_joint's linear part.
                let normal_m = glam::Mat3A::from(rest_world[joint].matrix3).transpose();
                (
                    mesh.positions
                        .iter()
                        .map(|p| joint_from_world.transform_point3(*p))
                        .collect(),
                    mesh.normals
                        .iter()
                        .map(|v| (normal_m * *v).normalize_or(Vec3::Y))
                        .collect(),
                )
            }
            _ => (
                mesh.positions.clone(),
                mesh.normals
                    .iter()
                    .map(|v| v.normalize_or(Vec3::Y))
                    .collect(),
            ),
        };
        let mut attributes = json!({
            "POSITION": b.vec3(&positions, Some(ARRAY_BUFFER), true),
            "NORMAL": b.vec3(&normals, Some(ARRAY_BUFFER), false),
        });
        if !mesh.uvs.is_empty() {
            attributes["TEXCOORD_0"] = json!(b.vec2(&mesh.uvs, Some(ARRAY_BUFFER)));
        }
        if let MeshBinding::Skinned { joints, weights } = &mesh.binding {
            let (joints, weights) = clean_skin(joints, weights);
            attributes["JOINTS_0"] = json!(b.u16x4(&joints, Some(ARRAY_BUFFER)));
            attributes["WEIGHTS_0"] = json!(b.vec4(&weights, Some(ARRAY_BUFFER)));
        }
        if !mesh.regions.is_empty() {
            attributes["_REGION"] = json!(b.u16_attribute(&mesh.regions));
        }
        let mut prim =
            json!({ "attributes": attributes, "indices": b.indices(&mesh.indices), "mode": 4 });
        if let Some(mat) = mesh.material {
            prim["material"] = json!(mat);
        }
        meshes.push(json!({ "name": mesh.name, "primitives": [prim] }));
        let node = nodes.len();
        let mut v = json!({ "name": mesh.name, "mesh": m });
        match mesh.binding {
            MeshBinding::Skinned { .. } => {
                v["skin"] = json!(0);
                scene_nodes.push(node);
            }
            MeshBinding::Rigid { joint } => children[joint].push(node),
            MeshBinding::Static => scene_nodes.push(node),
        }
        nodes.push(v);
    }
    for (j, c) in children.iter().enumerate() {
        if !c.is_empty() {
            nodes[j]["children"] = json!(c);
        }
    }

    let mut doc = json!({
        "asset": asset(),
        "scene": 0,
        "scenes": [{ "name": avatar.name, "nodes": scene_nodes }],
        "nodes": nodes,
        "skins": [skin],
    });
    if !meshes.is_empty() {
        doc["meshes"] = Value::Array(meshes);
    }
    write_materials(avatar, &mut b, &mut doc)?;
    if let Some(anim) = animation {
        doc["animations"] = json!([write_animation(avatar, anim, &mut b)?]);
    }
    if let Some(vrm) = vrm_extension(avatar, opts)? {
        doc["extensionsUsed"] = json!(["VRMC_vrm"]);
        doc["extensions"] = json!({ "VRMC_vrm": vrm });
    }
    let bin = b.finish(&mut doc);
    Ok(pack_glb(&doc, &bin))
}

/// Checks the [`Mesh`] invariants the writer relies on.
fn check_mesh(ctx: &str, mesh: &Mesh, joints: usize, materials: usize) -> Result<()> {
    let nv = mesh.positions.len();
    let bad = |msg: String| Err(Error::invalid(ctx, msg));
    if nv == 0 {
        return bad("has no vertices".into());
    }
    if mesh.normals.len() != nv {
        return bad(format!("{} normals for {nv} vertices", mesh.normals.len()));
    }
    if !mesh.uvs.is_empty() && mesh.uvs.len() != nv {
        return bad(format!(
            "{} texture coordinates for {nv} vertices",
            mesh.uvs.len()
        ));
    }
    if !mesh.regions.is_empty() && mesh.regions.len() != nv {
        return bad(format!("{} regions for {nv} vertices", mesh.regions.len()));
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return bad(format!("vertex {i}: position is not finite"));
    }
    if let Some(i) = mesh.normals.iter().position(|p| !p.is_finite()) {
        return bad(format!("vertex {i}: normal is not finite"));
    }
    if let Some(i) = mesh.uvs.iter().position(|p| !p.is_finite()) {
        return bad(format!("vertex {i}: texture coordinate is not finite"));
    }
    if mesh.indices.is_empty() || mesh.indices.len() % 3 != 0 {
        return bad(format!(
            "{} indices is not a positive multiple of 3",
            mesh.indices.len()
        ));
    }
    if let Some(i) = mesh.indices.iter().position(|&i| i as usize >= nv) {
        return bad(format!(
            "index {i} is {} but there are {nv} vertices",
            mesh.indices[i]
        ));
    }
    if let Some(m) = mesh.material {
        if m >= materials {
            return bad(format!("material {m} out of range ({materials} materials)"));
        }
    }
    match &mesh.binding {
        MeshBinding::Skinned {
            joints: js,
            weights,
        } => {
            if js.len() != nv || weights.len() != nv {
                return bad(format!(
                    "{} joint sets and {} weight sets for {nv} vertices",
                    js.len(),
                    weights.len()
                ));
            }
            for (i, (jv, wv)) in js.iter().zip(weights).enumerate() {
                if let Some(&j) = jv.iter().find(|&&j| j as usize >= joints) {
                    return bad(format!(
                        "vertex {i}: joint {j} out of range ({joints} joints)"
                    ));
                }
                if wv.iter().any(|w| !w.is_finite()) {
                    return bad(format!("vertex {i}: skin weight is not finite"));
                }
                if wv.iter().any(|&w| w < 0.0) || wv.iter().sum::<f32>() <= 0.0 {
                    return bad(format!(
                        "vertex {i}: skin weights {wv:?} are negative or sum to 0"
                    ));
                }
            }
        }
        MeshBinding::Rigid { joint } if *joint >= joints => {
            return bad(format!(
                "rigid joint {joint} out of range ({joints} joints)"
            ));
        }
        _ => {}
    }
    Ok(())
}

/// Skin data as glTF requires it: weights summing to 1 (renormalised when
/// off by more than 1e-6) and the joint of every zero-weight slot set to 0
/// ("unused components of JOINTS_n MUST be set to 0").
///
/// Precondition (checked by `check_mesh`): weights finite, non-negative,
/// with a positive sum.
fn clean_skin(joints: &[[u16; 4]], weights: &[[f32; 4]]) -> (Vec<[u16; 4]>, Vec<[f32; 4]>) {
    let mut js = joints.to_vec();
    let mut ws = weights.to_vec();
    for (j, w) in js.iter_mut().zip(ws.iter_mut()) {
        let sum: f32 = w.iter().sum();
        if (sum - 1.0).abs() > 1e-6 {
            w.iter_mut().for_each(|x| *x /= sum);
        }
        for k in 0..4 {
            if w[k] == 0.0 {
                j[k] = 0;
            }
        }
    }
    (js, ws)
}

/// Writes `images`, `textures`, `samplers` and `materials`.
fn write_materials(avatar: &Avatar, b: &mut BinBuilder, doc: &mut Value) -> Result<()> {
    if !avatar.images.is_empty() {
        let mut images = Vec::with_capacity(avatar.images.len());
        let mut textures = Vec::with_capacity(avatar.images.len());
        for (i, img) in avatar.images.iter().enumerate() {
            if img.mime != "image/png" && img.mime != "image/jpeg" {
                return Err(Error::unsupported(
                    format!("image {i}"),
                    format!(
                        "MIME type '{}' (core glTF embeds only image/png and image/jpeg)",
                        img.mime
                    ),
                ));
            }
            let view = b.view(&img.bytes, None, None);
            images.push(json!({ "bufferView": view, "mimeType": img.mime }));
            textures.push(json!({ "source": i, "sampler": 0 }));
        }
        doc["images"] = Value::Array(images);
        doc["textures"] = Value::Array(textures);
        // LINEAR / LINEAR_MIPMAP_LINEAR, REPEAT (glTF's usual choice).
        doc["samplers"] =
            json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }]);
    }
    if avatar.materials.is_empty() {
        return Ok(());
    }
    let mut materials = Vec::with_capacity(avatar.materials.len());
    for (m, mat) in avatar.materials.iter().enumerate() {
        let ctx = || format!("material {m} '{}'", mat.name);
        if mat.base_color.iter().any(|c| !c.is_finite()) {
            return Err(Error::invalid(ctx(), "base colour is not finite"));
        }
        let mut pbr = json!({ "baseColorFactor": mat.base_color, "metallicFactor": 0.0, "roughnessFactor": 1.0 });
        if let Some(img) = mat.base_color_image {
            if img >= avatar.images.len() {
                return Err(Error::invalid(
                    ctx(),
                    format!("image {img} out of range ({} images)", avatar.images.len()),
                ));
            }
            pbr["baseColorTexture"] = json!({ "index": img });
        }
        let mut v = json!({ "name": mat.name, "pbrMetallicRoughness": pbr, "doubleSided": mat.double_sided });
        match mat.alpha_mode {
            AlphaMode::Opaque => v["alphaMode"] = json!("OPAQUE"),
            AlphaMode::Mask { cutoff } => {
                if !(cutoff.is_finite() && cutoff >= 0.0) {
                    return Err(Error::invalid(
                        ctx(),
                        format!("alpha cutoff {cutoff} is not a non-negative number"),
                    ));
                }
                v["alphaMode"] = json!("MASK");
                v["alphaCutoff"] = json!(cutoff);
            }
            AlphaMode::Blend => v["alphaMode"] = json!("BLEND"),
        }
        materials.push(v);
    }
    doc["materials"] = Value::Array(materials);
    Ok(())
}

/// One glTF animation: rotation channels for the joints that leave their
/// rest rotation, a translation channel on joint 0.
fn write_animation(avatar: &Avatar, anim: &AvatarAnimation, b: &mut BinBuilder) -> Result<Value> {
    let skeleton = &avatar.skeleton;
    check_frames(
        &format!("animation '{}'", anim.name),
        skeleton,
        anim.frame_time_s,
        &anim.frames,
    )?;
    let input = b.scalars_with_bounds(&frame_times(anim.frames.len(), anim.frame_time_s));
    let (mut samplers, mut channels) = (Vec::new(), Vec::new());
    for j in 0..skeleton.len() {
        let rest = skeleton.rest_local[j].rotation;
        if anim
            .frames
            .iter()
            .all(|f| same_rotation(f.local_rotations[j], rest))
        {
            continue;
        }
        let keys = continuous_unit(anim.frames.iter().map(|f| f.local_rotations[j]));
        let output = b.quats(&keys);
        push_channel(&mut samplers, &mut channels, input, output, j, "rotation");
    }
    let root: Vec<Vec3> = anim.frames.iter().map(|f| f.root_translation).collect();
    let output = b.vec3(&root, None, false);
    push_channel(
        &mut samplers,
        &mut channels,
        input,
        output,
        0,
        "translation",
    );
    Ok(json!({ "name": anim.name, "samplers": samplers, "channels": channels }))
}

/// The `VRMC_vrm` extension object, or `None` when there is no humanoid.
fn vrm_extension(avatar: &Avatar, opts: &GlbOptions) -> Result<Option<Value>> {
    let bones: Vec<(HumanBone, usize)> = match opts.vrm1_humanoid {
        Some(map) => HumanBone::ALL
            .iter()
            .filter_map(|&bone| map.joint(bone).map(|j| (bone, j)))
            .collect(),
        None if !avatar.humanoid_hints.is_empty() => avatar.humanoid_hints.clone(),
        None => return Ok(None),
    };
    if opts.authors.is_empty() {
        return Err(Error::invalid(
            "VRM meta",
            "authors is empty (VRM 1.0 requires at least one)",
        ));
    }
    check_humanoid("VRM humanoid", &bones, &avatar.skeleton)?;
    let mut human_bones = serde_json::Map::new();
    for &(bone, j) in &bones {
        human_bones.insert(bone.name().to_string(), json!({ "node": j }));
    }
    let name = if avatar.name.is_empty() {
        "avatar"
    } else {
        avatar.name.as_str()
    };
    Ok(Some(json!({
        "specVersion": "1.0",
        "meta": {
            "name": name,
            "authors": opts.authors,
            "licenseUrl": opts.license_url,
            "avatarPermission": "onlyAuthor",
            "allowExcessivelyViolentUsage": false,
            "allowExcessivelySexualUsage": false,
            "commercialUsage": "personalNonProfit",
            "allowPoliticalOrReligiousUsage": false,
            "allowAntisocialOrHateUsage": false,
            "creditNotation": "required",
            "allowRedistribution": false,
            "modification": "prohibited",
        },
        "humanoid": { "humanBones": human_bones },
    })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Skeleton, Transform, REQUIRED_BONES};
    use crate::take::SourceFormat;

    /// Two joints, one skinned triangle, no materials.
    fn tiny() -> Avatar {
        let skeleton = Skeleton::new(
            vec!["a".into(), "b".into()],
            vec![None, Some(0)],
            vec![
                Transform::from_translation(Vec3::Y),
                Transform::from_translation(Vec3::Y),
            ],
        )
        .unwrap();
        Avatar {
            name: "tiny".into(),
            format: SourceFormat::Generated,
            skeleton,
            node_of_joint: vec![0, 1],
            meshes: vec![Mesh {
                name: "tri".into(),
                positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
                normals: vec![Vec3::Z; 3],
                uvs: vec![],
                indices: vec![0, 1, 2],
                binding: MeshBinding::Skinned {
                    joints: vec![[0, 1, 0, 0]; 3],
                    weights: vec![[0.5, 0.5, 0.0, 0.0]; 3],
                },
                material: None,
                regions: vec![],
            }],
            materials: vec![],
            images: vec![],
            humanoid_hints: vec![],
            animations: vec![],
            warnings: vec![],
            first_person: Default::default(),
        }
    }

    /// Writes `a` and returns the error text (the test fails if writing succeeds).
    fn err_of(a: &Avatar) -> String {
        write_glb(a, None, &GlbOptions::default())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn tiny_avatar_writes() {
        let glb = write_glb(&tiny(), None, &GlbOptions::default()).unwrap();
        assert_eq!(&glb[..4], b"glTF");
    }

    #[test]
    fn each_broken_mesh_invariant_is_an_error_naming_the_mesh() {
        type Breaker = fn(&mut Mesh);
        let cases: [(Breaker, &str); 8] = [
            (|m| m.normals.truncate(2), "normals"),
            (|m| m.uvs = vec![glam::Vec2::ZERO], "texture coordinates"),
            (|m| m.positions[1].x = f32::NAN, "vertex 1: position"),
            (|m| m.normals[2].y = f32::INFINITY, "vertex 2: normal"),
            (|m| m.indices.push(0), "multiple of 3"),
            (|m| m.material = Some(0), "material 0 out of range"),
            (
                |m| m.binding = MeshBinding::Rigid { joint: 2 },
                "rigid joint 2",
            ),
            (
                |m| {
                    if let MeshBinding::Skinned { weights, .. } = &mut m.binding {
                        weights[1][0] = f32::NAN;
                    }
                },
                "vertex 1: skin weight",
            ),
        ];
        for (brk, want) in cases {
            let mut a = tiny();
            brk(&mut a.meshes[0]);
            let e = err_of(&a);
            assert!(
                e.contains("mesh 0 'tri'") && e.contains(want),
                "wanted '{want}' in: {e}"
            );
        }
    }

    #[test]
    fn humanoid_joint_twice_out_of_range_missing_or_no_author_is_an_error() {
        let mut a = tiny();
        let mut hints: Vec<(HumanBone, usize)> = REQUIRED_BONES.iter().map(|&b| (b, 1)).collect();
        a.humanoid_hints = hints.clone();
        assert!(err_of(&a).contains("already"), "{}", err_of(&a));
        hints[0].1 = 5;
        a.humanoid_hints = hints;
        assert!(err_of(&a).contains("out of range"));
        a.humanoid_hints = vec![(HumanBone::Hips, 0)];
        let e = err_of(&a);
        assert!(e.contains("required bones missing: spine"), "{e}");
        let opts = GlbOptions {
            authors: vec![],
            ..GlbOptions::default()
        };
        let e = write_glb(&a, None, &opts).unwrap_err().to_string();
        assert!(e.contains("authors"), "{e}");
    }

    #[test]
    fn clean_skin_zeroes_unused_joints_and_renormalises() {
        // Weights (2, 2, 0, 0) sum to 4: they become (0.5, 0.5, 0, 0), and the
        // zero-weight slots' joints 7 and 9 become 0.
        let (j, w) = clean_skin(&[[3, 4, 7, 9]], &[[2.0, 2.0, 0.0, 0.0]]);
        assert_eq!(j, vec![[3, 4, 0, 0]]);
        assert_eq!(w, vec![[0.5, 0.5, 0.0, 0.0]]);
        let mut a = tiny();
        if let MeshBinding::Skinned { weights, .. } = &mut a.meshes[0].binding {
            weights[2] = [0.0; 4];
        }
        assert!(
            err_of(&a).contains("vertex 2: skin weights"),
            "{}",
            err_of(&a)
        );
    }

    #[test]
    fn degenerate_normal_is_replaced_by_plus_y() {
        // A zero normal cannot be normalised; the writer substitutes +Y so
        // the file stays valid (glTF requires unit normals).
        let mut a = tiny();
        a.meshes[0].normals[0] = Vec3::ZERO;
        let glb = write_glb(&a, None, &GlbOptions::default()).unwrap();
        let g = gltf::Gltf::from_slice(&glb).unwrap();
        let blob = g.blob.clone().unwrap();
        let prim = g
            .document
            .meshes()
            .next()
            .unwrap()
            .primitives()
            .next()
            .unwrap();
        let n: Vec<[f32; 3]> = prim
            .reader(|_| Some(&blob[..]))
            .read_normals()
            .unwrap()
            .collect();
        assert_eq!(n[0], [0.0, 1.0, 0.0]);
        assert_eq!(n[1], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn rigid_normals_follow_the_inverse_transpose() {
        // Joint b scaled (2, 1, 1) at rest, so world_from_joint's linear part
        // is M = diag(2, 1, 1). A model-space normal n = (1, 1, 0)/√2 becomes
        // Mᵀ·n ∝ (2, 1, 0) in the joint frame; check: the model tangent
        // t = (1, −1, 0) maps to M⁻¹·t = (0.5, −1, 0), and (2, 1, 0)·(0.5, −1, 0) = 0.
        let mut a = tiny();
        a.skeleton.rest_local[1].scale = Vec3::new(2.0, 1.0, 1.0);
        a.meshes[0].binding = MeshBinding::Rigid { joint: 1 };
        a.meshes[0].normals = vec![Vec3::new(1.0, 1.0, 0.0).normalize(); 3];
        let glb = write_glb(&a, None, &GlbOptions::default()).unwrap();
        let g = gltf::Gltf::from_slice(&glb).unwrap();
        let blob = g.blob.clone().unwrap();
        let prim = g
            .document
            .meshes()
            .next()
            .unwrap()
            .primitives()
            .next()
            .unwrap();
        let n = Vec3::from(
            prim.reader(|_| Some(&blob[..]))
                .read_normals()
                .unwrap()
                .next()
                .unwrap(),
        );
        assert!(
            n.abs_diff_eq(Vec3::new(2.0, 1.0, 0.0).normalize(), 1e-6),
            "{n}"
        );
    }
}

//! Integration tests of the glTF writers: files are parsed back with the
//! `gltf` crate (with its validation) and their JSON read directly, never with
//! the project's own reader, so these tests stand on their own.

use glam::{Affine3A, Mat4, Quat, Vec2, Vec3};
use gltf::animation::util::ReadOutputs;
use gltf::Semantic;
use selftouch::avatar::{AlphaMode, Image, Material, Mesh, MeshBinding};
use selftouch::io::gltf_write::{write_glb, write_vrma, AvatarAnimation, GlbOptions};
use selftouch::skeleton::HUMAN_BONE_COUNT;
use selftouch::{Avatar, HumanBone, HumanoidMap, Pose, Skeleton, SourceFormat, Take, Transform};
use serde_json::Value;

/// A valid 1×1 RGBA PNG (made with zlib + CRC by hand).
const PNG_1X1: [u8; 70] = [
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52,
    0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x06, 0x00, 0x00, 0x00, 0x1f, 0x15, 0xc4,
    0x89, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x44, 0x41, 0x54, 0x78, 0x9c, 0x63, 0xf8, 0xdf, 0xe0, 0xf0,
    0x1f, 0x00, 0x07, 0x00, 0x02, 0xbf, 0x2b, 0xd7, 0xc7, 0xe2, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45,
    0x4e, 0x44, 0xae, 0x42, 0x60, 0x82,
];

// ---------------------------------------------------------------- helpers

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

/// Checks the GLB container by hand (header, chunk types, lengths, padding,
/// 4-byte alignment) and returns the JSON document and the BIN chunk.
fn split_glb(glb: &[u8]) -> (Value, Vec<u8>) {
    assert_eq!(&glb[0..4], b"glTF");
    assert_eq!(u32_at(glb, 4), 2, "GLB version");
    assert_eq!(
        u32_at(glb, 8) as usize,
        glb.len(),
        "header length = file length"
    );
    assert_eq!(glb.len() % 4, 0);
    let json_len = u32_at(glb, 12) as usize;
    assert_eq!(&glb[16..20], b"JSON");
    assert_eq!(json_len % 4, 0, "JSON chunk padded to 4 bytes");
    let json_bytes = &glb[20..20 + json_len];
    let text = std::str::from_utf8(json_bytes).unwrap();
    assert!(
        text.trim_end_matches(' ').ends_with('}'),
        "JSON padded with spaces only"
    );
    let doc: Value = serde_json::from_str(text).unwrap();
    let at = 20 + json_len;
    if at == glb.len() {
        return (doc, Vec::new());
    }
    let bin_len = u32_at(glb, at) as usize;
    assert_eq!(&glb[at + 4..at + 8], b"BIN\0");
    assert_eq!(bin_len % 4, 0, "BIN chunk padded to 4 bytes");
    assert_eq!(
        at + 8 + bin_len,
        glb.len(),
        "BIN is the last chunk and fills the file"
    );
    assert!(doc["buffers"][0]["byteLength"].as_u64().unwrap() as usize <= bin_len);
    (doc, glb[at + 8..].to_vec())
}

/// glTF rules the `gltf` crate's validation does not check.
fn check_gltf_rules(doc: &Value) {
    let views = doc["bufferViews"].as_array().unwrap();
    for v in views {
        assert_eq!(
            v["byteOffset"].as_u64().unwrap() % 4,
            0,
            "views start on 4-byte boundaries"
        );
        if let Some(s) = v.get("byteStride") {
            let s = s.as_u64().unwrap();
            assert!(s % 4 == 0 && (4..=252).contains(&s), "byteStride {s}");
        }
    }
    let accessors = doc["accessors"].as_array().unwrap();
    for m in doc["meshes"].as_array().into_iter().flatten() {
        for p in m["primitives"].as_array().unwrap() {
            for (sem, a) in p["attributes"].as_object().unwrap() {
                let a = a.as_u64().unwrap() as usize;
                let view = &views[accessors[a]["bufferView"].as_u64().unwrap() as usize];
                assert_eq!(view["target"], 34962, "{sem} view targets ARRAY_BUFFER");
                assert!(
                    sem.starts_with('_')
                        || ["POSITION", "NORMAL", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0"]
                            .contains(&sem.as_str())
                );
            }
            let pos = p["attributes"]["POSITION"].as_u64().unwrap() as usize;
            assert!(
                accessors[pos].get("min").is_some() && accessors[pos].get("max").is_some(),
                "POSITION min/max"
            );
            let ind = p["indices"].as_u64().unwrap() as usize;
            let view = &views[accessors[ind]["bufferView"].as_u64().unwrap() as usize];
            assert_eq!(view["target"], 34963);
            assert_eq!(accessors[ind]["componentType"], 5125, "u32 indices");
        }
    }
    for a in doc["animations"].as_array().into_iter().flatten() {
        for s in a["samplers"].as_array().unwrap() {
            let input = &accessors[s["input"].as_u64().unwrap() as usize];
            assert!(
                input.get("min").is_some() && input.get("max").is_some(),
                "sampler input min/max"
            );
            assert_eq!(s["interpolation"], "LINEAR");
        }
    }
    for n in doc["nodes"].as_array().unwrap() {
        if let Some(r) = n.get("rotation") {
            let q: Vec<f64> = r
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let len = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((len - 1.0).abs() < 1e-6, "node rotation normalised: {len}");
        }
    }
}

/// Writes `bytes` to `$SELFTOUCH_DUMP_DIR/name` when that variable is set, so
/// external tools (the Khronos validator, three-vrm) can check the outputs.
fn dump(name: &str, bytes: &[u8]) {
    if let Some(dir) = std::env::var_os("SELFTOUCH_DUMP_DIR") {
        std::fs::write(std::path::Path::new(&dir).join(name), bytes).unwrap();
    }
}

/// Parses with the `gltf` crate, validation on.
fn parse(glb: &[u8]) -> (gltf::Document, Vec<u8>) {
    let g = gltf::Gltf::from_slice(glb).expect("valid glTF");
    let blob = g.blob.clone().expect("BIN chunk");
    (g.document, blob)
}

/// World transforms of all nodes computed from the parsed file's own TRS.
fn node_worlds(doc: &gltf::Document) -> Vec<Mat4> {
    let mut parent = vec![None; doc.nodes().len()];
    for n in doc.nodes() {
        for c in n.children() {
            parent[c.index()] = Some(n.index());
        }
    }
    fn world(i: usize, doc: &gltf::Document, parent: &[Option<usize>]) -> Mat4 {
        let local = Mat4::from_cols_array_2d(&doc.nodes().nth(i).unwrap().transform().matrix());
        match parent[i] {
            Some(p) => world(p, doc, parent) * local,
            None => local,
        }
    }
    (0..doc.nodes().len())
        .map(|i| world(i, doc, &parent))
        .collect()
}

fn quat_close(a: Quat, b: Quat, tol: f32) -> bool {
    // q and -q are the same rotation.
    a.abs_diff_eq(b, tol) || a.abs_diff_eq(-b, tol)
}

// ---------------------------------------------------------------- fixtures

/// hips (root, 1 m up, yawed 30°) → spine (0.3 m up, pitched 0.2 rad, scaled
/// 1.1 to exercise scale in the IBMs) → hand (0.2 m along x, rolled 0.4 rad).
fn skeleton3() -> Skeleton {
    Skeleton::new(
        vec!["hips".into(), "spine".into(), "hand".into()],
        vec![None, Some(0), Some(1)],
        vec![
            Transform::from_rotation_translation(
                Quat::from_rotation_y(std::f32::consts::FRAC_PI_6),
                Vec3::new(0.0, 1.0, 0.0),
            ),
            Transform {
                translation: Vec3::new(0.0, 0.3, 0.0),
                rotation: Quat::from_rotation_x(0.2),
                scale: Vec3::splat(1.1),
            },
            Transform::from_rotation_translation(
                Quat::from_rotation_z(0.4),
                Vec3::new(0.2, 0.1, 0.0),
            ),
        ],
    )
    .unwrap()
}

/// A unit box around the hips skinned to hips/spine, and a triangle rigidly on the hand.
fn avatar3() -> Avatar {
    let skeleton = skeleton3();
    let positions: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                (i & 1) as f32 - 0.5,
                ((i >> 1) & 1) as f32 + 0.5,
                ((i >> 2) & 1) as f32 - 0.5,
            ) * 0.4
        })
        .collect();
    let normals: Vec<Vec3> = positions
        .iter()
        .map(|p| (*p - Vec3::new(0.0, 0.4, 0.0)).normalize())
        .collect();
    let uvs: Vec<Vec2> = (0..8)
        .map(|i| Vec2::new(i as f32 / 8.0, 1.0 - i as f32 / 8.0))
        .collect();
    #[rustfmt::skip]
    let indices = vec![0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5];
    let joints: Vec<[u16; 4]> = (0..8)
        .map(|i| if i >= 4 { [1, 0, 0, 0] } else { [0, 1, 0, 0] })
        .collect();
    let weights: Vec<[f32; 4]> = (0..8)
        .map(|i| {
            if i % 2 == 0 {
                [0.75, 0.25, 0.0, 0.0]
            } else {
                [1.0, 0.0, 0.0, 0.0]
            }
        })
        .collect();
    let hand_ws = skeleton.rest_positions()[2];
    let body = Mesh {
        name: "body".into(),
        positions,
        normals,
        uvs,
        indices,
        binding: MeshBinding::Skinned { joints, weights },
        material: Some(0),
        regions: vec![0, 1, 2, 3, 7, 7, 300, 65535],
    };
    let prop = Mesh {
        name: "prop".into(),
        positions: vec![hand_ws, hand_ws + Vec3::X * 0.1, hand_ws + Vec3::Y * 0.1],
        normals: vec![Vec3::Z; 3],
        uvs: vec![],
        indices: vec![0, 1, 2],
        binding: MeshBinding::Rigid { joint: 2 },
        material: None,
        regions: vec![],
    };
    Avatar {
        name: "box".into(),
        format: SourceFormat::Generated,
        skeleton,
        node_of_joint: vec![0, 1, 2],
        meshes: vec![body, prop],
        materials: vec![Material {
            name: "skin".into(),
            base_color: [0.9, 0.6, 0.5, 1.0],
            base_color_image: Some(0),
            alpha_mode: AlphaMode::Mask { cutoff: 0.25 },
            double_sided: true,
            toon: None,
        }],
        images: vec![Image {
            mime: "image/png".into(),
            bytes: PNG_1X1.to_vec(),
        }],
        humanoid_hints: vec![],
        animations: vec![],
        warnings: vec![],
        first_person: Default::default(),
    }
}

/// Four frames: spine bends, hips moves; the hand stays at rest.
fn animation3(s: &Skeleton) -> AvatarAnimation {
    let frames = (0..4)
        .map(|f| {
            let mut p = Pose::rest(s);
            p.local_rotations[1] = Quat::from_rotation_x(0.2 + 0.3 * f as f32);
            p.root_translation = Vec3::new(0.1 * f as f32, 1.0, 0.0);
            p
        })
        .collect();
    AvatarAnimation {
        name: "bend".into(),
        frame_time_s: 0.25,
        frames,
    }
}

// ---------------------------------------------------------------- write_glb

#[test]
fn glb_container_and_gltf_rules() {
    let glb = write_glb(
        &avatar3(),
        Some(&animation3(&skeleton3())),
        &GlbOptions::default(),
    )
    .unwrap();
    dump("box.glb", &glb);
    let (doc, bin) = split_glb(&glb);
    check_gltf_rules(&doc);
    assert_eq!(
        doc["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
        bin.len()
    );
    parse(&glb);
}

#[test]
fn glb_nodes_equal_skeleton_rest_and_ibms_invert_world_rest() {
    let avatar = avatar3();
    let (doc, blob) = parse(&write_glb(&avatar, None, &GlbOptions::default()).unwrap());
    let s = &avatar.skeleton;
    let nodes: Vec<_> = doc.nodes().collect();
    for j in 0..3 {
        assert_eq!(nodes[j].name(), Some(s.names[j].as_str()));
        let (t, r, sc) = nodes[j].transform().decomposed();
        assert!(Vec3::from(t).abs_diff_eq(s.rest_local[j].translation, 1e-6));
        assert!(quat_close(
            Quat::from_array(r),
            s.rest_local[j].rotation,
            1e-6
        ));
        assert!(Vec3::from(sc).abs_diff_eq(s.rest_local[j].scale, 1e-6));
    }
    // Hierarchy: hips → spine → {hand}, and hand carries the rigid prop node.
    let kids = |i: usize| nodes[i].children().map(|c| c.index()).collect::<Vec<_>>();
    assert_eq!(kids(0), vec![1]);
    assert_eq!(kids(1), vec![2]);
    let hand_kids = kids(2);
    assert_eq!(hand_kids.len(), 1);
    assert_eq!(nodes[hand_kids[0]].mesh().unwrap().name(), Some("prop"));
    let scene: Vec<usize> = doc
        .default_scene()
        .unwrap()
        .nodes()
        .map(|n| n.index())
        .collect();
    assert!(scene.contains(&0) && !scene.contains(&1));

    // IBM_j · world_rest_j = I, with world computed from the file's own nodes.
    let skin = doc.skins().next().unwrap();
    assert_eq!(
        skin.joints().map(|j| j.index()).collect::<Vec<_>>(),
        vec![0, 1, 2]
    );
    let ibms: Vec<Mat4> = skin
        .reader(|_| Some(&blob[..]))
        .read_inverse_bind_matrices()
        .unwrap()
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    let worlds = node_worlds(&doc);
    for j in 0..3 {
        assert!(
            (ibms[j] * worlds[j]).abs_diff_eq(Mat4::IDENTITY, 1e-5),
            "joint {j}: {:?}",
            ibms[j] * worlds[j]
        );
    }
}

#[test]
fn glb_vertex_data_reads_back_equal() {
    let avatar = avatar3();
    let (doc, blob) = parse(&write_glb(&avatar, None, &GlbOptions::default()).unwrap());
    let get = |_: gltf::Buffer| Some(&blob[..]);
    let body_src = &avatar.meshes[0];
    let body = doc.meshes().find(|m| m.name() == Some("body")).unwrap();
    let prim = body.primitives().next().unwrap();
    let r = prim.reader(get);
    let pos: Vec<Vec3> = r.read_positions().unwrap().map(Vec3::from).collect();
    assert_eq!(pos, body_src.positions);
    let nrm: Vec<Vec3> = r.read_normals().unwrap().map(Vec3::from).collect();
    for (a, b) in nrm.iter().zip(&body_src.normals) {
        assert!(a.abs_diff_eq(*b, 1e-6));
    }
    let uv: Vec<Vec2> = r
        .read_tex_coords(0)
        .unwrap()
        .into_f32()
        .map(Vec2::from)
        .collect();
    assert_eq!(uv, body_src.uvs);
    let MeshBinding::Skinned { joints, weights } = &body_src.binding else {
        unreachable!()
    };
    // glTF: zero-weight slots carry joint 0 (the fixture has joint 1 there on odd vertices).
    let joints_gltf: Vec<[u16; 4]> = joints
        .iter()
        .zip(weights)
        .map(|(j, w)| std::array::from_fn(|k| if w[k] == 0.0 { 0 } else { j[k] }))
        .collect();
    assert_ne!(joints_gltf, *joints);
    assert_eq!(
        r.read_joints(0).unwrap().into_u16().collect::<Vec<_>>(),
        joints_gltf
    );
    assert_eq!(
        r.read_weights(0).unwrap().into_f32().collect::<Vec<_>>(),
        *weights
    );
    assert_eq!(
        r.read_indices().unwrap().into_u32().collect::<Vec<_>>(),
        body_src.indices
    );
    let region_acc = prim
        .get(&Semantic::Extras("REGION".into()))
        .expect("_REGION attribute");
    assert_eq!(region_acc.data_type(), gltf::accessor::DataType::U16);
    let regions: Vec<u16> = gltf::accessor::Iter::<u16>::new(region_acc, get)
        .unwrap()
        .collect();
    assert_eq!(regions, body_src.regions);
    // The POSITION bounds are the box's corners (±0.2, 0.2..0.6, ±0.2).
    let pos_acc = prim.get(&Semantic::Positions).unwrap();
    let min: Vec<f32> = pos_acc
        .min()
        .unwrap()
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    let max: Vec<f32> = pos_acc
        .max()
        .unwrap()
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    assert!(
        Vec3::from_slice(&min).abs_diff_eq(Vec3::new(-0.2, 0.2, -0.2), 1e-6),
        "{min:?}"
    );
    assert!(
        Vec3::from_slice(&max).abs_diff_eq(Vec3::new(0.2, 0.6, 0.2), 1e-6),
        "{max:?}"
    );

    // The rigid prop: local positions mapped through the hand's world rest
    // give back the model-space ones; the normal likewise.
    let worlds = node_worlds(&doc);
    let prop_node = doc
        .nodes()
        .find(|n| n.mesh().is_some_and(|m| m.name() == Some("prop")))
        .unwrap();
    assert!(prop_node.skin().is_none());
    let pr = prop_node.mesh().unwrap().primitives().next().unwrap();
    let r = pr.reader(get);
    let w = worlds[prop_node.index()];
    for (local, model) in r.read_positions().unwrap().zip(&avatar.meshes[1].positions) {
        assert!(w
            .transform_point3(Vec3::from(local))
            .abs_diff_eq(*model, 1e-5));
    }
    let n_local = Vec3::from(r.read_normals().unwrap().next().unwrap());
    assert!((n_local.length() - 1.0).abs() < 1e-6);
    assert!(w
        .transform_vector3(n_local)
        .normalize()
        .abs_diff_eq(Vec3::Z, 1e-5));
    assert!(
        pr.get(&Semantic::Extras("REGION".into())).is_none(),
        "no regions, no _REGION"
    );
}

#[test]
fn glb_material_and_embedded_image() {
    let (doc, blob) = parse(&write_glb(&avatar3(), None, &GlbOptions::default()).unwrap());
    let mat = doc.materials().next().unwrap();
    assert_eq!(mat.name(), Some("skin"));
    assert_eq!(
        mat.pbr_metallic_roughness().base_color_factor(),
        [0.9, 0.6, 0.5, 1.0]
    );
    assert_eq!(mat.alpha_mode(), gltf::material::AlphaMode::Mask);
    assert_eq!(mat.alpha_cutoff(), Some(0.25));
    assert!(mat.double_sided());
    let tex = mat
        .pbr_metallic_roughness()
        .base_color_texture()
        .unwrap()
        .texture();
    let gltf::image::Source::View { view, mime_type } = tex.source().source() else {
        panic!("image not in a buffer view")
    };
    assert_eq!(mime_type, "image/png");
    assert_eq!(
        &blob[view.offset()..view.offset() + view.length()],
        &PNG_1X1[..]
    );
    assert_eq!(
        doc.meshes()
            .next()
            .unwrap()
            .primitives()
            .next()
            .unwrap()
            .material()
            .index(),
        Some(0)
    );
}

#[test]
fn glb_animation_keys_equal_the_poses() {
    let avatar = avatar3();
    let anim = animation3(&avatar.skeleton);
    let (doc, blob) = parse(&write_glb(&avatar, Some(&anim), &GlbOptions::default()).unwrap());
    let a = doc.animations().next().unwrap();
    assert_eq!(a.name(), Some("bend"));
    // hips and hand never leave their rest rotation: only spine rotates;
    // joint 0 translates.
    let mut targets: Vec<(usize, String)> = a
        .channels()
        .map(|c| {
            (
                c.target().node().index(),
                format!("{:?}", c.target().property()),
            )
        })
        .collect();
    targets.sort();
    assert_eq!(
        targets,
        vec![(0, "Translation".to_string()), (1, "Rotation".to_string())]
    );
    for c in a.channels() {
        let r = c.reader(|_| Some(&blob[..]));
        let times: Vec<f32> = r.read_inputs().unwrap().collect();
        assert_eq!(times, vec![0.0, 0.25, 0.5, 0.75]);
        match r.read_outputs().unwrap() {
            ReadOutputs::Rotations(q) => {
                for (f, q) in q.into_f32().enumerate() {
                    let q = Quat::from_array(q);
                    assert!((q.length() - 1.0).abs() < 1e-6);
                    assert!(
                        quat_close(q, anim.frames[f].local_rotations[1], 1e-6),
                        "frame {f}"
                    );
                }
            }
            ReadOutputs::Translations(t) => {
                let t: Vec<Vec3> = t.map(Vec3::from).collect();
                assert_eq!(
                    t,
                    anim.frames
                        .iter()
                        .map(|p| p.root_translation)
                        .collect::<Vec<_>>()
                );
            }
            _ => panic!("unexpected channel"),
        }
    }
}

#[test]
fn glb_nan_in_animation_names_joint_and_frame() {
    let avatar = avatar3();
    let mut anim = animation3(&avatar.skeleton);
    anim.frames[2].local_rotations[2].y = f32::NAN;
    let err = write_glb(&avatar, Some(&anim), &GlbOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("frame 2") && err.contains("'hand'"), "{err}");
    let mut anim = animation3(&avatar.skeleton);
    anim.frames[3].root_translation.x = f32::NAN;
    let err = write_glb(&avatar, Some(&anim), &GlbOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("frame 3") && err.contains("'hips'"), "{err}");
}

#[test]
fn glb_bad_meshes_and_images_are_errors() {
    let mut a = avatar3();
    a.meshes[0].indices[5] = 8;
    let err = write_glb(&a, None, &GlbOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("mesh 0 'body'") && err.contains("index 5"),
        "{err}"
    );
    let mut a = avatar3();
    a.meshes[0].regions.pop();
    assert!(write_glb(&a, None, &GlbOptions::default())
        .unwrap_err()
        .to_string()
        .contains("regions"));
    let mut a = avatar3();
    a.images[0].mime = "image/webp".into();
    assert!(write_glb(&a, None, &GlbOptions::default())
        .unwrap_err()
        .to_string()
        .contains("image 0"));
    let mut a = avatar3();
    if let MeshBinding::Skinned { joints, .. } = &mut a.meshes[0].binding {
        joints[3][0] = 3;
    }
    assert!(write_glb(&a, None, &GlbOptions::default())
        .unwrap_err()
        .to_string()
        .contains("vertex 3"));
}

// ---------------------------------------------------------------- humanoid fixtures

/// Joint names of the humanoid test rig, with their parents and rest offsets
/// (metres, T-pose, identity rest rotations except where noted).
/// `Root` sits above hips; `twist` is an unmapped joint between spine and
/// chest; `prop` is an unmapped leaf (dropped from the VRMA); `eyeL` maps to
/// leftEye (left out of the VRMA).
fn humanoid_rig(root_above_hips: bool) -> (Skeleton, HumanoidMap) {
    let mut names: Vec<&str> = Vec::new();
    let mut parents: Vec<Option<usize>> = Vec::new();
    let mut rest: Vec<Transform> = Vec::new();
    let mut add =
        |name: &'static str, parent: Option<&str>, t: Vec3, names: &mut Vec<&'static str>| {
            parents.push(parent.map(|p| names.iter().position(|n| *n == p).unwrap()));
            names.push(name);
            rest.push(Transform::from_translation(t));
        };
    if root_above_hips {
        add("Root", None, Vec3::ZERO, &mut names);
        add("hips", Some("Root"), Vec3::new(0.0, 0.9, 0.0), &mut names);
    } else {
        add("hips", None, Vec3::new(0.0, 0.9, 0.0), &mut names);
    }
    add("spine", Some("hips"), Vec3::new(0.0, 0.1, 0.0), &mut names);
    add("twist", Some("spine"), Vec3::new(0.0, 0.1, 0.0), &mut names);
    add("chest", Some("twist"), Vec3::new(0.0, 0.1, 0.0), &mut names);
    add("head", Some("chest"), Vec3::new(0.0, 0.3, 0.0), &mut names);
    add(
        "eyeL",
        Some("head"),
        Vec3::new(0.03, 0.05, 0.05),
        &mut names,
    );
    for (side, x) in [("L", 1.0f32), ("R", -1.0)] {
        let n = |s: &str| -> &'static str { Box::leak(format!("{s}{side}").into_boxed_str()) };
        add(
            n("upperLeg"),
            Some("hips"),
            Vec3::new(0.1 * x, -0.05, 0.0),
            &mut names,
        );
        add(
            n("lowerLeg"),
            Some(n("upperLeg")),
            Vec3::new(0.0, -0.4, 0.0),
            &mut names,
        );
        add(
            n("foot"),
            Some(n("lowerLeg")),
            Vec3::new(0.0, -0.4, 0.0),
            &mut names,
        );
        add(
            n("upperArm"),
            Some("chest"),
            Vec3::new(0.2 * x, 0.2, 0.0),
            &mut names,
        );
        add(
            n("lowerArm"),
            Some(n("upperArm")),
            Vec3::new(0.3 * x, 0.0, 0.0),
            &mut names,
        );
        add(
            n("hand"),
            Some(n("lowerArm")),
            Vec3::new(0.25 * x, 0.0, 0.0),
            &mut names,
        );
    }
    add("prop", Some("handL"), Vec3::new(0.1, 0.0, 0.0), &mut names);
    // A rotated rest on the left upper arm (VRM 1.0 allows non-identity rests).
    let ua = names.iter().position(|n| *n == "upperArmL").unwrap();
    rest[ua].rotation = Quat::from_rotation_y(0.3);
    let skeleton =
        Skeleton::new(names.iter().map(|s| s.to_string()).collect(), parents, rest).unwrap();

    let mut joint_of = vec![None; HUMAN_BONE_COUNT];
    let pairs = [
        (HumanBone::Hips, "hips"),
        (HumanBone::Spine, "spine"),
        (HumanBone::Chest, "chest"),
        (HumanBone::Head, "head"),
        (HumanBone::LeftEye, "eyeL"),
        (HumanBone::LeftUpperLeg, "upperLegL"),
        (HumanBone::LeftLowerLeg, "lowerLegL"),
        (HumanBone::LeftFoot, "footL"),
        (HumanBone::RightUpperLeg, "upperLegR"),
        (HumanBone::RightLowerLeg, "lowerLegR"),
        (HumanBone::RightFoot, "footR"),
        (HumanBone::LeftUpperArm, "upperArmL"),
        (HumanBone::LeftLowerArm, "lowerArmL"),
        (HumanBone::LeftHand, "handL"),
        (HumanBone::RightUpperArm, "upperArmR"),
        (HumanBone::RightLowerArm, "lowerArmR"),
        (HumanBone::RightHand, "handR"),
    ];
    for (bone, name) in pairs {
        joint_of[bone.index()] = skeleton.find(name);
    }
    let map = HumanoidMap {
        joint_of,
        confidence: 1.0,
        unmapped: vec![],
        missing: vec![],
        notes: vec![],
    };
    (skeleton, map)
}

/// Five frames in which every joint turns a little (about different axes),
/// the root moves, and the `twist` joint turns too.
fn humanoid_take(skeleton: Skeleton) -> Take {
    let frames = (0..5)
        .map(|f| {
            let mut p = Pose::rest(&skeleton);
            for (j, q) in p.local_rotations.iter_mut().enumerate() {
                let axis = Vec3::new(1.0, j as f32 * 0.37, 0.5 - (j % 3) as f32).normalize();
                *q *= Quat::from_axis_angle(axis, 0.05 * f as f32 * (1.0 + j as f32 * 0.1));
            }
            p.root_translation += Vec3::new(0.02 * f as f32, 0.01 * f as f32, -0.03 * f as f32);
            p
        })
        .collect();
    Take {
        name: "wave".into(),
        format: SourceFormat::Generated,
        skeleton,
        frame_time_s: 1.0 / 30.0,
        frames,
        humanoid_hints: vec![],
        warnings: vec![],
    }
}

// ---------------------------------------------------------------- VRM 1.0

#[test]
fn vrm1_extension_has_the_bones_passed() {
    let (skeleton, map) = humanoid_rig(false);
    let n = skeleton.len();
    let mut avatar = avatar3();
    avatar.skeleton = skeleton;
    avatar.node_of_joint = (0..n).collect();
    avatar.meshes.truncate(1);
    if let MeshBinding::Skinned { joints, .. } = &mut avatar.meshes[0].binding {
        joints.iter_mut().for_each(|j| *j = [0, 1, 0, 0]);
    }
    let opts = GlbOptions {
        vrm1_humanoid: Some(&map),
        ..GlbOptions::default()
    };
    let glb = write_glb(&avatar, None, &opts).unwrap();
    dump("humanoid.vrm", &glb);
    let (json, _) = split_glb(&glb);
    check_gltf_rules(&json);
    let (doc, _) = parse(&glb);
    assert!(doc.extensions_used().any(|e| e == "VRMC_vrm"));
    let vrm = doc.extension_value("VRMC_vrm").unwrap();
    assert_eq!(vrm["specVersion"], "1.0");
    assert_eq!(vrm["meta"]["name"], "box");
    assert_eq!(vrm["meta"]["authors"][0], "selftouch");
    assert!(vrm["meta"]["licenseUrl"].is_string());
    let bones = vrm["humanoid"]["humanBones"].as_object().unwrap();
    let expected: Vec<HumanBone> = HumanBone::ALL
        .iter()
        .copied()
        .filter(|b| map.has(*b))
        .collect();
    assert_eq!(bones.len(), expected.len());
    let nodes: Vec<_> = doc.nodes().collect();
    for b in expected {
        let node = bones[b.name()]["node"].as_u64().unwrap() as usize;
        assert_eq!(
            nodes[node].name(),
            Some(avatar.skeleton.names[map.joint(b).unwrap()].as_str()),
            "{}",
            b.name()
        );
    }

    // Hints are used when no map is passed; a missing required bone is an error.
    avatar.humanoid_hints = expected_hints(&map);
    let (doc, _) = parse(&write_glb(&avatar, None, &GlbOptions::default()).unwrap());
    assert_eq!(
        doc.extension_value("VRMC_vrm").unwrap()["humanoid"]["humanBones"]
            .as_object()
            .unwrap()
            .len(),
        17
    );
    avatar.humanoid_hints.retain(|(b, _)| *b != HumanBone::Head);
    let err = write_glb(&avatar, None, &GlbOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("head"), "{err}");
    // Without a humanoid, plain glTF.
    avatar.humanoid_hints.clear();
    let (doc, _) = parse(&write_glb(&avatar, None, &GlbOptions::default()).unwrap());
    assert!(doc.extension_value("VRMC_vrm").is_none());
}

fn expected_hints(map: &HumanoidMap) -> Vec<(HumanBone, usize)> {
    HumanBone::ALL
        .iter()
        .filter_map(|&b| map.joint(b).map(|j| (b, j)))
        .collect()
}

// ---------------------------------------------------------------- VRMA

/// The take's FK world transforms at `frame`, and those from the parsed
/// VRMA (node rest TRS overridden by the channels' keys at that frame), by node name.
fn vrma_worlds(
    doc: &gltf::Document,
    blob: &[u8],
    frame: usize,
) -> std::collections::HashMap<String, Mat4> {
    let mut locals: Vec<(Vec3, Quat, Vec3)> = doc
        .nodes()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            (t.into(), Quat::from_array(r), s.into())
        })
        .collect();
    for c in doc.animations().next().unwrap().channels() {
        let node = c.target().node().index();
        match c.reader(|_| Some(blob)).read_outputs().unwrap() {
            ReadOutputs::Rotations(q) => {
                locals[node].1 = Quat::from_array(q.into_f32().nth(frame).unwrap())
            }
            ReadOutputs::Translations(mut t) => locals[node].0 = t.nth(frame).unwrap().into(),
            _ => panic!("VRMA channels are rotations and translations only"),
        }
    }
    let mut parent = vec![None; locals.len()];
    for n in doc.nodes() {
        for c in n.children() {
            parent[c.index()] = Some(n.index());
        }
    }
    let mut out = std::collections::HashMap::new();
    for n in doc.nodes() {
        let mut m = Mat4::IDENTITY;
        let mut k = Some(n.index());
        while let Some(i) = k {
            let (t, r, s) = locals[i];
            m = Mat4::from_scale_rotation_translation(s, r, t) * m;
            k = parent[i];
        }
        out.insert(n.name().unwrap().to_string(), m);
    }
    out
}

#[test]
fn vrma_bones_nodes_and_keys() {
    let (skeleton, map) = humanoid_rig(false);
    let take = humanoid_take(skeleton);
    let glb = write_vrma(&take, &map).unwrap();
    dump("wave.vrma", &glb);
    let (json, _) = split_glb(&glb);
    check_gltf_rules(&json);
    let (doc, blob) = parse(&glb);
    let ext = doc.extension_value("VRMC_vrm_animation").unwrap();
    assert_eq!(ext["specVersion"], "1.0");
    let bones = ext["humanoid"]["humanBones"].as_object().unwrap();
    assert_eq!(bones.len(), 16, "17 mapped bones minus leftEye");
    assert!(!bones.contains_key("leftEye"));
    let nodes: Vec<_> = doc.nodes().collect();
    let sk = &take.skeleton;
    for (name, v) in bones {
        let bone = HumanBone::from_vrm1_name(name).unwrap();
        let node = &nodes[v["node"].as_u64().unwrap() as usize];
        assert_eq!(
            node.name(),
            Some(sk.names[map.joint(bone).unwrap()].as_str()),
            "{name}"
        );
    }
    // Kept: mapped joints and their ancestors (twist); dropped: prop, eyeL.
    let names: Vec<&str> = nodes.iter().map(|n| n.name().unwrap()).collect();
    assert!(names.contains(&"twist") && !names.contains(&"prop") && !names.contains(&"eyeL"));
    assert_eq!(names.len(), 17);
    // Rest TRS equal the take's rest.
    for n in &nodes {
        let j = sk.find(n.name().unwrap()).unwrap();
        let (t, r, _) = n.transform().decomposed();
        assert!(Vec3::from(t).abs_diff_eq(sk.rest_local[j].translation, 1e-6));
        assert!(quat_close(
            Quat::from_array(r),
            sk.rest_local[j].rotation,
            1e-6
        ));
    }
    // Keys equal the take's rotations (hips is joint 0: its keys are the
    // pose's own rotation and root translation).
    let anim = doc.animations().next().unwrap();
    assert_eq!(anim.name(), Some("wave"));
    let mut rotated = Vec::new();
    for c in anim.channels() {
        let node = c.target().node();
        let j = sk.find(node.name().unwrap()).unwrap();
        let r = c.reader(|_| Some(&blob[..]));
        let times: Vec<f32> = r.read_inputs().unwrap().collect();
        assert_eq!(times.len(), 5);
        assert!((times[4] - 4.0 / 30.0).abs() < 1e-7);
        match r.read_outputs().unwrap() {
            ReadOutputs::Rotations(q) => {
                rotated.push(j);
                for (f, q) in q.into_f32().enumerate() {
                    assert!(
                        quat_close(
                            Quat::from_array(q),
                            take.frames[f].local_rotations[j].normalize(),
                            1e-6
                        ),
                        "{} frame {f}",
                        sk.names[j]
                    );
                }
            }
            ReadOutputs::Translations(t) => {
                assert_eq!(node.name(), Some("hips"), "only hips translates");
                for (f, t) in t.enumerate() {
                    assert!(Vec3::from(t).abs_diff_eq(take.frames[f].root_translation, 1e-6));
                }
            }
            _ => panic!("no scale channels in a VRMA"),
        }
    }
    // Every mapped bone (but leftEye) rotates; so does the moving twist joint.
    rotated.sort();
    let mut want: Vec<usize> = bones
        .keys()
        .map(|b| map.joint(HumanBone::from_vrm1_name(b).unwrap()).unwrap())
        .collect();
    want.push(sk.find("twist").unwrap());
    want.sort();
    assert_eq!(rotated, want);
}

#[test]
fn vrma_folds_joints_above_hips_into_hips() {
    // With a moving Root above hips, the file's world transforms of hips and
    // everything below must still equal the take's FK.
    let (skeleton, map) = humanoid_rig(true);
    let take = humanoid_take(skeleton);
    let glb = write_vrma(&take, &map).unwrap();
    dump("wave_root.vrma", &glb);
    let (doc, blob) = parse(&glb);
    let anim = doc.animations().next().unwrap();
    assert!(
        anim.channels()
            .all(|c| c.target().node().name() != Some("Root")),
        "no channel above hips"
    );
    let sk = &take.skeleton;
    let mut fk = vec![Affine3A::IDENTITY; sk.len()];
    for f in 0..take.frames.len() {
        sk.world_transforms(&take.frames[f], &mut fk);
        let file = vrma_worlds(&doc, &blob, f);
        for (name, m) in &file {
            if name == "Root" {
                continue;
            }
            let j = sk.find(name).unwrap();
            assert!(m.abs_diff_eq(Mat4::from(fk[j]), 1e-5), "{name} frame {f}");
        }
    }
}

#[test]
fn vrma_errors() {
    let (skeleton, map) = humanoid_rig(false);
    let mut take = humanoid_take(skeleton);
    let hand = take.skeleton.find("handR").unwrap();
    take.frames[3].local_rotations[hand].w = f32::NAN;
    let err = write_vrma(&take, &map).unwrap_err().to_string();
    assert!(err.contains("frame 3") && err.contains("'handR'"), "{err}");

    let (skeleton, mut map) = humanoid_rig(false);
    let take = humanoid_take(skeleton);
    map.joint_of[HumanBone::LeftFoot.index()] = None;
    let err = write_vrma(&take, &map).unwrap_err().to_string();
    assert!(err.contains("leftFoot"), "{err}");

    let (skeleton, mut map) = humanoid_rig(false);
    let mut take = humanoid_take(skeleton);
    map.joint_of[HumanBone::Neck.index()] = Some(99);
    assert!(write_vrma(&take, &map)
        .unwrap_err()
        .to_string()
        .contains("neck"));
    map.joint_of[HumanBone::Neck.index()] = None;
    take.frames.clear();
    assert!(write_vrma(&take, &map)
        .unwrap_err()
        .to_string()
        .contains("no frames"));
}

//! The glTF / GLB / VRM / VRMA reader on the shared real files: counts
//! measured once from the files, invariants every avatar must satisfy,
//! closed-form animation samples of Khronos SimpleSkin, and corruption
//! (required extensions, truncation, mutation) that must fail cleanly.

use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};
use selftouch::avatar::{Avatar, MeshBinding};
use selftouch::io::gltf::{detect_format, read_avatar, read_take};
use selftouch::{ErrorKind, HumanBone, SourceFormat};

fn data() -> Option<PathBuf> {
    let d = selftouch::shared_data_dir();
    if d.is_none() {
        eprintln!("shared data folder absent: skipping");
    }
    d
}

fn load(rel: &str) -> Option<Avatar> {
    let path = data()?.join(rel);
    let bytes = std::fs::read(&path).unwrap();
    let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
    let a = read_avatar(&bytes, path.parent(), &stem).unwrap_or_else(|e| panic!("{rel}: {e}"));
    check_invariants(rel, &a);
    Some(a)
}

/// What every avatar must satisfy whatever the file.
fn check_invariants(rel: &str, a: &Avatar) {
    let n = a.skeleton.len();
    assert_eq!(a.node_of_joint.len(), n, "{rel}");
    for m in &a.meshes {
        let nv = m.positions.len();
        assert!(
            m.positions.iter().all(|p| p.is_finite()),
            "{rel} {}: finite positions",
            m.name
        );
        assert_eq!(m.normals.len(), nv, "{rel} {}", m.name);
        assert!(
            m.normals.iter().all(|v| (v.length() - 1.0).abs() < 1e-3),
            "{rel} {}: unit normals",
            m.name
        );
        assert!(m.uvs.is_empty() || m.uvs.len() == nv);
        assert_eq!(m.indices.len() % 3, 0);
        assert!(
            m.indices.iter().all(|&i| (i as usize) < nv),
            "{rel} {}: indices in range",
            m.name
        );
        if let Some(mat) = m.material {
            assert!(mat < a.materials.len());
        }
        match &m.binding {
            MeshBinding::Skinned { joints, weights } => {
                assert_eq!(joints.len(), nv);
                assert_eq!(weights.len(), nv);
                for (j, w) in joints.iter().zip(weights) {
                    let sum: f32 = w.iter().sum();
                    assert!(
                        (sum - 1.0).abs() < 1e-5,
                        "{rel} {}: weight sum {sum}",
                        m.name
                    );
                    assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0));
                    assert!(j.iter().all(|&k| (k as usize) < n));
                }
            }
            MeshBinding::Rigid { joint } => assert!(*joint < n),
            MeshBinding::Static => {}
        }
    }
    for mat in &a.materials {
        if let Some(i) = mat.base_color_image {
            assert!(i < a.images.len());
        }
    }
    for &(_, j) in &a.humanoid_hints {
        assert!(j < n);
    }
    for t in &a.animations {
        assert!(t.frame_time_s > 0.0);
        assert!(!t.frames.is_empty());
        for f in &t.frames {
            assert_eq!(f.local_rotations.len(), n);
            assert!(f.is_finite(), "{rel} take {}", t.name);
        }
    }
}

fn vertices(a: &Avatar) -> Vec<usize> {
    a.meshes.iter().map(|m| m.positions.len()).collect()
}

/// Vertical extent of all mesh vertices, metres.
fn mesh_height(a: &Avatar) -> f32 {
    let ys = a
        .meshes
        .iter()
        .flat_map(|m| m.positions.iter().map(|p| p.y));
    let (lo, hi) = ys.fold((f32::MAX, f32::MIN), |(l, h), y| (l.min(y), h.max(y)));
    hi - lo
}

fn hint(a: &Avatar, b: HumanBone) -> Option<usize> {
    a.humanoid_hints
        .iter()
        .find(|(x, _)| *x == b)
        .map(|&(_, j)| j)
}

fn joint_y(a: &Avatar, j: usize) -> f32 {
    a.skeleton.rest_positions()[j].y
}

#[test]
fn simple_skin_structure_and_animation() {
    let Some(a) = load("avatars/conformance/khronos_SimpleSkin.gltf") else {
        return;
    };
    assert_eq!(a.format, SourceFormat::Gltf);
    assert_eq!(a.skeleton.len(), 2);
    assert_eq!(vertices(&a), vec![10]);
    // Both joints bind at y = 1 (IBMs translate by −1 in y).
    let p = a.skeleton.rest_positions();
    assert!(p[0].abs_diff_eq(Vec3::Y, 1e-6) && p[1].abs_diff_eq(Vec3::Y, 1e-6));
    assert_eq!(a.animations.len(), 1);
    let t = &a.animations[0];
    // Keys every 0.5 s (spacing above 1/10 s) → sampled at 30 Hz; last key 5.5 s → 166 frames.
    assert!((t.frame_time_s - 1.0 / 30.0).abs() < 1e-7);
    assert_eq!(t.frames.len(), 166);
    let j = a.node_of_joint.iter().position(|&n| n == 2).unwrap();
    // Key 1 is (0, 0, 0.383, 0.924): a rotation about Z by θ1 = 2·atan2(0.383, 0.924) ≈ 45°.
    let th1 = 2.0 * 0.383f32.atan2(0.924);
    let expect = |frame: usize, angle: f32| {
        let q = t.frames[frame].local_rotations[j];
        let e = Quat::from_rotation_z(angle);
        assert!(q.dot(e).abs() > 1.0 - 1e-6, "frame {frame}: {q:?} vs {e:?}");
    };
    expect(0, 0.0);
    expect(6, 0.4 * th1); // 0.2 s: 40 % of the way from identity (0 s) to key 1 (0.5 s), slerp.
    expect(15, th1); // 0.5 s: key 1 itself.
    expect(38, std::f32::consts::FRAC_PI_2); // 1.267 s: between two equal 90° keys.
    expect(100, -(2.0 / 3.0) * th1); // 3.333 s: ⅔ from identity (3 s) to −θ1 (3.5 s).
    expect(165, 0.0);
    // Joint 0 is not animated: it keeps its rest rotation.
    assert_eq!(
        t.frames[50].local_rotations[0],
        a.skeleton.rest_local[0].rotation
    );
}

#[test]
fn nan_weights_asset_is_repaired_with_counts() {
    let Some(a) = load("avatars/conformance/quaternius_umw_Adventurer_fbx2gltf_NaNweights.glb")
    else {
        return;
    };
    assert_eq!(a.format, SourceFormat::Glb);
    assert_eq!(a.skeleton.len(), 53);
    assert_eq!(a.meshes.len(), 16);
    assert_eq!(vertices(&a).iter().sum::<usize>(), 14293);
    // One warning per repaired primitive, whose counts add up to the 1,860 NaN vertices.
    let counts: usize = a
        .warnings
        .iter()
        .filter(|w| w.context.contains("primitive") && w.message.contains("NaN"))
        .map(|w| {
            w.message
                .split_whitespace()
                .next()
                .unwrap()
                .parse::<usize>()
                .unwrap()
        })
        .sum();
    assert_eq!(counts, 1860);
    assert!(a.warnings.iter().any(|w| w.message.contains("1860")));
    // FBX conversion: Z-up centimetre bind space placed upright by the scene: ~1.8 m tall.
    let h = mesh_height(&a);
    assert!((1.7..1.9).contains(&h), "height {h}");
}

#[test]
fn adventurer_rest_is_the_bind_pose_not_the_node_pose() {
    let Some(a) = load("avatars/quaternius_umw_Adventurer.gltf") else {
        return;
    };
    assert_eq!(a.skeleton.len(), 63);
    assert_eq!(a.meshes.len(), 17);
    assert_eq!(a.animations.len(), 24);
    let h = mesh_height(&a);
    assert!((1.7..1.9).contains(&h), "height {h}");
    let w = a
        .warnings
        .iter()
        .find(|w| w.message.contains("node pose differs"))
        .expect("node-pose warning");
    assert!(w.message.contains("UpperArm"), "{w}");
    // T-pose bind: the left upper arm → lower arm bone is horizontal in the rest pose
    // (its vertical drop is a small fraction of its length).
    let ua = a.skeleton.find("UpperArm.L").unwrap();
    let la = a.skeleton.find("LowerArm.L").unwrap();
    let p = a.skeleton.rest_positions();
    let d = p[la] - p[ua];
    assert!(d.y.abs() < 0.2 * d.length(), "upper arm direction {d:?}");
    // No VRM hints: the hips is guessed (the fork's big child) and its
    // translation becomes root motion: the walk's hips bob is a few centimetres.
    let walk = a
        .animations
        .iter()
        .find(|t| t.name == "Walk")
        .expect("Walk take");
    let ys: Vec<f32> = walk.frames.iter().map(|f| f.root_translation.y).collect();
    let bob =
        ys.iter().cloned().fold(f32::MIN, f32::max) - ys.iter().cloned().fold(f32::MAX, f32::min);
    assert!((0.005..0.2).contains(&bob), "hips bob {bob}");
}

#[test]
fn mannequiny_knight_and_orangejuice() {
    if let Some(a) = load("avatars/gdquest_mannequiny-0.3.0.glb") {
        assert_eq!(a.skeleton.len(), 46);
        assert_eq!(vertices(&a), vec![7232, 64, 3070]);
        assert_eq!(a.animations.len(), 10);
        let h = mesh_height(&a);
        assert!((1.7..1.9).contains(&h), "mannequiny height {h}");
    }
    if let Some(a) = load("avatars/quaternius_KnightCharacter.glb") {
        assert_eq!(a.skeleton.len(), 33);
        assert_eq!(vertices(&a), vec![880, 238, 940]);
        assert_eq!(a.animations.len(), 12);
        // Chibi: the head joint sits at about 0.74 of the standing height.
        let head = a.skeleton.find("Head").unwrap();
        let ratio = joint_y(&a, head) / mesh_height(&a);
        assert!((0.65..0.8).contains(&ratio), "head ratio {ratio}");
    }
    if let Some(a) = load("avatars/orangejuice_male_base_mesh.glb") {
        assert_eq!(a.skeleton.len(), 57);
        assert_eq!(vertices(&a), vec![1226]);
        let h = mesh_height(&a);
        assert!((1.9..2.0).contains(&h), "orangejuice height {h}");
    }
}

#[test]
fn vrm0_godette_hints_and_materials() {
    let Some(a) = load("avatars/godot-vrm_Godette_vrm_v4.vrm") else {
        return;
    };
    assert_eq!(a.format, SourceFormat::Vrm0);
    assert_eq!(a.skeleton.len(), 68);
    assert_eq!(vertices(&a), vec![630, 2479, 2479, 2479]);
    assert_eq!(a.humanoid_hints.len(), 45);
    assert_eq!(a.name, "Low-Poly Godette");
    // 0.x leftThumbProximal is 1.0 leftThumbMetacarpal: the metacarpal is
    // hinted and is the parent of the hinted proximal.
    let meta = hint(&a, HumanBone::LeftThumbMetacarpal).expect("leftThumbMetacarpal");
    let prox = hint(&a, HumanBone::LeftThumbProximal).expect("leftThumbProximal");
    assert_eq!(a.skeleton.parents[prox], Some(meta));
    assert!(
        hint(&a, HumanBone::LeftRingProximal).is_none(),
        "Godette has no ring finger"
    );
    assert!(a
        .warnings
        .iter()
        .any(|w| w.message.contains("morph targets")));
    assert!(a.materials.iter().any(|m| m.base_color_image.is_some()));
    assert_eq!(a.images.len(), 5);
    assert!(a
        .images
        .iter()
        .all(|i| !i.bytes.is_empty() && i.mime.starts_with("image/")));
    let h = mesh_height(&a);
    assert!((1.4..1.6).contains(&h), "height {h}");
}

#[test]
fn vrm1_robot_is_rigid_and_fully_hinted() {
    let Some(a) = load("avatars/vrm-addon_debug_robot.vrm") else {
        return;
    };
    assert_eq!(a.format, SourceFormat::Vrm1);
    assert_eq!(a.skeleton.len(), 54);
    assert_eq!(a.meshes.len(), 66);
    assert!(a
        .meshes
        .iter()
        .all(|m| matches!(m.binding, MeshBinding::Rigid { .. })));
    assert_eq!(a.humanoid_hints.len(), 53);
    for side in ["left", "right"] {
        for d in ["Thumb", "Index", "Middle", "Ring", "Little"] {
            let segs: &[&str] = if d == "Thumb" {
                &["Metacarpal", "Proximal", "Distal"]
            } else {
                &["Proximal", "Intermediate", "Distal"]
            };
            for s in segs {
                let b = HumanBone::from_vrm1_name(&format!("{side}{d}{s}")).unwrap();
                assert!(hint(&a, b).is_some(), "{b:?}");
            }
        }
    }
    // ~1.5 m: feet near 0, head at 1.56, hands at 1.5 (T-pose).
    let head = joint_y(&a, hint(&a, HumanBone::Head).unwrap());
    let foot = joint_y(&a, hint(&a, HumanBone::LeftFoot).unwrap());
    assert!(
        (1.4..1.7).contains(&(head - foot + 0.06)),
        "head {head} foot {foot}"
    );
}

#[test]
fn small_vrm_files() {
    if let Some(a) = load("avatars/vrm-spec_VRMC_materials_mtoon_UV_Animation_Test.vrm") {
        assert_eq!(a.format, SourceFormat::Vrm1);
        assert_eq!(
            (a.skeleton.len(), a.meshes.len(), a.humanoid_hints.len()),
            (55, 3, 53)
        );
        assert!(a
            .meshes
            .iter()
            .all(|m| !matches!(m.binding, MeshBinding::Skinned { .. })));
    }
    if let Some(a) = load("avatars/conformance/vrm-addon_minimal.vrm") {
        assert_eq!(a.format, SourceFormat::Vrm0);
        assert_eq!(
            (a.skeleton.len(), a.meshes.len(), a.humanoid_hints.len()),
            (17, 0, 17)
        );
        assert!(selftouch::skeleton::REQUIRED_BONES
            .iter()
            .all(|&b| hint(&a, b).is_some()));
    }
    if let Some(a) = load("avatars/conformance/vrm-addon_sphere.vrm") {
        assert_eq!(a.format, SourceFormat::Vrm0);
        assert_eq!(
            (a.skeleton.len(), vertices(&a), a.humanoid_hints.len()),
            (23, vec![1984], 22)
        );
    }
    if let Some(a) =
        load("avatars/conformance/vrm-spec_VRMC_vrm_expressions_isBinary_Overrides.vrm")
    {
        assert_eq!(a.format, SourceFormat::Vrm1);
        assert_eq!(
            (a.skeleton.len(), vertices(&a), a.humanoid_hints.len()),
            (22, vec![4; 4], 22)
        );
    }
}

fn take(rel: &str) -> Option<Vec<selftouch::Take>> {
    let path = data()?.join(rel);
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(detect_format(&bytes), Some(SourceFormat::Vrma));
    Some(read_take(&bytes, path.parent(), "t").unwrap_or_else(|e| panic!("{rel}: {e}")))
}

#[test]
fn vrma_takes() {
    if let Some(t) = take("takes/three-vrm_idle_loop.vrma") {
        assert_eq!(t.len(), 1);
        let t = &t[0];
        assert_eq!(t.format, SourceFormat::Vrma);
        assert_eq!(t.humanoid_hints.len(), 22);
        // 250 keys 1/24 s apart (uniform): sampled on that grid, 10.4 s.
        assert_eq!(t.frames.len(), 250);
        assert!((t.frame_time_s - 1.0 / 24.0).abs() < 1e-4);
        assert!((t.duration_s() - 10.4).abs() < 0.05, "{}", t.duration_s());
        // The hips translation (hips is not joint 0 here) moves the root over the take.
        let hips = t
            .humanoid_hints
            .iter()
            .find(|(b, _)| *b == HumanBone::Hips)
            .unwrap()
            .1;
        assert_ne!(hips, 0);
        let moved = t
            .frames
            .iter()
            .any(|f| f.root_translation.distance(t.frames[0].root_translation) > 1e-4);
        assert!(moved);
    }
    if let Some(t) = take("takes/three-vrm_test.vrma") {
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].humanoid_hints.len(), 51);
        assert!(t[0].frames.iter().all(|f| f.is_finite()));
    }
}

#[test]
fn detect_formats_of_all_files() {
    let Some(d) = data() else { return };
    let cases = [
        ("avatars/gdquest_mannequiny-0.3.0.glb", SourceFormat::Glb),
        ("avatars/quaternius_umw_Adventurer.gltf", SourceFormat::Gltf),
        ("avatars/godot-vrm_Godette_vrm_v4.vrm", SourceFormat::Vrm0),
        ("avatars/vrm-addon_debug_robot.vrm", SourceFormat::Vrm1),
        ("takes/three-vrm_test.vrma", SourceFormat::Vrma),
    ];
    for (rel, f) in cases {
        assert_eq!(
            detect_format(&std::fs::read(d.join(rel)).unwrap()),
            Some(f),
            "{rel}"
        );
    }
    assert_eq!(detect_format(b"not a model"), None);
    // A file without animations is no take.
    let e = read_take(
        &std::fs::read(d.join("avatars/orangejuice_male_base_mesh.glb")).unwrap(),
        None,
        "x",
    )
    .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Invalid);
}

/// Splits a GLB into (JSON value, BIN chunk).
fn split_glb(b: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let jl = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&b[20..20 + jl]).unwrap();
    let bin = if b.len() > 28 + jl {
        b[28 + jl..].to_vec()
    } else {
        Vec::new()
    };
    (json, bin)
}

fn make_glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes());
    out.extend(&j);
    if !bin.is_empty() {
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(0x004E_4942u32.to_le_bytes());
        out.extend(bin);
    }
    out
}

#[test]
fn required_draco_is_unsupported_by_name() {
    let Some(d) = data() else { return };
    let b = std::fs::read(d.join("avatars/conformance/vrm-addon_sphere.vrm")).unwrap();
    let (mut json, bin) = split_glb(&b);
    // Re-packed unchanged, the file still loads: the GLB writer is right.
    read_avatar(&make_glb(&json, &bin), None, "sphere").unwrap();
    for ext in [
        "KHR_draco_mesh_compression",
        "EXT_meshopt_compression",
        "KHR_mesh_quantization",
        "KHR_texture_basisu",
        "ACME_unknown",
    ] {
        json["extensionsRequired"] = serde_json::json!([ext]);
        json["extensionsUsed"] = serde_json::json!([ext, "VRM"]);
        let e = read_avatar(&make_glb(&json, &bin), None, "sphere").unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported, "{e}");
        assert!(e.to_string().contains(ext), "{e}");
    }
    // Merely *used* unknown extensions only warn.
    json.as_object_mut().unwrap().remove("extensionsRequired");
    json["extensionsUsed"] = serde_json::json!(["ACME_unknown", "VRM"]);
    let a = read_avatar(&make_glb(&json, &bin), None, "sphere").unwrap();
    assert!(a
        .warnings
        .iter()
        .any(|w| w.message.contains("ACME_unknown")));
}

#[test]
fn broken_references_name_where() {
    let Some(d) = data() else { return };
    let b = std::fs::read(d.join("avatars/conformance/vrm-addon_sphere.vrm")).unwrap();
    let (json, bin) = split_glb(&b);
    // An accessor count far past its buffer view.
    let mut j = json.clone();
    let pos = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap();
    j["accessors"][pos as usize]["count"] = serde_json::json!(1_000_000);
    let e = read_avatar(&make_glb(&j, &bin), None, "s").unwrap_err();
    assert!(e.to_string().contains(&format!("accessor {pos}")), "{e}");
    // A humanoid node out of range.
    let mut j = json.clone();
    j["extensions"]["VRM"]["humanoid"]["humanBones"][0]["node"] = serde_json::json!(999);
    let e = read_avatar(&make_glb(&j, &bin), None, "s").unwrap_err();
    assert!(e.to_string().contains("999"), "{e}");
    // The BIN chunk cut short.
    let e = read_avatar(&make_glb(&json, &bin[..bin.len() / 2]), None, "s").unwrap_err();
    assert!(e.to_string().contains("buffer 0"), "{e}");
}

/// xorshift64*: a tiny deterministic PRNG for the mutation test.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn json_range(b: &[u8]) -> (usize, usize) {
    if b.starts_with(b"glTF") && b.len() >= 20 {
        let jl = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
        (20, (20 + jl).min(b.len()))
    } else {
        (0, b.len())
    }
}

#[test]
fn mutated_files_never_panic() {
    let Some(d) = data() else { return };
    let mut files: Vec<PathBuf> = Vec::new();
    for sub in ["avatars", "avatars/conformance", "takes"] {
        for e in std::fs::read_dir(d.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() && p.extension().is_some_and(|x| x != "bvh") {
                files.push(p);
            }
        }
    }
    files.sort();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut total = 0;
    for p in &files {
        let orig = std::fs::read(p).unwrap();
        // Fewer mutations for big files keeps the test short in debug builds.
        let n = match orig.len() {
            0..=200_000 => 30,
            200_001..=1_000_000 => 12,
            _ => 4,
        };
        let (js, je) = json_range(&orig);
        for k in 0..n {
            let mut b = orig.clone();
            match k % 4 {
                0 => b.truncate(rng.below(b.len())),
                1 => {
                    for _ in 0..1 + rng.below(8) {
                        let i = rng.below(b.len());
                        b[i] ^= 1 << rng.below(8);
                    }
                }
                _ => {
                    // Change a few digits of the JSON: usually still valid JSON
                    // with wrong counts, offsets and indices.
                    for _ in 0..1 + rng.below(4) {
                        let digits: Vec<usize> = (0..64)
                            .map(|_| js + rng.below(je - js))
                            .filter(|&i| b[i].is_ascii_digit())
                            .collect();
                        if let Some(&i) = digits.first() {
                            b[i] = b'0' + rng.below(10) as u8;
                        }
                    }
                    if k % 4 == 3 && je < b.len() {
                        // And corrupt the binary data too.
                        for _ in 0..16 {
                            let i = je + rng.below(b.len() - je);
                            b[i] = rng.next() as u8;
                        }
                    }
                }
            }
            let base: Option<&Path> = p.parent();
            let r = std::panic::catch_unwind(|| {
                let _ = detect_format(&b);
                if let Ok(a) = read_avatar(&b, base, "m") {
                    check_invariants("mutant", &a);
                }
                let _ = read_take(&b, base, "m");
            });
            assert!(r.is_ok(), "{} mutation {k} panicked", p.display());
            total += 1;
        }
    }
    assert!(total >= 200, "{total} mutations");
}

/// Paths (as JSON pointers) of every integer in `v`.
fn integer_paths(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Number(n) if n.is_u64() => out.push(at),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                integer_paths(x, format!("{at}/{i}"), out);
            }
        }
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                integer_paths(
                    x,
                    format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                );
            }
        }
        _ => {}
    }
}

#[test]
fn structurally_mutated_json_never_panics() {
    // Integers in glTF JSON are indices, counts, offsets, strides and
    // component types: replacing them with edge values reaches the reader's
    // range checks (a byte flip mostly breaks the JSON syntax instead).
    let Some(d) = data() else { return };
    let files = [
        "avatars/conformance/khronos_SimpleSkin.gltf",
        "avatars/conformance/vrm-addon_minimal.vrm",
        "avatars/conformance/vrm-addon_sphere.vrm",
        "avatars/conformance/vrm-spec_VRMC_vrm_expressions_isBinary_Overrides.vrm",
        "avatars/vrm-addon_debug_robot.vrm",
        "avatars/orangejuice_male_base_mesh.glb",
        "takes/three-vrm_test.vrma",
        "avatars/godot-vrm_Godette_vrm_v4.vrm",
    ];
    let mut rng = Rng(0x1234_5678_9ABC_DEF1);
    let mut errors = 0;
    let mut total = 0;
    for rel in files {
        let orig = std::fs::read(d.join(rel)).unwrap();
        let glb = orig.starts_with(b"glTF");
        let (json, bin) = if glb {
            split_glb(&orig)
        } else {
            (serde_json::from_slice(&orig).unwrap(), Vec::new())
        };
        let mut paths = Vec::new();
        integer_paths(&json, String::new(), &mut paths);
        for k in 0..40 {
            let mut j = json.clone();
            for _ in 0..1 + rng.below(3) {
                let p = &paths[rng.below(paths.len())];
                let old = j.pointer(p).and_then(|v| v.as_u64()).unwrap_or(0);
                let new = [
                    0,
                    1,
                    3,
                    7,
                    255,
                    65_535,
                    1 << 22,
                    4_294_967_295,
                    1 << 40,
                    old + 1,
                    old * 2,
                    old.saturating_sub(1),
                ][rng.below(12)];
                if let Some(v) = j.pointer_mut(p) {
                    *v = serde_json::json!(new);
                }
            }
            let bytes = if glb {
                make_glb(&j, &bin)
            } else {
                serde_json::to_vec(&j).unwrap()
            };
            let r = std::panic::catch_unwind(|| match read_avatar(&bytes, None, "m") {
                Ok(a) => {
                    check_invariants("mutant", &a);
                    false
                }
                Err(e) => {
                    assert!(!e.context.is_empty() || !e.message.is_empty());
                    true
                }
            });
            match r {
                Ok(failed) => errors += failed as usize,
                Err(_) => panic!("{rel} structural mutation {k} panicked"),
            }
            total += 1;
        }
    }
    // Most mutations must be caught as errors, not silently accepted.
    assert!(errors * 3 > total, "{errors} errors out of {total}");
}

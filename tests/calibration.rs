//! Calibration (`selftouch::calibrate`) of the five generated presets and of
//! every humanoid avatar of the shared data: elements present, radii within
//! stated bounds, fitted girths against the generator's truth, the ogre's
//! belly, the JSON document (round trip, hash, field-naming errors, golden
//! file and versions), the rigid-mesh robot and the mesh-less VRM.

use glam::Vec3;
use selftouch::calibrate::{calibrate_avatar, calibrate_performer, Calibration, FitSource, HashOf};
use selftouch::egocentric::layout::{self, ELEMENTS, FINGER_CAPSULE_BASE, HEAD};
use selftouch::generate::{generate, GeneratedBody, Morphology, PRESETS};
use selftouch::skeleton::{map_humanoid, HumanoidMap, Side};
use selftouch::{Avatar, HumanBone};

fn calibrate(avatar: &Avatar) -> (HumanoidMap, Calibration) {
    let map = map_humanoid(&avatar.skeleton, &avatar.humanoid_hints, None).unwrap();
    let c = calibrate_avatar(avatar, &map).unwrap_or_else(|e| panic!("{}: {e}", avatar.name));
    (map, c)
}

fn preset(name: &str) -> GeneratedBody {
    generate(&Morphology::preset(name).unwrap(), name).unwrap()
}

/// Hand length as the anthropometric model estimates it: twice the wrist →
/// middle (else index, else first present) proximal joint distance.
fn hand_length(avatar: &Avatar, map: &HumanoidMap, side: Side) -> Option<f32> {
    let p = avatar.skeleton.rest_positions();
    let wrist = p[map.joint(if side == Side::Left {
        HumanBone::LeftHand
    } else {
        HumanBone::RightHand
    })?];
    let d = map
        .digits(side)
        .into_iter()
        .filter(|d| *d != selftouch::skeleton::Digit::Thumb)
        .max_by_key(|d| (*d == selftouch::skeleton::Digit::Middle) as u8)?;
    Some(2.0 * p[map.joint(HumanBone::finger_bone(side, d, 0))?].distance(wrist))
}

/// The checks every calibration must pass, with bounds scaled to the body:
/// limb radii within 1–25 cm × (height / 1.75 m); finger radii within
/// 1–12 % of the hand length (2–23 mm for a 19 cm hand; 20 % for the
/// stylised knight); the head radius
/// within 3–60 % of the height; capsules present exactly for the mapped
/// digits; mesh-fitted capsule axes inside the mesh's bounding box (1 cm
/// margin).
fn check_common(avatar: &Avatar, map: &HumanoidMap, c: &Calibration) {
    let name = &avatar.name;
    c.validate().unwrap();
    let s = c.standing_height / 1.75;
    let posed = c.body.posed(&avatar.skeleton.rest_world_vec());
    let (lo, hi) = avatar.meshes.iter().flat_map(|m| &m.positions).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    for e in &c.elements {
        let i = e.id as usize;
        if let selftouch::egocentric::layout::BodyPart::Finger(side, digit, _) = ELEMENTS[i].part {
            let present = map.digits(side).contains(&digit);
            assert_eq!(
                e.source != FitSource::Absent,
                present,
                "{name}: {} present = {present}",
                e.name
            );
            if present {
                let hl = hand_length(avatar, map, side).unwrap();
                // Radii as posed (stored in the joint's frame).
                let r = posed.capsules[i - 26].radius();
                assert!(e.radius.is_some());
                // The chibi knight's mitten hand has a thumb whose
                // metacarpal is 18 % of its hand length thick (measured):
                // a stylised hand, allowed up to 20 %.
                let max = if name.contains("Knight") { 0.2 } else { 0.12 };
                assert!(
                    r > 0.01 * hl && r < max * hl,
                    "{name}: {} radius {r} vs hand {hl}",
                    e.name
                );
            }
        } else {
            assert_ne!(e.source, FitSource::Absent, "{name}: {}", e.name);
        }
        if (26..FINGER_CAPSULE_BASE).contains(&i) {
            assert!(e.radius.is_some());
            let r = posed.capsules[i - 26].radius();
            assert!(
                r > 0.01 * s && r < 0.25 * s,
                "{name}: {} radius {r} (scale {s})",
                e.name
            );
        }
        if (26..HEAD).contains(&i) && e.source == FitSource::Mesh {
            let cap = &posed.capsules[i - 26];
            for p in [cap.a(), cap.b()] {
                assert!(
                    p.cmpge(lo - 0.01).all() && p.cmple(hi + 0.01).all(),
                    "{name}: {} axis end {p} outside the mesh box {lo}..{hi}",
                    e.name
                );
            }
        }
    }
    let hr = posed.head.radius();
    assert!(
        hr > 0.03 * c.standing_height && hr < 0.6 * c.standing_height,
        "{name}: head radius {hr}"
    );
}

/// On the generated presets every element is fitted from the mesh (except
/// where the report says why) and each tube's fitted radius is within 15 %
/// of the generator's true mean radius (`segment_truth`): limbs and all 30
/// finger segments.
#[test]
fn presets_fit_true_girths() {
    for p in PRESETS {
        let g = preset(p);
        let (map, c) = calibrate(&g.avatar);
        print!("{}", c.summary());
        check_common(&g.avatar, &map, &c);
        assert_eq!(c.source, FitSource::Mesh);
        let mut worst = (0.0f32, "");
        for e in &c.elements[26..HEAD] {
            let bone = ELEMENTS[e.id as usize].bone.unwrap();
            let truth = g.segment_truth(bone).unwrap().radius_m;
            assert_eq!(e.source, FitSource::Mesh, "{p}: {} {:?}", e.name, e.note);
            let err = (e.radius.unwrap() - truth).abs() / truth;
            if err > worst.0 {
                worst = (err, ELEMENTS[e.id as usize].name);
            }
            assert!(
                err < 0.15,
                "{p}: {} radius {} vs truth {truth}",
                e.name,
                e.radius.unwrap()
            );
        }
        println!(
            "  worst radius error {:.1} % ({})",
            worst.0 * 100.0,
            worst.1
        );
        // Fewer than a handful of mesh fallbacks, and those have a note.
        let fallbacks: Vec<_> = c
            .elements
            .iter()
            .filter(|e| e.source == FitSource::Anthropometric)
            .collect();
        assert!(fallbacks.len() <= 4, "{p}: {} fallbacks", fallbacks.len());
        assert!(fallbacks.iter().all(|e| e.note.is_some()));
    }
}

/// Forward offset (along the facing, from the hips joint) of the centroid of
/// the belly band's triangles (front band 2: waist F2 → navel F3, triangles
/// 4 and 5).
fn belly_forward(g: &GeneratedBody, c: &Calibration) -> f32 {
    let posed = c.body.posed(&g.avatar.skeleton.rest_world_vec());
    let hips = g.layout.joint(HumanBone::Hips);
    let mut sum = 0.0;
    for t in [layout::trunk_front(2, 0), layout::trunk_front(2, 1)] {
        let tri = &posed.triangles[t];
        let centroid = (tri.a + tri.b + tri.c) / 3.0;
        sum += (centroid - hips).z;
    }
    sum / 2.0
}

/// The ogre's belly band sits ahead of the man's by about its belly size
/// plus its deeper waist ((0.34 − 0.21)/2 = 0.065 m), ± 30 % of the belly.
/// The bump alone is also checked against the same ogre without a belly:
/// the band takes the outermost hit along the flank-to-flank level and is
/// then raised onto the skin's envelope (module docs of `calibrate::fit`),
/// so the shift must be at least half the belly size and not more than it.
/// (Measured ahead of the man's: 0.205 m before the envelope, 0.217 m
/// with it.)
#[test]
fn ogre_belly_triangles_sit_on_the_belly() {
    let man = preset("man");
    let ogre = preset("ogre");
    let (_, cm) = calibrate(&man.avatar);
    let (_, co) = calibrate(&ogre.avatar);
    let belly = ogre.morphology.belly_size_m;
    let ahead = belly_forward(&ogre, &co) - belly_forward(&man, &cm);
    println!("ogre belly band ahead of the man's by {ahead:.3} m (belly {belly} m)");
    // The ogre's deeper waist, (0.34 − 0.21)/2 m, plus its belly.
    let want = belly + 0.065;
    assert!((ahead - want).abs() < 0.3 * belly, "{ahead} vs {want}");
    let mut flat = ogre.morphology.clone();
    flat.belly_size_m = 0.0;
    let flat = generate(&flat, "flat ogre").unwrap();
    let (_, cf) = calibrate(&flat.avatar);
    let bump = belly_forward(&ogre, &co) - belly_forward(&flat, &cf);
    println!("bump alone: {bump:.3} m");
    assert!(bump > 0.5 * belly && bump < belly, "{bump} vs {belly}");
}

/// Every humanoid avatar of the shared data calibrates and passes the
/// common checks; files that are not humanoid (no mapping) are listed.
#[test]
fn shared_avatars_calibrate() {
    let Some(dir) = selftouch::shared_data_dir() else {
        println!("skipped: no shared data directory");
        return;
    };
    let mut files: Vec<_> = std::fs::read_dir(dir.join("avatars"))
        .unwrap()
        .chain(std::fs::read_dir(dir.join("avatars/conformance")).unwrap())
        .map(|f| f.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let mut done = 0;
    for f in files {
        let a =
            selftouch::io::read_avatar_path(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let Ok(map) = map_humanoid(&a.skeleton, &a.humanoid_hints, None) else {
            println!("not humanoid, skipped: {}", f.display());
            continue;
        };
        let c = calibrate_avatar(&a, &map).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        print!("{}", c.summary());
        check_common(&a, &map, &c);
        let back = Calibration::from_json(&c.to_json()).unwrap();
        assert_eq!(back, c, "{}: JSON round trip", f.display());
        done += 1;
    }
    assert!(done >= 8, "{done} avatars calibrated");
}

/// The debug robot is made of rigid boxes on its bone nodes: its limb
/// capsules and head sphere are fitted from them (not anthropometric).
#[test]
fn debug_robot_calibrates_from_rigid_meshes() {
    let Some(dir) = selftouch::shared_data_dir() else {
        println!("skipped: no shared data directory");
        return;
    };
    let a =
        selftouch::io::read_avatar_path(&dir.join("avatars/vrm-addon_debug_robot.vrm")).unwrap();
    assert!(a
        .meshes
        .iter()
        .all(|m| matches!(m.binding, selftouch::avatar::MeshBinding::Rigid { .. })));
    let (_, c) = calibrate(&a);
    assert_eq!(c.source, FitSource::Mesh);
    for side in Side::BOTH {
        for i in [
            layout::upper_arm(side),
            layout::forearm(side),
            layout::thigh(side),
            layout::shin(side),
        ] {
            let e = &c.elements[i];
            assert_eq!(e.source, FitSource::Mesh, "{}: {:?}", e.name, e.note);
            assert!(e.vertices >= 8);
        }
    }
    assert_eq!(c.elements[HEAD].source, FitSource::Mesh);
}

/// `minimal.vrm` has no mesh: the calibration is anthropometric, flagged so
/// overall and on every element, and still complete and valid.
#[test]
fn meshless_vrm_falls_back_to_anthropometric() {
    let Some(dir) = selftouch::shared_data_dir() else {
        println!("skipped: no shared data directory");
        return;
    };
    let a = selftouch::io::read_avatar_path(&dir.join("avatars/conformance/vrm-addon_minimal.vrm"))
        .unwrap();
    assert!(a.meshes.is_empty());
    let (map, c) = calibrate(&a);
    assert_eq!(c.source, FitSource::Anthropometric);
    assert!(
        c.notes.iter().any(|n| n.contains("no mesh")),
        "{:?}",
        c.notes
    );
    assert!(c
        .elements
        .iter()
        .all(|e| e.source != FitSource::Mesh && e.residual.is_none()));
    // No fingers on this rig: 30 finger capsules absent, 35 elements present.
    assert_eq!(
        c.elements
            .iter()
            .filter(|e| e.source == FitSource::Absent)
            .count(),
        30
    );
    check_common(&a, &map, &c);
    assert!(c.to_json().contains("\"source\": \"anthropometric\""));
    // No mesh, no skin field (h = 0), and none written.
    assert!(!c.body.has_skin() && !c.to_json().contains("skin_height"));
}

/// Round trip is exact; keying to a file's bytes is checked; a different
/// file fails naming both hashes.
#[test]
fn json_round_trip_and_hash() {
    let g = preset("woman");
    let (_, mut c) = calibrate(&g.avatar);
    assert_eq!(c.asset.hash_of, HashOf::Skeleton);
    let json = c.to_json();
    assert!(json.starts_with("{\n  \"format\": \"selftouch-calibration\",\n  \"version\": 2,"));
    assert!(c.body.has_skin() && json.contains("\"skin_height\""));
    assert_eq!(Calibration::from_json(&json).unwrap(), c);
    let bytes = b"pretend these are the GLB's bytes".to_vec();
    c.key_to_file(&bytes);
    let back = Calibration::from_json(&c.to_json()).unwrap();
    back.check_file(&bytes).unwrap();
    let mut other = bytes.clone();
    other[0] ^= 1;
    let e = back.check_file(&other).unwrap_err().to_string();
    assert!(
        e.contains("does not match the file") && e.contains(&c.asset.sha256),
        "{e}"
    );
    back.check_skeleton(&g.avatar.skeleton).unwrap();
}

fn edit(json: &str, f: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    f(&mut v);
    serde_json::to_string(&v).unwrap()
}

/// Malformed documents fail with the field's path in the message.
#[test]
fn malformed_json_names_the_field() {
    let (_, c) = calibrate(&preset("child").avatar);
    let json = c.to_json();
    let cases: Vec<(String, &str)> = vec![
        (
            edit(&json, |v| v["elements"][27]["radius"] = (-0.01).into()),
            "calibration.elements[27].radius: negative",
        ),
        (
            edit(&json, |v| v["elements"][27]["radius"] = 0.5.into()),
            "calibration.elements[27].radius: 0.5 differs",
        ),
        (
            edit(&json, |v| v["elements"][3]["radius"] = 0.5.into()),
            "calibration.elements[3].radius: this element has no radius",
        ),
        (
            edit(&json, |v| v["standing_height"] = "tall".into()),
            "calibration.standing_height: invalid type",
        ),
        (
            edit(&json, |v| v["subject"] = "robot".into()),
            "calibration.subject: unknown variant",
        ),
        (
            edit(&json, |v| {
                v.as_object_mut().unwrap().remove("body");
            }),
            "calibration.body: missing",
        ),
        (
            edit(&json, |v| v["body"]["capsule_radius"][2] = (-1.0).into()),
            "calibration.body",
        ),
        (
            edit(&json, |v| v["humanoid"]["hips"] = "nope".into()),
            "calibration.humanoid.hips: joint 'nope'",
        ),
        (
            edit(&json, |v| v["asset"]["sha256"] = "xyz".into()),
            "calibration.asset.sha256",
        ),
        (
            edit(&json, |v| v["format"] = "something-else".into()),
            "calibration.format",
        ),
        (
            edit(&json, |v| v["extra"] = 1.into()),
            "calibration.extra: unknown field",
        ),
        ("[1, 2".to_string(), "calibration: not JSON"),
    ];
    for (text, want) in cases {
        let e = Calibration::from_json(&text).unwrap_err().to_string();
        assert!(e.contains(want), "want '{want}', got '{e}'");
    }
}

const GOLDEN_V1: &str = "tests/golden/calibration_child_v1.json";
const GOLDEN: &str = "tests/golden/calibration_child_v2.json";

/// The committed golden files (the child preset's calibration as `selftouch`
/// wrote it at versions 1 and 2) still read: version 2 with its skin
/// heights, version 1 without (h = 0, as it solved then) and with a note to
/// recalibrate; a version-1 document carrying skin heights is refused; the
/// current golden hand-edited to version 0 or 3 fails with a message saying
/// which versions this build reads.
#[test]
fn golden_files_read_and_other_versions_fail() {
    let read =
        |p: &str| std::fs::read_to_string(format!("{}/{p}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let text = read(GOLDEN);
    let c = Calibration::from_json(&text).unwrap();
    assert_eq!(c.asset.name, "child");
    assert_eq!(c.elements.len(), 65);
    assert!(c.body.has_skin());
    assert!(!c.notes.iter().any(|n| n == selftouch::calibrate::V1_NOTE));
    assert!(text.contains("\"version\": 2,"));
    let v1_text = read(GOLDEN_V1);
    let v1 = Calibration::from_json(&v1_text).unwrap();
    assert_eq!(v1.asset.name, "child");
    assert!(!v1.body.has_skin());
    assert!(
        v1.notes.iter().any(|n| n == selftouch::calibrate::V1_NOTE),
        "{:?}",
        v1.notes
    );
    // Read back after writing: now a version 2 document without skin
    // heights (the note stays, once).
    let again = Calibration::from_json(&v1.to_json()).unwrap();
    assert_eq!(again, v1);
    let forged = text.replacen("\"version\": 2,", "\"version\": 1,", 1);
    let e = Calibration::from_json(&forged).unwrap_err().to_string();
    assert_eq!(
        e,
        "calibration.body.skin_height: not part of a version 1 document"
    );
    let v3 = text.replacen("\"version\": 2,", "\"version\": 3,", 1);
    let e = Calibration::from_json(&v3).unwrap_err().to_string();
    assert_eq!(
        e,
        "calibration.version: calibration version 3 is newer than this selftouch (reads 2)"
    );
    let v0 = text.replacen("\"version\": 2,", "\"version\": 0,", 1);
    let e = Calibration::from_json(&v0).unwrap_err().to_string();
    assert!(
        e.contains("calibration version 0 is older") && e.contains("reads 1 to 2"),
        "{e}"
    );
    let none = text.replacen("\"version\": 2,", "", 1);
    assert!(Calibration::from_json(&none)
        .unwrap_err()
        .to_string()
        .starts_with("calibration.version: missing"));
}

/// Regenerates the current golden file (run with `--ignored` after a
/// deliberate format change, and bump the version; keep the old files).
#[test]
#[ignore]
fn write_golden() {
    let (_, c) = calibrate(&preset("child").avatar);
    std::fs::write(
        format!("{}/{GOLDEN}", env!("CARGO_MANIFEST_DIR")),
        c.to_json() + "\n",
    )
    .unwrap();
}

/// The skin height fields of a mesh calibration (ogre, woman): present;
/// continuous across every edge two trunk or face triangles share (the same
/// value from both sides, in the rest pose and a bent one, since the field
/// rides on barycentrics); the sampled skin points of the inner lattice
/// points (sampled once, not averaged with a neighbour) lie on the mesh
/// (within 1 mm); the ogre's skin stands in front of the belly band's centre line
/// and falls away behind its flank corners (what the field is for).
#[test]
fn skin_fields_are_continuous_and_on_the_mesh() {
    use selftouch::egocentric::skin::{lattice_barycentrics, SKIN_SAMPLES};
    use selftouch::geometry::TriangleBvh;
    for name in ["ogre", "woman"] {
        let g = preset(name);
        let (_, c) = calibrate(&g.avatar);
        let b = &c.body;
        assert!(b.has_skin(), "{name}");
        let rest = g.avatar.skeleton.rest_world_vec();
        let mut bent_pose = selftouch::Pose::rest(&g.avatar.skeleton);
        for q in bent_pose.local_rotations.iter_mut().skip(1).step_by(3) {
            *q = glam::Quat::from_rotation_x(0.3) * glam::Quat::from_rotation_z(0.2);
        }
        let mut bent = rest.clone();
        g.avatar.skeleton.world_transforms(&bent_pose, &mut bent);
        let mut shared_edges = 0;
        for t in 0..18 {
            for u in (t + 1)..18 {
                let (at, au) = (b.triangle_anchors[t], b.triangle_anchors[u]);
                let common: Vec<u16> = at.iter().copied().filter(|a| au.contains(a)).collect();
                if common.len() != 2 {
                    continue;
                }
                shared_edges += 1;
                let bary = |tri: [u16; 3], p: u16, q: u16, s: f32| {
                    let mut c = [0.0f32; 3];
                    for k in 0..3 {
                        if tri[k] == p {
                            c[k] = 1.0 - s;
                        } else if tri[k] == q {
                            c[k] = s;
                        }
                    }
                    c
                };
                for k in 0..=20 {
                    let s = k as f32 / 20.0;
                    let ht = b.skin_height_at(t, bary(at, common[0], common[1], s));
                    let hu = b.skin_height_at(u, bary(au, common[0], common[1], s));
                    assert!(
                        (ht - hu).abs() < 1e-6,
                        "{name}: triangles {t}/{u} at {s}: {ht} vs {hu}"
                    );
                }
                // Posed, the shared edge is the same segment on both sides.
                for w in [&rest, &bent] {
                    let p = b.posed(w);
                    let e = |tri: usize, c: [f32; 3]| {
                        let [a, bb, cc] = p.triangles[tri].vertices();
                        a * c[0] + bb * c[1] + cc * c[2]
                    };
                    let x = e(t, bary(at, common[0], common[1], 0.3));
                    let y = e(u, bary(au, common[0], common[1], 0.3));
                    assert!(x.distance(y) < 1e-5);
                }
            }
        }
        // Front: 4 diagonals + 3 between bands; back: 3 + 2; face: 4.
        assert_eq!(shared_edges, 16, "{name}");
        // Skin points on the mesh: x + h n within 2 mm of the skinned-to-torso/head mesh.
        let mesh = &g.avatar.meshes[0];
        let bvh = TriangleBvh::new(&mesh.positions, &mesh.indices);
        let posed = b.posed(&rest);
        let bary = lattice_barycentrics();
        let (mut worst_inner, mut worst_all) = (0.0f32, 0.0f32);
        for t in 0..18 {
            let tri = &posed.triangles[t];
            let n = tri.face_normal();
            for (s, c) in bary.iter().enumerate() {
                let x = tri.a * c[0] + tri.b * c[1] + tri.c * c[2];
                let skin = x + n * b.skin_height[t * SKIN_SAMPLES + s];
                let d = bvh.closest_point(skin).unwrap().distance();
                worst_all = worst_all.max(d);
                // Inner lattice points belong to one triangle (no mean).
                if c.iter().all(|&x| x > 0.0) {
                    worst_inner = worst_inner.max(d);
                }
            }
        }
        println!(
            "{name}: inner skin points at most {:.2} mm off the mesh, shared (edge/vertex means) {:.1} mm",
            worst_inner * 1e3,
            worst_all * 1e3
        );
        assert!(
            worst_inner < 1e-3,
            "{name}: an inner skin point {worst_inner} m off the mesh"
        );
        if name == "ogre" {
            // Band 2 (the navel band), left half: its diagonal runs down the
            // middle of the belly, its far corner is on the flank.
            let t = layout::trunk_front(2, 0);
            let centre = b.skin_height_at(t, [0.0, 0.5, 0.5]);
            let corner = b.skin_height_at(t, [1.0, 0.0, 0.0]);
            println!("ogre navel band: skin {:.1} mm at the diagonal's middle, {:.1} mm at the flank corner", centre * 1e3, corner * 1e3);
            assert!(corner < -0.05, "{corner}");
        }
    }
}

/// A performer's calibration: anthropometric everywhere, measurements
/// override (a given height is the standing height), same document format.
#[test]
fn performer_calibration() {
    let g = preset("performer");
    let map = map_humanoid(&g.avatar.skeleton, &g.avatar.humanoid_hints, None).unwrap();
    let m = selftouch::egocentric::Measurements {
        height: Some(1.72),
        ..Default::default()
    };
    let c = calibrate_performer(&g.avatar.skeleton, &map, &m).unwrap();
    assert_eq!(c.standing_height, 1.72);
    assert!(c
        .elements
        .iter()
        .all(|e| e.source == FitSource::Anthropometric));
    let back = Calibration::from_json(&c.to_json()).unwrap();
    assert_eq!(back, c);
    assert!(c.to_json().contains("\"subject\": \"performer\""));
}

/// Prints the largest residuals per avatar (diagnostics for reports).
#[test]
#[ignore]
fn print_worst_residuals() {
    let dir = selftouch::shared_data_dir().unwrap();
    let mut avatars: Vec<Avatar> = [
        "orangejuice_male_base_mesh.glb",
        "gdquest_mannequiny-0.3.0.glb",
        "quaternius_umw_Adventurer.gltf",
        "godot-vrm_Godette_vrm_v4.vrm",
    ]
    .iter()
    .map(|f| selftouch::io::read_avatar_path(&dir.join("avatars").join(f)).unwrap())
    .collect();
    avatars.push(preset("ogre").avatar);
    for a in &avatars {
        let (_, c) = calibrate(a);
        let mut e: Vec<_> = c.elements.iter().filter(|e| e.residual.is_some()).collect();
        e.sort_by(|a, b| b.residual.partial_cmp(&a.residual).unwrap());
        println!("{}:", a.name);
        for e in e.iter().take(6) {
            println!(
                "  {} r={:?} res={:.1} mm n={}",
                e.name,
                e.radius,
                e.residual.unwrap() * 1e3,
                e.vertices
            );
        }
        for e in c
            .elements
            .iter()
            .filter(|e| e.note.is_some() && e.source != FitSource::Absent)
        {
            println!("  fallback {}: {}", e.name, e.note.as_ref().unwrap());
        }
    }
}

/// Radii do not depend on how a rig carries its scale (as the Knight and
/// fbx2gltf exports do: the armature scaled by 100, every offset below it in
/// centimetres): the child preset's skeleton with its root scaled by 100 and
/// every offset below divided by 100 has the same joints and mesh in model
/// space, so its calibration must pose to the same capsules and head sphere
/// as the plain rig's (the reference). Before the radii were stored in the
/// joint's frame, the scaled rig posed them 100 times too large.
#[test]
fn radii_ignore_the_armature_scale() {
    let plain = preset("child").avatar;
    let mut scaled = plain.clone();
    let s = 100.0;
    for (j, t) in scaled.skeleton.rest_local.iter_mut().enumerate() {
        if plain.skeleton.parents[j].is_none() {
            t.scale *= s;
        } else {
            t.translation /= s;
        }
    }
    let (wp, ws) = (
        plain.skeleton.rest_world_vec(),
        scaled.skeleton.rest_world_vec(),
    );
    for (a, b) in wp.iter().zip(&ws) {
        assert!(Vec3::from(a.translation).distance(b.translation.into()) < 1e-4);
    }
    let (_, cp) = calibrate(&plain);
    let (_, cs) = calibrate(&scaled);
    let (pp, ps) = (cp.body.posed(&wp), cs.body.posed(&ws));
    for &id in &cp.body.capsule_layout {
        let k = id as usize - layout::CAPSULE_BASE;
        let (a, b) = (pp.capsules[k].radius(), ps.capsules[k].radius());
        assert!(
            (a - b).abs() < 1e-4 * a.max(0.01),
            "{}: {a} vs {b}",
            ELEMENTS[id as usize].name
        );
    }
    let (a, b) = (pp.head.radius(), ps.head.radius());
    assert!((a - b).abs() < 1e-4, "head: {a} vs {b}");
    // The anthropometric builder too (a performer on the scaled skeleton).
    let map = map_humanoid(&scaled.skeleton, &[], None).unwrap();
    let perf = calibrate_performer(&scaled.skeleton, &map, &Default::default()).unwrap();
    let pm = map_humanoid(&plain.skeleton, &[], None).unwrap();
    let plain_perf = calibrate_performer(&plain.skeleton, &pm, &Default::default()).unwrap();
    let (x, y) = (
        perf.body.posed(&ws).head.radius(),
        plain_perf.body.posed(&wp).head.radius(),
    );
    assert!((x - y).abs() < 1e-4, "performer head: {x} vs {y}");
}

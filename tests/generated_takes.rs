//! The committed `assets/` against the generator: byte-identical
//! regeneration, ground-truth contacts re-measured on the re-read BVH files,
//! hold length and liveliness of every take, and the avatars re-read with the
//! `gltf` crate.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use glam::{Affine3A, Vec3};
use selftouch::generate::takes::measure::{lowest_vertex, region_gap, RegionIndex, Skinner};
use selftouch::generate::takes::{CONTACT_THRESHOLD_M, FRAME_RATE_HZ, TAKE_NAMES};
use selftouch::generate::{asset_files, generate, GeneratedBody, Morphology, Region, PRESETS};
use selftouch::io::bvh::{parse, BvhOptions, BvhUnits};
use selftouch::{Pose, Take};
use serde_json::Value;

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

fn performer() -> GeneratedBody {
    generate(&Morphology::preset("performer").unwrap(), "performer").unwrap()
}

fn files_under(root: &Path) -> BTreeSet<PathBuf> {
    let mut out = BTreeSet::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    out
}

/// One regeneration in memory, shared by the tests of this file.
fn fresh() -> &'static [(PathBuf, Vec<u8>)] {
    static FRESH: OnceLock<Vec<(PathBuf, Vec<u8>)>> = OnceLock::new();
    FRESH.get_or_init(|| asset_files().unwrap())
}

#[test]
fn regenerating_gives_the_committed_bytes() {
    // `write_assets` (the CLI) writes exactly these files: it is a loop over
    // `asset_files`, so the bytes are compared in memory (one regeneration).
    let fresh = fresh();
    let names: BTreeSet<PathBuf> = fresh.iter().map(|(p, _)| p.clone()).collect();
    assert_eq!(names.len(), fresh.len(), "asset_files lists each file once");
    let committed = files_under(&assets());
    assert_eq!(
        names, committed,
        "assets/ lists exactly the generated files (regenerate with `selftouch generate`)"
    );
    let mut total = 0u64;
    for (rel, a) in fresh {
        let b = std::fs::read(assets().join(rel)).unwrap();
        total += b.len() as u64;
        assert!(
            *a == b,
            "{} differs from the committed copy: regenerate assets/ with `selftouch generate`",
            rel.display()
        );
    }
    assert!(
        total < 15_000_000,
        "assets/ is {total} bytes, over the 15 MB budget"
    );
}

/// The take of `name` re-read from its committed BVH, with its frames
/// re-indexed onto the performer's skeleton by joint name.
fn reread(name: &str, body: &GeneratedBody) -> (Take, Vec<Pose>) {
    let text = std::fs::read_to_string(assets().join("takes").join(format!("{name}.bvh"))).unwrap();
    let take = parse(
        &text,
        &BvhOptions {
            units: BvhUnits::Metres,
            name: name.into(),
            ..Default::default()
        },
    )
    .unwrap();
    let sk = &body.avatar.skeleton;
    let col: Vec<usize> = sk
        .names
        .iter()
        .map(|n| {
            take.skeleton
                .find(n)
                .unwrap_or_else(|| panic!("{name}: joint {n} missing"))
        })
        .collect();
    let frames = take
        .frames
        .iter()
        .map(|f| Pose {
            local_rotations: col.iter().map(|&c| f.local_rotations[c]).collect(),
            root_translation: f.root_translation,
        })
        .collect();
    (take, frames)
}

fn contacts(name: &str) -> Value {
    let text =
        std::fs::read_to_string(assets().join("takes").join(format!("{name}.contacts.json")))
            .unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The scripted hold of a contacts document, first and last frame.
fn hold(doc: &Value) -> (usize, usize) {
    (
        doc["hold"]["first"].as_u64().unwrap() as usize,
        doc["hold"]["last"].as_u64().unwrap() as usize,
    )
}

fn marked(doc: &Value, frame: usize, a: &str, b: &str) -> bool {
    doc["frames"][frame]["contacts"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c["region_a"] == a && c["region_b"] == b)
}

/// Re-measures every 3rd frame: marked contacts are within 3 mm and
/// penetrate ≤ 3 mm; unmarked frames at least 0.2 s away from a marked one
/// are more than 1 cm apart; floor contacts touch y = 0 within 3 mm.
#[test]
fn contacts_hold_on_the_reread_bvh() {
    let body = performer();
    let index = RegionIndex::new(&body);
    let mut skinner = Skinner::new(&body);
    let margin = (0.2 * FRAME_RATE_HZ).ceil() as usize;
    // BVH stores 6-decimal degrees: allow 0.1 mm for the round trip.
    let tol = 1e-4;
    for name in TAKE_NAMES {
        let (_, frames) = reread(name, &body);
        let doc = contacts(name);
        assert_eq!(doc["format"], "selftouch-contacts");
        assert_eq!(doc["version"], 1);
        assert_eq!(
            doc["frame_count"].as_u64().unwrap() as usize,
            frames.len(),
            "{name}"
        );
        assert_eq!(
            doc["frames"].as_array().unwrap().len(),
            frames.len(),
            "{name}"
        );
        for pair in doc["pairs"].as_array().unwrap() {
            let (a, b) = (pair["a"].as_str().unwrap(), pair["b"].as_str().unwrap());
            let ra = Region::from_name(a).unwrap();
            let marks: Vec<usize> = (0..frames.len())
                .filter(|&f| marked(&doc, f, a, b))
                .collect();
            for f in (0..frames.len()).step_by(3) {
                let is_marked = marks.binary_search(&f).is_ok();
                let far = marks.iter().all(|&m| m.abs_diff(f) >= margin);
                if !is_marked && !far {
                    continue;
                }
                let p = skinner.pose(&body, &frames[f]).unwrap().positions_ws;
                if b == "floor" {
                    let y = lowest_vertex(&index, ra, &p).unwrap().1;
                    if is_marked {
                        assert!(
                            y.abs() <= CONTACT_THRESHOLD_M + tol,
                            "{name} frame {f}: {a} lowest point at y = {y}"
                        );
                    } else {
                        assert!(
                            y > 0.01,
                            "{name} frame {f}: {a} at y = {y} without a floor contact"
                        );
                    }
                    continue;
                }
                let rb = Region::from_name(b).unwrap();
                let g = region_gap(&index, ra, rb, &p).unwrap();
                if is_marked {
                    assert!(
                        g.distance_m <= CONTACT_THRESHOLD_M + tol,
                        "{name} frame {f}: {a}–{b} {} m apart",
                        g.distance_m
                    );
                    assert!(
                        g.penetration_m <= 0.003 + tol,
                        "{name} frame {f}: {a}–{b} penetrate by {} m",
                        g.penetration_m
                    );
                } else {
                    assert!(
                        g.distance_m > 0.01,
                        "{name} frame {f}: {a}–{b} only {} m apart without a contact",
                        g.distance_m
                    );
                }
            }
        }
    }
}

fn joint_positions(body: &GeneratedBody, pose: &Pose) -> Vec<Vec3> {
    let sk = &body.avatar.skeleton;
    let mut w = vec![Affine3A::IDENTITY; sk.len()];
    let mut p = vec![Vec3::ZERO; sk.len()];
    sk.joint_positions(pose, &mut w, &mut p);
    p
}

/// 90 Hz, at least 1 s of hold, contact takes in contact during the whole
/// hold, and motion during the hold that is neither zero nor fast.
#[test]
fn takes_hold_a_second_at_90_hz_and_are_not_static() {
    let body = performer();
    for name in TAKE_NAMES {
        let (take, frames) = reread(name, &body);
        assert!(
            (take.frame_time_s - 1.0 / 90.0).abs() < 1e-6,
            "{name}: frame time {}",
            take.frame_time_s
        );
        let doc = contacts(name);
        let (first, last) = (
            doc["hold"]["first"].as_u64().unwrap() as usize,
            doc["hold"]["last"].as_u64().unwrap() as usize,
        );
        assert!(
            (last - first) as f32 * take.frame_time_s >= 1.0,
            "{name}: hold of {} frames",
            last - first
        );
        let kind = doc["kind"].as_str().unwrap();
        let has_contact = !matches!(name, "wave" | "hand_near_ear");
        if has_contact {
            for f in first..=last {
                assert!(
                    !doc["frames"][f]["contacts"].as_array().unwrap().is_empty(),
                    "{name} ({kind}): no contact in hold frame {f}"
                );
            }
        }
        let mut max_speed = 0.0f32;
        let mut prev = joint_positions(&body, &frames[first]);
        for pose in &frames[first + 1..=last] {
            let cur = joint_positions(&body, pose);
            for (a, b) in prev.iter().zip(&cur) {
                max_speed = max_speed.max(a.distance(*b) / take.frame_time_s);
            }
            prev = cur;
        }
        assert!(
            max_speed > 0.005,
            "{name}: static hold (max joint speed {max_speed} m/s)"
        );
        // Walking swings the feet at about 2 m/s; every other hold is slow.
        let limit = if kind == "locomotion" { 3.0 } else { 1.0 };
        assert!(
            max_speed < limit,
            "{name}: hold too fast (max joint speed {max_speed} m/s)"
        );
    }
}

/// Fastest a wrist may move between two frames, m/s: a brisk human reach
/// peaks near 1.5–2 m/s; a jump of the IK (a swivel or orientation flip)
/// shows as 5–15 m/s at 90 Hz (a few centimetres in one frame).
const WRIST_SPEED_LIMIT_M_S: f32 = 3.0;

/// In every frame of every take (not only the hold) both wrists move
/// slower than [`WRIST_SPEED_LIMIT_M_S`]: no IK jump anywhere.
#[test]
fn wrists_never_jump() {
    let body = performer();
    let wrists = [
        selftouch::HumanBone::LeftHand,
        selftouch::HumanBone::RightHand,
    ];
    let mut fast = Vec::new();
    for name in TAKE_NAMES {
        let (take, frames) = reread(name, &body);
        let mut prev = joint_positions(&body, &frames[0]);
        let mut worst = (0.0f32, 0usize);
        for (f, pose) in frames.iter().enumerate().skip(1) {
            let cur = joint_positions(&body, pose);
            for w in wrists {
                let v = prev[w.index()].distance(cur[w.index()]) / take.frame_time_s;
                if std::env::var("DUMP").is_ok_and(|d| d == name) {
                    println!("{name} frame {f} {w:?} {v:.3} m/s");
                }
                if v > worst.0 {
                    worst = (v, f);
                }
            }
            prev = cur;
        }
        println!(
            "{name}: fastest wrist {:.3} m/s into frame {}",
            worst.0, worst.1
        );
        if worst.0 >= WRIST_SPEED_LIMIT_M_S {
            fast.push(format!("{name}: {} m/s into frame {}", worst.0, worst.1));
        }
    }
    assert!(fast.is_empty(), "wrists too fast: {fast:?}");
}

#[test]
fn avatars_reread_with_the_gltf_crate() {
    for name in PRESETS {
        let bytes = std::fs::read(assets().join("avatars").join(format!("{name}.glb"))).unwrap();
        let g = gltf::Gltf::from_slice(&bytes).unwrap();
        let body = generate(&Morphology::preset(name).unwrap(), name).unwrap();
        let skin = g.skins().next().expect("one skin");
        assert_eq!(skin.joints().count(), 55, "{name}");
        let prim = g.meshes().next().unwrap().primitives().next().unwrap();
        let pos = prim.get(&gltf::Semantic::Positions).unwrap();
        assert_eq!(pos.count(), body.mesh().positions.len(), "{name}");
        let region = prim
            .attributes()
            .find(|(s, _)| matches!(s, gltf::Semantic::Extras(n) if n == "REGION"))
            .map(|(_, a)| a);
        assert_eq!(
            region.expect("a _REGION attribute").count(),
            body.mesh().positions.len(),
            "{name}"
        );
        assert_eq!(
            prim.indices().unwrap().count(),
            body.mesh().indices.len(),
            "{name}"
        );
        let ext = g.document.extensions_used().collect::<Vec<_>>();
        assert!(ext.contains(&"VRMC_vrm"), "{name}: extensions {ext:?}");
    }
}

/// Walk: while a sole is marked on the floor in consecutive frames, its
/// foot joint moves less than 1 mm horizontally per frame.
#[test]
fn walk_feet_do_not_slide_while_planted() {
    let body = performer();
    let (_, frames) = reread("walk", &body);
    let doc = contacts("walk");
    let mut planted_frames = 0;
    for (sole, foot) in [
        ("sole_l", selftouch::HumanBone::LeftFoot),
        ("sole_r", selftouch::HumanBone::RightFoot),
    ] {
        for f in 1..frames.len() {
            if marked(&doc, f - 1, sole, "floor") && marked(&doc, f, sole, "floor") {
                let a = joint_positions(&body, &frames[f - 1])[foot.index()];
                let b = joint_positions(&body, &frames[f])[foot.index()];
                let d = Vec3::new(b.x - a.x, 0.0, b.z - a.z).length();
                assert!(d < 0.001, "walk frame {f}: planted {sole} slid {d} m");
                planted_frames += 1;
            }
        }
    }
    // Both feet are down most of the time (sanity: the check is not vacuous).
    assert!(
        planted_frames > frames.len(),
        "only {planted_frames} planted foot-frames"
    );
}

/// Every generated GLB through the project's own glTF reader: 55 joints with
/// the humanoid hints of all 55 bones, the `_REGION` codes restored, bind
/// positions equal to the generator's within 1e-6 m, and `map_humanoid`
/// with the hints at confidence 1 with no note from the automatic search
/// disagreeing with the names.
#[test]
fn avatars_round_trip_through_read_avatar_path() {
    for name in PRESETS {
        let path = assets().join("avatars").join(format!("{name}.glb"));
        let a = selftouch::io::read_avatar_path(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let body = generate(&Morphology::preset(name).unwrap(), name).unwrap();
        assert_eq!(a.skeleton.len(), 55, "{name}");
        // The reader orders joints parents-first by its own walk: compare by name.
        let mut names = a.skeleton.names.clone();
        names.sort();
        let mut want = body.avatar.skeleton.names.clone();
        want.sort();
        assert_eq!(names, want, "{name}");
        let mut hinted: Vec<_> = a.humanoid_hints.iter().map(|(b, _)| b.index()).collect();
        hinted.sort();
        hinted.dedup();
        assert_eq!(hinted.len(), 55, "{name}: hints for {} bones", hinted.len());
        for (b, j) in &a.humanoid_hints {
            assert_eq!(a.skeleton.names[*j], b.name(), "{name}: hint {b:?}");
        }
        assert_eq!(a.meshes.len(), 1, "{name}");
        let (m, g) = (&a.meshes[0], body.mesh());
        assert_eq!(m.regions, g.regions, "{name}: _REGION codes");
        assert_eq!(m.indices, g.indices, "{name}");
        assert_eq!(m.positions.len(), g.positions.len(), "{name}");
        let worst = m
            .positions
            .iter()
            .zip(&g.positions)
            .map(|(p, q)| (*p - *q).abs().max_element())
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-6, "{name}: positions differ by {worst} m");
        let map = selftouch::skeleton::map_humanoid(&a.skeleton, &a.humanoid_hints, None).unwrap();
        assert_eq!(map.confidence, 1.0, "{name}: notes {:?}", map.notes);
        assert!(
            map.notes.iter().all(|n| !n.contains("disagree")),
            "{name}: {:?}",
            map.notes
        );
        for b in selftouch::HumanBone::ALL {
            assert_eq!(map.joint(b), a.skeleton.find(b.name()), "{name}: {b:?}");
        }
    }
}

/// Runs of consecutive frames (first, last) where `pair` is marked.
fn runs(doc: &Value, a: &str, b: &str) -> Vec<(usize, usize)> {
    let n = doc["frames"].as_array().unwrap().len();
    let mut out: Vec<(usize, usize)> = Vec::new();
    for f in 0..n {
        if marked(doc, f, a, b) {
            match out.last_mut() {
                Some(r) if r.1 + 1 == f => r.1 = f,
                _ => out.push((f, f)),
            }
        }
    }
    out
}

/// For the closing note: the presets' proportions and every committed
/// take's frames and contact runs, as Markdown tables, from the generator
/// and the committed files (`cargo test --test generated_takes
/// print_asset_tables -- --ignored --nocapture`).
#[test]
#[ignore]
fn print_asset_tables() {
    println!("| avatar | height | shoulder width | hip width (pelvis / joints) | arm (shoulder–wrist) | leg (hip joint–floor) | belly protrusion / waist depth | head (h × w × d) | hand (wrist–middle tip) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for name in PRESETS {
        let m = Morphology::preset(name).unwrap();
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} / {:.3} | {:.3} | {:.3} | {:.3} / {:.3} | {:.3} × {:.3} × {:.3} | {:.3} |",
            m.height_m,
            m.shoulder_width_m,
            m.hip_width_m,
            m.hip_joint_spacing_m,
            m.upper_arm_length_m + m.forearm_length_m,
            m.leg_top_y_m(),
            m.belly_size_m,
            m.waist_depth_m,
            m.head_height_m,
            m.head_width_m,
            m.head_depth_m,
            m.palm_length_m + m.finger_length_m[2],
        );
    }
    println!();
    println!("| take | kind | frames | seconds | hold | contact runs per pair |");
    println!("|---|---|---|---|---|---|");
    for name in TAKE_NAMES {
        let doc = contacts(name);
        let n = doc["frame_count"].as_u64().unwrap();
        let dt = doc["frame_time_s"].as_f64().unwrap();
        let mut cells = Vec::new();
        for pair in doc["pairs"].as_array().unwrap() {
            let (a, b) = (pair["a"].as_str().unwrap(), pair["b"].as_str().unwrap());
            let r = runs(&doc, a, b);
            let text = if r.is_empty() {
                "none".to_string()
            } else {
                r.iter()
                    .map(|(x, y)| format!("{x}–{y}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            cells.push(format!("{a}–{b}: {text}"));
        }
        println!(
            "| {name} | {} | {n} | {:.2} | {}–{} | {} |",
            doc["kind"].as_str().unwrap(),
            n as f64 * dt,
            doc["hold"]["first"],
            doc["hold"]["last"],
            cells.join("; ")
        );
    }
}

/// `interlaced_fingers` really interlaces: in every 3rd hold frame of the
/// re-read BVH, the points three quarters along the eight proximal
/// phalanges (index … little of both hands; there the two hands' fingers,
/// bent towards each other at the knuckles, meet), sorted along the left
/// hand's knuckle axis,
/// alternate between the hands (so each inner finger of one hand lies
/// between two fingers of the other), and neighbours of opposite hands are
/// in one layer: their offset along the left palm's normal is less than a
/// finger diameter (else the fingers would lie side by side in two layers,
/// which alternate in projection too). The ground truth records every
/// adjacent opposite pair (L index–R index, R index–L middle, … R ring–L
/// little, L little–R little) in contact at mid-hold.
#[test]
fn interlaced_fingers_pass_between_each_other() {
    use selftouch::skeleton::{Digit, HumanBone, Side};
    let body = performer();
    let (_, frames) = reread("interlaced_fingers", &body);
    let doc = contacts("interlaced_fingers");
    let (first, last) = hold(&doc);
    let sk = &body.avatar.skeleton;
    let fingers = [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little];
    let diameter = 2.0 * body.morphology.finger_radius_m[2];
    for f in (first..=last).step_by(3) {
        let mut w = vec![Affine3A::IDENTITY; sk.len()];
        let mut p = vec![Vec3::ZERO; sk.len()];
        sk.joint_positions(&frames[f], &mut w, &mut p);
        let hand_l = w[HumanBone::LeftHand.index()];
        // Bind: the index side is +Z, the palmar side −Y, on both hands.
        let knuckle_axis = hand_l.transform_vector3(Vec3::Z).normalize();
        let palm_normal = hand_l.transform_vector3(-Vec3::Y).normalize();
        let mut mids: Vec<(f32, Side, Vec3)> = Vec::new(); // (along the axis, hand, point)
        for side in [Side::Left, Side::Right] {
            for d in fingers {
                let a = p[HumanBone::finger_bone(side, d, 0).index()];
                let b = p[HumanBone::finger_bone(side, d, 1).index()];
                let m = a.lerp(b, 0.75);
                mids.push((m.dot(knuckle_axis), side, m));
            }
        }
        mids.sort_by(|x, y| y.0.total_cmp(&x.0));
        for k in 1..mids.len() {
            assert_ne!(
                mids[k].1,
                mids[k - 1].1,
                "frame {f}: proximal phalanges {} and {} along the knuckle axis are of the same hand: {:?}",
                k - 1,
                k,
                mids.iter().map(|m| (m.0, m.1)).collect::<Vec<_>>()
            );
            let layer = (mids[k].2 - mids[k - 1].2).dot(palm_normal).abs();
            assert!(
                layer < diameter,
                "frame {f}: neighbours {} and {} are {layer} m apart across the palm (diameter {diameter})",
                k - 1,
                k
            );
        }
    }
    let mid = (first + last) / 2;
    for (a, b) in [
        ("index_proximal_r", "index_proximal_l"),
        ("index_proximal_r", "middle_proximal_l"),
        ("middle_proximal_r", "middle_proximal_l"),
        ("middle_proximal_r", "ring_proximal_l"),
        ("ring_proximal_r", "ring_proximal_l"),
        ("ring_proximal_r", "little_proximal_l"),
        ("little_proximal_r", "little_proximal_l"),
    ] {
        assert!(
            marked(&doc, mid, a, b),
            "frame {mid}: {a}–{b} not in contact"
        );
    }
}

/// `arms_crossed` crosses the arms without passing one through the other:
/// in every frame of the re-read BVH (rest, reach, hold, release), no
/// vertex of one arm (upper arm, forearm, hand, digits) is more than 3 mm
/// inside the other arm's closed shells, and no vertex of a forearm, hand
/// or digit is more than 3 mm inside the trunk (whole segments, so a
/// crossing anywhere along the limbs counts, not only the measured region
/// pairs). The crossing itself is ground truth: the forearm pair and both
/// hands on the opposite upper arms are marked in contact in every hold
/// frame (the contact test above checks those marks are within 3 mm). The
/// asset before the re-script had the right forearm 27.9 mm deep in the
/// left one and no forearm pair; the first re-script had the back of the
/// left hand 21.5 mm inside the trunk while it slid in sideways.
#[test]
fn arms_crossed_arms_do_not_interpenetrate() {
    use selftouch::generate::takes::measure::{limb_shells, shell_group_depth, shells_named};
    use selftouch::skeleton::Side;
    let body = performer();
    let (_, frames) = reread("arms_crossed", &body);
    let doc = contacts("arms_crossed");
    let (first, last) = hold(&doc);
    let limb = |side, upper| {
        let shells = limb_shells(&body, side, upper);
        assert_eq!(shells.len(), if upper { 8 } else { 7 });
        shells
    };
    let trunk = shells_named(&body, &["trunk"]);
    let groups = [
        (
            "left arm",
            limb(Side::Left, true),
            "right arm",
            limb(Side::Right, true),
        ),
        (
            "left forearm and hand",
            limb(Side::Left, false),
            "trunk",
            trunk.clone(),
        ),
        (
            "right forearm and hand",
            limb(Side::Right, false),
            "trunk",
            trunk,
        ),
    ];
    let mut skinner = Skinner::new(&body);
    // BVH stores 6-decimal degrees: allow 0.1 mm for the round trip.
    let tol = 1e-4;
    let mut worst = [(0.0f32, 0usize); 3];
    for (f, frame) in frames.iter().enumerate() {
        let p = skinner.pose(&body, frame).unwrap().positions_ws;
        for (k, (a, ga, b, gb)) in groups.iter().enumerate() {
            let (depth, _) = shell_group_depth(&body, &p, ga, gb);
            if depth > worst[k].0 {
                worst[k] = (depth, f);
            }
            assert!(
                depth <= 0.003 + tol,
                "arms_crossed frame {f} (hold {first}–{last}): {a} and {b} interpenetrate by {depth} m"
            );
        }
        if f < first || f > last {
            continue;
        }
        for (a, b) in [
            ("forearm_r", "forearm_l"),
            ("palm_r", "upper_arm_l"),
            ("palm_l", "upper_arm_r"),
        ] {
            assert!(
                marked(&doc, f, a, b),
                "arms_crossed hold frame {f}: {a}–{b} not in contact"
            );
        }
    }
    println!(
        "arms_crossed, all {} frames: deepest (m, frame) arm–arm, left–trunk, right–trunk {worst:?}",
        frames.len()
    );
}

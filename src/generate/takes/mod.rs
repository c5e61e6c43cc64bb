//! The take generator: short motions on the `performer` preset at 90 Hz
//! (rest → reach → hold ≥ 1 s → release → rest), posed by two-bone IK with
//! hand shapes, with the contact corrected on the *skinned mesh* (the signed
//! gap between the two regions is driven to +0.5 mm, within ±0.4 mm), plus
//! small deterministic secondary motion (hip sway and weight shift,
//! breathing on the spine, head drift) so no take is static.
//!
//! Takes ([`TAKE_NAMES`]): reach takes (see [`reach`]) for `hand_on_belly`,
//! `clap`, `shush`, `palms_pressed`, `hands_on_hips`,
//! `fingertip_to_fingertip`, `hand_over_mouth`, `hand_on_opposite_shoulder`,
//! `scratch_head`, `wave` (control, no contact), `hand_near_ear` (held 3 cm
//! from the ear, no contact), `hand_touches_foot` (crouching with the
//! trunk leaning), `crouch_hand_on_floor` (floor
//! contact), `pinch` (thumb finger IK onto the curled index),
//! `hand_on_knee` (the trunk bent forward at the hips and the spine, knees
//! soft, the left palm on the front of the left knee; see
//! [`reach::BodyMotion::hinge_rad`]),
//! `arms_crossed` (right over left: the right forearm across the front
//! resting on the left one, the right palm on the front of the left upper
//! arm above the elbow, the left hand tucked under the right upper arm,
//! palm up against it, moved in from a point in front of the chest below
//! and medial of the tuck, see
//! [`reach::HandGoal::approach_ws`]; both hands in [`pose::HandShape::Grip`]
//! so the thumbs do not press into the arms; three placement passes per
//! frame as each hand aims at the other arm, and a damped hold correction,
//! see [`reach::HandGoal::damped_hold`]; the forearm pair is measured, and
//! in the hold no vertex of one arm is more than 3 mm inside the other
//! arm's shells or a forearm or hand inside the trunk's, in any frame
//! (reach and release included), see [`measure::shell_group_depth`];
//! [`reach::HandGoal::clear`], a per-frame elbow swivel against a
//! collision, is not used by any take),
//! `interlaced_fingers` (palms together in front of the belly, the fingers
//! fanned about 0.3 rad between neighbours, see
//! [`pose::INTERLACE_SPREAD_RAD`], and bent at the knuckles so both hands'
//! proximal phalanges meet in one layer, the right hand shifted across by
//! about half the fanned spacing: each finger passes between two of the
//! other hand's; the seven adjacent proximal pairs of opposite hands are
//! measured); and `walk` ([`walk`], four
//! steps with planted feet).
//!
//! No wrist moves faster than 3 m/s between two frames in any take (the
//! `wrists_never_jump` test of `tests/generated_takes.rs`). The earlier
//! failure of `hand_on_knee` (wrist jumps of up to 17 cm, deep crouch with
//! the trunk bent 1.1 rad in the spine alone) is gone with a shallower
//! posture that bends mostly at the hips and keeps the knee well inside
//! the arm's reach (the palm reaches with the elbow bent).
//!
//! Each take comes with its ground truth, a `*.contacts.json` document, decided
//! from *measured* mesh distances (see [`measure`]): a scripted region pair
//! is in contact in a frame when the smallest vertex–triangle distance
//! between the two regions is ≤ [`CONTACT_THRESHOLD_M`] (3 mm); for the
//! floor, when the region's lowest vertex is within 3 mm of `y = 0`. Only
//! the scripted pairs are measured: incidental touches elsewhere (e.g. the
//! fingers of both hands in a clap) are not listed.
//!
//! # The contacts document (`*.contacts.json`), version 1
//! A JSON object with sorted keys and these fields:
//! - `format`: always `"selftouch-contacts"`; `version`: `1`.
//! - `take`: the take's name (the BVH file stem); `avatar`: `"performer"`.
//! - `kind`: `"semantic"`, `"self_contact"`, `"ground"`, `"control"` or
//!   `"locomotion"` (the evaluation's table columns).
//! - `frame_time_s`: seconds per frame (1/90); `frame_count`: frames.
//! - `threshold_m`: the contact distance threshold (0.003).
//! - `pairs`: the scripted pairs measured, `[{"a": region, "b": region or "floor"}]`.
//! - `hold`: `{"first": f, "last": f}`, the scripted hold frames (inclusive).
//! - `frames`: one entry per frame `{"frame": f, "contacts": [...]}`; each
//!   contact has `region_a`, `region_b` (a region name or `"floor"`),
//!   `distance_m` (measured gap, metres), `penetration_m` (deepest vertex of
//!   one region inside the other's shell, metres, 0 if none), `point_ws`
//!   (`[x, y, z]`, world metres: midpoint of the two closest points),
//!   `a` and `b`: where on each side, in the bind pose relative to a bone
//!   ([`crate::generate::GeneratedBody::region_relative`]): `{"bone": VRM
//!   name, "fraction_along": 0 at the joint … 1 at the bone's end,
//!   "angle_rad": around the bone axis, "radial_m": from the axis}`; `b` is
//!   `null` for the floor.
//!
//! Floats are rounded to 6 decimals (metres, radians) so files are stable.

pub mod measure;
pub mod pose;
pub mod reach;
mod scripts;
pub mod walk;

use glam::Vec3;
use serde_json::{json, Value};

use crate::error::Result;
use crate::generate::{GeneratedBody, Region};
use crate::take::{SourceFormat, Take};
use measure::{lowest_vertex, region_gap, RegionIndex, Skinner};

pub use scripts::TAKE_NAMES;

/// Frame rate of the generated takes.
pub const FRAME_RATE_HZ: f32 = 90.0;
/// Contact threshold, metres.
pub const CONTACT_THRESHOLD_M: f32 = 0.003;

/// The evaluation category of a take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TakeKind {
    /// A pose that carries meaning (shush, hand near ear).
    Semantic,
    /// Body–body contact.
    SelfContact,
    /// Contact with the floor.
    Ground,
    /// No contact (control).
    Control,
    /// Walking.
    Locomotion,
}

impl TakeKind {
    /// The tag written in the contacts document.
    pub fn tag(self) -> &'static str {
        match self {
            TakeKind::Semantic => "semantic",
            TakeKind::SelfContact => "self_contact",
            TakeKind::Ground => "ground",
            TakeKind::Control => "control",
            TakeKind::Locomotion => "locomotion",
        }
    }
}

/// The other side of a contact pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Other {
    /// Another region of the body.
    Region(Region),
    /// The floor plane `y = 0`.
    Floor,
}

/// One generated take and its ground truth.
#[derive(Clone, Debug)]
pub struct GeneratedTake {
    /// The motion on the performer's skeleton.
    pub take: Take,
    /// Category.
    pub kind: TakeKind,
    /// Scripted pairs measured.
    pub pairs: Vec<(Region, Other)>,
    /// Scripted hold, first and last frame (inclusive).
    pub hold: (usize, usize),
    /// The contacts document (see the module docs).
    pub contacts: Value,
    /// Number of frames with at least one contact.
    pub contact_frames: usize,
}

fn r6(x: f32) -> Value {
    let v = (x as f64 * 1e6).round() / 1e6;
    json!(if v == 0.0 { 0.0 } else { v })
}

fn loc(body: &GeneratedBody, bone: crate::skeleton::HumanBone, p_ms: Vec3) -> Value {
    let l = body.region_relative(bone, p_ms);
    json!({ "bone": l.bone.name(), "fraction_along": r6(l.fraction_along), "angle_rad": r6(l.angle_rad), "radial_m": r6(l.radial_m) })
}

/// Measures the scripted pairs in every frame of `frames` and builds the
/// contacts document. Returns it with the number of frames with contacts.
#[allow(clippy::too_many_arguments)]
pub fn measure_contacts(
    body: &GeneratedBody,
    index: &RegionIndex,
    name: &str,
    kind: TakeKind,
    pairs: &[(Region, Other)],
    hold: (usize, usize),
    frames: &[crate::skeleton::Pose],
    frame_time_s: f32,
) -> Result<(Value, usize)> {
    let mut skinner = Skinner::new(body);
    let bind = &body.mesh().positions;
    let mut out_frames = Vec::with_capacity(frames.len());
    let mut count = 0;
    for (f, pose) in frames.iter().enumerate() {
        let posed = skinner.pose(body, pose)?;
        let p = &posed.positions_ws;
        let mut list = Vec::new();
        for (a, b) in pairs {
            match b {
                Other::Region(b) => {
                    let Some(g) = region_gap(index, *a, *b, p) else {
                        continue;
                    };
                    if g.distance_m > CONTACT_THRESHOLD_M {
                        continue;
                    }
                    let v = g.vertex as usize;
                    let [t0, t1, t2] = g.triangle_vertices.map(|i| i as usize);
                    let on_tri_ms = bind[t0] * g.barycentric.x
                        + bind[t1] * g.barycentric.y
                        + bind[t2] * g.barycentric.z;
                    let (va, vb) = (
                        loc(body, body.vertex_bone[v], bind[v]),
                        loc(body, body.vertex_bone[t0], on_tri_ms),
                    );
                    let (la, lb) = if g.vertex_in_a { (va, vb) } else { (vb, va) };
                    let mid = (p[v] + g.point_ws) * 0.5;
                    list.push(json!({
                        "region_a": a.name(), "region_b": b.name(),
                        "distance_m": r6(g.distance_m), "penetration_m": r6(g.penetration_m),
                        "point_ws": [r6(mid.x), r6(mid.y), r6(mid.z)], "a": la, "b": lb,
                    }));
                }
                Other::Floor => {
                    let Some((v, y)) = lowest_vertex(index, *a, p) else {
                        continue;
                    };
                    if y.abs() > CONTACT_THRESHOLD_M {
                        continue;
                    }
                    let q = p[v as usize];
                    list.push(json!({
                        "region_a": a.name(), "region_b": "floor",
                        "distance_m": r6(y.max(0.0)), "penetration_m": r6((-y).max(0.0)),
                        "point_ws": [r6(q.x), r6(q.y * 0.5), r6(q.z)], "a": loc(body, body.vertex_bone[v as usize], bind[v as usize]), "b": Value::Null,
                    }));
                }
            }
        }
        if !list.is_empty() {
            count += 1;
        }
        out_frames.push(json!({ "frame": f, "contacts": list }));
    }
    let pairs_json: Vec<Value> = pairs
        .iter()
        .map(|(a, b)| json!({ "a": a.name(), "b": match b { Other::Region(r) => r.name(), Other::Floor => "floor" } }))
        .collect();
    let doc = json!({
        "format": "selftouch-contacts", "version": 1, "take": name, "avatar": "performer", "kind": kind.tag(),
        "frame_time_s": r6(frame_time_s), "frame_count": frames.len(), "threshold_m": r6(CONTACT_THRESHOLD_M),
        "pairs": pairs_json, "hold": { "first": hold.0, "last": hold.1 }, "frames": out_frames,
    });
    Ok((doc, count))
}

/// Generates the take called `name` (one of [`TAKE_NAMES`]) on `performer`;
/// `None` for an unknown name.
pub fn generate_take(performer: &GeneratedBody, name: &str) -> Option<Result<GeneratedTake>> {
    let index = RegionIndex::new(performer);
    let s = scripts::all(performer)
        .into_iter()
        .find(|s| s.name == name)?;
    Some(run_script(performer, &index, &s))
}

fn run_script(
    performer: &GeneratedBody,
    index: &RegionIndex,
    s: &scripts::Script,
) -> Result<GeneratedTake> {
    let frame_time_s = 1.0 / FRAME_RATE_HZ;
    let (frames, hold) = scripts::run(performer, index, s, frame_time_s)?;
    let (contacts, contact_frames) = measure_contacts(
        performer,
        index,
        s.name,
        s.kind,
        &s.pairs,
        hold,
        &frames,
        frame_time_s,
    )?;
    let take = Take {
        name: s.name.to_string(),
        format: SourceFormat::Generated,
        skeleton: performer.avatar.skeleton.clone(),
        frame_time_s,
        frames,
        humanoid_hints: performer.avatar.humanoid_hints.clone(),
        warnings: Vec::new(),
    };
    Ok(GeneratedTake {
        take,
        kind: s.kind,
        pairs: s.pairs.clone(),
        hold,
        contacts,
        contact_frames,
    })
}

/// Generates every take of [`TAKE_NAMES`] on `performer` (the `performer`
/// preset's body), in that order.
pub fn generate_takes(performer: &GeneratedBody) -> Result<Vec<GeneratedTake>> {
    let index = RegionIndex::new(performer);
    // Independent scripts, so one per core; the order stays TAKE_NAMES'.
    super::ordered_par_map(&scripts::all(performer), |s| {
        run_script(performer, &index, s)
    })
    .into_iter()
    .collect()
}

/// The performer's body, for the tests of this module and its children.
#[cfg(test)]
pub(crate) fn test_performer() -> GeneratedBody {
    crate::generate::generate(
        &crate::generate::Morphology::preset("performer").unwrap(),
        "performer",
    )
    .unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The script of the take named by `TAKE` (default `default`).
    fn script_from_env(body: &GeneratedBody, default: &str) -> scripts::Script {
        let name = std::env::var("TAKE").unwrap_or(default.into());
        scripts::all(body)
            .into_iter()
            .find(|s| s.name == name)
            .unwrap()
    }

    fn env_vec(name: &str) -> Option<Vec3> {
        let v: Vec<f32> = std::env::var(name)
            .ok()?
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        Some(Vec3::new(v[0], v[1], v[2]))
    }

    /// Debug aid: runs the take `TAKE` (default `arms_crossed`) with the
    /// elbow poles of its goals from `G0P` / `G1P` and the aim picks from
    /// `G0A` / `G1A` (`x,y,z`) and prints the worst signed gap of every pair
    /// during the hold.
    #[test]
    #[ignore]
    fn tune_take() {
        let body = test_performer();
        let index = RegionIndex::new(&body);
        let mut s = script_from_env(&body, "arms_crossed");
        for (k, var) in ["G0P", "G1P"].iter().enumerate() {
            if let Some(v) = env_vec(var) {
                s.goals[k].pole_rel = v;
            }
        }
        for (k, var) in ["G0A", "G1A"].iter().enumerate() {
            if let (Some(v), scripts::Aim::Surface(r, _)) = (env_vec(var), s.goals[k].aim) {
                s.goals[k].aim = scripts::Aim::Surface(r, v);
            }
        }
        if let Ok(v) = std::env::var("SW") {
            let dir: f32 = v.parse().unwrap();
            s.goals[0].clear =
                (dir != 0.0).then_some((Region::ForearmR, Region::ForearmL, 0.001, dir));
        }
        let t = run_script(&body, &index, &s).unwrap();
        let mut sk = Skinner::new(&body);
        let mut worst = vec![(f32::INFINITY, f32::NEG_INFINITY, 0usize); t.pairs.len()];
        for (f, pose) in t.take.frames.iter().enumerate().step_by(3) {
            let p = sk.pose(&body, pose).unwrap().positions_ws;
            for (k, (a, b)) in t.pairs.iter().enumerate() {
                if let Other::Region(b) = b {
                    let g = region_gap(&index, *a, *b, &p).unwrap().signed_m();
                    if f >= t.hold.0 && f <= t.hold.1 {
                        worst[k].0 = worst[k].0.min(g);
                        worst[k].1 = worst[k].1.max(g);
                    } else if g < 0.01 && g > -1.0 {
                        worst[k].2 += 1;
                    }
                }
            }
        }
        if std::env::var("DEEP").is_ok() {
            let f = (t.hold.0 + t.hold.1) / 2;
            let p = sk.pose(&body, &t.take.frames[f]).unwrap().positions_ws;
            for (a, b) in &t.pairs {
                let Other::Region(b) = b else { continue };
                for (x, y) in [(*a, *b), (*b, *a)] {
                    let shell = crate::geometry::TriangleBvh::new(
                        &p,
                        &index.shell_triangles[y.code() as usize],
                    );
                    let mut deep = (0.0f32, 0u32);
                    for &v in &index.vertices[x.code() as usize] {
                        if let Some((sd, _)) = shell.signed_distance(p[v as usize]) {
                            if -sd > deep.0 {
                                deep = (-sd, v);
                            }
                        }
                    }
                    if deep.0 > 0.0 {
                        let l = body.vertex_location(deep.1 as usize);
                        println!("frame {f}: {} vertex {} at {:.3} ({} along {:.2}) is {:.4} inside the shells of {}", x.name(), deep.1, p[deep.1 as usize], l.bone.name(), l.fraction_along, deep.0, y.name());
                    }
                }
            }
        }
        for (k, (a, b)) in t.pairs.iter().enumerate() {
            let b = match b {
                Other::Region(r) => r.name(),
                Other::Floor => "floor",
            };
            println!(
                "{} – {}: hold signed gap {:.4} … {:.4}; frames outside the hold within 1 cm: {}",
                a.name(),
                b,
                worst[k].0,
                worst[k].1,
                worst[k].2
            );
        }
    }

    /// Debug aid for `arms_crossed`: runs it at frame time `FT` (seconds,
    /// default 1/90; coarser is faster) and prints each pair's signed-gap
    /// range in the hold, the deepest interpenetration of the arms (and of
    /// the forearms and hands into the trunk) and the arm joints at mid-hold.
    /// Goal `k`'s `approach_ws`, `bulge_ws`, `pole_rest_rel` and `pole_rel`
    /// can be overridden with `G{k}W`, `G{k}B`, `G{k}R`, `G{k}P` (`x,y,z`);
    /// `PERFRAME` prints every frame with a depth over 3 mm or a pair
    /// within 1 cm but not in contact.
    #[test]
    #[ignore]
    fn tune_arms() {
        use crate::skeleton::HumanBone as H;
        let body = test_performer();
        let index = RegionIndex::new(&body);
        let mut s = script_from_env(&body, "arms_crossed");
        for (k, g) in s.goals.iter_mut().enumerate() {
            if let Some(v) = env_vec(&format!("G{k}W")) {
                g.approach_ws = Some(v);
            }
            if let Some(v) = env_vec(&format!("G{k}B")) {
                g.bulge_ws = v;
            }
            if let Some(v) = env_vec(&format!("G{k}R")) {
                g.pole_rest_rel = Some(v);
            }
            if let Some(v) = env_vec(&format!("G{k}P")) {
                g.pole_rel = v;
            }
        }
        let ft: f32 = std::env::var("FT").map_or(1.0 / 90.0, |v| v.parse().unwrap());
        let (frames, hold) = scripts::run(&body, &index, &s, ft).unwrap();
        let mut sk = Skinner::new(&body);
        use crate::skeleton::Side;
        let arm = |side, upper| measure::limb_shells(&body, side, upper);
        let trunk = measure::shells_named(&body, &["trunk"]);
        let groups = [
            ("arm_l–arm_r", arm(Side::Left, true), arm(Side::Right, true)),
            ("distal_l–trunk", arm(Side::Left, false), trunk.clone()),
            ("distal_r–trunk", arm(Side::Right, false), trunk),
        ];
        let mut worst = vec![(f32::INFINITY, f32::NEG_INFINITY); s.pairs.len()];
        let mut deep = vec![(0.0f32, None, 0usize); 2 * groups.len()];
        let mut contact_frames = vec![Vec::new(); s.pairs.len()];
        for (f, pose) in frames.iter().enumerate() {
            let p = sk.pose(&body, pose).unwrap().positions_ws;
            for (k, (a, b)) in s.pairs.iter().enumerate() {
                if let Other::Region(b) = b {
                    let g = region_gap(&index, *a, *b, &p).unwrap();
                    if g.distance_m <= CONTACT_THRESHOLD_M {
                        contact_frames[k].push(f);
                    } else if g.distance_m < 0.01 && std::env::var("PERFRAME").is_ok() {
                        println!(
                            "frame {f}: {}–{} {:.4} m apart",
                            a.name(),
                            b.name(),
                            g.distance_m
                        );
                    }
                    if f >= hold.0 && f <= hold.1 {
                        worst[k].0 = worst[k].0.min(g.signed_m());
                        worst[k].1 = worst[k].1.max(g.signed_m());
                    }
                }
            }
            for (k, (_, a, b)) in groups.iter().enumerate() {
                let (d, v) = measure::shell_group_depth(&body, &p, a, b);
                if d > 0.003 && std::env::var("PERFRAME").is_ok() {
                    println!("frame {f}: {} {d:.4}", groups[k].0);
                }
                let k = if f >= hold.0 && f <= hold.1 {
                    k
                } else {
                    k + groups.len()
                };
                if d > deep[k].0 {
                    deep[k] = (d, v, f);
                }
            }
        }
        println!("hold {hold:?} of {} frames", frames.len());
        let mut fastest = (0.0f32, 0usize);
        for f in 1..frames.len() {
            let (a, b) = (pose::fk(&body, &frames[f - 1]), pose::fk(&body, &frames[f]));
            for h in [H::LeftHand, H::RightHand] {
                let v = glam::Vec3::from(a[h.index()].translation)
                    .distance(glam::Vec3::from(b[h.index()].translation))
                    / ft;
                if v > fastest.0 {
                    fastest = (v, f);
                }
            }
        }
        println!(
            "fastest wrist {:.3} m/s into frame {}",
            fastest.0, fastest.1
        );
        for (k, (a, b)) in s.pairs.iter().enumerate() {
            let b = match b {
                Other::Region(r) => r.name(),
                Other::Floor => "floor",
            };
            let c = &contact_frames[k];
            println!(
                "{} – {b}: hold signed gap {:.4} … {:.4}; contact frames {:?}–{:?} ({})",
                a.name(),
                worst[k].0,
                worst[k].1,
                c.first(),
                c.last(),
                c.len()
            );
        }
        for (k, (name, ..)) in groups.iter().chain(groups.iter()).enumerate() {
            let (d, v, f) = deep[k];
            let name = if k < groups.len() {
                format!("{name} hold")
            } else {
                format!("{name} outside")
            };
            let at = v.map(|v| {
                let l = body.vertex_location(v as usize);
                format!(
                    "{} {} along {:.2}",
                    Region::ALL[body.mesh().regions[v as usize] as usize].name(),
                    l.bone.name(),
                    l.fraction_along
                )
            });
            println!("{name}: deepest {d:.4} m at frame {f}: {at:?}");
        }
        let mid = (hold.0 + hold.1) / 2;
        let p = sk.pose(&body, &frames[mid]).unwrap().positions_ws;
        for (a, b) in &s.pairs {
            if let Other::Region(b) = b {
                let g = region_gap(&index, *a, *b, &p).unwrap();
                let l = body.vertex_location(g.vertex as usize);
                println!(
                    "mid-hold {}–{}: {:.4} m, vertex {:.3} ({} along {:.2} angle {:.2}) to {:.3}",
                    a.name(),
                    b.name(),
                    g.signed_m(),
                    p[g.vertex as usize],
                    l.bone.name(),
                    l.fraction_along,
                    l.angle_rad,
                    g.point_ws
                );
            }
        }
        if let Ok(path) = std::env::var("DUMP") {
            use std::fmt::Write;
            let f: usize = std::env::var("DUMPF").map_or(mid, |v| v.parse().unwrap());
            let p = sk.pose(&body, &frames[f]).unwrap().positions_ws;
            let mut out = String::new();
            for (q, r) in p.iter().zip(&body.mesh().regions) {
                writeln!(out, "v {} {} {} {r}", q.x, q.y, q.z).unwrap();
            }
            for t in body.mesh().indices.chunks_exact(3) {
                writeln!(out, "f {} {} {}", t[0], t[1], t[2]).unwrap();
            }
            std::fs::write(path, out).unwrap();
        }
        let w = pose::fk(&body, &frames[mid]);
        for b in [
            H::RightUpperArm,
            H::RightLowerArm,
            H::RightHand,
            H::LeftUpperArm,
            H::LeftLowerArm,
            H::LeftHand,
            H::LeftMiddleProximal,
            H::RightMiddleProximal,
        ] {
            println!("{b:?}: {:.3}", glam::Vec3::from(w[b.index()].translation));
        }
    }

    /// Debug aid: `TAKE=name cargo test --lib takes::tests::print_take -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn print_take() {
        let body = test_performer();
        let name = std::env::var("TAKE").unwrap_or("hand_on_belly".into());
        let t = generate_take(&body, &name).unwrap().unwrap();
        let index = RegionIndex::new(&body);
        let mut sk = Skinner::new(&body);
        let mut prev: Option<Vec<glam::Affine3A>> = None;
        for (f, pose) in t.take.frames.iter().enumerate() {
            let w = pose::fk(&body, pose);
            if let Some(pw) = &prev {
                let (jmax, v) = (0..w.len())
                    .map(|i| {
                        (
                            i,
                            glam::Vec3::from(w[i].translation)
                                .distance(glam::Vec3::from(pw[i].translation))
                                * FRAME_RATE_HZ,
                        )
                    })
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                if v > 1.0 {
                    let at =
                        |b: crate::skeleton::HumanBone| glam::Vec3::from(w[b.index()].translation);
                    use crate::skeleton::HumanBone as H;
                    println!("frame {f}: joint {} at {v} m/s; hand_l {:.3} lower_arm_l {:.3} lower_leg_l {:.3}", body.avatar.skeleton.names[jmax], at(H::LeftHand), at(H::LeftLowerArm), at(H::LeftLowerLeg));
                }
            }
            prev = Some(w);
        }
        for (f, pose) in t.take.frames.iter().enumerate().step_by(6) {
            let p = sk.pose(&body, pose).unwrap().positions_ws;
            let w = pose::fk(&body, pose);
            let sh =
                glam::Vec3::from(w[crate::skeleton::HumanBone::RightUpperArm.index()].translation);
            let hips = glam::Vec3::from(w[0].translation);
            let mut line = format!("{f:4} shoulder_r {sh:.3} hips {hips:.3}");
            for (a, b) in &t.pairs {
                match b {
                    Other::Floor => {
                        line += &format!(
                            "  {}-floor y {:.4}",
                            a.name(),
                            lowest_vertex(&index, *a, &p).unwrap().1
                        )
                    }
                    Other::Region(b) => {
                        let g = region_gap(&index, *a, *b, &p).unwrap();
                        line += &format!(
                            "  {}-{} d {:.4} pen {:.4}",
                            a.name(),
                            b.name(),
                            g.distance_m,
                            g.penetration_m
                        );
                    }
                }
            }
            println!("{line}");
        }
    }
}

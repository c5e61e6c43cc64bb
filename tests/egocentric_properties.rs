//! Properties of egocentric encode → decode (paper Equation 1) on whole
//! bodies: identity, uniform scale, contact dominance, continuity, own-chain
//! exclusion, weight normalisation, missing digits.
//!
//! Bodies: the test humanoid of `tests/common/humanoid.rs` (the avatar
//! generator's presets are not on this branch yet), and as "very different
//! shape" a copy scaled by 1.25 with a much larger waist and hip girth and
//! longer hands.

mod prelude {
    pub use selftouch::{HumanBone, HumanoidMap, Skeleton, Transform};
}
#[path = "common/humanoid.rs"]
mod humanoid;

use glam::{Affine3A, Quat, Vec3};
use selftouch::egocentric::layout::{self, ELEMENT_COUNT, TARGET_COUNT};
use selftouch::egocentric::{
    decode, encode, BodyModel, EgoFrame, Measurements, PosedBody, Retargeted,
};
use selftouch::skeleton::{Digit, Side};
use selftouch::surface::{CapsuleCoords, SphereCoords, SurfacePrimitive, TriangleCoords};
use selftouch::{Pose, Skeleton};

struct Body {
    skeleton: Skeleton,
    model: BodyModel,
}

fn body(scale: f32, drop: &[&str], m: &Measurements) -> Body {
    let (skeleton, map) = humanoid::test_humanoid(scale, drop);
    let model = BodyModel::from_skeleton_anthropometric(&skeleton, &map, m).expect("model");
    Body { skeleton, model }
}

fn performer() -> Body {
    body(1.0, &[], &Measurements::default())
}

/// Scaled by 1.25, belly and hips much wider, hands longer.
fn fat_avatar() -> Body {
    let m = Measurements {
        waist_girth: Some(1.35),
        hip_girth: Some(1.45),
        hand_length: Some(0.26),
        ..Default::default()
    };
    body(1.25, &[], &m)
}

fn find(s: &Skeleton, name: &str) -> usize {
    s.find(name).unwrap_or_else(|| panic!("joint {name}"))
}

/// Named poses: rest, random small rotations, and a right hand on the belly
/// with the left hand at the mouth (contact-like poses).
fn pose(s: &Skeleton, which: u32, _scale: f32) -> Pose {
    // The rest root translation already carries the skeleton's scale.
    let mut p = Pose::rest(s);
    match which {
        0 => {}
        1..=3 => {
            let mut seed = 0x9E37_79B9u32.wrapping_mul(which + 7);
            let mut rnd = || {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                (seed as f32 / u32::MAX as f32) * 2.0 - 1.0
            };
            for q in p.local_rotations.iter_mut().skip(1) {
                *q = Quat::from_euler(glam::EulerRot::XYZ, 0.4 * rnd(), 0.4 * rnd(), 0.4 * rnd());
            }
        }
        _ => {
            // Right arm down and forward, elbow bent: hand in front of the belly.
            p.local_rotations[find(s, "rightUpperArm")] =
                Quat::from_rotation_z(-1.2) * Quat::from_rotation_y(-0.6);
            p.local_rotations[find(s, "rightLowerArm")] = Quat::from_rotation_y(-1.6);
            p.local_rotations[find(s, "leftUpperArm")] =
                Quat::from_rotation_z(1.1) * Quat::from_rotation_y(0.9);
            p.local_rotations[find(s, "leftLowerArm")] = Quat::from_rotation_y(2.2);
        }
    }
    p
}

fn world(s: &Skeleton, p: &Pose) -> Vec<Affine3A> {
    let mut w = vec![Affine3A::IDENTITY; s.len()];
    s.world_transforms(p, &mut w);
    w
}

fn posed(b: &Body, which: u32, scale: f32) -> PosedBody {
    b.model
        .posed(&world(&b.skeleton, &pose(&b.skeleton, which, scale)))
}

fn roundtrip(
    perf: &Body,
    perf_posed: &PosedBody,
    avatar: &Body,
    avatar_posed: &PosedBody,
) -> (EgoFrame, Retargeted) {
    let mut f = EgoFrame::new();
    encode(&perf.model, perf_posed, &mut f);
    let mut out = Retargeted::new();
    decode(&f, &avatar.model, avatar_posed, &mut out);
    (f, out)
}

/// The point of element `i` of `p` at raw coordinates `c`.
fn point_on(p: &PosedBody, i: usize, c: [f32; 3]) -> Vec3 {
    if i < layout::TRIANGLE_COUNT {
        p.triangles[i].point_at(&TriangleCoords::from_array(c))
    } else if i < layout::HEAD {
        p.capsules[i - layout::CAPSULE_BASE].point_at(&CapsuleCoords {
            t: c[0],
            theta: c[1],
            elevation: c[2],
        })
    } else {
        p.head.point_at(&SphereCoords {
            azimuth: c[0],
            elevation: c[1],
        })
    }
}

/// Decoding onto the performer's own posed surface gives back every target
/// (x + R v = p term by term, and the weights sum to 1), for rest, random
/// and contact poses, and with targets placed exactly on surfaces.
#[test]
fn identity_on_own_surface() {
    let b = performer();
    for which in 0..5 {
        let mut p = posed(&b, which, 1.0);
        for pass in 0..2 {
            if pass == 1 {
                // Contacts: right palm on the belly, left index tip on the lips, left sole heel on the floor.
                let [_, ri, _] = layout::palm_targets(Side::Right);
                p.targets_ws[ri] = point_on(&p, layout::trunk_front(2, 0), [0.3, 0.3, 0.4]);
                p.targets_ws[layout::fingertip(Side::Left, Digit::Index)] =
                    point_on(&p, layout::FACE[3], [0.2, 0.6, 0.2]);
                p.targets_ws[layout::sole_targets(Side::Left)[0]].y = 0.0;
            }
            let (_, out) = roundtrip(&b, &p, &b, &p);
            for j in 0..TARGET_COUNT {
                assert!(out.is_valid(j), "pose {which}: target {j}");
                let e = out.position_ws[j].distance(p.targets_ws[j]);
                assert!(
                    e <= 1e-5,
                    "pose {which} pass {pass}: {} off by {e} m",
                    layout::TARGETS[j].name
                );
            }
        }
    }
}

/// Onto a copy whose skeleton offsets (and so body model) are scaled by k,
/// posed with the same rotations, every target scales by k about the origin
/// (τ'/τ = k, x' = k x, R' = R, leg'/leg = k).
#[test]
fn uniform_scale() {
    let b = performer();
    for k in [0.6f32, 1.37] {
        let a = body(k, &[], &Measurements::default());
        for which in [0, 2, 4] {
            let pp = posed(&b, which, 1.0);
            let pa = posed(&a, which, k);
            let (_, out) = roundtrip(&b, &pp, &a, &pa);
            let root: Vec3 = world(&b.skeleton, &pose(&b.skeleton, which, 1.0))[0]
                .translation
                .into();
            let root_a: Vec3 = world(&a.skeleton, &pose(&a.skeleton, which, k))[0]
                .translation
                .into();
            for j in 0..TARGET_COUNT {
                let want = (pp.targets_ws[j] - root) * k;
                let got = out.position_ws[j] - root_a;
                assert!(
                    got.distance(want) <= 1e-4,
                    "k {k} pose {which} {}: {got} vs {want}",
                    layout::TARGETS[j].name
                );
            }
        }
    }
}

/// A target lying exactly on an element gets λ ≥ 0.99 for it, and decodes
/// onto the avatar's element at the same normalised place (within 3 mm on a
/// body 1.25× larger with a much wider belly and hips).
#[test]
fn contact_dominance() {
    let b = performer();
    let a = fat_avatar();
    let pp0 = posed(&b, 0, 1.0);
    let pa = posed(&a, 0, 1.25);
    let [_, j, _] = layout::palm_targets(Side::Right);
    let cases: [(usize, [f32; 3]); 7] = [
        (layout::trunk_front(1, 1), [0.33, 0.33, 0.34]),
        (layout::trunk_front(3, 0), [0.5, 0.3, 0.2]),
        (layout::trunk_back(1, 0), [0.3, 0.4, 0.3]),
        (layout::FACE[3], [0.34, 0.33, 0.33]),
        (layout::thigh(Side::Left), [0.5, 0.4, 0.0]),
        (layout::forearm(Side::Left), [0.5, -1.0, 0.0]),
        (layout::HEAD, [0.3, 0.6, 0.0]),
    ];
    for (i, c) in cases {
        let mut pp = pp0.clone();
        pp.targets_ws[j] = point_on(&pp, i, c);
        let (f, out) = roundtrip(&b, &pp, &a, &pa);
        let w = f.weight[EgoFrame::at(j, i)];
        assert!(w >= 0.99, "{}: λ = {w}", layout::ELEMENTS[i].name);
        assert_eq!(out.dominant[j] as usize, i);
        let want = point_on(&pa, i, c);
        let e = out.position_ws[j].distance(want);
        eprintln!(
            "{}: λ = {w}, decoded {e} m from the contact point",
            layout::ELEMENTS[i].name
        );
        assert!(
            e <= 3e-3,
            "{}: decoded {e} m from the avatar's contact point",
            layout::ELEMENTS[i].name
        );
        assert!(out.nearest_distance[j] < 1e-4);
    }
}

/// Sweeping the right palm heel down the front of the trunk (chest → belly →
/// hip, crossing four bands and the triangle diagonals) 2 cm in front of the
/// surface and on it: the decoded point moves continuously. Bound: every
/// jump ≤ 5 × the step length × the avatar's scale (1.25), while a
/// discontinuity at an element boundary would jump by centimetres.
#[test]
fn continuity_across_elements() {
    let b = performer();
    let a = fat_avatar();
    let pp0 = posed(&b, 0, 1.0);
    let pa = posed(&a, 0, 1.25);
    let j = layout::palm_targets(Side::Right)[0];
    // A column of the front grid, 60 % of the way from the right to the left
    // flank: piecewise linear through the five levels.
    let column: Vec<Vec3> = (0..5)
        .map(|k| {
            pp0.anchors_ws[layout::anchor_front(k, Side::Left)]
                .lerp(pp0.anchors_ws[layout::anchor_front(k, Side::Right)], 0.4)
        })
        .collect();
    let n = 400;
    for offset in [0.02f32, 0.0] {
        let mut prev: Option<Vec3> = None;
        let mut prev_target: Option<Vec3> = None;
        let mut max_jump = 0.0f32;
        let mut step_len = 0.0f32;
        for s in 0..=n {
            let t = 4.0 * s as f32 / n as f32;
            let k = (t as usize).min(3);
            let q = column[k].lerp(column[k + 1], t - k as f32) + Vec3::Z * offset;
            if let Some(pv) = prev_target.replace(q) {
                step_len = step_len.max(q.distance(pv));
            }
            let mut pp = pp0.clone();
            pp.targets_ws[j] = q;
            let (_, out) = roundtrip(&b, &pp, &a, &pa);
            let p = out.position_ws[j];
            if let Some(pv) = prev.replace(p) {
                max_jump = max_jump.max(p.distance(pv));
            }
        }
        let bound = 5.0 * step_len.max(0.5 / n as f32) * 1.25;
        eprintln!("offset {offset}: step {step_len} m, max jump {max_jump} m, bound {bound} m");
        assert!(
            max_jump <= bound,
            "offset {offset}: max jump {max_jump} m > {bound} m"
        );
        assert!(max_jump > 0.0);
    }
}

/// Shrinking the avatar's right forearm capsule changes nothing for the right
/// palm and dorsum targets (own chain), but does change a left fingertip
/// resting on that forearm (control: the change is visible where it should be).
#[test]
fn own_chain_exclusion_forearm() {
    let b = performer();
    let a = fat_avatar();
    let mut thin = fat_avatar();
    let slot = thin
        .model
        .capsule_slot(layout::forearm(Side::Right))
        .unwrap();
    thin.model.capsule_radius[slot] *= 0.4;
    let mut pp = posed(&b, 4, 1.0);
    let tip = layout::fingertip(Side::Left, Digit::Index);
    pp.targets_ws[tip] = point_on(&pp, layout::forearm(Side::Right), [0.4, 1.0, 0.0]);
    let pa = posed(&a, 4, 1.25);
    let pt = posed(&thin, 4, 1.25);
    let (f, out_a) = roundtrip(&b, &pp, &a, &pa);
    let mut out_t = Retargeted::new();
    decode(&f, &thin.model, &pt, &mut out_t);
    let mut palm = layout::palm_targets(Side::Right).to_vec();
    palm.push(layout::dorsum_target(Side::Right));
    for j in palm {
        assert_eq!(f.weight[EgoFrame::at(j, layout::forearm(Side::Right))], 0.0);
        assert_eq!(
            out_a.position_ws[j],
            out_t.position_ws[j],
            "{}",
            layout::TARGETS[j].name
        );
    }
    let moved = out_a.position_ws[tip].distance(out_t.position_ws[tip]);
    assert!(
        moved > 0.005,
        "the fingertip on the forearm should follow its surface: moved {moved}"
    );
}

/// Pinch: the left thumb tip on the left index pad. The thumb's own capsules
/// are excluded, the index's are not; the thumb tip decodes onto the
/// avatar's index pad (within 2 mm) at the same normalised place.
#[test]
fn pinch_uses_other_finger_of_same_hand() {
    let b = performer();
    let a = fat_avatar();
    let mut pp = posed(&b, 0, 1.0);
    let pa = posed(&a, 0, 1.25);
    let thumb = layout::fingertip(Side::Left, Digit::Thumb);
    let index_distal = layout::finger_capsule(Side::Left, Digit::Index, 2);
    // The index pad: where the index fingertip target projects on its distal capsule.
    let pad = pp.capsules[index_distal - layout::CAPSULE_BASE]
        .project(pp.targets_ws[layout::fingertip(Side::Left, Digit::Index)]);
    pp.targets_ws[thumb] = pad.point;
    let (f, out) = roundtrip(&b, &pp, &a, &pa);
    for s in 0..3 {
        assert_eq!(
            f.weight[EgoFrame::at(thumb, layout::finger_capsule(Side::Left, Digit::Thumb, s))],
            0.0
        );
    }
    assert_eq!(out.dominant[thumb] as usize, index_distal);
    let c = pad.coords;
    let want = pa.capsules[index_distal - layout::CAPSULE_BASE].point_at(&c);
    let e = out.position_ws[thumb].distance(want);
    eprintln!("pinch: λ = {}, error {e} m", out.max_weight[thumb]);
    assert!(
        e <= 2e-3,
        "thumb tip decoded {e} m from the avatar's index pad"
    );
}

/// Σ λ = 1 for every target and both weight sets; finger capsules weigh 0
/// for body-level targets and own chains weigh 0 everywhere; fingertips do
/// get weight from other fingers' capsules.
#[test]
fn weights_are_normalised_and_masked() {
    let b = performer();
    for which in 0..5 {
        let p = posed(&b, which, 1.0);
        let mut f = EgoFrame::new();
        encode(&b.model, &p, &mut f);
        for j in 0..TARGET_COUNT {
            let row = &f.weight[j * ELEMENT_COUNT..(j + 1) * ELEMENT_COUNT];
            let sum: f32 = row.iter().sum();
            assert!((sum - 1.0).abs() < 1e-5, "target {j}: Σλ = {sum}");
            for (i, &w) in row.iter().enumerate() {
                assert!(w >= 0.0);
                if layout::is_own_chain(i, j)
                    || (j < layout::BODY_TARGET_COUNT && layout::is_finger_capsule(i))
                {
                    assert_eq!(w, 0.0, "target {j} element {i}");
                }
            }
            assert!((0.0..=1.0).contains(&f.floor_weight[j]));
        }
        let tip = layout::fingertip(Side::Right, Digit::Middle);
        let other: f32 = (0..3)
            .map(|s| {
                f.weight[EgoFrame::at(tip, layout::finger_capsule(Side::Right, Digit::Index, s))]
            })
            .sum();
        assert!(other > 0.0, "neighbouring finger counts for a fingertip");
    }
}

/// A 4-digit body (no little fingers) has 8 + 2·12 capsules and 8
/// fingertips; it round-trips onto itself, and decodes to and from a
/// 5-digit body (the missing fingertips are just not valid).
#[test]
fn missing_digit() {
    let four = body(1.0, &["Little"], &Measurements::default());
    assert_eq!(four.model.capsule_layout.len(), 8 + 24);
    assert_eq!(four.model.target_layout.len(), 26);
    assert!(four
        .model
        .capsule_slot(layout::finger_capsule(Side::Left, Digit::Little, 0))
        .is_none());
    assert!(four
        .model
        .target_slot(layout::fingertip(Side::Right, Digit::Little))
        .is_none());
    let p4 = posed(&four, 4, 1.0);
    let (_, out) = roundtrip(&four, &p4, &four, &p4);
    for j in 0..TARGET_COUNT {
        let present = p4.has_target(j);
        assert_eq!(out.is_valid(j), present);
        if present {
            assert!(out.position_ws[j].distance(p4.targets_ws[j]) <= 1e-5);
        }
    }
    let five = fat_avatar();
    let p5 = posed(&five, 4, 1.25);
    let (_, out) = roundtrip(&four, &p4, &five, &p5);
    assert!(!out.is_valid(layout::fingertip(Side::Left, Digit::Little)));
    assert!(out.is_valid(layout::fingertip(Side::Left, Digit::Ring)));
    let perf = performer();
    let pp = posed(&perf, 4, 1.0);
    let (_, out) = roundtrip(&perf, &pp, &four, &p4);
    for j in 0..TARGET_COUNT {
        assert_eq!(out.is_valid(j), p4.has_target(j), "target {j}");
        if out.is_valid(j) {
            assert!(out.position_ws[j].is_finite());
            // Same skeleton apart from the little fingers: targets come back close.
            assert!(
                out.position_ws[j].distance(pp.targets_ws[j]) < 0.01,
                "{}",
                layout::TARGETS[j].name
            );
        }
    }
}

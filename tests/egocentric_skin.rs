//! Skin height fields in encode → decode ([`selftouch::egocentric::skin`]):
//! identity with fields, `h = 0` ≡ no field bit for bit, the closed-form
//! skin shift of a target in contact, and no effect on a target far from
//! the skin.
//!
//! Bodies: the test humanoid (anthropometric, so the fields here are made
//! up: smooth pseudo-random heights of a few cm on the trunk and face
//! triangles, as a mesh calibration would give).

mod prelude {
    pub use selftouch::{HumanBone, HumanoidMap, Skeleton, Transform};
}
#[path = "common/humanoid.rs"]
mod humanoid;

use glam::{Affine3A, Quat, Vec3};
use selftouch::egocentric::layout::{self, TARGET_COUNT, TRIANGLE_COUNT};
use selftouch::egocentric::skin::{lattice_barycentrics, skin_blend, SKIN_SAMPLES};
use selftouch::egocentric::{
    decode, encode, BodyModel, EgoFrame, Measurements, PosedBody, Retargeted,
};
use selftouch::skeleton::Side;
use selftouch::surface::{SurfacePrimitive, TriangleCoords};
use selftouch::{Pose, Skeleton};

fn body(scale: f32, m: &Measurements) -> (Skeleton, BodyModel) {
    let (s, map) = humanoid::test_humanoid(scale, &[]);
    let b = BodyModel::from_skeleton_anthropometric(&s, &map, m).unwrap();
    (s, b)
}

/// A smooth made-up field: `amp · (1 + sin(…)) / 2` of the lattice
/// barycentrics (≥ 0: skin in front of the chord, all of it used),
/// different per triangle, zero on palms and soles.
fn field(seed: f32, amp: f32) -> Vec<f32> {
    let bary = lattice_barycentrics();
    let mut h = vec![0.0; TRIANGLE_COUNT * SKIN_SAMPLES];
    for t in 0..18 {
        for (s, b) in bary.iter().enumerate() {
            let x = seed + t as f32 * 0.7 + 2.1 * b[0] - 1.3 * b[1] + 0.4 * b[2];
            h[t * SKIN_SAMPLES + s] = amp * 0.5 * (1.0 + x.sin());
        }
    }
    h
}

fn world(s: &Skeleton, p: &Pose) -> Vec<Affine3A> {
    let mut w = vec![Affine3A::IDENTITY; s.len()];
    s.world_transforms(p, &mut w);
    w
}

/// Right arm down and forward, elbow bent (hand in front of the belly).
fn belly_pose(s: &Skeleton) -> Pose {
    let mut p = Pose::rest(s);
    let j = |n: &str| s.find(n).unwrap();
    p.local_rotations[j("rightUpperArm")] =
        Quat::from_rotation_z(-1.2) * Quat::from_rotation_y(-0.6);
    p.local_rotations[j("rightLowerArm")] = Quat::from_rotation_y(-1.6);
    p
}

/// The skin point of triangle `t` at barycentrics `c` on `posed` with `model`'s field.
fn skin_point(model: &BodyModel, posed: &PosedBody, t: usize, c: [f32; 3]) -> Vec3 {
    let tri = &posed.triangles[t];
    tri.point_at(&TriangleCoords::from_array(c)) + tri.face_normal() * model.skin_lift_at(t, c)
}

fn roundtrip(
    perf: &BodyModel,
    pp: &PosedBody,
    av: &BodyModel,
    ap: &PosedBody,
) -> (EgoFrame, Retargeted) {
    let mut f = EgoFrame::new();
    encode(perf, pp, &mut f);
    let mut out = Retargeted::new();
    decode(&f, av, ap, &mut out);
    (f, out)
}

/// Avatar = performer, with a skin field: every target comes back (the
/// skin height is taken off at encode and put back at decode), for rest
/// and a contact pose, targets on the skin included.
#[test]
fn identity_with_a_skin_field() {
    let (s, mut b) = body(1.0, &Measurements::default());
    b.skin_height = field(0.3, 0.03);
    b.validate().unwrap();
    for pose in [Pose::rest(&s), belly_pose(&s)] {
        let mut p = b.posed(&world(&s, &pose));
        // Right palm index MCP on the belly's skin, left heel on the chest's.
        let [_, ri, _] = layout::palm_targets(Side::Right);
        p.targets_ws[ri] = skin_point(&b, &p, layout::trunk_front(2, 0), [0.3, 0.3, 0.4]);
        p.targets_ws[layout::palm_targets(Side::Left)[0]] =
            skin_point(&b, &p, layout::trunk_front(0, 1), [0.2, 0.5, 0.3]);
        let (f, out) = roundtrip(&b, &p, &b, &p);
        let k = EgoFrame::at(ri, layout::trunk_front(2, 0));
        assert!(f.skin_blend[k] > 0.99, "{}", f.skin_blend[k]);
        assert!(f.skin_height[k].abs() > 1e-3, "the field is exercised");
        for j in 0..TARGET_COUNT {
            let e = out.position_ws[j].distance(p.targets_ws[j]);
            assert!(e <= 1e-5, "{}: {e} m", layout::TARGETS[j].name);
        }
    }
}

/// A field of zeros is no field: every decoded value is bit for bit the
/// one without a field (performer → a fatter, larger avatar); so is a
/// field whose skin lies everywhere behind the triangles (only the skin in
/// front of a chord is used).
#[test]
fn zero_field_is_bit_identical_to_no_field() {
    for behind in [false, true] {
        zero_or_behind(behind);
    }
}

fn zero_or_behind(behind: bool) {
    let (ps, perf) = body(1.0, &Measurements::default());
    let m = Measurements {
        waist_girth: Some(1.3),
        ..Default::default()
    };
    let (avs, av) = body(1.2, &m);
    let (mut perf0, mut av0) = (perf.clone(), av.clone());
    let h = if behind { -0.04 } else { 0.0 };
    perf0.skin_height = vec![h; TRIANGLE_COUNT * SKIN_SAMPLES];
    av0.skin_height = vec![1.5 * h; TRIANGLE_COUNT * SKIN_SAMPLES];
    for pose in [Pose::rest(&ps), belly_pose(&ps)] {
        let pp = perf.posed(&world(&ps, &pose));
        let apose = belly_pose(&avs);
        let ap = av.posed(&world(&avs, &apose));
        let (_, a) = roundtrip(&perf, &pp, &av, &ap);
        let (_, b) = roundtrip(&perf0, &pp, &av0, &ap);
        for j in 0..TARGET_COUNT {
            assert_eq!(a.is_valid(j), b.is_valid(j));
            assert_eq!(
                a.position_ws[j].to_array().map(f32::to_bits),
                b.position_ws[j].to_array().map(f32::to_bits),
                "target {j}"
            );
            assert_eq!(a.max_weight[j].to_bits(), b.max_weight[j].to_bits());
            assert_eq!(
                a.nearest_distance[j].to_bits(),
                b.nearest_distance[j].to_bits()
            );
        }
    }
}

/// Same body and pose, the avatar's field = the performer's + δ: a target
/// on the performer's skin moves by exactly `Σ_i λ_i b_i δ n_i / Σ λ` (the
/// definition, with `b_i` its skin blends and `n_i` the triangle normals;
/// τ'/τ = 1), outward by at most δ; a target 5 cm off the skin (blend 0 everywhere) does not
/// move at all.
#[test]
fn a_skin_offset_moves_contacts_only() {
    let (s, mut perf) = body(1.0, &Measurements::default());
    perf.skin_height = field(1.1, 0.02);
    let delta = 0.013;
    let mut av = perf.clone();
    for h in &mut av.skin_height[..18 * SKIN_SAMPLES] {
        *h += delta;
    }
    let pose = belly_pose(&s);
    let mut p = perf.posed(&world(&s, &pose));
    let t = layout::trunk_front(2, 0);
    let c = [0.3, 0.3, 0.4];
    let [_, ri, _] = layout::palm_targets(Side::Right);
    let on_skin = skin_point(&perf, &p, t, c);
    let n = p.triangles[t].face_normal();
    p.targets_ws[ri] = on_skin;
    let far = layout::palm_targets(Side::Left)[0];
    p.targets_ws[far] = skin_point(&perf, &p, layout::trunk_front(0, 1), c) + n * 0.05;
    let (f, out) = roundtrip(&perf, &p, &av, &p);
    // Closed form from the frame's own weights and blends.
    let (mut shift, mut wsum) = (Vec3::ZERO, 0.0f32);
    let mut bits = f.active[ri];
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let k = EgoFrame::at(ri, i);
        wsum += f.weight[k];
        if i < 18 {
            shift += p.triangles[i].face_normal() * (f.weight[k] * f.skin_blend[k] * delta);
        }
    }
    let lf = f.floor_weight[ri];
    let want = on_skin + shift / wsum * Vec3::new(1.0, 1.0 - lf, 1.0);
    let got = out.position_ws[ri];
    assert!(got.distance(want) < 1e-5, "{got} vs {want}");
    // Outward along the belly's normal, by at most δ (the share of the
    // weight on fields shifted by δ, blended).
    let along = (got - on_skin).dot(n);
    assert!(along > 0.3 * delta && along <= delta * 1.0001, "{along}");
    // Far from the skin: untouched, bit for bit.
    assert!((0..layout::TRIANGLE_COUNT)
        .all(|i| f.skin_blend[EgoFrame::at(far, i)] == 0.0 || f.active[far] >> i & 1 == 0));
    let (_, same) = roundtrip(&perf, &p, &perf, &p);
    assert_eq!(
        out.position_ws[far].to_array().map(f32::to_bits),
        same.position_ws[far].to_array().map(f32::to_bits)
    );
}

/// The blend: 1 on the skin, 0 from `SKIN_CONTACT_RANGE` on, linear between.
#[test]
fn skin_blend_closed_form() {
    use selftouch::egocentric::skin::SKIN_CONTACT_RANGE as R;
    assert_eq!(skin_blend(Vec3::new(0.0, 0.0, 0.004), 0.004), 1.0);
    assert!((skin_blend(Vec3::new(0.0, 0.0, 0.5 * R), 0.0) - 0.5).abs() < 1e-6);
    // 3-4-5 triangle: |v − h n̂| = 5 mm.
    let b = skin_blend(Vec3::new(0.003, 0.0, 0.01), 0.006);
    assert!((b - (1.0 - 0.005 / R)).abs() < 1e-6, "{b}");
    assert_eq!(skin_blend(Vec3::new(0.0, 0.0, -0.05), 0.0), 0.0);
}

//! Egocentric encode → decode between the avatar generator's presets
//! (very different shapes): performer → ogre and performer → child.
//! Contact dominance and continuity, as in `egocentric_properties.rs` but on
//! the generator's skeletons (anthropometric body models, no mesh fit).

mod prelude {
    pub use selftouch::{HumanBone, HumanoidMap, Skeleton, Transform};
}
#[path = "common/humanoid.rs"]
mod humanoid;

use glam::Vec3;
use selftouch::egocentric::layout::{self, TARGET_COUNT};
use selftouch::egocentric::{
    decode, encode, BodyModel, EgoFrame, Measurements, PosedBody, Retargeted,
};
use selftouch::generate::{build_avatar, Morphology};
use selftouch::skeleton::Side;
use selftouch::surface::{CapsuleCoords, SphereCoords, SurfacePrimitive, TriangleCoords};
use selftouch::Skeleton;

fn preset(name: &str) -> (Skeleton, BodyModel, PosedBody) {
    let m = Morphology::preset(name).expect("preset");
    let avatar = build_avatar(&m, name);
    let skeleton = avatar.skeleton;
    let map = humanoid::map_by_name(&skeleton);
    let model = BodyModel::from_skeleton_anthropometric(&skeleton, &map, &Measurements::default())
        .expect("model");
    let posed = model.posed(&skeleton.rest_world_vec());
    (skeleton, model, posed)
}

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

/// Identity holds on every preset's own surface.
#[test]
fn identity_on_every_preset() {
    for name in selftouch::generate::PRESETS {
        let (_, model, p) = preset(name);
        let mut f = EgoFrame::new();
        encode(&model, &p, &mut f);
        let mut out = Retargeted::new();
        decode(&f, &model, &p, &mut out);
        for j in 0..TARGET_COUNT {
            assert!(
                out.position_ws[j].distance(p.targets_ws[j]) <= 1e-5,
                "{name}: target {j}"
            );
        }
    }
}

/// Contacts stay contacts from the performer onto the ogre and the child:
/// λ ≥ 0.99 on the touched element and the decoded point within 3 mm of the
/// avatar's element at the same normalised place.
#[test]
fn contact_dominance_performer_to_ogre_and_child() {
    let (_, perf, pp0) = preset("performer");
    let j = layout::palm_targets(Side::Right)[1];
    let cases: [(usize, [f32; 3]); 6] = [
        (layout::trunk_front(1, 1), [0.33, 0.33, 0.34]),
        (layout::trunk_front(3, 0), [0.5, 0.3, 0.2]),
        (layout::FACE[3], [0.34, 0.33, 0.33]),
        (layout::thigh(Side::Left), [0.5, 0.4, 0.0]),
        (layout::forearm(Side::Left), [0.5, -1.0, 0.0]),
        (layout::HEAD, [0.3, 0.6, 0.0]),
    ];
    for avatar in ["ogre", "child"] {
        let (_, am, pa) = preset(avatar);
        for (i, c) in cases {
            let mut pp = pp0.clone();
            pp.targets_ws[j] = point_on(&pp, i, c);
            let mut f = EgoFrame::new();
            encode(&perf, &pp, &mut f);
            let mut out = Retargeted::new();
            decode(&f, &am, &pa, &mut out);
            let w = f.weight[EgoFrame::at(j, i)];
            let e = out.position_ws[j].distance(point_on(&pa, i, c));
            eprintln!("{avatar} {}: λ = {w}, {e} m", layout::ELEMENTS[i].name);
            assert!(w >= 0.99, "{avatar} {}: λ = {w}", layout::ELEMENTS[i].name);
            assert!(
                e <= 3e-3,
                "{avatar} {}: {e} m off",
                layout::ELEMENTS[i].name
            );
        }
    }
}

/// The hand sweeping down the front of the trunk decodes continuously onto
/// the ogre: every jump ≤ 5 × step × (ogre/performer leg ratio).
#[test]
fn continuity_performer_to_ogre() {
    let (_, perf, pp0) = preset("performer");
    let (_, am, pa) = preset("ogre");
    let j = layout::palm_targets(Side::Right)[0];
    let column: Vec<Vec3> = (0..5)
        .map(|k| {
            pp0.anchors_ws[layout::anchor_front(k, Side::Left)]
                .lerp(pp0.anchors_ws[layout::anchor_front(k, Side::Right)], 0.4)
        })
        .collect();
    let n = 400;
    let ratio = am.leg_length / perf.leg_length;
    let (mut prev, mut prev_q) = (None::<Vec3>, None::<Vec3>);
    let (mut max_jump, mut step) = (0.0f32, 0.0f32);
    let mut f = EgoFrame::new();
    let mut out = Retargeted::new();
    for s in 0..=n {
        let t = 4.0 * s as f32 / n as f32;
        let k = (t as usize).min(3);
        let q = column[k].lerp(column[k + 1], t - k as f32) + Vec3::Z * 0.01;
        if let Some(v) = prev_q.replace(q) {
            step = step.max(q.distance(v));
        }
        let mut pp = pp0.clone();
        pp.targets_ws[j] = q;
        encode(&perf, &pp, &mut f);
        decode(&f, &am, &pa, &mut out);
        if let Some(v) = prev.replace(out.position_ws[j]) {
            max_jump = max_jump.max(out.position_ws[j].distance(v));
        }
    }
    let bound = 5.0 * step * ratio.max(1.0);
    eprintln!("ogre sweep: step {step}, max jump {max_jump}, bound {bound}");
    assert!(max_jump <= bound && max_jump > 0.0);
}

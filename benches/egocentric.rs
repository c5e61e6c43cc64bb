//! Egocentric hot paths: "coordinates of one frame" (encode, 28 targets ×
//! 65 elements) and "one retro-projection" (decode), the generator's
//! performer preset → its ogre preset (anthropometric body models).

mod prelude {
    pub use selftouch::{HumanBone, HumanoidMap, Skeleton, Transform};
}
#[path = "../tests/common/humanoid.rs"]
mod humanoid;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Affine3A, Quat};
use selftouch::egocentric::{
    decode, encode, BodyModel, EgoFrame, Measurements, PosedBody, Retargeted,
};
use selftouch::generate::{build_avatar, Morphology};
use selftouch::{Pose, Skeleton};

fn preset(name: &str) -> (Skeleton, BodyModel) {
    let skeleton = build_avatar(&Morphology::preset(name).unwrap(), name).skeleton;
    let map = humanoid::map_by_name(&skeleton);
    let model =
        BodyModel::from_skeleton_anthropometric(&skeleton, &map, &Measurements::default()).unwrap();
    (skeleton, model)
}
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let (ps, perf) = preset("performer");
    let (as_, avatar) = preset("ogre");
    // Right hand towards the belly, left hand up.
    let mut pose = Pose::rest(&ps);
    pose.local_rotations[ps.find("rightUpperArm").unwrap()] =
        Quat::from_rotation_z(-1.2) * Quat::from_rotation_y(-0.6);
    pose.local_rotations[ps.find("rightLowerArm").unwrap()] = Quat::from_rotation_y(-1.6);
    pose.local_rotations[ps.find("leftUpperArm").unwrap()] =
        Quat::from_rotation_z(1.1) * Quat::from_rotation_y(0.9);
    let mut wp = vec![Affine3A::IDENTITY; ps.len()];
    ps.world_transforms(&pose, &mut wp);
    let mut wa = vec![Affine3A::IDENTITY; as_.len()];
    as_.world_transforms(&Pose::rest(&as_), &mut wa);
    let mut posed_p = PosedBody::new(&perf);
    perf.pose(&wp, &mut posed_p);
    let mut posed_a = PosedBody::new(&avatar);
    avatar.pose(&wa, &mut posed_a);
    let mut frame = EgoFrame::new();
    let mut out = Retargeted::new();

    c.bench_function("coordinates of one frame", |b| {
        b.iter(|| encode(black_box(&perf), black_box(&posed_p), &mut frame))
    });
    encode(&perf, &posed_p, &mut frame);
    let active: u32 = frame.active.iter().map(|m| m.count_ones()).sum();
    eprintln!(
        "active (target, element) pairs after the skip mask: {active} of {}",
        28 * 65
    );
    c.bench_function("one retro-projection", |b| {
        b.iter(|| {
            decode(
                black_box(&frame),
                black_box(&avatar),
                black_box(&posed_a),
                &mut out,
            )
        })
    });
    c.bench_function("pose a body (65 elements, 28 targets)", |b| {
        b.iter(|| perf.pose(black_box(&wp), &mut posed_p))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Egocentric hot paths: "coordinates of one frame" (encode, 28 targets ×
//! 65 elements) and "one retro-projection" (decode), the generator's
//! performer preset → its ogre preset (anthropometric body models).

mod prelude {
    pub use selftouch::{HumanBone, HumanoidMap, Skeleton, Transform};
}
#[path = "../tests/common/humanoid.rs"]
mod humanoid;

#[path = "common/ego_scene.rs"]
mod ego_scene;

use criterion::{criterion_group, criterion_main, Criterion};
use selftouch::egocentric::{decode, encode, EgoFrame, Retargeted};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let ego_scene::EgoScene {
        performer: perf,
        avatar,
        performer_world_from_joint: wp,
        performer_posed: mut posed_p,
        avatar_posed: posed_a,
    } = ego_scene::ego_scene();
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

//! Live estimation: one XR sample (head, two tracked hands) → one
//! performer frame.

use criterion::{criterion_group, criterion_main, Criterion};
use selftouch::live::synth::sample_from_pose;
use selftouch::live::{Estimator, PerformerBody};
use selftouch::Pose;

fn bench(c: &mut Criterion) {
    let body = PerformerBody::preset();
    let mut s = sample_from_pose(&body, &Pose::rest(&body.skeleton), 0.0);
    let mut e = Estimator::new(body);
    let mut t = 0.0;
    c.bench_function("live_estimate", |b| {
        b.iter(|| {
            t += 1.0 / 90.0;
            s.time_s = t;
            std::hint::black_box(e.estimate(&s));
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

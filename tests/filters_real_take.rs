//! The filters and jitter metric on a real motion-capture take
//! (`takes/dme_cmu_example.bvh`, CMU locomotion at 120 fps): only the root
//! translation channels are read here (the first three numbers of each
//! frame line, as the file's ROOT declares `Xposition Yposition
//! Zposition` first), so the test does not depend on the BVH reader.

use glam::Vec3;
use selftouch::filter::{smooth_vec3, OneEuroParams, OneEuroVec3, DEFAULT_CUTOFF_HZ};
use selftouch::metrics::{jitter_ratio, mean_jerk};

fn root_track() -> Option<(Vec<Vec3>, f32)> {
    let Some(dir) = selftouch::shared_data_dir() else {
        eprintln!("skipping: shared data folder absent");
        return None;
    };
    let text = std::fs::read_to_string(dir.join("takes/dme_cmu_example.bvh"))
        .expect("take listed in MANIFEST.md");
    let mut lines = text.lines().skip_while(|l| !l.starts_with("MOTION"));
    lines.next();
    let frames: usize = lines.next()?.split(':').nth(1)?.trim().parse().ok()?;
    let dt: f32 = lines.next()?.split(':').nth(1)?.trim().parse().ok()?;
    let pos: Vec<Vec3> = lines
        .take(frames)
        .map(|l| {
            let v: Vec<f32> = l
                .split_whitespace()
                .take(3)
                .map(|x| x.parse().unwrap())
                .collect();
            Vec3::new(v[0], v[1], v[2])
        })
        .collect();
    assert_eq!(pos.len(), frames);
    Some((pos, dt))
}

#[test]
fn offline_smoothing_reduces_root_jerk_and_keeps_the_path() {
    let Some((pos, dt)) = root_track() else {
        return;
    };
    // The file's units are CMU's (hip height ≈ 15 units); the ratio is
    // unit-free, so the same "height" is given to both.
    let smooth = smooth_vec3(&pos, dt, DEFAULT_CUTOFF_HZ).unwrap();
    let r = jitter_ratio(&smooth, 1, 1.0, &pos, 1, 1.0, dt).unwrap();
    eprintln!("offline jitter ratio {r}");
    // Measured 0.039 (the file's 4-decimal rounding is most of its jerk).
    assert!(r < 0.1, "offline jitter ratio {r}");
    // Zero phase and 6 Hz: the path moves by a small fraction of the hip
    // height on average (measured 0.019 units ≈ 1 mm; bound 0.05 units).
    let mean_dev = pos
        .iter()
        .zip(&smooth)
        .map(|(a, b)| a.distance(*b))
        .sum::<f32>()
        / pos.len() as f32;
    eprintln!("offline mean deviation {mean_dev}");
    assert!(mean_dev < 0.05, "mean deviation {mean_dev}");
}

#[test]
fn one_euro_reduces_root_jerk_causally() {
    let Some((pos, dt)) = root_track() else {
        return;
    };
    // Speeds are in file units per second: rescale beta so the cutoff
    // opens at the same physical speed (1 unit ≈ 1/15 of the hip height,
    // a hip ≈ 0.9 m, so 1 unit ≈ 0.06 m).
    let unit_m = 0.9 / 15.0;
    let p = OneEuroParams {
        beta: OneEuroParams::POSITION_90HZ.beta * unit_m,
        ..OneEuroParams::POSITION_90HZ
    };
    let mut f = OneEuroVec3::new(p);
    let out: Vec<Vec3> = pos
        .iter()
        .enumerate()
        .map(|(i, &x)| f.filter(x, i as f64 * dt as f64).value)
        .collect();
    let r = jitter_ratio(&out, 1, 1.0, &pos, 1, 1.0, dt).unwrap();
    eprintln!(
        "one euro jitter ratio {r}, input jerk {}",
        mean_jerk(&pos, 1, dt).unwrap()
    );
    // Measured 0.175.
    assert!(r < 0.3, "one euro jitter ratio {r}");
}

//! Jitter: mean joint jerk and the output/input jerk ratio.
//!
//! Jerk is the third time derivative of position. For frames `f` `dt_s`
//! seconds apart, the third forward difference
//! `j(f) = (x(f+3) − 3x(f+2) + 3x(f+1) − x(f)) / dt³` (m/s³) is exact for
//! cubic trajectories and zero for constant-velocity (and constant
//! acceleration) motion, so it isolates high-frequency shake. The mean jerk
//! is the mean of `|j|` over all joints and all `F − 3` frame windows.

use glam::Vec3;

use crate::error::{Error, Result};

/// Added to both normalised jerks in [`jitter_ratio`], in 1/s³ (jerk in
/// m/s³ divided by height in m): 0.01 s⁻³, about 10⁻⁵ of the normalised
/// jerk of 1 mm tracker noise at 90 Hz (≈ 2·10³ s⁻³) and of slow smooth
/// motion (≈ 10 s⁻³), so it only matters when both takes are (almost)
/// perfectly still, where it makes the ratio 1 instead of 0/0.
pub const JITTER_EPSILON_PER_S3: f32 = 0.01;

fn check(positions_ws: &[Vec3], joint_count: usize, dt_s: f32, what: &str) -> Result<usize> {
    if joint_count == 0 || positions_ws.len() % joint_count != 0 {
        return Err(Error::invalid(
            format!("jitter, {what}"),
            format!(
                "{} positions is not a whole number of frames of {joint_count} joints",
                positions_ws.len()
            ),
        ));
    }
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(Error::invalid(
            "jitter",
            format!("frame period must be > 0 s, got {dt_s}"),
        ));
    }
    let frames = positions_ws.len() / joint_count;
    if frames < 4 {
        return Err(Error::invalid(
            format!("jitter, {what}"),
            format!("jerk needs at least 4 frames, got {frames}"),
        ));
    }
    Ok(frames)
}

/// Mean joint jerk, m/s³ (see the module docs). `positions_ws` is
/// frame-major: joint `j` of frame `f` at `f·joint_count + j` (metres).
///
/// # Errors
/// When the length is not a multiple of `joint_count` (or it is 0), when
/// there are fewer than 4 frames, or `dt_s` is not > 0.
pub fn mean_jerk(positions_ws: &[Vec3], joint_count: usize, dt_s: f32) -> Result<f32> {
    let frames = check(positions_ws, joint_count, dt_s, "positions")?;
    let at = |f: usize, j: usize| positions_ws[f * joint_count + j].as_dvec3();
    let mut sum = 0.0f64;
    for f in 0..frames - 3 {
        for j in 0..joint_count {
            sum += (at(f + 3, j) - 3.0 * at(f + 2, j) + 3.0 * at(f + 1, j) - at(f, j)).length();
        }
    }
    let dt3 = (dt_s as f64).powi(3);
    Ok((sum / ((frames - 3) * joint_count) as f64 / dt3) as f32)
}

/// Jitter ratio of an output take against its input (dimensionless):
/// `(J_out/h + ε) / (J_in/h + ε)`, `J` = [`mean_jerk`], `h` = standing
/// height (m) of each, `ε` = [`JITTER_EPSILON_PER_S3`]. 1 = as shaky as the
/// input, < 1 smoother. Normalising by height makes a child avatar that
/// moves proportionally as smooth as the adult performer.
///
/// The two takes may have different joint counts; `output_height_m` and
/// `input_height_m` are the output avatar's and the performer's heights.
///
/// # Errors
/// As [`mean_jerk`] for either take, or a height not finite and > 0.
pub fn jitter_ratio(
    output_ws: &[Vec3],
    output_joints: usize,
    output_height_m: f32,
    input_ws: &[Vec3],
    input_joints: usize,
    input_height_m: f32,
    dt_s: f32,
) -> Result<f32> {
    for h in [output_height_m, input_height_m] {
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::invalid(
                "jitter ratio",
                format!("standing height must be > 0 m, got {h}"),
            ));
        }
    }
    let j_out = mean_jerk(output_ws, output_joints, dt_s)? / output_height_m;
    let j_in = mean_jerk(input_ws, input_joints, dt_s)? / input_height_m;
    Ok((j_out + JITTER_EPSILON_PER_S3) / (j_in + JITTER_EPSILON_PER_S3))
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 1.0 / 90.0;

    fn take(frames: usize, f: impl Fn(f32, usize) -> Vec3) -> Vec<Vec3> {
        (0..frames)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| f(i as f32 * DT, j))
            .collect()
    }

    #[test]
    fn constant_velocity_has_zero_jerk() {
        // x = x0 + v t: every third difference vanishes (also for constant
        // acceleration). dt = 1/64 s and dyadic coefficients make every
        // sample exact in f32, so the result is exactly 0 (at 90 Hz, f32
        // rounding of ~1e-7 m is amplified by 1/dt³ ≈ 7·10⁵).
        let dt = 1.0 / 64.0;
        let frames = |f: &dyn Fn(f32) -> Vec3| {
            (0..30)
                .flat_map(|i| [f(i as f32 * dt), f(i as f32 * dt) + Vec3::X])
                .collect::<Vec<_>>()
        };
        let xs = frames(&|t| Vec3::new(1.0, 1.0, 0.0) + Vec3::new(1.5, -0.25, 2.0) * t);
        assert_eq!(mean_jerk(&xs, 2, dt).unwrap(), 0.0);
        let acc = frames(&|t| Vec3::Y * (4.0 * t * t));
        assert_eq!(mean_jerk(&acc, 2, dt).unwrap(), 0.0);
    }

    #[test]
    fn cubic_has_its_jerk() {
        // x = c t³ has jerk 6c exactly (third difference exact on cubics).
        let xs = take(40, |t, _| Vec3::X * (2.0 * t * t * t));
        let j = mean_jerk(&xs, 2, DT).unwrap();
        assert!((j - 12.0).abs() < 0.1, "{j}");
    }

    #[test]
    fn ratio_and_epsilon() {
        // Output = input scaled by ½ with half the height: the same
        // normalised jerk, ratio 1. Held poses: ε/ε = 1. Output still, input
        // shaky: ≈ 0.
        let shaky = take(40, |t, j| {
            Vec3::X * ((t * 90.0) as i32 % 2) as f32 * 0.001 + Vec3::Y * j as f32
        });
        let half: Vec<Vec3> = shaky.iter().map(|x| *x * 0.5).collect();
        assert!((jitter_ratio(&half, 2, 0.875, &shaky, 2, 1.75, DT).unwrap() - 1.0).abs() < 1e-4);
        let held = vec![Vec3::ONE; 20];
        assert_eq!(
            jitter_ratio(&held, 1, 1.75, &held, 1, 1.75, DT).unwrap(),
            1.0
        );
        assert!(jitter_ratio(&held, 2, 1.75, &shaky, 2, 1.75, DT).unwrap() < 1e-4);
        assert!(mean_jerk(&shaky[..5], 2, DT).is_err());
        assert!(mean_jerk(&shaky[..6], 2, DT).is_err());
        assert!(mean_jerk(&shaky, 0, DT).is_err());
        assert!(jitter_ratio(&held, 1, 0.0, &held, 1, 1.75, DT).is_err());
    }
}

//! Non-causal (zero-phase) smoothing of a whole take: a Gaussian kernel.
//!
//! # Why a Gaussian
//! Offline there is no lag budget, so the filter should add *no* delay:
//! a symmetric kernel has zero phase at every frequency. Forward–backward One
//! Euro is not truly zero-phase (its cutoff adapts to the speed, which
//! differs between the two passes) and its response is hard to state;
//! Savitzky–Golay preserves peaks better but rings (negative lobes) and its
//! cutoff depends on both window and order. The Gaussian is linear,
//! non-negative (no overshoot on a step, no ringing near contacts),
//! separable and its frequency response is itself a Gaussian, so the cutoff
//! has a closed form: with kernel standard deviation `σ` seconds the gain is
//! `exp(−(2π f σ)²/2)`, ½ (−6 dB) at `f_½ = sqrt(2 ln 2)/(2π σ)` and
//! `1/√2` (−3 dB) at `f_c = sqrt(ln 2)/(2π σ) ≈ 0.1325/σ`. Functions here
//! take `cutoff_hz` = `f_c` (the −3 dB point) and set `σ = 0.1325/f_c`.
//!
//! [`DEFAULT_CUTOFF_HZ`] = 6 Hz, the usual cutoff for human joint
//! kinematics (Winter, *Biomechanics and Motor Control of Human Movement*:
//! 6 Hz keeps ~99 % of the power of walking marker trajectories); at 90 Hz
//! this is σ ≈ 22 ms ≈ 2 frames. The kernel is truncated at ±3σ (weights
//! renormalised; truncation changes the gain by < 0.3 %).
//!
//! # Edges
//! Samples beyond the ends are an *odd* (point) reflection about the end
//! sample, `x(−k) = 2x(0) − x(k)`, so constants and linear trends pass
//! unchanged up to the edges (a plain truncated kernel would pull a ramp's
//! end samples inwards by ~σ·v). For rotations the reflection is
//! `q(−k) = q(0)·q(k)⁻¹·q(0)`, the rotation as far from `q(0)` on the other
//! side.
//!
//! Quaternions are made sign-consistent first (each flipped to the
//! hemisphere of the previous one) and the weighted window is averaged with
//! the eigenvector method of [`crate::geometry::QuatAccumulator`] (Markley),
//! so q and −q inputs give the same result.

use glam::{Quat, Vec3};

use crate::error::{Error, Result};
use crate::geometry::QuatAccumulator;

/// Default −3 dB cutoff for human motion, Hz (see the module docs).
pub const DEFAULT_CUTOFF_HZ: f32 = 6.0;

/// `sqrt(ln 2) / (2π)`: the Gaussian −3 dB cutoff times σ.
const CUTOFF_TIMES_SIGMA: f32 = 0.132_505;

/// Gaussian kernel weights `w[0..=radius]` (one side; `w[0]` at the centre)
/// for sampling period `dt_s` and −3 dB cutoff `cutoff_hz`, normalised so
/// the full symmetric kernel sums to 1.
///
/// # Errors
/// When `dt_s` or `cutoff_hz` is not finite and > 0.
pub fn gaussian_kernel(dt_s: f32, cutoff_hz: f32) -> Result<Vec<f32>> {
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(Error::invalid(
            "offline smoothing",
            format!("frame period must be > 0 s, got {dt_s}"),
        ));
    }
    if !(cutoff_hz > 0.0 && cutoff_hz.is_finite()) {
        return Err(Error::invalid(
            "offline smoothing",
            format!("cutoff must be > 0 Hz, got {cutoff_hz}"),
        ));
    }
    let sigma_frames = CUTOFF_TIMES_SIGMA / cutoff_hz / dt_s;
    // A cutoff above Nyquist / a kernel narrower than a frame: identity.
    let radius = (3.0 * sigma_frames).ceil().min(10_000.0) as usize;
    let mut w: Vec<f32> = (0..=radius)
        .map(|k| (-0.5 * (k as f32 / sigma_frames.max(1e-6)).powi(2)).exp())
        .collect();
    let total = w[0] + 2.0 * w[1..].iter().sum::<f32>();
    w.iter_mut().for_each(|x| *x /= total);
    Ok(w)
}

/// Index into `0..n` by point reflection: returns `(index, reflected)`;
/// `reflected` means the sample to use is `2·x(end) − x(index)`.
fn reflect(i: isize, n: usize) -> (usize, Option<usize>) {
    let last = n as isize - 1;
    if i < 0 {
        ((-i).min(last) as usize, Some(0))
    } else if i > last {
        ((2 * last - i).max(0) as usize, Some(last as usize))
    } else {
        (i as usize, None)
    }
}

/// Zero-phase Gaussian smoothing of a sequence of points (metres or any
/// unit) sampled every `dt_s` seconds, with −3 dB cutoff `cutoff_hz` (see
/// the module docs). Constants and linear ramps pass unchanged (to rounding),
/// including at the edges. Non-finite samples are not repaired: the caller
/// fills gaps first.
///
/// # Errors
/// As [`gaussian_kernel`].
pub fn smooth_vec3(samples: &[Vec3], dt_s: f32, cutoff_hz: f32) -> Result<Vec<Vec3>> {
    let w = gaussian_kernel(dt_s, cutoff_hz)?;
    let n = samples.len();
    let r = w.len() as isize - 1;
    Ok((0..n as isize)
        .map(|i| {
            let mut acc = Vec3::ZERO;
            for k in -r..=r {
                let (j, about) = reflect(i + k, n);
                let x = match about {
                    None => samples[j],
                    Some(e) => 2.0 * samples[e] - samples[j],
                };
                acc += w[k.unsigned_abs()] * x;
            }
            acc
        })
        .collect())
}

/// Zero-phase Gaussian smoothing of a sequence of unit quaternions sampled
/// every `dt_s` seconds, −3 dB cutoff `cutoff_hz`; each output is the
/// weighted Markley average of its window (see the module docs). Output
/// signs follow the sign-consistent input (the first sample's hemisphere).
/// A constant rotation passes unchanged (to rounding); a rotation at
/// constant angular velocity is reproduced to second order in the angle
/// spanned by the kernel.
///
/// # Errors
/// As [`gaussian_kernel`], and when a sample is not finite or is zero.
pub fn smooth_quat(samples: &[Quat], dt_s: f32, cutoff_hz: f32) -> Result<Vec<Quat>> {
    let w = gaussian_kernel(dt_s, cutoff_hz)?;
    let mut q: Vec<Quat> = Vec::with_capacity(samples.len());
    for (i, &s) in samples.iter().enumerate() {
        if !(s.is_finite() && s.length_squared() > 1e-12) {
            return Err(Error::invalid(
                format!("offline smoothing, rotation {i}"),
                "not a finite non-zero quaternion",
            ));
        }
        let s = s.normalize();
        q.push(match q.last() {
            Some(p) if p.dot(s) < 0.0 => -s,
            _ => s,
        });
    }
    let n = q.len();
    let r = w.len() as isize - 1;
    Ok((0..n as isize)
        .map(|i| {
            let mut acc = QuatAccumulator::new();
            for k in -r..=r {
                let (j, about) = reflect(i + k, n);
                let x = match about {
                    None => q[j],
                    Some(e) => (q[e] * q[j].conjugate() * q[e]).normalize(),
                };
                acc.add(x, w[k.unsigned_abs()]);
            }
            let centre = q[i as usize];
            let a = acc.average().unwrap_or(centre);
            if a.dot(centre) < 0.0 {
                -a
            } else {
                a
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;

    const DT: f32 = 1.0 / 90.0;

    #[test]
    fn kernel_cutoff_closed_form() {
        // The discrete gain at f_c, Σ w_k cos(2π f_c k dt), must be ≈ 1/√2
        // (the Gaussian's −3 dB point by construction; sampling and
        // truncation change it by < 1 %).
        let w = gaussian_kernel(DT, DEFAULT_CUTOFF_HZ).unwrap();
        let gain = |f: f32| {
            w[0] + 2.0
                * (1..w.len())
                    .map(|k| w[k] * (std::f32::consts::TAU * f * k as f32 * DT).cos())
                    .sum::<f32>()
        };
        assert!(
            (gain(DEFAULT_CUTOFF_HZ) - std::f32::consts::FRAC_1_SQRT_2).abs() < 0.01,
            "{}",
            gain(DEFAULT_CUTOFF_HZ)
        );
        assert!((gain(0.0) - 1.0).abs() < 1e-6);
        assert!(gaussian_kernel(0.0, 6.0).is_err() && gaussian_kernel(DT, f32::NAN).is_err());
    }

    #[test]
    fn constant_and_ramp_pass_including_edges() {
        // Odd reflection keeps affine signals: x(−k) = 2x(0) − x(k) is the
        // ramp's own continuation, and a symmetric kernel of sum 1 maps an
        // affine signal to itself.
        let xs: Vec<Vec3> = (0..50)
            .map(|i| Vec3::new(0.3, -0.2, 1.0) + Vec3::new(2.0, 0.5, -1.0) * (i as f32 * DT))
            .collect();
        let ys = smooth_vec3(&xs, DT, DEFAULT_CUTOFF_HZ).unwrap();
        for (x, y) in xs.iter().zip(&ys) {
            assert!(x.distance(*y) < 1e-5, "{x} {y}");
        }
        assert!(smooth_vec3(&[], DT, 6.0).unwrap().is_empty());
        assert!(smooth_vec3(&[Vec3::ONE], DT, 6.0).unwrap()[0].abs_diff_eq(Vec3::ONE, 1e-6));
    }

    #[test]
    fn zero_phase_and_noise_reduction() {
        // A 1 Hz sine (gain exp(−(2π·σ)²/2) ≈ 0.99 at σ = 22 ms) is not
        // delayed: its peak stays on the same frame.
        let xs: Vec<Vec3> = (0..180)
            .map(|i| Vec3::X * (std::f32::consts::TAU * i as f32 * DT).sin())
            .collect();
        let ys = smooth_vec3(&xs, DT, DEFAULT_CUTOFF_HZ).unwrap();
        let argmax = |v: &[Vec3]| (40..70).max_by(|&a, &b| v[a].x.total_cmp(&v[b].x)).unwrap();
        assert_eq!(argmax(&xs), argmax(&ys));
        // White noise: the std is reduced by sqrt(Σ w_k²) ≈ 1/sqrt(2√π σ)
        // with σ ≈ 1.99 frames → ≈ 0.375 (measured 0.382). Stated bound: ≤ 0.4.
        let mut r = Rng(5);
        let noise: Vec<Vec3> = (0..3000).map(|_| r.vec3(0.002)).collect();
        let sm = smooth_vec3(&noise, DT, DEFAULT_CUTOFF_HZ).unwrap();
        let sd = |v: &[Vec3]| {
            (v.iter().map(|x| x.length_squared()).sum::<f32>() / v.len() as f32).sqrt()
        };
        let ratio = sd(&sm[10..2990]) / sd(&noise[10..2990]);
        assert!(ratio < 0.4 && ratio > 0.3, "ratio {ratio}");
    }

    #[test]
    fn quat_constant_velocity_and_signs() {
        // Rotation at 2 rad/s about Y, every other sample negated: the
        // output must match the clean sequence (to second order: the kernel
        // spans ±0.15 rad) and never flip sign between frames.
        let clean: Vec<Quat> = (0..60)
            .map(|i| Quat::from_rotation_y(2.0 * i as f32 * DT))
            .collect();
        let flipped: Vec<Quat> = clean
            .iter()
            .enumerate()
            .map(|(i, &q)| if i % 2 == 1 { -q } else { q })
            .collect();
        let ys = smooth_quat(&flipped, DT, DEFAULT_CUTOFF_HZ).unwrap();
        for (i, (c, y)) in clean.iter().zip(&ys).enumerate() {
            assert!(c.dot(*y).abs() > 1.0 - 1e-5, "frame {i}");
            if i > 0 {
                assert!(ys[i - 1].dot(*y) > 0.0);
            }
        }
        let still = vec![Quat::from_rotation_x(0.4); 20];
        assert!(smooth_quat(&still, DT, 6.0)
            .unwrap()
            .iter()
            .all(|q| q.dot(still[0]) > 1.0 - 1e-6));
        assert!(smooth_quat(&[Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)], DT, 6.0).is_err());
    }
}

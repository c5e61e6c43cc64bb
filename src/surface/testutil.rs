//! Test helpers shared by the primitive tests: a tiny deterministic PRNG
//! (SplitMix64, so no dev-dependency) and approximate assertions.

use glam::{Affine3A, Quat, Vec3};

/// SplitMix64: deterministic, seedable, good enough for test sampling.
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// Uniform in the cube [lo, hi)³.
    pub(crate) fn vec3(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }

    /// Uniform on the unit sphere (rejection sampling in the unit ball).
    pub(crate) fn unit_vec3(&mut self) -> Vec3 {
        loop {
            let v = self.vec3(-1.0, 1.0);
            let l2 = v.length_squared();
            if l2 > 1e-4 && l2 <= 1.0 {
                return v / l2.sqrt();
            }
        }
    }

    /// A random rotation and a translation within ±2 m.
    pub(crate) fn rigid(&mut self) -> Affine3A {
        let axis = self.unit_vec3();
        let angle = self.range(-std::f32::consts::PI, std::f32::consts::PI);
        Affine3A::from_rotation_translation(
            Quat::from_axis_angle(axis, angle),
            self.vec3(-2.0, 2.0),
        )
    }
}

/// Asserts `|a − b| ≤ tol` componentwise-in-length.
#[track_caller]
pub(crate) fn assert_close(a: Vec3, b: Vec3, tol: f32) {
    assert!(
        (a - b).length() <= tol,
        "{a} vs {b}: distance {} > {tol}",
        (a - b).length()
    );
}

/// Asserts `|a − b| ≤ tol`.
#[track_caller]
pub(crate) fn assert_near(a: f32, b: f32, tol: f32) {
    assert!(
        (a - b).abs() <= tol,
        "{a} vs {b}: difference {} > {tol}",
        (a - b).abs()
    );
}

/// Difference of two angles wrapped to (−π, π].
pub(crate) fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    if d > std::f32::consts::PI {
        d - std::f32::consts::TAU
    } else {
        d
    }
}

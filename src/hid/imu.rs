//! IMU orientation: a complementary filter fusing a gyroscope (integrated
//! exactly for a constant rate over each step) with the accelerometer's
//! gravity direction (pulling the tilt toward it with a time constant).
//!
//! State: `world_from_device` (unit quaternion), world right-handed, +Y up.
//! Per step of `dt` seconds with body rate `ω` (device frame, rad/s) and
//! acceleration `a` (device frame, g):
//! 1. gyro: `q ← q · exp(ω·dt/2)` (`Quat::from_scaled_axis(ω·dt)`), exact
//!    for a rate constant over the step;
//! 2. tilt: when `|a|` is within [`ComplementaryFilter::accel_gate_g`] of
//!    1 g (the device is not accelerating much), `u = q·â` is where the
//!    filter thinks "up" is; `C` = shortest arc from `u` to +Y;
//!    `q ← slerp(I, C, α)·q` with `α = dt / (τ + dt)`. Each step removes the
//!    fraction α of the tilt error, so a constant error about a fixed axis
//!    decays as `(1 − α)ⁿ ≈ e^(−t/τ)` (tested).
//!
//! Yaw (heading about +Y) is not observable from gravity and drifts with the
//! gyro bias; a tracker's heading is re-aligned by the mounting calibration
//! ([`super::assign`]).

use glam::{Quat, Vec3};

/// Gyro + accelerometer complementary filter (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComplementaryFilter {
    /// The current estimate, `world_from_device`.
    pub world_from_device: Quat,
    /// Tilt correction time constant τ, seconds (> 0; larger trusts the gyro more).
    pub time_constant_s: f32,
    /// Accelerometer readings are used only when `| |a| − 1 |` is below this, g.
    pub accel_gate_g: f32,
}

impl Default for ComplementaryFilter {
    fn default() -> Self {
        Self {
            world_from_device: Quat::IDENTITY,
            time_constant_s: 0.5,
            accel_gate_g: 0.2,
        }
    }
}

impl ComplementaryFilter {
    /// A filter starting at `world_from_device` with time constant `tau_s`.
    pub fn new(world_from_device: Quat, tau_s: f32) -> Self {
        Self {
            world_from_device,
            time_constant_s: tau_s,
            ..Self::default()
        }
    }

    /// One step of `dt_s` seconds (ignored unless finite and in (0, 1] s:
    /// a gap longer than a second is a pause, not motion) with body rate
    /// `gyro_rad_s` and acceleration `accel_g`; non-finite inputs are
    /// skipped. Returns the new `world_from_device`.
    pub fn update(&mut self, gyro_rad_s: Vec3, accel_g: Vec3, dt_s: f32) -> Quat {
        if !(dt_s > 0.0 && dt_s <= 1.0) {
            return self.world_from_device;
        }
        let mut q = self.world_from_device;
        if gyro_rad_s.is_finite() {
            q = (q * Quat::from_scaled_axis(gyro_rad_s * dt_s)).normalize();
        }
        let n = accel_g.length();
        if accel_g.is_finite() && n > 1e-6 && (n - 1.0).abs() <= self.accel_gate_g {
            let up_ws = q * (accel_g / n);
            let c = Quat::from_rotation_arc(up_ws, Vec3::Y);
            let alpha = dt_s / (self.time_constant_s.max(1e-6) + dt_s);
            q = (Quat::IDENTITY.slerp(c, alpha) * q).normalize();
        }
        self.world_from_device = q;
        q
    }

    /// The angle between the device's "up" (as the filter holds it for an
    /// accelerometer reading `accel_g`) and world +Y, radians: the tilt error
    /// for a device at rest.
    pub fn tilt_error(&self, accel_g: Vec3) -> f32 {
        (self.world_from_device * accel_g.normalize_or_zero()).angle_between(Vec3::Y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    #[test]
    fn constant_rate_integrates_to_rate_times_time() {
        // 90 °/s about Y for 250 steps of 4 ms = 1 s → 90° about Y. Gravity
        // on device +Y stays on world +Y during a yaw, so tilt correction
        // does nothing.
        let mut f = ComplementaryFilter::default();
        for _ in 0..250 {
            f.update(Vec3::new(0.0, FRAC_PI_2, 0.0), Vec3::Y, 0.004);
        }
        let expect = Quat::from_rotation_y(FRAC_PI_2);
        assert!(
            f.world_from_device.dot(expect).abs() > 1.0 - 1e-6,
            "{:?}",
            f.world_from_device
        );
    }

    #[test]
    fn tilt_error_decays_geometrically() {
        // Filter thinks the device is pitched 30° while the accelerometer
        // says level: each step keeps (1 − α) of the error,
        // α = 0.004 / (0.5 + 0.004).
        let mut f =
            ComplementaryFilter::new(Quat::from_rotation_x(std::f32::consts::FRAC_PI_6), 0.5);
        let alpha = 0.004f32 / 0.504;
        let e0 = f.tilt_error(Vec3::Y);
        for n in 1..=500 {
            f.update(Vec3::ZERO, Vec3::Y, 0.004);
            if n % 100 == 0 {
                let expect = e0 * (1.0 - alpha).powi(n);
                assert!((f.tilt_error(Vec3::Y) - expect).abs() < 1e-4, "step {n}");
            }
        }
        // After 2 s ≈ 4τ: (1 − α)^500 = e^(500·ln(1 − α)) ≈ e^−3.98 ≈ 1.86 %
        // of 30° (the discrete step is a little slower than e^(−t/τ)).
        assert!(f.tilt_error(Vec3::Y) < 0.0190 * std::f32::consts::FRAC_PI_6);
        assert!(f.tilt_error(Vec3::Y) > 0.0180 * std::f32::consts::FRAC_PI_6);
    }

    #[test]
    fn bad_inputs_leave_the_estimate_alone() {
        let mut f = ComplementaryFilter::new(Quat::from_rotation_z(0.3), 0.5);
        let q = f.world_from_device;
        f.update(Vec3::NAN, Vec3::new(f32::NAN, 1.0, 0.0), 0.004);
        assert_eq!(f.world_from_device, q);
        f.update(Vec3::X, Vec3::Y, f32::NAN);
        f.update(Vec3::X, Vec3::Y, -1.0);
        f.update(Vec3::X, Vec3::Y, 5.0);
        assert_eq!(f.world_from_device, q);
        // 3 g of acceleration: outside the gate, only the gyro (zero) acts.
        f.update(Vec3::ZERO, Vec3::new(0.0, 3.0, 0.0), 0.004);
        assert!(f.world_from_device.dot(q).abs() > 1.0 - 1e-7);
    }
}

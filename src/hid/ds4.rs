//! Sony DualShock 4 input reports: sticks, buttons and the motion sensors
//! (3-axis gyroscope, 3-axis accelerometer), and the IMU calibration
//! feature report.
//!
//! Sources (community documentation of the reports, cited per field below):
//! - PS4 Developer wiki, "DS4-USB" (<https://www.psdevwiki.com/ps4/DS4-USB>):
//!   vendor 0x054C, product 0x05C4, input report 0x01 of 64 bytes about every
//!   4 ms;
//! - Linux `drivers/hid/hid-playstation.c` (`struct
//!   dualshock4_input_report_common`, `dualshock4_get_calibration_data`,
//!   `dualshock4_parse_report`), the maintained driver built from that
//!   documentation: the field layout, the 5.33 µs timestamp unit and the
//!   calibration formulas.
//!
//! # Layout (offsets in WebHID's `data`, which excludes the report id)
//! USB report 0x01 (63 data bytes): `0` left stick X, `1` left Y, `2` right
//! X, `3` right Y (0–255, 128 centre, Y down); `4` bits 0–3 D-pad hat (0 =
//! up, clockwise, 8 = released), bit 4 square, 5 cross, 6 circle, 7
//! triangle; `5` L1 R1 L2 R2 share options L3 R3 (bits 0–7); `6` bit 0 PS,
//! bit 1 touchpad click, bits 2–7 a report counter; `7` L2, `8` R2 analog;
//! `9–10` sensor timestamp (u16 LE, units of 16/3 µs = 5.33 µs); `11`
//! temperature; `12–17` gyro X, Y, Z (i16 LE; pitch, yaw, roll); `18–23`
//! accelerometer X, Y, Z (i16 LE); `29` status (bits 0–3 battery level,
//! bit 4 cable). Bluetooth report 0x11 has the same fields 2 bytes later.
//!
//! # Units
//! Calibrated (feature report 0x02 over USB, [`Ds4Calibration::from_feature_report`]):
//! gyro `(raw − bias) · (speed₊ + speed₋) / (plus − minus)` degrees per second
//! per axis; accelerometer `(raw − (plus − range/2)) · 2 / range` g with
//! `range = plus − minus` (the ±1 g readings of the factory calibration).
//! Without a calibration report the [`Ds4Calibration::NOMINAL`] values are
//! used: 16 counts per °/s (the BMI055 gyro at ±2000 °/s; typical factory
//! values are within 4 %) and 8192 counts per g.
//!
//! # Device frame
//! As the driver reports the axes: gyro X is pitch, Y yaw, Z roll; with the
//! controller flat, face up, +Y is up (out of the touchpad), +X to the right
//! and +Z toward the player; the accelerometer reads +1 g on +Y at rest.
//! Not verified on hardware here (no controller in the test rig); a wrong
//! axis sign would show as a mirrored rotation and is what the tracker
//! mounting calibration ([`super::assign`]) cannot fix, so check it first
//! on a real device.

use glam::Vec3;

use crate::error::{Error, Result};

/// Sony's USB vendor id.
pub const SONY_VENDOR_ID: u16 = 0x054c;
/// DualShock 4 product ids: first model (CUH-ZCT1), second model (CUH-ZCT2),
/// USB wireless adaptor.
pub const DS4_PRODUCT_IDS: [u16; 3] = [0x05c4, 0x09cc, 0x0ba0];
/// USB input report id.
pub const REPORT_USB: u8 = 0x01;
/// Bluetooth full input report id.
pub const REPORT_BT: u8 = 0x11;
/// USB calibration feature report id.
pub const FEATURE_CALIBRATION_USB: u8 = 0x02;
/// Microseconds per timestamp count (16/3 µs).
pub const TIMESTAMP_US_PER_COUNT: f64 = 16.0 / 3.0;

/// The motion sensors' per-axis calibration (raw counts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ds4Calibration {
    /// Gyro bias (X, Y, Z), counts.
    pub gyro_bias: [i16; 3],
    /// Gyro reading at +`speed_plus` °/s per axis, counts.
    pub gyro_plus: [i16; 3],
    /// Gyro reading at −`speed_minus` °/s per axis, counts.
    pub gyro_minus: [i16; 3],
    /// The calibration rotation speeds, °/s (both positive).
    pub gyro_speed: [i16; 2],
    /// Accelerometer reading at +1 g per axis, counts.
    pub accel_plus: [i16; 3],
    /// Accelerometer reading at −1 g per axis, counts.
    pub accel_minus: [i16; 3],
}

impl Ds4Calibration {
    /// Nominal values (see the module docs): 16 counts per °/s, 8192 per g.
    pub const NOMINAL: Ds4Calibration = Ds4Calibration {
        gyro_bias: [0; 3],
        gyro_plus: [8640; 3],
        gyro_minus: [-8640; 3],
        gyro_speed: [540, 540],
        accel_plus: [8192; 3],
        accel_minus: [-8192; 3],
    };

    /// Parses USB feature report 0x02 (`data` without the id byte, at least
    /// 36 bytes): bias X Y Z, then plus/minus pairs per axis (USB order:
    /// pitch₊ pitch₋ yaw₊ yaw₋ roll₊ roll₋), speed₊, speed₋, accel X₊ X₋ Y₊ Y₋ Z₊ Z₋,
    /// all i16 LE (`dualshock4_get_calibration_data`; the Bluetooth report 0x05
    /// orders the gyro as all plus then all minus).
    ///
    /// Errors when too short, or when a range is empty or inverted (the
    /// driver's check: a plus reading not above its minus), naming the axis.
    pub fn from_feature_report(data: &[u8]) -> Result<Self> {
        const CTX: &str = "DualShock 4 calibration report 0x02";
        if data.len() < 34 {
            return Err(Error::parse(
                CTX,
                format!("{} bytes, expected at least 34", data.len()),
            ));
        }
        let r = |i: usize| i16::from_le_bytes([data[i], data[i + 1]]);
        let c = Ds4Calibration {
            gyro_bias: [r(0), r(2), r(4)],
            gyro_plus: [r(6), r(10), r(14)],
            gyro_minus: [r(8), r(12), r(16)],
            gyro_speed: [r(18), r(20)],
            accel_plus: [r(22), r(26), r(30)],
            accel_minus: [r(24), r(28), r(32)],
        };
        for (k, axis) in ["X (pitch)", "Y (yaw)", "Z (roll)"].iter().enumerate() {
            if c.gyro_plus[k] <= c.gyro_minus[k] {
                return Err(Error::invalid(
                    CTX,
                    format!(
                        "gyro {axis}: plus {} is not above minus {}",
                        c.gyro_plus[k], c.gyro_minus[k]
                    ),
                ));
            }
            if c.accel_plus[k] <= c.accel_minus[k] {
                return Err(Error::invalid(
                    CTX,
                    format!(
                        "accelerometer {axis}: plus {} is not above minus {}",
                        c.accel_plus[k], c.accel_minus[k]
                    ),
                ));
            }
        }
        if c.gyro_speed[0] <= 0 || c.gyro_speed[1] <= 0 {
            return Err(Error::invalid(
                CTX,
                format!(
                    "gyro calibration speeds {:?} are not positive",
                    c.gyro_speed
                ),
            ));
        }
        Ok(c)
    }

    /// Gyro counts → degrees per second.
    pub fn gyro_deg_s(&self, raw: [i16; 3]) -> Vec3 {
        let speed_2x = (self.gyro_speed[0] as f32) + (self.gyro_speed[1] as f32);
        Vec3::from_array(std::array::from_fn(|k| {
            let denom = self.gyro_plus[k] as f32 - self.gyro_minus[k] as f32;
            (raw[k] as f32 - self.gyro_bias[k] as f32) * speed_2x / denom
        }))
    }

    /// Accelerometer counts → g.
    pub fn accel_g(&self, raw: [i16; 3]) -> Vec3 {
        Vec3::from_array(std::array::from_fn(|k| {
            let range = self.accel_plus[k] as f32 - self.accel_minus[k] as f32;
            let bias = self.accel_plus[k] as f32 - range / 2.0;
            (raw[k] as f32 - bias) * 2.0 / range
        }))
    }
}

/// Button bits of [`Ds4State::buttons`].
pub mod buttons {
    /// □
    pub const SQUARE: u32 = 1 << 0;
    /// ×
    pub const CROSS: u32 = 1 << 1;
    /// ○
    pub const CIRCLE: u32 = 1 << 2;
    /// △
    pub const TRIANGLE: u32 = 1 << 3;
    /// L1
    pub const L1: u32 = 1 << 4;
    /// R1
    pub const R1: u32 = 1 << 5;
    /// L2 (digital)
    pub const L2: u32 = 1 << 6;
    /// R2 (digital)
    pub const R2: u32 = 1 << 7;
    /// Share
    pub const SHARE: u32 = 1 << 8;
    /// Options
    pub const OPTIONS: u32 = 1 << 9;
    /// L3 (left stick click)
    pub const L3: u32 = 1 << 10;
    /// R3 (right stick click)
    pub const R3: u32 = 1 << 11;
    /// PS
    pub const PS: u32 = 1 << 12;
    /// Touchpad click
    pub const TOUCHPAD: u32 = 1 << 13;
}

/// One decoded input report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ds4State {
    /// Left stick X, Y (0–255, 128 centre, +Y down).
    pub left_stick: [u8; 2],
    /// Right stick X, Y.
    pub right_stick: [u8; 2],
    /// L2, R2 analog (0–255).
    pub triggers: [u8; 2],
    /// D-pad direction 0–7 (0 up, clockwise), `None` when released.
    pub dpad: Option<u8>,
    /// Pressed buttons ([`buttons`] bits).
    pub buttons: u32,
    /// The 6-bit report counter.
    pub counter: u8,
    /// Raw sensor timestamp (5.33 µs counts, wraps at 2¹⁶).
    pub timestamp: u16,
    /// Raw gyro X, Y, Z counts.
    pub gyro_raw: [i16; 3],
    /// Raw accelerometer X, Y, Z counts.
    pub accel_raw: [i16; 3],
    /// Calibrated angular velocity in the device frame, radians per second.
    pub gyro_rad_s: Vec3,
    /// Calibrated acceleration in the device frame, g (≈ +1 g up at rest).
    pub accel_g: Vec3,
    /// Battery level 0–10 (11 = full while charging), from the status byte.
    pub battery: u8,
    /// Whether the USB cable is connected.
    pub cable: bool,
}

/// Decodes a report (`report_id` and `data` as WebHID's `inputreport`
/// event gives them: `data` excludes the id) with `calibration`.
///
/// Errors (kind `Unsupported`) for other report ids (e.g. Bluetooth's
/// reduced 0x01 before the full mode is enabled has no motion data when
/// shorter than 32 bytes: that is a `Parse` error), naming the id and size.
pub fn decode_report(report_id: u8, data: &[u8], calibration: &Ds4Calibration) -> Result<Ds4State> {
    let base = match report_id {
        REPORT_USB => 0,
        REPORT_BT => 2,
        other => {
            return Err(Error::unsupported(
                format!("DualShock 4 input report 0x{other:02x}"),
                "only reports 0x01 (USB) and 0x11 (Bluetooth) carry the motion sensors",
            ))
        }
    };
    let need = base + 31;
    if data.len() < need {
        return Err(Error::parse(
            format!("DualShock 4 input report 0x{report_id:02x}"),
            format!("{} data bytes, expected at least {need}", data.len()),
        ));
    }
    let d = &data[base..];
    let i16le = |i: usize| i16::from_le_bytes([d[i], d[i + 1]]);
    let hat = d[4] & 0x0f;
    let face = ((d[4] >> 4) & 0x0f) as u32;
    let shoulders = d[5] as u32;
    let sys = (d[6] & 0x03) as u32;
    let gyro_raw = [i16le(12), i16le(14), i16le(16)];
    let accel_raw = [i16le(18), i16le(20), i16le(22)];
    Ok(Ds4State {
        left_stick: [d[0], d[1]],
        right_stick: [d[2], d[3]],
        triggers: [d[7], d[8]],
        dpad: (hat < 8).then_some(hat),
        buttons: face | (shoulders << 4) | (sys << 12),
        counter: d[6] >> 2,
        timestamp: u16::from_le_bytes([d[9], d[10]]),
        gyro_raw,
        accel_raw,
        gyro_rad_s: calibration.gyro_deg_s(gyro_raw) * (std::f32::consts::PI / 180.0),
        accel_g: calibration.accel_g(accel_raw),
        battery: d[29] & 0x0f,
        cable: d[29] & 0x10 != 0,
    })
}

/// Seconds between two sensor timestamps (wrapping u16, 5.33 µs counts).
pub fn timestamp_delta_s(previous: u16, current: u16) -> f64 {
    current.wrapping_sub(previous) as f64 * TIMESTAMP_US_PER_COUNT * 1e-6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamp_wraps_and_750_counts_are_4_ms() {
        // 750 · 16/3 µs = 4000 µs: the 250 Hz report period of the wiki.
        assert!((timestamp_delta_s(100, 850) - 0.004).abs() < 1e-12);
        assert!((timestamp_delta_s(65_500, 714) - 0.004).abs() < 1e-12);
    }

    #[test]
    fn nominal_calibration_closed_forms() {
        let c = Ds4Calibration::NOMINAL;
        // 16 counts per °/s: 1440 counts = 90 °/s; 8192 counts = 1 g.
        let g = c.gyro_deg_s([1440, -1440, 0]);
        assert!((g - Vec3::new(90.0, -90.0, 0.0)).length() < 1e-4);
        let a = c.accel_g([0, 8192, -4096]);
        assert!((a - Vec3::new(0.0, 1.0, -0.5)).length() < 1e-6);
    }

    #[test]
    fn calibration_with_bias_and_asymmetric_ranges() {
        // Bias 10, plus 8650 at +540 °/s, minus −8630 at −540 °/s:
        // (raw − 10) · 1080 / 17280 °/s, so raw 1450 → 90 °/s.
        let mut data = [0u8; 36];
        let put = |d: &mut [u8], i: usize, v: i16| d[i..i + 2].copy_from_slice(&v.to_le_bytes());
        for k in 0..3 {
            put(&mut data, 2 * k, 10);
            put(&mut data, 6 + 4 * k, 8650);
            put(&mut data, 8 + 4 * k, -8630);
            // Accel: +1 g reads 8300, −1 g reads −8100: bias 100, 8200 counts per g.
            put(&mut data, 22 + 4 * k, 8300);
            put(&mut data, 24 + 4 * k, -8100);
        }
        put(&mut data, 18, 540);
        put(&mut data, 20, 540);
        let c = Ds4Calibration::from_feature_report(&data).unwrap();
        assert!((c.gyro_deg_s([1450, 10, -1430]) - Vec3::new(90.0, 0.0, -90.0)).length() < 1e-4);
        assert!((c.accel_g([8300, 100, -8100]) - Vec3::new(1.0, 0.0, -1.0)).length() < 1e-6);
        // An inverted yaw range is refused, naming the axis.
        put(&mut data, 10, -9000);
        let e = Ds4Calibration::from_feature_report(&data).unwrap_err();
        assert!(e.to_string().contains("Y (yaw)"), "{e}");
        assert!(Ds4Calibration::from_feature_report(&data[..20]).is_err());
    }

    #[test]
    fn other_reports_and_short_reports_are_errors() {
        let c = Ds4Calibration::NOMINAL;
        assert_eq!(
            decode_report(0x05, &[0; 63], &c).unwrap_err().kind,
            crate::ErrorKind::Unsupported
        );
        let e = decode_report(REPORT_BT, &[0; 32], &c).unwrap_err();
        assert!(e.to_string().contains("expected at least 33"), "{e}");
        for n in 0..64 {
            let _ = decode_report(REPORT_USB, &vec![0xff; n], &c);
        }
    }
}

//! WebHID trackers: a DualShock 4 report fixture decoded against the
//! documented layout (PS4 Developer wiki "DS4-USB", Linux hid-playstation),
//! and a constant-rate rotation integrating to the known angle.
//!
//! `tests/fixtures/hid/ds4_usb.bin` holds raw USB reports as hidraw gives
//! them (64 bytes, report id 0x01 first); `ds4_usb_calibration.bin` is a
//! feature report 0x02 (37 bytes, id first). They are *synthetic*: written
//! by [`usb_report`] below, byte by byte from the documented offsets, not
//! captured from a controller (none was available). Rewrite them with
//! `cargo test --test hid -- --ignored write_fixtures`.

use std::path::PathBuf;

use glam::{Quat, Vec3};
use selftouch::hid::ds4::{self, buttons, Ds4Calibration};
use selftouch::hid::{ds4_filters, filters_json, Ds4Tracker};

fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/hid")
        .join(name)
}

/// What one report carries, in the wiki's terms.
#[derive(Clone, Copy)]
struct Fields {
    sticks: [u8; 4],
    hat: u8,
    face: u8,      // high nibble of byte 5 (with id): square, cross, circle, triangle
    shoulders: u8, // byte 6: L1 R1 L2 R2 share options L3 R3
    sys: u8,       // byte 7 bits 0-1: PS, touchpad; bits 2-7 counter
    counter: u8,
    triggers: [u8; 2],
    timestamp: u16,
    gyro: [i16; 3],
    accel: [i16; 3],
    status: u8, // byte 30
}

/// A 64-byte USB report 0x01 from the documented offsets (with the id at 0).
fn usb_report(f: &Fields) -> [u8; 64] {
    let mut r = [0u8; 64];
    r[0] = 0x01;
    r[1..5].copy_from_slice(&f.sticks);
    r[5] = (f.face << 4) | (f.hat & 0x0f);
    r[6] = f.shoulders;
    r[7] = (f.counter << 2) | (f.sys & 0x03);
    r[8] = f.triggers[0];
    r[9] = f.triggers[1];
    r[10..12].copy_from_slice(&f.timestamp.to_le_bytes());
    r[12] = 0x1a; // temperature
    for k in 0..3 {
        r[13 + 2 * k..15 + 2 * k].copy_from_slice(&f.gyro[k].to_le_bytes());
        r[19 + 2 * k..21 + 2 * k].copy_from_slice(&f.accel[k].to_le_bytes());
    }
    r[30] = f.status;
    r
}

const REST: Fields = Fields {
    sticks: [128; 4],
    hat: 8,
    face: 0,
    shoulders: 0,
    sys: 0,
    counter: 0,
    triggers: [0, 0],
    timestamp: 1000,
    gyro: [0; 3],
    accel: [0, 8192, 0],
    status: 0x1b, // cable (bit 4), battery level 11
};

/// The recorded sequence: a report at rest, one with buttons pressed, then
/// 250 reports 4 ms apart (750 counts of 16/3 µs) turning at 90 °/s about
/// the yaw axis (1440 counts at the nominal 16 counts per °/s) with the
/// timestamp wrapping past 65535 on the way.
fn fixture_reports() -> Vec<[u8; 64]> {
    let mut out = vec![usb_report(&REST)];
    out.push(usb_report(&Fields {
        sticks: [0, 255, 128, 128],
        hat: 2,                 // right
        face: 0b0010,           // cross
        shoulders: 0b0100_0001, // L1, L3
        sys: 0b01,              // PS
        counter: 1,
        triggers: [200, 0],
        timestamp: 1750,
        ..REST
    }));
    let mut t = 1750u16;
    for k in 0..250u8 {
        t = t.wrapping_add(750);
        out.push(usb_report(&Fields {
            gyro: [0, 1440, 0],
            counter: (k + 2) & 0x3f,
            timestamp: t,
            ..REST
        }));
    }
    out
}

/// Feature report 0x02: bias (2, −3, 1), ±8700 / ∓8600 at ±540 °/s, accel
/// ±1 g at ±8200 (USB field order of hid-playstation).
fn calibration_report() -> Vec<u8> {
    let mut v = vec![0x02u8];
    let mut put = |x: i16| v.extend_from_slice(&x.to_le_bytes());
    for b in [2, -3, 1] {
        put(b);
    }
    for _ in 0..3 {
        put(8700);
        put(-8600);
    }
    put(540);
    put(540);
    for _ in 0..3 {
        put(8200);
        put(-8200);
    }
    v.extend_from_slice(&[0, 0]);
    v
}

#[test]
#[ignore = "rewrites the fixtures; run by hand"]
fn write_fixtures() {
    std::fs::create_dir_all(fixture_path("")).unwrap();
    std::fs::write(fixture_path("ds4_usb.bin"), fixture_reports().concat()).unwrap();
    std::fs::write(
        fixture_path("ds4_usb_calibration.bin"),
        calibration_report(),
    )
    .unwrap();
}

fn read_reports() -> Vec<Vec<u8>> {
    let bytes = std::fs::read(fixture_path("ds4_usb.bin")).expect("tests/fixtures/hid/ds4_usb.bin");
    assert_eq!(bytes.len() % 64, 0);
    bytes.chunks(64).map(|c| c.to_vec()).collect()
}

#[test]
fn fixture_is_the_documented_layout() {
    assert_eq!(
        std::fs::read(fixture_path("ds4_usb.bin")).unwrap(),
        fixture_reports().concat()
    );
    assert_eq!(
        std::fs::read(fixture_path("ds4_usb_calibration.bin")).unwrap(),
        calibration_report()
    );
}

#[test]
fn reports_decode_to_the_documented_values() {
    let reports = read_reports();
    let c = Ds4Calibration::NOMINAL;
    // WebHID hands the page the id and the data without it.
    let rest = ds4::decode_report(reports[0][0], &reports[0][1..], &c).unwrap();
    assert_eq!(rest.left_stick, [128, 128]);
    assert_eq!(rest.dpad, None);
    assert_eq!(rest.buttons, 0);
    assert_eq!(rest.timestamp, 1000);
    assert!(rest.cable && rest.battery == 11);
    assert_eq!(rest.accel_raw, [0, 8192, 0]);
    // 8192 counts = 1 g up (+Y) at rest; no rotation.
    assert!(rest.accel_g.abs_diff_eq(Vec3::Y, 1e-6));
    assert_eq!(rest.gyro_rad_s, Vec3::ZERO);

    let pressed = ds4::decode_report(0x01, &reports[1][1..], &c).unwrap();
    assert_eq!(pressed.left_stick, [0, 255]);
    assert_eq!(pressed.dpad, Some(2));
    assert_eq!(
        pressed.buttons,
        buttons::CROSS | buttons::L1 | buttons::L3 | buttons::PS
    );
    assert_eq!(pressed.triggers, [200, 0]);
    assert_eq!(pressed.counter, 1);

    let turning = ds4::decode_report(0x01, &reports[2][1..], &c).unwrap();
    // 1440 counts / 16 counts per °/s = 90 °/s = π/2 rad/s about Y.
    assert!((turning.gyro_rad_s.y - std::f32::consts::FRAC_PI_2).abs() < 1e-5);
    assert!((ds4::timestamp_delta_s(pressed.timestamp, turning.timestamp) - 0.004).abs() < 1e-12);

    // The same fields 2 bytes later are the Bluetooth report 0x11.
    let mut bt = vec![0xc0, 0x00];
    bt.extend_from_slice(&reports[1][1..]);
    assert_eq!(ds4::decode_report(0x11, &bt, &c).unwrap(), pressed);
}

#[test]
fn calibration_report_rescales_the_gyro() {
    let cal = std::fs::read(fixture_path("ds4_usb_calibration.bin")).unwrap();
    assert_eq!(cal[0], ds4::FEATURE_CALIBRATION_USB);
    let c = Ds4Calibration::from_feature_report(&cal[1..]).unwrap();
    assert_eq!(c.gyro_bias, [2, -3, 1]);
    // (raw − bias) · 1080 / 17300 °/s: raw 1440 on Y (bias −3) → 90.08 °/s.
    let g = c.gyro_deg_s([2, 1440, 1]);
    let expect = (1440.0 + 3.0) * 1080.0 / 17300.0;
    assert!((g - Vec3::new(0.0, expect, 0.0)).length() < 1e-4, "{g}");
    assert!((c.accel_g([0, 8200, -8200]) - Vec3::new(0.0, 1.0, -1.0)).length() < 1e-6);
}

#[test]
fn a_second_at_90_deg_per_s_integrates_to_90_degrees() {
    let reports = read_reports();
    let mut tracker = Ds4Tracker::new();
    let mut last = None;
    for r in &reports {
        last = Some(tracker.on_report(r[0], &r[1..]).unwrap());
    }
    let s = last.unwrap();
    // 250 steps of 4 ms (timestamps, wrapping included) = 1.000 s; the first
    // two reports have zero rate.
    assert!((s.time_s - 1.004).abs() < 1e-9, "{}", s.time_s);
    let expect = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let err = s.world_from_device.angle_between(expect);
    eprintln!("DS4 fixture: 90 °/s for 1 s → error {:.3e} rad", err);
    assert!(err < 1e-4, "{err}");
    assert!(s.position_m.is_none());
    // Malformed reports are errors, never panics.
    for n in 0..64 {
        let _ = tracker.on_report(0x01, &reports[5][1..1 + n.min(63)]);
    }
    assert!(tracker.on_report(0x01, &[0; 10]).is_err());
}

#[test]
fn filters_serialise_for_request_device() {
    let json = filters_json(&ds4_filters());
    // 0x054c = 1356; 0x05c4 = 1476, 0x09cc = 2508, 0x0ba0 = 2976.
    assert_eq!(
        json,
        r#"[{"vendorId":1356,"productId":1476},{"vendorId":1356,"productId":2508},{"vendorId":1356,"productId":2976}]"#
    );
}

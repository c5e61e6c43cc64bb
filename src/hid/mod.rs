//! WebHID trackers: a small driver layer the page feeds with raw HID input
//! reports (WebHID gives the page `HIDDevice`s and their `inputreport`
//! events; the decoding lives here so the npm package and the server agree).
//!
//! - [`filter`]: `requestDevice` filters, serialisable to the JSON the page
//!   passes, and the WebHID matching rule;
//! - [`ds4`]: the Sony DualShock 4 input and calibration reports (publicly
//!   documented; sources cited there);
//! - [`imu`]: gyro + accelerometer → orientation (complementary filter);
//! - [`assign`]: tracker → body part, with the mounting rotation;
//! - [`Ds4Tracker`]: reports in, [`TrackerSample`]s out.
//!
//! Input never panics: short or foreign reports are errors naming the
//! report id and size.

pub mod assign;
pub mod ds4;
pub mod filter;
pub mod imu;

use glam::{Quat, Vec3};

pub use assign::{TrackerAssignment, TrackerAssignments};
pub use filter::{filters_json, HidDeviceFilter, HidDeviceInfo};
pub use imu::ComplementaryFilter;

use crate::error::Result;

/// One tracker reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerSample {
    /// Orientation, `world_from_device` (world right-handed, +Y up).
    pub world_from_device: Quat,
    /// Position in the world, metres, for devices that give one (`None`
    /// for IMU-only devices such as the DualShock 4).
    pub position_m: Option<Vec3>,
    /// Device time, seconds since its first report (from the report's own
    /// timestamps, not the arrival time).
    pub time_s: f64,
}

/// The filters matching every DualShock 4 model (Sony vendor id and the
/// product ids of [`ds4::DS4_PRODUCT_IDS`]).
pub fn ds4_filters() -> Vec<HidDeviceFilter> {
    ds4::DS4_PRODUCT_IDS
        .iter()
        .map(|&p| HidDeviceFilter::product(ds4::SONY_VENDOR_ID, p))
        .collect()
}

/// A DualShock 4 used as an orientation tracker: decodes reports, integrates
/// the motion sensors with the device's own timestamps.
#[derive(Clone, Debug)]
pub struct Ds4Tracker {
    /// The calibration used (nominal until [`Ds4Tracker::set_calibration_report`]).
    pub calibration: ds4::Ds4Calibration,
    /// The orientation filter.
    pub filter: ComplementaryFilter,
    last_timestamp: Option<u16>,
    time_s: f64,
    last: Option<ds4::Ds4State>,
}

impl Default for Ds4Tracker {
    fn default() -> Self {
        Self {
            calibration: ds4::Ds4Calibration::NOMINAL,
            filter: ComplementaryFilter::default(),
            last_timestamp: None,
            time_s: 0.0,
            last: None,
        }
    }
}

impl Ds4Tracker {
    /// A tracker with nominal calibration, starting level.
    pub fn new() -> Self {
        Self::default()
    }

    /// Reads USB feature report 0x02 (`data` without the id).
    pub fn set_calibration_report(&mut self, data: &[u8]) -> Result<()> {
        self.calibration = ds4::Ds4Calibration::from_feature_report(data)?;
        Ok(())
    }

    /// The last decoded report.
    pub fn last_state(&self) -> Option<&ds4::Ds4State> {
        self.last.as_ref()
    }

    /// Reads one input report. The first report only sets the clock; each
    /// later one advances the filter by the timestamp difference.
    pub fn on_report(&mut self, report_id: u8, data: &[u8]) -> Result<TrackerSample> {
        let s = ds4::decode_report(report_id, data, &self.calibration)?;
        if let Some(prev) = self.last_timestamp {
            let dt = ds4::timestamp_delta_s(prev, s.timestamp);
            self.time_s += dt;
            self.filter.update(s.gyro_rad_s, s.accel_g, dt as f32);
        }
        self.last_timestamp = Some(s.timestamp);
        self.last = Some(s);
        Ok(TrackerSample {
            world_from_device: self.filter.world_from_device,
            position_m: None,
            time_s: self.time_s,
        })
    }
}

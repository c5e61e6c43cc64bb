//! WebHID trackers on the page, in pure Rust: the page hands each
//! `inputreport` (device, report id, bytes) to [`Session::hid_report`]; the
//! decoder ([`crate::hid`]) turns it into an orientation; the user assigns
//! a tracker to a body part ([`Session::hid_assign`], the
//! [`TrackerAssignments`] rule: one tracker per bone, one bone per
//! tracker); every solve then sets that bone's orientation in the
//! performer frame before it is encoded ([`HidSlot::apply`]), whatever
//! drives the rest of the performer (a take, a remote or VMC stream), and
//! marks the part tracked.
//!
//! # How a tracker sets a bone
//! A reading is `world_from_device`; with the mounting `device_from_bone`
//! the bone's orientation on the canonical humanoid (identity = the
//! canonical T-pose, facing +Z) is `W_b = world_from_device ·
//! device_from_bone` ([`crate::hid::assign`]). The performer pose is
//! expressed on the canonical humanoid ([`RestFrames::to_canonical`]), the
//! bone's normalised local rotation becomes `W_parent⁻¹ · W_b` (its
//! children keep their local rotations, so they turn with it), and the pose
//! is put back on the performer rig ([`RestFrames::apply_canonical`]).
//!
//! Bad reports (short, foreign ids, a device with no decoder) are errors
//! naming the device and report, counted per device and in total; the
//! tracker keeps its last orientation.

use glam::Quat;
use serde::Serialize;

use super::Session;
use crate::error::{Error, Result};
use crate::hid::filter::matches_any;
use crate::hid::{ds4_filters, Ds4Tracker, HidDeviceInfo, TrackerAssignments, TrackerSample};
use crate::skeleton::rest::{CanonicalPose, RestFrames, RestScratch};
use crate::skeleton::{HumanBone, Side, HUMAN_BONE_COUNT};
use crate::solve::rig::CharacterSetup;
use crate::solve::PerformerFrame;

/// Most trackers the page keeps at once.
pub const MAX_DEVICES: usize = 16;

/// One connected tracker.
struct Device {
    key: String,
    /// USB ids `(vendor, product)`, checked against the driver table once,
    /// on the device's first report.
    ids: (u16, u16),
    tracker: Ds4Tracker,
    last: Option<TrackerSample>,
    reports: u64,
    errors: u64,
    last_error: Option<String>,
}

/// The trackers, their assignments, and the scratch of the pose override.
pub(super) struct HidSlot {
    devices: Vec<Device>,
    assignments: TrackerAssignments,
    errors: u64,
    last_error: Option<String>,
    /// Solves whose performer frame a tracker changed.
    applied: u64,
    scratch: RestScratch,
    scratch_joints: usize,
    canonical: CanonicalPose,
    world_n: [Quat; HUMAN_BONE_COUNT],
}

impl HidSlot {
    fn new() -> Self {
        Self {
            devices: Vec::new(),
            assignments: TrackerAssignments::default(),
            errors: 0,
            last_error: None,
            applied: 0,
            scratch: RestScratch::new(0),
            scratch_joints: 0,
            canonical: CanonicalPose::t_pose(1.0),
            world_n: [Quat::IDENTITY; HUMAN_BONE_COUNT],
        }
    }

    fn reading(&self, device: &str) -> Option<Quat> {
        self.devices
            .iter()
            .find(|d| d.key == device)
            .and_then(|d| d.last)
            .map(|s| s.world_from_device)
    }

    /// Sets every assigned bone with a reading in `frame` (a pose of
    /// `setup`'s skeleton) as the [module docs](self) say, and marks its
    /// part tracked. Does nothing without such a bone; allocation-free
    /// after the first call on a skeleton.
    pub(super) fn apply(&mut self, setup: &CharacterSetup, frame: &mut PerformerFrame) {
        let active = self
            .assignments
            .list
            .iter()
            .any(|a| setup.map.has(a.bone) && self.reading(&a.device).is_some());
        if !active || frame.pose.local_rotations.len() != setup.skeleton.len() {
            return;
        }
        let n = setup.skeleton.len();
        if self.scratch_joints != n {
            self.scratch = RestScratch::new(n);
            self.scratch_joints = n;
        }
        let rest: &RestFrames = &setup.rest;
        rest.to_canonical(
            &setup.skeleton,
            &frame.pose,
            &mut self.scratch,
            &mut self.canonical,
        );
        // Parents come before children in HumanBone::ALL.
        for b in HumanBone::ALL {
            let k = b.index();
            let parent = b
                .parent()
                .map_or(Quat::IDENTITY, |p| self.world_n[p.index()]);
            let target = self
                .assignments
                .of_bone(b)
                .filter(|_| setup.map.has(b))
                .and_then(|a| self.reading(&a.device).map(|r| a.bone_rotation(r)));
            match target {
                Some(w) => {
                    self.canonical.local[k] = (parent.inverse() * w).normalize();
                    self.canonical.present[k] = true;
                    self.world_n[k] = w;
                    mark_tracked(b, frame);
                }
                None => self.world_n[k] = parent * self.canonical.local[k],
            }
        }
        rest.apply_canonical(
            &setup.skeleton,
            &self.canonical,
            &mut self.scratch,
            &mut frame.pose,
        );
        self.applied += 1;
    }
}

/// Marks the part `bone` belongs to tracked.
fn mark_tracked(bone: HumanBone, frame: &mut PerformerFrame) {
    use HumanBone as H;
    let side = |s: Side| match s {
        Side::Left => 0,
        Side::Right => 1,
    };
    if let Some((s, _, _)) = bone.finger() {
        frame.tracking.fingers[side(s)] = true;
        return;
    }
    match bone {
        H::Head | H::Neck | H::Jaw | H::LeftEye | H::RightEye => frame.tracking.head = true,
        H::LeftUpperArm | H::LeftLowerArm | H::LeftHand => frame.tracking.hands[0] = true,
        H::RightUpperArm | H::RightLowerArm | H::RightHand => frame.tracking.hands[1] = true,
        H::LeftUpperLeg | H::LeftLowerLeg | H::LeftFoot | H::LeftToes => {
            frame.tracking.feet[0] = true
        }
        H::RightUpperLeg | H::RightLowerLeg | H::RightFoot | H::RightToes => {
            frame.tracking.feet[1] = true
        }
        _ => {}
    }
}

/// What one report gave (returned to the page).
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct HidReading {
    /// The device key the page gave.
    pub device: String,
    /// `world_from_device`, quaternion `[x, y, z, w]` (right-handed, +Y up).
    pub orientation: [f32; 4],
    /// Position in metres for devices that give one (`None` for the DualShock 4).
    pub position_m: Option<[f32; 3]>,
    /// Device time, seconds since its first report.
    pub time_s: f64,
    /// Pressed buttons (the decoder's bits).
    pub buttons: u32,
    /// Battery level 0–10 (11 full while charging).
    pub battery: u8,
}

/// One tracker in the status.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct HidDeviceStatus {
    /// The device key.
    pub device: String,
    /// Reports decoded.
    pub reports: u64,
    /// Reports that failed.
    pub errors: u64,
    /// The last orientation `[x, y, z, w]` (`None` before the first report).
    pub orientation: Option<[f32; 4]>,
    /// The VRM 1.0 bone it drives, if assigned.
    pub bone: Option<&'static str>,
    /// The last error, naming the report.
    pub last_error: Option<String>,
}

/// `status().hid`.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct HidStatus {
    /// The trackers seen, in order of their first report.
    pub devices: Vec<HidDeviceStatus>,
    /// Reports that failed, all devices.
    pub errors: u64,
    /// The last error.
    pub last_error: Option<String>,
    /// Solves whose performer frame a tracker changed.
    pub applied_frames: u64,
}

/// The `requestDevice` filters of every device a decoder exists for, as
/// the JSON array WebHID takes.
pub fn hid_filters_json() -> String {
    crate::hid::filters_json(&ds4_filters())
}

impl Session {
    fn hid_slot(&mut self) -> &mut HidSlot {
        self.hid.get_or_insert_with(|| Box::new(HidSlot::new()))
    }

    /// Decodes one input report of `device` (a key the page chose, stable
    /// per device) with USB ids `vendor_id:product_id`; `data` excludes the
    /// report id (as WebHID's `inputreport` gives it). Errors — counted,
    /// the tracker keeps its last orientation — for a device no decoder
    /// handles, more than [`MAX_DEVICES`] devices, or a report the decoder
    /// refuses (the context names the device and report).
    pub fn hid_report(
        &mut self,
        device: &str,
        vendor_id: u16,
        product_id: u16,
        report_id: u8,
        data: &[u8],
    ) -> Result<HidReading> {
        let slot = self.hid_slot();
        let r = slot.report(device, vendor_id, product_id, report_id, data);
        if let Err(e) = &r {
            slot.errors += 1;
            slot.last_error = Some(e.to_string());
        }
        r
    }

    /// Assigns `device` to the VRM 1.0 bone `bone` (e.g. `"head"`,
    /// `"leftLowerArm"`), with the identity mounting. Errors name the bone.
    pub fn hid_assign(&mut self, device: &str, bone: &str) -> Result<()> {
        let b = HumanBone::from_vrm1_name(bone).ok_or_else(|| {
            Error::invalid(
                format!("tracker '{device}'"),
                format!("'{bone}' is not a VRM 1.0 humanoid bone"),
            )
        })?;
        self.hid_slot().assignments.assign(device, b);
        Ok(())
    }

    /// Removes `device`'s assignment; whether it had one.
    pub fn hid_unassign(&mut self, device: &str) -> bool {
        self.hid_slot().assignments.unassign(device)
    }

    /// Sets `device`'s mounting so that its current reading means the
    /// canonical T-pose of its bone (the user stands in a T-pose and
    /// presses "calibrate"). Errors when it is unassigned or has no reading.
    pub fn hid_calibrate(&mut self, device: &str) -> Result<()> {
        let slot = self.hid_slot();
        let r = slot.reading(device).ok_or_else(|| {
            Error::invalid(format!("tracker '{device}'"), "no report received yet")
        })?;
        slot.assignments.calibrate(device, r, Quat::IDENTITY)
    }

    /// The trackers and their assignments (`status().hid`).
    pub fn hid_status(&self) -> HidStatus {
        let Some(slot) = &self.hid else {
            return HidStatus::default();
        };
        HidStatus {
            devices: slot
                .devices
                .iter()
                .map(|d| HidDeviceStatus {
                    device: d.key.clone(),
                    reports: d.reports,
                    errors: d.errors,
                    orientation: d.last.map(|s| s.world_from_device.to_array()),
                    bone: slot.assignments.of_device(&d.key).map(|a| a.bone.name()),
                    last_error: d.last_error.clone(),
                })
                .collect(),
            errors: slot.errors,
            last_error: slot.last_error.clone(),
            applied_frames: slot.applied,
        }
    }
}

impl HidSlot {
    fn report(
        &mut self,
        device: &str,
        vendor_id: u16,
        product_id: u16,
        report_id: u8,
        data: &[u8],
    ) -> Result<HidReading> {
        // The driver table is consulted for a device's first report only:
        // reports come at up to 1 kHz, and a known device's ids are compared.
        let unsupported = || {
            Error::unsupported(
                format!("HID device '{device}' ({vendor_id:04x}:{product_id:04x})"),
                "no decoder for it: only the DualShock 4 (054c:05c4, 054c:09cc, 054c:0ba0)",
            )
        };
        let k = match self.devices.iter().position(|d| d.key == device) {
            Some(k) if self.devices[k].ids == (vendor_id, product_id) => k,
            Some(_) => return Err(unsupported()),
            None if self.devices.len() >= MAX_DEVICES => {
                return Err(Error::invalid(
                    format!("HID device '{device}'"),
                    format!("{MAX_DEVICES} trackers already"),
                ))
            }
            None => {
                let info = HidDeviceInfo {
                    vendor_id,
                    product_id,
                    ..Default::default()
                };
                if !matches_any(&ds4_filters(), &info) {
                    return Err(unsupported());
                }
                self.devices.push(Device {
                    key: device.to_string(),
                    ids: (vendor_id, product_id),
                    tracker: Ds4Tracker::new(),
                    last: None,
                    reports: 0,
                    errors: 0,
                    last_error: None,
                });
                self.devices.len() - 1
            }
        };
        let d = &mut self.devices[k];
        match d.tracker.on_report(report_id, data) {
            Ok(s) => {
                d.reports += 1;
                d.last = Some(s);
                let st = d.tracker.last_state().copied();
                Ok(HidReading {
                    device: d.key.clone(),
                    orientation: s.world_from_device.to_array(),
                    position_m: s.position_m.map(|p| p.to_array()),
                    time_s: s.time_s,
                    buttons: st.map_or(0, |s| s.buttons),
                    battery: st.map_or(0, |s| s.battery),
                })
            }
            Err(e) => {
                let e = Error::new(
                    e.kind,
                    format!("HID device '{device}', {}", e.context),
                    e.message,
                );
                d.errors += 1;
                d.last_error = Some(e.to_string());
                Err(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> Vec<Vec<u8>> {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/hid/ds4_usb.bin"
        );
        std::fs::read(path)
            .expect("tests/fixtures/hid/ds4_usb.bin")
            .chunks(64)
            .map(|c| c.to_vec())
            .collect()
    }

    #[test]
    fn the_fixture_turns_the_assigned_bone_of_the_performer_by_90_degrees() {
        let mut s = Session::new();
        s.set_take(crate::web::demo::demo_take("arm-raise").unwrap())
            .unwrap();
        let mut last = None;
        for r in fixture() {
            last = Some(s.hid_report("pad", 0x054c, 0x09cc, r[0], &r[1..]).unwrap());
        }
        // tests/hid.rs: 90 °/s about +Y for 1 s → Ry(90°).
        let q = Quat::from_array(last.unwrap().orientation);
        let expect = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        assert!(q.angle_between(expect) < 1e-4);
        s.hid_assign("pad", "head").unwrap();
        assert!(s.hid_assign("pad", "wing").is_err());
        s.solve(&|| 0.0).unwrap();
        // The performer's head, on the canonical humanoid, is at Ry(90°).
        let t = s.take.as_ref().unwrap();
        let setup = t.encoder.setup();
        let mut c = CanonicalPose::t_pose(1.0);
        let mut scratch = RestScratch::new(setup.skeleton.len());
        let frame = s.frame_in.as_ref().unwrap();
        setup
            .rest
            .to_canonical(&setup.skeleton, &frame.pose, &mut scratch, &mut c);
        let mut w = Quat::IDENTITY;
        let mut b = Some(HumanBone::Head);
        let mut chain = Vec::new();
        while let Some(x) = b {
            chain.push(x);
            b = x.parent();
        }
        for x in chain.iter().rev() {
            w *= c.local[x.index()];
        }
        assert!(w.angle_between(expect) < 1e-3, "{w}");
        assert!(frame.tracking.head);
        let st = s.hid_status();
        assert_eq!(st.devices[0].bone, Some("head"));
        assert_eq!(st.devices[0].reports, 252);
        assert_eq!(st.applied_frames, 1);
        // Bad input: counted, named, the orientation kept.
        let e = s
            .hid_report("pad", 0x054c, 0x09cc, 0x01, &[0; 10])
            .unwrap_err();
        assert!(e.to_string().contains("HID device 'pad'"), "{e}");
        assert!(s.hid_report("kbd", 0x046d, 0xc31c, 0x01, &[0; 63]).is_err());
        let st = s.hid_status();
        assert_eq!(
            (st.errors, st.devices[0].errors, st.devices.len()),
            (2, 1, 1)
        );
        assert_eq!(st.devices[0].orientation.map(Quat::from_array), Some(q));
    }

    /// A known device key reporting under other USB ids is refused (the
    /// driver table is checked on a device's first report only), and the
    /// device keeps its state.
    #[test]
    fn a_known_key_with_other_ids_is_refused() {
        let mut s = Session::new();
        let r = &fixture()[0];
        s.hid_report("pad", 0x054c, 0x09cc, r[0], &r[1..]).unwrap();
        let e = s
            .hid_report("pad", 0x046d, 0xc31c, r[0], &r[1..])
            .unwrap_err();
        assert!(e.to_string().contains("046d:c31c"), "{e}");
        let st = s.hid_status();
        assert_eq!(
            (st.devices.len(), st.devices[0].reports, st.errors),
            (1, 1, 1)
        );
    }
}

//! Which tracker drives which body part, and how it sits on it.
//!
//! A tracker's orientation is `world_from_device`; strapped on a bone it
//! stays at a fixed `device_from_bone` (the mounting), so
//! `world_from_bone = world_from_device · device_from_bone`. The mounting is
//! found once, with the performer in a known pose (e.g. the canonical
//! T-pose, where every `world_from_bone` is the identity):
//! `device_from_bone = world_from_device⁻¹ · world_from_bone_known`.

use glam::Quat;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::skeleton::HumanBone;

/// One tracker's assignment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackerAssignment {
    /// The tracker's id as the page knows it (e.g. `"054c:09cc#0"`).
    pub device: String,
    /// The body part (humanoid bone) it drives.
    pub bone: HumanBone,
    /// The mounting `device_from_bone` (identity until calibrated).
    pub device_from_bone: Quat,
}

impl TrackerAssignment {
    /// `world_from_bone` for a tracker reading `world_from_device`.
    pub fn bone_rotation(&self, world_from_device: Quat) -> Quat {
        (world_from_device * self.device_from_bone).normalize()
    }
}

/// The user's assignments: at most one tracker per bone and one bone per tracker.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackerAssignments {
    /// The assignments, in the order made.
    pub list: Vec<TrackerAssignment>,
}

impl TrackerAssignments {
    /// Assigns `device` to `bone` (identity mounting), replacing whatever
    /// `device` drove before and whichever tracker drove `bone`.
    pub fn assign(&mut self, device: &str, bone: HumanBone) {
        self.list.retain(|a| a.device != device && a.bone != bone);
        self.list.push(TrackerAssignment {
            device: device.to_string(),
            bone,
            device_from_bone: Quat::IDENTITY,
        });
    }

    /// Removes `device`'s assignment; whether it had one.
    pub fn unassign(&mut self, device: &str) -> bool {
        let n = self.list.len();
        self.list.retain(|a| a.device != device);
        self.list.len() != n
    }

    /// The assignment of `device`.
    pub fn of_device(&self, device: &str) -> Option<&TrackerAssignment> {
        self.list.iter().find(|a| a.device == device)
    }

    /// The tracker driving `bone`.
    pub fn of_bone(&self, bone: HumanBone) -> Option<&TrackerAssignment> {
        self.list.iter().find(|a| a.bone == bone)
    }

    /// Sets `device`'s mounting from one reading taken while its bone is at
    /// the known `world_from_bone` (see the module docs).
    ///
    /// Errors (kind `Invalid`) when `device` is not assigned or a rotation
    /// is not finite, naming the device.
    pub fn calibrate(
        &mut self,
        device: &str,
        world_from_device: Quat,
        world_from_bone: Quat,
    ) -> Result<()> {
        if !(world_from_device.is_finite() && world_from_bone.is_finite())
            || world_from_device.length_squared() < 1e-6
        {
            return Err(Error::invalid(
                format!("tracker '{device}'"),
                "calibration rotation is not a finite, non-zero quaternion",
            ));
        }
        let a = self
            .list
            .iter_mut()
            .find(|a| a.device == device)
            .ok_or_else(|| {
                Error::invalid(format!("tracker '{device}'"), "not assigned to a body part")
            })?;
        a.device_from_bone =
            (world_from_device.normalize().inverse() * world_from_bone.normalize()).normalize();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_tracker_per_bone_and_one_bone_per_tracker() {
        let mut a = TrackerAssignments::default();
        a.assign("pad0", HumanBone::LeftLowerArm);
        a.assign("pad1", HumanBone::LeftLowerArm);
        assert_eq!(a.list.len(), 1);
        assert_eq!(a.of_bone(HumanBone::LeftLowerArm).unwrap().device, "pad1");
        a.assign("pad1", HumanBone::Hips);
        assert_eq!(a.list.len(), 1);
        assert!(a.of_bone(HumanBone::LeftLowerArm).is_none());
        let json = serde_json::to_string(&a).unwrap();
        assert!(json.contains("\"hips\""), "{json}");
        let back: TrackerAssignments = serde_json::from_str(&json).unwrap();
        assert_eq!(back, a);
        assert!(a.unassign("pad1") && !a.unassign("pad1"));
    }

    #[test]
    fn calibrated_mounting_recovers_bone_rotations() {
        // Strapped at 90° about Z: at calibration (bone at identity) the
        // device reads Rz(90°). Afterwards a bone rotation B gives the device
        // reading B·Rz(90°); the assignment must give back B.
        let mount = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let mut a = TrackerAssignments::default();
        a.assign("t", HumanBone::RightLowerLeg);
        a.calibrate("t", mount, Quat::IDENTITY).unwrap();
        let b = Quat::from_euler(glam::EulerRot::YXZ, 0.4, -0.7, 0.2);
        let got = a.of_device("t").unwrap().bone_rotation(b * mount);
        assert!(got.dot(b).abs() > 1.0 - 1e-6);
        assert!(a.calibrate("nobody", mount, Quat::IDENTITY).is_err());
        assert!(a.calibrate("t", Quat::NAN, Quat::IDENTITY).is_err());
    }
}

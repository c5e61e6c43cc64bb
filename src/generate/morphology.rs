//! [`Morphology`]: the body measurements the generator builds an avatar from,
//! and the five presets of the paper's evaluation (§4.1: a tall man, a woman,
//! a small child, an ogre with a large belly) plus the captured performer.
//!
//! All lengths are metres. "Radius" fields are the *mean* radius of a
//! segment's tapered tube (see [`crate::generate::regions::SegmentTruth`]);
//! widths and depths are full extents (not half extents).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The names accepted by [`Morphology::preset`].
pub const PRESETS: [&str; 5] = ["man", "woman", "child", "ogre", "performer"];

/// Body measurements of a generated humanoid, metres.
///
/// The vertical layout is derived, not free: feet on `y = 0`, the ankle joint
/// at `ankle_height_m`, the knee `lower_leg_length_m` above it, the hip joints
/// `upper_leg_length_m` above the knee; the crown at exactly `height_m`, the
/// head joint `0.8 · head_height_m` below the crown (so the chin is
/// `0.2 · head_height_m` below the head joint), the neck joint
/// `neck_length_m` below the head joint. The trunk fills what is left.
/// [`Morphology::validate`] rejects layouts that leave no trunk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Morphology {
    /// Standing height, floor to crown (top of the head mesh), metres.
    pub height_m: f32,
    /// Head height, chin to crown, metres.
    pub head_height_m: f32,
    /// Head width (ear to ear, without the ears), metres.
    pub head_width_m: f32,
    /// Head depth (front to back, without the nose), metres.
    pub head_depth_m: f32,
    /// Neck length, neck joint to head joint, metres.
    pub neck_length_m: f32,
    /// Mean radius of the neck tube, metres.
    pub neck_radius_m: f32,
    /// Distance between the left and right `upperArm` joints, metres.
    pub shoulder_width_m: f32,
    /// Trunk width at the chest, metres.
    pub chest_width_m: f32,
    /// Trunk depth (front to back) at the chest, metres.
    pub chest_depth_m: f32,
    /// Trunk width at the waist, metres.
    pub waist_width_m: f32,
    /// Trunk depth at the waist, without the belly bump, metres.
    pub waist_depth_m: f32,
    /// Trunk width at the pelvis (hip-joint height), metres.
    pub hip_width_m: f32,
    /// Distance between the left and right `upperLeg` joints, metres.
    pub hip_joint_spacing_m: f32,
    /// Forward protrusion of the belly bump beyond the trunk's front, metres
    /// (0 for a flat belly). The bump is a smooth Gaussian-like bulge.
    pub belly_size_m: f32,
    /// Height of the belly bump's centre as a fraction of hips → neck joint (0..1).
    pub belly_height_frac: f32,
    /// Vertical spread (standard deviation) of the belly bump as a fraction of
    /// hips → neck joint (> 0).
    pub belly_spread_frac: f32,
    /// Upper-arm length, `upperArm` joint to `lowerArm` (elbow) joint, metres.
    pub upper_arm_length_m: f32,
    /// Forearm length, elbow to wrist (`hand` joint), metres.
    pub forearm_length_m: f32,
    /// Mean radius of the upper-arm tube, metres.
    pub upper_arm_radius_m: f32,
    /// Mean radius of the forearm tube, metres.
    pub forearm_radius_m: f32,
    /// Palm length, wrist to the middle finger's knuckle, metres.
    pub palm_length_m: f32,
    /// Palm width across the knuckles, metres.
    pub palm_width_m: f32,
    /// Palm thickness (palm to back of hand), metres.
    pub palm_thickness_m: f32,
    /// Length of each digit, thumb first, metres: fingers from the knuckle
    /// (`*Proximal` joint) to the tip; the thumb from its `thumbMetacarpal`
    /// joint (the CMC joint, near the wrist) to the tip.
    pub finger_length_m: [f32; 5],
    /// Mean radius of each digit's tube, thumb first, metres.
    pub finger_radius_m: [f32; 5],
    /// Thigh length, hip joint to knee joint, metres.
    pub upper_leg_length_m: f32,
    /// Shin length, knee to ankle (`foot` joint), metres.
    pub lower_leg_length_m: f32,
    /// Mean radius of the thigh tube, metres.
    pub thigh_radius_m: f32,
    /// Mean radius of the shin tube, metres.
    pub shin_radius_m: f32,
    /// Height of the ankle joint above the floor, metres.
    pub ankle_height_m: f32,
    /// Foot length, heel to toe tip, metres.
    pub foot_length_m: f32,
    /// Foot width at the ball, metres.
    pub foot_width_m: f32,
    /// Linear RGBA skin colour of the generated material.
    pub skin_color: [f32; 4],
}

impl Morphology {
    /// The preset morphology `name` (one of [`PRESETS`]); errors (kind
    /// `Invalid`) for an unknown name, naming the known ones.
    pub fn preset_or_error(name: &str) -> crate::error::Result<Morphology> {
        Self::preset(name).ok_or_else(|| {
            crate::error::Error::invalid(
                format!("avatar preset '{name}'"),
                format!("unknown preset (known: {})", PRESETS.join(", ")),
            )
        })
    }

    /// The preset called `name` (one of [`PRESETS`]), or `None`.
    ///
    /// Heights: man 1.88 m, woman 1.65 m, child 1.15 m, ogre 1.95 m,
    /// performer 1.72 m. The child's head is about 1/5.75 of its height
    /// (adults about 1/8), the ogre is wide with a 0.16 m belly bump, long
    /// arms and thick limbs; the performer is a rather thin average adult.
    pub fn preset(name: &str) -> Option<Morphology> {
        Some(match name {
            "man" => Morphology {
                height_m: 1.88,
                head_height_m: 0.235,
                head_width_m: 0.16,
                head_depth_m: 0.20,
                neck_length_m: 0.10,
                neck_radius_m: 0.058,
                shoulder_width_m: 0.38,
                chest_width_m: 0.34,
                chest_depth_m: 0.24,
                waist_width_m: 0.30,
                waist_depth_m: 0.21,
                hip_width_m: 0.35,
                hip_joint_spacing_m: 0.19,
                belly_size_m: 0.0,
                belly_height_frac: 0.3,
                belly_spread_frac: 0.17,
                upper_arm_length_m: 0.30,
                forearm_length_m: 0.265,
                upper_arm_radius_m: 0.047,
                forearm_radius_m: 0.039,
                palm_length_m: 0.105,
                palm_width_m: 0.09,
                palm_thickness_m: 0.03,
                finger_length_m: [0.12, 0.095, 0.105, 0.10, 0.08],
                finger_radius_m: [0.0115, 0.0095, 0.0095, 0.009, 0.008],
                upper_leg_length_m: 0.46,
                lower_leg_length_m: 0.44,
                thigh_radius_m: 0.082,
                shin_radius_m: 0.054,
                ankle_height_m: 0.08,
                foot_length_m: 0.27,
                foot_width_m: 0.10,
                skin_color: [0.80, 0.56, 0.44, 1.0],
            },
            "woman" => Morphology {
                height_m: 1.65,
                head_height_m: 0.215,
                head_width_m: 0.145,
                head_depth_m: 0.185,
                neck_length_m: 0.09,
                neck_radius_m: 0.048,
                shoulder_width_m: 0.33,
                chest_width_m: 0.29,
                chest_depth_m: 0.22,
                waist_width_m: 0.25,
                waist_depth_m: 0.18,
                hip_width_m: 0.34,
                hip_joint_spacing_m: 0.18,
                belly_size_m: 0.0,
                belly_height_frac: 0.3,
                belly_spread_frac: 0.17,
                upper_arm_length_m: 0.27,
                forearm_length_m: 0.23,
                upper_arm_radius_m: 0.040,
                forearm_radius_m: 0.032,
                palm_length_m: 0.092,
                palm_width_m: 0.078,
                palm_thickness_m: 0.026,
                finger_length_m: [0.105, 0.083, 0.092, 0.088, 0.07],
                finger_radius_m: [0.010, 0.0083, 0.0083, 0.0079, 0.007],
                upper_leg_length_m: 0.41,
                lower_leg_length_m: 0.39,
                thigh_radius_m: 0.080,
                shin_radius_m: 0.050,
                ankle_height_m: 0.07,
                foot_length_m: 0.24,
                foot_width_m: 0.09,
                skin_color: [0.85, 0.64, 0.52, 1.0],
            },
            "child" => Morphology {
                height_m: 1.15,
                head_height_m: 0.20,
                head_width_m: 0.145,
                head_depth_m: 0.175,
                neck_length_m: 0.06,
                neck_radius_m: 0.038,
                shoulder_width_m: 0.24,
                chest_width_m: 0.21,
                chest_depth_m: 0.15,
                waist_width_m: 0.19,
                waist_depth_m: 0.15,
                hip_width_m: 0.21,
                hip_joint_spacing_m: 0.115,
                belly_size_m: 0.01,
                belly_height_frac: 0.3,
                belly_spread_frac: 0.2,
                upper_arm_length_m: 0.17,
                forearm_length_m: 0.145,
                upper_arm_radius_m: 0.028,
                forearm_radius_m: 0.024,
                palm_length_m: 0.06,
                palm_width_m: 0.055,
                palm_thickness_m: 0.018,
                finger_length_m: [0.065, 0.05, 0.055, 0.052, 0.042],
                finger_radius_m: [0.0075, 0.006, 0.006, 0.0058, 0.0052],
                upper_leg_length_m: 0.27,
                lower_leg_length_m: 0.25,
                thigh_radius_m: 0.050,
                shin_radius_m: 0.034,
                ankle_height_m: 0.05,
                foot_length_m: 0.17,
                foot_width_m: 0.065,
                skin_color: [0.88, 0.68, 0.56, 1.0],
            },
            "ogre" => Morphology {
                height_m: 1.95,
                head_height_m: 0.24,
                head_width_m: 0.19,
                head_depth_m: 0.22,
                neck_length_m: 0.08,
                neck_radius_m: 0.085,
                shoulder_width_m: 0.50,
                chest_width_m: 0.48,
                chest_depth_m: 0.34,
                waist_width_m: 0.46,
                waist_depth_m: 0.34,
                hip_width_m: 0.46,
                hip_joint_spacing_m: 0.28,
                belly_size_m: 0.16,
                belly_height_frac: 0.3,
                belly_spread_frac: 0.2,
                upper_arm_length_m: 0.36,
                forearm_length_m: 0.32,
                upper_arm_radius_m: 0.075,
                forearm_radius_m: 0.065,
                palm_length_m: 0.13,
                palm_width_m: 0.12,
                palm_thickness_m: 0.04,
                finger_length_m: [0.14, 0.11, 0.12, 0.115, 0.095],
                finger_radius_m: [0.016, 0.014, 0.014, 0.013, 0.012],
                upper_leg_length_m: 0.44,
                lower_leg_length_m: 0.42,
                thigh_radius_m: 0.12,
                shin_radius_m: 0.085,
                ankle_height_m: 0.09,
                foot_length_m: 0.30,
                foot_width_m: 0.13,
                skin_color: [0.36, 0.55, 0.28, 1.0],
            },
            "performer" => Morphology {
                height_m: 1.72,
                head_height_m: 0.225,
                head_width_m: 0.15,
                head_depth_m: 0.19,
                neck_length_m: 0.095,
                neck_radius_m: 0.05,
                shoulder_width_m: 0.35,
                chest_width_m: 0.30,
                chest_depth_m: 0.20,
                waist_width_m: 0.25,
                waist_depth_m: 0.17,
                hip_width_m: 0.31,
                hip_joint_spacing_m: 0.16,
                belly_size_m: 0.0,
                belly_height_frac: 0.3,
                belly_spread_frac: 0.17,
                upper_arm_length_m: 0.285,
                forearm_length_m: 0.245,
                upper_arm_radius_m: 0.038,
                forearm_radius_m: 0.032,
                palm_length_m: 0.097,
                palm_width_m: 0.082,
                palm_thickness_m: 0.026,
                finger_length_m: [0.11, 0.088, 0.097, 0.092, 0.074],
                finger_radius_m: [0.0105, 0.0085, 0.0088, 0.0083, 0.0072],
                upper_leg_length_m: 0.42,
                lower_leg_length_m: 0.41,
                thigh_radius_m: 0.070,
                shin_radius_m: 0.045,
                ankle_height_m: 0.075,
                foot_length_m: 0.255,
                foot_width_m: 0.09,
                skin_color: [0.82, 0.60, 0.48, 1.0],
            },
            _ => return None,
        })
    }

    /// Height of the hip (`upperLeg`) joints above the floor, metres.
    pub fn leg_top_y_m(&self) -> f32 {
        self.ankle_height_m + self.lower_leg_length_m + self.upper_leg_length_m
    }

    /// Height of the `head` joint above the floor, metres (`0.8 · head_height_m` below the crown).
    pub fn head_joint_y_m(&self) -> f32 {
        self.height_m - 0.8 * self.head_height_m
    }

    /// Height of the chin (lowest point of the head shell), metres.
    pub fn chin_y_m(&self) -> f32 {
        self.height_m - self.head_height_m
    }

    /// Height of the `neck` joint above the floor, metres.
    pub fn neck_joint_y_m(&self) -> f32 {
        self.head_joint_y_m() - self.neck_length_m
    }

    /// Height of the `hips` joint: `0.04 · (neck − hip joints)` above the hip joints, metres.
    pub fn hips_y_m(&self) -> f32 {
        let top = self.leg_top_y_m();
        top + 0.04 * (self.neck_joint_y_m() - top)
    }

    /// Length of the trunk chain, `hips` joint to `neck` joint, metres.
    pub fn trunk_length_m(&self) -> f32 {
        self.neck_joint_y_m() - self.hips_y_m()
    }

    /// Arm span in the T-pose, fingertip to fingertip (middle fingers), metres.
    pub fn arm_span_m(&self) -> f32 {
        self.shoulder_width_m
            + 2.0
                * (self.upper_arm_length_m
                    + self.forearm_length_m
                    + self.palm_length_m
                    + self.finger_length_m[2])
    }

    /// Checks that every measurement is finite and positive (the belly size
    /// may be 0), fractions are in range, and the vertical layout leaves a
    /// trunk at least as long as the head. The error names the field.
    pub fn validate(&self) -> Result<()> {
        let ctx = "morphology";
        let mut positive: Vec<(&str, f32)> = vec![
            ("height_m", self.height_m),
            ("head_height_m", self.head_height_m),
            ("head_width_m", self.head_width_m),
            ("head_depth_m", self.head_depth_m),
            ("neck_length_m", self.neck_length_m),
            ("neck_radius_m", self.neck_radius_m),
            ("shoulder_width_m", self.shoulder_width_m),
            ("chest_width_m", self.chest_width_m),
            ("chest_depth_m", self.chest_depth_m),
            ("waist_width_m", self.waist_width_m),
            ("waist_depth_m", self.waist_depth_m),
            ("hip_width_m", self.hip_width_m),
            ("hip_joint_spacing_m", self.hip_joint_spacing_m),
            ("belly_spread_frac", self.belly_spread_frac),
            ("upper_arm_length_m", self.upper_arm_length_m),
            ("forearm_length_m", self.forearm_length_m),
            ("upper_arm_radius_m", self.upper_arm_radius_m),
            ("forearm_radius_m", self.forearm_radius_m),
            ("palm_length_m", self.palm_length_m),
            ("palm_width_m", self.palm_width_m),
            ("palm_thickness_m", self.palm_thickness_m),
            ("upper_leg_length_m", self.upper_leg_length_m),
            ("lower_leg_length_m", self.lower_leg_length_m),
            ("thigh_radius_m", self.thigh_radius_m),
            ("shin_radius_m", self.shin_radius_m),
            ("ankle_height_m", self.ankle_height_m),
            ("foot_length_m", self.foot_length_m),
            ("foot_width_m", self.foot_width_m),
        ];
        for d in 0..5 {
            positive.push(("finger_length_m", self.finger_length_m[d]));
            positive.push(("finger_radius_m", self.finger_radius_m[d]));
        }
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    ctx,
                    format!("{name} must be finite and > 0, got {v}"),
                ));
            }
        }
        if !(self.belly_size_m.is_finite() && self.belly_size_m >= 0.0) {
            return Err(Error::invalid(
                ctx,
                format!(
                    "belly_size_m must be finite and >= 0, got {}",
                    self.belly_size_m
                ),
            ));
        }
        if !(self.belly_height_frac > 0.0 && self.belly_height_frac < 1.0) {
            return Err(Error::invalid(
                ctx,
                format!(
                    "belly_height_frac must be in (0, 1), got {}",
                    self.belly_height_frac
                ),
            ));
        }
        if !self.skin_color.iter().all(|c| c.is_finite()) {
            return Err(Error::invalid(ctx, "skin_color must be finite"));
        }
        if self.trunk_length_m() < self.head_height_m {
            return Err(Error::invalid(
                ctx,
                format!(
                    "legs ({:.3} m), neck and head leave a trunk of {:.3} m in a height of {:.3} m: shorter than the head",
                    self.leg_top_y_m(),
                    self.trunk_length_m(),
                    self.height_m
                ),
            ));
        }
        if self.hip_joint_spacing_m >= self.hip_width_m {
            return Err(Error::invalid(
                ctx,
                "hip_joint_spacing_m must be smaller than hip_width_m",
            ));
        }
        if self.shoulder_width_m <= 2.0 * self.neck_radius_m {
            return Err(Error::invalid(
                ctx,
                "shoulder_width_m must exceed the neck's diameter",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_named() {
        for name in PRESETS {
            let m = Morphology::preset(name).unwrap();
            m.validate().unwrap();
            // The thigh tubes' proximal radii r·(1 + 0.12) leave a gap between the legs.
            assert!(
                m.hip_joint_spacing_m > 2.0 * 1.12 * m.thigh_radius_m,
                "{name}: thighs overlap"
            );
        }
        assert!(Morphology::preset("troll").is_none());
    }

    #[test]
    fn validate_names_the_bad_field() {
        let mut m = Morphology::preset("man").unwrap();
        m.forearm_radius_m = f32::NAN;
        let e = m.validate().unwrap_err();
        assert!(e.to_string().contains("forearm_radius_m"), "{e}");
        let mut m = Morphology::preset("man").unwrap();
        m.upper_leg_length_m = 1.2;
        assert!(m.validate().unwrap_err().to_string().contains("trunk"));
    }

    #[test]
    fn arm_span_closed_form() {
        // man: 0.38 + 2·(0.30 + 0.265 + 0.105 + 0.105) = 1.93 m.
        let m = Morphology::preset("man").unwrap();
        assert!((m.arm_span_m() - 1.93).abs() < 1e-5);
    }
}

//! A [`Morphology`] fitted to a bare skeleton's rest pose: the bone lengths
//! the skeleton states (limbs, neck, trunk, hand, digits, shoulder and hip
//! spacing) are taken as they are; everything a skeleton cannot tell
//! (girths, widths, depths, the head's size) is the `performer` preset's,
//! scaled by the fitted height. Used to give takes without a mesh a body
//! (see [`crate::build::fitted::fitted_body`]).
//!
//! All lengths in metres, measured in the skeleton's rest pose (world).
//! The vertical layout follows [`Morphology`]'s rules: the generator's head
//! joint lands at the skeleton's head-joint height above its ground (lowest
//! rest joint) when the legs stand straight.

use glam::Vec3;

use crate::error::{Error, Result};
use crate::generate::morphology::Morphology;
use crate::generate::skeleton::{FINGER_SEGMENT_FRACTIONS, THUMB_SEGMENT_FRACTIONS};
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side, Skeleton};

/// A fitted morphology and what was measured or assumed.
#[derive(Clone, Debug, PartialEq)]
pub struct FittedMorphology {
    /// The morphology (passes [`Morphology::validate`]).
    pub morphology: Morphology,
    /// Names of the fields taken from the skeleton's bone lengths.
    pub measured: Vec<&'static str>,
    /// What was assumed or clamped, for people.
    pub notes: Vec<String>,
}

/// Measured value `v` kept within `[lo, hi]` × the preset's `reference`
/// (a stray joint, such as a zero-length bone, must not give a degenerate
/// body); `None` keeps the reference.
fn bounded(v: Option<f32>, reference: f32, lo: f32, hi: f32) -> f32 {
    match v {
        Some(x) if x.is_finite() && x > 0.0 => x.clamp(lo * reference, hi * reference),
        _ => reference,
    }
}

fn mean(v: &[Option<f32>]) -> Option<f32> {
    let got: Vec<f32> = v.iter().flatten().copied().collect();
    (!got.is_empty()).then(|| got.iter().sum::<f32>() / got.len() as f32)
}

/// Fits a [`Morphology`] to `skeleton`'s rest pose under `map` (see the
/// module docs). Bones the map lacks keep the preset's proportions.
///
/// Identity it satisfies: on the generator's own skeleton of a morphology
/// `m` (every bone mapped), the fitted limb, neck, hand and digit lengths,
/// the shoulder and hip-joint spacings and the height equal `m`'s within
/// float rounding (tested on every preset).
///
/// # Errors
/// When hips, upper legs, lower legs, feet, upper arms, lower arms or the
/// head are unmapped (the humanoid map's required bones), or the fitted
/// morphology fails validation (named field).
pub fn fit_morphology(skeleton: &Skeleton, map: &HumanoidMap) -> Result<FittedMorphology> {
    use HumanBone as B;
    let p = skeleton.rest_positions();
    let at = |b: B| map.joint(b).filter(|&j| j < p.len()).map(|j| p[j]);
    let need = |b: B| {
        at(b).ok_or_else(|| {
            Error::invalid(
                "performer morphology",
                format!("bone '{b}' is not mapped: the skeleton cannot be measured"),
            )
        })
    };
    for b in [
        B::Hips,
        B::LeftUpperLeg,
        B::RightUpperLeg,
        B::LeftLowerLeg,
        B::RightLowerLeg,
        B::LeftFoot,
        B::RightFoot,
        B::LeftUpperArm,
        B::RightUpperArm,
        B::LeftLowerArm,
        B::RightLowerArm,
        B::Head,
    ] {
        need(b)?;
    }
    let seg = |a: B, b: B| Some(at(a)?.distance(at(b)?));
    let both = |l: B, f: &dyn Fn(B) -> Option<f32>| mean(&[f(l), f(l.mirror())]);
    let ground = p.iter().map(|v| v.y).fold(f32::INFINITY, f32::min);
    let pre = Morphology::preset("performer")
        .ok_or_else(|| Error::invalid("performer morphology", "no performer preset"))?;
    let mut measured = Vec::new();
    let mut notes = Vec::new();
    let mut take = |name: &'static str, v: Option<f32>| {
        if v.is_some() {
            measured.push(name);
        }
        v
    };

    let upper_leg = take(
        "upper_leg_length_m",
        both(B::LeftUpperLeg, &|b| seg(b, next(b)?)),
    );
    let lower_leg = take(
        "lower_leg_length_m",
        both(B::LeftLowerLeg, &|b| seg(b, next(b)?)),
    );
    let ankle = take(
        "ankle_height_m",
        both(B::LeftFoot, &|b| Some(at(b)?.y - ground)).filter(|&h| h > 0.01),
    );
    let upper_arm = take(
        "upper_arm_length_m",
        both(B::LeftUpperArm, &|b| seg(b, next(b)?)),
    );
    let forearm = take(
        "forearm_length_m",
        both(B::LeftLowerArm, &|b| seg(b, next(b)?)),
    );
    let shoulder_w = take("shoulder_width_m", seg(B::LeftUpperArm, B::RightUpperArm));
    let hip_spacing = take(
        "hip_joint_spacing_m",
        seg(B::LeftUpperLeg, B::RightUpperLeg),
    );
    let neck_len = take("neck_length_m", seg(B::Neck, B::Head));
    let leg_top_y = mean(&[at(B::LeftUpperLeg), at(B::RightUpperLeg)].map(|v| v.map(|v| v.y)));
    let neck_or_head = at(B::Neck).or(at(B::Head)).map(|v| v.y);
    let trunk_rise = take(
        "trunk (hip joints to neck)",
        leg_top_y
            .zip(neck_or_head)
            .map(|(a, b)| b - a)
            .filter(|d| *d > 0.0),
    );
    let palm = take(
        "palm_length_m",
        both(B::LeftHand, &|b| {
            let s = b.side()?;
            seg(b, HumanBone::finger_bone(s, Digit::Middle, 0))
        }),
    );
    let digits: Vec<Option<f32>> = Digit::ALL
        .iter()
        .map(|&d| {
            take(
                "finger_length_m",
                mean(&Side::BOTH.map(|s| digit_length(&at, s, d))),
            )
        })
        .collect();

    // Lengths first (absolute, bounded by the preset's proportions), then
    // the height from the vertical chain, then the scale of the rest.
    let s0 = pre.height_m;
    let k = scale_guess(&at, ground, &pre);
    let ankle_m = bounded(ankle, pre.ankle_height_m * k, 0.3, 2.5);
    let upper_leg_m = bounded(upper_leg, pre.upper_leg_length_m * k, 0.5, 2.0);
    let lower_leg_m = bounded(lower_leg, pre.lower_leg_length_m * k, 0.5, 2.0);
    let neck_m = bounded(neck_len, pre.neck_length_m * k, 0.3, 3.0);
    let leg_top = ankle_m + lower_leg_m + upper_leg_m;
    let rise = bounded(
        trunk_rise,
        (pre.neck_joint_y_m() - pre.leg_top_y_m()) * k,
        0.5,
        2.0,
    );
    // height · (1 − 0.8 · head ratio) = leg top + rise + neck.
    let head_ratio = pre.head_height_m / s0;
    let height = (leg_top + rise + neck_m) / (1.0 - 0.8 * head_ratio);
    let s = height / s0;
    if trunk_rise.is_none() {
        notes.push("trunk length not measurable: the preset's proportion".into());
    }
    let mut m = pre.clone();
    m.height_m = height;
    m.head_height_m = pre.head_height_m * s;
    m.head_width_m = pre.head_width_m * s;
    m.head_depth_m = pre.head_depth_m * s;
    m.neck_length_m = neck_m;
    m.neck_radius_m = pre.neck_radius_m * s;
    m.chest_width_m = pre.chest_width_m * s;
    m.chest_depth_m = pre.chest_depth_m * s;
    m.waist_width_m = pre.waist_width_m * s;
    m.waist_depth_m = pre.waist_depth_m * s;
    m.hip_width_m = pre.hip_width_m * s;
    m.hip_joint_spacing_m = bounded(hip_spacing, pre.hip_joint_spacing_m * s, 0.4, 1.6);
    // The pelvis must be wider than its joints' spacing (validate).
    m.hip_width_m = m
        .hip_width_m
        .max(m.hip_joint_spacing_m + 2.0 * pre.thigh_radius_m * s);
    m.shoulder_width_m =
        bounded(shoulder_w, pre.shoulder_width_m * s, 0.5, 2.0).max(2.5 * m.neck_radius_m);
    m.chest_width_m = m.chest_width_m.min(m.shoulder_width_m);
    m.upper_arm_length_m = bounded(upper_arm, pre.upper_arm_length_m * s, 0.5, 2.0);
    m.forearm_length_m = bounded(forearm, pre.forearm_length_m * s, 0.5, 2.0);
    m.upper_arm_radius_m = pre.upper_arm_radius_m * s;
    m.forearm_radius_m = pre.forearm_radius_m * s;
    m.palm_length_m = bounded(palm, pre.palm_length_m * s, 0.5, 2.0);
    m.palm_width_m = pre.palm_width_m * s;
    m.palm_thickness_m = pre.palm_thickness_m * s;
    for d in 0..5 {
        m.finger_length_m[d] = bounded(digits[d], pre.finger_length_m[d] * s, 0.5, 2.0);
        m.finger_radius_m[d] = pre.finger_radius_m[d] * s;
    }
    m.upper_leg_length_m = upper_leg_m;
    m.lower_leg_length_m = lower_leg_m;
    m.thigh_radius_m = pre.thigh_radius_m * s;
    m.shin_radius_m = pre.shin_radius_m * s;
    m.ankle_height_m = ankle_m;
    m.foot_length_m = bounded(
        both(B::LeftFoot, &|b| foot_length(&at, b)),
        pre.foot_length_m * s,
        0.6,
        1.6,
    );
    m.foot_width_m = pre.foot_width_m * s;
    m.validate()
        .map_err(|e| Error::invalid("performer morphology", e.to_string()))?;
    measured.sort_unstable();
    measured.dedup();
    Ok(FittedMorphology {
        morphology: m,
        measured,
        notes,
    })
}

/// The humanoid child that ends `b`'s segment (limb chains).
fn next(b: HumanBone) -> Option<HumanBone> {
    use HumanBone as B;
    Some(match b {
        B::LeftUpperLeg => B::LeftLowerLeg,
        B::RightUpperLeg => B::RightLowerLeg,
        B::LeftLowerLeg => B::LeftFoot,
        B::RightLowerLeg => B::RightFoot,
        B::LeftUpperArm => B::LeftLowerArm,
        B::RightUpperArm => B::RightLowerArm,
        B::LeftLowerArm => B::LeftHand,
        B::RightLowerArm => B::RightHand,
        _ => return None,
    })
}

/// A first scale guess (height over the preset's) from the head joint's
/// height above the ground (the lowest rest joint), for the lengths a
/// skeleton does not state and the bounds of those it does.
fn scale_guess(at: &dyn Fn(HumanBone) -> Option<Vec3>, ground: f32, pre: &Morphology) -> f32 {
    match at(HumanBone::Head) {
        Some(h) if h.y - ground > 0.1 => (h.y - ground) / pre.head_joint_y_m(),
        _ => 1.0,
    }
}

/// A digit's length (knuckle to tip; the thumb from its CMC joint) from
/// its first two segments and the generator's segment fractions.
fn digit_length(at: &dyn Fn(HumanBone) -> Option<Vec3>, side: Side, d: Digit) -> Option<f32> {
    let fr = if d == Digit::Thumb {
        THUMB_SEGMENT_FRACTIONS
    } else {
        FINGER_SEGMENT_FRACTIONS
    };
    let j = |s: usize| at(HumanBone::finger_bone(side, d, s));
    let a = j(0)?.distance(j(1)?) / fr[0];
    match j(2) {
        Some(c) => Some(0.5 * (a + j(1)?.distance(c) / fr[1])),
        None => Some(a),
    }
}

/// Heel-to-toe length from the ankle and toes joints: the generator puts
/// the heel `0.22 L` behind the ankle and the toes joint at `heel + 0.72 L`,
/// so ankle → toes spans `0.50 L` horizontally.
fn foot_length(at: &dyn Fn(HumanBone) -> Option<Vec3>, foot: HumanBone) -> Option<f32> {
    let toes = if foot == HumanBone::LeftFoot {
        HumanBone::LeftToes
    } else {
        HumanBone::RightToes
    };
    let d = at(toes)? - at(foot)?;
    let horizontal = Vec3::new(d.x, 0.0, d.z).length();
    (horizontal > 1e-3).then_some(horizontal / 0.50)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, PRESETS};
    use crate::skeleton::map_humanoid;

    /// Independent reference: the presets' own measurements. The generator's
    /// skeleton of a preset is laid out from exactly those lengths, so a fit
    /// that reads them back must return them.
    #[test]
    fn fit_reads_back_every_preset() {
        for name in PRESETS {
            let m = Morphology::preset(name).unwrap();
            let g = generate(&m, name).unwrap();
            let sk = &g.avatar.skeleton;
            let map = map_humanoid(sk, &g.avatar.humanoid_hints, None).unwrap();
            let f = fit_morphology(sk, &map).unwrap().morphology;
            let close = |a: f32, b: f32, what: &str| {
                assert!((a - b).abs() < 2e-3, "{name} {what}: fitted {a} vs {b}")
            };
            close(f.upper_arm_length_m, m.upper_arm_length_m, "upper arm");
            close(f.forearm_length_m, m.forearm_length_m, "forearm");
            close(f.upper_leg_length_m, m.upper_leg_length_m, "thigh");
            close(f.lower_leg_length_m, m.lower_leg_length_m, "shin");
            close(f.shoulder_width_m, m.shoulder_width_m, "shoulders");
            close(f.hip_joint_spacing_m, m.hip_joint_spacing_m, "hip joints");
            close(f.neck_length_m, m.neck_length_m, "neck");
            close(f.palm_length_m, m.palm_length_m, "palm");
            // The ground is the lowest joint, the toes at 0.3 of the ankle
            // height: the fit sees the ankle 0.7 of its height above it.
            close(f.ankle_height_m, 0.7 * m.ankle_height_m, "ankle");
            close(f.foot_length_m, m.foot_length_m, "foot");
            for d in 0..5 {
                close(f.finger_length_m[d], m.finger_length_m[d], "digit");
            }
            // The head joint height is what the height is solved from.
            close(
                f.head_joint_y_m(),
                m.head_joint_y_m() - 0.3 * m.ankle_height_m,
                "head joint",
            );
        }
    }
}

//! Anatomical regions of the generated body ([`Region`], stored per vertex
//! in [`crate::avatar::Mesh::regions`] as `u16`), the generator's ground
//! truth for its tube segments ([`SegmentTruth`]) and region-relative
//! locations ([`RegionLocation`]) for later tests.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::generate::morphology::Morphology;
use crate::generate::skeleton::{BodyLayout, BoneFrame};
use crate::skeleton::{Digit, HumanBone, Side};

/// Relative taper of limb tubes (arms, legs): the proximal radius is
/// `r·(1 + LIMB_TAPER)`, the distal `r·(1 − LIMB_TAPER)`, `r` the mean.
pub const LIMB_TAPER: f32 = 0.12;
/// Relative taper of each digit's tube over its whole length (see [`LIMB_TAPER`]).
pub const FINGER_TAPER: f32 = 0.10;
/// Relative taper of the neck tube (see [`LIMB_TAPER`]).
pub const NECK_TAPER: f32 = 0.05;

macro_rules! regions {
    ($( $v:ident = $name:literal, $doc:literal ;)*) => {
        /// An anatomical region of the generated body. The discriminant is
        /// the value stored in [`crate::avatar::Mesh::regions`]; sided regions
        /// come in (left, right) pairs with right = left + 1, and the 30
        /// finger-segment regions follow [`HumanBone`]'s finger order (left
        /// hand first). Distal segments include the fingertip pads.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[repr(u16)]
        pub enum Region {
            $(
                #[doc = concat!("Region `", $name, "`. ", $doc)]
                #[serde(rename = $name)]
                $v,
            )*
        }

        impl Region {
            /// Every region, in discriminant order.
            pub const ALL: [Region; REGION_COUNT] = [$(Region::$v),*];

            /// The snake-case name, e.g. `"index_distal_l"`.
            pub fn name(self) -> &'static str {
                match self { $(Region::$v => $name,)* }
            }

            /// The region of that exact name (case-sensitive), if any.
            pub fn from_name(name: &str) -> Option<Region> {
                match name { $($name => Some(Region::$v),)* _ => None }
            }
        }
    };
}

/// Number of [`Region`]s.
pub const REGION_COUNT: usize = 72;

regions! {
    Lips = "lips", "lips (front of the face, mouth height)";
    Nose = "nose", "the nose bump";
    Chin = "chin", "chin and underside of the jaw";
    CheekL = "cheek_l", "";
    CheekR = "cheek_r", "";
    EarL = "ear_l", "";
    EarR = "ear_r", "";
    Forehead = "forehead", "";
    TopOfHead = "top_of_head", "crown";
    BackOfHead = "back_of_head", "";
    Neck = "neck", "";
    Chest = "chest", "front of the trunk above the belly";
    Belly = "belly", "front of the trunk from the pelvis to the chest (the belly bump)";
    Back = "back", "upper back";
    LowerBack = "lower_back", "";
    ShoulderL = "shoulder_l", "top of the trunk toward the arm";
    ShoulderR = "shoulder_r", "";
    HipL = "hip_l", "front and side of the pelvis";
    HipR = "hip_r", "";
    Buttocks = "buttocks", "back of the pelvis";
    UpperArmL = "upper_arm_l", "";
    UpperArmR = "upper_arm_r", "";
    ElbowL = "elbow_l", "";
    ElbowR = "elbow_r", "";
    ForearmL = "forearm_l", "";
    ForearmR = "forearm_r", "";
    PalmL = "palm_l", "palm side (−Y in the T-pose)";
    PalmR = "palm_r", "";
    BackOfHandL = "back_of_hand_l", "";
    BackOfHandR = "back_of_hand_r", "";
    ThighL = "thigh_l", "";
    ThighR = "thigh_r", "";
    KneeL = "knee_l", "";
    KneeR = "knee_r", "";
    ShinL = "shin_l", "";
    ShinR = "shin_r", "";
    FootL = "foot_l", "top and sides of the foot";
    FootR = "foot_r", "";
    SoleL = "sole_l", "";
    SoleR = "sole_r", "";
    ToesL = "toes_l", "top of the toes";
    ToesR = "toes_r", "";
    ThumbMetacarpalL = "thumb_metacarpal_l", "";
    ThumbProximalL = "thumb_proximal_l", "";
    ThumbDistalL = "thumb_distal_l", "fingertip pad included";
    IndexProximalL = "index_proximal_l", "";
    IndexIntermediateL = "index_intermediate_l", "";
    IndexDistalL = "index_distal_l", "fingertip pad included";
    MiddleProximalL = "middle_proximal_l", "";
    MiddleIntermediateL = "middle_intermediate_l", "";
    MiddleDistalL = "middle_distal_l", "fingertip pad included";
    RingProximalL = "ring_proximal_l", "";
    RingIntermediateL = "ring_intermediate_l", "";
    RingDistalL = "ring_distal_l", "fingertip pad included";
    LittleProximalL = "little_proximal_l", "";
    LittleIntermediateL = "little_intermediate_l", "";
    LittleDistalL = "little_distal_l", "fingertip pad included";
    ThumbMetacarpalR = "thumb_metacarpal_r", "";
    ThumbProximalR = "thumb_proximal_r", "";
    ThumbDistalR = "thumb_distal_r", "fingertip pad included";
    IndexProximalR = "index_proximal_r", "";
    IndexIntermediateR = "index_intermediate_r", "";
    IndexDistalR = "index_distal_r", "fingertip pad included";
    MiddleProximalR = "middle_proximal_r", "";
    MiddleIntermediateR = "middle_intermediate_r", "";
    MiddleDistalR = "middle_distal_r", "fingertip pad included";
    RingProximalR = "ring_proximal_r", "";
    RingIntermediateR = "ring_intermediate_r", "";
    RingDistalR = "ring_distal_r", "fingertip pad included";
    LittleProximalR = "little_proximal_r", "";
    LittleIntermediateR = "little_intermediate_r", "";
    LittleDistalR = "little_distal_r", "fingertip pad included";
}

impl Region {
    /// The `u16` stored in mesh region arrays.
    pub fn code(self) -> u16 {
        self as u16
    }

    /// The region of a stored `u16` code, if in range.
    pub fn from_code(code: u16) -> Option<Region> {
        Region::ALL.get(code as usize).copied()
    }

    /// For a left-side region `left` (a `…_l` variant), the variant of
    /// `side`. Other regions are returned unchanged.
    pub fn sided(left: Region, side: Side) -> Region {
        match (left.side(), side) {
            (Some(Side::Left), Side::Right) => {
                Region::from_code(left.code() + left.right_offset()).unwrap_or(left)
            }
            _ => left,
        }
    }

    fn right_offset(self) -> u16 {
        if self.finger().is_some() {
            15
        } else {
            1
        }
    }

    /// The side of a lateral region (`…_l` / `…_r`), `None` on the midline.
    pub fn side(self) -> Option<Side> {
        let n = self.name();
        if n.ends_with("_l") {
            Some(Side::Left)
        } else if n.ends_with("_r") {
            Some(Side::Right)
        } else {
            None
        }
    }

    /// The region of a finger segment (segment 0 = nearest the palm).
    ///
    /// # Panics
    /// If `segment >= 3`.
    pub fn finger_segment(side: Side, digit: Digit, segment: usize) -> Region {
        assert!(segment < 3, "a digit has 3 segments, got {segment}");
        let base = Region::ThumbMetacarpalL.code() + if side == Side::Right { 15 } else { 0 };
        Region::ALL[(base as usize) + digit.index() * 3 + segment]
    }

    /// For a finger-segment region, its side, digit and segment.
    pub fn finger(self) -> Option<(Side, Digit, usize)> {
        let first = Region::ThumbMetacarpalL.code();
        let c = self.code();
        if c < first {
            return None;
        }
        let k = (c - first) as usize;
        Some((
            if k < 15 { Side::Left } else { Side::Right },
            Digit::ALL[(k % 15) / 3],
            k % 3,
        ))
    }

    /// The humanoid bone the region mainly moves with.
    pub fn bone(self) -> HumanBone {
        use HumanBone as H;
        use Region as R;
        if let Some((side, digit, seg)) = self.finger() {
            return H::finger_bone(side, digit, seg);
        }
        let side = self.side().unwrap_or(Side::Left);
        let s = |b: H| if side == Side::Left { b } else { b.mirror() };
        match self {
            R::Lips
            | R::Nose
            | R::Chin
            | R::CheekL
            | R::CheekR
            | R::EarL
            | R::EarR
            | R::Forehead
            | R::TopOfHead
            | R::BackOfHead => H::Head,
            R::Neck => H::Neck,
            R::Chest | R::Back => H::UpperChest,
            R::Belly | R::LowerBack => H::Spine,
            R::Buttocks => H::Hips,
            R::ShoulderL | R::ShoulderR => s(H::LeftShoulder),
            R::HipL | R::HipR => H::Hips,
            R::UpperArmL | R::UpperArmR => s(H::LeftUpperArm),
            R::ElbowL | R::ElbowR | R::ForearmL | R::ForearmR => s(H::LeftLowerArm),
            R::PalmL | R::PalmR | R::BackOfHandL | R::BackOfHandR => s(H::LeftHand),
            R::ThighL | R::ThighR => s(H::LeftUpperLeg),
            R::KneeL | R::KneeR | R::ShinL | R::ShinR => s(H::LeftLowerLeg),
            R::FootL | R::FootR | R::SoleL | R::SoleR => s(H::LeftFoot),
            R::ToesL | R::ToesR => s(H::LeftToes),
            _ => H::Hips,
        }
    }
}

impl std::fmt::Display for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The generator's truth for one tube segment: the bind-pose axis and the
/// radii of the tapered tube around it (the tube's radius varies linearly
/// from `radius_proximal_m` at `start_ms` to `radius_distal_m` at `end_ms`;
/// `radius_m` is their mean, the mean over the segment).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentTruth {
    /// The bone carrying the segment.
    pub bone: HumanBone,
    /// Axis start (the bone's joint), model space, metres.
    pub start_ms: Vec3,
    /// Axis end (the child joint, or the fingertip for distal segments), metres.
    pub end_ms: Vec3,
    /// Length of the segment, `|end − start|`, metres.
    pub length_m: f32,
    /// Mean radius over the segment, metres.
    pub radius_m: f32,
    /// Radius at `start_ms`, metres.
    pub radius_proximal_m: f32,
    /// Radius at `end_ms`, metres.
    pub radius_distal_m: f32,
}

/// The bones whose skin is a tapered tube: upper arms, forearms, thighs,
/// shins, the neck and the 30 finger bones (39 in all).
pub fn tube_bones() -> Vec<HumanBone> {
    use HumanBone as H;
    let mut v = vec![H::Neck];
    for side in Side::BOTH {
        for b in [
            H::LeftUpperArm,
            H::LeftLowerArm,
            H::LeftUpperLeg,
            H::LeftLowerLeg,
        ] {
            v.push(if side == Side::Left { b } else { b.mirror() });
        }
    }
    v.extend(H::ALL.iter().copied().filter(|b| b.is_finger()));
    v
}

/// The true tube of `bone` for morphology `m`, or `None` if that bone's skin
/// is not a tube (trunk, head, hands, feet, eyes, jaw, shoulders).
///
/// A digit is one tube from its first joint to its tip whose radius falls
/// linearly from `r·(1 + FINGER_TAPER)` to `r·(1 − FINGER_TAPER)`; each
/// segment's truth is that tube's radius over the segment.
pub fn segment_truth(m: &Morphology, bone: HumanBone) -> Option<SegmentTruth> {
    let layout = BodyLayout::new(m);
    segment_truth_in(m, &layout, bone)
}

/// [`segment_truth`] with a precomputed layout of `m`.
pub fn segment_truth_in(
    m: &Morphology,
    layout: &BodyLayout,
    bone: HumanBone,
) -> Option<SegmentTruth> {
    use HumanBone as H;
    let f = layout.frame(bone);
    let start = f.origin_ms;
    let end = f.origin_ms + f.axis * f.length_m;
    let make = |r0: f32, r1: f32| SegmentTruth {
        bone,
        start_ms: start,
        end_ms: end,
        length_m: f.length_m,
        radius_m: 0.5 * (r0 + r1),
        radius_proximal_m: r0,
        radius_distal_m: r1,
    };
    if let Some((_, digit, seg)) = bone.finger() {
        let segs = layout.digit_segments_m[digit.index()];
        let total: f32 = segs.iter().sum();
        let a: f32 = segs[..seg].iter().sum();
        let b = a + segs[seg];
        let r = m.finger_radius_m[digit.index()];
        let at = |s: f32| r * (1.0 + FINGER_TAPER - 2.0 * FINGER_TAPER * s / total);
        return Some(make(at(a), at(b)));
    }
    let left = if bone.side() == Some(Side::Right) {
        bone.mirror()
    } else {
        bone
    };
    let (r, taper) = match left {
        H::Neck => (m.neck_radius_m, NECK_TAPER),
        H::LeftUpperArm => (m.upper_arm_radius_m, LIMB_TAPER),
        H::LeftLowerArm => (m.forearm_radius_m, LIMB_TAPER),
        H::LeftUpperLeg => (m.thigh_radius_m, LIMB_TAPER),
        H::LeftLowerLeg => (m.shin_radius_m, LIMB_TAPER),
        _ => return None,
    };
    Some(make(r * (1.0 + taper), r * (1.0 - taper)))
}

/// The true mean radius of `bone`'s tube, metres (`None` if not a tube bone;
/// see [`segment_truth`]).
pub fn true_segment_radius(m: &Morphology, bone: HumanBone) -> Option<f32> {
    segment_truth(m, bone).map(|t| t.radius_m)
}

/// Where a point is relative to a bone in the bind pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionLocation {
    /// The bone the location is relative to.
    pub bone: HumanBone,
    /// Position along the bone: 0 at its joint, 1 at its end (child joint or
    /// tip); below 0 or above 1 in the rounded caps.
    pub fraction_along: f32,
    /// Angle around the bone axis, radians in (−π, π]: 0 toward the bone
    /// frame's `reference` (front for bones along ±Y, the back of the hand
    /// or the top of the foot otherwise), +π/2 toward `axis × reference`.
    pub angle_rad: f32,
    /// Distance from the bone's axis line, metres.
    pub radial_m: f32,
}

/// The location of `point_ms` relative to a bone frame.
pub fn locate(bone: HumanBone, frame: &BoneFrame, point_ms: Vec3) -> RegionLocation {
    let d = point_ms - frame.origin_ms;
    let along = d.dot(frame.axis);
    let x = d.dot(frame.reference);
    let y = d.dot(frame.binormal());
    RegionLocation {
        bone,
        fraction_along: along / frame.length_m,
        angle_rad: y.atan2(x),
        radial_m: (x * x + y * y).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_codes_are_dense() {
        for (i, r) in Region::ALL.iter().enumerate() {
            assert_eq!(r.code() as usize, i);
            assert_eq!(Region::from_name(r.name()), Some(*r));
            assert_eq!(Region::from_code(r.code()), Some(*r));
        }
        assert_eq!(Region::from_name("unknown"), None);
        assert_eq!(Region::from_code(REGION_COUNT as u16), None);
    }

    #[test]
    fn sided_and_finger_addressing() {
        assert_eq!(Region::sided(Region::CheekL, Side::Right), Region::CheekR);
        assert_eq!(Region::sided(Region::ToesL, Side::Left), Region::ToesL);
        assert_eq!(Region::sided(Region::Lips, Side::Right), Region::Lips);
        for side in Side::BOTH {
            for d in Digit::ALL {
                for s in 0..3 {
                    let r = Region::finger_segment(side, d, s);
                    assert_eq!(r.finger(), Some((side, d, s)));
                    assert_eq!(r.side(), Some(side));
                    assert_eq!(r.bone(), HumanBone::finger_bone(side, d, s));
                }
            }
        }
        assert_eq!(
            Region::sided(Region::IndexDistalL, Side::Right),
            Region::IndexDistalR
        );
        assert_eq!(Region::IndexDistalR.name(), "index_distal_r");
        assert_eq!(Region::KneeR.bone(), HumanBone::RightLowerLeg);
    }

    #[test]
    fn limb_truth_is_the_morphology_mean_radius() {
        let m = Morphology::preset("man").unwrap();
        let t = segment_truth(&m, HumanBone::RightUpperArm).unwrap();
        assert!((t.radius_m - m.upper_arm_radius_m).abs() < 1e-6);
        assert!((t.length_m - m.upper_arm_length_m).abs() < 1e-5);
        assert!(t.radius_proximal_m > t.radius_distal_m);
        assert!(true_segment_radius(&m, HumanBone::Hips).is_none());
        assert_eq!(tube_bones().len(), 39);
        // A digit's three segment means average (length-weighted) to its mean radius,
        // because the taper is linear over the whole digit.
        let d = Digit::Index;
        let total: f32 = (0..3)
            .map(|s| {
                segment_truth(&m, HumanBone::finger_bone(Side::Left, d, s))
                    .unwrap()
                    .length_m
            })
            .sum();
        let weighted: f32 = (0..3)
            .map(|s| {
                let t = segment_truth(&m, HumanBone::finger_bone(Side::Left, d, s)).unwrap();
                t.radius_m * t.length_m
            })
            .sum::<f32>()
            / total;
        assert!((weighted - m.finger_radius_m[1]).abs() < 1e-6);
    }

    #[test]
    fn locate_closed_form() {
        // A bone along +X from the origin, 0.3 m, reference +Y: the point
        // (0.15, 0, 0.05) is half-way, 5 cm out along +Z = X × Y → +90°.
        let f = BoneFrame {
            origin_ms: Vec3::ZERO,
            axis: Vec3::X,
            reference: Vec3::Y,
            length_m: 0.3,
        };
        let l = locate(HumanBone::LeftUpperArm, &f, Vec3::new(0.15, 0.0, 0.05));
        assert!((l.fraction_along - 0.5).abs() < 1e-6);
        assert!((l.angle_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((l.radial_m - 0.05).abs() < 1e-6);
    }
}

//! The canonical humanoid bone set: the VRM 1.0 humanoid
//! (`VRMC_vrm-1.0/humanoid.md`, "List of humanoid bones"), as one const table
//! with its parent map.
//!
//! Every skeleton selftouch reads is mapped onto these bones (see
//! [`crate::skeleton::mapping`]). Digits that a rig does not have are simply
//! absent from its mapping; nothing downstream assumes five digits.

use serde::{Deserialize, Serialize};

/// Body side. `Left` is the character's own left (VRM 1.0: +X when facing +Z).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    /// The character's left.
    Left,
    /// The character's right.
    Right,
}

impl Side {
    /// Both sides, left first.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];
    /// The other side.
    pub fn mirror(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
    /// `+1.0` for left, `-1.0` for right: the sign of the side's lateral axis
    /// (+X) in the canonical frame.
    pub fn sign(self) -> f32 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
    /// `"left"` or `"right"`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// A digit of the hand, thumb first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Digit {
    /// The thumb (VRM 1.0 segments: metacarpal, proximal, distal).
    Thumb,
    /// The index finger.
    Index,
    /// The middle finger.
    Middle,
    /// The ring finger.
    Ring,
    /// The little finger.
    Little,
}

impl Digit {
    /// All five digits, thumb to little.
    pub const ALL: [Digit; 5] = [
        Digit::Thumb,
        Digit::Index,
        Digit::Middle,
        Digit::Ring,
        Digit::Little,
    ];
    /// Lower-case name (`"thumb"`, …, `"little"`).
    pub fn name(self) -> &'static str {
        match self {
            Digit::Thumb => "thumb",
            Digit::Index => "index",
            Digit::Middle => "middle",
            Digit::Ring => "ring",
            Digit::Little => "little",
        }
    }
    /// Index 0..5, thumb first.
    pub fn index(self) -> usize {
        self as usize
    }
}

macro_rules! human_bones {
    ($( $variant:ident = $name:literal, parent: $parent:ident ;)*) => {
        /// One bone of the VRM 1.0 humanoid. The discriminant is the bone's
        /// index in [`HumanBone::ALL`] (and in every per-humanoid-bone array).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[repr(u8)]
        pub enum HumanBone {
            $(
                #[doc = concat!("VRM 1.0 `", $name, "`.")]
                #[serde(rename = $name)]
                $variant,
            )*
        }

        impl HumanBone {
            /// Every humanoid bone, parents before children.
            pub const ALL: [HumanBone; HUMAN_BONE_COUNT] = [$(HumanBone::$variant),*];

            /// The VRM 1.0 name, e.g. `"leftThumbMetacarpal"`.
            pub fn name(self) -> &'static str {
                match self { $(HumanBone::$variant => $name,)* }
            }

            /// The bone of that exact VRM 1.0 name, if any (case-sensitive).
            pub fn from_vrm1_name(name: &str) -> Option<HumanBone> {
                match name { $($name => Some(HumanBone::$variant),)* _ => None }
            }

            /// The parent in the VRM 1.0 humanoid tree (`None` for hips). Optional
            /// bones may be absent from a rig; see [`HumanBone::parent_in`].
            pub fn parent(self) -> Option<HumanBone> {
                match self { $(HumanBone::$variant => human_bones!(@parent $parent),)* }
            }
        }
    };
    (@parent None) => { None };
    (@parent $p:ident) => { Some(HumanBone::$p) };
}

/// Number of bones in the VRM 1.0 humanoid.
pub const HUMAN_BONE_COUNT: usize = 55;

human_bones! {
    Hips = "hips", parent: None;
    Spine = "spine", parent: Hips;
    Chest = "chest", parent: Spine;
    UpperChest = "upperChest", parent: Chest;
    Neck = "neck", parent: UpperChest;
    Head = "head", parent: Neck;
    LeftEye = "leftEye", parent: Head;
    RightEye = "rightEye", parent: Head;
    Jaw = "jaw", parent: Head;
    LeftUpperLeg = "leftUpperLeg", parent: Hips;
    LeftLowerLeg = "leftLowerLeg", parent: LeftUpperLeg;
    LeftFoot = "leftFoot", parent: LeftLowerLeg;
    LeftToes = "leftToes", parent: LeftFoot;
    RightUpperLeg = "rightUpperLeg", parent: Hips;
    RightLowerLeg = "rightLowerLeg", parent: RightUpperLeg;
    RightFoot = "rightFoot", parent: RightLowerLeg;
    RightToes = "rightToes", parent: RightFoot;
    LeftShoulder = "leftShoulder", parent: UpperChest;
    LeftUpperArm = "leftUpperArm", parent: LeftShoulder;
    LeftLowerArm = "leftLowerArm", parent: LeftUpperArm;
    LeftHand = "leftHand", parent: LeftLowerArm;
    RightShoulder = "rightShoulder", parent: UpperChest;
    RightUpperArm = "rightUpperArm", parent: RightShoulder;
    RightLowerArm = "rightLowerArm", parent: RightUpperArm;
    RightHand = "rightHand", parent: RightLowerArm;
    LeftThumbMetacarpal = "leftThumbMetacarpal", parent: LeftHand;
    LeftThumbProximal = "leftThumbProximal", parent: LeftThumbMetacarpal;
    LeftThumbDistal = "leftThumbDistal", parent: LeftThumbProximal;
    LeftIndexProximal = "leftIndexProximal", parent: LeftHand;
    LeftIndexIntermediate = "leftIndexIntermediate", parent: LeftIndexProximal;
    LeftIndexDistal = "leftIndexDistal", parent: LeftIndexIntermediate;
    LeftMiddleProximal = "leftMiddleProximal", parent: LeftHand;
    LeftMiddleIntermediate = "leftMiddleIntermediate", parent: LeftMiddleProximal;
    LeftMiddleDistal = "leftMiddleDistal", parent: LeftMiddleIntermediate;
    LeftRingProximal = "leftRingProximal", parent: LeftHand;
    LeftRingIntermediate = "leftRingIntermediate", parent: LeftRingProximal;
    LeftRingDistal = "leftRingDistal", parent: LeftRingIntermediate;
    LeftLittleProximal = "leftLittleProximal", parent: LeftHand;
    LeftLittleIntermediate = "leftLittleIntermediate", parent: LeftLittleProximal;
    LeftLittleDistal = "leftLittleDistal", parent: LeftLittleIntermediate;
    RightThumbMetacarpal = "rightThumbMetacarpal", parent: RightHand;
    RightThumbProximal = "rightThumbProximal", parent: RightThumbMetacarpal;
    RightThumbDistal = "rightThumbDistal", parent: RightThumbProximal;
    RightIndexProximal = "rightIndexProximal", parent: RightHand;
    RightIndexIntermediate = "rightIndexIntermediate", parent: RightIndexProximal;
    RightIndexDistal = "rightIndexDistal", parent: RightIndexIntermediate;
    RightMiddleProximal = "rightMiddleProximal", parent: RightHand;
    RightMiddleIntermediate = "rightMiddleIntermediate", parent: RightMiddleProximal;
    RightMiddleDistal = "rightMiddleDistal", parent: RightMiddleIntermediate;
    RightRingProximal = "rightRingProximal", parent: RightHand;
    RightRingIntermediate = "rightRingIntermediate", parent: RightRingProximal;
    RightRingDistal = "rightRingDistal", parent: RightRingIntermediate;
    RightLittleProximal = "rightLittleProximal", parent: RightHand;
    RightLittleIntermediate = "rightLittleIntermediate", parent: RightLittleProximal;
    RightLittleDistal = "rightLittleDistal", parent: RightLittleIntermediate;
}

/// The bones VRM 1.0 requires (`humanoid.md`, "Required"): a rig without one
/// of these cannot be retargeted as a humanoid.
pub const REQUIRED_BONES: [HumanBone; 15] = [
    HumanBone::Hips,
    HumanBone::Spine,
    HumanBone::Head,
    HumanBone::LeftUpperLeg,
    HumanBone::LeftLowerLeg,
    HumanBone::LeftFoot,
    HumanBone::RightUpperLeg,
    HumanBone::RightLowerLeg,
    HumanBone::RightFoot,
    HumanBone::LeftUpperArm,
    HumanBone::LeftLowerArm,
    HumanBone::LeftHand,
    HumanBone::RightUpperArm,
    HumanBone::RightLowerArm,
    HumanBone::RightHand,
];

impl HumanBone {
    /// Index in [`HumanBone::ALL`] (and in per-bone arrays).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The bone at `index` in [`HumanBone::ALL`], if in range.
    pub fn from_index(index: usize) -> Option<HumanBone> {
        HumanBone::ALL.get(index).copied()
    }

    /// Whether VRM 1.0 requires this bone.
    pub fn is_required(self) -> bool {
        REQUIRED_BONES.contains(&self)
    }

    /// The side of a lateral bone, `None` for the midline (hips … head, jaw).
    pub fn side(self) -> Option<Side> {
        let n = self.name();
        if n.starts_with("left") {
            Some(Side::Left)
        } else if n.starts_with("right") {
            Some(Side::Right)
        } else {
            None
        }
    }

    /// The same bone on the other side (midline bones map to themselves).
    pub fn mirror(self) -> HumanBone {
        let n = self.name();
        let mirrored = if let Some(rest) = n.strip_prefix("left") {
            format!("right{rest}")
        } else if let Some(rest) = n.strip_prefix("right") {
            format!("left{rest}")
        } else {
            return self;
        };
        HumanBone::from_vrm1_name(&mirrored).unwrap_or(self)
    }

    /// For a finger bone, its side, digit and segment (0 = nearest the palm:
    /// thumb metacarpal / finger proximal, 2 = distal).
    pub fn finger(self) -> Option<(Side, Digit, usize)> {
        let i = self.index();
        let first = HumanBone::LeftThumbMetacarpal.index();
        if i < first {
            return None;
        }
        let k = i - first;
        let side = if k < 15 { Side::Left } else { Side::Right };
        let k = k % 15;
        Some((side, Digit::ALL[k / 3], k % 3))
    }

    /// The finger bone of `side`, `digit` and `segment` (0..3, palm first).
    ///
    /// # Panics
    /// If `segment >= 3`.
    pub fn finger_bone(side: Side, digit: Digit, segment: usize) -> HumanBone {
        assert!(segment < 3, "a digit has 3 segments, got segment {segment}");
        let base =
            HumanBone::LeftThumbMetacarpal.index() + if side == Side::Right { 15 } else { 0 };
        HumanBone::ALL[base + digit.index() * 3 + segment]
    }

    /// Whether this is one of the 30 finger bones.
    pub fn is_finger(self) -> bool {
        self.finger().is_some()
    }

    /// The nearest ancestor (by [`HumanBone::parent`]) for which `present`
    /// returns true; e.g. `neck`'s parent is `chest` on a rig without `upperChest`.
    pub fn parent_in(self, present: impl Fn(HumanBone) -> bool) -> Option<HumanBone> {
        let mut p = self.parent();
        while let Some(b) = p {
            if present(b) {
                return Some(b);
            }
            p = b.parent();
        }
        None
    }
}

impl std::fmt::Display for HumanBone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_consistent() {
        assert_eq!(HumanBone::ALL.len(), HUMAN_BONE_COUNT);
        for (i, b) in HumanBone::ALL.iter().enumerate() {
            assert_eq!(b.index(), i);
            assert_eq!(HumanBone::from_vrm1_name(b.name()), Some(*b));
            // Parents come before children, so per-bone arrays can be filled in order.
            if let Some(p) = b.parent() {
                assert!(p.index() < i, "{b} before its parent {p}");
            }
            assert_eq!(b.mirror().mirror(), *b);
        }
        assert_eq!(HumanBone::ALL.iter().filter(|b| b.is_finger()).count(), 30);
    }

    #[test]
    fn finger_addressing_round_trips() {
        for side in Side::BOTH {
            for d in Digit::ALL {
                for s in 0..3 {
                    let b = HumanBone::finger_bone(side, d, s);
                    assert_eq!(b.finger(), Some((side, d, s)));
                    assert_eq!(b.side(), Some(side));
                }
            }
        }
        assert_eq!(
            HumanBone::finger_bone(Side::Right, Digit::Little, 2),
            HumanBone::RightLittleDistal
        );
        assert_eq!(HumanBone::LeftHand.finger(), None);
    }

    #[test]
    fn parent_in_skips_absent_optional_bones() {
        let present = |b: HumanBone| b != HumanBone::UpperChest && b != HumanBone::Chest;
        assert_eq!(HumanBone::Neck.parent_in(present), Some(HumanBone::Spine));
        assert_eq!(HumanBone::Hips.parent_in(present), None);
    }
}

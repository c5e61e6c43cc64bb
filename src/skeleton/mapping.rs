//! Mapping any source skeleton onto the VRM 1.0 humanoid bone set.
//!
//! The result type lives here; the mapping itself is built on topology first
//! and names as hints (see the module's functions).

use serde::{Deserialize, Serialize};

use super::humanoid::{HumanBone, Side};

/// Which skeleton joint plays each humanoid bone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanoidMap {
    /// For each bone of [`HumanBone::ALL`] (length [`super::HUMAN_BONE_COUNT`]), the
    /// joint index, if the rig has it.
    pub joint_of: Vec<Option<usize>>,
    /// Confidence in 0..=1 that the mapping is right (1: declared by the file
    /// or fully consistent topology and names).
    pub confidence: f32,
    /// Joints that no humanoid bone uses (twist bones, accessories, end sites…).
    pub unmapped: Vec<usize>,
    /// Human bones the rig lacks (optional ones included).
    pub missing: Vec<HumanBone>,
    /// Human-readable notes on choices made (ambiguous names, overrides used…).
    pub notes: Vec<String>,
}

impl HumanoidMap {
    /// The joint of `bone`, if mapped.
    pub fn joint(&self, bone: HumanBone) -> Option<usize> {
        self.joint_of.get(bone.index()).copied().flatten()
    }

    /// Whether `bone` is mapped.
    pub fn has(&self, bone: HumanBone) -> bool {
        self.joint(bone).is_some()
    }

    /// The human bone a joint plays, if any.
    pub fn bone_of_joint(&self, joint: usize) -> Option<HumanBone> {
        HumanBone::ALL.iter().copied().find(|b| self.joint(*b) == Some(joint))
    }

    /// Digits present on `side` (a digit counts when at least its first two
    /// segments are mapped; a merged-finger rig maps one digit).
    pub fn digits(&self, side: Side) -> Vec<super::humanoid::Digit> {
        super::humanoid::Digit::ALL
            .iter()
            .copied()
            .filter(|&d| (0..2).all(|s| self.has(HumanBone::finger_bone(side, d, s))))
            .collect()
    }
}

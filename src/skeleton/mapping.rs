//! Mapping any source skeleton onto the VRM 1.0 humanoid bone set.
//!
//! The result type lives here; [`map_humanoid`] builds it from topology
//! first, names as hints (rules in [`topology`]'s documentation), then file
//! hints (VRM declarations) and user [`MapOverrides`].

mod overrides;
pub mod topology;

pub use overrides::MapOverrides;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::humanoid::{HumanBone, Side};
use super::names::{self, Part};
use super::rig::Skeleton;
use crate::error::{Error, Result};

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

/// Maps `skeleton` onto the VRM 1.0 humanoid.
///
/// Order of authority: `overrides` (user) > `hints` (bone → joint index
/// declared by the file, e.g. a VRM `humanoid`; trusted, confidence 1, but
/// checked: out-of-range or doubly used joints are errors, hints that break
/// the humanoid ancestry or sides are noted and lower the confidence) >
/// topology (see [`topology`]) with names as tie-breakers.
///
/// Invariant to rotating the rig about +Y, to uniform scale and to renaming
/// joints, except where names break ties (facing of a toeless rig, which
/// digits a three-finger hand has).
///
/// Errors (kind `Invalid`) when a required bone ([`super::REQUIRED_BONES`])
/// cannot be found, naming every missing one, or when a hint or override is
/// inconsistent with the skeleton (naming the bone or joint).
pub fn map_humanoid(skeleton: &Skeleton, hints: &[(HumanBone, usize)], overrides: Option<&MapOverrides>) -> Result<HumanoidMap> {
    let n = skeleton.len();
    let pos = skeleton.rest_positions();
    let mut children = vec![Vec::new(); n];
    for (i, p) in skeleton.parents.iter().enumerate() {
        if let Some(p) = *p {
            children[p].push(i);
        }
    }
    let mut active = vec![true; n];
    let mut notes = Vec::new();
    if let Some(o) = overrides {
        for name in &o.ignore {
            let j = skeleton.find(name).ok_or_else(|| {
                Error::invalid("mapping overrides key 'ignore'", format!("no joint named '{name}' in the skeleton"))
            })?;
            for k in 0..n {
                if skeleton.is_ancestor(j, k) {
                    active[k] = false;
                }
            }
            notes.push(format!("joint '{name}' and its subtree ignored (override)"));
        }
    }
    let (lo, hi) = (0..n)
        .filter(|&i| active[i])
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), i| (lo.min(pos[i].y), hi.max(pos[i].y)));
    let h = if hi > lo { hi - lo } else { 1.0 };
    let hints_n: Vec<names::NameHint> = skeleton.names.iter().map(|s| names::hint(s)).collect();
    let geo = topology::Geo { pos: pos.clone(), children, active: active.clone(), hints: hints_n.clone(), h };
    let found = topology::search(&geo);
    let mut joint_of = found.joint_of;
    let mut confidence = found.confidence;
    notes.extend(found.notes);

    // Names agreeing or not with the topology.
    let mut disagree = Vec::new();
    for b in HumanBone::ALL {
        let Some(j) = joint_of[b.index()] else { continue };
        let hn = &hints_n[j];
        if let (Some(s), Some(bs)) = (hn.side, b.side()) {
            if s != bs {
                disagree.push(format!("'{}' ({b}: side)", skeleton.names[j]));
                continue;
            }
        }
        if let Some(p) = hn.part {
            if !part_fits(p, b) {
                disagree.push(format!("'{}' ({b})", skeleton.names[j]));
            }
        }
    }
    if !disagree.is_empty() {
        confidence *= 0.97f32.powi(disagree.len() as i32).max(0.5);
        notes.push(format!("names that disagree with the topology (topology kept): {}", disagree.join(", ")));
    }

    // File hints.
    if !hints.is_empty() {
        let mut used: Vec<Option<HumanBone>> = vec![None; n];
        for &(b, j) in hints {
            if j >= n {
                return Err(Error::invalid(
                    format!("humanoid hint '{b}'"),
                    format!("joint index {j} out of range (skeleton has {n} joints)"),
                ));
            }
            if let Some(other) = used[j] {
                if other != b {
                    return Err(Error::invalid(
                        format!("humanoid hint '{b}'"),
                        format!("joint {j} '{}' is already declared as '{other}'", skeleton.names[j]),
                    ));
                }
            }
            used[j] = Some(b);
        }
        let mut differ = 0;
        for &(b, j) in hints {
            if joint_of[b.index()].is_some_and(|t| t != j) {
                differ += 1;
            }
            for slot in joint_of.iter_mut() {
                if *slot == Some(j) {
                    *slot = None;
                }
            }
            joint_of[b.index()] = Some(j);
        }
        let hinted = |b: HumanBone| hints.iter().any(|&(h, _)| h == b);
        let mut broken = Vec::new();
        for &(b, j) in hints {
            if let Some(p) = b.parent_in(|x| hinted(x)) {
                let pj = joint_of[p.index()].unwrap_or(j);
                if !skeleton.is_ancestor(pj, j) || pj == j {
                    broken.push(format!("{b} is not below {p}"));
                }
            }
        }
        if let (Some(l), Some(r)) = (joint_of[HumanBone::LeftUpperArm.index()], joint_of[HumanBone::RightUpperArm.index()]) {
            let left_axis = Vec3::Y.cross(found.facing);
            if (pos[l] - pos[r]).dot(left_axis) < 0.0 {
                broken.push("declared left and right arms are mirrored relative to the rig's facing".into());
            }
        }
        let all_required = super::REQUIRED_BONES.iter().all(|b| hinted(*b));
        confidence = if all_required { 1.0 } else { confidence };
        if differ > 0 {
            notes.push(format!("{differ} declared bones differ from the topology's choice (declaration kept)"));
        }
        if !broken.is_empty() {
            confidence *= 0.8;
            notes.push(format!("declared bones inconsistent: {}", broken.join("; ")));
        }
    }

    // User overrides.
    if let Some(o) = overrides {
        for (&b, joint) in &o.bones {
            let j = match joint {
                None => None,
                Some(name) => Some(skeleton.find(name).ok_or_else(|| {
                    Error::invalid(format!("mapping overrides key '{b}'"), format!("no joint named '{name}' in the skeleton"))
                })?),
            };
            if let Some(j) = j {
                for slot in joint_of.iter_mut() {
                    if *slot == Some(j) {
                        *slot = None;
                    }
                }
            }
            joint_of[b.index()] = j;
            notes.push(format!("{b} set by override"));
        }
    }

    let missing: Vec<HumanBone> = HumanBone::ALL.iter().copied().filter(|b| joint_of[b.index()].is_none()).collect();
    let required_missing: Vec<&str> = missing.iter().filter(|b| b.is_required()).map(|b| b.name()).collect();
    if !required_missing.is_empty() {
        let mut msg = format!("required humanoid bones not found: {}", required_missing.join(", "));
        if !notes.is_empty() {
            msg.push_str(&format!(" ({})", notes.join("; ")));
        }
        msg.push_str("; map them with overrides, e.g. {\"leftFoot\": \"<joint name>\"}");
        return Err(Error::invalid("humanoid mapping", msg));
    }
    let mut is_mapped = vec![false; n];
    for j in joint_of.iter().flatten() {
        is_mapped[*j] = true;
    }
    let unmapped = (0..n).filter(|&j| !is_mapped[j]).collect();
    Ok(HumanoidMap { joint_of, confidence: confidence.clamp(0.0, 1.0), unmapped, missing, notes })
}

/// Whether a name's part is compatible with the bone it was mapped to.
fn part_fits(p: Part, b: HumanBone) -> bool {
    use HumanBone as H;
    let n = b.name();
    match p {
        Part::Hips => b == H::Hips || b == H::Spine,
        Part::Spine => matches!(b, H::Spine | H::Chest | H::UpperChest | H::Hips),
        Part::Chest | Part::UpperChest => matches!(b, H::Spine | H::Chest | H::UpperChest),
        Part::Neck => b == H::Neck || b == H::UpperChest,
        Part::Head => b == H::Head,
        Part::Eye => n.ends_with("Eye"),
        Part::Jaw => b == H::Jaw,
        Part::Clavicle => n.ends_with("Shoulder"),
        Part::ShoulderOrUpperArm => n.ends_with("Shoulder") || n.ends_with("UpperArm"),
        Part::UpperArm => n.ends_with("UpperArm"),
        Part::LowerArm => n.ends_with("LowerArm"),
        Part::Hand => n.ends_with("Hand"),
        Part::UpperLeg => n.ends_with("UpperLeg"),
        Part::LowerLeg => n.ends_with("LowerLeg"),
        Part::Foot => n.ends_with("Foot"),
        Part::Toes => n.ends_with("Toes"),
        Part::Digit(d) => b.finger().is_some_and(|(_, bd, _)| bd == d),
    }
}

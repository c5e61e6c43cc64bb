//! Which bones a map must have: required bones judged per present chain, so
//! that partial-body takes (upper body only, legs only, arms without hands)
//! and rigs without a head map what they carry.
//!
//! The chains are the trunk (hips, spine), each arm (upper arm, lower arm,
//! hand) and each leg (upper leg, lower leg, foot). The rule:
//! - the hips is always required, and at least one arm or leg chain must be
//!   present (a chain is present when any of its bones is mapped);
//! - in a present limb chain every bone is required, except the bones after
//!   one whose joint has no further joint below it in the file (nubs and
//!   helpers aside): the file's chain stops there (a forearm ending in an End
//!   Site has no hand to find);
//! - the spine is required when anything above the hips (an arm, the neck
//!   or the head) is mapped;
//! - the head is never required: a mech without a head, or a take that does
//!   not carry one, maps with the head absent, as a missing digit is.
//!
//! A full-body rig has every bone of [`crate::skeleton::REQUIRED_BONES`]:
//! see [`super::HumanoidMap::is_full_body`].

use crate::skeleton::humanoid::HumanBone as H;
use crate::skeleton::HumanBone;

/// The limb chains, root first.
pub const LIMB_CHAINS: [[HumanBone; 3]; 4] = [
    [H::LeftUpperArm, H::LeftLowerArm, H::LeftHand],
    [H::RightUpperArm, H::RightLowerArm, H::RightHand],
    [H::LeftUpperLeg, H::LeftLowerLeg, H::LeftFoot],
    [H::RightUpperLeg, H::RightLowerLeg, H::RightFoot],
];

/// Required bones missing from `joint_of` (indexed as [`HumanBone::ALL`])
/// by the rule of the module docs. `continues(j)` says whether the file's
/// chain goes on below joint `j`. Empty when the map is usable.
pub fn missing_required(
    joint_of: &[Option<usize>],
    continues: impl Fn(usize) -> bool,
) -> Vec<HumanBone> {
    let j = |b: HumanBone| joint_of[b.index()];
    let mut out = Vec::new();
    if j(H::Hips).is_none() {
        out.push(H::Hips);
    }
    let mut any_limb = false;
    for chain in LIMB_CHAINS {
        if chain.iter().all(|&b| j(b).is_none()) {
            continue;
        }
        any_limb = true;
        let mut prev: Option<usize> = None;
        for (k, &b) in chain.iter().enumerate() {
            match j(b) {
                Some(x) => prev = Some(x),
                None if k > 0 && prev.is_some_and(|p| !continues(p)) => break,
                None => {
                    out.push(b);
                    prev = None;
                }
            }
        }
    }
    if !any_limb {
        out.extend(LIMB_CHAINS.iter().flatten().copied());
    }
    let above_hips = [H::LeftUpperArm, H::RightUpperArm, H::Neck, H::Head]
        .iter()
        .any(|&b| j(b).is_some());
    if j(H::Spine).is_none() && (above_hips || !any_limb) {
        out.push(H::Spine);
    }
    out.sort_by_key(|b| b.index());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full() -> Vec<Option<usize>> {
        // Every required bone on its own joint (indices are arbitrary).
        let mut v = vec![None; HumanBone::ALL.len()];
        for (k, b) in crate::skeleton::REQUIRED_BONES.iter().enumerate() {
            v[b.index()] = Some(k);
        }
        v
    }

    #[test]
    fn a_full_body_misses_nothing_and_the_head_is_optional() {
        let mut m = full();
        assert!(missing_required(&m, |_| true).is_empty());
        m[H::Head.index()] = None;
        assert!(missing_required(&m, |_| true).is_empty());
    }

    #[test]
    fn absent_chains_are_not_required_but_a_broken_chain_is() {
        // Legs only: hips and two legs.
        let mut m = vec![None; HumanBone::ALL.len()];
        m[H::Hips.index()] = Some(0);
        for (k, b) in LIMB_CHAINS[2].iter().chain(&LIMB_CHAINS[3]).enumerate() {
            m[b.index()] = Some(k + 1);
        }
        assert!(missing_required(&m, |_| true).is_empty());
        // A leg without its lower leg while the upper leg goes on: missing.
        m[H::LeftLowerLeg.index()] = None;
        assert_eq!(missing_required(&m, |_| true), vec![H::LeftLowerLeg]);
        // A foot after a lower leg whose chain ends in the file: not required.
        m[H::LeftLowerLeg.index()] = Some(2);
        m[H::LeftFoot.index()] = None;
        assert_eq!(missing_required(&m, |_| true), vec![H::LeftFoot]);
        assert!(missing_required(&m, |j| j != 2).is_empty());
        // Arms need the spine.
        m[H::LeftUpperArm.index()] = Some(10);
        m[H::LeftLowerArm.index()] = Some(11);
        assert_eq!(missing_required(&m, |j| j != 2 && j != 11), vec![H::Spine]);
    }

    #[test]
    fn hips_alone_is_not_a_humanoid() {
        let mut m = vec![None; HumanBone::ALL.len()];
        m[H::Hips.index()] = Some(0);
        let miss = missing_required(&m, |_| true);
        assert!(
            miss.contains(&H::LeftHand) && miss.contains(&H::Spine),
            "{miss:?}"
        );
    }
}

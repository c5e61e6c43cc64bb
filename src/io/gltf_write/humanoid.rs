//! Checks a humanoid (bone → joint list) against the VRM 1.0 rules before it
//! is written (`VRMC_vrm-1.0/humanoid.md`): bones unique, required bones
//! present, `upperChest` only with `chest`, a finger's outer segments only
//! with the inner ones, and every bone's joint strictly below the joint of
//! its humanoid parent (non-humanoid joints in between are allowed).

use crate::error::{Error, Result};
use crate::skeleton::{HumanBone, Skeleton, REQUIRED_BONES};

/// Checks `bones` (each bone at most once) on `skeleton`; `what` names the
/// humanoid in error contexts (`"VRM humanoid"`, `"VRMA humanoid"`).
/// Returns the joint of each bone, indexed by [`HumanBone::index`].
pub(crate) fn check_humanoid(
    what: &str,
    bones: &[(HumanBone, usize)],
    skeleton: &Skeleton,
) -> Result<Vec<Option<usize>>> {
    let n = skeleton.len();
    let mut joint_of = vec![None; HumanBone::ALL.len()];
    let mut bone_of_joint: Vec<Option<HumanBone>> = vec![None; n];
    for &(bone, j) in bones {
        let ctx = || format!("{what} bone '{}'", bone.name());
        if j >= n {
            return Err(Error::invalid(
                ctx(),
                format!("joint {j} out of range ({n} joints)"),
            ));
        }
        if joint_of[bone.index()].is_some() {
            return Err(Error::invalid(ctx(), "is listed twice"));
        }
        if let Some(other) = bone_of_joint[j].replace(bone) {
            return Err(Error::invalid(
                ctx(),
                format!(
                    "joint {j} '{}' is already '{}'",
                    skeleton.names[j],
                    other.name()
                ),
            ));
        }
        joint_of[bone.index()] = Some(j);
    }
    let missing: Vec<&str> = REQUIRED_BONES
        .iter()
        .filter(|b| joint_of[b.index()].is_none())
        .map(|b| b.name())
        .collect();
    if !missing.is_empty() {
        return Err(Error::invalid(
            what,
            format!("required bones missing: {}", missing.join(", ")),
        ));
    }
    for &(bone, _) in bones {
        let ctx = || format!("{what} bone '{}'", bone.name());
        // Bones whose humanoid parent must itself be present.
        let needs = match (bone, bone.finger()) {
            (HumanBone::UpperChest, _) => Some(HumanBone::Chest),
            (_, Some((_, _, s))) if s > 0 => bone.parent(),
            _ => None,
        };
        if let Some(p) = needs {
            if joint_of[p.index()].is_none() {
                return Err(Error::invalid(
                    ctx(),
                    format!("needs '{}', which is not mapped", p.name()),
                ));
            }
        }
    }
    for &(bone, j) in bones {
        let ctx = || format!("{what} bone '{}'", bone.name());
        if let Some(p) = bone.parent_in(|b| joint_of[b.index()].is_some()) {
            let pj = joint_of[p.index()].unwrap_or(0); // present by parent_in
            if pj == j || !skeleton.is_ancestor(pj, j) {
                return Err(Error::invalid(
                    ctx(),
                    format!(
                        "joint {j} '{}' is not below its parent bone '{}' (joint {pj} '{}')",
                        skeleton.names[j],
                        p.name(),
                        skeleton.names[pj]
                    ),
                ));
            }
        }
    }
    Ok(joint_of)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Transform;

    /// A chain of 17 joints; bone k of `order` on joint k.
    fn chain(order: &[HumanBone]) -> (Skeleton, Vec<(HumanBone, usize)>) {
        let n = order.len();
        let s = Skeleton::new(
            (0..n).map(|i| format!("j{i}")).collect(),
            (0..n).map(|i| i.checked_sub(1)).collect(),
            vec![Transform::IDENTITY; n],
        )
        .unwrap();
        (s, order.iter().copied().zip(0..).collect())
    }

    #[test]
    fn a_chain_in_tree_order_passes_and_a_swap_fails() {
        // On a single chain every bone is below all earlier ones, so the
        // table order (parents first) passes.
        let (s, bones) = chain(&REQUIRED_BONES);
        assert!(check_humanoid("h", &bones, &s).is_ok());
        // Swapping hips and spine puts spine above its parent.
        let mut order = REQUIRED_BONES.to_vec();
        order.swap(0, 1);
        let (s, bones) = chain(&order);
        let e = check_humanoid("h", &bones, &s).unwrap_err().to_string();
        assert!(
            e.contains("'spine'") && e.contains("not below its parent bone 'hips'"),
            "{e}"
        );
    }

    #[test]
    fn upper_chest_needs_chest_and_distal_needs_intermediate() {
        let mut order = REQUIRED_BONES.to_vec();
        order.push(HumanBone::UpperChest);
        let (s, bones) = chain(&order);
        assert!(check_humanoid("h", &bones, &s)
            .unwrap_err()
            .to_string()
            .contains("needs 'chest'"));
        let mut order = REQUIRED_BONES.to_vec();
        order.extend([HumanBone::LeftIndexProximal, HumanBone::LeftIndexDistal]);
        let (s, bones) = chain(&order);
        assert!(check_humanoid("h", &bones, &s)
            .unwrap_err()
            .to_string()
            .contains("needs 'leftIndexIntermediate'"));
    }

    #[test]
    fn twice_and_out_of_range_fail() {
        let (s, mut bones) = chain(&REQUIRED_BONES);
        bones.push((HumanBone::Hips, 3));
        assert!(check_humanoid("h", &bones, &s)
            .unwrap_err()
            .to_string()
            .contains("twice"));
        let (s, mut bones) = chain(&REQUIRED_BONES);
        bones[2].1 = 40;
        assert!(check_humanoid("h", &bones, &s)
            .unwrap_err()
            .to_string()
            .contains("out of range"));
    }
}

//! Mapping any source skeleton onto the VRM 1.0 humanoid bone set.
//!
//! The result type lives here; [`map_humanoid`] builds it from topology
//! first, names as hints (rules in [`topology`]'s documentation), then file
//! hints (VRM declarations) and user [`MapOverrides`].

mod by_name;
pub mod chains;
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
        HumanBone::ALL
            .iter()
            .copied()
            .find(|b| self.joint(*b) == Some(joint))
    }

    /// Mapped bones whose joint is not below the joint of their nearest
    /// mapped humanoid parent: the VRM hierarchy rule fails there. Real rigs
    /// do this (Quaternius IK-style feet parented to the floor root, legs
    /// hanging off a floor-level root beside the hips). Rest normalisation
    /// and the solver work on joint indices and world transforms, so such a
    /// map is usable, but on a *target* rig posing the parent does not move
    /// the detached joint (e.g. a detached foot stays where its own parent
    /// puts it). Empty for well-formed rigs.
    pub fn detached_bones(&self, skeleton: &Skeleton) -> Vec<HumanBone> {
        HumanBone::ALL
            .iter()
            .copied()
            .filter(|&b| {
                let Some(j) = self.joint(b) else { return false };
                let Some(p) = b.parent_in(|x| self.has(x)) else {
                    return false;
                };
                self.joint(p)
                    .is_some_and(|pj| pj == j || !skeleton.is_ancestor(pj, j))
            })
            .collect()
    }

    /// Whether every bone of [`super::REQUIRED_BONES`] is mapped: a full
    /// body. A map may lack some ([`chains`]: partial-body takes, rigs
    /// without a head); an avatar needs a full body.
    pub fn is_full_body(&self) -> bool {
        required_found(&self.joint_of)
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
/// the humanoid ancestry or sides are noted and lower the confidence; sides
/// are checked against the facing the search found from toes or side names,
/// never against an assumed one, since VRM 0.x rigs face −Z) >
/// topology (see [`topology`]) with names as tie-breakers.
///
/// Invariant to rotating the rig about +Y, to uniform scale and to renaming
/// joints, except where names break ties (facing of a toeless rig, which
/// digits a three-finger hand has).
///
/// Up axis: rigs are expected +Y up. As a safety net, when no humanoid is
/// found with +Y up the search is retried with +Z, −Z, +X, −X and −Y as up;
/// the first that finds every required bone is kept, the confidence halved
/// and a note says which axis was used (facing, heights and
/// [`super::rest`] still assume +Y up: re-orient such a skeleton).
///
/// Hierarchy: a rig whose legs or feet are not below the hips / lower legs
/// (see [`topology`]'s fallbacks) is still mapped, with a note and a lower
/// confidence; [`HumanoidMap::detached_bones`] lists such bones.
///
/// Required bones are judged per present chain ([`chains`]): a partial-body
/// take (upper body, legs only, arms without hands) or a rig without a head
/// maps what it carries. When the joint names follow one convention
/// completely and consistently ([`by_name`]), they are trusted over the
/// topology.
///
/// Errors (kind `Invalid`) when a required bone ([`chains::missing_required`])
/// cannot be found, naming every missing one, or when a hint or override is
/// inconsistent with the skeleton (naming the bone or joint).
pub fn map_humanoid(
    skeleton: &Skeleton,
    hints: &[(HumanBone, usize)],
    overrides: Option<&MapOverrides>,
) -> Result<HumanoidMap> {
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
                Error::invalid(
                    "mapping overrides key 'ignore'",
                    format!("no joint named '{name}' in the skeleton"),
                )
            })?;
            for k in 0..n {
                if skeleton.is_ancestor(j, k) {
                    active[k] = false;
                }
            }
            notes.push(format!("joint '{name}' and its subtree ignored (override)"));
        }
    }
    let hints_n: Vec<names::NameHint> = skeleton.names.iter().map(|s| names::hint(s)).collect();
    // Joints added at rest to complete a partial body are declared by hints
    // (see `complete`): the search leaves them out, so the file's joints map
    // as they do without them.
    for (j, name) in skeleton.names.iter().enumerate() {
        if super::complete::is_synthesized(name) {
            active[j] = false;
        }
    }
    // Control and IK nodes (IK targets, poles, controls) are left out with
    // their subtree, unless a body bone hangs below one (a `Root_ctrl` above
    // the hips is looked through, as a helper).
    let mut controls = 0;
    for j in 0..n {
        if !hints_n[j].control || !active[j] {
            continue;
        }
        let body_below = (0..n).any(|k| {
            k != j
                && skeleton.is_ancestor(j, k)
                && !hints_n[k].control
                && !hints_n[k].nub
                && hints_n[k].part.is_some()
        });
        if !body_below {
            for k in 0..n {
                if skeleton.is_ancestor(j, k) {
                    active[k] = false;
                }
            }
            controls += 1;
        }
    }
    if controls > 0 {
        notes.push(format!(
            "{controls} control or IK joints (IK targets, poles, controls) left out with their subtrees"
        ));
    }
    let (lo, hi) = (0..n)
        .filter(|&i| active[i])
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), i| {
            (lo.min(pos[i].y), hi.max(pos[i].y))
        });
    let h = if hi > lo { hi - lo } else { 1.0 };
    let geo = topology::Geo {
        pos: pos.clone(),
        children,
        active: active.clone(),
        hints: hints_n.clone(),
        h,
    };
    let mut up = Vec3::Y;
    let mut name_why = None;
    let mut found = match by_name::search(&geo, &skeleton.parents) {
        by_name::ByName::Complete(named) => {
            let topo = topology::search(&geo);
            trust_names(named, &topo, skeleton)
        }
        by_name::ByName::Incomplete(why) => {
            name_why = Some(why);
            topology::search(&geo)
        }
    };
    // Up-axis safety net: a rig left Z-up (or lying on another axis) has no
    // downward leg chains with +Y up. Retry with each other axis as up; the
    // first that finds every required bone is kept, with a note.
    if !required_found(&found.joint_of) {
        for (axis, label) in [
            (Vec3::Z, "+Z"),
            (Vec3::NEG_Z, "-Z"),
            (Vec3::X, "+X"),
            (Vec3::NEG_X, "-X"),
            (Vec3::NEG_Y, "-Y"),
        ] {
            let up_from = glam::Quat::from_rotation_arc(axis, Vec3::Y);
            let mut alt_geo = topology::Geo {
                pos: pos.iter().map(|&p| up_from * p).collect(),
                children: geo.children.clone(),
                active: active.clone(),
                hints: hints_n.clone(),
                h: 1.0,
            };
            let (lo, hi) = alt_geo
                .pos
                .iter()
                .zip(&active)
                .filter(|(_, &a)| a)
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), (p, _)| {
                    (lo.min(p.y), hi.max(p.y))
                });
            alt_geo.h = if hi > lo { hi - lo } else { 1.0 };
            let alt = topology::search(&alt_geo);
            if required_found(&alt.joint_of) {
                found = alt;
                found.facing = up_from.inverse() * found.facing;
                found.confidence *= 0.5;
                found.notes.insert(
                    0,
                    format!(
                        "the rig's up axis is {label}, not +Y (no humanoid found with +Y up): mapped with {label} as up; \
                         facing, heights and rest normalisation assume +Y up, so re-orient the skeleton"
                    ),
                );
                up = axis;
                break;
            }
        }
    }
    let mut joint_of = found.joint_of;
    let mut confidence = found.confidence;
    let found_notes: Vec<String> = found
        .notes
        .iter()
        .map(|n| name_joints(n, skeleton))
        .collect();
    if hints.is_empty() {
        notes.extend(found_notes);
    } else {
        // With declared bones the search only checks them: say its notes are its own.
        notes.extend(
            found_notes
                .into_iter()
                .map(|n| format!("automatic search: {n}")),
        );
    }

    // Names agreeing or not with the topology.
    let mut disagree = Vec::new();
    for b in HumanBone::ALL {
        let Some(j) = joint_of[b.index()] else {
            continue;
        };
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
        notes.push(format!(
            "names that disagree with the topology (topology kept): {}",
            disagree.join(", ")
        ));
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
                        format!(
                            "joint {j} '{}' is already declared as '{other}'",
                            skeleton.names[j]
                        ),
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
            if let Some(p) = b.parent_in(hinted) {
                let pj = joint_of[p.index()].unwrap_or(j);
                if !skeleton.is_ancestor(pj, j) || pj == j {
                    broken.push(format!("{b} is not below {p}"));
                }
            }
        }
        // Only against a facing the topology had evidence for (toes, side
        // names): an assumed facing would flag correct VRM 0.x rigs (−Z).
        let arms = (
            joint_of[HumanBone::LeftUpperArm.index()],
            joint_of[HumanBone::RightUpperArm.index()],
        );
        if let (Some(l), Some(r), true) = (arms.0, arms.1, found.facing_known) {
            let left_axis = up.cross(found.facing);
            if (pos[l] - pos[r]).dot(left_axis) < 0.0 {
                broken.push(
                    "declared left and right arms are mirrored relative to the rig's facing".into(),
                );
            }
        }
        let all_required = super::REQUIRED_BONES.iter().all(|b| hinted(*b));
        confidence = if all_required { 1.0 } else { confidence };
        if differ > 0 {
            notes.push(format!(
                "{differ} declared bones differ from the topology's choice (declaration kept)"
            ));
        }
        if !broken.is_empty() {
            confidence *= 0.8;
            notes.push(format!(
                "declared bones inconsistent: {}",
                broken.join("; ")
            ));
        }
    }

    // User overrides.
    if let Some(o) = overrides {
        for (&b, joint) in &o.bones {
            let j = match joint {
                None => None,
                Some(name) => Some(skeleton.find(name).ok_or_else(|| {
                    Error::invalid(
                        format!("mapping overrides key '{b}'"),
                        format!("no joint named '{name}' in the skeleton"),
                    )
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

    let missing: Vec<HumanBone> = HumanBone::ALL
        .iter()
        .copied()
        .filter(|b| joint_of[b.index()].is_none())
        .collect();
    let required_missing: Vec<&str> =
        chains::missing_required(&joint_of, |j| by_name::has_limb_below(&geo, j))
            .iter()
            .map(|b| b.name())
            .collect();
    if !required_missing.is_empty() {
        let mut msg = format!(
            "required humanoid bones not found: {}",
            required_missing.join(", ")
        );
        if let Some(why) = name_why {
            notes.push(format!("names not used as the authority: {why}"));
        }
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
    Ok(HumanoidMap {
        joint_of,
        confidence: confidence.clamp(0.0, 1.0),
        unmapped,
        missing,
        notes,
    })
}

/// `note` with each `joint N` followed by the joint's name (`joint 3 'Foot.L'`).
fn name_joints(note: &str, skeleton: &Skeleton) -> String {
    let mut out = String::with_capacity(note.len() + 16);
    let mut rest = note;
    while let Some(at) = rest.find("joint ") {
        let (head, tail) = rest.split_at(at + "joint ".len());
        out.push_str(head);
        let digits = tail.bytes().take_while(u8::is_ascii_digit).count();
        let (num, after) = tail.split_at(digits);
        out.push_str(num);
        if let Some(name) = num
            .parse::<usize>()
            .ok()
            .and_then(|j| skeleton.names.get(j))
        {
            out.push_str(&format!(" '{name}'"));
        }
        rest = after;
    }
    out.push_str(rest);
    out
}

/// The name map `named` (complete, see [`by_name`]) merged with the
/// topology's `topo`: bones the names leave out (unnamed toes, digits,
/// eyes) are taken from the topology when their joint is free and lies
/// below the bone's mapped humanoid parent. A note counts the body bones
/// where names overrode the topology.
fn trust_names(
    mut named: topology::Found,
    topo: &topology::Found,
    skeleton: &Skeleton,
) -> topology::Found {
    let mut differ = Vec::new();
    for b in HumanBone::ALL {
        let (n, t) = (named.joint_of[b.index()], topo.joint_of[b.index()]);
        if n.is_some() && t.is_some() && n != t && b.finger().is_none() {
            differ.push(b.name());
        }
    }
    // Body bones first (a hand the names left open included), then the
    // digits of a hand both agree on.
    for fingers in [false, true] {
        for b in HumanBone::ALL {
            let i = b.index();
            let Some(t) = topo.joint_of[i] else { continue };
            if b.finger().is_some() != fingers
                || named.joint_of[i].is_some()
                || named.joint_of.contains(&Some(t))
            {
                continue;
            }
            let ok = match b.finger() {
                Some((side, _, _)) => {
                    let hand = if side == Side::Left {
                        HumanBone::LeftHand
                    } else {
                        HumanBone::RightHand
                    }
                    .index();
                    named.joint_of[hand].is_some() && named.joint_of[hand] == topo.joint_of[hand]
                }
                None => b
                    .parent_in(|x| named.joint_of[x.index()].is_some())
                    .and_then(|p| named.joint_of[p.index()])
                    .is_some_and(|pj| pj != t && skeleton.is_ancestor(pj, t)),
            };
            if ok {
                named.joint_of[i] = Some(t);
            }
        }
    }
    if !differ.is_empty() {
        named.notes.push(format!(
            "the joint names follow one convention completely: taken over the topology for {}",
            differ.join(", ")
        ));
    }
    named
}

/// Whether every required bone ([`super::REQUIRED_BONES`]) has a joint.
fn required_found(joint_of: &[Option<usize>]) -> bool {
    super::REQUIRED_BONES
        .iter()
        .all(|b| joint_of[b.index()].is_some())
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

/// A minimal T-pose humanoid facing +Z, metres, for closed-form tests: hips
/// at 1.0, spine/chest/neck/head straight up, clavicles 0.15 out then arms
/// along ±X (rotated `arm_down_deg` down about the shoulder), legs straight
/// down 0.1 either side, feet with toes 0.15 forward (+Z). Rest rotations
/// are identity. Joint names are neutral (`j*`) so only topology counts.
#[cfg(test)]
pub(crate) fn stick_figure(arm_down_deg: f32) -> Skeleton {
    use super::rig::Transform;
    let mut names: Vec<String> = Vec::new();
    let mut parents = Vec::new();
    let mut rest = Vec::new();
    let mut add = |parent: Option<usize>, t: Vec3| {
        names.push(format!("j{}", names.len()));
        parents.push(parent);
        rest.push(Transform::from_translation(t));
        names.len() - 1
    };
    let hips = add(None, Vec3::new(0.0, 1.0, 0.0));
    let spine = add(Some(hips), Vec3::new(0.0, 0.1, 0.0));
    let chest = add(Some(spine), Vec3::new(0.0, 0.2, 0.0));
    let neck = add(Some(chest), Vec3::new(0.0, 0.2, 0.0));
    let _head = add(Some(neck), Vec3::new(0.0, 0.1, 0.0));
    let a = arm_down_deg.to_radians();
    for sx in [1.0f32, -1.0] {
        let sh = add(Some(chest), Vec3::new(sx * 0.02, 0.15, 0.0));
        let ua = add(Some(sh), Vec3::new(sx * 0.13, 0.0, 0.0));
        let dir = Vec3::new(sx * a.cos(), -a.sin(), 0.0);
        let la = add(Some(ua), dir * 0.28);
        let hand = add(Some(la), dir * 0.25);
        for (k, dz) in [(0, 0.04f32), (1, 0.02), (2, 0.0), (3, -0.02), (4, -0.04)] {
            // Thumb (k = 0) forward and short, fingers along the arm.
            let base = if k == 0 {
                Vec3::new(sx * 0.02, -0.01, 0.04)
            } else {
                dir * 0.08 + Vec3::new(0.0, 0.0, dz)
            };
            let seg = if k == 0 {
                (dir + Vec3::Z).normalize() * 0.03
            } else {
                dir * 0.03
            };
            let d0 = add(Some(hand), base);
            let d1 = add(Some(d0), seg);
            add(Some(d1), seg);
        }
    }
    for sx in [1.0f32, -1.0] {
        let ul = add(Some(hips), Vec3::new(sx * 0.1, -0.05, 0.0));
        let ll = add(Some(ul), Vec3::new(0.0, -0.45, 0.0));
        let ft = add(Some(ll), Vec3::new(0.0, -0.42, 0.0));
        add(Some(ft), Vec3::new(0.0, -0.06, 0.15));
    }
    Skeleton::new(names, parents, rest).expect("valid stick figure")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::humanoid::Digit;

    #[test]
    fn stick_figure_maps_by_topology_alone() {
        let s = stick_figure(0.0);
        let m = map_humanoid(&s, &[], None).unwrap();
        // Joint order of `stick_figure`: hips 0, spine 1, chest 2, neck 3,
        // head 4, then the left arm (+X) starting at 5: clavicle 5, upper
        // arm 6, lower arm 7, hand 8, thumb 9..11, index 12..14 …
        assert_eq!(m.joint(HumanBone::Hips), Some(0));
        assert_eq!(m.joint(HumanBone::Chest), Some(2));
        assert_eq!(m.joint(HumanBone::Head), Some(4));
        assert_eq!(m.joint(HumanBone::LeftShoulder), Some(5));
        assert_eq!(m.joint(HumanBone::LeftUpperArm), Some(6));
        assert_eq!(m.joint(HumanBone::LeftHand), Some(8));
        assert_eq!(m.joint(HumanBone::LeftThumbMetacarpal), Some(9));
        // Fingers ordered front (+Z) to back: index is the dz = +0.02 chain.
        assert_eq!(m.joint(HumanBone::LeftIndexProximal), Some(12));
        assert_eq!(m.joint(HumanBone::LeftLittleDistal), Some(23));
        assert_eq!(m.digits(Side::Right), Digit::ALL.to_vec());
        assert!(m
            .joint(HumanBone::RightUpperArm)
            .is_some_and(|j| s.rest_positions()[j].x < 0.0));
        assert!(m
            .joint(HumanBone::LeftToes)
            .is_some_and(|j| s.rest_positions()[j].x > 0.0));
        assert_eq!(m.confidence, 1.0, "{:?}", m.notes);
        assert!(m.unmapped.is_empty());
    }

    /// The stick figure with a floor-level root (index 0) inserted: the
    /// hips (now 1) sits 1 m above it; with `legs_off_root` the legs hang off
    /// the root instead of the hips, with `detach_feet` the feet do (IK
    /// style, legs kept under the hips). Positions are unchanged, since
    /// every rest rotation is identity.
    fn floor_rooted(legs_off_root: bool, detach_feet: bool) -> Skeleton {
        use super::super::rig::Transform;
        let s = stick_figure(0.0);
        let pos = s.rest_positions();
        let mut names = vec!["root".to_string()];
        let mut parents = vec![None];
        let mut rest = vec![Transform::IDENTITY];
        for i in 0..s.len() {
            let old = s.parents[i];
            let is_leg = legs_off_root && old == Some(0) && pos[i].y < 1.0;
            let is_foot = detach_feet
                && old.is_some_and(|p| {
                    s.parents[p].is_some_and(|q| s.parents[q] == Some(0) && pos[q].y < 1.0)
                });
            names.push(s.names[i].clone());
            if old.is_none() || is_leg || is_foot {
                parents.push(Some(0));
                rest.push(Transform::from_translation(pos[i]));
            } else {
                parents.push(old.map(|p| p + 1));
                rest.push(s.rest_local[i]);
            }
        }
        Skeleton::new(names, parents, rest).unwrap()
    }

    #[test]
    fn legs_off_a_floor_root_map_with_the_pelvis_as_hips() {
        let s = floor_rooted(true, false);
        let m = map_humanoid(&s, &[], None).unwrap();
        // Indices are the stick figure's + 1: hips 1, left upper leg 45 + 1 …
        let base = map_humanoid(&stick_figure(0.0), &[], None).unwrap();
        for b in HumanBone::ALL {
            assert_eq!(m.joint(b), base.joint(b).map(|j| j + 1), "{b}");
        }
        assert!((m.confidence - 0.9).abs() < 1e-6, "{:?}", m.notes);
        assert_eq!(
            m.detached_bones(&s),
            vec![HumanBone::LeftUpperLeg, HumanBone::RightUpperLeg]
        );
        assert!(base.detached_bones(&stick_figure(0.0)).is_empty());
    }

    #[test]
    fn ik_style_feet_off_the_root_are_found_by_position() {
        let s = floor_rooted(false, true);
        let m = map_humanoid(&s, &[], None).unwrap();
        let base = map_humanoid(&stick_figure(0.0), &[], None).unwrap();
        // Feet sit at the knee + 0.42 m down the thigh's line, toes keep
        // their parent: the same joints as the intact figure.
        for b in [
            HumanBone::LeftFoot,
            HumanBone::RightFoot,
            HumanBone::LeftToes,
            HumanBone::RightToes,
        ] {
            assert_eq!(
                m.joint(b),
                base.joint(b).map(|j| j + 1),
                "{b} {:?}",
                m.notes
            );
        }
        let d = m.detached_bones(&s);
        assert!(
            d.contains(&HumanBone::LeftFoot) && d.contains(&HumanBone::RightFoot),
            "{d:?}"
        );
        assert!(
            m.notes.iter().filter(|n| n.contains("IK-style")).count() == 2,
            "{:?}",
            m.notes
        );
    }

    #[test]
    fn z_up_rig_is_mapped_by_the_up_axis_safety_net() {
        let mut s = stick_figure(0.0);
        // +90° about X takes +Y (the spine) to +Z: the rig lies Z-up.
        s.rest_local[0].rotation = glam::Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let m = map_humanoid(&s, &[], None).unwrap();
        let base = map_humanoid(&stick_figure(0.0), &[], None).unwrap();
        assert_eq!(m.joint_of, base.joint_of);
        assert!(m.notes[0].contains("up axis is +Z"), "{:?}", m.notes);
        assert!((m.confidence - 0.5).abs() < 1e-6);
    }

    #[test]
    fn missing_legs_is_an_error_naming_the_bones() {
        let mut s = stick_figure(0.0);
        // Fold both legs up to the hips' height: no downward chains remain.
        for t in s.rest_local.iter_mut() {
            if t.translation.y < -0.3 {
                t.translation.y = 0.0;
            }
        }
        let e = map_humanoid(&s, &[], None).unwrap_err();
        assert_eq!(e.kind, crate::error::ErrorKind::Invalid);
        assert!(
            e.message.contains("hips") && e.message.contains("leftUpperLeg"),
            "{e}"
        );
    }
}

//! Mapping by names, for rigs whose joint names follow one convention
//! completely (Mixamo and textbook BVH, VRM, Rigify, Unreal, Second Life,
//! Quaternius…; the words are those of [`crate::skeleton::names`]).
//!
//! Every body bone is read from the joint names: hips (a hips word without a
//! side), per side clavicle, upper arm, lower arm, hand, upper leg, lower leg,
//! foot and toes, then neck and head; the spine bones are the chain from the
//! hips to the arm branch (the same rule as the topology's: folds and
//! coincident joints dropped). Nubs (`…End`, `…_end`, `Top`) and helpers
//! (twist, IK, pole, control) are never candidates. When several joints carry
//! the same word and side, the shallowest wins; a tie between different
//! joints makes the names ambiguous and the search gives up.
//!
//! The result is *complete* when every present chain has its required bones
//! ([`super::chains::missing_required`]), the hierarchy agrees (each bone
//! below its humanoid parent, feet excepted: IK-style feet may hang off the
//! root), and the geometry agrees (arms above the hips, legs below, left and
//! right limbs on opposite sides, and left arm and left leg on the same side).
//! Only then does [`super::map_humanoid`] trust it over the topology; digits
//! are then found by the topology's digit search on the named hands.

use glam::Vec3;

use super::topology::{assign_spine, digits, spine_bones, Found, Geo};
use crate::skeleton::humanoid::{HumanBone, Side};
use crate::skeleton::names::Part;

/// Depth and ancestry helpers over the parent array.
struct Tree<'a> {
    parents: &'a [Option<usize>],
    depth: Vec<usize>,
}

impl Tree<'_> {
    fn is_ancestor(&self, a: usize, mut j: usize) -> bool {
        while let Some(p) = self.parents[j] {
            if p == a {
                return true;
            }
            j = p;
        }
        false
    }
    /// `a`'s ancestors up to the root, nearest first, `a` included.
    fn path_up(&self, mut a: usize) -> Vec<usize> {
        let mut out = vec![a];
        while let Some(p) = self.parents[a] {
            out.push(p);
            a = p;
        }
        out
    }
    fn lowest_common_ancestor(&self, a: usize, b: usize) -> Option<usize> {
        let up = self.path_up(b);
        self.path_up(a).into_iter().find(|x| up.contains(x))
    }
}

/// The outcome of the name search.
pub(crate) enum ByName {
    /// The names are complete and consistent: the map to trust.
    Complete(Found),
    /// The names do not follow one convention completely (why, for a note).
    Incomplete(String),
}

/// Searches the body by names (see the module docs).
pub(crate) fn search(geo: &Geo, parents: &[Option<usize>]) -> ByName {
    let n = geo.pos.len();
    let mut depth = vec![0; n];
    for j in 0..n {
        if let Some(p) = parents[j] {
            depth[j] = depth[p] + 1;
        }
    }
    let tree = Tree { parents, depth };
    let usable = |j: usize| geo.active[j] && !geo.hints[j].nub && !geo.hints[j].helper;
    // The shallowest usable joint with `part` and `side` below `under`
    // (any when `None`); `Err` when two different joints tie.
    let pick =
        |part: Part, side: Option<Side>, under: Option<usize>| -> Result<Option<usize>, String> {
            let c: Vec<usize> = (0..n)
                .filter(|&j| {
                    usable(j)
                        && geo.hints[j].part == Some(part)
                        && geo.hints[j].side == side
                        && under.is_none_or(|u| tree.is_ancestor(u, j))
                })
                .collect();
            let Some(d) = c.iter().map(|&j| tree.depth[j]).min() else {
                return Ok(None);
            };
            let top: Vec<usize> = c.into_iter().filter(|&j| tree.depth[j] == d).collect();
            if top.len() > 1 {
                return Err(format!(
                    "{} joints named as the same part ({:?}{})",
                    top.len(),
                    part,
                    side.map_or(String::new(), |s| format!(", {}", s.name()))
                ));
            }
            Ok(top.first().copied())
        };
    match search_inner(geo, &tree, &pick) {
        Ok(f) => f,
        Err(why) => ByName::Incomplete(why),
    }
}

type Pick<'a> = dyn Fn(Part, Option<Side>, Option<usize>) -> Result<Option<usize>, String> + 'a;

fn search_inner(geo: &Geo, tree: &Tree, pick: &Pick) -> Result<ByName, String> {
    use HumanBone as H;
    let mut f = Found::empty();
    let Some(mut hips) = pick(Part::Hips, None, None)? else {
        return Ok(ByName::Incomplete("no joint named as the hips".into()));
    };
    // Legs hanging beside the joint named as the hips (Quaternius' `Body`
    // carries `Hips` and both legs): the hips is the joint that carries
    // them all, as the topology decides; the named one is then a pelvis
    // offset below it, left out of the spine.
    let legs: Vec<usize> = [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|s| pick(Part::UpperLeg, Some(s), None).ok().flatten())
        .collect();
    if !legs.is_empty() && legs.iter().all(|&l| !tree.is_ancestor(hips, l)) {
        let lca = legs
            .iter()
            .try_fold(hips, |a, &l| tree.lowest_common_ancestor(a, l));
        if let Some(lca) = lca {
            f.notes.push(format!(
                "the legs hang beside the joint named as the hips (joint {hips}): joint {lca}, which carries both, is the hips"
            ));
            hips = lca;
        }
    }
    let set = |f: &mut Found, b: HumanBone, j: Option<usize>| {
        if let Some(j) = j {
            f.joint_of[b.index()] = Some(j);
        }
    };
    set(&mut f, H::Hips, Some(hips));
    let mut arm_roots = Vec::new();
    let mut hands = Vec::new();
    for side in Side::BOTH {
        let s = Some(side);
        let b = |l: H, r: H| if side == Side::Left { l } else { r };
        // Arm: an ambiguous `shoulder` word is the clavicle when an upper arm
        // is named below it, else the upper arm (module docs of `names`).
        let shoulder = pick(Part::ShoulderOrUpperArm, s, Some(hips))?;
        let mut ua = pick(Part::UpperArm, s, Some(hips))?;
        let mut clav = pick(Part::Clavicle, s, Some(hips))?;
        match (shoulder, ua) {
            (Some(sh), Some(u)) if tree.is_ancestor(sh, u) && clav.is_none() => clav = Some(sh),
            (Some(sh), None) => ua = Some(sh),
            _ => {}
        }
        let la = ua
            .map(|u| pick(Part::LowerArm, s, Some(u)))
            .transpose()?
            .flatten();
        // Several joints named as the hand at one depth (Quaternius'
        // `Palm1..3`: metacarpals straight off the forearm, no wrist): the
        // middle one across the palm is the hand, the others' chains are
        // digits off the forearm (as the topology's digit search takes them).
        let hand = match la.map(|l| pick(Part::Hand, s, Some(l))).transpose() {
            Ok(h) => h.flatten(),
            Err(_) => la.and_then(|l| middle_palm(geo, tree, l, side)).inspect(|&m| {
                f.notes.push(format!(
                    "{} hand: several joints named as the hand side by side; the middle one (joint {m}) is the hand",
                    side.name()
                ))
            }),
        };
        if ua.is_some() && la.is_none() {
            return Ok(ByName::Incomplete(format!(
                "no {} lower arm named below the upper arm",
                side.name()
            )));
        }
        set(
            &mut f,
            b(H::LeftShoulder, H::RightShoulder),
            clav.filter(|&c| ua.is_some_and(|u| tree.is_ancestor(c, u))),
        );
        set(&mut f, b(H::LeftUpperArm, H::RightUpperArm), ua);
        set(&mut f, b(H::LeftLowerArm, H::RightLowerArm), la);
        set(&mut f, b(H::LeftHand, H::RightHand), hand);
        if let Some(root) = f.joint_of[b(H::LeftShoulder, H::RightShoulder).index()].or(ua) {
            arm_roots.push(root);
        }
        if let (Some(h), Some(l)) = (hand, la) {
            hands.push((side, h, l));
        }
        // Leg; the foot may hang outside the leg (IK-style): then any foot
        // of that side below the rig's root is taken, with a note.
        let ul = pick(Part::UpperLeg, s, Some(hips))?;
        let ll = ul
            .map(|u| pick(Part::LowerLeg, s, Some(u)))
            .transpose()?
            .flatten();
        if ul.is_some() && ll.is_none() {
            return Ok(ByName::Incomplete(format!(
                "no {} lower leg named below the upper leg",
                side.name()
            )));
        }
        let mut foot = ll
            .map(|l| pick(Part::Foot, s, Some(l)))
            .transpose()?
            .flatten();
        if foot.is_none() && ll.is_some() {
            foot = pick(Part::Foot, s, None)?;
            if let Some(ft) = foot {
                f.notes.push(format!(
                    "{} foot (joint {ft}) is not below the lower leg (IK-style rig): taken by name",
                    side.name()
                ));
                f.confidence *= 0.9;
            }
        }
        let toes = foot
            .map(|ft| pick(Part::Toes, s, Some(ft)))
            .transpose()?
            .flatten();
        set(&mut f, b(H::LeftUpperLeg, H::RightUpperLeg), ul);
        set(&mut f, b(H::LeftLowerLeg, H::RightLowerLeg), ll);
        set(&mut f, b(H::LeftFoot, H::RightFoot), foot);
        set(&mut f, b(H::LeftToes, H::RightToes), toes);
    }
    let head = pick(Part::Head, None, Some(hips))?;
    // The neck nearest the head (Mixamo/CMU `Neck → Neck1 → Head`: the
    // topology also takes the joint just before the head).
    let neck = match head {
        Some(hd) => tree
            .path_up(hd)
            .into_iter()
            .skip(1)
            .take_while(|&j| j != hips)
            .find(|&j| geo.hints[j].part == Some(Part::Neck)),
        None => pick(Part::Neck, None, Some(hips))?,
    };
    set(&mut f, H::Head, head);
    set(&mut f, H::Neck, neck);
    // Spine: the chain from the hips up to the arm branch (the arms' common
    // ancestor), or to the neck's (head's) parent without arms.
    let top = match arm_roots.as_slice() {
        [a, b] => tree.lowest_common_ancestor(*a, *b),
        [a] => tree.parents[*a],
        _ => neck.or(head).and_then(|j| tree.parents[j]),
    };
    if let Some(top) = top.filter(|&t| t != hips && tree.is_ancestor(hips, t)) {
        let mut chain: Vec<usize> = tree
            .path_up(top)
            .into_iter()
            .take_while(|&j| j != hips)
            .collect();
        chain.reverse();
        let (spine, _) = spine_bones(geo, &chain, geo.pos[hips]);
        assign_spine(&mut f, &spine);
    } else if top.is_some_and(|t| t != hips) {
        return Ok(ByName::Incomplete(
            "the arms are not below the named hips".into(),
        ));
    }
    // Eyes and jaw below the head.
    if let Some(hd) = head {
        set(
            &mut f,
            H::LeftEye,
            pick(Part::Eye, Some(Side::Left), Some(hd))?,
        );
        set(
            &mut f,
            H::RightEye,
            pick(Part::Eye, Some(Side::Right), Some(hd))?,
        );
        set(&mut f, H::Jaw, pick(Part::Jaw, None, Some(hd))?);
    }
    if let Err(why) = consistent(geo, tree, &mut f) {
        return Ok(ByName::Incomplete(why));
    }
    let continues = |j: usize| has_limb_below(geo, j);
    if !super::chains::missing_required(&f.joint_of, continues).is_empty() {
        return Ok(ByName::Incomplete(
            "the named bones leave a chain without its required bones".into(),
        ));
    }
    for (side, hand, lower) in hands {
        let facing = f.facing;
        digits(geo, &mut f, side, hand, lower, facing);
    }
    Ok(ByName::Complete(f))
}

/// Of the joints named as the `side` hand at the shallowest depth below the
/// lower arm `lower`, the one whose subtree's centroid is nearest the mean
/// of theirs (the middle of the palm).
fn middle_palm(geo: &Geo, tree: &Tree, lower: usize, side: Side) -> Option<usize> {
    let c: Vec<usize> = (0..geo.pos.len())
        .filter(|&j| {
            geo.active[j]
                && geo.hints[j].part == Some(Part::Hand)
                && geo.hints[j].side == Some(side)
                && tree.is_ancestor(lower, j)
        })
        .collect();
    let d = c.iter().map(|&j| tree.depth[j]).min()?;
    let top: Vec<usize> = c.into_iter().filter(|&j| tree.depth[j] == d).collect();
    let centroid = |j: usize| {
        let mut stack = vec![j];
        let (mut sum, mut k) = (Vec3::ZERO, 0.0);
        while let Some(x) = stack.pop() {
            sum += geo.pos[x];
            k += 1.0;
            stack.extend(geo.children[x].iter().copied().filter(|&y| geo.active[y]));
        }
        sum / k
    };
    let cs: Vec<Vec3> = top.iter().map(|&j| centroid(j)).collect();
    let mean = cs.iter().copied().sum::<Vec3>() / cs.len() as f32;
    top.iter()
        .zip(&cs)
        .min_by(|a, b| a.1.distance(mean).total_cmp(&b.1.distance(mean)))
        .map(|(&j, _)| j)
}

/// Whether `j` has usable (non-nub, non-helper) descendants: the file's
/// chain goes on below it.
pub(super) fn has_limb_below(geo: &Geo, j: usize) -> bool {
    let mut stack = geo.children[j].clone();
    while let Some(c) = stack.pop() {
        if geo.active[c] && !geo.hints[c].nub && !geo.hints[c].helper {
            return true;
        }
        stack.extend(geo.children[c].iter().copied());
    }
    false
}

/// Hierarchy and geometry checks of a name map (module docs); sets the
/// facing from the left/right limbs. `Err` says what disagrees.
fn consistent(geo: &Geo, tree: &Tree, f: &mut Found) -> Result<(), String> {
    use HumanBone as H;
    let j = |b: H| f.joint_of[b.index()];
    for b in HumanBone::ALL {
        let Some(jb) = j(b) else { continue };
        let Some(p) = b.parent_in(|x| j(x).is_some()) else {
            continue;
        };
        let jp = j(p).unwrap_or(jb);
        let foot = matches!(b, H::LeftFoot | H::RightFoot);
        if !foot && (jp == jb || !tree.is_ancestor(jp, jb)) {
            return Err(format!(
                "the joint named as {b} is not below the one named as {p}"
            ));
        }
    }
    let hips = geo.pos[j(H::Hips).unwrap_or(0)];
    let h = geo.h;
    for b in [H::LeftUpperArm, H::RightUpperArm, H::Head] {
        if j(b).is_some_and(|x| geo.pos[x].y < hips.y + 0.05 * h) {
            return Err(format!("the joint named as {b} is not above the hips"));
        }
    }
    for b in [H::LeftLowerLeg, H::RightLowerLeg] {
        if j(b).is_some_and(|x| geo.pos[x].y > hips.y - 0.05 * h) {
            return Err(format!("the joint named as {b} is not below the hips"));
        }
    }
    let horiz = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
    let pair = |l: H, r: H| match (j(l), j(r)) {
        (Some(a), Some(b)) => Some(horiz(geo.pos[a] - geo.pos[b])),
        _ => None,
    };
    let arms = pair(H::LeftUpperArm, H::RightUpperArm);
    let legs = pair(H::LeftUpperLeg, H::RightUpperLeg).or(pair(H::LeftLowerLeg, H::RightLowerLeg));
    if let (Some(a), Some(l)) = (arms, legs) {
        if a.dot(l) <= 0.0 {
            return Err(
                "the joints named left and right are on opposite sides for the arms and the legs"
                    .into(),
            );
        }
    }
    // Left is +Y × facing, so facing = left × +Y.
    if let Some(left) = arms.or(legs).and_then(|v| v.try_normalize()) {
        f.facing = left.cross(Vec3::Y);
        f.facing_known = true;
    }
    Ok(())
}

//! The topology-first search: hips, legs, spine, arms, facing and sides,
//! then digits. Works on rest positions only, so it is invariant to rotation
//! about +Y, to uniform scale and to joint renaming (names only break ties
//! and adjust confidence).
//!
//! Rules (all lengths relative to the rig's joint-height span `H`):
//! - **hips**: of the joints with two children whose subtrees (≥ 2 joints)
//!   reach at least `0.2 H` below it (the legs), the one whose second-lowest
//!   such chain reaches lowest (so A-pose arms hanging off the chest lose).
//!   Fallback when no joint qualifies: a joint whose two leg chains start
//!   `0.2 H` *above* it (legs hanging off a floor-level root, as in VRM
//!   Add-on's `minimal.vrm` and FBX-converted Quaternius rigs); the hips is
//!   then its other child lying at the legs' top height (noted, confidence
//!   ×0.9: the legs are not below the hips in the hierarchy).
//!   Without either (a partial-body take carrying no legs), the active root
//!   with the largest subtree rising `0.2 H` above it is the hips, unless
//!   the rig has joints named as legs or a joint with two chains reaching
//!   `0.1 H` below it (legs the search missed: then nothing is found).
//! - **spine chain**: from the hips, the non-leg child reaching highest, then
//!   repeatedly the child reaching highest (it runs through the head into any
//!   hair or head-top nub).
//! - **arms**: among non-chain children of chain joints, the one reaching
//!   farthest horizontally (≥ `0.08 H`) and the farthest one on the opposite
//!   side. The arm chain follows the child reaching farthest; upper arm, lower
//!   arm and hand are the three consecutive joints `a[i..i+3]` maximising the
//!   two bone lengths (nubs left out: a forearm ending in an end site has
//!   no hand), ×1.25 when `a[i+2]` branches (digits), ×1.1 per
//!   agreeing name. The joint before the upper arm, if any, is the shoulder
//!   (clavicle): so a BVH `LeftShoulder` followed by `LeftArm` is a clavicle,
//!   and Second Life's `lCollar → lShldr` gives shoulder → upper arm.
//! - **spine bones**: chain joints up to the highest arm branch, except those
//!   below the hips (pelvis offsets such as Quaternius' `Hips` under `Body`),
//!   those whose next or previous chain bone points down (Second Life's
//!   folded `mSpine1 → mSpine2` pairs), and those coincident with a kept
//!   joint (the earlier is kept). With `m` of them: 1 → spine; 2 → spine, chest;
//!   ≥ 3 → spine = lowest, upperChest = the arm branch, chest = the one below
//!   it; the others stay unmapped.
//! - **head**: among chain joints above the arm branch (nubs left out), a joint named head
//!   if any, else the last one before the chain rises more than `0.55 ×`
//!   (shoulder − hips height) above the shoulders (head-top nubs, hair);
//!   **neck** = the chain joint just before the head, when above the branch.
//!   A chain that stops at a joint named neck has a neck and no head; a
//!   chain with nothing above the arms has neither (a mech).
//! - **legs**: the chain follows the child reaching farthest; upper leg,
//!   lower leg and foot are `c[i..i+3]` maximising the two bone lengths;
//!   toes = `c[i+3]`. With only two joints (IK-style rigs: Quaternius'
//!   `Foot.L` hangs off the floor root, beside the pole targets), the foot
//!   is the joint outside the leg, on its side, 0.5–1.6 thigh lengths below
//!   the knee within 40° of the thigh direction, preferring a `foot` name,
//!   else nearest to knee + thigh vector (noted, confidence ×0.9); none →
//!   foot and toes missing.
//! - **facing**: from foot → toes (horizontal), else side names, else the
//!   horizontal perpendicular to the arm span nearest +Z (noted, confidence
//!   ×0.7). Convention: the character's left is `+Y × facing` (its +X when it
//!   faces +Z with +Y up, as VRM 1.0).
//! - **helpers**: joints named twist/roll/share/IK/pole/control are looked through
//!   (an in-chain twist bone's children continue the chain) and stay unmapped.
//! - **digits**: chains from the hand's children (and from the lower arm's
//!   other children lying nearer the hand than the elbow: Quaternius knight's
//!   thumb). Joints coincident with the hand are skipped; chains of one
//!   joint are ignored (CMU's coarse `LThumb`, `LeftHandIndex1`). Thumb = the
//!   chain lying most to the front (a `thumb` name adds half a hand size).
//!   The others are ordered front to back (index first). Names decide which
//!   digits they are when they name distinct digits; otherwise by count:
//!   1 → index (a merged finger), 2 → index, middle, 3 → index, middle,
//!   little (cartoon four-digit hands keep the outer fingers), 4 → index …
//!   little, more → the first four. A finger chain of ≥ 4 joints whose first
//!   joint sits at the wrist starts with a metacarpal, which is skipped; then
//!   the first three joints are proximal, intermediate, distal (the rest, e.g.
//!   Mixamo's `Index4` nub, stay unmapped). Thumbs take their first three.

use glam::Vec3;

use crate::skeleton::humanoid::{Digit, HumanBone, Side};
use crate::skeleton::names::{NameHint, Part};

mod fallback;
use fallback::{detached_foot, floor_root_hips};

/// The geometric view of a skeleton used by the search.
pub(crate) struct Geo {
    pub pos: Vec<Vec3>,
    pub children: Vec<Vec<usize>>,
    pub active: Vec<bool>,
    pub hints: Vec<NameHint>,
    /// Height span of active joints (> 0).
    pub h: f32,
}

/// The search result: a partial map and what was decided on the way.
pub(crate) struct Found {
    pub joint_of: Vec<Option<usize>>,
    pub notes: Vec<String>,
    pub confidence: f32,
    /// Unit horizontal facing used for sides (the character's front).
    pub facing: Vec3,
    /// Whether `facing` rests on evidence (toes or side names) rather than
    /// an assumption (no lateral span, or "nearest +Z").
    pub facing_known: bool,
}

impl Found {
    /// Nothing found yet: every bone unmapped, full confidence, facing +Z
    /// assumed.
    pub(crate) fn empty() -> Self {
        Found {
            joint_of: vec![None; HumanBone::ALL.len()],
            notes: Vec::new(),
            confidence: 1.0,
            facing: Vec3::Z,
            facing_known: false,
        }
    }
}

impl Geo {
    fn subtree(&self, j: usize) -> Vec<usize> {
        let mut out = vec![j];
        let mut k = 0;
        while k < out.len() {
            let c = out[k];
            out.extend(self.children[c].iter().copied().filter(|&x| self.active[x]));
            k += 1;
        }
        out
    }
    /// Active children of `j`, looking through helper-named joints (an
    /// in-chain twist bone's children count as `j`'s; a leaf helper vanishes).
    fn kids(&self, j: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack: Vec<usize> = self.children[j].iter().rev().copied().collect();
        while let Some(c) = stack.pop() {
            if !self.active[c] {
                continue;
            }
            if self.hints[c].helper {
                stack.extend(self.children[c].iter().rev().copied());
            } else {
                out.push(c);
            }
        }
        out
    }
    fn min_y(&self, j: usize) -> f32 {
        self.subtree(j)
            .iter()
            .map(|&k| self.pos[k].y)
            .fold(f32::INFINITY, f32::min)
    }
    fn max_y(&self, j: usize) -> f32 {
        self.subtree(j)
            .iter()
            .map(|&k| self.pos[k].y)
            .fold(f32::NEG_INFINITY, f32::max)
    }
    /// Farthest distance from `from` to any joint of `c`'s subtree.
    fn reach(&self, from: Vec3, c: usize) -> f32 {
        self.subtree(c)
            .iter()
            .map(|&k| self.pos[k].distance(from))
            .fold(0.0, f32::max)
    }
    fn horizontal_reach(&self, from: Vec3, c: usize) -> (f32, Vec3) {
        let mut best = (0.0, Vec3::ZERO);
        for k in self.subtree(c) {
            let d = self.pos[k] - from;
            let hd = Vec3::new(d.x, 0.0, d.z);
            if hd.length() > best.0 {
                best = (hd.length(), hd);
            }
        }
        best
    }
    /// The main path from `c`: repeatedly the child reaching farthest.
    fn path_by_reach(&self, c: usize) -> Vec<usize> {
        let mut path = vec![c];
        let mut j = c;
        loop {
            let p = self.pos[j];
            let next = self
                .kids(j)
                .into_iter()
                .max_by(|&a, &b| self.reach(p, a).total_cmp(&self.reach(p, b)));
            match next {
                Some(n) => {
                    path.push(n);
                    j = n;
                }
                None => return path,
            }
        }
    }
    fn len(&self, a: usize, b: usize) -> f32 {
        self.pos[a].distance(self.pos[b])
    }
    fn part(&self, j: usize) -> Option<Part> {
        self.hints[j].part
    }
}

/// The hips of a rig without legs: the active root with the largest subtree,
/// when that subtree rises at least `0.2 H` above it (a spine). `None` for a
/// rig with no such chain, or with legs the search missed (joints named as
/// legs, or two chains reaching `0.1 H` below one joint).
fn upper_body_root(geo: &Geo) -> Option<usize> {
    let n = geo.pos.len();
    let mut is_child = vec![false; n];
    for c in geo.children.iter().flatten() {
        is_child[*c] = true;
    }
    // Not when the rig has legs the search missed: joints named as legs, or
    // a joint with two chains reaching 0.1 H below it.
    let named_legs = (0..n).any(|j| {
        geo.active[j]
            && matches!(
                geo.hints[j].part,
                Some(Part::UpperLeg | Part::LowerLeg | Part::Foot)
            )
    });
    let low_pair = (0..n).any(|j| {
        geo.active[j]
            && geo
                .kids(j)
                .into_iter()
                .filter(|&c| geo.min_y(c) < geo.pos[j].y - 0.1 * geo.h)
                .count()
                >= 2
    });
    if named_legs || low_pair {
        return None;
    }
    (0..n)
        .filter(|&j| geo.active[j] && !is_child[j])
        .max_by_key(|&j| geo.subtree(j).len())
        .filter(|&j| geo.max_y(j) > geo.pos[j].y + 0.2 * geo.h)
}

/// Picks three consecutive joints `(i, i+1, i+2)` of `chain` maximising the
/// two bone lengths times `bonus(i)`. `None` when the chain is shorter than 3.
fn best_triple(geo: &Geo, chain: &[usize], bonus: impl Fn(usize) -> f32) -> Option<usize> {
    (0..chain.len().saturating_sub(2)).max_by(|&a, &b| {
        let s = |i: usize| {
            (geo.len(chain[i], chain[i + 1]) + geo.len(chain[i + 1], chain[i + 2])) * bonus(i)
        };
        s(a).total_cmp(&s(b))
    })
}

pub(crate) fn search(geo: &Geo) -> Found {
    let mut f = Found::empty();
    let n = geo.pos.len();
    let h = geo.h;
    let set = |f: &mut Found, b: HumanBone, j: usize| f.joint_of[b.index()] = Some(j);

    // --- hips and leg roots
    let leg_children = |j: usize| -> Vec<usize> {
        let y = geo.pos[j].y;
        let mut v: Vec<usize> = geo
            .kids(j)
            .into_iter()
            .filter(|&c| geo.subtree(c).len() >= 2 && geo.min_y(c) < y - 0.2 * h)
            .collect();
        v.sort_by(|&a, &b| geo.min_y(a).total_cmp(&geo.min_y(b)));
        v
    };
    // Of all joints with two downward chains, the one whose second-lowest
    // chain reaches lowest (arms hanging in an A-pose lose to the legs).
    let second_low = |j: usize| {
        leg_children(j)
            .get(1)
            .map_or(f32::INFINITY, |&c| geo.min_y(c))
    };
    let hips = (0..n)
        .filter(|&j| geo.active[j] && leg_children(j).len() >= 2)
        .min_by(|&a, &b| second_low(a).total_cmp(&second_low(b)));
    let (hips, legs) = match hips {
        Some(hips) => (
            hips,
            leg_children(hips)
                .into_iter()
                .take(2)
                .collect::<Vec<usize>>(),
        ),
        None => match floor_root_hips(geo) {
            Some((root, pelvis, legs)) => {
                f.notes.push(format!(
                    "legs hang off joint {root} below them, not off the hips (joint {pelvis}): the humanoid rule \
                     'legs below the hips' does not hold in this hierarchy"
                ));
                f.confidence *= 0.9;
                (pelvis, legs)
            }
            None => match upper_body_root(geo) {
                // A partial-body take (upper body only): the root is the hips.
                Some(root) => {
                    f.notes.push(format!(
                        "no joint with two downward leg chains: no legs; the root (joint {root}) is taken as the hips"
                    ));
                    (root, Vec::new())
                }
                None => {
                    f.notes.push(
                        "no joint with two downward leg chains and no root chain: hips and legs not found"
                            .into(),
                    );
                    f.confidence = 0.0;
                    return f;
                }
            },
        },
    };
    set(&mut f, HumanBone::Hips, hips);
    let hips_p = geo.pos[hips];

    // --- spine chain
    let spine_root = geo
        .kids(hips)
        .into_iter()
        .filter(|c| !legs.contains(c))
        .max_by(|&a, &b| geo.max_y(a).total_cmp(&geo.max_y(b)));
    let mut chain = Vec::new();
    if let Some(mut j) = spine_root {
        chain.push(j);
        // Up the middle: the child rising most above `j` less its sideways
        // reach (T-pose hands can be as high as a leaf head joint).
        let upness = |j: usize, c: usize| {
            geo.max_y(c) - geo.pos[j].y - geo.horizontal_reach(geo.pos[j], c).0
        };
        // Only mostly-vertical children continue the chain (not the eyes).
        // The offset tested is that of the child subtree's highest joint, so
        // zero-length joints (CMU `Neck`) and Second Life's folded `mSpine`
        // pairs continue the chain while eyes and arms do not.
        // The child's own offset counts too: a head joint whose only
        // children are eyes (higher, and far in front) has a highest joint
        // off the vertical while the neck → head bone itself is upright
        // (the generated avatars, VRM rigs without hair bones).
        let upright = |d: Vec3| Vec3::new(d.x, 0.0, d.z).length() < 0.5 * d.y;
        let vertical = |j: usize, c: usize| {
            let from = geo.pos[j];
            let top = geo
                .subtree(c)
                .into_iter()
                .max_by(|&a, &b| geo.pos[a].y.total_cmp(&geo.pos[b].y))
                .unwrap_or(c);
            upright(geo.pos[top] - from) || upright(geo.pos[c] - from)
        };
        while let Some(next) = geo
            .kids(j)
            .into_iter()
            .filter(|&c| vertical(j, c))
            .max_by(|&a, &b| upness(j, a).total_cmp(&upness(j, b)))
        {
            chain.push(next);
            j = next;
        }
    }

    // --- arm roots: farthest horizontal reach, then farthest opposite
    let mut cands: Vec<(usize, usize, f32, Vec3)> = Vec::new(); // (chain idx, child, reach, dir)
    for (k, &cj) in chain.iter().enumerate() {
        for c in geo.kids(cj) {
            if chain.get(k + 1) == Some(&c) {
                continue;
            }
            let (r, d) = geo.horizontal_reach(geo.pos[cj], c);
            if r >= 0.08 * h && geo.subtree(c).len() >= 2 {
                cands.push((k, c, r, d));
            }
        }
    }
    cands.sort_by(|a, b| b.2.total_cmp(&a.2));
    let arm_a = cands.first().copied();
    let arm_b = arm_a.and_then(|a| cands.iter().skip(1).find(|c| c.3.dot(a.3) < 0.0).copied());
    let arms: Vec<(usize, usize, Vec3)> = [arm_a, arm_b]
        .into_iter()
        .flatten()
        .map(|(k, c, _, d)| (k, c, d))
        .collect();
    if arms.len() < 2 {
        f.notes
            .push("fewer than two lateral chains off the spine: arms not found".into());
    }
    let branch_k = arms.iter().map(|a| a.0).max();

    // --- facing
    let lateral = if arms.len() == 2 {
        arms[0].2.normalize_or_zero() - arms[1].2.normalize_or_zero()
    } else if legs.len() == 2 {
        let d = geo.pos[legs[0]] - geo.pos[legs[1]];
        Vec3::new(d.x, 0.0, d.z)
    } else if let Some(&(_, _, d)) = arms.first() {
        // One arm (or none) and no legs: its direction is lateral.
        d
    } else {
        Vec3::ZERO
    };
    let perp = Vec3::Y.cross(lateral).normalize_or_zero(); // one of the two horizontal normals
                                                           // Leg chains first (toes give the front).
    let leg_chains: Vec<Vec<usize>> = legs.iter().map(|&c| geo.path_by_reach(c)).collect();
    let leg_pick: Vec<Option<usize>> = leg_chains
        .iter()
        .map(|c| best_triple(geo, c, |_| 1.0))
        .collect();
    let mut toe_dir = Vec3::ZERO;
    for (c, i) in leg_chains.iter().zip(&leg_pick) {
        if let Some(i) = *i {
            if let Some(&t) = c.get(i + 3) {
                let d = geo.pos[t] - geo.pos[c[i + 2]];
                toe_dir += Vec3::new(d.x, 0.0, d.z);
            }
        }
    }
    let name_side_of = |root: usize| -> f32 {
        // +1 per joint named left, -1 per joint named right, over the subtree.
        geo.subtree(root)
            .iter()
            .map(|&k| geo.hints[k].side.map_or(0.0, |s| s.sign()))
            .sum()
    };
    // Which way is "left" according to names, as a horizontal vector.
    // (`f32::signum` maps 0 to 1: a chain without side names must count 0.)
    let sign = |x: f32| {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    let mut name_left = Vec3::ZERO;
    for &(k, c, d) in &arms {
        let _ = k;
        name_left += d.normalize_or_zero() * sign(name_side_of(c));
    }
    for &c in &legs {
        let d = geo.pos[c] - hips_p;
        name_left += Vec3::new(d.x, 0.0, d.z).normalize_or_zero() * sign(name_side_of(c));
    }
    let names_facing = name_left.cross(Vec3::Y); // left × up = front
    let mut facing = perp;
    if perp == Vec3::ZERO {
        f.notes.push("no lateral span: facing assumed +Z".into());
        facing = Vec3::Z;
        f.confidence *= 0.7;
    } else if toe_dir.length() > 0.02 * h {
        if toe_dir.dot(perp) < 0.0 {
            facing = -perp;
        }
        if names_facing.length() > 1e-3 && names_facing.dot(facing) < 0.0 {
            f.notes
                .push("side names contradict the toes' direction; topology kept".into());
            f.confidence *= 0.8;
        }
    } else if names_facing.length() > 1e-3 {
        if names_facing.dot(perp) < 0.0 {
            facing = -perp;
        }
        f.notes.push("no toes: facing taken from side names".into());
        f.confidence *= 0.95;
    } else {
        if perp.z < 0.0 {
            facing = -perp;
        }
        f.notes
            .push("no toes and no side names: facing assumed nearest +Z".into());
        f.confidence *= 0.7;
    }
    f.facing = facing;
    f.facing_known =
        perp != Vec3::ZERO && (toe_dir.length() > 0.02 * h || names_facing.length() > 1e-3);
    let left_axis = Vec3::Y.cross(facing);
    let side_of = |p: Vec3| {
        if (p - hips_p).dot(left_axis) >= 0.0 {
            Side::Left
        } else {
            Side::Right
        }
    };

    // --- legs
    // Detached feet must not be the hips, its ancestors or anything above the hips.
    let mut exclude: Vec<usize> = geo
        .subtree(hips)
        .into_iter()
        .filter(|j| !legs.iter().any(|&l| geo.subtree(l).contains(j)))
        .collect();
    for j in 0..n {
        if geo.subtree(j).contains(&hips) {
            exclude.push(j);
        }
    }
    for (c, i) in leg_chains.iter().zip(&leg_pick) {
        let mean = c.iter().map(|&k| geo.pos[k]).sum::<Vec3>() / c.len() as f32;
        let side = side_of(mean);
        let (ul, ll, ft, to) = match side {
            Side::Left => (
                HumanBone::LeftUpperLeg,
                HumanBone::LeftLowerLeg,
                HumanBone::LeftFoot,
                HumanBone::LeftToes,
            ),
            Side::Right => (
                HumanBone::RightUpperLeg,
                HumanBone::RightLowerLeg,
                HumanBone::RightFoot,
                HumanBone::RightToes,
            ),
        };
        if f.joint_of[ul.index()].is_some() {
            f.notes
                .push(format!("both legs found on the {} side", side.name()));
            f.confidence *= 0.5;
            continue;
        }
        match *i {
            Some(i) => {
                set(&mut f, ul, c[i]);
                set(&mut f, ll, c[i + 1]);
                set(&mut f, ft, c[i + 2]);
                if let Some(&t) = c.get(i + 3) {
                    if !geo.hints[t].nub {
                        set(&mut f, to, t);
                    }
                }
            }
            None => {
                set(&mut f, ul, c[0]);
                let foot = if c.len() > 1 {
                    set(&mut f, ll, c[1]);
                    detached_foot(geo, c[0], c[1], side, side_of, &exclude)
                } else {
                    None
                };
                match foot {
                    Some(ftj) => {
                        set(&mut f, ft, ftj);
                        if let Some(t) = geo.kids(ftj).into_iter().find(|&t| !geo.hints[t].nub) {
                            set(&mut f, to, t);
                        }
                        f.notes.push(format!(
                            "{} foot (joint {ftj}) is not below the lower leg (IK-style rig): found by position",
                            side.name()
                        ));
                        f.confidence *= 0.9;
                    }
                    None => f.notes.push(format!(
                        "{} leg chain has no foot joint below the knee",
                        side.name()
                    )),
                }
            }
        }
    }

    // --- arms
    let mut hands: Vec<(Side, usize, usize, usize)> = Vec::new(); // side, hand, lower arm, next chain joint
    let mut shoulder_y = Vec::new();
    for &(_, c, d) in &arms {
        let side = if d.dot(left_axis) >= 0.0 {
            Side::Left
        } else {
            Side::Right
        };
        // End sites are not arm bones (a forearm ending in `lForeArm_end`
        // has no hand).
        let mut a = geo.path_by_reach(c);
        a.retain(|&j| !geo.hints[j].nub || j == c);
        let branches = |j: usize| geo.kids(j).len() >= 2;
        let bonus = |i: usize| {
            let mut b = if branches(a[i + 2]) { 1.25 } else { 1.0 };
            if matches!(geo.part(a[i]), Some(Part::UpperArm)) {
                b *= 1.1;
            }
            if matches!(geo.part(a[i + 1]), Some(Part::LowerArm)) {
                b *= 1.1;
            }
            if matches!(geo.part(a[i + 2]), Some(Part::Hand)) {
                b *= 1.1;
            }
            b
        };
        let (sh, ua, la, ha) = match side {
            Side::Left => (
                HumanBone::LeftShoulder,
                HumanBone::LeftUpperArm,
                HumanBone::LeftLowerArm,
                HumanBone::LeftHand,
            ),
            Side::Right => (
                HumanBone::RightShoulder,
                HumanBone::RightUpperArm,
                HumanBone::RightLowerArm,
                HumanBone::RightHand,
            ),
        };
        if f.joint_of[ua.index()].is_some() {
            f.notes
                .push(format!("both arms found on the {} side", side.name()));
            f.confidence *= 0.5;
            continue;
        }
        match best_triple(geo, &a, bonus) {
            Some(i) => {
                if i >= 1 {
                    set(&mut f, sh, a[i - 1]);
                }
                set(&mut f, ua, a[i]);
                set(&mut f, la, a[i + 1]);
                set(&mut f, ha, a[i + 2]);
                shoulder_y.push(geo.pos[a[i]].y);
                hands.push((side, a[i + 2], a[i + 1], a[i + 2]));
            }
            None => {
                set(&mut f, ua, a[0]);
                shoulder_y.push(geo.pos[a[0]].y);
                if a.len() > 1 {
                    set(&mut f, la, a[1]);
                }
                f.notes
                    .push(format!("{} arm chain too short for a hand", side.name()));
            }
        }
    }

    // --- spine bones, neck, head
    if let Some(bk) = branch_k {
        let (spine, dropped) = spine_bones(geo, &chain[..=bk], hips_p);
        if dropped > 0 {
            f.notes.push(format!(
                "{dropped} spine joints left unmapped (below the hips, folding back, or coincident with another)"
            ));
        }
        assign_spine(&mut f, &spine);
        let above: Vec<usize> = chain[bk + 1..]
            .iter()
            .copied()
            .filter(|&j| !geo.hints[j].nub)
            .collect();
        let above = above.as_slice();
        let y_sh = if shoulder_y.is_empty() {
            geo.pos[chain[bk]].y
        } else {
            shoulder_y.iter().sum::<f32>() / shoulder_y.len() as f32
        };
        let torso = (y_sh - hips_p.y).max(1e-6);
        let named = above.iter().position(|&j| geo.part(j) == Some(Part::Head));
        let head_k = named.or_else(|| {
            let limit = above
                .iter()
                .position(|&j| geo.pos[j].y - y_sh > 0.55 * torso)
                .unwrap_or(above.len());
            if limit == 0 {
                (!above.is_empty()).then_some(0)
            } else {
                Some(limit - 1)
            }
        });
        // A chain that stops at a joint named as the neck has no head (a
        // take without one): the neck alone.
        let head_k = match head_k {
            Some(k) if named.is_none() && geo.part(above[k]) == Some(Part::Neck) => {
                set(&mut f, HumanBone::Neck, above[k]);
                f.notes.push("the chain stops at the neck: no head".into());
                None
            }
            k => k,
        };
        if let Some(k) = head_k {
            set(&mut f, HumanBone::Head, above[k]);
            if k >= 1 {
                set(&mut f, HumanBone::Neck, above[k - 1]);
            }
            // Eyes and jaw: named children of the head.
            for c in geo.kids(above[k]) {
                match geo.part(c) {
                    Some(Part::Eye) => {
                        let b = if side_of(geo.pos[c]) == Side::Left {
                            HumanBone::LeftEye
                        } else {
                            HumanBone::RightEye
                        };
                        set(&mut f, b, c);
                    }
                    Some(Part::Jaw) => set(&mut f, HumanBone::Jaw, c),
                    _ => {}
                }
            }
        } else if f.joint_of[HumanBone::Neck.index()].is_none() {
            f.notes
                .push("no chain joint above the arms: no head".into());
        }
    } else if let Some(&s) = chain.first() {
        set(&mut f, HumanBone::Spine, s);
    }

    // --- digits
    for (side, hand, lower, _) in hands {
        digits(geo, &mut f, side, hand, lower, facing);
    }
    f
}

/// The spine bones among `chain` (the joints from the hips' child up to the
/// arm branch, inclusive), by the rule in the module docs: joints below the
/// hips, folding back or coincident with a kept one are dropped (the last,
/// the arm branch, is always kept). Returns the kept joints and the number
/// dropped.
pub(super) fn spine_bones(geo: &Geo, chain: &[usize], hips_p: Vec3) -> (Vec<usize>, usize) {
    let h = geo.h;
    let Some(bk) = chain.len().checked_sub(1) else {
        return (Vec::new(), 0);
    };
    let mut spine: Vec<usize> = Vec::new();
    let mut dropped = 0;
    for (k, &j) in chain.iter().enumerate() {
        let p = geo.pos[j];
        let below_hips = p.y < hips_p.y - 0.02 * h;
        // A fold: the chain's next bone points down (Second Life mSpine1 → mSpine2).
        // and its return (mSpine2, lower than mSpine1).
        let prev_y = if k == 0 {
            hips_p.y
        } else {
            geo.pos[chain[k - 1]].y
        };
        let fold = k < bk && (geo.pos[chain[k + 1]].y < p.y - 0.01 * h || p.y < prev_y - 0.01 * h);
        let coincident = spine.iter().any(|&q| geo.pos[q].distance(p) < 1e-3 * h);
        if below_hips || (fold || coincident) && k < bk {
            dropped += 1;
        } else {
            spine.push(j);
        }
    }
    (spine, dropped)
}

/// Assigns spine, chest and upper chest from the kept spine joints (bottom
/// up): 1 → spine; 2 → spine, chest; ≥ 3 → spine = the lowest, chest and
/// upper chest = the last two (the middle ones stay unmapped, noted).
pub(super) fn assign_spine(f: &mut Found, spine: &[usize]) {
    let mut set = |b: HumanBone, j: usize| f.joint_of[b.index()] = Some(j);
    match spine.len() {
        0 => {}
        1 => set(HumanBone::Spine, spine[0]),
        2 => {
            set(HumanBone::Spine, spine[0]);
            set(HumanBone::Chest, spine[1]);
        }
        m => {
            set(HumanBone::Spine, spine[0]);
            set(HumanBone::Chest, spine[m - 2]);
            set(HumanBone::UpperChest, spine[m - 1]);
            if m > 3 {
                f.notes.push(format!(
                    "{m} spine joints: the middle {} stay unmapped",
                    m - 3
                ));
            }
        }
    }
}

pub(super) fn digits(
    geo: &Geo,
    f: &mut Found,
    side: Side,
    hand: usize,
    lower: usize,
    facing: Vec3,
) {
    let hp = geo.pos[hand];
    let mut roots = geo.kids(hand);
    for c in geo.kids(lower) {
        if c != hand && geo.pos[c].distance(hp) < geo.pos[c].distance(geo.pos[lower]) {
            roots.push(c);
        }
    }
    let tiny = 1e-3 * geo.h;
    let mut chains: Vec<Vec<usize>> = Vec::new();
    for r in roots {
        let mut c: Vec<usize> = geo.path_by_reach(r);
        while c.len() > 1 && geo.pos[c[0]].distance(hp) < tiny {
            c.remove(0);
        }
        c.retain(|&j| !geo.hints[j].nub);
        if c.len() >= 2 {
            chains.push(c);
        }
    }
    if chains.is_empty() {
        return;
    }
    let reps: Vec<Vec3> = chains
        .iter()
        .map(|c| c.iter().map(|&j| geo.pos[j]).sum::<Vec3>() / c.len() as f32 - hp)
        .collect();
    let axis = (reps.iter().copied().sum::<Vec3>()).normalize_or_zero();
    let front = (facing - axis * facing.dot(axis)).normalize_or_zero();
    let scale = reps.iter().map(|r| r.length()).sum::<f32>() / reps.len() as f32;
    let fwd: Vec<f32> = reps.iter().map(|r| r.dot(front)).collect();
    let named = |k: usize, d: Digit| {
        chains[k]
            .iter()
            .any(|&j| geo.part(j) == Some(Part::Digit(d)))
    };
    let mut order: Vec<usize> = (0..chains.len()).collect();
    let mut thumb = None;
    if chains.len() >= 2 {
        let score = |k: usize| {
            fwd[k]
                + if named(k, Digit::Thumb) {
                    0.5 * scale
                } else {
                    0.0
                }
        };
        let t = (0..chains.len())
            .max_by(|&a, &b| score(a).total_cmp(&score(b)))
            .unwrap_or(0);
        thumb = Some(t);
        order.retain(|&k| k != t);
    }
    order.sort_by(|&a, &b| fwd[b].total_cmp(&fwd[a]));
    // Digit identities for the non-thumb chains.
    let name_digit = |k: usize| -> Option<Digit> {
        chains[k].iter().find_map(|&j| match geo.part(j) {
            Some(Part::Digit(d)) if d != Digit::Thumb => Some(d),
            _ => None,
        })
    };
    let by_name: Vec<Option<Digit>> = order.iter().map(|&k| name_digit(k)).collect();
    let mut distinct = by_name.iter().flatten().copied().collect::<Vec<_>>();
    distinct.sort();
    distinct.dedup();
    let ids: Vec<Digit> = if by_name.iter().all(|d| d.is_some()) && distinct.len() == by_name.len()
    {
        by_name.iter().flatten().copied().collect()
    } else {
        let by_count: &[Digit] = match order.len() {
            1 => &[Digit::Index],
            2 => &[Digit::Index, Digit::Middle],
            3 => &[Digit::Index, Digit::Middle, Digit::Little],
            _ => &[Digit::Index, Digit::Middle, Digit::Ring, Digit::Little],
        };
        by_count.to_vec()
    };
    if order.len() > 4 {
        f.notes.push(format!(
            "{} hand has {} fingers besides the thumb: extra ones unmapped",
            side.name(),
            order.len()
        ));
    }
    if order.len() == 1 && thumb.is_some() {
        f.notes.push(format!(
            "{} hand: one merged finger mapped as the index",
            side.name()
        ));
    }
    if let Some(t) = thumb {
        for (s, &j) in chains[t].iter().take(3).enumerate() {
            f.joint_of[HumanBone::finger_bone(side, Digit::Thumb, s).index()] = Some(j);
        }
    }
    for (&k, &d) in order.iter().zip(&ids) {
        let c = &chains[k];
        let skip =
            usize::from(c.len() >= 4 && geo.pos[c[0]].distance(hp) < 0.5 * geo.len(c[0], c[1]));
        for (s, &j) in c.iter().skip(skip).take(3).enumerate() {
            f.joint_of[HumanBone::finger_bone(side, d, s).index()] = Some(j);
        }
    }
}

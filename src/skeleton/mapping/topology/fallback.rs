//! Fallbacks of the topology search for rigs that break the humanoid
//! hierarchy: legs hanging off a floor-level root beside the hips, and
//! IK-style feet parented outside the leg (rules in [`super`]'s docs).

use glam::Vec3;

use super::Geo;
use crate::skeleton::humanoid::Side;
use crate::skeleton::names::Part;

/// Fallback hips search for rigs whose legs hang off a joint lying *below*
/// them (VRM Add-on's `minimal.vrm` puts `hips` at the floor with the legs
/// starting 1 m up; FBX-converted Quaternius rigs hang the legs off a
/// floor-level `Root`). Finds a joint `r` with two child chains that start at
/// least `0.2 H` above `r` and drop at least `0.3 H` from their start (legs);
/// the pelvis is `r`'s other child reaching highest whose position lies
/// within `0.15 H` of the leg tops' mean height (`r` itself when there is
/// none). Returns `(r, pelvis, [leg_a, leg_b])`, legs by lowest reach.
pub(super) fn floor_root_hips(geo: &Geo) -> Option<(usize, usize, Vec<usize>)> {
    let h = geo.h;
    let rising_legs = |j: usize| -> Vec<usize> {
        let y = geo.pos[j].y;
        let mut v: Vec<usize> = geo
            .kids(j)
            .into_iter()
            .filter(|&c| {
                let yc = geo.pos[c].y;
                geo.subtree(c).len() >= 2 && yc > y + 0.2 * h && geo.min_y(c) < yc - 0.3 * h
            })
            .collect();
        v.sort_by(|&a, &b| geo.min_y(a).total_cmp(&geo.min_y(b)));
        v
    };
    let second_low = |j: usize| {
        rising_legs(j)
            .get(1)
            .map_or(f32::INFINITY, |&c| geo.min_y(c))
    };
    let root = (0..geo.pos.len())
        .filter(|&j| geo.active[j] && rising_legs(j).len() >= 2)
        .min_by(|&a, &b| second_low(a).total_cmp(&second_low(b)))?;
    let legs: Vec<usize> = rising_legs(root).into_iter().take(2).collect();
    let top_y = legs.iter().map(|&c| geo.pos[c].y).sum::<f32>() / legs.len() as f32;
    let pelvis = geo
        .kids(root)
        .into_iter()
        .filter(|c| !legs.contains(c) && (geo.pos[*c].y - top_y).abs() < 0.15 * h)
        .max_by(|&a, &b| geo.max_y(a).total_cmp(&geo.max_y(b)))
        .unwrap_or(root);
    Some((root, pelvis, legs))
}

/// A foot joint for a leg whose chain stops at the knee (`upper → lower`,
/// nothing below): IK-style rigs (Quaternius) parent `Foot.L` to the floor
/// root instead of the lower leg. Candidates are active, non-helper joints
/// outside the leg, the `exclude`d joints (hips and its ancestors) and their
/// subtrees' mapped parts, on the leg's `side`, lying below the knee by 0.5–1.6
/// thigh lengths within 40° of the thigh's direction; a name saying `foot` on
/// that side wins, else the one nearest the predicted ankle (knee + the thigh
/// vector).
pub(super) fn detached_foot(
    geo: &Geo,
    upper: usize,
    lower: usize,
    side: Side,
    side_of: impl Fn(Vec3) -> Side,
    exclude: &[usize],
) -> Option<usize> {
    let (hip, knee) = (geo.pos[upper], geo.pos[lower]);
    let thigh = knee - hip;
    let len = thigh.length();
    if len <= 1e-6 {
        return None;
    }
    let leg = geo.subtree(upper);
    let ankle = knee + thigh;
    let ok = |j: usize| {
        let d = geo.pos[j] - knee;
        let drop = -d.y;
        geo.active[j]
            && !geo.hints[j].helper
            && !geo.hints[j].nub
            && !leg.contains(&j)
            && !exclude.contains(&j)
            && side_of(geo.pos[j]) == side
            && (0.5 * len..1.6 * len).contains(&drop)
            && d.normalize_or_zero().dot(thigh / len) > 40f32.to_radians().cos()
    };
    let named =
        |j: usize| geo.part(j) == Some(Part::Foot) && geo.hints[j].side.is_none_or(|s| s == side);
    (0..geo.pos.len()).filter(|&j| ok(j)).min_by(|&a, &b| {
        let key = |j: usize| (u8::from(!named(j)), geo.pos[j].distance(ankle));
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    })
}

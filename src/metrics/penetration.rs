//! Interpenetration: how much of one body part is inside another.
//!
//! For a set of *query* vertices (e.g. hand and forearm) and a *target*
//! surface (the triangles of the other regions, see
//! [`super::contact::triangle_region`] for how triangles get a region), a
//! query vertex is inside when the generalised winding number of the target
//! at it is ≥ ½ (the fast hierarchical number of
//! [`TriangleBvh::winding_number_fast`] with β = 3, recomputed exactly when
//! it lies within 0.1 of ½). The winding number stays meaningful on the
//! open surface left when the query regions are cut out of the body (it
//! degrades smoothly across the cut). The depth of an inside vertex is its
//! distance to the target surface (cm).
//!
//! Limitation: where a query region joins the target (the wrist seam for a
//! hand against the forearm), vertices on the seam sit on the cut and their
//! winding number is ill-defined; exclude adjacent regions from the target
//! (the finger variant does so by the parent rule).

use glam::Vec3;

use crate::error::{Error, Result};
use crate::geometry::TriangleBvh;
use crate::skeleton::HumanBone;

use super::contact::{triangle_region, RegionMeshes};

/// Result of a penetration query.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PenetrationReport {
    /// Number of query vertices tested.
    pub query_vertices: usize,
    /// How many were inside the target.
    pub inside_vertices: usize,
    /// `inside_vertices / query_vertices` (0 when there is no query vertex).
    pub inside_share: f32,
    /// Depth of the deepest inside vertex, cm (0 when none is inside).
    pub max_depth_cm: f32,
    /// Index of the deepest inside vertex.
    pub deepest_vertex: Option<u32>,
}

impl PenetrationReport {
    /// Adds `o`'s counts to `self` (the share is recomputed; the deepest
    /// vertex is the deeper of the two).
    pub fn merge(&mut self, o: PenetrationReport) {
        self.query_vertices += o.query_vertices;
        self.inside_vertices += o.inside_vertices;
        if o.max_depth_cm > self.max_depth_cm {
            self.max_depth_cm = o.max_depth_cm;
            self.deepest_vertex = o.deepest_vertex;
        }
        self.update_share();
    }

    /// Notes that query vertex `vertex` is inside at `depth_cm` (counted by
    /// the caller in `inside_vertices`): it becomes the deepest vertex when
    /// it is the first or deeper than the deepest so far.
    pub fn note_inside_depth(&mut self, vertex: u32, depth_cm: f32) {
        if self.deepest_vertex.is_none() || depth_cm > self.max_depth_cm {
            self.max_depth_cm = depth_cm;
            self.deepest_vertex = Some(vertex);
        }
    }

    /// Sets `inside_share` from the counts (0 without query vertices).
    pub fn update_share(&mut self) {
        self.inside_share = if self.query_vertices > 0 {
            self.inside_vertices as f32 / self.query_vertices as f32
        } else {
            0.0
        };
    }
}

fn check(positions: &[Vec3], indices: &[u32], labels: &[u16]) -> Result<()> {
    if positions.len() != labels.len() {
        return Err(Error::invalid(
            "penetration",
            format!("{} positions vs {} labels", positions.len(), labels.len()),
        ));
    }
    if indices.len() % 3 != 0 {
        return Err(Error::invalid(
            "penetration",
            format!(
                "{} indices is not a whole number of triangles",
                indices.len()
            ),
        ));
    }
    if let Some(t) = indices
        .chunks_exact(3)
        .position(|t| t.iter().any(|&i| i as usize >= positions.len()))
    {
        return Err(Error::invalid(
            format!("penetration, triangle {t}"),
            format!("vertex index out of range of {} positions", positions.len()),
        ));
    }
    Ok(())
}

/// Whether `p` is inside `target` (winding number ≥ ½, see the module docs).
pub fn is_inside(target: &TriangleBvh, p: Vec3) -> bool {
    let mut w = target.winding_number_fast(p, 3.0);
    if (w - 0.5).abs() < 0.1 {
        w = target.winding_number_exact(p);
    }
    w >= 0.5
}

fn run(
    positions: &[Vec3],
    indices: &[u32],
    labels: &[u16],
    is_query: &dyn Fn(u16) -> bool,
    is_target: &dyn Fn(u16) -> bool,
    bvh: &mut TriangleBvh,
    tris: &mut Vec<u32>,
) -> PenetrationReport {
    tris.clear();
    for t in indices.chunks_exact(3) {
        if is_target(triangle_region(
            labels[t[0] as usize],
            labels[t[1] as usize],
            labels[t[2] as usize],
        )) {
            tris.extend_from_slice(t);
        }
    }
    bvh.rebuild(positions, tris);
    let mut r = PenetrationReport::default();
    for (v, (&p, &l)) in positions.iter().zip(labels).enumerate() {
        if !is_query(l) || is_target(l) {
            continue;
        }
        r.query_vertices += 1;
        if bvh.is_empty() || !is_inside(bvh, p) {
            continue;
        }
        r.inside_vertices += 1;
        let depth_cm = bvh.closest_point(p).map_or(0.0, |h| h.distance() * 100.0);
        r.note_inside_depth(v as u32, depth_cm);
    }
    r.update_share();
    r
}

/// Penetration of the vertices whose label satisfies `is_query` into the
/// surface of the triangles whose region satisfies `is_target` (see the
/// module docs). A vertex whose label is in both sets is not tested.
/// `positions` in metres (e.g. skinned), one label per vertex.
///
/// # Errors
/// When `positions` and `labels` differ in length, `indices` is not a whole
/// number of triangles, or an index is out of range.
pub fn penetration(
    positions: &[Vec3],
    indices: &[u32],
    labels: &[u16],
    is_query: impl Fn(u16) -> bool,
    is_target: impl Fn(u16) -> bool,
) -> Result<PenetrationReport> {
    check(positions, indices, labels)?;
    Ok(run(
        positions,
        indices,
        labels,
        &is_query,
        &is_target,
        &mut TriangleBvh::default(),
        &mut Vec::new(),
    ))
}

/// Penetration of fingers into other fingers and the palms: for each region
/// whose bone (`region_bones[label]`) is a finger segment, its vertices are
/// tested against the triangles of every finger and hand (palm) region
/// except the segments of the same finger and the region of the segment's
/// parent bone (so the first segment is not tested against its own palm, to
/// which it is attached). The reports of all finger regions are merged.
///
/// # Errors
/// As [`penetration`].
pub fn finger_penetration(
    positions: &[Vec3],
    indices: &[u32],
    labels: &[u16],
    region_bones: &[Option<HumanBone>],
) -> Result<PenetrationReport> {
    check(positions, indices, labels)?;
    let bone = |r: u16| region_bones.get(r as usize).copied().flatten();
    let present = |b: HumanBone| region_bones.contains(&Some(b));
    let (mut bvh, mut tris) = (TriangleBvh::default(), Vec::new());
    let mut total = PenetrationReport::default();
    for (q, qb) in region_bones.iter().enumerate() {
        let Some((side, digit, _)) = qb.and_then(|b| b.finger()) else {
            continue;
        };
        let parent = qb.and_then(|b| b.parent_in(present));
        let q = q as u16;
        let is_target = |r: u16| match bone(r) {
            Some(b) if Some(b) == parent => false,
            Some(b) => match b.finger() {
                Some((s, d, _)) => !(s == side && d == digit),
                None => matches!(b, HumanBone::LeftHand | HumanBone::RightHand),
            },
            None => false,
        };
        total.merge(run(
            positions,
            indices,
            labels,
            &|l| l == q,
            &is_target,
            &mut bvh,
            &mut tris,
        ));
    }
    Ok(total)
}

/// Penetration of the vertices of region `query` into the union of the
/// regions satisfying `is_target` (never `query` itself), reusing the
/// per-region BVHs of `meshes` (updated for `positions`) instead of building
/// one for the target: the generalised winding number is additive over
/// triangle sets, so the target's number at a vertex is the sum of the
/// regions' ([`TriangleBvh::winding_number_fast`], β = 3, recomputed
/// exactly when the sum lies within 0.1 of ½, as [`is_inside`]). The depth
/// of an inside vertex is its distance to the nearest target region
/// surface, cm. Allocation-free.
pub fn region_penetration(
    meshes: &RegionMeshes,
    positions: &[Vec3],
    query: u16,
    is_target: impl Fn(u16) -> bool,
) -> PenetrationReport {
    let n = meshes.region_count() as u16;
    let targets = || {
        (0..n)
            .filter(|&r| r != query && is_target(r))
            .filter_map(|r| meshes.region_bvh(r))
            .filter(|b| !b.is_empty())
    };
    let mut rep = PenetrationReport::default();
    if targets().next().is_none() {
        rep.query_vertices = meshes.region_vertices(query).len();
        return rep;
    }
    for &v in meshes.region_vertices(query) {
        let Some(&p) = positions.get(v as usize) else {
            continue;
        };
        rep.query_vertices += 1;
        let mut w: f32 = targets().map(|b| b.winding_number_fast(p, 3.0)).sum();
        if (w - 0.5).abs() < 0.1 {
            w = targets().map(|b| b.winding_number_exact(p)).sum();
        }
        if !(w >= 0.5) {
            continue;
        }
        rep.inside_vertices += 1;
        let depth_cm = targets()
            .filter_map(|b| b.closest_point(p))
            .map(|h| h.distance() * 100.0)
            .fold(f32::INFINITY, f32::min);
        let depth_cm = if depth_cm.is_finite() { depth_cm } else { 0.0 };
        rep.note_inside_depth(v, depth_cm);
    }
    rep.update_share();
    rep
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_2, TAU};

    /// A closed, outward-oriented capsule about the Y axis: radius `r`,
    /// cylinder from `y0 − half` to `y0 + half`, `seg` columns around and
    /// `rings` rings per hemisphere. Returns positions and triangles.
    pub(crate) fn capsule(
        centre: Vec3,
        r: f32,
        half: f32,
        seg: usize,
        rings: usize,
    ) -> (Vec<Vec3>, Vec<u32>) {
        // Rings from bottom to top: (y, radius).
        let mut profile = Vec::new();
        for i in 1..=rings {
            let phi = -FRAC_PI_2 + FRAC_PI_2 * i as f32 / rings as f32;
            profile.push((-half + r * phi.sin(), r * phi.cos()));
        }
        for i in 0..rings {
            let phi = FRAC_PI_2 * i as f32 / rings as f32;
            profile.push((half + r * phi.sin(), r * phi.cos()));
        }
        let mut p = vec![centre + Vec3::new(0.0, -half - r, 0.0)];
        for &(y, rad) in &profile {
            for j in 0..seg {
                let a = TAU * j as f32 / seg as f32;
                p.push(centre + Vec3::new(rad * a.cos(), y, -rad * a.sin()));
            }
        }
        p.push(centre + Vec3::new(0.0, half + r, 0.0));
        let top = (p.len() - 1) as u32;
        let ring = |k: usize, j: usize| (1 + k * seg + j % seg) as u32;
        let mut t = Vec::new();
        for j in 0..seg {
            // Bottom fan, seen from below counter-clockwise.
            t.extend([0, ring(0, j + 1), ring(0, j)]);
            t.extend([
                top,
                ring(profile.len() - 1, j),
                ring(profile.len() - 1, j + 1),
            ]);
        }
        for k in 0..profile.len() - 1 {
            for j in 0..seg {
                let (a, b, c, d) = (
                    ring(k, j),
                    ring(k, j + 1),
                    ring(k + 1, j + 1),
                    ring(k + 1, j),
                );
                t.extend([a, b, c, a, c, d]);
            }
        }
        (p, t)
    }

    #[test]
    fn capsule_is_closed_and_outward() {
        // Winding number 1 inside, 0 outside: the orientation the tests rely
        // on.
        let (p, t) = capsule(Vec3::ZERO, 0.05, 0.1, 32, 8);
        let bvh = TriangleBvh::new(&p, &t);
        assert!((bvh.winding_number_exact(Vec3::ZERO) - 1.0).abs() < 1e-4);
        assert!(bvh.winding_number_exact(Vec3::new(0.2, 0.0, 0.0)).abs() < 1e-4);
    }

    #[test]
    fn two_cm_inside_a_capsule_is_two_cm_deep() {
        // Radius 5 cm, 32 columns: the flat faces of the cylinder lie at the
        // inradius r·cos(π/32) = 4.976 cm. A point 3 cm from the axis towards
        // a face centre is r·cos(π/32) − 3 cm from it: 2 cm minus at most the
        // tessellation error r(1 − cos(π/32)) = 0.024 cm.
        let r = 0.05;
        let seg = 32;
        let (mut p, t) = capsule(Vec3::ZERO, r, 0.1, seg, 8);
        let mut labels = vec![1u16; p.len()];
        let a = TAU * 0.5 / seg as f32;
        p.push(Vec3::new(0.03 * a.cos(), 0.0, -0.03 * a.sin()));
        labels.push(0);
        p.push(Vec3::new(0.08, 0.0, 0.0)); // outside
        labels.push(0);
        let rep = penetration(&p, &t, &labels, |l| l == 0, |l| l == 1).unwrap();
        assert_eq!((rep.query_vertices, rep.inside_vertices), (2, 1));
        assert_eq!(rep.inside_share, 0.5);
        let err_bound_cm = 100.0 * r * (1.0 - (std::f32::consts::PI / seg as f32).cos());
        assert!(
            rep.max_depth_cm <= 2.0 + 1e-4 && rep.max_depth_cm >= 2.0 - err_bound_cm - 1e-4,
            "{rep:?}"
        );
        assert_eq!(rep.deepest_vertex, Some((p.len() - 2) as u32));
        assert!(penetration(&p, &t, &labels[1..], |l| l == 0, |l| l == 1).is_err());
    }

    #[test]
    fn region_penetration_sums_windings_over_regions() {
        // The capsule of the depth test split into two regions (1 and 2) by
        // the sign of x of each triangle's first vertex: neither half is
        // closed, but their windings add up to the whole capsule's, so the
        // query point 3 cm from the axis (region 0) is inside and 2 cm deep
        // (minus at most the tessellation error, as in the depth test); a
        // point outside is not inside; the query region itself is never a
        // target.
        let r = 0.05;
        let seg = 32;
        let (mut p, t) = capsule(Vec3::ZERO, r, 0.1, seg, 8);
        let mut labels: Vec<u16> = p.iter().map(|q| if q.x >= 0.0 { 1 } else { 2 }).collect();
        let a = TAU * 0.5 / seg as f32;
        p.push(Vec3::new(0.03 * a.cos(), 0.0, -0.03 * a.sin()));
        labels.push(0);
        p.push(Vec3::new(-0.08, 0.0, 0.0));
        labels.push(0);
        let mut m = RegionMeshes::new(&t, &labels).unwrap();
        m.update(&p).unwrap();
        let rep = region_penetration(&m, &p, 0, |_| true);
        assert_eq!((rep.query_vertices, rep.inside_vertices), (2, 1), "{rep:?}");
        let err_bound_cm = 100.0 * r * (1.0 - (std::f32::consts::PI / seg as f32).cos());
        assert!(
            rep.max_depth_cm <= 2.0 + 1e-4 && rep.max_depth_cm >= 2.0 - err_bound_cm - 1e-4,
            "{rep:?}"
        );
        // No target at all: counted, never inside.
        let none = region_penetration(&m, &p, 0, |_| false);
        assert_eq!((none.query_vertices, none.inside_vertices), (2, 0));
    }

    #[test]
    fn finger_into_other_finger_but_not_own_palm() {
        use HumanBone::*;
        // Region 0: an index distal capsule; region 1: a middle distal
        // capsule whose axis runs through the index's surface (overlap 1 cm);
        // region 2: the palm (left hand), far from both; region 3: a thumb
        // metacarpal entirely inside its own palm, which is its parent bone,
        // so the palm is not its target.
        let (p0, t0) = capsule(Vec3::ZERO, 0.01, 0.02, 16, 4);
        let (p1, t1) = capsule(Vec3::new(0.01, 0.0, 0.0), 0.01, 0.02, 16, 4);
        let (p2, t2) = capsule(Vec3::new(0.0, 0.0, 0.5), 0.05, 0.05, 16, 4);
        let (p3, t3) = capsule(Vec3::new(0.0, 0.0, 0.5), 0.01, 0.01, 16, 4);
        let mut p = Vec::new();
        let (mut t, mut l) = (Vec::new(), Vec::new());
        for (k, (pp, tt)) in [(p0, t0), (p1, t1), (p2, t2), (p3, t3)]
            .into_iter()
            .enumerate()
        {
            let base = p.len() as u32;
            t.extend(tt.iter().map(|i| i + base));
            l.extend(std::iter::repeat_n(k as u16, pp.len()));
            p.extend(pp);
        }
        let bones = [
            Some(LeftIndexDistal),
            Some(LeftMiddleDistal),
            Some(LeftHand),
            Some(LeftThumbMetacarpal),
        ];
        let rep = finger_penetration(&p, &t, &l, &bones).unwrap();
        // Every finger vertex is tested; some of the index's and middle's
        // vertices are inside each other; none of the metacarpal's count.
        assert_eq!(rep.query_vertices, l.iter().filter(|&&x| x != 2).count());
        assert!(rep.inside_vertices > 0);
        let deepest = rep.deepest_vertex.unwrap() as usize;
        assert!(l[deepest] == 0 || l[deepest] == 1);
        // Overlap 1 cm: the deepest vertex is at most 1 cm deep.
        assert!(
            rep.max_depth_cm <= 1.0 + 1e-3 && rep.max_depth_cm > 0.5,
            "{rep:?}"
        );
        // Control: the metacarpal is inside the palm, so without the parent
        // exclusion all its vertices would have counted.
        let meta_in_palm = penetration(&p, &t, &l, |x| x == 3, |x| x == 2).unwrap();
        assert_eq!(meta_in_palm.inside_vertices, meta_in_palm.query_vertices);
        let only_meta = finger_penetration(
            &p,
            &t,
            &l,
            &[None, None, Some(LeftHand), Some(LeftThumbMetacarpal)],
        )
        .unwrap();
        assert_eq!(
            (only_meta.query_vertices, only_meta.inside_vertices),
            (l.iter().filter(|&&x| x == 3).count(), 0)
        );
    }
}

//! Contact building blocks on skinned meshes: distances between body
//! regions, contact recall and false contacts.
//!
//! A *region* is a set of vertices sharing a `u16` label (e.g. one per
//! humanoid bone: left index distal, head, belly…). A triangle belongs to the
//! region of the majority of its three vertices (of vertex 0 when all three
//! differ). The distance between regions A and B is the smallest distance
//! from a vertex of A to a triangle of B or from a vertex of B to a triangle
//! of A (metres; both directions, so a fingertip vertex touching the middle
//! of a large face counts). A and B are *in contact* when that distance is
//! ≤ [`CONTACT_DISTANCE_M`] = 1.5 cm.

use glam::Vec3;

use crate::error::{Error, Result};
use crate::geometry::TriangleBvh;
use crate::skeleton::{HumanBone, HUMAN_BONE_COUNT};

/// Two regions closer than this (metres) are in contact: 1.5 cm.
pub const CONTACT_DISTANCE_M: f32 = 0.015;

/// Per-region vertex lists, triangle lists and BVHs of one mesh, for
/// region-to-region distances. Topology is fixed at construction;
/// [`RegionMeshes::update`] rebuilds the BVHs for new (skinned) positions,
/// reusing their buffers.
#[derive(Clone, Debug, Default)]
pub struct RegionMeshes {
    vertex_count: usize,
    vertices: Vec<Vec<u32>>,
    triangles: Vec<Vec<u32>>,
    bvhs: Vec<TriangleBvh>,
    bounds: Vec<(Vec3, Vec3)>,
}

/// The region of a triangle from its vertices' labels (majority; vertex 0
/// when all differ).
pub fn triangle_region(l0: u16, l1: u16, l2: u16) -> u16 {
    if l1 == l2 {
        l1
    } else {
        l0
    }
}

impl RegionMeshes {
    /// Splits the mesh (triangle list `indices`, one label per vertex in
    /// `labels`) into regions `0..=max label` (allocates).
    ///
    /// # Errors
    /// When `indices.len()` is not a multiple of 3 or an index is out of
    /// range of `labels` (the message gives the triangle).
    pub fn new(indices: &[u32], labels: &[u16]) -> Result<Self> {
        if indices.len() % 3 != 0 {
            return Err(Error::invalid(
                "region meshes",
                format!(
                    "{} indices is not a whole number of triangles",
                    indices.len()
                ),
            ));
        }
        let n = labels.len();
        let count = labels.iter().map(|&l| l as usize + 1).max().unwrap_or(0);
        let mut s = Self {
            vertex_count: n,
            vertices: vec![Vec::new(); count],
            triangles: vec![Vec::new(); count],
            bvhs: vec![TriangleBvh::default(); count],
            bounds: vec![(Vec3::ZERO, Vec3::ZERO); count],
        };
        for (v, &l) in labels.iter().enumerate() {
            s.vertices[l as usize].push(v as u32);
        }
        for (t, tri) in indices.chunks_exact(3).enumerate() {
            if tri.iter().any(|&i| i as usize >= n) {
                return Err(Error::invalid(
                    format!("region meshes, triangle {t}"),
                    format!("vertex index out of range of {n} labels"),
                ));
            }
            let r = triangle_region(
                labels[tri[0] as usize],
                labels[tri[1] as usize],
                labels[tri[2] as usize],
            );
            s.triangles[r as usize].extend_from_slice(tri);
        }
        Ok(s)
    }

    /// Number of regions (largest label + 1).
    pub fn region_count(&self) -> usize {
        self.vertices.len()
    }

    /// Vertex indices of `region` (empty when out of range).
    pub fn region_vertices(&self, region: u16) -> &[u32] {
        self.vertices
            .get(region as usize)
            .map_or(&[], |v| v.as_slice())
    }

    /// Triangle list (global vertex indices) of `region` (empty when out of
    /// range).
    pub fn region_triangles(&self, region: u16) -> &[u32] {
        self.triangles
            .get(region as usize)
            .map_or(&[], |v| v.as_slice())
    }

    /// Updates every region's BVH and bounds for `positions` (metres, one
    /// per vertex): built on the first call, refitted after
    /// ([`TriangleBvh::refit`]). Must be called before the distance queries.
    ///
    /// # Errors
    /// When `positions` does not have one entry per label.
    pub fn update(&mut self, positions: &[Vec3]) -> Result<()> {
        if positions.len() != self.vertex_count {
            return Err(Error::invalid(
                "region meshes",
                format!(
                    "{} positions for {} labelled vertices",
                    positions.len(),
                    self.vertex_count
                ),
            ));
        }
        for r in 0..self.region_count() {
            // The tree of the first pose is kept and refitted (exact
            // queries, O(T) per frame instead of a sort).
            self.bvhs[r].refit(positions, &self.triangles[r]);
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            for &v in &self.vertices[r] {
                lo = lo.min(positions[v as usize]);
                hi = hi.max(positions[v as usize]);
            }
            self.bounds[r] = (lo, hi);
        }
        Ok(())
    }

    /// Distance between regions `a` and `b` (see the module docs), metres,
    /// if it is below `max_m`; `None` otherwise or when a region is empty or
    /// out of range. `positions` must be those given to the last
    /// [`RegionMeshes::update`]. Allocation-free.
    pub fn distance(&self, positions: &[Vec3], a: u16, b: u16, max_m: f32) -> Option<f32> {
        self.closest_pair(positions, a, b, max_m).map(|(d, _, _)| d)
    }

    /// The regions' indices when both exist, `positions` fits the mesh and
    /// their bounding boxes are closer than `max_m` (farther apart, no point
    /// can be closer); `None` otherwise.
    fn near_pair(&self, positions: &[Vec3], a: u16, b: u16, max_m: f32) -> Option<(usize, usize)> {
        let (a, b) = (a as usize, b as usize);
        if a >= self.region_count()
            || b >= self.region_count()
            || positions.len() != self.vertex_count
        {
            return None;
        }
        // Bounding boxes farther apart than max_m: no point can be closer.
        let ((alo, ahi), (blo, bhi)) = (self.bounds[a], self.bounds[b]);
        let gap = (blo - ahi).max(alo - bhi).max(Vec3::ZERO);
        (gap.length() < max_m).then_some((a, b))
    }

    /// Whether regions `a` and `b` are within `max_m` (metres) by the
    /// vertex–triangle rule of the module docs: the same answer as
    /// `distance(positions, a, b, max_m).is_some()`, but it stops at the
    /// first vertex closer than `max_m` and skips vertices outside the other
    /// region's bounds grown by `max_m`, so a pair in contact (two regions
    /// sharing a seam) costs a few queries instead of one per vertex.
    /// Allocation-free.
    pub fn any_within(&self, positions: &[Vec3], a: u16, b: u16, max_m: f32) -> bool {
        let Some((a, b)) = self.near_pair(positions, a, b, max_m) else {
            return false;
        };
        let grow = Vec3::splat(max_m);
        for (from, to) in [(a, b), (b, a)] {
            let (lo, hi) = (self.bounds[to].0 - grow, self.bounds[to].1 + grow);
            for &v in &self.vertices[from] {
                let p = positions[v as usize];
                if p.cmplt(lo).any() || p.cmpgt(hi).any() {
                    continue;
                }
                if self.bvhs[to].closest_point_within(p, max_m).is_some() {
                    return true;
                }
            }
        }
        false
    }

    /// The closest pair of points between regions `a` and `b` (see the
    /// module docs for the vertex–triangle rule) if their distance is below
    /// `max_m`: `(distance_m, point_on_a, point_on_b)`, world metres. `None`
    /// as [`RegionMeshes::distance`]. Allocation-free.
    ///
    /// Identity: [`RegionMeshes::distance`] is this pair's distance, and
    /// `|point_on_a − point_on_b|` equals it (to rounding).
    pub fn closest_pair(
        &self,
        positions: &[Vec3],
        a: u16,
        b: u16,
        max_m: f32,
    ) -> Option<(f32, Vec3, Vec3)> {
        let (a, b) = self.near_pair(positions, a, b, max_m)?;
        let mut best = max_m;
        let mut out = None;
        for (from, to, a_is_vertex) in [(a, b, true), (b, a, false)] {
            for &v in &self.vertices[from] {
                let p = positions[v as usize];
                if let Some(hit) = self.bvhs[to].closest_point_within(p, best) {
                    best = hit.distance();
                    out = Some(if a_is_vertex {
                        (best, p, hit.point)
                    } else {
                        (best, hit.point, p)
                    });
                }
            }
        }
        out
    }

    /// The BVH of `region`'s triangles (as of the last
    /// [`RegionMeshes::update`]); `None` when out of range.
    pub fn region_bvh(&self, region: u16) -> Option<&TriangleBvh> {
        self.bvhs.get(region as usize)
    }

    /// Axis-aligned bounds `(min, max)` of `region`'s vertices, metres (as of
    /// the last update; inverted — min > max — when the region is empty).
    pub fn region_bounds(&self, region: u16) -> Option<(Vec3, Vec3)> {
        self.bounds.get(region as usize).copied()
    }

    /// Lowest vertex of `region` (smallest y), if the region has vertices.
    pub fn lowest_vertex(&self, positions: &[Vec3], region: u16) -> Option<Vec3> {
        self.region_vertices(region)
            .iter()
            .filter_map(|&v| positions.get(v as usize).copied())
            .min_by(|p, q| p.y.total_cmp(&q.y))
    }

    /// Whether regions `a` and `b` are within [`CONTACT_DISTANCE_M`].
    pub fn in_contact(&self, positions: &[Vec3], a: u16, b: u16) -> bool {
        self.any_within(positions, a, b, CONTACT_DISTANCE_M * (1.0 + 1e-6))
    }

    /// All region pairs `(a, b)`, `a < b`, in contact, in increasing order.
    pub fn contact_pairs(&self, positions: &[Vec3]) -> Vec<(u16, u16)> {
        let n = self.region_count() as u16;
        let mut out = Vec::new();
        for a in 0..n {
            for b in a + 1..n {
                if self.in_contact(positions, a, b) {
                    out.push((a, b));
                }
            }
        }
        out
    }
}

/// Contact recall: of the frames where the ground truth has the contact
/// (`gt_frames[f]`), the share where the output has it too (`hit_frames[f]`).
/// `None` when the ground truth never has it.
///
/// # Errors
/// When the two slices differ in length.
pub fn contact_recall(gt_frames: &[bool], hit_frames: &[bool]) -> Result<Option<f32>> {
    if gt_frames.len() != hit_frames.len() {
        return Err(Error::invalid(
            "contact recall",
            format!(
                "{} ground-truth frames vs {} output frames",
                gt_frames.len(),
                hit_frames.len()
            ),
        ));
    }
    let gt = gt_frames.iter().filter(|&&g| g).count();
    let hit = gt_frames
        .iter()
        .zip(hit_frames)
        .filter(|(&g, &h)| g && h)
        .count();
    Ok((gt > 0).then(|| hit as f32 / gt as f32))
}

/// Whether two bones' regions are adjacent on the body, so that their
/// proximity is anatomy rather than a contact. `present` says which bones
/// the region table has (parents are taken through absent bones, as
/// [`HumanBone::parent_in`]). Adjacent when:
/// 1. the bones are the same;
/// 2. one is the (present) parent of the other — upper arm and forearm at
///    the elbow, palm and each finger's first segment, neck and head;
/// 3. both are segments of the same finger of the same hand;
/// 4. they are siblings (same present parent) not on opposite sides —
///    neighbouring fingers' first segments, neck and shoulders, spine and
///    thighs; left and right siblings (the two thighs, the two shoulders) are
///    *not* adjacent, so thigh-on-thigh counts as a contact.
pub fn bones_adjacent(a: HumanBone, b: HumanBone, present: impl Fn(HumanBone) -> bool) -> bool {
    if a == b {
        return true;
    }
    let (pa, pb) = (a.parent_in(&present), b.parent_in(&present));
    if pa == Some(b) || pb == Some(a) {
        return true;
    }
    if let (Some((sa, da, _)), Some((sb, db, _))) = (a.finger(), b.finger()) {
        if sa == sb && da == db {
            return true;
        }
    }
    let opposite = matches!((a.side(), b.side()), (Some(x), Some(y)) if x != y);
    pa.is_some() && pa == pb && !opposite
}

/// Region pairs in contact that are neither in `ground_truth` (unordered
/// pairs) nor adjacent by [`bones_adjacent`] through `region_bones`
/// (`region_bones[label]`: the bone a region belongs to; regions without a
/// bone, or beyond the table, are adjacent to nothing). Pairs `(a, b)` with
/// `a < b`, in increasing order. `meshes` must be updated for `positions`.
pub fn false_contacts(
    meshes: &RegionMeshes,
    positions: &[Vec3],
    region_bones: &[Option<HumanBone>],
    ground_truth: &[(u16, u16)],
) -> Vec<(u16, u16)> {
    let mut present = [false; HUMAN_BONE_COUNT];
    for b in region_bones.iter().flatten() {
        present[b.index()] = true;
    }
    let bone = |r: u16| region_bones.get(r as usize).copied().flatten();
    meshes
        .contact_pairs(positions)
        .into_iter()
        .filter(|&(a, b)| {
            !ground_truth
                .iter()
                .any(|&(x, y)| (x, y) == (a, b) || (y, x) == (a, b))
        })
        .filter(|&(a, b)| match (bone(a), bone(b)) {
            (Some(x), Some(y)) => !bones_adjacent(x, y, |h| present[h.index()]),
            _ => true,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit-ish squares (2 triangles each), region 0 in y = 0 and
    /// region 1 in y = `gap`, overlapping in x, z.
    fn two_plates(gap: f32) -> (Vec<Vec3>, Vec<u32>, Vec<u16>) {
        let sq = |y: f32| {
            [
                Vec3::new(0.0, y, 0.0),
                Vec3::new(0.1, y, 0.0),
                Vec3::new(0.1, y, 0.1),
                Vec3::new(0.0, y, 0.1),
            ]
        };
        let positions: Vec<Vec3> = sq(0.0).into_iter().chain(sq(gap)).collect();
        let indices = vec![0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7];
        (positions, indices, vec![0, 0, 0, 0, 1, 1, 1, 1])
    }

    #[test]
    fn one_cm_is_contact_two_is_not() {
        // Parallel plates: every vertex of one is exactly `gap` from the
        // other's plane, inside its square.
        for (gap, contact) in [(0.01, true), (0.02, false), (0.015, true)] {
            let (p, i, l) = two_plates(gap);
            let mut m = RegionMeshes::new(&i, &l).unwrap();
            m.update(&p).unwrap();
            assert_eq!(m.in_contact(&p, 0, 1), contact, "gap {gap}");
            let d = m.distance(&p, 0, 1, 1.0).unwrap();
            assert!((d - gap).abs() < 1e-6, "{d}");
        }
    }

    #[test]
    fn vertex_to_face_both_directions() {
        // A single vertex region (no triangles) 1 cm above the middle of a
        // plate: found through the plate's BVH only (B → A direction).
        let (mut p, i, mut l) = two_plates(0.5);
        p.push(Vec3::new(0.05, 0.01, 0.05));
        l.push(2);
        let mut m = RegionMeshes::new(&i, &l).unwrap();
        m.update(&p).unwrap();
        assert!((m.distance(&p, 2, 0, 1.0).unwrap() - 0.01).abs() < 1e-6);
        assert!((m.distance(&p, 0, 2, 1.0).unwrap() - 0.01).abs() < 1e-6);
        assert_eq!(m.contact_pairs(&p), vec![(0, 2)]);
        assert!(m.update(&p[1..]).is_err());
        assert!(RegionMeshes::new(&[0, 1], &l).is_err());
        assert!(RegionMeshes::new(&[0, 1, 99], &l).is_err());
    }

    #[test]
    fn closest_pair_points_lie_on_each_region() {
        // Plates 1 cm apart: the closest points differ by exactly the gap
        // along +y, one on each plate (y = 0 on region 0, y = 0.01 on 1).
        let (p, i, l) = two_plates(0.01);
        let mut m = RegionMeshes::new(&i, &l).unwrap();
        m.update(&p).unwrap();
        let (d, pa, pb) = m.closest_pair(&p, 0, 1, 1.0).unwrap();
        assert!((d - 0.01).abs() < 1e-6);
        assert!(pa.y.abs() < 1e-6 && (pb.y - 0.01).abs() < 1e-6, "{pa} {pb}");
        assert!(((pb - pa).length() - d).abs() < 1e-6);
        let (_, qa, qb) = m.closest_pair(&p, 1, 0, 1.0).unwrap();
        assert!((qa.y - 0.01).abs() < 1e-6 && qb.y.abs() < 1e-6);
        assert!(m.closest_pair(&p, 0, 1, 0.005).is_none());
        assert_eq!(m.lowest_vertex(&p, 1).unwrap().y, 0.01);
    }

    #[test]
    fn any_within_agrees_with_distance() {
        // Plates `gap` apart (and a lone vertex 1 cm over the middle of
        // region 0): within `max` exactly when the distance is below it,
        // whichever side is queried first.
        for gap in [0.005f32, 0.0149, 0.02, 0.3] {
            let (mut p, i, mut l) = two_plates(gap);
            p.push(Vec3::new(0.05, -0.01, 0.05));
            l.push(2);
            let mut m = RegionMeshes::new(&i, &l).unwrap();
            m.update(&p).unwrap();
            for (a, b) in [(0, 1), (1, 0), (0, 2), (2, 1)] {
                for max in [0.011f32, 0.015, 0.025] {
                    assert_eq!(
                        m.any_within(&p, a, b, max),
                        m.distance(&p, a, b, max).is_some(),
                        "gap {gap} pair {a},{b} max {max}"
                    );
                }
            }
        }
    }

    #[test]
    fn recall() {
        // 3 of the 4 ground-truth frames are hit: 0.75 (the extra hit on a
        // non-contact frame does not count).
        let gt = [true, true, false, true, true, false];
        let hit = [true, false, true, true, true, false];
        assert_eq!(contact_recall(&gt, &hit).unwrap(), Some(0.75));
        assert_eq!(contact_recall(&[false; 3], &[true; 3]).unwrap(), None);
        assert!(contact_recall(&gt, &hit[1..]).is_err());
    }

    #[test]
    fn adjacency_rule() {
        use HumanBone::*;
        let all = |_: HumanBone| true;
        assert!(bones_adjacent(LeftUpperArm, LeftLowerArm, all));
        assert!(bones_adjacent(LeftIndexDistal, LeftIndexProximal, all));
        assert!(bones_adjacent(LeftHand, LeftMiddleProximal, all));
        assert!(bones_adjacent(LeftIndexProximal, LeftMiddleProximal, all));
        assert!(bones_adjacent(Neck, LeftShoulder, all));
        assert!(!bones_adjacent(LeftHand, LeftIndexDistal, all));
        assert!(!bones_adjacent(LeftIndexDistal, LeftMiddleDistal, all));
        assert!(!bones_adjacent(LeftUpperLeg, RightUpperLeg, all));
        assert!(!bones_adjacent(LeftIndexDistal, RightIndexDistal, all));
        assert!(!bones_adjacent(LeftHand, Head, all));
        // Without UpperChest and Chest, the neck's parent is the spine.
        assert!(bones_adjacent(Neck, Spine, |b| b != UpperChest && b != Chest));
    }

    #[test]
    fn false_contacts_respect_truth_and_adjacency() {
        let (p, i, l) = two_plates(0.01);
        let mut m = RegionMeshes::new(&i, &l).unwrap();
        m.update(&p).unwrap();
        use HumanBone::*;
        // Forearm on upper arm: adjacent, not false.
        assert!(false_contacts(&m, &p, &[Some(LeftUpperArm), Some(LeftLowerArm)], &[]).is_empty());
        // Hand on head: false unless in the ground truth (either order).
        assert_eq!(
            false_contacts(&m, &p, &[Some(LeftHand), Some(Head)], &[]),
            vec![(0, 1)]
        );
        assert!(false_contacts(&m, &p, &[Some(LeftHand), Some(Head)], &[(1, 0)]).is_empty());
        // Unknown bones: a contact is a false one.
        assert_eq!(false_contacts(&m, &p, &[], &[]), vec![(0, 1)]);
    }
}

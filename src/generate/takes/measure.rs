//! Skinning the generated body for a pose and measuring the gap between two
//! of its regions (or a region and the floor `y = 0`): the ground truth of the
//! takes is decided from these measurements, and the tests re-run them on the
//! re-read BVH files.

use glam::{Affine3A, Vec3};

use crate::error::Result;
use crate::generate::{GeneratedBody, Region};
use crate::geometry::{inverse_rest_world, skin_matrices, skin_positions, TriangleBvh};
use crate::skeleton::Pose;

/// Per-region index lists of the generated mesh (built once per body).
#[derive(Clone, Debug)]
pub struct RegionIndex {
    /// Vertex indices of each region (`Region::code()` order).
    pub vertices: Vec<Vec<u32>>,
    /// Triangle index lists (3 per triangle) of each region: triangles with
    /// at least one vertex in the region.
    pub triangles: Vec<Vec<u32>>,
    /// Index lists of the closed shells containing any vertex of each region
    /// (their union is the region's "inside").
    pub shell_triangles: Vec<Vec<u32>>,
}

impl RegionIndex {
    /// Indexes `body`'s mesh by region (allocates).
    pub fn new(body: &GeneratedBody) -> Self {
        let mesh = body.mesh();
        let n = Region::ALL.len();
        let mut vertices = vec![Vec::new(); n];
        for (i, r) in mesh.regions.iter().enumerate() {
            vertices[*r as usize].push(i as u32);
        }
        let mut triangles = vec![Vec::new(); n];
        let mut shell_sets: Vec<Vec<usize>> = vec![Vec::new(); n];
        for t in mesh.indices.chunks_exact(3) {
            let mut seen: [u16; 3] = [u16::MAX; 3];
            for (k, v) in t.iter().enumerate() {
                let r = mesh.regions[*v as usize];
                if !seen[..k].contains(&r) {
                    triangles[r as usize].extend_from_slice(t);
                }
                seen[k] = r;
            }
        }
        for (s, shell) in body.shells.iter().enumerate() {
            for v in shell.vertices.clone() {
                let r = mesh.regions[v] as usize;
                if !shell_sets[r].contains(&s) {
                    shell_sets[r].push(s);
                }
            }
        }
        let shell_triangles = shell_sets
            .iter()
            .map(|set| {
                let mut out = Vec::new();
                for &s in set {
                    let tr = body.shells[s].triangles.clone();
                    out.extend_from_slice(&mesh.indices[3 * tr.start..3 * tr.end]);
                }
                out
            })
            .collect();
        Self {
            vertices,
            triangles,
            shell_triangles,
        }
    }
}

/// The body posed: world transforms and skinned vertex positions (metres).
#[derive(Clone, Debug)]
pub struct Posed {
    /// World transform of each joint.
    pub world_from_joint: Vec<Affine3A>,
    /// Skinned vertex positions, world.
    pub positions_ws: Vec<Vec3>,
}

/// Skins `body` for poses (holds the inverse bind matrices and scratch).
#[derive(Clone, Debug)]
pub struct Skinner {
    inverse_rest: Vec<Affine3A>,
    skin_from_bind: Vec<Affine3A>,
}

impl Skinner {
    /// A skinner for `body` (allocates).
    pub fn new(body: &GeneratedBody) -> Self {
        let inverse_rest = inverse_rest_world(&body.avatar.skeleton);
        let skin_from_bind = vec![Affine3A::IDENTITY; inverse_rest.len()];
        Self {
            inverse_rest,
            skin_from_bind,
        }
    }

    /// FK and skinning of `pose` (one rotation per joint of the body's skeleton).
    pub fn pose(&mut self, body: &GeneratedBody, pose: &Pose) -> Result<Posed> {
        let sk = &body.avatar.skeleton;
        let mut world_from_joint = vec![Affine3A::IDENTITY; sk.len()];
        sk.world_transforms(pose, &mut world_from_joint);
        skin_matrices(
            &world_from_joint,
            &self.inverse_rest,
            &mut self.skin_from_bind,
        );
        let mut positions_ws = vec![Vec3::ZERO; body.mesh().positions.len()];
        skin_positions(body.mesh(), &self.skin_from_bind, &mut positions_ws)?;
        Ok(Posed {
            world_from_joint,
            positions_ws,
        })
    }
}

/// The gap between two regions in one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    /// Smallest distance between a vertex of one region and the triangles
    /// of the other (both ways), metres.
    pub distance_m: f32,
    /// Deepest vertex of one region inside the other's shells (generalised
    /// winding number > ½) whose closest point on those shells is on the
    /// other region, as that distance, metres; 0 when none is inside.
    pub penetration_m: f32,
    /// The closest vertex (index in the mesh) of the region measured from.
    pub vertex: u32,
    /// `true` when `vertex` belongs to region `a` (then `point_ws` is on `b`).
    pub vertex_in_a: bool,
    /// The closest point on the other region's triangles, world.
    pub point_ws: Vec3,
    /// The three mesh vertices of the triangle holding `point_ws`.
    pub triangle_vertices: [u32; 3],
    /// Barycentric coordinates of `point_ws` in `triangle`.
    pub barycentric: Vec3,
}

impl Gap {
    /// Signed gap: `distance_m`, or `−penetration_m` when penetrating.
    pub fn signed_m(&self) -> f32 {
        if self.penetration_m > 0.0 {
            -self.penetration_m
        } else {
            self.distance_m
        }
    }
}

type Nearest = (f32, u32, Vec3, [u32; 3], Vec3);

/// Closest vertex of `from` to the triangles `tris` of the other region
/// (BVH `bvh` over them).
fn nearest(
    index: &RegionIndex,
    from: Region,
    tris: &[u32],
    bvh: &TriangleBvh,
    p: &[Vec3],
) -> Option<Nearest> {
    let mut best: Option<Nearest> = None;
    for &v in &index.vertices[from.code() as usize] {
        let lim = best.map_or(f32::INFINITY, |b| b.0);
        if let Some(h) = bvh.closest_point_within(p[v as usize], lim) {
            let d = h.distance();
            if best.is_none_or(|b| d < b.0) {
                // `h.triangle` indexes the region's list; map back to the mesh.
                let t = &tris[3 * h.triangle..3 * h.triangle + 3];
                best = Some((d, v, h.point, [t[0], t[1], t[2]], h.barycentric));
            }
        }
    }
    best
}

/// Deepest vertex of `from` inside the shells of `into` whose closest point
/// on those shells lies on a triangle of `into` (so a palm pressed into the
/// nose does not count as penetrating the lips, which share the head
/// shell): every vertex of `from` inside the shells' bounding box is tested
/// (signed distance to the shells, inside by generalised winding number),
/// so the depth is not capped by any search radius. The shell BVH is built
/// only once a vertex is in the box.
fn depth(index: &RegionIndex, from: Region, into: Region, p: &[Vec3]) -> f32 {
    let shell_tris = &index.shell_triangles[into.code() as usize];
    let own = &index.vertices[into.code() as usize];
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &v in shell_tris {
        lo = lo.min(p[v as usize]);
        hi = hi.max(p[v as usize]);
    }
    let mut bvh: Option<TriangleBvh> = None;
    let mut deepest = 0.0f32;
    for &v in &index.vertices[from.code() as usize] {
        let q = p[v as usize];
        if q.cmplt(lo).any() || q.cmpgt(hi).any() {
            continue;
        }
        let shell = bvh.get_or_insert_with(|| TriangleBvh::new(p, shell_tris));
        if shell.winding_number_fast(q, 3.0) < 0.4 {
            continue;
        }
        if let Some((sd, hit)) = shell.signed_distance(q) {
            // `own` is sorted (built in vertex order).
            let t = &shell_tris[3 * hit.triangle..3 * hit.triangle + 3];
            if -sd > deepest && t.iter().any(|x| own.binary_search(x).is_ok()) {
                deepest = -sd;
            }
        }
    }
    deepest
}

/// Measures the gap between regions `a` and `b` at skinned positions `p`.
/// The penetration is the deepest vertex of either region inside the
/// other's shells with its closest shell point on the other region, over
/// all their vertices (no search radius).
/// `None` when a region has no vertex.
pub fn region_gap(index: &RegionIndex, a: Region, b: Region, p: &[Vec3]) -> Option<Gap> {
    let (tris_a, tris_b) = (
        &index.triangles[a.code() as usize],
        &index.triangles[b.code() as usize],
    );
    let (bvh_a, bvh_b) = (TriangleBvh::new(p, tris_a), TriangleBvh::new(p, tris_b));
    let ab = nearest(index, a, tris_b, &bvh_b, p)?;
    let ba = nearest(index, b, tris_a, &bvh_a, p)?;
    let (best, in_a) = if ab.0 <= ba.0 {
        (ab, true)
    } else {
        (ba, false)
    };
    let penetration_m = depth(index, a, b, p).max(depth(index, b, a, p));
    Some(Gap {
        distance_m: best.0,
        penetration_m,
        vertex: best.1,
        vertex_in_a: in_a,
        point_ws: best.2,
        triangle_vertices: best.3,
        barycentric: best.4,
    })
}

/// Lowest vertex of region `r` (index and height `y`, metres) at positions `p`.
pub fn lowest_vertex(index: &RegionIndex, r: Region, p: &[Vec3]) -> Option<(u32, f32)> {
    index.vertices[r.code() as usize]
        .iter()
        .map(|&v| (v, p[v as usize].y))
        .min_by(|x, y| x.1.total_cmp(&y.1))
}

/// Indices in `body.shells` of the shells called `names` (unknown names are skipped).
pub fn shells_named(body: &GeneratedBody, names: &[&str]) -> Vec<usize> {
    names
        .iter()
        .filter_map(|n| body.shells.iter().position(|s| s.name == *n))
        .collect()
}

/// Indices in `body.shells` of the arm of `side` from the forearm down
/// (forearm, palm, the five digits), with the upper arm first when
/// `upper_arm` (the shells of one arm that share no joint with the trunk
/// are those without it).
pub fn limb_shells(
    body: &GeneratedBody,
    side: crate::skeleton::Side,
    upper_arm: bool,
) -> Vec<usize> {
    let sfx = if side == crate::skeleton::Side::Left {
        "l"
    } else {
        "r"
    };
    let parts: &[&str] = if upper_arm {
        &[
            "upper_arm",
            "forearm",
            "palm",
            "thumb",
            "index",
            "middle",
            "ring",
            "little",
        ]
    } else {
        &[
            "forearm", "palm", "thumb", "index", "middle", "ring", "little",
        ]
    };
    let names: Vec<String> = parts.iter().map(|p| format!("{p}_{sfx}")).collect();
    let refs: Vec<&str> = names.iter().map(|n| n.as_str()).collect();
    shells_named(body, &refs)
}

/// Deepest interpenetration between two groups of closed shells (indices
/// in `body.shells`) at skinned positions `p`: the deepest vertex of a
/// shell of either group inside the union of the other group's shells
/// (generalised winding number > ½), as `(depth m, vertex)`; `(0, None)`
/// when no vertex is inside. Unlike [`region_gap`] this looks at whole
/// segments (every region of them) and needs no closest point on a given
/// region, so it catches a crossing anywhere along two limbs. The groups
/// should not share a joint (neighbouring shells overlap there by
/// construction).
pub fn shell_group_depth(
    body: &GeneratedBody,
    p: &[Vec3],
    a: &[usize],
    b: &[usize],
) -> (f32, Option<u32>) {
    let tris = |group: &[usize]| -> Vec<u32> {
        let mesh = body.mesh();
        group
            .iter()
            .flat_map(|&s| {
                let t = body.shells[s].triangles.clone();
                mesh.indices[3 * t.start..3 * t.end].iter().copied()
            })
            .collect()
    };
    let mut deepest = (0.0f32, None);
    for (from, into) in [(a, b), (b, a)] {
        let shell_tris = tris(into);
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &v in &shell_tris {
            lo = lo.min(p[v as usize]);
            hi = hi.max(p[v as usize]);
        }
        let mut bvh: Option<TriangleBvh> = None;
        for &s in from {
            for v in body.shells[s].vertices.clone() {
                let q = p[v];
                if q.cmplt(lo).any() || q.cmpgt(hi).any() {
                    continue;
                }
                let shell = bvh.get_or_insert_with(|| TriangleBvh::new(p, &shell_tris));
                if shell.winding_number_fast(q, 3.0) < 0.4 {
                    continue;
                }
                if let Some((sd, _)) = shell.signed_distance(q) {
                    if -sd > deepest.0 {
                        deepest = (-sd, Some(v as u32));
                    }
                }
            }
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Side;

    #[test]
    fn limb_shells_name_eight_and_seven_shells() {
        // Upper arm, forearm, palm and five digits; without the upper arm, seven.
        let body = super::super::test_performer();
        let with = limb_shells(&body, Side::Left, true);
        assert_eq!(with.len(), 8);
        assert_eq!(body.shells[with[0]].name, "upper_arm_l");
        assert_eq!(limb_shells(&body, Side::Right, false).len(), 7);
    }

    #[test]
    fn shell_group_depth_is_zero_apart_and_positive_when_pushed_in() {
        // In the bind pose (T-pose) the arms are 0.35 m apart: nothing inside.
        // Moving every right-arm vertex onto the left forearm's axis point
        // puts them inside the left forearm's tube: the depth is positive
        // and at most its largest radius (1.12 · mean radius).
        let body = super::super::test_performer();
        let (l, r) = (
            limb_shells(&body, Side::Left, true),
            limb_shells(&body, Side::Right, true),
        );
        let mut p = body.mesh().positions.clone();
        assert_eq!(shell_group_depth(&body, &p, &l, &r), (0.0, None));
        let centre = 0.5
            * (body.layout.joint(crate::skeleton::HumanBone::LeftLowerArm)
                + body.layout.joint(crate::skeleton::HumanBone::LeftHand));
        for &s in &r {
            for v in body.shells[s].vertices.clone() {
                p[v] = centre;
            }
        }
        let (d, v) = shell_group_depth(&body, &p, &l, &r);
        let r_max = body.morphology.forearm_radius_m * 1.12;
        assert!(
            d > 0.5 * body.morphology.forearm_radius_m && d <= r_max + 1e-3,
            "{d}"
        );
        assert!(v.is_some());
    }
}

//! Closest points on triangles and triangle meshes: an exact
//! point–triangle projection, a brute-force mesh query (O(T) per point) and
//! a bounding-volume hierarchy ([`TriangleBvh`]) giving the same answer in
//! roughly O(log T) per point, rebuilt once per mesh pose.
//!
//! Works on any indexed triangle list (`positions`, `indices` with
//! `indices.len() % 3 == 0`); degenerate triangles (zero area) are handled
//! as segments or points.

use glam::Vec3;

/// The closest point of a mesh to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshHit {
    /// Index of the triangle (into `indices / 3`).
    pub triangle: usize,
    /// Closest point, same frame as the inputs, metres.
    pub point: Vec3,
    /// Barycentric coordinates of `point` on the triangle (sum 1).
    pub barycentric: Vec3,
    /// Squared distance from the query to `point`, m².
    pub distance_sq: f32,
}

impl MeshHit {
    /// Distance from the query to the closest point, metres.
    pub fn distance(&self) -> f32 {
        self.distance_sq.sqrt()
    }
}

/// Closest point of triangle `(a, b, c)` to `p`, with its barycentric
/// coordinates `(u, v, w)` (`point = u a + v b + w c`, `u + v + w = 1`, all
/// ≥ 0).
///
/// Exact region test of Ericson, *Real-Time Collision Detection* §5.1.5:
/// vertex, edge and face regions in turn. Degenerate (zero-area) triangles
/// return a point on their edges. Identity: for `p` in the triangle's plane
/// and inside it, the result is `p`.
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Vec3) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Vec3::X);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Vec3::Y);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Vec3::new(1.0 - v, v, 0.0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Vec3::Z);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Vec3::new(1.0 - w, 0.0, w));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Vec3::new(0.0, 1.0 - w, w));
    }
    let denom = va + vb + vc;
    if denom == 0.0 || !denom.is_finite() {
        // Zero-area triangle that slipped through the edge tests: nearest
        // vertex is a safe, finite answer.
        let best = [(a, Vec3::X), (b, Vec3::Y), (c, Vec3::Z)]
            .into_iter()
            .min_by(|x, y| x.0.distance_squared(p).total_cmp(&y.0.distance_squared(p)))
            .unwrap_or((a, Vec3::X));
        return best;
    }
    let (v, w) = (vb / denom, vc / denom);
    (a + ab * v + ac * w, Vec3::new(1.0 - v - w, v, w))
}

fn tri(positions: &[Vec3], indices: &[u32], t: usize) -> [Vec3; 3] {
    [
        positions[indices[3 * t] as usize],
        positions[indices[3 * t + 1] as usize],
        positions[indices[3 * t + 2] as usize],
    ]
}

/// Closest point of the mesh to `p` by testing every triangle: O(T). `None`
/// for a mesh with no triangles. Ties keep the lowest triangle index.
///
/// # Panics
/// If an index is out of range of `positions` (mesh invariant).
pub fn closest_point_brute_force(positions: &[Vec3], indices: &[u32], p: Vec3) -> Option<MeshHit> {
    let mut best: Option<MeshHit> = None;
    for t in 0..indices.len() / 3 {
        let [a, b, c] = tri(positions, indices, t);
        let (q, bary) = closest_point_on_triangle(p, a, b, c);
        let d = q.distance_squared(p);
        if best.is_none_or(|h| d < h.distance_sq) {
            best = Some(MeshHit {
                triangle: t,
                point: q,
                barycentric: bary,
                distance_sq: d,
            });
        }
    }
    best
}

/// Triangles per BVH leaf (at most).
const LEAF_SIZE: usize = 4;
/// Traversal stack depth; the median split bounds the depth by
/// log2(T / LEAF_SIZE) + 1, so 64 covers any mesh that fits in memory.
const STACK: usize = 64;

/// One BVH node: an axis-aligned box and either two children or a range of
/// triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Node {
    pub(super) min: Vec3,
    pub(super) max: Vec3,
    /// Leaf: first entry in `order`; inner: index of the left child (the
    /// right child is `left + 1`).
    pub(super) start: u32,
    /// Leaf: number of triangles (> 0); inner: 0.
    pub(super) count: u32,
}

/// First-order (dipole) summary of a node's triangles for the fast
/// winding number ([`TriangleBvh::winding_number_fast`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Dipole {
    /// Σ of the triangles' area vectors ½ (b − a) × (c − a), m².
    pub(super) area_vec: Vec3,
    /// Area-weighted centroid (the box centre if the area is zero).
    pub(super) centre: Vec3,
    /// Distance from `centre` to the farthest box corner, metres: every
    /// triangle of the node lies within it.
    pub(super) radius: f32,
    /// Σ of the triangle areas, m².
    pub(super) area: f32,
}

/// A bounding-volume hierarchy over the triangles of one mesh pose, for
/// closest-point queries ([`TriangleBvh::closest_point`]).
///
/// Built by median splits along the longest axis of the centroid bounds
/// (O(T log T)); [`TriangleBvh::rebuild`] reuses its buffers, so rebuilding
/// per frame for a skinned mesh does not allocate once capacity is reached.
/// The triangles' vertices are copied in, so queries need only the BVH.
/// Identity: a query returns the same distance as
/// [`closest_point_brute_force`] (the same triangle unless two are tied).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleBvh {
    pub(super) nodes: Vec<Node>,
    /// One per node.
    pub(super) dipoles: Vec<Dipole>,
    /// Triangle vertices in leaf order.
    pub(super) triangles: Vec<[Vec3; 3]>,
    /// Original triangle index of each entry of `triangles`.
    order: Vec<u32>,
    /// Build scratch: centroid of each original triangle.
    centroids: Vec<Vec3>,
    /// Build scratch: nodes still to split.
    work: Vec<usize>,
}

impl TriangleBvh {
    /// Builds the hierarchy for `positions` / `indices` (allocates).
    ///
    /// # Panics
    /// If an index is out of range of `positions` (mesh invariant).
    pub fn new(positions: &[Vec3], indices: &[u32]) -> Self {
        let mut b = Self::default();
        b.rebuild(positions, indices);
        b
    }

    /// Rebuilds in place for new vertex positions (e.g. after skinning),
    /// reusing the buffers.
    ///
    /// # Panics
    /// As [`TriangleBvh::new`].
    pub fn rebuild(&mut self, positions: &[Vec3], indices: &[u32]) {
        let n = indices.len() / 3;
        self.nodes.clear();
        self.dipoles.clear();
        self.triangles.clear();
        self.order.clear();
        self.centroids.clear();
        self.work.clear();
        self.order.extend(0..n as u32);
        self.centroids.extend((0..n).map(|t| {
            let [a, b, c] = tri(positions, indices, t);
            (a + b + c) / 3.0
        }));
        if n == 0 {
            return;
        }
        self.nodes.push(Node {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            start: 0,
            count: n as u32,
        });
        // Iterative build: a work list of node indices to split.
        self.work.clear();
        self.work.push(0);
        while let Some(ni) = self.work.pop() {
            let Node { start, count, .. } = self.nodes[ni];
            let (s, e) = (start as usize, (start + count) as usize);
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            for &t in &self.order[s..e] {
                for v in tri(positions, indices, t as usize) {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
            self.nodes[ni].min = lo;
            self.nodes[ni].max = hi;
            if e - s <= LEAF_SIZE {
                continue;
            }
            let (mut clo, mut chi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            for &t in &self.order[s..e] {
                let c = self.centroids[t as usize];
                clo = clo.min(c);
                chi = chi.max(c);
            }
            let ext = chi - clo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = s + (e - s) / 2;
            // Partition [s, e) around the median centroid along the axis
            // (in place: no allocation).
            let centroids = &self.centroids;
            self.order[s..e].select_nth_unstable_by(mid - s, |&x, &y| {
                centroids[x as usize][axis].total_cmp(&centroids[y as usize][axis])
            });
            let left = self.nodes.len();
            self.nodes.push(Node {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
                start: s as u32,
                count: (mid - s) as u32,
            });
            self.nodes.push(Node {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
                start: mid as u32,
                count: (e - mid) as u32,
            });
            self.nodes[ni].start = left as u32;
            self.nodes[ni].count = 0;
            self.work.push(left);
            self.work.push(left + 1);
        }
        let order = &self.order;
        self.triangles
            .extend(order.iter().map(|&t| tri(positions, indices, t as usize)));
        self.build_dipoles();
    }

    /// Fills `dipoles` bottom-up (children come after their parent).
    fn build_dipoles(&mut self) {
        self.dipoles.resize(self.nodes.len(), Dipole::default());
        for ni in (0..self.nodes.len()).rev() {
            let n = self.nodes[ni];
            let (mut area_vec, mut weighted, mut area) = (Vec3::ZERO, Vec3::ZERO, 0.0f32);
            if n.count > 0 {
                for [a, b, c] in &self.triangles[n.start as usize..(n.start + n.count) as usize] {
                    let v = (*b - *a).cross(*c - *a) * 0.5;
                    let ar = v.length();
                    area_vec += v;
                    weighted += (*a + *b + *c) / 3.0 * ar;
                    area += ar;
                }
            } else {
                for child in [n.start as usize, n.start as usize + 1] {
                    let d = self.dipoles[child];
                    area_vec += d.area_vec;
                    weighted += d.centre * d.area;
                    area += d.area;
                }
            }
            let centre = if area > 0.0 {
                weighted / area
            } else {
                (n.min + n.max) * 0.5
            };
            let far = (centre - n.min).abs().max((n.max - centre).abs());
            self.dipoles[ni] = Dipole {
                area_vec,
                centre,
                radius: far.length(),
                area,
            };
        }
    }

    /// Updates the hierarchy for new vertex positions of the *same*
    /// triangle list as the last [`TriangleBvh::rebuild`] (e.g. the next
    /// skinned frame), keeping the tree: triangle copies, boxes and dipoles
    /// are recomputed bottom-up in O(T), no sorting. Queries stay exact
    /// (every box still bounds its triangles); they may only visit more
    /// nodes when the pose is far from the one the tree was split in. Falls
    /// back to a rebuild when `indices` does not have the same triangle
    /// count. Allocation-free.
    ///
    /// # Panics
    /// As [`TriangleBvh::new`].
    pub fn refit(&mut self, positions: &[Vec3], indices: &[u32]) {
        if indices.len() / 3 != self.order.len() || self.nodes.is_empty() {
            self.rebuild(positions, indices);
            return;
        }
        for (slot, &t) in self.triangles.iter_mut().zip(&self.order) {
            *slot = tri(positions, indices, t as usize);
        }
        for ni in (0..self.nodes.len()).rev() {
            let n = self.nodes[ni];
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            if n.count > 0 {
                for t in &self.triangles[n.start as usize..(n.start + n.count) as usize] {
                    for v in t {
                        lo = lo.min(*v);
                        hi = hi.max(*v);
                    }
                }
            } else {
                for child in [n.start as usize, n.start as usize + 1] {
                    lo = lo.min(self.nodes[child].min);
                    hi = hi.max(self.nodes[child].max);
                }
            }
            self.nodes[ni].min = lo;
            self.nodes[ni].max = hi;
        }
        self.build_dipoles();
    }

    /// Number of triangles indexed.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether the BVH holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Closest point of the mesh to `p` (`None` when empty); `triangle` is
    /// the index in the original triangle list. Allocation-free.
    pub fn closest_point(&self, p: Vec3) -> Option<MeshHit> {
        self.closest_point_within(p, f32::INFINITY)
    }

    /// As [`TriangleBvh::closest_point`] but only looks for points closer than
    /// `max_distance` (metres), which prunes more; `None` if there is none.
    pub fn closest_point_within(&self, p: Vec3, max_distance: f32) -> Option<MeshHit> {
        if self.nodes.is_empty() {
            return None;
        }
        let box_d2 = |n: &Node| {
            let q = p.clamp(n.min, n.max);
            q.distance_squared(p)
        };
        let mut best: Option<MeshHit> = None;
        let mut best_d2 = if max_distance.is_finite() {
            max_distance * max_distance
        } else {
            f32::INFINITY
        };
        let mut stack = [0u32; STACK];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if box_d2(node) > best_d2 {
                continue;
            }
            if node.count > 0 {
                let (s, e) = (node.start as usize, (node.start + node.count) as usize);
                for i in s..e {
                    let [a, b, c] = self.triangles[i];
                    let (q, bary) = closest_point_on_triangle(p, a, b, c);
                    let d2 = q.distance_squared(p);
                    let t = self.order[i] as usize;
                    // Ties keep the lowest triangle index, as the brute force does.
                    if d2 < best_d2 || (d2 == best_d2 && best.is_none_or(|h| t < h.triangle)) {
                        best_d2 = d2;
                        best = Some(MeshHit {
                            triangle: t,
                            point: q,
                            barycentric: bary,
                            distance_sq: d2,
                        });
                    }
                }
            } else if top + 2 <= STACK {
                // Push the farther child first so the nearer is visited first.
                let (l, r) = (node.start, node.start + 1);
                let (dl, dr) = (
                    box_d2(&self.nodes[l as usize]),
                    box_d2(&self.nodes[r as usize]),
                );
                let (near, far) = if dl <= dr { (l, r) } else { (r, l) };
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
            } else {
                debug_assert!(false, "BVH deeper than the traversal stack");
            }
        }
        best
    }
}

impl TriangleBvh {
    /// Appends to `out` every parameter `t` in `[t_min, t_max]` where the
    /// line `origin + t·dir` crosses a triangle (either face; triangles
    /// parallel to the line are skipped), in no particular order.
    /// Identity: the same set as testing every triangle (Möller–Trumbore);
    /// the boxes only prune. Allocation-free beyond `out`.
    pub fn line_hits(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32, out: &mut Vec<f32>) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = dir.recip();
        let overlaps = |n: &Node| {
            // Slab test; NaN from 0 × ∞ (origin on a slab of a parallel
            // axis) is treated as overlapping: pruning only, never wrong.
            let (a, b) = ((n.min - origin) * inv, (n.max - origin) * inv);
            let (lo, hi) = (a.min(b), a.max(b));
            let enter = lo.max_element().max(t_min);
            let exit = hi.min_element().min(t_max);
            !(enter > exit)
        };
        let mut stack = [0u32; STACK];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if !overlaps(node) {
                continue;
            }
            if node.count > 0 {
                let (s, e) = (node.start as usize, (node.start + node.count) as usize);
                for &[a, b, c] in &self.triangles[s..e] {
                    if let Some(t) = line_triangle(origin, dir, a, b, c) {
                        if (t_min..=t_max).contains(&t) {
                            out.push(t);
                        }
                    }
                }
            } else if top + 2 <= STACK {
                stack[top] = node.start;
                stack[top + 1] = node.start + 1;
                top += 2;
            } else {
                debug_assert!(false, "BVH deeper than the traversal stack");
            }
        }
    }
}

/// Parameter `t` where the line `origin + t·dir` crosses triangle
/// `(a, b, c)` (Möller–Trumbore, either face), `None` when it misses or is
/// parallel to it.
pub fn line_triangle(origin: Vec3, dir: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    t.is_finite().then_some(t)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;

    /// A unit icosphere (outward, counter-clockwise faces) subdivided `n`
    /// times, vertices on the sphere of radius `r`.
    pub(crate) fn icosphere(n: usize, r: f32) -> (Vec<Vec3>, Vec<u32>) {
        let t = (1.0 + 5f32.sqrt()) / 2.0;
        let mut v: Vec<Vec3> = [
            (-1.0, t, 0.0),
            (1.0, t, 0.0),
            (-1.0, -t, 0.0),
            (1.0, -t, 0.0),
            (0.0, -1.0, t),
            (0.0, 1.0, t),
            (0.0, -1.0, -t),
            (0.0, 1.0, -t),
            (t, 0.0, -1.0),
            (t, 0.0, 1.0),
            (-t, 0.0, -1.0),
            (-t, 0.0, 1.0),
        ]
        .iter()
        .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
        let mut f: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..n {
            let mut cache = std::collections::HashMap::new();
            let mut mid = |a: u32, b: u32, v: &mut Vec<Vec3>| {
                *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                    (v.len() - 1) as u32
                })
            };
            let mut g = Vec::with_capacity(f.len() * 4);
            for [a, b, c] in f {
                let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
                g.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            f = g;
        }
        (
            v.into_iter().map(|p| p * r).collect(),
            f.into_iter().flatten().collect(),
        )
    }

    /// An axis-aligned box from `-h` to `h` (outward, counter-clockwise faces).
    pub(crate) fn cuboid(h: Vec3) -> (Vec<Vec3>, Vec<u32>) {
        let v = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 1 { h.x } else { -h.x },
                    if i & 2 == 2 { h.y } else { -h.y },
                    if i & 4 == 4 { h.z } else { -h.z },
                )
            })
            .collect();
        let quads = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let idx = quads
            .iter()
            .flat_map(|&[a, b, c, d]| [a, b, c, a, c, d])
            .collect();
        (v, idx)
    }

    /// Exact distance from `p` to the surface of the box [-h, h].
    fn box_distance(p: Vec3, h: Vec3) -> f32 {
        let q = p.abs() - h;
        let outside = q.max(Vec3::ZERO).length();
        let inside = q.max_element().min(0.0);
        outside + inside.abs()
    }

    #[test]
    fn triangle_regions_closed_form() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        // Above the face: orthogonal projection (drop z).
        let (q, bary) = closest_point_on_triangle(Vec3::new(0.25, 0.25, 2.0), a, b, c);
        assert!(
            q.abs_diff_eq(Vec3::new(0.25, 0.25, 0.0), 1e-7)
                && bary.abs_diff_eq(Vec3::new(0.5, 0.25, 0.25), 1e-6)
        );
        // Beyond vertex b along +x: b itself.
        assert_eq!(
            closest_point_on_triangle(Vec3::new(3.0, -1.0, 0.0), a, b, c).0,
            b
        );
        // Outside the hypotenuse: its midpoint for the point (1, 1, 0).
        let (q, bary) = closest_point_on_triangle(Vec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!(
            q.abs_diff_eq(Vec3::new(0.5, 0.5, 0.0), 1e-7)
                && bary.abs_diff_eq(Vec3::new(0.0, 0.5, 0.5), 1e-7)
        );
        // Below edge ab: foot of the perpendicular.
        assert!(
            closest_point_on_triangle(Vec3::new(0.3, -2.0, 1.0), a, b, c)
                .0
                .abs_diff_eq(Vec3::new(0.3, 0.0, 0.0), 1e-7)
        );
        // Degenerate triangles stay finite and on the segment.
        let (q, _) = closest_point_on_triangle(Vec3::new(0.5, 1.0, 0.0), a, b, b * 0.5);
        assert!(q.abs_diff_eq(Vec3::new(0.5, 0.0, 0.0), 1e-6));
        let (q, _) = closest_point_on_triangle(Vec3::ONE, a, a, a);
        assert_eq!(q, a);
    }

    /// The BVH's line hits are the brute force's (every triangle tested):
    /// random lines through a subdivided icosphere of radius 1 and through
    /// its outside. A line through the centre crosses the closed sphere
    /// exactly twice, at t = ±1 for a unit direction (closed form, up to
    /// the tessellation's inset).
    #[test]
    fn line_hits_match_brute_force() {
        let (p, idx) = icosphere(3, 1.0);
        let bvh = TriangleBvh::new(&p, &idx);
        let mut r = Rng(7);
        for _ in 0..200 {
            let (o, d) = (r.vec3(1.5), r.unit());
            let mut got = Vec::new();
            bvh.line_hits(o, d, -10.0, 10.0, &mut got);
            let mut want: Vec<f32> = idx
                .chunks_exact(3)
                .filter_map(|t| {
                    let [a, b, c] = [0, 1, 2].map(|k| p[t[k] as usize]);
                    line_triangle(o, d, a, b, c)
                })
                .collect();
            got.sort_by(f32::total_cmp);
            want.sort_by(f32::total_cmp);
            assert_eq!(got, want);
            let mut clipped = Vec::new();
            bvh.line_hits(o, d, 0.0, 10.0, &mut clipped);
            assert_eq!(clipped.len(), want.iter().filter(|&&t| t >= 0.0).count());
        }
        let mut through = Vec::new();
        bvh.line_hits(
            Vec3::ZERO,
            Vec3::new(0.6, 0.0, 0.8),
            -5.0,
            5.0,
            &mut through,
        );
        through.sort_by(f32::total_cmp);
        assert_eq!(through.len(), 2, "{through:?}");
        assert!((through[0] + 1.0).abs() < 0.02 && (through[1] - 1.0).abs() < 0.02);
    }

    #[test]
    fn triangle_random_is_minimal() {
        // No point of the triangle (random barycentric samples) is closer
        // than the returned one, and the returned barycentrics reproduce it.
        let mut r = Rng(41);
        for _ in 0..300 {
            let (a, b, c, p) = (r.vec3(1.0), r.vec3(1.0), r.vec3(1.0), r.vec3(2.0));
            let (q, bary) = closest_point_on_triangle(p, a, b, c);
            assert!((a * bary.x + b * bary.y + c * bary.z).abs_diff_eq(q, 1e-5));
            assert!(bary.min_element() >= -1e-6 && (bary.element_sum() - 1.0).abs() < 1e-5);
            let d = q.distance(p);
            for _ in 0..50 {
                let (u, v) = (r.f32(), r.f32());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                assert!((a + (b - a) * u + (c - a) * v).distance(p) >= d - 1e-5);
            }
        }
    }

    #[test]
    fn sphere_distance_within_tessellation_bound() {
        // An icosphere of radius R with maximal edge e has its vertices on
        // the sphere and its (acute) faces inside it, each within the
        // sagitta s = R − √(R² − e²/3) (a face's circumradius is at most
        // e/√3), so every mesh point has radius in [R − s, R]. Hence the mesh
        // distance d of a point at radius ρ obeys |d − |ρ − R|| ≤ s.
        let rad = 0.5;
        let (v, idx) = icosphere(3, rad);
        let emax = idx
            .chunks(3)
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| v[a as usize].distance(v[b as usize]))
            .fold(0.0f32, f32::max);
        let sag = rad - (rad * rad - emax * emax / 3.0).sqrt();
        let bvh = TriangleBvh::new(&v, &idx);
        let mut r = Rng(42);
        for _ in 0..500 {
            let p = r.unit() * r.range(0.0, 1.5);
            let exact = (p.length() - rad).abs();
            let d = bvh.closest_point(p).unwrap().distance();
            assert!(
                (d - exact).abs() <= sag + 1e-5,
                "ρ {} d {d} exact {exact} s {sag}",
                p.length()
            );
        }
    }

    #[test]
    fn box_distance_is_exact() {
        // A box is represented exactly by its 12 triangles, so the mesh
        // distance equals the analytic box distance (inside and outside).
        let h = Vec3::new(0.3, 0.5, 0.2);
        let (v, idx) = cuboid(h);
        let bvh = TriangleBvh::new(&v, &idx);
        let mut r = Rng(43);
        for _ in 0..1000 {
            let p = r.vec3(1.0);
            let d = bvh.closest_point(p).unwrap().distance();
            assert!((d - box_distance(p, h)).abs() < 1e-5, "{p}");
        }
    }

    #[test]
    fn bvh_equals_brute_force() {
        let mut r = Rng(44);
        // A sphere plus a cloud of random triangles (overlapping boxes).
        let (mut v, mut idx) = icosphere(2, 0.4);
        for _ in 0..300 {
            let o = r.vec3(1.0);
            let base = v.len() as u32;
            v.extend([o, o + r.vec3(0.1), o + r.vec3(0.1)]);
            idx.extend([base, base + 1, base + 2]);
        }
        let mut bvh = TriangleBvh::new(&v, &idx);
        for round in 0..2 {
            for _ in 0..1000 {
                let p = r.vec3(1.5);
                let (a, b) = (
                    bvh.closest_point(p).unwrap(),
                    closest_point_brute_force(&v, &idx, p).unwrap(),
                );
                assert_eq!(a.distance_sq, b.distance_sq, "{p}");
                assert!(a.point.abs_diff_eq(b.point, 1e-6));
            }
            // Move the vertices (a new "pose") and rebuild in place.
            for p in v.iter_mut() {
                *p = glam::Quat::from_rotation_y(0.7 + round as f32) * *p + Vec3::X * 0.1;
            }
            bvh.rebuild(&v, &idx);
        }
        // Refit for a further pose: the same answers as brute force (and
        // as a fresh build) — only the tree's splits are the old pose's.
        for p in v.iter_mut() {
            *p = glam::Quat::from_rotation_x(1.1) * *p * 1.3 - Vec3::Y * 0.2;
        }
        bvh.refit(&v, &idx);
        let fresh = TriangleBvh::new(&v, &idx);
        for _ in 0..1000 {
            let p = r.vec3(1.5);
            let (a, b) = (
                bvh.closest_point(p).unwrap(),
                closest_point_brute_force(&v, &idx, p).unwrap(),
            );
            assert_eq!(a.distance_sq, b.distance_sq, "{p}");
            let (wa, wb) = (
                bvh.winding_number_fast(p, 3.0),
                fresh.winding_number_fast(p, 3.0),
            );
            assert!((wa - wb).abs() < 0.05, "{p}: {wa} vs {wb}");
            assert!((bvh.winding_number_exact(p) - fresh.winding_number_exact(p)).abs() < 1e-4);
        }
        assert!(TriangleBvh::new(&v, &[])
            .closest_point(Vec3::ZERO)
            .is_none());
        assert!(bvh.closest_point_within(Vec3::splat(100.0), 1.0).is_none());
    }
}

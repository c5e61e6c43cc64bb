//! The skin height fields of the trunk and face triangles
//! ([`crate::egocentric::skin`]), sampled on the mesh after the triangles
//! are final (anchors placed, windings outward).
//!
//! For every lattice point `x` of a trunk (face) triangle in the bind pose,
//! the line `x + t n` along the triangle's outward normal is cut with the
//! torso-and-thighs (head) triangles of the mesh; `h` is the outermost
//! crossing (largest `t`, within ±[`MAX_SKIN_HEIGHT`]): the front skin for
//! a front triangle, the back skin for a back one, the nose for the face.
//! A line that crosses nothing (the point is beside the body, e.g. a band
//! corner floating off a narrow flank) takes `−d`, `d` the distance to the
//! nearest point of those triangles (the skin lies behind it). Lattice
//! points shared by neighbouring triangles — same anchors at the same
//! fraction, e.g. along a band's diagonal or between two bands — get the
//! mean of their samples, so the field is continuous across common edges
//! in every pose. Palms and soles keep `h = 0` (their triangles are fitted
//! to the skin directly).
//!
//! # The front bands onto the skin's envelope
//! The front bands below the shoulder are raised onto the skin's upper
//! envelope (`Fitter::front_envelope`), then re-sampled. Why: a rigid palm lies
//! parallel to its band, and where the skin bulges in front of the band
//! *between or beyond* the palm's three targets (the ogre's belly ridge on
//! the midline, 12 mm in front of the palm's plane, 1.5–3.5 cm past the MCP
//! targets) the palm's finger-side end went into the belly (19 vertices,
//! up to 15 mm), whatever the targets' skin heights did. With the bands on
//! the envelope the palm rests on the ridge (3 vertices, 2.8 mm); measured
//! over the full live eval: penetration 3.086 → 3.049 %, recall 0.9383 →
//! 0.9386, jitter 1.0823 → 1.1022 (the ogre's hands now pass nearer a band
//! standing further out: its jitter 1.55 → 1.63; walk on the ogre gets
//! 0.55 % penetration, from 0). The band levels F1–F4 move forward only,
//! by the largest skin height of the bands using them.

use std::collections::BTreeMap;

use glam::Vec3;

use super::{Fitter, HEAD, TRUNK_FIT};
use crate::calibrate::parts::line_hits;
use crate::egocentric::layout::{BodyPart, ELEMENTS, TRIANGLE_COUNT};
use crate::egocentric::skin::{
    lattice_barycentrics, lattice_index, MAX_SKIN_HEIGHT, SKIN_DIVISIONS, SKIN_SAMPLES,
};
use crate::geometry::TriangleBvh;
use crate::skeleton::HumanBone;

/// Rounds of [`Fitter::front_envelope`].
const ENVELOPE_ROUNDS: usize = 3;
/// Skin standing less than this in front of a band counts as on it, metres.
const ENVELOPE_TOLERANCE: f32 = 5e-4;

/// A lattice point named by its anchors and their lattice counts (sorted,
/// unused slots `(u16::MAX, 0)`): equal on every triangle sharing it.
type PointKey = [(u16, u8); 3];

fn point_key(anchors: [u16; 3], counts: [usize; 3]) -> PointKey {
    let mut k: PointKey = [(u16::MAX, 0); 3];
    for s in 0..3 {
        if counts[s] > 0 {
            k[s] = (anchors[s], counts[s] as u8);
        }
    }
    k.sort_unstable();
    k
}

/// Signed height of the skin above `x` along unit `n` (see the module docs).
fn height(positions: &[Vec3], tris: &[u32], bvh: &TriangleBvh, x: Vec3, n: Vec3) -> Option<f32> {
    let outer = line_hits(positions, tris, x, n)
        .into_iter()
        .filter(|t| t.abs() <= MAX_SKIN_HEIGHT)
        .reduce(f32::max);
    match outer {
        Some(t) => Some(t),
        None => bvh
            .closest_point(x)
            .map(|h| -h.distance())
            .filter(|d| d.abs() <= MAX_SKIN_HEIGHT),
    }
}

impl Fitter<'_> {
    /// Raises the front anchors below the shoulder (levels F1–F4) along the
    /// body's forward until the front bands 1–3 (chest → hips) lie on or in
    /// front of the skin's upper envelope: each anchor moves by the largest
    /// positive skin height of the bands using it, then the fields are
    /// re-sampled; three rounds, or until no band has skin more than 0.5 mm
    /// in front of it. See the module docs for why.
    pub(super) fn front_envelope(&mut self) {
        use crate::egocentric::layout::{anchor_front, trunk_front};
        use crate::skeleton::Side;
        for _ in 0..ENVELOPE_ROUNDS {
            if !self.body.has_skin() {
                return;
            }
            let mut raise = [0.0f32; 10];
            for band in 1..4 {
                for half in 0..2 {
                    let t = trunk_front(band, half);
                    let m = self.body.skin_height[t * SKIN_SAMPLES..(t + 1) * SKIN_SAMPLES]
                        .iter()
                        .fold(0.0f32, |a, &b| a.max(b));
                    for &a in &self.body.triangle_anchors[t] {
                        let a = a as usize;
                        // Front anchors of levels 1..5 are ids 2..10.
                        if (2..10).contains(&a) {
                            raise[a] = raise[a].max(m);
                        }
                    }
                }
            }
            if raise.iter().all(|&r| r < ENVELOPE_TOLERANCE) {
                break;
            }
            for lvl in 1..5 {
                for side in Side::BOTH {
                    let k = anchor_front(lvl, side);
                    let p = self.anchor_ws(k) + self.forward * raise[k];
                    let fitted = self.anchor_fitted[k];
                    self.set_anchor_ws(k, p);
                    self.anchor_fitted[k] = fitted;
                }
            }
            self.skin();
        }
    }

    /// Samples the skin height fields (module docs) into the body model.
    /// Leaves the field empty when no trunk or face triangle could be
    /// sampled.
    pub(super) fn skin(&mut self) {
        type Group = (&'static [HumanBone], fn(BodyPart) -> bool);
        let groups: [Group; 2] = [
            (&TRUNK_FIT, |p| {
                matches!(p, BodyPart::TrunkFront | BodyPart::TrunkBack)
            }),
            (&HEAD, |p| p == BodyPart::Face),
        ];
        let bary = lattice_barycentrics();
        let mut field = vec![0.0f32; TRIANGLE_COUNT * SKIN_SAMPLES];
        let mut sampled = 0;
        for (bones, is_part) in groups {
            let tris = self.soup.triangles_of(bones);
            if tris.is_empty() {
                continue;
            }
            let bvh = TriangleBvh::new(&self.soup.positions, &tris);
            let mut shared: BTreeMap<PointKey, (f32, u32)> = BTreeMap::new();
            let mut keys = Vec::new();
            for t in (0..TRIANGLE_COUNT).filter(|&t| is_part(ELEMENTS[t].part)) {
                let ids = self.body.triangle_anchors[t];
                let [pa, pb, pc] = ids.map(|k| self.anchor_ws(k as usize));
                let n = (pb - pa).cross(pc - pa).normalize_or_zero();
                if n == Vec3::ZERO {
                    continue;
                }
                for i in 0..=SKIN_DIVISIONS {
                    for j in 0..=SKIN_DIVISIONS - i {
                        let s = lattice_index(i, j);
                        let [u, v, w] = bary[s];
                        let x = pa * u + pb * v + pc * w;
                        let key = point_key(ids, [i, j, SKIN_DIVISIONS - i - j]);
                        if let Some(h) = height(&self.soup.positions, &tris, &bvh, x, n) {
                            let e = shared.entry(key).or_insert((0.0, 0));
                            e.0 += h;
                            e.1 += 1;
                        }
                        keys.push((t * SKIN_SAMPLES + s, key));
                    }
                }
                sampled += 1;
            }
            for (k, key) in keys {
                if let Some(&(sum, count)) = shared.get(&key) {
                    field[k] = sum / count as f32;
                }
            }
        }
        if sampled > 0 {
            self.body.skin_height = field;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Keys name the point, not the triangle: the midpoint of edge A–B is
    /// the same on (A, B, C) and on (B, A, D); a vertex is the same on any
    /// triangle holding it; different fractions differ.
    #[test]
    fn point_keys_are_topological() {
        assert_eq!(
            point_key([1, 2, 3], [2, 2, 0]),
            point_key([2, 1, 4], [2, 2, 0])
        );
        assert_eq!(
            point_key([1, 2, 3], [0, 4, 0]),
            point_key([7, 8, 2], [0, 0, 4])
        );
        assert_ne!(
            point_key([1, 2, 3], [1, 3, 0]),
            point_key([2, 1, 4], [1, 3, 0])
        );
        assert_eq!(
            point_key([1, 2, 3], [1, 3, 0]),
            point_key([2, 1, 4], [3, 1, 0])
        );
    }
}

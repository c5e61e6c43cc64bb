//! How far a calibrated coarse body surface, with its skin heights, lies
//! from the avatar's mesh ([`mesh_distances`]): both directions, per element
//! kind, in the bind pose (model space, metres). The yardstick of issue 16:
//! a calibration lies on the mesh when every kind has a median ≤ 1 cm and a
//! 95th percentile ≤ 3 cm ([`MeshDistances::failures`]). Measurements are in
//! `docs/skin.md`.
//!
//! # The surface measured
//! Every element as the solver carries it, posed with the rest transforms:
//! triangles with their signed skin height field (each triangle becomes the
//! 16 lattice sub-triangles of [`crate::egocentric::skin`], their corners
//! moved by `h` along the outward normal: exactly the piecewise-linear
//! field), capsules and the head sphere as they are.
//!
//! # Mesh → surface
//! Area-weighted samples of the mesh triangles owned by humanoid bones (the
//! fit's ownership rule, `parts`). A sample owned by bone `b` is compared
//! with the elements that stand for `b`'s skin (trunk triangles for the
//! torso and thighs, face and sphere for the head, palm triangles for the
//! hand, sole triangles for the foot, each limb or finger capsule for its
//! bone) and that it lies *over*: its projection falls inside the triangle
//! (on the capsule's segment; anywhere for the sphere) and its normal faces
//! the element's outward side (a palm does not stand for the back of the
//! hand, nor a front band for the back). Its distance is to the nearest such
//! element. Samples over no element (flanks, neck, top of the feet) are
//! counted as *uncovered*, not measured: the layout has no element there.
//!
//! # Surface → mesh
//! Points of each element (a triangle's lattice of 8 divisions, rings on a
//! capsule's cylinder plus the tip cap of a distal finger segment, a
//! spiral on the sphere's upper three quarters) to the nearest triangle of
//! the mesh its element stands for (the same bone groups).
//!
//! # Also
//! *Anchors*: each triangle anchor raised by its skin height, to its part's
//! mesh. *Radii*: per capsule and sphere, `|median(distance to the axis or
//! centre − radius)|` over its mesh samples. Elements that fell back to
//! anthropometric ratios (their calibration note says why) are left out and
//! counted.

use glam::{Affine3A, Vec3};

use super::fit::{HEAD as HEAD_BONES, TRUNK_FIT};
use super::parts::{quantile, Soup, NO_BONE};
use super::{Calibration, FitSource};
use crate::avatar::Avatar;
use crate::egocentric::layout::{self, BodyPart, ELEMENTS, ELEMENT_COUNT, TRIANGLE_COUNT};
use crate::egocentric::skin::SKIN_DIVISIONS;
use crate::egocentric::{BodyModel, PosedBody};
use crate::error::{Error, Result};
use crate::geometry::{closest_point_on_triangle, TriangleBvh};
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side};

/// The median a kind must not exceed, metres.
pub const MEDIAN_LIMIT: f32 = 0.01;
/// The 95th percentile a kind must not exceed, metres.
pub const P95_LIMIT: f32 = 0.03;
/// Mesh samples drawn (area-weighted) over the owned triangles.
const MESH_SAMPLES: usize = 40_000;
/// Mesh layers nearer than this along an element's outward direction count
/// as one (the sample's own triangle, a seam), metres.
const LAYER_GAP: f32 = 0.002;

/// The element kinds reported on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum CheckKind {
    /// Trunk front and back triangles.
    Trunk,
    /// Face triangles.
    Face,
    /// Palm triangles.
    Palm,
    /// Sole triangles.
    Sole,
    /// Upper arm, forearm, thigh and shin capsules.
    Limb,
    /// Finger segment capsules.
    Finger,
    /// The head sphere.
    Head,
}

impl CheckKind {
    /// Every kind, in report order.
    pub const ALL: [CheckKind; 7] = [
        Self::Trunk,
        Self::Face,
        Self::Palm,
        Self::Sole,
        Self::Limb,
        Self::Finger,
        Self::Head,
    ];

    /// The kind of layout element `id`.
    pub fn of_element(id: usize) -> Self {
        match ELEMENTS[id].part {
            BodyPart::TrunkFront | BodyPart::TrunkBack => Self::Trunk,
            BodyPart::Face => Self::Face,
            BodyPart::Palm(_) => Self::Palm,
            BodyPart::Sole(_) => Self::Sole,
            BodyPart::Finger(..) => Self::Finger,
            BodyPart::Head => Self::Head,
            _ => Self::Limb,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trunk => "trunk",
            Self::Face => "face",
            Self::Palm => "palm",
            Self::Sole => "sole",
            Self::Limb => "limb",
            Self::Finger => "finger",
            Self::Head => "head",
        }
    }
}

/// Order statistics of a set of distances, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// Number of distances.
    pub count: usize,
    /// Median (nearest rank).
    pub median: f32,
    /// 95th percentile (nearest rank).
    pub p95: f32,
    /// Largest.
    pub max: f32,
}

impl Stats {
    /// The statistics of `d` (reordered); `None` when empty.
    pub fn of(d: &mut [f32]) -> Option<Self> {
        let median = quantile(d, 0.5)?;
        Some(Self {
            count: d.len(),
            median,
            p95: quantile(d, 0.95)?,
            max: d[d.len() - 1],
        })
    }

    /// Whether median ≤ [`MEDIAN_LIMIT`] and p95 ≤ [`P95_LIMIT`].
    pub fn within_limits(&self) -> bool {
        self.median <= MEDIAN_LIMIT && self.p95 <= P95_LIMIT
    }
}

/// Both directions for one element kind.
#[derive(Clone, Debug, PartialEq)]
pub struct KindDistances {
    /// The kind.
    pub kind: CheckKind,
    /// Mesh samples to the surface (`None`: no sample over a mesh-fitted element).
    pub mesh_to_surface: Option<Stats>,
    /// Surface points to the mesh (`None`: no mesh-fitted element).
    pub surface_to_mesh: Option<Stats>,
    /// Elements of this kind that fell back to anthropometric ratios.
    pub fell_back: usize,
}

/// Per element, what was measured (layout order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ElementDistances {
    /// Mesh samples over the element: their distance to it, metres.
    pub mesh_to_surface: Vec<f32>,
    /// Points of the element: their distance to its mesh, metres.
    pub surface_to_mesh: Vec<f32>,
    /// Capsules and sphere: signed distance of the samples to the axis
    /// (centre) minus the radius, metres.
    pub radial: Vec<f32>,
}

impl ElementDistances {
    /// The 95th percentile over both directions, metres (0 when empty).
    pub fn p95(&self) -> f32 {
        let mut d: Vec<f32> = self
            .mesh_to_surface
            .iter()
            .chain(&self.surface_to_mesh)
            .copied()
            .collect();
        quantile(&mut d, 0.95).unwrap_or(0.0)
    }
}

/// How far a calibration lies from its avatar's mesh (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshDistances {
    /// Avatar name.
    pub name: String,
    /// One row per kind, [`CheckKind::ALL`] order.
    pub kinds: Vec<KindDistances>,
    /// Anchors raised by their skin height, to their part's mesh.
    pub anchors: Option<Stats>,
    /// `|median radial offset|` per capsule and sphere.
    pub radii: Option<Stats>,
    /// Owned mesh samples drawn.
    pub samples: usize,
    /// Share of them over no mesh-fitted element (not measured).
    pub uncovered: f32,
    /// Per element (65, layout order).
    pub elements: Vec<ElementDistances>,
}

impl MeshDistances {
    /// What exceeds the limits ([`MEDIAN_LIMIT`], [`P95_LIMIT`]), one line
    /// each (empty: the calibration lies on the mesh).
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut check = |what: String, s: &Option<Stats>| {
            if let Some(s) = s.filter(|s| !s.within_limits()) {
                out.push(format!(
                    "{what}: median {:.1} mm, p95 {:.1} mm",
                    s.median * 1e3,
                    s.p95 * 1e3
                ));
            }
        };
        for k in &self.kinds {
            check(
                format!("{} mesh→surface", k.kind.name()),
                &k.mesh_to_surface,
            );
            check(
                format!("{} surface→mesh", k.kind.name()),
                &k.surface_to_mesh,
            );
        }
        check("anchors".into(), &self.anchors);
        check("radii".into(), &self.radii);
        out
    }

    /// The table for people (millimetres).
    pub fn table(&self) -> String {
        let cell = |s: &Option<Stats>| match s {
            Some(s) => format!(
                "{:>6} {:>6.1} {:>6.1}",
                s.count,
                s.median * 1e3,
                s.p95 * 1e3
            ),
            None => format!("{:>6} {:>6} {:>6}", "-", "-", "-"),
        };
        let mut t = format!(
            "{}: distances to the mesh, mm ({} mesh samples, {:.0} % over no element)\n",
            self.name,
            self.samples,
            self.uncovered * 100.0
        );
        t += "  kind       mesh→surface: n  median  p95 | surface→mesh: n  median  p95 | fell back\n";
        for k in &self.kinds {
            t += &format!(
                "  {:<8} {:>22} | {:>22} | {}\n",
                k.kind.name(),
                cell(&k.mesh_to_surface),
                cell(&k.surface_to_mesh),
                k.fell_back
            );
        }
        t += &format!("  {:<8} {:>22} |\n", "anchors", cell(&self.anchors));
        t += &format!("  {:<8} {:>22} |\n", "radii", cell(&self.radii));
        let mut worst: Vec<(usize, f32, f32)> = self
            .elements
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let q = |v: &[f32]| quantile(&mut v.to_vec(), 0.95).unwrap_or(0.0);
                (i, q(&e.mesh_to_surface), q(&e.surface_to_mesh))
            })
            .filter(|w| w.1.max(w.2) > P95_LIMIT)
            .collect();
        worst.sort_by(|a, b| b.1.max(b.2).total_cmp(&a.1.max(a.2)));
        if !worst.is_empty() {
            t += "  elements with p95 > 30 mm (mesh→surface / surface→mesh):";
            for (i, a, b) in worst.iter().take(8) {
                t += &format!(" {} {:.0}/{:.0}", ELEMENTS[*i].name, a * 1e3, b * 1e3);
            }
            t += "\n";
        }
        let fails = self.failures();
        if fails.is_empty() {
            t += "  on the mesh: every median ≤ 10 mm and p95 ≤ 30 mm\n";
        } else {
            for f in fails {
                t += &format!("  over the limits: {f}\n");
            }
        }
        t
    }
}

/// The mesh of each element: the bones whose skin it stands for.
pub(crate) fn element_bones(id: usize) -> Vec<HumanBone> {
    use HumanBone as B;
    let pick = |s: Side, b: HumanBone| if s == Side::Left { b } else { b.mirror() };
    match ELEMENTS[id].part {
        BodyPart::TrunkFront | BodyPart::TrunkBack => TRUNK_FIT.to_vec(),
        BodyPart::Face | BodyPart::Head => HEAD_BONES.to_vec(),
        BodyPart::Palm(s) => {
            let mut v = vec![pick(s, B::LeftHand), pick(s, B::LeftThumbMetacarpal)];
            v.extend(
                Digit::ALL
                    .iter()
                    .skip(1)
                    .map(|&d| HumanBone::finger_bone(s, d, 0)),
            );
            v
        }
        BodyPart::Sole(s) => vec![pick(s, B::LeftFoot), pick(s, B::LeftToes)],
        _ => ELEMENTS[id].bone.into_iter().collect(),
    }
}

/// Measures `cal` against `avatar`'s mesh (mapped by `map`, as when it was
/// calibrated): see the module docs.
///
/// Errors when the calibration is not of this skeleton (joint count) or was
/// not fitted to a mesh (`source` anthropometric: there is nothing to
/// measure; its notes say why).
pub fn mesh_distances(
    avatar: &Avatar,
    map: &HumanoidMap,
    cal: &Calibration,
) -> Result<MeshDistances> {
    let sk = &avatar.skeleton;
    let what = format!("mesh distances of '{}'", avatar.name);
    if cal.body.joint_count != sk.len() {
        return Err(Error::invalid(
            what,
            format!(
                "the calibration has {} joints, the skeleton {}",
                cal.body.joint_count,
                sk.len()
            ),
        ));
    }
    if cal.source != FitSource::Mesh {
        return Err(Error::invalid(
            what,
            format!(
                "the calibration was not fitted to a mesh ({})",
                cal.notes.join("; ")
            ),
        ));
    }
    let world = sk.rest_world_vec();
    let soup = Soup::new(avatar, map, &world);
    let fitted: Vec<bool> = cal
        .elements
        .iter()
        .map(|e| e.source == FitSource::Mesh)
        .collect();
    let m = measure(&soup, &world, &cal.body, &fitted);
    let mut kinds = Vec::new();
    for kind in CheckKind::ALL {
        let ids = (0..ELEMENT_COUNT).filter(|&i| CheckKind::of_element(i) == kind);
        let (mut a, mut b, mut fell_back) = (Vec::new(), Vec::new(), 0);
        for i in ids {
            if cal.elements[i].source == FitSource::Anthropometric {
                fell_back += 1;
            }
            a.extend_from_slice(&m.elements[i].mesh_to_surface);
            b.extend_from_slice(&m.elements[i].surface_to_mesh);
        }
        kinds.push(KindDistances {
            kind,
            mesh_to_surface: Stats::of(&mut a),
            surface_to_mesh: Stats::of(&mut b),
            fell_back,
        });
    }
    let mut radii: Vec<f32> = m
        .elements
        .iter()
        .filter_map(|e| quantile(&mut e.radial.clone(), 0.5).map(f32::abs))
        .collect();
    let mut anchors = m.anchors;
    Ok(MeshDistances {
        name: avatar.name.clone(),
        kinds,
        anchors: Stats::of(&mut anchors),
        radii: Stats::of(&mut radii),
        samples: m.samples,
        uncovered: m.uncovered as f32 / m.samples.max(1) as f32,
        elements: m.elements,
    })
}

/// What [`measure`] finds.
pub(crate) struct Measured {
    pub elements: Vec<ElementDistances>,
    pub anchors: Vec<f32>,
    pub samples: usize,
    pub uncovered: usize,
}

/// One area-weighted mesh sample: position, unit normal, owning bone index.
struct Sample {
    p: Vec3,
    n: Vec3,
    bone: u8,
}

/// Systematic area-weighted samples of the owned triangles of `soup`
/// (deterministic: stratified along the cumulative area, barycentrics from
/// the R2 low-discrepancy sequence). A sample's bone is that of the
/// triangle's vertex with the largest barycentric weight; unowned ones are
/// dropped.
fn mesh_samples(soup: &Soup) -> Vec<Sample> {
    let tris: Vec<[u32; 3]> = soup
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .filter(|t| t.iter().any(|&i| soup.bone[i as usize] != NO_BONE))
        .collect();
    let area = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| soup.positions[i as usize]);
        let s = 0.5 * (b - a).cross(c - a).length();
        if s.is_finite() {
            s
        } else {
            0.0
        }
    };
    let total: f64 = tris.iter().map(|t| area(t) as f64).sum();
    let mut out = Vec::new();
    if total <= 0.0 {
        return out;
    }
    let (g1, g2) = (0.754_877_7_f64, 0.569_840_3_f64);
    let mut acc = 0.0f64;
    let mut k = 0usize;
    for t in &tris {
        let next = acc + area(t) as f64;
        let (lo, hi) = (
            (acc / total * MESH_SAMPLES as f64).round() as usize,
            (next / total * MESH_SAMPLES as f64).round() as usize,
        );
        acc = next;
        let [a, b, c] = t.map(|i| soup.positions[i as usize]);
        let [na, nb, nc] = t.map(|i| soup.normals[i as usize]);
        for _ in lo..hi {
            let (mut r1, mut r2) = (
                (0.5 + g1 * k as f64).fract() as f32,
                (0.5 + g2 * k as f64).fract() as f32,
            );
            k += 1;
            if r1 + r2 > 1.0 {
                (r1, r2) = (1.0 - r1, 1.0 - r2);
            }
            let w = [1.0 - r1 - r2, r1, r2];
            let top = (0..3).fold(0, |m, i| if w[i] > w[m] { i } else { m });
            let bone = soup.bone[t[top] as usize];
            if bone == NO_BONE {
                continue;
            }
            let n = (na * w[0] + nb * w[1] + nc * w[2]).normalize_or_zero();
            out.push(Sample {
                p: a * w[0] + b * w[1] + c * w[2],
                n,
                bone,
            });
        }
    }
    out
}

/// The skinned sub-triangles of triangle `t` of `posed` (16 for
/// [`SKIN_DIVISIONS`] = 4), and its unit outward normal.
fn skinned_triangle(body: &BodyModel, posed: &PosedBody, t: usize) -> (Vec<[Vec3; 3]>, Vec3) {
    let tri = &posed.triangles[t];
    let [a, b, c] = tri.vertices();
    let n = (b - a).cross(c - a).normalize_or_zero();
    let nd = SKIN_DIVISIONS;
    let at = |i: usize, j: usize| {
        let [u, v, w] = [i, j, nd - i - j].map(|x| x as f32 / nd as f32);
        a * u + b * v + c * w + n * body.skin_height_at(t, [u, v, w])
    };
    let mut out = Vec::with_capacity(nd * nd);
    for i in 0..nd {
        for j in 0..nd - i {
            out.push([at(i, j), at(i + 1, j), at(i, j + 1)]);
            if i + j + 2 <= nd {
                out.push([at(i + 1, j + 1), at(i + 1, j), at(i, j + 1)]);
            }
        }
    }
    (out, n)
}

/// Both directions for every element of `body` posed with `world` (the rest
/// transforms of the skeleton `soup` was built on); elements with
/// `fitted[id]` false are skipped.
pub(crate) fn measure(
    soup: &Soup,
    world: &[Affine3A],
    body: &BodyModel,
    fitted: &[bool],
) -> Measured {
    let posed = body.posed(world);
    let mut elements = vec![ElementDistances::default(); ELEMENT_COUNT];
    let live = |id: usize| posed.has_element(id) && fitted.get(id).copied().unwrap_or(false);
    let skinned: Vec<(Vec<[Vec3; 3]>, Vec3)> = (0..TRIANGLE_COUNT)
        .map(|t| skinned_triangle(body, &posed, t))
        .collect();
    // Candidate elements per owning bone.
    let mut by_bone: Vec<Vec<usize>> = vec![Vec::new(); 64];
    for id in (0..ELEMENT_COUNT).filter(|&i| live(i)) {
        for b in element_bones(id) {
            by_bone[b.index()].push(id);
        }
    }
    // One BVH per bone group.
    let mut bvhs: Vec<(Vec<HumanBone>, TriangleBvh)> = Vec::new();
    let mut group = vec![0usize; ELEMENT_COUNT];
    for (id, g) in group.iter_mut().enumerate() {
        let bones = element_bones(id);
        *g = match bvhs.iter().position(|(b, _)| *b == bones) {
            Some(k) => k,
            None => {
                let idx = soup.triangles_of(&bones);
                bvhs.push((bones, TriangleBvh::new(&soup.positions, &idx)));
                bvhs.len() - 1
            }
        };
    }
    let samples = mesh_samples(soup);
    let mut uncovered = 0;
    let mut hits = Vec::new();
    for s in &samples {
        let mut best: Option<(usize, f32, f32)> = None;
        for &id in by_bone.get(s.bone as usize).into_iter().flatten() {
            let Some((d, radial, out)) = over(&posed, &skinned, id, s) else {
                continue;
            };
            if best.is_some_and(|b| d >= b.1) {
                continue;
            }
            // Hidden under another layer of its part's mesh (a shirt over
            // the body, the trunk behind the arm's skin): not the skin
            // this element stands for.
            hits.clear();
            bvhs[group[id]]
                .1
                .line_hits(s.p, out, LAYER_GAP, f32::INFINITY, &mut hits);
            if hits.is_empty() {
                best = Some((id, d, radial));
            }
        }
        match best {
            Some((id, d, radial)) => {
                elements[id].mesh_to_surface.push(d);
                if id >= TRIANGLE_COUNT {
                    elements[id].radial.push(radial);
                }
            }
            None => uncovered += 1,
        }
    }
    let dist = |k: usize, p: Vec3| bvhs[k].1.closest_point(p).map(|h| h.distance());
    for id in (0..ELEMENT_COUNT).filter(|&i| live(i)) {
        let d: Vec<f32> = surface_points(body, &posed, &skinned, id)
            .into_iter()
            .filter_map(|p| dist(group[id], p))
            .collect();
        elements[id].surface_to_mesh = d;
    }
    let anchors = anchor_distances(body, &posed, &skinned, fitted, |id, p| dist(group[id], p));
    Measured {
        elements,
        anchors,
        samples: samples.len(),
        uncovered,
    }
}

/// Barycentrics `[u, v, w]` of the projection of `p` on the plane of
/// `(a, b, c)` (`u a + v b + w c`); all ≥ 0 when it falls inside. Zeros for
/// a degenerate triangle (never inside).
fn plane_barycentrics(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let (e1, e2, d) = (b - a, c - a, p - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let den = d11 * d22 - d12 * d12;
    if !(den.abs() > 1e-20) {
        return [-1.0, 0.0, 0.0];
    }
    let v = (d22 * d1 - d12 * d2) / den;
    let w = (d11 * d2 - d12 * d1) / den;
    [1.0 - v - w, v, w]
}

/// Distance of mesh sample `s` to element `id` when it lies over it (module
/// docs), with the signed radial offset for capsules and the sphere and the
/// element's outward direction there (unit). Visibility is tested by the
/// caller.
fn over(
    posed: &PosedBody,
    skinned: &[(Vec<[Vec3; 3]>, Vec3)],
    id: usize,
    s: &Sample,
) -> Option<(f32, f32, Vec3)> {
    if id < TRIANGLE_COUNT {
        let (subs, n) = &skinned[id];
        if s.n.dot(*n) <= 0.0 {
            return None;
        }
        let [a, b, c] = posed.triangles[id].vertices();
        if plane_barycentrics(s.p, a, b, c).iter().any(|&w| w < 0.0) {
            return None;
        }
        let d = subs
            .iter()
            .map(|[x, y, z]| closest_point_on_triangle(s.p, *x, *y, *z).0.distance(s.p))
            .fold(f32::INFINITY, f32::min);
        return Some((d, 0.0, *n));
    }
    if id == layout::HEAD {
        let r = s.p - posed.head.center();
        if s.n.dot(r) <= 0.0 {
            return None;
        }
        let off = r.length() - posed.head.radius();
        return Some((off.abs(), off, r.normalize_or_zero()));
    }
    let c = &posed.capsules[id - layout::CAPSULE_BASE];
    let len = c.length();
    let t = (s.p - c.a()).dot(c.axis());
    let tip = matches!(ELEMENTS[id].part, BodyPart::Finger(_, _, 2));
    if t < 0.0 || (t > len && !tip) {
        return None;
    }
    let radial = s.p - (c.a() + c.axis() * t.min(len));
    if s.n.dot(radial) <= 0.0 {
        return None;
    }
    let off = radial.length() - c.radius();
    Some((off.abs(), off, radial.normalize_or_zero()))
}

/// Points of element `id`'s surface (module docs).
fn surface_points(
    body: &BodyModel,
    posed: &PosedBody,
    skinned: &[(Vec<[Vec3; 3]>, Vec3)],
    id: usize,
) -> Vec<Vec3> {
    let mut out = Vec::new();
    if id < TRIANGLE_COUNT {
        let [a, b, c] = posed.triangles[id].vertices();
        let n = skinned[id].1;
        let nd = 8;
        for i in 0..=nd {
            for j in 0..=nd - i {
                let [u, v, w] = [i, j, nd - i - j].map(|x| x as f32 / nd as f32);
                out.push(a * u + b * v + c * w + n * body.skin_height_at(id, [u, v, w]));
            }
        }
        return out;
    }
    if id == layout::HEAD {
        let h = &posed.head;
        let pole = h.pole();
        let e1 = pole.any_orthonormal_vector();
        let e2 = pole.cross(e1);
        // Heights z = cos(polar) from 1 down to −0.5: the upper three
        // quarters of the sphere's area; the rest is inside the neck.
        let k = 160;
        for i in 0..k {
            let z = 1.0 - 1.5 * (i as f32 + 0.5) / k as f32;
            let rho = (1.0 - z * z).max(0.0).sqrt();
            let phi = i as f32 * 2.399_963;
            let d = pole * z + (e1 * phi.cos() + e2 * phi.sin()) * rho;
            out.push(h.center() + d * h.radius());
        }
        return out;
    }
    let c = &posed.capsules[id - layout::CAPSULE_BASE];
    let (ax, u) = (c.axis(), c.ref_dir());
    let v = ax.cross(u);
    let ring = |centre: Vec3, r: f32, out: &mut Vec<Vec3>| {
        for k in 0..12 {
            let th = k as f32 * std::f32::consts::TAU / 12.0;
            out.push(centre + (u * th.cos() + v * th.sin()) * r);
        }
    };
    for k in 0..8 {
        let t = (k as f32 + 0.5) / 8.0;
        ring(c.a() + ax * (c.length() * t), c.radius(), &mut out);
    }
    if matches!(ELEMENTS[id].part, BodyPart::Finger(_, _, 2)) {
        for el in [0.5f32, 1.0] {
            ring(
                c.b() + ax * (c.radius() * el.sin()),
                c.radius() * el.cos(),
                &mut out,
            );
        }
        out.push(c.b() + ax * c.radius());
    }
    out
}

/// Per anchor used by a fitted triangle: the anchor raised by its skin
/// height along the mean normal of those triangles, to their mesh.
fn anchor_distances(
    body: &BodyModel,
    posed: &PosedBody,
    skinned: &[(Vec<[Vec3; 3]>, Vec3)],
    fitted: &[bool],
    dist: impl Fn(usize, Vec3) -> Option<f32>,
) -> Vec<f32> {
    let corner = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut out = Vec::new();
    for k in 0..layout::ANCHOR_COUNT {
        let mut raised = Vec3::ZERO;
        let mut first = None;
        let mut n = 0;
        for t in (0..TRIANGLE_COUNT).filter(|&t| fitted.get(t).copied().unwrap_or(false)) {
            if let Some(s) = body.triangle_anchors[t]
                .iter()
                .position(|&a| a as usize == k)
            {
                raised += posed.anchors_ws[k] + skinned[t].1 * body.skin_height_at(t, corner[s]);
                first.get_or_insert(t);
                n += 1;
            }
        }
        if let Some(t) = first {
            if let Some(d) = dist(t, raised / n as f32) {
                out.push(d);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Barycentrics of the plane projection: a point above the centroid of
    /// the unit right triangle has (1/3, 1/3, 1/3); one beyond the
    /// hypotenuse has a negative first weight; a degenerate triangle is
    /// never inside.
    #[test]
    fn plane_barycentrics_closed_form() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let w = plane_barycentrics(Vec3::new(1.0 / 3.0, 1.0 / 3.0, 5.0), a, b, c);
        assert!(w.iter().all(|x| (x - 1.0 / 3.0).abs() < 1e-6), "{w:?}");
        let w = plane_barycentrics(Vec3::new(0.8, 0.8, -1.0), a, b, c);
        assert!(w[0] < 0.0 && (w[1] - 0.8).abs() < 1e-6);
        assert!(plane_barycentrics(Vec3::ZERO, a, b, b * 2.0)
            .iter()
            .any(|&x| x < 0.0));
    }

    /// Nearest-rank statistics of 1..=100 mm: median 51 mm (rank 49.5
    /// rounds to index 50), p95 95 mm, max 100 mm; limits are inclusive.
    #[test]
    fn stats_nearest_rank() {
        let mut d: Vec<f32> = (1..=100).rev().map(|x| x as f32 * 1e-3).collect();
        let s = Stats::of(&mut d).unwrap();
        assert_eq!(s.count, 100);
        assert!((s.median - 0.051).abs() < 1e-7 && (s.p95 - 0.095).abs() < 1e-7);
        assert!((s.max - 0.1).abs() < 1e-7 && !s.within_limits());
        let ok = Stats {
            count: 1,
            median: MEDIAN_LIMIT,
            p95: P95_LIMIT,
            max: 1.0,
        };
        assert!(ok.within_limits());
        assert!(Stats::of(&mut []).is_none());
    }

    /// Every element kind has its bone group, and the groups are the fit's
    /// (trunk: torso and thighs; head: head, jaw, eyes; a palm: its hand).
    #[test]
    fn element_groups() {
        for id in 0..ELEMENT_COUNT {
            assert!(!element_bones(id).is_empty(), "{}", ELEMENTS[id].name);
        }
        assert_eq!(element_bones(0), TRUNK_FIT.to_vec());
        assert_eq!(element_bones(layout::HEAD), HEAD_BONES.to_vec());
        assert!(element_bones(layout::palm(Side::Right)[0]).contains(&HumanBone::RightHand));
        assert_eq!(CheckKind::of_element(layout::HEAD), CheckKind::Head);
        assert_eq!(
            CheckKind::of_element(layout::thigh(Side::Left)),
            CheckKind::Limb
        );
    }
}

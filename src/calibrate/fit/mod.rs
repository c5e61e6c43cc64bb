//! Fitting the coarse body surface to an avatar's mesh
//! ([`calibrate_avatar`]) and the performer's calibration
//! ([`calibrate_performer`]).
//!
//! # Method
//! Start from [`BodyModel::from_skeleton_anthropometric`] (topology, bones,
//! frames, targets) and move geometry onto the mesh, in the bind pose, using
//! only vertices *owned* by a bone (its summed weight the largest, the
//! humanoid's at least half; capsule radii from the vertices one joint
//! dominates; see `parts`), so skirts, hair and props skinned to their own
//! joints stay out:
//! - **Capsules** (limbs and finger segments): radius = the
//!   [`LIMB_RADIUS_QUANTILE`] (65th percentile) of the distances of the
//!   bone's vertices to the capsule axis, over the vertices whose projection
//!   falls on the segment (limbs: the middle 80 % of it, away from the joint
//!   bulges; fingers, and limbs with fewer than [`MIN_VERTICES`] there such
//!   as a box per bone: all of it). A distal finger segment also gets its tip
//!   from the mesh (98th percentile of the projections along its axis) and
//!   its fingertip target is moved to stay on the capsule's pad. Fewer than
//!   [`MIN_VERTICES`] vertices: the anthropometric radius is kept and flagged.
//! - **Head sphere**: algebraic least-squares sphere through the head's
//!   vertices (head, jaw, eyes), refitted four times on the 80 % best
//!   residuals (trimmed least squares); radius = 60th percentile of the distances to its centre.
//! - **Face**: from the head triangles, lines cast along the body's forward
//!   (`rest::facing`) relative to the fitted sphere (centre `c`, radius
//!   `R`): nose tip = the front-most hit of 9 lines at `c − (0.05…0.61)·R·up`;
//!   temples = front hits at `c ± 0.65R·left + 0.1R·up`; jaw corners at
//!   `c ± 0.55R·left − 0.6R·up`. A missed line puts the anchor on the sphere.
//! - **Trunk**: for each anchor, on the torso's triangles (hips, spine,
//!   chest, upper chest, neck, shoulders, and the thighs for the hip line
//!   and buttocks below the hip joints), at the anchor's height through
//!   its bone's joint: the half-width from a sideways line (anchor at 0.8 of
//!   it; not at the shoulder levels F0/B0, where the line runs into the
//!   shoulder), then the depth from the front-most (back-most) hits of 4
//!   lines along ±forward spread from the centre line to the anchor: on the
//!   **front levels below the shoulder the outermost hit**, elsewhere (the
//!   shoulder level F0 and the back) their mean. The band is a flat chord
//!   between the left and right anchors, so on a round belly the outermost
//!   hit (the centre line's) keeps the chord at the skin in the middle and
//!   floats it in front of the flanks; a hand retro-projected onto it lands
//!   on the skin, not in it. (The mean, used before on the front too, put
//!   the mesh-calibrated ogre's belly band ~4 cm inside the skin and its
//!   hands into the belly.) At F0 and on the back the outermost hit was
//!   measured to make things worse (live jitter of a hand on the opposite
//!   shoulder 0.9 → 1.2–1.5 on every avatar; the back's fit residuals up
//!   by 50 %) for no contact gained, so they keep the mean.
//! - **Palms**: in the hand's canonical frame (normal = the canonical
//!   T-pose's palm-down `−Y` carried back to the rig by
//!   [`crate::skeleton::rest::RestFrames`]), each palm anchor is raised to
//!   the 90th percentile of the palm-side heights of the hand's vertices
//!   (hand, thumb metacarpal, proximal phalanges and the forearm, whose skin
//!   often covers the wrist crease) within `0.3 ×` palm
//!   length of it in the palm plane; the dorsum target drops to the 10th
//!   percentile (the back of the hand); palm targets follow their anchors.
//! - **Soles**: from the foot and toe vertices: sole height = their 2nd
//!   percentile `y`; heel and toe extents along the foot; heel anchors at
//!   10 % of the foot length, ball anchors at the toe joint; half-widths =
//!   0.85 × the 90th percentile of the vertices' medial/lateral offsets in a
//!   band around each. Sole targets follow; leg length and sacrum height are
//!   recomputed from the new heels.
//!
//! - **Skin heights** (see `skin`): the trunk and face triangles are flat
//!   chords; along each one's normal, the mesh's outermost crossing above a
//!   15-point lattice gives its skin height field
//!   ([`crate::egocentric::skin`]), so contacts are carried from skin to
//!   skin rather than chord to chord. Then the front bands below the
//!   shoulder are moved forward onto the skin's upper envelope (no skin in
//!   front of them; see `skin`) and the fields re-sampled.
//!
//! Every fitted value is sanity-checked (finite, positive, within a factor
//! of the anthropometric value) and falls back with a note otherwise.
//! Triangles are re-wound outward, τ is recomputed and the model validated.

use std::collections::BTreeMap;

use glam::{Affine3A, Vec3};

mod skin;
mod triangles;

use super::parts::{quantile, Soup};
use super::{AssetKey, Calibration, ElementFit, FitSource, HashOf, Subject};
use crate::avatar::Avatar;
use crate::egocentric::layout::{self, ELEMENTS, ELEMENT_COUNT};
use crate::egocentric::{BodyModel, Measurements};
use crate::error::{Error, Result};
use crate::skeleton::rest;
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side, Skeleton};
use crate::surface::ElementKind;

/// Percentile (as a fraction) of vertex–axis distances taken as a capsule's
/// radius: above the median so the capsule encloses most of the limb, below
/// the top so folds, buttons and a stray strap don't inflate it.
pub const LIMB_RADIUS_QUANTILE: f32 = 0.65;
/// Minimum number of owned vertices for fitting an element to the mesh.
pub const MIN_VERTICES: usize = 8;

use HumanBone as B;
const TORSO: [HumanBone; 7] = [
    B::Hips,
    B::Spine,
    B::Chest,
    B::UpperChest,
    B::Neck,
    B::LeftShoulder,
    B::RightShoulder,
];
/// The trunk grid is fitted to the torso plus the thighs: the hip line and
/// the buttocks lie below the hip joints, where skin is usually the thighs'.
pub(crate) const TRUNK_FIT: [HumanBone; 9] = [
    B::Hips,
    B::Spine,
    B::Chest,
    B::UpperChest,
    B::Neck,
    B::LeftShoulder,
    B::RightShoulder,
    B::LeftUpperLeg,
    B::RightUpperLeg,
];
/// The head's bones (sphere and face).
pub(crate) const HEAD: [HumanBone; 4] = [B::Head, B::Jaw, B::LeftEye, B::RightEye];

fn pick(side: Side, l: HumanBone) -> HumanBone {
    if side == Side::Left {
        l
    } else {
        l.mirror()
    }
}

struct Fitter<'a> {
    body: BodyModel,
    soup: Soup,
    world: Vec<Affine3A>,
    inv: Vec<Affine3A>,
    map: &'a HumanoidMap,
    skeleton: &'a Skeleton,
    forward: Vec3,
    left: Vec3,
    fits: Vec<ElementFit>,
    /// Per anchor: fitted to the mesh.
    anchor_fitted: Vec<bool>,
    /// Palm normal (world, rest) per side, left first.
    palm_normal: [Vec3; 2],
    notes: Vec<String>,
}

impl Fitter<'_> {
    fn pos(&self, j: usize) -> Vec3 {
        self.world[j].translation.into()
    }
    fn anchor_ws(&self, k: usize) -> Vec3 {
        self.world[self.body.anchor_joint[k] as usize]
            .transform_point3(self.body.anchor_offset_ls[k])
    }
    fn set_anchor_ws(&mut self, k: usize, p: Vec3) {
        self.body.anchor_offset_ls[k] =
            self.inv[self.body.anchor_joint[k] as usize].transform_point3(p);
        self.anchor_fitted[k] = true;
    }
    fn target_ws(&self, slot: usize) -> Vec3 {
        self.world[self.body.target_joint[slot] as usize]
            .transform_point3(self.body.target_offset_ls[slot])
    }
    fn set_target_ws(&mut self, slot: usize, p: Vec3) {
        self.body.target_offset_ls[slot] =
            self.inv[self.body.target_joint[slot] as usize].transform_point3(p);
    }
    fn joint_of(&self, b: HumanBone) -> Option<usize> {
        self.map.joint(b).filter(|&j| j < self.skeleton.len())
    }

    fn capsules(&mut self) {
        for k in 0..self.body.capsule_layout.len() {
            let id = self.body.capsule_layout[k] as usize;
            let Some(bone) = ELEMENTS[id].bone else {
                continue;
            };
            let m = self.world[self.body.capsule_joint[k] as usize];
            let (a, b) = (
                m.transform_point3(self.body.capsule_a_ls[k]),
                m.transform_point3(self.body.capsule_b_ls[k]),
            );
            let axis = b - a;
            let len2 = axis.length_squared();
            let verts = self.soup.vertices_dominated_by(&[bone]);
            let finger = bone.finger();
            let on_segment = |t0: f32, t1: f32| -> Vec<f32> {
                if len2 <= 0.0 {
                    return Vec::new();
                }
                verts
                    .iter()
                    .filter_map(|p| {
                        let t = (*p - a).dot(axis) / len2;
                        (t0..=t1).contains(&t).then(|| p.distance(a + axis * t))
                    })
                    .collect()
            };
            let mut d = if finger.is_some() {
                on_segment(0.0, 1.0)
            } else {
                on_segment(0.1, 0.9)
            };
            if d.len() < MIN_VERTICES {
                // Low-poly meshes (a box per bone) have vertices only at the ends.
                d = on_segment(-0.02, 1.02);
            }
            // Radii are stored in the joint's frame (posing multiplies them
            // by its uniform scale); the fit works in model space.
            let scale = crate::surface::uniform_scale(&m);
            let old_r = self.body.capsule_radius[k] * scale;
            if d.len() < MIN_VERTICES {
                self.fits[id].note = Some(format!(
                    "{} vertices on the segment (< {MIN_VERTICES}): anthropometric radius",
                    d.len()
                ));
                continue;
            }
            let r = quantile(&mut d, LIMB_RADIUS_QUANTILE).unwrap_or(0.0);
            if !(r.is_finite() && r > 0.05 * old_r && r < 8.0 * old_r) {
                self.fits[id].note = Some(format!(
                    "fitted radius {r:.4} m implausible (anthropometric {old_r:.4} m): kept"
                ));
                continue;
            }
            let rms = (d.iter().map(|x| (x - r).powi(2)).sum::<f32>() / d.len() as f32).sqrt();
            self.body.capsule_radius[k] = r / scale;
            self.fits[id] = ElementFit {
                source: FitSource::Mesh,
                radius: Some(r / scale),
                residual: Some(rms),
                vertices: d.len(),
                ..self.fits[id].clone()
            };
            if let Some((side, digit, 2)) = finger {
                self.fit_fingertip(k, side, digit, a, b, old_r, &verts, r);
            }
        }
    }

    /// Distal segment `k`: tip from the mesh, then the fingertip pad target
    /// moved to the new capsule (same pad direction, 3/4 along, on the surface).
    #[allow(clippy::too_many_arguments)]
    fn fit_fingertip(
        &mut self,
        k: usize,
        side: Side,
        digit: Digit,
        a: Vec3,
        b: Vec3,
        old_r: f32,
        verts: &[Vec3],
        r: f32,
    ) {
        let dir = (b - a).normalize_or_zero();
        if dir == Vec3::ZERO {
            return;
        }
        let mut proj: Vec<f32> = verts
            .iter()
            .filter_map(|p| {
                let s = (*p - a).dot(dir);
                (s >= 0.0 && p.distance(a + dir * s) < 2.0 * r).then_some(s)
            })
            .collect();
        let old_len = a.distance(b);
        let mut new_b = b;
        if let Some(tip) = quantile(&mut proj, 0.98) {
            let len = tip - r;
            if len > 0.3 * old_len && len < 3.0 * (old_len + old_r) {
                new_b = a + dir * len;
                let j = self.body.capsule_joint[k] as usize;
                self.body.capsule_b_ls[k] = self.inv[j].transform_point3(new_b);
            }
        }
        if let Some(slot) = self.body.target_slot(layout::fingertip(side, digit)) {
            let t = self.target_ws(slot);
            let on_axis = a + (b - a) * 0.75;
            let pad = crate::surface::perpendicular_unit(t - on_axis, dir);
            self.set_target_ws(slot, a + (new_b - a) * 0.75 + pad * r);
        }
    }

    fn head(&mut self) -> (Vec3, f32) {
        let hj = self.body.head_joint as usize;
        let c0 = self.world[hj].transform_point3(self.body.head_center_ls);
        let scale = crate::surface::uniform_scale(&self.world[hj]);
        let r0 = self.body.head_radius * scale;
        let verts = self.soup.vertices_of(&HEAD);
        let id = layout::HEAD;
        if verts.len() < 4 * MIN_VERTICES {
            self.fits[id].note = Some(format!(
                "{} head vertices: anthropometric sphere",
                verts.len()
            ));
            return (c0, r0);
        }
        let Some(c) = fit_sphere(&verts) else {
            self.fits[id].note = Some("head vertices are degenerate: anthropometric sphere".into());
            return (c0, r0);
        };
        let mut d: Vec<f32> = verts.iter().map(|p| p.distance(c)).collect();
        let r = quantile(&mut d, 0.6).unwrap_or(0.0);
        if !(r.is_finite() && r > 0.2 * r0 && r < 6.0 * r0 && c.distance(self.pos(hj)) < 3.0 * r) {
            self.fits[id].note = Some(format!(
                "fitted head sphere (r {r:.3} m) implausible: anthropometric sphere"
            ));
            return (c0, r0);
        }
        let rms = (d.iter().map(|x| (x - r).powi(2)).sum::<f32>() / d.len() as f32).sqrt();
        self.body.head_center_ls = self.inv[hj].transform_point3(c);
        self.body.head_radius = r / scale;
        self.fits[id] = ElementFit {
            source: FitSource::Mesh,
            radius: Some(r / scale),
            residual: Some(rms),
            vertices: d.len(),
            ..self.fits[id].clone()
        };
        (c, r)
    }
}

/// Centre of the algebraic least-squares sphere through `points`
/// (minimises Σ(|p − c|² − r²)², linear in `(c, r² − |c|²)`), refitted four
/// times on the 80 % of points nearest the previous sphere (trimmed least
/// squares: hair buns, ears and props pull it less). `None` when
/// the points are degenerate (fewer than 4, or coplanar).
fn fit_sphere(points: &[Vec3]) -> Option<Vec3> {
    fn solve(points: &[Vec3], mean: Vec3) -> Option<(Vec3, f32)> {
        let mut m = glam::DMat4::ZERO;
        let mut v = glam::DVec4::ZERO;
        for p in points {
            let q = (*p - mean).as_dvec3();
            let row = glam::DVec4::new(2.0 * q.x, 2.0 * q.y, 2.0 * q.z, 1.0);
            m += glam::DMat4::from_cols(row * row.x, row * row.y, row * row.z, row * row.w);
            v += row * q.length_squared();
        }
        if points.len() < 4 || m.determinant().abs() < 1e-18 {
            return None;
        }
        let u = m.inverse() * v;
        let c = glam::DVec3::new(u.x, u.y, u.z);
        let r2 = u.w + c.length_squared();
        (r2 > 0.0 && c.is_finite()).then(|| (c.as_vec3() + mean, r2.sqrt() as f32))
    }
    let mean = points.iter().copied().sum::<Vec3>() / points.len().max(1) as f32;
    let (mut c, mut r) = solve(points, mean)?;
    for _ in 0..4 {
        let mut res: Vec<f32> = points.iter().map(|p| (p.distance(c) - r).abs()).collect();
        let cut = quantile(&mut res, 0.8)?;
        let kept: Vec<Vec3> = points
            .iter()
            .copied()
            .filter(|p| (p.distance(c) - r).abs() <= cut)
            .collect();
        match solve(&kept, mean) {
            Some(s) => (c, r) = s,
            None => break,
        }
    }
    Some(c)
}

/// The initial report: present elements anthropometric, missing digits absent.
fn initial_fits(body: &BodyModel) -> Vec<ElementFit> {
    (0..ELEMENT_COUNT)
        .map(|i| {
            let e = &ELEMENTS[i];
            let (source, radius) = match e.kind {
                ElementKind::Triangle => (FitSource::Anthropometric, None),
                ElementKind::Capsule => match body.capsule_slot(i) {
                    Some(k) => (FitSource::Anthropometric, Some(body.capsule_radius[k])),
                    None => (FitSource::Absent, None),
                },
                ElementKind::Sphere => (FitSource::Anthropometric, Some(body.head_radius)),
            };
            let note =
                (source == FitSource::Absent).then(|| "digit not in the skeleton".to_string());
            ElementFit {
                id: i as u8,
                name: e.name.to_string(),
                source,
                radius,
                residual: None,
                vertices: 0,
                note,
            }
        })
        .collect()
}

fn rms(v: &[f32]) -> f32 {
    (v.iter().map(|x| x * x).sum::<f32>() / v.len().max(1) as f32).sqrt()
}

impl Fitter<'_> {
    /// Leg length and sacrum height from the (new) heel anchors, as
    /// [`BodyModel::from_skeleton_anthropometric`] defines them.
    fn finish_lengths(&mut self) {
        let heel = 0.25
            * [Side::Left, Side::Right]
                .iter()
                .flat_map(|&s| layout::anchors_sole(s)[..2].to_vec())
                .map(|k| self.anchor_ws(k).y)
                .sum::<f32>();
        let p = |b: HumanBone| self.joint_of(b).map(|j| self.pos(j));
        let leg = |u: HumanBone, k: HumanBone, f: HumanBone| -> Option<f32> {
            Some(p(u)?.distance(p(k)?) + p(k)?.distance(p(f)?) + p(f)?.y - heel)
        };
        if let (Some(l), Some(r), Some(h)) = (
            leg(B::LeftUpperLeg, B::LeftLowerLeg, B::LeftFoot),
            leg(B::RightUpperLeg, B::RightLowerLeg, B::RightFoot),
            p(B::Hips),
        ) {
            let len = 0.5 * (l + r);
            if len.is_finite() && len > 0.0 {
                self.body.leg_length = len;
                self.body.standing_sacrum_height = h.y - heel;
            }
        }
    }
}

/// Bone name → joint name of `map` on `skeleton`.
fn humanoid_names(skeleton: &Skeleton, map: &HumanoidMap) -> BTreeMap<String, String> {
    HumanBone::ALL
        .iter()
        .filter_map(|&b| {
            map.joint(b)
                .filter(|&j| j < skeleton.len())
                .map(|j| (b.name().to_string(), skeleton.names[j].clone()))
        })
        .collect()
}

/// Vertices owned by humanoid bones below which a mesh counts as "not
/// skinned to the humanoid" and the whole surface stays anthropometric.
const MIN_OWNED_VERTICES: usize = 64;

/// Calibrates `avatar` mapped by `map`: fits the coarse body surface to its
/// mesh as the module docs describe, or, when it has no mesh skinned to the
/// humanoid (fewer than 64 owned vertices, or no torso vertex), builds it
/// from the skeleton and anthropometric ratios with `source:
/// "anthropometric"`.
///
/// The asset key hashes the skeleton ([`super::skeleton_hash`],
/// [`HashOf::Skeleton`]); callers that have the file replace it with the
/// file's hash ([`Calibration::key_to_file`]).
///
/// Errors when `map` lacks a required bone or the rest pose is degenerate
/// (as [`BodyModel::from_skeleton_anthropometric`]), or when the fitted model
/// fails [`BodyModel::validate`] (a bug: reported, not panicked).
pub fn calibrate_avatar(avatar: &Avatar, map: &HumanoidMap) -> Result<Calibration> {
    let sk = &avatar.skeleton;
    let body = BodyModel::from_skeleton_anthropometric(sk, map, &Measurements::default())?;
    let world = sk.rest_world_vec();
    let inv = world.iter().map(|m| m.inverse()).collect();
    let soup = Soup::new(avatar, map, &world);
    let forward = rest::facing(sk, map);
    let mut f = Fitter {
        fits: initial_fits(&body),
        anchor_fitted: vec![false; layout::ANCHOR_COUNT],
        palm_normal: [Vec3::NEG_Y; 2],
        body,
        soup,
        world,
        inv,
        map,
        skeleton: sk,
        forward,
        left: Vec3::Y.cross(forward),
        notes: Vec::new(),
    };
    let owned = f.soup.owned_count();
    let torso = f.soup.vertices_of(&TORSO).len();
    let mut source = FitSource::Mesh;
    if owned < MIN_OWNED_VERTICES || torso == 0 {
        source = FitSource::Anthropometric;
        let why = if avatar.meshes.is_empty() {
            "no mesh".to_string()
        } else {
            format!("{owned} vertices owned by humanoid bones, {torso} on the torso")
        };
        f.notes.push(format!(
            "{why}: surface from the skeleton and anthropometric ratios"
        ));
        for e in &mut f.fits {
            if e.source != FitSource::Absent {
                e.note = Some("no mesh skinned to the humanoid".into());
            }
        }
    } else {
        // Palm normals as the anthropometric builder chose them, for windings
        // when a hand has no mesh.
        for side in Side::BOTH {
            let [a, b, c] = f.body.triangle_anchors[layout::palm(side)[0]];
            let [pa, pb, pc] = [a, b, c].map(|k| f.anchor_ws(k as usize));
            f.palm_normal[layout::side_index(side)] =
                (pb - pa).cross(pc - pa).normalize_or(Vec3::NEG_Y);
        }
        f.capsules();
        let (c, r) = f.head();
        f.face(c, r);
        f.trunk();
        f.palms()?;
        f.soles();
        f.finish_triangles();
        f.skin();
        f.front_envelope();
        // The residuals of the bands the envelope moved.
        f.finish_triangles();
        f.finish_lengths();
        if f.fits.iter().all(|e| e.source != FitSource::Mesh) {
            source = FitSource::Anthropometric;
            f.notes.push("no element could be fitted to the mesh (it does not cover the humanoid's body): anthropometric surface".into());
        }
    }
    let standing_height = if source == FitSource::Mesh {
        let (lo, hi) = f
            .soup
            .positions
            .iter()
            .zip(&f.soup.bone)
            .filter(|(_, &b)| b != super::parts::NO_BONE)
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), (p, _)| {
                (lo.min(p.y), hi.max(p.y))
            });
        hi - lo
    } else {
        rest::standing_height(sk, map)
    };
    if f.body.standing_sacrum_height <= 0.0 {
        f.notes.push(format!(
            "the hips joint is not above the heels (sacrum height {:.3} m): check the humanoid map",
            f.body.standing_sacrum_height
        ));
    }
    let mut body = f.body;
    body.compute_tau(sk);
    body.validate()
        .map_err(|e| Error::invalid(format!("calibration of '{}'", avatar.name), e.to_string()))?;
    Ok(Calibration {
        subject: Subject::Avatar,
        source,
        asset: AssetKey {
            name: avatar.name.clone(),
            sha256: super::skeleton_hash(sk),
            hash_of: HashOf::Skeleton,
        },
        joint_names: sk.names.clone(),
        humanoid: humanoid_names(sk, map),
        standing_height,
        sacrum_height: body.standing_sacrum_height,
        body,
        elements: f.fits,
        notes: f.notes,
    })
}

/// The calibration of a performer: `skeleton` (rest pose as captured) plus
/// anthropometric ratios scaled by its segment lengths, overridden by
/// `measurements` where given ([`BodyModel::from_skeleton_anthropometric`]).
/// Every element is [`FitSource::Anthropometric`]; the asset key hashes the
/// skeleton and is named `"performer"` (rename `asset.name` as needed).
///
/// Errors as [`BodyModel::from_skeleton_anthropometric`] (a missing
/// required bone, a non-positive measurement, a degenerate rest pose).
pub fn calibrate_performer(
    skeleton: &Skeleton,
    map: &HumanoidMap,
    measurements: &Measurements,
) -> Result<Calibration> {
    let body = BodyModel::from_skeleton_anthropometric(skeleton, map, measurements)?;
    let elements = initial_fits(&body);
    Ok(Calibration {
        subject: Subject::Performer,
        source: FitSource::Anthropometric,
        asset: AssetKey {
            name: "performer".into(),
            sha256: super::skeleton_hash(skeleton),
            hash_of: HashOf::Skeleton,
        },
        joint_names: skeleton.names.clone(),
        humanoid: humanoid_names(skeleton, map),
        standing_height: measurements
            .height
            .unwrap_or_else(|| rest::standing_height(skeleton, map)),
        sacrum_height: body.standing_sacrum_height,
        body,
        elements,
        notes: Vec::new(),
    })
}

/// The calibration document of an already built `body` on `skeleton`
/// (mapped by `map`): every element reported [`FitSource::Anthropometric`]
/// (or absent), keyed to the skeleton ([`HashOf::Skeleton`]) under `name`,
/// with `standing_height` in metres. Used to hand a solver set-up built
/// natively (e.g. a generated preset's) to another runtime — the wasm
/// solver — so that both solve with the same body model, bit for bit.
///
/// Errors when the body model does not pass [`BodyModel::validate`] or does
/// not fit the skeleton (joint count).
pub fn calibration_of_body(
    subject: Subject,
    name: &str,
    skeleton: &Skeleton,
    map: &HumanoidMap,
    body: &BodyModel,
    standing_height: f32,
) -> Result<Calibration> {
    body.validate()?;
    if body.joint_count != skeleton.len() {
        return Err(crate::error::Error::invalid(
            "calibration",
            format!(
                "body model has {} joints, skeleton has {}",
                body.joint_count,
                skeleton.len()
            ),
        ));
    }
    let c = Calibration {
        subject,
        source: FitSource::Anthropometric,
        asset: AssetKey {
            name: name.into(),
            sha256: super::skeleton_hash(skeleton),
            hash_of: HashOf::Skeleton,
        },
        joint_names: skeleton.names.clone(),
        humanoid: humanoid_names(skeleton, map),
        standing_height,
        sacrum_height: body.standing_sacrum_height,
        body: body.clone(),
        elements: initial_fits(body),
        notes: Vec::new(),
    };
    c.validate()?;
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points exactly on a sphere (centre (1, 2, 3), radius 0.5) give back
    /// its centre: the algebraic fit is exact on exact data. Adding a clump
    /// of outliers (a "ponytail") on one side barely moves it once the 20 %
    /// worst residuals are dropped.
    #[test]
    fn sphere_fit_exact_and_robust() {
        let c = Vec3::new(1.0, 2.0, 3.0);
        let mut pts: Vec<Vec3> = (0..200)
            .map(|i| {
                let (t, p) = (i as f32 * 0.61, (i as f32 / 200.0) * std::f32::consts::PI);
                c + 0.5 * Vec3::new(p.sin() * t.cos(), p.cos(), p.sin() * t.sin())
            })
            .collect();
        assert!(fit_sphere(&pts).unwrap().distance(c) < 1e-4);
        pts.extend((0..30).map(|i| c + Vec3::new(0.0, -0.3, -0.8 - 0.01 * i as f32)));
        let moved = fit_sphere(&pts).unwrap().distance(c);
        assert!(moved < 0.05, "{moved}");
        // Degenerate: coplanar points.
        assert!(fit_sphere(&[Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)]).is_none());
    }
}

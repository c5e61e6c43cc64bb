//! [`BodyModel`]: the calibrated coarse surface of one body (performer or
//! avatar), stored data-oriented and attached to its skeleton, and
//! [`PosedBody`]: that surface posed into world space for one frame.
//!
//! # What is stored
//! - Triangle *anchors* (39, in [`layout::ANCHORS`] order): a joint and an
//!   offset in that joint's frame (`_ls`, metres). Triangles are triples of
//!   anchor ids, so a trunk triangle spanning hips/spine/chest anchors bends
//!   with the spine.
//! - Capsules (only the present ones, with their layout ids): joint, both
//!   segment ends and the angular reference direction in the joint's frame,
//!   radius (metres).
//! - The head sphere: joint, centre, pole and reference direction `_ls`, radius.
//! - Targets (only the present ones, with their layout ids): joint and offset `_ls`.
//! - τ: per (target, element) in layout space, the skeletal path length
//!   (metres) between the element's bone(s) and the target's joint.
//! - Leg length and standing sacrum height (metres).
//! - Optionally, the skin height field of every triangle ([`super::skin`]):
//!   where the mesh lies relative to the triangle's plane, sampled at
//!   calibration (empty: no mesh, `h = 0`).
//!
//! Fitting a surface to an avatar's mesh only has to change anchor offsets,
//! capsule ends/radii and the sphere: the topology is fixed by the layout.

use glam::{Affine3A, Vec3};
use serde::{Deserialize, Serialize};

use super::layout::{
    self, ANCHOR_COUNT, CAPSULE_BASE, CAPSULE_COUNT, ELEMENT_COUNT, TARGET_COUNT, TRIANGLE_COUNT,
};
use super::skin::{skin_height, MAX_SKIN_HEIGHT, SKIN_SAMPLES};
use crate::error::{Error, Result};
use crate::skeleton::Skeleton;
use crate::surface::{Capsule, Sphere, Triangle};

/// The calibrated coarse body surface of one body (see the module docs).
///
/// Invariants (checked by [`BodyModel::validate`]): per-kind arrays have
/// equal lengths; joints are `< joint_count`; layout ids are in range,
/// increasing and of the right kind; `tau` has `TARGET_COUNT × ELEMENT_COUNT`
/// finite non-negative entries; lengths are finite and positive; the skin
/// field is empty or has `TRIANGLE_COUNT × SKIN_SAMPLES` finite entries
/// within ±[`MAX_SKIN_HEIGHT`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyModel {
    /// Number of joints of the skeleton this model is attached to.
    pub joint_count: usize,
    /// Joint of each triangle anchor ([`layout::ANCHORS`] order).
    pub anchor_joint: Vec<u32>,
    /// Offset of each anchor in its joint's frame, metres.
    pub anchor_offset_ls: Vec<Vec3>,
    /// The three anchors of each triangle (layout order), counter-clockwise
    /// seen from outside (outward normal `(b−a)×(c−a)`).
    pub triangle_anchors: Vec<[u16; 3]>,
    /// Layout id of each present capsule (increasing).
    pub capsule_layout: Vec<u8>,
    /// Joint each capsule is attached to.
    pub capsule_joint: Vec<u32>,
    /// Segment start (the `t = 0` end) in the joint's frame, metres.
    pub capsule_a_ls: Vec<Vec3>,
    /// Segment end (the `t = 1` end) in the joint's frame, metres.
    pub capsule_b_ls: Vec<Vec3>,
    /// Capsule radius, metres.
    pub capsule_radius: Vec<f32>,
    /// Angular reference direction (`θ = 0`) in the joint's frame (unit; made
    /// perpendicular to the axis when posed).
    pub capsule_ref_ls: Vec<Vec3>,
    /// Joint of the head sphere.
    pub head_joint: u32,
    /// Sphere centre in the head joint's frame, metres.
    pub head_center_ls: Vec3,
    /// Sphere radius, metres.
    pub head_radius: f32,
    /// Sphere pole (the head's up) in the head joint's frame.
    pub head_pole_ls: Vec3,
    /// Sphere reference direction (the face's forward) in the head joint's frame.
    pub head_ref_ls: Vec3,
    /// Layout id of each present target (increasing).
    pub target_layout: Vec<u8>,
    /// Joint each target is attached to.
    pub target_joint: Vec<u32>,
    /// Target offset in its joint's frame, metres.
    pub target_offset_ls: Vec<Vec3>,
    /// τ in layout space, row-major `[target][element]`, metres (0 where the
    /// element or target is absent).
    pub tau: Vec<f32>,
    /// Leg length, metres: mean over both sides of thigh + shin length +
    /// ankle height above the heel anchors (rest pose). Scales the floor term.
    pub leg_length: f32,
    /// Height of the hips joint above the heel anchors in the rest pose
    /// (the paper's `h_c`, standing sacrum height), metres.
    pub standing_sacrum_height: f32,
    /// Skin height fields ([`super::skin`]): `TRIANGLE_COUNT × SKIN_SAMPLES`
    /// signed heights of the mesh above each triangle's plane along its
    /// outward normal, metres, row-major `[triangle][lattice sample]`; or
    /// empty (no mesh: `h = 0` everywhere, and documents older than the
    /// field).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skin_height: Vec<f32>,
}

/// A [`BodyModel`] posed into world space for one frame, in layout space.
///
/// Fixed-size arrays: absent capsules and targets keep a placeholder value
/// and are flagged off in [`PosedBody::element_present`] /
/// [`PosedBody::target_present`]. Fill with [`BodyModel::pose`].
#[derive(Clone, Debug)]
pub struct PosedBody {
    /// Triangle anchors, world, metres.
    pub anchors_ws: [Vec3; ANCHOR_COUNT],
    /// Triangles (layout ids `0..26`), world.
    pub triangles: [Triangle; TRIANGLE_COUNT],
    /// Capsules (layout ids `26..64`, index = id − 26), world.
    pub capsules: [Capsule; CAPSULE_COUNT],
    /// The head sphere, world.
    pub head: Sphere,
    /// Target points (layout order), world, metres.
    pub targets_ws: [Vec3; TARGET_COUNT],
    /// Bit `i` set when element `i` is present on this body.
    pub element_present: u128,
    /// Bit `j` set when target `j` is present on this body.
    pub target_present: u32,
    /// World height of the floor under this body, metres (0 by default):
    /// encode measures the floor heights `h_j` above it and decode puts
    /// the floor term on it (a rig whose frames stand on another level).
    pub floor_y: f32,
}

impl PosedBody {
    /// A posed body with placeholder geometry and the presence masks of `model`.
    pub fn new(model: &BodyModel) -> Self {
        let placeholder = Capsule::new(Vec3::ZERO, Vec3::Y, 0.0, Vec3::Z);
        let mut element_present: u128 = (1u128 << TRIANGLE_COUNT) - 1;
        element_present |= 1u128 << layout::HEAD;
        for &id in &model.capsule_layout {
            element_present |= 1u128 << id;
        }
        let mut target_present = 0u32;
        for &id in &model.target_layout {
            target_present |= 1u32 << id;
        }
        Self {
            anchors_ws: [Vec3::ZERO; ANCHOR_COUNT],
            triangles: [Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y); TRIANGLE_COUNT],
            capsules: [placeholder; CAPSULE_COUNT],
            head: Sphere::new(Vec3::ZERO, 0.0),
            targets_ws: [Vec3::ZERO; TARGET_COUNT],
            element_present,
            target_present,
            floor_y: 0.0,
        }
    }

    /// Whether element `i` (layout id) is present.
    #[inline]
    pub fn has_element(&self, i: usize) -> bool {
        i < ELEMENT_COUNT && self.element_present >> i & 1 == 1
    }

    /// Whether target `j` (layout id) is present.
    #[inline]
    pub fn has_target(&self, j: usize) -> bool {
        j < TARGET_COUNT && self.target_present >> j & 1 == 1
    }
}

impl BodyModel {
    /// Poses every element and target with the skeleton's world transforms
    /// (`world_from_joint[k]` maps joint `k`'s frame to the world), into
    /// preallocated `out`. Allocation-free.
    ///
    /// Capsule and sphere radii are multiplied by the uniform scale of their
    /// joint's transform (1 for rigid transforms). Identity: with the rest
    /// world transforms the posed body is the calibrated rest surface.
    ///
    /// # Panics
    /// If `world_from_joint.len() < self.joint_count` (a programming error:
    /// the transforms must come from this model's skeleton).
    pub fn pose(&self, world_from_joint: &[Affine3A], out: &mut PosedBody) {
        assert!(
            world_from_joint.len() >= self.joint_count,
            "one transform per joint of the model's skeleton"
        );
        debug_assert!(self.validate().is_ok());
        for k in 0..ANCHOR_COUNT {
            out.anchors_ws[k] = self.posed_anchor(world_from_joint, k);
        }
        for t in 0..TRIANGLE_COUNT {
            out.triangles[t] = self.posed_triangle(&out.anchors_ws, t);
        }
        for k in 0..self.capsule_layout.len() {
            out.capsules[self.capsule_layout[k] as usize - CAPSULE_BASE] =
                self.posed_capsule(world_from_joint, k);
        }
        out.head = self.posed_head(world_from_joint);
        for k in 0..self.target_layout.len() {
            out.targets_ws[self.target_layout[k] as usize] = self.posed_target(world_from_joint, k);
        }
    }

    /// [`BodyModel::pose`] of the elements and targets attached to the
    /// joints `j` with `moved[j]` only (triangles: those with a re-posed
    /// anchor). Allocation-free.
    ///
    /// Precondition: `out` holds this model posed (by `pose` or
    /// `pose_moved`) with transforms equal, as bits, to `world_from_joint`
    /// on every joint with `moved[j]` false. Identity (bit for bit): `out`
    /// then becomes exactly `pose(world_from_joint)`, since every element
    /// is a function of its own joint's transform only, computed by the
    /// same operations.
    ///
    /// # Panics
    /// As [`BodyModel::pose`], and if `moved.len() < self.joint_count`.
    pub fn pose_moved(&self, world_from_joint: &[Affine3A], moved: &[bool], out: &mut PosedBody) {
        assert!(
            world_from_joint.len() >= self.joint_count && moved.len() >= self.joint_count,
            "one transform and one flag per joint of the model's skeleton"
        );
        debug_assert!(self.validate().is_ok());
        let mut anchor_moved = 0u64;
        for k in 0..ANCHOR_COUNT {
            if moved[self.anchor_joint[k] as usize] {
                out.anchors_ws[k] = self.posed_anchor(world_from_joint, k);
                anchor_moved |= 1 << k;
            }
        }
        for t in 0..TRIANGLE_COUNT {
            let [a, b, c] = self.triangle_anchors[t];
            if (anchor_moved >> a | anchor_moved >> b | anchor_moved >> c) & 1 == 1 {
                out.triangles[t] = self.posed_triangle(&out.anchors_ws, t);
            }
        }
        for k in 0..self.capsule_layout.len() {
            if moved[self.capsule_joint[k] as usize] {
                out.capsules[self.capsule_layout[k] as usize - CAPSULE_BASE] =
                    self.posed_capsule(world_from_joint, k);
            }
        }
        if moved[self.head_joint as usize] {
            out.head = self.posed_head(world_from_joint);
        }
        for k in 0..self.target_layout.len() {
            if moved[self.target_joint[k] as usize] {
                out.targets_ws[self.target_layout[k] as usize] =
                    self.posed_target(world_from_joint, k);
            }
        }
    }

    /// Anchor `k`, world.
    #[inline(always)]
    fn posed_anchor(&self, world_from_joint: &[Affine3A], k: usize) -> Vec3 {
        world_from_joint[self.anchor_joint[k] as usize].transform_point3(self.anchor_offset_ls[k])
    }

    /// Triangle `t` from the posed anchors.
    #[inline(always)]
    fn posed_triangle(&self, anchors_ws: &[Vec3; ANCHOR_COUNT], t: usize) -> Triangle {
        let [a, b, c] = self.triangle_anchors[t].map(|k| anchors_ws[k as usize]);
        Triangle::new(a, b, c)
    }

    /// Capsule slot `k`, world.
    #[inline(always)]
    fn posed_capsule(&self, world_from_joint: &[Affine3A], k: usize) -> Capsule {
        let m = &world_from_joint[self.capsule_joint[k] as usize];
        let a = m.transform_point3(self.capsule_a_ls[k]);
        let b = m.transform_point3(self.capsule_b_ls[k]);
        let r = self.capsule_radius[k] * crate::surface::uniform_scale(m);
        let axis_ws = m.transform_vector3(self.capsule_b_ls[k] - self.capsule_a_ls[k]);
        let ref_ws = m.transform_vector3(self.capsule_ref_ls[k]);
        Capsule::from_axis(a, axis_ws, (b - a).length(), r, ref_ws)
    }

    /// The head sphere, world.
    #[inline(always)]
    fn posed_head(&self, world_from_joint: &[Affine3A]) -> Sphere {
        let m = &world_from_joint[self.head_joint as usize];
        Sphere::with_frame(
            m.transform_point3(self.head_center_ls),
            self.head_radius * crate::surface::uniform_scale(m),
            m.transform_vector3(self.head_pole_ls),
            m.transform_vector3(self.head_ref_ls),
        )
    }

    /// Target slot `k`, world.
    #[inline(always)]
    fn posed_target(&self, world_from_joint: &[Affine3A], k: usize) -> Vec3 {
        world_from_joint[self.target_joint[k] as usize].transform_point3(self.target_offset_ls[k])
    }

    /// A new [`PosedBody`] posed with `world_from_joint` (allocates nothing
    /// on the heap; convenience for set-up code and tests).
    pub fn posed(&self, world_from_joint: &[Affine3A]) -> PosedBody {
        let mut out = PosedBody::new(self);
        self.pose(world_from_joint, &mut out);
        out
    }

    /// The skin height of triangle `t` (layout id) at barycentrics `uvw`,
    /// metres ([`super::skin::skin_height`]; 0 when the model has no field).
    ///
    /// # Panics
    /// If `t ≥ 26` and the model has a field.
    #[inline]
    pub fn skin_height_at(&self, t: usize, uvw: [f32; 3]) -> f32 {
        if self.skin_height.is_empty() {
            return 0.0;
        }
        let lo = t * SKIN_SAMPLES;
        skin_height(&self.skin_height[lo..lo + SKIN_SAMPLES], uvw)
    }

    /// The skin *lift* of triangle `t` at barycentrics `uvw`: the part of
    /// the skin height standing in front of the triangle, `max(h, 0)`,
    /// metres — what encode and decode use (see [`super::skin`], "Only the
    /// skin in front of the chord").
    #[inline]
    pub fn skin_lift_at(&self, t: usize, uvw: [f32; 3]) -> f32 {
        self.skin_height_at(t, uvw).max(0.0)
    }

    /// Whether the model has a skin height field (fitted to a mesh).
    #[inline]
    pub fn has_skin(&self) -> bool {
        !self.skin_height.is_empty()
    }

    /// τ of target `j` and element `i` (layout ids), metres.
    ///
    /// # Panics
    /// If `j ≥ 28` or `i ≥ 65`.
    #[inline]
    pub fn tau(&self, j: usize, i: usize) -> f32 {
        assert!(j < TARGET_COUNT && i < ELEMENT_COUNT);
        self.tau[j * ELEMENT_COUNT + i]
    }

    /// The slot (index into the per-capsule arrays) of capsule layout id
    /// `i`, if present.
    pub fn capsule_slot(&self, i: usize) -> Option<usize> {
        self.capsule_layout.iter().position(|&id| id as usize == i)
    }

    /// The slot of target layout id `j`, if present.
    pub fn target_slot(&self, j: usize) -> Option<usize> {
        self.target_layout.iter().position(|&id| id as usize == j)
    }

    /// Checks the invariants listed on [`BodyModel`] (e.g. after loading a
    /// calibration file); errors name the offending array and index.
    pub fn validate(&self) -> Result<()> {
        let ctx = "body model";
        let bad = |m: String| Err(Error::invalid(ctx, m));
        if self.anchor_joint.len() != ANCHOR_COUNT || self.anchor_offset_ls.len() != ANCHOR_COUNT {
            return bad(format!("{ANCHOR_COUNT} anchors expected"));
        }
        if self.triangle_anchors.len() != TRIANGLE_COUNT {
            return bad(format!("{TRIANGLE_COUNT} triangles expected"));
        }
        let n = self.capsule_layout.len();
        if [
            self.capsule_joint.len(),
            self.capsule_a_ls.len(),
            self.capsule_b_ls.len(),
            self.capsule_radius.len(),
            self.capsule_ref_ls.len(),
        ]
        .iter()
        .any(|&l| l != n)
        {
            return bad("capsule arrays differ in length".into());
        }
        let m = self.target_layout.len();
        if self.target_joint.len() != m || self.target_offset_ls.len() != m {
            return bad("target arrays differ in length".into());
        }
        if self.tau.len() != TARGET_COUNT * ELEMENT_COUNT
            || self.tau.iter().any(|t| !(t.is_finite() && *t >= 0.0))
        {
            return bad("tau must have 28 × 65 finite non-negative entries".into());
        }
        let jc = self.joint_count as u32;
        let joints = self
            .anchor_joint
            .iter()
            .chain(&self.capsule_joint)
            .chain(&self.target_joint)
            .chain(std::iter::once(&self.head_joint));
        if let Some(j) = joints.copied().find(|&j| j >= jc) {
            return bad(format!("joint {j} out of range (joints: {jc})"));
        }
        if let Some(t) = self
            .triangle_anchors
            .iter()
            .position(|t| t.iter().any(|&a| a as usize >= ANCHOR_COUNT))
        {
            return bad(format!("triangle {t}: anchor out of range"));
        }
        let increasing = |v: &[u8], lo: usize, hi: usize| {
            v.windows(2).all(|w| w[0] < w[1]) && v.iter().all(|&x| (lo..hi).contains(&(x as usize)))
        };
        if !increasing(&self.capsule_layout, CAPSULE_BASE, layout::HEAD) {
            return bad("capsule layout ids must be increasing capsule ids".into());
        }
        if !increasing(&self.target_layout, 0, TARGET_COUNT) {
            return bad("target layout ids must be increasing target ids".into());
        }
        let finite = self
            .anchor_offset_ls
            .iter()
            .chain(&self.capsule_a_ls)
            .chain(&self.capsule_b_ls)
            .chain(&self.capsule_ref_ls)
            .chain(&self.target_offset_ls)
            .all(|v| v.is_finite())
            && self
                .capsule_radius
                .iter()
                .all(|r| r.is_finite() && *r >= 0.0)
            && self.head_center_ls.is_finite()
            && self.head_radius.is_finite()
            && self.head_radius >= 0.0;
        if !finite {
            return bad("offsets and radii must be finite, radii non-negative".into());
        }
        if !(self.skin_height.is_empty()
            || self.skin_height.len() == TRIANGLE_COUNT * SKIN_SAMPLES
                && self
                    .skin_height
                    .iter()
                    .all(|h| h.is_finite() && h.abs() <= MAX_SKIN_HEIGHT))
        {
            return bad(format!(
                "skin_height must be empty or {TRIANGLE_COUNT} × {SKIN_SAMPLES} finite heights within ±{MAX_SKIN_HEIGHT} m"
            ));
        }
        if !(self.leg_length.is_finite()
            && self.leg_length > 0.0
            && self.standing_sacrum_height.is_finite())
        {
            return bad("leg length must be finite and positive".into());
        }
        Ok(())
    }

    /// Computes the τ table for this model on `skeleton` (see
    /// [`tau_table`]) and stores it.
    pub fn compute_tau(&mut self, skeleton: &Skeleton) {
        self.tau = tau_table(self, skeleton);
    }
}

/// The τ table of `model` on `skeleton`, row-major `[target][element]` in
/// layout space, metres.
///
/// τ_ij is the length of the skeletal path between element `i`'s bone and
/// target `j`'s joint: the sum of the rest bone lengths along the tree path
/// (`depth(a) + depth(b) − 2·depth(lca)`, with `depth` the summed bone
/// lengths from the root). For a triangle (anchors possibly on several
/// bones) it is the mean of the three anchors' path lengths — the design's
/// "anchor-weighted path length". Absent elements/targets get 0.
///
/// Allocates (set-up code).
pub fn tau_table(model: &BodyModel, skeleton: &Skeleton) -> Vec<f32> {
    let n = skeleton.len();
    let lengths = skeleton.bone_lengths();
    let mut depth = vec![0.0f32; n];
    for i in 0..n {
        if let Some(p) = skeleton.parents[i] {
            depth[i] = depth[p] + lengths[i];
        }
    }
    let path = |a: usize, b: usize| -> f32 {
        // Parents-first order: a parent has a lower index than its children,
        // so climbing from the larger index meets the lowest common ancestor.
        let (mut x, mut y) = (a, b);
        while x != y {
            let hi = if x > y { &mut x } else { &mut y };
            match skeleton.parents[*hi] {
                Some(p) => *hi = p,
                None => return depth[a] + depth[b], // separate trees: no path
            }
        }
        depth[a] + depth[b] - 2.0 * depth[x]
    };
    let mut tau = vec![0.0f32; TARGET_COUNT * ELEMENT_COUNT];
    for (k, &j) in model.target_layout.iter().enumerate() {
        let tj = model.target_joint[k] as usize;
        let row = &mut tau[j as usize * ELEMENT_COUNT..(j as usize + 1) * ELEMENT_COUNT];
        for (t, ids) in model.triangle_anchors.iter().enumerate() {
            row[t] = ids
                .iter()
                .map(|&a| path(model.anchor_joint[a as usize] as usize, tj))
                .sum::<f32>()
                / 3.0;
        }
        for (c, &i) in model.capsule_layout.iter().enumerate() {
            row[i as usize] = path(model.capsule_joint[c] as usize, tj);
        }
        row[layout::HEAD] = path(model.head_joint as usize, tj);
    }
    tau
}

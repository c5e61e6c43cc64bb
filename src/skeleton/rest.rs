//! Rest-pose normalisation: making a local rotation taken from one skeleton
//! mean the same anatomical motion on another, whatever each rig's facing,
//! rest pose (T or A) and joint-axis conventions.
//!
//! # Design
//! The **canonical frame** faces +Z with +Y up; the character's left is +X.
//! The **canonical T-pose** has the spine, neck and head along +Y, arms,
//! hands and fingers along ±X (left +X), thumbs along `(±X + Z)/√2`, legs
//! along −Y, feet and toes along +Z.
//!
//! For each mapped bone `b` of a rig with world rest rotation `R_b`
//! (`world_from_joint`) and rest direction `d_b` (world, from the joint to
//! its mapped humanoid child, or continuing its humanoid parent's direction
//! when it has none):
//! - `F` = rotation about +Y taking the rig's [`facing`] to +Z;
//! - `S_b` = the shortest-arc rotation taking `F·d_b` to the canonical
//!   direction `c_b` (identity for eyes and jaw, and for zero-length bones);
//! - `T_b = S_b · F · R_b`: the bone's frame as it would be in the canonical
//!   T-pose.
//!
//! A pose with world rotations `W_b` has **normalised world rotations**
//! `N_b = F · W_b · T_b⁻¹` (identity in the canonical T-pose; an A-pose rest
//! gives the A→T difference on the arms) and **normalised local rotations**
//! `n_b = N_p⁻¹ · N_b` over the VRM humanoid tree, where bones the source
//! lacks take `N_b = N_p` (so `n_b` = identity). Applying onto a target rig:
//! `N_b = N_p · n_b` over the full humanoid tree, `W'_b = F'⁻¹ · N_b · T'_b`
//! for mapped bones, `W'_j = W'_parent · rest_j` for unmapped joints (twist
//! bones, accessories keep their rest rotation relative to their parent),
//! and local rotations `W'_parent⁻¹ · W'_j` over the *skeleton* hierarchy.
//!
//! Consequence (tested): a bone's world direction is `F⁻¹ · N_b · c_b` on
//! every rig, so transferred poses give the same bone directions in each
//! rig's own body frame.
//!
//! **Hips position**: canonical `hips_position = F · (p_hips − ground)`,
//! where `ground` = (0, lowest rest joint height, 0); applied as
//! `p' = F'⁻¹ · (k · hips_position) + ground'` with
//! `k = rest hips height' / rest hips height` (heights above `ground`).
//!
//! Rotations assume uniform joint scales (non-uniform scale is ignored in
//! the rotation chain).

use glam::{Affine3A, Quat, Vec3};

use super::humanoid::{Digit, HumanBone, Side, HUMAN_BONE_COUNT};
use super::mapping::HumanoidMap;
use super::rig::{Pose, Skeleton};
use crate::error::{Error, Result};

/// A pose expressed on the canonical humanoid (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct CanonicalPose {
    /// Per [`HumanBone`] (index order of [`HumanBone::ALL`]), the normalised
    /// local rotation `n_b`; identity = canonical T-pose. Identity for bones
    /// not present.
    pub local: Vec<Quat>,
    /// Whether the source rig had the bone.
    pub present: Vec<bool>,
    /// Hips position in the canonical frame, metres, above the source's
    /// ground (lowest rest joint).
    pub hips_position: Vec3,
    /// The source's rest hips height above its ground, metres (> 0): the
    /// scale reference for [`RestFrames::apply_canonical`].
    pub rest_hips_height: f32,
}

impl CanonicalPose {
    /// The canonical T-pose with every bone present, hips at `hips_height`
    /// metres above the ground.
    pub fn t_pose(hips_height: f32) -> Self {
        Self {
            local: vec![Quat::IDENTITY; HUMAN_BONE_COUNT],
            present: vec![true; HUMAN_BONE_COUNT],
            hips_position: Vec3::new(0.0, hips_height, 0.0),
            rest_hips_height: hips_height,
        }
    }
}

/// The kind of rest pose a rig has, from its upper arms' angle below the
/// horizontal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RestPoseKind {
    /// Arms within 15° of horizontal.
    TPose,
    /// Arms 15°–75° below horizontal.
    APose {
        /// Mean angle of the upper arms below horizontal, degrees.
        arm_angle_deg: f32,
    },
    /// Anything else (arms down, raised, or missing).
    Other,
}

/// Scratch buffers for [`RestFrames::to_canonical`] and
/// [`RestFrames::apply_canonical`]: allocate once per skeleton, reuse.
#[derive(Clone, Debug)]
pub struct RestScratch {
    world_rot: Vec<Quat>,
    world: Vec<Affine3A>,
    n_ws: Vec<Quat>,
}

impl RestScratch {
    /// Buffers for a skeleton of `joint_count` joints.
    pub fn new(joint_count: usize) -> Self {
        Self {
            world_rot: vec![Quat::IDENTITY; joint_count],
            world: vec![Affine3A::IDENTITY; joint_count],
            n_ws: vec![Quat::IDENTITY; HUMAN_BONE_COUNT],
        }
    }
}

/// Per-bone canonical rest frames of one rig (see the module docs).
#[derive(Clone, Debug)]
pub struct RestFrames {
    /// Per human bone: the mapped joint.
    joint_of: Vec<Option<usize>>,
    /// Per joint: the index of the human bone it plays, if any.
    bone_of_joint: Vec<Option<usize>>,
    /// Per human bone: `T_b⁻¹` (identity for absent bones).
    inv_t: Vec<Quat>,
    /// Per human bone: `T_b`.
    t: Vec<Quat>,
    /// Facing correction `F` (about +Y, rig facing → +Z).
    facing_fix: Quat,
    ground_y: f32,
    /// World height of the floor of the poses this rig is posed in (the
    /// rest ground unless [`RestFrames::set_floor_y`] says otherwise).
    floor_y: f32,
    rest_hips_height: f32,
    hips: usize,
}

/// The canonical T-pose direction of `b` (unit), `None` for eyes and jaw.
fn canonical_dir(b: HumanBone) -> Option<Vec3> {
    use HumanBone as H;
    let n = b.name();
    let sx = b.side().map_or(0.0, Side::sign);
    Some(match b {
        H::LeftEye | H::RightEye | H::Jaw => return None,
        _ if b.finger().is_some_and(|(_, d, _)| d == Digit::Thumb) => {
            Vec3::new(sx, 0.0, 1.0).normalize()
        }
        _ if n.ends_with("Foot") || n.ends_with("Toes") => Vec3::Z,
        _ if n.ends_with("Leg") => Vec3::NEG_Y,
        _ if sx != 0.0 => Vec3::new(sx, 0.0, 0.0),
        _ => Vec3::Y,
    })
}

/// Humanoid children whose joint gives `b`'s rest direction, in preference order.
fn direction_children(b: HumanBone) -> Vec<HumanBone> {
    use HumanBone as H;
    if let Some((side, d, s)) = b.finger() {
        return if s < 2 {
            vec![HumanBone::finger_bone(side, d, s + 1)]
        } else {
            vec![]
        };
    }
    match b {
        H::Hips => vec![H::Spine],
        H::Spine => vec![H::Chest, H::UpperChest, H::Neck],
        H::Chest => vec![H::UpperChest, H::Neck],
        H::UpperChest => vec![H::Neck],
        H::Neck => vec![H::Head],
        H::LeftShoulder => vec![H::LeftUpperArm],
        H::RightShoulder => vec![H::RightUpperArm],
        H::LeftUpperArm => vec![H::LeftLowerArm],
        H::RightUpperArm => vec![H::RightLowerArm],
        H::LeftLowerArm => vec![H::LeftHand],
        H::RightLowerArm => vec![H::RightHand],
        H::LeftUpperLeg => vec![H::LeftLowerLeg],
        H::RightUpperLeg => vec![H::RightLowerLeg],
        H::LeftLowerLeg => vec![H::LeftFoot],
        H::RightLowerLeg => vec![H::RightFoot],
        H::LeftFoot => vec![H::LeftToes],
        H::RightFoot => vec![H::RightToes],
        H::LeftHand | H::RightHand => {
            let side = b.side().unwrap_or(Side::Left);
            [Digit::Middle, Digit::Index, Digit::Ring, Digit::Little]
                .iter()
                .map(|&d| HumanBone::finger_bone(side, d, 0))
                .collect()
        }
        _ => vec![],
    }
}

/// Horizontal unit facing of the mapped rig (world): `left × up` where
/// `left` is the horizontal vector from the right to the left upper arm plus
/// the right to the left upper leg (so a rig facing +Z has its left at +X).
/// Falls back to +Z when that span is degenerate.
pub fn facing(skeleton: &Skeleton, map: &HumanoidMap) -> Vec3 {
    let p = skeleton.rest_positions();
    let mut left = Vec3::ZERO;
    for (l, r) in [
        (HumanBone::LeftUpperArm, HumanBone::RightUpperArm),
        (HumanBone::LeftUpperLeg, HumanBone::RightUpperLeg),
    ] {
        if let (Some(a), Some(b)) = (map.joint(l), map.joint(r)) {
            left += p[a] - p[b];
        }
    }
    let f = left.cross(Vec3::Y);
    Vec3::new(f.x, 0.0, f.z).try_normalize().unwrap_or(Vec3::Z)
}

/// Lowest rest joint height (the ground estimate), metres.
fn ground_y(p: &[Vec3]) -> f32 {
    p.iter().map(|v| v.y).fold(f32::INFINITY, f32::min)
}

/// Estimated standing height, metres: the larger of (a) the highest rest
/// joint in the head's subtree above the ground and (b) the head joint's
/// height above the ground divided by 0.9 (the head joint sits near 0.9 of
/// adult stature). The ground is the lowest rest joint (ankle or toe), so
/// this slightly underestimates stature. 0 when the head is unmapped.
pub fn standing_height(skeleton: &Skeleton, map: &HumanoidMap) -> f32 {
    let p = skeleton.rest_positions();
    let g = ground_y(&p);
    let Some(head) = map.joint(HumanBone::Head) else {
        return 0.0;
    };
    let top = (0..skeleton.len())
        .filter(|&k| skeleton.is_ancestor(head, k))
        .map(|k| p[k].y)
        .fold(p[head].y, f32::max);
    (top - g).max((p[head].y - g) / 0.9)
}

/// The floor a take's frames stand on, world height, metres. Many BVH
/// files keep the root at the origin in the rest pose (feet at −0.9 m)
/// while their frames stand on y = 0: when the rest ground `g` (lowest
/// rest joint, as [`RestFrames`] has it) lies more than 5 % of the rig's
/// rest height below y = 0 and the 5th percentile `p₅` of the frames'
/// lowest humanoid joint lies more than that above `g`, the floor is `p₅`
/// (the same lowest-joint convention, so a standing frame has the rest
/// hips height above it); otherwise it is `g`, so a clip on its own
/// grounded rig (a jump, a roll) is unchanged. Only the humanoid joints of
/// `map` count (control and IK nodes of game rigs swing below the floor).
/// `None` for no frames or no finite joint.
pub fn frames_floor_y(skeleton: &Skeleton, map: &HumanoidMap, frames: &[Pose]) -> Option<f32> {
    let mapped: Vec<usize> = map.joint_of.iter().flatten().copied().collect();
    let mut world = vec![Affine3A::IDENTITY; skeleton.len()];
    let mut lows: Vec<f32> = frames
        .iter()
        .filter_map(|f| {
            if f.local_rotations.len() != skeleton.len() {
                return None;
            }
            skeleton.world_transforms(f, &mut world);
            let low = mapped
                .iter()
                .filter_map(|&j| world.get(j).map(|m| m.translation.y))
                .filter(|y| y.is_finite())
                .fold(f32::INFINITY, f32::min);
            low.is_finite().then_some(low)
        })
        .collect();
    if lows.is_empty() {
        return None;
    }
    lows.sort_by(f32::total_cmp);
    let rest = skeleton.rest_positions();
    // The rest ground as `RestFrames` has it (every joint).
    let ground = ground_y(&rest);
    let top = mapped
        .iter()
        .filter_map(|&j| rest.get(j).map(|p| p.y))
        .fold(f32::NEG_INFINITY, f32::max);
    let span = (top - ground).max(1e-6);
    let p5 = lows[(lows.len() - 1) * 5 / 100];
    // Only a rest pose hung below the origin (its ground more than 5 % of
    // its height below y = 0) whose frames stand well above that ground
    // takes the frames' floor; any other rig stands on its rest ground.
    Some(if ground < -0.05 * span && p5 > ground + 0.05 * span {
        p5
    } else {
        ground
    })
}

/// The rig's rest pose kind from the mean angle of its upper arms (upper →
/// lower arm joint) below the horizontal.
pub fn rest_pose_kind(skeleton: &Skeleton, map: &HumanoidMap) -> RestPoseKind {
    let p = skeleton.rest_positions();
    let mut angles = Vec::new();
    for (u, l) in [
        (HumanBone::LeftUpperArm, HumanBone::LeftLowerArm),
        (HumanBone::RightUpperArm, HumanBone::RightLowerArm),
    ] {
        if let (Some(a), Some(b)) = (map.joint(u), map.joint(l)) {
            let d = p[b] - p[a];
            let horiz = Vec3::new(d.x, 0.0, d.z).length();
            angles.push((-d.y).atan2(horiz).to_degrees());
        }
    }
    if angles.is_empty() {
        return RestPoseKind::Other;
    }
    let a = angles.iter().sum::<f32>() / angles.len() as f32;
    if a.abs() < 15.0 {
        RestPoseKind::TPose
    } else if (15.0..=75.0).contains(&a) {
        RestPoseKind::APose { arm_angle_deg: a }
    } else {
        RestPoseKind::Other
    }
}

impl RestFrames {
    /// Computes the canonical rest frames of `skeleton` under `map`.
    ///
    /// Errors (kind `Invalid`) when the map does not fit the skeleton (a
    /// joint index out of range, a wrong-length table) or hips are unmapped.
    pub fn new(skeleton: &Skeleton, map: &HumanoidMap) -> Result<Self> {
        let n = skeleton.len();
        if map.joint_of.len() != HUMAN_BONE_COUNT {
            return Err(Error::invalid(
                "rest frames",
                format!(
                    "map has {} bones, expected {HUMAN_BONE_COUNT}",
                    map.joint_of.len()
                ),
            ));
        }
        for b in HumanBone::ALL {
            if let Some(j) = map.joint(b) {
                if j >= n {
                    return Err(Error::invalid(
                        format!("rest frames, bone '{b}'"),
                        format!("joint {j} out of range ({n} joints)"),
                    ));
                }
            }
        }
        let hips = map
            .joint(HumanBone::Hips)
            .ok_or_else(|| Error::invalid("rest frames", "hips are not mapped"))?;
        let world = skeleton.rest_world_vec();
        let pos: Vec<Vec3> = world.iter().map(|m| Vec3::from(m.translation)).collect();
        let mut rot = vec![Quat::IDENTITY; n];
        for i in 0..n {
            let q = skeleton.rest_local[i].rotation;
            rot[i] = match skeleton.parents[i] {
                Some(p) => (rot[p] * q).normalize(),
                None => q,
            };
        }
        let f_ws = facing(skeleton, map);
        let facing_fix = Quat::from_rotation_arc(f_ws, Vec3::Z);
        // Keep F a pure rotation about Y (from_rotation_arc of two horizontal vectors is).
        let ground = ground_y(&pos);
        let scale = (pos.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max) - ground).max(1e-6);
        let mut dirs: Vec<Option<Vec3>> = vec![None; HUMAN_BONE_COUNT];
        let mut t = vec![Quat::IDENTITY; HUMAN_BONE_COUNT];
        for b in HumanBone::ALL {
            let Some(j) = map.joint(b) else { continue };
            let own = direction_children(b)
                .into_iter()
                .filter_map(|c| map.joint(c))
                .map(|k| pos[k] - pos[j])
                .find(|d| d.length() > 1e-4 * scale);
            let d = own.or_else(|| b.parent_in(|x| map.has(x)).and_then(|p| dirs[p.index()]));
            dirs[b.index()] = d;
            let swing = match (canonical_dir(b), d) {
                (Some(c), Some(d)) => Quat::from_rotation_arc((facing_fix * d).normalize(), c),
                _ => Quat::IDENTITY,
            };
            t[b.index()] = (swing * facing_fix * rot[j]).normalize();
        }
        let inv_t = t.iter().map(|q| q.inverse()).collect();
        let mut bone_of_joint = vec![None; n];
        for (k, j) in map.joint_of.iter().enumerate() {
            if let Some(j) = *j {
                bone_of_joint[j] = Some(k);
            }
        }
        let rest_hips_height = (pos[hips].y - ground).max(1e-6);
        Ok(Self {
            joint_of: map.joint_of.clone(),
            bone_of_joint,
            inv_t,
            t,
            facing_fix,
            ground_y: ground,
            floor_y: ground,
            rest_hips_height,
            hips,
        })
    }

    /// The rest hips height above the ground (lowest rest joint), metres.
    pub fn rest_hips_height(&self) -> f32 {
        self.rest_hips_height
    }

    /// The rest ground: the lowest rest joint's height, metres (world).
    pub fn ground_y(&self) -> f32 {
        self.ground_y
    }

    /// The floor of the poses this rig is posed in, world height, metres:
    /// [`Self::to_canonical`] measures the hips above it and
    /// [`Self::apply_canonical`] stands on it. The rest ground by default.
    pub fn floor_y(&self) -> f32 {
        self.floor_y
    }

    /// Sets [`Self::floor_y`] (a take whose frames stand on another level
    /// than its rest pose, [`frames_floor_y`]). Non-finite values are ignored.
    pub fn set_floor_y(&mut self, floor_y: f32) {
        if floor_y.is_finite() {
            self.floor_y = floor_y;
        }
    }

    /// `T_b` of `bone`: its world frame as in the canonical T-pose (identity if unmapped).
    pub fn canonical_rest(&self, bone: HumanBone) -> Quat {
        self.t[bone.index()]
    }

    /// The size preconditions of [`Self::to_canonical`] and
    /// [`Self::apply_canonical`]: `pose` and `scratch` for a skeleton of
    /// `joint_count` joints (the one these frames were built for), and
    /// `canonical` with one entry per human bone.
    fn assert_sized(
        &self,
        joint_count: usize,
        pose: &Pose,
        scratch: &RestScratch,
        canonical: &CanonicalPose,
    ) {
        assert_eq!(
            pose.local_rotations.len(),
            joint_count,
            "pose has one rotation per joint"
        );
        assert_eq!(
            scratch.world_rot.len(),
            joint_count,
            "scratch sized for the skeleton"
        );
        assert_eq!(
            self.bone_of_joint.len(),
            joint_count,
            "rest frames built for this skeleton"
        );
        assert_eq!(
            canonical.local.len(),
            HUMAN_BONE_COUNT,
            "canonical pose has one entry per human bone"
        );
    }

    /// Expresses `pose` of `skeleton` (the skeleton these frames were built
    /// for) on the canonical humanoid, into `out`. Allocation-free.
    ///
    /// Identity: the rest pose of a rig already in the canonical T-pose gives
    /// identity locals; [`RestFrames::apply_canonical`] onto the same
    /// skeleton gives back `pose`'s world transforms of mapped joints.
    ///
    /// # Panics
    /// If `pose`, `scratch` or `out` are not sized for `skeleton` (one entry
    /// per joint, per human bone).
    pub fn to_canonical(
        &self,
        skeleton: &Skeleton,
        pose: &Pose,
        scratch: &mut RestScratch,
        out: &mut CanonicalPose,
    ) {
        let n = skeleton.len();
        self.assert_sized(n, pose, scratch, out);
        for i in 0..n {
            let q = pose.local_rotations[i];
            scratch.world_rot[i] = match skeleton.parents[i] {
                Some(p) => scratch.world_rot[p] * q,
                None => q,
            };
        }
        for b in HumanBone::ALL {
            let k = b.index();
            let parent_n = b
                .parent()
                .map_or(Quat::IDENTITY, |p| scratch.n_ws[p.index()]);
            match self.joint_of[k] {
                Some(j) => {
                    let nb = (self.facing_fix * scratch.world_rot[j] * self.inv_t[k]).normalize();
                    scratch.n_ws[k] = nb;
                    out.local[k] = (parent_n.inverse() * nb).normalize();
                    out.present[k] = true;
                }
                None => {
                    scratch.n_ws[k] = parent_n;
                    out.local[k] = Quat::IDENTITY;
                    out.present[k] = false;
                }
            }
        }
        skeleton.world_transforms(pose, &mut scratch.world);
        let p = Vec3::from(scratch.world[self.hips].translation);
        out.hips_position = self.facing_fix * (p - Vec3::new(0.0, self.floor_y, 0.0));
        out.rest_hips_height = self.rest_hips_height;
    }

    /// Writes onto `out` (a pose of `skeleton`, the target these frames were
    /// built for) the local rotations and root translation realising
    /// `canonical`. Unmapped joints keep their rest local rotation. The hips
    /// position is scaled by `rest hips height (target) / canonical.rest_hips_height`
    /// and reached by moving joint 0 (the root; the hips must descend from
    /// joint 0, as in every single-root rig). Allocation-free.
    ///
    /// # Panics
    /// If `out`, `scratch` or `canonical` are not sized for `skeleton`.
    pub fn apply_canonical(
        &self,
        skeleton: &Skeleton,
        canonical: &CanonicalPose,
        scratch: &mut RestScratch,
        out: &mut Pose,
    ) {
        let n = skeleton.len();
        self.assert_sized(n, out, scratch, canonical);
        for b in HumanBone::ALL {
            let k = b.index();
            let parent_n = b
                .parent()
                .map_or(Quat::IDENTITY, |p| scratch.n_ws[p.index()]);
            scratch.n_ws[k] = if canonical.present[k] {
                (parent_n * canonical.local[k]).normalize()
            } else {
                parent_n
            };
        }
        // Per joint in parents-first order: W' = F'⁻¹·N·T' for mapped joints,
        // W'_parent · rest for unmapped ones (twist bones follow their parent).
        let unfix = self.facing_fix.inverse();
        for i in 0..n {
            let parent_w = skeleton.parents[i].map_or(Quat::IDENTITY, |p| scratch.world_rot[p]);
            let bone = self.bone_of_joint[i];
            let w = match bone {
                Some(k) => (unfix * scratch.n_ws[k] * self.t[k]).normalize(),
                None => parent_w * skeleton.rest_local[i].rotation,
            };
            scratch.world_rot[i] = w;
            out.local_rotations[i] = (parent_w.inverse() * w).normalize();
        }
        // Hips: target position, reached by the root translation.
        let k = self.rest_hips_height / canonical.rest_hips_height.max(1e-6);
        let target = unfix * (canonical.hips_position * k) + Vec3::new(0.0, self.floor_y, 0.0);
        out.root_translation = Vec3::ZERO;
        skeleton.world_transforms(out, &mut scratch.world);
        let q = Vec3::from(scratch.world[self.hips].translation);
        out.root_translation = target - q;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::mapping::{map_humanoid, stick_figure};

    #[test]
    fn canonical_directions_follow_the_t_pose() {
        // Left is +X, thumbs 45° forward, legs down, feet forward.
        assert_eq!(canonical_dir(HumanBone::LeftLowerArm), Some(Vec3::X));
        assert_eq!(canonical_dir(HumanBone::RightHand), Some(Vec3::NEG_X));
        assert_eq!(
            canonical_dir(HumanBone::RightLittleDistal),
            Some(Vec3::NEG_X)
        );
        assert!(canonical_dir(HumanBone::LeftThumbProximal)
            .unwrap()
            .abs_diff_eq(Vec3::new(1.0, 0.0, 1.0).normalize(), 1e-6));
        assert_eq!(canonical_dir(HumanBone::LeftLowerLeg), Some(Vec3::NEG_Y));
        assert_eq!(canonical_dir(HumanBone::RightFoot), Some(Vec3::Z));
        assert_eq!(canonical_dir(HumanBone::Neck), Some(Vec3::Y));
        assert_eq!(canonical_dir(HumanBone::Jaw), None);
    }

    #[test]
    fn stick_figure_rest_is_the_canonical_t_pose() {
        // The stick figure's limbs lie exactly along the canonical directions
        // with identity rest rotations, so every T_b is the identity and its
        // rest pose normalises to identity locals.
        let s = stick_figure(0.0);
        let m = map_humanoid(&s, &[], None).unwrap();
        let rf = RestFrames::new(&s, &m).unwrap();
        for b in [
            HumanBone::Hips,
            HumanBone::LeftUpperArm,
            HumanBone::RightLowerLeg,
            HumanBone::LeftIndexDistal,
        ] {
            assert!(
                rf.canonical_rest(b).abs_diff_eq(Quat::IDENTITY, 1e-6),
                "{b}"
            );
        }
        let mut c = CanonicalPose::t_pose(1.0);
        let mut sc = RestScratch::new(s.len());
        rf.to_canonical(&s, &Pose::rest(&s), &mut sc, &mut c);
        let foot_dir = Vec3::new(0.0, -0.06, 0.15).normalize();
        for b in HumanBone::ALL {
            let q = c.local[b.index()];
            if b == HumanBone::LeftFoot || b == HumanBone::RightFoot {
                // Canonical feet point along +Z; this rig's foot bone also
                // points down, so its normalised rotation takes +Z to that
                // rest direction (N_b · c_b = rest direction).
                assert!(
                    (q * Vec3::Z).abs_diff_eq(foot_dir, 1e-5),
                    "{b}: {}",
                    q * Vec3::Z
                );
            } else {
                assert!(q.abs_diff_eq(Quat::IDENTITY, 1e-5), "{b}: {q}");
            }
        }
        // Hips 1.0 m above the origin; ground = toe joint at 1.0-0.05-0.45-0.42-0.06 = 0.02.
        assert!(
            c.hips_position.abs_diff_eq(Vec3::new(0.0, 0.98, 0.0), 1e-5),
            "{}",
            c.hips_position
        );
        assert!((rf.rest_hips_height() - 0.98).abs() < 1e-5);
    }

    #[test]
    fn a_pose_rest_normalises_to_the_a_to_t_rotation() {
        // Arms 30° down: the left upper arm's normalised rotation is the
        // rotation taking +X to 30° below it, i.e. -30° about +Z.
        let s = stick_figure(30.0);
        let m = map_humanoid(&s, &[], None).unwrap();
        match rest_pose_kind(&s, &m) {
            RestPoseKind::APose { arm_angle_deg } => {
                assert!((arm_angle_deg - 30.0).abs() < 1e-3, "{arm_angle_deg}")
            }
            k => panic!("{k:?}"),
        }
        let rf = RestFrames::new(&s, &m).unwrap();
        let mut c = CanonicalPose::t_pose(1.0);
        let mut sc = RestScratch::new(s.len());
        rf.to_canonical(&s, &Pose::rest(&s), &mut sc, &mut c);
        let q = c.local[HumanBone::LeftUpperArm.index()];
        let expect = Quat::from_rotation_z(-30f32.to_radians());
        assert!(
            q.abs_diff_eq(expect, 1e-5) || q.abs_diff_eq(-expect, 1e-5),
            "{q}"
        );
        // The lower arm continues the upper arm: identity relative to it.
        assert!(c.local[HumanBone::LeftLowerArm.index()].abs_diff_eq(Quat::IDENTITY, 1e-5));
    }

    #[test]
    fn facing_and_height_closed_form() {
        let s = stick_figure(0.0);
        let m = map_humanoid(&s, &[], None).unwrap();
        assert!(facing(&s, &m).abs_diff_eq(Vec3::Z, 1e-6));
        // Turning the rig +90° about +Y turns its facing to Ry(90°)·Z = +X.
        let mut turned = s.clone();
        turned.rest_local[0].rotation = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        assert!(facing(&turned, &m).abs_diff_eq(Vec3::X, 1e-6));
        // Head joint at 1.6 m, ground (toe joints) at 0.02 m, head is a leaf:
        // (1.6 - 0.02) / 0.9.
        assert!((standing_height(&s, &m) - 1.58 / 0.9).abs() < 1e-5);
    }
}

//! Mapping a ground-truth contact location from the performer onto an
//! avatar, for the contact location error.
//!
//! The contacts document gives where a contact lies relative to a bone in
//! the performer's bind pose, in the generator's bone frames
//! ([`crate::generate::RegionLocation`]). That is turned into a point on the
//! take's skeleton, then re-expressed in *evaluation bone frames*
//! ([`BoneFrames`]), which are defined the same way from any skeleton:
//! - origin: the bone's joint in the bind pose;
//! - axis: towards the bone's child joint (spine → chest → upper chest →
//!   neck → head; arm → forearm → hand → middle knuckle; finger segments in
//!   order; leg → shin → foot → toes); leaf bones continue their parent's
//!   direction (the head continues the neck);
//! - length: to the child joint; leaves get a share of their parent's
//!   (distal segments 0.8, the hand 0.4 of the forearm, the toes 0.5 of the
//!   foot) and the head 0.12 of the standing height;
//! - reference (angle 0): the back of the hand (minus the palm normal of
//!   [`super::regions::palm_normal`]) for hands and fingers, up for arms,
//!   shoulders, feet and toes, forward for the rest — each made
//!   perpendicular to the axis.
//!
//! On the avatar, the location (fraction along the bone, angle around it)
//! becomes a ray from the axis point outwards at that angle; the expected
//! contact point is the avatar's vertex of the ground-truth region nearest
//! to that ray (so the avatar's own thickness decides the radius). The
//! error is measured between that vertex, skinned, and where the contact
//! actually lands on the avatar's mesh (the closest point of the region to
//! the other side of the pair).

use glam::Vec3;

use crate::generate::BodyLayout;
use crate::skeleton::rest::{facing, standing_height};
use crate::skeleton::{HumanBone, HumanoidMap, Side, Skeleton, HUMAN_BONE_COUNT};

use super::regions::palm_normal;
use super::truth::TruthLocation;

/// One evaluation bone frame (see the module docs), model space, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoneFrame {
    /// The bone's joint, bind pose.
    pub origin: Vec3,
    /// Unit direction along the bone.
    pub axis: Vec3,
    /// Unit direction of angle 0, perpendicular to `axis`.
    pub reference: Vec3,
    /// Length, metres (> 0).
    pub length: f32,
}

impl BoneFrame {
    /// `axis × reference`: the direction of angle +π/2.
    pub fn binormal(&self) -> Vec3 {
        self.axis.cross(self.reference)
    }
    /// `(fraction along, angle)` of `p`.
    pub fn locate(&self, p: Vec3) -> (f32, f32) {
        let d = p - self.origin;
        (
            d.dot(self.axis) / self.length,
            d.dot(self.binormal()).atan2(d.dot(self.reference)),
        )
    }
    /// The ray of `(fraction, angle)`: origin on the axis and unit direction.
    pub fn ray(&self, fraction: f32, angle_rad: f32) -> (Vec3, Vec3) {
        (
            self.origin + self.axis * (fraction * self.length),
            self.reference * angle_rad.cos() + self.binormal() * angle_rad.sin(),
        )
    }
}

/// Evaluation bone frames of one skeleton, per [`HumanBone`] index.
#[derive(Clone, Debug)]
pub struct BoneFrames {
    frames: Vec<Option<BoneFrame>>,
}

fn children_of(b: HumanBone) -> &'static [HumanBone] {
    use HumanBone as H;
    match b {
        H::Hips => &[H::Spine],
        H::Spine => &[H::Chest, H::UpperChest, H::Neck],
        H::Chest => &[H::UpperChest, H::Neck],
        H::UpperChest => &[H::Neck],
        H::Neck => &[H::Head],
        H::LeftShoulder => &[H::LeftUpperArm],
        H::RightShoulder => &[H::RightUpperArm],
        H::LeftUpperArm => &[H::LeftLowerArm],
        H::RightUpperArm => &[H::RightLowerArm],
        H::LeftLowerArm => &[H::LeftHand],
        H::RightLowerArm => &[H::RightHand],
        H::LeftHand => &[
            H::LeftMiddleProximal,
            H::LeftIndexProximal,
            H::LeftRingProximal,
            H::LeftLittleProximal,
        ],
        H::RightHand => &[
            H::RightMiddleProximal,
            H::RightIndexProximal,
            H::RightRingProximal,
            H::RightLittleProximal,
        ],
        H::LeftUpperLeg => &[H::LeftLowerLeg],
        H::RightUpperLeg => &[H::RightLowerLeg],
        H::LeftLowerLeg => &[H::LeftFoot],
        H::RightLowerLeg => &[H::RightFoot],
        H::LeftFoot => &[H::LeftToes],
        H::RightFoot => &[H::RightToes],
        _ => &[],
    }
}

fn perpendicular(axis: Vec3, want: Vec3, fallback: Vec3) -> Vec3 {
    (want - axis * axis.dot(want))
        .try_normalize()
        .or_else(|| (fallback - axis * axis.dot(fallback)).try_normalize())
        .unwrap_or_else(|| axis.any_orthonormal_vector())
}

impl BoneFrames {
    /// The frames of `skeleton`'s mapped bones in its bind pose. Bones
    /// whose frame cannot be built (unmapped, zero length) are `None`.
    pub fn new(skeleton: &Skeleton, map: &HumanoidMap) -> Self {
        use HumanBone as H;
        let p = skeleton.rest_positions();
        let forward = facing(skeleton, map);
        let height = standing_height(skeleton, map).max(0.1);
        let joint = |b: H| map.joint(b).map(|j| p[j]);
        let palm = [
            palm_normal(skeleton, map, Side::Left),
            palm_normal(skeleton, map, Side::Right),
        ];
        let mut frames: Vec<Option<BoneFrame>> = vec![None; HUMAN_BONE_COUNT];
        // Bones in parent-first order (HumanBone::ALL is parent-first), so a
        // leaf can read its parent's frame.
        for b in H::ALL {
            let Some(origin) = joint(b) else { continue };
            let parent = b.parent_in(|x| map.has(x));
            let parent_frame = parent.and_then(|x| frames[x.index()]);
            let mut next = None;
            if let Some((side, digit, seg)) = b.finger() {
                if seg < 2 {
                    next = joint(H::finger_bone(side, digit, seg + 1));
                }
            } else {
                next = children_of(b).iter().find_map(|&c| joint(c));
            }
            let (axis, length) = match next.map(|n| n - origin) {
                Some(d) if d.length() > 1e-6 => (d / d.length(), d.length()),
                _ => {
                    let Some(pf) = parent_frame else { continue };
                    let share = if b == H::Head {
                        0.12 * height / pf.length
                    } else if b.is_finger() {
                        0.8
                    } else if matches!(b, H::LeftHand | H::RightHand) {
                        0.4
                    } else {
                        0.5
                    };
                    (pf.axis, pf.length * share)
                }
            };
            if !(length > 1e-6) {
                continue;
            }
            let left_b = if b.side() == Some(Side::Right) {
                b.mirror()
            } else {
                b
            };
            let reference = if b.is_finger() || matches!(left_b, H::LeftHand) {
                let side = b.side().unwrap_or(Side::Left);
                let n = palm[if side == Side::Left { 0 } else { 1 }].unwrap_or(Vec3::NEG_Y);
                perpendicular(axis, -n, Vec3::Y)
            } else if matches!(
                left_b,
                H::LeftShoulder | H::LeftUpperArm | H::LeftLowerArm | H::LeftFoot | H::LeftToes
            ) {
                perpendicular(axis, Vec3::Y, forward)
            } else {
                perpendicular(axis, forward, Vec3::Y)
            };
            frames[b.index()] = Some(BoneFrame {
                origin,
                axis,
                reference,
                length,
            });
        }
        Self { frames }
    }

    /// The frame of `bone`, if built.
    pub fn frame(&self, bone: HumanBone) -> Option<&BoneFrame> {
        self.frames.get(bone.index()).and_then(|f| f.as_ref())
    }
}

/// A contact location in evaluation-frame terms: the bone, the fraction
/// along it and the angle around it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoneRelative {
    /// The bone.
    pub bone: HumanBone,
    /// Fraction along the evaluation frame's length.
    pub fraction: f32,
    /// Angle around the axis from the evaluation reference, radians.
    pub angle_rad: f32,
}

/// Re-expresses a document location (generator frames of the generated
/// performer `layout`) in the evaluation frames of the take's skeleton
/// (`take_frames`): the point is rebuilt in the generator frame, moved by
/// the difference between the two skeletons' joint positions of that bone
/// (the take may be translated), and located in the evaluation frame.
/// `None` when either frame is missing.
pub fn relative_from_truth(
    loc: &TruthLocation,
    layout: &BodyLayout,
    take_frames: &BoneFrames,
) -> Option<BoneRelative> {
    let g = layout.frame(loc.bone);
    let radial_dir = g.reference * loc.angle_rad.cos() + g.binormal() * loc.angle_rad.sin();
    let p_gen =
        g.origin_ms + g.axis * (loc.fraction_along * g.length_m) + radial_dir * loc.radial_m;
    let f = take_frames.frame(loc.bone)?;
    let p = p_gen - g.origin_ms + f.origin;
    let (fraction, angle_rad) = f.locate(p);
    Some(BoneRelative {
        bone: loc.bone,
        fraction,
        angle_rad,
    })
}

/// The vertex (index into `bind`) among `candidates` nearest to the ray of
/// `rel` in `frames` (distance to the half-line: to its origin for points
/// behind it). `None` when the frame is missing or there is no candidate.
pub fn expected_vertex(
    rel: &BoneRelative,
    frames: &BoneFrames,
    bind: &[Vec3],
    candidates: &[u32],
) -> Option<u32> {
    let f = frames.frame(rel.bone)?;
    let (o, d) = f.ray(rel.fraction, rel.angle_rad);
    let dist = |v: Vec3| {
        let t = (v - o).dot(d).max(0.0);
        (v - (o + d * t)).length_squared()
    };
    candidates
        .iter()
        .copied()
        .filter(|&v| (v as usize) < bind.len())
        .min_by(|&a, &b| dist(bind[a as usize]).total_cmp(&dist(bind[b as usize])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Morphology};
    use crate::skeleton::map_humanoid;

    #[test]
    fn frame_locate_and_ray_are_inverse() {
        // A point built from (fraction, angle, radius) locates back to the
        // same fraction and angle.
        let f = BoneFrame {
            origin: Vec3::new(0.1, 1.0, 0.0),
            axis: Vec3::X,
            reference: Vec3::Y,
            length: 0.3,
        };
        let (o, d) = f.ray(0.4, 1.0);
        let (fr, a) = f.locate(o + d * 0.05);
        assert!(
            (fr - 0.4).abs() < 1e-5 && (a - 1.0).abs() < 1e-5,
            "{fr} {a}"
        );
        assert!((f.binormal() - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn truth_maps_back_onto_the_same_body() {
        // On the performer itself (generator frames and evaluation frames of
        // the same skeleton), the lips location of the shush take maps to a
        // lips vertex near the document's point: within 2 cm of where the
        // generator frame puts it.
        let body = generate(&Morphology::preset("performer").unwrap(), "performer").unwrap();
        let av = &body.avatar;
        let map = map_humanoid(&av.skeleton, &av.humanoid_hints, None).unwrap();
        let frames = BoneFrames::new(&av.skeleton, &map);
        let loc = TruthLocation {
            bone: HumanBone::Head,
            fraction_along: 0.0625,
            angle_rad: 0.0,
            radial_m: 0.093705,
        };
        let rel = relative_from_truth(&loc, &body.layout, &frames).unwrap();
        let mesh = &av.meshes[0];
        let lips: Vec<u32> = (0..mesh.positions.len() as u32)
            .filter(|&v| mesh.regions[v as usize] == crate::generate::Region::Lips.code())
            .collect();
        let v = expected_vertex(&rel, &frames, &mesh.positions, &lips).unwrap();
        let g = body.layout.frame(HumanBone::Head);
        let p_doc =
            g.origin_ms + g.axis * (loc.fraction_along * g.length_m) + g.reference * loc.radial_m;
        let err = (mesh.positions[v as usize] - p_doc).length();
        assert!(err < 0.02, "{err}");
        assert!(expected_vertex(&rel, &frames, &mesh.positions, &[]).is_none());
    }
}

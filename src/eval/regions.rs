//! Regions for the evaluation: the [`Region`] of every mesh vertex of an
//! avatar that carries no `_REGION` labels (transferred from its skinning),
//! and the regions of the coarse surface's targets and elements (for contact
//! detection on a calibrated body).
//!
//! # Region transfer ([`transfer_regions`])
//! Each vertex takes the humanoid bone of its *dominant* skinning joint (the
//! largest weight; a joint that is no humanoid bone — twist, hair, skirt,
//! accessory — passes to its nearest mapped ancestor; a joint with none is
//! the hips). The bone decides the region family and the vertex's position
//! relative to the bone in the bind pose, in the body frame (up = +Y,
//! forward = [`facing`], left = up × forward), picks the region:
//! - fingers: the segment's region directly (metacarpal/proximal/…);
//! - hand: palm when on the palm side of the hand (the palm normal is
//!   `side · (axis × thumb)` with `axis` wrist → middle knuckle and `thumb`
//!   wrist → thumb base; −up when the hand has no thumb), else back of hand;
//! - lower arm: elbow over the first 15 % of the bone, forearm beyond;
//!   upper arm, shoulder, neck: their region;
//! - lower leg: knee over the first 12 %, shin beyond; upper leg: thigh;
//! - foot and toes: sole below 30 % of the ankle's height above the lowest
//!   vertex, else foot (toes);
//! - trunk (spine, chest, upper chest): front or back by the sign of the
//!   offset along forward from the hips–neck line; belly / lower back below
//!   55 % of the hips → neck height, chest / back above; shoulder (left or
//!   right) when above 80 % and farther out than 75 % of the upper arm's
//!   lateral offset;
//! - hips: buttocks when more than 2 % of the standing height behind the
//!   hips joint, else hip (left or right by the lateral sign);
//! - head (and jaw, eyes): by `fy` = height above the head joint over the
//!   head vertices' extent above it, and the forward / lateral offsets in
//!   units of the head's horizontal radius `r`: top of head when `fy ≥ 0.8`;
//!   back of head when more than `0.25 r` behind; ear when more than `0.55 r`
//!   to the side and less than `0.35 r` in front; otherwise, in front:
//!   forehead above `fy = 0.5`, cheek beyond `0.3 r` laterally, chin below
//!   the head joint, lips up to `fy = 0.22`, nose above.
//!
//! The thresholds match the generated bodies' regions roughly (the
//! generator's own labels are used whenever a mesh has them); on other
//! bodies they give regions in the right places, not the same borders.

use glam::Vec3;

use crate::egocentric::layout::{self, ELEMENT_COUNT, FINGER_CAPSULE_BASE, HEAD, TARGET_COUNT};
use crate::generate::Region;
use crate::skeleton::rest::facing;
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side, Skeleton};

/// The region of coarse-surface target `j` (layout order, see
/// [`crate::egocentric::layout`]): palm points → palm, dorsum → back of
/// hand, sole points → sole, elbow, knee, fingertip pads → the distal
/// segment. `None` when `j ≥ 28`.
pub fn target_region(j: usize) -> Option<Region> {
    let side = |left: bool| if left { Side::Left } else { Side::Right };
    Some(match j {
        0..=2 => Region::PalmL,
        3..=5 => Region::PalmR,
        6 => Region::BackOfHandL,
        7 => Region::BackOfHandR,
        8..=10 => Region::SoleL,
        11..=13 => Region::SoleR,
        14 => Region::ElbowL,
        15 => Region::ElbowR,
        16 => Region::KneeL,
        17 => Region::KneeR,
        18..=27 => {
            let k = j - 18;
            Region::finger_segment(side(k < 5), Digit::ALL[k % 5], 2)
        }
        _ => return None,
    })
}

/// The regions coarse element `i` stands for (layout order): the trunk
/// bands cover the regions between their levels (front: shoulder → chest
/// → waist → navel → hip; back: shoulder blade → mid → lower → buttock),
/// the face triangles the face regions they span, palms their palm, soles
/// the sole and the foot, limb capsules their limb and joint, finger
/// capsules their segment, the head sphere the head's top, back, sides and
/// forehead. Empty when `i ≥ 65`.
pub fn element_regions(i: usize) -> &'static [Region] {
    use Region as R;
    const FRONT: [&[Region]; 4] = [
        &[R::Chest, R::ShoulderL, R::ShoulderR],
        &[R::Chest, R::Belly],
        &[R::Belly],
        &[R::Belly, R::HipL, R::HipR],
    ];
    const BACK: [&[Region]; 3] = [
        &[R::Back, R::ShoulderL, R::ShoulderR],
        &[R::Back, R::LowerBack],
        &[R::LowerBack, R::Buttocks],
    ];
    const CAPS: [&[Region]; 8] = [
        &[R::UpperArmL],
        &[R::ForearmL, R::ElbowL],
        &[R::UpperArmR],
        &[R::ForearmR, R::ElbowR],
        &[R::ThighL, R::KneeL],
        &[R::ShinL, R::KneeL],
        &[R::ThighR, R::KneeR],
        &[R::ShinR, R::KneeR],
    ];
    const HEAD_SPHERE: &[Region] = &[
        R::TopOfHead,
        R::BackOfHead,
        R::Forehead,
        R::EarL,
        R::EarR,
        R::CheekL,
        R::CheekR,
    ];
    const FINGERS: [[Region; 1]; 30] = {
        let mut out = [[R::ThumbMetacarpalL]; 30];
        let mut k = 0;
        while k < 30 {
            out[k] = [R::ALL[R::ThumbMetacarpalL as usize + k]];
            k += 1;
        }
        out
    };
    match i {
        0..=7 => FRONT[i / 2],
        8..=13 => BACK[(i - 8) / 2],
        14 => &[R::Forehead, R::Nose],
        15 => &[R::CheekL, R::EarL],
        16 => &[R::CheekR, R::EarR],
        17 => &[R::Lips, R::Chin, R::Nose],
        18 | 19 => &[R::PalmL],
        20 | 21 => &[R::PalmR],
        22 | 23 => &[R::SoleL, R::FootL],
        24 | 25 => &[R::SoleR, R::FootR],
        26..=33 => CAPS[i - 26],
        _ if (FINGER_CAPSULE_BASE..HEAD).contains(&i) => &FINGERS[i - FINGER_CAPSULE_BASE],
        HEAD => HEAD_SPHERE,
        _ => &[],
    }
}

const _: () = assert!(ELEMENT_COUNT == HEAD + 1 && TARGET_COUNT == 28);
const _: () = assert!(layout::FINGER_CAPSULE_BASE == 34);

/// The humanoid bone a joint's vertices belong to: the joint's own bone,
/// else its nearest mapped ancestor's, else the hips.
pub fn bone_of_joint(skeleton: &Skeleton, map: &HumanoidMap, joint: usize) -> HumanBone {
    let mut j = Some(joint);
    while let Some(k) = j {
        if let Some(b) = map.bone_of_joint(k) {
            return b;
        }
        j = skeleton.parents.get(k).copied().flatten();
    }
    HumanBone::Hips
}

/// The unit palm normal of `side`'s hand in the bind pose (see the module
/// docs), `None` when the hand is not mapped.
pub fn palm_normal(skeleton: &Skeleton, map: &HumanoidMap, side: Side) -> Option<Vec3> {
    let p = skeleton.rest_positions();
    let hand_b = if side == Side::Left {
        HumanBone::LeftHand
    } else {
        HumanBone::RightHand
    };
    let hand = p[map.joint(hand_b)?];
    let finger = |d: Digit, s: usize| map.joint(HumanBone::finger_bone(side, d, s)).map(|j| p[j]);
    let knuckle = [Digit::Middle, Digit::Index, Digit::Ring, Digit::Little]
        .into_iter()
        .find_map(|d| finger(d, 0));
    let axis = match knuckle {
        Some(k) => k - hand,
        None => {
            let lower = if side == Side::Left {
                HumanBone::LeftLowerArm
            } else {
                HumanBone::RightLowerArm
            };
            hand - p[map.joint(lower)?]
        }
    }
    .try_normalize()?;
    let thumb = finger(Digit::Thumb, 0).or_else(|| finger(Digit::Thumb, 1));
    let n = thumb
        .and_then(|t| (axis.cross(t - hand) * side.sign()).try_normalize())
        .unwrap_or_else(|| {
            let down = Vec3::NEG_Y - axis * axis.dot(Vec3::NEG_Y);
            down.try_normalize().unwrap_or(Vec3::NEG_Y)
        });
    Some(n)
}

/// Transfers [`Region`] codes onto vertices from their skinning (see the
/// module docs). `bind_positions` are model-space bind-pose positions,
/// `dominant_joint[v]` the skeleton joint with the largest weight of vertex
/// `v` (`None`: static vertex, treated as the hips). Allocates the result
/// only.
pub fn transfer_regions(
    skeleton: &Skeleton,
    map: &HumanoidMap,
    bind_positions: &[Vec3],
    dominant_joint: &[Option<usize>],
) -> Vec<u16> {
    use HumanBone as H;
    use Region as R;
    let p = skeleton.rest_positions();
    let forward = facing(skeleton, map);
    let left = Vec3::Y.cross(forward);
    let joint = |b: H| map.joint(b).map(|j| p[j]);
    let bones: Vec<H> = dominant_joint
        .iter()
        .map(|j| j.map_or(H::Hips, |j| bone_of_joint(skeleton, map, j)))
        .collect();
    let ground = bind_positions
        .iter()
        .map(|v| v.y)
        .filter(|y| y.is_finite())
        .fold(f32::INFINITY, f32::min);
    let ground = if ground.is_finite() { ground } else { 0.0 };
    let hips = joint(H::Hips).unwrap_or(Vec3::ZERO);
    let neck = joint(H::Neck)
        .or_else(|| joint(H::Head))
        .unwrap_or(hips + Vec3::Y);
    let height = (neck.y - ground).max(1e-3) / 0.82;
    // Head extents from the head family's vertices.
    let is_head = |b: H| matches!(b, H::Head | H::Jaw | H::LeftEye | H::RightEye);
    let head = joint(H::Head).unwrap_or(neck);
    let (mut head_top, mut head_r) = (head.y, 0.0f32);
    for (v, b) in bind_positions.iter().zip(&bones) {
        if is_head(*b) && v.is_finite() {
            head_top = head_top.max(v.y);
            let d = *v - head;
            head_r = head_r.max(Vec3::new(d.x, 0.0, d.z).length());
        }
    }
    let head_h = (head_top - head.y).max(1e-3);
    let head_r = head_r.max(1e-3);
    let palm_n = [
        palm_normal(skeleton, map, Side::Left),
        palm_normal(skeleton, map, Side::Right),
    ];
    let shoulder_out = |side: Side| {
        let b = if side == Side::Left {
            H::LeftUpperArm
        } else {
            H::RightUpperArm
        };
        joint(b).map_or(0.15 * height, |j| (j - hips).dot(left).abs())
    };
    let shoulder_out = [shoulder_out(Side::Left), shoulder_out(Side::Right)];
    let along = |b: H, child: H, v: Vec3| -> f32 {
        match (joint(b), joint(child)) {
            (Some(a), Some(c)) if (c - a).length_squared() > 1e-12 => {
                (v - a).dot(c - a) / (c - a).length_squared()
            }
            _ => 0.5,
        }
    };
    let sided = |l: Region, s: Side| Region::sided(l, s);
    let side_of_lat = |lat: f32| if lat >= 0.0 { Side::Left } else { Side::Right };
    let mut out = Vec::with_capacity(bind_positions.len());
    for (v, &b) in bind_positions.iter().zip(&bones) {
        let v = *v;
        let region = if let Some((side, digit, seg)) = b.finger() {
            Region::finger_segment(side, digit, seg)
        } else if is_head(b) {
            let d = v - head;
            let (fy, f, l) = (
                (v.y - head.y) / head_h,
                d.dot(forward) / head_r,
                d.dot(left) / head_r,
            );
            if fy >= 0.8 {
                R::TopOfHead
            } else if f < -0.25 {
                R::BackOfHead
            } else if l.abs() > 0.55 && f < 0.35 {
                sided(R::EarL, side_of_lat(l))
            } else if fy > 0.5 {
                R::Forehead
            } else if l.abs() > 0.3 {
                sided(R::CheekL, side_of_lat(l))
            } else if fy < 0.0 {
                R::Chin
            } else if fy < 0.22 {
                R::Lips
            } else {
                R::Nose
            }
        } else {
            let side = b.side().unwrap_or(Side::Left);
            let l_of = |left_bone: H| {
                if side == Side::Left {
                    left_bone
                } else {
                    left_bone.mirror()
                }
            };
            let left_b = if b.side() == Some(Side::Right) {
                b.mirror()
            } else {
                b
            };
            match left_b {
                H::Neck => R::Neck,
                H::LeftShoulder => sided(R::ShoulderL, side),
                H::LeftUpperArm => sided(R::UpperArmL, side),
                H::LeftLowerArm => {
                    if along(b, l_of(H::LeftHand), v) < 0.15 {
                        sided(R::ElbowL, side)
                    } else {
                        sided(R::ForearmL, side)
                    }
                }
                H::LeftHand => {
                    let n = palm_n[if side == Side::Left { 0 } else { 1 }];
                    let h = joint(b).unwrap_or(v);
                    if n.is_some_and(|n| (v - h).dot(n) > 0.0) {
                        sided(R::PalmL, side)
                    } else {
                        sided(R::BackOfHandL, side)
                    }
                }
                H::LeftUpperLeg => sided(R::ThighL, side),
                H::LeftLowerLeg => {
                    if along(b, l_of(H::LeftFoot), v) < 0.12 {
                        sided(R::KneeL, side)
                    } else {
                        sided(R::ShinL, side)
                    }
                }
                H::LeftFoot | H::LeftToes => {
                    let ankle = joint(l_of(H::LeftFoot)).unwrap_or(v);
                    let low = ground + 0.3 * (ankle.y - ground).max(1e-3);
                    if v.y < low {
                        sided(R::SoleL, side)
                    } else if left_b == H::LeftToes {
                        sided(R::ToesL, side)
                    } else {
                        sided(R::FootL, side)
                    }
                }
                H::Hips => {
                    let d = v - hips;
                    if d.dot(forward) < -0.02 * height {
                        R::Buttocks
                    } else {
                        sided(R::HipL, side_of_lat(d.dot(left)))
                    }
                }
                _ => {
                    // Trunk: spine, chest, upper chest.
                    let span = (neck.y - hips.y).max(1e-3);
                    let fy = (v.y - hips.y) / span;
                    let lat = (v - hips).dot(left);
                    let s = side_of_lat(lat);
                    let out = shoulder_out[if s == Side::Left { 0 } else { 1 }];
                    let axis_pt = hips + (neck - hips) * fy.clamp(0.0, 1.0);
                    let front = (v - axis_pt).dot(forward) >= 0.0;
                    if fy > 0.8 && lat.abs() > 0.75 * out {
                        sided(R::ShoulderL, s)
                    } else if front {
                        if fy < 0.55 {
                            R::Belly
                        } else {
                            R::Chest
                        }
                    } else if fy < 0.55 {
                        R::LowerBack
                    } else {
                        R::Back
                    }
                }
            }
        };
        out.push(region.code());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Morphology};
    use crate::skeleton::map_humanoid;

    #[test]
    fn element_and_target_tables_are_consistent() {
        // Every element stands for at least one region; every fingertip
        // target's region is the distal segment of its own finger capsule
        // (capsule 34 + 15·side + 3·digit + 2).
        for i in 0..ELEMENT_COUNT {
            assert!(!element_regions(i).is_empty(), "element {i}");
        }
        for side in Side::BOTH {
            for d in Digit::ALL {
                let j = layout::fingertip(side, d);
                let i = layout::finger_capsule(side, d, 2);
                assert_eq!(element_regions(i), &[target_region(j).unwrap()]);
            }
        }
        assert_eq!(target_region(4), Some(Region::PalmR));
        assert_eq!(target_region(28), None);
        assert!(element_regions(65).is_empty());
    }

    #[test]
    fn transfer_agrees_with_the_generator_labels_mostly() {
        // The generated ogre carries its own labels: transferring from its
        // skinning alone must give the same region on most vertices, and the
        // same region *family* (same humanoid bone) on nearly all of them.
        let body = generate(&Morphology::preset("ogre").unwrap(), "ogre").unwrap();
        let av = &body.avatar;
        let mesh = &av.meshes[0];
        let map = map_humanoid(&av.skeleton, &av.humanoid_hints, None).unwrap();
        let crate::avatar::MeshBinding::Skinned { joints, weights } = &mesh.binding else {
            panic!("generated mesh is skinned");
        };
        let dominant: Vec<Option<usize>> = joints
            .iter()
            .zip(weights)
            .map(|(j, w)| {
                let k = (0..4).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap();
                Some(j[k] as usize)
            })
            .collect();
        let got = transfer_regions(&av.skeleton, &map, &mesh.positions, &dominant);
        let n = got.len() as f32;
        let same = got
            .iter()
            .zip(&mesh.regions)
            .filter(|(a, b)| a == b)
            .count() as f32;
        let fam = got
            .iter()
            .zip(&mesh.regions)
            .filter(|(a, b)| {
                let (a, b) = (
                    Region::from_code(**a).unwrap(),
                    Region::from_code(**b).unwrap(),
                );
                a.bone() == b.bone() || a.side() == b.side() && a.finger().is_none()
            })
            .count() as f32;
        assert!(same / n > 0.6, "same region on {:.2}", same / n);
        assert!(fam / n > 0.8, "same family on {:.2}", fam / n);
        // Both palms and the lips exist after transfer.
        for r in [Region::PalmL, Region::PalmR, Region::Lips, Region::SoleL] {
            assert!(got.contains(&r.code()), "{r}");
        }
    }
}

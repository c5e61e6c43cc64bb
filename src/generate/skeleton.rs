//! The generated humanoid skeleton: every VRM 1.0 humanoid bone (all 55,
//! including the 30 finger bones, toes, eyes and jaw), placed from a
//! [`Morphology`].
//!
//! Rest pose (the bind pose): T-pose facing +Z, +Y up, the character's left
//! on +X (VRM 1.0), feet on `y = 0`; arms straight along ±X, hands palm-down
//! (palms face −Y), fingers straight along ±X, thumbs pointing forward, out
//! and slightly down from a CMC joint near the wrist. Every `rest_local`
//! rotation is the identity: offsets are pure translations, so a joint's
//! world rest transform is a translation to its position.
//!
//! Joint `i` is [`HumanBone::ALL`]`[i]` and is named [`HumanBone::name`];
//! that order is parents-first. Eyes and jaw are present as joints but no
//! vertex is skinned to them (the face follows `head`).

use glam::Vec3;

use crate::generate::morphology::Morphology;
use crate::skeleton::{Digit, HumanBone, Side, Skeleton, Transform, HUMAN_BONE_COUNT};

/// Fractions of a finger's length (knuckle to tip) taken by its proximal,
/// intermediate and distal segments.
pub const FINGER_SEGMENT_FRACTIONS: [f32; 3] = [0.46, 0.29, 0.25];
/// Fractions of the thumb's length (CMC joint to tip) taken by its
/// metacarpal, proximal and distal segments.
pub const THUMB_SEGMENT_FRACTIONS: [f32; 3] = [0.38, 0.34, 0.28];

/// Knuckle position of each finger (index … little) across the palm, as a
/// fraction of the palm width along +Z (thumb side is +Z on both hands).
const KNUCKLE_Z_FRAC: [f32; 4] = [0.36, 0.12, -0.12, -0.36];
/// Knuckle distance from the wrist as a fraction of the palm length.
const KNUCKLE_X_FRAC: [f32; 4] = [0.97, 1.0, 0.97, 0.90];

/// A bone's rest frame for region-relative coordinates.
///
/// `axis` points from the joint along the bone (to its child joint, or for
/// leaf bones to the tip of their segment); `reference` is the unit direction
/// perpendicular to `axis` where the angle around the bone is 0: +Z (front)
/// for bones along ±Y (trunk, neck, head, legs), otherwise +Y made
/// perpendicular (the back of the hand, the top of the foot).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoneFrame {
    /// Joint position in the bind pose, model space, metres.
    pub origin_ms: Vec3,
    /// Unit direction along the bone, model space.
    pub axis: Vec3,
    /// Unit direction, perpendicular to `axis`, of angle 0.
    pub reference: Vec3,
    /// Length of the bone (joint to child joint or tip), metres.
    pub length_m: f32,
}

impl BoneFrame {
    /// The direction of angle +90°: `axis × reference` (right-handed).
    pub fn binormal(&self) -> Vec3 {
        self.axis.cross(self.reference)
    }
}

/// Where everything is in the bind pose: joint positions and bone frames,
/// plus the hand and foot landmarks the shells are built around.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyLayout {
    /// World (model-space) position of each humanoid bone's joint, indexed by
    /// [`HumanBone::index`], metres.
    pub joints_ms: [Vec3; HUMAN_BONE_COUNT],
    /// Rest frame of each humanoid bone, indexed by [`HumanBone::index`].
    pub frames: [BoneFrame; HUMAN_BONE_COUNT],
    /// Fingertip (end of the distal segment) of each digit, `[side][digit]`
    /// with side 0 = left, metres.
    pub tips_ms: [[Vec3; 5]; 2],
    /// Lengths of the three segments of each digit (thumb first), metres.
    pub digit_segments_m: [[f32; 3]; 5],
    /// Height of the `upperArm` joints (shoulder line), metres.
    pub shoulder_y_m: f32,
    /// Toe tip z (front of the foot shell), metres.
    pub toe_tip_z_m: f32,
    /// Heel z (back of the foot shell), metres.
    pub heel_z_m: f32,
    /// Centre of the head ellipsoid, metres.
    pub head_center_ms: Vec3,
}

fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

fn bone(name_side: Side, left: HumanBone) -> HumanBone {
    match name_side {
        Side::Left => left,
        Side::Right => left.mirror(),
    }
}

/// Unit direction of a digit in the bind pose (fingers along ±X, thumbs
/// forward-out-down).
pub fn digit_direction(side: Side, digit: Digit) -> Vec3 {
    match digit {
        Digit::Thumb => Vec3::new(0.70 * side.sign(), -0.25, 0.67).normalize(),
        _ => Vec3::new(side.sign(), 0.0, 0.0),
    }
}

impl BodyLayout {
    /// Lays out the skeleton of `m` (assumed valid, see [`Morphology::validate`]).
    pub fn new(m: &Morphology) -> BodyLayout {
        let mut j = [Vec3::ZERO; HUMAN_BONE_COUNT];
        let set = |j: &mut [Vec3; HUMAN_BONE_COUNT], b: HumanBone, p: Vec3| j[b.index()] = p;
        let hips_y = m.hips_y_m();
        let t = m.trunk_length_m();
        let neck_y = m.neck_joint_y_m();
        let head_y = m.head_joint_y_m();
        let chin_y = m.chin_y_m();
        set(&mut j, HumanBone::Hips, Vec3::new(0.0, hips_y, 0.0));
        set(
            &mut j,
            HumanBone::Spine,
            Vec3::new(0.0, hips_y + 0.12 * t, 0.0),
        );
        set(
            &mut j,
            HumanBone::Chest,
            Vec3::new(0.0, hips_y + 0.40 * t, 0.0),
        );
        set(
            &mut j,
            HumanBone::UpperChest,
            Vec3::new(0.0, hips_y + 0.68 * t, 0.0),
        );
        set(&mut j, HumanBone::Neck, Vec3::new(0.0, neck_y, 0.0));
        set(&mut j, HumanBone::Head, Vec3::new(0.0, head_y, 0.0));
        let head_center = Vec3::new(
            0.0,
            m.height_m - 0.5 * m.head_height_m,
            0.06 * m.head_depth_m,
        );
        let eye_y = chin_y + 0.52 * m.head_height_m;
        let eye_z = head_center.z + 0.3 * m.head_depth_m;
        set(
            &mut j,
            HumanBone::LeftEye,
            Vec3::new(0.2 * m.head_width_m, eye_y, eye_z),
        );
        set(
            &mut j,
            HumanBone::RightEye,
            Vec3::new(-0.2 * m.head_width_m, eye_y, eye_z),
        );
        set(
            &mut j,
            HumanBone::Jaw,
            Vec3::new(0.0, head_y, head_center.z + 0.1 * m.head_depth_m),
        );

        let leg_top = m.leg_top_y_m();
        let shoulder_y = neck_y - 0.02 * m.height_m;
        let heel_z = -0.22 * m.foot_length_m;
        let toe_tip_z = heel_z + m.foot_length_m;
        let toes_z = heel_z + 0.72 * m.foot_length_m;
        for side in Side::BOTH {
            let sx = side.sign();
            let hx = 0.5 * m.hip_joint_spacing_m * sx;
            set(
                &mut j,
                bone(side, HumanBone::LeftUpperLeg),
                Vec3::new(hx, leg_top, 0.0),
            );
            set(
                &mut j,
                bone(side, HumanBone::LeftLowerLeg),
                Vec3::new(hx, leg_top - m.upper_leg_length_m, 0.0),
            );
            set(
                &mut j,
                bone(side, HumanBone::LeftFoot),
                Vec3::new(hx, m.ankle_height_m, 0.0),
            );
            set(
                &mut j,
                bone(side, HumanBone::LeftToes),
                Vec3::new(hx, 0.3 * m.ankle_height_m, toes_z),
            );

            let ax = 0.5 * m.shoulder_width_m * sx;
            set(
                &mut j,
                bone(side, HumanBone::LeftShoulder),
                Vec3::new(0.12 * m.shoulder_width_m * sx, shoulder_y, 0.0),
            );
            set(
                &mut j,
                bone(side, HumanBone::LeftUpperArm),
                Vec3::new(ax, shoulder_y, 0.0),
            );
            let elbow_x = ax + m.upper_arm_length_m * sx;
            set(
                &mut j,
                bone(side, HumanBone::LeftLowerArm),
                Vec3::new(elbow_x, shoulder_y, 0.0),
            );
            let wrist = Vec3::new(elbow_x + m.forearm_length_m * sx, shoulder_y, 0.0);
            set(&mut j, bone(side, HumanBone::LeftHand), wrist);
        }

        let mut digit_segments_m = [[0.0; 3]; 5];
        let mut tips_ms = [[Vec3::ZERO; 5]; 2];
        for d in Digit::ALL {
            let fr = if d == Digit::Thumb {
                THUMB_SEGMENT_FRACTIONS
            } else {
                FINGER_SEGMENT_FRACTIONS
            };
            for s in 0..3 {
                digit_segments_m[d.index()][s] = fr[s] * m.finger_length_m[d.index()];
            }
        }
        for side in Side::BOTH {
            let wrist = j[bone(side, HumanBone::LeftHand).index()];
            for d in Digit::ALL {
                let base = match d {
                    Digit::Thumb => {
                        wrist
                            + Vec3::new(
                                0.18 * m.palm_length_m * side.sign(),
                                -0.22 * m.palm_thickness_m,
                                0.30 * m.palm_width_m,
                            )
                    }
                    _ => {
                        let k = d.index() - 1;
                        wrist
                            + Vec3::new(
                                KNUCKLE_X_FRAC[k] * m.palm_length_m * side.sign(),
                                0.0,
                                KNUCKLE_Z_FRAC[k] * m.palm_width_m,
                            )
                    }
                };
                let dir = digit_direction(side, d);
                let mut p = base;
                for s in 0..3 {
                    j[HumanBone::finger_bone(side, d, s).index()] = p;
                    p += dir * digit_segments_m[d.index()][s];
                }
                tips_ms[side_index(side)][d.index()] = p;
            }
        }

        // Bone frames.
        let mut frames = [BoneFrame {
            origin_ms: Vec3::ZERO,
            axis: Vec3::Y,
            reference: Vec3::Z,
            length_m: 0.0,
        }; HUMAN_BONE_COUNT];
        for b in HumanBone::ALL {
            let o = j[b.index()];
            let end = bone_end(b, &j, &tips_ms, m, toe_tip_z);
            let (axis, length_m) = {
                let d = end - o;
                let l = d.length();
                (if l > 1e-9 { d / l } else { Vec3::Y }, l)
            };
            let reference = if axis.y.abs() > 0.7 { Vec3::Z } else { Vec3::Y };
            let reference = (reference - axis * axis.dot(reference)).normalize();
            frames[b.index()] = BoneFrame {
                origin_ms: o,
                axis,
                reference,
                length_m,
            };
        }
        BodyLayout {
            joints_ms: j,
            frames,
            tips_ms,
            digit_segments_m,
            shoulder_y_m: shoulder_y,
            toe_tip_z_m: toe_tip_z,
            heel_z_m: heel_z,
            head_center_ms: head_center,
        }
    }

    /// Joint position of `b`, metres.
    pub fn joint(&self, b: HumanBone) -> Vec3 {
        self.joints_ms[b.index()]
    }

    /// Rest frame of `b`.
    pub fn frame(&self, b: HumanBone) -> &BoneFrame {
        &self.frames[b.index()]
    }

    /// Fingertip of `digit` on `side`, metres.
    pub fn tip(&self, side: Side, digit: Digit) -> Vec3 {
        self.tips_ms[side_index(side)][digit.index()]
    }

    /// The [`Skeleton`] (joint `i` = `HumanBone::ALL[i]`, identity rest
    /// rotations) and the humanoid hints mapping each bone to its joint.
    pub fn skeleton(&self) -> (Skeleton, Vec<(HumanBone, usize)>) {
        let names = HumanBone::ALL
            .iter()
            .map(|b| b.name().to_string())
            .collect();
        let parents: Vec<Option<usize>> = HumanBone::ALL
            .iter()
            .map(|b| b.parent().map(|p| p.index()))
            .collect();
        let rest = HumanBone::ALL
            .iter()
            .map(|b| {
                let p = b.parent().map_or(Vec3::ZERO, |p| self.joint(p));
                Transform::from_translation(self.joint(*b) - p)
            })
            .collect();
        let skeleton = Skeleton::new(names, parents, rest)
            .expect("the humanoid table is parents-first with unique names");
        let hints = HumanBone::ALL.iter().map(|b| (*b, b.index())).collect();
        (skeleton, hints)
    }
}

/// Where a bone ends: its main child joint, or for leaf bones the tip of the
/// segment they carry.
fn bone_end(
    b: HumanBone,
    j: &[Vec3; HUMAN_BONE_COUNT],
    tips: &[[Vec3; 5]; 2],
    m: &Morphology,
    toe_tip_z: f32,
) -> Vec3 {
    use HumanBone as H;
    let at = |x: H| j[x.index()];
    if let Some((side, digit, seg)) = b.finger() {
        return if seg < 2 {
            at(H::finger_bone(side, digit, seg + 1))
        } else {
            tips[side_index(side)][digit.index()]
        };
    }
    let side = b.side().unwrap_or(Side::Left);
    let l = |x: H| bone(side, x);
    match b {
        H::Hips => at(H::Spine),
        H::Spine => at(H::Chest),
        H::Chest => at(H::UpperChest),
        H::UpperChest => at(H::Neck),
        H::Neck => at(H::Head),
        H::Head => Vec3::new(0.0, m.height_m, 0.0),
        H::LeftEye | H::RightEye => at(b) + Vec3::new(0.0, 0.0, 0.012),
        H::Jaw => Vec3::new(0.0, m.chin_y_m(), at(b).z + 0.35 * m.head_depth_m),
        _ => {
            if b == l(H::LeftUpperLeg) {
                at(l(H::LeftLowerLeg))
            } else if b == l(H::LeftLowerLeg) {
                at(l(H::LeftFoot))
            } else if b == l(H::LeftFoot) {
                at(l(H::LeftToes))
            } else if b == l(H::LeftToes) {
                let t = at(b);
                Vec3::new(t.x, t.y, toe_tip_z)
            } else if b == l(H::LeftShoulder) {
                at(l(H::LeftUpperArm))
            } else if b == l(H::LeftUpperArm) {
                at(l(H::LeftLowerArm))
            } else if b == l(H::LeftLowerArm) {
                at(l(H::LeftHand))
            } else if b == l(H::LeftHand) {
                at(H::finger_bone(side, Digit::Middle, 0))
            } else {
                at(b) + Vec3::Y * 0.01
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_closed_form_for_the_man() {
        let m = Morphology::preset("man").unwrap();
        let l = BodyLayout::new(&m);
        // Knee: ankle 0.08 + shin 0.44 = 0.52 m; hip joints 0.98 m, ±0.095 m.
        assert!((l.joint(HumanBone::LeftLowerLeg).y - 0.52).abs() < 1e-6);
        assert!(l
            .joint(HumanBone::LeftUpperLeg)
            .abs_diff_eq(Vec3::new(0.095, 0.98, 0.0), 1e-6));
        // The character's left is +X (VRM 1.0 facing +Z).
        assert!(l.joint(HumanBone::LeftHand).x > 0.5 && l.joint(HumanBone::RightHand).x < -0.5);
        // Wrist x = 0.19 + 0.30 + 0.265 = 0.755 m.
        assert!((l.joint(HumanBone::LeftHand).x - 0.755).abs() < 1e-6);
        // Middle fingertip = wrist + palm 0.105 + finger 0.105 along +X.
        assert!((l.tip(Side::Left, Digit::Middle).x - 0.965).abs() < 1e-5);
        // Thumbs point forward on both hands.
        assert!(digit_direction(Side::Right, Digit::Thumb).z > 0.5);
        // Head joint 0.8·0.235 below the 1.88 m crown.
        assert!((l.joint(HumanBone::Head).y - (1.88 - 0.188)).abs() < 1e-6);
    }

    #[test]
    fn skeleton_has_identity_rest_rotations_and_reproduces_positions() {
        let m = Morphology::preset("woman").unwrap();
        let l = BodyLayout::new(&m);
        let (s, hints) = l.skeleton();
        assert_eq!(s.len(), HUMAN_BONE_COUNT);
        assert_eq!(hints.len(), HUMAN_BONE_COUNT);
        let p = s.rest_positions();
        for b in HumanBone::ALL {
            assert_eq!(s.names[b.index()], b.name());
            assert_eq!(s.rest_local[b.index()].rotation, glam::Quat::IDENTITY);
            assert!(p[b.index()].abs_diff_eq(l.joint(b), 1e-5), "{b}");
        }
    }

    #[test]
    fn frames_are_orthonormal() {
        let l = BodyLayout::new(&Morphology::preset("ogre").unwrap());
        for f in &l.frames {
            assert!((f.axis.length() - 1.0).abs() < 1e-5);
            assert!((f.reference.length() - 1.0).abs() < 1e-5);
            assert!(f.axis.dot(f.reference).abs() < 1e-5);
            assert!(f.length_m > 0.0);
        }
    }
}

//! The performer skeleton the live estimator poses: a generated humanoid
//! ([`crate::generate::BodyLayout`] of a [`Morphology`], joint `i` =
//! `HumanBone::ALL[i]`, identity rest rotations, T-pose facing +Z) whose
//! hands can be rebuilt from a measured [`HandGeometry`], plus the rest data
//! the estimator reads every frame.

use glam::{Quat, Vec3};

use super::hand::{FingerBoneRest, HandFrame, HandGeometry};
use super::xr::{bone_start_joint, side_index};
use crate::error::{Error, Result};
use crate::generate::{BodyLayout, Morphology};
use crate::skeleton::{map_humanoid, Digit, HumanBone, HumanoidMap, Side, Skeleton, Transform};

/// A performer skeleton and its rest data for the estimator.
#[derive(Clone, Debug)]
pub struct PerformerBody {
    /// The skeleton (parents first; joint 0 is the hips).
    pub skeleton: Skeleton,
    /// Its humanoid map (every VRM bone mapped).
    pub map: HumanoidMap,
    /// The morphology it was laid out from.
    pub morphology: Morphology,
    /// Rest world rotations (`world_from_joint`), per joint.
    pub rest_rot_ws: Vec<Quat>,
    /// Rest world positions, metres, per joint.
    pub rest_pos_ws: Vec<Vec3>,
    /// Per joint, its rest direction in its own frame (unit; towards its
    /// main humanoid child, or continuing its parent's for leaves).
    pub rest_dir_ls: Vec<Vec3>,
    /// Per hand, per digit, its three finger bones.
    pub fingers: [[[FingerBoneRest; 3]; 5]; 2],
    /// Per hand, the rest hand frame (origin at the rest wrist).
    pub rest_hand: [HandFrame; 2],
}

/// The humanoid child a bone points at (for its rest direction).
fn main_child(b: HumanBone) -> Option<HumanBone> {
    use HumanBone as H;
    Some(match b {
        H::Hips => H::Spine,
        H::Spine => H::Chest,
        H::Chest => H::UpperChest,
        H::UpperChest => H::Neck,
        H::Neck => H::Head,
        H::LeftShoulder => H::LeftUpperArm,
        H::RightShoulder => H::RightUpperArm,
        H::LeftHand => H::LeftMiddleProximal,
        H::RightHand => H::RightMiddleProximal,
        H::LeftFoot => H::LeftToes,
        H::RightFoot => H::RightToes,
        _ => {
            let (side, digit, seg) = match b.finger() {
                Some(f) => f,
                None => {
                    return HumanBone::ALL
                        .into_iter()
                        .find(|c| c.parent() == Some(b) && !c.is_finger())
                }
            };
            if seg == 2 {
                return None;
            }
            HumanBone::finger_bone(side, digit, seg + 1)
        }
    })
}

impl PerformerBody {
    /// The performer of the generated `"performer"` preset (1.72 m).
    pub fn preset() -> Self {
        let m = Morphology::preset("performer").expect("the performer preset exists");
        Self::new(&m, None).expect("the performer preset lays out")
    }

    /// Lays out `m` and, when `hands` is given (left, right), rebuilds each
    /// hand from the measured geometry: the knuckles (and the thumb's CMC
    /// joint) where the measurement put them in the hand frame, each digit
    /// straight along its generated rest direction with the measured bone
    /// lengths. Errors when `m` is invalid (the field is named) or a
    /// measured length is not finite and positive.
    pub fn new(m: &Morphology, hands: Option<&[HandGeometry; 2]>) -> Result<Self> {
        m.validate()?;
        let layout = BodyLayout::new(m);
        let (mut skeleton, hints) = layout.skeleton();
        let rest_hand = Side::BOTH.map(|side| {
            let hand = HumanBone::LeftHand;
            let hand = if side == Side::Left {
                hand
            } else {
                hand.mirror()
            };
            HandFrame {
                origin: layout.joint(hand),
                dir: Vec3::X * side.sign(),
                dorsal: Vec3::Y,
            }
        });
        if let Some(hands) = hands {
            for side in Side::BOTH {
                let g = &hands[side_index(side)];
                let f = &rest_hand[side_index(side)];
                for digit in Digit::ALL {
                    let lens = g.lengths_m[digit.index()];
                    if let Some(bad) = lens.iter().find(|l| !(l.is_finite() && **l > 1e-3)) {
                        return Err(Error::invalid(
                            format!("performer hand '{} {}'", side.name(), digit.name()),
                            format!("bone length {bad} m is not positive"),
                        ));
                    }
                    let b0 = HumanBone::finger_bone(side, digit, 0);
                    let base_ws = f.to_space(g.joints_hs[bone_start_joint(digit, 0)]);
                    // Generated rest direction of the digit (its first bone).
                    let b1 = HumanBone::finger_bone(side, digit, 1);
                    let dir = (layout.joint(b1) - layout.joint(b0)).normalize_or(f.dir);
                    let parent_ws = f.origin;
                    skeleton.rest_local[b0.index()] =
                        Transform::from_translation(base_ws - parent_ws);
                    for s in 1..3 {
                        let b = HumanBone::finger_bone(side, digit, s);
                        skeleton.rest_local[b.index()] =
                            Transform::from_translation(dir * lens[s - 1]);
                    }
                }
            }
        }
        let map = map_humanoid(&skeleton, &hints, None)?;
        let n = skeleton.len();
        let rest_world = skeleton.rest_world_vec();
        let rest_rot_ws: Vec<Quat> = rest_world
            .iter()
            .map(|a| a.to_scale_rotation_translation().1)
            .collect();
        let rest_pos_ws: Vec<Vec3> = rest_world
            .iter()
            .map(|a| Vec3::from(a.translation))
            .collect();
        let mut rest_dir_ws = vec![Vec3::Y; n];
        for b in HumanBone::ALL {
            let j = b.index();
            let d = main_child(b)
                .and_then(|c| {
                    let d = rest_pos_ws[c.index()] - rest_pos_ws[j];
                    (d.length() > 1e-5).then(|| d.normalize())
                })
                .or_else(|| b.parent().map(|p| rest_dir_ws[p.index()]))
                .unwrap_or(Vec3::Y);
            rest_dir_ws[j] = d;
        }
        let rest_dir_ls: Vec<Vec3> = (0..n)
            .map(|j| (rest_rot_ws[j].inverse() * rest_dir_ws[j]).normalize())
            .collect();
        let fingers = Side::BOTH.map(|side| {
            Digit::ALL.map(|digit| {
                std::array::from_fn(|s| {
                    let j = HumanBone::finger_bone(side, digit, s).index();
                    let length_m = if s < 2 {
                        let next = HumanBone::finger_bone(side, digit, s + 1).index();
                        rest_pos_ws[j].distance(rest_pos_ws[next])
                    } else {
                        match hands {
                            Some(g) => g[side_index(side)].lengths_m[digit.index()][2],
                            None => rest_pos_ws[j].distance(layout.tip(side, digit)),
                        }
                    };
                    FingerBoneRest {
                        joint: j,
                        rest_local: skeleton.rest_local[j].rotation,
                        dir_ls: rest_dir_ls[j],
                        length_m,
                    }
                })
            })
        });
        Ok(Self {
            skeleton,
            map,
            morphology: m.clone(),
            rest_rot_ws,
            rest_pos_ws,
            rest_dir_ls,
            fingers,
            rest_hand,
        })
    }

    /// Joint of `b` (every bone is mapped on a generated skeleton).
    pub fn joint(&self, b: HumanBone) -> usize {
        b.index()
    }

    /// Rest distance between the joints of two bones, metres.
    pub fn rest_distance(&self, a: HumanBone, b: HumanBone) -> f32 {
        self.rest_pos_ws[a.index()].distance(self.rest_pos_ws[b.index()])
    }
}

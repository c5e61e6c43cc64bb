//! The performer side: the one performer-frame type ([`PerformerFrame`]:
//! live input, replayed takes and uploaded BVH all become it), input repair
//! (NaN/Inf, zero quaternions, missing bones, lost tracking → last good
//! value, flagged), and the work done once per frame whatever the number of
//! avatars ([`PerformerEncoder`] → [`PerformerState`]): egocentric encoding,
//! the canonical (rest-normalised) pose, effector positions for scaled-ik.

use glam::{Affine3A, Quat, Vec3};

use super::rig::{CharacterSetup, PerformerSetup, SolverRig, LIMB_COUNT};
use super::status::Degraded;
use crate::egocentric::{encode, EgoFrame, PosedBody};
use crate::error::Result;
use crate::skeleton::humanoid::HUMAN_BONE_COUNT;
use crate::skeleton::rest::{CanonicalPose, RestScratch};
use crate::skeleton::{HumanBone, Pose, Side};

/// Which parts of the performer the input device is currently tracking.
/// A part not tracked holds its last good rotations and is solved `direct`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tracking {
    /// Hands (and with them the arms: a lost hand controller leaves the arm
    /// unknown), left then right.
    pub hands: [bool; 2],
    /// Fingers per hand, left then right.
    pub fingers: [bool; 2],
    /// Feet, left then right.
    pub feet: [bool; 2],
    /// Head (and neck).
    pub head: bool,
}

impl Tracking {
    /// Everything tracked.
    pub const ALL: Tracking = Tracking {
        hands: [true; 2],
        fingers: [true; 2],
        feet: [true; 2],
        head: true,
    };

    /// The flags as bits, in the order of the fields: bit 0 left hand,
    /// 1 right hand, 2 left fingers, 3 right fingers, 4 left foot, 5 right
    /// foot, 6 head (the remote wire format and the page's worker use it).
    /// Identity: `Tracking::from_bits(t.to_bits()) == t`.
    pub fn to_bits(self) -> u8 {
        [
            self.hands[0],
            self.hands[1],
            self.fingers[0],
            self.fingers[1],
            self.feet[0],
            self.feet[1],
            self.head,
        ]
        .iter()
        .enumerate()
        .fold(0, |acc, (i, &on)| acc | ((on as u8) << i))
    }

    /// The flags from [`Tracking::to_bits`]'s bits (bit 7 is ignored).
    pub fn from_bits(bits: u8) -> Tracking {
        let on = |i: u8| bits & (1 << i) != 0;
        Tracking {
            hands: [on(0), on(1)],
            fingers: [on(2), on(3)],
            feet: [on(4), on(5)],
            head: on(6),
        }
    }
}

impl Default for Tracking {
    fn default() -> Self {
        Self::ALL
    }
}

/// One frame of performer input.
#[derive(Clone, Debug, PartialEq)]
pub struct PerformerFrame {
    /// A pose of the performer skeleton (one local rotation per joint; a
    /// shorter vector means trailing bones are missing).
    pub pose: Pose,
    /// What is tracked on this frame.
    pub tracking: Tracking,
    /// Timestamp, seconds (increasing; used by the temporal filters).
    pub time_s: f64,
}

impl PerformerFrame {
    /// A fully tracked frame.
    pub fn tracked(pose: Pose, time_s: f64) -> Self {
        Self {
            pose,
            tracking: Tracking::ALL,
            time_s,
        }
    }
}

/// What every avatar's solve reads from the performer for one frame.
#[derive(Clone, Debug)]
pub struct PerformerState {
    /// Egocentric coordinates of the performer's 28 targets.
    pub ego: EgoFrame,
    /// The (repaired) pose on the canonical humanoid.
    pub canonical: CanonicalPose,
    /// Effector (wrist, ankle) positions relative to the hips in the
    /// canonical frame (facing +Z), metres, limb order of
    /// [`super::rig::limb_index`].
    pub effector_rel: [Vec3; LIMB_COUNT],
    /// The performer's standing height, metres.
    pub standing_height_m: f32,
    /// Per side (left, right), the performer's ankle for plant detection:
    /// x and z its world position, y how far it is above where it stands
    /// flat (its height above the performer's floor minus its rest height
    /// above the rest ground), metres of the performer; NaN without a leg.
    /// The avatar's foot lock detects plants on it (scaled by standing
    /// heights), so a plant is the performer's, not the solve's.
    pub ankle_plant: [Vec3; 2],
    /// Timestamp of the frame, seconds.
    pub time_s: f64,
    /// Parts held or repaired on this frame.
    pub degraded: Degraded,
    /// Input values replaced by their last good value.
    pub repaired_values: u16,
    /// Parts the take does not carry (only joints added at rest to complete
    /// a partial body, [`crate::skeleton::complete`]), in the order of
    /// [`Tracking::to_bits`]: the avatar holds its own rest pose there.
    pub absent: [bool; 7],
}

/// Encodes performer frames; one per performer, shared by any number of
/// [`super::AvatarSolver`]s. Allocation-free per frame.
#[derive(Clone, Debug)]
pub struct PerformerEncoder {
    setup: PerformerSetup,
    rig: SolverRig,
    last_good: Pose,
    clean: Pose,
    world: Vec<Affine3A>,
    posed: PosedBody,
    rest_scratch: RestScratch,
    state: PerformerState,
    /// Joints held when a part is lost: per hand, per fingers, per foot, head.
    part_joints: [Vec<usize>; 7],
    /// Parts the take does not carry (only added joints): never tracked.
    absent: [bool; 7],
}

fn to_left(b: HumanBone) -> HumanBone {
    if b.side() == Some(Side::Right) {
        b.mirror()
    } else {
        b
    }
}

fn part_bones(part: usize) -> Vec<HumanBone> {
    let side = if part % 2 == 0 {
        Side::Left
    } else {
        Side::Right
    };
    HumanBone::ALL
        .into_iter()
        .filter(|b| match part {
            0 | 1 => {
                b.side() == Some(side)
                    && (b.is_finger()
                        || matches!(
                            to_left(*b),
                            HumanBone::LeftShoulder
                                | HumanBone::LeftUpperArm
                                | HumanBone::LeftLowerArm
                                | HumanBone::LeftHand
                        ))
            }
            2 | 3 => b.side() == Some(side) && b.is_finger(),
            4 | 5 => {
                b.side() == Some(side)
                    && matches!(to_left(*b), HumanBone::LeftFoot | HumanBone::LeftToes)
            }
            _ => matches!(
                b,
                HumanBone::Neck
                    | HumanBone::Head
                    | HumanBone::LeftEye
                    | HumanBone::RightEye
                    | HumanBone::Jaw
            ),
        })
        .collect()
}

impl PerformerEncoder {
    /// An encoder for `setup` (allocates its buffers once).
    pub fn new(setup: PerformerSetup) -> Result<Self> {
        let rig = SolverRig::new(&setup)?;
        let n = setup.skeleton.len();
        let rest = Pose::rest(&setup.skeleton);
        let part_joints = std::array::from_fn(|p| {
            part_bones(p)
                .into_iter()
                .filter_map(|b| setup.map.joint(b))
                .filter(|&j| j < n)
                .collect()
        });
        // A part whose joints were all added at rest to complete a
        // partial-body take (`skeleton::complete`) is never tracked.
        let absent = std::array::from_fn(|p| {
            let js: &Vec<usize> = &part_joints[p];
            !js.is_empty()
                && js
                    .iter()
                    .all(|&j| crate::skeleton::complete::is_synthesized(&setup.skeleton.names[j]))
        });
        let state = PerformerState {
            ego: EgoFrame::new(),
            canonical: CanonicalPose::t_pose(1.0),
            effector_rel: [Vec3::ZERO; LIMB_COUNT],
            ankle_plant: [Vec3::NAN; 2],
            standing_height_m: rig.standing_height_m,
            time_s: 0.0,
            degraded: Degraded::NONE,
            repaired_values: 0,
            absent,
        };
        debug_assert_eq!(state.canonical.local.len(), HUMAN_BONE_COUNT);
        let mut posed = PosedBody::new(&setup.body);
        posed.floor_y = setup.rest.floor_y();
        Ok(Self {
            posed,
            world: vec![Affine3A::IDENTITY; n],
            rest_scratch: RestScratch::new(n),
            last_good: rest.clone(),
            clean: rest,
            rig,
            setup,
            state,
            part_joints,
            absent,
        })
    }

    /// Sets the floor the performer's frames stand on (world height,
    /// metres; [`crate::skeleton::rest::frames_floor_y`] of a take): the
    /// hips height of Equation 2 and the floor heights of the egocentric
    /// coordinates are measured above it. Non-finite values are ignored.
    pub fn set_floor_y(&mut self, floor_y: f32) {
        if floor_y.is_finite() {
            self.setup.rest.set_floor_y(floor_y);
            self.posed.floor_y = floor_y;
        }
    }

    /// The performer set-up.
    pub fn setup(&self) -> &CharacterSetup {
        &self.setup
    }

    /// The last encoded state.
    pub fn state(&self) -> &PerformerState {
        &self.state
    }

    /// The last repaired input pose.
    pub fn clean_pose(&self) -> &Pose {
        &self.clean
    }

    /// Forgets the last good pose (back to the rest pose).
    pub fn reset(&mut self) {
        self.last_good = Pose::rest(&self.setup.skeleton);
    }

    /// Repairs and encodes `frame`. Allocation-free.
    pub fn encode(&mut self, frame: &PerformerFrame) -> &PerformerState {
        let (repaired, degraded) = self.repair(frame);
        let sk = &self.setup.skeleton;
        sk.world_transforms(&self.clean, &mut self.world);
        self.setup.body.pose(&self.world, &mut self.posed);
        encode(&self.setup.body, &self.posed, &mut self.state.ego);
        self.setup.rest.to_canonical(
            sk,
            &self.clean,
            &mut self.rest_scratch,
            &mut self.state.canonical,
        );
        let hips = Vec3::from(self.world[self.rig.hips].translation);
        for (l, limb) in self.rig.limbs.iter().enumerate() {
            if let Some(limb) = limb {
                self.state.effector_rel[l] = self.rig.facing_fix
                    * (Vec3::from(self.world[limb.chain.end].translation) - hips);
            }
        }
        let floor = self.setup.rest.floor_y();
        for side in Side::BOTH {
            let k = crate::egocentric::layout::side_index(side);
            let ankle = self.rig.limbs[super::rig::limb_index(side, true)]
                .map(|limb| Vec3::from(self.world[limb.chain.end].translation));
            self.state.ankle_plant[k] = ankle.map_or(Vec3::NAN, |p| {
                Vec3::new(p.x, p.y - floor - self.rig.ankle_height_m[k], p.z)
            });
        }
        self.state.time_s = if frame.time_s.is_finite() {
            frame.time_s
        } else {
            self.state.time_s
        };
        self.state.degraded = degraded;
        self.state.repaired_values = repaired;
        &self.state
    }

    fn repair(&mut self, frame: &PerformerFrame) -> (u16, Degraded) {
        let n = self.setup.skeleton.len();
        let input = &frame.pose.local_rotations;
        let mut repaired = n.abs_diff(input.len());
        for i in 0..n {
            let q = input.get(i).copied().unwrap_or(Quat::NAN);
            let l2 = q.length_squared();
            self.clean.local_rotations[i] = if q.is_finite() && l2 > 1e-6 {
                q / l2.sqrt()
            } else {
                if i < input.len() {
                    repaired += 1;
                }
                self.last_good.local_rotations[i]
            };
        }
        let t = frame.pose.root_translation;
        self.clean.root_translation = if t.is_finite() {
            t
        } else {
            repaired += 1;
            self.last_good.root_translation
        };
        let mut degraded = if repaired > 0 {
            Degraded::REPAIRED_INPUT
        } else {
            Degraded::NONE
        };
        let tr = &frame.tracking;
        let mut lost = [
            !tr.hands[0],
            !tr.hands[1],
            !tr.fingers[0],
            !tr.fingers[1],
            !tr.feet[0],
            !tr.feet[1],
            !tr.head,
        ];
        for (l, a) in lost.iter_mut().zip(self.absent) {
            *l |= a;
        }
        let flags = [
            Degraded::LEFT_HAND,
            Degraded::RIGHT_HAND,
            Degraded::LEFT_FINGERS,
            Degraded::RIGHT_FINGERS,
            Degraded::LEFT_FOOT,
            Degraded::RIGHT_FOOT,
            Degraded::HEAD,
        ];
        for p in 0..7 {
            if lost[p] {
                degraded.insert(flags[p]);
                for &j in &self.part_joints[p] {
                    self.clean.local_rotations[j] = self.last_good.local_rotations[j];
                }
            }
        }
        // A lost hand takes its fingers with it.
        for (h, f) in [
            (Degraded::LEFT_HAND, Degraded::LEFT_FINGERS),
            (Degraded::RIGHT_HAND, Degraded::RIGHT_FINGERS),
        ] {
            if degraded.contains(h) {
                degraded.insert(f);
            }
        }
        self.last_good
            .local_rotations
            .copy_from_slice(&self.clean.local_rotations);
        self.last_good.root_translation = self.clean.root_translation;
        (repaired.min(u16::MAX as usize) as u16, degraded)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracking_bits_round_trip() {
        // Seven flags, each its own bit: every combination comes back, and
        // bit 7 is ignored.
        for bits in 0..128u8 {
            assert_eq!(Tracking::from_bits(bits).to_bits(), bits);
            assert_eq!(Tracking::from_bits(bits | 0x80).to_bits(), bits);
        }
        assert_eq!(Tracking::ALL.to_bits(), 127);
        let t = Tracking {
            feet: [false, true],
            ..Tracking::ALL
        };
        assert_eq!(t.to_bits(), 127 & !(1 << 4));
    }
}

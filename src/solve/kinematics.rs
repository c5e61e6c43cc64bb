//! Incremental kinematics for the solver loops: the limb loop changes one
//! set of limbs at a time and the finger loop only finger chains, so most
//! of the skeleton and of the coarse body does not move between two
//! passes.
//!
//! - Forward kinematics: [`crate::skeleton::Skeleton::update_world_transforms`]
//!   over the joint lists of [`super::rig::SolverRig`] (a limb's root → end
//!   chain, its subtree, a finger's subtree) instead of the whole skeleton.
//! - Surface update: [`PoseTracker`] remembers the world transforms the
//!   posed body was last posed with and re-poses only the elements of the
//!   joints whose transform changed ([`BodyModel::pose_moved`]).
//!
//! Both are exact: each recomputed value comes from the same inputs by the
//! same operations as a full pass, and the values kept have unchanged
//! inputs, so the solver's output is bit for bit the one of full passes.

use glam::Affine3A;

use crate::egocentric::{BodyModel, PosedBody};

/// Remembers the world transforms a [`PosedBody`] was last posed with, so
/// the next posing re-poses only what moved. Allocation-free after
/// construction.
///
/// Contract: the posed body passed to [`PoseTracker::pose`] is written by
/// this tracker only (or [`PoseTracker::invalidate`] is called after
/// anything else writes it), and always with the same body model.
#[derive(Clone, Debug)]
pub struct PoseTracker {
    /// `world_from_joint` of the last posing.
    posed_world: Vec<Affine3A>,
    /// Per joint: whether its transform differs from `posed_world`.
    moved: Vec<bool>,
    /// Whether `posed_world` describes the posed body.
    valid: bool,
}

impl PoseTracker {
    /// A tracker for a skeleton of `joint_count` joints (allocates once);
    /// its first posing is a full one.
    pub fn new(joint_count: usize) -> Self {
        Self {
            posed_world: vec![Affine3A::IDENTITY; joint_count],
            moved: vec![true; joint_count],
            valid: false,
        }
    }

    /// Forgets the last posing: the next one is full.
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Poses `body` with `world_from_joint` into `posed`, re-posing only the
    /// elements and targets of the joints whose transform differs, as bits,
    /// from the last posing's. Returns the number of joints re-posed.
    /// Identity (bit for bit): `posed` equals `body.pose(world_from_joint)`
    /// under the contract above.
    ///
    /// # Panics
    /// If `world_from_joint` does not have one entry per joint of the
    /// tracker's skeleton, or has fewer than the body model's joints.
    pub fn pose(
        &mut self,
        body: &BodyModel,
        world_from_joint: &[Affine3A],
        posed: &mut PosedBody,
    ) -> usize {
        self.pose_except(body, world_from_joint, &[], posed)
    }

    /// [`PoseTracker::pose`] that leaves the joints `j` with `deferred[j]`
    /// (missing entries count as false) as they were: their elements keep
    /// their last posing, and the next [`PoseTracker::pose`] re-poses them
    /// if they moved meanwhile. For a loop that does not read those
    /// elements (the limb loop and the finger capsules:
    /// [`super::rig::SolverRig::finger_only_joints`]).
    ///
    /// # Panics
    /// As [`PoseTracker::pose`].
    pub fn pose_except(
        &mut self,
        body: &BodyModel,
        world_from_joint: &[Affine3A],
        deferred: &[bool],
        posed: &mut PosedBody,
    ) -> usize {
        assert_eq!(
            world_from_joint.len(),
            self.posed_world.len(),
            "one transform per joint"
        );
        let mut count = 0;
        for (j, ((m, last), moved)) in world_from_joint
            .iter()
            .zip(self.posed_world.iter_mut())
            .zip(self.moved.iter_mut())
            .enumerate()
        {
            let deferred = deferred.get(j).copied().unwrap_or(false);
            *moved = !(deferred || self.valid && same_bits(m, last));
            if *moved {
                *last = *m;
                count += 1;
            }
        }
        if !self.valid && count == world_from_joint.len() {
            body.pose(world_from_joint, posed);
        } else if count > 0 {
            body.pose_moved(world_from_joint, &self.moved, posed);
        }
        // Every joint's elements now match `posed_world` (the deferred ones
        // were posed with it before, or never: then they stay invalid).
        self.valid = self.valid || count == world_from_joint.len();
        count
    }
}

/// Whether two transforms are equal as bits (the padding lanes excluded).
#[inline]
fn same_bits(a: &Affine3A, b: &Affine3A) -> bool {
    let (x, y) = (a.to_cols_array(), b.to_cols_array());
    let mut diff = 0u32;
    for k in 0..12 {
        diff |= x[k].to_bits() ^ y[k].to_bits();
    }
    diff == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::egocentric::test_humanoid::test_humanoid;
    use crate::egocentric::Measurements;
    use crate::skeleton::Pose;
    use glam::Quat;

    #[test]
    fn tracked_posing_is_the_full_posing_bit_for_bit() {
        // Only the moved joints' elements are recomputed, from the same
        // transforms by the same code, and the others' transforms are equal
        // as bits, so every element must print the same as a full posing
        // (Debug prints f32 in round-trip form, distinct bits differ).
        let (sk, map) = test_humanoid(1.0, &[]);
        let body =
            BodyModel::from_skeleton_anthropometric(&sk, &map, &Measurements::default()).unwrap();
        let mut world = sk.rest_world_vec();
        let mut posed = PosedBody::new(&body);
        let mut tracker = PoseTracker::new(sk.len());
        assert_eq!(tracker.pose(&body, &world, &mut posed), sk.len());
        assert_eq!(tracker.pose(&body, &world, &mut posed), 0, "nothing moved");
        let mut pose = Pose::rest(&sk);
        let arm = sk.find("leftLowerArm").unwrap();
        let finger = sk.find("rightIndexIntermediate").unwrap();
        let head = sk.find("head").unwrap();
        for (joint, q) in [
            (arm, Quat::from_rotation_y(0.8)),
            (finger, Quat::from_rotation_z(-0.6)),
            (head, Quat::from_rotation_x(0.3)),
        ] {
            pose.local_rotations[joint] = q;
            sk.update_world_transforms(&pose, &sk.subtree(joint), &mut world);
            let moved = tracker.pose(&body, &world, &mut posed);
            assert_eq!(moved, sk.subtree(joint).len());
            let full = body.posed(&world);
            assert_eq!(format!("{posed:?}"), format!("{full:?}"));
        }
        // Deferred joints keep their elements until the next full posing,
        // which then catches up with every move made meanwhile.
        let before = format!("{posed:?}");
        let mut deferred = vec![false; sk.len()];
        for j in sk.subtree(finger) {
            deferred[j] = true;
        }
        pose.local_rotations[finger] = Quat::from_rotation_z(-0.9);
        sk.update_world_transforms(&pose, &sk.subtree(finger), &mut world);
        assert_eq!(tracker.pose_except(&body, &world, &deferred, &mut posed), 0);
        assert_eq!(format!("{posed:?}"), before);
        assert_eq!(
            tracker.pose(&body, &world, &mut posed),
            sk.subtree(finger).len()
        );
        assert_eq!(format!("{posed:?}"), format!("{:?}", body.posed(&world)));
        // The forward kinematics above was incremental too: the full pass agrees.
        let mut full_world = vec![Affine3A::IDENTITY; sk.len()];
        sk.world_transforms(&pose, &mut full_world);
        assert_eq!(format!("{world:?}"), format!("{full_world:?}"));
    }
}

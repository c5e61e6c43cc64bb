//! The egocentric benches' scene, shared by the criterion bench
//! (`benches/egocentric.rs`) and the callgrind driver
//! (`benches/ego_profile.rs`) so both measure the same inputs: the
//! generator's performer preset → its ogre preset (anthropometric body
//! models), the performer's right hand reaching towards the belly and the
//! left hand up; the ogre in its rest pose.

use glam::{Affine3A, Quat};
use selftouch::egocentric::{BodyModel, Measurements, PosedBody};
use selftouch::generate::{build_avatar, Morphology};
use selftouch::{Pose, Skeleton};

use crate::humanoid;

/// The posed performer and avatar bodies, with the performer's
/// `world_from_joint` (the input of [`BodyModel::pose`]).
pub struct EgoScene {
    /// The performer's body model.
    pub performer: BodyModel,
    /// The ogre's body model.
    pub avatar: BodyModel,
    /// The performer's world_from_joint in the bench pose.
    pub performer_world_from_joint: Vec<Affine3A>,
    /// The performer's body posed in the bench pose.
    pub performer_posed: PosedBody,
    /// The ogre's body in its rest pose.
    pub avatar_posed: PosedBody,
}

fn preset(name: &str) -> (Skeleton, BodyModel) {
    let skeleton = build_avatar(&Morphology::preset(name).unwrap(), name).skeleton;
    let map = humanoid::map_by_name(&skeleton);
    let model =
        BodyModel::from_skeleton_anthropometric(&skeleton, &map, &Measurements::default()).unwrap();
    (skeleton, model)
}

/// Builds the scene (set-up; allocates).
pub fn ego_scene() -> EgoScene {
    let (ps, performer) = preset("performer");
    let (as_, avatar) = preset("ogre");
    let mut pose = Pose::rest(&ps);
    pose.local_rotations[ps.find("rightUpperArm").unwrap()] =
        Quat::from_rotation_z(-1.2) * Quat::from_rotation_y(-0.6);
    pose.local_rotations[ps.find("rightLowerArm").unwrap()] = Quat::from_rotation_y(-1.6);
    pose.local_rotations[ps.find("leftUpperArm").unwrap()] =
        Quat::from_rotation_z(1.1) * Quat::from_rotation_y(0.9);
    let mut wp = vec![Affine3A::IDENTITY; ps.len()];
    ps.world_transforms(&pose, &mut wp);
    let mut wa = vec![Affine3A::IDENTITY; as_.len()];
    as_.world_transforms(&Pose::rest(&as_), &mut wa);
    let mut performer_posed = PosedBody::new(&performer);
    performer.pose(&wp, &mut performer_posed);
    let mut avatar_posed = PosedBody::new(&avatar);
    avatar.pose(&wa, &mut avatar_posed);
    EgoScene {
        performer,
        avatar,
        performer_world_from_joint: wp,
        performer_posed,
        avatar_posed,
    }
}

//! The retargeted avatar as VMC sees it: [`Session::vmc_avatar_pose`]
//! expresses the first selected view's solved pose on the canonical
//! humanoid (normalised local rotations per VRM 1.0 bone, identity = the
//! canonical T-pose facing +Z; the hips position above the avatar's
//! floor), the body of `POST /vmc/pose` that `selftouch serve --vmc-send`
//! turns into VMC bundles (`www/vmc.js` posts it, throttled).

use std::collections::BTreeMap;

use glam::Quat;
use serde::Serialize;

use super::Session;
use crate::error::{Error, Result};
use crate::skeleton::rest::{CanonicalPose, RestScratch};
use crate::skeleton::{HumanBone, Pose};

/// The canonical pose of the retargeted avatar.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct AvatarCanonicalPose {
    /// The performer frame's time, seconds.
    pub time_s: f64,
    /// Hips position in the canonical frame above the avatar's floor, metres.
    pub hips_position_m: [f32; 3],
    /// Normalised local rotation `[x, y, z, w]` of every bone the avatar has.
    pub rotations: BTreeMap<&'static str, [f32; 4]>,
    /// The same bones' normalised world rotations (the product of the
    /// locals from the hips down), for display and tests.
    pub world_rotations: BTreeMap<&'static str, [f32; 4]>,
}

impl Session {
    /// The first selected view's pose (the avatar the selected method
    /// retargets) on the canonical humanoid, from the last solve. Errors
    /// without an avatar. Allocates (called at the VMC send rate, ~30 Hz).
    pub fn vmc_avatar_pose(&self) -> Result<AvatarCanonicalPose> {
        let a = self
            .avatar
            .as_ref()
            .ok_or_else(|| Error::invalid("VMC send", "load an avatar first"))?;
        let view = self
            .views
            .get(1)
            .ok_or_else(|| Error::invalid("VMC send", "no retargeted view"))?;
        let sk = &a.setup.skeleton;
        let rot = |j: usize| view.world[j].to_scale_rotation_translation().1;
        let pose = Pose {
            local_rotations: (0..sk.len())
                .map(|j| match sk.parents[j] {
                    Some(p) => (rot(p).inverse() * rot(j)).normalize(),
                    None => rot(j),
                })
                .collect(),
            root_translation: view.world[0].translation.into(),
        };
        let mut c = CanonicalPose::t_pose(1.0);
        let mut scratch = RestScratch::new(sk.len());
        a.setup.rest.to_canonical(sk, &pose, &mut scratch, &mut c);
        let mut world = [Quat::IDENTITY; crate::skeleton::HUMAN_BONE_COUNT];
        let mut rotations = BTreeMap::new();
        let mut world_rotations = BTreeMap::new();
        for b in HumanBone::ALL {
            let k = b.index();
            world[k] = b.parent().map_or(Quat::IDENTITY, |p| world[p.index()]) * c.local[k];
            if c.present[k] {
                rotations.insert(b.name(), c.local[k].to_array());
                world_rotations.insert(b.name(), world[k].normalize().to_array());
            }
        }
        Ok(AvatarCanonicalPose {
            time_s: self.frame_in.as_ref().map_or(0.0, |f| f.time_s),
            hips_position_m: c.hips_position.to_array(),
            rotations,
            world_rotations,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_the_direct_method_the_avatar_pose_is_the_performers_canonical_pose() {
        // The direct method copies normalised rotations (the paper's
        // baseline), so the first view's canonical locals are the
        // performer's, whatever the two rigs' rest poses and axes.
        let mut s = Session::new();
        s.load_preset_avatar("child").unwrap();
        s.set_take(crate::web::demo::demo_take("arm-raise").unwrap())
            .unwrap();
        s.set_method("direct").unwrap();
        s.seek(s.frame_count() / 2).unwrap();
        s.solve(&|| 0.0).unwrap();
        let got = s.vmc_avatar_pose().unwrap();
        let setup = s.take.as_ref().unwrap().encoder.setup();
        let mut c = CanonicalPose::t_pose(1.0);
        let mut scratch = RestScratch::new(setup.skeleton.len());
        let pose = &s.frame_in.as_ref().unwrap().pose;
        setup
            .rest
            .to_canonical(&setup.skeleton, pose, &mut scratch, &mut c);
        let mut compared = 0;
        for b in HumanBone::ALL {
            let (Some(q), true) = (got.rotations.get(b.name()), c.present[b.index()]) else {
                continue;
            };
            let e = Quat::from_array(*q).angle_between(c.local[b.index()]);
            assert!(e < 1e-3, "{b}: {e} rad");
            compared += 1;
        }
        assert!(compared > 40, "{compared} bones compared");
        // The raised arm is not the T-pose: the pose is not trivially identity.
        let arm = Quat::from_array(got.world_rotations["leftUpperArm"]);
        assert!(arm.angle_between(Quat::IDENTITY) > 0.3, "{arm}");
        assert!(Session::new().vmc_avatar_pose().is_err());
    }
}

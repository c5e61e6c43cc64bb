//! Pose initialisation (paper §3.3.1): the avatar's sacrum (hips joint) is
//! placed by Equation 2, `h_a = h_ac / h_uc · h_u` (avatar standing sacrum
//! height over performer standing sacrum height, times the performer's
//! current sacrum height), with the horizontal travel scaled by the same
//! ratio; the sacrum orientation is aligned with the performer's, the spine
//! twist transferred, the limbs pre-oriented from the root towards the
//! effectors and the head oriented — all from the captured local rotations
//! through the rest-pose normalised transfer ([`RestFrames`]), which makes a
//! local rotation mean the same anatomical motion on both rigs whatever
//! their rest poses and joint axes.
//!
//! This is also the whole `direct` baseline; the egocentric solver starts
//! its convergence loops from it.

use glam::Vec3;

use crate::skeleton::rest::{CanonicalPose, RestFrames, RestScratch};
use crate::skeleton::{Pose, Skeleton};

/// Equation 2: the avatar's sacrum height (metres above its ground) for a
/// performer sacrum at `performer_current_m`, given both standing sacrum
/// heights. Non-positive `performer_standing_m` is treated as 1 mm.
///
/// Identity: a performer standing (`current = standing`) puts the avatar
/// at its own standing height.
pub fn equation2(
    avatar_standing_m: f32,
    performer_standing_m: f32,
    performer_current_m: f32,
) -> f32 {
    avatar_standing_m / performer_standing_m.max(1e-3) * performer_current_m
}

/// The canonical sacrum position scaled by Equation 2's ratio, metres in
/// the canonical frame (facing +Z, above the ground): what the avatar's
/// hips should be given the performer's canonical hips position.
pub fn scaled_sacrum(canonical: &CanonicalPose, avatar_standing_m: f32) -> Vec3 {
    let k = equation2(avatar_standing_m, canonical.rest_hips_height, 1.0);
    canonical.hips_position * k
}

/// Writes the initial avatar pose for the performer pose `canonical`
/// (from [`RestFrames::to_canonical`] on the performer) into `out`, a pose
/// of `skeleton` with rest frames `rest`. Allocation-free.
///
/// The root translation realises Equation 2 on the hips joint (and the same
/// ratio on its horizontal travel); every mapped bone takes the performer's
/// normalised local rotation; unmapped joints keep their rest rotation.
pub fn initialise(
    skeleton: &Skeleton,
    rest: &RestFrames,
    canonical: &CanonicalPose,
    scratch: &mut RestScratch,
    out: &mut Pose,
) {
    rest.apply_canonical(skeleton, canonical, scratch, out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Morphology};
    use crate::skeleton::{map_humanoid, HumanBone};
    use glam::{Affine3A, Quat};

    #[test]
    fn equation2_scales_by_the_standing_ratio() {
        // h_a = h_ac/h_uc · h_u: a 0.9 m sacrum performer crouching to 0.6 m
        // drives a 1.2 m sacrum avatar to 1.2/0.9·0.6 = 0.8 m.
        assert!((equation2(1.2, 0.9, 0.6) - 0.8).abs() < 1e-6);
        assert!((equation2(0.5, 0.9, 0.9) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn initial_pose_puts_the_sacrum_at_equation2_and_copies_rotations() {
        let perf = generate(&Morphology::preset("performer").unwrap(), "performer")
            .unwrap()
            .avatar;
        let ogre = generate(&Morphology::preset("ogre").unwrap(), "ogre")
            .unwrap()
            .avatar;
        let pm = map_humanoid(&perf.skeleton, &perf.humanoid_hints, None).unwrap();
        let om = map_humanoid(&ogre.skeleton, &ogre.humanoid_hints, None).unwrap();
        let (pr, or) = (
            RestFrames::new(&perf.skeleton, &pm).unwrap(),
            RestFrames::new(&ogre.skeleton, &om).unwrap(),
        );
        // Performer crouches 20 cm, walks 0.5 m forward, bends the spine and turns.
        let mut pose = Pose::rest(&perf.skeleton);
        pose.root_translation += Vec3::new(0.1, -0.2, 0.5);
        let spine = pm.joint(HumanBone::Spine).unwrap();
        pose.local_rotations[spine] = Quat::from_rotation_x(0.4) * Quat::from_rotation_y(0.3);
        let mut canon = CanonicalPose::t_pose(1.0);
        let mut ps = RestScratch::new(perf.skeleton.len());
        pr.to_canonical(&perf.skeleton, &pose, &mut ps, &mut canon);
        let mut out = Pose::rest(&ogre.skeleton);
        let mut os = RestScratch::new(ogre.skeleton.len());
        initialise(&ogre.skeleton, &or, &canon, &mut os, &mut out);
        let mut w = vec![Affine3A::IDENTITY; ogre.skeleton.len()];
        ogre.skeleton.world_transforms(&out, &mut w);
        let hips = Vec3::from(w[om.joint(HumanBone::Hips).unwrap()].translation);
        // Generated rigs face +Z; heights are measured above each rig's
        // ground (its lowest rest joint), and the travel is scaled by the same ratio.
        let ground = ogre
            .skeleton
            .rest_positions()
            .iter()
            .map(|p| p.y)
            .fold(f32::INFINITY, f32::min);
        let k = or.rest_hips_height() / pr.rest_hips_height();
        let perf_hips = pr.rest_hips_height() - 0.2;
        assert!(
            (hips.y - ground - equation2(or.rest_hips_height(), pr.rest_hips_height(), perf_hips))
                .abs()
                < 1e-4,
            "{hips}"
        );
        assert!(
            (hips.x - 0.1 * k).abs() < 1e-4 && (hips.z - 0.5 * k).abs() < 1e-4,
            "{hips} k={k}"
        );
        // Identity rest rotations on both rigs: the spine's local rotation is copied.
        let q = out.local_rotations[om.joint(HumanBone::Spine).unwrap()];
        assert!(q.dot(pose.local_rotations[spine]).abs() > 1.0 - 1e-5);
    }
}

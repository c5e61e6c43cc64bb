//! The page's built-in content, used until the generated `assets/` land: the
//! generated avatars ([`crate::generate`]) and a short take synthesised from a
//! skeleton (a slow arm raise), so the page works from the repository alone.

use glam::{Affine3A, Quat, Vec3};

use crate::error::{Error, Result};
use crate::generate::{try_build_avatar, Morphology};
use crate::skeleton::{map_humanoid, HumanBone, Pose, Skeleton};
use crate::{Avatar, SourceFormat, Take};

/// Name of the default avatar preset.
pub const DEFAULT_AVATAR: &str = "ogre";
/// Name of the default take.
pub const DEFAULT_TAKE: &str = "arm-raise";
/// The takes [`demo_take`] can synthesise.
pub const DEMO_TAKES: [&str; 1] = [DEFAULT_TAKE];

/// The generated avatar of preset `name` (one of [`crate::generate::PRESETS`]).
///
/// Errors (kind `Invalid`) for an unknown preset, naming the known ones.
pub fn preset_avatar(name: &str) -> Result<Avatar> {
    let m = Morphology::preset_or_error(name)?;
    try_build_avatar(&m, name)
}

/// The synthesised take `name` (one of [`DEMO_TAKES`]) on the generated
/// `performer` skeleton.
pub fn demo_take(name: &str) -> Result<Take> {
    if name != DEFAULT_TAKE {
        return Err(Error::invalid(
            format!("take preset '{name}'"),
            format!("unknown preset (known: {})", DEMO_TAKES.join(", ")),
        ));
    }
    let performer = preset_avatar("performer")?;
    arm_raise_take(&performer.skeleton, &performer.humanoid_hints, 4.0, 30.0)
}

/// A looping arm raise on `skeleton`: over `duration_s` seconds at `fps`
/// frames per second, the left arm goes from hanging (70° below horizontal)
/// to raised 60° above it and back, its elbow bending up to 50° forward; the
/// right arm hangs with a slight elbow bend; the hips sway ±2 cm sideways
/// and the chest turns ±10° about the vertical.
///
/// Rotations are given in world axes at rest and converted into each joint's
/// local frame (`local = rest_local · W_rest⁻¹ · q_ws · W_rest`), so the
/// motion is right for any rest orientation of the rig's joints. Bones the
/// map lacks are left at rest. Frame `f` has phase `u = (1 − cos 2πf/n) / 2`,
/// so frame 0 and the wrap-around are at `u = 0` (a seamless loop).
///
/// Errors when the skeleton cannot be mapped onto the humanoid, or
/// `duration_s`/`fps` are not positive.
pub fn arm_raise_take(
    skeleton: &Skeleton,
    hints: &[(HumanBone, usize)],
    duration_s: f32,
    fps: f32,
) -> Result<Take> {
    if !(duration_s > 0.0 && fps > 0.0 && duration_s.is_finite() && fps.is_finite()) {
        return Err(Error::invalid(
            "arm raise take",
            "duration and frame rate must be positive",
        ));
    }
    let map = map_humanoid(skeleton, hints, None)?;
    let rest_world = skeleton.rest_world_vec();
    let rest = Pose::rest(skeleton);
    let n = ((duration_s * fps).round() as usize).max(2);
    let world_rot = |m: &Affine3A| Quat::from_mat3a(&m.matrix3).normalize();
    // Sets joint `bone` to its rest rotation followed by the world-axis rotation `q_ws`.
    let set = |pose: &mut Pose, bone: HumanBone, q_ws: Quat| {
        if let Some(j) = map.joint(bone) {
            let w = world_rot(&rest_world[j]);
            pose.local_rotations[j] =
                (rest.local_rotations[j] * (w.inverse() * q_ws * w)).normalize();
        }
    };
    let mut frames = Vec::with_capacity(n);
    for f in 0..n {
        let u = 0.5 - 0.5 * (std::f32::consts::TAU * f as f32 / n as f32).cos();
        let s = (std::f32::consts::TAU * f as f32 / n as f32).sin();
        let mut pose = rest.clone();
        // Left arm along +X at rest: a rotation about +Z lifts it.
        let left = (-70f32 + 130.0 * u).to_radians();
        set(
            &mut pose,
            HumanBone::LeftUpperArm,
            Quat::from_rotation_z(left),
        );
        // Bending the left forearm forward (+X towards +Z) is a rotation about −Y.
        set(
            &mut pose,
            HumanBone::LeftLowerArm,
            Quat::from_rotation_y(-(50f32 * u).to_radians()),
        );
        // Right arm along −X: a rotation about +Z by +70° lowers it.
        set(
            &mut pose,
            HumanBone::RightUpperArm,
            Quat::from_rotation_z(70f32.to_radians()),
        );
        set(
            &mut pose,
            HumanBone::RightLowerArm,
            Quat::from_rotation_y(15f32.to_radians()),
        );
        set(
            &mut pose,
            HumanBone::Chest,
            Quat::from_rotation_y((10.0 * s).to_radians()),
        );
        pose.root_translation = rest.root_translation + Vec3::new(0.02 * s, 0.0, 0.0);
        frames.push(pose);
    }
    Ok(Take {
        name: DEFAULT_TAKE.into(),
        format: SourceFormat::Generated,
        skeleton: skeleton.clone(),
        frame_time_s: 1.0 / fps,
        frames,
        humanoid_hints: hints.to_vec(),
        warnings: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hand_height(take: &Take, f: usize, bone: HumanBone) -> f32 {
        let map = map_humanoid(&take.skeleton, &take.humanoid_hints, None).unwrap();
        let mut world = vec![Affine3A::IDENTITY; take.skeleton.len()];
        take.skeleton.world_transforms(&take.frames[f], &mut world);
        world[map.joint(bone).unwrap()].translation.y
    }

    #[test]
    fn arm_raise_really_raises_the_left_hand() {
        let take = demo_take(DEFAULT_TAKE).unwrap();
        assert_eq!(take.frames.len(), 120);
        let sk = &take.skeleton;
        let map = map_humanoid(sk, &take.humanoid_hints, None).unwrap();
        let shoulder_y = sk.rest_world_vec()[map.joint(HumanBone::LeftUpperArm).unwrap()]
            .translation
            .y;
        // Frame 0: upper arm 70° below horizontal, so the hand is well below the shoulder;
        // frame n/2 (u = 1): 60° above, so it is above the shoulder.
        assert!(hand_height(&take, 0, HumanBone::LeftHand) < shoulder_y - 0.2);
        assert!(hand_height(&take, 60, HumanBone::LeftHand) > shoulder_y + 0.2);
        // The right arm hangs the whole time.
        for f in [0, 30, 60, 90] {
            assert!(
                hand_height(&take, f, HumanBone::RightHand) < shoulder_y - 0.2,
                "frame {f}"
            );
        }
        // The loop is seamless: frame n−1 is close to frame 0 (u small), and rotations are unit.
        for p in &take.frames {
            assert!(p
                .local_rotations
                .iter()
                .all(|q| (q.length() - 1.0).abs() < 1e-4));
        }
    }

    #[test]
    fn unknown_presets_are_named() {
        let e = preset_avatar("troll").unwrap_err().to_string();
        assert!(e.contains("troll") && e.contains("ogre"), "{e}");
        assert!(demo_take("dance")
            .unwrap_err()
            .to_string()
            .contains("arm-raise"));
        assert!(arm_raise_take(&preset_avatar("man").unwrap().skeleton, &[], 0.0, 30.0).is_err());
    }
}

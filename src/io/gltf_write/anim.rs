//! Animation helpers shared by the GLB and VRMA writers: input checks that
//! name the joint and frame, keyframe times, quaternion clean-up.

use glam::Quat;
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::skeleton::{Pose, Skeleton};

/// Checks a motion before writing: at least one frame, a finite positive
/// frame time, one rotation per joint in every frame, every rotation finite
/// and of non-zero length, every root translation finite.
///
/// `what` names the motion in error contexts (e.g. `animation 'walk'`); a
/// failure's context is `"{what} frame {f}"` and its message names the joint.
pub(crate) fn check_frames(
    what: &str,
    skeleton: &Skeleton,
    frame_time_s: f32,
    frames: &[Pose],
) -> Result<()> {
    if frames.is_empty() {
        return Err(Error::invalid(
            what,
            "has no frames (a glTF animation needs at least one keyframe)",
        ));
    }
    if !(frame_time_s.is_finite() && frame_time_s > 0.0) {
        return Err(Error::invalid(
            what,
            format!("frame time {frame_time_s} s is not a positive finite number"),
        ));
    }
    let n = skeleton.len();
    for (f, pose) in frames.iter().enumerate() {
        let ctx = || format!("{what} frame {f}");
        if pose.local_rotations.len() != n {
            return Err(Error::invalid(
                ctx(),
                format!(
                    "{} rotations for a skeleton of {n} joints",
                    pose.local_rotations.len()
                ),
            ));
        }
        for (j, q) in pose.local_rotations.iter().enumerate() {
            if !q.is_finite() {
                return Err(Error::invalid(
                    ctx(),
                    format!(
                        "joint {j} '{}': rotation is not finite (NaN or infinite)",
                        skeleton.names[j]
                    ),
                ));
            }
            if q.length_squared() < 1e-12 {
                return Err(Error::invalid(
                    ctx(),
                    format!(
                        "joint {j} '{}': rotation has zero length",
                        skeleton.names[j]
                    ),
                ));
            }
        }
        if !pose.root_translation.is_finite() {
            return Err(Error::invalid(
                ctx(),
                format!(
                    "joint 0 '{}': root translation is not finite (NaN or infinite)",
                    skeleton.names[0]
                ),
            ));
        }
    }
    Ok(())
}

/// Keyframe times `f · frame_time_s` for `count` frames, seconds (computed in
/// f64 so long takes do not accumulate rounding).
pub(crate) fn frame_times(count: usize, frame_time_s: f32) -> Vec<f32> {
    (0..count)
        .map(|f| (f as f64 * frame_time_s as f64) as f32)
        .collect()
}

/// Normalises each quaternion and flips its sign where needed so that
/// consecutive keys lie in the same hemisphere (`q` and `−q` are the same
/// rotation; this keeps LINEAR interpolation on the short arc).
///
/// Precondition: every input is finite with non-zero length.
pub(crate) fn continuous_unit(quats: impl IntoIterator<Item = Quat>) -> Vec<Quat> {
    let mut out: Vec<Quat> = Vec::new();
    for q in quats {
        let mut q = q.normalize();
        if let Some(prev) = out.last() {
            if prev.dot(q) < 0.0 {
                q = -q;
            }
        }
        out.push(q);
    }
    out
}

/// Whether two unit rotations are the same within about 1e-6 rad
/// (`|q·r| ≥ 1 − 1e-13` in f64, since `1 − |q·r| ≈ θ²/8`).
pub(crate) fn same_rotation(q: Quat, r: Quat) -> bool {
    // In f64 with the norms divided out: an f32 `normalize` alone leaves
    // |q|² off 1 by ~1e-7, far above the threshold.
    let a = glam::DVec4::from(q.to_array().map(f64::from));
    let b = glam::DVec4::from(r.to_array().map(f64::from));
    let d = a.dot(b).abs() / (a.length() * b.length());
    d >= 1.0 - 1e-13
}

/// Adds a LINEAR sampler reading `input`/`output` and a channel driving
/// `path` (`"rotation"`, `"translation"`) of `node`.
pub(crate) fn push_channel(
    samplers: &mut Vec<Value>,
    channels: &mut Vec<Value>,
    input: usize,
    output: usize,
    node: usize,
    path: &str,
) {
    samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
    channels
        .push(json!({ "sampler": samplers.len() - 1, "target": { "node": node, "path": path } }));
}

/// A node's TRS as glTF JSON (`rotation` normalised; `scale` only when not 1).
pub(crate) fn node_trs(t: &crate::skeleton::Transform) -> Value {
    let mut v = json!({
        "translation": t.translation.to_array(),
        "rotation": t.rotation.normalize().to_array(),
    });
    if t.scale != glam::Vec3::ONE {
        v["scale"] = json!(t.scale.to_array());
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuity_flips_opposite_hemisphere_keys() {
        // q and -q are the same rotation; the second key must come back as +q.
        let q = Quat::from_rotation_y(0.3);
        let out = continuous_unit([q, -q, q * 2.0]);
        assert!(out[1].abs_diff_eq(q, 1e-7) && out[2].abs_diff_eq(q, 1e-7));
    }

    #[test]
    fn same_rotation_threshold() {
        // 1e-7 rad apart counts as the same; 1e-5 rad does not (1 - cos(θ/2) ≈ θ²/8 = 1.25e-11 > 1e-13).
        let q = Quat::from_rotation_x(0.5);
        assert!(same_rotation(q, -Quat::from_rotation_x(0.5 + 1e-7)));
        assert!(!same_rotation(q, Quat::from_rotation_x(0.5 + 1e-5)));
    }

    #[test]
    fn frame_times_are_multiples_of_the_frame_time() {
        assert_eq!(frame_times(3, 0.5), vec![0.0, 0.5, 1.0]);
    }
}

//! The `walk` take: four steps forward (+Z) and a stop, feet planted flat
//! on the floor while in stance (exactly fixed: no sliding), swing feet on
//! a 5 cm arc, the pelvis following the feet with a lateral weight shift,
//! arms swinging opposite to the legs.

use std::f32::consts::PI;

use glam::{Quat, Vec3};

use super::pose::{add_secondary, j, place_chain, relaxed, sided, smooth};
use crate::generate::GeneratedBody;
use crate::skeleton::{HumanBone, Pose, Side};

/// Rest before the first step, seconds.
pub const REST_S: f32 = 0.5;
/// Duration of one step, seconds.
pub const STEP_S: f32 = 0.6;
/// Forward distance gained per step (half a stride), metres.
pub const STEP_M: f32 = 0.32;
/// Swing foot clearance at mid-swing, metres.
pub const ARC_M: f32 = 0.05;
/// Steps: which foot moves and its new forward offset (metres from the start).
const STEPS: [(Side, f32); 4] = [
    (Side::Left, STEP_M),
    (Side::Right, 2.0 * STEP_M),
    (Side::Left, 3.0 * STEP_M),
    (Side::Right, 3.0 * STEP_M),
];

/// Forward offset and height of each foot at `t` (left, right).
fn feet(t: f32) -> [(f32, f32); 2] {
    let mut z = [0.0f32, 0.0];
    let mut y = [0.0f32, 0.0];
    for (k, (side, to)) in STEPS.iter().enumerate() {
        let i = if *side == Side::Left { 0 } else { 1 };
        let start = REST_S + k as f32 * STEP_S;
        // The swing takes the middle 80 % of the step; both feet are down otherwise.
        let u = ((t - start - 0.1 * STEP_S) / (0.8 * STEP_S)).clamp(0.0, 1.0);
        if t >= start {
            let from = z[i];
            z[i] = from + (to - from) * smooth(u);
            y[i] = if u > 0.0 && u < 1.0 {
                ARC_M * (PI * u).sin()
            } else {
                0.0
            };
        }
    }
    [(z[0], y[0]), (z[1], y[1])]
}

/// Total duration of the walk take, seconds.
pub fn duration_s() -> f32 {
    2.0 * REST_S + STEPS.len() as f32 * STEP_S
}

/// The walking phase (first, last frame) used as the take's "hold".
pub fn walking_frames(frame_time_s: f32) -> (usize, usize) {
    (
        (REST_S / frame_time_s).ceil() as usize,
        ((REST_S + STEPS.len() as f32 * STEP_S) / frame_time_s).floor() as usize,
    )
}

/// The poses of the walk at `frame_time_s`.
pub fn run(body: &GeneratedBody, frame_time_s: f32) -> Vec<Pose> {
    let n = (duration_s() / frame_time_s).round() as usize;
    let (first, last) = walking_frames(frame_time_s);
    (0..n)
        .map(|f| {
            let t = f as f32 * frame_time_s;
            let ft = feet(t);
            let mut p = relaxed(body);
            // Pelvis: midway between the feet, lowered a little while walking,
            // shifted over the stance foot.
            let walking = smooth((f as f32 - first as f32) / 20.0)
                * (1.0 - smooth((f as f32 - last as f32 + 20.0) / 20.0));
            let mid = 0.5 * (ft[0].0 + ft[1].0);
            let shift = -0.025 * (PI * (t - REST_S) / STEP_S).sin() * walking;
            p.root_translation += Vec3::new(shift, -0.03 * walking, mid);
            add_secondary(&mut p, t, 0.5);
            // Arms swing opposite to the legs.
            let swing = 0.25 * (ft[1].0 - ft[0].0) / STEP_M;
            for side in [Side::Left, Side::Right] {
                let s = if side == Side::Left { swing } else { -swing };
                let ua = j(sided(HumanBone::LeftUpperArm, side));
                p.local_rotations[ua] =
                    (Quat::from_rotation_x(-s) * p.local_rotations[ua]).normalize();
            }
            for (i, side) in [Side::Left, Side::Right].into_iter().enumerate() {
                let bones = [
                    sided(HumanBone::LeftUpperLeg, side),
                    sided(HumanBone::LeftLowerLeg, side),
                    sided(HumanBone::LeftFoot, side),
                ];
                let ankle = body.layout.joint(bones[2]) + Vec3::new(0.0, ft[i].1, ft[i].0);
                let knee = body.layout.joint(bones[1]) + Vec3::new(0.0, 0.0, ft[i].0 + 1.0);
                place_chain(body, &mut p, bones, ankle, knee, Some(Quat::IDENTITY));
                p.local_rotations[j(sided(HumanBone::LeftToes, side))] = Quat::IDENTITY;
            }
            p
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feet_end_side_by_side_and_stance_feet_do_not_move() {
        // After the four steps both feet are 3 steps forward, on the floor.
        let end = feet(duration_s());
        for (z, y) in end {
            assert!((z - 3.0 * STEP_M).abs() < 1e-6 && y == 0.0, "{end:?}");
        }
        // During the first step the right foot is in stance: exactly fixed.
        for k in 0..10 {
            let t = REST_S + k as f32 * STEP_S / 10.0;
            assert_eq!(feet(t)[1], (0.0, 0.0));
        }
        // Mid-swing of the first step: the left foot is half-way, ARC_M up.
        let mid = feet(REST_S + 0.5 * STEP_S)[0];
        assert!((mid.0 - 0.5 * STEP_M).abs() < 1e-5 && (mid.1 - ARC_M).abs() < 1e-5);
    }
}

//! Reach takes: rest → reach → hold → release → rest, one or two hands
//! placed by two-bone IK, with the contact corrected on the skinned mesh.

use std::f32::consts::PI;

use glam::Vec3;

use super::measure::{lowest_vertex, region_gap, RegionIndex, Skinner};
use super::pose::{
    add_secondary, blend_hand_shape, fk, j, place_arm, plant_feet, relaxed, rot, sided, smooth,
    HandShape,
};
use crate::error::Result;
use crate::generate::{GeneratedBody, Region};
use crate::skeleton::{HumanBone, Pose, Side};

/// What a hand aims at.
#[derive(Clone, Copy, Debug)]
pub enum Aim {
    /// A vertex of `region`: the one nearest `centroid + pick` in the bind pose.
    Surface(Region, Vec3),
    /// A point given in the bind pose that moves with the upper chest, with
    /// the surface normal it stands for (world, bind).
    Free(Vec3, Vec3),
    /// The floor at `(x, z)` in the bind pose moved with the hips horizontally.
    Floor(f32, f32),
}

/// One hand's goal in a reach take.
#[derive(Clone, Copy, Debug)]
pub struct HandGoal {
    /// Which hand.
    pub side: Side,
    /// Hand shape at the hold.
    pub shape: HandShape,
    /// Effector region (on this hand) and its pick offset (bind pose).
    pub effector: (Region, Vec3),
    /// Target.
    pub aim: Aim,
    /// Finger direction at the hold, world.
    pub fingers_ws: Vec3,
    /// Palmar direction at the hold; `None`: against the target normal.
    pub palm_ws: Option<Vec3>,
    /// Pole of the elbow relative to the shoulder, world.
    pub pole_rel: Vec3,
    /// Outward bulge of the reach path along the target normal, metres.
    pub bulge_m: f32,
    /// Extra bulge of the reach path (world, metres at mid-reach), e.g. to
    /// go around the body.
    pub bulge_ws: Vec3,
    /// Signed gap to hold against the aim's region (or floor), metres;
    /// `None`: no correction (free aim).
    pub gap_m: Option<f32>,
    /// Tangential oscillation during the hold: (amplitude vector world, Hz).
    pub jiggle: (Vec3, f32),
    /// Damped hold correction: after the offset is solved at the start of
    /// the hold, each hold frame measures the gap once and moves the offset
    /// by half the error, at most [`DAMPED_STEP_M`] per frame, so the hand
    /// cannot jump on a curved target where the signed gap is discontinuous
    /// (the knee). `false`: iterate to convergence every frame.
    pub damped_hold: bool,
    /// Elbow swivel against a collision of this arm: `(own region, other
    /// region, wanted signed gap m, swivel direction ±1)`. In every frame
    /// past the rest, when the measured signed gap of the two regions is
    /// below the wanted one, the elbow pole is turned about the
    /// shoulder–wrist axis (the wrist and the hand stay put) by the
    /// smallest angle in that direction (at most [`MAX_SWIVEL_RAD`]) that
    /// gives the wanted gap: a 1-D search on the skinned mesh. `None`: no swivel.
    pub clear: Option<(Region, Region, f32, f32)>,
    /// Offset of the pre-contact point from the contact point, world
    /// metres: the hand gets there first, then moves straight in. `None`:
    /// [`APPROACH_M`] out along the target normal. For a hand that slides
    /// in between an arm and the chest from the front (a tucked hand).
    pub approach_ws: Option<Vec3>,
    /// Elbow pole (relative to the shoulder, world) at rest, blended into
    /// [`HandGoal::pole_rel`] over the reach (and back over the release),
    /// so the elbow plane never turns through the shoulder–wrist line on
    /// the way (an elbow flip). `None`: `pole_rel` throughout.
    pub pole_rest_rel: Option<Vec3>,
}

/// Largest elbow swivel of [`HandGoal::clear`], radians.
pub const MAX_SWIVEL_RAD: f32 = 1.2;

/// Largest change of a damped hold offset per frame, metres (0.3 mm at 90 Hz
/// is 27 mm/s: enough to follow breathing and sway, far below a jump).
pub const DAMPED_STEP_M: f32 = 0.0003;

/// Whole-body motion of a reach take, scaled by the phase (0 at rest, 1 in
/// the hold); the feet stay planted (leg IK).
#[derive(Clone, Copy, Debug, Default)]
pub struct BodyMotion {
    /// Hips lowered by this much, metres.
    pub crouch_m: f32,
    /// Hips moved back by this much, metres.
    pub back_m: f32,
    /// Forward lean spread over spine, chest and upper chest, radians.
    pub lean_rad: f32,
    /// Forward bend at the hip joints (the whole trunk pivots on the
    /// pelvis; the planted legs follow by IK), radians.
    pub hinge_rad: f32,
}

/// The thumb pad of `side` onto a point of another digit of the same hand
/// (finger IK on the thumb), after the arm goals.
#[derive(Clone, Copy, Debug)]
pub struct PinchGoal {
    /// Which hand.
    pub side: Side,
    /// Target region (a finger segment of the same hand) and its pick offset.
    pub target: (Region, Vec3),
    /// Signed gap to hold, metres.
    pub gap_m: f32,
}

/// Timeline of a reach take, seconds.
#[derive(Clone, Copy, Debug)]
pub struct Timeline {
    /// Rest before the reach.
    pub rest_s: f32,
    /// Reach duration.
    pub reach_s: f32,
    /// Hold duration.
    pub hold_s: f32,
    /// Release duration.
    pub release_s: f32,
    /// Rest after.
    pub after_s: f32,
}

impl Timeline {
    /// The default: 0.3 / 0.9 / 1.4 / 0.9 / 0.3 s.
    pub const DEFAULT: Timeline = Timeline {
        rest_s: 0.3,
        reach_s: 0.9,
        hold_s: 1.4,
        release_s: 0.9,
        after_s: 0.3,
    };

    /// Total duration.
    pub fn total_s(&self) -> f32 {
        self.rest_s + self.reach_s + self.hold_s + self.release_s + self.after_s
    }

    /// Phase at `t`: 0 at rest, 1 during the hold (smoothstep in between).
    pub fn phase(&self, t: f32) -> f32 {
        let a = self.rest_s;
        let b = a + self.reach_s;
        let c = b + self.hold_s;
        if t < b {
            smooth((t - a) / self.reach_s)
        } else if t <= c {
            1.0
        } else {
            1.0 - smooth((t - c) / self.release_s)
        }
    }

    /// Whether `t` is in the hold.
    pub fn in_hold(&self, t: f32) -> bool {
        let b = self.rest_s + self.reach_s;
        t >= b && t <= b + self.hold_s
    }
}

/// Bind-pose vertex of `region` nearest `centroid + pick`.
pub fn pick_vertex(body: &GeneratedBody, index: &RegionIndex, region: Region, pick: Vec3) -> u32 {
    let c = body.region_centroid(region).unwrap_or(Vec3::ZERO) + pick;
    let pos = &body.mesh().positions;
    *index.vertices[region.code() as usize]
        .iter()
        .min_by(|a, b| {
            pos[**a as usize]
                .distance_squared(c)
                .total_cmp(&pos[**b as usize].distance_squared(c))
        })
        .expect("every region has vertices")
}

/// Rigid world position and normal of bind vertex `v` under `w` (its segment bone).
fn vertex_ws(
    body: &GeneratedBody,
    w: &[glam::Affine3A],
    inv: &[glam::Affine3A],
    v: u32,
) -> (Vec3, Vec3) {
    let b = j(body.vertex_bone[v as usize]);
    let m = w[b] * inv[b];
    let p = m.transform_point3(body.mesh().positions[v as usize]);
    let n = rot(&w[b]) * body.mesh().normals[v as usize];
    (p, n.normalize_or_zero())
}

/// Fade-in and fade-out of a hold's jiggle, seconds.
const JIGGLE_FADE_S: f32 = 0.2;

/// Distance of the pre-contact point from the target along its normal, metres.
pub const APPROACH_M: f32 = 0.08;

struct GoalState {
    eff_vertex: u32,
    aim_vertex: Option<u32>,
    offset_m: f32,
    swivel_rad: f32,
}

/// Runs a reach script: one pose per frame at `frame_time_s`. `passes`
/// (≥ 1) is how often the goals are placed in each frame: more than one
/// when hands aim at each other's arms (arms crossed), so each aim is read
/// after the other arm has moved; the gap is corrected from the second pass on.
#[allow(clippy::too_many_arguments)]
pub fn run(
    body: &GeneratedBody,
    index: &RegionIndex,
    goals: &[HandGoal],
    pinch: Option<&PinchGoal>,
    motion: &BodyMotion,
    tl: &Timeline,
    frame_time_s: f32,
    passes: usize,
) -> Result<Vec<Pose>> {
    let inv = crate::geometry::inverse_rest_world(&body.avatar.skeleton);
    let mut skinner = Skinner::new(body);
    let mut states: Vec<GoalState> = goals
        .iter()
        .map(|g| GoalState {
            eff_vertex: pick_vertex(body, index, g.effector.0, g.effector.1),
            aim_vertex: match g.aim {
                Aim::Surface(r, pick) => Some(pick_vertex(body, index, r, pick)),
                _ => None,
            },
            offset_m: g.gap_m.unwrap_or(0.0),
            swivel_rad: 0.0,
        })
        .collect();
    let mut pinch_offset = pinch.map_or(0.0, |g| g.gap_m);
    let n = (tl.total_s() / frame_time_s).round() as usize;
    // Calibrate the offsets at the start of the hold so the reach already
    // uses them, then run the frames in order (the offsets carry over).
    let hold_start = tl.rest_s + tl.reach_s;
    let hold_frame = (hold_start / frame_time_s).ceil();
    let ctx = FrameCtx {
        body,
        index,
        inv: &inv,
        goals,
        pinch,
        motion,
        tl,
        passes: passes.max(1),
    };
    frame(
        &ctx,
        &mut skinner,
        &mut states,
        &mut pinch_offset,
        hold_frame * frame_time_s,
        12,
        true,
    )?;
    let mut out = Vec::with_capacity(n);
    for f in 0..n {
        let t = f as f32 * frame_time_s;
        out.push(frame(
            &ctx,
            &mut skinner,
            &mut states,
            &mut pinch_offset,
            t,
            6,
            false,
        )?);
    }
    Ok(out)
}

struct FrameCtx<'a> {
    body: &'a GeneratedBody,
    index: &'a RegionIndex,
    inv: &'a [glam::Affine3A],
    goals: &'a [HandGoal],
    pinch: Option<&'a PinchGoal>,
    motion: &'a BodyMotion,
    tl: &'a Timeline,
    passes: usize,
}

/// One frame at `t`. `calibrate`: the solve before the run (damped goals
/// iterate fully there).
fn frame(
    c: &FrameCtx,
    skinner: &mut Skinner,
    states: &mut [GoalState],
    pinch_offset: &mut f32,
    t: f32,
    max_iter: usize,
    calibrate: bool,
) -> Result<Pose> {
    let FrameCtx {
        body,
        index,
        inv,
        goals,
        pinch,
        motion,
        tl,
        passes,
    } = *c;
    let s = tl.phase(t);
    let mut p = relaxed(body);
    // The body reaches its posture with the hand orientation (s1), before
    // the final approach along the normal.
    let sb = (s / 0.65).min(1.0);
    p.root_translation += Vec3::new(0.0, -motion.crouch_m, -motion.back_m) * sb;
    for b in [HumanBone::Spine, HumanBone::Chest, HumanBone::UpperChest] {
        p.local_rotations[j(b)] = glam::Quat::from_rotation_x(motion.lean_rad * sb / 3.0);
    }
    p.local_rotations[j(HumanBone::Neck)] =
        glam::Quat::from_rotation_x(-(motion.lean_rad + motion.hinge_rad) * sb * 0.4);
    if motion.hinge_rad != 0.0 {
        let h = j(HumanBone::Hips);
        p.local_rotations[h] =
            (glam::Quat::from_rotation_x(motion.hinge_rad * sb) * p.local_rotations[h]).normalize();
    }
    add_secondary(&mut p, t, 1.0);
    plant_feet(body, &mut p);
    // The effector's rest placement of each goal, from the first pass.
    let mut starts: Vec<Option<(Vec3, Vec3, glam::Quat)>> = vec![None; goals.len()];
    for pass in 0..passes {
        for ((g, st), start) in goals.iter().zip(states.iter_mut()).zip(starts.iter_mut()) {
            blend_hand_shape(&mut p, g.side, HandShape::Relaxed, g.shape, s);
            let w = fk(body, &p);
            let hand = j(sided(HumanBone::LeftHand, g.side));
            let (eff0, offset_hand, r0) = *start.get_or_insert_with(|| {
                let (eff0, _) = vertex_ws(body, &w, inv, st.eff_vertex);
                (
                    eff0,
                    w[hand].inverse().transform_point3(eff0),
                    rot(&w[hand]),
                )
            });
            let correct = passes == 1 || pass >= 1;
            let shoulder = Vec3::from(w[j(sided(HumanBone::LeftUpperArm, g.side))].translation);
            let (aim, normal) = match g.aim {
                Aim::Surface(..) => vertex_ws(
                    body,
                    &w,
                    inv,
                    st.aim_vertex.expect("surface aims have a vertex"),
                ),
                Aim::Free(pt, nrm) => {
                    let c = j(HumanBone::UpperChest);
                    let m = w[c] * inv[c];
                    (m.transform_point3(pt), (rot(&w[c]) * nrm).normalize())
                }
                Aim::Floor(x, z) => {
                    let h = Vec3::from(w[j(HumanBone::Hips)].translation);
                    let h0 = body.layout.joint(HumanBone::Hips);
                    (Vec3::new(x + h.x - h0.x, 0.0, z + h.z - h0.z), Vec3::Y)
                }
            };
            let r1 = super::pose::hand_rotation(g.side, g.fingers_ws, g.palm_ws.unwrap_or(-normal));
            // Two stages: to a pre-contact point `APPROACH_M` out along the
            // normal (s ≤ 0.65, orientation reached there), then straight in
            // along the normal, so the hand never comes at the surface from inside.
            let s1 = (s / 0.65).min(1.0);
            let s2 = ((s - 0.65) / 0.35).max(0.0);
            let rs = r0.slerp(r1, s1);
            let hold = tl.in_hold(t);
            let jig = if hold {
                // Faded in and out over 0.2 s so the hand does not jump
                // where the hold ends in mid-swing.
                let u = t - tl.rest_s - tl.reach_s;
                let fade = smooth(u.min(tl.hold_s - u) / JIGGLE_FADE_S);
                g.jiggle.0 * (2.0 * PI * g.jiggle.1 * u).sin() * fade
            } else {
                Vec3::ZERO
            };
            let place_sw = |p: &mut Pose, off: f32, sw: f32| {
                let p1 = aim + normal * off + jig;
                let approach = g.approach_ws.unwrap_or(normal * APPROACH_M);
                let pre = p1 + approach;
                let ps = eff0.lerp(pre, s1) + (normal * g.bulge_m + g.bulge_ws) * (PI * s1).sin()
                    - approach * s2;
                let wrist = ps - rs * offset_hand;
                let axis = (wrist - shoulder).normalize_or_zero();
                let pole_rel = g
                    .pole_rest_rel
                    .map_or(g.pole_rel, |r| r.lerp(g.pole_rel, s1));
                let pole = glam::Quat::from_axis_angle(axis, sw) * pole_rel;
                place_arm(body, p, g.side, wrist, shoulder + pole, rs)
            };
            let sw = st.swivel_rad;
            let place = |p: &mut Pose, off: f32| place_sw(p, off, sw);
            let base = p.clone();
            place(&mut p, st.offset_m);
            // In the hold the gap is driven to `want`; just before and after it
            // (s ≥ 0.95) it is only pushed out when closer than `want`, so the
            // approach and release never penetrate. The best offset seen is kept
            // when the iteration does not converge (curved surfaces can make the
            // signed gap jump between touching and penetrating points).
            let near = s >= 0.95 && !matches!(g.aim, Aim::Free(..));
            // With several passes the first one only moves the arms near their
            // goals; the later ones correct (each correction of one arm moves
            // the other's aim a little less).
            let measure = |skinner: &mut Skinner, p: &Pose, want: f32| -> Result<f32> {
                let posed = skinner.pose(body, p)?;
                Ok(match g.aim {
                    Aim::Floor(..) => lowest_vertex(index, g.effector.0, &posed.positions_ws)
                        .map_or(0.0, |(_, y)| y),
                    Aim::Surface(r, _) => region_gap(index, g.effector.0, r, &posed.positions_ws)
                        .map_or(0.0, |x| x.signed_m()),
                    Aim::Free(..) => want,
                })
            };
            'correct: {
                let (true, true, Some(want)) = (correct, hold || near, g.gap_m) else {
                    break 'correct;
                };
                if g.damped_hold && hold && !calibrate {
                    let err = measure(skinner, &p, want)? - want;
                    if err.abs() >= 0.0004 {
                        st.offset_m -= (0.5 * err).clamp(-DAMPED_STEP_M, DAMPED_STEP_M);
                        p = base.clone();
                        place(&mut p, st.offset_m);
                    }
                    break 'correct;
                }
                let mut best = (f32::INFINITY, st.offset_m);
                for it in 0..=max_iter {
                    let err = measure(skinner, &p, want)? - want;
                    if !hold && err >= 0.0 {
                        break;
                    }
                    if err.abs() < best.0 {
                        best = (err.abs(), st.offset_m);
                    }
                    if err.abs() < 0.0004 {
                        break;
                    }
                    st.offset_m = if it == max_iter {
                        best.1
                    } else {
                        st.offset_m - err
                    };
                    p = base.clone();
                    place(&mut p, st.offset_m);
                }
            }
            if let (Some((ra, rb, want, dir)), true) = (g.clear, correct && s > 0.0) {
                let mut gap_at =
                    |p: &mut Pose, sw: f32| -> Result<f32> {
                        *p = base.clone();
                        place_sw(p, st.offset_m, sw);
                        let posed = skinner.pose(body, p)?;
                        Ok(region_gap(index, ra, rb, &posed.positions_ws)
                            .map_or(0.0, |x| x.signed_m()))
                    };
                let prev = st.swivel_rad;
                st.swivel_rad = swivel_search(&mut p, &mut gap_at, want, dir, prev)?;
            }
        }
    }
    if let Some(g) = pinch {
        place_thumb(
            body,
            index,
            inv,
            skinner,
            g,
            &mut p,
            pinch_offset,
            s,
            tl.in_hold(t),
            max_iter,
        )?;
    }
    Ok(p)
}

/// Step of the scan of [`swivel_search`], radians.
const SWIVEL_STEP_RAD: f32 = 0.06;
/// Resolution of the bisection of [`swivel_search`], radians.
const SWIVEL_TOL_RAD: f32 = 0.008;

/// The smallest swivel magnitude `a` in `[0, MAX_SWIVEL_RAD]` with
/// `gap_at(a · dir) ≥ want`, searched from `prev` (the previous frame's
/// swivel, so a frame costs a few evaluations): a scan in steps of
/// [`SWIVEL_STEP_RAD`] down (while the gap holds) or up (until it does),
/// then bisection to [`SWIVEL_TOL_RAD`]. Leaves `p` posed with the result
/// and returns `a · dir`; when no angle reaches `want`, the largest angle.
fn swivel_search(
    p: &mut Pose,
    gap_at: &mut dyn FnMut(&mut Pose, f32) -> Result<f32>,
    want: f32,
    dir: f32,
    prev: f32,
) -> Result<f32> {
    let mut ok = |p: &mut Pose, a: f32| -> Result<bool> { Ok(gap_at(p, a * dir)? >= want) };
    let start = (prev * dir).clamp(0.0, MAX_SWIVEL_RAD);
    // Bracket: `lo` fails (or is 0), `hi` holds.
    let (mut lo, mut hi);
    if ok(p, start)? {
        hi = start;
        lo = start;
        loop {
            if lo <= 0.0 {
                break;
            }
            let a = (lo - SWIVEL_STEP_RAD).max(0.0);
            if ok(p, a)? {
                hi = a;
                lo = a;
            } else {
                lo = a;
                break;
            }
        }
        if hi == 0.0 {
            ok(p, 0.0)?;
            return Ok(0.0);
        }
    } else {
        lo = start;
        hi = f32::NAN;
        while lo < MAX_SWIVEL_RAD {
            let a = (lo + SWIVEL_STEP_RAD).min(MAX_SWIVEL_RAD);
            if ok(p, a)? {
                hi = a;
                break;
            }
            lo = a;
        }
        if hi.is_nan() {
            return Ok(MAX_SWIVEL_RAD * dir);
        }
    }
    while hi - lo > SWIVEL_TOL_RAD {
        let m = 0.5 * (lo + hi);
        if ok(p, m)? {
            hi = m;
        } else {
            lo = m;
        }
    }
    ok(p, hi)?;
    Ok(hi * dir)
}

#[allow(clippy::too_many_arguments)]
fn place_thumb(
    body: &GeneratedBody,
    index: &RegionIndex,
    inv: &[glam::Affine3A],
    skinner: &mut Skinner,
    g: &PinchGoal,
    p: &mut Pose,
    offset_m: &mut f32,
    s: f32,
    hold: bool,
    max_iter: usize,
) -> Result<()> {
    use crate::geometry::{solve_finger, FingerChain, FingerLimits, DIP_PER_PIP};
    use crate::skeleton::Digit;
    let w = fk(body, p);
    let side = g.side;
    let hand = j(sided(HumanBone::LeftHand, side));
    let bones = [0, 1, 2].map(|k| j(HumanBone::finger_bone(side, Digit::Thumb, k)));
    let base = w[hand]
        * glam::Affine3A::from_translation(body.avatar.skeleton.rest_local[bones[0]].translation);
    let r = crate::generate::skeleton::digit_direction(side, Digit::Thumb);
    let n = (-Vec3::Y - r * (-Vec3::Y).dot(r)).normalize();
    let chain = FingerChain {
        segment_lengths_m: body.layout.digit_segments_m[0],
        flexion_axis_bs: r.cross(n),
        rest_direction_bs: r,
        dip_per_pip: DIP_PER_PIP,
    };
    let target_vertex = pick_vertex(body, index, g.target.0, g.target.1);
    let (tp, tn) = vertex_ws(body, &w, inv, target_vertex);
    let radius = body.morphology.finger_radius_m[0];
    let start = [bones[0], bones[1], bones[2]].map(|b| p.local_rotations[b]);
    let place = |p: &mut Pose, off: f32| {
        let sol = solve_finger(
            &base,
            &chain,
            &FingerLimits::thumb(),
            tp + tn * (off + radius),
        );
        let rots = sol.pose_local_rotations([glam::Quat::IDENTITY; 3]);
        for k in 0..3 {
            p.local_rotations[bones[k]] = start[k].slerp(rots[k], s).normalize();
        }
    };
    place(p, *offset_m);
    if hold {
        let thumb = Region::finger_segment(side, Digit::Thumb, 2);
        for _ in 0..max_iter {
            let posed = skinner.pose(body, p)?;
            let gap = region_gap(index, thumb, g.target.0, &posed.positions_ws)
                .map_or(0.0, |x| x.signed_m());
            let err = gap - g.gap_m;
            if err.abs() < 0.0004 {
                break;
            }
            // Clamped: an unreachable target must not run away.
            *offset_m = (*offset_m - err).clamp(-0.01, 0.02);
            place(p, *offset_m);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timeline_phase_closed_form() {
        let tl = Timeline::DEFAULT;
        // 0.3 s rest, 0.9 s reach: at 0.75 s the reach is half done, and
        // smoothstep(½) = ½; the hold lasts 1.4 s at phase 1.
        assert_eq!(tl.phase(0.1), 0.0);
        assert!((tl.phase(0.75) - 0.5).abs() < 1e-6);
        assert_eq!(tl.phase(1.5), 1.0);
        assert!(tl.in_hold(1.2) && tl.in_hold(2.6) && !tl.in_hold(2.7));
        assert!((tl.phase(3.05) - 0.5).abs() < 1e-5);
        assert!((tl.total_s() - 3.8).abs() < 1e-6);
    }
}

//! The scripts of the generated takes.

use glam::Vec3;

use super::measure::RegionIndex;
use super::pose::HandShape;
pub(super) use super::reach::Aim;
use super::reach::{run as run_reach, BodyMotion, HandGoal, PinchGoal, Timeline};
use super::{Other, TakeKind};
use crate::error::Result;
use crate::generate::{GeneratedBody, Region};
use crate::skeleton::{HumanBone, Pose, Side};

/// Names of the generated takes, in generation order.
pub const TAKE_NAMES: [&str; 18] = [
    "hand_on_belly",
    "clap",
    "shush",
    "palms_pressed",
    "hands_on_hips",
    "fingertip_to_fingertip",
    "hand_over_mouth",
    "hand_on_opposite_shoulder",
    "scratch_head",
    "wave",
    "hand_near_ear",
    "hand_on_knee",
    "crouch_hand_on_floor",
    "pinch",
    "walk",
    "hand_touches_foot",
    "arms_crossed",
    "interlaced_fingers",
];

/// One take's script.
pub struct Script {
    /// Take name.
    pub name: &'static str,
    /// Category.
    pub kind: TakeKind,
    /// Hand goals, solved in order (a later hand may aim at an earlier one).
    pub goals: Vec<HandGoal>,
    /// Pairs measured for the ground truth.
    pub pairs: Vec<(Region, Other)>,
    /// Thumb goal, if any.
    pub pinch: Option<PinchGoal>,
    /// Whole-body motion (crouch, lean).
    pub motion: BodyMotion,
    /// Timeline.
    pub timeline: Timeline,
    /// Placement passes per frame (more than 1 when the hands aim at each other's arms).
    pub passes: usize,
}

const CONTACT_GAP_M: f32 = 0.0005;

fn goal(
    side: Side,
    shape: HandShape,
    effector: (Region, Vec3),
    aim: Aim,
    fingers_ws: Vec3,
    pole_rel: Vec3,
) -> HandGoal {
    HandGoal {
        side,
        shape,
        effector,
        aim,
        fingers_ws,
        palm_ws: None,
        pole_rel,
        bulge_m: 0.05,
        bulge_ws: Vec3::ZERO,
        gap_m: Some(CONTACT_GAP_M),
        jiggle: (Vec3::ZERO, 0.0),
        damped_hold: false,
        clear: None,
        approach_ws: None,
        pole_rest_rel: None,
    }
}

/// `g` for a hand placed at a free aim: no contact correction, no bulge
/// of the reach path.
fn free(g: HandGoal) -> HandGoal {
    HandGoal {
        bulge_m: 0.0,
        gap_m: None,
        ..g
    }
}

/// Both palms meeting in front of the body: the left palm held at
/// `left_pt` (moving with the upper chest, facing −X), its elbow towards
/// `left_pole`; then the right palm (its pick shifted by `right_shift`)
/// brought onto the left palm's centre, elbow towards `right_pole`; both
/// hands in `shape` with their fingers along `fingers_ws` (clap, prayer,
/// interlaced fingers).
fn palms_meet(
    left_pt: Vec3,
    fingers_ws: Vec3,
    shape: HandShape,
    left_pole: Vec3,
    right_shift: Vec3,
    right_pole: Vec3,
) -> Vec<HandGoal> {
    vec![
        free(goal(
            Side::Left,
            shape,
            (Region::PalmL, PALM_PICK),
            Aim::Free(left_pt, Vec3::X),
            fingers_ws,
            left_pole,
        )),
        HandGoal {
            bulge_m: 0.08,
            ..goal(
                Side::Right,
                shape,
                (Region::PalmR, PALM_PICK + right_shift),
                Aim::Surface(Region::PalmL, PALM_PICK),
                fingers_ws,
                right_pole,
            )
        },
    ]
}

/// Elbow pole of the left hand held free in front of the chest.
const FREE_LEFT_POLE: Vec3 = Vec3::new(0.3, -0.35, -0.2);

const PALM_PICK: Vec3 = Vec3::new(0.0, -0.03, 0.0);

/// Every script for `body`, in [`TAKE_NAMES`] order.
pub fn all(body: &GeneratedBody) -> Vec<Script> {
    use Region as R;
    use Side::{Left as L, Right as Rt};
    let uc = body.layout.joint(HumanBone::UpperChest);
    let tl = Timeline::DEFAULT;
    let sc = |name, kind, goals, pairs| Script {
        name,
        kind,
        goals,
        pairs,
        pinch: None,
        motion: BodyMotion::default(),
        timeline: tl,
        passes: 1,
    };
    let pair = |a: Region, b: Region| (a, Other::Region(b));
    // Flat palms meeting at `pt` (clap, prayer).
    let palms_take = |name, pt, fingers, right_pole| {
        sc(
            name,
            TakeKind::SelfContact,
            palms_meet(
                pt,
                fingers,
                HandShape::Flat,
                FREE_LEFT_POLE,
                Vec3::ZERO,
                right_pole,
            ),
            vec![pair(R::PalmR, R::PalmL)],
        )
    };
    let mut v = Vec::new();
    // 1. Right palm on the belly, fingers across.
    v.push(sc(
        "hand_on_belly",
        TakeKind::SelfContact,
        vec![goal(
            Rt,
            HandShape::Flat,
            (R::PalmR, PALM_PICK),
            Aim::Surface(R::Belly, Vec3::Z * 0.2),
            Vec3::X,
            Vec3::new(-0.3, -0.3, -0.25),
        )],
        vec![pair(R::PalmR, R::Belly)],
    ));
    // 2. Clap: the left hand in front of the chest, the right palm onto it.
    let clap_pt = uc + Vec3::new(0.012, -0.08, 0.33);
    let clap_fingers = Vec3::new(0.0, 0.35, 1.0);
    v.push(palms_take(
        "clap",
        clap_pt,
        clap_fingers,
        Vec3::new(-0.3, -0.35, -0.2),
    ));
    // 3. Shush: right index pad on the lips, finger up.
    v.push(sc(
        "shush",
        TakeKind::Semantic,
        vec![goal(
            Rt,
            HandShape::Point,
            (R::IndexDistalR, Vec3::new(0.0, -0.03, 0.0)),
            Aim::Surface(R::Lips, Vec3::Z * 0.1),
            Vec3::new(0.0, 1.0, 0.25),
            Vec3::new(-0.25, -0.4, -0.1),
        )],
        vec![pair(R::IndexDistalR, R::Lips)],
    ));
    // 4. Palms pressed (prayer) in front of the chest, fingers up.
    let pray_pt = uc + Vec3::new(0.012, -0.05, 0.24);
    let pray_fingers = Vec3::new(0.0, 1.0, 0.3);
    v.push(palms_take(
        "palms_pressed",
        pray_pt,
        pray_fingers,
        Vec3::new(-0.3, -0.4, -0.1),
    ));
    // 5. Hands on hips: palms on the sides of the pelvis, fingers forward and down, elbows out.
    let hip_fingers = Vec3::new(0.0, -0.35, 1.0);
    v.push(sc(
        "hands_on_hips",
        TakeKind::SelfContact,
        vec![
            goal(
                L,
                HandShape::Relaxed,
                (R::PalmL, PALM_PICK),
                Aim::Surface(R::HipL, Vec3::new(0.2, 0.02, -0.02)),
                hip_fingers,
                Vec3::new(0.5, -0.1, -0.35),
            ),
            goal(
                Rt,
                HandShape::Relaxed,
                (R::PalmR, PALM_PICK),
                Aim::Surface(R::HipR, Vec3::new(-0.2, 0.02, -0.02)),
                hip_fingers,
                Vec3::new(-0.5, -0.1, -0.35),
            ),
        ],
        vec![pair(R::PalmL, R::HipL), pair(R::PalmR, R::HipR)],
    ));
    // 6. Fingertip to fingertip: index tips pointing at each other in front of the chest.
    let ftf_pt = uc + Vec3::new(0.035, -0.12, 0.3);
    v.push(sc(
        "fingertip_to_fingertip",
        TakeKind::SelfContact,
        vec![
            HandGoal {
                palm_ws: Some(-Vec3::Z),
                ..free(goal(
                    L,
                    HandShape::Point,
                    (R::IndexDistalL, Vec3::X * 0.03),
                    Aim::Free(ftf_pt, Vec3::Z),
                    -Vec3::X,
                    FREE_LEFT_POLE,
                ))
            },
            HandGoal {
                palm_ws: Some(-Vec3::Z),
                bulge_m: 0.06,
                ..goal(
                    Rt,
                    HandShape::Point,
                    (R::IndexDistalR, -Vec3::X * 0.03),
                    Aim::Surface(R::IndexDistalL, Vec3::X * 0.03),
                    Vec3::X,
                    Vec3::new(-0.3, -0.35, -0.2),
                )
            },
        ],
        vec![pair(R::IndexDistalR, R::IndexDistalL)],
    ));
    // 7. Hand over the mouth (surprise): right palm on the lips.
    v.push(sc(
        "hand_over_mouth",
        TakeKind::Semantic,
        vec![goal(
            Rt,
            HandShape::Flat,
            (R::PalmR, PALM_PICK),
            Aim::Surface(R::Lips, Vec3::new(0.0, -0.01, 0.1)),
            Vec3::new(0.45, 1.0, 0.0),
            Vec3::new(-0.2, -0.4, 0.0),
        )],
        vec![pair(R::PalmR, R::Lips)],
    ));
    // 8. Right palm on the top of the left shoulder, elbow in front of the chest.
    v.push(sc(
        "hand_on_opposite_shoulder",
        TakeKind::SelfContact,
        vec![HandGoal {
            bulge_ws: Vec3::new(0.0, 0.0, 0.25),
            ..goal(
                Rt,
                HandShape::Relaxed,
                (R::PalmR, PALM_PICK),
                Aim::Surface(R::ShoulderL, Vec3::new(0.0, 0.1, 0.0)),
                Vec3::new(0.4, 0.0, -1.0),
                Vec3::new(0.0, -0.35, 0.4),
            )
        }],
        vec![pair(R::PalmR, R::ShoulderL)],
    ));
    // 9. Scratch the head: right index pad on the crown, scratching back and forth.
    v.push(Script {
        timeline: SLOW_REACH,
        ..sc(
            "scratch_head",
            TakeKind::SelfContact,
            vec![HandGoal {
                jiggle: (Vec3::new(0.0, 0.0, 0.008), 2.5),
                bulge_ws: Vec3::new(-0.15, 0.0, 0.12),
                ..goal(
                    Rt,
                    HandShape::Claw,
                    (R::IndexDistalR, Vec3::new(0.0, -0.03, 0.0)),
                    Aim::Surface(R::TopOfHead, Vec3::new(-0.02, 0.1, 0.0)),
                    Vec3::new(1.0, 0.0, 0.0),
                    Vec3::new(-0.5, 0.1, 0.0),
                )
            }],
            vec![pair(R::IndexDistalR, R::TopOfHead)],
        )
    });
    // 10. Wave (control): right hand raised beside the head, waving side to side.
    v.push(sc(
        "wave",
        TakeKind::Control,
        vec![HandGoal {
            palm_ws: Some(Vec3::Z),
            jiggle: (Vec3::new(0.07, 0.0, 0.0), 1.6),
            ..free(goal(
                Rt,
                HandShape::Flat,
                (R::PalmR, PALM_PICK),
                Aim::Free(uc + Vec3::new(-0.42, 0.3, 0.1), -Vec3::Z),
                Vec3::Y,
                Vec3::new(-0.4, -0.4, 0.0),
            ))
        }],
        vec![pair(R::PalmR, R::CheekR), pair(R::PalmR, R::EarR)],
    ));
    // 11. Hand near the ear (listening): right palm 3 cm from the ear, no contact.
    v.push(sc(
        "hand_near_ear",
        TakeKind::Semantic,
        vec![HandGoal {
            gap_m: Some(0.03),
            ..goal(
                Rt,
                HandShape::Relaxed,
                (R::PalmR, PALM_PICK),
                Aim::Surface(R::EarR, -Vec3::X * 0.1),
                Vec3::new(0.0, 1.0, 0.2),
                Vec3::new(-0.4, -0.3, 0.0),
            )
        }],
        vec![pair(R::PalmR, R::EarR)],
    ));
    // 12. Hand on the knee: bent forward at the hips and the spine with
    // soft knees, the left palm resting on the front of the left knee,
    // fingers over the kneecap, elbow out.
    v.push(Script {
        motion: KNEE_MOTION,
        ..sc(
            "hand_on_knee",
            TakeKind::SelfContact,
            vec![HandGoal {
                palm_ws: Some(KNEE_PALM),
                ..goal(
                    L,
                    HandShape::Relaxed,
                    (R::PalmL, PALM_PICK),
                    Aim::Surface(R::KneeL, KNEE_PICK),
                    Vec3::new(0.0, -0.8, 0.6),
                    Vec3::new(0.45, 0.0, -0.2),
                )
            }],
            vec![pair(R::PalmL, R::KneeL)],
        )
    });
    // 13. Crouch with the right palm flat on the floor in front.
    // The hips 0.30 m above the floor (the relaxed drop included), back
    // 0.15 m, the trunk leaning 1.8 rad: reaching the floor or the foot.
    let crouch = BodyMotion {
        crouch_m: body.layout.joint(HumanBone::Hips).y - 0.30 - super::pose::RELAXED_HIP_DROP_M,
        back_m: 0.15,
        lean_rad: 1.8,
        hinge_rad: 0.0,
    };
    v.push(Script {
        motion: crouch,
        timeline: CROUCH_REACH,
        ..sc(
            "crouch_hand_on_floor",
            TakeKind::Ground,
            vec![HandGoal {
                palm_ws: Some(-Vec3::Y),
                ..goal(
                    Rt,
                    HandShape::Flat,
                    (R::PalmR, PALM_PICK),
                    Aim::Floor(-0.2, 0.36),
                    Vec3::new(0.2, 0.0, 1.0),
                    Vec3::new(-0.4, 0.0, -0.2),
                )
            }],
            vec![
                (R::PalmR, Other::Floor),
                (R::SoleL, Other::Floor),
                (R::SoleR, Other::Floor),
            ],
        )
    });
    // 14. Pinch: right hand raised in front, thumb pad onto the curled index pad.
    v.push(Script {
        pinch: Some(PinchGoal {
            side: Rt,
            target: (R::IndexDistalR, Vec3::new(0.0, -0.02, 0.02)),
            gap_m: CONTACT_GAP_M,
        }),
        ..sc(
            "pinch",
            TakeKind::SelfContact,
            vec![HandGoal {
                palm_ws: Some(Vec3::new(0.7, -0.7, 0.0)),
                ..free(goal(
                    Rt,
                    HandShape::Pinch,
                    (R::PalmR, PALM_PICK),
                    Aim::Free(uc + Vec3::new(-0.12, -0.1, 0.3), Vec3::new(-0.3, 0.0, 0.0)),
                    Vec3::new(0.3, 0.2, 1.0),
                    Vec3::new(-0.3, -0.4, -0.2),
                ))
            }],
            vec![pair(R::ThumbDistalR, R::IndexDistalR)],
        )
    });
    // 15. Walk: see `takes::walk`.
    v.push(sc(
        "walk",
        TakeKind::Locomotion,
        Vec::new(),
        vec![(R::SoleL, Other::Floor), (R::SoleR, Other::Floor)],
    ));
    // 16. Crouch and touch the top of the right foot with the right palm.
    v.push(Script {
        motion: crouch,
        timeline: CROUCH_REACH,
        ..sc(
            "hand_touches_foot",
            TakeKind::SelfContact,
            vec![goal(
                Rt,
                HandShape::Flat,
                (R::PalmR, PALM_PICK),
                Aim::Surface(R::FootR, Vec3::new(0.0, 0.1, 0.03)),
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(-0.4, 0.0, -0.2),
            )],
            vec![pair(R::PalmR, R::FootR)],
        )
    });
    // 17. Arms crossed, right over left: the right forearm across the front,
    // in front of the left one, the right palm on the front of the left
    // upper arm above the elbow; the left hand tucked under the right upper
    // arm (palm forward on its back, moved in from the front-below-left).
    // No frame has a vertex of one arm more than 3 mm inside the other arm
    // or a forearm or hand inside the trunk. Each hand aims
    // at the other's arm: several placement passes per frame.
    v.push(Script {
        passes: 3,
        timeline: SLOW_REACH,
        ..sc(
            "arms_crossed",
            TakeKind::SelfContact,
            vec![
                HandGoal {
                    bulge_ws: Vec3::new(0.0, 0.0, 0.2),
                    damped_hold: true,
                    pole_rest_rel: Some(Vec3::new(-0.3, -0.3, -0.3)),
                    ..goal(
                        Rt,
                        HandShape::Grip,
                        (R::PalmR, PALM_PICK),
                        Aim::Surface(R::UpperArmL, Vec3::new(0.09, 0.1, 0.0)),
                        Vec3::new(1.0, -0.3, 0.0),
                        Vec3::new(0.105, -0.325, 0.475),
                    )
                },
                HandGoal {
                    bulge_ws: Vec3::new(0.0, 0.0, 0.1),
                    damped_hold: true,
                    pole_rest_rel: Some(Vec3::new(0.3, -0.3, -0.3)),
                    // The pre-contact point is in front of the chest, below and
                    // medial of the tuck: the hand comes in from the front-below
                    // instead of sliding sideways along the chest (straight in
                    // from 10 cm medial, the back of the hand went 21.5 mm
                    // into the trunk; with no drop it went 8–20 mm into the
                    // right elbow and forearm; with 4 cm of drop the forearms
                    // came within 1 cm of each other 0.2 s before touching).
                    approach_ws: Some(Vec3::new(0.1, -0.06, 0.04)),
                    ..goal(
                        L,
                        HandShape::Grip,
                        (R::PalmL, PALM_PICK),
                        Aim::Surface(R::UpperArmR, Vec3::new(-0.1, -0.1, 0.0)),
                        -Vec3::X,
                        Vec3::new(0.0, -0.45, 0.35),
                    )
                },
            ],
            vec![
                pair(R::ForearmR, R::ForearmL),
                pair(R::PalmR, R::UpperArmL),
                pair(R::PalmL, R::UpperArmR),
            ],
        )
    });
    // 18. Interlaced fingers in front of the belly: palms together, the
    // fingers fanned (0.3 rad between neighbours) and bent at the knuckles so
    // both hands' proximal phalanges meet in one layer between the palms, the
    // right hand shifted across so each of its fingers passes between two of
    // the left hand's.
    let belly = body.region_centroid(R::Belly).unwrap_or(uc);
    let il_pt = Vec3::new(0.012, belly.y + 0.02, belly.z + 0.2);
    let il_fingers = Vec3::new(0.0, 0.2, 1.0);
    v.push(sc(
        "interlaced_fingers",
        TakeKind::SelfContact,
        palms_meet(
            il_pt,
            il_fingers,
            HandShape::Interlace,
            Vec3::new(0.35, -0.3, -0.25),
            INTERLACE_SHIFT,
            Vec3::new(-0.35, -0.3, -0.25),
        ),
        // The adjacent proximal phalanges of opposite hands, top (index) to
        // bottom: L index, R index, L middle, R middle, L ring, R ring, L little, R little.
        vec![
            pair(R::PalmR, R::PalmL),
            pair(R::IndexProximalR, R::IndexProximalL),
            pair(R::IndexProximalR, R::MiddleProximalL),
            pair(R::MiddleProximalR, R::MiddleProximalL),
            pair(R::MiddleProximalR, R::RingProximalL),
            pair(R::RingProximalR, R::RingProximalL),
            pair(R::RingProximalR, R::LittleProximalL),
            pair(R::LittleProximalR, R::LittleProximalL),
        ],
    ));
    v
}

/// Timeline of the takes whose hands travel far (over the head, across the
/// chest): 1.3 s reach and release, so no wrist moves faster than 3 m/s.
const SLOW_REACH: Timeline = Timeline {
    reach_s: 1.3,
    release_s: 1.3,
    ..Timeline::DEFAULT
};

/// Timeline of the crouching takes: 1.2 s reach and release.
const CROUCH_REACH: Timeline = Timeline {
    reach_s: 1.2,
    release_s: 1.2,
    ..Timeline::DEFAULT
};

/// Body motion of `hand_on_knee`: a moderate crouch (knees bend as the
/// planted legs follow), hips back, the trunk pivoting on the pelvis and a
/// little in the spine, so the knee is well inside the arm's reach.
const KNEE_MOTION: BodyMotion = BodyMotion {
    crouch_m: 0.16,
    back_m: 0.12,
    lean_rad: 0.45,
    hinge_rad: 0.7,
};
/// Pick on the knee region (bind pose, from its centroid): the front, a little up.
const KNEE_PICK: Vec3 = Vec3::new(0.0, 0.02, 0.1);
/// Palmar direction at the hold on the knee: down and back, onto the front-top of the kneecap.
const KNEE_PALM: Vec3 = Vec3::new(0.0, -0.6, -0.8);

/// Shift of the right palm's effector pick across the fingers (bind +Z,
/// towards the index): the effector point meets the left palm's centre, so
/// the right hand sits that much towards its little finger and, with the
/// fingers fanned ([`super::pose::INTERLACE_SPREAD_RAD`]), each right finger
/// lies between two left ones where the proximal phalanges meet (about half
/// the fanned spacing there). The pick snaps to a mesh vertex, so the shift
/// is quantised (0.0105 picks a vertex about 1 cm away); the fine centring
/// is [`super::pose::INTERLACE_TILT_RAD`].
const INTERLACE_SHIFT: Vec3 = Vec3::new(0.0, 0.0, 0.013);

/// Runs `s`: the poses and the scripted hold (first, last frame).
pub fn run(
    body: &GeneratedBody,
    index: &RegionIndex,
    s: &Script,
    frame_time_s: f32,
) -> Result<(Vec<Pose>, (usize, usize))> {
    if s.kind == TakeKind::Locomotion {
        return Ok((
            super::walk::run(body, frame_time_s),
            super::walk::walking_frames(frame_time_s),
        ));
    }
    let frames = run_reach(
        body,
        index,
        &s.goals,
        s.pinch.as_ref(),
        &s.motion,
        &s.timeline,
        frame_time_s,
        s.passes,
    )?;
    let tl = &s.timeline;
    let first = ((tl.rest_s + tl.reach_s) / frame_time_s).ceil() as usize;
    let last = ((tl.rest_s + tl.reach_s + tl.hold_s) / frame_time_s).floor() as usize;
    let last = last.min(frames.len().saturating_sub(1));
    Ok((frames, (first, last)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn take_names_match_the_scripts() {
        let body = super::super::test_performer();
        let names: Vec<&str> = all(&body).iter().map(|s| s.name).collect();
        assert_eq!(names, TAKE_NAMES);
    }
}

//! Helpers for the solver tests: generated characters and performer poses
//! built with IK on the performer (hand on belly, clap, shush, …).
#![allow(dead_code)]

use glam::{Affine3A, Quat, Vec3};
use selftouch::egocentric::layout::{self, FACE};
use selftouch::generate::{generate, GeneratedBody, Morphology};
use selftouch::geometry::rotation_from_frames;
use selftouch::skeleton::{Digit, Side};
use selftouch::solve::limbs::{apply_goals, EffectorGoal};
use selftouch::solve::rig::{limb_index, CharacterSetup, SolverRig};
use selftouch::{HumanBone, Pose};

pub struct Character {
    pub body: GeneratedBody,
    pub setup: CharacterSetup,
    pub rig: SolverRig,
}

/// The generated `name` as every driver builds it
/// ([`selftouch::build::avatar`]: the coarse body calibrated from its mesh).
pub fn character(name: &str) -> Character {
    let body = generate(&Morphology::preset(name).unwrap(), name).unwrap();
    let setup = selftouch::build::avatar(&body.avatar, &Default::default())
        .unwrap()
        .setup;
    let rig = SolverRig::new(&setup).unwrap();
    Character { body, setup, rig }
}

/// [`character`] (kept for the tests that name the calibrated set-up).
pub fn character_calibrated(name: &str) -> Character {
    character(name)
}

impl Character {
    pub fn joint(&self, b: HumanBone) -> usize {
        self.setup.map.joint(b).unwrap()
    }
    pub fn world(&self, pose: &Pose) -> Vec<Affine3A> {
        let mut w = vec![Affine3A::IDENTITY; self.setup.skeleton.len()];
        self.setup.skeleton.world_transforms(pose, &mut w);
        w
    }
    pub fn positions(&self, pose: &Pose) -> Vec<Vec3> {
        self.world(pose)
            .iter()
            .map(|m| Vec3::from(m.translation))
            .collect()
    }
    pub fn posed(&self, pose: &Pose) -> selftouch::egocentric::PosedBody {
        self.setup.body.posed(&self.world(pose))
    }

    /// Moves the hand of `side` (two-bone IK, then its world rotation) so that
    /// its palm targets' centroid lands on `point_ws`, with the palm normal
    /// along `palm_normal_ws` and the fingers along `fingers_ws`; the elbow
    /// bends towards `pole_ws`.
    pub fn place_palm(
        &self,
        pose: &mut Pose,
        side: Side,
        point_ws: Vec3,
        palm_normal_ws: Vec3,
        fingers_ws: Vec3,
        pole_ws: Vec3,
    ) {
        let limb = self.rig.limbs[limb_index(side, false)].unwrap();
        let rest_dir = Vec3::X * side.sign();
        let rest_normal = self.rest_palm_normal(side);
        let r = rotation_from_frames(
            rest_dir,
            rest_normal,
            fingers_ws.normalize(),
            palm_normal_ws.normalize(),
        );
        let palm_centroid = (limb.model_es[0] + limb.model_es[1] + limb.model_es[2]) / 3.0;
        self.place_hand(pose, side, point_ws - r * palm_centroid, r, pole_ws);
    }

    /// Palm normal of `side` at rest (world).
    pub fn rest_palm_normal(&self, side: Side) -> Vec3 {
        let posed = self.posed(&Pose::rest(&self.setup.skeleton));
        let n = posed.triangles[layout::palm(side)[0]].face_normal();
        // Orthogonal to the rest finger direction (±X), as the frames need.
        Vec3::new(0.0, n.y, n.z).normalize()
    }

    /// Two-bone IK of the arm of `side` putting the wrist at `wrist_ws` with world rotation `r`.
    pub fn place_hand(&self, pose: &mut Pose, side: Side, wrist_ws: Vec3, r: Quat, pole_ws: Vec3) {
        let mut goals = [EffectorGoal::default(); 4];
        goals[limb_index(side, false)] = EffectorGoal {
            position_ws: wrist_ws,
            rotation_ws: r,
            pole_ws,
            active: true,
            soft_start: 1.0,
        };
        let mut w = self.world(pose);
        apply_goals(&self.setup, &self.rig, &goals, &mut w, pose);
    }

    /// Flexes the MCP and PIP of `digit` on `side` by `angle` (radians) each.
    pub fn curl(&self, pose: &mut Pose, side: Side, digit: Digit, angle: f32) {
        // Palms face −Y at rest with fingers along ±X: flexion is about Z,
        // negative for the left hand (+X → −Y), positive for the right.
        let q = Quat::from_rotation_z(-side.sign() * angle);
        for s in 0..2 {
            let j = self.joint(layout::finger_bone(side, digit, s));
            pose.local_rotations[j] = q * pose.local_rotations[j];
        }
    }

    /// Centroid and outward normal of trunk front triangle `t` (0..8) at `pose`.
    pub fn front_triangle(&self, pose: &Pose, t: usize) -> (Vec3, Vec3) {
        let posed = self.posed(pose);
        let tri = posed.triangles[t];
        let [a, b, c] = tri.vertices();
        ((a + b + c) / 3.0, tri.face_normal())
    }

    /// Centroid and normal of the face's bottom (mouth/chin) triangle.
    pub fn lips(&self, pose: &Pose) -> (Vec3, Vec3) {
        let posed = self.posed(pose);
        let tri = posed.triangles[FACE[3]];
        let [a, b, c] = tri.vertices();
        ((a + b + c) / 3.0, tri.face_normal())
    }
}

/// Arms lowered by 70° from the T-pose.
pub fn arms_down(c: &Character) -> Pose {
    let mut p = Pose::rest(&c.setup.skeleton);
    for side in Side::BOTH {
        let j = c.joint(if side == Side::Left {
            HumanBone::LeftUpperArm
        } else {
            HumanBone::RightUpperArm
        });
        p.local_rotations[j] = Quat::from_rotation_z(-side.sign() * 70f32.to_radians());
    }
    p
}

/// Right palm flat on the belly (trunk front, navel band), left arm down.
pub fn hand_on_belly(c: &Character) -> Pose {
    let mut p = arms_down(c);
    // Front band 2 (waist → navel), the right half's triangles are 4..6 or so:
    // use the triangle whose centroid is nearest the body's midline at that band.
    let (point, normal) = best_belly_triangle(c, &p);
    let shoulder = c.positions(&p)[c.joint(HumanBone::RightUpperArm)];
    let pole = shoulder + Vec3::new(-0.3, -0.3, -0.1);
    c.place_palm(
        &mut p,
        Side::Right,
        point + normal * 0.0,
        -normal,
        Vec3::X,
        pole,
    );
    p
}

/// Centroid and normal of the navel-band front triangle on the right side
/// (within reach of the right hand on every preset, the ogre's belly included).
pub fn best_belly_triangle(c: &Character, pose: &Pose) -> (Vec3, Vec3) {
    // Front triangles: bands 0..4 × 2 triangles; band 2 is waist → navel.
    let candidates = [layout::trunk_front(2, 0), layout::trunk_front(2, 1)];
    let mut best = c.front_triangle(pose, candidates[0]);
    for &t in &candidates[1..] {
        let x = c.front_triangle(pose, t);
        if x.0.x < best.0.x {
            best = x;
        }
    }
    best
}

/// Hands clapped in front of the chest, fingers forward.
pub fn clap(c: &Character) -> Pose {
    let mut p = arms_down(c);
    let pos = c.positions(&p);
    let chest = pos[c.joint(HumanBone::Chest)];
    let point = Vec3::new(0.0, chest.y, chest.z + 0.3 * c.rig.standing_height_m / 1.75);
    for side in Side::BOTH {
        let shoulder = pos[c.joint(if side == Side::Left {
            HumanBone::LeftUpperArm
        } else {
            HumanBone::RightUpperArm
        })];
        let pole = shoulder + Vec3::new(side.sign() * 0.3, -0.3, -0.1);
        c.place_palm(&mut p, side, point, Vec3::X * -side.sign(), Vec3::Z, pole);
    }
    p
}

/// Right index fingertip on the lips (shush), other right fingers curled.
pub fn shush(c: &Character) -> Pose {
    let mut p = arms_down(c);
    for d in [Digit::Middle, Digit::Ring, Digit::Little, Digit::Thumb] {
        c.curl(&mut p, Side::Right, d, 80f32.to_radians());
    }
    // A real shush: the index slightly bent (the IK can then lengthen or
    // shorten it to the avatar's lips).
    c.curl(&mut p, Side::Right, Digit::Index, 20f32.to_radians());
    let (lips, normal) = c.lips(&p);
    let tip_t = layout::fingertip(Side::Right, Digit::Index);
    // Fingers up, palm facing left (+X) slightly: hand rotation from the rest frame.
    let r = rotation_from_frames(
        Vec3::NEG_X,
        c.rest_palm_normal(Side::Right),
        Vec3::Y,
        Vec3::X,
    );
    // Where the fingertip target sits relative to the wrist at rest, in the hand frame.
    let rest = c.posed(&p);
    let hand = c.joint(HumanBone::RightHand);
    let w = c.world(&p);
    let tip_hs = w[hand].inverse().transform_point3(rest.targets_ws[tip_t]);
    let pos = c.positions(&p);
    let shoulder = pos[c.joint(HumanBone::RightUpperArm)];
    let pole = shoulder + Vec3::new(-0.3, -0.4, 0.0);
    // The pad faces +X after r; put it on the lips' plane, pad against the surface.
    c.place_hand(
        &mut p,
        Side::Right,
        lips + normal * 0.0 - r * tip_hs,
        r,
        pole,
    );
    p
}

/// Right arm raised forward-out, hand far from the body.
pub fn hand_in_air(c: &Character) -> Pose {
    let mut p = arms_down(c);
    let j = c.joint(HumanBone::RightUpperArm);
    p.local_rotations[j] = Quat::from_rotation_y(0.6) * Quat::from_rotation_z(0.2);
    let h = c.joint(HumanBone::RightHand);
    p.local_rotations[h] = Quat::from_rotation_x(0.5);
    p
}

/// Crouch: hips 15 cm lower, knees bent, spine leaning.
pub fn crouch(c: &Character) -> Pose {
    let mut p = arms_down(c);
    p.root_translation.y -= 0.15;
    for side in Side::BOTH {
        let ul = c.joint(if side == Side::Left {
            HumanBone::LeftUpperLeg
        } else {
            HumanBone::RightUpperLeg
        });
        let ll = c.joint(if side == Side::Left {
            HumanBone::LeftLowerLeg
        } else {
            HumanBone::RightLowerLeg
        });
        p.local_rotations[ul] = Quat::from_rotation_x(-0.7);
        p.local_rotations[ll] = Quat::from_rotation_x(1.2);
    }
    p.local_rotations[c.joint(HumanBone::Spine)] = Quat::from_rotation_x(0.3);
    p
}

/// The project take `assets/takes/{name}.bvh` (frames `frames`) prepared as
/// the evaluation prepares it: on the project's performer
/// (`assets/avatars/performer.glb` with its generated body), no contact
/// truth, mesh metrics every `stride` frames.
pub fn project_take(
    name: &str,
    frames: std::ops::Range<usize>,
    stride: usize,
) -> selftouch::eval::PreparedTake {
    use selftouch::eval::{PerformerSource, PreparedTake};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let path = root.join(format!("takes/{name}.bvh"));
    let mut take = selftouch::io::read_takes_path(&path, &Default::default())
        .unwrap()
        .swap_remove(0);
    take.frames = take.frames[frames].to_vec();
    let performer = selftouch::io::read_avatar_path(&root.join("avatars/performer.glb")).unwrap();
    let generated = generate(&Morphology::preset("performer").unwrap(), "performer").unwrap();
    PreparedTake::new(
        take,
        None,
        PerformerSource::Avatar {
            avatar: &performer,
            generated: Some(&generated),
        },
        stride,
    )
    .unwrap()
}

/// The project avatar `assets/avatars/{name}.glb` prepared for the evaluation.
pub fn project_avatar(name: &str) -> selftouch::eval::PreparedAvatar {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let file = root.join(format!("avatars/{name}.glb"));
    selftouch::eval::PreparedAvatar::new(name, selftouch::io::read_avatar_path(&file).unwrap())
        .unwrap()
}

//! Rest-pose normalisation: round trips, and transfers between rigs that
//! differ in rest pose (T/A), facing, joint-axis conventions and proportions
//! giving the same bone directions.

mod common;
use common::{fixture, rotated_scaled};
use glam::{Affine3A, EulerRot, Quat, Vec3};
use selftouch::skeleton::rest::{
    facing, rest_pose_kind, standing_height, CanonicalPose, RestFrames, RestPoseKind, RestScratch,
};
use selftouch::skeleton::{map_humanoid, HumanBone as B, HumanoidMap};
use selftouch::{Pose, Skeleton};

struct Rig {
    s: Skeleton,
    m: HumanoidMap,
    rf: RestFrames,
}

fn rig(s: Skeleton) -> Rig {
    let m = map_humanoid(&s, &[], None).unwrap();
    let rf = RestFrames::new(&s, &m).unwrap();
    Rig { s, m, rf }
}

/// Deterministic pseudo-random rotations (no rand dependency).
fn rot(seed: u32, max_angle: f32) -> Quat {
    let f = |k: u32| {
        ((seed.wrapping_mul(2654435761).wrapping_add(k * 40503) % 1000) as f32 / 1000.0) * 2.0 - 1.0
    };
    Quat::from_euler(
        EulerRot::XYZ,
        f(1) * max_angle,
        f(2) * max_angle,
        f(3) * max_angle,
    )
}

fn positions(s: &Skeleton, p: &Pose) -> Vec<Vec3> {
    let mut w = vec![Affine3A::IDENTITY; s.len()];
    let mut out = vec![Vec3::ZERO; s.len()];
    s.joint_positions(p, &mut w, &mut out);
    out
}

fn world_rest_rot(s: &Skeleton) -> Vec<Quat> {
    let mut r = vec![Quat::IDENTITY; s.len()];
    for i in 0..s.len() {
        r[i] = match s.parents[i] {
            Some(p) => r[p] * s.rest_local[i].rotation,
            None => s.rest_local[i].rotation,
        };
    }
    r
}

/// A pose of `r` whose world rotations are `extra_ws[b] · rest` for listed
/// mapped bones (composed parents first), other joints at rest locally.
fn pose_world(r: &Rig, extra: &[(B, Quat)]) -> Pose {
    let s = &r.s;
    let rest = world_rest_rot(s);
    let mut w = vec![Quat::IDENTITY; s.len()];
    let mut pose = Pose::rest(s);
    for i in 0..s.len() {
        let pw = s.parents[i].map_or(Quat::IDENTITY, |p| w[p]);
        let bone = r.m.bone_of_joint(i);
        let target = bone
            .and_then(|b| extra.iter().find(|e| e.0 == b))
            .map(|e| e.1 * rest[i]);
        w[i] = target.unwrap_or(pw * s.rest_local[i].rotation);
        pose.local_rotations[i] = pw.inverse() * w[i];
    }
    pose
}

/// Unit world direction of each mapped bone towards its mapped child
/// (humanoid parent → child pairs present on both rigs), in the rig's own
/// body frame (facing correction applied).
fn bone_dirs(r: &Rig, pose: &Pose) -> Vec<(B, Vec3)> {
    let p = positions(&r.s, pose);
    let f = Quat::from_rotation_arc(facing(&r.s, &r.m), Vec3::Z);
    let mut out = Vec::new();
    for b in B::ALL {
        let Some(jb) = r.m.joint(b) else { continue };
        let Some(parent) = b.parent_in(|x| r.m.has(x)) else {
            continue;
        };
        let jp = r.m.joint(parent).unwrap();
        let d = p[jb] - p[jp];
        if d.length() > 1e-6 {
            out.push((b, f * d.normalize()));
        }
    }
    out
}

fn transfer(src: &Rig, dst: &Rig, pose: &Pose) -> Pose {
    let mut c = CanonicalPose::t_pose(1.0);
    let mut scratch = RestScratch::new(src.s.len());
    src.rf.to_canonical(&src.s, pose, &mut scratch, &mut c);
    let mut out = Pose::rest(&dst.s);
    let mut scratch = RestScratch::new(dst.s.len());
    dst.rf.apply_canonical(&dst.s, &c, &mut scratch, &mut out);
    out
}

/// Bone directions of `pose` on `a` and of its transfer on `b` agree (for
/// bones both rigs map) within `tol`.
fn same_directions(a: &Rig, b: &Rig, pose: &Pose, tol: f32) -> usize {
    same_directions_of(a, b, pose, tol, |_| true)
}

/// Limb and digit bones: pairs whose parent's rest direction points at the
/// child on every rig (hips → thigh, chest → clavicle offsets are anatomy,
/// not pose, and differ between rigs of other proportions).
fn limb(b: B) -> bool {
    let n = b.name();
    b.is_finger() && !n.ends_with("Proximal") && !n.ends_with("Metacarpal")
        || ["UpperArm", "LowerArm", "Hand", "LowerLeg", "Foot", "Toes"]
            .iter()
            .any(|s| n.ends_with(s))
        || (b.is_finger() && n.contains("Middle"))
        || b == B::Head
}

fn same_directions_of(a: &Rig, b: &Rig, pose: &Pose, tol: f32, keep: impl Fn(B) -> bool) -> usize {
    let moved = transfer(a, b, pose);
    let da = bone_dirs(a, pose);
    let db = bone_dirs(b, &moved);
    let mut n = 0;
    for (bone, d) in &da {
        if !keep(*bone) {
            continue;
        }
        if let Some((_, e)) = db.iter().find(|x| x.0 == *bone) {
            // Same parent on both rigs, else the pair differs (e.g. neck's parent).
            if a.m.joint(bone.parent_in(|x| a.m.has(x)).unwrap()).is_some()
                && bone.parent_in(|x| a.m.has(x)) == bone.parent_in(|x| b.m.has(x))
            {
                assert!(d.abs_diff_eq(*e, tol), "{bone}: {d} vs {e}");
                n += 1;
            }
        }
    }
    n
}

/// "Left arm raised forward 90°" plus a bent elbow, a spine bend and a
/// turned head: world rotations applied on top of the rest.
fn arm_forward(r: &Rig) -> Pose {
    let f = Quat::from_rotation_arc(facing(&r.s, &r.m), Vec3::Z);
    let body = |q: Quat| f.inverse() * q * f; // a rotation given in the body frame
    let mut pose = pose_world(
        r,
        &[
            (B::Spine, body(Quat::from_rotation_x(0.3))),
            (B::Head, body(Quat::from_rotation_y(0.5))),
        ],
    );
    let mut c = CanonicalPose::t_pose(1.0);
    let mut sc = RestScratch::new(r.s.len());
    r.rf.to_canonical(&r.s, &pose, &mut sc, &mut c);
    // Canonical local rotations are in the canonical frame. Raising the left
    // arm (+X in the T-pose) forward to +Z is -90° about +Y
    // (Ry(θ)·X = (cos θ, 0, -sin θ)), relative to the chest; then the elbow bends.
    c.local[B::LeftUpperArm.index()] =
        Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2) * c.local[B::LeftUpperArm.index()];
    c.local[B::LeftLowerArm.index()] = Quat::from_rotation_y(-0.7);
    c.local[B::RightUpperArm.index()] = Quat::from_rotation_z(-0.4);
    c.local[B::LeftIndexProximal.index()] = Quat::from_rotation_z(-0.6);
    r.rf.apply_canonical(&r.s, &c, &mut sc, &mut pose);
    pose
}

#[test]
fn round_trip_on_the_same_skeleton_is_identity() {
    for f in [
        "mixamo_freebvh",
        "rigify_orangejuice",
        "godette_vrm0",
        "mannequiny",
        "vrm1_debug_robot",
    ] {
        let r = rig(fixture(f).skeleton);
        let mut pose = Pose::rest(&r.s);
        for b in B::ALL {
            if let Some(j) = r.m.joint(b) {
                pose.local_rotations[j] = rot(j as u32 + 7, 0.8) * pose.local_rotations[j];
            }
        }
        pose.root_translation += Vec3::new(0.1, -0.05, 0.2);
        let back = transfer(&r, &r, &pose);
        let (a, b) = (positions(&r.s, &pose), positions(&r.s, &back));
        let scale = standing_height(&r.s, &r.m);
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            // f32 FK over ~10 joints: 1e-5 of the rig's height.
            assert!(
                x.distance(*y) <= 1e-5 * scale.max(1.0),
                "{f} joint {} '{}': {x} vs {y}",
                i,
                r.s.names[i]
            );
        }
    }
}

#[test]
fn canonical_rest_of_a_t_pose_rig_is_identity() {
    // The VRM 1.0 robot is in the canonical T-pose facing +Z: its rest pose
    // normalises to identity on the spine, arms and legs.
    let r = rig(fixture("vrm1_debug_robot").skeleton);
    let mut c = CanonicalPose::t_pose(1.0);
    let mut sc = RestScratch::new(r.s.len());
    r.rf.to_canonical(&r.s, &Pose::rest(&r.s), &mut sc, &mut c);
    for b in [
        B::Hips,
        B::Spine,
        B::LeftUpperArm,
        B::LeftLowerArm,
        B::RightHand,
        B::LeftUpperLeg,
        B::RightLowerLeg,
    ] {
        assert!(
            c.local[b.index()].abs_diff_eq(Quat::IDENTITY, 1e-5)
                || c.local[b.index()].abs_diff_eq(-Quat::IDENTITY, 1e-5),
            "{b}: {}",
            c.local[b.index()]
        );
    }
}

/// The robot with its arms rotated 45° down in the rest (A-pose).
fn a_pose_of(s: &Skeleton, m: &HumanoidMap, deg: f32) -> Skeleton {
    let mut out = s.clone();
    let w = world_rest_rot(s);
    for (b, sign) in [(B::LeftUpperArm, -1.0f32), (B::RightUpperArm, 1.0)] {
        let j = m.joint(b).unwrap();
        let p = s.parents[j].unwrap();
        let down = Quat::from_rotation_z(sign * deg.to_radians());
        out.rest_local[j].rotation = (w[p].inverse() * down * w[j]).normalize();
    }
    out
}

#[test]
fn t_pose_and_a_pose_rigs_transfer_to_the_same_directions() {
    let t = rig(fixture("vrm1_debug_robot").skeleton);
    let a = rig(a_pose_of(&t.s, &t.m, 45.0));
    assert_eq!(a.m.joint_of, t.m.joint_of);
    assert_eq!(rest_pose_kind(&t.s, &t.m), RestPoseKind::TPose);
    match rest_pose_kind(&a.s, &a.m) {
        RestPoseKind::APose { arm_angle_deg } => {
            assert!((arm_angle_deg - 45.0).abs() < 0.5, "{arm_angle_deg}")
        }
        k => panic!("{k:?}"),
    }
    let pose = arm_forward(&t);
    // The left upper arm points forward (+Z) on the T rig…
    let dirs = bone_dirs(&t, &pose);
    let lower = dirs.iter().find(|d| d.0 == B::LeftLowerArm).unwrap().1;
    // Raised forward relative to the chest, which leans forward with the
    // spine's 0.3 rad bend about +X: Rx(0.3)·Z.
    let expect = Quat::from_rotation_x(0.3) * Vec3::Z;
    assert!(lower.abs_diff_eq(expect, 1e-4), "{lower} vs {expect}");
    // …and both ways the A rig gets the same bone directions.
    assert!(same_directions(&t, &a, &pose, 1e-4) > 40);
    let pose_a = arm_forward(&a);
    assert!(same_directions(&a, &t, &pose_a, 1e-4) > 40);
}

#[test]
fn facing_does_not_change_transferred_directions() {
    let z = rig(fixture("vrm1_debug_robot").skeleton);
    for deg in [180.0f32, 90.0, -90.0] {
        let turned = rig(rotated_scaled(
            &z.s,
            Quat::from_rotation_y(deg.to_radians()),
            1.0,
        ));
        let f = facing(&turned.s, &turned.m);
        let expect = Quat::from_rotation_y(deg.to_radians()) * Vec3::Z;
        assert!(f.abs_diff_eq(expect, 1e-5), "{deg}: {f}");
        let pose = arm_forward(&z);
        assert!(same_directions(&z, &turned, &pose, 1e-4) > 40);
        let pose = arm_forward(&turned);
        assert!(same_directions(&turned, &z, &pose, 1e-4) > 40);
    }
}

#[test]
fn joint_axis_conventions_do_not_change_transferred_directions() {
    // Every joint's rest frame rotated by a pseudo-random Q_j, compensated in
    // its children (t'_j = Q_p⁻¹ t_j, r'_j = Q_p⁻¹ r_j Q_j): same positions,
    // different local axes.
    let base = rig(fixture("vrm1_debug_robot").skeleton);
    let mut s = base.s.clone();
    let q: Vec<Quat> = (0..s.len())
        .map(|i| rot(i as u32 * 13 + 1, 3.0).normalize())
        .collect();
    for i in 0..s.len() {
        let qp = s.parents[i].map_or(Quat::IDENTITY, |p| q[p]);
        s.rest_local[i].translation = qp.inverse() * base.s.rest_local[i].translation;
        s.rest_local[i].rotation =
            (qp.inverse() * base.s.rest_local[i].rotation * q[i]).normalize();
    }
    let other = rig(s);
    for (x, y) in other.s.rest_positions().iter().zip(base.s.rest_positions()) {
        assert!(x.abs_diff_eq(y, 1e-5));
    }
    assert_eq!(other.m.joint_of, base.m.joint_of);
    let pose = arm_forward(&base);
    assert!(same_directions(&base, &other, &pose, 1e-4) > 40);
}

#[test]
fn transfer_across_real_rigs_of_other_proportions_keeps_directions() {
    // Godette (VRM 0.x, faces -Z, chibi), the Rigify man (A-pose, faces +X)
    // and the robot (VRM 1.0, +Z): directions of shared bones agree.
    let robot = rig(fixture("vrm1_debug_robot").skeleton);
    let pose = arm_forward(&robot);
    for f in [
        "godette_vrm0",
        "rigify_orangejuice",
        "mixamo_freebvh",
        "mannequiny",
    ] {
        let other = rig(fixture(f).skeleton);
        assert!(
            same_directions_of(&robot, &other, &pose, 1e-4, limb) > 20,
            "{f}"
        );
    }
}

#[test]
fn hips_translation_scales_with_rest_hips_height() {
    let small = rig(fixture("vrm1_debug_robot").skeleton);
    let big = rig(rotated_scaled(&small.s, Quat::IDENTITY, 2.0));
    let mut pose = Pose::rest(&small.s);
    pose.root_translation += Vec3::new(0.3, -0.1, 0.2);
    let moved = transfer(&small, &big, &pose);
    let hs = small.m.joint(B::Hips).unwrap();
    let (ps, pb) = (
        positions(&small.s, &pose)[hs],
        positions(&big.s, &moved)[hs],
    );
    // Twice the rig, twice the displacement (ground of both at the toe joints, y=0 here times scale).
    assert!(pb.abs_diff_eq(ps * 2.0, 1e-5), "{ps} {pb}");
}

#[test]
fn rest_pose_kind_facing_and_height_on_fixtures() {
    let r = rig(fixture("rigify_orangejuice").skeleton);
    match rest_pose_kind(&r.s, &r.m) {
        // The manifest measures the arms ~57° down.
        RestPoseKind::APose { arm_angle_deg } => {
            assert!((50.0..65.0).contains(&arm_angle_deg), "{arm_angle_deg}")
        }
        k => panic!("{k:?}"),
    }
    assert!(
        facing(&r.s, &r.m).abs_diff_eq(Vec3::X, 0.05),
        "{}",
        facing(&r.s, &r.m)
    );
    let h = standing_height(&r.s, &r.m);
    assert!((1.75..2.05).contains(&h), "{h}"); // manifest: ~1.95 m
    for (f, dir) in [
        ("godette_vrm0", Vec3::NEG_Z),
        ("vrm1_debug_robot", Vec3::Z),
        ("mannequiny", Vec3::Z),
        ("mixamo_freebvh", Vec3::Z),
    ] {
        let r = rig(fixture(f).skeleton);
        assert_eq!(rest_pose_kind(&r.s, &r.m), RestPoseKind::TPose, "{f}");
        assert!(
            facing(&r.s, &r.m).abs_diff_eq(dir, 0.1),
            "{f}: {}",
            facing(&r.s, &r.m)
        );
    }
    let r = rig(fixture("vrm1_debug_robot").skeleton);
    let h = standing_height(&r.s, &r.m);
    assert!((1.4..2.0).contains(&h), "{h}");
}

/// The robot with an in-chain twist joint halfway along each upper arm and a
/// leaf twist helper on each forearm (UE style), via `from_unordered`.
fn with_twist_bones(s: &Skeleton) -> Skeleton {
    let mut names = s.names.clone();
    let mut parents = s.parents.clone();
    let mut rest = s.rest_local.clone();
    for side in ["L", "R"] {
        let ua = s.find(&format!("upper_arm.{side}")).unwrap();
        let la = s.find(&format!("lower_arm.{side}")).unwrap();
        let half = rest[la].translation * 0.5;
        names.push(format!("upper_arm_twist.{side}"));
        parents.push(Some(ua));
        // A twisted rest frame: the lower arm's local transform compensates.
        let twist = Quat::from_rotation_x(0.7);
        rest.push(selftouch::Transform::from_rotation_translation(twist, half));
        let t = names.len() - 1;
        parents[la] = Some(t);
        rest[la].translation = twist.inverse() * half;
        rest[la].rotation = twist.inverse() * rest[la].rotation;
        names.push(format!("lowerarm_twist_01_{side}"));
        parents.push(Some(la));
        rest.push(selftouch::Transform::from_translation(Vec3::new(
            0.05, 0.0, 0.0,
        )));
    }
    Skeleton::from_unordered(names, parents, rest).unwrap().0
}

#[test]
fn twist_bones_are_skipped_by_mapping_and_carried_by_transfer() {
    let base = rig(fixture("vrm1_debug_robot").skeleton);
    let tw = rig(with_twist_bones(&base.s));
    for (x, y) in [
        ("upper_arm.L", "lower_arm.L"),
        ("upper_arm.R", "lower_arm.R"),
    ] {
        let (jx, jy) = (tw.s.find(x).unwrap(), tw.s.find(y).unwrap());
        assert_eq!(
            tw.m.bone_of_joint(jx)
                .map(|b| b.name().ends_with("UpperArm")),
            Some(true),
            "{x}"
        );
        assert_eq!(
            tw.m.bone_of_joint(jy)
                .map(|b| b.name().ends_with("LowerArm")),
            Some(true),
            "{y}"
        );
    }
    for n in ["upper_arm_twist.L", "lowerarm_twist_01_R"] {
        assert!(tw.m.unmapped.contains(&tw.s.find(n).unwrap()), "{n}");
    }
    let pose = arm_forward(&base);
    assert!(same_directions(&base, &tw, &pose, 1e-4) > 40);
    let pose = arm_forward(&tw);
    assert!(same_directions(&tw, &base, &pose, 1e-4) > 40);
}

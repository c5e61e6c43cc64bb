//! One full frame (body + fingers: 28 targets × 65 elements) per method,
//! performer → ogre, on the hand-on-belly pose built with IK.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Quat, Vec3};
use selftouch::egocentric::layout;
use selftouch::geometry::rotation_from_frames;
use selftouch::skeleton::Side;
use selftouch::solve::limbs::{apply_goals, EffectorGoal};
use selftouch::solve::rig::{limb_index, CharacterSetup, SolverRig};
use selftouch::solve::{Method, PerformerFrame, Retargeter, SolveOptions};
use selftouch::{HumanBone, Pose};

fn setup(name: &str) -> CharacterSetup {
    selftouch::build::preset(name).unwrap().1.setup
}

/// Arms down, right palm on the belly (as in tests/solve_support).
fn hand_on_belly(c: &CharacterSetup) -> Pose {
    let rig = SolverRig::new(c).unwrap();
    let mut p = Pose::rest(&c.skeleton);
    for side in Side::BOTH {
        let j = c
            .map
            .joint(if side == Side::Left {
                HumanBone::LeftUpperArm
            } else {
                HumanBone::RightUpperArm
            })
            .unwrap();
        p.local_rotations[j] = Quat::from_rotation_z(-side.sign() * 70f32.to_radians());
    }
    let mut w = vec![glam::Affine3A::IDENTITY; c.skeleton.len()];
    c.skeleton.world_transforms(&p, &mut w);
    let posed = c.body.posed(&w);
    let tri = posed.triangles[layout::trunk_front(2, 0)];
    let [a, b, cc] = tri.vertices();
    let (point, n) = ((a + b + cc) / 3.0, tri.face_normal());
    let limb = rig.limbs[limb_index(Side::Right, false)].unwrap();
    let r = rotation_from_frames(Vec3::NEG_X, Vec3::NEG_Y, Vec3::X, -n);
    let centroid = (limb.model_es[0] + limb.model_es[1] + limb.model_es[2]) / 3.0;
    let shoulder = Vec3::from(w[limb.chain.root].translation);
    let mut goals = [EffectorGoal::default(); 4];
    goals[limb_index(Side::Right, false)] = EffectorGoal {
        position_ws: point - r * centroid,
        rotation_ws: r,
        pole_ws: shoulder + Vec3::new(-0.3, -0.3, -0.1),
        active: true,
        soft_start: 1.0,
    };
    apply_goals(c, &rig, &goals, &mut w, &mut p);
    p
}

fn bench(c: &mut Criterion) {
    let perf = setup("performer");
    let ogre = setup("ogre");
    let pose = hand_on_belly(&perf);
    let mut group = c.benchmark_group("solve_frame_performer_to_ogre");
    for method in Method::ALL {
        let opts = SolveOptions {
            method,
            ..SolveOptions::default()
        };
        let mut r = Retargeter::new(perf.clone(), ogre.clone(), opts).unwrap();
        let mut frame = PerformerFrame::tracked(pose.clone(), 0.0);
        let mut t = 0.0;
        group.bench_function(method.name(), |b| {
            b.iter(|| {
                t += 1.0 / 90.0;
                frame.time_s = t;
                std::hint::black_box(r.solve(&frame).pose.root_translation)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

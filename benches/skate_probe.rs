//! Foot-skate trace of one take × avatar (issue 16): per foot, the input's
//! height statistics (m), the planted frame pairs the metric finds on the
//! input, the input's own speed over them and each method's output speed
//! there (cm/s, raw and on the 1.75 m body), plus the output foot heights.
//!
//! `cargo run --profile profiling --example skate_probe -- TAKE AVATAR [clip=N]`

use std::path::Path;

use glam::{Affine3A, Vec3};
use selftouch::eval::{PerformerSource, PreparedAvatar, PreparedTake};
use selftouch::filter::{plan_offline, FootLockParams};
use selftouch::skeleton::HumanBone;
use selftouch::solve::{Method, PerformerFrame, Retargeter, SolveOptions};

fn pct(v: &[f32], p: usize) -> f32 {
    let mut s = v.to_vec();
    s.sort_by(f32::total_cmp);
    s[(s.len() - 1) * p / 100]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(args.len() >= 3, "usage: skate_probe TAKE AVATAR [clip=N]");
    let clip: usize = args
        .get(3)
        .and_then(|a| a.strip_prefix("clip="))
        .map_or(0, |v| v.parse().expect("clip=N"));
    let take = selftouch::io::read_takes_path(Path::new(&args[1]), &Default::default())
        .expect("take")
        .swap_remove(clip);
    let ap = Path::new(&args[2]);
    let avatar = PreparedAvatar::new(
        &ap.file_stem().unwrap().to_string_lossy(),
        selftouch::io::read_avatar_path(ap).expect("avatar"),
    )
    .expect("prepared avatar");
    let pt = PreparedTake::new(take, None, PerformerSource::Skeleton, 1000).expect("take");
    let t = &pt.take;
    let dt = t.frame_time_s.max(1e-4);
    println!(
        "take '{}' {} frames dt {:.4}s h_in {:.3} on '{}' h_out {:.3}",
        t.name,
        t.frames.len(),
        dt,
        pt.height_m,
        avatar.name,
        avatar.height_m
    );
    let sk = &avatar.setup.skeleton;
    let mut outs = Vec::new();
    for m in [Method::Direct, Method::Egocentric] {
        let so = SolveOptions {
            method: m,
            ..SolveOptions::default()
        };
        let mut r = Retargeter::new(pt.performer.clone(), avatar.setup.clone(), so).expect("r");
        let fy = r.use_take_floor(t);
        println!(
            "  {}: take floor {:?}; avatar floor {:.3}, rest ankles {:?} above it, standing {:.3}",
            m.name(),
            fy,
            r.solver().setup().rest.floor_y(),
            r.solver().rig().ankle_height_m,
            r.solver().rig().standing_height_m
        );
        let mut frame = PerformerFrame::tracked(t.frames[0].clone(), 0.0);
        let mut world = vec![Affine3A::IDENTITY; sk.len()];
        let mut feet: [Vec<Vec3>; 2] = [Vec::new(), Vec::new()];
        for (i, p) in t.frames.iter().enumerate() {
            frame.pose.clone_from(p);
            frame.time_s = i as f64 * dt as f64;
            let out = r.solve(&frame);
            sk.world_transforms(&out.pose, &mut world);
            for (k, b) in [HumanBone::LeftFoot, HumanBone::RightFoot]
                .iter()
                .enumerate()
            {
                let j = avatar.setup.map.joint(*b).unwrap();
                feet[k].push(world[j].translation.into());
            }
        }
        outs.push((m, feet));
    }
    let det = FootLockParams::REFERENCE.scaled(pt.height_m);
    for (k, b) in [HumanBone::LeftFoot, HumanBone::RightFoot]
        .iter()
        .enumerate()
    {
        let input: Vec<Vec3> = pt
            .input_joints
            .iter()
            .map(|f| f[b.index()].unwrap())
            .collect();
        let ys: Vec<f32> = input.iter().map(|p| p.y).collect();
        let spans = plan_offline(&input, dt, &det);
        let pairs: Vec<usize> = spans
            .iter()
            .flat_map(|s| s.start..s.end.saturating_sub(1))
            .collect();
        let speed = |xs: &[Vec3]| -> f32 {
            let s: f32 = pairs
                .iter()
                .map(|&f| {
                    let d = xs[f + 1] - xs[f];
                    (d.x * d.x + d.z * d.z).sqrt() / dt
                })
                .sum();
            100.0 * s / pairs.len().max(1) as f32
        };
        println!(
            "{:?}: input y min {:.3} p5 {:.3} p50 {:.3} | contact_y {:.3} | spans {} pairs {} / {} | input {:.1} cm/s (x1.75/h {:.1})",
            b,
            pct(&ys, 0),
            pct(&ys, 5),
            pct(&ys, 50),
            det.contact_y_m,
            spans.len(),
            pairs.len(),
            input.len(),
            speed(&input),
            speed(&input) * 1.75 / pt.height_m
        );
        for (m, feet) in &outs {
            let oy: Vec<f32> = feet[k].iter().map(|p| p.y).collect();
            println!(
                "    {:>10}: out {:.1} cm/s (x1.75/h {:.1}); out y p5 {:.3} p50 {:.3}",
                m.name(),
                speed(&feet[k]),
                speed(&feet[k]) * 1.75 / avatar.height_m,
                pct(&oy, 5),
                pct(&oy, 50)
            );
        }
    }
}

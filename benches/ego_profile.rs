//! Profiling driver for the egocentric hot paths (the bench's inputs:
//! performer → ogre, right hand towards the belly, left hand up), for
//! instruction counting under `valgrind --tool=callgrind`, which is
//! repeatable on a loaded machine where wall-clock benches are not:
//!
//! `cargo build --profile bench --example ego_profile`
//! `valgrind --tool=callgrind target/release/examples/ego_profile [N] [dump-file]`
//!
//! Runs `encode`, `decode` and `pose` `N` times each (default 100) inside
//! `#[inline(never)]` wrappers (`run_encode`, `run_decode`, `run_pose`) so
//! callgrind reports their inclusive cost. With a dump file, writes the
//! encoded frame's active entries and the retargeted targets as text (for
//! comparing results before and after a change).

mod prelude {
    pub use selftouch::{HumanBone, HumanoidMap, Skeleton, Transform};
}
#[path = "../tests/common/humanoid.rs"]
mod humanoid;

#[path = "common/ego_scene.rs"]
mod ego_scene;

use glam::Affine3A;
use selftouch::egocentric::{decode, encode, BodyModel, EgoFrame, PosedBody, Retargeted};
use std::fmt::Write as _;
use std::hint::black_box;

#[inline(never)]
fn run_encode(n: usize, model: &BodyModel, posed: &PosedBody, frame: &mut EgoFrame) {
    for _ in 0..n {
        encode(black_box(model), black_box(posed), frame);
        black_box(&*frame);
    }
}

#[inline(never)]
fn run_decode(
    n: usize,
    frame: &EgoFrame,
    avatar: &BodyModel,
    posed: &PosedBody,
    out: &mut Retargeted,
) {
    for _ in 0..n {
        decode(black_box(frame), black_box(avatar), black_box(posed), out);
        black_box(&*out);
    }
}

#[inline(never)]
fn run_pose(n: usize, model: &BodyModel, world_from_joint: &[Affine3A], out: &mut PosedBody) {
    for _ in 0..n {
        model.pose(black_box(world_from_joint), out);
        black_box(&*out);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let ego_scene::EgoScene {
        performer: perf,
        avatar,
        performer_world_from_joint: wp,
        performer_posed: mut posed_p,
        avatar_posed: posed_a,
    } = ego_scene::ego_scene();
    run_pose(n, &perf, &wp, &mut posed_p);
    let mut frame = EgoFrame::new();
    let mut out = Retargeted::new();
    run_encode(n, &perf, &posed_p, &mut frame);
    run_decode(n, &frame, &avatar, &posed_a, &mut out);
    let active: u32 = frame.active.iter().map(|m| m.count_ones()).sum();
    eprintln!("{n} runs each; active pairs {active}");
    if let Some(path) = args.get(2) {
        let mut s = String::new();
        for j in 0..28 {
            let _ = writeln!(
                s,
                "target {j} floor {:e} {:e} active {:x}",
                frame.floor_height[j], frame.floor_weight[j], frame.active[j]
            );
            for i in 0..65 {
                let k = EgoFrame::at(j, i);
                if frame.raw_weight[k] > 0.0 {
                    let _ = writeln!(
                        s,
                        "  {i} c {:?} v {:?} d {:e} w {:e} raw {:e}",
                        frame.coords[k],
                        frame.vector_ls[k].to_array(),
                        frame.distance[k],
                        frame.weight[k],
                        frame.raw_weight[k]
                    );
                }
            }
            let _ = writeln!(
                s,
                "  out valid {} p {:?} max {:e} near {:e} dom {}",
                out.is_valid(j),
                out.position_ws[j].to_array(),
                out.max_weight[j],
                out.nearest_distance[j],
                out.dominant[j]
            );
        }
        std::fs::write(path, s).unwrap();
    }
}

//! Profiling driver for one avatar's full egocentric solve (live options),
//! the default take (assets/takes/hand_on_belly.bvh) onto the ogre, for
//! instruction counting under callgrind (repeatable on a loaded machine):
//!
//! `cargo build --release --example solve_profile`
//! `valgrind --tool=callgrind target/release/examples/solve_profile [FRAMES] [dump-file] [avatar] [take]`
//!
//! Solves the first `FRAMES` frames (default all) inside the
//! `#[inline(never)]` wrapper `run_solve`. With a dump file, writes every
//! output joint rotation and root translation as text (for comparing
//! results before and after an optimisation).

use selftouch::solve::{PerformerFrame, Retargeter, SolveOptions};
use selftouch::take::Take;
use std::fmt::Write as _;

#[inline(never)]
fn run_solve(r: &mut Retargeter, take: &Take, frames: usize, dump: bool, out: &mut String) {
    let mut frame = PerformerFrame::tracked(take.frames[0].clone(), 0.0);
    let mut its = [0u64; 2];
    for (i, p) in take.frames.iter().take(frames).enumerate() {
        frame.pose.clone_from(p);
        frame.time_s = i as f64 * take.frame_time_s as f64;
        let out_frame = std::hint::black_box(r.solve(&frame));
        its[0] += out_frame.status.iterations as u64;
        its[1] += out_frame.status.finger_iterations as u64;
        let pose = &out_frame.pose;
        if dump {
            let _ = writeln!(out, "frame {i} root {:?}", pose.root_translation.to_array());
            for q in &pose.local_rotations {
                let _ = writeln!(out, "  {:?}", q.to_array());
            }
        }
    }
    let n = frames.max(1) as f64;
    eprintln!(
        "mean iterations: limbs {:.2}, fingers {:.2}",
        its[0] as f64 / n,
        its[1] as f64 / n
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let take_path = args
        .get(4)
        .map(String::as_str)
        .unwrap_or("assets/takes/hand_on_belly.bvh");
    let take = selftouch::io::read_takes_path(std::path::Path::new(take_path), &Default::default())
        .expect("a readable take")
        .swap_remove(0);
    let frames: usize = args
        .get(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(take.frames.len());
    let avatar = args.get(3).map(String::as_str).unwrap_or("ogre");
    // The characters every driver builds (meshes calibrated).
    let performer = selftouch::build::performer_of_take(&take, &Default::default())
        .unwrap()
        .setup;
    let setup = selftouch::build::preset(avatar).unwrap().1.setup;
    let mut r = Retargeter::new(performer, setup, SolveOptions::default()).unwrap();
    let mut out = String::new();
    run_solve(&mut r, &take, frames, args.len() > 2, &mut out);
    eprintln!("{frames} frames solved");
    if let Some(path) = args.get(2) {
        std::fs::write(path, out).unwrap();
    }
}

//! `Retargeter::solve` allocates nothing after warm-up (a counting global
//! allocator; this file holds only this test so nothing else allocates
//! concurrently while counting).

mod solve_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use selftouch::solve::{Method, PerformerFrame, Retargeter, SolveOptions, Tracking};
use solve_support::*;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn solve_does_not_allocate_after_warm_up() {
    let perf = character("performer");
    let ogre = character("ogre");
    let poses = [
        hand_on_belly(&perf),
        clap(&perf),
        shush(&perf),
        crouch(&perf),
    ];
    let mut frames: Vec<PerformerFrame> = poses
        .iter()
        .enumerate()
        .map(|(i, p)| PerformerFrame::tracked(p.clone(), i as f64 / 90.0))
        .collect();
    // A NaN frame and a lost hand exercise the repair paths too.
    let mut bad = frames[0].clone();
    bad.pose.local_rotations[3] = glam::Quat::NAN;
    bad.tracking = Tracking {
        hands: [false, true],
        ..Tracking::ALL
    };
    frames.push(bad);
    for method in Method::ALL {
        let opts = SolveOptions {
            method,
            measure_time: true,
            ..SolveOptions::default()
        };
        let mut r = Retargeter::new(perf.setup.clone(), ogre.setup.clone(), opts).unwrap();
        for (k, f) in frames.iter().enumerate() {
            let mut f = f.clone();
            f.time_s = k as f64 / 90.0;
            r.solve(&f);
        }
        let before = ALLOCS.load(Ordering::SeqCst);
        for round in 0..3 {
            for (k, f) in frames.iter_mut().enumerate() {
                f.time_s = (10 + round * frames_len() + k) as f64 / 90.0;
                let out = r.solve(f);
                assert!(out.pose.is_finite());
            }
        }
        let after = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{}: {} allocations in 15 solves",
            method.name(),
            after - before
        );
    }
}

fn frames_len() -> usize {
    5
}

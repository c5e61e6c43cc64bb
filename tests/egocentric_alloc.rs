//! encode, pose and decode allocate nothing once their outputs exist: a
//! counting global allocator (in a test binary of its own, so no other test
//! allocates concurrently) sees zero allocations across many frames.

mod prelude {
    pub use selftouch::{HumanBone, HumanoidMap, Skeleton, Transform};
}
#[path = "common/humanoid.rs"]
mod humanoid;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{Affine3A, Quat};
use selftouch::egocentric::{
    decode, encode, BodyModel, EgoFrame, Measurements, PosedBody, Retargeted,
};
use selftouch::Pose;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the measuring thread counts (the harness's own threads may allocate).
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTING.with(|c| c.get()) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn encode_pose_decode_do_not_allocate() {
    let (ps, pm) = humanoid::test_humanoid(1.0, &[]);
    let (as_, am) = humanoid::test_humanoid(1.3, &["Ring"]);
    let perf = BodyModel::from_skeleton_anthropometric(&ps, &pm, &Measurements::default()).unwrap();
    let avatar =
        BodyModel::from_skeleton_anthropometric(&as_, &am, &Measurements::default()).unwrap();
    let mut pose_p = Pose::rest(&ps);
    let pose_a = Pose::rest(&as_);
    let mut wp = vec![Affine3A::IDENTITY; ps.len()];
    let mut wa = vec![Affine3A::IDENTITY; as_.len()];
    let mut posed_p = PosedBody::new(&perf);
    let mut posed_a = PosedBody::new(&avatar);
    let mut frame = EgoFrame::new();
    let mut out = Retargeted::new();
    let elbow = ps.find("rightLowerArm").unwrap();

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    for k in 0..50 {
        pose_p.local_rotations[elbow] = Quat::from_rotation_y(-0.03 * k as f32);
        ps.world_transforms(&pose_p, &mut wp);
        as_.world_transforms(&pose_a, &mut wa);
        perf.pose(&wp, &mut posed_p);
        avatar.pose(&wa, &mut posed_a);
        encode(&perf, &posed_p, &mut frame);
        decode(&frame, &avatar, &posed_a, &mut out);
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    // Control: the counter does see an allocation on this thread.
    let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    drop(v);
    COUNTING.with(|c| c.set(false));
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        after + 1,
        "the counting allocator works"
    );
    // The loop really ran: targets were produced.
    assert!(
        out.valid.count_ones() >= 26,
        "valid targets: {}",
        out.valid.count_ones()
    );
    assert_eq!(after - before, 0, "allocations during 50 frames");
}

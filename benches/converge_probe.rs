//! Probe of the live limb loop on one take × avatar (the eval's
//! preparation): jitter ratio per joint group, loop statistics, for option
//! variants given on the command line.
//!
//! `cargo run --profile profiling --example converge_probe -- TAKE.bvh AVATAR.glb [key=value…]`

use std::path::Path;

use glam::Vec3;
use selftouch::eval::{PerformerSource, PreparedAvatar, PreparedTake};
use selftouch::generate::{generate, Morphology};
use selftouch::metrics::mean_jerk;
use selftouch::skeleton::{HumanBone, HUMAN_BONE_COUNT};
use selftouch::solve::{PerformerFrame, Retargeter, SolveOptions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let take_path = Path::new(&args[1]);
    let avatar_path = Path::new(&args[2]);
    let mut opts = SolveOptions::default();
    let mut trace = false;
    let mut trace_every = 1usize;
    for kv in &args[3..] {
        let (k, v) = kv.split_once('=').expect("key=value");
        let f = || v.parse::<f32>().unwrap();
        let b = || v == "1" || v == "true";
        match k {
            "alpha" => opts.limbs.attraction = f(),
            "tol" => opts.limbs.tolerance_m = f(),
            "cap" => opts.limbs.max_iterations = f() as u8,
            "cold" => opts.limbs.cold_max_iterations = f() as u8,
            "acc" => opts.limbs.accelerate = b(),
            "warm" => opts.warm_start = b(),
            "filter" => opts.filter_targets = b(),
            "lock" => opts.foot_lock = b(),
            "fingers" => opts.fingers = b(),
            "anchor" => opts.limbs.anchor_feet = b(),
            "asoft" => opts.limbs.arm_soft_reach = f(),
            "lsoft" => opts.limbs.leg_soft_reach = f(),
            "seq" => opts.limbs.legs_then_arms = b(),
            "method" => opts.method = v.parse().unwrap(),
            "trace" => {
                trace = true;
                trace_every = f() as usize;
            }
            _ => panic!("unknown key {k}"),
        }
    }
    let take = selftouch::io::read_takes_path(take_path, &Default::default())
        .unwrap()
        .swap_remove(0);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let performer = selftouch::io::read_avatar_path(&root.join("avatars/performer.glb")).unwrap();
    let generated = generate(&Morphology::preset("performer").unwrap(), "performer").unwrap();
    let prepared = PreparedTake::new(
        take,
        None,
        PerformerSource::Avatar {
            avatar: &performer,
            generated: Some(&generated),
        },
        1000,
    )
    .unwrap();
    let stem = avatar_path
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .to_string();
    let avatar =
        PreparedAvatar::new(&stem, selftouch::io::read_avatar_path(avatar_path).unwrap()).unwrap();
    let mut r = Retargeter::new(prepared.performer.clone(), avatar.setup.clone(), opts).unwrap();
    let t = &prepared.take;
    let dt = t.frame_time_s.max(1e-4);
    let sk = &avatar.setup.skeleton;
    let mut world = vec![glam::Affine3A::IDENTITY; sk.len()];
    let mut out_joints: Vec<Vec<Option<Vec3>>> = Vec::new();
    let mut frame = PerformerFrame::tracked(t.frames[0].clone(), 0.0);
    let (mut its, mut conv) = (0u64, 0u64);
    let mut hist = [0u32; 64];
    let arm_targets: Vec<usize> = r
        .solver()
        .rig()
        .limbs
        .iter()
        .flatten()
        .filter(|l| !l.leg)
        .flat_map(|l| {
            l.targets[..l.target_count]
                .iter()
                .copied()
                .chain([l.mid_target])
        })
        .collect();
    let mut tg: Vec<Vec3> = Vec::new();
    for (i, p) in t.frames.iter().enumerate() {
        frame.pose.clone_from(p);
        frame.time_s = i as f64 * dt as f64;
        let out = r.solve(&frame);
        its += out.status.iterations as u64;
        conv += out.status.converged as u64;
        hist[out.status.iterations.min(63) as usize] += 1;
        sk.world_transforms(&out.pose, &mut world);
        tg.extend(arm_targets.iter().map(|&j| r.solver().targets()[j]));
        out_joints.push(
            (0..HUMAN_BONE_COUNT)
                .map(|b| avatar.setup.map.joint_of[b].map(|j| Vec3::from(world[j].translation)))
                .collect(),
        );
        if trace && i % trace_every == 0 {
            trace_frame(&mut r, &frame, i, &opts);
        }
    }
    let n = t.frames.len() as f32;
    let common: Vec<usize> = (0..HUMAN_BONE_COUNT)
        .filter(|&b| prepared.input_joints[0][b].is_some() && out_joints[0][b].is_some())
        .collect();
    let group = |name: &str| -> Vec<usize> {
        common
            .iter()
            .copied()
            .filter(|&b| {
                let bn = format!("{:?}", HumanBone::ALL[b]);
                match name {
                    "all" => true,
                    "fingers" => ["Thumb", "Index", "Middle", "Ring", "Little"]
                        .iter()
                        .any(|d| bn.contains(d)),
                    "arms" => ["UpperArm", "LowerArm", "Hand"]
                        .iter()
                        .any(|d| bn.contains(d)),
                    "elbows" => bn.contains("LowerArm"),
                    "hands" => bn.ends_with("Hand"),
                    "legs" => ["UpperLeg", "LowerLeg", "Foot", "Toes"]
                        .iter()
                        .any(|d| bn.contains(d)),
                    _ => ![
                        "Thumb", "Index", "Middle", "Ring", "Little", "UpperArm", "LowerArm",
                        "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes",
                    ]
                    .iter()
                    .any(|d| bn.contains(d)),
                }
            })
            .collect()
    };
    let mut line = format!("it {:.2} conv {:.3} |", its as f32 / n, conv as f32 / n);
    // Height-normalised mean jerk of a joint group, (output, input).
    let jerks = |bones: &[usize]| -> (f32, f32) {
        let flat = |js: &Vec<Vec<Option<Vec3>>>| -> Vec<Vec3> {
            js.iter()
                .flat_map(|f| bones.iter().map(move |&b| f[b].unwrap_or(Vec3::ZERO)))
                .collect()
        };
        (
            mean_jerk(&flat(&out_joints), bones.len(), dt).unwrap() / avatar.height_m,
            mean_jerk(&flat(&prepared.input_joints), bones.len(), dt).unwrap() / prepared.height_m,
        )
    };
    for g in ["all", "arms", "elbows", "hands", "fingers", "legs", "trunk"] {
        let bones = group(g);
        if bones.is_empty() {
            continue;
        }
        let (jo, ji) = jerks(&bones);
        line += &format!(" {g} {:.3}", (jo + 0.01) / (ji + 0.01));
    }
    let jt = mean_jerk(&tg, arm_targets.len(), dt).unwrap() / avatar.height_m;
    line += &format!(" armtargets_abs {jt:.1}");
    for g in ["hands", "elbows"] {
        let (jo, ji) = jerks(&group(g));
        line += &format!(" {g}_abs out {jo:.1} in {ji:.1}");
    }
    let h: Vec<String> = hist
        .iter()
        .enumerate()
        .filter(|(_, &c)| c > 0)
        .map(|(i, c)| format!("{i}:{c}"))
        .collect();
    println!("{line} | hist {}", h.join(" "));
}

/// Re-runs this frame's limb loop (cold, plain) with caps 1..=K and prints,
/// per iteration, the largest target move, its target, residual and
/// dominant element.
fn trace_frame(r: &mut Retargeter, frame: &PerformerFrame, i: usize, opts: &SolveOptions) {
    use selftouch::egocentric::layout::BODY_TARGET_COUNT;
    use selftouch::solve::limbs::{converge, AvatarScratch};
    const K: u8 = 24;
    let (e, s) = r.parts_mut();
    let state = e.encode(frame).clone();
    let setup = s.setup().clone();
    let rig = s.rig().clone();
    let mut scratch = AvatarScratch::new(&setup);
    let mut rs = selftouch::skeleton::rest::RestScratch::new(setup.skeleton.len());
    let mut init = selftouch::skeleton::Pose::rest(&setup.skeleton);
    selftouch::solve::init::initialise(
        &setup.skeleton,
        &setup.rest,
        &state.canonical,
        &mut rs,
        &mut init,
    );
    let mut prev: Option<[Vec3; 28]> = None;
    let mut line = format!("f{i}:");
    for k in 1..=K {
        let mut params = opts.limbs;
        params.max_iterations = k;
        params.cold_max_iterations = k;
        params.tolerance_m = 0.0;
        let mut pose = init.clone();
        let m: u32 = std::env::var("MASK")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(15);
        let active = [m & 1 != 0, m & 2 != 0, m & 4 != 0, m & 8 != 0];
        converge(
            &setup,
            &rig,
            &state.ego,
            &params,
            active,
            None,
            &mut scratch,
            &mut pose,
        );
        let a = scratch.attracted;
        if let Some(p) = prev {
            let (mut best, mut bj) = (0.0f32, 0usize);
            for j in 0..BODY_TARGET_COUNT {
                let d = (a[j] - p[j]).length();
                if d > best {
                    best = d;
                    bj = j;
                }
            }
            let ret = &scratch.retargeted;
            line += &format!(
                " {k}:{:.2}mm@t{bj}(e{} λ{:.2} r{:.2})",
                best * 1e3,
                ret.dominant[bj],
                ret.max_weight[bj],
                (ret.position_ws[bj] - a[bj]).length() * 1e3
            );
        }
        prev = Some(a);
    }
    println!("{line}");
}

//! Stage-by-stage trace of where a take's retargeted pose leaves the
//! `direct` pose (issue 16, "measure before you fix"), on one take × avatar
//! prepared as the eval prepares them (performer from the take's own
//! skeleton unless it is the generated performer's rig).
//!
//! Per stage, the pose distortion against the input's canonical rotations
//! (the eval's definition, [`selftouch::metrics::canonical_distortion_deg`]),
//! per joint group, degrees, mean over frames:
//! `direct` (Eq. 2 init = the direct pose) → limb loop after 1 iteration →
//! limb loop at its cap (stateless, no fingers) → + finger loop (stateless)
//! → live (filters, foot lock, fingers) → offline. Then the encode/decode
//! gap: how far the retro-projected body targets lie (cm) from where the
//! direct pose puts the avatar's own targets, per target group — what the
//! limb loop pulls the limbs towards.
//!
//! `cargo run --profile profiling --example stage_probe -- TAKE AVATAR [clip=N]`
//! (`clip=N`: the N-th take of a file carrying several, default 0; `TAKE`
//! may be the avatar itself to retarget its own clips onto it.)

use std::path::Path;

use glam::Affine3A;
use selftouch::egocentric::{decode_targets, PosedBody, Retargeted, BODY_TARGETS};
use selftouch::eval::{PerformerSource, PreparedAvatar, PreparedTake};
use selftouch::metrics::canonical_distortion_deg;
use selftouch::skeleton::rest::{CanonicalPose, RestScratch};
use selftouch::skeleton::{HumanBone, Pose, Side};
use selftouch::solve::kinematics::PoseTracker;
use selftouch::solve::rig::CharacterSetup;
use selftouch::solve::{limbs, Method, Retargeter, SolveOptions, SolverRig};
use selftouch::solve::{PerformerEncoder, PerformerFrame};

/// Joint groups of the trace.
const GROUPS: [&str; 9] = [
    "trunk", "shoulder", "upperArm", "lowerArm", "hand", "upperLeg", "lowerLeg", "foot", "fingers",
];

fn group_of(b: HumanBone) -> Option<usize> {
    if b.finger().is_some() {
        return Some(8);
    }
    let n = b.name();
    let base = n
        .strip_prefix("left")
        .or_else(|| n.strip_prefix("right"))
        .unwrap_or(n);
    Some(match base {
        "hips" | "spine" | "chest" | "upperChest" | "neck" | "head" => 0,
        "Shoulder" => 1,
        "UpperArm" => 2,
        "LowerArm" => 3,
        "Hand" => 4,
        "UpperLeg" => 5,
        "LowerLeg" => 6,
        "Foot" | "Toes" => 7,
        _ => return None,
    })
}

/// Mean distortion per group over frames, degrees (NaN where no bone).
fn per_group(input: &[CanonicalPose], out: &[CanonicalPose]) -> [f32; 10] {
    let mut g = [f32::NAN; 10];
    for (k, v) in g.iter_mut().enumerate().take(9) {
        let bones: Vec<HumanBone> = HumanBone::ALL
            .into_iter()
            .filter(|b| group_of(*b) == Some(k))
            .collect();
        let mut sum = 0.0;
        let mut n = 0;
        for (a, b) in input.iter().zip(out) {
            if let Ok(d) = selftouch::metrics::canonical_distortion_bones_deg(a, b, &bones) {
                sum += d;
                n += 1;
            }
        }
        if n > 0 {
            *v = sum / n as f32;
        }
    }
    g[9] = canonical_distortion_deg(input, out).unwrap_or(f32::NAN);
    g
}

fn canon(setup: &CharacterSetup, poses: &[Pose]) -> Vec<CanonicalPose> {
    let mut s = RestScratch::new(setup.skeleton.len());
    poses
        .iter()
        .map(|p| {
            let mut c = CanonicalPose::t_pose(1.0);
            setup.rest.to_canonical(&setup.skeleton, p, &mut s, &mut c);
            c
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(args.len() >= 3, "usage: stage_probe TAKE AVATAR [clip=N]");
    let mut clip = 0usize;
    let mut detail = false;
    let mut breakdown: Option<usize> = None;
    for kv in &args[3..] {
        match kv.split_once('=') {
            Some(("clip", v)) => clip = v.parse().expect("clip=N"),
            Some(("detail", v)) => detail = v == "1",
            Some(("target", v)) => breakdown = Some(v.parse().expect("target=J")),
            _ => panic!("unknown argument {kv}"),
        }
    }
    let take = selftouch::io::read_takes_path(Path::new(&args[1]), &Default::default())
        .expect("take")
        .swap_remove(clip);
    let avatar_path = Path::new(&args[2]);
    let stem = avatar_path
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .to_string();
    let avatar = PreparedAvatar::new(
        &stem,
        selftouch::io::read_avatar_path(avatar_path).expect("avatar"),
    )
    .expect("prepared avatar");
    let prepared =
        PreparedTake::new(take, None, PerformerSource::Skeleton, 1000).expect("prepared take");
    let t = &prepared.take;
    let dt = t.frame_time_s.max(1e-4) as f64;
    let input: Vec<CanonicalPose> = prepared.input_canonical.clone();
    println!(
        "take '{}' ({} frames) on '{}'",
        t.name,
        t.frames.len(),
        avatar.name
    );
    let setup = &avatar.setup;
    let rig = SolverRig::new(setup).expect("rig");
    println!(
        "avatar: hips height {:.3} m, standing height {:.3} m, leg lengths L {:.3} R {:.3} m",
        setup.rest.rest_hips_height(),
        rig.standing_height_m,
        leg_length(setup, Side::Left),
        leg_length(setup, Side::Right)
    );
    let perf = &prepared.performer;
    println!(
        "performer: hips height {:.3} m, leg lengths L {:.3} R {:.3} m",
        perf.rest.rest_hips_height(),
        leg_length(perf, Side::Left),
        leg_length(perf, Side::Right)
    );
    // Stages by hand (stateless): direct, 1 iteration, capped loop.
    let mut enc = PerformerEncoder::new(perf.clone()).expect("encoder");
    let floor = selftouch::skeleton::rest::frames_floor_y(&t.skeleton, &perf.map, &t.frames);
    if let Some(y) = floor {
        enc.set_floor_y(y);
    }
    println!(
        "take floor {floor:?} m, performer rest ground {:.3} m",
        perf.rest.ground_y()
    );
    let mut rs = RestScratch::new(setup.skeleton.len());
    let mut scratch = limbs::AvatarScratch::new(setup);
    let params = limbs::LimbParams::DEFAULT;
    let (mut direct, mut one, mut capped) = (Vec::new(), Vec::new(), Vec::new());
    let mut gap = [[0.0f32; 2]; 4];
    let mut posed = PosedBody::new(&setup.body);
    posed.floor_y = setup.rest.floor_y();
    let attached = selftouch::solve::avatar_solver::attached_limbs(setup, &rig);
    let mut tracker = PoseTracker::new(setup.skeleton.len());
    let mut ret = Retargeted::new();
    let mut world = vec![Affine3A::IDENTITY; setup.skeleton.len()];
    for (i, p) in t.frames.iter().enumerate() {
        let st = enc
            .encode(&PerformerFrame::tracked(p.clone(), i as f64 * dt))
            .clone();
        let mut pose = Pose::rest(&setup.skeleton);
        selftouch::solve::init::initialise(
            &setup.skeleton,
            &setup.rest,
            &st.canonical,
            &mut rs,
            &mut pose,
        );
        direct.push(pose.clone());
        // The gap: retro-projection at the direct pose vs its own targets.
        setup.skeleton.world_transforms(&pose, &mut world);
        tracker.pose(&setup.body, &world, &mut posed);
        decode_targets(&st.ego, &setup.body, &posed, BODY_TARGETS, &mut ret);
        for j in 0..selftouch::egocentric::layout::BODY_TARGET_COUNT {
            if !ret.is_valid(j) {
                continue;
            }
            let d = (ret.position_ws[j] - posed.targets_ws[j]).length();
            if detail && i == 0 {
                println!(
                    "  target {j:2}: direct {:6.3?} decoded {:6.3?} nearest {:.3} m, max λ {:.2}",
                    posed.targets_ws[j],
                    ret.position_ws[j],
                    ret.nearest_distance[j],
                    ret.max_weight[j]
                );
            }
            let g = target_group(j);
            gap[g][0] += d;
            gap[g][1] += 1.0;
        }
        if detail && i == 0 {
            let mut w = vec![Affine3A::IDENTITY; perf.skeleton.len()];
            perf.skeleton.world_transforms(p, &mut w);
            let lowest = w
                .iter()
                .map(|m| m.translation.y)
                .fold(f32::INFINITY, f32::min);
            println!(
                "frame 0: canonical hips {:?}, performer lowest joint y {lowest:.3} m, rest lowest {:.3} m",
                st.canonical.hips_position,
                perf.skeleton
                    .rest_positions()
                    .iter()
                    .map(|p| p.y)
                    .fold(f32::INFINITY, f32::min)
            );
        }
        if let (Some(j), 0) = (breakdown, i) {
            element_breakdown(&st.ego, setup, &posed, j);
        }
        for (cap, out) in [(1u8, &mut one), (params.cold_max_iterations, &mut capped)] {
            let mut q = pose.clone();
            let lp = limbs::LimbParams {
                max_iterations: cap,
                cold_max_iterations: cap,
                ..params
            };
            limbs::converge(
                setup,
                &rig,
                &st.ego,
                &lp,
                attached,
                None,
                &mut scratch,
                &mut q,
            );
            out.push(q);
        }
    }
    let run = |opts: SolveOptions| -> Vec<Pose> {
        let mut r = Retargeter::new(perf.clone(), setup.clone(), opts).expect("retargeter");
        r.solve_take(t).expect("solve")
    };
    let stateless = SolveOptions::stateless(Method::Egocentric);
    let fingers = run(stateless);
    let live = run(SolveOptions::default());
    let offline = run(SolveOptions {
        offline: true,
        ..SolveOptions::default()
    });
    print!("{:28}", "stage \\ group (deg)");
    for g in GROUPS {
        print!("{g:>9}");
    }
    println!("{:>9}", "all");
    for (name, poses) in [
        ("direct (Eq.2 init)", &direct),
        ("limb loop, 1 iteration", &one),
        ("limb loop, capped", &capped),
        ("+ fingers (stateless)", &fingers),
        ("live (filters, lock)", &live),
        ("offline", &offline),
    ] {
        let g = per_group(&input, &canon(setup, poses));
        print!("{name:28}");
        for v in g {
            print!("{v:9.2}");
        }
        println!();
    }
    println!("retro-projection at the direct pose minus the direct pose's own targets (cm, mean):");
    for (g, name) in ["palms+dorsum", "soles", "elbows", "knees"]
        .iter()
        .enumerate()
    {
        println!("  {name:14} {:6.2}", 100.0 * gap[g][0] / gap[g][1].max(1.0));
    }
}

/// Per contributing element of target `j`: its weight and its own
/// prediction `x'_i + R'_i v τ'/τ` (decoded alone, floor term removed), and
/// that prediction's offset from the direct pose's target.
fn element_breakdown(
    ego: &selftouch::egocentric::EgoFrame,
    setup: &CharacterSetup,
    posed: &PosedBody,
    j: usize,
) {
    use selftouch::egocentric::layout::ELEMENT_COUNT;
    use selftouch::egocentric::EgoFrame;
    let mut rows = Vec::new();
    for i in 0..ELEMENT_COUNT {
        if ego.active[j] >> i & 1 == 0 {
            continue;
        }
        let mut one = ego.clone();
        one.active[j] = 1u128 << i;
        one.floor_weight[j] = 0.0;
        let mut r = Retargeted::new();
        decode_targets(&one, &setup.body, posed, 1 << j, &mut r);
        if !r.is_valid(j) {
            continue;
        }
        let k = EgoFrame::at(j, i);
        rows.push((
            ego.weight[k],
            i,
            r.position_ws[j] - posed.targets_ws[j],
            ego.distance[k],
            ego.tau[k],
            setup.body.tau(j, i),
        ));
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!(
        "target {j}: floor λ {:.2}, h {:.3} m; elements by weight (λ, id, prediction − direct (m), |v| m, τ m, τ' m):",
        ego.floor_weight[j], ego.floor_height[j]
    );
    for (w, i, d, v, t, t2) in rows.iter().take(12) {
        println!("  {w:.3} {i:2} {d:6.3?} {v:.3} {t:.3} {t2:.3}");
    }
}

/// Target group of body target `j`: 0 hands, 1 soles, 2 elbows, 3 knees.
fn target_group(j: usize) -> usize {
    use selftouch::egocentric::layout as l;
    for side in Side::BOTH {
        if l::palm_targets(side).contains(&j) || l::dorsum_target(side) == j {
            return 0;
        }
        if l::sole_targets(side).contains(&j) {
            return 1;
        }
        if l::elbow_target(side) == j {
            return 2;
        }
        if l::knee_target(side) == j {
            return 3;
        }
    }
    0
}

/// Hip → knee → ankle rest length of one leg, metres.
fn leg_length(setup: &CharacterSetup, side: Side) -> f32 {
    let p = setup.skeleton.rest_positions();
    let j = |b: HumanBone| setup.map.joint(b).map(|k| p[k]);
    let (u, l, f) = match side {
        Side::Left => (
            HumanBone::LeftUpperLeg,
            HumanBone::LeftLowerLeg,
            HumanBone::LeftFoot,
        ),
        Side::Right => (
            HumanBone::RightUpperLeg,
            HumanBone::RightLowerLeg,
            HumanBone::RightFoot,
        ),
    };
    match (j(u), j(l), j(f)) {
        (Some(a), Some(b), Some(c)) => (b - a).length() + (c - b).length(),
        _ => f32::NAN,
    }
}

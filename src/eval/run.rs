//! One evaluation job: a prepared take on a prepared avatar with one method,
//! live or offline, measured by every metric of [`super`].

use std::time::Instant;

use glam::{Affine3A, Vec3};
use serde::Serialize;

use crate::egocentric::layout::{ELEMENT_COUNT, TARGET_COUNT};
use crate::error::{Error, Result};
use crate::filter::FootLockParams;
use crate::generate::Region;
use crate::metrics::{
    bones_adjacent, canonical_distortion_deg, foot_skate, jitter_ratio, PenetrationReport,
    CONTACT_DISTANCE_M,
};
use crate::skeleton::rest::{CanonicalPose, RestScratch};
use crate::skeleton::{HumanBone, Pose, HUMAN_BONE_COUNT};
use crate::solve::{Method, PerformerEncoder, PerformerFrame, Retargeter, SolveOptions};

use super::location::expected_vertex;
use super::penetration::{PenetrationBreakdown, PenetrationBvhs};
use super::prepare::{PreparedAvatar, PreparedTake};
use super::regions::{element_regions, target_region};
use super::truth::{coarse_floor, coarse_near, PairSide};

/// How to run a job.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalOptions {
    /// The method.
    pub method: Method,
    /// Offline (look-ahead) solving instead of live.
    pub offline: bool,
    /// The solver's arm clearance ([`SolveOptions::clearance`], off by
    /// default; `selftouch eval --clearance`).
    pub clearance: bool,
}

/// The measurements of one take × avatar × method (JSON field names are
/// the issue's; `None` serialises as `null`: the metric does not apply).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalRecord {
    /// Take name.
    pub take: String,
    /// Avatar name.
    pub avatar: String,
    /// Method name (`egocentric`, `direct`, `scaled-ik`).
    pub method: String,
    /// Whether the take was solved offline.
    pub offline: bool,
    /// The take's category (`semantic`, `self_contact`, `ground`,
    /// `control`, `locomotion`, or `unknown` for detected truth).
    pub kind: String,
    /// `document` or `coarse` (where the ground truth came from).
    pub truth: String,
    /// Frames in the take.
    pub frames: usize,
    /// Frames the mesh metrics were evaluated on (every stride-th).
    pub mesh_frames: usize,
    /// Frames where the ground truth has at least one contact.
    pub contact_frames: usize,
    /// Share of ground-truth (pair, frame) contacts that are within 1.5 cm
    /// on the avatar's skinned mesh (evaluated frames only).
    pub contact_recall: Option<f32>,
    /// The same on the avatar's coarse surface (pairs it can express).
    pub contact_recall_coarse: Option<f32>,
    /// Mean distance between where a recalled contact lands on the avatar
    /// and where the document's location maps, cm.
    pub location_error_cm: Option<f32>,
    /// Mean number per evaluated frame of region pairs within 1.5 cm on the
    /// avatar that the performer did not bring within 3 cm, are not in the
    /// ground truth and are not anatomically adjacent.
    pub false_contacts: f32,
    /// Share of the hand and forearm vertices inside the rest of the body,
    /// over the evaluated frames.
    pub penetration_ratio: Option<f32>,
    /// Deepest such vertex, cm.
    pub penetration_max_cm: Option<f32>,
    /// Share of finger vertices inside other fingers or the palms.
    pub finger_penetration_ratio: Option<f32>,
    /// Deepest such vertex, cm.
    pub finger_penetration_max_cm: Option<f32>,
    /// Output mean jerk over the input's, both normalised by height.
    pub jitter_ratio: Option<f32>,
    /// Mean horizontal foot speed over input-planted frames, cm/s on a
    /// 1.75 m body.
    pub foot_skate_cm_s: Option<f32>,
    /// Mean joint-angle deviation from the captured pose, degrees.
    pub distortion_deg: Option<f32>,
    /// Median solve time per frame, µs (offline: total / frames).
    pub solve_median_us: Option<f32>,
    /// Live egocentric: mean limb-loop iterations per frame (`None`
    /// offline and for the baselines).
    pub limb_iterations_mean: Option<f32>,
    /// Live egocentric: share of frames whose limb loop met its
    /// convergence criterion before the cap.
    pub limb_converged_share: Option<f32>,
    /// The same hand and forearm measure on the avatar's bind pose (what
    /// its own shape puts inside itself before any motion, e.g. arms
    /// resting in wide hips).
    pub penetration_ratio_bind: Option<f32>,
    /// The same measure on the input, on the performer's own body mesh
    /// (see [`super::PreparedTake::input_penetration`]).
    pub penetration_ratio_input: Option<f32>,
    /// Where the inside hand and forearm vertices are: per (query region,
    /// nearest target region), the share of all hand and forearm query
    /// vertices over the evaluated frames, largest first (the entries sum
    /// to `penetration_ratio`).
    pub penetration_by_region: Vec<PenetrationShare>,
    /// Wall time of the solve, ms.
    pub solve_ms: f32,
    /// Wall time of the mesh metrics, ms.
    pub mesh_ms: f32,
    /// Ground-truth pairs the avatar cannot show (a region it lacks).
    pub unmeasured_pairs: Vec<String>,
    /// Notes from the set-up.
    pub notes: Vec<String>,
}

/// One entry of [`EvalRecord::penetration_by_region`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PenetrationShare {
    /// The hand or forearm region whose vertices are inside.
    pub region: String,
    /// The body region nearest to them (where they went in).
    pub into: String,
    /// Their share of all hand and forearm query vertices.
    pub share: f32,
    /// The deepest of them, cm.
    pub max_cm: f32,
}

fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

/// Live loop statistics of [`solve`]: (mean limb iterations, converged
/// share), egocentric live only.
type LoopStats = Option<(f32, f32)>;

/// The poses the evaluation measures for `take` on `avatar` with `opts`
/// (what [`evaluate`] solves): for checking that every driver gives the
/// same frames.
///
/// # Errors
/// When the solver cannot be built for the pair.
pub fn solved_poses(
    take: &PreparedTake,
    avatar: &PreparedAvatar,
    opts: &EvalOptions,
) -> Result<Vec<Pose>> {
    Ok(solve(take, avatar, opts)?.0)
}

/// Solves the take, returning the poses, the per-frame solve times (µs)
/// and the live loop statistics.
fn solve(
    take: &PreparedTake,
    avatar: &PreparedAvatar,
    opts: &EvalOptions,
) -> Result<(Vec<Pose>, Vec<f32>, LoopStats)> {
    let so = SolveOptions {
        method: opts.method,
        offline: opts.offline,
        clearance: opts.clearance,
        measure_time: true,
        ..SolveOptions::default()
    };
    let mut r = Retargeter::new(take.performer.clone(), avatar.setup.clone(), so)?;
    let t = &take.take;
    // Live solves frame by frame but knows the take: stand on its floor
    // as `solve_take` does.
    r.use_take_floor(t);
    if opts.offline {
        let t0 = Instant::now();
        let poses = r.solve_take(t)?;
        let us = t0.elapsed().as_secs_f32() * 1e6 / t.frames.len().max(1) as f32;
        return Ok((poses, vec![us], None));
    }
    let dt = t.frame_time_s.max(1e-4) as f64;
    let mut frame = PerformerFrame::tracked(t.frames[0].clone(), 0.0);
    let (mut poses, mut times) = (Vec::with_capacity(t.frames.len()), Vec::new());
    let (mut iterations, mut converged) = (0u64, 0u64);
    for (i, p) in t.frames.iter().enumerate() {
        frame.pose.clone_from(p);
        frame.time_s = i as f64 * dt;
        let out = r.solve(&frame);
        if let Some(us) = out.status.solve_us {
            times.push(us);
        }
        iterations += u64::from(out.status.iterations);
        converged += u64::from(out.status.converged);
        poses.push(out.pose.clone());
    }
    let n = t.frames.len().max(1) as f32;
    let stats =
        (opts.method == Method::Egocentric).then(|| (iterations as f32 / n, converged as f32 / n));
    Ok((poses, times, stats))
}

/// Runs one job (see the module docs of [`super`] for each metric).
///
/// # Errors
/// When the solver cannot be built for this pair (e.g. the avatar lacks
/// arms or legs) or a pose cannot be skinned; the context names the take
/// and avatar.
pub fn evaluate(
    take: &PreparedTake,
    avatar: &PreparedAvatar,
    opts: &EvalOptions,
) -> Result<EvalRecord> {
    let ctx = |e: Error| {
        Error::invalid(
            format!(
                "take '{}' on '{}' ({})",
                take.take.name,
                avatar.name,
                opts.method.name()
            ),
            e.to_string(),
        )
    };
    let t_solve = Instant::now();
    let (poses, times, loop_stats) = solve(take, avatar, opts).map_err(ctx)?;
    let solve_ms = t_solve.elapsed().as_secs_f32() * 1e3;
    let t = &take.take;
    let n = poses.len();
    let dt = t.frame_time_s.max(1e-4);
    let sk = &avatar.setup.skeleton;
    let amap = &avatar.setup.map;
    // Per-frame FK and canonical poses of the output.
    let mut world = vec![Affine3A::IDENTITY; sk.len()];
    let mut scratch = RestScratch::new(sk.len());
    let mut out_joints: Vec<Vec<Option<Vec3>>> = Vec::with_capacity(n);
    let mut out_canon: Vec<CanonicalPose> = Vec::with_capacity(n);
    for pose in &poses {
        sk.world_transforms(pose, &mut world);
        out_joints.push(
            (0..HUMAN_BONE_COUNT)
                .map(|b| amap.joint_of[b].map(|j| Vec3::from(world[j].translation)))
                .collect(),
        );
        let mut c = CanonicalPose::t_pose(1.0);
        avatar
            .setup
            .rest
            .to_canonical(sk, pose, &mut scratch, &mut c);
        out_canon.push(c);
    }
    // Jitter over the bones both sides have.
    let common: Vec<usize> = (0..HUMAN_BONE_COUNT)
        .filter(|&b| take.input_joints[0][b].is_some() && out_joints[0][b].is_some())
        .collect();
    let flat = |js: &Vec<Vec<Option<Vec3>>>| -> Vec<Vec3> {
        js.iter()
            .flat_map(|f| common.iter().map(move |&b| f[b].unwrap_or(Vec3::ZERO)))
            .collect()
    };
    let jitter = if n >= 4 && !common.is_empty() {
        jitter_ratio(
            &flat(&out_joints),
            common.len(),
            avatar.height_m,
            &flat(&take.input_joints),
            common.len(),
            take.height_m,
            dt,
        )
        .ok()
    } else {
        None
    };
    // Foot skate, both feet pooled by planted frame pairs.
    let (mut skate_sum, mut skate_pairs) = (0.0f64, 0usize);
    for foot in [HumanBone::LeftFoot, HumanBone::RightFoot] {
        let b = foot.index();
        let (Some(_), Some(_)) = (take.input_joints[0][b], out_joints[0][b]) else {
            continue;
        };
        let input: Vec<Vec3> = take
            .input_joints
            .iter()
            .map(|f| f[b].unwrap_or(Vec3::ZERO))
            .collect();
        let output: Vec<Vec3> = out_joints
            .iter()
            .map(|f| f[b].unwrap_or(Vec3::ZERO))
            .collect();
        if let Ok(r) = foot_skate(
            &input,
            &output,
            dt,
            take.height_m,
            avatar.height_m,
            &FootLockParams::REFERENCE,
        ) {
            skate_sum += r.mean_speed_cm_s as f64 * r.planted_pairs as f64;
            skate_pairs += r.planted_pairs;
        }
    }
    let skate = (skate_pairs > 0).then(|| (skate_sum / skate_pairs as f64) as f32);
    // Distortion over the bones both have, each relative to the nearest
    // ancestor both have.
    let distortion = canonical_distortion_deg(&take.input_canonical, &out_canon).ok();
    // Mesh metrics on every stride-th frame.
    let mut mesh = avatar.mesh.clone();
    let truth = &take.truth;
    let present = |rs: &[u16]| rs.iter().any(|&r| mesh.has_region(r));
    let mut unmeasured = Vec::new();
    let measurable: Vec<bool> = truth
        .pairs
        .iter()
        .map(|p| {
            let ok = present(&p.a)
                && match &p.b {
                    PairSide::Floor => true,
                    PairSide::Regions(b) => present(b),
                };
            if !ok && p.active.iter().any(|&x| x) {
                unmeasured.push(p.label.clone());
            }
            ok
        })
        .collect();
    // Coarse candidates per pair: (target, element or ELEMENT_COUNT = floor).
    let coarse_cands: Vec<Vec<(usize, usize)>> = truth
        .pairs
        .iter()
        .map(|p| coarse_candidates(&p.a, &p.b))
        .collect();
    // Expected vertices per pair and side (lazily per frame).
    let region_verts = |rs: &[u16]| -> Vec<u32> {
        rs.iter()
            .flat_map(|&r| mesh.regions.region_vertices(r).iter().copied())
            .collect::<Vec<u32>>()
    };
    let cand_a: Vec<Vec<u32>> = truth.pairs.iter().map(|p| region_verts(&p.a)).collect();
    let cand_b: Vec<Vec<u32>> = truth
        .pairs
        .iter()
        .map(|p| match &p.b {
            PairSide::Regions(b) => region_verts(b),
            PairSide::Floor => Vec::new(),
        })
        .collect();
    let gt_pairs: Vec<(u16, u16)> = truth
        .pairs
        .iter()
        .flat_map(|p| {
            let bs: Vec<u16> = match &p.b {
                PairSide::Regions(b) => b.clone(),
                PairSide::Floor => Vec::new(),
            };
            p.a.iter()
                .flat_map(move |&a| bs.clone().into_iter().map(move |b| (a.min(b), a.max(b))))
                .collect::<Vec<_>>()
        })
        .collect();
    let region_bone = |r: u16| Region::from_code(r).map(Region::bone);
    let mut bone_present = [false; HUMAN_BONE_COUNT];
    for r in 0..mesh.regions.region_count() as u16 {
        if mesh.has_region(r) {
            if let Some(b) = region_bone(r) {
                bone_present[b.index()] = true;
            }
        }
    }
    // False-contact candidates: every region pair of the avatar that is
    // not in the ground truth, not bordering in the bind pose, judged by
    // the performer's surface, and not anatomically adjacent (fixed per
    // job, so the per-frame work is one early-exit query per candidate).
    let rc = mesh.regions.region_count() as u16;
    let fc_candidates: Vec<(u16, u16)> = (0..rc)
        .filter(|&a| mesh.has_region(a))
        .flat_map(|a| (a + 1..rc).map(move |b| (a, b)))
        .filter(|&(_, b)| mesh.has_region(b))
        .filter(|pr| !gt_pairs.contains(pr))
        .filter(|pr| avatar.bind_neighbours.binary_search(pr).is_err())
        .filter(|pr| {
            take.performer_judges
                .as_ref()
                .is_none_or(|j| j.binary_search(pr).is_ok())
        })
        .filter(|&(a, b)| match (region_bone(a), region_bone(b)) {
            (Some(x), Some(y)) => !bones_adjacent(x, y, |h| bone_present[h.index()]),
            _ => true,
        })
        .collect();
    let mut pen_bvhs = PenetrationBvhs::new(&mesh);
    // Split the union trees in the bind pose (then refitted per frame).
    pen_bvhs.update(&mesh.bind);
    let mut breakdown = PenetrationBreakdown::new();
    let t_mesh = Instant::now();
    let mut coarse_encoder = PerformerEncoder::new(avatar.setup.clone()).map_err(ctx)?;
    let (mut gt_n, mut gt_hit, mut co_n, mut co_hit) = (0usize, 0usize, 0usize, 0usize);
    let (mut loc_sum, mut loc_n) = (0.0f64, 0usize);
    let (mut false_sum, mut mesh_frames) = (0usize, 0usize);
    let mut pen = PenetrationReport::default();
    let mut fpen = PenetrationReport::default();
    let mut any_fingers = false;
    for (k, f) in (0..n).step_by(take.mesh_stride).enumerate() {
        mesh.pose_skeleton(sk, &poses[f], &mut world).map_err(ctx)?;
        mesh_frames += 1;
        let pos = &mesh.positions;
        // Ground-truth pairs on the mesh.
        for (pi, p) in truth.pairs.iter().enumerate() {
            if !p.active[f] {
                continue;
            }
            if measurable[pi] {
                gt_n += 1;
                let reach = p.tolerance_m.unwrap_or(CONTACT_DISTANCE_M);
                let hit = match &p.b {
                    PairSide::Floor => {
                        p.a.iter()
                            .filter_map(|&a| mesh.regions.lowest_vertex(pos, a))
                            .min_by(|x, y| x.y.total_cmp(&y.y))
                            .filter(|v| v.y <= reach)
                            .map(|v| (v.y.max(0.0), v, v))
                    }
                    PairSide::Regions(bs) => {
                        p.a.iter()
                            .flat_map(|&a| bs.iter().map(move |&b| (a, b)))
                            .filter_map(|(a, b)| {
                                mesh.regions.closest_pair(pos, a, b, reach * (1.0 + 1e-6))
                            })
                            .min_by(|x, y| x.0.total_cmp(&y.0))
                    }
                };
                if let Some((_, on_a, on_b)) = hit {
                    gt_hit += 1;
                    let rel = &take.truth_relative[pi];
                    let sides = [(&rel[0], &cand_a[pi], on_a), (&rel[1], &cand_b[pi], on_b)];
                    for (rel_side, cands, landed) in sides {
                        let Some(r) = rel_side.get(f).copied().flatten() else {
                            continue;
                        };
                        if let Some(v) = expected_vertex(&r, &avatar.frames, &mesh.bind, cands) {
                            loc_sum += (pos[v as usize] - landed).length() as f64 * 100.0;
                            loc_n += 1;
                        }
                    }
                }
            }
        }
        // Coarse recall on the avatar's own surface.
        let ego = &coarse_encoder
            .encode(&PerformerFrame::tracked(
                poses[f].clone(),
                f as f64 * dt as f64,
            ))
            .ego;
        for (pi, p) in truth.pairs.iter().enumerate() {
            if !p.active[f] || coarse_cands[pi].is_empty() {
                continue;
            }
            co_n += 1;
            let reach = p.tolerance_m.unwrap_or(CONTACT_DISTANCE_M);
            let hit = coarse_cands[pi].iter().any(|&(j, i)| {
                if i == ELEMENT_COUNT {
                    coarse_floor(ego, j, reach)
                } else {
                    coarse_near(ego, j, i, reach)
                }
            });
            co_hit += hit as usize;
        }
        // False contacts: only the candidate pairs, then the performer's.
        let near = &take.performer_near[k.min(take.performer_near.len().saturating_sub(1))];
        false_sum += fc_candidates
            .iter()
            .filter(|&&(a, b)| {
                mesh.regions
                    .any_within(pos, a, b, CONTACT_DISTANCE_M * (1.0 + 1e-6))
            })
            .filter(|pr| near.binary_search(pr).is_err())
            .count();
        // Hand and forearm into the rest of the body; fingers into other
        // fingers and the palms.
        pen_bvhs.update(pos);
        pen.merge(pen_bvhs.arms(&mesh, &mut breakdown));
        if let Some(r) = pen_bvhs.fingers(&mesh) {
            any_fingers = true;
            fpen.merge(r);
        }
    }
    let mesh_ms = t_mesh.elapsed().as_secs_f32() * 1e3;
    let ratio = |a: usize, b: usize| (b > 0).then(|| a as f32 / b as f32);
    let mut notes = take.notes.clone();
    notes.extend(avatar.notes.iter().cloned());
    Ok(EvalRecord {
        take: t.name.clone(),
        avatar: avatar.name.clone(),
        method: opts.method.name().into(),
        offline: opts.offline,
        kind: truth.kind.clone(),
        truth: truth.source.name().into(),
        frames: n,
        mesh_frames,
        contact_frames: truth.contact_frames(),
        contact_recall: ratio(gt_hit, gt_n),
        contact_recall_coarse: ratio(co_hit, co_n),
        location_error_cm: (loc_n > 0).then(|| (loc_sum / loc_n as f64) as f32),
        false_contacts: false_sum as f32 / mesh_frames.max(1) as f32,
        penetration_ratio: (pen.query_vertices > 0).then_some(pen.inside_share),
        penetration_max_cm: (pen.query_vertices > 0).then_some(pen.max_depth_cm),
        finger_penetration_ratio: (any_fingers && fpen.query_vertices > 0)
            .then_some(fpen.inside_share),
        finger_penetration_max_cm: (any_fingers && fpen.query_vertices > 0)
            .then_some(fpen.max_depth_cm),
        jitter_ratio: jitter,
        foot_skate_cm_s: skate,
        distortion_deg: distortion,
        solve_median_us: median(times),
        limb_iterations_mean: loop_stats.map(|s| s.0),
        limb_converged_share: loop_stats.map(|s| s.1),
        penetration_ratio_bind: avatar.penetration_bind,
        penetration_ratio_input: take.input_penetration,
        penetration_by_region: {
            let name = |c: u16| Region::from_code(c).map_or("?", Region::name).to_string();
            let total = pen.query_vertices.max(1) as f32;
            let mut v: Vec<PenetrationShare> = breakdown
                .iter()
                .map(|(&(q, i), &(c, d))| PenetrationShare {
                    region: name(q),
                    into: name(i),
                    share: c as f32 / total,
                    max_cm: d,
                })
                .collect();
            v.sort_by(|a, b| b.share.total_cmp(&a.share));
            v
        },
        solve_ms,
        mesh_ms,
        unmeasured_pairs: unmeasured,
        notes,
    })
}

/// The (target, element) pairs of the coarse surface that express a truth
/// pair (`ELEMENT_COUNT` stands for the floor): a target of one side's
/// regions against an element standing for one of the other side's.
pub fn coarse_candidates(a: &[u16], b: &PairSide) -> Vec<(usize, usize)> {
    let tr = |j: usize| target_region(j).map(Region::code);
    let el_has = |i: usize, rs: &[u16]| element_regions(i).iter().any(|r| rs.contains(&r.code()));
    let mut out = Vec::new();
    for j in 0..TARGET_COUNT {
        let Some(r) = tr(j) else { continue };
        match b {
            PairSide::Floor => {
                if a.contains(&r) {
                    out.push((j, ELEMENT_COUNT));
                }
            }
            PairSide::Regions(bs) => {
                for i in 0..ELEMENT_COUNT {
                    if (a.contains(&r) && el_has(i, bs)) || (bs.contains(&r) && el_has(i, a)) {
                        out.push((j, i));
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::egocentric::layout;
    use crate::skeleton::Side;

    #[test]
    fn coarse_candidates_express_the_document_pairs() {
        // Palm on belly: the right palm's three targets (3, 4, 5) against
        // the front bands that stand for the belly (bands 1–3, elements
        // 2..8) — and nothing else.
        let c = coarse_candidates(
            &[Region::PalmR.code()],
            &PairSide::Regions(vec![Region::Belly.code()]),
        );
        let mut want = Vec::new();
        for j in 3..6 {
            for i in 2..8 {
                want.push((j, i));
            }
        }
        assert_eq!(c, want);
        // Pinch, either way round: the thumb tip on the index distal
        // capsule and the index tip on the thumb distal capsule.
        let (t, ix) = (Region::ThumbDistalR.code(), Region::IndexDistalR.code());
        let c = coarse_candidates(&[t], &PairSide::Regions(vec![ix]));
        let thumb_tip = layout::fingertip(Side::Right, crate::skeleton::Digit::Thumb);
        let index_tip = layout::fingertip(Side::Right, crate::skeleton::Digit::Index);
        assert!(c.contains(&(
            thumb_tip,
            layout::finger_capsule(Side::Right, crate::skeleton::Digit::Index, 2)
        )));
        assert!(c.contains(&(
            index_tip,
            layout::finger_capsule(Side::Right, crate::skeleton::Digit::Thumb, 2)
        )));
        // Sole on the floor: the three sole targets; proximal segments
        // have no target, so that pair is not expressible.
        assert_eq!(
            coarse_candidates(&[Region::SoleL.code()], &PairSide::Floor),
            vec![(8, ELEMENT_COUNT), (9, ELEMENT_COUNT), (10, ELEMENT_COUNT)]
        );
        assert!(coarse_candidates(
            &[Region::IndexProximalR.code()],
            &PairSide::Regions(vec![Region::IndexProximalL.code()])
        )
        .is_empty());
    }

    #[test]
    fn median_of_times() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![]), None);
    }
}

//! Contact truth detected on the performer's body mesh, for takes without a
//! contacts document: the truth then comes from meshes (the performer's
//! labelled body, see [`crate::build::fitted::fitted_body`]), not from the
//! coarse surface the solver itself works on.
//!
//! Rule, per evaluated frame (every `mesh_stride`-th; other frames carry no
//! contact, as the recall is only measured on those): a contact is a pair
//! (effector region, other region) whose closest vertex–triangle distance is
//! within [`MESH_DETECT_M`] (the recall's own 1.5 cm, so that a pair counts
//! on the performer exactly when it would count on an avatar), or an
//! effector's lowest vertex within it of the floor `y = 0` (and at most
//! [`FLOOR_BELOW_M`] below it) — only when the take's floor is `y = 0`:
//! the body's lowest rest-pose vertex within [`FLOOR_BELOW_M`] of it (a
//! take standing elsewhere has no floor pairs). Effectors are
//! the regions of the solver's targets (palms, backs of the hands, soles,
//! elbows, knees, fingertips: [`super::regions::target_region`]). Left out:
//! anatomically adjacent pairs ([`crate::metrics::bones_adjacent`]), pairs
//! within one hand (palm and fingers of the same side: hand shape, not
//! self-contact), and pairs already within the distance in the performer's
//! rest pose (seams between the shells of one body).

use crate::egocentric::layout::TARGET_COUNT;
use crate::error::Result;
use crate::generate::Region;
use crate::metrics::{bones_adjacent, CONTACT_DISTANCE_M};
use crate::skeleton::{HumanBone, HUMAN_BONE_COUNT};

use super::mesh::EvalMesh;
use super::prepare::near_pairs;
use super::regions::target_region;
use super::truth::{ContactTruth, PairSide, TruthPair, TruthSource};

/// Detection distance on the performer's mesh, metres (the recall's).
pub const MESH_DETECT_M: f32 = CONTACT_DISTANCE_M;
/// How far below `y = 0` a region may sink and still touch the floor, and
/// how far from it the rest pose's lowest vertex may be for the take to
/// stand on `y = 0` at all, metres.
pub const FLOOR_BELOW_M: f32 = 0.05;

/// The hand a region belongs to (palm, back of hand, digits), if any.
fn hand_of(r: Region) -> Option<crate::skeleton::Side> {
    let b = r.bone();
    let hand = matches!(b, HumanBone::LeftHand | HumanBone::RightHand) || b.is_finger();
    if hand {
        b.side()
    } else {
        None
    }
}

/// Accumulates the mesh-detected truth of one take, frame by frame.
#[derive(Clone, Debug)]
pub struct MeshTruthDetector {
    frame_count: usize,
    /// Candidate pairs `(effector, other)`; `other == None` is the floor.
    candidates: Vec<(u16, Option<u16>)>,
    pairs: Vec<Option<TruthPair>>,
}

impl MeshTruthDetector {
    /// Candidates on `mesh`, which must be in its bind (rest) pose: the
    /// rest-pose neighbours are excluded from then on.
    pub fn new(mesh: &EvalMesh, frame_count: usize) -> Self {
        let rest_near = near_pairs(mesh, MESH_DETECT_M);
        let mut present = [false; HUMAN_BONE_COUNT];
        let rc = mesh.regions.region_count() as u16;
        for r in 0..rc {
            if let (true, Some(x)) = (mesh.has_region(r), Region::from_code(r)) {
                present[x.bone().index()] = true;
            }
        }
        let mut effectors: Vec<u16> = (0..TARGET_COUNT)
            .filter_map(target_region)
            .map(Region::code)
            .filter(|&r| mesh.has_region(r))
            .collect();
        effectors.sort_unstable();
        effectors.dedup();
        let lowest = mesh
            .positions
            .iter()
            .map(|p| p.y)
            .fold(f32::INFINITY, f32::min);
        let on_floor = lowest.abs() <= FLOOR_BELOW_M;
        let mut candidates = Vec::new();
        for &e in &effectors {
            if on_floor {
                candidates.push((e, None));
            }
            let Some(er) = Region::from_code(e) else {
                continue;
            };
            for o in 0..rc {
                let Some(or) = Region::from_code(o) else {
                    continue;
                };
                let key = (e.min(o), e.max(o));
                let seen = effectors.contains(&o) && o < e;
                if o == e
                    || seen
                    || !mesh.has_region(o)
                    || rest_near.binary_search(&key).is_ok()
                    || bones_adjacent(er.bone(), or.bone(), |b| present[b.index()])
                    || hand_of(er).is_some() && hand_of(er) == hand_of(or)
                {
                    continue;
                }
                candidates.push((e, Some(o)));
            }
        }
        let pairs = vec![None; candidates.len()];
        Self {
            frame_count,
            candidates,
            pairs,
        }
    }

    /// Records the contacts of frame `f` on `mesh`, posed for that frame.
    pub fn frame(&mut self, f: usize, mesh: &EvalMesh) {
        let pos = &mesh.positions;
        for (k, &(a, b)) in self.candidates.iter().enumerate() {
            let hit = match b {
                None => mesh
                    .regions
                    .lowest_vertex(pos, a)
                    .is_some_and(|v| (-FLOOR_BELOW_M..=MESH_DETECT_M).contains(&v.y)),
                Some(b) => mesh
                    .regions
                    .any_within(pos, a, b, MESH_DETECT_M * (1.0 + 1e-6)),
            };
            if !hit || f >= self.frame_count {
                continue;
            }
            let n = self.frame_count;
            let p = self.pairs[k].get_or_insert_with(|| {
                let name = |r: u16| Region::from_code(r).map_or("?", Region::name);
                TruthPair {
                    label: format!("{}–{}", name(a), b.map_or("floor", name)),
                    a: vec![a],
                    b: match b {
                        Some(b) => PairSide::Regions(vec![b]),
                        None => PairSide::Floor,
                    },
                    active: vec![false; n],
                    location_a: vec![None; n],
                    location_b: vec![None; n],
                    tolerance_m: None,
                }
            });
            p.active[f] = true;
        }
    }

    /// The truth gathered so far (kind `unknown`, source
    /// [`TruthSource::Mesh`]).
    pub fn finish(self) -> ContactTruth {
        ContactTruth {
            kind: "unknown".into(),
            frame_count: self.frame_count,
            pairs: self.pairs.into_iter().flatten().collect(),
            source: TruthSource::Mesh,
        }
    }
}

/// Detects the truth of `frames` (poses of `skeleton`) on `mesh` (built on
/// that skeleton, in its bind pose) on every `stride`-th frame.
///
/// # Errors
/// When a pose does not fit the skeleton.
pub fn detect_mesh(
    mesh: &EvalMesh,
    skeleton: &crate::skeleton::Skeleton,
    frames: &[crate::skeleton::Pose],
    stride: usize,
) -> Result<ContactTruth> {
    let mut mesh = mesh.clone();
    let mut det = MeshTruthDetector::new(&mesh, frames.len());
    let mut world = Vec::new();
    for f in (0..frames.len()).step_by(stride.max(1)) {
        mesh.pose_skeleton(skeleton, &frames[f], &mut world)?;
        det.frame(f, &mesh);
    }
    Ok(det.finish())
}

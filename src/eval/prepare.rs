//! Set-up shared by many evaluation jobs: an avatar ([`PreparedAvatar`]:
//! mapped, mesh-calibrated, its mesh labelled) and a take
//! ([`PreparedTake`]: its performer, ground truth, and everything measured
//! on the input once — joint positions, canonical rotations, the contacts
//! the performer makes).

use glam::{Affine3A, Quat, Vec3};

use crate::avatar::Avatar;
use crate::egocentric::EgoFrame;
use crate::error::{Error, Result};
use crate::generate::{GeneratedBody, Region};
use crate::metrics::bones_adjacent;
use crate::skeleton::rest::{CanonicalPose, RestScratch};
use crate::skeleton::{HumanBone, HumanoidMap, HUMAN_BONE_COUNT};
use crate::solve::rig::CharacterSetup;
use crate::solve::{PerformerEncoder, PerformerFrame};
use crate::take::Take;

use super::location::{relative_from_truth, BoneFrames, BoneRelative};
use super::mesh::EvalMesh;
use super::mesh_truth::MeshTruthDetector;
use super::penetration::PenetrationBvhs;
use super::truth::{detect_coarse, ContactTruth, TruthSource};

/// Contacts are detected on the performer's coarse surface within this
/// distance, metres (the 1 cm).
pub const COARSE_DETECT_M: f32 = 0.01;
/// Two regions closer than this on the performer are "brought together"
/// for the false-contact metric, metres (twice the contact distance, so
/// that a pair touching on the avatar and nearly touching on the performer
/// is not counted as false).
pub const PERFORMER_NEAR_M: f32 = 0.03;

/// An avatar ready for evaluation.
#[derive(Clone, Debug)]
pub struct PreparedAvatar {
    /// Display name (file stem).
    pub name: String,
    /// The avatar as read.
    pub avatar: Avatar,
    /// Its solver set-up, with the coarse surface fitted to its mesh.
    pub setup: CharacterSetup,
    /// Standing height, metres (from the calibration).
    pub height_m: f32,
    /// Its labelled, posable mesh.
    pub mesh: EvalMesh,
    /// Its evaluation bone frames.
    pub frames: BoneFrames,
    /// Region pairs `(a, b)`, `a < b`, within 1.5 cm in the bind pose:
    /// regions that border each other on the mesh, never false contacts.
    pub bind_neighbours: Vec<(u16, u16)>,
    /// Share of hand and forearm vertices inside the rest of the body in
    /// the bind pose (see [`super::penetration`]); `None` without such
    /// regions.
    pub penetration_bind: Option<f32>,
    /// Notes (fallbacks, meshes left out, regions transferred).
    pub notes: Vec<String>,
}

impl PreparedAvatar {
    /// Maps, calibrates (on the mesh; the calibration falls back to
    /// anthropometric ratios where the mesh does not tell) and labels
    /// `avatar`.
    ///
    /// # Errors
    /// When the humanoid map fails (missing required bones), the solver
    /// set-up cannot be built, or no mesh follows the skeleton; the context
    /// names the avatar.
    pub fn new(name: &str, avatar: Avatar) -> Result<Self> {
        let ctx = |e: Error| Error::invalid(format!("avatar '{name}'"), e.to_string());
        // Built as every driver builds it.
        let built = crate::build::avatar(&avatar, &Default::default()).map_err(ctx)?;
        let mut notes = built.calibration.notes.clone();
        let height_m = built.height_m;
        let setup = built.setup;
        let mesh = EvalMesh::new(&avatar, &setup.map).map_err(ctx)?;
        if !mesh.labels_from_file {
            notes.push("mesh regions transferred from the skinning".into());
        }
        notes.extend(mesh.notes.iter().cloned());
        let frames = BoneFrames::new(&avatar.skeleton, &setup.map);
        let bind_neighbours = near_pairs(&mesh, crate::metrics::CONTACT_DISTANCE_M);
        let penetration_bind = {
            let mut b = PenetrationBvhs::new(&mesh);
            b.update(&mesh.positions);
            let r = b.arms(&mesh, &mut Default::default());
            (r.query_vertices > 0).then_some(r.inside_share)
        };
        Ok(Self {
            name: name.to_string(),
            avatar,
            setup,
            height_m,
            mesh,
            frames,
            bind_neighbours,
            penetration_bind,
            notes,
        })
    }
}

/// The performer of a take.
#[derive(Clone, Copy, Debug)]
pub enum PerformerSource<'a> {
    /// A performer avatar whose skeleton is the take's (same joint names and
    /// bind pose; the project's `performer.glb`), with the generated body it
    /// was made from when the take has a contacts document (its bone frames
    /// decode the document's locations).
    Avatar {
        /// The performer avatar.
        avatar: &'a Avatar,
        /// The generated performer (for document locations).
        generated: Option<&'a GeneratedBody>,
    },
    /// A body built for the take's own skeleton
    /// ([`crate::build::fitted::fitted_body`]: the generator's body fitted
    /// to its bone lengths, mesh-calibrated); the anthropometric surface
    /// when that fails (noted).
    Skeleton,
}

/// A take ready for evaluation, shared by its jobs.
#[derive(Clone, Debug)]
pub struct PreparedTake {
    /// The take.
    pub take: Take,
    /// The performer set-up on the take's skeleton.
    pub performer: CharacterSetup,
    /// The performer's standing height, metres.
    pub height_m: f32,
    /// The ground truth (document or detected).
    pub truth: ContactTruth,
    /// Per frame, per [`HumanBone`] index: the input's joint position
    /// (world, metres), `None` when unmapped.
    pub input_joints: Vec<Vec<Option<Vec3>>>,
    /// Per frame: the input's canonical local rotations and presence.
    pub input_canonical: Vec<CanonicalPose>,
    /// Per pair, for sides a and b, per frame: the document location in
    /// evaluation-frame terms (`None` when unknown).
    pub truth_relative: Vec<[Vec<Option<BoneRelative>>; 2]>,
    /// Frame stride of the mesh metrics.
    pub mesh_stride: usize,
    /// Per evaluated frame (`0, stride, 2·stride…`), the region pairs
    /// `(a, b)`, `a < b`, the performer brought within
    /// [`PERFORMER_NEAR_M`] (on its mesh when it has one, else on its
    /// coarse surface).
    pub performer_near: Vec<Vec<(u16, u16)>>,
    /// The region pairs whose nearness the performer side can judge: `None`
    /// for all (the performer has a mesh), else those its coarse surface can
    /// express ([`coarse_expressible_pairs`]); other pairs are not counted
    /// as false contacts.
    pub performer_judges: Option<Vec<(u16, u16)>>,
    /// Share of the input's hand and forearm vertices inside the rest of
    /// the performer's own body mesh over the evaluated frames (the
    /// measure of [`super::penetration`]); `None` without a performer mesh.
    /// What the input already puts inside its body: a floor for any method.
    pub input_penetration: Option<f32>,
    /// Notes.
    pub notes: Vec<String>,
}

fn mapped_positions(map: &HumanoidMap, world: &[Affine3A]) -> Vec<Option<Vec3>> {
    (0..HUMAN_BONE_COUNT)
        .map(|b| map.joint_of[b].map(|j| Vec3::from(world[j].translation)))
        .collect()
}

impl PreparedTake {
    /// Prepares `take`: its performer from `source`, its truth (`truth`, or
    /// detected on the performer's coarse surface when `None`), the input
    /// measurements, and the performer's own contacts on every
    /// `mesh_stride`-th frame.
    ///
    /// # Errors
    /// When the take has no frames, its skeleton cannot be mapped or
    /// calibrated, or the document does not fit it; the context names the
    /// take.
    pub fn new(
        take: Take,
        truth: Option<ContactTruth>,
        source: PerformerSource<'_>,
        mesh_stride: usize,
    ) -> Result<Self> {
        let ctx = |e: Error| Error::invalid(format!("take '{}'", take.name), e.to_string());
        if take.frames.is_empty() {
            return Err(ctx(Error::invalid("take", "no frames")));
        }
        let stride = mesh_stride.max(1);
        let sk = &take.skeleton;
        let mut notes = Vec::new();
        let mut generated = None;
        // Built as every driver builds it: the performer avatar's own mesh
        // when the take is on its rig, else the body the builder makes for
        // the bare skeleton (with its labelled mesh).
        let (mesh_avatar, g) = match source {
            PerformerSource::Avatar { avatar, generated } => (Some(avatar), generated),
            PerformerSource::Skeleton => (None, None),
        };
        let built = crate::build::performer_of_take_with_mesh(&take, mesh_avatar).map_err(ctx)?;
        let mut performer_mesh: Option<(EvalMesh, Vec<usize>)> = None;
        match (built.source, mesh_avatar) {
            (crate::build::BodySource::Mesh, Some(avatar)) => {
                let amap =
                    crate::skeleton::map_humanoid(&avatar.skeleton, &avatar.humanoid_hints, None)
                        .map_err(ctx)?;
                let remap = crate::build::same_rig(&avatar.skeleton, sk)
                    .expect("the builder checked the rig");
                performer_mesh = Some((EvalMesh::new(avatar, &amap).map_err(ctx)?, remap));
                generated = g;
            }
            _ => {
                if mesh_avatar.is_some() {
                    notes.push(
                        "the take's skeleton is not the performer avatar's: performer body built for the take's skeleton".into(),
                    );
                }
                if let Some(m) = &built.mesh {
                    performer_mesh = Some((
                        EvalMesh::new(m, &built.setup.map).map_err(ctx)?,
                        (0..sk.len()).collect(),
                    ));
                } else {
                    notes.push("no performer mesh: truth on the coarse surface".into());
                }
            }
        }
        notes.extend(built.notes.iter().cloned());
        let height_m = built.height_m;
        let performer = built.setup;
        let n = take.frames.len();
        // Input pass: FK, canonical pose, coarse encoding.
        let mut encoder = PerformerEncoder::new(performer.clone()).map_err(ctx)?;
        let mut world = vec![Affine3A::IDENTITY; sk.len()];
        let mut scratch = RestScratch::new(sk.len());
        let mut input_joints = Vec::with_capacity(n);
        let mut input_canonical = Vec::with_capacity(n);
        let mut egos: Vec<EgoFrame> = Vec::new();
        let need_egos = performer_mesh.is_none();
        let dt = take.frame_time_s.max(1e-4) as f64;
        for (f, pose) in take.frames.iter().enumerate() {
            if pose.local_rotations.len() != sk.len() {
                return Err(ctx(Error::invalid(
                    format!("frame {f}"),
                    format!(
                        "{} rotations for {} joints",
                        pose.local_rotations.len(),
                        sk.len()
                    ),
                )));
            }
            sk.world_transforms(pose, &mut world);
            input_joints.push(mapped_positions(&performer.map, &world));
            let mut c = CanonicalPose::t_pose(1.0);
            performer.rest.to_canonical(sk, pose, &mut scratch, &mut c);
            input_canonical.push(c);
            if need_egos {
                let st = encoder.encode(&PerformerFrame::tracked(pose.clone(), f as f64 * dt));
                egos.push(st.ego.clone());
            }
        }
        if let Some(t) = &truth {
            if t.frame_count != n {
                return Err(ctx(Error::invalid(
                    "contacts",
                    format!("{} frames for a take of {n}", t.frame_count),
                )));
            }
        }
        // The performer's own contacts on the evaluated frames, and the
        // truth detected on its mesh when there is no document.
        let mut detector = match (&truth, &performer_mesh) {
            (None, Some((mesh, _))) => Some(MeshTruthDetector::new(mesh, n)),
            _ => None,
        };
        let mut performer_near = Vec::new();
        let mut aw = Vec::new();
        let mut pen = performer_mesh.as_ref().map(|(mesh, _)| {
            let mut b = PenetrationBvhs::new(mesh);
            b.update(&mesh.bind);
            (b, crate::metrics::PenetrationReport::default())
        });
        for f in (0..n).step_by(stride) {
            let near = match &mut performer_mesh {
                Some((mesh, remap)) => {
                    sk.world_transforms(&take.frames[f], &mut world);
                    aw.clear();
                    aw.extend(remap.iter().map(|&k| world[k]));
                    mesh.pose(&aw).map_err(ctx)?;
                    if let Some(d) = &mut detector {
                        d.frame(f, mesh);
                    }
                    if let Some((b, rep)) = &mut pen {
                        b.update(&mesh.positions);
                        rep.merge(b.arms(mesh, &mut Default::default()));
                    }
                    // Anatomically adjacent pairs are never false contacts
                    // on any avatar (adjacency with every bone present
                    // implies it with fewer), so they need no answer here.
                    near_pairs_where(mesh, PERFORMER_NEAR_M, |a, b| {
                        match (Region::from_code(a), Region::from_code(b)) {
                            (Some(x), Some(y)) => !bones_adjacent(x.bone(), y.bone(), |_| true),
                            _ => true,
                        }
                    })
                }
                None => coarse_near_pairs(&egos[f], PERFORMER_NEAR_M),
            };
            performer_near.push(near);
        }
        let truth = match (truth, detector) {
            (Some(t), _) => t,
            (None, Some(d)) => d.finish(),
            (None, None) => {
                let mut t = detect_coarse(&egos, COARSE_DETECT_M);
                t.kind = "unknown".into();
                t
            }
        };
        // Document locations in evaluation-frame terms.
        let take_frames = BoneFrames::new(sk, &performer.map);
        let truth_relative = truth
            .pairs
            .iter()
            .map(|p| {
                let conv =
                    |locs: &Vec<Option<super::truth::TruthLocation>>| -> Vec<Option<BoneRelative>> {
                        locs.iter()
                            .map(|l| {
                                let (l, g) = (l.as_ref()?, generated?);
                                relative_from_truth(l, &g.layout, &take_frames)
                            })
                            .collect()
                    };
                [conv(&p.location_a), conv(&p.location_b)]
            })
            .collect();
        if truth.source == TruthSource::Document && generated.is_none() {
            notes.push("no generated performer: the location error is not measured".into());
        }
        let performer_judges = performer_mesh.is_none().then(coarse_expressible_pairs);
        Ok(Self {
            take,
            performer,
            height_m,
            truth,
            input_joints,
            input_canonical,
            truth_relative,
            mesh_stride: stride,
            performer_near,
            performer_judges,
            input_penetration: pen
                .and_then(|(_, r)| (r.query_vertices > 0).then_some(r.inside_share)),
            notes,
        })
    }
}

/// All region pairs `(a, b)`, `a < b`, within `max_m` on a posed mesh.
pub fn near_pairs(mesh: &EvalMesh, max_m: f32) -> Vec<(u16, u16)> {
    near_pairs_where(mesh, max_m, |_, _| true)
}

/// As [`near_pairs`], testing only the pairs `(a, b)`, `a < b`, for which
/// `wanted(a, b)` holds.
pub fn near_pairs_where(
    mesh: &EvalMesh,
    max_m: f32,
    wanted: impl Fn(u16, u16) -> bool,
) -> Vec<(u16, u16)> {
    let n = mesh.regions.region_count() as u16;
    let mut out = Vec::new();
    for a in 0..n {
        if !mesh.has_region(a) {
            continue;
        }
        for b in a + 1..n {
            if wanted(a, b)
                && mesh
                    .regions
                    .any_within(&mesh.positions, a, b, max_m * (1.0 + 1e-6))
            {
                out.push((a, b));
            }
        }
    }
    out
}

/// Region pairs brought within `max_m` on a coarse surface (every region of
/// the element with the target's region), `(a, b)` with `a < b`, sorted.
pub fn coarse_near_pairs(ego: &EgoFrame, max_m: f32) -> Vec<(u16, u16)> {
    use crate::egocentric::layout::{ELEMENT_COUNT, TARGET_COUNT};
    let mut out = Vec::new();
    for j in 0..TARGET_COUNT {
        let Some(tr) = super::regions::target_region(j) else {
            continue;
        };
        for i in 0..ELEMENT_COUNT {
            if super::truth::coarse_near(ego, j, i, max_m) {
                for r in super::regions::element_regions(i) {
                    let (a, b) = (tr.code().min(r.code()), tr.code().max(r.code()));
                    if a != b {
                        out.push((a, b));
                    }
                }
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Region pairs `(a, b)`, `a < b`, sorted, that a coarse surface can bring
/// together: a target's region with any region of an element the target
/// may touch ([`crate::egocentric::layout::ELIGIBLE`]).
pub fn coarse_expressible_pairs() -> Vec<(u16, u16)> {
    use crate::egocentric::layout::{ELEMENT_COUNT, ELIGIBLE, TARGET_COUNT};
    let mut out = Vec::new();
    for j in 0..TARGET_COUNT {
        let Some(tr) = super::regions::target_region(j) else {
            continue;
        };
        for i in 0..ELEMENT_COUNT {
            if ELIGIBLE[j] >> i & 1 == 1 {
                for r in super::regions::element_regions(i) {
                    let (a, b) = (tr.code().min(r.code()), tr.code().max(r.code()));
                    if a != b {
                        out.push((a, b));
                    }
                }
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The canonical rotations of `bone` in both poses when present in both.
pub fn canonical_pair(
    a: &CanonicalPose,
    b: &CanonicalPose,
    bone: HumanBone,
) -> Option<(Quat, Quat)> {
    let k = bone.index();
    (a.present[k] && b.present[k]).then(|| (a.local[k], b.local[k]))
}

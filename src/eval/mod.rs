//! The objective evaluation (`selftouch eval`, the paper's Table 1 as
//! numbers): one take on one avatar with one method, live or offline,
//! measured on the avatar's skinned mesh so that the solver cannot grade
//! itself. Pure: no files, no threads (the command drives those).
//!
//! Flow: [`PreparedAvatar::new`] (humanoid map, mesh calibration of the
//! coarse surface, region labels), [`PreparedTake::new`] (the performer, the
//! ground truth, what is measured on the input once), then [`evaluate`] per
//! method, giving an [`EvalRecord`].
//!
//! # Metrics (units; `None`/null where a metric does not apply)
//! - **contact recall** (`contact_recall`): of the ground truth's (pair,
//!   frame) contacts, the share where, on the avatar's skinned mesh, the
//!   same two regions are within 1.5 cm ([`crate::metrics::contact`]'s
//!   vertex–triangle distance; a floor pair: the region's lowest vertex
//!   within 1.5 cm of `y = 0`). Pairs naming a region the avatar lacks
//!   (e.g. a ring finger on a four-digit hand) are left out and listed in
//!   `unmeasured_pairs`. Null when no contact is measurable.
//! - **coarse recall** (`contact_recall_coarse`): the same on the avatar's
//!   coarse surface: the avatar's output pose is encoded on its own body
//!   model and a pair counts when a target of one side's regions is within
//!   1.5 cm of an element standing for the other's ([`regions`]); pairs the
//!   coarse surface cannot express (no target on either side, e.g.
//!   proximal finger segments) are left out.
//! - **location error** (`location_error_cm`, cm): for recalled contacts
//!   with a document location, the distance between where the contact lands
//!   (the closest point of each side's region to the other side) and the
//!   avatar vertex the document's region-relative location maps to
//!   ([`location`]); mean over both sides and frames.
//! - **false contacts** (`false_contacts`, pairs per frame): region pairs
//!   within 1.5 cm on the avatar that are not in the ground truth, not
//!   anatomically adjacent ([`crate::metrics::bones_adjacent`] on the
//!   regions' bones), not bordering each other in the avatar's bind pose
//!   (within 1.5 cm there: seams between regions of one shell), and that
//!   the performer did not bring within 3 cm — on its own mesh for the
//!   project's takes; on its coarse surface otherwise, where only the pairs
//!   that surface can express are judged (a pair it cannot measure, such as
//!   upper arm against chest, is not counted): incidental contacts the
//!   performer also has are not false.
//! - **penetration** (`penetration_ratio`, share in 0..1;
//!   `penetration_max_cm`): elbow, forearm, palm and back-of-hand vertices
//!   inside the rest of the body (every region not on the same arm) by
//!   generalised winding number summed over the per-region BVHs
//!   (the measure of [`crate::metrics::region_penetration`], evaluated on
//!   union BVHs by [`penetration`]; works on open meshes), pooled
//!   over both arms and the evaluated frames; the deepest vertex's distance
//!   to that surface. `finger_penetration_*`: each finger segment against
//!   the other digits (both hands) and the palms, except a first segment
//!   against its own palm.
//! - **jitter** (`jitter_ratio`): mean jerk of the output's humanoid joints
//!   over the input's, both divided by standing height, with
//!   [`crate::metrics::JITTER_EPSILON_PER_S3`] (see
//!   [`crate::metrics::jitter_ratio`]); over the bones both rigs map.
//! - **foot skate** (`foot_skate_cm_s`, cm/s on a 1.75 m body): mean
//!   horizontal speed of the output's foot joints over the frame pairs
//!   where the *input's* foot is planted ([`crate::metrics::foot_skate`]),
//!   both feet pooled; null when the input never plants a foot.
//! - **pose distortion** (`distortion_deg`, degrees): mean angle between
//!   the input's and the output's canonical (rest-normalised) local
//!   rotations over the bones both map and all frames
//!   ([`crate::metrics::pose_distortion_deg`]).
//! - **solve time** (`solve_median_us`, µs): live, the median of the
//!   solver's own per-frame timing; offline, the whole `solve_take` wall
//!   time divided by the frames.
//!
//! # Cost
//! Mesh metrics run on every `mesh_stride`-th frame (the command's default
//! is [`DEFAULT_MESH_STRIDE`] = 6: 15 Hz on the 90 Hz takes, so a contact
//! held 0.2 s is sampled three times; `--stride 1` measures every frame at
//! six times the mesh cost). Jitter, skate and distortion use every frame.
//! Per evaluated frame the mesh is skinned once, one BVH per region and
//! three union BVHs (whole body, each arm) are rebuilt. Contact queries
//! test region bounding boxes first and stop at the first vertex within
//! reach ([`crate::metrics::RegionMeshes::any_within`]); the false-contact
//! candidates (pairs not in the truth, not bordering in the bind pose, not
//! adjacent, judgeable) are fixed once per job, so only those are queried
//! per frame. Penetration uses the additivity of winding numbers: the rest
//! of the body is the whole body's hierarchy minus the arm's
//! ([`penetration`]), two Barnes–Hut evaluations per vertex instead of one
//! per region. The performer's own contacts are measured once per take
//! (shared by every avatar and method), skipping anatomically adjacent
//! pairs (never false on any avatar).
//!
//! The record also carries `penetration_ratio_bind` (the same measure on
//! the avatar's bind pose) and `penetration_by_region` (query region ×
//! nearest body region), to tell an avatar whose shape already holds its
//! arms inside itself from a pose that pushes them in; and `solve_ms`,
//! `mesh_ms` (wall time of the two halves of the job).
//!
//! # Ground truth
//! A `*.contacts.json` document (version 1, see [`truth::read_contacts`];
//! `selftouch eval --truth DIR` reads it from `DIR` first, e.g. the
//! hand-made files of `tests/truth`, which give frame spans with a
//! tolerance per contact) when the take has one; otherwise contacts are
//! detected on the performer's body mesh ([`mesh_truth`]: the generated
//! body of a bare skeleton, [`crate::build::fitted::fitted_body`]), and
//! only when no body can be built, on its coarse surface: a target within
//! 1 cm of an element it may touch, or of the floor
//! ([`truth::detect_coarse`]). The avatar's mesh regions are its `_REGION`
//! labels or, for any other avatar, transferred from its skinning
//! ([`regions`]). `penetration_ratio_input` is the penetration measure on
//! the input, on the performer's own mesh.

pub mod location;
pub mod mesh;
pub mod mesh_truth;
pub mod penetration;
pub mod prepare;
pub mod regions;
pub mod run;
pub mod truth;

pub use mesh::EvalMesh;
pub use prepare::{PerformerSource, PreparedAvatar, PreparedTake};
pub use run::{evaluate, solved_poses, EvalOptions, EvalRecord, PenetrationShare};
pub use truth::{detect_coarse, read_contacts, ContactTruth, PairSide, TruthPair, TruthSource};

/// Default frame stride of the mesh metrics (see the module docs): every
/// 6th frame.
pub const DEFAULT_MESH_STRIDE: usize = 6;

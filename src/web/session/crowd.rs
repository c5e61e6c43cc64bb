//! The crowd off the page's main thread: what a Web Worker needs to solve
//! views `2..` (the crowd beyond the first selected avatar) while the main
//! thread solves and draws the direct view (0) and the first selected view
//! (1), whose overlays, metrics and status the page shows.
//!
//! **Why this split.** Views 0 and 1 carry everything the page reads on the
//! frame it draws (posed coarse bodies, target distances, retro-projection
//! vectors, the per-frame series and `status().contacts`); moving them would
//! mean shipping all of that back and drawing the overlays one frame late.
//! Crowd members are only drawn (skinning matrices), so they move cheaply:
//! one small input per frame in, one transferable `Float32Array` of skinning
//! matrices out. With one avatar nothing moves (the main thread solves the
//! same two views either way); with eight, seven of the nine solves leave it.
//!
//! **Protocol** (pure Rust here; the page's `www/solve-worker.js` hosts a
//! [`Crowd`] through the wasm class `CrowdWorker`):
//! 1. [`Session::crowd_plan_json`]: the set-up, sent when
//!    [`Session::crowd_generation`] changes (avatar, calibration, take,
//!    method or layout): the performer's and the avatar's skeleton, humanoid
//!    map and body model, the method and the number of views. The worker
//!    rebuilds the same [`CharacterSetup`]s with [`crate::build::from_body`] (the
//!    constructor every set-up goes through), so its solvers are the main
//!    thread's, bit for bit (f32 values survive JSON exactly: shortest
//!    round-trip text).
//! 2. Every frame, after the main thread's solve, [`Session::crowd_input`]:
//!    one record per performer frame the main thread solved since the last
//!    input, in order, then the frame it shows (`f64`s each: generation,
//!    sequence = `solved_frames`, take frame index or −1 for a live
//!    stream's frame, time, tracking bits, root translation, rotations).
//!    The worker encodes each with its own [`PerformerEncoder`] (the same
//!    deterministic code on the same input gives the same
//!    [`crate::solve::PerformerState`]) and solves every crowd view; a take
//!    frame it solved before is read back, as the main thread's views do, so
//!    the crowd's live filters see the take's frames once and in order.
//! 3. [`Crowd::skins`] go back; the main thread hands them to
//!    [`Session::set_crowd_skins`], which drops results of an older
//!    generation (a switch while a solve was in flight).
//!
//! **Pipelining.** The main thread never waits: it draws the crowd's latest
//! result, which is at least one frame behind its own views (the page keeps
//! one request in flight and reports the lag as `status().worker.latencyFrames`).
//! Paused, the next frame catches up, so seeking shows the same pose on every
//! avatar one frame later.
//!
//! Live (WebXR) frames ([`Session::xr_frame`]) still solve every view on the
//! main thread: the XR frame loop belongs to `www/xr.js`.

use glam::{Affine3A, Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::Session;
use crate::egocentric::BodyModel;
use crate::error::{Error, Result};
use crate::geometry::skinning::inverse_rest_world;
use crate::skeleton::{HumanoidMap, Pose, Skeleton};
use crate::solve::rig::CharacterSetup;
use crate::solve::{AvatarSetup, AvatarSolver, Method, PerformerEncoder, PerformerFrame, Tracking};

/// Views the main thread keeps when the crowd is offloaded: 0 (direct) and 1.
pub const MAIN_VIEWS: usize = 2;

/// Floats per joint in a skinning array (a column-major 4×4 matrix).
pub const SKIN_FLOATS: usize = 16;

/// Leading `f64`s of a crowd input record before the rotations:
/// generation, sequence, take frame index (−1: a live stream's frame), time
/// (s), tracking bits, root translation (3), joint count.
const INPUT_HEADER: usize = 9;

/// Most take frames the worker keeps a pose of (longer takes solve the
/// frames past it again when shown again).
const MAX_KEPT_FRAMES: usize = 1 << 16;

/// One character of a plan, borrowed (serialising side).
#[derive(Serialize)]
struct CharacterRef<'a> {
    skeleton: &'a Skeleton,
    map: &'a HumanoidMap,
    body: &'a BodyModel,
    /// The floor the character stands on (the take's, for the performer).
    floor_y: f32,
}

/// One character of a plan, owned (worker side).
#[derive(Deserialize)]
struct CharacterOwned {
    skeleton: Skeleton,
    map: HumanoidMap,
    body: BodyModel,
    #[serde(default)]
    floor_y: f32,
}

impl CharacterOwned {
    fn setup(self, what: &str) -> Result<CharacterSetup> {
        let sk = self.skeleton;
        let skeleton = Skeleton::new(sk.names, sk.parents, sk.rest_local)
            .map_err(|e| Error::invalid(format!("crowd plan {what}.skeleton"), e.to_string()))?;
        if self.map.joint_of.len() != crate::skeleton::humanoid::HUMAN_BONE_COUNT
            || self
                .map
                .joint_of
                .iter()
                .flatten()
                .any(|&j| j >= skeleton.len())
        {
            return Err(Error::invalid(
                format!("crowd plan {what}.map"),
                "does not fit the skeleton",
            ));
        }
        if !self.floor_y.is_finite() {
            return Err(Error::invalid(
                format!("crowd plan {what}.floor_y"),
                "not finite",
            ));
        }
        let mut setup = crate::build::from_body(what, &skeleton, self.map, self.body)
            .map(|c| c.setup)
            .map_err(|e| Error::invalid(format!("crowd plan {what}"), e.to_string()))?;
        setup.rest.set_floor_y(self.floor_y);
        Ok(setup)
    }
}

#[derive(Serialize)]
struct PlanRef<'a> {
    generation: u64,
    method: &'static str,
    views: usize,
    performer: CharacterRef<'a>,
    avatar: CharacterRef<'a>,
}

#[derive(Deserialize)]
struct PlanOwned {
    generation: u64,
    method: String,
    views: usize,
    performer: CharacterOwned,
    avatar: CharacterOwned,
}

fn character(s: &CharacterSetup) -> CharacterRef<'_> {
    CharacterRef {
        skeleton: &s.skeleton,
        map: &s.map,
        body: &s.body,
        floor_y: s.rest.floor_y(),
    }
}

impl Session {
    /// Solves views `2..` elsewhere (`true`: the page's worker) or on the
    /// calling thread (`false`, the default) in [`Session::solve`]. Offloaded
    /// views keep the skinning matrices last given by
    /// [`Session::set_crowd_skins`] (identity until then).
    pub fn set_offload(&mut self, on: bool) {
        if self.offload != on {
            self.offload = on;
            // The views solved here and those solved there start over from
            // the take's first frame together.
            self.reset_series();
            self.crowd_backlog.borrow_mut().clear();
            self.crowd_generation += 1;
        }
    }

    /// Frames solved since start (what `status().solved_frames` reports).
    pub fn status_solved_frames(&self) -> u64 {
        self.solved_frames
    }

    /// Whether views `2..` are offloaded.
    pub fn offload(&self) -> bool {
        self.offload
    }

    /// Views solved elsewhere: `view_count − 2` when offloaded, else 0.
    pub fn offloaded_views(&self) -> usize {
        // Offline, the whole take is solved once here (the worker has no
        // look-ahead): nothing is offloaded.
        if self.offload && self.mode == super::SolveMode::Live {
            self.views.len().saturating_sub(MAIN_VIEWS)
        } else {
            0
        }
    }

    /// Changes whenever what the crowd solves changes (avatar, body model,
    /// take / performer, method, layout, offload switch); a result of
    /// another generation is dropped by [`Session::set_crowd_skins`].
    pub fn crowd_generation(&self) -> u64 {
        self.crowd_generation
    }

    /// The crowd's set-up as JSON (see the [module docs](self)), or `None`
    /// when nothing is offloaded or no avatar and performer are loaded.
    pub fn crowd_plan_json(&self) -> Option<String> {
        let (Some(a), Some(t)) = (&self.avatar, &self.take) else {
            return None;
        };
        let views = self.offloaded_views();
        if views == 0 {
            return None;
        }
        let plan = PlanRef {
            generation: self.crowd_generation,
            method: self.method.name(),
            views,
            performer: character(t.encoder.setup()),
            avatar: character(&a.setup),
        };
        Some(serde_json::to_string(&plan).expect("skeletons, maps and bodies always serialise"))
    }

    /// The performer frames for the crowd since the last call, into `out`
    /// (cleared first): records of `[generation, sequence (=
    /// solved_frames), take frame index (−1: a live stream's frame), time s,
    /// tracking bits, root x, y, z (m), joints, then x, y, z, w per joint]`,
    /// the take frames solved in order, then the frame shown. Empty when
    /// nothing is offloaded or nothing was solved.
    pub fn crowd_input(&self, out: &mut Vec<f64>) {
        out.clear();
        if self.offloaded_views() == 0 {
            return;
        }
        let mut backlog = self.crowd_backlog.borrow_mut();
        if backlog.is_empty() {
            if let Some(f) = &self.frame_in {
                push_record(out, self.crowd_generation, -1.0, f);
            }
        } else {
            out.extend_from_slice(&backlog);
            backlog.clear();
        }
        // Every record carries the sequence of this call.
        let mut at = 0;
        while at + INPUT_HEADER <= out.len() {
            out[at + 1] = self.solved_frames as f64;
            at += INPUT_HEADER + 4 * out[at + 8] as usize;
        }
    }

    /// Queues take frame `k` (as encoded on this thread) for the crowd, as
    /// a record of [`Session::crowd_input`] (the buffer is reused: no
    /// allocation once it has grown).
    pub(super) fn queue_for_crowd(&self, k: usize) {
        if self.offloaded_views() == 0 {
            return;
        }
        if let Some(f) = &self.frame_in {
            push_record(
                &mut self.crowd_backlog.borrow_mut(),
                self.crowd_generation,
                k as f64,
                f,
            );
        }
    }

    /// Uses `skins` (a [`Crowd::skins`] array: views `2..` in order, one
    /// column-major 4×4 matrix per avatar joint) as the offloaded views'
    /// skinning matrices. Returns `false` (nothing changes) when `generation`
    /// is not the current one; errors when the length does not fit.
    pub fn set_crowd_skins(&mut self, generation: u64, skins: &[f32]) -> Result<bool> {
        if generation != self.crowd_generation {
            return Ok(false);
        }
        let views = self.offloaded_views();
        let joints = self.avatar.as_ref().map_or(0, |a| a.avatar.skeleton.len());
        if skins.len() != views * joints * SKIN_FLOATS {
            return Err(Error::invalid(
                "crowd result",
                format!(
                    "{} floats for {views} views of {joints} joints (want {})",
                    skins.len(),
                    views * joints * SKIN_FLOATS
                ),
            ));
        }
        for (v, chunk) in self.views[MAIN_VIEWS..]
            .iter_mut()
            .zip(skins.chunks_exact((joints * SKIN_FLOATS).max(1)))
        {
            for (m, c) in v
                .skin_from_bind
                .iter_mut()
                .zip(chunk.chunks_exact(SKIN_FLOATS))
            {
                *m = Mat4::from_cols_slice(c);
            }
        }
        Ok(true)
    }
}

/// The worker's side: the crowd views of one plan, solved from the main
/// thread's performer frames. Allocation-free per frame.
pub struct Crowd {
    generation: u64,
    skeleton: Skeleton,
    encoder: PerformerEncoder,
    solvers: Vec<AvatarSolver>,
    inverse_rest: Vec<Affine3A>,
    world: Vec<Affine3A>,
    frame: PerformerFrame,
    skins: Vec<f32>,
    micros: Vec<f32>,
    sequence: f64,
    /// Per take frame, the crowd's pose (every crowd view solves the same
    /// frame alike), once solved.
    kept: Vec<Option<Pose>>,
}

impl Crowd {
    /// Builds the crowd of a [`Session::crowd_plan_json`] document. Errors
    /// name the part that does not parse or fit.
    pub fn from_plan_json(json: &str) -> Result<Self> {
        let plan: PlanOwned =
            serde_json::from_str(json).map_err(|e| Error::parse("crowd plan", e.to_string()))?;
        if !(1..=super::MAX_CROWD).contains(&plan.views) {
            return Err(Error::invalid(
                "crowd plan views",
                format!("{} views: give 1 to {}", plan.views, super::MAX_CROWD),
            ));
        }
        let method: Method = plan.method.parse()?;
        let performer = plan.performer.setup("performer")?;
        let avatar: AvatarSetup = plan.avatar.setup("avatar")?;
        let encoder = PerformerEncoder::new(performer)?;
        let solvers = (0..plan.views)
            .map(|_| AvatarSolver::new(avatar.clone(), super::SolveMode::Live.options(method)))
            .collect::<Result<Vec<_>>>()?;
        let n = avatar.skeleton.len();
        let rest = Pose::rest(&encoder.setup().skeleton);
        Ok(Self {
            generation: plan.generation,
            inverse_rest: inverse_rest_world(&avatar.skeleton),
            world: avatar.skeleton.rest_world_vec(),
            skins: vec![0.0; plan.views * n * SKIN_FLOATS],
            micros: vec![0.0; plan.views],
            skeleton: avatar.skeleton.clone(),
            solvers,
            encoder,
            frame: PerformerFrame::tracked(rest, 0.0),
            sequence: f64::NAN,
            kept: Vec::new(),
        })
    }

    /// The plan's generation.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Crowd views.
    pub fn views(&self) -> usize {
        self.solvers.len()
    }

    /// Avatar joints per view.
    pub fn joints(&self) -> usize {
        self.inverse_rest.len()
    }

    /// The sequence number of the last solved input (NaN before the first).
    pub fn sequence(&self) -> f64 {
        self.sequence
    }

    /// Encodes one [`Session::crowd_input`] array and solves every view:
    /// fills [`Crowd::skins`] and [`Crowd::micros`]. Returns the encoding
    /// time, microseconds. Errors (nothing changes) for another
    /// generation, a malformed array or more joints than the performer has.
    pub fn solve(&mut self, input: &[f64], clock_ms: &dyn Fn() -> f64) -> Result<f64> {
        let ctx = "crowd input";
        if input.len() < INPUT_HEADER {
            return Err(Error::invalid(
                ctx,
                format!("{} values, want at least {INPUT_HEADER}", input.len()),
            ));
        }
        // Check every record before solving any (nothing changes on error).
        let n = self.encoder.setup().skeleton.len();
        let mut records = Vec::new();
        let mut at = 0;
        while at < input.len() {
            let r = &input[at..];
            if r.len() < INPUT_HEADER {
                return Err(Error::invalid(
                    ctx,
                    format!(
                        "record at {at}: {} values, want at least {INPUT_HEADER}",
                        r.len()
                    ),
                ));
            }
            if r[0] != self.generation as f64 {
                return Err(Error::invalid(
                    ctx,
                    format!("generation {} is not the plan's {}", r[0], self.generation),
                ));
            }
            let joints = r[8];
            if !(joints >= 0.0 && joints <= n as f64 && joints.fract() == 0.0) {
                return Err(Error::invalid(
                    ctx,
                    format!("{joints} joints, the performer has {n}"),
                ));
            }
            let len = INPUT_HEADER + 4 * joints as usize;
            if r.len() < len {
                return Err(Error::invalid(
                    ctx,
                    format!("{} values for {joints} joints (want {len})", r.len()),
                ));
            }
            if !r[4].is_finite() || r[4] < 0.0 || r[4] > 127.0 {
                return Err(Error::invalid(ctx, "tracking bits out of range"));
            }
            let k = r[2];
            if !(k == -1.0 || (k >= 0.0 && k.fract() == 0.0)) {
                return Err(Error::invalid(ctx, format!("frame index {k}")));
            }
            records.push((at, len));
            at += len;
        }
        let mut encode_us = 0.0;
        for (at, len) in records {
            encode_us = self.solve_record(&input[at..at + len], clock_ms);
        }
        Ok(encode_us)
    }

    /// One checked record: a take frame kept before is read back, any other
    /// is encoded and solved on every view (and kept when it is a take's).
    fn solve_record(&mut self, r: &[f64], clock_ms: &dyn Fn() -> f64) -> f64 {
        let index = (r[2] >= 0.0)
            .then(|| r[2] as usize)
            .filter(|&k| k < MAX_KEPT_FRAMES);
        self.sequence = r[1];
        if let Some(pose) = index
            .and_then(|k| self.kept.get(k))
            .and_then(Option::as_ref)
        {
            self.skeleton.world_transforms(pose, &mut self.world);
            let stride = self.inverse_rest.len() * SKIN_FLOATS;
            write_skin(&self.world, &self.inverse_rest, &mut self.skins[..stride]);
            // Every crowd view shows the same kept pose.
            for k in 1..self.solvers.len() {
                self.skins.copy_within(..stride, k * stride);
            }
            return 0.0;
        }
        let f = &mut self.frame;
        f.time_s = r[3];
        f.tracking = Tracking::from_bits(r[4] as u8);
        f.pose.root_translation = Vec3::new(r[5] as f32, r[6] as f32, r[7] as f32);
        f.pose.local_rotations.clear();
        f.pose.local_rotations.extend(
            r[INPUT_HEADER..]
                .chunks_exact(4)
                .map(|q| Quat::from_xyzw(q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32)),
        );
        let t0 = clock_ms();
        let state = self.encoder.encode(&self.frame);
        let encode_us = (clock_ms() - t0) * 1000.0;
        let stride = self.inverse_rest.len() * SKIN_FLOATS;
        for (k, solver) in self.solvers.iter_mut().enumerate() {
            let t1 = clock_ms();
            let solved = solver.solve(state);
            self.skeleton
                .world_transforms(&solved.pose, &mut self.world);
            write_skin(
                &self.world,
                &self.inverse_rest,
                &mut self.skins[k * stride..(k + 1) * stride],
            );
            self.micros[k] = ((clock_ms() - t1) * 1000.0) as f32;
        }
        if let (Some(k), Some(first)) = (index, self.solvers.first()) {
            if self.kept.len() <= k {
                self.kept.resize(k + 1, None);
            }
            self.kept[k] = Some(first.output().pose.clone());
        }
        encode_us
    }

    /// Skinning matrices of every view after the last solve: view-major,
    /// one column-major 4×4 matrix per avatar joint (`skin_from_bind`,
    /// model space), what [`Session::set_crowd_skins`] takes.
    pub fn skins(&self) -> &[f32] {
        &self.skins
    }

    /// Per view, the last solve + skinning time, microseconds.
    pub fn micros(&self) -> &[f32] {
        &self.micros
    }
}

/// Appends one crowd input record of `f` (the sequence slot is set when
/// the input is taken, see [`Session::crowd_input`]).
fn push_record(out: &mut Vec<f64>, generation: u64, index: f64, f: &PerformerFrame) {
    let r = f.pose.root_translation;
    out.extend_from_slice(&[
        generation as f64,
        f64::NAN,
        index,
        f.time_s,
        f.tracking.to_bits() as f64,
        r.x as f64,
        r.y as f64,
        r.z as f64,
        f.pose.local_rotations.len() as f64,
    ]);
    for q in &f.pose.local_rotations {
        out.extend(q.to_array().iter().map(|&v| v as f64));
    }
}

/// Column-major `skin_from_bind = world · rest_world⁻¹` per joint into
/// `out` (16 floats per joint).
fn write_skin(world: &[Affine3A], inverse_rest: &[Affine3A], out: &mut [f32]) {
    for ((o, w), inv) in out
        .chunks_exact_mut(SKIN_FLOATS)
        .zip(world)
        .zip(inverse_rest)
    {
        Mat4::from(*w * *inv).write_cols_to_slice(o);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::web::demo::{demo_take, DEFAULT_TAKE};

    fn clock() -> f64 {
        0.0
    }

    /// The page's default: the ogre file, hand_on_belly, egocentric.
    fn default_session() -> Session {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
        let mut s = Session::new();
        let glb = std::fs::read(dir.join("avatars/ogre.glb")).unwrap();
        s.load_avatar_bytes(&glb, "ogre.glb", None).unwrap();
        let bvh = std::fs::read(dir.join("takes/hand_on_belly.bvh")).unwrap();
        s.load_take_bytes(&bvh, "hand_on_belly.bvh").unwrap();
        s
    }

    fn skins_of(s: &Session, k: usize) -> Vec<f32> {
        s.skin_matrices(k)
            .iter()
            .flat_map(|m| m.to_cols_array())
            .collect()
    }

    #[test]
    fn the_worker_crowd_solves_bit_for_bit_like_the_main_thread() {
        // The worker rebuilds the same set-ups through build::from_body
        // and encodes the same frame with the same code: every offloaded view
        // must equal what the same session solves for it on one thread.
        let mut main = default_session();
        main.set_layout(4, true).unwrap();
        let mut reference = default_session();
        reference.set_layout(4, true).unwrap();
        main.set_offload(true);
        assert_eq!(main.offloaded_views(), 3);
        let mut crowd = Crowd::from_plan_json(&main.crowd_plan_json().unwrap()).unwrap();
        assert_eq!(
            (crowd.views(), crowd.generation()),
            (3, main.crowd_generation())
        );
        let mut input = Vec::new();
        // Played in order, as the page plays a take: the worker's live
        // solvers see every frame the main thread's do.
        for f in 0..120 {
            for s in [&mut main, &mut reference] {
                s.seek(f.min(s.frame_count() - 1)).unwrap();
                s.solve(&clock).unwrap();
            }
            main.crowd_input(&mut input);
            crowd.solve(&input, &clock).unwrap();
            if ![0, 40, 75, 119].contains(&f) {
                continue;
            }
            assert_eq!(crowd.sequence(), main.status("").solved_frames as f64);
            assert!(main
                .set_crowd_skins(main.crowd_generation(), crowd.skins())
                .unwrap());
            for k in 0..main.view_count() {
                assert_eq!(
                    skins_of(&main, k),
                    skins_of(&reference, k),
                    "frame {f} view {k}"
                );
            }
            // And the crowd is not in its rest pose (identity skins): something moved.
            let identity = Mat4::IDENTITY.to_cols_array();
            let moved = skins_of(&main, 3)
                .chunks_exact(SKIN_FLOATS)
                .any(|m| m.iter().zip(&identity).any(|(a, b)| (a - b).abs() > 1e-3));
            assert!(moved, "frame {f}");
        }
    }

    #[test]
    fn a_stale_generation_is_dropped_and_bad_inputs_are_errors() {
        let mut s = Session::new();
        s.load_preset_avatar("child").unwrap();
        s.set_take(demo_take(DEFAULT_TAKE).unwrap()).unwrap();
        s.set_layout(3, false).unwrap();
        s.set_offload(true);
        s.solve(&clock).unwrap();
        let mut crowd = Crowd::from_plan_json(&s.crowd_plan_json().unwrap()).unwrap();
        let mut input = Vec::new();
        s.crowd_input(&mut input);
        crowd.solve(&input, &clock).unwrap();
        let g = s.crowd_generation();
        s.set_method("direct").unwrap();
        assert_ne!(s.crowd_generation(), g);
        // A result solved before the switch is not used.
        assert!(!s.set_crowd_skins(g, crowd.skins()).unwrap());
        // Nor an input of the old plan by the new crowd, nor a short one.
        let mut next = Crowd::from_plan_json(&s.crowd_plan_json().unwrap()).unwrap();
        let e = next.solve(&input, &clock).unwrap_err();
        assert!(e.to_string().contains("generation"), "{e}");
        s.crowd_input(&mut input);
        let e = next.solve(&input[..input.len() - 1], &clock).unwrap_err();
        assert!(e.to_string().contains("values for"), "{e}");
        let e = s
            .set_crowd_skins(s.crowd_generation(), &crowd.skins()[1..])
            .unwrap_err();
        assert!(e.to_string().contains("crowd result"), "{e}");
        assert!(Crowd::from_plan_json("{").is_err());
        // Nothing offloaded: no plan, no input.
        s.set_offload(false);
        assert!(s.crowd_plan_json().is_none());
        s.crowd_input(&mut input);
        assert!(input.is_empty());
    }
}

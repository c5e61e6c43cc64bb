//! [`Session`]: everything the browser page does, in pure Rust (no
//! wasm-bindgen, web-sys or wgpu types), so it is tested natively: the loaded
//! avatar and take, the views and their retargeting methods, the playhead,
//! per-frame solve times and contact metrics, calibration, the status
//! report and the exports.
//!
//! **Views.** One performer (the take) drives several avatar views through
//! one [`PerformerEncoder`]: view 0 is always [`Method::Direct`] (the
//! paper's baseline, shown for comparison; it can be hidden), views `1..`
//! use the selected method (default [`Method::Egocentric`]; more than one
//! when the page asks for a crowd, to measure the cost per avatar). Every
//! view has its own [`AvatarSolver`] on the same [`AvatarSetup`].
//!
//! **Solving.** Takes are solved with the options the CLI and the
//! evaluation use ([`SolveMode`]): live (filters, foot lock; each frame
//! after the ones before it) or offline (look-ahead over the whole take).
//! Every frame is solved once, in order, and kept per view, so scrubbing,
//! looping and exports see the same pose for the same frame wherever the
//! playhead came from: seeking forward solves the frames in between,
//! seeking back reads what was solved. Live sources (WebXR, WebHID, a
//! remote performer) are solved as they come, with the live options. The
//! solve time of a view is the shared encoding plus that view's solve, read
//! from the clock the caller passes.
//!
//! **Characters.** Avatars and performers are built by the library's one
//! builder ([`crate::build`]), as the CLI and the evaluation build them: an
//! avatar read from a file is fitted to its mesh as it loads;
//! [`Session::calibrate`] returns that versioned JSON document, which the
//! page caches by the file's SHA-256 and gives back on the next visit
//! through [`Session::apply_calibration`] (or to
//! [`Session::load_avatar_bytes`], which then skips the fit).
//!
//! **Metrics** ([`metrics`]): per frame and view, the signed distance of
//! every target to the nearest body element of the posed avatar; the
//! performer's contacts (targets within 1.5 cm on the performer) are the
//! ones compared.

pub mod crowd;
pub mod hid;
pub mod live;
pub mod metrics;
pub mod remote;
pub mod vmc;

use glam::{Affine3A, Mat4, Vec3};
use serde::Serialize;

use crate::build::{self, BuildOptions};
use crate::calibrate::{content_hash, Calibration, FitSource};
use crate::egocentric::{EgoFrame, PosedBody};
use crate::error::{Error, Result};
use crate::geometry::skinning::inverse_rest_world;
use crate::io::gltf_write::{write_glb, write_vrma, AvatarAnimation, GlbOptions};
use crate::live::PerformerCalibration;
use crate::skeleton::Pose;
pub use crate::solve::Method;
use crate::solve::{
    AvatarSetup, AvatarSolver, PerformerEncoder, PerformerFrame, Retargeter, SolveOptions,
};
use crate::{Avatar, Take};
use live::{LiveSlot, XrStatus};
use metrics::{contact_error_m, element_name, performer_contacts, target_name, TargetDistances};

/// Most avatars the selected method can be shown on at once.
pub const MAX_CROWD: usize = 16;

/// Where the avatar's body model came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BodySource {
    /// Anthropometric ratios on the skeleton (no mesh follows it).
    Anthropometric,
    /// A generated preset, fitted to its generated mesh.
    Generated,
    /// Fitted to the file's mesh in this session.
    Calibrated,
    /// A calibration document given back (the page's cache).
    Cached,
}

/// The loaded avatar with its solver set-up.
struct AvatarSlot {
    avatar: Avatar,
    setup: AvatarSetup,
    /// The calibration document of `setup.body`.
    calibration: Calibration,
    inverse_rest_world: Vec<Affine3A>,
    body_source: BodySource,
    /// SHA-256 of the file it was read from (`None` for generated avatars).
    sha256: Option<String>,
}

/// How takes are solved: the two option sets users run everywhere (the
/// CLI's `--offline`, the evaluation's `--offline`, the npm package's
/// offline solve).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SolveMode {
    /// Causal: each frame from the ones before it ([`SolveOptions::default`]).
    #[default]
    Live,
    /// Look-ahead over the whole take (`SolveOptions::offline`).
    Offline,
}

impl SolveMode {
    /// The solver options of `method` in this mode.
    pub fn options(self, method: Method) -> SolveOptions {
        SolveOptions {
            method,
            offline: self == SolveMode::Offline,
            ..SolveOptions::default()
        }
    }

    /// `"live"` or `"offline"`.
    pub fn name(self) -> &'static str {
        match self {
            SolveMode::Live => "live",
            SolveMode::Offline => "offline",
        }
    }
}

impl std::str::FromStr for SolveMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "live" => Ok(SolveMode::Live),
            "offline" => Ok(SolveMode::Offline),
            other => Err(Error::invalid(
                format!("solve mode '{other}'"),
                "unknown (known: live, offline)",
            )),
        }
    }
}

/// The loaded take with its performer.
struct TakeSlot {
    take: Take,
    encoder: PerformerEncoder,
}

/// One avatar view: a solver and what the last solve produced.
struct View {
    solver: AvatarSolver,
    world: Vec<Affine3A>,
    skin_from_bind: Vec<Mat4>,
    posed: PosedBody,
    distances: TargetDistances,
    /// Per take frame: the last solve time, microseconds (NaN: not solved yet).
    solve_micros: Vec<f32>,
    /// Per take frame: contact error, metres (NaN: not solved or no contact).
    contact_error_m: Vec<f32>,
    /// Per take frame: deepest penetration, metres (NaN: not solved).
    penetration_m: Vec<f32>,
    /// Per take frame: the pose solved for it (`None`: not solved yet).
    solved: Vec<Option<Pose>>,
    last_micros: f64,
}

/// What the page shows about a loaded avatar.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct AvatarInfo {
    /// Avatar name.
    pub name: String,
    /// Format label (`"VRM 1.0"`, `"generated"`…).
    pub format: String,
    /// Skeleton joints.
    pub joints: usize,
    /// Humanoid bones mapped (of 55).
    pub mapped_bones: usize,
    /// Meshes.
    pub meshes: usize,
    /// Vertices over all meshes.
    pub vertices: usize,
    /// Triangles over all meshes.
    pub triangles: usize,
    /// Estimated standing height, metres.
    pub height_m: f32,
    /// Where the body model came from.
    pub body: BodySource,
    /// SHA-256 of the file (absent for generated avatars).
    pub sha256: Option<String>,
    /// Reader warnings and mapping notes, as text.
    pub warnings: Vec<String>,
}

/// What the page shows about a loaded take.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct TakeInfo {
    /// Take name.
    pub name: String,
    /// Format label.
    pub format: String,
    /// Skeleton joints.
    pub joints: usize,
    /// Humanoid bones mapped (of 55).
    pub mapped_bones: usize,
    /// Frames.
    pub frames: usize,
    /// Frames per second.
    pub fps: f32,
    /// Duration, seconds.
    pub duration_s: f32,
    /// Reader warnings and mapping notes, as text.
    pub warnings: Vec<String>,
}

/// A contact of the performer as the selected view reproduces it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ContactInfo {
    /// Target name (layout), e.g. `"right_palm_center"`.
    pub target: &'static str,
    /// Nearest element on the avatar (layout name), e.g. `"trunk_front_2_l"`.
    pub element: &'static str,
    /// Signed distance on the avatar, metres (negative: inside).
    pub distance_m: f32,
    /// Same target's signed distance on the direct view, metres (`None` when hidden).
    pub direct_distance_m: Option<f32>,
}

/// A retargeting method as the status lists it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MethodInfo {
    /// API name.
    pub name: &'static str,
    /// Whether it can be selected (all can, in this build).
    pub available: bool,
}

/// The page's status, serialised as plain JSON (`window.selftouch.status()`).
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct Status {
    /// `"webgpu"`, `"webgl2"` or `"none"` (set by the web layer).
    pub backend: String,
    /// The loaded avatar.
    pub avatar: Option<AvatarInfo>,
    /// The loaded take.
    pub take: Option<TakeInfo>,
    /// Current frame index.
    pub frame: usize,
    /// Frames in the take (0 without one).
    pub frame_count: usize,
    /// Playhead, seconds.
    pub time_s: f32,
    /// Frames solved since start (advances every [`Session::solve`]).
    pub solved_frames: u64,
    /// Selected method.
    pub method: &'static str,
    /// Every method and whether it is available.
    pub methods: Vec<MethodInfo>,
    /// Solve time of the selected method on the last frame (shared encoding +
    /// first selected view), microseconds (0 before the first).
    pub solve_micros: f64,
    /// Same for the direct view (0 when hidden).
    pub direct_solve_micros: f64,
    /// Avatars solved with the selected method (the crowd size).
    pub avatars: usize,
    /// Whether the direct view is shown.
    pub direct_view: bool,
    /// The performer's contacts on the current frame, as the selected view
    /// reproduces them.
    pub contacts: Vec<ContactInfo>,
    /// Contact error of the selected view on this frame: the largest
    /// `|distance|` over the contacts, metres (`None` without contacts).
    pub contact_error_m: Option<f32>,
    /// Deepest penetration of a target into the avatar's body on this frame
    /// (selected view), metres.
    pub penetration_m: f32,
    /// Errors since start (failed solves, panics reported by the web layer), newest last.
    pub errors: Vec<String>,
    /// The live (WebXR) source: see [`live`].
    pub xr: XrStatus,
}

/// Keeps at most this many error messages.
const MAX_ERRORS: usize = 32;

/// The page's state. See the [module docs](self).
pub struct Session {
    avatar: Option<AvatarSlot>,
    take: Option<TakeSlot>,
    method: Method,
    crowd: usize,
    direct_view: bool,
    time_s: f32,
    frame: usize,
    solved_frames: u64,
    errors: Vec<String>,
    /// View 0: direct; views 1..: the selected method.
    views: Vec<View>,
    frame_in: Option<PerformerFrame>,
    performer_world: Vec<Affine3A>,
    performer_distances: TargetDistances,
    performer_contacts: u32,
    ego_scratch: Box<EgoFrame>,
    /// The live source while one is active.
    live: Option<LiveSlot>,
    /// The performer calibration the next live source uses, and whether it
    /// was measured (else the preset's).
    live_calibration: (PerformerCalibration, bool),
    /// Performer page: the sending end of the remote view.
    remote_tx: Option<crate::remote::stream::Sender>,
    /// Viewer page: the receiving end.
    remote_rx: Option<Box<remote::Receiver>>,
    /// WebHID trackers ([`hid`]), once a report came.
    hid: Option<Box<hid::HidSlot>>,
    /// Views `2..` are solved elsewhere (the page's worker, [`crowd`]).
    offload: bool,
    /// Live or offline solving of takes.
    mode: SolveMode,
    /// The next take frame the views' live solvers expect (frames before it
    /// are solved and kept).
    next_frame: usize,
    /// Take frames solved here since the crowd's last input ([`crowd`]).
    crowd_backlog: std::cell::RefCell<Vec<f64>>,
    /// Bumped whenever what the crowd solves changes ([`crowd`]).
    crowd_generation: u64,
}

impl Default for Session {
    fn default() -> Self {
        Self::new()
    }
}

fn warnings_text(w: &[crate::Warning], notes: &[String]) -> Vec<String> {
    w.iter()
        .map(|w| w.to_string())
        .chain(notes.iter().cloned())
        .collect()
}

fn mapped(map: &crate::HumanoidMap) -> usize {
    map.joint_of.iter().filter(|j| j.is_some()).count()
}

fn nan_vec(n: usize) -> Vec<f32> {
    vec![f32::NAN; n]
}

impl View {
    fn new(setup: &AvatarSetup, options: SolveOptions, frames: usize) -> Result<Self> {
        let n = setup.skeleton.len();
        let solver = AvatarSolver::new(setup.clone(), options)?;
        let rest = setup.skeleton.rest_world_vec();
        Ok(Self {
            posed: setup.body.posed(&rest),
            solver,
            world: rest,
            skin_from_bind: vec![Mat4::IDENTITY; n],
            distances: TargetDistances::default(),
            solve_micros: nan_vec(frames),
            contact_error_m: nan_vec(frames),
            penetration_m: nan_vec(frames),
            solved: vec![None; frames],
            last_micros: 0.0,
        })
    }

    fn method(&self) -> Method {
        self.solver.options().method
    }
}

impl Session {
    /// An empty session: no avatar, no take, method `egocentric`, one
    /// avatar of it beside the direct view.
    pub fn new() -> Self {
        Self {
            avatar: None,
            take: None,
            method: Method::Egocentric,
            crowd: 1,
            direct_view: true,
            time_s: 0.0,
            frame: 0,
            solved_frames: 0,
            errors: Vec::new(),
            views: Vec::new(),
            frame_in: None,
            performer_world: Vec::new(),
            performer_distances: TargetDistances::default(),
            performer_contacts: 0,
            ego_scratch: Box::new(EgoFrame::new()),
            live: None,
            live_calibration: (PerformerCalibration::preset(), false),
            remote_tx: None,
            remote_rx: None,
            hid: None,
            offload: false,
            mode: SolveMode::Live,
            next_frame: 0,
            crowd_backlog: Default::default(),
            crowd_generation: 0,
        }
    }

    /// Loads an avatar from file bytes (glTF, GLB, VRM; the kind is read from
    /// the bytes), built by [`build::avatar`]: with `calibration` (a document
    /// made earlier for this file) when given, else fitted to its mesh.
    /// `name` names the file in errors. On error the previous avatar stays.
    pub fn load_avatar_bytes(
        &mut self,
        bytes: &[u8],
        name: &str,
        calibration: Option<&str>,
    ) -> Result<AvatarInfo> {
        let avatar = crate::io::read_avatar_bytes(bytes, None, name)?;
        let doc = calibration
            .map(Calibration::from_json)
            .transpose()
            .map_err(|e| prefix(name, e))?;
        let sha = content_hash(bytes);
        let opts = BuildOptions {
            calibration: doc.as_ref(),
            file_sha256: Some(&sha),
            ..BuildOptions::default()
        };
        let c = build::avatar(&avatar, &opts).map_err(|e| prefix(name, e))?;
        let source = source_of(&c);
        self.install_avatar(avatar, c, source, Some(sha))
    }

    /// Uses a generated avatar preset (`man`, `woman`, `child`, `ogre`,
    /// `performer`), built by [`build::preset`] (its generated mesh fitted).
    pub fn load_preset_avatar(&mut self, name: &str) -> Result<AvatarInfo> {
        let (avatar, c) = build::preset(name)?;
        self.install_avatar(avatar, c, BodySource::Generated, None)
    }

    /// Uses an already read `avatar`, built by [`build::avatar`].
    pub fn set_avatar(&mut self, avatar: Avatar) -> Result<AvatarInfo> {
        let c = build::avatar(&avatar, &BuildOptions::default())?;
        let source = source_of(&c);
        self.install_avatar(avatar, c, source, None)
    }

    fn install_avatar(
        &mut self,
        avatar: Avatar,
        character: build::Character,
        body_source: BodySource,
        sha256: Option<String>,
    ) -> Result<AvatarInfo> {
        let setup = character.setup;
        let frames = self.frame_count();
        // Build every view before replacing anything, so an error keeps the old state.
        let views = build_views(&setup, self.mode, self.method, self.crowd, frames)?;
        self.avatar = Some(AvatarSlot {
            inverse_rest_world: inverse_rest_world(&avatar.skeleton),
            avatar,
            setup,
            calibration: character.calibration,
            body_source,
            sha256,
        });
        self.views = views;
        self.next_frame = 0;
        self.crowd_backlog.get_mut().clear();
        self.crowd_generation += 1;
        Ok(self.avatar_info().expect("just set"))
    }

    /// SHA-256 of the loaded avatar's file (the calibration cache key), if
    /// it came from a file.
    pub fn avatar_sha256(&self) -> Option<&str> {
        self.avatar.as_ref()?.sha256.as_deref()
    }

    /// The loaded avatar's calibration document (JSON, keyed to the file's
    /// hash when the avatar came from a file), for the page's cache. When
    /// the body came from a document, the avatar is fitted to its mesh
    /// again first (the page's "recalibrate"). Errors without an avatar or
    /// when the fit fails (the avatar keeps its current body model).
    pub fn calibrate(&mut self) -> Result<String> {
        let a = self
            .avatar
            .as_ref()
            .ok_or_else(|| Error::invalid("calibrate", "no avatar is loaded"))?;
        if a.body_source != BodySource::Cached {
            return Ok(a.calibration.to_json());
        }
        let opts = BuildOptions {
            file_sha256: a.sha256.as_deref(),
            ..BuildOptions::default()
        };
        let c = build::avatar(&a.avatar, &opts)?;
        let json = c.calibration.to_json();
        let source = source_of(&c);
        self.use_character(c, source)?;
        Ok(json)
    }

    /// Uses a calibration document made earlier by [`Session::calibrate`]
    /// for this avatar. Errors (the avatar keeps its body model) when the
    /// document is invalid, older than skin heights (version 1), or belongs
    /// to another file (hash) or skeleton.
    pub fn apply_calibration(&mut self, json: &str) -> Result<()> {
        let a = self
            .avatar
            .as_ref()
            .ok_or_else(|| Error::invalid("calibration", "no avatar is loaded"))?;
        let cal = Calibration::from_json(json)?;
        // The page's cache holds documents this build made; one from before
        // skin heights (version 1: flat bands, no field) is stale, so the
        // page recalibrates instead of solving on the older body.
        if cal.notes.iter().any(|n| n == crate::calibrate::V1_NOTE) {
            return Err(Error::invalid(
                "calibration.version",
                "a version 1 document (made before skin heights): recalibrate",
            ));
        }
        if let Some(h) = &a.sha256 {
            if &cal.asset.sha256 != h {
                return Err(Error::invalid(
                    "calibration.asset.sha256",
                    format!(
                        "{} is not the loaded file's hash {h}: recalibrate",
                        cal.asset.sha256
                    ),
                ));
            }
        }
        let opts = BuildOptions {
            calibration: Some(&cal),
            file_sha256: a.sha256.as_deref(),
            ..BuildOptions::default()
        };
        let c = build::avatar(&a.avatar, &opts)?;
        self.use_character(c, BodySource::Cached)
    }

    fn use_character(&mut self, c: build::Character, source: BodySource) -> Result<()> {
        let views = build_views(
            &c.setup,
            self.mode,
            self.method,
            self.crowd,
            self.frame_count(),
        )?;
        let a = self.avatar.as_mut().expect("checked by the callers");
        a.setup = c.setup;
        a.calibration = c.calibration;
        a.body_source = source;
        self.views = views;
        self.next_frame = 0;
        self.crowd_backlog.get_mut().clear();
        self.crowd_generation += 1;
        Ok(())
    }

    /// Loads the first take of a file (BVH, VRMA, or a glTF / GLB / VRM with
    /// an animation). On error the previous take stays.
    pub fn load_take_bytes(&mut self, bytes: &[u8], name: &str) -> Result<TakeInfo> {
        let take = crate::io::first_take_of_bytes(bytes, name)?;
        self.set_take(take).map_err(|e| prefix(name, e))
    }

    /// Uses `take`. Errors when it has no frames or cannot be mapped.
    pub fn set_take(&mut self, take: Take) -> Result<TakeInfo> {
        take.validate(true)?;
        let setup = build::performer_of_take(&take, &BuildOptions::default())?.setup;
        self.install_take(take, setup)
    }

    /// Uses `take` with the performer `setup` (built for its skeleton).
    fn install_take(
        &mut self,
        take: Take,
        setup: crate::solve::PerformerSetup,
    ) -> Result<TakeInfo> {
        take.validate(true)?;
        let rest = setup.skeleton.rest_world_vec();
        let encoder = PerformerEncoder::new(setup)?;
        self.performer_world = rest;
        self.frame_in = Some(PerformerFrame::tracked(Pose::rest(&take.skeleton), 0.0));
        self.take = Some(TakeSlot { take, encoder });
        self.time_s = 0.0;
        self.frame = 0;
        self.reset_series();
        self.crowd_generation += 1;
        Ok(self.take_info().expect("just set"))
    }

    /// Forgets every solved frame: the views' solvers start over from the
    /// take's first frame (after a change of avatar, take, method, layout or
    /// mode).
    fn reset_series(&mut self) {
        let n = self.frame_count();
        for v in &mut self.views {
            v.solver.reset();
            v.solve_micros = nan_vec(n);
            v.contact_error_m = nan_vec(n);
            v.penetration_m = nan_vec(n);
            v.solved = vec![None; n];
        }
        self.next_frame = 0;
        self.crowd_backlog.get_mut().clear();
    }

    /// Selects how takes are solved: `"live"` or `"offline"`. Errors name
    /// the known modes; the solved frames are forgotten.
    pub fn set_solve_mode(&mut self, name: &str) -> Result<()> {
        self.mode = name.parse()?;
        self.rebuild_views()
    }

    /// How takes are solved.
    pub fn solve_mode(&self) -> SolveMode {
        self.mode
    }

    /// Selects the method of views `1..` by name (`egocentric`, `direct`,
    /// `scaled-ik`). Errors name the known methods.
    pub fn set_method(&mut self, name: &str) -> Result<()> {
        let m: Method = name.parse()?;
        self.method = m;
        self.rebuild_views()
    }

    /// Shows `count` avatars (1 ..= [`MAX_CROWD`]) solved with the selected
    /// method, and the direct view or not.
    pub fn set_layout(&mut self, count: usize, direct_view: bool) -> Result<()> {
        if !(1..=MAX_CROWD).contains(&count) {
            return Err(Error::invalid(
                "layout",
                format!("{count} avatars: give 1 to {MAX_CROWD}"),
            ));
        }
        self.crowd = count;
        self.direct_view = direct_view;
        self.rebuild_views()
    }

    fn rebuild_views(&mut self) -> Result<()> {
        if let Some(a) = &self.avatar {
            self.views = build_views(
                &a.setup,
                self.mode,
                self.method,
                self.crowd,
                self.frame_count(),
            )?;
        }
        self.next_frame = 0;
        self.crowd_backlog.get_mut().clear();
        self.crowd_generation += 1;
        Ok(())
    }

    /// The selected method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Frames in the take (0 without one).
    pub fn frame_count(&self) -> usize {
        self.take.as_ref().map_or(0, |t| t.take.frames.len())
    }

    /// The current frame index.
    pub fn frame(&self) -> usize {
        self.frame
    }

    /// Moves the playhead to `frame`. Errors without a take or out of range.
    pub fn seek(&mut self, frame: usize) -> Result<()> {
        let n = self.frame_count();
        if n == 0 {
            return Err(Error::invalid("seek", "no take is loaded"));
        }
        if frame >= n {
            return Err(Error::invalid(
                format!("seek to frame {frame}"),
                format!("the take has frames 0..={}", n - 1),
            ));
        }
        self.frame = frame;
        self.time_s = frame as f32 * self.take.as_ref().map_or(1.0, |t| t.take.frame_time_s);
        Ok(())
    }

    /// Advances the playhead by `dt_s` seconds (negative plays backwards),
    /// looping over the take. Errors for a non-finite `dt_s`; without a take
    /// it does nothing.
    pub fn step(&mut self, dt_s: f64) -> Result<()> {
        if !dt_s.is_finite() {
            return Err(Error::invalid(
                "step",
                format!("time step {dt_s} s is not finite"),
            ));
        }
        let Some(t) = &self.take else { return Ok(()) };
        let duration = t.take.duration_s() as f64;
        let time = (self.time_s as f64 + dt_s).rem_euclid(duration);
        self.time_s = time as f32;
        self.frame =
            ((time / t.take.frame_time_s as f64).floor() as usize).min(t.take.frames.len() - 1);
        Ok(())
    }

    /// Solves the current frame on every view: fills each view's skinning
    /// matrices ([`Session::skin_matrices`]), its metrics, and the
    /// performer's joint transforms. `clock_ms` reads a monotonic clock in
    /// milliseconds (the page passes `performance.now`). Without a take the
    /// avatars stay in their rest pose. While a live source is active
    /// ([`Session::xr_begin`]) it does nothing: live frames are solved by
    /// [`Session::xr_frame`]. On a viewer page the performer pose is the
    /// remote stream's, played out at `clock_ms()` ([`remote`]).
    /// Takes allocate only the first time a frame is solved (its pose is
    /// kept); showing a kept frame again is allocation-free.
    pub fn solve(&mut self, clock_ms: &dyn Fn() -> f64) -> Result<()> {
        if self.live.is_some() {
            return Ok(());
        }
        // A viewer page plays the remote performer out of its jitter buffer.
        let remote = self.remote_playout(clock_ms());
        if remote == Some(false) {
            return Ok(());
        }
        if remote.is_none() && self.hid.is_none() && self.take.is_some() && self.frame_in.is_some()
        {
            return self.solve_take_frame(clock_ms);
        }
        let (Some(t), Some(frame_in)) = (&mut self.take, &mut self.frame_in) else {
            return Ok(());
        };
        if remote.is_none() {
            frame_in.pose.clone_from(&t.take.frames[self.frame]);
            frame_in.time_s = self.frame as f64 * t.take.frame_time_s as f64;
        }
        // Assigned WebHID trackers set their bones ([`hid`]).
        if let Some(h) = &mut self.hid {
            h.apply(t.encoder.setup(), frame_in);
        }
        let t0 = clock_ms();
        t.encoder.encode(frame_in);
        let encode_ms = clock_ms() - t0;
        let f = self.frame;
        self.solve_views(encode_ms, Some(f), clock_ms);
        self.solved_frames += 1;
        Ok(())
    }

    /// Shows take frame `self.frame` on every view: live, the frames up to it
    /// not solved yet are solved first, in order (the filters need them);
    /// offline, the whole take is solved once with look-ahead. A frame
    /// solved before is read back, not solved again.
    fn solve_take_frame(&mut self, clock_ms: &dyn Fn() -> f64) -> Result<()> {
        let f = self.frame;
        if self.avatar.is_some() && self.mode == SolveMode::Offline {
            self.solve_offline(clock_ms)?;
        }
        let live = self.mode == SolveMode::Live && self.avatar.is_some();
        let mut shown = false;
        while live && self.next_frame <= f {
            let k = self.next_frame;
            self.solve_in_order(k, clock_ms);
            self.next_frame = k + 1;
            shown = k == f;
        }
        if !shown {
            self.show_kept(f, clock_ms);
        }
        self.solved_frames += 1;
        Ok(())
    }

    /// Encodes take frame `k` and solves it on every view, keeping each
    /// view's pose (live mode, frames in order).
    fn solve_in_order(&mut self, k: usize, clock_ms: &dyn Fn() -> f64) {
        let (Some(t), Some(frame_in)) = (&mut self.take, &mut self.frame_in) else {
            return;
        };
        frame_in.pose.clone_from(&t.take.frames[k]);
        frame_in.time_s = k as f64 * t.take.frame_time_s as f64;
        let t0 = clock_ms();
        t.encoder.encode(frame_in);
        let encode_ms = clock_ms() - t0;
        self.queue_for_crowd(k);
        let keep = self.solve_views(encode_ms, Some(k), clock_ms);
        let direct_view = self.direct_view;
        for (i, v) in self.views[..keep].iter_mut().enumerate() {
            // A hidden direct view is not solved (showing it again rebuilds
            // the views, which starts the solves over).
            if i == 0 && !direct_view {
                continue;
            }
            let pose = &v.solver.output().pose;
            match &mut v.solved[k] {
                Some(p) => p.clone_from(pose),
                slot => *slot = Some(pose.clone()),
            }
        }
    }

    /// Solves the encoded performer frame on the views this thread solves
    /// (all, or the direct and first selected views while the crowd is
    /// offloaded, see [`crowd`]), writing series entries of `series_frame`.
    /// Returns how many views were solved.
    fn solve_views(
        &mut self,
        encode_ms: f64,
        series_frame: Option<usize>,
        clock_ms: &dyn Fn() -> f64,
    ) -> usize {
        let keep = if self.offloaded_views() > 0 {
            crowd::MAIN_VIEWS
        } else {
            usize::MAX
        };
        let Session {
            take,
            avatar,
            views,
            direct_view,
            performer_world,
            performer_distances,
            performer_contacts,
            ego_scratch,
            ..
        } = self;
        let Some(t) = take.as_ref() else { return 0 };
        let keep = keep.min(views.len());
        let mut out = SolveOut {
            views: &mut views[..keep],
            direct_view: *direct_view,
            performer_world,
            performer_distances,
            performer_contacts,
            ego_scratch,
        };
        solve_encoded(
            &t.encoder,
            encode_ms,
            avatar.as_ref(),
            series_frame,
            &mut out,
            clock_ms,
        );
        keep
    }

    /// Solves the whole take offline on every view that has not been yet
    /// (views of one method share one solve: same set-up, same options,
    /// same input), keeping every frame's pose; the solve time per frame is
    /// the take's total over its frames.
    fn solve_offline(&mut self, clock_ms: &dyn Fn() -> f64) -> Result<()> {
        let (Some(a), Some(t)) = (&self.avatar, &self.take) else {
            return Ok(());
        };
        let n = t.take.frames.len();
        let mut done: Vec<(Method, Vec<Pose>, f32)> = Vec::new();
        for v in &mut self.views {
            if v.solved.first().is_some_and(Option::is_some) {
                continue;
            }
            let method = v.method();
            if !done.iter().any(|(m, _, _)| *m == method) {
                let mut r = Retargeter::new(
                    t.encoder.setup().clone(),
                    a.setup.clone(),
                    *v.solver.options(),
                )?;
                let t0 = clock_ms();
                let poses = r.solve_take(&t.take)?;
                let us = ((clock_ms() - t0) * 1000.0 / n.max(1) as f64) as f32;
                done.push((method, poses, us));
            }
            let (_, poses, us) = done
                .iter()
                .find(|(m, _, _)| *m == method)
                .expect("just solved");
            for (slot, p) in v.solved.iter_mut().zip(poses) {
                *slot = Some(p.clone());
            }
            v.solve_micros.fill(*us);
        }
        Ok(())
    }

    /// Shows the kept poses of take frame `f` on every view (skinning and,
    /// views 0 and 1, metrics), with the performer's frame `f` encoded for
    /// its own contacts.
    fn show_kept(&mut self, f: usize, clock_ms: &dyn Fn() -> f64) {
        let (Some(t), Some(frame_in)) = (&mut self.take, &mut self.frame_in) else {
            return;
        };
        frame_in.pose.clone_from(&t.take.frames[f]);
        frame_in.time_s = f as f64 * t.take.frame_time_s as f64;
        let _ = clock_ms;
        t.encoder.encode(frame_in);
        self.queue_for_crowd(f);
        let Some(t) = &self.take else { return };
        let encoder = &t.encoder;
        let state = encoder.state();
        encoder
            .setup()
            .skeleton
            .world_transforms(encoder.clean_pose(), &mut self.performer_world);
        self.performer_distances = TargetDistances::from_ego(&state.ego);
        self.performer_contacts = performer_contacts(&self.performer_distances);
        let Some(a) = &self.avatar else { return };
        let keep = if self.offloaded_views() > 0 {
            crowd::MAIN_VIEWS
        } else {
            usize::MAX
        };
        for (k, v) in self.views.iter_mut().enumerate().take(keep) {
            if k == 0 && !self.direct_view {
                continue;
            }
            let Some(pose) = v.solved.get(f).and_then(Option::as_ref) else {
                continue;
            };
            a.setup.skeleton.world_transforms(pose, &mut v.world);
            fill_skin(&v.world, &a.inverse_rest_world, &mut v.skin_from_bind);
            v.last_micros = f64::from(v.solve_micros[f]);
            if k <= 1 {
                a.setup.body.pose(&v.world, &mut v.posed);
                v.distances =
                    TargetDistances::of_body(&a.setup.body, &v.posed, &mut self.ego_scratch);
                v.contact_error_m[f] =
                    contact_error_m(&v.distances, self.performer_contacts).unwrap_or(f32::NAN);
                v.penetration_m[f] = v.distances.penetration_m();
            }
        }
    }

    /// Times `passes` passes over the whole take with `method` on the loaded
    /// avatar (a fresh stateless solver; the views are untouched), and
    /// returns the mean solve time per frame (encoding + solve),
    /// microseconds. Errors without an avatar and a take, or for `passes = 0`.
    pub fn time_method(
        &self,
        method: Method,
        passes: usize,
        clock_ms: &dyn Fn() -> f64,
    ) -> Result<f64> {
        let (Some(a), Some(t)) = (&self.avatar, &self.take) else {
            return Err(Error::invalid("timing", "load an avatar and a take first"));
        };
        if passes == 0 {
            return Err(Error::invalid("timing", "give at least one pass"));
        }
        let mut encoder = t.encoder.clone();
        let mut solver = AvatarSolver::new(a.setup.clone(), SolveMode::Live.options(method))?;
        let mut frame = PerformerFrame::tracked(Pose::rest(&t.take.skeleton), 0.0);
        let t0 = clock_ms();
        for _ in 0..passes {
            for (i, p) in t.take.frames.iter().enumerate() {
                frame.pose.clone_from(p);
                frame.time_s = i as f64 * t.take.frame_time_s as f64;
                solver.solve(encoder.encode(&frame));
            }
        }
        let frames = (passes * t.take.frames.len()) as f64;
        Ok((clock_ms() - t0) * 1000.0 / frames)
    }

    /// Records an error for the status (oldest dropped past 32).
    pub fn push_error(&mut self, message: String) {
        if self.errors.len() == MAX_ERRORS {
            self.errors.remove(0);
        }
        self.errors.push(message);
    }

    /// The loaded avatar.
    pub fn avatar(&self) -> Option<&Avatar> {
        self.avatar.as_ref().map(|a| &a.avatar)
    }

    /// The loaded take.
    pub fn take(&self) -> Option<&Take> {
        self.take.as_ref().map(|t| &t.take)
    }

    /// Number of avatar views (direct + the selected method's), shown or not.
    pub fn view_count(&self) -> usize {
        self.views.len()
    }

    /// Whether view `k` is drawn (view 0, direct, can be hidden).
    pub fn view_visible(&self, k: usize) -> bool {
        k < self.views.len() && (k > 0 || self.direct_view)
    }

    /// The method of view `k` (`None` out of range).
    pub fn view_method(&self, k: usize) -> Option<Method> {
        self.views.get(k).map(View::method)
    }

    /// View `k`'s skinning matrices after the last [`Session::solve`]
    /// (`skin_from_bind_j = world_from_joint_j · rest_world_j⁻¹`, model
    /// space), one per joint; identity before the first solve; empty out of range.
    pub fn skin_matrices(&self, k: usize) -> &[Mat4] {
        self.views.get(k).map_or(&[], |v| &v.skin_from_bind)
    }

    /// View `k`'s `world_from_joint` after the last solve (metres); empty out of range.
    pub fn view_world(&self, k: usize) -> &[Affine3A] {
        self.views.get(k).map_or(&[], |v| &v.world)
    }

    /// View `k`'s posed body targets (world, metres, before the view's
    /// offset), with the signed distance of each to its nearest element.
    pub fn view_targets(&self, k: usize) -> Option<(&[Vec3], &[f32])> {
        self.views
            .get(k)
            .map(|v| (&v.posed.targets_ws[..], &v.distances.distance_m[..]))
    }

    /// View `k`'s posed coarse body (elements and targets, world, metres,
    /// before the view's offset) after the last solve. Kept up to date for
    /// the direct view (0) and the first selected view (1) only (a crowd
    /// shares them); `None` for other views or out of range.
    pub fn view_posed(&self, k: usize) -> Option<&PosedBody> {
        if k > 1 {
            return None;
        }
        self.views.get(k).map(|v| &v.posed)
    }

    /// View `k`'s per-target distances (see [`TargetDistances`]) after the
    /// last solve; views 0 and 1 only, like [`Session::view_posed`].
    pub fn view_distances(&self, k: usize) -> Option<&TargetDistances> {
        if k > 1 {
            return None;
        }
        self.views.get(k).map(|v| &v.distances)
    }

    /// View `k`'s last retro-projection (Equation 1) of the performer's
    /// targets onto the avatar, when its method is `egocentric` (the only one
    /// that retro-projects); `None` otherwise or out of range.
    pub fn view_retargeted(&self, k: usize) -> Option<&crate::egocentric::Retargeted> {
        self.views
            .get(k)
            .filter(|v| v.method() == Method::Egocentric)
            .map(|v| v.solver.retargeted())
    }

    /// The performer's contacts on the last solved frame (bit `j`: target `j`).
    pub fn performer_contact_bits(&self) -> u32 {
        self.performer_contacts
    }

    /// The performer's `world_from_joint` after the last solve (metres), one per take joint.
    pub fn performer_world(&self) -> &[Affine3A] {
        &self.performer_world
    }

    /// Bones of the performer after the last solve as segments
    /// `(parent joint, joint)` in world space, metres, into `out` (cleared first).
    pub fn performer_segments(&self, out: &mut Vec<[Vec3; 2]>) {
        out.clear();
        let skeleton = match (&self.live, &self.take) {
            (Some(l), _) => Some(&l.encoder.setup().skeleton),
            (None, Some(t)) => Some(&t.take.skeleton),
            _ => None,
        };
        if let Some(sk) = skeleton.filter(|sk| sk.len() == self.performer_world.len()) {
            for (j, p) in sk.parents.iter().enumerate() {
                if let Some(p) = *p {
                    out.push([
                        self.performer_world[p].translation.into(),
                        self.performer_world[j].translation.into(),
                    ]);
                }
            }
        }
    }

    /// Per take frame, series of the first selected view (NaN where not
    /// solved yet): `"solve"` (µs), `"contact"` (contact error, m),
    /// `"penetration"` (m); `"direct-…"` the same for the direct view.
    /// `"xr-solve"`: the live solve times (µs, the first
    /// [`live::LIVE_SERIES_LEN`] live frames, then a ring; empty when no
    /// live source is active). Empty for an unknown name or without views.
    pub fn series(&self, name: &str) -> &[f32] {
        if name == "xr-solve" {
            return self.live.as_ref().map_or(&[], |l| &l.solve_micros);
        }
        let (k, what) = match name.strip_prefix("direct-") {
            Some(w) => (0, w),
            None => (1, name),
        };
        let Some(v) = self.views.get(k) else {
            return &[];
        };
        match what {
            "solve" => &v.solve_micros,
            "contact" => &v.contact_error_m,
            "penetration" => &v.penetration_m,
            _ => &[],
        }
    }

    fn avatar_info(&self) -> Option<AvatarInfo> {
        let a = self.avatar.as_ref()?;
        let av = &a.avatar;
        Some(AvatarInfo {
            name: av.name.clone(),
            format: av.format.label().into(),
            joints: av.skeleton.len(),
            mapped_bones: mapped(&a.setup.map),
            meshes: av.meshes.len(),
            vertices: av.meshes.iter().map(|m| m.positions.len()).sum(),
            triangles: av.meshes.iter().map(|m| m.indices.len() / 3).sum(),
            height_m: crate::skeleton::rest::standing_height(&av.skeleton, &a.setup.map),
            body: a.body_source,
            sha256: a.sha256.clone(),
            warnings: warnings_text(&av.warnings, &a.setup.map.notes),
        })
    }

    fn take_info(&self) -> Option<TakeInfo> {
        let t = self.take.as_ref()?;
        let tk = &t.take;
        Some(TakeInfo {
            name: tk.name.clone(),
            format: tk.format.label().into(),
            joints: tk.skeleton.len(),
            mapped_bones: mapped(&t.encoder.setup().map),
            frames: tk.frames.len(),
            fps: tk.frame_rate(),
            duration_s: tk.duration_s(),
            warnings: warnings_text(&tk.warnings, &t.encoder.setup().map.notes),
        })
    }

    /// The status report; `backend` is what the web layer rendered with.
    pub fn status(&self, backend: &str) -> Status {
        let main = self.views.get(1);
        let direct = self.views.first().filter(|_| self.direct_view);
        let mut contacts = Vec::new();
        if let Some(v) = main {
            for j in 0..crate::egocentric::layout::TARGET_COUNT {
                if self.performer_contacts >> j & 1 == 1 {
                    contacts.push(ContactInfo {
                        target: target_name(j),
                        element: element_name(v.distances.element[j] as usize),
                        distance_m: v.distances.distance_m[j],
                        direct_distance_m: direct.map(|d| d.distances.distance_m[j]),
                    });
                }
            }
        }
        Status {
            backend: backend.into(),
            avatar: self.avatar_info(),
            take: self.take_info(),
            frame: self.frame,
            frame_count: self.frame_count(),
            time_s: self.time_s,
            solved_frames: self.solved_frames,
            method: self.method.name(),
            methods: Method::ALL
                .iter()
                .map(|m| MethodInfo {
                    name: m.name(),
                    available: true,
                })
                .collect(),
            solve_micros: main.map_or(0.0, |v| v.last_micros),
            direct_solve_micros: direct.map_or(0.0, |v| v.last_micros),
            avatars: self.crowd,
            direct_view: self.direct_view,
            contacts,
            contact_error_m: main
                .and_then(|v| contact_error_m(&v.distances, self.performer_contacts)),
            penetration_m: main.map_or(0.0, |v| v.distances.penetration_m()),
            errors: self.errors.clone(),
            xr: self.xr_status(),
        }
    }

    /// The whole take retargeted onto the avatar with the selected method
    /// and mode (a fresh retargeter with the options the views solve with:
    /// the frames the page shows, and those `selftouch retarget` and the
    /// evaluation give), as a take on the avatar's skeleton. Allocates
    /// (export only).
    pub fn retargeted_take(&self) -> Result<Take> {
        let (Some(a), Some(t)) = (&self.avatar, &self.take) else {
            return Err(Error::invalid("export", "load an avatar and a take first"));
        };
        let mut r = Retargeter::new(
            t.encoder.setup().clone(),
            a.setup.clone(),
            self.mode.options(self.method),
        )?;
        let frames = r.solve_take(&t.take)?;
        Ok(Take {
            name: format!(
                "{} on {} ({})",
                t.take.name,
                a.avatar.name,
                self.method.name()
            ),
            format: crate::SourceFormat::Generated,
            skeleton: a.avatar.skeleton.clone(),
            frame_time_s: t.take.frame_time_s,
            frames,
            humanoid_hints: a
                .setup
                .map
                .joint_of
                .iter()
                .enumerate()
                .filter_map(|(b, j)| j.map(|j| (crate::HumanBone::ALL[b], j)))
                .collect(),
            warnings: Vec::new(),
        })
    }

    /// Exports the retargeted take: `"bvh"` (text, metres), `"glb"` (the
    /// avatar with the motion as its animation), `"vrma"` (VRM Animation on
    /// the avatar's humanoid; needs a T-pose rest, see
    /// [`write_vrma`]). Errors for an unknown format or what the writers reject.
    pub fn export(&self, format: &str) -> Result<Vec<u8>> {
        let take = match format {
            "bvh" | "glb" | "vrma" => self.retargeted_take()?,
            other => {
                return Err(Error::invalid(
                    format!("export format '{other}'"),
                    "unknown format (known: bvh, glb, vrma)",
                ))
            }
        };
        let a = self.avatar.as_ref().expect("retargeted_take checked");
        match format {
            "bvh" => Ok(crate::io::bvh::write(&take).into_bytes()),
            "glb" => {
                let anim = AvatarAnimation {
                    name: take.name.clone(),
                    frame_time_s: take.frame_time_s,
                    frames: take.frames,
                };
                write_glb(&a.avatar, Some(&anim), &GlbOptions::default())
            }
            _ => write_vrma(&take, &a.setup.map),
        }
    }
}

/// The page's label of a built avatar's body.
fn source_of(c: &build::Character) -> BodySource {
    match c.source {
        build::BodySource::Document => BodySource::Cached,
        _ if c.calibration.source == FitSource::Anthropometric => BodySource::Anthropometric,
        _ => BodySource::Calibrated,
    }
}

/// Prefixes an error's context with the file name when it does not name it yet.
fn prefix(name: &str, e: Error) -> Error {
    let text = e.to_string();
    if text.starts_with(name) {
        e
    } else {
        Error::invalid(name, text)
    }
}

/// The parts of a [`Session`] a solve writes.
struct SolveOut<'a> {
    views: &'a mut [View],
    direct_view: bool,
    performer_world: &'a mut Vec<Affine3A>,
    performer_distances: &'a mut TargetDistances,
    performer_contacts: &'a mut u32,
    ego_scratch: &'a mut EgoFrame,
}

/// The one solve path after encoding (takes and live frames alike): the
/// performer's world transforms and contacts from `encoder`'s last state,
/// then every shown view's solve, skinning and (views 0, 1) metrics.
/// `series_frame` is the take frame whose series entries are written
/// (`None` for live frames). Returns the first selected view's time
/// (encoding + its solve), microseconds (0 without an avatar).
fn solve_encoded(
    encoder: &PerformerEncoder,
    encode_ms: f64,
    avatar: Option<&AvatarSlot>,
    series_frame: Option<usize>,
    out: &mut SolveOut<'_>,
    clock_ms: &dyn Fn() -> f64,
) -> f64 {
    let state = encoder.state();
    // The performer's own contacts, from its egocentric encoding.
    encoder
        .setup()
        .skeleton
        .world_transforms(encoder.clean_pose(), out.performer_world);
    *out.performer_distances = TargetDistances::from_ego(&state.ego);
    *out.performer_contacts = performer_contacts(out.performer_distances);
    let Some(a) = avatar else {
        return 0.0;
    };
    let mut main_micros = 0.0;
    for (k, v) in out.views.iter_mut().enumerate() {
        if k == 0 && !out.direct_view {
            continue;
        }
        let t1 = clock_ms();
        let solved = v.solver.solve(state);
        let micros = (encode_ms + clock_ms() - t1) * 1000.0;
        a.setup
            .skeleton
            .world_transforms(&solved.pose, &mut v.world);
        fill_skin(&v.world, &a.inverse_rest_world, &mut v.skin_from_bind);
        v.last_micros = micros;
        if k == 1 {
            main_micros = micros;
        }
        if let Some(f) = series_frame {
            v.solve_micros[f] = micros as f32;
        }
        // Metrics for the direct view and the first selected one only (a
        // crowd shares them: every member solves the same frame alike).
        if k <= 1 {
            a.setup.body.pose(&v.world, &mut v.posed);
            v.distances = TargetDistances::of_body(&a.setup.body, &v.posed, out.ego_scratch);
            if let Some(f) = series_frame {
                v.contact_error_m[f] =
                    contact_error_m(&v.distances, *out.performer_contacts).unwrap_or(f32::NAN);
                v.penetration_m[f] = v.distances.penetration_m();
            }
        }
    }
    main_micros
}

fn build_views(
    setup: &AvatarSetup,
    mode: SolveMode,
    method: Method,
    crowd: usize,
    frames: usize,
) -> Result<Vec<View>> {
    let mut views = Vec::with_capacity(crowd + 1);
    views.push(View::new(setup, mode.options(Method::Direct), frames)?);
    for _ in 0..crowd {
        views.push(View::new(setup, mode.options(method), frames)?);
    }
    Ok(views)
}

fn fill_skin(world: &[Affine3A], inverse_rest: &[Affine3A], out: &mut [Mat4]) {
    for ((o, w), inv) in out.iter_mut().zip(world).zip(inverse_rest) {
        *o = Mat4::from(*w * *inv);
    }
}

#[cfg(test)]
mod tests;

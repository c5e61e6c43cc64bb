//! A solver-only embedding of selftouch for JavaScript (feature `embed`):
//! what a web social-VR client or a Web Worker needs to retarget a performer
//! onto an avatar, and nothing of the renderer or the page.
//!
//! - [`SolverCore`]: the whole API in pure Rust (tested natively): load a
//!   performer, an avatar and a take from file bytes, feed frames, solve,
//!   read the avatar's bone rotations and a status.
//! - `js` (only with feature `embed` on `wasm32`): the `#[wasm_bindgen]`
//!   class `Solver` over it, with typed arrays in and out and a JS `Error`
//!   for every bad input. Every `cfg(target_arch = "wasm32")` of this module
//!   lives there.
//!
//! # Data in and out
//! - **Performer**: a skeleton with a body model. From a take (BVH, VRMA,
//!   or a GLB/VRM with an animation: its skeleton), or from a rigged model
//!   (GLB/VRM: its skeleton, for live input). Its body is built as every
//!   driver builds it ([`crate::build::performer`]: its own mesh when it
//!   has one, else a body for the bare skeleton) unless a calibration JSON
//!   ([`crate::calibrate::doc`]) for that skeleton is given.
//! - **Avatar**: a GLB/VRM, built by [`crate::build::avatar`]: calibrated
//!   from its mesh unless a calibration JSON for its skeleton is given
//!   (faster to load: calibrate once with `selftouch calibrate`, ship the
//!   JSON).
//! - **Frames**: local rotations of every performer joint as quaternions
//!   `x, y, z, w` (4 floats per joint, the performer skeleton's joint order,
//!   see [`SolverCore::performer_joint_names`]), the root joint's translation
//!   (metres, in its parent's space) and a time in seconds.
//! - **Output**: the avatar's local rotations, 4 floats per joint in the
//!   avatar's own joint order and names ([`SolverCore::avatar_joint_names`]:
//!   the file's node names), in raw node space (what the file's nodes'
//!   `rotation` would be), and the root joint's translation.
//!
//! Methods: `egocentric` (the paper's), `direct`, `scaled-ik` (see
//! [`crate::solve`]). Live mode (default) filters and warm-starts across
//! frames; [`SolverCore::solve_take_offline`] looks ahead over a whole take.

#[cfg(all(feature = "embed", target_arch = "wasm32"))]
mod js;

use glam::{Quat, Vec3};
use serde::Serialize;

use crate::avatar::Avatar;
use crate::build::{self, BodySource, BuildOptions};
use crate::calibrate::Calibration;
use crate::egocentric::layout::{ELEMENTS, TARGETS};
use crate::error::{Error, Result};
use crate::skeleton::{HumanBone, Pose, Skeleton};
use crate::solve::rig::CharacterSetup;
use crate::solve::{Method, PerformerFrame, Retargeter, SolveOptions, Tracking};
use crate::take::Take;

/// What was loaded, for the caller (serialised to JS as a plain object with
/// camelCase fields).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct CharacterInfo {
    /// Display name.
    pub name: String,
    /// Joint count (the length of a rotation array is 4 × this).
    pub joints: usize,
    /// `"mesh"` when the body model was fitted to a mesh, `"anthropometric"`
    /// when estimated from the skeleton, `"calibration"` when read from a
    /// calibration document.
    pub body_source: String,
    /// Standing height, metres.
    pub standing_height_m: f32,
}

/// A loaded take.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct TakeInfo {
    /// Take name.
    pub name: String,
    /// Frame count (≥ 1).
    pub frames: usize,
    /// Seconds per frame (> 0).
    pub frame_time_s: f32,
}

/// One contact of a solved frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ContactInfo {
    /// Target name (layout, e.g. `"right_index_tip"`).
    pub target: String,
    /// Element name (layout, e.g. `"face_bottom"`).
    pub element: String,
    /// Distance to the avatar's nearest element, metres.
    pub distance_m: f32,
}

/// The status of the last solve.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct StatusInfo {
    /// Method used.
    pub method: String,
    /// Wall time of the avatar's solve, microseconds (the clock the caller
    /// passed; 0 when none) — what `selftouch bench` reports natively.
    pub solve_micros: f64,
    /// Wall time of the performer's encoding (input repair, egocentric
    /// coordinates), microseconds: shared by all avatars of one performer,
    /// paid once per frame on top of `solve_micros`.
    pub encode_micros: f64,
    /// Limb-loop iterations (0 for the baselines).
    pub iterations: u8,
    /// Finger-loop iterations.
    pub finger_iterations: u8,
    /// Targets within 1 cm of the avatar's surface.
    pub contacts: Vec<ContactInfo>,
    /// Degraded parts (`"left_hand"`, `"repaired_input"`, `"solver_fallback"`, …).
    pub degraded: Vec<String>,
}

/// Live/offline switches (JS: a plain object; missing fields keep their
/// defaults: everything on, live).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
#[serde(rename_all = "camelCase", default, deny_unknown_fields)]
pub struct Options {
    /// Run the finger loop (egocentric).
    pub fingers: bool,
    /// Live: One Euro filtering of the targets.
    pub filter: bool,
    /// Live and offline: foot locking.
    pub foot_lock: bool,
    /// Live: warm start from the previous frame.
    pub warm_start: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            fingers: true,
            filter: true,
            foot_lock: true,
            warm_start: false,
        }
    }
}

#[derive(Clone, Debug)]
struct Character {
    name: String,
    setup: CharacterSetup,
    body_source: &'static str,
    /// glTF node index of each joint (empty when not read from a glTF).
    nodes: Vec<usize>,
}

impl Character {
    fn info(&self) -> CharacterInfo {
        CharacterInfo {
            name: self.name.clone(),
            joints: self.setup.skeleton.len(),
            body_source: self.body_source.into(),
            standing_height_m: crate::skeleton::rest::standing_height(
                &self.setup.skeleton,
                &self.setup.map,
            ),
        }
    }
}

/// The embeddable solver (see the module docs). Loading rebuilds the
/// solver; solving allocates nothing after the first frame.
#[derive(Clone, Debug)]
pub struct SolverCore {
    performer: Option<Character>,
    avatar: Option<Character>,
    take: Option<Take>,
    method: Method,
    options: Options,
    retargeter: Option<Retargeter>,
    frame: PerformerFrame,
    rotations: Vec<f32>,
    root: [f32; 3],
    offline: Vec<Pose>,
    status: StatusInfo,
    /// Scratch of [`SolverCore::solve_wire_frame`].
    wire_pose: Pose,
}

impl Default for SolverCore {
    fn default() -> Self {
        Self::new()
    }
}

fn read_calibration(json: &str, skeleton: &Skeleton, what: &str) -> Result<Calibration> {
    let cal = Calibration::from_json(json)
        .map_err(|e| Error::invalid(format!("{what} calibration"), e.to_string()))?;
    cal.check_skeleton(skeleton)
        .map_err(|e| Error::invalid(format!("{what} calibration"), e.to_string()))?;
    Ok(cal)
}

impl SolverCore {
    /// Nothing loaded; method egocentric, live, every switch on.
    pub fn new() -> Self {
        Self {
            performer: None,
            avatar: None,
            take: None,
            method: Method::Egocentric,
            options: Options::default(),
            retargeter: None,
            frame: PerformerFrame::tracked(
                Pose {
                    local_rotations: Vec::new(),
                    root_translation: Vec3::ZERO,
                },
                0.0,
            ),
            rotations: Vec::new(),
            root: [0.0; 3],
            offline: Vec::new(),
            status: StatusInfo::default(),
            wire_pose: Pose {
                local_rotations: Vec::new(),
                root_translation: Vec3::ZERO,
            },
        }
    }

    /// Builds a character through the library's one builder
    /// ([`crate::build`]): `mesh` is the avatar (role `"avatar"`) or the
    /// performer's own rigged model when it has one.
    fn character(
        skeleton: Skeleton,
        hints: &[(HumanBone, usize)],
        name: &str,
        calibration: Option<&str>,
        what: &str,
        mesh: Option<&Avatar>,
    ) -> Result<Character> {
        if skeleton.is_empty() {
            return Err(Error::invalid(name, format!("the {what} has no skeleton")));
        }
        let doc = calibration
            .map(|json| read_calibration(json, &skeleton, what))
            .transpose()?;
        let opts = BuildOptions {
            calibration: doc.as_ref(),
            ..BuildOptions::default()
        };
        let built = match (what, mesh) {
            ("avatar", Some(a)) => build::avatar(a, &opts)?,
            _ => build::performer(&skeleton, hints, mesh, &opts)?,
        };
        let source = match built.source {
            BodySource::Document => "calibration",
            BodySource::Mesh | BodySource::GeneratedPerformer => "mesh",
            BodySource::Skeleton => "anthropometric",
        };
        Ok(Character {
            name: name.to_string(),
            nodes: mesh.map_or_else(Vec::new, |a| a.node_of_joint.clone()),
            setup: built.setup,
            body_source: source,
        })
    }

    /// Loads the performer from file bytes: a take (BVH, VRMA, glTF/GLB/VRM
    /// with an animation; its first take also becomes the current take) or
    /// a rigged model without animation (GLB/VRM, for live frames).
    /// `calibration` is an optional calibration JSON for its skeleton.
    /// `name` names the file in errors. On error nothing changes.
    pub fn load_performer(
        &mut self,
        bytes: &[u8],
        name: &str,
        calibration: Option<&str>,
    ) -> Result<CharacterInfo> {
        let kind = crate::io::detect(bytes, name)?;
        let (character, take) = if matches!(kind, crate::io::FileKind::Bvh)
            || matches!(
                kind,
                crate::io::FileKind::Gltf(crate::take::SourceFormat::Vrma)
            ) {
            let take = first_take(bytes, name)?;
            let c = Self::character(
                take.skeleton.clone(),
                &take.humanoid_hints,
                name,
                calibration,
                "performer",
                None,
            )?;
            (c, Some(take))
        } else {
            let avatar = crate::io::read_avatar_bytes(bytes, None, name)?;
            let take = avatar.animations.first().cloned();
            let c = Self::character(
                avatar.skeleton.clone(),
                &avatar.humanoid_hints,
                name,
                calibration,
                "performer",
                Some(&avatar),
            )?;
            (c, take)
        };
        let mut character = character;
        if let Some(t) = &take {
            check_take(t)?;
            build::stand_on_take_floor(&mut character.setup, t);
        }
        let info = character.info();
        self.performer = Some(character);
        if take.is_some() {
            self.take = take;
        } else if let Some(t) = &self.take {
            if t.skeleton.len() != info.joints {
                self.take = None;
            }
        }
        self.rebuild()?;
        Ok(info)
    }

    /// Loads the avatar from GLB/VRM/glTF bytes; `calibration` is an
    /// optional calibration JSON for its skeleton (else it is calibrated
    /// from its mesh here, which takes a while on big meshes). On error
    /// nothing changes.
    pub fn load_avatar(
        &mut self,
        bytes: &[u8],
        name: &str,
        calibration: Option<&str>,
    ) -> Result<CharacterInfo> {
        let avatar = crate::io::read_avatar_bytes(bytes, None, name)?;
        let c = Self::character(
            avatar.skeleton.clone(),
            &avatar.humanoid_hints,
            &avatar.name,
            calibration,
            "avatar",
            Some(&avatar),
        )?;
        let info = c.info();
        let old = self.avatar.replace(c);
        if let Err(e) = self.rebuild() {
            self.avatar = old;
            let _ = self.rebuild();
            return Err(e);
        }
        Ok(info)
    }

    /// Loads a take (its first animation) for the current performer (whose
    /// skeleton it must have: same joint names in the same order); without
    /// a performer, the take's skeleton becomes the performer (anthropometric
    /// body).
    pub fn load_take(&mut self, bytes: &[u8], name: &str) -> Result<TakeInfo> {
        let take = first_take(bytes, name)?;
        check_take(&take)?;
        match &self.performer {
            Some(p) => {
                if p.setup.skeleton.names != take.skeleton.names {
                    return Err(Error::invalid(
                        format!("take '{name}'"),
                        format!(
                            "its skeleton ({} joints) is not the performer's ({} joints, '{}')",
                            take.skeleton.len(),
                            p.setup.skeleton.len(),
                            p.name
                        ),
                    ));
                }
            }
            None => {
                self.performer = Some(Self::character(
                    take.skeleton.clone(),
                    &take.humanoid_hints,
                    name,
                    None,
                    "performer",
                    None,
                )?);
            }
        }
        if let Some(p) = &mut self.performer {
            build::stand_on_take_floor(&mut p.setup, &take);
        }
        let info = take_info(&take);
        self.take = Some(take);
        self.rebuild()?;
        Ok(info)
    }

    /// Selects the method: `egocentric`, `direct` or `scaled-ik`.
    pub fn set_method(&mut self, name: &str) -> Result<()> {
        self.method = name.parse()?;
        self.apply_options();
        Ok(())
    }

    /// Sets the live/offline switches (takes effect on the next frame).
    pub fn set_options(&mut self, options: Options) {
        self.options = options;
        self.apply_options();
    }

    fn solve_options(&self) -> SolveOptions {
        SolveOptions {
            method: self.method,
            fingers: self.options.fingers,
            filter_targets: self.options.filter,
            foot_lock: self.options.foot_lock,
            warm_start: self.options.warm_start,
            ..SolveOptions::default()
        }
    }

    fn apply_options(&mut self) {
        let o = self.solve_options();
        if let Some(r) = &mut self.retargeter {
            r.solver_mut().set_options(o);
        }
    }

    fn rebuild(&mut self) -> Result<()> {
        self.offline.clear();
        self.retargeter = None;
        let (Some(p), Some(a)) = (&self.performer, &self.avatar) else {
            return Ok(());
        };
        let r = Retargeter::new(p.setup.clone(), a.setup.clone(), self.solve_options())?;
        self.frame = PerformerFrame::tracked(Pose::rest(&p.setup.skeleton), 0.0);
        self.rotations = vec![0.0; 4 * a.setup.skeleton.len()];
        self.retargeter = Some(r);
        write_pose(
            &Pose::rest(&a.setup.skeleton),
            &mut self.rotations,
            &mut self.root,
        );
        Ok(())
    }

    fn ready(&mut self) -> Result<&mut Retargeter> {
        match (&self.performer, &self.avatar) {
            (None, _) => Err(Error::invalid("solve", "no performer loaded")),
            (_, None) => Err(Error::invalid("solve", "no avatar loaded")),
            _ => self
                .retargeter
                .as_mut()
                .ok_or_else(|| Error::invalid("solve", "the solver could not be built")),
        }
    }

    /// The performer skeleton's joint names (the order of input rotations).
    pub fn performer_joint_names(&self) -> &[String] {
        self.performer
            .as_ref()
            .map_or(&[], |p| &p.setup.skeleton.names)
    }

    /// The avatar skeleton's joint names (the file's node names; the order
    /// of output rotations).
    pub fn avatar_joint_names(&self) -> &[String] {
        self.avatar
            .as_ref()
            .map_or(&[], |a| &a.setup.skeleton.names)
    }

    /// The glTF node index of each avatar joint, in output order (what a
    /// host's glTF loader keys its objects by: three.js
    /// `gltf.parser.associations`, Babylon `gltf.nodes[i]`), for files whose
    /// node names are missing or not unique. Empty before an avatar is loaded.
    pub fn avatar_joint_nodes(&self) -> &[usize] {
        self.avatar.as_ref().map_or(&[], |a| &a.nodes)
    }

    /// The current take, if any.
    pub fn take_info(&self) -> Option<TakeInfo> {
        self.take.as_ref().map(take_info)
    }

    /// Solves one live frame: `rotations` 4 floats (x, y, z, w) per performer
    /// joint, `root` the root joint's translation (3 floats, metres),
    /// `time_s` seconds (increasing). `clock_ms` is a millisecond clock for
    /// the status' solve time. Non-finite or zero quaternions are repaired
    /// (held) by the solver and reported in the status, not errors.
    pub fn solve_frame(
        &mut self,
        rotations: &[f32],
        root: &[f32],
        time_s: f64,
        clock_ms: &dyn Fn() -> f64,
    ) -> Result<()> {
        let n = self
            .performer
            .as_ref()
            .map_or(0, |p| p.setup.skeleton.len());
        self.ready()?;
        if rotations.len() != 4 * n {
            return Err(Error::invalid(
                "solve frame rotations",
                format!(
                    "{} floats, expected 4 per performer joint = {}",
                    rotations.len(),
                    4 * n
                ),
            ));
        }
        if root.len() != 3 {
            return Err(Error::invalid(
                "solve frame root",
                format!("{} floats, expected 3 (x, y, z)", root.len()),
            ));
        }
        if !time_s.is_finite() {
            return Err(Error::invalid("solve frame time", "not a finite number"));
        }
        for (q, c) in self
            .frame
            .pose
            .local_rotations
            .iter_mut()
            .zip(rotations.chunks_exact(4))
        {
            *q = Quat::from_xyzw(c[0], c[1], c[2], c[3]);
        }
        self.frame.pose.root_translation = Vec3::new(root[0], root[1], root[2]);
        self.frame.time_s = time_s;
        self.solve_current(clock_ms)
    }

    /// Solves one live frame received as a remote-view wire frame
    /// ([`crate::remote`], kind 2 "performer frame": quantised rotations in
    /// the performer skeleton's joint order, root translation, time). A
    /// frame with fewer joints than the performer has its trailing joints
    /// missing (the solver's rule for short poses). Malformed
    /// frames, hello frames, avatar poses and frames with more joints than
    /// the performer are errors (context `remote frame byte N`); the solver
    /// state is then unchanged. The frame's tracking bits are honoured
    /// (untracked parts are held by the solver).
    pub fn solve_wire_frame(&mut self, bytes: &[u8], clock_ms: &dyn Fn() -> f64) -> Result<()> {
        self.ready()?;
        let (header, time_s) = crate::remote::read_pose(bytes, &mut self.wire_pose)?;
        if header.kind != crate::remote::Kind::Performer {
            return Err(Error::invalid(
                "remote frame byte 3",
                "an avatar pose, not a performer frame (the embedding retargets performer frames)",
            ));
        }
        let n = self.frame.pose.local_rotations.len();
        let got = self.wire_pose.local_rotations.len();
        if got > n {
            return Err(Error::invalid(
                "remote frame byte 16",
                format!("{got} joints, the performer has {n}"),
            ));
        }
        // The solver reads a shorter pose as "trailing joints missing"; the
        // frame's own pose buffer keeps its full length for the other entry
        // points, so the decoded pose is swapped in for this solve only.
        std::mem::swap(&mut self.frame.pose, &mut self.wire_pose);
        self.frame.tracking = crate::remote::tracking_of_frame(bytes);
        self.frame.time_s = time_s;
        let r = self.solve_current(clock_ms);
        std::mem::swap(&mut self.frame.pose, &mut self.wire_pose);
        self.frame.tracking = Tracking::ALL;
        r
    }

    /// Solves frame `index` of the current take live (time `index ×
    /// frame time`; play frames in order for the temporal filters).
    pub fn solve_take_frame(&mut self, index: usize, clock_ms: &dyn Fn() -> f64) -> Result<()> {
        self.ready()?;
        let Some(take) = &self.take else {
            return Err(Error::invalid("solve take frame", "no take loaded"));
        };
        let Some(p) = take.frames.get(index) else {
            return Err(Error::invalid(
                "solve take frame",
                format!(
                    "frame {index} out of range (take has {})",
                    take.frames.len()
                ),
            ));
        };
        self.frame.pose.clone_from(p);
        self.frame.time_s = index as f64 * take.frame_time_s as f64;
        self.solve_current(clock_ms)
    }

    fn solve_current(&mut self, clock_ms: &dyn Fn() -> f64) -> Result<()> {
        let method = self.method.name();
        let r = self.retargeter.as_mut().expect("checked by ready()");
        let (encoder, solver) = r.parts_mut();
        let t0 = clock_ms();
        let state = encoder.encode(&self.frame);
        let t1 = clock_ms();
        let out = solver.solve(state);
        let t2 = clock_ms();
        let s = &out.status;
        let st = &mut self.status;
        st.method.clear();
        st.method.push_str(method);
        st.encode_micros = (t1 - t0) * 1000.0;
        st.solve_micros = (t2 - t1) * 1000.0;
        st.iterations = s.iterations;
        st.finger_iterations = s.finger_iterations;
        st.contacts.clear();
        st.degraded.clear();
        for c in s.contacts() {
            st.contacts.push(ContactInfo {
                target: TARGETS[c.target as usize].name.into(),
                element: ELEMENTS
                    .get(c.element as usize)
                    .map_or("", |e| e.name)
                    .into(),
                distance_m: c.distance_m,
            });
        }
        st.degraded.extend(s.degraded.names().map(String::from));
        write_pose(
            &r.solver().output().pose,
            &mut self.rotations,
            &mut self.root,
        );
        Ok(())
    }

    /// Retargets the whole current take with look-ahead (offline smoothing
    /// and foot locking as switched on); the frames are then read with
    /// [`SolverCore::offline_frame`]. Returns the frame count.
    pub fn solve_take_offline(&mut self) -> Result<usize> {
        let opts = SolveOptions {
            offline: true,
            ..self.solve_options()
        };
        self.ready()?;
        let take = self
            .take
            .as_ref()
            .ok_or_else(|| Error::invalid("solve take offline", "no take loaded"))?;
        let r = self.retargeter.as_mut().expect("checked by ready()");
        r.solver_mut().set_options(opts);
        let res = r.solve_take(take);
        let live = self.solve_options();
        let r = self.retargeter.as_mut().expect("checked");
        r.solver_mut().set_options(live);
        r.reset();
        self.offline = res?;
        Ok(self.offline.len())
    }

    /// Makes frame `index` of the last offline solve the output.
    pub fn offline_frame(&mut self, index: usize) -> Result<()> {
        let Some(p) = self.offline.get(index) else {
            return Err(Error::invalid(
                "offline frame",
                format!(
                    "frame {index} out of range ({} offline frames; call solveTakeOffline first)",
                    self.offline.len()
                ),
            ));
        };
        write_pose(p, &mut self.rotations, &mut self.root);
        Ok(())
    }

    /// Forgets the temporal history (filters, foot locks, warm start).
    pub fn reset(&mut self) {
        if let Some(r) = &mut self.retargeter {
            r.reset();
        }
    }

    /// The avatar's local rotations of the last output, 4 floats per joint.
    pub fn avatar_rotations(&self) -> &[f32] {
        &self.rotations
    }

    /// The avatar root joint's translation of the last output, metres.
    pub fn avatar_root(&self) -> [f32; 3] {
        self.root
    }

    /// The status of the last solve.
    pub fn status(&self) -> &StatusInfo {
        &self.status
    }
}

fn first_take(bytes: &[u8], name: &str) -> Result<Take> {
    crate::io::first_take_of_bytes(bytes, name)
}

fn check_take(take: &Take) -> Result<()> {
    take.validate(false)
}

fn take_info(t: &Take) -> TakeInfo {
    TakeInfo {
        name: t.name.clone(),
        frames: t.frames.len(),
        frame_time_s: t.frame_time_s,
    }
}

/// Writes `pose` as the output arrays: 4 floats (x, y, z, w) per joint into
/// `rotations` (resized to the pose; no allocation once it has that size)
/// and the root translation into `root`.
fn write_pose(pose: &Pose, rotations: &mut Vec<f32>, root: &mut [f32; 3]) {
    rotations.resize(4 * pose.local_rotations.len(), 0.0);
    for (o, q) in rotations.chunks_exact_mut(4).zip(&pose.local_rotations) {
        o.copy_from_slice(&q.to_array());
    }
    *root = pose.root_translation.to_array();
}

#[cfg(test)]
mod tests;

//! [`Session`]: everything the browser page does, in pure Rust (no
//! wasm-bindgen, web-sys or wgpu types), so it is tested natively: the loaded
//! avatar and take, the retargeting method, the playhead, per-frame solve
//! times, the status report and the exports.
//!
//! Retargeting methods ([`Method`]): only [`Method::Direct`] exists today —
//! the take's pose is expressed on the canonical humanoid
//! ([`RestFrames::to_canonical`]) and applied onto the avatar
//! ([`RestFrames::apply_canonical`], hips scaled by the ratio of rest hips
//! heights). `scaled-ik` and `egocentric` are listed so the page has its
//! switch, but selecting them is an error until the solver lands: the page
//! never shows a result a method did not compute.

use glam::{Affine3A, Mat4, Vec3};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::geometry::skinning::inverse_rest_world;
use crate::io::bvh::BvhOptions;
use crate::io::gltf_write::{write_glb, write_vrma, AvatarAnimation, GlbOptions};
use crate::skeleton::rest::{CanonicalPose, RestFrames, RestScratch};
use crate::skeleton::{map_humanoid, HumanoidMap, Pose, HUMAN_BONE_COUNT};
use crate::{Avatar, Take};

/// A retargeting method the page can select.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Direct kinematics: canonical local rotations copied, hips scaled.
    Direct,
    /// Direct plus IK on the end effectors scaled by limb lengths (not yet available).
    ScaledIk,
    /// The egocentric self-contact solver of the paper (not yet available).
    Egocentric,
}

impl Method {
    /// Every method, in the order the page lists them.
    pub const ALL: [Method; 3] = [Method::Direct, Method::ScaledIk, Method::Egocentric];

    /// The name used by the page and the API (`"direct"`, `"scaled-ik"`, `"egocentric"`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Direct => "direct",
            Method::ScaledIk => "scaled-ik",
            Method::Egocentric => "egocentric",
        }
    }

    /// Whether this build can run the method.
    pub fn available(self) -> bool {
        matches!(self, Method::Direct)
    }

    /// Parses a method name. Errors name the known methods; a known method
    /// that is not available yet is an error saying so.
    pub fn parse(name: &str) -> Result<Method> {
        let m = Method::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                Error::invalid(
                    format!("method '{name}'"),
                    "unknown method (known: direct, scaled-ik, egocentric)",
                )
            })?;
        if !m.available() {
            return Err(Error::unsupported(
                format!("method '{name}'"),
                "not available yet: the self-contact solver has not landed in this build; only 'direct' works",
            ));
        }
        Ok(m)
    }
}

/// The loaded avatar with its mapping and per-skeleton tables.
struct AvatarSlot {
    avatar: Avatar,
    map: HumanoidMap,
    rest: RestFrames,
    inverse_rest_world: Vec<Affine3A>,
}

/// The loaded take with its mapping.
struct TakeSlot {
    take: Take,
    map: HumanoidMap,
    rest: RestFrames,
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

/// A contact the solver reports (empty until the solver lands).
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct ContactInfo {
    /// The two body parts, e.g. `"leftIndexDistal–head"`.
    pub pair: String,
    /// Signed distance on the avatar, metres.
    pub distance_m: f32,
}

/// A retargeting method as the status lists it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MethodInfo {
    /// API name.
    pub name: &'static str,
    /// Whether it can be selected.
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
    /// Time of the last solve, microseconds (0 before the first).
    pub solve_micros: f64,
    /// Contacts on the current frame (empty until the solver lands).
    pub contacts: Vec<ContactInfo>,
    /// Errors since start (failed solves, panics reported by the web layer), newest last.
    pub errors: Vec<String>,
}

/// Keeps at most this many error messages.
const MAX_ERRORS: usize = 32;

/// The page's state. See the [module docs](self).
pub struct Session {
    avatar: Option<AvatarSlot>,
    take: Option<TakeSlot>,
    method: Method,
    time_s: f32,
    frame: usize,
    solved_frames: u64,
    last_solve_micros: f64,
    /// Per take frame: the last solve time, microseconds (NaN: not solved yet).
    solve_micros: Vec<f32>,
    errors: Vec<String>,
    // Per-frame buffers, sized on load, reused.
    canonical: CanonicalPose,
    take_scratch: RestScratch,
    avatar_scratch: RestScratch,
    avatar_pose: Option<Pose>,
    avatar_world: Vec<Affine3A>,
    skin_from_bind: Vec<Mat4>,
    performer_world: Vec<Affine3A>,
}

impl Default for Session {
    fn default() -> Self {
        Self::new()
    }
}

fn warnings_text(w: &[crate::Warning], map: &HumanoidMap) -> Vec<String> {
    w.iter()
        .map(|w| w.to_string())
        .chain(map.notes.iter().cloned())
        .collect()
}

fn mapped(map: &HumanoidMap) -> usize {
    map.joint_of.iter().filter(|j| j.is_some()).count()
}

impl Session {
    /// An empty session: no avatar, no take, method `direct`.
    pub fn new() -> Self {
        Self {
            avatar: None,
            take: None,
            method: Method::Direct,
            time_s: 0.0,
            frame: 0,
            solved_frames: 0,
            last_solve_micros: 0.0,
            solve_micros: Vec::new(),
            errors: Vec::new(),
            canonical: CanonicalPose::t_pose(1.0),
            take_scratch: RestScratch::new(0),
            avatar_scratch: RestScratch::new(0),
            avatar_pose: None,
            avatar_world: Vec::new(),
            skin_from_bind: Vec::new(),
            performer_world: Vec::new(),
        }
    }

    /// Loads an avatar from file bytes (glTF, GLB, VRM; the kind is read from
    /// the bytes). `name` names the file in errors. On error the previous
    /// avatar stays.
    pub fn load_avatar_bytes(&mut self, bytes: &[u8], name: &str) -> Result<AvatarInfo> {
        let avatar = crate::io::read_avatar_bytes(bytes, None, name)?;
        self.set_avatar(avatar)
    }

    /// Uses `avatar` (already read or generated). Errors when it has no
    /// skeleton or cannot be mapped onto the humanoid (no hips…).
    pub fn set_avatar(&mut self, avatar: Avatar) -> Result<AvatarInfo> {
        if avatar.skeleton.is_empty() {
            return Err(Error::invalid(
                format!("avatar '{}'", avatar.name),
                "has no skeleton to retarget onto",
            ));
        }
        let map = map_humanoid(&avatar.skeleton, &avatar.humanoid_hints, None)?;
        let rest = RestFrames::new(&avatar.skeleton, &map)?;
        let n = avatar.skeleton.len();
        let slot = AvatarSlot {
            inverse_rest_world: inverse_rest_world(&avatar.skeleton),
            map,
            rest,
            avatar,
        };
        self.avatar_scratch = RestScratch::new(n);
        self.avatar_pose = Some(Pose::rest(&slot.avatar.skeleton));
        self.avatar_world = vec![Affine3A::IDENTITY; n];
        self.skin_from_bind = vec![Mat4::IDENTITY; n];
        self.avatar = Some(slot);
        self.reset_timings();
        Ok(self.avatar_info().expect("just set"))
    }

    /// Loads the first take of a file (BVH, VRMA, or a glTF / GLB / VRM with
    /// an animation). On error the previous take stays.
    pub fn load_take_bytes(&mut self, bytes: &[u8], name: &str) -> Result<TakeInfo> {
        let mut takes = crate::io::read_takes_bytes(bytes, None, name, &BvhOptions::default())?;
        let take = takes.swap_remove(0);
        self.set_take(take)
    }

    /// Uses `take`. Errors when it has no frames or cannot be mapped.
    pub fn set_take(&mut self, take: Take) -> Result<TakeInfo> {
        let ctx = || format!("take '{}'", take.name);
        if take.frames.is_empty() {
            return Err(Error::invalid(ctx(), "has no frames"));
        }
        if !(take.frame_time_s > 0.0 && take.frame_time_s.is_finite()) {
            return Err(Error::invalid(
                ctx(),
                format!("frame time {} s is not positive", take.frame_time_s),
            ));
        }
        let n = take.skeleton.len();
        if let Some(f) = take
            .frames
            .iter()
            .position(|p| p.local_rotations.len() != n || !p.is_finite())
        {
            return Err(Error::invalid(
                format!("take '{}' frame {f}", take.name),
                "pose does not fit the skeleton or is not finite",
            ));
        }
        let map = map_humanoid(&take.skeleton, &take.humanoid_hints, None)?;
        let rest = RestFrames::new(&take.skeleton, &map)?;
        self.take_scratch = RestScratch::new(n);
        self.performer_world = vec![Affine3A::IDENTITY; n];
        self.canonical = CanonicalPose::t_pose(rest.rest_hips_height());
        self.take = Some(TakeSlot { take, map, rest });
        self.time_s = 0.0;
        self.frame = 0;
        self.reset_timings();
        Ok(self.take_info().expect("just set"))
    }

    fn reset_timings(&mut self) {
        let n = self.take.as_ref().map_or(0, |t| t.take.frames.len());
        self.solve_micros = vec![f32::NAN; n];
    }

    /// Selects a method by name (see [`Method::parse`]).
    pub fn set_method(&mut self, name: &str) -> Result<()> {
        self.method = Method::parse(name)?;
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

    /// Solves the current frame with the selected method: fills the avatar
    /// pose, its skinning matrices ([`Session::skin_matrices`]) and the
    /// performer's joint transforms. `clock_ms` reads a monotonic clock in
    /// milliseconds (the page passes `performance.now`); the time between
    /// the two reads around the solve is recorded. Without a take the avatar
    /// stays in its rest pose; without an avatar only the performer is posed.
    /// Allocation-free.
    pub fn solve(&mut self, clock_ms: &dyn Fn() -> f64) -> Result<()> {
        let Some(t) = &self.take else {
            if let (Some(a), Some(pose)) = (&self.avatar, &mut self.avatar_pose) {
                *pose = Pose::rest(&a.avatar.skeleton);
                a.avatar
                    .skeleton
                    .world_transforms(pose, &mut self.avatar_world);
                fill_skin(
                    &self.avatar_world,
                    &a.inverse_rest_world,
                    &mut self.skin_from_bind,
                );
            }
            return Ok(());
        };
        let pose_in = &t.take.frames[self.frame];
        t.take
            .skeleton
            .world_transforms(pose_in, &mut self.performer_world);
        let (Some(a), Some(pose_out)) = (&self.avatar, &mut self.avatar_pose) else {
            return Ok(());
        };
        let t0 = clock_ms();
        match self.method {
            Method::Direct => {
                t.rest.to_canonical(
                    &t.take.skeleton,
                    pose_in,
                    &mut self.take_scratch,
                    &mut self.canonical,
                );
                a.rest.apply_canonical(
                    &a.avatar.skeleton,
                    &self.canonical,
                    &mut self.avatar_scratch,
                    pose_out,
                );
            }
            m => {
                // Unreachable through `set_method`; kept as an error, not a panic.
                return Err(Error::unsupported(
                    format!("method '{}'", m.name()),
                    "not available in this build",
                ));
            }
        }
        let micros = (clock_ms() - t0) * 1000.0;
        a.avatar
            .skeleton
            .world_transforms(pose_out, &mut self.avatar_world);
        fill_skin(
            &self.avatar_world,
            &a.inverse_rest_world,
            &mut self.skin_from_bind,
        );
        self.last_solve_micros = micros;
        self.solve_micros[self.frame] = micros as f32;
        self.solved_frames += 1;
        Ok(())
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

    /// The avatar's skinning matrices after the last [`Session::solve`]
    /// (`skin_from_bind_j = world_from_joint_j · rest_world_j⁻¹`, model
    /// space), one per joint; identity before the first solve.
    pub fn skin_matrices(&self) -> &[Mat4] {
        &self.skin_from_bind
    }

    /// The performer's `world_from_joint` after the last solve (metres), one per take joint.
    pub fn performer_world(&self) -> &[Affine3A] {
        &self.performer_world
    }

    /// Bones of the performer after the last solve as segments
    /// `(parent joint, joint)` in world space, metres, into `out` (cleared first).
    pub fn performer_segments(&self, out: &mut Vec<[Vec3; 2]>) {
        out.clear();
        if let Some(t) = &self.take {
            for (j, p) in t.take.skeleton.parents.iter().enumerate() {
                if let Some(p) = *p {
                    out.push([
                        self.performer_world[p].translation.into(),
                        self.performer_world[j].translation.into(),
                    ]);
                }
            }
        }
    }

    /// Per take frame, the last solve time in microseconds (NaN where not solved yet).
    pub fn solve_times_micros(&self) -> &[f32] {
        &self.solve_micros
    }

    fn avatar_info(&self) -> Option<AvatarInfo> {
        let a = self.avatar.as_ref()?;
        let av = &a.avatar;
        Some(AvatarInfo {
            name: av.name.clone(),
            format: av.format.label().into(),
            joints: av.skeleton.len(),
            mapped_bones: mapped(&a.map),
            meshes: av.meshes.len(),
            vertices: av.meshes.iter().map(|m| m.positions.len()).sum(),
            triangles: av.meshes.iter().map(|m| m.indices.len() / 3).sum(),
            height_m: crate::skeleton::rest::standing_height(&av.skeleton, &a.map),
            warnings: warnings_text(&av.warnings, &a.map),
        })
    }

    fn take_info(&self) -> Option<TakeInfo> {
        let t = self.take.as_ref()?;
        let tk = &t.take;
        Some(TakeInfo {
            name: tk.name.clone(),
            format: tk.format.label().into(),
            joints: tk.skeleton.len(),
            mapped_bones: mapped(&t.map),
            frames: tk.frames.len(),
            fps: tk.frame_rate(),
            duration_s: tk.duration_s(),
            warnings: warnings_text(&tk.warnings, &t.map),
        })
    }

    /// The status report; `backend` is what the web layer rendered with.
    pub fn status(&self, backend: &str) -> Status {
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
                    available: m.available(),
                })
                .collect(),
            solve_micros: self.last_solve_micros,
            contacts: Vec::new(),
            errors: self.errors.clone(),
        }
    }

    /// The whole take retargeted onto the avatar with the selected method, as
    /// a take on the avatar's skeleton. Allocates (export only).
    pub fn retargeted_take(&self) -> Result<Take> {
        let (Some(a), Some(t)) = (&self.avatar, &self.take) else {
            return Err(Error::invalid("export", "load an avatar and a take first"));
        };
        if self.method != Method::Direct {
            return Err(Error::unsupported(
                format!("method '{}'", self.method.name()),
                "not available in this build",
            ));
        }
        let mut canonical = CanonicalPose::t_pose(t.rest.rest_hips_height());
        debug_assert_eq!(canonical.local.len(), HUMAN_BONE_COUNT);
        let mut src = RestScratch::new(t.take.skeleton.len());
        let mut dst = RestScratch::new(a.avatar.skeleton.len());
        let mut frames = Vec::with_capacity(t.take.frames.len());
        for pose in &t.take.frames {
            let mut out = Pose::rest(&a.avatar.skeleton);
            t.rest
                .to_canonical(&t.take.skeleton, pose, &mut src, &mut canonical);
            a.rest
                .apply_canonical(&a.avatar.skeleton, &canonical, &mut dst, &mut out);
            frames.push(out);
        }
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
            _ => write_vrma(&take, &a.map),
        }
    }
}

fn fill_skin(world: &[Affine3A], inverse_rest: &[Affine3A], out: &mut [Mat4]) {
    for ((o, w), inv) in out.iter_mut().zip(world).zip(inverse_rest) {
        *o = Mat4::from(*w * *inv);
    }
}

#[cfg(test)]
mod tests;

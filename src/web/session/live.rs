//! The session's live source: WebXR samples (headset and the 25 joints of
//! each `XRHand`) → [`Estimator`] → one [`PerformerFrame`] → the same
//! [`PerformerEncoder`] / view solvers a take goes through (issue 9 item 8,
//! "one path for everything"), plus the guided performer calibration
//! ([`CalibrationFlow`]) fed from the same samples.
//!
//! # The flat sample form (what the page hands over)
//! The page reads an `XRFrame` into typed arrays, no per-joint objects on
//! the hot path ([`parse_sample`]):
//! - `head`: 7 floats, position (m) then orientation quaternion `x y z w`
//!   (`XRViewerPose.transform` in the `local-floor` space); NaN anywhere
//!   means the viewer pose is not tracked this frame;
//! - `left`, `right`: [`HAND_FLOATS`] floats (25 joints in
//!   `XRHandJoint` order, each `px py pz qx qy qz qw radius`), or an empty
//!   array when the hand is not tracked;
//! - `grips`: empty, or 14 floats (left then right grip pose as for the
//!   head; NaN position = that controller is absent).
//!
//! Values that are not finite do not fail the frame: the part is reported
//! [`PartStatus::Rejected`] and treated as untracked (the estimator's
//! rule), so a runtime glitch fades a hand instead of stopping the page.
//! Wrong array lengths are an error (a bug in the caller, not a glitch).

use glam::{Affine3A, Quat, Vec3};
use serde::Serialize;

use crate::egocentric::{layout, PosedBody};
use crate::error::{Error, Result};
use crate::live::{
    CalibrationFlow, CalibrationStep, Estimator, PartStatus, PerformerCalibration, StepState,
    XrHand, XrPose, XrSample, HAND_JOINT_COUNT,
};
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side, Skeleton};
use crate::solve::PerformerEncoder;

/// Floats per hand joint in the flat form: position, quaternion, radius.
pub const JOINT_FLOATS: usize = 8;
/// Floats of one tracked hand in the flat form.
pub const HAND_FLOATS: usize = HAND_JOINT_COUNT * JOINT_FLOATS;
/// Floats of a pose (head or grip) in the flat form.
pub const POSE_FLOATS: usize = 7;
/// Live solve times kept for [`super::Session::series`]`("xr-solve")`.
pub const LIVE_SERIES_LEN: usize = 4096;

fn pose_of(v: &[f32]) -> XrPose {
    XrPose {
        position: Vec3::new(v[0], v[1], v[2]),
        orientation: Quat::from_xyzw(v[3], v[4], v[5], v[6]),
    }
}

fn hand_into(v: &[f32], what: &str, out: &mut XrHand) -> Result<()> {
    if v.is_empty() {
        out.tracked = false;
        return Ok(());
    }
    if v.len() != HAND_FLOATS {
        return Err(Error::invalid(
            format!("xr_frame {what} hand"),
            format!(
                "{} floats: give {HAND_FLOATS} (25 joints × position, quaternion, radius) or none when untracked",
                v.len()
            ),
        ));
    }
    out.tracked = true;
    for (j, c) in v.chunks_exact(JOINT_FLOATS).enumerate() {
        out.positions[j] = Vec3::new(c[0], c[1], c[2]);
        out.orientations[j] = Quat::from_xyzw(c[3], c[4], c[5], c[6]);
        out.radii[j] = c[7];
    }
    Ok(())
}

/// Fills `out` from the flat form (see the [module docs](self)); errors
/// name the array whose length is wrong. Non-finite values are kept: the
/// estimator rejects that part (see [`PartStatus::Rejected`]).
/// Allocation-free.
pub fn parse_sample(
    time_s: f64,
    head: &[f32],
    left: &[f32],
    right: &[f32],
    grips: &[f32],
    out: &mut XrSample,
) -> Result<()> {
    if !time_s.is_finite() {
        return Err(Error::invalid(
            "xr_frame time",
            format!("{time_s} s is not finite"),
        ));
    }
    if head.len() != POSE_FLOATS {
        return Err(Error::invalid(
            "xr_frame head",
            format!(
                "{} floats: give 7 (position x y z, quaternion x y z w)",
                head.len()
            ),
        ));
    }
    if !(grips.is_empty() || grips.len() == 2 * POSE_FLOATS) {
        return Err(Error::invalid(
            "xr_frame grips",
            format!(
                "{} floats: give none or 14 (left then right pose)",
                grips.len()
            ),
        ));
    }
    hand_into(left, "left", &mut out.hands[0])?;
    hand_into(right, "right", &mut out.hands[1])?;
    out.time_s = time_s;
    out.head = pose_of(head);
    // A NaN viewer pose is "not tracked" (the page passes NaN when
    // getViewerPose returns null); other garbage is rejected by the estimator.
    out.head_tracked = !head.iter().all(|v| v.is_nan());
    for (g, c) in out.grips.iter_mut().zip(0..2) {
        *g = if grips.is_empty() || grips[c * POSE_FLOATS].is_nan() {
            None
        } else {
            Some(pose_of(&grips[c * POSE_FLOATS..(c + 1) * POSE_FLOATS]))
        };
    }
    Ok(())
}

/// The live performer: its calibration, estimator and encoder, the reused
/// sample buffer, and the calibration flow when one runs.
pub(super) struct LiveSlot {
    pub estimator: Estimator,
    pub encoder: PerformerEncoder,
    pub sample: XrSample,
    pub flow: Option<CalibrationFlow>,
    pub flow_state: Option<StepState>,
    /// Live solve times, microseconds (first [`LIVE_SERIES_LEN`] frames, then a ring).
    pub solve_micros: Vec<f32>,
    pub frames: u64,
}

impl LiveSlot {
    /// A live performer laid out from `calibration`.
    pub fn new(calibration: &PerformerCalibration) -> Result<Self> {
        let body = calibration.body()?;
        let setup = calibration.setup()?;
        debug_assert_eq!(body.skeleton.len(), setup.skeleton.len());
        Ok(Self {
            estimator: Estimator::new(body),
            encoder: PerformerEncoder::new(setup)?,
            sample: XrSample::head_only(0.0, XrPose::IDENTITY),
            flow: None,
            flow_state: None,
            solve_micros: Vec::with_capacity(LIVE_SERIES_LEN),
            frames: 0,
        })
    }

    /// Records one solve time.
    pub fn push_micros(&mut self, micros: f32) {
        if self.solve_micros.len() < LIVE_SERIES_LEN {
            self.solve_micros.push(micros);
        } else {
            self.solve_micros[(self.frames as usize) % LIVE_SERIES_LEN] = micros;
        }
    }
}

/// One hand in the status.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct XrHandStatus {
    /// Whether the runtime tracked the hand on the last frame and its values were usable.
    pub tracked: bool,
    /// `"ok"`, `"untracked"` or `"rejected"` (non-finite values).
    pub input: &'static str,
    /// How much of the live estimate is shown: 1 live, 0 the relaxed pose
    /// (fades over [`crate::live::estimate::FADE_S`]).
    pub weight: f32,
    /// The 25 joint positions of the last frame (local-floor space, metres; zeros untracked).
    pub joints: Vec<[f32; 3]>,
}

/// The calibration flow in the status.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct XrCalibrationStatus {
    /// Current step (`stand_straight` … `fingertip_to_fingertip`, `done`).
    pub step: CalibrationStep,
    /// Its index (0..7; 7 when done).
    pub index: usize,
    /// Steps in all (7).
    pub count: usize,
    /// What the user is asked to do.
    pub instruction: &'static str,
    /// Held fraction of the current step, 0..1.
    pub progress: f32,
    /// Whether the posture is recognised and being held.
    pub holding: bool,
    /// What is still missing (empty when holding).
    pub need: String,
    /// Whether every step is done (the result can be accepted).
    pub done: bool,
}

/// Per digit (thumb → little), the summed rotation angle of its three
/// bones away from their rest, radians.
pub type DigitAngles = [f32; 5];

/// The `xr` part of the status (`window.selftouch.status().xr`).
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct XrStatus {
    /// Whether a live source is active (frames come from XR, not the take).
    pub active: bool,
    /// Live frames solved.
    pub frames: u64,
    /// The headset on the last frame: `"ok"`, `"untracked"`, `"rejected"`.
    pub head: &'static str,
    /// Hands, `left` and `right`.
    pub hands: XrHands,
    /// The running calibration flow (`None` when none runs).
    pub calibration: Option<XrCalibrationStatus>,
    /// Whether the live performer is calibrated (else the preset's sizes).
    pub performer_calibrated: bool,
    /// The live performer's stature, metres.
    pub performer_height_m: f32,
    /// Per hand, [`DigitAngles`] of the performer pose.
    pub performer_fingers: [DigitAngles; 2],
    /// Per hand, [`DigitAngles`] of the first selected avatar view.
    pub avatar_fingers: [DigitAngles; 2],
    /// Points of the posed performer body (local-floor space, metres):
    /// `mouth` (centre of the face's bottom element), `leftIndexTip`,
    /// `rightIndexTip` (fingertip targets).
    pub performer_points: XrPoints,
    /// The same points on the first selected avatar view's posed body
    /// (before the view's display offset).
    pub avatar_points: XrPoints,
}

/// Left and right hand status.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct XrHands {
    /// Left hand.
    pub left: XrHandStatus,
    /// Right hand.
    pub right: XrHandStatus,
}

/// Named points of the posed performer body.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct XrPoints {
    /// Centre of the face's bottom (mouth / chin) element.
    pub mouth: [f32; 3],
    /// Left index fingertip target.
    pub left_index_tip: [f32; 3],
    /// Right index fingertip target.
    pub right_index_tip: [f32; 3],
}

/// The named points of a posed body.
fn points_of(posed: &PosedBody) -> XrPoints {
    // FACE[3] is the bottom (mouth / chin) triangle.
    let t = posed.triangles[layout::FACE[3]];
    let tip = |side: Side| posed.targets_ws[layout::fingertip(side, Digit::Index)].to_array();
    XrPoints {
        mouth: ((t.a + t.b + t.c) / 3.0).to_array(),
        left_index_tip: tip(Side::Left),
        right_index_tip: tip(Side::Right),
    }
}

/// Status name of a part status.
pub fn part_name(s: PartStatus) -> &'static str {
    match s {
        PartStatus::Ok => "ok",
        PartStatus::Untracked => "untracked",
        PartStatus::Rejected => "rejected",
    }
}

/// The flow's status from its last state (or its current step before the first sample).
pub fn calibration_status(flow: &CalibrationFlow, last: Option<&StepState>) -> XrCalibrationStatus {
    let step = flow.step();
    let done = step == CalibrationStep::Done;
    let index = CalibrationStep::FLOW
        .iter()
        .position(|s| *s == step)
        .unwrap_or(CalibrationStep::FLOW.len());
    // The last state is of the current step unless the step just finished.
    let (progress, holding, need) = match last {
        Some(st) if st.step == step => (st.progress, st.holding, st.need.clone()),
        _ if done => (1.0, false, String::new()),
        _ => (0.0, false, String::new()),
    };
    XrCalibrationStatus {
        step,
        index,
        count: CalibrationStep::FLOW.len(),
        instruction: step.instruction(),
        progress,
        holding,
        need,
        done,
    }
}

/// [`DigitAngles`] of both hands of a skeleton posed with `world`
/// (`world_from_joint`, one per joint): per finger bone, the angle of
/// `rest_local⁻¹ · (world_parent⁻¹ · world_joint)` (0 at rest; q and −q
/// count alike), summed over the digit's three bones. Missing bones count 0.
pub fn digit_angles(
    skeleton: &Skeleton,
    map: &HumanoidMap,
    world: &[Affine3A],
) -> [DigitAngles; 2] {
    let rot = |j: usize| world[j].to_scale_rotation_translation().1;
    Side::BOTH.map(|side| {
        Digit::ALL.map(|digit| {
            (0..3)
                .filter_map(|s| map.joint(HumanBone::finger_bone(side, digit, s)))
                .filter(|&j| j < world.len())
                .map(|j| {
                    let parent = skeleton.parents[j].map_or(Quat::IDENTITY, rot);
                    let local = parent.inverse() * rot(j);
                    let d = skeleton.rest_local[j].rotation.inverse() * local;
                    2.0 * d.w.abs().min(1.0).acos()
                })
                .sum()
        })
    })
}

impl super::Session {
    /// Starts the live source: XR frames ([`super::Session::xr_frame`])
    /// drive the performer instead of the take, on a performer laid out
    /// from the current performer calibration (the preset until one is
    /// measured or given). Restarting resets the estimator.
    pub fn xr_begin(&mut self) -> Result<()> {
        let slot = LiveSlot::new(&self.live_calibration.0)?;
        self.performer_world = slot.encoder.setup().skeleton.rest_world_vec();
        self.live = Some(slot);
        Ok(())
    }

    /// Ends the live source (the take drives the views again).
    pub fn xr_end(&mut self) {
        self.live = None;
        self.performer_world = match &self.take {
            Some(t) => t.encoder.setup().skeleton.rest_world_vec(),
            None => Vec::new(),
        };
    }

    /// Whether a live source is active.
    pub fn xr_active(&self) -> bool {
        self.live.is_some()
    }

    /// One live frame in the flat form (see the [module docs](self)):
    /// estimates the performer frame, feeds the calibration flow when one
    /// runs, then encodes and solves every view through the same path as
    /// take frames. `clock_ms` as for [`super::Session::solve`]. Errors
    /// when no live source is active or an array has the wrong length;
    /// non-finite values only reject that part. Allocation-free except
    /// while a calibration step collects its samples.
    pub fn xr_frame(
        &mut self,
        time_s: f64,
        head: &[f32],
        left: &[f32],
        right: &[f32],
        grips: &[f32],
        clock_ms: &dyn Fn() -> f64,
    ) -> Result<()> {
        let live = self
            .live
            .as_mut()
            .ok_or_else(|| Error::invalid("xr_frame", "no XR session: call xr_begin first"))?;
        parse_sample(time_s, head, left, right, grips, &mut live.sample)?;
        let t0 = clock_ms();
        let frame = &live.estimator.estimate(&live.sample).frame;
        live.encoder.encode(frame);
        let encode_ms = clock_ms() - t0;
        if let Some(flow) = &mut live.flow {
            live.flow_state = Some(flow.feed(&live.sample));
        }
        let super::Session {
            live,
            avatar,
            views,
            direct_view,
            performer_world,
            performer_distances,
            performer_contacts,
            ego_scratch,
            ..
        } = self;
        let live = live.as_mut().expect("checked above");
        let mut out = super::SolveOut {
            views,
            direct_view: *direct_view,
            performer_world,
            performer_distances,
            performer_contacts,
            ego_scratch,
        };
        let micros = super::solve_encoded(
            &live.encoder,
            encode_ms,
            avatar.as_ref(),
            None,
            &mut out,
            clock_ms,
        );
        live.push_micros(micros as f32);
        live.frames += 1;
        self.solved_frames += 1;
        Ok(())
    }

    /// Starts (or restarts) the guided calibration at its first step; it
    /// is fed by every [`super::Session::xr_frame`]. Errors without a live source.
    pub fn xr_calibration_start(&mut self) -> Result<()> {
        let live = self.live.as_mut().ok_or_else(|| {
            Error::invalid("calibration", "no XR session: enter XR before calibrating")
        })?;
        live.flow = Some(CalibrationFlow::new());
        live.flow_state = None;
        Ok(())
    }

    /// Skips the current calibration step (its sizes stay the preset's,
    /// scaled by the stature once measured). Errors when no flow runs.
    pub fn xr_calibration_skip(&mut self) -> Result<()> {
        let flow = self
            .live
            .as_mut()
            .and_then(|l| l.flow.as_mut())
            .ok_or_else(|| Error::invalid("calibration", "no calibration is running"))?;
        flow.skip();
        Ok(())
    }

    /// Stops the running calibration without using it.
    pub fn xr_calibration_cancel(&mut self) {
        if let Some(l) = &mut self.live {
            l.flow = None;
            l.flow_state = None;
        }
    }

    /// Uses the finished calibration: the live performer is laid out from
    /// it from the next frame on (the estimator restarts), and later live
    /// sessions keep it. Returns the [`PerformerCalibration`] JSON (what
    /// the page stores in IndexedDB and gives back with
    /// [`super::Session::set_performer_calibration`]). Errors when no flow
    /// runs or it is not finished (the message names the current step).
    pub fn xr_calibration_accept(&mut self) -> Result<String> {
        let live = self
            .live
            .as_ref()
            .ok_or_else(|| Error::invalid("calibration", "no XR session"))?;
        let flow = live
            .flow
            .as_ref()
            .ok_or_else(|| Error::invalid("calibration", "no calibration is running"))?;
        let Some(result) = flow.result() else {
            return Err(Error::invalid(
                "calibration",
                format!(
                    "not finished: step {} of {} ({}) is still open",
                    calibration_status(flow, None).index + 1,
                    CalibrationStep::FLOW.len(),
                    flow.step().instruction()
                ),
            ));
        };
        let result = result.clone();
        let json = result.to_json();
        self.use_performer_calibration(result)?;
        Ok(json)
    }

    /// Uses a stored [`PerformerCalibration`] JSON for the live performer
    /// (now when live, and for later sessions). Errors (nothing changes)
    /// when the document is invalid or of another version.
    pub fn set_performer_calibration(&mut self, json: &str) -> Result<()> {
        let c = PerformerCalibration::from_json(json)?;
        self.use_performer_calibration(c)
    }

    fn use_performer_calibration(&mut self, c: PerformerCalibration) -> Result<()> {
        if self.live.is_some() {
            let slot = LiveSlot::new(&c)?;
            self.performer_world = slot.encoder.setup().skeleton.rest_world_vec();
            self.live = Some(slot);
        } else {
            // Checks it lays out before keeping it.
            c.setup()?;
        }
        self.live_calibration = (c, true);
        Ok(())
    }

    /// The live performer's calibration as the shared versioned calibration
    /// document (the format avatars use; the page's "export" download).
    pub fn performer_calibration_document(&self) -> Result<String> {
        Ok(self.live_calibration.0.calibration()?.to_json())
    }

    /// The `xr` part of the status.
    pub(super) fn xr_status(&self) -> XrStatus {
        let hand = |h: usize| {
            let (tracked, input, weight, joints) = match &self.live {
                Some(l) => {
                    let st = &l.estimator.last().status;
                    let hand = &l.sample.hands[h];
                    let ok = st.hands[h] == PartStatus::Ok;
                    let joints = if ok {
                        hand.positions.iter().map(|p| p.to_array()).collect()
                    } else {
                        vec![[0.0; 3]; HAND_JOINT_COUNT]
                    };
                    (ok, part_name(st.hands[h]), st.hand_weight[h], joints)
                }
                None => (false, "untracked", 0.0, vec![[0.0; 3]; HAND_JOINT_COUNT]),
            };
            XrHandStatus {
                tracked,
                input,
                weight,
                joints,
            }
        };
        let (performer_fingers, points) = match &self.live {
            Some(l) if self.performer_world.len() == l.encoder.setup().skeleton.len() => {
                let setup = l.encoder.setup();
                let fingers = digit_angles(&setup.skeleton, &setup.map, &self.performer_world);
                let posed = setup.body.posed(&self.performer_world);
                (fingers, points_of(&posed))
            }
            _ => ([[0.0; 5]; 2], XrPoints::default()),
        };
        let (avatar_fingers, avatar_points) = match (&self.avatar, self.views.get(1)) {
            (Some(a), Some(v)) => (
                digit_angles(&a.avatar.skeleton, &a.setup.map, &v.world),
                points_of(&v.posed),
            ),
            _ => ([[0.0; 5]; 2], XrPoints::default()),
        };
        XrStatus {
            active: self.live.is_some(),
            frames: self.live.as_ref().map_or(0, |l| l.frames),
            head: self
                .live
                .as_ref()
                .map_or("untracked", |l| part_name(l.estimator.last().status.head)),
            hands: XrHands {
                left: hand(0),
                right: hand(1),
            },
            calibration: self.live.as_ref().and_then(|l| {
                l.flow
                    .as_ref()
                    .map(|f| calibration_status(f, l.flow_state.as_ref()))
            }),
            performer_calibrated: self.live_calibration.1,
            performer_height_m: self.live_calibration.0.height_m,
            performer_fingers,
            avatar_fingers,
            performer_points: points,
            avatar_points,
        }
    }
}

#[cfg(test)]
mod tests;

//! The performer calibration flow: a step machine the page drives with XR
//! samples ([`CalibrationFlow`]), the maths turning what it collected into
//! sizes ([`PerformerCalibration`]), and from those the performer skeleton
//! ([`PerformerBody`]), its body model and the versioned calibration JSON
//! shared with avatars ([`crate::calibrate::Calibration`]).
//!
//! # Steps and what each measures
//! Every step waits until its posture is recognised, then for the head
//! and wrists to hold still (each within [`HOLD_RADIUS_M`] of where it was
//! when the hold began) for [`HOLD_S`]; progress is the held fraction, and
//! moving restarts the hold. Values are averaged over the hold.
//! 1. **Stand straight**: eye height `y_e` (headset height). Stature
//!    `H = y_e / (1 − 0.48 · r_h)` with `r_h` = head height / stature of
//!    the performer preset (the generator puts the eyes 0.52 head heights
//!    above the chin). The sacrum (hips joint) height is `H` times the
//!    preset's ratio: the headset cannot see the pelvis.
//! 2. **Arms out** (T-pose): wrist span `W` (wrist to wrist). Arm span =
//!    `W` + 2 × (palm + middle finger) of the measured hands. Shoulder
//!    width = `W` × the preset's shoulder width / wrist span (the span
//!    measures shoulders and arms together; the split is the preset's).
//!    Upper arm and forearm share the rest in the preset's proportion.
//! 3. **Palm on chest**, 4. **palm on belly**: the palm's skin point
//!    (the mean of the middle finger's metacarpal and knuckle joints, moved
//!    one metacarpal joint radius out of the palm) lies on the trunk's
//!    front; its forward distance from the trunk's axis (the vertical line
//!    through the neck base, one neck length below the head joint) is half
//!    the chest (waist) depth, the trunk being modelled symmetric front to
//!    back.
//! 5. **Hands on hips**: the two palm skin points (palms inwards) are the
//!    pelvis' sides: their distance is the hip width.
//! 6. **Hand on the opposite forearm** (the touched arm held forward):
//!    the palm skin point's distance to the touched forearm's axis (the
//!    line through that hand's wrist along its hand direction) is the
//!    forearm radius.
//! 7. **Fingertip to fingertip** (index tips touching): the tips' distance
//!    over the sum of their reported radii scales every XR radius
//!    (`radius_scale`) so finger capsules touch when the fingers do.
//!
//! Finger lengths and the palm come from the hands seen during steps 1–2
//! ([`HandGeometry::measure`], averaged).
//!
//! Accuracy on exact synthetic input (tests): stature, spans, widths and
//! depths within 5 mm, finger lengths within 1 mm.

use serde::{Deserialize, Serialize};

use glam::{Quat, Vec3};

use super::body::PerformerBody;
use super::hand::{hand_frame, HandGeometry, MIDDLE_KNUCKLE};
use super::xr::{digit_tip, hand_status, side_index, PartStatus, XrHand, XrSample};
use crate::calibrate::{calibrate_performer, Calibration};
use crate::egocentric::Measurements;
use crate::error::{Error, Result};
use crate::generate::Morphology;
use crate::skeleton::{Digit, Side};
use crate::solve::PerformerSetup;

/// Seconds a posture must be held.
pub const HOLD_S: f32 = 1.0;
/// Radius within which head and wrists count as still, metres.
pub const HOLD_RADIUS_M: f32 = 0.02;
/// Version of the [`PerformerCalibration`] JSON.
pub const PERFORMER_CALIBRATION_VERSION: u32 = 1;

/// One step of the flow, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationStep {
    /// Stand straight, look ahead.
    StandStraight,
    /// Arms out to the sides, palms down.
    ArmsOut,
    /// One palm flat on the chest.
    PalmOnChest,
    /// One palm flat on the belly.
    PalmOnBelly,
    /// Both hands on the hips.
    HandsOnHips,
    /// One hand on the opposite forearm, that arm held forward.
    HandOnForearm,
    /// Index fingertips touching.
    FingertipToFingertip,
    /// Finished.
    Done,
}

impl CalibrationStep {
    /// All steps in order (without `Done`).
    pub const FLOW: [CalibrationStep; 7] = [
        CalibrationStep::StandStraight,
        CalibrationStep::ArmsOut,
        CalibrationStep::PalmOnChest,
        CalibrationStep::PalmOnBelly,
        CalibrationStep::HandsOnHips,
        CalibrationStep::HandOnForearm,
        CalibrationStep::FingertipToFingertip,
    ];

    /// What the user is asked to do.
    pub fn instruction(self) -> &'static str {
        match self {
            CalibrationStep::StandStraight => "Stand straight and look ahead.",
            CalibrationStep::ArmsOut => "Hold both arms out to the sides, palms down.",
            CalibrationStep::PalmOnChest => "Put one palm flat on your chest.",
            CalibrationStep::PalmOnBelly => "Put one palm flat on your belly.",
            CalibrationStep::HandsOnHips => "Put both hands on your hips.",
            CalibrationStep::HandOnForearm => {
                "Hold one arm forward and lay the other hand on its forearm."
            }
            CalibrationStep::FingertipToFingertip => "Touch your index fingertips together.",
            CalibrationStep::Done => "Calibration finished.",
        }
    }
}

/// What the page shows for the current step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepState {
    /// The step.
    pub step: CalibrationStep,
    /// Its index in [`CalibrationStep::FLOW`] (7 when done).
    pub index: usize,
    /// Held fraction of the current step, 0..1.
    pub progress: f32,
    /// Whether the posture is recognised and being held.
    pub holding: bool,
    /// What is still needed (empty when holding or done).
    pub need: String,
}

/// Sizes measured by the flow (metres) and the measured hands: the
/// performer calibration as stored beside a recording. Versioned JSON
/// ([`PerformerCalibration::to_json`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerformerCalibration {
    /// [`PERFORMER_CALIBRATION_VERSION`].
    pub version: u32,
    /// Stature.
    pub height_m: f32,
    /// Eye height standing.
    pub eye_height_m: f32,
    /// Sacrum (hips joint) height standing.
    pub sacrum_height_m: f32,
    /// Arm span, middle fingertip to middle fingertip.
    pub arm_span_m: f32,
    /// Wrist to wrist in the T-pose.
    pub wrist_span_m: f32,
    /// Distance between the upper-arm joints.
    pub shoulder_width_m: f32,
    /// Trunk depth at the chest.
    pub chest_depth_m: f32,
    /// Trunk depth at the belly.
    pub waist_depth_m: f32,
    /// Pelvis width.
    pub hip_width_m: f32,
    /// Forearm radius.
    pub forearm_radius_m: f32,
    /// Factor on the runtime's joint radii (fingertip step).
    pub radius_scale: f32,
    /// Measured hands, left then right (`None` when never seen).
    pub hands: [Option<HandGeometry>; 2],
}

impl PerformerCalibration {
    /// The JSON text (`{"version":1,…}`).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("plain data serialises")
    }

    /// Reads and validates the JSON; errors name the field or the version.
    pub fn from_json(text: &str) -> Result<Self> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Error::parse("performer calibration", e.to_string()))?;
        match v.get("version").and_then(|v| v.as_u64()) {
            Some(x) if x == PERFORMER_CALIBRATION_VERSION as u64 => {}
            Some(x) => {
                return Err(Error::unsupported(
                    "performer calibration",
                    format!("version {x} (this build reads {PERFORMER_CALIBRATION_VERSION})"),
                ))
            }
            None => return Err(Error::parse("performer calibration", "no 'version'")),
        }
        let c: PerformerCalibration = serde_json::from_value(v)
            .map_err(|e| Error::parse("performer calibration", e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every size is finite and positive.
    pub fn validate(&self) -> Result<()> {
        let fields = [
            ("height_m", self.height_m),
            ("eye_height_m", self.eye_height_m),
            ("sacrum_height_m", self.sacrum_height_m),
            ("arm_span_m", self.arm_span_m),
            ("wrist_span_m", self.wrist_span_m),
            ("shoulder_width_m", self.shoulder_width_m),
            ("chest_depth_m", self.chest_depth_m),
            ("waist_depth_m", self.waist_depth_m),
            ("hip_width_m", self.hip_width_m),
            ("forearm_radius_m", self.forearm_radius_m),
            ("radius_scale", self.radius_scale),
        ];
        for (name, v) in fields {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    format!("performer calibration '{name}'"),
                    format!("{v} is not a positive size"),
                ));
            }
        }
        Ok(())
    }

    /// The calibration of the generated performer preset (no measurement).
    pub fn preset() -> Self {
        let m = preset();
        let span_w = wrist_span(&m);
        PerformerCalibration {
            version: PERFORMER_CALIBRATION_VERSION,
            height_m: m.height_m,
            eye_height_m: eye_height(&m),
            sacrum_height_m: m.hips_y_m(),
            arm_span_m: m.arm_span_m(),
            wrist_span_m: span_w,
            shoulder_width_m: m.shoulder_width_m,
            chest_depth_m: m.chest_depth_m,
            waist_depth_m: m.waist_depth_m,
            hip_width_m: m.hip_width_m,
            forearm_radius_m: m.forearm_radius_m,
            radius_scale: 1.0,
            hands: [None, None],
        }
    }

    /// The morphology these sizes give: the performer preset scaled to the
    /// stature, then each measured size written over it (arms filling the
    /// wrist span beside the shoulders in the preset's upper/fore ratio;
    /// palm and finger lengths from the hands, mean of both sides).
    pub fn morphology(&self) -> Morphology {
        let p = preset();
        let k = self.height_m / p.height_m;
        let mut m = scaled(&p, k);
        m.shoulder_width_m = self.shoulder_width_m;
        m.chest_depth_m = self.chest_depth_m;
        m.waist_depth_m = self.waist_depth_m;
        m.hip_width_m = self.hip_width_m;
        m.forearm_radius_m = self.forearm_radius_m;
        let arm = 0.5 * (self.wrist_span_m - self.shoulder_width_m);
        let ratio = p.upper_arm_length_m / (p.upper_arm_length_m + p.forearm_length_m);
        if arm > 0.1 {
            m.upper_arm_length_m = arm * ratio;
            m.forearm_length_m = arm * (1.0 - ratio);
        }
        let hands: Vec<&HandGeometry> = self.hands.iter().flatten().collect();
        if !hands.is_empty() {
            let n = hands.len() as f32;
            m.palm_length_m = hands.iter().map(|g| g.palm_length()).sum::<f32>() / n;
            m.palm_width_m = hands.iter().map(|g| g.palm_width()).sum::<f32>() / n;
            for d in Digit::ALL {
                m.finger_length_m[d.index()] =
                    hands.iter().map(|g| g.digit_length(d)).sum::<f32>() / n;
            }
        }
        m
    }

    /// The performer skeleton: [`PerformerCalibration::morphology`] laid out,
    /// hands rebuilt from the measured geometry when both were seen.
    pub fn body(&self) -> Result<PerformerBody> {
        let m = self.morphology();
        match self.hands {
            [Some(l), Some(r)] => PerformerBody::new(&m, Some(&[l, r])),
            // One hand seen: the other is its mirror image.
            [Some(l), None] => PerformerBody::new(&m, Some(&[l, l.mirrored()])),
            [None, Some(r)] => PerformerBody::new(&m, Some(&[r.mirrored(), r])),
            [None, None] => PerformerBody::new(&m, None),
        }
    }

    /// The body-model measurements (stature, shoulder width, waist and hip
    /// girths as ellipses of the measured widths and depths, hand length).
    pub fn measurements(&self) -> Measurements {
        let m = self.morphology();
        let ellipse = |w: f32, d: f32| {
            let (a, b) = (0.5 * w, 0.5 * d);
            let h = ((a - b) / (a + b)).powi(2);
            std::f32::consts::PI * (a + b) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()))
        };
        Measurements {
            height: Some(self.height_m),
            shoulder_width: Some(self.shoulder_width_m),
            waist_girth: Some(ellipse(m.waist_width_m, self.waist_depth_m)),
            hip_girth: Some(ellipse(self.hip_width_m, 0.7 * self.hip_width_m)),
            hand_length: Some(m.palm_length_m + m.finger_length_m[2]),
        }
    }

    /// The calibration document (the same versioned JSON as avatars):
    /// [`calibrate_performer`] on [`PerformerCalibration::body`] with
    /// [`PerformerCalibration::measurements`]; the notes record the raw
    /// sizes.
    pub fn calibration(&self) -> Result<Calibration> {
        let body = self.body()?;
        let mut c = calibrate_performer(&body.skeleton, &body.map, &self.measurements())?;
        c.notes.push(format!(
            "live calibration: eye {:.3} m, arm span {:.3} m, chest depth {:.3} m, waist depth {:.3} m, hip width {:.3} m, forearm radius {:.3} m, radius scale {:.2}",
            self.eye_height_m, self.arm_span_m, self.chest_depth_m, self.waist_depth_m,
            self.hip_width_m, self.forearm_radius_m, self.radius_scale
        ));
        Ok(c)
    }

    /// The solver's performer set-up: the skeleton of
    /// [`PerformerCalibration::body`] with the body model of
    /// [`PerformerCalibration::calibration`].
    pub fn setup(&self) -> Result<PerformerSetup> {
        let body = self.body()?;
        Ok(
            crate::build::performer_measured(&body.skeleton, &body.map, &self.measurements())?
                .setup,
        )
    }
}

fn preset() -> Morphology {
    Morphology::preset("performer").expect("the performer preset exists")
}

fn eye_height(m: &Morphology) -> f32 {
    m.chin_y_m() + 0.52 * m.head_height_m
}

fn wrist_span(m: &Morphology) -> f32 {
    m.shoulder_width_m + 2.0 * (m.upper_arm_length_m + m.forearm_length_m)
}

/// Every length of `m` times `k` (colours and fractions unchanged).
fn scaled(m: &Morphology, k: f32) -> Morphology {
    let mut s = m.clone();
    for v in [
        &mut s.height_m,
        &mut s.head_height_m,
        &mut s.head_width_m,
        &mut s.head_depth_m,
        &mut s.neck_length_m,
        &mut s.neck_radius_m,
        &mut s.shoulder_width_m,
        &mut s.chest_width_m,
        &mut s.chest_depth_m,
        &mut s.waist_width_m,
        &mut s.waist_depth_m,
        &mut s.hip_width_m,
        &mut s.hip_joint_spacing_m,
        &mut s.belly_size_m,
        &mut s.upper_arm_length_m,
        &mut s.forearm_length_m,
        &mut s.upper_arm_radius_m,
        &mut s.forearm_radius_m,
        &mut s.palm_length_m,
        &mut s.palm_width_m,
        &mut s.palm_thickness_m,
        &mut s.upper_leg_length_m,
        &mut s.lower_leg_length_m,
        &mut s.thigh_radius_m,
        &mut s.shin_radius_m,
        &mut s.ankle_height_m,
        &mut s.foot_length_m,
        &mut s.foot_width_m,
    ] {
        *v *= k;
    }
    for v in s
        .finger_length_m
        .iter_mut()
        .chain(s.finger_radius_m.iter_mut())
    {
        *v *= k;
    }
    s
}

/// What one sample says for the current step: the values it measures, or
/// what is missing.
type StepReading = std::result::Result<Vec<f32>, &'static str>;

/// The guided calibration: feed it every XR sample; it says which step is
/// current and how far along, and ends with a [`PerformerCalibration`].
#[derive(Clone, Debug)]
pub struct CalibrationFlow {
    index: usize,
    hold: Option<(f64, [Vec3; 3])>,
    sums: Vec<f32>,
    count: u32,
    hands: [Vec<HandGeometry>; 2],
    result: PerformerCalibration,
    /// Rest offsets of the preset, per metre of stature: eye midpoint →
    /// head joint, head joint → neck joint.
    eye_to_head_per_m: Vec3,
}

/// The palm's skin point of a hand: the mean of the middle metacarpal and
/// knuckle joints moved one metacarpal radius out of the palm.
fn palm_point(hand: &XrHand, side: Side) -> Option<Vec3> {
    let f = hand_frame(&hand.positions, side)?;
    let c = 0.5 * (hand.positions[MIDDLE_KNUCKLE - 1] + hand.positions[MIDDLE_KNUCKLE]);
    Some(c - f.dorsal * hand.radii[MIDDLE_KNUCKLE - 1])
}

fn usable(hand: &XrHand) -> bool {
    hand_status(hand) == PartStatus::Ok
}

impl Default for CalibrationFlow {
    fn default() -> Self {
        Self::new()
    }
}

impl CalibrationFlow {
    /// A flow at its first step.
    pub fn new() -> Self {
        let body = PerformerBody::preset();
        let b = |x: crate::skeleton::HumanBone| body.rest_pos_ws[x.index()];
        use crate::skeleton::HumanBone as H;
        let eye = 0.5 * (b(H::LeftEye) + b(H::RightEye));
        let h = body.morphology.height_m;
        Self {
            index: 0,
            hold: None,
            sums: Vec::new(),
            count: 0,
            hands: [Vec::new(), Vec::new()],
            result: PerformerCalibration::preset(),
            eye_to_head_per_m: (b(H::Head) - eye) / h,
        }
    }

    /// The current step.
    pub fn step(&self) -> CalibrationStep {
        CalibrationStep::FLOW
            .get(self.index)
            .copied()
            .unwrap_or(CalibrationStep::Done)
    }

    /// The calibration so far (the preset's sizes where a step has not run).
    pub fn calibration(&self) -> &PerformerCalibration {
        &self.result
    }

    /// The result once every step is done.
    pub fn result(&self) -> Option<&PerformerCalibration> {
        (self.step() == CalibrationStep::Done).then_some(&self.result)
    }

    /// Skips the current step (its sizes stay the preset's scaled ones).
    pub fn skip(&mut self) {
        self.index = (self.index + 1).min(CalibrationStep::FLOW.len());
        self.hold = None;
    }

    /// The trunk axis point (neck base, horizontal) and forward direction
    /// for a head pose.
    fn axis(&self, s: &XrSample) -> (Vec3, Vec3) {
        let q = s.head.orientation.normalize() * Quat::from_rotation_y(std::f32::consts::PI);
        let head = s.head.position + q * (self.eye_to_head_per_m * self.result.height_m);
        let f = q * Vec3::Z;
        (head, Vec3::new(f.x, 0.0, f.z).normalize_or(Vec3::Z))
    }

    fn read(&self, s: &XrSample) -> StepReading {
        if !(s.head_tracked && s.head.is_valid()) {
            return Err("the headset is not tracked");
        }
        let h = self.result.height_m;
        let [l, r] = &s.hands;
        let both = usable(l) && usable(r);
        let (axis, fwd) = self.axis(s);
        match self.step() {
            CalibrationStep::StandStraight => {
                let f = s.head.orientation.normalize() * Vec3::NEG_Z;
                if f.y.abs() > 0.35 {
                    return Err("look straight ahead");
                }
                Ok(vec![s.head.position.y])
            }
            CalibrationStep::ArmsOut => {
                if !both {
                    return Err("both hands must be seen");
                }
                let (pl, pr) = (l.positions[0], r.positions[0]);
                let span = pl.distance(pr);
                if (pl.y - pr.y).abs() > 0.15 || span < 0.55 * h || pl.y.min(pr.y) < 0.6 * h {
                    return Err("hold both arms out level at shoulder height");
                }
                Ok(vec![span])
            }
            step @ (CalibrationStep::PalmOnChest | CalibrationStep::PalmOnBelly) => {
                let (lo, hi) = if step == CalibrationStep::PalmOnChest {
                    (0.66, 0.86)
                } else {
                    (0.48, 0.66)
                };
                let best = Side::BOTH
                    .into_iter()
                    .filter(|side| usable(&s.hands[side_index(*side)]))
                    .filter_map(|side| palm_point(&s.hands[side_index(side)], side))
                    .filter(|p| p.y > lo * h && p.y < hi * h)
                    .map(|p| (p - axis).with_y(0.0))
                    .filter(|d| d.length() < 0.35 && d.dot(fwd) > 0.02)
                    .map(|d| d.dot(fwd))
                    .reduce(f32::min);
                match best {
                    Some(d) => Ok(vec![2.0 * d]),
                    None if step == CalibrationStep::PalmOnChest => {
                        Err("put a palm flat on your chest")
                    }
                    None => Err("put a palm flat on your belly"),
                }
            }
            CalibrationStep::HandsOnHips => {
                if !both {
                    return Err("both hands must be seen");
                }
                let (Some(a), Some(b)) = (palm_point(l, Side::Left), palm_point(r, Side::Right))
                else {
                    return Err("both hands must be seen");
                };
                let w = a.distance(b);
                if !(0.15..0.7).contains(&w) || a.y.max(b.y) > 0.68 * h || a.y.min(b.y) < 0.38 * h {
                    return Err("put both hands on your hips");
                }
                Ok(vec![w])
            }
            CalibrationStep::HandOnForearm => {
                if !both {
                    return Err("both hands must be seen");
                }
                for side in Side::BOTH {
                    let (toucher, touched) = (
                        &s.hands[side_index(side)],
                        &s.hands[side_index(side.mirror())],
                    );
                    let (Some(p), Some(f)) = (
                        palm_point(toucher, side),
                        hand_frame(&touched.positions, side.mirror()),
                    ) else {
                        continue;
                    };
                    let along = (p - f.origin).dot(-f.dir);
                    if !(0.03..0.3).contains(&along) {
                        continue;
                    }
                    let radial = (p - f.origin + f.dir * along).length();
                    if radial < 0.08 {
                        return Ok(vec![radial]);
                    }
                }
                Err("lay one hand on the other forearm")
            }
            CalibrationStep::FingertipToFingertip => {
                if !both {
                    return Err("both hands must be seen");
                }
                let t = digit_tip(Digit::Index);
                let d = l.positions[t].distance(r.positions[t]);
                let radii = l.radii[t] + r.radii[t];
                if d > 0.04 || radii <= 0.0 {
                    return Err("touch your index fingertips together");
                }
                Ok(vec![d / radii])
            }
            CalibrationStep::Done => Ok(Vec::new()),
        }
    }

    /// Feeds one sample; returns the state to show.
    pub fn feed(&mut self, s: &XrSample) -> StepState {
        let step = self.step();
        let state = |progress: f32, holding: bool, need: &str, index: usize, step| StepState {
            step,
            index,
            progress,
            holding,
            need: need.to_string(),
        };
        if step == CalibrationStep::Done {
            return state(1.0, false, "", self.index, step);
        }
        let reading = if s.time_s.is_finite() {
            self.read(s)
        } else {
            Err("the sample has no valid time")
        };
        let values = match reading {
            Ok(v) => v,
            Err(need) => {
                self.hold = None;
                return state(0.0, false, need, self.index, step);
            }
        };
        let keys = [
            s.head.position,
            s.hands[0].positions[0],
            s.hands[1].positions[0],
        ];
        let restart = match &self.hold {
            None => true,
            Some((_, k0)) => k0
                .iter()
                .zip(&keys)
                .any(|(a, b)| !(a.distance(*b) <= HOLD_RADIUS_M)),
        };
        if restart {
            self.hold = Some((s.time_s, keys));
            self.sums = vec![0.0; values.len()];
            self.count = 0;
            self.hands = [Vec::new(), Vec::new()];
        }
        for (a, v) in self.sums.iter_mut().zip(&values) {
            *a += v;
        }
        self.count += 1;
        if matches!(
            step,
            CalibrationStep::StandStraight | CalibrationStep::ArmsOut
        ) {
            for side in Side::BOTH {
                let hand = &s.hands[side_index(side)];
                if usable(hand) {
                    if let Some(g) = HandGeometry::measure(hand, side) {
                        self.hands[side_index(side)].push(g);
                    }
                }
            }
        }
        let t0 = self.hold.map_or(s.time_s, |h| h.0);
        let progress = (((s.time_s - t0) as f32) / HOLD_S).clamp(0.0, 1.0);
        if progress >= 1.0 {
            let k = 1.0 / self.count.max(1) as f32;
            let mean: Vec<f32> = self.sums.iter().map(|v| v * k).collect();
            self.finish(step, &mean);
            self.index += 1;
            self.hold = None;
            return state(1.0, false, "", self.index - 1, step);
        }
        state(progress, true, "", self.index, step)
    }

    fn finish(&mut self, step: CalibrationStep, v: &[f32]) {
        let p = preset();
        let r = &mut self.result;
        for side in 0..2 {
            if let Some(g) = HandGeometry::mean(&self.hands[side]) {
                r.hands[side] = Some(g);
            }
        }
        match step {
            CalibrationStep::StandStraight => {
                let rh = p.head_height_m / p.height_m;
                let k = r.height_m;
                r.eye_height_m = v[0];
                r.height_m = v[0] / (1.0 - 0.48 * rh);
                r.sacrum_height_m = r.height_m * p.hips_y_m() / p.height_m;
                // Sizes not measured yet follow the stature.
                let s = r.height_m / k;
                r.wrist_span_m *= s;
                r.arm_span_m *= s;
                r.shoulder_width_m *= s;
                r.chest_depth_m *= s;
                r.waist_depth_m *= s;
                r.hip_width_m *= s;
                r.forearm_radius_m *= s;
            }
            CalibrationStep::ArmsOut => {
                r.wrist_span_m = v[0];
                r.shoulder_width_m = v[0] * p.shoulder_width_m / wrist_span(&p);
                let hand = |g: &Option<HandGeometry>| {
                    g.map(|g| g.palm_length() + g.digit_length(Digit::Middle))
                };
                let hl = match (hand(&r.hands[0]), hand(&r.hands[1])) {
                    (Some(a), Some(b)) => 0.5 * (a + b),
                    (Some(a), None) | (None, Some(a)) => a,
                    _ => (p.palm_length_m + p.finger_length_m[2]) * r.height_m / p.height_m,
                };
                r.arm_span_m = v[0] + 2.0 * hl;
            }
            CalibrationStep::PalmOnChest => r.chest_depth_m = v[0],
            CalibrationStep::PalmOnBelly => r.waist_depth_m = v[0],
            CalibrationStep::HandsOnHips => r.hip_width_m = v[0],
            CalibrationStep::HandOnForearm => r.forearm_radius_m = v[0],
            CalibrationStep::FingertipToFingertip => r.radius_scale = v[0],
            CalibrationStep::Done => {}
        }
    }
}

//! The page's side of the remote view, in pure Rust: a performer page
//! encodes each solved frame as a [wire frame](crate::remote) (and, once per
//! connection, a hello carrying the performer's skeleton and calibration); a
//! viewer page decodes what arrives into a [`JitterBuffer`] and feeds the
//! played-out performer pose into the same solve path as a take, so each
//! viewer retargets onto the avatar it chose.
//!
//! Clocks: every `*_ms` argument is the page's monotonic clock
//! (`performance.now()`), and `unix_from_clock_ms` is what to add to it for
//! milliseconds since the Unix epoch (`performance.timeOrigin`). The
//! performer's stream time is seconds since its first hello; its hello
//! carries the epoch of that instant, so a viewer on the same machine (or a
//! synchronised clock) reports the one-way latency.

use std::collections::VecDeque;

use serde::Serialize;

use super::{Session, TakeInfo};
use crate::calibrate::{calibration_of_body, Subject};
use crate::error::{Error, Result};
use crate::remote::stream::{JitterBuffer, JitterStats, Playout, Sender};
use crate::remote::{Frame, Hello, HelloSubject, Message, PerformerDescription};
use crate::skeleton::{HumanBone, Pose};
use crate::solve::PerformerFrame;
use crate::take::{SourceFormat, Take};

/// Latency samples kept for the median.
const LATENCY_SAMPLES: usize = 128;

/// Name of the take that stands for a remote performer on a viewer page.
pub const REMOTE_TAKE_NAME: &str = "remote performer";

/// The viewer end.
pub(super) struct Receiver {
    buffer: JitterBuffer,
    epoch_unix_ms: Option<f64>,
    frames_received: u64,
    malformed: u64,
    before_hello: u64,
    hellos: u64,
    latencies_ms: VecDeque<f64>,
    playout: Playout,
    scratch: PerformerFrame,
}

/// The remote part of the page's status (`status().remote` adds the page's
/// own fields: room, link, transport state).
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct RemoteStatus {
    /// `"performer"`, `"viewer"`, or `None` when the page does neither.
    pub role: Option<&'static str>,
    /// Frames encoded on a performer page (hellos included).
    pub frames_sent: u64,
    /// Frames given to [`Session::remote_receive`] on a viewer page.
    pub frames_received: u64,
    /// Of them, frames that did not decode (or were not for a viewer).
    pub malformed: u64,
    /// Pose frames that came before any hello (dropped).
    pub before_hello: u64,
    /// Hellos received.
    pub hellos: u64,
    /// Whether a performer hello has been received (a performer is set up).
    pub performer: bool,
    /// Median one-way latency over the last 128 frames, performer send →
    /// viewer receive, milliseconds (`None` without an epoch in the hello).
    pub latency_ms: Option<f64>,
    /// What the playout did at the last solve.
    pub playout: Playout,
    /// The jitter buffer's counters and estimates (viewer).
    pub jitter: Option<JitterStats>,
}

impl Receiver {
    fn new() -> Self {
        Self {
            buffer: JitterBuffer::new(),
            epoch_unix_ms: None,
            frames_received: 0,
            malformed: 0,
            before_hello: 0,
            hellos: 0,
            latencies_ms: VecDeque::with_capacity(LATENCY_SAMPLES),
            playout: Playout::Empty,
            scratch: PerformerFrame::tracked(
                Pose {
                    local_rotations: Vec::new(),
                    root_translation: glam::Vec3::ZERO,
                },
                0.0,
            ),
        }
    }
}

fn median(v: &VecDeque<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s: Vec<f64> = v.iter().copied().collect();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

impl Session {
    /// Makes this page a performer (if it was not) and returns the hello
    /// frame to send first on a new connection: the performer skeleton of
    /// the loaded take and its calibration (the body the page solves
    /// with), with the stream epoch. The stream clock starts at the first
    /// call (`now_ms`). Errors without a take.
    pub fn remote_hello(&mut self, now_ms: f64, unix_from_clock_ms: f64) -> Result<Vec<u8>> {
        let t = self
            .take
            .as_ref()
            .ok_or_else(|| Error::invalid("share", "load a take first"))?;
        let setup = t.encoder.setup();
        let height = crate::skeleton::rest::standing_height(&setup.skeleton, &setup.map);
        let calibration = calibration_of_body(
            Subject::Performer,
            "performer",
            &setup.skeleton,
            &setup.map,
            &setup.body,
            height,
        )?;
        let sender = self.remote_tx.get_or_insert_with(Sender::new);
        sender.start(now_ms);
        let epoch = sender.start_ms().map(|s| s + unix_from_clock_ms);
        let hello = Hello::performer_description(&PerformerDescription {
            skeleton: setup.skeleton.clone(),
            calibration,
            epoch_unix_ms: epoch,
        });
        Ok(sender.hello(&hello)?.to_vec())
    }

    /// The performer frame of the last solved pose (the take's rest pose
    /// before the first solve), stamped `now_ms` on the stream clock.
    /// Errors before [`Session::remote_hello`].
    pub fn remote_frame(&mut self, now_ms: f64) -> Result<Vec<u8>> {
        let (Some(sender), Some(frame)) = (&mut self.remote_tx, &self.frame_in) else {
            return Err(Error::invalid(
                "share",
                "call remote_hello first (and load a take)",
            ));
        };
        Ok(sender.frame(&frame.pose, frame.tracking, now_ms)?.to_vec())
    }

    /// Performer page: the pose it sent at stream time `time_s` (seconds),
    /// interpolated between the frames around it as a viewer does; `None`
    /// outside the last 512 frames or on a viewer page.
    pub fn remote_sent_pose(&self, time_s: f64) -> Option<Pose> {
        let mut out = Pose {
            local_rotations: Vec::new(),
            root_translation: glam::Vec3::ZERO,
        };
        self.remote_tx
            .as_ref()?
            .pose_at(time_s, &mut out)
            .then_some(out)
    }

    /// Viewer page: the performer pose of the last solve and the stream
    /// time it shows (seconds); `None` before the first played-out frame.
    pub fn remote_pose(&self) -> Option<(f64, &Pose)> {
        let rx = self.remote_rx.as_ref()?;
        if rx.playout == Playout::Empty {
            return None;
        }
        let f = self.frame_in.as_ref()?;
        Some((f.time_s, &f.pose))
    }

    /// Makes this page a viewer (if it was not) and takes one received
    /// message: a hello carrying a performer (installs that performer as
    /// the page's take, named [`REMOTE_TAKE_NAME`]; a new hello restarts
    /// the stream) or a performer frame (into the jitter buffer;
    /// `arrival_ms` on the page's clock). Errors — counted as malformed,
    /// the viewer keeps going — on bytes that do not decode, another hello
    /// subject, an avatar pose, or a pose with more joints than the
    /// performer.
    pub fn remote_receive(
        &mut self,
        bytes: &[u8],
        arrival_ms: f64,
        unix_from_clock_ms: f64,
    ) -> Result<()> {
        let rx = self
            .remote_rx
            .get_or_insert_with(|| Box::new(Receiver::new()));
        rx.frames_received += 1;
        let r = self.receive_inner(bytes, arrival_ms, unix_from_clock_ms);
        if r.is_err() {
            if let Some(rx) = &mut self.remote_rx {
                rx.malformed += 1;
            }
        }
        r
    }

    fn receive_inner(
        &mut self,
        bytes: &[u8],
        arrival_ms: f64,
        unix_from_clock_ms: f64,
    ) -> Result<()> {
        let frame = Frame::read(bytes)?;
        match frame.message {
            Message::Hello(h) if h.subject == HelloSubject::Performer => {
                let d = h.performer_of()?;
                self.install_remote_performer(d)?;
                let rx = self.remote_rx.as_mut().expect("made by the caller");
                rx.hellos += 1;
                Ok(())
            }
            Message::Hello(_) => Err(Error::invalid(
                "remote hello",
                "a viewer needs a hello with the performer's skeleton and calibration (subject 3)",
            )),
            Message::Avatar(_) => Err(Error::invalid(
                "remote frame",
                "avatar poses are not shown by this page (it retargets performer frames)",
            )),
            Message::Performer(f) => {
                let performer = self
                    .take
                    .as_ref()
                    .filter(|t| t.take.name == REMOTE_TAKE_NAME);
                let rx = self.remote_rx.as_mut().expect("made by the caller");
                let Some(t) = performer.filter(|_| rx.hellos > 0) else {
                    rx.before_hello += 1;
                    return Ok(());
                };
                let n = t.take.skeleton.len();
                if f.pose.local_rotations.len() > n {
                    return Err(Error::invalid(
                        "remote frame",
                        format!(
                            "{} joints, the performer has {n}",
                            f.pose.local_rotations.len()
                        ),
                    ));
                }
                rx.scratch = f;
                if rx.buffer.push(frame.seq, &rx.scratch, arrival_ms / 1000.0)
                    == crate::remote::stream::Push::Accepted
                {
                    if let Some(e) = rx.epoch_unix_ms {
                        let sent = e + rx.scratch.time_s * 1000.0;
                        if rx.latencies_ms.len() == LATENCY_SAMPLES {
                            rx.latencies_ms.pop_front();
                        }
                        rx.latencies_ms
                            .push_back(arrival_ms + unix_from_clock_ms - sent);
                    }
                }
                Ok(())
            }
        }
    }

    fn install_remote_performer(&mut self, d: PerformerDescription) -> Result<TakeInfo> {
        let cal = &d.calibration;
        let mut hints = Vec::with_capacity(cal.humanoid.len());
        for (bone, joint) in &cal.humanoid {
            let b = HumanBone::from_vrm1_name(bone).ok_or_else(|| {
                Error::invalid(
                    format!("remote hello calibration.humanoid.{bone}"),
                    "not a VRM 1.0 bone",
                )
            })?;
            if let Some(j) = d.skeleton.names.iter().position(|n| n == joint) {
                hints.push((b, j));
            }
        }
        // The hello's document is the performer's body as its sender built it.
        let opts = crate::build::BuildOptions {
            calibration: Some(cal),
            ..Default::default()
        };
        let setup = crate::build::performer(&d.skeleton, &hints, None, &opts)?.setup;
        let take = Take {
            name: REMOTE_TAKE_NAME.into(),
            format: SourceFormat::Generated,
            frames: vec![Pose::rest(&d.skeleton)],
            skeleton: d.skeleton,
            frame_time_s: 1.0 / 60.0,
            humanoid_hints: hints,
            warnings: Vec::new(),
        };
        let info = self.install_take(take, setup)?;
        let rx = self
            .remote_rx
            .get_or_insert_with(|| Box::new(Receiver::new()));
        rx.buffer.reset();
        rx.epoch_unix_ms = d.epoch_unix_ms;
        rx.playout = Playout::Empty;
        rx.latencies_ms.clear();
        Ok(info)
    }

    /// On a viewer page with a performer, fills `frame_in` from the jitter
    /// buffer at `now_ms`; `Some(false)` when there is nothing to play yet
    /// (the solve is skipped), `None` when the page is not a viewer.
    pub(super) fn remote_playout(&mut self, now_ms: f64) -> Option<bool> {
        let rx = self.remote_rx.as_mut()?;
        if rx.hellos == 0 {
            return Some(false);
        }
        let frame_in = self.frame_in.as_mut()?;
        rx.playout = rx.buffer.sample(now_ms / 1000.0, frame_in);
        Some(rx.playout != Playout::Empty)
    }

    /// The remote part of the status.
    pub fn remote_status(&self) -> RemoteStatus {
        let rx = self.remote_rx.as_deref();
        RemoteStatus {
            role: if rx.is_some() {
                Some("viewer")
            } else if self.remote_tx.is_some() {
                Some("performer")
            } else {
                None
            },
            frames_sent: self.remote_tx.as_ref().map_or(0, |s| s.sent()),
            frames_received: rx.map_or(0, |r| r.frames_received),
            malformed: rx.map_or(0, |r| r.malformed),
            before_hello: rx.map_or(0, |r| r.before_hello),
            hellos: rx.map_or(0, |r| r.hellos),
            performer: rx.is_some_and(|r| r.hellos > 0),
            latency_ms: rx.and_then(|r| median(&r.latencies_ms)),
            playout: rx.map_or(Playout::Empty, |r| r.playout),
            jitter: rx.map(|r| r.buffer.stats()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A performer session on the synthesised take, solved once.
    fn performer() -> Session {
        let mut s = Session::new();
        s.set_take(crate::web::demo::demo_take("arm-raise").unwrap())
            .unwrap();
        s.solve(&|| 0.0).unwrap();
        s
    }

    /// Largest angle between the two poses' rotations, radians, as
    /// `2·atan2(|vec(p⁻¹q)|, |w(p⁻¹q)|)` (well conditioned near 0, unlike
    /// the `acos` of the dot product).
    fn max_angle(a: &Pose, b: &Pose) -> f32 {
        a.local_rotations
            .iter()
            .zip(&b.local_rotations)
            .map(|(p, q)| {
                let r = p.conjugate() * *q;
                2.0 * r.xyz().length().atan2(r.w.abs())
            })
            .fold(0.0, f32::max)
    }

    #[test]
    fn a_viewer_plays_what_the_performer_sent() {
        let mut p = performer();
        let mut v = Session::new();
        v.load_preset_avatar("child").unwrap();
        // Performer clock 0 = Unix 1000 s; viewer clock 0 = Unix 999.5 s.
        let hello = p.remote_hello(0.0, 1_000_000.0).unwrap();
        println!(
            "performer hello (skeleton + calibration): {} bytes",
            hello.len()
        );
        v.remote_receive(&hello, 3.0, 999_500.0).unwrap();
        assert_eq!(v.take().unwrap().name, REMOTE_TAKE_NAME);
        assert!(v.remote_status().performer);
        // 40 frames at 60 Hz of the take, each arriving 12 ms after it was made.
        let fps_ms = 1000.0 / 60.0;
        for k in 0..40 {
            p.seek(k % p.frame_count()).unwrap();
            p.solve(&|| 0.0).unwrap();
            let now = k as f64 * fps_ms;
            let bytes = p.remote_frame(now).unwrap();
            // Viewer clock = performer clock + 500 ms; +12 ms in transit.
            v.remote_receive(&bytes, now + 500.0 + 12.0, 999_500.0)
                .unwrap();
        }
        let st = v.remote_status();
        assert_eq!((st.frames_received, st.malformed, st.hellos), (41, 0, 1));
        // Latency: (viewer Unix arrival) − (performer Unix send) = 12 ms.
        assert!((st.latency_ms.unwrap() - 12.0).abs() < 1e-6, "{st:?}");
        // Playout 100 ms behind frame 39: performer time 39/60 − 0.1 s.
        let now = 39.0 * fps_ms + 512.0;
        v.solve(&|| now).unwrap();
        let (t, pose) = v.remote_pose().unwrap();
        assert!((t - (39.0 / 60.0 - 0.1)).abs() < 1e-9, "{t}");
        let mut sent = p.remote_sent_pose(t).unwrap();
        // The viewer's pose matches the sent one within the quantisation
        // bound (1.6·10⁻⁴ rad, wire docs) plus float rounding of the slerp.
        let e = max_angle(pose, &sent);
        println!("viewer vs sent: worst rotation difference {e:.2e} rad");
        assert!(e < 2e-4, "{e} rad");
        assert_eq!(v.remote_status().playout, Playout::Live);
        // The viewer solved its own avatar (the child) from that pose.
        assert_eq!(v.status("none").solved_frames, 1);
        sent.local_rotations.clear();
        // A malformed frame is an error, counted; the viewer keeps going.
        assert!(v.remote_receive(&[1, 2, 3], now, 0.0).is_err());
        assert_eq!(v.remote_status().malformed, 1);
        assert_eq!(p.remote_status().role, Some("performer"));
        assert_eq!(v.remote_status().role, Some("viewer"));
    }

    #[test]
    fn frames_before_the_hello_are_dropped_and_counted() {
        let mut p = performer();
        p.remote_hello(0.0, 0.0).unwrap();
        let f = p.remote_frame(10.0).unwrap();
        let mut v = Session::new();
        v.remote_receive(&f, 0.0, 0.0).unwrap();
        assert_eq!(v.remote_status().before_hello, 1);
        assert!(v.take().is_none());
        // An avatar-description hello is refused (a viewer retargets performers).
        let h = Frame {
            seq: 0,
            message: Message::Hello(Hello::avatar(&crate::remote::AvatarDescription {
                asset: "x".into(),
                joint_names: vec![],
            })),
        }
        .to_bytes()
        .unwrap();
        assert!(v.remote_receive(&h, 0.0, 0.0).is_err());
    }

    #[test]
    fn remote_frame_needs_a_hello_first() {
        let mut p = performer();
        assert!(p.remote_frame(0.0).is_err());
        assert!(Session::new().remote_hello(0.0, 0.0).is_err());
    }
}

//! Reader and writer of the wire frames (layout in the [module docs](super)).

use glam::Vec3;

use super::quat::{self, QUAT_BYTES};
use crate::calibrate::Calibration;
use crate::error::{Error, ErrorKind, Result};
use crate::skeleton::{Pose, Skeleton};
use crate::solve::{PerformerFrame, Tracking};

/// The first two bytes of every frame.
pub const MAGIC: [u8; 2] = *b"ST";
/// The wire version this build writes and reads.
pub const WIRE_VERSION: u8 = 1;
/// Bytes of the common header.
pub const HEADER_BYTES: usize = 6;
/// Bytes of a hello frame before its JSON.
pub const HELLO_FIXED_BYTES: usize = 12;
/// Bytes of a pose frame (performer or avatar) before its rotations.
pub const POSE_FIXED_BYTES: usize = 30;
/// Largest joint count a pose frame may carry.
pub const MAX_JOINTS: usize = 1024;

/// What a frame carries (byte 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// Once per connection: what the poses that follow refer to.
    Hello = 1,
    /// A performer frame (each viewer retargets it onto its own avatar).
    Performer = 2,
    /// An already retargeted avatar pose (for viewers that do not solve).
    Avatar = 3,
}

impl Kind {
    fn from_byte(b: u8) -> Option<Kind> {
        match b {
            1 => Some(Kind::Hello),
            2 => Some(Kind::Performer),
            3 => Some(Kind::Avatar),
            _ => None,
        }
    }
}

/// What a hello frame's JSON is (byte 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum HelloSubject {
    /// A performer calibration document ([`crate::calibrate::doc`]): the
    /// performer frames that follow are poses of its skeleton.
    PerformerCalibration = 1,
    /// An [`AvatarDescription`]: the avatar poses that follow are poses of
    /// its joints.
    Avatar = 2,
    /// A [`PerformerDescription`]: the performer's skeleton and its
    /// calibration document, so a viewer that has neither (the page's
    /// remote view) can rebuild the performer and retarget it onto an
    /// avatar of its own choice.
    Performer = 3,
}

/// The JSON of a [`HelloSubject::Performer`] hello:
/// `{"skeleton": {"names", "parents", "rest_local"}, "calibration": {<calibration document>}, "epoch_unix_ms": 1.7e12}`.
#[derive(Clone, Debug, PartialEq)]
pub struct PerformerDescription {
    /// The performer skeleton (joint order of the poses that follow).
    pub skeleton: Skeleton,
    /// Its calibration (joint names equal to the skeleton's).
    pub calibration: Calibration,
    /// The sender's wall clock (milliseconds since the Unix epoch) at
    /// stream time 0, when it has one: a receiver on a synchronised clock
    /// derives the one-way latency `arrival − (epoch + time)` from it.
    pub epoch_unix_ms: Option<f64>,
}

/// The JSON of an [`HelloSubject::Avatar`] hello: which avatar the poses
/// drive and its joint order.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct AvatarDescription {
    /// The avatar asset, as a name or URL the viewer can load (e.g.
    /// `"assets/avatars/ogre.glb"`).
    pub asset: String,
    /// Joint names, in the order of the pose rotations.
    pub joint_names: Vec<String>,
}

/// A hello frame: sent once per connection before any pose, kept by the
/// relay and replayed to each new viewer first.
#[derive(Clone, Debug, PartialEq)]
pub struct Hello {
    /// What the JSON is.
    pub subject: HelloSubject,
    /// UTF-8 JSON text.
    pub json: String,
}

impl Hello {
    /// A hello carrying a performer calibration, as compact JSON (the
    /// document of [`Calibration::to_json`] without its indentation: about
    /// 40 % smaller).
    pub fn performer(calibration: &Calibration) -> Hello {
        let pretty = calibration.to_json();
        let json = serde_json::from_str::<serde_json::Value>(&pretty)
            .and_then(|v| serde_json::to_string(&v))
            .unwrap_or(pretty);
        Hello {
            subject: HelloSubject::PerformerCalibration,
            json,
        }
    }

    /// A hello carrying an avatar description.
    pub fn avatar(description: &AvatarDescription) -> Hello {
        Hello {
            subject: HelloSubject::Avatar,
            json: serde_json::to_string(description)
                .expect("strings and vectors of strings always serialise"),
        }
    }

    /// A hello carrying a performer's skeleton and calibration (compact
    /// JSON, see [`PerformerDescription`]).
    pub fn performer_description(d: &PerformerDescription) -> Hello {
        let calibration: serde_json::Value = serde_json::from_str(&d.calibration.to_json())
            .expect("the calibration document is JSON");
        let mut v = serde_json::json!({ "skeleton": d.skeleton, "calibration": calibration });
        if let Some(e) = d.epoch_unix_ms.filter(|e| e.is_finite()) {
            v["epoch_unix_ms"] = serde_json::json!(e);
        }
        Hello {
            subject: HelloSubject::Performer,
            json: serde_json::to_string(&v).expect("a JSON value always serialises"),
        }
    }

    /// The performer description of a [`HelloSubject::Performer`] hello
    /// (written by [`Hello::performer_description`]):
    /// the skeleton checked by [`Skeleton::new`], the calibration by
    /// [`Calibration::from_json`] and against the skeleton's joint names.
    /// Errors name the part (`remote hello skeleton`, `calibration.…`).
    pub fn performer_of(&self) -> Result<PerformerDescription> {
        if self.subject != HelloSubject::Performer {
            return Err(Error::invalid(
                "remote hello",
                "does not carry a performer skeleton and calibration",
            ));
        }
        let v: serde_json::Value = serde_json::from_str(&self.json)
            .map_err(|e| Error::parse("remote hello", format!("not JSON: {e}")))?;
        let sk = v
            .get("skeleton")
            .ok_or_else(|| Error::invalid("remote hello skeleton", "missing"))?;
        let sk: Skeleton = serde_json::from_value(sk.clone())
            .map_err(|e| Error::invalid("remote hello skeleton", e.to_string()))?;
        let skeleton = Skeleton::new(sk.names, sk.parents, sk.rest_local)
            .map_err(|e| Error::invalid("remote hello skeleton", e.to_string()))?;
        let cal = v
            .get("calibration")
            .ok_or_else(|| Error::invalid("remote hello calibration", "missing"))?;
        let calibration = Calibration::from_json(&cal.to_string())?;
        calibration.check_skeleton(&skeleton)?;
        let epoch_unix_ms = match v.get("epoch_unix_ms") {
            None => None,
            Some(e) => Some(e.as_f64().filter(|e| e.is_finite()).ok_or_else(|| {
                Error::invalid("remote hello epoch_unix_ms", "not a finite number")
            })?),
        };
        Ok(PerformerDescription {
            skeleton,
            calibration,
            epoch_unix_ms,
        })
    }

    /// The performer calibration (validated by [`Calibration::from_json`]).
    /// Errors when the subject is not a performer calibration.
    pub fn calibration(&self) -> Result<Calibration> {
        if self.subject != HelloSubject::PerformerCalibration {
            return Err(Error::invalid(
                "remote hello",
                "carries an avatar description, not a performer calibration",
            ));
        }
        Calibration::from_json(&self.json)
    }

    /// The avatar description. Errors when the subject differs or the JSON
    /// does not match [`AvatarDescription`].
    pub fn avatar_description(&self) -> Result<AvatarDescription> {
        if self.subject != HelloSubject::Avatar {
            return Err(Error::invalid(
                "remote hello",
                "carries a performer calibration, not an avatar description",
            ));
        }
        serde_json::from_str(&self.json)
            .map_err(|e| Error::parse("remote hello avatar description", e.to_string()))
    }
}

/// An avatar pose as sent to cheap viewers.
#[derive(Clone, Debug, PartialEq)]
pub struct AvatarFrame {
    /// Local rotations of the avatar's joints and its root translation
    /// (metres), in the joint order of the [`AvatarDescription`].
    pub pose: Pose,
    /// Timestamp, seconds (the performer frame's).
    pub time_s: f64,
}

/// The content of a frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    /// See [`Kind::Hello`].
    Hello(Hello),
    /// See [`Kind::Performer`].
    Performer(PerformerFrame),
    /// See [`Kind::Avatar`].
    Avatar(AvatarFrame),
}

/// One frame on the wire.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Sequence number; wraps from 65535 to 0 (compare with [`seq_delta`]).
    pub seq: u16,
    /// What it carries.
    pub message: Message,
}

/// What [`validate`] learnt of a well-formed frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// The frame's kind.
    pub kind: Kind,
    /// Its sequence number.
    pub seq: u16,
    /// Joint count of a pose frame, JSON bytes of a hello.
    pub count: usize,
}

/// `a − b` in sequence space: positive when `a` is newer than `b`, for
/// numbers less than 32768 apart (serial-number arithmetic, RFC 1982).
/// Identity: `seq_delta(b.wrapping_add(k), b) == k` for `0 ≤ k < 32768`.
pub fn seq_delta(a: u16, b: u16) -> i16 {
    a.wrapping_sub(b) as i16
}

impl Frame {
    /// Appends the frame's bytes to `out` (which is not cleared; on error
    /// nothing is appended). Errors (kind `Invalid`) on a non-finite time,
    /// root translation or rotation, a zero rotation, more than
    /// [`MAX_JOINTS`] joints, or JSON longer than `u32::MAX` bytes.
    pub fn write(&self, out: &mut Vec<u8>) -> Result<()> {
        let start = out.len();
        let r = self.write_inner(out);
        if r.is_err() {
            out.truncate(start);
        }
        r
    }

    /// The frame's bytes (see [`Frame::write`]).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut v = Vec::new();
        self.write(&mut v)?;
        Ok(v)
    }

    fn write_inner(&self, out: &mut Vec<u8>) -> Result<()> {
        let kind = match &self.message {
            Message::Hello(_) => Kind::Hello,
            Message::Performer(_) => Kind::Performer,
            Message::Avatar(_) => Kind::Avatar,
        };
        out.extend_from_slice(&MAGIC);
        out.push(WIRE_VERSION);
        out.push(kind as u8);
        out.extend_from_slice(&self.seq.to_le_bytes());
        match &self.message {
            Message::Hello(h) => {
                let n = u32::try_from(h.json.len())
                    .map_err(|_| Error::invalid("remote hello", "JSON over 4 GiB"))?;
                out.push(h.subject as u8);
                out.push(0);
                out.extend_from_slice(&n.to_le_bytes());
                out.extend_from_slice(h.json.as_bytes());
            }
            Message::Performer(f) => write_pose(out, &f.pose, f.time_s, f.tracking.to_bits())?,
            Message::Avatar(a) => write_pose(out, &a.pose, a.time_s, 0)?,
        }
        Ok(())
    }

    /// Reads one frame (the whole of `bytes`; see [`validate`] for the
    /// checks and errors).
    pub fn read(bytes: &[u8]) -> Result<Frame> {
        let header = validate(bytes)?;
        let message = match header.kind {
            Kind::Hello => {
                let subject = match bytes[6] {
                    1 => HelloSubject::PerformerCalibration,
                    2 => HelloSubject::Avatar,
                    _ => HelloSubject::Performer,
                };
                let json = std::str::from_utf8(&bytes[HELLO_FIXED_BYTES..])
                    .expect("validated")
                    .to_string();
                Message::Hello(Hello { subject, json })
            }
            Kind::Performer | Kind::Avatar => {
                let n = header.count;
                let mut pose = Pose {
                    local_rotations: Vec::with_capacity(n),
                    root_translation: Vec3::ZERO,
                };
                let time_s = read_pose_into(bytes, n, &mut pose)?;
                if header.kind == Kind::Performer {
                    Message::Performer(PerformerFrame {
                        pose,
                        tracking: Tracking::from_bits(bytes[14]),
                        time_s,
                    })
                } else {
                    Message::Avatar(AvatarFrame { pose, time_s })
                }
            }
        };
        Ok(Frame {
            seq: header.seq,
            message,
        })
    }
}

fn write_pose(out: &mut Vec<u8>, pose: &Pose, time_s: f64, flags: u8) -> Result<()> {
    if !time_s.is_finite() {
        return Err(Error::invalid(
            "remote pose",
            format!("time {time_s} s is not finite"),
        ));
    }
    let n = pose.local_rotations.len();
    if n > MAX_JOINTS {
        return Err(Error::invalid(
            "remote pose",
            format!("{n} joints, the wire carries at most {MAX_JOINTS}"),
        ));
    }
    if !pose.root_translation.is_finite() {
        return Err(Error::invalid(
            "remote pose",
            "root translation is not finite",
        ));
    }
    out.extend_from_slice(&time_s.to_le_bytes());
    out.push(flags);
    out.push(0);
    out.extend_from_slice(&(n as u16).to_le_bytes());
    for c in pose.root_translation.to_array() {
        out.extend_from_slice(&c.to_le_bytes());
    }
    for (j, q) in pose.local_rotations.iter().enumerate() {
        let b = quat::encode(*q)
            .map_err(|e| Error::invalid(format!("remote pose joint {j}"), e.message))?;
        out.extend_from_slice(&b);
    }
    Ok(())
}

fn f32_at(bytes: &[u8], off: usize) -> f32 {
    f32::from_le_bytes(bytes[off..off + 4].try_into().expect("4 bytes"))
}

/// Decodes the rotations and root of a validated pose frame into `pose`
/// (reusing its buffer); returns the time, seconds.
fn read_pose_into(bytes: &[u8], n: usize, pose: &mut Pose) -> Result<f64> {
    pose.local_rotations.clear();
    for j in 0..n {
        let off = POSE_FIXED_BYTES + j * QUAT_BYTES;
        let q = quat::decode(bytes[off..off + QUAT_BYTES].try_into().expect("6 bytes"))
            .map_err(|e| at(off, format!("rotation {j}: {}", e.message)))?;
        pose.local_rotations.push(q);
    }
    pose.root_translation = Vec3::new(f32_at(bytes, 18), f32_at(bytes, 22), f32_at(bytes, 26));
    Ok(f64::from_le_bytes(
        bytes[6..14].try_into().expect("8 bytes"),
    ))
}

/// The tracking bits of a validated performer frame (byte 14); all
/// tracked for a frame too short to have them.
pub fn tracking_of_frame(bytes: &[u8]) -> Tracking {
    bytes
        .get(14)
        .map_or(Tracking::ALL, |&b| Tracking::from_bits(b))
}

/// Decodes a pose frame (performer or avatar) into `pose` without
/// allocating once its buffer has grown; returns the header and the time,
/// seconds. Errors as [`validate`], and on a hello frame.
pub fn read_pose(bytes: &[u8], pose: &mut Pose) -> Result<(Header, f64)> {
    let h = validate(bytes)?;
    if h.kind == Kind::Hello {
        return Err(at(3, "a hello frame, not a pose"));
    }
    let t = read_pose_into(bytes, h.count, pose)?;
    Ok((h, t))
}

fn at(offset: usize, message: impl Into<String>) -> Error {
    Error::parse(format!("remote frame byte {offset}"), message)
}

/// Checks a whole frame without allocating: the header (length, magic,
/// version, kind), then per kind every count against the size, reserved
/// bytes, finiteness of time and root, each rotation's code, and UTF-8 of a
/// hello's JSON. Errors are kind `Parse` (kind `Unsupported` for another
/// wire version) with the context `remote frame byte N` naming where.
pub fn validate(bytes: &[u8]) -> Result<Header> {
    if bytes.len() < HEADER_BYTES {
        return Err(at(
            bytes.len(),
            format!(
                "truncated: {} bytes, the header is {HEADER_BYTES}",
                bytes.len()
            ),
        ));
    }
    if bytes[0..2] != MAGIC {
        return Err(at(0, format!("magic {:02x?} is not \"ST\"", &bytes[0..2])));
    }
    if bytes[2] != WIRE_VERSION {
        return Err(Error::new(
            ErrorKind::Unsupported,
            "remote frame byte 2",
            format!(
                "wire version {} (this selftouch reads version {WIRE_VERSION})",
                bytes[2]
            ),
        ));
    }
    let kind = Kind::from_byte(bytes[3]).ok_or_else(|| {
        at(
            3,
            format!(
                "unknown frame kind {} (1 hello, 2 performer, 3 avatar)",
                bytes[3]
            ),
        )
    })?;
    let seq = u16::from_le_bytes([bytes[4], bytes[5]]);
    let count = match kind {
        Kind::Hello => validate_hello(bytes)?,
        Kind::Performer | Kind::Avatar => validate_pose(bytes, kind)?,
    };
    Ok(Header { kind, seq, count })
}

fn validate_hello(bytes: &[u8]) -> Result<usize> {
    if bytes.len() < HELLO_FIXED_BYTES {
        return Err(at(
            bytes.len(),
            format!(
                "truncated hello: {} bytes, at least {HELLO_FIXED_BYTES}",
                bytes.len()
            ),
        ));
    }
    if !matches!(bytes[6], 1..=3) {
        return Err(at(
            6,
            format!(
                "unknown hello subject {} (1 performer calibration, 2 avatar, 3 performer)",
                bytes[6]
            ),
        ));
    }
    if bytes[7] != 0 {
        return Err(at(7, "reserved byte is not 0"));
    }
    let n = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")) as usize;
    let have = bytes.len() - HELLO_FIXED_BYTES;
    if n != have {
        return Err(at(8, format!("JSON length {n} but {have} bytes follow")));
    }
    if let Err(e) = std::str::from_utf8(&bytes[HELLO_FIXED_BYTES..]) {
        return Err(at(HELLO_FIXED_BYTES + e.valid_up_to(), "JSON is not UTF-8"));
    }
    Ok(n)
}

fn validate_pose(bytes: &[u8], kind: Kind) -> Result<usize> {
    if bytes.len() < POSE_FIXED_BYTES {
        return Err(at(
            bytes.len(),
            format!(
                "truncated pose: {} bytes, at least {POSE_FIXED_BYTES}",
                bytes.len()
            ),
        ));
    }
    let time_s = f64::from_le_bytes(bytes[6..14].try_into().expect("8 bytes"));
    if !time_s.is_finite() {
        return Err(at(6, format!("time {time_s} is not finite")));
    }
    let flags = bytes[14];
    if kind == Kind::Performer && flags & 0x80 != 0 {
        return Err(at(14, "tracking bit 7 is reserved and set"));
    }
    if kind == Kind::Avatar && flags != 0 {
        return Err(at(
            14,
            "avatar poses carry no tracking flags (byte must be 0)",
        ));
    }
    if bytes[15] != 0 {
        return Err(at(15, "reserved byte is not 0"));
    }
    let n = u16::from_le_bytes([bytes[16], bytes[17]]) as usize;
    if n > MAX_JOINTS {
        return Err(at(16, format!("{n} joints, at most {MAX_JOINTS}")));
    }
    let need = POSE_FIXED_BYTES + n * QUAT_BYTES;
    if bytes.len() != need {
        return Err(at(
            16,
            format!(
                "{n} joints need {need} bytes, the frame has {}",
                bytes.len()
            ),
        ));
    }
    for (i, off) in [18, 22, 26].into_iter().enumerate() {
        let v = f32_at(bytes, off);
        if !v.is_finite() {
            return Err(at(
                off,
                format!("root translation {} is {v}", ["x", "y", "z"][i]),
            ));
        }
    }
    for j in 0..n {
        let off = POSE_FIXED_BYTES + j * QUAT_BYTES;
        quat::decode(bytes[off..off + QUAT_BYTES].try_into().expect("6 bytes"))
            .map_err(|e| at(off, format!("rotation {j}: {}", e.message)))?;
    }
    Ok(n)
}

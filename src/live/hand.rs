//! Hands from `XRHand` joints: the hand frame, the measured hand geometry
//! (for calibration and the performer skeleton), and every finger bone's
//! world rotation.
//!
//! # The mapping
//! - **Hand frame** (from positions only, so it also works on recordings
//!   that kept no orientations): `dir` = wrist → middle-finger knuckle
//!   (`middle-finger-phalanx-proximal`), `dorsal` = the palm plane's normal
//!   out of the back of the hand, `side · (index knuckle − wrist) ×
//!   (pinky knuckle − wrist)` orthogonalised against `dir` (`side` = +1
//!   left, −1 right; the sign makes it point dorsally on both hands).
//!   The spec's wrist orientation (−Z along the hand, +Y dorsal) agrees
//!   with it within the palm's arching (tested on the emulator's poses).
//! - **Hand bone**: its rest frame (rest direction `side·X`-like, rest
//!   dorsal) is carried onto (`dir`, `dorsal`).
//! - **Phalanges**: each VRM finger bone starts at an XR joint
//!   ([`super::xr::bone_start_joint`]) and points at the next one. Its world
//!   rotation is the parent's posed rotation composed with the bone's rest
//!   local rotation, then swung by the shortest arc from where that puts
//!   the bone's rest direction onto the measured direction. Phalanges do
//!   not twist about their own axis, so swing-only is anatomically right
//!   and needs no per-runtime joint-axis convention; this is the rest-pose
//!   normalisation of `src/skeleton/rest.rs` in miniature (rest direction →
//!   measured direction in the parent's posed frame).
//!
//! The phalanx lengths come from the performer skeleton; with the
//! skeleton's hands built from the same person's [`HandGeometry`] the
//! fingertips after FK land where the runtime put them.

use glam::{Quat, Vec3};

use super::xr::{bone_start_joint, digit_tip, XrHand, HAND_JOINT_COUNT, WRIST};
use crate::geometry::{rotation_between, rotation_from_frames, try_unit};
use crate::skeleton::{Digit, Side};

/// XR joint of the middle finger's knuckle.
pub const MIDDLE_KNUCKLE: usize = 11;
/// XR joint of the index finger's knuckle.
pub const INDEX_KNUCKLE: usize = 6;
/// XR joint of the pinky's knuckle.
pub const PINKY_KNUCKLE: usize = 21;

/// An orthonormal hand frame in the reference space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandFrame {
    /// Wrist position, metres.
    pub origin: Vec3,
    /// Unit, wrist → middle knuckle.
    pub dir: Vec3,
    /// Unit, out of the back of the hand, ⟂ `dir`.
    pub dorsal: Vec3,
}

impl HandFrame {
    /// The third axis `dir × dorsal`.
    pub fn third(&self) -> Vec3 {
        self.dir.cross(self.dorsal)
    }

    /// `p` (reference space) in this frame's (dir, dorsal, third) coordinates.
    pub fn to_local(&self, p: Vec3) -> Vec3 {
        let d = p - self.origin;
        Vec3::new(d.dot(self.dir), d.dot(self.dorsal), d.dot(self.third()))
    }

    /// Inverse of [`HandFrame::to_local`].
    pub fn to_space(&self, l: Vec3) -> Vec3 {
        self.origin + l.x * self.dir + l.y * self.dorsal + l.z * self.third()
    }

    /// The rotation taking `other`'s axes onto this frame's.
    pub fn rotation_from(&self, other: &HandFrame) -> Quat {
        rotation_from_frames(other.dir, other.dorsal, self.dir, self.dorsal)
    }
}

/// The hand frame of joint positions `p` (spec order) of a hand on `side`;
/// `None` when the wrist and knuckles are degenerate (coincident or
/// collinear).
pub fn hand_frame(p: &[Vec3; HAND_JOINT_COUNT], side: Side) -> Option<HandFrame> {
    let w = p[WRIST];
    let dir = try_unit(p[MIDDLE_KNUCKLE] - w)?;
    let n = side.sign() * (p[INDEX_KNUCKLE] - w).cross(p[PINKY_KNUCKLE] - w);
    let dorsal = try_unit(n - dir * n.dot(dir))?;
    Some(HandFrame {
        origin: w,
        dir,
        dorsal,
    })
}

/// A person's hand measured from one `XRHand` sample: every joint in the
/// hand frame, the phalanx lengths and the joint radii.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HandGeometry {
    /// Joint positions in hand-frame coordinates (x along `dir`, y dorsal,
    /// z = `dir × dorsal`), metres; the wrist at the origin.
    pub joints_hs: [Vec3; HAND_JOINT_COUNT],
    /// Per digit (thumb first) the lengths of its three VRM bones, metres
    /// (thumb: metacarpal, proximal, distal; fingers: proximal,
    /// intermediate, distal — each to the next XR joint, the last to the tip).
    pub lengths_m: [[f32; 3]; 5],
    /// Joint radii, metres (spec order).
    pub radii_m: [f32; HAND_JOINT_COUNT],
}

impl HandGeometry {
    /// Measures `hand` (on `side`). `None` when the hand frame is degenerate
    /// or a value is not finite.
    pub fn measure(hand: &XrHand, side: Side) -> Option<HandGeometry> {
        let p = &hand.positions;
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        let f = hand_frame(p, side)?;
        let joints_hs = std::array::from_fn(|i| f.to_local(p[i]));
        let lengths_m = std::array::from_fn(|d| {
            let digit = Digit::ALL[d];
            std::array::from_fn(|s| {
                let a = bone_start_joint(digit, s);
                let b = if s == 2 { digit_tip(digit) } else { a + 1 };
                p[a].distance(p[b])
            })
        });
        let radii_m = hand
            .radii
            .map(|r| if r.is_finite() { r.max(0.0) } else { 0.0 });
        Some(HandGeometry {
            joints_hs,
            lengths_m,
            radii_m,
        })
    }

    /// Digit length, metres: the sum of its three bone lengths (thumb from
    /// the CMC joint, fingers from the knuckle, to the tip).
    pub fn digit_length(&self, digit: Digit) -> f32 {
        self.lengths_m[digit.index()].iter().sum()
    }

    /// Palm length: wrist to the middle knuckle, metres.
    pub fn palm_length(&self) -> f32 {
        self.joints_hs[MIDDLE_KNUCKLE].length()
    }

    /// Palm width: index to pinky knuckle, metres.
    pub fn palm_width(&self) -> f32 {
        self.joints_hs[INDEX_KNUCKLE].distance(self.joints_hs[PINKY_KNUCKLE])
    }

    /// The same hand on the other side: hand-frame coordinates with the
    /// third axis negated (a reflection turns `dir × dorsal` around while
    /// `dir` and `dorsal` follow it).
    pub fn mirrored(&self) -> HandGeometry {
        let mut g = *self;
        for p in g.joints_hs.iter_mut() {
            p.z = -p.z;
        }
        g
    }

    /// Mean of many measurements (the calibration holds still for a second
    /// and averages); `None` for an empty slice.
    pub fn mean(all: &[HandGeometry]) -> Option<HandGeometry> {
        let n = all.len();
        if n == 0 {
            return None;
        }
        let k = 1.0 / n as f32;
        let mut out = HandGeometry {
            joints_hs: [Vec3::ZERO; HAND_JOINT_COUNT],
            lengths_m: [[0.0; 3]; 5],
            radii_m: [0.0; HAND_JOINT_COUNT],
        };
        for g in all {
            for i in 0..HAND_JOINT_COUNT {
                out.joints_hs[i] += g.joints_hs[i] * k;
                out.radii_m[i] += g.radii_m[i] * k;
            }
            for d in 0..5 {
                for s in 0..3 {
                    out.lengths_m[d][s] += g.lengths_m[d][s] * k;
                }
            }
        }
        Some(out)
    }
}

/// Rest data of one finger bone of the performer skeleton.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerBoneRest {
    /// Skeleton joint.
    pub joint: usize,
    /// Rest local rotation (`parent_from_joint`).
    pub rest_local: Quat,
    /// Rest direction of the bone in its own joint frame (unit).
    pub dir_ls: Vec3,
    /// Bone length, metres (to the next joint; the distal bone to the tip).
    pub length_m: f32,
}

/// World rotations of the three bones of one digit, given the posed world
/// rotation of the hand (`hand_ws`) and the XR joint positions `p`.
/// Writes `out[s]` for each bone `s` (`bones[s]`). A degenerate measured
/// direction (coincident joints) keeps the bone's rest orientation relative
/// to its parent. Never NaN for finite inputs.
pub fn digit_world_rotations(
    hand_ws: Quat,
    digit: Digit,
    bones: &[FingerBoneRest; 3],
    p: &[Vec3; HAND_JOINT_COUNT],
    out: &mut [Quat; 3],
) {
    let mut parent = hand_ws;
    for s in 0..3 {
        let a = bone_start_joint(digit, s);
        let b = if s == 2 { digit_tip(digit) } else { a + 1 };
        let unposed = (parent * bones[s].rest_local).normalize();
        let current = unposed * bones[s].dir_ls;
        let w = match try_unit(p[b] - p[a]) {
            Some(m) => (rotation_between(current, m) * unposed).normalize(),
            None => unposed,
        };
        out[s] = w;
        parent = w;
    }
}

/// The flexion of one digit, radians: the sum over its three bones of the
/// angle between each bone and its parent direction (the hand's `dir` for
/// the first bone). 0 for a straight digit in line with the palm.
pub fn digit_flexion(p: &[Vec3; HAND_JOINT_COUNT], digit: Digit, frame: &HandFrame) -> f32 {
    let mut prev = frame.dir;
    let mut total = 0.0;
    for s in 0..3 {
        let a = bone_start_joint(digit, s);
        let b = if s == 2 { digit_tip(digit) } else { a + 1 };
        if let Some(d) = try_unit(p[b] - p[a]) {
            if digit != Digit::Thumb || s > 0 {
                total += prev.dot(d).clamp(-1.0, 1.0).acos();
            }
            prev = d;
        }
    }
    total
}

//! One sample of WebXR input: headset pose, controller grips and the 25
//! joints of each `XRHand`, in the session's `local-floor` reference space
//! (metres, +Y up, the floor at y = 0; the viewer initially looks along −Z).
//!
//! Joint order and naming follow the WebXR Hand Input Module – Level 1
//! (W3C, <https://www.w3.org/TR/webxr-hand-input-1/>, `enum XRHandJoint`):
//! the wrist, then per digit (thumb, index, middle, ring, pinky) its joints
//! from the palm outwards and its tip; the thumb has no intermediate
//! phalanx, so it has four entries and every finger five. Per the same
//! spec ("Skeleton Joints") each joint's −Z axis points along its bone
//! towards the tip and its −Y axis out of the palm, perpendicular to the
//! skin (so +Y points out of the back of the hand); `XRJointPose.radius`
//! is the distance from the joint to the skin.

use glam::{Quat, Vec3};

use crate::skeleton::{Digit, Side};

/// Number of joints of an `XRHand`.
pub const HAND_JOINT_COUNT: usize = 25;

/// The `XRHandJoint` names, in the order of the spec's enum.
pub const HAND_JOINT_NAMES: [&str; HAND_JOINT_COUNT] = [
    "wrist",
    "thumb-metacarpal",
    "thumb-phalanx-proximal",
    "thumb-phalanx-distal",
    "thumb-tip",
    "index-finger-metacarpal",
    "index-finger-phalanx-proximal",
    "index-finger-phalanx-intermediate",
    "index-finger-phalanx-distal",
    "index-finger-tip",
    "middle-finger-metacarpal",
    "middle-finger-phalanx-proximal",
    "middle-finger-phalanx-intermediate",
    "middle-finger-phalanx-distal",
    "middle-finger-tip",
    "ring-finger-metacarpal",
    "ring-finger-phalanx-proximal",
    "ring-finger-phalanx-intermediate",
    "ring-finger-phalanx-distal",
    "ring-finger-tip",
    "pinky-finger-metacarpal",
    "pinky-finger-phalanx-proximal",
    "pinky-finger-phalanx-intermediate",
    "pinky-finger-phalanx-distal",
    "pinky-finger-tip",
];

/// Index of the `wrist` joint.
pub const WRIST: usize = 0;

/// Index in [`HAND_JOINT_NAMES`] of the first joint of `digit` (the thumb's
/// `thumb-metacarpal`, the fingers' `*-metacarpal`).
pub fn digit_base(digit: Digit) -> usize {
    match digit {
        Digit::Thumb => 1,
        d => 5 + 5 * (d.index() - 1),
    }
}

/// Index of the tip joint of `digit`.
pub fn digit_tip(digit: Digit) -> usize {
    match digit {
        Digit::Thumb => 4,
        d => digit_base(d) + 4,
    }
}

/// The XR joint at which the VRM finger bone `segment` (0..3, as in
/// [`crate::skeleton::HumanBone::finger_bone`]) of `digit` starts. VRM's
/// `thumbMetacarpal` is XR's `thumb-metacarpal` (the CMC joint); a finger's
/// `*Proximal` is XR's `*-phalanx-proximal` (the knuckle: XR's finger
/// metacarpal joints lie inside the palm and have no VRM bone). The bone
/// runs to the next XR joint.
pub fn bone_start_joint(digit: Digit, segment: usize) -> usize {
    debug_assert!(segment < 3);
    match digit {
        Digit::Thumb => 1 + segment,
        d => digit_base(d) + 1 + segment,
    }
}

/// A rigid pose in the reference space: position (metres) and orientation
/// (unit quaternion, `space_from_local`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct XrPose {
    /// Position, metres.
    pub position: Vec3,
    /// Orientation.
    pub orientation: Quat,
}

impl XrPose {
    /// The identity pose at the origin.
    pub const IDENTITY: XrPose = XrPose {
        position: Vec3::ZERO,
        orientation: Quat::IDENTITY,
    };

    /// Whether the position is finite and the orientation finite and of
    /// unit length within 1e-2 (runtimes hand out float32 quaternions).
    pub fn is_valid(&self) -> bool {
        self.position.is_finite()
            && self.orientation.is_finite()
            && (self.orientation.length_squared() - 1.0).abs() < 2e-2
    }
}

/// One hand as the runtime reports it on one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct XrHand {
    /// Whether the runtime returned poses for every joint this frame
    /// (`getJointPose` non-null for all 25).
    pub tracked: bool,
    /// Joint positions, metres, in spec order.
    pub positions: [Vec3; HAND_JOINT_COUNT],
    /// Joint orientations, in spec order (see the module docs for the axes).
    pub orientations: [Quat; HAND_JOINT_COUNT],
    /// Joint radii (`XRJointPose.radius`), metres.
    pub radii: [f32; HAND_JOINT_COUNT],
}

impl XrHand {
    /// An untracked hand (all zeros, identity orientations).
    pub fn untracked() -> Self {
        Self {
            tracked: false,
            positions: [Vec3::ZERO; HAND_JOINT_COUNT],
            orientations: [Quat::IDENTITY; HAND_JOINT_COUNT],
            radii: [0.0; HAND_JOINT_COUNT],
        }
    }
}

/// One frame of XR input.
#[derive(Clone, Debug, PartialEq)]
pub struct XrSample {
    /// Frame time, seconds (the `XRFrame`'s predicted display time / 1000).
    pub time_s: f64,
    /// Headset (viewer) pose: between the eyes, −Z forward, +Y up.
    pub head: XrPose,
    /// Whether the viewer pose is tracked (not emulated position).
    pub head_tracked: bool,
    /// Controller grip poses, left then right (`gripSpace`); `None` when
    /// that controller is absent or untracked.
    pub grips: [Option<XrPose>; 2],
    /// Controller buttons, left then right: `(trigger, squeeze)` values
    /// 0..1 (`gamepad.buttons[0]` and `[1]` of the `xr-standard` mapping);
    /// 0 when absent. They close the fingers of a hand driven by a grip.
    pub buttons: [[f32; 2]; 2],
    /// Hands, left then right.
    pub hands: [XrHand; 2],
}

impl XrSample {
    /// A sample with the head at `head` and nothing else tracked.
    pub fn head_only(time_s: f64, head: XrPose) -> Self {
        Self {
            time_s,
            head,
            head_tracked: true,
            grips: [None, None],
            buttons: [[0.0; 2]; 2],
            hands: [XrHand::untracked(), XrHand::untracked()],
        }
    }
}

/// Index 0 for left, 1 for right (the order of per-hand arrays).
pub fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// Why a part of a sample was not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartStatus {
    /// Used as given.
    Ok,
    /// The runtime reported it untracked (or absent).
    Untracked,
    /// It held a non-finite or non-unit value: rejected for this frame and
    /// treated as untracked.
    Rejected,
}

/// Checks a hand: [`PartStatus::Ok`] when tracked with finite positions,
/// finite non-negative radii and unit orientations; orientations that are
/// finite but not unit are accepted only when they normalise (length > 0.5).
pub fn hand_status(hand: &XrHand) -> PartStatus {
    if !hand.tracked {
        return PartStatus::Untracked;
    }
    let pos_ok = hand.positions.iter().all(|p| p.is_finite());
    let rad_ok = hand.radii.iter().all(|r| r.is_finite() && *r >= 0.0);
    let rot_ok = hand
        .orientations
        .iter()
        .all(|q| q.is_finite() && q.length_squared() > 0.25);
    if pos_ok && rad_ok && rot_ok {
        PartStatus::Ok
    } else {
        PartStatus::Rejected
    }
}

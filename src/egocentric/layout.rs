//! The fixed layout of the coarse body surface (paper §3.2.1): the 65 surface elements, the 39 anchors
//! their triangles are built from, the 28 target points, own-chain exclusion
//! (§3.2.2.1) and the two weight sets (§3.2.2.2).
//!
//! Every index here is **stable**: element `i`, anchor `k` and target `j`
//! mean the same body place for every body model (performer or avatar), and
//! per-frame arrays ([`super::EgoFrame`]) are indexed in this *layout* space.
//! A body that lacks a digit simply has those entries absent.
//!
//! # Elements (`0..65`)
//! | ids | what |
//! |-----|------|
//! | 0‥8 | trunk front, band `k` (levels F`k`→F`k+1`) = triangles `2k`, `2k+1` |
//! | 8‥14 | trunk back, band `k` (levels B`k`→B`k+1`) = triangles `8+2k`, `9+2k` |
//! | 14‥18 | face: top (forehead/eyes), left cheek, right cheek, bottom (mouth/chin) |
//! | 18, 19 / 20, 21 | left / right palm |
//! | 22, 23 / 24, 25 | left / right sole |
//! | 26‥34 | capsules: L upper arm, L forearm, R upper arm, R forearm, L thigh, L shin, R thigh, R shin |
//! | 34‥64 | finger capsules: `34 + 15·side + 3·digit + segment` (left first, thumb→little, palm→tip) |
//! | 64 | head sphere |
//!
//! # Targets (`0..28`)
//! | ids | what |
//! |-----|------|
//! | 0‥3 / 3‥6 | left / right palm: palm heel, index MCP, little MCP (palm side) |
//! | 6 / 7 | left / right dorsum (back of the hand, centre) |
//! | 8‥11 / 11‥14 | left / right sole: heel, ball inner (1st MT), ball outer (5th MT) |
//! | 14, 15 | left / right elbow (joint centre) |
//! | 16, 17 | left / right knee (joint centre) |
//! | 18‥28 | fingertip pads: `18 + 5·side + digit` |
//!
//! Targets `0..18` are body-level ([`WeightSet::Body`]), `18..28` fingertips
//! ([`WeightSet::Full`]).

use crate::skeleton::{Digit, HumanBone, Side};
use crate::surface::ElementKind;

/// Number of surface elements of a five-digit body.
pub const ELEMENT_COUNT: usize = 65;
/// Number of triangles (trunk 14, face 4, palms 4, soles 4).
pub const TRIANGLE_COUNT: usize = 26;
/// Number of capsules (limbs 8, fingers 30).
pub const CAPSULE_COUNT: usize = 38;
/// Layout id of the first capsule.
pub const CAPSULE_BASE: usize = 26;
/// Layout id of the first finger capsule.
pub const FINGER_CAPSULE_BASE: usize = 34;
/// Layout id of the head sphere.
pub const HEAD: usize = 64;
/// Number of target points of a five-digit body.
pub const TARGET_COUNT: usize = 28;
/// Number of body-level targets (palm, dorsum, sole, elbow, knee).
pub const BODY_TARGET_COUNT: usize = 18;
/// Layout id of the first fingertip target.
pub const FINGERTIP_BASE: usize = 18;
/// Number of triangle anchors.
pub const ANCHOR_COUNT: usize = 39;
/// Number of trunk anchors (front levels F0–F4 and back levels B0–B3, left
/// and right): ids `0..18`.
pub const ANCHOR_COUNT_TRUNK: usize = 18;

/// Layout id of a trunk front triangle: band `band` (0..4), half `half` (0..2).
pub const fn trunk_front(band: usize, half: usize) -> usize {
    2 * band + half
}
/// Layout id of a trunk back triangle: band `band` (0..3), half `half` (0..2).
pub const fn trunk_back(band: usize, half: usize) -> usize {
    8 + 2 * band + half
}
/// Face triangles, in layout order: top, left cheek, right cheek, bottom.
pub const FACE: [usize; 4] = [14, 15, 16, 17];
/// The two palm triangles of `side`.
pub const fn palm(side: Side) -> [usize; 2] {
    let b = 18 + 2 * side_index(side);
    [b, b + 1]
}
/// The two sole triangles of `side`.
pub const fn sole(side: Side) -> [usize; 2] {
    let b = 22 + 2 * side_index(side);
    [b, b + 1]
}
/// Upper-arm capsule of `side`.
pub const fn upper_arm(side: Side) -> usize {
    26 + 2 * side_index(side)
}
/// Forearm capsule of `side`.
pub const fn forearm(side: Side) -> usize {
    27 + 2 * side_index(side)
}
/// Thigh capsule of `side`.
pub const fn thigh(side: Side) -> usize {
    30 + 2 * side_index(side)
}
/// Shin capsule of `side`.
pub const fn shin(side: Side) -> usize {
    31 + 2 * side_index(side)
}
/// Finger capsule of `side`, `digit`, `segment` (0..3, palm first; for the
/// thumb: metacarpal, proximal, distal).
pub const fn finger_capsule(side: Side, digit: Digit, segment: usize) -> usize {
    FINGER_CAPSULE_BASE + 15 * side_index(side) + 3 * (digit as usize) + segment
}
/// Fingertip target of `side`, `digit`.
pub const fn fingertip(side: Side, digit: Digit) -> usize {
    FINGERTIP_BASE + 5 * side_index(side) + digit as usize
}
/// The three palm targets of `side`: palm heel, index MCP, little MCP.
pub const fn palm_targets(side: Side) -> [usize; 3] {
    let b = 3 * side_index(side);
    [b, b + 1, b + 2]
}
/// The dorsum target of `side`.
pub const fn dorsum_target(side: Side) -> usize {
    6 + side_index(side)
}
/// The three sole targets of `side`: heel, ball inner, ball outer.
pub const fn sole_targets(side: Side) -> [usize; 3] {
    let b = 8 + 3 * side_index(side);
    [b, b + 1, b + 2]
}
/// Elbow target of `side`.
pub const fn elbow_target(side: Side) -> usize {
    14 + side_index(side)
}
/// Knee target of `side`.
pub const fn knee_target(side: Side) -> usize {
    16 + side_index(side)
}

/// 0 for left, 1 for right.
pub const fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}
const SIDES: [Side; 2] = [Side::Left, Side::Right];
const DIGITS: [Digit; 5] = [
    Digit::Thumb,
    Digit::Index,
    Digit::Middle,
    Digit::Ring,
    Digit::Little,
];

/// Which part of the body an element covers (what own-chain exclusion looks at).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyPart {
    /// Trunk front grid.
    TrunkFront,
    /// Trunk back grid.
    TrunkBack,
    /// Face.
    Face,
    /// Palm of a hand.
    Palm(Side),
    /// Sole of a foot.
    Sole(Side),
    /// Upper arm.
    UpperArm(Side),
    /// Forearm.
    Forearm(Side),
    /// Thigh.
    Thigh(Side),
    /// Shin.
    Shin(Side),
    /// A finger segment: side, digit, segment (0..3, palm first).
    Finger(Side, Digit, u8),
    /// The head sphere.
    Head,
}

/// One row of the element table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ElementInfo {
    /// Semantic name (snake case, stable).
    pub name: &'static str,
    /// Primitive kind.
    pub kind: ElementKind,
    /// Body part (side, digit).
    pub part: BodyPart,
    /// For capsules and the sphere, the bone it is attached to; for
    /// triangles `None` (each anchor names its bone, see [`ANCHORS`]).
    pub bone: Option<HumanBone>,
    /// For triangles, the three anchors (ids into [`ANCHORS`]) in nominal
    /// order; the body model may swap the last two to make the winding
    /// outward.
    pub anchors: [u8; 3],
}

/// Kind of a target point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetKind {
    /// Palm-side point of a hand (the hand's rigid-body fit).
    Palm,
    /// Back of the hand (joins the hand's rigid-body fit, not the fingertip set).
    Dorsum,
    /// Sole point of a foot.
    Sole,
    /// Elbow joint centre.
    Elbow,
    /// Knee joint centre.
    Knee,
    /// Pad of a distal finger segment, at its tip.
    Fingertip,
}

/// The limb chain a target belongs to (what it is excluded from).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chain {
    /// An arm including its hand (palm, dorsum, elbow targets).
    Arm(Side),
    /// A leg including its foot.
    Leg(Side),
    /// One finger.
    Finger(Side, Digit),
}

/// One row of the target table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TargetInfo {
    /// Semantic name (snake case, stable).
    pub name: &'static str,
    /// Kind.
    pub kind: TargetKind,
    /// Bone the target is attached to.
    pub bone: HumanBone,
    /// Chain it belongs to.
    pub chain: Chain,
}

/// Which weight set a target uses (§3.2.2.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightSet {
    /// Finger capsules get zero weight (body-level targets).
    Body,
    /// All elements count (fingertips).
    Full,
}

/// One triangle anchor: a name and the trunk/face/hand/foot bones it may be
/// attached to, preferred first (the first one the rig has is used; for the
/// trunk, see the builder's height rule).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AnchorInfo {
    /// Semantic name.
    pub name: &'static str,
    /// Candidate bones, preferred first.
    pub bones: &'static [HumanBone],
}

use HumanBone as B;

/// Anchor ids: trunk front level `k` (0..5) left/right.
pub const fn anchor_front(level: usize, side: Side) -> usize {
    2 * level + side_index(side)
}
/// Anchor ids: trunk back level `k` (0..4) left/right.
pub const fn anchor_back(level: usize, side: Side) -> usize {
    10 + 2 * level + side_index(side)
}
/// Anchor id of the nose tip (face centre).
pub const ANCHOR_NOSE: usize = 18;
/// Anchor id of a temple (eye level).
pub const fn anchor_temple(side: Side) -> usize {
    19 + side_index(side)
}
/// Anchor id of a jaw corner.
pub const fn anchor_jaw(side: Side) -> usize {
    21 + side_index(side)
}
/// Palm anchors of `side`: wrist little-side, wrist thumb-side, index MCP, little MCP.
pub const fn anchors_palm(side: Side) -> [usize; 4] {
    let b = 23 + 4 * side_index(side);
    [b, b + 1, b + 2, b + 3]
}
/// Sole anchors of `side`: heel inner, heel outer, ball inner, ball outer.
pub const fn anchors_sole(side: Side) -> [usize; 4] {
    let b = 31 + 4 * side_index(side);
    [b, b + 1, b + 2, b + 3]
}

const TRUNK_F0: &[HumanBone] = &[B::UpperChest, B::Chest, B::Spine];
const TRUNK_F1: &[HumanBone] = &[B::Chest, B::Spine];
const TRUNK_SPINE: &[HumanBone] = &[B::Spine, B::Hips];
const TRUNK_HIPS: &[HumanBone] = &[B::Hips];
const HEAD_BONES: &[HumanBone] = &[B::Head];
const LEFT_HAND: &[HumanBone] = &[B::LeftHand];
const RIGHT_HAND: &[HumanBone] = &[B::RightHand];
const LEFT_FOOT: &[HumanBone] = &[B::LeftFoot];
const RIGHT_FOOT: &[HumanBone] = &[B::RightFoot];

/// The 39 triangle anchors, in id order.
pub const ANCHORS: [AnchorInfo; ANCHOR_COUNT] = {
    const fn a(name: &'static str, bones: &'static [HumanBone]) -> AnchorInfo {
        AnchorInfo { name, bones }
    }
    [
        a("front_shoulder_left", TRUNK_F0),
        a("front_shoulder_right", TRUNK_F0),
        a("front_chest_left", TRUNK_F1),
        a("front_chest_right", TRUNK_F1),
        a("front_waist_left", TRUNK_SPINE),
        a("front_waist_right", TRUNK_SPINE),
        a("front_navel_left", TRUNK_SPINE),
        a("front_navel_right", TRUNK_SPINE),
        a("front_hip_left", TRUNK_HIPS),
        a("front_hip_right", TRUNK_HIPS),
        a("back_shoulder_blade_left", TRUNK_F0),
        a("back_shoulder_blade_right", TRUNK_F0),
        a("back_mid_left", TRUNK_SPINE),
        a("back_mid_right", TRUNK_SPINE),
        a("back_lower_left", TRUNK_HIPS),
        a("back_lower_right", TRUNK_HIPS),
        a("back_buttock_left", TRUNK_HIPS),
        a("back_buttock_right", TRUNK_HIPS),
        a("nose_tip", HEAD_BONES),
        a("temple_left", HEAD_BONES),
        a("temple_right", HEAD_BONES),
        a("jaw_corner_left", HEAD_BONES),
        a("jaw_corner_right", HEAD_BONES),
        a("left_wrist_little_side", LEFT_HAND),
        a("left_wrist_thumb_side", LEFT_HAND),
        a("left_index_mcp", LEFT_HAND),
        a("left_little_mcp", LEFT_HAND),
        a("right_wrist_little_side", RIGHT_HAND),
        a("right_wrist_thumb_side", RIGHT_HAND),
        a("right_index_mcp", RIGHT_HAND),
        a("right_little_mcp", RIGHT_HAND),
        a("left_heel_inner", LEFT_FOOT),
        a("left_heel_outer", LEFT_FOOT),
        a("left_ball_inner", LEFT_FOOT),
        a("left_ball_outer", LEFT_FOOT),
        a("right_heel_inner", RIGHT_FOOT),
        a("right_heel_outer", RIGHT_FOOT),
        a("right_ball_inner", RIGHT_FOOT),
        a("right_ball_outer", RIGHT_FOOT),
    ]
};

const ELEMENT_NAMES: [&str; ELEMENT_COUNT] = [
    "trunk_front_0a",
    "trunk_front_0b",
    "trunk_front_1a",
    "trunk_front_1b",
    "trunk_front_2a",
    "trunk_front_2b",
    "trunk_front_3a",
    "trunk_front_3b",
    "trunk_back_0a",
    "trunk_back_0b",
    "trunk_back_1a",
    "trunk_back_1b",
    "trunk_back_2a",
    "trunk_back_2b",
    "face_top",
    "face_left_cheek",
    "face_right_cheek",
    "face_bottom",
    "left_palm_a",
    "left_palm_b",
    "right_palm_a",
    "right_palm_b",
    "left_sole_a",
    "left_sole_b",
    "right_sole_a",
    "right_sole_b",
    "left_upper_arm",
    "left_forearm",
    "right_upper_arm",
    "right_forearm",
    "left_thigh",
    "left_shin",
    "right_thigh",
    "right_shin",
    "left_thumb_metacarpal",
    "left_thumb_proximal",
    "left_thumb_distal",
    "left_index_proximal",
    "left_index_intermediate",
    "left_index_distal",
    "left_middle_proximal",
    "left_middle_intermediate",
    "left_middle_distal",
    "left_ring_proximal",
    "left_ring_intermediate",
    "left_ring_distal",
    "left_little_proximal",
    "left_little_intermediate",
    "left_little_distal",
    "right_thumb_metacarpal",
    "right_thumb_proximal",
    "right_thumb_distal",
    "right_index_proximal",
    "right_index_intermediate",
    "right_index_distal",
    "right_middle_proximal",
    "right_middle_intermediate",
    "right_middle_distal",
    "right_ring_proximal",
    "right_ring_intermediate",
    "right_ring_distal",
    "right_little_proximal",
    "right_little_intermediate",
    "right_little_distal",
    "head",
];

/// The 30 finger bones in finger-capsule order (left first, thumb→little, palm→tip).
const FINGER_BONES: [HumanBone; 30] = [
    B::LeftThumbMetacarpal,
    B::LeftThumbProximal,
    B::LeftThumbDistal,
    B::LeftIndexProximal,
    B::LeftIndexIntermediate,
    B::LeftIndexDistal,
    B::LeftMiddleProximal,
    B::LeftMiddleIntermediate,
    B::LeftMiddleDistal,
    B::LeftRingProximal,
    B::LeftRingIntermediate,
    B::LeftRingDistal,
    B::LeftLittleProximal,
    B::LeftLittleIntermediate,
    B::LeftLittleDistal,
    B::RightThumbMetacarpal,
    B::RightThumbProximal,
    B::RightThumbDistal,
    B::RightIndexProximal,
    B::RightIndexIntermediate,
    B::RightIndexDistal,
    B::RightMiddleProximal,
    B::RightMiddleIntermediate,
    B::RightMiddleDistal,
    B::RightRingProximal,
    B::RightRingIntermediate,
    B::RightRingDistal,
    B::RightLittleProximal,
    B::RightLittleIntermediate,
    B::RightLittleDistal,
];

/// The finger bone of `side`, `digit`, `segment` (0..3), as a const.
pub const fn finger_bone(side: Side, digit: Digit, segment: usize) -> HumanBone {
    FINGER_BONES[15 * side_index(side) + 3 * digit as usize + segment]
}

const fn tri(name: &'static str, part: BodyPart, anchors: [usize; 3]) -> ElementInfo {
    ElementInfo {
        name,
        kind: ElementKind::Triangle,
        part,
        bone: None,
        anchors: [anchors[0] as u8, anchors[1] as u8, anchors[2] as u8],
    }
}

const fn cap(name: &'static str, part: BodyPart, bone: HumanBone) -> ElementInfo {
    ElementInfo {
        name,
        kind: ElementKind::Capsule,
        part,
        bone: Some(bone),
        anchors: [0; 3],
    }
}

const fn element_row(i: usize) -> ElementInfo {
    let name = ELEMENT_NAMES[i];
    use Side::{Left as L, Right as R};
    if i < 8 {
        // Front band k between levels k (upper) and k + 1 (lower), split along the
        // upper-left → lower-right diagonal.
        let (k, h) = (i / 2, i % 2);
        let (ul, ur, ll, lr) = (
            anchor_front(k, L),
            anchor_front(k, R),
            anchor_front(k + 1, L),
            anchor_front(k + 1, R),
        );
        return tri(
            name,
            BodyPart::TrunkFront,
            if h == 0 { [ur, ul, lr] } else { [ul, ll, lr] },
        );
    }
    if i < 14 {
        let (k, h) = ((i - 8) / 2, (i - 8) % 2);
        let (ul, ur, ll, lr) = (
            anchor_back(k, L),
            anchor_back(k, R),
            anchor_back(k + 1, L),
            anchor_back(k + 1, R),
        );
        return tri(
            name,
            BodyPart::TrunkBack,
            if h == 0 { [ul, ur, lr] } else { [ul, lr, ll] },
        );
    }
    if i < 18 {
        let n = ANCHOR_NOSE;
        let (tl, tr, jl, jr) = (
            anchor_temple(L),
            anchor_temple(R),
            anchor_jaw(L),
            anchor_jaw(R),
        );
        let anchors = match i - 14 {
            0 => [tl, tr, n],
            1 => [tl, n, jl],
            2 => [tr, jr, n],
            _ => [jl, n, jr],
        };
        return tri(name, BodyPart::Face, anchors);
    }
    if i < 22 {
        let side = SIDES[(i - 18) / 2];
        let [wl, wt, im, lm] = anchors_palm(side);
        return tri(
            name,
            BodyPart::Palm(side),
            if (i - 18) % 2 == 0 {
                [wl, wt, im]
            } else {
                [wl, im, lm]
            },
        );
    }
    if i < 26 {
        let side = SIDES[(i - 22) / 2];
        let [hi, ho, bi, bo] = anchors_sole(side);
        return tri(
            name,
            BodyPart::Sole(side),
            if (i - 22) % 2 == 0 {
                [hi, ho, bo]
            } else {
                [hi, bo, bi]
            },
        );
    }
    if i < 34 {
        let k = i - 26;
        let side = SIDES[(k / 2) % 2];
        return match (k / 4, k % 2, side) {
            (0, 0, L) => cap(name, BodyPart::UpperArm(L), B::LeftUpperArm),
            (0, 0, R) => cap(name, BodyPart::UpperArm(R), B::RightUpperArm),
            (0, _, L) => cap(name, BodyPart::Forearm(L), B::LeftLowerArm),
            (0, _, R) => cap(name, BodyPart::Forearm(R), B::RightLowerArm),
            (_, 0, L) => cap(name, BodyPart::Thigh(L), B::LeftUpperLeg),
            (_, 0, R) => cap(name, BodyPart::Thigh(R), B::RightUpperLeg),
            (_, _, L) => cap(name, BodyPart::Shin(L), B::LeftLowerLeg),
            (_, _, R) => cap(name, BodyPart::Shin(R), B::RightLowerLeg),
        };
    }
    if i < 64 {
        let k = i - 34;
        let (side, digit, seg) = (SIDES[k / 15], DIGITS[(k % 15) / 3], k % 3);
        return cap(
            name,
            BodyPart::Finger(side, digit, seg as u8),
            FINGER_BONES[k],
        );
    }
    ElementInfo {
        name,
        kind: ElementKind::Sphere,
        part: BodyPart::Head,
        bone: Some(B::Head),
        anchors: [0; 3],
    }
}

/// The 65 elements in layout order (see the module docs).
pub const ELEMENTS: [ElementInfo; ELEMENT_COUNT] = {
    let mut out = [element_row(0); ELEMENT_COUNT];
    let mut i = 0;
    while i < ELEMENT_COUNT {
        out[i] = element_row(i);
        i += 1;
    }
    out
};

const TARGET_NAMES: [&str; TARGET_COUNT] = [
    "left_palm_heel",
    "left_palm_index_mcp",
    "left_palm_little_mcp",
    "right_palm_heel",
    "right_palm_index_mcp",
    "right_palm_little_mcp",
    "left_dorsum",
    "right_dorsum",
    "left_sole_heel",
    "left_sole_ball_inner",
    "left_sole_ball_outer",
    "right_sole_heel",
    "right_sole_ball_inner",
    "right_sole_ball_outer",
    "left_elbow",
    "right_elbow",
    "left_knee",
    "right_knee",
    "left_thumb_tip",
    "left_index_tip",
    "left_middle_tip",
    "left_ring_tip",
    "left_little_tip",
    "right_thumb_tip",
    "right_index_tip",
    "right_middle_tip",
    "right_ring_tip",
    "right_little_tip",
];

const fn target_row(j: usize) -> TargetInfo {
    let name = TARGET_NAMES[j];
    let left = matches!(j, 0..=2 | 6 | 8..=10 | 14 | 16 | 18..=22);
    let side = if left { Side::Left } else { Side::Right };
    let (hand, foot, lower_arm, lower_leg) = if left {
        (B::LeftHand, B::LeftFoot, B::LeftLowerArm, B::LeftLowerLeg)
    } else {
        (
            B::RightHand,
            B::RightFoot,
            B::RightLowerArm,
            B::RightLowerLeg,
        )
    };
    let (kind, bone, chain) = match j {
        0..=5 => (TargetKind::Palm, hand, Chain::Arm(side)),
        6 | 7 => (TargetKind::Dorsum, hand, Chain::Arm(side)),
        8..=13 => (TargetKind::Sole, foot, Chain::Leg(side)),
        14 | 15 => (TargetKind::Elbow, lower_arm, Chain::Arm(side)),
        16 | 17 => (TargetKind::Knee, lower_leg, Chain::Leg(side)),
        _ => {
            let digit = DIGITS[(j - 18) % 5];
            (
                TargetKind::Fingertip,
                finger_bone(side, digit, 2),
                Chain::Finger(side, digit),
            )
        }
    };
    TargetInfo {
        name,
        kind,
        bone,
        chain,
    }
}

/// The 28 targets in layout order (see the module docs).
pub const TARGETS: [TargetInfo; TARGET_COUNT] = {
    let mut out = [target_row(0); TARGET_COUNT];
    let mut j = 0;
    while j < TARGET_COUNT {
        out[j] = target_row(j);
        j += 1;
    }
    out
};

const fn same_side(a: Side, b: Side) -> bool {
    side_index(a) == side_index(b)
}

/// Whether element `i` belongs to target `j`'s own chain and is skipped
/// (§3.2.2.1, as the design lists): palm/dorsum skip their arm's capsules,
/// own palm and own finger capsules; the elbow skips its upper arm and
/// forearm; foot targets skip their leg capsules and own sole; the knee skips
/// its thigh and shin; a fingertip skips only its own finger's 3 capsules.
pub const fn is_own_chain(i: usize, j: usize) -> bool {
    let e = ELEMENTS[i].part;
    let t = TARGETS[j];
    match t.chain {
        Chain::Arm(s) => {
            let arm = matches!(e, BodyPart::UpperArm(x) | BodyPart::Forearm(x) if same_side(x, s));
            let hand =
                matches!(e, BodyPart::Palm(x) | BodyPart::Finger(x, _, _) if same_side(x, s));
            match t.kind {
                TargetKind::Elbow => arm,
                _ => arm || hand,
            }
        }
        Chain::Leg(s) => {
            let leg = matches!(e, BodyPart::Thigh(x) | BodyPart::Shin(x) if same_side(x, s));
            let foot = matches!(e, BodyPart::Sole(x) if same_side(x, s));
            match t.kind {
                TargetKind::Knee => leg,
                _ => leg || foot,
            }
        }
        Chain::Finger(s, d) => {
            matches!(e, BodyPart::Finger(x, y, _) if same_side(x, s) && y as usize == d as usize)
        }
    }
}

/// The weight set of target `j`: [`WeightSet::Full`] for fingertips,
/// [`WeightSet::Body`] otherwise.
pub const fn weight_set(j: usize) -> WeightSet {
    if j >= FINGERTIP_BASE {
        WeightSet::Full
    } else {
        WeightSet::Body
    }
}

/// Whether element `i` is a finger capsule.
pub const fn is_finger_capsule(i: usize) -> bool {
    i >= FINGER_CAPSULE_BASE && i < HEAD
}

/// For each target, the bit mask (bit `i` = element `i`) of the elements
/// that may contribute to it: not its own chain, and no finger capsule for a
/// body-level target. Identity: bit `i` of `ELIGIBLE[j]` is
/// `!is_own_chain(i, j) && (weight_set(j) == Full || !is_finger_capsule(i))`.
pub const ELIGIBLE: [u128; TARGET_COUNT] = {
    let mut out = [0u128; TARGET_COUNT];
    let mut j = 0;
    while j < TARGET_COUNT {
        let mut i = 0;
        while i < ELEMENT_COUNT {
            let zeroed = matches!(weight_set(j), WeightSet::Body) && is_finger_capsule(i);
            if !is_own_chain(i, j) && !zeroed {
                out[j] |= 1u128 << i;
            }
            i += 1;
        }
        j += 1;
    }
    out
};

#[cfg(test)]
mod tests {
    use super::*;

    /// The counts of §3.2.1: 26 triangles, 38 capsules, 1 sphere, 28 targets.
    #[test]
    fn counts_match_the_paper() {
        let n = |k| ELEMENTS.iter().filter(|e| e.kind == k).count();
        assert_eq!(n(ElementKind::Triangle), 26);
        assert_eq!(n(ElementKind::Capsule), 38);
        assert_eq!(n(ElementKind::Sphere), 1);
        assert_eq!(
            TARGETS
                .iter()
                .filter(|t| t.kind != TargetKind::Fingertip)
                .count(),
            18
        );
        let mut names: Vec<_> = ELEMENTS
            .iter()
            .map(|e| e.name)
            .chain(TARGETS.iter().map(|t| t.name))
            .collect();
        names.sort();
        names.dedup();
        assert_eq!(
            names.len(),
            ELEMENT_COUNT + TARGET_COUNT,
            "names are unique"
        );
    }

    /// Index helpers agree with the table rows.
    #[test]
    fn helpers_agree_with_tables() {
        for side in Side::BOTH {
            assert_eq!(ELEMENTS[upper_arm(side)].part, BodyPart::UpperArm(side));
            assert_eq!(ELEMENTS[forearm(side)].part, BodyPart::Forearm(side));
            assert_eq!(ELEMENTS[thigh(side)].part, BodyPart::Thigh(side));
            assert_eq!(ELEMENTS[shin(side)].part, BodyPart::Shin(side));
            for i in palm(side) {
                assert_eq!(ELEMENTS[i].part, BodyPart::Palm(side));
            }
            for i in sole(side) {
                assert_eq!(ELEMENTS[i].part, BodyPart::Sole(side));
            }
            for d in Digit::ALL {
                for s in 0..3 {
                    let e = ELEMENTS[finger_capsule(side, d, s)];
                    assert_eq!(e.part, BodyPart::Finger(side, d, s as u8));
                    assert_eq!(e.bone, Some(HumanBone::finger_bone(side, d, s)));
                }
                let t = TARGETS[fingertip(side, d)];
                assert_eq!(t.chain, Chain::Finger(side, d));
                assert_eq!(t.bone, HumanBone::finger_bone(side, d, 2));
            }
            assert_eq!(TARGETS[elbow_target(side)].kind, TargetKind::Elbow);
            assert_eq!(TARGETS[knee_target(side)].kind, TargetKind::Knee);
            assert_eq!(TARGETS[dorsum_target(side)].kind, TargetKind::Dorsum);
            for j in palm_targets(side) {
                assert_eq!(TARGETS[j].chain, Chain::Arm(side));
            }
            for j in sole_targets(side) {
                assert_eq!(TARGETS[j].chain, Chain::Leg(side));
            }
        }
        // Bone names carry the side the table says.
        for t in TARGETS {
            let s = match t.chain {
                Chain::Arm(s) | Chain::Leg(s) | Chain::Finger(s, _) => s,
            };
            assert_eq!(t.bone.side(), Some(s), "{}", t.name);
        }
    }

    /// Exclusion as the design lists it, counted: a palm target loses its
    /// 2 arm capsules + 2 palm triangles + 15 finger capsules; with the body
    /// weight set the other hand's 15 finger capsules go too: 65 − 19 − 15 = 31.
    /// A fingertip loses only its own 3 capsules: 62. An elbow: 2 arm
    /// capsules and all 30 finger capsules: 33.
    #[test]
    fn eligibility_counts() {
        assert_eq!(ELIGIBLE[palm_targets(Side::Left)[0]].count_ones(), 31);
        assert_eq!(ELIGIBLE[dorsum_target(Side::Right)].count_ones(), 31);
        assert_eq!(
            ELIGIBLE[fingertip(Side::Right, Digit::Index)].count_ones(),
            62
        );
        assert_eq!(ELIGIBLE[elbow_target(Side::Left)].count_ones(), 33);
        assert_eq!(ELIGIBLE[knee_target(Side::Left)].count_ones(), 33);
        // Sole: 2 leg capsules, 2 sole triangles, 30 finger capsules.
        assert_eq!(ELIGIBLE[sole_targets(Side::Left)[1]].count_ones(), 31);
        // The thumb tip sees the index distal capsule of the same hand (pinch) but not its own.
        let j = fingertip(Side::Left, Digit::Thumb);
        assert!(ELIGIBLE[j] & (1 << finger_capsule(Side::Left, Digit::Index, 2)) != 0);
        assert!(ELIGIBLE[j] & (1 << finger_capsule(Side::Left, Digit::Thumb, 2)) == 0);
        assert!(ELIGIBLE[j] & (1 << palm(Side::Left)[0]) != 0);
        for j in 0..TARGET_COUNT {
            assert!(ELIGIBLE[j] >> ELEMENT_COUNT == 0);
            assert!(
                ELIGIBLE[j] & (1 << HEAD) != 0,
                "the head counts for every target"
            );
        }
    }

    /// Every triangle's anchors are in range and distinct, and the anchor's
    /// candidate bones are all on the anchor's side.
    #[test]
    fn triangle_anchors_are_valid() {
        for e in ELEMENTS.iter().filter(|e| e.kind == ElementKind::Triangle) {
            let [a, b, c] = e.anchors.map(usize::from);
            assert!(a < ANCHOR_COUNT && b < ANCHOR_COUNT && c < ANCHOR_COUNT);
            assert!(a != b && b != c && a != c, "{}", e.name);
        }
        for a in ANCHORS {
            assert!(!a.bones.is_empty());
            let side = if a.name.starts_with("left") {
                Some(Side::Left)
            } else if a.name.starts_with("right") {
                Some(Side::Right)
            } else {
                None
            };
            if side.is_some() {
                assert!(a.bones.iter().all(|b| b.side() == side), "{}", a.name);
            }
        }
    }
}

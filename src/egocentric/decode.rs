//! Retro-projection (paper Equation 1, §3.3.2.1) of an [`EgoFrame`] onto
//! another posed body:
//!
//! `p'_j = Σ_i (x'_ij + R'_i v_ij · τ'_ij/τ_ij) λ_ij` for `x`, `z`, and for `y`
//! `y'_j = (1 − λ_floor) Σ_i λ_ij y(x'_ij + R'_i v_ij τ'/τ) + λ_floor · h_j · leg'/leg`,
//!
//! with `x'_ij` the point of the avatar's element `s'_i` at the encoded
//! normalised coordinates `x̂_ij`, `R'_i` the element's local frame there
//! (see [`super::encode()`]), τ' the avatar's skeletal path lengths and
//! `leg'/leg` the leg-length ratio. `(1 − λ_floor) λ_ij` is λ_ij normalised
//! over elements + floor, as the design asks.
//!
//! Only the frame's active entries are summed (λ ≥ 10⁻⁴, elements present on
//! the avatar); the sum is divided by the summed λ of those entries, so
//! skipping negligible weights or elements the avatar lacks (a missing
//! digit) keeps the weights normalised. Where τ_ij is 0 (element bone = target
//! joint, which the layout's exclusions avoid) `τ'/τ` falls back to `leg'/leg`.

use glam::Vec3;

use super::body::{BodyModel, PosedBody};
use super::encode::EgoFrame;
use super::layout::{BODY_TARGET_COUNT, TARGET_COUNT};
use super::plan::DecodePlan;

/// Marks "no element" in [`Retargeted::dominant`].
pub const NO_ELEMENT: u8 = u8::MAX;

/// The retro-projected targets of one frame on the avatar, layout order.
///
/// It also caches work between decodes (allocated once in
/// [`Retargeted::new`]):
/// - the pose-independent part of Equation 1 for one (encoded frame,
///   avatar) pair, rebuilt when the frame is encoded again or another
///   avatar model is passed;
/// - the terms of elements whose posed data did not change since the last
///   decode (the limb loop moves only the limbs, the finger loop only the
///   fingers).
///
/// Results are bit for bit those of a fresh `Retargeted`. The contract: an
/// [`EgoFrame`] changes only by encoding into it, and an avatar
/// [`BodyModel`] is not edited in place between decodes into the same
/// output (call [`Retargeted::invalidate`] if it is).
#[derive(Clone, Debug)]
pub struct Retargeted {
    /// `p'_j`, world, metres (unchanged where not valid).
    pub position_ws: [Vec3; TARGET_COUNT],
    /// Bit `j` set when target `j` was retro-projected (encoded, present on
    /// the avatar, at least one contributing element present on the avatar).
    pub valid: u32,
    /// Largest λ_ij over elements (the orientation-blend ratio of §3.3.2.2).
    pub max_weight: [f32; TARGET_COUNT],
    /// Distance from the target to its nearest contributing element *on the
    /// avatar*: `min_i |v_ij| · τ'_ij/τ_ij`, metres.
    pub nearest_distance: [f32; TARGET_COUNT],
    /// Layout id of the element with the largest λ_ij ([`NO_ELEMENT`] if none).
    pub dominant: [u8; TARGET_COUNT],
    /// The per-(frame, avatar) decode plan and its per-pose scratch.
    plan: DecodePlan,
}

impl Default for Retargeted {
    fn default() -> Self {
        Self::new()
    }
}

impl Retargeted {
    /// Empty output (nothing valid).
    pub fn new() -> Self {
        Self {
            position_ws: [Vec3::ZERO; TARGET_COUNT],
            valid: 0,
            max_weight: [0.0; TARGET_COUNT],
            nearest_distance: [f32::INFINITY; TARGET_COUNT],
            dominant: [NO_ELEMENT; TARGET_COUNT],
            plan: DecodePlan::new(),
        }
    }

    /// Forgets the cached decode plan. Needed only after editing, in place,
    /// an avatar [`BodyModel`] that was already decoded onto with this
    /// output for the same encoded frame (see [`decode_targets`]).
    pub fn invalidate(&mut self) {
        self.plan.invalidate();
    }

    /// Whether target `j` was retro-projected.
    #[inline]
    pub fn is_valid(&self, j: usize) -> bool {
        j < TARGET_COUNT && self.valid >> j & 1 == 1
    }
}

/// Retro-projects `frame` onto `posed` (a pose of `avatar`) into `out`.
/// Allocation-free.
///
/// Identities: decoding onto the encoding body's own posed surface returns
/// every target (to rounding); onto a copy scaled by `k` about the origin it
/// returns the targets scaled by `k`.
pub fn decode(frame: &EgoFrame, avatar: &BodyModel, posed: &PosedBody, out: &mut Retargeted) {
    decode_targets(frame, avatar, posed, ALL_TARGETS, out);
}

/// Bits of every target in a target mask.
pub const ALL_TARGETS: u32 = (1 << TARGET_COUNT) - 1;
/// Bits of the 18 body-level targets (palms, dorsums, soles, elbows, knees).
pub const BODY_TARGETS: u32 = (1 << BODY_TARGET_COUNT) - 1;
/// Bits of the 10 fingertip targets.
pub const FINGERTIP_TARGETS: u32 = ALL_TARGETS & !BODY_TARGETS;

/// [`decode`] of the targets whose bit is set in `targets` only; the other
/// targets' entries of `out` (and their `valid` bits) are left as they were.
/// A loop that reads only some targets (the limb loop the body-level ones,
/// the finger loop the fingertips) skips the others' cost; each target's
/// result is bit for bit the one [`decode`] gives. Allocation-free.
pub fn decode_targets(
    frame: &EgoFrame,
    avatar: &BodyModel,
    posed: &PosedBody,
    targets: u32,
    out: &mut Retargeted,
) {
    let plan = &mut out.plan;
    plan.prepare(frame, avatar, posed);
    plan.fill_geometry(posed);
    out.valid &= !targets;
    let mut bits = targets & ALL_TARGETS;
    while bits != 0 {
        let j = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let t = plan.targets[j];
        out.max_weight[j] = t.max_weight;
        out.nearest_distance[j] = t.nearest_distance;
        out.dominant[j] = t.dominant;
        if !t.valid {
            continue;
        }
        let p = plan.weighted_sum(j) / t.wsum;
        let y = (1.0 - t.floor_weight) * p.y + t.floor_term;
        out.position_ws[j] = Vec3::new(p.x, y, p.z);
        out.valid |= 1 << j;
    }
}

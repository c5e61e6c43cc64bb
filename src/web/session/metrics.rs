//! Per-frame contact metrics of a posed body, method-independent: every
//! target's signed distance to the nearest element that may touch it,
//! read from an egocentric encoding of the body itself
//! ([`crate::egocentric::encode()`]).
//!
//! A target's nearest element is the one with the smallest `|v_ij|` among
//! the elements that contribute to it (present, eligible — adjacent body
//! parts are not — and not negligibly weighted). Its signed distance is
//! `|v_ij|`, negated when `v_ij` points into the element (negative normal
//! component) and the target is within [`PENETRATION_RANGE_M`] of it: far
//! from an element the normal component says nothing about being inside.

use crate::egocentric::layout::{ELEMENTS, ELEMENT_COUNT, TARGETS, TARGET_COUNT};
use crate::egocentric::{encode, BodyModel, EgoFrame, PosedBody};

/// Targets of the performer nearer than this to a body element are
/// contacts the avatar views are compared on, metres.
pub const PERFORMER_CONTACT_M: f32 = 0.015;

/// Deepest penetration the metrics recognise, metres (see the module docs).
pub const PENETRATION_RANGE_M: f32 = 0.05;

/// Per target: signed distance to its nearest contributing element
/// (metres; `f32::INFINITY` when the target is absent or has no element)
/// and that element's layout id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetDistances {
    /// Signed distance per target, metres.
    pub distance_m: [f32; TARGET_COUNT],
    /// Nearest element per target (layout id; meaningless when the distance is infinite).
    pub element: [u8; TARGET_COUNT],
}

impl Default for TargetDistances {
    fn default() -> Self {
        Self {
            distance_m: [f32::INFINITY; TARGET_COUNT],
            element: [0; TARGET_COUNT],
        }
    }
}

impl TargetDistances {
    /// Reads the distances from an encoded frame (see the module docs).
    pub fn from_ego(ego: &EgoFrame) -> Self {
        let mut out = Self::default();
        for j in 0..TARGET_COUNT {
            if !ego.has_target(j) {
                continue;
            }
            let mut bits = ego.active[j];
            while bits != 0 {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                debug_assert!(i < ELEMENT_COUNT);
                let k = EgoFrame::at(j, i);
                let d = ego.distance[k];
                if d < out.distance_m[j].abs() {
                    let inside = ego.vector_ls[k].z < 0.0 && d < PENETRATION_RANGE_M;
                    out.distance_m[j] = if inside { -d } else { d };
                    out.element[j] = i as u8;
                }
            }
        }
        out
    }

    /// Encodes `posed` (a pose of `model`) into `scratch` and reads the distances.
    pub fn of_body(model: &BodyModel, posed: &PosedBody, scratch: &mut EgoFrame) -> Self {
        encode(model, posed, scratch);
        Self::from_ego(scratch)
    }

    /// Deepest penetration over all targets, metres (0 when none is inside an element).
    pub fn penetration_m(&self) -> f32 {
        self.distance_m
            .iter()
            .filter(|d| d.is_finite())
            .fold(0.0f32, |m, &d| m.max(-d))
    }
}

/// Name of target `j` (`"left_palm_center"`…), `"?"` out of range.
pub fn target_name(j: usize) -> &'static str {
    TARGETS.get(j).map_or("?", |t| t.name)
}

/// Name of element `i` (`"left_forearm"`…), `"?"` out of range.
pub fn element_name(i: usize) -> &'static str {
    ELEMENTS.get(i).map_or("?", |e| e.name)
}

/// Targets in contact on the performer (distance ≤ [`PERFORMER_CONTACT_M`]), as a bit set.
pub fn performer_contacts(performer: &TargetDistances) -> u32 {
    let mut bits = 0u32;
    for (j, d) in performer.distance_m.iter().enumerate() {
        if d.abs() <= PERFORMER_CONTACT_M {
            bits |= 1 << j;
        }
    }
    bits
}

/// The contact error of a view: the largest `|distance|` on the avatar over
/// the performer's contact targets `contacts` (bit set), metres; `None`
/// when the performer touches nothing.
pub fn contact_error_m(avatar: &TargetDistances, contacts: u32) -> Option<f32> {
    if contacts == 0 {
        return None;
    }
    let mut worst = 0.0f32;
    for j in 0..TARGET_COUNT {
        if contacts >> j & 1 == 1 {
            let d = avatar.distance_m[j];
            worst = worst.max(if d.is_finite() { d.abs() } else { f32::MAX });
        }
    }
    Some(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn penetration_and_contact_error_from_distances() {
        // Distances −2 cm, +3 cm and absent: the deepest penetration is 2 cm;
        // over contacts {0, 1} the worst |d| is 3 cm; no contacts gives None.
        let mut t = TargetDistances::default();
        t.distance_m[0] = -0.02;
        t.distance_m[1] = 0.03;
        assert!((t.penetration_m() - 0.02).abs() < 1e-7);
        assert_eq!(contact_error_m(&t, 0b11), Some(0.03));
        assert_eq!(contact_error_m(&t, 0), None);
        assert_eq!(performer_contacts(&t), 0);
        t.distance_m[2] = -0.01;
        assert_eq!(performer_contacts(&t), 0b100);
        assert_eq!(TargetDistances::default().penetration_m(), 0.0);
        assert_eq!(target_name(99), "?");
    }
}

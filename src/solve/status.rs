//! What one solved frame reports: iterations, convergence, what degraded
//! and the contacts found. Fixed-size, so reporting allocates nothing.

use crate::egocentric::layout::TARGET_COUNT;

/// Parts of the body whose input was missing or unusable on a frame, as
/// bit flags. A degraded part holds its last good input and is solved by
/// the `direct` transfer (no contact-driven IK) until it is tracked again.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Degraded(pub u16);

impl Degraded {
    /// Nothing degraded.
    pub const NONE: Degraded = Degraded(0);
    /// Left hand (arm IK off, hand held).
    pub const LEFT_HAND: Degraded = Degraded(1 << 0);
    /// Right hand.
    pub const RIGHT_HAND: Degraded = Degraded(1 << 1);
    /// Left fingers (finger IK off, fingers held).
    pub const LEFT_FINGERS: Degraded = Degraded(1 << 2);
    /// Right fingers.
    pub const RIGHT_FINGERS: Degraded = Degraded(1 << 3);
    /// Left foot (leg IK off, foot held).
    pub const LEFT_FOOT: Degraded = Degraded(1 << 4);
    /// Right foot.
    pub const RIGHT_FOOT: Degraded = Degraded(1 << 5);
    /// Head and neck held.
    pub const HEAD: Degraded = Degraded(1 << 6);
    /// Some input values were NaN/Inf, zero quaternions or missing bones and
    /// were replaced by their last good value.
    pub const REPAIRED_INPUT: Degraded = Degraded(1 << 7);
    /// The solved pose was not finite and the `direct` pose (or the last good
    /// output) was returned instead.
    pub const SOLVER_FALLBACK: Degraded = Degraded(1 << 8);

    const NAMES: [&'static str; 9] = [
        "left_hand",
        "right_hand",
        "left_fingers",
        "right_fingers",
        "left_foot",
        "right_foot",
        "head",
        "repaired_input",
        "solver_fallback",
    ];

    /// Whether every flag of `other` is set.
    pub fn contains(self, other: Degraded) -> bool {
        self.0 & other.0 == other.0
    }
    /// Whether any flag is set.
    pub fn any(self) -> bool {
        self.0 != 0
    }
    /// Sets the flags of `other`.
    pub fn insert(&mut self, other: Degraded) {
        self.0 |= other.0;
    }
    /// The hand flag of `side`.
    pub fn hand(side: crate::skeleton::Side) -> Degraded {
        match side {
            crate::skeleton::Side::Left => Self::LEFT_HAND,
            crate::skeleton::Side::Right => Self::RIGHT_HAND,
        }
    }
    /// The fingers flag of `side`.
    pub fn fingers(side: crate::skeleton::Side) -> Degraded {
        match side {
            crate::skeleton::Side::Left => Self::LEFT_FINGERS,
            crate::skeleton::Side::Right => Self::RIGHT_FINGERS,
        }
    }
    /// The foot flag of `side`.
    pub fn foot(side: crate::skeleton::Side) -> Degraded {
        match side {
            crate::skeleton::Side::Left => Self::LEFT_FOOT,
            crate::skeleton::Side::Right => Self::RIGHT_FOOT,
        }
    }
    /// Names of the set flags (snake case, stable), in bit order.
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        (0..Self::NAMES.len())
            .filter(move |b| self.0 >> b & 1 == 1)
            .map(|b| Self::NAMES[b])
    }
}

/// One contact found on a solved frame: a target lying within the
/// reporting distance of an avatar surface element.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    /// Target id (layout order, `egocentric::layout::TARGETS`).
    pub target: u8,
    /// The element with the largest weight for that target (layout id).
    pub element: u8,
    /// Distance from the target to its nearest element on the avatar, metres.
    pub distance_m: f32,
}

/// Per-frame report of the solver.
#[derive(Clone, Copy, PartialEq)]
pub struct SolveStatus {
    /// Limb-loop iterations run (0 for the baselines).
    pub iterations: u8,
    /// Finger-loop iterations run.
    pub finger_iterations: u8,
    /// Whether the limb loop met its state criterion before the cap.
    pub converged: bool,
    /// What degraded on this frame.
    pub degraded: Degraded,
    /// Number of input values replaced by their last good value.
    pub repaired_values: u16,
    contacts: [Contact; TARGET_COUNT],
    contact_count: u8,
    /// Wall time of the solve, microseconds, when measured
    /// (`SolveOptions::measure_time`; never on wasm).
    pub solve_us: Option<f32>,
}

impl Default for SolveStatus {
    fn default() -> Self {
        Self {
            iterations: 0,
            finger_iterations: 0,
            converged: true,
            degraded: Degraded::NONE,
            repaired_values: 0,
            contacts: [Contact::default(); TARGET_COUNT],
            contact_count: 0,
            solve_us: None,
        }
    }
}

impl std::fmt::Debug for SolveStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolveStatus")
            .field("iterations", &self.iterations)
            .field("finger_iterations", &self.finger_iterations)
            .field("converged", &self.converged)
            .field("degraded", &self.degraded.names().collect::<Vec<_>>())
            .field("repaired_values", &self.repaired_values)
            .field("contacts", &self.contacts())
            .field("solve_us", &self.solve_us)
            .finish()
    }
}

impl SolveStatus {
    /// The contacts of the frame, by target id.
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts[..self.contact_count as usize]
    }
    /// Clears the contact list.
    pub fn clear_contacts(&mut self) {
        self.contact_count = 0;
    }
    /// Appends a contact (ignored past one per target).
    pub fn push_contact(&mut self, c: Contact) {
        if (self.contact_count as usize) < TARGET_COUNT {
            self.contacts[self.contact_count as usize] = c;
            self.contact_count += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_name_themselves() {
        let mut d = Degraded::NONE;
        assert!(!d.any());
        d.insert(Degraded::RIGHT_HAND);
        d.insert(Degraded::REPAIRED_INPUT);
        assert!(d.contains(Degraded::RIGHT_HAND) && !d.contains(Degraded::LEFT_HAND));
        assert_eq!(
            d.names().collect::<Vec<_>>(),
            ["right_hand", "repaired_input"]
        );
    }

    #[test]
    fn contacts_are_bounded() {
        let mut s = SolveStatus::default();
        for k in 0..40 {
            s.push_contact(Contact {
                target: k as u8,
                element: 0,
                distance_m: 0.0,
            });
        }
        assert_eq!(s.contacts().len(), TARGET_COUNT);
        s.clear_contacts();
        assert!(s.contacts().is_empty());
    }
}

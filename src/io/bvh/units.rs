//! Length units of a BVH file: given by the caller or detected from the rest
//! pose's standing height.

use super::BvhUnits;

/// Metres per file unit of the CMU ASF convention (`length 0.45`: one unit
/// is 1/0.45 inch), common in CMU-derived BVH files.
pub const CMU_METRES_PER_UNIT: f32 = 0.0254 / 0.45;

/// How the file's lengths were turned into metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitDecision {
    /// The unit used ([`BvhUnits::Scale`] for the CMU guess; never `Auto`).
    pub units: BvhUnits,
    /// Metres per file unit (> 0, finite).
    pub metres_per_unit: f32,
    /// Standing height of the rest pose in file units: the vertical (Y)
    /// extent of all joint positions, End Sites included, with zero rotations.
    pub rest_height_file_units: f32,
    /// True when the caller gave the units, or the height fell inside the
    /// plausible human range of a standard unit; false for a nearest-range
    /// guess or the CMU scale.
    pub confident: bool,
    /// Whether the units were detected (`BvhUnits::Auto`) rather than given.
    pub detected: bool,
    /// For a partial-body rest pose (no head, or no foot: its height is not a
    /// stature), the stature estimated from the chains it carries
    /// ([`stature_from_chains`]), in file units; detection used it.
    pub stature_file_units: Option<f32>,
}

impl UnitDecision {
    /// Rest height in metres.
    pub fn rest_height_m(&self) -> f32 {
        self.rest_height_file_units * self.metres_per_unit
    }

    /// One sentence for `inspect` and for the take's warning.
    pub fn describe(&self) -> String {
        let how = match (self.detected, self.confident) {
            (false, _) => "given",
            (true, true) => "detected",
            (true, false) if self.units == BvhUnits::Scale(CMU_METRES_PER_UNIT) => {
                "guessed from the height (CMU-derived scale)"
            }
            (true, false) => "guessed (height outside every plausible human range; nearest chosen)",
        };
        let mut s = format!(
            "units {how}: {} ({} m per unit); rest height {:.3} file units = {:.3} m",
            unit_label(self.units),
            self.metres_per_unit,
            self.rest_height_file_units,
            self.rest_height_m()
        );
        if let Some(st) = self.stature_file_units {
            s.push_str(&format!(
                "; a partial body (no head or no feet): stature estimated from its chains, {st:.3} file units = {:.3} m",
                st * self.metres_per_unit
            ));
        }
        s
    }
}

/// A short name for a unit.
pub fn unit_label(u: BvhUnits) -> String {
    match u {
        BvhUnits::Auto => "auto".into(),
        BvhUnits::Metres => "metres".into(),
        BvhUnits::Centimetres => "centimetres".into(),
        BvhUnits::Inches => "inches".into(),
        BvhUnits::Millimetres => "millimetres".into(),
        BvhUnits::Scale(s) if s == CMU_METRES_PER_UNIT => "CMU units (1/0.45 inch)".into(),
        BvhUnits::Scale(s) => format!("scale {s} m per unit"),
    }
}

/// Metres per unit of a given (non-`Auto`) unit; `None` for `Auto` or an
/// invalid scale (not finite, or ≤ 0).
pub fn metres_per_unit(u: BvhUnits) -> Option<f32> {
    metres_per_unit_f64(u).map(|m| m as f32)
}

/// As [`metres_per_unit`], exact in f64 for the named units (so that
/// 0.5 m written in centimetres is `50`, not `50.000001`).
pub(super) fn metres_per_unit_f64(u: BvhUnits) -> Option<f64> {
    match u {
        BvhUnits::Auto => None,
        BvhUnits::Metres => Some(1.0),
        BvhUnits::Centimetres => Some(0.01),
        BvhUnits::Inches => Some(0.0254),
        BvhUnits::Millimetres => Some(0.001),
        BvhUnits::Scale(s) if s == CMU_METRES_PER_UNIT => Some(0.0254 / 0.45),
        BvhUnits::Scale(s) => (s.is_finite() && s > 0.0).then_some(s as f64),
    }
}

/// Candidate units for detection and the standing heights (file units) at
/// which a human-sized rig is plausible in each: 1.2–2.2 m.
fn candidates() -> [(BvhUnits, f32); 5] {
    [
        (BvhUnits::Metres, 1.0),
        (BvhUnits::Centimetres, 0.01),
        (BvhUnits::Inches, 0.0254),
        (BvhUnits::Millimetres, 0.001),
        (BvhUnits::Scale(CMU_METRES_PER_UNIT), CMU_METRES_PER_UNIT),
    ]
}

/// Plausible standing height of a human rig, metres.
pub const PLAUSIBLE_HEIGHT_M: (f32, f32) = (1.2, 2.2);

/// Picks the unit for a rest height in file units.
///
/// A height inside one unit's plausible range (1.2–2.2 m: 120–220 cm,
/// 47–87 in, 1200–2200 mm) picks that unit, `confident`. A height of
/// 21–39 units picks the CMU scale ([`CMU_METRES_PER_UNIT`]), not confident
/// (it is a convention of CMU-derived files, nothing in the file declares it).
/// Otherwise the unit whose range is nearest on a log scale is picked,
/// not confident. A height ≤ 0 or not finite gives metres, not confident.
pub fn detect(rest_height_file_units: f32) -> UnitDecision {
    let h = rest_height_file_units;
    let mut best = (BvhUnits::Metres, 1.0, f32::INFINITY);
    if h.is_finite() && h > 0.0 {
        for (u, m) in candidates() {
            let (lo, hi) = (PLAUSIBLE_HEIGHT_M.0 / m, PLAUSIBLE_HEIGHT_M.1 / m);
            let dist = if h < lo {
                (lo / h).ln()
            } else if h > hi {
                (h / hi).ln()
            } else {
                0.0
            };
            if dist < best.2 {
                best = (u, m, dist);
            }
        }
    }
    // The CMU scale is a convention, not a declared unit: always a guess.
    let confident = best.2 == 0.0 && best.0 != BvhUnits::Scale(CMU_METRES_PER_UNIT);
    UnitDecision {
        units: best.0,
        metres_per_unit: best.1,
        rest_height_file_units: h,
        confident,
        detected: true,
        stature_file_units: None,
    }
}

pub use crate::skeleton::complete::stature_from_chains;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_in_range_pick_their_unit() {
        // 1.75 m tall rig written in each unit.
        assert_eq!(detect(1.75).units, BvhUnits::Metres);
        assert_eq!(detect(175.0).units, BvhUnits::Centimetres);
        assert_eq!(detect(1.75 / 0.0254).units, BvhUnits::Inches);
        assert_eq!(detect(1750.0).units, BvhUnits::Millimetres);
        assert_eq!(
            detect(1.75 / CMU_METRES_PER_UNIT).units,
            BvhUnits::Scale(CMU_METRES_PER_UNIT)
        );
        assert!(detect(70.0).confident);
        assert!(!detect(30.0).confident, "the CMU scale is always a guess");
    }

    #[test]
    fn out_of_range_heights_pick_the_nearest_range_not_confident() {
        // 100 units: inches range ends at 86.6 (ln 1.155 away), cm starts at 120 (ln 1.2 away).
        let d = detect(100.0);
        assert_eq!(d.units, BvhUnits::Inches);
        assert!(!d.confident);
        // 3 units: metres range ends at 2.2 (ln 1.36), CMU starts at 21.3 (ln 7.1).
        assert_eq!(detect(3.0).units, BvhUnits::Metres);
        assert_eq!(detect(0.0).units, BvhUnits::Metres);
        assert!(!detect(f32::NAN).confident);
    }
}

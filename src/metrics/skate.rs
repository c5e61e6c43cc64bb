//! Foot skate: how fast a foot slides while it should be planted.
//!
//! Definition: the planted frames are found *on the input* (the performer's
//! foot, with [`crate::filter::plan_offline`], the offline detector of the
//! foot lock, thresholds scaled to the performer's height), so a foot lock on
//! the output cannot make the metric zero by redefining "planted". Over every
//! pair of consecutive frames `(f, f+1)` both inside one planted span, the
//! output foot's horizontal (x, z) speed `|Δxz| / dt` is taken; the metric is
//! the mean of those speeds, in cm/s, multiplied by `1.75 / h_out` with
//! `h_out` the output avatar's standing height in metres: the speed the
//! slide would have on a 1.75 m reference body, so skate is comparable
//! between a child and an ogre.

use glam::Vec3;

use crate::error::{Error, Result};
use crate::filter::{plan_offline, FootLockParams, REFERENCE_HEIGHT_M};

/// Skate of one foot over a take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkateReport {
    /// Mean horizontal speed of the output foot over input-planted frame
    /// pairs, cm/s on the 1.75 m reference body; 0 when nothing is planted.
    pub mean_speed_cm_s: f32,
    /// Number of frame pairs averaged.
    pub planted_pairs: usize,
}

/// Foot skate (see the module docs). `input_foot_ws` and `output_foot_ws`
/// are the same foot point (world, metres) per frame, `dt_s` apart;
/// `detector` is [`FootLockParams`] at the reference height (it is scaled
/// here by `input_height_m`); `output_height_m` normalises the speed.
///
/// # Errors
/// When the two sequences differ in length, `dt_s` is not > 0, or a height
/// is not finite and > 0.
pub fn foot_skate(
    input_foot_ws: &[Vec3],
    output_foot_ws: &[Vec3],
    dt_s: f32,
    input_height_m: f32,
    output_height_m: f32,
    detector: &FootLockParams,
) -> Result<SkateReport> {
    if input_foot_ws.len() != output_foot_ws.len() {
        return Err(Error::invalid(
            "foot skate",
            format!(
                "input has {} frames, output {}",
                input_foot_ws.len(),
                output_foot_ws.len()
            ),
        ));
    }
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(Error::invalid(
            "foot skate",
            format!("frame period must be > 0 s, got {dt_s}"),
        ));
    }
    for h in [input_height_m, output_height_m] {
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::invalid(
                "foot skate",
                format!("standing height must be > 0 m, got {h}"),
            ));
        }
    }
    let spans = plan_offline(input_foot_ws, dt_s, &detector.scaled(input_height_m));
    let (mut sum, mut pairs) = (0.0f64, 0usize);
    for s in &spans {
        for f in s.start..s.end.saturating_sub(1) {
            let d = output_foot_ws[f + 1] - output_foot_ws[f];
            let v = (d.x * d.x + d.z * d.z).sqrt() / dt_s;
            if v.is_finite() {
                sum += v as f64;
                pairs += 1;
            }
        }
    }
    let mean_m_s = if pairs > 0 { sum / pairs as f64 } else { 0.0 };
    Ok(SkateReport {
        mean_speed_cm_s: (mean_m_s * 100.0 * (REFERENCE_HEIGHT_M / output_height_m) as f64) as f32,
        planted_pairs: pairs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::{lock_offline, FootLock};

    const DT: f32 = 1.0 / 90.0;

    #[test]
    fn still_planted_foot_has_zero_skate() {
        let p = FootLockParams::REFERENCE;
        let xs = vec![Vec3::new(0.2, p.contact_y_m, 0.1); 90];
        let r = foot_skate(&xs, &xs, DT, 1.75, 1.75, &p).unwrap();
        assert_eq!(r.mean_speed_cm_s, 0.0);
        assert_eq!(r.planted_pairs, 89);
    }

    #[test]
    fn slide_at_5_cm_s_gives_5() {
        // 5 cm/s along x and z combined (3, 4 cm/s), below v_on: planted all
        // along, measured speed 5 cm/s. The same slide on a 0.875 m avatar
        // (input and output at half scale, 2.5 cm/s) is also 5 on the
        // reference body.
        let p = FootLockParams::REFERENCE;
        let xs: Vec<Vec3> = (0..90)
            .map(|i| Vec3::new(0.03, 0.0, 0.04) * (i as f32 * DT) + Vec3::Y * p.contact_y_m)
            .collect();
        let r = foot_skate(&xs, &xs, DT, 1.75, 1.75, &p).unwrap();
        assert!((r.mean_speed_cm_s - 5.0).abs() < 1e-3, "{r:?}");
        let half: Vec<Vec3> = xs.iter().map(|x| *x * 0.5).collect();
        let r = foot_skate(&half, &half, DT, 0.875, 0.875, &p).unwrap();
        assert!(
            (r.mean_speed_cm_s - 5.0).abs() < 1e-3 && r.planted_pairs == 89,
            "{r:?}"
        );
        // A foot lock removes it (the planted frames still come from the
        // input, so this measures the lock, not a redefinition).
        let spans = plan_offline(&xs, DT, &p);
        let locked = lock_offline(&xs, DT, &spans, &p);
        assert!(
            foot_skate(&xs, &locked, DT, 1.75, 1.75, &p)
                .unwrap()
                .mean_speed_cm_s
                < 1e-6
        );
        let mut live = FootLock::new(p);
        let out: Vec<Vec3> = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| live.update(i as f64 * DT as f64, x).position_ws)
            .collect();
        assert!(
            foot_skate(&xs, &out, DT, 1.75, 1.75, &p)
                .unwrap()
                .mean_speed_cm_s
                < 1e-6
        );
    }

    #[test]
    fn swinging_foot_is_not_counted_and_errors() {
        let p = FootLockParams::REFERENCE;
        let xs: Vec<Vec3> = (0..90)
            .map(|i| Vec3::new(2.0 * i as f32 * DT, 0.3, 0.0))
            .collect();
        assert_eq!(
            foot_skate(&xs, &xs, DT, 1.75, 1.75, &p)
                .unwrap()
                .planted_pairs,
            0
        );
        assert!(foot_skate(&xs, &xs[1..], DT, 1.75, 1.75, &p).is_err());
        assert!(foot_skate(&xs, &xs, -1.0, 1.75, 1.75, &p).is_err());
        assert!(foot_skate(&xs, &xs, DT, 1.75, f32::NAN, &p).is_err());
    }
}

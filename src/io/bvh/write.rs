//! BVH writer: roots get `Xposition Yposition Zposition`, every joint
//! `Zrotation Xrotation Yrotation` (so `R = Rz · Rx · Ry`).

use std::fmt::Write as _;

use glam::{DMat3, DQuat, Quat};

use super::units::metres_per_unit_f64;
use super::BvhUnits;
use crate::error::{Error, Result};
use crate::take::Take;

/// ZXY intrinsic Euler angles (radians) of `q`: `q = Rz(z) · Rx(x) · Ry(y)`.
///
/// Computed in f64: `x` from `atan2(m21, hypot(m01, m11))` (well conditioned
/// near ±90°), `z` from the first two rows, and `y` from what remains
/// (`(Rz·Rx)ᵀ · R`), so the three compose back to `R` even near gimbal lock.
pub fn zxy_from_quat(q: Quat) -> (f64, f64, f64) {
    let q = q.as_dquat().normalize();
    let m = DMat3::from_quat(q);
    // Row r, column c of R is m.col(c)[r].
    let e = |r: usize, c: usize| m.col(c)[r];
    // R = Rz Rx Ry: row 2 = (-cx sy, sx, cx cy); column 1 = (-sz cx, cz cx, sx).
    let x = e(2, 1).atan2(e(0, 1).hypot(e(1, 1)));
    let z = if e(0, 1).hypot(e(1, 1)) > 1e-9 {
        (-e(0, 1)).atan2(e(1, 1))
    } else {
        0.0
    };
    let rest = (DQuat::from_rotation_z(z) * DQuat::from_rotation_x(x)).inverse() * q;
    // `rest` is a rotation about Y: (0, sin(y/2), 0, cos(y/2)).
    let y = 2.0 * rest.y.atan2(rest.w);
    (z, x, y)
}

/// Writes `take` as BVH in metres. See [`write_with_units`].
pub fn write(take: &Take) -> String {
    write_scaled(take, 1.0)
}

/// Writes `take` as BVH with lengths in `units` (`Auto` writes metres).
///
/// - Joints are written depth-first from each root, children in index
///   order: for a take read from BVH this is the file's order; for another
///   parents-first order the re-read take may order joints differently.
/// - A leaf joint named `<parent>_end` is written as an `End Site` (its
///   rotations are dropped: they move nothing); other leaves are `JOINT`s
///   with no children.
/// - Rest rotations and scales of the skeleton are not written (BVH rest
///   poses have none): FK of every frame is preserved for unit-scale
///   skeletons, since a [`crate::Pose`] replaces rest rotations anyway.
/// - Names have whitespace replaced by `_`; empty names become `joint{i}`.
/// - Extra roots get their rest translation in their position channels.
///
/// Identity: `parse(write(t))` has `t`'s poses and rest translations within 1e-5.
///
/// Errors only for an invalid [`BvhUnits::Scale`].
pub fn write_with_units(take: &Take, units: BvhUnits) -> Result<String> {
    let m = match units {
        BvhUnits::Auto => 1.0,
        u => metres_per_unit_f64(u)
            .ok_or_else(|| Error::invalid("BVH options", format!("invalid unit {u:?}")))?,
    };
    Ok(write_scaled(take, 1.0 / m))
}

/// Formats a number with 6 decimals, trailing zeros removed, no `-0`.
fn num(out: &mut String, v: f64) {
    let start = out.len();
    let _ = write!(out, "{v:.6}");
    if out[start..].contains('.') {
        let trimmed = out[start..]
            .trim_end_matches('0')
            .trim_end_matches('.')
            .len();
        out.truncate(start + trimmed);
    }
    if &out[start..] == "-0" {
        out.truncate(start);
        out.push('0');
    }
}

/// Deepest indentation written, in tabs.
const MAX_INDENT: usize = 32;

fn write_scaled(take: &Take, units_per_metre: f64) -> String {
    let s = &take.skeleton;
    let n = s.len();
    let mut children = vec![Vec::new(); n];
    let mut roots = Vec::new();
    for i in 0..n {
        match s.parents[i] {
            Some(p) if p < n => children[p].push(i),
            _ => roots.push(i),
        }
    }
    let name = |i: usize| -> String {
        let raw: String = s.names[i]
            .chars()
            .map(|c| if c.is_whitespace() { '_' } else { c })
            .collect();
        if raw.is_empty() {
            format!("joint{i}")
        } else {
            raw
        }
    };
    let is_end = |i: usize| {
        children[i].is_empty()
            && s.parents[i].is_some_and(|p| s.names[i] == format!("{}_end", s.names[p]))
    };

    let mut out = String::from("HIERARCHY\n");
    let mut order = Vec::with_capacity(n); // joints with channels, in column order
    enum Step {
        Open(usize, usize),
        Close(usize),
    }
    let mut stack: Vec<Step> = roots.iter().rev().map(|&r| Step::Open(r, 0)).collect();
    // Indentation is capped so a hostile 10 000-deep chain stays linear in size.
    let tabs =
        |out: &mut String, d: usize| out.extend(std::iter::repeat_n('\t', d.min(MAX_INDENT)));
    while let Some(step) = stack.pop() {
        match step {
            Step::Close(d) => {
                tabs(&mut out, d);
                out.push_str("}\n");
            }
            Step::Open(i, d) => {
                tabs(&mut out, d);
                if is_end(i) {
                    out.push_str("End Site\n");
                } else if s.parents[i].is_none() {
                    let _ = writeln!(out, "ROOT {}", name(i));
                } else {
                    let _ = writeln!(out, "JOINT {}", name(i));
                }
                tabs(&mut out, d);
                out.push_str("{\n");
                tabs(&mut out, d + 1);
                out.push_str("OFFSET");
                for c in s.rest_local[i].translation.to_array() {
                    out.push(' ');
                    num(&mut out, c as f64 * units_per_metre);
                }
                out.push('\n');
                if !is_end(i) {
                    tabs(&mut out, d + 1);
                    if s.parents[i].is_none() {
                        out.push_str("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
                    } else {
                        out.push_str("CHANNELS 3 Zrotation Xrotation Yrotation\n");
                    }
                    order.push(i);
                }
                stack.push(Step::Close(d));
                for &c in children[i].iter().rev() {
                    stack.push(Step::Open(c, d + 1));
                }
            }
        }
    }
    let _ = write!(
        out,
        "MOTION\nFrames: {}\nFrame Time: {}\n",
        take.frames.len(),
        take.frame_time_s
    );
    for f in &take.frames {
        let mut first = true;
        for &i in &order {
            if s.parents[i].is_none() {
                let t = if i == 0 {
                    f.root_translation
                } else {
                    s.rest_local[i].translation
                };
                for c in t.to_array() {
                    if !first {
                        out.push(' ');
                    }
                    first = false;
                    num(&mut out, c as f64 * units_per_metre);
                }
            }
            let q = f.local_rotations.get(i).copied().unwrap_or(Quat::IDENTITY);
            let (z, x, y) = zxy_from_quat(q);
            for a in [z, x, y] {
                if !first {
                    out.push(' ');
                }
                first = false;
                num(&mut out, a.to_degrees());
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zxy_extraction_recomposes_including_gimbal_lock() {
        // Angles chosen to include x = ±90° exactly (gimbal lock) and near it.
        let cases = [
            (0.3, -1.1, 2.0),
            (1.0, std::f64::consts::FRAC_PI_2, 0.5),
            (-2.0, -std::f64::consts::FRAC_PI_2 + 1e-4, 0.7),
            (0.0, 0.0, 0.0),
        ];
        for (z, x, y) in cases {
            let q =
                (DQuat::from_rotation_z(z) * DQuat::from_rotation_x(x) * DQuat::from_rotation_y(y))
                    .as_quat();
            let (z2, x2, y2) = zxy_from_quat(q);
            let q2 = (DQuat::from_rotation_z(z2)
                * DQuat::from_rotation_x(x2)
                * DQuat::from_rotation_y(y2))
            .as_quat();
            assert!(q.dot(q2).abs() > 1.0 - 1e-6, "{:?}: {q} vs {q2}", (z, x, y));
        }
    }

    #[test]
    fn writes_zxy_degrees_and_root_positions_by_hand() {
        use crate::skeleton::{Pose, Skeleton, Transform};
        use crate::take::SourceFormat;
        use glam::Vec3;
        // Root rotated Rz(30°)·Rx(-45°): the ZXY channels must read "30 -45 0";
        // the child Ry(90°): "0 0 90". Positions in cm: 1 m → 100.
        let skeleton = Skeleton::new(
            vec!["r".into(), "c".into()],
            vec![None, Some(0)],
            vec![
                Transform::from_translation(Vec3::ZERO),
                Transform::from_translation(Vec3::new(0.0, 0.5, 0.0)),
            ],
        )
        .unwrap();
        let rot =
            Quat::from_rotation_z(30f32.to_radians()) * Quat::from_rotation_x(-45f32.to_radians());
        let pose = Pose {
            local_rotations: vec![rot, Quat::from_rotation_y(90f32.to_radians())],
            root_translation: Vec3::new(0.0, 1.0, 0.25),
        };
        let take = Take {
            name: "t".into(),
            format: SourceFormat::Generated,
            skeleton,
            frame_time_s: 0.5,
            frames: vec![pose],
            humanoid_hints: vec![],
            warnings: vec![],
        };
        let text = write_with_units(&take, BvhUnits::Centimetres).unwrap();
        let last = text.lines().last().unwrap();
        let v: Vec<f64> = last
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect();
        let want = [0.0, 100.0, 25.0, 30.0, -45.0, 0.0, 0.0, 0.0, 90.0];
        assert!(
            v.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-3),
            "{last}"
        );
        assert!(
            text.contains(
                "\t\tOFFSET 0 50 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t}\n}\nMOTION\n"
            ),
            "{text}"
        );
        assert!(text.contains("Frame Time: 0.5\n"));
        assert!(write_with_units(&take, BvhUnits::Scale(0.0)).is_err());
    }

    #[test]
    fn numbers_are_short_and_never_negative_zero() {
        let mut s = String::new();
        for v in [1.5, -0.0000001, 2.0, 0.1234567] {
            num(&mut s, v);
            s.push(' ');
        }
        assert_eq!(s, "1.5 0 2 0.123457 ");
    }
}

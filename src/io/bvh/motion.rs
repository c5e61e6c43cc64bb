//! The `MOTION` section: `Frames:`, `Frame Time:` and one line of channel
//! values per frame.

use glam::{DQuat, Quat};

use super::hierarchy::{Channel, RawJoint};
use super::lex::{at, excerpt, number};
use crate::error::{Error, Result, Warning};
use crate::skeleton::Pose;

/// Frames, frame time and warnings read from the motion section.
pub(super) struct Motion {
    pub frames: Vec<Pose>,
    pub frame_time_s: f32,
    pub warnings: Vec<Warning>,
}

/// The rotation of one channel: `angle_deg` about axis 0 = X, 1 = Y, 2 = Z.
pub(super) fn axis_rotation(axis: usize, angle_deg: f64) -> DQuat {
    let a = angle_deg.to_radians();
    match axis {
        0 => DQuat::from_rotation_x(a),
        1 => DQuat::from_rotation_y(a),
        _ => DQuat::from_rotation_z(a),
    }
}

/// Reads a `Frames:` or `Frame Time:` header line (case-insensitive, with or
/// without `:` / `=` and spaces). Returns `Ok(None)` if the line is neither.
enum Header {
    Frames(u64),
    FrameTime(f64),
}

fn header(line: &str, line_no: usize) -> Result<Option<Header>> {
    let squeezed: String = line
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_lowercase();
    let value = |rest: &str| {
        rest.strip_prefix(':')
            .or_else(|| rest.strip_prefix('='))
            .unwrap_or(rest)
            .to_string()
    };
    if let Some(rest) = squeezed.strip_prefix("frametime") {
        let v = value(rest);
        let t = number(&v, line_no, "Frame Time")?;
        if t <= 0.0 || t as f32 <= 0.0 || !(t as f32).is_finite() {
            return Err(Error::invalid(
                at(line_no),
                format!("Frame Time must be positive and below 1e38 s, found {v}"),
            ));
        }
        return Ok(Some(Header::FrameTime(t)));
    }
    if let Some(rest) = squeezed.strip_prefix("frames") {
        let v = value(rest);
        let n: u64 = v.parse().map_err(|_| {
            Error::parse(
                at(line_no),
                format!("frame count '{}' is not a whole number ≥ 0", excerpt(&v)),
            )
        })?;
        return Ok(Some(Header::Frames(n)));
    }
    Ok(None)
}

/// Parses `lines` (everything after the `MOTION` line, whose 1-based number
/// is `motion_line`) for `joints`, scaling positions by `metres_per_unit`.
pub(super) fn parse_motion(
    lines: &[&str],
    motion_line: usize,
    joints: &[RawJoint],
    metres_per_unit: f64,
) -> Result<Motion> {
    let mut warnings = Vec::new();
    let mut count = None;
    let mut frame_time = None;
    let mut i = 0;
    while count.is_none() || frame_time.is_none() {
        let Some(l) = lines.get(i) else {
            let what = if count.is_none() {
                "'Frames:'"
            } else {
                "'Frame Time:'"
            };
            return Err(Error::parse(
                at(motion_line + i),
                format!("file ends before the {what} line of the MOTION section"),
            ));
        };
        let line_no = motion_line + 1 + i;
        i += 1;
        if l.trim().is_empty() {
            continue;
        }
        match header(l, line_no)? {
            Some(Header::Frames(n)) if count.is_none() => count = Some(n),
            Some(Header::FrameTime(t)) if frame_time.is_none() => frame_time = Some(t),
            Some(_) => return Err(Error::parse(at(line_no), "repeated MOTION header line")),
            None => {
                return Err(Error::parse(
                    at(line_no),
                    format!(
                        "expected 'Frames:' or 'Frame Time:', found '{}'",
                        excerpt(l.trim())
                    ),
                ))
            }
        }
    }
    let (count, frame_time) = (count.unwrap_or(0), frame_time.unwrap_or(1.0));

    // Column layout: (joint, channel) per value on a frame line.
    let columns: Vec<(usize, Channel)> = joints
        .iter()
        .enumerate()
        .flat_map(|(j, r)| r.channels.iter().map(move |&c| (j, c)))
        .collect();
    let n_values = columns.len();
    if n_values == 0 {
        return Err(Error::unsupported(
            at(motion_line),
            "the hierarchy declares no channels: nothing to animate",
        ));
    }
    let data = &lines[i..];
    // Never trust the declared count for allocation: at most one frame per line.
    let mut frames = Vec::with_capacity((count.min(data.len() as u64)) as usize);
    let mut values = vec![0.0f64; n_values];
    let mut rot = vec![DQuat::IDENTITY; joints.len()];
    // Largest |position channel − OFFSET| on each non-root joint, file units.
    let mut drift = vec![0.0f64; joints.len()];
    let root_offset = joints[0].offset;
    let mut k = 0;
    while (frames.len() as u64) < count {
        let Some(l) = data.get(k) else {
            return Err(Error::parse(
                at(motion_line + i + k),
                format!(
                    "file ends after {} of the {count} frames declared by 'Frames:'",
                    frames.len()
                ),
            ));
        };
        let line_no = motion_line + 1 + i + k;
        k += 1;
        if l.trim().is_empty() {
            continue;
        }
        let mut found = 0usize;
        for tok in l.split_whitespace() {
            if found < n_values {
                values[found] = number(tok, line_no, "channel value")?;
            }
            found += 1;
        }
        if found != n_values {
            let more = if found < n_values {
                "too few"
            } else {
                "too many"
            };
            return Err(Error::parse(
                at(line_no),
                format!("frame {} has {found} values, the hierarchy declares {n_values} channels ({more})", frames.len()),
            ));
        }
        rot.fill(DQuat::IDENTITY);
        let mut root_pos = root_offset;
        for (&(j, c), &v) in columns.iter().zip(&values) {
            match c {
                // Intrinsic composition in listed order: R = R_first * R_second * …
                Channel::Rotation(axis) => rot[j] *= axis_rotation(axis, v),
                Channel::Position(axis) if j == 0 => root_pos[axis] = v,
                Channel::Position(axis) => {
                    drift[j] = drift[j].max((v - joints[j].offset[axis]).abs())
                }
            }
        }
        let root_translation = (root_pos * metres_per_unit).as_vec3();
        if !root_translation.is_finite() {
            return Err(Error::invalid(
                at(line_no),
                "root position does not fit in 32-bit floats",
            ));
        }
        let local_rotations = rot
            .iter()
            .map(|q| q.normalize().as_quat())
            .collect::<Vec<Quat>>();
        debug_assert!(local_rotations.iter().all(|q| q.is_finite()));
        frames.push(Pose {
            local_rotations,
            root_translation,
        });
    }
    let rest: Vec<(usize, &str)> = data[k..]
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(n, l)| (motion_line + 1 + i + k + n, *l))
        .collect();
    if let Some(&(first, _)) = rest.first() {
        warnings.push(Warning::new(
            at(first),
            format!(
                "{} non-empty line(s) after the last declared frame ignored",
                rest.len()
            ),
        ));
    }
    for (j, d) in drift.iter().enumerate() {
        let d_m = d * metres_per_unit;
        if d_m > 1e-4 {
            warnings.push(Warning::new(
                at(joints[j].line),
                format!(
                    "position channels of non-root joint '{}' move it up to {d_m:.4} m from its OFFSET; the OFFSET is kept (a Pose translates only the root)",
                    joints[j].name
                ),
            ));
        }
    }
    Ok(Motion {
        frames,
        frame_time_s: frame_time as f32,
        warnings,
    })
}

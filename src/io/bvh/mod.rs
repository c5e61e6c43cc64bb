//! BVH (Biovision hierarchy) reader and writer.
//!
//! # Reading
//! [`parse`] turns BVH text into a [`Take`] in metres:
//! - **Rest pose**: the OFFSETs with zero rotations. `rest_local[i]` has an
//!   identity rotation and the OFFSET (scaled to metres) as translation.
//! - **End Sites** become joints named `<parent>_end` (they carry the tip
//!   length), with identity rotation in every frame.
//! - **Rotations**: any channel order per joint. BVH rotation channels are
//!   intrinsic, composed in listed order: `Zrotation a Xrotation b Yrotation c`
//!   gives `R = Rz(a) · Rx(b) · Ry(c)` acting on column vectors; this is the
//!   frame's `local_rotations[i]` (`parent_from_joint` rotation), degrees → radians.
//! - **Positions**: on the root (joint 0), each position channel *replaces*
//!   that component of the OFFSET (the common reading, as in Blender and
//!   three.js); missing components keep the OFFSET. On any other joint the
//!   OFFSET is kept, because a [`Pose`](crate::Pose) translates only the
//!   root; if the channel values move the joint more than 0.1 mm from its
//!   OFFSET a [`Warning`] says so.
//! - **Units**: [`BvhUnits::Auto`] detects them from the rest height (see
//!   [`detect_units`]); the decision is always recorded as the take's first
//!   warning (context `"BVH units"`) and returned by [`parse_with_units`].
//! - **Layout**: `ROOT` / `JOINT` names are the rest of their line (words
//!   joined by one space); a `CHANNELS` count and its names share one line;
//!   several `ROOT`s are accepted, but only joint 0 is translated by the
//!   frames (the others keep their OFFSET, as any non-root joint).
//! - **Text**: `\n`, `\r\n` or `\r` line ends, tabs and extra spaces, a UTF-8
//!   BOM; keywords and channel names case-insensitive; `Frames:` /
//!   `Frame Time:` with or without the colon or spaces.
//! - **Frames**: exactly one line per frame with one value per channel; a
//!   line with too few or too many values is an error. Non-empty lines after
//!   the declared frames are ignored with a warning. Blank lines are skipped.
//! - **Errors** name the line (`BVH line N: …`): truncated hierarchy, missing
//!   MOTION, bad or non-finite numbers (NaN and infinities are refused, not
//!   repaired), a file shorter than its declared frame count, more than
//!   [`MAX_JOINTS`] joints, a CHANNELS count that does not match its names,
//!   a frame time ≤ 0. Nothing panics on any input; memory is reserved from
//!   the file's size, never from its declared counts.
//!
//! # Writing
//! [`write()`] emits metres, XYZ position channels on roots and ZXY rotation
//! channels on every joint; `parse(write(t))` gives `t`'s poses within 1e-5.

mod hierarchy;
mod lex;
mod motion;
mod units;
mod write;

use glam::DVec3;

pub use hierarchy::MAX_JOINTS;
pub use units::{
    detect as detect_units, metres_per_unit, stature_from_chains, unit_label, UnitDecision,
    CMU_METRES_PER_UNIT, PLAUSIBLE_HEIGHT_M,
};
pub use write::{write, write_with_units, zxy_from_quat};

use crate::error::{Error, Result, Warning};
use crate::skeleton::{Skeleton, Transform};
use crate::take::{SourceFormat, Take};
use lex::{at, split_lines, tokens};

/// Length unit of a BVH file.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum BvhUnits {
    /// Detect from the rest pose's standing height (see [`detect_units`]).
    #[default]
    Auto,
    /// 1 unit = 1 m.
    Metres,
    /// 1 unit = 0.01 m.
    Centimetres,
    /// 1 unit = 0.0254 m (Second Life / OpenCollar poses).
    Inches,
    /// 1 unit = 0.001 m.
    Millimetres,
    /// 1 unit = this many metres (finite, > 0).
    Scale(f32),
}

/// Options for [`parse`].
#[derive(Clone, Debug, PartialEq)]
pub struct BvhOptions {
    /// Length unit of the file (default: detect).
    pub units: BvhUnits,
    /// Drop frame 0 (Second Life files start with a T-pose reference frame).
    pub drop_tpose_frame0: bool,
    /// Name of the take (usually the file stem; default `"bvh"`).
    pub name: String,
}

impl Default for BvhOptions {
    fn default() -> Self {
        Self {
            units: BvhUnits::Auto,
            drop_tpose_frame0: false,
            name: "bvh".into(),
        }
    }
}

/// Reads BVH text into a [`Take`] (skeleton in metres, see the module docs).
///
/// Errors: [`Error`] whose context is `BVH line N` for anything wrong in the
/// file, or `BVH options` for an invalid [`BvhUnits::Scale`].
pub fn parse(text: &str, opts: &BvhOptions) -> Result<Take> {
    parse_with_units(text, opts).map(|(t, _)| t)
}

/// Reads BVH bytes: as [`parse`], after refusing non-UTF-8 or binary data
/// (NUL bytes) with an error naming the line. A UTF-8 BOM is skipped.
pub fn parse_bytes(bytes: &[u8], opts: &BvhOptions) -> Result<Take> {
    let line_of = |pos: usize| 1 + bytes[..pos].iter().filter(|&&b| b == b'\n').count();
    if let Some(pos) = bytes.iter().position(|&b| b == 0) {
        return Err(Error::parse(
            at(line_of(pos)),
            "NUL byte: this is a binary file, not BVH text",
        ));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::parse(
            at(line_of(e.valid_up_to())),
            "not UTF-8 text: BVH files are plain text",
        )
    })?;
    parse(text, opts)
}

/// As [`parse`], also returning how lengths were converted to metres.
pub fn parse_with_units(text: &str, opts: &BvhOptions) -> Result<(Take, UnitDecision)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines = split_lines(text);
    let motion_idx = lines.iter().position(|l| {
        l.split_whitespace()
            .next()
            .is_some_and(|t| t.eq_ignore_ascii_case("MOTION"))
    });
    let h_end = motion_idx.unwrap_or(lines.len());
    let joints = hierarchy::parse_hierarchy(&tokens(&lines[..h_end], 1), h_end.max(1))?;
    let Some(motion_idx) = motion_idx else {
        return Err(Error::parse(
            at(lines.len()),
            "file ends without a MOTION section",
        ));
    };
    let motion_line = motion_idx + 1;
    if lines[motion_idx].split_whitespace().nth(1).is_some() {
        return Err(Error::parse(
            at(motion_line),
            "unexpected text after MOTION",
        ));
    }

    let decision = decide_units(&joints, opts.units)?;
    let k = units::metres_per_unit_f64(decision.units).unwrap_or(decision.metres_per_unit as f64);
    let mut warnings = vec![Warning::new("BVH units", decision.describe())];

    let m = motion::parse_motion(&lines[motion_idx + 1..], motion_line, &joints, k)?;
    warnings.extend(m.warnings);

    let mut names = Vec::with_capacity(joints.len());
    let mut seen = std::collections::HashSet::new();
    for j in &joints {
        let mut name = j.name.clone();
        let mut n = 2;
        while !seen.insert(name.clone()) {
            name = format!("{}_{n}", j.name);
            n += 1;
        }
        if name != j.name {
            warnings.push(Warning::new(
                at(j.line),
                format!("duplicate joint name '{}' renamed '{name}'", j.name),
            ));
        }
        names.push(name);
    }
    let mut rest_local = Vec::with_capacity(joints.len());
    for j in &joints {
        let t = (j.offset * k).as_vec3();
        if !t.is_finite() {
            return Err(Error::invalid(
                at(j.line),
                format!("OFFSET of '{}' does not fit in 32-bit floats", j.name),
            ));
        }
        rest_local.push(Transform::from_translation(t));
    }
    let parents = joints.iter().map(|j| j.parent).collect();
    let skeleton = Skeleton::new(names, parents, rest_local)
        .map_err(|e| Error::invalid("BVH hierarchy", e.to_string()))?;

    let mut frames = m.frames;
    if opts.drop_tpose_frame0 {
        if frames.is_empty() {
            warnings.push(Warning::new(
                at(motion_line),
                "drop_tpose_frame0: there is no frame to drop",
            ));
        } else {
            frames.remove(0);
        }
    }
    let take = Take {
        name: opts.name.clone(),
        format: SourceFormat::Bvh,
        skeleton,
        frame_time_s: m.frame_time_s,
        frames,
        humanoid_hints: Vec::new(),
        warnings,
    };
    Ok((take, decision))
}

/// Parses only the hierarchy of `text` and returns the unit decision
/// [`parse`] would make with `units` (for `inspect`).
pub fn detected_units(text: &str, units: BvhUnits) -> Result<UnitDecision> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines = split_lines(text);
    let h_end = lines
        .iter()
        .position(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|t| t.eq_ignore_ascii_case("MOTION"))
        })
        .unwrap_or(lines.len());
    let joints = hierarchy::parse_hierarchy(&tokens(&lines[..h_end], 1), h_end.max(1))?;
    decide_units(&joints, units)
}

/// Rest height in file units (Y extent of joint positions, zero rotations).
fn rest_height(joints: &[hierarchy::RawJoint]) -> f64 {
    let mut pos: Vec<DVec3> = Vec::with_capacity(joints.len());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for j in joints {
        let p = j.offset + j.parent.map_or(DVec3::ZERO, |p| pos[p]);
        lo = lo.min(p.y);
        hi = hi.max(p.y);
        pos.push(p);
    }
    hi - lo
}

fn decide_units(joints: &[hierarchy::RawJoint], units: BvhUnits) -> Result<UnitDecision> {
    let h = rest_height(joints) as f32;
    if units == BvhUnits::Auto {
        let stature = partial_stature(joints);
        let mut d = units::detect(stature.unwrap_or(h));
        d.rest_height_file_units = h;
        d.stature_file_units = stature;
        return Ok(d);
    }
    let m = units::metres_per_unit(units).ok_or_else(|| {
        Error::invalid(
            "BVH options",
            format!("invalid unit {units:?}: a scale must be finite and > 0"),
        )
    })?;
    Ok(UnitDecision {
        units,
        metres_per_unit: m,
        rest_height_file_units: h,
        confident: true,
        detected: false,
        stature_file_units: None,
    })
}

/// For a partial-body rest pose, the stature estimated from its chains
/// ([`units::stature_from_chains`]) in file units; `None` for a full body
/// or a hierarchy that does not map.
fn partial_stature(joints: &[hierarchy::RawJoint]) -> Option<f32> {
    let names = joints.iter().map(|j| j.name.clone()).collect();
    let parents = joints.iter().map(|j| j.parent).collect();
    let rest = joints
        .iter()
        .map(|j| Transform::from_translation(j.offset.as_vec3()))
        .collect();
    let sk = Skeleton::new(names, parents, rest).ok()?;
    let map = crate::skeleton::map_humanoid(&sk, &[], None).ok()?;
    units::stature_from_chains(&sk, &map)
}

/// Whether frame 0 looks like a reference T-pose prepended to the motion (the
/// Second Life convention): every rotation of frame 0 within 0.5° of the rest
/// (identity), while some later frame differs by more than 5°. Cheap: one pass.
pub fn frame0_looks_like_tpose(take: &Take) -> bool {
    let Some(f0) = take.frames.first() else {
        return false;
    };
    let near = |q: glam::Quat, deg: f32| q.angle_between(glam::Quat::IDENTITY) <= deg.to_radians();
    f0.local_rotations.iter().all(|&q| near(q, 0.5))
        && take.frames[1..]
            .iter()
            .any(|f| f.local_rotations.iter().any(|&q| !near(q, 5.0)))
}

#[cfg(test)]
mod tests;

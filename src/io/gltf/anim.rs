//! Animations: glTF samplers (LINEAR, STEP, CUBICSPLINE) and their sampling
//! into [`Take`] frames on the avatar's skeleton.
//!
//! Frame rate: when every sampler's keyframe times are uniformly spaced with
//! one common spacing between 1/240 s and 1/10 s (typical of VRMA and baked
//! exports), frames are taken at that spacing, so keys are reproduced
//! exactly; otherwise at 30 Hz. Frame `k` is at `k · dt` seconds; the last
//! frame is at the latest key time (rounded to the frame grid). Before the
//! first key and after the last one a channel holds its end value.
//!
//! Channels: rotations on joints become local rotations; a translation on
//! joint 0 becomes the root translation; a translation on a *trunk* joint
//! (the unbranched chain from joint 0 to the first branching joint, and the
//! hips with its ancestors — the hinted hips, VRMA puts the root motion
//! there, else the fork's child holding at least half of the joints) is folded into the root translation: its displacement
//! from its rest offset, rotated into the world by the frame's pose of its
//! parent, moves the whole body. Other translations (limb joints; a [`Pose`]
//! keeps rest offsets), scales and morph weights are ignored with a warning.

use glam::{Affine3A, Quat, Vec3, Vec4};

use ::gltf::json;
use json::animation::{Interpolation, Property};
use json::validation::Checked;

use super::read::read_f32;
use super::skin::{node_ctx, SkeletonInfo};
use crate::error::{Error, Result, Warning};
use crate::skeleton::{HumanBone, Pose};
use crate::take::{SourceFormat, Take};

/// Largest number of joint rotations (frames × joints) one take may hold
/// (8 Mi: 77 minutes of a 60-joint skeleton at 30 Hz, 128 MB).
const MAX_ROTATIONS: usize = 1 << 23;

/// A keyframe sampler with `N`-component values (3 for translation, 4 for
/// rotation quaternions `[x, y, z, w]`).
///
/// Invariants: `times` finite and non-decreasing, not empty; `values` has one
/// entry per time (three per time for CUBICSPLINE: in-tangent, value,
/// out-tangent, as glTF stores them).
#[derive(Clone, Debug, PartialEq)]
pub struct Sampler {
    /// Key times, seconds.
    pub times: Vec<f32>,
    /// Key values (see the invariants for CUBICSPLINE).
    pub values: Vec<Vec4>,
    /// How to interpolate between keys.
    pub interpolation: Interpolation,
}

impl Sampler {
    /// Checks the invariants, naming `what` in errors.
    pub fn new(
        times: Vec<f32>,
        values: Vec<Vec4>,
        interpolation: Interpolation,
        what: &str,
    ) -> Result<Self> {
        if times.is_empty() {
            return Err(Error::invalid(what, "sampler has no keyframes"));
        }
        if let Some(k) = times.iter().position(|t| !t.is_finite()) {
            return Err(Error::invalid(what, format!("key time {k} is not finite")));
        }
        if let Some(k) = times.windows(2).position(|w| w[1] < w[0]) {
            return Err(Error::invalid(
                what,
                format!(
                    "key times decrease at key {} ({} s after {} s)",
                    k + 1,
                    times[k + 1],
                    times[k]
                ),
            ));
        }
        let per = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if values.len() != times.len() * per {
            return Err(Error::invalid(
                what,
                format!(
                    "{} output values for {} keys ({:?} needs {} per key)",
                    values.len(),
                    times.len(),
                    interpolation,
                    per
                ),
            ));
        }
        Ok(Self {
            times,
            values,
            interpolation,
        })
    }

    fn value(&self, k: usize) -> Vec4 {
        if self.interpolation == Interpolation::CubicSpline {
            self.values[3 * k + 1]
        } else {
            self.values[k]
        }
    }

    /// The key interval around `t`: `(k, s)` with `t` between key `k` and
    /// `k + 1` at fraction `s` in [0, 1]; `None` outside the keys (clamped).
    fn locate(&self, t: f32) -> std::result::Result<(usize, f32), usize> {
        let n = self.times.len();
        if t <= self.times[0] {
            return Err(0);
        }
        if t >= self.times[n - 1] {
            return Err(n - 1);
        }
        // First key strictly after t; t > times[0] so k >= 1.
        let k = self.times.partition_point(|&x| x <= t);
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        Ok((k - 1, s))
    }

    /// Cubic Hermite per glTF Appendix C: `p(s) = (2s³−3s²+1)·v_k +
    /// (s³−2s²+s)·Δt·b_k + (−2s³+3s²)·v_{k+1} + (s³−s²)·Δt·a_{k+1}`, with
    /// `b_k` the out-tangent of key k and `a_{k+1}` the in-tangent of k+1.
    fn hermite(&self, k: usize, s: f32) -> Vec4 {
        let dt = self.times[k + 1] - self.times[k];
        let (s2, s3) = (s * s, s * s * s);
        let v0 = self.values[3 * k + 1];
        let b0 = self.values[3 * k + 2];
        let a1 = self.values[3 * (k + 1)];
        let v1 = self.values[3 * (k + 1) + 1];
        v0 * (2.0 * s3 - 3.0 * s2 + 1.0)
            + b0 * (dt * (s3 - 2.0 * s2 + s))
            + v1 * (-2.0 * s3 + 3.0 * s2)
            + a1 * (dt * (s3 - s2))
    }

    /// The value at `t` seconds, component-wise (LERP for LINEAR).
    pub fn sample_vec3(&self, t: f32) -> Vec3 {
        let v = match self.locate(t) {
            Err(k) => self.value(k),
            Ok((k, s)) => match self.interpolation {
                Interpolation::Step => self.value(k),
                Interpolation::Linear => self.value(k).lerp(self.value(k + 1), s),
                Interpolation::CubicSpline => self.hermite(k, s),
            },
        };
        v.truncate()
    }

    /// The rotation at `t` seconds: slerp (shortest arc) for LINEAR, the
    /// earlier key for STEP, the normalised Hermite curve for CUBICSPLINE.
    /// Always a unit quaternion (identity if the data is degenerate).
    pub fn sample_quat(&self, t: f32) -> Quat {
        let q = |v: Vec4| Quat::from_vec4(v);
        let r = match self.locate(t) {
            Err(k) => q(self.value(k)),
            Ok((k, s)) => match self.interpolation {
                Interpolation::Step => q(self.value(k)),
                Interpolation::Linear => q(self.value(k))
                    .normalize()
                    .slerp(q(self.value(k + 1)).normalize(), s),
                Interpolation::CubicSpline => q(self.hermite(k, s)),
            },
        };
        let l = r.length();
        if l.is_finite() && l > 1e-9 {
            r / l
        } else {
            Quat::IDENTITY
        }
    }
}

/// The common uniform key spacing of all samplers, if there is one in
/// [1/240, 1/10] s.
pub(crate) fn uniform_spacing(samplers: &[&Sampler]) -> Option<f32> {
    let mut dt: Option<f32> = None;
    for s in samplers {
        for w in s.times.windows(2) {
            let d = w[1] - w[0];
            match dt {
                None => dt = Some(d),
                Some(x) if (d - x).abs() <= 1e-3 * x.max(1e-3) + 2e-5 => {}
                Some(_) => return None,
            }
        }
    }
    dt.filter(|&d| (1.0 / 240.0 - 1e-6..=0.1 + 1e-6).contains(&d))
}

fn read_sampler(
    root: &json::Root,
    buffers: &[Vec<u8>],
    a: usize,
    si: usize,
    comps: usize,
) -> Result<Sampler> {
    let what = format!("glTF animation {a} sampler {si}");
    let s = root.animations[a]
        .samplers
        .get(si)
        .ok_or_else(|| Error::invalid(&what, "does not exist"))?;
    let interpolation = match s.interpolation {
        Checked::Valid(i) => i,
        Checked::Invalid => return Err(Error::parse(&what, "invalid interpolation")),
    };
    let wrap = |e: Error| Error::new(e.kind, format!("{what}: {}", e.context), e.message);
    let input = read_f32(root, buffers, s.input.value(), &[1]).map_err(wrap)?;
    let output = read_f32(root, buffers, s.output.value(), &[comps]).map_err(wrap)?;
    let values = (0..output.count())
        .map(|i| {
            let v = output.get(i);
            if comps == 3 {
                Vec4::new(v[0], v[1], v[2], 0.0)
            } else {
                Vec4::new(v[0], v[1], v[2], v[3])
            }
        })
        .collect();
    Sampler::new(input.values, values, interpolation, &what)
}

/// Everything the take builder needs about the avatar.
pub(crate) struct AnimCtx<'a> {
    pub root: &'a json::Root,
    pub buffers: &'a [Vec<u8>],
    pub info: &'a SkeletonInfo,
    pub hints: &'a [(HumanBone, usize)],
    pub format: SourceFormat,
    pub file_name: &'a str,
}

/// One take per animation of the document.
pub(crate) fn read_takes(c: &AnimCtx) -> Result<Vec<Take>> {
    (0..c.root.animations.len())
        .map(|a| read_take(c, a))
        .collect()
}

enum Target {
    Rotation(usize),
    Translation(usize),
}

fn read_take(c: &AnimCtx, a: usize) -> Result<Take> {
    let anim = &c.root.animations[a];
    let skeleton = &c.info.skeleton;
    let hips = c
        .hints
        .iter()
        .find(|(b, _)| *b == HumanBone::Hips)
        .map(|&(_, j)| j);
    let trunk = trunk_joints(skeleton, hips);
    let mut warnings = Vec::new();
    let mut channels: Vec<(Target, Sampler)> = Vec::new();
    let (mut off_joint, mut scales, mut morphs, mut other_t) = (0usize, 0usize, 0usize, 0usize);
    for (ci, ch) in anim.channels.iter().enumerate() {
        let node = ch.target.node.value();
        if node >= c.root.nodes.len() {
            return Err(Error::invalid(
                format!("glTF animation {a} channel {ci}"),
                format!(
                    "target node {node} is out of range ({} nodes)",
                    c.root.nodes.len()
                ),
            ));
        }
        let Some(joint) = c.info.joint_of_node.get(node).copied().flatten() else {
            off_joint += 1;
            continue;
        };
        let path = match ch.target.path {
            Checked::Valid(p) => p,
            Checked::Invalid => {
                return Err(Error::parse(
                    format!("glTF animation {a} channel {ci}"),
                    "invalid target path",
                ))
            }
        };
        let target = match path {
            Property::Rotation => Target::Rotation(joint),
            Property::Translation if joint == 0 || trunk.contains(&joint) => {
                Target::Translation(joint)
            }
            Property::Translation => {
                other_t += 1;
                continue;
            }
            Property::Scale => {
                scales += 1;
                continue;
            }
            Property::MorphTargetWeights => {
                morphs += 1;
                continue;
            }
        };
        let comps = if matches!(target, Target::Rotation(_)) {
            4
        } else {
            3
        };
        let sampler =
            read_sampler(c.root, c.buffers, a, ch.sampler.value(), comps).map_err(|e| {
                Error::new(
                    e.kind,
                    format!("{} (channel {ci}): {}", node_ctx(c.root, node), e.context),
                    e.message,
                )
            })?;
        channels.push((target, sampler));
    }
    let ctx = format!("glTF animation {a}");
    for (n, what) in [
        (
            off_joint,
            "channels target nodes that are not skeleton joints; skipped",
        ),
        (scales, "scale channels ignored (poses keep rest scales)"),
        (morphs, "morph-weight channels ignored"),
        (
            other_t,
            "translation channels on non-trunk joints ignored (poses keep rest offsets)",
        ),
    ] {
        if n > 0 {
            warnings.push(Warning::new(&ctx, format!("{n} {what}")));
        }
    }
    let samplers: Vec<&Sampler> = channels.iter().map(|(_, s)| s).collect();
    let frame_time_s = uniform_spacing(&samplers).unwrap_or(1.0 / 30.0);
    let end = samplers
        .iter()
        .map(|s| *s.times.last().unwrap_or(&0.0))
        .fold(0.0f32, f32::max);
    let frames_f = (end / frame_time_s).round() + 1.0;
    let max_frames = MAX_ROTATIONS / skeleton.len().max(1);
    // Also rejects NaN (a NaN duration compares false).
    if frames_f.is_nan() || frames_f > max_frames as f32 {
        return Err(Error::invalid(
            &ctx,
            format!(
                "lasts {end} s: more than {max_frames} frames of {} joints",
                skeleton.len()
            ),
        ));
    }
    let n_frames = frames_f as usize;
    let rest = Pose::rest(skeleton);
    let mut scratch = vec![Affine3A::IDENTITY; skeleton.len()];
    let mut frames = Vec::with_capacity(n_frames);
    for k in 0..n_frames {
        let t = k as f32 * frame_time_s;
        let mut pose = rest.clone();
        let mut folded = false;
        for (target, s) in &channels {
            match *target {
                Target::Rotation(j) => pose.local_rotations[j] = s.sample_quat(t),
                Target::Translation(0) => pose.root_translation = s.sample_vec3(t),
                Target::Translation(_) => folded = true,
            }
        }
        if folded {
            // Trunk translations: each one's displacement from its rest
            // offset, taken to the world by its parent's linear part in this
            // frame, moves everything below it, i.e. the whole body.
            skeleton.world_transforms(&pose, &mut scratch);
            let mut shift = Vec3::ZERO;
            for (target, s) in &channels {
                if let Target::Translation(j) = *target {
                    if let (Some(p), true) = (skeleton.parents[j], j != 0) {
                        shift += scratch[p].matrix3
                            * (s.sample_vec3(t) - skeleton.rest_local[j].translation);
                    }
                }
            }
            pose.root_translation += shift;
        }
        frames.push(pose);
    }
    let name = match anim.name.as_deref() {
        Some(n) if !n.is_empty() => n.to_string(),
        _ if c.root.animations.len() == 1 => c.file_name.to_string(),
        _ => format!("{}#{a}", c.file_name),
    };
    Ok(Take {
        name,
        format: c.format,
        skeleton: skeleton.clone(),
        frame_time_s,
        frames,
        humanoid_hints: c.hints.to_vec(),
        warnings,
    })
}

/// Joints whose translation can be expressed as a root translation: the
/// unbranched chain from joint 0 down to (and including) the first joint
/// with several children, plus the hips and its ancestors. The hips is the
/// file's hint, else the fork's child holding at least half of the joints.
/// Moving any of them moves the whole body rigidly.
pub(crate) fn trunk_joints(
    skeleton: &crate::skeleton::Skeleton,
    hips: Option<usize>,
) -> Vec<usize> {
    let mut out = vec![0];
    let mut j = 0;
    loop {
        let kids = skeleton.children(j);
        if kids.len() != 1 {
            break;
        }
        j = kids[0];
        out.push(j);
    }
    // Without a named hips, the fork's child holding most of the skeleton
    // (at least half the joints) is taken for the hips: moving it moves the
    // body, and only small siblings (IK targets, props) are moved with it.
    let mut hips = hips;
    if hips.is_none() {
        let n = skeleton.len();
        let mut size = vec![1usize; n];
        for i in (1..n).rev() {
            if let Some(p) = skeleton.parents[i] {
                size[p] += size[i];
            }
        }
        hips = skeleton
            .children(j)
            .into_iter()
            .max_by_key(|&c| size[c])
            .filter(|&c| 2 * size[c] >= n);
    }
    let mut h = hips;
    while let Some(k) = h {
        if !out.contains(&k) {
            out.push(k);
        }
        h = skeleton.parents[k];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    fn v(x: f32) -> Vec4 {
        Vec4::new(x, 0.0, 0.0, 0.0)
    }

    #[test]
    fn linear_and_step_scalars() {
        // Keys 0 → 10 over [1, 3] s: LINEAR at 2 s is the midpoint 5; STEP holds 0.
        let lin = Sampler::new(
            vec![1.0, 3.0],
            vec![v(0.0), v(10.0)],
            Interpolation::Linear,
            "t",
        )
        .unwrap();
        assert_eq!(lin.sample_vec3(2.0).x, 5.0);
        assert_eq!(lin.sample_vec3(0.0).x, 0.0, "clamped before the first key");
        assert_eq!(lin.sample_vec3(9.0).x, 10.0, "clamped after the last key");
        let step = Sampler::new(
            vec![1.0, 3.0],
            vec![v(0.0), v(10.0)],
            Interpolation::Step,
            "t",
        )
        .unwrap();
        assert_eq!(step.sample_vec3(2.9).x, 0.0);
        assert_eq!(step.sample_vec3(3.0).x, 10.0);
    }

    #[test]
    fn cubic_spline_matches_hermite_closed_forms() {
        // Values 0 → 1 over 2 s with zero tangents: p(½) = ½ (Hermite symmetry).
        let keys = vec![v(0.0), v(0.0), v(0.0), v(0.0), v(1.0), v(0.0)];
        let s = Sampler::new(vec![0.0, 2.0], keys, Interpolation::CubicSpline, "t").unwrap();
        assert!((s.sample_vec3(1.0).x - 0.5).abs() < 1e-6);
        // At s = ¼: 3s² − 2s³ = 3/16 − 2/64 = 0.15625.
        assert!((s.sample_vec3(0.5).x - 0.15625).abs() < 1e-6);
        // Values 0 → 2 over 2 s with tangent 1 everywhere reproduce the line p(t) = t.
        let keys = vec![v(1.0), v(0.0), v(1.0), v(1.0), v(2.0), v(1.0)];
        let s = Sampler::new(vec![0.0, 2.0], keys, Interpolation::CubicSpline, "t").unwrap();
        for t in [0.3f32, 1.0, 1.7] {
            assert!((s.sample_vec3(t).x - t).abs() < 1e-5, "t = {t}");
        }
    }

    #[test]
    fn rotations_slerp_and_stay_unit() {
        // Identity → 90° about Y: halfway is 45° about Y.
        let q1 = Quat::from_rotation_y(FRAC_PI_2);
        let s = Sampler::new(
            vec![0.0, 1.0],
            vec![Vec4::from(Quat::IDENTITY), Vec4::from(q1)],
            Interpolation::Linear,
            "t",
        )
        .unwrap();
        assert!(s
            .sample_quat(0.5)
            .abs_diff_eq(Quat::from_rotation_y(FRAC_PI_2 / 2.0), 1e-6));
        // CUBICSPLINE with zero tangents between the same keys: normalised,
        // and by symmetry also the 45° rotation at the midpoint.
        let z = Vec4::ZERO;
        let keys = vec![z, Vec4::from(Quat::IDENTITY), z, z, Vec4::from(q1), z];
        let c = Sampler::new(vec![0.0, 1.0], keys, Interpolation::CubicSpline, "t").unwrap();
        let m = c.sample_quat(0.5);
        assert!((m.length() - 1.0).abs() < 1e-6);
        assert!(m.abs_diff_eq(Quat::from_rotation_y(FRAC_PI_2 / 2.0), 1e-6));
    }

    #[test]
    fn bad_times_are_errors() {
        let one = vec![v(0.0), v(0.0)];
        assert!(Sampler::new(vec![1.0, 0.0], one.clone(), Interpolation::Linear, "t").is_err());
        assert!(
            Sampler::new(vec![0.0, f32::NAN], one.clone(), Interpolation::Linear, "t").is_err()
        );
        assert!(Sampler::new(vec![0.0, 1.0], one, Interpolation::CubicSpline, "t").is_err());
        assert!(Sampler::new(vec![], vec![], Interpolation::Step, "t").is_err());
    }

    #[test]
    fn uniform_spacing_detects_common_grid() {
        let a = Sampler::new(
            vec![0.0, 0.1, 0.2],
            vec![v(0.0); 3],
            Interpolation::Linear,
            "a",
        )
        .unwrap();
        let b = Sampler::new(vec![0.0, 0.1], vec![v(0.0); 2], Interpolation::Linear, "b").unwrap();
        assert!((uniform_spacing(&[&a, &b]).unwrap() - 0.1).abs() < 1e-6);
        let c = Sampler::new(vec![0.0, 0.05], vec![v(0.0); 2], Interpolation::Linear, "c").unwrap();
        assert_eq!(uniform_spacing(&[&a, &c]), None);
    }
}

#[cfg(test)]
mod fold_tests {
    use super::*;
    use crate::skeleton::{Skeleton, Transform};

    #[test]
    fn trunk_is_the_unbranched_chain_to_the_first_fork() {
        // 0 → 1 → 2 (fork: 3, 4): joints 0, 1, 2 move the whole body.
        let s = Skeleton::new(
            (0..5).map(|i| format!("j{i}")).collect(),
            vec![None, Some(0), Some(1), Some(2), Some(2)],
            vec![Transform::IDENTITY; 5],
        )
        .unwrap();
        assert_eq!(trunk_joints(&s, None), vec![0, 1, 2]);
        assert_eq!(trunk_joints(&s, Some(3)), vec![0, 1, 2, 3]);
        // 0 → 1 (fork: 2 with children 3, 4, 5; and 6): 2 holds 4 of 7 joints, the guessed hips.
        let s = Skeleton::new(
            (0..7).map(|i| format!("j{i}")).collect(),
            vec![None, Some(0), Some(1), Some(2), Some(2), Some(2), Some(1)],
            vec![Transform::IDENTITY; 7],
        )
        .unwrap();
        assert_eq!(trunk_joints(&s, None), vec![0, 1, 2]);
    }
}

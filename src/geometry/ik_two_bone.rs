//! Analytic two-bone IK (shoulder–elbow–wrist, hip–knee–ankle) with a pole
//! (swivel) target.
//!
//! [`solve_two_bone`] takes world positions and returns two world-space
//! *delta* rotations: `root_delta_ws`, to pre-multiply onto the root's world
//! rotation, and `mid_delta_ws`, to pre-multiply onto the mid joint's world
//! rotation *after* the root delta has been applied:
//!
//! ```text
//! world_rot'(root) = root_delta_ws * world_rot(root)
//! world_rot'(mid)  = mid_delta_ws * root_delta_ws * world_rot(mid)
//! ```
//!
//! [`apply_two_bone`] turns that into the two local rotations of a [`Pose`].
//!
//! Geometry: with `d` the root–target distance clamped to
//! `[|l1 − l2|, l1 + l2]`, the end goes to `root + d·u` (`u` towards the
//! target) and the mid joint to `root + l1 (cos α u + sin α v)`, where
//! `cos α = (l1² + d² − l2²) / (2 l1 d)` (law of cosines) and `v` is the
//! unit component of `pole − root` perpendicular to `u`: the mid joint lies
//! in the half-plane bounded by the root–target line that contains the pole.
//! The root delta maps the old upper-bone direction and bend-plane normal
//! onto the new ones, so the mid delta is a pure rotation about the new
//! bend-plane normal (a hinge), and the upper bone's twist follows the pole.

use glam::{Affine3A, Quat, Vec3};

use super::rotation::{rotation_between, rotation_from_frames, try_unit};
use crate::skeleton::{Pose, Skeleton};

/// Lengths below this (metres) count as zero.
const EPS_M: f32 = 1e-7;

/// World positions (metres) defining one two-bone IK problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneInput {
    /// Root joint (shoulder, hip), world.
    pub root_ws: Vec3,
    /// Mid joint (elbow, knee), world, current pose.
    pub mid_ws: Vec3,
    /// End joint (wrist, ankle), world, current pose.
    pub end_ws: Vec3,
    /// Where the end joint should go, world.
    pub target_ws: Vec3,
    /// Swivel target, world: the mid joint bends towards it.
    pub pole_ws: Vec3,
}

/// Options of [`solve_two_bone`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneOptions {
    /// Soft-limit start as a fraction of the full reach `l1 + l2`, in (0, 1].
    /// Above `s·L` the effective distance is eased as
    /// `s·L + (L − s·L)(1 − exp(−(d − s·L)/(L − s·L)))`, which approaches
    /// full extension asymptotically instead of snapping to it (removes the
    /// elbow "pop" when a target oscillates around full reach). `1.0`
    /// (the default) disables it; then reachable targets are met exactly.
    /// With the soft limit, targets beyond `s·L` are not met exactly and
    /// `reached` is false for them.
    pub soft_start: f32,
}

impl Default for TwoBoneOptions {
    fn default() -> Self {
        Self { soft_start: 1.0 }
    }
}

/// Result of [`solve_two_bone`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneSolution {
    /// World-space rotation to pre-multiply onto the root's world rotation.
    pub root_delta_ws: Quat,
    /// World-space rotation to pre-multiply onto the mid joint's world
    /// rotation after `root_delta_ws` has been applied to it.
    pub mid_delta_ws: Quat,
    /// New mid-joint position, world, metres.
    pub mid_ws: Vec3,
    /// New end-joint position, world, metres.
    pub end_ws: Vec3,
    /// Distance from the new end position to the target, metres.
    pub residual_m: f32,
    /// Whether the target was met (residual ≤ 1e-5 m + 1e-5 of the reach).
    /// False when the target lies beyond `l1 + l2` (then the chain is fully
    /// extended towards it) or closer than `|l1 − l2|` (then it is folded).
    pub reached: bool,
}

/// Joint indices of a two-bone chain in a [`Skeleton`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TwoBoneChain {
    /// Root joint (shoulder, hip).
    pub root: usize,
    /// Mid joint (elbow, knee): a descendant of `root`.
    pub mid: usize,
    /// End joint (wrist, ankle): a descendant of `mid`.
    pub end: usize,
}

/// Solves the two-bone problem `input` (see the module docs for the
/// geometry and the meaning of the returned deltas).
///
/// Bone lengths are the current distances root–mid and mid–end. Degenerate
/// inputs give finite results: a target at the root keeps the current
/// root→end direction (else root→mid, else +Y); a pole on the root–target
/// line keeps the current bend direction (else any perpendicular); a
/// zero-length upper bone aims the lower bone; a zero-length lower bone
/// aims the upper bone. Accuracy for reachable targets: the end lands within
/// a few f32 ulps of the reach (≈1e-6 m at arm scale).
pub fn solve_two_bone(input: &TwoBoneInput, options: &TwoBoneOptions) -> TwoBoneSolution {
    let TwoBoneInput {
        root_ws: a,
        mid_ws: b,
        end_ws: c,
        target_ws: t,
        pole_ws: p,
    } = *input;
    let (upper, lower) = (b - a, c - b);
    let (l1, l2) = (upper.length(), lower.length());
    let reach = l1 + l2;

    // Direction towards the target, with fallbacks for a target at the root.
    let to_target = t - a;
    let d = to_target.length();
    let u = try_unit(to_target)
        .or_else(|| try_unit(c - a))
        .or_else(|| try_unit(upper))
        .unwrap_or(Vec3::Y);

    // Effective distance: soft limit, then clamp into the reachable shell.
    let mut d_eff = d;
    let s = options.soft_start;
    if s > 0.0 && s < 1.0 && reach > EPS_M {
        let ds = s * reach;
        let span = reach - ds;
        if d > ds {
            d_eff = ds + span * (1.0 - (-(d - ds) / span).exp());
        }
    }
    let d_eff = d_eff.clamp((l1 - l2).abs(), reach);

    // Bend direction ⟂ u, towards the pole.
    let perp = |w: Vec3| try_unit(w - u * w.dot(u));
    let v = perp(p - a)
        .or_else(|| perp(upper))
        .unwrap_or_else(|| u.any_orthonormal_vector());

    // New positions.
    let (cos_alpha, sin_alpha) = if l1 > EPS_M && d_eff > EPS_M {
        let cos = ((l1 * l1 + d_eff * d_eff - l2 * l2) / (2.0 * l1 * d_eff)).clamp(-1.0, 1.0);
        // sin α from Heron's formula, not √(1 − cos²): near full extension
        // cos α rounds to within an ulp of 1, and √(1 − cos²) then swings
        // by up to √(2·6e-8) ≈ 3.5e-4 (a 0.15 mm bend on a 0.45 m thigh)
        // from one frame to the next: a straight leg trembles. Heron's
        // factor (l1 + l2 − d) is exactly 0 at full reach and smooth near it.
        let heron = (l1 + l2 + d_eff) * (l2 - l1 + d_eff) * (l1 - l2 + d_eff) * (l1 + l2 - d_eff);
        let sin = (heron.max(0.0).sqrt() / (2.0 * l1 * d_eff)).min(1.0);
        (cos, sin)
    } else {
        // d_eff = 0 only when l1 = l2: folded flat, upper bone ⟂ u.
        (0.0, 1.0)
    };
    let upper_dir_new = (u * cos_alpha + v * sin_alpha).normalize_or(u);
    let mid_new = a + upper_dir_new * l1;
    let end_new = a + u * d_eff;

    // Root delta: map (old upper direction, old bend normal) onto the new
    // ones; the new bend normal is v × u (∝ upper' × lower' when bent).
    // A nearly straight chain's cross product is rounding noise (not ⟂ the
    // upper bone): below 1e-4 of l1·l2 (≈ 0.006°) treat the chain as straight.
    let bend = upper.cross(lower);
    let n_old = if bend.length() > 1e-4 * l1 * l2 {
        try_unit(bend)
    } else {
        None
    };
    let root_delta = match (try_unit(upper), n_old) {
        (Some(e1), Some(n_old)) if l2 > EPS_M => {
            rotation_from_frames(e1, n_old, upper_dir_new, v.cross(u).normalize())
        }
        (Some(e1), _) => rotation_between(e1, upper_dir_new),
        // No upper bone: the root aims the lower bone directly.
        (None, _) => rotation_between(c - a, end_new - a),
    };
    let lower_rotated = root_delta * lower;
    let mid_delta = if l1 > EPS_M {
        rotation_between(lower_rotated, end_new - mid_new)
    } else {
        Quat::IDENTITY
    };

    // Report the end actually produced by the rotations (not the ideal one).
    let end_ws = a + root_delta * upper + mid_delta * lower_rotated;
    let residual_m = end_ws.distance(t);
    TwoBoneSolution {
        root_delta_ws: root_delta,
        mid_delta_ws: mid_delta,
        mid_ws: a + root_delta * upper,
        end_ws,
        residual_m,
        reached: residual_m <= 1e-5 + 1e-5 * reach,
    }
}

/// Applies `solution` to `pose` for `chain`: rewrites the local rotations
/// of `chain.root` and `chain.mid` so that, after FK, their world rotations
/// are those documented on [`TwoBoneSolution`].
///
/// `world_from_joint` are the world transforms the solution was computed
/// from (FK of `pose`); joints between root and mid (e.g. twist bones) keep
/// their local rotations. Preconditions: `mid` descends from `root`
/// (`debug_assert!`); the chain's ancestors have uniform scale (rotations
/// are read from the affine matrices).
///
/// # Panics
/// If an index is out of range of `skeleton`, `pose` or `world_from_joint`.
pub fn apply_two_bone(
    skeleton: &Skeleton,
    world_from_joint: &[Affine3A],
    chain: TwoBoneChain,
    solution: &TwoBoneSolution,
    pose: &mut Pose,
) {
    debug_assert!(
        skeleton.is_ancestor(chain.root, chain.mid) && chain.root != chain.mid,
        "mid must descend from root"
    );
    let rot = |j: usize| world_from_joint[j].to_scale_rotation_translation().1;
    let parent_rot = |j: usize| skeleton.parents[j].map_or(Quat::IDENTITY, rot);
    let rd = solution.root_delta_ws;
    // Root: local' = parent⁻¹ · rd · world(root).
    let root_parent = parent_rot(chain.root);
    pose.local_rotations[chain.root] = (root_parent.inverse() * rd * rot(chain.root)).normalize();
    // Mid: its parent is root or a descendant of root, so the parent's new
    // world rotation is rd · parent; local' = (rd·P)⁻¹ · md · rd · world(mid).
    let mid_parent_new = rd * parent_rot(chain.mid);
    pose.local_rotations[chain.mid] =
        (mid_parent_new.inverse() * solution.mid_delta_ws * rd * rot(chain.mid)).normalize();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;
    use crate::skeleton::Transform;

    fn input(a: Vec3, b: Vec3, c: Vec3, t: Vec3, p: Vec3) -> TwoBoneInput {
        TwoBoneInput {
            root_ws: a,
            mid_ws: b,
            end_ws: c,
            target_ws: t,
            pole_ws: p,
        }
    }

    /// Applies the deltas to the bone vectors directly (independent of the
    /// solver's own reported positions).
    fn rebuild(i: &TwoBoneInput, s: &TwoBoneSolution) -> (Vec3, Vec3) {
        let mid = i.root_ws + s.root_delta_ws * (i.mid_ws - i.root_ws);
        let end = mid + s.mid_delta_ws * (s.root_delta_ws * (i.end_ws - i.mid_ws));
        (mid, end)
    }

    #[test]
    fn a_chain_at_full_reach_is_exactly_straight() {
        // At |target − root| ≥ l1 + l2 the chain is fully extended: the
        // mid joint lies on the root–target line. sin α = √(1 − cos²α)
        // turned cos α's last-ulp rounding into a bend of up to ~0.15 mm on
        // a leg (a straight leg trembled from frame to frame); Heron's
        // factor (l1 + l2 − d) is exactly 0 at the clamp.
        let mut rng = Rng(7);
        for _ in 0..500 {
            let (l1, l2) = (rng.range(0.2, 0.5), rng.range(0.2, 0.5));
            let a = rng.vec3(1.0);
            let dir = rng.unit();
            let b = a + rng.unit() * l1;
            let c = b + rng.unit() * l2;
            let reach = a.distance(b) + b.distance(c);
            let t = a + dir * reach * rng.range(1.0, 1.2);
            let s = solve_two_bone(
                &input(a, b, c, t, a + rng.vec3(1.0)),
                &TwoBoneOptions::default(),
            );
            let off_line = (s.mid_ws - a).cross(dir).length();
            assert!(
                off_line < 2e-6,
                "mid {off_line} m off the line (l1 {l1}, l2 {l2})"
            );
        }
    }

    #[test]
    fn right_angle_elbow_at_sqrt2() {
        // l1 = l2 = 1 and |target| = √2: 1² + 1² = (√2)², so by Pythagoras
        // the angle at the elbow is 90°.
        let i = input(
            Vec3::ZERO,
            Vec3::X,
            Vec3::X * 2.0,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
        );
        let s = solve_two_bone(&i, &TwoBoneOptions::default());
        let (mid, end) = rebuild(&i, &s);
        assert!(s.reached && end.distance(i.target_ws) < 1e-6);
        let angle = (mid - i.root_ws).angle_between(end - mid);
        assert!(
            (angle.to_degrees() - 90.0).abs() < 1e-3,
            "{}",
            angle.to_degrees()
        );
        // The pole (1, -1, 0) puts the elbow at (1, 0, 0): the only point at
        // distance 1 from both the root and the target on the pole side.
        assert!(mid.abs_diff_eq(Vec3::X, 1e-6));
    }

    #[test]
    fn random_reachable_targets_are_met_and_pole_respected() {
        let mut r = Rng(21);
        for _ in 0..2000 {
            let a = r.vec3(1.0);
            let (l1, l2) = (r.range(0.1, 1.0), r.range(0.1, 1.0));
            let b = a + r.unit() * l1;
            let c = b + r.unit() * l2;
            // Target strictly inside the reachable shell.
            let lo = (l1 - l2).abs();
            let dist = r.range(lo + 0.01 * (l1 + l2), 0.99 * (l1 + l2));
            let dir = r.unit();
            let t = a + dir * dist;
            let p = a + r.vec3(2.0);
            let i = input(a, b, c, t, p);
            let s = solve_two_bone(&i, &TwoBoneOptions::default());
            let (mid, end) = rebuild(&i, &s);
            assert!(end.distance(t) < 1e-5, "residual {}", end.distance(t));
            assert!(s.reached);
            // Bone lengths preserved (rotations only).
            assert!(
                ((mid - a).length() - l1).abs() < 1e-5 && ((end - mid).length() - l2).abs() < 1e-5
            );
            // Pole side: the elbow's offset from the root–target line points
            // the same way as the pole's offset (non-negative dot product).
            let off = |x: Vec3| (x - a) - dir * (x - a).dot(dir);
            if off(p).length() > 1e-3 {
                assert!(off(mid).dot(off(p)) >= -1e-5);
            }
            // Hinge: the mid delta rotates about the new bend normal.
            let axis = Vec3::new(s.mid_delta_ws.x, s.mid_delta_ws.y, s.mid_delta_ws.z);
            let normal = (mid - a).cross(end - mid);
            if axis.length() > 1e-3 && normal.length() > 1e-3 {
                assert!(axis.normalize().cross(normal.normalize()).length() < 1e-2);
            }
        }
    }

    #[test]
    fn unreachable_is_fully_extended_towards_target() {
        // Beyond l1 + l2 the closest pose is the straight chain along
        // root→target: end at root + (l1 + l2)·u.
        let i = input(
            Vec3::ZERO,
            Vec3::Y,
            Vec3::new(0.0, 1.0, 0.5),
            Vec3::new(3.0, 0.0, 4.0),
            Vec3::Y,
        );
        let s = solve_two_bone(&i, &TwoBoneOptions::default());
        let (mid, end) = rebuild(&i, &s);
        let u = Vec3::new(0.6, 0.0, 0.8);
        assert!(!s.reached);
        assert!(end.abs_diff_eq(u * 1.5, 1e-5) && mid.abs_diff_eq(u, 1e-5));
        assert!((s.residual_m - 3.5).abs() < 1e-5);
    }

    #[test]
    fn too_close_is_folded() {
        // l1 = 1, l2 = 0.4, target at 0.1 < |l1 − l2| = 0.6: folded, end at
        // root + 0.6·u, mid at root + 1·u.
        let i = input(
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 0.4, 0.0),
            Vec3::new(0.0, 0.0, 0.1),
            Vec3::Y,
        );
        let s = solve_two_bone(&i, &TwoBoneOptions::default());
        let (mid, end) = rebuild(&i, &s);
        assert!(!s.reached);
        assert!(end.abs_diff_eq(Vec3::Z * 0.6, 1e-5) && mid.abs_diff_eq(Vec3::Z, 1e-5));
    }

    #[test]
    fn degenerate_inputs_are_finite() {
        let z = Vec3::ZERO;
        let cases = [
            // Target at the root (l1 = l2: folds flat).
            input(z, Vec3::X, Vec3::new(1.0, 1.0, 0.0), z, Vec3::Y),
            // Pole on the root–target line.
            input(z, Vec3::X, Vec3::X * 2.0, Vec3::Y, Vec3::Y * 3.0),
            // Pole at the root, straight chain.
            input(z, Vec3::X, Vec3::X * 2.0, Vec3::Y, z),
            // Zero-length upper bone.
            input(z, z, Vec3::X, Vec3::Y, Vec3::Z),
            // Zero-length lower bone.
            input(z, Vec3::X, Vec3::X, Vec3::Y * 0.5, Vec3::Z),
            // Everything coincident.
            input(z, z, z, z, z),
            // Target exactly at full reach along the current direction.
            input(z, Vec3::X, Vec3::X * 2.0, Vec3::X * 2.0, Vec3::Y),
        ];
        for i in cases {
            let s = solve_two_bone(&i, &TwoBoneOptions::default());
            assert!(
                s.root_delta_ws.is_finite() && s.mid_delta_ws.is_finite(),
                "{i:?}"
            );
            assert!(
                s.mid_ws.is_finite() && s.end_ws.is_finite() && s.residual_m.is_finite(),
                "{i:?}"
            );
        }
        // Zero-length upper bone: the lower bone (length 1) aims at the target.
        let s = solve_two_bone(&cases[3], &TwoBoneOptions::default());
        assert!(s.end_ws.abs_diff_eq(Vec3::Y, 1e-6) && s.reached);
        // Zero-length lower bone: the upper bone (1) aims, target at 0.5 unreachable.
        let s = solve_two_bone(&cases[4], &TwoBoneOptions::default());
        assert!(s.end_ws.abs_diff_eq(Vec3::Y, 1e-6) && !s.reached);
        // Full reach along the current line is met exactly with no rotation.
        let s = solve_two_bone(&cases[6], &TwoBoneOptions::default());
        assert!(s.reached && s.end_ws.abs_diff_eq(Vec3::X * 2.0, 1e-6));
    }

    #[test]
    fn soft_limit_eases_extension() {
        // s = 0.9, L = 2: at d = 1.8 nothing changes; at d = 2 the effective
        // distance is 1.8 + 0.2(1 − e⁻¹) ≈ 1.92642; it never exceeds 2.
        let o = TwoBoneOptions { soft_start: 0.9 };
        let base = |d: f32| {
            input(
                Vec3::ZERO,
                Vec3::X,
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::Z * d,
                Vec3::Y,
            )
        };
        let s = solve_two_bone(&base(1.8), &o);
        assert!(s.reached);
        let s = solve_two_bone(&base(2.0), &o);
        assert!(
            (s.end_ws.length() - (1.8 + 0.2 * (1.0 - (-1.0f32).exp()))).abs() < 1e-5 && !s.reached
        );
        let s = solve_two_bone(&base(50.0), &o);
        assert!(s.end_ws.length() <= 2.0 + 1e-6);
    }

    #[test]
    fn applies_to_a_pose() {
        // root → (twist) → mid → end with rotated rest frames and a parent:
        // after apply + FK the end joint sits on the target.
        let rest = vec![
            Transform::from_rotation_translation(
                Quat::from_rotation_y(0.4),
                Vec3::new(0.1, 1.4, 0.0),
            ),
            Transform::from_rotation_translation(
                Quat::from_rotation_z(-1.2),
                Vec3::new(0.2, 0.0, 0.0),
            ),
            Transform::from_rotation_translation(
                Quat::from_rotation_x(0.3),
                Vec3::new(0.0, 0.15, 0.0),
            ),
            Transform::from_rotation_translation(
                Quat::from_rotation_z(0.5),
                Vec3::new(0.0, 0.15, 0.0),
            ),
            Transform::from_translation(Vec3::new(0.0, 0.28, 0.0)),
        ];
        let names = (0..5).map(|i| format!("j{i}")).collect();
        let sk =
            Skeleton::new(names, vec![None, Some(0), Some(1), Some(2), Some(3)], rest).unwrap();
        let chain = TwoBoneChain {
            root: 1,
            mid: 3,
            end: 4,
        };
        let mut r = Rng(22);
        for _ in 0..200 {
            let mut pose = Pose::rest(&sk);
            for q in pose.local_rotations.iter_mut() {
                *q = (*q * Quat::from_scaled_axis(r.vec3(0.5))).normalize();
            }
            let mut w = vec![Affine3A::IDENTITY; 5];
            sk.world_transforms(&pose, &mut w);
            let pos = |w: &[Affine3A], j: usize| Vec3::from(w[j].translation);
            let (a, b, c) = (pos(&w, 1), pos(&w, 3), pos(&w, 4));
            let (l1, l2) = (a.distance(b), b.distance(c));
            let t = a + r.unit() * r.range((l1 - l2).abs() + 0.02, l1 + l2 - 0.02);
            let p = a + r.vec3(1.0);
            let s = solve_two_bone(&input(a, b, c, t, p), &TwoBoneOptions::default());
            apply_two_bone(&sk, &w, chain, &s, &mut pose);
            let mut w2 = vec![Affine3A::IDENTITY; 5];
            sk.world_transforms(&pose, &mut w2);
            assert!(
                pos(&w2, 4).distance(t) < 1e-4,
                "{}",
                pos(&w2, 4).distance(t)
            );
            assert!(pos(&w2, 3).distance(s.mid_ws) < 1e-4);
        }
    }

    #[test]
    fn invariant_under_rigid_motion_and_scale() {
        // Moving, rotating and uniformly scaling the whole problem moves the
        // solution the same way: positions map by x → k·R x + o, world deltas
        // conjugate by R (q → R q R⁻¹).
        let mut r = Rng(23);
        for _ in 0..300 {
            let i = input(
                r.vec3(1.0),
                r.vec3(1.0),
                r.vec3(1.0),
                r.vec3(1.5),
                r.vec3(1.5),
            );
            let (rot, o, k) = (r.quat(), r.vec3(3.0), r.range(0.2, 3.0));
            let m = |x: Vec3| rot * x * k + o;
            let j = input(
                m(i.root_ws),
                m(i.mid_ws),
                m(i.end_ws),
                m(i.target_ws),
                m(i.pole_ws),
            );
            let (s, t) = (
                solve_two_bone(&i, &TwoBoneOptions::default()),
                solve_two_bone(&j, &TwoBoneOptions::default()),
            );
            let tol = 1e-3 * (1.0 + k + o.length());
            assert!(m(s.end_ws).distance(t.end_ws) < tol && m(s.mid_ws).distance(t.mid_ws) < tol);
            assert!(
                (rot * s.root_delta_ws * rot.inverse())
                    .dot(t.root_delta_ws)
                    .abs()
                    > 1.0 - 1e-4
            );
            assert_eq!(s.reached, t.reached);
        }
    }
}

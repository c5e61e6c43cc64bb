//! Finger-chain IK with joint limits (paper §3.3.3: "an inverse kinematic
//! with the flexion determined by the effector–base joint distance and a
//! realignment based on the yaw–pitch of the target points").
//!
//! Model (all in the *base frame*, the MCP joint's frame when the finger is
//! straight, i.e. its rest frame): three straight segments of lengths
//! `l0, l1, l2` pointing along `r` (the rest direction) at zero angles;
//! `a` is the flexion axis, `n = a × r` the palmar direction (positive
//! flexion curls the tip towards `n`). The joints are
//! - MCP: `R_n(ψ) · R_a(φ)` — flexion `φ` about `a`, then abduction (yaw)
//!   `ψ` about the palm normal `n` (positive `ψ` moves the tip towards `−a`);
//! - PIP: `R_a(θ)` (flexion only);
//! - DIP: `R_a(θ_d)` with `θ_d = clamp(k·θ, dip limits)`, coupled to the PIP.
//!   `k = 2/3` by default: in the intact finger the DIP flexes about two
//!   thirds of the PIP through the oblique retinacular ligament (the
//!   classic θ_DIP ≈ ⅔ θ_PIP rule used in hand animation and robotics).
//!
//! Solution: the MCP–tip distance depends on `θ` only,
//! `D(θ)² = |l0 + l1 e^{iθ} + l2 e^{i(θ+θ_d)}|²`, strictly decreasing for
//! `θ ∈ [0, π/(1+k)]`; `θ` is found by bisection on that interval
//! intersected with the PIP limits (so the distance fixes the flexion).
//! Then the MCP pitch `φ` and yaw `ψ` realign the tip direction with the
//! target (two branches, the one inside the limits with the smaller
//! residual wins). Limits are always respected; a target reachable by the
//! coupled model within the limits is met exactly. Otherwise (too far, too
//! close, or a direction outside the MCP limits) the PIP angle is searched
//! (9-sample grid, then Brent's minimisation down to a 10 µm tip bracket)
//! for the smallest residual with the realigned, clamped MCP angles: a
//! close pose, not a proven global least-squares optimum over all four
//! angles.

use glam::{Affine3A, Quat, Vec3};

use super::rotation::try_unit;

/// PIP samples of the unreachable-target search's coarse grid: the
/// residual is unimodal in the PIP angle on the tests' targets (even 3
/// samples match the former 33), 9 keep a margin (see
/// [`solve_finger`]).
const SEARCH_SAMPLES: usize = 9;

/// The unreachable-target search stops once its bracket moves the tip by
/// less than this, metres.
const TIP_TOL_M: f32 = 1e-5;

/// Default DIP-per-PIP coupling ratio (see the module docs).
pub const DIP_PER_PIP: f32 = 2.0 / 3.0;

/// Joint limits of one finger, radians, as `(min, max)` with `min ≤ max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerLimits {
    /// MCP flexion (negative = hyperextension).
    pub mcp_flex: (f32, f32),
    /// MCP abduction (yaw about the palm normal).
    pub mcp_abd: (f32, f32),
    /// PIP flexion (for the thumb: its MCP).
    pub pip_flex: (f32, f32),
    /// DIP flexion (for the thumb: its IP joint).
    pub dip_flex: (f32, f32),
}

impl Default for FingerLimits {
    /// Long fingers (index–little), from typical active ranges of motion:
    /// MCP −20°…90° flexion, ±20° abduction, PIP 0…100°, DIP 0…80°.
    fn default() -> Self {
        let d = f32::to_radians;
        Self {
            mcp_flex: (d(-20.0), d(90.0)),
            mcp_abd: (d(-20.0), d(20.0)),
            pip_flex: (d(0.0), d(100.0)),
            dip_flex: (d(0.0), d(80.0)),
        }
    }
}

impl FingerLimits {
    /// The thumb (chain CMC/metacarpal → MCP → IP): CMC −20°…50° flexion and
    /// ±40° abduction, MCP 0…60°, IP −10°…80°.
    pub fn thumb() -> Self {
        let d = f32::to_radians;
        Self {
            mcp_flex: (d(-20.0), d(50.0)),
            mcp_abd: (d(-40.0), d(40.0)),
            pip_flex: (d(0.0), d(60.0)),
            dip_flex: (d(-10.0), d(80.0)),
        }
    }
}

/// Geometry of one finger in its base frame (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerChain {
    /// Segment lengths MCP→PIP, PIP→DIP, DIP→tip, metres (≥ 0).
    pub segment_lengths_m: [f32; 3],
    /// Flexion axis `a` in the base frame (unit, ⟂ `rest_direction_bs`).
    pub flexion_axis_bs: Vec3,
    /// Direction of the straight finger in the base frame (unit).
    pub rest_direction_bs: Vec3,
    /// DIP flexion per PIP flexion (default [`DIP_PER_PIP`]).
    pub dip_per_pip: f32,
}

/// Joint angles of a finger, radians.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FingerAngles {
    /// MCP flexion `φ`.
    pub mcp_flex: f32,
    /// MCP abduction `ψ`.
    pub mcp_abd: f32,
    /// PIP flexion `θ`.
    pub pip_flex: f32,
    /// DIP flexion `θ_d`.
    pub dip_flex: f32,
}

/// Result of [`solve_finger`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerSolution {
    /// The joint angles (within the limits).
    pub angles: FingerAngles,
    /// Rotation of each joint relative to its parent segment, expressed in
    /// the base frame (MCP, PIP, DIP). For a skeleton whose joint frames are
    /// not the base frame use [`FingerSolution::pose_local_rotations`].
    pub local_rotations_bs: [Quat; 3],
    /// Fingertip position reached, world, metres.
    pub tip_ws: Vec3,
    /// Distance from `tip_ws` to the target, metres.
    pub residual_m: f32,
    /// Whether `residual_m ≤ 1e-5 m` (plus 1e-4 of the finger length).
    pub reached: bool,
}

impl FingerSolution {
    /// Local rotations to store in a [`crate::Pose`] for the MCP, PIP and DIP
    /// joints, given their rest local rotations `rest_local` (parent_from_joint)
    /// — assuming the base frame is the MCP's rest frame
    /// (`world_from_base = world_from_parent(mcp) · rest_local(mcp)`) and that
    /// the rest pose is the straight finger.
    ///
    /// Identity: the world rotation of joint j becomes
    /// `B · d0 ⋯ dj · B⁻¹ · world_rest(j)` with `B` the base rotation and
    /// `d` the base-frame rotations, i.e. `[r0·d0, d1·r1, r1⁻¹·d2·r1·r2]`.
    pub fn pose_local_rotations(&self, rest_local: [Quat; 3]) -> [Quat; 3] {
        let [r0, r1, r2] = rest_local;
        let [d0, d1, d2] = self.local_rotations_bs;
        [
            (r0 * d0).normalize(),
            (d1 * r1).normalize(),
            (r1.inverse() * d2 * r1 * r2).normalize(),
        ]
    }
}

/// Tip position in the base frame for `angles` (forward kinematics of the
/// model in the module docs).
pub fn finger_tip_bs(chain: &FingerChain, angles: &FingerAngles) -> Vec3 {
    let [d0, d1, d2] = rotations(chain, angles);
    let [l0, l1, l2] = chain.segment_lengths_m;
    let r = chain.rest_direction_bs;
    d0 * (r * l0 + d1 * (r * l1 + d2 * (r * l2)))
}

fn rotations(chain: &FingerChain, g: &FingerAngles) -> [Quat; 3] {
    let a = chain.flexion_axis_bs;
    let n = a.cross(chain.rest_direction_bs);
    let mcp = Quat::from_axis_angle(n, g.mcp_abd) * Quat::from_axis_angle(a, g.mcp_flex);
    [
        mcp,
        Quat::from_axis_angle(a, g.pip_flex),
        Quat::from_axis_angle(a, g.dip_flex),
    ]
}

/// Solves the finger IK for `target_ws` (see the module docs).
///
/// `world_from_base` is the base frame (rigid: rotation + translation, the
/// translation being the MCP position). Preconditions (`debug_assert!`):
/// `flexion_axis_bs` and `rest_direction_bs` unit and orthogonal; limits
/// ordered. Never returns NaN for finite inputs; a target at the MCP gives
/// the most flexed pose with zero MCP angles (clamped into the limits).
/// Targets within f32 rounding (4 ε of the coordinates' magnitude) of the
/// straight finger's reach give exactly zero PIP/DIP flexion.
///
/// Cost: a reachable target takes one bisection (at most 40 steps, stopped
/// at f32 resolution) and one realignment; an unreachable one adds about 28
/// realignments (the PIP search: 9 grid samples, then Brent's steps),
/// each one planar sine–cosine pair, one arctangent and two to ten
/// closed-form tip errors (four more arctangents only when the target
/// direction is outside the MCP limits; no quaternions in the search).
pub fn solve_finger(
    world_from_base: &Affine3A,
    chain: &FingerChain,
    limits: &FingerLimits,
    target_ws: Vec3,
) -> FingerSolution {
    debug_assert!(
        chain.flexion_axis_bs.dot(chain.rest_direction_bs).abs() < 1e-3,
        "axis ⟂ rest direction"
    );
    let clamp = |x: f32, (lo, hi): (f32, f32)| x.clamp(lo, hi.max(lo));
    let k = chain.dip_per_pip;
    let [l0, l1, l2] = chain.segment_lengths_m;
    let dip_of = |pip: f32| clamp(k * pip, limits.dip_flex);
    // Planar tip (x along r, y along n) for PIP angle θ.
    let planar = |pip: f32| {
        let d = dip_of(pip);
        let (s1, c1) = pip.sin_cos();
        let (s2, c2) = (pip + d).sin_cos();
        (l0 + l1 * c1 + l2 * c2, l1 * s1 + l2 * s2)
    };
    let dist = |pip: f32| {
        let (x, y) = planar(pip);
        (x * x + y * y).sqrt()
    };

    let base_from_world = world_from_base.inverse();
    let t = base_from_world.transform_point3(target_ws);
    let d_target = t.length();

    // 1. Flexion from distance: bisection on the monotone interval.
    let lo = clamp(0.0, limits.pip_flex);
    let hi = clamp(std::f32::consts::PI / (1.0 + k.max(0.0)), limits.pip_flex).max(lo);
    // Near full reach D'(0) = 0, so a rounding error δ in the distance would
    // show as a spurious flexion √(2δ/c); targets within the rounding of the
    // base-frame transform of full reach count as at full reach.
    let tol = 4.0
        * f32::EPSILON
        * (target_ws.length() + Vec3::from(world_from_base.translation).length() + l0 + l1 + l2);
    let pip = if d_target >= dist(lo) - tol {
        lo
    } else if d_target <= dist(hi) {
        hi
    } else {
        let (mut a, mut b) = (lo, hi);
        for _ in 0..40 {
            let m = 0.5 * (a + b);
            // At f32 resolution `m` is `a` or `b`: once a step leaves the
            // bracket unchanged every later step repeats it, so stopping
            // there gives the same bits as running all 40.
            let (a0, b0) = (a, b);
            if dist(m) > d_target {
                a = m;
            } else {
                b = m;
            }
            if a.to_bits() == a0.to_bits() && b.to_bits() == b0.to_bits() {
                break;
            }
        }
        0.5 * (a + b)
    };
    // 2. Yaw–pitch realignment of the tip direction with the target, for a
    // given PIP angle; returns the clamped angles and the squared error.
    //
    // In the orthonormal basis (r, a, n) of the base frame the tip is closed
    // form: the PIP and DIP keep it in the (r, n) plane at p₀ = (px, py)
    // (`planar`); R_a(φ) turns (r, n) into (r cφ + n sφ, n cφ − r sφ)
    // (a × r = n, a × n = −r) and R_n(ψ) turns r into r cψ − a sψ
    // (n × r = −a), so with X = px cφ − py sφ, Y = px sφ + py cφ the tip is
    // (X cψ, −X sψ, Y) — what `finger_tip_bs` computes with quaternions,
    // without building them. Everything that does not depend on the PIP
    // angle (the branches' yaw, the limits' sines and cosines, the target
    // turned by each yaw bound) is computed once here.
    let r = chain.rest_direction_bs;
    let a = chain.flexion_axis_bs;
    let n = a.cross(r);
    let (tr, ta, tn) = (t.dot(r), t.dot(a), t.dot(n));
    let horiz = (tr * tr + ta * ta).sqrt();
    let has_dir = try_unit(t).is_some();
    let yaw_defined = horiz > 1e-9 * d_target.max(1e-30);
    let err_of = |px: f32, py: f32, (s_phi, c_phi): (f32, f32), (s_psi, c_psi): (f32, f32)| {
        let x = px * c_phi - py * s_phi;
        let y = px * s_phi + py * c_phi;
        let (er, ea, en) = (x * c_psi - tr, -x * s_psi - ta, y - tn);
        er * er + ea * ea + en * en
    };
    let (beta1, beta2) = (tn.atan2(horiz), tn.atan2(-horiz));
    // (sin, cos) of β₁ = atan2(tn, h) and β₂ = atan2(tn, −h), from the
    // components (no trigonometry in the search).
    let beta_sc = {
        let hn = (tn * tn + horiz * horiz).sqrt();
        if hn > 0.0 {
            [(tn / hn, horiz / hn), (tn / hn, -horiz / hn)]
        } else {
            [beta1.sin_cos(), beta2.sin_cos()]
        }
    };
    let psi1 = if yaw_defined { (-ta).atan2(tr) } else { 0.0 };
    let psi2 = if yaw_defined {
        wrap(psi1 + std::f32::consts::PI)
    } else {
        0.0
    };
    let branch_psi = if has_dir {
        [clamp(psi1, limits.mcp_abd), clamp(psi2, limits.mcp_abd)]
    } else {
        [clamp(0.0, limits.mcp_abd); 2]
    };
    // A branch whose yaw is not clamped (and whose pitch is not either, see
    // `realign`) meets the target direction exactly.
    let branch_psi_free = [
        has_dir && branch_psi[0] == psi1,
        has_dir && branch_psi[1] == psi2,
    ];
    let branch_psi_sc = branch_psi.map(f32::sin_cos);
    let phi_bounds = [limits.mcp_flex.0, limits.mcp_flex.1];
    let psi_bounds = [limits.mcp_abd.0, limits.mcp_abd.1];
    // Clamped like `consider` clamps (the upper bound never below the lower).
    let phi_bound_vals = phi_bounds.map(|b| clamp(b, limits.mcp_flex));
    let psi_bound_vals = psi_bounds.map(|b| clamp(b, limits.mcp_abd));
    let phi_bound_sc = phi_bound_vals.map(f32::sin_cos);
    let psi_bound_sc = psi_bound_vals.map(f32::sin_cos);
    let phi_raw_bound_sc = phi_bounds.map(f32::sin_cos);
    // The target turned by R_n(−ψ_b): its r component (a and n need no turn
    // for the best flexion about a, see `best_angle`).
    let t_local_r = psi_bounds.map(|b| {
        let (s, c) = b.sin_cos();
        tr * c - ta * s
    });
    // Clamps `raw` into `lim`, with its (sin, cos): `free` when `raw` is
    // inside, the precomputed bound's when clamped onto a bound.
    let clamp_sc = |raw: f32,
                    lim: (f32, f32),
                    vals: &[f32; 2],
                    scs: &[(f32, f32); 2],
                    free: (f32, f32)|
     -> (f32, (f32, f32), bool) {
        let v = clamp(raw, lim);
        if v == raw {
            (v, free, true)
        } else if v == vals[0] {
            (v, scs[0], false)
        } else if v == vals[1] {
            (v, scs[1], false)
        } else {
            (v, v.sin_cos(), false)
        }
    };
    // (sin, cos) of `best_angle(s, c)`.
    let unit_sc = |s: f32, c: f32| {
        let h = (s * s + c * c).sqrt();
        if h > 0.0 {
            (s / h, c / h)
        } else {
            (0.0, 1.0)
        }
    };
    let realign = |pip: f32| -> (FingerAngles, f32) {
        let dip = dip_of(pip);
        let (px, py) = planar(pip);
        // Starts in the limits, so a NaN cost (non-finite input) still
        // yields limit-respecting angles.
        let start = FingerAngles {
            mcp_flex: clamp(0.0, limits.mcp_flex),
            mcp_abd: clamp(0.0, limits.mcp_abd),
            pip_flex: pip,
            dip_flex: dip,
        };
        let mut best = (start, f32::INFINITY);
        // `phi`, `psi` already clamped; `sc` their (sin, cos).
        let mut consider = |phi: f32, phi_sc: (f32, f32), psi: f32, psi_sc: (f32, f32)| {
            let err = err_of(px, py, phi_sc, psi_sc);
            if err < best.1 {
                let angles = FingerAngles {
                    mcp_flex: phi,
                    mcp_abd: psi,
                    pip_flex: pip,
                    dip_flex: dip,
                };
                best = (angles, err);
            }
        };
        if !has_dir {
            let phi = start.mcp_flex;
            consider(phi, phi.sin_cos(), branch_psi[0], branch_psi_sc[0]);
            return best;
        }
        // β₀ = atan2(py, px) is the planar tip's direction; each branch's
        // pitch is β_b − β₀, whose (sin, cos) follow from the components.
        let beta0 = py.atan2(px);
        let d0 = (px * px + py * py).sqrt();
        let (s0, c0) = if d0 > 0.0 {
            (py / d0, px / d0)
        } else {
            (0.0, 1.0)
        };
        let mut exact = false;
        for (b, beta) in [beta1, beta2].into_iter().enumerate() {
            let (sb, cb) = beta_sc[b];
            let free = (sb * c0 - cb * s0, cb * c0 + sb * s0);
            let (phi, phi_sc, inside) = clamp_sc(
                wrap(beta - beta0),
                limits.mcp_flex,
                &phi_bound_vals,
                &phi_bound_sc,
                free,
            );
            consider(phi, phi_sc, branch_psi[b], branch_psi_sc[b]);
            exact |= inside && branch_psi_free[b];
        }
        // A branch inside both limits points the tip at the target: its
        // error is the distance mismatch (|D − d|)², which no other (φ, ψ)
        // can beat (rotations keep |tip| = D), so the edges are skipped.
        if exact {
            return best;
        }
        // When the direction lies outside the MCP limits the constrained
        // optimum is on an edge of the (φ, ψ) box: with one angle at a bound
        // the other is a rotation about a fixed axis, whose best value is
        // closed form (then clamped: the cost is a sinusoid of the angle).
        // Corners (the edge optimum when the unconstrained 1D angle is
        // outside the interval and the far endpoint is nearer on the circle).
        for i in 0..2 {
            for k in 0..2 {
                consider(
                    phi_bound_vals[i],
                    phi_bound_sc[i],
                    psi_bound_vals[k],
                    psi_bound_sc[k],
                );
            }
        }
        for i in 0..2 {
            // q = R_a(φ_b) p₀ = r X + n Y; the best yaw about n aligns
            // X r with the target's (r, a) part.
            let (s, c) = phi_raw_bound_sc[i];
            let x = px * c - py * s;
            let (ys, yc) = (-x * ta, x * tr);
            let (psi, psi_sc, _) = clamp_sc(
                best_angle(ys, yc),
                limits.mcp_abd,
                &psi_bound_vals,
                &psi_bound_sc,
                unit_sc(ys, yc),
            );
            consider(phi_bound_vals[i], phi_bound_sc[i], psi, psi_sc);
        }
        for k in 0..2 {
            // p₀ ⟂ a: the best flexion about a aligns p₀ with the
            // target's (r, n) part after undoing the yaw bound.
            let tl = t_local_r[k];
            let (fs, fc) = (px * tn - py * tl, px * tl + py * tn);
            let (phi, phi_sc, _) = clamp_sc(
                best_angle(fs, fc),
                limits.mcp_flex,
                &phi_bound_vals,
                &phi_bound_sc,
                unit_sc(fs, fc),
            );
            consider(phi, phi_sc, psi_bound_vals[k], psi_bound_sc[k]);
        }
        best
    };
    let mut best = realign(pip);

    // 3. Unreachable (distance out of range or direction clamped by the MCP
    // limits): search the PIP angle for the smallest residual instead — a
    // coarse grid, then Brent's minimisation around the best sample,
    // stopped once the bracket moves the tip by less than `TIP_TOL_M`.
    let tol_reached = 1e-5 + 1e-4 * (l0 + l1 + l2);
    if best.1.sqrt() > tol_reached && hi > lo {
        let step = (hi - lo) / (SEARCH_SAMPLES - 1) as f32;
        let mut k_best = 0;
        let mut grid_best = (best.0, f32::INFINITY);
        for k in 0..SEARCH_SAMPLES {
            let c = realign(lo + step * k as f32);
            if c.1 < grid_best.1 {
                (k_best, grid_best) = (k, c);
            }
        }
        let (mut x0, mut x1) = (
            lo + step * k_best.saturating_sub(1) as f32,
            (lo + step * (k_best + 1) as f32).min(hi),
        );
        // |∂tip/∂θ| ≤ l1 + (1 + |k|)·l2 (the DIP turns with the PIP), so a
        // bracket narrower than TIP_TOL_M / that bound changes the tip, hence
        // the residual, by less than TIP_TOL_M.
        let x_tol = TIP_TOL_M / (l1 + (1.0 + k.abs()) * l2).max(1e-6);
        // Brent's minimisation (parabolic steps through the three best
        // points, golden-section steps when a parabola is not trusted) on
        // [x0, x1], started from the grid's best sample; stops once the
        // bracket is about `x_tol` wide.
        const GOLDEN: f32 = 0.381_966;
        let xg = lo + step * k_best as f32;
        let (mut x, mut fx) = (xg, grid_best.1);
        let (mut w, mut fw, mut v, mut fv) = (x, fx, x, fx);
        let (mut d, mut e) = (0.0_f32, 0.0_f32);
        let mut at_x = grid_best;
        for _ in 0..40 {
            let m = 0.5 * (x0 + x1);
            let tol1 = (0.25 * x_tol).max(4.0 * f32::EPSILON * x.abs());
            let tol2 = 2.0 * tol1;
            if (x - m).abs() <= tol2 - 0.5 * (x1 - x0) {
                break;
            }
            let mut parabolic = false;
            if e.abs() > tol1 {
                let r = (x - w) * (fx - fv);
                let mut q = (x - v) * (fx - fw);
                let mut p = (x - v) * q - (x - w) * r;
                q = 2.0 * (q - r);
                if q > 0.0 {
                    p = -p;
                } else {
                    q = -q;
                }
                let e_prev = e;
                e = d;
                if p.abs() < (0.5 * q * e_prev).abs() && p > q * (x0 - x) && p < q * (x1 - x) {
                    d = p / q;
                    let u = x + d;
                    if u - x0 < tol2 || x1 - u < tol2 {
                        d = if x < m { tol1 } else { -tol1 };
                    }
                    parabolic = true;
                }
            }
            if !parabolic {
                e = if x < m { x1 - x } else { x0 - x };
                d = GOLDEN * e;
            }
            let u = if d.abs() >= tol1 {
                x + d
            } else if d > 0.0 {
                x + tol1
            } else {
                x - tol1
            };
            let at_u = realign(u);
            let fu = at_u.1;
            if fu <= fx {
                if u < x {
                    x1 = x;
                } else {
                    x0 = x;
                }
                (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
                at_x = at_u;
            } else {
                if u < x {
                    x0 = u;
                } else {
                    x1 = u;
                }
                if fu <= fw || w == x {
                    (v, fv, w, fw) = (w, fw, u, fu);
                } else if fu <= fv || v == x || v == w {
                    (v, fv) = (u, fu);
                }
            }
        }
        if at_x.1 < best.1 {
            best = at_x;
        }
    }
    let angles = best.0;
    let tip_ws = world_from_base.transform_point3(finger_tip_bs(chain, &angles));
    let residual_m = tip_ws.distance(target_ws);
    FingerSolution {
        angles,
        local_rotations_bs: rotations(chain, &angles),
        tip_ws,
        residual_m,
        reached: residual_m <= tol_reached,
    }
}

/// The angle `x` maximising `c cos x + s sin x`: `atan2(s, c)`, 0 when both
/// are 0. For a rotation `R_k(x)` about a unit axis `k` of a vector `q`
/// towards `t`, `c = q⊥·t` and `s = (k × q⊥)·t` with `q⊥` the part of `q`
/// perpendicular to `k`.
fn best_angle(s: f32, c: f32) -> f32 {
    if c == 0.0 && s == 0.0 {
        0.0
    } else {
        s.atan2(c)
    }
}

/// Wraps an angle into (−π, π].
fn wrap(x: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let y = (x + PI).rem_euclid(TAU) - PI;
    if y <= -PI {
        y + TAU
    } else {
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_rng::Rng;

    /// The solver as it was before the cheaper fallback (33-sample grid,
    /// 24 golden steps, full realignment with sines and arctangents): the
    /// reference the new search is compared against.
    fn reference_solve_finger(
        world_from_base: &Affine3A,
        chain: &FingerChain,
        limits: &FingerLimits,
        target_ws: Vec3,
    ) -> FingerSolution {
        debug_assert!(
            chain.flexion_axis_bs.dot(chain.rest_direction_bs).abs() < 1e-3,
            "axis ⟂ rest direction"
        );
        let clamp = |x: f32, (lo, hi): (f32, f32)| x.clamp(lo, hi.max(lo));
        let k = chain.dip_per_pip;
        let [l0, l1, l2] = chain.segment_lengths_m;
        let dip_of = |pip: f32| clamp(k * pip, limits.dip_flex);
        // Planar tip (x along r, y along n) for PIP angle θ.
        let planar = |pip: f32| {
            let d = dip_of(pip);
            let (s1, c1) = pip.sin_cos();
            let (s2, c2) = (pip + d).sin_cos();
            (l0 + l1 * c1 + l2 * c2, l1 * s1 + l2 * s2)
        };
        let dist = |pip: f32| {
            let (x, y) = planar(pip);
            (x * x + y * y).sqrt()
        };

        let base_from_world = world_from_base.inverse();
        let t = base_from_world.transform_point3(target_ws);
        let d_target = t.length();

        // 1. Flexion from distance: bisection on the monotone interval.
        let lo = clamp(0.0, limits.pip_flex);
        let hi = clamp(std::f32::consts::PI / (1.0 + k.max(0.0)), limits.pip_flex).max(lo);
        // Near full reach D'(0) = 0, so a rounding error δ in the distance would
        // show as a spurious flexion √(2δ/c); targets within the rounding of the
        // base-frame transform of full reach count as at full reach.
        let tol = 4.0
            * f32::EPSILON
            * (target_ws.length()
                + Vec3::from(world_from_base.translation).length()
                + l0
                + l1
                + l2);
        let pip = if d_target >= dist(lo) - tol {
            lo
        } else if d_target <= dist(hi) {
            hi
        } else {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..40 {
                let m = 0.5 * (a + b);
                if dist(m) > d_target {
                    a = m;
                } else {
                    b = m;
                }
            }
            0.5 * (a + b)
        };
        // 2. Yaw–pitch realignment of the tip direction with the target, for a
        // given PIP angle; returns the clamped angles and the squared error.
        //
        // In the orthonormal basis (r, a, n) of the base frame the tip is closed
        // form: the PIP and DIP keep it in the (r, n) plane at p₀ = (px, py)
        // (`planar`); R_a(φ) turns (r, n) into (r cφ + n sφ, n cφ − r sφ)
        // (a × r = n, a × n = −r) and R_n(ψ) turns r into r cψ − a sψ
        // (n × r = −a), so with X = px cφ − py sφ, Y = px sφ + py cφ the tip is
        // (X cψ, −X sψ, Y) — what `finger_tip_bs` computes with quaternions,
        // without building them. Everything that does not depend on the PIP
        // angle (the branches' yaw, the limits' sines and cosines, the target
        // turned by each yaw bound) is computed once here.
        let r = chain.rest_direction_bs;
        let a = chain.flexion_axis_bs;
        let n = a.cross(r);
        let (tr, ta, tn) = (t.dot(r), t.dot(a), t.dot(n));
        let horiz = (tr * tr + ta * ta).sqrt();
        let has_dir = try_unit(t).is_some();
        let yaw_defined = horiz > 1e-9 * d_target.max(1e-30);
        let err_of = |px: f32, py: f32, (s_phi, c_phi): (f32, f32), (s_psi, c_psi): (f32, f32)| {
            let x = px * c_phi - py * s_phi;
            let y = px * s_phi + py * c_phi;
            let (er, ea, en) = (x * c_psi - tr, -x * s_psi - ta, y - tn);
            er * er + ea * ea + en * en
        };
        let (beta1, beta2) = (tn.atan2(horiz), tn.atan2(-horiz));
        let psi1 = if yaw_defined { (-ta).atan2(tr) } else { 0.0 };
        let psi2 = if yaw_defined {
            wrap(psi1 + std::f32::consts::PI)
        } else {
            0.0
        };
        let branch_psi = if has_dir {
            [clamp(psi1, limits.mcp_abd), clamp(psi2, limits.mcp_abd)]
        } else {
            [clamp(0.0, limits.mcp_abd); 2]
        };
        let branch_psi_sc = branch_psi.map(f32::sin_cos);
        let phi_bounds = [limits.mcp_flex.0, limits.mcp_flex.1];
        let psi_bounds = [limits.mcp_abd.0, limits.mcp_abd.1];
        // Clamped like `consider` clamps (the upper bound never below the lower).
        let phi_bound_vals = phi_bounds.map(|b| clamp(b, limits.mcp_flex));
        let psi_bound_vals = psi_bounds.map(|b| clamp(b, limits.mcp_abd));
        let phi_bound_sc = phi_bound_vals.map(f32::sin_cos);
        let psi_bound_sc = psi_bound_vals.map(f32::sin_cos);
        // The target turned by R_n(−ψ_b): its r component (a and n need no turn
        // for the best flexion about a, see `best_angle`).
        let t_local_r = psi_bounds.map(|b| {
            let (s, c) = b.sin_cos();
            tr * c - ta * s
        });
        let realign = |pip: f32| -> (FingerAngles, f32) {
            let dip = dip_of(pip);
            let (px, py) = planar(pip);
            let beta0 = py.atan2(px);
            // Starts in the limits, so a NaN cost (non-finite input) still
            // yields limit-respecting angles.
            let start = FingerAngles {
                mcp_flex: clamp(0.0, limits.mcp_flex),
                mcp_abd: clamp(0.0, limits.mcp_abd),
                pip_flex: pip,
                dip_flex: dip,
            };
            let mut best = (start, f32::INFINITY);
            // `phi`, `psi` already clamped; `sc` their (sin, cos).
            let mut consider = |phi: f32, phi_sc: (f32, f32), psi: f32, psi_sc: (f32, f32)| {
                let err = err_of(px, py, phi_sc, psi_sc);
                if err < best.1 {
                    let angles = FingerAngles {
                        mcp_flex: phi,
                        mcp_abd: psi,
                        pip_flex: pip,
                        dip_flex: dip,
                    };
                    best = (angles, err);
                }
            };
            let branch_phi = if has_dir {
                [beta1 - beta0, beta2 - beta0]
            } else {
                [0.0; 2]
            };
            for b in 0..2 {
                let phi = clamp(wrap(branch_phi[b]), limits.mcp_flex);
                consider(phi, phi.sin_cos(), branch_psi[b], branch_psi_sc[b]);
            }
            // When the direction lies outside the MCP limits the constrained
            // optimum is on an edge of the (φ, ψ) box: with one angle at a bound
            // the other is a rotation about a fixed axis, whose best value is
            // closed form (then clamped: the cost is a sinusoid of the angle).
            if has_dir {
                // Corners (the edge optimum when the unconstrained 1D angle is
                // outside the interval and the far endpoint is nearer on the circle).
                for i in 0..2 {
                    for k in 0..2 {
                        consider(
                            phi_bound_vals[i],
                            phi_bound_sc[i],
                            psi_bound_vals[k],
                            psi_bound_sc[k],
                        );
                    }
                }
                for i in 0..2 {
                    // q = R_a(φ_b) p₀ = r X + n Y; the best yaw about n aligns
                    // X r with the target's (r, a) part.
                    let (s, c) = phi_bounds[i].sin_cos();
                    let x = px * c - py * s;
                    let psi = clamp(best_angle(-x * ta, x * tr), limits.mcp_abd);
                    consider(phi_bound_vals[i], phi_bound_sc[i], psi, psi.sin_cos());
                }
                for k in 0..2 {
                    // p₀ ⟂ a: the best flexion about a aligns p₀ with the
                    // target's (r, n) part after undoing the yaw bound.
                    let tl = t_local_r[k];
                    let phi = clamp(
                        best_angle(px * tn - py * tl, px * tl + py * tn),
                        limits.mcp_flex,
                    );
                    consider(phi, phi.sin_cos(), psi_bound_vals[k], psi_bound_sc[k]);
                }
            }
            best
        };
        let mut best = realign(pip);

        // 3. Unreachable (distance out of range or direction clamped by the MCP
        // limits): search the PIP angle for the smallest residual instead — a
        // 33-sample grid, then golden-section refinement around the best sample.
        let tol_reached = 1e-5 + 1e-4 * (l0 + l1 + l2);
        if best.1.sqrt() > tol_reached && hi > lo {
            const SAMPLES: usize = 33;
            let step = (hi - lo) / (SAMPLES - 1) as f32;
            let mut k_best = 0;
            let mut e_best = f32::INFINITY;
            for k in 0..SAMPLES {
                let e = realign(lo + step * k as f32).1;
                if e < e_best {
                    (k_best, e_best) = (k, e);
                }
            }
            let (mut x0, mut x1) = (
                lo + step * k_best.saturating_sub(1) as f32,
                (lo + step * (k_best + 1) as f32).min(hi),
            );
            let g = 0.618_034_f32;
            let (mut m0, mut m1) = (x1 - g * (x1 - x0), x0 + g * (x1 - x0));
            let (mut e0, mut e1) = (realign(m0).1, realign(m1).1);
            for _ in 0..24 {
                if e0 <= e1 {
                    (x1, m1, e1) = (m1, m0, e0);
                    m0 = x1 - g * (x1 - x0);
                    e0 = realign(m0).1;
                } else {
                    (x0, m0, e0) = (m0, m1, e1);
                    m1 = x0 + g * (x1 - x0);
                    e1 = realign(m1).1;
                }
            }
            for candidate in [realign(0.5 * (x0 + x1)), realign(lo + step * k_best as f32)] {
                if candidate.1 < best.1 {
                    best = candidate;
                }
            }
        }
        let angles = best.0;
        let tip_ws = world_from_base.transform_point3(finger_tip_bs(chain, &angles));
        let residual_m = tip_ws.distance(target_ws);
        FingerSolution {
            angles,
            local_rotations_bs: rotations(chain, &angles),
            tip_ws,
            residual_m,
            reached: residual_m <= tol_reached,
        }
    }

    fn index_chain() -> FingerChain {
        // An index finger pointing +X, flexing about −Z, so that
        // n = a × r = (−Z) × X = −Y: the palm faces down (−Y).
        FingerChain {
            segment_lengths_m: [0.045, 0.025, 0.02],
            flexion_axis_bs: -Vec3::Z,
            rest_direction_bs: Vec3::X,
            dip_per_pip: DIP_PER_PIP,
        }
    }

    fn base(r: &mut Rng) -> Affine3A {
        Affine3A::from_rotation_translation(r.quat(), r.vec3(1.0))
    }

    fn within(x: f32, (lo, hi): (f32, f32)) -> bool {
        x >= lo - 1e-6 && x <= hi + 1e-6
    }

    fn sample_angles(r: &mut Rng, c: &FingerChain, l: &FingerLimits) -> FingerAngles {
        let pip = r.range(l.pip_flex.0, l.pip_flex.1);
        FingerAngles {
            mcp_flex: r.range(l.mcp_flex.0, l.mcp_flex.1),
            mcp_abd: r.range(l.mcp_abd.0, l.mcp_abd.1),
            pip_flex: pip,
            dip_flex: (c.dip_per_pip * pip).clamp(l.dip_flex.0, l.dip_flex.1),
        }
    }

    #[test]
    fn straight_ahead_at_full_length_is_zero_flexion() {
        // The straight finger's tip is at base + (l0 + l1 + l2)·r; only
        // all-zero angles put it there (D(θ) < L for θ > 0).
        let mut r = Rng(31);
        let c = index_chain();
        for _ in 0..20 {
            let w = base(&mut r);
            let t = w.transform_point3(Vec3::X * 0.09);
            let s = solve_finger(&w, &c, &FingerLimits::default(), t);
            assert!(s.reached, "{}", s.residual_m);
            let g = s.angles;
            assert!(
                g.mcp_flex.abs() < 1e-4
                    && g.mcp_abd.abs() < 1e-4
                    && g.pip_flex.abs() < 1e-6
                    && g.dip_flex.abs() < 1e-6,
                "{g:?}"
            );
        }
    }

    #[test]
    fn limits_never_exceeded() {
        let mut r = Rng(32);
        let c = index_chain();
        for limits in [FingerLimits::default(), FingerLimits::thumb()] {
            for _ in 0..1000 {
                let w = base(&mut r);
                let t = w.transform_point3(r.vec3(0.15));
                let s = solve_finger(&w, &c, &limits, t);
                let g = s.angles;
                assert!(
                    within(g.mcp_flex, limits.mcp_flex) && within(g.mcp_abd, limits.mcp_abd),
                    "{g:?}"
                );
                assert!(
                    within(g.pip_flex, limits.pip_flex) && within(g.dip_flex, limits.dip_flex),
                    "{g:?}"
                );
                // Coupling holds exactly (clamped ⅔ rule).
                assert!(
                    (g.dip_flex
                        - (c.dip_per_pip * g.pip_flex).clamp(limits.dip_flex.0, limits.dip_flex.1))
                    .abs()
                        < 1e-6
                );
                assert!(s.tip_ws.is_finite() && s.residual_m.is_finite());
            }
        }
    }

    #[test]
    fn reachable_targets_are_reached() {
        // Targets made by FK of random in-limit angles are reachable by
        // construction, so the solver must meet them (possibly with other
        // angles: the yaw–pitch branch may differ).
        let mut r = Rng(33);
        let c = index_chain();
        for limits in [FingerLimits::default(), FingerLimits::thumb()] {
            for _ in 0..3000 {
                let w = base(&mut r);
                let g = sample_angles(&mut r, &c, &limits);
                let t = w.transform_point3(finger_tip_bs(&c, &g));
                let s = solve_finger(&w, &c, &limits, t);
                assert!(
                    s.residual_m < 1e-4,
                    "{} {g:?} → {:?}",
                    s.residual_m,
                    s.angles
                );
                assert!(s.reached);
            }
        }
    }

    #[test]
    fn rotations_reproduce_the_tip() {
        // Composing the returned base-frame rotations by hand must land on tip_ws.
        let mut r = Rng(34);
        let c = index_chain();
        let [l0, l1, l2] = c.segment_lengths_m;
        for _ in 0..200 {
            let w = base(&mut r);
            let s = solve_finger(
                &w,
                &c,
                &FingerLimits::default(),
                w.transform_point3(r.vec3(0.1)),
            );
            let [d0, d1, d2] = s.local_rotations_bs;
            let x = c.rest_direction_bs;
            let tip = d0 * (x * l0) + (d0 * d1) * (x * l1) + (d0 * d1 * d2) * (x * l2);
            assert!(w.transform_point3(tip).distance(s.tip_ws) < 1e-6);
        }
    }

    #[test]
    fn flexion_curls_towards_palm() {
        // n = a × r = −Y is the palmar side: a target at L·n (L the full
        // length) is met only by the straight finger flexed 90° at the MCP.
        let c = index_chain();
        let w = Affine3A::IDENTITY;
        let s = solve_finger(&w, &c, &FingerLimits::default(), Vec3::new(0.0, -0.09, 0.0));
        assert!(s.reached);
        assert!(
            (s.angles.mcp_flex - std::f32::consts::FRAC_PI_2).abs() < 1e-4
                && s.angles.pip_flex.abs() < 1e-6
        );
    }

    #[test]
    fn degenerate_targets_are_finite() {
        let c = index_chain();
        let w = Affine3A::from_translation(Vec3::new(0.2, 1.0, 0.0));
        for t in [
            Vec3::new(0.2, 1.0, 0.0),
            Vec3::new(0.2, 0.95, 0.0),
            Vec3::new(50.0, 1.0, 0.0),
        ] {
            let s = solve_finger(&w, &c, &FingerLimits::default(), t);
            assert!(s.tip_ws.is_finite() && s.local_rotations_bs.iter().all(|q| q.is_finite()));
        }
        // Zero-length segments.
        let z = FingerChain {
            segment_lengths_m: [0.0; 3],
            ..c
        };
        let s = solve_finger(&w, &z, &FingerLimits::default(), Vec3::ONE);
        assert!(s.tip_ws.is_finite());
    }

    #[test]
    fn pose_local_rotations_match_world_identity() {
        // Check the documented identity on a 4-joint chain parent→MCP→PIP→DIP
        // with arbitrary (straight-finger-consistent) rest rotations.
        let mut r = Rng(35);
        let c = index_chain();
        for _ in 0..50 {
            let parent = r.quat();
            let rest = [r.quat(), r.quat(), r.quat()];
            let s = solve_finger(
                &Affine3A::IDENTITY,
                &c,
                &FingerLimits::default(),
                r.vec3(0.08),
            );
            let local = s.pose_local_rotations(rest);
            let b = parent * rest[0];
            let world_rest = [b, b * rest[1], b * rest[1] * rest[2]];
            let world_new = [
                parent * local[0],
                parent * local[0] * local[1],
                parent * local[0] * local[1] * local[2],
            ];
            let [d0, d1, d2] = s.local_rotations_bs;
            let cum = [d0, d0 * d1, d0 * d1 * d2];
            for j in 0..3 {
                let want = b * cum[j] * b.inverse() * world_rest[j];
                assert!(want.dot(world_new[j]).abs() > 1.0 - 1e-5, "joint {j}");
            }
        }
    }

    #[test]
    fn cheap_search_matches_the_reference_on_unreachable_targets() {
        // The fallback search was made cheaper (fewer grid samples, Brent's
        // minimisation stopped at a 10 µm tip bracket, realignment without
        // trigonometry); on targets the coupled model cannot reach its
        // residual must stay within 0.1 mm (or 1 %) of the old search's,
        // with the angles inside the limits. Targets: uniform in a box
        // around the MCP, and reachable tips pushed 2–30 mm along a random
        // direction (a fingertip pressing into a surface).
        let mut r = Rng(37);
        let chains = [
            index_chain(),
            // A thumb-like chain, and a large finger on another axis.
            FingerChain {
                segment_lengths_m: [0.04, 0.032, 0.027],
                flexion_axis_bs: Vec3::Y,
                rest_direction_bs: Vec3::Z,
                dip_per_pip: DIP_PER_PIP,
            },
            FingerChain {
                segment_lengths_m: [0.07, 0.045, 0.03],
                flexion_axis_bs: Vec3::new(0.0, 0.6, 0.8),
                rest_direction_bs: Vec3::X,
                dip_per_pip: 0.5,
            },
        ];
        let (mut tested, mut worst) = (0, 0.0_f32);
        for c in chains {
            for limits in [FingerLimits::default(), FingerLimits::thumb()] {
                for i in 0..1500 {
                    let w = base(&mut r);
                    let t_bs = if i % 2 == 0 {
                        r.vec3(0.15)
                    } else {
                        let g = sample_angles(&mut r, &c, &limits);
                        finger_tip_bs(&c, &g) + r.unit() * r.range(0.002, 0.03)
                    };
                    let t = w.transform_point3(t_bs);
                    let old = reference_solve_finger(&w, &c, &limits, t);
                    if old.reached {
                        continue;
                    }
                    tested += 1;
                    let new = solve_finger(&w, &c, &limits, t);
                    let g = new.angles;
                    assert!(
                        within(g.mcp_flex, limits.mcp_flex)
                            && within(g.mcp_abd, limits.mcp_abd)
                            && within(g.pip_flex, limits.pip_flex)
                            && within(g.dip_flex, limits.dip_flex),
                        "{g:?}"
                    );
                    let slack = (1e-4_f32).max(0.01 * old.residual_m);
                    assert!(
                        new.residual_m <= old.residual_m + slack,
                        "new {} vs old {} ({c:?}, {limits:?}, target {t})",
                        new.residual_m,
                        old.residual_m
                    );
                    worst = worst.max(new.residual_m - old.residual_m);
                }
            }
        }
        // Enough unreachable targets for the comparison to mean something.
        assert!(tested > 3000, "{tested}");
        println!("{tested} unreachable targets, worst excess residual {worst} m");
    }

    #[test]
    fn unreachable_targets_get_the_closest_pip() {
        // For targets out of reach the solver searches the PIP angle; no PIP
        // angle on a fine grid (each with its realigned, clamped MCP) may
        // give a noticeably smaller residual, and the result never beats the
        // true geometric lower bound |d − clamp(d, D(hi), L)|.
        let mut r = Rng(36);
        let c = index_chain();
        let l = FingerLimits::default();
        for _ in 0..100 {
            let t = r.vec3(0.2);
            let s = solve_finger(&Affine3A::IDENTITY, &c, &l, t);
            if s.reached {
                continue;
            }
            for k in 0..=100 {
                let pip = l.pip_flex.1 * k as f32 / 100.0;
                let mut best = f32::INFINITY;
                for _ in 0..30 {
                    let g = FingerAngles {
                        mcp_flex: r.range(l.mcp_flex.0, l.mcp_flex.1),
                        mcp_abd: r.range(l.mcp_abd.0, l.mcp_abd.1),
                        pip_flex: pip,
                        dip_flex: (c.dip_per_pip * pip).clamp(l.dip_flex.0, l.dip_flex.1),
                    };
                    best = best.min(finger_tip_bs(&c, &g).distance(t));
                }
                // The MCP part is optimal for each PIP angle, and the PIP
                // search is fine, so no sample may beat the solver by more
                // than the PIP search resolution.
                assert!(
                    s.residual_m <= best + 1e-4,
                    "solver {} vs sample {best}",
                    s.residual_m
                );
            }
            let dist = |pip: f32| {
                finger_tip_bs(
                    &c,
                    &FingerAngles {
                        pip_flex: pip,
                        dip_flex: c.dip_per_pip * pip,
                        ..Default::default()
                    },
                )
                .length()
            };
            let lower = (t.length() - t.length().clamp(dist(l.pip_flex.1), dist(0.0))).abs();
            assert!(s.residual_m >= lower - 1e-6);
        }
    }
}

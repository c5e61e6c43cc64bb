//! Arm clearance (beyond the paper; off by default): after the limb loop,
//! each elbow swivels about the shoulder–wrist axis, which leaves the hand
//! where it is, to take the upper arm and forearm out of the avatar's own
//! trunk, neck, head and legs (k-DOP proxies), with a continuous cost and a
//! cross-frame continuity term. World metres, radians. Why it is off by
//! default, and the figures measured: `docs/clearance.md`.

use glam::{Affine3A, Quat, Vec3};

use super::rig::{limb_index, rotation_of, CharacterSetup, SolverRig, LIMB_COUNT};
use crate::egocentric::layout::{self, anchor_back, anchor_front};
use crate::egocentric::BodyModel;
use crate::skeleton::{Pose, Side, Skeleton};

/// Parameters of the arm clearance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClearanceParams {
    /// Largest swivel, radians.
    pub max_swivel_rad: f32,
    /// Scan step of the swivel search, radians.
    pub scan_step_rad: f32,
    /// Golden-section iterations on each half of the best scan bracket.
    pub refine_iterations: u8,
    /// Gap kept between an arm capsule and the body, metres (covers the
    /// minimiser's residual depth, see the module docs).
    pub margin_m: f32,
    /// Swivel cost: one radian weighs as much as this depth, metres.
    pub swivel_weight_m: f32,
    /// Widening of each left/right pair of trunk anchors about its midpoint
    /// (the anchors sit at 0.8 of the half-width: 1.25 reaches the sides).
    pub trunk_widen: f32,
    /// Neck capsule radius as a fraction of the head sphere's radius.
    pub neck_radius: f32,
    /// Time constant of the swivel's continuity term, seconds: with
    /// nothing in, a swivel relaxes to 0 like a first-order low-pass of
    /// this constant; while clearing, a change of the swivel by `Δ` in one
    /// frame of `dt` costs `(w Δ)² τ / dt` (see the module docs). 0: each
    /// frame on its own.
    pub swivel_time_constant_s: f32,
}

impl ClearanceParams {
    /// 1.2 rad at most, scanned every 0.1 rad, 10 golden-section steps per half-bracket,
    /// 5 mm margin, 5 cm per radian, trunk anchors widened 1.25×, neck
    /// radius half the head's, continuity time constant 0.1 s.
    pub const DEFAULT: ClearanceParams = ClearanceParams {
        max_swivel_rad: 1.2,
        scan_step_rad: 0.1,
        refine_iterations: 10,
        margin_m: 0.005,
        swivel_weight_m: 0.05,
        trunk_widen: 1.25,
        neck_radius: 0.5,
        swivel_time_constant_s: 0.1,
    };
}

impl Default for ClearanceParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Number of k-DOP directions: the faces, edges and corners of a cube.
pub const KDOP_DIRECTIONS: usize = 26;

/// The 26 unit directions `(i, j, k) / |(i, j, k)|`, `i, j, k ∈ {−1, 0, 1}`
/// not all zero.
pub const KDOP_DIRS: [Vec3; KDOP_DIRECTIONS] = {
    const S2: f32 = std::f32::consts::FRAC_1_SQRT_2;
    const S3: f32 = 0.577_350_26;
    let mut out = [Vec3::ZERO; KDOP_DIRECTIONS];
    let mut n = 0;
    let mut c: i32 = 0;
    while c < 27 {
        let (i, j, k) = (c / 9 - 1, c / 3 % 3 - 1, c % 3 - 1);
        let nz = (i != 0) as i32 + (j != 0) as i32 + (k != 0) as i32;
        if nz > 0 {
            let s = match nz {
                1 => 1.0,
                2 => S2,
                _ => S3,
            };
            out[n] = Vec3::new(i as f32 * s, j as f32 * s, k as f32 * s);
            n += 1;
        }
        c += 1;
    }
    out
};

/// A convex k-DOP: the intersection of the half-spaces `n_i · p ≤ c_i`
/// over [`KDOP_DIRS`] rotated into the world, with a bounding sphere for a
/// quick rejection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kdop {
    /// Unit outward face normals, world.
    pub normals: [Vec3; KDOP_DIRECTIONS],
    /// Face offsets `c_i`, metres.
    pub offsets: [f32; KDOP_DIRECTIONS],
    /// Centre of the points it was built from, world, metres.
    pub center: Vec3,
    /// Radius about `center` containing every point, metres.
    pub radius: f32,
}

impl Kdop {
    /// An empty k-DOP (every point outside, infinitely far).
    pub const EMPTY: Kdop = Kdop {
        normals: KDOP_DIRS,
        offsets: [f32::NEG_INFINITY; KDOP_DIRECTIONS],
        center: Vec3::ZERO,
        radius: f32::NEG_INFINITY,
    };

    /// The tightest k-DOP of `points` with directions [`KDOP_DIRS`] rotated
    /// by `frame` (unit). Contains every point (each on at least one face).
    /// Empty `points`: [`Kdop::EMPTY`].
    pub fn of_points(points: &[Vec3], frame: Quat) -> Kdop {
        if points.is_empty() {
            return Kdop::EMPTY;
        }
        let mut k = Kdop::EMPTY;
        let center = points.iter().copied().sum::<Vec3>() / points.len() as f32;
        for (i, d) in KDOP_DIRS.iter().enumerate() {
            let n = frame * *d;
            k.normals[i] = n;
            k.offsets[i] = points
                .iter()
                .map(|p| n.dot(*p))
                .fold(f32::NEG_INFINITY, f32::max);
        }
        k.center = center;
        k.radius = points
            .iter()
            .map(|p| p.distance(center))
            .fold(0.0, f32::max);
        k
    }

    /// Signed distance estimate of `p`, metres: `max_i (n_i·p − c_i)`.
    /// Inside (negative) it is exactly minus the depth to the nearest face;
    /// outside it is a lower bound of the true distance (exact off a face's
    /// middle). Continuous in `p`. Far from the points (beyond `radius +
    /// reach` from the centre) it returns `+∞` without evaluating the faces.
    #[inline]
    pub fn signed_distance_within(&self, p: Vec3, reach: f32) -> f32 {
        let r = self.radius + reach;
        if !(r >= 0.0) || p.distance_squared(self.center) > r * r {
            return f32::INFINITY;
        }
        let mut d = f32::NEG_INFINITY;
        for i in 0..KDOP_DIRECTIONS {
            d = d.max(self.normals[i].dot(p) - self.offsets[i]);
        }
        d
    }
}

/// A segment with a radius (an obstacle capsule), world, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start.
    pub a: Vec3,
    /// End.
    pub b: Vec3,
    /// Radius (negative: absent).
    pub radius: f32,
}

impl Segment {
    /// An absent obstacle.
    pub const ABSENT: Segment = Segment {
        a: Vec3::ZERO,
        b: Vec3::ZERO,
        radius: -1.0,
    };

    /// Signed distance from the capsule's surface to `p`, metres (negative
    /// inside); `+∞` when absent.
    #[inline]
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        if self.radius < 0.0 {
            return f32::INFINITY;
        }
        let ab = self.b - self.a;
        let l2 = ab.length_squared();
        let t = if l2 > 1e-12 {
            ((p - self.a).dot(ab) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        p.distance(self.a + ab * t) - self.radius
    }
}

/// The avatar's own body as the arms must not enter it (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacles {
    /// Chest, belly and pelvis pieces of the trunk.
    pub trunk: [Kdop; 3],
    /// Neck, head (a = b = the sphere's centre), left thigh, left shin,
    /// right thigh, right shin.
    pub round: [Segment; 6],
}

/// Trunk pieces: (front levels, back levels), inclusive ranges.
const PIECES: [((usize, usize), (usize, usize)); 3] =
    [((0, 2), (0, 1)), ((2, 3), (1, 2)), ((3, 4), (2, 3))];

impl Obstacles {
    /// Nothing to avoid.
    pub const NONE: Obstacles = Obstacles {
        trunk: [Kdop::EMPTY; 3],
        round: [Segment::ABSENT; 6],
    };

    /// The obstacles of `body` posed by `world` (the skeleton's world
    /// transforms). Allocation-free.
    ///
    /// # Panics
    /// If `world` has fewer entries than the body model's joints.
    pub fn build(body: &BodyModel, world: &[Affine3A], params: &ClearanceParams) -> Obstacles {
        let anchor = |k: usize| -> Vec3 {
            world[body.anchor_joint[k] as usize].transform_point3(body.anchor_offset_ls[k])
        };
        let widen = params.trunk_widen.max(0.0);
        let pair = |l: usize, r: usize| -> [Vec3; 2] {
            let (a, b) = (anchor(l), anchor(r));
            let m = 0.5 * (a + b);
            [m + (a - m) * widen, m + (b - m) * widen]
        };
        let mut out = Obstacles::NONE;
        for (k, &((f0, f1), (b0, b1))) in PIECES.iter().enumerate() {
            let mut pts = [Vec3::ZERO; 10];
            let mut n = 0;
            for lv in f0..=f1 {
                let p = pair(anchor_front(lv, Side::Left), anchor_front(lv, Side::Right));
                pts[n] = p[0];
                pts[n + 1] = p[1];
                n += 2;
            }
            for lv in b0..=b1 {
                let p = pair(anchor_back(lv, Side::Left), anchor_back(lv, Side::Right));
                pts[n] = p[0];
                pts[n + 1] = p[1];
                n += 2;
            }
            // The piece's frame: its middle front level's joint.
            let j = body.anchor_joint[anchor_front((f0 + f1).div_ceil(2), Side::Left)] as usize;
            out.trunk[k] = Kdop::of_points(&pts[..n], rotation_of(&world[j]));
        }
        let head_w = &world[body.head_joint as usize];
        let head_c = head_w.transform_point3(body.head_center_ls);
        let head_r = body.head_radius * crate::surface::uniform_scale(head_w);
        let top = 0.25
            * (anchor(anchor_front(0, Side::Left))
                + anchor(anchor_front(0, Side::Right))
                + anchor(anchor_back(0, Side::Left))
                + anchor(anchor_back(0, Side::Right)));
        out.round[0] = Segment {
            a: top,
            b: head_c,
            radius: params.neck_radius.max(0.0) * head_r,
        };
        out.round[1] = Segment {
            a: head_c,
            b: head_c,
            radius: head_r,
        };
        let legs = [
            layout::thigh(Side::Left),
            layout::shin(Side::Left),
            layout::thigh(Side::Right),
            layout::shin(Side::Right),
        ];
        for (k, id) in legs.into_iter().enumerate() {
            if let Some(s) = body.capsule_slot(id) {
                let w = &world[body.capsule_joint[s] as usize];
                out.round[2 + k] = Segment {
                    a: w.transform_point3(body.capsule_a_ls[s]),
                    b: w.transform_point3(body.capsule_b_ls[s]),
                    radius: body.capsule_radius[s] * crate::surface::uniform_scale(w),
                };
            }
        }
        out
    }

    /// Depth by which a ball of radius `rho` at `p` enters the obstacles,
    /// metres (≤ 0: clear by `−depth`; `−∞` with nothing near).
    #[inline]
    pub fn depth(&self, p: Vec3, rho: f32) -> f32 {
        let mut depth = f32::NEG_INFINITY;
        for k in &self.trunk {
            depth = depth.max(rho - k.signed_distance_within(p, rho));
        }
        for s in &self.round {
            depth = depth.max(rho - s.signed_distance(p));
        }
        depth
    }
}

/// One arm's geometry for the clearance: shoulder, elbow, wrist (world,
/// metres) and the upper-arm and forearm capsule radii (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmPose {
    /// Shoulder (upper-arm joint).
    pub shoulder: Vec3,
    /// Elbow.
    pub elbow: Vec3,
    /// Wrist.
    pub wrist: Vec3,
    /// Upper-arm radius.
    pub upper_radius: f32,
    /// Forearm radius.
    pub fore_radius: f32,
}

/// Fractions of the upper arm (from the shoulder) tested.
const UPPER_SAMPLES: [f32; 3] = [0.5, 0.75, 1.0];
/// Fractions of the forearm (from the elbow) tested.
const FORE_SAMPLES: [f32; 3] = [0.25, 0.5, 0.75];

/// Penetration of the arm with elbow `elbow` (shoulder and wrist from
/// `arm`) into `obs`, with `margin` metres: the largest depth over the arm's
/// test points beyond what their segment's fixed end allows (see the module
/// docs, "The arm"). ≤ 0: clear.
pub fn penetration(obs: &Obstacles, arm: &ArmPose, elbow: Vec3, margin: f32) -> f32 {
    // The swivel moves neither the shoulder nor the wrist: where one of
    // them is in (a hand at the throat, a shoulder under a widened trunk
    // corner), a test point at fraction t of the segment from the other
    // end may be in by t times as much.
    let shoulder_in = obs.depth(arm.shoulder, arm.upper_radius + margin).max(0.0);
    let wrist_in = obs.depth(arm.wrist, arm.fore_radius + margin).max(0.0);
    let mut p = f32::NEG_INFINITY;
    for t in UPPER_SAMPLES {
        let rho = if t >= 1.0 {
            arm.upper_radius.max(arm.fore_radius)
        } else {
            arm.upper_radius
        };
        let allowed = (1.0 - t) * shoulder_in;
        p = p.max(obs.depth(arm.shoulder.lerp(elbow, t), rho + margin) - allowed);
    }
    for t in FORE_SAMPLES {
        let allowed = t * wrist_in;
        p = p.max(obs.depth(elbow.lerp(arm.wrist, t), arm.fore_radius + margin) - allowed);
    }
    p
}

/// The elbow of `arm` turned by `delta` radians about the shoulder–wrist
/// axis `axis` (unit).
#[inline]
fn swivelled(arm: &ArmPose, axis: Vec3, delta: f32) -> Vec3 {
    arm.shoulder + Quat::from_axis_angle(axis, delta) * (arm.elbow - arm.shoulder)
}

/// The swivel of `arm` (radians, right-handed about shoulder → wrist) that
/// minimises `max(P, 0)² + (w δ)² + (w (δ − prev))² τ / dt` (see the module
/// docs; `prev` is the previous frame's swivel, `dt` the time since it,
/// seconds; `prev = 0` or `dt ≤ 0` for a frame on its own). Exactly 0 when
/// the arm is clear (`P(0) ≤ 0`) and `prev = 0`, when the shoulder and wrist
/// coincide, or when anything is not finite.
pub fn best_swivel(
    obs: &Obstacles,
    arm: &ArmPose,
    params: &ClearanceParams,
    prev: f32,
    dt: f32,
) -> f32 {
    let margin = params.margin_m;
    let prev = if prev.is_finite() { prev } else { 0.0 };
    let tau = params.swivel_time_constant_s;
    let keep = if dt > 0.0 && tau > 0.0 && prev != 0.0 {
        tau / dt
    } else {
        0.0
    };
    if keep == 0.0 && !(penetration(obs, arm, arm.elbow, margin) > 0.0) {
        return 0.0;
    }
    let Some(axis) = (arm.wrist - arm.shoulder).try_normalize() else {
        return 0.0;
    };
    let w2 = params.swivel_weight_m * params.swivel_weight_m;
    let cost = |d: f32| {
        let p = penetration(obs, arm, swivelled(arm, axis, d), margin).max(0.0);
        p * p + w2 * (d * d + keep * (d - prev) * (d - prev))
    };
    let max = params.max_swivel_rad.max(0.0);
    let step = params.scan_step_rad.max(1e-3);
    let k_max = (max / step).floor() as i32;
    // Scan 0, +h, −h, +2h, …: ties go to the smaller turn, then to +.
    let (mut best_k, mut best_c) = (0i32, cost(0.0));
    for m in 1..=k_max {
        for k in [m, -m] {
            let c = cost(k as f32 * step);
            if c < best_c {
                best_c = c;
                best_k = k;
            }
        }
    }
    // Golden section on each half of the bracket around the best scan
    // point (a half holds one minimum where the whole may hold two: at the
    // onset, the two ways round an obstacle on the swivel plane), then the
    // better half's parabolic step.
    let c = best_k as f32 * step;
    let halves = [(c, (c + step).min(max)), ((c - step).max(-max), c)];
    let mut d = c;
    let mut best = best_c;
    for (lo, hi) in halves {
        let (x, cx) = golden(&cost, lo, hi, params.refine_iterations);
        if cx < best {
            best = cx;
            d = x;
        }
    }
    // A swivel relaxing to 0 ends on 0 (an elbow step of ~0.03 mm).
    if !d.is_finite() || (d.abs() < 1e-4 && penetration(obs, arm, arm.elbow, margin) <= 0.0) {
        0.0
    } else {
        d
    }
}

/// The minimiser of `cost` on `[lo, hi]` by `iterations` golden-section
/// steps and one parabolic step through the last three points (kept in
/// the final bracket when it does not increase the cost), with its cost.
fn golden(cost: &impl Fn(f32) -> f32, lo: f32, hi: f32, iterations: u8) -> (f32, f32) {
    const G: f32 = 0.618_034;
    let (mut lo, mut hi) = (lo, hi);
    let (mut x1, mut x2) = (hi - G * (hi - lo), lo + G * (hi - lo));
    let (mut c1, mut c2) = (cost(x1), cost(x2));
    for _ in 0..iterations {
        if c1 <= c2 {
            hi = x2;
            x2 = x1;
            c2 = c1;
            x1 = hi - G * (hi - lo);
            c1 = cost(x1);
        } else {
            lo = x1;
            x1 = x2;
            c1 = c2;
            x2 = lo + G * (hi - lo);
            c2 = cost(x2);
        }
    }
    let (xa, xb, ca, cb) = if x1 <= x2 {
        (x1, x2, c1, c2)
    } else {
        (x2, x1, c2, c1)
    };
    let xm = 0.5 * (xa + xb);
    let cm = cost(xm);
    let h = 0.5 * (xb - xa);
    let den = ca - 2.0 * cm + cb;
    let (mut x, mut cx) = (xm, cm);
    if h > 0.0 && den > 1e-20 {
        let xp = (xm + 0.5 * h * (ca - cb) / den).clamp(lo, hi);
        let cp = cost(xp);
        if cp <= cm {
            (x, cx) = (xp, cp);
        }
    }
    for (xe, ce) in [(xa, ca), (xb, cb)] {
        if ce < cx {
            (x, cx) = (xe, ce);
        }
    }
    (x, cx)
}

/// Turns the arm `chain` (shoulder, elbow, wrist joints) by `delta` radians
/// about the shoulder–wrist axis: the shoulder joint's local rotation is
/// pre-multiplied (in the world) by the swivel, the wrist's is reset so the
/// hand keeps its world rotation; `world` is updated along `path` (root →
/// end) and `subtree` (the arm's joints below the root). The wrist stays
/// where it was (it is on the axis), to rounding.
#[allow(clippy::too_many_arguments)]
pub fn swivel_arm(
    skeleton: &Skeleton,
    chain: crate::geometry::TwoBoneChain,
    path: &[usize],
    subtree: &[usize],
    delta: f32,
    world: &mut [Affine3A],
    pose: &mut Pose,
) {
    let s: Vec3 = world[chain.root].translation.into();
    let w: Vec3 = world[chain.end].translation.into();
    let Some(axis) = (w - s).try_normalize() else {
        return;
    };
    let r = Quat::from_axis_angle(axis, delta);
    let parent = |world: &[Affine3A], j: usize| {
        skeleton.parents[j].map_or(Quat::IDENTITY, |p| rotation_of(&world[p]))
    };
    let hand_ws = rotation_of(&world[chain.end]);
    let root_parent = parent(world, chain.root);
    pose.local_rotations[chain.root] =
        (root_parent.inverse() * r * rotation_of(&world[chain.root])).normalize();
    skeleton.update_world_transforms(pose, path, world);
    let end_parent = parent(world, chain.end);
    pose.local_rotations[chain.end] = (end_parent.inverse() * hand_ws).normalize();
    skeleton.update_world_transforms(pose, subtree, world);
}

/// The swivels applied per arm (left, right), radians (0: the arm was
/// clear or inactive): what [`clear_arms`] returns and reads back as the
/// previous frame's.
pub type Swivels = [f32; 2];

/// The previous swivels and the time step for a frame at `time_s`, from
/// `last` (the swivels last solved and their time): zeros and `dt = 0`
/// (the frame on its own) without a last frame or when it is not 0–0.5 s
/// before.
pub fn previous(last: (Swivels, Option<f64>), time_s: f64) -> (Swivels, f32) {
    let dt = last.1.map_or(0.0, |l| (time_s - l) as f32);
    if dt > 0.0 && dt < 0.5 {
        (last.0, dt)
    } else {
        ([0.0; 2], 0.0)
    }
}

/// Clears both arms of `pose` (whose forward kinematics is `world`) from
/// the avatar's own body: builds the [`Obstacles`], and for each active arm
/// (`active`, indexed like [`SolverRig::limbs`]) applies [`best_swivel`]
/// (with `prev`, the previous frame's swivels, `dt` seconds ago; zeros and
/// `dt = 0` for a frame on its own) with [`swivel_arm`]. Returns the
/// swivels. Allocation-free.
///
/// Precondition: `world` is the forward kinematics of `pose`.
#[allow(clippy::too_many_arguments)]
pub fn clear_arms(
    avatar: &CharacterSetup,
    rig: &SolverRig,
    params: &ClearanceParams,
    active: [bool; LIMB_COUNT],
    prev: Swivels,
    dt: f32,
    world: &mut [Affine3A],
    pose: &mut Pose,
) -> Swivels {
    let body = &avatar.body;
    let obs = Obstacles::build(body, world, params);
    let mut out = [0.0; 2];
    for (k, side) in [Side::Left, Side::Right].into_iter().enumerate() {
        let l = limb_index(side, false);
        let (Some(limb), true) = (rig.limbs[l], active[l]) else {
            continue;
        };
        let radius = |id: usize| {
            body.capsule_slot(id).map_or(0.0, |s| {
                body.capsule_radius[s]
                    * crate::surface::uniform_scale(&world[body.capsule_joint[s] as usize])
            })
        };
        let c = limb.chain;
        let arm = ArmPose {
            shoulder: world[c.root].translation.into(),
            elbow: world[c.mid].translation.into(),
            wrist: world[c.end].translation.into(),
            upper_radius: radius(layout::upper_arm(side)),
            fore_radius: radius(layout::forearm(side)),
        };
        let d = best_swivel(&obs, &arm, params, prev[k], dt);
        if d != 0.0 {
            swivel_arm(
                &avatar.skeleton,
                c,
                &rig.limb_paths[l],
                &rig.limb_subtrees[l],
                d,
                world,
                pose,
            );
            out[k] = d;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::TwoBoneChain;
    use crate::skeleton::Transform;

    /// Obstacles made of one sphere (the head slot) of radius `r` at `c`.
    fn sphere(c: Vec3, r: f32) -> Obstacles {
        let mut o = Obstacles::NONE;
        o.round[1] = Segment {
            a: c,
            b: c,
            radius: r,
        };
        o
    }

    /// An arm along +X: shoulder at 0, wrist at 0.6 m, elbow 0.1 m below
    /// the axis; both radii 0.03 m.
    fn arm() -> ArmPose {
        ArmPose {
            shoulder: Vec3::ZERO,
            elbow: Vec3::new(0.3, -0.1, 0.0),
            wrist: Vec3::new(0.6, 0.0, 0.0),
            upper_radius: 0.03,
            fore_radius: 0.03,
        }
    }

    fn params(weight: f32) -> ClearanceParams {
        ClearanceParams {
            margin_m: 0.0,
            swivel_weight_m: weight,
            ..ClearanceParams::DEFAULT
        }
    }

    #[test]
    fn kdop_directions_are_the_26_unit_cube_directions() {
        // 6 faces + 12 edges + 8 corners, all unit and distinct; the axes
        // and (1, 1, 1)/√3 among them.
        for (i, d) in KDOP_DIRS.iter().enumerate() {
            assert!((d.length() - 1.0).abs() < 1e-6, "{d}");
            for e in &KDOP_DIRS[..i] {
                assert!(d.distance(*e) > 0.5);
            }
        }
        for v in [Vec3::X, Vec3::NEG_Y, Vec3::Z, Vec3::ONE.normalize()] {
            assert!(KDOP_DIRS.iter().any(|d| d.distance(v) < 1e-6));
        }
    }

    #[test]
    fn a_kdop_of_a_cube_measures_the_depth_to_its_nearest_face() {
        // The k-DOP of the corners of the cube [−0.5, 0.5]³ is the cube
        // (the edge and corner planes lie outside its faces: c = 1/√2 and
        // √3/2 against 0.5). Inside, the signed distance is minus the depth
        // to the nearest face: −0.5 at the centre, −0.2 at x = 0.3; outside
        // off a face's middle it is the distance: 0.5 at x = 1.
        let mut pts = [Vec3::ZERO; 8];
        for (i, p) in pts.iter_mut().enumerate() {
            *p = Vec3::new(
                if i & 1 == 0 { -0.5 } else { 0.5 },
                if i & 2 == 0 { -0.5 } else { 0.5 },
                if i & 4 == 0 { -0.5 } else { 0.5 },
            );
        }
        let k = Kdop::of_points(&pts, Quat::IDENTITY);
        let sd = |p: Vec3| k.signed_distance_within(p, 10.0);
        assert!((sd(Vec3::ZERO) + 0.5).abs() < 1e-6);
        assert!((sd(Vec3::new(0.3, 0.0, 0.0)) + 0.2).abs() < 1e-6);
        assert!((sd(Vec3::new(1.0, 0.0, 0.0)) - 0.5).abs() < 1e-6);
        // Rotated by 90° about Y the cube is the same set.
        let r = Kdop::of_points(&pts, Quat::from_rotation_y(std::f32::consts::FRAC_PI_2));
        assert!((r.signed_distance_within(Vec3::new(0.0, 0.0, 0.3), 10.0) + 0.2).abs() < 1e-5);
        // Beyond the bounding sphere plus the reach: +∞ without the faces.
        assert_eq!(
            k.signed_distance_within(Vec3::new(5.0, 0.0, 0.0), 0.1),
            f32::INFINITY
        );
        assert_eq!(
            Kdop::EMPTY.signed_distance_within(Vec3::ZERO, 1.0),
            f32::INFINITY
        );
    }

    #[test]
    fn a_capsule_point_against_a_plane_and_a_capsule() {
        // A flat box (a k-DOP of a 2 × 0.2 × 2 m slab whose top is y = 0)
        // acts as the plane y = 0 near its middle: a ball of radius 0.05 m
        // centred 0.02 m above it enters by 0.03 m; one 0.08 m above is
        // clear by 0.03 m.
        let mut pts = [Vec3::ZERO; 8];
        for (i, p) in pts.iter_mut().enumerate() {
            *p = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -0.2 } else { 0.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
        }
        let mut o = Obstacles::NONE;
        o.trunk[0] = Kdop::of_points(&pts, Quat::IDENTITY);
        assert!((o.depth(Vec3::new(0.1, 0.02, -0.2), 0.05) - 0.03).abs() < 1e-6);
        assert!((o.depth(Vec3::new(0.1, 0.08, -0.2), 0.05) + 0.03).abs() < 1e-6);
        // A capsule obstacle from (0,0,0) to (1,0,0), radius 0.1: a ball of
        // 0.05 at (0.5, 0.12, 0) enters by 0.1 + 0.05 − 0.12 = 0.03; beyond
        // the end cap at (−0.2, 0, 0) the distance is to the end: 0.2 − 0.1.
        let mut c = Obstacles::NONE;
        c.round[2] = Segment {
            a: Vec3::ZERO,
            b: Vec3::X,
            radius: 0.1,
        };
        assert!((c.depth(Vec3::new(0.5, 0.12, 0.0), 0.05) - 0.03).abs() < 1e-6);
        assert!((c.round[2].signed_distance(Vec3::new(-0.2, 0.0, 0.0)) - 0.1).abs() < 1e-6);
        assert_eq!(Segment::ABSENT.signed_distance(Vec3::ZERO), f32::INFINITY);
    }

    #[test]
    fn nothing_near_leaves_the_arm_exactly_where_it_is() {
        // Identity: no obstacle, or a sphere far from the arm, gives a swivel
        // of exactly 0 (the caller then does not touch the pose).
        let p = ClearanceParams::DEFAULT;
        assert_eq!(best_swivel(&Obstacles::NONE, &arm(), &p, 0.0, 0.0), 0.0);
        assert_eq!(
            best_swivel(&sphere(Vec3::new(0.3, 0.5, 0.0), 0.1), &arm(), &p, 0.0, 0.0),
            0.0
        );
        // A degenerate arm (wrist on the shoulder) is left alone too.
        let mut a = arm();
        a.wrist = a.shoulder;
        assert_eq!(best_swivel(&sphere(a.elbow, 0.1), &a, &p, 0.0, 0.0), 0.0);
    }

    #[test]
    fn the_swivel_clears_a_known_sphere_at_the_closed_form_angle() {
        // The elbow (0.3, −0.1, 0) swivels about X on a circle of radius
        // 0.1: e(δ) = (0.3, −0.1 cos δ, −0.1 sin δ). A sphere of radius 0.1
        // at (0.3, −0.2, 0) is at |e − c| = √(0.05 − 0.04 cos δ) from it;
        // the elbow ball (0.03) clears when that is 0.13: cos δ = (0.05 −
        // 0.0169) / 0.04 = 0.8275, δ = ±0.5963 rad. (The other test points
        // stay farther: the upper arm at 75 % is 0.16 m off at that angle.)
        // With a negligible swivel cost the minimiser is that angle; with
        // a real one it stops a little short, within the
        // residual P ≈ w² δ / |P'| (|P'| = 0.1 · 0.2 sin δ / 0.13 ≈ 0.086 m)
        // — here with w = 3 cm/rad.
        let obs = sphere(Vec3::new(0.3, -0.2, 0.0), 0.1);
        let a = arm();
        assert!(penetration(&obs, &a, a.elbow, 0.0) > 0.029);
        let exact = (0.8275f32).acos();
        let d = best_swivel(&obs, &a, &params(1e-4), 0.0, 0.0);
        assert!((d.abs() - exact).abs() < 2e-3, "{d} vs ±{exact}");
        let axis = Vec3::X;
        let e = swivelled(&a, axis, d);
        assert!(penetration(&obs, &a, e, 0.0) < 1e-4);
        let d3 = best_swivel(&obs, &a, &params(0.03), 0.0, 0.0);
        let residual = penetration(&obs, &a, swivelled(&a, axis, d3), 0.0);
        assert!(d3.abs() < exact && d3.abs() > exact - 0.1, "{d3}");
        assert!(
            residual > 0.0 && residual < 0.03f32.powi(2) * exact / 0.086 * 1.5,
            "{residual}"
        );
        // Off the symmetry plane the side away from the sphere clears
        // first: e_z = −0.1 sin δ, so δ < 0 moves the elbow to +Z, away
        // from a sphere at z = −0.03.
        let off = sphere(Vec3::new(0.3, -0.2, -0.03), 0.1);
        assert!(best_swivel(&off, &a, &params(1e-4), 0.0, 0.0) < 0.0);
    }

    #[test]
    fn the_swivel_is_continuous_in_the_obstacle() {
        // Moving the sphere by 0.1 mm steps into the arm, the swivel grows
        // from 0 without a jump to the clearing angle (≈ 0.5 rad at the
        // end). At the onset the elbow is at the bottom of its circle, where
        // P(δ) ≈ P₀ − a δ² (a ≈ 0.077 m/rad²): with w = 3 cm/rad, δ = 0 stays the minimum of
        // (P₀ − a δ²)² + w² δ² until P₀ = w² / 2a, then the two minima
        // ±δ grow like √(ΔP₀ / a): 0.1 mm past the onset, ≈ 0.036 rad. So
        // the swivel is continuous (Hölder-½ there, Lipschitz elsewhere): no
        // step above 0.05 rad.
        let a = arm();
        let p = ClearanceParams {
            swivel_weight_m: 0.03,
            ..ClearanceParams::DEFAULT
        };
        let mut last = 0.0f32;
        for k in 0..400 {
            let y = -0.26 + 1e-4 * k as f32;
            let d = best_swivel(&sphere(Vec3::new(0.3, y, 0.0), 0.1), &a, &p, 0.0, 0.0).abs();
            assert!((d - last).abs() < 0.05, "at y = {y}: {last} → {d}");
            last = d;
        }
        assert!(last > 0.3, "{last}");
    }

    #[test]
    fn the_continuity_term_relaxes_a_swivel_like_a_low_pass() {
        // Nothing in (no obstacle), previous swivel 0.5 rad, dt = τ / 4:
        // the cost w² (δ² + (τ/dt) (δ − prev)²) is least at
        // δ = prev · (τ/dt) / (1 + τ/dt) = 0.5 · 4/5 = 0.4 — the first-order
        // low-pass step of time constant τ. Once it is tiny it snaps to 0.
        let p = ClearanceParams::DEFAULT;
        let dt = p.swivel_time_constant_s / 4.0;
        let d = best_swivel(&Obstacles::NONE, &arm(), &p, 0.5, dt);
        assert!((d - 0.4).abs() < 2e-3, "{d}");
        assert_eq!(best_swivel(&Obstacles::NONE, &arm(), &p, 5e-5, dt), 0.0);
        // Without a time step the previous swivel is ignored.
        assert_eq!(best_swivel(&Obstacles::NONE, &arm(), &p, 0.5, 0.0), 0.0);
    }

    #[test]
    fn swivel_arm_keeps_the_wrist_and_the_hand_rotation() {
        // A shoulder–elbow–wrist chain under a rotated parent: after a swivel
        // of 0.7 rad the wrist is where it was, the hand's world rotation is
        // unchanged, and the elbow is the old one rotated about the
        // shoulder–wrist axis by 0.7 rad.
        let rest = vec![
            Transform::from_rotation_translation(
                Quat::from_rotation_z(0.4),
                Vec3::new(0.1, 1.4, 0.0),
            ),
            Transform::from_rotation_translation(
                Quat::from_rotation_x(0.3),
                Vec3::new(0.15, 0.0, 0.0),
            ),
            Transform::from_rotation_translation(
                Quat::from_rotation_y(0.9),
                Vec3::new(0.3, 0.0, 0.0),
            ),
            Transform::from_rotation_translation(
                Quat::from_rotation_z(0.2),
                Vec3::new(0.27, 0.0, 0.0),
            ),
            Transform::from_translation(Vec3::new(0.08, 0.0, 0.0)),
        ];
        let names = (0..5).map(|i| format!("j{i}")).collect();
        let sk =
            Skeleton::new(names, vec![None, Some(0), Some(1), Some(2), Some(3)], rest).unwrap();
        let chain = TwoBoneChain {
            root: 1,
            mid: 2,
            end: 3,
        };
        let mut pose = Pose::rest(&sk);
        let mut w = vec![Affine3A::IDENTITY; 5];
        sk.world_transforms(&pose, &mut w);
        let pos = |w: &[Affine3A], j: usize| Vec3::from(w[j].translation);
        let (s, e, wr, tip) = (pos(&w, 1), pos(&w, 2), pos(&w, 3), pos(&w, 4));
        let hand = rotation_of(&w[3]);
        swivel_arm(
            &sk,
            chain,
            &[1, 2, 3],
            &[1, 2, 3, 4],
            0.7,
            &mut w,
            &mut pose,
        );
        let mut check = vec![Affine3A::IDENTITY; 5];
        sk.world_transforms(&pose, &mut check);
        for j in 0..5 {
            assert!(
                pos(&w, j).distance(pos(&check, j)) < 1e-6,
                "world is the pose's FK"
            );
        }
        assert!(pos(&w, 3).distance(wr) < 1e-5);
        assert!(pos(&w, 4).distance(tip) < 1e-5, "the hand did not turn");
        assert!(rotation_of(&w[3]).dot(hand).abs() > 1.0 - 1e-6);
        let axis = (wr - s).normalize();
        let want = s + Quat::from_axis_angle(axis, 0.7) * (e - s);
        assert!(pos(&w, 2).distance(want) < 1e-5);
    }
}

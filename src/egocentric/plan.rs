//! The decode plan: the pose-independent part of [`super::decode()`] for one
//! (encoded frame, avatar model) pair, built once and reused by every decode
//! of that frame (the limb loop decodes the same frame up to 6 times, the
//! finger loop up to 3 more).
//!
//! # Why it is exact (to rounding)
//! Every entry's term of Equation 1, `x'_ij + R'_i v_ij τ'/τ`, is an affine
//! function of the avatar element's posed frame with coefficients that do
//! not depend on the pose:
//! - **capsule and sphere**: with the element's right-handed orthonormal
//!   basis `(e₁, e₂, e₃)` = `(ref, axis × ref, axis)` (capsule) or
//!   `(ref, pole × ref, pole)` (sphere), origin `o` (capsule `a`, sphere
//!   centre), radius `R` and segment length `L` (0 for the sphere), the
//!   encoded unit angles `(cθ, sθ, cφ, sφ)` and `v' = v τ'/τ`, the frame of
//!   [`super::kernel`] is, in basis coordinates, `ρ = (cθ, sθ, 0)`,
//!   `n = cφ ρ + s e₃`, `t₁ = e₃ × ρ = (−sθ, cθ, 0)` and
//!   `t₂ = n × t₁ = (−s cθ, −s sθ, cφ)` (using `cθ² + sθ² = 1`), with
//!   `s = +sφ` on the `t = 1` cap and the sphere, `−sφ` on the `t = 0` cap,
//!   and `(cφ, s) = (1, 0)` on the cylinder. The point is
//!   `o + e₃ L τ + R n`, `τ` the axial fraction (0 / 1 on the caps). So
//!   `x' + [t₁ t₂ n] v' = o + E c` with `E = [e₁ e₂ e₃]` and
//!   `c = K + R P + (0, 0, L τ)`,
//!   `P = (cθ cφ, sθ cφ, s)`, `g = v'_z cφ − v'_y s`,
//!   `K = (cθ g − sθ v'_x, sθ g + cθ v'_x, v'_z s + v'_y cφ)`.
//!   `R` and `L` are read from the pose at every decode (a joint transform
//!   with a scale changes them), everything else is in the plan.
//! - **triangle**: `x' = a u + b v + c w` and `R'` is the triangle's frame,
//!   both from the pose; the plan keeps `(u, v, w)` and `v'`.
//!
//! The plan stores all of this pre-multiplied by the entry's weight `λ_ij`,
//! together with what does not depend on the pose at all: each target's
//! weight sum, largest weight and its element, nearest distance, validity
//! and floor term. A decode is then one multiply–add pass over the active
//! entries (about 16 multiply–adds each instead of a frame built from
//! cross products, a 3×3 product and a division).
//!
//! The result differs from the frame-by-frame formula only by rounding (the
//! basis identities above hold to about 10⁻⁷): see the tests.
//!
//! # When it is rebuilt
//! The plan is keyed on the frame's encode stamp (every [`super::encode()`]
//! gives its output a new one), the avatar model's address and τ table
//! address, its leg length, and the posed body's presence masks. The
//! contract is the one [`super::Retargeted`] documents: an encoded frame is
//! changed only by encoding into it again, and an avatar model is not
//! edited in place between two decodes into the same `Retargeted` (call
//! [`super::Retargeted::invalidate`] if it is).

use glam::{Mat3, Vec3A};

use super::body::{BodyModel, PosedBody};
use super::encode::EgoFrame;
use super::layout::{CAPSULE_BASE, CAPSULE_COUNT, ELEMENT_COUNT, HEAD, TARGET_COUNT, TRIANGLE_COUNT};
use super::NO_ELEMENT;

/// Round elements: the capsules (slots `0..38`) and the head sphere (38).
const ROUND_COUNT: usize = CAPSULE_COUNT + 1;
/// Upper bound on the active entries of one frame.
const MAX_ENTRIES: usize = TARGET_COUNT * ELEMENT_COUNT;

/// One active triangle entry, weighted by λ.
#[derive(Clone, Copy, Debug)]
struct TriangleEntry {
    /// Triangle layout id.
    triangle: u32,
    /// `λ (u, v, w)`.
    uvw_w: [f32; 3],
    /// `λ v τ'/τ` in the triangle's frame.
    v_w: [f32; 3],
}

/// One active capsule or sphere entry, weighted by λ (see the module docs).
#[derive(Clone, Copy, Debug)]
struct RoundEntry {
    /// Round slot: capsule slot `0..38`, 38 = head sphere.
    slot: u32,
    /// `λ`.
    w: f32,
    /// `λ K`.
    k_w: [f32; 3],
    /// `λ P`.
    p_w: [f32; 3],
    /// `λ τ`.
    tau_w: f32,
}

/// What a plan was built for (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PlanKey {
    stamp: u64,
    avatar: usize,
    avatar_tau: usize,
    avatar_leg_bits: u32,
    element_present: u128,
    target_present: u32,
}

/// Per-target results that do not depend on the pose.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TargetPlan {
    /// Whether the target is retro-projected at all.
    pub valid: bool,
    /// `Σ λ` over its active entries.
    pub wsum: f32,
    /// Largest λ and its element.
    pub max_weight: f32,
    /// Layout id of the element with the largest λ.
    pub dominant: u8,
    /// `min |v| τ'/τ`, metres.
    pub nearest_distance: f32,
    /// λ_floor.
    pub floor_weight: f32,
    /// `λ_floor h leg'/leg`, metres.
    pub floor_term: f32,
    /// Entry ranges: triangles, then round elements.
    tri: (u32, u32),
    round: (u32, u32),
}

const EMPTY_TARGET: TargetPlan = TargetPlan {
    valid: false,
    wsum: 0.0,
    max_weight: 0.0,
    dominant: NO_ELEMENT,
    nearest_distance: f32::INFINITY,
    floor_weight: 0.0,
    floor_term: 0.0,
    tri: (0, 0),
    round: (0, 0),
};

/// The posed avatar's element data one decode reads, contiguous per kind.
#[derive(Clone, Copy, Debug)]
struct RoundGeom {
    origin: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    e3: Vec3A,
    radius: f32,
    length: f32,
}

/// The decode plan and its per-decode element scratch (see the module docs).
#[derive(Clone)]
pub(crate) struct DecodePlan {
    key: Option<PlanKey>,
    pub targets: [TargetPlan; TARGET_COUNT],
    tri: Vec<TriangleEntry>,
    round: Vec<RoundEntry>,
    /// Posed triangle vertices and frames of the current decode.
    tri_vertices: [[Vec3A; 3]; TRIANGLE_COUNT],
    tri_frames: [Mat3; TRIANGLE_COUNT],
    round_geom: [RoundGeom; ROUND_COUNT],
}

impl std::fmt::Debug for DecodePlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DecodePlan")
            .field("key", &self.key)
            .field("triangle_entries", &self.tri.len())
            .field("round_entries", &self.round.len())
            .finish_non_exhaustive()
    }
}

impl DecodePlan {
    /// An empty plan with its buffers allocated (the only allocation).
    pub fn new() -> Self {
        let g = RoundGeom {
            origin: Vec3A::ZERO,
            e1: Vec3A::X,
            e2: Vec3A::Y,
            e3: Vec3A::Z,
            radius: 0.0,
            length: 0.0,
        };
        Self {
            key: None,
            targets: [EMPTY_TARGET; TARGET_COUNT],
            tri: Vec::with_capacity(TARGET_COUNT * TRIANGLE_COUNT),
            round: Vec::with_capacity(MAX_ENTRIES),
            tri_vertices: [[Vec3A::ZERO; 3]; TRIANGLE_COUNT],
            tri_frames: [Mat3::IDENTITY; TRIANGLE_COUNT],
            round_geom: [g; ROUND_COUNT],
        }
    }

    /// Forgets the plan (the next decode rebuilds it).
    pub fn invalidate(&mut self) {
        self.key = None;
    }

    /// Makes the plan match `frame` on `avatar` / `posed` (rebuilds it when
    /// the key differs; see the module docs).
    pub fn prepare(&mut self, frame: &EgoFrame, avatar: &BodyModel, posed: &PosedBody) {
        let key = PlanKey {
            stamp: frame.stamp(),
            avatar: avatar as *const BodyModel as usize,
            avatar_tau: avatar.tau.as_ptr() as usize,
            avatar_leg_bits: avatar.leg_length.to_bits(),
            element_present: posed.element_present,
            target_present: posed.target_present,
        };
        // Stamp 0: a frame never encoded (built by hand); never cached.
        if key.stamp != 0 && self.key == Some(key) {
            return;
        }
        self.build(frame, avatar, posed);
        self.key = (key.stamp != 0).then_some(key);
    }

    fn build(&mut self, frame: &EgoFrame, avatar: &BodyModel, posed: &PosedBody) {
        self.tri.clear();
        self.round.clear();
        let leg_ratio = avatar.leg_length / frame.leg_length;
        for j in 0..TARGET_COUNT {
            let mut t = EMPTY_TARGET;
            t.tri.0 = self.tri.len() as u32;
            t.round.0 = self.round.len() as u32;
            if frame.has_target(j) && posed.has_target(j) {
                let mut bits = frame.active[j] & posed.element_present;
                while bits != 0 {
                    let i = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let k = EgoFrame::at(j, i);
                    let w = frame.weight[k];
                    let tau = frame.tau[k];
                    let ratio = if tau > 1e-6 {
                        avatar.tau[k] / tau
                    } else {
                        leg_ratio
                    };
                    let v = frame.vector_ls[k] * ratio;
                    if i < CAPSULE_BASE {
                        let c = frame.coords[k];
                        self.tri.push(TriangleEntry {
                            triangle: i as u32,
                            uvw_w: [c[0] * w, c[1] * w, c[2] * w],
                            v_w: (v * w).to_array(),
                        });
                    } else {
                        let [ct, st, ce, se] = frame.unit_at(k);
                        let (slot, tau_axial, ce, s) = if i == HEAD {
                            (CAPSULE_COUNT, 0.0, ce, se)
                        } else {
                            let t = frame.coords[k][0];
                            let slot = i - CAPSULE_BASE;
                            if se > 0.0 {
                                if t < 0.5 {
                                    (slot, 0.0, ce, -se)
                                } else {
                                    (slot, 1.0, ce, se)
                                }
                            } else {
                                (slot, t.clamp(0.0, 1.0), 1.0, 0.0)
                            }
                        };
                        let g = v.z * ce - v.y * s;
                        let kc = [ct * g - st * v.x, st * g + ct * v.x, v.z * s + v.y * ce];
                        let p = [ct * ce, st * ce, s];
                        self.round.push(RoundEntry {
                            slot: slot as u32,
                            w,
                            k_w: kc.map(|x| x * w),
                            p_w: p.map(|x| x * w),
                            tau_w: tau_axial * w,
                        });
                    }
                    t.wsum += w;
                    if w > t.max_weight {
                        t.max_weight = w;
                        t.dominant = i as u8;
                    }
                    t.nearest_distance = t.nearest_distance.min(frame.distance[k] * ratio);
                }
                t.valid = t.wsum > 0.0;
                let lf = frame.floor_weight[j];
                t.floor_weight = lf;
                t.floor_term = lf * frame.floor_height[j] * leg_ratio;
            }
            t.tri.1 = self.tri.len() as u32;
            t.round.1 = self.round.len() as u32;
            self.targets[j] = t;
        }
    }

    /// Reads the posed avatar's element data for this decode.
    pub fn fill_geometry(&mut self, posed: &PosedBody) {
        for (t, tri) in posed.triangles.iter().enumerate() {
            self.tri_vertices[t] = [tri.a.into(), tri.b.into(), tri.c.into()];
            self.tri_frames[t] = super::encode::triangle_frame(tri);
        }
        for (g, c) in self.round_geom.iter_mut().zip(posed.capsules.iter()) {
            let axis = c.axis();
            let ref_dir = c.ref_dir();
            *g = RoundGeom {
                origin: c.a().into(),
                e1: ref_dir.into(),
                e2: axis.cross(ref_dir).into(),
                e3: axis.into(),
                radius: c.radius(),
                length: c.length(),
            };
        }
        let h = &posed.head;
        self.round_geom[CAPSULE_COUNT] = RoundGeom {
            origin: h.center().into(),
            e1: h.ref_dir().into(),
            e2: h.side().into(),
            e3: h.pole().into(),
            radius: h.radius(),
            length: 0.0,
        };
    }

    /// `Σ λ (x' + R' v')` over target `j`'s active entries, world, metres
    /// (after [`DecodePlan::prepare`] and [`DecodePlan::fill_geometry`]).
    #[inline]
    pub fn weighted_sum(&self, j: usize) -> Vec3A {
        let t = &self.targets[j];
        let mut acc = Vec3A::ZERO;
        for e in &self.tri[t.tri.0 as usize..t.tri.1 as usize] {
            let [a, b, c] = self.tri_vertices[e.triangle as usize];
            let f = &self.tri_frames[e.triangle as usize];
            let [u, v, w] = e.uvw_w;
            let r = Vec3A::from(f.x_axis) * e.v_w[0]
                + Vec3A::from(f.y_axis) * e.v_w[1]
                + Vec3A::from(f.z_axis) * e.v_w[2];
            acc += a * u + b * v + c * w + r;
        }
        for e in &self.round[t.round.0 as usize..t.round.1 as usize] {
            let g = &self.round_geom[e.slot as usize];
            let c1 = e.k_w[0] + g.radius * e.p_w[0];
            let c2 = e.k_w[1] + g.radius * e.p_w[1];
            let c3 = e.k_w[2] + g.radius * e.p_w[2] + g.length * e.tau_w;
            acc += g.origin * e.w + g.e1 * c1 + g.e2 * c2 + g.e3 * c3;
        }
        acc
    }
}

#[cfg(test)]
mod tests {
    use super::super::encode::entry_point_frame;
    use super::super::kernel::ElementCache;
    use super::super::test_humanoid::test_humanoid;
    use super::super::{decode, encode, BodyModel, Measurements, Retargeted};
    use super::*;
    use glam::{Affine3A, Quat, Vec3};

    /// The frame-by-frame Equation 1 the plan replaces (the decode before
    /// the plan): per entry the element's point and frame from the kernel,
    /// `x' + R'(v τ'/τ)`, weighted, divided by Σλ, then the floor term.
    fn reference(frame: &EgoFrame, avatar: &BodyModel, posed: &PosedBody, j: usize) -> Option<Vec3> {
        let mut cache = ElementCache::new();
        cache.fill(posed);
        let leg_ratio = avatar.leg_length / frame.leg_length;
        if !frame.has_target(j) || !posed.has_target(j) {
            return None;
        }
        let mut bits = frame.active[j] & posed.element_present;
        let (mut acc, mut wsum) = (Vec3::ZERO, 0.0f32);
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let k = EgoFrame::at(j, i);
            let w = frame.weight[k];
            let (x, r) = entry_point_frame(frame, posed, &cache, i, k);
            let tau = frame.tau[k];
            let ratio = if tau > 1e-6 { avatar.tau[k] / tau } else { leg_ratio };
            acc += (x + r * frame.vector_ls[k] * ratio) * w;
            wsum += w;
        }
        (wsum > 0.0).then(|| {
            let p = acc / wsum;
            let lf = frame.floor_weight[j];
            Vec3::new(p.x, (1.0 - lf) * p.y + lf * frame.floor_height[j] * leg_ratio, p.z)
        })
    }

    fn random_world(skeleton: &crate::Skeleton, seed: u32, spread: f32) -> Vec<Affine3A> {
        let mut s = 0x9E37_79B9u32.wrapping_mul(seed + 11);
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32 / u32::MAX as f32) * 2.0 - 1.0
        };
        let mut pose = crate::Pose::rest(skeleton);
        for q in pose.local_rotations.iter_mut().skip(1) {
            *q = Quat::from_euler(
                glam::EulerRot::XYZ,
                spread * rnd(),
                spread * rnd(),
                spread * rnd(),
            );
        }
        let mut w = vec![Affine3A::IDENTITY; skeleton.len()];
        skeleton.world_transforms(&pose, &mut w);
        w
    }

    /// On strongly bent poses (caps, poles and cylinders all hit), onto a
    /// body of another size and shape, and onto a pose whose transforms
    /// carry a uniform scale (radius and length change, the plan must read
    /// them from the pose), the plan gives the frame-by-frame formula to
    /// rounding (the basis identities of the module docs hold to ~10⁻⁷,
    /// coordinates are ~1 m); the pose-independent outputs are exact.
    #[test]
    fn plan_matches_the_frame_by_frame_formula() {
        let (ps, pm) = test_humanoid(1.0, &[]);
        let perf = BodyModel::from_skeleton_anthropometric(&ps, &pm, &Measurements::default())
            .unwrap();
        let (avs, am) = test_humanoid(1.2, &["leftRing"]);
        let m = Measurements {
            waist_girth: Some(1.3),
            ..Default::default()
        };
        let av = BodyModel::from_skeleton_anthropometric(&avs, &am, &m).unwrap();
        let mut frame = EgoFrame::new();
        let mut out = Retargeted::new();
        let mut worst = 0.0f32;
        for seed in 0..12 {
            let perf_posed = perf.posed(&random_world(&ps, seed, 1.2));
            encode(&perf, &perf_posed, &mut frame);
            for (k, scale) in [(0u32, 1.0f32), (1, 1.0), (2, 1.7)] {
                let mut w = random_world(&avs, seed * 5 + k, 0.8);
                for m in &mut w {
                    *m = Affine3A::from_scale(Vec3::splat(scale)) * *m;
                }
                let posed = av.posed(&w);
                decode(&frame, &av, &posed, &mut out);
                for j in 0..TARGET_COUNT {
                    let r = reference(&frame, &av, &posed, j);
                    assert_eq!(out.is_valid(j), r.is_some(), "target {j}");
                    if let Some(r) = r {
                        let d = out.position_ws[j].distance(r) / scale;
                        worst = worst.max(d);
                        assert!(d < 1e-6, "seed {seed} pose {k} target {j}: {d} m");
                    }
                }
            }
        }
        // Rounding, not a formula slip: the largest gap is of the order of
        // a few f32 ulps of a metre.
        eprintln!("largest gap to the frame-by-frame formula: {worst:e} m");
        assert!(worst > 0.0 && worst < 1e-6, "{worst}");
    }

    /// Reusing the plan across poses gives bit for bit what a fresh output
    /// gives; a new encode into the same frame rebuilds it (the stamp).
    #[test]
    fn cached_plan_is_bit_identical_and_follows_the_encode() {
        let (ps, pm) = test_humanoid(1.0, &[]);
        let perf = BodyModel::from_skeleton_anthropometric(&ps, &pm, &Measurements::default())
            .unwrap();
        let mut frame = EgoFrame::new();
        let mut reused = Retargeted::new();
        for seed in 0..3 {
            encode(&perf, &perf.posed(&random_world(&ps, seed, 0.9)), &mut frame);
            for k in 0..3 {
                let posed = perf.posed(&random_world(&ps, 100 + seed * 3 + k, 0.5));
                decode(&frame, &perf, &posed, &mut reused);
                let mut fresh = Retargeted::new();
                decode(&frame, &perf, &posed, &mut fresh);
                assert_eq!(reused.valid, fresh.valid);
                for j in 0..TARGET_COUNT {
                    assert_eq!(
                        reused.position_ws[j].to_array().map(f32::to_bits),
                        fresh.position_ws[j].to_array().map(f32::to_bits),
                        "seed {seed} pose {k} target {j}"
                    );
                    assert_eq!(reused.max_weight[j].to_bits(), fresh.max_weight[j].to_bits());
                    assert_eq!(reused.dominant[j], fresh.dominant[j]);
                    assert_eq!(
                        reused.nearest_distance[j].to_bits(),
                        fresh.nearest_distance[j].to_bits()
                    );
                }
            }
        }
    }
}

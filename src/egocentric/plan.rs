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
//!   both from the pose; the plan keeps `(u, v, w)` and `v'`, which carries
//!   the skin heights ([`super::skin`]): `v' = (v − h n̂) τ'/τ + h'(x̂) n̂`
//!   (`h'` read from the avatar model once, here, not per decode).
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
//! gives its output a new one), the avatar model's address, its τ table's
//! and skin field's addresses, its leg length, and the posed body's presence masks. The
//! contract is the one [`super::Retargeted`] documents: an encoded frame is
//! changed only by encoding into it again, and an avatar model is not
//! edited in place between two decodes into the same `Retargeted` (call
//! [`super::Retargeted::invalidate`] if it is).

use glam::{Vec3, Vec3A};

use super::body::{BodyModel, PosedBody};
use super::encode::EgoFrame;
use super::layout::{
    CAPSULE_BASE, CAPSULE_COUNT, ELEMENT_COUNT, HEAD, TARGET_COUNT, TRIANGLE_COUNT,
};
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
    avatar_skin: usize,
    avatar_leg_bits: u32,
    element_present: u128,
    target_present: u32,
    floor_bits: u32,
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
    tri_frames: [[Vec3A; 3]; TRIANGLE_COUNT],
    round_geom: [RoundGeom; ROUND_COUNT],
    /// The raw posed data each element's derived data was made from (bits),
    /// to detect unchanged elements (meaningless before the first decode).
    seen: [[u32; 16]; ELEMENT_COUNT],
    /// Decode counter (1 at the first decode).
    generation: u64,
    /// Per element: the last decode whose posed data differed from the
    /// decode before.
    changed_at: [u64; ELEMENT_COUNT],
    /// Per target: the decode its entry terms were last computed at (0:
    /// never since the plan was built).
    computed_at: [u64; TARGET_COUNT],
    /// Per entry: its last computed term `λ (x' + R' v')`.
    tri_terms: Vec<Vec3A>,
    round_terms: Vec<Vec3A>,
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
            tri_frames: [[Vec3A::X, Vec3A::Y, Vec3A::Z]; TRIANGLE_COUNT],
            round_geom: [g; ROUND_COUNT],
            seen: [[0; 16]; ELEMENT_COUNT],
            generation: 0,
            changed_at: [0; ELEMENT_COUNT],
            computed_at: [0; TARGET_COUNT],
            tri_terms: vec![Vec3A::ZERO; TARGET_COUNT * TRIANGLE_COUNT],
            round_terms: vec![Vec3A::ZERO; MAX_ENTRIES],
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
            avatar_skin: avatar.skin_height.as_ptr() as usize,
            avatar_leg_bits: avatar.leg_length.to_bits(),
            element_present: posed.element_present,
            target_present: posed.target_present,
            floor_bits: posed.floor_y.to_bits(),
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
        self.computed_at = [0; TARGET_COUNT];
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
                    let mut v = frame.vector_ls[k];
                    if i < CAPSULE_BASE {
                        let c = frame.coords[k];
                        // Skin-relative (see `super::skin`): the offset from
                        // the performer's skin, scaled, on the avatar's skin.
                        // Without fields both heights are 0 and this is
                        // `v · ratio` bit for bit.
                        let blend = frame.skin_blend[k];
                        if blend > 0.0 && (frame.skin_height[k] != 0.0 || avatar.has_skin()) {
                            v.z -= blend * frame.skin_height[k];
                            v *= ratio;
                            v.z += blend * avatar.skin_lift_at(i, c);
                        } else {
                            v *= ratio;
                        }
                        self.tri.push(TriangleEntry {
                            triangle: i as u32,
                            uvw_w: [c[0] * w, c[1] * w, c[2] * w],
                            v_w: (v * w).to_array(),
                        });
                    } else {
                        v *= ratio;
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
                t.floor_term = lf * (frame.floor_height[j] * leg_ratio + posed.floor_y);
            }
            t.tri.1 = self.tri.len() as u32;
            t.round.1 = self.round.len() as u32;
            self.targets[j] = t;
        }
    }

    /// Reads the posed avatar's element data for this decode; the derived
    /// data of an element whose posed data is bit for bit the previous
    /// decode's is kept (and its entries' terms reused by
    /// [`DecodePlan::weighted_sum`]: the limb loop moves the limbs only, the
    /// finger loop the fingers only).
    pub fn fill_geometry(&mut self, posed: &PosedBody) {
        self.generation += 1;
        let generation = self.generation;
        let first = self.generation == 1;
        let seen = &mut self.seen;
        for (t, tri) in posed.triangles.iter().enumerate() {
            let raw = raw_bits([tri.a, tri.b, tri.c], []);
            if !first && seen[t] == raw {
                continue;
            }
            seen[t] = raw;
            self.changed_at[t] = generation;
            self.tri_vertices[t] = [tri.a.into(), tri.b.into(), tri.c.into()];
            let f = super::encode::triangle_frame(tri);
            self.tri_frames[t] = [f.x_axis.into(), f.y_axis.into(), f.z_axis.into()];
        }
        for (slot, c) in posed.capsules.iter().enumerate() {
            let i = CAPSULE_BASE + slot;
            let raw = raw_bits([c.a(), c.b(), c.axis(), c.ref_dir()], [c.radius()]);
            if !first && seen[i] == raw {
                continue;
            }
            seen[i] = raw;
            self.changed_at[i] = generation;
            let axis = c.axis();
            let ref_dir = c.ref_dir();
            self.round_geom[slot] = RoundGeom {
                origin: c.a().into(),
                e1: ref_dir.into(),
                e2: axis.cross(ref_dir).into(),
                e3: axis.into(),
                radius: c.radius(),
                length: c.length(),
            };
        }
        let h = &posed.head;
        let raw = raw_bits([h.center(), h.pole(), h.ref_dir()], [h.radius()]);
        if first || seen[HEAD] != raw {
            seen[HEAD] = raw;
            self.changed_at[HEAD] = generation;
            self.round_geom[CAPSULE_COUNT] = RoundGeom {
                origin: h.center().into(),
                e1: h.ref_dir().into(),
                e2: h.side().into(),
                e3: h.pole().into(),
                radius: h.radius(),
                length: 0.0,
            };
        }
    }

    /// `Σ λ (x' + R' v')` over target `j`'s active entries, world, metres
    /// (after [`DecodePlan::prepare`] and [`DecodePlan::fill_geometry`]).
    /// An entry whose element has not changed since this target was last
    /// summed adds its stored term: the same inputs give the same term, so
    /// the sum is bit for bit the one recomputed from scratch.
    #[inline]
    pub fn weighted_sum(&mut self, j: usize) -> Vec3A {
        let t = &self.targets[j];
        let since = self.computed_at[j];
        let mut acc = Vec3A::ZERO;
        let (lo, hi) = (t.tri.0 as usize, t.tri.1 as usize);
        for (e, term) in self.tri[lo..hi].iter().zip(&mut self.tri_terms[lo..hi]) {
            let tri = e.triangle as usize;
            if since == 0 || self.changed_at[tri] > since {
                let [a, b, c] = self.tri_vertices[tri];
                let [f1, f2, f3] = self.tri_frames[tri];
                let [u, v, w] = e.uvw_w;
                *term = a * u + b * v + c * w + (f1 * e.v_w[0] + f2 * e.v_w[1] + f3 * e.v_w[2]);
            }
            acc += *term;
        }
        let (lo, hi) = (t.round.0 as usize, t.round.1 as usize);
        for (e, term) in self.round[lo..hi].iter().zip(&mut self.round_terms[lo..hi]) {
            let slot = e.slot as usize;
            let i = if slot == CAPSULE_COUNT {
                HEAD
            } else {
                CAPSULE_BASE + slot
            };
            if since == 0 || self.changed_at[i] > since {
                let g = &self.round_geom[slot];
                let c1 = e.k_w[0] + g.radius * e.p_w[0];
                let c2 = e.k_w[1] + g.radius * e.p_w[1];
                let c3 = e.k_w[2] + g.radius * e.p_w[2] + g.length * e.tau_w;
                *term = g.origin * e.w + g.e1 * c1 + g.e2 * c2 + g.e3 * c3;
            }
            acc += *term;
        }
        self.computed_at[j] = self.generation;
        acc
    }
}

/// The bits of `v` then `s`, zero-padded (to compare posed data exactly:
/// `==` on floats would take −0 for +0 and never match a NaN).
#[inline(always)]
fn raw_bits<const N: usize, const M: usize>(v: [Vec3; N], s: [f32; M]) -> [u32; 16] {
    let mut out = [0u32; 16];
    for k in 0..N {
        out[3 * k] = v[k].x.to_bits();
        out[3 * k + 1] = v[k].y.to_bits();
        out[3 * k + 2] = v[k].z.to_bits();
    }
    for k in 0..M {
        out[3 * N + k] = s[k].to_bits();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::encode::entry_point_frame;
    use super::super::kernel::ElementCache;
    use super::super::test_humanoid::test_humanoid;
    use super::super::{decode, encode, BodyModel, Measurements, Retargeted};
    use super::*;
    use glam::{Affine3A, Quat};

    /// The frame-by-frame Equation 1 the plan replaces (the decode before
    /// the plan): per entry the element's point and frame from the kernel,
    /// `x' + R'(v τ'/τ)` (triangles: `x' + R'((v − h n̂) τ'/τ + h' n̂)`, the
    /// skin heights of `super::skin`), weighted, divided by Σλ, then the
    /// floor term.
    fn reference(
        frame: &EgoFrame,
        avatar: &BodyModel,
        posed: &PosedBody,
        j: usize,
    ) -> Option<Vec3> {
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
            let ratio = if tau > 1e-6 {
                avatar.tau[k] / tau
            } else {
                leg_ratio
            };
            let mut v = frame.vector_ls[k];
            if i < CAPSULE_BASE {
                let blend = frame.skin_blend[k];
                v.z -= blend * frame.skin_height[k];
                v *= ratio;
                v.z += blend * avatar.skin_lift_at(i, frame.coords[k]);
            } else {
                v *= ratio;
            }
            acc += (x + r * v) * w;
            wsum += w;
        }
        (wsum > 0.0).then(|| {
            let p = acc / wsum;
            let lf = frame.floor_weight[j];
            Vec3::new(
                p.x,
                (1.0 - lf) * p.y + lf * (frame.floor_height[j] * leg_ratio + posed.floor_y),
                p.z,
            )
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
        let perf =
            BodyModel::from_skeleton_anthropometric(&ps, &pm, &Measurements::default()).unwrap();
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

    /// Reusing the plan and the stored terms of unchanged elements gives
    /// bit for bit what a fresh output gives: across whole new poses, poses
    /// where only one limb or one finger moved (most terms reused), and
    /// target masks that skip targets on some decodes (their terms must not
    /// be taken as current later); a new encode into the same frame
    /// rebuilds the plan (the stamp).
    #[test]
    fn cached_plan_is_bit_identical_and_follows_the_encode() {
        use super::super::{decode_targets, ALL_TARGETS, BODY_TARGETS, FINGERTIP_TARGETS};
        let (ps, pm) = test_humanoid(1.0, &[]);
        let perf =
            BodyModel::from_skeleton_anthropometric(&ps, &pm, &Measurements::default()).unwrap();
        let moved = |w: &[Affine3A], joint: &str, angle: f32| -> Vec<Affine3A> {
            let mut w2 = w.to_vec();
            // Rotate the joint's subtree about the joint in world space.
            let j = ps.find(joint).unwrap();
            let pivot = Affine3A::from_translation(w[j].translation.into());
            let r = pivot * Affine3A::from_rotation_y(angle) * pivot.inverse();
            for k in 0..ps.len() {
                let mut a = Some(k);
                while let Some(x) = a {
                    if x == j {
                        w2[k] = r * w[k];
                        break;
                    }
                    a = ps.parents[x];
                }
            }
            w2
        };
        let mut frame = EgoFrame::new();
        let mut reused = Retargeted::new();
        let mut checks = 0;
        for seed in 0..3 {
            encode(
                &perf,
                &perf.posed(&random_world(&ps, seed, 0.9)),
                &mut frame,
            );
            let base = random_world(&ps, 100 + seed, 0.5);
            let worlds = [
                base.clone(),
                moved(&base, "rightLowerArm", 0.3),
                moved(&base, "rightLowerArm", 0.3),
                moved(&base, "leftIndexIntermediate", 0.4),
                moved(&base, "rightUpperLeg", -0.2),
                random_world(&ps, 200 + seed, 0.5),
            ];
            for (k, w) in worlds.iter().enumerate() {
                let posed = perf.posed(w);
                let mask = [BODY_TARGETS, ALL_TARGETS, FINGERTIP_TARGETS][k % 3];
                decode_targets(&frame, &perf, &posed, mask, &mut reused);
                let mut fresh = Retargeted::new();
                decode(&frame, &perf, &posed, &mut fresh);
                for j in (0..TARGET_COUNT).filter(|j| mask >> j & 1 == 1) {
                    assert_eq!(reused.is_valid(j), fresh.is_valid(j));
                    assert_eq!(
                        reused.position_ws[j].to_array().map(f32::to_bits),
                        fresh.position_ws[j].to_array().map(f32::to_bits),
                        "seed {seed} pose {k} target {j}"
                    );
                    assert_eq!(
                        reused.max_weight[j].to_bits(),
                        fresh.max_weight[j].to_bits()
                    );
                    assert_eq!(reused.dominant[j], fresh.dominant[j]);
                    assert_eq!(
                        reused.nearest_distance[j].to_bits(),
                        fresh.nearest_distance[j].to_bits()
                    );
                    checks += 1;
                }
            }
        }
        assert!(checks > 200, "{checks}");
    }
}

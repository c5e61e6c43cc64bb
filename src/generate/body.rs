//! The shells of the generated body (trunk, neck, head, limb tubes, palms,
//! digit tubes, feet), their skin weights and region labels.

use glam::{Vec2, Vec3};

use super::regions::{Region, FINGER_TAPER, LIMB_TAPER, NECK_TAPER};
use super::shell::{cap_stations, loft, tapered_capsule, vertex_normals, ShellFrame, ShellMesh};
use super::skeleton::{self, BodyLayout};
use super::{Morphology, ShellInfo};
use crate::skeleton::{Digit, HumanBone, Side};

/// Builds every shell of `m`'s body.
pub(super) fn build(m: &Morphology, layout: &BodyLayout) -> Builder {
    let mut b = Builder::default();
    add_trunk(&mut b, m, layout);
    add_neck_and_head(&mut b, m, layout);
    for side in Side::BOTH {
        add_arm(&mut b, m, layout, side);
        add_hand(&mut b, m, layout, side);
        add_leg(&mut b, m, layout, side);
        add_foot(&mut b, m, layout, side);
    }
    b
}

// ---------------------------------------------------------------------------
// Skin weights.

/// Up to four (bone, weight) influences being accumulated for one vertex.
#[derive(Clone, Copy, Debug)]
struct Influences {
    n: usize,
    bones: [HumanBone; 4],
    w: [f32; 4],
}

impl Influences {
    fn one(b: HumanBone) -> Self {
        Self {
            n: 1,
            bones: [b; 4],
            w: [1.0, 0.0, 0.0, 0.0],
        }
    }

    /// Adds `w` to `b` (merging with an existing entry). A fifth bone
    /// replaces the lightest entry if heavier.
    fn add(&mut self, b: HumanBone, w: f32) {
        if w <= 0.0 {
            return;
        }
        if let Some(k) = self.bones[..self.n].iter().position(|x| *x == b) {
            self.w[k] += w;
        } else if self.n < 4 {
            self.bones[self.n] = b;
            self.w[self.n] = w;
            self.n += 1;
        } else {
            let (k, _) = self
                .w
                .iter()
                .enumerate()
                .fold(
                    (0, f32::INFINITY),
                    |a, (i, x)| if *x < a.1 { (i, *x) } else { a },
                );
            if w > self.w[k] {
                self.bones[k] = b;
                self.w[k] = w;
            }
        }
    }

    fn scale(&mut self, k: f32) {
        for w in &mut self.w[..self.n] {
            *w *= k;
        }
    }

    /// Joint indices (= humanoid bone indices) and weights, heaviest first,
    /// summing to 1 (the last used slot takes `1 − Σ others`).
    fn finish(self) -> ([u16; 4], [f32; 4]) {
        let mut e: Vec<(HumanBone, f32)> = (0..self.n)
            .map(|i| (self.bones[i], self.w[i]))
            .filter(|e| e.1 > 1e-6)
            .collect();
        debug_assert!(!e.is_empty(), "a vertex has at least one influence");
        e.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let total: f32 = e.iter().map(|x| x.1).sum();
        let mut joints = [0u16; 4];
        let mut weights = [0f32; 4];
        let mut acc = 0.0;
        for (i, (b, w)) in e.iter().enumerate() {
            joints[i] = b.index() as u16;
            weights[i] = if i + 1 == e.len() {
                1.0 - acc
            } else {
                w / total
            };
            acc += weights[i];
        }
        (joints, weights)
    }
}

/// `3t² − 2t³` of `t` clamped to 0..1.
fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Weights along a chain: `bones[k]` owns the axial interval between
/// `joints_s[k-1]` and `joints_s[k]`; around each joint `joints_s[k]` the
/// weight passes from `bones[k]` to `bones[k+1]` by a smoothstep over
/// `±bands[k]`. Preconditions: `bones.len() == joints_s.len() + 1`, joints
/// increasing, bands not overlapping.
fn chain_weights(s: f32, joints_s: &[f32], bones: &[HumanBone], bands: &[f32]) -> Influences {
    debug_assert_eq!(bones.len(), joints_s.len() + 1);
    for (k, (&j, &h)) in joints_s.iter().zip(bands).enumerate() {
        if s < j + h {
            if s <= j - h {
                return Influences::one(bones[k]);
            }
            let t = smoothstep((s - (j - h)) / (2.0 * h));
            let mut inf = Influences::one(bones[k]);
            inf.w[0] = 1.0 - t;
            inf.add(bones[k + 1], t);
            return inf;
        }
    }
    Influences::one(bones[bones.len() - 1])
}

// ---------------------------------------------------------------------------
// Mesh assembly.

/// The mesh being assembled, one shell at a time.
#[derive(Default)]
pub(super) struct Builder {
    pub(super) positions: Vec<Vec3>,
    pub(super) normals: Vec<Vec3>,
    pub(super) regions: Vec<u16>,
    pub(super) joints: Vec<[u16; 4]>,
    pub(super) weights: Vec<[f32; 4]>,
    pub(super) vertex_bone: Vec<HumanBone>,
    pub(super) indices: Vec<u32>,
    pub(super) shells: Vec<ShellInfo>,
}

impl Builder {
    /// Appends a shell; `attr(p)` gives each vertex's region, influences and segment bone.
    fn add(
        &mut self,
        name: String,
        bone: HumanBone,
        mesh: ShellMesh,
        attr: impl Fn(Vec3) -> (Region, Influences, HumanBone),
    ) {
        let base = self.positions.len();
        let tri0 = self.indices.len() / 3;
        let normals = vertex_normals(&mesh.positions, &mesh.indices);
        for (p, n) in mesh.positions.iter().zip(normals) {
            let (r, inf, vb) = attr(*p);
            let (j, w) = inf.finish();
            self.positions.push(*p);
            self.normals.push(n);
            self.regions.push(r.code());
            self.joints.push(j);
            self.weights.push(w);
            self.vertex_bone.push(vb);
        }
        self.indices
            .extend(mesh.indices.iter().map(|i| i + base as u32));
        self.shells.push(ShellInfo {
            name,
            bone,
            vertices: base..self.positions.len(),
            triangles: tri0..self.indices.len() / 3,
        });
    }
}

/// The bone of `left` on `side`.
fn sided(side: Side, left: HumanBone) -> HumanBone {
    if side == Side::Left {
        left
    } else {
        left.mirror()
    }
}

fn side_suffix(side: Side) -> &'static str {
    if side == Side::Left {
        "l"
    } else {
        "r"
    }
}

/// Body-size scale relative to a 1.75 m adult, for absolute mesh constants.
fn scale(m: &Morphology) -> f32 {
    m.height_m / 1.75
}

/// Linear interpolation in a table of `(u, value)` keys with increasing `u`
/// (smoothstep between keys; clamped outside).
fn keyed(keys: &[(f32, f32)], u: f32) -> f32 {
    if u <= keys[0].0 {
        return keys[0].1;
    }
    for w in keys.windows(2) {
        if u <= w[1].0 {
            let t = smoothstep((u - w[0].0) / (w[1].0 - w[0].0));
            return w[0].1 + (w[1].1 - w[0].1) * t;
        }
    }
    keys[keys.len() - 1].1
}

// ---------------------------------------------------------------------------
// Trunk.

/// Trunk cross-section at height `y`: (half width, front depth, back depth).
struct TrunkProfile {
    keys_y: [f32; 4],
    half_w: [f32; 4],
    front: [f32; 4],
    back: [f32; 4],
}

impl TrunkProfile {
    fn new(m: &Morphology, l: &BodyLayout) -> Self {
        let hips = m.hips_y_m();
        let t = m.trunk_length_m();
        Self {
            keys_y: [
                m.leg_top_y_m(),
                hips + 0.33 * t,
                hips + 0.62 * t,
                l.shoulder_y_m,
            ],
            half_w: [
                0.5 * m.hip_width_m,
                0.5 * m.waist_width_m,
                0.5 * m.chest_width_m,
                0.5 * m.shoulder_width_m + 0.3 * m.upper_arm_radius_m,
            ],
            front: [
                0.5 * 0.95 * m.waist_depth_m,
                0.5 * m.waist_depth_m,
                0.5 * m.chest_depth_m,
                0.38 * m.chest_depth_m,
            ],
            back: [
                0.5 * 1.1 * m.waist_depth_m,
                0.5 * m.waist_depth_m,
                0.5 * m.chest_depth_m,
                0.38 * m.chest_depth_m,
            ],
        }
    }

    fn at(&self, y: f32) -> (f32, f32, f32) {
        let k = |v: &[f32; 4]| {
            let keys: [(f32, f32); 4] = std::array::from_fn(|i| (self.keys_y[i], v[i]));
            keyed(&keys, y)
        };
        (k(&self.half_w), k(&self.front), k(&self.back))
    }
}

fn add_trunk(b: &mut Builder, m: &Morphology, l: &BodyLayout) {
    let prof = TrunkProfile::new(m, l);
    let y0 = prof.keys_y[0];
    let y3 = prof.keys_y[3];
    let y_bottom = y0 - 0.35 * 0.5 * m.hip_width_m;
    let neck_y = m.neck_joint_y_m();
    let y_top = neck_y + 0.02 * scale(m);
    let belly_y = m.hips_y_m() + m.belly_height_frac * m.trunk_length_m();
    let belly_sigma = m.belly_spread_frac * m.trunk_length_m();
    let frame = ShellFrame::new(Vec3::ZERO, Vec3::Y, Vec3::Z);
    let n = 32;
    let section = |y: f32, k: f32| {
        let (hw, fd, bd) = prof.at(y);
        let g = (-0.5 * ((y - belly_y) / belly_sigma).powi(2)).exp();
        move |t: f32| {
            let c = t.cos();
            let depth = if c >= 0.0 {
                fd + m.belly_size_m * g * c * c
            } else {
                bd
            };
            Vec2::new(c * depth, t.sin() * hw) * k
        }
    };
    let mut rings = Vec::new();
    for (off, k) in cap_stations(y0 - y_bottom, 5) {
        let y = y0 - off;
        rings.push(frame.ring(y, n, section(y0, k)));
    }
    let n_body = 26;
    for i in 1..n_body {
        let y = y0 + (y3 - y0) * i as f32 / n_body as f32;
        rings.push(frame.ring(y, n, section(y, 1.0)));
    }
    for (off, k) in cap_stations(y_top - y3, 5).into_iter().rev() {
        rings.push(frame.ring(y3 + off, n, section(y3, k)));
    }
    let mesh = loft(
        &rings,
        Vec3::new(0.0, y_bottom, 0.0),
        Vec3::new(0.0, y_top, 0.0),
    );

    use HumanBone as H;
    let j = |x: H| l.joint(x).y;
    let chain_y = [j(H::Spine), j(H::Chest), j(H::UpperChest), neck_y];
    let chain_b = [H::Hips, H::Spine, H::Chest, H::UpperChest, H::Neck];
    let bands = [
        0.3 * (chain_y[0] - j(H::Hips)),
        0.3 * (chain_y[1] - chain_y[0]),
        0.3 * (chain_y[2] - chain_y[1]),
        0.3 * (chain_y[3] - chain_y[2]),
    ];
    let hips = m.hips_y_m();
    let t = m.trunk_length_m();
    let sc = scale(m);
    let sh_half = 0.5 * m.shoulder_width_m;
    let sh_inner = l.joint(H::LeftShoulder).x;
    let hip_half = 0.5 * m.hip_joint_spacing_m;
    let neck_r = m.neck_radius_m;
    b.add("trunk".into(), H::Hips, mesh, |p| {
        let side = if p.x >= 0.0 { Side::Left } else { Side::Right };
        let (hw, _, _) = prof.at(p.y);
        let front = p.z >= 0.0;
        let region = if p.y > y3 - 0.03 * sc && p.x.abs() > 1.6 * neck_r {
            Region::sided(Region::ShoulderL, side)
        } else if p.y >= hips + 0.55 * t {
            if front {
                Region::Chest
            } else {
                Region::Back
            }
        } else if p.y >= hips + 0.2 * t {
            if front {
                Region::Belly
            } else {
                Region::LowerBack
            }
        } else if !front {
            Region::Buttocks
        } else if p.x.abs() > 0.55 * hw {
            Region::sided(Region::HipL, side)
        } else {
            Region::Belly
        };
        let mut inf = chain_weights(p.y, &chain_y, &chain_b, &bands);
        let w_sh = smoothstep((p.x.abs() - sh_inner) / (sh_half - sh_inner))
            * smoothstep((p.y - (y3 - 0.15 * sc)) / (0.1 * sc));
        let w_leg =
            0.7 * smoothstep((y0 - p.y) / (y0 - y_bottom)) * smoothstep(p.x.abs() / hip_half);
        inf.scale(1.0 - w_sh - w_leg);
        inf.add(sided(side, H::LeftShoulder), w_sh);
        inf.add(sided(side, H::LeftUpperLeg), w_leg);
        let heaviest = (0..inf.n).fold(0, |a, k| if inf.w[k] > inf.w[a] { k } else { a });
        (region, inf, inf.bones[heaviest])
    });
}

// ---------------------------------------------------------------------------
// Neck and head.

fn add_neck_and_head(b: &mut Builder, m: &Morphology, l: &BodyLayout) {
    use HumanBone as H;
    let neck = l.joint(H::Neck);
    let len = m.neck_length_m;
    let r0 = m.neck_radius_m * (1.0 + NECK_TAPER);
    let r1 = m.neck_radius_m * (1.0 - NECK_TAPER);
    let frame = ShellFrame::new(neck, Vec3::Y, Vec3::Z);
    let mesh = tapered_capsule(&frame, len, r0, r1, Vec2::ONE, 16, 0.02 * scale(m), 4);
    let band = 0.3 * len;
    b.add("neck".into(), H::Neck, mesh, |p| {
        let s = p.y - neck.y;
        (
            Region::Neck,
            chain_weights(
                s,
                &[0.0, len],
                &[H::UpperChest, H::Neck, H::Head],
                &[band, band],
            ),
            H::Neck,
        )
    });

    // Head: an ellipsoid with a narrower jaw, a nose bump and ear bumps;
    // bottom pole at the chin, top pole exactly at the crown (height_m).
    let c = l.head_center_ms;
    let ay = 0.5 * m.head_height_m;
    let (rz, rx) = (0.5 * m.head_depth_m, 0.5 * m.head_width_m);
    let nose_h = 0.09 * m.head_depth_m;
    let ear_h = 0.06 * m.head_width_m;
    let frame = ShellFrame::new(c, Vec3::Y, Vec3::Z);
    let (n_rings, n) = (24, 32);
    let wrap = |t: f32| {
        if t > std::f32::consts::PI {
            t - std::f32::consts::TAU
        } else {
            t
        }
    };
    let mut rings = Vec::new();
    for i in 1..n_rings {
        let phi = std::f32::consts::PI * i as f32 / n_rings as f32;
        let s = -ay * phi.cos();
        let f = (s + ay) / (2.0 * ay);
        let k = phi.sin();
        let jaw = if f < 0.45 {
            0.78 + 0.22 * f / 0.45
        } else {
            1.0
        };
        rings.push(frame.ring(s, n, |t| {
            let tw = wrap(t);
            let nose = nose_h * (-((f - 0.40) / 0.06).powi(2)).exp() * (-(tw / 0.22).powi(2)).exp();
            let ear = ear_h
                * (-((f - 0.48) / 0.08).powi(2)).exp()
                * (-((tw.abs() - std::f32::consts::FRAC_PI_2) / 0.2).powi(2)).exp();
            Vec2::new(t.cos() * rz * k, t.sin() * rx * k * jaw)
                + Vec2::new(t.cos(), t.sin()) * (nose + ear)
        }));
    }
    let mesh = loft(&rings, c - Vec3::Y * ay, c + Vec3::Y * ay);
    b.add("head".into(), H::Head, mesh, |p| {
        let f = (p.y - (c.y - ay)) / (2.0 * ay);
        let d = p - c;
        let theta = d.x.atan2(d.z); // 0 front (+Z), +π/2 toward +X (the left)
        let a = theta.abs().to_degrees();
        let side = if d.x >= 0.0 { Side::Left } else { Side::Right };
        let region = if f > 0.85 {
            Region::TopOfHead
        } else if a > 100.0 {
            Region::BackOfHead
        } else if a > 70.0 && f > 0.35 && f < 0.62 {
            Region::sided(Region::EarL, side)
        } else if f >= 0.62 {
            Region::Forehead
        } else if f < 0.13 {
            Region::Chin
        } else if f < 0.30 && a < 28.0 {
            Region::Lips
        } else if (0.30..0.50).contains(&f) && a < 18.0 {
            Region::Nose
        } else {
            Region::sided(Region::CheekL, side)
        };
        (region, Influences::one(H::Head), H::Head)
    });
}

// ---------------------------------------------------------------------------
// Limbs.

/// A limb tube from `start` to `end` whose weights blend `prev` → `own`
/// over `±h0` around `start` and `own` → `next` over `±h1` around `end`;
/// `region(s, length)` labels a vertex at axial `s`.
#[allow(clippy::too_many_arguments)]
fn add_tube(
    b: &mut Builder,
    name: String,
    bones: [HumanBone; 3],
    start: Vec3,
    end: Vec3,
    radii: (f32, f32),
    reference: Vec3,
    bands: (f32, f32),
    spacing: f32,
    region: impl Fn(f32, f32) -> Region,
) {
    let len = start.distance(end);
    let frame = ShellFrame::new(start, end - start, reference);
    let mesh = tapered_capsule(&frame, len, radii.0, radii.1, Vec2::ONE, 16, spacing, 4);
    b.add(name, bones[1], mesh, |p| {
        let s = frame.local(p).x;
        (
            region(s, len),
            chain_weights(s, &[0.0, len], &bones, &[bands.0, bands.1]),
            bones[1],
        )
    });
}

fn add_arm(b: &mut Builder, m: &Morphology, l: &BodyLayout, side: Side) {
    use HumanBone as H;
    let sfx = side_suffix(side);
    let s = |x: H| sided(side, x);
    let spacing = 0.025 * scale(m);
    let (ua0, ua1) = (
        m.upper_arm_radius_m * (1.0 + LIMB_TAPER),
        m.upper_arm_radius_m * (1.0 - LIMB_TAPER),
    );
    let (fa0, fa1) = (
        m.forearm_radius_m * (1.0 + LIMB_TAPER),
        m.forearm_radius_m * (1.0 - LIMB_TAPER),
    );
    let elbow_band = 0.8 * ua1;
    add_tube(
        b,
        format!("upper_arm_{sfx}"),
        [s(H::LeftShoulder), s(H::LeftUpperArm), s(H::LeftLowerArm)],
        l.joint(s(H::LeftUpperArm)),
        l.joint(s(H::LeftLowerArm)),
        (ua0, ua1),
        Vec3::Y,
        (0.8 * ua0, elbow_band),
        spacing,
        |x, len| {
            if x > len - 0.9 * ua1 {
                Region::sided(Region::ElbowL, side)
            } else {
                Region::sided(Region::UpperArmL, side)
            }
        },
    );
    add_tube(
        b,
        format!("forearm_{sfx}"),
        [s(H::LeftUpperArm), s(H::LeftLowerArm), s(H::LeftHand)],
        l.joint(s(H::LeftLowerArm)),
        l.joint(s(H::LeftHand)),
        (fa0, fa1),
        Vec3::Y,
        (elbow_band, 0.6 * fa1),
        spacing,
        |x, _| {
            if x < 0.9 * fa0 {
                Region::sided(Region::ElbowL, side)
            } else {
                Region::sided(Region::ForearmL, side)
            }
        },
    );
}

fn add_leg(b: &mut Builder, m: &Morphology, l: &BodyLayout, side: Side) {
    use HumanBone as H;
    let sfx = side_suffix(side);
    let s = |x: H| sided(side, x);
    let spacing = 0.03 * scale(m);
    let (th0, th1) = (
        m.thigh_radius_m * (1.0 + LIMB_TAPER),
        m.thigh_radius_m * (1.0 - LIMB_TAPER),
    );
    let (sh0, sh1) = (
        m.shin_radius_m * (1.0 + LIMB_TAPER),
        m.shin_radius_m * (1.0 - LIMB_TAPER),
    );
    let knee_band = 0.8 * th1;
    add_tube(
        b,
        format!("thigh_{sfx}"),
        [H::Hips, s(H::LeftUpperLeg), s(H::LeftLowerLeg)],
        l.joint(s(H::LeftUpperLeg)),
        l.joint(s(H::LeftLowerLeg)),
        (th0, th1),
        Vec3::Z,
        (0.5 * th0, knee_band),
        spacing,
        |x, len| {
            if x > len - 0.9 * th1 {
                Region::sided(Region::KneeL, side)
            } else {
                Region::sided(Region::ThighL, side)
            }
        },
    );
    add_tube(
        b,
        format!("shin_{sfx}"),
        [s(H::LeftUpperLeg), s(H::LeftLowerLeg), s(H::LeftFoot)],
        l.joint(s(H::LeftLowerLeg)),
        l.joint(s(H::LeftFoot)),
        (sh0, sh1),
        Vec3::Z,
        (knee_band, 0.6 * sh1),
        spacing,
        |x, _| {
            if x < 0.9 * sh0 {
                Region::sided(Region::KneeL, side)
            } else {
                Region::sided(Region::ShinL, side)
            }
        },
    );
}

// ---------------------------------------------------------------------------
// Hands and feet.

/// Superellipse of exponent 3 through `(cos t, sin t)`: boxier than a circle,
/// still star-shaped so rings stay ordered by angle.
fn boxy(t: f32) -> Vec2 {
    let f = |x: f32| x.signum() * x.abs().powf(2.0 / 3.0);
    Vec2::new(f(t.cos()), f(t.sin()))
}

fn add_hand(b: &mut Builder, m: &Morphology, l: &BodyLayout, side: Side) {
    use HumanBone as H;
    let sfx = side_suffix(side);
    let hand = sided(side, H::LeftHand);
    let wrist = l.joint(hand);
    let axis = Vec3::X * side.sign();
    let frame = ShellFrame::new(wrist, axis, Vec3::Y);
    let pl = m.palm_length_m;
    let (s0, s1) = (-0.08 * pl, pl + 0.3 * m.finger_radius_m[2]);
    let half_w = |s: f32| 0.5 * m.palm_width_m * (0.78 + 0.22 * smoothstep((s - s0) / (s1 - s0)));
    let half_t =
        |s: f32| 0.5 * m.palm_thickness_m * (0.9 + 0.1 * ((s - s0) / (s1 - s0)).clamp(0.0, 1.0));
    let ring = |s: f32, k: f32| {
        frame.ring(s, 16, move |t| {
            boxy(t) * Vec2::new(half_t(s), half_w(s)) * k
        })
    };
    let (c0, c1) = (half_t(s0), half_t(s1));
    let mut rings = Vec::new();
    for (off, k) in cap_stations(c0, 3) {
        rings.push(ring(s0, k).into_iter().map(|p| p - axis * off).collect());
    }
    let n_body = 8;
    for i in 1..n_body {
        rings.push(ring(s0 + (s1 - s0) * i as f32 / n_body as f32, 1.0));
    }
    for (off, k) in cap_stations(c1, 3).into_iter().rev() {
        rings.push(ring(s1, k).into_iter().map(|p| p + axis * off).collect());
    }
    let mesh = loft(
        &rings,
        frame.point(s0 - c0, Vec2::ZERO),
        frame.point(s1 + c1, Vec2::ZERO),
    );
    let fingers = [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little].map(|d| {
        (
            H::finger_bone(side, d, 0),
            l.joint(H::finger_bone(side, d, 0)),
        )
    });
    let lower = sided(side, H::LeftLowerArm);
    let wrist_band = 0.6 * m.forearm_radius_m * (1.0 - LIMB_TAPER);
    b.add(format!("palm_{sfx}"), hand, mesh, |p| {
        let loc = frame.local(p);
        // The tolerance keeps the ring's side vertices (θ = ±90°, y ≈ ±1e-9) on the back on both hands.
        let region = if loc.y < -1e-6 {
            Region::sided(Region::PalmL, side)
        } else {
            Region::sided(Region::BackOfHandL, side)
        };
        let (fb, fp) = fingers.iter().fold(fingers[0], |a, f| {
            if (f.1.z - p.z).abs() < (a.1.z - p.z).abs() {
                *f
            } else {
                a
            }
        });
        let knuckle_s = frame.local(fp).x;
        let d = Digit::ALL[fb.finger().map_or(1, |f| f.1.index())];
        let inf = chain_weights(
            loc.x,
            &[0.0, knuckle_s],
            &[lower, hand, fb],
            &[wrist_band, 0.6 * m.finger_radius_m[d.index()]],
        );
        (region, inf, hand)
    });

    for d in Digit::ALL {
        let segs = l.digit_segments_m[d.index()];
        let total: f32 = segs.iter().sum();
        let r = m.finger_radius_m[d.index()];
        let (r0, r1) = (r * (1.0 + FINGER_TAPER), r * (1.0 - FINGER_TAPER));
        let base_bone = H::finger_bone(side, d, 0);
        let base = l.joint(base_bone);
        let frame = ShellFrame::new(base, skeleton::digit_direction(side, d), Vec3::Y);
        let mesh = tapered_capsule(&frame, total - r1, r0, r1, Vec2::ONE, 10, total / 9.0, 3);
        let joints_s = [0.0, segs[0], segs[0] + segs[1]];
        let bones = [
            hand,
            base_bone,
            H::finger_bone(side, d, 1),
            H::finger_bone(side, d, 2),
        ];
        let radius_at = |s: f32| r * (1.0 + FINGER_TAPER - 2.0 * FINGER_TAPER * s / total);
        let bands = [
            (0.8 * r0).min(0.35 * segs[0]),
            (0.8 * radius_at(joints_s[1])).min(0.35 * segs[1]),
            (0.8 * radius_at(joints_s[2])).min(0.35 * segs[2]),
        ];
        b.add(format!("{}_{sfx}", d.name()), base_bone, mesh, |p| {
            let s = frame.local(p).x;
            let seg = if s < joints_s[1] {
                0
            } else if s < joints_s[2] {
                1
            } else {
                2
            };
            (
                Region::finger_segment(side, d, seg),
                chain_weights(s, &joints_s, &bones, &bands),
                H::finger_bone(side, d, seg),
            )
        });
    }
}

fn add_foot(b: &mut Builder, m: &Morphology, l: &BodyLayout, side: Side) {
    use HumanBone as H;
    let sfx = side_suffix(side);
    let foot = sided(side, H::LeftFoot);
    let toes = sided(side, H::LeftToes);
    let fl = m.foot_length_m;
    let x = l.joint(foot).x + side.sign() * 0.08 * m.foot_width_m;
    let frame = ShellFrame::new(Vec3::new(x, 0.0, l.heel_z_m), Vec3::Z, Vec3::Y);
    let height = |s: f32| {
        m.ankle_height_m * keyed(&[(0.0, 1.3), (0.3, 1.35), (0.72, 0.6), (1.0, 0.42)], s / fl)
    };
    let width = |s: f32| {
        m.foot_width_m
            * keyed(
                &[(0.0, 0.62), (0.3, 0.75), (0.72, 1.0), (1.0, 0.85)],
                s / fl,
            )
    };
    // Cross-section: an ellipse of the local height and width whose bottom
    // touches y = 0; the caps shrink it about a fixed centre.
    let ring = |s_at: f32, s_prof: f32, k: f32| {
        let (h, w) = (height(s_prof), width(s_prof));
        frame.ring(s_at, 16, move |t| {
            Vec2::new(0.5 * h + t.cos() * 0.5 * h * k, t.sin() * 0.5 * w * k)
        })
    };
    let (c0, c1) = (0.35 * width(0.0), 0.35 * width(fl));
    let (sa, sb) = (c0, fl - c1);
    let mut rings = Vec::new();
    for (off, k) in cap_stations(c0, 4) {
        rings.push(ring(sa - off, sa, k));
    }
    let n_body = 14;
    for i in 1..n_body {
        let s = sa + (sb - sa) * i as f32 / n_body as f32;
        rings.push(ring(s, s, 1.0));
    }
    for (off, k) in cap_stations(c1, 4).into_iter().rev() {
        rings.push(ring(sb + off, sb, k));
    }
    let mesh = loft(
        &rings,
        frame.point(0.0, Vec2::new(0.5 * height(sa), 0.0)),
        frame.point(fl, Vec2::new(0.5 * height(sb), 0.0)),
    );
    let toes_s = l.joint(toes).z - l.heel_z_m;
    let band = 0.15 * m.foot_width_m;
    b.add(format!("foot_{sfx}"), foot, mesh, |p| {
        let s = frame.local(p).x;
        let region = if p.y < 0.25 * height(s.clamp(sa, sb)) {
            Region::sided(Region::SoleL, side)
        } else if s > toes_s {
            Region::sided(Region::ToesL, side)
        } else {
            Region::sided(Region::FootL, side)
        };
        let inf = chain_weights(s, &[toes_s], &[foot, toes], &[band]);
        let bone = if s > toes_s { toes } else { foot };
        (region, inf, bone)
    });
}

//! [`BodyModel::from_skeleton_anthropometric`]: a coarse body surface from a
//! skeleton's rest pose plus anthropometric ratios (the performer's surface,
//! and the fallback for avatars without a mesh).
//!
//! Every size is a ratio times a length measured on the skeleton (stature
//! `H`, shoulder width, hip-joint spacing, hand length), so the builder is
//! scale-equivariant: the model of a skeleton scaled by `k` is the model
//! scaled by `k`. Ratios are rounded adult values (NASA-STD-3000 style
//! stature fractions); they only need to be plausible — a mesh fit replaces
//! them for avatars.
//!
//! Body axes come from the rest pose: up `+Y`, lateral = from the right to
//! the left upper arm (horizontal), forward = lateral × up (`+Z` for a VRM
//! T-pose). The trunk grid assumes the spine joints run through the middle
//! of the trunk's depth; the face and head offsets are measured from the
//! head joint (the skull base).

use glam::{Affine3A, Vec3};
use serde::{Deserialize, Serialize};

use super::body::BodyModel;
use super::layout::{self, ANCHORS, ANCHOR_COUNT, ELEMENTS, TRIANGLE_COUNT};
use crate::error::{Error, Result};
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side, Skeleton};
use crate::surface::ElementKind;

/// Optional body measurements overriding the values estimated from the
/// skeleton (metres; each must be finite and positive when given).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Measurements {
    /// Stature `H`. Default: (head joint − lowest ankle) height / 0.861.
    pub height: Option<f32>,
    /// Biacromial (shoulder) width. Default: distance between the upper-arm joints.
    pub shoulder_width: Option<f32>,
    /// Waist circumference. Default: a waist between chest and hips.
    pub waist_girth: Option<f32>,
    /// Hip circumference. Default: hip breadth 1.9 × the hip-joint spacing.
    pub hip_girth: Option<f32>,
    /// Hand length (wrist crease to middle fingertip). Default: twice the
    /// wrist → middle-MCP distance.
    pub hand_length: Option<f32>,
}

/// Half-width of an ellipse of circumference `girth` whose depth/width
/// ratio is `ratio` (Ramanujan's second approximation, error < 10⁻⁴ here).
fn half_width_from_girth(girth: f32, ratio: f32) -> f32 {
    let h = ((1.0 - ratio) / (1.0 + ratio)).powi(2);
    girth
        / (std::f32::consts::PI * (1.0 + ratio) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt())))
}

struct Rest<'a> {
    skeleton: &'a Skeleton,
    map: &'a HumanoidMap,
    world: Vec<Affine3A>,
    inv: Vec<Affine3A>,
}

impl Rest<'_> {
    fn joint(&self, b: HumanBone) -> Result<usize> {
        self.map
            .joint(b)
            .filter(|&j| j < self.skeleton.len())
            .ok_or_else(|| {
                Error::invalid(
                    "anthropometric body model",
                    format!("the skeleton has no '{b}' joint"),
                )
            })
    }
    fn pos(&self, j: usize) -> Vec3 {
        self.world[j].translation.into()
    }
    fn pos_of(&self, b: HumanBone) -> Option<Vec3> {
        self.map
            .joint(b)
            .filter(|&j| j < self.skeleton.len())
            .map(|j| self.pos(j))
    }
    fn point_ls(&self, j: usize, p_ws: Vec3) -> Vec3 {
        self.inv[j].transform_point3(p_ws)
    }
    /// A world radius (metres) in joint `j`'s frame: [`BodyModel::pose`]
    /// multiplies it back by the joint's uniform scale.
    fn radius_ls(&self, j: usize, r_ws: f32) -> f32 {
        r_ws / crate::surface::uniform_scale(&self.world[j])
    }
    fn dir_ls(&self, j: usize, d_ws: Vec3) -> Vec3 {
        self.inv[j].transform_vector3(d_ws).normalize_or(Vec3::Z)
    }
    /// The joint's local axis (±X, ±Y, ±Z) nearest the world direction `d_ws`.
    fn nearest_axis_ls(&self, j: usize, d_ws: Vec3) -> Vec3 {
        let d = self.inv[j].transform_vector3(d_ws);
        let a = d.abs();
        if a.x >= a.y && a.x >= a.z {
            Vec3::X * d.x.signum()
        } else if a.y >= a.z {
            Vec3::Y * d.y.signum()
        } else {
            Vec3::Z * d.z.signum()
        }
    }
}

fn horizontal(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

impl BodyModel {
    /// Builds a coarse body surface for `skeleton` from its rest pose and
    /// anthropometric ratios (see the module docs), with `measurements`
    /// overriding the estimated sizes. Digits absent from `map` (per
    /// [`HumanoidMap::digits`]) get no capsules and no fingertip target.
    ///
    /// Errors if a VRM-required bone (hips, spine, head, arms, legs, hands,
    /// feet) is not mapped, a measurement is not finite and positive, or the
    /// rest pose is degenerate (no shoulder width).
    pub fn from_skeleton_anthropometric(
        skeleton: &Skeleton,
        map: &HumanoidMap,
        measurements: &Measurements,
    ) -> Result<BodyModel> {
        let ctx = "anthropometric body model";
        for (name, v) in [
            ("height", measurements.height),
            ("shoulder_width", measurements.shoulder_width),
            ("waist_girth", measurements.waist_girth),
            ("hip_girth", measurements.hip_girth),
            ("hand_length", measurements.hand_length),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::invalid(
                        ctx,
                        format!("measurement {name} = {v} must be finite and positive"),
                    ));
                }
            }
        }
        let world = skeleton.rest_world_vec();
        let inv = world.iter().map(|m| m.inverse()).collect();
        let r = Rest {
            skeleton,
            map,
            world,
            inv,
        };
        use HumanBone as B;
        for b in crate::skeleton::REQUIRED_BONES {
            r.joint(b)?;
        }
        let jp = |b: HumanBone| r.joint(b).map(|j| r.pos(j));

        // Body axes and stature.
        let up = Vec3::Y;
        let shoulders = jp(B::LeftUpperArm)? - jp(B::RightUpperArm)?;
        let lateral = horizontal(shoulders).try_normalize().ok_or_else(|| {
            Error::invalid(
                ctx,
                "the upper-arm joints coincide horizontally: no left/right axis",
            )
        })?;
        let forward = lateral.cross(up);
        let foot_y = jp(B::LeftFoot)?.y.min(jp(B::RightFoot)?.y);
        let head = jp(B::Head)?;
        let height = measurements.height.unwrap_or((head.y - foot_y) / 0.861);
        if !(height.is_finite() && height > 0.0) {
            return Err(Error::invalid(
                ctx,
                "the head joint is not above the ankles: cannot estimate the stature",
            ));
        }
        let h = height;

        // Trunk widths (half widths along `lateral`, half depths along `forward`).
        let shoulder_width = measurements
            .shoulder_width
            .unwrap_or(horizontal(shoulders).length());
        let chest_w = 0.42 * shoulder_width;
        let chest_d = 0.065 * h;
        let hip_spacing = horizontal(jp(B::LeftUpperLeg)? - jp(B::RightUpperLeg)?).length();
        let hip_w = match measurements.hip_girth {
            Some(g) => half_width_from_girth(g, 0.7),
            None => 0.95 * hip_spacing.max(0.05 * h),
        };
        let hip_d = 0.7 * hip_w;
        let waist_w = match measurements.waist_girth {
            Some(g) => half_width_from_girth(g, 0.75),
            None => 0.85 * 0.5 * (chest_w + hip_w),
        };
        let waist_d = 0.75 * waist_w;

        // Trunk level heights.
        let s_y = 0.5 * (jp(B::LeftUpperArm)?.y + jp(B::RightUpperArm)?.y);
        let h_y = jp(B::Hips)?.y;
        let l_y = 0.5 * (jp(B::LeftUpperLeg)?.y + jp(B::RightUpperLeg)?.y);
        let span = s_y - h_y;
        let low = l_y.min(h_y);
        // (height, half width, half depth) per level.
        let front = [
            (s_y - 0.03 * h, chest_w, 0.8 * chest_d),
            (h_y + 0.62 * span, chest_w, chest_d),
            (h_y + 0.32 * span, waist_w, waist_d),
            (h_y + 0.16 * span, 0.5 * (waist_w + hip_w), 1.05 * waist_d),
            (low - 0.03 * h, hip_w, 0.9 * hip_d),
        ];
        let back = [
            (h_y + 0.78 * span, chest_w, chest_d),
            (
                h_y + 0.45 * span,
                0.5 * (chest_w + waist_w),
                0.5 * (chest_d + waist_d),
            ),
            (h_y + 0.15 * span, waist_w, waist_d),
            (low - 0.06 * h, hip_w, hip_d),
        ];

        let mut anchor_ws = [Vec3::ZERO; ANCHOR_COUNT];
        let mut anchor_joint = [0u32; ANCHOR_COUNT];
        // Trunk anchors: bone = first candidate whose joint is not above the level.
        let trunk_bone = |k: usize, y: f32| -> Result<usize> {
            let present: Vec<usize> = ANCHORS[k]
                .bones
                .iter()
                .filter_map(|&b| map.joint(b))
                .filter(|&j| j < skeleton.len())
                .collect();
            let last = *present.last().ok_or_else(|| {
                Error::invalid(ctx, format!("no bone for anchor {}", ANCHORS[k].name))
            })?;
            Ok(present
                .iter()
                .copied()
                .find(|&j| r.pos(j).y <= y + 0.01 * h)
                .unwrap_or(last))
        };
        for side in Side::BOTH {
            let sx = side.sign();
            for (lvl, &(y, w, d)) in front.iter().enumerate() {
                let k = layout::anchor_front(lvl, side);
                let j = trunk_bone(k, y)?;
                let base = r.pos(j) + up * (y - r.pos(j).y);
                anchor_ws[k] = base + lateral * (sx * w) + forward * d;
                anchor_joint[k] = j as u32;
            }
            for (lvl, &(y, w, d)) in back.iter().enumerate() {
                let k = layout::anchor_back(lvl, side);
                let j = trunk_bone(k, y)?;
                let base = r.pos(j) + up * (y - r.pos(j).y);
                anchor_ws[k] = base + lateral * (sx * w) - forward * d;
                anchor_joint[k] = j as u32;
            }
        }

        // Face and head, from the head joint.
        let head_j = r.joint(B::Head)? as u32;
        anchor_ws[layout::ANCHOR_NOSE] = head + up * (0.02 * h) + forward * (0.055 * h);
        anchor_joint[layout::ANCHOR_NOSE] = head_j;
        for side in Side::BOTH {
            let sx = side.sign();
            anchor_ws[layout::anchor_temple(side)] =
                head + up * (0.04 * h) + lateral * (sx * 0.04 * h) + forward * (0.03 * h);
            anchor_ws[layout::anchor_jaw(side)] =
                head - up * (0.01 * h) + lateral * (sx * 0.035 * h) + forward * (0.015 * h);
            anchor_joint[layout::anchor_temple(side)] = head_j;
            anchor_joint[layout::anchor_jaw(side)] = head_j;
        }

        let mut capsules: Vec<(u8, u32, Vec3, Vec3, f32, Vec3)> = Vec::new(); // (id, joint, a_ws, b_ws, r, ref_ls)
        let mut targets: Vec<(u8, u32, Vec3)> = Vec::new(); // (id, joint, p_ws)
        let mut palm_normal_of = [Vec3::ZERO; 2];
        let mut heel_y = [0.0f32; 2];

        for side in Side::BOTH {
            let si = layout::side_index(side);
            let sx = side.sign();
            let pick = |l: HumanBone, r_: HumanBone| if side == Side::Left { l } else { r_ };
            // Hand frame.
            let hand_j = r.joint(pick(B::LeftHand, B::RightHand))?;
            let wrist = r.pos(hand_j);
            let elbow = jp(pick(B::LeftLowerArm, B::RightLowerArm))?;
            let proximal = |d: Digit| r.pos_of(layout::finger_bone(side, d, 0));
            let hand_len =
                measurements
                    .hand_length
                    .unwrap_or_else(|| match proximal(Digit::Middle) {
                        Some(p) => 2.0 * p.distance(wrist),
                        None => 0.72 * wrist.distance(elbow),
                    });
            let l = hand_len;
            let bases: Vec<Vec3> = [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little]
                .iter()
                .filter_map(|&d| proximal(d))
                .collect();
            let hand_dir = if bases.is_empty() {
                (wrist - elbow).normalize_or(lateral * sx)
            } else {
                (bases.iter().copied().sum::<Vec3>() / bases.len() as f32 - wrist)
                    .normalize_or(lateral * sx)
            };
            let across = match (proximal(Digit::Index), proximal(Digit::Little)) {
                (Some(i), Some(k)) => crate::surface::perpendicular_unit(i - k, hand_dir),
                _ => crate::surface::perpendicular_unit(forward, hand_dir),
            };
            let normal = (hand_dir.cross(across) * sx).normalize_or(-up);
            palm_normal_of[si] = normal;
            let t = 0.06 * l;
            let index_mcp = proximal(Digit::Index)
                .unwrap_or(wrist + hand_dir * (0.5 * l) + across * (0.2 * l))
                + normal * t;
            let little_mcp = proximal(Digit::Little)
                .unwrap_or(wrist + hand_dir * (0.47 * l) - across * (0.2 * l))
                + normal * t;
            let wrist_c = wrist + hand_dir * (0.03 * l) + normal * t;
            let [wl, wt, im, lm] = layout::anchors_palm(side);
            anchor_ws[wl] = wrist_c - across * (0.2 * l);
            anchor_ws[wt] = wrist_c + across * (0.2 * l);
            anchor_ws[im] = index_mcp;
            anchor_ws[lm] = little_mcp;
            for k in [wl, wt, im, lm] {
                anchor_joint[k] = hand_j as u32;
            }
            let [tp, ti, tl] = layout::palm_targets(side);
            targets.push((tp as u8, hand_j as u32, wrist_c));
            targets.push((ti as u8, hand_j as u32, index_mcp));
            targets.push((tl as u8, hand_j as u32, little_mcp));
            targets.push((
                layout::dorsum_target(side) as u8,
                hand_j as u32,
                wrist + hand_dir * (0.3 * l) - normal * t,
            ));

            // Foot.
            let foot_j = r.joint(pick(B::LeftFoot, B::RightFoot))?;
            let ankle = r.pos(foot_j);
            let toes = r.pos_of(pick(B::LeftToes, B::RightToes));
            let foot_fwd = toes
                .map(|p| horizontal(p - ankle))
                .and_then(|v| v.try_normalize())
                .unwrap_or(forward);
            let medial = -lateral * sx;
            let sole_y = if ankle.y >= 0.0 && ankle.y <= 0.08 * h {
                0.0
            } else {
                ankle.y - 0.039 * h
            };
            heel_y[si] = sole_y;
            let at_sole = |p: Vec3| Vec3::new(p.x, sole_y, p.z);
            let heel = at_sole(ankle - foot_fwd * (0.035 * h));
            let ball = at_sole(toes.unwrap_or(ankle + foot_fwd * (0.085 * h)));
            let (hw_heel, hw_ball) = (0.018 * h, 0.028 * h);
            let [hi, ho, bi, bo] = layout::anchors_sole(side);
            anchor_ws[hi] = heel + medial * hw_heel;
            anchor_ws[ho] = heel - medial * hw_heel;
            anchor_ws[bi] = ball + medial * hw_ball;
            anchor_ws[bo] = ball - medial * hw_ball;
            for k in [hi, ho, bi, bo] {
                anchor_joint[k] = foot_j as u32;
            }
            let [sh, sbi, sbo] = layout::sole_targets(side);
            targets.push((sh as u8, foot_j as u32, heel));
            targets.push((sbi as u8, foot_j as u32, anchor_ws[bi]));
            targets.push((sbo as u8, foot_j as u32, anchor_ws[bo]));

            // Limb capsules and the elbow / knee targets.
            let limb =
                |a: HumanBone, b: HumanBone, ratio: f32| -> Result<(u32, Vec3, Vec3, f32, Vec3)> {
                    let ja = r.joint(a)?;
                    Ok((
                        ja as u32,
                        r.pos(ja),
                        jp(b)?,
                        ratio * h,
                        r.nearest_axis_ls(ja, forward),
                    ))
                };
            let rows = [
                (
                    layout::upper_arm(side),
                    limb(
                        pick(B::LeftUpperArm, B::RightUpperArm),
                        pick(B::LeftLowerArm, B::RightLowerArm),
                        0.026,
                    )?,
                ),
                (
                    layout::forearm(side),
                    limb(
                        pick(B::LeftLowerArm, B::RightLowerArm),
                        pick(B::LeftHand, B::RightHand),
                        0.02,
                    )?,
                ),
                (
                    layout::thigh(side),
                    limb(
                        pick(B::LeftUpperLeg, B::RightUpperLeg),
                        pick(B::LeftLowerLeg, B::RightLowerLeg),
                        0.042,
                    )?,
                ),
                (
                    layout::shin(side),
                    limb(
                        pick(B::LeftLowerLeg, B::RightLowerLeg),
                        pick(B::LeftFoot, B::RightFoot),
                        0.027,
                    )?,
                ),
            ];
            for (id, (j, a, b, rad, rf)) in rows {
                capsules.push((id as u8, j, a, b, rad, rf));
            }
            let elbow_j = r.joint(pick(B::LeftLowerArm, B::RightLowerArm))?;
            targets.push((
                layout::elbow_target(side) as u8,
                elbow_j as u32,
                r.pos(elbow_j),
            ));
            let knee_j = r.joint(pick(B::LeftLowerLeg, B::RightLowerLeg))?;
            targets.push((
                layout::knee_target(side) as u8,
                knee_j as u32,
                r.pos(knee_j),
            ));

            // Fingers.
            for digit in map.digits(side) {
                let bone = |s: usize| layout::finger_bone(side, digit, s);
                let (j0, j1) = (r.joint(bone(0))?, r.joint(bone(1))?);
                let (p0, p1) = (r.pos(j0), r.pos(j1));
                let (j2, p2) = match map.joint(bone(2)).filter(|&j| j < skeleton.len()) {
                    Some(j) => (j, r.pos(j)),
                    None => (j1, p1 + (p1 - p0) * 0.7),
                };
                // Tip: an unmapped child of the distal joint (an end site), else extrapolated.
                let end = skeleton
                    .children(j2)
                    .into_iter()
                    .find(|&c| map.bone_of_joint(c).is_none())
                    .map(|c| r.pos(c));
                let p3 = end.filter(|_| j2 != j1).unwrap_or(p2 + (p2 - p1) * 0.8);
                let radii = match digit {
                    Digit::Thumb => [0.055, 0.05, 0.045],
                    Digit::Little => [0.041, 0.037, 0.033],
                    _ => [0.048, 0.043, 0.038],
                };
                let (ends, joints) = ([p0, p1, p2, p3], [j0, j1, j2]);
                for s in 0..3 {
                    let rad = radii[s] * l;
                    let (a, mut b) = (ends[s], ends[s + 1]);
                    if s == 2 {
                        // The distal cap ends at the tip.
                        let d = b - a;
                        b = a + d
                            * ((d.length() - rad).max(0.5 * d.length()) / d.length().max(1e-9));
                    }
                    let j = joints[s];
                    capsules.push((
                        layout::finger_capsule(side, digit, s) as u8,
                        j as u32,
                        a,
                        b,
                        rad,
                        r.nearest_axis_ls(j, forward),
                    ));
                }
                // Fingertip pad: 3/4 along the distal segment, on the palm side
                // (the thumb pad faces between the palm normal and the index).
                let (a, b) = (p2, ends[3]);
                let axis = (b - a).normalize_or(hand_dir);
                let pad_dir = match digit {
                    Digit::Thumb => normal + (index_mcp - p2).normalize_or(Vec3::ZERO),
                    _ => normal,
                };
                let pad = crate::surface::perpendicular_unit(pad_dir, axis);
                let tip_b = capsules.last().map(|c| c.3).unwrap_or(b);
                targets.push((
                    layout::fingertip(side, digit) as u8,
                    j2 as u32,
                    a + (tip_b - a) * 0.75 + pad * (radii[2] * l),
                ));
            }
        }

        // Triangles, wound outward.
        let mut triangle_anchors = Vec::with_capacity(TRIANGLE_COUNT);
        for e in ELEMENTS.iter().filter(|e| e.kind == ElementKind::Triangle) {
            let [a, b, c] = e.anchors.map(|k| k as u16);
            let out = match e.part {
                layout::BodyPart::TrunkBack => -forward,
                layout::BodyPart::Palm(s) => palm_normal_of[layout::side_index(s)],
                layout::BodyPart::Sole(_) => -up,
                _ => forward,
            };
            let [pa, pb, pc] = [a, b, c].map(|k| anchor_ws[k as usize]);
            let n = (pb - pa).cross(pc - pa);
            triangle_anchors.push(if n.dot(out) >= 0.0 {
                [a, b, c]
            } else {
                [a, c, b]
            });
        }

        capsules.sort_by_key(|c| c.0);
        targets.sort_by_key(|t| t.0);
        let head_center = head + up * (0.06 * h) - forward * (0.015 * h);
        let heel = 0.5 * (heel_y[0] + heel_y[1]);
        let leg = |u: HumanBone, k: HumanBone, f: HumanBone| -> Result<f32> {
            Ok(jp(u)?.distance(jp(k)?) + jp(k)?.distance(jp(f)?) + jp(f)?.y - heel)
        };
        let leg_length = 0.5
            * (leg(B::LeftUpperLeg, B::LeftLowerLeg, B::LeftFoot)?
                + leg(B::RightUpperLeg, B::RightLowerLeg, B::RightFoot)?);
        let mut model = BodyModel {
            joint_count: skeleton.len(),
            anchor_joint: anchor_joint.to_vec(),
            anchor_offset_ls: (0..ANCHOR_COUNT)
                .map(|k| r.point_ls(anchor_joint[k] as usize, anchor_ws[k]))
                .collect(),
            triangle_anchors,
            capsule_layout: capsules.iter().map(|c| c.0).collect(),
            capsule_joint: capsules.iter().map(|c| c.1).collect(),
            capsule_a_ls: capsules
                .iter()
                .map(|c| r.point_ls(c.1 as usize, c.2))
                .collect(),
            capsule_b_ls: capsules
                .iter()
                .map(|c| r.point_ls(c.1 as usize, c.3))
                .collect(),
            capsule_radius: capsules
                .iter()
                .map(|c| r.radius_ls(c.1 as usize, c.4))
                .collect(),
            capsule_ref_ls: capsules.iter().map(|c| c.5).collect(),
            head_joint: head_j,
            head_center_ls: r.point_ls(head_j as usize, head_center),
            head_radius: r.radius_ls(head_j as usize, 0.05 * h),
            head_pole_ls: r.dir_ls(head_j as usize, up),
            head_ref_ls: r.dir_ls(head_j as usize, forward),
            target_layout: targets.iter().map(|t| t.0).collect(),
            target_joint: targets.iter().map(|t| t.1).collect(),
            target_offset_ls: targets
                .iter()
                .map(|t| r.point_ls(t.1 as usize, t.2))
                .collect(),
            tau: Vec::new(),
            leg_length,
            standing_sacrum_height: h_y - heel,
            skin_height: Vec::new(),
        };
        model.compute_tau(skeleton);
        model.validate()?;
        Ok(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::egocentric::layout::{ELEMENT_COUNT, TARGET_COUNT};
    use crate::surface::SurfacePrimitive;

    use crate::egocentric::test_humanoid as humanoid;

    fn model() -> (Skeleton, HumanoidMap, BodyModel) {
        let (s, m) = humanoid::test_humanoid(1.0, &[]);
        let b = BodyModel::from_skeleton_anthropometric(&s, &m, &Measurements::default()).unwrap();
        (s, m, b)
    }

    /// Ramanujan's perimeter: a circle (ratio 1) of half-width w has girth
    /// 2πw, so the half-width of girth 2π is 1.
    #[test]
    fn girth_of_a_circle() {
        assert!((half_width_from_girth(std::f32::consts::TAU, 1.0) - 1.0).abs() < 1e-6);
        // Ellipse 1 × 0.5: perimeter 4.8442 (tabulated), so half-width 1.
        assert!((half_width_from_girth(4.844_224, 0.5) - 1.0).abs() < 1e-4);
    }

    /// In the T-pose facing +Z: trunk front triangles face +Z, back ones −Z,
    /// soles −Y, palms −Y (palms down), face +Z; all 65 elements and 28
    /// targets exist for a five-digit rig.
    #[test]
    fn rest_surface_faces_outward() {
        let (s, _, b) = model();
        let p = b.posed(&s.rest_world_vec());
        assert_eq!(p.element_present.count_ones() as usize, ELEMENT_COUNT);
        assert_eq!(p.target_present.count_ones() as usize, TARGET_COUNT);
        for (i, t) in p.triangles.iter().enumerate() {
            let n = t.face_normal();
            let want = match layout::ELEMENTS[i].part {
                layout::BodyPart::TrunkFront | layout::BodyPart::Face => Vec3::Z,
                layout::BodyPart::TrunkBack => -Vec3::Z,
                _ => -Vec3::Y,
            };
            assert!(
                n.dot(want) > 0.3,
                "{}: normal {n}",
                layout::ELEMENTS[i].name
            );
            assert!(!t.is_degenerate(), "{}", layout::ELEMENTS[i].name);
        }
        // Soles on the floor (the test rig stands at y = 0), head above the shoulders.
        for side in Side::BOTH {
            for j in layout::sole_targets(side) {
                assert!(p.targets_ws[j].y.abs() < 1e-5);
            }
        }
        assert!(p.head.center().y > 1.55 && p.head.radius() > 0.07);
    }

    /// Rest-pose sanity that the weights rely on: the elbow target is the
    /// lower-arm joint; fingertip pads lie on their distal capsule's surface;
    /// palm targets are on the palm triangles' plane.
    #[test]
    fn targets_sit_where_documented() {
        let (s, m, b) = model();
        let w = s.rest_world_vec();
        let p = b.posed(&w);
        let elbow: Vec3 = w[m.joint(HumanBone::LeftLowerArm).unwrap()]
            .translation
            .into();
        assert!(p.targets_ws[layout::elbow_target(Side::Left)].distance(elbow) < 1e-6);
        for side in Side::BOTH {
            for d in Digit::ALL {
                let cap = &p.capsules[layout::finger_capsule(side, d, 2) - layout::CAPSULE_BASE];
                let sd = cap.signed_distance(p.targets_ws[layout::fingertip(side, d)]);
                assert!(sd.abs() < 1e-5, "{side:?} {d:?}: {sd}");
            }
            let tri = &p.triangles[layout::palm(side)[0]];
            let j = layout::palm_targets(side)[1];
            assert!(tri.signed_distance(p.targets_ws[j]).abs() < 1e-5);
        }
    }

    /// τ by hand: left elbow target (leftLowerArm joint) to the right upper-arm
    /// capsule (rightUpperArm joint) runs lowerArm → upperArm → shoulder →
    /// upperChest → shoulder → upperArm: 0.28 + 0.1513 + 0.0300 + 0.0300
    /// + 0.1513 (test rig rest positions). And τ is symmetric in left/right.
    #[test]
    fn tau_closed_form() {
        let (_, _, b) = model();
        let shoulder = Vec3::new(0.15, 0.02, 0.0).length(); // leftShoulder → leftUpperArm
        let clav = Vec3::new(0.03, 0.11, 0.0).length(); // upperChest → leftShoulder
        let want = 0.28 + 2.0 * shoulder + 2.0 * clav;
        let got = b.tau(
            layout::elbow_target(Side::Left),
            layout::upper_arm(Side::Right),
        );
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        assert_eq!(
            b.tau(
                layout::elbow_target(Side::Right),
                layout::upper_arm(Side::Left)
            ),
            got
        );
        // Absent pairs are 0, present ones positive.
        for &j in &b.target_layout {
            for i in 0..ELEMENT_COUNT {
                if !layout::is_own_chain(i, j as usize) {
                    assert!(b.tau(j as usize, i) > 0.0, "τ({j}, {i}) = 0");
                }
            }
        }
    }

    /// Measurements override the estimates: a larger hip girth widens the
    /// hip line, a given height scales the face; a non-positive measurement
    /// and a missing required bone are errors naming the culprit.
    #[test]
    fn measurements_and_errors() {
        let (s, m, b) = model();
        let wide = BodyModel::from_skeleton_anthropometric(
            &s,
            &m,
            &Measurements {
                hip_girth: Some(1.6),
                ..Default::default()
            },
        )
        .unwrap();
        let k = layout::anchor_front(4, Side::Left);
        assert!(wide.anchor_offset_ls[k].x > b.anchor_offset_ls[k].x + 0.05);
        let err = BodyModel::from_skeleton_anthropometric(
            &s,
            &m,
            &Measurements {
                height: Some(-1.0),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(err.to_string().contains("height"), "{err}");
        let mut m2 = m.clone();
        m2.joint_of[HumanBone::LeftFoot.index()] = None;
        let err =
            BodyModel::from_skeleton_anthropometric(&s, &m2, &Measurements::default()).unwrap_err();
        assert!(err.to_string().contains("leftFoot"), "{err}");
    }

    /// JSON round trip keeps the model bit for bit; a truncated array or an
    /// out-of-range joint fails validation.
    #[test]
    fn serde_round_trip_and_validation() {
        let (_, _, b) = model();
        let json = serde_json::to_string(&b).unwrap();
        let back: BodyModel = serde_json::from_str(&json).unwrap();
        assert_eq!(back, b);
        let mut bad = b.clone();
        bad.capsule_radius.pop();
        assert!(bad.validate().is_err());
        let mut bad = b.clone();
        bad.target_joint[0] = 10_000;
        assert!(bad.validate().unwrap_err().to_string().contains("10000"));
        let mut bad = b;
        bad.tau[3] = f32::NAN;
        assert!(bad.validate().is_err());
    }
}

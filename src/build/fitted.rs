//! A body for takes without a mesh (BVH, VRMA, a glTF take): the
//! generator's parametric body fitted to the take's bone lengths
//! ([`crate::generate::fit_morphology`]), posed into the take's rest pose,
//! skinned to the take's own joints and calibrated like any avatar
//! ([`super::calibrate_avatar`]). The result ([`PerformerBody`]) is the
//! coarse surface on the take's joint indices plus a region-labelled mesh
//! in the take's rest pose (world, metres) for measurements on meshes.
//!
//! Posing (generator bind pose → take rest pose), per humanoid bone `b`,
//! parents first: the world rotation `Q_b = arc(Q_p·g_b, t_b)·Q_p` (`g_b`,
//! `t_b` the generator's and the take's direction from `b`'s joint to the
//! joint ending its segment; `Q_hips` turns +Z to the take's facing) — a
//! minimal-twist transport of the parent's frame; the hand also turns
//! about its axis so that its knuckle line (index → little) matches the
//! take's. Trunk bones between the hips and the neck, and the shoulders,
//! keep their parent's rotation (a rest spine is nearly straight; a
//! clavicle's direction differs between rigs more than between people).
//! Joint targets `T_b`: the take's joint for mapped limb, neck, head and
//! digit bones; otherwise carried rigidly from the parent,
//! `T_b = T_p + Q_p·(g_b − g_p)`. A vertex with generator weights `w_i` on
//! bones `b_i` goes to `Σ w_i (T_i + Q_i·(v − g_i))`. Its skin weights move
//! to the mapped joint of each bone, or of its nearest mapped humanoid
//! ancestor.
//!
//! Why: the anthropometric coarse surface fitted from the bare skeleton
//! alone has no mesh to lie on and no regions to measure contacts with;
//! this body gives both, at the price of one generation and one mesh
//! calibration (timings in `docs/perfbody.md`).

use glam::{Quat, Vec3};

use crate::avatar::{Avatar, Material, Mesh, MeshBinding};
use crate::error::{Error, Result};
use crate::generate::{fit_morphology, generate, GeneratedBody, Morphology};
use crate::skeleton::rest::facing;
use crate::skeleton::{Digit, HumanBone, HumanoidMap, Side, Skeleton, HUMAN_BONE_COUNT};
use crate::take::SourceFormat;

use crate::calibrate::{calibrate_avatar, Calibration, Subject};

/// A performer's body built from a bare skeleton (see the module docs).
#[derive(Clone, Debug)]
pub struct PerformerBody {
    /// The calibration on the take's own skeleton (joint indices of the
    /// skeleton given to [`fitted_body`]); `subject` is
    /// [`Subject::Performer`], the asset named `"performer"`.
    pub calibration: Calibration,
    /// The take's skeleton with the region-labelled, skinned body mesh
    /// (`meshes[0]`, bind pose = the skeleton's rest pose, world metres).
    pub avatar: Avatar,
    /// The morphology the mesh was generated from.
    pub morphology: Morphology,
    /// Standing height, metres (the mesh's vertical extent).
    pub standing_height: f32,
    /// What was measured, assumed or fell back, for people.
    pub notes: Vec<String>,
}

/// Builds the performer body of `skeleton` mapped by `map` (see the module
/// docs). Deterministic: the same skeleton and map give the same body.
///
/// # Errors
/// When a bone the fit needs is unmapped (hips, legs, feet, upper and lower
/// arms, head), the fitted morphology is invalid, or the calibration of the
/// posed mesh fails; the message names the bone or field.
pub fn fitted_body(skeleton: &Skeleton, map: &HumanoidMap) -> Result<PerformerBody> {
    let fitted = fit_morphology(skeleton, map)?;
    let g = generate(&fitted.morphology, "performer")?;
    let mesh = pose_mesh(&g, skeleton, map)?;
    let humanoid_hints = HumanBone::ALL
        .iter()
        .filter_map(|&b| map.joint(b).map(|j| (b, j)))
        .collect();
    let avatar = Avatar {
        name: "performer".into(),
        format: SourceFormat::Generated,
        node_of_joint: (0..skeleton.len()).collect(),
        skeleton: skeleton.clone(),
        meshes: vec![mesh],
        materials: vec![Material {
            name: "skin".into(),
            base_color: fitted.morphology.skin_color,
            ..Material::default()
        }],
        images: Vec::new(),
        humanoid_hints,
        animations: Vec::new(),
        warnings: Vec::new(),
        first_person: Default::default(),
    };
    let mut calibration = calibrate_avatar(&avatar, map)
        .map_err(|e| Error::invalid("performer body", e.to_string()))?;
    calibration.subject = Subject::Performer;
    calibration.asset.name = "performer".into();
    let mut notes = vec![format!(
        "body generated at {:.3} m from the skeleton's {} measured lengths",
        fitted.morphology.height_m,
        fitted.measured.len()
    )];
    notes.extend(fitted.notes);
    notes.extend(calibration.notes.iter().cloned());
    Ok(PerformerBody {
        standing_height: calibration.standing_height,
        calibration,
        avatar,
        morphology: fitted.morphology,
        notes,
    })
}

/// The joint whose segment direction `b` takes (both rigs must have it).
fn direction_child(b: HumanBone, has: &dyn Fn(HumanBone) -> bool) -> Option<HumanBone> {
    use HumanBone as B;
    if let Some((side, d, s)) = b.finger() {
        return (s < 2).then(|| HumanBone::finger_bone(side, d, s + 1));
    }
    let list: &[HumanBone] = match b {
        B::Neck => &[B::Head],
        B::LeftUpperArm => &[B::LeftLowerArm],
        B::RightUpperArm => &[B::RightLowerArm],
        B::LeftLowerArm => &[B::LeftHand],
        B::RightLowerArm => &[B::RightHand],
        B::LeftUpperLeg => &[B::LeftLowerLeg],
        B::RightUpperLeg => &[B::RightLowerLeg],
        B::LeftLowerLeg => &[B::LeftFoot],
        B::RightLowerLeg => &[B::RightFoot],
        B::LeftFoot => &[B::LeftToes],
        B::RightFoot => &[B::RightToes],
        B::LeftHand | B::RightHand => {
            let side = b.side().unwrap_or(Side::Left);
            return [Digit::Middle, Digit::Index, Digit::Ring, Digit::Little]
                .into_iter()
                .map(|d| HumanBone::finger_bone(side, d, 0))
                .find(|&c| has(c));
        }
        _ => &[],
    };
    list.iter().copied().find(|&c| has(c))
}

/// Whether the take's joint is the target of bone `b` (else `b` is carried
/// from its parent): everything mapped but the spine between hips and neck
/// and the shoulders.
fn positioned(b: HumanBone) -> bool {
    use HumanBone as B;
    !matches!(
        b,
        B::Spine | B::Chest | B::UpperChest | B::LeftShoulder | B::RightShoulder
    )
}

/// Per humanoid bone, the rotation `Q_b` and joint target `T_b` taking the
/// generator's bind pose to `skeleton`'s rest pose (module docs).
fn bone_transforms(
    g: &GeneratedBody,
    skeleton: &Skeleton,
    map: &HumanoidMap,
) -> (Vec<Quat>, Vec<Vec3>) {
    let p = skeleton.rest_positions();
    let at = |b: HumanBone| map.joint(b).filter(|&j| j < p.len()).map(|j| p[j]);
    let gj = &g.layout.joints_ms;
    let mut q = vec![Quat::IDENTITY; HUMAN_BONE_COUNT];
    let mut t = vec![Vec3::ZERO; HUMAN_BONE_COUNT];
    let turn = Quat::from_rotation_arc(Vec3::Z, facing(skeleton, map));
    for b in HumanBone::ALL {
        let k = b.index();
        let Some(parent) = b.parent() else {
            q[k] = turn;
            t[k] = at(b).unwrap_or(gj[k]);
            continue;
        };
        let (qp, tp) = (q[parent.index()], t[parent.index()]);
        let mut qb = qp;
        if let Some(c) = direction_child(b, &|c| map.has(c)).filter(|_| map.has(b)) {
            let (dg, dt) = (
                qp * (gj[c.index()] - gj[k]),
                at(c).zip(at(b)).map(|(c, b)| c - b),
            );
            if let (Some(a), Some(d)) = (dg.try_normalize(), dt.and_then(Vec3::try_normalize)) {
                qb = Quat::from_rotation_arc(a, d) * qp;
            }
        }
        if matches!(b, HumanBone::LeftHand | HumanBone::RightHand) {
            qb = knuckle_roll(g, b, qb, &at).unwrap_or(qb) * qb;
        }
        q[k] = qb.normalize();
        t[k] = match at(b) {
            Some(pos) if positioned(b) => pos,
            _ => tp + qp * (gj[k] - gj[parent.index()]),
        };
    }
    (q, t)
}

/// The turn about the hand's axis taking the generator's knuckle line
/// (index → little proximal, rotated by `q_hand`) onto the take's; `None`
/// when either is missing or parallel to the axis.
fn knuckle_roll(
    g: &GeneratedBody,
    hand: HumanBone,
    q_hand: Quat,
    at: &dyn Fn(HumanBone) -> Option<Vec3>,
) -> Option<Quat> {
    let side = hand.side()?;
    let (i, l) = (
        HumanBone::finger_bone(side, Digit::Index, 0),
        HumanBone::finger_bone(side, Digit::Little, 0),
    );
    let m = HumanBone::finger_bone(side, Digit::Middle, 0);
    let gj = &g.layout.joints_ms;
    let axis = (at(m)? - at(hand)?).try_normalize()?;
    let flat = |v: Vec3| (v - axis * v.dot(axis)).try_normalize();
    let a = flat(q_hand * (gj[i.index()] - gj[l.index()]))?;
    let b = flat(at(i)? - at(l)?)?;
    let angle = a.cross(b).dot(axis).atan2(a.dot(b));
    Some(Quat::from_axis_angle(axis, angle))
}

/// The generated mesh posed into `skeleton`'s rest pose and skinned to its
/// joints (module docs).
fn pose_mesh(g: &GeneratedBody, skeleton: &Skeleton, map: &HumanoidMap) -> Result<Mesh> {
    let (q, t) = bone_transforms(g, skeleton, map);
    let gj = &g.layout.joints_ms;
    // Joint of each generator bone on the take: its own or its nearest
    // mapped ancestor's.
    let joint_of: Vec<u16> = HumanBone::ALL
        .iter()
        .map(|&b| {
            let j = map
                .joint(b)
                .or_else(|| b.parent_in(|x| map.has(x)).and_then(|a| map.joint(a)))
                .or_else(|| map.joint(HumanBone::Hips))
                .ok_or_else(|| Error::invalid("performer body", "hips are not mapped"))?;
            u16::try_from(j).map_err(|_| {
                Error::invalid("performer body", format!("joint {j} beyond 65535 joints"))
            })
        })
        .collect::<Result<_>>()?;
    let src = g.mesh();
    let MeshBinding::Skinned { joints, weights } = &src.binding else {
        return Err(Error::invalid(
            "performer body",
            "generated mesh is not skinned",
        ));
    };
    let mut positions = Vec::with_capacity(src.positions.len());
    let mut normals = Vec::with_capacity(src.positions.len());
    let mut new_joints = Vec::with_capacity(src.positions.len());
    let mut new_weights = Vec::with_capacity(src.positions.len());
    for (v, (&pv, (js, ws))) in src
        .positions
        .iter()
        .zip(joints.iter().zip(weights))
        .enumerate()
    {
        let (mut pos, mut nrm) = (Vec3::ZERO, Vec3::ZERO);
        let mut out_j = [0u16; 4];
        let mut out_w = [0f32; 4];
        let mut used = 0;
        for (&b, &w) in js.iter().zip(ws) {
            if w <= 0.0 {
                continue;
            }
            let b = b as usize;
            pos += w * (t[b] + q[b] * (pv - gj[b]));
            nrm += w * (q[b] * src.normals.get(v).copied().unwrap_or(Vec3::Y));
            let j = joint_of[b];
            match out_j[..used].iter().position(|&x| x == j) {
                Some(k) => out_w[k] += w,
                None => {
                    out_j[used] = j;
                    out_w[used] = w;
                    used += 1;
                }
            }
        }
        positions.push(pos);
        normals.push(nrm.normalize_or(Vec3::Y));
        new_joints.push(out_j);
        new_weights.push(out_w);
    }
    Ok(Mesh {
        name: "performer body".into(),
        positions,
        normals,
        uvs: Vec::new(),
        indices: src.indices.clone(),
        binding: MeshBinding::Skinned {
            joints: new_joints,
            weights: new_weights,
        },
        material: Some(0),
        regions: src.regions.clone(),
    })
}

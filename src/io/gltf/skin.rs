//! The skeleton of a glTF document: which nodes become joints, and their
//! bind pose from the skins' inverse bind matrices.
//!
//! Joints are the union of all skins' joints and the VRM humanoid nodes, plus
//! every ancestor of those (so the hierarchy is complete). A file with no skin
//! and no humanoid makes every node a joint.
//!
//! Bind pose: a skin joint's model-space bind transform is the inverse of its
//! inverse bind matrix (IBM). Per the glTF spec the skinned mesh node's own
//! transform does not affect skinning (vertices go through `joint_world ·
//! IBM` only), so IBMs and vertex positions together already define one
//! model space and the mesh node's transform is ignored. A joint without an
//! IBM composes its node-local transform onto its parent's bind transform;
//! a root joint without one uses its node world transform.
//!
//! Bind space placement: some converters (FBX → glTF, Z-up centimetres)
//! write IBMs and vertices in a space rotated and scaled away from the
//! scene. When the transform that puts the skin's top joint at its
//! node-pose world transform (`world(top) · IBM(top)`) changes units (its
//! scale is not 1), the skin's bind space and vertices are mapped into the
//! scene by it; otherwise (well-formed files, or a root merely posed
//! differently in the node pose) the IBM space is model space as is.
//! Example: FBX2glTF's Quaternius files hang the skeleton under an armature
//! node rotated −90° about X and scaled ×100 over a Z-up bind space whose
//! unit is 100 scene units (bind joint heights ~0.01), and `Root` undoes the
//! rotation: `world(top) · IBM(top)` is 100 × (−90° about X), so the bind
//! pose comes out Y-up in metres (Adventurer: head joint 1.59 m, feet 0.02 m),
//! the same placement three.js renders (`joint_world · IBM · v`). Joint
//! world transforms keep that ×100 scale, as in the scene.

use glam::{Affine3A, Mat4, Quat, Vec3};

use ::gltf::json;

use super::read::{read_f32, AccessorData};
use crate::error::{Error, Result, Warning};
use crate::skeleton::{HumanBone, Skeleton, Transform};

/// Node hierarchy facts shared by the mesh and animation readers.
pub(crate) struct Hierarchy {
    /// Parent node of each node.
    pub parent: Vec<Option<usize>>,
    /// Node indices, parents before children.
    pub order: Vec<usize>,
    /// `parent_from_node` as written in the file (the node pose).
    pub local: Vec<Affine3A>,
    /// `world_from_node` in the node pose.
    pub world: Vec<Affine3A>,
}

/// The context string for node `i`: `glTF node 7 'LeftHand'`.
pub(crate) fn node_ctx(root: &json::Root, i: usize) -> String {
    match root.nodes.get(i).and_then(|n| n.name.as_deref()) {
        Some(name) => format!("glTF node {i} '{name}'"),
        None => format!("glTF node {i}"),
    }
}

/// The node's `parent_from_node` (matrix or TRS), checked finite.
fn node_local(root: &json::Root, i: usize) -> Result<Affine3A> {
    let n = &root.nodes[i];
    let m = match n.matrix {
        Some(m) => Affine3A::from_mat4(Mat4::from_cols_array(&m)),
        None => {
            let t = n.translation.map_or(Vec3::ZERO, Vec3::from_array);
            let r = n
                .rotation
                .as_ref()
                .map_or(Quat::IDENTITY, |q| Quat::from_array(q.0));
            let s = n.scale.map_or(Vec3::ONE, Vec3::from_array);
            let r = if r.is_finite() && r.length_squared() > 1e-12 {
                r.normalize()
            } else {
                r
            };
            Affine3A::from_scale_rotation_translation(s, r, t)
        }
    };
    if !m.is_finite() {
        return Err(Error::invalid(node_ctx(root, i), "transform is not finite"));
    }
    Ok(m)
}

/// Parents, a parents-first order and node-pose transforms of every node.
/// Errors on a node with two parents or a cycle.
pub(crate) fn hierarchy(root: &json::Root) -> Result<Hierarchy> {
    let n = root.nodes.len();
    let mut parent = vec![None; n];
    for (i, node) in root.nodes.iter().enumerate() {
        for c in node.children.iter().flatten() {
            let c = c.value();
            if c >= n {
                return Err(Error::invalid(
                    node_ctx(root, i),
                    format!("child {c} is out of range ({n} nodes)"),
                ));
            }
            if parent[c].is_some() || c == i {
                return Err(Error::invalid(
                    node_ctx(root, c),
                    "has more than one parent (the node graph must be a tree)",
                ));
            }
            parent[c] = Some(i);
        }
    }
    let mut children = vec![Vec::new(); n];
    for (i, p) in parent.iter().enumerate() {
        if let Some(p) = *p {
            children[p].push(i);
        }
    }
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<usize> = (0..n).rev().filter(|&i| parent[i].is_none()).collect();
    while let Some(i) = stack.pop() {
        order.push(i);
        stack.extend(children[i].iter().rev());
    }
    if order.len() != n {
        return Err(Error::invalid(
            "glTF nodes",
            "the node hierarchy has a cycle",
        ));
    }
    let mut local = vec![Affine3A::IDENTITY; n];
    let mut world = vec![Affine3A::IDENTITY; n];
    for &i in &order {
        local[i] = node_local(root, i)?;
        world[i] = match parent[i] {
            Some(p) => world[p] * local[i],
            None => local[i],
        };
    }
    Ok(Hierarchy {
        parent,
        order,
        local,
        world,
    })
}

/// The skeleton read from a document.
pub(crate) struct SkeletonInfo {
    /// The skeleton in its bind pose.
    pub skeleton: Skeleton,
    /// Node of each joint.
    pub node_of_joint: Vec<usize>,
    /// Joint of each node, if it is one.
    pub joint_of_node: Vec<Option<usize>>,
    /// `world_from_joint` in the bind pose, per joint.
    pub bind_world: Vec<Affine3A>,
    /// Per skin, the map from the space of its inverse bind matrices (and of
    /// its meshes' vertices) to model space; identity for most files.
    pub model_from_bind: Vec<Affine3A>,
}

/// Inverse bind matrices of skin `s`, one per joint (identity when absent).
fn skin_ibms(root: &json::Root, buffers: &[Vec<u8>], s: usize) -> Result<Vec<Mat4>> {
    let skin = &root.skins[s];
    let n = skin.joints.len();
    let Some(acc) = skin.inverse_bind_matrices else {
        return Ok(vec![Mat4::IDENTITY; n]);
    };
    let d: AccessorData<f32> = read_f32(root, buffers, acc.value(), &[16]).map_err(|e| {
        Error::new(
            e.kind,
            format!("glTF skin {s} inverseBindMatrices: {}", e.context),
            e.message,
        )
    })?;
    if d.count() < n {
        return Err(Error::invalid(
            format!("glTF skin {s}"),
            format!(
                "{n} joints but accessor {} holds only {} inverse bind matrices",
                acc.value(),
                d.count()
            ),
        ));
    }
    Ok((0..n).map(|j| Mat4::from_cols_slice(d.get(j))).collect())
}

/// Builds the skeleton (see the module doc for the joint set and bind pose).
pub(crate) fn build_skeleton(
    root: &json::Root,
    buffers: &[Vec<u8>],
    h: &Hierarchy,
    humanoid: &[(HumanBone, usize)],
    warnings: &mut Vec<Warning>,
) -> Result<SkeletonInfo> {
    let n = root.nodes.len();
    if n == 0 {
        return Err(Error::invalid("glTF nodes", "the file has no nodes"));
    }
    let mut is_joint = vec![false; n];
    for (s, skin) in root.skins.iter().enumerate() {
        if skin.joints.is_empty() {
            return Err(Error::invalid(format!("glTF skin {s}"), "has no joints"));
        }
        for (k, j) in skin.joints.iter().enumerate() {
            let f = is_joint.get_mut(j.value()).ok_or_else(|| {
                Error::invalid(
                    format!("glTF skin {s} joint {k}"),
                    format!("node {} is out of range ({n} nodes)", j.value()),
                )
            })?;
            *f = true;
        }
    }
    for &(_, node) in humanoid {
        is_joint[node] = true;
    }
    if !is_joint.iter().any(|&f| f) {
        is_joint.iter_mut().for_each(|f| *f = true);
    }
    for i in 0..n {
        if is_joint[i] {
            let mut p = h.parent[i];
            while let Some(q) = p {
                if is_joint[q] {
                    break;
                }
                is_joint[q] = true;
                p = h.parent[q];
            }
        }
    }
    // IBMs: the first skin to bind a joint wins; disagreements are counted.
    let mut bind_of: Vec<Option<Affine3A>> = vec![None; n];
    let mut model_from_bind = vec![Affine3A::IDENTITY; root.skins.len()];
    for s in 0..root.skins.len() {
        let ibms = skin_ibms(root, buffers, s)?;
        let mut binds = Vec::with_capacity(ibms.len());
        for (j, ibm) in root.skins[s].joints.iter().zip(&ibms) {
            let node = j.value();
            let bind = ibm.inverse();
            if !bind.is_finite() || ibm.determinant().abs() < 1e-18 {
                return Err(Error::invalid(
                    format!("glTF skin {s}, joint {}", node_ctx(root, node)),
                    "inverse bind matrix is singular or not finite",
                ));
            }
            binds.push(Affine3A::from_mat4(bind));
        }
        // The bind space of the IBMs may differ from the scene (FBX
        // conversions: Z-up centimetres). Place it so that the skin's top
        // joint sits where the scene puts it: model_from_bind = world(top) · IBM(top).
        let skin_nodes: Vec<usize> = root.skins[s].joints.iter().map(|j| j.value()).collect();
        let top = skin_nodes.iter().position(|&node| {
            let mut p = h.parent[node];
            while let Some(q) = p {
                if skin_nodes.contains(&q) {
                    return false;
                }
                p = h.parent[q];
            }
            true
        });
        if let Some(k) = top {
            let c = h.world[skin_nodes[k]] * binds[k].inverse();
            // Only a change of units (scale) marks a differently placed bind
            // space; a rigid difference is indistinguishable from the top
            // joint simply being posed in the node pose, so it is kept.
            let det = c.matrix3.determinant();
            let unit_change = det.is_finite() && (det.abs().cbrt() - 1.0).abs() > 1e-3;
            if c.is_finite() && unit_change && det.abs() > 1e-12 {
                model_from_bind[s] = c;
                for b in &mut binds {
                    *b = c * *b;
                }
            }
        }
        if s > 0 && !model_from_bind[s].abs_diff_eq(model_from_bind[0], 1e-4) {
            warnings.push(Warning::new(
                format!("glTF skin {s}"),
                "its bind space is placed differently from skin 0's",
            ));
        }
        let mut disagree = 0usize;
        for (j, bind) in root.skins[s].joints.iter().zip(binds) {
            let node = j.value();
            match bind_of[node] {
                None => bind_of[node] = Some(bind),
                Some(first) => {
                    if !first.abs_diff_eq(bind, 1e-4) {
                        disagree += 1;
                    }
                }
            }
        }
        if disagree > 0 {
            warnings.push(Warning::new(
                format!("glTF skin {s}"),
                format!("{disagree} joints have inverse bind matrices that differ from an earlier skin's; the first skin's are kept"),
            ));
        }
    }
    let joints: Vec<usize> = (0..n).filter(|&i| is_joint[i]).collect();
    let mut slot = vec![usize::MAX; n];
    for (k, &node) in joints.iter().enumerate() {
        slot[node] = k;
    }
    let mut world_bind = vec![Affine3A::IDENTITY; n];
    for &i in &h.order {
        if !is_joint[i] {
            continue;
        }
        world_bind[i] = match (bind_of[i], h.parent[i]) {
            (Some(b), _) => b,
            (None, Some(p)) => world_bind[p] * h.local[i],
            (None, None) => h.world[i],
        };
    }
    let mut names = Vec::with_capacity(joints.len());
    let mut parents = Vec::with_capacity(joints.len());
    let mut rest = Vec::with_capacity(joints.len());
    let mut seen = std::collections::HashSet::new();
    let mut differ = 0usize;
    let mut worst = (0.0f32, 0usize);
    for &node in &joints {
        let base = match root.nodes[node].name.as_deref() {
            Some(s) if !s.is_empty() => s.to_string(),
            _ => format!("node{node}"),
        };
        let name = if seen.contains(&base) {
            format!("{base}#{node}")
        } else {
            base
        };
        seen.insert(name.clone());
        names.push(name);
        let p = h.parent[node];
        parents.push(p.map(|p| slot[p]));
        let local = match p {
            Some(p) => world_bind[p].inverse() * world_bind[node],
            None => world_bind[node],
        };
        let t = Transform::from_affine(&local).ok_or_else(|| {
            Error::invalid(
                node_ctx(root, node),
                "bind transform is degenerate (zero scale or not finite)",
            )
        })?;
        if bind_of[node].is_some() {
            if let Some(node_t) = Transform::from_affine(&h.local[node]) {
                let angle = t.rotation.angle_between(node_t.rotation);
                if angle > 0.05 {
                    differ += 1;
                    if angle > worst.0 {
                        worst = (angle, node);
                    }
                }
            }
        }
        rest.push(t);
    }
    if differ > 0 {
        warnings.push(Warning::new(
            "glTF skins",
            format!(
                "the node pose differs from the bind pose at {differ} joints (largest {:.0}° at {}); the rest pose is the bind pose",
                worst.0.to_degrees(),
                node_ctx(root, worst.1)
            ),
        ));
    }
    let (skeleton, order) = Skeleton::from_unordered(names, parents, rest)?;
    let node_of_joint: Vec<usize> = order.iter().map(|&k| joints[k]).collect();
    let mut joint_of_node = vec![None; n];
    for (j, &node) in node_of_joint.iter().enumerate() {
        joint_of_node[node] = Some(j);
    }
    // Recompute world binds through the skeleton so they agree exactly with FK.
    let bind_world = skeleton.rest_world_vec();
    Ok(SkeletonInfo {
        skeleton,
        node_of_joint,
        joint_of_node,
        bind_world,
        model_from_bind,
    })
}

/// The nearest joint at or above `node`.
pub(crate) fn joint_at_or_above(h: &Hierarchy, info: &SkeletonInfo, node: usize) -> Option<usize> {
    let mut p = Some(node);
    let mut steps = 0;
    while let Some(q) = p {
        if let Some(j) = info.joint_of_node[q] {
            return Some(j);
        }
        p = h.parent[q];
        steps += 1;
        if steps > h.parent.len() {
            break;
        }
    }
    None
}

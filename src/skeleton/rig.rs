//! [`Skeleton`] (joint hierarchy with its rest pose), [`Pose`] (local
//! rotations plus root translation) and forward kinematics.
//!
//! Conventions: metres, right-handed, +Y up. A joint's local transform is
//! `parent_from_joint`; world transforms are `world_from_joint` (the world is
//! the file's model space). Joints are stored parents-first
//! (`parents[i] < i`), so FK is one forward pass with no recursion.

use glam::{Affine3A, Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A translation, rotation and non-uniform scale: `T * R * S`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation in the parent's frame, metres.
    pub translation: Vec3,
    /// Rotation (unit quaternion).
    pub rotation: Quat,
    /// Scale along the joint's own axes (1 for most rigs).
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    /// A pure translation.
    pub fn from_translation(translation: Vec3) -> Self {
        Self {
            translation,
            ..Self::IDENTITY
        }
    }

    /// Translation and rotation, unit scale.
    pub fn from_rotation_translation(rotation: Quat, translation: Vec3) -> Self {
        Self {
            translation,
            rotation,
            scale: Vec3::ONE,
        }
    }

    /// As an affine matrix `T * R * S`.
    pub fn to_affine(&self) -> Affine3A {
        Affine3A::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// Decomposes an affine matrix (shear is lost). `None` if it is not finite
    /// or has a zero scale.
    pub fn from_affine(m: &Affine3A) -> Option<Self> {
        let (scale, rotation, translation) = m.to_scale_rotation_translation();
        let ok = scale.is_finite()
            && translation.is_finite()
            && rotation.is_finite()
            && scale.abs().min_element() > 1e-12;
        ok.then(|| Self {
            translation,
            rotation: rotation.normalize(),
            scale,
        })
    }

    /// Decomposes a column-major 4×4 matrix; `None` as for [`Transform::from_affine`].
    pub fn from_mat4(m: &Mat4) -> Option<Self> {
        Self::from_affine(&Affine3A::from_mat4(*m))
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.translation.is_finite() && self.rotation.is_finite() && self.scale.is_finite()
    }
}

/// A joint hierarchy and its rest (bind) pose.
///
/// Invariants (checked by [`Skeleton::new`]): all arrays have one entry per
/// joint; `parents[i] < i` for every joint that has a parent (parents-first
/// order); rest transforms are finite; names are unique.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    /// Joint names as in the source file (may be empty strings only if the file had none; then
    /// readers name them `joint{i}`).
    pub names: Vec<String>,
    /// Parent joint of each joint; `None` for roots.
    pub parents: Vec<Option<usize>>,
    /// `parent_from_joint` in the rest (bind) pose, metres.
    pub rest_local: Vec<Transform>,
}

impl Skeleton {
    /// Builds a skeleton, checking the invariants listed on [`Skeleton`].
    ///
    /// Errors name the offending joint. Use [`Skeleton::from_unordered`] when
    /// joints may come children-first.
    pub fn new(
        names: Vec<String>,
        parents: Vec<Option<usize>>,
        rest_local: Vec<Transform>,
    ) -> Result<Self> {
        let n = names.len();
        if parents.len() != n || rest_local.len() != n {
            return Err(Error::invalid(
                "skeleton",
                format!(
                    "{} names, {} parents and {} rest transforms: counts differ",
                    n,
                    parents.len(),
                    rest_local.len()
                ),
            ));
        }
        if n == 0 {
            return Err(Error::invalid("skeleton", "no joints"));
        }
        let mut seen = std::collections::HashSet::with_capacity(n);
        for i in 0..n {
            if let Some(p) = parents[i] {
                if p >= i {
                    return Err(Error::invalid(
                        format!("skeleton joint {i} '{}'", names[i]),
                        format!("parent {p} does not come before the joint (joints must be parents-first)"),
                    ));
                }
            }
            if !rest_local[i].is_finite() {
                return Err(Error::invalid(
                    format!("skeleton joint {i} '{}'", names[i]),
                    "rest transform is not finite",
                ));
            }
            if !seen.insert(names[i].as_str()) {
                return Err(Error::invalid(
                    format!("skeleton joint {i} '{}'", names[i]),
                    "duplicate joint name",
                ));
            }
        }
        Ok(Self {
            names,
            parents,
            rest_local,
        })
    }

    /// Builds a skeleton from joints in any order (parents may follow
    /// children), reordering them depth-first. Returns the skeleton and, for
    /// each new joint index, the index it had in the input.
    ///
    /// Errors on a cycle or an out-of-range parent, naming the joint.
    pub fn from_unordered(
        names: Vec<String>,
        parents: Vec<Option<usize>>,
        rest_local: Vec<Transform>,
    ) -> Result<(Self, Vec<usize>)> {
        let n = names.len();
        if parents.len() != n || rest_local.len() != n {
            return Err(Error::invalid(
                "skeleton",
                "names, parents and rest transforms differ in count",
            ));
        }
        let mut children = vec![Vec::new(); n];
        let mut roots = Vec::new();
        for (i, p) in parents.iter().enumerate() {
            match *p {
                Some(p) if p >= n => {
                    return Err(Error::invalid(
                        format!("skeleton joint {i} '{}'", names[i]),
                        format!("parent index {p} out of range (joints: {n})"),
                    ))
                }
                Some(p) => children[p].push(i),
                None => roots.push(i),
            }
        }
        let mut order = Vec::with_capacity(n);
        let mut stack: Vec<usize> = roots.into_iter().rev().collect();
        while let Some(i) = stack.pop() {
            if order.len() > n {
                break;
            }
            order.push(i);
            stack.extend(children[i].iter().rev());
        }
        if order.len() != n {
            return Err(Error::invalid(
                "skeleton",
                "the joint hierarchy has a cycle",
            ));
        }
        let mut new_of_old = vec![usize::MAX; n];
        for (new, &old) in order.iter().enumerate() {
            new_of_old[old] = new;
        }
        let names2 = order.iter().map(|&o| names[o].clone()).collect();
        let parents2 = order
            .iter()
            .map(|&o| parents[o].map(|p| new_of_old[p]))
            .collect();
        let rest2 = order.iter().map(|&o| rest_local[o]).collect();
        Ok((Self::new(names2, parents2, rest2)?, order))
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Always false for a valid skeleton (it has at least one joint).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Index of the joint named exactly `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Children of joint `i`, in index order (allocates; for set-up code).
    pub fn children(&self, i: usize) -> Vec<usize> {
        (0..self.len())
            .filter(|&c| self.parents[c] == Some(i))
            .collect()
    }

    /// Whether `ancestor` is `joint` or one of its ancestors.
    pub fn is_ancestor(&self, ancestor: usize, joint: usize) -> bool {
        let mut j = Some(joint);
        while let Some(k) = j {
            if k == ancestor {
                return true;
            }
            j = self.parents[k];
        }
        false
    }

    /// Joint `root` and all its descendants, in index order (parents
    /// first), for [`Skeleton::update_world_transforms`] (allocates; for
    /// set-up code).
    pub fn subtree(&self, root: usize) -> Vec<usize> {
        (root..self.len())
            .filter(|&j| self.is_ancestor(root, j))
            .collect()
    }

    /// Joints from `from` down to its descendant `to`, both included, in
    /// index order (parents first); empty when `to` does not descend from
    /// `from` (allocates; for set-up code).
    pub fn path(&self, from: usize, to: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut j = Some(to);
        while let Some(k) = j {
            out.push(k);
            if k == from {
                out.reverse();
                return out;
            }
            j = self.parents[k];
        }
        Vec::new()
    }

    /// World (model-space) rest transforms, `world_from_joint`, into `out`.
    ///
    /// # Panics
    /// If `out.len() != self.len()`.
    pub fn rest_world(&self, out: &mut [Affine3A]) {
        assert_eq!(out.len(), self.len(), "output has one entry per joint");
        for i in 0..self.len() {
            let local = self.rest_local[i].to_affine();
            out[i] = match self.parents[i] {
                Some(p) => out[p] * local,
                None => local,
            };
        }
    }

    /// World rest transforms as a new vector (set-up code).
    pub fn rest_world_vec(&self) -> Vec<Affine3A> {
        let mut out = vec![Affine3A::IDENTITY; self.len()];
        self.rest_world(&mut out);
        out
    }

    /// World rest positions of the joints, metres.
    pub fn rest_positions(&self) -> Vec<Vec3> {
        self.rest_world_vec()
            .iter()
            .map(|m| Vec3::from(m.translation))
            .collect()
    }

    /// Rest length of each bone, metres: the world distance from the joint's
    /// parent to the joint (0 for roots).
    pub fn bone_lengths(&self) -> Vec<f32> {
        let p = self.rest_positions();
        (0..self.len())
            .map(|i| self.parents[i].map_or(0.0, |q| p[i].distance(p[q])))
            .collect()
    }

    /// Forward kinematics: `world_from_joint` for `pose` into `out`, without
    /// allocating. Each joint uses its rest translation and scale with the
    /// pose's local rotation; joint 0 uses the pose's root translation.
    ///
    /// Identity: `fk(&Pose::rest(self))` equals [`Skeleton::rest_world`].
    ///
    /// # Panics
    /// If `out` or the pose do not have one entry per joint.
    pub fn world_transforms(&self, pose: &Pose, out: &mut [Affine3A]) {
        let n = self.len();
        assert_eq!(out.len(), n, "output has one entry per joint");
        assert_eq!(
            pose.local_rotations.len(),
            n,
            "pose has one rotation per joint"
        );
        for i in 0..n {
            out[i] = self.world_of(pose, i, out);
        }
    }

    /// Forward kinematics of `joints` only: recomputes `out[j]` for each
    /// `j` of `joints`, in the given order, from `out[parent(j)]` and the
    /// pose's local rotation (as [`Skeleton::world_transforms`] does).
    /// Allocation-free.
    ///
    /// Identity (bit for bit): if `out` holds the forward kinematics of a
    /// pose that differs from `pose` only in joints of `joints`, and
    /// `joints` is in increasing order and holds every descendant of each
    /// of its joints (a union of [`Skeleton::subtree`]s), `out` becomes
    /// exactly `world_transforms(pose)`: every joint is computed from the
    /// same inputs by the same operations. With a chain ([`Skeleton::path`])
    /// only the chain's joints are current (their descendants are not).
    ///
    /// # Panics
    /// If a joint index is out of range, or `out` or the pose do not have
    /// one entry per joint.
    pub fn update_world_transforms(&self, pose: &Pose, joints: &[usize], out: &mut [Affine3A]) {
        let n = self.len();
        assert_eq!(out.len(), n, "output has one entry per joint");
        assert_eq!(
            pose.local_rotations.len(),
            n,
            "pose has one rotation per joint"
        );
        debug_assert!(joints.windows(2).all(|w| w[0] < w[1]), "parents first");
        for &i in joints {
            out[i] = self.world_of(pose, i, out);
        }
    }

    /// `world_from_joint` of joint `i` from its parent's entry in `out`.
    #[inline(always)]
    fn world_of(&self, pose: &Pose, i: usize, out: &[Affine3A]) -> Affine3A {
        let rest = &self.rest_local[i];
        let t = if i == 0 {
            pose.root_translation
        } else {
            rest.translation
        };
        let local =
            Affine3A::from_scale_rotation_translation(rest.scale, pose.local_rotations[i], t);
        match self.parents[i] {
            Some(p) => out[p] * local,
            None => local,
        }
    }

    /// Joint positions (world, metres) for `pose` into `out`; `scratch` holds
    /// the world transforms (one per joint). Allocation-free.
    ///
    /// # Panics
    /// As [`Skeleton::world_transforms`], and if `positions_ws.len() != self.len()`.
    pub fn joint_positions(
        &self,
        pose: &Pose,
        scratch: &mut [Affine3A],
        positions_ws: &mut [Vec3],
    ) {
        self.world_transforms(pose, scratch);
        assert_eq!(
            positions_ws.len(),
            self.len(),
            "output has one entry per joint"
        );
        for (p, m) in positions_ws.iter_mut().zip(scratch.iter()) {
            *p = Vec3::from(m.translation);
        }
    }
}

/// A pose of a [`Skeleton`]: one local rotation per joint
/// (`parent_from_joint` rotation, replacing the rest rotation) and the
/// translation of joint 0 in its parent's frame (metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Local rotation of each joint (unit quaternions).
    pub local_rotations: Vec<Quat>,
    /// Local translation of joint 0 (the root), metres.
    pub root_translation: Vec3,
}

impl Pose {
    /// The skeleton's rest pose.
    pub fn rest(skeleton: &Skeleton) -> Self {
        Self {
            local_rotations: skeleton.rest_local.iter().map(|t| t.rotation).collect(),
            root_translation: skeleton.rest_local[0].translation,
        }
    }

    /// Whether every rotation and the root translation are finite.
    pub fn is_finite(&self) -> bool {
        self.root_translation.is_finite() && self.local_rotations.iter().all(|q| q.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    /// A three-joint chain along +Y, 1 m then 0.5 m.
    fn chain() -> Skeleton {
        Skeleton::new(
            vec!["root".into(), "a".into(), "b".into()],
            vec![None, Some(0), Some(1)],
            vec![
                Transform::from_translation(Vec3::new(0.0, 1.0, 0.0)),
                Transform::from_translation(Vec3::new(0.0, 1.0, 0.0)),
                Transform::from_translation(Vec3::new(0.0, 0.5, 0.0)),
            ],
        )
        .unwrap()
    }

    #[test]
    fn fk_of_rest_pose_is_rest_world() {
        let s = chain();
        let mut fk = vec![Affine3A::IDENTITY; 3];
        s.world_transforms(&Pose::rest(&s), &mut fk);
        assert_eq!(fk, s.rest_world_vec());
        assert_eq!(s.rest_positions()[2], Vec3::new(0.0, 2.5, 0.0));
        assert_eq!(s.bone_lengths(), vec![0.0, 1.0, 0.5]);
    }

    #[test]
    fn fk_closed_form_rotated_joint() {
        // Rotating joint `a` by +90° about Z swings `b` (0.5 m along a's +Y) to
        // -X: b = a + Rz(90°)·(0, 0.5, 0) = (0, 2, 0) + (-0.5, 0, 0).
        let s = chain();
        let mut pose = Pose::rest(&s);
        pose.local_rotations[1] = Quat::from_rotation_z(FRAC_PI_2);
        pose.root_translation = Vec3::new(1.0, 1.0, 0.0);
        let mut scratch = vec![Affine3A::IDENTITY; 3];
        let mut p = vec![Vec3::ZERO; 3];
        s.joint_positions(&pose, &mut scratch, &mut p);
        assert!(p[1].abs_diff_eq(Vec3::new(1.0, 2.0, 0.0), 1e-6));
        assert!(p[2].abs_diff_eq(Vec3::new(0.5, 2.0, 0.0), 1e-6));
    }

    /// A root with two branches: 0 → 1 → 2 → 3 and 0 → 4 → 5, the second
    /// branch's joints interleaved in index order (parents first, not
    /// depth first), one scaled joint.
    fn forked() -> Skeleton {
        let t = |x: f32, y: f32| Transform::from_translation(Vec3::new(x, y, 0.0));
        let mut rest = vec![
            t(0.0, 1.0),
            t(0.2, 0.3),
            t(0.0, 0.4),
            t(0.0, 0.1),
            t(-0.2, 0.3),
            t(0.0, 0.5),
        ];
        rest[2].scale = Vec3::splat(1.5);
        Skeleton::new(
            (0..6).map(|i| format!("j{i}")).collect(),
            vec![None, Some(0), Some(1), Some(2), Some(0), Some(4)],
            rest,
        )
        .unwrap()
    }

    #[test]
    fn subtree_and_path_follow_the_parents() {
        let s = forked();
        assert_eq!(s.subtree(1), vec![1, 2, 3]);
        assert_eq!(s.subtree(4), vec![4, 5]);
        assert_eq!(s.subtree(0), vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(s.path(1, 3), vec![1, 2, 3]);
        assert_eq!(s.path(0, 5), vec![0, 4, 5]);
        assert_eq!(s.path(4, 3), Vec::<usize>::new());
    }

    #[test]
    fn updating_a_changed_subtree_is_the_full_fk_bit_for_bit() {
        // Every joint of the subtree is computed from the same inputs by the
        // same operations as in the full pass, and the others' inputs did
        // not change, so the two buffers are equal as bits (== on f32
        // would also accept −0 for +0).
        let s = forked();
        let mut pose = Pose::rest(&s);
        pose.local_rotations[4] = Quat::from_rotation_x(0.3);
        let mut out = vec![Affine3A::IDENTITY; 6];
        s.world_transforms(&pose, &mut out);
        pose.local_rotations[1] = Quat::from_euler(glam::EulerRot::XYZ, 0.4, -1.1, 0.2);
        pose.local_rotations[2] = Quat::from_rotation_z(-0.7);
        s.update_world_transforms(&pose, &s.subtree(1), &mut out);
        let mut full = vec![Affine3A::IDENTITY; 6];
        s.world_transforms(&pose, &mut full);
        let bits = |m: &[Affine3A]| -> Vec<u32> {
            m.iter()
                .flat_map(|a| a.to_cols_array())
                .map(f32::to_bits)
                .collect()
        };
        assert_eq!(bits(&out), bits(&full));
        // A chain only updates its own joints: joint 3 (below the chain
        // 1 → 2) keeps its stale value until its subtree is updated.
        pose.local_rotations[1] = Quat::from_rotation_y(0.5);
        s.update_world_transforms(&pose, &s.path(1, 2), &mut out);
        s.world_transforms(&pose, &mut full);
        assert_eq!(bits(&out[..3]), bits(&full[..3]));
        assert_ne!(bits(&out[3..4]), bits(&full[3..4]));
        s.update_world_transforms(&pose, &s.subtree(1), &mut out);
        assert_eq!(bits(&out), bits(&full));
    }

    #[test]
    fn fk_respects_parent_scale() {
        // A 0.01-scaled root (centimetre rigs exported to metres) shrinks children's offsets.
        let mut s = chain();
        s.rest_local[0].scale = Vec3::splat(0.01);
        let p = s.rest_positions();
        assert!(p[2].abs_diff_eq(Vec3::new(0.0, 1.015, 0.0), 1e-6));
    }

    #[test]
    fn new_rejects_children_first_and_from_unordered_fixes_it() {
        let names = vec!["child".to_string(), "root".to_string()];
        let parents = vec![Some(1), None];
        let rest = vec![Transform::from_translation(Vec3::Y); 2];
        let err = Skeleton::new(names.clone(), parents.clone(), rest.clone()).unwrap_err();
        assert!(err.to_string().contains("child"), "{err}");
        let (s, order) = Skeleton::from_unordered(names, parents, rest).unwrap();
        assert_eq!(s.names, vec!["root", "child"]);
        assert_eq!(order, vec![1, 0]);
        assert_eq!(s.parents, vec![None, Some(0)]);
    }

    #[test]
    fn from_unordered_rejects_cycles_and_bad_parents() {
        let rest = vec![Transform::IDENTITY; 2];
        assert!(Skeleton::from_unordered(
            vec!["a".into(), "b".into()],
            vec![Some(1), Some(0)],
            rest.clone()
        )
        .is_err());
        assert!(
            Skeleton::from_unordered(vec!["a".into(), "b".into()], vec![None, Some(7)], rest)
                .is_err()
        );
    }

    #[test]
    fn new_rejects_nan_and_duplicates() {
        let mut rest = vec![Transform::IDENTITY; 2];
        rest[1].translation.x = f32::NAN;
        assert!(Skeleton::new(vec!["a".into(), "b".into()], vec![None, Some(0)], rest).is_err());
        let rest = vec![Transform::IDENTITY; 2];
        assert!(Skeleton::new(vec!["a".into(), "a".into()], vec![None, Some(0)], rest).is_err());
    }
}

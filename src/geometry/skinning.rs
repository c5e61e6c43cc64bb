//! Linear blend skinning of [`Avatar`] meshes, with the convention of
//! [`crate::avatar`]: a bind-pose vertex `v` (model space) moves to
//! `Σ_k w_k · world_from_joint_k · rest_world_k⁻¹ · v`.
//!
//! Per frame: [`skin_matrices`] once per pose (`skin_from_bind_k =
//! world_from_joint_k · rest_world_k⁻¹`), then [`skin_positions`] per mesh;
//! both are allocation-free. [`skin_mesh`] is the allocating convenience.

use glam::{Affine3A, Mat3A, Vec3};

use crate::avatar::{Avatar, Mesh, MeshBinding};
use crate::error::{Error, Result};
use crate::skeleton::Skeleton;

/// `rest_world⁻¹` for every joint (set-up: allocates; compute once per
/// skeleton). Joints with a singular rest transform (zero scale, rejected
/// by most readers) get the identity.
pub fn inverse_rest_world(skeleton: &Skeleton) -> Vec<Affine3A> {
    skeleton
        .rest_world_vec()
        .iter()
        .map(|m| {
            if m.matrix3.determinant().abs() > 1e-30 {
                m.inverse()
            } else {
                Affine3A::IDENTITY
            }
        })
        .collect()
}

/// `skin_from_bind[k] = world_from_joint[k] · inverse_rest_world[k]`.
///
/// Identity: in the rest pose (`world_from_joint = rest_world`) every matrix
/// is the identity (to rounding).
///
/// # Panics
/// If the three slices differ in length.
pub fn skin_matrices(
    world_from_joint: &[Affine3A],
    inverse_rest_world: &[Affine3A],
    skin_from_bind: &mut [Affine3A],
) {
    assert!(
        world_from_joint.len() == inverse_rest_world.len()
            && skin_from_bind.len() == world_from_joint.len(),
        "one matrix per joint"
    );
    for ((out, w), inv) in skin_from_bind
        .iter_mut()
        .zip(world_from_joint)
        .zip(inverse_rest_world)
    {
        *out = *w * *inv;
    }
}

/// Skins `mesh`'s bind positions with `skin_from_bind` (from
/// [`skin_matrices`]) into `out_positions` (world, metres). Allocation-free.
///
/// `Skinned`: weighted sum of the four transformed positions (weights are
/// used as stored; the avatar invariant is that they sum to 1). `Rigid`:
/// `skin_from_bind[joint] · v`. `Static`: copies the bind positions.
///
/// Errors (nothing is panicked on, since meshes come from files): a joint
/// index out of range of `skin_from_bind`, or `out_positions` / the binding
/// not having one entry per vertex; the context names the mesh.
pub fn skin_positions(
    mesh: &Mesh,
    skin_from_bind: &[Affine3A],
    out_positions: &mut [Vec3],
) -> Result<()> {
    skin_vectors(
        mesh,
        skin_from_bind,
        ("positions", &mesh.positions),
        out_positions,
        |m, v| m.transform_point3(v),
        |influences, v| influences.fold(Vec3::ZERO, |acc, m, w| acc + m.transform_point3(v) * w),
    )
}

/// Skins `mesh`'s bind normals with `skin_from_bind` into `out_normals`
/// (unit, world). Allocation-free.
///
/// Each normal is transformed by the inverse transpose of the blended
/// linear part `L = Σ w_k L_k` (computed as the cofactor matrix times
/// sign(det L), which avoids a division and is exact for rotations and
/// uniform scales), then normalised; a normal that degenerates (L singular)
/// keeps its bind value. Errors as [`skin_positions`].
pub fn skin_normals(
    mesh: &Mesh,
    skin_from_bind: &[Affine3A],
    out_normals: &mut [Vec3],
) -> Result<()> {
    let transform = |l: Mat3A, n: Vec3| {
        let cof = Mat3A::from_cols(
            l.y_axis.cross(l.z_axis),
            l.z_axis.cross(l.x_axis),
            l.x_axis.cross(l.y_axis),
        );
        let v = cof * n * l.determinant().signum();
        let len = v.length();
        if len > 1e-20 && len.is_finite() {
            v / len
        } else {
            n
        }
    };
    skin_vectors(
        mesh,
        skin_from_bind,
        ("normals", &mesh.normals),
        out_normals,
        |m, n| transform(m.matrix3, n),
        |influences, n| {
            Ok(transform(
                influences.fold(Mat3A::ZERO, |l, m, w| l + m.matrix3 * w)?,
                n,
            ))
        },
    )
}

/// The frame [`skin_positions`] and [`skin_normals`] share: `out[i]` for
/// each bind vector `bind[i]` (`what` names them in errors) — a copy for a
/// static mesh, `rigid(skin_from_bind[joint], bind[i])` for a rigid one,
/// `skinned(influences of vertex i, bind[i])` for a skinned one. Checks the
/// lengths and every joint index; the context names the mesh.
fn skin_vectors(
    mesh: &Mesh,
    skin_from_bind: &[Affine3A],
    (what, bind): (&str, &[Vec3]),
    out: &mut [Vec3],
    rigid: impl Fn(&Affine3A, Vec3) -> Vec3,
    skinned: impl Fn(&VertexInfluences<'_>, Vec3) -> Result<Vec3>,
) -> Result<()> {
    let ctx = || format!("mesh '{}'", mesh.name);
    if out.len() != bind.len() {
        return Err(Error::invalid(
            ctx(),
            format!("output has {} {what}, mesh has {}", out.len(), bind.len()),
        ));
    }
    match &mesh.binding {
        MeshBinding::Static => out.copy_from_slice(bind),
        MeshBinding::Rigid { joint } => {
            let m = skin_from_bind.get(*joint).ok_or_else(|| {
                Error::invalid(
                    ctx(),
                    format!(
                        "rigid joint {joint} out of range ({} joints)",
                        skin_from_bind.len()
                    ),
                )
            })?;
            for (o, v) in out.iter_mut().zip(bind) {
                *o = rigid(m, *v);
            }
        }
        MeshBinding::Skinned { joints, weights } => {
            if joints.len() != bind.len() || weights.len() != bind.len() {
                return Err(Error::invalid(
                    ctx(),
                    "skin joints/weights do not have one entry per vertex",
                ));
            }
            for (i, (o, v)) in out.iter_mut().zip(bind).enumerate() {
                let influences = VertexInfluences {
                    joints: &joints[i],
                    weights: &weights[i],
                    skin_from_bind,
                    vertex: i,
                    mesh: &mesh.name,
                };
                *o = skinned(&influences, *v)?;
            }
        }
    }
    Ok(())
}

/// Skins mesh `mesh_index` of `avatar` for the pose whose FK is
/// `world_from_joint` (one per skeleton joint) into `out_positions`.
///
/// Convenience for set-up and tests: it allocates the inverse rest
/// matrices and skin matrices on every call; per frame use
/// [`skin_matrices`] + [`skin_positions`]. Errors as [`skin_positions`],
/// plus an out-of-range mesh index or a wrong number of joint transforms.
pub fn skin_mesh(
    avatar: &Avatar,
    mesh_index: usize,
    world_from_joint: &[Affine3A],
    out_positions: &mut [Vec3],
) -> Result<()> {
    let mesh = avatar.meshes.get(mesh_index).ok_or_else(|| {
        Error::invalid(
            format!("avatar '{}'", avatar.name),
            format!(
                "mesh {mesh_index} out of range ({} meshes)",
                avatar.meshes.len()
            ),
        )
    })?;
    if world_from_joint.len() != avatar.skeleton.len() {
        return Err(Error::invalid(
            format!("avatar '{}'", avatar.name),
            format!(
                "{} joint transforms for {} joints",
                world_from_joint.len(),
                avatar.skeleton.len()
            ),
        ));
    }
    let inv = inverse_rest_world(&avatar.skeleton);
    let mut skin = vec![Affine3A::IDENTITY; inv.len()];
    skin_matrices(world_from_joint, &inv, &mut skin);
    skin_positions(mesh, &skin, out_positions)
}

/// The (up to four) joint influences of one skinned vertex.
struct VertexInfluences<'a> {
    joints: &'a [u16; 4],
    weights: &'a [f32; 4],
    skin_from_bind: &'a [Affine3A],
    vertex: usize,
    mesh: &'a str,
}

impl VertexInfluences<'_> {
    /// Folds `f(acc, skin_from_bind[joint], weight)` over the non-zero
    /// influences; errors (naming the mesh, vertex and joint) when a joint
    /// index is out of range.
    fn fold<T>(&self, init: T, mut f: impl FnMut(T, &Affine3A, f32) -> T) -> Result<T> {
        let mut acc = init;
        for (&j, &w) in self.joints.iter().zip(self.weights) {
            if w == 0.0 {
                continue;
            }
            let j = j as usize;
            let m = self.skin_from_bind.get(j).ok_or_else(|| {
                Error::invalid(
                    format!("mesh '{}'", self.mesh),
                    format!(
                        "vertex {} uses joint {j}, out of range ({} joints)",
                        self.vertex,
                        self.skin_from_bind.len()
                    ),
                )
            })?;
            acc = f(acc, m, w);
        }
        Ok(acc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Pose, Transform};
    use crate::take::SourceFormat;
    use glam::Quat;
    use std::f32::consts::FRAC_PI_2;

    /// Root at the origin, child joint 1 m up with a rotated rest frame.
    fn avatar(binding: MeshBinding, positions: Vec<Vec3>) -> Avatar {
        let skeleton = Skeleton::new(
            vec!["root".into(), "child".into()],
            vec![None, Some(0)],
            vec![
                Transform::IDENTITY,
                Transform::from_rotation_translation(Quat::from_rotation_x(0.3), Vec3::Y),
            ],
        )
        .unwrap();
        let n = positions.len();
        let mesh = Mesh {
            name: "m".into(),
            positions,
            normals: vec![Vec3::Y; n],
            uvs: vec![],
            indices: vec![],
            binding,
            material: None,
            regions: vec![],
        };
        Avatar {
            name: "a".into(),
            format: SourceFormat::Gltf,
            skeleton,
            node_of_joint: vec![0, 1],
            meshes: vec![mesh],
            materials: vec![],
            images: vec![],
            humanoid_hints: vec![],
            animations: vec![],
            warnings: vec![],
            first_person: Default::default(),
        }
    }

    fn fk(a: &Avatar, pose: &Pose) -> Vec<Affine3A> {
        let mut w = vec![Affine3A::IDENTITY; a.skeleton.len()];
        a.skeleton.world_transforms(pose, &mut w);
        w
    }

    fn rotated_child(a: &Avatar) -> Pose {
        let mut pose = Pose::rest(&a.skeleton);
        pose.local_rotations[1] *= Quat::from_rotation_z(FRAC_PI_2);
        pose
    }

    const PTS: [Vec3; 3] = [
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(0.5, 1.0, 0.3),
    ];

    #[test]
    fn rest_pose_returns_bind_positions() {
        // world_from_joint = rest_world makes every skin matrix the identity.
        let binding = MeshBinding::Skinned {
            joints: vec![[0, 1, 0, 0]; 3],
            weights: vec![[0.3, 0.7, 0.0, 0.0]; 3],
        };
        let a = avatar(binding, PTS.to_vec());
        let mut out = vec![Vec3::ZERO; 3];
        skin_mesh(&a, 0, &fk(&a, &Pose::rest(&a.skeleton)), &mut out).unwrap();
        for (o, p) in out.iter().zip(PTS) {
            assert!(o.abs_diff_eq(p, 1e-6));
        }
    }

    #[test]
    fn fully_weighted_vertices_rotate_exactly() {
        // Rotating the child by 90° about its own Z, composed after its rest
        // rotation Rx(0.3), is the world rotation W = Rx(0.3)·Rz(90°)·Rx(0.3)⁻¹
        // about the child's position (0, 1, 0): v' = (0,1,0) + W (v − (0,1,0)).
        let a = avatar(
            MeshBinding::Skinned {
                joints: vec![[1, 0, 0, 0]; 3],
                weights: vec![[1.0, 0.0, 0.0, 0.0]; 3],
            },
            PTS.to_vec(),
        );
        let mut out = vec![Vec3::ZERO; 3];
        skin_mesh(&a, 0, &fk(&a, &rotated_child(&a)), &mut out).unwrap();
        let rest = Quat::from_rotation_x(0.3);
        let w = rest * Quat::from_rotation_z(FRAC_PI_2) * rest.inverse();
        for (o, p) in out.iter().zip(PTS) {
            assert!(o.abs_diff_eq(Vec3::Y + w * (p - Vec3::Y), 1e-5), "{o} {p}");
        }
    }

    #[test]
    fn half_weights_blend_linearly() {
        // LBS is linear in the weights: 0.5/0.5 gives the midpoint of the
        // two single-joint results (root static here, so of v and the rotated v).
        let mut a = avatar(
            MeshBinding::Skinned {
                joints: vec![[0, 1, 0, 0]; 3],
                weights: vec![[0.5, 0.5, 0.0, 0.0]; 3],
            },
            PTS.to_vec(),
        );
        let w = fk(&a, &rotated_child(&a));
        let mut half = vec![Vec3::ZERO; 3];
        skin_mesh(&a, 0, &w, &mut half).unwrap();
        a.meshes[0].binding = MeshBinding::Skinned {
            joints: vec![[1, 0, 0, 0]; 3],
            weights: vec![[1.0, 0.0, 0.0, 0.0]; 3],
        };
        let mut full = vec![Vec3::ZERO; 3];
        skin_mesh(&a, 0, &w, &mut full).unwrap();
        for i in 0..3 {
            assert!(half[i].abs_diff_eq((PTS[i] + full[i]) * 0.5, 1e-5));
        }
    }

    #[test]
    fn rigid_and_static_bindings() {
        // Rigid on the child moves exactly like a fully weighted vertex;
        // static ignores the pose.
        let mut a = avatar(MeshBinding::Rigid { joint: 1 }, PTS.to_vec());
        let w = fk(&a, &rotated_child(&a));
        let mut rigid = vec![Vec3::ZERO; 3];
        skin_mesh(&a, 0, &w, &mut rigid).unwrap();
        a.meshes[0].binding = MeshBinding::Skinned {
            joints: vec![[1, 0, 0, 0]; 3],
            weights: vec![[1.0, 0.0, 0.0, 0.0]; 3],
        };
        let mut skinned = vec![Vec3::ZERO; 3];
        skin_mesh(&a, 0, &w, &mut skinned).unwrap();
        assert!(rigid
            .iter()
            .zip(&skinned)
            .all(|(x, y)| x.abs_diff_eq(*y, 1e-6)));
        a.meshes[0].binding = MeshBinding::Static;
        let mut st = vec![Vec3::ZERO; 3];
        skin_mesh(&a, 0, &w, &mut st).unwrap();
        assert_eq!(st, PTS.to_vec());
    }

    #[test]
    fn bad_input_is_an_error() {
        let a = avatar(MeshBinding::Rigid { joint: 9 }, PTS.to_vec());
        let w = fk(&a, &Pose::rest(&a.skeleton));
        let mut out = vec![Vec3::ZERO; 3];
        let e = skin_mesh(&a, 0, &w, &mut out).unwrap_err();
        assert!(
            e.to_string().contains("mesh 'm'") && e.to_string().contains("9"),
            "{e}"
        );
        assert!(skin_mesh(&a, 3, &w, &mut out).is_err());
        assert!(skin_mesh(&a, 0, &w[..1], &mut out).is_err());
        assert!(skin_mesh(&a, 0, &w, &mut out[..2]).is_err());
        let b = avatar(
            MeshBinding::Skinned {
                joints: vec![[0, 7, 0, 0]; 3],
                weights: vec![[0.5, 0.5, 0.0, 0.0]; 3],
            },
            PTS.to_vec(),
        );
        assert!(skin_mesh(&b, 0, &w, &mut out).is_err());
    }

    #[test]
    fn normals_follow_rotation_and_stay_perpendicular_under_scale() {
        // A fully weighted normal rotates with the joint (W from the
        // rotation test). Under a non-uniform scale S the inverse transpose
        // keeps normals perpendicular to transformed tangents:
        // (S⁻ᵀ n)·(S t) = n·t = 0.
        let a = avatar(
            MeshBinding::Skinned {
                joints: vec![[1, 0, 0, 0]; 3],
                weights: vec![[1.0, 0.0, 0.0, 0.0]; 3],
            },
            PTS.to_vec(),
        );
        let w = fk(&a, &rotated_child(&a));
        let inv = inverse_rest_world(&a.skeleton);
        let mut skin = vec![Affine3A::IDENTITY; 2];
        skin_matrices(&w, &inv, &mut skin);
        let mut out = vec![Vec3::ZERO; 3];
        skin_normals(&a.meshes[0], &skin, &mut out).unwrap();
        let rest = Quat::from_rotation_x(0.3);
        let rot = rest * Quat::from_rotation_z(FRAC_PI_2) * rest.inverse();
        assert!(out.iter().all(|n| n.abs_diff_eq(rot * Vec3::Y, 1e-5)));
        let scaled = [Affine3A::from_scale(Vec3::new(2.0, 0.5, 1.0)); 2];
        let mut m = a.meshes[0].clone();
        m.normals = vec![Vec3::new(1.0, 1.0, 0.0).normalize(); 3];
        skin_normals(&m, &scaled, &mut out).unwrap();
        let tangent = Vec3::new(1.0, -1.0, 0.0);
        assert!(
            out[0].dot(scaled[0].transform_vector3(tangent)).abs() < 1e-6
                && (out[0].length() - 1.0).abs() < 1e-6
        );
        assert!(skin_normals(&m, &scaled, &mut out[..1]).is_err());
    }
}

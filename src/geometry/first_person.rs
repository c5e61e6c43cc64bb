//! What the avatar looks like from inside (first person) and where it stands
//! in a WebXR session (mirror or first person). Pure maths on plain data:
//! the page's XR render path (`web/xr_render.rs`) builds its GPU meshes and
//! model matrices from these.
//!
//! - First person hides the head as VRM's `firstPerson` says
//!   ([`FirstPersonFlag`]): `thirdPersonOnly` meshes go, `auto` meshes (and
//!   meshes with no annotation, e.g. every mesh of a plain glTF or a
//!   generated avatar) lose the triangles skinned mainly to the head
//!   ([`first_person_indices`]); third person drops `firstPersonOnly` meshes.
//! - The eye point ([`eye_point`]) is where the avatar's eyes are, so that
//!   first person puts it at the user's eyes ([`first_person_placement`]).
//! - The mirror ([`mirror_reflection`]) is the paper's "virtual mirror": a
//!   vertical plane half the mirror distance ahead of the user, the avatar
//!   reflected through it (so it stands [`MIRROR_DISTANCE_M`] ahead, facing
//!   back, left and right swapped like a real mirror).
//!
//! Frames: the avatar's model space is the solver's world (metres, +Y up);
//! in the live XR path that is the XR reference space (`local-floor`), so a
//! performer and their retargeted avatar stand at the same place.

use glam::{Affine3A, Mat3, Mat4, Vec3};

use crate::avatar::{Avatar, FirstPersonFlag, Mesh, MeshBinding};
use crate::skeleton::{HumanBone, HumanoidMap, Skeleton};

/// Distance from the user's head to the mirrored avatar, metres (the mirror
/// plane is half of it ahead).
pub const MIRROR_DISTANCE_M: f32 = 1.5;

/// Eye height above the head joint assumed when a file declares no eye
/// point and has no eye bones, metres (VRM's default `offsetFromHeadBone`
/// is `(0, 0.06, 0)`).
pub const DEFAULT_EYE_ABOVE_HEAD_M: f32 = 0.06;

/// A vertex whose weights on the head and its descendants sum above this
/// is a head vertex (first person hides triangles touching one).
pub const HEAD_WEIGHT_THRESHOLD: f32 = 0.5;

/// The avatar's eye point in the bind pose: `(joint, position_ms)`, the
/// joint it moves with and its model-space position, metres. In order: the
/// file's declared point ([`crate::avatar::FirstPerson::eye`]), the midpoint
/// of the eye bones (moving with the head), the head joint raised by
/// [`DEFAULT_EYE_ABOVE_HEAD_M`]. `None` only when the map has no head.
///
/// The posed eye point is `skin[joint].transform_point3(position_ms)` with
/// `skin[j] = world_from_joint[j] · rest_world[j]⁻¹` (see
/// [`crate::geometry::skin_matrices`]).
pub fn eye_point(avatar: &Avatar, map: &HumanoidMap) -> Option<(usize, Vec3)> {
    let n = avatar.skeleton.len();
    if let Some((j, p)) = avatar.first_person.eye {
        if j < n && p.is_finite() {
            return Some((j, p));
        }
    }
    let head = map.joint(HumanBone::Head).filter(|&j| j < n)?;
    let rest = avatar.skeleton.rest_positions();
    let eyes = (
        map.joint(HumanBone::LeftEye).filter(|&j| j < n),
        map.joint(HumanBone::RightEye).filter(|&j| j < n),
    );
    if let (Some(l), Some(r)) = eyes {
        return Some((head, 0.5 * (rest[l] + rest[r])));
    }
    Some((head, rest[head] + Vec3::Y * DEFAULT_EYE_ABOVE_HEAD_M))
}

/// `true` for the head joint and every joint below it (eyes, jaw, hair…).
/// All `false` when `head` is out of range.
pub fn head_joints(skeleton: &Skeleton, head: usize) -> Vec<bool> {
    (0..skeleton.len())
        .map(|j| head < skeleton.len() && skeleton.is_ancestor(head, j))
        .collect()
}

/// Whether a mesh with `flag` is drawn in third person (a mirror, the page).
pub fn drawn_in_third_person(flag: FirstPersonFlag) -> bool {
    flag != FirstPersonFlag::FirstPersonOnly
}

/// The triangle list of `mesh` to draw in first person: all of it for
/// `both` and `firstPersonOnly`, nothing (`None`) for `thirdPersonOnly`, and
/// for `auto` the triangles none of whose vertices is a head vertex (weights
/// on `head_set` joints summing above [`HEAD_WEIGHT_THRESHOLD`]); a rigid
/// mesh on a head joint is dropped whole, a static one kept. `None` too when
/// nothing is left. `head_set` is [`head_joints`]; out-of-range joints count
/// as not head.
pub fn first_person_indices(
    mesh: &Mesh,
    flag: FirstPersonFlag,
    head_set: &[bool],
) -> Option<Vec<u32>> {
    let is_head = |j: usize| head_set.get(j).copied().unwrap_or(false);
    let kept = match flag {
        FirstPersonFlag::ThirdPersonOnly => return None,
        FirstPersonFlag::Both | FirstPersonFlag::FirstPersonOnly => mesh.indices.clone(),
        FirstPersonFlag::Auto => match &mesh.binding {
            MeshBinding::Static => mesh.indices.clone(),
            MeshBinding::Rigid { joint } => {
                if is_head(*joint) {
                    return None;
                }
                mesh.indices.clone()
            }
            MeshBinding::Skinned { joints, weights } => {
                let head_vertex: Vec<bool> = joints
                    .iter()
                    .zip(weights)
                    .map(|(js, ws)| {
                        let w: f32 = (0..4)
                            .filter(|&k| is_head(js[k] as usize))
                            .map(|k| ws[k])
                            .sum();
                        w > HEAD_WEIGHT_THRESHOLD
                    })
                    .collect();
                mesh.indices
                    .chunks_exact(3)
                    .filter(|t| {
                        !t.iter()
                            .any(|&i| head_vertex.get(i as usize).copied().unwrap_or(false))
                    })
                    .flatten()
                    .copied()
                    .collect()
            }
        },
    };
    (!kept.is_empty()).then_some(kept)
}

/// A copy of `avatar` as seen in first person (`first: true`: head hidden,
/// see [`first_person_indices`]) or third person (`first: false`: without
/// `firstPersonOnly` meshes). Meshes left empty are dropped, so mesh
/// indices differ from the original's; skeleton, materials and images are
/// unchanged (textures keep their indices). `head` is the head joint
/// (`None`: nothing is hidden as head).
pub fn view_avatar(avatar: &Avatar, head: Option<usize>, first: bool) -> Avatar {
    let head_set = head.map_or_else(
        || vec![false; avatar.skeleton.len()],
        |h| head_joints(&avatar.skeleton, h),
    );
    let meshes = avatar
        .meshes
        .iter()
        .enumerate()
        .filter_map(|(i, m)| {
            let flag = avatar.first_person.flag(i);
            if first {
                let indices = first_person_indices(m, flag, &head_set)?;
                Some(Mesh {
                    indices,
                    ..m.clone()
                })
            } else {
                drawn_in_third_person(flag).then(|| m.clone())
            }
        })
        .collect();
    Avatar {
        meshes,
        animations: Vec::new(),
        first_person: Default::default(),
        ..avatar.clone()
    }
}

/// Horizontal unit forward of a head pose: its −Z axis projected on the
/// floor; when the head looks straight up or down, its +Y axis instead
/// (whose horizontal part then points the way the face does); −Z if both
/// vanish.
fn horizontal_forward(world_from_head: &Affine3A) -> Vec3 {
    // Below ~0.06° from vertical the horizontal part is rounding noise.
    let flat = |v: Vec3| {
        let h = Vec3::new(v.x, 0.0, v.z);
        (h.length_squared() > 1e-6).then(|| h.normalize())
    };
    let m = world_from_head.matrix3;
    flat(-Vec3::from(m.z_axis))
        // Looking down (−Z down, +Z up) the crown points the face's way.
        .or_else(|| flat(Vec3::from(m.y_axis) * Vec3::from(m.z_axis).y.signum()))
        .unwrap_or(Vec3::NEG_Z)
}

/// The virtual mirror: the reflection `world_from_world` through the
/// vertical plane `distance_m / 2` ahead of the head (along its horizontal
/// forward), so that a point at the head maps `distance_m` ahead of it and
/// a direction along the forward maps to its opposite (the reflected
/// avatar faces the user). Apply it on the left of the avatar's
/// `world_from_model`: `mirror · world_from_model`.
///
/// Identities: `M · M = I` (an involution), `det M = −1` (winding flips:
/// renderers must swap their front faces), points on the plane are fixed.
/// Anchor it once (session start, recentre), not every frame, or the
/// mirror turns with the head.
pub fn mirror_reflection(world_from_head: &Affine3A, distance_m: f32) -> Mat4 {
    let n = horizontal_forward(world_from_head);
    let head = Vec3::from(world_from_head.translation);
    let on_plane = head + n * (0.5 * distance_m);
    // x' = x − 2 ((x − p0) · n) n  =  (I − 2 n nᵀ) x + 2 (p0 · n) n
    let linear = Mat3::IDENTITY - 2.0 * Mat3::from_cols(n * n.x, n * n.y, n * n.z);
    Mat4::from_mat3_translation(linear, 2.0 * on_plane.dot(n) * n)
}

/// First person: the translation that moves the avatar's posed eye point
/// `eye_ws` (world, metres, with the avatar at its solved place) onto the
/// head position of `world_from_head`. Only a translation: the solve
/// already turns the avatar's head with the performer's, and a rotation
/// here would swing the body around the eyes.
///
/// Identity: `first_person_placement(h, e).transform_point3(e) == h.translation`.
pub fn first_person_placement(world_from_head: &Affine3A, eye_ws: Vec3) -> Mat4 {
    Mat4::from_translation(Vec3::from(world_from_head.translation) - eye_ws)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::FirstPersonFlag as F;
    use crate::skeleton::map_humanoid;
    use glam::Quat;

    fn head_at(p: Vec3, yaw: f32) -> Affine3A {
        Affine3A::from_rotation_translation(Quat::from_rotation_y(yaw), p)
    }

    #[test]
    fn mirror_puts_the_avatar_ahead_facing_back() {
        for yaw in [0.0f32, 0.7, -2.0, std::f32::consts::PI] {
            let head_pos = Vec3::new(0.4, 1.62, -1.1);
            let head = head_at(head_pos, yaw);
            let m = mirror_reflection(&head, MIRROR_DISTANCE_M);
            // Forward of a head turned by yaw about +Y: −Z rotated.
            let fwd = Quat::from_rotation_y(yaw) * Vec3::NEG_Z;
            // An avatar standing where the user stands (its feet under the
            // head, facing the same way) is reflected 1.5 m ahead…
            let feet = Vec3::new(head_pos.x, 0.0, head_pos.z);
            let feet_m = m.transform_point3(feet);
            assert!((feet_m - (feet + fwd * 1.5)).length() < 1e-5, "{feet_m}");
            assert!(m
                .transform_point3(head_pos)
                .abs_diff_eq(head_pos + fwd * 1.5, 1e-5));
            // …facing back towards the user…
            assert!(m.transform_vector3(fwd).abs_diff_eq(-fwd, 1e-6));
            // …with up kept and the sideways axis kept too (a mirror swaps
            // front and back, so the avatar's left hand is on the user's left).
            assert!(m.transform_vector3(Vec3::Y).abs_diff_eq(Vec3::Y, 1e-6));
            let side = fwd.cross(Vec3::Y);
            assert!(m.transform_vector3(side).abs_diff_eq(side, 1e-6));
            assert!((m.determinant() + 1.0).abs() < 1e-5, "a reflection");
            assert!((m * m).abs_diff_eq(Mat4::IDENTITY, 1e-5), "an involution");
        }
    }

    #[test]
    fn mirror_ignores_head_pitch_and_roll() {
        // Looking down 40° and tilting the head: the mirror plane stays
        // vertical, in the same place as for a level head.
        let p = Vec3::new(0.0, 1.7, 0.0);
        let level = mirror_reflection(&head_at(p, 0.3), 1.5);
        let tilted = Affine3A::from_rotation_translation(
            Quat::from_rotation_y(0.3) * Quat::from_rotation_x(-0.7) * Quat::from_rotation_z(0.2),
            p,
        );
        let got = mirror_reflection(&tilted, 1.5);
        assert!(got.abs_diff_eq(level, 1e-5), "{got} {level}");
        // Straight down: the face's way comes from the head's up axis.
        let down = Affine3A::from_rotation_translation(
            Quat::from_rotation_y(0.3) * Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2),
            p,
        );
        let got = mirror_reflection(&down, 1.5);
        assert!(got.abs_diff_eq(level, 1e-4), "{got} {level}");
    }

    #[test]
    fn first_person_puts_the_eye_point_at_the_head() {
        let head = head_at(Vec3::new(0.2, 1.55, 0.3), 1.0);
        let eye = Vec3::new(-0.1, 1.4, 0.25);
        let m = first_person_placement(&head, eye);
        assert!(m
            .transform_point3(eye)
            .abs_diff_eq(head.translation.into(), 1e-6));
        // A pure translation: directions are unchanged.
        assert!(m.transform_vector3(Vec3::X).abs_diff_eq(Vec3::X, 1e-7));
    }

    fn generated(name: &str) -> (Avatar, HumanoidMap) {
        let m = crate::generate::Morphology::preset(name).unwrap();
        let a = crate::generate::generate(&m, name).unwrap().avatar;
        let map = map_humanoid(&a.skeleton, &a.humanoid_hints, None).unwrap();
        (a, map)
    }

    #[test]
    fn generated_avatars_lose_their_head_in_first_person_only() {
        use crate::generate::Region;
        for name in ["man", "child", "ogre"] {
            let (a, map) = generated(name);
            let head = map.joint(HumanBone::Head).unwrap();
            let fp = view_avatar(&a, Some(head), true);
            let tp = view_avatar(&a, Some(head), false);
            assert_eq!(tp.meshes, a.meshes, "{name}: third person keeps everything");
            let (m, f) = (&a.meshes[0], &fp.meshes[0]);
            let head_region = |i: u32| {
                Region::from_code(m.regions[i as usize])
                    .is_some_and(|r| r.bone() == HumanBone::Head)
            };
            // The generator binds every head-region vertex wholly to the
            // head, so none may remain; everything else (hands, trunk) stays.
            assert!(!f.indices.iter().any(|&i| head_region(i)), "{name}");
            let hand = |i: &u32| {
                Region::from_code(m.regions[*i as usize])
                    .is_some_and(|r| r.bone() == HumanBone::LeftHand)
            };
            assert_eq!(
                f.indices.iter().filter(|i| hand(i)).count(),
                m.indices.iter().filter(|i| hand(i)).count(),
                "{name}: the hands stay"
            );
            let dropped = m.indices.len() - f.indices.len();
            assert!(
                dropped > 0 && dropped < m.indices.len() / 4,
                "{name}: {dropped}"
            );
            // The eye point: between the eye bones, above the head joint.
            let (j, eye) = eye_point(&a, &map).unwrap();
            let rest = a.skeleton.rest_positions();
            assert_eq!(j, head);
            assert!(
                eye.y > rest[head].y && eye.z > rest[head].z,
                "{name}: {eye}"
            );
        }
    }

    #[test]
    fn annotations_choose_per_mesh() {
        let (mut a, map) = generated("woman");
        let head = map.joint(HumanBone::Head).unwrap();
        let body = a.meshes[0].clone();
        a.meshes = vec![body.clone(), body.clone(), body.clone(), body];
        a.first_person.mesh_flags = vec![F::Auto, F::Both, F::ThirdPersonOnly, F::FirstPersonOnly];
        let fp = view_avatar(&a, Some(head), true);
        let tp = view_avatar(&a, Some(head), false);
        assert_eq!(fp.meshes.len(), 3, "thirdPersonOnly gone in first person");
        assert!(
            fp.meshes[0].indices.len() < a.meshes[0].indices.len(),
            "auto cut"
        );
        assert_eq!(fp.meshes[1].indices, a.meshes[1].indices, "both whole");
        assert_eq!(
            fp.meshes[2].indices, a.meshes[3].indices,
            "firstPersonOnly whole"
        );
        assert_eq!(tp.meshes.len(), 3, "firstPersonOnly gone in third person");
        // A rigid part on the head goes, one on the hand stays.
        let tri = Mesh {
            binding: MeshBinding::Rigid { joint: head },
            ..a.meshes[0].clone()
        };
        let hs = head_joints(&a.skeleton, head);
        assert!(first_person_indices(&tri, F::Auto, &hs).is_none());
        let hand = map.joint(HumanBone::LeftHand).unwrap();
        let tri = Mesh {
            binding: MeshBinding::Rigid { joint: hand },
            ..tri
        };
        assert!(first_person_indices(&tri, F::Auto, &hs).is_some());
    }

    #[test]
    fn the_project_avatar_files_carry_no_annotations() {
        // assets/avatars are what `selftouch generate` writes: plain GLB,
        // so every mesh is `auto` and the eye point comes from the eye bones.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/avatars");
        let bytes = std::fs::read(dir.join("woman.glb")).unwrap();
        let a = crate::io::read_avatar_bytes(&bytes, None, "woman.glb").unwrap();
        assert!(a.first_person.mesh_flags.is_empty() && a.first_person.eye.is_none());
        let map = map_humanoid(&a.skeleton, &a.humanoid_hints, None).unwrap();
        let head = map.joint(HumanBone::Head).unwrap();
        let fp = view_avatar(&a, Some(head), true);
        let cut: usize = a.meshes.iter().map(|m| m.indices.len()).sum::<usize>()
            - fp.meshes.iter().map(|m| m.indices.len()).sum::<usize>();
        assert!(cut > 0, "the head is cut from the file's avatar too");
        let (_, eye) = eye_point(&a, &map).unwrap();
        let rest = a.skeleton.rest_positions();
        let (l, r) = (
            map.joint(HumanBone::LeftEye).unwrap(),
            map.joint(HumanBone::RightEye).unwrap(),
        );
        assert!(eye.abs_diff_eq(0.5 * (rest[l] + rest[r]), 1e-6));
    }

    fn shared_vrm(name: &str) -> Option<Avatar> {
        let Some(dir) = crate::shared_data_dir() else {
            eprintln!("skipped: no shared data dir");
            return None;
        };
        let bytes = std::fs::read(dir.join("avatars").join(name)).unwrap();
        Some(crate::io::read_avatar_bytes(&bytes, None, name).unwrap())
    }

    #[test]
    fn vrm0_godette_auto_face_and_eye_point() {
        let Some(a) = shared_vrm("godot-vrm_Godette_vrm_v4.vrm") else {
            return;
        };
        // Both meshes are annotated `Auto` (the file says so), which is the
        // default, so no flags are stored.
        assert!(a.first_person.mesh_flags.iter().all(|&f| f == F::Auto));
        let map = map_humanoid(&a.skeleton, &a.humanoid_hints, None).unwrap();
        let head = map.joint(HumanBone::Head).unwrap();
        // firstPersonBone 5 with offset (0, 0.146, 0.122) in Unity axes:
        // 0.146 m above and 0.122 m in front of the bone (VRM 0.x faces −Z).
        let (j, eye) = a.first_person.eye.unwrap();
        let rest = a.skeleton.rest_positions();
        assert_eq!(a.node_of_joint[j], 5);
        let d = eye - rest[j];
        assert!(
            (d.y - 0.146).abs() < 1e-3 && (d.z + 0.122).abs() < 1e-3,
            "{d}"
        );
        // The face mesh is skinned to the head: first person drops most of it.
        let face = a
            .meshes
            .iter()
            .position(|m| m.name.starts_with("Face"))
            .unwrap();
        let hs = head_joints(&a.skeleton, head);
        let kept = first_person_indices(&a.meshes[face], F::Auto, &hs).map_or(0, |v| v.len());
        assert!(kept * 10 < a.meshes[face].indices.len(), "{kept}");
    }

    #[test]
    fn vrm1_robot_look_at_offset_and_rigid_head() {
        let Some(a) = shared_vrm("vrm-addon_debug_robot.vrm") else {
            return;
        };
        let map = map_humanoid(&a.skeleton, &a.humanoid_hints, None).unwrap();
        let head = map.joint(HumanBone::Head).unwrap();
        // lookAt.offsetFromHeadBone = (0.03, 0.0354, 0) in the head's frame
        // (the robot's rest frames carry no rotation).
        let (j, eye) = a.first_person.eye.unwrap();
        assert_eq!(j, head);
        let rest = a.skeleton.rest_world_vec();
        let want = rest[head].transform_point3(Vec3::new(0.03, 0.035_416_666, 0.0));
        assert!(eye.abs_diff_eq(want, 1e-5), "{eye} {want}");
        let fp = view_avatar(&a, Some(head), true);
        let tp = view_avatar(&a, Some(head), false);
        assert!(
            fp.meshes.len() < tp.meshes.len(),
            "the head parts are hidden"
        );
        assert_eq!(tp.meshes.len(), a.meshes.len());
    }
}

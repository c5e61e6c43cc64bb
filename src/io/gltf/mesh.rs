//! Meshes and materials: every triangle primitive of every mesh node, in
//! model space in the bind pose, with skin weights remapped to skeleton
//! joints and repaired; materials reduced to base colour, alpha and sidedness.

use glam::{Affine3A, Vec2, Vec3};
use serde_json::Value;

use ::gltf::json;
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use super::read::{read_f32, read_f32_lossy, read_u32};
use super::skin::{joint_at_or_above, node_ctx, Hierarchy, SkeletonInfo};
use super::vrm;
use crate::avatar::{AlphaMode, Material, Mesh, MeshBinding};
use crate::error::{Error, Result, Warning};

/// Prefixes an error's context with the primitive that was being read.
fn within(ctx: &str) -> impl Fn(Error) -> Error + '_ {
    move |e| Error::new(e.kind, format!("{ctx}: {}", e.context), e.message)
}

/// Triangle-list indices for a primitive of `mode` over `idx` (or 0..n).
/// `None` for point and line modes.
pub(crate) fn triangulate(mode: Mode, idx: &[u32]) -> Option<Vec<u32>> {
    let n = idx.len();
    match mode {
        Mode::Triangles => Some(idx[..n - n % 3].to_vec()),
        Mode::TriangleStrip => Some(
            (0..n.saturating_sub(2))
                .flat_map(|i| {
                    if i % 2 == 0 {
                        [idx[i], idx[i + 1], idx[i + 2]]
                    } else {
                        [idx[i + 1], idx[i], idx[i + 2]]
                    }
                })
                .collect(),
        ),
        // glTF: fan triangle i is (p_{i+1}, p_{i+2}, p_0).
        Mode::TriangleFan => Some(
            (0..n.saturating_sub(2))
                .flat_map(|i| [idx[i + 1], idx[i + 2], idx[0]])
                .collect(),
        ),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => None,
    }
}

/// Area-weighted vertex normals of a triangle list (unit; +Y where undefined).
pub(crate) fn compute_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
        let f = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        n[a] += f;
        n[b] += f;
        n[c] += f;
    }
    // Huge coordinates can overflow a face normal to infinity: fall back to
    // the normal of the scaled-down sum, then to +Y.
    n.iter()
        .map(|v| {
            v.try_normalize()
                .or_else(|| (*v * 1e-30).try_normalize())
                .unwrap_or(Vec3::Y)
        })
        .collect()
}

/// Normalises one vertex's skin weights in place. Returns `false` (and leaves
/// the slot for the caller to repair) when no weight is finite and positive.
/// NaN and negative weights are zeroed first.
pub(crate) fn normalize_weights(w: &mut [f32; 4]) -> (bool, bool) {
    let mut repaired = false;
    for x in w.iter_mut() {
        if !x.is_finite() || *x < 0.0 {
            *x = 0.0;
            repaired = true;
        }
    }
    // Divide by the largest weight first so that huge values cannot overflow the sum.
    let max = w.iter().fold(0.0f32, |a, &b| a.max(b));
    if max <= 1e-30 {
        return (false, true);
    }
    let sum: f32 = w.iter().map(|x| x / max).sum();
    for x in w.iter_mut() {
        *x = *x / max / sum;
    }
    (true, repaired)
}

/// Everything a mesh reader needs about the document.
pub(crate) struct MeshCtx<'a> {
    pub root: &'a json::Root,
    pub buffers: &'a [Vec<u8>],
    pub h: &'a Hierarchy,
    pub info: &'a SkeletonInfo,
}

/// Reads every primitive of every mesh node; also returns, per mesh read,
/// the glTF node it came from (for the VRM first-person annotations).
pub(crate) fn read_meshes(
    c: &MeshCtx,
    warnings: &mut Vec<Warning>,
) -> Result<(Vec<Mesh>, Vec<usize>)> {
    let mut out = Vec::new();
    let mut nodes = Vec::new();
    let mut nan_total = 0usize;
    let mut nan_meshes = 0usize;
    for &node in &c.h.order {
        let Some(mesh_index) = c.root.nodes[node].mesh.map(|m| m.value()) else {
            continue;
        };
        let mesh = c
            .root
            .meshes
            .get(mesh_index)
            .ok_or_else(|| Error::invalid(node_ctx(c.root, node), "mesh index out of range"))?;
        let skin = c.root.nodes[node].skin.map(|s| s.value());
        let base_name = mesh
            .name
            .clone()
            .filter(|s| !s.is_empty())
            .or_else(|| c.root.nodes[node].name.clone())
            .unwrap_or_else(|| format!("mesh{mesh_index}"));
        if mesh
            .primitives
            .iter()
            .any(|p| p.targets.as_ref().is_some_and(|t| !t.is_empty()))
        {
            warnings.push(Warning::new(
                format!("glTF mesh {mesh_index} '{base_name}'"),
                "morph targets ignored",
            ));
        }
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let ctx = format!("glTF mesh {mesh_index} '{base_name}' primitive {pi}");
            let name = if mesh.primitives.len() > 1 {
                format!("{base_name}.{pi}")
            } else {
                base_name.clone()
            };
            if let Some((m, repaired)) = read_primitive(c, node, skin, prim, &ctx, name, warnings)?
            {
                if repaired > 0 {
                    nan_total += repaired;
                    nan_meshes += 1;
                    warnings.push(Warning::new(
                        &ctx,
                        format!("{repaired} vertices had NaN, negative or all-zero skin weights; repaired: invalid weights zeroed and the rest renormalised; vertices left with no valid weight bound wholly to the mesh node's joint (else the skin's first joint)"),
                    ));
                }
                out.push(m);
                nodes.push(node);
            }
        }
    }
    if nan_meshes > 1 {
        warnings.push(Warning::new(
            "glTF meshes",
            format!("{nan_total} vertices in all had invalid skin weights repaired"),
        ));
    }
    Ok((out, nodes))
}

fn attribute(prim: &json::mesh::Primitive, want: Semantic) -> Option<usize> {
    prim.attributes
        .iter()
        .find(|(k, _)| matches!(k, Checked::Valid(s) if *s == want))
        .map(|(_, v)| v.value())
}

/// One primitive, or `None` when skipped. Also returns the number of
/// vertices whose weights were repaired.
fn read_primitive(
    c: &MeshCtx,
    node: usize,
    skin: Option<usize>,
    prim: &json::mesh::Primitive,
    ctx: &str,
    name: String,
    warnings: &mut Vec<Warning>,
) -> Result<Option<(Mesh, usize)>> {
    let mode = match prim.mode {
        Checked::Valid(m) => m,
        Checked::Invalid => return Err(Error::parse(ctx, "invalid primitive mode")),
    };
    if matches!(
        mode,
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
    ) {
        warnings.push(Warning::new(
            ctx,
            format!("{mode:?} primitive skipped (only triangles are used)"),
        ));
        return Ok(None);
    }
    let pos_acc = attribute(prim, Semantic::Positions)
        .ok_or_else(|| Error::invalid(ctx, "has no POSITION attribute"))?;
    let pos = read_f32(c.root, c.buffers, pos_acc, &[3]).map_err(within(ctx))?;
    let nv = pos.count();
    let mut positions: Vec<Vec3> = (0..nv).map(|i| Vec3::from_slice(pos.get(i))).collect();
    let raw_idx: Vec<u32> = match prim.indices {
        Some(a) => {
            let d = read_u32(c.root, c.buffers, a.value(), &[1]).map_err(within(ctx))?;
            if let Some(&bad) = d.values.iter().find(|&&i| i as usize >= nv) {
                return Err(Error::invalid(
                    format!("{ctx} indices (accessor {})", a.value()),
                    format!("index {bad} is out of range ({nv} vertices)"),
                ));
            }
            d.values
        }
        None => (0..nv as u32).collect(),
    };
    let indices = triangulate(mode, &raw_idx).unwrap_or_default();
    if mode == Mode::Triangles && raw_idx.len() % 3 != 0 {
        warnings.push(Warning::new(
            ctx,
            format!(
                "{} indices is not a multiple of 3; the last incomplete triangle dropped",
                raw_idx.len()
            ),
        ));
    }
    let mut normals = match attribute(prim, Semantic::Normals) {
        Some(a) => {
            let d = read_f32(c.root, c.buffers, a, &[3]).map_err(within(ctx))?;
            if d.count() == nv {
                Some(
                    (0..nv)
                        .map(|i| Vec3::from_slice(d.get(i)))
                        .collect::<Vec<_>>(),
                )
            } else {
                warnings.push(Warning::new(
                    ctx,
                    "NORMAL count differs from POSITION count; normals recomputed",
                ));
                None
            }
        }
        None => None,
    };
    let uvs = match attribute(prim, Semantic::TexCoords(0)) {
        Some(a) => {
            let d = read_f32(c.root, c.buffers, a, &[2]).map_err(within(ctx))?;
            if d.count() == nv {
                (0..nv).map(|i| Vec2::from_slice(d.get(i))).collect()
            } else {
                warnings.push(Warning::new(
                    ctx,
                    "TEXCOORD_0 count differs from POSITION count; UVs dropped",
                ));
                Vec::new()
            }
        }
        None => Vec::new(),
    };
    let regions = read_regions(c, prim, nv, ctx, warnings)?;
    let mut repaired = 0usize;
    let binding = match skin {
        Some(s) => {
            if let Some(m) = c
                .info
                .model_from_bind
                .get(s)
                .filter(|m| **m != Affine3A::IDENTITY)
            {
                transform_geometry(m, &mut positions, normals.as_mut());
            }
            let (b, r) = read_skinning(c, node, s, prim, nv, ctx, warnings)?;
            repaired = r;
            b
        }
        None => {
            // Rigid or static: bring the node-pose geometry into the bind pose
            // of the joint it hangs from.
            let (model_from_mesh, binding) = match joint_at_or_above(c.h, c.info, node) {
                Some(j) => {
                    let jn = c.info.node_of_joint[j];
                    (
                        c.info.bind_world[j] * c.h.world[jn].inverse() * c.h.world[node],
                        MeshBinding::Rigid { joint: j },
                    )
                }
                None => (c.h.world[node], MeshBinding::Static),
            };
            transform_geometry(&model_from_mesh, &mut positions, normals.as_mut());
            binding
        }
    };
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(Error::invalid(ctx, "transformed positions are not finite"));
    }
    let normals = match normals {
        Some(n) => {
            let unit: Vec<Option<Vec3>> = n.iter().map(|v| v.try_normalize()).collect();
            let bad = unit.iter().filter(|u| u.is_none()).count();
            if bad == 0 {
                unit.into_iter().flatten().collect()
            } else {
                warnings.push(Warning::new(
                    ctx,
                    format!("{bad} zero or non-finite normals replaced by computed ones"),
                ));
                let computed = compute_normals(&positions, &indices);
                unit.iter()
                    .zip(computed)
                    .map(|(u, c)| u.unwrap_or(c))
                    .collect()
            }
        }
        None => compute_normals(&positions, &indices),
    };
    let material = prim
        .material
        .map(|m| m.value())
        .filter(|&m| m < c.root.materials.len());
    Ok(Some((
        Mesh {
            name,
            positions,
            normals,
            uvs,
            indices,
            binding,
            material,
            regions,
        },
        repaired,
    )))
}

/// The `_REGION` custom attribute (one unsigned integer per vertex, as the
/// generator writes it: [`crate::generate::Region`] codes), or empty when the
/// primitive has none. Other custom attributes are ignored. A `_REGION`
/// whose count differs from the vertex count, or whose values exceed
/// `u16`, is dropped with a warning; a float accessor is an error.
fn read_regions(
    c: &MeshCtx,
    prim: &json::mesh::Primitive,
    nv: usize,
    ctx: &str,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<u16>> {
    let Some(a) = prim
        .attributes
        .iter()
        .find(|(k, _)| matches!(k, Checked::Valid(Semantic::Extras(n)) if n == "REGION"))
        .map(|(_, v)| v.value())
    else {
        return Ok(Vec::new());
    };
    let d = read_u32(c.root, c.buffers, a, &[1]).map_err(within(ctx))?;
    if d.count() != nv {
        warnings.push(Warning::new(
            ctx,
            format!(
                "_REGION has {} values for {nv} vertices; regions dropped",
                d.count()
            ),
        ));
        return Ok(Vec::new());
    }
    if let Some(bad) = d.values.iter().find(|&&v| v > u16::MAX as u32) {
        warnings.push(Warning::new(
            ctx,
            format!("_REGION value {bad} does not fit 16 bits; regions dropped"),
        ));
        return Ok(Vec::new());
    }
    Ok(d.values.iter().map(|&v| v as u16).collect())
}

fn transform_geometry(m: &Affine3A, positions: &mut [Vec3], normals: Option<&mut Vec<Vec3>>) {
    for p in positions.iter_mut() {
        *p = m.transform_point3(*p);
    }
    if let Some(ns) = normals {
        let nm = m.matrix3.inverse().transpose();
        for n in ns.iter_mut() {
            *n = (nm * *n).normalize_or_zero();
        }
    }
}

/// JOINTS_0 / WEIGHTS_0 mapped to skeleton joints and repaired.
fn read_skinning(
    c: &MeshCtx,
    node: usize,
    s: usize,
    prim: &json::mesh::Primitive,
    nv: usize,
    ctx: &str,
    warnings: &mut Vec<Warning>,
) -> Result<(MeshBinding, usize)> {
    let skin =
        c.root.skins.get(s).ok_or_else(|| {
            Error::invalid(node_ctx(c.root, node), format!("skin {s} out of range"))
        })?;
    let skin_joint: Vec<u16> = skin
        .joints
        .iter()
        .map(|j| {
            let jj = c
                .info
                .joint_of_node
                .get(j.value())
                .copied()
                .flatten()
                .unwrap_or(0);
            u16::try_from(jj).map_err(|_| Error::unsupported(ctx, "more than 65536 joints"))
        })
        .collect::<Result<_>>()?;
    let fallback = joint_at_or_above(c.h, c.info, node)
        .or_else(|| skin_joint.first().map(|&j| j as usize))
        .unwrap_or(0) as u16;
    let (Some(ja), Some(wa)) = (
        attribute(prim, Semantic::Joints(0)),
        attribute(prim, Semantic::Weights(0)),
    ) else {
        warnings.push(Warning::new(
            ctx,
            "skinned mesh without JOINTS_0/WEIGHTS_0; bound wholly to one joint",
        ));
        return Ok((
            MeshBinding::Skinned {
                joints: vec![[fallback, 0, 0, 0]; nv],
                weights: vec![[1.0, 0.0, 0.0, 0.0]; nv],
            },
            0,
        ));
    };
    let jd = read_u32(c.root, c.buffers, ja, &[4]).map_err(within(ctx))?;
    let wd = read_f32_lossy(c.root, c.buffers, wa, &[4]).map_err(within(ctx))?;
    if jd.count() != nv || wd.count() != nv {
        return Err(Error::invalid(
            ctx,
            format!(
                "JOINTS_0 has {} and WEIGHTS_0 {} entries for {nv} vertices",
                jd.count(),
                wd.count()
            ),
        ));
    }
    if attribute(prim, Semantic::Joints(1)).is_some() {
        warnings.push(Warning::new(
            ctx,
            "JOINTS_1/WEIGHTS_1 ignored (only four influences are used); weights renormalised",
        ));
    }
    let mut joints = Vec::with_capacity(nv);
    let mut weights = Vec::with_capacity(nv);
    let mut repaired = 0usize;
    for v in 0..nv {
        let mut w = [wd.get(v)[0], wd.get(v)[1], wd.get(v)[2], wd.get(v)[3]];
        let mut j = [0u16; 4];
        let (ok, fixed) = normalize_weights(&mut w);
        for k in 0..4 {
            let sj = jd.get(v)[k] as usize;
            match skin_joint.get(sj) {
                Some(&jj) => j[k] = jj,
                None if w[k] == 0.0 => j[k] = 0,
                None => {
                    return Err(Error::invalid(
                        format!("{ctx} JOINTS_0 (accessor {ja})"),
                        format!(
                            "vertex {v} uses skin joint {sj} but skin {s} has {} joints",
                            skin_joint.len()
                        ),
                    ))
                }
            }
        }
        if !ok {
            j = [fallback, 0, 0, 0];
            w = [1.0, 0.0, 0.0, 0.0];
        }
        if fixed {
            repaired += 1;
        }
        joints.push(j);
        weights.push(w);
    }
    Ok((MeshBinding::Skinned { joints, weights }, repaired))
}

/// Materials: base colour factor and texture, alpha mode and cutoff,
/// double-sidedness; VRM 0.x MToon `_Color` / `_MainTex` fill in what the
/// glTF material lacks (`_Color` is taken as sRGB-encoded, as Unity stores it,
/// and converted to linear); MToon shading terms from `VRMC_materials_mtoon`
/// (VRM 1.0) or migrated from VRM 0.x `_ShadeColor` / `_ShadeShift` / `_ShadeToony`.
pub(crate) fn read_materials(
    root: &json::Root,
    raw: &Value,
    warnings: &mut Vec<Warning>,
) -> Vec<Material> {
    let image_of_texture = |t: usize| -> Option<usize> {
        let src = root.textures.get(t)?.source.value();
        (src < root.images.len()).then_some(src)
    };
    let raw_mats = raw.get("materials").and_then(Value::as_array);
    root.materials
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let name = m.name.clone().unwrap_or_default();
            let pbr = &m.pbr_metallic_roughness;
            let mut base_color = pbr.base_color_factor.0;
            let mut base_color_image = pbr
                .base_color_texture
                .as_ref()
                .and_then(|t| image_of_texture(t.index.value()));
            let has_factor = raw_mats
                .and_then(|a| a.get(i))
                .and_then(|m| m.get("pbrMetallicRoughness"))
                .is_some_and(|p| p.get("baseColorFactor").is_some());
            let mut toon = raw_mats.and_then(|a| a.get(i)).and_then(vrm::vrm1_mtoon);
            if let Some(v0) = vrm::vrm0_material(raw, i, &name) {
                if toon.is_none() {
                    toon = v0.toon;
                }
                if base_color_image.is_none() {
                    base_color_image = v0.main_tex.and_then(image_of_texture);
                }
                if !has_factor {
                    if let Some(c) = v0.color {
                        base_color = [
                            vrm::srgb_to_linear(c[0]),
                            vrm::srgb_to_linear(c[1]),
                            vrm::srgb_to_linear(c[2]),
                            c[3],
                        ];
                    }
                }
            }
            if !base_color.iter().all(|x| x.is_finite()) {
                warnings.push(Warning::new(
                    format!("glTF material {i}"),
                    "non-finite base colour replaced by white",
                ));
                base_color = [1.0; 4];
            }
            let alpha_mode = match m.alpha_mode {
                Checked::Valid(json::material::AlphaMode::Mask) => AlphaMode::Mask {
                    cutoff: m.alpha_cutoff.map_or(0.5, |c| c.0),
                },
                Checked::Valid(json::material::AlphaMode::Blend) => AlphaMode::Blend,
                _ => AlphaMode::Opaque,
            };
            Material {
                name,
                base_color,
                base_color_image,
                alpha_mode,
                double_sided: m.double_sided,
                toon,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_triangulate_per_spec() {
        // Strip 0 1 2 3: triangles (0,1,2) and, winding flipped, (2,1,3).
        assert_eq!(
            triangulate(Mode::TriangleStrip, &[0, 1, 2, 3]).unwrap(),
            vec![0, 1, 2, 2, 1, 3]
        );
        // Fan 0 1 2 3: (1,2,0) and (2,3,0).
        assert_eq!(
            triangulate(Mode::TriangleFan, &[0, 1, 2, 3]).unwrap(),
            vec![1, 2, 0, 2, 3, 0]
        );
        assert!(triangulate(Mode::Lines, &[0, 1]).is_none());
        assert_eq!(
            triangulate(Mode::TriangleStrip, &[0, 1]).unwrap(),
            Vec::<u32>::new()
        );
    }

    #[test]
    fn weights_normalise_and_report_repairs() {
        let mut w = [2.0, 2.0, 0.0, 0.0];
        assert_eq!(normalize_weights(&mut w), (true, false));
        assert_eq!(w, [0.5, 0.5, 0.0, 0.0]);
        let mut w = [f32::NAN, 1.0, -1.0, 3.0];
        assert_eq!(normalize_weights(&mut w), (true, true));
        assert_eq!(w, [0.0, 0.25, 0.0, 0.75]);
        let mut w = [f32::NAN; 4];
        assert_eq!(normalize_weights(&mut w), (false, true));
        // Weights near f32::MAX would overflow a plain sum to infinity.
        let mut w = [3e38, 3e38, 0.0, 0.0];
        assert_eq!(normalize_weights(&mut w), (true, false));
        assert_eq!(w, [0.5, 0.5, 0.0, 0.0]);
    }

    #[test]
    fn normals_of_a_ccw_triangle_point_out_of_it() {
        // CCW in the XY plane seen from +Z: the right-hand normal is +Z.
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert_eq!(compute_normals(&p, &[0, 1, 2]), vec![Vec3::Z; 3]);
    }
}

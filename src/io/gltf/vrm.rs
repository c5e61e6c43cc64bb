//! VRM extensions: humanoid bone hints (VRM 0.x `VRM`, VRM 1.0 `VRMC_vrm`,
//! VRM Animation `VRMC_vrm_animation`), the meta name, and VRM 0.x MToon
//! material properties.

use serde_json::Value;

use glam::Vec3;
use gltf::json;

use crate::avatar::{FirstPerson, FirstPersonFlag, Toon};
use crate::error::{Error, Result, Warning};
use crate::skeleton::HumanBone;
use crate::skeleton::Skeleton;
use crate::take::SourceFormat;

/// The VRM flavour of a document from its root `extensions` object (VRMA
/// first, then VRM 1.0, then VRM 0.x); `None` for plain glTF.
pub(crate) fn vrm_format(raw: &Value) -> Option<SourceFormat> {
    let ext = raw.get("extensions")?;
    if ext.get("VRMC_vrm_animation").is_some() {
        Some(SourceFormat::Vrma)
    } else if ext.get("VRMC_vrm").is_some() {
        Some(SourceFormat::Vrm1)
    } else if ext.get("VRM").is_some() {
        Some(SourceFormat::Vrm0)
    } else {
        None
    }
}

/// Maps a VRM 0.x humanoid bone name to the VRM 1.0 bone.
///
/// VRM 0.x thumbs have `Proximal/Intermediate/Distal` segments where VRM 1.0
/// has `Metacarpal/Proximal/Distal` (the same three bones renamed, VRM 1.0
/// migration guide), so `leftThumbProximal` (0.x) is `leftThumbMetacarpal`
/// (1.0) and `leftThumbIntermediate` is `leftThumbProximal`. Every other
/// 0.x name equals its 1.0 name.
pub fn vrm0_bone(name: &str) -> Option<HumanBone> {
    for side in ["left", "right"] {
        if let Some(seg) = name
            .strip_prefix(side)
            .and_then(|r| r.strip_prefix("Thumb"))
        {
            let new = match seg {
                "Proximal" => "Metacarpal",
                "Intermediate" => "Proximal",
                "Distal" => "Distal",
                _ => return None,
            };
            return HumanBone::from_vrm1_name(&format!("{side}Thumb{new}"));
        }
    }
    HumanBone::from_vrm1_name(name)
}

fn node_index(v: &Value, node_count: usize, ctx: &str) -> Result<usize> {
    let n = v
        .as_u64()
        .ok_or_else(|| Error::parse(ctx, "'node' is not a non-negative integer"))?;
    if n as usize >= node_count || n > u32::MAX as u64 {
        return Err(Error::invalid(
            ctx,
            format!("node {n} is out of range ({node_count} nodes)"),
        ));
    }
    Ok(n as usize)
}

/// The humanoid bones the file declares, as (bone, glTF node) pairs in file
/// order. Unknown bone names and repeated bones become warnings (the first
/// occurrence is kept); out-of-range nodes are errors.
pub(crate) fn humanoid_nodes(
    raw: &Value,
    node_count: usize,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<(HumanBone, usize)>> {
    let mut out: Vec<(HumanBone, usize)> = Vec::new();
    let mut push = |bone: HumanBone, node: usize, ctx: &str, warnings: &mut Vec<Warning>| {
        if out.iter().any(|&(b, _)| b == bone) {
            warnings.push(Warning::new(
                ctx,
                format!(
                    "humanoid bone '{}' declared twice; the first is kept",
                    bone.name()
                ),
            ));
        } else if let Some(&(b, _)) = out.iter().find(|&&(_, n)| n == node) {
            warnings.push(Warning::new(
                ctx,
                format!(
                    "node {node} is already humanoid bone '{}'; '{}' ignored",
                    b.name(),
                    bone.name()
                ),
            ));
        } else {
            out.push((bone, node));
        }
    };
    let Some(ext) = raw.get("extensions") else {
        return Ok(out);
    };
    // VRM 1.0 and VRMA share the `humanoid.humanBones.{name}.node` layout.
    for key in ["VRMC_vrm_animation", "VRMC_vrm"] {
        let Some(bones) = ext
            .get(key)
            .and_then(|e| e.get("humanoid"))
            .and_then(|h| h.get("humanBones"))
        else {
            continue;
        };
        let Some(map) = bones.as_object() else {
            return Err(Error::parse(
                format!("{key}.humanoid.humanBones"),
                "is not an object",
            ));
        };
        for (name, b) in map {
            let ctx = format!("{key}.humanoid.humanBones.{name}");
            let Some(bone) = HumanBone::from_vrm1_name(name) else {
                warnings.push(Warning::new(&ctx, "unknown humanoid bone name; ignored"));
                continue;
            };
            let node = node_index(b.get("node").unwrap_or(&Value::Null), node_count, &ctx)?;
            push(bone, node, &ctx, warnings);
        }
        return Ok(sorted(out));
    }
    if let Some(bones) = ext
        .get("VRM")
        .and_then(|e| e.get("humanoid"))
        .and_then(|h| h.get("humanBones"))
    {
        let Some(list) = bones.as_array() else {
            return Err(Error::parse("VRM.humanoid.humanBones", "is not an array"));
        };
        for (i, b) in list.iter().enumerate() {
            let ctx = format!("VRM.humanoid.humanBones[{i}]");
            let name = b.get("bone").and_then(Value::as_str).unwrap_or("");
            let Some(bone) = vrm0_bone(name) else {
                warnings.push(Warning::new(
                    &ctx,
                    format!("unknown VRM 0.x humanoid bone '{name}'; ignored"),
                ));
                continue;
            };
            let node = node_index(b.get("node").unwrap_or(&Value::Null), node_count, &ctx)?;
            push(bone, node, &ctx, warnings);
        }
    }
    Ok(sorted(out))
}

fn sorted(mut v: Vec<(HumanBone, usize)>) -> Vec<(HumanBone, usize)> {
    v.sort_by_key(|&(b, _)| b.index());
    v
}

/// The avatar name from VRM meta (0.x `meta.title`, 1.0 `meta.name`), if non-empty.
pub(crate) fn meta_name(raw: &Value) -> Option<String> {
    let ext = raw.get("extensions")?;
    let name = ext
        .get("VRMC_vrm")
        .and_then(|v| v.get("meta"))
        .and_then(|m| m.get("name"))
        .or_else(|| {
            ext.get("VRM")
                .and_then(|v| v.get("meta"))
                .and_then(|m| m.get("title"))
        })?
        .as_str()?
        .trim();
    (!name.is_empty()).then(|| name.to_string())
}

/// VRM 0.x MToon properties of a material: `_Color` (as stored, sRGB-encoded
/// RGB, linear alpha) and the glTF texture index of `_MainTex`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Vrm0Material {
    /// `vectorProperties._Color`, RGBA as stored.
    pub color: Option<[f32; 4]>,
    /// `textureProperties._MainTex`, a glTF texture index.
    pub main_tex: Option<usize>,
    /// MToon shading migrated to VRM 1.0 terms, when the entry's shader is
    /// `VRM/MToon`.
    pub toon: Option<Toon>,
}

/// The `VRM.materialProperties` entry for glTF material `index` named `name`:
/// matched by name, else by position.
pub(crate) fn vrm0_material(raw: &Value, index: usize, name: &str) -> Option<Vrm0Material> {
    let props = raw
        .get("extensions")?
        .get("VRM")?
        .get("materialProperties")?
        .as_array()?;
    let entry = props
        .iter()
        .find(|p| !name.is_empty() && p.get("name").and_then(Value::as_str) == Some(name))
        .or_else(|| props.get(index))?;
    let color = entry
        .get("vectorProperties")
        .and_then(|v| v.get("_Color"))
        .and_then(Value::as_array)
        .and_then(|a| {
            let c: Vec<f32> = a
                .iter()
                .filter_map(Value::as_f64)
                .map(|x| x as f32)
                .collect();
            (c.len() == 4 && c.iter().all(|x| x.is_finite())).then(|| [c[0], c[1], c[2], c[3]])
        });
    let main_tex = entry
        .get("textureProperties")
        .and_then(|t| t.get("_MainTex"))
        .and_then(Value::as_u64)
        .map(|t| t as usize);
    let is_mtoon = entry.get("shader").and_then(Value::as_str) == Some("VRM/MToon");
    let toon = is_mtoon.then(|| {
        let float = |k: &str, default: f32| {
            entry
                .get("floatProperties")
                .and_then(|f| f.get(k))
                .and_then(Value::as_f64)
                .map(|x| x as f32)
                .filter(|x| x.is_finite())
                .unwrap_or(default)
        };
        let shade = entry
            .get("vectorProperties")
            .and_then(|v| v.get("_ShadeColor"))
            .and_then(Value::as_array)
            .and_then(|a| {
                let c: Vec<f32> = a
                    .iter()
                    .filter_map(Value::as_f64)
                    .map(|x| x as f32)
                    .collect();
                (c.len() >= 3 && c[..3].iter().all(|x| x.is_finite()))
                    .then(|| [c[0], c[1], c[2]].map(srgb_to_linear))
            })
            .unwrap_or([0.97, 0.81, 0.86].map(srgb_to_linear));
        let (shading_shift, shading_toony) =
            migrate_toon_0x(float("_ShadeShift", 0.0), float("_ShadeToony", 0.9));
        Toon {
            shade_color: shade,
            shading_shift,
            shading_toony,
        }
    });
    Some(Vrm0Material {
        color,
        main_tex,
        toon,
    })
}

/// VRM 0.x MToon `(_ShadeShift, _ShadeToony)` → VRM 1.0 `(shadingShiftFactor,
/// shadingToonyFactor)`.
///
/// MToon 0.x maps `n·l` linearly from `[shift, mix(1, shift, toony)]` to
/// `[0, 1]`; MToon 1.0 maps `n·l + shift₁` from `[−1 + toony₁, 1 − toony₁]`.
/// Equal ranges give `shift₁ = −(min + max) / 2`, `toony₁ = (2 − (max − min)) / 2`
/// (clamped to −1..1 and 0..1), the migration UniVRM uses.
pub(crate) fn migrate_toon_0x(shade_shift: f32, shade_toony: f32) -> (f32, f32) {
    let min = shade_shift;
    let max = 1.0 + (shade_shift - 1.0) * shade_toony;
    (
        (-(min + max) * 0.5).clamp(-1.0, 1.0),
        ((2.0 - (max - min)) * 0.5).clamp(0.0, 1.0),
    )
}

/// The `VRMC_materials_mtoon` extension of a raw glTF material, as [`Toon`]
/// (missing members take the MToon 1.0 defaults; non-finite ones too).
pub(crate) fn vrm1_mtoon(raw_material: &Value) -> Option<Toon> {
    let ext = raw_material
        .get("extensions")?
        .get("VRMC_materials_mtoon")?;
    let d = Toon::default();
    let num = |k: &str, default: f32| {
        ext.get(k)
            .and_then(Value::as_f64)
            .map(|x| x as f32)
            .filter(|x| x.is_finite())
            .unwrap_or(default)
    };
    let shade_color = ext
        .get("shadeColorFactor")
        .and_then(Value::as_array)
        .and_then(|a| {
            let c: Vec<f32> = a
                .iter()
                .filter_map(Value::as_f64)
                .map(|x| x as f32)
                .collect();
            (c.len() >= 3 && c[..3].iter().all(|x| x.is_finite())).then(|| [c[0], c[1], c[2]])
        })
        .unwrap_or(d.shade_color);
    Some(Toon {
        shade_color,
        shading_shift: num("shadingShiftFactor", d.shading_shift).clamp(-1.0, 1.0),
        shading_toony: num("shadingToonyFactor", d.shading_toony).clamp(0.0, 1.0),
    })
}

/// sRGB transfer function inverse: an sRGB-encoded channel in [0, 1] to linear.
pub(crate) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Reads a number triple from `[x, y, z]` (VRM 1.0) or `{x, y, z}` (VRM 0.x).
fn vec3_of(v: &Value) -> Option<Vec3> {
    let get = |k: &str, i: usize| {
        v.get(k)
            .or_else(|| v.get(i))
            .and_then(Value::as_f64)
            .map(|x| x as f32)
    };
    let p = Vec3::new(get("x", 0)?, get("y", 1)?, get("z", 2)?);
    p.is_finite().then_some(p)
}

/// The first-person settings of a VRM file (see [`FirstPerson`]):
/// `mesh_nodes[i]` is the glTF node avatar mesh `i` came from. VRM 1.0
/// annotates nodes (`VRMC_vrm.firstPerson.meshAnnotations[].node`), VRM 0.x
/// glTF meshes (`VRM.firstPerson.meshAnnotations[].mesh`). The eye point is
/// VRM 1.0 `lookAt.offsetFromHeadBone` in the head joint's bind-pose frame,
/// or VRM 0.x `firstPersonBone` + `firstPersonBoneOffset` with z negated
/// (0.x stores Unity axes; three-vrm reads it the same way).
///
/// First-person data is optional: malformed entries become warnings naming
/// the entry and are skipped, never errors.
pub(crate) fn first_person(
    raw: &Value,
    root: &json::Root,
    mesh_nodes: &[usize],
    joint_of_node: &[Option<usize>],
    skeleton: &Skeleton,
    hints: &[(HumanBone, usize)],
    warnings: &mut Vec<Warning>,
) -> FirstPerson {
    let mut fp = FirstPerson::default();
    let Some(ext) = raw.get("extensions") else {
        return fp;
    };
    let (key, fp_json, v1) = if let Some(v) = ext.get("VRMC_vrm") {
        ("VRMC_vrm", v, true)
    } else if let Some(v) = ext.get("VRM") {
        ("VRM", v, false)
    } else {
        return fp;
    };
    let rest = skeleton.rest_world_vec();
    let annotations = fp_json
        .get("firstPerson")
        .and_then(|f| f.get("meshAnnotations"));
    if let Some(list) = annotations {
        let ctx = format!("{key}.firstPerson.meshAnnotations");
        match list.as_array() {
            None => warnings.push(Warning::new(&ctx, "is not an array; ignored")),
            Some(list) => {
                let mut flags = vec![FirstPersonFlag::Auto; mesh_nodes.len()];
                for (i, a) in list.iter().enumerate() {
                    let ctx = format!("{ctx}[{i}]");
                    let (target_key, flag_key) = if v1 {
                        ("node", "type")
                    } else {
                        ("mesh", "firstPersonFlag")
                    };
                    let target = a.get(target_key).and_then(Value::as_u64);
                    let flag = a
                        .get(flag_key)
                        .and_then(Value::as_str)
                        .and_then(FirstPersonFlag::from_vrm);
                    let (Some(target), Some(flag)) = (target, flag) else {
                        warnings.push(Warning::new(
                            &ctx,
                            format!(
                                "needs '{target_key}' (an index) and a known '{flag_key}'; ignored"
                            ),
                        ));
                        continue;
                    };
                    let mut hit = false;
                    for (m, &node) in mesh_nodes.iter().enumerate() {
                        let matches = if v1 {
                            node as u64 == target
                        } else {
                            root.nodes[node].mesh.map(|x| x.value() as u64) == Some(target)
                        };
                        if matches {
                            flags[m] = flag;
                            hit = true;
                        }
                    }
                    if !hit {
                        warnings.push(Warning::new(
                            &ctx,
                            format!(
                                "{target_key} {target} carries no mesh the avatar kept; ignored"
                            ),
                        ));
                    }
                }
                if flags.iter().any(|&f| f != FirstPersonFlag::Auto) {
                    fp.mesh_flags = flags;
                }
            }
        }
    }
    let head = hints
        .iter()
        .find(|&&(b, _)| b == HumanBone::Head)
        .map(|&(_, j)| j);
    let eye = if v1 {
        let offset = fp_json
            .get("lookAt")
            .and_then(|l| l.get("offsetFromHeadBone"));
        match (offset, head) {
            (Some(o), Some(j)) => match vec3_of(o) {
                Some(o) => Some((j, o)),
                None => {
                    warnings.push(Warning::new(
                        "VRMC_vrm.lookAt.offsetFromHeadBone",
                        "is not three finite numbers; ignored",
                    ));
                    None
                }
            },
            _ => None,
        }
    } else {
        let f = fp_json.get("firstPerson");
        let bone = f
            .and_then(|f| f.get("firstPersonBone"))
            .and_then(Value::as_u64)
            .and_then(|n| joint_of_node.get(n as usize).copied().flatten())
            .or(head);
        let offset = f
            .and_then(|f| f.get("firstPersonBoneOffset"))
            .and_then(vec3_of)
            .map(|o| Vec3::new(o.x, o.y, -o.z));
        match (bone, offset) {
            (Some(j), Some(o)) => Some((j, o)),
            _ => None,
        }
    };
    fp.eye = eye
        .filter(|&(j, _)| j < rest.len())
        .map(|(j, offset_ls)| (j, rest[j].transform_point3(offset_ls)));
    fp
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mtoon_0x_migration_keeps_the_shading_range() {
        // Defaults (shift 0, toony 0.9): 0.x range [0, 0.1]; the 1.0 range
        // [−1 + t, 1 − t] − s must be the same: t = 0.95, s = −0.05.
        let (s, t) = migrate_toon_0x(0.0, 0.9);
        assert!(
            (s + 0.05).abs() < 1e-6 && (t - 0.95).abs() < 1e-6,
            "{s} {t}"
        );
        // Toony 0: 0.x range [shift, 1]; with shift −1 that is the whole
        // −1..1 span: 1.0 shift 0, toony 0 (plain half-Lambert-like ramp).
        let (s, t) = migrate_toon_0x(-1.0, 0.0);
        assert!(s.abs() < 1e-6 && t.abs() < 1e-6, "{s} {t}");
        for (shift, toony) in [(0.3, 0.5), (-0.4, 0.8), (0.1, 0.2)] {
            let (s, t) = migrate_toon_0x(shift, toony);
            let (min, max) = (shift, 1.0 + (shift - 1.0) * toony);
            assert!(((-1.0 + t - s) - min).abs() < 1e-5 && ((1.0 - t - s) - max).abs() < 1e-5);
        }
    }

    #[test]
    fn vrm1_mtoon_reads_factors_with_defaults() {
        let m = serde_json::json!({"extensions": {"VRMC_materials_mtoon": {
            "shadeColorFactor": [0.2, 0.1, 0.3], "shadingToonyFactor": 0.5}}});
        let t = vrm1_mtoon(&m).unwrap();
        assert_eq!(t.shade_color, [0.2, 0.1, 0.3]);
        assert_eq!((t.shading_shift, t.shading_toony), (0.0, 0.5));
        assert!(vrm1_mtoon(&serde_json::json!({})).is_none());
    }

    #[test]
    fn vrm0_thumb_names_shift_one_segment() {
        // VRM 1.0 migration: 0.x thumb Proximal/Intermediate/Distal → 1.0 Metacarpal/Proximal/Distal.
        assert_eq!(
            vrm0_bone("leftThumbProximal"),
            Some(HumanBone::LeftThumbMetacarpal)
        );
        assert_eq!(
            vrm0_bone("leftThumbIntermediate"),
            Some(HumanBone::LeftThumbProximal)
        );
        assert_eq!(
            vrm0_bone("rightThumbDistal"),
            Some(HumanBone::RightThumbDistal)
        );
        assert_eq!(
            vrm0_bone("leftIndexIntermediate"),
            Some(HumanBone::LeftIndexIntermediate)
        );
        assert_eq!(vrm0_bone("hips"), Some(HumanBone::Hips));
        assert_eq!(vrm0_bone("leftThumbMetacarpal"), None);
    }

    #[test]
    fn humanoid_nodes_reads_both_layouts_and_checks_ranges() {
        let v1: Value = serde_json::json!({"extensions": {"VRMC_vrm": {"humanoid": {"humanBones": {
            "hips": {"node": 1}, "spine": {"node": 2}, "tail": {"node": 0}}}}}});
        let mut w = Vec::new();
        let h = humanoid_nodes(&v1, 3, &mut w).unwrap();
        assert_eq!(h, vec![(HumanBone::Hips, 1), (HumanBone::Spine, 2)]);
        assert_eq!(w.len(), 1, "unknown bone 'tail' warned");
        assert!(humanoid_nodes(&v1, 2, &mut w)
            .unwrap_err()
            .to_string()
            .contains("spine"));
        let v0: Value = serde_json::json!({"extensions": {"VRM": {"humanoid": {"humanBones": [
            {"bone": "leftThumbProximal", "node": 0}, {"bone": "hips", "node": 1}]}}}});
        let h = humanoid_nodes(&v0, 2, &mut Vec::new()).unwrap();
        assert_eq!(
            h,
            vec![(HumanBone::Hips, 1), (HumanBone::LeftThumbMetacarpal, 0)]
        );
        assert_eq!(vrm_format(&v0), Some(SourceFormat::Vrm0));
        assert_eq!(vrm_format(&v1), Some(SourceFormat::Vrm1));
    }

    #[test]
    fn srgb_endpoints() {
        // The transfer function maps 0 → 0, 1 → 1 and 0.5 → 0.214 (standard table value).
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-4);
    }
}

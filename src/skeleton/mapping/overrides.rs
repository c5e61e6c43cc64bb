//! User overrides of the automatic mapping, read from JSON.

use std::collections::BTreeMap;

use crate::error::{Error, Result};
use crate::skeleton::humanoid::HumanBone;

/// A user's corrections to [`super::map_humanoid`], applied after topology and
/// hints (they win over both).
///
/// JSON form: an object whose keys are VRM 1.0 human bone names
/// (`"leftUpperArm"`) and whose values are joint names (`"Bip01_L_UpperArm"`)
/// or `null` (force the bone unmapped); the optional key `"ignore"` holds an
/// array of joint names excluded from the automatic search together with
/// their whole subtrees (props, IK targets, weapons).
///
/// ```
/// # use selftouch::skeleton::mapping::MapOverrides;
/// let o = MapOverrides::from_json(r#"{"leftFoot": "Foot.L", "ignore": ["Sword"]}"#).unwrap();
/// assert_eq!(o.ignore, vec!["Sword".to_string()]);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapOverrides {
    /// Human bone → joint name (`None`: leave the bone unmapped).
    pub bones: BTreeMap<HumanBone, Option<String>>,
    /// Joint names ignored, with their subtrees.
    pub ignore: Vec<String>,
}

impl MapOverrides {
    /// Parses the JSON form described on [`MapOverrides`].
    ///
    /// Errors (kind `Parse` for bad JSON, `Invalid` otherwise) name the bad
    /// key: an unknown human bone, a value that is not a string or null, an
    /// `ignore` that is not an array of strings.
    pub fn from_json(text: &str) -> Result<Self> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Error::parse("mapping overrides", format!("not valid JSON: {e}")))?;
        let obj = value.as_object().ok_or_else(|| {
            Error::invalid(
                "mapping overrides",
                "expected a JSON object of human bone name → joint name",
            )
        })?;
        let mut out = MapOverrides::default();
        for (key, v) in obj {
            let ctx = format!("mapping overrides key '{key}'");
            if key == "ignore" {
                let arr = v
                    .as_array()
                    .ok_or_else(|| Error::invalid(&ctx, "expected an array of joint names"))?;
                for (i, item) in arr.iter().enumerate() {
                    let name = item.as_str().ok_or_else(|| {
                        Error::invalid(&ctx, format!("item {i} is not a string (joint name)"))
                    })?;
                    out.ignore.push(name.to_string());
                }
                continue;
            }
            let bone = HumanBone::from_vrm1_name(key).ok_or_else(|| {
                Error::invalid(&ctx, "not a VRM 1.0 human bone name (e.g. \"leftUpperArm\", \"hips\") nor \"ignore\"")
            })?;
            let joint = match v {
                serde_json::Value::Null => None,
                serde_json::Value::String(s) => Some(s.clone()),
                _ => {
                    return Err(Error::invalid(
                        &ctx,
                        "value must be a joint name (string) or null",
                    ))
                }
            };
            out.bones.insert(bone, joint);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ErrorKind;

    #[test]
    fn parses_bones_nulls_and_ignore() {
        let o = MapOverrides::from_json(
            r#"{"leftUpperArm": "Bip01_L_UpperArm", "jaw": null, "ignore": ["Prop"]}"#,
        )
        .unwrap();
        assert_eq!(
            o.bones[&HumanBone::LeftUpperArm].as_deref(),
            Some("Bip01_L_UpperArm")
        );
        assert_eq!(o.bones[&HumanBone::Jaw], None);
        assert_eq!(o.ignore, ["Prop"]);
    }

    #[test]
    fn rejects_bad_keys_by_name() {
        let e = MapOverrides::from_json(r#"{"leftUperArm": "x"}"#).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Invalid);
        assert!(e.to_string().contains("'leftUperArm'"), "{e}");
        let e = MapOverrides::from_json(r#"{"head": 3}"#).unwrap_err();
        assert!(e.to_string().contains("'head'"), "{e}");
        let e = MapOverrides::from_json(r#"{"ignore": "x"}"#).unwrap_err();
        assert!(e.to_string().contains("'ignore'"), "{e}");
        assert_eq!(
            MapOverrides::from_json("[1]").unwrap_err().kind,
            ErrorKind::Invalid
        );
        assert_eq!(
            MapOverrides::from_json("{").unwrap_err().kind,
            ErrorKind::Parse
        );
    }
}

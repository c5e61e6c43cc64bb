//! The calibration document: one versioned JSON format for avatars and
//! performers.
//!
//! ```json
//! { "format": "selftouch-calibration", "version": 2,
//!   "subject": "avatar" | "performer", "source": "mesh" | "anthropometric",
//!   "asset": { "name": "...", "sha256": "<64 hex>", "hash_of": "file" | "skeleton" },
//!   "joint_names": [...], "humanoid": { "<vrm bone>": "<joint name>", ... },
//!   "standing_height": 1.88, "sacrum_height": 1.0,
//!   "body": { <BodyModel fields> },
//!   "elements": [ { "id": 0, "name": "trunk_front_0a", "source": "mesh",
//!                   "radius": null, "residual": 0.004, "vertices": 1234 }, ... ],
//!   "notes": [...] }
//! ```
//! Lengths are metres. Reading ([`Calibration::from_json`]) checks the
//! format and version first (an older or newer version fails with a message
//! saying which versions this build reads), then every field, with errors
//! naming it as a path (`calibration.elements[30].radius: negative`).
//!
//! # Versions
//! - **2**: `body.skin_height` (the skin height fields of
//!   [`crate::egocentric::skin`], `26 × 15` metres; absent when the body
//!   has no mesh).
//! - **1**: no skin heights. Still read ([`OLDEST_VERSION`]): the body gets
//!   `h = 0` everywhere — exactly how version-1 calibrations solved — and a
//!   note says to recalibrate for skin-relative contacts. A version-1
//!   document carrying `body.skin_height` is refused (it cannot be one).

use sha2::{Digest, Sha256};

use super::{Calibration, FitSource, HashOf, Subject};
use crate::egocentric::layout::{self, ELEMENTS, ELEMENT_COUNT};
use crate::error::{Error, Result};
use crate::skeleton::{HumanBone, Skeleton};
use crate::surface::ElementKind;

/// The `"format"` value of a calibration document.
pub const FORMAT: &str = "selftouch-calibration";
/// The document version this build writes (and the newest it reads).
pub const VERSION: u64 = 2;
/// The oldest document version this build reads (see the module docs).
pub const OLDEST_VERSION: u64 = 1;
/// The note a version-1 document gets when read.
pub const V1_NOTE: &str = "version 1 calibration: no skin heights (h = 0, contacts relative to the coarse triangles); recalibrate the asset for skin-relative contacts";

/// SHA-256 of `bytes` as 64 lowercase hex digits (the asset key of a file).
pub fn content_hash(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// SHA-256 of a skeleton's joint names, parents and rest transforms (the
/// asset key when there is no file). Stable across runs: the text hashed is
/// one line per joint, `name\tparent\ttx ty tz\tqx qy qz qw\tsx sy sz` with
/// Rust's shortest round-trip float formatting.
pub fn skeleton_hash(skeleton: &Skeleton) -> String {
    let mut h = Sha256::new();
    for i in 0..skeleton.len() {
        let t = &skeleton.rest_local[i];
        let p = skeleton.parents[i].map_or(-1, |p| p as i64);
        let line = format!(
            "{}\t{}\t{} {} {}\t{} {} {} {}\t{} {} {}\n",
            skeleton.names[i],
            p,
            t.translation.x,
            t.translation.y,
            t.translation.z,
            t.rotation.x,
            t.rotation.y,
            t.rotation.z,
            t.rotation.w,
            t.scale.x,
            t.scale.y,
            t.scale.z
        );
        h.update(line.as_bytes());
    }
    hex(&h.finalize())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn is_hex64(s: &str) -> bool {
    s.len() == 64
        && s.bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

#[derive(serde::Serialize)]
struct Doc<'a> {
    format: &'static str,
    version: u64,
    #[serde(flatten)]
    calibration: &'a Calibration,
}

fn err(path: impl Into<String>, msg: impl Into<String>) -> Error {
    Error::invalid(path, msg)
}

impl Calibration {
    /// The document as pretty-printed JSON (see the module docs). Floats are
    /// written in shortest round-trip form, so [`Calibration::from_json`]
    /// gives back an equal value.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&Doc {
            format: FORMAT,
            version: VERSION,
            calibration: self,
        })
        .expect("a calibration always serialises (finite floats, string keys)")
    }

    /// Reads and validates a calibration document. Errors (kind `Parse` for
    /// JSON syntax, `Unsupported` for another version, `Invalid` otherwise)
    /// name the field as a path, e.g. `calibration.elements[30].radius:
    /// negative`, `calibration.version: calibration version 3 is newer than
    /// this selftouch (reads 2)`. Version 1 documents are read with no skin
    /// heights and a note ([`V1_NOTE`]; see the module docs).
    pub fn from_json(text: &str) -> Result<Calibration> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Error::parse("calibration", format!("not JSON: {e}")))?;
        let obj = v
            .as_object()
            .ok_or_else(|| err("calibration", "expected a JSON object"))?;
        match obj.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => {
                return Err(err(
                    "calibration.format",
                    format!("'{other}' is not '{FORMAT}'"),
                ))
            }
            None => {
                return Err(err(
                    "calibration.format",
                    format!("missing (expected \"{FORMAT}\")"),
                ))
            }
        }
        let version = obj.get("version").and_then(|x| x.as_u64()).ok_or_else(|| {
            err(
                "calibration.version",
                "missing or not a non-negative integer",
            )
        })?;
        if version > VERSION {
            return Err(Error::unsupported(
                "calibration.version",
                format!(
                    "calibration version {version} is newer than this selftouch (reads {VERSION})"
                ),
            ));
        }
        if version < OLDEST_VERSION {
            return Err(Error::unsupported("calibration.version", format!("calibration version {version} is older than this selftouch reads (reads {OLDEST_VERSION} to {VERSION}); recalibrate the asset")));
        }
        // Field by field, so a type error names its field.
        let field = |name: &str| {
            obj.get(name)
                .ok_or_else(|| err(format!("calibration.{name}"), "missing"))
        };
        fn typed<T: serde::de::DeserializeOwned>(path: String, v: &serde_json::Value) -> Result<T> {
            serde_json::from_value(v.clone()).map_err(|e| err(path, e.to_string()))
        }
        let elements_v = field("elements")?
            .as_array()
            .ok_or_else(|| err("calibration.elements", "expected an array"))?;
        let mut elements = Vec::with_capacity(elements_v.len());
        for (i, e) in elements_v.iter().enumerate() {
            if let Some(r) = e.get("radius").and_then(|r| r.as_f64()) {
                if r < 0.0 {
                    return Err(err(format!("calibration.elements[{i}].radius"), "negative"));
                }
            }
            elements.push(typed(format!("calibration.elements[{i}]"), e)?);
        }
        let c = Calibration {
            subject: typed("calibration.subject".into(), field("subject")?)?,
            source: typed("calibration.source".into(), field("source")?)?,
            asset: typed("calibration.asset".into(), field("asset")?)?,
            joint_names: typed("calibration.joint_names".into(), field("joint_names")?)?,
            humanoid: typed("calibration.humanoid".into(), field("humanoid")?)?,
            standing_height: typed(
                "calibration.standing_height".into(),
                field("standing_height")?,
            )?,
            sacrum_height: typed("calibration.sacrum_height".into(), field("sacrum_height")?)?,
            body: typed("calibration.body".into(), field("body")?)?,
            elements,
            notes: match obj.get("notes") {
                Some(n) => typed("calibration.notes".into(), n)?,
                None => Vec::new(),
            },
        };
        if let Some(k) = obj.keys().find(|k| !KNOWN.contains(&k.as_str())) {
            return Err(err(format!("calibration.{k}"), "unknown field"));
        }
        let mut c = c;
        if version == 1 {
            if c.body.has_skin() {
                return Err(err(
                    "calibration.body.skin_height",
                    "not part of a version 1 document",
                ));
            }
            if !c.notes.iter().any(|n| n == V1_NOTE) {
                c.notes.push(V1_NOTE.to_string());
            }
        }
        c.validate()?;
        Ok(c)
    }

    /// Checks everything [`Calibration::from_json`] checks after parsing:
    /// the asset key, names, the humanoid map against the joint names, the
    /// body model's invariants and its agreement with the map, the element
    /// reports (one per layout element, in order, radii equal to the body's).
    pub fn validate(&self) -> Result<()> {
        if !is_hex64(&self.asset.sha256) {
            return Err(err(
                "calibration.asset.sha256",
                "expected 64 lowercase hex digits",
            ));
        }
        if self.subject == Subject::Performer && self.source == FitSource::Mesh {
            return Err(err(
                "calibration.source",
                "a performer calibration cannot be fitted to a mesh",
            ));
        }
        if !(self.standing_height.is_finite() && self.standing_height > 0.0) {
            return Err(err(
                "calibration.standing_height",
                format!("{} is not a positive length", self.standing_height),
            ));
        }
        // Finite only, as `BodyModel::validate`: a rig whose declared hips
        // joint sits at the floor (vrm-addon minimal.vrm) has 0.
        if !self.sacrum_height.is_finite() {
            return Err(err("calibration.sacrum_height", "not finite"));
        }
        if self.sacrum_height != self.body.standing_sacrum_height {
            return Err(err(
                "calibration.sacrum_height",
                "differs from body.standing_sacrum_height",
            ));
        }
        let n = self.joint_names.len();
        if self.body.joint_count != n {
            return Err(err(
                "calibration.body.joint_count",
                format!("{} but there are {n} joint names", self.body.joint_count),
            ));
        }
        let mut joint_of = [None; crate::skeleton::HUMAN_BONE_COUNT];
        for (bone, joint) in &self.humanoid {
            let b = HumanBone::from_vrm1_name(bone).ok_or_else(|| {
                err(
                    format!("calibration.humanoid.{bone}"),
                    "not a VRM 1.0 humanoid bone",
                )
            })?;
            let j = self
                .joint_names
                .iter()
                .position(|x| x == joint)
                .ok_or_else(|| {
                    err(
                        format!("calibration.humanoid.{bone}"),
                        format!("joint '{joint}' is not in joint_names"),
                    )
                })?;
            joint_of[b.index()] = Some(j as u32);
        }
        self.body
            .validate()
            .map_err(|e| err("calibration.body", e.message))?;
        for (k, r) in self.body.capsule_radius.iter().enumerate() {
            if *r <= 0.0 {
                return Err(err(
                    format!("calibration.body.capsule_radius[{k}]"),
                    "not positive",
                ));
            }
        }
        if self.body.head_radius <= 0.0 {
            return Err(err("calibration.body.head_radius", "not positive"));
        }
        for (k, &id) in self.body.capsule_layout.iter().enumerate() {
            let bone = ELEMENTS[id as usize].bone.expect("capsules have a bone");
            // A digit lacking its distal bone rides on its last mapped segment.
            let ok = match (joint_of[bone.index()], bone.finger()) {
                (Some(j), _) => j == self.body.capsule_joint[k],
                (None, Some((side, digit, seg))) => (0..seg).any(|s| {
                    joint_of[HumanBone::finger_bone(side, digit, s).index()]
                        == Some(self.body.capsule_joint[k])
                }),
                (None, None) => false,
            };
            if !ok {
                return Err(err(
                    format!("calibration.body.capsule_joint[{k}]"),
                    format!("is not the joint of '{bone}' in calibration.humanoid"),
                ));
            }
        }
        if joint_of[HumanBone::Head.index()] != Some(self.body.head_joint) {
            return Err(err(
                "calibration.body.head_joint",
                "is not the joint of 'head' in calibration.humanoid",
            ));
        }
        if self.elements.len() != ELEMENT_COUNT {
            return Err(err(
                "calibration.elements",
                format!("{} entries, expected {ELEMENT_COUNT}", self.elements.len()),
            ));
        }
        for (i, e) in self.elements.iter().enumerate() {
            let path = |f: &str| format!("calibration.elements[{i}].{f}");
            if e.id as usize != i || e.name != ELEMENTS[i].name {
                return Err(err(
                    path("id"),
                    format!("expected element {i} '{}'", ELEMENTS[i].name),
                ));
            }
            let want = match ELEMENTS[i].kind {
                ElementKind::Triangle => None,
                ElementKind::Capsule => self
                    .body
                    .capsule_slot(i)
                    .map(|k| self.body.capsule_radius[k]),
                ElementKind::Sphere => Some(self.body.head_radius),
            };
            let present = ELEMENTS[i].kind != ElementKind::Capsule || want.is_some();
            if present == (e.source == FitSource::Absent) {
                return Err(err(
                    path("source"),
                    if present {
                        "absent, but the body has the element"
                    } else {
                        "the body lacks this element: expected \"absent\""
                    },
                ));
            }
            match (e.radius, want) {
                (Some(r), _) if !(r.is_finite() && r > 0.0) => {
                    return Err(err(path("radius"), "not a positive length"))
                }
                (Some(r), Some(w)) if r != w => {
                    return Err(err(
                        path("radius"),
                        format!("{r} differs from the body model's {w}"),
                    ))
                }
                (None, Some(_)) => return Err(err(path("radius"), "missing")),
                (Some(_), None) => return Err(err(path("radius"), "this element has no radius")),
                _ => {}
            }
            if let Some(r) = e.residual {
                if !(r.is_finite() && r >= 0.0) {
                    return Err(err(path("residual"), "negative or not finite"));
                }
            }
            if e.source == FitSource::Mesh && self.source != FitSource::Mesh {
                return Err(err(
                    path("source"),
                    "\"mesh\" in a calibration whose source is not \"mesh\"",
                ));
            }
        }
        let _ = layout::HEAD;
        Ok(())
    }

    /// Keys this calibration to the asset file whose bytes are `bytes`.
    pub fn key_to_file(&mut self, bytes: &[u8]) {
        self.asset.sha256 = content_hash(bytes);
        self.asset.hash_of = HashOf::File;
    }

    /// Checks that this calibration belongs to the file whose bytes are
    /// `bytes` (hash equality). Errors name both hashes.
    pub fn check_file(&self, bytes: &[u8]) -> Result<()> {
        if self.asset.hash_of != HashOf::File {
            return Err(err(
                "calibration.asset.hash_of",
                "the calibration is keyed to a skeleton, not a file",
            ));
        }
        let h = content_hash(bytes);
        if h != self.asset.sha256 {
            return Err(err(
                "calibration.asset.sha256",
                format!(
                    "{} does not match the file (sha256 {h}): the asset changed, recalibrate it",
                    self.asset.sha256
                ),
            ));
        }
        Ok(())
    }

    /// Checks that this calibration matches `skeleton` (same joint names in
    /// the same order).
    pub fn check_skeleton(&self, skeleton: &Skeleton) -> Result<()> {
        if skeleton.names != self.joint_names {
            let k = skeleton
                .names
                .iter()
                .zip(&self.joint_names)
                .position(|(a, b)| a != b)
                .unwrap_or(skeleton.len().min(self.joint_names.len()));
            return Err(err(
                format!("calibration.joint_names[{k}]"),
                "does not match the skeleton's joints",
            ));
        }
        Ok(())
    }
}

const KNOWN: [&str; 12] = [
    "format",
    "version",
    "subject",
    "source",
    "asset",
    "joint_names",
    "humanoid",
    "standing_height",
    "sacrum_height",
    "body",
    "elements",
    "notes",
];

#[cfg(test)]
mod tests {
    use super::*;

    /// FIPS 180-2 test vector: SHA-256("abc").
    #[test]
    fn content_hash_known_vector() {
        assert_eq!(
            content_hash(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert!(is_hex64(&content_hash(b"")));
        assert!(!is_hex64(
            "BA7816BF8F01CFEA414140DE5DAE2223B00361A396177A9CB410FF61F20015AD"
        ));
    }

    /// The skeleton hash changes with a name or a rest offset and not otherwise.
    #[test]
    fn skeleton_hash_tracks_names_and_rest() {
        use crate::skeleton::Transform;
        let mk = |name: &str, y: f32| {
            Skeleton::new(
                vec!["root".into(), name.into()],
                vec![None, Some(0)],
                vec![
                    Transform::IDENTITY,
                    Transform::from_translation(glam::Vec3::Y * y),
                ],
            )
            .unwrap()
        };
        let h = skeleton_hash(&mk("a", 1.0));
        assert_eq!(h, skeleton_hash(&mk("a", 1.0)));
        assert_ne!(h, skeleton_hash(&mk("b", 1.0)));
        assert_ne!(h, skeleton_hash(&mk("a", 1.0001)));
    }

    /// Version gate before anything else: a v2 document with nothing else
    /// in it still reports the version, not a missing field.
    #[test]
    fn version_checked_first() {
        let e = Calibration::from_json(r#"{"format": "selftouch-calibration", "version": 3}"#)
            .unwrap_err();
        assert_eq!(e.kind, crate::ErrorKind::Unsupported);
        assert_eq!(
            e.to_string(),
            "calibration.version: calibration version 3 is newer than this selftouch (reads 2)"
        );
        let e = Calibration::from_json(r#"{"format": "selftouch-calibration", "version": 0}"#)
            .unwrap_err();
        assert_eq!(e.kind, crate::ErrorKind::Unsupported);
        assert!(e.to_string().contains("reads 1 to 2"), "{e}");
        for v in [1, 2] {
            let e = Calibration::from_json(&format!(
                r#"{{"format": "selftouch-calibration", "version": {v}}}"#
            ))
            .unwrap_err();
            assert_eq!(e.to_string(), "calibration.elements: missing");
        }
    }
}

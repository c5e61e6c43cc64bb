//! Offline calibration (paper §3.1: "the avatar's mesh is simplified into
//! the coarse body surface"; §3.2.1): fitting a [`BodyModel`] to an avatar's
//! mesh ([`calibrate_avatar`]) or building one for a performer from the
//! skeleton and measurements ([`calibrate_performer`]), and storing either
//! as one versioned JSON document ([`Calibration`], see [`doc`]). (A take
//! without a mesh gets a generated body fitted like an avatar: that needs
//! the generator, so it lives with the builder, `crate::build::fitted`.)
//!
//! What the fit changes and how is documented in [`fit`]; the per-element
//! report ([`ElementFit`]) says for every element of the layout whether it
//! came from the mesh or from anthropometric ratios, how well it fits and
//! how many vertices it used.

pub mod distances;
pub mod doc;
pub mod fit;
mod parts;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::egocentric::BodyModel;

pub use distances::{mesh_distances, MeshDistances};
pub use doc::{content_hash, skeleton_hash, FORMAT, OLDEST_VERSION, V1_NOTE, VERSION};
pub use fit::{
    calibrate_avatar, calibrate_performer, calibration_of_body, LIMB_RADIUS_QUANTILE, MIN_VERTICES,
};

/// Whose body a calibration describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Subject {
    /// A rigged character (fitted to its mesh when it has one).
    Avatar,
    /// A captured person (skeleton + anthropometric ratios + measurements).
    Performer,
}

/// Where an element's (or the whole calibration's) geometry came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitSource {
    /// Fitted to the avatar's mesh.
    Mesh,
    /// Estimated from the skeleton and anthropometric ratios (no mesh, too
    /// few vertices, or a performer).
    Anthropometric,
    /// The element does not exist on this body (a missing digit).
    Absent,
}

/// What was hashed to key the calibration to its asset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HashOf {
    /// The asset file's bytes ([`content_hash`]).
    File,
    /// The skeleton's joint names, parents and rest transforms
    /// ([`skeleton_hash`]), when there is no file (generated avatars,
    /// performers built in memory).
    Skeleton,
}

/// The asset a calibration belongs to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AssetKey {
    /// Display name (avatar name, file stem, or `"performer"`).
    pub name: String,
    /// SHA-256, 64 lowercase hex digits.
    pub sha256: String,
    /// What `sha256` hashes.
    pub hash_of: HashOf,
}

/// The fit report of one element of the layout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ElementFit {
    /// Layout id (`0..65`, see [`crate::egocentric::layout`]).
    pub id: u8,
    /// Layout name (e.g. `"left_forearm"`).
    pub name: String,
    /// Where its geometry came from.
    pub source: FitSource,
    /// Radius for capsules and the head sphere as the body model stores it
    /// (must equal it): in the joint's frame, metres for a rig without
    /// scale (posing multiplies it by the joint's uniform scale); `None`
    /// for triangles and absent elements.
    pub radius: Option<f32>,
    /// Fit residual, metres: capsules and sphere, RMS of |distance to the
    /// axis (centre) − radius| over the vertices used; triangles, RMS
    /// distance of the three anchors and the centroid to the part's mesh.
    /// `None` when not fitted to a mesh.
    pub residual: Option<f32>,
    /// Mesh vertices the fit used (0 when not fitted to a mesh; for
    /// triangles, the vertices of the body part they were fitted to).
    pub vertices: usize,
    /// Why the element fell back or anything odd about it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// A calibrated body: the [`BodyModel`] plus what it takes to match it to
/// its asset and judge its quality. Serialised by [`Calibration::to_json`]
/// and read (validated) by [`Calibration::from_json`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Avatar or performer.
    pub subject: Subject,
    /// [`FitSource::Mesh`] when the surface was fitted to a mesh (some
    /// elements may still have fallen back, see `elements`),
    /// [`FitSource::Anthropometric`] when none of it was.
    pub source: FitSource,
    /// Which asset this is the calibration of.
    pub asset: AssetKey,
    /// The skeleton's joint names, in joint-index order (the body model's
    /// joint indices refer to this list).
    pub joint_names: Vec<String>,
    /// The humanoid map used: VRM 1.0 bone name → joint name.
    pub humanoid: BTreeMap<String, String>,
    /// Standing height, metres (mesh: vertical extent of the vertices owned
    /// by humanoid bones; otherwise estimated from the skeleton).
    pub standing_height: f32,
    /// Standing sacrum (hips joint) height above the heels, metres (equals
    /// `body.standing_sacrum_height`).
    pub sacrum_height: f32,
    /// The coarse body surface.
    pub body: BodyModel,
    /// One report per layout element, in layout order (65 entries).
    pub elements: Vec<ElementFit>,
    /// Human-readable notes (fallbacks, oddities).
    #[serde(default)]
    pub notes: Vec<String>,
}

impl Calibration {
    /// A few lines for people: element count by source, limb and finger
    /// radius ranges, the head radius, residuals (median and max over
    /// mesh-fitted elements) and which elements fell back.
    pub fn summary(&self) -> String {
        use crate::egocentric::layout::{ELEMENTS, FINGER_CAPSULE_BASE, HEAD};
        let count = |s: FitSource| self.elements.iter().filter(|e| e.source == s).count();
        let range = |ids: std::ops::Range<usize>| {
            let r: Vec<f32> = self.elements[ids].iter().filter_map(|e| e.radius).collect();
            match (
                r.iter().copied().reduce(f32::min),
                r.iter().copied().reduce(f32::max),
            ) {
                (Some(a), Some(b)) => format!("{:.1}–{:.1} mm", a * 1e3, b * 1e3),
                _ => "none".into(),
            }
        };
        let mut res: Vec<f32> = self.elements.iter().filter_map(|e| e.residual).collect();
        res.sort_by(f32::total_cmp);
        let med = res
            .get(res.len() / 2)
            .map_or("-".into(), |r| format!("{:.1} mm", r * 1e3));
        let max = res
            .last()
            .map_or("-".into(), |r| format!("{:.1} mm", r * 1e3));
        let fell_back: Vec<&str> = self
            .elements
            .iter()
            .filter(|e| e.source == FitSource::Anthropometric && self.source == FitSource::Mesh)
            .map(|e| ELEMENTS[e.id as usize].name)
            .collect();
        let mut s = format!(
            "{} ({:?}, source {:?}): {} elements ({} mesh, {} anthropometric, {} absent); height {:.3} m, sacrum {:.3} m\n",
            self.asset.name,
            self.subject,
            self.source,
            self.elements.len() - count(FitSource::Absent),
            count(FitSource::Mesh),
            count(FitSource::Anthropometric),
            count(FitSource::Absent),
            self.standing_height,
            self.sacrum_height
        );
        s += &format!(
            "  radii: limbs {}, fingers {}, head {:.1} mm\n  residuals (mesh-fitted): median {med}, max {max}\n",
            range(26..FINGER_CAPSULE_BASE),
            range(FINGER_CAPSULE_BASE..HEAD),
            self.body.head_radius * 1e3
        );
        if self.body.has_skin() {
            let (lo, hi) = self
                .body
                .skin_height
                .iter()
                .fold((0.0f32, 0.0f32), |(lo, hi), &h| (lo.min(h), hi.max(h)));
            s += &format!(
                "  skin heights over the trunk and face triangles: {:.1} to {:.1} mm\n",
                lo * 1e3,
                hi * 1e3
            );
        }
        if !fell_back.is_empty() {
            s += &format!("  fell back to anthropometric: {}\n", fell_back.join(", "));
        }
        for n in &self.notes {
            s += &format!("  note: {n}\n");
        }
        s
    }
}

//! The one builder of characters (ozz-animation's offline/runtime split):
//! what a file holds, plus an optional calibration document and mapping
//! overrides, becomes a ready [`Character`] — skeleton, humanoid map, coarse
//! body surface, rest frames — for the solver. Every driver (CLI
//! `retarget`, `bench`, `eval`, the page's session, crowd and remote view,
//! the npm package, the VMC glue) builds through here, so what a user runs
//! is what the evaluation measured.
//!
//! Rules, in order (design note: `docs/builder.md`):
//! - **Names first.** The skeleton is mapped before anything is generated or
//!   fitted; a map that fails ends the build with the mapper's error.
//! - **A document wins.** A given [`Calibration`] is checked against the
//!   skeleton (joint names, and the file's hash when known) and its body and
//!   humanoid map are used as they are.
//! - **A mesh is calibrated.** An avatar, or a performer that comes with its
//!   own rigged mesh, is fitted to that mesh ([`calibrate_avatar`]).
//! - **A bare skeleton gets a body.** A take without a mesh: the project's
//!   generated performer when the take is on its rig (same joint names and
//!   rest pose: the generated takes), else the generator's body fitted to
//!   the skeleton's bones and calibrated like an avatar ([`performer_body`]).
//!
//! Units: metres, the skeleton's own frames; nothing here runs per frame.

use std::sync::OnceLock;

use crate::avatar::Avatar;
use crate::calibrate::{calibrate_avatar, calibrate_performer, Calibration, FitSource, HashOf};
use crate::egocentric::{BodyModel, Measurements};
use crate::error::{Error, Result};
use crate::skeleton::mapping::MapOverrides;
use crate::skeleton::rest::{frames_floor_y, standing_height};
use crate::skeleton::{map_humanoid, HumanBone, HumanoidMap, Skeleton};
use crate::solve::rig::CharacterSetup;
use crate::take::Take;

pub mod fitted;
#[cfg(test)]
mod tests;

/// What a build may be given besides the file's content.
#[derive(Clone, Copy, Debug, Default)]
pub struct BuildOptions<'a> {
    /// A calibration document made earlier for this character (the page's
    /// cache, `selftouch calibrate`'s output, `--calibration`).
    pub calibration: Option<&'a Calibration>,
    /// The user's corrections to the automatic humanoid mapping (`--map`).
    pub overrides: Option<&'a MapOverrides>,
    /// SHA-256 of the file the character was read from, when known: a
    /// document keyed to another file is refused.
    pub file_sha256: Option<&'a str>,
}

/// Where a character's coarse body surface came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BodySource {
    /// A calibration document given to the build.
    Document,
    /// Fitted to the character's own mesh.
    Mesh,
    /// Fitted to the mesh of the project's generated performer, whose rig
    /// the take uses.
    GeneratedPerformer,
    /// Built from the skeleton alone (no mesh to fit).
    Skeleton,
}

/// A character ready for the solver, with the calibration it was built
/// from (to store or hand to another runtime) and how.
#[derive(Clone, Debug)]
pub struct Character {
    /// The solver's set-up.
    pub setup: CharacterSetup,
    /// The calibration document of `setup.body` (keyed to the file when
    /// [`BuildOptions::file_sha256`] was given).
    pub calibration: Calibration,
    /// Where the body came from.
    pub source: BodySource,
    /// Standing height, metres.
    pub height_m: f32,
    /// What the build decided that a user should know (fallbacks, mapping
    /// notes are in `setup.map.notes`).
    pub notes: Vec<String>,
    /// The labelled body mesh the builder made for a bare skeleton (on the
    /// skeleton's own joints; [`fitted::fitted_body`]): what
    /// the evaluation measures the input's own contacts and penetration on.
    /// `None` when the body came from elsewhere.
    pub mesh: Option<Avatar>,
}

impl Character {
    /// The character's humanoid map.
    pub fn map(&self) -> &HumanoidMap {
        &self.setup.map
    }
}

/// Builds an avatar: mapped (hints from the file, then `opts.overrides`),
/// with the document's body when one is given, else fitted to its mesh
/// (elements the mesh cannot tell fall back to anthropometric ratios, each
/// with a note).
///
/// # Errors
/// When the avatar has no skeleton, the map lacks a required bone, the
/// document belongs to another file or skeleton, or the fit fails; the
/// context names the avatar.
pub fn avatar(avatar: &Avatar, opts: &BuildOptions<'_>) -> Result<Character> {
    let ctx = |e: Error| named(&avatar.name, "avatar", e);
    if avatar.skeleton.is_empty() {
        return Err(ctx(Error::invalid(
            "skeleton",
            "the file has no skeleton to retarget onto",
        )));
    }
    let map = mapping(&avatar.skeleton, &avatar.humanoid_hints, opts).map_err(ctx)?;
    let (mut cal, source) = match opts.calibration {
        Some(doc) => (
            checked_document(doc, &avatar.skeleton, opts).map_err(ctx)?,
            BodySource::Document,
        ),
        None => (
            calibrate_avatar(avatar, &map).map_err(ctx)?,
            BodySource::Mesh,
        ),
    };
    if source == BodySource::Mesh {
        cal.asset.name = avatar.name.clone();
        if let Some(h) = opts.file_sha256 {
            cal.asset.sha256 = h.to_string();
            cal.asset.hash_of = HashOf::File;
        }
    }
    finish(avatar.skeleton.clone(), map, cal, source).map_err(ctx)
}

/// Builds the performer of a take: [`performer`] on its skeleton and hints,
/// without a mesh, standing on the floor its frames stand on
/// ([`frames_floor_y`]).
///
/// # Errors
/// As [`performer`]; the context names the take.
pub fn performer_of_take(take: &Take, opts: &BuildOptions<'_>) -> Result<Character> {
    take_performer(take, None, opts)
}

/// [`performer_of_take`] for a take that comes with a rigged model of its
/// performer (the project's `performer.glb` beside its generated takes):
/// that model's mesh calibration when it is the take's rig.
///
/// # Errors
/// As [`performer`]; the context names the take.
pub fn performer_of_take_with_mesh(take: &Take, mesh: Option<&Avatar>) -> Result<Character> {
    take_performer(take, mesh, &BuildOptions::default())
}

fn take_performer(
    take: &Take,
    mesh: Option<&Avatar>,
    opts: &BuildOptions<'_>,
) -> Result<Character> {
    let mut c = performer(&take.skeleton, &take.humanoid_hints, mesh, opts)
        .map_err(|e| named(&take.name, "take", e))?;
    stand_on_take_floor(&mut c.setup, take);
    Ok(c)
}

/// Puts a performer set-up on the floor `take`'s frames stand on (a rest
/// pose hung below the origin, as CMU-style files have, stands on its
/// frames' floor; [`frames_floor_y`]), so that every driver solving the
/// take frame by frame measures heights as the evaluation does. A take of
/// another skeleton changes nothing.
pub fn stand_on_take_floor(setup: &mut CharacterSetup, take: &Take) {
    if take.skeleton.names != setup.skeleton.names {
        return;
    }
    if let Some(y) = frames_floor_y(&take.skeleton, &setup.map, &take.frames) {
        setup.rest.set_floor_y(y);
    }
}

/// Builds a performer on `skeleton` (mapped with `hints`, then
/// `opts.overrides`): the document's body when one is given; else, when
/// `mesh` is a rigged model of the same rig (same joint names and rest pose
/// within 1 mm), its mesh calibration; else, when the skeleton is the
/// project's generated performer's, that performer's mesh calibration;
/// else a body built from the skeleton alone ([`performer_body`]).
///
/// # Errors
/// When the map lacks a required bone, the document does not fit, or no
/// body can be built on the skeleton (degenerate rest pose).
pub fn performer(
    skeleton: &Skeleton,
    hints: &[(HumanBone, usize)],
    mesh: Option<&Avatar>,
    opts: &BuildOptions<'_>,
) -> Result<Character> {
    if skeleton.is_empty() {
        return Err(Error::invalid("performer", "the take has no skeleton"));
    }
    let map = mapping(skeleton, hints, opts)?;
    if let Some(doc) = opts.calibration {
        let cal = checked_document(doc, skeleton, opts)?;
        return finish(skeleton.clone(), map, cal, BodySource::Document);
    }
    if let Some(m) = mesh {
        if let Some(remap) = same_rig(&m.skeleton, skeleton) {
            let mmap = map_humanoid(&m.skeleton, &m.humanoid_hints, opts.overrides)?;
            let cal = calibrate_avatar(m, &mmap)?;
            let cal = remapped(cal, &remap, skeleton, &map);
            return finish(skeleton.clone(), map, cal, BodySource::Mesh);
        }
    }
    if let Some(remap) = generated_performer_rig().and_then(|g| same_rig(g, skeleton)) {
        let cal = remapped(
            generated_performer_calibration()?.clone(),
            &remap,
            skeleton,
            &map,
        );
        return finish(skeleton.clone(), map, cal, BodySource::GeneratedPerformer);
    }
    let (cal, body_mesh) = performer_body(skeleton, &map)?;
    let mut c = finish(skeleton.clone(), map, cal, BodySource::Skeleton)?;
    c.mesh = body_mesh;
    Ok(c)
}

/// Builds a live performer from `skeleton` (mapped by `map`, e.g. the live
/// estimator's body) and the performer's measured `measurements` (a guided
/// calibration): the body the skeleton and measurements give.
///
/// # Errors
/// As [`calibrate_performer`].
pub fn performer_measured(
    skeleton: &Skeleton,
    map: &HumanoidMap,
    measurements: &Measurements,
) -> Result<Character> {
    let cal = calibrate_performer(skeleton, map, measurements)?;
    finish(skeleton.clone(), map.clone(), cal, BodySource::Skeleton)
}

/// Builds a character from an already made body model on `skeleton` (an
/// in-memory set-up handed over as it is, e.g. a remote performer's body
/// sent with its skeleton). The document is made on the spot
/// ([`crate::calibrate::calibration_of_body`]).
///
/// # Errors
/// When the body does not fit the skeleton or the map.
pub fn from_body(
    name: &str,
    skeleton: &Skeleton,
    map: HumanoidMap,
    body: BodyModel,
) -> Result<Character> {
    let h = standing_height(skeleton, &map);
    let cal = crate::calibrate::calibration_of_body(
        crate::calibrate::Subject::Avatar,
        name,
        skeleton,
        &map,
        &body,
        h,
    )?;
    finish(skeleton.clone(), map, cal, BodySource::Document)
}

/// A generated avatar preset (`man`, `woman`, `child`, `ogre`,
/// `performer`): the generator's avatar and its build ([`avatar`] on it:
/// its mesh calibrated, as the evaluation does with the preset's GLB).
///
/// # Errors
/// For an unknown preset (naming the known ones) or a failed build.
pub fn preset(name: &str) -> Result<(Avatar, Character)> {
    let m = crate::generate::Morphology::preset_or_error(name)?;
    let body = crate::generate::generate(&m, name)?;
    let c = avatar(&body.avatar, &BuildOptions::default())?;
    Ok((body.avatar, c))
}

/// The body of a performer known only by its skeleton: the generator's
/// parametric body fitted to its bone lengths, skinned to it and fitted like
/// an avatar ([`fitted::fitted_body`]), with its labelled mesh;
/// when that body cannot be built, the anthropometric surface scaled by the
/// segment lengths (noted), without a mesh.
///
/// # Errors
/// As [`calibrate_performer`] (both failed).
pub fn performer_body(
    skeleton: &Skeleton,
    map: &HumanoidMap,
) -> Result<(Calibration, Option<Avatar>)> {
    match fitted::fitted_body(skeleton, map) {
        Ok(pb) => {
            let mut cal = pb.calibration;
            cal.notes.extend(pb.notes);
            Ok((cal, Some(pb.avatar)))
        }
        Err(e) => {
            let mut cal = calibrate_performer(skeleton, map, &Measurements::default())?;
            cal.notes.push(format!(
                "no fitted performer body ({e}): anthropometric surface from the skeleton"
            ));
            Ok((cal, None))
        }
    }
}

fn named(name: &str, what: &str, e: Error) -> Error {
    let text = e.to_string();
    if text.starts_with(name) || text.contains(&format!("'{name}'")) {
        e
    } else {
        Error::invalid(format!("{what} '{name}'"), text)
    }
}

/// The humanoid map: a document's own map when one is given (with the
/// user's overrides checked against it), else topology and names, the
/// file's hints, then the user's overrides.
fn mapping(
    skeleton: &Skeleton,
    hints: &[(HumanBone, usize)],
    opts: &BuildOptions<'_>,
) -> Result<HumanoidMap> {
    let Some(doc) = opts.calibration else {
        return map_humanoid(skeleton, hints, opts.overrides);
    };
    let mut o = MapOverrides::default();
    for b in HumanBone::ALL {
        o.bones.insert(b, doc.humanoid.get(b.name()).cloned());
    }
    if let Some(user) = opts.overrides {
        for (b, j) in &user.bones {
            if o.bones.get(b) != Some(j) {
                return Err(Error::invalid(
                    format!("mapping overrides '{}'", b.name()),
                    "differs from the calibration document's map: recalibrate with the new mapping",
                ));
            }
        }
    }
    map_humanoid(skeleton, hints, Some(&o))
}

fn checked_document(
    doc: &Calibration,
    skeleton: &Skeleton,
    opts: &BuildOptions<'_>,
) -> Result<Calibration> {
    doc.validate()?;
    doc.check_skeleton(skeleton)?;
    if let (Some(h), HashOf::File) = (opts.file_sha256, doc.asset.hash_of) {
        if doc.asset.sha256 != h {
            return Err(Error::invalid(
                "calibration.asset.sha256",
                format!(
                    "{} is not the file's hash {h}: recalibrate",
                    doc.asset.sha256
                ),
            ));
        }
    }
    Ok(doc.clone())
}

fn finish(
    skeleton: Skeleton,
    map: HumanoidMap,
    calibration: Calibration,
    source: BodySource,
) -> Result<Character> {
    let height_m = if calibration.standing_height > 0.1 {
        calibration.standing_height
    } else {
        standing_height(&skeleton, &map).max(0.1)
    };
    let mut notes = calibration.notes.clone();
    if source != BodySource::Document
        && calibration.source == FitSource::Anthropometric
        && source == BodySource::Mesh
    {
        notes.push("no mesh follows the skeleton: body from anthropometric ratios".into());
    }
    let setup = CharacterSetup::new(skeleton, map, calibration.body.clone())?;
    Ok(Character {
        setup,
        calibration,
        source,
        height_m,
        notes,
        mesh: None,
    })
}

/// For each joint of `a`, the joint of `b` with the same name, when every
/// name is found and the rest poses agree (world positions within 1 mm).
pub fn same_rig(a: &Skeleton, b: &Skeleton) -> Option<Vec<usize>> {
    if a.len() != b.len() {
        return None;
    }
    let remap: Vec<usize> = a.names.iter().map(|n| b.find(n)).collect::<Option<_>>()?;
    let (pa, pb) = (a.rest_positions(), b.rest_positions());
    remap
        .iter()
        .enumerate()
        .all(|(i, &k)| (pa[i] - pb[k]).length() < 1e-3)
        .then_some(remap)
}

/// `cal` (made on a rig whose joint `i` is `skeleton`'s joint
/// `new_of_old[i]`) moved onto `skeleton`'s joint order and `map`.
fn remapped(
    mut cal: Calibration,
    new_of_old: &[usize],
    skeleton: &Skeleton,
    map: &HumanoidMap,
) -> Calibration {
    let m = |j: &u32| new_of_old[*j as usize] as u32;
    let b = &mut cal.body;
    b.joint_count = skeleton.len();
    b.anchor_joint = b.anchor_joint.iter().map(m).collect();
    b.capsule_joint = b.capsule_joint.iter().map(m).collect();
    b.target_joint = b.target_joint.iter().map(m).collect();
    b.head_joint = m(&b.head_joint);
    cal.joint_names = skeleton.names.clone();
    cal.humanoid = HumanBone::ALL
        .iter()
        .filter_map(|&bone| {
            map.joint(bone)
                .map(|j| (bone.name().to_string(), skeleton.names[j].clone()))
        })
        .collect();
    cal.asset.sha256 = crate::calibrate::skeleton_hash(skeleton);
    cal.asset.hash_of = HashOf::Skeleton;
    cal
}

/// The project's generated performer's rig: skeleton only (cheap: no
/// mesh), to check a take's names and rest pose before anything is
/// generated.
fn generated_performer_rig() -> Option<&'static Skeleton> {
    static CELL: OnceLock<Option<Skeleton>> = OnceLock::new();
    CELL.get_or_init(|| {
        let m = crate::generate::Morphology::preset("performer")?;
        Some(crate::generate::BodyLayout::new(&m).skeleton().0)
    })
    .as_ref()
}

/// The generated performer's mesh calibration, made once per process (the
/// generator and the fit take tens of milliseconds; every take on its rig
/// shares them).
fn generated_performer_calibration() -> Result<&'static Calibration> {
    static CELL: OnceLock<std::result::Result<Calibration, String>> = OnceLock::new();
    let made = CELL.get_or_init(|| {
        let m = crate::generate::Morphology::preset("performer")
            .ok_or_else(|| "the generator has no performer preset".to_string())?;
        let g = crate::generate::generate(&m, "performer").map_err(|e| e.to_string())?;
        let map = map_humanoid(&g.avatar.skeleton, &g.avatar.humanoid_hints, None)
            .map_err(|e| e.to_string())?;
        calibrate_avatar(&g.avatar, &map).map_err(|e| e.to_string())
    });
    made.as_ref()
        .map_err(|e| Error::invalid("generated performer", e.clone()))
}

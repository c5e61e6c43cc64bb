//! `selftouch generate`: writes the generated avatars, takes and their
//! ground truth into an assets folder, byte-for-byte reproducibly.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::generate::takes::generate_takes;
use crate::generate::{generate, Morphology, PRESETS};
use crate::io::gltf_write::{write_glb, GlbOptions};

fn write_file(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display().to_string(), &e))?;
    }
    std::fs::write(path, bytes).map_err(|e| Error::io(path.display().to_string(), &e))?;
    Ok(path.to_path_buf())
}

/// Writes into `out_dir` (created if needed):
/// - `avatars/{man,woman,child,ogre,performer}.glb`: GLB with the VRMC_vrm
///   1.0 humanoid and the per-vertex `_REGION` attribute;
/// - `takes/{name}.bvh`: the takes of [`crate::generate::takes`] on the
///   performer's skeleton (metres), and `takes/{name}.contacts.json`, their
///   ground truth (sorted keys, pretty-printed, 6-decimal floats);
/// - `README.md`: an index with heights, take lengths and contact frames.
///
/// Deterministic: no time stamps, fixed float formatting; the same crate
/// version writes the same bytes. Returns the paths written, in order.
pub fn write_assets(out_dir: &Path) -> Result<Vec<PathBuf>> {
    asset_files()?
        .into_iter()
        .map(|(rel, bytes)| write_file(&out_dir.join(rel), &bytes))
        .collect()
}

/// What [`write_assets`] writes, in memory: each file's path relative to the
/// assets folder (`/`-separated components) and its bytes, in write order.
pub fn asset_files() -> Result<Vec<(PathBuf, Vec<u8>)>> {
    let mut written: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut push = |rel: PathBuf, bytes: Vec<u8>| -> Result<PathBuf> {
        written.push((rel.clone(), bytes));
        Ok(rel)
    };
    let mut readme = String::from(
        "# selftouch generated assets\n\nWritten by `selftouch generate` (library: `selftouch::generate::write_assets`); \
         regenerate after changing the generator (a test compares these bytes).\n\n## Avatars (`avatars/`)\n\n\
         GLB files with the VRMC_vrm 1.0 humanoid (55 bones, VRM 1.0 bone names, T-pose facing +Z, left = +X) and a \
         `_REGION` vertex attribute (the `selftouch::generate::Region` code of each vertex).\n\n\
         | file | height (m) | vertices | triangles |\n|---|---|---|---|\n",
    );
    let mut performer = None;
    // The presets are independent: generated one per core, used in order.
    let bodies = super::ordered_par_map(&PRESETS, |name| -> Result<_> {
        let m = Morphology::preset(name)
            .ok_or_else(|| Error::invalid("generate", format!("unknown preset '{name}'")))?;
        let body = generate(&m, name)?;
        let glb = write_glb(&body.avatar, None, &GlbOptions::default())?;
        Ok((m, body, glb))
    });
    for (&name, made) in PRESETS.iter().zip(bodies) {
        let (m, body, glb) = made?;
        push(Path::new("avatars").join(format!("{name}.glb")), glb)?;
        let _ = writeln!(
            readme,
            "| `{name}.glb` | {:.2} | {} | {} |",
            m.height_m,
            body.mesh().positions.len(),
            body.mesh().indices.len() / 3
        );
        if name == "performer" {
            performer = Some(body);
        }
    }
    let performer = performer.ok_or_else(|| Error::invalid("generate", "no performer preset"))?;
    readme.push_str(
        "\n## Takes (`takes/`)\n\nMotions on the performer (1.72 m) at 90 Hz: rest → reach → hold → release → rest. \
         `{name}.bvh` is the motion (metres, ZXY rotations); `{name}.contacts.json` is its ground truth \
         (format `selftouch-contacts` version 1, documented in `selftouch::generate::takes`): the contacts measured on \
         the skinned performer mesh per frame (distance ≤ 3 mm). Only the scripted region pairs are measured. \
         For `walk` the \"hold\" is the walking phase (soles on the floor while planted). \
         Penetration is the deepest vertex of one region inside the other's closed shells (winding number) whose \
         closest shell point lies on the other region, over all vertices. In `interlaced_fingers` each finger passes \
         between two of the other hand's (the adjacent proximal phalanges of opposite hands are measured pairs). \
         In `arms_crossed` (right over left) the right forearm rests on the left one (a measured pair), the right palm \
         on the front of the left upper arm, the left hand tucked under the right upper arm (moved in from the front, \
         below and medial of the tuck); in no frame is a vertex of one arm more than 3 mm inside the other arm's \
         shells, nor of a forearm or hand inside the trunk's.\n\n\
         | take | kind | frames | seconds | hold frames | contact frames | contact range |\n|---|---|---|---|---|---|---|\n",
    );
    for t in generate_takes(&performer)? {
        let bvh = crate::io::bvh::write(&t.take);
        push(
            Path::new("takes").join(format!("{}.bvh", t.take.name)),
            bvh.into_bytes(),
        )?;
        let mut json = serde_json::to_string_pretty(&t.contacts)
            .map_err(|e| Error::invalid("contacts", e.to_string()))?;
        json.push('\n');
        push(
            Path::new("takes").join(format!("{}.contacts.json", t.take.name)),
            json.into_bytes(),
        )?;
        let range =
            contact_range(&t.contacts).map_or("none".to_string(), |(a, b)| format!("{a}–{b}"));
        let _ = writeln!(
            readme,
            "| `{}` | {} | {} | {:.2} | {}–{} | {} | {} |",
            t.take.name,
            t.kind.tag(),
            t.take.frames.len(),
            t.take.duration_s(),
            t.hold.0,
            t.hold.1,
            t.contact_frames,
            range
        );
    }
    push(PathBuf::from("README.md"), readme.into_bytes())?;
    Ok(written)
}

/// First and last frame with a contact in a contacts document.
pub(crate) fn contact_range(doc: &serde_json::Value) -> Option<(u64, u64)> {
    let frames = doc.get("frames")?.as_array()?;
    let with: Vec<u64> = frames
        .iter()
        .filter(|f| {
            f.get("contacts")
                .and_then(|c| c.as_array())
                .is_some_and(|c| !c.is_empty())
        })
        .filter_map(|f| f.get("frame")?.as_u64())
        .collect();
    Some((*with.first()?, *with.last()?))
}

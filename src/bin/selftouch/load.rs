//! Loading what the subcommands solve: takes, and characters through the
//! library's one builder ([`selftouch::build`]), with the user's
//! `--calibration` and `--map` files.

use std::path::{Path, PathBuf};

use selftouch::build::{self, BuildOptions, Character};
use selftouch::calibrate::{content_hash, Calibration};
use selftouch::generate::{Morphology, PRESETS};
use selftouch::skeleton::MapOverrides;
use selftouch::{Avatar, Take};

/// The default take, relative to the working directory.
pub const DEFAULT_TAKE: &str = "assets/takes/hand_on_belly.bvh";

/// Loads the first take of `path`.
pub fn load_take(path: &str) -> Result<Take, String> {
    let p = Path::new(path);
    if !p.exists() {
        let hint = if path == DEFAULT_TAKE && !Path::new("assets").is_dir() {
            " (no assets/ folder here: run `selftouch generate` or pass --take)"
        } else {
            ""
        };
        return Err(format!("take '{path}' not found{hint}"));
    }
    let mut takes =
        selftouch::io::read_takes_path(p, &Default::default()).map_err(|e| e.to_string())?;
    if takes.is_empty() {
        return Err(format!("{path}: no take in the file"));
    }
    Ok(takes.swap_remove(0))
}

/// Reads a calibration document (`--calibration`).
pub fn read_calibration(path: &str) -> Result<Calibration, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    Calibration::from_json(&text).map_err(|e| format!("{path}: {e}"))
}

/// Reads mapping overrides (`--map`).
pub fn read_overrides(path: &str) -> Result<MapOverrides, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    MapOverrides::from_json(&text).map_err(|e| format!("{path}: {e}"))
}

/// The performer of `take`, built by [`build::performer_of_take`].
pub fn performer_for(take: &Take) -> Result<Character, String> {
    build::performer_of_take(take, &BuildOptions::default()).map_err(|e| e.to_string())
}

/// An avatar by preset name or file path, built by the library's builder
/// with the optional calibration document and mapping overrides.
pub fn load_avatar(
    spec: &str,
    calibration: Option<&Calibration>,
    overrides: Option<&MapOverrides>,
) -> Result<(Avatar, Character), String> {
    if Morphology::preset(spec).is_some() && !Path::new(spec).exists() {
        if calibration.is_some() || overrides.is_some() {
            // A preset is built in memory: its calibration and map are the builder's own.
            return Err(format!(
                "avatar '{spec}' is a preset: --calibration and --map apply to avatar files"
            ));
        }
        return build::preset(spec).map_err(|e| e.to_string());
    }
    let p = PathBuf::from(spec);
    if !p.exists() {
        return Err(format!(
            "avatar '{spec}' is neither a file nor a preset ({})",
            PRESETS.join(", ")
        ));
    }
    let bytes = std::fs::read(&p).map_err(|e| format!("{spec}: {e}"))?;
    let avatar = selftouch::io::read_avatar_of_file(&bytes, &p).map_err(|e| e.to_string())?;
    let sha = content_hash(&bytes);
    let opts = BuildOptions {
        calibration,
        overrides,
        file_sha256: Some(&sha),
    };
    let c = build::avatar(&avatar, &opts).map_err(|e| format!("{spec}: {e}"))?;
    Ok((avatar, c))
}

//! `selftouch calibrate FILE [-o OUT.json] [--map MAP.json] [--distances]`
//! and `selftouch calibrate --check OUT.json [FILE] [--distances]`.

use crate::args::Args;
use selftouch::avatar::Avatar;
use selftouch::calibrate::{calibrate_avatar, mesh_distances, Calibration};
use selftouch::skeleton::{map_humanoid, MapOverrides};

/// Usage lines.
pub const USAGE: &str = "  calibrate FILE [-o OUT.json] [--map MAP.json] [--distances]\n                            fit the coarse body surface to an avatar (JSON to stdout or OUT, summary to stderr;\n                            --distances: the surface's distances to the mesh to stdout instead of the JSON)\n  calibrate --check OUT.json [FILE] [--map MAP.json] [--distances]\n                            re-read and validate a calibration (with FILE: check it is that file's;\n                            --distances: and print its distances to FILE's mesh)\n";

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), crate::args::Failure> {
    let args = Args::parse(raw, &["o", "out", "map"])?;
    args.only(&["o", "out", "map", "check", "distances"])?;
    if args.flag("check") {
        return check(&args);
    }
    let [file] = args.positional() else {
        return Err(crate::args::Failure::usage(
            "calibrate needs exactly one avatar file",
            USAGE,
        ));
    };
    let bytes = std::fs::read(file).map_err(|e| format!("{file}: {e}"))?;
    let (avatar, map) = read_mapped(&args, file, &bytes)?;
    let mut cal = calibrate_avatar(&avatar, &map).map_err(|e| format!("{file}: {e}"))?;
    cal.key_to_file(&bytes);
    if args.flag("distances") {
        eprint!("{}", cal.summary());
        let d = mesh_distances(&avatar, &map, &cal).map_err(|e| format!("{file}: {e}"))?;
        print!("{}", d.table());
        return Ok(());
    }
    let json = cal.to_json();
    match args.value(&["o", "out"]) {
        Some(out) => std::fs::write(out, json + "\n").map_err(|e| format!("{out}: {e}"))?,
        None => println!("{json}"),
    }
    eprint!("{}", cal.summary());
    Ok(())
}

/// Reads the avatar `file` (its `bytes`) and maps it (with `--map`).
fn read_mapped(
    args: &Args,
    file: &str,
    bytes: &[u8],
) -> Result<(Avatar, selftouch::skeleton::HumanoidMap), String> {
    let path = std::path::Path::new(file);
    let avatar = selftouch::io::read_avatar_of_file(bytes, path).map_err(|e| e.to_string())?;
    let overrides = match args.value(&["map"]) {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{p}: {e}"))?;
            Some(MapOverrides::from_json(&text).map_err(|e| format!("{p}: {e}"))?)
        }
        None => None,
    };
    let map = map_humanoid(&avatar.skeleton, &avatar.humanoid_hints, overrides.as_ref())
        .map_err(|e| format!("{file}: {e}"))?;
    Ok((avatar, map))
}

fn check(args: &Args) -> Result<(), crate::args::Failure> {
    let (cal_path, file) = match args.positional() {
        [c] => (c, None),
        [c, f] => (c, Some(f)),
        _ => {
            return Err(crate::args::Failure::usage(
                "calibrate --check needs the calibration and optionally the asset file",
                USAGE,
            ))
        }
    };
    let text = std::fs::read_to_string(cal_path).map_err(|e| format!("{cal_path}: {e}"))?;
    let cal = Calibration::from_json(&text).map_err(|e| format!("{cal_path}: {e}"))?;
    if let Some(f) = file {
        let bytes = std::fs::read(f).map_err(|e| format!("{f}: {e}"))?;
        cal.check_file(&bytes)
            .map_err(|e| format!("{cal_path}: {e}"))?;
        eprintln!("{cal_path}: valid, and it is the calibration of {f}");
        if args.flag("distances") {
            let (avatar, map) = read_mapped(args, f, &bytes)?;
            let d = mesh_distances(&avatar, &map, &cal).map_err(|e| format!("{cal_path}: {e}"))?;
            print!("{}", d.table());
        }
    } else {
        if args.flag("distances") {
            return Err("calibrate --check --distances needs the asset file too".into());
        }
        eprintln!("{cal_path}: valid calibration of '{}'", cal.asset.name);
    }
    eprint!("{}", cal.summary());
    Ok(())
}

//! `selftouch calibrate FILE [-o OUT.json] [--map MAP.json]` and
//! `selftouch calibrate --check OUT.json [FILE]`.

use crate::args::Args;
use selftouch::calibrate::{calibrate_avatar, Calibration};
use selftouch::skeleton::{map_humanoid, MapOverrides};

/// Usage lines.
pub const USAGE: &str = "  calibrate FILE [-o OUT.json] [--map MAP.json]\n                            fit the coarse body surface to an avatar (JSON to stdout or OUT, summary to stderr)\n  calibrate --check OUT.json [FILE]\n                            re-read and validate a calibration (with FILE: check it is that file's)\n";

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), crate::args::Failure> {
    let args = Args::parse(raw, &["o", "out", "map"])?;
    args.only(&["o", "out", "map", "check"])?;
    if args.flag("check") {
        return Ok(check(&args)?);
    }
    let [file] = args.positional() else {
        return Err(crate::args::Failure::usage(
            "calibrate needs exactly one avatar file",
            USAGE,
        ));
    };
    let path = std::path::Path::new(file);
    let bytes = std::fs::read(path).map_err(|e| format!("{file}: {e}"))?;
    let avatar = selftouch::io::read_avatar_of_file(&bytes, path).map_err(|e| e.to_string())?;
    let overrides = match args.value(&["map"]) {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{p}: {e}"))?;
            Some(MapOverrides::from_json(&text).map_err(|e| format!("{p}: {e}"))?)
        }
        None => None,
    };
    let map = map_humanoid(&avatar.skeleton, &avatar.humanoid_hints, overrides.as_ref())
        .map_err(|e| format!("{file}: {e}"))?;
    let mut cal = calibrate_avatar(&avatar, &map).map_err(|e| format!("{file}: {e}"))?;
    cal.key_to_file(&bytes);
    let json = cal.to_json();
    match args.value(&["o", "out"]) {
        Some(out) => std::fs::write(out, json + "\n").map_err(|e| format!("{out}: {e}"))?,
        None => println!("{json}"),
    }
    eprint!("{}", cal.summary());
    Ok(())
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
    } else {
        eprintln!("{cal_path}: valid calibration of '{}'", cal.asset.name);
    }
    eprint!("{}", cal.summary());
    Ok(())
}

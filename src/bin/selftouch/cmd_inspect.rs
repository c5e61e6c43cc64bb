//! `selftouch inspect FILE… [--json] [--map OVERRIDES.json]`.

use crate::args::Args;
use selftouch::skeleton::MapOverrides;

/// Usage line.
pub const USAGE: &str = "  inspect FILE… [--json] [--map MAP.json]\n                            format, bones, humanoid mapping, digits, rest pose, facing, height, frames\n";

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), crate::args::Failure> {
    let args = Args::parse(raw, &["map"])?;
    args.only(&["json", "map"])?;
    if args.positional().is_empty() {
        return Err(crate::args::Failure::usage(
            "inspect needs at least one file",
            USAGE,
        ));
    }
    let overrides = match args.value(&["map"]) {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{p}: {e}"))?;
            Some(MapOverrides::from_json(&text).map_err(|e| format!("{p}: {e}"))?)
        }
        None => None,
    };
    let mut reports = Vec::new();
    let mut failed = Vec::new();
    for file in args.positional() {
        match selftouch::inspect::inspect_path(std::path::Path::new(file), overrides.as_ref()) {
            Ok(r) => reports.push(r),
            Err(e) => failed.push(e.to_string()),
        }
    }
    if args.flag("json") {
        let v = if reports.len() == 1 && failed.is_empty() {
            serde_json::to_string_pretty(&reports[0])
        } else {
            serde_json::to_string_pretty(&reports)
        };
        println!("{}", v.map_err(|e| e.to_string())?);
    } else {
        for (i, r) in reports.iter().enumerate() {
            if i > 0 {
                println!();
            }
            print!("{}", r.to_text());
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(failed.join("\n").into())
    }
}

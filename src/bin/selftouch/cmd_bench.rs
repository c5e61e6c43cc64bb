//! `selftouch bench [--json] [--take T] [--avatars DIR|FILE…]`: per method ×
//! avatar, the median and 95th percentile solve time per frame, µs, of the
//! solver users run: characters from the library's builder (meshes
//! calibrated), live options as `eval` and `retarget` solve with.

use crate::args::{Args, Failure};
use crate::load::{load_avatar, load_take, performer_for, DEFAULT_TAKE};
use selftouch::generate::PRESETS;
use selftouch::solve::{Method, PerformerFrame, Retargeter, SolveOptions};

/// Usage line.
pub const USAGE: &str = "  bench [--json] [--take T.bvh] [--avatars DIR|FILE[,FILE…]] [--export-setups DIR]\n                            solve time per frame for each method on every avatar preset and on the avatar files\n                            given (build with --release); --export-setups writes the performer's and presets'\n                            calibrations into DIR instead (what `npm run bench:wasm` loads, to solve the same problem)\n";

fn percentile(sorted: &[f32], q: f32) -> f32 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f32 * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// Writes `take-performer.calibration.json` (the take's performer, as the
/// builder makes it) and `<preset>.calibration.json` for every preset (the
/// builder's calibration of `assets/avatars/<preset>.glb`, the file the
/// wasm bench loads), for the wasm bench to solve with the same bodies.
fn export_setups(take: &selftouch::take::Take, dir: &std::path::Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut all = vec![(
        "take-performer".to_string(),
        performer_for(take)?.calibration,
    )];
    for preset in PRESETS {
        let (_, c) = load_avatar(&format!("assets/avatars/{preset}.glb"), None, None)?;
        all.push((preset.to_string(), c.calibration));
    }
    for (name, cal) in all {
        let path = dir.join(format!("{name}.calibration.json"));
        std::fs::write(&path, cal.to_json()).map_err(|e| format!("{}: {e}", path.display()))?;
        println!("{}", path.display());
    }
    Ok(())
}

/// The avatar specs to time: every preset, then the files of `--avatars`
/// (a folder's `.glb`, `.gltf` and `.vrm` files, or a comma-separated list).
fn avatar_specs(arg: Option<&str>) -> Result<Vec<String>, String> {
    let mut specs: Vec<String> = PRESETS.iter().map(|p| p.to_string()).collect();
    let Some(arg) = arg else { return Ok(specs) };
    for part in arg.split(',').filter(|p| !p.is_empty()) {
        let p = std::path::Path::new(part);
        if p.is_dir() {
            let mut files: Vec<String> = std::fs::read_dir(p)
                .map_err(|e| format!("{part}: {e}"))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.extension().and_then(|x| x.to_str()).is_some_and(|x| {
                        matches!(x.to_ascii_lowercase().as_str(), "glb" | "gltf" | "vrm")
                    })
                })
                .map(|f| f.display().to_string())
                .collect();
            files.sort();
            specs.extend(files);
        } else {
            specs.push(part.to_string());
        }
    }
    Ok(specs)
}

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), Failure> {
    let args = Args::parse(raw, &["take", "export-setups", "avatars"])?;
    args.only(&["json", "take", "export-setups", "avatars"])?;
    let take = load_take(args.value(&["take"]).unwrap_or(DEFAULT_TAKE))?;
    if let Some(dir) = args.value(&["export-setups"]) {
        return Ok(export_setups(&take, std::path::Path::new(dir))?);
    }
    let performer = performer_for(&take)?;
    let mut records = Vec::new();
    let mut skipped = Vec::new();
    for spec in avatar_specs(args.value(&["avatars"]))? {
        // A file that cannot be built is reported and skipped, as eval does.
        let (avatar, character) = match load_avatar(&spec, None, None) {
            Ok(a) => a,
            Err(e) => {
                skipped.push(e);
                continue;
            }
        };
        for method in Method::ALL {
            let opts = SolveOptions {
                method,
                measure_time: true,
                ..SolveOptions::default()
            };
            let mut r = Retargeter::new(performer.setup.clone(), character.setup.clone(), opts)
                .map_err(|e| e.to_string())?;
            let mut frame = PerformerFrame::tracked(take.frames[0].clone(), 0.0);
            let mut times = Vec::with_capacity(take.frames.len());
            // One warm-up pass, then the measured one.
            for pass in 0..2 {
                r.reset();
                for (i, p) in take.frames.iter().enumerate() {
                    frame.pose.clone_from(p);
                    frame.time_s = i as f64 * take.frame_time_s as f64;
                    let us = r.solve(&frame).status.solve_us.unwrap_or(0.0);
                    if pass == 1 {
                        times.push(us);
                    }
                }
            }
            times.sort_by(f32::total_cmp);
            records.push(serde_json::json!({
                "method": method.name(),
                "avatar": avatar.name,
                "avatar_file": if PRESETS.contains(&spec.as_str()) { format!("preset:{spec}") } else { spec.clone() },
                "body": character.source,
                "frames": times.len(),
                "median_us": percentile(&times, 0.5),
                "p95_us": percentile(&times, 0.95),
            }));
        }
    }
    for s in &skipped {
        eprintln!("bench: skipped {s}");
    }
    if args.flag("json") {
        println!(
            "{}",
            serde_json::to_string_pretty(&records).map_err(|e| e.to_string())?
        );
    } else {
        print_table(&take, &records);
    }
    Ok(())
}

fn print_table(take: &selftouch::take::Take, records: &[serde_json::Value]) {
    println!(
        "take '{}' ({} frames){}",
        take.name,
        take.frames.len(),
        if cfg!(debug_assertions) {
            " — debug build: figures are not representative"
        } else {
            ""
        }
    );
    println!(
        "{:<12} {:<32} {:>7} {:>10} {:>10}",
        "method", "avatar", "frames", "median µs", "p95 µs"
    );
    for r in records {
        println!(
            "{:<12} {:<32} {:>7} {:>10.1} {:>10.1}",
            r["method"].as_str().unwrap_or(""),
            r["avatar"].as_str().unwrap_or(""),
            r["frames"],
            r["median_us"].as_f64().unwrap_or(0.0),
            r["p95_us"].as_f64().unwrap_or(0.0)
        );
    }
}

//! `selftouch bench [--json] [--take T]`: per method × avatar preset, the
//! median and 95th percentile solve time per frame (live options), µs.

use crate::args::Args;
use crate::cmd_retarget::{load_avatar, load_take, performer_for, DEFAULT_TAKE};
use selftouch::generate::PRESETS;
use selftouch::solve::{Method, PerformerFrame, Retargeter, SolveOptions};

/// Usage line.
pub const USAGE: &str = "  bench [--json] [--take T.bvh] [--export-setups DIR]\n                            solve time per frame for each method on every avatar preset (build with --release);\n                            --export-setups writes the performer's and presets' body models as calibration JSON\n                            into DIR instead (what `npm run bench:wasm` loads, to solve the same problem)\n";

fn percentile(sorted: &[f32], q: f32) -> f32 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f32 * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// Writes `take-performer.calibration.json` (the take's performer) and
/// `<preset>.calibration.json` for every preset: the body models the bench
/// solves with (the presets' on the joint order of their GLB in assets/),
/// for the wasm bench to load.
fn export_setups(take: &selftouch::take::Take, dir: &std::path::Path) -> Result<(), String> {
    use selftouch::calibrate::{calibration_of_body, Subject};
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let performer = performer_for(take)?;
    let mut all = vec![("take-performer".to_string(), Subject::Performer, performer)];
    for preset in PRESETS {
        // On the skeleton of assets/avatars/<preset>.glb (what the wasm
        // bench loads: the same rest pose, joints in the file's order).
        let path = format!("assets/avatars/{preset}.glb");
        let glb = selftouch::io::read_avatar_path(std::path::Path::new(&path))
            .map_err(|e| e.to_string())?;
        let body = selftouch::generate::generate(
            &selftouch::generate::Morphology::preset(preset).ok_or("preset")?,
            preset,
        )
        .map_err(|e| e.to_string())?;
        let setup = selftouch::solve::rig::CharacterSetup::from_generated_on(
            &body,
            &glb.skeleton,
            &glb.humanoid_hints,
        )
        .map_err(|e| e.to_string())?;
        all.push((preset.to_string(), Subject::Avatar, setup));
    }
    for (name, subject, s) in all {
        let h = selftouch::skeleton::rest::standing_height(&s.skeleton, &s.map);
        let cal = calibration_of_body(subject, &name, &s.skeleton, &s.map, &s.body, h)
            .map_err(|e| e.to_string())?;
        let path = dir.join(format!("{name}.calibration.json"));
        std::fs::write(&path, cal.to_json()).map_err(|e| format!("{}: {e}", path.display()))?;
        println!("{}", path.display());
    }
    Ok(())
}

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), String> {
    let args = Args::parse(raw, &["take", "export-setups"])?;
    args.only(&["json", "take", "export-setups"])?;
    let take = load_take(args.value(&["take"]).unwrap_or(DEFAULT_TAKE))?;
    if let Some(dir) = args.value(&["export-setups"]) {
        return export_setups(&take, std::path::Path::new(dir));
    }
    let mut records = Vec::new();
    for method in Method::ALL {
        for preset in PRESETS {
            let performer = performer_for(&take)?;
            let (_, setup) = load_avatar(preset)?;
            let opts = SolveOptions {
                method,
                measure_time: true,
                ..SolveOptions::default()
            };
            let mut r = Retargeter::new(performer, setup, opts).map_err(|e| e.to_string())?;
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
                "avatar": preset,
                "frames": times.len(),
                "median_us": percentile(&times, 0.5),
                "p95_us": percentile(&times, 0.95),
            }));
        }
    }
    if args.flag("json") {
        println!(
            "{}",
            serde_json::to_string_pretty(&records).map_err(|e| e.to_string())?
        );
    } else {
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
            "{:<12} {:<10} {:>7} {:>10} {:>10}",
            "method", "avatar", "frames", "median µs", "p95 µs"
        );
        for r in &records {
            println!(
                "{:<12} {:<10} {:>7} {:>10.1} {:>10.1}",
                r["method"].as_str().unwrap_or(""),
                r["avatar"].as_str().unwrap_or(""),
                r["frames"],
                r["median_us"].as_f64().unwrap_or(0.0),
                r["p95_us"].as_f64().unwrap_or(0.0)
            );
        }
    }
    Ok(())
}

//! `selftouch retarget [--take T] [--avatar A] [--calibration C] [--map M]
//! [--method M] [--offline] -o OUT`: the take solved as `eval` solves it
//! (the same builder, the same live or offline options).

use std::path::Path;

use crate::args::{Args, Failure};
use crate::load::{
    load_avatar, load_take, performer_for, read_calibration, read_overrides, DEFAULT_TAKE,
};
use selftouch::io::gltf_write::{write_glb, write_vrma, AvatarAnimation, GlbOptions};
use selftouch::solve::{Method, Retargeter, SolveOptions};
use selftouch::Take;

/// Usage line.
pub const USAGE: &str = "  retarget [--take T.bvh] [--avatar FILE|PRESET] [--calibration CAL.json] [--map MAP.json]\n           [--method egocentric|direct|scaled-ik] [--offline] -o OUT.glb|OUT.bvh|OUT.vrma\n                            retarget a take onto an avatar (defaults: assets/takes/hand_on_belly.bvh, the ogre);\n                            the avatar's body is fitted to its mesh unless --calibration gives it\n";

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), Failure> {
    let valued = ["take", "avatar", "method", "o", "out", "calibration", "map"];
    let args = Args::parse(raw, &valued)?;
    args.only(&[&valued[..], &["offline"]].concat())?;
    let out = args
        .value(&["o", "out"])
        .ok_or_else(|| Failure::usage("retarget needs -o OUT", USAGE))?;
    let ext = Path::new(out)
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !matches!(ext.as_str(), "glb" | "bvh" | "vrma") {
        return Err(Failure::usage(
            format!("output '{out}': extension must be .glb, .bvh or .vrma"),
            USAGE,
        ));
    }
    let method: Method = args
        .value(&["method"])
        .unwrap_or("egocentric")
        .parse()
        .map_err(|e: selftouch::Error| Failure::usage(e.to_string(), USAGE))?;
    let calibration = args
        .value(&["calibration"])
        .map(read_calibration)
        .transpose()?;
    let overrides = args.value(&["map"]).map(read_overrides).transpose()?;
    let take = load_take(args.value(&["take"]).unwrap_or(DEFAULT_TAKE))?;
    let performer = performer_for(&take)?.setup;
    let (avatar, character) = load_avatar(
        args.value(&["avatar"]).unwrap_or("ogre"),
        calibration.as_ref(),
        overrides.as_ref(),
    )?;
    for n in &character.notes {
        eprintln!("note: {n}");
    }
    let setup = character.setup;
    let map = setup.map.clone();
    let opts = SolveOptions {
        method,
        offline: args.flag("offline"),
        ..SolveOptions::default()
    };
    let mut r = Retargeter::new(performer, setup, opts).map_err(|e| e.to_string())?;
    let frames = r.solve_take(&take).map_err(|e| e.to_string())?;
    let name = format!("{} on {} ({})", take.name, avatar.name, method.name());
    let as_take = || Take {
        name: name.clone(),
        format: selftouch::SourceFormat::Generated,
        skeleton: avatar.skeleton.clone(),
        frame_time_s: take.frame_time_s,
        frames: frames.clone(),
        humanoid_hints: avatar.humanoid_hints.clone(),
        warnings: Vec::new(),
    };
    // The extension was checked before solving: glb, bvh or vrma.
    let bytes = match ext.as_str() {
        "bvh" => selftouch::io::bvh::write(&as_take()).into_bytes(),
        "vrma" => write_vrma(&as_take(), &map).map_err(|e| e.to_string())?,
        _ => {
            let anim = AvatarAnimation {
                name: name.clone(),
                frame_time_s: take.frame_time_s,
                frames: frames.clone(),
            };
            write_glb(&avatar, Some(&anim), &GlbOptions::default()).map_err(|e| e.to_string())?
        }
    };
    std::fs::write(out, &bytes).map_err(|e| format!("{out}: {e}"))?;
    println!(
        "{out}: {} frames of '{}' on '{}' ({}{}), {} bytes",
        frames.len(),
        take.name,
        avatar.name,
        method.name(),
        if opts.offline { ", offline" } else { "" },
        bytes.len()
    );
    Ok(())
}

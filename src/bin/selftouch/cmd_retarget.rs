//! `selftouch retarget [--take T] [--avatar A] [--method M] [--offline] -o OUT`
//! and the shared loading of takes, performers and avatars used by `bench`.

use std::path::{Path, PathBuf};

use crate::args::Args;
use selftouch::generate::{generate, Morphology, PRESETS};
use selftouch::io::gltf_write::{write_glb, write_vrma, AvatarAnimation, GlbOptions};
use selftouch::solve::rig::CharacterSetup;
use selftouch::solve::{Method, Retargeter, SolveOptions};
use selftouch::{Avatar, Take};

/// Usage line.
pub const USAGE: &str = "  retarget [--take T.bvh] [--avatar FILE|PRESET] [--method egocentric|direct|scaled-ik] [--offline] -o OUT.glb|OUT.bvh|OUT.vrma\n                            retarget a take onto an avatar (defaults: assets/takes/hand_on_belly.bvh, the ogre)\n";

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

/// The performer of `take` (see [`CharacterSetup::performer_of_take`]).
pub fn performer_for(take: &Take) -> Result<CharacterSetup, String> {
    CharacterSetup::performer_of_take(take).map_err(|e| e.to_string())
}

/// An avatar by preset name or file path: the avatar and its solver set-up.
pub fn load_avatar(spec: &str) -> Result<(Avatar, CharacterSetup), String> {
    if let Some(m) = Morphology::preset(spec) {
        let body = generate(&m, spec).map_err(|e| e.to_string())?;
        let setup = CharacterSetup::from_generated(&body).map_err(|e| e.to_string())?;
        return Ok((body.avatar, setup));
    }
    let p = PathBuf::from(spec);
    if !p.exists() {
        return Err(format!(
            "avatar '{spec}' is neither a file nor a preset ({})",
            PRESETS.join(", ")
        ));
    }
    let avatar = selftouch::io::read_avatar_path(&p).map_err(|e| e.to_string())?;
    let setup = CharacterSetup::from_avatar_anthropometric(&avatar, &Default::default())
        .map_err(|e| e.to_string())?;
    Ok((avatar, setup))
}

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), String> {
    let args = Args::parse(raw, &["take", "avatar", "method", "o", "out"])?;
    args.only(&["take", "avatar", "method", "offline", "o", "out"])?;
    let out = args
        .value(&["o", "out"])
        .ok_or_else(|| format!("retarget needs -o OUT\n{USAGE}"))?;
    let method: Method = args
        .value(&["method"])
        .unwrap_or("egocentric")
        .parse()
        .map_err(|e: selftouch::Error| e.to_string())?;
    let take = load_take(args.value(&["take"]).unwrap_or(DEFAULT_TAKE))?;
    let performer = performer_for(&take)?;
    let (avatar, setup) = load_avatar(args.value(&["avatar"]).unwrap_or("ogre"))?;
    let map = setup.map.clone();
    let opts = SolveOptions {
        method,
        offline: args.flag("offline"),
        ..SolveOptions::default()
    };
    let mut r = Retargeter::new(performer, setup, opts).map_err(|e| e.to_string())?;
    let frames = r.solve_take(&take).map_err(|e| e.to_string())?;
    let ext = Path::new(out)
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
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
    let bytes = match ext.as_str() {
        "glb" => {
            let anim = AvatarAnimation {
                name: name.clone(),
                frame_time_s: take.frame_time_s,
                frames: frames.clone(),
            };
            write_glb(&avatar, Some(&anim), &GlbOptions::default()).map_err(|e| e.to_string())?
        }
        "bvh" => selftouch::io::bvh::write(&as_take()).into_bytes(),
        "vrma" => write_vrma(&as_take(), &map).map_err(|e| e.to_string())?,
        _ => {
            return Err(format!(
                "output '{out}': extension must be .glb, .bvh or .vrma"
            ))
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

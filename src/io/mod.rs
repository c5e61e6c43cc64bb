//! File formats: readers and writers for BVH, glTF / GLB / VRM and VRM
//! Animation, and [`read_avatar_path`] / [`read_takes_path`] /
//! [`read_avatar_bytes`] / [`read_takes_bytes`], which pick the reader from
//! the file's content (magic bytes, JSON keys), not from its extension.

pub mod bvh;
pub mod gltf;
pub mod gltf_write;

use std::path::Path;

use crate::error::{Error, Result};
use crate::{Avatar, SourceFormat, Take};

/// What a file holds, decided from its bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// A BVH take.
    Bvh,
    /// A glTF-family file (glTF, GLB, VRM 0.x / 1.0, VRMA) of the given format.
    Gltf(SourceFormat),
}

/// Decides the kind of `bytes`; `context` (usually the file name) names the
/// file in the error.
pub fn detect(bytes: &[u8], context: &str) -> Result<FileKind> {
    if let Some(f) = gltf::detect_format(bytes) {
        // Other JSON (hand-pose data, input profiles) is not glTF: glTF JSON
        // always has an `asset` object.
        let is_json_without_asset = f == SourceFormat::Gltf
            && serde_json::from_slice::<serde_json::Value>(bytes)
                .is_ok_and(|v| v.get("asset").is_none());
        if is_json_without_asset {
            return Err(Error::unsupported(
                context,
                "a JSON file that is not glTF (it has no 'asset' object); selftouch reads BVH, glTF, GLB, VRM and VRMA files",
            ));
        }
        return Ok(FileKind::Gltf(f));
    }
    if bytes.starts_with(b"glTF") {
        // The GLB magic on a file the container check refused (truncated,
        // bad chunk): a damaged GLB — let the reader say what is wrong with
        // it rather than "not a GLB".
        return Ok(FileKind::Gltf(SourceFormat::Glb));
    }
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(256)]).to_string();
    let head = head.trim_start_matches('\u{feff}').trim_start();
    if head.len() >= 9 && head[..9].eq_ignore_ascii_case("HIERARCHY") {
        return Ok(FileKind::Bvh);
    }
    if bytes.is_empty() {
        return Err(Error::parse(context, "the file is empty"));
    }
    Err(Error::unsupported(
        context,
        "not a BVH, glTF, GLB, VRM or VRMA file (expected 'HIERARCHY', the GLB magic 'glTF', or glTF JSON with an 'asset' object)",
    ))
}

/// Reads an avatar (glTF, GLB, VRM) from bytes. `name` (the file name) is
/// the avatar's name when the file has none, and every error names it;
/// `base_dir` resolves external buffers of a `.gltf`.
pub fn read_avatar_bytes(bytes: &[u8], base_dir: Option<&Path>, name: &str) -> Result<Avatar> {
    read_avatar_unnamed(bytes, base_dir, name).map_err(|e| e.in_file(name))
}

/// [`read_avatar_bytes`] without naming the file in the error (the callers do).
fn read_avatar_unnamed(bytes: &[u8], base_dir: Option<&Path>, name: &str) -> Result<Avatar> {
    match detect(bytes, name)? {
        FileKind::Gltf(SourceFormat::Vrma) => Err(Error::invalid(
            name,
            "this is a VRM Animation (.vrma), a take, not an avatar",
        )),
        FileKind::Gltf(_) => gltf::read_avatar(bytes, base_dir, name),
        FileKind::Bvh => Err(Error::invalid(
            name,
            "this is a BVH take, not an avatar (avatars are glTF, GLB or VRM)",
        )),
    }
}

/// The first take of a file's bytes (BVH, glTF/GLB/VRM animation, VRMA;
/// format detected), or an error naming `name` when the file holds none.
pub fn first_take_of_bytes(bytes: &[u8], name: &str) -> Result<Take> {
    let options = bvh::BvhOptions::default();
    let mut takes = read_takes_bytes(bytes, None, name, &options)?;
    if takes.is_empty() {
        return Err(Error::invalid(name, "the file holds no take"));
    }
    Ok(takes.swap_remove(0))
}

/// Reads the takes of a file: a BVH gives one, a VRMA one, a glTF / GLB / VRM
/// one per animation (an error if it has none). Every error names `name`.
/// A partial-body take is completed at rest ([`Take::complete_partial_body`]).
pub fn read_takes_bytes(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    bvh_options: &bvh::BvhOptions,
) -> Result<Vec<Take>> {
    read_takes_unnamed(bytes, base_dir, name, bvh_options).map_err(|e| e.in_file(name))
}

/// [`read_takes_bytes`] without naming the file in the error. A
/// partial-body take (upper body, legs only) is completed at rest, so that
/// every consumer retargets what it carries and holds the rest.
fn read_takes_unnamed(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    bvh_options: &bvh::BvhOptions,
) -> Result<Vec<Take>> {
    let mut takes = read_takes_as_stored(bytes, base_dir, name, bvh_options)?;
    for t in &mut takes {
        t.complete_partial_body()?;
    }
    Ok(takes)
}

/// The takes as the file stores them (no completion).
fn read_takes_as_stored(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    bvh_options: &bvh::BvhOptions,
) -> Result<Vec<Take>> {
    match detect(bytes, name)? {
        FileKind::Bvh => {
            let mut opts = bvh_options.clone();
            if opts.name.is_empty() || opts.name == bvh::BvhOptions::default().name {
                opts.name = name.to_string();
            }
            Ok(vec![bvh::parse_bytes(bytes, &opts)?])
        }
        FileKind::Gltf(_) => {
            let takes = gltf::read_take(bytes, base_dir, name)?;
            if takes.is_empty() {
                return Err(Error::invalid(
                    name,
                    "the file has no animation to use as a take",
                ));
            }
            Ok(takes)
        }
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path.display().to_string(), &e))
}

fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into())
}

/// Reads an avatar file; errors name the path.
pub fn read_avatar_path(path: &Path) -> Result<Avatar> {
    read_avatar_of_file(&read_file(path)?, path)
}

/// Reads an avatar already in memory as `bytes`, read from `path` (which
/// names the errors, gives the avatar its name and resolves a `.gltf`'s
/// external buffers).
pub fn read_avatar_of_file(bytes: &[u8], path: &Path) -> Result<Avatar> {
    read_avatar_unnamed(bytes, path.parent(), &file_stem(path))
        .map_err(|e| e.in_file(&path.display().to_string()))
}

/// Reads the takes of a file; errors name the path.
pub fn read_takes_path(path: &Path, bvh_options: &bvh::BvhOptions) -> Result<Vec<Take>> {
    read_takes_of_file(&read_file(path)?, path, bvh_options)
}

/// Reads the takes of a file already in memory as `bytes`, read from `path`
/// (which names the errors, gives the take its name and resolves a `.gltf`'s
/// external buffers).
pub fn read_takes_of_file(
    bytes: &[u8],
    path: &Path,
    bvh_options: &bvh::BvhOptions,
) -> Result<Vec<Take>> {
    read_takes_unnamed(bytes, path.parent(), &file_stem(path), bvh_options)
        .map_err(|e| e.in_file(&path.display().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_take_of_garbage_is_an_error_not_a_panic() {
        assert!(first_take_of_bytes(b"not a take", "x.bvh").is_err());
        assert!(first_take_of_bytes(b"", "x.glb").is_err());
    }

    #[test]
    fn a_damaged_glb_is_reported_as_damaged_not_as_unknown() {
        // The GLB magic, a declared length far beyond the bytes given.
        let mut bytes = b"glTF".to_vec();
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend_from_slice(&100_000u32.to_le_bytes());
        bytes.extend_from_slice(&[0; 20]);
        let e = read_avatar_bytes(&bytes, None, "cut.glb")
            .unwrap_err()
            .to_string();
        assert!(e.contains("declared length"), "{e}");
        assert!(!e.contains("not a BVH"), "{e}");
        let e = read_avatar_bytes(b"glTF\x02", None, "tiny.glb")
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated header"), "{e}");
        assert!(e.starts_with("tiny.glb: GLB header"), "{e}");
        // The page's malformed upload: the reader's error names the file once.
        let e = read_avatar_bytes(
            b"glTF\x02\x00\x00\x00 this is not a GLB",
            None,
            "broken.glb",
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e.matches("broken.glb").count(), 1, "{e}");
        let e = read_takes_bytes(b"hello", None, "notes.txt", &Default::default())
            .unwrap_err()
            .to_string();
        assert_eq!(e.matches("notes.txt").count(), 1, "{e}");
    }

    #[test]
    fn detect_names_what_it_expected() {
        assert_eq!(detect(b"HIERARCHY\nROOT Hips", "x").unwrap(), FileKind::Bvh);
        assert_eq!(
            detect(b"\xef\xbb\xbf  hierarchy", "x").unwrap(),
            FileKind::Bvh
        );
        let e = detect(b"PK\x03\x04 zip", "avatar.zip").unwrap_err();
        assert!(e.to_string().starts_with("avatar.zip: not a BVH"), "{e}");
        assert!(detect(b"", "empty.glb")
            .unwrap_err()
            .to_string()
            .contains("empty"));
    }

    #[test]
    fn wrong_kind_is_named() {
        let e = read_avatar_bytes(b"HIERARCHY\n", None, "walk").unwrap_err();
        assert!(e.to_string().contains("BVH take, not an avatar"), "{e}");
    }
}

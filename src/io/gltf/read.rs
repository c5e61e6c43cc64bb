//! The container layer: GLB chunks, the JSON document, buffer resolution
//! (GLB binary chunk, `data:` base64 URIs, files beside the document) and a
//! bounds-checked accessor decoder.
//!
//! The `gltf` crate's own accessor reader is not used: it indexes slices and
//! subtracts counts without checks (a zero `count` or a stride smaller than
//! an element panics in debug builds), so every byte range here is computed
//! with checked arithmetic and every failure names the accessor.

use std::path::Path;

use ::gltf::json;
use base64::Engine as _;

use crate::error::{Error, Result, Warning};

/// Largest number of values (elements × components) accepted for one
/// accessor (16 Mi, e.g. 5.5 M vec3 positions): far above any avatar, small
/// enough that a corrupt count cannot exhaust memory.
pub(crate) const MAX_ACCESSOR_VALUES: u64 = 1 << 24;

/// The JSON and binary chunk of a file: GLB is split, anything else is JSON.
pub(crate) struct Container<'a> {
    /// The JSON text.
    pub json: &'a [u8],
    /// The GLB `BIN` chunk, if any.
    pub bin: Option<&'a [u8]>,
    /// Whether the bytes were GLB.
    pub is_glb: bool,
}

fn le_u32(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// Splits GLB bytes (magic `glTF`, version 2, a JSON chunk then an optional
/// BIN chunk) or passes JSON through. Errors name the GLB header or chunk.
pub(crate) fn split_container(bytes: &[u8]) -> Result<Container<'_>> {
    if !bytes.starts_with(b"glTF") {
        return Ok(Container {
            json: bytes,
            bin: None,
            is_glb: false,
        });
    }
    let ctx = "GLB header";
    let version = le_u32(bytes, 4)
        .ok_or_else(|| Error::parse(ctx, "truncated header (fewer than 12 bytes)"))?;
    if version != 2 {
        return Err(Error::unsupported(
            ctx,
            format!("GLB version {version}; only version 2 is supported"),
        ));
    }
    let total = le_u32(bytes, 8)
        .ok_or_else(|| Error::parse(ctx, "truncated header (fewer than 12 bytes)"))?
        as usize;
    if total < 12 || total > bytes.len() {
        return Err(Error::parse(
            ctx,
            format!(
                "declared length {total} bytes but the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    let data = &bytes[..total];
    let mut at = 12usize;
    let mut json_chunk = None;
    let mut bin = None;
    let mut chunk_index = 0;
    while at < data.len() {
        let ctx = format!("GLB chunk {chunk_index}");
        let len =
            le_u32(data, at).ok_or_else(|| Error::parse(&ctx, "truncated chunk header"))? as usize;
        let ty =
            le_u32(data, at + 4).ok_or_else(|| Error::parse(&ctx, "truncated chunk header"))?;
        let start = at + 8;
        let end = start
            .checked_add(len)
            .filter(|&e| e <= data.len())
            .ok_or_else(|| {
                Error::parse(
                    &ctx,
                    format!(
                        "chunk of {len} bytes runs past the end of the file ({} bytes)",
                        data.len()
                    ),
                )
            })?;
        let body = &data[start..end];
        match (chunk_index, ty) {
            (0, 0x4E4F_534A) => json_chunk = Some(body),
            (0, _) => return Err(Error::parse(&ctx, "the first chunk is not a JSON chunk")),
            (1, 0x004E_4942) => bin = Some(body),
            _ => {} // Unknown chunks are skipped, as the GLB spec asks.
        }
        chunk_index += 1;
        // Chunks are 4-byte aligned; a writer may omit final padding.
        at = end.checked_add(3).map_or(usize::MAX, |e| e & !3);
    }
    let json = json_chunk.ok_or_else(|| Error::parse("GLB", "no JSON chunk"))?;
    Ok(Container {
        json,
        bin,
        is_glb: true,
    })
}

/// Decodes `data:[mime][;base64],payload` URIs.
pub(crate) fn decode_data_uri(uri: &str) -> Option<std::result::Result<(String, Vec<u8>), String>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((header, payload)) = rest.split_once(',') else {
        return Some(Err("data URI has no ',' separator".into()));
    };
    let Some(mime) = header.strip_suffix(";base64") else {
        return Some(Err("data URI is not base64-encoded".into()));
    };
    Some(
        base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map(|b| (mime.to_string(), b))
            .map_err(|e| format!("bad base64 payload: {e}")),
    )
}

/// Percent-decodes a relative URI (`%20` → space).
#[cfg_attr(target_arch = "wasm32", allow(dead_code))]
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Ok(v) =
                u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("zz"), 16)
            {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Reads bytes named by a URI: a data URI, or a relative path under `base_dir`.
/// `what` names the referring object for errors (e.g. `glTF buffer 0`).
pub(crate) fn read_uri(
    uri: &str,
    base_dir: Option<&Path>,
    what: &str,
) -> Result<(Option<String>, Vec<u8>)> {
    if let Some(decoded) = decode_data_uri(uri) {
        let (mime, bytes) = decoded.map_err(|m| Error::parse(what, m))?;
        return Ok((Some(mime).filter(|m| !m.is_empty()), bytes));
    }
    if uri.contains("://") {
        return Err(Error::unsupported(
            what,
            format!("URI '{uri}' is not a relative file or a data URI"),
        ));
    }
    let Some(dir) = base_dir else {
        return Err(Error::invalid(
            what,
            format!("refers to the external file '{uri}' but no base directory was given"),
        ));
    };
    // wasm32 has no file system: only GLB and data-URI buffers (keeps the
    // std::fs error machinery out of the wasm builds).
    #[cfg(target_arch = "wasm32")]
    {
        let _ = dir;
        Err(Error::unsupported(
            what,
            format!("refers to the external file '{uri}'; in the browser only GLB and data-URI buffers are read"),
        ))
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let path = dir.join(percent_decode(uri));
        let bytes = std::fs::read(&path)
            .map_err(|e| Error::io(format!("{what} ({})", path.display()), &e))?;
        Ok((None, bytes))
    }
}

/// Every buffer of the document, resolved to bytes (at least `byteLength` long).
pub(crate) fn resolve_buffers(
    root: &json::Root,
    bin: Option<&[u8]>,
    base_dir: Option<&Path>,
) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::with_capacity(root.buffers.len());
    for (i, b) in root.buffers.iter().enumerate() {
        let what = format!("glTF buffer {i}");
        let bytes = match &b.uri {
            None => match bin {
                Some(bin) => bin.to_vec(),
                None => {
                    return Err(Error::invalid(
                        &what,
                        "has no URI and the file has no GLB binary chunk",
                    ))
                }
            },
            Some(uri) => read_uri(uri, base_dir, &what)?.1,
        };
        let declared = b.byte_length.0;
        if (bytes.len() as u64) < declared {
            return Err(Error::parse(
                &what,
                format!(
                    "declares {declared} bytes but only {} are present",
                    bytes.len()
                ),
            ));
        }
        out.push(bytes);
    }
    Ok(out)
}

/// The bytes of buffer view `view`, range-checked.
pub(crate) fn view_bytes<'b>(
    root: &json::Root,
    buffers: &'b [Vec<u8>],
    view: usize,
) -> Result<&'b [u8]> {
    let what = format!("glTF bufferView {view}");
    let v = root
        .buffer_views
        .get(view)
        .ok_or_else(|| Error::invalid(&what, "does not exist"))?;
    let buf = buffers.get(v.buffer.value()).ok_or_else(|| {
        Error::invalid(
            &what,
            format!("refers to missing buffer {}", v.buffer.value()),
        )
    })?;
    let start = v.byte_offset.map_or(0, |o| o.0);
    let end = start.checked_add(v.byte_length.0);
    match end {
        Some(end) if end <= buf.len() as u64 => Ok(&buf[start as usize..end as usize]),
        _ => Err(Error::parse(
            &what,
            format!(
                "bytes {start}+{} run past the end of buffer {} ({} bytes)",
                v.byte_length.0,
                v.buffer.value(),
                buf.len()
            ),
        )),
    }
}

/// Decoded accessor data: `count × components` values, row by row.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AccessorData<T> {
    /// Components per element (1 for SCALAR … 16 for MAT4).
    pub components: usize,
    /// The values, `count * components` of them.
    pub values: Vec<T>,
}

impl<T: Copy> AccessorData<T> {
    /// Number of elements.
    pub fn count(&self) -> usize {
        self.values.len().checked_div(self.components).unwrap_or(0)
    }
    /// Element `i` as a slice of `components` values.
    pub fn get(&self, i: usize) -> &[T] {
        &self.values[i * self.components..(i + 1) * self.components]
    }
}

fn component_size(c: json::accessor::ComponentType) -> usize {
    use json::accessor::ComponentType::*;
    match c {
        I8 | U8 => 1,
        I16 | U16 => 2,
        U32 | F32 => 4,
    }
}

/// One component at `b[0..size]`, as f64 (normalised per the glTF spec when asked).
fn component(c: json::accessor::ComponentType, normalized: bool, b: &[u8]) -> f64 {
    use json::accessor::ComponentType::*;
    match c {
        I8 => {
            let v = b[0] as i8 as f64;
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        U8 => {
            let v = b[0] as f64;
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        I16 => {
            let v = i16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        U16 => {
            let v = u16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    }
}

/// Reads `count` elements of `elem_size` bytes at `offset` with `stride` from
/// `data`, decoding `components` components each into `out`.
#[allow(clippy::too_many_arguments)]
fn decode_strided(
    data: &[u8],
    offset: u64,
    stride: u64,
    count: u64,
    components: usize,
    ct: json::accessor::ComponentType,
    normalized: bool,
    what: &str,
    out: &mut Vec<f64>,
) -> Result<()> {
    let cs = component_size(ct);
    let elem = (cs * components) as u64;
    if count == 0 {
        return Ok(());
    }
    let last = stride
        .checked_mul(count - 1)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(elem));
    match last {
        Some(end) if end <= data.len() as u64 => {}
        _ => {
            return Err(Error::parse(
                what,
                format!("{count} elements of {elem} bytes (stride {stride}, offset {offset}) run past the end of its buffer view ({} bytes)", data.len()),
            ))
        }
    }
    out.reserve(count as usize * components);
    for i in 0..count as usize {
        let base = offset as usize + i * stride as usize;
        for c in 0..components {
            let at = base + c * cs;
            out.push(component(ct, normalized, &data[at..at + cs]));
        }
    }
    Ok(())
}

/// Decodes accessor `index` as f64 values (normalised integers mapped to
/// [0, 1] or [−1, 1] per the glTF spec, other integers as their value),
/// including sparse substitution. `want` lists acceptable component counts.
pub(crate) fn read_accessor(
    root: &json::Root,
    buffers: &[Vec<u8>],
    index: usize,
    want: &[usize],
) -> Result<AccessorData<f64>> {
    let what = format!("glTF accessor {index}");
    let a = root
        .accessors
        .get(index)
        .ok_or_else(|| Error::invalid(&what, "does not exist"))?;
    let ct = match a.component_type {
        json::validation::Checked::Valid(json::accessor::GenericComponentType(c)) => c,
        _ => return Err(Error::parse(&what, "invalid componentType")),
    };
    let ty = match a.type_ {
        json::validation::Checked::Valid(t) => t,
        _ => return Err(Error::parse(&what, "invalid type")),
    };
    let components = ty.multiplicity();
    if !want.contains(&components) {
        return Err(Error::invalid(
            &what,
            format!("has {components} components per element; expected {want:?}"),
        ));
    }
    let count = a.count.0;
    if count.saturating_mul(components as u64) > MAX_ACCESSOR_VALUES {
        return Err(Error::invalid(
            &what,
            format!("count {count} exceeds the limit of {MAX_ACCESSOR_VALUES} values"),
        ));
    }
    let cs = component_size(ct);
    if matches!(ty, json::accessor::Type::Mat2 | json::accessor::Type::Mat3) && cs < 4 {
        return Err(Error::unsupported(
            &what,
            "matrices of 1- or 2-byte components (column padding) are not supported",
        ));
    }
    let elem = (cs * components) as u64;
    let mut values = Vec::new();
    match a.buffer_view {
        Some(v) => {
            let data = view_bytes(root, buffers, v.value())
                .map_err(|e| Error::new(e.kind, format!("{what}: {}", e.context), e.message))?;
            let view = &root.buffer_views[v.value()];
            let stride = view.byte_stride.map_or(elem, |s| s.0 as u64);
            if stride < elem {
                return Err(Error::parse(
                    &what,
                    format!("byteStride {stride} is smaller than an element ({elem} bytes)"),
                ));
            }
            let offset = a.byte_offset.map_or(0, |o| o.0);
            decode_strided(
                data,
                offset,
                stride,
                count,
                components,
                ct,
                a.normalized,
                &what,
                &mut values,
            )?;
        }
        None => values.resize(count as usize * components, 0.0),
    }
    if let Some(sparse) = &a.sparse {
        let n = sparse.count.0;
        if n > count {
            return Err(Error::invalid(
                &what,
                format!("sparse count {n} exceeds the accessor count {count}"),
            ));
        }
        let ict = match sparse.indices.component_type {
            json::validation::Checked::Valid(json::accessor::IndexComponentType(c)) => c,
            _ => return Err(Error::parse(&what, "invalid sparse index componentType")),
        };
        let idata = view_bytes(root, buffers, sparse.indices.buffer_view.value())?;
        let mut idx = Vec::new();
        let isz = component_size(ict) as u64;
        decode_strided(
            idata,
            sparse.indices.byte_offset.0,
            isz,
            n,
            1,
            ict,
            false,
            &format!("{what} sparse indices"),
            &mut idx,
        )?;
        let vdata = view_bytes(root, buffers, sparse.values.buffer_view.value())?;
        let mut vals = Vec::new();
        decode_strided(
            vdata,
            sparse.values.byte_offset.0,
            elem,
            n,
            components,
            ct,
            a.normalized,
            &format!("{what} sparse values"),
            &mut vals,
        )?;
        for (k, &i) in idx.iter().enumerate() {
            let i = i as u64;
            if i >= count {
                return Err(Error::invalid(
                    &what,
                    format!("sparse index {i} is out of range (count {count})"),
                ));
            }
            let i = i as usize;
            values[i * components..(i + 1) * components]
                .copy_from_slice(&vals[k * components..(k + 1) * components]);
        }
    }
    Ok(AccessorData { components, values })
}

/// As [`read_accessor`], converted to f32; errors if any value is not finite.
pub(crate) fn read_f32(
    root: &json::Root,
    buffers: &[Vec<u8>],
    index: usize,
    want: &[usize],
) -> Result<AccessorData<f32>> {
    let d = read_accessor(root, buffers, index, want)?;
    let mut values = Vec::with_capacity(d.values.len());
    for (k, &v) in d.values.iter().enumerate() {
        let f = v as f32;
        if !f.is_finite() {
            return Err(Error::invalid(
                format!("glTF accessor {index}"),
                format!(
                    "element {} holds a non-finite value",
                    k / d.components.max(1)
                ),
            ));
        }
        values.push(f);
    }
    Ok(AccessorData {
        components: d.components,
        values,
    })
}

/// As [`read_accessor`], keeping non-finite values (skin weights are repaired later).
pub(crate) fn read_f32_lossy(
    root: &json::Root,
    buffers: &[Vec<u8>],
    index: usize,
    want: &[usize],
) -> Result<AccessorData<f32>> {
    let d = read_accessor(root, buffers, index, want)?;
    Ok(AccessorData {
        components: d.components,
        values: d.values.iter().map(|&v| v as f32).collect(),
    })
}

/// Reads an integer accessor (indices, joints); errors on float or
/// normalised data.
pub(crate) fn read_u32(
    root: &json::Root,
    buffers: &[Vec<u8>],
    index: usize,
    want: &[usize],
) -> Result<AccessorData<u32>> {
    let what = format!("glTF accessor {index}");
    let a = root
        .accessors
        .get(index)
        .ok_or_else(|| Error::invalid(&what, "does not exist"))?;
    match a.component_type {
        json::validation::Checked::Valid(json::accessor::GenericComponentType(
            json::accessor::ComponentType::F32,
        )) => {
            return Err(Error::invalid(
                &what,
                "holds floats where integers are required",
            ))
        }
        _ if a.normalized => {
            return Err(Error::invalid(
                &what,
                "is normalised where plain integers are required",
            ))
        }
        _ => {}
    }
    let d = read_accessor(root, buffers, index, want)?;
    Ok(AccessorData {
        components: d.components,
        values: d.values.iter().map(|&v| v as u32).collect(),
    })
}

/// The encoded images of the document, one per glTF image (same indices).
/// An image that cannot be resolved becomes empty bytes plus a warning.
pub(crate) fn read_images(
    root: &json::Root,
    buffers: &[Vec<u8>],
    base_dir: Option<&Path>,
    warnings: &mut Vec<Warning>,
) -> Vec<crate::avatar::Image> {
    let mut out = Vec::with_capacity(root.images.len());
    for (i, img) in root.images.iter().enumerate() {
        let what = format!("glTF image {i}");
        let declared = img.mime_type.as_ref().map(|m| m.0.clone());
        let got = match (&img.buffer_view, &img.uri) {
            (Some(v), _) => view_bytes(root, buffers, v.value()).map(|b| (None, b.to_vec())),
            (None, Some(uri)) => read_uri(uri, base_dir, &what),
            (None, None) => Err(Error::invalid(&what, "has neither a bufferView nor a URI")),
        };
        let (mime, bytes) = match got {
            Ok((m, b)) => (declared.or(m), b),
            Err(e) => {
                warnings.push(Warning::new(
                    &what,
                    format!("not loaded ({e}); kept as an empty image"),
                ));
                (declared, Vec::new())
            }
        };
        let mime = mime.unwrap_or_else(|| sniff_mime(&bytes).to_string());
        out.push(crate::avatar::Image { mime, bytes });
    }
    out
}

/// MIME type from the first bytes (PNG, JPEG, WebP, KTX2), else octet-stream.
fn sniff_mime(b: &[u8]) -> &'static str {
    if b.starts_with(b"\x89PNG") {
        "image/png"
    } else if b.starts_with(&[0xFF, 0xD8]) {
        "image/jpeg"
    } else if b.len() >= 12 && &b[0..4] == b"RIFF" && &b[8..12] == b"WEBP" {
        "image/webp"
    } else if b.starts_with(b"\xABKTX 20") {
        "image/ktx2"
    } else {
        "application/octet-stream"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glb_header_errors_do_not_panic() {
        assert!(split_container(b"glTF").is_err());
        // Declared length 4 < 12: would underflow a naive `length - 12`.
        let mut b = b"glTF".to_vec();
        b.extend(2u32.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        assert!(split_container(&b).is_err());
        let err = split_container(
            &[
                b"glTF".as_slice(),
                &1u32.to_le_bytes(),
                &12u32.to_le_bytes(),
            ]
            .concat(),
        )
        .err()
        .unwrap();
        assert_eq!(err.kind, crate::ErrorKind::Unsupported);
    }

    #[test]
    fn glb_chunks_split() {
        // 12-byte header + JSON chunk "{}  " (4 bytes) + BIN chunk of 4 bytes.
        let mut b = b"glTF".to_vec();
        b.extend(2u32.to_le_bytes());
        b.extend(36u32.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        b.extend(0x4E4F_534Au32.to_le_bytes());
        b.extend(b"{}  ");
        b.extend(4u32.to_le_bytes());
        b.extend(0x004E_4942u32.to_le_bytes());
        b.extend([1, 2, 3, 4]);
        let c = split_container(&b).unwrap();
        assert_eq!(c.json, b"{}  ");
        assert_eq!(c.bin, Some(&[1u8, 2, 3, 4][..]));
    }

    #[test]
    fn data_uri_decodes() {
        let (mime, b) = decode_data_uri("data:application/octet-stream;base64,AAEC")
            .unwrap()
            .unwrap();
        assert_eq!(mime, "application/octet-stream");
        assert_eq!(b, vec![0, 1, 2]);
        assert!(decode_data_uri("data:text/plain,abc").unwrap().is_err());
        assert!(decode_data_uri("file.bin").is_none());
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
        assert_eq!(percent_decode("100%"), "100%");
    }
}

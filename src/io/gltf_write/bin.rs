//! The binary side of a GLB: a growing BIN chunk with its buffer views and
//! accessors, and the container packing (header, JSON chunk, BIN chunk).
//!
//! GLB layout written here (glTF 2.0 §4.4): a 12-byte header (`glTF`,
//! version 2, total length), a JSON chunk padded with spaces (0x20) to a
//! multiple of 4 bytes, then a BIN chunk padded with zeros to a multiple of 4.
//! Every buffer view starts on a 4-byte boundary, so every accessor's
//! component is aligned whatever its type.

use glam::{Mat4, Quat, Vec2, Vec3};
use serde_json::{json, Value};

/// `bufferView.target` for vertex attributes.
pub(crate) const ARRAY_BUFFER: u32 = 34962;
/// `bufferView.target` for indices.
pub(crate) const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// `accessor.componentType` codes.
pub(crate) const UNSIGNED_SHORT: u32 = 5123;
pub(crate) const UNSIGNED_INT: u32 = 5125;
pub(crate) const FLOAT: u32 = 5126;

/// GLB magic `glTF`, chunk types `JSON` and `BIN\0` (little-endian u32).
pub(crate) const GLB_MAGIC: u32 = 0x4654_6C67;
pub(crate) const CHUNK_JSON: u32 = 0x4E4F_534A;
pub(crate) const CHUNK_BIN: u32 = 0x004E_4942;

/// The BIN chunk being built, with the `bufferViews` and `accessors` that
/// describe it (JSON values ready to go into the document).
#[derive(Default)]
pub(crate) struct BinBuilder {
    pub bin: Vec<u8>,
    pub buffer_views: Vec<Value>,
    pub accessors: Vec<Value>,
}

impl BinBuilder {
    /// Appends `bytes` as a new buffer view starting on a 4-byte boundary;
    /// returns its index.
    pub fn view(&mut self, bytes: &[u8], target: Option<u32>, byte_stride: Option<usize>) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        if let Some(s) = byte_stride {
            v["byteStride"] = json!(s);
        }
        self.bin.extend_from_slice(bytes);
        self.buffer_views.push(v);
        self.buffer_views.len() - 1
    }

    /// Adds an accessor over the whole of buffer view `view`; returns its index.
    fn accessor(
        &mut self,
        view: usize,
        component_type: u32,
        count: usize,
        kind: &str,
        min_max: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        let mut a = json!({ "bufferView": view, "componentType": component_type, "count": count, "type": kind });
        if let Some((min, max)) = min_max {
            a["min"] = json!(min);
            a["max"] = json!(max);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// A `VEC3` float accessor; `with_bounds` adds per-component min/max
    /// (required for `POSITION`). Precondition: `data` is not empty.
    pub fn vec3(&mut self, data: &[Vec3], target: Option<u32>, with_bounds: bool) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes, target, None);
        let bounds = with_bounds.then(|| {
            let min = data
                .iter()
                .fold(Vec3::splat(f32::INFINITY), |m, v| m.min(*v));
            let max = data
                .iter()
                .fold(Vec3::splat(f32::NEG_INFINITY), |m, v| m.max(*v));
            (min.to_array().to_vec(), max.to_array().to_vec())
        });
        self.accessor(view, FLOAT, data.len(), "VEC3", bounds)
    }

    /// A `VEC2` float accessor (texture coordinates).
    pub fn vec2(&mut self, data: &[Vec2], target: Option<u32>) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes, target, None);
        self.accessor(view, FLOAT, data.len(), "VEC2", None)
    }

    /// A `VEC4` float accessor (weights, or quaternions stored x, y, z, w).
    pub fn vec4(&mut self, data: &[[f32; 4]], target: Option<u32>) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let view = self.view(&bytes, target, None);
        self.accessor(view, FLOAT, data.len(), "VEC4", None)
    }

    /// Rotation keyframes as a `VEC4` float accessor (x, y, z, w).
    pub fn quats(&mut self, data: &[Quat]) -> usize {
        let v: Vec<[f32; 4]> = data.iter().map(|q| q.to_array()).collect();
        self.vec4(&v, None)
    }

    /// A `VEC4` unsigned-short accessor (`JOINTS_0`).
    pub fn u16x4(&mut self, data: &[[u16; 4]], target: Option<u32>) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flatten()
            .flat_map(|j| j.to_le_bytes())
            .collect();
        let view = self.view(&bytes, target, None);
        self.accessor(view, UNSIGNED_SHORT, data.len(), "VEC4", None)
    }

    /// A `SCALAR` unsigned-short *vertex attribute*. glTF requires every
    /// vertex-attribute element to start on a 4-byte boundary, so each value
    /// is followed by two zero bytes and the view has `byteStride` 4.
    pub fn u16_attribute(&mut self, data: &[u16]) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|r| {
                let b = r.to_le_bytes();
                [b[0], b[1], 0, 0]
            })
            .collect();
        let view = self.view(&bytes, Some(ARRAY_BUFFER), Some(4));
        self.accessor(view, UNSIGNED_SHORT, data.len(), "SCALAR", None)
    }

    /// A `SCALAR` unsigned-int index accessor.
    pub fn indices(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER), None);
        self.accessor(view, UNSIGNED_INT, data.len(), "SCALAR", None)
    }

    /// A `SCALAR` float accessor with min/max (animation sampler inputs
    /// require them). Precondition: `data` is not empty.
    pub fn scalars_with_bounds(&mut self, data: &[f32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, None, None);
        let min = data.iter().copied().fold(f32::INFINITY, f32::min);
        let max = data.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        self.accessor(
            view,
            FLOAT,
            data.len(),
            "SCALAR",
            Some((vec![min], vec![max])),
        )
    }

    /// A `MAT4` float accessor, column-major (inverse bind matrices).
    pub fn mat4(&mut self, data: &[Mat4]) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|m| m.to_cols_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes, None, None);
        self.accessor(view, FLOAT, data.len(), "MAT4", None)
    }

    /// Puts `bufferViews`, `accessors` and `buffers` into `doc` (when there is
    /// any binary data), pads the BIN chunk to 4 bytes and returns it.
    pub fn finish(mut self, doc: &mut Value) -> Vec<u8> {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        if !self.bin.is_empty() {
            doc["buffers"] = json!([{ "byteLength": self.bin.len() }]);
            doc["bufferViews"] = Value::Array(self.buffer_views);
            doc["accessors"] = Value::Array(self.accessors);
        }
        self.bin
    }
}

/// Packs a glTF JSON document and its BIN chunk (already padded to 4 bytes,
/// possibly empty: then no BIN chunk is written) into a GLB file.
pub(crate) fn pack_glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    debug_assert_eq!(
        bin.len() % 4,
        0,
        "BIN chunk is padded by BinBuilder::finish"
    );
    // `Value` serialisation cannot fail (string keys only).
    let mut json_bytes = serde_json::to_vec(doc).unwrap_or_default();
    while json_bytes.len() % 4 != 0 {
        json_bytes.push(b' ');
    }
    let bin_chunk = if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total = 12 + 8 + json_bytes.len() + bin_chunk;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&GLB_MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json_bytes);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(bin);
    }
    debug_assert_eq!(out.len(), total);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u32_at(b: &[u8], at: usize) -> u32 {
        u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
    }

    #[test]
    fn views_start_on_four_byte_boundaries() {
        // A 3-byte view then a 4-byte one: the second must start at 4, not 3.
        let mut b = BinBuilder::default();
        b.view(&[1, 2, 3], None, None);
        b.view(&[9; 4], None, None);
        assert_eq!(b.buffer_views[1]["byteOffset"], 4);
        assert_eq!(&b.bin[..8], &[1, 2, 3, 0, 9, 9, 9, 9]);
    }

    #[test]
    fn region_attribute_has_stride_four() {
        let mut b = BinBuilder::default();
        let a = b.u16_attribute(&[7, 0x0102]);
        assert_eq!(b.buffer_views[0]["byteStride"], 4);
        assert_eq!(b.accessors[a]["count"], 2);
        assert_eq!(b.bin, vec![7, 0, 0, 0, 2, 1, 0, 0]);
    }

    #[test]
    fn glb_header_and_chunk_padding() {
        // JSON `{"a":1}` is 7 bytes: padded with one space to 8. A 2-byte
        // BIN is padded by `finish` to 4. Total = 12 + 8 + 8 + 8 + 4 = 40.
        let mut b = BinBuilder::default();
        b.view(&[5, 6], None, None);
        let mut doc = json!({"a": 1});
        let bin = b.finish(&mut doc);
        let doc_small = json!({"a": 1});
        let glb = pack_glb(&doc_small, &bin);
        assert_eq!(u32_at(&glb, 0), GLB_MAGIC);
        assert_eq!(u32_at(&glb, 4), 2);
        assert_eq!(u32_at(&glb, 8) as usize, glb.len());
        assert_eq!(glb.len(), 40);
        assert_eq!(u32_at(&glb, 12), 8);
        assert_eq!(u32_at(&glb, 16), CHUNK_JSON);
        assert_eq!(glb[27], b' ');
        assert_eq!(u32_at(&glb, 28), 4);
        assert_eq!(u32_at(&glb, 32), CHUNK_BIN);
        assert_eq!(&glb[36..40], &[5, 6, 0, 0]);
        assert_eq!(doc["buffers"][0]["byteLength"], 4);
    }
}

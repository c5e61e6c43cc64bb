//! Uniform block layouts shared with the WGSL shaders (`shaders/*.wgsl`).
//!
//! Every struct is `#[repr(C)]`, made of `[f32; 4]` columns/rows only, so
//! the Rust layout equals WGSL's uniform (std140-compatible) layout: no
//! `vec3` (12-byte) members, every member 16-byte aligned, sizes multiples
//! of 16. The tests check sizes and offsets against the WGSL declarations.

use glam::Mat4;

use super::input::MAX_PALETTE_JOINTS;

/// Per-view data (group 0, binding 0, dynamic offset): one slot of
/// [`VIEW_SLOT_STRIDE`] bytes per `render` call in a submission.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ViewUniforms {
    /// `clip_from_world`, column-major.
    pub clip_from_world: [[f32; 4]; 4],
    /// Eye position (xyz, metres), w unused.
    pub eye_ws: [f32; 4],
    /// Viewport width and height in pixels, line width in pixels, and 1.0
    /// when the shader must encode linear → sRGB itself (non-sRGB target).
    pub viewport: [f32; 4],
}

/// Byte distance between view slots: wgpu's minimum uniform offset alignment
/// (256 under `downlevel_webgl2_defaults`).
pub const VIEW_SLOT_STRIDE: u64 = 256;
/// View slots: at most this many `render` calls per queue submission get
/// their own camera (more wrap around and overwrite the first ones).
pub const VIEW_SLOTS: u64 = 8;

/// Contact-shadow blobs in [`SceneUniforms`].
/// (64: seven casters each for eight avatars, plus room.)
pub const MAX_SHADOW_BLOBS: usize = 64;

/// Scene lighting and floor (group 0, binding 1).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SceneUniforms {
    /// Unit direction towards the directional light (xyz), w unused.
    pub light_dir: [f32; 4],
    /// Linear light colour × intensity (rgb); w = toon sharpness (0 = plain
    /// Lambert, 1 = a soft two-tone step, the MToon approximation).
    pub light_color: [f32; 4],
    /// Hemispheric ambient from above (linear rgb).
    pub sky_color: [f32; 4],
    /// Hemispheric ambient from below (linear rgb).
    pub ground_color: [f32; 4],
    /// Checker square size (metres), number of shadow blobs in use, fade
    /// start and end radius (metres from the origin).
    pub floor: [f32; 4],
    /// Background colour the floor fades to (linear rgb).
    pub background: [f32; 4],
    /// Shadow blobs: centre x, centre z (metres), radius (metres), darkness 0..1.
    pub blobs: [[f32; 4]; MAX_SHADOW_BLOBS],
}

/// Per-avatar data (group 1, binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct AvatarUniforms {
    /// `world_from_model`, column-major.
    pub world_from_model: [[f32; 4]; 4],
    /// Tint colour (rgb, linear) and strength (a): `rgb = mix(base, tint, a)`.
    pub tint: [f32; 4],
}

/// A joint palette (group 1, binding 1): per joint the three rows of the
/// affine skin matrix `skin_from_bind = world_from_joint · rest_world⁻¹`
/// (model space). Rows, not columns, so a 3×4 affine fits 48 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct JointUniforms {
    /// `rows[3 j + r]` is row `r` of palette joint `j`.
    pub rows: [[f32; 4]; 3 * MAX_PALETTE_JOINTS],
}

/// Per-material data (group 2, binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaterialUniforms {
    /// Linear RGBA base colour factor (multiplies the texture).
    pub base_color: [f32; 4],
    /// Alpha cutoff (−1 when not masking), 1.0 if double-sided, MToon
    /// `shadingToonyFactor` (−1 when the material is not MToon: plain
    /// Lambert with the scene's toon step), MToon `shadingShiftFactor`.
    pub params: [f32; 4],
    /// MToon shade colour (linear rgb, multiplied by the base texture), w unused.
    pub shade: [f32; 4],
}

/// The three rows of `m`'s upper 3×4 part (`m` is assumed affine: its last
/// row `0 0 0 1` is dropped).
///
/// Identity: `dot(rows[r], (p, 1)) == (m · (p, 1))[r]` for r = 0, 1, 2.
pub fn affine_rows(m: &Mat4) -> [[f32; 4]; 3] {
    let r = |i: usize| [m.x_axis[i], m.y_axis[i], m.z_axis[i], m.w_axis[i]];
    [r(0), r(1), r(2)]
}

/// Fills `out` (palette order) from `skin` (skeleton order) through
/// `palette` (palette slot → skeleton joint). Slots past the palette are
/// left as they are.
///
/// # Panics
/// If a palette entry is out of `skin`'s range or the palette is longer
/// than [`MAX_PALETTE_JOINTS`] (both are checked when the palette is built).
pub fn pack_palette(skin: &[Mat4], palette: &[u32], out: &mut JointUniforms) {
    for (slot, &j) in palette.iter().enumerate() {
        let rows = affine_rows(&skin[j as usize]);
        out.rows[3 * slot..3 * slot + 3].copy_from_slice(&rows);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{offset_of, size_of};
    use glam::{Quat, Vec3, Vec4};

    #[test]
    fn sizes_and_offsets_match_the_wgsl_blocks() {
        // The WGSL structs declare the same members in the same order; with
        // only vec4/mat4 members, std140 offsets are 16·k and sizes sum up.
        assert_eq!(size_of::<ViewUniforms>(), 96);
        assert_eq!(offset_of!(ViewUniforms, eye_ws), 64);
        assert_eq!(offset_of!(ViewUniforms, viewport), 80);
        assert!(size_of::<ViewUniforms>() as u64 <= VIEW_SLOT_STRIDE);
        assert_eq!(size_of::<SceneUniforms>(), 6 * 16 + MAX_SHADOW_BLOBS * 16);
        assert_eq!(offset_of!(SceneUniforms, blobs), 96);
        assert_eq!(size_of::<AvatarUniforms>(), 80);
        assert_eq!(offset_of!(AvatarUniforms, tint), 64);
        assert_eq!(size_of::<MaterialUniforms>(), 48);
        assert_eq!(offset_of!(MaterialUniforms, shade), 32);
        // 256 joints × 3 rows × 16 bytes = 12 KiB ≤ WebGL2's 16 KiB block.
        assert_eq!(size_of::<JointUniforms>(), 12288);
        assert!(
            size_of::<JointUniforms>() as u32
                <= wgpu::Limits::downlevel_webgl2_defaults().max_uniform_buffer_binding_size as u32
        );
        assert!(
            VIEW_SLOT_STRIDE as u32
                >= wgpu::Limits::downlevel_webgl2_defaults().min_uniform_buffer_offset_alignment
        );
        for s in [
            size_of::<ViewUniforms>(),
            size_of::<SceneUniforms>(),
            size_of::<AvatarUniforms>(),
            size_of::<MaterialUniforms>(),
        ] {
            assert_eq!(s % 16, 0);
        }
    }

    #[test]
    fn affine_rows_reproduce_the_matrix() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::splat(1.3),
            Quat::from_rotation_z(0.7),
            Vec3::new(1.0, -2.0, 0.5),
        );
        let rows = affine_rows(&m);
        let p = Vec4::new(0.3, -0.4, 2.0, 1.0);
        let q = m * p;
        for r in 0..3 {
            assert!((Vec4::from(rows[r]).dot(p) - q[r]).abs() < 1e-5);
        }
    }

    #[test]
    fn palette_packs_in_slot_order() {
        let skin: Vec<Mat4> = (0..5)
            .map(|i| Mat4::from_translation(Vec3::splat(i as f32)))
            .collect();
        let mut out = JointUniforms {
            rows: [[0.0; 4]; 3 * MAX_PALETTE_JOINTS],
        };
        pack_palette(&skin, &[4, 1], &mut out);
        // Slot 0 holds joint 4: translation column 4 appears as the rows' w.
        assert_eq!(out.rows[0][3], 4.0);
        assert_eq!(out.rows[3][3], 1.0);
        assert_eq!(out.rows[6], [0.0; 4]);
    }
}

//! Offscreen rendering to RGBA8 pixels (native only: it blocks on the GPU,
//! which a browser cannot do; this is the module's one `target_arch` gate,
//! in `mod.rs`).

use super::{Camera, Renderer};
use crate::error::{Error, Result};

/// Row pitch of a texture → buffer copy: `4 · width` rounded up to
/// `wgpu::COPY_BYTES_PER_ROW_ALIGNMENT` (256).
pub fn padded_bytes_per_row(width: u32) -> u32 {
    let a = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    (4 * width).div_ceil(a) * a
}

/// Renders the scene seen by `camera` into a new `width × height` texture
/// of the renderer's target format, reads it back and returns tightly packed
/// RGBA8 rows, top row first (sRGB-encoded values, whatever the format).
///
/// Errors if the size is 0 or above the device's limit, or if the target
/// format is not one of `Rgba8Unorm[Srgb]` / `Bgra8Unorm[Srgb]`, or if the
/// read-back fails. Blocks until the GPU is done.
pub fn render_to_image(
    renderer: &mut Renderer,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    width: u32,
    height: u32,
    camera: &Camera,
) -> Result<Vec<u8>> {
    use wgpu::TextureFormat as F;
    let ctx = "render_to_image";
    let format = renderer.target_format();
    let bgra = match format {
        F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
        F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
        f => {
            return Err(Error::invalid(
                ctx,
                format!("target format {f:?} is not 8-bit RGBA/BGRA"),
            ))
        }
    };
    let max = device.limits().max_texture_dimension_2d;
    if width == 0 || height == 0 || width > max || height > max {
        return Err(Error::invalid(
            ctx,
            format!("size {width}×{height} outside 1..={max}"),
        ));
    }
    let size = wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("selftouch offscreen"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    let pitch = padded_bytes_per_row(width);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("selftouch read-back"),
        size: pitch as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("selftouch offscreen"),
    });
    renderer.render(&mut encoder, &view, width, height, camera);
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(pitch),
                rows_per_image: Some(height),
            },
        },
        size,
    );
    let index = queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: None,
        })
        .map_err(|e| Error::invalid(ctx, format!("GPU poll failed: {e}")))?;
    rx.recv()
        .map_err(|_| Error::invalid(ctx, "read-back callback never ran"))?
        .map_err(|e| Error::invalid(ctx, format!("buffer map failed: {e}")))?;
    let mut out = Vec::with_capacity(4 * width as usize * height as usize);
    {
        let mapped = buffer
            .slice(..)
            .get_mapped_range()
            .map_err(|e| Error::invalid(ctx, format!("mapped range: {e}")))?;
        for row in mapped.chunks(pitch as usize).take(height as usize) {
            out.extend_from_slice(&row[..4 * width as usize]);
        }
    }
    buffer.unmap();
    if bgra {
        for px in out.chunks_exact_mut(4) {
            px.swap(0, 2);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_pitch_is_256_aligned_and_tight_when_possible() {
        // 64 px × 4 B = 256 B: already aligned; 65 px = 260 B → 512 B.
        assert_eq!(padded_bytes_per_row(64), 256);
        assert_eq!(padded_bytes_per_row(65), 512);
        assert_eq!(padded_bytes_per_row(1), 256);
        assert_eq!(padded_bytes_per_row(320), 1280);
    }
}

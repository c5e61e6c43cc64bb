//! Base-colour images: decoding the encoded bytes an [`crate::avatar::Image`]
//! keeps (PNG through the `png` crate, JPEG through `jpeg-decoder`, both
//! pure Rust with no further dependencies) into RGBA8, and the mip chain the
//! renderer uploads (pure CPU code, no GPU).
//!
//! The core never decodes pixels; this lives in the renderer (feature
//! `render`). In the browser the page may instead decode with
//! `createImageBitmap` and call [`super::Renderer::set_texture_rgba`].

use crate::avatar::Image;
use crate::error::{Error, Result};

/// Largest width or height accepted, pixels (a 16384² RGBA image is 1 GiB;
/// larger is refused before allocating).
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// A decoded image: RGBA8, sRGB-encoded as stored, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rgba8Image {
    /// Width, pixels (≥ 1).
    pub width: u32,
    /// Height, pixels (≥ 1).
    pub height: u32,
    /// `4 · width · height` bytes.
    pub pixels: Vec<u8>,
}

/// Decodes `image` (PNG or JPEG, told apart by their signatures whatever
/// the MIME type says). `context` names the image in errors (e.g.
/// `avatar image 3`).
///
/// PNG: any colour type and bit depth (palette and grey expanded, 16-bit
/// stripped to 8). JPEG: greyscale, RGB and CMYK baseline/progressive.
/// Errors on another format, a truncated or corrupt file, or a side above
/// [`MAX_IMAGE_SIDE`]; never panics on bad bytes.
pub fn decode_image(image: &Image, context: &str) -> Result<Rgba8Image> {
    let b = &image.bytes;
    if b.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(b, context)
    } else if b.starts_with(&[0xFF, 0xD8]) {
        decode_jpeg(b, context)
    } else {
        Err(Error::invalid(
            context,
            format!(
                "image type '{}' is neither PNG nor JPEG (unknown signature)",
                image.mime
            ),
        ))
    }
}

fn check_size(context: &str, w: u32, h: u32) -> Result<()> {
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(Error::invalid(
            context,
            format!("image size {w}×{h} outside 1..={MAX_IMAGE_SIDE}"),
        ));
    }
    Ok(())
}

fn decode_png(bytes: &[u8], context: &str) -> Result<Rgba8Image> {
    let bad = |e: png::DecodingError| Error::invalid(context, format!("PNG: {e}"));
    let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = dec.read_info().map_err(bad)?;
    let (w, h) = (reader.info().width, reader.info().height);
    check_size(context, w, h)?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(bad)?;
    buf.truncate(info.buffer_size());
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => {
            return Err(Error::invalid(context, "PNG: palette not expanded"))
        }
    };
    if info.bit_depth != png::BitDepth::Eight {
        return Err(Error::invalid(context, "PNG: bit depth not reduced to 8"));
    }
    Ok(Rgba8Image {
        width: info.width,
        height: info.height,
        pixels: to_rgba(&buf, channels, info.line_size, info.width, info.height),
    })
}

fn decode_jpeg(bytes: &[u8], context: &str) -> Result<Rgba8Image> {
    let bad = |e: jpeg_decoder::Error| Error::invalid(context, format!("JPEG: {e}"));
    let mut dec = jpeg_decoder::Decoder::new(std::io::Cursor::new(bytes));
    dec.read_info().map_err(bad)?;
    let info = dec
        .info()
        .ok_or_else(|| Error::invalid(context, "JPEG: no frame header"))?;
    let (w, h) = (info.width as u32, info.height as u32);
    check_size(context, w, h)?;
    let data = dec.decode().map_err(bad)?;
    let n = w as usize * h as usize;
    let pixels = match info.pixel_format {
        jpeg_decoder::PixelFormat::L8 => to_rgba(&data, 1, w as usize, w, h),
        jpeg_decoder::PixelFormat::L16 => {
            // Big-endian 16-bit grey: keep the high byte.
            let grey: Vec<u8> = data.chunks_exact(2).map(|p| p[0]).collect();
            to_rgba(&grey, 1, w as usize, w, h)
        }
        jpeg_decoder::PixelFormat::RGB24 => to_rgba(&data, 3, 3 * w as usize, w, h),
        jpeg_decoder::PixelFormat::CMYK32 => {
            // Adobe CMYK JPEGs store inverted values: rgb = (255 − c)·(255 − k)/255
            // with c already inverted by the decoder, so rgb = c·k/255.
            let mut out = Vec::with_capacity(4 * n);
            for p in data.chunks_exact(4) {
                let k = p[3] as u32;
                out.extend_from_slice(&[
                    (p[0] as u32 * k / 255) as u8,
                    (p[1] as u32 * k / 255) as u8,
                    (p[2] as u32 * k / 255) as u8,
                    255,
                ]);
            }
            out
        }
    };
    if pixels.len() != 4 * n {
        return Err(Error::invalid(context, "JPEG: decoded size mismatch"));
    }
    Ok(Rgba8Image {
        width: w,
        height: h,
        pixels,
    })
}

/// Interleaved 8-bit pixels of 1–4 channels (grey, grey+alpha, rgb, rgba)
/// with rows `stride` bytes apart → tight RGBA8. Missing bytes (a short
/// buffer) read as 0.
fn to_rgba(src: &[u8], channels: usize, stride: usize, w: u32, h: u32) -> Vec<u8> {
    let (w, h) = (w as usize, h as usize);
    let mut out = Vec::with_capacity(4 * w * h);
    for y in 0..h {
        for x in 0..w {
            let i = y * stride + x * channels;
            let g = |k: usize| src.get(i + k).copied().unwrap_or(0);
            out.extend_from_slice(&match channels {
                1 => [g(0), g(0), g(0), 255],
                2 => [g(0), g(0), g(0), g(1)],
                3 => [g(0), g(1), g(2), 255],
                _ => [g(0), g(1), g(2), g(3)],
            });
        }
    }
    out
}

/// Halves an RGBA8 image (each side `max(1, ⌊side / 2⌋)`) with a 2×2 box
/// filter; on an odd side the last row/column is folded into its
/// neighbour's box (clamped reads). Filtering is on the stored (sRGB)
/// values, a common approximation.
///
/// Identity: a constant image stays the same constant.
pub fn half_size(img: &Rgba8Image) -> Rgba8Image {
    let (w, h) = (img.width as usize, img.height as usize);
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let mut out = Vec::with_capacity(4 * nw * nh);
    for y in 0..nh {
        for x in 0..nw {
            let (x0, y0) = ((2 * x).min(w - 1), (2 * y).min(h - 1));
            let (x1, y1) = ((2 * x + 1).min(w - 1), (2 * y + 1).min(h - 1));
            for k in 0..4 {
                let p = |xx: usize, yy: usize| img.pixels[4 * (yy * w + xx) + k] as u32;
                let sum = p(x0, y0) + p(x1, y0) + p(x0, y1) + p(x1, y1);
                out.push(((sum + 2) / 4) as u8);
            }
        }
    }
    Rgba8Image {
        width: nw as u32,
        height: nh as u32,
        pixels: out,
    }
}

/// The mip chain of `img` down to 1×1, starting with the largest level
/// whose sides are both ≤ `max_side` (so an image above the device's
/// texture limit is scaled down rather than refused). Level 0 first.
pub fn mip_chain(img: Rgba8Image, max_side: u32) -> Vec<Rgba8Image> {
    let mut level = img;
    while level.width > max_side.max(1) || level.height > max_side.max(1) {
        level = half_size(&level);
    }
    let mut out = vec![level];
    loop {
        let last = out.last().expect("non-empty");
        if last.width == 1 && last.height == 1 {
            break;
        }
        let next = half_size(last);
        out.push(next);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_bytes(w: u32, h: u32, color: png::ColorType, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(color);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header().unwrap().write_image_data(data).unwrap();
        }
        out
    }

    fn image(bytes: Vec<u8>) -> Image {
        Image {
            mime: "image/png".into(),
            bytes,
        }
    }

    #[test]
    fn png_rgb_and_grey_alpha_expand_to_rgba() {
        // 2×1 RGB: red, green → alpha 255 added.
        let img = decode_image(
            &image(png_bytes(
                2,
                1,
                png::ColorType::Rgb,
                &[255, 0, 0, 0, 255, 0],
            )),
            "t",
        )
        .unwrap();
        assert_eq!((img.width, img.height), (2, 1));
        assert_eq!(img.pixels, vec![255, 0, 0, 255, 0, 255, 0, 255]);
        // 1×2 grey + alpha: grey replicated into rgb, alpha kept.
        let img = decode_image(
            &image(png_bytes(
                1,
                2,
                png::ColorType::GrayscaleAlpha,
                &[10, 20, 30, 40],
            )),
            "t",
        )
        .unwrap();
        assert_eq!(img.pixels, vec![10, 10, 10, 20, 30, 30, 30, 40]);
    }

    #[test]
    fn bad_bytes_are_errors_naming_the_image() {
        for bytes in [
            b"GIF89a....".to_vec(),
            b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec(),
            vec![0xFF, 0xD8, 0xFF, 0xDB, 0x00],
            Vec::new(),
        ] {
            let e = decode_image(&image(bytes), "avatar image 3").unwrap_err();
            assert!(e.to_string().contains("avatar image 3"), "{e}");
        }
        // A truncated valid PNG.
        let mut b = png_bytes(4, 4, png::ColorType::Rgba, &[7; 64]);
        b.truncate(b.len() - 20);
        assert!(decode_image(&image(b), "t").is_err());
    }

    #[test]
    fn half_size_box_filters_and_keeps_constants() {
        // 2×2 → 1×1: the average of 0, 100, 200, 100 is 100.
        let img = Rgba8Image {
            width: 2,
            height: 2,
            pixels: [0u8, 100, 200, 100]
                .iter()
                .flat_map(|&v| [v, v, v, 255])
                .collect(),
        };
        assert_eq!(half_size(&img).pixels, vec![100, 100, 100, 255]);
        let c = Rgba8Image {
            width: 5,
            height: 3,
            pixels: [9u8, 8, 7, 6].repeat(15),
        };
        let h = half_size(&c);
        assert_eq!((h.width, h.height), (2, 1));
        assert!(h.pixels.chunks(4).all(|p| p == [9, 8, 7, 6]));
    }

    #[test]
    fn mip_chain_goes_to_one_and_respects_the_limit() {
        let img = Rgba8Image {
            width: 16,
            height: 4,
            pixels: vec![50; 16 * 4 * 4],
        };
        let chain = mip_chain(img.clone(), 4096);
        let sides: Vec<(u32, u32)> = chain.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sides, vec![(16, 4), (8, 2), (4, 1), (2, 1), (1, 1)]);
        // Limit 8: starts at 8×2.
        let chain = mip_chain(img, 8);
        assert_eq!((chain[0].width, chain[0].height), (8, 2));
        assert_eq!(chain.len(), 4);
    }
}

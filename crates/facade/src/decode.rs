//! PNG and JPEG bytes to 8-bit sRGB RGB pixels: what the facade atlas
//! copies. Alpha is dropped (as the renderer does; facade photographs are
//! opaque), 16-bit PNG samples keep their high byte, grey becomes RGB.
//! Sizes are checked before pixels are allocated.

use std::io::Cursor;

/// Largest image side accepted, pixels: an 8192² image is 192 MiB as RGB,
/// the most one decoded image may hold (see the crate's memory bound).
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// A decoded image: 8-bit sRGB RGB, row-major, first row on top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rgb8 {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` pixels.
    pub pixels: Vec<[u8; 3]>,
}

impl Rgb8 {
    /// The pixel at `(x, y)`, both taken modulo the sides (a repeating texture).
    pub fn at_wrapped(&self, x: i64, y: i64) -> [u8; 3] {
        let xi = x.rem_euclid(i64::from(self.width)) as usize;
        let yi = y.rem_euclid(i64::from(self.height)) as usize;
        self.pixels[yi * self.width as usize + xi]
    }
}

/// Decodes PNG (any colour type and depth) or JPEG (baseline, progressive)
/// bytes; the error says what is wrong, never a panic.
pub fn decode(bytes: &[u8]) -> Result<Rgb8, String> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(bytes)
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        decode_jpeg(bytes)
    } else {
        Err("not a PNG or JPEG image".into())
    }
}

fn check_size(width: u32, height: u32) -> Result<(), String> {
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(format!(
            "{width} x {height} pixels; sides of 1 to {MAX_IMAGE_SIDE} are read"
        ));
    }
    Ok(())
}

fn decode_png(bytes: &[u8]) -> Result<Rgb8, String> {
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| format!("PNG: {e}"))?;
    let (width, height) = reader.info().size();
    check_size(width, height)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| "PNG: image too large".to_string())?;
    let mut buf = vec![0u8; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("PNG: {e}"))?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err("PNG: palette not expanded".into()),
    };
    if info.bit_depth != png::BitDepth::Eight {
        return Err(format!("PNG: {:?} bits after expansion", info.bit_depth));
    }
    let line = info.line_size;
    let mut pixels = Vec::with_capacity(width as usize * height as usize);
    for y in 0..height as usize {
        let row = &buf[y * line..];
        for x in 0..width as usize {
            let p = &row[x * channels..];
            pixels.push(if channels < 3 {
                [p[0]; 3]
            } else {
                [p[0], p[1], p[2]]
            });
        }
    }
    Ok(Rgb8 {
        width,
        height,
        pixels,
    })
}

fn decode_jpeg(bytes: &[u8]) -> Result<Rgb8, String> {
    use zune_jpeg::zune_core::bytestream::ZCursor;
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;
    let options = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::RGB)
        .set_max_width(MAX_IMAGE_SIDE as usize)
        .set_max_height(MAX_IMAGE_SIDE as usize);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    let samples = decoder.decode().map_err(|e| format!("JPEG: {e:?}"))?;
    let info = decoder
        .info()
        .ok_or_else(|| "JPEG: no image header".to_string())?;
    let (width, height) = (u32::from(info.width), u32::from(info.height));
    check_size(width, height)?;
    let n = width as usize * height as usize;
    let channels = match decoder.output_colorspace() {
        Some(ColorSpace::Luma) => 1,
        Some(ColorSpace::RGB) | None => 3,
        Some(other) => return Err(format!("JPEG: unexpected output colour space {other:?}")),
    };
    if samples.len() < n * channels {
        return Err(format!(
            "JPEG: {} samples for {width} x {height} pixels",
            samples.len()
        ));
    }
    let pixels = (0..n)
        .map(|i| {
            let s = &samples[i * channels..];
            if channels == 1 {
                [s[0]; 3]
            } else {
                [s[0], s[1], s[2]]
            }
        })
        .collect();
    Ok(Rgb8 {
        width,
        height,
        pixels,
    })
}

/// Encodes 8-bit sRGB RGB pixels as a PNG; fixed compression and filter, so
/// the same pixels give the same bytes.
pub fn encode_png(image: &Rgb8) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, image.width, image.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Balanced);
    encoder.set_filter(png::Filter::Adaptive);
    let flat: Vec<u8> = image.pixels.iter().flatten().copied().collect();
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(&flat).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}

/// Encodes 8-bit sRGB RGB pixels as a baseline JPEG of `quality` (1 to
/// 100), 4:4:4 (no chroma subsampling: facade edges stay sharp); the same
/// pixels give the same bytes. JPEG's 8 × 8 blocks cross region borders, so
/// texels near a border carry a little of the neighbour's error.
pub fn encode_jpeg(image: &Rgb8, quality: u8) -> Result<Vec<u8>, String> {
    let (w, h) = (
        u16::try_from(image.width).map_err(|_| "JPEG: page too wide".to_string())?,
        u16::try_from(image.height).map_err(|_| "JPEG: page too tall".to_string())?,
    );
    let mut out = Vec::new();
    let mut encoder = jpeg_encoder::Encoder::new(&mut out, quality.clamp(1, 100));
    encoder.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_4_4);
    let flat: Vec<u8> = image.pixels.iter().flatten().copied().collect();
    encoder
        .encode(&flat, w, h, jpeg_encoder::ColorType::Rgb)
        .map_err(|e| format!("JPEG: {e}"))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_and_bad_bytes_are_errors() {
        let image = Rgb8 {
            width: 3,
            height: 2,
            pixels: vec![
                [1, 2, 3],
                [4, 5, 6],
                [7, 8, 9],
                [10, 11, 12],
                [13, 14, 15],
                [200, 0, 255],
            ],
        };
        let bytes = encode_png(&image).unwrap();
        assert_eq!(decode(&bytes).unwrap(), image);
        assert_eq!(image.at_wrapped(-1, 3), [200, 0, 255]);
        assert!(decode(b"GIF89a").is_err());
        assert!(decode(&bytes[..bytes.len() / 2]).is_err());
        assert!(decode(&[0xFF, 0xD8, 0xFF, 0xE0, 0, 0]).is_err());
    }

    #[test]
    fn jpeg_pages_decode_close_to_their_pixels() {
        let (width, height) = (64, 40);
        let pixels = (0..width * height)
            .map(|i| [(i % 64 * 4) as u8, (i / 64 * 6) as u8, 128])
            .collect();
        let image = Rgb8 {
            width,
            height,
            pixels,
        };
        let bytes = encode_jpeg(&image, 95).unwrap();
        assert_eq!(bytes, encode_jpeg(&image, 95).unwrap());
        let back = decode(&bytes).unwrap();
        assert_eq!((back.width, back.height), (width, height));
        let mean = image
            .pixels
            .iter()
            .zip(&back.pixels)
            .flat_map(|(a, b)| (0..3).map(move |k| (f64::from(a[k]) - f64::from(b[k])).abs()))
            .sum::<f64>()
            / (3 * width * height) as f64;
        assert!(mean < 2.0, "mean |Δ| {mean}");
    }
}

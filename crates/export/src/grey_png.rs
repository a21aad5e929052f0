//! Grey PNGs from f32 values 0..=1: light maps and AO images.
//!
//! Values are linear (no gamma curve, no gAMA / sRGB chunk: glTF reads
//! occlusion as linear data), clamped to 0..=1 and rounded to the nearest
//! level: `round(v * 255)` for 8 bits, `round(v * 65535)` for 16 bits
//! (`--png16`). Rows run top to bottom, so glTF samples the first row at
//! v = 0. Compression and filter are fixed and no time chunk is written, so
//! the same values give the same bytes.

use std::path::Path;

use crate::write::write_atomic;
use crate::ExportError;

/// Sample depth of a grey PNG.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PngDepth {
    /// 8 bits per sample (default).
    #[default]
    Eight,
    /// 16 bits per sample.
    Sixteen,
}

/// A grey image: `width * height` values, row-major, first row on top.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GreyImage<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear values, nominally 0..=1.
    pub values: &'a [f32],
}

/// Encodes a grey image as PNG bytes.
pub fn encode_grey_png(image: GreyImage<'_>, depth: PngDepth) -> Result<Vec<u8>, ExportError> {
    let GreyImage {
        width,
        height,
        values,
    } = image;
    if width == 0 || height == 0 || values.len() as u64 != width as u64 * height as u64 {
        return Err(ExportError::ImageSize {
            width,
            height,
            values: values.len(),
        });
    }
    if let Some(index) = values.iter().position(|v| v.is_nan()) {
        return Err(ExportError::NanPixel { index });
    }

    // quantise: clamp, scale, round to nearest; 16-bit samples big-endian
    let samples: Vec<u8> = match depth {
        PngDepth::Eight => values.iter().map(|&v| quantise(v, 255.0) as u8).collect(),
        PngDepth::Sixteen => values
            .iter()
            .flat_map(|&v| (quantise(v, 65535.0) as u16).to_be_bytes())
            .collect(),
    };

    // encode with fixed settings
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(match depth {
        PngDepth::Eight => png::BitDepth::Eight,
        PngDepth::Sixteen => png::BitDepth::Sixteen,
    });
    encoder.set_compression(png::Compression::Balanced);
    encoder.set_filter(png::Filter::Adaptive);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&samples)?;
    writer.finish()?;
    Ok(out)
}

/// `round(clamp(v, 0, 1) * max)` as a whole number in 0..=max.
fn quantise(v: f32, max: f32) -> u32 {
    (v.clamp(0.0, 1.0) * max).round() as u32
}

/// Encodes a grey image and writes it to `path` atomically.
pub fn write_grey_png(
    path: &Path,
    image: GreyImage<'_>,
    depth: PngDepth,
) -> Result<(), ExportError> {
    let bytes = encode_grey_png(image, depth)?;
    write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info, buf)
    }

    #[test]
    fn eight_bit_values_round_and_clamp() {
        let values = [0.0, 1.0, 0.5, -3.0, 7.0, 0.501 / 255.0, f32::INFINITY, 0.2];
        let image = GreyImage {
            width: 4,
            height: 2,
            values: &values,
        };
        let (info, pixels) = decode(&encode_grey_png(image, PngDepth::Eight).unwrap());
        assert_eq!((info.width, info.height), (4, 2));
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        assert_eq!(pixels, [0, 255, 128, 0, 255, 1, 255, 51]);
    }

    #[test]
    fn sixteen_bit_values_keep_fine_steps() {
        let values = [0.0, 1.0, 0.5, 1.0 / 65535.0];
        let image = GreyImage {
            width: 2,
            height: 2,
            values: &values,
        };
        let (info, pixels) = decode(&encode_grey_png(image, PngDepth::Sixteen).unwrap());
        assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
        let samples: Vec<u16> = pixels
            .chunks(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect();
        assert_eq!(samples, [0, 65535, 32768, 1]);
    }

    #[test]
    fn same_values_give_same_bytes() {
        let values: Vec<f32> = (0..64 * 64).map(|i| (i % 97) as f32 / 96.0).collect();
        let image = GreyImage {
            width: 64,
            height: 64,
            values: &values,
        };
        let a = encode_grey_png(image, PngDepth::Eight).unwrap();
        let b = encode_grey_png(image, PngDepth::Eight).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn wrong_size_and_nan_are_errors() {
        let image = GreyImage {
            width: 3,
            height: 2,
            values: &[0.0; 5],
        };
        assert!(matches!(
            encode_grey_png(image, PngDepth::Eight),
            Err(ExportError::ImageSize { .. })
        ));
        let image = GreyImage {
            width: 2,
            height: 1,
            values: &[0.0, f32::NAN],
        };
        assert!(matches!(
            encode_grey_png(image, PngDepth::Eight),
            Err(ExportError::NanPixel { index: 1 })
        ));
    }
}

//! Colour PNGs from linear RGB: the base-colour atlas of `--look baked`.
//!
//! glTF reads `baseColorTexture` as sRGB, so linear values are encoded with
//! the sRGB transfer curve (IEC 61966-2-1) and 8 bits per channel; values
//! are clamped to 0..=1. Fixed compression and filter: same values, same bytes.

use crate::ExportError;

/// Encodes `width × height` linear RGB values (row-major, first row on top)
/// as an 8-bit sRGB PNG.
pub fn encode_srgb_png(width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<Vec<u8>, ExportError> {
    if width == 0 || height == 0 || rgb.len() as u64 != u64::from(width) * u64::from(height) {
        return Err(ExportError::ImageSize {
            width,
            height,
            values: rgb.len(),
        });
    }
    if let Some(index) = rgb.iter().position(|c| c.iter().any(|v| v.is_nan())) {
        return Err(ExportError::NanPixel { index });
    }
    let samples: Vec<u8> = rgb.iter().flat_map(|c| c.map(srgb_u8)).collect();
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Balanced);
    encoder.set_filter(png::Filter::Adaptive);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&samples)?;
    writer.finish()?;
    Ok(out)
}

/// Linear 0..=1 → sRGB-encoded 0..=255.
fn srgb_u8(v: f32) -> u8 {
    (crate::srgb::from_linear(v) * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_values_are_srgb_encoded() {
        assert_eq!(srgb_u8(0.0), 0);
        assert_eq!(srgb_u8(1.0), 255);
        // linear 0.2159 is sRGB 128/255
        assert_eq!(srgb_u8(0.2159), 128);
        assert_eq!(srgb_u8(-1.0), 0);
        let bytes = encode_srgb_png(2, 1, &[[1.0, 0.0, 0.2159], [0.0; 3]]).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(&buf[..6], &[255, 0, 128, 0, 0, 0]);
        assert!(encode_srgb_png(2, 2, &[[0.0; 3]]).is_err());
    }
}

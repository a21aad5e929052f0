//! Images the renderer samples: facade textures ([`Texture`]: sRGB, mip
//! levels, bilinear or trilinear, repeat or clamp) and light maps
//! ([`LightMap`]: linear grey, bilinear, clamped as a GPU samples them), and
//! the decoder that turns PNG and JPEG bytes into them ([`decode_image`]).
//!
//! Texture levels are stored as 8-bit sRGB, like a GPU's sRGB texture: each
//! lookup decodes its four texels to linear through a table and filters in
//! linear light. Each smaller level is the 2 × 2 box average of the one
//! above, computed in linear light (odd sides repeat their last row or
//! column). Texture coordinates follow glTF: u to the right, v down from
//! the image's top-left corner, texel centres at `(i + 0.5) / size`.

use std::io::Cursor;

use skylit_export::srgb;

/// Largest image side decoded, pixels (a 16k × 16k texture is 768 MiB of RGB).
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// What happens outside 0..1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// The image repeats (facade textures may tile).
    #[default]
    Repeat,
    /// The image repeats mirrored.
    MirroredRepeat,
    /// The edge texels continue (light-map atlas pages).
    ClampToEdge,
}

impl Wrap {
    /// Texel index `i` (any integer) on a side of `n` texels.
    fn index(self, i: i64, n: u32) -> u32 {
        let n = i64::from(n);
        let k = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m < n {
                    m
                } else {
                    2 * n - 1 - m
                }
            }
        };
        k as u32
    }
}

/// A decoded image: encoded values 0..1 as stored in the file (sRGB for
/// colour textures, linear for light maps), RGB, row-major, first row on top.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` pixels, each channel 0..1.
    pub rgb: Vec<[f32; 3]>,
}

/// Decodes PNG (any colour type, 1 to 16 bits; alpha is dropped) or
/// baseline / progressive JPEG bytes. The error says what is wrong.
pub fn decode_image(bytes: &[u8]) -> Result<Decoded, String> {
    let decoded = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(bytes)?
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        decode_jpeg(bytes)?
    } else {
        return Err("neither PNG nor JPEG (unknown signature)".into());
    };
    if decoded.width == 0
        || decoded.height == 0
        || decoded.width > MAX_IMAGE_SIDE
        || decoded.height > MAX_IMAGE_SIDE
    {
        return Err(format!(
            "{}x{} pixels: each side must be 1 to {MAX_IMAGE_SIDE}",
            decoded.width, decoded.height
        ));
    }
    Ok(decoded)
}

fn decode_png(bytes: &[u8]) -> Result<Decoded, String> {
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    // palette → RGB, grey below 8 bits → 8 bits, tRNS → alpha
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| format!("PNG: {e}"))?;
    let (w, h) = reader.info().size();
    if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(format!("PNG: {w}x{h} pixels, larger than {MAX_IMAGE_SIDE}"));
    }
    let (color_type, bit_depth) = reader.output_color_type();
    let channels = match color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err("PNG: palette not expanded".into()),
    };
    let (sample_bytes, max) = match bit_depth {
        png::BitDepth::Sixteen => (2, 65535.0),
        png::BitDepth::Eight => (1, 255.0),
        other => return Err(format!("PNG: {other:?}-bit samples not expanded")),
    };
    // row by row into the reduced image: memory is one row and the result
    let mut reduced = Reduce::new(w, h);
    let mut rows = 0;
    while let Some(row) = reader.next_row().map_err(|e| format!("PNG: {e}"))? {
        let data = row.data();
        if data.len() < w as usize * channels * sample_bytes {
            return Err("PNG: fewer samples than pixels".into());
        }
        let sample = |i: usize| -> f32 {
            let v = if sample_bytes == 2 {
                u16::from_be_bytes([data[2 * i], data[2 * i + 1]]) as f32
            } else {
                data[i] as f32
            };
            v / max
        };
        reduced.add_row(rows, |x| {
            let at = x * channels;
            if channels < 3 {
                [sample(at); 3]
            } else {
                [sample(at), sample(at + 1), sample(at + 2)]
            }
        });
        rows += 1;
        if rows == h {
            break;
        }
    }
    if rows < h {
        return Err("PNG: fewer rows than its height".into());
    }
    Ok(reduced.finish())
}

/// Largest JPEG side decoded, pixels: a JPEG is decoded whole (3 bytes a
/// pixel, 192 MiB at this size) before it is reduced.
const MAX_JPEG_SIDE: u32 = 8192;

/// Longest side of a decoded texture, pixels: larger images are averaged
/// down by a whole factor while they are decoded (a 16384² texture becomes
/// 4096², 192 MiB instead of 3 GiB), which is more than a render or a light
/// map can show of one facade.
pub const MAX_DECODED_SIDE: u32 = 4096;

/// A box filter that averages `factor × factor` blocks while rows arrive.
struct Reduce {
    width: u32,
    height: u32,
    factor: u32,
    out_width: usize,
    sums: Vec<[f32; 3]>,
}

impl Reduce {
    fn new(width: u32, height: u32) -> Reduce {
        let factor = width.max(height).div_ceil(MAX_DECODED_SIDE).max(1);
        let out_width = width.div_ceil(factor) as usize;
        let out_height = height.div_ceil(factor) as usize;
        Reduce {
            width,
            height,
            factor,
            out_width,
            sums: vec![[0.0; 3]; out_width * out_height],
        }
    }

    /// Adds row `y`, whose pixel `x` is `pixel(x)`.
    fn add_row(&mut self, y: u32, pixel: impl Fn(usize) -> [f32; 3]) {
        let start = (y / self.factor) as usize * self.out_width;
        let f = self.factor as usize;
        for x in 0..self.width as usize {
            let p = pixel(x);
            let s = &mut self.sums[start + x / f];
            for k in 0..3 {
                s[k] += p[k];
            }
        }
    }

    fn finish(mut self) -> Decoded {
        let f = self.factor;
        let out_height = self.sums.len() / self.out_width.max(1);
        for oy in 0..out_height {
            let bh = f.min(self.height - oy as u32 * f) as f32;
            for ox in 0..self.out_width {
                let bw = f.min(self.width - ox as u32 * f) as f32;
                let s = &mut self.sums[oy * self.out_width + ox];
                for c in s.iter_mut() {
                    *c /= bw * bh;
                }
            }
        }
        Decoded {
            width: self.out_width as u32,
            height: out_height as u32,
            rgb: self.sums,
        }
    }
}

fn decode_jpeg(bytes: &[u8]) -> Result<Decoded, String> {
    use zune_jpeg::zune_core::bytestream::ZCursor;
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;
    let options = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::RGB)
        .set_max_width(MAX_JPEG_SIDE as usize)
        .set_max_height(MAX_JPEG_SIDE as usize);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    let pixels = decoder.decode().map_err(|e| format!("JPEG: {e:?}"))?;
    let info = decoder
        .info()
        .ok_or_else(|| "JPEG: no image header".to_string())?;
    let (w, h) = (u32::from(info.width), u32::from(info.height));
    let n = w as usize * h as usize;
    let channels = match decoder.output_colorspace() {
        Some(ColorSpace::Luma) => 1,
        Some(ColorSpace::RGB) | None => 3,
        Some(other) => return Err(format!("JPEG: unexpected output colour space {other:?}")),
    };
    if pixels.len() < n * channels {
        return Err(format!("JPEG: {} samples for {w}x{h} pixels", pixels.len()));
    }
    let mut reduced = Reduce::new(w, h);
    for y in 0..h {
        let row = y as usize * w as usize;
        reduced.add_row(y, |x| {
            let s =
                |k: usize| f32::from(pixels[(row + x) * channels + k.min(channels - 1)]) / 255.0;
            [s(0), s(1), s(2)]
        });
    }
    Ok(reduced.finish())
}

/// One mip level: 8-bit sRGB RGB, row-major.
#[derive(Debug, Clone, PartialEq)]
struct Level {
    width: u32,
    height: u32,
    srgb: Vec<[u8; 3]>,
}

/// A colour texture with its mip levels.
///
/// Invariant: `levels[0]` is the full image; each next level has the sides
/// `ceil(side / 2)` of the one before, down to 1 × 1; no level is empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    levels: Vec<Level>,
    wrap: Wrap,
    /// sRGB byte → linear.
    table: Box<[f32; 256]>,
}

impl Texture {
    /// A texture from a decoded sRGB image, with its mip levels.
    pub fn from_srgb(image: &Decoded, wrap: Wrap) -> Texture {
        let table: Box<[f32; 256]> =
            Box::new(std::array::from_fn(|i| srgb::to_linear(i as f32 / 255.0)));
        let to_u8 = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        let mut levels = vec![Level {
            width: image.width.max(1),
            height: image.height.max(1),
            srgb: if image.rgb.is_empty() {
                vec![[255; 3]]
            } else {
                image.rgb.iter().map(|c| c.map(to_u8)).collect()
            },
        }];
        // each level the 2 × 2 box average of the one above, in linear light
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (w, h) = (last.width.div_ceil(2), last.height.div_ceil(2));
            let mut srgb = Vec::with_capacity(w as usize * h as usize);
            for y in 0..h {
                for x in 0..w {
                    let mut sum = [0.0f32; 3];
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let sx = (2 * x + dx).min(last.width - 1);
                        let sy = (2 * y + dy).min(last.height - 1);
                        let c = last.srgb[(sy * last.width + sx) as usize];
                        for k in 0..3 {
                            sum[k] += table[c[k] as usize];
                        }
                    }
                    srgb.push(sum.map(|s| to_u8(srgb::from_linear(s * 0.25))));
                }
            }
            levels.push(Level {
                width: w,
                height: h,
                srgb,
            });
        }
        Texture {
            levels,
            wrap,
            table,
        }
    }

    /// Width of the full image.
    pub fn width(&self) -> u32 {
        self.levels[0].width
    }

    /// Height of the full image.
    pub fn height(&self) -> u32 {
        self.levels[0].height
    }

    /// Number of mip levels (1 for a 1 × 1 image).
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Linear RGB at `uv`, bilinear in level `level` (clamped to the levels).
    pub fn sample_level(&self, uv: [f32; 2], level: usize) -> [f32; 3] {
        let l = &self.levels[level.min(self.levels.len() - 1)];
        let x = uv[0] * l.width as f32 - 0.5;
        let y = uv[1] * l.height as f32 - 0.5;
        let (fx, fy) = (x - x.floor(), y - y.floor());
        let (x0, y0) = (x.floor() as i64, y.floor() as i64);
        let at = |dx: i64, dy: i64| {
            let ix = self.wrap.index(x0 + dx, l.width);
            let iy = self.wrap.index(y0 + dy, l.height);
            let c = l.srgb[(iy * l.width + ix) as usize];
            c.map(|v| self.table[v as usize])
        };
        let (a, b, c, d) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bottom = c[k] + (d[k] - c[k]) * fx;
            top + (bottom - top) * fy
        })
    }

    /// Linear RGB at `uv`, trilinear: level of detail `lod` = log2 of the
    /// texels of the full image one sample covers (0 or less: the full
    /// image; non-finite: the full image).
    pub fn sample(&self, uv: [f32; 2], lod: f32) -> [f32; 3] {
        if !uv[0].is_finite() || !uv[1].is_finite() {
            return self.sample_level([0.0, 0.0], 0);
        }
        let max = (self.levels.len() - 1) as f32;
        let lod = if lod.is_finite() {
            lod.clamp(0.0, max)
        } else {
            0.0
        };
        let lo = lod.floor();
        let t = lod - lo;
        let a = self.sample_level(uv, lo as usize);
        if t < 1e-3 {
            return a;
        }
        let b = self.sample_level(uv, lo as usize + 1);
        std::array::from_fn(|k| a[k] + (b[k] - a[k]) * t)
    }
}

/// A light map: linear grey values, bilinear with clamp to edge.
///
/// Invariant: `values.len() == width × height`, both sides at least 1.
#[derive(Debug, Clone, PartialEq)]
pub struct LightMap {
    width: u32,
    height: u32,
    values: Vec<f32>,
}

impl LightMap {
    /// A light map from its values (row-major, first row on top); `None`
    /// when the count is not `width × height` or a side is 0.
    pub fn new(width: u32, height: u32, values: Vec<f32>) -> Option<LightMap> {
        (width > 0 && height > 0 && values.len() as u64 == u64::from(width) * u64::from(height))
            .then_some(LightMap {
                width,
                height,
                values,
            })
    }

    /// The red channel of a decoded image (glTF reads occlusion from R).
    pub fn from_red(image: &Decoded) -> Option<LightMap> {
        LightMap::new(
            image.width,
            image.height,
            image.rgb.iter().map(|c| c[0]).collect(),
        )
    }

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Bilinear lookup at `uv` (0..1, texel centres at `(i + 0.5) / size`),
    /// clamped to the edge as the GLB's sampler is: what a viewer shows.
    pub fn sample(&self, uv: [f32; 2]) -> f32 {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = (uv[0] * w - 0.5).clamp(0.0, w - 1.0);
        let y = (uv[1] * h - 0.5).clamp(0.0, h - 1.0);
        if !x.is_finite() || !y.is_finite() {
            return self.values[0];
        }
        let (x0, y0) = (x.floor() as u32, y.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let at = |x: u32, y: u32| self.values[(y * self.width + x) as usize];
        let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
        let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker(n: u32) -> Decoded {
        let rgb = (0..n * n)
            .map(|i| {
                let (x, y) = (i % n, i / n);
                if (x + y) % 2 == 0 {
                    [1.0; 3]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        Decoded {
            width: n,
            height: n,
            rgb,
        }
    }

    #[test]
    fn mip_levels_average_in_linear_light_down_to_one_texel() {
        let t = Texture::from_srgb(&checker(8), Wrap::Repeat);
        assert_eq!(t.levels(), 4);
        // black and white average to linear 0.5, not to sRGB 0.5 (linear 0.21)
        let c = t.sample([0.5, 0.5], 3.0);
        assert!((c[0] - 0.5).abs() < 0.01, "{c:?}");
        // the full image at a texel centre is the texel itself
        assert_eq!(t.sample([0.5 / 8.0, 0.5 / 8.0], 0.0), [1.0; 3]);
        assert_eq!(t.sample([1.5 / 8.0, 0.5 / 8.0], 0.0), [0.0; 3]);
    }

    #[test]
    fn odd_sized_images_get_levels_down_to_one_by_one() {
        let img = Decoded {
            width: 5,
            height: 3,
            rgb: vec![[0.2, 0.4, 0.6]; 15],
        };
        let t = Texture::from_srgb(&img, Wrap::ClampToEdge);
        assert_eq!(t.levels(), 4, "5x3, 3x2, 2x1, 1x1");
        let c = t.sample([0.3, 0.9], 10.0);
        assert!((c[1] - srgb::to_linear(0.4)).abs() < 0.01, "{c:?}");
    }

    #[test]
    fn wrap_modes_pick_the_right_texel() {
        assert_eq!(Wrap::Repeat.index(-1, 4), 3);
        assert_eq!(Wrap::Repeat.index(9, 4), 1);
        assert_eq!(Wrap::ClampToEdge.index(-3, 4), 0);
        assert_eq!(Wrap::ClampToEdge.index(7, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.index(4, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.index(-1, 4), 0);
    }

    #[test]
    fn light_map_is_bilinear_and_clamped() {
        let m = LightMap::new(2, 1, vec![0.0, 1.0]).unwrap();
        assert_eq!(m.sample([0.25, 0.5]), 0.0);
        assert_eq!(m.sample([0.5, 0.5]), 0.5);
        assert_eq!(m.sample([2.0, -1.0]), 1.0);
        assert!(LightMap::new(2, 2, vec![0.0; 3]).is_none());
    }

    #[test]
    fn png_and_bad_bytes_decode_or_say_why() {
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, 2, 1);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Sixteen);
            let mut w = enc.write_header().unwrap();
            w.write_image_data(&[0, 0, 0xFF, 0xFF]).unwrap();
        }
        let d = decode_image(&bytes).unwrap();
        assert_eq!((d.width, d.height), (2, 1));
        assert_eq!(d.rgb, vec![[0.0; 3], [1.0; 3]]);
        assert!(decode_image(b"GIF89a").unwrap_err().contains("neither"));
        assert!(decode_image(&bytes[..30]).unwrap_err().starts_with("PNG"));
        assert!(decode_image(&[0xFF, 0xD8, 0xFF, 0xE0, 0, 0])
            .unwrap_err()
            .starts_with("JPEG"));
    }

    #[test]
    fn issue_14_3_a_huge_png_is_averaged_down_while_it_is_decoded() {
        // 8200 x 3 grey: left half 0, right half 255; reduced by 3 (8200 > 2 x 4096)
        let (w, h) = (8200u32, 3u32);
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, w, h);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().unwrap();
            let row: Vec<u8> = (0..w).map(|x| if x < w / 2 { 0 } else { 255 }).collect();
            writer.write_image_data(&row.repeat(h as usize)).unwrap();
        }
        let d = decode_image(&bytes).unwrap();
        assert_eq!((d.width, d.height), (2734, 1));
        assert_eq!(d.rgb[0], [0.0; 3]);
        assert_eq!(d.rgb[2733], [1.0; 3]);
        // the block across the middle (x 4098, 4099, 4100) is one third bright
        assert!(
            (d.rgb[1366][0] - 1.0 / 3.0).abs() < 1e-6,
            "{:?}",
            d.rgb[1366]
        );
        assert!(d.width.max(d.height) <= MAX_DECODED_SIDE);
    }
}

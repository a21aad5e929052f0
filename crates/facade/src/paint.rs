//! Page pixels: each region's crop copied from its source image (repeating
//! outside the image), averaged in linear light where the region is
//! shrunk. One page and one decoded image are held at a time.

use skylit_scene::Scene;

use crate::decode::Rgb8;
use crate::layout::{load, texture_label};
use crate::FacadeAtlas;

/// The colour of texels no region covers and of regions whose image failed.
const EMPTY: [u8; 3] = [128, 128, 128];

pub(crate) fn paint_page(atlas: &FacadeAtlas, scene: &Scene, page: u32) -> (Rgb8, Vec<String>) {
    let size = atlas.pages[page as usize];
    let mut out = Rgb8 {
        width: size.width,
        height: size.height,
        pixels: vec![EMPTY; size.width as usize * size.height as usize],
    };
    let mut problems = Vec::new();
    // the page's regions grouped by image, so each image is decoded once per page
    let mut on_page: Vec<usize> = (0..atlas.regions.len())
        .filter(|&r| atlas.regions[r].page == page)
        .collect();
    on_page.sort_by_key(|&r| (atlas.regions[r].texture, r));
    let mut i = 0;
    while i < on_page.len() {
        let texture = atlas.regions[on_page[i]].texture;
        let end = on_page[i..]
            .iter()
            .position(|&r| atlas.regions[r].texture != texture)
            .map_or(on_page.len(), |k| i + k);
        match load(scene, texture) {
            Ok(image) => {
                for &r in &on_page[i..end] {
                    copy_region(&image, atlas, r, &mut out);
                }
            }
            Err(what) => problems.push(format!(
                "texture {}: {what}; its atlas regions are grey",
                texture_label(scene, texture)
            )),
        }
        i = end;
    }
    (out, problems)
}

fn copy_region(image: &Rgb8, atlas: &FacadeAtlas, r: usize, out: &mut Rgb8) {
    let region = &atlas.regions[r];
    let [w, h] = region.size();
    let f = 1i64 << region.shrink;
    let lin = crate::check::srgb_table();
    for y in 0..h {
        let row = (region.at[1] + y) as usize * out.width as usize;
        for x in 0..w {
            let sx = region.src[0] + i64::from(x) * f;
            let sy = region.src[1] + i64::from(y) * f;
            let px = if f == 1 {
                image.at_wrapped(sx, sy)
            } else {
                let mut sum = [0.0f32; 3];
                for dy in 0..f {
                    for dx in 0..f {
                        let p = image.at_wrapped(sx + dx, sy + dy);
                        for k in 0..3 {
                            sum[k] += lin[p[k] as usize];
                        }
                    }
                }
                let n = (f * f) as f32;
                sum.map(|s| crate::check::linear_to_srgb8(s / n))
            };
            out.pixels[row + (region.at[0] + x) as usize] = px;
        }
    }
}

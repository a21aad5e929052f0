//! The layout: per polygon the source footprint, widened by the gutter and
//! aligned; repeating polygons unrolled or kept whole; overlapping crops
//! of one image merged into regions; regions packed onto pages (skyline,
//! tallest first, first page that fits; the last page repacked at the
//! width that, cut to its used height, wastes least).

use skylit_atlas::Skyline;
use skylit_read::{TextureLocation, TextureStatus};
use skylit_scene::Scene;

use crate::{FacadeAtlas, FacadeOptions, FacadeStats, PageSize, PolygonLook, Region};

/// Invalid facade options; bad images and polygons are not errors (they are
/// listed in [`FacadeAtlas::problems`]).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FacadeError {
    /// The page side is not a power of two or out of range.
    #[error("facade page side {0}: needs a power of two from 64 to 16384")]
    PageSide(u32),
    /// Too many mip levels for the page side.
    #[error("facade mip levels {levels}: at most 6 and fewer than the page side's {side} allows")]
    MipLevels {
        /// Levels asked for.
        levels: u32,
        /// Page side.
        side: u32,
    },
    /// A page could not be encoded.
    #[error("facade page {page}: {what}")]
    Encode {
        /// The page.
        page: u32,
        /// What the encoder said.
        what: String,
    },
    /// The unroll limit or texel size is not a positive finite number.
    #[error("facade option {name} = {value}: needs a positive finite number")]
    NotPositive {
        /// Option name.
        name: &'static str,
        /// Value given.
        value: f32,
    },
}

/// How a texture is named in messages: its URI and where it was looked for.
pub(crate) fn texture_label(scene: &Scene, texture: u32) -> String {
    let tex = &scene.textures[texture as usize];
    match &tex.location {
        Some(TextureLocation::File(path)) => format!("{} ({})", tex.uri, path.display()),
        Some(TextureLocation::ZipMember { archive, member }) => {
            format!("{} ({}:{member})", tex.uri, archive.display())
        }
        None => tex.uri.clone(),
    }
}

/// Reads and decodes texture `texture`; the error names what is wrong.
pub(crate) fn load(scene: &Scene, texture: u32) -> Result<crate::decode::Rgb8, String> {
    let tex = &scene.textures[texture as usize];
    let location = match (&tex.status, &tex.location) {
        (TextureStatus::Found, Some(l)) => l,
        (TextureStatus::Missing, _) => return Err("no file there".into()),
        (TextureStatus::Refused, _) => return Err("outside the input's folder; not read".into()),
        (TextureStatus::Found, None) => return Err("no location".into()),
    };
    let bytes = skylit_read::input::read_texture_bytes(location).map_err(|e| e.to_string())?;
    crate::decode::decode(&bytes)
}

fn check_options(o: &FacadeOptions) -> Result<(), FacadeError> {
    if !o.page_side.is_power_of_two() || !(64..=16384).contains(&o.page_side) {
        return Err(FacadeError::PageSide(o.page_side));
    }
    if o.mip_levels > 6 || (1u32 << o.mip_levels) * 4 > o.page_side {
        return Err(FacadeError::MipLevels {
            levels: o.mip_levels,
            side: o.page_side,
        });
    }
    // infinity is allowed: every repeating polygon unrolled
    if o.unroll_limit.is_nan() || o.unroll_limit <= 0.0 {
        return Err(FacadeError::NotPositive {
            name: "unroll_limit",
            value: o.unroll_limit,
        });
    }
    if let Some(t) = o.facade_texel_m {
        if !(t.is_finite() && t > 0.0) {
            return Err(FacadeError::NotPositive {
                name: "facade_texel_m",
                value: t,
            });
        }
    }
    Ok(())
}

/// Regions (by index) and their page corners, in blocks.
type Spots = Vec<(usize, [u32; 2])>;

/// A crop on its way to becoming a region.
#[derive(Debug, Clone)]
struct Crop {
    texture: u32,
    /// Unaligned footprint `[x0, y0, x1, y1]`, source pixels.
    foot: [f64; 4],
    /// Aligned crop, source pixels.
    rect: [i64; 4],
    shrink: u32,
    polygons: Vec<u32>,
}

pub(crate) fn build(
    scene: &Scene,
    options: &FacadeOptions,
    rank: Option<&[(u32, u32)]>,
) -> Result<FacadeAtlas, FacadeError> {
    check_options(options)?;
    let mut problems = Vec::new();
    let mut stats = FacadeStats::default();

    // image sizes: each used image decoded once, one at a time
    let mut used = vec![false; scene.textures.len()];
    for p in &scene.polygons {
        if let Some(t) = p.texture {
            if let Some(u) = used.get_mut(t as usize) {
                *u = true;
            }
        }
    }
    let mut sizes = vec![None; scene.textures.len()];
    for (t, &u) in used.iter().enumerate() {
        if !u {
            continue;
        }
        match load(scene, t as u32) {
            Ok(image) => {
                sizes[t] = Some([image.width, image.height]);
                stats.images += 1;
                stats.source_texels += u64::from(image.width) * u64::from(image.height);
            }
            // missing and refused files are the reader's diagnostics already
            Err(_) if scene.textures[t].status != TextureStatus::Found => {}
            Err(what) => {
                stats.broken_images += 1;
                problems.push(format!(
                    "texture {}: {what}; its polygons are drawn without it",
                    texture_label(scene, t as u32)
                ));
            }
        }
    }

    // per polygon: footprint, gutter, alignment; repeating ones kept whole
    let levels = options.mip_levels;
    let mut looks = vec![PolygonLook::Untextured; scene.polygons.len()];
    let mut crops: Vec<Vec<Crop>> = vec![Vec::new(); scene.textures.len()];
    for (pi, poly) in scene.polygons.iter().enumerate() {
        let Some(t) = poly.texture else { continue };
        let Some([w, h]) = sizes.get(t as usize).copied().flatten() else {
            continue;
        };
        let Some((foot, uv_area_px)) = footprint(scene, pi, [w, h]) else {
            problems.push(format!(
                "polygon {}: texture coordinates not finite; drawn without its texture",
                poly.id.as_deref().unwrap_or("(no id)")
            ));
            continue;
        };
        let mut shrink = options
            .facade_texel_m
            .map_or(0, |limit| shrink_for(scene, pi, uv_area_px, limit));
        let image_area = f64::from(w) * f64::from(h);
        let repeats = foot[0] < -0.5
            || foot[1] < -0.5
            || foot[2] > f64::from(w) + 0.5
            || foot[3] > f64::from(h) + 0.5;
        let foot_area = (foot[2] - foot[0]) * (foot[3] - foot[1]);
        // a repeating footprint beyond the unroll limit is unrolled
        // averaged down (each level a quarter of the texels) to within it,
        // so repeating images add no draw call of their own
        let budget = f64::from(options.unroll_limit) * image_area;
        if repeats {
            while foot_area / 4f64.powi(shrink as i32) > budget && shrink < 8 {
                shrink += 1;
            }
        }
        let mut rect = align(foot, levels, shrink);
        // a crop larger than a page is averaged down until it fits
        while fits(&rect, shrink, options.page_side).is_none() && shrink < 8 {
            shrink += 1;
            rect = align(foot, levels, shrink);
        }
        // kept whole only when even 256-fold averaging does not bring it
        // within the limit and a page
        if repeats
            && (foot_area / 4f64.powi(shrink as i32) > budget
                || fits(&rect, shrink, options.page_side).is_none())
        {
            looks[pi] = PolygonLook::Repeating(t);
            stats.repeating_polygons += 1;
            continue;
        }
        crops[t as usize].push(Crop {
            texture: t,
            foot,
            rect,
            shrink,
            polygons: vec![pi as u32],
        });
    }

    // merge the overlapping crops of one image (of one layer of it, when
    // every polygon needs texels of its own)
    let mut regions_todo: Vec<Crop> = Vec::new();
    for list in crops {
        if options.unique_texels {
            for layer in layers(scene, list, &sizes) {
                regions_todo.extend(merge_overlapping(layer, levels, options.page_side));
            }
        } else {
            regions_todo.extend(merge_overlapping(list, levels, options.page_side));
        }
    }

    // pack: without a rank, tallest first, first page that fits; with one,
    // in rank order page after page (see `pack_in_order`)
    let block = 1u32 << levels;
    let page_blocks = options.page_side / block;
    let blocks_of = |c: &Crop| {
        let [w, h] = fits(&c.rect, c.shrink, options.page_side).unwrap_or([block, block]);
        (w / block, h / block)
    };
    let sizes_blocks: Vec<(u32, u32)> = regions_todo.iter().map(blocks_of).collect();
    let (order, mut placed, page_count) = match rank {
        None => pack_first_fit(&sizes_blocks, page_blocks),
        Some(rank) => {
            let last = (u32::MAX, u32::MAX);
            let keys: Vec<(u32, u32)> = regions_todo
                .iter()
                .map(|c| {
                    c.polygons
                        .iter()
                        .map(|&p| rank.get(p as usize).copied().unwrap_or(last))
                        .min()
                        .unwrap_or(last)
                })
                .collect();
            pack_in_order(&sizes_blocks, &keys, page_blocks)
        }
    };
    let mut pages: Vec<PageSize> = (0..page_count)
        .map(|_| PageSize {
            width: options.page_side,
            height: options.page_side,
        })
        .collect();

    // the last page: the width whose packing (tallest first), cut to its
    // used height, has the smallest area
    if let Some(last) = pages.len().checked_sub(1) {
        let mut members: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&i| placed[i].0 as usize == last)
            .collect();
        members.sort_by_key(|&i| {
            let (w, h) = sizes_blocks[i];
            (std::cmp::Reverse(h), std::cmp::Reverse(w), i)
        });
        // (area, width, height, spots)
        let mut best: Option<(u64, u32, u32, Spots)> = None;
        // powers of two, and for a last page of few regions (PLATEAU: one
        // per building image) every 1/128 of the page side as well: a width
        // that fits two images side by side wastes less than the next power
        let step = (page_blocks / 128).max(1);
        let widths: Vec<u32> = (1..=page_blocks)
            .filter(|&w| w.is_power_of_two() || (members.len() <= 200 && w % step == 0))
            .map(|w| w * block)
            .collect();
        for width in widths {
            let mut sky = Skyline::new(width / block, page_blocks);
            let mut spots = Vec::with_capacity(members.len());
            let mut used = 0;
            let all = members.iter().all(|&i| {
                let (w, h) = blocks_of(&regions_todo[i]);
                match sky.find(w, h) {
                    Some((x, y)) => {
                        sky.place(x, y, w, h);
                        spots.push((i, [x, y]));
                        used = used.max(y + h);
                        true
                    }
                    None => false,
                }
            });
            let area = u64::from(width) * u64::from(used * block);
            if all && best.as_ref().is_none_or(|b| area < b.0) {
                best = Some((area, width, used.max(1) * block, spots));
            }
        }
        if let Some((_, width, height, spots)) = best {
            for (i, xy) in spots {
                placed[i].1 = xy;
            }
            pages[last] = PageSize { width, height };
        }
    }

    // regions in packing order; polygons point at them
    let mut regions = Vec::with_capacity(order.len());
    for &i in &order {
        let c = &regions_todo[i];
        let (page, [x, y]) = placed[i];
        let r = regions.len() as u32;
        for &p in &c.polygons {
            looks[p as usize] = PolygonLook::Atlas(r);
        }
        stats.polygons += c.polygons.len();
        if c.shrink > 0 {
            stats.shrunk_regions += 1;
        }
        let region = Region {
            texture: c.texture,
            src: c.rect,
            shrink: c.shrink,
            page,
            at: [x * block, y * block],
        };
        let [w, h] = region.size();
        stats.region_texels += u64::from(w) * u64::from(h);
        regions.push(region);
    }
    stats.page_texels = pages
        .iter()
        .map(|p| u64::from(p.width) * u64::from(p.height))
        .sum();
    Ok(FacadeAtlas {
        options: *options,
        pages,
        regions,
        polygons: looks,
        sizes,
        problems,
        stats,
    })
}

/// First-fit packing: regions tallest first, each on the first page with
/// room (a new page when none has). Sizes in blocks; returns the packing
/// order, (page, block corner) per region and the page count.
fn pack_first_fit(sizes: &[(u32, u32)], page_blocks: u32) -> (Vec<usize>, Placed, usize) {
    let mut order: Vec<usize> = (0..sizes.len()).collect();
    order.sort_by_key(|&i| {
        let (w, h) = sizes[i];
        (std::cmp::Reverse(h), std::cmp::Reverse(w), i)
    });
    let mut skylines: Vec<Skyline> = Vec::new();
    let mut placed: Placed = vec![(0, [0, 0]); sizes.len()];
    for &i in &order {
        let (w, h) = sizes[i];
        let spot = skylines
            .iter()
            .enumerate()
            .find_map(|(p, s)| s.find(w, h).map(|xy| (p, xy)));
        let (p, (x, y)) = match spot {
            Some(s) => s,
            None => {
                skylines.push(Skyline::new(page_blocks, page_blocks));
                let p = skylines.len() - 1;
                // fits a page by construction
                let xy = skylines[p].find(w, h).unwrap_or((0, 0));
                (p, xy)
            }
        };
        skylines[p].place(x, y, w, h);
        placed[i] = (p as u32, [x, y]);
    }
    (order, placed, skylines.len())
}

/// Packing in rank order, as the light atlas packs its charts (ADR 0015):
/// regions by their polygons' lowest `(group, rank)`, in clusters of
/// about half a page that never span two groups, each cluster tallest
/// first onto the current page; what does not fit opens the next page
/// after the cluster. A region's page and group then never go down
/// together: with light pages as groups the (colour page, light page)
/// pairs form a monotone staircase, at most their sum minus one.
fn pack_in_order(
    sizes: &[(u32, u32)],
    keys: &[(u32, u32)],
    page_blocks: u32,
) -> (Vec<usize>, Placed, usize) {
    let mut by_rank: Vec<usize> = (0..sizes.len()).collect();
    by_rank.sort_by_key(|&i| (keys[i], i));
    let limit = u64::from(page_blocks) * u64::from(page_blocks) / 2;
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    let mut acc = 0u64;
    let mut group = None;
    for i in by_rank {
        if group != Some(keys[i].0) {
            group = Some(keys[i].0);
            acc = 0;
        }
        if acc == 0 {
            clusters.push(Vec::new());
        }
        let (w, h) = sizes[i];
        acc += u64::from(w) * u64::from(h);
        if let Some(c) = clusters.last_mut() {
            c.push(i);
        }
        if acc >= limit {
            acc = 0;
        }
    }
    let mut placed: Placed = vec![(0, [0, 0]); sizes.len()];
    let mut order = Vec::with_capacity(sizes.len());
    let mut page = 0u32;
    let mut sky = Skyline::new(page_blocks, page_blocks);
    let mut page_empty = true;
    for mut todo in clusters {
        todo.sort_by_key(|&i| {
            let (w, h) = sizes[i];
            (std::cmp::Reverse(h), std::cmp::Reverse(w), i)
        });
        loop {
            let mut deferred = Vec::new();
            for &i in &todo {
                let (w, h) = sizes[i];
                match sky.find(w, h) {
                    Some((x, y)) => {
                        sky.place(x, y, w, h);
                        placed[i] = (page, [x, y]);
                        order.push(i);
                        page_empty = false;
                    }
                    // fits an empty page by construction
                    None if page_empty => {
                        placed[i] = (page, [0, 0]);
                        order.push(i);
                    }
                    None => deferred.push(i),
                }
            }
            if deferred.is_empty() {
                break;
            }
            page += 1;
            sky = Skyline::new(page_blocks, page_blocks);
            page_empty = true;
            todo = deferred;
        }
    }
    let pages = if order.is_empty() {
        0
    } else {
        page as usize + 1
    };
    (order, placed, pages)
}

/// (page, block corner) per region.
type Placed = Vec<(u32, [u32; 2])>;

/// The polygon's footprint in source pixels (x right, y down from the top
/// row) and its texture-space area in pixels²; `None` when a coordinate is
/// not finite.
fn footprint(scene: &Scene, polygon: usize, [w, h]: [u32; 2]) -> Option<([f64; 4], f64)> {
    let range = scene.polygons[polygon].triangles.clone();
    let mut foot = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
    let mut area = 0.0;
    for t in range {
        let uv = scene.uvs.get(t as usize)?;
        let px: [[f64; 2]; 3] = uv.map(|[s, tt]| {
            [
                f64::from(s) * f64::from(w),
                (1.0 - f64::from(tt)) * f64::from(h),
            ]
        });
        for [x, y] in px {
            if !(x.is_finite() && y.is_finite()) || x.abs() > 1e9 || y.abs() > 1e9 {
                return None;
            }
            foot = [
                foot[0].min(x),
                foot[1].min(y),
                foot[2].max(x),
                foot[3].max(y),
            ];
        }
        let (a, b) = (
            [px[1][0] - px[0][0], px[1][1] - px[0][1]],
            [px[2][0] - px[0][0], px[2][1] - px[0][1]],
        );
        area += (a[0] * b[1] - a[1] * b[0]).abs() * 0.5;
    }
    (foot[0] <= foot[2]).then_some((foot, area))
}

/// log2 of the averaging a `--facade-texel` limit asks of a polygon: the
/// source's metres per pixel from its surface and texture areas.
fn shrink_for(scene: &Scene, polygon: usize, uv_area_px: f64, limit_m: f32) -> u32 {
    let world: f64 = scene.polygons[polygon]
        .triangles
        .clone()
        .map(|t| {
            let p = scene.triangles[t as usize].p;
            f64::from((p[1] - p[0]).cross(p[2] - p[0]).length()) * 0.5
        })
        .sum();
    if uv_area_px <= 0.0 || world <= 0.0 {
        return 0;
    }
    let m_per_px = (world / uv_area_px).sqrt();
    let ratio = f64::from(limit_m) / m_per_px;
    if ratio <= 1.0 {
        0
    } else {
        (ratio.log2().floor() as u32).min(8)
    }
}

/// The footprint widened by half a texel of mip level `levels` (bilinear
/// filtering's reach there) and aligned outward to whole texels of it.
fn align(foot: [f64; 4], levels: u32, shrink: u32) -> [i64; 4] {
    let b = f64::from(1u32 << (levels + shrink));
    let pad = (b * 0.5).max(0.5);
    [
        ((foot[0] - pad) / b).floor() as i64 * b as i64,
        ((foot[1] - pad) / b).floor() as i64 * b as i64,
        ((foot[2] + pad) / b).ceil() as i64 * b as i64,
        ((foot[3] + pad) / b).ceil() as i64 * b as i64,
    ]
}

/// The page size of a crop, when it fits a page.
fn fits(rect: &[i64; 4], shrink: u32, page_side: u32) -> Option<[u32; 2]> {
    let w = (rect[2] - rect[0]) >> shrink;
    let h = (rect[3] - rect[1]) >> shrink;
    (w > 0 && h > 0 && w <= i64::from(page_side) && h <= i64::from(page_side))
        .then_some([w as u32, h as u32])
}

/// A triangle in source pixels.
type Tri2 = [[f64; 2]; 3];

/// Splits the crops of one image into layers in which no two polygons'
/// texture triangles overlap (by more than half a source pixel: neighbours
/// that share an edge stay together), each polygon in the first layer it
/// fits; a layer's crops may then share a region without sharing texels.
fn layers(scene: &Scene, list: Vec<Crop>, sizes: &[Option<[u32; 2]>]) -> Vec<Vec<Crop>> {
    let triangles = |c: &Crop| -> Vec<Tri2> {
        let [w, h] = sizes[c.texture as usize].unwrap_or([1, 1]);
        c.polygons
            .iter()
            .flat_map(|&p| scene.polygons[p as usize].triangles.clone())
            .map(|t| {
                scene.uvs[t as usize].map(|[s, tt]| {
                    [
                        f64::from(s) * f64::from(w),
                        (1.0 - f64::from(tt)) * f64::from(h),
                    ]
                })
            })
            .collect()
    };
    let mut out: Vec<Vec<(Crop, Vec<Tri2>)>> = Vec::new();
    for crop in list {
        let tris = triangles(&crop);
        let clash = |layer: &Vec<(Crop, Vec<Tri2>)>| {
            layer.iter().any(|(c, other)| {
                overlaps(&c.rect, &crop.rect)
                    && other
                        .iter()
                        .any(|a| tris.iter().any(|b| triangles_overlap(a, b, 0.5)))
            })
        };
        match out.iter().position(|layer| !clash(layer)) {
            Some(k) => out[k].push((crop, tris)),
            None => out.push(vec![(crop, tris)]),
        }
    }
    out.into_iter()
        .map(|layer| layer.into_iter().map(|(c, _)| c).collect())
        .collect()
}

/// Whether two triangles overlap by more than `tolerance` along every
/// separating axis candidate (their edge normals).
fn triangles_overlap(a: &[[f64; 2]; 3], b: &[[f64; 2]; 3], tolerance: f64) -> bool {
    for tri in [a, b] {
        for k in 0..3 {
            let (p, q) = (tri[k], tri[(k + 1) % 3]);
            let n = [q[1] - p[1], p[0] - q[0]];
            let len = (n[0] * n[0] + n[1] * n[1]).sqrt();
            if len < 1e-12 {
                continue;
            }
            let project = |t: &[[f64; 2]; 3]| {
                let d = t.map(|v| (v[0] * n[0] + v[1] * n[1]) / len);
                (d[0].min(d[1]).min(d[2]), d[0].max(d[1]).max(d[2]))
            };
            let (a0, a1) = project(a);
            let (b0, b1) = project(b);
            if a1.min(b1) - a0.max(b0) <= tolerance {
                return false;
            }
        }
    }
    true
}

fn overlaps(a: &[i64; 4], b: &[i64; 4]) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

/// Merges crops of one image whose rectangles overlap, until none do; a
/// merged crop keeps the finest shrink of its parts unless it then
/// outgrows a page.
fn merge_overlapping(list: Vec<Crop>, levels: u32, page_side: u32) -> Vec<Crop> {
    let mut out: Vec<Crop> = Vec::new();
    for mut cur in list {
        while let Some(i) = out.iter().position(|c| overlaps(&c.rect, &cur.rect)) {
            let other = out.remove(i);
            let foot = [
                cur.foot[0].min(other.foot[0]),
                cur.foot[1].min(other.foot[1]),
                cur.foot[2].max(other.foot[2]),
                cur.foot[3].max(other.foot[3]),
            ];
            let mut shrink = cur.shrink.min(other.shrink);
            let mut rect = align(foot, levels, shrink);
            // the union of aligned crops, realigned, holds both
            for k in 0..2 {
                rect[k] = rect[k].min(cur.rect[k]).min(other.rect[k]);
                rect[k + 2] = rect[k + 2].max(cur.rect[k + 2]).max(other.rect[k + 2]);
            }
            while fits(&rect, shrink, page_side).is_none() && shrink < 8 {
                shrink += 1;
                rect = align(foot, levels, shrink);
            }
            let mut polygons = other.polygons;
            polygons.extend(cur.polygons);
            polygons.sort_unstable();
            cur = Crop {
                texture: cur.texture,
                foot,
                rect,
                shrink,
                polygons,
            };
        }
        out.push(cur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crops_are_padded_and_aligned_to_the_coarsest_promised_level() {
        // levels 2: 4-pixel blocks, 2 pixels of reach
        assert_eq!(align([10.0, 10.0, 20.0, 13.0], 2, 0), [8, 8, 24, 16]);
        assert_eq!(align([8.0, 8.0, 8.5, 8.5], 2, 0), [4, 4, 12, 12]);
        // averaged down by 2: 8-pixel blocks
        assert_eq!(align([10.0, 10.0, 20.0, 13.0], 2, 1), [0, 0, 24, 24]);
        assert_eq!(fits(&[0, 0, 32, 24], 1, 64), Some([16, 12]));
        assert_eq!(fits(&[0, 0, 256, 24], 1, 64), None);
    }

    #[test]
    fn triangles_that_share_an_edge_do_not_overlap_and_stacked_ones_do() {
        let a = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        let b = [[10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        assert!(!triangles_overlap(&a, &b, 0.5));
        assert!(triangles_overlap(&a, &a, 0.5));
        let shifted = [[3.0, 3.0], [13.0, 3.0], [3.0, 13.0]];
        assert!(triangles_overlap(&a, &shifted, 0.5));
        let far = [[20.0, 0.0], [30.0, 0.0], [20.0, 10.0]];
        assert!(!triangles_overlap(&a, &far, 0.5));
    }

    #[test]
    fn options_are_checked() {
        let o = FacadeOptions::default();
        assert!(check_options(&o).is_ok());
        for bad in [
            FacadeOptions {
                page_side: 1000,
                ..o
            },
            FacadeOptions { mip_levels: 7, ..o },
            FacadeOptions {
                unroll_limit: f32::NAN,
                ..o
            },
            FacadeOptions {
                facade_texel_m: Some(0.0),
                ..o
            },
        ] {
            assert!(check_options(&bad).is_err(), "{bad:?}");
        }
    }
}

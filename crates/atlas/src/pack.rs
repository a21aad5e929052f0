//! Packing chart slots onto square pages.
//!
//! Slots are packed in units of [`BLOCK_TEXELS`]-texel blocks, so every slot
//! is block aligned. Order: buildings (root objects, with their parts) along a
//! Morton curve of their centroids, their charts after them, so neighbouring
//! buildings share a page. Consecutive charts form clusters of about half a
//! page, cut at building boundaries; each cluster is sorted by
//! height and packed with a skyline bottom-left packer. The charts of a
//! cluster that do not fit the current page open the next one after the
//! cluster, so a building is split over two pages only where a page fills
//! up. The last page is repacked into the smallest power-of-two square that
//! holds it.

use glam::Vec2;
use skylit_scene::Scene;

use crate::chart::Chart;
use crate::texel_size::slot_side;
use crate::{AtlasOptions, Page, BLOCK_TEXELS};

/// A skyline bottom-left packer: the top edge of the packed area, as
/// segments left to right, in whatever unit the caller packs (blocks here,
/// aligned texel blocks in the facade atlas).
#[derive(Debug, Clone)]
pub struct Skyline {
    width: u32,
    height: u32,
    /// (x, y, width) in blocks; contiguous, covering 0..width.
    segs: Vec<(u32, u32, u32)>,
}

impl Skyline {
    /// An empty `width × height` page (in blocks).
    pub fn new(width: u32, height: u32) -> Skyline {
        Skyline {
            width,
            height,
            segs: vec![(0, 0, width)],
        }
    }

    /// Bottom-left position for a w × h rectangle: lowest top, then leftmost.
    pub fn find(&self, w: u32, h: u32) -> Option<(u32, u32)> {
        if w > self.width || h > self.height {
            return None;
        }
        let mut best: Option<(u32, u32, u32)> = None; // (top, x, y)
        for i in 0..self.segs.len() {
            let x = self.segs[i].0;
            if x + w > self.width {
                break;
            }
            let mut y = 0;
            let mut j = i;
            while j < self.segs.len() && self.segs[j].0 < x + w {
                y = y.max(self.segs[j].1);
                j += 1;
            }
            if y + h > self.height {
                continue;
            }
            if best.is_none_or(|b| (y + h, x) < (b.0, b.1)) {
                best = Some((y + h, x, y));
            }
        }
        best.map(|(_, x, y)| (x, y))
    }

    /// Raises the skyline over `x..x + w` to `y + h`.
    pub fn place(&mut self, x: u32, y: u32, w: u32, h: u32) {
        let end = x + w;
        let mut out = Vec::with_capacity(self.segs.len() + 2);
        let mut right = Vec::new();
        for &(sx, sy, sw) in &self.segs {
            let se = sx + sw;
            if se <= x {
                out.push((sx, sy, sw));
            } else if sx >= end {
                right.push((sx, sy, sw));
            } else {
                if sx < x {
                    out.push((sx, sy, x - sx));
                }
                if se > end {
                    right.push((end, sy, se - end));
                }
            }
        }
        out.push((x, y + h, w));
        out.extend(right);
        // merge neighbours of equal height
        let mut merged: Vec<(u32, u32, u32)> = Vec::with_capacity(out.len());
        for s in out {
            match merged.last_mut() {
                Some(l) if l.1 == s.1 => l.2 += s.2,
                _ => merged.push(s),
            }
        }
        self.segs = merged;
    }
}

/// Slot size of a chart in blocks.
fn slot_blocks(c: &Chart, gutter: u32) -> (u32, u32) {
    (
        slot_side(c.size[0], gutter) / BLOCK_TEXELS,
        slot_side(c.size[1], gutter) / BLOCK_TEXELS,
    )
}

/// Spreads the 16 low bits of `v` to the even bits.
fn spread(v: u32) -> u64 {
    let mut x = v as u64 & 0xffff;
    x = (x | (x << 8)) & 0x00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333;
    x = (x | (x << 1)) & 0x5555_5555;
    x
}

/// Morton codes of points, quantised over their bounding box.
fn morton(points: &[Vec2]) -> Vec<u64> {
    let (mut lo, mut hi) = (Vec2::MAX, Vec2::MIN);
    for p in points {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let span = (hi - lo).max(Vec2::splat(1e-6));
    points
        .iter()
        .map(|p| {
            let q = ((*p - lo) / span * 65535.0).clamp(Vec2::ZERO, Vec2::splat(65535.0));
            spread(q.x as u32) | (spread(q.y as u32) << 1)
        })
        .collect()
}

/// The top-most ancestor of an object (cycles in bad data stop after 64 steps).
fn root_object(scene: &Scene, mut o: u32) -> u32 {
    for _ in 0..64 {
        match scene.objects.get(o as usize).and_then(|x| x.parent) {
            Some(p) if (p as usize) < scene.objects.len() => o = p,
            _ => break,
        }
    }
    o
}

/// Packs all charts: sets page, slot and offset; returns the charts in page
/// order, the pages, and for each new chart index its old index.
pub(crate) fn pack(
    scene: &Scene,
    charts: Vec<Chart>,
    options: &AtlasOptions,
) -> (Vec<Chart>, Vec<Page>, Vec<u32>) {
    let g = options.gutter_texels;
    let page_blocks = options.page_size / BLOCK_TEXELS;

    // order charts along the Morton curve of their building, then their own
    let centre = |c: &Chart| {
        // the first piece's frame: near enough for ordering a strip
        let p = &c.pieces[0];
        let m = p.origin
            + p.axis_u * (c.extent_m[0] * 0.5 + p.plane_offset_m[0])
            + p.axis_v * (c.extent_m[1] * 0.5 + p.plane_offset_m[1]);
        Vec2::new(m.x, m.y)
    };
    let roots: Vec<u32> = charts
        .iter()
        .map(|c| root_object(scene, c.object))
        .collect();
    let mut root_sum: std::collections::BTreeMap<u32, (Vec2, f32)> = Default::default();
    for (c, r) in charts.iter().zip(&roots) {
        let (bw, bh) = slot_blocks(c, g);
        let w = (bw * bh) as f32;
        let e = root_sum.entry(*r).or_insert((Vec2::ZERO, 0.0));
        e.0 += centre(c) * w;
        e.1 += w;
    }
    let root_ids: Vec<u32> = root_sum.keys().copied().collect();
    let root_pts: Vec<Vec2> = root_sum.values().map(|(s, w)| *s / w.max(1e-9)).collect();
    let root_codes = morton(&root_pts);
    let chart_codes = morton(&charts.iter().map(centre).collect::<Vec<_>>());
    let root_code = |r: u32| root_codes[root_ids.binary_search(&r).unwrap_or(0)];
    let mut order: Vec<u32> = (0..charts.len() as u32).collect();
    order.sort_by_key(|&i| {
        let r = roots[i as usize];
        (root_code(r), r, chart_codes[i as usize], i)
    });

    // clusters of about half a page, cut at building boundaries: smaller
    // clusters keep neighbours closer but pack worse (London at the
    // automatic texel size: 1/8 page 89.5 % of the page in slots, 1/4 92.8 %,
    // 1/2 94.7 %; the bench city 95.7 % with 1/8 and 1/2)
    let limit = (page_blocks as u64 * page_blocks as u64) / 2;
    let mut clusters: Vec<Vec<u32>> = Vec::new();
    let mut cur: Vec<u32> = Vec::new();
    let mut acc = 0u64;
    for (k, &i) in order.iter().enumerate() {
        let (bw, bh) = slot_blocks(&charts[i as usize], g);
        cur.push(i);
        acc += bw as u64 * bh as u64;
        let next_root = order.get(k + 1).map(|&n| roots[n as usize]);
        let boundary = next_root != Some(roots[i as usize]);
        if (acc >= limit && boundary) || acc >= 2 * limit {
            clusters.push(std::mem::take(&mut cur));
            acc = 0;
        }
    }
    if !cur.is_empty() {
        clusters.push(cur);
    }
    for cl in &mut clusters {
        cl.sort_by_key(|&i| {
            let (bw, bh) = slot_blocks(&charts[i as usize], g);
            (std::cmp::Reverse(bh), std::cmp::Reverse(bw), i)
        });
    }

    // skyline packing, cluster by cluster
    let mut placed: Vec<(u32, u32, u32)> = vec![(0, 0, 0); charts.len()]; // page, bx, by
    let mut page_charts: Vec<Vec<u32>> = vec![Vec::new()];
    let mut sky = Skyline::new(page_blocks, page_blocks);
    // a chart that does not fit the current page waits for the end of its
    // cluster and opens the next page, so pages fill up and a building is cut
    // only where a page ends
    let mut deferred: Vec<u32> = Vec::new();
    for cl in &clusters {
        deferred.clear();
        let mut todo: Vec<u32> = cl.clone();
        loop {
            for &i in &todo {
                let (bw, bh) = slot_blocks(&charts[i as usize], g);
                match sky.find(bw, bh) {
                    Some((x, y)) => {
                        sky.place(x, y, bw, bh);
                        placed[i as usize] = (page_charts.len() as u32 - 1, x, y);
                        page_charts.last_mut().into_iter().for_each(|p| p.push(i));
                    }
                    None => deferred.push(i),
                }
            }
            if deferred.is_empty() {
                break;
            }
            if page_charts.last().is_some_and(|p| p.is_empty()) {
                // cannot happen: texel_size::apply makes every chart fit a page
                debug_assert!(false, "chart larger than an empty page");
                break;
            }
            sky = Skyline::new(page_blocks, page_blocks);
            page_charts.push(Vec::new());
            todo = std::mem::take(&mut deferred);
        }
    }
    if page_charts.last().is_some_and(|p| p.is_empty()) {
        // no charts at all, or a last page nothing went to
        page_charts.pop();
    }

    // shrink the last page to the smallest power-of-two square or half
    // square (2:1 or 1:2) that holds it: a half square halves the empty
    // part of a last page that would fill a quarter to a half of the next
    // square
    let mut pages: Vec<Page> = page_charts
        .iter()
        .map(|_| Page::square(options.page_size))
        .collect();
    if let Some(last) = page_charts.last() {
        let mut sizes = Vec::new();
        let mut side = 64u32;
        while side <= options.page_size {
            sizes.push((side, side / 2));
            sizes.push((side / 2, side));
            if side < options.page_size {
                sizes.push((side, side));
            }
            side *= 2;
        }
        for (width, height) in sizes {
            let mut s = Skyline::new(width / BLOCK_TEXELS, height / BLOCK_TEXELS);
            let mut pos = Vec::with_capacity(last.len());
            let ok = last.iter().all(|&i| {
                let (bw, bh) = slot_blocks(&charts[i as usize], g);
                match s.find(bw, bh) {
                    Some((x, y)) => {
                        s.place(x, y, bw, bh);
                        pos.push((i, x, y));
                        true
                    }
                    None => false,
                }
            });
            if ok {
                let page = pages.len() as u32 - 1;
                for (i, x, y) in pos {
                    placed[i as usize] = (page, x, y);
                }
                if let Some(p) = pages.last_mut() {
                    *p = Page { width, height };
                }
                break;
            }
        }
    }

    // write placements; charts in page order, then packing order
    let mut old_of_new = Vec::with_capacity(charts.len());
    for p in &page_charts {
        old_of_new.extend(p.iter().copied());
    }
    let mut slots: Vec<Option<Chart>> = charts.into_iter().map(Some).collect();
    let mut out = Vec::with_capacity(slots.len());
    for &i in &old_of_new {
        let mut c = slots[i as usize].take().expect("each chart placed once");
        let (page, bx, by) = placed[i as usize];
        let (bw, bh) = slot_blocks(&c, g);
        c.page = page;
        c.slot = [
            bx * BLOCK_TEXELS,
            by * BLOCK_TEXELS,
            bw * BLOCK_TEXELS,
            bh * BLOCK_TEXELS,
        ];
        c.offset = [c.slot[0] + g / 2, c.slot[1] + g / 2];
        out.push(c);
    }
    (out, pages, old_of_new)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skyline_packs_equal_squares_without_gaps() {
        let mut s = Skyline::new(8, 8);
        let mut n = 0;
        while let Some((x, y)) = s.find(2, 2) {
            s.place(x, y, 2, 2);
            n += 1;
        }
        assert_eq!(n, 16);
    }

    #[test]
    fn skyline_fills_the_low_side_first() {
        let mut s = Skyline::new(10, 10);
        s.place(0, 0, 6, 5);
        assert_eq!(s.find(4, 3), Some((6, 0)));
        s.place(6, 0, 4, 3);
        assert_eq!(s.find(4, 2), Some((6, 3)));
    }
}

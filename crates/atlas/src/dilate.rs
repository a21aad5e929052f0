//! Gutter filling. [`dilate`] gives every uncovered texel the mean of its
//! covered (or already filled) 8-neighbours, one ring per pass, so each gutter
//! texel copies the chart nearest to it; what is left after the passes gets
//! the mean of the covered texels. [`Atlas::dilate_page`] first fills every
//! chart slot from its own chart only, so no block of a slot (and no texel of
//! mip levels 1 and 2) ever mixes two charts.

use skylit_scene::Scene;

use crate::Atlas;

/// Fills the uncovered texels of a `width × height` row-major page in
/// place. `passes` rings are grown from the covered texels (use at least the
/// gutter width); the rest gets the mean of the covered values (0 if none).
///
/// Panics when `values` or `covered` do not hold `width × height` entries.
pub fn dilate(values: &mut [f32], covered: &[bool], width: u32, height: u32, passes: u32) {
    let filled = dilate_rect(values, covered, width as usize, height as usize, passes);
    fill_rest(values, covered, &filled);
}

/// Ring-by-ring fill of a `w × h` image, at most `passes` rings; returns
/// which texels hold a value (covered or filled). Each ring is computed from
/// the texels filled before it, so the result does not depend on scan order.
fn dilate_rect(values: &mut [f32], covered: &[bool], w: usize, h: usize, passes: u32) -> Vec<bool> {
    assert_eq!(values.len(), w * h, "dilate: values must be width × height");
    assert_eq!(
        covered.len(),
        w * h,
        "dilate: coverage must be width × height"
    );
    let mut filled = covered.to_vec();
    // visits the 8-neighbours of texel i
    let for_neighbours = |i: usize, f: &mut dyn FnMut(usize)| {
        let (x, y) = (i % w, i / w);
        let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
        let (y0, y1) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for ny in y0..=y1 {
            for nx in x0..=x1 {
                if nx != x || ny != y {
                    f(ny * w + nx);
                }
            }
        }
    };
    // the first ring: empty texels next to a covered one
    let mut queued = filled.clone();
    let mut ring: Vec<usize> = Vec::new();
    for i in 0..w * h {
        if !filled[i] {
            let mut near = false;
            for_neighbours(i, &mut |j| near |= filled[j]);
            if near {
                queued[i] = true;
                ring.push(i);
            }
        }
    }
    let mut new_values = Vec::new();
    let mut next = Vec::new();
    for _ in 0..passes {
        if ring.is_empty() {
            break;
        }
        new_values.clear();
        for &i in &ring {
            let (mut sum, mut n) = (0.0f32, 0u32);
            for_neighbours(i, &mut |j| {
                if filled[j] {
                    sum += values[j];
                    n += 1;
                }
            });
            new_values.push(sum / n.max(1) as f32);
        }
        for (&i, &v) in ring.iter().zip(&new_values) {
            values[i] = v;
            filled[i] = true;
        }
        next.clear();
        for &i in &ring {
            for_neighbours(i, &mut |j| {
                if !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            });
        }
        std::mem::swap(&mut ring, &mut next);
    }
    filled
}

/// Texels not `filled` get the mean of the `covered` ones (0 if none).
fn fill_rest(values: &mut [f32], covered: &[bool], filled: &[bool]) {
    let (mut sum, mut n) = (0.0f64, 0u64);
    for (v, &c) in values.iter().zip(covered) {
        if c {
            sum += *v as f64;
            n += 1;
        }
    }
    let mean = if n > 0 { (sum / n as f64) as f32 } else { 0.0 };
    for (v, f) in values.iter_mut().zip(filled) {
        if !f {
            *v = mean;
        }
    }
}

impl Atlas {
    /// Fills a page's uncovered texels: each chart slot from its own chart
    /// (nearest covered texel), then the texels outside every slot from the
    /// nearest slot, the rest with the page mean. `values` is row-major,
    /// `width × height` of the page.
    pub fn dilate_page(&self, scene: &Scene, page: u32, values: &mut [f32]) {
        let p = self.pages[page as usize];
        assert_eq!(
            values.len(),
            p.texels(),
            "dilate_page: values must be width × height"
        );
        dilate_page_with(
            values,
            &self.coverage(scene, page),
            &self.page_slots(page),
            [p.width, p.height],
            self.options.gutter_texels,
        );
    }

    /// The chart slots of a page, `[x, y, width, height]` in texels, for
    /// [`dilate_page_with`].
    pub fn page_slots(&self, page: u32) -> Vec<[u32; 4]> {
        self.charts_on_page(page)
            .map(|c| self.charts[c as usize].slot)
            .collect()
    }
}

/// [`Atlas::dilate_page`] without the scene: the page's coverage
/// ([`Atlas::coverage`]), its chart slots ([`Atlas::page_slots`]) and the
/// atlas's gutter, as kept beside a bake (relighting).
pub fn dilate_page_with(
    values: &mut [f32],
    covered: &[bool],
    slots: &[[u32; 4]],
    [width, height]: [u32; 2],
    gutter_texels: u32,
) {
    let (w, h) = (width as usize, height as usize);
    assert_eq!(
        values.len(),
        w * h,
        "dilate_page_with: values must be width × height"
    );
    assert_eq!(
        covered.len(),
        w * h,
        "dilate_page_with: coverage must be width × height"
    );
    let mut in_slot = vec![false; w * h];
    for &[sx, sy, sw, sh] in slots {
        let [sx, sy, sw, sh] = [sx, sy, sw, sh].map(|v| v as usize);
        let mut sub = vec![0.0f32; sw * sh];
        let mut mask = vec![false; sw * sh];
        for y in 0..sh {
            for x in 0..sw {
                sub[y * sw + x] = values[(sy + y) * w + sx + x];
                mask[y * sw + x] = covered[(sy + y) * w + sx + x];
            }
        }
        let filled = dilate_rect(&mut sub, &mask, sw, sh, u32::MAX);
        fill_rest(&mut sub, &mask, &filled);
        for y in 0..sh {
            for x in 0..sw {
                values[(sy + y) * w + sx + x] = sub[y * sw + x];
                in_slot[(sy + y) * w + sx + x] = true;
            }
        }
    }
    let filled = dilate_rect(values, &in_slot, w, h, gutter_texels);
    fill_rest(values, covered, &filled);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gutter_copies_the_nearest_chart() {
        // two covered columns 0 and 7 of an 8×8 page, values 1 and 5
        let s = 8;
        let mut v = vec![0.0; 64];
        let mut c = vec![false; 64];
        for y in 0..s {
            v[y * s] = 1.0;
            c[y * s] = true;
            v[y * s + 7] = 5.0;
            c[y * s + 7] = true;
        }
        dilate(&mut v, &c, 8, 8, 3);
        for y in 0..s {
            assert_eq!(
                &v[y * s..y * s + 8],
                &[1.0, 1.0, 1.0, 1.0, 5.0, 5.0, 5.0, 5.0]
            );
        }
    }

    #[test]
    fn texels_beyond_the_passes_get_the_mean() {
        let mut v = vec![0.0; 64];
        let mut c = vec![false; 64];
        v[0] = 2.0;
        c[0] = true;
        v[1] = 4.0;
        c[1] = true;
        dilate(&mut v, &c, 8, 8, 1);
        assert_eq!(v[63], 3.0);
        assert_eq!(v[8], 3.0);
    }
}

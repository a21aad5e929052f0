//! A uniform grid over 2D boxes (terrain triangles, footprint triangles):
//! which items may touch a query box, without looking at all of them.
//!
//! Layout: the items of each cell in one flat array (`items`), the cells'
//! starts in another (compressed rows), so a grid over a million triangles
//! is two `Vec<u32>` and nothing per cell but its start. The cell size
//! follows the items' own size (the square root of the mean box area), so
//! a typical item falls into a few cells and a query looks at a few cells;
//! building and querying stay linear in the items touched.

use glam::DVec2;

/// At most this many cell entries per item on average before the cells are
/// made coarser: a few huge items (a two-triangle terrain under a city of
/// small ones) would otherwise fill every cell.
const MAX_ENTRIES_PER_ITEM: usize = 16;

/// An axis-aligned 2D box, local metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Box2 {
    /// Smallest corner.
    pub lo: DVec2,
    /// Largest corner.
    pub hi: DVec2,
}

impl Box2 {
    /// The empty box that [`Box2::extend`] grows from.
    pub const EMPTY: Box2 = Box2 {
        lo: DVec2::splat(f64::INFINITY),
        hi: DVec2::splat(f64::NEG_INFINITY),
    };

    /// The box around `points`.
    pub fn around(points: impl IntoIterator<Item = DVec2>) -> Box2 {
        let mut b = Box2::EMPTY;
        for p in points {
            b.extend(p);
        }
        b
    }

    /// Grows the box to hold `p`.
    pub fn extend(&mut self, p: DVec2) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }

    /// The box grown by `margin` on every side.
    pub fn grown(self, margin: f64) -> Box2 {
        Box2 {
            lo: self.lo - DVec2::splat(margin),
            hi: self.hi + DVec2::splat(margin),
        }
    }

    /// True when the boxes share a point (closed boxes).
    pub fn touches(&self, other: &Box2) -> bool {
        self.lo.x <= other.hi.x
            && other.lo.x <= self.hi.x
            && self.lo.y <= other.hi.y
            && other.lo.y <= self.hi.y
    }

    /// True when no point was added (or a coordinate is not finite).
    pub fn is_empty(&self) -> bool {
        !(self.lo.x <= self.hi.x && self.lo.y <= self.hi.y)
    }

    /// Width times height.
    pub fn area(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            (self.hi.x - self.lo.x) * (self.hi.y - self.lo.y)
        }
    }
}

/// A uniform grid of cells, each listing the items whose box touches it.
#[derive(Debug, Clone)]
pub struct Grid {
    origin: DVec2,
    cell_m: f64,
    nx: usize,
    ny: usize,
    /// `starts[c]..starts[c + 1]` are cell `c`'s entries in `items`.
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    /// A grid over `boxes` (item `i` is `boxes[i]`); empty or non-finite
    /// boxes are left out.
    pub fn build(boxes: &[Box2]) -> Grid {
        let usable = || {
            boxes
                .iter()
                .filter(|b| !b.is_empty() && b.lo.is_finite() && b.hi.is_finite())
        };
        let mut all = Box2::EMPTY;
        let mut area = 0.0;
        let mut n = 0usize;
        for b in usable() {
            all.extend(b.lo);
            all.extend(b.hi);
            area += b.area();
            n += 1;
        }
        if n == 0 {
            return Grid {
                origin: DVec2::ZERO,
                cell_m: 1.0,
                nx: 0,
                ny: 0,
                starts: vec![0],
                items: Vec::new(),
            };
        }
        // cells about the size of a mean item, not more cells than items
        let extent = (all.hi - all.lo).max(DVec2::splat(1e-3));
        let mean = (area / n as f64).sqrt();
        let fewest = (extent.x * extent.y / n as f64).sqrt();
        let mut cell_m = mean.max(fewest).max(1e-3);
        loop {
            let (nx, ny) = Self::dims(extent, cell_m);
            let entries: usize = usable()
                .map(|b| {
                    let (x0, y0, x1, y1) = Self::span(all.lo, cell_m, nx, ny, b);
                    (x1 - x0 + 1) * (y1 - y0 + 1)
                })
                .sum();
            if entries <= MAX_ENTRIES_PER_ITEM * n || nx * ny <= 1 {
                return Self::fill(boxes, all.lo, cell_m, nx, ny, entries);
            }
            cell_m *= 2.0;
        }
    }

    fn dims(extent: DVec2, cell_m: f64) -> (usize, usize) {
        let nx = ((extent.x / cell_m).floor() as usize + 1).max(1);
        let ny = ((extent.y / cell_m).floor() as usize + 1).max(1);
        (nx, ny)
    }

    /// The inclusive cell range a box covers, clamped to the grid.
    fn span(
        origin: DVec2,
        cell_m: f64,
        nx: usize,
        ny: usize,
        b: &Box2,
    ) -> (usize, usize, usize, usize) {
        let cell = |v: f64, o: f64, n: usize| -> usize {
            let c = ((v - o) / cell_m).floor();
            if c <= 0.0 {
                0
            } else {
                (c as usize).min(n - 1)
            }
        };
        (
            cell(b.lo.x, origin.x, nx),
            cell(b.lo.y, origin.y, ny),
            cell(b.hi.x, origin.x, nx),
            cell(b.hi.y, origin.y, ny),
        )
    }

    fn fill(
        boxes: &[Box2],
        origin: DVec2,
        cell_m: f64,
        nx: usize,
        ny: usize,
        entries: usize,
    ) -> Grid {
        let usable = |b: &Box2| !b.is_empty() && b.lo.is_finite() && b.hi.is_finite();
        // count per cell, then prefix sums, then place
        let mut starts = vec![0u32; nx * ny + 1];
        for b in boxes.iter().filter(|b| usable(b)) {
            let (x0, y0, x1, y1) = Self::span(origin, cell_m, nx, ny, b);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    starts[y * nx + x + 1] += 1;
                }
            }
        }
        for c in 1..starts.len() {
            starts[c] += starts[c - 1];
        }
        let mut next = starts.clone();
        let mut items = vec![0u32; entries];
        for (i, b) in boxes.iter().enumerate().filter(|(_, b)| usable(b)) {
            let (x0, y0, x1, y1) = Self::span(origin, cell_m, nx, ny, b);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    items[next[c] as usize] = i as u32;
                    next[c] += 1;
                }
            }
        }
        Grid {
            origin,
            cell_m,
            nx,
            ny,
            starts,
            items,
        }
    }

    /// The side of a cell, metres.
    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// Cells of the grid (`nx × ny`).
    pub fn cells(&self) -> usize {
        self.nx * self.ny
    }

    /// The items of cell `c`.
    pub fn cell_items(&self, c: usize) -> &[u32] {
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// The cell that holds `p`, when it lies inside the grid.
    pub fn cell_of(&self, p: DVec2) -> Option<usize> {
        if self.nx == 0 {
            return None;
        }
        let x = ((p.x - self.origin.x) / self.cell_m).floor();
        let y = ((p.y - self.origin.y) / self.cell_m).floor();
        (x >= 0.0 && y >= 0.0 && (x as usize) < self.nx && (y as usize) < self.ny)
            .then(|| y as usize * self.nx + x as usize)
    }

    /// Every item whose cells touch `query`, each once, ascending, into
    /// `out` (cleared first). A superset: the caller tests the items.
    pub fn query(&self, query: &Box2, out: &mut Vec<u32>) {
        out.clear();
        if self.nx == 0 || query.is_empty() {
            return;
        }
        let all = Box2 {
            lo: self.origin,
            hi: self.origin + DVec2::new(self.nx as f64, self.ny as f64) * self.cell_m,
        };
        if !all.touches(query) {
            return;
        }
        let (x0, y0, x1, y1) = Self::span(self.origin, self.cell_m, self.nx, self.ny, query);
        for y in y0..=y1 {
            for x in x0..=x1 {
                out.extend_from_slice(self.cell_items(y * self.nx + x));
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(x0: f64, y0: f64, x1: f64, y1: f64) -> Box2 {
        Box2 {
            lo: DVec2::new(x0, y0),
            hi: DVec2::new(x1, y1),
        }
    }

    #[test]
    fn query_finds_every_touching_box_and_no_far_one() {
        let boxes: Vec<Box2> = (0..100)
            .map(|i| {
                let x = f64::from(i % 10) * 10.0;
                let y = f64::from(i / 10) * 10.0;
                b(x, y, x + 4.0, y + 4.0)
            })
            .collect();
        let grid = Grid::build(&boxes);
        let mut out = Vec::new();
        let q = b(12.0, 12.0, 25.0, 25.0);
        grid.query(&q, &mut out);
        let touching: Vec<u32> = (0..100u32)
            .filter(|&i| boxes[i as usize].touches(&q))
            .collect();
        for t in &touching {
            assert!(out.contains(t), "{t} missing");
        }
        assert!(
            out.len() < 20,
            "a query looks at a few cells, got {}",
            out.len()
        );
        grid.query(&b(500.0, 500.0, 600.0, 600.0), &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn a_huge_box_among_small_ones_keeps_the_grid_small() {
        let mut boxes: Vec<Box2> = (0..1000)
            .map(|i| {
                let x = f64::from(i % 40) * 2.0;
                let y = f64::from(i / 40) * 2.0;
                b(x, y, x + 1.0, y + 1.0)
            })
            .collect();
        boxes.push(b(-1.0, -1.0, 81.0, 51.0));
        boxes.push(Box2::EMPTY);
        let grid = Grid::build(&boxes);
        assert!(grid.items.len() <= MAX_ENTRIES_PER_ITEM * boxes.len());
        let mut out = Vec::new();
        grid.query(&b(10.0, 10.0, 10.5, 10.5), &mut out);
        assert!(out.contains(&1000), "the huge box is found");
        assert!(!out.contains(&1001), "the empty box is not");
    }
}

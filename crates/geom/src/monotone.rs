//! Sweep-line triangulation in O(n log n) for rings where ear clipping
//! runs out of its step budget (a million-spike star, long combs): the
//! polygon is cut into y-monotone pieces by one top-to-bottom sweep, and
//! each piece is triangulated in linear time (de Berg et al.,
//! *Computational Geometry*, 3rd ed., ch. 3: MakeMonotone and
//! TriangulateMonotonePolygon). Holes need no bridges: the sweep handles
//! them as it handles the exterior.
//!
//! - Order: a point is above another when its y is larger, or equal y and
//!   smaller x (a rotation by an infinitesimal angle, so horizontal edges
//!   need no special case).
//! - The sweep status (edges with the interior on their right, left to
//!   right where the sweep line crosses them) is a sorted list of blocks
//!   (`Status`): log n to find a place, at most `BLOCK` moves to insert
//!   or remove, so a million edges never move a million entries.
//! - The diagonals and the ring edges form a planar graph whose faces,
//!   walked with the interior on the left, are the monotone pieces.
//!
//! Every triangle corner is an input vertex (no Steiner points). The
//! algorithm assumes a simple polygon with holes inside and apart; on other
//! input (self-intersections, touching rings, repeated points) it either
//! returns `None` or triangles that the caller's area check refuses.

use std::cmp::Ordering;

use glam::DVec2;

/// Entries per block of the sweep status before it is split in two.
const BLOCK: usize = 512;

/// Twice the signed area of (a, b, c): positive when counter-clockwise.
fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// The sweep order: `p` comes before `q` (is above it).
fn above(p: DVec2, q: DVec2) -> bool {
    p.y > q.y || (p.y == q.y && p.x < q.x)
}

/// What a vertex is to the sweep (de Berg, section 3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Start,
    Split,
    End,
    Merge,
    /// On the left boundary: the interior lies to its right.
    RegularLeft,
    /// On the right boundary: the interior lies to its left.
    RegularRight,
}

/// The polygon as one vertex array: each vertex knows the next one around
/// its ring, exterior counter-clockwise and holes clockwise (the interior
/// on the left of every edge). Edge `i` runs from vertex `i` to `next[i]`.
struct Rings {
    p: Vec<DVec2>,
    id: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
}

impl Rings {
    fn new(rings: &[Vec<(u32, DVec2)>]) -> Option<Rings> {
        let total: usize = rings.iter().map(Vec::len).sum();
        if total > u32::MAX as usize / 2 {
            return None;
        }
        let mut r = Rings {
            p: Vec::with_capacity(total),
            id: Vec::with_capacity(total),
            next: Vec::with_capacity(total),
            prev: Vec::with_capacity(total),
        };
        for (k, ring) in rings.iter().enumerate() {
            if ring.len() < 3 {
                return None;
            }
            let o = ring[0].1;
            let twice_area: f64 = (0..ring.len())
                .map(|i| (ring[i].1 - o).perp_dot(ring[(i + 1) % ring.len()].1 - o))
                .sum();
            let forward = (twice_area > 0.0) == (k == 0);
            let start = r.p.len() as u32;
            let m = ring.len() as u32;
            let order: Box<dyn Iterator<Item = &(u32, DVec2)>> = if forward {
                Box::new(ring.iter())
            } else {
                Box::new(ring.iter().rev())
            };
            for (j, &(id, p)) in order.enumerate() {
                let j = j as u32;
                r.p.push(p);
                r.id.push(id);
                r.next.push(start + (j + 1) % m);
                r.prev.push(start + (j + m - 1) % m);
            }
        }
        Some(r)
    }

    fn kind(&self, v: usize) -> Kind {
        let (p, q, n) = (
            self.p[self.prev[v] as usize],
            self.p[v],
            self.p[self.next[v] as usize],
        );
        let convex = orient(p, q, n) > 0.0;
        match (above(q, p), above(q, n)) {
            (true, true) if convex => Kind::Start,
            (true, true) => Kind::Split,
            (false, false) if convex => Kind::End,
            (false, false) => Kind::Merge,
            // coming down from above: the left boundary
            (false, true) => Kind::RegularLeft,
            (true, false) => Kind::RegularRight,
        }
    }

    /// The upper and lower end of edge `e`.
    fn ends(&self, e: u32) -> (DVec2, DVec2) {
        let (a, b) = (self.p[e as usize], self.p[self.next[e as usize] as usize]);
        if above(a, b) {
            (a, b)
        } else {
            (b, a)
        }
    }

    /// Whether edge `e` (in the status) passes strictly left of point `q`.
    fn left_of(&self, e: u32, q: DVec2) -> bool {
        let (u, l) = self.ends(e);
        // walking down the edge, q lies on the right
        orient(u, l, q) > 0.0
    }
}

/// The sweep status: edge ids left to right, in blocks of at most
/// 2 × [`BLOCK`].
#[derive(Default)]
struct Status {
    blocks: Vec<Vec<u32>>,
}

impl Status {
    /// (block, index) of the first edge for which `left` is false, or the
    /// end; `left` must hold for a prefix of the edges.
    fn partition(&self, left: impl Fn(u32) -> bool) -> (usize, usize) {
        let b = self
            .blocks
            .partition_point(|blk| blk.last().is_some_and(|&e| left(e)));
        if b == self.blocks.len() {
            return (b, 0);
        }
        (b, self.blocks[b].partition_point(|&e| left(e)))
    }

    fn insert(&mut self, at: (usize, usize), e: u32) {
        let (b, i) = at;
        if self.blocks.is_empty() {
            self.blocks.push(vec![e]);
            return;
        }
        let (b, i) = if b == self.blocks.len() {
            (b - 1, self.blocks[b - 1].len())
        } else {
            (b, i)
        };
        let blk = &mut self.blocks[b];
        blk.insert(i, e);
        if blk.len() > 2 * BLOCK {
            let tail = blk.split_off(BLOCK);
            self.blocks.insert(b + 1, tail);
        }
    }

    fn remove(&mut self, at: (usize, usize)) {
        let (b, i) = at;
        self.blocks[b].remove(i);
        if self.blocks[b].is_empty() {
            self.blocks.remove(b);
        }
    }

    fn get(&self, at: (usize, usize)) -> Option<u32> {
        self.blocks.get(at.0)?.get(at.1).copied()
    }

    /// The position just before `at`.
    fn before(&self, at: (usize, usize)) -> Option<(usize, usize)> {
        let (b, i) = at;
        if i > 0 {
            return Some((b, i - 1));
        }
        let b = b.checked_sub(1)?;
        Some((b, self.blocks[b].len().checked_sub(1)?))
    }

    /// The position just after `at`.
    fn after(&self, at: (usize, usize)) -> (usize, usize) {
        let (b, i) = at;
        if i + 1 < self.blocks[b].len() {
            (b, i + 1)
        } else {
            (b + 1, 0)
        }
    }
}

/// Triangulates `rings` (exterior first, then holes; any orientation).
/// Returns index triples of the input's ids, counter-clockwise, or `None`
/// when the sweep met something a simple polygon cannot have.
pub fn triangulate_monotone(rings: &[Vec<(u32, DVec2)>]) -> Option<Vec<[u32; 3]>> {
    let r = Rings::new(rings)?;
    let n = r.p.len();
    if r.p.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let diagonals = make_monotone(&r)?;
    let pieces = Pieces::new(&r, &diagonals)?;
    let mut out = Vec::with_capacity(n + 2 * rings.len());
    pieces.triangulate(&r, &mut out)?;
    Some(out)
}

/// The sweep: diagonals (vertex pairs) that cut the polygon into y-monotone
/// pieces.
fn make_monotone(r: &Rings) -> Option<Vec<[u32; 2]>> {
    let n = r.p.len();
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by(|&a, &b| {
        let (p, q) = (r.p[a as usize], r.p[b as usize]);
        q.y.total_cmp(&p.y)
            .then(p.x.total_cmp(&q.x))
            .then(a.cmp(&b))
    });
    let kinds: Vec<Kind> = (0..n).map(|v| r.kind(v)).collect();
    let mut helper = vec![u32::MAX; n];
    let mut status = Status::default();
    let mut diagonals = Vec::new();

    // the position of edge `e`, which ends at `q`, in the status
    let find = |status: &Status, e: u32, q: DVec2| -> Option<(usize, usize)> {
        let mut at = status.partition(|f| r.left_of(f, q));
        // edges through q (e among them) are neither left nor right of it
        for _ in 0..8 {
            let f = status.get(at)?;
            if f == e {
                return Some(at);
            }
            at = status.after(at);
        }
        None
    };
    // the edge directly left of `q`
    let left_edge = |status: &Status, q: DVec2| -> Option<(usize, usize)> {
        status.before(status.partition(|f| r.left_of(f, q)))
    };
    let is_merge = |v: u32| v != u32::MAX && kinds[v as usize] == Kind::Merge;

    for &v in &order {
        let vi = v as usize;
        let q = r.p[vi];
        let e_prev = r.prev[vi];
        match kinds[vi] {
            Kind::Start => {
                let at = status.partition(|f| r.left_of(f, q));
                status.insert(at, v);
                helper[vi] = v;
            }
            Kind::End => {
                let h = helper[e_prev as usize];
                if is_merge(h) {
                    diagonals.push([v, h]);
                }
                let at = find(&status, e_prev, q)?;
                status.remove(at);
            }
            Kind::Split => {
                let at = left_edge(&status, q)?;
                let e = status.get(at)?;
                diagonals.push([v, helper[e as usize]]);
                helper[e as usize] = v;
                let at = status.partition(|f| r.left_of(f, q));
                status.insert(at, v);
                helper[vi] = v;
            }
            Kind::Merge => {
                let h = helper[e_prev as usize];
                if is_merge(h) {
                    diagonals.push([v, h]);
                }
                let at = find(&status, e_prev, q)?;
                status.remove(at);
                let at = left_edge(&status, q)?;
                let e = status.get(at)?;
                if is_merge(helper[e as usize]) {
                    diagonals.push([v, helper[e as usize]]);
                }
                helper[e as usize] = v;
            }
            Kind::RegularLeft => {
                let h = helper[e_prev as usize];
                if is_merge(h) {
                    diagonals.push([v, h]);
                }
                let at = find(&status, e_prev, q)?;
                status.remove(at);
                // the edge below takes the removed one's place
                status.insert(at, v);
                helper[vi] = v;
            }
            Kind::RegularRight => {
                let at = left_edge(&status, q)?;
                let e = status.get(at)?;
                if is_merge(helper[e as usize]) {
                    diagonals.push([v, helper[e as usize]]);
                }
                helper[e as usize] = v;
            }
        }
    }
    // a diagonal to no helper, or a loop: not a simple polygon
    if diagonals
        .iter()
        .any(|d| d[1] == u32::MAX || d[0] == d[1] || r.p[d[0] as usize] == r.p[d[1] as usize])
    {
        return None;
    }
    Some(diagonals)
}

/// The planar graph of ring edges and diagonals: at each vertex its
/// neighbours sorted counter-clockwise by direction, in one array.
struct Pieces {
    /// Neighbours of vertex v: `nbr[start[v]..start[v + 1]]`.
    start: Vec<u32>,
    nbr: Vec<u32>,
}

/// Counter-clockwise order of directions, starting at +x.
fn angle_cmp(a: DVec2, b: DVec2) -> Ordering {
    let half = |d: DVec2| u8::from(!(d.y > 0.0 || (d.y == 0.0 && d.x > 0.0)));
    half(a).cmp(&half(b)).then_with(|| {
        let c = a.perp_dot(b);
        if c > 0.0 {
            Ordering::Less
        } else if c < 0.0 {
            Ordering::Greater
        } else {
            Ordering::Equal
        }
    })
}

impl Pieces {
    fn new(r: &Rings, diagonals: &[[u32; 2]]) -> Option<Pieces> {
        let n = r.p.len();
        let mut degree = vec![2u32; n];
        for d in diagonals {
            degree[d[0] as usize] += 1;
            degree[d[1] as usize] += 1;
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut sum = 0u32;
        start.push(0);
        for d in &degree {
            sum = sum.checked_add(*d)?;
            start.push(sum);
        }
        let mut fill: Vec<u32> = start[..n].to_vec();
        let mut nbr = vec![0u32; sum as usize];
        let mut put = |a: u32, b: u32| {
            nbr[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
        };
        for v in 0..n as u32 {
            put(v, r.next[v as usize]);
            put(v, r.prev[v as usize]);
        }
        for d in diagonals {
            put(d[0], d[1]);
            put(d[1], d[0]);
        }
        for v in 0..n {
            let o = r.p[v];
            let s = &mut nbr[start[v] as usize..start[v + 1] as usize];
            s.sort_unstable_by(|&a, &b| {
                angle_cmp(r.p[a as usize] - o, r.p[b as usize] - o).then(a.cmp(&b))
            });
            // two neighbours in one direction: the graph is not planar here
            if s.windows(2).any(|w| {
                w[0] == w[1]
                    || angle_cmp(r.p[w[0] as usize] - o, r.p[w[1] as usize] - o) == Ordering::Equal
            }) {
                return None;
            }
        }
        Some(Pieces { start, nbr })
    }

    /// Index in `nbr` of the entry for neighbour `w` of vertex `v`.
    fn slot(&self, r: &Rings, v: u32, w: u32) -> Option<usize> {
        let (s, e) = (
            self.start[v as usize] as usize,
            self.start[v as usize + 1] as usize,
        );
        let o = r.p[v as usize];
        let d = r.p[w as usize] - o;
        let list = &self.nbr[s..e];
        let k = list.partition_point(|&x| {
            angle_cmp(r.p[x as usize] - o, d).then(x.cmp(&w)) == Ordering::Less
        });
        (list.get(k) == Some(&w)).then_some(s + k)
    }

    /// Walks every face with the interior on its left and triangulates it.
    fn triangulate(&self, r: &Rings, out: &mut Vec<[u32; 3]>) -> Option<()> {
        let n = r.p.len();
        // half-edge v -> nbr[k] is entry k; v -> prev(v) has the outside on
        // its left and is never walked
        let mut done = vec![false; self.nbr.len()];
        let mut face: Vec<u32> = Vec::new();
        for v in 0..n as u32 {
            for k in self.start[v as usize] as usize..self.start[v as usize + 1] as usize {
                if done[k] || self.nbr[k] == r.prev[v as usize] {
                    continue;
                }
                face.clear();
                let (mut a, mut at) = (v, k);
                loop {
                    if done[at] || face.len() > n {
                        return None;
                    }
                    done[at] = true;
                    face.push(a);
                    let b = self.nbr[at];
                    // the next edge leaves b just clockwise of the way back to a
                    let back = self.slot(r, b, a)?;
                    let (s, e) = (
                        self.start[b as usize] as usize,
                        self.start[b as usize + 1] as usize,
                    );
                    let next = if back == s { e - 1 } else { back - 1 };
                    if self.nbr[next] == r.prev[b as usize] && self.nbr[next] != a {
                        // the walk would leave the polygon
                        return None;
                    }
                    a = b;
                    at = next;
                    if at == k {
                        break;
                    }
                }
                triangulate_piece(r, &face, out)?;
            }
        }
        Some(())
    }
}

/// Triangulates one y-monotone piece given counter-clockwise (de Berg,
/// section 3.3): vertices top to bottom, a stack of those not yet cut off.
fn triangulate_piece(r: &Rings, face: &[u32], out: &mut Vec<[u32; 3]>) -> Option<()> {
    let m = face.len();
    if m < 3 {
        return None;
    }
    let pt = |v: u32| r.p[v as usize];
    let top = (0..m).min_by(|&a, &b| sweep_cmp(r, face[a], face[b]))?;
    let bottom = (0..m).max_by(|&a, &b| sweep_cmp(r, face[a], face[b]))?;
    // counter-clockwise from the top runs down the left chain to the
    // bottom, then up the right chain; merge the two by the sweep order
    let left: Vec<u32> = (0..m)
        .map(|i| face[(top + i) % m])
        .take((bottom + m - top) % m + 1)
        .collect();
    let right: Vec<u32> = (0..m)
        .map(|i| face[(top + m - i) % m])
        .take((top + m - bottom) % m + 1)
        .collect();
    let monotone = |c: &[u32]| c.windows(2).all(|w| above(pt(w[0]), pt(w[1])));
    if !monotone(&left) || !monotone(&right) {
        return None;
    }
    // (vertex, on the left chain) top to bottom; top and bottom once each
    let mut sorted: Vec<(u32, bool)> = Vec::with_capacity(m);
    let (mut i, mut j) = (0, 1);
    while i < left.len() || j + 1 < right.len() {
        let take_left =
            j + 1 >= right.len() || (i < left.len() && above(pt(left[i]), pt(right[j])));
        if take_left {
            sorted.push((left[i], true));
            i += 1;
        } else {
            sorted.push((right[j], false));
            j += 1;
        }
    }
    if sorted.len() != m {
        return None;
    }
    let mut ccw = |a: u32, b: u32, c: u32| {
        if orient(pt(a), pt(b), pt(c)) >= 0.0 {
            out.push([r.id[a as usize], r.id[b as usize], r.id[c as usize]]);
        } else {
            out.push([r.id[a as usize], r.id[c as usize], r.id[b as usize]]);
        }
    };
    let mut stack: Vec<(u32, bool)> = vec![sorted[0], sorted[1]];
    for &(u, u_left) in &sorted[2..m - 1] {
        let &(_, top_left) = stack.last()?;
        if u_left != top_left {
            // the other chain: fan from u to the whole stack
            let last = *stack.last()?;
            for w in stack.windows(2) {
                ccw(u, w[0].0, w[1].0);
            }
            stack.clear();
            stack.push(last);
            stack.push((u, u_left));
        } else {
            let mut last = stack.pop()?;
            while let Some(&s) = stack.last() {
                // the diagonal u - s lies inside when `last` is convex
                let inside = if u_left {
                    orient(pt(s.0), pt(last.0), pt(u)) > 0.0
                } else {
                    orient(pt(u), pt(last.0), pt(s.0)) > 0.0
                };
                if !inside {
                    break;
                }
                ccw(s.0, last.0, u);
                last = stack.pop()?;
            }
            stack.push(last);
            stack.push((u, u_left));
        }
    }
    let (u, _) = sorted[m - 1];
    for w in stack.windows(2) {
        ccw(u, w[0].0, w[1].0);
    }
    Some(())
}

fn sweep_cmp(r: &Rings, a: u32, b: u32) -> Ordering {
    let (p, q) = (r.p[a as usize], r.p[b as usize]);
    q.y.total_cmp(&p.y)
        .then(p.x.total_cmp(&q.x))
        .then(a.cmp(&b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(pts: &[(f64, f64)], first: u32) -> Vec<(u32, DVec2)> {
        pts.iter()
            .enumerate()
            .map(|(i, &(x, y))| (first + i as u32, DVec2::new(x, y)))
            .collect()
    }

    /// Signed and absolute area of the triangles (twice).
    fn areas(rings: &[Vec<(u32, DVec2)>], tris: &[[u32; 3]]) -> (f64, f64) {
        let p = |i: u32| {
            rings
                .iter()
                .flatten()
                .find(|q| q.0 == i)
                .map(|q| q.1)
                .unwrap()
        };
        tris.iter().fold((0.0, 0.0), |(s, a), t| {
            let x = orient(p(t[0]), p(t[1]), p(t[2]));
            (s + x, a + x.abs())
        })
    }

    fn twice_area(r: &[(u32, DVec2)]) -> f64 {
        (0..r.len())
            .map(|i| (r[i].1 - r[0].1).perp_dot(r[(i + 1) % r.len()].1 - r[0].1))
            .sum::<f64>()
    }

    fn covers(rings: &[Vec<(u32, DVec2)>]) -> Vec<[u32; 3]> {
        let tris = triangulate_monotone(rings).expect("triangulated");
        let want = twice_area(&rings[0]).abs()
            - rings[1..].iter().map(|h| twice_area(h).abs()).sum::<f64>();
        let (s, a) = areas(rings, &tris);
        assert!((s - want).abs() <= 1e-9 * want, "signed {s} vs {want}");
        assert!((a - want).abs() <= 1e-9 * want, "overlap: {a} vs {want}");
        let n: usize = rings.iter().map(Vec::len).sum();
        assert_eq!(tris.len(), n + 2 * (rings.len() - 1) - 2);
        tris
    }

    #[test]
    fn squares_combs_and_horizontal_edges() {
        covers(&[ring(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], 0)]);
        // clockwise input, a comb of teeth pointing down (merge vertices)
        // and up (split vertices), all edges horizontal or vertical
        let mut comb = vec![(0.0, 0.0)];
        for k in 0..10 {
            let x = k as f64 * 2.0;
            comb.extend([
                (x + 1.0, 0.0),
                (x + 1.0, 5.0),
                (x + 2.0, 5.0),
                (x + 2.0, 0.0),
            ]);
        }
        comb.extend([(21.0, 0.0), (21.0, -3.0), (0.0, -3.0)]);
        covers(&[ring(&comb, 0)]);
        comb.reverse();
        covers(&[ring(&comb, 0)]);
        let flipped: Vec<(f64, f64)> = comb.iter().map(|&(x, y)| (x, -y)).collect();
        covers(&[ring(&flipped, 0)]);
    }

    #[test]
    fn holes_in_either_orientation() {
        let ext = ring(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)], 0);
        let h1 = ring(&[(1.0, 1.0), (3.0, 1.0), (3.0, 3.0), (1.0, 3.0)], 4);
        let h2 = ring(&[(6.0, 6.0), (6.0, 8.0), (8.0, 8.0), (8.0, 6.0)], 8);
        let h3 = ring(&[(5.0, 1.0), (9.0, 4.0), (5.0, 3.0)], 12);
        covers(&[ext, h1, h2, h3]);
    }

    #[test]
    fn stars_spirals_and_jagged_rings() {
        for n in [6, 7, 50, 1001, 20_000] {
            let star: Vec<(f64, f64)> = (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    let r = if k % 2 == 0 { 1000.0 } else { 500.0 };
                    (r * a.cos(), r * a.sin())
                })
                .collect();
            covers(&[ring(&star, 0)]);
        }
        // a spiral strip: deeply nested, every vertex regular or turning
        let turns = 5.0;
        let m = 400;
        let mut spiral: Vec<(f64, f64)> = (0..m)
            .map(|k| {
                let t = turns * std::f64::consts::TAU * k as f64 / m as f64;
                let r = 10.0 + 3.0 * t;
                (r * t.cos(), r * t.sin())
            })
            .collect();
        let inner: Vec<(f64, f64)> = (0..m)
            .rev()
            .map(|k| {
                let t = turns * std::f64::consts::TAU * k as f64 / m as f64;
                let r = 8.0 + 3.0 * t;
                (r * t.cos(), r * t.sin())
            })
            .collect();
        spiral.extend(inner);
        covers(&[ring(&spiral, 0)]);
    }

    #[test]
    fn random_stars_with_holes_far_from_the_origin() {
        // jagged rings around a UTM-sized centre, with star-shaped holes in
        // a grid inside the exterior's inner radius, either orientation
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut f = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..60 {
            let c = DVec2::new(390_000.0 + f() * 1000.0, 5_819_000.0 + f() * 1000.0);
            let n = 8 + case * 37;
            let mut id = 0u32;
            let mut star =
                |centre: DVec2, r0: f64, r1: f64, n: usize, f: &mut dyn FnMut() -> f64| {
                    let mut pts: Vec<(u32, DVec2)> = (0..n)
                        .map(|k| {
                            let a = std::f64::consts::TAU * (k as f64 + 0.8 * f()) / n as f64;
                            let r = r0 + (r1 - r0) * f();
                            id += 1;
                            (id - 1, centre + r * DVec2::new(a.cos(), a.sin()))
                        })
                        .collect();
                    if f() < 0.5 {
                        pts.reverse();
                    }
                    pts
                };
            let mut rings = vec![star(c, 600.0, 1000.0, n, &mut f)];
            for i in -2..=2 {
                for j in -2..=2 {
                    if (i + j + case as i32) % 3 == 0 {
                        let h = c + DVec2::new(i as f64 * 150.0, j as f64 * 150.0);
                        rings.push(star(h, 30.0, 60.0, 5 + case % 11, &mut f));
                    }
                }
            }
            covers(&rings);
        }
    }

    #[test]
    fn broken_rings_never_panic() {
        // crossing rings, repeated points, holes outside or touching: the
        // answer may be None or triangles the caller's area check refuses
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut f = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f64 / (1u64 << 24) as f64
        };
        for round in 0..2000 {
            let k = 3 + round % 9;
            let grid = if round % 2 == 0 { 4.0 } else { 1000.0 };
            let mut rings = Vec::new();
            let mut id = 0;
            for _ in 0..1 + round % 3 {
                let pts: Vec<(f64, f64)> = (0..k)
                    .map(|_| ((f() * grid).floor(), (f() * grid).floor()))
                    .collect();
                rings.push(ring(&pts, id));
                id += k as u32;
            }
            let _ = triangulate_monotone(&rings);
        }
    }
}

//! Ear clipping with hole bridging, after mapbox/earcut (ISC licence, v3
//! logic) ported to f64 and an index arena. Rings of more than 80 vertices
//! use earcut's z-order hash for the ear test (a 50 000-vertex ring takes
//! tens of milliseconds instead of tens of seconds).
//!
//! Rings come in as 2D points tagged with their original vertex index; the
//! exterior is walked counter-clockwise and holes clockwise whatever their
//! input orientation. Triangles come out counter-clockwise as index triples.
//! Bridges between holes and the exterior reuse existing vertices, so no new
//! point is ever made. Degenerate input (collinear runs, repeated points,
//! touching holes) is handled by the same passes as in earcut: filter
//! collinear points, cure local self-intersections, split the polygon along
//! a valid diagonal. The work is bounded by a step budget of about
//! 8 n log2 n (loop turns and points looked at; see `step_budget`); when it runs out
//! or some ring could not be joined, [`earcut`] returns `None` and the caller
//! falls back (see [`crate::fallback`]).

use glam::DVec2;

/// One vertex of the doubly linked ring list.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// Original vertex index.
    i: u32,
    x: f64,
    y: f64,
    prev: usize,
    next: usize,
    /// z-order curve value (0 until indexed).
    z: u32,
    prev_z: usize,
    next_z: usize,
    removed: bool,
}

/// No node (end of the z-order list).
const NONE: usize = usize::MAX;

/// Maps coordinates onto the 15-bit grid of the z-order curve.
#[derive(Debug, Clone, Copy)]
struct Hash {
    min_x: f64,
    min_y: f64,
    inv_size: f64,
}

struct Arena {
    n: Vec<Node>,
    out: Vec<[u32; 3]>,
    /// Steps left before we give up: loop turns and points looked at by
    /// the ear test. It guards against endless loops and the quadratic cases
    /// of ear clipping (long thin ears over thousands of points, as in a
    /// star with a million spikes); a clean polygon needs far fewer.
    budget: std::cell::Cell<u64>,
    failed: bool,
    hash: Option<Hash>,
}

/// Triangulates `rings` (exterior first, then holes). Returns index
/// triples, counter-clockwise in the 2D plane, or `None` when the algorithm
/// gave up or left part of the polygon untriangulated.
pub fn earcut(rings: &[Vec<(u32, DVec2)>]) -> Option<Vec<[u32; 3]>> {
    let total: usize = rings.iter().map(Vec::len).sum();
    let mut a = Arena {
        n: Vec::with_capacity(total + 2 * rings.len()),
        out: Vec::with_capacity(total),
        budget: std::cell::Cell::new(step_budget(total)),
        failed: false,
        hash: None,
    };
    let outer = a.linked_list(rings.first()?, true)?;
    if a.n[outer].next == a.n[outer].prev {
        return None;
    }
    let outer = if rings.len() > 1 {
        a.eliminate_holes(&rings[1..], outer)?
    } else {
        outer
    };
    if total > 80 {
        let ext = &rings[0];
        let (mut lo, mut hi) = (ext[0].1, ext[0].1);
        for &(_, p) in ext {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let size = (hi.x - lo.x).max(hi.y - lo.y);
        if size > 0.0 && size.is_finite() {
            a.hash = Some(Hash {
                min_x: lo.x,
                min_y: lo.y,
                inv_size: 32767.0 / size,
            });
        }
    }
    a.run(outer);
    (!a.failed).then_some(a.out)
}

/// Twice the signed area of triangle (p, q, r) with earcut's sign:
/// negative for counter-clockwise.
fn area(p: &Node, q: &Node, r: &Node) -> f64 {
    (q.y - p.y) * (r.x - q.x) - (q.x - p.x) * (r.y - q.y)
}

fn equals(p: &Node, q: &Node) -> bool {
    p.x == q.x && p.y == q.y
}

#[allow(clippy::too_many_arguments)]
fn point_in_triangle(
    ax: f64,
    ay: f64,
    bx: f64,
    by: f64,
    cx: f64,
    cy: f64,
    px: f64,
    py: f64,
) -> bool {
    (cx - px) * (ay - py) >= (ax - px) * (cy - py)
        && (ax - px) * (by - py) >= (bx - px) * (ay - py)
        && (bx - px) * (cy - py) >= (cx - px) * (by - py)
}

/// Interleaves the bits of the grid coordinates (holes and later rings may
/// stray slightly outside the exterior's box: clamped).
fn z_order(x: f64, y: f64, h: &Hash) -> u32 {
    let spread = |v: f64| -> u32 {
        let mut v = ((v * h.inv_size).clamp(0.0, 32767.0)) as u32;
        v = (v | (v << 8)) & 0x00FF_00FF;
        v = (v | (v << 4)) & 0x0F0F_0F0F;
        v = (v | (v << 2)) & 0x3333_3333;
        (v | (v << 1)) & 0x5555_5555
    };
    spread(x - h.min_x) | (spread(y - h.min_y) << 1)
}

fn sign(v: f64) -> i8 {
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// True when q lies in the bounding box of segment p–r (collinear case).
fn on_segment(p: &Node, q: &Node, r: &Node) -> bool {
    q.x <= p.x.max(r.x) && q.x >= p.x.min(r.x) && q.y <= p.y.max(r.y) && q.y >= p.y.min(r.y)
}

fn intersects(p1: &Node, q1: &Node, p2: &Node, q2: &Node) -> bool {
    let o1 = sign(area(p1, q1, p2));
    let o2 = sign(area(p1, q1, q2));
    let o3 = sign(area(p2, q2, p1));
    let o4 = sign(area(p2, q2, q1));
    (o1 != o2 && o3 != o4)
        || (o1 == 0 && on_segment(p1, p2, q1))
        || (o2 == 0 && on_segment(p1, q2, q1))
        || (o3 == 0 && on_segment(p2, p1, q2))
        || (o4 == 0 && on_segment(p2, q1, q2))
}

/// Steps allowed for `n` vertices: 8 n (log2 n + 1) plus a floor of 2^22
/// for small rings. Clean rings need a few steps a vertex (the ring of the
/// example's courtyard, the shared data's largest polygons); a million
/// spikes get 168 M steps, some seconds, before the caller's fallback.
pub(crate) fn step_budget(n: usize) -> u64 {
    let n = n as u64 + 16;
    let log = u64::from(64 - n.leading_zeros());
    8 * n * (log + 1) + (1 << 22)
}

impl Arena {
    fn tick(&mut self) -> bool {
        if self.charge(1) {
            true
        } else {
            self.failed = true;
            false
        }
    }

    /// Takes `steps` from the budget; false when it runs out (the next
    /// [`tick`](Self::tick) then fails the run).
    fn charge(&self, steps: u64) -> bool {
        let left = self.budget.get();
        if left < steps {
            self.budget.set(0);
            return false;
        }
        self.budget.set(left - steps);
        true
    }

    fn node(&self, i: usize) -> &Node {
        &self.n[i]
    }

    fn next(&self, i: usize) -> usize {
        self.n[i].next
    }

    fn prev(&self, i: usize) -> usize {
        self.n[i].prev
    }

    fn area3(&self, p: usize, q: usize, r: usize) -> f64 {
        area(&self.n[p], &self.n[q], &self.n[r])
    }

    fn insert(&mut self, i: u32, p: DVec2, last: Option<usize>) -> usize {
        let id = self.n.len();
        let mut node = Node {
            i,
            x: p.x,
            y: p.y,
            prev: id,
            next: id,
            z: 0,
            prev_z: NONE,
            next_z: NONE,
            removed: false,
        };
        if let Some(l) = last {
            let ln = self.n[l].next;
            node.next = ln;
            node.prev = l;
            self.n.push(node);
            self.n[ln].prev = id;
            self.n[l].next = id;
        } else {
            self.n.push(node);
        }
        id
    }

    fn remove(&mut self, p: usize) {
        let (pr, nx) = (self.n[p].prev, self.n[p].next);
        self.n[nx].prev = pr;
        self.n[pr].next = nx;
        let (pz, nz) = (self.n[p].prev_z, self.n[p].next_z);
        if pz != NONE {
            self.n[pz].next_z = nz;
        }
        if nz != NONE {
            self.n[nz].prev_z = pz;
        }
        self.n[p].removed = true;
    }

    /// Sorts the ring's nodes into a z-order list (earcut's indexCurve).
    fn index_curve(&mut self, start: usize, h: &Hash) {
        let mut p = start;
        loop {
            if self.n[p].z == 0 {
                self.n[p].z = z_order(self.n[p].x, self.n[p].y, h);
            }
            self.n[p].prev_z = self.n[p].prev;
            self.n[p].next_z = self.n[p].next;
            p = self.n[p].next;
            if p == start {
                break;
            }
        }
        let pz = self.n[p].prev_z;
        self.n[pz].next_z = NONE;
        self.n[p].prev_z = NONE;
        self.sort_linked(p);
    }

    /// Simon Tatham's merge sort of the z list by z value.
    fn sort_linked(&mut self, list: usize) {
        let mut list = list;
        let mut in_size = 1usize;
        loop {
            let mut p = list;
            list = NONE;
            let mut tail = NONE;
            let mut merges = 0;
            while p != NONE {
                merges += 1;
                let mut q = p;
                let mut p_size = 0;
                for _ in 0..in_size {
                    p_size += 1;
                    q = self.n[q].next_z;
                    if q == NONE {
                        break;
                    }
                }
                let mut q_size = in_size;
                while p_size > 0 || (q_size > 0 && q != NONE) {
                    let e;
                    if p_size != 0 && (q_size == 0 || q == NONE || self.n[p].z <= self.n[q].z) {
                        e = p;
                        p = self.n[p].next_z;
                        p_size -= 1;
                    } else {
                        e = q;
                        q = self.n[q].next_z;
                        q_size -= 1;
                    }
                    if tail != NONE {
                        self.n[tail].next_z = e;
                    } else {
                        list = e;
                    }
                    self.n[e].prev_z = tail;
                    tail = e;
                }
                p = q;
            }
            if tail != NONE {
                self.n[tail].next_z = NONE;
            }
            in_size *= 2;
            if merges <= 1 {
                return;
            }
        }
    }

    /// The ear test through the z-order hash: only points whose z value
    /// lies within the triangle's box are looked at.
    fn is_ear_hashed(&self, ear: usize, h: &Hash) -> bool {
        let looked = std::cell::Cell::new(0u64);
        let ear = self.ear_scan(ear, h, &looked);
        self.charge(looked.get());
        ear
    }

    /// [`is_ear_hashed`](Self::is_ear_hashed), counting the points looked at.
    fn ear_scan(&self, ear: usize, h: &Hash, looked: &std::cell::Cell<u64>) -> bool {
        let (a, b, c) = (self.prev(ear), ear, self.next(ear));
        if self.area3(a, b, c) >= 0.0 {
            return false;
        }
        let (na, nb, nc) = (self.node(a), self.node(b), self.node(c));
        let (x0, x1) = (na.x.min(nb.x).min(nc.x), na.x.max(nb.x).max(nc.x));
        let (y0, y1) = (na.y.min(nb.y).min(nc.y), na.y.max(nb.y).max(nc.y));
        let min_z = z_order(x0, y0, h);
        let max_z = z_order(x1, y1, h);
        let blocks = |p: usize| -> bool {
            looked.set(looked.get() + 1);
            let np = self.node(p);
            np.x >= x0
                && np.x <= x1
                && np.y >= y0
                && np.y <= y1
                && p != a
                && p != c
                && !(na.x == np.x && na.y == np.y)
                && point_in_triangle(na.x, na.y, nb.x, nb.y, nc.x, nc.y, np.x, np.y)
                && self.area3(np.prev, p, np.next) >= 0.0
        };
        let mut p = nb.prev_z;
        let mut n = nb.next_z;
        while p != NONE && self.n[p].z >= min_z && n != NONE && self.n[n].z <= max_z {
            if blocks(p) {
                return false;
            }
            p = self.n[p].prev_z;
            if blocks(n) {
                return false;
            }
            n = self.n[n].next_z;
        }
        while p != NONE && self.n[p].z >= min_z {
            if blocks(p) {
                return false;
            }
            p = self.n[p].prev_z;
        }
        while n != NONE && self.n[n].z <= max_z {
            if blocks(n) {
                return false;
            }
            n = self.n[n].next_z;
        }
        true
    }

    /// Builds a circular list, counter-clockwise for the exterior and
    /// clockwise for holes (in earcut's sign convention).
    fn linked_list(&mut self, ring: &[(u32, DVec2)], exterior: bool) -> Option<usize> {
        if ring.is_empty() {
            return None;
        }
        let mut twice_area = 0.0;
        for k in 0..ring.len() {
            let a = ring[k].1;
            let b = ring[(k + 1) % ring.len()].1;
            twice_area += a.x * b.y - b.x * a.y;
        }
        let forward = (twice_area > 0.0) == exterior;
        let mut last = None;
        if forward {
            for &(i, p) in ring {
                last = Some(self.insert(i, p, last));
            }
        } else {
            for &(i, p) in ring.iter().rev() {
                last = Some(self.insert(i, p, last));
            }
        }
        let mut last = last?;
        let nx = self.next(last);
        if nx != last && equals(self.node(last), self.node(nx)) {
            self.remove(last);
            last = nx;
        }
        Some(last)
    }

    /// Removes repeated and collinear points between `start` and `end`.
    fn filter_points(&mut self, start: usize, end: Option<usize>) -> usize {
        let mut end = end.unwrap_or(start);
        let mut p = start;
        loop {
            if !self.tick() {
                return end;
            }
            let mut again = false;
            let (pr, nx) = (self.prev(p), self.next(p));
            if equals(self.node(p), self.node(nx)) || self.area3(pr, p, nx) == 0.0 {
                self.remove(p);
                p = pr;
                end = pr;
                if p == self.next(p) {
                    break;
                }
                again = true;
            } else {
                p = nx;
            }
            if !again && p == end {
                break;
            }
        }
        end
    }

    /// The main loop, with earcut's three recovery passes. Recursion is an
    /// explicit stack so that polygons with thousands of vertices cannot
    /// overflow the thread's stack.
    fn run(&mut self, start: usize) {
        let mut work: Vec<(usize, u8)> = vec![(start, 0)];
        while let Some((mut ear, pass)) = work.pop() {
            if self.failed {
                return;
            }
            if pass == 0 {
                if let Some(h) = self.hash {
                    self.index_curve(ear, &h);
                }
            }
            let mut stop = ear;
            while self.prev(ear) != self.next(ear) {
                if !self.tick() {
                    return;
                }
                let (pr, nx) = (self.prev(ear), self.next(ear));
                let is_ear = match self.hash {
                    Some(h) => self.is_ear_hashed(ear, &h),
                    None => self.is_ear(ear),
                };
                if is_ear {
                    self.out.push([self.n[pr].i, self.n[ear].i, self.n[nx].i]);
                    self.remove(ear);
                    ear = self.next(nx);
                    stop = ear;
                    continue;
                }
                ear = nx;
                if ear == stop {
                    match pass {
                        0 => {
                            let e = self.filter_points(ear, None);
                            work.push((e, 1));
                        }
                        1 => {
                            let e = self.filter_points(ear, None);
                            let e = self.cure_local_intersections(e);
                            work.push((e, 2));
                        }
                        _ => {
                            if !self.split(ear, &mut work) {
                                // No diagonal left: part of the polygon
                                // would be lost.
                                self.failed = true;
                                return;
                            }
                        }
                    }
                    break;
                }
            }
        }
    }

    fn is_ear(&self, ear: usize) -> bool {
        let (a, b, c) = (self.prev(ear), ear, self.next(ear));
        if self.area3(a, b, c) >= 0.0 {
            return false; // reflex or flat
        }
        let (na, nb, nc) = (self.node(a), self.node(b), self.node(c));
        let (x0, x1) = (na.x.min(nb.x).min(nc.x), na.x.max(nb.x).max(nc.x));
        let (y0, y1) = (na.y.min(nb.y).min(nc.y), na.y.max(nb.y).max(nc.y));
        let mut p = nc.next;
        while p != a {
            let np = self.node(p);
            if np.x >= x0
                && np.x <= x1
                && np.y >= y0
                && np.y <= y1
                && !(na.x == np.x && na.y == np.y)
                && point_in_triangle(na.x, na.y, nb.x, nb.y, nc.x, nc.y, np.x, np.y)
                && self.area3(np.prev, p, np.next) >= 0.0
            {
                return false;
            }
            p = np.next;
        }
        true
    }

    /// Cuts off bow-ties: a–p–p.next–b where a–p crosses p.next–b.
    fn cure_local_intersections(&mut self, start: usize) -> usize {
        let mut start = start;
        let mut p = start;
        loop {
            if !self.tick() {
                return p;
            }
            let a = self.prev(p);
            let b = self.next(self.next(p));
            if !equals(self.node(a), self.node(b))
                && intersects(
                    self.node(a),
                    self.node(p),
                    self.node(self.next(p)),
                    self.node(b),
                )
                && self.locally_inside(a, b)
                && self.locally_inside(b, a)
            {
                self.out.push([self.n[a].i, self.n[p].i, self.n[b].i]);
                let pn = self.next(p);
                self.remove(p);
                self.remove(pn);
                p = b;
                start = b;
            }
            p = self.next(p);
            if p == start {
                break;
            }
        }
        self.filter_points(p, None)
    }

    /// Splits the ring along the first valid diagonal and queues both halves.
    fn split(&mut self, start: usize, work: &mut Vec<(usize, u8)>) -> bool {
        let mut a = start;
        loop {
            let mut b = self.next(self.next(a));
            while b != self.prev(a) {
                if !self.tick() {
                    return false;
                }
                if self.n[a].i != self.n[b].i && self.is_valid_diagonal(a, b) {
                    let c = self.split_polygon(a, b);
                    let an = self.next(a);
                    let a2 = self.filter_points(a, Some(an));
                    let cn = self.next(c);
                    let c2 = self.filter_points(c, Some(cn));
                    work.push((c2, 0));
                    work.push((a2, 0));
                    return true;
                }
                b = self.next(b);
            }
            a = self.next(a);
            if a == start {
                return false;
            }
        }
    }

    fn is_valid_diagonal(&self, a: usize, b: usize) -> bool {
        let (na, nb) = (self.node(a), self.node(b));
        self.node(na.next).i != nb.i
            && self.node(na.prev).i != nb.i
            && !self.intersects_polygon(a, b)
            && ((self.locally_inside(a, b)
                && self.locally_inside(b, a)
                && self.middle_inside(a, b)
                && (self.area3(na.prev, a, nb.prev) != 0.0 || self.area3(a, nb.prev, b) != 0.0))
                || (equals(na, nb)
                    && self.area3(na.prev, a, na.next) > 0.0
                    && self.area3(nb.prev, b, nb.next) > 0.0))
    }

    fn intersects_polygon(&self, a: usize, b: usize) -> bool {
        let (ia, ib) = (self.n[a].i, self.n[b].i);
        let mut p = a;
        loop {
            let np = self.node(p);
            let nn = self.node(np.next);
            if np.i != ia
                && nn.i != ia
                && np.i != ib
                && nn.i != ib
                && intersects(np, nn, self.node(a), self.node(b))
            {
                return true;
            }
            p = np.next;
            if p == a {
                return false;
            }
        }
    }

    fn locally_inside(&self, a: usize, b: usize) -> bool {
        let na = self.node(a);
        if self.area3(na.prev, a, na.next) < 0.0 {
            self.area3(a, b, na.next) >= 0.0 && self.area3(a, na.prev, b) >= 0.0
        } else {
            self.area3(a, b, na.prev) < 0.0 || self.area3(a, na.next, b) < 0.0
        }
    }

    fn middle_inside(&self, a: usize, b: usize) -> bool {
        let (na, nb) = (self.node(a), self.node(b));
        let (px, py) = ((na.x + nb.x) / 2.0, (na.y + nb.y) / 2.0);
        let mut inside = false;
        let mut p = a;
        loop {
            let np = self.node(p);
            let nn = self.node(np.next);
            if ((np.y > py) != (nn.y > py))
                && nn.y != np.y
                && (px < (nn.x - np.x) * (py - np.y) / (nn.y - np.y) + np.x)
            {
                inside = !inside;
            }
            p = np.next;
            if p == a {
                return inside;
            }
        }
    }

    /// Links a to b with a two-way bridge; returns the copy of b on the
    /// other side. The copies carry the same original index: no new vertex.
    fn split_polygon(&mut self, a: usize, b: usize) -> usize {
        let (na, nb) = (self.n[a], self.n[b]);
        let a2 = self.n.len();
        let b2 = a2 + 1;
        let an = na.next;
        let bp = nb.prev;
        self.n.push(Node {
            prev: b2,
            next: an,
            prev_z: NONE,
            next_z: NONE,
            removed: false,
            ..na
        });
        self.n.push(Node {
            prev: bp,
            next: a2,
            prev_z: NONE,
            next_z: NONE,
            removed: false,
            ..nb
        });
        self.n[a].next = b;
        self.n[b].prev = a;
        self.n[an].prev = a2;
        self.n[bp].next = b2;
        b2
    }

    fn eliminate_holes(&mut self, holes: &[Vec<(u32, DVec2)>], outer: usize) -> Option<usize> {
        let mut queue = Vec::with_capacity(holes.len());
        for h in holes {
            let list = self.linked_list(h, false)?;
            if list == self.next(list) {
                return None;
            }
            queue.push(self.leftmost(list));
        }
        queue.sort_by(|&a, &b| {
            let (na, nb) = (self.node(a), self.node(b));
            na.x.total_cmp(&nb.x).then(na.y.total_cmp(&nb.y))
        });
        let mut outer = outer;
        for h in queue {
            outer = self.eliminate_hole(h, outer)?;
            if self.failed {
                return None;
            }
        }
        // Filtering may have removed the node we hold; walk to a live one.
        let mut guard = self.n.len();
        while self.n[outer].removed && guard > 0 {
            outer = self.n[outer].next;
            guard -= 1;
        }
        (!self.n[outer].removed).then_some(outer)
    }

    fn leftmost(&self, start: usize) -> usize {
        let mut p = start;
        let mut best = start;
        loop {
            let (np, nb) = (self.node(p), self.node(best));
            if np.x < nb.x || (np.x == nb.x && np.y < nb.y) {
                best = p;
            }
            p = np.next;
            if p == start {
                return best;
            }
        }
    }

    fn eliminate_hole(&mut self, hole: usize, outer: usize) -> Option<usize> {
        let bridge = self.find_hole_bridge(hole, outer)?;
        let reverse = self.split_polygon(bridge, hole);
        let rn = self.next(reverse);
        self.filter_points(reverse, Some(rn));
        let bn = self.next(bridge);
        Some(self.filter_points(bridge, Some(bn)))
    }

    /// David Eberly's hole bridge: cast a ray left from the hole's leftmost
    /// point, take the nearest edge hit, then the visible vertex of smallest
    /// angle inside the triangle hole point – hit – edge end.
    fn find_hole_bridge(&self, hole: usize, outer: usize) -> Option<usize> {
        let nh = *self.node(hole);
        let (hx, hy) = (nh.x, nh.y);
        let mut qx = f64::NEG_INFINITY;
        let mut m = None;
        let mut p = outer;
        if equals(&nh, self.node(p)) {
            return Some(p);
        }
        loop {
            let np = self.node(p);
            let nn = self.node(np.next);
            if equals(&nh, nn) {
                return Some(np.next);
            } else if hy <= np.y && hy >= nn.y && nn.y != np.y {
                let x = np.x + (hy - np.y) * (nn.x - np.x) / (nn.y - np.y);
                if x <= hx && x > qx {
                    qx = x;
                    let cand = if np.x < nn.x { p } else { np.next };
                    if x == hx {
                        return Some(cand);
                    }
                    m = Some(cand);
                }
            }
            p = np.next;
            if p == outer {
                break;
            }
        }
        let mut m = m?;
        let stop = m;
        let (mx, my) = (self.node(m).x, self.node(m).y);
        let mut tan_min = f64::INFINITY;
        p = m;
        loop {
            let np = self.node(p);
            let (ax, cx) = if hy < my { (hx, qx) } else { (qx, hx) };
            if hx >= np.x
                && np.x >= mx
                && hx != np.x
                && point_in_triangle(ax, hy, mx, my, cx, hy, np.x, np.y)
            {
                let tan = (hy - np.y).abs() / (hx - np.x);
                let nm = self.node(m);
                if self.locally_inside(p, hole)
                    && (tan < tan_min
                        || (tan == tan_min
                            && (np.x > nm.x
                                || (np.x == nm.x && self.sector_contains_sector(m, p)))))
                {
                    m = p;
                    tan_min = tan;
                }
            }
            p = self.next(p);
            if p == stop {
                return Some(m);
            }
        }
    }

    fn sector_contains_sector(&self, m: usize, p: usize) -> bool {
        let (nm, np) = (self.node(m), self.node(p));
        self.area3(nm.prev, m, np.prev) < 0.0 && self.area3(np.next, m, nm.prev) < 0.0
    }
}

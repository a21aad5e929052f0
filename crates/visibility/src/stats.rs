//! Work counters of the traversal.

/// What a traversal did. Plain counters: each thread keeps its own and the
/// caller adds them up ([`TraceStats::merge`]), so counting costs an add.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TraceStats {
    /// Rays traced.
    pub rays: u64,
    /// 4-wide BVH nodes visited.
    pub nodes_visited: u64,
    /// 4-triangle leaf packs tested.
    pub packs_tested: u64,
}

impl TraceStats {
    /// Adds another thread's or batch's counts.
    pub fn merge(&mut self, other: TraceStats) {
        self.rays += other.rays;
        self.nodes_visited += other.nodes_visited;
        self.packs_tested += other.packs_tested;
    }
}

impl std::ops::Add for TraceStats {
    type Output = TraceStats;
    fn add(mut self, other: TraceStats) -> TraceStats {
        self.merge(other);
        self
    }
}

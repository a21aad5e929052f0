//! Progress of long work, reported by the library and drawn by the binary
//! (a bar with rate and ETA on a terminal, nothing in pipes and CI).

/// Receives progress. Called from worker threads, so `Sync`.
pub trait Progress: Sync {
    /// A new stage starts; `total` units of work (0: unknown, no bar).
    fn stage(&self, name: &str, total: u64);
    /// `done` units of the current stage are finished.
    fn set(&self, done: u64);
    /// The current stage is finished.
    fn done(&self);
    /// Whether the caller wants the work stopped: checked between stages
    /// (before the BVH, the atlas, the bake and the writing), which then
    /// end with [`crate::Error::Cancelled`] and write nothing.
    fn cancelled(&self) -> bool {
        false
    }
}

/// [`crate::Error::Cancelled`] if `progress` says so.
pub fn check(progress: &dyn Progress) -> Result<(), crate::Error> {
    if progress.cancelled() {
        Err(crate::Error::Cancelled)
    } else {
        Ok(())
    }
}

/// Progress that shows nothing (tests, `--quiet`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Progress for Quiet {
    fn stage(&self, _name: &str, _total: u64) {}
    fn set(&self, _done: u64) {}
    fn done(&self) {}
}

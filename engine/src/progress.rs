//! Progress reporting and cancellation for long work (loading folders, evaluating batches).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Watches long work: told how far it got, asked whether to stop.
pub trait Observer: Sync {
    /// `done` of `total` steps finished; `what` names the current step.
    fn progress(&self, _done: u64, _total: u64, _what: &str) {}
    /// Whether the user asked to stop; checked between steps.
    fn cancelled(&self) -> bool {
        false
    }
}

/// An observer that reports nothing and never cancels.
pub struct Silent;
impl Observer for Silent {}

/// A cancel flag shared between a worker and whoever may cancel it (UI button, Ctrl-C).
#[derive(Clone, Default, Debug)]
pub struct CancelFlag(Arc<AtomicBool>);

impl CancelFlag {
    /// Asks the work to stop at its next check.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
    /// Whether [`CancelFlag::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl Observer for CancelFlag {
    fn cancelled(&self) -> bool {
        self.is_cancelled()
    }
}

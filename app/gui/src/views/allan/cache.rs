//! The reports computed so far, by sequence and signal: one computed at a time on a worker,
//! or at once for an export, and forgotten when their sequence is no longer loaded.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use driftlab_engine::allan::{self, AllanReport, AllanSignal};

use crate::platform::jobs::Job;
use crate::model::workspace::{SequenceData, Workspace};

/// A cached report's key: the sequence's id, and whether it is of the signal (not the error).
type Key = (u64, bool);

/// The Allan reports computed so far, by sequence id and signal, and the one being computed.
#[derive(Default)]
pub struct AllanCache {
    reports: HashMap<Key, Arc<AllanReport>>,
    job: Option<(Key, Job<Option<AllanReport>>)>,
}

fn key(id: u64, signal: AllanSignal) -> Key {
    (id, signal == AllanSignal::Raw)
}

impl AllanCache {
    /// The report of `data` for `signal`: at once when computed before (or when `now`, as an
    /// export wants); otherwise `None`, with a worker started that wakes `repaint` when done.
    pub fn report(
        &mut self,
        data: &Arc<SequenceData>,
        signal: AllanSignal,
        repaint: Option<&egui::Context>,
        now: bool,
    ) -> Option<Arc<AllanReport>> {
        self.poll();
        let k = key(data.id, signal);
        if let Some(r) = self.reports.get(&k) {
            return Some(r.clone());
        }
        let prepared = data.prepared.as_ref()?;
        if now {
            let r = Arc::new(allan::of_prepared(prepared, signal));
            self.reports.insert(k, r.clone());
            return Some(r);
        }
        // One at a time: a sequence asked for meanwhile starts when the frame after it ends.
        if self.job.is_none() {
            let data = data.clone();
            let job =
                Job::start("Allan deviation", repaint.cloned(), move |_| data.prepared.as_ref().map(|p| allan::of_prepared(p, signal)));
            self.job = Some((k, job));
        }
        None
    }

    /// The report of sequence `id` for `signal`, if computed.
    pub fn cached(&self, id: u64, signal: AllanSignal) -> Option<Arc<AllanReport>> {
        self.reports.get(&key(id, signal)).cloned()
    }

    /// Takes the worker's result when it has ended.
    pub fn poll(&mut self) {
        let Some((k, job)) = self.job.as_mut() else { return };
        if let Some(result) = job.poll() {
            if let Some(r) = result {
                self.reports.insert(*k, Arc::new(r));
            }
            self.job = None;
        } else if job.is_finished() {
            self.job = None;
        }
    }

    /// Waits for the worker (tests and headless use).
    pub fn wait(&mut self, timeout: Duration) {
        if let Some((k, mut job)) = self.job.take() {
            if let Some(Some(r)) = job.wait(timeout) {
                self.reports.insert(k, Arc::new(r));
            }
        }
    }

    /// Whether a worker is computing.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Forgets the reports of sequences no longer loaded (each re-evaluation has a new id).
    pub fn retain_loaded(&mut self, ws: &Workspace) {
        if self.reports.len() > ws.entries.len() {
            self.reports.retain(|(id, _), _| ws.entries.iter().any(|e| e.id == *id));
        }
    }
}

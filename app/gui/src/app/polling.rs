//! What arrives between frames: finished jobs (loads, evaluations, the teaching flight, the
//! calibrators, a Rerun recording), files from the inbox and drops; and waiting for them.

use super::{DriftlabApp, Level, Message};
use crate::model::workspace::Opened;
use crate::platform::inbox;

impl DriftlabApp {
    /// Whether a job is running.
    pub fn busy(&self) -> bool {
        self.job.is_some()
            || self.fleet.busy()
            || self.teaching.busy()
            || self.calibrators.busy()
            || self.rerun_job.is_some()
            || self.views.busy()
            || self.teaching.allan.busy()
    }

    /// Takes the results of finished jobs into the workspace. Call every frame.
    pub fn poll_jobs(&mut self, now_s: f64) {
        let (files, errors) = inbox::take();
        self.messages.extend(errors.into_iter().map(|text| Message { level: Level::Error, text }));
        // Model folders (zips of one, loose model files) go to the calibrators, the rest opens.
        let sorted = inbox::sort(files);
        self.messages.extend(sorted.failed.into_iter().map(|text| Message { level: Level::Error, text }));
        for model in sorted.models {
            self.calibrators.start_load_files(&self.backend, model, self.repaint.clone());
        }
        self.open_files(sorted.open);
        self.fleet.poll(&mut self.messages, &mut self.settings.view);
        if let Some(job) = self.job.as_mut() {
            if let Some(opened) = job.poll() {
                self.job = None;
                self.absorb(opened, false);
            } else if job.is_finished() {
                self.job = None;
                self.messages.push(Message { level: Level::Error, text: "the worker stopped without a result".into() });
            }
        }
        if let Some(opened) = self.teaching.poll(now_s, &self.backend, self.repaint.clone()) {
            self.absorb(opened, true);
        }
        self.calibrators.poll();
        self.messages.append(&mut self.calibrators.messages);
        if std::mem::take(&mut self.teaching.nn_changed) {
            self.calibrators.reevaluate = true;
        }
        // After the running load or evaluation, not instead of it: cancelling it would lose what
        // it was opening, and sequences it evaluated before NN changed are evaluated again here.
        if self.calibrators.reevaluate && self.job.is_none() {
            self.calibrators.reevaluate = false;
            if !self.workspace.is_empty() {
                self.reevaluate();
            }
        }
        if let Some(job) = self.rerun_job.as_mut() {
            if let Some(result) = job.poll() {
                self.rerun_job = None;
                self.messages.push(match result {
                    Ok(text) => Message { level: Level::Info, text },
                    Err(e) => Message { level: Level::Error, text: format!("Open in Rerun: {e:#}") },
                });
            }
        }
    }

    /// Waits (up to `timeout`) for running loads and the teaching worker, then takes their
    /// results: for tests and headless use.
    pub fn wait_idle(&mut self, timeout: std::time::Duration) {
        if let Some(mut job) = self.job.take() {
            if let Some(opened) = job.wait(timeout) {
                self.absorb(opened, false);
            }
        }
        if self.teaching.dirty_since.take().is_some() {
            self.teaching.start(&self.backend, self.repaint.clone());
        }
        if let Some(opened) = self.teaching.wait(timeout) {
            self.absorb(opened, true);
        }
        self.views.wait(timeout);
        self.teaching.allan.wait(timeout);
        self.fleet.wait(timeout, &mut self.messages, &mut self.settings.view);
    }

    pub(super) fn absorb(&mut self, opened: Opened, select_first: bool) {
        self.messages.extend(opened.messages());
        for p in &opened.opened_paths {
            self.settings.remember(p.clone());
        }
        let keep = self.selected_name().map(str::to_string);
        let first = opened.sequences.first().map(|s| s.name().to_string());
        if opened.sequences.is_empty() {
            return;
        }
        self.workspace.add(opened.sequences);
        self.settle_frames = 3;
        let want = if select_first || keep.is_none() { first } else { keep };
        let want = want.or_else(|| self.settings.selected.clone());
        if let Some(name) = want {
            self.select(&name);
        }
        self.selected = self.selected.min(self.workspace.entries.len().saturating_sub(1));
    }

    #[cfg(target_arch = "wasm32")]
    pub(super) fn take_dropped_files(&mut self, ctx: &egui::Context) {
        // The web gives file names and bytes (read asynchronously into the inbox), no paths.
        inbox::read_dropped(ctx.input(|i| i.raw.dropped_files.clone()));
    }

    #[cfg(not(target_arch = "wasm32"))]
    pub(super) fn take_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped =
            ctx.input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty()).collect());
        let (model_folders, data) = inbox::route_dropped(dropped);
        for path in model_folders {
            self.calibrators.start_load(&self.backend, path, self.repaint.clone());
        }
        if !data.is_empty() {
            self.open_paths(data);
        }
    }
}

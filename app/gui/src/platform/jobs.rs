//! Work off the UI thread: a [`Job`] handle with live progress, a cancel flag and the result.
//!
//! Natively a job runs on its own thread. A browser page has one thread, so there a job runs in
//! steps ([`Job::stepped`]), as many as fit in [`STEP_BUDGET_MS`] per frame from [`Job::poll`]:
//! the page draws the progress bar and answers the cancel button between frames.

use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};

use driftlab_engine::progress::{CancelFlag, Observer};

/// Runs `work` on a thread of its own.
#[cfg(not(target_arch = "wasm32"))]
fn spawn(name: &str, work: impl FnOnce() + Send + 'static) {
    let spawned = std::thread::Builder::new().name(format!("driftlab-{name}")).spawn(work);
    if let Err(e) = spawned {
        // Without a thread there is nobody to send the result: say so rather than hang.
        eprintln!("could not start worker {name}: {e}");
    }
}

/// Milliseconds of a job's steps per frame on the web: a frame of software WebGL in headless
/// Chromium costs about 0.2 s, so one step per frame spent most of the time drawing (NN of the
/// first flight took 4 s); steps of at most about 50 ms keep the page answering within 0.15 s.
#[cfg(target_arch = "wasm32")]
pub const STEP_BUDGET_MS: f64 = 100.0;

/// One step of a job: `Some` with the result when it is done.
#[cfg(target_arch = "wasm32")]
type Stepper<T> = Box<dyn FnMut(&JobObserver) -> Option<T>>;

/// How far a job got, as its observer last heard.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Progress {
    /// Steps done.
    pub done: u64,
    /// Steps in all (0 while unknown).
    pub total: u64,
    /// The current step, as the engine names it.
    pub what: String,
    /// Points of a live curve (e.g. a training loss), `(step, value)`.
    pub curve: Vec<[f64; 2]>,
}

impl Progress {
    /// Fraction done, 0 to 1 (0 while the total is unknown).
    pub fn fraction(&self) -> f32 {
        if self.total == 0 {
            0.0
        } else {
            (self.done as f64 / self.total as f64).clamp(0.0, 1.0) as f32
        }
    }
}

/// The observer a worker gives the engine: records progress, answers the cancel flag, and wakes
/// the UI so the progress bar moves.
#[derive(Clone)]
pub struct JobObserver {
    progress: Arc<Mutex<Progress>>,
    cancel: CancelFlag,
    repaint: Option<egui::Context>,
    /// Added to `done` and `total`: lets one bar span several engine calls (load, then evaluate).
    offset: (u64, u64),
}

impl JobObserver {
    /// The same observer with its steps shifted by `done` and `extra_total` (for a later stage).
    pub fn stage(&self, done: u64, extra_total: u64) -> JobObserver {
        JobObserver { offset: (done, extra_total), ..self.clone() }
    }
    /// Appends a point to the job's live curve.
    pub fn push_curve(&self, step: f64, value: f64) {
        if let Ok(mut p) = self.progress.lock() {
            p.curve.push([step, value]);
        }
        self.wake();
    }
    /// Whether the job was asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.is_cancelled()
    }
    fn wake(&self) {
        if let Some(ctx) = &self.repaint {
            ctx.request_repaint();
        }
    }
}

impl Observer for JobObserver {
    fn progress(&self, done: u64, total: u64, what: &str) {
        if let Ok(mut p) = self.progress.lock() {
            p.done = done + self.offset.0;
            p.total = total + self.offset.0 + self.offset.1;
            p.what = what.to_string();
        }
        self.wake();
    }
    fn cancelled(&self) -> bool {
        self.cancel.is_cancelled()
    }
}

/// A running piece of work that ends in a `T`.
pub struct Job<T> {
    /// What the job does, for the status bar ("Loading", "Evaluating").
    pub title: String,
    progress: Arc<Mutex<Progress>>,
    cancel: CancelFlag,
    rx: Receiver<T>,
    finished: bool,
    /// On the web: the steps still to run, one per [`Job::poll`].
    #[cfg(target_arch = "wasm32")]
    stepper: Option<(Stepper<T>, JobObserver, mpsc::Sender<T>)>,
}

impl<T: Send + 'static> Job<T> {
    /// Starts `work` with an observer; `repaint` is woken on progress and when it ends. On the
    /// web it is a single step, run by the first [`Job::poll`] (after the frame that started it).
    pub fn start(title: &str, repaint: Option<egui::Context>, work: impl FnOnce(&JobObserver) -> T + Send + 'static) -> Job<T> {
        let mut work = Some(work);
        Job::stepped(title, repaint, move |obs| work.take().map(|w| w(obs)))
    }

    /// Starts work that runs in steps: `step` is called until it returns the result. Natively
    /// the steps run back to back on a thread; on the web, one per [`Job::poll`].
    pub fn stepped(title: &str, repaint: Option<egui::Context>, step: impl FnMut(&JobObserver) -> Option<T> + Send + 'static) -> Job<T> {
        let progress = Arc::new(Mutex::new(Progress::default()));
        let cancel = CancelFlag::default();
        let observer = JobObserver { progress: progress.clone(), cancel: cancel.clone(), repaint, offset: (0, 0) };
        let (tx, rx) = mpsc::channel();
        #[cfg(not(target_arch = "wasm32"))]
        let job = {
            let mut step = step;
            spawn(title, move || {
                let result = loop {
                    if let Some(result) = step(&observer) {
                        break result;
                    }
                };
                // The receiver is gone only when the UI dropped the job: nobody wants the result.
                let _ = tx.send(result);
                observer.wake();
            });
            Job { title: title.to_string(), progress, cancel, rx, finished: false }
        };
        #[cfg(target_arch = "wasm32")]
        let job = {
            observer.wake();
            let stepper: Stepper<T> = Box::new(step);
            Job { title: title.to_string(), progress, cancel, rx, finished: false, stepper: Some((stepper, observer, tx)) }
        };
        job
    }

    /// On the web: runs steps for up to [`STEP_BUDGET_MS`], and hands on the result after the last.
    #[cfg(target_arch = "wasm32")]
    fn run_step(&mut self) {
        let start = js_sys::Date::now();
        while let Some((step, observer, tx)) = self.stepper.as_mut() {
            if let Some(result) = step(observer) {
                let _ = tx.send(result);
                self.stepper = None;
                return;
            }
            if js_sys::Date::now() - start >= STEP_BUDGET_MS || observer.cancelled() {
                // Come back next frame for the next steps.
                observer.wake();
                return;
            }
        }
    }

    /// The result, once the work has ended (returned once).
    pub fn poll(&mut self) -> Option<T> {
        if self.finished {
            return None;
        }
        #[cfg(target_arch = "wasm32")]
        self.run_step();
        match self.rx.try_recv() {
            Ok(value) => {
                self.finished = true;
                Some(value)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.finished = true;
                None
            }
        }
    }

    /// Waits for the result (tests and headless use; never on the UI thread of the window).
    pub fn wait(&mut self, timeout: std::time::Duration) -> Option<T> {
        if self.finished {
            return None;
        }
        #[cfg(target_arch = "wasm32")]
        while self.stepper.is_some() {
            self.run_step();
        }
        let value = self.rx.recv_timeout(timeout).ok();
        self.finished = value.is_some();
        value
    }

    /// Whether the worker has ended and its result was taken.
    pub fn is_finished(&self) -> bool {
        self.finished
    }
}

impl<T> Job<T> {
    /// A copy of the progress so far.
    pub fn progress(&self) -> Progress {
        self.progress.lock().map(|p| p.clone()).unwrap_or_default()
    }
    /// Asks the work to stop at its next check.
    pub fn cancel(&self) {
        self.cancel.cancel();
    }
    /// Whether [`Job::cancel`] was called.
    pub fn is_cancelling(&self) -> bool {
        self.cancel.is_cancelled()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn job_reports_progress_and_result() {
        let mut job = Job::start("test", None, |obs| {
            obs.progress(1, 2, "half");
            42
        });
        assert_eq!(job.wait(Duration::from_secs(5)), Some(42));
        let p = job.progress();
        assert_eq!((p.done, p.total, p.what.as_str()), (1, 2, "half"));
        assert!(job.is_finished());
        assert_eq!(job.poll(), None);
    }

    #[test]
    fn cancel_reaches_the_worker() {
        let (go_tx, go_rx) = mpsc::channel::<()>();
        let mut job = Job::start("test", None, move |obs| {
            let _ = go_rx.recv();
            obs.cancelled()
        });
        job.cancel();
        assert!(job.is_cancelling());
        let _ = go_tx.send(());
        assert_eq!(job.wait(Duration::from_secs(5)), Some(true));
    }

    #[test]
    fn a_stepped_job_runs_until_its_result() {
        let mut job = Job::stepped("test", None, {
            let mut n = 0;
            move |obs: &JobObserver| {
                n += 1;
                obs.progress(n, 3, "step");
                (n == 3).then_some(n * 10)
            }
        });
        assert_eq!(job.wait(Duration::from_secs(5)), Some(30));
        assert_eq!(job.progress().done, 3);
    }

    #[test]
    fn stages_add_up_on_one_bar() {
        let mut job = Job::start("test", None, |obs| {
            obs.stage(3, 0).progress(1, 2, "second stage");
        });
        job.wait(Duration::from_secs(5));
        let p = job.progress();
        assert_eq!((p.done, p.total), (4, 5));
    }
}

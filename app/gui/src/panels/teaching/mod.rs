//! Teaching mode: sliders for the sensor error model of a 60 s synthetic flight; every change is
//! regenerated and evaluated on a worker (debounced) and every view updates, so a student sees
//! how 0.01 rad/s of gyroscope bias becomes metres of position error. "Train NN for this unit"
//! trains the calibrators on a few short flights of the sliders' unit, on a worker, so that the
//! lesson "a calibrator learns one unit" can be seen both ways.
//!
//! Here the state, the debounce and the regeneration on a worker; "Train NN for this unit" in
//! `retrain`, the dashboard in `dashboard`, the sliders in `panel`.

mod dashboard;
mod panel;
mod retrain;

use std::sync::Arc;

use driftlab_engine::dataset::synthetic::SyntheticConfig;

use crate::model::calibrators::{CalibratorBackend, CalibratorInfo};
use crate::model::workspace::{Opened, Opening, Source};
use crate::platform::jobs::Job;
use crate::plot::decimate::LineCache;
use crate::views::allan::AllanCache;

pub use dashboard::{nn_worse_note, top_view_ui};
pub use retrain::retrain_for_unit;

/// Name of the teaching flight in the sequence list.
pub const TEACHING_NAME: &str = "teaching (synthetic, 60 s)";

/// Seconds without a change before the flight is regenerated.
pub const DEBOUNCE_S: f64 = 0.25;

/// The flight of teaching mode: a 60 s ADIS16448-like flight.
pub fn teaching_config() -> SyntheticConfig {
    SyntheticConfig { name: TEACHING_NAME.to_string(), duration_s: 60.0, ..SyntheticConfig::adis16448(7) }
}

/// Flights of the sliders' unit that "Train NN for this unit" trains on.
pub const RETRAIN_FLIGHTS: u64 = 3;
/// Length of each of those flights, s: short, so that an epoch takes a fraction of a second.
pub const RETRAIN_FLIGHT_S: f64 = 20.0;
/// Epochs of the gyroscope network, then of the accelerometer network: enough to learn a
/// constant bias, scale and misalignment, few enough for seconds to tens of seconds on two cores.
pub const RETRAIN_EPOCHS: [u32; 2] = [60, 90];
/// Adam's learning rate of the retraining (the papers' 0.01).
pub const RETRAIN_LEARNING_RATE: f64 = 0.01;

/// What a retraining for the sliders' unit did.
#[derive(Debug, Clone)]
pub struct Retrained {
    /// The error model it trained for (the sliders when it started).
    pub unit: SyntheticConfig,
    /// The new gyroscope network.
    pub gyro: CalibratorInfo,
    /// The new accelerometer network; `None` when cancelled before it.
    pub acc: Option<CalibratorInfo>,
    /// Whether the user stopped it (the networks trained so far serve NN).
    pub cancelled: bool,
    /// Wall time, s.
    pub seconds: f64,
}

/// Where "Train NN for this unit" stands.
pub enum Retrain {
    /// Not started.
    Idle,
    /// Training on a worker, with progress and Cancel.
    Running(Job<anyhow::Result<Retrained>>),
    /// Done: NN uses the networks it trained.
    Done(Box<Retrained>),
    /// Failed or stopped before any network changed: why.
    Failed(String),
}

/// Teaching mode's sliders, debounce and worker.
pub struct TeachingView {
    /// The error model the sliders edit.
    pub config: SyntheticConfig,
    /// The misalignment pattern the misalignment slider scales (unit largest entry).
    gyro_pattern: [[f64; 3]; 3],
    acc_pattern: [[f64; 3]; 3],
    /// Misalignment magnitudes, rad.
    pub misalignment: [f64; 2],
    /// When the sliders last changed (egui time, s), if not yet evaluated.
    pub dirty_since: Option<f64>,
    job: Option<Job<Opened>>,
    cache: LineCache,
    /// "Train NN for this unit".
    pub retrain: Retrain,
    /// The app's calibrators, as last handed to [`TeachingView::poll`] (the view's `ui` has none).
    backend: Option<Arc<dyn CalibratorBackend>>,
    /// Set when trained networks replaced the calibrators: the app re-evaluates every loaded
    /// sequence, so that no view shows NN of the networks before.
    pub nn_changed: bool,
    /// "still flight (no motion)": the body hovers in place (motion 0, the motion slider kept),
    /// and the dashboard shows the Allan deviation instead of the ATE matrix.
    pub still: bool,
    /// Allan reports of the teaching flights, by flight.
    pub allan: AllanCache,
}

fn pattern(m: &[[f64; 3]; 3]) -> ([[f64; 3]; 3], f64) {
    let max = m.iter().flatten().fold(0.0_f64, |a, b| a.max(b.abs())).max(1e-12);
    (m.map(|row| row.map(|x| x / max)), max)
}

impl Default for TeachingView {
    fn default() -> Self {
        let config = teaching_config();
        let (gyro_pattern, g) = pattern(&config.gyro.misalignment);
        let (acc_pattern, a) = pattern(&config.acc.misalignment);
        TeachingView {
            config,
            gyro_pattern,
            acc_pattern,
            misalignment: [g, a],
            dirty_since: None,
            job: None,
            cache: LineCache::default(),
            retrain: Retrain::Idle,
            backend: None,
            nn_changed: false,
            still: false,
            allan: AllanCache::default(),
        }
    }
}

impl TeachingView {
    /// Whether a regeneration or a retraining is running.
    pub fn busy(&self) -> bool {
        self.job.is_some() || matches!(self.retrain, Retrain::Running(_))
    }

    /// Marks the model changed at time `now_s`.
    pub fn touch(&mut self, now_s: f64) {
        self.dirty_since = Some(now_s);
    }

    /// Starts regenerating when the sliders have been still for [`DEBOUNCE_S`]; returns the new
    /// flight when a run has ended. Call every frame.
    pub fn poll(&mut self, now_s: f64, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) -> Option<Opened> {
        self.backend = Some(backend.clone());
        if let Retrain::Running(job) = &mut self.retrain {
            if let Some(result) = job.poll() {
                self.retrain_ended(result, now_s);
            } else if job.is_finished() {
                self.retrain = Retrain::Failed("the training worker stopped without a result".into());
            }
        }
        let mut out = None;
        if let Some(job) = self.job.as_mut() {
            if let Some(opened) = job.poll() {
                out = Some(opened);
                self.job = None;
            } else if job.is_finished() {
                self.job = None;
            }
        }
        if self.job.is_none() {
            if let Some(t) = self.dirty_since {
                if now_s - t >= DEBOUNCE_S {
                    self.dirty_since = None;
                    self.start(backend, repaint);
                } else if let Some(ctx) = &repaint {
                    ctx.request_repaint_after(std::time::Duration::from_secs_f64(DEBOUNCE_S));
                }
            }
        }
        out
    }

    /// The flight the sliders describe.
    pub fn flight_config(&self) -> SyntheticConfig {
        let mut config = self.config.clone();
        config.gyro.misalignment = self.gyro_pattern.map(|r| r.map(|x| x * self.misalignment[0]));
        config.acc.misalignment = self.acc_pattern.map(|r| r.map(|x| x * self.misalignment[1]));
        if self.still {
            config.motion = 0.0;
        }
        config
    }

    /// Regenerates and evaluates the flight on a worker now.
    pub fn start(&mut self, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) {
        self.backend = Some(backend.clone());
        let sources = vec![Source::Synthetic(Box::new(self.flight_config()))];
        self.job = Some(Opening::start("teaching", repaint, sources, Default::default(), backend.calibrator_sets()));
    }

    /// Starts "Train NN for this unit" on a worker: see [`retrain_for_unit`].
    pub fn start_retrain(&mut self, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) {
        let (backend, unit) = (backend.clone(), self.flight_config());
        self.retrain =
            Retrain::Running(Job::start("training NN for this unit", repaint, move |obs| retrain_for_unit(&*backend, &unit, obs)));
    }

    /// Waits for a running retraining and takes its result (tests and headless use); the
    /// flight is then regenerated by the next [`TeachingView::poll`] or the app's `wait_idle`.
    pub fn wait_retrain(&mut self, timeout: std::time::Duration) {
        if let Retrain::Running(job) = &mut self.retrain {
            match job.wait(timeout) {
                Some(result) => self.retrain_ended(result, f64::NEG_INFINITY),
                None => self.retrain = Retrain::Failed(format!("training took longer than {} s", timeout.as_secs())),
            }
        }
    }

    /// Takes a retraining's result; when NN changed, the flight is evaluated again at once.
    fn retrain_ended(&mut self, result: anyhow::Result<Retrained>, now_s: f64) {
        self.retrain = match result {
            Ok(done) => {
                self.dirty_since = Some(now_s - DEBOUNCE_S);
                self.nn_changed = true;
                Retrain::Done(Box::new(done))
            }
            Err(e) => Retrain::Failed(format!("{e:#}")),
        };
    }

    /// Waits for a running regeneration (tests and headless use).
    pub fn wait(&mut self, timeout: std::time::Duration) -> Option<Opened> {
        let out = self.job.as_mut().and_then(|j| j.wait(timeout));
        self.job = None;
        out
    }
}

/// Whether two flights' configurations describe the same unit and motion (seeds aside).
fn same_unit(a: &SyntheticConfig, b: &SyntheticConfig) -> bool {
    (a.gyro, a.acc, a.motion) == (b.gyro, b.acc, b.motion)
}

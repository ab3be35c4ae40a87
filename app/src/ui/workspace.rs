//! The loaded sequences and their evaluations: what every view draws. Built on a worker by
//! calling the engine (load, prepare, calibrate, evaluate); the UI only reads it.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::dataset::{self, LoadOptions};
use driftlab_engine::report::{self, BiasReport, EvalOptions, Evaluation, Report};
use driftlab_engine::{Error, Prepared, Sequence};

use super::calibrators::CalibratorBackend;
use super::jobs::JobObserver;

static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// One evaluated sequence: the recording, its prepared signal variants (absent without IMU),
/// and the engine's evaluation with the time series behind the figures.
#[derive(Debug)]
pub struct SequenceData {
    /// Unique per evaluation, so caches keyed by it never mix two versions of a sequence.
    pub id: u64,
    /// The recording as loaded.
    pub sequence: Sequence,
    /// Aligned IMU with RAW, NN, PB and PGT of both sensors; `None` without IMU data.
    pub prepared: Option<Prepared>,
    /// Every table's and figure's numbers (with [`report::Curves`] where there is IMU data).
    pub evaluation: Evaluation,
}

impl SequenceData {
    /// Sequence name.
    pub fn name(&self) -> &str {
        &self.evaluation.name
    }
    /// Sample times from the first aligned IMU sample, s (empty without IMU data).
    pub fn time_s(&self) -> &[f64] {
        self.prepared.as_ref().map_or(&[], |p| &p.aligned.time_s[..])
    }
    /// Length of the evaluated span, s.
    pub fn duration_s(&self) -> f64 {
        self.evaluation.duration_s
    }
    /// The time series behind the drift, position and trajectory figures.
    pub fn curves(&self) -> Option<&report::Curves> {
        self.evaluation.curves.as_ref()
    }
    /// A sequence known only from an evaluation report (`driftlab eval --json`): its numbers
    /// (tables, biases) without the recording or the time series behind the figures.
    pub fn from_evaluation(evaluation: Evaluation) -> SequenceData {
        let ground_truth = dataset::GroundTruth {
            kind: evaluation.ground_truth.kind,
            source: evaluation.ground_truth.source.clone(),
            timestamp_ns: Vec::new(),
            position_in_world: Vec::new(),
            world_from_imu: Vec::new(),
            velocity_in_world: Vec::new(),
            gyro_bias: None,
            acc_bias: None,
        };
        let sequence = Sequence {
            name: evaluation.name.clone(),
            source: evaluation.source.clone(),
            imu: None,
            ground_truth,
            warnings: Vec::new(),
            synthetic: None,
        };
        SequenceData { id: NEXT_ID.fetch_add(1, Ordering::Relaxed), sequence, prepared: None, evaluation }
    }
    /// Whether this came from a report: IMU samples were evaluated, but the recording is absent.
    pub fn from_report(&self) -> bool {
        self.prepared.is_none() && self.sequence.imu.is_none() && self.evaluation.imu_samples > 0
    }
}

/// Prepares and evaluates one sequence with the figures' time series (the engine's whole
/// evaluation, METHOD.md §6); `calibrators` may fill NN.
pub fn evaluate_sequence(sequence: Sequence, calibrators: &dyn CalibratorBackend) -> Result<SequenceData, String> {
    let options = EvalOptions { curves: true, densities: true };
    let (prepared, evaluation) = match sequence.imu {
        Some(_) => {
            let mut prepared = Prepared::new(&sequence).map_err(|e| e.to_string())?;
            if let Err(e) = calibrators.apply(&sequence, &mut prepared) {
                return Err(format!("{}: calibrator: {e:#}", sequence.name));
            }
            let evaluation = report::evaluate(&sequence, &prepared, &options);
            (Some(prepared), evaluation)
        }
        None => (None, report::evaluate_biases_only(&sequence, "no IMU data")),
    };
    Ok(SequenceData { id: NEXT_ID.fetch_add(1, Ordering::Relaxed), sequence, prepared, evaluation })
}

/// What a worker hands back: the sequences that were evaluated, and why others were not.
#[derive(Debug, Default)]
pub struct Opened {
    /// Evaluated sequences, in the order found.
    pub sequences: Vec<SequenceData>,
    /// One message per failure, naming file, line and reason where the engine knows them.
    pub failed: Vec<String>,
    /// The paths that loaded (for the recent-files list).
    pub opened_paths: Vec<PathBuf>,
    /// Whether the user cancelled.
    pub cancelled: bool,
}

/// Evaluates `sequences` one by one, reporting on `observer` from step `first_step` of
/// `total_steps`; stops early when cancelled.
fn evaluate_all(sequences: Vec<Sequence>, calibrators: &dyn CalibratorBackend, observer: &JobObserver, out: &mut Opened) {
    let total = sequences.len() as u64;
    for (i, seq) in sequences.into_iter().enumerate() {
        if observer.is_cancelled() {
            out.cancelled = true;
            return;
        }
        driftlab_engine::progress::Observer::progress(observer, i as u64, total, &format!("evaluating {}", seq.name));
        match evaluate_sequence(seq, calibrators) {
            Ok(data) => out.sequences.push(data),
            Err(e) => out.failed.push(e),
        }
    }
    driftlab_engine::progress::Observer::progress(observer, total, total, "evaluated");
}

/// Loads every path (a sequence folder, a EuRoC .zip, or a folder of them) and evaluates what
/// loaded. One bad path does not stop the others.
pub fn open_paths(paths: &[PathBuf], options: &LoadOptions, calibrators: &dyn CalibratorBackend, observer: &JobObserver) -> Opened {
    let mut out = Opened::default();
    let mut sequences = Vec::new();
    let n = paths.len() as u64;
    for (i, path) in paths.iter().enumerate() {
        if observer.is_cancelled() {
            out.cancelled = true;
            return out;
        }
        // Loading takes the first half of the bar, evaluation the second.
        let stage = observer.stage(i as u64, n.saturating_sub(i as u64 + 1) + n);
        match dataset::load(path, options, &stage) {
            Ok(loaded) => {
                out.opened_paths.push(path.clone());
                out.failed.extend(loaded.failed.iter().map(|(what, why)| format!("{what}: {why}")));
                sequences.extend(loaded.sequences);
            }
            Err(Error::Cancelled) => {
                out.cancelled = true;
                return out;
            }
            Err(e) => out.failed.push(e.to_string()),
        }
    }
    evaluate_all(sequences, calibrators, &observer.stage(n, n), &mut out);
    out
}

/// Generates and evaluates synthetic flights (the built-in default, or the teaching flight).
pub fn open_synthetic(configs: &[SyntheticConfig], calibrators: &dyn CalibratorBackend, observer: &JobObserver) -> Opened {
    let mut out = Opened::default();
    let sequences: Vec<Sequence> = configs.iter().map(synthetic::generate).collect();
    evaluate_all(sequences, calibrators, observer, &mut out);
    out
}

/// Every loaded sequence, with a light report (no time series) for tables and bias outliers.
#[derive(Debug, Default)]
pub struct Workspace {
    /// Sequences in display order.
    pub entries: Vec<Arc<SequenceData>>,
    /// The evaluations without their time series, bias outliers flagged across all sequences.
    pub report: Report,
}

impl Workspace {
    /// Adds sequences, replacing any of the same name (a re-opened or regenerated sequence).
    pub fn add(&mut self, sequences: Vec<SequenceData>) {
        for data in sequences {
            let data = Arc::new(data);
            match self.entries.iter().position(|e| e.name() == data.name()) {
                Some(i) => self.entries[i] = data,
                None => self.entries.push(data),
            }
        }
        self.refresh_report();
    }

    /// Removes the sequence at `index`.
    pub fn remove(&mut self, index: usize) {
        if index < self.entries.len() {
            self.entries.remove(index);
            self.refresh_report();
        }
    }

    /// Index of the sequence named `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.entries.iter().position(|e| e.name() == name)
    }

    /// The bias statistics of entry `index` with its outlier axes among all loaded sequences.
    pub fn biases(&self, index: usize) -> Option<&BiasReport> {
        self.report.sequences.get(index).map(|e| &e.biases)
    }

    /// Whether nothing is loaded.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    fn refresh_report(&mut self) {
        self.report = Report { sequences: self.entries.iter().map(|e| Evaluation { curves: None, ..e.evaluation.clone() }).collect() };
        self.report.flag_bias_outliers();
    }
}

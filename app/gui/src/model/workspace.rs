//! The loaded sequences and their evaluations: what every view draws. Built on a worker by
//! calling the engine (load, prepare, calibrate, evaluate); the UI only reads it.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::dataset::{self, LoadOptions};
use driftlab_engine::outliers::OutlierRule;
use driftlab_engine::pipeline::{self, Evaluated};
use driftlab_engine::progress::Observer as _;
use driftlab_engine::report::{self, BiasReport, EvalOptions, Evaluation, Report};
use driftlab_engine::{Error, Prepared, Sequence};

use crate::model::message::{Level, Message};
use crate::platform::inbox::{self, FileBytes};
use crate::platform::jobs::{Job, JobObserver};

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
    /// `sequence` with its prepared variants and evaluation, under a new id.
    pub fn new(sequence: Sequence, prepared: Option<Prepared>, evaluation: Evaluation) -> SequenceData {
        SequenceData { id: NEXT_ID.fetch_add(1, Ordering::Relaxed), sequence, prepared, evaluation }
    }
    /// A sequence known only from an evaluation report (`driftlab eval --json`): its numbers
    /// (tables, biases) without the recording or the time series behind the figures.
    pub fn from_evaluation(evaluation: Evaluation) -> SequenceData {
        let ground_truth = match (&evaluation.ground_truth, &evaluation.no_ground_truth) {
            (Some(gt), _) => Ok(dataset::GroundTruth {
                kind: gt.kind,
                source: gt.source.clone(),
                timestamp_ns: Vec::new(),
                position_in_world: Vec::new(),
                world_from_imu: Vec::new(),
                velocity_in_world: Vec::new(),
                gyro_bias: None,
                acc_bias: None,
            }),
            (None, why) => Err(why.clone().unwrap_or_else(|| driftlab_engine::signals::NO_GROUND_TRUTH.to_string())),
        };
        let sequence = Sequence {
            name: evaluation.name.clone(),
            source: evaluation.source.clone(),
            imu: None,
            imu_topic: None,
            ground_truth,
            warnings: Vec::new(),
            synthetic: None,
            imu_model: None,
            imu_serial: None,
            imu_noise: None,
        };
        SequenceData::new(sequence, None, evaluation)
    }
    /// Whether this came from a report: IMU samples were evaluated, but the recording is absent.
    pub fn from_report(&self) -> bool {
        self.prepared.is_none() && self.sequence.imu.is_none() && self.evaluation.imu_samples > 0
    }
}

/// What the app evaluates: everything, with the figures' time series.
pub const OPTIONS: EvalOptions = EvalOptions { curves: true, densities: true };

impl SequenceData {
    /// The engine's evaluation, under a new id.
    pub fn of(evaluated: Evaluated) -> SequenceData {
        SequenceData::new(evaluated.sequence, evaluated.prepared, evaluated.evaluation)
    }
}

/// Evaluates `sequences` one after another by the app's options (for drawing without the
/// window); `check` sees each first (a command refuses what its calibrators failed on), and
/// `progress` hears each one's index and name as it starts.
pub fn evaluate_each(
    sequences: Vec<Sequence>,
    sets: &CalibratorSets,
    check: &mut dyn FnMut(&Evaluated) -> anyhow::Result<()>,
    progress: &mut dyn FnMut(u64, &str),
) -> anyhow::Result<Vec<SequenceData>> {
    let mut entries = Vec::new();
    for (i, seq) in sequences.into_iter().enumerate() {
        progress(i as u64, &seq.name);
        let evaluated = pipeline::evaluate_one(seq, sets, &OPTIONS);
        check(&evaluated)?;
        entries.push(SequenceData::of(evaluated));
    }
    Ok(entries)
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

impl Opened {
    /// What the message bar says of it: each failure, a cancel, and each sequence's warnings.
    pub fn messages(&self) -> Vec<Message> {
        let failed = self.failed.iter().map(|text| Message { level: Level::Error, text: text.clone() });
        let cancelled = self.cancelled.then(|| Message { level: Level::Info, text: "cancelled".into() });
        let warnings =
            self.sequences.iter().flat_map(|s| &s.sequence.warnings).map(|w| Message { level: Level::Warning, text: w.to_string() });
        failed.chain(cancelled).chain(warnings).collect()
    }
}

/// Where sequences come from.
#[derive(Debug)]
pub enum Source {
    /// A sequence folder, a EuRoC .zip, or a folder of them.
    Path(PathBuf),
    /// A file given as bytes (what a browser hands over): a EuRoC .zip or an evaluation report.
    File(FileBytes),
    /// A synthetic flight, generated.
    Synthetic(Box<SyntheticConfig>),
    /// A sequence already loaded, evaluated again (after NN changed).
    Loaded(Box<Sequence>),
}

impl Source {
    fn name(&self) -> String {
        match self {
            Source::Path(p) => p.display().to_string(),
            Source::File(f) => f.name.clone(),
            Source::Synthetic(c) => c.name.clone(),
            Source::Loaded(s) => s.name.clone(),
        }
    }
}

/// Opens sources and evaluates their sequences in small steps: one per source loaded, one per
/// sequence evaluated (each well under a second), NN a block of samples per step, or, where
/// calibrator sets are compared, one set per step ([`pipeline::Evaluating`]). Natively
/// [`Job::stepped`] runs them back to back on a worker; on the web's one thread the page draws
/// and answers Cancel between them. One bad source does not stop the others.
pub struct Opening {
    sources: VecDeque<Source>,
    loaded: VecDeque<Sequence>,
    evaluating: Option<Box<pipeline::Evaluating>>,
    options: LoadOptions,
    /// The calibrator sets as they were when the opening started.
    sets: CalibratorSets,
    done: u64,
    out: Opened,
}

impl Opening {
    /// The work of opening `sources`, NN by `sets`.
    pub fn new(sources: Vec<Source>, options: LoadOptions, sets: CalibratorSets) -> Opening {
        Opening { sources: sources.into(), loaded: VecDeque::new(), evaluating: None, options, sets, done: 0, out: Opened::default() }
    }

    /// A job that opens `sources` with a progress bar and Cancel.
    pub fn start(
        title: &str,
        repaint: Option<egui::Context>,
        sources: Vec<Source>,
        options: LoadOptions,
        sets: CalibratorSets,
    ) -> Job<Opened> {
        let mut opening = Opening::new(sources, options, sets);
        Job::stepped(title, repaint, move |obs| opening.step(obs))
    }

    /// Runs every step (tests and headless use).
    pub fn run(mut self, observer: &JobObserver) -> Opened {
        loop {
            if let Some(out) = self.step(observer) {
                return out;
            }
        }
    }

    /// Runs the next step: calibrates or evaluates a loaded sequence, or else loads the next
    /// source. Returns what was opened once nothing is left, or when the user cancelled.
    pub fn step(&mut self, observer: &JobObserver) -> Option<Opened> {
        if observer.is_cancelled() {
            self.out.cancelled = true;
            return Some(std::mem::take(&mut self.out));
        }
        // Every source not yet loaded counts as a load and one evaluation.
        let remaining = self.loaded.len() as u64 + 2 * self.sources.len() as u64 + u64::from(self.evaluating.is_some());
        let stage = observer.stage(self.done, remaining.saturating_sub(1));
        if let Some(mut evaluating) = self.evaluating.take() {
            let (doing, fraction) = evaluating.doing();
            stage.progress((fraction * 100.0) as u64, 100, &doing);
            if !evaluating.step() {
                self.evaluating = Some(evaluating);
                return None;
            }
            self.done += 1;
            let evaluated = evaluating.finish(&self.sets);
            // Kept without what failed, and said.
            let name = &evaluated.sequence.name;
            self.out.failed.extend(evaluated.calibrators.errors.iter().map(|(set, e)| format!("{name}: calibrator {set}: {e}")));
            if let (None, Some(_), Some(why)) = (&evaluated.prepared, &evaluated.sequence.imu, &evaluated.evaluation.unavailable) {
                self.out.failed.push(format!("{name}: {why}"));
            }
            self.out.sequences.push(SequenceData::of(evaluated));
            return None;
        }
        self.done += 1;
        if let Some(sequence) = self.loaded.pop_front() {
            stage.progress(0, 1, &format!("evaluating {}", sequence.name));
            self.evaluating = Some(Box::new(pipeline::Evaluating::new(sequence, &self.sets, &OPTIONS)));
            return None;
        }
        let Some(source) = self.sources.pop_front() else {
            observer.progress(self.done, self.done, "done");
            return Some(std::mem::take(&mut self.out));
        };
        stage.progress(0, 1, &format!("reading {}", source.name()));
        match source {
            Source::Path(path) => match dataset::load(&path, &self.options, &stage) {
                Ok(loaded) => {
                    self.out.opened_paths.push(path);
                    self.take_loaded(loaded);
                }
                Err(Error::Cancelled) => self.out.cancelled = true,
                Err(e) => self.out.failed.push(e.to_string()),
            },
            Source::File(file) if inbox::is_report(&file.name) => match inbox::read_report(&file.name, &file.bytes) {
                Ok(report) => self.out.sequences.extend(report.sequences.into_iter().map(SequenceData::from_evaluation)),
                Err(e) => self.out.failed.push(e),
            },
            Source::File(file) => match dataset::load_zip_bytes(&file.name, file.bytes, &self.options) {
                Ok(loaded) => self.take_loaded(loaded),
                Err(e) => self.out.failed.push(e.to_string()),
            },
            Source::Synthetic(config) => self.loaded.push_back(synthetic::generate(&config)),
            Source::Loaded(sequence) => self.loaded.push_back(*sequence),
        }
        None
    }

    fn take_loaded(&mut self, loaded: dataset::Loaded) {
        self.out.failed.extend(loaded.failed.iter().map(|(what, why)| format!("{what}: {why}")));
        self.loaded.extend(loaded.sequences);
    }
}

/// Every loaded sequence, with a light report (no time series) for tables and bias outliers.
#[derive(Debug, Default)]
pub struct Workspace {
    /// Sequences in display order.
    pub entries: Vec<Arc<SequenceData>>,
    /// The evaluations without their time series, bias outliers flagged across all sequences.
    pub report: Report,
    /// How the biases view flags outliers (α and the bias examined).
    pub outlier_rule: OutlierRule,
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
        self.report = Report {
            sequences: self.entries.iter().map(|e| Evaluation { curves: None, ..e.evaluation.clone() }).collect(),
            ..Report::default()
        };
        // The calibrators compared, in the order first met (one read from a report is known by
        // its name and kinds only).
        for e in &self.entries {
            let infos: Vec<report::CalibratorInfo> = match &e.prepared {
                Some(p) => p.calibrated.iter().map(report::CalibratorInfo::of).collect(),
                None => e
                    .evaluation
                    .calibrated
                    .iter()
                    .map(|(name, c)| report::CalibratorInfo {
                        name: name.clone(),
                        kind: c.kinds.clone(),
                        sensors: c.kinds.keys().copied().collect(),
                        sha256: Default::default(),
                        seeds: Vec::new(),
                    })
                    .collect(),
            };
            self.report.add_calibrators(infos);
        }
        self.report.flag_bias_outliers(&self.outlier_rule);
    }

    /// Flags bias outliers by `rule` from now on.
    pub fn set_outlier_rule(&mut self, rule: OutlierRule) {
        if rule != self.outlier_rule {
            self.outlier_rule = rule;
            self.report.flag_bias_outliers(&rule);
        }
    }
}

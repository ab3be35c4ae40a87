//! One [`Evaluation`] per sequence, the data of every table and figure (METHOD.md §6), and its
//! export to JSON, CSV, Markdown and LaTeX.

mod compare;
pub mod latex;
mod tables;
pub mod tum;
mod write;

pub use compare::{calibrated_report, comparison_table, BiasRemoved, CalibratedReport, CalibratorInfo, ErrorStats, Metric, Spread};
pub use tables::{format_number, in_sample_note, seq_name, tables, Cell, Table, IN_SAMPLE_MARK};
pub use write::write_csv_dir;

use std::collections::BTreeMap;

use nalgebra::Rotation3;
use serde::{Deserialize, Serialize};

use crate::base::par;
use crate::dataset::{GroundTruthKind, Sequence, Vec3};
use crate::kinematics;
use crate::metrics::{self, Density, SignalStats, WINDOWS_S};
use crate::outliers::{BiasSource, OutlierRule, MIN_SEQUENCES};
use crate::provenance::{Network, NnInSample};
use crate::signals::{Prepared, Sensor, Variant};

pub use crate::base::PerVariant;

/// Values per window length, keyed by the window in seconds as a string (`"1"`, `"10"`, …);
/// `null` where the sequence is not longer than the window.
pub type PerWindow = BTreeMap<String, Option<f64>>;

/// A value for each of the 16 `<acc>/<gyro>` combinations, `null` with a reason where a
/// variant is absent.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PerCombo<T> {
    #[serde(flatten)]
    pub values: BTreeMap<String, Option<T>>,
    /// Why a combination is `null`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub missing: BTreeMap<String, String>,
}

impl<T> PerCombo<T> {
    /// The value of acceleration `acc` with angular rate `gyro`.
    pub fn get(&self, acc: Variant, gyro: Variant) -> Option<&T> {
        self.values.get(&combo_key(acc, gyro)).and_then(Option::as_ref)
    }
}

/// `"<acc>/<gyro>"`, e.g. `"nn/pgt"`: NN acceleration with PGT angular rate.
pub fn combo_key(acc: Variant, gyro: Variant) -> String {
    format!("{}/{}", acc.key(), gyro.key())
}

/// What the ground truth is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthInfo {
    pub kind: GroundTruthKind,
    pub source: String,
    pub rate_hz: f64,
}

/// Step 1: error statistics and densities per sensor.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SignalsReport {
    pub gyro: PerVariant<SignalStats>,
    pub acc: PerVariant<SignalStats>,
}

/// Error densities per sensor and variant, one per axis.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DensitiesReport {
    pub gyro: PerVariant<[Density; 3]>,
    pub acc: PerVariant<[Density; 3]>,
}

/// Step 2a: velocity from each acceleration variant integrated with GT orientation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VelocityReport {
    /// AVE, m/s.
    pub ave: PerVariant<f64>,
    /// RVE by window, m/s.
    pub rve: PerVariant<PerWindow>,
}

/// Step 2b: orientation from each angular-rate variant.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct OrientationReport {
    /// AOE, degrees.
    pub aoe_deg: PerVariant<f64>,
    /// ROE by window, degrees.
    pub roe_deg: PerVariant<PerWindow>,
}

/// Step 3: the 16 acceleration × angular-rate combinations.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PositionReport {
    /// ATE over the first 60 s, m.
    pub ate_60s: PerCombo<f64>,
    /// RTE by window, m.
    pub rte: PerCombo<PerWindow>,
}

/// Mean provided biases of a sequence and whether the examined bias sits far from the other
/// sequences' ([`crate::outliers`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BiasReport {
    /// Mean `b_w_RS_S`, rad/s.
    pub gyro_mean: Option<[f64; 3]>,
    /// Mean `b_a_RS_S`, m/s².
    pub acc_mean: Option<[f64; 3]>,
    /// Whether any axis is flagged as an outlier among the loaded sequences.
    pub outlier: bool,
    /// The flagged axes only (`gyro.x`, `acc.y`, …), with their Holm-adjusted p-values.
    #[serde(default)]
    pub outlier_axes: BTreeMap<String, f64>,
    /// Holm-adjusted p-value of each of the six axes, `null` where the axis was not tested
    /// (no value, or too few sequences).
    #[serde(default)]
    pub p_adjusted: BTreeMap<String, Option<f64>>,
    /// The test of each tested axis: the value examined, the others' mean, the interval they
    /// predict, t and p.
    #[serde(default)]
    pub tests: BTreeMap<String, crate::outliers::CellResult>,
}

impl BiasReport {
    /// Takes the outlier test's result for this sequence (or unit) in.
    pub fn set_flags(&mut self, f: crate::outliers::EntryFlags) {
        self.outlier = !f.outlier_axes.is_empty();
        self.outlier_axes = f.outlier_axes;
        self.p_adjusted = f.p_adjusted;
        self.tests = f.tests;
    }
}

/// Time series behind the drift figures (not part of the JSON report).
#[derive(Debug, Clone, Default)]
pub struct Curves {
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Ground-truth velocity, m/s.
    pub velocity_truth: Vec<Vec3>,
    /// Velocity from each acceleration variant (GT orientation), m/s.
    pub velocity: BTreeMap<Variant, Vec<Vec3>>,
    /// Orientation error angle of each angular-rate variant, degrees.
    pub orientation_error_deg: BTreeMap<Variant, Vec<f64>>,
    /// Ground-truth position, m.
    pub position_truth: Vec<Vec3>,
    /// Ground-truth orientation.
    pub orientation_truth: Vec<Rotation3<f64>>,
    /// Position of each `(acc, gyro)` combination integrated from the start, m.
    pub position: BTreeMap<(Variant, Variant), Vec<Vec3>>,
    /// Orientation (world_from_imu) integrated from each angular-rate variant: that of every
    /// combination with this `gyro`. Without ground truth, dead-reckoned from a gravity alignment.
    pub orientation: BTreeMap<Variant, Vec<Rotation3<f64>>>,
    /// Without ground truth: where the dead-reckoned orientation starts, in words (it cannot be
    /// checked against anything); `None` where the orientation starts from the ground truth's.
    pub dead_reckoning: Option<String>,
}

/// Everything computed for one sequence.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Evaluation {
    pub name: String,
    pub source: String,
    /// Length of the aligned span, s (of the ground truth where there is no IMU).
    pub duration_s: f64,
    /// IMU samples evaluated (after cropping to the ground truth).
    pub imu_samples: usize,
    /// What the ground truth is; `None` for an IMU-only recording.
    pub ground_truth: Option<GroundTruthInfo>,
    /// Why there is no ground truth, for an IMU-only recording: every figure that needs it is
    /// `null` with this reason.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_ground_truth: Option<String>,
    /// Why nothing but biases could be computed, if so.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unavailable: Option<String>,
    pub signals: SignalsReport,
    #[serde(default)]
    pub densities: DensitiesReport,
    pub velocity: VelocityReport,
    pub orientation: OrientationReport,
    pub position: PositionReport,
    pub biases: BiasReport,
    /// Whether NN of each sensor was computed on data its network was trained (`train`) or
    /// validated (`validation`) on: in-sample, not a result.
    #[serde(default)]
    pub nn_in_sample: NnInSample,
    /// The networks that produced NN, with the sha256 of their weights.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub nn_networks: BTreeMap<Sensor, Network>,
    /// Every calibrator compared on this sequence, by name (NN's among them).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub calibrated: BTreeMap<String, CalibratedReport>,
    /// What loading skipped or repaired.
    #[serde(default)]
    pub warnings: Vec<String>,
    #[serde(skip)]
    pub curves: Option<Curves>,
}

/// All evaluated sequences.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Report {
    /// The calibrators compared, in the order given.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub calibrators: Vec<CalibratorInfo>,
    pub sequences: Vec<Evaluation>,
    /// How bias outliers were flagged, in words.
    #[serde(default)]
    pub bias_outlier_rule: String,
    /// The same, as parameters.
    #[serde(default)]
    pub outlier_rule: OutlierRule,
    /// Why nothing could be tested for outliers, when so (too few sequences with a value).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_outliers_untested: Option<String>,
}

/// What to compute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalOptions {
    /// Keep the time series behind the figures ([`Curves`]); the app wants them, the CLI not.
    pub curves: bool,
    /// Compute error densities.
    pub densities: bool,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions { curves: false, densities: true }
    }
}

impl Report {
    /// Adds `infos` to the calibrators compared, each name once, in the order first met.
    pub fn add_calibrators(&mut self, infos: impl IntoIterator<Item = CalibratorInfo>) {
        for info in infos {
            if !self.calibrators.iter().any(|c| c.name == info.name) {
                self.calibrators.push(info);
            }
        }
    }

    /// Tests every (sequence, axis) cell of the bias `rule` examines against the other
    /// sequences, and flags those whose Holm-adjusted p-value is below `rule.alpha`.
    pub fn flag_bias_outliers(&mut self, rule: &OutlierRule) {
        let values: Vec<[Option<f64>; 6]> = self.sequences.iter().map(|e| examined_axes(e, rule.source)).collect();
        let (flags, most) =
            crate::outliers::flag_entries(&values, &[(0..values.len()).collect()], rule.alpha, crate::outliers::Adjustment::Holm);
        for (e, f) in self.sequences.iter_mut().zip(flags) {
            e.biases.set_flags(f);
        }
        self.bias_outliers_untested = (most < MIN_SEQUENCES).then(|| {
            format!(
                "nothing tested: {most} sequence{} with a {}; the test needs at least {MIN_SEQUENCES} (the others' spread needs two)",
                if most == 1 { "" } else { "s" },
                rule.source.label()
            )
        });
        self.outlier_rule = *rule;
        self.bias_outlier_rule = rule.describe();
    }
}

/// The six values `source` examines, in [`crate::outliers::AXIS_KEYS`]' order.
pub fn examined_axes(e: &Evaluation, source: BiasSource) -> [Option<f64>; 6] {
    let (g, a) = (examined(e, source, Sensor::Gyro), examined(e, source, Sensor::Acc));
    std::array::from_fn(|k| if k < 3 { g.map(|v| v[k]) } else { a.map(|v| v[k - 3]) })
}

/// The per-axis bias of `sensor` that `source` examines, where the sequence has it.
pub fn examined(e: &Evaluation, source: BiasSource, sensor: Sensor) -> Option<[f64; 3]> {
    let signals = match sensor {
        Sensor::Gyro => &e.signals.gyro,
        Sensor::Acc => &e.signals.acc,
    };
    match (source, sensor) {
        (BiasSource::Provided, Sensor::Gyro) => e.biases.gyro_mean,
        (BiasSource::Provided, Sensor::Acc) => e.biases.acc_mean,
        (BiasSource::RawError, _) => signals.raw.map(|s| s.mean),
        (BiasSource::NnError, _) => signals.nn.map(|s| s.mean),
    }
}

fn bias_report(seq: &Sequence) -> BiasReport {
    let gt = seq.truth();
    BiasReport {
        gyro_mean: gt.and_then(|gt| gt.gyro_bias.as_deref()).map(metrics::mean_vector),
        acc_mean: gt.and_then(|gt| gt.acc_bias.as_deref()).map(metrics::mean_vector),
        ..BiasReport::default()
    }
}

fn ground_truth_info(seq: &Sequence) -> Option<GroundTruthInfo> {
    seq.truth().map(|gt| GroundTruthInfo { kind: gt.kind, source: gt.source.clone(), rate_hz: gt.rate_hz() })
}

/// A sequence whose signals cannot be computed (no IMU data, no overlap with the ground truth):
/// only its provided biases, every other figure `null` with `why`.
pub fn evaluate_biases_only(seq: &Sequence, why: &str) -> Evaluation {
    let mut e = empty_evaluation(seq);
    e.unavailable = Some(why.to_string());
    if let Some(ts) = seq.truth().map(|gt| &gt.timestamp_ns) {
        e.duration_s = (ts[ts.len() - 1] - ts[0]) as f64 * 1e-9;
    }
    without_truth(&mut e, why, false);
    e
}

/// Every figure that compares with the ground truth `null`, with `why`: the error statistics,
/// AVE, AOE and ATE (with `all`, also the densities, RVE, ROE and RTE, and PB's biases).
fn without_truth(e: &mut Evaluation, why: &str, all: bool) {
    for v in Variant::MEASURED {
        e.signals.gyro.set(v, None, Some(why));
        e.signals.acc.set(v, None, Some(why));
        e.velocity.ave.set(v, None, Some(why));
        e.orientation.aoe_deg.set(v, None, Some(why));
        if all {
            e.densities.gyro.set(v, None, Some(why));
            e.densities.acc.set(v, None, Some(why));
            e.velocity.rve.set(v, None, Some(why));
            e.orientation.roe_deg.set(v, None, Some(why));
        }
    }
    for acc in Variant::ALL {
        for gyro in Variant::ALL {
            let key = combo_key(acc, gyro);
            e.position.ate_60s.values.insert(key.clone(), None);
            e.position.ate_60s.missing.insert(key.clone(), why.to_string());
            if all {
                e.position.rte.values.insert(key.clone(), None);
                e.position.rte.missing.insert(key, why.to_string());
            }
        }
    }
}

/// An IMU-only recording: RAW and the calibrators' outputs and what they removed, every figure
/// that needs ground truth `null` with the reason; the curves hold the orientation dead-reckoned
/// from each angular rate (see [`Curves::dead_reckoning`]).
fn evaluate_without_truth(seq: &Sequence, p: &Prepared, options: &EvalOptions) -> Evaluation {
    let a = &p.aligned;
    let mut e = empty_evaluation(seq);
    e.duration_s = a.duration_s();
    e.imu_samples = a.len();
    // Each figure says it in short; what loading looked for is said once.
    let why = crate::signals::NO_GROUND_TRUTH;
    e.no_ground_truth = Some(seq.ground_truth.as_ref().err().map_or(why, String::as_str).to_string());
    e.nn_networks = p.nn_networks.clone();
    e.calibrated = p.calibrated.iter().map(|c| (c.name.clone(), calibrated_report(&seq.name, p, c))).collect();
    without_truth(&mut e, why, true);
    if options.curves {
        let (start, how) = match &seq.imu {
            Some(imu) => crate::still::gravity_start(imu, &crate::still::StillRule::default()),
            None => (Rotation3::identity(), String::new()),
        };
        let mut c = Curves { time_s: a.time_s.clone(), dead_reckoning: Some(how), ..Curves::default() };
        for v in Variant::ALL {
            if let Some(gyro) = p.gyro.get(v) {
                c.orientation.insert(v, kinematics::integrate_orientation(start, &kinematics::increments(gyro, &a.dt_s)));
            }
        }
        e.curves = Some(c);
    }
    e
}

fn empty_evaluation(seq: &Sequence) -> Evaluation {
    Evaluation {
        name: seq.name.clone(),
        source: seq.source.clone(),
        duration_s: 0.0,
        imu_samples: 0,
        ground_truth: ground_truth_info(seq),
        no_ground_truth: None,
        unavailable: None,
        signals: SignalsReport::default(),
        densities: DensitiesReport::default(),
        velocity: VelocityReport::default(),
        orientation: OrientationReport::default(),
        position: PositionReport::default(),
        biases: bias_report(seq),
        nn_in_sample: NnInSample::default(),
        nn_networks: BTreeMap::new(),
        calibrated: BTreeMap::new(),
        warnings: seq.warnings.iter().map(ToString::to_string).collect(),
        curves: None,
    }
}

/// The whole evaluation of METHOD.md §6 on one prepared sequence.
pub fn evaluate(seq: &Sequence, p: &Prepared, options: &EvalOptions) -> Evaluation {
    let a = &p.aligned;
    let n = a.len();
    let (Some(truth), Some(gyro_pgt), Some(acc_pgt)) = (&a.truth, &p.gyro.pgt, &p.acc.pgt) else {
        return evaluate_without_truth(seq, p, options);
    };
    let mut e = empty_evaluation(seq);
    e.duration_s = a.duration_s();
    e.imu_samples = n;
    e.nn_in_sample = NnInSample::of(&p.nn_networks, &seq.name, a);
    e.nn_networks = p.nn_networks.clone();
    e.calibrated = p.calibrated.iter().map(|c| (c.name.clone(), calibrated_report(&seq.name, p, c))).collect();
    let median_dt = a.median_dt_s();
    let lag = |window_s: u32| (f64::from(window_s) / median_dt).round() as usize;
    // Each window apart, on every core there is (`par`): the same bits as one after another.
    let per_window = |f: &(dyn Fn(usize) -> Option<f64> + Sync)| -> PerWindow {
        let values = par::map(&WINDOWS_S, |&w| f(lag(w)));
        WINDOWS_S.iter().map(|w| w.to_string()).zip(values).collect()
    };

    // Step 1: signals, the two sensors side by side.
    let per_sensor = par::map(&Sensor::ALL, |&sensor| {
        let signals = p.sensor(sensor);
        let pgt = match sensor {
            Sensor::Gyro => gyro_pgt,
            Sensor::Acc => acc_pgt,
        };
        let stats = Variant::MEASURED.map(|v| signals.get(v).map(|x| metrics::signal_stats(x, pgt)));
        (stats, options.densities.then(|| densities(p, sensor, pgt)))
    });
    for (&sensor, (stats, dens)) in Sensor::ALL.iter().zip(per_sensor) {
        let (to, dens_to) = match sensor {
            Sensor::Gyro => (&mut e.signals.gyro, &mut e.densities.gyro),
            Sensor::Acc => (&mut e.signals.acc, &mut e.densities.acc),
        };
        for (v, x) in Variant::MEASURED.into_iter().zip(stats) {
            to.set(v, x, p.why_missing(sensor, v));
        }
        if let Some(d) = dens {
            *dens_to = d;
        }
    }

    // Step 2: velocity with GT orientation; orientation from each angular rate.
    let mut curves = options.curves.then(|| Curves {
        time_s: a.time_s.clone(),
        velocity_truth: truth.velocity_in_world.clone(),
        position_truth: truth.position_in_world.clone(),
        orientation_truth: truth.world_from_imu.clone(),
        ..Curves::default()
    });
    let curve_variants = if options.curves { &Variant::ALL[..] } else { &Variant::MEASURED[..] };
    for &v in curve_variants {
        if let Some(acc) = p.acc.get(v) {
            let est = kinematics::integrate_velocity(truth.velocity_in_world[0], &truth.world_from_imu, acc, &a.dt_s);
            if v != Variant::Pgt {
                e.velocity.ave.set(v, Some(metrics::ave(&truth.velocity_in_world, &est)), None);
                e.velocity.rve.set(v, Some(per_window(&|l| metrics::rve(&truth.velocity_in_world, &est, l))), None);
            }
            if let Some(c) = curves.as_mut() {
                c.velocity.insert(v, est);
            }
        } else {
            e.velocity.ave.set(v, None, p.why_missing(Sensor::Acc, v));
            e.velocity.rve.set(v, None, p.why_missing(Sensor::Acc, v));
        }
    }
    // Each angular rate's orientation apart: the increments, and the estimate's errors where
    // it is a row of the tables (PGT's too where curves are drawn).
    let turned = par::map(&Variant::ALL, |&v| {
        let inc = kinematics::increments(p.gyro.get(v)?, &a.dt_s);
        let estimate = (v != Variant::Pgt || options.curves).then(|| {
            let est = kinematics::integrate_orientation(truth.world_from_imu[0], &inc);
            let aoe = metrics::aoe_deg(&truth.world_from_imu, &est);
            let roe = per_window(&|l| metrics::roe_deg(&truth.world_from_imu, &est, l));
            let error_deg = options.curves.then(|| metrics::orientation_error_deg(&truth.world_from_imu, &est));
            (est, aoe, roe, error_deg)
        });
        Some((inc, estimate))
    });
    let mut increments: BTreeMap<Variant, Vec<Rotation3<f64>>> = BTreeMap::new();
    for (v, turned) in Variant::ALL.into_iter().zip(turned) {
        let Some((inc, estimate)) = turned else {
            e.orientation.aoe_deg.set(v, None, p.why_missing(Sensor::Gyro, v));
            e.orientation.roe_deg.set(v, None, p.why_missing(Sensor::Gyro, v));
            continue;
        };
        if let Some((est, aoe, roe, error_deg)) = estimate {
            e.orientation.aoe_deg.set(v, Some(aoe), None);
            e.orientation.roe_deg.set(v, Some(roe), None);
            if let (Some(c), Some(error_deg)) = (curves.as_mut(), error_deg) {
                c.orientation_error_deg.insert(v, error_deg);
                c.orientation.insert(v, est);
            }
        }
        increments.insert(v, inc);
    }
    // PGT is the reference, not a row of the AOE table.
    e.orientation.aoe_deg.missing.remove(&Variant::Pgt);
    e.orientation.roe_deg.missing.remove(&Variant::Pgt);

    // Step 3: position, 16 combinations; one pass per angular rate and reset period.
    let ate_len = metrics::ate_samples(&a.time_s);
    let accs: Vec<(Variant, &[Vec3])> = Variant::ALL.iter().filter_map(|&v| p.acc.get(v).map(|x| (v, x))).collect();
    let acc_slices: Vec<&[Vec3]> = accs.iter().map(|(_, x)| *x).collect();
    let mut jobs: Vec<(Variant, Option<u32>)> = Vec::new();
    for &gyro in increments.keys() {
        jobs.push((gyro, None));
        jobs.extend(WINDOWS_S.iter().map(|&w| (gyro, Some(w))));
    }
    let run = |&(gyro, window): &(Variant, Option<u32>)| -> Option<Vec<f64>> {
        let inc = &increments[&gyro];
        match window {
            None => Some(
                kinematics::position_sq_errors(truth, &acc_slices, inc, &a.dt_s, usize::MAX, ate_len)
                    .into_iter()
                    .map(|s| metrics::rms(s, ate_len))
                    .collect(),
            ),
            Some(w) => {
                let l = lag(w);
                (l > 0 && l < n).then(|| {
                    kinematics::position_sq_errors(truth, &acc_slices, inc, &a.dt_s, l, n).into_iter().map(|s| metrics::rms(s, n)).collect()
                })
            }
        }
    };
    let results = par::map(&jobs, run);

    for acc in Variant::ALL {
        for gyro in Variant::ALL {
            if accs.iter().any(|(v, _)| *v == acc) && increments.contains_key(&gyro) {
                continue;
            }
            let key = combo_key(acc, gyro);
            let why = p.why_missing(Sensor::Acc, acc).or(p.why_missing(Sensor::Gyro, gyro)).unwrap_or("not computed");
            e.position.ate_60s.values.insert(key.clone(), None);
            e.position.rte.values.insert(key.clone(), None);
            e.position.ate_60s.missing.insert(key.clone(), why.to_string());
            e.position.rte.missing.insert(key, why.to_string());
        }
    }
    for ((gyro, window), result) in jobs.iter().zip(results) {
        for (slot, (acc, _)) in accs.iter().enumerate() {
            let key = combo_key(*acc, *gyro);
            let value = result.as_ref().map(|r| r[slot]);
            match window {
                None => {
                    e.position.ate_60s.values.insert(key, value);
                }
                Some(w) => {
                    if let Some(windows) = e.position.rte.values.entry(key).or_insert(Some(PerWindow::new())) {
                        windows.insert(w.to_string(), value);
                    }
                }
            }
        }
    }
    if let Some(c) = curves.as_mut() {
        let combos: Vec<(Variant, &[Vec3], Variant)> =
            accs.iter().flat_map(|&(acc, x)| increments.keys().map(move |&gyro| (acc, x, gyro))).collect();
        let positions =
            par::map(&combos, |&(_, acc, gyro)| kinematics::integrate(truth, acc, &increments[&gyro], &a.dt_s, n).position_in_world);
        for (&(acc, _, gyro), position) in combos.iter().zip(positions) {
            c.position.insert((acc, gyro), position);
        }
    }
    e.curves = curves;
    e
}

/// Densities of `X − PGT` per axis for the measured variants of one sensor, on a common grid.
fn densities(p: &Prepared, sensor: Sensor, pgt: &[Vec3]) -> PerVariant<[Density; 3]> {
    let signals = p.sensor(sensor);
    let present: Vec<(Variant, &[Vec3])> = Variant::MEASURED.iter().filter_map(|&v| signals.get(v).map(|x| (v, x))).collect();
    let mut out = PerVariant::default();
    let mut per_axis: Vec<Vec<Density>> = Vec::new();
    for axis in 0..3 {
        let mut sets: Vec<Vec<f64>> = present.iter().map(|(_, x)| x.iter().zip(pgt).map(|(a, b)| a[axis] - b[axis]).collect()).collect();
        let (grid, bandwidths) = metrics::density_grid(&mut sets);
        per_axis.push(sets.iter().zip(bandwidths).map(|(s, h)| metrics::density(s, &grid, h)).collect());
    }
    for (i, (v, _)) in present.iter().enumerate() {
        let [x, y, z] = [0, 1, 2].map(|axis| per_axis[axis][i].clone());
        out.set(*v, Some([x, y, z]), None);
    }
    for v in Variant::MEASURED {
        if signals.get(v).is_none() {
            out.set(v, None, p.why_missing(sensor, v));
        }
    }
    out
}

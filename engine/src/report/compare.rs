//! Calibrators side by side (METHOD.md §5.1): for every calibrator run on a sequence, the
//! numbers that decide whether a network beats a static calibration — the bias it removed, the
//! error left, AOE, AVE and the ATE of its acceleration with its own angular rate — with the
//! spread over training seeds for an ensemble, and what each calibrator saw in training.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::tables::{format_number, Cell, Table, IN_SAMPLE_MARK};
use super::Report;
use crate::metrics::{self, SignalStats};
use crate::provenance::NnInSample;
use crate::signals::{CalibratedSignals, Prepared, Sensor, SensorPair};
use crate::{kinematics, Vec3};

/// The median, range and every value over training seeds, and the ensemble's own value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub median: f64,
    pub min: f64,
    pub max: f64,
    /// In the order of the calibrator's `seeds`.
    pub per_seed: Vec<f64>,
    /// Of the ensemble (the mean of the seeds' outputs), which fills NN.
    pub ensemble: f64,
}

/// One number: plain for a single calibrator, with its spread for an ensemble of seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Metric {
    One(f64),
    Seeds(Spread),
}

impl Metric {
    fn of(ensemble: f64, per_seed: &[f64]) -> Metric {
        if per_seed.is_empty() {
            return Metric::One(ensemble);
        }
        let mut sorted = per_seed.to_vec();
        sorted.sort_by(f64::total_cmp);
        let k = sorted.len();
        let median = if k % 2 == 1 { sorted[k / 2] } else { (sorted[k / 2 - 1] + sorted[k / 2]) / 2.0 };
        Metric::Seeds(Spread { median, min: sorted[0], max: sorted[k - 1], per_seed: per_seed.to_vec(), ensemble })
    }

    /// The value a ranking reads: the median over seeds, or the one value.
    pub fn central(&self) -> f64 {
        match self {
            Metric::One(x) => *x,
            Metric::Seeds(s) => s.median,
        }
    }

    /// `4.32` or `4.32 [1.21–7.50]` (median [min–max] over seeds).
    pub fn display(&self) -> String {
        match self {
            Metric::One(x) => format_number(*x),
            Metric::Seeds(s) => format!("{} [{}–{}]", format_number(s.median), format_number(s.min), format_number(s.max)),
        }
    }
}

/// Per-axis mean and variance of `X − PGT` of one sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    pub mean: [Metric; 3],
    pub var: [Metric; 3],
}

/// What the calibrator took away on average, `mean(RAW) − mean(X)` per axis (rad/s, m/s²).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BiasRemoved {
    pub gyro: Option<[Metric; 3]>,
    pub acc: Option<[Metric; 3]>,
}

/// One calibrator on one sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibratedReport {
    /// `net`, `bias`, `affine` or `torchscript` per sensor.
    pub kinds: BTreeMap<Sensor, String>,
    pub gyro: Option<ErrorStats>,
    pub acc: Option<ErrorStats>,
    pub bias_removed: BiasRemoved,
    /// AOE of its angular rate, degrees.
    pub aoe_deg: Option<Metric>,
    /// AVE of its acceleration with ground-truth orientation, m/s.
    pub ave: Option<Metric>,
    /// ATE over the first 60 s of its acceleration with its own angular rate, m.
    pub ate_60s: Option<Metric>,
    /// Whether each sensor's model was trained or validated on this sequence.
    pub in_sample: NnInSample,
}

/// A calibrator as the report names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibratorInfo {
    pub name: String,
    /// `net`, `bias`, `affine` or `torchscript` per sensor.
    pub kind: BTreeMap<Sensor, String>,
    pub sensors: Vec<Sensor>,
    /// sha256 per sensor (of the weights, of a static fit's `model.json`, of an ensemble's members').
    pub sha256: BTreeMap<Sensor, String>,
    /// Training seeds of an ensemble (empty for one calibrator).
    pub seeds: Vec<u64>,
}

impl CalibratorInfo {
    /// Describes what `c` holds.
    pub fn of(c: &CalibratedSignals) -> CalibratorInfo {
        CalibratorInfo {
            name: c.name.clone(),
            kind: c.kinds.clone(),
            sensors: c.kinds.keys().copied().collect(),
            sha256: c.networks.iter().map(|(s, n)| (*s, n.weights_sha256.clone())).collect(),
            seeds: c.seeds.clone(),
        }
    }
}

/// The numbers of one set of calibrated signals.
struct Single {
    gyro: Option<SignalStats>,
    acc: Option<SignalStats>,
    removed_gyro: Option<[f64; 3]>,
    removed_acc: Option<[f64; 3]>,
    aoe: Option<f64>,
    ave: Option<f64>,
    ate: Option<f64>,
}

fn single(p: &Prepared, (gyro, acc): &SensorPair) -> Single {
    let a = &p.aligned;
    let removed = |x: &[Vec3], raw: &[Vec3]| {
        let (mx, mr) = (metrics::mean_vector(x), metrics::mean_vector(raw));
        std::array::from_fn(|k| mr[k] - mx[k])
    };
    let removed_gyro = gyro.as_ref().map(|g| removed(g, &p.gyro.raw));
    let removed_acc = acc.as_ref().map(|x| removed(x, &p.acc.raw));
    // Without ground truth only what the calibrator removed can be said.
    let (Some(truth), Some(gyro_pgt), Some(acc_pgt)) = (&a.truth, &p.gyro.pgt, &p.acc.pgt) else {
        return Single { gyro: None, acc: None, removed_gyro, removed_acc, aoe: None, ave: None, ate: None };
    };
    let inc = gyro.as_ref().map(|g| kinematics::increments(g, &a.dt_s));
    let aoe =
        inc.as_ref().map(|inc| metrics::aoe_deg(&truth.world_from_imu, &kinematics::integrate_orientation(truth.world_from_imu[0], inc)));
    let ave = acc.as_ref().map(|acc| {
        metrics::ave(
            &truth.velocity_in_world,
            &kinematics::integrate_velocity(truth.velocity_in_world[0], &truth.world_from_imu, acc, &a.dt_s),
        )
    });
    let ate = match (acc, &inc) {
        (Some(acc), Some(inc)) => {
            let len = metrics::ate_samples(&a.time_s);
            kinematics::position_sq_errors(truth, &[acc.as_slice()], inc, &a.dt_s, usize::MAX, len).first().map(|&s| metrics::rms(s, len))
        }
        _ => None,
    };
    Single {
        gyro: gyro.as_ref().map(|g| metrics::signal_stats(g, gyro_pgt)),
        acc: acc.as_ref().map(|x| metrics::signal_stats(x, acc_pgt)),
        removed_gyro,
        removed_acc,
        aoe,
        ave,
        ate,
    }
}

/// The report of calibrator `c` on the prepared sequence `name`.
pub fn calibrated_report(name: &str, p: &Prepared, c: &CalibratedSignals) -> CalibratedReport {
    let whole = single(p, &c.signals);
    let seeds: Vec<Single> = c.per_seed.iter().map(|s| single(p, s)).collect();
    let metric = |f: &dyn Fn(&Single) -> Option<f64>| -> Option<Metric> {
        let one = f(&whole)?;
        let per: Option<Vec<f64>> = seeds.iter().map(f).collect();
        Some(Metric::of(one, &per.unwrap_or_default()))
    };
    let axes = |f: &dyn Fn(&Single) -> Option<[f64; 3]>| -> Option<[Metric; 3]> {
        f(&whole)?;
        let [x, y, z] = [0, 1, 2].map(|k| metric(&|s: &Single| f(s).map(|v| v[k])));
        Some([x?, y?, z?])
    };
    let stats = |sensor: Sensor| -> Option<ErrorStats> {
        let get = move |s: &Single| match sensor {
            Sensor::Gyro => s.gyro,
            Sensor::Acc => s.acc,
        };
        Some(ErrorStats { mean: axes(&|s: &Single| get(s).map(|v| v.mean))?, var: axes(&|s: &Single| get(s).map(|v| v.var))? })
    };
    CalibratedReport {
        kinds: c.kinds.clone(),
        gyro: stats(Sensor::Gyro),
        acc: stats(Sensor::Acc),
        bias_removed: BiasRemoved { gyro: axes(&|s: &Single| s.removed_gyro), acc: axes(&|s: &Single| s.removed_acc) },
        aoe_deg: metric(&|s: &Single| s.aoe),
        ave: metric(&|s: &Single| s.ave),
        ate_60s: metric(&|s: &Single| s.ate),
        in_sample: NnInSample::of(&c.networks, name, &p.aligned),
    }
}

/// The comparison table: every calibrator on every sequence, static fits and networks alike,
/// with the spread over seeds and the in-sample marks; `None` when no calibrator was compared.
pub fn comparison_table(report: &Report) -> Option<Table> {
    let mut rows = Vec::new();
    for e in &report.sequences {
        for (name, c) in &e.calibrated {
            let mark = |s: Option<crate::provenance::InSample>| if s.is_some() { IN_SAMPLE_MARK } else { "" };
            let m = |x: &Option<Metric>, s: Option<crate::provenance::InSample>| {
                Cell::Text(x.as_ref().map_or("—".to_string(), |x| format!("{}{}", x.display(), mark(s))))
            };
            let both = c.in_sample.gyro.or(c.in_sample.acc);
            let removed = |v: &Option<[Metric; 3]>, s| {
                Cell::Text(
                    v.as_ref()
                        .map_or("—".into(), |v| format!("{}{}", v.iter().map(Metric::display).collect::<Vec<_>>().join(", "), mark(s))),
                )
            };
            rows.push(vec![
                Cell::Text(e.name.clone()),
                Cell::Text(name.clone()),
                Cell::Text(c.kinds.iter().map(|(s, k)| format!("{} {k}", s.key())).collect::<Vec<_>>().join(", ")),
                removed(&c.bias_removed.gyro, c.in_sample.gyro),
                removed(&c.bias_removed.acc, c.in_sample.acc),
                m(&c.aoe_deg, c.in_sample.gyro),
                m(&c.ave, c.in_sample.acc),
                m(&c.ate_60s, both),
            ]);
        }
    }
    (!rows.is_empty()).then(|| Table {
        name: "calibrators".into(),
        title: "Calibrators compared".into(),
        caption: format!(
            "Each calibrator on each sequence: the bias it removed, mean(RAW) − mean(X) per axis x, y, z [rad/s, m/s²]; AOE of its \
             angular rate [°]; AVE of its acceleration with ground-truth orientation [m/s]; ATE over the first 60 s of its acceleration \
             with its own angular rate [m]. An ensemble of seeds shows the median [min–max] over seeds (its mean output fills NN). \
             {IN_SAMPLE_MARK}: in-sample, the calibrator was trained or validated on this sequence, so not a held-out result. — : the \
             calibrator has no model for that sensor"
        ),
        header: [
            "sequence",
            "calibrator",
            "kind",
            "gyro bias removed [rad/s]",
            "acc bias removed [m/s²]",
            "AOE [°]",
            "AVE [m/s]",
            "ATE 60 s [m]",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    })
}

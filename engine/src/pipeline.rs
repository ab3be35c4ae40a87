//! One sequence's whole evaluation — prepare, calibrate, evaluate — the same for `eval`,
//! `figures`, `export`, `record`, `allan`, the window and the browser.
//!
//! The one failure rule: what can be computed is kept, and what cannot says why. A sequence
//! without IMU data, or whose IMU cannot be aligned with its ground truth, keeps its provided
//! biases; a calibrator that fails leaves NN empty with its error (and is named in
//! [`Outcome::errors`], for a command that must refuse to write a report missing
//! what the user asked for).

use std::collections::VecDeque;
use std::sync::Arc;

use crate::calib::sets::{CalibratorSets, Compared};
use crate::calib::{Calibration, Calibrators};
use crate::error::{Error, Result, Warning};
use crate::outliers::OutlierRule;
use crate::progress::Observer;
use crate::report::{self, CalibratorInfo, EvalOptions, Evaluation, Report};
use crate::{Prepared, Sequence};

/// What the calibrators did on a sequence, besides their outputs.
#[derive(Debug, Default)]
pub struct Outcome {
    /// What they warned of (also among the sequence's warnings).
    pub warnings: Vec<Warning>,
    /// Each that failed, `(set, error)` (NN's set as `"NN"` when no sets are compared); its
    /// outputs are missing with the error as the reason.
    pub errors: Vec<(String, Error)>,
}

/// A sequence with its calibrators run, not yet evaluated.
#[derive(Debug)]
pub struct Calibrated {
    /// The recording as loaded, with the calibrators' warnings added to its own.
    pub sequence: Sequence,
    /// Aligned IMU with RAW, NN, PB and PGT of both sensors, or why there is none.
    pub prepared: std::result::Result<Prepared, String>,
    /// What the calibrators did.
    pub calibrators: Outcome,
    options: EvalOptions,
}

impl Calibrated {
    /// The evaluation, by the options it was planned with.
    pub fn evaluate(self) -> Evaluated {
        let Calibrated { sequence, prepared, calibrators, options } = self;
        let (prepared, evaluation) = match prepared {
            Ok(p) => {
                let e = report::evaluate(&sequence, &p, &options);
                (Some(p), e)
            }
            Err(why) => (None, report::evaluate_biases_only(&sequence, &why)),
        };
        Evaluated { sequence, prepared, evaluation, calibrators }
    }
}

/// One evaluated sequence: the recording (its warnings with the calibrators'), its prepared
/// signal variants (absent where they cannot be computed), and the evaluation.
#[derive(Debug)]
pub struct Evaluated {
    /// The recording as loaded, with the calibrators' warnings added to its own.
    pub sequence: Sequence,
    /// Aligned IMU with RAW, NN, PB and PGT of both sensors; `None` where there is none.
    pub prepared: Option<Prepared>,
    /// Every table's and figure's numbers.
    pub evaluation: Evaluation,
    /// What the calibrators did.
    pub calibrators: Outcome,
}

/// Samples of NN per [`Evaluating::step`]: a block for each thread, so that the blocks of a step
/// run side by side where the build has threads, and a step stays one frame's work in the browser.
fn step_samples() -> usize {
    crate::calib::network::BLOCK * crate::base::par::threads()
}

/// What is left to run on a sequence.
enum Work {
    /// Nothing: evaluate.
    None,
    /// NN alone, a block of samples per step.
    Nn { set: Arc<Calibrators>, calibration: Calibration },
    /// The sets compared on it, one per step, the next first (NN's among them).
    Compared(VecDeque<Compared>),
}

/// A sequence's evaluation in steps: NN a block of samples per step, or one compared set per
/// step, then the evaluation. The browser draws, and Cancel is heard, between steps;
/// [`evaluate_one`] runs them back to back.
pub struct Evaluating {
    sequence: Sequence,
    /// The prepared variants, or why there are none.
    prepared: std::result::Result<Prepared, String>,
    work: Work,
    options: EvalOptions,
    errors: Vec<(String, Error)>,
}

impl Evaluating {
    /// Prepares `sequence` and plans what `sets` run on it.
    pub fn new(sequence: Sequence, sets: &CalibratorSets, options: &EvalOptions) -> Evaluating {
        let prepared = match &sequence.imu {
            None => Err("no IMU data".to_string()),
            Some(_) => Prepared::new(&sequence).map_err(|e| e.to_string()),
        };
        let mut evaluating = Evaluating { sequence, prepared, work: Work::None, options: *options, errors: Vec::new() };
        let Ok(prepared) = &mut evaluating.prepared else { return evaluating };
        let compared = sets.compared(&evaluating.sequence);
        let serving = sets.serving(&evaluating.sequence);
        if !compared.is_empty() {
            if let (false, Err(why)) = (compared.iter().any(|c| c.nn), &serving) {
                prepared.set_nn_missing(why);
            }
            evaluating.work = Work::Compared(compared.into());
            return evaluating;
        }
        match serving {
            Ok(set) => match Calibration::new(&set, &prepared.aligned.gyro_raw, &prepared.aligned.acc_raw) {
                Ok(calibration) => evaluating.work = Work::Nn { set, calibration },
                Err(e) => evaluating.fail("NN", true, e),
            },
            Err(why) => prepared.set_nn_missing(&why),
        }
        evaluating
    }

    /// What the next step does, and the share of the calibration done (0 to 1).
    pub fn doing(&self) -> (String, f64) {
        let name = &self.sequence.name;
        match &self.work {
            Work::None => (format!("evaluating {name}"), 1.0),
            Work::Nn { calibration, .. } => (format!("calibrating {name} (NN)"), calibration.fraction()),
            Work::Compared(queue) => (format!("calibrating {name} ({})", queue.front().map_or("", |c| c.name.as_str())), 0.0),
        }
    }

    /// Runs the next step of the calibrators; `true` once only the evaluation is left.
    pub fn step(&mut self) -> bool {
        self.step_by(step_samples())
    }

    /// A step of about `samples` samples of NN (at least one block).
    fn step_by(&mut self, samples: usize) -> bool {
        let Ok(prepared) = &mut self.prepared else { return true };
        match std::mem::replace(&mut self.work, Work::None) {
            Work::None => return true,
            Work::Nn { set, mut calibration } => match calibration.step(&set, samples) {
                Ok(false) => self.work = Work::Nn { set, calibration },
                Ok(true) => {
                    if let Err(e) = set.fill(prepared, calibration.finish()) {
                        self.fail("NN", true, e);
                    }
                }
                Err(e) => self.fail("NN", true, e),
            },
            Work::Compared(mut queue) => {
                if let Some(next) = queue.pop_front() {
                    if let Err(e) = next.set.apply_named(&next.name, prepared, next.nn) {
                        self.fail(&next.name, next.nn, e);
                    }
                }
                if !queue.is_empty() {
                    self.work = Work::Compared(queue);
                }
            }
        }
        matches!(self.work, Work::None)
    }

    /// A calibrator's failure: its outputs missing (NN too, with the error as the reason, where
    /// `nn`: it was NN's set), and the failure named.
    fn fail(&mut self, set: &str, nn: bool, e: Error) {
        if let (true, Ok(prepared)) = (nn, &mut self.prepared) {
            prepared.set_nn_missing(&format!("calibrator {set}: {e}"));
        }
        self.errors.push((set.to_string(), e));
    }

    /// Runs any steps still due; the calibrators' warnings join the sequence's.
    pub fn calibrate(mut self, sets: &CalibratorSets) -> Calibrated {
        // Nobody draws between these steps: each network's blocks all at once, on every core.
        while !self.step_by(usize::MAX) {}
        let warnings = match &self.prepared {
            Ok(_) => sets.take_warnings(),
            Err(_) => Vec::new(),
        };
        let Evaluating { mut sequence, prepared, options, errors, .. } = self;
        sequence.warnings.extend(warnings.iter().cloned());
        Calibrated { sequence, prepared, calibrators: Outcome { warnings, errors }, options }
    }

    /// Evaluates what the steps left (running any steps still due).
    pub fn finish(self, sets: &CalibratorSets) -> Evaluated {
        self.calibrate(sets).evaluate()
    }
}

/// Prepares, calibrates and evaluates one sequence (METHOD.md §6) by the module's rule.
pub fn evaluate_one(sequence: Sequence, sets: &CalibratorSets, options: &EvalOptions) -> Evaluated {
    Evaluating::new(sequence, sets, options).finish(sets)
}

/// Evaluates each sequence, then flags bias outliers across them all (by the default rule;
/// [`Report::flag_bias_outliers`] applies another). `each` sees every sequence once evaluated
/// (to print its warnings, or keep what the report does not hold); cancelled between sequences.
pub fn evaluate_all(
    sequences: Vec<Sequence>,
    sets: &CalibratorSets,
    options: &EvalOptions,
    observer: &dyn Observer,
    each: &mut dyn FnMut(&Evaluated),
) -> Result<Report> {
    let mut report = Report::default();
    let total = sequences.len() as u64;
    for (i, seq) in sequences.into_iter().enumerate() {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        observer.progress(i as u64, total, &seq.name);
        let evaluated = evaluate_one(seq, sets, options);
        each(&evaluated);
        report.add_calibrators(evaluated.prepared.iter().flat_map(|p| &p.calibrated).map(CalibratorInfo::of));
        report.sequences.push(evaluated.evaluation);
    }
    report.flag_bias_outliers(&OutlierRule::default());
    observer.progress(total, total, "evaluated");
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::synthetic::{generate, SyntheticConfig};

    #[test]
    fn stepped_and_whole_evaluations_agree_and_failures_keep_the_rest() {
        let seq = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(3) });
        let sets = CalibratorSets::bundled();
        let options = EvalOptions { curves: false, densities: true };
        let whole = evaluate_one(seq.clone(), &sets, &options);
        let mut stepped = Evaluating::new(seq.clone(), &sets, &options);
        let mut steps = 0;
        while !stepped.step() {
            steps += 1;
        }
        let stepped = stepped.finish(&sets);
        assert!(steps >= 1, "NN ran in steps");
        let json = |e: &Evaluated| serde_json::to_string(&e.evaluation).expect("JSON");
        assert_eq!(json(&whole), json(&stepped));
        assert!(whole.evaluation.orientation.aoe_deg.nn.is_some(), "the bundled set filled NN");

        // No IMU: the biases, and why the rest is missing.
        let mut no_imu = seq;
        no_imu.imu = None;
        let e = evaluate_one(no_imu, &sets, &options);
        assert!(e.prepared.is_none() && e.evaluation.unavailable.as_deref() == Some("no IMU data"));
        assert!(e.evaluation.biases.gyro_mean.is_some());
    }

    #[test]
    fn a_compared_set_that_fails_leaves_nn_and_its_reason_as_they_were() {
        use crate::calib::sets::BUNDLED;
        use crate::calib::static_fit::{self, StaticKind};
        use crate::calib::SensorCalibrator;
        use crate::{Sensor, Variant};
        let flight = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(3) });
        // A bias fit whose offset puts its output beyond the gyroscope's physical range: refused.
        let mut meta = static_fit::train(StaticKind::Bias, Sensor::Gyro, std::slice::from_ref(&flight), &[], 10.0).expect("fits");
        meta.offset = [1e6; 3];
        let bad = Calibrators { gyro: Some(SensorCalibrator::fitted("bad".into(), meta).expect("fitted")), acc: None };
        // An IMU no bundled set was made for, NN chosen to be the bundled set's: NN stays empty.
        let other = Sequence { synthetic: None, imu_model: Some("another IMU".into()), ..flight };
        let mut sets = CalibratorSets::bundled();
        sets.add("bad", Arc::new(bad));
        assert!(sets.choose_nn(BUNDLED));
        let Err(why) = sets.serving(&other) else { panic!("no bundled set was made for this IMU") };
        let e = evaluate_one(other, &sets, &EvalOptions::default());
        assert_eq!(e.calibrators.errors.iter().map(|(set, _)| set.as_str()).collect::<Vec<_>>(), ["bad"]);
        let prepared = e.prepared.expect("prepared");
        assert_eq!(prepared.why_missing(Sensor::Gyro, Variant::Nn), Some(why.as_str()), "NN's reason is the set rule's");
        assert!(e.evaluation.orientation.aoe_deg.raw.is_some(), "RAW evaluated");
    }
}

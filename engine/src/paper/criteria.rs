//! The claims checked: each criterion in words ([`Criterion::describe`]) and its figure computed
//! from the run's [`Evaluation`] fields only ([`Criterion::check`]); a claim holds where every
//! part holds.

use crate::metrics::WINDOWS_S;
use crate::outliers::BiasSource;
use crate::report::{Evaluation, Report};
use crate::signals::Variant;

use super::read::{
    ate_of, ave_of, combo_label, factor, nn_in_sample, num, pct, rte_windows, sensor_acc, sensor_gyro, slope, stats_of, vlabels,
    window_value,
};
use super::{Claim, Combo, Criterion, Quorum};

/// The result of a check.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Holds,
    Fails,
    /// Not checkable on this run, and why.
    NotCheckable(String),
}

impl Outcome {
    /// ✔, ✘ or `(not checkable)`.
    pub fn short(&self) -> &'static str {
        match self {
            Outcome::Holds => "✔",
            Outcome::Fails => "✘",
            Outcome::NotCheckable(_) => "(not checkable)",
        }
    }
    /// ✔, ✘ or "not checkable on this run: <why>".
    pub fn mark(&self) -> String {
        match self {
            Outcome::Holds => "✔".into(),
            Outcome::Fails => "✘".into(),
            Outcome::NotCheckable(why) => format!("not checkable on this run: {why}"),
        }
    }
}

/// One criterion checked.
#[derive(Debug, Clone, PartialEq)]
pub struct PartResult {
    /// How the criterion reads the claim, in words.
    pub interpretation: String,
    /// The figure measured on this run (per sequence).
    pub measured: String,
    pub outcome: Outcome,
}

/// One claim checked: holds where every part holds, fails where any part fails, else not checkable.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimResult {
    pub id: String,
    pub text: String,
    pub note: Option<String>,
    pub parts: Vec<PartResult>,
    pub outcome: Outcome,
}

/// Checks `claim` on the sequences `scope` of `report` (the bias-outlier criterion looks at all
/// of `report`'s sequences, as its test does).
pub fn check_claim(claim: &Claim, report: &Report, scope: &[&Evaluation]) -> ClaimResult {
    let parts: Vec<PartResult> = claim.criteria.iter().map(|c| c.check(report, scope)).collect();
    let outcome = if parts.iter().any(|p| p.outcome == Outcome::Fails) {
        Outcome::Fails
    } else if let Some(why) = parts.iter().find_map(|p| match &p.outcome {
        Outcome::NotCheckable(w) => Some(w.clone()),
        _ => None,
    }) {
        Outcome::NotCheckable(why)
    } else {
        Outcome::Holds
    };
    ClaimResult { id: claim.id.clone(), text: claim.text.clone(), note: claim.note.clone(), parts, outcome }
}

/// Per-sequence values of a criterion: each sequence gives a value, or why it has none.
struct Gathered<T> {
    values: Vec<(String, T)>,
    skipped: Vec<String>,
}

impl<T> Gathered<T> {
    fn of(scope: &[&Evaluation], acc: Option<Variant>, gyro: Option<Variant>, f: impl Fn(&Evaluation) -> Result<T, String>) -> Self {
        let mut g = Gathered { values: Vec::new(), skipped: Vec::new() };
        for e in scope {
            if nn_in_sample(e, acc, gyro) {
                g.skipped.push(format!("{}: NN in-sample ({}), left out", e.name, e.nn_in_sample.describe()));
                continue;
            }
            match f(e) {
                Ok(v) => g.values.push((e.name.clone(), v)),
                Err(why) => g.skipped.push(format!("{}: {why}", e.name)),
            }
        }
        g
    }

    /// The outcome of a per-sequence test under `quorum`, and the measured text.
    fn judge(self, quorum: Quorum, show: impl Fn(&T) -> String, passes: impl Fn(&T) -> bool) -> (String, Outcome) {
        let mut measured: Vec<String> = self.values.iter().map(|(n, v)| format!("{n}: {}", show(v))).collect();
        measured.extend(self.skipped.iter().cloned());
        let text = if measured.is_empty() { "no sequence".to_string() } else { measured.join("; ") };
        if self.values.is_empty() {
            let why = if self.skipped.is_empty() { "no sequence with IMU data".to_string() } else { self.skipped.join("; ") };
            return (text, Outcome::NotCheckable(why));
        }
        let passed = self.values.iter().filter(|(_, v)| passes(v)).count();
        (text, if quorum.holds(passed, self.values.len()) { Outcome::Holds } else { Outcome::Fails })
    }
}

impl Criterion {
    /// How this criterion reads its claim, in words.
    pub fn describe(&self) -> String {
        match self {
            Criterion::BiasRemoved { sensor, variant, fraction } => format!(
                "removes more than {:.0} % of the bias: |mean({v} − PGT)| < {}·|mean(RAW − PGT)| on each axis of every sequence ({})",
                fraction * 100.0,
                num(1.0 - fraction),
                sensor.quantity(),
                v = variant.label()
            ),
            Criterion::VarianceKept { sensor, variant, tolerance } => format!(
                "leaves the variance as it is: var({v} − PGT) / var(RAW − PGT) within [{}, {}] on each axis of every sequence ({})",
                num(1.0 / (1.0 + tolerance)),
                num(1.0 + tolerance),
                sensor.quantity(),
                v = variant.label()
            ),
            Criterion::BiasFactor { sensor, variant, range, quorum } => format!(
                "bias reduction ‖mean(RAW − PGT)‖ / ‖mean({} − PGT)‖ (norm over the three axes, {}) {} {}",
                variant.label(),
                sensor.quantity(),
                range.words(),
                quorum.words()
            ),
            Criterion::NoiseFactor { sensor, variant, range, quorum } => format!(
                "noise reduction Σ var(RAW − PGT) / Σ var({} − PGT) (sum over the three axes, {}) {} {}",
                variant.label(),
                sensor.quantity(),
                range.words(),
                quorum.words()
            ),
            Criterion::AveFactor { variant, range, except } => format!(
                "AVE(RAW) / AVE({}) {} on every sequence{}",
                variant.label(),
                range.words(),
                if except.is_empty() { String::new() } else { format!(" except {}", except.join(", ")) }
            ),
            Criterion::AveBelow { variant, max_m_s } => format!("AVE({}) < {} m/s on every sequence", variant.label(), num(*max_m_s)),
            Criterion::RoeAbout { variants, window_s, value_deg, factor } => format!(
                "\"about {}°\": ROE over {window_s} s windows of {} within [{}°, {}°] (a factor {} either way) on every sequence",
                num(*value_deg),
                vlabels(variants),
                num(value_deg / factor),
                num(value_deg * factor),
                num(*factor)
            ),
            Criterion::RveGrowthFactor { variants, range } => format!(
                "growth rate = least-squares slope of RVE against the window length ({} s); slope(RAW) / slope(X) for X in {} {} on every sequence",
                WINDOWS_S.map(|w| w.to_string()).join(", "),
                vlabels(variants),
                range.words()
            ),
            Criterion::AteNotLowered { gyro, baseline_acc, candidates, tolerance } => format!(
                "with {g} angular rate no acceleration variant lowers ATE (first 60 s): ATE(X/{g}) ≥ {}·ATE({}/{g}) for X in {} on every sequence",
                num(1.0 - tolerance),
                baseline_acc.label(),
                vlabels(candidates),
                g = gyro.label()
            ),
            Criterion::AteFactor { gyro, baseline_acc, candidate_acc, range } => format!(
                "with {g} angular rate, ATE({b}/{g}) / ATE({c}/{g}) (first 60 s) {} on every sequence",
                range.words(),
                g = gyro.label(),
                b = baseline_acc.label(),
                c = candidate_acc.label()
            ),
            Criterion::RteFactor { baseline, candidates, range } => format!(
                "RTE({}) / RTE(X) for X in {} (acceleration/angular rate; estimate reset to the ground truth every t s) {} at every window t on every sequence",
                combo_label(baseline),
                candidates.iter().map(combo_label).collect::<Vec<_>>().join(", "),
                range.words()
            ),
            Criterion::RteBound { combo, window_s, min_m, max_m } => {
                let bound = match (min_m, max_m) {
                    (Some(lo), Some(hi)) => format!("between {} m and {} m", num(*lo), num(*hi)),
                    (Some(lo), None) => format!("≥ {} m", num(*lo)),
                    (None, Some(hi)) => format!("< {} m", num(*hi)),
                    (None, None) => "any value".into(),
                };
                format!("RTE({}) at t = {window_s} s (error accumulated per {window_s} s) {bound} on every sequence", combo_label(combo))
            }
            Criterion::RteMeanRatio { numerator, denominator, value, factor } => format!(
                "\"about {}×\": the mean over windows of RTE({}) / RTE({}) within [{}, {}] (a factor {} either way) on every sequence",
                num(*value),
                combo_label(numerator),
                combo_label(denominator),
                num(value / factor),
                num(value * factor),
                num(*factor)
            ),
            Criterion::PositionGap { a, b, within_m, for_s } => format!(
                "positions of {} and {} integrated from the ground-truth start stay within {} m of each other for every t ≤ {} s on every sequence",
                combo_label(a),
                combo_label(b),
                num(*within_m),
                num(*for_s)
            ),
            Criterion::BiasOutlier { sequence, axis } => format!(
                "{sequence}'s mean provided bias on {axis} is flagged by the bias-outlier test among the loaded sequences (leave-one-out prediction interval, Holm-adjusted p < α)"
            ),
        }
    }

    /// The criterion's figure on this run and whether it holds.
    pub fn check(&self, report: &Report, scope: &[&Evaluation]) -> PartResult {
        let (measured, outcome) = self.measure(report, scope);
        PartResult { interpretation: self.describe(), measured, outcome }
    }

    fn measure(&self, report: &Report, scope: &[&Evaluation]) -> (String, Outcome) {
        let every = Quorum::Every;
        match self {
            Criterion::BiasRemoved { sensor, variant, fraction } => {
                let g = Gathered::of(scope, sensor_acc(*sensor, *variant), sensor_gyro(*sensor, *variant), |e| {
                    let (raw, x) = (stats_of(e, *sensor, Variant::Raw)?, stats_of(e, *sensor, *variant)?);
                    Ok([0, 1, 2].map(|k| 1.0 - x.mean[k].abs() / raw.mean[k].abs()))
                });
                g.judge(
                    every,
                    |r| format!("removed x {}, y {}, z {}", pct(r[0]), pct(r[1]), pct(r[2])),
                    |r| r.iter().all(|&f| f > *fraction),
                )
            }
            Criterion::VarianceKept { sensor, variant, tolerance } => {
                let g = Gathered::of(scope, sensor_acc(*sensor, *variant), sensor_gyro(*sensor, *variant), |e| {
                    let (raw, x) = (stats_of(e, *sensor, Variant::Raw)?, stats_of(e, *sensor, *variant)?);
                    Ok([0, 1, 2].map(|k| x.var[k] / raw.var[k]))
                });
                let (lo, hi) = (1.0 / (1.0 + tolerance), 1.0 + tolerance);
                g.judge(
                    every,
                    |r| format!("variance ratio x {}, y {}, z {}", num(r[0]), num(r[1]), num(r[2])),
                    |r| r.iter().all(|&f| (lo..=hi).contains(&f)),
                )
            }
            Criterion::BiasFactor { sensor, variant, range, quorum } | Criterion::NoiseFactor { sensor, variant, range, quorum } => {
                let bias = matches!(self, Criterion::BiasFactor { .. });
                let g = Gathered::of(scope, sensor_acc(*sensor, *variant), sensor_gyro(*sensor, *variant), |e| {
                    let (raw, x) = (stats_of(e, *sensor, Variant::Raw)?, stats_of(e, *sensor, *variant)?);
                    Ok(if bias {
                        let norm = |m: [f64; 3]| m.iter().map(|v| v * v).sum::<f64>().sqrt();
                        factor(norm(raw.mean), norm(x.mean))
                    } else {
                        factor(raw.var.iter().sum(), x.var.iter().sum())
                    })
                });
                g.judge(*quorum, |f| format!("{}×{}", num(*f), range.remark(*f)), |f| range.holds(*f))
            }
            Criterion::AveFactor { variant, range, except } => {
                let kept: Vec<&Evaluation> = scope.iter().copied().filter(|e| !except.contains(&e.name)).collect();
                let ratio = |e: &Evaluation| -> Result<f64, String> { Ok(factor(ave_of(e, Variant::Raw)?, ave_of(e, *variant)?)) };
                let g = Gathered::of(&kept, Some(*variant), None, ratio);
                let (mut text, mut outcome) = g.judge(every, |f| format!("{}×{}", num(*f), range.remark(*f)), |f| range.holds(*f));
                let exempt: Vec<String> = scope
                    .iter()
                    .filter(|e| except.contains(&e.name))
                    .map(|e| match ratio(e) {
                        Ok(f) => format!("{} (exempted: {}×)", e.name, num(f)),
                        Err(why) => format!("{} (exempted: {why})", e.name),
                    })
                    .collect();
                if !exempt.is_empty() {
                    if kept.is_empty() {
                        text = exempt.join("; ");
                        outcome = Outcome::NotCheckable(format!(
                            "the claim exempts the outlier sequence, and no other sequence of the claim's scope is loaded with IMU data; measured on the exempted: {}",
                            exempt.join("; ")
                        ));
                    } else {
                        text = format!("{text}; {}", exempt.join("; "));
                    }
                }
                (text, outcome)
            }
            Criterion::AveBelow { variant, max_m_s } => {
                let g = Gathered::of(scope, Some(*variant), None, |e| ave_of(e, *variant));
                g.judge(every, |a| format!("AVE {} m/s", num(*a)), |a| *a < *max_m_s)
            }
            Criterion::RoeAbout { variants, window_s, value_deg, factor: f } => {
                let (lo, hi) = (value_deg / f, value_deg * f);
                let nn = variants.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, None, nn, |e| {
                    variants
                        .iter()
                        .map(|&v| {
                            let roe = &e.orientation.roe_deg;
                            window_value(roe.get(v), *window_s).map(|x| (v, x)).ok_or_else(|| {
                                format!(
                                    "no ROE of {} at {window_s} s ({})",
                                    v.label(),
                                    roe.missing.get(&v).map_or("sequence not longer than the window", String::as_str)
                                )
                            })
                        })
                        .collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |vs| vs.iter().map(|(v, x)| format!("{} {}°", v.label(), num(*x))).collect::<Vec<_>>().join(", "),
                    |vs| vs.iter().all(|(_, x)| (lo..=hi).contains(x)),
                )
            }
            Criterion::RveGrowthFactor { variants, range } => {
                let nn = variants.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, None, |e| {
                    let slope_of = |v: Variant| -> Result<f64, String> {
                        let rve = &e.velocity.rve;
                        let w = Some(rve.get(v).ok_or_else(|| {
                            format!("no RVE of {} ({})", v.label(), rve.missing.get(&v).map_or("absent", String::as_str))
                        })?);
                        let pts: Vec<(f64, f64)> =
                            WINDOWS_S.iter().filter_map(|&t| window_value(w, t).map(|y| (f64::from(t), y))).collect();
                        slope(&pts).ok_or_else(|| format!("fewer than two RVE windows of {}", v.label()))
                    };
                    let raw = slope_of(Variant::Raw)?;
                    variants.iter().map(|&v| Ok((v, factor(raw, slope_of(v)?)))).collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |vs| {
                        vs.iter().map(|(v, f)| format!("RAW/{} {}×{}", v.label(), num(*f), range.remark(*f))).collect::<Vec<_>>().join(", ")
                    },
                    |vs| vs.iter().all(|(_, f)| range.holds(*f)),
                )
            }
            Criterion::AteNotLowered { gyro, baseline_acc, candidates, tolerance } => {
                let nn_acc = candidates.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn_acc, Some(*gyro), |e| {
                    let base = ate_of(e, *baseline_acc, *gyro)?;
                    candidates.iter().map(|&c| Ok((c, ate_of(e, c, *gyro)? / base))).collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |vs| {
                        vs.iter()
                            .map(|(c, r)| {
                                format!("ATE({}/{g}) / ATE({}/{g}) = {}", c.label(), baseline_acc.label(), num(*r), g = gyro.label())
                            })
                            .collect::<Vec<_>>()
                            .join(", ")
                    },
                    |vs| vs.iter().all(|(_, r)| *r >= 1.0 - tolerance),
                )
            }
            Criterion::AteFactor { gyro, baseline_acc, candidate_acc, range } => {
                let g = Gathered::of(scope, Some(*candidate_acc), Some(*gyro), |e| {
                    Ok(factor(ate_of(e, *baseline_acc, *gyro)?, ate_of(e, *candidate_acc, *gyro)?))
                });
                g.judge(every, |f| format!("{}×{}", num(*f), range.remark(*f)), |f| range.holds(*f))
            }
            Criterion::RteFactor { baseline, candidates, range } => {
                let nn = candidates.iter().any(|c| c.contains(&Variant::Nn));
                let g = Gathered::of(scope, nn.then_some(Variant::Nn), nn.then_some(Variant::Nn), |e| {
                    let base = rte_windows(e, baseline)?;
                    candidates
                        .iter()
                        .map(|c| {
                            let w = rte_windows(e, c)?;
                            let f: Vec<(u32, f64)> = WINDOWS_S
                                .iter()
                                .filter_map(|&t| Some((t, factor(window_value(Some(base), t)?, window_value(Some(w), t)?))))
                                .collect();
                            if f.is_empty() {
                                Err(format!("no RTE window of {}", combo_label(c)))
                            } else {
                                Ok((*c, f))
                            }
                        })
                        .collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |cs| {
                        cs.iter()
                            .map(|(c, f)| {
                                let lo = f.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
                                let hi = f.iter().map(|x| x.1).fold(0.0, f64::max);
                                let each = f.iter().map(|(t, x)| format!("{t} s {}×", num(*x))).collect::<Vec<_>>().join(", ");
                                format!("RAW/RAW over {}: {}–{}× ({each})", combo_label(c), num(lo), num(hi))
                            })
                            .collect::<Vec<_>>()
                            .join("; ")
                    },
                    |cs| cs.iter().all(|(_, f)| f.iter().all(|(_, x)| range.holds(*x))),
                )
            }
            Criterion::RteBound { combo, window_s, min_m, max_m } => {
                let nn = combo.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, nn, |e| {
                    window_value(Some(rte_windows(e, combo)?), *window_s)
                        .ok_or_else(|| format!("no RTE of {} at {window_s} s (sequence not longer than the window)", combo_label(combo)))
                });
                g.judge(
                    every,
                    |x| format!("RTE({}, {window_s} s) {} m", combo_label(combo), num(*x)),
                    |x| min_m.is_none_or(|lo| *x >= lo) && max_m.is_none_or(|hi| *x < hi),
                )
            }
            Criterion::RteMeanRatio { numerator, denominator, value, factor: f } => {
                let nn = (numerator.contains(&Variant::Nn) || denominator.contains(&Variant::Nn)).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, nn, |e| {
                    let (a, b) = (rte_windows(e, numerator)?, rte_windows(e, denominator)?);
                    let r: Vec<f64> =
                        WINDOWS_S.iter().filter_map(|&t| Some(factor(window_value(Some(a), t)?, window_value(Some(b), t)?))).collect();
                    if r.is_empty() {
                        Err("no RTE window".into())
                    } else {
                        Ok(r.iter().sum::<f64>() / r.len() as f64)
                    }
                });
                let (lo, hi) = (value / f, value * f);
                g.judge(every, |x| format!("mean ratio {}×", num(*x)), |x| (lo..=hi).contains(x))
            }
            Criterion::PositionGap { a, b, within_m, for_s } => {
                let nn = (a.contains(&Variant::Nn) || b.contains(&Variant::Nn)).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, nn, |e| {
                    let c = e.curves.as_ref().ok_or("the evaluation kept no time series (curves)")?;
                    let get = |k: &Combo| c.position.get(&(k[0], k[1])).ok_or_else(|| format!("no position of {}", combo_label(k)));
                    let (pa, pb) = (get(a)?, get(b)?);
                    if c.time_s.last().is_none_or(|&t| t < *for_s) {
                        return Err(format!("shorter than {} s", num(*for_s)));
                    }
                    let gap = c
                        .time_s
                        .iter()
                        .zip(pa.iter().zip(pb))
                        .take_while(|(t, _)| **t <= *for_s)
                        .map(|(_, (p, q))| (p - q).norm())
                        .fold(0.0, f64::max);
                    Ok(gap)
                });
                g.judge(every, |x| format!("largest gap in the first {} s: {} m", num(*for_s), num(*x)), |x| *x <= *within_m)
            }
            Criterion::BiasOutlier { sequence, axis } => {
                if report.outlier_rule.source != BiasSource::Provided {
                    return (
                        String::new(),
                        Outcome::NotCheckable(format!("the run tested the {}, not the provided bias", report.outlier_rule.source.label())),
                    );
                }
                let Some(e) = report.sequences.iter().find(|e| &e.name == sequence) else {
                    return (String::new(), Outcome::NotCheckable(format!("{sequence} is not loaded")));
                };
                let sensor_has = if axis.starts_with("gyro") { e.biases.gyro_mean.is_some() } else { e.biases.acc_mean.is_some() };
                if !sensor_has {
                    return (String::new(), Outcome::NotCheckable(format!("{sequence}'s ground truth has no provided bias (poses only)")));
                }
                match e.biases.tests.get(axis) {
                    Some(cell) => {
                        let text = format!(
                            "{sequence} {axis}: {} against the others' interval [{}, {}], Holm-adjusted p {} (α {})",
                            num(cell.test.value),
                            num(cell.interval[0]),
                            num(cell.interval[1]),
                            num(cell.p_adjusted),
                            num(report.outlier_rule.alpha)
                        );
                        (text, if cell.flagged { Outcome::Holds } else { Outcome::Fails })
                    }
                    None => (
                        String::new(),
                        Outcome::NotCheckable(
                            report.bias_outliers_untested.clone().unwrap_or_else(|| format!("{axis} of {sequence} was not tested")),
                        ),
                    ),
                }
            }
        }
    }
}

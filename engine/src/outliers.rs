//! Per-sequence bias outliers as a statistical test with a stated false-flag rate.
//!
//! Each (sequence, axis) cell is compared with the interval that the *other* sequences predict
//! for a new sequence: with `m` others of mean `x̄` and standard deviation `s`,
//! `t = (x − x̄) / (s √(1 + 1/m))` is Student-t with `m − 1 = n − 2` degrees of freedom when
//! the sequences' biases are independent draws of one normal distribution (one unit, no
//! outlier). Its two-sided p-value is then adjusted by Holm's step-down method over every cell
//! tested at once (all sequences × the six axes), so that the chance of flagging *anything*
//! in a set with no outlier is at most α (the family-wise error rate), whatever the number of
//! sequences loaded. Holm rather than Benjamini–Hochberg: a flag here is read as "this
//! sequence is different", and one false flag already misleads.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// The default family-wise false-flag rate.
pub const DEFAULT_ALPHA: f64 = 0.05;

/// Fewest sequences with a value on an axis for its cells to be tested: two others give a
/// spread with one degree of freedom.
pub const MIN_SEQUENCES: usize = 3;

/// Which per-sequence bias is examined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BiasSource {
    /// The mean of the ground truth's provided biases (`b_w`, `b_a`).
    #[default]
    Provided,
    /// The mean of RAW − PGT: the bias as measured against the pseudo ground truth.
    RawError,
    /// The mean of NN − PGT: the bias a calibrator leaves behind.
    NnError,
}

impl BiasSource {
    /// All three, in the order a menu lists them.
    pub const ALL: [BiasSource; 3] = [BiasSource::Provided, BiasSource::RawError, BiasSource::NnError];
    /// Short label for menus and captions.
    pub fn label(self) -> &'static str {
        match self {
            BiasSource::Provided => "provided bias",
            BiasSource::RawError => "RAW − PGT",
            BiasSource::NnError => "NN − PGT",
        }
    }
    /// Command-line and JSON key.
    pub fn key(self) -> &'static str {
        match self {
            BiasSource::Provided => "provided",
            BiasSource::RawError => "raw_error",
            BiasSource::NnError => "nn_error",
        }
    }
}

/// How outliers are flagged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OutlierRule {
    /// Family-wise false-flag rate over all cells tested together.
    pub alpha: f64,
    /// The bias examined.
    pub source: BiasSource,
}

impl Default for OutlierRule {
    fn default() -> Self {
        OutlierRule { alpha: DEFAULT_ALPHA, source: BiasSource::Provided }
    }
}

impl OutlierRule {
    /// The rule in words, for reports and captions.
    pub fn describe(&self) -> String {
        format!(
            "A sequence's mean {} on an axis is flagged when it lies outside the interval the other loaded sequences predict \
             (leave-one-out prediction interval, Student-t with n − 2 degrees of freedom, assuming normally distributed \
             per-sequence biases) with Holm-adjusted p < {} over all sequences × axes tested together: with no outlier, \
             the chance that anything is flagged is at most {}. Needs at least {MIN_SEQUENCES} sequences with a value.",
            self.source.label(),
            self.alpha,
            self.alpha
        )
    }
}

/// The test of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellTest {
    /// The value examined.
    pub value: f64,
    /// Mean of the other sequences.
    pub others_mean: f64,
    /// `s √(1 + 1/m)`: the spread the others predict for a new sequence.
    pub predicted_sd: f64,
    /// Leave-one-out t statistic.
    pub t: f64,
    /// Two-sided p-value, unadjusted.
    pub p: f64,
}

/// Leave-one-out prediction tests of every value against the others; `None` with fewer than
/// [`MIN_SEQUENCES`] values. Means and spreads are computed in two passes per value (n is a
/// few dozen at most), never from running sums of squares.
pub fn leave_one_out(values: &[f64]) -> Option<Vec<CellTest>> {
    let n = values.len();
    if n < MIN_SEQUENCES {
        return None;
    }
    let m = (n - 1) as f64;
    let t_dist = StudentsT::new(0.0, 1.0, m - 1.0).ok()?;
    Some(
        (0..n)
            .map(|i| {
                let others = values.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &x)| x);
                let mean = others.clone().sum::<f64>() / m;
                let var = others.map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0);
                let predicted_sd = (var * (1.0 + 1.0 / m)).sqrt();
                let d = values[i] - mean;
                let t = if predicted_sd > 0.0 {
                    d / predicted_sd
                } else if d != 0.0 {
                    d.signum() * f64::INFINITY
                } else {
                    0.0
                };
                let p = if t.is_finite() { (2.0 * t_dist.sf(t.abs())).min(1.0) } else { 0.0 };
                CellTest { value: values[i], others_mean: mean, predicted_sd, t, p }
            })
            .collect(),
    )
}

/// Holm's step-down adjustment: the adjusted p-values, in the order given (each at most 1,
/// monotone in the raw p-values). A cell is flagged at level α when its adjusted p is below α.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let n = p.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; n];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((n - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// Half-width factor of the interval drawn around the others' mean: the Student-t quantile at
/// `1 − α / (2 · cells)`, so that a value outside it has a Bonferroni-adjusted p below α (the
/// first step of Holm's method; later steps may flag a value slightly inside).
pub fn interval_quantile(alpha: f64, cells: usize, n_sequences: usize) -> Option<f64> {
    if n_sequences < MIN_SEQUENCES || cells == 0 {
        return None;
    }
    let t_dist = StudentsT::new(0.0, 1.0, (n_sequences - 2) as f64).ok()?;
    Some(t_dist.inverse_cdf(1.0 - alpha / (2.0 * cells as f64)))
}

/// The result of one cell within its family.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// The leave-one-out test.
    #[serde(flatten)]
    pub test: CellTest,
    /// Holm-adjusted p-value over the whole family.
    pub p_adjusted: f64,
    /// The interval the others predict: `others_mean ± q · predicted_sd`, `q` of
    /// [`interval_quantile`].
    pub interval: [f64; 2],
    /// Whether `p_adjusted < α`.
    pub flagged: bool,
}

/// Tests every cell of a family at once: `axes[k]` holds the values of the sequences that have
/// one on axis k. Axes with fewer than [`MIN_SEQUENCES`] values are not tested (`None`) and do
/// not count towards the adjustment.
pub fn test_family(axes: &[Vec<f64>], alpha: f64) -> Vec<Option<Vec<CellResult>>> {
    let tests: Vec<Option<Vec<CellTest>>> = axes.iter().map(|v| leave_one_out(v)).collect();
    let p: Vec<f64> = tests.iter().flatten().flatten().map(|t| t.p).collect();
    let cells = p.len();
    let mut adjusted = holm(&p).into_iter();
    tests
        .into_iter()
        .zip(axes)
        .map(|(t, values)| {
            let t = t?;
            let q = interval_quantile(alpha, cells, values.len()).unwrap_or(f64::INFINITY);
            Some(
                t.into_iter()
                    .map(|test| {
                        let p_adjusted = adjusted.next().unwrap_or(1.0);
                        let half = if test.predicted_sd > 0.0 { q * test.predicted_sd } else { 0.0 };
                        CellResult {
                            test,
                            p_adjusted,
                            interval: [test.others_mean - half, test.others_mean + half],
                            flagged: p_adjusted < alpha,
                        }
                    })
                    .collect(),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_matches_a_worked_example() {
        // p = (0.01, 0.04, 0.03, 0.005): sorted 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, 0.04·1 → 0.06.
        let adj = holm(&[0.01, 0.04, 0.03, 0.005]);
        let want = [0.03, 0.06, 0.06, 0.02];
        for (a, w) in adj.iter().zip(want) {
            assert!((a - w).abs() < 1e-12, "{adj:?}");
        }
    }

    #[test]
    fn leave_one_out_matches_its_definition() {
        let values = [1.0, 2.0, 3.0, 4.0, 10.0];
        let tests = leave_one_out(&values).expect("enough values");
        // Without 10: mean 2.5, sample sd sqrt(5/3), m = 4.
        let sd = (5.0f64 / 3.0).sqrt() * (1.0 + 0.25f64).sqrt();
        assert!((tests[4].t - 7.5 / sd).abs() < 1e-12);
        assert!(tests[4].p < 0.02 && tests[0].p > 0.1, "{tests:?}");
        // t = 5.196 with 3 degrees of freedom, whose two-sided p has the closed form
        // 1 − (2/π)(x/(1 + x²) + atan x), x = t/√3: 0.0138468.
        assert!((tests[4].p - 0.013_846_8).abs() < 1e-6, "{}", tests[4].p);
        assert!(leave_one_out(&[1.0, 2.0]).is_none());
        let q = interval_quantile(0.05, 1, 5).expect("quantile");
        assert!((q - 3.182).abs() < 1e-3, "t(0.975; 3) = 3.182, got {q}");
    }

    /// Sets of sequences from one distribution, no outlier: the fraction of sets that flag
    /// anything stays within binomial noise of α (Holm controls it at most at α; the six axes
    /// are independent, so it is close to α, not far below).
    #[test]
    fn false_flag_rate_under_the_null_is_alpha() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let sets = 4000;
        for n in [3, 5, 12] {
            for alpha in [0.05, 0.2] {
                let flagged = (0..sets)
                    .filter(|_| {
                        let axes: Vec<Vec<f64>> = (0..6).map(|_| (0..n).map(|_| StandardNormal.sample(&mut rng)).collect()).collect();
                        test_family(&axes, alpha).iter().flatten().flatten().any(|c| c.flagged)
                    })
                    .count();
                let rate = flagged as f64 / sets as f64;
                let se = (alpha * (1.0 - alpha) / sets as f64).sqrt();
                eprintln!("n = {n}, alpha = {alpha}: {rate:.4} of {sets} null sets flag something");
                assert!(rate < alpha + 3.0 * se, "n = {n}, alpha = {alpha}: false-flag rate {rate}");
                assert!(rate > 0.6 * alpha, "n = {n}, alpha = {alpha}: {rate}, far more conservative than stated");
            }
        }
        // An injected offset of 8 standard deviations on one cell is found, and only there.
        let mut axes: Vec<Vec<f64>> = (0..6).map(|_| (0..8).map(|_| StandardNormal.sample(&mut rng)).collect()).collect();
        axes[3][5] += 8.0;
        let results = test_family(&axes, 0.05);
        assert!(results[3].as_ref().expect("tested")[5].flagged, "{results:?}");
    }
}

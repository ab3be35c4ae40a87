//! Per-sequence bias outliers as a statistical test with a stated false-flag rate.
//!
//! Each (sequence, axis) cell is compared with the interval that the *other* sequences predict
//! for a new sequence: with `m` others of mean `x̄` and standard deviation `s`,
//! `t = (x − x̄) / (s √(1 + 1/m))` is Student-t with `m − 1 = n − 2` degrees of freedom when
//! the sequences' biases are independent draws of one normal distribution (one unit, no
//! outlier). Its two-sided p-value is then adjusted by Holm's step-down method over every cell
//! tested at once (all sequences × the six axes), so that the chance of flagging *anything*
//! in a set with no outlier is at most α (the family-wise error rate), whatever the number of
//! sequences loaded. Holm by default rather than Benjamini–Hochberg: a flag here is read as
//! "this sequence is different", and one false flag already misleads. Benjamini–Hochberg
//! ([`Adjustment::BenjaminiHochberg`]) is offered for fleets of hundreds of recordings, where
//! Holm loses power: it bounds the expected fraction of false flags among the flags instead.
//!
//! Several families (one per unit, say) may be tested at once ([`test_families`]): each cell is
//! compared only with the others of its family, and the adjustment spans every cell of every
//! family, so the stated rate holds for the whole set.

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

/// How the p-values of all cells tested together are adjusted for their number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Adjustment {
    /// Holm's step-down method: the family-wise error rate (the chance of any false flag) ≤ α.
    #[default]
    Holm,
    /// Benjamini–Hochberg's step-up method: the false discovery rate (the expected fraction of
    /// false flags among the flags) ≤ α, for independent cells.
    #[serde(rename = "bh")]
    BenjaminiHochberg,
}

impl Adjustment {
    /// Command-line and JSON key.
    pub fn key(self) -> &'static str {
        match self {
            Adjustment::Holm => "holm",
            Adjustment::BenjaminiHochberg => "bh",
        }
    }
    /// The adjusted p-values of `p`, in the order given.
    pub fn adjust(self, p: &[f64]) -> Vec<f64> {
        match self {
            Adjustment::Holm => holm(p),
            Adjustment::BenjaminiHochberg => benjamini_hochberg(p),
        }
    }
    /// What a flag at `alpha` guarantees, in words.
    fn guarantee(self, alpha: f64) -> String {
        match self {
            Adjustment::Holm => {
                format!("Holm-adjusted p < {alpha} over all sequences × axes tested together: with no outlier, the chance that anything is flagged is at most {alpha}")
            }
            Adjustment::BenjaminiHochberg => format!(
                "Benjamini–Hochberg-adjusted p < {alpha} over all sequences × axes tested together: the expected fraction of false flags among the flags is at most {alpha} \
                 (a false-discovery rate, weaker than Holm's family-wise rate: with no outlier the chance of any flag is still at most {alpha})"
            ),
        }
    }
    /// The largest raw p-value flagged at `alpha` among `p` (all cells of the test), or the
    /// first step's threshold `alpha / cells` when none is: the interval drawn at this p holds
    /// exactly the unflagged values for Benjamini–Hochberg, and is Bonferroni's for Holm.
    fn critical_p(self, p: &[f64], alpha: f64) -> f64 {
        let m = p.len().max(1) as f64;
        match self {
            Adjustment::Holm => alpha / m,
            Adjustment::BenjaminiHochberg => {
                let mut sorted = p.to_vec();
                sorted.sort_by(f64::total_cmp);
                let k = sorted.iter().enumerate().rev().find(|&(i, &x)| x <= alpha * (i + 1) as f64 / m).map_or(1, |(i, _)| i + 1);
                alpha * k as f64 / m
            }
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
    /// The rule in words, for reports and captions (Holm's adjustment, one family).
    pub fn describe(&self) -> String {
        self.describe_adjusted(Adjustment::Holm)
    }

    /// The rule in words with `adjust` as the adjustment.
    pub fn describe_adjusted(&self, adjust: Adjustment) -> String {
        format!(
            "A sequence's mean {} on an axis is flagged when it lies outside the interval the other loaded sequences predict \
             (leave-one-out prediction interval, Student-t with n − 2 degrees of freedom, assuming normally distributed \
             per-sequence biases) with {}. Needs at least {MIN_SEQUENCES} sequences with a value.",
            self.source.label(),
            adjust.guarantee(self.alpha),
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
/// [`MIN_SEQUENCES`] values. Up to [`DIRECT_LIMIT`] values, each value's others' mean and spread
/// are computed in two passes, never from running sums of squares; beyond, a fleet's thousands
/// would cost O(n²), so each is downdated from the whole set's centred sums (exact algebra), and
/// computed directly again where the downdate would cancel most of its digits.
pub fn leave_one_out(values: &[f64]) -> Option<Vec<CellTest>> {
    let n = values.len();
    if n < MIN_SEQUENCES {
        return None;
    }
    let m = (n - 1) as f64;
    let t_dist = StudentsT::new(0.0, 1.0, m - 1.0).ok()?;
    let direct = |i: usize| {
        let others = values.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &x)| x);
        let mean = others.clone().sum::<f64>() / m;
        (mean, others.map(|x| (x - mean).powi(2)).sum::<f64>())
    };
    let whole = (n > DIRECT_LIMIT).then(|| {
        let mean = values.iter().sum::<f64>() / n as f64;
        (mean, values.iter().map(|x| (x - mean).powi(2)).sum::<f64>())
    });
    Some(
        (0..n)
            .map(|i| {
                let (mean, m2) = match whole {
                    Some((mean_all, m2_all)) => {
                        let d = values[i] - mean_all;
                        let m2 = m2_all - d * d * n as f64 / m;
                        if m2 > 1e-6 * m2_all {
                            (mean_all - d / m, m2)
                        } else {
                            direct(i)
                        }
                    }
                    None => direct(i),
                };
                let var = m2 / (m - 1.0);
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

/// Most values [`leave_one_out`] tests by direct two-pass sums (every EuRoC-sized set).
pub const DIRECT_LIMIT: usize = 64;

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

/// Benjamini–Hochberg's step-up adjustment: the adjusted p-values, in the order given
/// (`min over ranks r ≥ rank(i) of m · p_(r) / r`, each at most 1). A cell is flagged at level
/// α when its adjusted p is below α.
pub fn benjamini_hochberg(p: &[f64]) -> Vec<f64> {
    let n = p.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; n];
    let mut running: f64 = 1.0;
    for (rank, &i) in order.iter().enumerate().rev() {
        running = running.min(n as f64 * p[i] / (rank + 1) as f64).min(1.0);
        adjusted[i] = running;
    }
    adjusted
}

/// Half-width factor of the interval drawn around the others' mean: the Student-t quantile at
/// `1 − α / (2 · cells)`, so that a value outside it has a Bonferroni-adjusted p below α (the
/// first step of Holm's method; later steps may flag a value slightly inside).
pub fn interval_quantile(alpha: f64, cells: usize, n_sequences: usize) -> Option<f64> {
    if cells == 0 {
        return None;
    }
    quantile_at(alpha / cells as f64, n_sequences)
}

/// The Student-t quantile (n − 2 degrees of freedom) outside which a two-sided p is below `p`.
fn quantile_at(p: f64, n_sequences: usize) -> Option<f64> {
    if n_sequences < MIN_SEQUENCES {
        return None;
    }
    let t_dist = StudentsT::new(0.0, 1.0, (n_sequences - 2) as f64).ok()?;
    Some(t_dist.inverse_cdf(1.0 - p / 2.0))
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
/// not count towards the adjustment (Holm's).
pub fn test_family(axes: &[Vec<f64>], alpha: f64) -> Vec<Option<Vec<CellResult>>> {
    test_families(std::slice::from_ref(&axes.to_vec()), alpha, Adjustment::Holm).pop().unwrap_or_default()
}

/// Tests several families at once: `families[f][k]` holds the values of family f's members on
/// axis k, each compared only with the others of its family (leave-one-out within the family);
/// `adjust` spans every tested cell of every family, so that α holds for the whole set.
pub fn test_families(families: &[Vec<Vec<f64>>], alpha: f64, adjust: Adjustment) -> Vec<Vec<Option<Vec<CellResult>>>> {
    let tests: Vec<Vec<Option<Vec<CellTest>>>> = families.iter().map(|axes| axes.iter().map(|v| leave_one_out(v)).collect()).collect();
    let p: Vec<f64> = tests.iter().flatten().flatten().flatten().map(|t| t.p).collect();
    let critical = adjust.critical_p(&p, alpha);
    let mut adjusted = adjust.adjust(&p).into_iter();
    tests
        .into_iter()
        .zip(families)
        .map(|(family, axes)| {
            family
                .into_iter()
                .zip(axes)
                .map(|(t, values)| {
                    let t = t?;
                    let q = quantile_at(critical, values.len()).unwrap_or(f64::INFINITY);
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
        })
        .collect()
}

/// The six axes' keys, in the order [`flag_entries`] takes values: `gyro.x` … `acc.z`.
pub const AXIS_KEYS: [&str; 6] = ["gyro.x", "gyro.y", "gyro.z", "acc.x", "acc.y", "acc.z"];

/// What the test says of one entry (a sequence, a recording or a unit), keyed by [`AXIS_KEYS`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EntryFlags {
    /// The flagged axes only, with their adjusted p-values.
    pub outlier_axes: std::collections::BTreeMap<String, f64>,
    /// Adjusted p-value of each of the six axes, `None` where the axis was not tested.
    pub p_adjusted: std::collections::BTreeMap<String, Option<f64>>,
    /// The test of each tested axis.
    pub tests: std::collections::BTreeMap<String, CellResult>,
}

/// Tests entries against the others of their family: `values[i][k]` is entry i's value on axis
/// `AXIS_KEYS[k]` (`None` where it has none), `families` a partition of the entries' indices.
/// Returns each entry's flags and the most values any family had on one axis (below
/// [`MIN_SEQUENCES`], nothing was tested).
pub fn flag_entries(values: &[[Option<f64>; 6]], families: &[Vec<usize>], alpha: f64, adjust: Adjustment) -> (Vec<EntryFlags>, usize) {
    // members[f][k]: the entries of family f with a value on axis k, in the order tested.
    let members: Vec<Vec<Vec<usize>>> = families
        .iter()
        .map(|family| (0..6).map(|k| family.iter().copied().filter(|&i| values[i][k].is_some()).collect()).collect())
        .collect();
    let axes: Vec<Vec<Vec<f64>>> = members
        .iter()
        .map(|family| family.iter().enumerate().map(|(k, idx)| idx.iter().filter_map(|&i| values[i][k]).collect()).collect())
        .collect();
    let results = test_families(&axes, alpha, adjust);
    let mut flags: Vec<EntryFlags> = (0..values.len())
        .map(|_| EntryFlags { p_adjusted: AXIS_KEYS.iter().map(|k| (k.to_string(), None)).collect(), ..EntryFlags::default() })
        .collect();
    for (family, result) in members.iter().zip(&results) {
        for ((key, idx), cells) in AXIS_KEYS.iter().zip(family).zip(result) {
            let Some(cells) = cells else { continue };
            for (&i, cell) in idx.iter().zip(cells) {
                let f = &mut flags[i];
                f.p_adjusted.insert(key.to_string(), Some(cell.p_adjusted));
                f.tests.insert(key.to_string(), *cell);
                if cell.flagged {
                    f.outlier_axes.insert(key.to_string(), cell.p_adjusted);
                }
            }
        }
    }
    let most = axes.iter().flatten().map(Vec::len).max().unwrap_or(0);
    (flags, most)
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
    fn benjamini_hochberg_matches_a_worked_example() {
        // p = (0.01, 0.04, 0.03, 0.005), m = 4: sorted 0.005·4/1 = 0.02, 0.01·4/2 = 0.02,
        // 0.03·4/3 = 0.04, 0.04·4/4 = 0.04; each the minimum over its rank and above.
        let adj = benjamini_hochberg(&[0.01, 0.04, 0.03, 0.005]);
        let want = [0.02, 0.04, 0.04, 0.02];
        for (a, w) in adj.iter().zip(want) {
            assert!((a - w).abs() < 1e-12, "{adj:?}");
        }
        // Step-up: a large p late in the order lowers nothing, a small one lifts the earlier ones'
        // bound: (0.02, 0.03, 0.9) → 0.03·3/2 = 0.045 for both small ones, 0.9 for the last.
        let adj = benjamini_hochberg(&[0.03, 0.9, 0.02]);
        for (a, w) in adj.iter().zip([0.045, 0.9, 0.045]) {
            assert!((a - w).abs() < 1e-12, "{adj:?}");
        }
        // Never above Holm's, never above 1.
        let p = [0.001, 0.2, 0.5, 0.04, 0.9, 0.6];
        for (b, h) in benjamini_hochberg(&p).iter().zip(holm(&p)) {
            assert!(*b <= h + 1e-15 && *b <= 1.0);
        }
        assert!(OutlierRule::default().describe_adjusted(Adjustment::BenjaminiHochberg).contains("Benjamini–Hochberg"));
        assert!(OutlierRule::default().describe().contains("Holm"));
    }

    /// The interval drawn under Benjamini–Hochberg holds exactly the unflagged values.
    #[test]
    fn bh_interval_agrees_with_its_flags() {
        let axes: Vec<Vec<f64>> = vec![vec![0.1, -0.3, 0.2, 0.05, -0.1, 3.0, 2.5, 0.0], vec![0.3, -0.2, 0.1, 0.0, 0.15, -0.05, 0.2, -0.1]];
        let results = test_families(&[axes], 0.05, Adjustment::BenjaminiHochberg);
        for cell in results[0].iter().flatten().flatten() {
            let outside = cell.test.value < cell.interval[0] || cell.test.value > cell.interval[1];
            assert_eq!(outside, cell.flagged, "{cell:?}");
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
        // The downdated sums of a large set agree with the direct ones, an extreme value included.
        let mut many: Vec<f64> = (0..200).map(|i| ((i * 37 % 101) as f64 * 0.013).sin() + 1e3).collect();
        many[17] = 1e9;
        let fast = leave_one_out(&many).expect("enough values");
        for i in [0, 17, 150] {
            let others: Vec<f64> = many.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &x)| x).collect();
            let mean = others.iter().sum::<f64>() / others.len() as f64;
            let sd = (others.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (others.len() - 1) as f64).sqrt();
            let want = (many[i] - mean) / (sd * (1.0 + 1.0 / others.len() as f64).sqrt());
            assert!((fast[i].t - want).abs() <= 1e-6 * want.abs().max(1.0), "{i}: {} against {want}", fast[i].t);
        }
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

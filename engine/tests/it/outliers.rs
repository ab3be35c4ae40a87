//! The bias-outlier flag as a statistical claim, checked by simulation: sets of synthetic flights
//! of one simulated unit (no outlier) flag something in a fraction α of sets, within binomial
//! noise; a flight with an injected bias offset is flagged.

use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::outliers::{BiasSource, OutlierRule};
use driftlab_engine::report::{evaluate_biases_only, Report};

/// A short flight of the simulated ADIS16448 (its per-flight bias part drawn from the seed).
fn flight(seed: u64) -> SyntheticConfig {
    SyntheticConfig { duration_s: 2.0, ..SyntheticConfig::adis16448(seed) }
}

fn report(configs: &[SyntheticConfig], rule: &OutlierRule) -> Report {
    let sequences = configs.iter().map(|c| evaluate_biases_only(&generate(c), "biases only")).collect();
    let mut report = Report { sequences, ..Report::default() };
    report.flag_bias_outliers(rule);
    report
}

#[test]
fn sets_of_flights_of_one_unit_flag_at_rate_alpha() {
    let (sets, per_set) = (400u64, 6u64);
    let rule = OutlierRule { alpha: 0.1, source: BiasSource::Provided };
    let flagged = (0..sets)
        .filter(|s| {
            let configs: Vec<SyntheticConfig> = (0..per_set).map(|k| flight(1000 + s * per_set + k)).collect();
            report(&configs, &rule).sequences.iter().any(|e| e.biases.outlier)
        })
        .count();
    let rate = flagged as f64 / sets as f64;
    let se = (rule.alpha * (1.0 - rule.alpha) / sets as f64).sqrt();
    eprintln!("{flagged} of {sets} sets of {per_set} flights flag something (α = {})", rule.alpha);
    assert!((rate - rule.alpha).abs() < 3.0 * se, "false-flag rate {rate}, α {}", rule.alpha);
}

#[test]
fn an_injected_bias_offset_is_flagged_and_too_few_flights_are_not_tested() {
    let mut configs: Vec<SyntheticConfig> = (0..8).map(|k| flight(500 + k)).collect();
    // Ten times the per-flight spread (0.01 m/s²) on accelerometer x.
    configs[3].acc.bias[0] += 0.1;
    let r = report(&configs, &OutlierRule::default());
    let flagged: Vec<(&str, Vec<&String>)> =
        r.sequences.iter().filter(|e| e.biases.outlier).map(|e| (e.name.as_str(), e.biases.outlier_axes.keys().collect())).collect();
    assert_eq!(flagged, [(configs[3].name.as_str(), vec![&"acc.x".to_string()])]);
    assert!(r.bias_outliers_untested.is_none());

    let r = report(&configs[..2], &OutlierRule::default());
    assert!(r.sequences.iter().all(|e| !e.biases.outlier && e.biases.p_adjusted.values().all(Option::is_none)));
    let why = r.bias_outliers_untested.expect("says why");
    assert!(why.contains("2 sequences") && why.contains("at least 3"), "{why}");
}

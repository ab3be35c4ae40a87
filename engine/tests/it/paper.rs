//! The seed paper beside a run: the built-in transcription of its tables and claims, each claim's
//! check on constructed evaluations where it holds and where it fails, the comparison tables
//! (sign flip, both row readings), the renderings, and the whole report on the real recordings.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use driftlab_engine::dataset::{GroundTruthKind, Vec3};
use driftlab_engine::metrics::{SignalStats, WINDOWS_S};
use driftlab_engine::paper::{self, check_claim, Claim, Outcome, Paper};
use driftlab_engine::provenance::InSample;
use driftlab_engine::report::{combo_key, Curves, EvalOptions, Evaluation, GroundTruthInfo, PerWindow, Report};
use driftlab_engine::{Sensor, Variant};

fn blank(name: &str) -> Evaluation {
    Evaluation {
        name: name.into(),
        source: "constructed".into(),
        duration_s: 120.0,
        imu_samples: 24000,
        ground_truth: Some(GroundTruthInfo { kind: GroundTruthKind::Full, source: "constructed".into(), rate_hz: 200.0 }),
        no_ground_truth: None,
        unavailable: None,
        signals: Default::default(),
        densities: Default::default(),
        velocity: Default::default(),
        orientation: Default::default(),
        position: Default::default(),
        biases: Default::default(),
        nn_in_sample: Default::default(),
        nn_networks: BTreeMap::new(),
        calibrated: BTreeMap::new(),
        warnings: Vec::new(),
        curves: None,
    }
}

fn stats(e: &mut Evaluation, sensor: Sensor, v: Variant, mean: [f64; 3], var: [f64; 3]) {
    let s = match sensor {
        Sensor::Gyro => &mut e.signals.gyro,
        Sensor::Acc => &mut e.signals.acc,
    };
    s.set(v, Some(SignalStats { mean, var }), None);
}

/// `f(t)` at every window.
fn windows(f: impl Fn(f64) -> f64) -> PerWindow {
    WINDOWS_S.iter().map(|&w| (w.to_string(), Some(f(f64::from(w))))).collect()
}

fn claim(id: &str) -> Claim {
    Paper::liu2022().claims.into_iter().find(|c| c.id == id).unwrap_or_else(|| panic!("claim {id}"))
}

fn check(id: &str, evaluations: Vec<Evaluation>) -> paper::ClaimResult {
    let report = Report { sequences: evaluations, ..Report::default() };
    let scope: Vec<&Evaluation> = report.sequences.iter().collect();
    check_claim(&claim(id), &report, &scope)
}

fn assert_outcome(r: &paper::ClaimResult, want: &Outcome) {
    let same = match (want, &r.outcome) {
        (Outcome::NotCheckable(_), Outcome::NotCheckable(_)) => true,
        (a, b) => a == b,
    };
    assert!(same, "{}: want {want:?}, got {:?}; parts {:#?}", r.id, r.outcome, r.parts);
}

const NOT: Outcome = Outcome::NotCheckable(String::new());

#[test]
fn the_transcription_parses_and_is_complete() {
    let p = Paper::liu2022();
    assert_eq!(p.test_sequences.len(), 5);
    for t in [&p.table3, &p.table4] {
        assert_eq!(t.rows.len(), 15, "{}", t.title);
        for row in 1..=5 {
            assert_eq!(t.rows.iter().filter(|r| r.row == row).count(), 3, "{} row {row}", t.title);
        }
    }
    // Spot checks against the printed tables.
    assert_eq!(p.table3.rows.iter().find(|r| r.row == 1 && r.axis == "z").map(|r| r.raw), Some([-77.15, 0.43]));
    assert_eq!(p.table4.rows.iter().find(|r| r.row == 3 && r.axis == "y").map(|r| r.nn), Some([-43.87, 0.13]));
    assert_eq!(p.table5_6.rows.len(), 5);
    assert!(p.table5_6.rows.iter().all(|r| p.test_sequences.contains(&r.sequence)));
    let v1 = p.table5_6.rows.iter().find(|r| r.sequence == "V1_01_easy").expect("V1_01_easy");
    assert_eq!((v1.ave.nn, v1.aoe_deg.pb), (18.67, 2.45));
    // The eleven claims at the end of the paper's list, each with a criterion, ids unique.
    assert_eq!(p.claims.len(), 11);
    let mut ids: Vec<&str> = p.claims.iter().map(|c| c.id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), 11);
    assert!(p.claims.iter().all(|c| !c.criteria.is_empty()));
    // Both readings of the row labels name all five sequences.
    assert_eq!(p.row_readings.len(), 2);
    for r in &p.row_readings {
        let mut names: Vec<&String> = r.rows.values().collect();
        names.sort();
        let mut want: Vec<&String> = p.test_sequences.iter().collect();
        want.sort();
        assert_eq!(names, want, "{}", r.id);
    }
    assert_eq!(p.readings_of("V1_01_easy").iter().map(|r| r.0).collect::<Vec<_>>(), vec![3, 4]);
    assert_eq!(p.readings_of("MH_02_easy").len(), 1);
}

fn gyro_eval(nn_mean: [f64; 3], nn_var: [f64; 3]) -> Evaluation {
    let mut e = blank("MH_02_easy");
    stats(&mut e, Sensor::Gyro, Variant::Raw, [0.002, -0.021, 0.077], [1e-4, 1e-3, 4e-4]);
    stats(&mut e, Sensor::Gyro, Variant::Nn, nn_mean, nn_var);
    e
}

#[test]
fn gyro_bias_removal_and_kept_variance() {
    let holds = check("gyro_nn_bias", vec![gyro_eval([1e-4, 1e-3, -1e-3], [1.1e-4, 0.95e-3, 4e-4])]);
    assert_outcome(&holds, &Outcome::Holds);
    assert!(holds.parts[0].measured.contains("MH_02_easy: removed x 95.0 %"), "{}", holds.parts[0].measured);
    assert!(holds.parts[0].interpretation.contains("|mean(NN − PGT)| < 0.1·|mean(RAW − PGT)|"), "{}", holds.parts[0].interpretation);
    // 76 % of y's bias left: fails.
    assert_outcome(&check("gyro_nn_bias", vec![gyro_eval([1e-4, 0.005, 1e-3], [1e-4, 1e-3, 4e-4])]), &Outcome::Fails);
    // The bias gone but the variance doubled: fails.
    let r = check("gyro_nn_bias", vec![gyro_eval([1e-4, 1e-3, 1e-3], [2e-4, 1e-3, 4e-4])]);
    assert_outcome(&r, &Outcome::Fails);
    assert_eq!(r.parts[0].outcome, Outcome::Holds);
    // No NN at all: not checkable, with the reason.
    let mut e = blank("MH_02_easy");
    stats(&mut e, Sensor::Gyro, Variant::Raw, [0.002, -0.021, 0.077], [1e-4, 1e-3, 4e-4]);
    e.signals.gyro.set(Variant::Nn, None, Some("--no-calib"));
    let r = check("gyro_nn_bias", vec![e]);
    assert_outcome(&r, &NOT);
    assert!(matches!(&r.outcome, Outcome::NotCheckable(w) if w.contains("--no-calib")), "{:?}", r.outcome);
}

#[test]
fn in_sample_nn_is_left_out() {
    let mut e = gyro_eval([1e-4, 1e-3, 1e-3], [1e-4, 1e-3, 4e-4]);
    e.nn_in_sample.gyro = Some(InSample::Train);
    let r = check("gyro_nn_bias", vec![e]);
    assert!(matches!(&r.outcome, Outcome::NotCheckable(w) if w.contains("in-sample")), "{:?}", r.outcome);
}

fn acc_eval(name: &str, bias_factor: f64, noise_factor: f64) -> Evaluation {
    let mut e = blank(name);
    let (mean, var) = ([0.02, 0.14, 0.07], [0.6, 0.1, 0.3]);
    stats(&mut e, Sensor::Acc, Variant::Raw, mean, var);
    stats(&mut e, Sensor::Acc, Variant::Nn, mean.map(|m| m / bias_factor), var.map(|v| v / noise_factor));
    e
}

#[test]
fn acc_reduction_on_most_sequences() {
    let r = check("acc_nn_bias_noise", vec![acc_eval("a", 6.0, 3.0), acc_eval("b", 8.0, 2.5), acc_eval("c", 1.2, 1.1)]);
    assert_outcome(&r, &Outcome::Holds);
    // Larger than the stated range does not contradict a reduction, and says so.
    let r = check("acc_nn_bias_noise", vec![acc_eval("a", 30.0, 3.0)]);
    assert_outcome(&r, &Outcome::Holds);
    assert!(r.parts[0].measured.contains("above the stated range"), "{}", r.parts[0].measured);
    assert_outcome(
        &check("acc_nn_bias_noise", vec![acc_eval("a", 6.0, 3.0), acc_eval("b", 2.0, 3.0), acc_eval("c", 1.2, 3.0)]),
        &Outcome::Fails,
    );
    assert_outcome(&check("acc_nn_bias_noise", vec![acc_eval("a", 6.0, 1.5)]), &Outcome::Fails);
}

fn ave_eval(name: &str, raw: f64, nn: f64, pb: f64) -> Evaluation {
    let mut e = blank(name);
    e.velocity.ave.set(Variant::Raw, Some(raw), None);
    e.velocity.ave.set(Variant::Nn, Some(nn), None);
    e.velocity.ave.set(Variant::Pb, Some(pb), None);
    e
}

#[test]
fn ave_factor_exempts_the_outlier_sequence() {
    // Only the exempted sequence: not checkable, its figure still shown.
    let r = check("acc_nn_ave", vec![ave_eval("V1_01_easy", 23.0, 18.0, 1.0)]);
    assert!(matches!(&r.outcome, Outcome::NotCheckable(w) if w.contains("exempts")), "{:?}", r.outcome);
    assert!(r.parts[0].measured.contains("V1_01_easy (exempted: 1.278×)"), "{}", r.parts[0].measured);
    assert_outcome(
        &check("acc_nn_ave", vec![ave_eval("V1_01_easy", 23.0, 18.0, 1.0), ave_eval("MH_02_easy", 12.0, 4.0, 0.1)]),
        &Outcome::Holds,
    );
    assert_outcome(&check("acc_nn_ave", vec![ave_eval("MH_02_easy", 12.0, 8.0, 0.1)]), &Outcome::Fails);
    assert_outcome(&check("pb_ave", vec![ave_eval("MH_02_easy", 12.0, 8.0, 0.13)]), &Outcome::Holds);
    assert_outcome(
        &check("pb_ave", vec![ave_eval("MH_02_easy", 12.0, 8.0, 0.13), ave_eval("V2_02_medium", 7.0, 3.0, 5.35)]),
        &Outcome::Fails,
    );
}

fn roe_eval(raw: f64, nn: f64, pb: f64) -> Evaluation {
    let mut e = blank("MH_02_easy");
    for (v, x) in [(Variant::Raw, raw), (Variant::Nn, nn), (Variant::Pb, pb)] {
        e.orientation.roe_deg.set(v, Some(windows(|t| x * t / 20.0)), None);
    }
    e
}

#[test]
fn orientation_about_fifty_and_one_degree() {
    assert_outcome(&check("orientation_20s", vec![roe_eval(55.0, 1.2, 0.8)]), &Outcome::Holds);
    assert_outcome(&check("orientation_20s", vec![roe_eval(10.0, 1.2, 0.8)]), &Outcome::Fails);
    assert_outcome(&check("orientation_20s", vec![roe_eval(55.0, 3.0, 0.8)]), &Outcome::Fails);
    // A sequence shorter than the window has no ROE there.
    let mut e = roe_eval(55.0, 1.0, 1.0);
    for v in [Variant::Raw, Variant::Nn, Variant::Pb] {
        let mut w = windows(|t| t);
        w.insert("20".into(), None);
        e.orientation.roe_deg.set(v, Some(w), None);
    }
    assert_outcome(&check("orientation_20s", vec![e]), &NOT);
}

fn rve_eval(raw_slope: f64, calibrated_slope: f64) -> Evaluation {
    let mut e = blank("MH_02_easy");
    e.velocity.rve.set(Variant::Raw, Some(windows(|t| 0.1 + raw_slope * t)), None);
    e.velocity.rve.set(Variant::Nn, Some(windows(|t| 0.05 + calibrated_slope * t)), None);
    e.velocity.rve.set(Variant::Pb, Some(windows(|t| 0.02 + calibrated_slope * t)), None);
    e
}

#[test]
fn rve_grows_more_slowly() {
    let r = check("rve_growth", vec![rve_eval(0.3, 0.1)]);
    assert_outcome(&r, &Outcome::Holds);
    assert!(r.parts[0].measured.contains("RAW/NN 3×"), "{}", r.parts[0].measured);
    assert_outcome(&check("rve_growth", vec![rve_eval(0.3, 0.25)]), &Outcome::Fails);
}

fn set_ate(e: &mut Evaluation, acc: Variant, gyro: Variant, x: f64) {
    e.position.ate_60s.values.insert(combo_key(acc, gyro), Some(x));
}

fn ate_eval(nn_gyro_factor: f64, pgt_gyro_factor: f64, raw_gyro_pgt_acc: f64) -> Evaluation {
    let mut e = blank("MH_02_easy");
    for acc in Variant::ALL {
        set_ate(&mut e, acc, Variant::Raw, 1000.0);
    }
    set_ate(&mut e, Variant::Pgt, Variant::Raw, raw_gyro_pgt_acc);
    set_ate(&mut e, Variant::Raw, Variant::Nn, 40.0);
    set_ate(&mut e, Variant::Nn, Variant::Nn, 40.0 / nn_gyro_factor);
    set_ate(&mut e, Variant::Raw, Variant::Pgt, 30.0);
    set_ate(&mut e, Variant::Nn, Variant::Pgt, 30.0 / pgt_gyro_factor);
    e
}

#[test]
fn ate_of_the_combinations() {
    assert_outcome(&check("ate_combinations", vec![ate_eval(1.8, 5.0, 1100.0)]), &Outcome::Holds);
    // PGT acceleration halving ATE under RAW angular rate contradicts the first sentence.
    let r = check("ate_combinations", vec![ate_eval(1.8, 5.0, 500.0)]);
    assert_outcome(&r, &Outcome::Fails);
    assert_eq!(r.parts[0].outcome, Outcome::Fails);
    // "Up to 2×" is a ceiling: 3× fails, and so does no reduction at all.
    assert_outcome(&check("ate_combinations", vec![ate_eval(3.0, 5.0, 1100.0)]), &Outcome::Fails);
    assert_outcome(&check("ate_combinations", vec![ate_eval(0.9, 5.0, 1100.0)]), &Outcome::Fails);
}

fn rte_eval(raw_per_s: f64, nn_per_s: f64, pb_per_s: f64) -> Evaluation {
    let mut e = blank("MH_02_easy");
    for (combo, k) in
        [((Variant::Raw, Variant::Raw), raw_per_s), ((Variant::Nn, Variant::Nn), nn_per_s), ((Variant::Pb, Variant::Pb), pb_per_s)]
    {
        e.position.rte.values.insert(combo_key(combo.0, combo.1), Some(windows(|t| k * t * t / 60.0)));
    }
    e
}

#[test]
fn rte_ratios_and_bounds() {
    // RTE at 60 s: RAW 6000 m, NN 60 m, PB 30 m.
    assert_outcome(&check("rte_ratio", vec![rte_eval(100.0, 1.0, 0.5)]), &Outcome::Holds);
    assert_outcome(&check("rte_ratio", vec![rte_eval(10.0, 1.0, 0.5)]), &Outcome::Fails);
    assert_outcome(&check("rte_per_minute", vec![rte_eval(100.0, 1.0, 0.5)]), &Outcome::Holds);
    // Calibrated above 100 m per minute.
    assert_outcome(&check("rte_per_minute", vec![rte_eval(100.0, 2.0, 1.0)]), &Outcome::Fails);
    // NN ten times PB, not about 2×.
    assert_outcome(&check("rte_per_minute", vec![rte_eval(100.0, 1.0, 0.1)]), &Outcome::Fails);
}

fn gap_eval(gap_per_s: f64) -> Evaluation {
    let mut e = blank("MH_02_easy");
    let time_s: Vec<f64> = (0..=400).map(|k| f64::from(k) * 0.1).collect();
    let nn: Vec<Vec3> = time_s.iter().map(|&t| Vec3::new(t, 0.0, 0.0)).collect();
    let pb: Vec<Vec3> = time_s.iter().map(|&t| Vec3::new(t, gap_per_s * t, 0.0)).collect();
    let mut position = BTreeMap::new();
    position.insert((Variant::Nn, Variant::Nn), nn);
    position.insert((Variant::Pb, Variant::Pb), pb);
    e.curves = Some(Curves { time_s, position, ..Curves::default() });
    e
}

#[test]
fn nn_and_pb_stay_close() {
    let r = check("nn_pb_30s", vec![gap_eval(0.1)]);
    assert_outcome(&r, &Outcome::Holds);
    assert!(r.parts[0].measured.contains("3 m"), "{}", r.parts[0].measured);
    assert_outcome(&check("nn_pb_30s", vec![gap_eval(1.0)]), &Outcome::Fails);
    assert_outcome(&check("nn_pb_30s", vec![blank("MH_02_easy")]), &NOT);
}

fn bias_report(v1_acc_y: f64, v2_acc_x: f64) -> Report {
    let names =
        ["MH_01_easy", "MH_02_easy", "MH_03_medium", "MH_04_difficult", "MH_05_difficult", "V1_01_easy", "V1_02_medium", "V2_02_medium"];
    let sequences = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let mut e = blank(name);
            let j = i as f64 * 1e-3;
            let mut acc = [-0.02 + j, 0.1 + 0.5 * j, 0.07 - j];
            if *name == "V1_01_easy" {
                acc[1] = v1_acc_y;
            }
            if *name == "V2_02_medium" {
                acc[0] = v2_acc_x;
            }
            e.biases.acc_mean = Some(acc);
            e.biases.gyro_mean = Some([-0.002 + j, 0.021 - j, 0.077 + 0.5 * j]);
            e
        })
        .collect();
    let mut r = Report { sequences, ..Report::default() };
    r.flag_bias_outliers(&Default::default());
    r
}

#[test]
fn bias_outliers_by_the_test() {
    let id = claim("bias_outliers");
    let check = |r: &Report| check_claim(&id, r, &[]);
    assert_outcome(&check(&bias_report(0.6, 0.4)), &Outcome::Holds);
    let r = check(&bias_report(0.6, -0.017));
    assert_outcome(&r, &Outcome::Fails);
    assert!(r.parts[1].measured.contains("Holm-adjusted p"), "{}", r.parts[1].measured);
    // V2_02_medium absent: not checkable.
    let mut report = bias_report(0.6, 0.4);
    report.sequences.retain(|e| e.name != "V2_02_medium");
    report.flag_bias_outliers(&Default::default());
    assert!(matches!(&check(&report).outcome, Outcome::NotCheckable(w) if w.contains("V2_02_medium is not loaded")));
}

#[test]
fn comparison_tables_flip_the_sign_and_show_both_readings() {
    let mut v1 = blank("V1_01_easy");
    stats(&mut v1, Sensor::Acc, Variant::Raw, [-0.02, 0.1396, 0.09], [2.8, 0.23, 0.8]);
    stats(&mut v1, Sensor::Gyro, Variant::Raw, [-0.0023, 0.0217, 0.0766], [1.6e-4, 5.8e-3, 1e-3]);
    v1.velocity.ave.set(Variant::Raw, Some(20.0), None);
    let mut gt_only = blank("MH_04_difficult");
    gt_only.unavailable = Some("no IMU data".into());
    gt_only.imu_samples = 0;
    gt_only.biases.acc_mean = Some([0.0; 3]);
    let report = Report { sequences: vec![v1, gt_only], ..Report::default() };
    let r = Paper::liu2022().reproduce(&report);
    let acc = r.tables.iter().find(|t| t.name == "paper_table4").expect("table 4");
    let text = |c: &driftlab_engine::report::Cell| match c {
        driftlab_engine::report::Cell::Text(s) => s.clone(),
        driftlab_engine::report::Cell::Number(x) => x.map_or("—".into(), |x| format!("{x:.2}")),
    };
    let raw_y: Vec<Vec<String>> =
        acc.rows.iter().filter(|row| text(&row[2]) == "y" && text(&row[3]) == "RAW").map(|row| row.iter().map(text).collect()).collect();
    assert_eq!(raw_y.len(), 2, "both readings of V1_01_easy: {raw_y:?}");
    assert_eq!(raw_y[0][1], "row 3 (text)");
    assert_eq!(raw_y[1][1], "row 4 (table1, assumed)");
    // Row 4 printed −17.94, flipped +17.94, this run +13.96 (×10⁻² m/s²).
    assert_eq!(raw_y[1][4..7], ["-17.94", "17.94", "13.96"]);
    assert_eq!(raw_y[0][4], "-54.94");
    let ave = r.tables.iter().find(|t| t.name == "paper_table5_6").expect("tables 5–6");
    assert_eq!(ave.rows.len(), 3);
    let status = r.sequences.iter().find(|s| s.name == "MH_04_difficult").expect("status");
    assert!(status.not_compared.contains("need the IMU"), "{status:?}");
    assert!(r.sequences.iter().find(|s| s.name == "V2_02_medium").is_some_and(|s| !s.loaded));
    let md = r.to_markdown();
    assert!(md.contains("PGT − X") && md.contains("row 4 (table1, assumed)") && md.contains("The paper's claims on this run"), "{md}");
    let tex = r.to_latex();
    assert!(tex.is_ascii(), "pdflatex reads it without Unicode declarations");
    assert!(tex.starts_with("\\documentclass") && tex.trim_end().ends_with("\\end{document}"));
}

#[test]
fn latex_is_ascii_with_macros() {
    assert_eq!(paper::latex_escape("50 % of v̂_x ≤ 2×"), "50 \\% of \\ensuremath{\\hat{v}}\\_x \\ensuremath{\\le} 2\\ensuremath{\\times}");
    assert_eq!(paper::latex_unicode("‖a‖²"), "\\ensuremath{\\|}a\\ensuremath{\\|}\\ensuremath{^2}");
    assert_eq!(paper::latex_unicode("☃"), "[U+2603]");
}

/// `$DRIFTLAB_EUROC`, or `../shared/euroc` beside the project.
fn euroc_dir() -> Option<PathBuf> {
    let dir =
        std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/euroc"), PathBuf::from);
    if dir.join("V1_01_easy").is_dir() {
        Some(dir)
    } else {
        println!("skipped: the real EuRoC recordings are not at {} (set DRIFTLAB_EUROC)", dir.display());
        None
    }
}

/// The real recordings: V1_01_easy with IMU, the other test sequences with ground truth only.
#[test]
fn reproduction_on_the_real_recordings() {
    let Some(dir) = euroc_dir() else { return };
    use driftlab_engine::dataset::{self, LoadOptions};
    let loaded = dataset::load(&dir, &LoadOptions::default(), &driftlab_engine::progress::Silent).expect("loads");
    let wanted = ["V1_01_easy", "MH_02_easy", "MH_04_difficult", "V1_03_difficult", "V2_02_medium"];
    let sequences: Vec<_> = loaded.sequences.into_iter().filter(|s| wanted.contains(&s.name.as_str())).collect();
    assert_eq!(sequences.len(), 5, "{:?}", sequences.iter().map(|s| &s.name).collect::<Vec<_>>());
    let nets = driftlab_engine::calib::Calibrators::pretrained().expect("the bundled networks");
    let sets = driftlab_engine::calib::sets::CalibratorSets::nn_only(nets);
    let options = EvalOptions { curves: true, densities: false };
    let report = driftlab_engine::pipeline::evaluate_all(sequences, &sets, &options, &driftlab_engine::progress::Silent, &mut |_| ())
        .expect("evaluates");
    let r = Paper::liu2022().reproduce(&report);
    let md = r.to_markdown();
    println!("{md}");
    // V1_01_easy beside rows 3 and 4 of Tables 3 and 4 (both readings), and beside Table 5–6's row.
    for name in ["paper_table3", "paper_table4"] {
        let t = r.tables.iter().find(|t| t.name == name).expect("table");
        assert_eq!(t.rows.len(), 2 * 3 * 3, "{name}: 2 readings × 3 axes × 3 variants");
    }
    assert!(md.contains("row 4 (table1, assumed)") && md.contains("row 3 (text)"));
    assert!(r.scope.contains("V1_01_easy (1 of 5)"), "{}", r.scope);
    for name in ["MH_02_easy", "MH_04_difficult", "V1_03_difficult", "V2_02_medium"] {
        let s = r.sequences.iter().find(|s| s.name == name).expect("status");
        assert!(s.loaded && s.not_compared.contains("need the IMU"), "{s:?}");
    }
    // Each claim evaluated has a figure in each part.
    for c in r.claims.iter().filter(|c| matches!(c.outcome, Outcome::Holds | Outcome::Fails)) {
        assert!(c.parts.iter().all(|p| !p.measured.is_empty()), "{c:?}");
    }
    let get = |id: &str| r.claims.iter().find(|c| c.id == id).unwrap_or_else(|| panic!("claim {id}"));
    // What needs RAW, PB and the provided biases only is checked whatever the calibrators.
    for id in ["pb_ave", "bias_outliers"] {
        assert!(matches!(get(id).outcome, Outcome::Holds | Outcome::Fails), "{id}: {:?}", get(id));
    }
    for (id, part) in [("orientation_20s", 0), ("rte_per_minute", 0)] {
        let p = &get(id).parts[part];
        assert!(matches!(p.outcome, Outcome::Holds | Outcome::Fails) && p.measured.contains("V1_01_easy"), "{id}: {p:?}");
    }
    // With the bundled networks, the NN claims have their figures too.
    for id in ["gyro_nn_bias", "acc_nn_bias_noise", "rve_growth", "rte_ratio", "nn_pb_30s"] {
        assert!(matches!(get(id).outcome, Outcome::Holds | Outcome::Fails), "{id}: {:?}", get(id));
    }
    // V1_01_easy is the outlier the AVE claim exempts: with it alone, that claim cannot be checked.
    let ave = r.claims.iter().find(|c| c.id == "acc_nn_ave").expect("claim");
    assert!(matches!(&ave.outcome, Outcome::NotCheckable(w) if w.contains("exempts")), "{ave:?}");
}

#[test]
fn the_published_anchors_stand_beside_this_run_with_their_caveat() {
    let anchors = paper::Anchors::published();
    let v1 = |method: &str| anchors.rows.iter().find(|r| r.method.starts_with(method)).and_then(|r| r.aoe_deg.get("V1_01_easy").copied());
    assert_eq!(v1("raw"), Some(113.47));
    assert_eq!(v1("static"), Some(4.89));
    assert_eq!(v1("DIG"), Some(1.93));
    assert_eq!(v1("Debias_IMU"), Some(1.27));
    assert_eq!(v1("AirIMU"), Some(3.16));
    assert_eq!(v1("Liu"), Some(2.19), "the seed paper's Table 6 row");
    assert!(anchors.rows.iter().all(|r| anchors.sources.contains_key(&r.source)), "every row names its source");
    let mut e = blank("V1_01_easy");
    e.orientation.aoe_deg.raw = Some(114.3);
    e.orientation.aoe_deg.nn = Some(6.14);
    e.nn_in_sample.gyro = Some(InSample::Validation);
    let report = Report { sequences: vec![e], ..Report::default() };
    let table = anchors.table(&report, &["V1_01_easy".to_string()]);
    assert!(table.caption.contains("not targets"), "{}", table.caption);
    let rows: Vec<String> = table.rows.iter().map(|r| format!("{r:?}")).collect();
    assert!(rows.iter().any(|r| r.contains("RAW (this run)") && r.contains("114.3")), "{rows:?}");
    assert!(rows.iter().any(|r| r.contains("NN (this run)") && r.contains("6.140†")), "in-sample marked: {rows:?}");
    assert!(!rows.iter().any(|r| r.contains("PB (this run)")), "no PB anywhere: no row");
    let reproduction = Paper::liu2022().reproduce(&report);
    assert!(reproduction.to_markdown().contains("### Published calibrators beside this run (AOE)"));
    assert!(reproduction.to_latex().is_ascii());
}

#[test]
fn the_report_says_whether_a_network_beat_the_static_calibration() {
    use driftlab_engine::report::{BiasRemoved, CalibratedReport, Metric, Spread};
    let calibrated = |kind: &str, aoe: Metric, ave: Option<Metric>| CalibratedReport {
        kinds: [(Sensor::Gyro, kind.to_string()), (Sensor::Acc, kind.to_string())].into(),
        gyro: None,
        acc: None,
        bias_removed: BiasRemoved::default(),
        aoe_deg: Some(aoe),
        ave,
        ate_60s: None,
        in_sample: Default::default(),
    };
    let seeds = |per_seed: Vec<f64>, median: f64| Metric::Seeds(Spread { median, min: 1.0, max: 9.0, per_seed, ensemble: 4.0 });
    let mut e = blank("V1_01_easy");
    e.calibrated.insert("bias".into(), calibrated("bias", Metric::One(2.66), Some(Metric::One(2.12))));
    e.calibrated.insert("affine".into(), calibrated("affine", Metric::One(2.56), None));
    e.calibrated.insert("net".into(), calibrated("net", seeds(vec![3.9, 1.0, 9.0], 3.9), Some(seeds(vec![1.4, 4.1, 8.8], 1.9))));
    let report = Report { sequences: vec![e], ..Report::default() };
    let verdict = paper::network_against_static(&report);
    assert_eq!(verdict.len(), 2, "{verdict:?}");
    assert!(verdict[0].contains("AOE") && verdict[0].contains("does not beat the best static calibrator, affine (2.560°)"), "{verdict:?}");
    assert!(
        verdict[1].contains("AVE") && verdict[1].contains("net (1.900 [1.000–9.000] m/s, median [range] over seeds) beats"),
        "{verdict:?}"
    );
    let md = Paper::liu2022().reproduce(&report).to_markdown();
    assert!(md.contains("## Does a network beat a static calibration?") && md.contains("does not beat"), "{md}");
}

//! Fleets through the real binary: `driftlab eval --summary` per recording, then `driftlab
//! merge`, on synthetic flights written as EuRoC folders.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use driftlab_engine::dataset::{self, synthetic};
use driftlab_engine::fleet::{self, Grouping, MergeRule, SummaryFile};

fn driftlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_driftlab")).args(args).output().expect("runs")
}

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// `n` short synthetic flights (seeds 1..=n) as EuRoC folders `recordings/rec_K`.
fn recordings(root: &Path, n: u64) -> Vec<PathBuf> {
    let dir = root.join("recordings");
    (1..=n)
        .map(|seed| {
            let mut seq =
                synthetic::generate(&synthetic::SyntheticConfig { duration_s: 20.0, ..synthetic::SyntheticConfig::adis16448(seed) });
            seq.name = format!("rec_{seed}");
            let at = dir.join(&seq.name);
            dataset::write_euroc(&seq, &at).expect("writes");
            at
        })
        .collect()
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).expect("read")).expect("json")
}

/// Each sequence's `biases.p_adjusted`, by name.
fn p_adjusted(report: &serde_json::Value) -> Vec<(String, serde_json::Value)> {
    let mut out: Vec<(String, serde_json::Value)> = report["sequences"]
        .as_array()
        .expect("sequences")
        .iter()
        .map(|s| (s["name"].as_str().expect("name").to_string(), s["biases"]["p_adjusted"].clone()))
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

fn assert_same_p(merged: &serde_json::Value, eval: &serde_json::Value) {
    let (m, e) = (p_adjusted(merged), p_adjusted(eval));
    assert_eq!(m.len(), e.len());
    let mut compared = 0;
    for ((mn, mp), (en, ep)) in m.iter().zip(&e) {
        assert_eq!(mn, en);
        for (axis, want) in ep.as_object().expect("axes") {
            let got = &mp[axis];
            match (got.as_f64(), want.as_f64()) {
                (Some(g), Some(w)) => {
                    // JSON round trips of the means may move the last bit.
                    assert!((g - w).abs() <= 1e-12 * w.abs().max(1e-300), "{mn} {axis}: merge {g}, eval {w}");
                    compared += 1;
                }
                _ => assert_eq!(got, want, "{mn} {axis}"),
            }
        }
    }
    assert!(compared >= m.len() * 6, "only {compared} cells compared");
}

/// Summaries of N recordings, merged, give the adjusted p-values of one eval over all N, for
/// the provided bias and for RAW − PGT; the summary is small and says what it should.
#[test]
fn merge_of_summaries_equals_one_eval() {
    let tmp = tempfile::tempdir().expect("tmp");
    let recs = recordings(tmp.path(), 5);
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    let mut summaries = Vec::new();
    for (i, rec) in recs.iter().enumerate() {
        let s = out.join(format!("rec_{}.json", i + 1));
        let unit = format!("unit{}", i % 2);
        let o = driftlab(&["eval", "--dataset", path(rec), "--no-calib", "--summary", path(&s), "--unit", &unit]);
        assert!(o.status.success(), "{}", stderr(&o));
        summaries.push(s);
    }
    let one = read_json(&summaries[0]);
    let bytes = std::fs::metadata(&summaries[0]).expect("meta").len();
    assert!(bytes < 8_000, "a summary of one sequence is {bytes} bytes");
    assert_eq!(one["schema"], 1);
    let seq = &one["sequences"][0];
    assert_eq!(seq["name"], "rec_1");
    assert_eq!(seq["unit"]["label"], "unit0");
    assert!(seq["unit"]["model"].is_string(), "sensor.yaml's comment: {}", seq["unit"]);
    assert!(seq["start_time_ns"].is_i64() && seq["duration_s"].as_f64().is_some_and(|d| d > 15.0), "{seq}");
    assert_eq!(seq["checksums"]["imu_sha256"].as_str().map(str::len), Some(64));
    assert!(seq["biases"]["provided"]["gyro"]["samples"].as_u64().is_some_and(|n| n > 1000), "{seq}");
    let raw_n = seq["biases"]["raw_error"]["acc"]["samples"].as_u64().expect("samples");
    assert_eq!(raw_n + 1, seq["imu_samples"].as_u64().expect("imu samples"));
    assert!(seq["nn_in_sample"].is_object() && one["driftlab_version"].is_string());

    let all = tmp.path().join("all.json");
    let names: Vec<&str> = summaries.iter().map(|p| path(p)).collect();
    for (eval_source, merge_source) in [("provided", "provided"), ("raw-error", "raw_error")] {
        let o = driftlab(&[
            "eval",
            "--dataset",
            path(&tmp.path().join("recordings")),
            "--no-calib",
            "--bias-source",
            eval_source,
            "--json",
            path(&all),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let fleet = tmp.path().join(format!("fleet_{merge_source}.json"));
        let mut args = vec!["merge"];
        args.extend(&names);
        args.extend(["--source", merge_source, "--json", path(&fleet), "--markdown", "-"]);
        let o = driftlab(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let md = String::from_utf8_lossy(&o.stdout);
        assert!(md.contains("rec_3") && md.contains("gyro.x"), "{md}");
        let (merged, eval) = (read_json(&fleet), read_json(&all));
        assert_same_p(&merged, &eval);
        assert!(merged["bias_outlier_rule"].as_str().is_some_and(|r| r.contains("Holm")), "{}", merged["bias_outlier_rule"]);
        assert!(merged["sequences"][0]["biases"]["tests"].is_object());
        assert!(merged["sequences"][0]["biases"]["outlier_axes"].is_object());
    }

    // By unit and within a unit: the units come from --unit; BH is said in the rule.
    let mut args = vec!["merge"];
    args.extend(&names);
    args.extend(["--by", "unit", "--adjust", "bh", "--json", "-"]);
    let o = driftlab(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let by_unit: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(by_unit["sequences"].as_array().map(Vec::len), Some(2));
    assert!(by_unit["bias_outlier_rule"].as_str().is_some_and(|r| r.contains("Benjamini–Hochberg") && r.contains("unit")));
    assert!(by_unit["bias_outliers_untested"].is_string(), "two units cannot be tested: {by_unit}");
    let mut args = vec!["merge"];
    args.extend(&names);
    args.extend(["--within-unit", "--json", "-"]);
    let o = driftlab(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let within: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(within["sequences"].as_array().map(Vec::len), Some(5));
    assert!(within["bias_outlier_rule"].as_str().is_some_and(|r| r.contains("one per unit")));
}

/// Duplicates, another schema, truncated JSON and a missing field are errors naming the file;
/// a summary onto an input is refused; a recording that fails is a failed eval naming it (with
/// --summary nothing is written; without, the others' results are).
#[test]
fn bad_summaries_and_failed_recordings_are_errors() {
    let tmp = tempfile::tempdir().expect("tmp");
    let recs = recordings(tmp.path(), 3);
    let a = tmp.path().join("a.json");
    let o = driftlab(&["eval", "--dataset", path(&recs[0]), "--no-calib", "--summary", path(&a)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b = tmp.path().join("b.json");
    std::fs::copy(&a, &b).expect("copy");
    let o = driftlab(&["merge", path(&a), path(&b), "--json", "-"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("a.json") && err.contains("b.json") && err.contains("same recording"), "{err}");

    let text = std::fs::read_to_string(&a).expect("read");
    let cases = [
        ("truncated.json", text[..text.len() / 2].to_string(), "truncated"),
        ("schema.json", text.replacen("\"schema\": 1", "\"schema\": 7", 1), "schema 7"),
        ("missing.json", text.replacen("\"imu_samples\":", "\"imu_samples_\":", 1), "missing field `imu_samples`"),
        ("empty.json", String::new(), "truncated"),
    ];
    for (name, body, want) in cases {
        let p = tmp.path().join(name);
        std::fs::write(&p, body).expect("write");
        let o = driftlab(&["merge", path(&p), "--json", "-"]);
        assert!(!o.status.success(), "{name} was accepted");
        let err = stderr(&o);
        assert!(err.contains(name) && err.contains(want), "{name}: {err}");
    }
    let o = driftlab(&["merge", path(&a), "--by", "unit", "--json", "-"]);
    let err = stderr(&o);
    assert!(!o.status.success() && err.contains("a.json") && err.contains("no unit"), "{err}");

    let inside = recs[0].join("summary.json");
    let o = driftlab(&["eval", "--dataset", path(&recs[0]), "--no-calib", "--summary", path(&inside)]);
    assert!(!o.status.success() && stderr(&o).contains("--summary"), "{}", stderr(&o));
    assert!(!inside.exists());
    let o = driftlab(&["merge", path(&a), "--json", path(&a)]);
    assert!(!o.status.success() && stderr(&o).contains("itself"), "{}", stderr(&o));

    // A corrupt recording: eval fails naming it, alone or among others.
    std::fs::write(recs[2].join("mav0/imu0/data.csv"), "#t,w\n1,2\n").expect("corrupt");
    let s = tmp.path().join("c.json");
    let o = driftlab(&["eval", "--dataset", path(&recs[2]), "--no-calib", "--summary", path(&s)]);
    assert!(!o.status.success() && stderr(&o).contains("rec_3"), "{}", stderr(&o));
    let o = driftlab(&["eval", "--dataset", path(&tmp.path().join("recordings")), "--no-calib", "--summary", path(&s)]);
    let err = stderr(&o);
    assert!(!o.status.success() && err.contains("rec_3") && err.contains("failed"), "{err}");
    assert!(!s.exists(), "a summary was written without the failed recording");
    // Without --summary the others' report is written, and the run still fails naming rec_3.
    let j = tmp.path().join("report.json");
    let o = driftlab(&["eval", "--dataset", path(&tmp.path().join("recordings")), "--no-calib", "--json", path(&j)]);
    let err = stderr(&o);
    assert!(!o.status.success() && err.contains("1 recording failed") && err.contains("rec_3"), "{err}");
    let names: Vec<String> = p_adjusted(&read_json(&j)).into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["rec_1", "rec_2"]);
}

/// The scheduler recipes: the Slurm array script parses and reads only the variables it names;
/// the GNU parallel recipe of the README runs where `parallel` is installed.
#[test]
fn scheduler_recipes() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/fleet/slurm.sh");
    let o = Command::new("bash").arg("-n").arg(&script).output().expect("bash");
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&script).expect("read");
    assert!(text.contains("#SBATCH --array="), "an array job");
    assert!(text.contains("driftlab merge"), "ends with the merge");
    // Every variable expanded is one the script sets or one of the documented inputs.
    let known = [
        "list",
        "out",
        "task",
        "driftlab",
        "recording",
        "name",
        "unit",
        "unit_args",
        "SLURM_ARRAY_TASK_ID",
        "DRIFTLAB",
        "UNIT_FROM_PARENT",
        "jobs",
        "id",
        "1",
        "2",
    ];
    for piece in text.split("${").skip(1).chain(text.split('$').skip(1).filter(|p| p.starts_with(|c: char| c.is_ascii_alphabetic()))) {
        let var: String = piece.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
        if !var.is_empty() {
            assert!(known.contains(&var.as_str()), "slurm.sh reads ${var}, which nothing sets");
        }
    }
    // Run as an array task of two recordings, driftlab being this binary.
    let tmp = tempfile::tempdir().expect("tmp");
    let recs = recordings(tmp.path(), 3);
    let list = tmp.path().join("recordings.txt");
    std::fs::write(&list, recs.iter().map(|r| format!("{}\n", path(r))).collect::<String>()).expect("list");
    let out = tmp.path().join("out");
    for task in 1..=3 {
        let o = Command::new("bash")
            .arg(&script)
            .args([path(&list), path(&out)])
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("DRIFTLAB", env!("CARGO_BIN_EXE_driftlab"))
            .output()
            .expect("bash");
        assert!(o.status.success(), "task {task}: {}", stderr(&o));
    }
    let o = Command::new("bash").arg(&script).args([path(&list), path(&out)]).env_remove("SLURM_ARRAY_TASK_ID").output().expect("bash");
    assert!(!o.status.success() && stderr(&o).contains("SLURM_ARRAY_TASK_ID"), "{}", stderr(&o));
    let fleet = tmp.path().join("fleet.json");
    let summaries: Vec<String> = (1..=3).map(|k| path(&out.join(format!("rec_{k}.json"))).to_string()).collect();
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(summaries.iter().map(String::as_str));
    args.extend(["--json", path(&fleet)]);
    let o = driftlab(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&fleet)["sequences"].as_array().map(Vec::len), Some(3));

    let has_parallel = Command::new("parallel").arg("--version").output().is_ok_and(|o| o.status.success());
    if !has_parallel {
        println!("skipped: GNU parallel is not installed; the parallel recipe was not run (the Slurm script's was)");
        return;
    }
    let out = tmp.path().join("par");
    std::fs::create_dir_all(&out).expect("mkdir");
    let recipe = format!(
        "parallel {bin} eval --dataset {{}} --no-calib --summary {out}/{{/}}.json ::: {rec}/* && {bin} merge {out}/*.json --json {out}/fleet.json",
        bin = env!("CARGO_BIN_EXE_driftlab"),
        out = path(&out),
        rec = path(&tmp.path().join("recordings"))
    );
    let o = Command::new("bash").args(["-c", &recipe]).output().expect("bash");
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&out.join("fleet.json"))["sequences"].as_array().map(Vec::len), Some(3));
}

/// EuRoC-like spreads of the per-unit bias (gyro rad/s, acc m/s²) and of the per-recording part.
const UNIT_SD: [f64; 2] = [2.0e-3, 4.0e-2];
const RECORDING_SD: [f64; 2] = [3.0e-4, 6.0e-3];

/// The simulation through the real pipeline: 500 synthetic recordings of 50 units (10
/// each; the unit's bias drawn from EuRoC's spread plus a per-recording part; the unit named
/// only by `sensor.yaml`'s serial), written as EuRoC folders, evaluated one job each with the
/// README's GNU `parallel` recipe, then merged by `driftlab merge`.
/// - Five recordings carry a gyro bias offset of 5 spreads: at least 4 of them are flagged at
///   α = 0.05 against the fleet, and at most 1 other.
/// - Every merged value is the bias the recording was made with, and every unit its serial.
/// - Under the null, the 200 repetitions reuse the 500 evaluated summaries (as the issue
///   allows): each repetition draws the biases afresh into the summaries' provided means, then
///   merges them in-process by unit and within units (the groupings whose null this is).
#[test]
fn five_hundred_recordings_through_parallel_then_merge() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let has_parallel = Command::new("parallel").arg("--version").output().is_ok_and(|o| o.status.success());
    if !has_parallel {
        println!("skipped: GNU parallel is not installed (`make test` installs it); the 500-recording simulation was not run");
        return;
    }
    let (units, per_unit) = (50, 10);
    let injected = [3, 111, 222, 333, 444];
    let spread = (UNIT_SD[0].powi(2) + RECORDING_SD[0].powi(2)).sqrt();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(500);
    let normal = |sd: f64| Normal::new(0.0, sd).expect("sd");
    let tmp = tempfile::tempdir().expect("tmp");
    let rec = tmp.path().join("recordings");
    let mut truth = std::collections::BTreeMap::new();
    for u in 0..units {
        let unit: [f64; 6] = std::array::from_fn(|k| normal(UNIT_SD[k / 3]).sample(&mut rng));
        for r in 0..per_unit {
            let i = u * per_unit + r;
            let offset = if injected.contains(&i) { 5.0 * spread } else { 0.0 };
            let b: [f64; 6] =
                std::array::from_fn(|k| unit[k] + normal(RECORDING_SD[k / 3]).sample(&mut rng) + if k < 3 { offset } else { 0.0 });
            let mut config =
                synthetic::SyntheticConfig { duration_s: 5.0, rate_hz: 100.0, ..synthetic::SyntheticConfig::adis16448(i as u64 + 1) };
            config.gyro.bias = [b[0], b[1], b[2]];
            config.acc.bias = [b[3], b[4], b[5]];
            // A constant bias: the provided bias of every sample is the one drawn.
            config.gyro.bias_random_walk = 0.0;
            config.acc.bias_random_walk = 0.0;
            let mut seq = synthetic::generate(&config);
            seq.name = format!("u{u:02}_r{r:02}");
            seq.imu_serial = Some(format!("SN-{u:02}"));
            dataset::write_euroc(&seq, &rec.join(&seq.name)).expect("writes");
            truth.insert(seq.name.clone(), (format!("SN-{u:02}"), b));
        }
    }
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    let recipe = format!(
        "parallel --halt now,fail=1 {bin} eval --dataset {{}} --no-calib --summary {out}/{{/}}.json ::: {rec}/* && {bin} merge {out}/*.json --alpha 0.05 --json {out}/fleet.json",
        bin = env!("CARGO_BIN_EXE_driftlab"),
        out = path(&out),
        rec = path(&rec)
    );
    let o = Command::new("bash").args(["-c", &recipe]).output().expect("bash");
    assert!(o.status.success(), "{}", stderr(&o));
    let merged = read_json(&out.join("fleet.json"));
    let entries = merged["sequences"].as_array().expect("sequences");
    assert_eq!(entries.len(), units * per_unit);
    let mut flagged = Vec::new();
    for e in entries {
        let name = e["name"].as_str().expect("name");
        let (serial, b) = &truth[name];
        assert!(e["unit"].as_str().is_some_and(|u| u.ends_with(serial.as_str())), "{name}: unit {}", e["unit"]);
        for (k, axis) in ["gyro.x", "gyro.y", "gyro.z", "acc.x", "acc.y", "acc.z"].iter().enumerate() {
            let got = e["examined"][axis].as_f64().expect("examined");
            assert!((got - b[k]).abs() <= 1e-12 * b[k].abs().max(1e-9), "{name} {axis}: merged {got}, made with {}", b[k]);
        }
        if e["biases"]["outlier"].as_bool() == Some(true) {
            flagged.push(name.to_string());
        }
    }
    let names: Vec<String> = injected.iter().map(|i| format!("u{:02}_r{:02}", i / per_unit, i % per_unit)).collect();
    let hit = flagged.iter().filter(|f| names.contains(f)).count();
    println!("injected at 5 spreads: {hit} of 5 flagged, {} others ({flagged:?})", flagged.len() - hit);
    assert!(hit >= 4 && flagged.len() - hit <= 1, "flagged {flagged:?}, injected {names:?}");
    // Units known by their serial alone can be tested by unit.
    let o = driftlab(&["merge", path(&out.join("u07_r03.json")), path(&out.join("u07_r04.json")), "--by", "unit", "--json", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let by_unit: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(by_unit["sequences"].as_array().map(Vec::len), Some(1), "{by_unit}");

    // The null, over the same summaries with biases drawn afresh per repetition.
    let files: Vec<(String, SummaryFile)> = std::fs::read_dir(&out)
        .expect("out")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.file_name().is_some_and(|n| n != "fleet.json"))
        .map(|p| {
            let name = path(&p).to_string();
            let bytes = std::fs::read(&p).expect("read");
            let file = SummaryFile::parse(&name, &bytes).expect("parses");
            (name, file)
        })
        .collect();
    assert_eq!(files.len(), units * per_unit);
    let (reps, alpha) = (200, 0.05);
    let mut any = [0usize; 2];
    for _ in 0..reps {
        let mut redrawn = files.clone();
        let mut unit_bias = std::collections::BTreeMap::new();
        for (_, file) in &mut redrawn {
            let s = &mut file.sequences[0];
            let unit = s.unit.key().expect("the serial names the unit");
            let ub: [f64; 6] = *unit_bias.entry(unit).or_insert_with(|| std::array::from_fn(|k| normal(UNIT_SD[k / 3]).sample(&mut rng)));
            let b: [f64; 6] = std::array::from_fn(|k| ub[k] + normal(RECORDING_SD[k / 3]).sample(&mut rng));
            let (gyro, acc) = (s.biases.provided.gyro.as_mut().expect("gyro"), s.biases.provided.acc.as_mut().expect("acc"));
            gyro.mean = [b[0], b[1], b[2]];
            acc.mean = [b[3], b[4], b[5]];
        }
        for (slot, grouping) in [Grouping::ByUnit, Grouping::WithinUnit].into_iter().enumerate() {
            let rule = MergeRule { alpha, grouping, ..MergeRule::default() };
            let f = fleet::merge(&redrawn, &rule).expect("merges");
            any[slot] += usize::from(f.sequences.iter().any(|e| e.biases.outlier));
        }
    }
    let bound = alpha + 3.0 * (alpha * (1.0 - alpha) / reps as f64).sqrt();
    for (count, what) in any.iter().zip(["by unit", "within units"]) {
        let rate = *count as f64 / reps as f64;
        println!("null, {what}: {rate:.3} of {reps} repetitions flag anything (bound α + 3 se = {bound:.3})");
        assert!(rate <= bound, "{what}: false-flag rate {rate} > {bound}");
    }
}

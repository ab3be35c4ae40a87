//! Fleets through the real binary: `driftlab eval --summary` per recording, then `driftlab
//! merge`, on synthetic flights written as EuRoC folders.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use driftlab_engine::dataset::{self, synthetic};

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
/// a summary onto an input is refused; a recording that fails is a failed eval naming it.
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
}

/// The scheduler recipes: the Slurm array script parses and reads only the variables it names;
/// the GNU parallel recipe of the README runs where `parallel` is installed.
#[test]
fn scheduler_recipes() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/fleet/slurm.sh");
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

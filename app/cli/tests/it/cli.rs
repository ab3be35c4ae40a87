//! The `driftlab` binary as a user runs it: the JSON report's stable keys, the tables, errors.

use std::process::Command;

fn driftlab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_driftlab")).args(args).output().expect("runs")
}

#[test]
fn eval_writes_the_documented_json_report() {
    let tmp = tempfile::tempdir().expect("tmp");
    let json_path = tmp.path().join("report.json");
    let out = driftlab(&["eval", "--synthetic", "--sequence", "synthetic_01", "--no-calib", "--json", json_path.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json_path).expect("written")).expect("valid JSON");
    let seq = &report["sequences"][0];
    assert_eq!(seq["name"], "synthetic_01");
    assert!(seq["duration_s"].as_f64().expect("number") > 119.0);
    assert_eq!(seq["imu_samples"], 24000);
    assert_eq!(seq["ground_truth"]["kind"], "full");
    for sensor in ["gyro", "acc"] {
        for variant in ["raw", "pb"] {
            let stats = &seq["signals"][sensor][variant];
            assert_eq!(stats["mean"].as_array().expect("mean").len(), 3);
            assert_eq!(stats["var"].as_array().expect("var").len(), 3);
        }
        assert!(seq["signals"][sensor]["nn"].is_null());
        assert_eq!(seq["signals"][sensor]["missing"]["nn"], "--no-calib");
    }
    assert!(seq["velocity"]["ave"]["raw"].is_number());
    for window in ["1", "10", "20", "30", "40", "50", "60"] {
        assert!(seq["velocity"]["rve"]["raw"][window].is_number(), "rve {window}");
        assert!(seq["orientation"]["roe_deg"]["pb"][window].is_number(), "roe {window}");
        assert!(seq["position"]["rte"]["raw/pgt"][window].is_number(), "rte {window}");
    }
    assert!(seq["orientation"]["aoe_deg"]["raw"].is_number());
    let ate = seq["position"]["ate_60s"].as_object().expect("object");
    for acc in ["raw", "nn", "pb", "pgt"] {
        for gyro in ["raw", "nn", "pb", "pgt"] {
            let key = format!("{acc}/{gyro}");
            assert!(ate.contains_key(&key), "{key}");
            assert_eq!(ate[&key].is_null(), acc == "nn" || gyro == "nn", "{key}");
        }
    }
    assert_eq!(seq["biases"]["gyro_mean"].as_array().expect("array").len(), 3);
    assert!(seq["biases"]["outlier"].is_boolean());
    assert_eq!(seq["biases"]["p_adjusted"].as_object().expect("object").len(), 6);
    assert!(report["bias_outliers_untested"].as_str().is_some_and(|w| w.contains("at least 3")), "one sequence cannot be tested");
    assert!(report["bias_outlier_rule"].as_str().is_some_and(|r| r.contains("Holm")));
}

/// The one rule of which networks fill NN by default, and the report naming them.
#[test]
fn eval_fills_nn_by_the_one_rule_and_names_the_networks() {
    let out = driftlab(&["eval", "--synthetic", "--sequence", "synthetic_02", "--json", "-"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    let seq = &report["sequences"][0];
    assert!(seq["signals"]["gyro"]["nn"]["mean"].is_array(), "the synthetic flights' bundled networks fill NN");
    let gyro = &seq["nn_networks"]["gyro"];
    assert!(gyro["source"].as_str().is_some_and(|s| s.contains("synthetic")), "{gyro}");
    assert_eq!(gyro["weights_sha256"].as_str().map(str::len), Some(64));
    assert!(seq["nn_in_sample"]["gyro"].is_null() && seq["nn_in_sample"]["acc"].is_null(), "seeds 11–14 trained them, not 2");

    // Trained on seed 11: in-sample, said on standard error and in every table.
    let out = driftlab(&["eval", "--synthetic-seed", "11", "--markdown", "-"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(stderr.contains("NN of synthetic_11 is in-sample (gyro: train, acc: train)"), "{stderr}");
    assert!(stdout.contains("synthetic_11 †") && stdout.contains("NN†"), "{stdout}");
    assert!(stdout.matches("NN is in-sample").count() >= 8, "a footnote under every table");
}

#[test]
fn markdown_latex_and_csv_tables() {
    let tmp = tempfile::tempdir().expect("tmp");
    let csv = tmp.path().join("tables");
    let tex = tmp.path().join("tables.tex");
    let out = driftlab(&[
        "eval",
        "--synthetic",
        "--markdown",
        "-",
        "--csv",
        csv.to_str().expect("utf-8"),
        "--latex",
        tex.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = String::from_utf8(out.stdout).expect("utf-8");
    for heading in [
        "Signal error, angular rate",
        "Absolute velocity error (AVE)",
        "Absolute orientation error (AOE)",
        "ATE), first 60 s",
        "RTE) by window",
        "Mean provided biases",
    ] {
        assert!(md.contains(heading), "missing {heading}");
    }
    assert!(md.contains("the paper's tables print PGT − X"), "sign convention in the caption");
    assert!(std::fs::read_to_string(csv.join("ave.csv")).expect("csv").starts_with("sequence,RAW [m/s],NN [m/s],PB [m/s]\n"));
    assert!(std::fs::read_to_string(&tex).expect("tex").contains("\\begin{tabular}"));
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let tmp = tempfile::tempdir().expect("tmp");
    let seq = tmp.path().join("broken");
    std::fs::create_dir_all(seq.join("mav0/imu0")).expect("mkdir");
    std::fs::create_dir_all(seq.join("mav0/state_groundtruth_estimate0")).expect("mkdir");
    std::fs::write(seq.join("mav0/imu0/data.csv"), "#t,w,w,w,a,a,a\n1,2,3,4,5,6,7\n2,2,3,oops,5,6,7\n").expect("write");
    std::fs::write(seq.join("mav0/state_groundtruth_estimate0/data.csv"), "1,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n").expect("write");
    let out = driftlab(&["eval", "--dataset", seq.to_str().expect("utf-8")]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mav0/imu0/data.csv:3: field 4 (`oops`) is not a number"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn allan_writes_curves_fits_kalibr_yaml_and_csv() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (json, yaml, csv) = (tmp.path().join("allan.json"), tmp.path().join("imu.yaml"), tmp.path().join("allan"));
    let path = |p: &std::path::Path| p.to_str().expect("utf-8").to_string();
    let args = [
        "allan",
        "--synthetic",
        "--sequence",
        "synthetic_01",
        "--no-calib",
        "--json",
        &path(&json),
        "--yaml",
        &path(&yaml),
        "--csv",
        &path(&csv),
    ];
    let out = driftlab(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).expect("written")).expect("valid JSON");
    assert_eq!(report["signal"], "error");
    assert_eq!(report["units"]["gyro"]["noise_density"], "rad/s/√Hz");
    assert_eq!(report["units"]["acc"]["random_walk"], "m/s³/√Hz");
    let seq = &report["sequences"][0];
    assert_eq!(seq["name"], "synthetic_01");
    let allan = &seq["allan"];
    for sensor in ["gyro", "acc"] {
        for variant in ["raw", "pb"] {
            let curve = &allan[sensor][variant];
            let taus = curve["tau_s"].as_array().expect("tau_s");
            assert!(taus.len() > 30, "{sensor} {variant}: {} τ", taus.len());
            for key in ["adev", "adev_lo", "adev_hi"] {
                assert_eq!(curve[key].as_array().expect(key).len(), taus.len());
                assert_eq!(curve[key][0].as_array().expect("[x, y, z]").len(), 3);
            }
            for key in ["noise_density", "random_walk", "bias_instability"] {
                assert!(
                    curve["fit"][key].as_array().expect(key).iter().all(|v| v.as_f64().is_some_and(|v| v > 0.0)),
                    "{sensor} {variant} {key}"
                );
            }
        }
        assert!(allan[sensor]["nn"].is_null());
        assert_eq!(allan[sensor]["missing"]["nn"], "--no-calib");
    }
    assert_eq!(allan["sensor_yaml"]["gyroscope_noise_density"], 1.6968e-4);
    // PB's error is white noise of the simulated unit's density.
    let n = allan["gyro"]["pb"]["fit"]["noise_density"][0].as_f64().expect("N");
    assert!((n / 1.6968e-4 - 1.0).abs() < 0.1, "PB N {n}");

    let yaml = std::fs::read_to_string(&yaml).expect("imu.yaml");
    let value = |key: &str| -> f64 {
        let line = yaml.lines().find(|l| l.starts_with(&format!("{key}:"))).unwrap_or_else(|| panic!("{key} in {yaml}"));
        line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{line}"))
    };
    for key in
        ["gyroscope_noise_density", "gyroscope_random_walk", "accelerometer_noise_density", "accelerometer_random_walk", "update_rate"]
    {
        assert!(value(key) > 0.0, "{key}");
    }
    assert!(yaml.contains("[ rad/s/sqrt(Hz) ] white noise N, continuous-time, worst axis"), "{yaml}");
    assert!(yaml.contains("gyroscope_noise_density_xyz: [") && yaml.contains("continuous-time"), "{yaml}");
    let gyro_raw = std::fs::read_to_string(csv.join("synthetic_01_gyro_raw.csv")).expect("csv");
    assert!(gyro_raw.starts_with("tau_s [s],adev_x [rad/s],adev_y [rad/s],adev_z [rad/s],adev_lo_x [rad/s]"), "{gyro_raw}");
    assert!(std::fs::read_to_string(csv.join("fits_acc.csv")).expect("fits").starts_with("sequence,variant,axis,noise_density [m/s²/√Hz]"));

    // The raw signal: RAW only, said; a YAML of several recordings is refused.
    // A flight has no still span: the raw signal's analysis says so, and reads every sample
    // when told to.
    let out = driftlab(&["allan", "--synthetic", "--sequence", "synthetic_02", "--signal", "raw", "--json", "-"]);
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("synthetic_02: no still span (still: every 1 s window"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = driftlab(&["allan", "--synthetic", "--sequence", "synthetic_02", "--signal", "raw", "--span", "all", "--json", "-"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    assert_eq!(report["signal"], "raw");
    assert!(report["sequences"][0]["allan"]["gyro"]["pb"].is_null());
    // Still spans, from the IMU alone: none in a flight; a unit lying still is one, end to end.
    assert_eq!(report["sequences"][0]["still_spans"].as_array().map(Vec::len), Some(0), "{}", report["sequences"][0]["still_spans"]);
    assert!(report["still_rule"].as_str().is_some_and(|r| r.contains("0.02 rad/s")), "{}", report["still_rule"]);
    let mut lying = driftlab_engine::dataset::synthetic::generate(&driftlab_engine::dataset::synthetic::SyntheticConfig {
        duration_s: 40.0,
        motion: 0.0,
        ..driftlab_engine::dataset::synthetic::SyntheticConfig::adis16448(9)
    });
    lying.name = "lying".into();
    let at = tmp.path().join("lying");
    driftlab_engine::dataset::write_euroc(&lying, &at).expect("writes");
    let out = driftlab(&["allan", "--dataset", &path(&at), "--signal", "raw", "--json", "-"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    let spans = report["sequences"][0]["still_spans"].as_array().expect("spans").clone();
    assert_eq!(report["sequences"][0]["analysed"]["which"], "the longest still span");
    assert_eq!(spans.len(), 1, "{spans:?}");
    assert!(spans[0]["start_s"].as_f64() == Some(0.0) && spans[0]["end_s"].as_f64().is_some_and(|e| (e - 40.0).abs() < 0.01), "{spans:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("lying: still for 40.0 s in 1 span"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = driftlab(&["allan", "--synthetic", "--no-calib", "--yaml", &path(&tmp.path().join("x.yaml"))]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--yaml describes one IMU recording, not 5"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `export --format tum`: gt.tum and every combination into a folder, each with driftlab's ATE,
/// and the `evo_ape` command whose RMSE is that ATE (checked where `make setup` installed evo);
/// a file that cannot be written is named. On V1_01_easy where present, else a synthetic flight.
#[test]
fn export_tum_trajectories_whose_evo_ape_rmse_is_the_ate() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("traj");
    let path = |p: &std::path::Path| p.to_str().expect("utf-8").to_string();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let v1 = std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| root.join("../shared/euroc"), std::path::PathBuf::from).join("V1_01_easy");
    let mut args =
        vec!["export".to_string(), "--figure".into(), "trajectory".into(), "--format".into(), "tum".into(), "--out".into(), path(&dir)];
    if v1.is_dir() {
        args.extend(["--dataset".into(), path(&v1)]);
    } else {
        println!("skipped: V1_01_easy not found at {} (set DRIFTLAB_EUROC); the synthetic flights instead", v1.display());
        args.extend(["--sequence".into(), "synthetic_01".into()]);
    }
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = driftlab(&argv);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();

    // `<file>  ATE <m> m` for every combination.
    let ates: Vec<(String, f64)> = stdout
        .lines()
        .filter_map(|l| {
            let (file, rest) = l.split_once("  ATE ")?;
            Some((file.to_string(), rest.strip_suffix(" m")?.parse().ok()?))
        })
        .collect();
    assert_eq!(ates.len(), 16, "{stdout}");
    let rows = |file: &std::path::Path| std::fs::read_to_string(file).expect("written").lines().filter(|l| !l.starts_with('#')).count();
    let n = rows(&dir.join("gt.tum"));
    assert!(n > 1000, "{n} poses");
    for (file, ate) in &ates {
        assert!(ate.is_finite() && *ate > 0.0, "{file}: {ate}");
        assert_eq!(rows(std::path::Path::new(file)), n, "{file}: one pose per IMU sample, like gt.tum");
    }
    let names: Vec<String> =
        std::fs::read_dir(&dir).expect("folder").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 1 + 16, "{names:?}");
    assert!(names.iter().any(|n| n == "acc-RAW_gyro-RAW.tum") && names.iter().any(|n| n == "acc-PGT_gyro-PB.tum"), "{names:?}");

    // The printed command, no alignment; run it where evo is installed.
    let command = stdout.lines().find_map(|l| l.trim().strip_prefix("evo_ape tum ")).unwrap_or_else(|| panic!("{stdout}"));
    assert!(command.split(' ').all(|a| a != "-a" && a != "--align" && a != "--align_origin"), "{command}");
    let evo_ape = root.join(".tools/evo/bin/evo_ape");
    if evo_ape.is_file() {
        let words: Vec<&str> = command.split(' ').collect();
        let raw = ates.iter().find(|(f, _)| f.ends_with("acc-RAW_gyro-RAW.tum")).expect("RAW/RAW");
        // The printed estimate (NN/NN where NN exists), then RAW/RAW in its place.
        for est in [words[1].to_string(), raw.0.clone()] {
            let ate = ates.iter().find(|(f, _)| *f == est).map(|(_, a)| *a).unwrap_or_else(|| panic!("{est} in {stdout}"));
            let zip_path = tmp.path().join("ape.zip");
            let _ = std::fs::remove_file(&zip_path);
            let out = Command::new(&evo_ape)
                .arg("tum")
                .arg(words[0])
                .arg(&est)
                .args(&words[2..])
                .args(["--no_warnings", "--save_results", &path(&zip_path)])
                .output()
                .expect("evo_ape runs");
            assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
            let mut archive = zip::ZipArchive::new(std::fs::File::open(&zip_path).expect("results")).expect("zip");
            let stats: serde_json::Value = serde_json::from_reader(archive.by_name("stats.json").expect("stats.json")).expect("JSON");
            let rmse = stats["rmse"].as_f64().expect("rmse");
            println!("{est}: evo_ape RMSE {rmse} m, driftlab ATE {ate} m");
            assert!((rmse - ate).abs() <= 1e-9 * ate, "{est}: evo {rmse} vs driftlab {ate}");
        }
    } else {
        println!("skipped: {} is absent (`make setup` installs evo); the files were checked without it", evo_ape.display());
    }

    // A file that cannot be written (a folder in its place) is named.
    std::fs::remove_file(dir.join("gt.tum")).expect("rm");
    std::fs::create_dir_all(dir.join("gt.tum/blocked")).expect("mkdir");
    let out = driftlab(&argv);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("gt.tum") && !err.contains("panicked"), "{err}");
}

/// `eval --dataset X.bag`: a bag with two IMU topics is refused with the topics listed (types,
/// counts) and the flag to choose; `--imu-topic` resolves it. The bag is written by rosbags
/// (`engine/tests/ros_bags.py cli`) from V1_02_medium; skipped where either is absent.
#[test]
fn eval_reads_a_ros_bag_and_asks_for_a_topic_when_ambiguous() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let euroc = std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| root.join("../shared/euroc"), std::path::PathBuf::from);
    let python = root.join(".tools/rosbags/bin/python");
    if !python.is_file() || !euroc.join("V1_02_medium").is_dir() {
        println!("skipped: needs rosbags (`make setup`) and EuRoC V1_02_medium (set DRIFTLAB_EUROC)");
        return;
    }
    let tmp = tempfile::tempdir().expect("tmp");
    let status =
        Command::new(&python).arg(root.join("engine/tests/ros_bags.py")).arg(&euroc).arg(tmp.path()).arg("cli").status().expect("runs");
    assert!(status.success(), "ros_bags.py cli");
    let bag = tmp.path().join("cli/ambiguous.bag");
    let bag = bag.to_str().expect("utf-8");
    let out = driftlab(&["eval", "--dataset", bag]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("2 topics could be the IMU (/imu0, /imu1): choose one with --imu-topic"), "{err}");
    assert!(err.contains("/imu1 (sensor_msgs/Imu, 200") && err.contains("/pose (geometry_msgs/PoseStamped,"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let json = tmp.path().join("report.json");
    let out = driftlab(&["eval", "--dataset", bag, "--imu-topic", "/imu0", "--no-calib", "--json", json.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("stamps: header.stamp of /imu0 (not the bag's receive time)"), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).expect("report")).expect("json");
    let seq = &report["sequences"][0];
    assert_eq!(seq["name"], "ambiguous");
    assert!(seq["imu_samples"].as_u64().is_some_and(|n| n > 500), "{}", seq["imu_samples"]);
    assert!(seq["velocity"]["ave"]["raw"].as_f64().is_some_and(f64::is_finite), "{}", seq["velocity"]);
}

/// `--sequence` reads only the sequences it names: the other, corrupt, is never opened, and an
/// unknown name lists those found (unread) beside it.
#[test]
fn sequence_reads_only_what_it_names() {
    use driftlab_engine::dataset::{self, synthetic};
    let tmp = tempfile::tempdir().expect("tmp");
    for name in ["good", "corrupt"] {
        let mut seq = synthetic::generate(&synthetic::SyntheticConfig { duration_s: 20.0, ..synthetic::SyntheticConfig::adis16448(1) });
        seq.name = name.to_string();
        dataset::write_euroc(&seq, &tmp.path().join(name)).expect("writes");
    }
    std::fs::write(tmp.path().join("corrupt/mav0/imu0/data.csv"), "#t,w\n1,2\n").expect("write");
    let root = tmp.path().to_str().expect("utf-8");

    let out = driftlab(&["eval", "--dataset", root, "--sequence", "good", "--no-calib", "--json", "-"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("corrupt"), "the corrupt sequence was read: {err}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(report["sequences"].as_array().map(Vec::len), Some(1));
    assert_eq!(report["sequences"][0]["name"], "good");

    let out = driftlab(&["eval", "--dataset", root, "--sequence", "nope", "--no-calib"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no sequence named nope; found: corrupt, good"), "{err}");
}

/// `driftlab train` runs libtorch in the driftlab-torch helper; without it, it says what is
/// missing and how to build it, and the rest of driftlab does not need it.
#[test]
fn train_without_the_helper_says_how_to_build_it() {
    let out = Command::new(env!("CARGO_BIN_EXE_driftlab"))
        .args(["train", "--synthetic-seed", "3", "--sensor", "gyro", "--train", "synthetic_03", "--epochs", "1", "--out"])
        .arg(tempfile::tempdir().expect("tmp").path())
        .env("DRIFTLAB_TORCH", "/nonexistent/driftlab-torch")
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("driftlab-torch helper") && stderr.contains("cargo build --release -p driftlab-torch"), "{stderr}");
    // Evaluation with the bundled networks needs no helper.
    let out = Command::new(env!("CARGO_BIN_EXE_driftlab"))
        .args(["eval", "--synthetic", "--sequence", "synthetic_02", "--json", "-"])
        .env("DRIFTLAB_TORCH", "/nonexistent/driftlab-torch")
        .output()
        .expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Static calibrators from the command line: fitted in this process, saved as model folders,
/// compared side by side with `--calib NAME=DIR`, the first filling NN, in-sample marked.
#[test]
fn static_calibrators_train_and_compare_side_by_side() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = |name: &str| tmp.path().join(name).to_str().expect("utf-8").to_string();
    for (model, out) in [("bias", dir("bias")), ("affine", dir("affine"))] {
        for sensor in ["gyro", "acc"] {
            let o = driftlab(&[
                "train",
                "--synthetic-seed",
                "11",
                "--sensor",
                sensor,
                "--model",
                model,
                "--train",
                "synthetic_11",
                "--out",
                &out,
            ]);
            assert!(o.status.success(), "{model} {sensor}: {}", String::from_utf8_lossy(&o.stderr));
            let meta: serde_json::Value =
                serde_json::from_slice(&std::fs::read(tmp.path().join(model).join(sensor).join("model.json")).expect("written"))
                    .expect("JSON");
            assert_eq!(meta["kind"], model);
            assert_eq!(meta["train"][0]["sequence"], "synthetic_11");
            assert_eq!(meta["train"][0]["sha256"].as_str().expect("checksum").len(), 64);
        }
    }
    // A seed or a start means nothing to a least-squares fit.
    let o = driftlab(&[
        "train",
        "--synthetic-seed",
        "11",
        "--sensor",
        "gyro",
        "--model",
        "bias",
        "--train",
        "synthetic_11",
        "--seeds",
        "0-4",
        "--out",
        &dir("x"),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no seed"));

    let (bias, affine) = (format!("b={}", dir("bias")), dir("affine"));
    let o = driftlab(&[
        "eval",
        "--synthetic-seed",
        "11",
        "--synthetic-seed",
        "12",
        "--calib",
        &bias,
        "--calib",
        &affine,
        "--nn",
        "affine",
        "--json",
        "-",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    let names: Vec<&str> =
        report["calibrators"].as_array().expect("calibrators").iter().map(|c| c["name"].as_str().expect("name")).collect();
    assert_eq!(names, ["affine", "b"], "the one that fills NN first, then the others in order");
    assert_eq!(report["calibrators"][1]["kind"]["gyro"], "bias");
    assert_eq!(report["calibrators"][0]["sha256"]["acc"].as_str().expect("sha").len(), 64);
    for seq in report["sequences"].as_array().expect("sequences") {
        let held_out = seq["name"] == "synthetic_12";
        for name in ["affine", "b"] {
            let c = &seq["calibrated"][name];
            for key in ["aoe_deg", "ave", "ate_60s"] {
                assert!(c[key].is_number(), "{name} {key}: {c}");
            }
            assert_eq!(c["gyro"]["mean"].as_array().expect("mean").len(), 3);
            assert_eq!(c["bias_removed"]["acc"].as_array().expect("removed").len(), 3);
            assert_eq!(c["in_sample"]["gyro"].is_null(), held_out, "{name} on {}: {}", seq["name"], c["in_sample"]);
        }
        // NN is the affine calibrator's output, to the digit.
        assert_eq!(seq["orientation"]["aoe_deg"]["nn"], seq["calibrated"]["affine"]["aoe_deg"]);
        assert_eq!(seq["velocity"]["ave"]["nn"], seq["calibrated"]["affine"]["ave"]);
        assert_eq!(seq["position"]["ate_60s"]["nn/nn"], seq["calibrated"]["affine"]["ate_60s"]);
    }
    let o = driftlab(&["eval", "--synthetic-seed", "12", "--calib", &bias, "--calib", &affine, "--markdown", "-"]);
    assert!(o.status.success());
    let md = String::from_utf8_lossy(&o.stdout);
    assert!(md.contains("### Calibrators compared") && md.contains("| synthetic_12 | b | gyro bias, acc bias |"), "{md}");
    let o = driftlab(&["eval", "--synthetic-seed", "12", "--calib", &bias, "--calib", &format!("b={}", dir("affine")), "--json", "-"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("two calibrators named b"));
}

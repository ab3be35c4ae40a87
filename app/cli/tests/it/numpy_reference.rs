//! `eval --no-calib` against an independent numpy evaluation of RAW, PB and PGT
//! (`engine/tests/eval_numpy.py`, written from METHOD.md's equations) on every real recording
//! with IMU and full ground truth: every number the reference computes, to rounding.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every number under `value`, by its JSON pointer (`/sequences/0/position/ate_60s/raw~1pb`).
fn leaves(value: &Value, path: String, out: &mut Vec<(String, f64)>) {
    match value {
        Value::Object(map) => map.iter().for_each(|(k, v)| leaves(v, format!("{path}/{}", k.replace('~', "~0").replace('/', "~1")), out)),
        Value::Array(items) => items.iter().enumerate().for_each(|(i, v)| leaves(v, format!("{path}/{i}"), out)),
        Value::Number(n) => out.push((path, n.as_f64().expect("a finite number"))),
        _ => {}
    }
}

#[test]
fn eval_agrees_with_the_numpy_reference_on_the_real_recordings() {
    let python = root().join(".tools/numpy/bin/python");
    if !python.is_file() {
        println!("skipped: {} is absent (`make setup` installs numpy)", python.display());
        return;
    }
    let euroc = std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| root().join("../shared/euroc"), PathBuf::from);
    let with_both = |name: &str| {
        euroc.join(name).join("mav0/imu0/data.csv").is_file()
            && euroc.join(name).join("mav0/state_groundtruth_estimate0/data.csv").is_file()
    };
    let names: Vec<&str> = ["V1_01_easy", "V1_02_medium"].into_iter().filter(|n| with_both(n)).collect();
    if names.is_empty() {
        println!("skipped: no recording with IMU and full ground truth at {} (set DRIFTLAB_EUROC)", euroc.display());
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    for name in names {
        let sequence = euroc.join(name);
        let ours = dir.path().join(format!("{name}.json"));
        let out = Command::new(env!("CARGO_BIN_EXE_driftlab"))
            .args(["eval", "--no-calib", "--dataset"])
            .arg(&sequence)
            .arg("--json")
            .arg(&ours)
            .output()
            .expect("runs");
        assert!(out.status.success(), "eval {name}: {}", String::from_utf8_lossy(&out.stderr));
        let out = Command::new(&python).arg(root().join("engine/tests/eval_numpy.py")).arg(&sequence).output().expect("runs python");
        assert!(out.status.success(), "eval_numpy.py {name}: {}", String::from_utf8_lossy(&out.stderr));
        let theirs: Value = serde_json::from_slice(&out.stdout).expect("the reference's JSON");
        let ours: Value = serde_json::from_str(&std::fs::read_to_string(&ours).expect("eval's JSON")).expect("eval's JSON");
        let mut numbers = Vec::new();
        leaves(&theirs, String::new(), &mut numbers);
        assert!(numbers.len() > 90, "{name}: the reference computed only {} numbers", numbers.len());
        let mut worst = (0.0_f64, String::new());
        for (path, reference) in &numbers {
            let value = ours.pointer(path).and_then(Value::as_f64).unwrap_or_else(|| panic!("{name}: eval has no number at {path}"));
            // PGT integrated with PGT leaves millimetres of metres: its rounding is magnified
            // about a thousandfold, so it is held to 1e-9 m; everything else to 1e-9 relative.
            let error =
                if path.contains("pgt~1pgt") { (value - reference).abs() } else { (value - reference).abs() / reference.abs().max(1e-12) };
            assert!(error < 1e-9, "{name} {path}: eval {value:e}, numpy {reference:e}");
            if error > worst.0 {
                worst = (error, path.clone());
            }
        }
        println!("{name}: {} numbers agree; the largest difference {:.1e} at {}", numbers.len(), worst.0, worst.1);
    }
}

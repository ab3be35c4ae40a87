//! TUM trajectories read back: by a strict parser of evo's format, and by evo itself (its file
//! reader and `evo_ape`, installed by `make setup`) where present; evo's APE RMSE without
//! alignment over ATE's span is driftlab's ATE. On V1_01_easy where the real recordings are
//! present, else on a synthetic flight.

use std::path::{Path, PathBuf};
use std::process::Command;

use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{self, LoadOptions};
use driftlab_engine::report::{self, tum, EvalOptions, Evaluation};
use driftlab_engine::{kinematics, metrics, Prepared, Sequence, Variant, Vec3};
use nalgebra::{Quaternion, Rotation3, UnitQuaternion};

/// V1_01_easy from `$DRIFTLAB_EUROC` or `../shared/euroc` beside the project, else a synthetic
/// flight (the reason printed).
fn sequence() -> Sequence {
    let dir = std::env::var_os("DRIFTLAB_EUROC")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/euroc"), PathBuf::from)
        .join("V1_01_easy");
    if dir.is_dir() {
        return dataset::load_sequence(&dir, &LoadOptions::default()).expect("V1_01_easy loads");
    }
    println!("skipped: V1_01_easy not found at {} (set DRIFTLAB_EUROC); a synthetic flight instead", dir.display());
    generate(&SyntheticConfig::default_set().remove(0))
}

fn evaluated() -> (Sequence, Prepared, Evaluation) {
    let seq = sequence();
    let prepared = Prepared::new(&seq).expect("prepares");
    let e = report::evaluate(&seq, &prepared, &EvalOptions { curves: true, densities: false });
    (seq, prepared, e)
}

/// The files of [`tum::files`], written as the CLI writes them.
fn write_files(e: &Evaluation, p: &Prepared, dir: &Path) -> Vec<PathBuf> {
    let curves = e.curves.as_ref().expect("curves");
    tum::files(curves, p.aligned.start_ns)
        .into_iter()
        .map(|(name, text)| {
            let path = dir.join(name);
            driftlab_engine::files::write_atomic(&path, text.as_bytes()).expect("writes");
            path
        })
        .collect()
}

struct Pose {
    timestamp_ns: i64,
    t: f64,
    position: Vec3,
    /// (qx, qy, qz, qw) as written.
    q: [f64; 4],
}

/// evo's TUM reader, strictly: lines starting with `#` skipped, every other line exactly eight
/// numbers separated by single spaces (no blank line, no trailing delimiter); timestamps also
/// as exact nanoseconds.
fn parse_strict(text: &str) -> Vec<Pose> {
    let mut poses = Vec::new();
    for (i, line) in text.split_terminator('\n').enumerate() {
        if line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(' ').collect();
        assert_eq!(fields.len(), 8, "line {}: {line:?}", i + 1);
        let x: Vec<f64> = fields.iter().map(|f| f.parse().unwrap_or_else(|_| panic!("line {}: {f:?} is not a number", i + 1))).collect();
        let (secs, frac) = fields[0].split_once('.').expect("seconds.nanoseconds");
        assert_eq!(frac.len(), 9, "line {}: nanosecond resolution", i + 1);
        let ns = secs.parse::<i64>().expect("seconds") * 1_000_000_000 + frac.parse::<i64>().expect("nanoseconds");
        poses.push(Pose { timestamp_ns: ns, t: x[0], position: Vec3::new(x[1], x[2], x[3]), q: [x[4], x[5], x[6], x[7]] });
    }
    assert!(!text.is_empty() && text.ends_with('\n'), "whole lines");
    poses
}

fn rotation(q: [f64; 4]) -> Rotation3<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2])).to_rotation_matrix()
}

#[test]
fn a_strict_reader_gets_back_every_pose_and_the_integrated_orientation() {
    let (seq, p, e) = evaluated();
    let curves = e.curves.as_ref().expect("curves");
    let a = &p.aligned;
    let n = a.len();
    let tmp = tempfile::tempdir().expect("tmp");
    let written = write_files(&e, &p, tmp.path());
    let present = |signals: &driftlab_engine::signals::SensorSignals| Variant::ALL.iter().filter(|&&v| signals.get(v).is_some()).count();
    let combos = present(&p.acc) * present(&p.gyro);
    assert_eq!(written.len(), 1 + combos, "the ground truth and every combination with both variants present");
    assert!(written.iter().any(|f| f.ends_with("acc-RAW_gyro-PGT.tum")));

    // The IMU's own timestamps, to the nanosecond.
    let stamps = &seq.imu.as_ref().expect("IMU").timestamp_ns[a.cropped.0..a.cropped.0 + n];
    let gt = parse_strict(&std::fs::read_to_string(tmp.path().join("gt.tum")).expect("gt.tum"));
    assert_eq!(gt.len(), n);
    for (k, pose) in gt.iter().enumerate() {
        assert_eq!(pose.timestamp_ns, stamps[k], "timestamp {k}");
        assert_eq!(pose.position, p.truth().expect("ground truth").position_in_world[k], "ground-truth position {k}");
        assert!(
            kinematics::angle(&(rotation(pose.q).transpose() * p.truth().expect("ground truth").world_from_imu[k])) < 1e-9,
            "ground-truth orientation {k}"
        );
    }

    let ate_len = metrics::ate_samples(&a.time_s);
    let checked = [(Variant::Raw, Variant::Raw), (Variant::Pb, Variant::Raw), (Variant::Raw, Variant::Pgt), (Variant::Pb, Variant::Pb)];
    for (acc, gyro) in checked.into_iter().filter(|c| curves.position.contains_key(c)) {
        let name = tum::combo_file_name(acc, gyro);
        let poses = parse_strict(&std::fs::read_to_string(tmp.path().join(&name)).expect("combination file"));
        assert_eq!(poses.len(), n, "{name}");
        // The same model integrated here, independently of the curves the file was written from.
        let inc = kinematics::increments(p.gyro.get(gyro).expect("gyro"), &a.dt_s);
        let traj = kinematics::integrate(p.truth().expect("ground truth"), p.acc.get(acc).expect("acc"), &inc, &a.dt_s, n);
        let mut previous_q: Option<[f64; 4]> = None;
        for (k, pose) in poses.iter().enumerate() {
            assert_eq!(pose.t, gt[k].t, "{name}: same timestamps as gt.tum");
            assert_eq!(pose.position, traj.position_in_world[k], "{name}: position {k} round-trips");
            let norm = pose.q.iter().map(|c| c * c).sum::<f64>().sqrt();
            assert!((norm - 1.0).abs() < 1e-12, "{name}: |q| = {norm} at {k}");
            let err = kinematics::angle(&(rotation(pose.q).transpose() * traj.world_from_imu[k]));
            assert!(err < 1e-9, "{name}: orientation {k} is {gyro}'s integrated world_from_imu (off by {err} rad)");
            if let Some(prev) = previous_q {
                assert!(prev.iter().zip(&pose.q).map(|(a, b)| a * b).sum::<f64>() > 0.0, "{name}: no sign jump at {k}");
            }
            previous_q = Some(pose.q);
        }
        // ATE from the files alone: the report's.
        let sum: f64 = poses[..ate_len].iter().zip(&gt).map(|(a, b)| (a.position - b.position).norm_squared()).sum();
        let ate = (sum / ate_len as f64).sqrt();
        let want = *e.position.ate_60s.get(acc, gyro).expect("ATE");
        assert!((ate - want).abs() <= 1e-9 * want.max(1e-9), "{name}: ATE from the file {ate} vs the report's {want}");
    }
    assert_eq!(curves.position.len(), combos);
}

/// evo's own reader gives the same positions, and `evo_ape` (no alignment, translation, up to
/// ATE's last pose) reports driftlab's ATE as its RMSE.
#[test]
fn evo_reads_the_same_positions_and_its_ape_rmse_is_the_ate() {
    let bin = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.tools/evo/bin");
    let (python, evo_ape) = (bin.join("python"), bin.join("evo_ape"));
    if !evo_ape.is_file() || !python.is_file() {
        println!("skipped: {} is absent (`make setup` installs evo)", evo_ape.display());
        return;
    }
    let (_, p, e) = evaluated();
    let curves = e.curves.as_ref().expect("curves");
    let tmp = tempfile::tempdir().expect("tmp");
    write_files(&e, &p, tmp.path());
    let gt = tmp.path().join(tum::GROUND_TRUTH_FILE);

    // evo's reader: positions and timestamps printed with repr (shortest round-trip).
    let est = tmp.path().join(tum::combo_file_name(Variant::Raw, Variant::Raw));
    let script = "import sys\nfrom evo.tools import file_interface as f\nfor path in sys.argv[1:]:\n    t = f.read_tum_trajectory_file(path)\n    for s, p, q in zip(t.timestamps, t.positions_xyz, t.orientations_quat_wxyz):\n        print(repr(float(s)), *(repr(float(x)) for x in p), *(repr(float(x)) for x in q))\n    print('end')\n";
    let out = Command::new(&python).args(["-c", script]).arg(&gt).arg(&est).output().expect("evo's python runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let blocks: Vec<&str> = stdout.split("end\n").collect();
    assert_eq!(blocks.len(), 3, "two trajectories read");
    for (block, ours) in blocks.iter().zip([&curves.position_truth, &curves.position[&(Variant::Raw, Variant::Raw)]]) {
        let rows: Vec<Vec<f64>> = block.lines().map(|l| l.split(' ').map(|x| x.parse().expect("number")).collect()).collect();
        assert_eq!(rows.len(), ours.len());
        for (k, (row, p)) in rows.iter().zip(ours.iter()).enumerate() {
            assert_eq!(Vec3::new(row[1], row[2], row[3]), *p, "evo's position {k}");
            assert!(((row[4] * row[4] + row[5] * row[5] + row[6] * row[6] + row[7] * row[7]).sqrt() - 1.0).abs() < 1e-12);
        }
    }

    let end = tum::seconds_text(tum::ate_end_ns(curves, p.aligned.start_ns).expect("ATE span"));
    let combos = [
        (Variant::Raw, Variant::Raw),
        (Variant::Pb, Variant::Pb),
        (Variant::Pgt, Variant::Pgt),
        (Variant::Raw, Variant::Pgt),
        (Variant::Nn, Variant::Nn),
    ];
    for (acc, gyro) in combos.into_iter().filter(|c| curves.position.contains_key(c)) {
        let est = tmp.path().join(tum::combo_file_name(acc, gyro));
        let zip_path = tmp.path().join(format!("ape_{}_{}.zip", acc.key(), gyro.key()));
        let out = Command::new(&evo_ape)
            .arg("tum")
            .arg(&gt)
            .arg(&est)
            .args(["-r", "trans_part", "--t_end", &end, "--no_warnings", "--save_results"])
            .arg(&zip_path)
            .output()
            .expect("evo_ape runs");
        assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        let archive = std::fs::File::open(&zip_path).expect("results");
        let mut archive = zip::ZipArchive::new(archive).expect("a zip");
        let stats: serde_json::Value = serde_json::from_reader(archive.by_name("stats.json").expect("stats.json")).expect("JSON");
        let rmse = stats["rmse"].as_f64().expect("rmse");
        let ate = *e.position.ate_60s.get(acc, gyro).expect("ATE");
        println!("{} {}/{}: evo_ape RMSE {rmse} m, driftlab ATE {ate} m", e.name, acc, gyro);
        assert!((rmse - ate).abs() <= 1e-9 * ate.max(1e-6), "{acc}/{gyro}: evo {rmse} vs driftlab {ate}");
    }
}

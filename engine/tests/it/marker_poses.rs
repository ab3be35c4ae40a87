//! Marker poses (`vicon0/`, `mocap0/`): `T_BS` from the folder's `sensor.yaml` takes them to the
//! IMU frame, lever arm included, and pose-only PGT is smoothed so that motion-capture noise
//! does not swamp it. Checked on a synthetic flight against its exact full state.

use std::path::Path;

use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{self, GroundTruthKind, LoadOptions};
use driftlab_engine::{Prepared, Sequence, Vec3};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A marker mounted like EuRoC's Vicon marker: turned about 110° and 14 cm from the IMU.
fn body_from_marker() -> Isometry3<f64> {
    let rotation = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::new(0.2, 1.0, -0.1)), 1.92);
    Isometry3::from_parts(Translation3::new(0.069, -0.028, -0.124), rotation)
}

fn flight() -> Sequence {
    generate(&SyntheticConfig { duration_s: 30.0, ..SyntheticConfig::adis16448(21) })
}

/// EuRoC's `sensor.yaml` layout for `T_BS`.
fn sensor_yaml(t: &Isometry3<f64>) -> String {
    let m = t.to_homogeneous();
    let rows: Vec<String> = (0..4).map(|r| (0..4).map(|c| format!("{:.17e}", m[(r, c)])).collect::<Vec<_>>().join(", ")).collect();
    format!("%YAML:1.0\nsensor_type: visual-inertial\n\nT_BS:\n  cols: 4\n  rows: 4\n  data: [{}]\n", rows.join(",\n         "))
}

/// Noise added to each pose: position per axis (m), rotation per axis (rad), seed.
type PoseNoise = Option<(f64, f64, u64)>;

/// `flight` as a sequence folder whose only ground truth is marker poses in `mav0/vicon0/`
/// (world_from_marker = world_from_imu · T_BS), with `sensor.yaml` holding `T_BS` if `yaml`.
fn write_markers(flight: &Sequence, dir: &Path, t_bs: &Isometry3<f64>, yaml: bool, noise: PoseNoise) {
    dataset::write_euroc(flight, dir).expect("writes");
    std::fs::remove_file(dir.join("mav0/state_groundtruth_estimate0/data.csv")).expect("rm");
    let gt = flight.ground_truth.as_ref().expect("ground truth");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(noise.map_or(0, |n| n.2));
    let mut draw = |sigma: f64| {
        let d = Normal::new(0.0, sigma.max(f64::MIN_POSITIVE)).expect("normal");
        Vec3::new(d.sample(&mut rng), d.sample(&mut rng), d.sample(&mut rng))
    };
    let mut csv = String::from("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n");
    for i in 0..gt.timestamp_ns.len() {
        let world_from_imu = Isometry3::from_parts(Translation3::from(gt.position_in_world[i]), gt.world_from_imu[i]);
        let mut marker = world_from_imu * t_bs;
        if let Some((sp, sr, _)) = noise {
            marker.translation.vector += draw(sp);
            marker.rotation *= UnitQuaternion::from_scaled_axis(draw(sr));
        }
        let (p, q) = (marker.translation.vector, marker.rotation);
        csv.push_str(&format!("{},{},{},{},{},{},{},{}\n", gt.timestamp_ns[i], p.x, p.y, p.z, q.w, q.i, q.j, q.k));
    }
    std::fs::create_dir_all(dir.join("mav0/vicon0")).expect("mkdir");
    std::fs::write(dir.join("mav0/vicon0/data.csv"), csv).expect("write");
    if yaml {
        std::fs::write(dir.join("mav0/vicon0/sensor.yaml"), sensor_yaml(t_bs)).expect("write");
    }
}

/// The same flight's IMU poses, no marker: a TUM file in the state folder.
fn write_imu_poses(flight: &Sequence, dir: &Path) {
    dataset::write_euroc(flight, dir).expect("writes");
    let state = dir.join("mav0/state_groundtruth_estimate0");
    std::fs::remove_file(state.join("data.csv")).expect("rm");
    let gt = flight.ground_truth.as_ref().expect("ground truth");
    let tum: String = (0..gt.timestamp_ns.len())
        .map(|i| {
            let (p, q, t) = (gt.position_in_world[i], gt.world_from_imu[i], gt.timestamp_ns[i]);
            format!("{}.{:09} {} {} {} {} {} {} {}\n", t / 1_000_000_000, t % 1_000_000_000, p.x, p.y, p.z, q.i, q.j, q.k, q.w)
        })
        .collect();
    std::fs::write(state.join("poses.txt"), tum).expect("write");
}

fn load(dir: &Path, options: &LoadOptions) -> Sequence {
    dataset::load_sequence(dir, options).expect("loads")
}

/// Per-axis RMS of `a − b` away from the ends, where the local fits are one-sided.
fn rms_diff(a: &[Vec3], b: &[Vec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    let skip = 200; // 1 s at 200 Hz
    let d: Vec<f64> = a[skip..a.len() - skip]
        .iter()
        .zip(&b[skip..b.len() - skip])
        .flat_map(|(a, b)| (a - b).iter().copied().collect::<Vec<_>>())
        .collect();
    (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt()
}

fn mean_error(p: &Prepared) -> Vec3 {
    p.gyro.raw.iter().zip(p.pgt(driftlab_engine::Sensor::Gyro).expect("PGT")).map(|(r, t)| r - t).sum::<Vec3>() / p.gyro.raw.len() as f64
}

#[test]
fn marker_poses_with_t_bs_give_the_imu_frame_pgt() {
    let tmp = tempfile::tempdir().expect("tmp");
    let flight = flight();
    let full = Prepared::new(&flight).expect("aligns");
    let t_bs = body_from_marker();

    let markers_dir = tmp.path().join("markers");
    write_markers(&flight, &markers_dir, &t_bs, true, None);
    let markers = load(&markers_dir, &LoadOptions::default());
    assert_eq!(markers.ground_truth.as_ref().expect("ground truth").kind, GroundTruthKind::PoseOnly);
    assert!(
        markers.ground_truth.as_ref().expect("ground truth").source.ends_with("vicon0/data.csv"),
        "{}",
        markers.ground_truth.as_ref().expect("ground truth").source
    );
    let said = markers.warnings.iter().find(|w| w.message.contains("T_BS")).expect("T_BS said");
    assert!(said.message.contains("110.01°") && said.message.contains("lever arm 0.145 m"), "{said}");
    let from_markers = Prepared::new(&markers).expect("aligns");

    // Exactly the IMU poses' PGT: the transform is right, lever arm included.
    let imu_dir = tmp.path().join("imu_poses");
    write_imu_poses(&flight, &imu_dir);
    let from_imu_poses = Prepared::new(&load(&imu_dir, &LoadOptions::default())).expect("aligns");
    let gyro_vs_imu = rms_diff(
        from_markers.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"),
        from_imu_poses.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"),
    );
    let acc_vs_imu = rms_diff(
        from_markers.pgt(driftlab_engine::Sensor::Acc).expect("PGT"),
        from_imu_poses.pgt(driftlab_engine::Sensor::Acc).expect("PGT"),
    );
    assert!(gyro_vs_imu < 1e-9 && acc_vs_imu < 1e-9, "marker vs IMU poses: {gyro_vs_imu} rad/s, {acc_vs_imu} m/s²");

    // And the full state's PGT: noise-free poses are not smoothed, so the angular rate is exact;
    // acceleration differs by what the velocity's smoothing differentiator costs.
    let said = markers.warnings.iter().find(|w| w.message.contains("pose-only")).expect("said");
    assert!(said.message.contains("orientation not smoothed"), "{said}");
    let gyro_vs_full =
        rms_diff(from_markers.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"), full.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"));
    let acc_vs_full =
        rms_diff(from_markers.pgt(driftlab_engine::Sensor::Acc).expect("PGT"), full.pgt(driftlab_engine::Sensor::Acc).expect("PGT"));
    eprintln!("noise-free marker poses vs full state: PGT angular rate {gyro_vs_full:.2e} rad/s, acceleration {acc_vs_full:.2e} m/s² RMS per axis");
    assert!(gyro_vs_full < 1e-9 && acc_vs_full < 0.01, "marker vs full: {gyro_vs_full} rad/s, {acc_vs_full} m/s²");
    let bias_offset = (mean_error(&from_markers) - mean_error(&full)).abs().max();
    assert!(bias_offset < 2e-4, "RAW − PGT gyro mean off by {bias_offset} rad/s");

    // Without sensor.yaml: identity assumed and said, and PGT is the marker's, in its axes.
    let bare_dir = tmp.path().join("bare");
    write_markers(&flight, &bare_dir, &t_bs, false, None);
    let bare = load(&bare_dir, &LoadOptions::default());
    let said = bare.warnings.iter().find(|w| w.message.contains("identity assumed")).expect("identity said");
    assert!(said.path.ends_with("vicon0/sensor.yaml"), "{said}");
    let wrong = rms_diff(
        Prepared::new(&bare).expect("aligns").pgt(driftlab_engine::Sensor::Gyro).expect("PGT"),
        full.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"),
    );
    assert!(wrong > 0.1, "the marker's axes differ from the IMU's: {wrong} rad/s");
}

#[test]
fn pose_noise_leaves_little_pgt_noise() {
    let tmp = tempfile::tempdir().expect("tmp");
    let flight = flight();
    let t_bs = body_from_marker();
    let (clean_dir, noisy_dir) = (tmp.path().join("clean"), tmp.path().join("noisy"));
    write_markers(&flight, &clean_dir, &t_bs, true, None);
    write_markers(&flight, &noisy_dir, &t_bs, true, Some((1e-3, 0.1f64.to_radians(), 7)));

    // The noise: noisy PGT against the clean poses' PGT smoothed the same way (the loader leaves
    // clean poses unsmoothed; what smoothing costs clean motion is measured apart below).
    let noise = |options: &LoadOptions| -> (f64, f64, Sequence) {
        let mut clean = load(&clean_dir, options);
        let gt = clean.ground_truth.as_mut().expect("ground truth");
        gt.world_from_imu = dataset::smooth_orientation(&gt.timestamp_ns, &gt.world_from_imu, options.orientation_half_window_s);
        let clean = Prepared::new(&clean).expect("aligns");
        let noisy_seq = load(&noisy_dir, options);
        let noisy = Prepared::new(&noisy_seq).expect("aligns");
        (
            rms_diff(noisy.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"), clean.pgt(driftlab_engine::Sensor::Gyro).expect("PGT")),
            rms_diff(noisy.pgt(driftlab_engine::Sensor::Acc).expect("PGT"), clean.pgt(driftlab_engine::Sensor::Acc).expect("PGT")),
            noisy_seq,
        )
    };
    let (gyro, acc, noisy) = noise(&LoadOptions::default());
    let (gyro_raw, _, _) = noise(&LoadOptions { orientation_half_window_s: 0.0, ..LoadOptions::default() });
    let full = Prepared::new(&flight).expect("aligns");
    let total = rms_diff(
        Prepared::new(&noisy).expect("aligns").pgt(driftlab_engine::Sensor::Gyro).expect("PGT"),
        full.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"),
    );
    eprintln!(
        "1 mm / 0.1° pose noise: PGT angular-rate noise {gyro:.4} rad/s smoothed, {gyro_raw:.3} rad/s unsmoothed; error against the exact PGT {total:.4} rad/s; PGT acceleration noise {acc:.3} m/s² (RMS per axis)"
    );
    assert!(noisy.warnings.iter().any(|w| w.message.contains("orientation smoothed (±0.2 s")), "{:?}", noisy.warnings);
    assert!(gyro <= 0.01, "PGT angular-rate noise {gyro} rad/s");
    // Smoothing costs the fastest wobble (up to 3.6 Hz, 0.3 rad/s) a few per cent: still within.
    assert!(total <= 0.01, "PGT angular-rate error {total} rad/s");
    assert!(gyro_raw > 0.3, "unsmoothed, 0.1° at 200 Hz is about 0.5 rad/s: {gyro_raw}");
    assert!(acc < 0.2, "PGT acceleration noise {acc} m/s²");

    // The floor the loader states matches what the noise became.
    let said = noisy.warnings.iter().find(|w| w.message.contains("noise floor")).expect("noise floor said");
    let number_before = |unit: &str| -> f64 {
        let before = said.message.split(unit).next().expect("unit");
        before.rsplit(' ').next().and_then(|n| n.parse().ok()).unwrap_or_else(|| panic!("no number before {unit}: {said}"))
    };
    let (stated_gyro, stated_acc) = (number_before(" rad/s in PGT"), number_before(" m/s² in PGT"));
    assert!((stated_gyro / gyro - 1.0).abs() < 0.3, "stated {stated_gyro} rad/s, measured {gyro}: {said}");
    assert!((stated_acc / acc - 1.0).abs() < 0.3, "stated {stated_acc} m/s², measured {acc}: {said}");
}

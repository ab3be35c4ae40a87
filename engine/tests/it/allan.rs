//! The Allan deviation (issue 11) against oracles: synthetic flights of known noise density and
//! bias random walk, the textbook O(n·m) definition, the nominal coverage of its interval, and
//! allantools (the reference the IEEE 1139 community uses) where `make` installed it.

use driftlab_engine::allan::{self, allan_deviation, cluster_sizes, of_prepared, AllanCurve, AllanSignal};
use driftlab_engine::dataset::synthetic::{generate, SensorErrors, SyntheticConfig};
use driftlab_engine::{Prepared, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A flight of the simulated ADIS16448 without scale or misalignment error: its PB error is
/// white noise alone, its RAW error white noise plus the bias walk.
fn flight(seed: u64, duration_s: f64, motion: f64) -> SyntheticConfig {
    let base = SyntheticConfig::adis16448(seed);
    let clean = |e: SensorErrors| SensorErrors { scale: [0.0; 3], misalignment: [[0.0; 3]; 3], ..e };
    SyntheticConfig { duration_s, motion, gyro: clean(base.gyro), acc: clean(base.acc), ..base }
}

fn within(value: f64, truth: f64, tolerance: f64) -> bool {
    (value / truth - 1.0).abs() <= tolerance
}

#[test]
fn a_still_hour_recovers_noise_density_and_random_walk() {
    let config = flight(21, 3600.0, 0.0);
    let seq = generate(&config);
    let prepared = Prepared::new(&seq).expect("aligns");
    let report = of_prepared(&prepared, AllanSignal::Error);
    assert!(report.gaps.is_empty(), "{:?}", report.gaps);
    assert!(report.gyro.nn.is_none() && report.gyro.missing.contains_key(&driftlab_engine::Variant::Nn));
    for (name, curves, errors) in [("gyro", &report.gyro, config.gyro), ("acc", &report.acc, config.acc)] {
        let raw = curves.raw.as_ref().expect("RAW");
        assert!((raw.tau_s[0] - 0.005).abs() < 1e-12 && *raw.tau_s.last().expect("τ") <= 360.0 + 1e-9, "{name} τ grid");
        let fit = &raw.fit;
        for axis in 0..3 {
            let (n, k) = (fit.noise_density[axis], fit.random_walk[axis]);
            println!(
                "{name}[{axis}]: N {n:.4e} (true {:.4e}), K {k:.4e} (true {:.4e}), joint N {:.4e} K {:.4e}",
                errors.noise_density, errors.bias_random_walk, fit.joint.noise_density[axis], fit.joint.random_walk[axis]
            );
            assert!(within(n, errors.noise_density, 0.05), "{name}[{axis}] N {n:e} vs {:e}", errors.noise_density);
            assert!(within(k, errors.bias_random_walk, 0.25), "{name}[{axis}] K {k:e} vs {:e}", errors.bias_random_walk);
            assert!(within(fit.joint.noise_density[axis], errors.noise_density, 0.05), "{name}[{axis}] joint N");
            assert!(within(fit.joint.random_walk[axis], errors.bias_random_walk, 0.25), "{name}[{axis}] joint K");
        }
        // PB removes the true bias: no random walk left, the same white noise.
        let pb = &curves.pb.as_ref().expect("PB").fit;
        for axis in 0..3 {
            assert!(pb.random_walk[axis] < 0.5 * errors.bias_random_walk, "{name}[{axis}] PB K {:e}", pb.random_walk[axis]);
            assert!(within(pb.noise_density[axis], errors.noise_density, 0.05), "{name}[{axis}] PB N");
        }
        // The interval brackets the estimate and widens with τ.
        for i in 0..raw.tau_s.len() {
            for axis in 0..3 {
                assert!(raw.adev_lo[i][axis] < raw.adev[i][axis] && raw.adev[i][axis] < raw.adev_hi[i][axis], "{name} τ {}", raw.tau_s[i]);
            }
        }
        let width = |i: usize| raw.adev_hi[i][0] / raw.adev_lo[i][0];
        let (short, long) = (width(0), width(raw.tau_s.len() - 1));
        assert!(short < 1.01 && long > 1.2, "{name}: interval ratio hi/lo {short} at τ = 5 ms, {long} at 360 s");
    }
    let yaml = seq.imu_noise.as_ref().expect("the synthetic unit's datasheet");
    assert_eq!(yaml.gyroscope_noise_density, Some(config.gyro.noise_density));
    assert_eq!(yaml.accelerometer_random_walk, Some(config.acc.bias_random_walk));
}

#[test]
fn a_moving_flight_gives_the_same_noise_density_from_its_pb_error() {
    let config = flight(22, 300.0, 1.0);
    let prepared = Prepared::new(&generate(&config)).expect("aligns");
    let report = of_prepared(&prepared, AllanSignal::Error);
    for (name, curves, errors) in [("gyro", &report.gyro, config.gyro), ("acc", &report.acc, config.acc)] {
        let fit = &curves.pb.as_ref().expect("PB").fit;
        for axis in 0..3 {
            let n = fit.noise_density[axis];
            assert!(within(n, errors.noise_density, 0.10), "{name}[{axis}] N {n:e} vs {:e}", errors.noise_density);
        }
    }
    // In flight the raw signal is the motion: its Allan deviation is nothing like the noise.
    let raw = of_prepared(&prepared, AllanSignal::Raw);
    assert!(raw.gyro.nn.is_none() && raw.gyro.pb.is_none());
    assert!(raw.gyro.missing.values().all(|why| why.contains("RAW only")), "{:?}", raw.gyro.missing);
    let motion = raw.gyro.raw.as_ref().expect("RAW").fit.noise_density[0];
    assert!(motion > 10.0 * config.gyro.noise_density, "RAW in flight {motion:e}");
}

/// The textbook overlapping Allan deviation: averages of every window of m samples, recomputed.
fn naive_adev(y: &[f64], m: usize) -> f64 {
    let means: Vec<f64> = (0..=y.len() - m).map(|k| y[k..k + m].iter().sum::<f64>() / m as f64).collect();
    let terms = y.len() + 1 - 2 * m;
    let sum: f64 = (0..terms).map(|k| (means[k + m] - means[k]).powi(2)).sum();
    (sum / (2.0 * terms as f64)).sqrt()
}

fn white_noise(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vec3> {
    (0..n).map(|_| Vec3::new(StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng))).collect()
}

#[test]
fn prefix_sums_match_the_naive_definition() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for n in [20, 57, 600, 1500] {
        // Offsets, a drift and noise: what an accelerometer's raw signal looks like.
        let samples: Vec<Vec3> = white_noise(&mut rng, n)
            .iter()
            .enumerate()
            .map(|(k, w)| Vec3::new(9.81, -3.0, 0.1) + w * 0.02 + Vec3::new(1e-4, -2e-4, 0.0) * k as f64)
            .collect();
        let curve = allan_deviation(&samples, 0.005);
        let sizes = cluster_sizes(n);
        assert_eq!(curve.tau_s.len(), sizes.len());
        assert_eq!(sizes[0], 1);
        assert!(*sizes.last().expect("m") <= n / 10 && sizes.windows(2).all(|w| w[0] < w[1]));
        for (i, &m) in sizes.iter().enumerate() {
            assert!((curve.tau_s[i] - m as f64 * 0.005).abs() < 1e-15);
            for axis in 0..3 {
                let y: Vec<f64> = samples.iter().map(|s| s[axis]).collect();
                let want = naive_adev(&y, m);
                let got = curve.adev[i][axis];
                assert!(((got - want) / want).abs() < 1e-12, "n {n} m {m} axis {axis}: {got:e} vs {want:e}");
            }
        }
    }
    // About ten per decade.
    let sizes = cluster_sizes(720_000);
    assert!((45..=50).contains(&sizes.len()), "{} sizes", sizes.len());
    assert!(cluster_sizes(19).len() <= 1 && allan_deviation(&[Vec3::zeros(); 19], 0.005).tau_s.is_empty());
}

#[test]
fn the_interval_covers_the_truth_at_its_nominal_rate() {
    let (repeats, n) = (200, 4000);
    let checked = [1usize, 10, 50];
    let mut covered = [0usize; 3];
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..repeats {
        let curve: AllanCurve = allan_deviation(&white_noise(&mut rng, n), 0.01);
        let sizes = cluster_sizes(n);
        for (c, &m) in checked.iter().enumerate() {
            let i = sizes.iter().position(|&s| s == m).expect("on the grid");
            // White noise of unit variance: σ(m) = 1/√m exactly; one axis per repeat.
            let truth = 1.0 / (m as f64).sqrt();
            covered[c] += usize::from(curve.adev_lo[i][0] <= truth && truth <= curve.adev_hi[i][0]);
        }
    }
    let p = allan::CONFIDENCE;
    let se = (p * (1.0 - p) / repeats as f64).sqrt();
    for (c, &m) in checked.iter().enumerate() {
        let rate = covered[c] as f64 / repeats as f64;
        println!("m = {m}: coverage {rate:.3} (nominal {p:.3}, SE {se:.3})");
        assert!((rate - p).abs() <= 3.0 * se, "m = {m}: coverage {rate:.3}, nominal {p:.3} ± {:.3}", 3.0 * se);
    }
}

#[test]
fn short_recordings_and_gaps_are_said() {
    let short = Prepared::new(&generate(&SyntheticConfig { duration_s: 0.05, ..SyntheticConfig::adis16448(1) })).expect("aligns");
    let report = of_prepared(&short, AllanSignal::Error);
    assert!(report.gyro.raw.is_none());
    assert!(report.gyro.missing[&driftlab_engine::Variant::Raw].contains("needs 20"), "{:?}", report.gyro.missing);

    let mut seq = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(2) });
    let imu = seq.imu.as_mut().expect("imu");
    for v in [&mut imu.gyro_rad_s, &mut imu.acc_m_s2] {
        v.drain(1000..1100);
    }
    imu.timestamp_ns.drain(1000..1100);
    let report = of_prepared(&Prepared::new(&seq).expect("aligns"), AllanSignal::Error);
    assert_eq!(report.gaps.len(), 1, "{:?}", report.gaps);
    assert!(
        report.gaps[0].starts_with("1 gap(s) over 2.5 × the median interval 0.005000 s (longest 0.505 s at t = 4.995 s)"),
        "{}",
        report.gaps[0]
    );
}

/// allantools' `oadev` on the same data, through the project's `.tools/allantools` (installed
/// by `make setup`); skipped with the reason where it is absent.
#[test]
fn agrees_with_allantools() {
    let python = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../.tools/allantools/bin/python");
    if !python.exists() {
        println!("skipped: {} is absent (`make setup` installs allantools)", python.display());
        return;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let samples = white_noise(&mut rng, 5000);
    let walk: Vec<f64> = samples
        .iter()
        .scan(0.0, |b, s| {
            *b += 0.01 * s.y;
            Some(s.x + *b)
        })
        .collect();
    let y: Vec<Vec3> = walk.iter().map(|&v| Vec3::new(v, 0.0, 0.0)).collect();
    let rate = 200.0;
    let curve = allan_deviation(&y, 1.0 / rate);
    let tmp = tempfile::tempdir().expect("tmp");
    let data = tmp.path().join("y.txt");
    std::fs::write(&data, walk.iter().map(|v| format!("{v:e}\n")).collect::<String>()).expect("write");
    let taus = curve.tau_s.iter().map(|t| format!("{t:e}")).collect::<Vec<_>>().join(",");
    let script = format!(
        "import numpy, allantools\ny = numpy.loadtxt('{}')\nt, d, e, n = allantools.oadev(y, rate={rate}, data_type='freq', taus=numpy.array([{taus}]))\nprint(' '.join(repr(float(x)) for x in t))\nprint(' '.join(repr(float(x)) for x in d))\n",
        data.display()
    );
    let out = std::process::Command::new(&python).arg("-c").arg(&script).output().expect("runs python");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let mut lines = text.lines().map(|l| l.split_whitespace().map(|v| v.parse::<f64>().expect("number")).collect::<Vec<_>>());
    let (their_tau, their_dev) = (lines.next().expect("taus"), lines.next().expect("devs"));
    assert_eq!(their_tau.len(), curve.tau_s.len(), "allantools kept every τ");
    for (i, (&t, &d)) in their_tau.iter().zip(&their_dev).enumerate() {
        assert!((t - curve.tau_s[i]).abs() < 1e-12, "τ {t} vs {}", curve.tau_s[i]);
        let ours = curve.adev[i][0];
        assert!(((ours - d) / d).abs() < 1e-9, "τ {t}: ours {ours:e}, allantools {d:e}");
    }
}

/// A still recording of two hours, from the IMU alone (no ground truth used): the raw signal's
/// fits recover the simulated white noise N (the −½ line) within 2 % and the random walk K (the
/// joint fit) within 15 % on every axis, for each seed. Over seeds 31–36 (36 axes), N was within
/// 0.3 %; K within 14.6 % by the joint fit and 18.5 % by the +½ line (whose spread, about 10 %
/// per axis for the gyroscope, is that of a two-hour record's few long clusters). Each axis and
/// seed is printed; `DRIFTLAB_ALLAN_SEEDS=1,2,…` runs others.
#[test]
fn a_still_two_hours_from_the_imu_alone_recovers_n_and_k() {
    use driftlab_engine::still::{still_spans, StillRule};
    let seeds: Vec<u64> = std::env::var("DRIFTLAB_ALLAN_SEEDS")
        .ok()
        .map_or_else(|| vec![31, 32, 33], |s| s.split(',').map(|x| x.trim().parse().expect("seed")).collect());
    let mut worst = [0.0f64; 4];
    for seed in seeds {
        let config = flight(seed, 7200.0, 0.0);
        let mut seq = generate(&config);
        seq.ground_truth = Err("left out: the IMU alone".into());
        let imu = seq.imu.as_ref().expect("imu");
        let spans = still_spans(imu, &StillRule::default());
        assert_eq!(spans.len(), 1, "seed {seed}: one still span, end to end: {spans:?}");
        let report = allan::of_raw(imu, spans[0].start..spans[0].end);
        for (k, (name, curves, errors)) in [("gyro", &report.gyro, config.gyro), ("acc", &report.acc, config.acc)].into_iter().enumerate() {
            let fit = &curves.raw.as_ref().expect("RAW").fit;
            for axis in 0..3 {
                let (n, kk) = (fit.noise_density[axis] / errors.noise_density - 1.0, fit.random_walk[axis] / errors.bias_random_walk - 1.0);
                let (jn, jk) = (
                    fit.joint.noise_density[axis] / errors.noise_density - 1.0,
                    fit.joint.random_walk[axis] / errors.bias_random_walk - 1.0,
                );
                println!(
                    "seed {seed} {name}[{axis}]: N {:+.2} %, K {:+.1} % (joint N {:+.2} %, K {:+.1} %)",
                    100.0 * n,
                    100.0 * kk,
                    100.0 * jn,
                    100.0 * jk
                );
                worst[2 * k] = worst[2 * k].max(n.abs());
                worst[2 * k + 1] = worst[2 * k + 1].max(jk.abs());
            }
        }
    }
    println!(
        "worst |error|: gyro N {:.2} %, joint K {:.1} %; acc N {:.2} %, joint K {:.1} %",
        100.0 * worst[0],
        100.0 * worst[1],
        100.0 * worst[2],
        100.0 * worst[3]
    );
    assert!(worst[0] <= 0.02 && worst[2] <= 0.02, "N within 2 %: {worst:?}");
    assert!(worst[1] <= 0.15 && worst[3] <= 0.15, "joint K within 15 %: {worst:?}");
}

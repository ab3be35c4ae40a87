//! `driftlab bench`: load and evaluation time and peak heap, on a recording and on synthetic
//! flights of growing length (to show linear growth). Figures are minima over repeats.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use driftlab_engine::dataset::{self, synthetic, LoadOptions};
use driftlab_engine::report::{evaluate, EvalOptions};
use driftlab_engine::{Prepared, Sequence};
use peak_alloc::PeakAlloc;

/// Minimum time of `repeat` runs of `f`, and the peak heap above the start over all of them, MiB.
fn measure<T>(heap: &PeakAlloc, repeat: usize, mut f: impl FnMut() -> Result<T>) -> Result<(Duration, f64, T)> {
    let base = heap.current_usage_as_mb();
    heap.reset_peak_usage();
    let mut best = Duration::MAX;
    let mut out = None;
    for _ in 0..repeat.max(1) {
        drop(out.take());
        let start = Instant::now();
        let value = f()?;
        best = best.min(start.elapsed());
        out = Some(value);
    }
    let peak = f64::from(heap.peak_usage_as_mb() - base);
    Ok((best, peak, out.context("no run")?))
}

fn full_evaluation(seq: &Sequence) -> Result<()> {
    let prepared = Prepared::new(seq)?;
    let e = evaluate(seq, &prepared, &EvalOptions::default());
    std::hint::black_box(e);
    Ok(())
}

pub fn run(heap: &PeakAlloc, dataset: Option<&Path>, minutes: f64, repeat: usize) -> Result<()> {
    println!("driftlab bench ({} threads available)", std::thread::available_parallelism().map_or(1, |n| n.get()));
    if let Some(path) = dataset {
        let imu = path.join("mav0/imu0/data.csv");
        let bytes = std::fs::read(&imu).with_context(|| format!("reading {}", imu.display()))?;
        let (t, _, rows) =
            measure(heap, repeat, || Ok(dataset::table::parse("imu", &bytes, 6, dataset::table::TimeUnit::Nanoseconds, &mut Vec::new())?))?;
        println!(
            "parse {}: {:.1} MB in {:.1} ms = {:.0} MB/s ({} rows)",
            imu.display(),
            bytes.len() as f64 / 1e6,
            ms(t),
            bytes.len() as f64 / 1e6 / t.as_secs_f64(),
            rows.len()
        );
        let (t, peak, seq) = measure(heap, repeat, || Ok(dataset::load_sequence(path, &LoadOptions::default())?))?;
        println!("load {}: {:.1} ms, peak heap {:.1} MiB", seq.name, ms(t), peak);
        let (t, peak, ()) = measure(heap, repeat, || full_evaluation(&seq))?;
        println!(
            "evaluate {} ({} samples, 16 combinations, 7 windows): {:.1} ms, peak heap {:.1} MiB",
            seq.name,
            seq.imu.as_ref().map_or(0, |i| i.timestamp_ns.len()),
            ms(t),
            peak
        );
        static_fits(heap, &seq, repeat)?;
        crate::figures::bench(path)?;
    }
    println!("{:>10} {:>10} {:>12} {:>12} {:>14} {:>12}", "minutes", "samples", "generate ms", "evaluate ms", "µs per sample", "peak MiB");
    let mut length = minutes / 8.0;
    while length <= minutes + 1e-9 {
        let config = synthetic::SyntheticConfig { duration_s: length * 60.0, ..synthetic::SyntheticConfig::adis16448(1) };
        let (tg, _, seq) = measure(heap, 1, || Ok(synthetic::generate(&config)))?;
        let (te, peak, ()) = measure(heap, repeat.min(2), || full_evaluation(&seq))?;
        let n = seq.imu.as_ref().map_or(0, |i| i.timestamp_ns.len());
        println!("{:>10.1} {:>10} {:>12.0} {:>12.0} {:>14.2} {:>12.1}", length, n, ms(tg), ms(te), te.as_secs_f64() * 1e6 / n as f64, peak);
        length *= 2.0;
    }
    allan(heap, repeat)?;
    fleet_merge(heap, repeat)
}

/// `n` one-recording summaries, `(path, summary)`, copies of one real evaluation's (a synthetic
/// flight of 20 s) with their names (`r00000` …), checksums and biases varied: a deterministic
/// spread of ±0.5 mrad/s and ±0.5 mm/s² (a fixed low-discrepancy sequence) on the provided bias
/// and RAW − PGT. `units` labels (`unit00` …) are dealt in turn (one: all `unit`); every
/// `outlier_every`-th recording (none at 0) has its gyroscope's x offset by 5 mrad/s, about 17
/// spreads. What `driftlab bench` merges and `driftlab bench --ui` shows in the Fleet view.
pub fn varied_summaries(n: usize, units: usize, outlier_every: usize) -> Result<Vec<(String, driftlab_engine::fleet::SummaryFile)>> {
    use driftlab_engine::fleet::SummaryFile;
    let seq = synthetic::generate(&synthetic::SyntheticConfig { duration_s: 20.0, ..synthetic::SyntheticConfig::adis16448(1) });
    let prepared = Prepared::new(&seq)?;
    let e = evaluate(&seq, &prepared, &EvalOptions::default());
    let one = SummaryFile::of(std::slice::from_ref(&seq), std::slice::from_ref(&e), Some("unit"));
    Ok((0..n)
        .map(|i| {
            let mut file = one.clone();
            let s = &mut file.sequences[0];
            s.name = format!("r{i:05}");
            s.checksums.ground_truth_sha256 = format!("{i:064x}");
            s.checksums.imu_sha256 = Some(format!("{i:064x}"));
            if units > 1 {
                s.unit.label = Some(format!("unit{:02}", i % units));
            }
            let shift = ((i as f64 * 0.618_033_988_75).fract() - 0.5) * 1e-3;
            let outlier = outlier_every > 0 && i % outlier_every == outlier_every / 2;
            for m in [&mut s.biases.provided, &mut s.biases.raw_error] {
                for (k, axes) in [&mut m.gyro, &mut m.acc].into_iter().enumerate() {
                    if let Some(axes) = axes {
                        axes.mean.iter_mut().for_each(|x| *x += shift);
                        if outlier && k == 0 {
                            axes.mean[0] += 5e-3;
                        }
                    }
                }
            }
            (format!("out/r{i:05}.json"), file)
        })
        .collect())
}

/// `driftlab merge` of 10 000 one-recording summaries against the goal of 1 s and 500 MB:
/// parsing every file, the test over the fleet (Holm over 60 000 cells) and writing its JSON.
/// The summaries are [`varied_summaries`].
fn fleet_merge(heap: &PeakAlloc, repeat: usize) -> Result<()> {
    use driftlab_engine::fleet::{merge, MergeRule, SummaryFile};
    const N: usize = 10_000;
    let files: Vec<(String, Vec<u8>)> =
        varied_summaries(N, 1, 0)?.into_iter().map(|(path, file)| Ok((path, serde_json::to_vec(&file)?))).collect::<Result<_>>()?;
    let bytes: usize = files.iter().map(|(_, b)| b.len()).sum();
    let (t, peak, out) = measure(heap, repeat, || {
        let parsed = files.iter().map(|(p, b)| Ok((p.clone(), SummaryFile::parse(p, b)?))).collect::<Result<Vec<_>>>()?;
        let fleet = merge(&parsed, &MergeRule::default())?;
        Ok(serde_json::to_vec(&fleet)?.len())
    })?;
    println!(
        "merge: {N} summaries ({:.1} MB) parsed, tested and written ({:.1} MB of JSON): {:.0} ms (goal < 1000 ms), peak heap {:.1} MiB (goal < 500 MB)",
        bytes as f64 / 1e6,
        out as f64 / 1e6,
        ms(t),
        peak
    );
    Ok(())
}

/// Fitting the static calibrators (bias and affine, both sensors) on the whole recording,
/// preparing it included, against the goal of 50 ms for V1_02_medium's 40 s: the fit is one pass
/// of centred moments over the samples, so its floor is reading 2 × 6 doubles per sample.
fn static_fits(heap: &PeakAlloc, seq: &Sequence, repeat: usize) -> Result<()> {
    use driftlab_engine::calib::static_fit::{self, StaticKind};
    let (t_prepare, _, _) = measure(heap, repeat, || Ok(Prepared::new(seq)?))?;
    for kind in [StaticKind::Bias, StaticKind::Affine] {
        for sensor in driftlab_engine::Sensor::ALL {
            if let Err(e) = static_fit::train(kind, sensor, std::slice::from_ref(seq), &[], 1e9) {
                println!("fit {} {} on {}: {e}", kind.key(), sensor.key(), seq.name);
                continue;
            }
            let (t, peak, meta) = measure(heap, repeat, || Ok(static_fit::train(kind, sensor, std::slice::from_ref(seq), &[], 1e9)?))?;
            println!(
                "fit {} {} on {} ({} samples): {:.1} ms, of which preparing the sequence {:.1} ms; peak heap {:.1} MiB",
                kind.key(),
                sensor.key(),
                seq.name,
                meta.fit.samples,
                ms(t),
                ms(t_prepare),
                peak
            );
        }
    }
    Ok(())
}

/// The Allan deviation of a 1-hour flight (issue 11's benchmark): every τ of 3 variants × 6
/// axes against the goal of 1 s, and the prefix sums against the direct O(n·m) definition on
/// the same axes and short τ, both on one thread.
fn allan(heap: &PeakAlloc, repeat: usize) -> Result<()> {
    use driftlab_engine::allan::{self, AllanSignal};
    use driftlab_engine::{Sensor, Variant};
    let seq = synthetic::generate(&synthetic::SyntheticConfig { duration_s: 3600.0, ..synthetic::SyntheticConfig::adis16448(1) });
    let mut prepared = Prepared::new(&seq)?;
    // NN's place filled with PB's values: the work of three variants, no calibrator timed.
    for sensor in Sensor::ALL {
        let pb = prepared.signal(sensor, Variant::Pb).context("PB")?.to_vec();
        prepared.set_nn(sensor, pb)?;
    }
    let (t, peak, report) = measure(heap, repeat, || Ok(allan::of_prepared(&prepared, AllanSignal::Error)))?;
    let curve = report.gyro.raw.as_ref().context("RAW curve")?;
    let n = prepared.gyro.raw.len();
    println!(
        "allan: 1-hour flight, {n} samples × 3 variants × 6 axes × {} τ (fits and intervals included): {:.0} ms (goal < 1000 ms), peak heap {:.1} MiB",
        curve.tau_s.len(),
        ms(t),
        peak
    );
    let axes: Vec<Vec<f64>> = Sensor::ALL
        .iter()
        .flat_map(|&s| Variant::MEASURED.map(move |v| (s, v)))
        .filter_map(|(s, v)| Some((prepared.signal(s, v)?, prepared.signal(s, Variant::Pgt)?)))
        .flat_map(|(x, pgt)| (0..3).map(move |axis| x.iter().zip(pgt).map(|(x, t)| x[axis] - t[axis]).collect::<Vec<f64>>()))
        .collect();
    let short: Vec<usize> = allan::cluster_sizes(n).into_iter().filter(|&m| m <= 32).collect();
    let (naive, _, slow) = measure(heap, 1, || {
        Ok(axes.iter().map(|y| short.iter().map(|&m| allan::direct_adev(y, m)).collect::<Vec<_>>()).collect::<Vec<_>>())
    })?;
    let (fast, _, quick) = measure(heap, repeat, || Ok(axes.iter().map(|y| allan::overlapping_adev(y, &short)).collect::<Vec<_>>()))?;
    let worst = slow.iter().flatten().zip(quick.iter().flatten()).map(|(a, b)| ((a - b) / a).abs()).fold(0.0, f64::max);
    println!(
        "allan baseline, one thread, {} axes × {} τ (m ≤ 32): direct O(n·m) {:.0} ms, prefix sums {:.1} ms = {:.0}× faster (largest relative difference {worst:.1e})",
        axes.len(),
        short.len(),
        ms(naive),
        ms(fast),
        naive.as_secs_f64() / fast.as_secs_f64()
    );
    // The direct method's cost grows with m: its measured rate per unit of m, over every τ.
    let every: usize = allan::cluster_sizes(n).iter().sum();
    let per_m = naive.as_secs_f64() / short.iter().sum::<usize>() as f64;
    println!(
        "allan baseline over every τ (Σm = {every}): direct O(n·m) ≈ {:.0} s extrapolated from its rate per unit of m, {:.0}× the prefix sums' whole job",
        per_m * every as f64,
        per_m * every as f64 / t.as_secs_f64()
    );
    Ok(())
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// `driftlab bench --process`: whole processes as a user starts them, `driftlab --version` and
/// `driftlab eval` (bundled NN, report discarded), this binary and `against` taking turns so
/// that both see the same machine; minimum and median of `runs`, and their ratios.
pub fn processes(against: Option<&Path>, dataset: Option<&Path>, sequence: Option<&str>, runs: usize) -> Result<()> {
    let this = std::env::current_exe().context("this binary's path")?;
    let mut commands: Vec<(String, Vec<String>)> = vec![("--version".into(), vec!["--version".into()])];
    if let Some(d) = dataset {
        let d = d.display().to_string();
        match sequence {
            Some(name) => commands.push((
                format!("eval --dataset {d} --sequence {name}"),
                vec!["eval".into(), "--dataset".into(), d, "--sequence".into(), name.into()],
            )),
            None => commands.push((format!("eval --dataset {d}"), vec!["eval".into(), "--dataset".into(), d])),
        }
    }
    let binaries: Vec<&Path> = std::iter::once(this.as_path()).chain(against).collect();
    println!("whole processes, {runs} runs each, taking turns (min / median):");
    for (label, args) in &commands {
        let mut times = vec![Vec::new(); binaries.len()];
        for _ in 0..runs.max(1) {
            for (bin, t) in binaries.iter().zip(&mut times) {
                let start = Instant::now();
                let out = std::process::Command::new(bin).args(args).output().with_context(|| format!("running {}", bin.display()))?;
                t.push(start.elapsed().as_secs_f64());
                anyhow::ensure!(out.status.success(), "{} {label} failed: {}", bin.display(), String::from_utf8_lossy(&out.stderr));
            }
        }
        let stats = |t: &mut Vec<f64>| {
            t.sort_by(f64::total_cmp);
            (t[0], t[t.len() / 2])
        };
        let (min, median) = stats(&mut times[0]);
        print!("  driftlab {label}: this build {:.1} / {:.1} ms", min * 1e3, median * 1e3);
        if let Some(other) = times.get_mut(1) {
            let (omin, omedian) = stats(other);
            print!(
                "; {} {:.1} / {:.1} ms; this build takes {:.3}× its time (median)",
                binaries[1].display(),
                omin * 1e3,
                omedian * 1e3,
                median / omedian
            );
        }
        println!();
    }
    Ok(())
}

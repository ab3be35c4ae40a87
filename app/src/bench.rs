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
    Ok(())
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

//! Records one sequence to a `.rrd`, a synthetic ADIS16448 flight of any length or a EuRoC
//! folder, and prints the time, the file's size and the peak memory of each phase: how
//! recording scales with flight length.
//!
//! `cargo run --release -p driftlab-engine --features rerun --example record_flight -- [MINUTES | EUROC_FOLDER] [OUT.rrd]`

use std::time::Instant;

use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::progress::Silent;
use driftlab_engine::record::{RecordOptions, Recorder};
use driftlab_engine::report::evaluate;
use driftlab_engine::{EvalOptions, Prepared};

/// Peak resident memory of this process so far, MiB (Linux; `None` elsewhere).
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kib: f64 = status.lines().find_map(|l| l.strip_prefix("VmHWM:"))?.trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib / 1024.0)
}

fn mib(x: Option<f64>) -> String {
    x.map_or("n/a".to_string(), |m| format!("{m:.0} MiB"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "60".to_string());
    let out = args.next().unwrap_or_else(|| "flight.rrd".to_string());

    let start = Instant::now();
    let seq = if std::path::Path::new(&what).is_dir() {
        driftlab_engine::dataset::load_sequence(what.as_ref(), &Default::default())?
    } else {
        let minutes: f64 = what.parse().map_err(|e| format!("{what}: neither a folder nor minutes ({e})"))?;
        synthetic::generate(&SyntheticConfig { duration_s: minutes * 60.0, ..SyntheticConfig::adis16448(1) })
    };
    let prepared = Prepared::new(&seq)?;
    let evaluation = evaluate(&seq, &prepared, &EvalOptions { curves: true, densities: false });
    let curves = evaluation.curves.as_ref().ok_or("no curves")?;
    let n = prepared.aligned.len();
    println!(
        "load, prepare, evaluate {} ({:.1} min, {n} samples): {:.1} s, peak RSS {}",
        seq.name,
        prepared.aligned.duration_s() / 60.0,
        start.elapsed().as_secs_f64(),
        mib(peak_rss_mib())
    );

    let start = Instant::now();
    let mut recorder = Recorder::create(out.as_ref(), &seq.name, RecordOptions::default())?;
    recorder.add(&seq.name, &prepared, curves, &Silent)?;
    let summary = recorder.finish()?;
    println!(
        "record {}: {:.1} s, {:.1} MB ({:.0} bytes per sample), peak RSS {}",
        summary.path.display(),
        start.elapsed().as_secs_f64(),
        summary.bytes as f64 / 1e6,
        summary.bytes as f64 / n as f64,
        mib(peak_rss_mib())
    );
    Ok(())
}

//! `driftlab record`: writes a Rerun recording (`.rrd`) of the chosen sequences for time
//! scrubbing, and optionally opens it in the viewer.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Parser;
use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::files::format_bytes;
use driftlab_engine::record::{self, RecordOptions};

use crate::args::{load_sources, Bar, Sources};
use driftlab_gui::platform::rerun_launch::{self, Viewer};

/// The arguments of `driftlab record`.
#[derive(clap::Args)]
pub struct RecordArgs {
    #[command(flatten)]
    sources: Sources,
    /// Add one synthetic ADIS16448 flight of this many minutes (`synthetic_long`).
    #[arg(long, value_name = "MINUTES")]
    flight_minutes: Option<f64>,
    /// Write the recording here (a .rrd file).
    #[arg(long)]
    pub out: PathBuf,
    /// Rate of the 3D trajectories and the drift curves, Hz (signals keep the IMU rate).
    #[arg(long, default_value_t = 20.0)]
    pub display_rate: f64,
    /// Open the recording in the Rerun viewer once written.
    #[arg(long)]
    pub open: bool,
    #[command(flatten)]
    pub nn: crate::args::NnArgs,
}

/// `driftlab record` on its own, for callers that hold the words of a command line.
#[derive(Parser)]
#[command(name = "driftlab record")]
struct Standalone {
    #[command(flatten)]
    args: RecordArgs,
}

impl RecordArgs {
    /// Parses the arguments of `driftlab record` (`argv[0]` is the program name).
    pub fn try_parse_from<I, T>(argv: I) -> Result<RecordArgs, clap::Error>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        Standalone::try_parse_from(argv).map(|s| s.args)
    }
}

/// Memory a recording of a synthetic flight takes per sample, bytes: a 60-minute flight
/// (720,000 samples) peaks at 1.2 GB (the signals, their variants, the 16 integrated
/// trajectories and the drift curves, all held while they are written).
const RECORD_BYTES_PER_SAMPLE: u64 = 1700;

/// The memory this machine has available (Linux's `MemAvailable`), bytes; `None` where unknown.
fn available_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = meminfo.lines().find_map(|l| l.strip_prefix("MemAvailable:"))?.trim().trim_end_matches("kB").trim().parse().ok()?;
    kib.checked_mul(1024)
}

/// Loads, evaluates and records what `args` name; returns what was written.
pub fn run(args: &RecordArgs) -> Result<record::RecordingSummary> {
    if !(args.display_rate.is_finite() && args.display_rate > 0.0) {
        bail!("--display-rate must be a positive number of Hz, not {}", args.display_rate);
    }
    crate::args::refuse_onto_inputs(&[("--out", Some(&args.out))], &[args.sources.inputs(), args.nn.inputs()].concat())?;
    let long_flight = match args.flight_minutes {
        Some(minutes) => {
            if !(minutes.is_finite() && minutes > 0.0) {
                bail!("--flight-minutes must be positive, not {minutes}");
            }
            let config =
                SyntheticConfig { name: "synthetic_long".to_string(), duration_s: minutes * 60.0, ..SyntheticConfig::adis16448(1) };
            config.check().map_err(|why| anyhow::anyhow!("--flight-minutes {minutes}: {why}"))?;
            let samples = config.samples().unwrap_or(u64::MAX);
            let needed = samples.saturating_mul(RECORD_BYTES_PER_SAMPLE);
            if let Some(available) = available_memory().filter(|&a| needed > a) {
                bail!(
                    "--flight-minutes {minutes}: recording its {samples} samples takes about {} (about {RECORD_BYTES_PER_SAMPLE} bytes each), more than the {} this machine has available",
                    format_bytes(needed),
                    format_bytes(available)
                );
            }
            Some(config)
        }
        None => None,
    };
    let mut sequences = if args.flight_minutes.is_some() && args.sources.dataset.is_none() && !args.sources.synthetic {
        Vec::new()
    } else {
        load_sources(&args.sources)?
    };
    if let Some(config) = &long_flight {
        sequences.push(synthetic::generate(config));
    }
    let options = RecordOptions { display_rate_hz: args.display_rate, ..RecordOptions::default() };
    let bar = Bar::new("recording");
    let sets = crate::args::calibrator_sets(&args.nn)?;
    // The calibrators' warnings said; their failure is record_sequences' error.
    let mut warn = |e: &driftlab_engine::pipeline::Evaluated| crate::args::warn(&e.sequence.name, &e.calibrators);
    let (summary, skipped) = record::record_sequences(&args.out, sequences, options, &sets, &bar, &mut warn)?;
    drop(bar);
    for (name, why) in &skipped {
        eprintln!("skipped {name}: {why}");
    }
    if summary.sequences.is_empty() {
        bail!("nothing recorded: no sequence has IMU data");
    }
    for seq in &summary.sequences {
        let hidden: Vec<String> = seq
            .max_position_error_m
            .iter()
            .filter(|(key, _)| !seq.shown_in_3d.contains(key))
            .map(|(key, error)| format!("{key} ({error:.0} m)"))
            .collect();
        if !hidden.is_empty() {
            eprintln!("{}: left out of the 3D view, too far from the ground truth: {}", seq.name, hidden.join(", "));
        }
    }
    eprintln!("wrote {} ({} sequences, {:.1} MB)", summary.path.display(), summary.sequences.len(), summary.bytes as f64 / 1e6);
    Ok(summary)
}

/// `driftlab record`: [`run`], then the viewer where `--open` asks for it.
pub fn main(args: &RecordArgs) -> Result<()> {
    let summary = run(args)?;
    if args.open {
        let opened = rerun_launch::launch(summary, &Viewer::Find);
        eprintln!("{}", opened.message);
    }
    Ok(())
}

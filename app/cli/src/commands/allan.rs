//! `driftlab allan`: the Allan deviation of every signal's error (or of the raw signal), the
//! fitted noise parameters in continuous-time units, and a Kalibr-style `imu.yaml`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::files::write_atomic;
use driftlab_engine::pipeline;
use driftlab_engine::report::EvalOptions;
use driftlab_engine::still::{still_spans, StillRule};
use driftlab_engine::{allan, Sensor, Variant};

use crate::args::{calibrator_sets, checked, load_sources, output, refuse_onto_inputs, NnArgs, Sources};

#[derive(clap::Args)]
pub struct AllanArgs {
    #[command(flatten)]
    sources: Sources,
    /// Of what: each variant's error X − PGT (valid in flight; needs ground truth), or the raw
    /// signal (at rest only; needs no ground truth).
    #[arg(long, value_enum, default_value_t = SignalArg::Error)]
    signal: SignalArg,
    /// Which samples the raw signal's analysis reads: the longest still span (found from the IMU
    /// alone; `still_rule` in --json), or every sample.
    #[arg(long, value_enum, default_value_t = SpanArg::Still)]
    span: SpanArg,
    /// Write the curves and fits as JSON here (`-` for standard output).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a Kalibr-style imu.yaml of RAW's fit here (per axis and the worst axis); one sequence.
    #[arg(long)]
    yaml: Option<PathBuf>,
    /// Write one CSV per sequence, sensor and variant, and the fits per sensor, into this folder.
    #[arg(long)]
    csv: Option<PathBuf>,
    #[command(flatten)]
    nn: NnArgs,
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum SpanArg {
    /// The longest still span.
    Still,
    /// Every sample, still or not.
    All,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SignalArg {
    /// X − PGT of RAW, NN and PB.
    Error,
    /// The raw signal (RAW only).
    Raw,
}

/// One sequence's Allan analysis with what the outputs say about it.
struct AllanSequence {
    name: String,
    source: String,
    rate_hz: f64,
    samples: usize,
    /// Where the IMU lay still ([`driftlab_engine::still`]), from the IMU alone.
    still: Vec<driftlab_engine::still::StillSpan>,
    /// The samples analysed, s from the first IMU sample, and which they are.
    span: (f64, f64, &'static str),
    allan: allan::AllanReport,
}

const ALLAN_CONVENTION: &str = "continuous-time (Kalibr's convention, as imu0/sensor.yaml): noise_density N = discrete-time σ · √Δt, random_walk K = discrete bias step σ / √Δt";
const ALLAN_FIT: &str = "noise_density: the slope −½ line at τ = 1 s; random_walk (bias diffusion): the slope +½ line at τ = 3 s; bias_instability: the minimum / 0.664 (a flicker floor, not a random walk); joint: weighted least squares of σ²(τ) = N²/τ + (2 ln2/π) B² + K² τ/3";

/// Runs `driftlab allan`.
pub fn run(args: &AllanArgs) -> Result<()> {
    let signal = match args.signal {
        SignalArg::Error => allan::AllanSignal::Error,
        SignalArg::Raw => allan::AllanSignal::Raw,
    };
    let outputs = [("--json", args.json.as_deref()), ("--yaml", args.yaml.as_deref()), ("--csv", args.csv.as_deref())];
    refuse_onto_inputs(&outputs, &[args.sources.inputs(), args.nn.inputs()].concat())?;
    let sequences = load_sources(&args.sources)?;
    let with_imu = sequences.iter().filter(|s| s.imu.is_some()).count();
    if args.yaml.is_some() && with_imu != 1 {
        bail!("--yaml describes one IMU recording, not {with_imu}: pick one with --sequence");
    }
    // The raw signal is RAW's alone: no calibrator to load.
    let sets = match signal {
        allan::AllanSignal::Error => calibrator_sets(&args.nn)?,
        allan::AllanSignal::Raw => CalibratorSets::none("the raw signal's Allan deviation is RAW's alone"),
    };
    let mut results = Vec::new();
    let rule = StillRule::default();
    // Why each recording was skipped: the error, where nothing else was analysed.
    let mut skipped = Vec::new();
    for seq in sequences {
        let Some(imu) = &seq.imu else {
            eprintln!("skipped {}: no IMU data", seq.name);
            continue;
        };
        let still = still_spans(imu, &rule);
        let still_s = still.iter().fold(0.0, |total, s| total + s.duration_s());
        eprintln!(
            "note: {}: still for {still_s:.1} s in {} span{} (`still_spans` in --json)",
            seq.name,
            still.len(),
            if still.len() == 1 { "" } else { "s" }
        );
        if let allan::AllanSignal::Raw = signal {
            // The raw signal from the IMU alone: the same with ground truth or without.
            let t = |k: usize| (imu.timestamp_ns[k] - imu.timestamp_ns[0]) as f64 * 1e-9;
            let (range, what) = match (args.span, still.iter().max_by(|a, b| a.duration_s().total_cmp(&b.duration_s()))) {
                (SpanArg::All, _) => (0..imu.timestamp_ns.len(), "every sample"),
                (SpanArg::Still, Some(s)) => (s.start..s.end, "the longest still span"),
                (SpanArg::Still, None) => {
                    let why = format!("{}: no still span ({}); --span all reads every sample", seq.name, rule.describe());
                    eprintln!("skipped {why}");
                    skipped.push(why);
                    continue;
                }
            };
            let mut report = allan::of_raw(imu, range.clone());
            report.sensor_yaml = seq.imu_noise.clone();
            for note in &report.gaps {
                eprintln!("note: {}: {note}", seq.name);
            }
            let span = (t(range.start), t(range.end - 1), what);
            let rate_hz = 1.0 / driftlab_engine::dataset::median_dt_s(&imu.timestamp_ns[range.clone()]);
            results.push(AllanSequence {
                still,
                span,
                name: seq.name.clone(),
                source: seq.source.clone(),
                rate_hz,
                samples: range.len(),
                allan: report,
            });
            continue;
        }
        if let Err(why) = &seq.ground_truth {
            let why = format!("{}: {why}: the error X − PGT needs it; --signal raw reads the IMU alone", seq.name);
            eprintln!("skipped {why}");
            skipped.push(why);
            continue;
        }
        let first_ns = imu.timestamp_ns[0];
        let calibrated = pipeline::Evaluating::new(seq, &sets, &EvalOptions::default()).calibrate(&sets);
        let (seq, prepared) = (&calibrated.sequence, calibrated.prepared.as_ref());
        let prepared = prepared.map_err(|why| anyhow::anyhow!("{why}")).with_context(|| format!("preparing {}", seq.name))?;
        checked(&seq.name, &calibrated.calibrators)?;
        let mut report = allan::of_prepared(prepared, signal);
        report.sensor_yaml = seq.imu_noise.clone();
        for note in &report.gaps {
            eprintln!("note: {}: {note}", seq.name);
        }
        let samples = prepared.gyro.raw.len();
        results.push(AllanSequence {
            still,
            span: {
                let from = (prepared.aligned.start_ns - first_ns) as f64 * 1e-9;
                (from, from + prepared.aligned.duration_s(), "the span with ground truth")
            },
            name: seq.name.clone(),
            source: seq.source.clone(),
            rate_hz: 1.0 / prepared.aligned.median_dt_s(),
            samples,
            allan: report,
        });
    }
    if results.is_empty() && !skipped.is_empty() {
        bail!("nothing to analyse: {}", skipped.join("; "));
    }
    if results.is_empty() {
        bail!("no sequence with IMU data");
    }
    if let Some(path) = &args.json {
        output(path, &serde_json::to_string_pretty(&allan_json(signal, &results))?)?;
    }
    if let Some(path) = &args.yaml {
        let [one] = results.as_slice() else { bail!("--yaml describes one IMU recording, not {}", results.len()) };
        write_atomic(path, kalibr_yaml(one)?.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(dir) = &args.csv {
        let written = allan_csv(&results, dir)?;
        eprintln!("wrote {written} CSV files to {}", dir.display());
    }
    if args.json.is_none() && args.yaml.is_none() && args.csv.is_none() {
        print_allan(&results);
    }
    Ok(())
}

fn allan_json(signal: allan::AllanSignal, results: &[AllanSequence]) -> serde_json::Value {
    let units = |sensor: Sensor| {
        let [adev, n, k, b] = allan::units(sensor);
        serde_json::json!({ "adev": adev, "noise_density": n, "random_walk": k, "bias_instability": b })
    };
    serde_json::json!({
        "signal": signal,
        "units": {
            "tau_s": "s",
            "gyro": units(Sensor::Gyro),
            "acc": units(Sensor::Acc),
            "convention": ALLAN_CONVENTION,
            "interval": format!("adev_lo, adev_hi: {:.1} % χ² interval with the NIST SP 1065 equivalent degrees of freedom of the noise the joint fit says dominates at each τ", allan::CONFIDENCE * 100.0),
            "fit": ALLAN_FIT,
            "sensor_yaml": "gyroscope_noise_density rad/s/√Hz, gyroscope_random_walk rad/s²/√Hz, accelerometer_noise_density m/s²/√Hz, accelerometer_random_walk m/s³/√Hz",
        },
        "still_rule": StillRule::default().describe(),
        "sequences": results.iter().map(|r| serde_json::json!({
            "still_spans": r.still,
            "analysed": { "start_s": r.span.0, "end_s": r.span.1, "samples": r.samples, "which": r.span.2 },
            "name": r.name,
            "source": r.source,
            "rate_hz": r.rate_hz,
            "samples": r.samples,
            "allan": r.allan,
        })).collect::<Vec<_>>(),
    })
}

/// Kalibr's `imu.yaml` from RAW's fit: the worst axis as Kalibr's keys, each axis in `_xyz` lists.
fn kalibr_yaml(r: &AllanSequence) -> Result<String> {
    use std::fmt::Write as _;
    let (gyro, acc) = (raw_fit(r, Sensor::Gyro)?, raw_fit(r, Sensor::Acc)?);
    let of = match r.allan.signal {
        allan::AllanSignal::Error => "RAW − PGT (the error in flight: noise and bias, not the motion)".to_string(),
        allan::AllanSignal::Raw => format!("the raw signal over {} ({:.1} to {:.1} s; valid at rest only)", r.span.2, r.span.0, r.span.1),
    };
    let worst = |v: &[f64; 3]| v.iter().copied().fold(0.0, f64::max);
    let list = |v: &[f64; 3]| format!("[{:.6e}, {:.6e}, {:.6e}]", v[0], v[1], v[2]);
    let mut y = String::new();
    let _ = writeln!(y, "# Kalibr-style IMU noise model written by `driftlab allan` for {} ({})", r.name, r.source);
    let _ = writeln!(y, "# From the overlapping Allan deviation of {of}, {} samples at {:.1} Hz.", r.samples, r.rate_hz);
    let _ = writeln!(y, "# Units: {ALLAN_CONVENTION}.");
    let _ = writeln!(y, "# Fits: {ALLAN_FIT}.");
    let _ = writeln!(y, "# Kalibr's keys hold the worst (largest) of the three axes; the *_xyz lists give x, y, z.");
    for (key, value, bound, unit, what) in [
        ("accelerometer_noise_density", &acc.noise_density, &acc.noise_density_bound, "m/s^2/sqrt(Hz)", "white noise N"),
        ("accelerometer_random_walk", &acc.random_walk, &acc.random_walk_bound, "m/s^3/sqrt(Hz)", "bias random walk (diffusion) K"),
        ("gyroscope_noise_density", &gyro.noise_density, &gyro.noise_density_bound, "rad/s/sqrt(Hz)", "white noise N"),
        ("gyroscope_random_walk", &gyro.random_walk, &gyro.random_walk_bound, "rad/s^2/sqrt(Hz)", "bias random walk (diffusion) K"),
    ] {
        let _ = writeln!(y, "{key}: {:.6e}  # [ {unit} ] {what}, continuous-time, worst axis", worst(value));
        let _ =
            writeln!(y, "{key}_xyz: {}  # [ {unit} ] x, y, z{}", list(value), bound_note(bound, "no stretch of that slope in the curve"));
    }
    let _ = writeln!(y, "# Bias instability B (not a Kalibr parameter, and not a random walk): the flat minimum / 0.664.");
    let _ = writeln!(
        y,
        "accelerometer_bias_instability_xyz: {}  # [ m/s^2 ]{}",
        list(&acc.bias_instability),
        bound_note(&acc.bias_instability_bound, FLOOR_NOT_REACHED)
    );
    let _ = writeln!(
        y,
        "gyroscope_bias_instability_xyz: {}  # [ rad/s ]{}",
        list(&gyro.bias_instability),
        bound_note(&gyro.bias_instability_bound, FLOOR_NOT_REACHED)
    );
    if let Some(s) = &r.allan.sensor_yaml {
        let f = |v: Option<f64>| v.map_or("absent".to_string(), |v| format!("{v:.4e}"));
        let _ = writeln!(
            y,
            "# imu0/sensor.yaml (datasheet) says: gyroscope_noise_density {} rad/s/sqrt(Hz), gyroscope_random_walk {} rad/s^2/sqrt(Hz), accelerometer_noise_density {} m/s^2/sqrt(Hz), accelerometer_random_walk {} m/s^3/sqrt(Hz)",
            f(s.gyroscope_noise_density),
            f(s.gyroscope_random_walk),
            f(s.accelerometer_noise_density),
            f(s.accelerometer_random_walk)
        );
    }
    let _ = writeln!(y, "rostopic: /imu0");
    let _ = writeln!(y, "update_rate: {:.1}  # [ Hz ]", r.rate_hz);
    Ok(y)
}

const FLOOR_NOT_REACHED: &str = "the minimum is at an end of the τ grid: no floor reached";

/// `; upper bound only on x, z` where the fit found no stretch of its slope (see [`allan::NoiseFit`]).
fn bound_note(bound: &[bool; 3], why: &str) -> String {
    let axes: Vec<&str> = ["x", "y", "z"].iter().zip(bound).filter(|(_, &b)| b).map(|(a, _)| *a).collect();
    if axes.is_empty() {
        String::new()
    } else {
        format!("; upper bound only on {} ({why})", axes.join(", "))
    }
}

/// RAW's fit of `sensor`, or why there is none.
fn raw_fit(r: &AllanSequence, sensor: Sensor) -> Result<&allan::NoiseFit> {
    let curves = r.allan.curves(sensor);
    let why = curves.missing.get(&Variant::Raw).map_or("absent", String::as_str);
    Ok(&curves.raw.as_ref().with_context(|| format!("{}: no RAW {} curve ({why})", r.name, sensor.key()))?.fit)
}

/// `<sequence>_<sensor>_<variant>.csv` (τ, ADEV and interval per axis) and `fits_<sensor>.csv`.
fn allan_csv(results: &[AllanSequence], dir: &Path) -> Result<usize> {
    use std::fmt::Write as _;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = 0;
    for sensor in Sensor::ALL {
        let [u, un, uk, ub] = allan::units(sensor);
        let mut fits = format!(
            "sequence,variant,axis,noise_density [{un}],random_walk [{uk}],bias_instability [{ub}],joint_noise_density [{un}],joint_bias_instability [{ub}],joint_random_walk [{uk}],noise_density_bound,random_walk_bound,bias_instability_bound\n"
        );
        for r in results {
            let curves = r.allan.curves(sensor);
            for variant in Variant::MEASURED {
                let Some(c) = curves.get(variant) else { continue };
                let mut csv = format!("tau_s [s],adev_x [{u}],adev_y [{u}],adev_z [{u}],adev_lo_x [{u}],adev_lo_y [{u}],adev_lo_z [{u}],adev_hi_x [{u}],adev_hi_y [{u}],adev_hi_z [{u}]\n");
                for i in 0..c.tau_s.len() {
                    let row = [c.adev[i], c.adev_lo[i], c.adev_hi[i]].concat();
                    let _ = writeln!(csv, "{},{}", c.tau_s[i], row.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(","));
                }
                write_atomic(&dir.join(format!("{}_{}_{}.csv", r.name, sensor.key(), variant.key())), csv.as_bytes())?;
                written += 1;
                let f = &c.fit;
                for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                    let _ = writeln!(
                        fits,
                        "{},{},{name},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{}",
                        r.name,
                        variant.key(),
                        f.noise_density[axis],
                        f.random_walk[axis],
                        f.bias_instability[axis],
                        f.joint.noise_density[axis],
                        f.joint.bias_instability[axis],
                        f.joint.random_walk[axis],
                        f.noise_density_bound[axis],
                        f.random_walk_bound[axis],
                        f.bias_instability_bound[axis]
                    );
                }
            }
        }
        write_atomic(&dir.join(format!("fits_{}.csv", sensor.key())), fits.as_bytes())?;
        written += 1;
    }
    Ok(written)
}

fn print_allan(results: &[AllanSequence]) {
    // `<` marks an upper bound (no stretch of the line's slope in the curve).
    let e = |v: &[f64; 3], bound: &[bool; 3]| {
        (0..3).map(|k| format!("{}{:.3e}", if bound[k] { "<" } else { "" }, v[k])).collect::<Vec<_>>().join(" ")
    };
    for r in results {
        let of = match r.allan.signal {
            allan::AllanSignal::Error => "error X − PGT",
            allan::AllanSignal::Raw => "raw signal",
        };
        println!("{} ({of}, {} samples at {:.1} Hz; {ALLAN_CONVENTION})", r.name, r.samples, r.rate_hz);
        for sensor in Sensor::ALL {
            let [_, un, uk, ub] = allan::units(sensor);
            let curves = r.allan.curves(sensor);
            println!(
                "  {:<4} {:<4} {:<33} {:<33} {:<33}",
                sensor.key(),
                "",
                format!("N x y z [{un}]"),
                format!("K x y z [{uk}]"),
                format!("B x y z [{ub}]")
            );
            for variant in Variant::MEASURED {
                match curves.get(variant) {
                    Some(c) => println!(
                        "  {:<4} {:<4} {:<33} {:<33} {:<33}",
                        "",
                        variant.label(),
                        e(&c.fit.noise_density, &c.fit.noise_density_bound),
                        e(&c.fit.random_walk, &c.fit.random_walk_bound),
                        e(&c.fit.bias_instability, &c.fit.bias_instability_bound)
                    ),
                    None => {
                        println!("  {:<4} {:<4} — ({})", "", variant.label(), curves.missing.get(&variant).map_or("absent", String::as_str))
                    }
                }
            }
        }
        if let Some(s) = &r.allan.sensor_yaml {
            let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3e}"));
            println!(
                "  sensor.yaml: gyro N {} rad/s/√Hz, K {} rad/s²/√Hz; acc N {} m/s²/√Hz, K {} m/s³/√Hz",
                f(s.gyroscope_noise_density),
                f(s.gyroscope_random_walk),
                f(s.accelerometer_noise_density),
                f(s.accelerometer_random_walk)
            );
        }
    }
    println!(
        "(N: slope −½ line at τ = 1 s; K: slope +½ line at τ = 3 s; B: minimum / 0.664; <: upper bound only; --json - for the curves)"
    );
}

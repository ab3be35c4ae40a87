//! `driftlab bench`: load and evaluation time and peak heap, on a recording and on synthetic
//! flights of growing length (to show linear growth), the figure set, the calibrators, merges,
//! the window's frames (`--ui`) and whole processes (`--process`). Figures are minima over repeats.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use driftlab_engine::calib::helper::{self, TrainRequest};
use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::calib::{Architecture, Calibrators, Engine, TrainConfig, TrainObserver};
use driftlab_engine::dataset::{self, synthetic, LoadOptions};
use driftlab_engine::report::{evaluate, EvalOptions};
use driftlab_engine::{Prepared, Sensor, Sequence};
use peak_alloc::PeakAlloc;

use driftlab_gui::export::figure_set::write_set;
use driftlab_gui::export::render::FigureFormat;
use driftlab_gui::model::fleet::varied_summaries;
use driftlab_gui::platform::training::write_for_helper;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// A EuRoC sequence with IMU and ground truth (for example V1_01_easy).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Also time the calibrators of this folder: inference on the whole sequence (pure Rust and libtorch), seconds per training epoch.
    #[arg(long)]
    calib: Option<PathBuf>,
    /// Longest synthetic flight, minutes (timed at 1/8, 1/4, 1/2 and all of it).
    #[arg(long, default_value_t = 60.0)]
    minutes: f64,
    /// Repetitions of each timing (the minimum is reported).
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Time the app's frames instead (every view with five EuRoC-length flights, the time views with a 1-hour flight; CPU, no GPU).
    #[arg(long)]
    ui: bool,
    /// Frames per view and scenario with --ui.
    #[arg(long, default_value_t = 120)]
    frames: usize,
    /// With --ui: summaries in the Fleet view's frames (0: not timed).
    #[arg(long, value_name = "N", default_value_t = 1000)]
    fleet: usize,
    /// Time whole processes instead: `driftlab --version` and `driftlab eval` of --dataset (or of
    /// --sequence of --dataset), this binary against --against, alternating.
    #[arg(long)]
    process: bool,
    /// The other driftlab binary (for example an earlier build) for --process.
    #[arg(long, value_name = "BINARY")]
    against: Option<PathBuf>,
    /// With --process: also time `eval --dataset DATASET --sequence NAME`.
    #[arg(long, value_name = "NAME")]
    sequence: Option<String>,
    /// With --process: also time this independent numpy evaluation of RAW, PB and PGT
    /// (`engine/tests/eval_numpy.py`) on the sequence, against `eval --no-calib`, taking turns.
    #[arg(long, value_name = "SCRIPT")]
    reference: Option<PathBuf>,
    /// The Python that runs --reference (one with numpy; `make setup` makes `.tools/numpy`).
    #[arg(long, value_name = "PYTHON", default_value = "python3")]
    python: PathBuf,
    /// Runs of each command with --process (minimum and median are reported).
    #[arg(long, default_value_t = 10)]
    runs: usize,
    /// Time `allan --signal raw`'s work instead on a still recording of this many hours as a ROS 1
    /// bag (200 Hz, 6 axes): reading it, the still spans, the Allan deviation and fits, and the
    /// peak heap (allan_variance_ros's figure: 215 s for an 8-hour bag).
    #[arg(long, value_name = "HOURS")]
    still_hours: Option<f64>,
}

/// Runs `driftlab bench`; `heap` is the binary's counting allocator.
pub fn run(heap: &PeakAlloc, args: &BenchArgs) -> Result<()> {
    if args.ui {
        return driftlab_gui::bench::run(args.frames, args.fleet);
    }
    if args.process {
        processes(args.against.as_deref(), args.dataset.as_deref(), args.sequence.as_deref(), args.runs)?;
        return match (&args.reference, &args.dataset) {
            (Some(script), Some(d)) => reference(&args.python, script, d, args.sequence.as_deref(), args.runs),
            (Some(_), None) => anyhow::bail!("--reference needs --dataset: the sequence both evaluate"),
            (None, _) => Ok(()),
        };
    }
    if let Some(hours) = args.still_hours {
        return still_bag(heap, hours, args.repeat);
    }
    engine(heap, args.dataset.as_deref(), args.minutes, args.repeat)?;
    match &args.calib {
        Some(dir) => calibrators(dir, args.dataset.as_deref(), args.repeat),
        None => Ok(()),
    }
}

/// `allan --signal raw` on a still recording of `hours` as a bag: reading, still spans, ADEV and
/// fits, each timed (the minimum of `repeat`), with the peak heap of the whole.
fn still_bag(heap: &PeakAlloc, hours: f64, repeat: usize) -> Result<()> {
    use driftlab_engine::still::{still_spans, StillRule};
    let config = synthetic::SyntheticConfig { duration_s: hours * 3600.0, motion: 0.0, ..synthetic::SyntheticConfig::adis16448(1) };
    let tmp = tempfile::tempdir()?;
    let path = tmp.path().join("still.bag");
    {
        // The synthetic unit lying still; its IMU alone goes into the bag.
        let imu = synthetic::generate(&config).imu.context("a synthetic IMU")?;
        dataset::write_imu_bag(&path, "/imu0", &imu)?;
    }
    let bytes = std::fs::metadata(&path)?.len();
    let (t_read, peak_read, seq) = measure(heap, repeat, || Ok(dataset::load_sequence(&path, &LoadOptions::default())?))?;
    let imu = seq.imu.as_ref().context("the bag's IMU")?;
    let n = imu.timestamp_ns.len();
    let (t_still, _, spans) = measure(heap, repeat, || Ok(still_spans(imu, &StillRule::default())))?;
    let range = spans.iter().max_by(|a, b| a.duration_s().total_cmp(&b.duration_s())).map_or(0..n, |s| s.start..s.end);
    let (t_adev, peak_adev, report) = measure(heap, repeat, || Ok(driftlab_engine::allan::of_raw(imu, range.clone())))?;
    let total = t_read + t_still + t_adev;
    println!(
        "still recording, {hours} h at 200 Hz as a ROS 1 bag ({n} samples, 6 axes, {:.2} GB; minimum of {repeat}):",
        bytes as f64 / 1e9
    );
    println!(
        "  read the bag       {:>8.2} s  {:>6.0} MB/s  peak heap {peak_read:.0} MiB",
        t_read.as_secs_f64(),
        bytes as f64 / 1e6 / t_read.as_secs_f64()
    );
    println!(
        "  still spans        {:>8.2} s  ({} span(s); the longest {:.0} s analysed)",
        t_still.as_secs_f64(),
        spans.len(),
        range.len() as f64 / 200.0
    );
    let taus = report.gyro.raw.as_ref().map_or(0, |c| c.tau_s.len());
    println!(
        "  ADEV + fits        {:>8.2} s  ({taus} τ per axis; peak heap {peak_adev:.0} MiB beyond the loaded IMU)",
        t_adev.as_secs_f64()
    );
    println!(
        "  all                {:>8.2} s  (allan_variance_ros's figure for an 8-hour bag: 215 s; here {:.0}× less for {hours} h)",
        total.as_secs_f64(),
        215.0 * hours / 8.0 / total.as_secs_f64()
    );
    Ok(())
}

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

/// The engine's timings (`driftlab bench` without `--ui` or `--process`).
fn engine(heap: &PeakAlloc, dataset: Option<&Path>, minutes: f64, repeat: usize) -> Result<()> {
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
        figure_set(path)?;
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
        let mut commands: Vec<std::process::Command> = binaries
            .iter()
            .map(|bin| {
                let mut c = std::process::Command::new(bin);
                c.args(args);
                c
            })
            .collect();
        let times = in_turns(&mut commands, runs)?;
        let (min, median) = times[0];
        print!("  driftlab {label}: this build {:.1} / {:.1} ms", min * 1e3, median * 1e3);
        if let Some(&(omin, omedian)) = times.get(1) {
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

/// Runs `commands` one after another, `runs` times over, so that each sees the same machine;
/// the minimum and median seconds of each. A command that fails is an error, with its stderr.
fn in_turns(commands: &mut [std::process::Command], runs: usize) -> Result<Vec<(f64, f64)>> {
    let mut times = vec![Vec::new(); commands.len()];
    for _ in 0..runs.max(1) {
        for (command, t) in commands.iter_mut().zip(&mut times) {
            let start = Instant::now();
            let out = command.output().with_context(|| format!("running {command:?}"))?;
            t.push(start.elapsed().as_secs_f64());
            anyhow::ensure!(out.status.success(), "{command:?} failed: {}", String::from_utf8_lossy(&out.stderr));
        }
    }
    Ok(times
        .into_iter()
        .map(|mut t| {
            t.sort_by(f64::total_cmp);
            (t[0], t[t.len() / 2])
        })
        .collect())
}

/// `driftlab bench --process --reference SCRIPT`: `eval --no-calib` of the sequence against the
/// independent numpy evaluation of the same variants, whole processes taking turns.
fn reference(python: &Path, script: &Path, dataset: &Path, sequence: Option<&str>, runs: usize) -> Result<()> {
    let this = std::env::current_exe().context("this binary's path")?;
    let dir = sequence.map_or_else(|| dataset.to_path_buf(), |s| dataset.join(s));
    let mut ours = std::process::Command::new(&this);
    ours.args(["eval", "--no-calib", "--json", "/dev/null", "--dataset"]).arg(&dir);
    let mut theirs = std::process::Command::new(python);
    theirs.arg(script).arg(&dir).args(["--json", "/dev/null"]);
    let times = in_turns(&mut [ours, theirs], runs)?;
    let ((amin, amed), (bmin, bmed)) = (times[0], times[1]);
    println!(
        "  eval --no-calib of {}: this build {:.1} / {:.1} ms; the numpy reference {:.1} / {:.1} ms: it takes {:.1}× this build's time (median)",
        dir.display(),
        amin * 1e3,
        amed * 1e3,
        bmin * 1e3,
        bmed * 1e3,
        bmed / amed
    );
    Ok(())
}

/// `driftlab bench --dataset`: the whole figure set of one recording (PDF, the bundled NN), with
/// the time and size of each file.
fn figure_set(path: &Path) -> Result<()> {
    use driftlab_engine::dataset::{self, LoadOptions};
    let seq = dataset::load_sequence(path, &LoadOptions::default()).with_context(|| format!("loading {}", path.display()))?;
    let name = seq.name.clone();
    let sets = CalibratorSets::bundled();
    let out = std::env::temp_dir().join(format!("driftlab-bench-figures-{}", std::process::id()));
    let start = Instant::now();
    let mut check = |e: &driftlab_engine::pipeline::Evaluated| crate::args::checked(&e.sequence.name, &e.calibrators);
    let summary = write_set(vec![seq], &sets, &mut check, &[], &out, FigureFormat::Pdf, &driftlab_engine::progress::Silent);
    let total = start.elapsed();
    let _ = std::fs::remove_dir_all(&out);
    let summary = summary?;
    println!(
        "figures {name} (PDF at the page preset's width, NN by the bundled networks): evaluate and calibrate {:.0} ms",
        summary.evaluate.as_secs_f64() * 1e3
    );
    let mut bytes = 0;
    for (path, size, t) in &summary.written {
        let file = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        println!("  {file:<28} {:>8.0} ms {:>9.1} kB", t.as_secs_f64() * 1e3, *size as f64 / 1e3);
        bytes += size;
    }
    println!(
        "  total {:.1} s, {} files, {:.2} MB{}",
        total.as_secs_f64(),
        summary.written.len(),
        bytes as f64 / 1e6,
        if summary.failed.is_empty() { String::new() } else { format!(", {} FAILED", summary.failed.len()) }
    );
    Ok(())
}

/// `driftlab bench --calib DIR`: inference of both networks on a whole sequence, pure Rust
/// against libtorch (in the helper, its start-up timed apart), and seconds per training epoch of
/// each network, on `dataset` or a synthetic flight of EuRoC length.
fn calibrators(dir: &Path, dataset: Option<&Path>, repeat: usize) -> Result<()> {
    use driftlab_engine::dataset::{self, synthetic, LoadOptions};
    use driftlab_engine::Prepared;
    use std::time::{Duration, Instant};

    let seq = match dataset {
        Some(path) => dataset::load_sequence(path, &LoadOptions::default()).with_context(|| format!("loading {}", path.display()))?,
        None => synthetic::generate(&synthetic::SyntheticConfig { duration_s: 145.6, ..synthetic::SyntheticConfig::adis16448(1) }),
    };
    let prepared = Prepared::new(&seq)?;
    let time = |calibrators: &Calibrators| -> Result<(Duration, driftlab_engine::calib::Calibrated)> {
        let mut best = Duration::MAX;
        let mut out = (None, None);
        for _ in 0..repeat.max(1) {
            let start = Instant::now();
            out = calibrators.calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw)?;
            best = best.min(start.elapsed());
        }
        Ok((best, out))
    };
    let rust = Calibrators::load(dir).with_context(|| format!("loading calibrators from {}", dir.display()))?;
    let (rust_time, rust_out) = time(&rust)?;
    let n = prepared.aligned.len();
    let networks = [rust.gyro.is_some(), rust.acc.is_some()].iter().filter(|&&b| b).count();
    println!("calibrate {} ({n} samples, {networks} networks), pure Rust: {:.1} ms", seq.name, rust_time.as_secs_f64() * 1e3);
    let torch = Calibrators::load_with(dir, Engine::Torch)?;
    // The helper's start-up alone: a run on one sample, each network.
    let start = Instant::now();
    torch.calibrate(&prepared.aligned.gyro_raw[..1], &prepared.aligned.acc_raw[..1])?;
    let startup = start.elapsed();
    let (torch_time, torch_out) = time(&torch)?;
    let diff = |a: &Option<Vec<driftlab_engine::Vec3>>, b: &Option<Vec<driftlab_engine::Vec3>>| {
        a.iter().zip(b).flat_map(|(a, b)| a.iter().zip(b)).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max)
    };
    // The start-up is timed once, the run as the best of several: where one start-up took
    // longer than the best whole run, there is no time left to compare against.
    let without_startup = match torch_time.checked_sub(startup) {
        Some(work) if !work.is_zero() => format!("{:.2}× without start-up", rust_time.as_secs_f64() / work.as_secs_f64()),
        _ => "no ratio without start-up (it varied more than the run took)".to_string(),
    };
    println!(
        "calibrate {}, libtorch in {} ({networks} processes): {:.1} ms, of which start-up about {:.1} ms; pure Rust takes {:.2}× its time, {without_startup}",
        seq.name,
        helper::HELPER,
        torch_time.as_secs_f64() * 1e3,
        startup.as_secs_f64() * 1e3,
        rust_time.as_secs_f64() / torch_time.as_secs_f64(),
    );
    println!(
        "largest difference, pure Rust against libtorch: {:.2e} rad/s (gyro), {:.2e} m/s² (acc)",
        diff(&rust_out.0, &torch_out.0),
        diff(&rust_out.1, &torch_out.1)
    );
    let tmp = tempfile::tempdir().context("temporary folder")?;
    let data = write_for_helper(&[&seq], &tmp.path().join("data"))?;
    for sensor in [Sensor::Gyro, Sensor::Acc] {
        let config = TrainConfig { epochs: 6, validate_every: 1000, ..TrainConfig::default() };
        let gyro = (sensor == Sensor::Acc && rust.gyro.is_some()).then(|| dir.join(Sensor::Gyro.key()));
        let request = TrainRequest {
            sensor,
            architecture: Architecture::for_sensor(sensor),
            config,
            train: data.clone(),
            validation: Vec::new(),
            gyro,
            out: tmp.path().join(sensor.key()),
            threads: Some(2),
        };
        let meta = helper::train(&request, &Silent)?;
        println!(
            "train {} on {} (window {} samples, batch 1, 2 threads): {:.3} s per epoch",
            sensor.key(),
            seq.name,
            meta.training.window,
            meta.training_time_s / meta.epochs as f64
        );
    }
    Ok(())
}

struct Silent;
impl TrainObserver for Silent {}

//! The command line: the subcommands' arguments and where each goes (`commands/`, one file per
//! subcommand, none importing another).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

use crate::commands::{allan, bench, calibrate, eval, export, figures, merge, open, train};

#[derive(Parser)]
#[command(
    name = "driftlab",
    version,
    about = "Data-driven IMU calibration and 6DOF inertial drift, after Liu et al. (2022) and Brossard et al. (2020)",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a subcommand: open the window on these EuRoC folders or zips (the synthetic flights when none).
    paths: Vec<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate sequences: signal errors, velocity and orientation drift, the 16 position combinations, biases.
    Eval(eval::EvalArgs),
    /// Allan deviation of every signal's error (or of the raw signal), fitted noise parameters in
    /// continuous-time units, a Kalibr-style imu.yaml.
    Allan(allan::AllanArgs),
    /// Write a recording again with a calibrator's output as its IMU, in the format it came in
    /// (EuRoC folder, bag, MCAP), with the noise model for a VIO (Kalibr, OpenVINS, VINS-Mono).
    Calibrate(calibrate::CalibrateArgs),
    /// Time loading and evaluation on a recording and on synthetic flights of growing length.
    Bench(bench::BenchArgs),
    /// Open the window on EuRoC sequence folders or zips (the same as `driftlab PATH...`).
    Open(open::OpenArgs),
    /// Draw one of the app's figures without a window (PNG), or write the numbers behind it (CSV).
    Export(export::ExportArgs),
    /// The seed paper's figure set (its Figs. 3–10) with figures.tex, the tables as LaTeX, and the
    /// reproduction report: the paper's Tables 3–6 and claims beside this run.
    Figures(figures::FiguresArgs),
    /// Write a Rerun recording (.rrd) for time scrubbing: signals, errors, drift and 3D trajectories.
    #[cfg(feature = "rerun")]
    Record(crate::commands::record::RecordArgs),
    /// Train a calibrator (gyroscope: DIG; accelerometer: Liu et al.) and write its model folder.
    Train(train::TrainArgs),
    /// The bias-outlier test over summaries of recordings evaluated apart (`eval --summary`).
    Merge(merge::MergeArgs),
}

/// Runs the command line; `heap` is the binary's counting allocator (for `bench`).
pub fn main(heap: &peak_alloc::PeakAlloc) -> ExitCode {
    let cli = Cli::parse();
    let Some(command) = cli.command else {
        return finish(driftlab_gui::run_native(cli.paths));
    };
    let result = match command {
        Command::Eval(args) => eval::run(&args),
        Command::Allan(args) => allan::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Bench(args) => bench::run(heap, &args),
        Command::Open(args) => open::run(args),
        Command::Export(args) => export::run(args),
        Command::Figures(args) => figures::run(args),
        #[cfg(feature = "rerun")]
        Command::Record(args) => crate::commands::record::main(&args),
        Command::Train(args) => train::main(&args),
        Command::Merge(args) => merge::run(&args),
    };
    finish(result)
}

/// The exit status of a command's result, printing the error chain on failure.
fn finish(result: Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

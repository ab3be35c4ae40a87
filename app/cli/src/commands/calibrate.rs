//! `driftlab calibrate`: a recording written again with a calibrator's output as its IMU, in the
//! format it came in, with the noise model a VIO reads (Kalibr, OpenVINS, VINS-Mono) beside it.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use driftlab_engine::imu_out;

use crate::args::{calibrator_sets, load_sources, refuse_onto_inputs, Bar, NnArgs, Sources};

#[derive(clap::Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    sources: Sources,
    #[command(flatten)]
    nn: NnArgs,
    /// Where the calibrated recording goes: a new folder for a EuRoC folder or zip, a file for a
    /// .bag, .mcap or IMU table. By default `<recording>_calibrated` beside the input.
    #[arg(long)]
    out: Option<PathBuf>,
    /// For a .bag or .mcap: keep the IMU topic as it is and put the calibrated IMU on
    /// `<topic><SUFFIX>` beside it (e.g. `_calibrated`); by default the topic is rewritten.
    #[arg(long, value_name = "SUFFIX")]
    topic_suffix: Option<String>,
}

/// Runs `driftlab calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    let Some(dataset) = &args.sources.dataset else {
        bail!("--dataset names the recording to calibrate (a EuRoC folder or .zip, a .bag, an .mcap or an IMU table)");
    };
    if let Some(out) = &args.out {
        refuse_onto_inputs(&[("--out", Some(out.as_path()))], &[args.sources.inputs(), args.nn.inputs()].concat())?;
    }
    let mut sequences = load_sources(&args.sources)?;
    let seq = match sequences.len() {
        1 => sequences.remove(0),
        n => bail!("{}: {n} recordings: calibrate one at a time (--sequence NAME picks one)", dataset.display()),
    };
    let input = imu_out::input_path(&seq).with_context(|| format!("{}: not a recording on disk", seq.source))?;
    let out = args.out.clone().unwrap_or_else(|| imu_out::default_out(&input));
    let sets = calibrator_sets(&args.nn)?;
    let set = sets.serving(&seq).map_err(|why| anyhow::anyhow!("{}: no calibrator: {why}", seq.name))?;
    let calibrator = sets.nn_description();
    let exported = imu_out::export(&seq, &set, &calibrator, &out, args.topic_suffix.as_deref(), &Bar::new("calibrating"))
        .with_context(|| format!("calibrating {}", seq.name))?;
    for (changed, sensor) in exported.imu.changed.iter().zip(["angular rate", "specific force"]) {
        if !changed {
            eprintln!("note: {}: the calibrator has no model for the {sensor}: written as recorded (RAW)", seq.name);
        }
    }
    match &exported.noise {
        Ok(model) => eprintln!("note: {}: noise model from {}", seq.name, model.from),
        Err(why) => eprintln!("warning: {}: no noise model written ({why}); a bag's covariances stay as recorded", seq.name),
    }
    let written = &exported.written;
    eprintln!(
        "wrote {} ({} IMU samples calibrated by {calibrator}, {} other files or messages copied unchanged)",
        out.display(),
        written.samples,
        written.copied
    );
    for file in &written.files[1..] {
        eprintln!("wrote {}", file.display());
    }
    Ok(())
}

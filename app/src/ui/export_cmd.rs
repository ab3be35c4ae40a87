//! `driftlab export`: the app's figures without a window, rendered offscreen by the same view code
//! (PNG), or the numbers behind them (CSV).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use driftlab_engine::dataset::synthetic::SyntheticConfig;

use super::app::DriftlabApp;
use super::export;
use super::state::{Settings, ViewKind};

/// The arguments of `driftlab export`.
#[derive(clap::Args, Debug, Clone)]
pub struct ExportArgs {
    /// A EuRoC sequence folder (holding mav0/), its .zip, or a folder of them; without it, the
    /// built-in synthetic flights.
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// The sequence to draw (default: the first with IMU data).
    #[arg(long)]
    pub sequence: Option<String>,
    /// The figure: signals, density, allan, drift, position, trajectory or biases.
    #[arg(long)]
    pub figure: String,
    /// Where to write: a .png draws the figure, a .csv writes the numbers behind it.
    #[arg(long)]
    pub out: PathBuf,
    /// Width of the PNG, pixels.
    #[arg(long, default_value_t = 1600)]
    pub width: u32,
    /// Height of the PNG, pixels.
    #[arg(long, default_value_t = 1000)]
    pub height: u32,
    /// Dark background (PGT and ground truth light grey) instead of the light one for print.
    #[arg(long)]
    pub dark: bool,
    /// Time cursor (the body pose in the 3D view), seconds from the start.
    #[arg(long, default_value_t = 0.0)]
    pub cursor: f64,
}

/// Runs `driftlab export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    let figure = ViewKind::from_key(&args.figure).filter(|f| ViewKind::FIGURES.contains(f)).with_context(|| {
        let names: Vec<&str> = ViewKind::FIGURES.iter().map(|f| f.key()).collect();
        format!("no figure named {:?}; figures: {}", args.figure, names.join(", "))
    })?;
    let mut app = DriftlabApp::new(Settings { dark: args.dark, ..Settings::default() });
    match &args.dataset {
        Some(path) => app.open_paths(vec![path.clone()]),
        None => app.open_synthetic(SyntheticConfig::default_set()),
    }
    app.wait_idle(Duration::from_secs(3600));
    for m in &app.messages {
        eprintln!("{}", m.text);
    }
    if app.workspace.is_empty() {
        bail!("nothing loaded");
    }
    let selected = match &args.sequence {
        Some(name) => app.workspace.find(name).with_context(|| {
            let names: Vec<&str> = app.workspace.entries.iter().map(|e| e.name()).collect();
            format!("no sequence named {name}; loaded: {}", names.join(", "))
        })?,
        None => app.workspace.entries.iter().position(|e| e.prepared.is_some()).unwrap_or(0),
    };
    let is_csv = args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv {
        let csv = export::figure_csv(figure, &app.workspace, selected).context("this figure has no numbers to export")?;
        export::create_parent(&args.out)?;
        driftlab_engine::report::write_atomic(&args.out, csv.as_bytes()).with_context(|| format!("writing {}", args.out.display()))?;
    } else {
        if !(64..=16384).contains(&args.width) || !(64..=16384).contains(&args.height) {
            bail!("--width and --height must be between 64 and 16384 pixels");
        }
        let image = export::render_figure(figure, &app.workspace, selected, &app.settings, args.cursor, [args.width, args.height])?;
        export::save_png(&image, &args.out)?;
    }
    eprintln!("wrote {} ({} of {})", args.out.display(), figure.key(), app.workspace.entries[selected].name());
    Ok(())
}

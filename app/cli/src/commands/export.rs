//! `driftlab export`: the app's figures without a window, drawn offscreen by the same view code
//! (PNG, SVG, PDF; at a pixel size or a print size), or the numbers behind them (CSV).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use driftlab_engine::pipeline::Evaluated;
use driftlab_engine::progress::Observer as _;

use crate::args::{Bar, NnArgs, Sources};
use driftlab_gui::export::render;
use driftlab_gui::export::tum;
use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::model::workspace::{evaluate_each, Workspace};

/// The arguments of `driftlab export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// Where the sequences come from (every one enters the biases figure); `--sequence` names the
    /// one to draw (default: the first with IMU data).
    #[command(flatten)]
    pub(crate) sources: Sources,
    /// Which calibrators fill NN and are compared (`--figure compare`), as for `eval`.
    #[command(flatten)]
    pub(crate) nn: NnArgs,
    /// The figure: signals, density, allan, drift, position, trajectory, biases or compare.
    #[arg(long)]
    pub figure: String,
    /// Where to write: .png, .svg or .pdf draw the figure, .csv writes the numbers behind it.
    #[arg(long)]
    pub out: PathBuf,
    /// Width of a PNG laid out as on screen, pixels (default 1600).
    #[arg(long)]
    pub width: Option<u32>,
    /// Height of a PNG laid out as on screen, pixels (default 1000).
    #[arg(long)]
    pub height: Option<u32>,
    /// A size for print: column (88 × 66 mm, 8 pt), page (181 × 100 mm, 8 pt) or slide
    /// (254 × 142.9 mm, 14 pt). An SVG or PDF without a size is a column.
    #[arg(long)]
    pub preset: Option<String>,
    /// Width on paper, millimetres (with --height-mm, or changing a preset's).
    #[arg(long)]
    pub width_mm: Option<f32>,
    /// Height on paper, millimetres.
    #[arg(long)]
    pub height_mm: Option<f32>,
    /// Body text of a print size, points (default: the preset's, 8 pt for column and page).
    #[arg(long)]
    pub font_pt: Option<f32>,
    /// Pixels per inch of a PNG at a print size.
    #[arg(long, default_value_t = 300.0)]
    pub dpi: f32,
    /// Dark background (PGT and ground truth light grey) instead of the light one for print.
    #[arg(long)]
    pub dark: bool,
    /// Time cursor (the body pose in the 3D view), seconds from the start.
    #[arg(long, default_value_t = 0.0)]
    pub cursor: f64,
    /// png, svg, pdf or csv (default: from --out's extension); or `tum` (with `--figure
    /// trajectory`): the ground truth and each combination as TUM files into the folder `--out`,
    /// for evo.
    #[arg(long)]
    pub format: Option<String>,
}

/// What `--format` and `--out` ask for, besides `tum`.
enum Output {
    Figure(render::FigureFormat),
    Csv,
}

/// The output's kind: `--format`, else `--out`'s extension (anything else draws a PNG, as
/// before the vector formats).
fn output(args: &ExportArgs) -> Result<Output> {
    match args.format.as_deref().map(str::to_ascii_lowercase).as_deref() {
        Some("csv") => Ok(Output::Csv),
        Some(f) => render::FigureFormat::ALL
            .into_iter()
            .find(|x| x.extension() == f)
            .map(Output::Figure)
            .with_context(|| format!("no format {f:?}: png, svg, pdf, csv or tum")),
        None if args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) => Ok(Output::Csv),
        None => Ok(Output::Figure(render::FigureFormat::from_path(&args.out).unwrap_or(render::FigureFormat::Png))),
    }
}

/// The figure's size: a print size (`--preset`, `--width-mm`/`--height-mm`, `--font-pt`,
/// `--dpi`), or for a PNG without one the screen's layout at `--width` × `--height` pixels.
fn size(args: &ExportArgs, format: render::FigureFormat) -> Result<render::FigureSize> {
    let pixels = args.width.is_some() || args.height.is_some();
    let print = args.preset.is_some() || args.width_mm.is_some() || args.height_mm.is_some();
    if pixels && print {
        bail!("--width and --height are pixels of the screen layout; a print size (--preset, --width-mm, --height-mm) takes --dpi instead");
    }
    if !print && (pixels || format == render::FigureFormat::Png) {
        if args.font_pt.is_some() {
            bail!("--font-pt sets the text of a print size: add --preset or --width-mm and --height-mm");
        }
        let (w, h) = (args.width.unwrap_or(1600), args.height.unwrap_or(1000));
        if !(64..=16384).contains(&w) || !(64..=16384).contains(&h) {
            bail!("--width and --height must be between 64 and 16384 pixels");
        }
        return Ok(render::FigureSize::from_pixels([w, h]));
    }
    let mut size = match &args.preset {
        Some(name) => {
            render::FigureSize::preset(name).with_context(|| format!("no preset {name:?}: {}", render::FigureSize::PRESETS.join(", ")))?
        }
        None if args.width_mm.is_none() || args.height_mm.is_none() => {
            if args.width_mm.is_some() || args.height_mm.is_some() {
                bail!("give both --width-mm and --height-mm (or a --preset to change)");
            }
            render::FigureSize::COLUMN
        }
        None => render::FigureSize::COLUMN,
    };
    if let Some(w) = args.width_mm {
        size.width_mm = w;
    }
    if let Some(h) = args.height_mm {
        size.height_mm = h;
    }
    if let Some(p) = args.font_pt {
        size.font_pt = p;
    }
    size.dpi = args.dpi;
    size.check()?;
    Ok(size)
}

/// Runs `driftlab export`.
pub fn run(mut args: ExportArgs) -> Result<()> {
    let figure = ViewKind::from_key(&args.figure).filter(|f| ViewKind::FIGURES.contains(f)).with_context(|| {
        let names: Vec<&str> = ViewKind::FIGURES.iter().map(|f| f.key()).collect();
        format!("no figure named {:?}; figures: {}", args.figure, names.join(", "))
    })?;
    // The format and size are checked before the data is loaded (which takes a while).
    let tum = args.format.as_deref().is_some_and(|f| f.eq_ignore_ascii_case("tum"));
    let drawn = match output(&args) {
        _ if tum => None,
        Ok(Output::Csv) => None,
        Ok(Output::Figure(format)) => Some((format, size(&args, format)?)),
        Err(e) => return Err(e),
    };
    // Never onto what it reads: refused before anything is loaded.
    crate::args::refuse_onto_inputs(&[("--out", Some(&args.out))], &[args.sources.inputs(), args.nn.inputs()].concat())?;
    // `--sequence` picks the figure's sequence, not what is loaded: the biases want every one.
    let wanted = std::mem::take(&mut args.sources.sequences);
    anyhow::ensure!(wanted.len() <= 1, "--sequence names the one sequence to draw, not {}", wanted.len());
    let sequences = crate::args::load_sources(&args.sources)?;
    let sets = crate::args::calibrator_sets(&args.nn)?;
    let bar = Bar::new("evaluating");
    let total = sequences.len() as u64;
    let mut check = |e: &Evaluated| crate::args::checked(&e.sequence.name, &e.calibrators);
    let entries = evaluate_each(sequences, &sets, &mut check, &mut |i, name| bar.progress(i, total, name))?;
    drop(bar);
    let mut workspace = Workspace::default();
    workspace.add(entries);
    let settings = Settings { dark: args.dark, ..Settings::default() };
    let selected = match wanted.first() {
        Some(name) => workspace.find(name).with_context(|| {
            let names: Vec<&str> = workspace.entries.iter().map(|e| e.name()).collect();
            format!("no sequence named {name}; loaded: {}", names.join(", "))
        })?,
        None => workspace.entries.iter().position(|e| e.prepared.is_some()).unwrap_or(0),
    };
    if tum {
        anyhow::ensure!(figure == ViewKind::Trajectory, "--format tum writes trajectories: use --figure trajectory");
        let written = tum::write(&workspace, selected, &args.out)?;
        print!("{}", tum::summary(&workspace, selected, &written));
        return Ok(());
    }
    match drawn {
        None => {
            let csv = render::figure_csv(figure, &workspace, selected).context("this figure has no numbers to export")?;
            driftlab_gui::platform::dialogs::create_parent(&args.out)?;
            driftlab_engine::files::write_atomic(&args.out, csv.as_bytes()).with_context(|| format!("writing {}", args.out.display()))?;
        }
        Some((format, size)) => {
            render::write_figure(figure, &workspace, selected, &settings, args.cursor, &size, format, &args.out)?;
        }
    }
    eprintln!("wrote {} ({} of {})", args.out.display(), figure.key(), workspace.entries[selected].name());
    Ok(())
}

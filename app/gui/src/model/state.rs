//! The app's settings: plain serde data that eframe persistence saves between runs (with the
//! window and panel layout, which egui keeps itself).

use std::path::{Path, PathBuf};

use driftlab_engine::allan::AllanSignal;
use driftlab_engine::outliers::OutlierRule;
use driftlab_engine::Variant;
use serde::{Deserialize, Serialize};

use crate::model::cursor::TimeCursor;

/// A figure or panel of the app, by its stable key (`signals`, `allan`, …: the command line's
/// `--figure` names, file names and the saved settings). Figures come from the registry
/// ([`views::FIGURES`](crate::views::FIGURES)); the three panels are the app's own.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct ViewKind(pub(crate) &'static str);

/// The built-in keys, named like the variants of the enum this replaced, so that matches and
/// tests read as before.
#[allow(non_upper_case_globals)]
impl ViewKind {
    /// Acceleration and angular rate per axis over time.
    pub const Signals: ViewKind = ViewKind("signals");
    /// Error densities of X − PGT per axis, with mean and variance.
    pub const Density: ViewKind = ViewKind("density");
    /// Allan deviation of X − PGT per sensor and axis, with the fitted noise parameters.
    pub const Allan: ViewKind = ViewKind("allan");
    /// Velocity and orientation drift: over time, AVE/AOE, RVE/ROE by window.
    pub const Drift: ViewKind = ViewKind("drift");
    /// The 16-combination ATE matrix and RTE by window.
    pub const Position: ViewKind = ViewKind("position");
    /// GT and chosen combinations as 3D curves, the body pose at the cursor.
    pub const Trajectory: ViewKind = ViewKind("trajectory");
    /// Mean provided biases of every loaded sequence, outliers highlighted.
    pub const Biases: ViewKind = ViewKind("biases");
    /// Every calibrator set on each sequence: bias removed, AOE, AVE, ATE, the published marks.
    pub const Compare: ViewKind = ViewKind("compare");
    /// Every table of the report, with Markdown, LaTeX and CSV export.
    pub const Tables: ViewKind = ViewKind("tables");
    /// The bias-outlier test over summaries of `driftlab eval --summary`, without raw data.
    pub const Fleet: ViewKind = ViewKind("fleet");
    /// Loaded calibrators, weights, training.
    pub const Calibrators: ViewKind = ViewKind("calibrators");
    /// Error-model sliders on a synthetic flight, every view live.
    pub const Teaching: ViewKind = ViewKind("teaching");
}

/// The panels after the figures in the view bar.
pub const PANELS: [ViewKind; 4] = [ViewKind::Tables, ViewKind::Fleet, ViewKind::Calibrators, ViewKind::Teaching];

impl ViewKind {
    /// Name on the command line (`driftlab export --figure NAME`) and in file names.
    pub fn key(self) -> &'static str {
        self.0
    }
}

impl std::fmt::Debug for ViewKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ViewKind({})", self.0)
    }
}

impl Serialize for ViewKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

/// Which of the four variants the figures draw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VariantToggles {
    /// RAW.
    pub raw: bool,
    /// NN.
    pub nn: bool,
    /// PB.
    pub pb: bool,
    /// PGT (and ground truth).
    pub pgt: bool,
}

impl Default for VariantToggles {
    fn default() -> Self {
        VariantToggles { raw: true, nn: true, pb: true, pgt: true }
    }
}

impl VariantToggles {
    /// Whether `variant` is drawn.
    pub fn shows(&self, variant: Variant) -> bool {
        match variant {
            Variant::Raw => self.raw,
            Variant::Nn => self.nn,
            Variant::Pb => self.pb,
            Variant::Pgt => self.pgt,
        }
    }
    /// The switch of `variant`.
    pub fn get_mut(&mut self, variant: Variant) -> &mut bool {
        match variant {
            Variant::Raw => &mut self.raw,
            Variant::Nn => &mut self.nn,
            Variant::Pb => &mut self.pb,
            Variant::Pgt => &mut self.pgt,
        }
    }
}

/// Everything the app remembers between runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// The view shown.
    pub view: ViewKind,
    /// Dark theme (otherwise light, the default: figures for paper).
    pub dark: bool,
    /// Variants drawn.
    pub variants: VariantToggles,
    /// Position combinations `(acc, gyro)` drawn in RTE and 3D.
    pub combos: Vec<(Variant, Variant)>,
    /// Recently opened files and folders, newest first.
    pub recent: Vec<PathBuf>,
    /// The selected sequence, by name.
    pub selected: Option<String>,
    /// Cursor speed and hover behaviour.
    pub cursor: TimeCursor,
    /// Size of exported PNGs on the screen preset, pixels.
    pub export_size: [u32; 2],
    /// The figure export's format and size (a print preset, or the pixels above).
    pub export: ExportChoice,
    /// Zoom of the whole interface (1.5 or more to project in a lecture).
    pub ui_scale: f32,
    /// How the biases view flags outliers: α and the bias examined.
    pub outlier_rule: OutlierRule,
    /// What the Noise (Allan) view analyses: the error X − PGT, or the signal (static recordings).
    pub allan_signal: AllanSignal,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            view: ViewKind::Signals,
            dark: false,
            variants: VariantToggles::default(),
            combos: vec![
                (Variant::Raw, Variant::Raw),
                (Variant::Pb, Variant::Pb),
                (Variant::Raw, Variant::Pgt),
                (Variant::Pgt, Variant::Raw),
            ],
            recent: Vec::new(),
            selected: None,
            cursor: TimeCursor::default(),
            export_size: [1600, 1000],
            export: ExportChoice::default(),
            ui_scale: 1.0,
            outlier_rule: OutlierRule::default(),
            allan_signal: AllanSignal::Error,
        }
    }
}

/// What the Export menu writes: a format and a size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExportChoice {
    /// PNG, SVG or PDF.
    pub format: FigureFormat,
    /// `screen` (the pixel size, screen fonts), or a print preset: `column`, `page`, `slide`.
    pub preset: ExportPreset,
}

impl Default for ExportChoice {
    fn default() -> Self {
        ExportChoice { format: FigureFormat::Png, preset: ExportPreset::Screen }
    }
}

/// The figure sizes the Export menu offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExportPreset {
    /// The PNG pixel size, laid out as on screen.
    Screen,
    /// One IEEE column (88 mm), 8 pt text.
    Column,
    /// The full page width (181 mm), 8 pt text.
    Page,
    /// A 16:9 slide.
    Slide,
}

impl ExportPreset {
    /// All of them, as the menu lists them.
    pub const ALL: [ExportPreset; 4] = [ExportPreset::Screen, ExportPreset::Column, ExportPreset::Page, ExportPreset::Slide];
    /// The key (`--preset` on the command line).
    pub fn key(self) -> &'static str {
        match self {
            ExportPreset::Screen => "screen",
            ExportPreset::Column => "column",
            ExportPreset::Page => "page",
            ExportPreset::Slide => "slide",
        }
    }
}

/// Most recent paths kept.
pub const MAX_RECENT: usize = 10;

impl Settings {
    /// Puts `path` first in the recent list.
    pub fn remember(&mut self, path: PathBuf) {
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(MAX_RECENT);
    }
    /// Adds or removes the combination `(acc, gyro)`.
    pub fn toggle_combo(&mut self, acc: Variant, gyro: Variant) {
        match self.combos.iter().position(|&c| c == (acc, gyro)) {
            Some(i) => {
                self.combos.remove(i);
            }
            None => self.combos.push((acc, gyro)),
        }
    }
}

/// A figure file's format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FigureFormat {
    /// A raster image (the wgpu renderer's pixels).
    Png,
    /// Vector: text as text, lines as paths, cells as rectangles.
    Svg,
    /// Vector, the fonts embedded (from the SVG).
    Pdf,
}

impl FigureFormat {
    /// All three, as the Export menu lists them.
    pub const ALL: [FigureFormat; 3] = [FigureFormat::Png, FigureFormat::Svg, FigureFormat::Pdf];
    /// The format of a file named `path` (by its extension, any case).
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?;
        Self::ALL.into_iter().find(|f| f.extension().eq_ignore_ascii_case(ext))
    }
    /// File extension.
    pub fn extension(self) -> &'static str {
        match self {
            FigureFormat::Png => "png",
            FigureFormat::Svg => "svg",
            FigureFormat::Pdf => "pdf",
        }
    }
    /// Button text.
    pub fn name(self) -> &'static str {
        match self {
            FigureFormat::Png => "PNG",
            FigureFormat::Svg => "SVG",
            FigureFormat::Pdf => "PDF",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_round_trip_through_json() {
        let mut s = Settings::default();
        s.remember(PathBuf::from("a"));
        s.remember(PathBuf::from("b"));
        s.remember(PathBuf::from("a"));
        s.toggle_combo(Variant::Nn, Variant::Nn);
        let json = serde_json::to_string(&s).expect("serialise");
        let back: Settings = serde_json::from_str(&json).expect("parse");
        assert_eq!(back, s);
        assert_eq!(back.recent, vec![PathBuf::from("a"), PathBuf::from("b")]);
        let partial: Settings = serde_json::from_str(r#"{"dark": true}"#).expect("old settings still load");
        assert!(partial.dark);
        assert_eq!(partial.view, ViewKind::Signals);
    }

    #[test]
    fn view_keys_round_trip() {
        for v in ViewKind::ALL {
            assert_eq!(ViewKind::from_key(v.key()), Some(v));
        }
    }
}

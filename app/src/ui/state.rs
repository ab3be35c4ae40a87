//! The app's settings: plain serde data that eframe persistence saves between runs (with the
//! window and panel layout, which egui keeps itself).

use std::path::PathBuf;

use driftlab_engine::allan::AllanSignal;
use driftlab_engine::outliers::OutlierRule;
use driftlab_engine::Variant;
use serde::{Deserialize, Serialize};

use super::cursor::TimeCursor;

/// The figures and panels of the app, in the order of the view bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViewKind {
    /// Acceleration and angular rate per axis over time.
    Signals,
    /// Error densities of X − PGT per axis, with mean and variance.
    Density,
    /// Allan deviation of X − PGT per sensor and axis, with the fitted noise parameters.
    Allan,
    /// Velocity and orientation drift: over time, AVE/AOE, RVE/ROE by window.
    Drift,
    /// The 16-combination ATE matrix and RTE by window.
    Position,
    /// GT and chosen combinations as 3D curves, the body pose at the cursor.
    Trajectory,
    /// Mean provided biases of every loaded sequence, outliers highlighted.
    Biases,
    /// Every table of the report, with Markdown, LaTeX and CSV export.
    Tables,
    /// Loaded calibrators, weights, training.
    Calibrators,
    /// Error-model sliders on a synthetic flight, every view live.
    Teaching,
}

impl ViewKind {
    /// All views, in the order of the view bar.
    pub const ALL: [ViewKind; 10] = [
        ViewKind::Signals,
        ViewKind::Density,
        ViewKind::Allan,
        ViewKind::Drift,
        ViewKind::Position,
        ViewKind::Trajectory,
        ViewKind::Biases,
        ViewKind::Tables,
        ViewKind::Calibrators,
        ViewKind::Teaching,
    ];
    /// The figures that can be exported to PNG (headless and from the window).
    pub const FIGURES: [ViewKind; 7] = [
        ViewKind::Signals,
        ViewKind::Density,
        ViewKind::Allan,
        ViewKind::Drift,
        ViewKind::Position,
        ViewKind::Trajectory,
        ViewKind::Biases,
    ];

    /// Title in the view bar.
    pub fn title(self) -> &'static str {
        match self {
            ViewKind::Signals => "Signals",
            ViewKind::Density => "Error density",
            ViewKind::Allan => "Noise (Allan)",
            ViewKind::Drift => "Velocity & orientation",
            ViewKind::Position => "Position",
            ViewKind::Trajectory => "3D trajectory",
            ViewKind::Biases => "Sequences & biases",
            ViewKind::Tables => "Tables",
            ViewKind::Calibrators => "Calibrators",
            ViewKind::Teaching => "Teaching",
        }
    }
    /// Name on the command line (`driftlab export --figure NAME`) and in file names.
    pub fn key(self) -> &'static str {
        match self {
            ViewKind::Signals => "signals",
            ViewKind::Density => "density",
            ViewKind::Allan => "allan",
            ViewKind::Drift => "drift",
            ViewKind::Position => "position",
            ViewKind::Trajectory => "trajectory",
            ViewKind::Biases => "biases",
            ViewKind::Tables => "tables",
            ViewKind::Calibrators => "calibrators",
            ViewKind::Teaching => "teaching",
        }
    }
    /// The view named `key`.
    pub fn from_key(key: &str) -> Option<ViewKind> {
        ViewKind::ALL.into_iter().find(|v| v.key() == key)
    }
    /// Whether the view draws over time (and so follows the time cursor).
    pub fn is_time_view(self) -> bool {
        matches!(self, ViewKind::Signals | ViewKind::Drift | ViewKind::Trajectory | ViewKind::Teaching)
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
    /// Size of exported PNGs, pixels.
    pub export_size: [u32; 2],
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
            ui_scale: 1.0,
            outlier_rule: OutlierRule::default(),
            allan_signal: AllanSignal::Error,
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

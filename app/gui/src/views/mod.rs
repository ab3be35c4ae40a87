//! The figures and panels: small structs with a `ui()` method, each drawing from the engine's
//! numbers for the selected sequence (or all of them) and the shared time cursor.

//!
//! The figures are registered below ([`register_figures!`]): a figure is one module here with
//! a `pub const FIGURE: FigureDef` and a [`FigureView`], and its one line in that list. The
//! window's view bar, the Export menu, `driftlab export` (PNG, SVG, PDF, CSV) and the figure set
//! all iterate [`FIGURES`].

/// Declares each figure's module and lists its [`FigureDef`] in [`FIGURES`], in this order
/// (the view bar's).
macro_rules! register_figures {
    ($($figure:ident),* $(,)?) => {
        $(pub mod $figure;)*
        /// Every figure, in the order of the view bar.
        pub const FIGURES: &[FigureDef] = &[$($figure::FIGURE),*];
    };
}

register_figures! {
    signals,
    density,
    allan,
    drift,
    position,
    trajectory,
    biases,
    compare,
}

// The panels, drawn by the app itself.

use std::time::Duration;

use driftlab_engine::{Sensor, Variant};
use egui::{Color32, RichText, Ui, Vec2};

use crate::model::cursor::TimeCursor;
use crate::model::state::{Settings, ViewKind, PANELS};
use crate::model::workspace::{SequenceData, Workspace};
use crate::plot::variant_color;

/// A figure: what the window, the exports and the figure set need to know of it.
pub struct FigureDef {
    /// Stable name: `driftlab export --figure KEY`, file names, saved settings.
    pub key: &'static str,
    /// Title in the view bar.
    pub title: &'static str,
    /// Whether it draws over time (and so follows the time cursor).
    pub time_view: bool,
    /// A fresh view (its caches, its camera): one lives in the window, one per export.
    pub new_view: fn() -> Box<dyn FigureView>,
    /// The numbers behind the figure of sequence `selected` as drawn with `settings`, as CSV.
    pub csv: fn(ws: &Workspace, selected: usize, settings: &Settings) -> Option<String>,
}

/// The figure named `key`.
pub fn figure(key: &str) -> Option<&'static FigureDef> {
    FIGURES.iter().find(|f| f.key == key)
}

/// A figure's view: draws it, and says whether work for it runs on a worker.
pub trait FigureView: std::any::Any {
    /// Draws the figure of `ctx.data` (alone, without controls, when `ctx.export`).
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>);
    /// Whether a worker computes for it.
    fn busy(&self) -> bool {
        false
    }
    /// Waits (up to `timeout`) for its workers (tests and headless use).
    fn wait(&mut self, _timeout: Duration) {}
}

/// One view of every registered figure, in the registry's order (each keeps its caches and
/// camera).
pub struct Views {
    figures: Vec<Box<dyn FigureView>>,
}

impl Default for Views {
    fn default() -> Self {
        Views { figures: FIGURES.iter().map(|f| (f.new_view)()).collect() }
    }
}

impl Views {
    /// The view of the figure named `key`.
    pub fn get_mut(&mut self, key: &str) -> Option<&mut (dyn FigureView + 'static)> {
        let i = FIGURES.iter().position(|f| f.key == key)?;
        Some(self.figures[i].as_mut())
    }
    /// The view of type `T` (the Allan view's cache, for the app and tests).
    pub fn find<T: FigureView>(&self) -> Option<&T> {
        self.figures.iter().find_map(|v| (v.as_ref() as &dyn std::any::Any).downcast_ref::<T>())
    }
    /// The Noise (Allan) view, with the reports it computed.
    pub fn allan(&self) -> &allan::AllanView {
        self.find().expect("the Allan figure is registered")
    }
    /// Whether any view's worker is computing.
    pub fn busy(&self) -> bool {
        self.figures.iter().any(|v| v.busy())
    }
    /// Waits for every view's workers.
    pub fn wait(&mut self, timeout: Duration) {
        for v in &mut self.figures {
            v.wait(timeout);
        }
    }
    /// Draws figure `kind` of sequence `selected` (the panels are the app's); `export`: the
    /// figure alone, for a file (no controls, no hints).
    #[allow(clippy::too_many_arguments)]
    pub fn figure_ui(
        &mut self,
        kind: ViewKind,
        ui: &mut Ui,
        ws: &Workspace,
        selected: &mut usize,
        settings: &mut Settings,
        cursor: &mut TimeCursor,
        export: bool,
    ) {
        let Some(data) = ws.entries.get(*selected).cloned() else {
            ui.label("No sequence loaded.");
            return;
        };
        if let Some(view) = self.get_mut(kind.key()) {
            view.ui(ui, &mut ViewCtx { data: &data, selected, workspace: ws, settings, cursor, export, print: false });
        }
    }
}

/// What a view draws from and may change: the selected sequence, all sequences, the settings
/// and the time cursor.
pub struct ViewCtx<'a> {
    /// The selected sequence.
    pub data: &'a SequenceData,
    /// Index of the selected sequence in `workspace` (a view may change it).
    pub selected: &'a mut usize,
    /// Every loaded sequence.
    pub workspace: &'a Workspace,
    /// Settings: variants drawn, combinations chosen, theme.
    pub settings: &'a mut Settings,
    /// The shared time cursor.
    pub cursor: &'a mut TimeCursor,
    /// Drawn for an exported figure: the figure alone, without the window's controls and hints.
    pub export: bool,
    /// Drawn for print (an export at a paper size): where the width is a column's, a figure
    /// leaves out what belongs in the paper's tables and caption (tables beside the plots, long
    /// notes), so that its plots keep their size.
    pub print: bool,
}

impl ViewCtx<'_> {
    /// Whether the dark theme is on (PGT and ground truth then light grey).
    pub fn dark(&self) -> bool {
        self.settings.dark
    }
    /// Whether `ui` is too narrow, for print, to hold a table or note beside or above the plots
    /// (a column, not a page).
    pub fn print_narrow(&self, ui: &Ui) -> bool {
        self.print && ui.available_width() < PRINT_WIDE
    }
}

/// The figure's title line: what it shows, for which sequence.
pub fn figure_title_ui(ui: &mut Ui, title: &str, sequence: &str) {
    ui.horizontal(|ui| {
        ui.label(RichText::new(title).heading().strong());
        ui.label(RichText::new(format!("— {sequence}")).heading());
    });
}

/// A row one line high and `width` wide, each text centred over its span `(left, width)`: an
/// exact height, so that the plots get the rest.
pub fn text_row_ui(ui: &mut Ui, width: f32, texts: &[((f32, f32), RichText)]) {
    let (rect, _) = ui.allocate_exact_size(Vec2::new(width, ui.text_style_height(&egui::TextStyle::Body)), egui::Sense::hover());
    for ((left, w), text) in texts {
        let galley = egui::WidgetText::from(text.clone()).into_galley(ui, Some(egui::TextWrapMode::Extend), *w, egui::TextStyle::Body);
        let pos = egui::pos2(rect.left() + left + (w - galley.size().x) / 2.0, rect.center().y - galley.size().y / 2.0);
        ui.painter().galley(pos, galley, ui.visuals().text_color());
    }
}

/// One entry of a figure's key in a wrapping row: a 24-point swatch `draw` paints, then
/// `label`; the two go to the next line together, never apart.
pub fn key_entry_ui(ui: &mut Ui, label: &str, draw: &dyn Fn(&egui::Painter, egui::Rect)) {
    let galley = egui::WidgetText::from(label).into_galley(ui, Some(egui::TextWrapMode::Extend), f32::INFINITY, egui::TextStyle::Body);
    if 24.0 + ui.spacing().item_spacing.x + galley.size().x > ui.available_size_before_wrap().x {
        ui.end_row();
    }
    let (rect, _) = ui.allocate_exact_size(Vec2::new(24.0, 14.0), egui::Sense::hover());
    draw(ui.painter(), rect);
    ui.add(egui::Label::new(label).wrap_mode(egui::TextWrapMode::Extend));
    ui.add_space(8.0);
}

/// A colour key of the variants: a swatch and the name of each drawn variant, and why an absent
/// one is absent (e.g. "NN: no calibrator loaded").
pub fn variant_key_ui(ui: &mut Ui, variants: &[Variant], dark: bool, missing: &dyn Fn(Variant) -> Option<String>) {
    ui.horizontal_wrapped(|ui| {
        for &v in variants {
            let why = missing(v);
            let (rect, _) = ui.allocate_exact_size(Vec2::new(26.0, 12.0), egui::Sense::hover());
            let color = if why.is_some() { ui.visuals().weak_text_color() } else { variant_color(v, dark) };
            // The swatch is drawn as the lines are: width and dash of the variant.
            let stroke = egui::Stroke::new(crate::plot::variant_width(v).max(1.5), color);
            let ends = [rect.left_center(), rect.right_center()];
            if v == Variant::Pb {
                ui.painter().extend(egui::Shape::dashed_line(&ends, stroke, 6.0, 3.0));
            } else {
                ui.painter().line_segment(ends, stroke);
            }
            match why {
                Some(why) => ui.label(RichText::new(format!("{}: {why}", v.label())).weak()),
                None => ui.label(RichText::new(v.label()).strong()),
            };
            ui.add_space(10.0);
        }
    });
}

/// The reason `variant` of `sensor` is absent in `data`, if it is.
pub fn why_missing(data: &SequenceData, sensor: Sensor, variant: Variant) -> Option<String> {
    match &data.prepared {
        None if data.from_report() => {
            let stats = match sensor {
                Sensor::Gyro => &data.evaluation.signals.gyro,
                Sensor::Acc => &data.evaluation.signals.acc,
            };
            (variant != Variant::Pgt && stats.get(variant).is_none())
                .then(|| stats.missing.get(&variant).cloned().unwrap_or_else(|| "not in the report".into()))
        }
        None => Some(data.evaluation.unavailable.clone().unwrap_or_else(|| "no IMU data".into())),
        Some(p) => p.signal(sensor, variant).is_none().then(|| p.why_missing(sensor, variant).unwrap_or("unavailable").to_string()),
    }
}

/// Placeholder where a figure needs IMU data the sequence does not have.
pub fn unavailable_ui(ui: &mut Ui, data: &SequenceData, what: &str) {
    ui.add_space(40.0);
    if data.from_report() {
        ui.vertical_centered(|ui| {
            ui.label(RichText::new(format!("{what} needs the time series, which a report does not hold")).heading());
            ui.label(format!(
                "{} was opened from an evaluation report (JSON): its numbers are in “Error density”, “Position”, “Tables” and “Sequences & biases”. Open the sequence itself (its EuRoC .zip) to draw this figure.",
                data.name()
            ));
        });
        return;
    }
    ui.vertical_centered(|ui| {
        ui.label(RichText::new(format!("{what} needs IMU data")).heading());
        ui.label(format!(
            "{} has ground truth only ({}). Its provided biases are in “Sequences & biases”.",
            data.name(),
            data.evaluation.unavailable.as_deref().unwrap_or("no IMU data")
        ));
    });
}

/// Says that `what` needs ground truth, which `data` (an IMU-only recording) lacks, and what
/// draws without it; `true` when so, and the caller draws nothing else.
pub fn needs_truth_ui(ui: &mut Ui, data: &SequenceData, what: &str) -> bool {
    let Some(why) = data.evaluation.no_ground_truth.as_deref() else { return false };
    ui.add_space(40.0);
    ui.vertical_centered(|ui| {
        ui.label(RichText::new(format!("{what} needs ground truth")).heading());
        ui.label(format!(
            "{} is an IMU-only recording ({why}). Without ground truth: “Signals” (RAW and each calibrator's output), “Allan deviation” (of the signal X), “Velocity & orientation” (orientation dead-reckoned, unverifiable) and “Calibrators” (what each removed).",
            data.name()
        ));
    });
    true
}

/// Lays out `rows × cols` equal cells filling the available space, calling `cell(ui, row, col, size)`.
pub fn grid_cells_ui(ui: &mut Ui, rows: usize, cols: usize, reserve_h: f32, mut cell: impl FnMut(&mut Ui, usize, usize, Vec2)) {
    let spacing = ui.spacing().item_spacing;
    let avail = ui.available_size();
    // Floors small enough for a print column's canvas.
    let w = ((avail.x - spacing.x * (cols as f32 - 1.0)) / cols as f32).max(80.0);
    let h = ((avail.y - reserve_h - spacing.y * (rows as f32 - 1.0)) / rows as f32).max(70.0);
    for r in 0..rows {
        ui.horizontal(|ui| {
            for c in 0..cols {
                ui.vertical(|ui| {
                    ui.set_width(w);
                    cell(ui, r, c, Vec2::new(w, h));
                });
            }
        });
    }
}

/// Six panels, one per sensor (`rows`) and axis, each titled "<quantity> <axis>", with a table
/// column on the right (`table_w` at most, or `table_frac` of the width; none at 0): `cell(ui, sensor,
/// axis, plot_size)` draws a panel's plot below its title, `table(ui)` the column.
pub fn panels_beside_table_ui(
    ui: &mut Ui,
    rows: [Sensor; 2],
    table_w: f32,
    table_frac: f32,
    mut cell: impl FnMut(&mut Ui, Sensor, usize, Vec2),
    table: impl FnOnce(&mut Ui),
) {
    let table_w = table_w.min(ui.available_width() * table_frac);
    ui.horizontal_top(|ui| {
        // No table (print): the plots take the width, less room for the last x label's overhang.
        let plots_w = if table_w > 0.0 { ui.available_width() - table_w - 12.0 } else { ui.available_width() - 10.0 };
        let h = ui.available_height();
        ui.vertical(|ui| {
            ui.set_width(plots_w);
            ui.set_height(h);
            grid_cells_ui(ui, 2, 3, 4.0, |ui, r, c, size| {
                let sensor = rows[r];
                ui.label(RichText::new(format!("{} {}", sensor.quantity(), AXES[c])).strong());
                cell(ui, sensor, c, Vec2::new(size.x, size.y - 22.0));
            });
        });
        if table_w > 0.0 {
            ui.separator();
            ui.vertical(|ui| {
                ui.set_width(table_w);
                table(ui);
            });
        }
    });
}

/// Width (egui points) from which a print figure has room for its tables: a page's, not a column's.
pub const PRINT_WIDE: f32 = 600.0;

/// `n` and `noun`, plural unless one: "1 sequence", "11 sequences".
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A number as the tables print it (four significant digits), `—` when absent.
pub fn number(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_string(), driftlab_engine::report::format_number)
}

/// Bold text in a variant's colour, as table row headers use.
pub fn variant_label(v: Variant, dark: bool) -> RichText {
    RichText::new(v.label()).strong().color(variant_color(v, dark))
}

/// Highlight colour of outliers (Okabe–Ito orange).
pub const OUTLIER: Color32 = Color32::from_rgb(0xE6, 0x9F, 0x00);

/// Badge colour of in-sample NN (Okabe–Ito reddish purple, darkened for white text).
pub const IN_SAMPLE: Color32 = Color32::from_rgb(0x9E, 0x4F, 0x7F);

/// Axis names.
pub const AXES: [&str; 3] = ["x", "y", "z"];

const N_FIGURES: usize = FIGURES.len();

/// The registry's half of [`ViewKind`]: which views are figures, their titles, the keys read back.
impl ViewKind {
    /// The figures (exportable to PNG, SVG, PDF and CSV), in the registry's order.
    pub const FIGURES: [ViewKind; N_FIGURES] = {
        let mut out = [ViewKind(""); N_FIGURES];
        let mut i = 0;
        while i < N_FIGURES {
            out[i] = ViewKind(FIGURES[i].key);
            i += 1;
        }
        out
    };
    /// All views, in the order of the view bar: the figures, then the panels.
    pub const ALL: [ViewKind; N_FIGURES + PANELS.len()] = {
        let mut out = [ViewKind(""); N_FIGURES + PANELS.len()];
        let mut i = 0;
        while i < N_FIGURES + PANELS.len() {
            out[i] = if i < N_FIGURES { ViewKind::FIGURES[i] } else { PANELS[i - N_FIGURES] };
            i += 1;
        }
        out
    };

    /// The registry's entry of this view, if it is a figure.
    pub fn figure(self) -> Option<&'static FigureDef> {
        figure(self.0)
    }
    /// Title in the view bar.
    pub fn title(self) -> &'static str {
        match self {
            ViewKind::Tables => "Tables",
            ViewKind::Fleet => "Fleet",
            ViewKind::Calibrators => "Calibrators",
            ViewKind::Teaching => "Teaching",
            _ => self.figure().map_or(self.0, |f| f.title),
        }
    }
    /// The view named `key`.
    pub fn from_key(key: &str) -> Option<ViewKind> {
        ViewKind::ALL.into_iter().find(|v| v.key() == key)
    }
    /// Whether the view draws over time (and so follows the time cursor).
    pub fn is_time_view(self) -> bool {
        self == ViewKind::Teaching || self.figure().is_some_and(|f| f.time_view)
    }
}

impl<'de> serde::Deserialize<'de> for ViewKind {
    /// A key no longer known (a figure since removed) reads as the first view, so that the
    /// rest of the saved settings still load.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let key = <String as serde::Deserialize>::deserialize(d)?;
        Ok(ViewKind::from_key(&key).unwrap_or(ViewKind::ALL[0]))
    }
}

//! The figures and panels: small structs with a `ui()` method, each drawing from the engine's
//! numbers for the selected sequence (or all of them) and the shared time cursor.

pub mod allan;
pub mod biases;
pub mod calibrators;
pub mod density;
pub mod drift;
pub mod position;
pub mod signals;
pub mod tables;
pub mod teaching;
pub mod trajectory;

use driftlab_engine::{Sensor, Variant};
use egui::{Color32, RichText, Ui, Vec2};

use super::cursor::TimeCursor;
use super::plot::variant_color;
use super::state::Settings;
use super::workspace::{SequenceData, Workspace};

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
}

impl ViewCtx<'_> {
    /// Whether the dark theme is on (PGT and ground truth then light grey).
    pub fn dark(&self) -> bool {
        self.settings.dark
    }
}

/// The figure's title line: what it shows, for which sequence.
pub fn figure_title_ui(ui: &mut Ui, title: &str, sequence: &str) {
    ui.horizontal(|ui| {
        ui.label(RichText::new(title).heading().strong());
        ui.label(RichText::new(format!("— {sequence}")).heading());
    });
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
            let stroke = egui::Stroke::new(crate::ui::plot::variant_width(v).max(1.5), color);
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

/// Lays out `rows × cols` equal cells filling the available space, calling `cell(ui, row, col, size)`.
pub fn grid_cells_ui(ui: &mut Ui, rows: usize, cols: usize, reserve_h: f32, mut cell: impl FnMut(&mut Ui, usize, usize, Vec2)) {
    let spacing = ui.spacing().item_spacing;
    let avail = ui.available_size();
    let w = ((avail.x - spacing.x * (cols as f32 - 1.0)) / cols as f32).max(120.0);
    let h = ((avail.y - reserve_h - spacing.y * (rows as f32 - 1.0)) / rows as f32).max(110.0);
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
/// column on the right (`table_w` at most, or `table_frac` of the width): `cell(ui, sensor,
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
        let plots_w = ui.available_width() - table_w - 12.0;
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
        ui.separator();
        ui.vertical(|ui| {
            ui.set_width(table_w);
            table(ui);
        });
    });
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

//! What every figure shares: the variant colours, and time plots driven by the one time cursor
//! (the decimation of long lines is [`crate::plot::decimate`]'s).
//!
//! Drawing rules, so that no series hides another: lines are drawn RAW, NN, PB, PGT, each one
//! narrower than the one before ([`variant_width`]), so a variant covered by the next still
//! shows as a rim on both sides, and PB is dashed ([`variant_style`]) so that NN, which is often
//! right under it, shows through its gaps; the ground truth is a wide band in its own grey under
//! everything. Legends are not drawn inside plots: each figure has its key above the plots.

pub mod decimate;

use std::cell::Cell;

use driftlab_engine::{style, Variant};
use egui::{Color32, Id, Stroke};
use egui_plot::{GridMark, Line, LineStyle, Plot, PlotBounds, PlotPoint, PlotResponse, PlotUi, VLine};

use crate::model::cursor::TimeCursor;

/// Colour of `variant` (Okabe–Ito: RAW vermillion, NN blue, PB bluish green, PGT black, or
/// light grey on a dark background).
pub fn variant_color(variant: Variant, dark: bool) -> Color32 {
    let [r, g, b] = style::variant_rgb_on(variant, dark);
    Color32::from_rgb(r, g, b)
}

/// Colour of ground truth: a grey no variant uses, drawn as a wide band ([`TRUTH_WIDTH`]).
pub fn truth_color(dark: bool) -> Color32 {
    let [r, g, b] = style::ground_truth_rgb(dark);
    Color32::from_rgb(r, g, b)
}

/// Width of the ground truth's band, points: wider than any estimate drawn over it.
pub const TRUTH_WIDTH: f32 = 5.0;

/// Colour of the time cursor and of what is drawn at it (Okabe–Ito reddish purple).
pub fn cursor_color() -> Color32 {
    let [r, g, b] = style::CURSOR.to_array();
    Color32::from_rgb(r, g, b)
}

/// Line width of `variant` in overlaid plots: each narrower than the one drawn before it.
pub fn variant_width(variant: Variant) -> f32 {
    match variant {
        Variant::Raw => 3.0,
        Variant::Nn => 2.2,
        Variant::Pb => 1.6,
        Variant::Pgt => 1.0,
    }
}

/// Line style of `variant`: PB dashed so that what is under it shows through.
pub fn variant_style(variant: Variant) -> LineStyle {
    match variant {
        Variant::Pb => LineStyle::Dashed { length: 7.0 },
        _ => LineStyle::Solid,
    }
}

/// A line of `variant` by the drawing rules above.
pub fn variant_line<'a>(variant: Variant, points: Vec<PlotPoint>, dark: bool) -> Line<'a> {
    line(variant.label(), points, variant_color(variant, dark), variant_width(variant)).style(variant_style(variant))
}

/// The colour of the `k`-th calibrator compared (the report's order; Okabe–Ito, no yellow,
/// which white paper loses): the same in the comparison and the signals.
pub fn calibrator_color(k: usize) -> Color32 {
    let [r, g, b] = [
        style::BLUE.to_array(),
        style::EXTRA[0],
        style::BLUISH_GREEN.to_array(),
        style::EXTRA[3],
        style::EXTRA[1],
        style::VERMILLION.to_array(),
    ][k % 6];
    Color32::from_rgb(r, g, b)
}

/// The ground truth's band.
pub fn truth_line<'a>(points: Vec<PlotPoint>, dark: bool) -> Line<'a> {
    line("GT", points, truth_color(dark), TRUTH_WIDTH)
}

/// Colour of a position combination (acceleration `acc`, angular rate `gyro`): the hue of the
/// acceleration variant, a shade of it for the angular-rate variant (see `driftlab_engine::style`).
pub fn combo_color(acc: Variant, gyro: Variant, dark: bool) -> Color32 {
    let [r, g, b] = style::Palette::for_background(dark).combo(acc, gyro).to_array();
    Color32::from_rgb(r, g, b)
}

/// Whether a combination is drawn dashed: where its two variants differ.
pub fn combo_dashed(acc: Variant, gyro: Variant) -> bool {
    acc != gyro
}

/// The line of a combination, solid or dashed.
pub fn combo_line<'a>(acc: Variant, gyro: Variant, points: Vec<PlotPoint>, dark: bool) -> Line<'a> {
    let l = line(&combo_label(acc, gyro), points, combo_color(acc, gyro, dark), 1.8);
    if combo_dashed(acc, gyro) {
        l.style(LineStyle::Dashed { length: 9.0 })
    } else {
        l
    }
}

/// Width (points) under which a plot is narrow (a third of a print column): its x axis labels
/// its ticks closer together than egui_plot's 60 points, which would leave none.
pub const NARROW_PLOT: f32 = 160.0;

/// The x axis of a narrow plot: `label`, ticks by `fmt`, labels from `min_spacing` points apart.
pub fn narrow_x_axis<'a>(
    label: String,
    fmt: impl Fn(GridMark, &std::ops::RangeInclusive<f64>) -> String + 'a,
    min_spacing: f32,
) -> Vec<egui_plot::AxisHints<'a>> {
    vec![egui_plot::AxisHints::new_x().label(label).formatter(fmt).label_spacing(min_spacing..=min_spacing * 1.3)]
}

/// A key entry drawn as the series is: a short line of `color`, `width`, dashed or not.
pub fn key_swatch_ui(ui: &mut egui::Ui, label: &str, color: Color32, width: f32, dashed: bool) {
    // In a wrapping row, the swatch goes to the next line with its label, not without it.
    if ui.layout().main_wrap {
        let galley = egui::WidgetText::from(label).into_galley(ui, Some(egui::TextWrapMode::Extend), f32::INFINITY, egui::TextStyle::Body);
        if 26.0 + ui.spacing().item_spacing.x + galley.size().x > ui.available_size_before_wrap().x {
            ui.end_row();
        }
    }
    let (rect, _) = ui.allocate_exact_size(egui::Vec2::new(26.0, 12.0), egui::Sense::hover());
    let stroke = Stroke::new(width, color);
    let (a, b) = (rect.left_center(), rect.right_center());
    if dashed {
        ui.painter().extend(egui::Shape::dashed_line(&[a, b], stroke, 6.0, 3.0));
    } else {
        ui.painter().line_segment([a, b], stroke);
    }
    // One entry is never broken across lines.
    ui.add(egui::Label::new(label).wrap_mode(egui::TextWrapMode::Extend));
    ui.add_space(8.0);
}

/// `"acc RAW · gyro PB"`: how figures name a combination.
pub fn combo_label(acc: Variant, gyro: Variant) -> String {
    format!("acc {} · gyro {}", acc.label(), gyro.label())
}

/// The link group of every time plot: one hover line (the range is the cursor's, not linked).
pub fn time_link() -> Id {
    Id::unique("driftlab-time-axis")
}

/// A plot over time: x in seconds. Its bounds are set every frame from the cursor's range and
/// the data in it ([`time_plot_overlay`]), so egui_plot's own pan, zoom and memory are off; the
/// wheel and double-click act on the shared range instead ([`time_plot_interaction`]).
pub fn time_plot<'a>(id_salt: &str, y_label: &str) -> Plot<'a> {
    static_plot(id_salt)
        .link_cursor(time_link(), [true, false])
        .x_axis_label("time [s]")
        .y_axis_label(y_label.to_string())
        .x_grid_spacer(nice_grid_spacer)
        .y_grid_spacer(nice_grid_spacer)
        .x_axis_formatter(step_ticks)
        .y_axis_formatter(step_ticks)
        .cursor_color(hover_color())
}

/// A figure that does not follow time (densities, window lengths, the top view): fixed bounds,
/// no pan or zoom, so the wheel cannot push its data out of sight.
pub fn static_plot<'a>(id_salt: &str) -> Plot<'a> {
    let plot = Plot::new(id_salt);
    let plot = if printing() {
        // egui_plot labels a tick only 60 points (x) or 20 points (y) from the next: on a print
        // canvas a plot is a hundred points wide, which left one label per axis. Labels still
        // never overlap (egui_plot skips one its text does not fit).
        plot.custom_x_axes(vec![egui_plot::AxisHints::new_x().label_spacing(32.0..=40.0)])
            .custom_y_axes(vec![egui_plot::AxisHints::new_y().label_spacing(12.0..=16.0)])
    } else {
        plot
    };
    plot.allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_axis_zoom_drag(false)
        .allow_double_click_reset(false)
        .y_axis_min_width(48.0)
}

thread_local! {
    /// Whether the frame being drawn is a figure for print. Plots are built before they get a
    /// `Ui` to ask, and an offscreen export draws on the calling thread.
    static PRINT: Cell<bool> = const { Cell::new(false) };
}

/// Whether the frame being drawn is a figure for print (see [`with_print`]).
pub fn printing() -> bool {
    PRINT.with(Cell::get)
}

/// Runs `draw` with plots laid out for print (or not), then restores the window's.
pub fn with_print<R>(print: bool, draw: impl FnOnce() -> R) -> R {
    let before = PRINT.with(|p| p.replace(print));
    let out = draw();
    PRINT.with(|p| p.set(before));
    out
}

/// A key entry of the combination `(acc, gyro)`, drawn as its line is drawn.
pub fn combo_swatch_ui(ui: &mut egui::Ui, acc: Variant, gyro: Variant, dark: bool) {
    key_swatch_ui(ui, &combo_label(acc, gyro), combo_color(acc, gyro, dark), 2.0, combo_dashed(acc, gyro));
}

/// The hover line: thin, dashed-looking grey, unlike the solid purple time cursor.
pub fn hover_color() -> Color32 {
    Color32::from_gray(140).gamma_multiply(0.7)
}

/// The y extent of the lines of a time plot, to fit its axis to what the range shows.
#[derive(Debug, Clone, Copy)]
pub struct YFit {
    lo: f64,
    hi: f64,
}

impl Default for YFit {
    fn default() -> Self {
        YFit { lo: f64::INFINITY, hi: f64::NEG_INFINITY }
    }
}

impl YFit {
    /// Takes in the points of `points` inside `x_range`.
    pub fn add(&mut self, points: &[PlotPoint], x_range: [f64; 2]) {
        for p in points.iter().filter(|p| p.x >= x_range[0] && p.x <= x_range[1] && p.y.is_finite()) {
            self.lo = self.lo.min(p.y);
            self.hi = self.hi.max(p.y);
        }
    }
    /// The y bounds: the extent plus 5 % either side (a flat line gets ±1 or ±5 % of itself).
    pub fn bounds(&self) -> Option<[f64; 2]> {
        if !self.lo.is_finite() {
            return None;
        }
        let span = self.hi - self.lo;
        let pad = if span > 1e-12 { 0.05 * span } else { (0.05 * self.hi.abs()).max(1e-3) };
        Some([self.lo - pad, self.hi + pad])
    }
}

/// Decimation columns of the plot being built: one per two pixels. Its minimum and maximum
/// draw the same band as per pixel under lines 1–3 pixels wide, and halve the points drawn:
/// `driftlab bench --ui` Signals 5.0 → 3.6 ms playing, p95 9.4 → 7.8 ms zooming.
pub fn columns(plot_ui: &PlotUi<'_>) -> usize {
    (plot_ui.response().rect.width().max(64.0) * plot_ui.ctx().pixels_per_point() / 2.0) as usize
}

/// Inside a time plot, after its lines: sets this frame's bounds (x: the cursor's range, y: the
/// data in it) and draws the time cursor, a solid purple line.
pub fn time_plot_overlay(plot_ui: &mut PlotUi<'_>, cursor: &TimeCursor, x_range: [f64; 2], fit: YFit) {
    let [y0, y1] = fit.bounds().unwrap_or([-1.0, 1.0]);
    plot_ui.set_plot_bounds(PlotBounds::from_min_max([x_range[0], y0], [x_range[1], y1]));
    plot_ui.vline(VLine::new("time cursor", cursor.t_s).stroke(Stroke::new(2.0, cursor_color())).allow_hover(false));
}

/// After a time plot: a click or a drag (or, when chosen, a plain hover) moves the cursor; the
/// wheel zooms every time plot's range about the pointer (shift-wheel or a horizontal wheel
/// pans it); a double-click shows the whole sequence.
pub fn time_plot_interaction<R>(response: &PlotResponse<R>, cursor: &mut TimeCursor) {
    let r = &response.response;
    let pos = if r.clicked() || r.dragged_by(egui::PointerButton::Primary) {
        r.interact_pointer_pos()
    } else if cursor.follow_hover && r.hovered() {
        r.hover_pos()
    } else {
        None
    };
    if let Some(pos) = pos {
        cursor.set(response.transform.value_from_position(pos).x);
    }
    if r.double_clicked() {
        cursor.reset_zoom();
    }
    let Some(hover) = r.hover_pos() else { return };
    let (scroll, zoom, shift) = r.ctx.input(|i| (i.smooth_scroll_delta, i.zoom_delta(), i.modifiers.shift));
    let duration = cursor.duration_s;
    if duration <= 0.0 {
        return;
    }
    let at = response.transform.value_from_position(hover).x;
    // egui turns ctrl-wheel and pinches into zoom_delta, and shift-wheel into a horizontal scroll.
    let (pan_px, zoom_px) = if shift { (scroll.x + scroll.y, 0.0) } else { (scroll.x, scroll.y) };
    if zoom != 1.0 {
        cursor.zoom_about(at, f64::from(zoom), duration);
    } else if zoom_px != 0.0 {
        cursor.zoom_about(at, f64::from(zoom_px * 0.004).exp(), duration);
    }
    if pan_px != 0.0 {
        let [t0, t1] = cursor.shown_range(duration);
        let per_px = (t1 - t0) / f64::from(r.rect.width().max(1.0));
        cursor.pan_by(-f64::from(pan_px) * per_px, duration);
    }
}

/// A line of `points` named `name` in `color`.
pub fn line<'a>(name: &str, points: Vec<PlotPoint>, color: Color32, width: f32) -> Line<'a> {
    Line::new(name.to_string(), egui_plot::PlotPoints::Owned(points)).color(color).width(width)
}

/// Axis labels of a base-10 logarithmic axis drawn as `log10(value)`: ticks at whole powers
/// read `0.001`, `0.1`, `1`, `100`…; others are hidden.
pub fn log10_ticks(mark: GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let v = mark.value;
    if (v - v.round()).abs() > 1e-9 {
        return String::new();
    }
    power_of_ten(v.round() as i32)
}

/// `10^e` written plainly (`0.001`, `1`, `1000`), or as `1e-6` beyond that.
pub fn power_of_ten(e: i32) -> String {
    match e {
        0..=5 => format!("{}", 10u64.pow(e as u32)),
        -4..=-1 => format!("{:.*}", (-e) as usize, 10f64.powi(e)),
        _ => format!("1e{e}"),
    }
}

/// The next "nice" step (1, 2, 5 × 10ᵏ) at or above `x`.
pub fn nice_step_at_least(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 || !x.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= x * (1.0 - 1e-9) {
            return m * p;
        }
    }
    10.0 * p
}

/// A tick label with as many decimals as its grid step needs (`0.5`, not `0` or `-0`).
pub fn step_ticks(mark: GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let decimals = (-mark.step_size.log10() - 1e-9).ceil().max(0.0) as usize;
    let s = format!("{:.*}", decimals, mark.value);
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// The factor and SI prefix that keep tick labels short (`−4`, not `−0.004`): milli or micro
/// where every value is below 0.1, so that a narrow panel still has room for several.
pub fn si_prefix(max_abs: f64) -> (f64, &'static str) {
    if max_abs >= 0.1 || max_abs == 0.0 || !max_abs.is_finite() {
        (1.0, "")
    } else if max_abs >= 1e-4 {
        (1e3, "m")
    } else {
        (1e6, "µ")
    }
}

/// A panel's x range and tick step for values spanning `lo..hi` on a plot `data_w` points wide:
/// the finest 1–2–5 step whose labels (as wide as `label_w` says) stand apart, about seven at
/// most and at least two (the range widened to the nearer next tick where it holds fewer), and
/// room inside the range for the outer labels, so that none reaches into the next panel
/// (egui_plot's 60 points between labels left narrow panels one).
pub fn tick_axis(lo: f64, hi: f64, data_w: f32, label_w: &dyn Fn(&str) -> f32) -> (f64, f64, f64) {
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.1 * lo.abs().max(1e-9) };
    let (mut lo, mut hi) = (lo - pad, hi + pad);
    let text = |v: f64, step: f64| step_ticks(GridMark { value: v, step_size: step }, &(v..=v));
    let width = |v: f64, step: f64| f64::from(label_w(&text(v, step)));
    let mut step = nice_step_at_least((hi - lo) / 20.0);
    // A few rounds settle it; the cap only guards a panel too narrow for two labels.
    for _ in 0..24 {
        let (a, b) = ((lo / step).ceil() * step, (hi / step).floor() * step);
        let points_per_value = f64::from(data_w) / (hi - lo);
        // Apart by a label and a gap, and no more than about seven to a panel.
        if step * points_per_value < (width(a, step).max(width(b, step)) + 6.0).max(f64::from(data_w) / 7.0) {
            step = nice_step_at_least(step * 1.5);
        } else if b - a < 0.5 * step {
            if lo - (a - step) < b + step - hi {
                lo = a - step;
            } else {
                hi = b + step;
            }
        } else {
            break;
        }
    }
    let (a, b) = ((lo / step).ceil() * step, (hi / step).floor() * step);
    let value_per_point = (hi - lo) / f64::from(data_w);
    (lo.min(a - 0.5 * width(a, step) * value_per_point), hi.max(b + 0.5 * width(b, step) * value_per_point), step)
}

/// The x axis of a [`tick_axis`] panel: every tick labelled (the step already keeps them apart)
/// in `font`, no title (the figure sets its quantity below a row of panels).
pub fn tick_axis_hints<'a>(font: egui::FontId) -> egui_plot::AxisHints<'a> {
    egui_plot::AxisHints::new_x().formatter(step_ticks).label_spacing(0.0..=1.0).tick_label_font(font)
}

/// A chart of `rows` rows, row i at y = i, against an x axis from `lo` to `hi` ticked every
/// `step` in `font` ([`tick_axis`]): fixed, no margin, nothing the wheel or a drag could move.
pub fn row_chart<'a>(id_salt: String, rows: usize, (lo, hi, step): (f64, f64, f64), font: egui::FontId) -> Plot<'a> {
    Plot::new(id_salt)
        .custom_x_axes(vec![tick_axis_hints(font)])
        .x_grid_spacer(move |input| marks_every(step, input.bounds))
        .y_grid_spacer(move |_| (0..rows).map(|i| GridMark { value: i as f64, step_size: 1.0 }).collect())
        .set_margin_fraction(egui::Vec2::ZERO)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_x(lo)
        .include_x(hi)
        .include_y(-0.5)
        .include_y(rows as f64 - 0.5)
}

/// Grid marks at every multiple of `step` within `bounds`: the ticks of [`tick_axis`].
pub fn marks_every(step: f64, (lo, hi): (f64, f64)) -> Vec<GridMark> {
    let (a, b) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
    (a..=b).map(|k| GridMark { value: k as f64 * step, step_size: step }).collect()
}

/// Grid lines at 1–2–5 steps (egui_plot's default jumps by tens, leaving axes with one label).
pub fn nice_grid_spacer(input: egui_plot::GridInput) -> Vec<GridMark> {
    // On a print canvas the plots are small: a coarser first step leaves labelled ticks where
    // egui_plot's 8-point grid would put them too close to label.
    let base = if printing() { 2.0 * input.base_step_size.abs() } else { input.base_step_size.abs() };
    let s1 = nice_step_at_least(base);
    // 1 → 5 → 10, 2 → 10 → 20, 5 → 10 → 50: the labelled steps stay uniform.
    let lead = (s1 / 10f64.powf(s1.log10().floor())).round();
    let s2 = if lead >= 5.0 { s1 * 2.0 } else { s1 * 5.0 / lead * if lead >= 2.0 { 2.0 } else { 1.0 } };
    let s3 = s1 * 10.0;
    let (lo, hi) = input.bounds;
    let mut marks = Vec::new();
    if hi.is_nan() || lo.is_nan() || hi <= lo || ((hi - lo) / s1) > 10_000.0 {
        return marks;
    }
    let mut k = (lo / s1).ceil();
    while k * s1 <= hi {
        let value = k * s1;
        let step_size = if (value / s3).round() * s3 == value || ((value / s3) - (value / s3).round()).abs() < 1e-9 {
            s3
        } else if ((value / s2) - (value / s2).round()).abs() < 1e-9 {
            s2
        } else {
            s1
        };
        marks.push(GridMark { value, step_size });
        k += 1.0;
    }
    marks
}

/// A plot of values over window lengths (RVE, ROE, RTE), y on a log scale; its key is outside.
pub fn window_plot<'a>(id_salt: &str, y_label: &str) -> Plot<'a> {
    static_plot(id_salt)
        .x_axis_label("window length [s]")
        .y_axis_label(format!("{y_label} (log scale)"))
        .y_axis_formatter(log10_ticks)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [5.0, 10.0, 30.0]))
        .label_formatter(|hover| match hover {
            egui_plot::HoverPosition::NearDataPoint { plot_name, position, .. } => {
                Some(format!("{plot_name}\n{:.0} s: {}", position.x, driftlab_engine::report::format_number(10f64.powf(position.y))))
            }
            egui_plot::HoverPosition::Elsewhere { .. } => None,
        })
}

/// Sets the bounds of a window plot around `values` (given as log10).
pub fn fit_log_bounds(plot_ui: &mut PlotUi<'_>, log_values: &[f64], x_max: f64) {
    let (lo, hi) = log_values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if lo.is_finite() && hi.is_finite() {
        // A margin either side of the first and last window, so their markers are whole.
        plot_ui.set_plot_bounds(PlotBounds::from_min_max([-2.0, lo.floor() - 0.1], [x_max + 4.0, hi.ceil() + 0.1]));
    }
}

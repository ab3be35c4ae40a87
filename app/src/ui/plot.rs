//! What every figure shares: the variant colours, decimation of long lines to what the pixels
//! can show (min/max per pixel column, cached), and time plots linked to the one time cursor.

use std::collections::HashMap;

use driftlab_engine::{style, Variant};
use egui::{Color32, Id, Stroke};
use egui_plot::{GridMark, Legend, Line, Plot, PlotBounds, PlotPoint, PlotResponse, PlotUi, VLine};

use super::cursor::TimeCursor;

/// Colour of `variant` (Okabe–Ito: RAW vermillion, NN blue, PB bluish green, PGT black, or
/// light grey on a dark background).
pub fn variant_color(variant: Variant, dark: bool) -> Color32 {
    let [r, g, b] = style::variant_rgb_on(variant, dark);
    Color32::from_rgb(r, g, b)
}

/// Colour of ground truth.
pub fn truth_color(dark: bool) -> Color32 {
    let [r, g, b] = style::ground_truth_rgb(dark);
    Color32::from_rgb(r, g, b)
}

/// Colour of a position combination (acceleration `acc`, angular rate `gyro`): the variant's own
/// colour where both are the same variant, otherwise the rest of the Okabe–Ito palette.
pub fn combo_color(acc: Variant, gyro: Variant, dark: bool) -> Color32 {
    if acc == gyro {
        return variant_color(acc, dark);
    }
    let i = Variant::ALL.iter().position(|&v| v == acc).unwrap_or(0) * 4 + Variant::ALL.iter().position(|&v| v == gyro).unwrap_or(0);
    let [r, g, b] = style::EXTRA[i % style::EXTRA.len()];
    Color32::from_rgb(r, g, b)
}

/// `"acc RAW · gyro PB"`: how figures name a combination.
pub fn combo_label(acc: Variant, gyro: Variant) -> String {
    format!("acc {} · gyro {}", acc.label(), gyro.label())
}

/// The samples `(xs[i], y(i))` with `xs` inside `x_range` (plus one neighbour either side),
/// reduced to the first and last point and the minimum and maximum of each of `columns`
/// equal-width columns, in time order: the same picture as every sample at that width.
pub fn decimate_min_max(xs: &[f64], y: impl Fn(usize) -> f64, x_range: [f64; 2], columns: usize) -> Vec<PlotPoint> {
    let n = xs.len();
    if n == 0 {
        return Vec::new();
    }
    let [x0, x1] = x_range;
    let start = xs.partition_point(|&x| x < x0).saturating_sub(1);
    let end = (xs.partition_point(|&x| x <= x1) + 1).min(n);
    if end <= start {
        return Vec::new();
    }
    let columns = columns.max(1);
    if end - start <= 2 * columns + 2 || x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        return (start..end).map(|i| PlotPoint::new(xs[i], y(i))).collect();
    }
    let width = (x1 - x0) / columns as f64;
    let mut out = Vec::with_capacity(2 * columns + 4);
    out.push(PlotPoint::new(xs[start], y(start)));
    let mut col = usize::MAX;
    let (mut lo, mut hi) = (0usize, 0usize);
    let (mut lo_y, mut hi_y) = (f64::INFINITY, f64::NEG_INFINITY);
    let flush = |out: &mut Vec<PlotPoint>, lo: usize, hi: usize, lo_y: f64, hi_y: f64| {
        let (a, b) = if lo <= hi { ((lo, lo_y), (hi, hi_y)) } else { ((hi, hi_y), (lo, lo_y)) };
        out.push(PlotPoint::new(xs[a.0], a.1));
        if b.0 != a.0 {
            out.push(PlotPoint::new(xs[b.0], b.1));
        }
    };
    #[allow(clippy::needless_range_loop)] // `i` indexes both the times and the values
    for i in start + 1..end.saturating_sub(1) {
        let c = (((xs[i] - x0) / width).floor().max(0.0) as usize).min(columns - 1);
        if c != col {
            if col != usize::MAX {
                flush(&mut out, lo, hi, lo_y, hi_y);
            }
            col = c;
            (lo, hi, lo_y, hi_y) = (i, i, f64::INFINITY, f64::NEG_INFINITY);
        }
        let v = y(i);
        if v < lo_y {
            (lo, lo_y) = (i, v);
        }
        if v > hi_y {
            (hi, hi_y) = (i, v);
        }
    }
    if col != usize::MAX {
        flush(&mut out, lo, hi, lo_y, hi_y);
    }
    if end - 1 > start {
        out.push(PlotPoint::new(xs[end - 1], y(end - 1)));
    }
    out
}

/// Decimated lines kept between frames: recomputed only when the data, the visible time range
/// or the plot's width changes.
#[derive(Default)]
pub struct LineCache {
    lines: HashMap<(u64, String), (CacheKey, Vec<PlotPoint>)>,
    /// Lines decimated since the cache was made (for tests and the frame-time benchmark).
    pub recomputed: u64,
}

#[derive(PartialEq, Clone, Copy)]
struct CacheKey {
    x0: u64,
    x1: u64,
    columns: usize,
}

impl LineCache {
    /// The line `series` of data `data_id` decimated to `columns` over `x_range`.
    pub fn get(
        &mut self,
        data_id: u64,
        series: &str,
        x_range: [f64; 2],
        columns: usize,
        compute: impl FnOnce([f64; 2], usize) -> Vec<PlotPoint>,
    ) -> Vec<PlotPoint> {
        let key = CacheKey { x0: x_range[0].to_bits(), x1: x_range[1].to_bits(), columns };
        let slot = self.lines.entry((data_id, series.to_string())).or_insert_with(|| (CacheKey { x0: 1, x1: 0, columns: 0 }, Vec::new()));
        if slot.0 != key {
            slot.1 = compute(x_range, columns);
            slot.0 = key;
            self.recomputed += 1;
        }
        slot.1.clone()
    }
}

/// The link group of every time plot: one x range, one hover crosshair.
pub fn time_link() -> Id {
    Id::unique("driftlab-time-axis")
}

/// A plot over time: x in seconds, linked to every other time plot, legend in RAW, NN, PB, PGT order.
pub fn time_plot<'a>(id_salt: &str, y_label: &str) -> Plot<'a> {
    Plot::new(id_salt)
        .link_axis(time_link(), [true, false])
        .link_cursor(time_link(), [true, false])
        .x_axis_label("time [s]")
        .y_axis_label(y_label.to_string())
        .x_grid_spacer(nice_grid_spacer)
        .y_grid_spacer(nice_grid_spacer)
        .x_axis_formatter(step_ticks)
        .y_axis_formatter(step_ticks)
        .allow_drag([false, false])
        .allow_boxed_zoom(true)
        .y_axis_min_width(48.0)
}

/// The x range a time plot should decimate for: what it showed last frame, or all of
/// `full` while its bounds follow the data.
pub fn visible_x(plot_ui: &PlotUi<'_>, full: [f64; 2]) -> [f64; 2] {
    let b = plot_ui.plot_bounds();
    if plot_ui.auto_bounds().x || !b.is_valid_x() {
        full
    } else {
        [b.min()[0], b.max()[0]]
    }
}

/// Pixel columns of the plot being built.
pub fn columns(plot_ui: &PlotUi<'_>) -> usize {
    (plot_ui.response().rect.width().max(64.0) * plot_ui.ctx().pixels_per_point()) as usize
}

/// Inside a time plot: applies a pending time-range request, remembers the visible range, and
/// draws the cursor line.
pub fn time_plot_overlay(plot_ui: &mut PlotUi<'_>, cursor: &mut TimeCursor, dark: bool) {
    if let Some([t0, t1]) = cursor.pending_range {
        plot_ui.set_plot_bounds_x(t0..=t1);
    }
    if cursor.pending_reset {
        plot_ui.set_auto_bounds([true, true]);
    }
    let b = plot_ui.plot_bounds();
    if b.is_valid_x() {
        cursor.visible = Some([b.min()[0], b.max()[0]]);
    }
    let color = if dark { Color32::from_rgb(0xF0, 0xE4, 0x42) } else { Color32::from_rgb(0x40, 0x40, 0x40) };
    plot_ui.vline(VLine::new("", cursor.t_s).stroke(Stroke::new(1.25, color)).allow_hover(false));
}

/// After a time plot: a click or a drag (or, when chosen, a plain hover) moves the cursor.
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

/// Grid lines at 1–2–5 steps (egui_plot's default jumps by tens, leaving axes with one label).
pub fn nice_grid_spacer(input: egui_plot::GridInput) -> Vec<GridMark> {
    let s1 = nice_step_at_least(input.base_step_size.abs());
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

/// A plot of values over window lengths (RVE, ROE, RTE), y on a log scale.
pub fn window_plot<'a>(id_salt: &str, y_label: &str) -> Plot<'a> {
    Plot::new(id_salt)
        .x_axis_label("window length [s]")
        .y_axis_label(format!("{y_label} (log scale)"))
        .y_axis_formatter(log10_ticks)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [5.0, 10.0, 30.0]))
        .legend(Legend::default().follow_insertion_order(true).background_alpha(0.85))
        .allow_drag(false)
        .allow_scroll(false)
        .allow_zoom(false)
        .allow_boxed_zoom(false)
        .include_x(0.0)
        .y_axis_min_width(48.0)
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
        plot_ui.set_plot_bounds(PlotBounds::from_min_max([0.0, lo.floor() - 0.1], [x_max + 2.0, hi.ceil() + 0.1]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes_and_bounds_size() {
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|i| i as f64 * 0.005).collect();
        let ys: Vec<f64> = (0..n)
            .map(|i| {
                if i == 54_321 {
                    100.0
                } else if i == 7 {
                    -50.0
                } else {
                    (i as f64 * 0.01).sin()
                }
            })
            .collect();
        let out = decimate_min_max(&xs, |i| ys[i], [0.0, xs[n - 1]], 800);
        assert!(out.len() <= 2 * 800 + 2, "{} points", out.len());
        assert!(out.iter().any(|p| p.y == 100.0));
        assert!(out.iter().any(|p| p.y == -50.0));
        assert!(out.windows(2).all(|w| w[0].x <= w[1].x), "time order");
        assert_eq!(out.first().map(|p| p.x), Some(0.0));
        assert_eq!(out.last().map(|p| p.x), Some(xs[n - 1]));
    }

    #[test]
    fn decimation_of_a_zoomed_range_keeps_neighbours() {
        let xs: Vec<f64> = (0..1000).map(f64::from).collect();
        let out = decimate_min_max(&xs, |i| i as f64, [10.5, 20.5], 100);
        assert_eq!(out.first().map(|p| p.x), Some(10.0));
        assert_eq!(out.last().map(|p| p.x), Some(21.0));
    }

    #[test]
    fn cache_recomputes_only_on_change() {
        let mut cache = LineCache::default();
        let f = |_: [f64; 2], _: usize| vec![PlotPoint::new(0.0, 0.0)];
        cache.get(1, "a", [0.0, 1.0], 100, f);
        cache.get(1, "a", [0.0, 1.0], 100, f);
        assert_eq!(cache.recomputed, 1);
        cache.get(1, "a", [0.0, 2.0], 100, f);
        cache.get(2, "a", [0.0, 2.0], 100, f);
        assert_eq!(cache.recomputed, 3);
    }
}

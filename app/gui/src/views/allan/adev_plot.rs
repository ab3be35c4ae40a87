//! The log-log plot of σ(τ): its key, log-paper grid, one axis's curves with their intervals,
//! the fitted −½ and +½ guide lines and the reference's N and K lines.

use driftlab_engine::allan::{self, AllanCurve, AllanReport};
use driftlab_engine::report::format_number;
use driftlab_engine::{Sensor, Variant};
use egui::{Ui, Vec2};
use egui_plot::{FilledArea, GridInput, GridMark, LineStyle, PlotBounds, PlotPoint};

use super::{reference_color, Reference, TAU_K_S, TAU_N_S};
use crate::plot;

/// The key of the lines that are not variants: the interval, the fitted guides, the reference.
/// Call it in a wrapping row: an entry that does not fit starts the next line, whole.
/// `compact`: shorter words, for a narrow panel.
pub fn guide_key_ui(ui: &mut Ui, dark: bool, reference: Option<&Reference>, compact: bool) {
    let ink = ui.visuals().text_color();
    let entry = |ui: &mut Ui, text: String, swatch: &dyn Fn(&mut Ui, egui::Rect)| {
        let galley =
            egui::WidgetText::from(text.as_str()).into_galley(ui, Some(egui::TextWrapMode::Extend), f32::INFINITY, egui::TextStyle::Body);
        let needed = 26.0 + ui.spacing().item_spacing.x + galley.size().x;
        if needed > ui.available_size_before_wrap().x {
            ui.end_row();
        }
        let (rect, _) = ui.allocate_exact_size(Vec2::new(26.0, 12.0), egui::Sense::hover());
        swatch(ui, rect);
        ui.add(egui::Label::new(text).wrap_mode(egui::TextWrapMode::Extend));
        ui.add_space(8.0);
    };
    let level = allan::CONFIDENCE * 100.0;
    let interval = if compact { format!("{level:.0} % interval") } else { format!("shaded: {level:.0} % χ² interval of σ(τ)") };
    entry(ui, interval, &|ui, rect| {
        ui.painter().rect_filled(rect.shrink2(Vec2::new(0.0, 2.0)), 0.0, ink.gamma_multiply(0.18));
    });
    let guides = if compact {
        "fitted −½ line (N at τ = 1 s ●), +½ line (K at 3 s ●)"
    } else {
        "dotted, in the variant's colour: its fitted −½ line (N, read at τ = 1 s ●) and +½ line (K, at τ = 3 s ●)"
    };
    entry(ui, guides.into(), &|ui, rect| {
        for k in 0..5 {
            ui.painter().circle_filled(rect.left_center() + Vec2::new(2.0 + 5.5 * k as f32, 0.0), 1.1, ink);
        }
    });
    if let Some(r) = reference {
        let color = reference_color(dark);
        let text = if compact { format!("{}: N and K", r.source) } else { format!("dashed grey: {} N and K", r.source) };
        entry(ui, text, &|ui, rect| {
            let ends = [rect.left_center(), rect.right_center()];
            ui.painter().extend(egui::Shape::dashed_line(&ends, egui::Stroke::new(1.4, color), 8.0, 4.0));
        });
    }
}

/// Grid marks of a base-10 log axis drawn as log10(value): strong at each decade, faint at
/// 2…9 × 10ᵏ, as on log paper.
pub fn log_paper_spacer(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let mut marks = Vec::new();
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || hi - lo > 60.0 {
        return marks;
    }
    for e in (lo.floor() as i32)..=(hi.ceil() as i32) {
        for m in 1..10 {
            let v = f64::from(e) + f64::from(m).log10();
            if v >= lo && v <= hi {
                // A decade counts as two: egui_plot labels x ticks only 60 points apart, and a
                // narrow plot has decades closer than that, with room for their labels.
                marks.push(GridMark { value: v, step_size: if m == 1 { 2.0 } else { 0.1 } });
            }
        }
    }
    marks
}

/// log10 bounds around `values` (given as log10) with a margin, at least one decade tall so
/// that an axis always has a labelled power of ten.
fn log_range(lo: f64, hi: f64, margin: f64) -> [f64; 2] {
    let (mut lo, mut hi) = (lo - margin, hi + margin);
    if hi - lo < 1.0 {
        let mid = 0.5 * (lo + hi);
        (lo, hi) = (mid - 0.5, mid + 0.5);
    }
    [lo, hi]
}

/// The positive, finite points `(log10 τ, log10 pick(i))` of `curve`.
fn log_points(curve: &AllanCurve, pick: impl Fn(usize) -> f64) -> Vec<PlotPoint> {
    curve
        .tau_s
        .iter()
        .enumerate()
        .filter_map(|(i, &tau)| {
            let y = pick(i);
            (tau > 0.0 && y > 0.0 && y.is_finite()).then(|| PlotPoint::new(tau.log10(), y.log10()))
        })
        .collect()
}

/// A line `σ = value · (τ / tau_at)^slope` across `[x0, x1]` (log10 τ), in log10 coordinates.
fn slope_line(value: f64, tau_at: f64, slope: f64, x0: f64, x1: f64) -> Option<Vec<PlotPoint>> {
    (value > 0.0 && value.is_finite()).then(|| {
        let y = |x: f64| value.log10() + slope * (x - tau_at.log10());
        vec![PlotPoint::new(x0, y(x0)), PlotPoint::new(x1, y(x1))]
    })
}

/// One log-log ADEV plot: axis `axis` of `sensor`, the shown variants with their intervals and
/// fitted guide lines, and the reference's N and K lines.
#[allow(clippy::too_many_arguments)]
pub fn adev_plot_ui(
    ui: &mut Ui,
    id: &str,
    report: &AllanReport,
    sensor: Sensor,
    axis: usize,
    shown: &[Variant],
    reference: Option<&Reference>,
    dark: bool,
    size: Vec2,
) {
    let [unit, ..] = allan::units(sensor);
    let per = report.curves(sensor);
    let series: Vec<(Variant, &AllanCurve)> = shown.iter().filter_map(|&v| per.get(v).map(|c| (v, c))).collect();
    // Bounds from the data and intervals only: guide lines run on beyond them.
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (_, c) in &series {
        for (i, &tau) in c.tau_s.iter().enumerate() {
            for y in [c.adev[i][axis], c.adev_lo[i][axis], c.adev_hi[i][axis]] {
                if tau > 0.0 && y > 0.0 && y.is_finite() {
                    (x_lo, x_hi) = (x_lo.min(tau.log10()), x_hi.max(tau.log10()));
                    (y_lo, y_hi) = (y_lo.min(y.log10()), y_hi.max(y.log10()));
                }
            }
        }
    }
    plot::static_plot(id)
        .width(size.x)
        .height(size.y)
        // A narrow plot is short: the shorter name of σ(τ).
        .y_axis_label(if size.x < plot::NARROW_PLOT { format!("σ [{unit}]") } else { format!("σ(τ) [{unit}]") })
        .x_grid_spacer(log_paper_spacer)
        .y_grid_spacer(log_paper_spacer)
        .y_axis_formatter(plot::log10_ticks)
        .custom_x_axes(if size.x < plot::NARROW_PLOT {
            // Every other decade, closer together: a narrow plot still reads its τ.
            let every_other = |mark: egui_plot::GridMark, range: &std::ops::RangeInclusive<f64>| {
                if (mark.value.round() as i64).rem_euclid(2) == 0 {
                    plot::log10_ticks(mark, range)
                } else {
                    String::new()
                }
            };
            plot::narrow_x_axis("τ [s]".into(), every_other, 20.0)
        } else {
            vec![egui_plot::AxisHints::new_x().label("τ [s]").formatter(plot::log10_ticks)]
        })
        .label_formatter(move |hover| match hover {
            egui_plot::HoverPosition::NearDataPoint { plot_name, position, .. } => Some(format!(
                "{plot_name}\nτ = {} s\nσ = {} {unit}",
                format_number(10f64.powf(position.x)),
                format_number(10f64.powf(position.y))
            )),
            egui_plot::HoverPosition::Elsewhere { .. } => None,
        })
        .show(ui, |plot_ui| {
            if !x_lo.is_finite() {
                return;
            }
            let [x0, x1] = log_range(x_lo, x_hi, 0.05);
            let [y0, y1] = log_range(y_lo, y_hi, 0.08);
            // Intervals first, under every line; then the guides; the curves on top.
            for (v, c) in &series {
                let pts: Vec<(f64, f64, f64)> = c
                    .tau_s
                    .iter()
                    .enumerate()
                    .filter_map(|(i, &tau)| {
                        let (lo, hi) = (c.adev_lo[i][axis], c.adev_hi[i][axis]);
                        (tau > 0.0 && lo > 0.0 && hi >= lo && hi.is_finite()).then(|| (tau.log10(), lo.log10(), hi.log10()))
                    })
                    .collect();
                if pts.len() >= 2 {
                    let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
                    let los: Vec<f64> = pts.iter().map(|p| p.1).collect();
                    let his: Vec<f64> = pts.iter().map(|p| p.2).collect();
                    let fill = plot::variant_color(*v, dark).gamma_multiply(0.16);
                    plot_ui.add(FilledArea::new(format!("{} interval", v.label()), &xs, &los, &his).fill_color(fill).allow_hover(false));
                }
            }
            if let Some(r) = reference {
                let color = reference_color(dark);
                for (value, tau, slope, what) in [(r.n(sensor), TAU_N_S, -0.5, "N"), (r.k(sensor), TAU_K_S, 0.5, "K")] {
                    if let Some(pts) = value.and_then(|x| slope_line(x, tau, slope, x0, x1)) {
                        plot_ui.line(
                            plot::line(&format!("{} {what}", r.source), pts, color, 1.4)
                                .style(LineStyle::Dashed { length: 10.0 })
                                .allow_hover(false),
                        );
                    }
                }
            }
            for (v, c) in &series {
                let color = plot::variant_color(*v, dark).gamma_multiply(0.75);
                let fit = &c.fit;
                for (value, tau, slope, what, param) in
                    [(fit.noise_density[axis], TAU_N_S, -0.5, "−½ line", "N"), (fit.random_walk[axis], TAU_K_S, 0.5, "+½ line", "K")]
                {
                    if let Some(pts) = slope_line(value, tau, slope, x0, x1) {
                        let name = format!("{} fitted {what} ({param})", v.label());
                        plot_ui.line(plot::line(&name, pts, color, 1.0).style(LineStyle::Dotted { spacing: 5.0 }).allow_hover(false));
                        // Where the value is read.
                        let at = PlotPoint::new(tau.log10(), value.log10());
                        plot_ui.points(
                            egui_plot::Points::new(format!("{}: {param} read here", v.label()), egui_plot::PlotPoints::Owned(vec![at]))
                                .color(color)
                                .radius(2.5),
                        );
                    }
                }
            }
            for (v, c) in &series {
                let pts = log_points(c, |i| c.adev[i][axis]);
                plot_ui.line(plot::variant_line(*v, pts, dark));
            }
            plot_ui.set_plot_bounds(PlotBounds::from_min_max([x0, y0], [x1, y1]));
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guide_lines_pass_through_their_reading_points() {
        let k = 2e-3;
        let pts = slope_line(k, TAU_K_S, 0.5, -2.0, 1.0).expect("a line");
        let slope = (pts[1].y - pts[0].y) / (pts[1].x - pts[0].x);
        assert!((slope - 0.5).abs() < 1e-12, "slope {slope}");
        let at_3s = pts[0].y + slope * (TAU_K_S.log10() - pts[0].x);
        assert!((10f64.powf(at_3s) / k - 1.0).abs() < 1e-12, "K is read at τ = 3 s");
        let n = slope_line(1.7e-4, TAU_N_S, -0.5, -2.0, 1.0).expect("a line");
        assert!(((n[1].y - n[0].y) / 3.0 + 0.5).abs() < 1e-12, "slope −½");
        assert!((10f64.powf(n[0].y - 0.5 * (0.0 - n[0].x)) / 1.7e-4 - 1.0).abs() < 1e-12, "N is read at τ = 1 s");
        // No line for a value the fit could not give.
        assert!(slope_line(0.0, TAU_N_S, -0.5, 0.0, 1.0).is_none());
        assert!(slope_line(f64::NAN, TAU_N_S, -0.5, 0.0, 1.0).is_none());
    }

    #[test]
    fn log_paper_marks_decades_and_their_multiples() {
        let marks = log_paper_spacer(GridInput { bounds: (-2.3, 1.1), base_step_size: 0.01 });
        let decades: Vec<f64> = marks.iter().filter(|m| m.step_size > 1.0).map(|m| m.value).collect();
        assert_eq!(decades, vec![-2.0, -1.0, 0.0, 1.0]);
        assert!(marks.iter().any(|m| (m.value - 2f64.log10()).abs() < 1e-12), "a line at 2 s");
        assert!(marks.iter().all(|m| (-2.3..=1.1).contains(&m.value)));
        // A narrow range is widened to a whole decade, so that it has a labelled power of ten.
        let [lo, hi] = log_range(-3.2, -3.1, 0.0);
        assert!((hi - lo - 1.0).abs() < 1e-12 && lo.ceil() <= hi);
    }
}

//! Calibrators compared (METHOD.md §5.1): every calibrator set the app holds, run on each
//! sequence it calibrates, side by side in the numbers that decide whether a network beats a
//! static calibration: the bias it removed, AOE, AVE and the ATE of its own acceleration and
//! angular rate; an ensemble's spread over seeds, in-sample values marked, and the published
//! calibrators as reference marks on AOE, with the caveat that they are not targets.

use driftlab_engine::paper::{AnchorRow, Anchors};
use driftlab_engine::report::{self, CalibratedReport, Metric, IN_SAMPLE_MARK};
use driftlab_engine::{Evaluation, Sensor};
use egui::{Align2, Color32, Painter, Pos2, Rect, RichText, Stroke, Ui, Vec2};
use egui_plot::{Line, MarkerShape, PlotPoint, PlotPoints, Points};

use super::{count, figure_title_ui, key_entry_ui, text_row_ui, FigureDef, FigureView, ViewCtx};
use crate::plot;
use crate::model::workspace::Workspace;

/// The comparison figure.
#[derive(Default)]
pub struct CompareView;

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "compare",
    title: "Calibrators compared",
    time_view: false,
    new_view: || -> Box<dyn FigureView> { Box::<CompareView>::default() },
    csv: |ws, _, _| report::comparison_table(&ws.report).map(|t| t.to_csv()),
};

impl FigureView for CompareView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        compare_ui(ui, ctx);
    }
}

/// What a panel shows of each calibrator.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Quantity {
    /// `mean(RAW) − mean(X)` per axis.
    Removed(Sensor),
    Aoe,
    Ave,
    Ate,
}

impl Quantity {
    const ALL: [Quantity; 5] =
        [Quantity::Removed(Sensor::Gyro), Quantity::Removed(Sensor::Acc), Quantity::Aoe, Quantity::Ave, Quantity::Ate];

    /// The panel's title where its plot is too narrow for [`Quantity::title`].
    fn short(self) -> &'static str {
        match self {
            Quantity::Removed(Sensor::Gyro) => "gyro bias",
            Quantity::Removed(Sensor::Acc) => "acc bias",
            other => other.title(),
        }
    }

    fn title(self) -> &'static str {
        match self {
            Quantity::Removed(Sensor::Gyro) => "gyro bias removed",
            Quantity::Removed(Sensor::Acc) => "acc bias removed",
            Quantity::Aoe => "AOE",
            Quantity::Ave => "AVE",
            Quantity::Ate => "ATE 60 s",
        }
    }

    /// The unit below the panel, after an SI `prefix` for the biases.
    fn unit(self, prefix: &str) -> String {
        match self {
            Quantity::Removed(sensor) => format!("[{prefix}{}]", sensor.unit()),
            Quantity::Aoe => "[°]".into(),
            Quantity::Ave => "[m/s]".into(),
            Quantity::Ate => "[m]".into(),
        }
    }

    /// `c`'s values (one per axis of a bias), and whether they are in-sample.
    fn values(self, c: &CalibratedReport) -> (Vec<&Metric>, bool) {
        let (gyro, acc) = (c.in_sample.gyro.is_some(), c.in_sample.acc.is_some());
        match self {
            Quantity::Removed(Sensor::Gyro) => (c.bias_removed.gyro.iter().flatten().collect(), gyro),
            Quantity::Removed(Sensor::Acc) => (c.bias_removed.acc.iter().flatten().collect(), acc),
            Quantity::Aoe => (c.aoe_deg.iter().collect(), gyro),
            Quantity::Ave => (c.ave.iter().collect(), acc),
            Quantity::Ate => (c.ate_60s.iter().collect(), gyro || acc),
        }
    }
}

/// A row of the figure, top to bottom: a sequence's heading, then one per calibrator run on it.
enum Row<'a> {
    Sequence(&'a Evaluation),
    /// The calibrator's index in the report's list, and its numbers.
    Calibrator(usize, &'a CalibratedReport),
}

/// The rows: each sequence on which calibrators were compared, its calibrators in the order
/// the report lists them (so each keeps its colour).
fn rows(ws: &Workspace) -> Vec<Row<'_>> {
    let mut rows = Vec::new();
    for e in ws.report.sequences.iter().filter(|e| !e.calibrated.is_empty()) {
        rows.push(Row::Sequence(e));
        for (k, info) in ws.report.calibrators.iter().enumerate() {
            if let Some(c) = e.calibrated.get(&info.name) {
                rows.push(Row::Calibrator(k, c));
            }
        }
    }
    rows
}


/// The grey of the published reference marks.
fn reference_color(ui: &Ui) -> Color32 {
    Color32::from_gray(if ui.visuals().dark_mode { 165 } else { 105 })
}

/// The marker of each axis of a bias removed.
const AXIS_MARKERS: [MarkerShape; 3] = [MarkerShape::Circle, MarkerShape::Square, MarkerShape::Diamond];

/// The markers of the published methods, in their order (none is a calibrator's circle).
const ANCHOR_MARKERS: [MarkerShape; 6] =
    [MarkerShape::Up, MarkerShape::Down, MarkerShape::Cross, MarkerShape::Plus, MarkerShape::Left, MarkerShape::Right];

/// The published rows drawn as marks: those of a calibrator (the raw one is two orders of
/// magnitude off the axis, and said in the caption).
fn anchor_rows(anchors: &Anchors) -> Vec<&AnchorRow> {
    anchors.rows.iter().filter(|r| r.kind != "none").collect()
}

fn compare_ui(ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
    let ws = ctx.workspace;
    let rows = rows(ws);
    let shown: Vec<&Evaluation> = rows.iter().filter_map(|r| if let Row::Sequence(e) = r { Some(*e) } else { None }).collect();
    let calibrators = &ws.report.calibrators;
    if rows.is_empty() {
        figure_title_ui(ui, "Calibrators compared", "nothing compared");
        hint_ui(ui);
        return;
    }
    figure_title_ui(ui, "Calibrators compared", &format!("{}, {}", count(calibrators.len(), "calibrator"), count(shown.len(), "sequence")));
    let anchors = Anchors::published();
    let drawn: Vec<(usize, &AnchorRow)> =
        anchor_rows(&anchors).into_iter().enumerate().filter(|(_, r)| shown.iter().any(|e| r.aoe_deg.contains_key(&e.name))).collect();
    let all = || rows.iter().filter_map(|r| if let Row::Calibrator(_, c) = r { Some(*c) } else { None });
    let seeds = all().any(|c| Quantity::ALL.iter().any(|q| q.values(c).0.iter().any(|m| matches!(m, Metric::Seeds(_)))));
    let in_sample = all().any(|c| c.in_sample.any());
    let narrow = ctx.print_narrow(ui);
    if !narrow {
        let nn = nn_set(ws, ctx.data).map(|k| calibrators[k].name.as_str());
        ui.label(RichText::new(caption(&anchors, &drawn, &shown, nn)).italics());
        ui.add_space(4.0);
    }
    key_ui(ui, seeds, in_sample, &drawn, narrow);
    if !drawn.is_empty() && narrow {
        // The caveat goes with the marks, in short where the caption is the paper's.
        ui.label(RichText::new("Grey marks: published, trained on other data and ground truth: reference rows, not targets.").weak());
    }
    let names: Vec<&str> = calibrators.iter().map(|c| c.name.as_str()).collect();
    panels_ui(ui, &rows, &names, &drawn);
}

/// What the view says when nothing was compared: how to get a comparison.
fn hint_ui(ui: &mut Ui) {
    ui.add_space(30.0);
    ui.vertical_centered(|ui| {
        ui.label(RichText::new("No calibrators compared yet").heading());
        ui.add_space(6.0);
        ui.label(
            "A comparison needs two calibrator sets or more for a sequence. Load another in the Calibrators panel (Load model \
             folder…): a network, a static fit (`driftlab train --model bias|affine --sensor gyro|acc --train SEQ --out DIR`) or \
             an ensemble of seeds (DIR/gyro/seed0/, seed1/, …). Every set held, the bundled networks among them, then runs on \
             every sequence it calibrates and is compared here; the one chosen in the panel fills NN in the other views.",
        );
        ui.label("On the command line: `driftlab eval --calib NAME=DIR --calib NAME=DIR …`.");
    });
}

/// The calibrator whose models fill NN of `data`, by their checksums.
fn nn_set(ws: &Workspace, data: &crate::model::workspace::SequenceData) -> Option<usize> {
    let nn = &data.evaluation.nn_networks;
    if nn.is_empty() {
        return None;
    }
    ws.report
        .calibrators
        .iter()
        .position(|c| c.sha256.len() == nn.len() && nn.iter().all(|(s, n)| c.sha256.get(s) == Some(&n.weights_sha256)))
}

/// The caption; `nn`: the set that fills NN in the other views.
fn caption(anchors: &Anchors, drawn: &[(usize, &AnchorRow)], shown: &[&Evaluation], nn: Option<&str>) -> String {
    let mut caption = format!(
        "Each calibrator set on each sequence it calibrates, grouped by sequence: the bias it removed, mean(RAW) − mean(X), per \
         axis; AOE of its angular rate; AVE of its acceleration with ground-truth orientation; ATE over the first 60 s of its \
         acceleration with its own angular rate. An ensemble of seeds: dot at the median, bar from the least to the greatest \
         seed's value (the ensemble's mean output fills NN). {IN_SAMPLE_MARK} in-sample: trained or validated on this sequence, \
         not a held-out result."
    );
    if !drawn.is_empty() {
        caption = format!("{caption} Grey marks on AOE: published calibrators, {}. {}", anchors.metric, anchors.caveat);
        let raw: Vec<f64> = anchors
            .rows
            .iter()
            .filter(|r| r.kind == "none")
            .flat_map(|r| shown.iter().filter_map(|e| r.aoe_deg.get(&e.name).copied()))
            .collect();
        match (raw.iter().copied().reduce(f64::min), raw.iter().copied().reduce(f64::max)) {
            (Some(lo), Some(hi)) if lo < hi => {
                caption = format!(
                    "{caption} Published raw AOE, uncalibrated: {}–{}°, off this axis.",
                    report::format_number(lo),
                    report::format_number(hi)
                );
            }
            (Some(x), _) => caption = format!("{caption} Published raw AOE, uncalibrated: {}°, off this axis.", report::format_number(x)),
            _ => {}
        }
    }
    if let Some(nn) = nn {
        caption = format!("{caption} NN in the other views: {nn}.");
    }
    caption
}

/// The symbols (the calibrators are named by their rows): the axes' markers, the seeds' bar,
/// the in-sample mark and the published methods' (`narrow`: all in one entry).
fn key_ui(ui: &mut Ui, seeds: bool, in_sample: bool, drawn: &[(usize, &AnchorRow)], narrow: bool) {
    let ink = ui.visuals().text_color();
    let grey = reference_color(ui);
    ui.horizontal_wrapped(|ui| {
        key_entry_ui(ui, "bias removed: x, y, z", &|p, r| {
            for (i, &m) in AXIS_MARKERS.iter().enumerate() {
                marker(p, r.left_center() + Vec2::new(4.0 + 8.0 * i as f32, 0.0), m, 3.5, ink);
            }
        });
        if seeds {
            key_entry_ui(ui, "median and range over seeds", &|p, r| {
                p.line_segment([r.left_center(), r.right_center()], Stroke::new(1.5, ink));
                marker(p, r.center(), MarkerShape::Circle, 3.5, ink);
            });
        }
        if in_sample {
            key_entry_ui(ui, "in-sample", &|p, r| {
                p.text(r.center(), Align2::CENTER_CENTER, IN_SAMPLE_MARK, egui::FontId::proportional(14.0), ink);
            });
        }
        if narrow && !drawn.is_empty() {
            key_entry_ui(ui, "published", &|p, r| {
                for (j, &(i, _)) in drawn.iter().take(3).enumerate() {
                    marker(p, r.left_center() + Vec2::new(4.0 + 8.0 * j as f32, 0.0), ANCHOR_MARKERS[i % 6], 3.5, grey);
                }
            });
        } else {
            for &(i, row) in drawn {
                key_entry_ui(ui, &format!("published: {}", row.method), &|p, r| marker(p, r.center(), ANCHOR_MARKERS[i % 6], 4.5, grey));
            }
        }
    });
}

/// Paints `shape` as egui_plot draws its points, for the key.
fn marker(p: &Painter, c: Pos2, shape: MarkerShape, r: f32, color: Color32) {
    let poly =
        |pts: &[(f32, f32)]| egui::Shape::convex_polygon(pts.iter().map(|&(x, y)| c + Vec2::new(x, y) * r).collect(), color, Stroke::NONE);
    let stroke = Stroke::new(1.5, color);
    let shapes = match shape {
        MarkerShape::Circle => vec![egui::Shape::circle_filled(c, r, color)],
        MarkerShape::Square => vec![egui::Shape::rect_filled(Rect::from_center_size(c, Vec2::splat(1.6 * r)), 0.0, color)],
        MarkerShape::Diamond => vec![poly(&[(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)])],
        MarkerShape::Up => vec![poly(&[(0.0, -1.0), (0.87, 0.5), (-0.87, 0.5)])],
        MarkerShape::Down => vec![poly(&[(0.0, 1.0), (-0.87, -0.5), (0.87, -0.5)])],
        MarkerShape::Left => vec![poly(&[(-1.0, 0.0), (0.5, -0.87), (0.5, 0.87)])],
        MarkerShape::Right => vec![poly(&[(1.0, 0.0), (-0.5, 0.87), (-0.5, -0.87)])],
        MarkerShape::Cross => vec![
            egui::Shape::line_segment([c + Vec2::splat(-0.7 * r), c + Vec2::splat(0.7 * r)], stroke),
            egui::Shape::line_segment([c + Vec2::new(-0.7 * r, 0.7 * r), c + Vec2::new(0.7 * r, -0.7 * r)], stroke),
        ],
        MarkerShape::Plus | MarkerShape::Asterisk => {
            vec![
                egui::Shape::line_segment([c - Vec2::X * r, c + Vec2::X * r], stroke),
                egui::Shape::line_segment([c - Vec2::Y * r, c + Vec2::Y * r], stroke),
            ]
        }
    };
    p.extend(shapes);
}

/// The five panels in one row, the rows named in a gutter on the left: each sequence's name,
/// its calibrators' (`calibrators`: their names) below it.
fn panels_ui(ui: &mut Ui, rows: &[Row<'_>], calibrators: &[&str], drawn: &[(usize, &AnchorRow)]) {
    let font = if plot::printing() { egui::TextStyle::Small } else { egui::TextStyle::Body }.resolve(ui.style());
    let measure = |text: &str| ui.painter().layout_no_wrap(text.to_string(), font.clone(), Color32::WHITE).size();
    let names: Vec<String> = rows
        .iter()
        .map(|r| match r {
            Row::Sequence(e) => e.name.clone(),
            Row::Calibrator(k, _) => calibrators[*k].to_string(),
        })
        .collect();
    let name_h = measure("Ag").y;
    // Calibrators stand right-aligned under their sequence, with their colour's dot.
    let gutter = rows
        .iter()
        .zip(&names)
        .map(|(r, n)| measure(n).x + if matches!(r, Row::Calibrator(..)) { 2.0 * name_h } else { 0.0 })
        .fold(0.0, f32::max)
        + 8.0;
    let line_h = ui.text_style_height(&egui::TextStyle::Body);
    let sp = ui.spacing().item_spacing;
    let avail = ui.available_size();
    let plot_h = (avail.y - 2.0 * (line_h + sp.y) - 2.0).max(name_h + 4.0 * rows.len() as f32);
    let data_w = ((avail.x - gutter - 5.0 * sp.x) / 5.0).max(24.0);
    let span = |k: usize| (gutter + sp.x + k as f32 * (data_w + sp.x), data_w);
    let width = gutter + 5.0 * (data_w + sp.x);
    let body = egui::TextStyle::Body.resolve(ui.style());
    let title = |q: Quantity| {
        let wide = ui.painter().layout_no_wrap(q.title().to_string(), body.clone(), Color32::WHITE).size().x > data_w;
        if wide {
            q.short()
        } else {
            q.title()
        }
    };
    let titles: Vec<((f32, f32), RichText)> =
        Quantity::ALL.iter().enumerate().map(|(k, &q)| (span(k), RichText::new(title(q)).strong())).collect();
    text_row_ui(ui, width, &titles);
    let mut prefixes = Vec::new();
    ui.horizontal_top(|ui| {
        let (gutter_rect, _) = ui.allocate_exact_size(Vec2::new(gutter, plot_h), egui::Sense::hover());
        let mut transform = None;
        for q in Quantity::ALL {
            let (t, prefix) = panel_ui(ui, rows, q, drawn, data_w, plot_h, name_h, &font);
            transform.get_or_insert(t);
            prefixes.push(prefix);
        }
        let Some(transform) = transform else { return };
        let painter = ui.painter();
        let ink = ui.visuals().text_color();
        let n = rows.len();
        for (i, (row, name)) in rows.iter().zip(&names).enumerate() {
            let y = transform.position_from_point(&PlotPoint::new(0.0, (n - 1 - i) as f64)).y;
            match row {
                Row::Sequence(_) => {
                    painter.text(
                        Pos2::new(gutter_rect.left(), y),
                        Align2::LEFT_CENTER,
                        name,
                        font.clone(),
                        ui.visuals().strong_text_color(),
                    );
                }
                Row::Calibrator(k, _) => {
                    let dot = Pos2::new(gutter_rect.right() - 0.5 * name_h - 4.0, y);
                    painter.circle_filled(dot, 0.3 * name_h, plot::calibrator_color(*k));
                    painter.text(Pos2::new(dot.x - name_h, y), Align2::RIGHT_CENTER, name, font.clone(), ink);
                }
            }
        }
    });
    let units: Vec<((f32, f32), RichText)> =
        Quantity::ALL.iter().zip(&prefixes).enumerate().map(|(k, (q, p))| (span(k), RichText::new(q.unit(p)))).collect();
    text_row_ui(ui, width, &units);
}

/// One panel: each calibrator row's values of `q` (a seeds' range as a bar), in-sample marked,
/// and on AOE the published marks on each sequence's row; returns its transform (where the
/// rows are) and the SI prefix of its values.
#[allow(clippy::too_many_arguments, reason = "one panel of the figure and where it sits")]
fn panel_ui(
    ui: &mut Ui,
    rows: &[Row<'_>],
    q: Quantity,
    drawn: &[(usize, &AnchorRow)],
    data_w: f32,
    plot_h: f32,
    name_h: f32,
    font: &egui::FontId,
) -> (egui_plot::PlotTransform, &'static str) {
    let n = rows.len();
    let y_of = |i: usize| (n - 1 - i) as f64;
    let largest = rows
        .iter()
        .filter_map(|r| if let Row::Calibrator(_, c) = r { Some(q.values(c).0) } else { None })
        .flatten()
        .map(|m| match m {
            Metric::One(x) => x.abs(),
            Metric::Seeds(s) => s.min.abs().max(s.max.abs()),
        })
        .fold(0.0, f64::max);
    let (scale, prefix) = if matches!(q, Quantity::Removed(_)) { plot::si_prefix(largest) } else { (1.0, "") };
    let pitch = (plot_h - name_h - 2.0) / n as f32;
    let radius = (0.25 * pitch).clamp(1.5, 4.0);
    let grey = reference_color(ui);
    // What is drawn: (points, shape, colour), bars, in-sample marks; and where they are.
    let mut points: Vec<(PlotPoint, MarkerShape, Color32, f32)> = Vec::new();
    let mut bars: Vec<([PlotPoint; 2], Color32)> = Vec::new();
    let mut daggers: Vec<PlotPoint> = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let y = y_of(i);
        match row {
            Row::Calibrator(k, c) => {
                let (values, in_sample) = q.values(c);
                let mut right = f64::NEG_INFINITY;
                for (axis, m) in values.iter().enumerate() {
                    // The axes of a bias a little apart, x on top.
                    let (yy, shape) =
                        if values.len() == 3 { (y + 0.25 * (1.0 - axis as f64), AXIS_MARKERS[axis]) } else { (y, MarkerShape::Circle) };
                    let x = match m {
                        Metric::One(x) => *x,
                        Metric::Seeds(s) => {
                            bars.push(([PlotPoint::new(s.min * scale, yy), PlotPoint::new(s.max * scale, yy)], plot::calibrator_color(*k)));
                            right = right.max(s.max * scale);
                            s.median
                        }
                    };
                    right = right.max(x * scale);
                    points.push((PlotPoint::new(x * scale, yy), shape, plot::calibrator_color(*k), radius));
                }
                if in_sample && right.is_finite() {
                    daggers.push(PlotPoint::new(right, y));
                }
            }
            Row::Sequence(e) if q == Quantity::Aoe => {
                for &(m, anchor) in drawn {
                    if let Some(&v) = anchor.aoe_deg.get(&e.name) {
                        points.push((PlotPoint::new(v, y), ANCHOR_MARKERS[m % 6], grey, radius + 0.5));
                    }
                }
            }
            Row::Sequence(_) => {}
        }
    }
    let xs = points.iter().map(|p| p.0.x).chain(bars.iter().flat_map(|b| [b.0[0].x, b.0[1].x]));
    let (mut lo, mut hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
    if !matches!(q, Quantity::Removed(_)) {
        // Errors from zero, as a reader compares them.
        lo = lo.min(0.0);
    }
    if lo > hi {
        (lo, hi) = (0.0, 1.0);
    }
    let painter = ui.painter().clone();
    let label_w = |text: &str| painter.layout_no_wrap(text.to_string(), font.clone(), Color32::WHITE).size().x;
    let (lo, hi, step) = plot::tick_axis(lo, hi, data_w, &label_w);
    // Room for an in-sample mark right of the rightmost value.
    let mark_w = f64::from(label_w(&format!(" {IN_SAMPLE_MARK}"))) * (hi - lo) / f64::from(data_w);
    let hi = daggers.iter().map(|p| p.x + mark_w).fold(hi, f64::max);
    let ink = ui.visuals().text_color();
    let separator = ui.visuals().weak_text_color().gamma_multiply(0.6);
    let headers: Vec<f64> = rows.iter().enumerate().filter(|(_, r)| matches!(r, Row::Sequence(_))).map(|(i, _)| y_of(i)).skip(1).collect();
    let response = plot::row_chart(format!("compare-{}", q.title()), n, (lo, hi, step), font.clone())
        .width(data_w)
        .height(plot_h)
        .show_axes([true, false])
        .show(ui, |plot_ui| {
            // A line above each sequence but the first: the groups apart.
            for y in headers {
                plot_ui.hline(egui_plot::HLine::new("", y + 0.5).color(separator).width(1.0).allow_hover(false));
            }
            for ([a, b], c) in bars {
                plot_ui.line(Line::new("", PlotPoints::Owned(vec![a, b])).color(c).width(1.5).allow_hover(false));
            }
            for (p, shape, c, r) in points {
                let filled = !matches!(shape, MarkerShape::Cross | MarkerShape::Plus);
                plot_ui.points(Points::new("", PlotPoints::Owned(vec![p])).shape(shape).color(c).radius(r).filled(filled));
            }
            for p in daggers {
                let mark = RichText::new(format!(" {IN_SAMPLE_MARK}")).font(font.clone());
                plot_ui.text(egui_plot::Text::new("", p, mark).color(ink).anchor(Align2::LEFT_CENTER));
            }
        });
    (response.transform, prefix)
}

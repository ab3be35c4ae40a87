//! 3D trajectory: ground truth and chosen combinations as 3D curves, projected with glam onto an
//! egui painter, an orbit/pan/zoom camera, and the body pose at the cursor drawn as axes.

use std::fmt::Write as _;

use driftlab_engine::Vec3;
use egui::{Align2, Color32, FontId, Pos2, Rect, RichText, Sense, Stroke, Ui, Vec2};
use glam::{DMat4, DVec3, DVec4};
use serde::{Deserialize, Serialize};

use super::{figure_title_ui, needs_truth_ui, unavailable_ui, FigureDef, FigureView, ViewCtx};
use crate::plot;
use crate::model::workspace::SequenceData;

/// An orbit camera around a target point (world frame: z up, metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrbitCamera {
    /// Angle about world z, radians.
    pub yaw: f64,
    /// Elevation above the x-y plane, radians.
    pub pitch: f64,
    /// Distance from the target, m.
    pub distance: f64,
    /// The point looked at, m.
    pub target: [f64; 3],
    /// Vertical field of view, radians.
    pub fov_y: f64,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera { yaw: -0.9, pitch: 0.55, distance: 12.0, target: [0.0, 0.0, 1.0], fov_y: 0.7 }
    }
}

impl OrbitCamera {
    /// A camera that frames the box `[lo, hi]`.
    pub fn framing(lo: DVec3, hi: DVec3) -> OrbitCamera {
        let centre = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(0.5);
        OrbitCamera { target: centre.to_array(), distance: radius / (0.35_f64).tan() * 1.05, ..OrbitCamera::default() }
    }
    /// Position of the eye, m.
    pub fn eye(&self) -> DVec3 {
        let dir = DVec3::new(self.pitch.cos() * self.yaw.cos(), self.pitch.cos() * self.yaw.sin(), self.pitch.sin());
        DVec3::from_array(self.target) + dir * self.distance
    }
    /// Clip space from world for a viewport of aspect `aspect` (width / height).
    pub fn clip_from_world(&self, aspect: f64) -> DMat4 {
        let view = DMat4::look_at_rh(self.eye(), DVec3::from_array(self.target), DVec3::Z);
        let proj = DMat4::perspective_rh(self.fov_y, aspect.max(1e-3), (self.distance * 0.01).max(1e-3), self.distance * 100.0);
        proj * view
    }
    /// Turns by a drag of `delta` pixels.
    pub fn orbit(&mut self, delta: Vec2) {
        self.yaw -= f64::from(delta.x) * 0.008;
        self.pitch = (self.pitch + f64::from(delta.y) * 0.008).clamp(-1.55, 1.55);
    }
    /// Moves the target by a drag of `delta` pixels in a view `height` pixels tall.
    pub fn pan(&mut self, delta: Vec2, height: f32) {
        let eye = self.eye();
        let target = DVec3::from_array(self.target);
        let forward = (target - eye).normalize();
        let right = forward.cross(DVec3::Z).normalize_or_zero();
        let up = right.cross(forward);
        let metres_per_px = 2.0 * self.distance * (self.fov_y * 0.5).tan() / f64::from(height.max(1.0));
        let t = target - right * f64::from(delta.x) * metres_per_px + up * f64::from(delta.y) * metres_per_px;
        self.target = t.to_array();
    }
    /// Zooms by `factor` (> 1 closer).
    pub fn zoom(&mut self, factor: f64) {
        self.distance = (self.distance / factor.max(1e-3)).clamp(0.05, 1e6);
    }
}

/// Projects world points into a screen rect.
struct Projector {
    clip_from_world: DMat4,
    rect: Rect,
}

impl Projector {
    fn project(&self, p: DVec3) -> Option<Pos2> {
        let c = self.clip_from_world * DVec4::new(p.x, p.y, p.z, 1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let ndc = c.truncate() / c.w;
        if ndc.x.abs() > 50.0 || ndc.y.abs() > 50.0 {
            return None;
        }
        Some(Pos2::new(
            self.rect.left() + ((ndc.x + 1.0) * 0.5) as f32 * self.rect.width(),
            self.rect.top() + ((1.0 - ndc.y) * 0.5) as f32 * self.rect.height(),
        ))
    }
    /// A polyline through `points`, broken where a point cannot be projected.
    fn polyline(&self, painter: &egui::Painter, points: impl Iterator<Item = DVec3>, stroke: Stroke) {
        self.polyline_styled(painter, points, stroke, false);
    }
    /// The same, dashed or not.
    fn polyline_styled(&self, painter: &egui::Painter, points: impl Iterator<Item = DVec3>, stroke: Stroke, dashed: bool) {
        let draw = |run: Vec<Pos2>| {
            if dashed {
                painter.extend(egui::Shape::dashed_line(&run, stroke, 9.0, 4.0));
            } else {
                painter.add(egui::Shape::line(run, stroke));
            }
        };
        let mut run: Vec<Pos2> = Vec::new();
        for p in points {
            match self.project(p) {
                Some(s) => run.push(s),
                None => {
                    if run.len() > 1 {
                        draw(std::mem::take(&mut run));
                    }
                    run.clear();
                }
            }
        }
        if run.len() > 1 {
            draw(run);
        }
    }
}

fn dvec(v: &Vec3) -> DVec3 {
    DVec3::new(v[0], v[1], v[2])
}

/// At most this many points of each curve are drawn (the curves are smooth at 200 Hz).
pub const MAX_POINTS: usize = 4000;

/// The 3D trajectory view.
#[derive(Default)]
pub struct TrajectoryView {
    /// The camera; `None` until framed on the first sequence drawn.
    pub camera: Option<OrbitCamera>,
    framed_for: u64,
    /// Keep the body at the centre of the view as the cursor moves.
    pub follow: bool,
}

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "trajectory",
    title: "3D trajectory",
    time_view: true,
    new_view: || -> Box<dyn FigureView> { Box::<TrajectoryView>::default() },
    csv: |ws, selected, _| ws.entries.get(selected).map(|d| csv(d)),
};

impl FigureView for TrajectoryView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        TrajectoryView::ui(self, ui, ctx);
    }
}

impl TrajectoryView {
    /// Draws the figure.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        figure_title_ui(ui, "3D trajectory", data.name());
        let Some(curves) = data.curves() else {
            unavailable_ui(ui, data, "The 3D trajectory");
            return;
        };
        if needs_truth_ui(ui, data, "The 3D trajectory") {
            return;
        }
        let dark = ctx.dark();
        let gt = &curves.position_truth;
        let (lo, hi) = gt
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.min(dvec(p)), hi.max(dvec(p))));
        if self.camera.is_none() || self.framed_for != data.id {
            self.camera = Some(OrbitCamera::framing(lo, hi));
            self.framed_for = data.id;
        }
        // The camera's controls belong to the window, not to an exported figure.
        if !ctx.export {
            ui.horizontal(|ui| {
                if ui.button("Reset camera").clicked() {
                    self.camera = Some(OrbitCamera::framing(lo, hi));
                }
                if ui.button("Top view").clicked() {
                    if let Some(c) = self.camera.as_mut() {
                        c.pitch = 1.55;
                        c.yaw = -std::f64::consts::FRAC_PI_2;
                        // From above the grid's labels sit at its edges: leave room for them.
                        c.distance *= 1.2;
                    }
                }
                ui.checkbox(&mut self.follow, "Follow the body");
                ui.label(RichText::new("drag: orbit · right-drag or shift-drag: pan · scroll: zoom").weak());
            });
        }
        // The key, outside the drawing.
        ui.horizontal_wrapped(|ui| {
            plot::key_swatch_ui(ui, "GT (ground truth)", plot::truth_color(dark), plot::TRUTH_WIDTH, false);
            for &(acc, gyro) in &ctx.settings.combos {
                if curves.position.contains_key(&(acc, gyro)) {
                    plot::combo_swatch_ui(ui, acc, gyro, dark);
                }
            }
            plot::key_swatch_ui(ui, "body axes at the cursor", plot::cursor_color(), 2.5, false);
        });
        let size = ui.available_size();
        let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
        let rect = response.rect;
        painter.rect_filled(rect, 0.0, ui.visuals().extreme_bg_color);
        let Some(camera) = self.camera.as_mut() else { return };
        if response.dragged_by(egui::PointerButton::Secondary) || (response.dragged() && ui.input(|i| i.modifiers.shift)) {
            camera.pan(response.drag_delta(), rect.height());
        } else if response.dragged_by(egui::PointerButton::Primary) {
            camera.orbit(response.drag_delta());
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y + (i.zoom_delta() - 1.0) * 200.0);
            if scroll != 0.0 {
                camera.zoom((f64::from(scroll) * 0.004).exp());
            }
        }
        let k = ctx.cursor.index_in(&curves.time_s).unwrap_or(0).min(gt.len().saturating_sub(1));
        if self.follow {
            if let Some(p) = gt.get(k) {
                camera.target = [p[0], p[1], p[2]];
            }
        }
        let proj = Projector { clip_from_world: camera.clip_from_world(f64::from(rect.width() / rect.height().max(1.0))), rect };
        let painter = painter.with_clip_rect(rect);
        let text = ui.visuals().text_color();
        // Fainter than the ground truth's grey band.
        let grid_color = if dark { Color32::from_gray(38) } else { Color32::from_gray(228) };
        // Ground grid at the lowest point of the ground truth, 1 m spacing, labelled edges.
        let step = nice_step((hi - lo).max_element());
        let (x0, x1) = ((lo.x / step).floor() * step - step, (hi.x / step).ceil() * step + step);
        let (y0, y1) = ((lo.y / step).floor() * step - step, (hi.y / step).ceil() * step + step);
        let z = lo.z.min(0.0);
        let mut x = x0;
        while x <= x1 + 1e-9 {
            proj.polyline(&painter, [DVec3::new(x, y0, z), DVec3::new(x, y1, z)].into_iter(), Stroke::new(1.0, grid_color));
            if let Some(p) = proj.project(DVec3::new(x, y0, z)) {
                painter.text(p, Align2::CENTER_TOP, grid_label(x, step), FontId::proportional(11.0), text);
            }
            x += step;
        }
        let mut y = y0;
        while y <= y1 + 1e-9 {
            proj.polyline(&painter, [DVec3::new(x0, y, z), DVec3::new(x1, y, z)].into_iter(), Stroke::new(1.0, grid_color));
            if let Some(p) = proj.project(DVec3::new(x1, y, z)) {
                painter.text(p, Align2::LEFT_CENTER, format!(" {}", grid_label(y, step)), FontId::proportional(11.0), text);
            }
            y += step;
        }
        // The axis name beyond the first tick of the x edge, in line with its numbers (below the
        // edge's middle it falls off the view from most angles).
        if let Some(p) = proj.project(DVec3::new(x0 - step * 0.7, y0, z)) {
            painter.text(p, Align2::CENTER_CENTER, "x [m]", FontId::proportional(13.0), text);
        }
        if let Some(p) = proj.project(DVec3::new(x1 + step * 0.6, (y0 + y1) * 0.5, z)) {
            painter.text(p, Align2::LEFT_CENTER, "y [m]", FontId::proportional(13.0), text);
        }
        // Vertical scale at the grid corner.
        let zt = (hi.z / step).ceil().max(1.0) * step;
        proj.polyline(&painter, [DVec3::new(x0, y1, z), DVec3::new(x0, y1, zt)].into_iter(), Stroke::new(1.0, grid_color));
        if let Some(p) = proj.project(DVec3::new(x0, y1, zt)) {
            painter.text(p, Align2::CENTER_BOTTOM, format!("z = {} m", grid_label(zt, step)), FontId::proportional(11.0), text);
        }
        let stride = (gt.len() / MAX_POINTS).max(1);
        let sampled = |curve: &'_ [Vec3]| -> Vec<DVec3> {
            let mut v: Vec<DVec3> = curve.iter().step_by(stride).map(dvec).collect();
            if let Some(last) = curve.last() {
                v.push(dvec(last));
            }
            v
        };
        // The truth first, as a wide band; the combinations over it, mixed ones dashed.
        proj.polyline(&painter, sampled(gt).into_iter(), Stroke::new(plot::TRUTH_WIDTH, plot::truth_color(dark)));
        for &(acc, gyro) in &ctx.settings.combos {
            let Some(curve) = curves.position.get(&(acc, gyro)) else { continue };
            let color = plot::combo_color(acc, gyro, dark);
            proj.polyline_styled(&painter, sampled(curve).into_iter(), Stroke::new(1.8, color), plot::combo_dashed(acc, gyro));
            if let Some(p) = curve.get(k).and_then(|p| proj.project(dvec(p))) {
                painter.circle_filled(p, 4.0, color);
            }
        }
        // Body pose at the cursor: the IMU frame's axes, in the cursor's colour (no series uses
        // it), each labelled.
        if let (Some(p), Some(r)) = (gt.get(k), curves.orientation_truth.get(k)) {
            let origin = dvec(p);
            let len = step * 0.6;
            let axis_color = plot::cursor_color();
            if let Some(o) = proj.project(origin) {
                for (i, name) in ["x", "y", "z"].iter().enumerate() {
                    let col = r.matrix().column(i);
                    let tip = origin + DVec3::new(col[0], col[1], col[2]) * len;
                    if let Some(t) = proj.project(tip) {
                        painter.arrow(o, t - o, Stroke::new(2.5, axis_color));
                        painter.text(t, Align2::LEFT_BOTTOM, *name, FontId::proportional(14.0), axis_color);
                    }
                }
                painter.circle_filled(o, 4.5, axis_color);
            }
        }
        painter.text(
            rect.left_bottom() + Vec2::new(8.0, -8.0),
            Align2::LEFT_BOTTOM,
            // A print column has room for the time and the grid only.
            if ctx.print_narrow(ui) {
                format!("t = {:.2} s · grid {} m", ctx.cursor.t_s, step)
            } else {
                format!("t = {:.2} s · body axes: IMU frame (x, y, z) at the cursor · grid {} m", ctx.cursor.t_s, step)
            },
            FontId::proportional(12.0),
            text,
        );
    }
}

/// A grid coordinate with as many decimals as the step needs (and no "-0").
fn grid_label(x: f64, step: f64) -> String {
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    let s = format!("{x:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// A grid spacing of 1, 2 or 5 × 10ᵏ metres giving about 5 to 10 lines across `extent`.
pub fn nice_step(extent: f64) -> f64 {
    let raw = (extent / 6.0).max(1e-3);
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

/// The numbers behind the figure: ground-truth and combination positions over time.
pub fn csv(data: &SequenceData) -> String {
    let mut s = String::from("time_s,gt_x_m,gt_y_m,gt_z_m");
    let Some(c) = data.curves() else { return s + "\n" };
    for (acc, gyro) in c.position.keys() {
        for a in ["x", "y", "z"] {
            let _ = write!(s, ",{}_{}_{a}_m", acc.key(), gyro.key());
        }
    }
    s.push('\n');
    for (i, t) in c.time_s.iter().enumerate() {
        let g = c.position_truth.get(i).copied().unwrap_or_default();
        let _ = write!(s, "{t},{},{},{}", g[0], g[1], g[2]);
        for p in c.position.values() {
            match p.get(i) {
                Some(p) => write!(s, ",{},{},{}", p[0], p[1], p[2]),
                None => write!(s, ",,,"),
            }
            .ok();
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_projects_its_target_to_the_centre() {
        let cam = OrbitCamera::framing(DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 2.0));
        let proj = Projector { clip_from_world: cam.clip_from_world(1.0), rect: Rect::from_min_size(Pos2::ZERO, Vec2::splat(200.0)) };
        let p = proj.project(DVec3::from_array(cam.target)).expect("in front");
        assert!((p.x - 100.0).abs() < 1e-3 && (p.y - 100.0).abs() < 1e-3, "{p:?}");
        // A point behind the eye is not drawn.
        let behind = cam.eye() + (cam.eye() - DVec3::from_array(cam.target));
        assert!(proj.project(behind).is_none());
    }

    #[test]
    fn grid_steps_are_round() {
        assert_eq!(nice_step(6.0), 1.0);
        assert_eq!(nice_step(12.0), 2.0);
        assert_eq!(nice_step(30.0), 5.0);
    }
}

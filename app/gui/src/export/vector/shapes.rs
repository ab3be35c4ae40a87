//! Rectangles, their fill and their stroke on egui's side of the edge with each corner's
//! radius, and meshes, their triangles of one colour merged into one path.

use std::fmt::Write as _;

use egui::epaint::RectShape;
use egui::{Color32, Rect, StrokeKind};

use super::{num, paint, rounded_rect, stroke_attrs, Counts, Writer};

impl Writer {
    pub(super) fn rect(&mut self, r: &RectShape) {
        let stroked = r.stroke.width > 0.0 && r.stroke.color.a() > 0;
        if (r.fill.a() == 0 || r.brush.is_some()) && !stroked {
            if r.brush.is_some() {
                self.counts.skipped += 1;
            }
            return;
        }
        if r.blur_width > 0.0 {
            // A soft shadow (windows, popups): not part of a figure.
            self.counts.skipped += 1;
            return;
        }
        let rotate = if r.angle != 0.0 {
            let c = r.rect.center();
            format!(r#" transform="rotate({} {} {})""#, num(r.angle.to_degrees()), num(c.x), num(c.y))
        } else {
            String::new()
        };
        let radius = |rect: Rect, grow: f32| {
            let cr = r.corner_radius;
            [cr.nw, cr.ne, cr.se, cr.sw].map(|x| (f32::from(x) + grow).min(rect.width().min(rect.height()) / 2.0).max(0.0))
        };
        if r.fill.a() > 0 && r.brush.is_none() {
            self.counts.shapes += 1;
            let _ = writeln!(self.out, "{}", rounded_rect(r.rect, radius(r.rect, 0.0), &paint("fill", r.fill), &rotate));
        }
        if stroked {
            self.counts.shapes += 1;
            // The stroke's centre line: inside, on, or outside the rectangle's edge.
            let half = r.stroke.width / 2.0;
            let grow = match r.stroke_kind {
                StrokeKind::Inside => -half,
                StrokeKind::Middle => 0.0,
                StrokeKind::Outside => half,
            };
            let edge = r.rect.expand(grow);
            if !edge.is_positive() {
                return;
            }
            let attrs = format!(r#" fill="none"{}"#, stroke_attrs(r.stroke.width, r.stroke.color));
            let _ = writeln!(self.out, "{}", rounded_rect(edge, radius(edge, grow), &attrs, &rotate));
        }
    }

    /// Triangles, those of one colour merged into one path (no seams between them).
    pub(super) fn mesh(&mut self, mesh: &egui::Mesh) {
        let mut run: Option<(Color32, String)> = None;
        let flush = |run: &mut Option<(Color32, String)>, out: &mut String, counts: &mut Counts| {
            if let Some((c, d)) = run.take() {
                counts.shapes += 1;
                let _ = writeln!(out, r#"<path d="{d}"{}/>"#, paint("fill", c));
            }
        };
        for tri in mesh.indices.chunks_exact(3) {
            let Some(v) = tri.iter().map(|&i| mesh.vertices.get(i as usize)).collect::<Option<Vec<_>>>() else { continue };
            // The triangle's colour: egui interpolates vertex colours; a figure's fills are flat.
            let color = if v[0].color == v[1].color && v[1].color == v[2].color {
                v[0].color
            } else {
                let avg = |f: fn(&Color32) -> u8| ((v.iter().map(|x| u32::from(f(&x.color))).sum::<u32>() + 1) / 3) as u8;
                Color32::from_rgba_premultiplied(avg(Color32::r), avg(Color32::g), avg(Color32::b), avg(Color32::a))
            };
            if color.a() == 0 {
                continue;
            }
            if run.as_ref().is_some_and(|(c, _)| *c != color) {
                flush(&mut run, &mut self.out, &mut self.counts);
            }
            let d = &mut run.get_or_insert_with(|| (color, String::new())).1;
            let _ = write!(
                d,
                "M{} {} L{} {} L{} {} Z",
                num(v[0].pos.x),
                num(v[0].pos.y),
                num(v[1].pos.x),
                num(v[1].pos.y),
                num(v[2].pos.x),
                num(v[2].pos.y)
            );
        }
        flush(&mut run, &mut self.out, &mut self.counts);
    }
}

//! Vector figures: the shapes egui paints for a frame (`FullOutput::shapes`), written as SVG —
//! text as text in the app's fonts, lines as paths, cells as rectangles, each shape clipped as
//! egui clips it — and that SVG turned into a PDF with the same fonts embedded.
//!
//! Nothing here knows the figures: whatever a view draws through egui comes out, so the SVG is
//! the window's drawing and not a second copy of it.
//!
//! Here the SVG document and each shape by its kind; the attributes in `attrs`, rectangles and
//! meshes in `shapes`, text in `text`, and the SVG's PDF and pixels in `pdf`.

mod attrs;
mod pdf;
mod shapes;
mod text;

use std::fmt::Write as _;

use egui::epaint::{ClippedShape, PathStroke, Shape};
use egui::{Color32, Pos2, Rect, Stroke, Vec2};

use attrs::{curve_d, escape, num, paint, points_d, rounded_rect, stroke_attrs};
pub use pdf::{fontdb, parse, pdf_from_svg, rasterize};

/// What the SVG counts of what it drew and left out (for the notes at its end, and tests).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counts {
    /// Text elements (one per run of a galley row in one format).
    pub texts: usize,
    /// Filled or stroked geometry: rectangles, circles, paths, lines, triangles merged.
    pub shapes: usize,
    /// Paint callbacks and textured meshes (images), which have no vector form here.
    pub skipped: usize,
}

/// The SVG of `shapes` (in egui points, canvas `canvas` points), `width_mm` × `height_mm` on paper.
pub fn svg_from_shapes(shapes: &[ClippedShape], canvas: Vec2, width_mm: f32, height_mm: f32) -> (String, Counts) {
    let mut w = Writer { out: String::new(), defs: String::new(), clips: Vec::new(), counts: Counts::default() };
    let canvas_rect = Rect::from_min_size(Pos2::ZERO, canvas);
    let mut open_clip: Option<Rect> = None;
    for ClippedShape { clip_rect, shape, transform_after_tessellation: moved } in shapes {
        let clip = clip_rect.intersect(canvas_rect);
        if !clip.is_positive() {
            continue;
        }
        // Shapes inside the canvas need no clip; a group per run of one clip rectangle.
        let needed = (!clip.contains_rect(canvas_rect)).then_some(clip);
        if needed != open_clip {
            if open_clip.is_some() {
                w.out.push_str("</g>\n");
            }
            if let Some(c) = needed {
                let id = w.clip_id(c);
                let _ = writeln!(w.out, r#"<g clip-path="url(#{id})">"#);
            }
            open_clip = needed;
        }
        if *moved == egui::emath::TSTransform::IDENTITY {
            w.shape(shape, clip);
        } else {
            // Drawn in its own space, then moved (the clip is in the space it moves to).
            let _ = writeln!(
                w.out,
                r#"<g transform="translate({} {}) scale({})">"#,
                num(moved.translation.x),
                num(moved.translation.y),
                num(moved.scaling)
            );
            w.shape(shape, moved.inverse() * clip);
            w.out.push_str("</g>\n");
        }
    }
    if open_clip.is_some() {
        w.out.push_str("</g>\n");
    }
    let mut svg = String::with_capacity(w.out.len() + w.defs.len() + 1024);
    let _ = writeln!(svg, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{}mm" height="{}mm" viewBox="0 0 {} {}">"#,
        num(width_mm),
        num(height_mm),
        num(canvas.x),
        num(canvas.y)
    );
    let _ = writeln!(
        svg,
        "<!-- drawn by driftlab from egui's shapes; text in Ubuntu Light and Hack (egui's fonts) and DejaVu Sans; {} text runs, {} shapes, {} skipped (paint callbacks, images) -->",
        w.counts.texts, w.counts.shapes, w.counts.skipped
    );
    if !w.defs.is_empty() {
        let _ = writeln!(svg, "<defs>\n{}</defs>", w.defs);
    }
    svg.push_str(&w.out);
    svg.push_str("</svg>\n");
    (svg, w.counts)
}

struct Writer {
    out: String,
    defs: String,
    clips: Vec<Rect>,
    counts: Counts,
}

impl Writer {
    fn clip_id(&mut self, r: Rect) -> String {
        let i = match self.clips.iter().position(|c| *c == r) {
            Some(i) => i,
            None => {
                let i = self.clips.len();
                self.clips.push(r);
                let _ = writeln!(
                    self.defs,
                    r#"<clipPath id="c{i}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"#,
                    num(r.min.x),
                    num(r.min.y),
                    num(r.width()),
                    num(r.height())
                );
                i
            }
        };
        format!("c{i}")
    }

    fn shape(&mut self, shape: &Shape, clip: Rect) {
        match shape {
            Shape::Noop => {}
            Shape::Vec(shapes) => {
                for s in shapes {
                    self.shape(s, clip);
                }
            }
            _ if !clip.intersects(shape.visual_bounding_rect()) => {}
            Shape::Rect(r) => self.rect(r),
            Shape::Circle(c) => {
                if c.fill.a() == 0 && (c.stroke.width <= 0.0 || c.stroke.color.a() == 0) {
                    return;
                }
                self.counts.shapes += 1;
                let _ = writeln!(
                    self.out,
                    r#"<circle cx="{}" cy="{}" r="{}"{}{}/>"#,
                    num(c.center.x),
                    num(c.center.y),
                    num(c.radius),
                    paint("fill", c.fill),
                    stroke_attrs(c.stroke.width, c.stroke.color)
                );
            }
            Shape::Ellipse(e) => {
                self.counts.shapes += 1;
                let rotate = if e.angle != 0.0 {
                    format!(r#" transform="rotate({} {} {})""#, num(e.angle.to_degrees()), num(e.center.x), num(e.center.y))
                } else {
                    String::new()
                };
                let _ = writeln!(
                    self.out,
                    r#"<ellipse cx="{}" cy="{}" rx="{}" ry="{}"{}{}{rotate}/>"#,
                    num(e.center.x),
                    num(e.center.y),
                    num(e.radius.x),
                    num(e.radius.y),
                    paint("fill", e.fill),
                    stroke_attrs(e.stroke.width, e.stroke.color)
                );
            }
            Shape::LineSegment { points, stroke } => self.line(points, *stroke),
            Shape::Path(p) => self.path(&points_d(&p.points, p.closed), p.closed, p.fill, &p.stroke),
            Shape::Band(b) => {
                // The upper boundary forwards, the lower one back: one polygon.
                let mut pts: Vec<Pos2> = b.points.iter().map(|p| Pos2::new(p.x, p.y.min)).collect();
                pts.extend(b.points.iter().rev().map(|p| Pos2::new(p.x, p.y.max)));
                if b.angle != 0.0 {
                    let rot = egui::emath::Rot2::from_angle(b.angle);
                    for p in &mut pts {
                        *p = (rot * p.to_vec2()).to_pos2();
                    }
                }
                self.path(&points_d(&pts, true), true, b.fill, &PathStroke::new(b.stroke.width, b.stroke.color));
            }
            Shape::Text(t) => self.text(t),
            Shape::Mesh(mesh) => {
                if mesh.texture_id != egui::TextureId::default() {
                    // An image (a user texture): no vector form.
                    self.counts.skipped += 1;
                    self.out.push_str("<!-- a textured mesh (image) is not drawn -->\n");
                    return;
                }
                self.mesh(mesh);
            }
            Shape::QuadraticBezier(q) => {
                let d = curve_d('Q', &q.points, q.closed);
                self.path(&d, q.closed, q.fill, &q.stroke);
            }
            Shape::CubicBezier(cb) => {
                let d = curve_d('C', &cb.points, cb.closed);
                self.path(&d, cb.closed, cb.fill, &cb.stroke);
            }
            Shape::Callback(_) => {
                // Custom GPU painting (none of the figures uses one).
                self.counts.skipped += 1;
                self.out.push_str("<!-- a paint callback is not drawn -->\n");
            }
        }
    }

    fn line(&mut self, points: &[Pos2; 2], stroke: Stroke) {
        if stroke.width <= 0.0 || stroke.color.a() == 0 {
            return;
        }
        self.counts.shapes += 1;
        let [a, b] = points;
        let _ = writeln!(
            self.out,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}"{}/>"#,
            num(a.x),
            num(a.y),
            num(b.x),
            num(b.y),
            stroke_attrs(stroke.width, stroke.color)
        );
    }

    fn path(&mut self, d: &str, closed: bool, fill: Color32, stroke: &PathStroke) {
        let color = match &stroke.color {
            egui::epaint::ColorMode::Solid(c) => *c,
            // A gradient stroke: its colour at the start (no figure uses one).
            egui::epaint::ColorMode::UV(f) => f(Rect::ZERO, Pos2::ZERO),
        };
        let fill = if closed { fill } else { Color32::TRANSPARENT };
        let stroked = stroke.width > 0.0 && color.a() > 0;
        if fill.a() == 0 && !stroked {
            return;
        }
        self.counts.shapes += 1;
        let join = if stroked { r#" stroke-linejoin="round""# } else { "" };
        let _ = writeln!(self.out, r#"<path d="{d}"{}{}{join}/>"#, paint("fill", fill), stroke_attrs(stroke.width, color));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short() {
        assert_eq!(num(1.0), "1");
        assert_eq!(num(1.25), "1.25");
        assert_eq!(num(-0.001), "0");
        assert_eq!(num(249.449), "249.45");
    }

    #[test]
    fn premultiplied_colours_are_written_straight() {
        assert_eq!(paint("fill", Color32::from_rgb(0xE6, 0x9F, 0x00)), r##" fill="#e69f00""##);
        let half = Color32::from_rgba_unmultiplied(255, 0, 0, 128);
        assert_eq!(paint("fill", half), r##" fill="#ff0000" fill-opacity="0.5""##);
        assert_eq!(paint("fill", Color32::TRANSPARENT), r#" fill="none""#);
    }

    #[test]
    fn a_frame_of_egui_becomes_svg_with_text_clips_and_rects() {
        let ctx = egui::Context::default();
        crate::platform::fonts::install(&ctx);
        let run = |ctx: &egui::Context| {
            ctx.run_ui(
                egui::RawInput { screen_rect: Some(Rect::from_min_size(Pos2::ZERO, Vec2::new(300.0, 200.0))), ..Default::default() },
                |ui| {
                    egui::CentralPanel::default().show(ui, |ui| {
                        ui.label("ATE [m] ‖ω‖");
                        let (rect, _) = ui.allocate_exact_size(Vec2::splat(40.0), egui::Sense::hover());
                        ui.painter().rect_filled(rect, 0.0, Color32::from_rgb(68, 1, 84));
                        ui.painter().with_clip_rect(rect.shrink(5.0)).circle_filled(rect.center(), 30.0, Color32::RED);
                    });
                },
            )
        };
        // Fonts load in the first pass; no renderer here takes the textures.
        run(&ctx).textures_delta.clear();
        let mut out = run(&ctx);
        out.textures_delta.clear();
        let (svg, counts) = svg_from_shapes(&out.shapes, Vec2::new(300.0, 200.0), 88.0, 58.7);
        assert!(svg.contains("ATE [m] ‖ω‖"), "{svg}");
        assert!(svg.contains(r##"fill="#440154""##), "{svg}");
        assert!(svg.contains("<clipPath"), "{svg}");
        assert!(counts.texts >= 1 && counts.shapes >= 2 && counts.skipped == 0, "{counts:?}");
        let tree = parse(&svg).expect("parses");
        assert!((tree.size().width() - 88.0 / 25.4 * 96.0).abs() < 0.1);
        let pdf = pdf_from_svg(&svg).expect("pdf");
        assert!(pdf.starts_with(b"%PDF"));
        let img = rasterize(&svg, [300, 200]).expect("renders");
        assert_eq!(img.dimensions(), (300, 200));
    }
}

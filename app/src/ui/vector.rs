//! Vector figures: the shapes egui paints for a frame (`FullOutput::shapes`), written as SVG —
//! text as text in the app's fonts, lines as paths, cells as rectangles, each shape clipped as
//! egui clips it — and that SVG turned into a PDF with the same fonts embedded.
//!
//! Nothing here knows the figures: whatever a view draws through egui comes out, so the SVG is
//! the window's drawing and not a second copy of it.

use std::fmt::Write as _;
use std::sync::{Arc, OnceLock};

use anyhow::{anyhow, Context, Result};
use egui::epaint::{ClippedShape, Galley, PathStroke, RectShape, Shape, TextShape};
use egui::{Color32, FontFamily, Pos2, Rect, Stroke, StrokeKind, Vec2};
use resvg::usvg;

/// The font families of the SVG, as a viewer without the embedded fonts can substitute them:
/// egui's proportional font is Ubuntu Light, its monospace Hack, and the app adds DejaVu Sans.
const PROPORTIONAL: &str = "Ubuntu, 'Ubuntu Light', 'DejaVu Sans', sans-serif";
const MONOSPACE: &str = "Hack, 'DejaVu Sans Mono', 'DejaVu Sans', monospace";

/// The fonts the app draws with (egui's defaults and DejaVu Sans), for usvg to lay out, render
/// and embed the SVG's text exactly as the window does.
pub fn fontdb() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        for data in super::fonts::definitions().font_data.values() {
            let bytes: &[u8] = (*data.font).as_ref();
            db.load_font_data(bytes.to_vec());
        }
        db.set_sans_serif_family("Ubuntu");
        db.set_monospace_family("Hack");
        Arc::new(db)
    })
    .clone()
}

/// usvg's options with the app's fonts; 96 user units per inch, as usvg assumes.
fn usvg_options() -> usvg::Options<'static> {
    usvg::Options { font_family: "Ubuntu".into(), fontdb: fontdb(), ..usvg::Options::default() }
}

/// Parses `svg` with the app's fonts.
pub fn parse(svg: &str) -> Result<usvg::Tree> {
    usvg::Tree::from_str(svg, &usvg_options()).map_err(|e| anyhow!("the SVG does not parse: {e}"))
}

/// A PDF of `svg`, its text embedded (subset) in the app's fonts, one page of the SVG's size.
pub fn pdf_from_svg(svg: &str) -> Result<Vec<u8>> {
    let tree = parse(svg)?;
    // usvg measures at 96 per inch; PDF pages are in points (72 per inch).
    let page = svg2pdf::PageOptions { dpi: 96.0 };
    svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), page).map_err(|e| anyhow!("converting the SVG to PDF: {e}"))
}

/// `svg` rendered by resvg at `size` pixels (stretched to it): what a viewer shows.
pub fn rasterize(svg: &str, size: [u32; 2]) -> Result<image::RgbaImage> {
    let tree = parse(svg)?;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size[0], size[1]).context("an empty image size")?;
    let s = tree.size();
    let transform = resvg::tiny_skia::Transform::from_scale(size[0] as f32 / s.width(), size[1] as f32 / s.height());
    resvg::render(&tree, transform, &mut pixmap.as_mut());
    // tiny-skia holds premultiplied RGBA; images are straight.
    let mut out = image::RgbaImage::new(size[0], size[1]);
    for (px, c) in out.pixels_mut().zip(pixmap.pixels()) {
        let c = c.demultiply();
        *px = image::Rgba([c.red(), c.green(), c.blue(), c.alpha()]);
    }
    Ok(out)
}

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

/// A coordinate or size with two decimals (a hundredth of a point), trailing zeros dropped.
/// Path data of a Bézier curve: `M` to the first point, then `command` (`Q` or `C`) through the rest.
fn curve_d(command: char, points: &[Pos2], closed: bool) -> String {
    let mut d = String::new();
    for (i, p) in points.iter().enumerate() {
        let lead = match i {
            0 => "M".to_string(),
            1 => format!(" {command}"),
            _ => " ".to_string(),
        };
        let _ = write!(d, "{lead}{} {}", num(p.x), num(p.y));
    }
    if closed {
        d.push_str(" Z");
    }
    d
}

fn num(x: f32) -> String {
    let mut s = format!("{x:.2}");
    while s.contains('.') && (s.ends_with('0') || s.ends_with('.')) {
        s.pop();
    }
    if s == "-0" {
        s = "0".into();
    }
    s
}

/// ` fill="#rrggbb"` (and its opacity) of a premultiplied egui colour; `none` when transparent.
fn paint(attr: &str, c: Color32) -> String {
    if c.a() == 0 {
        return format!(r#" {attr}="none""#);
    }
    let [r, g, b, a] = c.to_srgba_unmultiplied();
    let mut s = format!(r##" {attr}="#{r:02x}{g:02x}{b:02x}""##);
    if a < 255 {
        let _ = write!(s, r#" {attr}-opacity="{}""#, num(f32::from(a) / 255.0));
    }
    s
}

fn stroke_attrs(width: f32, color: Color32) -> String {
    if width <= 0.0 || color.a() == 0 {
        return r#" stroke="none""#.into();
    }
    format!(r#"{} stroke-width="{}""#, paint("stroke", color), num(width))
}

fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            c if c.is_control() => s.push(' '),
            c => s.push(c),
        }
    }
    s
}

fn points_d(points: &[Pos2], closed: bool) -> String {
    let mut d = String::with_capacity(points.len() * 14);
    for (i, p) in points.iter().enumerate() {
        let _ = write!(d, "{}{} {}", if i == 0 { "M" } else { " L" }, num(p.x), num(p.y));
    }
    if closed {
        d.push_str(" Z");
    }
    d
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

    fn rect(&mut self, r: &RectShape) {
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
    fn mesh(&mut self, mesh: &egui::Mesh) {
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

    /// Each row of the galley as `<text>` runs of one format, every glyph at egui's position
    /// (so the text sits exactly where the window has it, whatever the viewer's shaping).
    fn text(&mut self, t: &TextShape) {
        let galley: &Galley = &t.galley;
        if galley.is_empty() {
            return;
        }
        let sections = glyph_sections(galley);
        let rotated = t.angle != 0.0;
        if rotated {
            let _ = writeln!(self.out, r#"<g transform="rotate({} {} {})">"#, num(t.angle.to_degrees()), num(t.pos.x), num(t.pos.y));
        }
        for (placed, row_sections) in galley.rows.iter().zip(&sections) {
            let origin = t.pos + placed.pos.to_vec2();
            let glyphs = &placed.row.glyphs;
            let mut start = 0;
            while start < glyphs.len() {
                let section = row_sections[start];
                let mut end = start + 1;
                while end < glyphs.len() && row_sections[end] == section {
                    end += 1;
                }
                self.text_run(t, galley, section, origin, &glyphs[start..end]);
                start = end;
            }
            if t.underline.width > 0.0 && t.underline.color.a() > 0 {
                let y = origin.y + placed.row.size.y;
                self.line(&[Pos2::new(origin.x, y), Pos2::new(origin.x + placed.row.size.x, y)], t.underline);
            }
        }
        if rotated {
            self.out.push_str("</g>\n");
        }
    }

    fn text_run(&mut self, t: &TextShape, galley: &Galley, section: usize, origin: Pos2, glyphs: &[egui::epaint::text::Glyph]) {
        let Some(format) = galley.job.sections.get(section).map(|s| &s.format) else { return };
        let (Some(first), Some(last)) = (glyphs.first(), glyphs.last()) else { return };
        let mut color = if format.color == Color32::PLACEHOLDER { t.fallback_color } else { format.color };
        if let Some(c) = t.override_text_color {
            color = c;
        }
        color = color.gamma_multiply(t.opacity_factor);
        // Backgrounds (badges) under the text.
        if format.background.a() > 0 {
            let r = Rect::from_min_max(origin + first.logical_rect().min.to_vec2(), origin + last.logical_rect().max.to_vec2());
            self.counts.shapes += 1;
            let _ = writeln!(self.out, "{}", rounded_rect(r.expand(format.expand_bg), [0.0; 4], &paint("fill", format.background), ""));
        }
        let visible = glyphs.iter().any(|g| !g.chr.is_whitespace());
        if visible && color.a() > 0 {
            self.counts.texts += 1;
            // Clusters: a character that takes no room (nothing of its own, at the x of the
            // next) continues the glyph before it: the "i" of egui's "fi" ligature glyph, a
            // combining mark after its base.
            let mut clusters: Vec<(f32, String)> = Vec::new();
            for (k, g) in glyphs.iter().enumerate() {
                let x = origin.x + g.pos.x;
                let no_room = g.advance_width.abs() < 1e-3 || glyphs.get(k + 1).is_some_and(|n| (n.pos.x - g.pos.x).abs() < 1e-3);
                match clusters.last_mut() {
                    Some((_, chars)) if no_room && !g.chr.is_whitespace() => chars.push(g.chr),
                    _ => clusters.push((x, g.chr.to_string())),
                }
            }
            // egui draws an f-ligature as one glyph: written as that character (which the font
            // maps to the same glyph), the viewer neither re-shapes nor spaces it apart.
            for (_, c) in &mut clusters {
                let lig = match c.as_str() {
                    "fi" => Some('\u{FB01}'),
                    "fl" => Some('\u{FB02}'),
                    "ff" => Some('\u{FB00}'),
                    "ffi" => Some('\u{FB03}'),
                    "ffl" => Some('\u{FB04}'),
                    _ => None,
                };
                if let Some(l) = lig {
                    *c = l.to_string();
                }
            }
            let (xs, text) = if clusters.iter().all(|(_, c)| c.chars().count() == 1) {
                // One x per character.
                let xs: Vec<String> = clusters.iter().map(|(x, _)| num(*x)).collect();
                (format!(r#" x="{}""#, xs.join(" ")), escape(&clusters.iter().map(|(_, c)| c.as_str()).collect::<String>()))
            } else {
                let spans: String = clusters.iter().map(|(x, c)| format!(r#"<tspan x="{}">{}</tspan>"#, num(*x), escape(c))).collect();
                (String::new(), spans)
            };
            let (family, weight) = match &format.font_id.family {
                FontFamily::Proportional => (PROPORTIONAL.to_string(), r#" font-weight="300""#),
                FontFamily::Monospace => (MONOSPACE.to_string(), ""),
                FontFamily::Name(name) => (format!("'{}', {PROPORTIONAL}", escape(name)), ""),
            };
            let italic = if format.italics { r#" font-style="italic""# } else { "" };
            let _ = writeln!(
                self.out,
                r#"<text xml:space="preserve"{xs} y="{}" font-family="{family}"{weight}{italic} font-size="{}"{}>{text}</text>"#,
                num(origin.y + first.pos.y),
                num(format.font_id.size),
                paint("fill", color),
            );
        }
        for (stroke, at) in [(format.underline, 1.0), (format.strikethrough, 0.5)] {
            if stroke.width > 0.0 && stroke.color.a() > 0 {
                let y = origin.y + first.pos.y - first.font_ascent + first.line_height * at;
                self.line(&[Pos2::new(origin.x + first.pos.x, y), Pos2::new(origin.x + last.max_x(), y)], stroke);
            }
        }
    }
}

/// The job's section of each glyph of each row: glyphs follow the text's characters in order
/// (newlines have none, an elision mark is not in the text and keeps the section before it).
fn glyph_sections(galley: &Galley) -> Vec<Vec<usize>> {
    let job = &galley.job;
    let chars: Vec<(usize, char)> = job.text.char_indices().collect();
    let section_of =
        |byte: usize| job.sections.iter().position(|s| (s.byte_range.start.0..s.byte_range.end.0).contains(&byte)).unwrap_or(0);
    let mut next = 0;
    let mut current = 0;
    galley
        .rows
        .iter()
        .map(|row| {
            row.row
                .glyphs
                .iter()
                .map(|g| {
                    if let Some(k) = (next..chars.len().min(next + 4)).find(|&k| chars[k].1 == g.chr) {
                        next = k + 1;
                        current = section_of(chars[k].0);
                    }
                    current
                })
                .collect()
        })
        .collect()
}

/// A rectangle with corner radii `[nw, ne, se, sw]`, as a `<rect>` or, when they differ, a path.
fn rounded_rect(r: Rect, radii: [f32; 4], attrs: &str, extra: &str) -> String {
    let [nw, ne, se, sw] = radii;
    if nw == ne && ne == se && se == sw {
        let rx = if nw > 0.0 { format!(r#" rx="{}""#, num(nw)) } else { String::new() };
        return format!(
            r#"<rect x="{}" y="{}" width="{}" height="{}"{rx}{attrs}{extra}/>"#,
            num(r.min.x),
            num(r.min.y),
            num(r.width()),
            num(r.height())
        );
    }
    let (x0, y0, x1, y1) = (r.min.x, r.min.y, r.max.x, r.max.y);
    let arc =
        |rad: f32, x: f32, y: f32| if rad > 0.0 { format!(" A{0} {0} 0 0 1 {1} {2}", num(rad), num(x), num(y)) } else { String::new() };
    let d = format!(
        "M{} {} L{} {}{} L{} {}{} L{} {}{} L{} {}{} Z",
        num(x0 + nw),
        num(y0),
        num(x1 - ne),
        num(y0),
        arc(ne, x1, y0 + ne),
        num(x1),
        num(y1 - se),
        arc(se, x1 - se, y1),
        num(x0 + sw),
        num(y1),
        arc(sw, x0, y1 - sw),
        num(x0),
        num(y0 + nw),
        arc(nw, x0 + nw, y0),
    );
    format!(r#"<path d="{d}"{attrs}{extra}/>"#)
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
        super::super::fonts::install(&ctx);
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

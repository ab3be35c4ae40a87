//! The SVG's words: numbers short, colours straight with their opacity, strokes, escaped text,
//! and the path data of polylines, curves and rounded rectangles, for every element to share.

use std::fmt::Write as _;

use egui::{Color32, Pos2, Rect};

/// A coordinate or size with two decimals (a hundredth of a point), trailing zeros dropped.
/// Path data of a Bézier curve: `M` to the first point, then `command` (`Q` or `C`) through the rest.
pub(super) fn curve_d(command: char, points: &[Pos2], closed: bool) -> String {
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

pub(super) fn num(x: f32) -> String {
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
pub(super) fn paint(attr: &str, c: Color32) -> String {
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

pub(super) fn stroke_attrs(width: f32, color: Color32) -> String {
    if width <= 0.0 || color.a() == 0 {
        return r#" stroke="none""#.into();
    }
    format!(r#"{} stroke-width="{}""#, paint("stroke", color), num(width))
}

pub(super) fn escape(text: &str) -> String {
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

pub(super) fn points_d(points: &[Pos2], closed: bool) -> String {
    let mut d = String::with_capacity(points.len() * 14);
    for (i, p) in points.iter().enumerate() {
        let _ = write!(d, "{}{} {}", if i == 0 { "M" } else { " L" }, num(p.x), num(p.y));
    }
    if closed {
        d.push_str(" Z");
    }
    d
}

/// A rectangle with corner radii `[nw, ne, se, sw]`, as a `<rect>` or, when they differ, a path.
pub(super) fn rounded_rect(r: Rect, radii: [f32; 4], attrs: &str, extra: &str) -> String {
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

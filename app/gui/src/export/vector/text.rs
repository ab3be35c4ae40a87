//! Text: each galley row as `<text>` runs of one format, every glyph where egui put it, in the
//! font families a viewer can substitute; ligatures and combining marks kept whole.

use std::fmt::Write as _;

use egui::epaint::{Galley, TextShape};
use egui::{Color32, FontFamily, Pos2, Rect};

use super::{escape, num, paint, rounded_rect, Writer};

/// The font families of the SVG, as a viewer without the embedded fonts can substitute them:
/// egui's proportional font is Ubuntu Light, its monospace Hack, and the app adds DejaVu Sans.
const PROPORTIONAL: &str = "Ubuntu, 'Ubuntu Light', 'DejaVu Sans', sans-serif";
const MONOSPACE: &str = "Hack, 'DejaVu Sans Mono', 'DejaVu Sans', monospace";

impl Writer {
    /// Each row of the galley as `<text>` runs of one format, every glyph at egui's position
    /// (so the text sits exactly where the window has it, whatever the viewer's shaping).
    pub(super) fn text(&mut self, t: &TextShape) {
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

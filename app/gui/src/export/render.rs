//! Export: figures to PNG, SVG and PDF at a pixel size or a size for print, drawn offscreen by
//! the same view code as the window (PNG: egui_kittest's wgpu renderer, which also runs on a
//! software Vulkan driver; SVG and PDF: the frame's shapes through [`crate::export::vector`]), the
//! numbers behind each figure to CSV, and every table to CSV, Markdown and LaTeX.

use anyhow::Result;

use crate::model::state::{Settings, ViewKind};
use crate::model::workspace::Workspace;

pub use crate::model::state::FigureFormat;

/// Millimetres per typographic point (1/72 inch).
const MM_PER_PT: f32 = 25.4 / 72.0;

/// egui's body text size, points: the size every figure's layout is designed around.
pub const DESIGN_BODY_PT: f32 = 12.5;

/// A figure's size on paper and the size of its text.
///
/// The view is laid out on a canvas of `width / k` × `height / k` egui points with
/// `k = font_pt / 12.5` (egui's body size), and each egui point is printed as `k` typographic
/// points: body text comes out at `font_pt`, and every line width, spacing and hand-set font
/// size of the figure scales with it, whatever the screen's zoom. A PNG renders that layout at
/// `dpi`; an SVG or PDF is `width_mm` × `height_mm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureSize {
    /// Width on paper, millimetres.
    pub width_mm: f32,
    /// Height on paper, millimetres.
    pub height_mm: f32,
    /// Body text, typographic points (small text is 0.85 of it, headings 1.2).
    pub font_pt: f32,
    /// Pixels per inch of a PNG.
    pub dpi: f32,
}

impl FigureSize {
    /// One IEEE column: 88 mm × 66 mm, 8 pt text.
    pub const COLUMN: FigureSize = FigureSize { width_mm: 88.0, height_mm: 66.0, font_pt: 8.0, dpi: 300.0 };
    /// The page's width (IEEE's two columns): 181 mm × 100 mm, 8 pt text.
    pub const PAGE: FigureSize = FigureSize { width_mm: 181.0, height_mm: 100.0, font_pt: 8.0, dpi: 300.0 };
    /// A 16:9 slide (254 mm × 142.9 mm, the 10 in wide format), 14 pt text.
    pub const SLIDE: FigureSize = FigureSize { width_mm: 254.0, height_mm: 142.875, font_pt: 14.0, dpi: 300.0 };
    /// The names of the presets, for messages.
    pub const PRESETS: [&'static str; 3] = ["column", "page", "slide"];

    /// The preset named `name`: `column`, `page` or `slide`.
    pub fn preset(name: &str) -> Option<FigureSize> {
        match name.to_ascii_lowercase().as_str() {
            "column" => Some(Self::COLUMN),
            "page" => Some(Self::PAGE),
            "slide" => Some(Self::SLIDE),
            _ => None,
        }
    }
    /// The screen's layout at `pixels` (one pixel per egui point, screen text): what the PNG
    /// export draws without a preset.
    pub fn from_pixels(pixels: [u32; 2]) -> FigureSize {
        FigureSize { width_mm: pixels[0] as f32 * MM_PER_PT, height_mm: pixels[1] as f32 * MM_PER_PT, font_pt: DESIGN_BODY_PT, dpi: 72.0 }
    }
    /// Whether this is [`FigureSize::from_pixels`]' screen layout (egui's own text styles).
    pub fn is_screen(&self) -> bool {
        self.dpi == 72.0 && self.font_pt == DESIGN_BODY_PT
    }
    /// Typographic points per egui point.
    pub fn pt_per_point(&self) -> f32 {
        self.font_pt / DESIGN_BODY_PT
    }
    /// The canvas the view is laid out on, egui points.
    pub fn canvas_points(&self) -> egui::Vec2 {
        let k = self.pt_per_point();
        // Whole points where they nearly are (a pixel size round-tripped through millimetres).
        let snap = |x: f32| if (x - x.round()).abs() < 1e-3 { x.round() } else { x };
        egui::Vec2::new(snap(self.width_mm / MM_PER_PT / k), snap(self.height_mm / MM_PER_PT / k))
    }
    /// Pixels per egui point of a PNG.
    pub fn pixels_per_point(&self) -> f32 {
        self.dpi / 72.0 * self.pt_per_point()
    }
    /// The PNG's size, pixels.
    pub fn pixels(&self) -> [u32; 2] {
        let px = |mm: f32| (mm / 25.4 * self.dpi).round().max(1.0) as u32;
        [px(self.width_mm), px(self.height_mm)]
    }
    /// Whether the size is one the renderer can draw (positive, at most 16384 pixels a side,
    /// text from 4 to 40 pt); otherwise why not.
    pub fn check(&self) -> Result<()> {
        let ok = |x: f32| x.is_finite() && x > 0.0;
        if !(ok(self.width_mm) && ok(self.height_mm) && ok(self.dpi)) {
            anyhow::bail!("the figure's width, height and dpi must be positive");
        }
        if !(4.0..=40.0).contains(&self.font_pt) {
            anyhow::bail!("the font size must be between 4 and 40 pt (got {})", self.font_pt);
        }
        let [w, h] = self.pixels();
        if w > 16384 || h > 16384 || w < 16 || h < 16 {
            anyhow::bail!("{w} × {h} pixels is outside what the renderer draws (16 to 16384 a side): change the size or --dpi");
        }
        Ok(())
    }
}

/// The numbers behind `figure` for the selected sequence, as CSV (with the default settings).
pub fn figure_csv(figure: ViewKind, ws: &Workspace, selected: usize) -> Option<String> {
    figure_csv_with(figure, ws, selected, &Settings::default())
}

/// The numbers behind `figure` for the selected sequence as drawn with `settings`, as CSV
/// (Teaching's are the drift figure's, Tables' the biases').
pub fn figure_csv_with(figure: ViewKind, ws: &Workspace, selected: usize, settings: &Settings) -> Option<String> {
    let figure = match figure {
        ViewKind::Teaching => ViewKind::Drift,
        ViewKind::Tables => ViewKind::Biases,
        other => other,
    };
    ws.entries.get(selected)?;
    (figure.figure()?.csv)(ws, selected, settings)
}

#[cfg(not(target_arch = "wasm32"))]
pub use offscreen::{figure_harness, figure_harness_at, figure_svg, render_figure, render_figure_at, save_png, write_figure};

#[cfg(not(target_arch = "wasm32"))]
mod offscreen {
    use std::path::Path;

    use anyhow::{anyhow, Context, Result};
    use egui_kittest::Harness;

    use super::{FigureFormat, FigureSize};
    use crate::model::cursor::TimeCursor;
    use crate::model::state::{Settings, ViewKind};
    use crate::model::workspace::Workspace;
    use crate::views::ViewCtx;

    /// Renders `figure` of sequence `selected` offscreen at `size` pixels (1 pixel per point)
    /// through the same view code as the window, with `settings` (theme, variants, combinations)
    /// and the cursor at `cursor_s`.
    pub fn render_figure(
        figure: ViewKind,
        ws: &Workspace,
        selected: usize,
        settings: &Settings,
        cursor_s: f64,
        size: [u32; 2],
    ) -> Result<image::RgbaImage> {
        render_figure_at(figure, ws, selected, settings, cursor_s, &FigureSize::from_pixels(size))
    }

    /// Renders `figure` at `size` (a print size: its layout, at its dpi).
    pub fn render_figure_at(
        figure: ViewKind,
        ws: &Workspace,
        selected: usize,
        settings: &Settings,
        cursor_s: f64,
        size: &FigureSize,
    ) -> Result<image::RgbaImage> {
        let mut harness = figure_harness_at(figure, ws, selected, settings, cursor_s, size, true)?;
        harness.render().map_err(|e| anyhow!("rendering {} offscreen: {e}", figure.key()))
    }

    /// The offscreen drawing behind [`render_figure`], settled, for tests to look into (its
    /// widgets are in its accessibility tree).
    pub fn figure_harness<'a>(
        figure: ViewKind,
        ws: &'a Workspace,
        selected: usize,
        settings: &Settings,
        cursor_s: f64,
        size: [u32; 2],
    ) -> Result<Harness<'a>> {
        figure_harness_at(figure, ws, selected, settings, cursor_s, &FigureSize::from_pixels(size), true)
    }

    /// `figure` drawn offscreen on `size`'s canvas, settled; `gpu`: with the wgpu renderer (for
    /// pixels; the vector path needs only the shapes).
    pub fn figure_harness_at<'a>(
        figure: ViewKind,
        ws: &'a Workspace,
        selected: usize,
        settings: &Settings,
        cursor_s: f64,
        size: &FigureSize,
        gpu: bool,
    ) -> Result<Harness<'a>> {
        let def = figure.figure().with_context(|| format!("{} is not a figure", figure.key()))?;
        let Some(data) = ws.entries.get(selected).cloned() else { return Err(anyhow!("no sequence to draw")) };
        size.check()?;
        let mut settings = settings.clone();
        settings.view = figure;
        let mut cursor = TimeCursor { t_s: cursor_s, duration_s: data.duration_s(), ..TimeCursor::default() };
        let mut view = (def.new_view)();
        let mut selected = selected;
        let theme = if settings.dark { egui::Theme::Dark } else { egui::Theme::Light };
        let print = !size.is_screen();
        let builder = Harness::builder()
            .with_size(size.canvas_points())
            .with_pixels_per_point(size.pixels_per_point())
            .with_theme(theme)
            .with_accessibility_check(false)
            .with_context_setup(move |ctx| {
                crate::platform::fonts::install(ctx);
                if print {
                    print_style(ctx);
                }
            });
        let builder = if gpu { builder.wgpu() } else { builder };
        let mut harness = builder.build_ui(move |ui| {
            ui.ctx().set_theme(theme);
            // On paper the page is the margin: a thin one, on white.
            let frame = egui::Frame::central_panel(ui.style());
            let frame = if print { frame.inner_margin(3.0) } else { frame };
            egui::CentralPanel::default().frame(frame).show(ui, |ui| {
                let mut ctx = ViewCtx {
                    data: &data,
                    selected: &mut selected,
                    workspace: ws,
                    settings: &mut settings,
                    cursor: &mut cursor,
                    export: true,
                    print,
                };
                crate::plot::with_print(print, || view.ui(ui, &mut ctx));
            });
        });
        // Layout settles over a couple of frames (text sizes, panel widths).
        harness.run_steps(4);
        Ok(harness)
    }

    /// Text styles for print, relative to the body size: small text no smaller than 0.85 of
    /// it (egui's 0.72 is too small on paper), headings 1.2.
    fn print_style(ctx: &egui::Context) {
        use egui::{FontFamily, FontId, TextStyle};
        let body = super::DESIGN_BODY_PT;
        ctx.all_styles_mut(|style| {
            style.text_styles = [
                (TextStyle::Small, FontId::new(0.85 * body, FontFamily::Proportional)),
                (TextStyle::Body, FontId::new(body, FontFamily::Proportional)),
                (TextStyle::Button, FontId::new(body, FontFamily::Proportional)),
                (TextStyle::Monospace, FontId::new(body, FontFamily::Monospace)),
                (TextStyle::Heading, FontId::new(1.2 * body, FontFamily::Proportional)),
            ]
            .into();
        });
        ctx.style_mut_of(egui::Theme::Light, |style| style.visuals.panel_fill = egui::Color32::WHITE);
    }

    /// The SVG of `figure` at `size` (the frame's shapes, as the window draws them).
    pub fn figure_svg(
        figure: ViewKind,
        ws: &Workspace,
        selected: usize,
        settings: &Settings,
        cursor_s: f64,
        size: &FigureSize,
    ) -> Result<String> {
        let harness = figure_harness_at(figure, ws, selected, settings, cursor_s, size, false)?;
        let (svg, _) =
            crate::export::vector::svg_from_shapes(&harness.output().shapes, size.canvas_points(), size.width_mm, size.height_mm);
        Ok(svg)
    }

    /// Draws `figure` of sequence `selected` with `settings` (and the cursor at `cursor_s`) at
    /// `size` and writes it to `path` (atomically) in `format`.
    #[allow(clippy::too_many_arguments)]
    pub fn write_figure(
        figure: ViewKind,
        ws: &Workspace,
        selected: usize,
        settings: &Settings,
        cursor_s: f64,
        size: &FigureSize,
        format: FigureFormat,
        path: &Path,
    ) -> Result<()> {
        let bytes = match format {
            FigureFormat::Png => {
                let image = render_figure_at(figure, ws, selected, settings, cursor_s, size)?;
                return save_png(&image, path);
            }
            FigureFormat::Svg => figure_svg(figure, ws, selected, settings, cursor_s, size)?.into_bytes(),
            FigureFormat::Pdf => {
                let svg = figure_svg(figure, ws, selected, settings, cursor_s, size)?;
                crate::export::vector::pdf_from_svg(&svg).with_context(|| format!("writing {}", path.display()))?
            }
        };
        crate::platform::dialogs::create_parent(path)?;
        driftlab_engine::files::write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
    }

    /// Writes `image` as a PNG to `path` (atomically).
    pub fn save_png(image: &image::RgbaImage, path: &Path) -> Result<()> {
        crate::platform::dialogs::create_parent(path)?;
        let mut bytes = Vec::new();
        image
            .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
            .with_context(|| format!("encoding {}", path.display()))?;
        driftlab_engine::files::write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
    }
}

/// `image` as PNG bytes (the browser's figure export: a screen capture, downloaded).
#[cfg(target_arch = "wasm32")]
pub fn encode_png(image: &egui::ColorImage) -> Result<Vec<u8>> {
    use anyhow::Context as _;
    let [w, h] = image.size;
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w as u32, h as u32);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().context("encoding the PNG")?;
    writer.write_image_data(image.as_raw()).context("encoding the PNG")?;
    writer.finish().context("encoding the PNG")?;
    Ok(bytes)
}

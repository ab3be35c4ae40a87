//! Export: figures to PNG at a chosen size, rendered offscreen by the same code that draws the
//! window (egui_kittest's wgpu renderer, which also runs on a software Vulkan driver), the numbers
//! behind each figure to CSV, and every table to CSV, Markdown and LaTeX.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use driftlab_engine::report::{write_atomic, Table};

use super::state::{Settings, ViewKind};
use super::views;
use super::workspace::Workspace;

/// A text format of the report's tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableFormat {
    /// Comma-separated values, full precision.
    Csv,
    /// GitHub-flavoured Markdown.
    Markdown,
    /// LaTeX with booktabs.
    Latex,
}

impl TableFormat {
    /// All three.
    pub const ALL: [TableFormat; 3] = [TableFormat::Csv, TableFormat::Markdown, TableFormat::Latex];
    /// Button text.
    pub fn name(self) -> &'static str {
        match self {
            TableFormat::Csv => "CSV",
            TableFormat::Markdown => "Markdown",
            TableFormat::Latex => "LaTeX",
        }
    }
    /// File extension.
    pub fn extension(self) -> &'static str {
        match self {
            TableFormat::Csv => "csv",
            TableFormat::Markdown => "md",
            TableFormat::Latex => "tex",
        }
    }
    /// `table` in this format (the engine's renderers).
    pub fn render(self, table: &Table) -> String {
        match self {
            TableFormat::Csv => table.to_csv(),
            TableFormat::Markdown => table.to_markdown(),
            TableFormat::Latex => table.to_latex(),
        }
    }
}

/// Creates the folder `path` goes in, if it has one.
pub fn create_parent(path: &Path) -> Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display())),
        _ => Ok(()),
    }
}

/// Writes each table as `<dir>/<name>.<ext>`; returns the files written.
pub fn write_tables(tables: &[Table], format: TableFormat, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = Vec::new();
    for t in tables {
        let path = dir.join(format!("{}.{}", t.name, format.extension()));
        write_atomic(&path, format.render(t).as_bytes()).with_context(|| format!("writing {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// Asks for a folder and writes the tables there (in the browser: downloads them); returns what
/// to tell the user.
pub fn save_tables_dialog(tables: &[Table], format: TableFormat) -> String {
    #[cfg(target_arch = "wasm32")]
    {
        // The browser downloads one file: the table, or all of them one after the other.
        let name = match tables {
            [one] => format!("{}.{}", one.name, format.extension()),
            _ => format!("driftlab_tables.{}", format.extension()),
        };
        let text: Vec<String> = tables.iter().map(|t| format.render(t)).collect();
        match crate::web::download(&name, text.join("\n").as_bytes()) {
            Ok(()) => format!("downloaded {name}"),
            Err(e) => format!("download failed: {e}"),
        }
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let Some(dir) = pick_folder("Folder for the tables") else { return "export cancelled".into() };
        match write_tables(tables, format, &dir) {
            Ok(files) => format!("wrote {} {} file(s) to {}", files.len(), format.name(), dir.display()),
            Err(e) => format!("export failed: {e:#}"),
        }
    }
}

/// The numbers behind `figure` for the selected sequence, as CSV (with the default settings).
pub fn figure_csv(figure: ViewKind, ws: &Workspace, selected: usize) -> Option<String> {
    figure_csv_with(figure, ws, selected, &Settings::default())
}

/// The numbers behind `figure` for the selected sequence as drawn with `settings`, as CSV.
pub fn figure_csv_with(figure: ViewKind, ws: &Workspace, selected: usize, settings: &Settings) -> Option<String> {
    let data = ws.entries.get(selected)?;
    Some(match figure {
        ViewKind::Signals => views::signals::csv(data),
        ViewKind::Density => views::density::csv(data),
        ViewKind::Allan => views::allan::figure_csv(data, settings.allan_signal),
        ViewKind::Drift | ViewKind::Teaching => views::drift::csv(data),
        ViewKind::Position => views::position::csv(data),
        ViewKind::Trajectory => views::trajectory::csv(data),
        ViewKind::Biases | ViewKind::Tables => views::biases::csv(ws),
        ViewKind::Calibrators => return None,
    })
}

/// A folder chosen in the native dialog (`None`: cancelled, or no dialog on this platform).
pub fn pick_folder(title: &str) -> Option<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).pick_folder()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = title;
        None
    }
}

/// A file chosen in the native dialog, filtered to `extensions`.
pub fn pick_file(title: &str, extensions: &[&str]) -> Option<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).add_filter(title, extensions).pick_file()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = (title, extensions);
        None
    }
}

/// Several sequence folders chosen in the native dialog.
pub fn pick_folders(title: &str) -> Vec<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).pick_folders().unwrap_or_default()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = title;
        Vec::new()
    }
}

/// Several EuRoC zips chosen in the native dialog.
pub fn pick_zips() -> Vec<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title("EuRoC .zip files").add_filter("EuRoC zip", &["zip"]).pick_files().unwrap_or_default()
    }
    #[cfg(target_arch = "wasm32")]
    {
        Vec::new()
    }
}

/// A file to save, suggested as `name`.
pub fn save_file(title: &str, name: &str, extension: &str) -> Option<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).set_file_name(name).add_filter(extension, &[extension]).save_file()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = (title, name, extension);
        None
    }
}

#[cfg(not(target_arch = "wasm32"))]
pub use offscreen::{figure_harness, render_figure, save_png};

#[cfg(not(target_arch = "wasm32"))]
mod offscreen {
    use std::path::Path;

    use anyhow::{anyhow, Context, Result};
    use egui_kittest::Harness;

    use crate::ui::app::Views;
    use crate::ui::cursor::TimeCursor;
    use crate::ui::state::{Settings, ViewKind};
    use crate::ui::workspace::Workspace;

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
        let mut harness = figure_harness(figure, ws, selected, settings, cursor_s, size)?;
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
        if ws.entries.get(selected).is_none() {
            return Err(anyhow!("no sequence to draw"));
        }
        let mut settings = settings.clone();
        settings.view = figure;
        let mut cursor = TimeCursor { t_s: cursor_s, duration_s: ws.entries[selected].duration_s(), ..TimeCursor::default() };
        let mut views = Views::default();
        let mut selected = selected;
        let theme = if settings.dark { egui::Theme::Dark } else { egui::Theme::Light };
        let mut harness = Harness::builder()
            .with_size(egui::Vec2::new(size[0] as f32, size[1] as f32))
            .with_theme(theme)
            .with_accessibility_check(false)
            .with_context_setup(crate::ui::fonts::install)
            .wgpu()
            .build_ui(move |ui| {
                ui.ctx().set_theme(theme);
                egui::CentralPanel::default().show(ui, |ui| {
                    views.figure_ui(figure, ui, ws, &mut selected, &mut settings, &mut cursor, true);
                });
            });
        // Layout settles over a couple of frames (text sizes, panel widths).
        harness.run_steps(4);
        Ok(harness)
    }

    /// Writes `image` as a PNG to `path` (atomically).
    pub fn save_png(image: &image::RgbaImage, path: &Path) -> Result<()> {
        super::create_parent(path)?;
        let mut bytes = Vec::new();
        image
            .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
            .with_context(|| format!("encoding {}", path.display()))?;
        driftlab_engine::report::write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
    }
}

/// `image` as PNG bytes (the browser's figure export: a screen capture, downloaded).
#[cfg(target_arch = "wasm32")]
pub fn encode_png(image: &egui::ColorImage) -> Result<Vec<u8>> {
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

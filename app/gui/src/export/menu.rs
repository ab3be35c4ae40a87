//! The Export menu: a figure to PNG, SVG or PDF at a chosen size, or its numbers as CSV, through
//! the save dialog (natively, with a fallback folder where no dialog answers), or downloaded
//! from the browser (PNG as captured from the screen).

#[cfg(not(target_arch = "wasm32"))]
use std::path::{Path, PathBuf};
#[cfg(target_arch = "wasm32")]
use std::sync::Arc;

use egui::{RichText, Ui};

use crate::export::render;
#[cfg(not(target_arch = "wasm32"))]
use crate::export::render::FigureFormat;
use crate::model::message::{Level, Message};
use crate::model::state::{Settings, ViewKind};
use crate::model::workspace::Workspace;

/// What an export draws from: the app's state.
pub struct Scene<'a> {
    pub workspace: &'a Workspace,
    pub selected: usize,
    pub settings: &'a mut Settings,
    /// The time cursor, s (the body pose in the 3D view).
    pub cursor_s: f64,
    /// The selected sequence's name, for file names.
    pub name: String,
}

impl<'a> Scene<'a> {
    /// The scene of the `selected` sequence, named after it ("figure" when there is none).
    pub fn of(workspace: &'a Workspace, selected: usize, settings: &'a mut Settings, cursor_s: f64) -> Scene<'a> {
        let name = workspace.entries.get(selected).map_or("figure", |e| e.name()).to_string();
        Scene { workspace, selected, settings, cursor_s, name }
    }
}

/// The Export menu's state.
pub struct ExportMenu {
    /// In the browser: a PNG export waiting for its screenshot.
    #[cfg(target_arch = "wasm32")]
    capture: Option<Capture>,
    /// The native save dialog (title, suggested name, extension); replaceable for tests.
    #[cfg(not(target_arch = "wasm32"))]
    pub save_dialog: fn(&str, &str, &str) -> Option<PathBuf>,
    /// Where an export goes when no file was chosen and the user asks for it anyway (the
    /// current folder unless set).
    #[cfg(not(target_arch = "wasm32"))]
    pub fallback_dir: Option<PathBuf>,
    /// An export whose dialog gave no file, offered in the messages bar.
    #[cfg(not(target_arch = "wasm32"))]
    pub pending_save: Option<PendingSave>,
}

// Derivable in the browser's build only, where the native dialog is not a field.
#[cfg_attr(target_arch = "wasm32", allow(clippy::derivable_impls))]
impl Default for ExportMenu {
    fn default() -> Self {
        ExportMenu {
            #[cfg(target_arch = "wasm32")]
            capture: None,
            #[cfg(not(target_arch = "wasm32"))]
            save_dialog: crate::platform::dialogs::save_file,
            #[cfg(not(target_arch = "wasm32"))]
            fallback_dir: None,
            #[cfg(not(target_arch = "wasm32"))]
            pending_save: None,
        }
    }
}

/// An export that can be written to a fallback path: what, and where.
#[cfg(not(target_arch = "wasm32"))]
#[derive(Debug, Clone, PartialEq)]
pub struct PendingSave {
    /// The figure.
    pub figure: ViewKind,
    /// The figure as PNG, SVG or PDF; `None`: the numbers behind it, as CSV.
    pub format: Option<render::FigureFormat>,
    /// Where it would be written.
    pub path: PathBuf,
}

/// A browser PNG export: the figure is captured from the screen once it has settled.
#[cfg(target_arch = "wasm32")]
struct Capture {
    file: String,
    frames_to_wait: u8,
    /// Filled by the screenshot's callback: the message to show.
    done: Option<Arc<std::sync::Mutex<Option<Message>>>>,
}

impl ExportMenu {
    /// Writes the export that waits for its fallback path, if one does, and says so.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn write_pending(&mut self, scene: &Scene, messages: &mut Vec<Message>) {
        if let Some(p) = self.pending_save.take() {
            write(p.figure, p.format, &p.path, scene, messages);
        }
    }

    /// The Export menu of the figure shown.
    pub fn menu_ui(&mut self, ui: &mut Ui, scene: &mut Scene, messages: &mut Vec<Message>) {
        let figure = scene.settings.view;
        let name = scene.name.clone();
        // The browser captures the figure as drawn; only the offscreen renderer takes a size.
        #[cfg(target_arch = "wasm32")]
        {
            ui.label(RichText::new("PNG: the figure as on screen (the desktop app renders any size, and SVG and PDF)").weak());
            if ui.button(format!("{} as PNG…", figure.title())).clicked() {
                ui.close();
                self.png(figure, &name, scene.settings);
            }
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            use crate::model::state::ExportPreset;
            let choice = &mut scene.settings.export;
            ui.horizontal(|ui| {
                let l = ui.label("format");
                for f in FigureFormat::ALL {
                    ui.selectable_value(&mut choice.format, f, f.name()).labelled_by(l.id);
                }
            });
            ui.horizontal(|ui| {
                let l = ui.label("size");
                for p in ExportPreset::ALL {
                    let text = match p {
                        ExportPreset::Screen => "screen".to_string(),
                        _ => {
                            let s = preset_size(p, scene.settings.export_size);
                            format!("{} {:.0} mm, {:.0} pt", p.key(), s.width_mm, s.font_pt)
                        }
                    };
                    ui.selectable_value(&mut choice.preset, p, text).labelled_by(l.id).on_hover_text(match p {
                        ExportPreset::Screen => "laid out as on screen at the pixel size below",
                        ExportPreset::Column => "one IEEE column: 88 × 66 mm, 8 pt text",
                        ExportPreset::Page => "the page's width: 181 × 100 mm, 8 pt text",
                        ExportPreset::Slide => "a 16:9 slide: 254 × 142.9 mm, 14 pt text",
                    });
                }
            });
            if choice.preset == ExportPreset::Screen {
                ui.horizontal(|ui| {
                    let size_label = ui.label("PNG size");
                    ui.add(egui::DragValue::new(&mut scene.settings.export_size[0]).range(320..=8000).suffix(" px"))
                        .labelled_by(size_label.id);
                    ui.label("×");
                    ui.add(egui::DragValue::new(&mut scene.settings.export_size[1]).range(240..=8000).suffix(" px"))
                        .labelled_by(size_label.id);
                });
            } else if choice.format == FigureFormat::Png {
                ui.label(RichText::new("PNG at 300 dpi").weak());
            }
            let format = scene.settings.export.format;
            if ui.button(format!("{} as {}…", figure.title(), format.name())).clicked() {
                ui.close();
                self.save(figure, &name, Some(format), scene, messages);
            }
        }
        if ui.button("Numbers behind it as CSV…").clicked() {
            ui.close();
            if let Some(csv) = render::figure_csv_with(figure, scene.workspace, scene.selected, scene.settings) {
                #[cfg(target_arch = "wasm32")]
                {
                    let file = format!("{name}_{}.csv", figure.key());
                    messages.push(match crate::platform::download::download(&file, csv.as_bytes()) {
                        Ok(()) => Message { level: Level::Info, text: format!("downloaded {file}") },
                        Err(e) => Message { level: Level::Error, text: format!("download of {file} failed: {e}") },
                    });
                }
                #[cfg(not(target_arch = "wasm32"))]
                {
                    let _ = csv;
                    self.save(figure, &name, None, scene, messages);
                }
            }
        }
    }

    /// Asks where to save `figure` (`format`, or CSV when `None`) and writes it. When the
    /// dialog gives no file, says so, and offers to write it into the fallback folder: a desktop
    /// without a file-dialog service (no xdg-desktop-portal) gives no file without showing anything.
    #[cfg(not(target_arch = "wasm32"))]
    fn save(&mut self, figure: ViewKind, name: &str, format: Option<FigureFormat>, scene: &Scene, messages: &mut Vec<Message>) {
        let ext = format.map_or("csv", |f| f.extension());
        let file = format!("{name}_{}.{ext}", figure.key());
        let title = format!("Save {}", format.map_or("CSV", |f| f.name()));
        match (self.save_dialog)(&title, &file, ext) {
            Some(path) => write(figure, format, &path, scene, messages),
            None => {
                let dir = self.fallback_dir.clone().or_else(|| std::env::current_dir().ok()).unwrap_or_default();
                let path = dir.join(&file);
                messages.push(Message {
                    level: Level::Warning,
                    text: format!(
                        "Export: no file was chosen: the save dialog was cancelled, or this desktop has no file-dialog service (xdg-desktop-portal). \"Save to {}\" below writes it there.",
                        path.display()
                    ),
                });
                self.pending_save = Some(PendingSave { figure, format, path });
            }
        }
    }

    /// In the browser: shows `figure`, then captures it from the screen (at the screen's size:
    /// the offscreen renderer of the desktop app does not exist here) and downloads it.
    #[cfg(target_arch = "wasm32")]
    pub fn png(&mut self, figure: ViewKind, name: &str, settings: &mut Settings) {
        settings.view = figure;
        self.capture = Some(Capture { file: format!("{name}_{}.png", figure.key()), frames_to_wait: 3, done: None });
    }

    /// Drives a browser PNG export: waits for the figure to settle, asks for a screenshot, and
    /// turns the figure's part of it into a downloaded PNG.
    #[cfg(target_arch = "wasm32")]
    pub fn capture_ui(&mut self, ctx: &egui::Context, figure_rect: egui::Rect, messages: &mut Vec<Message>) {
        let Some(capture) = self.capture.as_mut() else { return };
        let Some(done) = &capture.done else {
            ctx.request_repaint();
            if capture.frames_to_wait > 0 {
                capture.frames_to_wait -= 1;
                return;
            }
            let done = Arc::new(std::sync::Mutex::new(None));
            capture.done = Some(done.clone());
            let (file, rect, ppp, wake) = (capture.file.clone(), figure_rect, ctx.pixels_per_point(), ctx.clone());
            ctx.request_screenshot(move |image| {
                let figure = image.region(&rect, Some(ppp));
                let result = render::encode_png(&figure)
                    .and_then(|png| crate::platform::download::download(&file, &png).map_err(anyhow::Error::msg));
                let message = match result {
                    Ok(()) => Message {
                        level: Level::Info,
                        text: format!(
                            "downloaded {file} ({} × {} px, as on screen: the desktop app renders any size)",
                            figure.width(),
                            figure.height()
                        ),
                    },
                    Err(e) => Message { level: Level::Error, text: format!("PNG export of {file} failed: {e:#}") },
                };
                *done.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(message);
                wake.request_repaint();
            });
            return;
        };
        let message = done.lock().unwrap_or_else(std::sync::PoisonError::into_inner).take();
        if let Some(message) = message {
            messages.push(message);
            self.capture = None;
        }
    }
}

/// Writes `figure` of the selected sequence to `path` (as `format` at the chosen size, or
/// its numbers as CSV when `None`) and says so.
#[cfg(not(target_arch = "wasm32"))]
pub fn write(figure: ViewKind, format: Option<FigureFormat>, path: &Path, scene: &Scene, messages: &mut Vec<Message>) {
    let result = match format {
        Some(format) => {
            let size = preset_size(scene.settings.export.preset, scene.settings.export_size);
            render::write_figure(figure, scene.workspace, scene.selected, scene.settings, scene.cursor_s, &size, format, path)
        }
        None => match render::figure_csv_with(figure, scene.workspace, scene.selected, scene.settings) {
            Some(csv) => driftlab_engine::files::write_atomic(path, csv.as_bytes()).map_err(anyhow::Error::from),
            None => Err(anyhow::anyhow!("{} has no numbers to export", figure.title())),
        },
    };
    messages.push(match result {
        Ok(()) => Message { level: Level::Info, text: format!("wrote {}", path.display()) },
        Err(e) => Message { level: Level::Error, text: format!("{e:#}") },
    });
}

/// The size of the Export menu's `preset` (the screen's: `pixels`).
#[cfg(not(target_arch = "wasm32"))]
fn preset_size(preset: crate::model::state::ExportPreset, pixels: [u32; 2]) -> render::FigureSize {
    use crate::model::state::ExportPreset;
    match preset {
        ExportPreset::Screen => render::FigureSize::from_pixels(pixels),
        ExportPreset::Column => render::FigureSize::COLUMN,
        ExportPreset::Page => render::FigureSize::PAGE,
        ExportPreset::Slide => render::FigureSize::SLIDE,
    }
}

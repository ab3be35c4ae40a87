//! The desktop app: open data, pick a sequence and a view, scrub time; the views draw.

use std::path::PathBuf;
use std::sync::Arc;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_engine::{Sensor, Variant};
use egui::{Color32, RichText, Ui};

use super::calibrators::{default_backend, CalibratorBackend};
use super::cursor::{TimeCursor, SPEEDS};
use super::dialogs;
use super::export_menu::{ExportMenu, Scene};
use super::fleet::FleetState;
use super::jobs::Job;
use super::panels::calibrators::CalibratorsView;
use super::panels::tables::TablesView;
use super::panels::teaching::{TeachingView, TEACHING_NAME};
use super::plot::variant_color;
use super::state::{Settings, ViewKind};
use super::views::ViewCtx;
use super::workspace::{Opened, Opening, Source, Workspace};
use super::{inbox, rerun_hook};

/// The interactions, as the "?" overlay lists them.
pub const HELP: &[(&str, &str)] = &[
    ("click or drag a time plot", "moves the time cursor (the solid purple line) in every view"),
    ("hover a time plot", "shows a thin grey hover line in every time plot (it moves the cursor only with \"hover moves cursor\")"),
    ("wheel over a time plot", "zooms every time plot's range about the pointer (ctrl-wheel and pinch too)"),
    ("shift-wheel, horizontal wheel", "pans the range in time"),
    ("double-click a time plot, \"All\"", "shows the whole sequence"),
    ("range, ±5 s", "set the range of every time plot; y axes fit the data in it"),
    ("space, ▶ Play", "play and pause; playback follows the clock at the chosen speed"),
    ("click an ATE cell", "draws (or removes) that combination in RTE and 3D"),
    ("3D: drag, right- or shift-drag, wheel", "orbit, pan, zoom the camera"),
    ("other plots", "fixed: densities, windows and the top view neither pan nor zoom"),
];

/// Key of the settings in eframe's storage.
pub const SETTINGS_KEY: &str = "driftlab-settings";

/// One view of every figure (the registry's), and Tables.
pub use super::views::Views;

pub use super::message::{Level, Message};

/// The desktop application.
pub struct DriftlabApp {
    /// Persisted settings.
    pub settings: Settings,
    /// Loaded sequences.
    pub workspace: Workspace,
    /// Index of the selected sequence.
    pub selected: usize,
    /// The shared time cursor.
    pub cursor: TimeCursor,
    /// The views.
    pub views: Views,
    /// The Calibrators panel.
    pub calibrators: CalibratorsView,
    /// The Tables panel.
    pub tables: TablesView,
    /// Teaching mode.
    pub teaching: TeachingView,
    /// The calibrators behind NN.
    pub backend: Arc<dyn CalibratorBackend>,
    /// How paths are read (a bag's topics, pose-only ground truth).
    pub load_options: driftlab_engine::dataset::LoadOptions,
    /// Messages shown in the message bar, newest last.
    pub messages: Vec<Message>,
    /// Loading or evaluation in progress.
    pub job: Option<Job<Opened>>,
    /// Summaries of `driftlab eval --summary`, tested together in the Fleet view.
    pub fleet: FleetState,
    /// A Rerun recording in progress.
    rerun_job: Option<Job<anyhow::Result<String>>>,
    /// Where the window's context is, to wake it from workers.
    repaint: Option<egui::Context>,
    /// Frames still to draw after new data or input: plots decimate for the range they showed
    /// the frame before, so a change needs one more frame to settle.
    settle_frames: u8,
    /// Where the current figure was drawn (the central panel), in points.
    figure_rect: egui::Rect,
    /// The Export menu: its dialog, fallback folder and pending save.
    pub export: ExportMenu,
    /// The "?" overlay documenting the interactions is open.
    pub help_open: bool,
}

impl DriftlabApp {
    /// An app with `settings` and nothing loaded.
    pub fn new(settings: Settings) -> DriftlabApp {
        let cursor = TimeCursor { speed: settings.cursor.speed, follow_hover: settings.cursor.follow_hover, ..TimeCursor::default() };
        DriftlabApp {
            settings,
            workspace: Workspace::default(),
            selected: 0,
            cursor,
            views: Views::default(),
            calibrators: CalibratorsView::default(),
            tables: TablesView::default(),
            teaching: TeachingView::default(),
            backend: default_backend(),
            load_options: Default::default(),
            messages: Vec::new(),
            job: None,
            fleet: FleetState::default(),
            rerun_job: None,
            repaint: None,
            settle_frames: 0,
            figure_rect: egui::Rect::NOTHING,
            export: ExportMenu::default(),
            help_open: false,
        }
    }

    /// Wakes `ctx` when workers make progress.
    pub fn set_repaint(&mut self, ctx: egui::Context) {
        self.repaint = Some(ctx);
    }

    /// Loads and evaluates `paths` on a worker (a sequence folder, a EuRoC .zip, a folder of them).
    pub fn open_paths(&mut self, paths: Vec<PathBuf>) {
        let title = match &paths[..] {
            [one] => format!("Opening {}", one.display()),
            _ => format!("Opening {} paths", paths.len()),
        };
        self.open(title, paths.into_iter().map(Source::Path).collect());
    }

    /// Loads EuRoC zips and JSON evaluation reports given as bytes (the browser's file picker
    /// and drops, `?open=` URLs) on a worker.
    pub fn open_files(&mut self, files: Vec<inbox::FileBytes>) {
        let title = match &files[..] {
            [one] => format!("Opening {}", one.name),
            _ => format!("Opening {} files", files.len()),
        };
        self.open(title, files.into_iter().map(Source::File).collect());
    }

    /// Opens `sources` on a worker, cancelling what was opening before.
    fn open(&mut self, title: String, sources: Vec<Source>) {
        let sources = self.fleet.take_summaries(sources, self.repaint.clone());
        if sources.is_empty() {
            return;
        }
        if let Some(job) = &self.job {
            job.cancel();
        }
        self.job = Some(Opening::start(&title, self.repaint.clone(), sources, self.load_options.clone(), self.backend.calibrator_sets()));
    }

    /// Generates and evaluates the built-in default: five synthetic flights.
    pub fn open_default(&mut self) {
        self.open_synthetic(SyntheticConfig::default_set());
    }

    /// Generates and evaluates synthetic flights on a worker.
    pub fn open_synthetic(&mut self, configs: Vec<SyntheticConfig>) {
        self.open("Generating synthetic flights".into(), configs.into_iter().map(|c| Source::Synthetic(Box::new(c))).collect());
    }

    /// Re-evaluates every loaded sequence (after NN changed).
    pub fn reevaluate(&mut self) {
        let sources =
            self.workspace.entries.iter().filter(|e| !e.from_report()).map(|e| Source::Loaded(Box::new(e.sequence.clone()))).collect();
        self.open("Evaluating".into(), sources);
    }

    /// The name of the selected sequence.
    pub fn selected_name(&self) -> Option<&str> {
        self.workspace.entries.get(self.selected).map(|e| e.name())
    }

    /// Selects the sequence named `name`.
    pub fn select(&mut self, name: &str) -> bool {
        match self.workspace.find(name) {
            Some(i) => {
                self.selected = i;
                true
            }
            None => false,
        }
    }

    /// Whether a job is running.
    pub fn busy(&self) -> bool {
        self.job.is_some()
            || self.fleet.busy()
            || self.teaching.busy()
            || self.calibrators.busy()
            || self.rerun_job.is_some()
            || self.views.busy()
            || self.teaching.allan.busy()
    }

    /// Takes the results of finished jobs into the workspace. Call every frame.
    pub fn poll_jobs(&mut self, now_s: f64) {
        let (files, errors) = inbox::take();
        self.messages.extend(errors.into_iter().map(|text| Message { level: Level::Error, text }));
        // Model folders (zips of one, loose model files) go to the calibrators, the rest opens.
        let sorted = inbox::sort(files);
        self.messages.extend(sorted.failed.into_iter().map(|text| Message { level: Level::Error, text }));
        for model in sorted.models {
            self.calibrators.start_load_files(&self.backend, model, self.repaint.clone());
        }
        self.open_files(sorted.open);
        self.fleet.poll(&mut self.messages, &mut self.settings.view);
        if let Some(job) = self.job.as_mut() {
            if let Some(opened) = job.poll() {
                self.job = None;
                self.absorb(opened, false);
            } else if job.is_finished() {
                self.job = None;
                self.messages.push(Message { level: Level::Error, text: "the worker stopped without a result".into() });
            }
        }
        if let Some(opened) = self.teaching.poll(now_s, &self.backend, self.repaint.clone()) {
            self.absorb(opened, true);
        }
        self.calibrators.poll();
        self.messages.append(&mut self.calibrators.messages);
        if std::mem::take(&mut self.teaching.nn_changed) {
            self.calibrators.reevaluate = true;
        }
        // After the running load or evaluation, not instead of it: cancelling it would lose what
        // it was opening, and sequences it evaluated before NN changed are evaluated again here.
        if self.calibrators.reevaluate && self.job.is_none() {
            self.calibrators.reevaluate = false;
            if !self.workspace.is_empty() {
                self.reevaluate();
            }
        }
        if let Some(job) = self.rerun_job.as_mut() {
            if let Some(result) = job.poll() {
                self.rerun_job = None;
                self.messages.push(match result {
                    Ok(text) => Message { level: Level::Info, text },
                    Err(e) => Message { level: Level::Error, text: format!("Open in Rerun: {e:#}") },
                });
            }
        }
    }

    /// Waits (up to `timeout`) for running loads and the teaching worker, then takes their
    /// results: for tests and headless use.
    pub fn wait_idle(&mut self, timeout: std::time::Duration) {
        if let Some(mut job) = self.job.take() {
            if let Some(opened) = job.wait(timeout) {
                self.absorb(opened, false);
            }
        }
        if self.teaching.dirty_since.take().is_some() {
            self.teaching.start(&self.backend, self.repaint.clone());
        }
        if let Some(opened) = self.teaching.wait(timeout) {
            self.absorb(opened, true);
        }
        self.views.wait(timeout);
        self.teaching.allan.wait(timeout);
        self.fleet.wait(timeout, &mut self.messages, &mut self.settings.view);
    }

    fn absorb(&mut self, opened: Opened, select_first: bool) {
        for f in &opened.failed {
            self.messages.push(Message { level: Level::Error, text: f.clone() });
        }
        if opened.cancelled {
            self.messages.push(Message { level: Level::Info, text: "cancelled".into() });
        }
        for p in &opened.opened_paths {
            self.settings.remember(p.clone());
        }
        for s in &opened.sequences {
            for w in &s.sequence.warnings {
                self.messages.push(Message { level: Level::Warning, text: w.to_string() });
            }
        }
        let keep = self.selected_name().map(str::to_string);
        let first = opened.sequences.first().map(|s| s.name().to_string());
        if opened.sequences.is_empty() {
            return;
        }
        self.workspace.add(opened.sequences);
        self.settle_frames = 3;
        let want = if select_first || keep.is_none() { first } else { keep };
        let want = want.or_else(|| self.settings.selected.clone());
        if let Some(name) = want {
            self.select(&name);
        }
        self.selected = self.selected.min(self.workspace.entries.len().saturating_sub(1));
    }

    /// The whole window: menus, sequence list, view bar, the view, the timeline, messages.
    pub fn frame_ui(&mut self, ui: &mut Ui) {
        let ctx = ui.ctx().clone();
        ctx.set_theme(if self.settings.dark { egui::Theme::Dark } else { egui::Theme::Light });
        if (ctx.zoom_factor() - self.settings.ui_scale).abs() > 1e-3 {
            ctx.set_zoom_factor(self.settings.ui_scale);
        }
        let (now, dt) = ctx.input(|i| (i.time, f64::from(i.stable_dt)));
        self.poll_jobs(now);
        self.workspace.set_outlier_rule(self.settings.outlier_rule);
        self.take_dropped_files(&ctx);
        if let Some(d) = self.workspace.entries.get(self.selected) {
            self.cursor.duration_s = d.duration_s();
            self.settings.selected = Some(d.name().to_string());
        }
        // Playback follows the clock (the input's time), not the number of frames drawn.
        self.cursor.tick(now, dt);
        if ctx.input(|i| !i.events.is_empty() || i.pointer.is_decidedly_dragging()) {
            self.settle_frames = self.settle_frames.max(2);
        }
        if self.cursor.playing || self.busy() || self.settle_frames > 0 {
            self.settle_frames = self.settle_frames.saturating_sub(1);
            ctx.request_repaint();
        }
        if !ctx.egui_wants_keyboard_input() && ctx.input(|i| i.key_pressed(egui::Key::Space)) {
            self.cursor.toggle_play();
        }
        egui::Panel::top("menu").show(ui, |ui| self.menu_ui(ui));
        egui::Panel::top("views").show(ui, |ui| self.view_bar_ui(ui));
        egui::Panel::bottom("timeline").show(ui, |ui| self.timeline_ui(ui));
        if !self.messages.is_empty() {
            egui::Panel::bottom("messages").show(ui, |ui| self.messages_ui(ui));
        }
        egui::Panel::left("sequences").resizable(true).default_size(230.0).show(ui, |ui| self.sidebar_ui(ui));
        self.figure_rect = egui::CentralPanel::default().show(ui, |ui| self.central_ui(ui)).response.rect;
        #[cfg(target_arch = "wasm32")]
        self.export.capture_ui(&ctx, self.figure_rect, &mut self.messages);
        self.settings.cursor.speed = self.cursor.speed;
        self.settings.cursor.follow_hover = self.cursor.follow_hover;
        self.drop_overlay_ui(&ctx);
        self.help_ui(&ctx);
    }

    /// The "?" overlay: every interaction of the window, in one place.
    fn help_ui(&mut self, ctx: &egui::Context) {
        let mut open = self.help_open;
        egui::Window::new("Interactions").open(&mut open).collapsible(false).resizable(false).show(ctx, |ui| {
            egui::Grid::new("help").num_columns(2).striped(true).show(ui, |ui| {
                for (what, how) in HELP {
                    ui.label(RichText::new(*what).strong());
                    ui.label(*how);
                    ui.end_row();
                }
            });
        });
        self.help_open = open;
    }

    #[cfg(target_arch = "wasm32")]
    fn take_dropped_files(&mut self, ctx: &egui::Context) {
        // The web gives file names and bytes (read asynchronously into the inbox), no paths.
        inbox::read_dropped(ctx.input(|i| i.raw.dropped_files.clone()));
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn take_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> =
            ctx.input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty()).collect());
        // Model folders load into the calibrators (a zipped one through the inbox, as in the
        // browser); sequences open.
        let (models, data): (Vec<PathBuf>, Vec<PathBuf>) =
            dropped.into_iter().partition(|p| inbox::is_model_folder(p) || inbox::is_model_zip(p));
        for path in models {
            if path.is_dir() {
                self.calibrators.start_load(&self.backend, path, self.repaint.clone());
            } else {
                let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
                match std::fs::read(&path) {
                    Ok(bytes) => inbox::push(inbox::FileBytes { name, bytes }),
                    Err(e) => self.messages.push(Message { level: Level::Error, text: format!("{}: {e}", path.display()) }),
                }
            }
        }
        if !data.is_empty() {
            self.open_paths(data);
        }
    }

    fn drop_overlay_ui(&self, ctx: &egui::Context) {
        if ctx.input(|i| i.raw.hovered_files.is_empty()) {
            return;
        }
        let painter = ctx.layer_painter(egui::LayerId::new(egui::Order::Foreground, egui::Id::unique("driftlab-drop-overlay")));
        let rect = ctx.content_rect();
        painter.rect_filled(rect, 0.0, Color32::from_black_alpha(160));
        painter.text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "Drop EuRoC folders or .zip files to open them, summaries (.json) for the Fleet view, or a model folder (.zip)",
            egui::FontId::proportional(28.0),
            Color32::WHITE,
        );
    }

    fn menu_ui(&mut self, ui: &mut Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.label(RichText::new("driftlab").strong().size(18.0));
            ui.separator();
            let folders = ui
                .add_enabled(cfg!(not(target_arch = "wasm32")), egui::Button::new("Open folders…"))
                .on_hover_text("EuRoC sequence folders (holding mav0/), folders of them, or folders of summaries (the Fleet view)")
                .on_disabled_hover_text("a browser cannot open folders: choose the sequences' EuRoC .zip files, or drop them on the page");
            if folders.clicked() {
                let paths = dialogs::pick_folders("EuRoC sequence folders");
                self.open_paths(paths);
            }
            if ui.button("Open .zip…").clicked() {
                if cfg!(target_arch = "wasm32") {
                    inbox::pick("EuRoC zip", &["zip"]);
                } else {
                    let paths = dialogs::pick_zips();
                    self.open_paths(paths);
                }
            }
            if ui
                .button("Open report…")
                .on_hover_text("an evaluation exported with `driftlab eval --json` (its tables and biases), or summaries of `driftlab eval --summary` (the Fleet view)")
                .clicked()
            {
                inbox::pick("driftlab report", &["json"]);
            }
            ui.menu_button("Recent", |ui| {
                if self.settings.recent.is_empty() {
                    ui.label("nothing opened yet");
                }
                let mut chosen = None;
                for p in &self.settings.recent {
                    if ui.button(p.display().to_string()).clicked() {
                        chosen = Some(p.clone());
                    }
                }
                if let Some(p) = chosen {
                    self.open_paths(vec![p]);
                }
            });
            if ui.button("Synthetic flights").on_hover_text("the built-in default: five 120 s ADIS16448-like flights").clicked() {
                self.open_default();
            }
            ui.separator();
            let figure = ViewKind::FIGURES.contains(&self.settings.view);
            ui.add_enabled_ui(figure && !self.workspace.is_empty(), |ui| {
                ui.menu_button("Export", |ui| {
                    let name = self.selected_name().unwrap_or("figure").to_string();
                    let (workspace, selected, cursor_s) = (&self.workspace, self.selected, self.cursor.t_s);
                    let mut scene = Scene { workspace, selected, settings: &mut self.settings, cursor_s, name };
                    self.export.menu_ui(ui, &mut scene, &mut self.messages)
                });
            });
            let rerun_ok = rerun_hook::available();
            let r = ui.add_enabled(
                rerun_ok.is_ok() && self.rerun_job.is_none() && !self.workspace.is_empty(),
                egui::Button::new("Open in Rerun"),
            );
            let r = match &rerun_ok {
                Err(why) => r.on_disabled_hover_text(why.as_str()),
                Ok(()) => r.on_hover_text("record the loaded sequences to a .rrd file and open the Rerun viewer"),
            };
            if r.clicked() {
                let entries = self.workspace.entries.clone();
                self.rerun_job = Some(Job::start("Recording for Rerun", self.repaint.clone(), move |obs| rerun_hook::open(&entries, obs)));
            }
            ui.separator();
            let theme = if self.settings.dark { "Light theme" } else { "Dark theme" };
            if ui.button(theme).clicked() {
                self.settings.dark = !self.settings.dark;
            }
            let zoom_label = ui.label("zoom");
            ui.add(egui::DragValue::new(&mut self.settings.ui_scale).range(0.75..=2.5).speed(0.01).fixed_decimals(2))
                .labelled_by(zoom_label.id)
                .on_hover_text("1.5 or more to project in a lecture");
            if ui.selectable_label(self.help_open, " ? ").on_hover_text("how to use the plots: mouse, wheel, keys").clicked() {
                self.help_open = !self.help_open;
            }
            if let Some(job) = &self.job {
                ui.separator();
                let p = job.progress();
                ui.add(
                    egui::ProgressBar::new(p.fraction()).desired_width(220.0).show_percentage().text(format!("{}: {}", job.title, p.what)),
                );
                if ui.add_enabled(!job.is_cancelling(), egui::Button::new("Cancel")).clicked() {
                    job.cancel();
                }
            }
            if self.rerun_job.is_some() {
                ui.spinner();
                ui.label("recording for Rerun…");
            }
        });
    }

    /// Writes `figure` of the selected sequence to `path` (as `format`, or its numbers as CSV
    /// when `None`) and says so in the message bar.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn write_export(&mut self, figure: ViewKind, format: Option<super::export::FigureFormat>, path: &std::path::Path) {
        let name = self.selected_name().unwrap_or("figure").to_string();
        let (workspace, selected, cursor_s) = (&self.workspace, self.selected, self.cursor.t_s);
        let scene = Scene { workspace, selected, settings: &mut self.settings, cursor_s, name };
        super::export_menu::write(figure, format, path, &scene, &mut self.messages);
    }

    fn view_bar_ui(&mut self, ui: &mut Ui) {
        ui.horizontal_wrapped(|ui| {
            for v in ViewKind::ALL {
                ui.selectable_value(&mut self.settings.view, v, RichText::new(v.title()).size(15.0));
            }
        });
    }

    fn sidebar_ui(&mut self, ui: &mut Ui) {
        ui.label(RichText::new("Sequences").strong());
        let mut remove = None;
        egui::ScrollArea::vertical().id_salt("seq-list").max_height(ui.available_height() * 0.5).show(ui, |ui| {
            for (i, e) in self.workspace.entries.iter().enumerate() {
                ui.horizontal(|ui| {
                    let outlier = self.workspace.biases(i).is_some_and(|b| b.outlier);
                    let mut text = RichText::new(e.name());
                    if e.prepared.is_none() {
                        text = text.italics();
                    }
                    let r = ui.selectable_label(self.selected == i, text);
                    let r = r.on_hover_text(format!(
                        "{}\n{:.1} s, {} IMU samples",
                        e.evaluation.source,
                        e.duration_s(),
                        e.evaluation.imu_samples
                    ));
                    if r.clicked() {
                        self.selected = i;
                    }
                    if outlier {
                        ui.label(RichText::new("●").color(super::views::OUTLIER))
                            .on_hover_text("a bias outlier among the loaded sequences (see Sequences & biases)");
                    }
                    let in_sample = e.evaluation.nn_in_sample;
                    if in_sample.any() {
                        ui.label(RichText::new("in-sample").small().strong().color(Color32::WHITE).background_color(super::views::IN_SAMPLE))
                            .on_hover_text(format!(
                                "NN of this sequence is in-sample ({}): the network was trained or validated on it, so its NN figures are not a held-out result",
                                in_sample.describe()
                            ));
                    }
                    if ui.small_button("×").on_hover_text("close").clicked() {
                        remove = Some(i);
                    }
                });
            }
        });
        if let Some(i) = remove {
            self.workspace.remove(i);
            self.selected = self.selected.min(self.workspace.entries.len().saturating_sub(1));
        }
        if self.workspace.is_empty() && self.job.is_none() {
            ui.label(RichText::new("Open EuRoC folders or .zip files, drop them here, or load the synthetic flights.").weak());
        }
        ui.separator();
        ui.label(RichText::new("Variants").strong());
        let data = self.workspace.entries.get(self.selected).cloned();
        for v in Variant::ALL {
            let color = variant_color(v, self.settings.dark);
            let why = data.as_ref().and_then(|d| super::views::why_missing(d, Sensor::Gyro, v));
            ui.horizontal(|ui| {
                ui.checkbox(self.settings.variants.get_mut(v), RichText::new(v.label()).strong().color(color));
                if let Some(why) = why {
                    ui.label(RichText::new(why).small().weak());
                }
            });
        }
        ui.separator();
        if let Some(d) = data {
            ui.label(RichText::new(d.name()).strong());
            let e = &d.evaluation;
            egui::Grid::new("seq-info").num_columns(2).show(ui, |ui| {
                ui.label("duration");
                ui.label(format!("{:.1} s", e.duration_s));
                ui.end_row();
                ui.label("IMU samples");
                ui.label(e.imu_samples.to_string());
                ui.end_row();
                ui.label("ground truth");
                match &e.ground_truth {
                    Some(gt) => {
                        let kind = match gt.kind {
                            driftlab_engine::dataset::GroundTruthKind::Full => "full state",
                            driftlab_engine::dataset::GroundTruthKind::PoseOnly => "pose-only",
                        };
                        ui.label(format!("{kind}, {:.0} Hz", gt.rate_hz));
                    }
                    None => {
                        ui.label("none (IMU only)").on_hover_text(e.no_ground_truth.as_deref().unwrap_or_default());
                    }
                }
                ui.end_row();
                ui.label("warnings");
                ui.label(e.warnings.len().to_string());
                ui.end_row();
            });
            ui.label(RichText::new(&e.source).small().weak());
        }
    }

    fn timeline_ui(&mut self, ui: &mut Ui) {
        let duration = self.cursor.duration_s;
        ui.horizontal(|ui| {
            let label = if self.cursor.playing { "❚❚ Pause" } else { "▶ Play" };
            if ui.button(label).on_hover_text("space").clicked() {
                self.cursor.toggle_play();
            }
            egui::ComboBox::from_label("speed").selected_text(format!("{}×", self.cursor.speed)).width(64.0).show_ui(ui, |ui| {
                for s in SPEEDS {
                    ui.selectable_value(&mut self.cursor.speed, s, format!("{s}×"));
                }
            });
            let time_label = ui.label("time");
            let mut t = self.cursor.t_s;
            let w = (ui.available_width() - 560.0).max(120.0);
            ui.spacing_mut().slider_width = w;
            if ui
                .add(egui::Slider::new(&mut t, 0.0..=duration.max(0.01)).suffix(" s").fixed_decimals(2))
                .labelled_by(time_label.id)
                .changed()
            {
                self.cursor.set(t);
            }
            ui.checkbox(&mut self.cursor.follow_hover, "hover moves cursor");
            ui.separator();
            let [mut t0, mut t1] = self.cursor.shown_range(duration);
            let range_label = ui.label("range");
            let a = ui
                .add(egui::DragValue::new(&mut t0).range(0.0..=duration).speed(0.1).suffix(" s").fixed_decimals(1))
                .labelled_by(range_label.id);
            let b = ui
                .add(egui::DragValue::new(&mut t1).range(0.0..=duration).speed(0.1).suffix(" s").fixed_decimals(1))
                .labelled_by(range_label.id);
            if (a.changed() || b.changed()) && t1 > t0 {
                self.cursor.zoom_to(t0, t1);
            }
            if ui.button("±5 s").on_hover_text("zoom every time view to 10 s around the cursor").clicked() {
                let c = self.cursor.t_s;
                self.cursor.zoom_to((c - 5.0).max(0.0), (c + 5.0).min(duration.max(c + 5.0)));
            }
            if ui.button("All").on_hover_text("show the whole sequence").clicked() {
                self.cursor.reset_zoom();
            }
        });
    }

    fn messages_ui(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            let errors = self.messages.iter().filter(|m| m.level == Level::Error).count();
            ui.label(RichText::new(format!("Messages ({errors} errors)")).strong());
            if ui.small_button("Clear").clicked() {
                self.messages.clear();
            }
            #[cfg(not(target_arch = "wasm32"))]
            if let Some(p) = self.export.pending_save.clone() {
                if ui.button(format!("Save to {}", p.path.display())).clicked() {
                    self.export.pending_save = None;
                    self.write_export(p.figure, p.format, &p.path);
                }
                if ui.small_button("Dismiss").clicked() {
                    self.export.pending_save = None;
                }
            }
        });
        egui::ScrollArea::vertical().id_salt("messages").max_height(90.0).stick_to_bottom(true).show(ui, |ui| {
            for m in &self.messages {
                let color = match m.level {
                    Level::Error => ui.visuals().error_fg_color,
                    Level::Warning => ui.visuals().warn_fg_color,
                    Level::Info => ui.visuals().text_color(),
                };
                ui.label(RichText::new(&m.text).color(color).monospace());
            }
        });
    }

    fn central_ui(&mut self, ui: &mut Ui) {
        let view = self.settings.view;
        match view {
            ViewKind::Calibrators => {
                let backend = self.backend.clone();
                self.calibrators.ui(ui, &backend, &self.workspace, self.selected, self.settings.dark);
            }
            ViewKind::Fleet => {
                if let Some(paths) = super::panels::fleet::ui(ui, &mut self.fleet, self.settings.dark) {
                    self.open_paths(paths);
                }
            }
            ViewKind::Teaching => {
                let now = ui.input(|i| i.time);
                if self.workspace.find(TEACHING_NAME).is_none() && !self.teaching.busy() && self.teaching.dirty_since.is_none() {
                    self.teaching.touch(now - 1.0);
                }
                let data = self.workspace.entries.get(self.selected).cloned();
                match data {
                    Some(data) => {
                        let mut ctx = ViewCtx {
                            data: &data,
                            selected: &mut self.selected,
                            workspace: &self.workspace,
                            settings: &mut self.settings,
                            cursor: &mut self.cursor,
                            export: false,
                            print: false,
                        };
                        self.teaching.ui(ui, Some(&mut ctx));
                    }
                    None => self.teaching.ui(ui, None),
                }
            }
            _ if self.workspace.is_empty() => {
                ui.vertical_centered(|ui| {
                    ui.add_space(80.0);
                    if self.job.is_some() {
                        ui.spinner();
                        ui.label("Loading…");
                    } else {
                        ui.label(RichText::new("Nothing loaded").heading());
                        ui.label("Open EuRoC sequence folders or .zip files (or drop them on the window).");
                        if ui.button("Load the synthetic flights").clicked() {
                            self.open_default();
                        }
                    }
                });
            }
            ViewKind::Tables => self.tables.ui(ui, &self.workspace),
            _ => {
                self.views.figure_ui(view, ui, &self.workspace, &mut self.selected, &mut self.settings, &mut self.cursor, false);
            }
        }
    }
}

impl eframe::App for DriftlabApp {
    fn ui(&mut self, ui: &mut Ui, _frame: &mut eframe::Frame) {
        if self.repaint.is_none() {
            self.set_repaint(ui.ctx().clone());
        }
        self.frame_ui(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.settings);
    }
}

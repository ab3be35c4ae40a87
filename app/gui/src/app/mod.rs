//! The desktop app: open data, pick a sequence and a view, scrub time; the views draw. Here the
//! state, opening and the frame; the window's parts and what arrives between frames in the
//! submodules.

mod central;
mod menu;
mod polling;
mod sidebar;
mod timeline;

use std::path::PathBuf;
use std::sync::Arc;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use egui::Ui;

use crate::export::menu::{ExportMenu, Scene};
use crate::export::rerun_hook;
use crate::model::calibrators::{default_backend, CalibratorBackend};
use crate::model::cursor::TimeCursor;
use crate::model::fleet::FleetState;
use crate::model::state::Settings;
use crate::model::workspace::{Opened, Opening, Source, Workspace};
use crate::panels::calibrators::CalibratorsView;
use crate::panels::tables::TablesView;
use crate::panels::teaching::TeachingView;
use crate::platform::inbox;
use crate::platform::jobs::Job;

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

/// What the user asked of the window's parts that the shell does.
enum Action {
    Open(Vec<PathBuf>),
    OpenSynthetic,
    Record,
}

/// Key of the settings in eframe's storage.
pub const SETTINGS_KEY: &str = "driftlab-settings";

/// One view of every figure (the registry's), and Tables.
pub use crate::views::Views;

pub use crate::model::message::{Level, Message};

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
        let bar = menu::Bar {
            settings: &mut self.settings,
            workspace: &self.workspace,
            selected: self.selected,
            cursor_s: self.cursor.t_s,
            export: &mut self.export,
            messages: &mut self.messages,
            job: self.job.as_ref(),
            recording: self.rerun_job.is_some(),
            help_open: &mut self.help_open,
        };
        let menu_action = egui::Panel::top("menu").show(ui, |ui| menu::menu_ui(ui, bar)).inner;
        egui::Panel::top("views").show(ui, |ui| sidebar::view_bar_ui(ui, &mut self.settings.view));
        egui::Panel::bottom("timeline").show(ui, |ui| timeline::timeline_ui(ui, &mut self.cursor));
        if !self.messages.is_empty() {
            let scene = Scene::of(&self.workspace, self.selected, &mut self.settings, self.cursor.t_s);
            egui::Panel::bottom("messages").show(ui, |ui| timeline::messages_ui(ui, &mut self.messages, &mut self.export, scene));
        }
        let loading = self.job.is_some();
        egui::Panel::left("sequences")
            .resizable(true)
            .default_size(230.0)
            .show(ui, |ui| sidebar::sidebar_ui(ui, &mut self.workspace, &mut self.selected, &mut self.settings, loading));
        let central = central::Central {
            settings: &mut self.settings,
            workspace: &self.workspace,
            selected: &mut self.selected,
            cursor: &mut self.cursor,
            views: &mut self.views,
            calibrators: &mut self.calibrators,
            backend: &self.backend,
            tables: &mut self.tables,
            teaching: &mut self.teaching,
            fleet: &mut self.fleet,
            loading,
        };
        let shown = egui::CentralPanel::default().show(ui, |ui| central::central_ui(ui, central));
        self.figure_rect = shown.response.rect;
        let asked = menu_action.or(shown.inner);
        #[cfg(target_arch = "wasm32")]
        self.export.capture_ui(&ctx, self.figure_rect, &mut self.messages);
        match asked {
            Some(Action::Open(paths)) => self.open_paths(paths),
            Some(Action::OpenSynthetic) => self.open_default(),
            Some(Action::Record) => {
                let entries = self.workspace.entries.clone();
                self.rerun_job = Some(Job::start("Recording for Rerun", self.repaint.clone(), move |obs| rerun_hook::open(&entries, obs)));
            }
            None => {}
        }
        self.settings.cursor.speed = self.cursor.speed;
        self.settings.cursor.follow_hover = self.cursor.follow_hover;
        menu::drop_overlay_ui(&ctx);
        menu::help_ui(&ctx, &mut self.help_open);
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

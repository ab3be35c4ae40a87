//! Calibrators: the calibrator sets held (with their models' metadata), which of them fills NN,
//! loading a model folder as another set (a folder natively, a zip of one or its files
//! anywhere) and removing one, and training with a live loss curve, progress and cancel
//! (natively: training needs libtorch, which the browser has not), of one seed or of several in
//! turn as an ensemble. Every set is compared on every sequence it calibrates (the “Calibrators
//! compared” figure).

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

use driftlab_engine::calib::TrainConfig;
use driftlab_engine::{Sensor, Variant};
use egui::{RichText, Ui};
use egui_plot::{Legend, Plot, PlotPoint};

use crate::export::imu::ImuExport;
use crate::model::calibrators::{CalibratorBackend, CalibratorInfo, TrainRequest, Trained, BUNDLED, NO_TRAINING_WEB};
use crate::model::message::{Level, Message};
use crate::model::workspace::{SequenceData, Workspace};
use crate::platform::inbox::{self, ModelFiles};
use crate::platform::jobs::Job;
use crate::plot;

/// Where a training run stands.
pub enum Training {
    /// No run.
    Idle,
    /// Running, with its job (progress, loss curve, cancel) and the seeds it trains.
    Running(Job<anyhow::Result<Trained>>, Vec<u64>),
    /// The last run ended with a calibrator (a cancelled one too: it keeps what it trained).
    Done(Trained),
    /// The last run failed (or was cancelled): why.
    Failed(String),
}

/// The Calibrators panel.
pub struct CalibratorsView {
    /// The current or last training run.
    pub training: Training,
    /// The last loading attempt: what it said.
    pub load_status: Option<String>,
    /// A loading job (weights are read off the UI thread), and what it loads.
    loading: Option<(String, Job<anyhow::Result<CalibratorInfo>>)>,
    /// Model folders waiting for the loading job, in the order they came: each is added as a set
    /// and fills NN, so the last one does, as if loaded one after the other.
    queued: VecDeque<Queued>,
    /// What loading did, for the app's messages bar (which the app drains).
    pub messages: Vec<Message>,
    /// Training form: sensor, epochs, learning rate, sequences.
    pub request: TrainRequest,
    /// Training form: the seeds, as the command line's `--seeds` (`0`, `0-4`, `0,3,7`); more than
    /// one trains an ensemble.
    pub seeds: String,
    /// Set when NN changed and every sequence should be evaluated again.
    pub reevaluate: bool,
    /// "Export calibrated IMU…", and the export under way.
    pub imu_export: ImuExport,
}

impl Default for CalibratorsView {
    fn default() -> Self {
        CalibratorsView {
            training: Training::Idle,
            load_status: None,
            loading: None,
            queued: VecDeque::new(),
            messages: Vec::new(),
            request: TrainRequest { sensor: Sensor::Gyro, sequences: Vec::new(), epochs: 100, learning_rate: 0.01 },
            seeds: TrainConfig::default().seed.to_string(),
            reevaluate: false,
            imu_export: ImuExport::default(),
        }
    }
}

/// A model folder waiting to load, with the backend that loads it.
struct Queued {
    load: Load,
    backend: Arc<dyn CalibratorBackend>,
    repaint: Option<egui::Context>,
}

/// A model folder to load.
enum Load {
    /// A folder on disk (natively).
    Path(PathBuf),
    /// A folder given as files (a zip's entries, loose files).
    Files(ModelFiles),
}

impl Load {
    fn name(&self) -> String {
        match self {
            Load::Path(p) => p.display().to_string(),
            Load::Files(f) => f.name.clone(),
        }
    }
}

/// Whether this is the browser build: no folders, no libtorch (so no training, no TorchScript).
const WEB: bool = cfg!(target_arch = "wasm32");

/// The button that loads a model folder from a zip or its files: the one way in a browser.
pub const LOAD_ZIP: &str = "Load model folder (.zip)…";

/// What Cancel does to a run of several seeds.
pub const CANCEL_KEEPS: &str = "Cancel stops within the current seed and keeps the seeds trained so far as the ensemble";

/// The seeds a spec names, by the command line's rule, or why it names none.
pub fn seeds_of(spec: &str) -> Result<Vec<u64>, String> {
    #[cfg(not(target_arch = "wasm32"))]
    return crate::platform::training::parse_seeds(spec).map_err(|e| format!("{e:#}"));
    // Nothing trains in the browser, so nothing reads the seeds there.
    #[cfg(target_arch = "wasm32")]
    {
        let _ = spec;
        Err(NO_TRAINING_WEB.to_string())
    }
}

/// What the seeds field's spec will train, in words.
fn seeds_summary(seeds: &[u64]) -> String {
    match seeds {
        [one] => format!("one network, seed {one}"),
        _ => {
            let list = seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
            format!(
                "an ensemble of {} seeds ({list}), trained one after the other: NN is their mean, “Calibrators compared” \
                 shows their spread",
                seeds.len()
            )
        }
    }
}

/// A run's loss points cut where the epochs start again (at each new seed), one curve per seed.
fn per_seed_curves(curve: &[[f64; 2]]) -> Vec<Vec<PlotPoint>> {
    let mut out: Vec<Vec<PlotPoint>> = Vec::new();
    let mut last = f64::INFINITY;
    for &[x, y] in curve {
        if x <= last {
            out.push(Vec::new());
        }
        last = x;
        if let Some(c) = out.last_mut() {
            c.push(PlotPoint::new(x, y));
        }
    }
    out
}

impl CalibratorsView {
    /// Checks running jobs and starts queued loads; call every frame.
    pub fn poll(&mut self) {
        if let Some((name, job)) = self.loading.as_mut() {
            if let Some(result) = job.poll() {
                let (status, message) = match result {
                    Ok(info) => {
                        self.reevaluate = true;
                        let text = format!("loaded {name} ({} and any other it holds) as a set, which fills NN", info.name);
                        (text.clone(), Message { level: Level::Info, text: format!("{text}: every sequence is evaluated again") })
                    }
                    Err(e) => {
                        let text = format!("{e:#}");
                        (text.clone(), Message { level: Level::Error, text })
                    }
                };
                self.load_status = Some(status);
                self.messages.push(message);
                self.loading = None;
            } else if job.is_finished() {
                let text = format!("loading {name}: the worker stopped without a result");
                self.load_status = Some(text.clone());
                self.messages.push(Message { level: Level::Error, text });
                self.loading = None;
            }
        }
        if self.loading.is_none() {
            if let Some(next) = self.queued.pop_front() {
                self.start(next);
            }
        }
        if let Training::Running(job, _) = &mut self.training {
            if let Some(result) = job.poll() {
                self.training = match result {
                    Ok(trained) => {
                        self.reevaluate = true;
                        Training::Done(trained)
                    }
                    Err(e) => Training::Failed(format!("{e:#}")),
                };
            } else if job.is_finished() {
                self.training = Training::Failed("the training worker stopped without a result".into());
            }
        }
    }

    /// Whether a load or training job is running or waiting.
    pub fn busy(&self) -> bool {
        self.loading.is_some() || !self.queued.is_empty() || matches!(self.training, Training::Running(..)) || self.imu_export.busy()
    }

    /// Loads the model folder at `path` (`gyro/`, `acc/`) on a worker, after those before it.
    pub fn start_load(&mut self, backend: &Arc<dyn CalibratorBackend>, path: PathBuf, repaint: Option<egui::Context>) {
        self.queue(backend, Load::Path(path), repaint);
    }

    /// Loads a model folder given as files on a worker, after those before it.
    pub fn start_load_files(&mut self, backend: &Arc<dyn CalibratorBackend>, model: ModelFiles, repaint: Option<egui::Context>) {
        self.queue(backend, Load::Files(model), repaint);
    }

    fn queue(&mut self, backend: &Arc<dyn CalibratorBackend>, load: Load, repaint: Option<egui::Context>) {
        self.queued.push_back(Queued { load, backend: backend.clone(), repaint });
        self.poll();
    }

    fn start(&mut self, Queued { load, backend, repaint }: Queued) {
        let name = load.name();
        self.load_status = Some(format!("loading {name}…"));
        let job = Job::start("load calibrator", repaint, move |_| match load {
            Load::Path(path) => backend.load(&path),
            Load::Files(model) => backend.load_files(&model.name, &model.files),
        });
        self.loading = Some((name, job));
    }

    /// Starts a training run on a worker: one network per seed of the seeds field, in turn.
    pub fn start_training(&mut self, backend: &Arc<dyn CalibratorBackend>, ws: &Workspace, repaint: Option<egui::Context>) {
        let seeds = match seeds_of(&self.seeds) {
            Ok(seeds) => seeds,
            Err(why) => {
                self.training = Training::Failed(why);
                return;
            }
        };
        let backend = backend.clone();
        let sequences: Vec<Arc<SequenceData>> =
            ws.entries.iter().filter(|e| self.request.sequences.iter().any(|n| n == e.name())).cloned().collect();
        let request = self.request.clone();
        let asked = seeds.clone();
        let job = Job::start("training", repaint, move |obs| backend.train_seeds(&sequences, &request, &asked, obs));
        self.training = Training::Running(job, seeds);
    }

    /// The sets held, one row per model (one per kind of data it serves, or one for all), one
    /// column per detail (the rest on hovering the model's name): a radio picks the set that
    /// fills NN, a button removes a loaded one; either evaluates every sequence again.
    fn sets_ui(&mut self, ui: &mut Ui, backend: &Arc<dyn CalibratorBackend>, dark: bool) {
        ui.label(RichText::new("Calibrator sets").strong());
        ui.label(
            RichText::new(
                "Each set is run on every sequence it calibrates and compared in “Calibrators compared”; the one chosen here fills \
                 NN in the other views.",
            )
            .weak(),
        );
        let sets = backend.sets();
        const IN_HOVER: [&str; 2] = ["weights sha256", "final training loss"];
        let mut keys: Vec<&str> = Vec::new();
        for (k, _) in sets.iter().flat_map(|s| &s.networks).flat_map(|c| &c.details) {
            if !keys.contains(&k.as_str()) && !IN_HOVER.contains(&k.as_str()) {
                keys.push(k);
            }
        }
        let mut changed = false;
        egui::Grid::new("calibrator-sets").striped(true).num_columns(4 + keys.len()).show(ui, |ui| {
            for title in ["fills NN", "signal", "model", "source"].into_iter().chain(keys.iter().copied()) {
                ui.label(RichText::new(title).weak());
            }
            ui.end_row();
            if sets.is_empty() {
                ui.label(RichText::new(driftlab_engine::signals::NO_CALIBRATOR).weak());
                ui.end_row();
            }
            for set in &sets {
                for (i, info) in set.networks.iter().enumerate() {
                    if i == 0 {
                        ui.horizontal(|ui| {
                            if ui.radio(set.nn, &set.name).on_hover_text("fill NN with this set in every view").clicked() && !set.nn {
                                changed |= backend.choose_nn(&set.name);
                            }
                            // The bundled networks stay: every sequence of their kinds has them.
                            if set.name != BUNDLED && ui.small_button("remove").on_hover_text(format!("stop using {}", set.name)).clicked()
                            {
                                changed |= backend.remove(&set.name);
                            }
                        });
                    } else {
                        ui.label("");
                    }
                    ui.label(RichText::new(info.sensor.quantity()).strong());
                    let hover: Vec<String> =
                        info.details.iter().filter(|(k, _)| IN_HOVER.contains(&k.as_str())).map(|(k, v)| format!("{k}: {v}")).collect();
                    let color = if set.nn { plot::variant_color(Variant::Nn, dark) } else { ui.visuals().text_color() };
                    ui.label(RichText::new(&info.name).color(color)).on_hover_text(hover.join("\n"));
                    ui.label(&info.source);
                    for key in &keys {
                        ui.label(info.details.iter().find(|(k, _)| k == key).map_or("—", |(_, v)| v.as_str()));
                    }
                    ui.end_row();
                }
            }
        });
        self.reevaluate |= changed;
    }

    /// Draws the panel, scrolling when the networks' details and the loss curve do not fit.
    pub fn ui(&mut self, ui: &mut Ui, backend: &Arc<dyn CalibratorBackend>, ws: &Workspace, selected: usize, dark: bool) {
        // Both ways: the models' details can be wider than the window.
        egui::ScrollArea::both().auto_shrink([false, false]).show(ui, |ui| self.panel(ui, backend, ws, selected, dark));
    }

    fn panel(&mut self, ui: &mut Ui, backend: &Arc<dyn CalibratorBackend>, ws: &Workspace, selected: usize, dark: bool) {
        self.poll();
        ui.label(RichText::new("Calibrators").heading().strong());
        let status = backend.status();
        match &status {
            Ok(()) if WEB => ui.label(
                "The networks run in the browser (WebAssembly): the bundled ones, or a model folder you load. TorchScript modules \
                 (model.pt) are native-only: they need libtorch, so open them in the desktop app.",
            ),
            Ok(()) => ui.label("Calibrators are available in this build."),
            Err(why) => ui.label(RichText::new(why).color(ui.visuals().warn_fg_color)),
        };
        ui.add_space(6.0);
        self.sets_ui(ui, backend, dark);
        ui.add_space(6.0);
        ui.horizontal(|ui| {
            let can = status.is_ok() && self.loading.is_none();
            // Natively a folder (its model.pt too, through the helper); anywhere its zip or its
            // files, which arrive through the inbox and come back here sorted (`inbox::sort`).
            if !WEB {
                let r = ui.add_enabled(can, egui::Button::new("Load model folder…"));
                if r.on_hover_text("a folder holding gyro/ and acc/ (model.json + weights.safetensors, or model.pt)").clicked() {
                    if let Some(path) = crate::platform::dialogs::pick_folders("Calibrator model folder").into_iter().next() {
                        self.start_load(backend, path, Some(ui.ctx().clone()));
                    }
                }
            }
            let r = ui.add_enabled(can, egui::Button::new(LOAD_ZIP)).on_hover_text(
                "a zip of a model folder (<folder>/gyro/model.json, …), or its model.json and weights.safetensors files; \
                 or drop them on the window",
            );
            if r.clicked() {
                inbox::pick("Calibrator model folder", &["zip", "json", "safetensors"]);
            }
            if self.loading.is_some() {
                ui.spinner();
            }
        });
        if let Some(s) = &self.load_status {
            ui.label(RichText::new(s).weak());
        }
        ui.separator();
        ui.label(RichText::new("Calibrated IMU out").strong());
        ui.label(
            RichText::new(
                "The selected recording written again with the set that fills NN as its IMU, in its format (a EuRoC folder, a bag, an MCAP \
                 file), with the noise model a VIO reads beside it: for OpenVINS, VINS-Mono, Kalibr (`driftlab calibrate` on the command line).",
            )
            .weak(),
        );
        if let Some(message) = self.imu_export.ui(ui, backend, ws.entries.get(selected)) {
            self.messages.push(message);
        }
        ui.separator();
        ui.label(RichText::new("Train a calibrator").strong());
        ui.horizontal(|ui| {
            ui.label("sensor");
            ui.selectable_value(&mut self.request.sensor, Sensor::Gyro, "gyroscope (DIG)");
            ui.selectable_value(&mut self.request.sensor, Sensor::Acc, "accelerometer (mean–variance)");
            ui.label(
                RichText::new(match self.request.sensor {
                    Sensor::Gyro => "replaces the set “trained here” with this gyroscope alone: its accelerometer network read the old one",
                    Sensor::Acc => "reads the angular rate of the gyroscope network filling NN, and joins it in “trained here”",
                })
                .weak(),
            );
        });
        ui.horizontal(|ui| {
            let l = ui.label("epochs");
            ui.add(egui::DragValue::new(&mut self.request.epochs).range(1..=10_000)).labelled_by(l.id);
            let l = ui.label("learning rate");
            ui.add(egui::DragValue::new(&mut self.request.learning_rate).range(1e-5..=1.0).speed(0.001)).labelled_by(l.id);
        });
        let seeds = seeds_of(&self.seeds);
        ui.horizontal(|ui| {
            let l = ui.label("seeds");
            ui.add(egui::TextEdit::singleline(&mut self.seeds).desired_width(90.0).hint_text("0-4"))
                .labelled_by(l.id)
                .on_hover_text("one network per seed, as `driftlab train --seeds`: 0, 0-4, 0,3,7");
            // The browser trains nothing, and says so below.
            if !WEB {
                match &seeds {
                    Ok(seeds) => ui.label(RichText::new(seeds_summary(seeds)).weak()),
                    Err(why) => ui.label(RichText::new(why).color(ui.visuals().error_fg_color)),
                };
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("train on");
            for e in &ws.entries {
                // Training's target is PGT: a recording without ground truth is not offered.
                if !e.prepared.as_ref().is_some_and(|p| p.has_truth()) {
                    continue;
                }
                let name = e.name().to_string();
                let mut on = self.request.sequences.contains(&name);
                if ui.checkbox(&mut on, &name).changed() {
                    if on {
                        self.request.sequences.push(name);
                    } else {
                        self.request.sequences.retain(|n| n != &name);
                    }
                }
            }
        });
        ui.horizontal(|ui| {
            let running = matches!(self.training, Training::Running(..));
            let can_start = status.is_ok() && !WEB && !running && !self.request.sequences.is_empty() && seeds.is_ok();
            let start = ui.add_enabled(can_start, egui::Button::new("Start training"));
            let start = match (&status, &seeds) {
                _ if WEB => start.on_disabled_hover_text(NO_TRAINING_WEB),
                (Err(why), _) | (_, Err(why)) => start.on_disabled_hover_text(why.as_str()),
                (Ok(()), Ok(_)) => start.on_disabled_hover_text("choose the sequences to train on"),
            };
            if start.clicked() {
                self.start_training(backend, ws, Some(ui.ctx().clone()));
            }
            if let Training::Running(job, seeds) = &self.training {
                let cancel = ui.add_enabled(!job.is_cancelling(), egui::Button::new("Cancel training"));
                let cancel = if seeds.len() > 1 { cancel.on_hover_text(CANCEL_KEEPS) } else { cancel };
                if cancel.clicked() {
                    job.cancel();
                }
                if seeds.len() > 1 {
                    ui.label(
                        RichText::new(if job.is_cancelling() { "cancelling: the seeds trained so far stay" } else { CANCEL_KEEPS }).weak(),
                    );
                }
            }
        });
        if WEB {
            ui.label(RichText::new(NO_TRAINING_WEB).color(ui.visuals().warn_fg_color));
        }
        let (curves, seeds): (Vec<Vec<PlotPoint>>, &[u64]) = match &self.training {
            Training::Running(job, seeds) => {
                let p = job.progress();
                ui.add(egui::ProgressBar::new(p.fraction()).show_percentage().text(p.what.clone()));
                (per_seed_curves(&p.curve), seeds)
            }
            Training::Done(trained) => {
                let text = RichText::new(trained.summary());
                ui.label(if trained.cancelled.is_some() { text.color(ui.visuals().warn_fg_color) } else { text });
                (Vec::new(), &[])
            }
            Training::Failed(why) => {
                ui.label(RichText::new(why).color(ui.visuals().error_fg_color));
                (Vec::new(), &[])
            }
            Training::Idle => (Vec::new(), &[]),
        };
        ui.label(RichText::new(if seeds.len() > 1 { "training loss, one curve per seed" } else { "training loss" }).strong());
        Plot::new("training-loss")
            .height(ui.available_height().max(240.0))
            .x_axis_label("epoch")
            // Fitted to the loss as it comes, whatever its scale, over all the epochs asked
            // (0 to 1 until there is a loss).
            .include_x(0.0)
            .include_x(f64::from(self.request.epochs))
            .include_y(0.0)
            .include_y(if curves.is_empty() { 1.0 } else { 0.0 })
            .y_axis_label("loss")
            .legend(Legend::default())
            .show(ui, |plot_ui| {
                let nn = plot::variant_color(Variant::Nn, dark);
                // By the seeds asked, so a seed's colour stays as the others come.
                let n = seeds.len().max(curves.len());
                for (k, curve) in curves.into_iter().enumerate() {
                    // NN's colour, from its darkest shade to its lightest over the seeds, so each
                    // seed's curve stays apart from the others.
                    let t = if n > 1 { k as f32 / (n - 1) as f32 } else { 0.5 };
                    let (from, to) =
                        if dark { (egui::Color32::WHITE, egui::Color32::BLACK) } else { (egui::Color32::BLACK, egui::Color32::WHITE) };
                    let color = if t < 0.5 { nn.lerp_to_gamma(from, 0.5 - t) } else { nn.lerp_to_gamma(to, 0.9 * (t - 0.5)) };
                    let name = match seeds.get(k) {
                        Some(seed) if seeds.len() > 1 => format!("seed {seed}"),
                        _ => "training loss".to_string(),
                    };
                    plot_ui.line(plot::line(&name, curve, color, 1.6));
                }
            });
    }
}

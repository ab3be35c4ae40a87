//! The top bar (open, recent, synthetic flights, Export, Rerun, theme, zoom, help, the job's
//! progress) and the overlays: the help window and the drop target.

use egui::{Color32, RichText, Ui};

use super::{Action, HELP};
use crate::export::menu::{ExportMenu, Scene};
use crate::export::rerun_hook;
use crate::model::message::Message;
use crate::model::state::{Settings, ViewKind};
use crate::model::workspace::{Opened, Workspace};
use crate::platform::jobs::Job;
use crate::platform::{dialogs, inbox};

/// The "?" overlay: every interaction of the window, in one place.
pub(super) fn help_ui(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Interactions").open(open).collapsible(false).resizable(false).show(ctx, |ui| {
        egui::Grid::new("help").num_columns(2).striped(true).show(ui, |ui| {
            for (what, how) in HELP {
                ui.label(RichText::new(*what).strong());
                ui.label(*how);
                ui.end_row();
            }
        });
    });
}

/// What can be dropped, over the whole window while files hover over it.
pub(super) fn drop_overlay_ui(ctx: &egui::Context) {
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

/// What the top bar reads and changes.
pub(super) struct Bar<'a> {
    pub settings: &'a mut Settings,
    pub workspace: &'a Workspace,
    pub selected: usize,
    pub cursor_s: f64,
    pub export: &'a mut ExportMenu,
    pub messages: &'a mut Vec<Message>,
    /// The load or evaluation running, with its progress and Cancel.
    pub job: Option<&'a Job<Opened>>,
    /// A Rerun recording is being written.
    pub recording: bool,
    pub help_open: &'a mut bool,
}

/// The top bar; returns what the user asked for, if anything.
pub(super) fn menu_ui(ui: &mut Ui, bar: Bar) -> Option<Action> {
    let mut action = None;
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new("driftlab").strong().size(18.0));
        ui.separator();
        let folders = ui
            .add_enabled(cfg!(not(target_arch = "wasm32")), egui::Button::new("Open folders…"))
            .on_hover_text("EuRoC sequence folders (holding mav0/), folders of them, or folders of summaries (the Fleet view)")
            .on_disabled_hover_text("a browser cannot open folders: choose the sequences' EuRoC .zip files, or drop them on the page");
        if folders.clicked() {
            let paths = dialogs::pick_folders("EuRoC sequence folders");
            action = Some(Action::Open(paths));
        }
        if ui.button("Open .zip…").clicked() {
            if cfg!(target_arch = "wasm32") {
                inbox::pick("EuRoC zip", &["zip"]);
            } else {
                let paths = dialogs::pick_zips();
                action = Some(Action::Open(paths));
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
            if bar.settings.recent.is_empty() {
                ui.label("nothing opened yet");
            }
            let mut chosen = None;
            for p in &bar.settings.recent {
                if ui.button(p.display().to_string()).clicked() {
                    chosen = Some(p.clone());
                }
            }
            if let Some(p) = chosen {
                action = Some(Action::Open(vec![p]));
            }
        });
        if ui.button("Synthetic flights").on_hover_text("the built-in default: five 120 s ADIS16448-like flights").clicked() {
            action = Some(Action::OpenSynthetic);
        }
        ui.separator();
        let figure = ViewKind::FIGURES.contains(&bar.settings.view);
        ui.add_enabled_ui(figure && !bar.workspace.is_empty(), |ui| {
            ui.menu_button("Export", |ui| {
                let mut scene = Scene::of(bar.workspace, bar.selected, bar.settings, bar.cursor_s);
                bar.export.menu_ui(ui, &mut scene, bar.messages)
            });
        });
        let rerun_ok = rerun_hook::available();
        let r = ui.add_enabled(
            rerun_ok.is_ok() && !bar.recording && !bar.workspace.is_empty(),
            egui::Button::new("Open in Rerun"),
        );
        let r = match &rerun_ok {
            Err(why) => r.on_disabled_hover_text(why.as_str()),
            Ok(()) => r.on_hover_text("record the loaded sequences to a .rrd file and open the Rerun viewer"),
        };
        if r.clicked() {
            action = Some(Action::Record);
        }
        ui.separator();
        let theme = if bar.settings.dark { "Light theme" } else { "Dark theme" };
        if ui.button(theme).clicked() {
            bar.settings.dark = !bar.settings.dark;
        }
        let zoom_label = ui.label("zoom");
        ui.add(egui::DragValue::new(&mut bar.settings.ui_scale).range(0.75..=2.5).speed(0.01).fixed_decimals(2))
            .labelled_by(zoom_label.id)
            .on_hover_text("1.5 or more to project in a lecture");
        if ui.selectable_label(*bar.help_open, " ? ").on_hover_text("how to use the plots: mouse, wheel, keys").clicked() {
            *bar.help_open = !*bar.help_open;
        }
        if let Some(job) = bar.job {
            ui.separator();
            let p = job.progress();
            ui.add(
                egui::ProgressBar::new(p.fraction()).desired_width(220.0).show_percentage().text(format!("{}: {}", job.title, p.what)),
            );
            if ui.add_enabled(!job.is_cancelling(), egui::Button::new("Cancel")).clicked() {
                job.cancel();
            }
        }
        if bar.recording {
            ui.spinner();
            ui.label("recording for Rerun…");
        }
    });
    action
}

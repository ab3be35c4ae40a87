//! The view bar and the side panel: the sequences, the variants (with why one is missing) and
//! what the selected recording is.

use driftlab_engine::{Sensor, Variant};
use egui::{Color32, RichText, Ui};

use crate::model::state::{Settings, ViewKind};
use crate::model::workspace::Workspace;
use crate::plot::variant_color;

/// The view bar: one button per view.
pub(super) fn view_bar_ui(ui: &mut Ui, view: &mut ViewKind) {
    ui.horizontal_wrapped(|ui| {
        for v in ViewKind::ALL {
            ui.selectable_value(view, v, RichText::new(v.title()).size(15.0));
        }
    });
}

/// The side panel: the sequences (selecting and closing them), the variants shown and the
/// selected recording's facts; `loading` while something is being opened.
pub(super) fn sidebar_ui(ui: &mut Ui, workspace: &mut Workspace, selected: &mut usize, settings: &mut Settings, loading: bool) {
    ui.label(RichText::new("Sequences").strong());
    let mut remove = None;
    egui::ScrollArea::vertical().id_salt("seq-list").max_height(ui.available_height() * 0.5).show(ui, |ui| {
        for (i, e) in workspace.entries.iter().enumerate() {
            ui.horizontal(|ui| {
                let outlier = workspace.biases(i).is_some_and(|b| b.outlier);
                let mut text = RichText::new(e.name());
                if e.prepared.is_none() {
                    text = text.italics();
                }
                let r = ui.selectable_label(*selected == i, text);
                let r = r.on_hover_text(format!(
                    "{}\n{:.1} s, {} IMU samples",
                    e.evaluation.source,
                    e.duration_s(),
                    e.evaluation.imu_samples
                ));
                if r.clicked() {
                    *selected = i;
                }
                if outlier {
                    ui.label(RichText::new("●").color(crate::views::OUTLIER))
                        .on_hover_text("a bias outlier among the loaded sequences (see Sequences & biases)");
                }
                let in_sample = e.evaluation.nn_in_sample;
                if in_sample.any() {
                    ui.label(RichText::new("in-sample").small().strong().color(Color32::WHITE).background_color(crate::views::IN_SAMPLE))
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
        workspace.remove(i);
        *selected = (*selected).min(workspace.entries.len().saturating_sub(1));
    }
    if workspace.is_empty() && !loading {
        ui.label(RichText::new("Open EuRoC folders or .zip files, drop them here, or load the synthetic flights.").weak());
    }
    ui.separator();
    ui.label(RichText::new("Variants").strong());
    let data = workspace.entries.get(*selected).cloned();
    for v in Variant::ALL {
        let color = variant_color(v, settings.dark);
        let why = data.as_ref().and_then(|d| crate::views::why_missing(d, Sensor::Gyro, v));
        ui.horizontal(|ui| {
            ui.checkbox(settings.variants.get_mut(v), RichText::new(v.label()).strong().color(color));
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

//! The bottom panels: the timeline (play, speed, time, range) and the message bar.

use egui::{RichText, Ui};

use crate::export::menu::{ExportMenu, Scene};
use crate::model::cursor::{TimeCursor, SPEEDS};
use crate::model::message::{Level, Message};

/// The timeline: play, speed, the time and the range every time plot shows.
pub(super) fn timeline_ui(ui: &mut Ui, cursor: &mut TimeCursor) {
    let duration = cursor.duration_s;
    ui.horizontal(|ui| {
        let label = if cursor.playing { "❚❚ Pause" } else { "▶ Play" };
        if ui.button(label).on_hover_text("space").clicked() {
            cursor.toggle_play();
        }
        egui::ComboBox::from_label("speed").selected_text(format!("{}×", cursor.speed)).width(64.0).show_ui(ui, |ui| {
            for s in SPEEDS {
                ui.selectable_value(&mut cursor.speed, s, format!("{s}×"));
            }
        });
        let time_label = ui.label("time");
        let mut t = cursor.t_s;
        let w = (ui.available_width() - 560.0).max(120.0);
        ui.spacing_mut().slider_width = w;
        if ui.add(egui::Slider::new(&mut t, 0.0..=duration.max(0.01)).suffix(" s").fixed_decimals(2)).labelled_by(time_label.id).changed() {
            cursor.set(t);
        }
        ui.checkbox(&mut cursor.follow_hover, "hover moves cursor");
        ui.separator();
        let [mut t0, mut t1] = cursor.shown_range(duration);
        let range_label = ui.label("range");
        let a = ui
            .add(egui::DragValue::new(&mut t0).range(0.0..=duration).speed(0.1).suffix(" s").fixed_decimals(1))
            .labelled_by(range_label.id);
        let b = ui
            .add(egui::DragValue::new(&mut t1).range(0.0..=duration).speed(0.1).suffix(" s").fixed_decimals(1))
            .labelled_by(range_label.id);
        if (a.changed() || b.changed()) && t1 > t0 {
            cursor.zoom_to(t0, t1);
        }
        if ui.button("±5 s").on_hover_text("zoom every time view to 10 s around the cursor").clicked() {
            let c = cursor.t_s;
            cursor.zoom_to((c - 5.0).max(0.0), (c + 5.0).min(duration.max(c + 5.0)));
        }
        if ui.button("All").on_hover_text("show the whole sequence").clicked() {
            cursor.reset_zoom();
        }
    });
}

/// The message bar, with the export that waits for a fallback path (natively), written from
/// `scene` when the user asks.
#[cfg_attr(target_arch = "wasm32", allow(unused_variables))]
pub(super) fn messages_ui(ui: &mut Ui, messages: &mut Vec<Message>, export: &mut ExportMenu, scene: Scene) {
    #[cfg(not(target_arch = "wasm32"))]
    let mut save = false;
    ui.horizontal(|ui| {
        let errors = messages.iter().filter(|m| m.level == Level::Error).count();
        ui.label(RichText::new(format!("Messages ({errors} errors)")).strong());
        if ui.small_button("Clear").clicked() {
            messages.clear();
        }
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(p) = &export.pending_save {
            save = ui.button(format!("Save to {}", p.path.display())).clicked();
            if ui.small_button("Dismiss").clicked() {
                export.pending_save = None;
            }
        }
    });
    egui::ScrollArea::vertical().id_salt("messages").max_height(90.0).stick_to_bottom(true).show(ui, |ui| {
        for m in messages.iter() {
            let color = match m.level {
                Level::Error => ui.visuals().error_fg_color,
                Level::Warning => ui.visuals().warn_fg_color,
                Level::Info => ui.visuals().text_color(),
            };
            ui.label(RichText::new(&m.text).color(color).monospace());
        }
    });
    #[cfg(not(target_arch = "wasm32"))]
    if save {
        export.write_pending(&scene, messages);
    }
}

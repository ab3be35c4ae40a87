//! Every table of the report (the engine's `report::tables`), with export of each to CSV,
//! Markdown and LaTeX.

use driftlab_engine::report::{Cell, Table};
use egui::{RichText, Ui};

use crate::model::workspace::Workspace;
use crate::platform::dialogs::{self, TableFormat};

/// The tables view.
#[derive(Default)]
pub struct TablesView {
    /// What the last export said (path written, or why it failed).
    pub status: Option<String>,
}

impl TablesView {
    /// Draws every table; buttons copy or save each one.
    pub fn ui(&mut self, ui: &mut Ui, ws: &Workspace) {
        ui.label(RichText::new("Tables of the report").heading().strong());
        let tables = driftlab_engine::report::tables(&ws.report);
        ui.horizontal(|ui| {
            ui.label(format!("{} tables over {} sequences.", tables.len(), ws.entries.len()));
            for format in TableFormat::ALL {
                if ui.button(format!("Save all as {}…", format.name())).clicked() {
                    self.status = Some(dialogs::save_tables_dialog(&tables, format));
                }
            }
        });
        if let Some(status) = &self.status {
            ui.label(RichText::new(status).weak());
        }
        egui::ScrollArea::both().id_salt("tables-scroll").show(ui, |ui| {
            for table in &tables {
                egui::CollapsingHeader::new(RichText::new(&table.title).strong())
                    .id_salt(&table.name)
                    .default_open(tables.len() < 12)
                    .show(ui, |ui| {
                        ui.horizontal(|ui| {
                            for format in TableFormat::ALL {
                                if ui.button(format!("Copy {}", format.name())).clicked() {
                                    ui.ctx().copy_text(format.render(table));
                                    self.status = Some(format!("copied {} as {}", table.name, format.name()));
                                }
                            }
                            for format in TableFormat::ALL {
                                if ui.button(format!("Save {}…", format.name())).clicked() {
                                    self.status = Some(dialogs::save_tables_dialog(std::slice::from_ref(table), format));
                                }
                            }
                        });
                        table_ui(ui, table);
                        ui.label(RichText::new(&table.caption).italics().small());
                        ui.add_space(6.0);
                    });
            }
        });
    }
}

/// One engine table as a striped grid.
pub fn table_ui(ui: &mut Ui, table: &Table) {
    egui::Grid::new(("table", &table.name)).striped(true).num_columns(table.header.len()).show(ui, |ui| {
        for h in &table.header {
            ui.label(RichText::new(h).strong());
        }
        ui.end_row();
        for row in &table.rows {
            for cell in row {
                match cell {
                    Cell::Text(s) => ui.label(s),
                    Cell::Number(x) => ui.monospace(crate::views::number(*x)),
                };
            }
            ui.end_row();
        }
    });
}

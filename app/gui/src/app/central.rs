//! The central panel: the chosen figure, table or panel, or what to open when nothing is loaded.

use std::sync::Arc;

use egui::{RichText, Ui};

use super::Action;
use crate::model::calibrators::CalibratorBackend;
use crate::model::cursor::TimeCursor;
use crate::model::fleet::FleetState;
use crate::model::state::{Settings, ViewKind};
use crate::model::workspace::Workspace;
use crate::panels::calibrators::CalibratorsView;
use crate::panels::tables::TablesView;
use crate::panels::teaching::{TeachingView, TEACHING_NAME};
use crate::views::{ViewCtx, Views};

/// What the central panel reads and changes.
pub(super) struct Central<'a> {
    pub settings: &'a mut Settings,
    pub workspace: &'a Workspace,
    pub selected: &'a mut usize,
    pub cursor: &'a mut TimeCursor,
    pub views: &'a mut Views,
    pub calibrators: &'a mut CalibratorsView,
    pub backend: &'a Arc<dyn CalibratorBackend>,
    pub tables: &'a mut TablesView,
    pub teaching: &'a mut TeachingView,
    pub fleet: &'a mut FleetState,
    /// Something is being opened.
    pub loading: bool,
}

/// The central panel; returns what the user asked to open, if anything.
pub(super) fn central_ui(ui: &mut Ui, c: Central) -> Option<Action> {
    let mut action = None;
    let view = c.settings.view;
    match view {
        ViewKind::Calibrators => {
            c.calibrators.ui(ui, c.backend, c.workspace, *c.selected, c.settings.dark);
        }
        ViewKind::Fleet => {
            if let Some(paths) = crate::panels::fleet::ui(ui, c.fleet, c.settings.dark) {
                action = Some(Action::Open(paths));
            }
        }
        ViewKind::Teaching => {
            let now = ui.input(|i| i.time);
            if c.workspace.find(TEACHING_NAME).is_none() && !c.teaching.busy() && c.teaching.dirty_since.is_none() {
                c.teaching.touch(now - 1.0);
            }
            let data = c.workspace.entries.get(*c.selected).cloned();
            match data {
                Some(data) => {
                    let mut ctx = ViewCtx {
                        data: &data,
                        selected: c.selected,
                        workspace: c.workspace,
                        settings: c.settings,
                        cursor: c.cursor,
                        export: false,
                        print: false,
                    };
                    c.teaching.ui(ui, Some(&mut ctx));
                }
                None => c.teaching.ui(ui, None),
            }
        }
        _ if c.workspace.is_empty() => {
            ui.vertical_centered(|ui| {
                ui.add_space(80.0);
                if c.loading {
                    ui.spinner();
                    ui.label("Loading…");
                } else {
                    ui.label(RichText::new("Nothing loaded").heading());
                    ui.label("Open EuRoC sequence folders or .zip files (or drop them on the window).");
                    if ui.button("Load the synthetic flights").clicked() {
                        action = Some(Action::OpenSynthetic);
                    }
                }
            });
        }
        ViewKind::Tables => c.tables.ui(ui, c.workspace),
        _ => {
            c.views.figure_ui(view, ui, c.workspace, c.selected, c.settings, c.cursor, false);
        }
    }
    action
}

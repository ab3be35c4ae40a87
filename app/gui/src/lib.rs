//! The desktop (and web) app: an eframe window whose views draw the engine's evaluation.
//!
//! Everything here asks the engine and draws; loading and evaluation run on workers
//! ([`platform::jobs`]), the views are small structs with `ui()` methods ([`views`]), and the settings are
//! plain serde data that eframe persists ([`model::state`]).

// Bottom first; each layer imports only those before it (ARCHITECTURE.md).
pub mod app;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
pub mod export;
pub mod model;
pub mod panels;
pub mod platform;
pub mod plot;
pub mod views;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use app::DriftlabApp;

/// Opens the window; loads `paths`, or the built-in synthetic flights when there are none.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native(paths: Vec<std::path::PathBuf>) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("driftlab — IMU calibration and inertial drift")
            .with_inner_size([1440.0, 900.0])
            .with_min_inner_size([900.0, 600.0])
            .with_drag_and_drop(true),
        ..eframe::NativeOptions::default()
    };
    eframe::run_native(
        "driftlab",
        options,
        Box::new(move |cc| {
            platform::fonts::install(&cc.egui_ctx);
            let settings: model::state::Settings = cc.storage.and_then(|s| eframe::get_value(s, app::SETTINGS_KEY)).unwrap_or_default();
            let mut app = DriftlabApp::new(settings);
            app.set_repaint(cc.egui_ctx.clone());
            if paths.is_empty() {
                app.open_default();
            } else {
                app.open_paths(paths);
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not start: {e}"))
}

//! Shared helpers of driftlab's integration tests (the tests themselves are in `tests/`).

use std::path::PathBuf;

/// The real EuRoC recordings: `$DRIFTLAB_EUROC`, or `../shared/euroc` beside the project.
/// `None`, with the reason printed, where they are absent: the calling test then skips.
pub fn euroc_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("DRIFTLAB_EUROC") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/euroc"),
    };
    if dir.join("V1_01_easy").is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: real EuRoC recordings not found at {} (set DRIFTLAB_EUROC to their folder)", dir.display());
        None
    }
}

/// One sequence folder of the real recordings, or `None` (reason printed) where absent.
pub fn euroc_sequence(name: &str) -> Option<PathBuf> {
    euroc_dir().map(|d| d.join(name)).filter(|p| {
        let ok = p.is_dir();
        if !ok {
            eprintln!("SKIPPED: {} not found", p.display());
        }
        ok
    })
}

/// Gives the window a private runtime folder where none is set: winit and wgpu want one, and a
/// private one keeps the tests from touching the user's.
pub fn private_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("driftlab-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
}

/// Every text drawn in a frame, with the rectangle it covers.
pub fn texts_at(output: &egui::FullOutput) -> Vec<(String, egui::Rect)> {
    fn walk(shape: &egui::Shape, out: &mut Vec<(String, egui::Rect)>) {
        match shape {
            egui::Shape::Text(t) => out.push((t.galley.text().to_string(), t.visual_bounding_rect())),
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| walk(s, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    output.shapes.iter().for_each(|c| walk(&c.shape, &mut out));
    out
}

/// Every text drawn in a frame.
pub fn texts(output: &egui::FullOutput) -> Vec<String> {
    texts_at(output).into_iter().map(|(text, _)| text).collect()
}

/// The window of `app` at its default size (1440 × 900), with the app's fonts, in the dark or
/// light theme, running up to `max_steps` frames per run; drawn by wgpu (for pixels) when
/// `render`.
pub fn window(
    app: driftlab_gui::DriftlabApp,
    dark: bool,
    render: bool,
    max_steps: u64,
) -> egui_kittest::Harness<'static, driftlab_gui::DriftlabApp> {
    let builder = egui_kittest::Harness::builder()
        .with_size(egui::Vec2::new(1440.0, 900.0))
        .with_theme(if dark { egui::Theme::Dark } else { egui::Theme::Light })
        .with_max_steps(max_steps)
        .with_context_setup(driftlab_gui::platform::fonts::install);
    let builder = if render { builder.wgpu() } else { builder };
    builder.build_ui_state(|ui, app: &mut driftlab_gui::DriftlabApp| app.frame_ui(ui), app)
}

/// Draws until the work that a change of the calibrator sets started (a load, the evaluation
/// again of every sequence) is done, for at most 10 minutes.
pub fn settle(h: &mut egui_kittest::Harness<'static, driftlab_gui::DriftlabApp>) {
    use std::time::{Duration, Instant};
    let start = Instant::now();
    h.run_steps(2);
    while (h.state().busy() || h.state().calibrators.reevaluate) && start.elapsed() < Duration::from_secs(600) {
        h.state_mut().wait_idle(Duration::from_secs(600));
        std::thread::sleep(Duration::from_millis(20));
        h.run_steps(1);
    }
}

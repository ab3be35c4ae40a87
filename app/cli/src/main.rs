//! `driftlab`: the lab's binary.

/// Counts heap use, for `driftlab bench`'s peak-memory figures.
#[cfg(not(target_arch = "wasm32"))]
#[global_allocator]
static HEAP: peak_alloc::PeakAlloc = peak_alloc::PeakAlloc;

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    driftlab::cli::main(&HEAP)
}

/// In the browser (`web/`): starts the app on the page's canvas.
#[cfg(target_arch = "wasm32")]
fn main() {
    driftlab_gui::web::start();
}

//! `driftlab`: the lab's binary.

/// Counts heap use, for `driftlab bench`'s peak-memory figures.
#[global_allocator]
static HEAP: peak_alloc::PeakAlloc = peak_alloc::PeakAlloc;

fn main() -> std::process::ExitCode {
    driftlab::cli::main(&HEAP)
}

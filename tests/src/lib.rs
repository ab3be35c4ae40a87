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

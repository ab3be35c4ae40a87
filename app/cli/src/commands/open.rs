//! `driftlab open`: the window on EuRoC sequence folders or zips (the same as `driftlab PATH...`).

use std::path::PathBuf;

use anyhow::Result;

#[derive(clap::Args)]
pub struct OpenArgs {
    /// EuRoC sequence folders (holding mav0/), their .zip files, or folders of them.
    pub paths: Vec<PathBuf>,
}

/// Runs `driftlab open`.
pub fn run(args: OpenArgs) -> Result<()> {
    driftlab_gui::run_native(args.paths)
}

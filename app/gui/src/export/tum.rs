//! `driftlab export --figure trajectory --format tum`: the ground truth and every integrated
//! combination of one sequence as TUM files (the engine's [`tum`]), for evo and other
//! trajectory tools; and what to run to compare them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use driftlab_engine::report::tum;
use driftlab_engine::Variant;

use crate::model::workspace::Workspace;

/// Writes the TUM files of entry `selected` into `dir` (created), each atomically; the ground
/// truth first. An error names the file or folder that failed.
pub fn write(ws: &Workspace, selected: usize, dir: &Path) -> Result<Vec<PathBuf>> {
    let data = ws.entries.get(selected).context("no such sequence")?;
    let (Some(curves), Some(prepared)) = (data.curves(), data.prepared.as_ref()) else {
        anyhow::bail!("{} has no integrated trajectories (no IMU data)", data.name());
    };
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = Vec::new();
    for (name, text) in tum::files(curves, prepared.aligned.start_ns) {
        let path = dir.join(name);
        driftlab_engine::files::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// What was written, each combination with driftlab's ATE, and the `evo_ape` command whose RMSE
/// is that ATE: no alignment, the poses up to the end of ATE's span.
pub fn summary(ws: &Workspace, selected: usize, written: &[PathBuf]) -> String {
    let Some(data) = ws.entries.get(selected) else { return String::new() };
    let e = &data.evaluation;
    let mut s = format!("{}: {} TUM files (poses world_from_imu; the ground truth at the IMU times)\n", e.name, written.len());
    let mut gt = None;
    let mut example = None;
    for path in written {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let combo =
            Variant::ALL.iter().flat_map(|&a| Variant::ALL.iter().map(move |&g| (a, g))).find(|&(a, g)| tum::combo_file_name(a, g) == name);
        match combo.and_then(|(a, g)| e.position.ate_60s.get(a, g).map(|ate| (a, g, ate))) {
            Some((a, g, ate)) => {
                let _ = writeln!(s, "{}  ATE {ate} m", path.display());
                // NN/NN is the paper's result where NN exists, RAW/RAW otherwise.
                if example.is_none() || (a, g) == (Variant::Nn, Variant::Nn) {
                    example = Some(path);
                }
            }
            None => {
                let _ = writeln!(s, "{}", path.display());
                if name == tum::GROUND_TRUTH_FILE {
                    gt = Some(path);
                }
            }
        }
    }
    let end = data.curves().zip(data.prepared.as_ref()).and_then(|(c, p)| tum::ate_end_ns(c, p.aligned.start_ns));
    if let (Some(gt), Some(est), Some(end)) = (gt, example, end) {
        let _ = writeln!(
            s,
            "ATE is evo's APE RMSE over the same poses, without alignment:\n  evo_ape tum {} {} -r trans_part --t_end {}",
            gt.display(),
            est.display(),
            tum::seconds_text(end)
        );
    }
    s
}

//! `driftlab figures` as a user runs it: the paper's figure set on V1_01_easy (every file there
//! and well-formed, `figures.tex` compiling where a LaTeX is installed), SVG output, and a figure
//! that cannot be written failing alone, named, with a non-zero exit.

use std::path::{Path, PathBuf};
use std::process::Command;

fn driftlab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_driftlab")).args(args).output().expect("runs")
}

/// A sequence of the real recordings: `$DRIFTLAB_EUROC`, or `../shared/euroc` beside the project.
fn euroc_sequence(name: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("DRIFTLAB_EUROC")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/euroc"), PathBuf::from);
    let seq = dir.join(name);
    if seq.is_dir() {
        Some(seq)
    } else {
        println!("skipped: {} not found (set DRIFTLAB_EUROC to the real recordings' folder)", seq.display());
        None
    }
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn text(path: &Path) -> String {
    String::from_utf8(read(path)).expect("UTF-8")
}

/// A complete PDF: the header, an end-of-file marker, more than a few bytes.
fn assert_pdf(path: &Path) {
    let bytes = read(path);
    assert!(bytes.starts_with(b"%PDF-"), "{} is not a PDF", path.display());
    assert!(bytes.len() > 5000, "{}: only {} bytes", path.display(), bytes.len());
    let tail = String::from_utf8_lossy(&bytes[bytes.len().saturating_sub(64)..]).to_string();
    assert!(tail.contains("%%EOF"), "{}: truncated", path.display());
}

fn assert_svg(path: &Path) {
    let svg = text(path);
    resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default())
        .unwrap_or_else(|e| panic!("{} does not parse: {e}", path.display()));
    assert!(svg.len() > 5000, "{}: only {} bytes", path.display(), svg.len());
}

/// Compiles `file` in `dir` with pdflatex where it is on PATH (twice is not needed: no references are checked).
fn compiles(dir: &Path, file: &str) {
    let found = Command::new("pdflatex").arg("--version").output().is_ok_and(|o| o.status.success());
    if !found {
        println!("skipped: no pdflatex on PATH, {file} not compiled");
        return;
    }
    let out = Command::new("pdflatex")
        .args(["-interaction=nonstopmode", "-halt-on-error", file])
        .current_dir(dir)
        .output()
        .expect("pdflatex runs");
    assert!(out.status.success(), "{file} does not compile:\n{}", String::from_utf8_lossy(&out.stdout));
    assert_pdf(&dir.join(file.replace(".tex", ".pdf")));
}

const PER_SEQUENCE: [&str; 3] = ["density", "drift", "position"];

#[test]
fn the_figure_set_of_v1_01_easy() {
    let Some(seq) = euroc_sequence("V1_01_easy") else { return };
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("figures");
    let out = driftlab(&["figures", "--dataset", seq.to_str().expect("utf-8"), "--out", dir.to_str().expect("utf-8")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    for kind in PER_SEQUENCE {
        assert_pdf(&dir.join(format!("{kind}_V1_01_easy.pdf")));
    }
    assert_pdf(&dir.join("biases.pdf"));
    let tex = text(&dir.join("figures.tex"));
    assert!(tex.is_ascii(), "pdflatex reads figures.tex without Unicode declarations");
    for file in ["density_V1_01_easy.pdf", "drift_V1_01_easy.pdf", "position_V1_01_easy.pdf", "biases.pdf"] {
        assert!(tex.contains(&format!("{{{file}}}")), "figures.tex includes {file}");
    }
    assert_eq!(tex.matches("\\caption{").count(), 4);
    assert!(tex.contains("V1\\_01\\_easy") && tex.contains("Fig. 3") && tex.contains("Figs. 9--10") && tex.contains("\\input{tables.tex}"));
    assert!(tex.contains("page preset's width (181 mm"), "the size used is stated");
    let tables = text(&dir.join("tables.tex"));
    assert!(tables.is_ascii() && tables.matches("\\begin{table}").count() >= 8, "{tables}");
    let md = text(&dir.join("reproduction.md"));
    assert!(md.contains("row 4 (table1, assumed)") && md.contains("row 3 (text)"), "{md}");
    assert!(md.contains("## The paper's claims on this run") && md.contains("**gyro_nn_bias**"), "{md}");
    let rtex = text(&dir.join("reproduction.tex"));
    assert!(rtex.is_ascii() && rtex.contains("\\end{document}"));
    assert!(stderr.contains("reproduction:") && stderr.contains("claim(s) hold"), "{stderr}");
    // Nothing half-written left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("list")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    compiles(&dir, "figures.tex");
    compiles(&dir, "reproduction.tex");
}

#[test]
fn svg_figures_and_a_failing_figure_that_does_not_lose_the_others() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("figures");
    // A folder where the drift figure should go: that one file cannot be written.
    std::fs::create_dir_all(dir.join("drift_synthetic_01.svg")).expect("blocking folder");
    let out = driftlab(&["figures", "--synthetic-seed", "1", "--no-calib", "--format", "svg", "--out", dir.to_str().expect("utf-8")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a failed figure fails the command: {stderr}");
    assert!(stderr.contains("FAILED") && stderr.contains("drift_synthetic_01.svg"), "names the figure: {stderr}");
    assert!(stderr.contains("1 of "), "{stderr}");
    for file in ["density_synthetic_01.svg", "position_synthetic_01.svg", "biases.svg"] {
        assert_svg(&dir.join(file));
    }
    let tex = text(&dir.join("figures.tex"));
    assert!(tex.contains("\\usepackage{svg}") && tex.contains("\\includesvg[width=\\textwidth]{density_synthetic_01}"), "{tex}");
    assert!(!tex.contains("{drift_synthetic_01}") && tex.contains("Not drawn") && tex.contains("drift\\_synthetic\\_01.svg"), "{tex}");
    for file in ["tables.tex", "reproduction.md", "reproduction.tex"] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    // No paper sequence here: the claims are checked on the synthetic flight, and say so.
    let md = text(&dir.join("reproduction.md"));
    assert!(md.contains("no test sequence of the paper is loaded with IMU data"), "{md}");
}

#[test]
fn an_unknown_sequence_is_refused() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out =
        driftlab(&["figures", "--synthetic-seed", "1", "--no-calib", "--sequence", "nope", "--out", tmp.path().to_str().expect("utf-8")]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no sequence named nope; found: synthetic_01"));
}

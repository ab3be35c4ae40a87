//! Vector export: every figure's SVG parses and renders (resvg) like its PNG (wgpu) at the same
//! print size, a different drawing does not, and its PDF opens in a real reader (poppler's
//! pdftoppm and pdftotext) with the axis labels and the variants' names as text.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_gui::export::render::{self, FigureFormat, FigureSize};
use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::DriftlabApp;

/// Three short synthetic flights (the biases figure compares sequences).
fn small_app() -> DriftlabApp {
    driftlab_tests::private_runtime_dir();
    let mut app = DriftlabApp::new(Settings::default());
    let configs = (1..=3).map(|s| SyntheticConfig { duration_s: 40.0, ..SyntheticConfig::adis16448(s) }).collect();
    app.open_synthetic(configs);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 3, "{:?}", app.messages);
    app
}

/// A column at 150 dpi: 520 × 390 pixels, enough to see every layer.
const SIZE: FigureSize = FigureSize { dpi: 150.0, ..FigureSize::COLUMN };

/// How far apart two renders are, after a 4 × 4 box downscale that forgives anti-aliasing and
/// sub-pixel text placement: the mean absolute difference per channel (0–255), and the share of
/// downscaled pixels whose largest channel difference exceeds 48.
#[derive(Debug, Clone, Copy)]
struct Difference {
    mean: f64,
    differing: f64,
}

impl Difference {
    /// Close enough to be the same figure. Measured on the seven figures of a synthetic flight
    /// at a column's size: mean 1.3–2.6, differing 0.02–0.41 % (anti-aliasing, the two text
    /// rasterisers, egui's slanted italics); with the text layer left out: 7.2 and 6.6 %; RAW's
    /// colour wrong: 4.3 and 2.7 %; every clip rectangle half as wide: 7.6 and 6.2 %; another
    /// figure: ≥ 12 and ≥ 9 %.
    fn same(self) -> bool {
        self.mean < 5.0 && self.differing < 0.012
    }
}

fn downscale(img: &image::RgbaImage, k: u32) -> Vec<[f64; 3]> {
    let (w, h) = (img.width() / k, img.height() / k);
    let mut out = Vec::with_capacity((w * h) as usize);
    for by in 0..h {
        for bx in 0..w {
            let mut acc = [0.0; 3];
            for y in 0..k {
                for x in 0..k {
                    let p = img.get_pixel(bx * k + x, by * k + y).0;
                    // Over white, as a page shows it.
                    let a = f64::from(p[3]) / 255.0;
                    for c in 0..3 {
                        acc[c] += f64::from(p[c]) * a + 255.0 * (1.0 - a);
                    }
                }
            }
            out.push(acc.map(|v| v / f64::from(k * k)));
        }
    }
    out
}

fn difference(a: &image::RgbaImage, b: &image::RgbaImage) -> Difference {
    assert_eq!(a.dimensions(), b.dimensions());
    let (da, db) = (downscale(a, 4), downscale(b, 4));
    let mut sum = 0.0;
    let mut differing = 0usize;
    for (pa, pb) in da.iter().zip(&db) {
        let d: Vec<f64> = (0..3).map(|c| (pa[c] - pb[c]).abs()).collect();
        sum += d.iter().sum::<f64>();
        if d.iter().cloned().fold(0.0, f64::max) > 48.0 {
            differing += 1;
        }
    }
    Difference { mean: sum / (3 * da.len()) as f64, differing: differing as f64 / da.len() as f64 }
}

/// Text each figure shows, as a reader should extract it from the PDF: axis labels and the key.
fn expected_text(figure: ViewKind) -> &'static [&'static str] {
    match figure.key() {
        "signals" => &["RAW", "NN", "PB", "PGT", "time [s]"],
        "density" => &["RAW", "NN", "PB", "X − PGT [m/s²]", "X − PGT [rad/s]"],
        "allan" => &["RAW", "NN", "PB", "τ [s]"],
        "drift" => &["RAW", "NN", "PB", "PGT", "time [s]"],
        "position" => &["acc", "gyro", "ATE", "RAW", "NN", "PB", "PGT"],
        "trajectory" => &["x [m]", "y [m]"],
        // (A quantity whose values are all below 0.1 reads in milli-units: "[mrad/s]".)
        "biases" => &["mean b_w [", "rad/s]", "mean b_a [", "m/s²]"],
        _ => &[],
    }
}

fn squeeze(s: &str) -> String {
    s.chars().filter(|c| !c.is_whitespace()).collect()
}

fn have(tool: &str) -> bool {
    Command::new(tool).arg("-v").output().is_ok()
}

#[test]
fn every_figure_is_the_same_drawing_in_svg_and_png() {
    let app = small_app();
    let mut svgs = Vec::new();
    let mut pngs = Vec::new();
    let mut failed = Vec::new();
    for figure in ViewKind::FIGURES {
        let png = render::render_figure_at(figure, &app.workspace, 0, &app.settings, 10.0, &SIZE).expect("png");
        let svg = render::figure_svg(figure, &app.workspace, 0, &app.settings, 10.0, &SIZE).expect("svg");
        let raster = driftlab_gui::export::vector::rasterize(&svg, [png.width(), png.height()]).expect("the SVG renders with resvg");
        let d = difference(&png, &raster);
        eprintln!("{}: SVG {} kB; PNG vs resvg: {d:?}", figure.key(), svg.len() / 1024);
        assert!(svg.contains("<text") && !svg.contains("<image"), "{}: text as text, no raster image", figure.key());
        if !d.same() {
            failed.push(format!("{}: the SVG is not the PNG's drawing: {d:?}", figure.key()));
        }
        svgs.push(svg);
        pngs.push(png);
    }
    // The metric tells figures apart: each SVG against the next figure's PNG.
    for i in 0..svgs.len() {
        let j = (i + 1) % svgs.len();
        let raster = driftlab_gui::export::vector::rasterize(&svgs[i], [pngs[j].width(), pngs[j].height()]).expect("renders");
        let d = difference(&pngs[j], &raster);
        eprintln!("{} against {}: {d:?}", ViewKind::FIGURES[i].key(), ViewKind::FIGURES[j].key());
        if d.same() {
            failed.push(format!("{} passed for {}: {d:?}", ViewKind::FIGURES[i].key(), ViewKind::FIGURES[j].key()));
        }
    }
    // A missing layer (the text) and a wrong colour (RAW's vermillion as blue) fail too.
    let density = ViewKind::FIGURES.iter().position(|f| *f == ViewKind::Density).expect("density");
    let (svg, png) = (&svgs[density], &pngs[density]);
    let no_text: String = svg.lines().filter(|l| !l.starts_with("<text")).collect::<Vec<_>>().join("\n");
    let d = difference(png, &driftlab_gui::export::vector::rasterize(&no_text, [png.width(), png.height()]).expect("renders"));
    eprintln!("density without text: {d:?}");
    if d.same() {
        failed.push(format!("the SVG without its text passed: {d:?}"));
    }
    let raw = driftlab_gui::plot::variant_color(driftlab_engine::Variant::Raw, false);
    let raw_hex = format!("#{:02x}{:02x}{:02x}", raw.r(), raw.g(), raw.b());
    assert!(svg.contains(&raw_hex), "RAW's colour {raw_hex} is in the SVG");
    let recoloured = svg.replace(&raw_hex, "#0000ff");
    let d = difference(png, &driftlab_gui::export::vector::rasterize(&recoloured, [png.width(), png.height()]).expect("renders"));
    eprintln!("density with RAW blue: {d:?}");
    if d.same() {
        failed.push(format!("RAW drawn blue passed: {d:?}"));
    }
    // A wrong clip: every clip rectangle half as wide, so the right of each plot is cut.
    let mut wrong_clip = String::with_capacity(svg.len());
    for line in svg.lines() {
        match line.strip_prefix("<clipPath").and_then(|_| line.split_once(r#"width=""#)) {
            Some((head, tail)) => {
                let (w, rest) = tail.split_once('"').expect("a width");
                let w: f32 = w.parse().expect("a number");
                wrong_clip.push_str(&format!(r#"{head}width="{}"{rest}"#, w / 2.0));
            }
            None => wrong_clip.push_str(line),
        }
        wrong_clip.push('\n');
    }
    assert_ne!(&wrong_clip, svg);
    let d = difference(png, &driftlab_gui::export::vector::rasterize(&wrong_clip, [png.width(), png.height()]).expect("renders"));
    eprintln!("density with wrong clips: {d:?}");
    if d.same() {
        failed.push(format!("the SVG with wrong clips passed: {d:?}"));
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
fn every_figure_writes_a_pdf_a_reader_opens_with_its_text() {
    let app = small_app();
    let dir = tempfile::tempdir().expect("tempdir");
    let (ppm, txt) = (have("pdftoppm"), have("pdftotext"));
    if !ppm || !txt {
        println!("skipped: poppler-utils (pdftoppm, pdftotext) is not installed: only the PDFs' headers are checked");
    }
    for figure in ViewKind::FIGURES {
        let path = dir.path().join(format!("{}.pdf", figure.key()));
        render::write_figure(figure, &app.workspace, 0, &app.settings, 10.0, &FigureSize::COLUMN, FigureFormat::Pdf, &path).expect("pdf");
        let bytes = std::fs::read(&path).expect("written");
        assert!(bytes.starts_with(b"%PDF-"), "{}", figure.key());
        eprintln!("{}: PDF {} kB", figure.key(), bytes.len() / 1024);
        if ppm {
            let out = dir.path().join(figure.key());
            let status =
                Command::new("pdftoppm").args(["-r", "100", "-png", "-singlefile"]).arg(&path).arg(&out).status().expect("pdftoppm");
            assert!(status.success(), "pdftoppm failed on {}", path.display());
            let page = image::open(out.with_extension("png")).expect("a page image").to_rgba8();
            // 88 mm at 100 dpi.
            assert!((page.width() as i32 - 346).abs() <= 1, "{}: {} px wide", figure.key(), page.width());
            let distinct: std::collections::BTreeSet<[u8; 4]> = page.pixels().map(|p| p.0).collect();
            assert!(distinct.len() > 20, "{}: a blank page", figure.key());
        }
        if txt {
            let out = Command::new("pdftotext").arg(&path).arg("-").output().expect("pdftotext");
            assert!(out.status.success(), "pdftotext failed on {}", path.display());
            let text = squeeze(&String::from_utf8_lossy(&out.stdout));
            for want in expected_text(figure) {
                assert!(text.contains(&squeeze(want)), "{}: {want:?} is not in the PDF's text: {text}", figure.key());
            }
        }
    }
}

#[test]
fn sizes_for_print() {
    assert_eq!(FigureSize::preset("column"), Some(FigureSize::COLUMN));
    assert_eq!(FigureSize::preset("page"), Some(FigureSize::PAGE));
    assert!(FigureSize::preset("slide").is_some_and(|s| (s.width_mm / s.height_mm - 16.0 / 9.0).abs() < 1e-3));
    assert_eq!(FigureSize::preset("poster"), None);
    // 88 mm at 300 dpi; 8 pt body text is egui's 12.5 scaled by 0.64.
    assert_eq!(FigureSize::COLUMN.pixels(), [1039, 780]);
    assert!((FigureSize::COLUMN.pt_per_point() - 0.64).abs() < 1e-6);
    assert!((FigureSize::COLUMN.canvas_points().x * 0.64 - 249.45).abs() < 0.01);
    // The screen's layout: a pixel per point.
    let screen = FigureSize::from_pixels([1600, 1000]);
    assert!(screen.is_screen() && screen.canvas_points() == egui::Vec2::new(1600.0, 1000.0) && screen.pixels() == [1600, 1000]);
    assert_eq!(FigureFormat::from_path(Path::new("a/b.PDF")), Some(FigureFormat::Pdf));
    assert_eq!(FigureFormat::from_path(Path::new("b.svg")).map(FigureFormat::extension), Some("svg"));
    assert_eq!(FigureFormat::from_path(Path::new("b.csv")), None);
}

#[test]
fn a_png_at_a_preset_has_its_size_and_the_registry_lists_every_figure() {
    let app = small_app();
    let image = render::render_figure_at(ViewKind::Allan, &app.workspace, 0, &app.settings, 0.0, &SIZE).expect("png");
    assert_eq!([image.width(), image.height()], SIZE.pixels());
    let keys: Vec<&str> = driftlab_gui::views::FIGURES.iter().map(|f| f.key).collect();
    assert_eq!(keys, ["signals", "density", "allan", "drift", "position", "trajectory", "biases", "compare"]);
    for f in driftlab_gui::views::FIGURES {
        assert_eq!(ViewKind::from_key(f.key).map(ViewKind::title), Some(f.title));
        // The comparison has numbers once two calibrator sets or more ran (here, only the bundled one).
        let csv = (f.csv)(&app.workspace, 0, &app.settings);
        assert_eq!(csv.is_some(), f.key != "compare", "{} has numbers", f.key);
    }
}

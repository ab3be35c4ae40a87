//! The SVG read back with the app's fonts: parsed, turned into a PDF with those fonts embedded,
//! or rendered to pixels as a viewer would show it.

use std::sync::{Arc, OnceLock};

use anyhow::{anyhow, Context, Result};
use resvg::usvg;

/// The fonts the app draws with (egui's defaults and DejaVu Sans), for usvg to lay out, render
/// and embed the SVG's text exactly as the window does.
pub fn fontdb() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        for data in crate::platform::fonts::definitions().font_data.values() {
            let bytes: &[u8] = (*data.font).as_ref();
            db.load_font_data(bytes.to_vec());
        }
        db.set_sans_serif_family("Ubuntu");
        db.set_monospace_family("Hack");
        Arc::new(db)
    })
    .clone()
}

/// usvg's options with the app's fonts; 96 user units per inch, as usvg assumes.
fn usvg_options() -> usvg::Options<'static> {
    usvg::Options { font_family: "Ubuntu".into(), fontdb: fontdb(), ..usvg::Options::default() }
}

/// Parses `svg` with the app's fonts.
pub fn parse(svg: &str) -> Result<usvg::Tree> {
    usvg::Tree::from_str(svg, &usvg_options()).map_err(|e| anyhow!("the SVG does not parse: {e}"))
}

/// A PDF of `svg`, its text embedded (subset) in the app's fonts, one page of the SVG's size.
pub fn pdf_from_svg(svg: &str) -> Result<Vec<u8>> {
    let tree = parse(svg)?;
    // usvg measures at 96 per inch; PDF pages are in points (72 per inch).
    let page = svg2pdf::PageOptions { dpi: 96.0 };
    svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), page).map_err(|e| anyhow!("converting the SVG to PDF: {e}"))
}

/// `svg` rendered by resvg at `size` pixels (stretched to it): what a viewer shows.
pub fn rasterize(svg: &str, size: [u32; 2]) -> Result<image::RgbaImage> {
    let tree = parse(svg)?;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size[0], size[1]).context("an empty image size")?;
    let s = tree.size();
    let transform = resvg::tiny_skia::Transform::from_scale(size[0] as f32 / s.width(), size[1] as f32 / s.height());
    resvg::render(&tree, transform, &mut pixmap.as_mut());
    // tiny-skia holds premultiplied RGBA; images are straight.
    let mut out = image::RgbaImage::new(size[0], size[1]);
    for (px, c) in out.pixels_mut().zip(pixmap.pixels()) {
        let c = c.demultiply();
        *px = image::Rgba([c.red(), c.green(), c.blue(), c.alpha()]);
    }
    Ok(out)
}

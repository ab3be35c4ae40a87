//! Fonts: egui's default (Ubuntu Light) with DejaVu Sans as a fallback, which has the glyphs of
//! the paper's notation that the default lacks (‖, ᵀ, combining hats, arrows, play symbols).

use std::sync::Arc;

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/DejaVuSans-LICENSE.txt`).
pub const DEJAVU_SANS: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");

/// The font definitions the app uses: egui's defaults, then DejaVu Sans for what they lack.
pub fn definitions() -> egui::FontDefinitions {
    let mut fonts = egui::FontDefinitions::default();
    fonts.font_data.insert("DejaVuSans".to_string(), Arc::new(egui::FontData::from_static(DEJAVU_SANS)));
    for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
        fonts.families.entry(family).or_default().push("DejaVuSans".to_string());
    }
    fonts
}

/// Installs [`definitions`] in `ctx` (takes effect from the next pass).
pub fn install(ctx: &egui::Context) {
    ctx.set_fonts(definitions());
}

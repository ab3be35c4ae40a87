//! The figures' colours, shared by the app's plots and the Rerun recordings so that a variant
//! looks the same everywhere: the colour-blind-safe Okabe–Ito palette, RAW vermillion, NN blue,
//! PB bluish green, PGT (and the ground truth) black on light backgrounds, grey on dark ones.

use crate::signals::Variant;

/// An sRGB colour, 8 bits per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
}

impl Rgb {
    /// The colour written `0xRRGGBB`.
    pub const fn from_hex(hex: u32) -> Rgb {
        Rgb { r: (hex >> 16) as u8, g: (hex >> 8) as u8, b: hex as u8 }
    }
    /// `[r, g, b]`.
    pub const fn to_array(self) -> [u8; 3] {
        [self.r, self.g, self.b]
    }
    /// `#rrggbb`, as CSS, SVG and LaTeX's xcolor (`HTML` model, without the `#`) write it.
    pub fn hex_string(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.r, self.g, self.b)
    }
}

/// Okabe–Ito vermillion, RAW.
pub const VERMILLION: Rgb = Rgb::from_hex(0xD55E00);
/// Okabe–Ito blue, NN.
pub const BLUE: Rgb = Rgb::from_hex(0x0072B2);
/// Okabe–Ito bluish green, PB.
pub const BLUISH_GREEN: Rgb = Rgb::from_hex(0x009E73);
/// Okabe–Ito black, PGT and ground truth on light backgrounds.
pub const BLACK: Rgb = Rgb::from_hex(0x000000);
/// PGT and ground truth on dark backgrounds: a light grey.
pub const GREY: Rgb = Rgb::from_hex(0xBBBBBB);
/// The rest of the Okabe–Ito palette (orange, sky blue, yellow, reddish purple), for lines that
/// are not one variant, such as the position combinations of two different variants.
pub const EXTRA: [[u8; 3]; 4] = [[0xE6, 0x9F, 0x00], [0x56, 0xB4, 0xE9], [0xF0, 0xE4, 0x42], [0xCC, 0x79, 0xA7]];

/// `[r, g, b]` of `variant` on a dark or a light background.
pub const fn variant_rgb_on(variant: Variant, dark: bool) -> [u8; 3] {
    Palette::for_background(dark).variant(variant).to_array()
}

/// `[r, g, b]` of the ground truth on a dark or a light background (drawn as PGT).
pub const fn ground_truth_rgb(dark: bool) -> [u8; 3] {
    Palette::for_background(dark).gt.to_array()
}

/// One colour per signal variant and one for the ground truth, for a kind of background.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Palette {
    /// RAW.
    pub raw: Rgb,
    /// NN.
    pub nn: Rgb,
    /// PB.
    pub pb: Rgb,
    /// PGT.
    pub pgt: Rgb,
    /// Ground truth (velocity, orientation, trajectory): drawn as PGT.
    pub gt: Rgb,
}

impl Palette {
    /// For light backgrounds (printed figures, light UI themes).
    pub const LIGHT: Palette = Palette { raw: VERMILLION, nn: BLUE, pb: BLUISH_GREEN, pgt: BLACK, gt: BLACK };
    /// For dark backgrounds (dark UI themes, the Rerun viewer).
    pub const DARK: Palette = Palette { raw: VERMILLION, nn: BLUE, pb: BLUISH_GREEN, pgt: GREY, gt: GREY };

    /// The palette for a dark or a light background.
    pub const fn for_background(dark: bool) -> Palette {
        if dark {
            Palette::DARK
        } else {
            Palette::LIGHT
        }
    }

    /// The colour of `variant`.
    pub const fn variant(&self, variant: Variant) -> Rgb {
        match variant {
            Variant::Raw => self.raw,
            Variant::Nn => self.nn,
            Variant::Pb => self.pb,
            Variant::Pgt => self.pgt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn okabe_ito_values() {
        assert_eq!(Palette::LIGHT.variant(Variant::Raw).hex_string(), "#d55e00");
        assert_eq!(Palette::LIGHT.variant(Variant::Nn).to_array(), [0x00, 0x72, 0xB2]);
        assert_eq!(Palette::DARK.variant(Variant::Pb), Rgb { r: 0x00, g: 0x9E, b: 0x73 });
        assert_eq!(Palette::DARK.gt, Palette::DARK.pgt);
        assert_eq!(Palette::for_background(false).pgt, BLACK);
        assert_eq!(variant_rgb_on(Variant::Pgt, true), ground_truth_rgb(true));
        assert_eq!(variant_rgb_on(Variant::Raw, true), [0xD5, 0x5E, 0x00]);
    }
}

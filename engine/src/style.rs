//! The figures' colours, shared by the app's plots and the Rerun recordings so that a variant
//! looks the same everywhere: the colour-blind-safe Okabe–Ito palette, RAW vermillion, NN blue,
//! PB bluish green, PGT black on light backgrounds (light grey on dark ones).
//!
//! One colour per series within a figure:
//! - the ground truth is a *neutral grey, drawn as a wide band under the estimates*, so PGT (a
//!   thin black line, which follows it closely) is never mistaken for it nor hides it;
//! - a position combination takes the *hue of its acceleration variant* (acceleration errors
//!   are what a position error is made of first) and a *shade of that hue for its angular-rate
//!   variant*: the variant's own colour where both are the same variant, then darker, lighter and
//!   palest for the other three in RAW, NN, PB, PGT order ([`Palette::combo`]); the app draws the
//!   mixed ones dashed, so shade and dash tell the same thing twice;
//! - what marks the time cursor (the cursor line, the body axes in 3D) is Okabe–Ito reddish
//!   purple, a colour no series uses.

use crate::base::Variant;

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
/// PGT on dark backgrounds: a light grey.
pub const GREY: Rgb = Rgb::from_hex(0xBBBBBB);
/// Ground truth on light backgrounds: a light grey band under the estimates.
pub const TRUTH_LIGHT: Rgb = Rgb::from_hex(0xC8C8C8);
/// Ground truth on dark backgrounds: a dark grey band under the estimates.
pub const TRUTH_DARK: Rgb = Rgb::from_hex(0x404040);
/// Okabe–Ito reddish purple: the time cursor and what is drawn at it, never a series.
pub const CURSOR: Rgb = Rgb::from_hex(0xCC79A7);
/// The rest of the Okabe–Ito palette (orange, sky blue, yellow, reddish purple), for marks that
/// are not a variant (the bias axes).
pub const EXTRA: [[u8; 3]; 4] = [[0xE6, 0x9F, 0x00], [0x56, 0xB4, 0xE9], [0xF0, 0xE4, 0x42], [0xCC, 0x79, 0xA7]];

/// `[r, g, b]` of `variant` on a dark or a light background.
pub const fn variant_rgb_on(variant: Variant, dark: bool) -> [u8; 3] {
    Palette::for_background(dark).variant(variant).to_array()
}

/// `[r, g, b]` of the ground truth on a dark or a light background.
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
    /// Ground truth (velocity, trajectory): a grey unlike any variant's.
    pub gt: Rgb,
    /// The background the palette is for is dark.
    pub dark: bool,
}

impl Palette {
    /// For light backgrounds (printed figures, light UI themes).
    pub const LIGHT: Palette = Palette { raw: VERMILLION, nn: BLUE, pb: BLUISH_GREEN, pgt: BLACK, gt: TRUTH_LIGHT, dark: false };
    /// For dark backgrounds (dark UI themes, the Rerun viewer).
    pub const DARK: Palette = Palette { raw: VERMILLION, nn: BLUE, pb: BLUISH_GREEN, pgt: GREY, gt: TRUTH_DARK, dark: true };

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

    /// The colour of the position combination of acceleration `acc` and angular rate `gyro`:
    /// the hue of `acc`, shaded for `gyro` (see the module's documentation).
    pub fn combo(&self, acc: Variant, gyro: Variant) -> Rgb {
        let base = self.variant(acc);
        if acc == gyro {
            return base;
        }
        // Shades as a mix towards white (> 0) or black (< 0), for the three other gyro variants
        // in order; chosen so that the 16 colours and the ground truth stay apart on each
        // background (the test below measures it).
        let levels: [f32; 3] = match (self.dark, acc) {
            (false, Variant::Pgt) => [0.3, 0.5, 0.65],
            (false, _) => [-0.5, 0.3, 0.55],
            (true, Variant::Pgt) => [0.65, -0.25, -0.45],
            (true, _) => [-0.45, 0.3, 0.55],
        };
        let rank = Variant::ALL.iter().filter(|&&v| v != acc).position(|&v| v == gyro).unwrap_or(0);
        shade(base, levels[rank])
    }
}

/// `c` mixed with white (`t > 0`) or black (`t < 0`) by `|t|`.
pub fn shade(c: Rgb, t: f32) -> Rgb {
    let (target, t) = if t >= 0.0 { (255.0, t) } else { (0.0, -t) };
    let mix = |x: u8| (f32::from(x) + (target - f32::from(x)) * t).round().clamp(0.0, 255.0) as u8;
    Rgb { r: mix(c.r), g: mix(c.g), b: mix(c.b) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn okabe_ito_values() {
        assert_eq!(Palette::LIGHT.variant(Variant::Raw).hex_string(), "#d55e00");
        assert_eq!(Palette::LIGHT.variant(Variant::Nn).to_array(), [0x00, 0x72, 0xB2]);
        assert_eq!(Palette::DARK.variant(Variant::Pb), Rgb { r: 0x00, g: 0x9E, b: 0x73 });
        assert_ne!(Palette::DARK.gt, Palette::DARK.pgt);
        assert_ne!(Palette::LIGHT.gt, Palette::LIGHT.pgt);
        assert_eq!(Palette::for_background(false).pgt, BLACK);
        assert_eq!(variant_rgb_on(Variant::Pgt, true), GREY.to_array());
        assert_eq!(ground_truth_rgb(false), TRUTH_LIGHT.to_array());
        assert_eq!(variant_rgb_on(Variant::Raw, true), [0xD5, 0x5E, 0x00]);
    }

    /// Distance between two colours, in sRGB units (enough to tell lines apart on screen).
    fn distance(a: Rgb, b: Rgb) -> f32 {
        let d = |x: u8, y: u8| f32::from(x) - f32::from(y);
        (d(a.r, b.r).powi(2) + d(a.g, b.g).powi(2) + d(a.b, b.b).powi(2)).sqrt()
    }

    #[test]
    fn sixteen_combinations_and_the_truth_are_all_different() {
        for palette in [Palette::LIGHT, Palette::DARK] {
            let mut colours: Vec<(String, Rgb)> = vec![("GT".into(), palette.gt), ("cursor".into(), CURSOR)];
            for acc in Variant::ALL {
                for gyro in Variant::ALL {
                    colours.push((format!("{acc:?}/{gyro:?}"), palette.combo(acc, gyro)));
                }
            }
            assert_eq!(palette.combo(Variant::Nn, Variant::Nn), palette.nn, "the diagonal is the variant's own colour");
            for (i, (a, ca)) in colours.iter().enumerate() {
                for (b, cb) in &colours[i + 1..] {
                    assert!(distance(*ca, *cb) >= 30.0, "dark={}: {a} {ca:?} and {b} {cb:?} look alike", palette.dark);
                }
            }
        }
    }
}

//! Figures made by the binary (plotters, SVG and PNG), drawn with the
//! bundled DejaVu Sans (`assets/fonts`, its licence beside it) so that a
//! machine without fonts draws the same text.

use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The bundled font (DejaVu Sans, Bitstream Vera licence).
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family name every figure uses.
pub const FAMILY: &str = "sans-serif";

static FONT_ONCE: Once = Once::new();

/// Register the bundled font with plotters (its font table is process-wide;
/// registering once is all it needs).
pub fn register_font() {
    FONT_ONCE.call_once(|| {
        // The bytes are a valid TrueType file compiled in: this cannot fail
        // at run time unless the asset is replaced by something else.
        if plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_err() {
            panic!("the bundled font assets/fonts/DejaVuSans.ttf is not a TrueType font");
        }
    });
}

/// Output format of a figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics.
    Svg,
    /// Raster (PNG).
    Png,
}

impl Format {
    /// File extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
        }
    }
}

/// `stem` with the format's extension appended (not substituted: a stem
/// such as `rbc-center-s0.481-kb0.1` keeps its dots, so that cases differing
/// after a dot get distinct files).
pub fn path_for(stem: &Path, format: Format) -> PathBuf {
    let mut name = stem.as_os_str().to_os_string();
    name.push(".");
    name.push(format.extension());
    PathBuf::from(name)
}

pub mod common;
pub mod histories;
pub mod regime_map;
pub mod snapshots;

pub use common::{Plot, PlotError, to_png, to_svg, write_plot};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_for_appends_the_extension_to_stems_with_dots() {
        let a = path_for(Path::new("figs/rbc-center-s0.481-kb0.1"), Format::Png);
        let b = path_for(Path::new("figs/rbc-center-s0.481-kb1"), Format::Svg);
        assert_eq!(a, PathBuf::from("figs/rbc-center-s0.481-kb0.1.png"));
        assert_eq!(b, PathBuf::from("figs/rbc-center-s0.481-kb1.svg"));
        assert_eq!(
            path_for(Path::new("histories"), Format::Svg),
            PathBuf::from("histories.svg")
        );
    }
}

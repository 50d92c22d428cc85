//! squeeze-plot: every PNG figure squeeze draws, from plain data (numbers, labels, segments), so
//! that no figure knows a lattice, a membrane or a sweep and every figure shares one palette, one
//! tick format and one font.
//!
//! - [`run`]: a coupled run's `trajectory.png` (x(t), v(t)) and `shape.png` (side view);
//! - [`phase_map`]: a sweep's `phase.png` (outcomes coloured by v_min, the bisected boundary,
//!   a model's boundary) and `vmin.png`;
//! - [`chart`]: curves of the limiting models and their pass/stuck boundaries;
//! - [`style`]: the palette, the colour map and the tick labels.
//!
//! Every figure is drawn into a temporary file and renamed over its target ([`write_png`]): a
//! failure leaves no partial image, and the caller's results never depend on a figure. Text uses
//! the font family "sans-serif", which [`register_fonts`] binds to the bundled DejaVu Sans (no
//! system font library is needed); call it once before drawing.

use std::io;
use std::path::Path;

pub mod chart;
pub mod phase_map;
pub mod run;
pub mod style;

pub use style::COLORS;

/// The font every plot uses, bundled so that no system font library is needed (DejaVu Sans 2.37,
/// DejaVu Fonts licence: assets/DejaVuSans-LICENSE.txt, see THIRD-PARTY.md).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Binds the families "sans-serif", "serif" and "monospace", every style, to the bundled font.
/// Idempotent.
pub fn register_fonts() {
    use plotters::style::{register_font, FontStyle};
    for family in ["sans-serif", "serif", "monospace"] {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The bundled font parses; an error here would be a corrupted build.
            let _ = register_font(family, style, FONT);
        }
    }
}

/// Lets `draw` write the image to a temporary path next to `path`, then renames it over `path`;
/// on failure nothing is left and `path` keeps what it held.
pub fn write_png(path: &Path, draw: impl FnOnce(&Path) -> Result<(), String>) -> io::Result<()> {
    squeeze_limits::fsx::write_atomic_with(path, |tmp| draw(tmp).map_err(io::Error::other))
        .map_err(|e| io::Error::new(e.kind(), format!("plot {}: {e}", path.display())))
}

/// A plotters error as the message [`write_png`] passes on.
pub(crate) fn e<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

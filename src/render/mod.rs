//! SVG drawings for people.
//!
//! - [`scene`]: the scene's faces, edges and vertices with their names,
//!   from an oblique viewpoint, from above and from the front
//!   ([`scene_svg`]).
//! - [`net`]: a built net of contact situations, laid out in layers from
//!   the start ([`net_svg`]), with the layout itself in [`layered`].
//!
//! This module holds what the drawings share: XML escaping, the SVG root
//! element, the text metrics labels are sized with, and box overlap for
//! label placement. The drawings are plain strings; nothing here touches
//! files.

pub mod layered;
pub mod net;
pub mod scene;

use std::fmt::Write;

pub use net::{net_svg, NetSvgError};
pub use scene::scene_svg;

/// Width of one character of the 11 px label and legend font, px (a
/// generous average for digits and letters of sans-serif fonts).
pub(crate) const CHAR_W: f64 = 6.6;
/// Label box height, px.
pub(crate) const LABEL_H: f64 = 13.0;

/// Escapes text for XML.
pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Whether two boxes `[x0, y0, x1, y1]` overlap (touching is no overlap).
pub(crate) fn overlaps(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] < b[2] && a[2] > b[0] && a[1] < b[3] && a[3] > b[1]
}

/// Writes the SVG root element's opening tag for a `width` x `height` px
/// page (user units are px).
pub(crate) fn open_svg(out: &mut String, width: f64, height: f64) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}">"#
    );
}

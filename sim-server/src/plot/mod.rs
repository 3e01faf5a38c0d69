//! A small raster plotting toolkit drawn over [`image::RgbImage`], with its own bitmap font
//! (no system fonts, no plotting crates).
//!
//! - [`canvas`]: pixel-space primitives (anti-aliased lines, discs, polygons, text);
//! - [`figure`]: data→pixel mapping, axes, ticks, labels and legend;
//! - [`charts`]: the top view of a run and a generic line chart;
//! - [`phase_plane`]: Fig. 4 of the paper, the phase plane of the closed loop on a circle.

pub mod canvas;
pub mod charts;
pub mod figure;
pub mod font;
pub mod phase_plane;

pub use canvas::{Canvas, PixelRect, Rgb};
pub use charts::{line_chart_png, top_view_png, Series};
pub use figure::{Figure, Margins, Marker, Swatch};

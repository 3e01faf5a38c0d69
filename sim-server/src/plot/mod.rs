//! The figures of `sim-server run` and `sim-server analyse --plot`, drawn with `plotters` on
//! its bitmap backend, text in an embedded TrueType font.
//!
//! - [`picture`]: supersampled drawing (anti-aliasing), the embedded font, PNG output;
//! - [`frame`]: title and axes; [`legend`]: the legend panel right of a chart;
//! - [`charts`]: the top view of a run and a line chart;
//! - [`phase_plane`]: Fig. 4 of the paper, the phase plane of the closed loop on a circle.

pub mod charts;
pub mod frame;
pub mod legend;
pub mod phase_plane;
pub mod picture;

pub use charts::{line_chart_png, top_view_png, Series};

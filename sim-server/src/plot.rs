//! Temporary stand-in until the plotting module lands: writes nothing.
use std::path::Path;
pub fn top_view_png(_path: &Path, _title: &str, _centre_line: &[(f64, f64)], _closed: bool, _paths: &[(&str, &[(f64, f64)], [u8; 3])]) -> std::io::Result<()> { Ok(()) }
pub fn line_chart_png(_path: &Path, _title: &str, _x: &str, _y: &str, _series: &[(&str, &[(f64, f64)], [u8; 3])]) -> std::io::Result<()> { Ok(()) }

//! Ready-made figures used by the CLI: the top view of a run and a generic line chart.

use super::canvas::Rgb;
use super::figure::{Figure, Swatch, LINE_WIDTH};
use std::io;
use std::path::Path;

/// A named, coloured polyline in data coordinates: `(label, points, colour)`, i.e.
/// `(&str, &[(f64, f64)], [u8; 3])`.
pub type Series<'a> = (&'a str, &'a [(f64, f64)], Rgb);

const CENTRE_LINE_GREY: Rgb = [195, 195, 195];
const WIDTH: u32 = 800;

/// Bounding box of all points, padded by `pad` of its larger side on every edge
/// (non-finite points are ignored; an empty set gives the unit square).
fn padded_bounds<'a>(sets: impl IntoIterator<Item = &'a [(f64, f64)]>, pad: f64) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for &(x, y) in sets.into_iter().flatten().filter(|p| p.0.is_finite() && p.1.is_finite()) {
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let p = pad * (x1 - x0).max(y1 - y0);
    ((x0 - p, x1 + p), (y0 - p, y1 + p))
}

/// Top view of a track and of robot paths: the centre line as a thick light grey line (closed
/// into a loop when `closed`), each path as a coloured line with its legend label, equal
/// aspect, axes in metres, 800 px wide.
pub fn top_view_png(
    path: &Path,
    title: &str,
    centre_line: &[(f64, f64)],
    closed: bool,
    paths: &[Series<'_>],
) -> io::Result<()> {
    let (x, y) = padded_bounds(std::iter::once(centre_line).chain(paths.iter().map(|p| p.1)), 0.06);
    let height = Figure::equal_aspect_height(WIDTH, x, y, 400, 1000);
    let mut fig = Figure::new(WIDTH, height, x, y).equal_aspect().title(title).x_label("x (m)").y_label("y (m)");
    let mut line = centre_line.to_vec();
    if closed && line.len() > 2 {
        line.push(line[0]);
    }
    fig.polyline(&line, 7.0, CENTRE_LINE_GREY);
    fig.legend("centre line", CENTRE_LINE_GREY, Swatch::ThickLine);
    for &(label, points, color) in paths {
        fig.polyline(points, LINE_WIDTH, color);
        fig.legend(label, color, Swatch::Line);
    }
    fig.save_png(path)
}

/// A line chart of one or more series (e.g. lateral error against time), 800 × 500 px.
pub fn line_chart_png(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series]) -> io::Result<()> {
    let (_, y) = padded_bounds(series.iter().map(|s| s.1), 0.0);
    let (x, _) = padded_bounds(series.iter().map(|s| s.1), 0.0);
    let dy = (y.1 - y.0).max(1e-9) * 0.06;
    let mut fig = Figure::new(WIDTH, 500, x, (y.0 - dy, y.1 + dy)).title(title).x_label(x_label).y_label(y_label);
    for &(label, points, color) in series {
        fig.polyline(points, LINE_WIDTH, color);
        fig.legend(label, color, Swatch::Line);
    }
    fig.save_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("sim-server-plot-{}-{name}", std::process::id()))
    }

    #[test]
    fn top_view_is_800_px_wide_and_shows_the_path_colour() {
        let circle: Vec<(f64, f64)> = (0..200).map(|i| (i as f64 * 0.0314).sin_cos()).map(|(s, c)| (c, s)).collect();
        let inner: Vec<(f64, f64)> = circle.iter().map(|&(x, y)| (0.9 * x, 0.9 * y)).collect();
        let file = tmp("top.png");
        top_view_png(&file, "circle r=1", &circle, true, &[("robot", &inner, [200, 30, 30])]).unwrap();
        let img = image::open(&file).unwrap().to_rgb8();
        std::fs::remove_file(&file).ok();
        assert_eq!(img.width(), 800);
        assert!((img.height() as i64 - 800).abs() < 60, "height {}", img.height());
        assert!(img.pixels().any(|p| p.0 == [200, 30, 30]));
        assert!(img.pixels().any(|p| p.0 == CENTRE_LINE_GREY));
    }

    #[test]
    fn line_chart_accepts_a_constant_series() {
        let flat = [(0.0, 0.0), (1.0, 0.0)];
        let file = tmp("flat.png");
        line_chart_png(&file, "flat", "t (s)", "e (m)", &[("e", &flat, [0, 0, 200])]).unwrap();
        let img = image::open(&file).unwrap().to_rgb8();
        std::fs::remove_file(&file).ok();
        assert_eq!((img.width(), img.height()), (800, 500));
        assert!(img.pixels().any(|p| p.0 == [0, 0, 200]));
    }
}

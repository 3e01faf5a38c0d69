//! Ready-made figures used by `sim-server run`: the top view of a run and a line chart.

use super::frame::{draw_axes, equal_aspect_height, Axes, Chart};
use super::legend::{self, entry, ColourBar, Swatch};
use super::picture::{px, rgb, write_png, DrawResult};
use plotters::prelude::*;
use std::io;
use std::path::Path;

/// A named, coloured polyline in data coordinates: `(label, points, [r, g, b])`.
pub type Series<'a> = (&'a str, &'a [(f64, f64)], [u8; 3]);

pub const CENTRE_LINE_GREY: [u8; 3] = [190, 190, 190];
/// The chart's width in output pixels; the legend panel comes on top of it.
const CHART_WIDTH: u32 = 760;

/// Bounding box of all finite points, padded by `pad` of its larger side on every edge (an
/// empty set gives the unit square).
fn padded_bounds<'a>(
    sets: impl IntoIterator<Item = &'a [(f64, f64)]>,
    pad: f64,
) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in sets
        .into_iter()
        .flatten()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
    {
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let p = pad * (x1 - x0).max(y1 - y0);
    ((x0 - p, x1 + p), (y0 - p, y1 + p))
}

fn finite(points: &[(f64, f64)]) -> impl Iterator<Item = (f64, f64)> + Clone + '_ {
    points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
}

/// Top view of a track and of robot paths: the centre line as a thick light grey band (closed
/// into a loop when `closed`), each path as a coloured line, equal aspect, axes in metres, the
/// legend right of the chart.
pub fn top_view_png(
    path: &Path,
    title: &str,
    centre_line: &[(f64, f64)],
    closed: bool,
    paths: &[Series<'_>],
) -> io::Result<()> {
    let legend = paths
        .iter()
        .map(|&(label, _, colour)| entry(label, rgb(colour), Swatch::Line(2)))
        .collect();
    let extent: Vec<&[(f64, f64)]> = paths.iter().map(|p| p.1).collect();
    top_view(
        path,
        title,
        centre_line,
        closed,
        &extent,
        (legend, None),
        |chart| {
            for &(_, points, colour) in paths {
                chart.draw_series(LineSeries::new(
                    finite(points),
                    rgb(colour).stroke_width(px(2)),
                ))?;
            }
            Ok(())
        },
    )
}

/// Blue (low) → red (high) for `t` in [0, 1].
fn ramp(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    [
        (30.0 + 200.0 * t) as u8,
        (60.0 + 80.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8,
        (220.0 - 190.0 * t) as u8,
    ]
}

/// Top view of one path coloured by a value per point (e.g. the speed), from blue at the lowest
/// to red at the highest, with a colour bar titled `value_title` (`speed (m/s)`). A value that
/// never changes has no scale to show: callers write this figure only where it varies.
pub fn top_view_by_value_png(
    path: &Path,
    title: &str,
    centre_line: &[(f64, f64)],
    closed: bool,
    points: &[(f64, f64)],
    values: &[f64],
    value_title: &str,
) -> io::Result<()> {
    let (lo, hi) = value_range(values);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let bar = ColourBar {
        title: value_title,
        lo,
        hi,
        colour: ramp,
    };
    top_view(
        path,
        title,
        centre_line,
        closed,
        &[points],
        (Vec::new(), Some(&bar)),
        |chart| {
            for (seg, v) in points.windows(2).zip(values) {
                if seg.iter().all(|p| p.0.is_finite() && p.1.is_finite()) && v.is_finite() {
                    chart.draw_series(LineSeries::new(
                        seg.iter().copied(),
                        rgb(ramp((v - lo) / span)).stroke_width(px(3)),
                    ))?;
                }
            }
            Ok(())
        },
    )
}

/// The lowest and highest finite value (infinite bounds when there is none).
pub fn value_range(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

/// The one top-view drawer: equal-aspect axes in metres fitted to the centre line and `extent`,
/// the centre line as a thick light grey band (closed into a loop when `closed`), the legend (the
/// centre line, then `legend`, then `bar`) right of the chart; `draw_paths` draws what goes on top.
fn top_view(
    path: &Path,
    title: &str,
    centre_line: &[(f64, f64)],
    closed: bool,
    extent: &[&[(f64, f64)]],
    (legend, bar): (Vec<legend::Entry>, Option<&ColourBar<'_>>),
    draw_paths: impl FnOnce(&mut Chart<'_>) -> DrawResult,
) -> io::Result<()> {
    let (x, y) = padded_bounds(
        std::iter::once(centre_line).chain(extent.iter().copied()),
        0.04,
    );
    let mut entries = vec![entry("centre line", rgb(CENTRE_LINE_GREY), Swatch::Line(6))];
    entries.extend(legend);
    let height = equal_aspect_height(CHART_WIDTH, x, y, (420, 1000));
    write_png(path, (CHART_WIDTH + 220, height), |root| {
        root.fill(&WHITE)?;
        let area = legend::split_off(root, &entries, bar)?;
        let mut chart = draw_axes(
            &area,
            &Axes {
                title,
                x_label: "x (m)",
                y_label: "y (m)",
                x,
                y,
                equal_aspect: true,
            },
        )?;
        let mut line: Vec<(f64, f64)> = finite(centre_line).collect();
        if closed && line.len() > 2 {
            line.extend([line[0], line[1]]); // one point past the start: no notch at the seam
        }
        chart.draw_series(LineSeries::new(
            line,
            rgb(CENTRE_LINE_GREY).stroke_width(px(7)),
        ))?;
        draw_paths(&mut chart)
    })
}

/// A line chart of one or more series against a shared x (e.g. lateral error against time),
/// with a legend panel when there is more than one series.
pub fn line_chart_png(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> io::Result<()> {
    let (x, y) = padded_bounds(series.iter().map(|s| s.1), 0.0);
    let dy = (y.1 - y.0).max(1e-9) * 0.06;
    let entries: Vec<_> = if series.len() > 1 {
        series
            .iter()
            .map(|&(label, _, colour)| entry(label, rgb(colour), Swatch::Line(2)))
            .collect()
    } else {
        Vec::new()
    };
    write_png(path, (CHART_WIDTH + 40, 500), |root| {
        root.fill(&WHITE)?;
        let area = legend::split_off(root, &entries, None)?;
        let axes = Axes {
            title,
            x_label,
            y_label,
            x,
            y: (y.0 - dy, y.1 + dy),
            equal_aspect: false,
        };
        let mut chart = draw_axes(&area, &axes)?;
        for &(_, points, colour) in series {
            chart.draw_series(LineSeries::new(
                finite(points),
                rgb(colour).stroke_width(px(2)),
            ))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::super::picture::test_support::{colour_count, near_count, tmp_png};
    use super::*;

    #[test]
    fn top_view_is_written_with_the_track_and_the_path_in_their_colours() {
        let circle: Vec<(f64, f64)> = (0..200)
            .map(|i| (i as f64 * 0.0314).sin_cos())
            .map(|(s, c)| (c, s))
            .collect();
        let inner: Vec<(f64, f64)> = circle.iter().map(|&(x, y)| (0.9 * x, 0.9 * y)).collect();
        let img = tmp_png("top", |file| {
            top_view_png(
                file,
                "circle r = 1 m",
                &circle,
                true,
                &[("robot", &inner, [200, 30, 30])],
            )
        });
        assert_eq!(img.width(), CHART_WIDTH + 220);
        assert!(
            (img.height() as i64 - 800).abs() < 120,
            "height {}",
            img.height()
        );
        // The chart is the left part; the path and the band are drawn in it, in their colours.
        let chart = image::imageops::crop_imm(&img, 0, 0, CHART_WIDTH, img.height()).to_image();
        assert!(
            near_count(&chart, [200, 30, 30], 40) > 1000,
            "the robot's path is missing"
        );
        assert!(
            near_count(&chart, CENTRE_LINE_GREY, 12) > 3000,
            "the centre line is missing"
        );
        assert!(
            colour_count(&img) > 60,
            "too few colours: no anti-aliasing or no text"
        );
    }

    #[test]
    fn line_chart_accepts_a_constant_series_and_draws_it() {
        let flat = [(0.0, 0.0), (1.0, 0.0)];
        let img = tmp_png("flat", |file| {
            line_chart_png(file, "flat", "t (s)", "e (m)", &[("e", &flat, [0, 0, 200])])
        });
        assert_eq!((img.width(), img.height()), (CHART_WIDTH + 40, 500));
        assert!(
            near_count(&img, [0, 0, 200], 40) > 500,
            "the series is missing"
        );
    }
}

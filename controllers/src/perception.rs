//! The image processing of section 7 and the geometry that turns a pixel into Z.

use nalgebra::{Matrix3, Vector3};
/// Where Z comes from (defined in the protocol: the configuration names it for the reference law).
pub use protocol::Perception;
use protocol::{CameraModel, ConfigError, Scanline};

/// How the horizon is given: as a ground distance ahead of P or as an image row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Horizon {
    Metres(f64),
    Row(u32),
}

/// One image row used for measuring, with its ground line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonRow {
    pub row: u32,
    pub scanline: Scanline,
}

impl HorizonRow {
    /// Resolves a horizon to the nearest image row; errors name the field and the allowed range.
    pub fn resolve(camera: &CameraModel, horizon: Horizon) -> Result<HorizonRow, ConfigError> {
        let row = match horizon {
            Horizon::Metres(m) => camera.horizon_row(m)?,
            Horizon::Row(r) => {
                camera.check_row(r)?;
                r
            }
        };
        let scanline = camera
            .scanline(row as f64 + 0.5, f64::INFINITY)
            .ok_or_else(|| ConfigError::new("horizon_row", format!("row {row} sees the sky")))?;
        Ok(HorizonRow { row, scanline })
    }

    /// Effective horizon distance H (m): what the row's centre sees.
    pub fn distance_m(&self) -> f64 {
        self.scanline.x
    }

    /// The paper's measurement on this row: the middle of the first and the last pixel at or above
    /// `threshold`, converted to the lateral ground offset Z (m, left positive). None: no bright pixel.
    pub fn measure(&self, frame: &[u8], width: usize, threshold: u8) -> Option<f64> {
        let start = self.row as usize * width;
        let pixels = &frame[start..start + width];
        let first = pixels.iter().position(|&p| p >= threshold)?;
        let last = pixels.iter().rposition(|&p| p >= threshold)?;
        let u = (first + last + 1) as f64 / 2.0; // middle of the pixel centres first + ½ and last + ½
        Some(self.scanline.lateral_at(u))
    }
}

/// The lost-line rule of the laws: use the last Z measured while the line is out of sight
/// (0 before the first sighting).
#[derive(Clone, Copy, Debug, Default, PartialEq, bincode::Encode, bincode::Decode)]
pub struct HeldMeasurement {
    last: f64,
    current: Option<f64>,
}

impl HeldMeasurement {
    /// Records this frame's measurement and returns the Z to act on.
    #[inline]
    pub fn update(&mut self, z: Option<f64>) -> f64 {
        self.current = z;
        if let Some(z) = z {
            self.last = z;
        }
        self.last
    }

    /// This frame's measurement (None: the line was not seen).
    pub fn current(&self) -> Option<f64> {
        self.current
    }
}

/// Signed curvature of the line through target points (x ahead, y left) on the ground: an
/// algebraic least-squares circle fit x² + y² + D·x + E·y + F = 0 (exact for points on a circle,
/// unlike a parabola), positive when the centre lies to the left. Collinear points give 0;
/// fewer than three points give None.
pub fn fit_curvature(points: &[(f64, f64)]) -> Option<f64> {
    let (_, cy, r) = fit_circle(points)?;
    if !r.is_finite() {
        return Some(0.0);
    }
    // The line runs along +x: the centre's side of the points' centroid gives the sign.
    let my = points.iter().map(|p| p.1).sum::<f64>() / points.len() as f64;
    Some((cy - my).signum() / r)
}

/// The algebraic least-squares circle through `points`: centre and radius, the radius infinite
/// (centre meaningless) for collinear points; None for fewer than three points.
pub fn fit_circle(points: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    // The normal equations of the fit, in coordinates centred on the centroid.
    let mut normal = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::<f64>::zeros();
    for &(x, y) in points {
        let (dx, dy) = (x - mx, y - my);
        let row = Vector3::new(dx, dy, 1.0);
        normal += row * row.transpose();
        rhs += row * -(dx * dx + dy * dy);
    }
    let lu = normal.lu();
    // Collinear points make the system singular: a straight line (infinite radius).
    if lu.u().diagonal().amin() < 1e-15 {
        return Some((mx, my, f64::INFINITY));
    }
    let Some(sol) = lu.solve(&rhs) else {
        return Some((mx, my, f64::INFINITY));
    };
    let (d, e, f) = (sol.x, sol.y, sol.z);
    let r2 = d * d / 4.0 + e * e / 4.0 - f;
    if r2.is_nan() || r2 <= 0.0 || !r2.is_finite() {
        return Some((mx, my, f64::INFINITY));
    }
    Some((mx - d / 2.0, my - e / 2.0, r2.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measure_takes_the_middle_of_the_first_and_last_bright_pixel() {
        let cam = CameraModel::default();
        let row = HorizonRow::resolve(&cam, Horizon::Row(120)).unwrap();
        let mut frame = vec![0u8; 320 * 240];
        frame[120 * 320 + 100..120 * 320 + 104].fill(200); // pixels 100..=103: middle at u = 102
        let z = row.measure(&frame, 320, 128).unwrap();
        assert!((z - row.scanline.lateral_at(102.0)).abs() < 1e-15);
        assert!(z > 0.0, "left of centre is positive");
        frame.fill(0);
        assert_eq!(row.measure(&frame, 320, 128), None);
    }

    #[test]
    fn curvature_fit_recovers_a_circle() {
        let r: f64 = 0.8;
        // A left-turning circle tangent to the x axis at x = -0.1 (centre at (-0.1, r)).
        let pts: Vec<(f64, f64)> = (0..6)
            .map(|i| {
                let x = 0.2 + 0.07 * i as f64;
                let dx = x + 0.1;
                (x, r - (r * r - dx * dx).sqrt())
            })
            .collect();
        let k = fit_curvature(&pts).unwrap();
        assert!((k - 1.0 / r).abs() < 1e-9, "fitted {k}, true {}", 1.0 / r);
        let mirrored: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (x, -y)).collect();
        assert!(
            (fit_curvature(&mirrored).unwrap() + 1.0 / r).abs() < 1e-9,
            "a right turn is negative"
        );
        let straight: Vec<(f64, f64)> = (0..5).map(|i| (0.2 + 0.1 * i as f64, 0.03)).collect();
        assert_eq!(fit_curvature(&straight), Some(0.0));
        assert_eq!(fit_curvature(&pts[..2]), None);
    }

    #[test]
    fn horizon_out_of_range_names_the_field() {
        let cam = CameraModel::default();
        assert_eq!(
            HorizonRow::resolve(&cam, Horizon::Row(300))
                .unwrap_err()
                .field,
            "horizon_row"
        );
        assert_eq!(
            HorizonRow::resolve(&cam, Horizon::Metres(2.0))
                .unwrap_err()
                .field,
            "horizon_m"
        );
    }
}

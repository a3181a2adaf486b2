//! Intrinsics and lens distortion: OpenCV's five-coefficient model (k1, k2, p1, p2, k3) and
//! OpenCV calibration files (YAML or JSON with `camera_matrix` and `distortion_coefficients`).
//!
//! Distortion acts on normalized camera coordinates (x, y) = ((u − cx)/fx, (v − cy)/fy), so the
//! half-pixel shift between OpenCV's pixel centers (integers) and umbra's (i + 0.5) only moves
//! cx and cy: a calibration file's cx, cy get + 0.5 when read (docs/conventions.md), and the coefficients
//! are used as they are.

use std::path::Path;

use glam::{DMat3, DVec2};

use crate::base::mat3_from_rows;
use crate::{Error, Result};

/// OpenCV's radial–tangential model: k1, k2, p1, p2, k3.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

impl Distortion {
    /// From OpenCV's coefficient list: 4 or 5 values, or more (8, 12, 14) when the ones past
    /// k3 are zero. `None` with the reason otherwise.
    pub fn from_coefficients(c: &[f64]) -> std::result::Result<Distortion, String> {
        if c.iter().any(|v| !v.is_finite()) {
            return Err("coefficients must be finite".into());
        }
        match c.len() {
            4 | 5 => {}
            n if n > 5 && c[5..].iter().all(|v| *v == 0.0) => {}
            n if n > 5 => {
                return Err(format!(
                    "{n} coefficients with non-zero values past k3: only k1, k2, p1, p2, k3 are supported"
                ))
            }
            n => return Err(format!("must be [k1, k2, p1, p2] or [k1, k2, p1, p2, k3], not {n} values")),
        }
        Ok(Distortion { k1: c[0], k2: c[1], p1: c[2], p2: c[3], k3: c.get(4).copied().unwrap_or(0.0) })
    }

    pub fn coefficients(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// True when every coefficient is zero (such a declaration is ignored).
    pub fn is_zero(&self) -> bool {
        self.coefficients().iter().all(|v| *v == 0.0)
    }

    /// Distorts normalized coordinates (OpenCV's `projectPoints` model).
    pub fn distort_normalized(&self, p: DVec2) -> DVec2 {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        DVec2::new(
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// Inverts `distort_normalized` by Newton's method (analytic 2 × 2 Jacobian), starting from
    /// the distorted point; converges to 1e-14 in a few steps for lenses in calibration range.
    pub fn undistort_normalized(&self, d: DVec2) -> DVec2 {
        let mut p = d;
        for _ in 0..50 {
            let f = self.distort_normalized(p) - d;
            if f.length() < 1e-15 {
                break;
            }
            let (x, y) = (p.x, p.y);
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
            // d radial / d r2
            let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
            let j00 = radial + 2.0 * x * x * dr + 2.0 * self.p1 * y + 6.0 * self.p2 * x;
            let j01 = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let j10 = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let j11 = radial + 2.0 * y * y * dr + 6.0 * self.p1 * y + 2.0 * self.p2 * x;
            let det = j00 * j11 - j01 * j10;
            if det.abs() < 1e-300 {
                break;
            }
            let step = DVec2::new((j11 * f.x - j01 * f.y) / det, (-j10 * f.x + j00 * f.y) / det);
            p -= step;
            if !p.is_finite() {
                return d;
            }
        }
        p
    }

    /// Distorted pixel of an undistorted (pinhole) pixel, both in umbra's convention.
    pub fn distort_pixel(&self, k: &DMat3, u: DVec2) -> DVec2 {
        let (fx, fy, cx, cy) = (k.x_axis.x, k.y_axis.y, k.z_axis.x, k.z_axis.y);
        let s = k.y_axis.x; // skew, normally 0
        let ny = (u.y - cy) / fy;
        let nx = (u.x - cx - s * ny) / fx;
        let d = self.distort_normalized(DVec2::new(nx, ny));
        DVec2::new(fx * d.x + s * d.y + cx, fy * d.y + cy)
    }

    /// Undistorted (pinhole) pixel of a distorted pixel, both in umbra's convention.
    pub fn undistort_pixel(&self, k: &DMat3, d: DVec2) -> DVec2 {
        let (fx, fy, cx, cy) = (k.x_axis.x, k.y_axis.y, k.z_axis.x, k.z_axis.y);
        let s = k.y_axis.x;
        let ny = (d.y - cy) / fy;
        let nx = (d.x - cx - s * ny) / fx;
        let p = self.undistort_normalized(DVec2::new(nx, ny));
        DVec2::new(fx * p.x + s * p.y + cx, fy * p.y + cy)
    }
}

/// The mask resampled into the undistorted (pinhole) image, so the scorer and the
/// back-projection of B, which assume a pinhole camera, stay exact: each pixel center of the
/// result is distorted into the mask as seen and takes the value of the pixel it falls in
/// (nearest; outside the mask: `outside`, the no-shadow value). `camera` is the scene's full-frame camera and
/// `region` the mask's `mask_region` (pixel centers map linearly, as in `Camera::cropped`).
pub fn undistort_mask(
    gray: &image::GrayImage,
    camera: &crate::scene::camera::Camera,
    region: Option<[f64; 4]>,
    distortion: &Distortion,
    outside: u8,
) -> image::GrayImage {
    let (w, h) = gray.dimensions();
    let [x0, y0, rw, rh] = region.unwrap_or([0.0, 0.0, f64::from(camera.width), f64::from(camera.height)]);
    let (sx, sy) = (f64::from(w) / rw, f64::from(h) / rh);
    image::GrayImage::from_fn(w, h, |i, j| {
        let frame = DVec2::new(x0 + (f64::from(i) + 0.5) / sx, y0 + (f64::from(j) + 0.5) / sy);
        let seen = distortion.distort_pixel(&camera.k, frame);
        let (mx, my) = (((seen.x - x0) * sx).floor(), ((seen.y - y0) * sy).floor());
        if mx >= 0.0 && my >= 0.0 && mx < f64::from(w) && my < f64::from(h) {
            *gray.get_pixel(mx as u32, my as u32)
        } else {
            image::Luma([outside])
        }
    })
}

/// What an OpenCV calibration file holds, in umbra's pixel convention.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// K with cx, cy moved by + 0.5 (OpenCV → umbra pixel centers).
    pub k: DMat3,
    /// `None` when the file has no coefficients or all are zero.
    pub distortion: Option<Distortion>,
    /// `image_width`, `image_height` when the file gives them.
    pub image_size: Option<[u32; 2]>,
}

/// Reads an OpenCV calibration file: JSON (`.json`) or OpenCV's YAML (`%YAML:1.0`, matrices as
/// `!!opencv-matrix` with `rows`, `cols`, `data`). Keys: `camera_matrix` (or `cameraMatrix`,
/// `K`), `distortion_coefficients` (or `dist_coeffs`, `distCoeffs`, `distortion`), optional
/// `image_width`, `image_height`. Errors name the file and the key.
pub fn read_calibration(path: &Path) -> Result<Calibration> {
    let text = std::fs::read_to_string(path).map_err(|error| Error::Read { path: path.to_path_buf(), error })?;
    let is_json =
        path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) || text.trim_start().starts_with('{');
    let (k, dist, w, h) = if is_json { parse_json(&text, path)? } else { parse_yaml(&text, path)? };
    let err = |field: &str, message: String| Error::input(path, field, message);
    if k.len() != 9 || k.iter().any(|v| !v.is_finite()) {
        return Err(err("camera_matrix", format!("must hold 9 finite numbers, not {}", k.len())));
    }
    let mut rows = [[k[0], k[1], k[2]], [k[3], k[4], k[5]], [k[6], k[7], k[8]]];
    if !(rows[0][0] > 0.0 && rows[1][1] > 0.0) || rows[1][0] != 0.0 || rows[2] != [0.0, 0.0, 1.0] {
        return Err(err("camera_matrix", "must be [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0".into()));
    }
    rows[0][2] += 0.5;
    rows[1][2] += 0.5;
    let distortion = match dist {
        Some(c) => {
            let d = Distortion::from_coefficients(&c).map_err(|m| err("distortion_coefficients", m))?;
            (!d.is_zero()).then_some(d)
        }
        None => None,
    };
    let image_size = match (w, h) {
        (Some(w), Some(h)) if w >= 1.0 && h >= 1.0 && w.fract() == 0.0 && h.fract() == 0.0 => {
            Some([w as u32, h as u32])
        }
        (None, None) => None,
        _ => return Err(err("image_width", "image_width and image_height must both be positive integers".into())),
    };
    Ok(Calibration { k: mat3_from_rows(rows), distortion, image_size })
}

const K_KEYS: &[&str] = &["camera_matrix", "cameraMatrix", "K"];
const D_KEYS: &[&str] = &["distortion_coefficients", "dist_coeffs", "distCoeffs", "distortion"];

type Parsed = (Vec<f64>, Option<Vec<f64>>, Option<f64>, Option<f64>);

fn parse_json(text: &str, path: &Path) -> Result<Parsed> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| Error::input(path, "calibration", format!("not valid JSON: {e}")))?;
    // A matrix is a flat or nested array, or OpenCV's {"rows", "cols", "data"} object.
    fn numbers(v: &serde_json::Value) -> Option<Vec<f64>> {
        match v {
            serde_json::Value::Array(a) => {
                let mut out = Vec::new();
                for x in a {
                    match x {
                        serde_json::Value::Number(n) => out.push(n.as_f64()?),
                        other => out.extend(numbers(other)?),
                    }
                }
                Some(out)
            }
            serde_json::Value::Object(o) => o.get("data").and_then(numbers),
            _ => None,
        }
    }
    let find = |keys: &[&str]| keys.iter().find_map(|k| v.get(*k));
    let k = find(K_KEYS).ok_or_else(|| Error::input(path, "camera_matrix", "missing")).and_then(|m| {
        numbers(m).ok_or_else(|| Error::input(path, "camera_matrix", "must be a 3 × 3 matrix of numbers"))
    })?;
    let d = match find(D_KEYS) {
        Some(m) => {
            Some(numbers(m).ok_or_else(|| Error::input(path, "distortion_coefficients", "must be a list of numbers"))?)
        }
        None => None,
    };
    let num = |key: &str| v.get(key).and_then(|x| x.as_f64());
    Ok((k, d, num("image_width"), num("image_height")))
}

/// OpenCV's FileStorage YAML, read just far enough: top-level `key: value` scalars and
/// `key: !!opencv-matrix` blocks whose `data: [ … ]` may span lines.
fn parse_yaml(text: &str, path: &Path) -> Result<Parsed> {
    let lines: Vec<&str> = text.lines().collect();
    let top_key = |line: &str| -> Option<(String, String)> {
        if line.starts_with(char::is_whitespace)
            || line.starts_with('%')
            || line.starts_with('#')
            || line.starts_with("---")
        {
            return None;
        }
        let (key, rest) = line.split_once(':')?;
        Some((key.trim().trim_matches('"').to_string(), rest.trim().to_string()))
    };
    let block = |keys: &[&str]| -> Option<std::result::Result<Vec<f64>, String>> {
        let start = lines.iter().position(|l| top_key(l).is_some_and(|(k, _)| keys.contains(&k.as_str())))?;
        let (_, inline) = top_key(lines[start])?;
        // Either an inline list (`key: [ ... ]`) or a block with `data: [ ... ]`.
        let mut collected = String::new();
        if inline.starts_with('[') {
            collected.push_str(&inline);
            let mut i = start + 1;
            while !collected.contains(']') && i < lines.len() {
                collected.push_str(lines[i]);
                i += 1;
            }
        } else {
            let mut i = start + 1;
            while i < lines.len() && top_key(lines[i]).is_none() {
                if let Some(pos) = lines[i].find("data:") {
                    collected.push_str(&lines[i][pos + 5..]);
                    let mut j = i + 1;
                    while !collected.contains(']') && j < lines.len() {
                        collected.push_str(lines[j]);
                        j += 1;
                    }
                    break;
                }
                i += 1;
            }
        }
        let inner = collected.trim().trim_start_matches('[');
        let Some(end) = inner.find(']') else { return Some(Err("no `data: [ ... ]` list".into())) };
        Some(
            inner[..end]
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(|s| s.parse::<f64>().map_err(|_| format!("{s:?} is not a number")))
                .collect(),
        )
    };
    let k = match block(K_KEYS) {
        Some(r) => r.map_err(|m| Error::input(path, "camera_matrix", m))?,
        None => return Err(Error::input(path, "camera_matrix", "missing")),
    };
    let d = block(D_KEYS).transpose().map_err(|m| Error::input(path, "distortion_coefficients", m))?;
    let scalar = |key: &str| -> Option<f64> {
        lines.iter().find_map(|l| top_key(l).filter(|(k, _)| k == key).and_then(|(_, v)| v.parse().ok()))
    };
    Ok((k, d, scalar("image_width"), scalar("image_height")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undistort_inverts_distort() {
        let d = Distortion { k1: -0.28, k2: 0.09, p1: 0.001, p2: -0.0007, k3: -0.01 };
        for (x, y) in [(0.0, 0.0), (0.3, -0.2), (-0.5, 0.4), (0.6, 0.45)] {
            let p = DVec2::new(x, y);
            let back = d.undistort_normalized(d.distort_normalized(p));
            assert!((back - p).length() < 1e-12, "{p:?} -> {back:?}");
        }
    }

    #[test]
    fn reads_opencv_yaml_and_json() {
        let dir = tempfile::tempdir().unwrap();
        let yaml = dir.path().join("cam.yaml");
        std::fs::write(
            &yaml,
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 5.2e+02, 0., 3.195e+02, 0.,\n       5.2e+02, 2.395e+02, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.1, 0.01, 0., 0., 0. ]\n",
        )
        .unwrap();
        let c = read_calibration(&yaml).unwrap();
        assert_eq!(c.image_size, Some([640, 480]));
        assert!((c.k.z_axis.x - 320.0).abs() < 1e-12 && (c.k.z_axis.y - 240.0).abs() < 1e-12);
        assert_eq!(c.distortion.unwrap().k1, -0.1);
        let json = dir.path().join("cam.json");
        std::fs::write(
            &json,
            r#"{"camera_matrix": {"rows": 3, "cols": 3, "data": [500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]},
                "distortion_coefficients": [0, 0, 0, 0, 0]}"#,
        )
        .unwrap();
        let c = read_calibration(&json).unwrap();
        assert!(c.distortion.is_none());
        assert!((c.k.z_axis.x - 320.0).abs() < 1e-12);
    }
}

//! Sub-pixel corners: lines fitted to the four edges of the marker's outer square, intersected.
//!
//! Each edge is sampled along its middle (15 %–85 % of its length) by intensity profiles across
//! it, each a window of ±0.6 cell (the black border is one cell wide and the white margin at
//! least one, so a window sees only the border and the paper). On a profile s ∈ [−a, a] (s grows
//! outward) with the inside level I_in and the outside level I_out, the edge sits at
//!
//!   e = a − ∫ (I(s) − I_in) / (I_out − I_in) ds,
//!
//! the position of the step with the same area. A symmetric blur and the pixels' own area
//! sampling move area from one side of the edge to the other without changing it, and the
//! integral of bilinearly interpolated pixel values equals the sum of the pixels, so e is
//! unbiased for blurred, area-sampled edges, and noise averages out over the profiles. Levels are
//! the medians of the profiles' ends over the whole edge. A total-least-squares line through the
//! edge points (one pass of outlier rejection) gives each side; adjacent sides meet at the
//! corners. Two rounds: the second samples along the first round's lines.
//!
//! The values must be proportional to light: an edge's area is preserved by blur in linear
//! light only. On gamma-encoded values the bright side weighs more, every edge moves outward
//! and the marker looks larger (nearer) than it is, by about 0.1 px per edge for a typical blur.
//! [`GrayF::from_image`] decodes the frame's transfer function first.
//!
//! Each line's uncertainty comes from the scatter of its points: the offset's standard error
//! is the RMS residual over √N_eff and the angle's over √Σt² (t: the point's position along
//! the line), N_eff counting the points about one pixel apart (neighbouring profiles share
//! pixels through the bilinear samples, so their errors are correlated).

use glam::{DMat3, DVec2, DVec3};
use rayon::prelude::*;

use super::solve::homography;
use crate::base::images::{LinearImage, Transfer};

/// A gray image as f32 values, pixel (i, j) centered at (i + 0.5, j + 0.5).
pub struct GrayF {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl GrayF {
    pub fn from_luma(img: &image::GrayImage) -> GrayF {
        GrayF {
            width: img.width() as usize,
            height: img.height() as usize,
            data: img.as_raw().iter().map(|&v| f32::from(v)).collect(),
        }
    }

    /// The frame's luminance in linear light, scaled to 0–255: each channel decoded with
    /// `transfer`, then weighted as Rec. 709 / sRGB luminance.
    pub fn from_image(img: &image::DynamicImage, transfer: Transfer) -> GrayF {
        GrayF::from_linear(&LinearImage::from_image(img, transfer))
    }

    /// The luminance of a frame already in linear light, scaled to 0–255 (as [`GrayF::from_image`]).
    pub fn from_linear(linear: &LinearImage) -> GrayF {
        let data = linear.pixels.iter().map(|p| 255.0 * (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])).collect();
        GrayF { width: linear.width as usize, height: linear.height as usize, data }
    }

    /// Bilinear value at continuous coordinates (umbra's pixel-center convention); `None`
    /// outside the span of pixel centers.
    pub fn sample(&self, p: DVec2) -> Option<f64> {
        let (x, y) = (p.x - 0.5, p.y - 0.5);
        if !(x >= 0.0 && y >= 0.0 && x <= (self.width - 1) as f64 && y <= (self.height - 1) as f64) {
            return None;
        }
        Some(self.sample_inside(p))
    }

    /// [`GrayF::sample`] at a point known to lie within the span of pixel centers (a point
    /// between two points `sample` accepted): the same value, without the test.
    #[inline]
    fn sample_inside(&self, p: DVec2) -> f64 {
        let (x, y) = (p.x - 0.5, p.y - 0.5);
        // x, y ≥ 0 here, where truncation is the floor (and needs no call).
        let (x0, y0) =
            ((x as usize).min(self.width.saturating_sub(2)), (y as usize).min(self.height.saturating_sub(2)));
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let at = |i: usize, j: usize| f64::from(self.data[j * self.width + i]);
        let x1 = (x0 + 1).min(self.width - 1);
        let y1 = (y0 + 1).min(self.height - 1);
        at(x0, y0) * (1.0 - fx) * (1.0 - fy)
            + at(x1, y0) * fx * (1.0 - fy)
            + at(x0, y1) * (1.0 - fx) * fy
            + at(x1, y1) * fx * fy
    }
}

/// One fitted edge line and its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeLine {
    /// The centroid of the edge points.
    pub point: DVec2,
    /// Unit direction.
    pub direction: DVec2,
    /// Standard error of the line's offset along its normal at `point`, pixels.
    pub offset_sigma_px: f64,
    /// Standard error of its angle about `point`, radians.
    pub angle_sigma: f64,
}

impl EdgeLine {
    /// The line moved `offset` px along its normal and turned `angle` radians about its point.
    pub fn moved(&self, offset: f64, angle: f64) -> EdgeLine {
        let (s, c) = angle.sin_cos();
        let d = self.direction;
        EdgeLine {
            point: self.point + d.perp() * offset,
            direction: DVec2::new(c * d.x - s * d.y, s * d.x + c * d.y),
            ..*self
        }
    }
}

/// The corners where adjacent lines meet: corner i joins line i−1 (into it) and line i (out
/// of it). `None` when two adjacent lines are parallel.
pub fn corners_of(lines: &[EdgeLine; 4]) -> Option<[DVec2; 4]> {
    let mut out = [DVec2::ZERO; 4];
    for (i, c) in out.iter_mut().enumerate() {
        let (a, b) = (lines[(i + 3) % 4], lines[i]);
        let den = a.direction.perp_dot(b.direction);
        if den.abs() < 1e-9 {
            return None;
        }
        let s = (b.point - a.point).perp_dot(b.direction) / den;
        *c = a.point + a.direction * s;
    }
    Some(out)
}

/// The refined corners and what the fit saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    pub corners: [DVec2; 4],
    /// The four edge lines, edge i running from corner i to corner i + 1.
    pub lines: [EdgeLine; 4],
    /// RMS distance of the edge points to their lines, pixels, over all four edges.
    pub edge_rms_px: f64,
    /// Edge points used, all four edges.
    pub points: usize,
}

/// Refines the corners (marker-frame order: (−, −), (+, −), (+, +), (−, +)) of a square whose
/// border is `cells` cells wide per side and one cell thick. `None` when an edge cannot be
/// measured (out of the image, too small, no contrast).
pub fn refine_corners(img: &GrayF, corners: [DVec2; 4], cells: usize) -> Option<Refined> {
    let mut current = corners;
    let mut result = None;
    for _round in 0..3 {
        let r = refine_once(img, current, cells)?;
        let moved = r.corners.iter().zip(&current).map(|(a, b)| a.distance(*b)).fold(0.0, f64::max);
        current = r.corners;
        result = Some(r);
        // A round that moves no corner by a hundredth of a pixel leaves the next one nothing
        // to do (the corners' own uncertainty is several times that on a sharp frame).
        if moved < 0.01 {
            break;
        }
    }
    result
}

fn refine_once(img: &GrayF, corners: [DVec2; 4], cells: usize) -> Option<Refined> {
    // Unit square (0,0), (1,0), (1,1), (0,1) in the corners' order → image.
    let unit = [DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), DVec2::new(0.0, 1.0)];
    let h = homography(&unit, &corners)?;
    let map = |m: &DMat3, q: DVec2| -> DVec2 {
        let v = *m * DVec3::new(q.x, q.y, 1.0);
        DVec2::new(v.x / v.z, v.y / v.z)
    };
    let cell = 1.0 / cells as f64;
    let center = super::detect::centre(&corners);
    // The four edges are measured independently (in parallel: the profiles' samples are most
    // of the time a tracked marker costs); each gives its line and its squared residuals.
    let edge = |e: usize| -> Option<(EdgeLine, f64, usize)> {
        let (qa, qb) = (unit[e], unit[(e + 1) % 4]);
        let (pa, pb) = (corners[e], corners[(e + 1) % 4]);
        let dir = (pb - pa).normalize_or_zero();
        if dir == DVec2::ZERO {
            return None;
        }
        let mut normal = dir.perp();
        if normal.dot((pa + pb) * 0.5 - center) < 0.0 {
            normal = -normal; // outward
        }
        let q_out = {
            let m = (qa + qb) * 0.5;
            let c = DVec2::splat(0.5);
            (m - c).normalize()
        };
        let length = pa.distance(pb);
        // One profile per pixel along the middle 70 % of the edge: profiles closer than a pixel
        // share pixels and add little (the line's σ below counts them a pixel apart anyway),
        // and at half a pixel apart they were most of a tracked marker's time.
        let n_samples = (length * 0.7).ceil().max(6.0) as usize;
        let mut profiles: Vec<(DVec2, f64, Vec<f64>)> = Vec::with_capacity(n_samples);
        for k in 0..n_samples {
            let s = 0.15 + 0.7 * (k as f64 + 0.5) / n_samples as f64;
            let q = qa + (qb - qa) * s;
            // The profile's foot (on the current line: a homography keeps lines straight) and
            // its half-width from the local cell size.
            let p = map(&h, q);
            let out = (map(&h, q + q_out * 0.6 * cell) - map(&h, q)).dot(normal);
            let inn = (map(&h, q) - map(&h, q - q_out * 0.6 * cell)).dot(normal);
            let a = out.min(inn).min(8.0);
            if !(a >= 0.8) {
                continue;
            }
            let steps = ((2.0 * a) / 0.2).ceil() as usize;
            let ds = 2.0 * a / steps as f64;
            // A profile whose two ends lie in the image lies in it all along (most of the
            // refinement's time is these samples, so the ends are tested once).
            let along = |i: usize| p + normal * (-a + i as f64 * ds);
            if img.sample(along(0)).is_some() && img.sample(along(steps)).is_some() {
                profiles.push((p, a, (0..=steps).map(|i| img.sample_inside(along(i))).collect()));
            }
        }
        if profiles.len() < 4 {
            return None;
        }
        let ends = |take_inside: bool| -> f64 {
            let mut v: Vec<f64> = profiles
                .iter()
                .flat_map(|(_, _, vals)| {
                    let n = (vals.len() / 6).max(1);
                    if take_inside {
                        vals[..n].to_vec()
                    } else {
                        vals[vals.len() - n..].to_vec()
                    }
                })
                .collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (level_in, level_out) = (ends(true), ends(false));
        if (level_out - level_in).abs() < 8.0 {
            return None; // no contrast across the edge
        }
        let points: Vec<DVec2> = profiles
            .iter()
            .map(|(p, a, vals)| {
                let ds = 2.0 * a / (vals.len() - 1) as f64;
                let f = |v: f64| (v - level_in) / (level_out - level_in);
                let integral: f64 = vals.windows(2).map(|w| 0.5 * (f(w[0]) + f(w[1])) * ds).sum();
                *p + normal * (a - integral)
            })
            .collect();
        let fit = fit_line(&points)?;
        let squares = fit.rms * fit.rms * points.len() as f64;
        // Points closer than a pixel share pixels: count them a pixel apart.
        let spacing = length * 0.7 / n_samples as f64;
        let independent = spacing.min(1.0);
        let n_eff = (fit.kept as f64 * independent).max(2.0);
        let spread = (fit.sum_t2 * independent).max(1e-12);
        let line = EdgeLine {
            point: fit.point,
            direction: fit.direction,
            offset_sigma_px: fit.rms / n_eff.sqrt(),
            angle_sigma: fit.rms / spread.sqrt(),
        };
        Some((line, squares, points.len()))
    };
    let edges: Vec<(EdgeLine, f64, usize)> = (0..4).into_par_iter().map(edge).collect::<Option<_>>()?;
    let lines: Vec<EdgeLine> = edges.iter().map(|e| e.0).collect();
    let sq_sum: f64 = edges.iter().map(|e| e.1).sum();
    let count: usize = edges.iter().map(|e| e.2).sum();
    let lines: [EdgeLine; 4] = lines.try_into().ok()?;
    let out = corners_of(&lines)?;
    for (c, start) in out.iter().zip(&corners) {
        if !c.is_finite() || c.distance(*start) > 3.0 + 0.1 * start.distance(center) {
            return None;
        }
    }
    Some(Refined { corners: out, lines, edge_rms_px: (sq_sum / count.max(1) as f64).sqrt(), points: count })
}

/// A fitted line: centroid, unit direction, RMS residual, the points kept and Σt² of their
/// positions along the line from the centroid.
struct LineFit {
    point: DVec2,
    direction: DVec2,
    rms: f64,
    kept: usize,
    sum_t2: f64,
}

/// Total-least-squares line, after dropping points farther than 3 × the RMS (at least 0.3 px)
/// from a first fit.
fn fit_line(points: &[DVec2]) -> Option<LineFit> {
    let fit = |pts: &[DVec2]| -> Option<LineFit> {
        if pts.len() < 2 {
            return None;
        }
        let c = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for p in pts {
            let d = *p - c;
            sxx += d.x * d.x;
            sxy += d.x * d.y;
            syy += d.y * d.y;
        }
        let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let dir = DVec2::new(angle.cos(), angle.sin());
        let rms = (pts.iter().map(|p| (*p - c).perp_dot(dir).powi(2)).sum::<f64>() / pts.len() as f64).sqrt();
        let sum_t2 = pts.iter().map(|p| (*p - c).dot(dir).powi(2)).sum();
        Some(LineFit { point: c, direction: dir, rms, kept: pts.len(), sum_t2 })
    };
    let first = fit(points)?;
    let limit = (3.0 * first.rms).max(0.3);
    let kept: Vec<DVec2> =
        points.iter().copied().filter(|p| (*p - first.point).perp_dot(first.direction).abs() <= limit).collect();
    if kept.len() < points.len() / 2 {
        return Some(first);
    }
    fit(&kept)
}

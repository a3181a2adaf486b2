//! Quad candidates: the dark squares with a light surround (or the reverse) in a gray frame.
//! kornia-apriltag's stages (AprilTag 3's adaptive threshold, connected components and gradient
//! clusters) give each boundary between a dark and a light region as a cluster of points;
//! umbra fits the quads to them itself ([`fit_quad`], AprilTag's `fit_quad` in f64). Both marker
//! detectors start here: AprilTags are decoded from these quads by [`super::decode`], ARToolKit
//! patterns matched by [`super::pattern`].
//!
//! Why umbra fits the quads: kornia 0.2's quad fit keeps the running sums of its line fits in
//! f32. Their windowed differences lose the line error to rounding once the coordinates reach a
//! few hundred pixels, the outline then bends "everywhere" and the true corners drop out of the
//! strongest bends: in 1280 × 960 and larger frames kornia found almost no tag of 80 px and more
//! (`umbra bench`'s marker rows; the C library, in f64, found them all).

use glam::DVec2;
use kornia_apriltag::segmentation::{find_connected_components, find_gradient_clusters_cached, GradientInfo};
use kornia_apriltag::threshold::{adaptive_threshold_with_split, TileMinMax};
use kornia_apriltag::union_find::UnionFind;
use kornia_apriltag::utils::Pixel;
use kornia_apriltag::DecodeTagsConfig;
use kornia_image::{Image, ImageSize};
use rayon::prelude::*;

/// One quad: four corners clockwise in the image (y down), the first one the corner the quad
/// fit put first; `reversed` when it is light inside and dark outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadCandidate {
    pub corners: [DVec2; 4],
    pub reversed: bool,
}

/// The quads of `gray` thresholded at `split` of each tile's range (AprilTag's own threshold
/// is the middle, 0.5), with the quad-fit settings of `config` (which borders it looks for,
/// the smallest tag). Corners are in umbra's pixel convention (pixel centers at i + 0.5).
/// AprilTag's `refine_edges` (moving each edge onto the strongest gradient across it) is not
/// run: umbra refines the corners of the decoded tags on their edges itself (`refine`), and the
/// C library's own list of its test photos' tags is made without it.
pub fn quad_candidates(
    gray: &Image<u8, 1>,
    config: &DecodeTagsConfig,
    split: f32,
) -> Result<Vec<QuadCandidate>, String> {
    let size = gray.size();
    let mut bin = Image::<Pixel, 1>::from_size_val(size, Pixel::Skip).map_err(|e| e.to_string())?;
    let mut tiles = TileMinMax::new(size, 4);
    adaptive_threshold_with_split(gray, &mut bin, &mut tiles, config.min_white_black_difference, split)
        .map_err(|e| e.to_string())?;
    let mut sets = UnionFind::new(size.width * size.height);
    find_connected_components(&bin, &mut sets).map_err(|e| e.to_string())?;
    // Each boundary's points, gathered over kornia's strips (one map per strip).
    let mut clusters: std::collections::HashMap<(usize, usize), Vec<GradientInfo>> = Default::default();
    for strip in find_gradient_clusters_cached(&bin, &mut sets) {
        for (key, points) in strip {
            clusters.entry(key).or_default().extend(points);
        }
    }
    let max_points = 4 * (size.width + size.height);
    let settings = QuadSettings {
        tag_width: config.min_tag_width.max(3),
        normal_border: config.normal_border,
        reversed_border: config.reversed_border,
        max_corner_candidates: config.fit_quad_config.max_nmaxima,
        max_line_mse: f64::from(config.fit_quad_config.max_line_fit_mse),
        cos_critical: f64::from(config.fit_quad_config.cos_critical_rad),
    };
    let mut keys: Vec<(usize, usize)> = clusters.keys().copied().collect();
    // A fixed order, so that the quads do not depend on the hash map's.
    keys.sort_unstable();
    let quads: Vec<QuadCandidate> = keys
        .par_iter()
        .filter_map(|key| {
            let points = &clusters[key];
            if points.len() < config.fit_quad_config.min_cluster_pixels.max(24) || points.len() > max_points {
                return None;
            }
            fit_quad(gray, points, &settings)
        })
        .collect();
    Ok(quads)
}

/// What [`fit_quad`] accepts (AprilTag's `apriltag_quad_thresh_params`).
struct QuadSettings {
    /// The smallest tag, in cells: quads of less area than 0.95 × its square are dropped.
    tag_width: usize,
    normal_border: bool,
    reversed_border: bool,
    /// How many of the outline's strongest bends are tried as corners.
    max_corner_candidates: usize,
    /// The largest mean squared distance of an edge's points from its line (pixels²).
    max_line_mse: f64,
    /// Corners whose edges are closer to parallel than this cosine are refused.
    cos_critical: f64,
}

/// Running sums of an outline's points for line fits over any run of them: weighted
/// Σ x, Σ y, Σ x², Σ xy, Σ y², Σ w up to each point (f64, see the module notes).
#[derive(Clone, Copy, Default)]
struct Moments {
    x: f64,
    y: f64,
    xx: f64,
    xy: f64,
    yy: f64,
    w: f64,
}

impl Moments {
    fn minus(self, o: Moments) -> Moments {
        Moments {
            x: self.x - o.x,
            y: self.y - o.y,
            xx: self.xx - o.xx,
            xy: self.xy - o.xy,
            yy: self.yy - o.yy,
            w: self.w - o.w,
        }
    }

    fn plus(self, o: Moments) -> Moments {
        Moments {
            x: self.x + o.x,
            y: self.y + o.y,
            xx: self.xx + o.xx,
            xy: self.xy + o.xy,
            yy: self.yy + o.yy,
            w: self.w + o.w,
        }
    }
}

/// A line fitted to a run of outline points: a point on it, its unit normal, the total and the
/// mean squared (weighted) distance of the points from it.
struct LineFit {
    point: DVec2,
    normal: DVec2,
    error: f64,
    mse: f64,
}

/// Fits a line to the outline points from `i0` to `i1` (inclusive, wrapping around).
fn fit_line(sums: &[Moments], i0: usize, i1: usize) -> LineFit {
    let n = sums.len();
    let (m, count) = if i0 < i1 {
        let m = if i0 > 0 { sums[i1].minus(sums[i0 - 1]) } else { sums[i1] };
        (m, i1 - i0 + 1)
    } else {
        // i0 > 0 here: the run wraps past the last point.
        let tail = sums[n - 1].minus(sums[i0.max(1) - 1]);
        (tail.plus(sums[i1]), n - i0 + i1 + 1)
    };
    let (ex, ey) = (m.x / m.w, m.y / m.w);
    let (cxx, cxy, cyy) = (m.xx / m.w - ex * ex, m.xy / m.w - ex * ey, m.yy / m.w - ey * ey);
    let root = ((cxx - cyy) * (cxx - cyy) + 4.0 * cxy * cxy).sqrt();
    let small = 0.5 * (cxx + cyy - root);
    let large = 0.5 * (cxx + cyy + root);
    // The normal: a row of (C − λ_large I), orthogonal to the line's direction; the longer one.
    let (a, b) = (DVec2::new(cxx - large, cxy), DVec2::new(cxy, cyy - large));
    let normal = if a.length_squared() > b.length_squared() { a } else { b };
    let normal = if normal.length() < 1e-12 { DVec2::ZERO } else { normal.normalize() };
    LineFit { point: DVec2::new(ex, ey), normal, error: count as f64 * small, mse: small }
}

/// AprilTag's quad fit on one outline (`points`: kornia's boundary points at twice the pixel
/// resolution). The points are ordered by angle around the outline's centre; the strongest
/// bends of a sliding line fit are the corner candidates; the four whose edges fit lines best
/// are the corners, each the intersection of its two edges' lines. `None` when no four do, or
/// the quad is too small, too flat, or turns the wrong way.
fn fit_quad(gray: &Image<u8, 1>, points: &[GradientInfo], settings: &QuadSettings) -> Option<QuadCandidate> {
    let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (u32::MAX, 0u32, u32::MAX, 0u32);
    for p in points {
        (lo_x, hi_x, lo_y, hi_y) = (lo_x.min(p.pos.x), hi_x.max(p.pos.x), lo_y.min(p.pos.y), hi_y.max(p.pos.y));
    }
    if (hi_x - lo_x) * (hi_y - lo_y) < settings.tag_width as u32 {
        return None;
    }
    // The centre, nudged off the points' grid so that no point lies exactly on an axis (C's).
    let cx = (lo_x + hi_x) as f32 * 0.5 + 0.05118;
    let cy = (lo_y + hi_y) as f32 * 0.5 - 0.028581;
    // The polarity: whether the gradients point out of (dark inside) or into the outline.
    let mut dot = 0.0f32;
    let mut order: Vec<(f32, usize)> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let (mut dx, mut dy) = (p.pos.x as f32 - cx, p.pos.y as f32 - cy);
        dot += dx * f32::from(p.gx as i16) + dy * f32::from(p.gy as i16);
        // A monotone stand-in for the angle: the quadrant's offset plus a slope (C's).
        let quadrant = match (dy > 0.0, dx > 0.0) {
            (false, false) => -131072.0,
            (false, true) => 0.0,
            (true, false) => 262144.0,
            (true, true) => 131072.0,
        };
        if dy < 0.0 {
            (dx, dy) = (-dx, -dy);
        }
        if dx < 0.0 {
            (dx, dy) = (dy, -dx);
        }
        order.push((quadrant + dy / dx, i));
    }
    let reversed = dot < 0.0;
    if (reversed && !settings.reversed_border) || (!reversed && !settings.normal_border) {
        return None;
    }
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The running sums, each point weighted by the gray image's gradient there (+ 1).
    let (w, h) = (gray.width(), gray.height());
    let pixels = gray.as_slice();
    let mut sums = Vec::with_capacity(order.len());
    let mut acc = Moments::default();
    for &(_, i) in &order {
        let p = &points[i];
        let (x, y) = (f64::from(p.pos.x) * 0.5 + 0.5, f64::from(p.pos.y) * 0.5 + 0.5);
        let (ix, iy) = (x as usize, y as usize);
        let weight = if ix > 0 && ix + 1 < w && iy > 0 && iy + 1 < h {
            let gx = f64::from(pixels[iy * w + ix + 1]) - f64::from(pixels[iy * w + ix - 1]);
            let gy = f64::from(pixels[(iy + 1) * w + ix]) - f64::from(pixels[(iy - 1) * w + ix]);
            (gx * gx + gy * gy).sqrt() + 1.0
        } else {
            1.0
        };
        acc = acc.plus(Moments {
            x: weight * x,
            y: weight * y,
            xx: weight * x * x,
            xy: weight * x * y,
            yy: weight * y * y,
            w: weight,
        });
        sums.push(acc);
    }
    let corners_at = corner_indices(&sums, settings)?;
    let lines: Vec<LineFit> = (0..4).map(|i| fit_line(&sums, corners_at[i], corners_at[(i + 1) % 4])).collect();
    if lines.iter().any(|l| l.mse > settings.max_line_mse) {
        return None;
    }
    // Each corner: the intersection of edge i and edge i + 1 (lines as point + t · direction).
    let mut corners = [DVec2::ZERO; 4];
    for i in 0..4 {
        let (a, b) = (&lines[i], &lines[(i + 1) % 4]);
        let (da, db) = (DVec2::new(a.normal.y, -a.normal.x), DVec2::new(b.normal.y, -b.normal.x));
        let det = da.perp_dot(db);
        if det.abs() < 0.001 {
            return None;
        }
        let t = (b.point - a.point).perp_dot(db) / det;
        corners[i] = a.point + da * t;
    }
    let area = super::detect::quad_area(&corners);
    if area < 0.95 * (settings.tag_width * settings.tag_width) as f64 {
        return None;
    }
    for i in 0..4 {
        let (e1, e2) = (corners[(i + 1) % 4] - corners[i], corners[(i + 2) % 4] - corners[(i + 1) % 4]);
        let norms = (e1.length_squared() * e2.length_squared()).sqrt();
        if norms == 0.0 {
            return None;
        }
        let cos = e1.dot(e2) / norms;
        // Too sharp a turn, or one the wrong way (the quad must turn clockwise, y down).
        if cos.abs() > settings.cos_critical || e1.perp_dot(e2) < 0.0 {
            return None;
        }
    }
    Some(QuadCandidate { corners, reversed })
}

/// The four corners' positions in the ordered outline (AprilTag's `quad_segment_maxima`): each
/// point's error of a line fitted over its ±k neighbours, smoothed by a Gaussian of σ 1; its
/// local maxima, the strongest `max_corner_candidates` of them; and the four of those whose
/// edges fit lines with the least total error.
fn corner_indices(sums: &[Moments], settings: &QuadSettings) -> Option<[usize; 4]> {
    let n = sums.len();
    let k = (n / 12).min(20);
    if k < 2 {
        return None;
    }
    let errors: Vec<f64> = (0..n).map(|i| fit_line(sums, (i + n - k) % n, (i + k) % n).error).collect();
    // σ 1 cut at 5 %: a 5-tap kernel.
    let kernel: Vec<f64> = (-2i64..=2).map(|j| (-(j * j) as f64 / 2.0).exp()).collect();
    let smoothed: Vec<f64> =
        (0..n).map(|i| kernel.iter().enumerate().map(|(t, f)| errors[(i + n + t - 2) % n] * f).sum()).collect();
    let mut maxima: Vec<(usize, f64)> = (0..n)
        .filter(|&i| smoothed[i] > smoothed[(i + 1) % n] && smoothed[i] > smoothed[(i + n - 1) % n])
        .map(|i| (i, smoothed[i]))
        .collect();
    if maxima.len() < 4 {
        return None;
    }
    if maxima.len() > settings.max_corner_candidates {
        let mut strengths: Vec<f64> = maxima.iter().map(|m| m.1).collect();
        strengths.sort_by(|a, b| b.total_cmp(a));
        let cut = strengths[settings.max_corner_candidates];
        maxima.retain(|m| m.1 > cut);
        if maxima.len() < 4 {
            return None;
        }
    }
    let m = maxima.len();
    let mut best: Option<(f64, [usize; 4])> = None;
    for a in 0..m - 3 {
        for b in a + 1..m - 2 {
            let l01 = fit_line(sums, maxima[a].0, maxima[b].0);
            if l01.mse > settings.max_line_mse {
                continue;
            }
            for c in b + 1..m - 1 {
                let l12 = fit_line(sums, maxima[b].0, maxima[c].0);
                if l12.mse > settings.max_line_mse || l01.normal.dot(l12.normal).abs() > settings.cos_critical {
                    continue;
                }
                for d in c + 1..m {
                    let l23 = fit_line(sums, maxima[c].0, maxima[d].0);
                    if l23.mse > settings.max_line_mse {
                        continue;
                    }
                    let l30 = fit_line(sums, maxima[d].0, maxima[a].0);
                    if l30.mse > settings.max_line_mse {
                        continue;
                    }
                    let error = l01.error + l12.error + l23.error + l30.error;
                    if best.is_none_or(|(e, _)| error < e) {
                        best = Some((error, [maxima[a].0, maxima[b].0, maxima[c].0, maxima[d].0]));
                    }
                }
            }
        }
    }
    let (error, corners) = best?;
    (error / (n as f64) < settings.max_line_mse).then_some(corners)
}

/// `gray` as kornia's image type.
pub fn kornia_image(gray: &image::GrayImage) -> Result<Image<u8, 1>, String> {
    let size = ImageSize { width: gray.width() as usize, height: gray.height() as usize };
    Image::<u8, 1>::new(size, gray.as_raw().clone()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use kornia_apriltag::family::TagFamilyKind;

    /// A dark square (corners `square`, turned) on white in a `w × h` frame, 8 × 8 samples a
    /// pixel.
    fn frame(w: usize, h: usize, square: [DVec2; 4]) -> Image<u8, 1> {
        let inside = |p: DVec2| (0..4).all(|i| (square[(i + 1) % 4] - square[i]).perp_dot(p - square[i]) >= 0.0);
        let pixels: Vec<u8> = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64, (k / w) as f64);
                let dark = (0..64)
                    .filter(|s| inside(DVec2::new(x + ((s % 8) as f64 + 0.5) / 8.0, y + ((s / 8) as f64 + 0.5) / 8.0)))
                    .count();
                (220.0 - 190.0 * dark as f64 / 64.0).round() as u8
            })
            .collect();
        Image::new(ImageSize { width: w, height: h }, pixels).unwrap()
    }

    /// One quad per square, clockwise, its corners on the square's to a small fraction of a
    /// pixel, in small and in large frames, wherever the square lies (kornia's f32 fit lost
    /// large squares in large frames).
    #[test]
    fn fits_a_squares_corners_in_small_and_large_frames() {
        let mut config = DecodeTagsConfig::new(vec![TagFamilyKind::Tag36H11]).unwrap();
        config.downscale_factor = 1;
        for (w, h, centre, half, angle) in [
            (320, 240, DVec2::new(160.3, 118.7), 30.0, 0.35f64),
            (1280, 960, DVec2::new(640.0, 480.0), 70.0, 0.6),
            (1920, 1440, DVec2::new(1000.2, 700.9), 110.0, 1.1),
        ] {
            let (s, c) = angle.sin_cos();
            // Clockwise in the image (y down).
            let square = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(x, y): (f64, f64)| centre + DVec2::new(c * x - s * y, s * x + c * y) * half);
            let quads = quad_candidates(&frame(w, h, square), &config, 0.5).unwrap();
            let near: Vec<&QuadCandidate> = quads
                .iter()
                .filter(|q| (q.corners.iter().copied().sum::<DVec2>() / 4.0).distance(centre) < 3.0)
                .collect();
            assert_eq!(near.len(), 1, "{w} × {h}: {} quads near the square", near.len());
            let q = near[0];
            assert!(!q.reversed);
            for corner in square {
                let d = q.corners.iter().map(|p| p.distance(corner)).fold(f64::INFINITY, f64::min);
                assert!(d < 0.2, "{w} × {h}: corner {corner} off by {d} px");
            }
            let turn = (q.corners[1] - q.corners[0]).perp_dot(q.corners[2] - q.corners[1]);
            assert!(turn > 0.0, "{w} × {h}: counter-clockwise");
        }
    }

    #[test]
    fn line_fits_over_wrapping_runs() {
        // Points on the line y = 2x + 1, then one far off it.
        let points: Vec<DVec2> = (0..10).map(|i| DVec2::new(i as f64, 2.0 * i as f64 + 1.0)).collect();
        let mut sums = Vec::new();
        let mut acc = Moments::default();
        for p in points.iter().chain([DVec2::new(3.0, 40.0)].iter()) {
            acc = acc.plus(Moments { x: p.x, y: p.y, xx: p.x * p.x, xy: p.x * p.y, yy: p.y * p.y, w: 1.0 });
            sums.push(acc);
        }
        let fit = fit_line(&sums, 2, 8);
        assert!(fit.mse < 1e-9, "{}", fit.mse);
        assert!(
            fit.normal.dot(DVec2::new(1.0, 2.0)).abs() < 1e-9 && (fit.normal.length() - 1.0).abs() < 1e-12,
            "normal {}",
            fit.normal
        );
        // A run through the outlier and around the end is a bad fit.
        assert!(fit_line(&sums, 8, 1).mse > 1.0);
    }
}

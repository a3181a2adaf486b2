//! Polygon rasterization for the scorer: clip a convex polygon, given in homogeneous pixel
//! coordinates, to the image's viewing cone, then walk its rows as spans of pixel centers.
//!
//! Working in homogeneous coordinates is what keeps grazing light stable: the shadow of a
//! point that runs toward the horizon has a tiny homogeneous weight but O(1) coordinates, and
//! it is clipped away (or onto the image border) before anything is divided.

use glam::{DVec2, DVec3};

/// Clips the convex polygon `poly` (homogeneous pixel coordinates: pixel = (x/z, y/z)) to the
/// cone of points in front of the camera that project inside [0, width] × [0, height], in
/// place. The four side constraints together imply z ≥ 0, so points behind the camera go too.
/// `scratch` is reused between calls to avoid allocation in the hot loop.
pub fn clip_to_image(poly: &mut Vec<DVec3>, scratch: &mut Vec<DVec3>, width: f64, height: f64) {
    // Each half-space as a linear function of h that must be ≥ 0.
    let planes = [
        DVec3::new(1.0, 0.0, 0.0),     // x ≥ 0
        DVec3::new(-1.0, 0.0, width),  // x ≤ width · z
        DVec3::new(0.0, 1.0, 0.0),     // y ≥ 0
        DVec3::new(0.0, -1.0, height), // y ≤ height · z
    ];
    for plane in planes {
        if poly.is_empty() {
            return;
        }
        // Skip the work when every vertex is already inside (the common case).
        if poly.iter().all(|p| plane.dot(*p) >= 0.0) {
            continue;
        }
        scratch.clear();
        for k in 0..poly.len() {
            let a = poly[k];
            let b = poly[(k + 1) % poly.len()];
            let da = plane.dot(a);
            let db = plane.dot(b);
            if da >= 0.0 {
                scratch.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                scratch.push(a + (b - a) * t);
            }
        }
        std::mem::swap(poly, scratch);
    }
    if poly.len() < 3 {
        poly.clear();
    }
}

/// Divides clipped homogeneous points into pixel coordinates. Points left with z ≤ 0 can only
/// be the cone's apex (a polygon through the camera center) and make the polygon empty.
pub fn dehomogenize(poly: &[DVec3], out: &mut Vec<DVec2>) {
    out.clear();
    for p in poly {
        if p.z <= 0.0 {
            out.clear();
            return;
        }
        out.push(DVec2::new(p.x / p.z, p.y / p.z));
    }
}

/// Per-row left and right crossings of a convex polygon, reused between calls.
#[derive(Debug, Default, Clone)]
pub struct RowBounds {
    left: Vec<f64>,
    right: Vec<f64>,
}

/// Calls `span(row, x0, x1)` for every image row whose pixel centers fall inside the convex
/// polygon `poly` (pixel coordinates, either orientation), with [x0, x1) the pixel columns whose
/// centers are inside, clamped to [0, width). Top-left rule: a center exactly on a left or top
/// edge is inside, on a right or bottom edge outside, so polygons sharing an edge never both
/// claim a pixel.
pub fn scan_convex(
    poly: &[DVec2],
    width: u32,
    height: u32,
    bounds: &mut RowBounds,
    mut span: impl FnMut(usize, u32, u32),
) {
    if poly.len() < 3 {
        return;
    }
    let (ymin, ymax) = poly.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    // Rows y with ymin ≤ y + 0.5 < ymax.
    let row_lo = ((ymin - 0.5).ceil().max(0.0)) as i64;
    let row_hi = ((ymax - 0.5).ceil().min(height as f64)) as i64;
    if row_hi <= row_lo {
        return;
    }
    let rows = (row_hi - row_lo) as usize;
    bounds.left.clear();
    bounds.left.resize(rows, f64::INFINITY);
    bounds.right.clear();
    bounds.right.resize(rows, f64::NEG_INFINITY);
    for k in 0..poly.len() {
        let a = poly[k];
        let b = poly[(k + 1) % poly.len()];
        if a.y == b.y {
            continue; // horizontal edges add no crossing
        }
        let (top, bottom) = if a.y < b.y { (a, b) } else { (b, a) };
        let first = ((top.y - 0.5).ceil() as i64).max(row_lo);
        let last = ((bottom.y - 0.5).ceil() as i64).min(row_hi); // exclusive
        if last <= first {
            continue;
        }
        let slope = (bottom.x - top.x) / (bottom.y - top.y);
        for row in first..last {
            let yc = row as f64 + 0.5;
            let x = top.x + (yc - top.y) * slope;
            let i = (row - row_lo) as usize;
            bounds.left[i] = bounds.left[i].min(x);
            bounds.right[i] = bounds.right[i].max(x);
        }
    }
    let w = width as f64;
    for i in 0..rows {
        let (xl, xr) = (bounds.left[i], bounds.right[i]);
        if xl > xr {
            continue;
        }
        // Columns x with xl ≤ x + 0.5 < xr.
        let x0 = (xl - 0.5).ceil().clamp(0.0, w);
        let x1 = (xr - 0.5).ceil().clamp(0.0, w);
        if x1 > x0 {
            span(row_lo as usize + i, x0 as u32, x1 as u32);
        }
    }
}

/// Convex hull of 2D points (Andrew's monotone chain), counter-clockwise, collinear points
/// dropped. `points` is sorted in place.
pub fn convex_hull(points: &mut [DVec2], hull: &mut Vec<DVec2>) {
    hull.clear();
    if points.len() < 3 {
        hull.extend_from_slice(points);
        return;
    }
    points.sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    for &p in points.iter() {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower = hull.len() + 1;
    for &p in points.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop(); // the first point again
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spans(poly: &[DVec2], w: u32, h: u32) -> Vec<(usize, u32, u32)> {
        let mut out = Vec::new();
        scan_convex(poly, w, h, &mut RowBounds::default(), |r, a, b| out.push((r, a, b)));
        out
    }

    #[test]
    fn axis_aligned_square_covers_exact_pixels() {
        // [1, 3) × [2, 5): centers 1.5, 2.5 in x and 2.5, 3.5, 4.5 in y.
        let sq = [DVec2::new(1.0, 2.0), DVec2::new(3.0, 2.0), DVec2::new(3.0, 5.0), DVec2::new(1.0, 5.0)];
        assert_eq!(spans(&sq, 10, 10), vec![(2, 1, 3), (3, 1, 3), (4, 1, 3)]);
    }

    #[test]
    fn top_left_rule_on_centers() {
        // Edges exactly through pixel centers: left/top included, right/bottom excluded.
        let sq = [DVec2::new(0.5, 0.5), DVec2::new(2.5, 0.5), DVec2::new(2.5, 2.5), DVec2::new(0.5, 2.5)];
        assert_eq!(spans(&sq, 10, 10), vec![(0, 0, 2), (1, 0, 2)]);
    }

    #[test]
    fn shared_edge_never_claims_a_pixel_twice() {
        let a = [DVec2::new(0.0, 0.0), DVec2::new(5.5, 0.0), DVec2::new(2.5, 8.0)];
        let b = [DVec2::new(5.5, 0.0), DVec2::new(8.0, 8.0), DVec2::new(2.5, 8.0)];
        let mut hits = vec![0u8; 100];
        for poly in [&a[..], &b[..]] {
            for (r, x0, x1) in spans(poly, 10, 10) {
                for x in x0..x1 {
                    hits[r * 10 + x as usize] += 1;
                }
            }
        }
        assert!(hits.iter().all(|&h| h <= 1));
    }

    #[test]
    fn clipping_keeps_the_visible_part_and_drops_points_behind() {
        // A square half behind the camera (z < 0 on one side).
        let mut poly = vec![
            DVec3::new(-5.0, 2.0, 1.0),
            DVec3::new(5.0, 2.0, 1.0),
            DVec3::new(5.0, 8.0, -1.0),
            DVec3::new(-5.0, 8.0, -1.0),
        ];
        clip_to_image(&mut poly, &mut Vec::new(), 10.0, 10.0);
        assert!(!poly.is_empty());
        for p in &poly {
            assert!(p.z > 0.0);
            let (x, y) = (p.x / p.z, p.y / p.z);
            assert!((-1e-9..=10.0 + 1e-9).contains(&x) && (-1e-9..=10.0 + 1e-9).contains(&y));
        }
    }

    #[test]
    fn hull_of_square_with_interior_points() {
        let mut pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.5, 0.5),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(0.5, 0.0),
        ];
        let mut hull = Vec::new();
        convex_hull(&mut pts, &mut hull);
        assert_eq!(hull.len(), 4);
        let area: f64 = (0..4).map(|k| hull[k].perp_dot(hull[(k + 1) % 4])).sum::<f64>() / 2.0;
        assert!((area - 1.0).abs() < 1e-12, "counter-clockwise unit square");
    }
}

/// The shadow of `p` on the plane z = 0 along −light, scaled by light.z so it stays O(1) for
/// grazing light: (light.z · p.xy − p.z · light.xy), to be read with homogeneous weight light.z.
pub(crate) fn scaled_shadow_point(p: DVec3, light: DVec3) -> DVec2 {
    DVec2::new(light.z * p.x - p.z * light.x, light.z * p.y - p.z * light.y)
}

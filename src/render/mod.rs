//! Synthetic frames: a small ray caster that draws the ground, the marker, and optionally the
//! object shaded by a light with the shadow it casts. It shares no code with the scorer (the
//! shadow here is a ray cast toward the light), so frames it renders are an independent check
//! of the overlays. Used for the demo scene and, later, synthetic scene sets.

use glam::{DVec2, DVec3};
use image::{Rgb, RgbImage};

use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;

/// What to draw.
#[derive(Debug, Clone, Copy)]
pub struct FrameStyle {
    /// Draw the object and its shadow (a frame "with the object"); otherwise only the marker.
    pub with_object: bool,
    /// Side of the marker's outer black square, scene units.
    pub marker_size: f64,
    /// The directional light (toward the light).
    pub light: DVec3,
}

/// A fixed 6 × 6 bit pattern inside the marker's black border, asymmetric so the marker's
/// orientation is visible.
const MARKER_BITS: [u8; 6] = [0b101100, 0b010011, 0b111010, 0b000111, 0b110001, 0b011101];

/// Ray–triangle intersection (Möller–Trumbore): distance along `dir`, if any.
fn hit_triangle(origin: DVec3, dir: DVec3, [a, b, c]: [DVec3; 3]) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-14 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > 1e-9).then_some(t)
}

fn nearest_hit(mesh: &Mesh, origin: DVec3, dir: DVec3) -> Option<(f64, usize)> {
    (0..mesh.triangles.len())
        .filter_map(|t| hit_triangle(origin, dir, mesh.triangle(t)).map(|d| (d, t)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Ground color at plane point `q`: a light floor with the marker at the origin.
fn ground_color(q: DVec2, marker_size: f64) -> [f64; 3] {
    let half = marker_size / 2.0;
    if q.x.abs() <= half && q.y.abs() <= half {
        // 8 × 8 cells: a black border of one cell and 6 × 6 bits.
        let cell = |v: f64| (((v + half) / marker_size * 8.0).floor() as i64).clamp(0, 7) as usize;
        let (cx, cy) = (cell(q.x), 7 - cell(q.y));
        let black = if cx == 0 || cx == 7 || cy == 0 || cy == 7 {
            true
        } else {
            MARKER_BITS[cy - 1] >> (cx - 1) & 1 == 0
        };
        return if black { [0.05, 0.05, 0.05] } else { [0.95, 0.95, 0.95] };
    }
    // A white margin around the marker, then a wooden-looking floor.
    if q.x.abs() <= half * 1.25 && q.y.abs() <= half * 1.25 {
        return [0.95, 0.95, 0.95];
    }
    let grain = 0.04 * ((q.x * 9.0).sin() + (q.y * 1.7 + q.x * 0.3).sin());
    [0.62 + grain, 0.52 + grain, 0.40 + grain]
}

/// Renders the camera's view with 2 × 2 supersampling.
pub fn render_frame(camera: &Camera, mesh: &Mesh, style: FrameStyle) -> RgbImage {
    let light = style.light.normalize();
    let k_inv = camera.k.inverse();
    let r_t = camera.r.transpose();
    let origin = camera.center();
    let mut img = RgbImage::new(camera.width, camera.height);
    for (x, y, px) in img.enumerate_pixels_mut() {
        let mut sum = [0.0; 3];
        for (ox, oy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
            let dir = (r_t * (k_inv * DVec3::new(x as f64 + ox, y as f64 + oy, 1.0))).normalize();
            let plane_t = if dir.z < 0.0 { -origin.z / dir.z } else { f64::INFINITY };
            let object = if style.with_object { nearest_hit(mesh, origin, dir) } else { None };
            let color = match object {
                Some((t, tri)) if t < plane_t => {
                    let [a, b, c] = mesh.triangle(tri);
                    let mut n = (b - a).cross(c - a).normalize();
                    if n.dot(dir) > 0.0 {
                        n = -n;
                    }
                    let shade = 0.3 + 0.7 * n.dot(light).max(0.0);
                    [0.85 * shade, 0.55 * shade, 0.25 * shade]
                }
                _ if plane_t.is_finite() => {
                    let q = origin + dir * plane_t;
                    let mut c = ground_color(DVec2::new(q.x, q.y), style.marker_size);
                    let lit = light.z > 0.0
                        && !(style.with_object && nearest_hit(mesh, DVec3::new(q.x, q.y, 0.0), light).is_some());
                    let f = if lit { 1.0 } else { 0.45 };
                    c.iter_mut().for_each(|v| *v *= f);
                    c
                }
                _ => [0.55, 0.6, 0.7], // above the horizon
            };
            for i in 0..3 {
                sum[i] += color[i] / 4.0;
            }
        }
        *px = Rgb(sum.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8));
    }
    img
}

//! Synthetic frames: a small ray caster that draws the ground, the marker, and optionally the
//! object shaded by a light with the shadow it casts. It shares no code with the scorer (the
//! shadow here is a ray cast toward the light), so frames it renders are an independent check
//! of the overlays. Used for the demo scene (`render_frame`) and synthetic scene sets
//! (`render_frame_with`, which takes the ground, marker and colors from a [`Scenery`]);
//! `estimator_inputs` composites the virtual object into a photo for a shadow estimator
//! (`umbra prepare`).
//!
//! Rows are rendered in parallel, and rays are tested against the mesh only when they meet its
//! bounding sphere, so meshes of hundreds of triangles (spheres, cylinders) stay fast; neither
//! changes a pixel.

pub mod estimator_inputs;

use glam::{DVec2, DVec3};
use image::RgbImage;
use rayon::prelude::*;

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

/// How the world looks, for `render_frame_with`: the ground (marker included) as a color
/// function of the plane point, the object's base color, and how dark shadows are.
pub struct Scenery<'a> {
    /// Linear RGB in [0, 1] of the ground at a plane point (x, y) of the marker frame; the
    /// marker is part of the ground.
    pub ground: &'a (dyn Fn(DVec2) -> [f64; 3] + Sync),
    /// Base color of the object, shaded by 0.3 + 0.7 · max(n · light, 0).
    pub object_color: [f64; 3],
    /// Factor applied to the ground in shadow (0 black, 1 no visible shadow).
    pub shadow_factor: f64,
    /// Color of rays that meet no ground (above the horizon).
    pub sky: [f64; 3],
}

/// A fixed 6 × 6 bit pattern inside the marker's black border, asymmetric so the marker's
/// orientation is visible.
const MARKER_BITS: [u8; 6] = [0b101100, 0b010011, 0b111010, 0b000111, 0b110001, 0b011101];

/// Ray–triangle intersection (Möller–Trumbore): distance along `dir`, if any.
pub(crate) fn hit_triangle(origin: DVec3, dir: DVec3, [a, b, c]: [DVec3; 3]) -> Option<f64> {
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

/// A mesh with a bounding sphere: rays that miss the sphere miss every triangle.
struct Target<'a> {
    mesh: &'a Mesh,
    center: DVec3,
    radius_sq: f64,
}

impl<'a> Target<'a> {
    fn new(mesh: &'a Mesh) -> Target<'a> {
        let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
        let center = (lo + hi) * 0.5;
        let radius = mesh.vertices.iter().map(|v| v.distance(center)).fold(0.0, f64::max);
        // Inflated so rounding never drops a ray that meets a triangle: every triangle lies
        // inside the sphere (it is convex), so every hit point does too.
        let radius = radius * (1.0 + 1e-9) + 1e-12;
        Target { mesh, center, radius_sq: radius * radius }
    }

    /// Whether the ray origin + t·dir (t > 0, `dir` of unit length) meets the bounding sphere.
    fn may_hit(&self, origin: DVec3, dir: DVec3) -> bool {
        let oc = origin - self.center;
        let b = oc.dot(dir);
        let c = oc.length_squared() - self.radius_sq;
        if c <= 0.0 {
            return true; // the origin is inside the sphere
        }
        b < 0.0 && b * b >= c
    }

    fn nearest_hit(&self, origin: DVec3, dir: DVec3) -> Option<(f64, usize)> {
        if !self.may_hit(origin, dir) {
            return None;
        }
        (0..self.mesh.triangles.len())
            .filter_map(|t| hit_triangle(origin, dir, self.mesh.triangle(t)).map(|d| (d, t)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    fn any_hit(&self, origin: DVec3, dir: DVec3) -> bool {
        self.may_hit(origin, dir)
            && (0..self.mesh.triangles.len()).any(|t| hit_triangle(origin, dir, self.mesh.triangle(t)).is_some())
    }
}

/// Ground color at plane point `q`: a light floor with the marker at the origin.
fn ground_color(q: DVec2, marker_size: f64) -> [f64; 3] {
    let half = marker_size / 2.0;
    if q.x.abs() <= half && q.y.abs() <= half {
        // 8 × 8 cells: a black border of one cell and 6 × 6 bits.
        let cell = |v: f64| (((v + half) / marker_size * 8.0).floor() as i64).clamp(0, 7) as usize;
        let (cx, cy) = (cell(q.x), 7 - cell(q.y));
        let black =
            if cx == 0 || cx == 7 || cy == 0 || cy == 7 { true } else { MARKER_BITS[cy - 1] >> (cx - 1) & 1 == 0 };
        return if black { [0.05, 0.05, 0.05] } else { [0.95, 0.95, 0.95] };
    }
    // A white margin around the marker, then a wooden-looking floor.
    if q.x.abs() <= half * 1.25 && q.y.abs() <= half * 1.25 {
        return [0.95, 0.95, 0.95];
    }
    let grain = 0.04 * ((q.x * 9.0).sin() + (q.y * 1.7 + q.x * 0.3).sin());
    [0.62 + grain, 0.52 + grain, 0.40 + grain]
}

/// Renders the camera's view with 2 × 2 supersampling: the demo's look (a wooden floor, a fixed
/// 6 × 6 pattern in the marker, an orange object).
pub fn render_frame(camera: &Camera, mesh: &Mesh, style: FrameStyle) -> RgbImage {
    let marker_size = style.marker_size;
    let ground = move |q: DVec2| ground_color(q, marker_size);
    let scenery =
        Scenery { ground: &ground, object_color: [0.85, 0.55, 0.25], shadow_factor: 0.45, sky: [0.55, 0.6, 0.7] };
    render_frame_with(camera, mesh, style, &scenery)
}

/// Renders the camera's view with 2 × 2 supersampling, the ground, marker and colors taken from
/// `scenery` (`style.marker_size` is not used: the marker is part of `scenery.ground`).
pub fn render_frame_with(camera: &Camera, mesh: &Mesh, style: FrameStyle, scenery: &Scenery) -> RgbImage {
    let light = style.light.normalize();
    let k_inv = camera.k.inverse();
    let r_t = camera.r.transpose();
    let origin = camera.center();
    let target = Target::new(mesh);
    let (w, h) = (camera.width, camera.height);
    let sample = |x: u32, y: u32| -> [u8; 3] {
        let mut sum = [0.0; 3];
        for (ox, oy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
            let dir = (r_t * (k_inv * DVec3::new(x as f64 + ox, y as f64 + oy, 1.0))).normalize();
            let plane_t = if dir.z < 0.0 { -origin.z / dir.z } else { f64::INFINITY };
            let object = if style.with_object { target.nearest_hit(origin, dir) } else { None };
            let color = match object {
                Some((t, tri)) if t < plane_t => {
                    let [a, b, c] = mesh.triangle(tri);
                    let mut n = (b - a).cross(c - a).normalize();
                    if n.dot(dir) > 0.0 {
                        n = -n;
                    }
                    let shade = 0.3 + 0.7 * n.dot(light).max(0.0);
                    scenery.object_color.map(|c| c * shade)
                }
                _ if plane_t.is_finite() => {
                    let q = origin + dir * plane_t;
                    let mut c = (scenery.ground)(DVec2::new(q.x, q.y));
                    let lit = light.z > 0.0 && !(style.with_object && target.any_hit(DVec3::new(q.x, q.y, 0.0), light));
                    let f = if lit { 1.0 } else { scenery.shadow_factor };
                    c.iter_mut().for_each(|v| *v *= f);
                    c
                }
                _ => scenery.sky,
            };
            for i in 0..3 {
                sum[i] += color[i] / 4.0;
            }
        }
        sum.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
    };
    let mut raw = vec![0u8; w as usize * h as usize * 3];
    raw.par_chunks_mut((w as usize * 3).max(1)).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let px = sample(x, y as u32);
            row[x as usize * 3..x as usize * 3 + 3].copy_from_slice(&px);
        }
    });
    // The buffer has exactly w × h × 3 bytes by construction.
    RgbImage::from_raw(w, h, raw).unwrap_or_else(|| RgbImage::new(w, h))
}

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

pub mod composite;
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
    /// The directional light (toward the light); with `sun_radius_deg`, the sun disk's centre.
    pub light: DVec3,
    /// The sun's angular radius, degrees (the real sun's is about 0.27°): the shadow gets a
    /// penumbra, each ground point lit by the fraction of the disk it sees (`SUN_SAMPLES`
    /// directions). `None`: a point light, hard shadows.
    pub sun_radius_deg: Option<f64>,
}

/// Directions a sun disk is sampled with: `SUN_RINGS` rings of equal area, each with
/// `SUN_SECTORS` directions, every one at the centre of its stratum, so the renderer stays
/// deterministic and a ground point's lit fraction moves in steps of 1/24 across the penumbra.
pub const SUN_RINGS: usize = 3;
pub const SUN_SECTORS: usize = 8;
pub const SUN_SAMPLES: usize = SUN_RINGS * SUN_SECTORS;

/// The `SUN_SAMPLES` directions of a sun disk of angular radius `radius` (radians) centred on
/// the unit vector `light`.
pub fn sun_directions(light: DVec3, radius: f64) -> Vec<DVec3> {
    let (u, v) = light.any_orthonormal_pair();
    let mut out = Vec::with_capacity(SUN_SAMPLES);
    for ring in 0..SUN_RINGS {
        // Equal-area rings: the radius of the stratum's centre goes as the square root.
        let r = radius * ((ring as f64 + 0.5) / SUN_RINGS as f64).sqrt();
        for sector in 0..SUN_SECTORS {
            // Rings staggered by half a sector, so no two line up radially.
            let a = std::f64::consts::TAU * (sector as f64 + 0.5 * (ring % 2) as f64) / SUN_SECTORS as f64;
            out.push((light * r.cos() + (u * a.cos() + v * a.sin()) * r.sin()).normalize());
        }
    }
    out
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

    /// Whether some ray from `origin` within `radius` (radians) of the unit vector `dir` may
    /// meet the bounding sphere: false proves every direction of a sun disk misses the mesh.
    fn cone_may_hit(&self, origin: DVec3, dir: DVec3, radius: f64) -> bool {
        let oc = self.center - origin;
        let d2 = oc.length_squared();
        if d2 <= self.radius_sq {
            return true;
        }
        let half = (self.radius_sq / d2).sqrt().asin();
        let off = oc.normalize().dot(dir).clamp(-1.0, 1.0).acos();
        off <= half + radius + 1e-9
    }

    fn any_hit(&self, origin: DVec3, dir: DVec3) -> bool {
        self.may_hit(origin, dir)
            && (0..self.mesh.triangles.len()).any(|t| hit_triangle(origin, dir, self.mesh.triangle(t)).is_some())
    }
}

/// The object's shadow on the marker plane along one direction d (toward the light, d.z > 0):
/// its triangles projected along d onto the plane, binned in a grid. A plane point is in shadow
/// along d exactly when it lies in a projected triangle (the ray from it toward d meets that
/// triangle), so one lookup replaces a ray cast against every triangle. Triangles flat on the
/// plane (an object's base) are left out: a ray leaving the plane does not meet them, and the
/// faces above cover their footprint.
struct PlaneShadow {
    triangles: Vec<[DVec2; 3]>,
    lo: DVec2,
    cell: DVec2,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl PlaneShadow {
    /// `None` when `d` does not point above the plane (no light from it).
    fn new(mesh: &Mesh, d: DVec3) -> Option<PlaneShadow> {
        if d.z <= 1e-12 {
            return None;
        }
        let project = |v: DVec3| DVec2::new(v.x - v.z / d.z * d.x, v.y - v.z / d.z * d.y);
        let triangles: Vec<[DVec2; 3]> = (0..mesh.triangles.len())
            .map(|t| mesh.triangle(t))
            .filter(|tri| tri.iter().any(|v| v.z > 1e-12))
            .map(|tri| tri.map(project))
            .collect();
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in triangles.iter().flatten() {
            (lo, hi) = (lo.min(*p), hi.max(*p));
        }
        let side = ((triangles.len() as f64).sqrt().ceil() as usize).clamp(1, 64);
        let (nx, ny) = (side, side);
        let cell = ((hi - lo) / side as f64).max(DVec2::splat(1e-12));
        let mut cells = vec![Vec::new(); nx * ny];
        let index = |p: DVec2| {
            let c = ((p - lo) / cell).floor();
            ((c.x.max(0.0) as usize).min(nx - 1), (c.y.max(0.0) as usize).min(ny - 1))
        };
        for (t, tri) in triangles.iter().enumerate() {
            let (a, b) = tri.iter().fold((tri[0], tri[0]), |(a, b), p| (a.min(*p), b.max(*p)));
            let ((x0, y0), (x1, y1)) = (index(a), index(b));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    cells[y * nx + x].push(t as u32);
                }
            }
        }
        Some(PlaneShadow { triangles, lo, cell, nx, ny, cells })
    }

    /// Whether the plane point `q` is in the shadow (on a triangle's edge counts as in).
    fn covers(&self, q: DVec2) -> bool {
        let c = ((q - self.lo) / self.cell).floor();
        if c.x < 0.0 || c.y < 0.0 || c.x >= self.nx as f64 || c.y >= self.ny as f64 {
            return false;
        }
        let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
        self.cells[c.y as usize * self.nx + c.x as usize].iter().any(|&t| {
            let [a, b, c] = self.triangles[t as usize];
            let (u, v, w) = (cross(a, b, q), cross(b, c, q), cross(c, a, q));
            (u >= 0.0 && v >= 0.0 && w >= 0.0) || (u <= 0.0 && v <= 0.0 && w <= 0.0)
        })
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

/// A rendered frame in linear light before it is stored: RGB per pixel, row-major, each value the
/// mean of the pixel's samples (in [0, 1] for colours in [0, 1]).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearFrame {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f64; 3]>,
}

impl LinearFrame {
    /// The frame stored as 8-bit values of linear light (clipped to [0, 1], rounded).
    pub fn to_rgb8(&self) -> RgbImage {
        self.stored(|v| v.clamp(0.0, 1.0))
    }

    /// The frame stored as a camera stores it: 8-bit sRGB-encoded values (`[camera] transfer =
    /// "srgb"`).
    pub fn to_srgb8(&self) -> RgbImage {
        self.stored(crate::base::images::srgb_encode)
    }

    fn stored(&self, encode: impl Fn(f64) -> f64) -> RgbImage {
        let raw: Vec<u8> = self.pixels.iter().flat_map(|p| p.map(|v| (encode(v) * 255.0).round() as u8)).collect();
        // The buffer has exactly w × h × 3 bytes by construction.
        RgbImage::from_raw(self.width, self.height, raw).unwrap_or_else(|| RgbImage::new(self.width, self.height))
    }
}

/// Renders the camera's view with 2 × 2 supersampling, the ground, marker and colors taken from
/// `scenery` (`style.marker_size` is not used: the marker is part of `scenery.ground`).
pub fn render_frame_with(camera: &Camera, mesh: &Mesh, style: FrameStyle, scenery: &Scenery) -> RgbImage {
    render_linear(camera, mesh, style, scenery, 2).to_rgb8()
}

/// `render_frame_with` before the values are stored (the frame in linear light), with `grid` ×
/// `grid` samples a pixel (at least 1). A denser grid filters the ground's fine texture (a wood
/// joint thinner than a pixel) nearly as a sensor's pixel does, so a frame rendered with the
/// principal point moved by a fraction of a pixel is the same image moved, as a camera's would
/// be; 2 × 2 aliases such detail differently at every sub-pixel offset.
pub fn render_linear(camera: &Camera, mesh: &Mesh, style: FrameStyle, scenery: &Scenery, grid: u32) -> LinearFrame {
    let grid = grid.max(1);
    let offsets: Vec<(f64, f64)> = (0..grid * grid)
        .map(|i| ((f64::from(i % grid) + 0.5) / f64::from(grid), (f64::from(i / grid) + 0.5) / f64::from(grid)))
        .collect();
    let weight = 1.0 / f64::from(grid * grid);
    let light = style.light.normalize();
    let k_inv = camera.k.inverse();
    let r_t = camera.r.transpose();
    let origin = camera.center();
    let target = Target::new(mesh);
    let (w, h) = (camera.width, camera.height);
    // A sun's directions, each with the object's shadow along it on the plane (`PlaneShadow`):
    // 24 ray casts a ground point would cost too much near the shadow.
    let sun = style.sun_radius_deg.filter(|r| *r > 0.0 && style.with_object).map(|r| {
        let dirs = sun_directions(light, r.to_radians());
        let shadows: Vec<Option<PlaneShadow>> = dirs.iter().map(|d| PlaneShadow::new(mesh, *d)).collect();
        (r.to_radians(), shadows)
    });
    // The fraction of the light a ground point `p` gets: all or nothing from a point light, the
    // share of the sun disk's directions that reach it from a sun.
    let lit_fraction = |p: DVec3| -> f64 {
        if !style.with_object {
            return if light.z > 0.0 { 1.0 } else { 0.0 };
        }
        match &sun {
            None => (light.z > 0.0 && !target.any_hit(p, light)) as u8 as f64,
            Some((radius, shadows)) => {
                let n = shadows.len() as f64;
                if !target.cone_may_hit(p, light, *radius) {
                    return shadows.iter().filter(|s| s.is_some()).count() as f64 / n;
                }
                let q = DVec2::new(p.x, p.y);
                shadows.iter().filter(|s| s.as_ref().is_some_and(|s| !s.covers(q))).count() as f64 / n
            }
        }
    };
    let sample = |x: u32, y: u32| -> [f64; 3] {
        let mut sum = [0.0; 3];
        for &(ox, oy) in &offsets {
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
                    let lit = lit_fraction(DVec3::new(q.x, q.y, 0.0));
                    // Written as before for a point light (lit 0 or 1), so its frames keep their bytes.
                    let f = if lit >= 1.0 {
                        1.0
                    } else if lit <= 0.0 {
                        scenery.shadow_factor
                    } else {
                        scenery.shadow_factor + (1.0 - scenery.shadow_factor) * lit
                    };
                    c.iter_mut().for_each(|v| *v *= f);
                    c
                }
                _ => scenery.sky,
            };
            for i in 0..3 {
                sum[i] += color[i] * weight;
            }
        }
        sum
    };
    let mut pixels = vec![[0.0; 3]; w as usize * h as usize];
    pixels.par_chunks_mut((w as usize).max(1)).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            *px = sample(x as u32, y as u32);
        }
    });
    LinearFrame { width: w, height: h, pixels }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::SplitMix64;
    use crate::scene::object::{box_mesh, sphere_mesh};

    /// The plane shadow answers as a ray cast toward the light does, away from the triangles'
    /// edges (where either may count a grazing ray).
    #[test]
    fn plane_shadows_agree_with_ray_casts() {
        let mut rng = SplitMix64::new(9);
        for mesh in [box_mesh(DVec3::new(1.0, 0.6, 1.4)), l_shaped(), sphere_mesh(0.5)] {
            let target = Target::new(&mesh);
            for _ in 0..20 {
                let (a, e) = (rng.range(0.0, 360.0).to_radians(), rng.range(15.0, 80.0).to_radians());
                let light = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
                let shadow = PlaneShadow::new(&mesh, light).expect("light above the plane");
                let (mut agree, mut total) = (0, 0);
                for _ in 0..2000 {
                    let q = DVec2::new(rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
                    let hit = target.any_hit(DVec3::new(q.x, q.y, 0.0), light);
                    total += 1;
                    agree += (hit == shadow.covers(q)) as usize;
                }
                assert!(agree * 1000 >= total * 999, "{agree} of {total} agree");
            }
        }
    }

    fn l_shaped() -> Mesh {
        let mut a = box_mesh(DVec3::new(1.0, 0.4, 1.0));
        let b = box_mesh(DVec3::new(0.4, 1.0, 0.5));
        let base = a.vertices.len() as u32;
        a.vertices.extend(b.vertices.iter().map(|v| *v + DVec3::new(0.3, 0.7, 0.0)));
        a.triangles.extend(b.triangles.iter().map(|t| t.map(|i| i + base)));
        a
    }

    #[test]
    fn a_sun_disk_softens_the_shadow_edge_and_a_point_light_does_not() {
        let mesh = box_mesh(DVec3::new(1.0, 1.0, 2.0));
        let light = DVec3::new(0.5, 0.2, 0.8).normalize();
        let camera = Camera::look_at(
            DVec3::new(0.0, -6.0, 8.0),
            DVec3::new(-0.8, -0.3, 0.0),
            Camera::k_from_fov_y(40.0, 160, 120),
            160,
            120,
        );
        let ground = |_: DVec2| [0.8, 0.8, 0.8];
        let scenery = Scenery { ground: &ground, object_color: [0.5; 3], shadow_factor: 0.4, sky: [0.6; 3] };
        let style = |sun| FrameStyle { with_object: true, marker_size: 1.0, light, sun_radius_deg: sun };
        let levels = |frame: &LinearFrame| {
            let mut v: Vec<u64> = frame.pixels.iter().map(|p| (p[0] * 1e6).round() as u64).collect();
            v.sort();
            v.dedup();
            v.len()
        };
        let point = render_linear(&camera, &mesh, style(None), &scenery, 1);
        let sun = render_linear(&camera, &mesh, style(Some(2.0)), &scenery, 1);
        // One sample a pixel: a point light gives the ground two values (lit, shadow); the sun
        // adds the penumbra's steps.
        assert!(levels(&sun) > levels(&point) + 5, "{} vs {}", levels(&sun), levels(&point));
    }
}

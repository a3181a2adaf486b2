//! The AR composite of a stream (`umbra live --record`, the app's live view): the virtual
//! object drawn into a real frame with a light, shaded by it, and its cast shadow darkening the
//! ground by the umbra ratio measured in the frame, so the drawn shadow is as dark as the real
//! ones next to it.
//!
//! Shading follows from the ratio ρ of shadowed to lit ground (both in linear light): the
//! ground gets ambient A plus sun S·l_z, its shadow A alone, so ρ = A / (A + S·l_z). A face of
//! normal n then gets A + S·max(n · l, 0), which relative to the lit ground is
//! ρ + (1 − ρ)·max(n · l, 0) / l_z: the faces in their own shadow are exactly as dark as the cast
//! shadow, and no light level but the frame's own is assumed.
//!
//! Only the pixels the object and its shadow can cover are ray cast (2 × 2 samples each); the
//! others keep their bytes.

use glam::{DVec2, DVec3};
use image::RgbImage;
use rayon::prelude::*;

use super::{PlaneShadow, Target};
use crate::base::images::Transfer;
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;

/// The virtual object's albedo relative to the lit ground's brightness (an orange that stands
/// out against paper and floors alike).
pub const OBJECT_ALBEDO: [f64; 3] = [0.95, 0.55, 0.22];

/// Darkness used when no ratio was measured (the frame's mask came from a file): a typical
/// sunny day's umbra, about 0.45 of the lit ground.
pub const DEFAULT_SHADOW_RATIO: f64 = 0.45;

/// Lowest elevation (sine) a light casts a drawn shadow from: below it the shadow runs to the
/// horizon and would cover the frame.
const MIN_LIGHT_Z: f64 = 0.02;

/// Draws `mesh` into `frame` (stored with `transfer`) as `camera` sees it, lit from `light`
/// (unit vector toward the light, marker frame), its shadow on the plane z = 0 darkening the
/// ground to `shadow_ratio` (clamped to [0.02, 1]) of its brightness.
pub fn composite_lit(
    camera: &Camera,
    mesh: &Mesh,
    light: DVec3,
    shadow_ratio: f64,
    transfer: Transfer,
    frame: &RgbImage,
) -> RgbImage {
    let (w, h) = frame.dimensions();
    let mut out = frame.clone();
    if mesh.triangles.is_empty() || (w, h) != (camera.width, camera.height) {
        return out;
    }
    let rho = if shadow_ratio.is_finite() { shadow_ratio.clamp(0.02, 1.0) } else { DEFAULT_SHADOW_RATIO };
    let light = if light.is_finite() && light.length() > 1e-12 { light.normalize() } else { DVec3::Z };
    let casts = light.z > MIN_LIGHT_Z;
    let Some([x0, y0, x1, y1]) = reach(camera, mesh, light, casts) else { return out };

    let table: Vec<f64> = (0..256).map(|i| f64::from(transfer.to_linear(i as f32 / 255.0))).collect();
    let encode = |v: f64| -> u8 {
        let s = match transfer {
            Transfer::Srgb => crate::base::images::srgb_encode(v),
            Transfer::Linear => v.clamp(0.0, 1.0),
        };
        (s * 255.0).round() as u8
    };
    // The lit ground's brightness: the upper quartile of the region's luminance, which the
    // object and the shadows (real and drawn) cover only in part.
    let lit = {
        let mut lum: Vec<f64> = (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .map(|(x, y)| {
                let p = frame.get_pixel(x, y).0.map(|v| table[v as usize]);
                0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
            })
            .collect();
        let k = lum.len() * 3 / 4;
        let quartile = (k < lum.len()).then(|| *lum.select_nth_unstable_by(k, f64::total_cmp).1);
        quartile.unwrap_or(0.5).max(0.05)
    };

    let target = Target::new(mesh);
    let shadow = if casts { PlaneShadow::new(mesh, light) } else { None };
    let k_inv = camera.k.inverse();
    let r_t = camera.r.transpose();
    let origin = camera.center();
    let l_z = light.z.max(MIN_LIGHT_Z);
    // What one sample sees: the object's shade (relative to lit ground), the ground's factor, or
    // nothing drawn.
    let sample = |px: DVec2| -> Sample {
        let dir = (r_t * (k_inv * DVec3::new(px.x, px.y, 1.0))).normalize();
        let plane_t = if dir.z < 0.0 { -origin.z / dir.z } else { f64::INFINITY };
        if let Some((t, tri)) = target.nearest_hit(origin, dir) {
            if t < plane_t {
                let [a, b, c] = mesh.triangle(tri);
                let mut n = (b - a).cross(c - a).normalize_or_zero();
                if n.dot(dir) > 0.0 {
                    n = -n;
                }
                let direct = if casts { n.dot(light).max(0.0) / l_z } else { 0.0 };
                return Sample::Object(rho + (1.0 - rho) * direct);
            }
        }
        if plane_t.is_finite() {
            let q = origin + dir * plane_t;
            if shadow.as_ref().is_some_and(|s| s.covers(DVec2::new(q.x, q.y))) {
                return Sample::Shadow;
            }
        }
        Sample::Untouched
    };
    let rows: Vec<(u32, Vec<[u8; 3]>)> = (y0..y1)
        .into_par_iter()
        .map(|y| {
            let row = (x0..x1)
                .map(|x| {
                    let base = frame.get_pixel(x, y).0;
                    let linear = base.map(|v| table[v as usize]);
                    let mut sum = [0.0; 3];
                    let mut touched = false;
                    for (ox, oy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                        let c = match sample(DVec2::new(f64::from(x) + ox, f64::from(y) + oy)) {
                            Sample::Object(shade) => {
                                touched = true;
                                OBJECT_ALBEDO.map(|a| a * lit * shade)
                            }
                            Sample::Shadow => {
                                touched = true;
                                linear.map(|v| v * rho)
                            }
                            Sample::Untouched => linear,
                        };
                        (0..3).for_each(|i| sum[i] += c[i] / 4.0);
                    }
                    if touched {
                        sum.map(encode)
                    } else {
                        base
                    }
                })
                .collect();
            (y, row)
        })
        .collect();
    for (y, row) in rows {
        for (i, c) in row.into_iter().enumerate() {
            out.put_pixel(x0 + i as u32, y, image::Rgb(c));
        }
    }
    out
}

enum Sample {
    /// The object, with its shade relative to the lit ground.
    Object(f64),
    /// The ground in the drawn shadow.
    Shadow,
    Untouched,
}

/// The pixels [x0, x1) × [y0, y1) the object and its shadow can cover: the box round the
/// projected vertices and their shadows on the plane, with a pixel of margin; the whole frame
/// when a point is behind the camera; None when the box misses the frame.
fn reach(camera: &Camera, mesh: &Mesh, light: DVec3, casts: bool) -> Option<[u32; 4]> {
    let (w, h) = (f64::from(camera.width), f64::from(camera.height));
    let mut points = Vec::with_capacity(mesh.vertices.len() * 2);
    for v in &mesh.vertices {
        points.push(camera.project(*v));
        if casts {
            let on_plane = DVec3::new(v.x - v.z / light.z * light.x, v.y - v.z / light.z * light.y, 0.0);
            points.push(camera.project(on_plane));
        }
    }
    let Some(points) = points.into_iter().collect::<Option<Vec<DVec2>>>() else {
        return Some([0, 0, camera.width, camera.height]);
    };
    let lo = points.iter().fold(DVec2::splat(f64::INFINITY), |m, p| m.min(*p)) - 1.0;
    let hi = points.iter().fold(DVec2::splat(f64::NEG_INFINITY), |m, p| m.max(*p)) + 1.0;
    let (x0, y0) = (lo.x.floor().clamp(0.0, w) as u32, lo.y.floor().clamp(0.0, h) as u32);
    let (x1, y1) = (hi.x.ceil().clamp(0.0, w) as u32, hi.y.ceil().clamp(0.0, h) as u32);
    (x1 > x0 && y1 > y0).then_some([x0, y0, x1, y1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::object::box_mesh;

    fn setup() -> (Camera, Mesh, RgbImage) {
        let camera =
            Camera::look_at(DVec3::new(0.0, -5.0, 6.0), DVec3::ZERO, Camera::k_from_fov_y(45.0, 160, 120), 160, 120);
        let mesh = box_mesh(DVec3::new(1.0, 1.0, 1.5));
        (camera, mesh, RgbImage::from_pixel(160, 120, image::Rgb([200, 190, 180])))
    }

    fn pixel_of(camera: &Camera, p: DVec3) -> (u32, u32) {
        let q = camera.project(p).expect("in front of the camera");
        (q.x as u32, q.y as u32)
    }

    /// The ground in the drawn shadow is `shadow_ratio` of its brightness in linear light, the
    /// ground outside keeps its bytes, and the object is drawn over the frame.
    #[test]
    fn the_shadow_is_as_dark_as_the_measured_ratio_and_the_rest_is_untouched() {
        let (camera, mesh, frame) = setup();
        let light = DVec3::new(0.6, 0.3, 0.75).normalize();
        let out = composite_lit(&camera, &mesh, light, 0.4, Transfer::Srgb, &frame);
        // A plane point well inside the shadow: the top face's centre projected along the light.
        let top = DVec3::new(0.0, 0.0, 1.5);
        let in_shadow = top - light * (top.z / light.z);
        let (sx, sy) = pixel_of(&camera, DVec3::new(in_shadow.x, in_shadow.y, 0.0));
        let to_linear = |v: u8| f64::from(Transfer::Srgb.to_linear(f32::from(v) / 255.0));
        let ratio = to_linear(out.get_pixel(sx, sy).0[0]) / to_linear(200);
        assert!((ratio - 0.4).abs() < 0.01, "shadow ratio {ratio}");
        // The ground on the light's side of the object is not touched.
        let (lx, ly) = pixel_of(&camera, DVec3::new(1.6, 0.8, 0.0));
        assert_eq!(out.get_pixel(lx, ly), frame.get_pixel(lx, ly));
        // The object's top face is lit (n · l = l_z, so as bright as lit ground times albedo).
        let (tx, ty) = pixel_of(&camera, top);
        assert_ne!(out.get_pixel(tx, ty), frame.get_pixel(tx, ty));
        // Far corners of the frame keep their bytes.
        assert_eq!(out.get_pixel(0, 0), frame.get_pixel(0, 0));
    }

    /// A face turned away from the light is as dark (relative to the lit ground) as the cast
    /// shadow; the lit top face is brighter.
    #[test]
    fn faces_in_their_own_shadow_match_the_cast_shadow() {
        let (camera, mesh, frame) = setup();
        // From behind the box (seen from −y, lit from +y): the face toward the camera is dark.
        let light = DVec3::new(0.0, 0.6, 0.8).normalize();
        let out = composite_lit(&camera, &mesh, light, 0.3, Transfer::Linear, &frame);
        let (fx, fy) = pixel_of(&camera, DVec3::new(0.0, -0.5, 0.75));
        let (tx, ty) = pixel_of(&camera, DVec3::new(0.0, 0.0, 1.5));
        let front = out.get_pixel(fx, fy).0[0];
        let top = out.get_pixel(tx, ty).0[0];
        assert!(top > front, "top {top} front {front}");
        // lit ground 200 / 255, albedo 0.95, ratio 0.3.
        let expected = 0.95 * (200.0 / 255.0) * 0.3 * 255.0;
        assert!((f64::from(front) - expected).abs() <= 2.0, "front {front}, expected {expected:.1}");
    }

    /// A light at or below the horizon draws the object and no shadow, and a frame of another
    /// size than the camera's is returned as it was.
    #[test]
    fn no_shadow_from_below_the_horizon_and_no_drawing_on_a_mismatched_frame() {
        let (camera, mesh, frame) = setup();
        let out = composite_lit(&camera, &mesh, DVec3::new(1.0, 0.0, -0.1), 0.4, Transfer::Srgb, &frame);
        let changed = out.pixels().zip(frame.pixels()).filter(|(a, b)| a != b).count();
        let (tx, ty) = pixel_of(&camera, DVec3::new(0.0, 0.0, 1.5));
        assert_ne!(out.get_pixel(tx, ty), frame.get_pixel(tx, ty));
        let lit = composite_lit(&camera, &mesh, DVec3::new(0.6, 0.3, 0.75).normalize(), 0.4, Transfer::Srgb, &frame);
        let changed_lit = lit.pixels().zip(frame.pixels()).filter(|(a, b)| a != b).count();
        assert!(changed_lit > changed + 50, "with a shadow {changed_lit} px, without {changed} px");
        let small = RgbImage::new(80, 60);
        assert_eq!(composite_lit(&camera, &mesh, DVec3::Z, 0.4, Transfer::Srgb, &small), small);
    }
}

//! A continuous score for umbra's own method (`--method umbra`): the fraction of each pixel
//! the shadow polygon covers, so that IoU varies smoothly with the light instead of in steps of
//! one pixel center.
//!
//! Coverage is exact along x (each span's two ends add their fractional part of a pixel, read
//! from per-row running sums of the mask's weights) and supersampled along y (`subrows` scan
//! lines per pixel row). A vertex crossing a scan line starts a span of length zero, so the
//! score is continuous in the light; its steps along y are 1/subrows of a pixel.
//!
//! The mask may be binary (M) or the estimator's gray confidence in [0, 1]; the IoU is then the
//! fuzzy one, Σ S·M / (Σ S + Σ M − Σ S·M). Pixels under the object's own image are don't-care:
//! they count neither in S nor in M (the object hides its shadow there whatever the light).
//!
//! The integer `CpuScorer` stays the reference of the thesis's method; this scorer only serves
//! umbra's method.

use glam::{DMat3, DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use super::raster::{clip_to_image, convex_hull, dehomogenize, scaled_shadow_point};
use super::CpuScorer;
use crate::scene::mesh::Mesh;

/// Scan lines per pixel row by default. Measured (docs/methods.md, "umbra's method"): 4 gives the same
/// recovered light as 8 within 0.002° on exact masks at 640 × 480, at half the cost.
pub const DEFAULT_SUBROWS: u32 = 4;

/// Fractional overlap of a direction's visible shadow with the mask, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SoftCounts {
    /// Σ S·M over visible pixels.
    pub inter: f64,
    /// Σ S: the visible shadow's area.
    pub shadow: f64,
    /// Σ M over visible pixels.
    pub mask: f64,
}

impl SoftCounts {
    /// Fuzzy IoU; 0 when both are empty.
    pub fn iou(&self) -> f64 {
        let union = self.shadow + self.mask - self.inter;
        if union <= 0.0 {
            0.0
        } else {
            self.inter / union
        }
    }
}

#[derive(Debug, Clone)]
enum Shape {
    /// Convex mesh: the shadow is the convex hull of the projected vertices.
    Convex(Vec<DVec3>),
    /// Any other mesh: the union of the projected (light-facing, when the mesh is closed)
    /// triangles.
    Triangles { triangles: Vec<[DVec3; 3]>, normals: Option<Vec<DVec3>> },
}

/// The continuous scorer of one view.
#[derive(Debug, Clone)]
pub struct SoftScorer {
    width: u32,
    height: u32,
    homography: DMat3,
    shape: Shape,
    /// Per row, `width + 1` running sums of mask weight over visible pixels.
    cum_hit: Vec<f64>,
    /// Per row, `width + 1` running counts of visible pixels.
    cum_vis: Vec<f64>,
    mask_total: f64,
    subrows: u32,
}

#[derive(Default)]
struct Scratch {
    ground: Vec<DVec2>,
    hull: Vec<DVec2>,
    poly: Vec<DVec3>,
    clip: Vec<DVec3>,
    pixels: Vec<DVec2>,
    left: Vec<f64>,
    right: Vec<f64>,
    spans: Vec<(u32, f64, f64)>,
}

impl SoftScorer {
    /// A scorer for the view of `cpu` (its camera homography and the object's own image) against
    /// `weights` (row-major, one per pixel, in [0, 1]: 1 = shadow).
    pub fn new(cpu: &CpuScorer, mesh: &Mesh, weights: &[f32], subrows: u32) -> SoftScorer {
        let (width, height) = (cpu.width, cpu.height);
        assert_eq!(weights.len(), (width * height) as usize, "weights and camera sizes differ");
        let object = cpu.object_image();
        let stride = width as usize + 1;
        let mut cum_hit = vec![0f64; stride * height as usize];
        let mut cum_vis = vec![0f64; stride * height as usize];
        let mut mask_total = 0.0;
        for y in 0..height as usize {
            let (mut hit, mut vis) = (0.0, 0.0);
            for x in 0..width as usize {
                let i = y * width as usize + x;
                if !object[i] {
                    let w = weights[i].clamp(0.0, 1.0) as f64;
                    hit += w;
                    vis += 1.0;
                }
                cum_hit[y * stride + x + 1] = hit;
                cum_vis[y * stride + x + 1] = vis;
            }
            mask_total += hit;
        }
        let shape = if mesh.is_convex() {
            Shape::Convex(mesh.vertices.clone())
        } else {
            let triangles = (0..mesh.triangles.len()).map(|t| mesh.triangle(t)).collect();
            Shape::Triangles { triangles, normals: mesh.outward_normals() }
        };
        SoftScorer {
            width,
            height,
            homography: cpu.homography,
            shape,
            cum_hit,
            cum_vis,
            mask_total,
            subrows: subrows.max(1),
        }
    }

    /// Σ M over visible pixels.
    pub fn mask_total(&self) -> f64 {
        self.mask_total
    }

    /// The fractional counts of one direction (z ≤ 0: no shadow).
    pub fn score(&self, light: DVec3) -> SoftCounts {
        self.score_with(light, &mut Scratch::default())
    }

    /// Fractional counts of many directions, in parallel.
    pub fn score_batch(&self, directions: &[DVec3]) -> Vec<SoftCounts> {
        directions.par_iter().with_min_len(16).map_init(Scratch::default, |s, v| self.score_with(*v, s)).collect()
    }

    fn score_with(&self, light: DVec3, s: &mut Scratch) -> SoftCounts {
        let empty = SoftCounts { inter: 0.0, shadow: 0.0, mask: self.mask_total };
        if !(light.is_finite() && light.z > 1e-12) {
            return empty;
        }
        let light = light.normalize();
        s.spans.clear();
        match &self.shape {
            Shape::Convex(vertices) => {
                s.ground.clear();
                s.ground.extend(vertices.iter().map(|p| scaled_shadow_point(*p, light)));
                let mut ground = std::mem::take(&mut s.ground);
                convex_hull(&mut ground, &mut s.hull);
                s.ground = ground;
                let hull = std::mem::take(&mut s.hull);
                self.polygon_spans(&hull, light.z, s);
                s.hull = hull;
            }
            Shape::Triangles { triangles, normals } => {
                let mut tri = [DVec2::ZERO; 3];
                for (t, corners) in triangles.iter().enumerate() {
                    if let Some(normals) = normals {
                        if normals[t].dot(light) <= 0.0 {
                            continue;
                        }
                    }
                    for (k, p) in corners.iter().enumerate() {
                        tri[k] = scaled_shadow_point(*p, light);
                    }
                    self.polygon_spans(&tri, light.z, s);
                }
                // Union of the triangles' spans per scan line.
                s.spans.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
                let mut merged: Vec<(u32, f64, f64)> = Vec::with_capacity(s.spans.len());
                for &(k, x0, x1) in &s.spans {
                    match merged.last_mut() {
                        Some(last) if last.0 == k && x0 <= last.2 => last.2 = last.2.max(x1),
                        _ => merged.push((k, x0, x1)),
                    }
                }
                s.spans = merged;
            }
        }
        let stride = self.width as usize + 1;
        let (mut inter, mut shadow) = (0.0, 0.0);
        for &(k, x0, x1) in &s.spans {
            let row = (k / self.subrows) as usize;
            let base = row * stride;
            inter += self.running(&self.cum_hit, base, x1) - self.running(&self.cum_hit, base, x0);
            shadow += self.running(&self.cum_vis, base, x1) - self.running(&self.cum_vis, base, x0);
        }
        let scale = 1.0 / self.subrows as f64;
        SoftCounts { inter: inter * scale, shadow: shadow * scale, mask: self.mask_total }
    }

    /// The running sum of a row up to the real abscissa x (linear inside a pixel).
    #[inline]
    fn running(&self, cum: &[f64], base: usize, x: f64) -> f64 {
        let w = self.width as f64;
        let x = x.clamp(0.0, w);
        let i = (x.floor() as usize).min(self.width as usize - 1);
        let f = x - i as f64;
        let lo = cum[base + i];
        lo + f * (cum[base + i + 1] - lo)
    }

    /// Appends the spans (scan line, x0, x1) of a convex ground polygon (homogeneous weight w).
    fn polygon_spans(&self, ground: &[DVec2], w: f64, s: &mut Scratch) {
        s.poly.clear();
        s.poly.extend(ground.iter().map(|g| self.homography * DVec3::new(g.x, g.y, w)));
        clip_to_image(&mut s.poly, &mut s.clip, self.width as f64, self.height as f64);
        dehomogenize(&s.poly, &mut s.pixels);
        let poly = &s.pixels;
        if poly.len() < 3 {
            return;
        }
        let k = self.subrows as f64;
        let lines = (self.height * self.subrows) as i64;
        let (ymin, ymax) =
            poly.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
        // Scan line l sits at y = (l + 0.5) / k.
        let lo = ((ymin * k - 0.5).ceil().max(0.0)) as i64;
        let hi = ((ymax * k - 0.5).ceil().min(lines as f64)) as i64;
        if hi <= lo {
            return;
        }
        let n = (hi - lo) as usize;
        s.left.clear();
        s.left.resize(n, f64::INFINITY);
        s.right.clear();
        s.right.resize(n, f64::NEG_INFINITY);
        for e in 0..poly.len() {
            let (a, b) = (poly[e], poly[(e + 1) % poly.len()]);
            if a.y == b.y {
                continue;
            }
            let (top, bottom) = if a.y < b.y { (a, b) } else { (b, a) };
            let first = ((top.y * k - 0.5).ceil() as i64).max(lo);
            let last = ((bottom.y * k - 0.5).ceil() as i64).min(hi);
            let slope = (bottom.x - top.x) / (bottom.y - top.y);
            for l in first..last {
                let y = (l as f64 + 0.5) / k;
                let x = top.x + (y - top.y) * slope;
                let i = (l - lo) as usize;
                s.left[i] = s.left[i].min(x);
                s.right[i] = s.right[i].max(x);
            }
        }
        for i in 0..n {
            if s.left[i] < s.right[i] {
                s.spans.push(((lo as usize + i) as u32, s.left[i], s.right[i]));
            }
        }
    }
}

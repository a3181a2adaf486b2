//! The cap heatmap of thesis figure 7: each cap's m × n IoU grid as a polar image seen from
//! above (φ from the cap's center outward, linear in the radius; θ counter-clockwise from the
//! frame's i axis, which points right, toward j, which points up), colored by IoU, with the
//! sector descent's chosen sectors outlined level by level, the best sample marked and the
//! true light marked where it lies inside the cap. One panel per cap, left to right.
//!
//! Sample (a, b) sits at φ = (a+1)·α/m, θ = 2π(b+1)/n and is drawn over the cell
//! φ ∈ (a·α/m, (a+1)·α/m], θ ∈ (2πb/n, 2π(b+1)/n]; a sector's sample range [a0, a1) × [b0, b1)
//! is then the region φ ∈ [a0·α/m, a1·α/m], θ ∈ [2πb0/n, 2πb1/n] — the boundaries `next_cap`
//! measures the next cap's radius to.

use std::f64::consts::TAU;

use glam::DVec3;
use image::{Rgb, RgbImage};
use plotters::prelude::*;

use super::charts::{self, text};
use crate::base::angle_between;
use crate::search::cap::{cap_frame, ChosenSector};
use crate::search::SearchEvent;
use crate::Result;

/// One scored cap, as the search reported it.
#[derive(Debug, Clone)]
pub struct CapGrid {
    pub index: usize,
    pub center: DVec3,
    pub alpha_rad: f64,
    pub m: usize,
    pub n: usize,
    /// IoU per sample, ring-major.
    pub iou: Vec<f32>,
    /// Index of the best sample.
    pub best: usize,
    pub sectors: Vec<ChosenSector>,
}

/// Collects `CapScored` and `SectorChosen` events.
#[derive(Debug, Default)]
pub struct CapCollector {
    pub caps: Vec<CapGrid>,
}

impl CapCollector {
    pub fn observe(&mut self, event: &SearchEvent) {
        match event {
            SearchEvent::CapScored { cap, center, alpha_rad, m, n, counts, best, .. } => self.caps.push(CapGrid {
                index: *cap,
                center: *center,
                alpha_rad: *alpha_rad,
                m: *m,
                n: *n,
                iou: counts.iter().map(|c| c.iou() as f32).collect(),
                best: *best,
                sectors: Vec::new(),
            }),
            SearchEvent::SectorChosen { cap, sector, .. } => {
                if let Some(c) = self.caps.iter_mut().find(|c| c.index == *cap) {
                    c.sectors.push(*sector);
                }
            }
            _ => {}
        }
    }
}

/// Viridis, sampled at 9 stops and interpolated linearly.
pub fn viridis(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 44.0, 122.0],
        [59.0, 81.0, 139.0],
        [44.0, 113.0, 142.0],
        [33.0, 144.0, 141.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |c: usize| (STOPS[i][c] * (1.0 - f) + STOPS[i + 1][c] * f).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// Outline colors of the descent's levels (level 0 first).
pub const LEVEL_COLORS: [[u8; 3]; 6] =
    [[255, 255, 255], [255, 60, 200], [255, 150, 0], [0, 230, 255], [255, 40, 40], [150, 255, 150]];
const BEST_COLOR: [u8; 3] = [255, 255, 255];
const TRUTH_COLOR: [u8; 3] = [255, 30, 30];

/// Radius of a cap's disc in pixels.
const DISC: u32 = 170;
const PANEL_W: u32 = 2 * DISC + 150;
const PANEL_H: u32 = 2 * DISC + 150;
const HEADER: u32 = 34;

/// Draws every cap of one search side by side; `title` goes on top.
pub fn render(caps: &[CapGrid], truth: Option<DVec3>, title: &str) -> Result<RgbImage> {
    let width = PANEL_W * caps.len().max(1) as u32;
    let height = PANEL_H + HEADER;
    let mut img = RgbImage::from_pixel(width, height, Rgb([255, 255, 255]));
    for (k, cap) in caps.iter().enumerate() {
        let x0 = k as u32 * PANEL_W;
        paint_disc(&mut img, cap, x0 + 20 + DISC, HEADER + 36 + DISC);
    }
    charts::draw(&mut img, "heatmap", |root| {
        text(root, title, (10, 8), 18.0, &BLACK)?;
        for (k, cap) in caps.iter().enumerate() {
            let x0 = (k as u32 * PANEL_W) as i32;
            let (cx, cy) = ((x0 as u32 + 20 + DISC) as i32, (HEADER + 36 + DISC) as i32);
            let (lo, hi) = range(&cap.iou);
            let best_iou = cap.iou.get(cap.best).copied().unwrap_or(0.0);
            text(
                root,
                &format!(
                    "cap {} of {}: α {:.3}°, {} × {}, best IoU {:.4}",
                    cap.index + 1,
                    caps.len(),
                    cap.alpha_rad.to_degrees(),
                    cap.m,
                    cap.n,
                    best_iou
                ),
                (x0 + 20, HEADER as i32 + 6),
                15.0,
                &BLACK,
            )?;
            for (level, s) in cap.sectors.iter().enumerate() {
                let c = LEVEL_COLORS[level % LEVEL_COLORS.len()];
                let path = sector_outline(cap, s, cx, cy);
                root.draw(&PathElement::new(path, ShapeStyle::from(RGBColor(c[0], c[1], c[2])).stroke_width(2)))?;
            }
            if let Some(t) = truth {
                let (i, j, _) = cap_frame(cap.center);
                let phi = angle_between(cap.center, t);
                if phi <= cap.alpha_rad {
                    let theta = t.dot(j).atan2(t.dot(i)).rem_euclid(TAU);
                    let (tx, ty) = polar_to_px(cap, phi, theta, cx, cy);
                    let style =
                        ShapeStyle::from(RGBColor(TRUTH_COLOR[0], TRUTH_COLOR[1], TRUTH_COLOR[2])).stroke_width(2);
                    root.draw(&PathElement::new(vec![(tx - 7, ty - 7), (tx + 7, ty + 7)], style))?;
                    root.draw(&PathElement::new(vec![(tx - 7, ty + 7), (tx + 7, ty - 7)], style))?;
                }
            }
            // The best sample: a white ring with a dark center.
            let (a, b) = (cap.best / cap.n.max(1), cap.best % cap.n.max(1));
            let p = polar_to_px(
                cap,
                (a + 1) as f64 * cap.alpha_rad / cap.m as f64,
                TAU * (b + 1) as f64 / cap.n as f64,
                cx,
                cy,
            );
            root.draw(&Circle::new(
                p,
                6,
                ShapeStyle::from(RGBColor(BEST_COLOR[0], BEST_COLOR[1], BEST_COLOR[2])).stroke_width(2),
            ))?;
            root.draw(&Circle::new(p, 2, BLACK.filled()))?;
            // Color bar.
            let bx = x0 + 20 + 2 * DISC as i32 + 24;
            let (by0, by1) = (cy - DISC as i32, cy + DISC as i32);
            for y in by0..=by1 {
                let t = (by1 - y) as f64 / (by1 - by0) as f64;
                let c = viridis(t);
                root.draw(&PathElement::new(vec![(bx, y), (bx + 16, y)], RGBColor(c[0], c[1], c[2])))?;
            }
            text(root, &format!("{hi:.4}"), (bx + 20, by0 - 6), 13.0, &BLACK)?;
            text(root, &format!("{lo:.4}"), (bx + 20, by1 - 8), 13.0, &BLACK)?;
            text(root, "IoU", (bx, by1 + 8), 13.0, &BLACK)?;
            // Legend.
            let ly = cy + DISC as i32 + 22;
            let mut lx = x0 + 20;
            for level in 0..cap.sectors.len() {
                let c = LEVEL_COLORS[level % LEVEL_COLORS.len()];
                root.draw(&Rectangle::new([(lx, ly + 2), (lx + 14, ly + 12)], RGBColor(c[0], c[1], c[2]).filled()))?;
                root.draw(&Rectangle::new([(lx, ly + 2), (lx + 14, ly + 12)], BLACK))?;
                text(root, &format!("level {}", level + 1), (lx + 18, ly), 13.0, &BLACK)?;
                lx += 78;
            }
            let ly = ly + 20;
            root.draw(&Circle::new((x0 + 27, ly + 7), 5, BLACK.stroke_width(2)))?;
            text(root, "best sample", (x0 + 38, ly), 13.0, &BLACK)?;
            if truth.is_some() {
                let style = ShapeStyle::from(RGBColor(TRUTH_COLOR[0], TRUTH_COLOR[1], TRUTH_COLOR[2])).stroke_width(2);
                root.draw(&PathElement::new(vec![(x0 + 132, ly + 2), (x0 + 142, ly + 12)], style))?;
                root.draw(&PathElement::new(vec![(x0 + 132, ly + 12), (x0 + 142, ly + 2)], style))?;
                text(root, "truth (when inside the cap)", (x0 + 148, ly), 13.0, &BLACK)?;
            }
        }
        Ok(())
    })?;
    Ok(img)
}

fn range(values: &[f32]) -> (f64, f64) {
    let lo = values.iter().copied().fold(f32::INFINITY, f32::min) as f64;
    let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
    if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

fn polar_to_px(cap: &CapGrid, phi: f64, theta: f64, cx: i32, cy: i32) -> (i32, i32) {
    let rho = phi / cap.alpha_rad * DISC as f64;
    ((cx as f64 + rho * theta.cos()).round() as i32, (cy as f64 - rho * theta.sin()).round() as i32)
}

/// Paints the cap's IoU over a disc of radius `DISC` around (cx, cy).
fn paint_disc(img: &mut RgbImage, cap: &CapGrid, cx: u32, cy: u32) {
    if cap.m == 0 || cap.n == 0 || cap.iou.len() != cap.m * cap.n {
        return;
    }
    let (lo, hi) = range(&cap.iou);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let r = DISC as i64;
    for dy in -r..=r {
        for dx in -r..=r {
            let rho = ((dx * dx + dy * dy) as f64).sqrt();
            if rho > r as f64 {
                continue;
            }
            let phi_frac = rho / r as f64; // φ / α
            let theta = (-(dy as f64)).atan2(dx as f64).rem_euclid(TAU);
            let a = ((phi_frac * cap.m as f64).ceil() as usize).clamp(1, cap.m) - 1;
            let b = ((theta / TAU * cap.n as f64).ceil() as usize + cap.n - 1) % cap.n;
            let v = cap.iou[a * cap.n + b] as f64;
            let (x, y) = (cx as i64 + dx, cy as i64 + dy);
            if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                img.put_pixel(x as u32, y as u32, Rgb(viridis((v - lo) / span)));
            }
        }
    }
}

/// The outline of a sector: the inner arc, the outer arc and the two radial edges.
fn sector_outline(cap: &CapGrid, s: &ChosenSector, cx: i32, cy: i32) -> Vec<(i32, i32)> {
    let phi = |b: usize| cap.alpha_rad * b as f64 / cap.m as f64;
    let theta = |b: usize| TAU * b as f64 / cap.n as f64;
    let (p0, p1) = (phi(s.sector.phi.0), phi(s.sector.phi.1));
    let (t0, t1) = (theta(s.sector.theta.0), theta(s.sector.theta.1));
    let steps = 64;
    let mut path = Vec::with_capacity(2 * steps + 3);
    for k in 0..=steps {
        path.push(polar_to_px(cap, p1, t0 + (t1 - t0) * k as f64 / steps as f64, cx, cy));
    }
    for k in (0..=steps).rev() {
        path.push(polar_to_px(cap, p0, t0 + (t1 - t0) * k as f64 / steps as f64, cx, cy));
    }
    path.push(polar_to_px(cap, p1, t0, cx, cy));
    path
}

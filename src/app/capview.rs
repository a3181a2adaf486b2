//! The cap view (thesis figure 7): the IoU of every sample of a cap as a polar heatmap, φ
//! radial from the cap center and θ angular from the cap's i axis (counterclockwise), with the
//! sectors the descent chose drawn level by level, the best sample, the next cap and the truth
//! when it is known. Beside it, the best IoU against the evaluations spent.

use egui::{Color32, ColorImage, Pos2, Rect, Sense, Shape, Stroke, TextureHandle, Vec2};
use glam::DVec3;

use super::worker::CapData;
use crate::base::angle_between;
use crate::search::cap::{cap_frame, ChosenSector};

/// Pixels per side of the heatmap texture.
const SIDE: usize = 320;

/// A cap as the view keeps it: its samples' IoU and what the descent chose.
pub struct CapPlot {
    pub data: CapData,
    pub ious: Vec<f64>,
    pub sectors: Vec<ChosenSector>,
    texture: Option<TextureHandle>,
    pub min_iou: f64,
    pub max_iou: f64,
}

impl CapPlot {
    pub fn new(data: CapData) -> CapPlot {
        let ious: Vec<f64> = data.counts.iter().map(|c| c.iou()).collect();
        let (min_iou, max_iou) =
            ious.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        CapPlot { data, ious, sectors: Vec::new(), texture: None, min_iou, max_iou }
    }

    /// The sample under polar position (ρ in [0, 1] of the cap radius, θ in radians).
    fn sample_at(&self, rho: f64, theta: f64) -> Option<usize> {
        let (m, n) = (self.data.m, self.data.n);
        if !(0.0..=1.0 + 0.5 / m as f64).contains(&rho) {
            return None;
        }
        // Sample (a, b) sits at φ = (a + 1)α/m, θ = 2π(b + 1)/n; its cell is centered there.
        let a = ((rho * m as f64 - 0.5).floor().max(0.0) as usize).min(m - 1);
        let t = theta.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU * n as f64 - 0.5;
        let b = (t.floor() as i64).rem_euclid(n as i64) as usize;
        Some(a * n + b)
    }

    fn heatmap(&self) -> ColorImage {
        let mut img = ColorImage::filled([SIDE, SIDE], Color32::TRANSPARENT);
        let range = (self.max_iou - self.min_iou).max(1e-12);
        let half = SIDE as f64 / 2.0;
        for y in 0..SIDE {
            for x in 0..SIDE {
                let dx = (x as f64 + 0.5 - half) / half;
                let dy = (y as f64 + 0.5 - half) / half;
                let rho = dx.hypot(dy);
                // Screen y grows downward; θ grows counterclockwise as in the thesis's figure.
                if let Some(i) = self.sample_at(rho, (-dy).atan2(dx)) {
                    img.pixels[y * SIDE + x] = viridis((self.ious[i] - self.min_iou) / range);
                }
            }
        }
        img
    }

    /// Polar position (ρ ∈ [0, 1], θ) of a direction in this cap's frame.
    pub fn polar(&self, v: DVec3) -> (f64, f64) {
        let (i, j, _) = cap_frame(self.data.center);
        let phi = angle_between(self.data.center, v);
        (phi / self.data.alpha_rad, v.dot(j).atan2(v.dot(i)))
    }
}

/// A perceptually ordered color map (viridis, polynomial fit), t in [0, 1].
pub fn viridis(t: f64) -> Color32 {
    let t = t.clamp(0.0, 1.0);
    let c0 = [0.2777, 0.0054, 0.3341];
    let c1 = [0.1050, 1.4046, 1.3846];
    let c2 = [-0.3309, 0.2148, 0.0951];
    let c3 = [-4.6342, -5.7991, -19.3324];
    let c4 = [6.2283, 14.1799, 56.6906];
    let c5 = [4.7764, -13.7451, -65.3530];
    let c6 = [-5.4355, 4.6459, 26.3124];
    let ch = |k: usize| {
        let v = c0[k] + t * (c1[k] + t * (c2[k] + t * (c3[k] + t * (c4[k] + t * (c5[k] + t * c6[k])))));
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    Color32::from_rgb(ch(0), ch(1), ch(2))
}

/// Draws the cap's heatmap, sectors and marks; returns the sample under the pointer.
pub fn show_cap(ui: &mut egui::Ui, plot: &mut CapPlot, truth: Option<DVec3>, size: f32) -> Option<usize> {
    if plot.texture.is_none() {
        let image = plot.heatmap();
        plot.texture = Some(ui.ctx().load_texture(format!("cap {}", plot.data.cap), image, Default::default()));
    }
    let Some(texture) = plot.texture.clone() else { return None };
    let (rect, response) = ui.allocate_exact_size(Vec2::splat(size), Sense::hover());
    let painter = ui.painter_at(rect.expand(2.0));
    painter.image(texture.id(), rect, Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)), Color32::WHITE);
    let center = rect.center();
    let radius = size / 2.0;
    let at = |rho: f64, theta: f64| center + Vec2::new(theta.cos() as f32, -theta.sin() as f32) * (rho as f32 * radius);
    painter.circle_stroke(center, radius, Stroke::new(1.0, Color32::from_gray(140)));

    // Sectors, level by level, brighter as they deepen.
    let (m, n) = (plot.data.m as f64, plot.data.n as f64);
    for (level, chosen) in plot.sectors.iter().enumerate() {
        let s = chosen.sector;
        let (r0, r1) = ((s.phi.0 as f64 + 0.5) / m, (s.phi.1 as f64 + 0.5) / m);
        let (t0, t1) = (
            (s.theta.0 as f64 + 0.5) / n * std::f64::consts::TAU,
            (s.theta.1 as f64 + 0.5) / n * std::f64::consts::TAU,
        );
        let steps = 48;
        let mut outline: Vec<Pos2> = (0..=steps).map(|k| at(r1, t0 + (t1 - t0) * k as f64 / steps as f64)).collect();
        outline.extend((0..=steps).rev().map(|k| at(r0, t0 + (t1 - t0) * k as f64 / steps as f64)));
        let shade = (120 + 135 * (level + 1) / plot.sectors.len().max(1)) as u8;
        painter.add(Shape::closed_line(outline, Stroke::new(2.0, Color32::from_rgb(255, shade, shade))));
    }
    let best = plot.data.samples[plot.data.best];
    let (rb, tb) = plot.polar(best);
    painter.circle_stroke(at(rb, tb), 5.0, Stroke::new(2.0, Color32::WHITE));
    if let Some(t) = truth {
        let (rt, tt) = plot.polar(t);
        if rt <= 1.05 {
            let p = at(rt, tt);
            painter.line_segment(
                [p - Vec2::new(6.0, 0.0), p + Vec2::new(6.0, 0.0)],
                Stroke::new(2.0, Color32::from_rgb(255, 80, 200)),
            );
            painter.line_segment(
                [p - Vec2::new(0.0, 6.0), p + Vec2::new(0.0, 6.0)],
                Stroke::new(2.0, Color32::from_rgb(255, 80, 200)),
            );
        }
    }
    response.hover_pos().and_then(|p| {
        let d = (p - center) / radius;
        plot.sample_at((d.x as f64).hypot(d.y as f64), (-d.y as f64).atan2(d.x as f64))
    })
}

/// A color bar from the cap's lowest to its highest IoU.
pub fn color_bar(ui: &mut egui::Ui, min: f64, max: f64, width: f32) {
    let (rect, _) = ui.allocate_exact_size(Vec2::new(width, 12.0), Sense::hover());
    let painter = ui.painter_at(rect);
    let steps = 64;
    for k in 0..steps {
        let x0 = rect.left() + rect.width() * k as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (k + 1) as f32 / steps as f32;
        painter.rect_filled(
            Rect::from_min_max(Pos2::new(x0, rect.top()), Pos2::new(x1, rect.bottom())),
            0.0,
            viridis(k as f64 / (steps - 1) as f64),
        );
    }
    ui.horizontal(|ui| {
        ui.label(format!("IoU {min:.4}"));
        ui.add_space((width - 150.0).max(0.0));
        ui.label(format!("{max:.4}"));
    });
}

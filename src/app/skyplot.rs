//! The sky of the marker frame seen from above: a disk with the zenith at its center and the
//! horizon on its rim, azimuth counterclockwise from +x (to the right), elevation linear in
//! the radius. The light gizmo drags a light around it; the candidates view splats every
//! candidate direction on it colored by IoU, with the caps' outlines.

use egui::{Color32, ColorImage, Pos2, Rect, Sense, Shape, Stroke, Vec2};
use glam::{DVec2, DVec3};

use super::capview::viridis;
use crate::search::cap::cap_direction;

/// Disk coordinates (x right, y up, |p| ≤ 1 above the horizon) of a direction.
pub fn to_disk(v: DVec3) -> DVec2 {
    let az = v.y.atan2(v.x);
    let el = v.z.atan2(v.x.hypot(v.y));
    let rho = 1.0 - el / std::f64::consts::FRAC_PI_2;
    DVec2::new(rho * az.cos(), rho * az.sin())
}

/// The direction at disk coordinates; points past the rim clamp to just above the horizon.
pub fn from_disk(p: DVec2) -> DVec3 {
    let rho = p.length().min(1.0 - 1e-4);
    let el = (1.0 - rho) * std::f64::consts::FRAC_PI_2;
    let az = p.y.atan2(p.x);
    DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
}

fn screen(rect: Rect, p: DVec2) -> Pos2 {
    rect.center() + Vec2::new(p.x as f32, -p.y as f32) * (rect.width() / 2.0)
}

fn disk(rect: Rect, p: Pos2) -> DVec2 {
    let d = (p - rect.center()) / (rect.width() / 2.0);
    DVec2::new(d.x as f64, -d.y as f64)
}

fn grid(painter: &egui::Painter, rect: Rect) {
    let c = rect.center();
    let r = rect.width() / 2.0;
    for el in [0.0f32, 30.0, 60.0] {
        painter.circle_stroke(c, r * (1.0 - el / 90.0), Stroke::new(1.0, Color32::from_gray(80)));
    }
    for k in 0..4 {
        let a = k as f32 * std::f32::consts::FRAC_PI_2;
        painter.line_segment([c, c + Vec2::new(a.cos(), -a.sin()) * r], Stroke::new(1.0, Color32::from_gray(60)));
    }
    let font = egui::FontId::proportional(11.0);
    painter.text(c + Vec2::new(r - 2.0, -2.0), egui::Align2::RIGHT_BOTTOM, "+x", font.clone(), Color32::GRAY);
    painter.text(c + Vec2::new(2.0, -r + 2.0), egui::Align2::LEFT_TOP, "+y", font, Color32::GRAY);
}

fn draw_marks(painter: &egui::Painter, rect: Rect, marks: &[Mark]) {
    for m in marks {
        let p = screen(rect, to_disk(m.light));
        painter.circle_stroke(p, 5.0, Stroke::new(2.0, m.color));
        let font = egui::FontId::proportional(11.0);
        painter.text(p + Vec2::new(7.0, 0.0), egui::Align2::LEFT_CENTER, m.name, font, m.color);
    }
}

/// A mark on the sky: a direction, its color and its name.
pub struct Mark<'a> {
    pub light: DVec3,
    pub color: Color32,
    pub name: &'a str,
}

/// What the gizmo did this frame.
#[derive(Debug, Default, Clone, Copy)]
pub struct GizmoResponse {
    pub drag_started: bool,
    /// The light under the pointer while dragging (or at a click).
    pub light: Option<DVec3>,
}

/// The light gizmo: drag (or click) anywhere on the disk to place the light there.
pub fn light_gizmo(ui: &mut egui::Ui, light: DVec3, marks: &[Mark], size: f32) -> GizmoResponse {
    let (rect, response) = ui.allocate_exact_size(Vec2::splat(size), Sense::click_and_drag());
    let response = response.on_hover_text("Drag to set the light: center = zenith, rim = horizon");
    let painter = ui.painter_at(rect.expand(1.0));
    painter.circle_filled(rect.center(), size / 2.0, Color32::from_gray(30));
    grid(&painter, rect);
    draw_marks(&painter, rect, marks);
    let p = screen(rect, to_disk(light));
    painter.line_segment([rect.center(), p], Stroke::new(1.5, Color32::from_rgb(255, 210, 40)));
    painter.circle_filled(p, 6.0, Color32::from_rgb(255, 210, 40));
    let mut out = GizmoResponse { drag_started: response.drag_started() || response.clicked(), light: None };
    if response.dragged() || response.clicked() {
        if let Some(pos) = response.interact_pointer_pos() {
            out.light = Some(from_disk(disk(rect, pos)));
        }
    }
    out
}

/// Every candidate direction splatted on the sky (highest IoU per texel), IoU normalized to
/// the candidates' range.
pub fn candidates_image(directions: &[DVec3], ious: &[f64], side: usize) -> ColorImage {
    let mut best = vec![f64::NEG_INFINITY; side * side];
    for (v, &iou) in directions.iter().zip(ious) {
        let d = to_disk(*v);
        let x = ((d.x + 1.0) / 2.0 * side as f64).floor();
        let y = ((1.0 - d.y) / 2.0 * side as f64).floor();
        if x >= 0.0 && y >= 0.0 && (x as usize) < side && (y as usize) < side {
            let i = y as usize * side + x as usize;
            best[i] = best[i].max(iou);
        }
    }
    let (lo, hi) = ious.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let range = (hi - lo).max(1e-12);
    let mut img = ColorImage::filled([side, side], Color32::TRANSPARENT);
    for (px, b) in img.pixels.iter_mut().zip(&best) {
        if b.is_finite() {
            *px = viridis((b - lo) / range);
        }
    }
    img
}

/// The color of the 90 % bound on the plots.
pub const BOUND_COLOR: Color32 = Color32::from_rgb(80, 220, 255);

/// The directions `radius_rad` from `center`, as a closed ring (`count` + 1 points).
pub fn bound_ring(center: DVec3, radius_rad: f64, count: usize) -> Vec<DVec3> {
    (0..=count).map(|k| cap_direction(center, radius_rad, k as f64 / count as f64 * std::f64::consts::TAU)).collect()
}

/// A 90 % bound (center, radius in radians) as its ring on the sky, the part above the horizon.
fn draw_bound(painter: &egui::Painter, rect: Rect, center: DVec3, radius: f64, width: f32) {
    let ring: Vec<Pos2> =
        bound_ring(center, radius, 96).into_iter().filter(|v| v.z > 0.0).map(|v| screen(rect, to_disk(v))).collect();
    painter.add(Shape::line(ring, Stroke::new(width, BOUND_COLOR)));
}

/// The candidates on the sky with the caps' outlines, the answer's 90 % bound (center and
/// radius in radians) and marks.
pub fn show_sky(
    ui: &mut egui::Ui,
    texture: Option<&egui::TextureHandle>,
    caps: &[(DVec3, f64)],
    bound: Option<(DVec3, f64)>,
    marks: &[Mark],
    size: f32,
) {
    let (rect, _) = ui.allocate_exact_size(Vec2::splat(size), Sense::hover());
    let painter = ui.painter_at(rect.expand(1.0));
    painter.circle_filled(rect.center(), size / 2.0, Color32::from_gray(20));
    if let Some(t) = texture {
        painter.image(t.id(), rect, Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)), Color32::WHITE);
    }
    grid(&painter, rect);
    for &(center, alpha) in caps {
        let outline: Vec<Pos2> = (0..=72)
            .map(|k| cap_direction(center, alpha, k as f64 / 72.0 * std::f64::consts::TAU))
            .filter(|v| v.z > 0.0)
            .map(|v| screen(rect, to_disk(v)))
            .collect();
        painter.add(Shape::line(outline, Stroke::new(1.5, Color32::from_rgb(255, 120, 120))));
    }
    if let Some((center, radius)) = bound {
        draw_bound(&painter, rect, center, radius, 2.0);
    }
    draw_marks(&painter, rect, marks);
}

/// The color of a stream's filtered track, and of its frames' own estimates.
pub const TRACK_COLOR: Color32 = Color32::from_rgb(255, 210, 40);
pub const FRAME_COLOR: Color32 = Color32::from_rgb(150, 150, 170);

/// A stream's light on the whole sky: the filtered track as a line, each frame's own estimate
/// as a dot, and the current light with its 90 % bound (center, radius in radians).
pub fn show_track(ui: &mut egui::Ui, filtered: &[DVec3], measured: &[DVec3], current: Option<(DVec3, f64)>, size: f32) {
    let (rect, _) = ui.allocate_exact_size(Vec2::splat(size), Sense::hover());
    let painter = ui.painter_at(rect.expand(1.0));
    painter.circle_filled(rect.center(), size / 2.0, Color32::from_gray(20));
    grid(&painter, rect);
    for v in measured {
        painter.circle_filled(screen(rect, to_disk(*v)), 1.5, FRAME_COLOR);
    }
    let line: Vec<Pos2> = filtered.iter().map(|v| screen(rect, to_disk(*v))).collect();
    painter.add(Shape::line(line, Stroke::new(1.5, TRACK_COLOR)));
    if let Some((center, radius)) = current {
        draw_bound(&painter, rect, center, radius, 1.5);
        painter.circle_filled(screen(rect, to_disk(center)), 4.0, TRACK_COLOR);
    }
}

/// Degrees east (azimuth growing, scaled by the cosine of the elevation) and north (elevation
/// growing) of `center`: the sky near a light, flattened.
pub fn offset_deg(center: DVec3, v: DVec3) -> DVec2 {
    let (az0, el0) = crate::base::azimuth_elevation_deg(center);
    let (az, el) = crate::base::azimuth_elevation_deg(v);
    let daz = (az - az0 + 540.0).rem_euclid(360.0) - 180.0;
    DVec2::new(daz * el0.to_radians().cos(), el - el0)
}

/// The track near the current light `center`: a square `extent_deg` on a side, the frames'
/// estimates, the filtered track, and the 90 % bound (radians) as a circle, with a scale bar.
pub fn show_track_zoomed(
    ui: &mut egui::Ui,
    center: DVec3,
    extent_deg: f64,
    filtered: &[DVec3],
    measured: &[DVec3],
    radius90_rad: f64,
    size: f32,
) {
    let (rect, _) = ui.allocate_exact_size(Vec2::splat(size), Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 4.0, Color32::from_gray(20));
    let scale = size as f64 / extent_deg;
    let at = |v: DVec3| {
        let d = offset_deg(center, v) * scale;
        rect.center() + Vec2::new(d.x as f32, -d.y as f32)
    };
    let faint = Stroke::new(1.0, Color32::from_gray(60));
    painter.line_segment([rect.center_top(), rect.center_bottom()], faint);
    painter.line_segment([rect.left_center(), rect.right_center()], faint);
    for v in measured {
        let p = at(*v);
        if rect.contains(p) {
            painter.circle_filled(p, 2.0, FRAME_COLOR);
        }
    }
    let line: Vec<Pos2> = filtered.iter().map(|v| at(*v)).collect();
    painter.add(Shape::line(line, Stroke::new(1.5, TRACK_COLOR)));
    painter.circle_stroke(rect.center(), (radius90_rad.to_degrees() * scale) as f32, Stroke::new(1.5, BOUND_COLOR));
    painter.circle_filled(rect.center(), 3.5, TRACK_COLOR);
    // A scale bar of a round number of degrees, about a quarter of the side.
    let bar = nice_step(extent_deg / 4.0);
    let y = rect.bottom() - 10.0;
    let x0 = rect.left() + 10.0;
    let x1 = x0 + (bar * scale) as f32;
    painter.line_segment([Pos2::new(x0, y), Pos2::new(x1, y)], Stroke::new(2.0, Color32::GRAY));
    let font = egui::FontId::proportional(11.0);
    painter.text(Pos2::new(x1 + 4.0, y), egui::Align2::LEFT_CENTER, format!("{bar}°"), font.clone(), Color32::GRAY);
    painter.text(
        rect.right_top() + Vec2::new(-4.0, 4.0),
        egui::Align2::RIGHT_TOP,
        "up: elevation, right: azimuth",
        font,
        Color32::GRAY,
    );
}

/// 1, 2 or 5 times a power of ten, at most `x`.
fn nice_step(x: f64) -> f64 {
    let p = 10f64.powf(x.max(1e-6).log10().floor());
    [5.0, 2.0, 1.0].into_iter().map(|m| m * p).find(|s| *s <= x).unwrap_or(p)
}

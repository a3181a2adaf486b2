//! The viewport: the frame with the virtual object and its shadow, drawn through a wgpu paint
//! callback (`gpu`), and egui shapes on top for what must stay crisp at any zoom: points A and
//! B, the marker axes, the light arrow and the annotation marks. Zoom with the wheel (around
//! the cursor), pan by dragging, double-click to fit.
//!
//! All geometry is projected here on the CPU with the scene's camera in f64, the same
//! `Camera` the scorer uses, so what the viewport shows is what the numbers measure.

pub mod gpu;

use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};
use glam::{DVec2, DVec3};

use crate::report::overlay::{FN_COLOR, FP_COLOR, TP_COLOR};
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;
pub use gpu::{GeometryVertex, Texture, ViewportPaint, ViewportRenderer};

/// The layers a user can switch on and off.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layers {
    pub object: bool,
    pub cast_shadow: bool,
    pub mask: bool,
    pub visible_shadow: bool,
    pub tp_fn_fp: bool,
    pub points_a: bool,
    pub points_b: bool,
    pub axes: bool,
    pub light_arrow: bool,
    /// The spread of shadows at the edge of the answer's 90 % bound.
    pub bound_spread: bool,
}

impl Default for Layers {
    fn default() -> Self {
        Layers {
            object: true,
            cast_shadow: true,
            mask: false,
            visible_shadow: false,
            tp_fn_fp: true,
            points_a: false,
            points_b: false,
            axes: true,
            light_arrow: true,
            bound_spread: true,
        }
    }
}

/// Zoom and pan: a frame pixel (u, v) is drawn at `rect.min + pan + (u, v) · zoom` points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub zoom: f32,
    pub pan: Vec2,
    /// Fit the frame into the viewport on the next frame.
    pub fit: bool,
    /// Keep fitting when the viewport resizes, until the user zooms or pans.
    pub auto_fit: bool,
    last_rect: Option<Rect>,
}

impl Default for View {
    fn default() -> Self {
        View { zoom: 1.0, pan: Vec2::ZERO, fit: true, auto_fit: true, last_rect: None }
    }
}

impl View {
    pub fn to_screen(&self, rect: Rect, p: DVec2) -> Pos2 {
        rect.min + self.pan + Vec2::new(p.x as f32, p.y as f32) * self.zoom
    }
    pub fn to_image(&self, rect: Rect, p: Pos2) -> DVec2 {
        let q = (p - rect.min - self.pan) / self.zoom;
        DVec2::new(q.x as f64, q.y as f64)
    }
    fn fit_to(&mut self, rect: Rect, size: (u32, u32)) {
        let (w, h) = (size.0.max(1) as f32, size.1.max(1) as f32);
        self.zoom = (rect.width() / w).min(rect.height() / h).max(1e-3);
        self.pan = (rect.size() - Vec2::new(w, h) * self.zoom) / 2.0;
        self.fit = false;
    }

    /// Fit the frame again (a new scene, "Fit the frame").
    pub fn refit(&mut self) {
        self.fit = true;
        self.auto_fit = true;
    }
}

/// What the viewport draws this frame, gathered by the app.
pub struct Scenery<'a> {
    pub camera: &'a Camera,
    pub mesh: &'a Mesh,
    pub light: DVec3,
    pub frame: Arc<Texture>,
    /// Mask layers in mask pixels, and the frame rectangle the mask covers.
    pub overlay: Option<(Arc<Texture>, [f32; 4])>,
    pub points_a: &'a [DVec3],
    pub points_b: &'a [DVec3],
    pub marker_size: f64,
    /// The object vertex whose shadow the user places (annotation), and where it falls.
    pub chosen_vertex: Option<DVec3>,
    /// Outlines (frame pixels) of the shadows at the edge of the answer's 90 % bound.
    pub bound_spread: Vec<Vec<DVec2>>,
}

/// What happened in the viewport this frame.
#[derive(Debug, Default, Clone, Copy)]
pub struct Interaction {
    /// A primary click (not a drag), in frame pixels.
    pub clicked: Option<DVec2>,
    /// The pointer, in frame pixels.
    pub hover: Option<DVec2>,
}

/// Draws the viewport into the remaining space of `ui`.
pub fn show(ui: &mut egui::Ui, view: &mut View, layers: &Layers, scenery: &Scenery, gpu: bool) -> Interaction {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
    let size = (scenery.frame.width, scenery.frame.height);
    if response.double_clicked() {
        view.auto_fit = true;
    }
    if view.fit || response.double_clicked() || (view.auto_fit && view.last_rect != Some(rect)) {
        view.fit_to(rect, size);
    }
    view.last_rect = Some(rect);
    // Zoom about the cursor, pan by dragging (any button).
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y + i.zoom_delta().ln() * 200.0);
        if scroll != 0.0 {
            if let Some(cursor) = response.hover_pos() {
                let before = view.to_image(rect, cursor);
                view.zoom = (view.zoom * (scroll / 200.0).exp()).clamp(0.02, 200.0);
                let after = view.to_screen(rect, before);
                view.pan += cursor - after;
                view.auto_fit = false;
            }
        }
    }
    if response.dragged() && response.drag_delta() != Vec2::ZERO {
        view.pan += response.drag_delta();
        view.auto_fit = false;
    }

    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_gray(24));
    let (w, h) = (rect.width().max(1.0), rect.height().max(1.0));
    let to_viewport =
        [2.0 * view.zoom / w, 2.0 * view.pan.x / w - 1.0, -2.0 * view.zoom / h, 1.0 - 2.0 * view.pan.y / h];
    let camera = scenery.camera;
    let paint = ViewportPaint {
        to_viewport,
        frame: scenery.frame.clone(),
        overlay: scenery.overlay.clone(),
        overlay_opacity: 0.55,
        object: if layers.object { object_triangles(camera, scenery.mesh, scenery.light) } else { Vec::new() },
        shadow: if layers.cast_shadow { shadow_triangles(camera, scenery.mesh, scenery.light) } else { Vec::new() },
        shadow_darkness: 0.45,
    };
    if gpu {
        painter.add(eframe::egui_wgpu::Callback::new_paint_callback(rect, paint));
    } else {
        painter.text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "no wgpu renderer: the viewport needs one",
            egui::FontId::proportional(16.0),
            Color32::LIGHT_RED,
        );
    }

    let project = |p: DVec3| camera.project(p).map(|q| view.to_screen(rect, q));
    if layers.points_b {
        let stride = (scenery.points_b.len() / 6000).max(1);
        for p in scenery.points_b.iter().step_by(stride).filter_map(|&p| project(p)) {
            painter.circle_filled(p, 1.5, Color32::from_rgb(40, 210, 70));
        }
    }
    if layers.points_a {
        for p in scenery.points_a.iter().filter_map(|&p| project(p)) {
            painter.circle_filled(p, 3.0, Color32::from_rgb(60, 110, 255));
        }
    }
    if layers.axes {
        let origin = project(DVec3::ZERO);
        let l = scenery.marker_size * 0.6;
        for (axis, color) in [
            (DVec3::X, Color32::from_rgb(235, 60, 60)),
            (DVec3::Y, Color32::from_rgb(60, 220, 60)),
            (DVec3::Z, Color32::from_rgb(70, 120, 255)),
        ] {
            if let (Some(o), Some(e)) = (origin, project(axis * l)) {
                painter.arrow(o, e - o, Stroke::new(2.0, color));
            }
        }
    }
    if layers.light_arrow {
        if let Some((lo, hi)) = scenery.mesh.bounds() {
            let top = DVec3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, hi.z);
            let length = (hi - lo).length().max(scenery.marker_size) * 0.9;
            if let (Some(a), Some(b)) = (project(top), project(top + scenery.light.normalize() * length)) {
                painter.arrow(a, b - a, Stroke::new(3.0, Color32::from_rgb(255, 210, 40)));
                painter.circle_filled(b, 5.0, Color32::from_rgb(255, 230, 90));
            }
        }
    }
    if layers.bound_spread {
        for outline in &scenery.bound_spread {
            let points: Vec<Pos2> = outline.iter().map(|p| view.to_screen(rect, *p)).collect();
            painter.add(egui::Shape::closed_line(points, Stroke::new(1.0, BOUND_SPREAD_COLOR)));
        }
    }
    if let Some(v) = scenery.chosen_vertex {
        if let Some(p) = project(v) {
            painter.circle_stroke(p, 6.0, Stroke::new(2.0, Color32::from_rgb(255, 120, 0)));
            let light = scenery.light;
            if light.z > 1e-9 {
                let q = v - light * (v.z / light.z);
                if let Some(s) = project(q) {
                    painter.line_segment([p, s], Stroke::new(1.0, Color32::from_rgb(255, 120, 0)));
                    painter.circle_stroke(s, 4.0, Stroke::new(2.0, Color32::from_rgb(255, 120, 0)));
                }
            }
        }
    }
    let frame_rect = Rect::from_min_max(
        view.to_screen(rect, DVec2::ZERO),
        view.to_screen(rect, DVec2::new(size.0 as f64, size.1 as f64)),
    );
    painter.rect_stroke(frame_rect, 0.0, Stroke::new(1.0, Color32::from_gray(90)), egui::StrokeKind::Outside);

    let hover = response.hover_pos().map(|p| view.to_image(rect, p));
    if let Some(p) = hover {
        // The frame pixel under the pointer (docs/conventions.md: pixel (i, j) covers [i, i+1) × [j, j+1)).
        painter.text(
            rect.left_bottom() + Vec2::new(6.0, -6.0),
            egui::Align2::LEFT_BOTTOM,
            format!("pixel ({}, {})  at ({:.2}, {:.2})", p.x.floor(), p.y.floor(), p.x, p.y),
            egui::FontId::monospace(12.0),
            Color32::from_gray(200),
        );
    }
    let clicked =
        if response.clicked() { response.interact_pointer_pos().map(|p| view.to_image(rect, p)) } else { None };
    Interaction { clicked, hover }
}

/// Homogeneous image coordinates (u·w, v·w, w) of a marker-frame point; w is its depth.
fn image_h(camera: &Camera, p: DVec3) -> [f32; 3] {
    let h = camera.k * camera.to_camera(p);
    [h.x as f32, h.y as f32, h.z as f32]
}

/// The object's triangles, shaded by the light and sorted back to front (the egui pass has
/// no depth buffer; painter's order is exact enough for the convex and near-convex objects of
/// a scene). A face is lit when the light and the camera are on the same side of it, which
/// needs no consistent winding.
pub fn object_triangles(camera: &Camera, mesh: &Mesh, light: DVec3) -> Vec<GeometryVertex> {
    let eye = camera.center();
    let mut faces: Vec<(f64, [DVec3; 3], f32)> = (0..mesh.triangles.len())
        .filter_map(|t| {
            let [a, b, c] = mesh.triangle(t);
            let n = (b - a).cross(c - a);
            if n.length_squared() < 1e-30 {
                return None;
            }
            let mut n = n.normalize();
            let centroid = (a + b + c) / 3.0;
            if n.dot(eye - centroid) < 0.0 {
                n = -n;
            }
            let lambert = n.dot(light.normalize()).max(0.0) as f32;
            Some((camera.to_camera(centroid).z, [a, b, c], 0.3 + 0.7 * lambert))
        })
        .collect();
    faces.sort_by(|x, y| y.0.total_cmp(&x.0));
    let base = [0.92f32, 0.78, 0.52];
    faces
        .iter()
        .flat_map(|(_, corners, shade)| {
            let color = [base[0] * shade, base[1] * shade, base[2] * shade, 1.0];
            corners.map(|p| GeometryVertex { image_h: image_h(camera, p), color })
        })
        .collect()
}

/// The color of the shadows at the edge of the 90 % bound.
pub const BOUND_SPREAD_COLOR: Color32 = Color32::from_rgb(80, 220, 255);

/// The outlines, in frame pixels, of the object's shadow for `count` lights on the circle of
/// `radius_deg` around `light`: what the 90 % bound means on the ground. Each is the convex
/// hull of the vertices' shadows on the plane (the exact outline for a convex object, an
/// enclosing one otherwise), projected through the camera.
pub fn bound_spread_outlines(
    camera: &Camera,
    mesh: &Mesh,
    light: DVec3,
    radius_deg: f64,
    count: usize,
) -> Vec<Vec<DVec2>> {
    let mut out = Vec::new();
    let mut hull = Vec::new();
    for k in 0..count {
        let theta = k as f64 / count as f64 * std::f64::consts::TAU;
        let v = crate::search::cap::cap_direction(light, radius_deg.to_radians(), theta);
        if v.z <= 1e-6 {
            continue;
        }
        let mut on_plane: Vec<DVec2> = mesh
            .vertices
            .iter()
            .map(|p| {
                let q = *p - v * (p.z / v.z);
                DVec2::new(q.x, q.y)
            })
            .collect();
        crate::shadow::raster::convex_hull(&mut on_plane, &mut hull);
        let outline: Option<Vec<DVec2>> = hull.iter().map(|q| camera.project(q.extend(0.0))).collect();
        if let Some(outline) = outline.filter(|o| o.len() >= 3) {
            out.push(outline);
        }
    }
    out
}

/// The object's shadow on the plane: every triangle projected along the light onto z = 0.
/// Their union is the cast shadow; the GPU clips what lies behind the camera.
pub fn shadow_triangles(camera: &Camera, mesh: &Mesh, light: DVec3) -> Vec<GeometryVertex> {
    if light.z <= 1e-6 {
        return Vec::new();
    }
    let along = |p: DVec3| p - light * (p.z / light.z);
    (0..mesh.triangles.len())
        .flat_map(|t| mesh.triangle(t).map(|p| GeometryVertex { image_h: image_h(camera, along(p)), color: [1.0; 4] }))
        .collect()
}

/// The mask layers as an RGBA image in mask pixels: the input mask (amber), the visible shadow
/// (violet), or the TP/FN/FP coloring of thesis figure 5 (red/green/blue, as the overlay PNG).
pub fn overlay_rgba(mask: &[bool], visible: Option<&[bool]>, layers: &Layers) -> Vec<u8> {
    let mut out = vec![0u8; mask.len() * 4];
    for (i, px) in out.chunks_exact_mut(4).enumerate() {
        let m = mask[i];
        let s = visible.is_some_and(|v| v[i]);
        let color = if layers.tp_fn_fp && visible.is_some() {
            match (s, m) {
                (true, true) => Some(TP_COLOR),
                (false, true) => Some(FN_COLOR),
                (true, false) => Some(FP_COLOR),
                _ => None,
            }
        } else if layers.visible_shadow && s {
            Some([170, 60, 230])
        } else if layers.mask && m {
            Some([255, 190, 30])
        } else {
            None
        };
        if let Some(c) = color {
            px.copy_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    out
}

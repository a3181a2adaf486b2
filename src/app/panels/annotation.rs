//! The annotation panel: setting the light by hand (the thesis's EGT) and saving it, by
//! dragging, typing, clicking a vertex's shadow, or clicking vertical edges and their shadows.

use egui::{Color32, RichText, Ui};

use super::*;
use crate::annotate::{light_from_edges, EdgeClicks};
use crate::app::document::Backdrop;
use crate::app::skyplot::{light_gizmo, Mark};
use crate::app::{light_from_az_el, UmbraApp};
use crate::base::azimuth_elevation_deg;

/// The color of the edge construction, in the panel and on the frame.
pub(super) const EDGE_COLOR: Color32 = Color32::from_rgb(120, 255, 120);

/// What the next click of an edge is, counted from 0: foot, top, shadow tip.
const EDGE_CLICK_NAMES: [&str; 3] = ["foot on the plane", "top", "tip of the top's shadow"];

pub fn annotation_panel(app: &mut UmbraApp, ui: &mut Ui) {
    ui.heading("Annotate the light (EGT)");
    let Some(doc) = &mut app.doc else { return };
    let mut failure = None;
    let (mut az, mut el) = azimuth_elevation_deg(doc.light);
    let mut typed = false;
    ui.horizontal(|ui| {
        let l = ui.label("Azimuth (°)");
        typed |= ui
            .add(egui::DragValue::new(&mut az).range(0.0..=360.0).speed(0.2).max_decimals(4))
            .labelled_by(l.id)
            .changed();
    });
    ui.horizontal(|ui| {
        let l = ui.label("Elevation (°)");
        typed |= ui
            .add(egui::DragValue::new(&mut el).range(0.01..=90.0).speed(0.2).max_decimals(4))
            .labelled_by(l.id)
            .changed();
    });
    if typed {
        if let Err(e) = doc.annotate(light_from_az_el(az, el)) {
            failure = Some(e.to_string());
        }
    }
    let mut marks = Vec::new();
    if let Some(t) = doc.scene.truth {
        marks.push(Mark { light: t.light, color: TRUTH_COLOR, name: t.kind.as_str() });
    }
    if let Some(est) = app.live.as_ref().and_then(|l| l.estimate.as_ref()) {
        marks.push(Mark { light: est.result.light, color: RESULT_COLOR, name: "result" });
    }
    let gizmo = light_gizmo(ui, doc.light, &marks, 180.0);
    if let Some(v) = gizmo.light {
        let r = if gizmo.drag_started { doc.annotate(v) } else { doc.annotate_continue(v) };
        if let Err(e) = r {
            failure = Some(e.to_string());
        }
    }
    if ui
        .checkbox(&mut app.annotate.click_mode, "Click the shadow of a vertex")
        .on_hover_text("then click, in the viewport, where the chosen vertex's shadow falls on the plane")
        .changed()
        && app.annotate.click_mode
    {
        app.annotate.edge_mode = false;
    }
    if app.annotate.click_mode {
        let count = doc.scene.mesh.vertices.len();
        ui.horizontal(|ui| {
            let l = ui.label("Vertex");
            ui.add(egui::DragValue::new(&mut app.annotate.vertex).range(0..=count.saturating_sub(1))).labelled_by(l.id);
            if let Some(v) = doc.scene.mesh.vertices.get(app.annotate.vertex) {
                ui.label(RichText::new(format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)).small());
            }
        });
    }
    edge_section(app, ui, &mut failure);
    let Some(doc) = &mut app.doc else { return };
    if doc.frame_with_object.is_some() {
        ui.horizontal(|ui| {
            ui.label("Show");
            ui.selectable_value(&mut app.backdrop, Backdrop::Frame, "frame");
            ui.selectable_value(&mut app.backdrop, Backdrop::FrameWithObject, "frame with real object");
            if doc.ratio.is_some() {
                ui.selectable_value(&mut app.backdrop, Backdrop::Ratio, "ratio image")
                    .on_hover_text("where the light dropped between the photos (mid-gray: unchanged; darker: shadow)");
            }
        });
    }
    if let Some(est) = app.live.as_ref().and_then(|l| l.estimate.as_ref()) {
        // With the mask from the photos this is the objective EGT, refined here by hand.
        let from_photos = doc.prepared.mask_name == crate::scene::PHOTO_MASK;
        let label = if from_photos { "Start from the photos' estimate" } else { "Start from the search result" };
        if ui.button(label).clicked() {
            if let Err(e) = doc.annotate(est.result.light) {
                failure = Some(e.to_string());
            }
        }
    }
    ui.horizontal(|ui| {
        if ui.add_enabled(doc.can_undo(), egui::Button::new("Undo")).clicked() {
            doc.undo();
        }
        if ui.add_enabled(doc.can_redo(), egui::Button::new("Redo")).clicked() {
            doc.redo();
        }
    });
    let save = ui.add_enabled(doc.light_edited, egui::Button::new("Save as truth (egt)")).clicked();
    if let Some(v) = doc.recovered {
        let (a, e) = azimuth_elevation_deg(v);
        ui.label(
            RichText::new(format!("An autosaved annotation was found (azimuth {a:.2}°, elevation {e:.2}°)."))
                .color(Color32::YELLOW),
        );
        ui.horizontal(|ui| {
            if ui.button("Restore it").clicked() {
                if let Err(e) = doc.restore_recovered() {
                    failure = Some(e.to_string());
                }
            }
            if ui.button("Discard it").clicked() {
                doc.discard_recovered();
            }
        });
    }
    if let Some(e) = failure {
        app.error(e);
    }
    if save {
        app.save();
    }
}

/// "From an edge and its shadow": click mode, the edges so far, their light with its 90 %
/// radius, the click precision and a button to clear them.
fn edge_section(app: &mut UmbraApp, ui: &mut Ui, failure: &mut Option<String>) {
    ui.separator();
    ui.label(RichText::new("From an edge and its shadow").strong());
    let a = &mut app.annotate;
    if ui
        .checkbox(&mut a.edge_mode, "Click an edge and its shadow")
        .on_hover_text(
            "a vertical edge standing on the plane (a pole, a box's corner): click its foot, its top, then where \
             the top's shadow falls; repeat for more edges",
        )
        .changed()
        && a.edge_mode
    {
        a.click_mode = false;
        a.corners = None;
    }
    if a.edge_mode {
        ui.label(
            RichText::new(format!(
                "Edge {}: click its {}.",
                a.edges.len() + 1,
                EDGE_CLICK_NAMES[a.edge_clicks.len().min(2)]
            ))
            .color(EDGE_COLOR),
        );
    }
    let sigma_changed = super::number(ui, "Click precision (px)", &mut a.click_sigma_px, 0.05..=20.0, 0.05);
    if let Some(found) = &a.edge_light {
        ui.label(
            RichText::new(format!(
                "{} edge{}: azimuth {:.2}°, elevation {:.2}° ± {:.2}° (90 %)",
                found.edges.len(),
                if found.edges.len() == 1 { "" } else { "s" },
                found.azimuth_deg,
                found.elevation_deg,
                found.radius90_deg
            ))
            .color(EDGE_COLOR),
        )
        .on_hover_text(
            "the light from the clicked edges; the radius holds the true light with at least 90 % probability for \
             clicks off by the click precision",
        );
        for (i, e) in found.edges.iter().enumerate() {
            ui.label(
                RichText::new(format!(
                    "  {}: height {:.3}, {:.2}° from the light ({:.1} σ)",
                    i + 1,
                    e.height,
                    e.residual_deg,
                    e.residual_sigmas
                ))
                .small(),
            );
        }
        for w in &found.warnings {
            ui.label(RichText::new(w.message.clone()).small().color(Color32::YELLOW));
        }
    }
    let clear = ui
        .add_enabled(!a.edges.is_empty() || !a.edge_clicks.is_empty(), egui::Button::new("Clear the edges"))
        .clicked();
    if clear {
        a.edges.clear();
        a.edge_clicks.clear();
        a.edge_light = None;
    }
    if sigma_changed && !a.edges.is_empty() {
        apply_edges(app, failure);
    }
}

/// A click in the viewport while clicking edges: the next of foot, top and shadow tip; the
/// third completes the edge, and the edges' light becomes the annotation.
pub fn edge_click(app: &mut UmbraApp, pixel: glam::DVec2) {
    let a = &mut app.annotate;
    a.edge_clicks.push(pixel);
    if let [foot, top, tip] = a.edge_clicks[..] {
        a.edge_clicks.clear();
        a.edges.push(EdgeClicks { foot, top, tip });
        let mut failure = None;
        apply_edges(app, &mut failure);
        if let Some(e) = failure {
            // The edge that gives no light is dropped, so the user clicks it again.
            app.annotate.edges.pop();
            app.error(e);
        }
    }
}

/// Computes the light of the clicked edges and makes it the annotation (with its radius).
fn apply_edges(app: &mut UmbraApp, failure: &mut Option<String>) {
    let Some(doc) = &mut app.doc else { return };
    let a = &mut app.annotate;
    match light_from_edges(&doc.scene.camera, doc.scene.distortion.as_ref(), &a.edges, a.click_sigma_px) {
        Ok(found) => {
            if let Err(e) = doc.annotate_with_radius(found.light, found.radius90_deg) {
                *failure = Some(e.to_string());
            }
            a.edge_light = Some(found);
        }
        Err(e) => *failure = Some(format!("no light from the edges: {e}")),
    }
}

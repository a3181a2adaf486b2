//! The annotation panel: setting the light by hand (the thesis's EGT) and saving it.

use egui::{Color32, RichText, Ui};

use super::*;
use crate::app::document::Backdrop;
use crate::app::skyplot::{light_gizmo, Mark};
use crate::app::{light_from_az_el, UmbraApp};
use crate::base::azimuth_elevation_deg;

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
    ui.checkbox(&mut app.annotate.click_mode, "Click the shadow of a vertex")
        .on_hover_text("then click, in the viewport, where the chosen vertex's shadow falls on the plane");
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

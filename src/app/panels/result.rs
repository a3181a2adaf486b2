//! The result panel and the exports (result file, light glTF, viewport PNG).

use std::path::PathBuf;

use egui::{Color32, RichText, Ui};

use super::*;
use crate::app::UmbraApp;
use crate::base::angle_between;
use crate::base::azimuth_elevation_deg;

pub fn result_panel(app: &mut UmbraApp, ui: &mut Ui) {
    ui.heading("Result");
    let Some(live) = &app.live else {
        ui.label("Run the search to estimate the light.");
        return;
    };
    let truth = app.doc.as_ref().and_then(|d| d.scene.truth);
    let Some(est) = &live.estimate else {
        if let Some((light, counts)) = live.best {
            ui.label(format!("best so far: IoU {:.5}", counts.iou()));
            ui.label(fmt_vec(light));
        } else if let Some(e) = &live.error {
            ui.label(RichText::new(e).color(Color32::from_rgb(255, 120, 100)));
        }
        return;
    };
    let light = est.result.light;
    let (az, el) = azimuth_elevation_deg(light);
    egui::Grid::new("result grid").num_columns(2).show(ui, |ui| {
        ui.label("light");
        ui.label(fmt_vec(light)).on_hover_text("marker frame, toward the light");
        ui.end_row();
        ui.label("azimuth");
        ui.label(format!("{az:.3}°"));
        ui.end_row();
        ui.label("elevation");
        ui.label(format!("{el:.3}°"));
        ui.end_row();
        ui.label("IoU");
        ui.label(format!("{:.5}", est.result.counts.iou()));
        ui.end_row();
        ui.label("initial IoU");
        ui.label(format!("{:.5}", est.initial.counts.iou()));
        ui.end_row();
        if let Some(t) = truth {
            ui.label(format!("angle to truth ({})", t.kind.as_str()));
            ui.label(format!("{:.4}°", angle_between(light, t.light).to_degrees()));
            ui.end_row();
            ui.label("initial angle");
            ui.label(format!("{:.4}°", angle_between(est.initial.light, t.light).to_degrees()));
            ui.end_row();
        }
        ui.label("evaluations");
        ui.label(est.evaluations.to_string());
        ui.end_row();
        if let Some(u) = &est.uncertainty {
            if let (Some(r50), Some(r90), Some(r95)) = (u.radius50_deg, u.radius90_deg, u.radius95_deg) {
                ui.label("error bound (90 %)").on_hover_text(
                    "calibrated: the true light lies within this angle of the answer with 90 % probability \
                     under umbra's error model (docs/uncertainty.md)",
                );
                ui.label(RichText::new(format!("within {r90:.3}°  (50 %: {r50:.3}°, 95 %: {r95:.3}°)")).strong());
                ui.end_row();
                if let Some(b) = &u.bound {
                    if b.size_shift_deg > 0.0 || b.pose_sigma_deg > 0.0 {
                        ui.label("includes");
                        ui.label(format!("size tolerance {:.3}°, pose σ {:.3}°", b.size_shift_deg, b.pose_sigma_deg));
                        ui.end_row();
                    }
                }
            }
            ui.label("near-best region").on_hover_text(
                "directions scoring within the tolerance of the best: how flat the score is around the answer, \
                 not an error bar",
            );
            ui.label(format!("within {:.4}° (score ≥ best − {:.5})", u.radius_deg, u.tolerance));
            ui.end_row();
            ui.label("near-best ellipse");
            ui.label(format!(
                "± {:.4}° azimuth, ± {:.4}° elevation, {:.1}°",
                u.ellipse.azimuth_half_deg, u.ellipse.elevation_half_deg, u.ellipse.angle_deg
            ));
            ui.end_row();
        }
        ui.label("time");
        ui.label(format!(
            "{:.3} s (candidates {:.3} s, refine {:.3} s)",
            live.seconds.unwrap_or(0.0),
            est.seconds_candidates,
            est.seconds_refine
        ));
        ui.end_row();
    });
    ui.horizontal(|ui| {
        if ui.button("Export JSON…").clicked() {
            if let Some(p) = save_dialog("result.json", "json") {
                export_result(app, p);
            }
        }
        if ui.button("Light glTF…").clicked() {
            if let Some(p) = save_dialog("light.gltf", "gltf") {
                export_light(app, p);
            }
        }
    });
    // Without a file-dialog service (a bare X server, a container), this needs no dialog.
    if ui
        .button("Export all to umbra-out/ beside the scene")
        .on_hover_text("result.json, light.gltf and viewport.png in the scene's folder")
        .clicked()
    {
        let ctx = ui.ctx().clone();
        export_all(app, &ctx);
    }
}

/// Writes the result, the light glTF and the viewport PNG into `umbra-out/` beside the scene.
pub fn export_all(app: &mut UmbraApp, ctx: &egui::Context) {
    let Some(doc) = &app.doc else { return };
    let dir = doc.scene.dir.join("umbra-out");
    export_result(app, dir.join("result.json"));
    export_light(app, dir.join("light.gltf"));
    app.export_viewport_png(ctx, dir.join("viewport.png"));
}

/// Writes the result file (docs/formats.md) of the last search.
pub fn export_result(app: &mut UmbraApp, path: PathBuf) {
    let (Some(doc), Some(live)) = (&app.doc, &app.live) else { return };
    let Some(est) = &live.estimate else { return };
    let result = crate::pipeline::result_file(
        &doc.prepared,
        live.method,
        &live.params,
        live.scorer.unwrap_or("cpu"),
        est,
        live.seconds.unwrap_or(0.0),
    );
    let written = serde_json::to_vec_pretty(&result)
        .map_err(|e| e.to_string())
        .and_then(|bytes| crate::base::write_atomic(&path, &bytes).map_err(|e| e.to_string()));
    match written {
        Ok(()) => app.info(format!("wrote {}", path.display())),
        Err(e) => app.error(e),
    }
}

/// Writes the object and the current light as glTF (KHR_lights_punctual).
pub fn export_light(app: &mut UmbraApp, path: PathBuf) {
    let Some(doc) = &app.doc else { return };
    let written = crate::scene::object::gltf_document(&doc.scene.mesh, Some(doc.light))
        .and_then(|text| crate::base::write_atomic(&path, text.as_bytes()).map_err(|e| e.to_string()));
    match written {
        Ok(()) => app.info(format!("wrote {}", path.display())),
        Err(e) => app.error(e),
    }
}

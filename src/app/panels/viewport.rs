//! The viewport panel: the frame with the object and its shadow drawn through wgpu, and the
//! corners clicked for a manual pose.

use egui::{Color32, RichText, Ui};

use crate::app::viewport::{self, Scenery};
use crate::app::UmbraApp;
use crate::base::azimuth_elevation_deg;

pub fn viewport_panel(app: &mut UmbraApp, ui: &mut Ui) {
    ui.horizontal(|ui| {
        let l = &mut app.layers;
        ui.toggle_value(&mut l.object, "object");
        ui.toggle_value(&mut l.cast_shadow, "shadow");
        ui.toggle_value(&mut l.mask, "mask");
        ui.toggle_value(&mut l.visible_shadow, "visible S(v)");
        ui.toggle_value(&mut l.tp_fn_fp, "TP/FN/FP");
        ui.toggle_value(&mut l.points_a, "A");
        ui.toggle_value(&mut l.points_b, "B");
        ui.toggle_value(&mut l.axes, "axes");
        ui.toggle_value(&mut l.light_arrow, "light");
        if let Some(doc) = &app.doc {
            let (az, el) = azimuth_elevation_deg(doc.light);
            let iou = doc.prepared.scorer.score(doc.light).iou();
            ui.separator();
            ui.label(RichText::new(format!("az {az:.2}° el {el:.2}° IoU {iou:.4}")).monospace())
                .on_hover_text("the light the viewport shows and its IoU against the mask");
        }
    });
    let Some(doc) = &mut app.doc else {
        ui.centered_and_justified(|ui| ui.label("Open a scene (File → Open, or drop a scene.toml here)."));
        return;
    };
    let overlay = doc.overlay(&app.layers);
    let chosen_vertex =
        app.annotate.click_mode.then(|| doc.scene.mesh.vertices.get(app.annotate.vertex).copied()).flatten();
    let scenery = Scenery {
        camera: &doc.scene.camera,
        mesh: &doc.scene.mesh,
        light: doc.light,
        frame: doc.backdrop(app.backdrop),
        overlay,
        points_a: &doc.prepared.a,
        points_b: &doc.prepared.b,
        marker_size: doc.scene.marker.size,
        chosen_vertex,
    };
    app.viewport_rect = Some(ui.available_rect_before_wrap());
    let interaction = viewport::show(ui, &mut app.view, &app.layers, &scenery, app.gpu);
    app.hover_pixel = interaction.hover;
    if let Some(corners) = &mut app.annotate.corners {
        draw_clicked_corners(ui, &app.view, app.viewport_rect, corners);
        if let Some(click) = interaction.clicked {
            corners.push([click.x, click.y]);
            if corners.len() == 4 {
                let corners = [corners[0], corners[1], corners[2], corners[3]];
                app.annotate.corners = None;
                let result = crate::scene::edit::with_pose_from_corners(&doc.text, doc.path(), &corners)
                    .and_then(|text| doc.replace_text(text));
                match result {
                    Ok(()) => {
                        let e = doc.scene.pose.as_ref().map_or(0.0, |p| p.reprojection_error_px);
                        app.info(format!("pose solved from the clicked corners, reprojection error {e:.3} px"));
                    }
                    Err(e) => app.error(format!("no pose from those corners: {e}")),
                }
            }
        }
        return;
    }
    if let (Some(click), Some(vertex)) = (interaction.clicked, chosen_vertex) {
        // The light that casts the chosen vertex's shadow onto the clicked point of the plane.
        match doc.scene.camera.back_project_to_plane(glam::DVec2::new(click.x, click.y)) {
            Some(q) if vertex.z > 0.0 => {
                if let Err(e) = doc.annotate(vertex - q) {
                    app.notices.push(crate::app::Notice {
                        text: e.to_string(),
                        error: true,
                        at: std::time::Instant::now(),
                    });
                }
            }
            Some(_) => app.error("choose a vertex above the plane: a vertex on the plane is its own shadow"),
            None => app.error("that pixel does not see the marker plane"),
        }
    }
}

/// The corners clicked so far, numbered in the order the pose needs them.
fn draw_clicked_corners(ui: &Ui, view: &viewport::View, rect: Option<egui::Rect>, corners: &[[f64; 2]]) {
    let Some(rect) = rect else { return };
    let painter = ui.painter_at(rect);
    let color = Color32::from_rgb(0, 230, 230);
    let points: Vec<egui::Pos2> = corners.iter().map(|c| view.to_screen(rect, glam::DVec2::new(c[0], c[1]))).collect();
    for (i, p) in points.iter().enumerate() {
        painter.circle_stroke(*p, 6.0, egui::Stroke::new(2.0, color));
        painter.text(
            *p + egui::vec2(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            (i + 1).to_string(),
            egui::FontId::proportional(14.0),
            color,
        );
        if i > 0 {
            painter.line_segment([points[i - 1], *p], egui::Stroke::new(1.0, color));
        }
    }
}

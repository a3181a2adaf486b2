//! The viewport panel: the frame with the object and its shadow drawn through wgpu, the
//! corners clicked for a manual pose, and the edges clicked for the light (with their
//! construction drawn over the frame).

use egui::{Color32, RichText, Ui};

use super::annotation::{edge_click, EDGE_COLOR};
use crate::app::viewport::{self, Scenery};
use crate::app::{Annotate, UmbraApp};
use crate::base::azimuth_elevation_deg;
use crate::scene::Scene;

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
        ui.toggle_value(&mut l.bound_spread, "90 % spread")
            .on_hover_text("the shadows of lights at the edge of the answer's 90 % error bound");
        if let Some(doc) = &app.doc {
            let (az, el) = azimuth_elevation_deg(doc.light);
            let iou = doc.prepared.scorer.score(doc.light).iou();
            ui.separator();
            ui.label(RichText::new(format!("az {az:.2}° el {el:.2}° IoU {iou:.4}")).monospace())
                .on_hover_text("the light the viewport shows and its IoU against the mask");
        }
    });
    let Some(doc) = &mut app.doc else {
        ui.centered_and_justified(|ui| ui.label("Open a scene (File > Open scene, or drop a scene.toml here)."));
        return;
    };
    let overlay = doc.overlay(&app.layers);
    let chosen_vertex =
        app.annotate.click_mode.then(|| doc.scene.mesh.vertices.get(app.annotate.vertex).copied()).flatten();
    // The shadows at the edge of the answer's 90 % bound (one every 45°).
    let bound_spread = match app.live.as_ref().and_then(|l| l.estimate.as_ref()) {
        Some(est) if app.layers.bound_spread => match est.uncertainty.as_ref().and_then(|u| u.radius90_deg) {
            Some(r90) => viewport::bound_spread_outlines(&doc.scene.camera, &doc.scene.mesh, est.result.light, r90, 8),
            None => Vec::new(),
        },
        _ => Vec::new(),
    };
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
        bound_spread,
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
    if app.annotate.edge_mode {
        draw_edge_construction(ui, &app.view, app.viewport_rect, &app.annotate, &doc.scene);
        if let Some(click) = interaction.clicked {
            edge_click(app, click);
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

/// The edges clicked so far and their construction: each edge (foot F to top T), the line from
/// its top to the tip S of its shadow (along the light), the shadow itself (F to S, dashed),
/// the points labelled with the edge's number, and, once the edges give a light, a cross where
/// that light puts each tip (so an edge that disagrees shows its miss).
fn draw_edge_construction(ui: &Ui, view: &viewport::View, rect: Option<egui::Rect>, a: &Annotate, scene: &Scene) {
    let Some(rect) = rect else { return };
    let painter = ui.painter_at(rect);
    let screen = |p: glam::DVec2| view.to_screen(rect, p);
    let thin = egui::Stroke::new(1.5, EDGE_COLOR);
    let mark = |p: egui::Pos2, label: String| {
        painter.circle_stroke(p, 5.0, egui::Stroke::new(2.0, EDGE_COLOR));
        // On a dark plate: the frame behind a label may be as bright as the label.
        let galley = painter.layout_no_wrap(label, egui::FontId::proportional(14.0), EDGE_COLOR);
        let at = p + egui::vec2(7.0, -7.0 - galley.size().y);
        painter.rect_filled(
            egui::Rect::from_min_size(at, galley.size()).expand(2.0),
            3.0,
            Color32::from_black_alpha(170),
        );
        painter.galley(at, galley, EDGE_COLOR);
    };
    for (i, e) in a.edges.iter().enumerate() {
        let (f, t, s) = (screen(e.foot), screen(e.top), screen(e.tip));
        painter.line_segment([f, t], egui::Stroke::new(2.5, EDGE_COLOR));
        painter.line_segment([t, s], thin);
        painter.extend(egui::Shape::dashed_line(&[f, s], thin, 5.0, 4.0));
        let n = i + 1;
        mark(f, format!("F{n}"));
        mark(t, format!("T{n}"));
        mark(s, format!("S{n}"));
    }
    let n = a.edges.len() + 1;
    let partial: Vec<egui::Pos2> = a.edge_clicks.iter().map(|p| screen(*p)).collect();
    if let [f, t] = partial[..] {
        painter.line_segment([f, t], egui::Stroke::new(2.5, EDGE_COLOR));
    }
    for (p, letter) in partial.iter().zip(["F", "T"]) {
        mark(*p, format!("{letter}{n}"));
    }
    let Some(found) = &a.edge_light else { return };
    let l = found.light;
    for e in &found.edges {
        let tip = e.top - l * (e.top.z / l.z);
        let Some(pinhole) = scene.camera.project(tip) else { continue };
        let seen = scene.distortion.map_or(pinhole, |d| d.distort_pixel(&scene.camera.k, pinhole));
        let p = screen(seen);
        let arm = egui::vec2(4.0, 4.0);
        let stroke = egui::Stroke::new(1.5, Color32::WHITE);
        painter.line_segment([p - arm, p + arm], stroke);
        painter.line_segment([p + egui::vec2(-4.0, 4.0), p + egui::vec2(4.0, -4.0)], stroke);
    }
}

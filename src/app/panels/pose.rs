//! The pose panel: where the camera pose comes from, and the manual corners tool.

use egui::{Color32, RichText, Ui};

use crate::app::UmbraApp;

/// The camera pose: where it comes from, and the manual corners tool.
pub fn pose_panel(app: &mut UmbraApp, ui: &mut Ui) {
    ui.heading("Camera pose");
    let Some(doc) = &app.doc else { return };
    match &doc.scene.pose {
        None => {
            ui.label("R and t from the scene file.");
        }
        Some(p) => {
            let what = match p.source {
                crate::scene::pose_report::PoseSource::Corners => "from the clicked corners".to_string(),
                crate::scene::pose_report::PoseSource::Detected => format!(
                    "detected: {} id {} ({})",
                    p.family.as_deref().unwrap_or("?"),
                    p.id.map_or("?".to_string(), |i| i.to_string()),
                    p.chosen_by
                ),
            };
            ui.label(what);
            ui.label(format!("reprojection error {:.3} px", p.reprojection_error_px));
        }
    }
    match &app.annotate.corners {
        Some(c) => {
            ui.label(
                RichText::new(format!(
                    "Click corner {} of 4 in the viewport: the marker's (−x, −y), (+x, −y), (+x, +y), (−x, +y) corners.",
                    c.len() + 1
                ))
                .color(Color32::from_rgb(0, 230, 230)),
            );
            if ui.button("Stop clicking corners").clicked() {
                app.annotate.corners = None;
            }
        }
        None => {
            if ui
                .button("Click the marker's 4 corners")
                .on_hover_text("for pattern markers (ARToolKit's hiro, kanji) or when detection fails")
                .clicked()
            {
                app.annotate.corners = Some(Vec::new());
                app.annotate.click_mode = false;
                app.annotate.edge_mode = false;
            }
        }
    }
}

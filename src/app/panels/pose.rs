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
                crate::scene::pose_report::PoseSource::Detected => match (&p.pattern, p.pattern_confidence) {
                    (Some(pattern), Some(c)) => {
                        format!("detected: pattern {pattern} (confidence {c:.2}, {})", p.chosen_by)
                    }
                    _ => format!(
                        "detected: {} id {} ({})",
                        p.family.as_deref().unwrap_or("?"),
                        p.id.map_or("?".to_string(), |i| i.to_string()),
                        p.chosen_by
                    ),
                },
            };
            ui.label(what);
            ui.label(format!("reprojection error {:.3} px", p.reprojection_error_px));
            if let (Some(rot), Some(t), Some(c)) = (p.rotation_sigma_deg, p.translation_sigma, p.corner_sigma_px) {
                let depth = t[2] / p.translation().length().max(f64::MIN_POSITIVE) * 100.0;
                let worst = c.iter().copied().fold(0.0, f64::max);
                ui.label(format!("σ rotation {rot:.3}°, depth {depth:.3} %, corners ≤ {worst:.3} px")).on_hover_text(
                    format!(
                        "standard errors from the edge fits (clicked corners: 1 px each)\n\
                         t σ [{:.5}, {:.5}, {:.5}] (camera axes)\ncorner σ [{:.3}, {:.3}, {:.3}, {:.3}] px",
                        t[0], t[1], t[2], c[0], c[1], c[2], c[3]
                    ),
                );
            }
        }
    }
    let intrinsics = match doc.scene.intrinsics {
        crate::scene::pose_report::IntrinsicsSource::File => "K from the scene file",
        crate::scene::pose_report::IntrinsicsSource::Fov => "K from the field of view",
        crate::scene::pose_report::IntrinsicsSource::Calibration => "K from the calibration file",
        crate::scene::pose_report::IntrinsicsSource::Exif => "K from the EXIF focal length (a calibration is better)",
    };
    ui.label(intrinsics);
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
                .on_hover_text("when detection fails (a marker partly hidden, too small or too oblique)")
                .clicked()
            {
                app.annotate.corners = Some(Vec::new());
                app.annotate.click_mode = false;
                app.annotate.edge_mode = false;
            }
        }
    }
}

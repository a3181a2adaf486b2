//! The menu bar (File, View, Help) with the layer toggles, and the status strip at the bottom.

use egui::{Color32, RichText, Ui};

use super::*;
use crate::app::{NewSceneForm, UmbraApp};

pub fn menu_bar(app: &mut UmbraApp, ui: &mut Ui) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            if ui.button("Open scene…  (Ctrl+O)").clicked() {
                ui.close();
                app.pick_scene();
            }
            if ui.button("Open path…").clicked() {
                ui.close();
                app.show_open_path = true;
            }
            ui.add_enabled_ui(app.doc.is_some(), |ui| {
                if ui.button("Open frame…").clicked() {
                    ui.close();
                    if let Some(p) = pick("image", &["png", "jpg", "jpeg"]) {
                        app.replace_input(&p, "inputs", "frame");
                    }
                }
                if ui.button("Open frame with object…").clicked() {
                    ui.close();
                    if let Some(p) = pick("image", &["png", "jpg", "jpeg"]) {
                        app.replace_input(&p, "inputs", "frame_with_object");
                    }
                }
                if ui.button("Open mask…").clicked() {
                    ui.close();
                    if let Some(p) = pick("image", &["png", "jpg", "jpeg"]) {
                        app.replace_input(&p, "inputs", "mask");
                    }
                }
                if ui.button("Open object…").clicked() {
                    ui.close();
                    if let Some(p) = pick("glTF", &["gltf", "glb"]) {
                        app.replace_object(&p);
                    }
                }
            });
            if ui.button("New scene…").clicked() {
                ui.close();
                app.new_scene = Some(NewSceneForm::default());
            }
            ui.separator();
            // A stream needs the scene's camera, marker and object: the open scene's.
            let can_stream = app.doc.is_some() || app.stream_scene.is_some();
            ui.add_enabled_ui(can_stream, |ui| {
                if ui.button("Open camera…").clicked() {
                    ui.close();
                    app.stream_dialog = Some("camera:0".into());
                }
                if ui.button("Open video…").clicked() {
                    ui.close();
                    match pick("video", &["mp4", "mkv", "webm", "avi", "mov"]) {
                        Some(p) => app.open_stream(&p.display().to_string()),
                        None => app.stream_dialog = Some(String::new()),
                    }
                }
                if ui.button("Open image sequence…").clicked() {
                    ui.close();
                    match rfd::FileDialog::new().pick_folder() {
                        Some(p) => app.open_stream(&p.display().to_string()),
                        None => app.stream_dialog = Some(String::new()),
                    }
                }
            });
            if ui.add_enabled(app.stream.is_some(), egui::Button::new("Close stream")).clicked() {
                ui.close();
                app.close_stream();
            }
            ui.menu_button("Recent", |ui| {
                let recent = app.recent.scenes.clone();
                if recent.is_empty() {
                    ui.label("nothing yet");
                }
                for p in recent {
                    if ui.button(p.display().to_string()).clicked() {
                        ui.close();
                        app.open_scene(&p);
                    }
                }
            });
            ui.separator();
            if ui.add_enabled(app.doc.is_some(), egui::Button::new("Save  (Ctrl+S)")).clicked() {
                ui.close();
                app.save();
            }
            let has_result = app.live.as_ref().is_some_and(|l| l.estimate.is_some());
            if ui.add_enabled(has_result, egui::Button::new("Export result JSON…")).clicked() {
                ui.close();
                if let Some(p) = save_dialog("result.json", "json") {
                    export_result(app, p);
                }
            }
            if ui.add_enabled(app.doc.is_some(), egui::Button::new("Export viewport PNG…")).clicked() {
                ui.close();
                if let Some(p) = save_dialog("viewport.png", "png") {
                    let ctx = ui.ctx().clone();
                    app.export_viewport_png(&ctx, p);
                }
            }
            if ui.add_enabled(app.doc.is_some(), egui::Button::new("Export light as glTF…")).clicked() {
                ui.close();
                if let Some(p) = save_dialog("light.gltf", "gltf") {
                    export_light(app, p);
                }
            }
            ui.separator();
            if ui.button("Quit").clicked() {
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
        });
        ui.menu_button("Edit", |ui| {
            let (can_undo, can_redo) = app.doc.as_ref().map_or((false, false), |d| (d.can_undo(), d.can_redo()));
            if ui.add_enabled(can_undo, egui::Button::new("Undo  (Ctrl+Z)")).clicked() {
                if let Some(d) = &mut app.doc {
                    d.undo();
                }
            }
            if ui.add_enabled(can_redo, egui::Button::new("Redo  (Ctrl+Shift+Z)")).clicked() {
                if let Some(d) = &mut app.doc {
                    d.redo();
                }
            }
        });
        ui.menu_button("View", |ui| {
            layer_toggles(app, ui);
            ui.separator();
            if ui.button("Fit the frame").clicked() {
                app.view.refit();
            }
        });
        ui.menu_button("Samples", |ui| {
            for s in crate::app::samples::samples() {
                if ui.button(format!("{} — {}", s.name, s.about)).clicked() {
                    ui.close();
                    app.open_scene(&s.path);
                }
            }
        });
        if let Some(doc) = &app.doc {
            ui.separator();
            let dirty = if doc.is_dirty() { " • unsaved" } else { "" };
            ui.label(format!("{}{dirty}", doc.path().display()));
        }
    });
}

fn layer_toggles(app: &mut UmbraApp, ui: &mut Ui) {
    let l = &mut app.layers;
    ui.checkbox(&mut l.object, "Object");
    ui.checkbox(&mut l.cast_shadow, "Cast shadow");
    ui.checkbox(&mut l.mask, "Input mask");
    ui.checkbox(&mut l.visible_shadow, "Visible shadow");
    ui.checkbox(&mut l.tp_fn_fp, "TP / FN / FP");
    ui.checkbox(&mut l.points_a, "Points A");
    ui.checkbox(&mut l.points_b, "Points B");
    ui.checkbox(&mut l.axes, "Marker axes");
    ui.checkbox(&mut l.light_arrow, "Light arrow");
}

pub fn status_bar(app: &mut UmbraApp, ui: &mut Ui) {
    // Notices fade after 8 s; errors stay until dismissed.
    app.notices.retain(|n| n.error || n.at.elapsed() < NOTICE_LIFETIME);
    ui.horizontal_wrapped(|ui| {
        // The last answer's warnings stay while it is shown: they say it may not be trusted.
        // Before any search, the input's own warnings (mask and object checks).
        let warnings = match (app.live.as_ref().filter(|l| l.estimate.is_some()), app.doc.as_ref()) {
            (Some(live), _) => live.warnings.clone(),
            (None, Some(doc)) => doc.prepared.warnings.clone(),
            (None, None) => Vec::new(),
        };
        for w in &warnings {
            ui.label(
                RichText::new(format!("warning: {}: {}", w.code, w.message)).color(Color32::from_rgb(255, 190, 60)),
            );
        }
        let mut dismiss = None;
        for (i, n) in app.notices.iter().enumerate().rev().take(3) {
            if n.error {
                ui.label(RichText::new(format!("Error: {}", n.text)).color(Color32::from_rgb(255, 120, 100)));
                if ui.small_button("dismiss").clicked() {
                    dismiss = Some(i);
                }
            } else {
                ui.label(RichText::new(&n.text).color(Color32::from_gray(170)));
            }
        }
        if let Some(i) = dismiss {
            app.notices.remove(i);
        }
    });
}

//! The dialogs: errors, "Open path…" and "New scene".

use std::path::PathBuf;

use super::*;
use crate::app::{NewSceneForm, UmbraApp};

pub fn dialogs(app: &mut UmbraApp, ctx: &egui::Context) {
    if app.show_open_path {
        let mut open = true;
        let mut go = false;
        egui::Window::new("Open a file by path").open(&mut open).collapsible(false).show(ctx, |ui| {
            ui.label("A scene (.toml), or a frame, mask (name containing \"mask\") or object for the open scene:");
            let r = ui.add(egui::TextEdit::singleline(&mut app.open_path).desired_width(420.0)).accessible_name("path");
            go = ui.button("Open").clicked() || (r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)));
        });
        if go {
            app.show_open_path = false;
            let p = PathBuf::from(app.open_path.trim());
            app.open_any(&p);
        }
        if !open {
            app.show_open_path = false;
        }
    }
    new_scene_dialog(app, ctx);
    if app.confirm_close {
        let modal = egui::Modal::new(egui::Id::unique("confirm close")).show(ctx, |ui| {
            ui.heading("Unsaved annotation");
            ui.label("The scene has changes that are not saved. They are autosaved beside the scene file.");
            let mut choice = None;
            ui.horizontal(|ui| {
                if ui.button("Save and quit").clicked() {
                    choice = Some(0);
                }
                if ui.button("Quit without saving").clicked() {
                    choice = Some(1);
                }
                if ui.button("Keep editing").clicked() {
                    choice = Some(2);
                }
            });
            choice
        });
        match modal.inner {
            Some(0) => {
                app.save();
                if app.doc.as_ref().is_none_or(|d| !d.is_dirty()) {
                    app.allow_close = true;
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
                app.confirm_close = false;
            }
            Some(1) => {
                app.allow_close = true;
                app.confirm_close = false;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            Some(_) => app.confirm_close = false,
            None if modal.should_close() => app.confirm_close = false,
            None => {}
        }
    }
}

fn new_scene_dialog(app: &mut UmbraApp, ctx: &egui::Context) {
    let Some(form) = &mut app.new_scene else { return };
    let mut open = true;
    let mut create = false;
    egui::Window::new("New scene").open(&mut open).collapsible(false).show(ctx, |ui| {
        egui::Grid::new("new scene").num_columns(2).show(ui, |ui| {
            for (label, value) in [
                ("Save as", &mut form.save_as),
                ("Frame", &mut form.frame),
                ("Mask", &mut form.mask),
                ("Frame with object", &mut form.frame_with_object),
            ] {
                let l = ui.label(label);
                ui.horizontal(|ui| {
                    ui.add(egui::TextEdit::singleline(value).desired_width(300.0)).labelled_by(l.id);
                    if ui.small_button("…").clicked() {
                        let picked = if label == "Save as" {
                            rfd::FileDialog::new().set_file_name("scene.toml").save_file()
                        } else {
                            rfd::FileDialog::new().add_filter("image", &["png", "jpg", "jpeg"]).pick_file()
                        };
                        if let Some(p) = picked {
                            *value = p.display().to_string();
                        }
                    }
                });
                ui.end_row();
            }
            ui.label("Object");
            ui.horizontal(|ui| {
                for (i, name) in ["box", "cylinder", "sphere", "glTF"].iter().enumerate() {
                    ui.selectable_value(&mut form.object, i, *name);
                }
            });
            ui.end_row();
            match form.object {
                0 => {
                    let l = ui.label("Size x, y, z");
                    ui.horizontal(|ui| {
                        for v in &mut form.size {
                            ui.add(egui::DragValue::new(v).speed(0.01).range(1e-6..=1e6)).labelled_by(l.id);
                        }
                    });
                }
                1 | 2 => {
                    let l = ui.label("Radius, height");
                    ui.horizontal(|ui| {
                        ui.add(egui::DragValue::new(&mut form.radius).speed(0.01).range(1e-6..=1e6)).labelled_by(l.id);
                        if form.object == 1 {
                            ui.add(egui::DragValue::new(&mut form.height).speed(0.01).range(1e-6..=1e6))
                                .labelled_by(l.id);
                        }
                    });
                }
                _ => {
                    let l = ui.label("glTF file");
                    ui.horizontal(|ui| {
                        ui.add(egui::TextEdit::singleline(&mut form.gltf).desired_width(300.0)).labelled_by(l.id);
                        if ui.small_button("…").clicked() {
                            if let Some(p) = pick("glTF", &["gltf", "glb"]) {
                                form.gltf = p.display().to_string();
                            }
                        }
                    });
                }
            }
            ui.end_row();
            let l = ui.label("Image size");
            ui.horizontal(|ui| {
                ui.add(egui::DragValue::new(&mut form.width).range(1..=20_000)).labelled_by(l.id);
                ui.add(egui::DragValue::new(&mut form.height_px).range(1..=20_000)).labelled_by(l.id);
            });
            ui.end_row();
            let l = ui.label("Vertical field of view (°)");
            ui.add(egui::DragValue::new(&mut form.fov_y_deg).range(1.0..=170.0).speed(0.1)).labelled_by(l.id);
            ui.end_row();
            let l = ui.label("Marker size");
            ui.add(egui::DragValue::new(&mut form.marker_size).range(1e-6..=1e6).speed(0.01)).labelled_by(l.id);
            ui.end_row();
            let l = ui.label("Pose R (9 numbers) and t (3)");
            ui.add(egui::TextEdit::multiline(&mut form.pose).desired_rows(2).hint_text("r11 r12 … r33 t1 t2 t3"))
                .labelled_by(l.id)
                .on_hover_text("leave empty to detect the marker in the frame");
            ui.end_row();
        });
        create = ui.button("Create").clicked();
    });
    if !open {
        app.new_scene = None;
        return;
    }
    if create {
        let form = form.clone();
        match build_new_scene(&form) {
            Ok(path) => {
                app.new_scene = None;
                app.open_scene(&path);
            }
            Err(e) => app.error(e),
        }
    }
}

fn build_new_scene(form: &NewSceneForm) -> Result<PathBuf, String> {
    use crate::scene::edit::{NewObject, NewScene};
    let path = |s: &str| (!s.trim().is_empty()).then(|| PathBuf::from(s.trim()));
    let scene_path = path(&form.save_as).ok_or("name the scene file to save")?;
    let mask = path(&form.mask).ok_or("a scene needs a mask")?;
    let pose = crate::scene::edit::parse_pose_text(&form.pose)?;
    let object = match form.object {
        0 => NewObject::Box { size: form.size },
        1 => NewObject::Cylinder { radius: form.radius, height: form.height },
        2 => NewObject::Sphere { radius: form.radius },
        _ => NewObject::Gltf { path: path(&form.gltf).ok_or("choose the glTF file")? },
    };
    let new = NewScene {
        frame: path(&form.frame),
        mask,
        frame_with_object: path(&form.frame_with_object),
        image_size: [form.width, form.height_px],
        fov_y_deg: form.fov_y_deg,
        k: None,
        pose,
        marker_size: form.marker_size,
        object,
    };
    crate::pipeline::save_new_scene(&new, &scene_path).map_err(|e| e.to_string())?;
    Ok(scene_path)
}

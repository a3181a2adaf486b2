//! The dialogs: errors, "Open path…", "Open stream" and "New scene".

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
    stream_dialog(app, ctx);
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
        ui.horizontal(|ui| {
            ui.selectable_value(&mut form.from_photo, true, "From a photo")
                .on_hover_text("detect the marker in your photo and solve the pose, as `umbra new` does");
            ui.selectable_value(&mut form.from_photo, false, "By hand")
                .on_hover_text("type the image size, field of view and pose, and give a mask");
        });
        if form.from_photo {
            photo_form(ui, form);
            create = ui.button("Create").clicked();
            return;
        }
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
        let built = if form.from_photo { build_scene_from_photo(&form) } else { build_new_scene(&form) };
        match built {
            Ok(path) => {
                app.new_scene = None;
                app.open_scene(&path);
            }
            Err(e) => app.error(e),
        }
    }
}

/// The form's "From a photo" fields: the same inputs as `umbra new`.
fn photo_form(ui: &mut egui::Ui, form: &mut NewSceneForm) {
    egui::Grid::new("new scene from a photo").num_columns(2).show(ui, |ui| {
        let rows: [(&str, &mut String, &str, Option<&[&str]>); 9] = [
            ("Save as", &mut form.save_as, "scene.toml", None),
            ("Photo", &mut form.frame, "the photo with the marker", Some(&["png", "jpg", "jpeg"][..])),
            (
                "Photo with object",
                &mut form.frame_with_object,
                "the same view with the real object, or:",
                Some(&["png", "jpg", "jpeg"][..]),
            ),
            (
                "Shadow mask",
                &mut form.mask,
                "a shadow mask of the view (white = shadow)",
                Some(&["png", "jpg", "jpeg"][..]),
            ),
            ("Marker", &mut form.marker, "tag36h11:8 (empty: the largest found)", None),
            ("Marker side", &mut form.marker_side, "as printed, with its unit: 5.3cm", None),
            (
                "Object",
                &mut form.object_spec,
                "box:5cm, cylinder:2cm,8cm, sphere:3cm or a .glb",
                Some(&["glb", "gltf"][..]),
            ),
            (
                "Calibration",
                &mut form.calibration,
                "optional: OpenCV's camera.yaml",
                Some(&["yaml", "yml", "json"][..]),
            ),
            ("Field of view (°)", &mut form.fov_text, "optional: vertical, else the photo's EXIF", None),
        ];
        for (label, value, hint, filter) in rows {
            let l = ui.label(label);
            ui.horizontal(|ui| {
                ui.add(egui::TextEdit::singleline(value).desired_width(300.0).hint_text(hint)).labelled_by(l.id);
                let picked = match filter {
                    _ if label == "Save as" => ui
                        .small_button("…")
                        .clicked()
                        .then(|| rfd::FileDialog::new().set_file_name("scene.toml").save_file())
                        .flatten(),
                    Some(extensions) => ui.small_button("…").clicked().then(|| pick(label, extensions)).flatten(),
                    None => None,
                };
                if let Some(p) = picked {
                    *value = p.display().to_string();
                }
            });
            ui.end_row();
        }
    });
}

/// Writes the scene of the "From a photo" form (as `umbra new`, the file saved only once it loads).
fn build_scene_from_photo(form: &NewSceneForm) -> Result<PathBuf, String> {
    use crate::pipeline::new_scene::{draft_new_scene, MarkerChoice, NewIntrinsics, NewObjectSpec, NewSceneRequest};
    let text = |s: &str| (!s.trim().is_empty()).then(|| s.trim().to_string());
    let scene_path = PathBuf::from(text(&form.save_as).ok_or("name the scene file to save")?);
    let frame = PathBuf::from(text(&form.frame).ok_or("choose the photo with the marker")?);
    let marker = text(&form.marker).map(|m| MarkerChoice::parse(&m)).transpose().map_err(|e| format!("Marker: {e}"))?;
    let object =
        text(&form.object_spec).map(|o| NewObjectSpec::parse(&o)).transpose().map_err(|e| format!("Object: {e}"))?;
    let intrinsics = match (text(&form.calibration), text(&form.fov_text)) {
        (Some(c), _) => NewIntrinsics::Calibration(PathBuf::from(c)),
        (None, Some(f)) => {
            NewIntrinsics::FovDeg(f.parse().map_err(|_| format!("Field of view: {f:?} is not a number of degrees"))?)
        }
        (None, None) => NewIntrinsics::Exif,
    };
    let frame_with_object = text(&form.frame_with_object).map(PathBuf::from);
    let mask = text(&form.mask).map(PathBuf::from);
    if frame_with_object.is_none() && mask.is_none() {
        // The app shows a scene with its shadow: without either there is none to show (the
        // command line's `umbra new` writes such a scene, for `umbra prepare` to make the mask).
        return Err("give the photo with the real object or a shadow mask: the app shows the scene's shadow".into());
    }
    let request = NewSceneRequest {
        scene_path: scene_path.clone(),
        frame,
        frame_with_object,
        mask,
        marker,
        size: text(&form.marker_side),
        object,
        intrinsics,
    };
    // The command line's flags are the form's fields here.
    let draft = draft_new_scene(&request).map_err(|e| {
        e.to_string()
            .replace("command line: ", "")
            .replace("--frame-with-object", "Photo with object")
            .replace("--mask", "Shadow mask")
            .replace("--frame", "Photo")
            .replace("--size", "Marker side")
            .replace("--marker", "Marker")
            .replace("--object", "Object")
            .replace("--calibration", "Calibration")
            .replace("--fov", "Field of view")
    })?;
    crate::base::write_atomic(&scene_path, draft.text.as_bytes()).map_err(|e| e.to_string())?;
    Ok(scene_path)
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

/// "Open stream": a camera (`camera:0`), a video file, a folder or a pattern of images, typed
/// (the file dialogs need a desktop portal that a bare X server lacks).
fn stream_dialog(app: &mut UmbraApp, ctx: &egui::Context) {
    let Some(mut source) = app.stream_dialog.take() else { return };
    let (mut open, mut go) = (true, false);
    egui::Window::new("Open stream").open(&mut open).collapsible(false).show(ctx, |ui| {
        ui.label("camera:N (/dev/videoN), a video file, a folder of images or a pattern like frames/*.png:");
        let r = ui.add(egui::TextEdit::singleline(&mut source).desired_width(420.0)).accessible_name("source");
        go = ui.button("Play").clicked() || (r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)));
    });
    if go {
        app.open_stream(source.trim());
    } else if open {
        app.stream_dialog = Some(source);
    }
}

//! The app's panels: menu, search parameters and run controls, result and exports,
//! annotation, the cap view, the viewport and the dialogs. Each panel reads and changes the
//! `UmbraApp` state; none of them computes anything the library does not.

use std::path::PathBuf;

use egui::{Color32, RichText, Ui};
use glam::DVec3;

use super::capview::{color_bar, show_cap};
use super::document::Backdrop;
use super::skyplot::{candidates_image, light_gizmo, show_sky, Mark};
use super::viewport::{self, Scenery};
use super::{light_from_az_el, NewSceneForm, UmbraApp};
use crate::base::angle_between;
use crate::base::azimuth_elevation_deg;
use crate::pipeline::ScorerChoice;
use crate::search::presets::{self, PRESETS};
use crate::search::Method;

const TRUTH_COLOR: Color32 = Color32::from_rgb(255, 80, 200);
const RESULT_COLOR: Color32 = Color32::from_rgb(120, 230, 255);
const INITIAL_COLOR: Color32 = Color32::from_rgb(200, 200, 200);

fn save_dialog(name: &str, ext: &str) -> Option<PathBuf> {
    rfd::FileDialog::new().set_file_name(name).add_filter(ext, &[ext]).save_file()
}

fn pick(filter: &str, exts: &[&str]) -> Option<PathBuf> {
    rfd::FileDialog::new().add_filter(filter, exts).pick_file()
}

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
            for s in super::samples::samples() {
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
    app.notices.retain(|n| n.error || n.at.elapsed().as_secs() < 8);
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

/// A labelled number field that kittest and screen readers find by its label.
fn number<T: egui::emath::Numeric>(
    ui: &mut Ui,
    label: &str,
    value: &mut T,
    range: std::ops::RangeInclusive<T>,
    speed: f64,
) -> bool {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        ui.add(egui::DragValue::new(value).range(range).speed(speed)).labelled_by(l.id).changed()
    })
    .inner
}

pub fn search_panel(app: &mut UmbraApp, ui: &mut Ui) {
    ui.heading("Search");
    let running = app.is_running();
    ui.add_enabled_ui(!running, |ui| {
        ui.horizontal(|ui| {
            let l = ui.label("Method");
            egui::ComboBox::from_id_salt("method")
                .selected_text(app.method.name())
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut app.method, Method::Umbra, "umbra").on_hover_text(
                        "umbra's method: global stage, continuous IoU, local optimizer, near-best region",
                    );
                    ui.selectable_value(&mut app.method, Method::Thesis, "thesis")
                        .on_hover_text("the thesis's method exactly: candidates, then r caps with a sector descent");
                })
                .response
                .labelled_by(l.id);
        });
        ui.horizontal(|ui| {
            let current = presets::matching(&app.params).map_or("custom", |p| p.name);
            let l = ui.label("Preset");
            egui::ComboBox::from_id_salt("preset")
                .selected_text(current)
                .show_ui(ui, |ui| {
                    for p in &PRESETS {
                        if ui.selectable_label(current == p.name, p.name).on_hover_text(p.description).clicked() {
                            app.params = p.params;
                        }
                    }
                })
                .response
                .labelled_by(l.id);
        });
        if app.method == Method::Umbra {
            ui.label(
                RichText::new("umbra's method sets its own stages; α, r, s, m × n drive the thesis's method.").small(),
            );
        }
        let p = &mut app.params;
        number(ui, "α (°)", &mut p.alpha_deg, 1e-4..=180.0, 0.1);
        number(ui, "r", &mut p.r, 0..=20, 0.05);
        number(ui, "s", &mut p.s, 0..=20, 0.05);
        number(ui, "m", &mut p.m, 1..=20_000, 1.0);
        number(ui, "n", &mut p.n, 1..=20_000, 1.0);
        ui.label(
            RichText::new(format!(
                "{} × {} = {} samples per cap, {} in all",
                p.m,
                p.n,
                p.m as u64 * p.n as u64,
                p.refine_evaluations()
            ))
            .small(),
        );
        ui.horizontal(|ui| {
            ui.label("Scorer");
            ui.selectable_value(&mut app.scorer, ScorerChoice::Cpu, "CPU");
            ui.selectable_value(&mut app.scorer, ScorerChoice::Gpu, "GPU");
            ui.selectable_value(&mut app.scorer, ScorerChoice::Auto, "auto");
        });
        if let Some(doc) = &mut app.doc {
            let names: Vec<String> = doc.scene.inputs.masks.iter().map(|(n, _)| n.clone()).collect();
            if !names.is_empty() {
                let mut choice = doc.mask_choice.clone();
                ui.horizontal(|ui| {
                    let l = ui.label("Mask");
                    egui::ComboBox::from_id_salt("mask")
                        .selected_text(choice.as_deref().unwrap_or("mask"))
                        .show_ui(ui, |ui| {
                            ui.selectable_value(&mut choice, None, "mask");
                            for n in &names {
                                ui.selectable_value(&mut choice, Some(n.clone()), n);
                            }
                        })
                        .response
                        .labelled_by(l.id);
                });
                if choice != doc.mask_choice {
                    if let Err(e) = doc.choose_mask(choice) {
                        app.notices.push(super::Notice {
                            text: e.to_string(),
                            error: true,
                            at: std::time::Instant::now(),
                        });
                    }
                }
            }
        }
        ui.checkbox(&mut app.stepping, "Step by step (demo)");
    });
    ui.horizontal(|ui| {
        if ui.add_enabled(!running && app.doc.is_some(), egui::Button::new("Run")).clicked() {
            app.start_search();
        }
        if ui.add_enabled(running, egui::Button::new("Cancel")).clicked() {
            app.cancel_search();
        }
    });
    if let (Some(run), true) = (&app.run, running) {
        if run.gate.is_stepping() {
            ui.horizontal(|ui| {
                if ui.button("Next step").clicked() || ui.input(|i| i.key_pressed(egui::Key::Space)) {
                    run.gate.grant();
                }
                if ui.button("Play to the end").clicked() {
                    run.gate.set_stepping(false);
                }
            });
        }
    }
    if let Some(live) = &app.live {
        let fraction = if live.total > 0 { live.done as f32 / live.total as f32 } else { 0.0 };
        ui.add(egui::ProgressBar::new(fraction).show_percentage());
        let mut line = format!("{} / {} directions, {:.0} /s", live.done, live.total, live.rate());
        if let Some(eta) = live.eta() {
            line += &format!(", {eta:.1} s left");
        }
        if let Some(s) = live.seconds {
            line += &format!(", {s:.2} s");
        }
        ui.label(RichText::new(line).small());
        if let Some(scorer) = live.scorer {
            ui.label(RichText::new(format!("scorer: {scorer}")).small());
        }
        ui.separator();
        ui.label(RichText::new(&live.caption).italics());
    }
}

fn fmt_vec(v: DVec3) -> String {
    format!("[{:.6}, {:.6}, {:.6}]", v.x, v.y, v.z)
}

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
            ui.label("uncertainty");
            ui.label(format!("within {:.4}° (score ≥ best − {:.5})", u.radius_deg, u.tolerance));
            ui.end_row();
            ui.label("ellipse");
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
        });
    }
    if let Some(est) = app.live.as_ref().and_then(|l| l.estimate.as_ref()) {
        if ui.button("Start from the search result").clicked() {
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

pub fn cap_panel(app: &mut UmbraApp, ui: &mut Ui) {
    let truth = app.doc.as_ref().and_then(|d| d.scene.truth).map(|t| t.light);
    let Some(live) = &mut app.live else {
        ui.label("The candidates, the caps and the IoU heatmap appear here while the search runs.");
        return;
    };
    ui.horizontal_top(|ui| {
        // The candidates on the sky.
        ui.vertical(|ui| {
            ui.label(RichText::new("Candidates (sky seen from above)").strong());
            let texture = match (&live.candidates, &app.candidates_texture) {
                (Some(c), Some((count, t))) if *count == c.count => Some(t.clone()),
                (Some(c), _) => {
                    let t = ui.ctx().load_texture(
                        "candidates",
                        candidates_image(&c.directions, &c.ious, 200),
                        Default::default(),
                    );
                    app.candidates_texture = Some((c.count, t.clone()));
                    Some(t)
                }
                _ => None,
            };
            let caps: Vec<(DVec3, f64)> = live.caps.iter().map(|c| (c.data.center, c.data.alpha_rad)).collect();
            let mut marks = Vec::new();
            if let Some(t) = truth {
                marks.push(Mark { light: t, color: TRUTH_COLOR, name: "truth" });
            }
            if let Some(c) = &live.candidates {
                marks.push(Mark { light: c.directions[c.best], color: INITIAL_COLOR, name: "initial" });
            }
            show_sky(ui, texture.as_ref(), &caps, &marks, 200.0);
            if let Some(c) = &live.candidates {
                ui.label(RichText::new(format!("{} candidates, best IoU {:.4}", c.count, c.ious[c.best])).small());
            }
        });
        ui.separator();
        // The selected cap.
        ui.vertical(|ui| {
            let count = live.caps.len();
            ui.horizontal(|ui| {
                ui.label(RichText::new("Cap").strong());
                if ui.add_enabled(app.selected_cap > 0, egui::Button::new("<")).clicked() {
                    app.selected_cap -= 1;
                }
                ui.label(if count == 0 {
                    "–".to_string()
                } else {
                    format!("{} / {count}", app.selected_cap.min(count - 1) + 1)
                });
                if ui.add_enabled(app.selected_cap + 1 < count, egui::Button::new(">")).clicked() {
                    app.selected_cap += 1;
                }
            });
            if count == 0 {
                region_plot(ui, live, truth);
                return;
            }
            let index = app.selected_cap.min(count - 1);
            let plot = &mut live.caps[index];
            let hovered = show_cap(ui, plot, truth, 220.0);
            color_bar(ui, plot.min_iou, plot.max_iou, 220.0);
            let text = match hovered {
                Some(i) => {
                    let (a, b) = (i / plot.data.n, i % plot.data.n);
                    format!("ring {} column {}: IoU {:.5}", a + 1, b + 1, plot.ious[i])
                }
                None => format!(
                    "α {:.4}°, {} × {}, best IoU {:.5}, {} sector levels",
                    plot.data.alpha_rad.to_degrees(),
                    plot.data.m,
                    plot.data.n,
                    plot.ious[plot.data.best],
                    plot.sectors.len()
                ),
            };
            ui.label(RichText::new(text).small());
        });
        ui.separator();
        ui.vertical(|ui| {
            ui.label(RichText::new("Best IoU against evaluations").strong());
            let points: Vec<[f64; 2]> = live.curve.clone();
            egui_plot::Plot::new("iou curve")
                .width(ui.available_width().max(200.0))
                .height(220.0)
                .x_axis_label("evaluations")
                .y_axis_label("best IoU")
                .allow_scroll(false)
                .show(ui, |plot| {
                    plot.line(egui_plot::Line::new("best IoU", egui_plot::PlotPoints::from(points.clone())));
                    plot.points(egui_plot::Points::new("stages", egui_plot::PlotPoints::from(points)).radius(3.0));
                });
        });
    });
}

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
                    app.notices.push(super::Notice { text: e.to_string(), error: true, at: std::time::Instant::now() });
                }
            }
            Some(_) => app.error("choose a vertex above the plane: a vertex on the plane is its own shadow"),
            None => app.error("that pixel does not see the marker plane"),
        }
    }
}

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
    let numbers: Vec<f64> = form
        .pose
        .split(|c: char| c.is_whitespace() || c == ',' || c == '[' || c == ']')
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<f64>().map_err(|_| format!("pose: {s:?} is not a number")))
        .collect::<Result<_, _>>()?;
    let pose = match numbers.len() {
        0 => None,
        12 => Some((
            [
                [numbers[0], numbers[1], numbers[2]],
                [numbers[3], numbers[4], numbers[5]],
                [numbers[6], numbers[7], numbers[8]],
            ],
            [numbers[9], numbers[10], numbers[11]],
        )),
        k => return Err(format!("pose: give 12 numbers (R row by row, then t), got {k}")),
    };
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
            }
        }
    }
}

/// umbra's near-best region around the answer, in azimuth/elevation degrees: its boundary,
/// its ellipse, the optimizer's last steps, the answer and the truth.
fn region_plot(ui: &mut Ui, live: &super::live::LiveSearch, truth: Option<DVec3>) {
    let Some(region) = &live.region else {
        let text = if live.grid.is_some() { "optimizing…" } else { "no cap yet" };
        ui.label(text);
        return;
    };
    ui.label(RichText::new("Near-best region (umbra)").strong());
    let deg = |v: DVec3| {
        let (a, e) = azimuth_elevation_deg(v);
        [a, e]
    };
    let answer = live.estimate.as_ref().map(|e| e.result.light).or(live.current);
    let center = answer.map(deg).unwrap_or([region.ellipse.center_azimuth_deg, region.ellipse.center_elevation_deg]);
    // Azimuth wraps at 360°: keep every point within 180° of the answer's.
    let unwrap = |p: [f64; 2]| [center[0] + (p[0] - center[0] + 180.0).rem_euclid(360.0) - 180.0, p[1]];
    let mut boundary: Vec<[f64; 2]> = region.boundary.iter().map(|&v| unwrap(deg(v))).collect();
    if let Some(first) = boundary.first().copied() {
        boundary.push(first);
    }
    let e = &region.ellipse;
    let ellipse: Vec<[f64; 2]> = (0..=64)
        .map(|k| {
            let t = k as f64 / 64.0 * std::f64::consts::TAU;
            let (a, b) = (e.semi_major_deg * t.cos(), e.semi_minor_deg * t.sin());
            let (sa, ca) = e.angle_deg.to_radians().sin_cos();
            let cos_el = e.center_elevation_deg.to_radians().cos().max(1e-6);
            [e.center_azimuth_deg + (a * ca - b * sa) / cos_el, e.center_elevation_deg + a * sa + b * ca]
        })
        .map(unwrap)
        .collect();
    let steps: Vec<[f64; 2]> =
        live.paths.iter().flat_map(|p| p.iter().rev().take(12)).map(|&v| unwrap(deg(v))).collect();
    egui_plot::Plot::new("region")
        .width(220.0)
        .height(220.0)
        .data_aspect(1.0)
        .x_axis_label("azimuth (°)")
        .y_axis_label("elevation (°)")
        .allow_scroll(false)
        .show(ui, |plot| {
            plot.line(
                egui_plot::Line::new("region", egui_plot::PlotPoints::from(boundary))
                    .color(Color32::from_rgb(255, 120, 120)),
            );
            plot.line(
                egui_plot::Line::new("ellipse", egui_plot::PlotPoints::from(ellipse)).color(Color32::from_gray(160)),
            );
            plot.points(
                egui_plot::Points::new("optimizer", egui_plot::PlotPoints::from(steps))
                    .radius(1.5)
                    .color(Color32::from_gray(120)),
            );
            plot.points(
                egui_plot::Points::new("answer", egui_plot::PlotPoints::from(vec![center]))
                    .radius(4.0)
                    .color(RESULT_COLOR),
            );
            if let Some(t) = truth {
                plot.points(
                    egui_plot::Points::new("truth", egui_plot::PlotPoints::from(vec![unwrap(deg(t))]))
                        .radius(4.0)
                        .color(TRUTH_COLOR)
                        .shape(egui_plot::MarkerShape::Cross),
                );
            }
        });
    ui.label(RichText::new(format!("radius {:.4}°, {} evaluations", region.radius_deg, region.evaluations)).small());
}

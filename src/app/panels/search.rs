//! The search panel: method, parameters and presets, scorer, run and cancel.

use egui::{RichText, Ui};

use super::*;
use crate::app::UmbraApp;
use crate::pipeline::ScorerChoice;
use crate::search::presets::{self, PRESETS};
use crate::search::Method;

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
            let mut names: Vec<String> = doc.scene.inputs.masks.iter().map(|(n, _)| n.clone()).collect();
            // The shadow extracted from the photos, where the scene has them (the pair, or the
            // photo with the object alone).
            if doc.scene.inputs.frame_with_object.is_some() {
                names.push(crate::scene::PHOTO_MASK.to_string());
            }
            // The scene's named photo variants ([inputs.photos.NAME]).
            names.extend(
                doc.scene.inputs.photos.iter().map(|v| format!("{}{}", crate::scene::PHOTO_VARIANT_PREFIX, v.name)),
            );
            if !names.is_empty() {
                let mut choice = doc.mask_choice.clone();
                ui.horizontal(|ui| {
                    let l = ui.label("Mask");
                    egui::ComboBox::from_id_salt("mask")
                        .selected_text(choice.as_deref().unwrap_or("mask"))
                        .show_ui(ui, |ui| {
                            ui.selectable_value(&mut choice, None, "mask");
                            for n in &names {
                                let label = if n == crate::scene::PHOTO_MASK {
                                    "photo (shadow from the photos)".to_string()
                                } else if let Some(v) = n.strip_prefix(crate::scene::PHOTO_VARIANT_PREFIX) {
                                    format!("{n} (shadow from the photos {v})")
                                } else {
                                    n.clone()
                                };
                                ui.selectable_value(&mut choice, Some(n.clone()), label);
                            }
                        })
                        .response
                        .labelled_by(l.id);
                });
                if choice != doc.mask_choice {
                    if let Err(e) = doc.choose_mask(choice) {
                        app.notices.push(crate::app::Notice {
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

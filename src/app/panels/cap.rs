//! The cap panel: the candidates, each refinement cap and its IoU heatmap, and umbra's
//! near-best region.

use egui::{Color32, RichText, Ui};
use glam::DVec3;

use super::*;
use crate::app::capview::{color_bar, show_cap};
use crate::app::skyplot::{candidates_image, show_sky, Mark};
use crate::app::UmbraApp;
use crate::base::azimuth_elevation_deg;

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
            let answer = live.estimate.as_ref().map(|e| e.result.light);
            let bound = live
                .estimate
                .as_ref()
                .and_then(|e| Some((e.result.light, e.uncertainty.as_ref()?.radius90_deg?.to_radians())));
            if let Some(a) = answer {
                marks.push(Mark { light: a, color: RESULT_COLOR, name: "result" });
            }
            show_sky(ui, texture.as_ref(), &caps, bound, &marks, 200.0);
            if let Some((_, r)) = bound {
                ui.label(
                    RichText::new(format!("blue ring: 90 % error bound, {:.3}°", r.to_degrees()))
                        .small()
                        .color(crate::app::skyplot::BOUND_COLOR),
                );
            }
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
            // A flat curve (the initial estimate already the best) would get a degenerate axis.
            let (lo, hi) =
                points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[1]), b.max(p[1])));
            let pad = if lo.is_finite() { ((hi - lo) * 0.1).max(1e-3) } else { 0.0 };
            egui_plot::Plot::new("iou curve")
                .include_y(if lo.is_finite() { lo - pad } else { 0.0 })
                .include_y(if hi.is_finite() { hi + pad } else { 1.0 })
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

/// umbra's near-best region around the answer, in azimuth/elevation degrees: its boundary,
/// its ellipse, the optimizer's last steps, the answer and the truth.
fn region_plot(ui: &mut Ui, live: &crate::app::live::LiveSearch, truth: Option<DVec3>) {
    let Some(region) = &live.region else {
        let text = if live.grid.is_some() { "optimizing…" } else { "no cap yet" };
        ui.label(text);
        return;
    };
    ui.label(RichText::new("Near-best region and 90 % bound").strong());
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
    let bound: Option<Vec<[f64; 2]>> = live.estimate.as_ref().and_then(|est| {
        let r90 = est.uncertainty.as_ref()?.radius90_deg?;
        Some(
            crate::app::skyplot::bound_ring(est.result.light, r90.to_radians(), 96)
                .into_iter()
                .map(|v| unwrap(deg(v)))
                .collect(),
        )
    });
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
            if let Some(ring) = bound {
                plot.line(
                    egui_plot::Line::new("90 % bound", egui_plot::PlotPoints::from(ring))
                        .color(crate::app::skyplot::BOUND_COLOR),
                );
            }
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
    let r90 = live.estimate.as_ref().and_then(|e| e.uncertainty.as_ref()?.radius90_deg);
    ui.label(
        RichText::new(format!(
            "red: near-best region, radius {:.4}° ({} evaluations){}",
            region.radius_deg,
            region.evaluations,
            r90.map_or(String::new(), |r| format!("; blue: 90 % error bound, {r:.4}°"))
        ))
        .small(),
    );
}

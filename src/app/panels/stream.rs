//! The live view's panels: the stream's composite in the viewport (the object drawn with the
//! filtered light and its shadow as dark as the frame's measured umbra ratio, with the marker
//! axes and the light arrow on top), and the side panel with the controls (pause, step,
//! record, close), the figures (pose status, the light and its bound, latency, frame rate,
//! dropped frames) and the light's track on the sky.

use egui::{Color32, RichText, Ui};
use glam::DVec3;

use crate::app::skyplot;
use crate::app::viewport::{self, Layers, Scenery};
use crate::app::UmbraApp;
use crate::base::azimuth_elevation_deg;
use crate::scene::camera::Camera;

pub fn stream_viewport(app: &mut UmbraApp, ui: &mut Ui) {
    let Some(view) = &app.stream else { return };
    let Some((_, frame)) = &view.frame else {
        ui.centered_and_justified(|ui| ui.label(format!("waiting for the first frame of {} …", view.described)));
        return;
    };
    let camera = view.camera();
    let light = view.track.back().map(|p| p.filtered);
    // The composite already holds the object and its shadow; the viewport adds what must stay
    // crisp: the marker's axes and the light's arrow, where the pose and a light are known.
    let layers = Layers {
        object: false,
        cast_shadow: false,
        mask: false,
        visible_shadow: false,
        tp_fn_fp: false,
        points_a: false,
        points_b: false,
        axes: app.layers.axes && camera.is_some(),
        light_arrow: app.layers.light_arrow && camera.is_some() && light.is_some(),
        bound_spread: false,
    };
    let fallback = Camera { k: view.k, width: view.size.0, height: view.size.1, r: glam::DMat3::IDENTITY, t: DVec3::Z };
    let camera = camera.unwrap_or(fallback);
    let scenery = Scenery {
        camera: &camera,
        mesh: &view.mesh,
        light: light.unwrap_or(DVec3::Z),
        frame: frame.clone(),
        overlay: None,
        points_a: &[],
        points_b: &[],
        marker_size: view.marker_size,
        chosen_vertex: None,
        bound_spread: Vec::new(),
    };
    app.viewport_rect = Some(ui.available_rect_before_wrap());
    let interaction = viewport::show(ui, &mut app.stream_view, &layers, &scenery, app.gpu);
    app.hover_pixel = interaction.hover;
}

pub fn stream_panel(app: &mut UmbraApp, ui: &mut Ui) {
    let Some(view) = &mut app.stream else { return };
    ui.heading("Live");
    ui.label(RichText::new(&view.described).monospace());
    let mut close = false;
    ui.horizontal(|ui| {
        let running = view.is_running();
        let paused = view.is_paused();
        if ui.add_enabled(running, egui::Button::new(if paused { "Play" } else { "Pause" })).clicked() {
            view.set_paused(!paused);
        }
        if ui.add_enabled(running, egui::Button::new("Step")).on_hover_text("one frame, then pause").clicked() {
            view.step();
        }
        let recording = view.recording.is_some();
        let label = if recording { "Stop recording" } else { "Record…" };
        if ui.add_enabled(running, egui::Button::new(label)).clicked() {
            if recording {
                view.stop_recording();
            } else if let Some(p) = rfd::FileDialog::new()
                .set_file_name("umbra-live.mp4")
                .add_filter("video", &["mp4", "mkv", "webm", "avi", "mov"])
                .save_file()
            {
                view.start_recording(p);
            }
        }
        if ui.button("Close").clicked() {
            close = true;
        }
    });
    if let Some(p) = &view.recording {
        ui.label(RichText::new(format!("recording to {}", p.display())).color(Color32::from_rgb(255, 90, 90)));
    }
    if let Some((summary, error)) = &view.ended {
        ui.label(format!("ended: {summary}"));
        if let Some(e) = error {
            ui.label(RichText::new(e).color(Color32::LIGHT_RED));
        }
    }
    ui.separator();
    stream_figures(view, ui);
    ui.separator();
    stream_sky(view, ui);
    if close {
        app.close_stream();
    }
}

fn stream_figures(view: &crate::app::stream::StreamView, ui: &mut Ui) {
    let row = |ui: &mut Ui, name: &str, value: String| {
        ui.horizontal(|ui| {
            ui.label(name);
            ui.label(RichText::new(value).monospace());
        });
    };
    let Some(line) = &view.last else {
        ui.label("no frame processed yet");
        return;
    };
    let status_color = match line.status {
        "tracked" | "detected" => Color32::from_rgb(120, 220, 120),
        _ => Color32::from_rgb(255, 150, 80),
    };
    ui.horizontal(|ui| {
        ui.label(format!("frame {} at {:.2} s", line.frame, line.time_s));
        ui.label(RichText::new(line.status).color(status_color).strong());
    });
    if let Some(e) = &line.error {
        ui.label(RichText::new(e).color(Color32::from_rgb(255, 180, 120)).small());
    }
    let light = |v: [f64; 3], r90: Option<f64>| {
        let (az, el) = azimuth_elevation_deg(DVec3::from_array(v));
        match r90 {
            Some(r) => format!("az {az:.2}° el {el:.2}° ±{r:.2}°"),
            None => format!("az {az:.2}° el {el:.2}°"),
        }
    };
    match &line.filtered {
        Some(f) => {
            row(ui, "filtered", light(f.light, Some(f.radius90_deg)));
            if f.changed {
                ui.label(RichText::new("the light changed: track restarted").color(Color32::from_rgb(255, 210, 40)));
            }
        }
        None => row(ui, "filtered", "no light yet".into()),
    }
    match line.light {
        Some(v) => {
            let how = line.search.unwrap_or("");
            row(ui, "this frame", format!("{} ({how})", light(v, line.radius90_deg)));
        }
        None => row(ui, "this frame", "no estimate".into()),
    }
    if let Some(r) = line.umbra_ratio {
        row(ui, "umbra ratio", format!("{r:.2}"));
    }
    if let Some((median, p95)) = view.latency_ms() {
        row(ui, "latency", format!("median {median:.0} ms, p95 {p95:.0} ms"));
    }
    let s = line.stages_ms;
    row(ui, "stages", format!("pose {:.0} evidence {:.0} search {:.0} ms", s.pose, s.evidence, s.search));
    if let Some(fps) = view.frame_rate() {
        row(ui, "frame rate", format!("{fps:.1} frames/s"));
    }
    row(
        ui,
        "frames",
        format!("{} processed, {} dropped, {} lost, {} changes", view.processed, line.dropped, view.lost, view.changes),
    );
}

fn stream_sky(view: &crate::app::stream::StreamView, ui: &mut Ui) {
    let filtered: Vec<DVec3> = view.track.iter().map(|p| p.filtered).collect();
    let measured: Vec<DVec3> = view.track.iter().filter_map(|p| p.measured).collect();
    let Some(now) = view.track.back() else {
        ui.label("the light's track appears here");
        return;
    };
    let r90 = now.radius90_deg.to_radians();
    ui.label("the light's track (yellow), each frame's estimate (gray), the 90 % bound (blue)");
    let width = ui.available_width().clamp(160.0, 320.0);
    skyplot::show_track(ui, &filtered, &measured, Some((now.filtered, r90)), width * 0.7);
    // Near the light: wide enough for the bound and the scatter of the recent frames since the
    // last change (the frames before it are of another light).
    let since_change = view.track.iter().rev().take(60).scan(false, |ended, p| {
        let keep = !*ended;
        *ended |= p.changed;
        keep.then_some(p)
    });
    let spread =
        since_change.filter_map(|p| p.measured).map(|m| crate::base::angle_between(m, now.filtered).to_degrees());
    let extent = (spread.fold(0.0, f64::max) * 2.4).max(now.radius90_deg * 2.6).clamp(0.5, 40.0);
    ui.label(format!("near the light, {extent:.1}° across"));
    skyplot::show_track_zoomed(ui, now.filtered, extent, &filtered, &measured, r90, width);
}

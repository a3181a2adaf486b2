//! The desktop app driven as a person would, through egui_kittest with wgpu (lavapipe in CI):
//! parameters set by their labels, the search run, cancelled and stepped, a light annotated,
//! saved and reloaded, and snapshots of the main views.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use glam::{DVec2, DVec3};
use umbra::app::recent::Recent;
use umbra::app::UmbraApp;
use umbra::base::angle_between;
use umbra::base::azimuth_elevation_deg;
use umbra::pipeline;
use umbra::scene::TruthKind;
use umbra::search::Method;
use umbra::search::SearchParams;

use egui::accesskit::Role;

/// The demo scene copied into a temporary folder, so saving never touches the repository.
fn demo_copy() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo");
    for entry in std::fs::read_dir(&demo).expect("demo folder") {
        let entry = entry.expect("entry");
        std::fs::copy(entry.path(), dir.path().join(entry.file_name())).expect("copy");
    }
    let scene = dir.path().join("scene.toml");
    (dir, scene)
}

fn harness(scene: &Path) -> Harness<'static, UmbraApp> {
    let scene = scene.to_path_buf();
    Harness::builder()
        .with_size(egui::Vec2::new(1440.0, 920.0))
        .wgpu()
        .build_eframe(move |cc| UmbraApp::new(cc, Some(scene), Recent::in_memory()))
}

/// Types `value` into the number field labelled `label` and presses Enter.
fn set_number(h: &mut Harness<'_, UmbraApp>, label: &str, value: &str) {
    h.get_by_role_and_label(Role::SpinButton, label).focus();
    h.step();
    h.get_by_role_and_label(Role::SpinButton, label).type_text(value);
    h.step();
    h.key_press(egui::Key::Enter);
    h.step();
    h.step();
}

fn step_until(h: &mut Harness<'_, UmbraApp>, what: &str, done: impl Fn(&UmbraApp) -> bool) {
    let started = Instant::now();
    // One frame first, so a click queued just before is handled.
    h.step();
    while !done(h.state()) {
        assert!(started.elapsed() < Duration::from_secs(300), "timed out waiting for {what}");
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    h.step();
    h.step();
}

fn finished(app: &UmbraApp) -> bool {
    app.live.as_ref().is_some_and(|l| l.is_finished())
}

fn has_label(h: &Harness<'_, UmbraApp>, text: &str) -> bool {
    h.query_all_by_label(text).next().is_some()
}

#[test]
fn the_default_umbra_search_in_the_app_shows_the_librarys_result_and_region() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    assert_eq!(h.state().method, Method::Umbra, "umbra's method is the default");
    h.get_by_label("Run").click();
    step_until(&mut h, "the search", finished);
    let prepared = pipeline::prepare(umbra::pipeline::load_scene(&scene).unwrap(), None).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let params = h.state().params;
    let expected = pipeline::run(&prepared, Method::Umbra, &params, &cancel, &mut |_| {}).unwrap();
    let live = h.state().live.as_ref().unwrap();
    let shown = live.estimate.as_ref().expect("an estimate");
    assert!(angle_between(shown.result.light, expected.result.light) < 1e-9);
    assert_eq!(shown.result.counts, expected.result.counts);
    let region = live.region.as_ref().expect("the near-best region reached the app");
    let truth = prepared.scene.truth.unwrap().light;
    assert!(angle_between(shown.result.light, truth).to_degrees() < 0.05);
    assert!(has_label(&h, &format!("{:.5}", expected.result.counts.iou())), "IoU shown");
    assert!(has_label_containing(&h, &format!("within {:.4}°", region.radius_deg)), "uncertainty shown");
    // One undo step returns to the light shown before the search (the scene's truth).
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.step();
    assert!(angle_between(h.state().doc.as_ref().unwrap().light, truth) < 1e-12);
}

fn has_label_containing(h: &Harness<'_, UmbraApp>, text: &str) -> bool {
    h.query_all_by_label_contains(text).next().is_some()
}

#[test]
fn thesis_search_run_in_the_app_shows_the_librarys_result() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    h.get_by_role_and_label(Role::ComboBox, "Method").click();
    for _ in 0..4 {
        h.step();
    }
    h.get_by_label("thesis").click();
    h.step();
    h.step();
    assert_eq!(h.state().method, Method::Thesis, "the method chosen in its menu");
    set_number(&mut h, "α (°)", "20");
    set_number(&mut h, "r", "2");
    set_number(&mut h, "s", "2");
    set_number(&mut h, "m", "33");
    set_number(&mut h, "n", "65");
    let params = SearchParams { alpha_deg: 20.0, r: 2, s: 2, m: 33, n: 65 };
    assert_eq!(h.state().params, params, "the fields set the parameters");

    h.get_by_label("Run").click();
    step_until(&mut h, "the search", finished);

    // The same search through the library.
    let prepared = pipeline::prepare(umbra::pipeline::load_scene(&scene).unwrap(), None).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let expected = pipeline::run(&prepared, Method::Thesis, &params, &cancel, &mut |_| {}).unwrap();

    let app = h.state();
    assert_eq!(app.live.as_ref().unwrap().method, Method::Thesis);
    let shown = app.live.as_ref().and_then(|l| l.estimate.as_ref()).expect("an estimate");
    assert_eq!(shown.result.light, expected.result.light);
    assert_eq!(shown.result.counts, expected.result.counts);
    assert_eq!(shown.evaluations, expected.evaluations);
    assert_eq!(app.live.as_ref().unwrap().caps.len(), 2, "both caps reached the cap view");
    // The viewport now shows the result.
    assert_eq!(app.doc.as_ref().unwrap().light, expected.result.light);

    // And the panel displays those numbers.
    let (az, el) = azimuth_elevation_deg(expected.result.light);
    assert!(has_label(&h, &format!("{:.5}", expected.result.counts.iou())), "IoU shown");
    assert!(has_label(&h, &format!("{az:.3}°")), "azimuth shown");
    assert!(has_label(&h, &format!("{el:.3}°")), "elevation shown");
    let truth = prepared.scene.truth.unwrap().light;
    let angle = angle_between(expected.result.light, truth).to_degrees();
    assert!(has_label(&h, &format!("{angle:.4}°")), "angle to the truth shown");
}

#[test]
fn a_search_can_be_stepped_and_cancelled_midway() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    h.get_by_label("Step by step (demo)").click();
    h.step();
    assert!(h.state().stepping);
    h.get_by_label("Run").click();
    // The worker pauses after the first candidate batch until "Next step".
    step_until(&mut h, "the first step", |a| a.live.as_ref().is_some_and(|l| l.done > 0));
    let done = h.state().live.as_ref().unwrap().done;
    for _ in 0..20 {
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(h.state().live.as_ref().unwrap().done, done, "paused between steps");
    h.get_by_label("Next step").click();
    step_until(&mut h, "the next step", |a| a.live.as_ref().is_some_and(|l| l.done > done));
    assert!(h.state().is_running());

    h.get_by_label("Cancel").click();
    step_until(&mut h, "the cancel", finished);
    let live = h.state().live.as_ref().unwrap();
    assert!(live.cancelled, "the run reports a cancel");
    assert!(live.estimate.is_none());
    assert!(!h.state().is_running());
    assert!(has_label(&h, "Cancelled."));
    // The app still works: a new run completes.
    h.get_by_label("Step by step (demo)").click();
    set_number(&mut h, "m", "17");
    set_number(&mut h, "n", "33");
    h.get_by_label("Run").click();
    step_until(&mut h, "a second search", finished);
    let live = h.state().live.as_ref().unwrap();
    assert!(
        live.estimate.is_some(),
        "second run: {:?} {} {} {:?} {}",
        live.error,
        live.caption,
        live.cancelled,
        live.seconds,
        live.params.m
    );
}

#[test]
fn an_annotated_light_is_saved_as_egt_and_reloads() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    let before = h.state().doc.as_ref().unwrap().light;
    set_number(&mut h, "Azimuth (°)", "123.5");
    set_number(&mut h, "Elevation (°)", "33.25");
    let doc = h.state().doc.as_ref().unwrap();
    let (az, el) = azimuth_elevation_deg(doc.light);
    assert!((az - 123.5).abs() < 1e-9 && (el - 33.25).abs() < 1e-9, "{az} {el}");
    assert!(doc.is_dirty());
    let annotated = doc.light;

    // Undo goes back one edit, redo forward.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.step();
    let undone = h.state().doc.as_ref().unwrap().light;
    assert!((azimuth_elevation_deg(undone).0 - 123.5).abs() < 1e-9, "the elevation edit is undone first");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.step();
    assert!(angle_between(h.state().doc.as_ref().unwrap().light, before) < 1e-12);
    for _ in 0..2 {
        h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
        h.step();
    }
    assert!(angle_between(h.state().doc.as_ref().unwrap().light, annotated) < 1e-12);

    h.get_by_label("Save as truth (egt)").click();
    h.step();
    assert!(!h.state().doc.as_ref().unwrap().is_dirty());
    let saved = umbra::pipeline::load_scene(&scene).expect("the saved scene loads");
    let truth = saved.truth.expect("a truth");
    assert_eq!(truth.kind, TruthKind::Egt);
    assert!(angle_between(truth.light, annotated) < 1e-8);
    // The rest of the file is kept.
    assert_eq!(saved.inputs.masks.len(), 2);

    // Reopened, the app shows the saved light.
    let h2 = harness(&scene);
    assert!(angle_between(h2.state().doc.as_ref().unwrap().light, annotated) < 1e-8);
}

#[test]
fn clicking_a_vertex_shadow_sets_the_light_that_casts_it() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    h.get_by_label("Click the shadow of a vertex").click();
    h.step();
    h.step();
    let app = h.state();
    let doc = app.doc.as_ref().unwrap();
    let vertex = doc.scene.mesh.vertices[app.annotate.vertex];
    assert!(vertex.z > 0.0, "the default vertex stands above the plane");
    let wanted = DVec3::new(-0.3, 0.5, 0.7).normalize();
    let shadow = vertex - wanted * (vertex.z / wanted.z);
    let pixel = doc.scene.camera.project(shadow).expect("visible");
    let rect = app.viewport_rect.expect("a viewport");
    let screen = app.view.to_screen(rect, DVec2::new(pixel.x, pixel.y));
    h.hover_at(screen);
    h.step();
    h.event(egui::Event::PointerButton {
        pos: screen,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: Default::default(),
    });
    h.step();
    h.event(egui::Event::PointerButton {
        pos: screen,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: Default::default(),
    });
    h.step();
    h.step();
    let light = h.state().doc.as_ref().unwrap().light;
    // Screen positions are f32 points: a few thousandths of a pixel.
    assert!(angle_between(light, wanted).to_degrees() < 0.05, "{light} vs {wanted}");
}

#[test]
fn clicking_an_edge_and_its_shadow_sets_the_light_with_its_radius() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    h.get_by_label("Click an edge and its shadow").click();
    h.step();
    h.step();
    let camera = h.state().doc.as_ref().unwrap().scene.camera;
    // The cube's vertical edge nearest the camera, its shadow cast by a light other than the
    // scene's truth.
    let eye = camera.center();
    let foot = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
        .map(|(x, y)| DVec3::new(x, y, 0.0))
        .into_iter()
        .min_by(|a, b| a.distance(eye).total_cmp(&b.distance(eye)))
        .unwrap();
    let top = foot + DVec3::Z;
    let wanted = DVec3::new(-0.3, 0.5, 0.7).normalize();
    let tip = top - wanted * (top.z / wanted.z);
    let before = h.state().doc.as_ref().unwrap().light;
    assert!(angle_between(before, wanted).to_degrees() > 10.0);
    for (i, p) in [foot, top, tip].into_iter().enumerate() {
        let app = h.state();
        let pixel = camera.project(p).expect("in view");
        let screen = app.view.to_screen(app.viewport_rect.expect("viewport"), pixel);
        click_at(&mut h, screen);
        let app = h.state();
        if i < 2 {
            assert_eq!(app.annotate.edge_clicks.len(), i + 1, "click {i} collected");
            assert_eq!(app.doc.as_ref().unwrap().light, before, "no light before the third click");
        }
    }
    h.step();
    let app = h.state();
    assert_eq!(app.annotate.edges.len(), 1);
    let found = app.annotate.edge_light.as_ref().expect("the edge gives a light");
    let doc = app.doc.as_ref().unwrap();
    // The light shown is the library's for the clicks the app received; screen positions are
    // f32 points, so it is the wanted light to a few thousandths of a pixel.
    let library = umbra::annotate::light_from_edges(&camera, None, &app.annotate.edges, 1.0).unwrap();
    assert!(angle_between(doc.light, library.light) < 1e-12);
    assert!(angle_between(doc.light, wanted).to_degrees() < 0.05, "{} vs {wanted}", doc.light);
    assert!((found.edges[0].height - 1.0).abs() < 1e-3);
    assert_eq!(doc.light_radius90_deg(), Some(found.radius90_deg));
    let radius90 = found.radius90_deg;
    let radius = format!("± {radius90:.2}° (90 %)");
    assert!(has_label_containing(&h, &radius), "the radius is shown: {radius}");

    // Saved, the light keeps its radius.
    h.get_by_label("Save as truth (egt)").click();
    h.step();
    let text = std::fs::read_to_string(&scene).unwrap();
    let saved = pipeline::scene_from_toml_str(&text, &scene).unwrap().truth.unwrap();
    assert_eq!(saved.kind, TruthKind::Egt);
    assert!(angle_between(saved.light, wanted).to_degrees() < 0.05);
    assert!((saved.radius90_deg.unwrap() - radius90).abs() < 1e-6);

    h.get_by_label("Clear the edges").click();
    h.step();
    assert!(h.state().annotate.edges.is_empty() && h.state().annotate.edge_light.is_none());
}

#[test]
fn a_bad_scene_is_reported_in_the_app_which_keeps_running() {
    let (dir, scene) = demo_copy();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, std::fs::read_to_string(&scene).unwrap().replace("size = 1.0", "size = -1.0")).unwrap();
    let mut h = harness(&scene);
    h.step();
    h.state_mut().open_scene(&bad);
    h.step();
    let app = h.state();
    let error = app.notices.iter().rev().find(|n| n.error).expect("an error notice");
    assert!(error.text.contains("bad.toml") && error.text.contains("marker.size"), "{}", error.text);
    // The scene that was open stays open.
    assert_eq!(app.doc.as_ref().unwrap().path(), scene.as_path());
    assert!(has_label(&h, &format!("Error: {}", error.text)), "the error is on screen");
}

#[test]
fn hostile_scenes_are_reported_in_the_app_which_keeps_running() {
    let (dir, scene) = demo_copy();
    let text = std::fs::read_to_string(&scene).unwrap();
    let png = std::fs::read(dir.path().join("mask.png")).unwrap();
    std::fs::write(dir.path().join("cut.png"), &png[..png.len() / 2]).unwrap();
    std::fs::write(dir.path().join("junk.gltf"), b"{ not json").unwrap();
    // A PNG header claiming 100000 × 100000 pixels (over the image size limit).
    let mut huge = png[..16].to_vec();
    huge.extend_from_slice(&100_000u32.to_be_bytes());
    huge.extend_from_slice(&100_000u32.to_be_bytes());
    huge.extend_from_slice(&png[24..]);
    std::fs::write(dir.path().join("huge.png"), &huge).unwrap();
    let cases = [
        ("nan_t.toml", text.replacen("t = [-0.259591583176", "t = [nan", 1), "camera.t"),
        ("typo.toml", text.replacen("[marker]\nsize", "[marker]\nsise", 1), "did you mean `size`?"),
        ("cut.toml", text.replacen("mask = \"mask.png\"", "mask = \"cut.png\"", 1), "inputs.mask"),
        ("huge.toml", text.replacen("mask = \"mask.png\"", "mask = \"huge.png\"", 1), "huge.png: inputs.mask"),
        (
            "gltf.toml",
            text.replacen("kind = \"box\"\nsize = [1.0, 1.0, 1.0]", "kind = \"gltf\"\npath = \"junk.gltf\"", 1),
            "object.path",
        ),
    ];
    let mut h = harness(&scene);
    h.step();
    for (name, text, needle) in cases {
        let bad = dir.path().join(name);
        std::fs::write(&bad, text).unwrap();
        let before = h.state().notices.len();
        h.state_mut().open_scene(&bad);
        h.step();
        let app = h.state();
        let error = app.notices[before..].iter().rev().find(|n| n.error).unwrap_or_else(|| panic!("{name}: no error"));
        assert!(error.text.contains(needle), "{name}: {}", error.text);
        assert_eq!(app.doc.as_ref().unwrap().path(), scene.as_path(), "{name}: the open scene changed");
        assert!(has_label(&h, &format!("Error: {}", error.text)), "{name}: the error is not on screen");
    }
}

/// Masks every widget whose label contains one of `parts` (paths and timings change between
/// runs), so the snapshot compares only what is deterministic.
fn mask_labels(h: &mut Harness<'_, UmbraApp>, parts: &[&str]) {
    let rects: Vec<egui::Rect> =
        parts.iter().flat_map(|p| h.query_all_by_label_contains(p).map(|n| n.rect()).collect::<Vec<_>>()).collect();
    // To the window's right edge: a longer temporary path must not move the mask's edge.
    for r in rects {
        // Labels of the left panel end at its edge; others run to the window's.
        let right = if r.min.x < 200.0 && r.min.y > 30.0 { 240.0 } else { 1440.0 };
        h.mask(egui::Rect::from_min_max(r.min - egui::Vec2::splat(2.0), egui::pos2(right, r.max.y + 2.0)));
    }
}

#[test]
fn snapshots_of_the_main_views() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    h.step();
    mask_labels(&mut h, &["scene.toml"]);
    h.snapshot_options("app_demo_opened", &snapshot_tolerance());

    set_number(&mut h, "m", "33");
    set_number(&mut h, "n", "129");
    h.get_by_label("Run").click();
    step_until(&mut h, "the search", finished);
    mask_labels(&mut h, &["scene.toml", "directions", " s (candidates", "/s", "evaluations in"]);
    h.snapshot_options("app_demo_after_search", &snapshot_tolerance());
}

/// lavapipe's rasterizer takes different SIMD paths on different CPUs, and the frame's texture
/// sampling then differs in a few hundred of the 1.3 million pixels (measured: 3 and 229 pixels
/// above kittest's 0.6 threshold between two machines of this kind). A layout or drawing change
/// moves thousands.
fn snapshot_tolerance() -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::new().max_failed_pixels(600)
}

fn click_at(h: &mut Harness<'_, UmbraApp>, screen: egui::Pos2) {
    h.hover_at(screen);
    h.step();
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: screen,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        });
        h.step();
    }
}

#[test]
fn four_clicked_corners_give_the_camera_pose() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    let original = h.state().doc.as_ref().unwrap().scene.camera;
    h.get_by_label("Click the marker's 4 corners").click();
    h.step();
    h.step();
    let half = h.state().doc.as_ref().unwrap().scene.marker.size / 2.0;
    for (x, y) in [(-half, -half), (half, -half), (half, half), (-half, half)] {
        let app = h.state();
        let pixel = original.project(DVec3::new(x, y, 0.0)).expect("corner in view");
        let screen = app.view.to_screen(app.viewport_rect.expect("viewport"), DVec2::new(pixel.x, pixel.y));
        click_at(&mut h, screen);
    }
    h.step();
    let doc = h.state().doc.as_ref().unwrap();
    let pose = doc.scene.pose.as_ref().expect("the pose now comes from the corners");
    assert_eq!(pose.source, umbra::pose::PoseSource::Corners);
    assert!(pose.reprojection_error_px < 0.05, "{}", pose.reprojection_error_px);
    let r = doc.scene.camera.r * original.r.transpose();
    let angle = ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(angle < 0.05, "rotation differs by {angle}°");
    assert!((doc.scene.camera.t - original.t).length() < 0.01 * original.t.length());
    assert!(doc.is_dirty(), "the corners wait to be saved");
}

#[test]
fn every_sample_scene_opens_from_the_samples_menu() {
    let samples = umbra::app::samples::samples();
    let names: Vec<&str> = samples.iter().map(|s| s.name.as_str()).collect();
    assert!(names.contains(&"demo") && names.contains(&"l_block") && names.contains(&"marker_pose"), "{names:?}");
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    for s in &samples {
        assert!(!s.about.is_empty(), "{} has a description", s.name);
        h.get_by_label("Samples").click();
        for _ in 0..3 {
            h.step();
        }
        h.get_by_label(&format!("{} — {}", s.name, s.about)).click();
        for _ in 0..3 {
            h.step();
        }
        let app = h.state();
        let open = app.doc.as_ref().expect("a scene is open").path().to_path_buf();
        assert_eq!(open, s.path, "{} opened", s.name);
        assert!(app.notices.iter().all(|n| !n.error), "{:?}", app.notices);
    }
    // The marker-pose sample has no R and t: its pose was detected.
    let pose = h.state().doc.as_ref().unwrap().scene.pose.clone();
    let last = samples.last().unwrap();
    if last.name == "marker_pose" {
        assert_eq!(pose.expect("detected").source, umbra::pose::PoseSource::Detected);
    }
}

#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn a_dropped_mask_replaces_the_scenes_mask_until_saved() {
    let (dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    let before = h.state().doc.as_ref().unwrap().prepared.mask.count();
    h.input_mut().dropped_files.push(std::sync::Arc::new(Dropped(dir.path().join("mask_soft.png"))));
    h.step();
    h.step();
    let doc = h.state().doc.as_ref().unwrap();
    assert!(doc.text.contains("mask = \"mask_soft.png\""), "{}", doc.text);
    assert_ne!(doc.prepared.mask.count(), before, "the soft mask is in use");
    assert!(doc.is_dirty());
    // Nothing is written until the user saves.
    assert!(std::fs::read_to_string(&scene).unwrap().contains("mask = \"mask.png\""));
}

#[test]
fn exports_write_the_result_file_and_a_light_gltf() {
    let (dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    h.get_by_label("Run").click();
    step_until(&mut h, "the search", finished);
    let result_path = dir.path().join("out/result.json");
    let gltf_path = dir.path().join("out/light.gltf");
    umbra::app::panels::export_result(h.state_mut(), result_path.clone());
    umbra::app::panels::export_light(h.state_mut(), gltf_path.clone());
    let light = h.state().live.as_ref().unwrap().estimate.as_ref().unwrap().result.light;
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&result_path).unwrap()).unwrap();
    assert_eq!(json["method"], "umbra");
    let written: Vec<f64> = json["light"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(angle_between(DVec3::new(written[0], written[1], written[2]), light) < 1e-9);
    assert!(json["uncertainty"]["radius_deg"].as_f64().unwrap() > 0.0);
    let gltf: serde_json::Value = serde_json::from_slice(&std::fs::read(&gltf_path).unwrap()).unwrap();
    let q: Vec<f64> = gltf["nodes"][1]["rotation"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let shine = glam::DQuat::from_xyzw(q[0], q[1], q[2], q[3]) * DVec3::NEG_Z;
    // glTF (x, y, z) is the marker's (x, −z, y): −Z of the light node shines along −v.
    let shine_marker = DVec3::new(shine.x, -shine.z, shine.y);
    assert!((shine_marker + light).length() < 1e-5, "{shine_marker} vs −{light}");
}

#[test]
fn edits_autosave_and_closing_with_unsaved_work_asks_first() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    set_number(&mut h, "Azimuth (°)", "200");
    let annotated = h.state().doc.as_ref().unwrap().light;
    // The autosave follows a pause in editing.
    std::thread::sleep(Duration::from_millis(1700));
    h.step();
    let autosave = umbra::app::document::autosave_path(&scene);
    assert!(autosave.is_file(), "autosave written");
    assert!(!std::fs::read_to_string(&scene).unwrap().contains("egt"), "the scene itself is untouched");

    // A close request with unsaved work is cancelled and a question shown.
    h.input_mut().viewports.entry(egui::ViewportId::ROOT).or_default().events.push(egui::ViewportEvent::Close);
    h.step();
    h.step();
    assert!(has_label(&h, "Unsaved annotation"), "the app asks before closing");
    h.get_by_label("Keep editing").click();
    h.step();
    h.step();
    assert!(!has_label(&h, "Unsaved annotation"));

    // Reopened, the autosaved annotation is offered back.
    let mut h2 = harness(&scene);
    h2.step();
    assert!(h2.state().doc.as_ref().unwrap().recovered.is_some());
    h2.get_by_label("Restore it").click();
    h2.step();
    assert!(angle_between(h2.state().doc.as_ref().unwrap().light, annotated) < 1e-9);
}

/// Types `text` into the text field labelled `label`.
fn set_text(h: &mut Harness<'_, UmbraApp>, label: &str, text: &str) {
    h.get_by_role_and_label(Role::TextInput, label).focus();
    h.step();
    h.get_by_role_and_label(Role::TextInput, label).type_text(text);
    h.step();
}

/// File → New scene…, the form open.
fn open_new_scene_form(h: &mut Harness<'_, UmbraApp>) {
    h.step();
    h.get_by_label("File").click();
    for _ in 0..4 {
        h.step();
    }
    h.get_by_label("New scene…").click();
    for _ in 0..3 {
        h.step();
    }
}

#[test]
fn a_new_scene_is_assembled_saved_and_opened() {
    let (dir, scene) = demo_copy();
    let demo = umbra::pipeline::load_scene(&scene).unwrap();
    let mut h = harness(&scene);
    open_new_scene_form(&mut h);
    h.get_by_label("By hand").click();
    for _ in 0..2 {
        h.step();
    }
    let new_path = dir.path().join("made/scene.toml");
    std::fs::create_dir_all(new_path.parent().unwrap()).unwrap();
    set_text(&mut h, "Save as", &new_path.display().to_string());
    set_text(&mut h, "Frame", &dir.path().join("frame.png").display().to_string());
    set_text(&mut h, "Mask", &dir.path().join("mask.png").display().to_string());
    let r = demo.camera.r.transpose().to_cols_array();
    let t = demo.camera.t;
    let pose: Vec<String> = r.iter().chain(&[t.x, t.y, t.z]).map(|x| format!("{x:.12}")).collect();
    let field = h.get_by_role_and_label(Role::MultilineTextInput, "Pose R (9 numbers) and t (3)");
    field.focus();
    h.step();
    h.get_by_role_and_label(Role::MultilineTextInput, "Pose R (9 numbers) and t (3)").type_text(&pose.join(" "));
    h.step();
    h.get_by_label("Create").click_accesskit();
    for _ in 0..3 {
        h.step();
    }
    let app = h.state();
    assert!(app.notices.iter().all(|n| !n.error), "{:?}", app.notices);
    assert!(app.new_scene.is_none(), "the form closed: {:?}", app.new_scene);
    let doc = app.doc.as_ref().expect("the new scene is open");
    assert_eq!(doc.path(), new_path.as_path());
    let made = umbra::pipeline::load_scene(&new_path).expect("the saved scene loads");
    assert!((made.camera.r - demo.camera.r).abs_diff_eq(glam::DMat3::ZERO, 1e-9));
    assert_eq!(
        made.inputs.mask.as_ref().unwrap().canonicalize().unwrap(),
        dir.path().join("mask.png").canonicalize().unwrap()
    );
    assert_eq!(made.mesh.vertices.len(), demo.mesh.vertices.len(), "a unit box by default");
}

/// File → New scene, from a photo (the default), does what `umbra new` does: the marker is
/// detected in the photo and the pose solved, the scene written with the side and field of view
/// typed, and opened. The photo is a synthetic frame whose camera is known.
#[test]
fn a_new_scene_from_a_photo_detects_its_marker_and_opens() {
    let (dir, scene) = demo_copy();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_umbra"))
        .args(["synth", "set", "--count", "1", "--seed", "11"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let truth = umbra::pipeline::load_scene(&dir.path().join("set/scene_000/scene.toml")).unwrap();
    let fov = 2.0 * (truth.camera.k.z_axis.y / truth.camera.k.y_axis.y).atan().to_degrees();
    let mut h = harness(&scene);
    open_new_scene_form(&mut h);
    let new_path = dir.path().join("mine.toml");
    set_text(&mut h, "Save as", &new_path.display().to_string());
    set_text(&mut h, "Photo", &dir.path().join("set/scene_000/frame.png").display().to_string());
    set_text(
        &mut h,
        "Photo with object",
        &dir.path().join("set/scene_000/frame_with_object.png").display().to_string(),
    );
    set_text(&mut h, "Marker side", "100cm");
    set_text(&mut h, "Field of view (°)", &format!("{fov:.6}"));
    h.get_by_label("Create").click_accesskit();
    for _ in 0..3 {
        h.step();
    }
    let app = h.state();
    assert!(app.notices.iter().all(|n| !n.error), "{:?}", app.notices);
    assert!(app.new_scene.is_none(), "the form closed: {:?}", app.new_scene);
    assert_eq!(app.doc.as_ref().expect("the new scene is open").path(), new_path.as_path());
    let made = umbra::pipeline::load_scene(&new_path).expect("the saved scene loads");
    assert_eq!(made.pose.as_ref().map(|p| p.source), Some(umbra::pose::PoseSource::Detected));
    let off = (made.camera.t - truth.camera.t).length() / truth.camera.t.length();
    assert!(off < 0.01, "t off by {:.3} %", off * 100.0);
    let text = std::fs::read_to_string(&new_path).unwrap();
    assert!(text.contains("frame = \"set/scene_000/frame.png\""), "relative paths: {text}");
}

/// An inverted mask: the status strip shows its warning as soon as the scene opens, and the
/// search's answer keeps it there with the answer's own (a low IoU).
#[test]
fn the_status_strip_shows_the_masks_and_the_answers_warnings() {
    let (dir, scene) = demo_copy();
    let mask = image::open(dir.path().join("mask.png")).unwrap().to_luma8();
    let mut inverted = mask.clone();
    inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
    inverted.save(dir.path().join("mask.png")).unwrap();
    let mut h = harness(&scene);
    h.step();
    assert!(has_label_containing(&h, "warning: mask_inverted: "), "the mask's warning is not shown");
    assert!(!has_label_containing(&h, "warning: low_iou"));
    h.get_by_label("Run").click();
    step_until(&mut h, "the search", finished);
    h.step();
    assert!(has_label_containing(&h, "warning: mask_inverted: "));
    assert!(has_label_containing(&h, "warning: low_iou: "), "the answer's warning is not shown");
}

#[test]
fn the_shadow_from_the_photos_can_be_chosen_as_the_mask() {
    let (_dir, scene) = demo_copy();
    let mut h = harness(&scene);
    h.step();
    h.get_by_role_and_label(Role::ComboBox, "Mask").click();
    h.run();
    h.get_by_label("photo (shadow from the photos)").click();
    h.run();
    let doc = h.state().doc.as_ref().expect("a document");
    assert_eq!(doc.prepared.mask_name, "photo");
    let photo = doc.prepared.selection_umbra.photo.as_ref().expect("the photo route's report");
    assert_eq!(photo.route, "pair");
    // The extracted shadow is about the demo's true visible shadow (11,219 pixels).
    let m = doc.prepared.mask.count() as f64;
    assert!((m - 11_219.0).abs() < 300.0, "{m} pixels");
}

/// A rendered sequence (static camera, steady sun) for the live view, with its truth.
fn live_sequence(dir: &Path) -> (PathBuf, PathBuf, DVec3) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_umbra"))
        .args(["synth", "seq", "--sequence", "--count", "10", "--camera-path", "static", "--seed", "3"])
        .current_dir(dir)
        .output()
        .expect("runs umbra synth");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let seq = dir.join("seq");
    let truth = std::fs::read_to_string(seq.join("truth.jsonl")).unwrap();
    let first: serde_json::Value = serde_json::from_str(truth.lines().next().unwrap()).unwrap();
    let l = &first["light"];
    let light = DVec3::new(l[0].as_f64().unwrap(), l[1].as_f64().unwrap(), l[2].as_f64().unwrap());
    (seq.join("scene.toml"), seq.join("frames"), light)
}

#[test]
fn the_live_view_plays_a_stream_with_its_track_pauses_steps_and_records() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, frames, truth) = live_sequence(dir.path());
    let source = frames.display().to_string();
    let mut h = Harness::builder()
        .with_size(egui::Vec2::new(1440.0, 920.0))
        .wgpu()
        .build_eframe(move |cc| UmbraApp::new_live(cc, scene, &source, Recent::in_memory()));
    // Paused at once: the frames come only one step at a time.
    let notices: Vec<String> = h.state().notices.iter().map(|n| n.text.clone()).collect();
    h.state().stream.as_ref().unwrap_or_else(|| panic!("the stream did not open: {notices:?}")).set_paused(true);
    step_until(&mut h, "the first frames", |app| app.stream.as_ref().unwrap().processed >= 1);
    let before = h.state().stream.as_ref().unwrap().processed;
    for _ in 0..20 {
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    let paused = h.state().stream.as_ref().unwrap().processed;
    assert!(paused <= before + 2, "paused, yet {before} → {paused} frames");
    h.get_by_label("Step").click();
    step_until(&mut h, "the stepped frame", |app| app.stream.as_ref().unwrap().processed > paused);
    assert_eq!(h.state().stream.as_ref().unwrap().processed, paused + 1, "one step, one frame");

    // Recording from here on, then playing to the end.
    let rec = dir.path().join("rec");
    h.state_mut().stream.as_mut().unwrap().start_recording(rec.clone());
    h.get_by_label("Play").click();
    step_until(&mut h, "the end of the stream", |app| !app.stream.as_ref().unwrap().is_running());
    let view = h.state().stream.as_ref().unwrap();
    assert!(view.ended.as_ref().unwrap().1.is_none(), "ended cleanly: {:?}", view.ended);
    assert!(view.processed >= 3, "{} frames processed", view.processed);
    let last = view.track.back().expect("a track");
    let off = angle_between(last.filtered, truth).to_degrees();
    assert!(off < 3.0, "the filtered light is {off}° from the truth");
    assert!(last.radius90_deg > 0.0 && last.radius90_deg < 10.0, "bound {}", last.radius90_deg);
    assert!(view.camera().is_some(), "the last frame's pose");
    let (_, texture) = view.frame.as_ref().expect("the composite shown");
    assert_eq!((texture.width, texture.height), view.size);
    assert!(has_label_containing(&h, "latency"), "the latency is shown");
    assert!(has_label_containing(&h, "filtered"), "the filtered light is shown");
    // The recording is finished when the stream ends: one image per frame recorded.
    step_until(&mut h, "the recording's end", |app| app.stream.as_ref().unwrap().recording.is_none());
    let recorded = std::fs::read_dir(&rec).map(|d| d.count()).unwrap_or(0);
    assert!(recorded >= 2, "{recorded} frames recorded");
    h.state_mut().close_stream();
    h.step();
    assert!(h.state().stream.is_none());
}

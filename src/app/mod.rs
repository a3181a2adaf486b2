//! The desktop app (egui/eframe + wgpu): open a scene, see the virtual object and its shadow
//! over the frame, tune the search and watch it run live, read the caps, annotate the light by
//! hand (EGT) and save it. A thin client of the library: everything it shows comes from
//! `pipeline`, `search` and `shadow`, the same code the CLI runs.
//!
//! One file per part: `document` (the open scene, undo, autosave), `worker` (the search on
//! its own thread), `live` (what the search has reported), `viewport` (the wgpu view),
//! `capview` and `skyplot` (the caps and the candidates), `stream` (the live view of a camera
//! or a video), `panels` (the side panels).

pub mod capview;
pub mod document;
pub mod live;
pub mod panels;
pub mod recent;
pub mod samples;
pub mod skyplot;
pub mod stream;
pub mod viewport;
pub mod worker;

use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

use egui::{Color32, Key, KeyboardShortcut, Modifiers};
use glam::DVec3;

use crate::pipeline::ScorerChoice;
use crate::search::Method;
use crate::search::SearchParams;
use document::{Backdrop, Document};
use live::LiveSearch;
use recent::Recent;
use viewport::{Layers, View};
use worker::{RunRequest, SearchRun};

/// A message shown in the status strip.
#[derive(Debug, Clone)]
pub struct Notice {
    pub text: String,
    pub error: bool,
    pub at: Instant,
}

/// Annotation tools' state.
#[derive(Debug, Clone)]
pub struct Annotate {
    /// Clicking the viewport places the shadow of `vertex`.
    pub click_mode: bool,
    /// Index into the object's vertices.
    pub vertex: usize,
    /// Clicking the viewport collects the marker's corners (the manual pose), when `Some`.
    pub corners: Option<Vec<[f64; 2]>>,
    /// Clicking the viewport collects vertical edges: foot, top, shadow tip, edge after edge.
    pub edge_mode: bool,
    /// The edges clicked in full.
    pub edges: Vec<crate::annotate::EdgeClicks>,
    /// The clicks of the edge being clicked (fewer than three), frame pixels.
    pub edge_clicks: Vec<glam::DVec2>,
    /// The click precision the edges' uncertainty assumes, pixels (standard deviation).
    pub click_sigma_px: f64,
    /// The light of `edges`, when they give one.
    pub edge_light: Option<crate::annotate::EdgeLight>,
}

impl Default for Annotate {
    fn default() -> Self {
        Annotate {
            click_mode: false,
            vertex: 0,
            corners: None,
            edge_mode: false,
            edges: Vec::new(),
            edge_clicks: Vec::new(),
            click_sigma_px: crate::annotate::edge::DEFAULT_CLICK_SIGMA_PX,
            edge_light: None,
        }
    }
}

/// The "New scene" form: from a photo (as `umbra new`: the marker detected, K from EXIF, a
/// calibration or a field of view, lengths with units), or by hand (every number typed).
#[derive(Debug, Clone)]
pub struct NewSceneForm {
    /// From a photo (the default) or by hand.
    pub from_photo: bool,
    /// From a photo: the marker (`tag36h11:8`; empty: the largest found).
    pub marker: String,
    /// From a photo: the printed marker's side with its unit.
    pub marker_side: String,
    /// From a photo: the object (`box:5cm`, `cylinder:2cm,8cm`, a model; empty: a cube of the
    /// marker's side).
    pub object_spec: String,
    /// From a photo: an OpenCV calibration file (empty: the field of view, else EXIF).
    pub calibration: String,
    /// From a photo: the vertical field of view, degrees (empty: EXIF).
    pub fov_text: String,
    pub save_as: String,
    pub frame: String,
    pub mask: String,
    pub frame_with_object: String,
    pub object: usize,
    pub size: [f64; 3],
    pub radius: f64,
    pub height: f64,
    pub gltf: String,
    pub width: u32,
    pub height_px: u32,
    pub fov_y_deg: f64,
    pub marker_size: f64,
    pub pose: String,
}

impl Default for NewSceneForm {
    fn default() -> Self {
        NewSceneForm {
            from_photo: true,
            marker: String::new(),
            marker_side: String::new(),
            object_spec: String::new(),
            calibration: String::new(),
            fov_text: String::new(),
            save_as: String::new(),
            frame: String::new(),
            mask: String::new(),
            frame_with_object: String::new(),
            object: 0,
            size: [1.0; 3],
            radius: 0.5,
            height: 1.0,
            gltf: String::new(),
            width: 640,
            height_px: 480,
            fov_y_deg: 40.0,
            marker_size: 1.0,
            pose: String::new(),
        }
    }
}

/// The app's whole state.
pub struct UmbraApp {
    pub doc: Option<Document>,
    pub method: Method,
    pub params: SearchParams,
    pub scorer: ScorerChoice,
    /// Run the search one step at a time (demo mode).
    pub stepping: bool,
    pub run: Option<SearchRun>,
    pub live: Option<LiveSearch>,
    pub layers: Layers,
    pub view: View,
    pub backdrop: Backdrop,
    /// The cap the cap view shows (index into `live.caps`).
    pub selected_cap: usize,
    caps_seen: usize,
    /// The light shown when the search started (undo returns to it).
    light_before_run: DVec3,
    pub annotate: Annotate,
    pub notices: Vec<Notice>,
    pub recent: Recent,
    /// The wgpu renderer is there (the viewport needs it).
    pub gpu: bool,
    pub open_path: String,
    pub show_open_path: bool,
    pub new_scene: Option<NewSceneForm>,
    confirm_close: bool,
    allow_close: bool,
    candidates_texture: Option<(usize, egui::TextureHandle)>,
    screenshot: Option<Receiver<Result<PathBuf, String>>>,
    pub viewport_rect: Option<egui::Rect>,
    /// The frame pixel under the pointer.
    pub hover_pixel: Option<glam::DVec2>,
    /// The live view's stream, while one is open (it replaces the still frame's views).
    pub stream: Option<stream::StreamView>,
    /// The scene a stream is opened for when no scene document is open (`umbra live SCENE`
    /// with a window: a stream's scene needs no frame or mask, which a document does).
    pub stream_scene: Option<PathBuf>,
    /// The "Open stream" dialog's source text, while it is shown.
    pub stream_dialog: Option<String>,
    /// The live view's zoom and pan (its frames may differ in size from the scene's).
    pub stream_view: View,
    ctx: egui::Context,
}

impl UmbraApp {
    /// The app as eframe creates it; `scene` is opened at once (the demo when `None`).
    pub fn new(cc: &eframe::CreationContext<'_>, scene: Option<PathBuf>, recent: Recent) -> UmbraApp {
        let mut app = UmbraApp::empty(cc, recent);
        match scene.map(Ok).unwrap_or_else(samples::demo_scene) {
            Ok(path) => app.open_scene(&path),
            Err(e) => app.error(format!("cannot find the demo scene: {e}")),
        }
        app
    }

    /// The app with nothing open yet.
    fn empty(cc: &eframe::CreationContext<'_>, recent: Recent) -> UmbraApp {
        let gpu = match &cc.wgpu_render_state {
            Some(state) => {
                viewport::ViewportRenderer::install(state);
                true
            }
            None => false,
        };
        cc.egui_ctx.set_visuals(egui::Visuals::dark());
        let mut app = UmbraApp {
            doc: None,
            method: Method::default(),
            params: SearchParams::default(),
            scorer: ScorerChoice::Cpu,
            stepping: false,
            run: None,
            live: None,
            layers: Layers::default(),
            view: View::default(),
            backdrop: Backdrop::Frame,
            selected_cap: 0,
            caps_seen: 0,
            light_before_run: DVec3::Z,
            annotate: Annotate::default(),
            notices: Vec::new(),
            recent,
            gpu,
            open_path: String::new(),
            show_open_path: false,
            new_scene: None,
            confirm_close: false,
            allow_close: false,
            candidates_texture: None,
            screenshot: None,
            viewport_rect: None,
            hover_pixel: None,
            stream: None,
            stream_scene: None,
            stream_dialog: None,
            stream_view: View::default(),
            ctx: cc.egui_ctx.clone(),
        };
        if !gpu {
            app.error("no wgpu adapter: the viewport cannot draw; the search and the other views still work");
        }
        app
    }

    /// The app playing `source` for `scene` in its live view (`umbra live SCENE --source SRC`).
    /// The scene opens as a document too when it has a frame and a mask; a stream's scene
    /// needs neither.
    pub fn new_live(cc: &eframe::CreationContext<'_>, scene: PathBuf, source: &str, recent: Recent) -> UmbraApp {
        let mut app = UmbraApp::empty(cc, recent);
        if let Ok(doc) = Document::open(&scene) {
            app.doc = Some(doc);
        }
        app.stream_scene = Some(scene);
        app.open_stream(source);
        app
    }

    /// Opens a stream (`camera:N`, a video file, a folder or glob of images) for the open
    /// scene, replacing any stream open.
    pub fn open_stream(&mut self, source: &str) {
        let (text, path) = match (&self.doc, &self.stream_scene) {
            (Some(doc), _) => (doc.text.clone(), doc.path().to_path_buf()),
            (None, Some(path)) => match std::fs::read_to_string(path) {
                Ok(text) => (text, path.clone()),
                Err(e) => return self.error(format!("{}: {e}", path.display())),
            },
            (None, None) => return self.error("open a scene first: the stream needs its camera, marker and object"),
        };
        self.close_stream();
        let ctx = self.ctx.clone();
        match stream::StreamView::open(&text, &path, source, move || ctx.request_repaint()) {
            Ok(view) => {
                self.info(format!("playing {}", view.described));
                self.stream_view.refit();
                self.stream = Some(view);
            }
            Err(e) => self.error(e.to_string()),
        }
    }

    /// Closes the stream (a recording in progress is finished) and returns to the scene.
    pub fn close_stream(&mut self) {
        if let Some(view) = self.stream.take() {
            for (error, text) in view.close() {
                self.notices.push(Notice { text, error, at: Instant::now() });
            }
        }
    }

    fn drain_stream(&mut self) {
        let Some(view) = &mut self.stream else { return };
        for (error, text) in view.drain() {
            self.notices.push(Notice { text, error, at: Instant::now() });
        }
    }

    pub fn error(&mut self, text: impl Into<String>) {
        self.notices.push(Notice { text: text.into(), error: true, at: Instant::now() });
    }

    pub fn info(&mut self, text: impl Into<String>) {
        self.notices.push(Notice { text: text.into(), error: false, at: Instant::now() });
    }

    /// Opens a scene file; on error the current scene stays open and the error is shown.
    pub fn open_scene(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => {
                self.run = None;
                self.live = None;
                self.selected_cap = 0;
                self.params = crate::search::SearchParams::from_section(&doc.scene.search);
                if let Some(m) = doc.scene.search.method.as_deref().and_then(Method::parse) {
                    self.method = m;
                }
                self.view.refit();
                self.backdrop = Backdrop::Frame;
                self.annotate = Annotate { vertex: top_vertex(&doc.scene.mesh), ..Annotate::default() };
                self.recent.add(path);
                self.info(format!("opened {}", path.display()));
                self.doc = Some(doc);
            }
            Err(e) => self.error(e.to_string()),
        }
    }

    /// Starts the search with the panel's parameters.
    pub fn start_search(&mut self) {
        let Some(doc) = &self.doc else {
            self.error("open a scene first");
            return;
        };
        if let Err(e) = self.params.validate() {
            self.error(e.to_string());
            return;
        }
        self.light_before_run = doc.light;
        let request = RunRequest {
            scene: doc.scene.clone(),
            mask: doc.mask_choice.clone(),
            method: self.method,
            params: self.params,
            scorer: self.scorer,
            stepping: self.stepping,
        };
        self.live = Some(LiveSearch::new(self.method, self.params));
        self.selected_cap = 0;
        self.caps_seen = 0;
        self.candidates_texture = None;
        let ctx = self.ctx.clone();
        self.run = Some(SearchRun::start(request, move || ctx.request_repaint()));
    }

    pub fn cancel_search(&mut self) {
        if let Some(run) = &self.run {
            run.cancel();
        }
    }

    pub fn is_running(&self) -> bool {
        self.run.is_some() && self.live.as_ref().is_some_and(|l| !l.is_finished())
    }

    /// Takes every message the worker has sent.
    fn drain_worker(&mut self) {
        let Some(run) = &self.run else { return };
        let messages: Vec<_> = run.messages.try_iter().collect();
        let Some(live) = &mut self.live else { return };
        let mut finished = false;
        for m in messages {
            finished |= matches!(m, worker::Message::Finished { .. });
            live.apply(m);
        }
        if let (Some(doc), Some(light)) = (&mut self.doc, live.current) {
            if !live.is_finished() || finished {
                doc.show_light(light);
            }
            if finished {
                doc.end_search_display(self.light_before_run);
                if let Some(est) = &live.estimate {
                    live.warnings =
                        crate::pipeline::warnings_after(&doc.prepared, est.result.light, est.result.counts.iou());
                }
            }
        }
        // A new cap is shown as it arrives; afterwards the user steps through them.
        if live.caps.len() > self.caps_seen {
            self.caps_seen = live.caps.len();
            self.selected_cap = live.caps.len() - 1;
        }
        if finished {
            let note = match (&live.error, live.cancelled) {
                (Some(_), true) => Some((false, "search cancelled".to_string())),
                (Some(e), false) => Some((true, format!("search failed: {e}"))),
                _ => None,
            };
            if let Some((error, text)) = note {
                self.notices.push(Notice { text, error, at: Instant::now() });
            }
        }
        if run.is_finished() && live.is_finished() {
            self.run = None;
        }
    }
}

/// The object vertex highest above the plane (its shadow is the easiest to point at).
fn top_vertex(mesh: &crate::scene::mesh::Mesh) -> usize {
    (0..mesh.vertices.len()).max_by(|&a, &b| mesh.vertices[a].z.total_cmp(&mesh.vertices[b].z)).unwrap_or(0)
}

impl eframe::App for UmbraApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame_ui(ui);
    }
}

impl UmbraApp {
    /// One frame of the whole UI (also what the tests drive).
    pub fn frame_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.ctx = ctx.clone();
        self.drain_worker();
        self.drain_stream();
        self.handle_dropped_files(&ctx);
        self.handle_shortcuts(&ctx);
        self.handle_close(&ctx);
        self.poll_screenshot();
        if let Some(doc) = &mut self.doc {
            match doc.autosave_if_due() {
                Some(Ok(_)) | None => {}
                Some(Err(e)) => {
                    self.notices.push(Notice { text: format!("autosave failed: {e}"), error: true, at: Instant::now() })
                }
            }
        }
        // Autosave and notices expire on their own: wake up when the next one is due, and only
        // then (an idle app draws nothing).
        if let Some(wait) = self.next_timed_change() {
            ctx.request_repaint_after(wait);
        }

        egui::Panel::top("menu").show(ui, |ui| panels::menu_bar(self, ui));
        egui::Panel::bottom("status").show(ui, |ui| panels::status_bar(self, ui));
        if self.stream.is_some() {
            egui::Panel::right("stream").resizable(true).default_size(340.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| panels::stream_panel(self, ui));
            });
            egui::CentralPanel::default().show(ui, |ui| panels::stream_viewport(self, ui));
            panels::dialogs(self, &ctx);
            return;
        }
        egui::Panel::left("search").resizable(true).default_size(270.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| panels::search_panel(self, ui));
        });
        egui::Panel::right("result").resizable(true).default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                panels::result_panel(self, ui);
                ui.separator();
                panels::annotation_panel(self, ui);
                ui.separator();
                panels::pose_panel(self, ui);
            });
        });
        egui::Panel::bottom("caps").resizable(true).default_size(300.0).show(ui, |ui| panels::cap_panel(self, ui));
        egui::CentralPanel::default().show(ui, |ui| panels::viewport_panel(self, ui));
        panels::dialogs(self, &ctx);
    }

    /// How long until something changes with no input: an autosave falls due, or an
    /// information notice expires (errors stay until dismissed).
    fn next_timed_change(&self) -> Option<Duration> {
        let autosave = self.doc.as_ref().and_then(|d| d.autosave_due_in());
        let notice = self
            .notices
            .iter()
            .filter(|n| !n.error)
            .map(|n| panels::NOTICE_LIFETIME.saturating_sub(n.at.elapsed()))
            .min();
        // A little after the moment, so the check that acts on it sees it passed.
        [autosave, notice].into_iter().flatten().min().map(|d| d + Duration::from_millis(30))
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty()).collect()
        });
        for path in dropped {
            self.open_any(&path);
        }
    }

    /// Opens whatever a file is by its extension: a scene, or a frame, mask or object for the
    /// open scene (a name with "mask" in it is taken as a mask).
    pub fn open_any(&mut self, path: &Path) {
        let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
        let name = path.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
        match ext.as_str() {
            "toml" => self.open_scene(path),
            "png" | "jpg" | "jpeg" if name.contains("mask") => self.replace_input(path, "inputs", "mask"),
            "png" | "jpg" | "jpeg" => self.replace_input(path, "inputs", "frame"),
            "gltf" | "glb" => self.replace_object(path),
            _ => self.error(format!(
                "{}: not a scene (.toml), an image (.png, .jpg) or an object (.gltf, .glb)",
                path.display()
            )),
        }
    }

    /// Points the open scene's `table.key` at `path` (kept in the app until saved).
    pub fn replace_input(&mut self, path: &Path, table: &str, key: &str) {
        let Some(doc) = &mut self.doc else {
            self.error("open or create a scene first: drop a scene.toml, or use File > New scene");
            return;
        };
        let result = crate::scene::edit::with_path(&doc.text, doc.path(), table, key, path)
            .and_then(|text| doc.replace_text(text));
        match result {
            Ok(()) => self.info(format!("{table}.{key} = {} (save to keep it)", path.display())),
            Err(e) => self.error(e.to_string()),
        }
    }

    /// Replaces the object by a glTF file.
    pub fn replace_object(&mut self, path: &Path) {
        let Some(doc) = &mut self.doc else {
            self.error("open or create a scene first");
            return;
        };
        let result =
            crate::scene::edit::with_gltf_object(&doc.text, doc.path(), path).and_then(|t| doc.replace_text(t));
        match result {
            Ok(()) => self.info(format!("object = {} (save to keep it)", path.display())),
            Err(e) => self.error(e.to_string()),
        }
    }

    fn handle_shortcuts(&mut self, ctx: &egui::Context) {
        let command = |key| KeyboardShortcut::new(Modifiers::COMMAND, key);
        // Redo first: egui matches Ctrl+Z even when Shift is held too.
        let redo = ctx.input_mut(|i| {
            i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z))
                || i.consume_shortcut(&command(Key::Y))
        });
        let undo = ctx.input_mut(|i| i.consume_shortcut(&command(Key::Z)));
        let save = ctx.input_mut(|i| i.consume_shortcut(&command(Key::S)));
        let open = ctx.input_mut(|i| i.consume_shortcut(&command(Key::O)));
        if let Some(doc) = &mut self.doc {
            if redo {
                doc.redo();
            } else if undo {
                doc.undo();
            }
        }
        if save {
            self.save();
        }
        if open {
            self.pick_scene();
        }
    }

    /// Saves the open scene (the annotated light as its truth, kind "egt").
    pub fn save(&mut self) {
        let Some(doc) = &mut self.doc else { return };
        match doc.save() {
            Ok(()) => {
                let p = doc.path().display().to_string();
                self.info(format!("saved {p}"));
            }
            Err(e) => self.error(format!("not saved: {e}")),
        }
    }

    pub fn pick_scene(&mut self) {
        if let Some(path) = rfd::FileDialog::new().add_filter("umbra scene", &["toml"]).pick_file() {
            self.open_scene(&path);
        } else {
            self.show_open_path = true;
        }
    }

    fn handle_close(&mut self, ctx: &egui::Context) {
        if ctx.input(|i| i.viewport().close_requested()) {
            let dirty = self.doc.as_ref().is_some_and(|d| d.is_dirty());
            if dirty && !self.allow_close {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.confirm_close = true;
            } else {
                self.cancel_search();
            }
        }
    }

    fn poll_screenshot(&mut self) {
        let Some(rx) = &self.screenshot else { return };
        if let Ok(result) = rx.try_recv() {
            self.screenshot = None;
            match result {
                Ok(p) => self.info(format!("wrote {}", p.display())),
                Err(e) => self.error(e),
            }
        }
    }

    /// Saves the viewport's pixels (as shown, overlays included) to a PNG at the next frame.
    pub fn export_viewport_png(&mut self, ctx: &egui::Context, path: PathBuf) {
        let Some(rect) = self.viewport_rect else {
            self.error("no viewport to export");
            return;
        };
        let (tx, rx) = channel();
        self.screenshot = Some(rx);
        let ppp = ctx.pixels_per_point();
        ctx.request_screenshot(move |image| {
            let result = crop_png(&image, rect, ppp).and_then(|bytes| {
                crate::base::write_atomic(&path, &bytes).map_err(|e| e.to_string()).map(|_| path.clone())
            });
            let _ = tx.send(result);
        });
    }
}

/// The part of a screenshot under `rect` (points), as PNG bytes.
fn crop_png(image: &egui::ColorImage, rect: egui::Rect, ppp: f32) -> Result<Vec<u8>, String> {
    let [w, h] = image.size;
    let x0 = ((rect.min.x * ppp).round().max(0.0) as usize).min(w);
    let y0 = ((rect.min.y * ppp).round().max(0.0) as usize).min(h);
    let x1 = ((rect.max.x * ppp).round().max(0.0) as usize).min(w);
    let y1 = ((rect.max.y * ppp).round().max(0.0) as usize).min(h);
    if x1 <= x0 || y1 <= y0 {
        return Err("the viewport is empty".into());
    }
    let mut out = image::RgbaImage::new((x1 - x0) as u32, (y1 - y0) as u32);
    for y in y0..y1 {
        for x in x0..x1 {
            let c: Color32 = image.pixels[y * w + x];
            out.put_pixel((x - x0) as u32, (y - y0) as u32, image::Rgba(c.to_srgba_unmultiplied()));
        }
    }
    let mut bytes = std::io::Cursor::new(Vec::new());
    out.write_to(&mut bytes, image::ImageFormat::Png).map_err(|e| e.to_string())?;
    Ok(bytes.into_inner())
}

/// Opens the app window on `scene` (the bundled demo when `None`) and runs until it closes.
pub fn run(scene: Option<PathBuf>) -> anyhow::Result<()> {
    run_native(Box::new(move |cc| UmbraApp::new(cc, scene, Recent::load_default())))
}

/// Opens the app window playing `source` for `scene` in the live view.
pub fn run_live(scene: PathBuf, source: String) -> anyhow::Result<()> {
    run_native(Box::new(move |cc| UmbraApp::new_live(cc, scene, &source, Recent::load_default())))
}

type MakeApp = Box<dyn FnOnce(&eframe::CreationContext<'_>) -> UmbraApp>;

fn run_native(make: MakeApp) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("umbra")
            .with_inner_size([1440.0, 920.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native("umbra", options, Box::new(move |cc| Ok(Box::new(make(cc))))).map_err(|e| {
        anyhow::anyhow!(
            "cannot open the app window: {e}. Without a display, run the same search headless: \
             umbra estimate assets/demo/scene.toml"
        )
    })
}

/// A unit light from azimuth and elevation in degrees (docs/conventions.md's angles).
pub fn light_from_az_el(az_deg: f64, el_deg: f64) -> DVec3 {
    let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
    DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
}

//! The open scene: its file text (the source of truth, edited as TOML so nothing else in the
//! file is lost), the scene derived from it, the images the viewport shows, the prepared mask
//! and scorer, and the light being looked at or annotated, with undo, autosave and the dirty
//! state that makes closing ask first.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::DVec3;

use super::viewport::{overlay_rgba, Layers, Texture};
use crate::base::write_atomic;
use crate::pipeline::{self, Prepared};
use crate::scene::edit;
use crate::scene::{Scene, TruthKind};
use crate::{Error, Result};

/// How long after the last edit the autosave is written.
const AUTOSAVE_AFTER: Duration = Duration::from_millis(1500);

/// A new id for texture content.
pub fn next_texture_id() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// Which picture the viewport shows under the overlays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backdrop {
    #[default]
    Frame,
    /// The same view with a real object (`inputs.frame_with_object`), for EGT annotation.
    FrameWithObject,
    /// The photo mask's ratio image (photo / frame, or photo / lit level on the single route),
    /// 1 shown as mid-gray: where the light dropped, and by how much.
    Ratio,
}

pub struct Document {
    /// The scene file's text as edited in the app.
    pub text: String,
    /// The text as last read from or written to disk.
    saved_text: String,
    pub scene: Scene,
    pub mask_choice: Option<String>,
    /// Mask, points A and B and the CPU scorer, for the overlays and the result panel.
    pub prepared: Prepared,
    pub frame: Arc<Texture>,
    pub frame_with_object: Option<Arc<Texture>>,
    /// The ratio image, when the mask is the one from the photos.
    pub ratio: Option<Arc<Texture>>,
    /// The light the viewport shows: annotated, typed, or taken from a search.
    pub light: DVec3,
    /// True when the user set the light by hand since the last save.
    pub light_edited: bool,
    /// A light computed with an uncertainty (from edges and their shadows) and its 90 % radius,
    /// degrees: saved as `[truth] radius90_deg` while that light is the one shown.
    radius90: Option<(DVec3, f64)>,
    undo: Vec<DVec3>,
    redo: Vec<DVec3>,
    last_edit: Option<Instant>,
    autosaved: bool,
    /// An autosaved annotation found when the scene was opened.
    pub recovered: Option<DVec3>,
    overlay_cache: Option<((u64, u64, u64, Layers), Arc<Texture>)>,
}

impl Document {
    /// Opens a scene file.
    pub fn open(path: &Path) -> Result<Document> {
        let text = std::fs::read_to_string(path).map_err(|error| Error::Read { path: path.to_path_buf(), error })?;
        let mut doc = Document::from_text(path, text.clone(), None)?;
        doc.saved_text = text;
        doc.recovered = read_autosave(path);
        Ok(doc)
    }

    /// A document from scene text as if it were the file at `path` (nothing is written).
    pub fn from_text(path: &Path, text: String, mask_choice: Option<String>) -> Result<Document> {
        let scene = crate::pipeline::scene_from_toml_str(&text, path)?;
        let prepared = pipeline::prepare(scene.clone(), mask_choice.as_deref())?;
        let frame_with_object = match &scene.inputs.frame_with_object {
            Some(p) => Some(Arc::new(load_frame(p, "inputs.frame_with_object", &scene)?)),
            None => None,
        };
        // A scene of one photo shows that photo.
        let frame = match (&scene.inputs.frame, &frame_with_object) {
            (Some(p), _) => Arc::new(load_frame(p, "inputs.frame", &scene)?),
            (None, Some(photo)) => photo.clone(),
            (None, None) => Arc::new(mask_backdrop(&prepared, &scene)),
        };
        let ratio = ratio_texture(&prepared, &scene)?;
        let light = scene.truth.map(|t| t.light).unwrap_or_else(|| DVec3::new(0.4, 0.3, 0.8).normalize());
        Ok(Document {
            saved_text: String::new(),
            text,
            scene,
            mask_choice,
            prepared,
            frame,
            frame_with_object,
            ratio: ratio.map(Arc::new),
            light,
            light_edited: false,
            radius90: None,
            undo: Vec::new(),
            redo: Vec::new(),
            last_edit: None,
            autosaved: false,
            recovered: None,
            overlay_cache: None,
        })
    }

    pub fn path(&self) -> &Path {
        &self.scene.path
    }

    /// Unsaved work: an annotated light or an edited scene file.
    pub fn is_dirty(&self) -> bool {
        self.light_edited || self.text != self.saved_text
    }

    /// Sets the light by hand (annotation); `v` need not be unit length. A light at or below
    /// the plane casts no shadow on it and is refused.
    pub fn annotate(&mut self, v: DVec3) -> Result<()> {
        let v = checked_light(v)?;
        if (v - self.light).length() < 1e-12 {
            return Ok(());
        }
        self.push_undo();
        self.light = v;
        self.light_edited = true;
        self.touch();
        Ok(())
    }

    /// Sets the light by hand with its 90 % uncertainty radius (degrees), which is saved with it
    /// as long as the light is not changed.
    pub fn annotate_with_radius(&mut self, v: DVec3, radius90_deg: f64) -> Result<()> {
        self.annotate(v)?;
        self.radius90 = Some((self.light, radius90_deg));
        Ok(())
    }

    /// The 90 % radius of the light shown, when it was computed with one.
    pub fn light_radius90_deg(&self) -> Option<f64> {
        self.radius90.filter(|(l, _)| (*l - self.light).length() < 1e-12).map(|(_, r)| r)
    }

    /// Continues an edit already on the undo stack (a drag): no new undo step.
    pub fn annotate_continue(&mut self, v: DVec3) -> Result<()> {
        self.light = checked_light(v)?;
        self.light_edited = true;
        self.touch();
        Ok(())
    }

    /// Shows a light a running search is looking at (no undo step: a search shows hundreds).
    pub fn show_light(&mut self, v: DVec3) {
        if let Ok(v) = checked_light(v) {
            self.light = v;
            self.overlay_cache = None;
        }
    }

    /// Ends a search's display: one undo step returns to `before`, the light shown before it.
    pub fn end_search_display(&mut self, before: DVec3) {
        if (before - self.light).length() > 1e-12 {
            self.undo.push(before);
            self.redo.clear();
        }
    }

    pub fn push_undo(&mut self) {
        self.undo.push(self.light);
        self.redo.clear();
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo(&mut self) {
        if let Some(v) = self.undo.pop() {
            self.redo.push(self.light);
            self.light = v;
            self.light_edited = true;
            self.touch();
        }
    }

    pub fn redo(&mut self) {
        if let Some(v) = self.redo.pop() {
            self.undo.push(self.light);
            self.light = v;
            self.light_edited = true;
            self.touch();
        }
    }

    fn touch(&mut self) {
        self.last_edit = Some(Instant::now());
        self.autosaved = false;
        self.overlay_cache = None;
    }

    /// The text the file would hold if saved now: the edited text, with the annotated light
    /// as the truth (kind "egt", and its 90 % radius when it has one) when the light was set by hand.
    pub fn text_to_save(&self) -> Result<String> {
        if self.light_edited {
            edit::with_truth_radius(&self.text, self.path(), self.light, TruthKind::Egt, self.light_radius90_deg())
        } else {
            Ok(self.text.clone())
        }
    }

    /// Saves the scene file atomically (the annotated light as its truth, kind "egt") and
    /// removes the autosave.
    pub fn save(&mut self) -> Result<()> {
        let text = self.text_to_save()?;
        let scene = crate::pipeline::scene_from_toml_str(&text, self.path())?;
        write_atomic(self.path(), text.as_bytes())?;
        self.scene.truth = scene.truth;
        self.prepared.scene.truth = scene.truth;
        self.text = text.clone();
        self.saved_text = text;
        self.light_edited = false;
        let _ = std::fs::remove_file(autosave_path(self.path()));
        self.autosaved = true;
        Ok(())
    }

    /// How long until the autosave is due, when one is pending.
    pub fn autosave_due_in(&self) -> Option<Duration> {
        let last = self.last_edit?;
        (!self.autosaved && self.is_dirty()).then(|| AUTOSAVE_AFTER.saturating_sub(last.elapsed()))
    }

    /// Writes the autosave beside the scene file once the user has paused editing.
    /// Returns the path written, if any.
    pub fn autosave_if_due(&mut self) -> Option<Result<PathBuf>> {
        let due = self.last_edit.is_some_and(|t| t.elapsed() >= AUTOSAVE_AFTER);
        if self.autosaved || !due || !self.is_dirty() {
            return None;
        }
        self.autosaved = true;
        let path = autosave_path(self.path());
        Some(self.text_to_save().and_then(|text| write_atomic(&path, text.as_bytes())).map(|_| path))
    }

    /// Takes the autosaved light found on open as the annotation.
    pub fn restore_recovered(&mut self) -> Result<()> {
        match self.recovered.take() {
            Some(v) => self.annotate(v),
            None => Ok(()),
        }
    }

    /// Drops the autosave found on open.
    pub fn discard_recovered(&mut self) {
        self.recovered = None;
        let _ = std::fs::remove_file(autosave_path(self.path()));
    }

    /// Replaces the scene text (an input swapped, corners clicked) and rebuilds what depends
    /// on it; on error the document is left as it was.
    pub fn replace_text(&mut self, text: String) -> Result<()> {
        let mut next = Document::from_text(self.path(), text, self.mask_choice.clone())?;
        next.saved_text = std::mem::take(&mut self.saved_text);
        next.light = self.light;
        next.light_edited = self.light_edited;
        next.radius90 = self.radius90;
        next.undo = std::mem::take(&mut self.undo);
        next.redo = std::mem::take(&mut self.redo);
        next.last_edit = Some(Instant::now());
        *self = next;
        Ok(())
    }

    /// Switches to another of the scene's masks.
    pub fn choose_mask(&mut self, name: Option<String>) -> Result<()> {
        let prepared = pipeline::prepare(self.scene.clone(), name.as_deref())?;
        self.ratio = ratio_texture(&prepared, &self.scene)?.map(Arc::new);
        self.prepared = prepared;
        self.mask_choice = name;
        self.overlay_cache = None;
        Ok(())
    }

    pub fn backdrop(&self, which: Backdrop) -> Arc<Texture> {
        match (which, &self.frame_with_object, &self.ratio) {
            (Backdrop::FrameWithObject, Some(f), _) => f.clone(),
            (Backdrop::Ratio, _, Some(r)) => r.clone(),
            _ => self.frame.clone(),
        }
    }

    /// The mask layers for the current light, and the frame rectangle the mask covers.
    pub fn overlay(&mut self, layers: &Layers) -> Option<(Arc<Texture>, [f32; 4])> {
        if !(layers.mask || layers.visible_shadow || layers.tp_fn_fp) {
            return None;
        }
        let key = (self.light.x.to_bits(), self.light.y.to_bits(), self.light.z.to_bits(), *layers);
        let texture = match &self.overlay_cache {
            Some((k, t)) if *k == key => t.clone(),
            _ => {
                let needs_shadow = layers.visible_shadow || layers.tp_fn_fp;
                let visible = needs_shadow.then(|| self.prepared.scorer.visible_shadow(self.light));
                let rgba = overlay_rgba(&self.prepared.mask.pixels, visible.as_deref(), layers);
                let t = Arc::new(Texture {
                    id: next_texture_id(),
                    width: self.prepared.mask.width,
                    height: self.prepared.mask.height,
                    rgba,
                });
                self.overlay_cache = Some((key, t.clone()));
                t
            }
        };
        let rect = match self.scene.inputs.mask_region {
            Some([x, y, w, h]) => [x as f32, y as f32, w as f32, h as f32],
            None => [0.0, 0.0, self.scene.camera.width as f32, self.scene.camera.height as f32],
        };
        Some((texture, rect))
    }
}

fn checked_light(v: DVec3) -> Result<DVec3> {
    if !(v.is_finite() && v.length() > 1e-12) {
        return Err(Error::input("annotation", "light", format!("{v} is not a direction")));
    }
    let v = v.normalize();
    if v.z <= 0.0 {
        return Err(Error::input("annotation", "light", "the light must be above the marker plane (elevation > 0°)"));
    }
    Ok(v)
}

/// Where the autosave of a scene file lives: a hidden file beside it.
pub fn autosave_path(scene: &Path) -> PathBuf {
    let name = scene.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "scene.toml".into());
    scene.with_file_name(format!(".{name}.autosave"))
}

/// The annotated light of an autosave newer than its scene file, if there is one.
fn read_autosave(scene: &Path) -> Option<DVec3> {
    let path = autosave_path(scene);
    let newer = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    if newer(&path)? < newer(scene)? {
        return None;
    }
    let text = std::fs::read_to_string(&path).ok()?;
    let autosaved = crate::pipeline::scene_from_toml_str(&text, scene).ok()?;
    autosaved.truth.filter(|t| t.kind == TruthKind::Egt).map(|t| t.light)
}

fn load_frame(path: &Path, field: &str, scene: &Scene) -> Result<Texture> {
    let img = crate::base::images::read_image(path, field)?.to_rgba8();
    let (w, h) = img.dimensions();
    if (w, h) != (scene.camera.width, scene.camera.height) {
        return Err(Error::input(
            path,
            field,
            format!("the image is {w} × {h} but camera.image_size is {} × {}", scene.camera.width, scene.camera.height),
        ));
    }
    Ok(Texture { id: next_texture_id(), width: w, height: h, rgba: img.into_raw() })
}

/// The photo mask's ratio image as a texture (ratio × 128, so 1 is mid-gray), when the mask is
/// the one from the photos. The extraction runs again for it (a fraction of a second, only
/// when the photo mask is chosen).
fn ratio_texture(prepared: &Prepared, scene: &Scene) -> Result<Option<Texture>> {
    if prepared.mask_name != crate::scene::PHOTO_MASK {
        return Ok(None);
    }
    let photo = pipeline::photo_mask(scene)?;
    let (w, h) = photo.binary.dimensions();
    let mut rgba = Vec::with_capacity(w as usize * h as usize * 4);
    for r in &photo.ratio {
        let g = (r * 128.0).round().clamp(0.0, 255.0) as u8;
        rgba.extend_from_slice(&[g, g, g, 255]);
    }
    Ok(Some(Texture { id: next_texture_id(), width: w, height: h, rgba }))
}

/// Without a frame the viewport shows the mask, dimmed, where it covers the frame.
fn mask_backdrop(prepared: &Prepared, scene: &Scene) -> Texture {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut rgba = vec![0u8; w as usize * h as usize * 4];
    let region = scene.inputs.mask_region.unwrap_or([0.0, 0.0, w as f64, h as f64]);
    let (mw, mh) = (prepared.mask.width as f64, prepared.mask.height as f64);
    for y in 0..h {
        for x in 0..w {
            let u = ((x as f64 + 0.5 - region[0]) / region[2] * mw).floor();
            let v = ((y as f64 + 0.5 - region[1]) / region[3] * mh).floor();
            let inside = u >= 0.0 && v >= 0.0 && u < mw && v < mh;
            let g = if inside && prepared.mask.get(u as u32, v as u32) {
                120
            } else if inside {
                60
            } else {
                35
            };
            let i = (y as usize * w as usize + x as usize) * 4;
            rgba[i..i + 4].copy_from_slice(&[g, g, g, 255]);
        }
    }
    Texture { id: next_texture_id(), width: w, height: h, rgba }
}

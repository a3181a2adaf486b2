//! The camera pose of every frame of a stream: the marker followed from the previous frame's
//! corners (`pose::detect::track`, a window around them), the whole frame searched only when
//! that fails (the first frame, after a loss, a marker that jumped), and the pose solved from
//! the corners as for a still frame (`pose::detected_pose`: the scene's marker orientation, the
//! edges' uncertainty).
//!
//! ARToolKit patterns have no tracking path: every frame is searched whole.

use glam::DVec2;
use image::RgbImage;

use crate::pose::detect::{self, Detected};
use crate::pose::refine::GrayF;
use crate::pose::{detected_pose, pattern, FoundMarker, PoseInputs, PoseReport};
use crate::scene::ParsedScene;
use crate::{Error, Result};

/// How a frame's pose was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseStatus {
    /// From the previous frame's corners.
    Tracked,
    /// By searching the whole frame.
    Detected,
    /// Not found: the marker is out of view, hidden or too blurred.
    Lost,
}

impl PoseStatus {
    pub fn name(self) -> &'static str {
        match self {
            PoseStatus::Tracked => "tracked",
            PoseStatus::Detected => "detected",
            PoseStatus::Lost => "lost",
        }
    }
}

/// What the tracker found in a frame.
#[derive(Debug, Clone)]
pub struct Located {
    pub status: PoseStatus,
    /// The pose, when found.
    pub pose: Option<PoseReport>,
    /// Why not, when lost (for the stream's messages).
    pub why: Option<String>,
}

/// Follows the scene's marker from frame to frame.
pub struct Tracker {
    /// The family searched: the scene's, else, after the first detection, the one found.
    family: Option<String>,
    /// The id followed: the scene's, else the first detection's (the largest marker).
    id: Option<u32>,
    pattern: Option<(pattern::Pattern, f64)>,
    /// The last frame's corners in the detector's order, while the marker is followed.
    previous: Option<[DVec2; 4]>,
}

impl Tracker {
    /// A tracker for the scene's marker (its pattern loaded now, so a missing `.patt` file is
    /// an error before the stream starts).
    pub fn new(scene: &ParsedScene) -> Result<Tracker> {
        let pattern = match &scene.marker.pattern {
            Some(spec) => Some((
                pattern::Pattern::named(&spec.name, &scene.dir)
                    .map_err(|m| Error::input(&scene.path, "marker.pattern", m))?,
                spec.ratio,
            )),
            None => None,
        };
        Ok(Tracker { family: scene.marker.family.clone(), id: scene.marker.id, pattern, previous: None })
    }

    /// Forgets the last corners: the next frame is searched whole.
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// The marker in `frame` (with its gray and linear-light versions) and the camera pose it
    /// gives. Errors are only for what no frame can fix (a scene whose family is unknown).
    pub fn locate(
        &mut self,
        scene: &ParsedScene,
        frame: &RgbImage,
        gray: &image::GrayImage,
        linear: &GrayF,
        frame_name: &str,
    ) -> Result<Located> {
        let lost = |why: String| Located { status: PoseStatus::Lost, pose: None, why: Some(why) };
        let (found, status, chosen_by, markers_found) = match self.find(scene, frame, gray, linear)? {
            Ok(found) => found,
            Err(why) => {
                self.previous = None;
                return Ok(lost(why));
            }
        };
        let inputs = PoseInputs {
            scene_file: &scene.path,
            scene_dir: &scene.dir,
            k: scene.k,
            intrinsics: scene.intrinsics,
            transfer: scene.transfer,
            width: scene.width,
            height: scene.height,
            distortion: scene.distortion.as_ref(),
            marker: &scene.marker,
            frame: None,
            frame_field: "--source",
        };
        match detected_pose(&inputs, &found, chosen_by, markers_found, frame_name) {
            Ok(report) => {
                self.previous = Some(found.corners());
                if self.pattern.is_none() {
                    self.family.get_or_insert_with(|| found.family.clone());
                    self.id.get_or_insert(found.id);
                }
                Ok(Located { status, pose: Some(report), why: None })
            }
            Err(e) => {
                // A marker cut by the frame's edge or too oblique to solve: no pose this frame.
                self.previous = None;
                Ok(lost(match e {
                    Error::Input { message, .. } => message,
                    other => other.to_string(),
                }))
            }
        }
    }

    /// The marker: tracked, else detected. The inner error says why it was not found.
    #[allow(clippy::type_complexity)]
    fn find(
        &mut self,
        scene: &ParsedScene,
        frame: &RgbImage,
        gray: &image::GrayImage,
        linear: &GrayF,
    ) -> Result<std::result::Result<(Detected, PoseStatus, String, Vec<FoundMarker>), String>> {
        let field_error = |m: String| Error::input(&scene.path, "marker.family", m);
        if let Some((pattern, ratio)) = &self.pattern {
            let found = pattern::detect_pattern(frame, gray, linear, pattern, *ratio).map_err(field_error)?;
            let listed = found.iter().map(found_marker).collect();
            return Ok(match found.into_iter().max_by(|a, b| a.area_px.total_cmp(&b.area_px)) {
                Some(best) => Ok((best, PoseStatus::Detected, "pattern".into(), listed)),
                None => Err(format!("no {} pattern marker found", pattern.name)),
            });
        }
        if let (Some(family), Some(id), Some(previous)) = (&self.family, self.id, &self.previous) {
            if let Some(found) = detect::track(gray, linear, family, id, previous).map_err(field_error)? {
                let listed = vec![found_marker(&found)];
                return Ok(Ok((found, PoseStatus::Tracked, "tracked".into(), listed)));
            }
        }
        let families: Vec<&str> = match &self.family {
            Some(f) => vec![f.as_str()],
            None => detect::DEFAULT_FAMILIES.to_vec(),
        };
        let found = detect::detect(gray, linear, &families).map_err(field_error)?;
        let listed: Vec<FoundMarker> = found.iter().map(found_marker).collect();
        let chosen = match self.id {
            Some(id) => found.into_iter().filter(|m| m.id == id).max_by(|a, b| a.area_px.total_cmp(&b.area_px)),
            None => found.into_iter().max_by(|a, b| a.area_px.total_cmp(&b.area_px)),
        };
        Ok(match chosen {
            Some(m) => Ok((m, PoseStatus::Detected, "detected".into(), listed)),
            None => Err(match (self.id, listed.is_empty()) {
                (_, true) => "no marker found".to_string(),
                (Some(id), false) => format!("no marker with id {id} ({} others found)", listed.len()),
                (None, false) => "no marker found".to_string(),
            }),
        })
    }
}

fn found_marker(m: &Detected) -> FoundMarker {
    FoundMarker { family: m.family.clone(), id: m.id, area_px: m.area_px }
}

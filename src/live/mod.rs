//! Stage 6: the light of a stream (`umbra live`, the app's File → Open video / Open camera).
//! A stage of its own above `pipeline`, which it drives frame by frame:
//!
//! - `source`: the frames (a camera, a video file, a folder or glob of images);
//! - `tracker`: each frame's camera pose, the marker followed from the last frame's corners;
//! - the shadow evidence: the frame's own shadow (the single-photo route, climbing from the
//!   predicted light instead of searching the sky) or a mask per frame (`--masks DIR`);
//! - the search: umbra's method warm-started at the predicted light (the global stage only for
//!   the first frame, after a loss, or when the frame disagrees with the prediction), with its
//!   calibrated 90 % bound;
//! - `filter`: the light's track, weighing each frame by its bound.
//!
//! [`LiveEstimator::process`] turns one frame into one [`FrameLine`] (the JSON line of
//! `--json-lines`, docs/formats.md); [`run_stream`] reads a source on a thread of its own and
//! feeds the estimator, dropping frames to keep up when asked (`--realtime`).

pub mod filter;
pub mod record;
pub mod source;
pub mod tracker;

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use glam::DVec3;
use serde::Serialize;

use crate::base::images::LinearImage;
use crate::pipeline::{self, PrepareOptions, Prepared};
use crate::pose::refine::GrayF;
use crate::scene::{ParsedScene, Scene};
use crate::search::{Estimate, Method, SearchParams, UmbraOptions};
use crate::{Error, Result};
pub use filter::{FilterOptions, Filtered, LightFilter, Measurement};
pub use source::{Frame, FrameSource, SourceSpec};
pub use tracker::{PoseStatus, Tracker};

/// The local optimizer's first step from the predicted light, degrees: a frame's light is
/// within a degree or two of the last one's unless it changed.
pub const WARM_STEP_DEG: f64 = 0.5;

/// A warm-started frame whose answer lies this far from the prediction, degrees, disagrees
/// with it and is searched again from scratch (as is one whose shadow the single route does
/// not find near the prediction). Half the evidence's reach (`EVIDENCE_REACH_DEG`).
pub const DISAGREEMENT_DEG: f64 = 3.0;

/// How `umbra live` runs.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// Per-frame masks (`--masks DIR`): `DIR/STEM.png` for the image file `STEM.*`, or
    /// `DIR/NNNNNN.png` (the frame's index, six digits) for a video or a camera.
    pub masks: Option<PathBuf>,
    /// Drop frames to keep up with the source's clock (a camera always runs on its own).
    pub realtime: bool,
    /// Play a file no faster than its timestamps, without dropping (the app's live view); a
    /// file is paced with `realtime` too.
    pub paced: bool,
    /// Stop after this many frames read.
    pub max_frames: Option<u64>,
    /// An image sequence's frame rate, for its timestamps.
    pub fps: f64,
    pub filter: FilterOptions,
    /// Pause and single steps (the app's live view): None reads the source straight through.
    pub playback: Option<Playback>,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            masks: None,
            realtime: false,
            paced: false,
            max_frames: None,
            fps: 30.0,
            filter: FilterOptions::default(),
            playback: None,
        }
    }
}

/// Pausing a stream from another thread. While `paused` is set the source is not read (a video
/// stops where it is, and its clock with it); each unit of `steps` lets one frame through.
#[derive(Debug, Clone, Default)]
pub struct Playback {
    pub paused: Arc<AtomicBool>,
    pub steps: Arc<std::sync::atomic::AtomicU64>,
}

impl Playback {
    /// Waits while paused and no step is granted; true when a step let this frame through,
    /// false when playing (or stopped).
    fn wait(&self, stop: &AtomicBool) -> bool {
        loop {
            if stop.load(Ordering::Relaxed) || !self.paused.load(Ordering::Relaxed) {
                return false;
            }
            let granted = self.steps.fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1)).is_ok();
            if granted {
                return true;
            }
            std::thread::sleep(Duration::from_millis(15));
        }
    }
}

/// One frame's line of `--json-lines` (docs/formats.md). Lights are in the marker frame, toward
/// the light.
#[derive(Debug, Clone, Serialize)]
pub struct FrameLine {
    pub frame: u64,
    pub time_s: f64,
    /// "tracked", "detected", "lost", or "refused" (a frame of another size than the camera's).
    pub status: &'static str,
    pub pose: Option<PoseLine>,
    /// This frame's estimate and its calibrated 90 % bound.
    pub light: Option<[f64; 3]>,
    pub radius90_deg: Option<f64>,
    /// The estimate's IoU against the frame's shadow evidence.
    pub iou: Option<f64>,
    /// "warm" (from the predicted light) or "global" (the whole sky).
    pub search: Option<&'static str>,
    /// The track after this frame (None before the first estimate).
    pub filtered: Option<FilteredLine>,
    /// From the decoded frame to the filtered light, milliseconds.
    pub latency_ms: f64,
    pub stages_ms: StageTimes,
    /// Frames dropped before this one to keep up (`--realtime`), in all.
    pub dropped: u64,
    /// Why this frame has no estimate (the marker not found, no shadow seen, …).
    pub error: Option<String>,
    /// The frame's shadow relative to the lit ground around it, linear light, as the single
    /// route measured it (None with `--masks`): how dark the composite draws its shadow.
    pub umbra_ratio: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PoseLine {
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
    /// "tracked" or "detected".
    pub source: &'static str,
    pub reprojection_error_px: f64,
    /// The rotation's standard deviation from the corners' edge fit, degrees (None when the
    /// pose was given or no σ could be had).
    pub rotation_sigma_deg: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct FilteredLine {
    pub light: [f64; 3],
    pub radius90_deg: f64,
    /// The light changed at this frame: the track restarted.
    pub changed: bool,
    /// This frame's estimate was held back (an outlier, or a change not yet confirmed).
    pub rejected: bool,
}

impl From<Filtered> for FilteredLine {
    fn from(f: Filtered) -> FilteredLine {
        FilteredLine {
            light: f.light.to_array(),
            radius90_deg: f.radius90_deg,
            changed: f.changed,
            rejected: f.rejected,
        }
    }
}

/// Where a frame's time went, milliseconds (`umbra bench --live` reports the same stages).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct StageTimes {
    /// Reading and decoding the frame (before the latency starts).
    pub decode: f64,
    pub pose: f64,
    /// The shadow mask: the frame's own shadow or the frame's mask file, and its preparation.
    pub evidence: f64,
    pub search: f64,
    pub filter: f64,
}

/// The light of a stream, frame by frame.
pub struct LiveEstimator {
    scene: ParsedScene,
    tracker: Tracker,
    filter: LightFilter,
    masks: Option<PathBuf>,
    umbra: UmbraOptions,
    /// The last frame processed (dropped frames count in the filter's step).
    last_frame: Option<u64>,
    /// The next frame searches the whole sky (the start, after a loss).
    need_global: bool,
    /// The last frame's own estimate when the filter held it back: after a change the frames
    /// agree with it, not with the track, until the change is confirmed.
    last_held: Option<DVec3>,
    /// The last frame's posed camera (None when its marker was lost), for the composite.
    camera: Option<crate::scene::camera::Camera>,
    /// The umbra ratio over the recent frames (a running mean), for the composite.
    shadow_ratio: Option<f64>,
}

/// Weight of a new frame in the composite's running umbra ratio: about ten frames' memory, so
/// the drawn shadow's darkness does not flicker with each frame's measurement.
const RATIO_WEIGHT: f64 = 0.1;

impl LiveEstimator {
    /// An estimator for the scene's camera, marker and object; its frame and mask, if any, are
    /// not used. A scene whose R and t are given keeps them for every frame (a fixed camera).
    pub fn new(scene: ParsedScene, options: &LiveOptions) -> Result<LiveEstimator> {
        crate::search::check_section(&scene.search, &scene.path)?;
        if !scene.mesh.object_points().iter().any(|p| p.z > 0.0) {
            return Err(Error::input(
                &scene.path,
                "object",
                "the object has no point above the marker plane: it casts no shadow",
            ));
        }
        if let Some(dir) = &options.masks {
            if !dir.is_dir() {
                return Err(Error::input(dir, "--masks", "is not a folder"));
            }
        }
        Ok(LiveEstimator {
            tracker: Tracker::new(&scene)?,
            scene,
            filter: LightFilter::new(options.filter),
            masks: options.masks.clone(),
            // The plateau's two caps of 16,384 directions are most of a still frame's search;
            // the filter averages frames, which does more for a steady light than centring
            // each frame on its plateau.
            umbra: UmbraOptions { plateau: false, ..UmbraOptions::default() },
            last_frame: None,
            need_global: true,
            last_held: None,
            camera: None,
            shadow_ratio: None,
        })
    }

    /// The track so far.
    pub fn filtered(&self) -> Option<Filtered> {
        self.filter.current()
    }

    /// The scene's object drawn into the last frame processed (`frame`) with the filtered
    /// light, its shadow as dark as the frame's measured umbra ratio (`render::composite`). The
    /// frame as it is while there is no light yet or its marker was not found.
    pub fn composite(&self, frame: &Frame) -> image::RgbImage {
        match (&self.camera, self.filter.current()) {
            (Some(camera), Some(track)) => crate::render::composite::composite_lit(
                camera,
                &self.scene.mesh,
                track.light,
                self.shadow_ratio.unwrap_or(crate::render::composite::DEFAULT_SHADOW_RATIO),
                self.scene.transfer,
                &frame.image,
            ),
            _ => frame.image.clone(),
        }
    }

    /// The scene the estimator was made for.
    pub fn scene(&self) -> &ParsedScene {
        &self.scene
    }

    /// One frame: its pose, its light and the track after it. Never fails: what went wrong
    /// with this frame is in the line's `status` and `error`.
    pub fn process(&mut self, frame: &Frame, decode_ms: f64, dropped: u64, cancel: &AtomicBool) -> FrameLine {
        let started = Instant::now();
        let mut times = StageTimes { decode: decode_ms, ..StageTimes::default() };
        let frames = self.last_frame.map_or(1.0, |last| frame.index.saturating_sub(last).max(1) as f64);
        let mut line = FrameLine {
            frame: frame.index,
            time_s: frame.time_s,
            status: "lost",
            pose: None,
            light: None,
            radius90_deg: None,
            iou: None,
            search: None,
            filtered: None,
            latency_ms: 0.0,
            stages_ms: times,
            dropped,
            error: None,
            umbra_ratio: None,
        };
        let (w, h) = frame.image.dimensions();
        if (w, h) != (self.scene.width, self.scene.height) {
            line.status = "refused";
            line.error = Some(format!(
                "the frame is {w} × {h} pixels but the scene's camera.image_size is {} × {}",
                self.scene.width, self.scene.height
            ));
            line.filtered = self.filter.current().map(Into::into);
            line.latency_ms = ms(started);
            return line;
        }
        self.last_frame = Some(frame.index);
        let frame_name = frame_label(frame);
        let linear = LinearImage::from_rgb(&frame.image, self.scene.transfer);

        // The pose.
        let pose_started = Instant::now();
        let located = self.pose(frame, &linear, &frame_name);
        times.pose = ms(pose_started);
        self.camera = located.as_ref().ok().map(|(scene, _)| scene.camera);
        let scene = match located {
            Ok((scene, status)) => {
                line.status = status.name();
                line.pose = scene.pose.as_ref().map(|p| PoseLine {
                    r: p.r,
                    t: p.t,
                    source: status.name(),
                    reprojection_error_px: p.reprojection_error_px,
                    rotation_sigma_deg: p.rotation_sigma_deg,
                });
                if line.pose.is_none() {
                    line.pose = Some(PoseLine {
                        r: crate::base::mat3_rows(scene.camera.r),
                        t: scene.camera.t.to_array(),
                        source: "scene",
                        reprojection_error_px: 0.0,
                        rotation_sigma_deg: None,
                    });
                }
                Some(scene)
            }
            Err(why) => {
                line.error = Some(why);
                None
            }
        };

        // The light, from the predicted one when there is a track to predict from.
        let mut measured = None;
        if let Some(scene) = scene {
            let seeds: Vec<DVec3> = if self.need_global {
                Vec::new()
            } else {
                self.filter.predict_light(frames).into_iter().chain(self.last_held).collect()
            };
            match self.estimate(scene, frame, &linear, &frame_name, &seeds, cancel, &mut times) {
                Ok((estimate, search, ratio)) => {
                    line.umbra_ratio = ratio;
                    if let Some(r) = ratio.filter(|r| r.is_finite() && *r > 0.0) {
                        self.shadow_ratio = Some(self.shadow_ratio.map_or(r, |m| m + RATIO_WEIGHT * (r - m)));
                    }
                    let light = estimate.result.light;
                    let iou = estimate.result.counts.iou();
                    let r90 = estimate.uncertainty.as_ref().and_then(|u| u.radius90_deg);
                    line.light = Some(light.to_array());
                    line.radius90_deg = r90;
                    line.iou = Some(iou);
                    line.search = Some(search);
                    self.need_global = false;
                    let pose_sigma_deg = line.pose.as_ref().and_then(|p| p.rotation_sigma_deg).unwrap_or(0.0);
                    measured = r90.map(|r| Measurement { light, radius90_deg: r, pose_sigma_deg });
                }
                Err(e) => {
                    line.error = Some(message_of(e));
                    self.need_global = true;
                }
            }
        } else {
            self.need_global = true;
        }

        let filter_started = Instant::now();
        line.filtered = self.filter.step(frames, measured).map(Into::into);
        self.last_held = match (&line.filtered, measured) {
            (Some(f), Some(m)) if f.rejected => Some(m.light),
            _ => None,
        };
        times.filter = ms(filter_started);
        line.stages_ms = times;
        line.latency_ms = ms(started);
        line
    }

    /// The scene posed for this frame: the tracked marker's pose, or the scene's own R and t.
    fn pose(
        &mut self,
        frame: &Frame,
        linear: &LinearImage,
        frame_name: &str,
    ) -> std::result::Result<(Scene, PoseStatus), String> {
        if let Some((r, t)) = self.scene.given_pose {
            let scene = self.scene.clone().with_pose(r, t, None, "camera.t").map_err(message_of)?;
            return Ok((scene, PoseStatus::Detected));
        }
        let gray = image::imageops::grayscale(&frame.image);
        let linear = GrayF::from_linear(linear);
        let located = self.tracker.locate(&self.scene, &frame.image, &gray, &linear, frame_name).map_err(message_of)?;
        let Some(report) = located.pose else {
            return Err(located.why.unwrap_or_else(|| "marker not found".into()));
        };
        let (r, t) = (report.rotation(), report.translation());
        let scene = self.scene.clone().with_pose(r, t, Some(report), "--source").map_err(message_of)?;
        Ok((scene, located.status))
    }

    /// This frame's light: warm from the first of `seeds` that the frame agrees with (the
    /// predicted light, then the last frame's held-back estimate), and from scratch when there
    /// is no seed or the frame agrees with none.
    #[allow(clippy::too_many_arguments)]
    fn estimate(
        &mut self,
        scene: Scene,
        frame: &Frame,
        linear: &LinearImage,
        frame_name: &str,
        seeds: &[DVec3],
        cancel: &AtomicBool,
        times: &mut StageTimes,
    ) -> Result<(Estimate, &'static str, Option<f64>)> {
        for &seed in seeds {
            let evidence_started = Instant::now();
            let (prepared, left_seed) = self.evidence(scene.clone(), frame, linear, frame_name, Some(seed))?;
            times.evidence += ms(evidence_started);
            // The single route found no shadow near the seed: the next seed, or the whole
            // frame and sky (the seeded evidence is cut to the seed's neighbourhood).
            if left_seed {
                continue;
            }
            let search_started = Instant::now();
            let estimate = pipeline::run_warm(&prepared, &self.umbra, seed, WARM_STEP_DEG.to_radians(), cancel)?;
            times.search += ms(search_started);
            // The local optimum stayed near the seed: the frame agrees with it. (The IoU itself
            // is no test: it changes with the view, and a wrong light's mask, cut around its
            // own outline, can score as well as the true one's.)
            let moved = crate::base::angle_between(estimate.result.light, seed).to_degrees();
            if moved <= DISAGREEMENT_DEG {
                return Ok((estimate, "warm", umbra_ratio(&prepared)));
            }
        }
        let evidence_started = Instant::now();
        let (prepared, _) = self.evidence(scene, frame, linear, frame_name, None)?;
        times.evidence += ms(evidence_started);
        let search_started = Instant::now();
        let estimate = self.global(&prepared, cancel)?;
        times.search += ms(search_started);
        Ok((estimate, "global", umbra_ratio(&prepared)))
    }

    fn global(&self, prepared: &Prepared, cancel: &AtomicBool) -> Result<Estimate> {
        pipeline::run_with(
            prepared,
            prepared.search_scorer(),
            Method::Umbra,
            &SearchParams::default(),
            &self.umbra,
            cancel,
            &mut |_| {},
        )
    }

    /// The frame's shadow mask, prepared for the search, and whether finding it searched the
    /// whole sky.
    fn evidence(
        &self,
        scene_in: Scene,
        frame: &Frame,
        linear: &LinearImage,
        frame_name: &str,
        seed: Option<DVec3>,
    ) -> Result<(Prepared, bool)> {
        let started = Instant::now();
        if let Some(dir) = &self.masks {
            let stem = frame.stem.clone().unwrap_or_else(|| format!("{:06}", frame.index));
            let path = dir.join(format!("{stem}.png"));
            if !path.exists() {
                return Err(Error::input(&path, "--masks", format!("no mask for frame {} ({stem}.png)", frame.index)));
            }
            let gray = crate::mask::load_gray(&path, "--masks")?;
            let label = path.display().to_string();
            return Ok((
                pipeline::prepare_from_gray(scene_in, &label, gray, &PrepareOptions::default())?,
                seed.is_none(),
            ));
        }
        let name = Path::new(frame_name);
        // From a seed, only the part of the frame the object and its shadow can reach near it
        // is read: a fraction of the pixels for the same answer.
        let (scene, cropped);
        let linear = match seed.and_then(|s| evidence_region(&scene_in, s)) {
            Some(region) => {
                cropped = crop_linear(linear, region);
                let [x0, y0, x1, y1] = region;
                let mut s = scene_in;
                s.camera = s.camera.cropped(
                    [f64::from(x0), f64::from(y0), f64::from(x1 - x0), f64::from(y1 - y0)],
                    (x1 - x0, y1 - y0),
                );
                scene = s;
                &cropped
            }
            None => {
                scene = scene_in;
                linear
            }
        };
        let (mask, found) = pipeline::photo_mask_of_images(&scene, linear, name, "--source", None, seed)?;
        let global = found.is_none_or(|f| f.global);
        let prepared =
            pipeline::prepare_photo_mask(scene, "photo".into(), name.to_path_buf(), "--source".into(), mask, started)?;
        Ok((prepared, global))
    }
}

/// How far from the seed the warm start's evidence reaches, degrees: the object's shadow for
/// any light this close to the seed lies in the region read.
pub const EVIDENCE_REACH_DEG: f64 = 6.0;

/// Pixels around the shadow's reach that the single route's levels and bands need.
const EVIDENCE_MARGIN_PX: f64 = 32.0;

/// The frame's pixels [x0, x1) × [y0, y1) that the object and its shadow can cover for lights
/// within `EVIDENCE_REACH_DEG` of `seed`, with a margin; None when the whole frame is needed
/// (lens distortion, a shadow point behind the camera, a region as large as the frame).
fn evidence_region(scene: &Scene, seed: DVec3) -> Option<[u32; 4]> {
    if scene.distortion.is_some() || !(seed.is_finite() && seed.z > 0.0) {
        return None;
    }
    let seed = seed.normalize();
    let (u, v) = seed.any_orthonormal_pair();
    let reach = EVIDENCE_REACH_DEG.to_radians();
    let mut lights = vec![seed];
    for k in 0..8 {
        let a = std::f64::consts::TAU * k as f64 / 8.0;
        let l = (seed * reach.cos() + (u * a.cos() + v * a.sin()) * reach.sin()).normalize();
        lights.push(if l.z > 0.02 { l } else { DVec3::new(l.x, l.y, 0.02).normalize() });
    }
    let camera = &scene.camera;
    let mut points = Vec::new();
    for p in &scene.mesh.vertices {
        points.push(camera.project(*p)?);
        for l in &lights {
            let on_plane = DVec3::new(p.x - p.z / l.z * l.x, p.y - p.z / l.z * l.y, 0.0);
            points.push(camera.project(on_plane)?);
        }
    }
    let (w, h) = (f64::from(camera.width), f64::from(camera.height));
    let lo = points.iter().fold(glam::DVec2::splat(f64::INFINITY), |m, p| m.min(*p)) - EVIDENCE_MARGIN_PX;
    let hi = points.iter().fold(glam::DVec2::splat(f64::NEG_INFINITY), |m, p| m.max(*p)) + EVIDENCE_MARGIN_PX;
    let (x0, y0) = (lo.x.floor().clamp(0.0, w) as u32, lo.y.floor().clamp(0.0, h) as u32);
    let (x1, y1) = (hi.x.ceil().clamp(0.0, w) as u32, hi.y.ceil().clamp(0.0, h) as u32);
    let area = f64::from(x1.saturating_sub(x0)) * f64::from(y1.saturating_sub(y0));
    (x1 >= x0 + 16 && y1 >= y0 + 16 && area < 0.8 * w * h).then_some([x0, y0, x1, y1])
}

/// The pixels [x0, x1) × [y0, y1) of `image`.
fn crop_linear(image: &LinearImage, [x0, y0, x1, y1]: [u32; 4]) -> LinearImage {
    let w = image.width as usize;
    let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    for row in image.pixels.chunks_exact(w).take(y1 as usize).skip(y0 as usize) {
        pixels.extend_from_slice(&row[x0 as usize..x1 as usize]);
    }
    LinearImage { width: x1 - x0, height: y1 - y0, pixels }
}

/// The umbra ratio the single route measured for a frame's mask (None for a mask file).
fn umbra_ratio(prepared: &Prepared) -> Option<f64> {
    prepared.selection_thesis.photo.as_ref().map(|r| r.umbra_ratio)
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1000.0
}

fn message_of(e: Error) -> String {
    match e {
        Error::Input { message, .. } => message,
        other => other.to_string(),
    }
}

/// A frame as messages name it: its file's stem, else its index.
fn frame_label(frame: &Frame) -> String {
    frame.stem.clone().unwrap_or_else(|| format!("frame {}", frame.index))
}

/// How a stream ended.
#[derive(Debug, Default)]
pub struct StreamSummary {
    /// Frames read from the source, processed, and dropped to keep up.
    pub read: u64,
    pub processed: u64,
    pub dropped: u64,
    /// The source's error that ended it early (a truncated video, a camera unplugged).
    pub source_error: Option<Error>,
    pub cancelled: bool,
}

/// Frames between the reader and the estimator.
struct Queue {
    frames: VecDeque<(Frame, f64)>,
    /// The reader is done (the source ended, failed, or was told to stop).
    finished: bool,
    error: Option<Error>,
    dropped: u64,
    read: u64,
}

/// Reads `spec` on a thread of its own and gives each frame to `estimator`, then `each` with
/// the line, the frame and the estimator after it (for its composite), until the source ends, `max_frames` are read, or `cancel` is set.
/// Without `realtime` every frame is processed (the reader waits); with it, a frame that
/// arrives while the last one is still waiting replaces it and counts as dropped.
pub fn run_stream(
    estimator: &mut LiveEstimator,
    spec: &SourceSpec,
    options: &LiveOptions,
    cancel: &AtomicBool,
    each: &mut dyn FnMut(&FrameLine, &Frame, &LiveEstimator),
) -> Result<StreamSummary> {
    let mut source = source::open(spec, options.fps)?;
    let shared = Arc::new((
        Mutex::new(Queue { frames: VecDeque::new(), finished: false, error: None, dropped: 0, read: 0 }),
        Condvar::new(),
    ));
    let stop = Arc::new(AtomicBool::new(false));
    let (realtime, paced) = (options.realtime, (options.realtime || options.paced) && !spec.is_live());
    let max_frames = options.max_frames;
    let playback = options.playback.clone();
    let reader = {
        let (shared, stop) = (Arc::clone(&shared), Arc::clone(&stop));
        std::thread::spawn(move || {
            let (lock, ready) = &*shared;
            let clock = Instant::now();
            // Time spent paused, which a paced file's frames come due that much later by.
            let mut paused_for = Duration::ZERO;
            loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let (wait_started, mut stepped) = (Instant::now(), false);
                if let Some(p) = &playback {
                    stepped = p.wait(&stop);
                    paused_for += wait_started.elapsed();
                }
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let decode_started = Instant::now();
                let next = source.next_frame();
                let decode_ms = ms(decode_started);
                let mut q = lock.lock().unwrap_or_else(|p| p.into_inner());
                match next {
                    Ok(Some(frame)) => {
                        let due = Duration::from_secs_f64(frame.time_s.max(0.0)) + paused_for;
                        if stepped {
                            // A stepped frame is due now, and the clock goes on from it.
                            paused_for += clock.elapsed().saturating_sub(due);
                        } else if paced {
                            // A file played at its own speed: the frame is due at its timestamp.
                            drop(q);
                            if let Some(wait) = due.checked_sub(clock.elapsed()) {
                                std::thread::sleep(wait);
                            }
                            q = lock.lock().unwrap_or_else(|p| p.into_inner());
                        }
                        q.read += 1;
                        if realtime {
                            if q.frames.pop_front().is_some() {
                                q.dropped += 1;
                            }
                        } else {
                            while q.frames.len() >= 2 && !stop.load(Ordering::Relaxed) {
                                q = ready
                                    .wait_timeout(q, Duration::from_millis(50))
                                    .unwrap_or_else(|p| p.into_inner())
                                    .0;
                            }
                        }
                        q.frames.push_back((frame, decode_ms));
                        let enough = max_frames.is_some_and(|m| q.read >= m);
                        ready.notify_all();
                        if enough {
                            q.finished = true;
                            break;
                        }
                    }
                    Ok(None) => {
                        q.finished = true;
                        ready.notify_all();
                        break;
                    }
                    Err(e) => {
                        q.error = Some(e);
                        q.finished = true;
                        ready.notify_all();
                        break;
                    }
                }
            }
            let mut q = lock.lock().unwrap_or_else(|p| p.into_inner());
            q.finished = true;
            ready.notify_all();
        })
    };
    let mut summary = StreamSummary::default();
    let (lock, ready) = &*shared;
    loop {
        if cancel.load(Ordering::Relaxed) {
            summary.cancelled = true;
            break;
        }
        let next = {
            let mut q = lock.lock().unwrap_or_else(|p| p.into_inner());
            loop {
                if let Some(item) = q.frames.pop_front() {
                    ready.notify_all();
                    break Some((item, q.dropped));
                }
                if q.finished || cancel.load(Ordering::Relaxed) {
                    break None;
                }
                q = ready.wait_timeout(q, Duration::from_millis(50)).unwrap_or_else(|p| p.into_inner()).0;
            }
        };
        let Some(((frame, decode_ms), dropped)) = next else { break };
        let line = estimator.process(&frame, decode_ms, dropped, cancel);
        summary.processed += 1;
        each(&line, &frame, estimator);
    }
    stop.store(true, Ordering::Relaxed);
    ready.notify_all();
    let _ = reader.join();
    let mut q = lock.lock().unwrap_or_else(|p| p.into_inner());
    summary.read = q.read;
    summary.dropped = q.dropped;
    summary.source_error = q.error.take();
    summary.cancelled |= cancel.load(Ordering::Relaxed);
    Ok(summary)
}

//! Sequences to test a stream with (`umbra synth --sequence`): a camera path around a tag36h11
//! marker with a box standing beside it, a light path, and the nuisances of a real camera, with
//! the truth per frame.
//!
//! - camera paths: `orbit` (100° round the marker at a steady height), `walk-in` (60° while
//!   coming from 1.4 × to 0.8 × the distance), `static`; `--shake` adds a
//!   hand's tremor (a smooth random rotation of a few tenths of a degree and a few millimetres
//!   per frame), `--blur` motion blur (each frame the mean of three renders along the path);
//! - light paths: `steady`, `drift` (the azimuth turning `DRIFT_DEG_PER_FRAME`), `sudden` (one
//!   jump of [`SUDDEN_JUMP_DEG`] in azimuth and 10° in elevation halfway through);
//! - the sun a disk of 0.5° (a penumbra), a textured ground, shot noise, sRGB, JPEG frames
//!   optionally.
//!
//! Written: `scene.toml` (camera K and size, marker, object; no pose: it is tracked),
//! `frames/NNNNNN.png` (or `.jpg`), `truth.jsonl` (per frame: the light, R, t, the marker's
//! corners, whether the light jumped there), and `video.mp4` when asked and ffmpeg is there.
//! Everything is drawn from `seed`, so a sequence is reproducible.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec2, DVec3};
use serde::Serialize;

use super::draw::from_azimuth_elevation;
use super::ground::Ground;
use super::marker::{self, TagPattern};
use crate::base::{write_atomic, SplitMix64};
use crate::render::{render_linear, FrameStyle, LinearFrame, Scenery};
use crate::scene::camera::Camera;
use crate::{Error, Result};

/// The marker's side and the box's (scene units: metres).
pub const MARKER_SIZE_M: f64 = 0.15;
pub const BOX_SIZE_M: [f64; 3] = [0.08, 0.08, 0.12];
/// The box's base centre, beside the marker, at azimuth 215° from it: the lights (azimuth 35°
/// and 60°) cast its shadow away from the marker. The camera paths keep away from 215° (the
/// box would hide the marker) and from the light's side (the box would hide its shadow).
pub const BOX_POSITION_M: [f64; 2] = [-0.14, -0.10];
/// The sun's angular diameter, degrees.
pub const SUN_DIAMETER_DEG: f64 = 0.5;
/// `drift`: the light's azimuth turns this much a frame.
pub const DRIFT_DEG_PER_FRAME: f64 = 0.05;
/// `sudden`: the jump in azimuth, degrees (and 10° in elevation).
pub const SUDDEN_JUMP_DEG: f64 = 25.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraPath {
    Orbit,
    WalkIn,
    Static,
}

impl CameraPath {
    pub fn parse(name: &str) -> Option<CameraPath> {
        match name {
            "orbit" => Some(CameraPath::Orbit),
            "walk-in" => Some(CameraPath::WalkIn),
            "static" => Some(CameraPath::Static),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LightPath {
    Steady,
    Drift,
    Sudden,
}

impl LightPath {
    pub fn parse(name: &str) -> Option<LightPath> {
        match name {
            "steady" => Some(LightPath::Steady),
            "drift" => Some(LightPath::Drift),
            "sudden" => Some(LightPath::Sudden),
            _ => None,
        }
    }
}

/// What to render.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SequenceOptions {
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    pub fps: f64,
    pub camera: CameraPath,
    pub light: LightPath,
    pub shake: bool,
    pub blur: bool,
    /// JPEG frames at this quality instead of PNG.
    pub jpeg_quality: Option<u8>,
    /// Also encode `video.mp4` (H.264, needs ffmpeg).
    pub video: bool,
    pub seed: u64,
}

impl Default for SequenceOptions {
    fn default() -> Self {
        SequenceOptions {
            frames: 60,
            width: 640,
            height: 480,
            fps: 30.0,
            camera: CameraPath::Orbit,
            light: LightPath::Steady,
            shake: true,
            blur: false,
            jpeg_quality: None,
            video: false,
            seed: 1,
        }
    }
}

/// One frame's truth (`truth.jsonl`).
#[derive(Debug, Clone, Serialize)]
pub struct FrameTruth {
    pub frame: usize,
    pub time_s: f64,
    pub file: String,
    pub light: [f64; 3],
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
    /// The marker's corners, marker-frame order, umbra's pixel convention.
    pub corners: [[f64; 2]; 4],
    /// The light jumped at this frame (`sudden`).
    pub changed: bool,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct WrittenSequence {
    pub scene: PathBuf,
    pub frames: Vec<PathBuf>,
    pub truth: Vec<FrameTruth>,
    pub video: Option<PathBuf>,
}

/// The light of frame `k`.
pub fn light_at(options: &SequenceOptions, k: usize) -> (DVec3, bool) {
    let (az, el) = (35.0, 45.0);
    match options.light {
        LightPath::Steady => (from_azimuth_elevation(az, el), false),
        LightPath::Drift => (from_azimuth_elevation(az + DRIFT_DEG_PER_FRAME * k as f64, el), false),
        LightPath::Sudden => {
            let half = options.frames / 2;
            if k < half {
                (from_azimuth_elevation(az, el), false)
            } else {
                (from_azimuth_elevation(az + SUDDEN_JUMP_DEG, el + 10.0), k == half)
            }
        }
    }
}

/// The camera at time `u` in frames (fractional for motion blur's sub-frames).
fn camera_at(options: &SequenceOptions, u: f64, shake: &Shake) -> Camera {
    let n = options.frames.max(2) as f64 - 1.0;
    let s = (u / n).clamp(0.0, 1.0);
    let target = DVec3::new(BOX_POSITION_M[0] * 0.5, BOX_POSITION_M[1] * 0.5, 0.0);
    // Azimuths of the camera round the target, degrees: −110° to −10° keeps it 100° or more
    // from the box's side (215°) and 45° or more from the light's (35° to 60°).
    let (azimuth, distance) = match options.camera {
        CameraPath::Orbit => (-110.0 + 100.0 * s, 0.75),
        CameraPath::WalkIn => (-90.0 + 60.0 * s, 0.75 * (1.4 - 0.6 * s)),
        CameraPath::Static => (-60.0, 0.75),
    };
    let elevation = 50.0 + 5.0 * (std::f64::consts::PI * s).sin();
    let eye = target + from_azimuth_elevation(azimuth, elevation) * distance;
    let k = Camera::k_from_fov_y(45.0, options.width, options.height);
    let mut camera = Camera::look_at(eye, target, k, options.width, options.height);
    if options.shake {
        let (rotation, offset) = shake.at(u);
        camera.r = rotation * camera.r;
        camera.t = rotation * camera.t + offset;
    }
    camera
}

/// A hand's tremor: a sum of slow sinusoids of random phase per axis (smooth from frame to
/// frame, as a hand is), a few tenths of a degree and a few millimetres.
struct Shake {
    phases: [[f64; 3]; 6],
}

impl Shake {
    fn new(rng: &mut SplitMix64) -> Shake {
        let mut phases = [[0.0; 3]; 6];
        for axis in phases.iter_mut() {
            for p in axis.iter_mut() {
                *p = rng.range(0.0, std::f64::consts::TAU);
            }
        }
        Shake { phases }
    }

    fn at(&self, u: f64) -> (DMat3, DVec3) {
        // Periods of 37, 13 and 5 frames, amplitudes falling with frequency.
        let wave = |axis: usize| -> f64 {
            [(37.0, 1.0), (13.0, 0.5), (5.0, 0.2)]
                .iter()
                .zip(&self.phases[axis])
                .map(|(&(period, amplitude), phase)| amplitude * (std::f64::consts::TAU * u / period + phase).sin())
                .sum::<f64>()
        };
        let angle = |axis: usize| (0.25 * wave(axis)).to_radians();
        let rotation =
            DMat3::from_rotation_x(angle(0)) * DMat3::from_rotation_y(angle(1)) * DMat3::from_rotation_z(angle(2));
        let offset = DVec3::new(wave(3), wave(4), wave(5)) * 0.002;
        (rotation, offset)
    }
}

/// Renders the sequence into `dir` (created). Progress goes to `progress(done, total)`; a
/// `cancel` that turns true stops between frames with `Error::Cancelled`.
pub fn write_sequence(
    dir: &Path,
    options: &SequenceOptions,
    cancel: &std::sync::atomic::AtomicBool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<WrittenSequence> {
    if options.frames == 0 || options.width < 64 || options.height < 48 {
        return Err(Error::input(
            "command line",
            "--count",
            "a sequence needs a frame or more of 64 × 48 pixels or more",
        ));
    }
    if !(options.fps.is_finite() && options.fps > 0.0) {
        return Err(Error::input("command line", "--fps", "the frame rate must be positive"));
    }
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir).map_err(|error| Error::Write { path: frames_dir.clone(), error })?;
    let mut rng = SplitMix64::new(options.seed);
    let tag = TagPattern::tag36h11(0)?;
    let ground = Ground::random(Some(rng.below(8) as usize), &mut rng.fork("ground"));
    let shake = Shake::new(&mut rng.fork("shake"));
    let mut noise_rng = rng.fork("noise");
    // The scene file first: the box is rendered as a reader of the file builds it.
    let first = camera_at(options, 0.0, &shake);
    let scene = dir.join("scene.toml");
    let text = scene_text(options, &first);
    let mesh = crate::scene::ParsedScene::from_toml_str(&text, &scene)?.mesh;
    // The grounds' textures are scaled for a marker of unit side.
    let ground_fn = |q: DVec2| tag.color_at(q, MARKER_SIZE_M).unwrap_or_else(|| ground.color(q / MARKER_SIZE_M));
    let scenery =
        Scenery { ground: &ground_fn, object_color: [0.8, 0.55, 0.3], shadow_factor: 0.45, sky: [0.62, 0.7, 0.8] };
    let mut truth = Vec::with_capacity(options.frames);
    let mut files = Vec::with_capacity(options.frames);
    for k in 0..options.frames {
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let (light, changed) = light_at(options, k);
        let style = FrameStyle {
            with_object: true,
            marker_size: MARKER_SIZE_M,
            light,
            sun_radius_deg: Some(SUN_DIAMETER_DEG / 2.0),
        };
        let camera = camera_at(options, k as f64, &shake);
        let frame = if options.blur {
            // The shutter open over half a frame: three renders along the path, averaged.
            let renders: Vec<LinearFrame> = [-0.25, 0.0, 0.25]
                .iter()
                .map(|du| render_linear(&camera_at(options, k as f64 + du, &shake), &mesh, style, &scenery, 1))
                .collect();
            average(&renders)
        } else {
            render_linear(&camera, &mesh, style, &scenery, 1)
        };
        let frame = with_noise(&frame, &mut noise_rng);
        let name = match options.jpeg_quality {
            Some(_) => format!("{k:06}.jpg"),
            None => format!("{k:06}.png"),
        };
        let path = frames_dir.join(&name);
        write_frame(&path, &frame, options.jpeg_quality)?;
        let corners = marker::corners(MARKER_SIZE_M).map(|c| camera.project(c).unwrap_or(DVec2::ZERO).to_array());
        truth.push(FrameTruth {
            frame: k,
            time_s: k as f64 / options.fps,
            file: format!("frames/{name}"),
            light: light.to_array(),
            r: crate::base::mat3_rows(camera.r),
            t: camera.t.to_array(),
            corners,
            changed,
        });
        files.push(path);
        progress(k + 1, options.frames);
    }
    write_atomic(&scene, text.as_bytes())?;
    let lines: String = truth.iter().map(|t| serde_json::to_string(t).unwrap_or_default() + "\n").collect();
    write_atomic(&dir.join("truth.jsonl"), lines.as_bytes())?;
    let video = if options.video { Some(encode_video(dir, options)?) } else { None };
    Ok(WrittenSequence { scene, frames: files, truth, video })
}

fn average(frames: &[LinearFrame]) -> LinearFrame {
    let n = frames.len() as f64;
    let pixels = (0..frames[0].pixels.len())
        .map(|i| {
            let mut s = [0f64; 3];
            for f in frames {
                (0..3).for_each(|c| s[c] += f.pixels[i][c] / n);
            }
            s
        })
        .collect();
    LinearFrame { pixels, ..frames[0] }
}

/// Shot and read noise in linear light (σ² = 0.0004·v + 0.002²), clipped to [0, 1].
fn with_noise(frame: &LinearFrame, rng: &mut SplitMix64) -> LinearFrame {
    let pixels = frame
        .pixels
        .iter()
        .map(|p| p.map(|v| (v + (0.0004 * v.max(0.0) + 4e-6).sqrt() * rng.normal()).clamp(0.0, 1.0)))
        .collect();
    LinearFrame { pixels, ..*frame }
}

fn write_frame(path: &Path, frame: &LinearFrame, jpeg_quality: Option<u8>) -> Result<()> {
    let rgb = frame.to_srgb8();
    let mut out = std::io::Cursor::new(Vec::new());
    let encoded = match jpeg_quality {
        Some(q) => image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, q.clamp(1, 100)).encode_image(&rgb),
        None => rgb.write_to(&mut out, image::ImageFormat::Png),
    };
    encoded.map_err(|e| Error::Write { path: path.to_path_buf(), error: std::io::Error::other(e.to_string()) })?;
    write_atomic(path, &out.into_inner())
}

/// The scene of the sequence: the camera's intrinsics and size, the marker, the box; no pose
/// (each frame's is tracked) and no frame or mask (the stream brings them).
fn scene_text(options: &SequenceOptions, camera: &Camera) -> String {
    let k = crate::base::mat3_rows(camera.k);
    let row = |r: [f64; 3]| format!("[{:.9}, {:.9}, {:.9}]", r[0], r[1], r[2]);
    format!(
        "# A sequence written by `umbra synth --sequence` (camera {camera_path:?}, light {light:?}, seed {seed}):\n\
         # follow it with `umbra live scene.toml --source frames --no-window`.\n\n\
         [camera]\nimage_size = [{w}, {h}]\nK = [{k0}, {k1}, {k2}]\ntransfer = \"srgb\"\n\n\
         [marker]\nsize = {ms}\nfamily = \"tag36h11\"\nid = 0\n\n\
         [object]\nkind = \"box\"\nsize = [{bx}, {by}, {bz}]\nposition = [{px}, {py}]\n",
        camera_path = options.camera,
        light = options.light,
        seed = options.seed,
        w = options.width,
        h = options.height,
        k0 = row(k[0]),
        k1 = row(k[1]),
        k2 = row(k[2]),
        ms = MARKER_SIZE_M,
        bx = BOX_SIZE_M[0],
        by = BOX_SIZE_M[1],
        bz = BOX_SIZE_M[2],
        px = BOX_POSITION_M[0],
        py = BOX_POSITION_M[1],
    )
}

/// `video.mp4` from the frames (H.264, yuv420p, as phones and webcams store video).
fn encode_video(dir: &Path, options: &SequenceOptions) -> Result<PathBuf> {
    let out = dir.join("video.mp4");
    if !ffmpeg_sidecar::command::ffmpeg_is_installed() {
        return Err(Error::input(
            "command line",
            "--video",
            "encoding the video needs ffmpeg (apt-get install ffmpeg)",
        ));
    }
    let ext = if options.jpeg_quality.is_some() { "jpg" } else { "png" };
    let partial = dir.join("video.partial.mp4");
    let status = std::process::Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y", "-framerate"])
        .arg(format!("{}", options.fps))
        .arg("-i")
        .arg(dir.join("frames").join(format!("%06d.{ext}")))
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18"])
        .arg(&partial)
        .status()
        .map_err(|error| Error::Write { path: out.clone(), error })?;
    if !status.success() {
        return Err(Error::Write { path: out, error: std::io::Error::other(format!("ffmpeg failed ({status})")) });
    }
    std::fs::rename(&partial, &out).map_err(|error| Error::Write { path: out.clone(), error })?;
    Ok(out)
}

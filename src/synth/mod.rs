//! Synthetic scene sets (`umbra synth`): scenes like the thesis's synthetic sets (section
//! 5.1.2: a known object on a marker, a known light, solid and textured backgrounds), and wider:
//! several objects, lights over the whole upper hemisphere band, varied cameras, a tag36h11
//! marker drawn in the frame, the ground-truth mask and estimated masks from documented error
//! models (`errors`).
//!
//! A set is a folder with one subfolder per scene (`scene_000`, `scene_001`, …), each holding
//! a `scene.toml` in docs/formats.md's format with its images, and a `set.json` that lists the
//! scenes, the seed and the options. Scene `i` depends only on the seed, `i` and the options
//! (never on `count`), so a larger set extends a smaller one with the same seed.
//!
//! Every scene is checked before it is written; a camera (and after many tries a light) is
//! drawn again until it passes, in a bounded, deterministic loop:
//! - the marker's paper, the object and its whole cast shadow lie inside the frame with a
//!   margin, and the marker's black square is at least 6 % of the image's smaller side across;
//! - at least half of the cast shadow outside the object's plan (its outline seen from above,
//!   under it, which no camera sees) is visible: the object does not hide most of it;
//! - the thesis's preprocessing of the ground-truth mask gives the mask back unchanged (one
//!   region without holes), in the full frame and in the 256 × 256 crop, so an estimate on the
//!   ground truth sees exactly the true visible shadow;
//! - object and shadow fit the square crop region.
//!
//! The crop check always runs, so a set written with `--crop256` has the same scenes as one
//! written without.
//!
//! A scene's images are written into a hidden temporary folder, which is renamed to
//! `scene_NNN` when they are all there; then `scene.toml` is written into it, atomically. So an
//! interrupted run leaves only complete scenes (a folder is a scene once it has its scene
//! file), and Ctrl-C, checked between scenes, lets the scene in progress finish.

pub mod errors;
pub mod ground;
pub mod marker;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::{DMat3, DVec2, DVec3};
use image::ImageFormat;
use rayon::prelude::*;
use serde::Serialize;

use crate::base::mat3_rows;
use crate::base::SplitMix64;
use crate::base::{azimuth_elevation_deg, write_atomic};
use crate::mask::{self, Polarity};
use crate::render::{render_frame_with, FrameStyle, Scenery};
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;
use crate::scene::{ObjectSpec, Scene, Shape};
use crate::{Error, Result};
use errors::{ErrorKind, ErrorModel, MaskSetting, MaskStats};
use ground::Ground;
use marker::TagPattern;

/// The objects a set can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectKind {
    /// The unit cube of the thesis.
    Cube,
    /// A box of other proportions.
    Box,
    Cylinder,
    Sphere,
    /// The non-convex L-shaped block of `assets/objects/l_block.gltf`.
    Gltf,
}

impl ObjectKind {
    pub const ALL: [ObjectKind; 5] =
        [ObjectKind::Cube, ObjectKind::Box, ObjectKind::Cylinder, ObjectKind::Sphere, ObjectKind::Gltf];

    pub fn name(self) -> &'static str {
        match self {
            ObjectKind::Cube => "cube",
            ObjectKind::Box => "box",
            ObjectKind::Cylinder => "cylinder",
            ObjectKind::Sphere => "sphere",
            ObjectKind::Gltf => "gltf",
        }
    }

    pub fn parse(name: &str) -> Option<ObjectKind> {
        ObjectKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Which grounds a set uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GroundChoice {
    Solid,
    Textured,
    /// Solid for even scene numbers, textured for odd ones.
    Both,
}

/// The shipped non-convex object, `assets/objects/l_block.gltf`: an L-shaped block (a step),
/// [`l_block_mesh`] written once by `scene::object::write_gltf` (1.6 kB, the buffer embedded).
/// The test `shipped_l_block_is_l_block_mesh` checks the file is exactly that, and rewrites it
/// with `UMBRA_WRITE_ASSETS=1 cargo test --release --test synth shipped_l_block`. Embedded in
/// the binary, and copied into every scene folder that uses it, so a set is self-contained.
pub const L_BLOCK_GLTF: &[u8] = include_bytes!("../../assets/objects/l_block.gltf");
/// Its file name in a scene folder.
pub const L_BLOCK_FILE: &str = "l_block.gltf";

/// The L-shaped block, marker frame, standing on z = 0: an L profile in the x–z plane — a slab
/// 1.0 long and 0.4 high with a column 0.4 wide rising to 1.0 at its −x end — extruded 0.6
/// along y, centered on the origin. 12 vertices, 20 triangles, closed, outward winding.
pub fn l_block_mesh() -> Mesh {
    let profile = [(-0.5, 0.0), (0.5, 0.0), (0.5, 0.4), (-0.1, 0.4), (-0.1, 1.0), (-0.5, 1.0)];
    let (front, back) = (-0.3, 0.3);
    let n = profile.len() as u32;
    let mut vertices: Vec<DVec3> = profile.iter().map(|&(x, z)| DVec3::new(x, front, z)).collect();
    vertices.extend(profile.iter().map(|&(x, z)| DVec3::new(x, back, z)));
    let mut triangles = Vec::new();
    // The profile is counter-clockwise seen from −y, so the front cap faces −y as is. The fan
    // from vertex 0 covers the L: vertex 0 sees the whole profile.
    for k in 1..n - 1 {
        triangles.push([0, k, k + 1]);
        triangles.push([n, n + k + 1, n + k]);
    }
    for a in 0..n {
        let b = (a + 1) % n;
        triangles.push([a, n + a, n + b]);
        triangles.push([a, n + b, b]);
    }
    Mesh { vertices, triangles }
}

/// Options of a set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthOptions {
    pub count: usize,
    pub seed: u64,
    /// Frame size, pixels.
    pub width: u32,
    pub height: u32,
    /// Masks of 256 × 256 over the largest square of the frame, moved toward object and shadow
    /// (`mask_region`; the thesis's setting), instead of full-frame masks.
    pub crop256: bool,
    /// Severities of the error models, each in [0, 1]; one mask (two for `scaled`) per model
    /// family and severity.
    pub severities: Vec<f64>,
    pub models: Vec<ErrorKind>,
    /// Objects, used in turn: scene i holds `objects[i % len]`.
    pub objects: Vec<ObjectKind>,
    pub ground: GroundChoice,
}

impl Default for SynthOptions {
    fn default() -> SynthOptions {
        SynthOptions {
            count: 32,
            seed: 0,
            width: 640,
            height: 480,
            crop256: false,
            severities: vec![0.5, 1.0],
            models: ErrorKind::ALL.to_vec(),
            objects: ObjectKind::ALL.to_vec(),
            ground: GroundChoice::Both,
        }
    }
}

/// Side of the crop masks of `--crop256`.
pub const CROP_SIZE: u32 = 256;
/// Lights are drawn with elevations in this range, degrees.
pub const LIGHT_ELEVATION_DEG: (f64, f64) = (15.0, 80.0);
/// Cameras: elevation above the plane, vertical field of view, how much of the half field of
/// view the framed points' bounding sphere fills, roll about the optical axis (degrees).
pub const CAMERA_ELEVATION_DEG: (f64, f64) = (30.0, 70.0);
pub const CAMERA_FOV_Y_DEG: (f64, f64) = (35.0, 55.0);
pub const CAMERA_FILL: (f64, f64) = (0.6, 0.9);
pub const CAMERA_ROLL_DEG: f64 = 8.0;
/// Tries: cameras per light, lights per scene.
const CAMERA_TRIES: u32 = 200;
const LIGHT_TRIES: u32 = 10;
/// The side of the marker's black square (scene units).
pub const MARKER_SIZE: f64 = 1.0;

impl SynthOptions {
    /// Checks the options; errors name the flag.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, message: String| Error::input("command line", field, message);
        if self.width < 64 || self.height < 64 || self.width > 8192 || self.height > 8192 {
            return Err(bad(
                "--size",
                format!("must be between 64x64 and 8192x8192, not {}x{}", self.width, self.height),
            ));
        }
        if self.crop256 && self.width.min(self.height) < CROP_SIZE {
            return Err(bad("--crop256", format!("needs frames of at least {CROP_SIZE} pixels each side")));
        }
        if let Some(s) = self.severities.iter().find(|s| !(s.is_finite() && (0.0..=1.0).contains(*s))) {
            return Err(bad("--severity", format!("severities lie in [0, 1], not {s}")));
        }
        if self.objects.is_empty() {
            return Err(bad("--objects", "name at least one object".into()));
        }
        Ok(())
    }

    /// The error models of every scene, with the severity each came from, in a fixed order
    /// (the rotation's sense is drawn per scene: `clockwise`).
    pub fn error_models(&self, clockwise: bool) -> Vec<(ErrorModel, f64)> {
        let mut out: Vec<(ErrorModel, f64)> = Vec::new();
        for kind in &self.models {
            for &t in &self.severities {
                for model in kind.models(t, clockwise) {
                    if !out.iter().any(|(m, _)| m.name() == model.name()) {
                        out.push((model, t));
                    }
                }
            }
        }
        out
    }
}

/// The object of one scene as drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectRecord {
    pub kind: ObjectKind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    pub yaw_deg: f64,
}

/// How a scene's camera was placed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraRecord {
    /// Distance from the camera center to the marker center.
    pub distance: f64,
    /// Azimuth and elevation of the camera center seen from the marker center.
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    pub roll_deg: f64,
    pub fov_y_deg: f64,
    pub eye: [f64; 3],
    pub target: [f64; 3],
}

/// The marker as drawn and where it lands in the frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarkerRecord {
    pub family: String,
    pub id: u32,
    pub size: f64,
    /// The black square's corners (−, −), (+, −), (+, +), (−, +) of the marker frame in frame
    /// pixels, umbra's convention (pixel centers at i + 0.5).
    pub corners_px: [[f64; 2]; 4],
}

/// One mask of a scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaskRecord {
    pub name: String,
    pub file: String,
    #[serde(flatten)]
    pub model: ErrorModel,
    /// The severity the model came from (none for the ground truth).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub severity: Option<f64>,
    pub stats: MaskStats,
}

/// One scene of a set, as set.json lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneRecord {
    pub name: String,
    /// The scene file, relative to the set's folder.
    pub scene: String,
    pub object: ObjectRecord,
    pub light: [f64; 3],
    pub light_azimuth_deg: f64,
    pub light_elevation_deg: f64,
    pub camera: CameraRecord,
    pub ground: Ground,
    pub marker: MarkerRecord,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mask_region: Option<[f64; 4]>,
    /// Cameras drawn until one passed the checks.
    pub attempts: u32,
    /// Why the cameras before it failed, with counts.
    pub rejections: BTreeMap<String, u32>,
    /// Visible over cast shadow pixels outside the object's plan (full frame).
    pub visible_fraction: f64,
    pub masks: Vec<MaskRecord>,
}

/// set.json.
#[derive(Debug, Clone, Serialize)]
pub struct SetRecord {
    pub schema: u32,
    pub generator: String,
    pub umbra_version: String,
    pub seed: u64,
    pub count: usize,
    /// False when the run was cancelled: `scenes` lists those finished.
    pub complete: bool,
    pub options: SynthOptions,
    pub scenes: Vec<SceneRecord>,
}

/// A unit vector from azimuth and elevation in degrees (docs/conventions.md's convention).
pub fn from_azimuth_elevation(azimuth_deg: f64, elevation_deg: f64) -> DVec3 {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

fn round_to(v: f64, step: f64) -> f64 {
    (v / step).round() * step
}

/// The scene's generator: scene `index` of a set with `seed`.
fn scene_rng(seed: u64, index: usize) -> SplitMix64 {
    let mut g = SplitMix64::new(seed);
    let a = g.next_u64();
    let mut g = SplitMix64::new(a ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
    g.next_u64();
    g
}

fn draw_object(kind: ObjectKind, rng: &mut SplitMix64) -> ObjectRecord {
    let r3 = |v: f64| round_to(v, 0.001);
    let yaw_deg = round_to(rng.range(0.0, 360.0), 0.1);
    let mut o = ObjectRecord { kind, size: None, radius: None, height: None, path: None, yaw_deg };
    match kind {
        ObjectKind::Cube => o.size = Some([1.0, 1.0, 1.0]),
        ObjectKind::Box => {
            o.size = Some([r3(rng.range(0.35, 1.2)), r3(rng.range(0.35, 1.2)), r3(rng.range(0.3, 1.6))]);
        }
        ObjectKind::Cylinder => {
            o.radius = Some(r3(rng.range(0.2, 0.55)));
            o.height = Some(r3(rng.range(0.4, 1.5)));
        }
        ObjectKind::Sphere => o.radius = Some(r3(rng.range(0.25, 0.6))),
        ObjectKind::Gltf => o.path = Some(L_BLOCK_FILE.to_string()),
    }
    o
}

/// A TOML float that reads back as the same f64 (Rust's shortest round-trip form).
fn num(v: f64) -> String {
    let s = format!("{v:?}");
    if s == "-0.0" {
        "0.0".to_string()
    } else {
        s
    }
}

fn vec3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

/// A mask's file name.
fn mask_file(name: &str) -> String {
    if name == "gt" {
        "mask.png".to_string()
    } else {
        format!("mask_{name}.png")
    }
}

/// Everything drawn for one scene before the checks.
struct Draw {
    name: String,
    object: ObjectRecord,
    ground: Ground,
    tag: TagPattern,
    object_color: [f64; 3],
    shadow_factor: f64,
}

/// One camera candidate.
struct Candidate {
    camera: Camera,
    light: DVec3,
    record: CameraRecord,
    region: [f64; 4],
}

/// The scene file's text.
fn scene_toml(draw: &Draw, cand: &Candidate, options: &SynthOptions, models: &[(ErrorModel, f64)]) -> String {
    let k = mat3_rows(cand.camera.k);
    let r = mat3_rows(cand.camera.r);
    let (az, el) = azimuth_elevation_deg(cand.light);
    let o = &draw.object;
    let mut object = format!(
        "kind = \"{}\"\n",
        match o.kind {
            ObjectKind::Cube | ObjectKind::Box => "box",
            ObjectKind::Cylinder => "cylinder",
            ObjectKind::Sphere => "sphere",
            ObjectKind::Gltf => "gltf",
        }
    );
    if let Some(s) = o.size {
        object += &format!("size = {}\n", vec3(s));
    }
    if let Some(v) = o.radius {
        object += &format!("radius = {}\n", num(v));
    }
    if let Some(v) = o.height {
        object += &format!("height = {}\n", num(v));
    }
    if let Some(p) = &o.path {
        object += &format!("path = \"{p}\"\n");
    }
    object += &format!("yaw_deg = {}\n", num(o.yaw_deg));

    let mut mask_lines = String::from("gt = \"mask.png\"\n");
    let mut model_notes = String::new();
    for (model, t) in models {
        let name = model.name();
        mask_lines += &format!("\"{name}\" = \"{}\"\n", mask_file(&name));
        let what = match model {
            ErrorModel::Rotated { delta_deg } => format!(
                "turned {:.1}° {} about the base center",
                delta_deg.abs(),
                if *delta_deg < 0.0 { "clockwise" } else { "counter-clockwise" }
            ),
            ErrorModel::Scaled { factor } => format!("length × {factor} along the shadow direction"),
            ErrorModel::Soft { sigma_px, .. } => format!("blurred σ = {sigma_px} px, dimmed, noisy"),
            ErrorModel::Blobs { count, .. } => format!("{count} disks added on the outline"),
            ErrorModel::Holes { count, .. } => format!("up to {count} interior holes"),
            ErrorModel::Missing { .. } => "far end cut off".to_string(),
            ErrorModel::Exact => String::new(),
        };
        model_notes += &format!("#   {name}: {what} (severity {t})\n");
    }
    let region = if options.crop256 {
        let [x, y, w, h] = cand.region;
        format!(
            "mask_region = [{}, {}, {}, {}]   # masks are {CROP_SIZE} × {CROP_SIZE} over this square of the frame\n",
            num(x),
            num(y),
            num(w),
            num(h)
        )
    } else {
        String::new()
    };
    let c = &cand.record;
    format!(
        r#"# {name}: a synthetic scene written by `umbra synth` (seed {seed}); regenerate, don't edit.
# Light: azimuth {az:.2}°, elevation {el:.2}°. Camera: {dist:.3} from the marker, azimuth {caz:.1}°,
# elevation {cel:.1}°, roll {roll:.1}°, vertical field of view {fov:.1}°. Ground: {ground}.
# Masks other than gt imitate a shadow estimator's failures (src/synth/errors.rs):
{model_notes}
[camera]
image_size = [{w}, {h}]
K = [{k0}, {k1}, {k2}]
R = [{r0}, {r1}, {r2}]
t = {t}

[marker]
size = {size}
family = "{family}"
id = {id}

[object]
{object}
[inputs]
mask = "mask.png"
{region}frame = "frame.png"
frame_with_object = "frame_with_object.png"

[inputs.masks]
{mask_lines}
[truth]
light = {light}
kind = "gt"
"#,
        name = draw.name,
        seed = options.seed,
        dist = c.distance,
        caz = c.azimuth_deg,
        cel = c.elevation_deg,
        roll = c.roll_deg,
        fov = c.fov_y_deg,
        ground = draw.ground.name(),
        w = cand.camera.width,
        h = cand.camera.height,
        k0 = vec3(k[0]),
        k1 = vec3(k[1]),
        k2 = vec3(k[2]),
        r0 = vec3(r[0]),
        r1 = vec3(r[1]),
        r2 = vec3(r[2]),
        t = vec3(cand.camera.t.to_array()),
        size = num(MARKER_SIZE),
        family = marker::FAMILY,
        id = draw.tag.id,
        light = vec3(cand.light.to_array()),
    )
}

/// Points that must be in view: the marker's paper, the object, its cast shadow's outline.
fn framing_points(mesh: &Mesh, light: DVec3) -> Vec<DVec3> {
    let p = marker::paper_half_side(MARKER_SIZE);
    let mut points =
        vec![DVec3::new(-p, -p, 0.0), DVec3::new(p, -p, 0.0), DVec3::new(p, p, 0.0), DVec3::new(-p, p, 0.0)];
    points.extend(mesh.vertices.iter().copied());
    points.extend(
        mesh.vertices.iter().map(|v| DVec3::new(v.x - v.z / light.z * light.x, v.y - v.z / light.z * light.y, 0.0)),
    );
    points
}

/// Draws a camera framing `points` (see the module's constants).
fn draw_camera(points: &[DVec3], light: DVec3, options: &SynthOptions, rng: &mut SplitMix64) -> Candidate {
    let (w, h) = (options.width, options.height);
    let (lo, hi) = points.iter().fold((points[0], points[0]), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let center = (lo + hi) * 0.5;
    let radius = points.iter().map(|p| p.distance(center)).fold(0.0, f64::max).max(1e-3);
    let azimuth = rng.range(0.0, 360.0);
    let elevation = rng.range(CAMERA_ELEVATION_DEG.0, CAMERA_ELEVATION_DEG.1);
    let fov_y = rng.range(CAMERA_FOV_Y_DEG.0, CAMERA_FOV_Y_DEG.1);
    let fill = rng.range(CAMERA_FILL.0, CAMERA_FILL.1);
    let roll = rng.range(-CAMERA_ROLL_DEG, CAMERA_ROLL_DEG);
    let half_y = (fov_y / 2.0).to_radians();
    let half_x = (half_y.tan() * w as f64 / h as f64).atan();
    let half = half_x.min(half_y);
    let distance = radius / (fill * half).sin();
    // Aim off center by up to half the slack the fill leaves.
    let slack = (distance * half.sin() - radius).max(0.0) * 0.5;
    let (ja, jr) = (rng.range(0.0, std::f64::consts::TAU), slack * rng.unit().sqrt());
    let target = center + DVec3::new(ja.cos() * jr, ja.sin() * jr, 0.0);
    let eye = target + from_azimuth_elevation(azimuth, elevation) * distance;
    let k = Camera::k_from_fov_y(fov_y, w, h);
    let mut camera = Camera::look_at(eye, target, k, w, h);
    let turn = DMat3::from_rotation_z(roll.to_radians());
    camera.r = turn * camera.r;
    camera.t = turn * camera.t;
    let (caz, cel) = azimuth_elevation_deg(eye);
    let record = CameraRecord {
        distance: eye.length(),
        azimuth_deg: caz,
        elevation_deg: cel,
        roll_deg: roll,
        fov_y_deg: fov_y,
        eye: eye.to_array(),
        target: target.to_array(),
    };
    Candidate { camera, light, record, region: [0.0; 4] }
}

/// The crop region of `--crop256`: the largest square of the frame (side = the frame's smaller
/// side, as a center crop), moved as far toward the center of the object and its shadow (pixel
/// bounding box `bbox` = [x0, y0, x1, y1]) as the frame allows; resampled to 256 × 256 it is the
/// thesis's setting of 256 × 256 masks at reduced scale. `None` when object and shadow do not
/// fit inside it with a margin of 1.5 % of its side.
fn crop_region(bbox: [f64; 4], w: u32, h: u32) -> Option<[f64; 4]> {
    let [x0, y0, x1, y1] = bbox;
    let side = w.min(h) as f64;
    let x = ((x0 + x1) / 2.0 - side / 2.0).round().clamp(0.0, w as f64 - side);
    let y = ((y0 + y1) / 2.0 - side / 2.0).round().clamp(0.0, h as f64 - side);
    let margin = 0.015 * side;
    let inside = x0 >= x + margin && y0 >= y + margin && x1 <= x + side - margin && y1 <= y + side - margin;
    inside.then_some([x, y, side, side])
}

/// The framing checks: `points` (the paper's corners first) in the frame with a margin, the
/// marker large enough, object and shadow fitting the crop. Returns the crop region.
fn check_framing(cam: &Camera, points: &[DVec3]) -> std::result::Result<[f64; 4], &'static str> {
    let (w, h) = (cam.width as f64, cam.height as f64);
    let margin = 0.03 * w.min(h);
    let mut bbox = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for (i, p) in points.iter().enumerate() {
        let q = cam.project(*p).ok_or("out of the frame")?;
        if q.x < margin || q.y < margin || q.x > w - margin || q.y > h - margin {
            return Err("out of the frame");
        }
        if i >= 4 {
            bbox = [bbox[0].min(q.x), bbox[1].min(q.y), bbox[2].max(q.x), bbox[3].max(q.y)];
        }
    }
    let corners = marker::corners(MARKER_SIZE).map(|c| cam.project(c));
    let mut shortest = f64::INFINITY;
    for i in 0..4 {
        let (Some(a), Some(b)) = (corners[i], corners[(i + 1) % 4]) else { return Err("out of the frame") };
        shortest = shortest.min(a.distance(b));
    }
    if shortest < 0.06 * w.min(h) {
        return Err("marker too small");
    }
    crop_region(bbox, cam.width, cam.height).ok_or("too large for the crop")
}

/// The mask checks on the scene as read back: enough of the shadow visible and large enough,
/// and preprocessing leaves the ground truth unchanged in the full frame and in the crop.
/// Returns the visible fraction of the cast shadow, or what failed.
fn check_masks(scene: &Scene, region: [f64; 4]) -> std::result::Result<f64, &'static str> {
    let cam = scene.camera;
    let light = scene.truth.map(|t| t.light).ok_or("no truth")?;
    let (w, h) = (cam.width as f64, cam.height as f64);
    let mut visible_fraction = 0.0;
    for (camera, full) in [(cam, true), (cam.cropped(region, (CROP_SIZE, CROP_SIZE)), false)] {
        let n = (camera.width * camera.height) as usize;
        let scorer = crate::shadow::CpuScorer::new(&camera, &scene.mesh, &vec![false; n]);
        let visible = scorer.visible_shadow(light);
        let count = visible.iter().filter(|&&v| v).count();
        if full {
            // The object's plan (its outline seen from straight above) hides its shadow from
            // every camera; what matters is how much of the rest the object hides.
            let cast = scorer.cast_shadow(light);
            let plan = scorer.cast_shadow(DVec3::Z);
            let outside = |m: &[bool]| m.iter().zip(&plan).filter(|(a, p)| **a && !**p).count();
            visible_fraction = outside(&visible) as f64 / outside(&cast).max(1) as f64;
            if visible_fraction < 0.5 {
                return Err("shadow mostly hidden");
            }
            if (count as f64) < (0.002 * w * h).max(150.0) {
                return Err("shadow too small");
            }
        } else if count < 100 {
            return Err("shadow too small in the crop");
        }
        let gray = errors::binary_image(&visible, camera.width, camera.height);
        match mask::preprocess(&gray, Polarity::White, Path::new("gt"), "gt") {
            Ok((m, _)) if m.pixels == visible => {}
            _ => return Err("preprocessing changes the gt mask"),
        }
    }
    Ok(visible_fraction)
}

/// The object's specification as the scene file gives it (the glTF in `dir`).
fn object_spec(o: &ObjectRecord, dir: &Path) -> ObjectSpec {
    let shape = match o.kind {
        ObjectKind::Cube | ObjectKind::Box => Shape::Box { size: DVec3::from_array(o.size.unwrap_or([1.0; 3])) },
        ObjectKind::Cylinder => Shape::Cylinder { radius: o.radius.unwrap_or(0.5), height: o.height.unwrap_or(1.0) },
        ObjectKind::Sphere => Shape::Sphere { radius: o.radius.unwrap_or(0.5) },
        ObjectKind::Gltf => Shape::Gltf { path: dir.join(o.path.as_deref().unwrap_or(L_BLOCK_FILE)) },
    };
    ObjectSpec { shape, position: DVec2::ZERO, yaw_deg: o.yaw_deg }
}

/// Encodes `img` as PNG and writes it to `path` atomically.
fn write_png(path: &Path, img: image::DynamicImage) -> Result<()> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .map_err(|e| Error::Write { path: path.to_path_buf(), error: std::io::Error::other(e.to_string()) })?;
    write_atomic(path, &out.into_inner())
}

/// One generated scene: its files are written, its scene file's text is not yet.
#[derive(Debug, Clone)]
pub struct GeneratedScene {
    pub record: SceneRecord,
    /// The text of `scene.toml`, to be written last into the scene's folder.
    pub toml: String,
}

/// Generates scene `index` of the set described by `options` into folder `dir` (which must
/// exist): every image (and the glTF file it uses), but not `scene.toml`, whose text it
/// returns with the scene's record for set.json. Writing the scene file last makes a folder a
/// scene only when everything it names is there.
pub fn generate_scene(options: &SynthOptions, index: usize, dir: &Path) -> Result<GeneratedScene> {
    let name = format!("scene_{index:03}");
    let root = scene_rng(options.seed, index);
    let mut rng = root.fork("draw");
    let kind = options.objects[index % options.objects.len()];
    let object = draw_object(kind, &mut rng);
    // Textures in turn over the textured scenes, so small sets hold each.
    let texture = match options.ground {
        GroundChoice::Solid => None,
        GroundChoice::Textured => Some(index),
        GroundChoice::Both => (index % 2 == 1).then_some(index / 2),
    };
    let ground = Ground::random(texture, &mut rng);
    let tag = TagPattern::tag36h11(rng.below(u64::from(marker::TAG36H11_IDS)) as u32)?;
    let hue = rng.range(0.0, 1.0);
    let object_color = {
        let a = std::f64::consts::TAU * hue;
        [0.55 + 0.35 * a.cos(), 0.55 + 0.35 * (a - 2.094).cos(), 0.55 + 0.35 * (a + 2.094).cos()]
    };
    let shadow_factor = rng.range(0.35, 0.6);
    let clockwise = rng.below(2) == 1;
    let draw = Draw { name: name.clone(), object, ground, tag, object_color, shadow_factor };
    let models = options.error_models(clockwise);

    if kind == ObjectKind::Gltf {
        write_atomic(&dir.join(L_BLOCK_FILE), L_BLOCK_GLTF)?;
    }
    let toml_path = dir.join("scene.toml");

    // Draw lights and cameras until one passes.
    let mut light_rng = root.fork("light");
    let mut camera_rng = root.fork("camera");
    let mut attempts = 0u32;
    let mut rejections: BTreeMap<String, u32> = BTreeMap::new();
    let mut accepted: Option<(Scene, Candidate, f64, String)> = None;
    let mesh = object_spec(&draw.object, dir).build_mesh(&toml_path)?;
    'lights: for _ in 0..LIGHT_TRIES {
        let az = light_rng.range(0.0, 360.0);
        let el = light_rng.range(LIGHT_ELEVATION_DEG.0, LIGHT_ELEVATION_DEG.1);
        let light = from_azimuth_elevation(az, el);
        let points = framing_points(&mesh, light);
        for _ in 0..CAMERA_TRIES {
            attempts += 1;
            let mut cand = draw_camera(&points, light, options, &mut camera_rng);
            let region = match check_framing(&cand.camera, &points) {
                Ok(region) => region,
                Err(why) => {
                    *rejections.entry(why.to_string()).or_default() += 1;
                    continue;
                }
            };
            cand.region = region;
            // Checked again as a reader of the file gets it (R re-orthonormalized, the light
            // normalized), so the masks are exactly those of the scene file.
            let text = scene_toml(&draw, &cand, options, &models);
            let scene = crate::pipeline::scene_from_toml_str(&text, &toml_path)?;
            let visible_fraction = match check_masks(&scene, region) {
                Ok(v) => v,
                Err(why) => {
                    *rejections.entry(why.to_string()).or_default() += 1;
                    continue;
                }
            };
            accepted = Some((scene, cand, visible_fraction, text));
            break 'lights;
        }
    }
    let Some((scene, cand, visible_fraction, text)) = accepted else {
        return Err(Error::input(
            "command line",
            "--size",
            format!("{name}: no camera and light passed the checks in {attempts} tries (frame too small?)"),
        ));
    };
    let light = scene.truth.map_or(cand.light, |t| t.light);

    // Frames.
    let ground_fn = |q: DVec2| draw.tag.color_at(q, MARKER_SIZE).unwrap_or_else(|| draw.ground.color(q));
    let scenery = Scenery {
        ground: &ground_fn,
        object_color: draw.object_color,
        shadow_factor: draw.shadow_factor,
        sky: [0.62, 0.7, 0.8],
    };
    for (file, with_object) in [("frame.png", false), ("frame_with_object.png", true)] {
        let img = render_frame_with(
            &scene.camera,
            &scene.mesh,
            FrameStyle { with_object, marker_size: MARKER_SIZE, light },
            &scenery,
        );
        write_png(&dir.join(file), img.into())?;
    }

    // Masks, in the mask's camera.
    let mask_camera =
        if options.crop256 { scene.camera.cropped(cand.region, (CROP_SIZE, CROP_SIZE)) } else { scene.camera };
    let setting = MaskSetting { camera: &mask_camera, mesh: &scene.mesh, light, base_center: scene.object.position };
    let hidden = errors::object_image(&mask_camera, &scene.mesh);
    let mut exact_rng = root.fork("mask gt");
    let gt = errors::estimated_mask(&setting, &ErrorModel::Exact, &[], &hidden, &mut exact_rng);
    let gt_visible = gt.visible.clone();
    let mut all = vec![(ErrorModel::Exact, None)];
    all.extend(models.iter().map(|(m, t)| (m.clone(), Some(*t))));
    let rendered: Vec<Result<MaskRecord>> = all
        .par_iter()
        .map(|(model, severity)| {
            let name = model.name();
            let mut rng = root.fork(&format!("mask {name}"));
            let mask = errors::estimated_mask(&setting, model, &gt_visible, &hidden, &mut rng);
            let file = mask_file(&name);
            write_png(&dir.join(&file), mask.image.into())?;
            Ok(MaskRecord { name, file, model: model.clone(), severity: *severity, stats: mask.stats })
        })
        .collect();
    let masks = rendered.into_iter().collect::<Result<Vec<_>>>()?;

    let corners = marker::corners(MARKER_SIZE).map(|c| scene.camera.project(c).unwrap_or(DVec2::ZERO).to_array());
    let (laz, lel) = azimuth_elevation_deg(light);
    let record = SceneRecord {
        name: name.clone(),
        scene: format!("{name}/scene.toml"),
        object: draw.object.clone(),
        light: light.to_array(),
        light_azimuth_deg: laz,
        light_elevation_deg: lel,
        camera: cand.record,
        ground: draw.ground.clone(),
        marker: MarkerRecord {
            family: marker::FAMILY.to_string(),
            id: draw.tag.id,
            size: MARKER_SIZE,
            corners_px: corners,
        },
        mask_region: options.crop256.then_some(cand.region),
        attempts,
        rejections,
        visible_fraction,
        masks,
    };
    Ok(GeneratedScene { record, toml: text })
}

/// Whether `name` is a scene folder or a temporary one of this module.
fn is_scene_folder(name: &str) -> bool {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    match name.strip_prefix("scene_") {
        Some(rest) => digits(rest),
        None => name.strip_prefix(".scene_").and_then(|r| r.strip_suffix(".partial")).is_some_and(digits),
    }
}

/// Prepares the set's folder: creates it, or, when it holds files, refuses unless `overwrite`,
/// which removes earlier scene folders and set.json (nothing else).
pub fn prepare_folder(out: &Path, overwrite: bool) -> Result<()> {
    let write_err = |error| Error::Write { path: out.to_path_buf(), error };
    std::fs::create_dir_all(out).map_err(write_err)?;
    let entries: Vec<_> = std::fs::read_dir(out)
        .map_err(|error| Error::Read { path: out.to_path_buf(), error })?
        .filter_map(|e| e.ok())
        .collect();
    if entries.is_empty() {
        return Ok(());
    }
    if !overwrite {
        return Err(Error::input(out, "OUT", "the folder is not empty; pass --overwrite to replace the scenes in it"));
    }
    for entry in entries {
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if is_scene_folder(&name) && path.is_dir() {
            std::fs::remove_dir_all(&path).map_err(|error| Error::Write { path: path.clone(), error })?;
        } else if name == "set.json" {
            std::fs::remove_file(&path).map_err(|error| Error::Write { path: path.clone(), error })?;
        }
    }
    Ok(())
}

/// Writes the whole set into `out` (see `prepare_folder`), scene after scene; `progress` is told
/// of each finished scene. `cancel` is checked between scenes: on cancel the scenes finished so
/// far stay, set.json lists them with `complete: false`, and the result is `Error::Cancelled`.
pub fn generate_set(
    out: &Path,
    options: &SynthOptions,
    overwrite: bool,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&SceneRecord),
) -> Result<SetRecord> {
    options.validate()?;
    prepare_folder(out, overwrite)?;
    let mut set = SetRecord {
        schema: 1,
        generator: "umbra synth".to_string(),
        umbra_version: env!("CARGO_PKG_VERSION").to_string(),
        seed: options.seed,
        count: options.count,
        complete: false,
        options: options.clone(),
        scenes: Vec::new(),
    };
    let write_set = |set: &SetRecord| -> Result<()> {
        let text = serde_json::to_string_pretty(set)
            .map_err(|e| Error::Write { path: out.join("set.json"), error: std::io::Error::other(e.to_string()) })?;
        write_atomic(&out.join("set.json"), (text + "\n").as_bytes())
    };
    for index in 0..options.count {
        if cancel.load(Ordering::Relaxed) {
            write_set(&set)?;
            return Err(Error::Cancelled);
        }
        let name = format!("scene_{index:03}");
        let partial = out.join(format!(".{name}.partial"));
        let fail = |error| Error::Write { path: partial.clone(), error };
        if partial.exists() {
            std::fs::remove_dir_all(&partial).map_err(fail)?;
        }
        std::fs::create_dir_all(&partial).map_err(fail)?;
        let generated = match generate_scene(options, index, &partial) {
            Ok(g) => g,
            Err(e) => {
                let _ = std::fs::remove_dir_all(&partial);
                return Err(e);
            }
        };
        // The folder gets its name with every image in it, then becomes a scene when its
        // scene file arrives (atomically): no reader ever sees a scene with a missing file.
        let done = out.join(&name);
        std::fs::rename(&partial, &done).map_err(|error| Error::Write { path: done.clone(), error })?;
        write_atomic(&done.join("scene.toml"), generated.toml.as_bytes())?;
        let record = generated.record;
        progress(&record);
        set.scenes.push(record);
    }
    set.complete = true;
    write_set(&set)?;
    Ok(set)
}

//! Generating one scene: its look is drawn, lights and cameras are tried until one passes the
//! checks (the scene checked as its file reads back), then its frames and masks are rendered and
//! written, and its record for set.json is made. The scene file's text is returned, not
//! written: the set writes it last (see `set`).

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DVec2, DVec3};
use image::ImageFormat;
use rayon::prelude::*;

use super::checks::{check_framing, check_masks};
use super::draw::{draw_camera, draw_light, framing_points, scene_rng, Candidate, Draw};
use super::errors::{self, ErrorModel, MaskSetting};
use super::marker;
use super::objects::{object_spec, L_BLOCK_FILE, L_BLOCK_GLTF};
use super::options::{ObjectKind, SynthOptions, CROP_SIZE, MARKER_SIZE};
use super::photos::{write_photos, Rendered};
use super::records::{MarkerRecord, MaskRecord, SceneRecord};
use super::scene_file::{mask_file, scene_toml};
use crate::base::{azimuth_elevation_deg, write_atomic, SplitMix64};
use crate::render::{render_linear, FrameStyle, LinearFrame, Scenery};
use crate::scene::Scene;
use crate::{Error, Result};

/// Tries: cameras per light, lights per scene.
const CAMERA_TRIES: u32 = 200;
const LIGHT_TRIES: u32 = 10;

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
    let root = scene_rng(options.seed, index);
    let draw = Draw::random(options, index, &root)?;
    let models = options.error_models(draw.clockwise);

    if draw.object.kind == ObjectKind::Gltf {
        write_atomic(&dir.join(L_BLOCK_FILE), L_BLOCK_GLTF)?;
    }
    let view = find_view(&draw, options, &models, &root, dir)?;
    let light = view.scene.truth.map_or(view.candidate.light, |t| t.light);
    let (frame, with_object) = write_frames(dir, &draw, &view.scene, light)?;
    let masks = write_masks(dir, options, &view, light, &models, &root)?;
    let rendered = Rendered { draw: &draw, scene: &view.scene, light, frame, with_object };
    let photos = write_photos(dir, &options.photos, &rendered, &root)?;
    let mut record = scene_record(&draw, &view, light, options, masks);
    record.photos = photos;
    Ok(GeneratedScene { record, toml: view.toml })
}

/// A light and camera that passed the checks, with what the search went through.
struct View {
    /// The scene as its file reads back (R re-orthonormalized, the light normalized).
    scene: Scene,
    candidate: Candidate,
    /// The scene file's text.
    toml: String,
    /// Visible over cast shadow pixels outside the object's plan (full frame).
    visible_fraction: f64,
    /// Cameras drawn until one passed, and why those before it failed, with counts.
    attempts: u32,
    rejections: BTreeMap<String, u32>,
}

/// Draws lights and cameras until one passes the checks: up to `LIGHT_TRIES` lights, each with
/// up to `CAMERA_TRIES` cameras.
fn find_view(
    draw: &Draw,
    options: &SynthOptions,
    models: &[(ErrorModel, f64)],
    root: &SplitMix64,
    dir: &Path,
) -> Result<View> {
    let toml_path = dir.join("scene.toml");
    let mut light_rng = root.fork("light");
    let mut camera_rng = root.fork("camera");
    let mut attempts = 0u32;
    let mut rejections: BTreeMap<String, u32> = BTreeMap::new();
    let mesh = object_spec(&draw.object, dir).build_mesh(&toml_path)?;
    for _ in 0..LIGHT_TRIES {
        let light = draw_light(&mut light_rng);
        let points = framing_points(&mesh, light);
        for _ in 0..CAMERA_TRIES {
            attempts += 1;
            let mut candidate = draw_camera(&points, light, options, &mut camera_rng);
            let region = match check_framing(&candidate.camera, &points) {
                Ok(region) => region,
                Err(why) => {
                    *rejections.entry(why.to_string()).or_default() += 1;
                    continue;
                }
            };
            candidate.region = region;
            // Checked again as a reader of the file gets it (R re-orthonormalized, the light
            // normalized), so the masks are exactly those of the scene file.
            let toml = scene_toml(draw, &candidate, options, models);
            let scene = crate::pipeline::scene_from_toml_str(&toml, &toml_path)?;
            let visible_fraction = match check_masks(&scene, region) {
                Ok(v) => v,
                Err(why) => {
                    *rejections.entry(why.to_string()).or_default() += 1;
                    continue;
                }
            };
            return Ok(View { scene, candidate, toml, visible_fraction, attempts, rejections });
        }
    }
    Err(Error::input(
        "command line",
        "--size",
        format!("{}: no camera and light passed the checks in {attempts} tries (frame too small?)", draw.name),
    ))
}

/// The scene's look for the renderer, with the ground (marker included) `ground`.
pub(super) fn scenery<'a>(draw: &Draw, ground: &'a (dyn Fn(DVec2) -> [f64; 3] + Sync)) -> Scenery<'a> {
    Scenery { ground, object_color: draw.object_color, shadow_factor: draw.shadow_factor, sky: [0.62, 0.7, 0.8] }
}

/// Renders and writes the two frames: without and with the object. Returns them in linear
/// light, for the photo variants.
fn write_frames(dir: &Path, draw: &Draw, scene: &Scene, light: DVec3) -> Result<(LinearFrame, LinearFrame)> {
    let ground_fn = |q: DVec2| draw.tag.color_at(q, MARKER_SIZE).unwrap_or_else(|| draw.ground.color(q));
    let scenery = scenery(draw, &ground_fn);
    let render = |file: &str, with_object: bool| -> Result<LinearFrame> {
        let style = FrameStyle { with_object, marker_size: MARKER_SIZE, light, sun_radius_deg: None };
        let frame = render_linear(&scene.camera, &scene.mesh, style, &scenery, 2);
        write_png(&dir.join(file), frame.to_srgb8().into())?;
        Ok(frame)
    };
    let frame = render("frame.png", false)?;
    let with_object = render("frame_with_object.png", true)?;
    Ok((frame, with_object))
}

/// Renders and writes the masks, in the mask's camera (the crop's with `--crop256`): the
/// ground truth, then one per error model (in parallel, each from its own generator).
fn write_masks(
    dir: &Path,
    options: &SynthOptions,
    view: &View,
    light: DVec3,
    models: &[(ErrorModel, f64)],
    root: &SplitMix64,
) -> Result<Vec<MaskRecord>> {
    let scene = &view.scene;
    let mask_camera = if options.crop256 {
        scene.camera.cropped(view.candidate.region, (CROP_SIZE, CROP_SIZE))
    } else {
        scene.camera
    };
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
    rendered.into_iter().collect()
}

/// The scene's entry in set.json.
fn scene_record(draw: &Draw, view: &View, light: DVec3, options: &SynthOptions, masks: Vec<MaskRecord>) -> SceneRecord {
    let corners = marker::corners(MARKER_SIZE).map(|c| view.scene.camera.project(c).unwrap_or(DVec2::ZERO).to_array());
    let (laz, lel) = azimuth_elevation_deg(light);
    SceneRecord {
        name: draw.name.clone(),
        scene: format!("{}/scene.toml", draw.name),
        object: draw.object.clone(),
        light: light.to_array(),
        light_azimuth_deg: laz,
        light_elevation_deg: lel,
        camera: view.candidate.record.clone(),
        ground: draw.ground.clone(),
        marker: MarkerRecord {
            family: marker::FAMILY.to_string(),
            id: draw.tag.id,
            size: MARKER_SIZE,
            corners_px: corners,
        },
        mask_region: options.crop256.then_some(view.candidate.region),
        attempts: view.attempts,
        rejections: view.rejections.clone(),
        visible_fraction: view.visible_fraction,
        masks,
        photos: Vec::new(),
    }
}

/// Encodes `img` as PNG and writes it to `path` atomically.
pub(super) fn write_png(path: &Path, img: image::DynamicImage) -> Result<()> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .map_err(|e| Error::Write { path: path.to_path_buf(), error: std::io::Error::other(e.to_string()) })?;
    write_atomic(path, &out.into_inner())
}

//! One estimate from end to end: scene → mask M → points A and B → scorer → search. The CLI
//! and the app call this; each stage lives in its own module.

mod load;
pub mod new_scene;

pub use load::{edit_scene_file, load_scene, resolve, save_new_scene, scene_from_toml_str};

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::DVec3;

use crate::base::images::LinearImage;
use crate::base::{angle_between, azimuth_elevation_deg};
use crate::mask::{self, ObjectRegion, Polarity, PreprocessReport, Selection, ShadowMask};
use crate::report::result::{InitialLight, Params, PoseInfo, ResultFile, Seconds, TruthLight, UMBRA_UNUSED_PARAMS};
use crate::scene::camera::Camera;
use crate::scene::{is_photo_mask, Scene, PHOTO_MASK, PHOTO_VARIANT_PREFIX};
use crate::search::bound;
use crate::search::candidates::shadow_points;
use crate::search::{
    estimate_thesis, estimate_umbra, Estimate, Method, Observer, SearchParams, UmbraOptions, UmbraView,
};
use crate::shadow::{CpuScorer, GpuScorer, Scorer, SoftScorer, DEFAULT_SUBROWS};
use crate::warning::Warning;
use crate::{Error, Result};

/// Which pixel value marks shadow, as `--mask-polarity` and `[inputs] mask_polarity` say.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum PolarityChoice {
    /// The scene's `mask_polarity` (white by default).
    #[default]
    #[cfg_attr(feature = "cli", value(skip))]
    Scene,
    White,
    Black,
    /// The polarity whose shadow class touches the object and covers less of the image.
    Auto,
}

impl PolarityChoice {
    pub fn parse(name: &str) -> Option<PolarityChoice> {
        match name {
            "white" => Some(PolarityChoice::White),
            "black" => Some(PolarityChoice::Black),
            "auto" => Some(PolarityChoice::Auto),
            _ => None,
        }
    }
}

/// Options of `prepare` that come from the command line or the app.
#[derive(Debug, Clone, Default)]
pub struct PrepareOptions {
    pub polarity: PolarityChoice,
}

/// Which scorer scores the directions (`--scorer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ScorerChoice {
    Cpu,
    Gpu,
    /// A hardware GPU when there is one and the job repays its start-up, else the CPU.
    #[default]
    Auto,
}

impl ScorerChoice {
    pub fn parse(name: &str) -> Option<ScorerChoice> {
        match name {
            "cpu" => Some(ScorerChoice::Cpu),
            "gpu" => Some(ScorerChoice::Gpu),
            "auto" => Some(ScorerChoice::Auto),
            _ => None,
        }
    }

    /// The name `--scorer` and plan files use.
    pub fn name(self) -> &'static str {
        match self {
            ScorerChoice::Cpu => "cpu",
            ScorerChoice::Gpu => "gpu",
            ScorerChoice::Auto => "auto",
        }
    }
}

/// Below this many directions `--scorer auto` stays on the CPU: the CPU scores about a million
/// directions a second on two cores, and finding and opening a GPU (loading the Vulkan drivers,
/// compiling the shader) costs 0.1–0.3 s, so a smaller job would finish later on the GPU.
pub const AUTO_GPU_MIN_DIRECTIONS: u64 = 2_000_000;

/// Everything an estimate needs that does not depend on the search parameters.
pub struct Prepared {
    pub scene: Scene,
    /// The mask's name (from `[inputs.masks]`, "mask", or the path given).
    pub mask_name: String,
    pub mask_path: PathBuf,
    /// The camera in the mask's pixels (the scene's camera cropped to `mask_region`).
    pub camera: Camera,
    pub mask: ShadowMask,
    pub preprocess: PreprocessReport,
    /// Object points A and shadow points B.
    pub a: Vec<DVec3>,
    pub b: Vec<DVec3>,
    /// The CPU reference scorer (always there: overlays and bitmaps come from it).
    pub scorer: CpuScorer,
    /// The GPU scorer, when chosen with `use_scorer`.
    pub gpu: Option<GpuScorer>,
    /// umbra's method's continuous scorer: M plus the foreground's other sizeable components
    /// (`mask::with_sizeable_components`), pixels under the object don't-care.
    pub soft: SoftScorer,
    /// The estimator's gray confidence in [0, 1] (polarity-corrected), for
    /// `UmbraOptions::confidence`.
    pub confidence: Vec<f32>,
    pub seconds_preprocess: f64,
    /// The polarity the mask was read with (after `--mask-polarity auto`, the one it chose).
    pub polarity: Polarity,
    /// Why `auto` chose it (None when the polarity was given).
    pub polarity_note: Option<String>,
    /// The object's image and footprint in the mask, and the rule's reach.
    pub object_region: ObjectRegion,
    /// What each method keeps of the mask.
    pub selection_thesis: Selection,
    pub selection_umbra: Selection,
    /// The input's warnings (mask and object checks); `warnings_after` adds the answer's.
    pub warnings: Vec<Warning>,
    pub pose: PoseInfo,
}

impl Prepared {
    /// Selects the scorer the search uses for a job of `directions` directions. `Gpu` takes
    /// any adapter (software ones too) and fails when there is none; `Auto` takes a hardware
    /// GPU when there is one and the job has at least `AUTO_GPU_MIN_DIRECTIONS`, else the CPU.
    /// Returns the chosen scorer's name, for the result's `params.scorer`.
    pub fn use_scorer(&mut self, choice: ScorerChoice, directions: u64) -> Result<&'static str> {
        let choice = match choice {
            ScorerChoice::Auto if directions < AUTO_GPU_MIN_DIRECTIONS => ScorerChoice::Cpu,
            other => other,
        };
        self.gpu = match choice {
            ScorerChoice::Cpu => None,
            ScorerChoice::Gpu => Some(
                GpuScorer::new(&self.camera, &self.scene.mesh, &self.mask.pixels, false)
                    .map_err(|e| Error::input("command line", "--scorer", format!("gpu: {e}")))?,
            ),
            ScorerChoice::Auto => GpuScorer::new(&self.camera, &self.scene.mesh, &self.mask.pixels, true).ok(),
        };
        Ok(self.search_scorer().name())
    }

    /// The scorer the search uses.
    pub fn search_scorer(&self) -> &dyn Scorer {
        match &self.gpu {
            Some(g) => g,
            None => &self.scorer,
        }
    }
}

/// Loads the mask chosen by `mask_choice` (see `Scene::mask_path`), preprocesses it, and
/// prepares points and scorer, with the scene's polarity.
pub fn prepare(scene: Scene, mask_choice: Option<&str>) -> Result<Prepared> {
    prepare_with(scene, mask_choice, &PrepareOptions::default())
}

/// `prepare` with options from the command line or the app.
pub fn prepare_with(scene: Scene, mask_choice: Option<&str>, options: &PrepareOptions) -> Result<Prepared> {
    let started = Instant::now();
    let (mask_name, mask_path) = scene.mask_path(mask_choice)?;
    if is_photo_mask(&mask_name) {
        // The mask from the photos is in the frame's pixels, white where shadow.
        let input = photo_input(&scene, &mask_name)?;
        let photo = photo_mask_from(&scene, &input)?;
        return prepare_photo_mask(scene, mask_name, mask_path, input.photo_field, photo, started);
    }
    let field = match scene.inputs.masks.iter().find(|(n, _)| *n == mask_name) {
        Some((n, _)) if mask_choice.is_some() => format!("inputs.masks.{n}"),
        _ if mask_choice.is_some() && Some(&mask_path) != scene.inputs.mask.as_ref() => "--mask".to_string(),
        _ => "inputs.mask".to_string(),
    };
    if field != "--mask" {
        crate::scene::check_input_exists(&scene.path, &scene.dir, &mask_path, &field)?;
    }
    let gray = mask::load_gray(&mask_path, &field)?;
    prepare_gray(scene, mask_name, mask_path, field, MaskImage { gray, fraction: None }, options, started)
}

/// The band around the object's image that the photo masks do not measure but fill from the
/// neighbours, pixels: the pose's uncertainty and the object's anti-aliased outline.
pub const PHOTO_OBJECT_MARGIN_PX: u32 = 2;

/// The photos a photo mask is extracted from, as `photo_input` resolves a mask choice: the
/// photo with the object, the reference without it (None: the photo alone, the single route),
/// how their values relate to light, and the scene fields they came from, for messages.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoInput {
    pub photo: PathBuf,
    pub reference: Option<PathBuf>,
    pub transfer: crate::base::images::Transfer,
    /// "inputs.frame_with_object", or "inputs.photos.NAME.frame_with_object".
    pub photo_field: String,
    /// "inputs.frame", or "inputs.photos.NAME.frame".
    pub reference_field: String,
}

/// The photos of the photo mask `choice`: `photo` is `[inputs] frame_with_object` against
/// `[inputs] frame` in `[camera] transfer`; `photo:NAME` is `[inputs.photos.NAME]`, in its own
/// `transfer` or the camera's.
pub fn photo_input(scene: &Scene, choice: &str) -> Result<PhotoInput> {
    if let Some(name) = choice.strip_prefix(PHOTO_VARIANT_PREFIX) {
        let v = scene.photo_variant(name)?;
        let field = |key: &str| format!("inputs.photos.{name}.{key}");
        return Ok(PhotoInput {
            photo: v.frame_with_object.clone(),
            reference: v.frame.clone(),
            transfer: v.transfer.unwrap_or(scene.transfer),
            photo_field: field("frame_with_object"),
            reference_field: field("frame"),
        });
    }
    if choice != PHOTO_MASK {
        return Err(Error::input(&scene.path, "--mask", format!("{choice:?} is not a mask from the photos")));
    }
    let Some(photo) = &scene.inputs.frame_with_object else {
        return Err(Error::input(
            &scene.path,
            "inputs.frame_with_object",
            "--mask photo needs [inputs] frame_with_object",
        ));
    };
    Ok(PhotoInput {
        photo: photo.clone(),
        reference: scene.inputs.frame.clone(),
        transfer: scene.transfer,
        photo_field: "inputs.frame_with_object".into(),
        reference_field: "inputs.frame".into(),
    })
}

/// The shadow mask extracted from the scene's photos (`--mask photo`, `umbra mask`): the pair
/// route, `frame_with_object` against `frame`, or, without `frame`, the single route on
/// `frame_with_object` alone; in linear light (`[camera] transfer`).
pub fn photo_mask(scene: &Scene) -> Result<mask::photo::PhotoMask> {
    photo_mask_from(scene, &photo_input(scene, PHOTO_MASK)?)
}

/// The shadow mask extracted from the photos `input` (see `photo_input`): the pair route with
/// a reference, the single route without.
pub fn photo_mask_from(scene: &Scene, input: &PhotoInput) -> Result<mask::photo::PhotoMask> {
    let field = input.photo_field.as_str();
    crate::scene::check_input_exists(&scene.path, &scene.dir, &input.photo, field)?;
    if let Some(reference) = &input.reference {
        crate::scene::check_input_exists(&scene.path, &scene.dir, reference, &input.reference_field)?;
    }
    let photo_path = &input.photo;
    // Both photos are decoded at once (decoding is most of the extraction's time).
    let (photo, reference) = rayon::join(
        || LinearImage::read(photo_path, field, input.transfer),
        || input.reference.as_ref().map(|path| LinearImage::read(path, &input.reference_field, input.transfer)),
    );
    let photo = photo?;
    let reference = reference.transpose()?;
    let reference = reference.as_ref().zip(input.reference.as_deref());
    photo_mask_of_images(scene, &photo, photo_path, field, reference, None).map(|(mask, _)| mask)
}

/// The shadow mask of photos already decoded (a video's frame): `photo`, named `photo_path`
/// and `field` in messages, against the reference photo and its name (the pair route), else
/// alone (the single route), climbing from `seed` when one is given
/// (`mask::photo_single::extract_single_from`). With the single route, the light its contrast
/// pointed to comes back too.
pub fn photo_mask_of_images(
    scene: &Scene,
    photo: &LinearImage,
    photo_path: &Path,
    field: &str,
    reference: Option<(&LinearImage, &Path)>,
    seed: Option<DVec3>,
) -> Result<(mask::photo::PhotoMask, Option<mask::photo_single::ContrastLight>)> {
    let camera = &scene.camera;
    if (photo.width, photo.height) != (camera.width, camera.height) {
        return Err(Error::input(
            &photo_path,
            field,
            format!(
                "the photo is {} × {} pixels but camera.image_size is {} × {}",
                photo.width, photo.height, camera.width, camera.height
            ),
        ));
    }
    let empty = vec![false; camera.width as usize * camera.height as usize];
    let probe = CpuScorer::new(camera, &scene.mesh, &empty);
    let object = probe.object_image().to_vec();
    let widened = mask::dilate(&object, camera.width as usize, camera.height as usize, PHOTO_OBJECT_MARGIN_PX as usize);
    let margin: Vec<bool> = widened.iter().zip(&object).map(|(&w, &o)| w && !o).collect();
    let Some((reference, reference_path)) = reference else {
        let marker = marker_image(camera, scene.marker.size);
        return mask::photo_single::extract_single_from(photo, &object, &margin, &marker, &probe, seed)
            .map(|(mask, found)| (mask, Some(found)))
            .map_err(|message| Error::input(photo_path, field, format!("{message} (the single-photo route)")));
    };
    mask::photo::extract_pair(photo, reference, &object, &margin)
        .map(|mask| (mask, None))
        .map_err(|message| Error::input(photo_path, field, format!("{message} (against {})", reference_path.display())))
}

/// `prepare_with` on a mask extracted from photos (`photo_mask_of_images`), in the frame's
/// pixels, white where shadow; `mask_path` and `field` name it in messages and the result.
pub fn prepare_photo_mask(
    mut scene: Scene,
    mask_name: String,
    mask_path: PathBuf,
    field: String,
    photo: mask::photo::PhotoMask,
    started: Instant,
) -> Result<Prepared> {
    scene.inputs.mask_region = None;
    let options = PrepareOptions { polarity: PolarityChoice::White };
    let image = MaskImage { gray: photo.binary, fraction: Some(photo.soft) };
    let mut prepared = prepare_gray(scene, mask_name, mask_path, field, image, &options, started)?;
    prepared.selection_thesis.photo = Some(photo.report.clone());
    prepared.selection_umbra.photo = Some(photo.report);
    Ok(prepared)
}

/// `prepare_with` on a mask already in memory (a program's or a notebook's array): `mask_path`
/// and `field` only name it in messages and the result file.
pub fn prepare_from_gray(
    scene: Scene,
    mask_label: &str,
    gray: image::GrayImage,
    options: &PrepareOptions,
) -> Result<Prepared> {
    let field = "mask".to_string();
    let image = MaskImage { gray, fraction: None };
    prepare_gray(scene, mask_label.to_string(), PathBuf::from(mask_label), field, image, options, Instant::now())
}

/// A mask as `prepare_gray` takes it: its gray values and, for the mask extracted from the
/// photos, the fraction of shadow per pixel (0–255) in the same pixels.
struct MaskImage {
    gray: image::GrayImage,
    fraction: Option<image::GrayImage>,
}

fn prepare_gray(
    mut scene: Scene,
    mask_name: String,
    mask_path: PathBuf,
    field: String,
    image: MaskImage,
    options: &PrepareOptions,
    started: Instant,
) -> Result<Prepared> {
    let MaskImage { gray, fraction } = image;
    let (w, h) = gray.dimensions();
    let camera = match scene.inputs.mask_region {
        Some(region) => scene.camera.cropped(region, (w, h)),
        None => {
            if (w, h) != (scene.camera.width, scene.camera.height) {
                return Err(Error::input(
                    &mask_path,
                    field,
                    format!(
                        "the mask is {w} × {h} pixels but camera.image_size is {} × {}{}; \
                         resize it or declare inputs.mask_region",
                        scene.camera.width,
                        scene.camera.height,
                        crate::base::images::unrotated_hint(
                            scene.inputs.frame.as_deref().or(scene.inputs.frame_with_object.as_deref()),
                            w,
                            h,
                            scene.camera.width,
                            scene.camera.height
                        )
                    ),
                ));
            }
            scene.camera
        }
    };
    match options.polarity {
        PolarityChoice::White => scene.inputs.mask_black = false,
        PolarityChoice::Black => scene.inputs.mask_black = true,
        PolarityChoice::Scene | PolarityChoice::Auto => {}
    }
    // Lens distortion (only where declared): the mask is resampled into the pinhole image.
    let gray = match &scene.distortion {
        Some(d) => {
            let outside = if scene.inputs.mask_black { 255 } else { 0 };
            crate::scene::lens::undistort_mask(&gray, &scene.camera, scene.inputs.mask_region, d, outside)
        }
        None => gray,
    };
    let a = scene.mesh.object_points();
    if !a.iter().any(|p| p.z > 0.0) {
        return Err(Error::input(
            &scene.path,
            "object",
            "the object has no point above the marker plane (zero height): it casts no shadow to find a light from",
        ));
    }
    // The object's image and footprint (its shadow with the light at the zenith) in the mask's
    // pixels: the physics the component rule tests against.
    let object_region = {
        let empty = vec![false; w as usize * h as usize];
        let probe = CpuScorer::new(&camera, &scene.mesh, &empty);
        let marker = marker_image(&camera, scene.marker.size);
        ObjectRegion::with_bridge(w, h, probe.object_image(), &probe.cast_shadow(DVec3::Z), &marker)
    };
    let mut polarity_note = None;
    if options.polarity == PolarityChoice::Auto {
        let (chosen, looks) = mask::checks::choose_polarity(&gray, &object_region);
        scene.inputs.mask_black = chosen == Polarity::Black;
        let say = |l: &mask::checks::PolarityLook| {
            format!(
                "{} covers {:.1} % and {} the object",
                l.polarity.name(),
                l.coverage * 100.0,
                if l.touches_object { "touches" } else { "does not touch" }
            )
        };
        polarity_note =
            Some(format!("--mask-polarity auto chose {} ({}; {})", chosen.name(), say(&looks[0]), say(&looks[1])));
    }
    let polarity = if scene.inputs.mask_black { Polarity::Black } else { Polarity::White };
    let pre = mask::preprocess_near(&gray, polarity, Some(&object_region), &mask_path, &field)?;
    let label = format!("{} ({})", mask_name, mask_path.display());
    let mut warnings = scene.warnings.clone();
    warnings.extend(mask::checks::mask_warnings(&pre.report, polarity, &label));
    if let Some(w) = object_outside_image(&scene) {
        warnings.push(w);
    }
    warnings.extend(intrinsics_warning(&scene));
    let b = shadow_points(&camera, &pre.mask.pixels);
    if b.is_empty() {
        return Err(Error::input(&mask_path, field, "no shadow pixel of the mask sees the marker plane"));
    }
    let scorer = CpuScorer::new(&camera, &scene.mesh, &pre.mask.pixels);
    let (umbra_mask, selection_umbra) = pre.umbra_mask(mask::SIZEABLE_FRACTION);
    let selection_thesis = pre.thesis_selection();
    // With a fraction of shadow (the photo route, in the frame's pixels: not with lens
    // distortion, whose resampling the thresholded mask alone went through), umbra's method
    // scores against it over the kept components and the penumbra around them: a straight edge
    // along a pixel row whose pixels are half in shadow is then half in, not all in or all out.
    let fraction = fraction.filter(|_| scene.distortion.is_none());
    let (weights, confidence): (Vec<f32>, Vec<f32>) = match &fraction {
        Some(f) => {
            let near = mask::dilate(&umbra_mask, w as usize, h as usize, PHOTO_OBJECT_MARGIN_PX as usize);
            let weights =
                f.pixels().zip(&near).map(|(p, &n)| if n { f32::from(p.0[0]) / 255.0 } else { 0.0 }).collect();
            (weights, mask::confidence(f, Polarity::White))
        }
        None => (umbra_mask.iter().map(|&m| m as u8 as f32).collect(), mask::confidence(&gray, polarity)),
    };
    let soft = SoftScorer::new(&scorer, &scene.mesh, &weights, DEFAULT_SUBROWS);
    let pose = PoseInfo::of(&scene);
    Ok(Prepared {
        scene,
        mask_name,
        mask_path,
        camera,
        mask: pre.mask,
        preprocess: pre.report,
        a,
        b,
        scorer,
        gpu: None,
        soft,
        confidence,
        seconds_preprocess: started.elapsed().as_secs_f64(),
        polarity,
        polarity_note,
        object_region,
        selection_thesis,
        selection_umbra,
        warnings,
        pose,
    })
}

/// The marker's square (side `size`, centred on the origin) in the camera's pixels, row-major;
/// empty when a corner lies behind the camera.
fn marker_image(camera: &Camera, size: f64) -> Vec<bool> {
    let h = size / 2.0;
    let corners: Option<Vec<glam::DVec2>> =
        [(-h, -h), (h, -h), (h, h), (-h, h)].iter().map(|&(x, y)| camera.project(DVec3::new(x, y, 0.0))).collect();
    let Some(c) = corners else { return Vec::new() };
    let (w, hgt) = (camera.width as usize, camera.height as usize);
    let mut out = vec![false; w * hgt];
    let (x0, x1) =
        (c.iter().map(|p| p.x).fold(f64::INFINITY, f64::min), c.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max));
    let (y0, y1) =
        (c.iter().map(|p| p.y).fold(f64::INFINITY, f64::min), c.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max));
    let clamp = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n);
    // A convex quad: a pixel centre is inside when it lies on the same side of all four edges.
    for y in clamp(y0, hgt)..clamp(y1 + 1.0, hgt) {
        for x in clamp(x0, w)..clamp(x1 + 1.0, w) {
            let p = glam::DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let sides: Vec<f64> = (0..4).map(|i| (c[(i + 1) % 4] - c[i]).perp_dot(p - c[i])).collect();
            out[y * w + x] = sides.iter().all(|&s| s >= 0.0) || sides.iter().all(|&s| s <= 0.0);
        }
    }
    out
}

/// [`crate::warning::code::INTRINSICS_FROM_EXIF`] for a scene whose K comes from the frame's
/// EXIF focal length.
pub fn intrinsics_warning(scene: &Scene) -> Option<Warning> {
    (scene.intrinsics == crate::scene::pose_report::IntrinsicsSource::Exif).then(|| {
        Warning::new(
            crate::warning::code::INTRINSICS_FROM_EXIF,
            format!(
                "K comes from the frame's EXIF focal length (f = {:.1} px, principal point at the centre); \
                 a calibration ([camera] calibration) is better: see docs/calibration.md",
                scene.camera.k.x_axis.x
            ),
        )
    })
}

/// Part of the object outside the image (of the scene's camera, not the mask's crop): a vertex
/// projects outside it or lies behind the camera. The mask cannot show the shadow next to the
/// part that is out of view.
pub fn object_outside_image(scene: &Scene) -> Option<Warning> {
    let camera = &scene.camera;
    let (w, h) = (camera.width as f64, camera.height as f64);
    let vertices = &scene.mesh.vertices;
    let outside = vertices
        .iter()
        .filter(|&&p| match camera.project(p) {
            Some(q) => !(q.x >= 0.0 && q.y >= 0.0 && q.x <= w && q.y <= h),
            None => true,
        })
        .count();
    (outside > 0).then(|| {
        Warning::new(
            crate::warning::code::OBJECT_OUTSIDE_IMAGE,
            format!(
                "{} of the object's {} vertices lie outside the {}×{} image: its shadow may be cut off by the \
                 border, and the mask cannot show it",
                outside,
                vertices.len(),
                camera.width,
                camera.height
            ),
        )
    })
}

/// The final IoU below this raises `low_iou`: about the thesis's mean IoU on a shadow
/// network's masks (0.56, Table 5), where answers are typically 10–25° off.
pub const LOW_IOU: f64 = 0.5;
/// More than this fraction of the answer's cast shadow outside the image raises
/// `shadow_outside_image`.
pub const SHADOW_OUTSIDE_FRACTION: f64 = 0.5;

/// The warnings of an answer: the input's (from `prepare`) plus `low_iou` and
/// `shadow_outside_image` for the light found.
pub fn warnings_after(prepared: &Prepared, light: DVec3, iou: f64) -> Vec<Warning> {
    let mut out = prepared.warnings.clone();
    if iou < LOW_IOU {
        out.push(Warning::new(
            crate::warning::code::LOW_IOU,
            format!(
                "the final IoU is {iou:.3} (below {LOW_IOU}): the mask and the best shadow disagree, so the light \
                 may be far off"
            ),
        ));
    }
    if let Some(fraction) = shadow_fraction_outside(prepared, light) {
        if fraction > SHADOW_OUTSIDE_FRACTION {
            out.push(Warning::new(
                crate::warning::code::SHADOW_OUTSIDE_IMAGE,
                format!(
                    "{:.0} % of the answer's shadow falls outside the mask's image (more than {:.0} %): only the \
                     rest was compared",
                    fraction * 100.0,
                    SHADOW_OUTSIDE_FRACTION * 100.0
                ),
            ));
        }
    }
    out
}

/// The fraction of the cast shadow of `light` (on the plane, in front of the camera) that falls
/// outside the mask's image, counted in a view three times as wide and high around it, at most
/// `WIDE_VIEW_PIXELS` pixels (a shadow running past that counts as far as it reaches, so the
/// fraction errs low). None without a shadow.
pub fn shadow_fraction_outside(prepared: &Prepared, light: DVec3) -> Option<f64> {
    const WIDE_VIEW_PIXELS: f64 = 4.0e6;
    let cam = &prepared.camera;
    let (w, h) = (cam.width as f64, cam.height as f64);
    let scale = (WIDE_VIEW_PIXELS / (9.0 * w * h)).sqrt().min(1.0);
    let size = (((3.0 * w * scale).round() as u32).max(3), ((3.0 * h * scale).round() as u32).max(3));
    let wide = cam.cropped([-w, -h, 3.0 * w, 3.0 * h], size);
    let empty = vec![false; size.0 as usize * size.1 as usize];
    let probe = CpuScorer::new(&wide, &prepared.scene.mesh, &empty);
    let cast = probe.cast_shadow(light);
    let (mut total, mut inside) = (0usize, 0usize);
    for (i, _) in cast.iter().enumerate().filter(|(_, &c)| c) {
        total += 1;
        // The pixel's center in the mask's own pixels.
        let x = (i % size.0 as usize) as f64 + 0.5;
        let y = (i / size.0 as usize) as f64 + 0.5;
        let (u, v) = (x * 3.0 * w / size.0 as f64 - w, y * 3.0 * h / size.1 as f64 - h);
        inside += (u >= 0.0 && u < w && v >= 0.0 && v < h) as usize;
    }
    (total > 0).then(|| 1.0 - inside as f64 / total as f64)
}

/// Runs the search on a prepared scene (umbra's method with its default options).
pub fn run(
    prepared: &Prepared,
    method: Method,
    params: &SearchParams,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    run_with(prepared, prepared.search_scorer(), method, params, &UmbraOptions::default(), cancel, observe)
}

/// Runs the search with a scorer of the caller's choice and umbra's method's options.
pub fn run_with(
    prepared: &Prepared,
    scorer: &dyn Scorer,
    method: Method,
    params: &SearchParams,
    umbra: &UmbraOptions,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    params.validate()?;
    let estimate = match method {
        Method::Thesis => estimate_thesis(scorer, &prepared.a, &prepared.b, params, cancel, observe)?,
        Method::Umbra => {
            let confidence;
            let soft = if umbra.confidence {
                confidence = prepared.confidence_scorer();
                &confidence
            } else {
                &prepared.soft
            };
            let view = UmbraView { scorer, soft, a: &prepared.a, b: &prepared.b };
            estimate_umbra(&[view], umbra, cancel, observe)?
        }
    };
    with_bound(prepared, method, umbra, estimate, cancel)
}

/// umbra's method warm-started at `seed` (`search::umbra::estimate_umbra_from`, first step
/// `step` radians) with its calibrated bound: a video's next frame, whose light is near the
/// last one's.
pub fn run_warm(
    prepared: &Prepared,
    umbra: &UmbraOptions,
    seed: DVec3,
    step: f64,
    cancel: &AtomicBool,
) -> Result<Estimate> {
    let view = UmbraView { scorer: prepared.search_scorer(), soft: &prepared.soft, a: &prepared.a, b: &prepared.b };
    let mut estimate = crate::search::umbra::estimate_umbra_from(&[view], umbra, seed, step, cancel)?;
    // The bound's features sweep rays round the answer; their region is the frame's region
    // (one sweep, not two as `with_bound` does for a still frame).
    let light = estimate.result.light;
    let (mut features, evaluations, region) = bound::features_with_region(
        &prepared.scorer,
        &prepared.soft,
        &prepared.mask.pixels,
        light,
        estimate.initial.light,
    );
    features.answer_offset_deg = 0.0;
    let model = bound::BoundModel::bundled().for_method(Method::Umbra);
    let mut b = bound::bound(model, features, light, &declared_for_bound(&prepared.scene));
    b.report.evaluations = evaluations;
    estimate.uncertainty = Some(region.with_bound(b));
    Ok(estimate)
}

/// What the scene declares that the calibrated bound adds: the object's size tolerance and a
/// detected pose's rotation uncertainty.
pub fn declared_for_bound(scene: &Scene) -> bound::Declared {
    bound::Declared {
        size_tolerance: scene.object.size_tolerance,
        yaw_deg: scene.object.yaw_deg,
        pose_rotation_sigma_deg: scene.pose.as_ref().and_then(|p| p.rotation_sigma_deg),
    }
}

/// Attaches the calibrated bound on the error (`search::bound`) to an estimate of `prepared`,
/// computing the near-best region first where the method has none (the thesis's). The
/// directions scored for them are counted in the region's and the bound's own `evaluations`,
/// not in the estimate's, which stays the search's (for the thesis's method: the candidates
/// and r × m × n).
pub fn with_bound(
    prepared: &Prepared,
    method: Method,
    umbra: &UmbraOptions,
    mut estimate: Estimate,
    cancel: &AtomicBool,
) -> Result<Estimate> {
    if cancel.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let light = estimate.result.light;
    let soft = &prepared.soft;
    let f = bound::continuous_score(soft);
    let region = match estimate.uncertainty.take() {
        Some(region) => region,
        None => {
            let score = f(light);
            let tolerance = umbra.tolerance_min + umbra.tolerance_gap * (1.0 - score).max(0.0);
            crate::search::uncertainty::near_best_region(&f, light, score, tolerance)
        }
    };
    // The table holds answers at the continuous score's optimum (umbra's). The thesis's answer
    // is a sample of its last cap, off that optimum by its search's own error: the features are
    // measured at the optimum next to it, and the offset is added to the radii.
    let (at, offset_evaluations) = match method {
        Method::Umbra => (light, 0),
        Method::Thesis => {
            let (optimum, _, evaluations) = crate::search::umbra::local_optimum(&f, light, 0.2f64.to_radians());
            (if f(optimum) >= f(light) { optimum } else { light }, evaluations + 2)
        }
    };
    let (mut features, evaluations) =
        bound::features(&prepared.scorer, soft, &prepared.mask.pixels, at, estimate.initial.light);
    features.answer_offset_deg = angle_between(at, light).to_degrees();
    let evaluations = evaluations + offset_evaluations;
    let model = bound::BoundModel::bundled().for_method(method);
    let mut b = bound::bound(model, features, light, &declared_for_bound(&prepared.scene));
    b.report.evaluations = evaluations;
    estimate.uncertainty = Some(region.with_bound(b));
    Ok(estimate)
}

/// One estimate from several prepared views of the same light (each with its own pose and
/// mask; `Combine::Mean`) or several masks of one view (an ensemble; `Combine::Median`, robust
/// to a minority of bad masks). umbra's method only; the first view is the reference.
pub fn run_joint(
    prepared: &[&Prepared],
    umbra: &UmbraOptions,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    let confidence: Vec<Option<SoftScorer>> =
        prepared.iter().map(|p| umbra.confidence.then(|| p.confidence_scorer())).collect();
    let views: Vec<UmbraView> = prepared
        .iter()
        .zip(&confidence)
        .map(|(p, c)| UmbraView { scorer: p.search_scorer(), soft: c.as_ref().unwrap_or(&p.soft), a: &p.a, b: &p.b })
        .collect();
    let estimate = estimate_umbra(&views, umbra, cancel, observe)?;
    // The bound of the reference view alone: more views only make the answer better.
    match prepared.first() {
        Some(first) => with_bound(first, Method::Umbra, umbra, estimate, cancel),
        None => Ok(estimate),
    }
}

impl Prepared {
    /// umbra's continuous scorer against the estimator's gray confidence.
    pub fn confidence_scorer(&self) -> SoftScorer {
        SoftScorer::new(&self.scorer, &self.scene.mesh, &self.confidence, DEFAULT_SUBROWS)
    }
}

/// What one estimate is asked for, as `umbra estimate SCENE` takes it from its flags: the
/// method (None: the scene's `[search] method`, else umbra's), a preset and explicit
/// parameters (the thesis's method only), the scorer and the mask's polarity.
#[derive(Debug, Clone, Default)]
pub struct EstimateRequest {
    pub method: Option<Method>,
    pub preset: Option<String>,
    pub alpha_deg: Option<f64>,
    pub r: Option<u32>,
    pub s: Option<u32>,
    pub m: Option<u32>,
    pub n: Option<u32>,
    pub scorer: ScorerChoice,
    pub polarity: PolarityChoice,
}

impl EstimateRequest {
    /// The method, from the request, then the scene's `[search]`, then the default.
    pub fn method(&self, scene: &Scene) -> Result<Method> {
        if let Some(method) = self.method {
            return Ok(method);
        }
        match &scene.search.method {
            None => Ok(Method::default()),
            Some(name) => Method::parse(name).ok_or_else(|| {
                Error::input(
                    &scene.path,
                    "search.method",
                    format!("unknown method {name:?} (known: {})", crate::search::METHOD_NAMES.join(", ")),
                )
            }),
        }
    }

    /// The thesis-only parameters given (`preset`, `alpha_deg`, `r`, `s`, `m`, `n`, in that
    /// order); the command line names them as flags (`--alpha-deg`, …).
    pub fn thesis_only_given(&self) -> Vec<&'static str> {
        [
            ("preset", self.preset.is_some()),
            ("alpha_deg", self.alpha_deg.is_some()),
            ("r", self.r.is_some()),
            ("s", self.s.is_some()),
            ("m", self.m.is_some()),
            ("n", self.n.is_some()),
        ]
        .iter()
        .filter(|(_, given)| *given)
        .map(|(name, _)| *name)
        .collect()
    }

    /// Search parameters: the defaults, then the scene's `[search]`, then the preset, then the
    /// explicit values; refused for umbra's method, which does not use them.
    pub fn params(&self, scene: &Scene, method: Method) -> Result<SearchParams> {
        let given = self.thesis_only_given();
        if method == Method::Umbra && !given.is_empty() {
            return Err(Error::input(
                "command line",
                given[0],
                format!("{} only applies to the thesis's method (method thesis)", given.join(", ")),
            ));
        }
        let params = self.layered(scene)?;
        params.validate()?;
        Ok(params)
    }

    /// The layering of `params` without its checks: the defaults, the scene's `[search]`, the
    /// preset (an unknown name is an error), the explicit values.
    pub fn layered(&self, scene: &Scene) -> Result<SearchParams> {
        let preset = match &self.preset {
            Some(name) => Some(crate::search::presets::by_name(name).ok_or_else(|| {
                Error::input("command line", "preset", format!("unknown preset {name:?} (fast, default, precise)"))
            })?),
            None => None,
        };
        let d = SearchParams::default();
        let f = &scene.search;
        let p = preset.map(|p| p.params);
        Ok(SearchParams {
            alpha_deg: self.alpha_deg.or(p.map(|p| p.alpha_deg)).or(f.alpha_deg).unwrap_or(d.alpha_deg),
            r: self.r.or(p.map(|p| p.r)).or(f.r).unwrap_or(d.r),
            s: self.s.or(p.map(|p| p.s)).or(f.s).unwrap_or(d.s),
            m: self.m.or(p.map(|p| p.m)).or(f.m).unwrap_or(d.m),
            n: self.n.or(p.map(|p| p.n)).or(f.n).unwrap_or(d.n),
        })
    }
}

/// One estimate of a prepared view, as `umbra estimate --json` writes it (what the Python
/// package returns): the method and parameters of `request`, umbra's default options.
pub fn estimate_result(
    prepared: &mut Prepared,
    request: &EstimateRequest,
    cancel: &AtomicBool,
) -> Result<crate::report::result::ResultFile> {
    let started = Instant::now();
    let method = request.method(&prepared.scene)?;
    let params = request.params(&prepared.scene, method)?;
    let total = prepared.a.len() as u64 * prepared.b.len() as u64 + params.refine_evaluations();
    let scorer = prepared.use_scorer(request.scorer, total)?;
    let estimate = run(prepared, method, &params, cancel, &mut |_| {})?;
    let seconds = started.elapsed().as_secs_f64() + prepared.seconds_preprocess;
    Ok(result_file(prepared, method, &params, scorer, &estimate, seconds))
}

/// The scene file's own R and t beside a pose solved from the marker.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SceneDifference {
    /// The scene file's R and t.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
    pub rotation_error_deg: f64,
    /// |t − t_scene| / |t_scene|, percent.
    pub translation_error_percent: f64,
}

/// What `umbra pose --json` writes (and the Python package's `umbra.pose` returns).
#[derive(Debug, Clone, serde::Serialize)]
pub struct PoseFile {
    pub schema: u32,
    pub umbra_version: &'static str,
    pub scene: String,
    #[serde(flatten)]
    pub report: crate::scene::pose_report::PoseReport,
    /// Present when the scene file gives R and t too.
    pub scene_pose: Option<SceneDifference>,
    /// What the scene and its marker raised (`implausible_size`, `marker_family_ambiguous` …),
    /// as `umbra pose` prints them on stderr.
    pub warnings: Vec<Warning>,
}

/// The camera pose from the scene's marker: the scene's own solved pose when its file gave no
/// R and t; otherwise solved anyway (clicked corners, else the detected marker) and compared
/// with the file's.
pub fn pose_file(scene: &Scene) -> Result<PoseFile> {
    let (report, difference) = match &scene.pose {
        Some(r) => (r.clone(), None),
        None => {
            let report = crate::pose::solve_scene_pose(&crate::pose::PoseInputs {
                scene_file: &scene.path,
                scene_dir: &scene.dir,
                k: scene.camera.k,
                intrinsics: scene.intrinsics,
                transfer: scene.transfer,
                width: scene.camera.width,
                height: scene.camera.height,
                distortion: scene.distortion.as_ref(),
                marker: &scene.marker,
                frame: scene.inputs.frame.as_deref().or(scene.inputs.frame_with_object.as_deref()),
                frame_field: if scene.inputs.frame.is_some() { "inputs.frame" } else { "inputs.frame_with_object" },
            })?;
            let (r, t) = (report.rotation(), report.translation());
            let m = scene.camera.r.transpose() * r;
            let axis = DVec3::new(m.y_axis.z - m.z_axis.y, m.z_axis.x - m.x_axis.z, m.x_axis.y - m.y_axis.x);
            let trace = m.x_axis.x + m.y_axis.y + m.z_axis.z;
            let diff = SceneDifference {
                r: crate::base::mat3_rows(scene.camera.r),
                t: scene.camera.t.to_array(),
                rotation_error_deg: axis.length().atan2(trace - 1.0).to_degrees(),
                translation_error_percent: (t - scene.camera.t).length() / scene.camera.t.length() * 100.0,
            };
            (report, Some(diff))
        }
    };
    Ok(PoseFile {
        schema: 1,
        umbra_version: env!("CARGO_PKG_VERSION"),
        scene: scene.path.display().to_string(),
        report,
        scene_pose: difference,
        warnings: scene.warnings.clone(),
    })
}

/// The result file of an estimate; `seconds_total` is the whole command, loading included.
pub fn result_file(
    prepared: &Prepared,
    method: Method,
    params: &SearchParams,
    scorer: &str,
    estimate: &Estimate,
    seconds_total: f64,
) -> ResultFile {
    let light = estimate.result.light;
    let (azimuth_deg, elevation_deg) = azimuth_elevation_deg(light);
    let truth = prepared.scene.truth.as_ref();
    ResultFile {
        schema: 1,
        umbra_version: env!("CARGO_PKG_VERSION"),
        scene: prepared.scene.path.display().to_string(),
        mask: prepared.mask_path.display().to_string(),
        method: method.name(),
        light: light.to_array(),
        light_camera: (prepared.camera.r * light).to_array(),
        azimuth_deg,
        elevation_deg,
        iou: estimate.result.counts.iou(),
        initial: InitialLight { light: estimate.initial.light.to_array(), iou: estimate.initial.counts.iou() },
        truth: truth.map(|t| TruthLight { light: t.light.to_array(), kind: t.kind.as_str() }),
        angle_to_truth_deg: truth.map(|t| angle_between(light, t.light).to_degrees()),
        initial_angle_to_truth_deg: truth.map(|t| angle_between(estimate.initial.light, t.light).to_degrees()),
        evaluations: estimate.evaluations,
        seconds: Seconds {
            total: seconds_total,
            preprocess: prepared.seconds_preprocess,
            candidates: estimate.seconds_candidates,
            refine: estimate.seconds_refine,
        },
        params: Params {
            alpha_deg: params.alpha_deg,
            r: params.r,
            s: params.s,
            m: params.m,
            n: params.n,
            scorer: scorer.to_string(),
            unused: match method {
                Method::Thesis => Vec::new(),
                Method::Umbra => UMBRA_UNUSED_PARAMS.to_vec(),
            },
        },
        uncertainty: estimate.uncertainty.clone(),
        views: None,
        combine: None,
        warnings: warnings_after(prepared, light, estimate.result.counts.iou()),
        pose: prepared.pose.clone(),
        mask_preprocessing: match method {
            Method::Thesis => prepared.selection_thesis.clone(),
            Method::Umbra => prepared.selection_umbra.clone(),
        },
    }
}

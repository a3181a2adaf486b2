//! One estimate from end to end: scene → mask M → points A and B → scorer → search. The CLI
//! and the app call this; each stage lives in its own module.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::DVec3;

use crate::mask::{self, Polarity, PreprocessReport, ShadowMask};
use crate::scene::camera::Camera;
use crate::scene::Scene;
use crate::search::candidates::shadow_points;
use crate::search::{estimate_thesis, estimate_umbra, Estimate, Observer, SearchParams, UmbraOptions, UmbraView};
use crate::shadow::{CpuScorer, GpuScorer, Scorer, SoftScorer, DEFAULT_SUBROWS};
use crate::{Error, Result};

/// Methods `--method` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// The thesis's method exactly (DESIGN.md): the baseline.
    Thesis,
    /// umbra's own method (README, "umbra's method"): global stage, continuous score and
    /// optimizer, near-best region. The default.
    #[default]
    Umbra,
}

/// The names `--method` accepts, the default first.
pub const METHOD_NAMES: &[&str] = &["umbra", "thesis"];

impl Method {
    pub fn parse(name: &str) -> Option<Method> {
        match name {
            "thesis" => Some(Method::Thesis),
            "umbra" => Some(Method::Umbra),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Method::Thesis => "thesis",
            Method::Umbra => "umbra",
        }
    }
}

/// Which scorer scores the directions (`--scorer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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
/// prepares points and scorer.
pub fn prepare(scene: Scene, mask_choice: Option<&str>) -> Result<Prepared> {
    let started = Instant::now();
    let (mask_name, mask_path) = scene.mask_path(mask_choice)?;
    let field = match scene.inputs.masks.iter().find(|(n, _)| *n == mask_name) {
        Some((n, _)) if mask_choice.is_some() => format!("inputs.masks.{n}"),
        _ if mask_choice.is_some() && mask_path != scene.inputs.mask => "--mask".to_string(),
        _ => "inputs.mask".to_string(),
    };
    let gray = mask::load_gray(&mask_path, &field)?;
    let (w, h) = gray.dimensions();
    let camera = match scene.inputs.mask_region {
        Some(region) => scene.camera.cropped(region, (w, h)),
        None => {
            if (w, h) != (scene.camera.width, scene.camera.height) {
                return Err(Error::input(
                    &mask_path,
                    field,
                    format!(
                        "the mask is {w} × {h} pixels but camera.image_size is {} × {}; \
                         resize it or declare inputs.mask_region",
                        scene.camera.width, scene.camera.height
                    ),
                ));
            }
            scene.camera
        }
    };
    // Lens distortion (only where declared): the mask is resampled into the pinhole image.
    let gray = match &scene.distortion {
        Some(d) => {
            let outside = if scene.inputs.mask_black { 255 } else { 0 };
            crate::pose::intrinsics::undistort_mask(&gray, &scene.camera, scene.inputs.mask_region, d, outside)
        }
        None => gray,
    };
    let polarity = if scene.inputs.mask_black { Polarity::Black } else { Polarity::White };
    let (mask, preprocess) = mask::preprocess(&gray, polarity, &mask_path, &field)?;
    let a = scene.mesh.object_points();
    if !a.iter().any(|p| p.z > 0.0) {
        return Err(Error::input(
            &scene.path,
            "object",
            "the object has no point above the marker plane (zero height): it casts no shadow to find a light from",
        ));
    }
    let b = shadow_points(&camera, &mask.pixels);
    if b.is_empty() {
        return Err(Error::input(&mask_path, field, "no shadow pixel of the mask sees the marker plane"));
    }
    let scorer = CpuScorer::new(&camera, &scene.mesh, &mask.pixels);
    let umbra_mask =
        mask::with_sizeable_components(&gray, polarity, preprocess.otsu_level, &mask, mask::SIZEABLE_FRACTION);
    let weights: Vec<f32> = umbra_mask.iter().map(|&m| m as u8 as f32).collect();
    let soft = SoftScorer::new(&scorer, &scene.mesh, &weights, DEFAULT_SUBROWS);
    let confidence = mask::confidence(&gray, polarity);
    Ok(Prepared {
        scene,
        mask_name,
        mask_path,
        camera,
        mask,
        preprocess,
        a,
        b,
        scorer,
        gpu: None,
        soft,
        confidence,
        seconds_preprocess: started.elapsed().as_secs_f64(),
    })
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
    match method {
        Method::Thesis => estimate_thesis(scorer, &prepared.a, &prepared.b, params, cancel, observe),
        Method::Umbra => {
            let confidence;
            let soft = if umbra.confidence {
                confidence = prepared.confidence_scorer();
                &confidence
            } else {
                &prepared.soft
            };
            let view = UmbraView { scorer, soft, a: &prepared.a, b: &prepared.b };
            estimate_umbra(&[view], umbra, cancel, observe)
        }
    }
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
    estimate_umbra(&views, umbra, cancel, observe)
}

impl Prepared {
    /// umbra's continuous scorer against the estimator's gray confidence.
    pub fn confidence_scorer(&self) -> SoftScorer {
        SoftScorer::new(&self.scorer, &self.scene.mesh, &self.confidence, DEFAULT_SUBROWS)
    }
}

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
use crate::search::{estimate_thesis, Estimate, Observer, SearchParams};
use crate::shadow::{CpuScorer, Scorer};
use crate::{Error, Result};

/// Methods `--method` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The thesis's method exactly (DESIGN.md).
    Thesis,
}

impl Method {
    pub fn parse(name: &str) -> Option<Method> {
        match name {
            "thesis" => Some(Method::Thesis),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Method::Thesis => "thesis",
        }
    }
}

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
    pub scorer: CpuScorer,
    pub seconds_preprocess: f64,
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
    let polarity = if scene.inputs.mask_black { Polarity::Black } else { Polarity::White };
    let (mask, preprocess) = mask::preprocess(&gray, polarity, &mask_path, &field)?;
    let a = scene.mesh.object_points();
    let b = shadow_points(&camera, &mask.pixels);
    if b.is_empty() {
        return Err(Error::input(&mask_path, field, "no shadow pixel of the mask sees the marker plane"));
    }
    let scorer = CpuScorer::new(&camera, &scene.mesh, &mask.pixels);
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
        seconds_preprocess: started.elapsed().as_secs_f64(),
    })
}

/// Runs the search on a prepared scene.
pub fn run(
    prepared: &Prepared,
    method: Method,
    params: &SearchParams,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    params.validate()?;
    let scorer: &dyn Scorer = &prepared.scorer;
    match method {
        Method::Thesis => estimate_thesis(scorer, &prepared.a, &prepared.b, params, cancel, observe),
    }
}

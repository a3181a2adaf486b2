//! The result file of `umbra estimate --json` (docs/formats.md). Other tools read it: fields are
//! only ever added, never renamed or dropped.

use serde::Serialize;

use super::azimuth_elevation_deg;
use crate::mask::Selection;
use crate::pipeline::{Method, PoseInfo, Prepared};
use crate::search::cap::angle_between;
use crate::search::{Estimate, SearchParams};
use crate::warning::Warning;

#[derive(Debug, Clone, Serialize)]
pub struct InitialLight {
    pub light: [f64; 3],
    pub iou: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct TruthLight {
    pub light: [f64; 3],
    pub kind: &'static str,
}

#[derive(Debug, Clone, Serialize)]
pub struct Seconds {
    pub total: f64,
    pub preprocess: f64,
    pub candidates: f64,
    pub refine: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Params {
    pub alpha_deg: f64,
    pub r: u32,
    pub s: u32,
    pub m: u32,
    pub n: u32,
    pub scorer: String,
    /// The parameters above that the method did not use (umbra's method: α, r, s, m, n; its
    /// own search has no cap grid). Empty for the thesis's method.
    pub unused: Vec<&'static str>,
}

/// The parameters umbra's method leaves unused (it has no cap grid).
pub const UMBRA_UNUSED_PARAMS: &[&str] = &["alpha_deg", "r", "s", "m", "n"];

/// Field order follows docs/formats.md.
#[derive(Debug, Clone, Serialize)]
pub struct ResultFile {
    pub schema: u32,
    pub umbra_version: &'static str,
    pub scene: String,
    pub mask: String,
    pub method: &'static str,
    pub light: [f64; 3],
    pub light_camera: [f64; 3],
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    pub iou: f64,
    pub initial: InitialLight,
    pub truth: Option<TruthLight>,
    pub angle_to_truth_deg: Option<f64>,
    pub initial_angle_to_truth_deg: Option<f64>,
    pub evaluations: u64,
    pub seconds: Seconds,
    pub params: Params,
    /// umbra's method: the near-best region (angular radius, azimuth/elevation ellipse,
    /// boundary); null for the thesis's method.
    pub uncertainty: Option<crate::search::Uncertainty>,
    /// A joint estimate (`--view`, `--ensemble`): every view's scene and mask, the first being
    /// this result's `scene` and `mask`; absent for one view.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub views: Option<Vec<ViewRef>>,
    /// How the views' scores combined: "mean" (views) or "median" (an ensemble of masks).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub combine: Option<&'static str>,
    /// Everything that says this answer may not be trusted (docs/warnings.md); empty when none.
    pub warnings: Vec<Warning>,
    /// Where the camera pose came from.
    pub pose: PoseInfo,
    /// Which components of the thresholded mask the method kept and which it dropped.
    pub mask_preprocessing: Selection,
}

/// One view of a joint estimate.
#[derive(Debug, Clone, Serialize)]
pub struct ViewRef {
    pub scene: String,
    pub mask: String,
}

impl ResultFile {
    /// Builds the result; `seconds_total` is the whole command, loading included.
    pub fn new(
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
            warnings: crate::pipeline::warnings_after(prepared, light, estimate.result.counts.iou()),
            pose: prepared.pose.clone(),
            mask_preprocessing: match method {
                Method::Thesis => prepared.selection_thesis.clone(),
                Method::Umbra => prepared.selection_umbra.clone(),
            },
        }
    }
}

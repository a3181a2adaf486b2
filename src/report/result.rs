//! The result file of `umbra estimate --json` (docs/formats.md). Other tools read it: fields are
//! only ever added, never renamed or dropped.

use serde::Serialize;

use crate::mask::Selection;
use crate::scene::Scene;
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

/// Where the pose came from, for the result file and the summary.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseInfo {
    /// "file" (R, t in the scene), "detected" (the marker in the frame) or "corners" (clicked).
    pub source: &'static str,
    pub family: Option<String>,
    pub id: Option<u32>,
    /// RMS reprojection error of the marker's corners, pixels; null for a pose from the file.
    pub reprojection_error_px: Option<f64>,
}

impl PoseInfo {
    pub fn of(scene: &Scene) -> PoseInfo {
        match &scene.pose {
            None => PoseInfo {
                source: "file",
                family: scene.marker.family.clone(),
                id: scene.marker.id,
                reprojection_error_px: None,
            },
            Some(p) => PoseInfo {
                source: match p.source {
                    crate::scene::pose_report::PoseSource::Corners => "corners",
                    crate::scene::pose_report::PoseSource::Detected => "detected",
                },
                family: p.family.clone().or_else(|| scene.marker.family.clone()),
                id: p.id.or(scene.marker.id),
                reprojection_error_px: Some(p.reprojection_error_px),
            },
        }
    }

    /// One line for the summary.
    pub fn describe(&self) -> String {
        let marker = match (&self.family, self.id) {
            (Some(f), Some(id)) => format!(", marker {f} id {id}"),
            (Some(f), None) => format!(", marker {f}"),
            _ => String::new(),
        };
        let error = self.reprojection_error_px.map(|e| format!(", reprojection error {e:.3} px")).unwrap_or_default();
        let source = match self.source {
            "file" => "from the scene file (camera.R, camera.t)",
            "detected" => "detected in inputs.frame",
            _ => "from the clicked corners (marker.corners)",
        };
        format!("{source}{marker}{error}")
    }
}

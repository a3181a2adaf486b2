//! How the scene's camera pose was obtained: the record the pose stage (`crate::pose`) fills
//! when the scene file gives no R and t, kept in `Scene::pose` and written by `umbra pose`.
//! It lives here, with the scene, because it is part of what a loaded scene is; the code that
//! detects markers and solves poses lives in `pose`.

use glam::{DMat3, DVec3};
use serde::Serialize;

/// How a pose was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseSource {
    /// `[marker] corners` of the scene file (clicked by hand).
    Corners,
    /// The marker detected in `inputs.frame`.
    Detected,
}

/// Where the camera's intrinsics came from (`[camera]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum IntrinsicsSource {
    /// `K` in the scene file.
    #[default]
    File,
    /// `fov_y_deg` in the scene file.
    Fov,
    /// The calibration file `calibration` names.
    Calibration,
    /// The frame's EXIF focal length (35 mm equivalent).
    Exif,
}

/// A marker seen in the frame (all of them are listed, the chosen one included).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FoundMarker {
    pub family: String,
    pub id: u32,
    pub area_px: f64,
}

/// What the pose stage did: written by `umbra pose`, kept in `Scene.pose`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseReport {
    pub source: PoseSource,
    /// Rotation marker → camera, row by row.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Translation marker → camera.
    pub t: [f64; 3],
    /// RMS distance between the corners (undistorted) and the pose's reprojection, pixels.
    pub reprojection_error_px: f64,
    /// The same for the other solution of the planar two-fold ambiguity.
    pub alternative_error_px: Option<f64>,
    pub family: Option<String>,
    pub id: Option<u32>,
    /// The corners the pose used, frame pixels (umbra's convention, as seen: distorted),
    /// marker-frame order (−, −), (+, −), (+, +), (−, +).
    pub corners: [[f64; 2]; 4],
    /// The detector's own corners before refinement (detected markers only).
    pub detector_corners: Option<[[f64; 2]; 4]>,
    /// RMS distance of the edge points to the fitted edge lines, pixels.
    pub edge_rms_px: Option<f64>,
    /// Why this marker: "scene id", "largest of N", "only marker", "scene corners".
    pub chosen_by: String,
    /// Every marker found in the frame.
    pub markers_found: Vec<FoundMarker>,
    /// The pose's standard errors, first-order from the corners' (`None` where the corners'
    /// uncertainty is unknown: a family without a black border to fit the edges on).
    /// RMS angle of the rotation's error, degrees.
    pub rotation_sigma_deg: Option<f64>,
    /// Standard error of t along each camera axis (the marker's units).
    pub translation_sigma: Option<[f64; 3]>,
    /// Each corner's standard error per image axis, pixels.
    pub corner_sigma_px: Option<[f64; 4]>,
    /// Where K came from.
    pub intrinsics: IntrinsicsSource,
    /// A pattern marker's pattern ("hiro", "kanji" or the file), `None` for AprilTags.
    pub pattern: Option<String>,
    /// ARToolKit's confidence of the pattern match (−1–1; 0.6 is accepted).
    pub pattern_confidence: Option<f64>,
}

impl PoseReport {
    pub fn rotation(&self) -> DMat3 {
        crate::base::mat3_from_rows(self.r)
    }
    pub fn translation(&self) -> DVec3 {
        DVec3::from_array(self.t)
    }
}

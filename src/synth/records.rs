//! What a set records of itself in set.json: the set (`SetRecord`) and, for every scene, what
//! was drawn and where it landed (`SceneRecord` with its object, camera, marker and masks).

use std::collections::BTreeMap;

use serde::Serialize;

use super::errors::{ErrorModel, MaskStats};
use super::ground::Ground;
use super::options::{ObjectKind, SynthOptions};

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
    /// The photo variants (`--photos`) with what each drew; absent without them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub photos: Vec<super::photos::PhotoRecord>,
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

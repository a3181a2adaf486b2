//! Rows: one small JSON file per item of a plan, written as soon as the item finishes, and
//! read back for the reports.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::base::write_atomic;
use crate::search::SearchParams;
use crate::{Error, Result};

use super::*;

/// How preprocessing treated the scene's true visible shadow: the thesis keeps one contour, so
/// a shadow in several pieces (an object that splits its own shadow, say) loses pieces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShadowCheck {
    /// What was checked: `inputs.masks.gt`, or `visible shadow of the truth` when the scene has
    /// no gt mask but a known light.
    pub source: String,
    /// 8-connected components of the thresholded shadow.
    pub components: usize,
    /// Components with at least one pixel in the preprocessed mask M.
    pub kept_components: usize,
    /// Shadow pixels before preprocessing.
    pub pixels: usize,
    /// Shadow pixels that are not in M.
    pub dropped_pixels: usize,
    /// Pixels of M that were not shadow (holes the contour fill closed).
    pub filled_pixels: usize,
    /// What a reader should know, when anything was lost or added.
    pub note: Option<String>,
}

/// The outcome of one item that ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The mask used, by name (`gt`, `mask`, …) and its size after preprocessing.
    pub mask_name: String,
    pub mask_pixels: usize,
    pub light: [f64; 3],
    pub iou: f64,
    /// TP, FP, FN of the result against M.
    pub counts: [u32; 3],
    pub initial_light: [f64; 3],
    pub initial_iou: f64,
    pub initial_counts: [u32; 3],
    pub truth: Option<[f64; 3]>,
    /// `gt` or `egt`.
    pub truth_kind: Option<String>,
    pub angle_deg: Option<f64>,
    pub initial_angle_deg: Option<f64>,
    /// IoU of the true light's visible shadow against M: what a perfect search would score.
    pub truth_iou: Option<f64>,
    pub candidates: usize,
    /// The scorer that scored the directions (`cpu` or `gpu`).
    #[serde(default)]
    pub scorer: String,
    /// Directions handed to a scorer (`evaluations`, docs/conventions.md).
    pub evaluations: u64,
    /// Time per scene: the estimate's wall time (loading, preprocessing, candidates, refine).
    pub seconds: f64,
    pub seconds_refine: f64,
    /// Eval only: the preprocessing check of the true visible shadow.
    pub shadow_check: Option<ShadowCheck>,
    /// Eval only: the pictures, relative to the output folder.
    pub overlay: Option<String>,
    pub heatmap: Option<String>,
    /// What says this answer may not be trusted (docs/warnings.md), as in the result file.
    #[serde(default)]
    pub warnings: Vec<RowWarning>,
    /// The calibrated bound's radii at 50, 68, 90 and 95 %, degrees (`uncertainty.radius50_deg`
    /// … of the result file).
    #[serde(default)]
    pub radii_deg: Option<[f64; 4]>,
    /// The near-best region's radius (`uncertainty.radius_deg`), degrees.
    #[serde(default)]
    pub near_best_radius_deg: Option<f64>,
    /// What the bound was made from (what `umbra calibrate` fits on).
    #[serde(default)]
    pub bound_features: Option<crate::search::bound::BoundFeatures>,
}

/// A warning as a row stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowWarning {
    pub code: String,
    pub message: String,
}

/// One item's row file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub schema: u32,
    pub scene: String,
    pub config: String,
    pub params: SearchParams,
    pub method: String,
    pub mask: Option<String>,
    /// Digest of everything the outcome depends on; a re-run skips rows whose digest matches.
    pub fingerprint: String,
    /// `ok` or `failed`.
    pub status: String,
    pub error: Option<String>,
    pub outcome: Option<Outcome>,
}

impl Row {
    pub fn ok(&self) -> bool {
        self.status == "ok" && self.outcome.is_some()
    }
    /// The row with its timing zeroed: what must agree between runs.
    pub fn without_timing(&self) -> Row {
        let mut r = self.clone();
        if let Some(o) = r.outcome.as_mut() {
            o.seconds = 0.0;
            o.seconds_refine = 0.0;
        }
        r
    }
}

/// Reads the row at `path`; None when it is missing or unreadable (then the item runs again).
pub fn read_row(path: &Path) -> Option<Row> {
    let bytes = std::fs::read(path).ok()?;
    let row: Row = serde_json::from_slice(&bytes).ok()?;
    (row.schema == SCHEMA).then_some(row)
}

/// The rows of every item of `plan` found under `out`, in item order (None where missing).
pub fn load_rows(out: &Path, plan: &Plan) -> Vec<Option<Row>> {
    (0..plan.items())
        .map(|i| {
            let (s, c) = plan.item(i);
            let (scene, config) = (&plan.scenes[s], &plan.configs[c].key);
            read_row(&out.join(plan.row_path(scene, config))).filter(|r| r.scene == *scene && r.config == *config)
        })
        .collect()
}

/// Like `load_rows`, but every row must be there: for the reports.
pub fn load_complete_rows(out: &Path, plan: &Plan) -> Result<Vec<Row>> {
    let rows = load_rows(out, plan);
    let missing: Vec<String> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_none())
        .map(|(i, _)| {
            let (s, c) = plan.item(i);
            format!("{}/{}", plan.scenes[s], plan.configs[c].key)
        })
        .collect();
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(5).map(String::as_str).collect();
        return Err(Error::input(
            out,
            "rows",
            format!(
                "{} of {} results missing ({}{}); run the missing shards (they resume) and merge again",
                missing.len(),
                rows.len(),
                shown.join(", "),
                if missing.len() > 5 { ", …" } else { "" }
            ),
        ));
    }
    Ok(rows.into_iter().flatten().collect())
}

/// Writes `value` as pretty JSON to `path`, atomically, creating its folder.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::Write { path: path.to_path_buf(), error: std::io::Error::other(e) })?;
    write_atomic(path, &bytes)
}

//! `umbra eval SET --out DIR --masks LIST` (without `--compare`): one method on several mask
//! kinds, each an ordinary eval in `DIR/MASK/` (its own `scenes/`, `report.md`, `scenes.csv`,
//! `summary.json`, resumable as any eval), then one row per mask kind side by side: `masks.md`,
//! `masks.csv` and `masks.json`, built from the runs' rows as read back from disk by the same
//! summary function as each run's own report.
//!
//! The mask kinds (`expand`) are names from `[inputs.masks]`, `mask` (each scene's `[inputs]
//! mask`), `photo` and `photo:NAME`, and two lists: `all` (every `[inputs.masks]` name each
//! scene lists, as `--compare --masks all`: no photo masks, which cost an extraction each) and
//! `photos` (`photo` and every `photo:NAME` a scene of the set declares). A mask kind runs on the
//! scenes that have it: a scene without the variant `photo:NAME` is left out of that kind's
//! eval, not failed in it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::eval::{self, EvalSummary};
use super::report::{csv_num, deg, num, pct, seconds, Csv, Table};
use super::{load_complete_rows, read_plan, write_json, SceneSet};
use crate::base::write_atomic;
use crate::scene::{ParsedScene, PHOTO_MASK, PHOTO_VARIANT_PREFIX};
use crate::{Error, Result};

/// The list of `--masks` that names every `[inputs.masks]` entry.
pub const ALL: &str = "all";
/// The list of `--masks` that names `photo` and every photo variant.
pub const PHOTOS: &str = "photos";

/// One mask kind of a multi-mask run and the scenes it runs on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MaskKind {
    /// Its `--mask` (None: each scene's `[inputs] mask`).
    pub mask: Option<String>,
    /// The set's scenes that have it, in set order.
    pub scenes: Vec<String>,
}

/// The name a mask kind goes by in the reports (as `compare::mask_label`).
pub fn label(mask: Option<&str>) -> String {
    super::compare::mask_label(mask)
}

/// The mask kinds `names` stand for on `set` (see the module's comment), each once, in the
/// order named (a list in its own order: `all` as `compare::all_masks`, `photos` with `photo`
/// first, then the variants by name).
pub fn expand(set: &SceneSet, names: &[String]) -> Result<Vec<MaskKind>> {
    let every: Vec<String> = set.scenes.iter().map(|s| s.name.clone()).collect();
    // Each scene's photo variants, read once and only when needed (parsing, no marker detection).
    let mut variants: Option<Vec<Vec<String>>> = None;
    let mut variants_of = |set: &SceneSet| -> Result<Vec<Vec<String>>> {
        if variants.is_none() {
            let mut all = Vec::new();
            for s in &set.scenes {
                let parsed = ParsedScene::load(&s.path)?;
                all.push(parsed.inputs.photos.iter().map(|v| v.name.clone()).collect());
            }
            variants = Some(all);
        }
        Ok(variants.clone().unwrap_or_default())
    };
    let mut out: Vec<MaskKind> = Vec::new();
    let mut push = |kind: MaskKind| {
        if !out.iter().any(|k| k.mask == kind.mask) {
            out.push(kind);
        }
    };
    for name in names {
        match name.as_str() {
            ALL => {
                for mask in super::compare::all_masks(set)? {
                    push(MaskKind { mask, scenes: every.clone() });
                }
            }
            PHOTOS => {
                push(MaskKind { mask: Some(PHOTO_MASK.into()), scenes: every.clone() });
                let per_scene = variants_of(set)?;
                let mut names: Vec<&String> = per_scene.iter().flatten().collect();
                names.sort();
                names.dedup();
                for v in names {
                    let scenes = set
                        .scenes
                        .iter()
                        .zip(&per_scene)
                        .filter(|(_, vs)| vs.contains(v))
                        .map(|(s, _)| s.name.clone())
                        .collect();
                    push(MaskKind { mask: Some(format!("{PHOTO_VARIANT_PREFIX}{v}")), scenes });
                }
            }
            "mask" => push(MaskKind { mask: None, scenes: every.clone() }),
            other => match other.strip_prefix(PHOTO_VARIANT_PREFIX) {
                // A variant named on its own runs where it is declared, as in `photos`.
                Some(v) => {
                    let per_scene = variants_of(set)?;
                    let scenes: Vec<String> = set
                        .scenes
                        .iter()
                        .zip(&per_scene)
                        .filter(|(_, vs)| vs.iter().any(|n| n == v))
                        .map(|(s, _)| s.name.clone())
                        .collect();
                    if scenes.is_empty() {
                        return Err(Error::input(
                            &set.dir,
                            "--masks",
                            format!("no scene of the set declares the photo variant [inputs.photos.{v}]"),
                        ));
                    }
                    push(MaskKind { mask: Some(other.to_string()), scenes });
                }
                None => push(MaskKind { mask: Some(other.to_string()), scenes: every.clone() }),
            },
        }
    }
    Ok(out)
}

/// One mask kind's run, as the reports list it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskRun {
    pub mask: Option<String>,
    /// Its folder, relative to the run's output folder.
    pub dir: String,
}

/// The runs of `kinds`: a folder per mask kind, named after its label with anything but
/// letters, digits, `_`, `-` and `.` made `_` (`photo:sun` → `photo_sun`: no `:` in a path).
pub fn runs(kinds: &[MaskKind]) -> Vec<MaskRun> {
    let labels: Vec<String> = kinds.iter().map(|k| label(k.mask.as_deref())).collect();
    super::compare::dir_names(&labels)
        .into_iter()
        .zip(kinds)
        .map(|(dir, k)| MaskRun { mask: k.mask.clone(), dir })
        .collect()
}

/// One mask kind's figures (from its eval summary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskFigures {
    /// The mask's label (`mask` for each scene's `[inputs] mask`).
    pub mask: String,
    pub mask_option: Option<String>,
    pub dir: String,
    pub scenes: usize,
    pub failed: usize,
    pub with_truth: usize,
    pub mean_angle_deg: Option<f64>,
    pub median_angle_deg: Option<f64>,
    pub max_angle_deg: Option<f64>,
    pub share_under_1deg: Option<f64>,
    pub mean_iou: Option<f64>,
    pub median_seconds: Option<f64>,
    pub failed_scenes: Vec<eval::FailedScene>,
    /// Share of the scenes with a truth whose true light lies within `radius90_deg`.
    #[serde(default)]
    pub coverage90: Option<f64>,
    #[serde(default)]
    pub median_radius90_deg: Option<f64>,
}

/// `masks.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MasksSummary {
    pub schema: u32,
    pub kind: String,
    pub umbra_version: String,
    pub set: String,
    pub method: String,
    pub scenes: usize,
    pub masks: Vec<MaskFigures>,
}

/// `masks.csv`: one row per mask kind.
pub const CSV_COLUMNS: [&str; 14] = [
    "mask",
    "dir",
    "scenes",
    "failed",
    "with_truth",
    "mean_angle_deg",
    "median_angle_deg",
    "max_angle_deg",
    "share_under_1deg",
    "mean_iou",
    "median_seconds",
    "errors",
    "coverage90",
    "median_radius90_deg",
];

/// Reads each run's plan and rows under `out`, writes `masks.json`, `masks.csv` and `masks.md`,
/// and returns the summary.
pub fn write_reports(out: &Path, set: &SceneSet, runs: &[MaskRun]) -> Result<MasksSummary> {
    let mut masks = Vec::new();
    let mut method = String::new();
    // The outcomes of each kind of mask (`gt`, `rotated`, …), for the reliability diagram.
    let mut by_kind: std::collections::BTreeMap<String, Vec<super::Outcome>> = Default::default();
    for run in runs {
        let dir = out.join(&run.dir);
        let plan = read_plan(&dir.join("plan.json"))?;
        let rows = load_complete_rows(&dir, &plan)?;
        let s: EvalSummary = eval::summarize(&plan, &rows);
        method = plan.method.clone();
        by_kind
            .entry(super::coverage::mask_kind(&label(run.mask.as_deref())))
            .or_default()
            .extend(rows.iter().filter_map(|r| r.outcome.clone()));
        masks.push(MaskFigures {
            mask: label(run.mask.as_deref()),
            mask_option: run.mask.clone(),
            dir: run.dir.clone(),
            scenes: s.scenes,
            failed: s.failed,
            with_truth: s.with_truth,
            mean_angle_deg: s.mean_angle_deg,
            median_angle_deg: s.median_angle_deg,
            max_angle_deg: s.max_angle_deg,
            share_under_1deg: s.share_under_1deg,
            mean_iou: s.mean_iou,
            median_seconds: s.median_seconds,
            failed_scenes: s.failed_scenes,
            coverage90: s.coverage.as_ref().map(|c| c.coverage90),
            median_radius90_deg: s.coverage.as_ref().map(|c| c.median_radius90_deg),
        });
    }
    let kinds: Vec<(String, super::coverage::Coverage)> =
        by_kind.iter().filter_map(|(k, o)| Some((k.clone(), super::coverage::coverage(o)?))).collect();
    if !kinds.is_empty() {
        let title = format!("{}: calibrated bound per mask kind", set.dir.display());
        write_atomic(&out.join("reliability.png"), &super::coverage::reliability_png(&title, &kinds)?)?;
        write_atomic(&out.join("reliability.csv"), &super::coverage::reliability_csv_groups(&kinds))?;
    }
    let summary = MasksSummary {
        schema: super::SCHEMA,
        kind: "eval-masks".into(),
        umbra_version: env!("CARGO_PKG_VERSION").to_string(),
        set: set.dir.display().to_string(),
        method,
        scenes: set.scenes.len(),
        masks,
    };
    write_json(&out.join("masks.json"), &summary)?;
    write_atomic(&out.join("masks.csv"), &csv(&summary))?;
    write_atomic(&out.join("masks.md"), markdown(&summary).as_bytes())?;
    Ok(summary)
}

fn errors(m: &MaskFigures) -> String {
    m.failed_scenes.iter().map(|f| format!("{}: {}", f.scene, f.error)).collect::<Vec<_>>().join("; ")
}

fn csv(s: &MasksSummary) -> Vec<u8> {
    let mut c = Csv::new(&CSV_COLUMNS);
    for m in &s.masks {
        c.row(vec![
            m.mask.clone(),
            m.dir.clone(),
            m.scenes.to_string(),
            m.failed.to_string(),
            m.with_truth.to_string(),
            csv_num(m.mean_angle_deg),
            csv_num(m.median_angle_deg),
            csv_num(m.max_angle_deg),
            csv_num(m.share_under_1deg),
            csv_num(m.mean_iou),
            csv_num(m.median_seconds),
            errors(m),
            csv_num(m.coverage90),
            csv_num(m.median_radius90_deg),
        ]);
    }
    c.into_bytes()
}

fn markdown(s: &MasksSummary) -> String {
    let mut md = format!("# umbra eval --masks: {}\n\n", s.set);
    md += &format!(
        "Method `{}` on {} scenes, per mask kind; umbra {}. Each mask kind is an ordinary eval in its own folder \
         (its report.md has every scene) over the scenes that have it; angles are to each scene's truth, IoU \
         against the preprocessed mask M, time per scene the estimate's wall time.\n\n",
        s.method, s.scenes, s.umbra_version
    );
    let mut t = Table::new(&[
        "mask",
        ">scenes",
        ">failed",
        ">mean angle",
        ">median angle",
        ">max angle",
        ">under 1°",
        ">mean IoU",
        ">median time",
        ">within radius90",
        ">median radius90",
    ]);
    for m in &s.masks {
        t.row(vec![
            format!("[`{}`]({}/report.md)", m.mask, m.dir),
            m.scenes.to_string(),
            m.failed.to_string(),
            deg(m.mean_angle_deg, 3),
            deg(m.median_angle_deg, 3),
            deg(m.max_angle_deg, 3),
            pct(m.share_under_1deg),
            num(m.mean_iou, 4),
            seconds(m.median_seconds),
            pct(m.coverage90),
            deg(m.median_radius90_deg, 3),
        ]);
    }
    md += &t.render();
    md += "\n\"within radius90\" is the share of scenes whose true light lies within the calibrated 90 % bound \
           (docs/uncertainty.md); `reliability.png` and `reliability.csv` give the observed coverage at 50, 68, 90 \
           and 95 % per kind of mask.\n";
    let failed: Vec<&MaskFigures> = s.masks.iter().filter(|m| m.failed > 0).collect();
    if !failed.is_empty() {
        md += "\n## Failed scenes\n\n";
        for m in failed {
            for f in &m.failed_scenes {
                md += &format!("- **{}** {}: {}\n", m.mask, f.scene, f.error);
            }
        }
    }
    md
}

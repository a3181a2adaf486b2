//! `umbra eval SET --out DIR --compare [--masks …]`: the thesis's method (the baseline) and
//! umbra's method side by side on the same scenes, per mask kind.
//!
//! A comparison is a set of ordinary eval runs, one per (mask, method), each in its own folder
//! `DIR/MASK/METHOD/` with the usual `scenes/`, `report.md`, `scenes.csv` and `summary.json`
//! (so every run resumes, shards and merges as a single eval does: results are keyed by mask
//! and method through their folder). `compare-plan.json` lists the runs; the comparison's
//! reports — `compare.md`, `compare.csv` (one row per mask kind), `compare_scenes.csv` (one
//! row per mask kind and scene) and `compare.json` — are built from the runs' rows as read back
//! from disk, by the same summary function as each run's own report, so its figures are the
//! runs' figures.
//!
//! The verdict per mask kind is on the mean angle to the truth (on the mean IoU where the
//! scenes have no truth): `gain` where umbra's is lower by at least 10 % and 0.005° (IoU: higher
//! by 0.005), `worse` where it is higher by as much, else `no gain`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::eval::{self, EvalSummary, ThesisFigures};
use super::report::{csv_num, deg, num, seconds, thesis, Csv, Table};
use super::{load_complete_rows, read_plan, write_json, Plan, Row, SceneSet};
use crate::base::write_atomic;
use crate::search::Method;
use crate::search::SearchParams;
use crate::{Error, Result};

/// The comparison's plan file in the output folder.
pub const PLAN_FILE: &str = "compare-plan.json";

/// Relative margin of the verdict.
pub const VERDICT_RELATIVE: f64 = 0.10;
/// Absolute margins of the verdict: degrees of mean angle, or mean IoU.
pub const VERDICT_ANGLE_DEG: f64 = 0.005;
pub const VERDICT_IOU: f64 = 0.005;

/// One eval run of a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRun {
    /// `--mask` of the run (None: each scene's `[inputs] mask`).
    pub mask: Option<String>,
    pub method: String,
    /// Its output folder, relative to the comparison's.
    pub dir: String,
}

/// `compare-plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparePlan {
    pub schema: u32,
    pub kind: String,
    pub umbra_version: String,
    pub set: String,
    pub scenes: Vec<String>,
    /// The baseline (the thesis's method) first, then umbra's.
    pub methods: Vec<String>,
    /// The mask kinds, in report order.
    pub masks: Vec<Option<String>>,
    /// Runs in mask-major order (per mask: baseline, then umbra's).
    pub runs: Vec<CompareRun>,
}

/// The name a mask kind goes by in the reports: its `--mask`, or `mask` for each scene's
/// `[inputs] mask` (as `--ensemble` names it).
pub fn mask_label(mask: Option<&str>) -> String {
    mask.unwrap_or("mask").to_string()
}

/// A folder name for a mask kind: the label with anything but letters, digits, `_`, `-` and
/// `.` made `_` (a `--mask` may be a path).
fn dir_name(label: &str) -> String {
    let s: String =
        label.chars().map(|c| if c.is_ascii_alphanumeric() || "_-.".contains(c) { c } else { '_' }).collect();
    if s.is_empty() || s.chars().all(|c| c == '.') {
        "_".into()
    } else {
        s
    }
}

/// A folder name for each of `labels` (`dir_name`), two labels that sanitize alike getting
/// numbered folders.
pub(super) fn dir_names(labels: &[String]) -> Vec<String> {
    let mut used: Vec<String> = Vec::new();
    for label in labels {
        let mut dir = dir_name(label);
        let base = dir.clone();
        let mut k = 2;
        while used.contains(&dir) {
            dir = format!("{base}_{k}");
            k += 1;
        }
        used.push(dir);
    }
    used
}

impl ComparePlan {
    /// The thesis's method against umbra's on `masks`.
    pub fn new(set: &SceneSet, masks: &[Option<String>]) -> ComparePlan {
        let methods = [Method::Thesis, Method::Umbra];
        let mut runs = Vec::new();
        let labels: Vec<String> = masks.iter().map(|m| mask_label(m.as_deref())).collect();
        for (mask, dir) in masks.iter().zip(dir_names(&labels)) {
            for m in methods {
                runs.push(CompareRun {
                    mask: mask.clone(),
                    method: m.name().into(),
                    dir: format!("{dir}/{}", m.name()),
                });
            }
        }
        ComparePlan {
            schema: super::SCHEMA,
            kind: "compare".into(),
            umbra_version: env!("CARGO_PKG_VERSION").to_string(),
            set: set.dir.display().to_string(),
            scenes: set.scenes.iter().map(|s| s.name.clone()).collect(),
            methods: methods.iter().map(|m| m.name().to_string()).collect(),
            masks: masks.to_vec(),
            runs,
        }
    }

    /// The run of `mask` with `method`.
    pub fn run(&self, mask: &Option<String>, method: &str) -> Option<&CompareRun> {
        self.runs.iter().find(|r| r.mask == *mask && r.method == method)
    }
}

/// Reads `compare-plan.json` in `dir`; None when there is none.
pub fn read_compare_plan(dir: &Path) -> Result<Option<ComparePlan>> {
    let path = dir.join(PLAN_FILE);
    if !path.is_file() {
        return Ok(None);
    }
    let bytes = std::fs::read(&path).map_err(|error| Error::Read { path: path.clone(), error })?;
    let plan: ComparePlan = serde_json::from_slice(&bytes)
        .map_err(|e| Error::input(&path, "plan", format!("not an umbra comparison plan: {e}")))?;
    if plan.schema != super::SCHEMA {
        return Err(Error::input(
            &path,
            "schema",
            format!("plan schema {} (this umbra reads {})", plan.schema, super::SCHEMA),
        ));
    }
    Ok(Some(plan))
}

/// Every mask name that each scene of `set` lists in `[inputs.masks]`, in the first scene's
/// order but `gt` first, after `None` (each scene's `[inputs] mask`) unless that is one of them for every
/// scene: `--masks all`.
pub fn all_masks(set: &SceneSet) -> Result<Vec<Option<String>>> {
    let mut scenes = Vec::new();
    for s in &set.scenes {
        scenes.push(crate::pipeline::load_scene(&s.path)?);
    }
    let Some(first) = scenes.first() else { return Ok(Vec::new()) };
    let names: Vec<String> = first
        .inputs
        .masks
        .iter()
        .map(|(n, _)| n.clone())
        .filter(|n| scenes.iter().all(|s| s.inputs.masks.iter().any(|(m, _)| m == n)))
        .collect();
    // The exact shadow first (the thesis's Table 4 case), then the estimated masks.
    let mut names = names;
    names.sort_by_key(|n| n != "gt");
    let default_listed = scenes.iter().all(|s| s.inputs.masks.iter().any(|(_, p)| Some(p) == s.inputs.mask.as_ref()));
    let mut masks: Vec<Option<String>> = Vec::new();
    if !default_listed {
        masks.push(None);
    }
    masks.extend(names.into_iter().map(Some));
    Ok(masks)
}

/// One method's figures on one mask kind (from its eval summary and rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodFigures {
    pub method: String,
    /// The run's folder, relative to the comparison's.
    pub dir: String,
    pub scenes: usize,
    pub failed: usize,
    pub with_truth: usize,
    pub mean_angle_deg: Option<f64>,
    pub median_angle_deg: Option<f64>,
    pub max_angle_deg: Option<f64>,
    pub mean_iou: Option<f64>,
    pub median_seconds: Option<f64>,
    pub mean_seconds: Option<f64>,
    pub mean_evaluations: Option<f64>,
    /// The calibrated bound: share of scenes within radius90, and its median.
    #[serde(default)]
    pub coverage90: Option<f64>,
    #[serde(default)]
    pub median_radius90_deg: Option<f64>,
}

impl MethodFigures {
    fn of(run: &CompareRun, s: &EvalSummary) -> MethodFigures {
        MethodFigures {
            method: run.method.clone(),
            dir: run.dir.clone(),
            scenes: s.scenes,
            failed: s.failed,
            with_truth: s.with_truth,
            mean_angle_deg: s.mean_angle_deg,
            median_angle_deg: s.median_angle_deg,
            max_angle_deg: s.max_angle_deg,
            mean_iou: s.mean_iou,
            median_seconds: s.median_seconds,
            mean_seconds: s.mean_seconds,
            mean_evaluations: s.mean_evaluations,
            coverage90: s.coverage.as_ref().map(|c| c.coverage90),
            median_radius90_deg: s.coverage.as_ref().map(|c| c.median_radius90_deg),
        }
    }
}

/// The comparison on one mask kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskComparison {
    /// The mask's label (`mask` for each scene's `[inputs] mask`).
    pub mask: String,
    /// Its `--mask`.
    pub mask_option: Option<String>,
    /// The thesis's method.
    pub baseline: MethodFigures,
    /// umbra's method.
    pub umbra: MethodFigures,
    /// Scenes with an angle to the truth in both runs, and on how many of them each method is
    /// closer to the truth (ties: equal angles to 1e-9°).
    pub paired: usize,
    pub umbra_closer: usize,
    pub baseline_closer: usize,
    /// `gain`, `no gain` or `worse`.
    pub verdict: String,
    /// What the verdict compares: `mean angle` or `mean IoU`.
    pub verdict_basis: String,
    /// The verdict in words, with the numbers.
    pub verdict_text: String,
    /// The thesis's published figures this mask kind compares with: `table4` (every scene's
    /// mask is its `gt`) or `table5` (an estimated mask).
    pub published: String,
}

/// `compare.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareSummary {
    pub schema: u32,
    pub kind: String,
    pub umbra_version: String,
    pub set: String,
    pub scenes: usize,
    pub params: SearchParams,
    pub scorer: String,
    /// umbra's options of the umbra runs.
    pub confidence: bool,
    pub tolerance_gap: Option<f64>,
    pub masks: Vec<MaskComparison>,
    pub thesis: ThesisFigures,
}

/// A scene's figures in both runs of one mask kind (`compare_scenes.csv`).
struct ScenePair<'a> {
    scene: &'a str,
    baseline: Option<&'a Row>,
    umbra: Option<&'a Row>,
}

/// The verdict on one mask kind.
pub fn verdict(baseline: &MethodFigures, umbra: &MethodFigures) -> (String, String, String) {
    let pct = |b: f64, u: f64| if b != 0.0 { format!(" ({:+.0} %)", 100.0 * (u - b) / b) } else { String::new() };
    if let (Some(b), Some(u)) = (baseline.mean_angle_deg, umbra.mean_angle_deg) {
        let margin = (VERDICT_RELATIVE * b).max(VERDICT_ANGLE_DEG);
        let v = if u <= b - margin {
            "gain"
        } else if u >= b + margin {
            "worse"
        } else {
            "no gain"
        };
        let text = format!(
            "{v}: mean angle {} → {}{}, median {} → {}, max {} → {}",
            deg(Some(b), 3),
            deg(Some(u), 3),
            pct(b, u),
            deg(baseline.median_angle_deg, 3),
            deg(umbra.median_angle_deg, 3),
            deg(baseline.max_angle_deg, 3),
            deg(umbra.max_angle_deg, 3)
        );
        return (v.into(), "mean angle".into(), text);
    }
    match (baseline.mean_iou, umbra.mean_iou) {
        (Some(b), Some(u)) => {
            let v = if u >= b + VERDICT_IOU {
                "gain"
            } else if u <= b - VERDICT_IOU {
                "worse"
            } else {
                "no gain"
            };
            (v.into(), "mean IoU".into(), format!("{v}: mean IoU {b:.4} → {u:.4} (no truth to measure angles)"))
        }
        _ => ("no gain".into(), "none".into(), "no gain: no scene ran with both methods".into()),
    }
}

/// Loads each run's plan and rows, writes the comparison's reports and returns its summary.
pub fn write_reports(out: &Path, plan: &ComparePlan) -> Result<CompareSummary> {
    let mut masks = Vec::new();
    let mut pairs_csv = Csv::new(&SCENE_CSV_COLUMNS);
    let mut params = SearchParams::default();
    let (mut scorer, mut confidence, mut tolerance_gap) = (String::new(), false, None);
    let mut md_scenes = String::new();
    for mask in &plan.masks {
        let mut loaded: Vec<(CompareRun, Plan, Vec<Row>, EvalSummary)> = Vec::new();
        for method in &plan.methods {
            let run = plan.run(mask, method).ok_or_else(|| {
                Error::input(
                    out.join(PLAN_FILE),
                    "runs",
                    format!("no run of {method} on {}", mask_label(mask.as_deref())),
                )
            })?;
            let dir = out.join(&run.dir);
            let run_plan = read_plan(&dir.join("plan.json"))?;
            let rows = load_complete_rows(&dir, &run_plan)?;
            let summary = eval::summarize(&run_plan, &rows);
            loaded.push((run.clone(), run_plan, rows, summary));
        }
        let [(brun, bplan, brows, bsum), (urun, uplan, urows, usum)] = &loaded[..] else {
            return Err(Error::input(out.join(PLAN_FILE), "methods", "a comparison runs exactly two methods"));
        };
        params = bsum.params;
        scorer = bplan.scorer.clone();
        confidence = uplan.confidence;
        tolerance_gap = uplan.tolerance_gap;
        let baseline = MethodFigures::of(brun, bsum);
        let umbra = MethodFigures::of(urun, usum);
        let label = mask_label(mask.as_deref());
        let pairs: Vec<ScenePair> = plan
            .scenes
            .iter()
            .map(|s| ScenePair {
                scene: s,
                baseline: brows.iter().find(|r| r.scene == *s),
                umbra: urows.iter().find(|r| r.scene == *s),
            })
            .collect();
        let (mut paired, mut umbra_closer, mut baseline_closer) = (0, 0, 0);
        let mut t = Table::new(&[
            "Scene",
            ">thesis angle",
            ">umbra angle",
            ">thesis IoU",
            ">umbra IoU",
            ">thesis time",
            ">umbra time",
            "closer",
        ]);
        for p in &pairs {
            let bo = p.baseline.and_then(|r| r.outcome.as_ref());
            let uo = p.umbra.and_then(|r| r.outcome.as_ref());
            let (ba, ua) = (bo.and_then(|o| o.angle_deg), uo.and_then(|o| o.angle_deg));
            let closer = match (ba, ua) {
                (Some(b), Some(u)) => {
                    paired += 1;
                    if u < b - 1e-9 {
                        umbra_closer += 1;
                        "umbra"
                    } else if b < u - 1e-9 {
                        baseline_closer += 1;
                        "thesis"
                    } else {
                        "tie"
                    }
                }
                _ => "",
            };
            pairs_csv.row(vec![
                label.clone(),
                p.scene.to_string(),
                p.baseline.map(|r| r.status.clone()).unwrap_or_default(),
                p.umbra.map(|r| r.status.clone()).unwrap_or_default(),
                csv_num(ba),
                csv_num(ua),
                csv_num(bo.map(|o| o.iou)),
                csv_num(uo.map(|o| o.iou)),
                csv_num(bo.map(|o| o.seconds)),
                csv_num(uo.map(|o| o.seconds)),
                bo.map(|o| o.evaluations.to_string()).unwrap_or_default(),
                uo.map(|o| o.evaluations.to_string()).unwrap_or_default(),
                closer.into(),
            ]);
            t.row(vec![
                p.scene.to_string(),
                deg(ba, 3),
                deg(ua, 3),
                num(bo.map(|o| o.iou), 4),
                num(uo.map(|o| o.iou), 4),
                seconds(bo.map(|o| o.seconds)),
                seconds(uo.map(|o| o.seconds)),
                closer.into(),
            ]);
        }
        md_scenes += &format!("### {label}\n\n");
        md_scenes += &t.render();
        md_scenes += "\n";
        let (verdict, verdict_basis, verdict_text) = verdict(&baseline, &umbra);
        let all_gt = !brows.is_empty()
            && brows.iter().chain(urows.iter()).filter_map(|r| r.outcome.as_ref()).all(|o| o.mask_name == "gt");
        masks.push(MaskComparison {
            mask: label,
            mask_option: mask.clone(),
            baseline,
            umbra,
            paired,
            umbra_closer,
            baseline_closer,
            verdict,
            verdict_basis,
            verdict_text,
            published: if all_gt { "table4" } else { "table5" }.into(),
        });
    }
    let summary = CompareSummary {
        schema: super::SCHEMA,
        kind: "compare".into(),
        umbra_version: plan.umbra_version.clone(),
        set: plan.set.clone(),
        scenes: plan.scenes.len(),
        params,
        scorer,
        confidence,
        tolerance_gap,
        masks,
        thesis: ThesisFigures::default(),
    };
    write_json(&out.join("compare.json"), &summary)?;
    write_atomic(&out.join("compare.csv"), &csv(&summary))?;
    write_atomic(&out.join("compare_scenes.csv"), &pairs_csv.into_bytes())?;
    write_atomic(&out.join("compare.md"), markdown(&summary, &md_scenes).as_bytes())?;
    Ok(summary)
}

/// `compare.csv`: one row per mask kind; `thesis_*` the baseline, `umbra_*` umbra's method.
pub const CSV_COLUMNS: [&str; 25] = [
    "mask",
    "scenes",
    "thesis_failed",
    "umbra_failed",
    "thesis_with_truth",
    "umbra_with_truth",
    "thesis_mean_angle_deg",
    "umbra_mean_angle_deg",
    "thesis_median_angle_deg",
    "umbra_median_angle_deg",
    "thesis_max_angle_deg",
    "umbra_max_angle_deg",
    "thesis_mean_iou",
    "umbra_mean_iou",
    "thesis_median_seconds",
    "umbra_median_seconds",
    "thesis_mean_seconds",
    "umbra_mean_seconds",
    "paired",
    "umbra_closer",
    "thesis_closer",
    "verdict",
    "verdict_basis",
    "published",
    "verdict_text",
];

/// `compare_scenes.csv`: one row per mask kind and scene.
pub const SCENE_CSV_COLUMNS: [&str; 13] = [
    "mask",
    "scene",
    "thesis_status",
    "umbra_status",
    "thesis_angle_deg",
    "umbra_angle_deg",
    "thesis_iou",
    "umbra_iou",
    "thesis_seconds",
    "umbra_seconds",
    "thesis_evaluations",
    "umbra_evaluations",
    "closer",
];

fn csv(s: &CompareSummary) -> Vec<u8> {
    let mut c = Csv::new(&CSV_COLUMNS);
    for m in &s.masks {
        let (b, u) = (&m.baseline, &m.umbra);
        c.row(vec![
            m.mask.clone(),
            b.scenes.to_string(),
            b.failed.to_string(),
            u.failed.to_string(),
            b.with_truth.to_string(),
            u.with_truth.to_string(),
            csv_num(b.mean_angle_deg),
            csv_num(u.mean_angle_deg),
            csv_num(b.median_angle_deg),
            csv_num(u.median_angle_deg),
            csv_num(b.max_angle_deg),
            csv_num(u.max_angle_deg),
            csv_num(b.mean_iou),
            csv_num(u.mean_iou),
            csv_num(b.median_seconds),
            csv_num(u.median_seconds),
            csv_num(b.mean_seconds),
            csv_num(u.mean_seconds),
            m.paired.to_string(),
            m.umbra_closer.to_string(),
            m.baseline_closer.to_string(),
            m.verdict.clone(),
            m.verdict_basis.clone(),
            m.published.clone(),
            m.verdict_text.clone(),
        ]);
    }
    c.into_bytes()
}

fn markdown(s: &CompareSummary, per_scene: &str) -> String {
    let p = s.params;
    let mut md = String::new();
    md += &format!("# umbra eval --compare: {}\n\n", s.set);
    let gap = s.tolerance_gap.map_or(String::new(), |g| format!(", tolerance gap {g}"));
    md += &format!(
        "The thesis's method (`--method thesis`, α {}°, r {}, s {}, m × n {} × {}) against umbra's (`--method umbra`{}{}) \
         on the same {} scenes, per mask kind; scorer `{}`; umbra {}. Each run is an ordinary eval in its own folder \
         (its report.md has every scene); angles are to each scene's truth, IoU against the preprocessed mask M, time \
         per scene the estimate's wall time.\n\n",
        p.alpha_deg,
        p.r,
        p.s,
        p.m,
        p.n,
        if s.confidence { ", `--confidence`" } else { "" },
        gap,
        s.scenes,
        s.scorer,
        s.umbra_version
    );
    md += &format!(
        "Verdict per mask kind, on the mean angle to the truth (the mean IoU where scenes have no truth): **gain** where \
         umbra's is lower by at least {:.0} % and {VERDICT_ANGLE_DEG}° (IoU: higher by {VERDICT_IOU}), **worse** where it \
         is higher by as much, else **no gain**. \"closer\" counts the scenes where each method's answer is nearer the \
         truth.\n\n",
        100.0 * VERDICT_RELATIVE
    );
    md += "## Per mask kind\n\n";
    let mut t = Table::new(&[
        "mask",
        ">scenes",
        ">thesis mean / median / max angle",
        ">umbra mean / median / max angle",
        ">mean IoU thesis / umbra",
        ">median time thesis / umbra",
        ">closer umbra / thesis",
        "verdict",
        "thesis's published figures",
    ]);
    let triple = |f: &MethodFigures| {
        format!("{} / {} / {}", deg(f.mean_angle_deg, 3), deg(f.median_angle_deg, 3), deg(f.max_angle_deg, 3))
    };
    for m in &s.masks {
        let (b, u) = (&m.baseline, &m.umbra);
        let failed =
            if b.failed + u.failed > 0 { format!(" ({} / {} failed)", b.failed, u.failed) } else { String::new() };
        let published = if m.published == "table4" {
            format!(
                "Table 4 (GT shadow): {} / {} / {}, IoU {:.3}",
                deg(Some(thesis::T4_MEAN_ANGLE), 3),
                deg(Some(thesis::T4_MEDIAN_ANGLE), 3),
                deg(Some(thesis::T4_MAX_ANGLE), 3),
                thesis::T4_MEAN_IOU
            )
        } else {
            format!(
                "Table 5 (ARShadowGAN): a {} / {} / {}, IoU {:.3}; b {} / {} / {}, IoU {:.3}",
                deg(Some(thesis::T5A_MEAN_ANGLE), 1),
                deg(Some(thesis::T5A_MEDIAN_ANGLE), 2),
                deg(Some(thesis::T5A_MAX_ANGLE), 2),
                thesis::T5A_MEAN_IOU,
                deg(Some(thesis::T5B_MEAN_ANGLE), 1),
                deg(Some(thesis::T5B_MEDIAN_ANGLE), 2),
                deg(Some(thesis::T5B_MAX_ANGLE), 2),
                thesis::T5B_MEAN_IOU
            )
        };
        t.row(vec![
            format!("[`{}`]({}/report.md)", m.mask, b.dir.rsplit_once('/').map_or(b.dir.as_str(), |(d, _)| d)),
            format!("{}{failed}", b.scenes),
            triple(b),
            triple(u),
            format!("{} / {}", num(b.mean_iou, 4), num(u.mean_iou, 4)),
            format!("{} / {}", seconds(b.median_seconds), seconds(u.median_seconds)),
            format!("{} / {} of {}", m.umbra_closer, m.baseline_closer, m.paired),
            format!("**{}**", m.verdict),
            published,
        ]);
    }
    md += &t.render();
    md += "\n";
    if s.masks.iter().any(|m| m.baseline.coverage90.is_some() || m.umbra.coverage90.is_some()) {
        md += "### Calibrated bound (docs/uncertainty.md)\n\n";
        let mut b = Table::new(&[
            "mask",
            ">thesis: within radius90",
            ">thesis: median radius90 / median angle",
            ">umbra: within radius90",
            ">umbra: median radius90 / median angle",
        ]);
        let within = |f: &MethodFigures| f.coverage90.map_or("–".to_string(), |c| format!("{:.0} %", 100.0 * c));
        let sizes = |f: &MethodFigures| format!("{} / {}", deg(f.median_radius90_deg, 3), deg(f.median_angle_deg, 3));
        for m in &s.masks {
            b.row(vec![m.mask.clone(), within(&m.baseline), sizes(&m.baseline), within(&m.umbra), sizes(&m.umbra)]);
        }
        md += &b.render();
        md += "\n";
    }
    md +=
        "The thesis's published figures are its own runs (16 synthetic scenes each, 256 × 256 masks, α 30°, r 3, s 3, \
           129 × 513; Table 4 the ground-truth shadow, Table 5 ARShadowGAN's on (a) solid and (b) textured ground): \
           other scenes than these, quoted for scale.\n\n";
    md += "## In words\n\n";
    for m in &s.masks {
        md += &format!(
            "- **{}**: {}; median time {} → {}; umbra closer to the truth on {} of {} scenes, the thesis's method on {}.\n",
            m.mask,
            m.verdict_text,
            seconds(m.baseline.median_seconds),
            seconds(m.umbra.median_seconds),
            m.umbra_closer,
            m.paired,
            m.baseline_closer
        );
    }
    md += "\n## Per scene\n\n";
    md += per_scene;
    md
}

/// `umbra merge` of a comparison's shards: each run merged as an eval (its folder under every
/// input), then the comparison's reports. None when the first input is no comparison.
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<Option<(ComparePlan, Vec<super::merge::Merged>)>> {
    let Some(first) = inputs.first() else { return Ok(None) };
    let Some(plan) = read_compare_plan(first)? else { return Ok(None) };
    for dir in &inputs[1..] {
        match read_compare_plan(dir)? {
            Some(other) if ComparePlan { set: plan.set.clone(), ..other.clone() } == plan => {}
            _ => {
                return Err(Error::input(
                    dir.join(PLAN_FILE),
                    "plan",
                    format!("not a part of the same comparison as {}", first.join(PLAN_FILE).display()),
                ))
            }
        }
    }
    let mut merged = Vec::new();
    for run in &plan.runs {
        let dirs: Vec<PathBuf> = inputs.iter().map(|d| d.join(&run.dir)).collect();
        merged.push(super::merge::merge(&out.join(&run.dir), &dirs)?);
    }
    write_json(&out.join(PLAN_FILE), &plan)?;
    write_reports(out, &plan)?;
    Ok(Some((plan, merged)))
}

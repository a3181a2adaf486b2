//! `umbra eval`: the thesis's Tables 4 and 5 on a set. Per scene the initial and final IoU,
//! the initial and final angle to the truth, evaluations and time, the preprocessing check,
//! an overlay (TP red, FN green, FP blue, as thesis figure 5) and a cap heatmap (figure 7);
//! a summary (mean, median, max, share under 1° and 5°) beside the thesis's figures, as
//! Markdown (`report.md`), CSV (`scenes.csv`) and JSON (`summary.json`).

use std::path::Path;

use image::{imageops, Rgb, RgbImage};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::charts::{self, text};
use super::report::{self, csv_num, deg, num, pct, seconds, thesis, Csv, Stats, Table};
use super::{foreground, load_complete_rows, write_json, ConfigSpec, Kind, Outcome, Plan, Row, SceneSet};
use crate::base::write_atomic;
use crate::mask;
use crate::pipeline::Prepared;
use crate::report::overlay::{background, overlay, png_bytes, FN_COLOR, FP_COLOR, TP_COLOR};
use crate::search::Method;
use crate::search::{Estimate, SearchParams};
use crate::Result;

/// The plan of an eval: one configuration for every scene.
pub fn plan(set: &SceneSet, method: Method, mask: Option<&str>, params: SearchParams, pictures: bool) -> Plan {
    let mut plan = Plan::new(Kind::Eval, set, method, mask, vec![ConfigSpec::new(params)]);
    plan.pictures = pictures;
    plan
}

/// A scene that failed, in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedScene {
    pub scene: String,
    pub error: String,
}

/// The thesis's figures quoted beside umbra's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThesisFigures {
    pub table4_gt_mean_angle_deg: f64,
    pub table4_gt_median_angle_deg: f64,
    pub table4_gt_max_angle_deg: f64,
    pub table4_gt_mean_iou: f64,
    pub table5a_solid_mean_angle_deg: f64,
    pub table5a_solid_mean_iou: f64,
    pub table5b_textured_mean_angle_deg: f64,
    pub table5b_textured_mean_iou: f64,
    pub table6_seconds_per_129x513_cap: f64,
}

impl Default for ThesisFigures {
    fn default() -> Self {
        ThesisFigures {
            table4_gt_mean_angle_deg: thesis::T4_MEAN_ANGLE,
            table4_gt_median_angle_deg: thesis::T4_MEDIAN_ANGLE,
            table4_gt_max_angle_deg: thesis::T4_MAX_ANGLE,
            table4_gt_mean_iou: thesis::T4_MEAN_IOU,
            table5a_solid_mean_angle_deg: thesis::T5A_MEAN_ANGLE,
            table5a_solid_mean_iou: thesis::T5A_MEAN_IOU,
            table5b_textured_mean_angle_deg: thesis::T5B_MEAN_ANGLE,
            table5b_textured_mean_iou: thesis::T5B_MEAN_IOU,
            table6_seconds_per_129x513_cap: thesis::T6_SECONDS_PER_CAP,
        }
    }
}

/// `summary.json`. Angles are over the scenes that ran and have a truth; IoUs over the scenes
/// that ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    pub schema: u32,
    pub kind: String,
    pub umbra_version: String,
    pub set: String,
    pub method: String,
    pub mask: Option<String>,
    pub params: SearchParams,
    /// Scenes in the set (including failed ones).
    pub scenes: usize,
    pub failed: usize,
    /// Scenes that ran and have a truth (the angles' count).
    pub with_truth: usize,
    pub mean_angle_deg: Option<f64>,
    pub median_angle_deg: Option<f64>,
    pub max_angle_deg: Option<f64>,
    pub share_under_1deg: Option<f64>,
    pub share_under_5deg: Option<f64>,
    pub mean_initial_angle_deg: Option<f64>,
    pub median_initial_angle_deg: Option<f64>,
    pub mean_iou: Option<f64>,
    pub median_iou: Option<f64>,
    pub mean_initial_iou: Option<f64>,
    /// Mean IoU of the true light against M: the ceiling of any search on these masks.
    pub mean_truth_iou: Option<f64>,
    pub mean_evaluations: Option<f64>,
    /// Time per scene (the estimate's wall time).
    pub mean_seconds: Option<f64>,
    /// Median time per scene.
    #[serde(default)]
    pub median_seconds: Option<f64>,
    pub total_seconds: f64,
    /// Scenes whose true visible shadow preprocessing could not keep whole.
    pub preprocessing_flagged: Vec<String>,
    pub failed_scenes: Vec<FailedScene>,
    pub thesis: ThesisFigures,
    /// Scenes whose answer raised a warning (docs/warnings.md), with their codes: what
    /// `estimate --strict` would flag with exit status 3.
    #[serde(default)]
    pub warned_scenes: Vec<WarnedScene>,
    /// How often the calibrated bound held the true light (scenes with a truth).
    #[serde(default)]
    pub coverage: Option<super::coverage::Coverage>,
}

/// A scene whose answer raised warnings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarnedScene {
    pub scene: String,
    pub codes: Vec<String>,
}

fn values(rows: &[Row], f: impl Fn(&Outcome) -> Option<f64>) -> Vec<f64> {
    rows.iter().filter_map(|r| r.outcome.as_ref()).filter_map(f).collect()
}

/// The summary of the rows (in set order).
pub fn summarize(plan: &Plan, rows: &[Row]) -> EvalSummary {
    let angles = values(rows, |o| o.angle_deg);
    let a = Stats::of(&angles);
    let ia = Stats::of(&values(rows, |o| o.initial_angle_deg));
    let iou = Stats::of(&values(rows, |o| Some(o.iou)));
    let secs = values(rows, |o| Some(o.seconds));
    EvalSummary {
        schema: super::SCHEMA,
        kind: "eval".into(),
        umbra_version: plan.umbra_version.clone(),
        set: plan.set.clone(),
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        params: plan.configs.first().map(|c| c.params).unwrap_or_default(),
        scenes: rows.len(),
        failed: rows.iter().filter(|r| !r.ok()).count(),
        with_truth: angles.len(),
        mean_angle_deg: a.mean,
        median_angle_deg: a.median,
        max_angle_deg: a.max,
        share_under_1deg: report::share_under(&angles, 1.0),
        share_under_5deg: report::share_under(&angles, 5.0),
        mean_initial_angle_deg: ia.mean,
        median_initial_angle_deg: ia.median,
        mean_iou: iou.mean,
        median_iou: iou.median,
        mean_initial_iou: Stats::of(&values(rows, |o| Some(o.initial_iou))).mean,
        mean_truth_iou: Stats::of(&values(rows, |o| o.truth_iou)).mean,
        mean_evaluations: Stats::of(&values(rows, |o| Some(o.evaluations as f64))).mean,
        mean_seconds: Stats::of(&secs).mean,
        median_seconds: Stats::of(&secs).median,
        total_seconds: secs.iter().sum(),
        preprocessing_flagged: rows
            .iter()
            .filter(|r| r.outcome.as_ref().and_then(|o| o.shadow_check.as_ref()).is_some_and(|c| c.note.is_some()))
            .map(|r| r.scene.clone())
            .collect(),
        failed_scenes: rows
            .iter()
            .filter(|r| !r.ok())
            .map(|r| FailedScene { scene: r.scene.clone(), error: r.error.clone().unwrap_or_default() })
            .collect(),
        thesis: ThesisFigures::default(),
        warned_scenes: rows
            .iter()
            .filter_map(|r| r.outcome.as_ref().map(|o| (r, o)))
            .filter(|(_, o)| !o.warnings.is_empty())
            .map(|(r, o)| WarnedScene {
                scene: r.scene.clone(),
                codes: o.warnings.iter().map(|w| w.code.clone()).collect(),
            })
            .collect(),
        coverage: super::coverage::of_rows(rows),
    }
}

/// Writes `summary.json`, `scenes.csv` and `report.md` from the rows on disk.
pub fn write_reports(out: &Path, plan: &Plan) -> Result<EvalSummary> {
    let rows = load_complete_rows(out, plan)?;
    let summary = summarize(plan, &rows);
    write_json(&out.join("summary.json"), &summary)?;
    write_atomic(&out.join("scenes.csv"), &csv(&rows))?;
    write_atomic(&out.join("report.md"), markdown(plan, &rows, &summary).as_bytes())?;
    if let Some(c) = &summary.coverage {
        write_atomic(&out.join("reliability.csv"), &super::coverage::reliability_csv(c))?;
        let title = format!("{}: calibrated bound, {}", plan.set, plan.mask.as_deref().unwrap_or("mask"));
        let png = super::coverage::reliability_png(&title, &[(plan.method.clone(), c.clone())])?;
        write_atomic(&out.join("reliability.png"), &png)?;
    }
    Ok(summary)
}

/// The CSV columns, one row per scene in set order.
pub const CSV_COLUMNS: [&str; 32] = [
    "scene",
    "status",
    "mask",
    "iou_initial",
    "iou",
    "truth_iou",
    "angle_initial_deg",
    "angle_deg",
    "evaluations",
    "seconds",
    "tp",
    "fp",
    "fn",
    "light_x",
    "light_y",
    "light_z",
    "truth_x",
    "truth_y",
    "truth_z",
    "truth_kind",
    "shadow_components",
    "shadow_components_kept",
    "shadow_px_dropped",
    "preprocessing_note",
    "overlay",
    "error",
    "warnings",
    "radius50_deg",
    "radius68_deg",
    "radius90_deg",
    "radius95_deg",
    "near_best_radius_deg",
];

fn csv(rows: &[Row]) -> Vec<u8> {
    let mut c = Csv::new(&CSV_COLUMNS);
    for r in rows {
        let o = r.outcome.as_ref();
        let check = o.and_then(|o| o.shadow_check.as_ref());
        let light = o.map(|o| o.light);
        let truth = o.and_then(|o| o.truth);
        c.row(vec![
            r.scene.clone(),
            r.status.clone(),
            o.map(|o| o.mask_name.clone()).unwrap_or_default(),
            csv_num(o.map(|o| o.initial_iou)),
            csv_num(o.map(|o| o.iou)),
            csv_num(o.and_then(|o| o.truth_iou)),
            csv_num(o.and_then(|o| o.initial_angle_deg)),
            csv_num(o.and_then(|o| o.angle_deg)),
            o.map(|o| o.evaluations.to_string()).unwrap_or_default(),
            csv_num(o.map(|o| o.seconds)),
            o.map(|o| o.counts[0].to_string()).unwrap_or_default(),
            o.map(|o| o.counts[1].to_string()).unwrap_or_default(),
            o.map(|o| o.counts[2].to_string()).unwrap_or_default(),
            csv_num(light.map(|l| l[0])),
            csv_num(light.map(|l| l[1])),
            csv_num(light.map(|l| l[2])),
            csv_num(truth.map(|l| l[0])),
            csv_num(truth.map(|l| l[1])),
            csv_num(truth.map(|l| l[2])),
            o.and_then(|o| o.truth_kind.clone()).unwrap_or_default(),
            check.map(|c| c.components.to_string()).unwrap_or_default(),
            check.map(|c| c.kept_components.to_string()).unwrap_or_default(),
            check.map(|c| c.dropped_pixels.to_string()).unwrap_or_default(),
            check.and_then(|c| c.note.clone()).unwrap_or_default(),
            o.and_then(|o| o.overlay.clone()).unwrap_or_default(),
            r.error.clone().unwrap_or_default(),
            o.map(|o| o.warnings.iter().map(|w| w.code.as_str()).collect::<Vec<_>>().join(";")).unwrap_or_default(),
            csv_num(o.and_then(|o| o.radii_deg).map(|r| r[0])),
            csv_num(o.and_then(|o| o.radii_deg).map(|r| r[1])),
            csv_num(o.and_then(|o| o.radii_deg).map(|r| r[2])),
            csv_num(o.and_then(|o| o.radii_deg).map(|r| r[3])),
            csv_num(o.and_then(|o| o.near_best_radius_deg)),
        ]);
    }
    c.into_bytes()
}

fn markdown(plan: &Plan, rows: &[Row], s: &EvalSummary) -> String {
    let p = s.params;
    let mut md = String::new();
    let mask = plan.mask.as_deref().map_or("each scene's `[inputs] mask`".to_string(), |m| format!("`{m}`"));
    md += &format!("# umbra eval: {}\n\n", plan.set);
    md += &format!(
        "Method `{}`, mask {mask}; α {}°, r {}, s {}, m × n {} × {}; scorer `{}` ({}); {} scenes, {} failed; umbra {}.\n\n",
        plan.method,
        p.alpha_deg,
        p.r,
        p.s,
        p.m,
        p.n,
        plan.scorer,
        scorers_used(rows),
        s.scenes,
        s.failed,
        plan.umbra_version
    );
    md += "Angles are to the scene's truth (gt or egt) where it has one; IoU is against the preprocessed mask M. \
           Time per scene is the estimate's wall time (loading, preprocessing, candidates, refinement).\n\n";

    md += "## Summary beside the thesis\n\n";
    md += "The thesis's Table 4 takes the ground-truth shadow as input, Table 5 ARShadowGAN's estimate \
           (a: solid, b: textured background); 16 synthetic scenes each, α 30°, r 3, s 3, 129 × 513. \
           Compare with Table 4 when the mask is the exact shadow (`gt`), with Table 5 for estimated masks.\n\n";
    let mut t = Table::new(&[
        "",
        ">umbra, this set",
        ">thesis Table 4 (GT shadow)",
        ">Table 5a (solid)",
        ">Table 5b (textured)",
    ]);
    let of16 = |k: usize| format!("{} % ({k}/16)", (100.0 * k as f64 / thesis::SCENES as f64).round());
    t.row(vec![
        "scenes (with truth)".into(),
        format!("{} ({})", s.scenes - s.failed, s.with_truth),
        "16".into(),
        "16".into(),
        "16".into(),
    ]);
    t.row(vec![
        "mean angle to truth".into(),
        deg(s.mean_angle_deg, 3),
        deg(Some(thesis::T4_MEAN_ANGLE), 3),
        deg(Some(thesis::T5A_MEAN_ANGLE), 1),
        deg(Some(thesis::T5B_MEAN_ANGLE), 1),
    ]);
    t.row(vec![
        "median angle".into(),
        deg(s.median_angle_deg, 3),
        deg(Some(thesis::T4_MEDIAN_ANGLE), 3),
        deg(Some(thesis::T5A_MEDIAN_ANGLE), 2),
        deg(Some(thesis::T5B_MEDIAN_ANGLE), 2),
    ]);
    t.row(vec![
        "max angle".into(),
        deg(s.max_angle_deg, 3),
        deg(Some(thesis::T4_MAX_ANGLE), 3),
        deg(Some(thesis::T5A_MAX_ANGLE), 3),
        deg(Some(thesis::T5B_MAX_ANGLE), 3),
    ]);
    t.row(vec![
        "under 1°".into(),
        pct(s.share_under_1deg),
        of16(thesis::T4_UNDER_1),
        of16(thesis::T5A_UNDER_1),
        of16(thesis::T5B_UNDER_1),
    ]);
    t.row(vec![
        "under 5°".into(),
        pct(s.share_under_5deg),
        of16(thesis::T4_UNDER_5),
        of16(thesis::T5A_UNDER_5),
        of16(thesis::T5B_UNDER_5),
    ]);
    t.row(vec![
        "mean IoU".into(),
        num(s.mean_iou, 4),
        num(Some(thesis::T4_MEAN_IOU), 3),
        num(Some(thesis::T5A_MEAN_IOU), 3),
        num(Some(thesis::T5B_MEAN_IOU), 3),
    ]);
    t.row(vec![
        "mean initial IoU → final".into(),
        format!("{} → {}", num(s.mean_initial_iou, 4), num(s.mean_iou, 4)),
        "–".into(),
        "–".into(),
        "–".into(),
    ]);
    t.row(vec![
        "mean initial angle → final".into(),
        format!("{} → {}", deg(s.mean_initial_angle_deg, 3), deg(s.mean_angle_deg, 3)),
        "–".into(),
        "–".into(),
        "–".into(),
    ]);
    t.row(vec![
        "mean IoU of the true light against M".into(),
        num(s.mean_truth_iou, 4),
        "–".into(),
        "–".into(),
        "–".into(),
    ]);
    let thesis_time = thesis::T6_SECONDS_PER_CAP * p.r as f64 * (p.m as f64 * p.n as f64) / (129.0 * 513.0);
    t.row(vec![
        "time per scene".into(),
        seconds(s.mean_seconds),
        format!(
            "≈ {} for this run's caps at Table 6's rate (5 min 37 s per 129 × 513 cap, ≈ 5 ms a direction)",
            seconds(Some(thesis_time))
        ),
        "".into(),
        "".into(),
    ]);
    md += &t.render();
    md += "\n";
    if let Some(c) = &s.coverage {
        md += &super::coverage::markdown_section(c);
    }

    md += "## Per scene (as the thesis's Tables 4 and 5)\n\n";
    let mut t = Table::new(&[
        "Scene",
        ">IoU initial",
        ">IoU",
        ">IoU of truth",
        ">Angle initial",
        ">Angle to truth",
        ">Evaluations",
        ">Time",
        "Notes",
    ]);
    for r in rows {
        match &r.outcome {
            Some(o) => t.row(vec![
                r.scene.clone(),
                format!("{:.5}", o.initial_iou),
                format!("{:.5}", o.iou),
                num(o.truth_iou, 5),
                deg(o.initial_angle_deg, 3),
                deg(o.angle_deg, 3),
                o.evaluations.to_string(),
                seconds(Some(o.seconds)),
                o.shadow_check.as_ref().and_then(|c| c.note.clone()).unwrap_or_default(),
            ]),
            None => t.row(vec![
                r.scene.clone(),
                "–".into(),
                "–".into(),
                "–".into(),
                "–".into(),
                "–".into(),
                "–".into(),
                "–".into(),
                format!("failed: {}", r.error.clone().unwrap_or_default()),
            ]),
        }
    }
    md += &t.render();
    md += "\n";

    md += "## Preprocessing\n\n";
    md += "The thesis keeps one contour of the mask (the brightest, filled). Where the true visible shadow is in \
           several pieces (an object that splits its own shadow, a shadow cut by the image border or by the \
           object's own image), that cannot represent it: the search then matches the kept piece only, and even the \
           true light scores below 1 against M. Checked against each scene's `gt` mask, or the truth's visible shadow \
           where a scene lists no `gt` mask.\n\n";
    let flagged: Vec<&Row> = rows
        .iter()
        .filter(|r| r.outcome.as_ref().and_then(|o| o.shadow_check.as_ref()).is_some_and(|c| c.note.is_some()))
        .collect();
    if flagged.is_empty() {
        let checked =
            rows.iter().filter(|r| r.outcome.as_ref().and_then(|o| o.shadow_check.as_ref()).is_some()).count();
        md += &format!(
            "Preprocessing keeps the whole true shadow in every checked scene ({checked} of {}).\n\n",
            rows.len()
        );
    } else {
        for r in flagged {
            if let Some((o, c)) = r.outcome.as_ref().and_then(|o| o.shadow_check.as_ref().map(|c| (o, c))) {
                md += &format!(
                    "- **{}**: {} ({} of {} px kept; {}); the true light scores IoU {} against M.\n",
                    r.scene,
                    c.note.clone().unwrap_or_default(),
                    c.pixels - c.dropped_pixels,
                    c.pixels,
                    c.source,
                    num(o.truth_iou, 4)
                );
            }
        }
        md += "\n";
    }
    md += "## Warnings\n\n";
    if s.warned_scenes.is_empty() {
        md += "No scene's answer raised a warning.\n\n";
    } else {
        md += &format!(
            "{} of {} scenes raised warnings (`umbra estimate --strict` exits with status 3 on these):\n\n",
            s.warned_scenes.len(),
            rows.len()
        );
        for w in &s.warned_scenes {
            md += &format!("- **{}**: {}\n", w.scene, w.codes.join(", "));
        }
        md += "\n";
    }

    if s.failed > 0 {
        md += "## Failed scenes\n\n";
        for f in &s.failed_scenes {
            md += &format!("- **{}**: {}\n", f.scene, f.error);
        }
        md += "\n";
    }

    if plan.pictures {
        md += "## Pictures\n\n";
        md += "Overlays (thesis figure 5): the shadow of the initial and of the final light against M over the frame; \
               TP red, FN green (mask only), FP blue (light's shadow only); yellow marks mask pixels preprocessing \
               dropped (not scored). Heatmaps (figure 7): each cap's IoU seen from above, φ outward from the cap's \
               center, θ counter-clockwise (each sample colors the cell inward and clockwise of it, so sectors are whole \
               cells); the chosen sectors outlined level by level, the best sample ringed, the truth crossed where it \
               lies in the cap.\n\n";
        for r in rows {
            let Some(o) = &r.outcome else { continue };
            md += &format!("### {}\n\n", r.scene);
            if let Some(p) = &o.overlay {
                md += &format!("![overlay of {}]({p})\n\n", r.scene);
            }
            if let Some(p) = &o.heatmap {
                md += &format!("![cap heatmap of {}]({p})\n\n", r.scene);
            }
        }
    }
    md
}

/// The scorers the rows ran on, for the report ("cpu", "cpu and gpu").
pub fn scorers_used(rows: &[Row]) -> String {
    let mut names: Vec<&str> = rows.iter().filter_map(|r| r.outcome.as_ref()).map(|o| o.scorer.as_str()).collect();
    names.sort();
    names.dedup();
    if names.is_empty() {
        "none ran".into()
    } else {
        format!("ran on {}", names.join(" and "))
    }
}

const DROPPED_COLOR: [u8; 3] = [240, 210, 30];

/// The overlay picture of one scene: the initial and the final light side by side over the
/// frame, TP red, FN green, FP blue, pixels preprocessing dropped yellow, with a legend.
pub fn overlay_picture(prepared: &Prepared, estimate: &Estimate, outcome: &Outcome, name: &str) -> Result<Vec<u8>> {
    let bg = background(&prepared.scene, &prepared.mask)?;
    // What the thresholded mask held before preprocessing kept one contour.
    let field = "inputs.mask";
    let raw = mask::load_gray(&prepared.mask_path, field)
        .map(|g| foreground(&g, prepared.scene.inputs.mask_black, prepared.preprocess.otsu_level))
        .unwrap_or_default();
    let mut any_dropped = false;
    let mut panel = |light| {
        let mut img = overlay(&prepared.scorer.visible_shadow(light), &prepared.mask, bg.clone());
        if raw.len() == prepared.mask.pixels.len() {
            // Dropped pixels: filled yellow where the light casts no shadow (elsewhere they
            // score as FP, blue), and outlined yellow everywhere so the lost pieces show.
            let shadow = prepared.scorer.visible_shadow(light);
            let (w, h) = (prepared.mask.width as usize, prepared.mask.height as usize);
            let dropped = |i: usize| raw[i] && !prepared.mask.pixels[i];
            for i in (0..raw.len()).filter(|&i| dropped(i)) {
                any_dropped = true;
                let (x, y) = (i % w, i / w);
                let edge = x == 0
                    || y == 0
                    || x + 1 == w
                    || y + 1 == h
                    || !dropped(i - 1)
                    || !dropped(i + 1)
                    || !dropped(i - w)
                    || !dropped(i + w);
                let p = img.get_pixel_mut(x as u32, y as u32);
                if edge {
                    p.0 = DROPPED_COLOR;
                } else if !shadow[i] {
                    for (v, d) in p.0.iter_mut().zip(DROPPED_COLOR) {
                        *v = ((*v as u16 * 2 + d as u16 * 3) / 5) as u8;
                    }
                }
            }
        }
        img
    };
    let initial = panel(estimate.initial.light);
    let last = panel(estimate.result.light);
    let (w, h) = initial.dimensions();
    let scale = (320 + w - 1) / w.max(1);
    let scale = scale.clamp(1, 8);
    let (pw, ph) = (w * scale, h * scale);
    let (pad, header, legend) = (12u32, 52u32, 56u32);
    let width = (2 * pw + 3 * pad).max(640);
    let mut canvas = RgbImage::from_pixel(width, header + ph + legend, Rgb([255, 255, 255]));
    for (k, img) in [initial, last].iter().enumerate() {
        let scaled = if scale > 1 { imageops::resize(img, pw, ph, imageops::FilterType::Nearest) } else { img.clone() };
        imageops::replace(&mut canvas, &scaled, (pad + k as u32 * (pw + pad)) as i64, header as i64);
    }
    let angle = |a: Option<f64>| a.map_or(String::new(), |a| format!(", {a:.3}° to truth"));
    let labels = [
        format!("initial: IoU {:.4}{}", outcome.initial_iou, angle(outcome.initial_angle_deg)),
        format!("final: IoU {:.4}{}", outcome.iou, angle(outcome.angle_deg)),
    ];
    charts::draw(&mut canvas, "overlay", |root| {
        text(
            root,
            &format!("{name}: mask {} ({} px after preprocessing)", outcome.mask_name, outcome.mask_pixels),
            (pad as i32, 6),
            16.0,
            &BLACK,
        )?;
        for (k, l) in labels.iter().enumerate() {
            text(root, l, ((pad + k as u32 * (pw + pad)) as i32, 28), 15.0, &BLACK)?;
        }
        let ly = (header + ph + 10) as i32;
        let mut items = vec![
            (TP_COLOR, "TP: light's shadow on the mask"),
            (FN_COLOR, "FN: mask only"),
            (FP_COLOR, "FP: light's shadow only"),
        ];
        if any_dropped {
            items.push((DROPPED_COLOR, "mask pixels preprocessing dropped (outlined; not scored)"));
        }
        let mut lx = pad as i32;
        let mut row = 0;
        for (c, label) in items {
            let wlabel = 26 + 8 * label.chars().count() as i32;
            if lx + wlabel > width as i32 {
                lx = pad as i32;
                row += 1;
            }
            let y = ly + row * 22;
            root.draw(&Rectangle::new([(lx, y + 2), (lx + 14, y + 14)], RGBColor(c[0], c[1], c[2]).filled()))?;
            text(root, label, (lx + 19, y), 14.0, &BLACK)?;
            lx += wlabel;
        }
        Ok(())
    })?;
    png_bytes(&canvas)
}

//! Fitting the calibrated bound (`search::bound`) on eval rows: the samples (features and the
//! error to the truth) of every row under the folders given, the fit per method, and its check
//! on rows it was not fitted on (coverage and sharpness per mask kind).
//!
//! The fit, per method, on rows with a truth: every estimate becomes a point of the
//! neighbour table (`search::bound`), its features scaled by `FEATURE_SCALE`, its target
//! ln(error / slope radius) and its weight 1 / (estimates of its mask kind: `gt`, `rotated`, …,
//! the name before its amount), so each kind counts equally. Estimates whose mask shows no
//! fault although the light is off (`shows_no_fault`) are left out and counted.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::coverage::{self, Coverage};
use super::rows::{read_row, Outcome};
use crate::search::bound::{BoundFeatures, CalibrationPoint, MethodModel, ERROR_FLOOR_DEG, FEATURES, NEIGHBOURS};
use crate::{Error, Result};

/// One estimate to fit or check on.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The folder given (a set's eval), for reports.
    pub source: String,
    pub scene: String,
    pub method: String,
    /// The mask's name (`gt`, `rotated_15deg`, …) and its kind (`gt`, `rotated`, …).
    pub mask: String,
    pub kind: String,
    pub features: BoundFeatures,
    pub angle_deg: f64,
}

pub use super::coverage::mask_kind;

/// Every row file under `dir` (any depth, in `scenes/` folders) with a bound and a truth.
pub fn collect(dir: &Path) -> Result<Vec<Sample>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    let source = dir.display().to_string();
    if !dir.is_dir() {
        return Err(Error::input(dir, "folder", "is not a folder of eval results"));
    }
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| Error::input(&d, "folder", format!("cannot read: {e}")))?;
        let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "json") && d.file_name().is_some_and(|n| n == "scenes") {
                let Some(row) = read_row(&p) else { continue };
                let Some(o) = row.outcome.as_ref() else { continue };
                if let Some(sample) = sample_of(&source, &row.scene, &row.method, o) {
                    out.push(sample);
                }
            }
        }
    }
    Ok(out)
}

fn sample_of(source: &str, scene: &str, method: &str, o: &Outcome) -> Option<Sample> {
    let mut features = o.bound_features?;
    // Rows written before the disagreement was stored: it is 1 − the row's IoU against M.
    if features.disagreement.is_nan() {
        features.disagreement = 1.0 - o.iou;
    }
    Some(Sample {
        source: source.to_string(),
        scene: scene.to_string(),
        method: method.to_string(),
        mask: o.mask_name.clone(),
        kind: mask_kind(&o.mask_name),
        features,
        angle_deg: o.angle_deg.filter(|a| a.is_finite())?,
    })
}

/// How far apart features count (`BoundFeatures::vector`): ln(disagreement), ln(gap), missing
/// and extra fractions, band share, ln(widest / median slope), ln(shadow pixels), ln(mask /
/// shadow pixels), ln(slope radius). A feature with a scale of 1e6 is not used. Chosen on the
/// calibration sets by coordinate descent on the 90 % interval score (docs/uncertainty.md).
pub const FEATURE_SCALE: [f64; FEATURES] = [1.0, 1e6, 0.03, 0.3, 0.3, 0.5, 1.5, 0.1, 3.0];

/// Below this disagreement (1 − IoU against the answer's shadow) a mask counts as that light's
/// shadow: masks from photos and from other renderers differ from the exact shadow by about
/// 0.5 % of their pixels along the outline.
pub const NO_FAULT_DISAGREEMENT: f64 = 0.01;

/// An estimate whose mask another light's shadow matches to within 1 % of its pixels while the
/// light is more than 1° off (a shadow turned about a cylinder's axis, a resized object's
/// shadow): the mask shows no fault, and no mask-only bound can cover it.
pub fn shows_no_fault(s: &Sample) -> bool {
    s.features.disagreement < NO_FAULT_DISAGREEMENT && s.angle_deg > 1.0
}

/// Equal total weight per mask kind.
fn kind_weights(samples: &[&Sample]) -> Vec<f64> {
    let mut per_kind: BTreeMap<&str, usize> = BTreeMap::new();
    for s in samples {
        *per_kind.entry(s.kind.as_str()).or_default() += 1;
    }
    samples.iter().map(|s| 1.0 / per_kind[s.kind.as_str()] as f64).collect()
}

/// The neighbour table of one method from `samples` (see the module's notes), and how many
/// estimates showed no fault and were left out.
pub fn fit(samples: &[&Sample]) -> Result<(MethodModel, usize)> {
    let kept: Vec<&Sample> = samples.iter().copied().filter(|s| !shows_no_fault(s)).collect();
    if kept.len() < NEIGHBOURS {
        return Err(Error::input(
            "calibration rows",
            "samples",
            format!("{} estimates with a truth and a bound; the fit needs at least {}", kept.len(), NEIGHBOURS),
        ));
    }
    let weights = kind_weights(&kept);
    let round = |v: f64| (v * 1e4).round() / 1e4;
    let points: Vec<CalibrationPoint> = kept
        .iter()
        .zip(&weights)
        .map(|(s, w)| {
            let x = s.features.vector();
            let mut p = [0.0; FEATURES + 2];
            for i in 0..FEATURES {
                p[i] = round(x[i] / FEATURE_SCALE[i]);
            }
            p[FEATURES] = round((s.angle_deg.max(ERROR_FLOOR_DEG) / s.features.unit_deg()).ln());
            p[FEATURES + 1] = *w;
            p
        })
        .collect();
    Ok((MethodModel { scale: FEATURE_SCALE, neighbours: NEIGHBOURS, points }, samples.len() - kept.len()))
}

/// The bound's coverage on `samples` under `model`, overall and per mask kind.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub overall: Option<Coverage>,
    pub per_kind: BTreeMap<String, Coverage>,
    pub per_source: BTreeMap<String, Coverage>,
}

/// Checks `model` on `samples`: each sample's radii recomputed from its features.
pub fn check(model: &MethodModel, samples: &[&Sample]) -> CheckReport {
    let item = |s: &Sample| (s.angle_deg, model.radii(&s.features), None);
    let group = |key: fn(&Sample) -> &str| {
        let mut map: BTreeMap<String, Vec<(f64, [f64; 4], Option<f64>)>> = BTreeMap::new();
        for s in samples {
            map.entry(key(s).to_string()).or_default().push(item(s));
        }
        map.into_iter().filter_map(|(k, v)| Some((k, coverage::coverage_of(v)?))).collect::<BTreeMap<_, _>>()
    };
    CheckReport {
        overall: coverage::coverage_of(samples.iter().map(|s| item(s)).collect()),
        per_kind: group(|s| &s.kind),
        per_source: group(|s| &s.source),
    }
}

/// The check's table in markdown: one row per group.
pub fn markdown_table(title: &str, groups: &BTreeMap<String, Coverage>, overall: Option<&Coverage>) -> String {
    let mut t = super::report::Table::new(&[
        title,
        ">n",
        ">50 %",
        ">68 %",
        ">90 %",
        ">95 %",
        ">median error",
        ">median radius90",
        ">radius90 / error",
        "sharp (≤ 4 × error + 0.05°)",
    ]);
    let pct = |v: f64| format!("{:.0} %", 100.0 * v);
    let mut row = |name: &str, c: &Coverage| {
        t.row(vec![
            name.to_string(),
            c.scenes.to_string(),
            pct(c.observed[0]),
            pct(c.observed[1]),
            pct(c.observed[2]),
            pct(c.observed[3]),
            format!("{:.3}°", c.median_angle_deg),
            format!("{:.3}°", c.median_radius90_deg),
            format!("{:.2}", c.sharpness),
            if coverage::sharp_enough(c) { "yes" } else { "no" }.to_string(),
        ]);
    };
    for (k, c) in groups {
        row(k, c);
    }
    if let Some(c) = overall {
        row("**all**", c);
    }
    t.render()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(kind: &str, disagreement: f64, slope: f64, angle: f64) -> Sample {
        Sample {
            source: "s".into(),
            scene: "x".into(),
            method: "umbra".into(),
            mask: format!("{kind}_1"),
            kind: kind.into(),
            features: BoundFeatures {
                gap: disagreement + 0.01,
                disagreement,
                slope_radius_deg: slope,
                slope_radius_max_deg: slope * 1.5,
                shadow_pixels: 5000.0,
                missing_fraction: 0.0,
                extra_fraction: 0.0,
                band_share: 1.0,
                mask_pixels: 5000.0,
                components: 1,
                initial_angle_deg: 0.1,
                answer_offset_deg: 0.0,
            },
            angle_deg: angle,
        }
    }

    #[test]
    fn the_table_covers_its_levels_in_each_regime() {
        // Two regimes: exact masks (no disagreement, errors 0.01 × slope) and faulty ones
        // (30 % disagreement, errors 5 × slope), each spread by e^(0.5 Z). Fresh draws of each
        // must be covered at about the nominal level, and the exact ones tightly.
        let mut rng = crate::base::SplitMix64::new(5);
        let mut draw = |n: usize| -> Vec<Sample> {
            (0..n)
                .map(|i| {
                    let slope = rng.range(-1.0, 1.0).exp();
                    // Box–Muller.
                    let z = (-2.0 * (1.0 - rng.unit()).ln()).sqrt() * (std::f64::consts::TAU * rng.unit()).cos();
                    let (kind, dis, scale) = if i % 2 == 0 { ("gt", 0.0, 0.01) } else { ("blobs", 0.3, 5.0) };
                    let mut s = sample(kind, dis, slope, scale * slope * (0.5 * z).exp());
                    // Shadows of every size, so that each estimate has its own neighbours.
                    s.features.shadow_pixels = rng.range(7.0, 10.0).exp();
                    s
                })
                .collect()
        };
        let fit_on = draw(800);
        let (model, left_out) = fit(&fit_on.iter().collect::<Vec<_>>()).unwrap();
        assert_eq!(left_out, 0);
        let fresh = draw(800);
        let report = check(&model, &fresh.iter().collect::<Vec<_>>());
        for kind in ["gt", "blobs"] {
            let c = &report.per_kind[kind];
            assert!((c.observed[2] - 0.9).abs() < 0.07, "{kind}: {:?}", c.observed);
            assert!((c.observed[0] - 0.5).abs() < 0.12, "{kind}: {:?}", c.observed);
        }
        // The exact masks' bound is about the exact masks' errors, not the faulty ones'.
        let exact = &report.per_kind["gt"];
        assert!(exact.median_radius90_deg < 4.0 * exact.median_angle_deg, "{exact:?}");
        // A mask that shows no fault with a large error is left out; too few rows are refused.
        let mut with_blind = fit_on.clone();
        with_blind.push(sample("rotated", 0.0, 1.0, 10.0));
        assert_eq!(fit(&with_blind.iter().collect::<Vec<_>>()).unwrap().1, 1);
        assert!(fit(&fit_on.iter().take(5).collect::<Vec<_>>()).is_err());
    }

    #[test]
    fn mask_kinds_are_the_names_before_their_amounts() {
        assert_eq!(mask_kind("rotated_15deg"), "rotated");
        assert_eq!(mask_kind("network_20deg_1.3"), "network");
        assert_eq!(mask_kind("gt"), "gt");
        assert_eq!(mask_kind("mask"), "gt");
    }
}

//! `umbra ablate`: the thesis's ablation (section 5.2.1) on a set.
//!
//! - Table 2 and appendix A: α ∈ {5, 15, 30, 45} × (r, s) ∈ {(1,0), (2,1), (2,2), (2,3), (3,1),
//!   (3,2), (3,3)} at one resolution (129 × 513 by default), after the initial-estimate row
//!   (α "-", r 0, s 0), with IoU and angle to the truth and "how much each value improved upon
//!   the initial estimation" in percent: IoU (v − v₀)/v₀, angle (θ₀ − θ)/θ₀.
//! - Table 3: the resolution study (97 × 449, 129 × 513, 161 × 577). Its cells are not printed
//!   with their r and s; they are the mean over the seven (r, s) pairs at each α — the thesis's
//!   r13 row at 129 × 513, 0.627 (20.81%) at 5°, is the mean of Table 2's seven 5° rows of r13
//!   (0.595 … 0.642), and likewise for every cell checked — so that is what is computed here.
//!
//! Every configuration of a scene reuses the scene's candidates (scored once): they do not
//! depend on α, r, s, m or n.

use std::collections::HashMap;
use std::path::Path;

use serde::Serialize;

use super::report::{csv_num, improvement_pct, thesis, with_change, Csv, Stats, Table};
use super::{load_complete_rows, write_json, AblateSpec, ConfigSpec, Kind, Plan, Row, SceneSet};
use crate::base::write_atomic;
use crate::search::Method;
use crate::search::SearchParams;
use crate::Result;

/// The thesis's α values.
pub const ALPHAS: [f64; 4] = [5.0, 15.0, 30.0, 45.0];
/// The thesis's (r, s) pairs, in its order.
pub const RS: [(u32, u32); 7] = [(1, 0), (2, 1), (2, 2), (2, 3), (3, 1), (3, 2), (3, 3)];
/// The resolutions of Table 3.
pub const RESOLUTIONS: [(u32, u32); 3] = [(97, 449), (129, 513), (161, 577)];

fn params(alpha_deg: f64, (r, s): (u32, u32), (m, n): (u32, u32)) -> SearchParams {
    SearchParams { alpha_deg, r, s, m, n }
}

/// The initial estimate's configuration (r = 0: the candidates only).
pub fn initial_params(m: u32, n: u32) -> SearchParams {
    SearchParams { alpha_deg: 30.0, r: 0, s: 0, m, n }
}

/// The plan: the initial estimate, the grid at `spec.m × spec.n`, and the grids of the
/// resolution study (configurations shared between them run once).
pub fn plan(set: &SceneSet, method: Method, mask: Option<&str>, spec: AblateSpec) -> Plan {
    let mut configs = vec![ConfigSpec::new(initial_params(spec.m, spec.n))];
    let mut add = |p: SearchParams| {
        let c = ConfigSpec::new(p);
        if !configs.iter().any(|x| x.key == c.key) {
            configs.push(c);
        }
    };
    for &a in &spec.alphas {
        for &rs in &spec.rs {
            add(params(a, rs, (spec.m, spec.n)));
        }
    }
    for &res in &spec.resolutions {
        for &a in &spec.alphas {
            for &rs in &spec.rs {
                add(params(a, rs, res));
            }
        }
    }
    let mut plan = Plan::new(Kind::Ablate, set, method, mask, configs);
    plan.ablate = Some(spec);
    plan
}

/// Rows by (scene, config key).
struct Index<'a> {
    rows: HashMap<(&'a str, &'a str), &'a Row>,
}

impl<'a> Index<'a> {
    fn new(rows: &'a [Row]) -> Index<'a> {
        Index { rows: rows.iter().map(|r| ((r.scene.as_str(), r.config.as_str()), r)).collect() }
    }
    fn get(&self, scene: &str, p: &SearchParams) -> Option<&'a Row> {
        self.rows.get(&(scene, super::config_key(p).as_str())).copied()
    }
}

/// One cell of the grid: IoU and angle with their changes against the initial estimate.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Cell {
    pub iou: Option<f64>,
    pub iou_change_pct: Option<f64>,
    pub angle_deg: Option<f64>,
    pub angle_change_pct: Option<f64>,
}

fn cell(index: &Index, scene: &str, p: &SearchParams, initial: &SearchParams) -> Cell {
    let o = index.get(scene, p).and_then(|r| r.outcome.as_ref());
    let o0 = index.get(scene, initial).and_then(|r| r.outcome.as_ref());
    let (iou, iou0) = (o.map(|o| o.iou), o0.map(|o| o.iou));
    let (ang, ang0) = (o.and_then(|o| o.angle_deg), o0.and_then(|o| o.angle_deg));
    Cell {
        iou,
        iou_change_pct: iou.zip(iou0).and_then(|(v, v0)| improvement_pct(v, v0, false)),
        angle_deg: ang,
        angle_change_pct: ang.zip(ang0).and_then(|(v, v0)| improvement_pct(v, v0, true)),
    }
}

/// Mean of the cells' fields, each over the cells that have it.
fn mean_cell(cells: &[Cell]) -> Cell {
    let mean = |f: fn(&Cell) -> Option<f64>| Stats::of(&cells.iter().filter_map(f).collect::<Vec<_>>()).mean;
    Cell {
        iou: mean(|c| c.iou),
        iou_change_pct: mean(|c| c.iou_change_pct),
        angle_deg: mean(|c| c.angle_deg),
        angle_change_pct: mean(|c| c.angle_change_pct),
    }
}

/// One line of the grid in the thesis's order: the initial row first (α None).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct GridLine {
    pub alpha_deg: Option<f64>,
    pub r: u32,
    pub s: u32,
}

fn grid_lines(spec: &AblateSpec) -> Vec<GridLine> {
    let mut lines = vec![GridLine { alpha_deg: None, r: 0, s: 0 }];
    for &a in &spec.alphas {
        for &(r, s) in &spec.rs {
            lines.push(GridLine { alpha_deg: Some(a), r, s });
        }
    }
    lines
}

fn line_params(l: &GridLine, spec: &AblateSpec, res: (u32, u32)) -> SearchParams {
    match l.alpha_deg {
        None => initial_params(spec.m, spec.n),
        Some(a) => params(a, (l.r, l.s), res),
    }
}

/// One resolution of the Table 3 study: per α, the mean cell over the (r, s) pairs and scenes.
pub type ResolutionAverage = ((u32, u32), Vec<(f64, Cell)>);

/// `ablation.json`: the grid averaged over the scenes, and the resolution study's averages.
#[derive(Debug, Clone, Serialize)]
pub struct AblateSummary {
    pub schema: u32,
    pub kind: String,
    pub set: String,
    pub method: String,
    pub mask: Option<String>,
    pub scenes: usize,
    pub failed: usize,
    pub m: u32,
    pub n: u32,
    pub grid_average: Vec<(GridLine, Cell)>,
    /// Per resolution, per α: the mean over the (r, s) pairs and scenes.
    pub resolution_average: Vec<ResolutionAverage>,
}

/// Writes `ablation.md`, `ablation.csv`, `resolution.csv` and `ablation.json` from the rows.
pub fn write_reports(out: &Path, plan: &Plan) -> Result<AblateSummary> {
    let rows = load_complete_rows(out, plan)?;
    let spec = plan.ablate.clone().unwrap_or(AblateSpec {
        alphas: ALPHAS.to_vec(),
        rs: RS.to_vec(),
        m: 129,
        n: 513,
        resolutions: RESOLUTIONS.to_vec(),
    });
    let index = Index::new(&rows);
    let initial = initial_params(spec.m, spec.n);
    let scenes = &plan.scenes;
    let ok_scenes: Vec<&String> = scenes.iter().filter(|s| index.get(s, &initial).is_some_and(|r| r.ok())).collect();
    let truth_word = truth_word(&rows);
    let lines = grid_lines(&spec);

    // The grid, per scene and averaged.
    let grid: Vec<Vec<Cell>> = scenes
        .iter()
        .map(|s| lines.iter().map(|l| cell(&index, s, &line_params(l, &spec, (spec.m, spec.n)), &initial)).collect())
        .collect();
    let ok_idx: Vec<usize> = scenes.iter().enumerate().filter(|(_, s)| ok_scenes.contains(s)).map(|(i, _)| i).collect();
    let average: Vec<Cell> =
        (0..lines.len()).map(|k| mean_cell(&ok_idx.iter().map(|&i| grid[i][k]).collect::<Vec<_>>())).collect();

    // The resolution study: per resolution, scene and α, the mean over the (r, s) pairs.
    let study = |res: (u32, u32), scene: &str, a: f64| -> Cell {
        mean_cell(&spec.rs.iter().map(|&rs| cell(&index, scene, &params(a, rs, res), &initial)).collect::<Vec<_>>())
    };
    let resolution_average: Vec<ResolutionAverage> = spec
        .resolutions
        .iter()
        .map(|&res| {
            (
                res,
                spec.alphas
                    .iter()
                    .map(|&a| (a, mean_cell(&ok_scenes.iter().map(|s| study(res, s, a)).collect::<Vec<_>>())))
                    .collect(),
            )
        })
        .collect();

    // CSV in the thesis's layout: per scene, the initial row, then α-major, (r, s) in order.
    let mut csv = Csv::new(&[
        "scene",
        "alpha_deg",
        "r",
        "s",
        "m",
        "n",
        "iou",
        "iou_change_pct",
        "angle_deg",
        "angle_change_pct",
        "status",
    ]);
    for (i, scene) in scenes.iter().enumerate() {
        for (k, l) in lines.iter().enumerate() {
            let c = grid[i][k];
            let p = line_params(l, &spec, (spec.m, spec.n));
            let status = index.get(scene, &p).map_or("missing".to_string(), |r| r.status.clone());
            csv.row(vec![
                scene.clone(),
                l.alpha_deg.map_or("-".into(), |a| format!("{a}")),
                l.r.to_string(),
                l.s.to_string(),
                spec.m.to_string(),
                spec.n.to_string(),
                csv_num(c.iou),
                csv_num(c.iou_change_pct),
                csv_num(c.angle_deg),
                csv_num(c.angle_change_pct),
                status,
            ]);
        }
    }
    write_atomic(&out.join("ablation.csv"), &csv.into_bytes())?;

    let mut csv = Csv::new(&["m", "n", "scene", "alpha_deg", "iou", "iou_change_pct", "angle_deg", "angle_change_pct"]);
    for &(res, ref avg) in &resolution_average {
        for scene in scenes {
            for &a in &spec.alphas {
                let c = study(res, scene, a);
                csv.row(vec![
                    res.0.to_string(),
                    res.1.to_string(),
                    scene.clone(),
                    format!("{a}"),
                    csv_num(c.iou),
                    csv_num(c.iou_change_pct),
                    csv_num(c.angle_deg),
                    csv_num(c.angle_change_pct),
                ]);
            }
        }
        for &(a, c) in avg {
            csv.row(vec![
                res.0.to_string(),
                res.1.to_string(),
                "Avg.".into(),
                format!("{a}"),
                csv_num(c.iou),
                csv_num(c.iou_change_pct),
                csv_num(c.angle_deg),
                csv_num(c.angle_change_pct),
            ]);
        }
    }
    write_atomic(&out.join("resolution.csv"), &csv.into_bytes())?;

    // Markdown.
    let mut md = String::new();
    md += &format!("# umbra ablate: {}\n\n", plan.set);
    md += &format!(
        "Method `{}`, mask {}; {} scenes, {} failed; umbra {}. The thesis's section 5.2.1: α ∈ {{{}}}, (r, s) ∈ {{{}}} \
         at {} × {} (Table 2, appendix A), and the resolution study of Table 3.\n\n",
        plan.method,
        plan.mask.as_deref().map_or("each scene's `[inputs] mask`".to_string(), |m| format!("`{m}`")),
        scenes.len(),
        scenes.len() - ok_scenes.len(),
        plan.umbra_version,
        spec.alphas.iter().map(|a| format!("{a}")).collect::<Vec<_>>().join(", "),
        spec.rs.iter().map(|(r, s)| format!("({r}, {s})")).collect::<Vec<_>>().join(", "),
        spec.m,
        spec.n
    );
    md += "As in the thesis, the first row is the initial estimate, and the percentages say how much each value \
           improved upon it: IoU (v − v₀)/v₀, angle (θ₀ − θ)/θ₀ (positive: closer to the truth). s = 0 behaves as \
           s = 1; with r = 1 the result is the first cap's best sample whatever s is.\n\n";

    // Table 2: an easy, a medium and a hard scene.
    let chosen = table2_scenes(&index, &ok_scenes, &spec);
    if !chosen.is_empty() {
        md += "## Table 2: an easy, a medium and a hard scene\n\n";
        md += &format!(
            "Chosen as the thesis chose r13, r09 and r16: by the angle to the truth at α 30°, r 3, s 3 (IoU where there is no truth) — {}.\n\n",
            chosen.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ")
        );
        let mut cols: Vec<String> = vec!["α".into(), "r".into(), "s".into()];
        for s in &chosen {
            cols.push(format!(">IoU ({s})"));
            cols.push(format!(">Angle to {truth_word} ({s})"));
        }
        let colrefs: Vec<&str> = cols.iter().map(String::as_str).collect();
        let mut t = Table::new(&colrefs);
        for (k, l) in lines.iter().enumerate() {
            let mut row = line_head(l);
            for s in &chosen {
                let i = scenes.iter().position(|x| x == *s).unwrap_or(0);
                row.extend(cell_strings(&grid[i][k]));
            }
            t.row(row);
        }
        md += &t.render();
        md += "\n";
    }

    md += "## Average over the scenes\n\n";
    md += "Each cell is the mean over the scenes that ran (the mean of the per-scene changes for the percentages). \
           The thesis's real scenes: mean IoU 0.638 at α 30° (+26 % over the initial estimate, Table 3b).\n\n";
    let mut t = Table::new(&["α", "r", "s", ">IoU", &format!(">Angle to {truth_word}")]);
    for (l, c) in lines.iter().zip(&average) {
        let mut row = line_head(l);
        row.extend(cell_strings(c));
        t.row(row);
    }
    md += &t.render();
    md += "\n";

    md += "## Appendix A: every scene\n\n";
    for (i, scene) in scenes.iter().enumerate() {
        md += &format!("### {scene}\n\n");
        if !ok_scenes.contains(&scene) {
            let err = index.get(scene, &initial).and_then(|r| r.error.clone()).unwrap_or_else(|| "no result".into());
            md += &format!("Failed: {err}\n\n");
            continue;
        }
        let mut t = Table::new(&["α", "r", "s", ">IoU", &format!(">Angle to {truth_word}")]);
        for (k, l) in lines.iter().enumerate() {
            let mut row = line_head(l);
            row.extend(cell_strings(&grid[i][k]));
            t.row(row);
        }
        md += &t.render();
        md += "\n";
    }

    if !spec.resolutions.is_empty() {
        md += "## Table 3: IoU and its increase per resolution\n\n";
        md += &format!(
            "Each cell: the mean over the {} (r, s) pairs at that α of the IoU and of its % increase over the initial \
             estimate (how the thesis's Table 3 cells relate to Table 2). The thesis's \"Avg.\" rows (16 real scenes) \
             are quoted below ours; our last row adds the mean angle to the {truth_word}.\n\n",
            spec.rs.len()
        );
        for (k, &(res, ref avg)) in resolution_average.iter().enumerate() {
            md += &format!("### ({}) Resolution {} × {}\n\n", (b'a' + k as u8) as char, res.0, res.1);
            let mut cols: Vec<String> = vec!["Scene".into()];
            cols.extend(spec.alphas.iter().map(|a| format!(">{a}°")));
            let colrefs: Vec<&str> = cols.iter().map(String::as_str).collect();
            let mut t = Table::new(&colrefs);
            for scene in scenes {
                let mut row = vec![scene.clone()];
                for &a in &spec.alphas {
                    let c = study(res, scene, a);
                    row.push(with_change(c.iou, c.iou_change_pct, 3, ""));
                }
                t.row(row);
            }
            let mut row = vec!["**Avg.**".to_string()];
            row.extend(avg.iter().map(|(_, c)| with_change(c.iou, c.iou_change_pct, 3, "")));
            t.row(row);
            let mut row = vec![format!("Avg. angle to {truth_word}")];
            row.extend(avg.iter().map(|(_, c)| with_change(c.angle_deg, c.angle_change_pct, 3, "°")));
            t.row(row);
            if let Some((_, quoted)) = thesis::T3_AVG.iter().find(|(r, _)| *r == res) {
                if spec.alphas == ALPHAS {
                    let mut row = vec!["thesis Avg. (real scenes)".to_string()];
                    row.extend(quoted.iter().map(|(v, c)| format!("{v:.3} ({c:.2}%)")));
                    t.row(row);
                }
            }
            md += &t.render();
            md += "\n";
        }
    }
    write_atomic(&out.join("ablation.md"), md.as_bytes())?;

    let summary = AblateSummary {
        schema: super::SCHEMA,
        kind: "ablate".into(),
        set: plan.set.clone(),
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        scenes: scenes.len(),
        failed: scenes.len() - ok_scenes.len(),
        m: spec.m,
        n: spec.n,
        grid_average: lines.iter().copied().zip(average.iter().copied()).collect(),
        resolution_average,
    };
    write_json(&out.join("ablation.json"), &summary)?;
    Ok(summary)
}

/// "GT" or "EGT" as the rows' truths are; "truth" when mixed or absent.
fn truth_word(rows: &[Row]) -> &'static str {
    let kinds: Vec<&str> = rows.iter().filter_map(|r| r.outcome.as_ref()?.truth_kind.as_deref()).collect();
    if !kinds.is_empty() && kinds.iter().all(|k| *k == "gt") {
        "GT"
    } else if !kinds.is_empty() && kinds.iter().all(|k| *k == "egt") {
        "EGT"
    } else {
        "truth"
    }
}

fn line_head(l: &GridLine) -> Vec<String> {
    vec![l.alpha_deg.map_or("-".into(), |a| format!("{a}")), l.r.to_string(), l.s.to_string()]
}

/// IoU with 3 decimals as the thesis prints it; angles with 3 (Table 4's precision: Table 2's
/// 2 decimals would print exact masks' errors as 0.00°).
fn cell_strings(c: &Cell) -> Vec<String> {
    vec![with_change(c.iou, c.iou_change_pct, 3, ""), with_change(c.angle_deg, c.angle_change_pct, 3, "°")]
}

/// The easiest, a median and the hardest scene by the default configuration's angle (or IoU),
/// in that order; all of them when there are three or fewer.
fn table2_scenes<'a>(index: &Index, ok: &[&'a String], spec: &AblateSpec) -> Vec<&'a String> {
    let default = params(30.0, (3, 3), (spec.m, spec.n));
    let key = |s: &str| -> Option<f64> {
        let o = index.get(s, &default).and_then(|r| r.outcome.as_ref())?;
        Some(o.angle_deg.unwrap_or(-o.iou))
    };
    let mut ranked: Vec<(&'a String, f64)> = ok.iter().map(|s| (*s, key(s).unwrap_or(f64::INFINITY))).collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(b.0)));
    if ranked.len() <= 3 {
        return ranked.into_iter().map(|(s, _)| s).collect();
    }
    let k = ranked.len();
    vec![ranked[0].0, ranked[k / 2].0, ranked[k - 1].0]
}

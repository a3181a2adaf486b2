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

use super::report::{csv_num, improvement_pct, thesis, with_change, Csv, Resolution, Stats, Table};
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
    let ablation = Ablation::of(plan, &rows);
    write_atomic(&out.join("ablation.csv"), &grid_csv(&ablation))?;
    write_atomic(&out.join("resolution.csv"), &resolution_csv(&ablation))?;
    write_atomic(&out.join("ablation.md"), markdown(plan, &ablation).as_bytes())?;
    let summary = summary(plan, &ablation);
    write_json(&out.join("ablation.json"), &summary)?;
    Ok(summary)
}

// ---------------------------------------------------------------------------------------------
// The model: every figure the reports show, computed once from the rows. The writers below
// only format it.

/// The ablation's figures: the grid per scene and averaged, Table 2's scenes, and the
/// resolution study.
struct Ablation {
    spec: AblateSpec,
    /// What the angles are to, in the column headers: "GT", "EGT" or "truth".
    truth_word: &'static str,
    /// The grid's lines in the thesis's order, the initial estimate first.
    lines: Vec<GridLine>,
    /// Per scene, in set order.
    scenes: Vec<SceneGrid>,
    /// Per line: the mean over the scenes that ran.
    average: Vec<Cell>,
    /// Table 2's easy, medium and hard scene, as indices into `scenes`.
    table2: Vec<usize>,
    /// Table 3: one study per resolution.
    resolutions: Vec<ResolutionStudy>,
}

/// One scene's grid at the spec's m × n.
struct SceneGrid {
    name: String,
    /// Why the scene did not run (its initial estimate failed or has no row); None when it ran.
    failure: Option<String>,
    /// Per grid line: the cell, and its row's status ("missing" where there is no row).
    cells: Vec<Cell>,
    statuses: Vec<String>,
}

/// One resolution of the Table 3 study.
struct ResolutionStudy {
    resolution: Resolution,
    /// Per scene (set order), per α: the mean cell over the (r, s) pairs.
    scenes: Vec<Vec<Cell>>,
    /// Per α: the mean of those cells over the scenes that ran.
    average: Vec<(f64, Cell)>,
}

impl Ablation {
    fn of(plan: &Plan, rows: &[Row]) -> Ablation {
        let spec = plan.ablate.clone().unwrap_or_else(thesis_spec);
        let index = Index::new(rows);
        let lines = grid_lines(&spec);
        let scenes: Vec<SceneGrid> = plan.scenes.iter().map(|s| scene_grid(&index, s, &lines, &spec)).collect();
        let ran: Vec<usize> = (0..scenes.len()).filter(|&i| scenes[i].failure.is_none()).collect();
        let average =
            (0..lines.len()).map(|k| mean_cell(&ran.iter().map(|&i| scenes[i].cells[k]).collect::<Vec<_>>())).collect();
        let resolutions =
            spec.resolutions.iter().map(|&res| resolution_study(&index, &plan.scenes, &ran, &spec, res)).collect();
        let table2 = table2_scenes(&index, &plan.scenes, &ran, &spec);
        Ablation { truth_word: truth_word(rows), lines, scenes, average, table2, resolutions, spec }
    }

    fn failed(&self) -> usize {
        self.scenes.iter().filter(|s| s.failure.is_some()).count()
    }
}

/// The thesis's ablation at 129 × 513, for a plan that carries no spec of its own.
fn thesis_spec() -> AblateSpec {
    AblateSpec { alphas: ALPHAS.to_vec(), rs: RS.to_vec(), m: 129, n: 513, resolutions: RESOLUTIONS.to_vec() }
}

fn scene_grid(index: &Index, scene: &str, lines: &[GridLine], spec: &AblateSpec) -> SceneGrid {
    let initial = initial_params(spec.m, spec.n);
    let initial_row = index.get(scene, &initial);
    let failure = match initial_row {
        Some(r) if r.ok() => None,
        _ => Some(initial_row.and_then(|r| r.error.clone()).unwrap_or_else(|| "no result".into())),
    };
    let line_params: Vec<SearchParams> = lines.iter().map(|l| line_params(l, spec, (spec.m, spec.n))).collect();
    SceneGrid {
        name: scene.to_string(),
        failure,
        cells: line_params.iter().map(|p| cell(index, scene, p, &initial)).collect(),
        statuses: line_params
            .iter()
            .map(|p| index.get(scene, p).map_or("missing".to_string(), |r| r.status.clone()))
            .collect(),
    }
}

/// One resolution's study: per scene and α the mean cell over the (r, s) pairs (how the
/// thesis's Table 3 cells relate to Table 2), and per α the mean of those over the scenes that
/// ran (`ran`, indices into `scenes`). The changes are against the initial estimate at the
/// grid's m × n.
fn resolution_study(
    index: &Index,
    scenes: &[String],
    ran: &[usize],
    spec: &AblateSpec,
    resolution: Resolution,
) -> ResolutionStudy {
    let initial = initial_params(spec.m, spec.n);
    let mean_over_rs = |scene: &str, alpha: f64| -> Cell {
        mean_cell(
            &spec.rs.iter().map(|&rs| cell(index, scene, &params(alpha, rs, resolution), &initial)).collect::<Vec<_>>(),
        )
    };
    let per_scene: Vec<Vec<Cell>> =
        scenes.iter().map(|scene| spec.alphas.iter().map(|&alpha| mean_over_rs(scene, alpha)).collect()).collect();
    let average = spec
        .alphas
        .iter()
        .enumerate()
        .map(|(j, &alpha)| (alpha, mean_cell(&ran.iter().map(|&i| per_scene[i][j]).collect::<Vec<_>>())))
        .collect();
    ResolutionStudy { resolution, scenes: per_scene, average }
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

/// The easiest, a median and the hardest of the scenes that ran (`ran`, indices into
/// `scenes`) by the default configuration's angle (or IoU), in that order; all of them when
/// there are three or fewer.
fn table2_scenes(index: &Index, scenes: &[String], ran: &[usize], spec: &AblateSpec) -> Vec<usize> {
    let default = params(30.0, (3, 3), (spec.m, spec.n));
    let key = |s: &str| -> Option<f64> {
        let o = index.get(s, &default).and_then(|r| r.outcome.as_ref())?;
        Some(o.angle_deg.unwrap_or(-o.iou))
    };
    let mut ranked: Vec<(usize, f64)> = ran.iter().map(|&i| (i, key(&scenes[i]).unwrap_or(f64::INFINITY))).collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1).then(scenes[a.0].cmp(&scenes[b.0])));
    if ranked.len() <= 3 {
        return ranked.into_iter().map(|(i, _)| i).collect();
    }
    let k = ranked.len();
    vec![ranked[0].0, ranked[k / 2].0, ranked[k - 1].0]
}

/// `ablation.json`: the grid's average and the resolution study's averages.
fn summary(plan: &Plan, ablation: &Ablation) -> AblateSummary {
    AblateSummary {
        schema: super::SCHEMA,
        kind: "ablate".into(),
        set: plan.set.clone(),
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        scenes: ablation.scenes.len(),
        failed: ablation.failed(),
        m: ablation.spec.m,
        n: ablation.spec.n,
        grid_average: ablation.lines.iter().copied().zip(ablation.average.iter().copied()).collect(),
        resolution_average: ablation.resolutions.iter().map(|r| (r.resolution, r.average.clone())).collect(),
    }
}

// ---------------------------------------------------------------------------------------------
// CSV

/// `ablation.csv`: one row per scene and grid line.
const GRID_CSV_COLUMNS: [&str; 11] =
    ["scene", "alpha_deg", "r", "s", "m", "n", "iou", "iou_change_pct", "angle_deg", "angle_change_pct", "status"];

/// `resolution.csv`: one row per resolution, scene (or "Avg.") and α.
const RESOLUTION_CSV_COLUMNS: [&str; 8] =
    ["m", "n", "scene", "alpha_deg", "iou", "iou_change_pct", "angle_deg", "angle_change_pct"];

/// `ablation.csv` in the thesis's layout: per scene, the initial row, then α-major, (r, s) in
/// order.
fn grid_csv(ablation: &Ablation) -> Vec<u8> {
    let mut csv = Csv::new(&GRID_CSV_COLUMNS);
    for scene in &ablation.scenes {
        for ((line, cell), status) in ablation.lines.iter().zip(&scene.cells).zip(&scene.statuses) {
            let mut row = vec![scene.name.clone()];
            row.extend(line_head(line));
            row.extend([ablation.spec.m.to_string(), ablation.spec.n.to_string()]);
            row.extend(cell_csv(cell));
            row.push(status.clone());
            csv.row(row);
        }
    }
    csv.into_bytes()
}

/// `resolution.csv`: per resolution, every scene's cells α by α, then the averages.
fn resolution_csv(ablation: &Ablation) -> Vec<u8> {
    let mut csv = Csv::new(&RESOLUTION_CSV_COLUMNS);
    for study in &ablation.resolutions {
        let (m, n) = study.resolution;
        let mut add = |scene: &str, alpha: f64, cell: &Cell| {
            let mut row = vec![m.to_string(), n.to_string(), scene.to_string(), format!("{alpha}")];
            row.extend(cell_csv(cell));
            csv.row(row);
        };
        for (scene, cells) in ablation.scenes.iter().zip(&study.scenes) {
            for (&alpha, cell) in ablation.spec.alphas.iter().zip(cells) {
                add(&scene.name, alpha, cell);
            }
        }
        for (alpha, cell) in &study.average {
            add("Avg.", *alpha, cell);
        }
    }
    csv.into_bytes()
}

/// A cell's four figures for CSV, at full precision.
fn cell_csv(c: &Cell) -> [String; 4] {
    [csv_num(c.iou), csv_num(c.iou_change_pct), csv_num(c.angle_deg), csv_num(c.angle_change_pct)]
}

// ---------------------------------------------------------------------------------------------
// Markdown

/// `ablation.md`: the introduction, Table 2, the average over the scenes, appendix A (every
/// scene) and Table 3.
fn markdown(plan: &Plan, ablation: &Ablation) -> String {
    let mut md = intro(plan, ablation);
    md += &table2_section(ablation);
    md += &average_section(ablation);
    md += &appendix_section(ablation);
    md += &table3_section(ablation);
    md
}

fn intro(plan: &Plan, ablation: &Ablation) -> String {
    let spec = &ablation.spec;
    let mut md = format!("# umbra ablate: {}\n\n", plan.set);
    md += &format!(
        "Method `{}`, mask {}; {} scenes, {} failed; umbra {}. The thesis's section 5.2.1: α ∈ {{{}}}, (r, s) ∈ {{{}}} \
         at {} × {} (Table 2, appendix A), and the resolution study of Table 3.\n\n",
        plan.method,
        plan.mask.as_deref().map_or("each scene's `[inputs] mask`".to_string(), |m| format!("`{m}`")),
        ablation.scenes.len(),
        ablation.failed(),
        plan.umbra_version,
        spec.alphas.iter().map(|a| format!("{a}")).collect::<Vec<_>>().join(", "),
        spec.rs.iter().map(|(r, s)| format!("({r}, {s})")).collect::<Vec<_>>().join(", "),
        spec.m,
        spec.n
    );
    md += "As in the thesis, the first row is the initial estimate, and the percentages say how much each value \
           improved upon it: IoU (v − v₀)/v₀, angle (θ₀ − θ)/θ₀ (positive: closer to the truth). s = 0 behaves as \
           s = 1; with r = 1 the result is the first cap's best sample whatever s is.\n\n";
    md
}

/// Table 2: the grids of an easy, a medium and a hard scene side by side (nothing when no
/// scene ran).
fn table2_section(ablation: &Ablation) -> String {
    if ablation.table2.is_empty() {
        return String::new();
    }
    let chosen: Vec<&SceneGrid> = ablation.table2.iter().map(|&i| &ablation.scenes[i]).collect();
    let mut md = "## Table 2: an easy, a medium and a hard scene\n\n".to_string();
    md += &format!(
        "Chosen as the thesis chose r13, r09 and r16: by the angle to the truth at α 30°, r 3, s 3 (IoU where there is no truth) — {}.\n\n",
        chosen.iter().map(|s| format!("`{}`", s.name)).collect::<Vec<_>>().join(", ")
    );
    let mut columns: Vec<String> = vec!["α".into(), "r".into(), "s".into()];
    for s in &chosen {
        columns.push(format!(">IoU ({})", s.name));
        columns.push(format!(">Angle to {} ({})", ablation.truth_word, s.name));
    }
    let mut t = Table::new(&columns.iter().map(String::as_str).collect::<Vec<_>>());
    for (k, line) in ablation.lines.iter().enumerate() {
        let mut row = line_head(line);
        for s in &chosen {
            row.extend(cell_strings(&s.cells[k]));
        }
        t.row(row);
    }
    md += &t.render();
    md += "\n";
    md
}

fn average_section(ablation: &Ablation) -> String {
    let mut md = "## Average over the scenes\n\n".to_string();
    md += "Each cell is the mean over the scenes that ran (the mean of the per-scene changes for the percentages). \
           The thesis's real scenes: mean IoU 0.638 at α 30° (+26 % over the initial estimate, Table 3b).\n\n";
    md += &grid_table(ablation, &ablation.average).render();
    md += "\n";
    md
}

/// Appendix A: every scene's grid, or why it failed.
fn appendix_section(ablation: &Ablation) -> String {
    let mut md = "## Appendix A: every scene\n\n".to_string();
    for scene in &ablation.scenes {
        md += &format!("### {}\n\n", scene.name);
        match &scene.failure {
            Some(error) => md += &format!("Failed: {error}\n\n"),
            None => {
                md += &grid_table(ablation, &scene.cells).render();
                md += "\n";
            }
        }
    }
    md
}

/// Table 3: per resolution, the mean over the (r, s) pairs per scene and α (nothing without
/// resolutions).
fn table3_section(ablation: &Ablation) -> String {
    if ablation.resolutions.is_empty() {
        return String::new();
    }
    let mut md = "## Table 3: IoU and its increase per resolution\n\n".to_string();
    md += &format!(
        "Each cell: the mean over the {} (r, s) pairs at that α of the IoU and of its % increase over the initial \
         estimate (how the thesis's Table 3 cells relate to Table 2). The thesis's \"Avg.\" rows (16 real scenes) \
         are quoted below ours; our last row adds the mean angle to the {}.\n\n",
        ablation.spec.rs.len(),
        ablation.truth_word
    );
    for (k, study) in ablation.resolutions.iter().enumerate() {
        let (m, n) = study.resolution;
        md += &format!("### ({}) Resolution {m} × {n}\n\n", (b'a' + k as u8) as char);
        md += &resolution_table(ablation, study).render();
        md += "\n";
    }
    md
}

/// One resolution of Table 3: a row per scene, our averages of IoU and angle, and the thesis's
/// "Avg." row where the thesis has this resolution and the columns are its α values.
fn resolution_table(ablation: &Ablation, study: &ResolutionStudy) -> Table {
    let mut columns: Vec<String> = vec!["Scene".into()];
    columns.extend(ablation.spec.alphas.iter().map(|alpha| format!(">{alpha}°")));
    let mut t = Table::new(&columns.iter().map(String::as_str).collect::<Vec<_>>());
    let iou = |c: &Cell| with_change(c.iou, c.iou_change_pct, 3, "");
    for (scene, cells) in ablation.scenes.iter().zip(&study.scenes) {
        let mut row = vec![scene.name.clone()];
        row.extend(cells.iter().map(iou));
        t.row(row);
    }
    let mut row = vec!["**Avg.**".to_string()];
    row.extend(study.average.iter().map(|(_, c)| iou(c)));
    t.row(row);
    let mut row = vec![format!("Avg. angle to {}", ablation.truth_word)];
    row.extend(study.average.iter().map(|(_, c)| with_change(c.angle_deg, c.angle_change_pct, 3, "°")));
    t.row(row);
    if let Some((_, quoted)) = thesis::T3_AVG.iter().find(|(r, _)| *r == study.resolution) {
        if ablation.spec.alphas == ALPHAS {
            let mut row = vec!["thesis Avg. (real scenes)".to_string()];
            row.extend(quoted.iter().map(|(v, c)| format!("{v:.3} ({c:.2}%)")));
            t.row(row);
        }
    }
    t
}

/// The grid's lines with one scene's cells, or the average's.
fn grid_table(ablation: &Ablation, cells: &[Cell]) -> Table {
    let mut t = Table::new(&["α", "r", "s", ">IoU", &format!(">Angle to {}", ablation.truth_word)]);
    for (line, cell) in ablation.lines.iter().zip(cells) {
        let mut row = line_head(line);
        row.extend(cell_strings(cell));
        t.row(row);
    }
    t
}

/// A line's α ("-" for the initial estimate), r and s.
fn line_head(l: &GridLine) -> Vec<String> {
    vec![l.alpha_deg.map_or("-".into(), |a| format!("{a}")), l.r.to_string(), l.s.to_string()]
}

/// IoU with 3 decimals as the thesis prints it; angles with 3 (Table 4's precision: Table 2's
/// 2 decimals would print exact masks' errors as 0.00°).
fn cell_strings(c: &Cell) -> Vec<String> {
    vec![with_change(c.iou, c.iou_change_pct, 3, ""), with_change(c.angle_deg, c.angle_change_pct, 3, "°")]
}

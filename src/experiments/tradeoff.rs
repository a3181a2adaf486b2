//! `umbra tradeoff`: sweeps m × n, α, r and s over a set, and weighs time per scene against the
//! mean angle to the truth and the mean IoU: a CSV of every configuration, a PNG chart with the
//! Pareto fronts marked, and a report that places the presets (`--preset fast|default|precise`,
//! src/search/presets.rs) on the fronts and says which configurations this run would suggest.
//!
//! With r = 1 the result is the first cap's best sample whatever s is, so r = 1 runs with one
//! s only. The presets' configurations always run, so the report can place them.

use std::path::Path;

use serde::Serialize;

use super::charts::{tradeoff_chart, ChartPanel, ChartPoint};
use super::report::{csv_num, deg, num, seconds, Csv, Stats, Table};
use super::{load_complete_rows, write_json, ConfigSpec, Kind, Plan, Row, SceneSet, TradeoffSpec};
use crate::base::write_atomic;
use crate::report::overlay::png_bytes;
use crate::search::presets::{self, PRESETS};
use crate::search::Method;
use crate::search::SearchParams;
use crate::Result;

/// The default sweep.
pub fn default_spec() -> TradeoffSpec {
    TradeoffSpec {
        resolutions: vec![(17, 65), (33, 129), (65, 257), (129, 513)],
        alphas: vec![15.0, 30.0, 45.0],
        rs: vec![1, 2, 3, 4],
        ss: vec![1, 2, 3],
    }
}

/// The plan: every combination of the axes (r = 1 with the first s only), then the presets.
pub fn plan(set: &SceneSet, method: Method, mask: Option<&str>, spec: TradeoffSpec) -> Plan {
    let mut configs: Vec<ConfigSpec> = Vec::new();
    let mut add = |p: SearchParams| {
        let c = ConfigSpec::new(p);
        if !configs.iter().any(|x| x.key == c.key) {
            configs.push(c);
        }
    };
    for &(m, n) in &spec.resolutions {
        for &alpha_deg in &spec.alphas {
            for &r in &spec.rs {
                let ss: &[u32] = if r <= 1 { &spec.ss[..spec.ss.len().min(1)] } else { &spec.ss };
                for &s in ss {
                    add(SearchParams { alpha_deg, r, s, m, n });
                }
            }
        }
    }
    for p in &PRESETS {
        add(p.params);
    }
    let mut plan = Plan::new(Kind::Tradeoff, set, method, mask, configs);
    plan.tradeoff = Some(spec);
    plan
}

/// One configuration's figures over the set.
#[derive(Debug, Clone, Serialize)]
pub struct Point {
    pub key: String,
    pub params: SearchParams,
    /// Scenes that ran with this configuration.
    pub scenes: usize,
    pub failed: usize,
    pub mean_seconds: Option<f64>,
    /// Of which the refinement (the rest — loading, preprocessing, candidates — is the same
    /// for every configuration of a scene).
    pub mean_refine_seconds: Option<f64>,
    pub mean_evaluations: Option<f64>,
    pub mean_angle_deg: Option<f64>,
    pub median_angle_deg: Option<f64>,
    pub max_angle_deg: Option<f64>,
    pub mean_iou: Option<f64>,
    /// On the front of (refinement time ↓, mean angle ↓) / (refinement time ↓, mean IoU ↑).
    pub front_angle: bool,
    pub front_iou: bool,
    /// The preset with exactly these parameters.
    pub preset: Option<String>,
}

/// What this run suggests for each preset, and where umbra's presets lie.
#[derive(Debug, Clone, Serialize)]
pub struct Suggestion {
    pub preset: String,
    pub rule: String,
    pub suggested: Option<String>,
    pub shipped: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct TradeoffSummary {
    pub schema: u32,
    pub kind: String,
    pub set: String,
    pub method: String,
    pub mask: Option<String>,
    pub scenes: usize,
    /// Whether the fronts use the angle (the scenes have truths) or IoU only.
    pub measure: String,
    pub points: Vec<Point>,
    pub suggestions: Vec<Suggestion>,
}

/// The non-dominated points of (cost ↓, value ↓): no other point is at least as good in both
/// and better in one. Returns a flag per point; points without both figures are never on it.
pub fn pareto_front(points: &[(Option<f64>, Option<f64>)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(c, v)| {
            let (Some(c), Some(v)) = (c, v) else { return false };
            !points.iter().any(|&(c2, v2)| match (c2, v2) {
                (Some(c2), Some(v2)) => c2 <= c && v2 <= v && (c2 < c || v2 < v),
                _ => false,
            })
        })
        .collect()
}

fn aggregate(key: &str, params: SearchParams, rows: &[&Row]) -> Point {
    let ok: Vec<&Row> = rows.iter().copied().filter(|r| r.ok()).collect();
    let f = |g: fn(&super::Outcome) -> Option<f64>| {
        ok.iter().filter_map(|r| r.outcome.as_ref().and_then(g)).collect::<Vec<f64>>()
    };
    let angles = Stats::of(&f(|o| o.angle_deg));
    Point {
        key: key.to_string(),
        params,
        scenes: ok.len(),
        failed: rows.len() - ok.len(),
        mean_seconds: Stats::of(&f(|o| Some(o.seconds))).mean,
        mean_refine_seconds: Stats::of(&f(|o| Some(o.seconds_refine))).mean,
        mean_evaluations: Stats::of(&f(|o| Some(o.evaluations as f64))).mean,
        mean_angle_deg: angles.mean,
        median_angle_deg: angles.median,
        max_angle_deg: angles.max,
        mean_iou: Stats::of(&f(|o| Some(o.iou))).mean,
        front_angle: false,
        front_iou: false,
        preset: presets::matching(&params).map(|p| p.name.to_string()),
    }
}

fn describe(p: &SearchParams) -> String {
    format!("α {}°, r {}, s {}, {} × {}", p.alpha_deg, p.r, p.s, p.m, p.n)
}

/// Writes `tradeoff.csv`, `tradeoff.png`, `tradeoff.md` and `tradeoff.json` from the rows.
pub fn write_reports(out: &Path, plan: &Plan) -> Result<TradeoffSummary> {
    let rows = load_complete_rows(out, plan)?;
    let tradeoff = Tradeoff::of(plan, &rows);
    write_atomic(&out.join("tradeoff.csv"), &csv(&tradeoff))?;
    write_atomic(&out.join("tradeoff.png"), &chart(plan, &tradeoff)?)?;
    write_atomic(&out.join("tradeoff.md"), markdown(plan, &tradeoff).as_bytes())?;
    let summary = summary(plan, &tradeoff);
    write_json(&out.join("tradeoff.json"), &summary)?;
    Ok(summary)
}

// ---------------------------------------------------------------------------------------------
// The model: every figure the reports show, computed once from the rows. The writers below
// only format it.

/// The tradeoff's figures: every configuration's point with its fronts marked, the front the
/// suggestions use, and the presets.
struct Tradeoff {
    /// One per configuration, in the plan's order.
    points: Vec<Point>,
    /// What the front and the suggestions weigh against time.
    measure: Measure,
    /// The points on `measure`'s front, as indices into `points`, fastest first.
    front: Vec<usize>,
    /// Fast, default and precise: what this run suggests, and the shipped preset's point.
    presets: Vec<PresetPlace>,
    /// The time per scene no configuration changes (loading, preprocessing, candidates).
    fixed_seconds: Option<f64>,
}

/// What the front and the suggestions weigh against time: the mean angle to the truth when the
/// scenes have truths, else the mean IoU.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Measure {
    Angle,
    Iou,
}

impl Measure {
    /// A point's error, lower is better: its mean angle, or 1 − its mean IoU.
    fn error(self, p: &Point) -> Option<f64> {
        match self {
            Measure::Angle => p.mean_angle_deg,
            Measure::Iou => p.mean_iou.map(|v| 1.0 - v),
        }
    }

    fn on_front(self, p: &Point) -> bool {
        match self {
            Measure::Angle => p.front_angle,
            Measure::Iou => p.front_iou,
        }
    }
}

/// One preset of the report: this run's suggestion, and the point of the parameters umbra
/// ships (None where the plan did not run them).
struct PresetPlace {
    suggestion: Suggestion,
    shipped: Option<usize>,
}

impl Tradeoff {
    fn of(plan: &Plan, rows: &[Row]) -> Tradeoff {
        let mut points: Vec<Point> = plan
            .configs
            .iter()
            .map(|c| aggregate(&c.key, c.params, &rows.iter().filter(|r| r.config == c.key).collect::<Vec<_>>()))
            .collect();
        mark_fronts(&mut points);
        let measure = if points.iter().any(|p| p.mean_angle_deg.is_some()) { Measure::Angle } else { Measure::Iou };
        let mut front: Vec<usize> = (0..points.len()).filter(|&i| measure.on_front(&points[i])).collect();
        let refine_seconds = |i: usize| points[i].mean_refine_seconds.unwrap_or(0.0);
        front.sort_by(|&a, &b| refine_seconds(a).total_cmp(&refine_seconds(b)));
        let presets = suggestions(&points, measure)
            .into_iter()
            .map(|suggestion| {
                let shipped = presets::by_name(&suggestion.preset)
                    .and_then(|preset| points.iter().position(|p| p.params == preset.params));
                PresetPlace { suggestion, shipped }
            })
            .collect();
        let fixed_seconds = Stats::of(
            &points.iter().filter_map(|p| Some(p.mean_seconds? - p.mean_refine_seconds?)).collect::<Vec<_>>(),
        )
        .mean;
        Tradeoff { points, measure, front, presets, fixed_seconds }
    }
}

/// Sets each point's `front_angle` and `front_iou`. The fronts rank by the refinement's time:
/// loading, preprocessing and candidates cost every configuration of a scene the same (so the
/// fronts are those of the whole time per scene), and shards measure that fixed part in
/// different processes, where it would only add noise.
fn mark_fronts(points: &mut [Point]) {
    let angle = pareto_front(&points.iter().map(|p| (p.mean_refine_seconds, p.mean_angle_deg)).collect::<Vec<_>>());
    let iou = pareto_front(&points.iter().map(|p| (p.mean_refine_seconds, p.mean_iou.map(|v| -v))).collect::<Vec<_>>());
    for (p, (a, i)) in points.iter_mut().zip(angle.into_iter().zip(iou)) {
        p.front_angle = a;
        p.front_iou = i;
    }
}

/// What this run suggests per preset: default = the thesis's; precise = the most accurate
/// point on the front; fast = the fastest point on the front within 0.1° (or 0.01 IoU) plus
/// 50 % of the default's error.
fn suggestions(points: &[Point], measure: Measure) -> Vec<Suggestion> {
    let use_angle = measure == Measure::Angle;
    let error = |p: &Point| measure.error(p);
    let on_front = |p: &&Point| measure.on_front(p);
    let default = points.iter().find(|p| p.params == SearchParams::default());
    let precise = points
        .iter()
        .filter(on_front)
        .min_by(|a, b| error(a).unwrap_or(f64::INFINITY).total_cmp(&error(b).unwrap_or(f64::INFINITY)));
    let fast = default.and_then(error).and_then(|dv| {
        let limit = dv * 1.5 + if use_angle { 0.1 } else { 0.01 };
        points.iter().filter(on_front).filter(|p| error(p).is_some_and(|v| v <= limit)).min_by(|a, b| {
            a.mean_refine_seconds.unwrap_or(f64::INFINITY).total_cmp(&b.mean_refine_seconds.unwrap_or(f64::INFINITY))
        })
    });
    let shipped = |name: &str| presets::by_name(name).map(|p| describe(&p.params)).unwrap_or_default();
    let error_word = if use_angle { "mean angle" } else { "1 − mean IoU" };
    vec![
        Suggestion {
            preset: "fast".into(),
            rule: format!(
                "the fastest point on the front whose {error_word} is at most 1.5 × the default's + {}",
                if use_angle { "0.1°" } else { "0.01" }
            ),
            suggested: fast.map(|p| describe(&p.params)),
            shipped: shipped("fast"),
        },
        Suggestion {
            preset: "default".into(),
            rule: "the thesis's parameters (section 5.2.1)".into(),
            suggested: Some(describe(&SearchParams::default())),
            shipped: shipped("default"),
        },
        Suggestion {
            preset: "precise".into(),
            rule: format!("the point on the front with the lowest {error_word}"),
            suggested: precise.map(|p| describe(&p.params)),
            shipped: shipped("precise"),
        },
    ]
}

/// `tradeoff.json`: every point and the suggestions.
fn summary(plan: &Plan, tradeoff: &Tradeoff) -> TradeoffSummary {
    TradeoffSummary {
        schema: super::SCHEMA,
        kind: "tradeoff".into(),
        set: plan.set.clone(),
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        scenes: plan.scenes.len(),
        measure: match tradeoff.measure {
            Measure::Angle => "angle".into(),
            Measure::Iou => "iou".into(),
        },
        points: tradeoff.points.clone(),
        suggestions: tradeoff.presets.iter().map(|p| p.suggestion.clone()).collect(),
    }
}

// ---------------------------------------------------------------------------------------------
// CSV

/// `tradeoff.csv`: one row per configuration, in the plan's order.
const CSV_COLUMNS: [&str; 18] = [
    "key",
    "m",
    "n",
    "alpha_deg",
    "r",
    "s",
    "scenes",
    "failed",
    "seconds_per_scene",
    "refine_seconds_per_scene",
    "evaluations_per_scene",
    "mean_angle_deg",
    "median_angle_deg",
    "max_angle_deg",
    "mean_iou",
    "pareto_angle",
    "pareto_iou",
    "preset",
];

fn csv(tradeoff: &Tradeoff) -> Vec<u8> {
    let mut csv = Csv::new(&CSV_COLUMNS);
    for p in &tradeoff.points {
        csv.row(vec![
            p.key.clone(),
            p.params.m.to_string(),
            p.params.n.to_string(),
            format!("{}", p.params.alpha_deg),
            p.params.r.to_string(),
            p.params.s.to_string(),
            p.scenes.to_string(),
            p.failed.to_string(),
            csv_num(p.mean_seconds),
            csv_num(p.mean_refine_seconds),
            csv_num(p.mean_evaluations),
            csv_num(p.mean_angle_deg),
            csv_num(p.median_angle_deg),
            csv_num(p.max_angle_deg),
            csv_num(p.mean_iou),
            p.front_angle.to_string(),
            p.front_iou.to_string(),
            p.preset.clone().unwrap_or_default(),
        ]);
    }
    csv.into_bytes()
}

// ---------------------------------------------------------------------------------------------
// Chart

/// `tradeoff.png`: the mean angle (when the scenes have truths) and the mean IoU against the
/// refinement's time, one color per resolution, the fronts and presets marked.
fn chart(plan: &Plan, tradeoff: &Tradeoff) -> Result<Vec<u8>> {
    let points = &tradeoff.points;
    let mut resolutions: Vec<(u32, u32)> = points.iter().map(|p| (p.params.m, p.params.n)).collect();
    resolutions.sort();
    resolutions.dedup();
    let group = |p: &Point| resolutions.iter().position(|g| *g == (p.params.m, p.params.n)).unwrap_or(0);
    let chart_points = |y: fn(&Point) -> Option<f64>, front: fn(&Point) -> bool| -> Vec<ChartPoint> {
        points
            .iter()
            .filter_map(|p| {
                Some(ChartPoint {
                    x: p.mean_refine_seconds?,
                    y: y(p)?,
                    on_front: front(p),
                    group: group(p),
                    label: p.preset.clone(),
                })
            })
            .collect()
    };
    let mut panels = Vec::new();
    if tradeoff.measure == Measure::Angle {
        panels.push(ChartPanel {
            title: "mean angle to the truth against time".into(),
            y_label: "mean angle error (°, log scale)".into(),
            y_log: true,
            points: chart_points(|p| p.mean_angle_deg, |p| p.front_angle),
        });
    }
    panels.push(ChartPanel {
        title: "mean IoU against time".into(),
        y_label: "mean IoU".into(),
        y_log: false,
        points: chart_points(|p| p.mean_iou, |p| p.front_iou),
    });
    let title = format!(
        "umbra tradeoff: {} configurations on {} scenes ({}); every time per scene adds {} of loading and candidates",
        points.len(),
        plan.scenes.len(),
        plan.set,
        seconds(tradeoff.fixed_seconds)
    );
    let legend: Vec<String> = resolutions.iter().map(|(m, n)| format!("{m} × {n}")).collect();
    let img = tradeoff_chart(&title, "refinement time per scene (s, log scale)", &panels, &legend)?;
    png_bytes(&img)
}

// ---------------------------------------------------------------------------------------------
// Markdown

/// `tradeoff.md`: the introduction and chart, the presets, the Pareto front and every
/// configuration.
fn markdown(plan: &Plan, tradeoff: &Tradeoff) -> String {
    let mut md = intro(plan, tradeoff);
    md += "## Presets\n\n";
    md += &presets_table(tradeoff).render();
    md += "\n";
    md += "## Pareto front\n\n";
    md += &format!(
        "The configurations no other configuration beats in both time and {}, fastest first.\n\n",
        match tradeoff.measure {
            Measure::Angle => "mean angle",
            Measure::Iou => "mean IoU",
        }
    );
    let front: Vec<&Point> = tradeoff.front.iter().map(|&i| &tradeoff.points[i]).collect();
    md += &points_table(&front).render();
    md += "\n## Every configuration\n\n";
    md += &points_table(&tradeoff.points.iter().collect::<Vec<_>>()).render();
    md
}

fn intro(plan: &Plan, tradeoff: &Tradeoff) -> String {
    let mut md = format!("# umbra tradeoff: {}\n\n", plan.set);
    md += &format!(
        "Method `{}`, mask {}; {} scenes; {} configurations; umbra {}. Time per scene is the estimate's wall time \
         (loading, preprocessing, candidates, refinement), as one `umbra estimate` would spend it; the candidates are \
         scored once per scene and their time counted in every configuration.\n\n",
        plan.method,
        plan.mask.as_deref().map_or("each scene's `[inputs] mask`".to_string(), |m| format!("`{m}`")),
        plan.scenes.len(),
        tradeoff.points.len(),
        plan.umbra_version
    );
    md += &format!(
        "![time against accuracy](tradeoff.png)\n\nThe chart and the fronts use the refinement's share of the time per scene: \
         loading, preprocessing and the candidates take {} per scene here, the same for every configuration, so adding \
         them moves every point alike and changes no front (the tables give both).\n\n",
        seconds(tradeoff.fixed_seconds)
    );
    md += "The thesis (Table 6) renders one 129 × 513 cap in 5 min 37 s (≈ 5 ms a direction) and notes that time \
           grows linearly with m × n and with r.\n\n";
    md
}

/// Per preset: the shipped parameters' figures in this run, and what this run suggests.
fn presets_table(tradeoff: &Tradeoff) -> Table {
    let measure = tradeoff.measure;
    let mut t = Table::new(&[
        "Preset",
        "Shipped (src/search/presets.rs)",
        ">Time per scene",
        ">of which refine",
        ">Mean IoU",
        match measure {
            Measure::Angle => ">Mean angle",
            Measure::Iou => ">1 − mean IoU",
        },
        "On the front",
        "This run suggests",
        "Rule",
    ]);
    for preset in &tradeoff.presets {
        let s = &preset.suggestion;
        let p = preset.shipped.map(|i| &tradeoff.points[i]);
        t.row(vec![
            format!("`{}`", s.preset),
            s.shipped.clone(),
            seconds(p.and_then(|p| p.mean_seconds)),
            seconds(p.and_then(|p| p.mean_refine_seconds)),
            num(p.and_then(|p| p.mean_iou), 4),
            match measure {
                Measure::Angle => deg(p.and_then(|p| p.mean_angle_deg), 3),
                Measure::Iou => num(p.and_then(|p| measure.error(p)), 4),
            },
            p.map_or("–".into(), |p| if measure.on_front(p) { "yes".into() } else { "no".into() }),
            s.suggested.clone().unwrap_or_else(|| "–".into()),
            s.rule.clone(),
        ]);
    }
    t
}

fn points_table(points: &[&Point]) -> Table {
    let mut t = Table::new(&[
        "m × n",
        ">α",
        ">r",
        ">s",
        ">Time per scene",
        ">of which refine",
        ">Evaluations",
        ">Mean angle",
        ">Median",
        ">Max",
        ">Mean IoU",
        "Front (angle, IoU)",
        "Preset",
    ]);
    for p in points {
        t.row(vec![
            format!("{} × {}", p.params.m, p.params.n),
            format!("{}°", p.params.alpha_deg),
            p.params.r.to_string(),
            p.params.s.to_string(),
            seconds(p.mean_seconds),
            seconds(p.mean_refine_seconds),
            p.mean_evaluations.map_or("–".into(), |e| format!("{e:.0}")),
            deg(p.mean_angle_deg, 3),
            deg(p.median_angle_deg, 3),
            deg(p.max_angle_deg, 3),
            num(p.mean_iou, 4),
            format!("{}, {}", if p.front_angle { "yes" } else { "no" }, if p.front_iou { "yes" } else { "no" }),
            p.preset.clone().unwrap_or_default(),
        ]);
    }
    t
}

//! How well the calibrated bound holds on a set: the share of scenes whose true light lies
//! within `radius50_deg` … `radius95_deg` (nominal against observed coverage: the reliability
//! diagram), and how sharp it is (median radius against median error).

use serde::{Deserialize, Serialize};

use super::report::Stats;
use super::rows::{Outcome, Row};
use crate::search::bound::LEVELS;

/// The bound's coverage over the scenes that ran, have a truth and a bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Scenes counted.
    pub scenes: usize,
    /// Nominal levels, percent (50, 68, 90, 95).
    pub levels: [u32; 4],
    /// Observed share of scenes within each level's radius, in [0, 1].
    pub observed: [f64; 4],
    /// The observed share at 90 %.
    pub coverage90: f64,
    pub median_radius90_deg: f64,
    pub median_angle_deg: f64,
    /// Median radius90 over median error: how much wider the 90 % bound is than a typical
    /// error (sharp when small; the judged limit is 4 plus 0.05° over the median error).
    pub sharpness: f64,
    /// The near-best region's median radius, for comparison (not an error bar).
    pub median_near_best_radius_deg: Option<f64>,
    /// Share of scenes within the near-best region's radius.
    pub near_best_coverage: Option<f64>,
}

/// (angle to truth, radii at `LEVELS`, near-best radius) of an outcome with a bound and a truth.
pub fn bounded(o: &Outcome) -> Option<(f64, [f64; 4], Option<f64>)> {
    Some((o.angle_deg?, o.radii_deg?, o.near_best_radius_deg))
}

/// The coverage of the outcomes' bounds; None when no outcome has both a bound and a truth.
pub fn coverage<'a>(outcomes: impl IntoIterator<Item = &'a Outcome>) -> Option<Coverage> {
    coverage_of(outcomes.into_iter().filter_map(bounded).collect())
}

/// The coverage of (angle to truth, radii at `LEVELS`, near-best radius) items; None when empty.
pub fn coverage_of(items: Vec<(f64, [f64; 4], Option<f64>)>) -> Option<Coverage> {
    if items.is_empty() {
        return None;
    }
    let n = items.len() as f64;
    let mut observed = [0.0; 4];
    for (k, o) in observed.iter_mut().enumerate() {
        *o = items.iter().filter(|(angle, radii, _)| *angle <= radii[k]).count() as f64 / n;
    }
    let radius90: Vec<f64> = items.iter().map(|i| i.1[2]).collect();
    let angles: Vec<f64> = items.iter().map(|i| i.0).collect();
    let near: Vec<(f64, f64)> = items.iter().filter_map(|i| i.2.map(|r| (i.0, r))).collect();
    let median_radius90_deg = Stats::of(&radius90).median.unwrap_or(0.0);
    let median_angle_deg = Stats::of(&angles).median.unwrap_or(0.0);
    Some(Coverage {
        scenes: items.len(),
        levels: LEVELS,
        observed,
        coverage90: observed[2],
        median_radius90_deg,
        median_angle_deg,
        sharpness: median_radius90_deg / median_angle_deg.max(1e-9),
        median_near_best_radius_deg: Stats::of(&near.iter().map(|p| p.1).collect::<Vec<_>>()).median,
        near_best_coverage: (!near.is_empty())
            .then(|| near.iter().filter(|(a, r)| a <= r).count() as f64 / near.len() as f64),
    })
}

/// The coverage of the rows that ran.
pub fn of_rows(rows: &[Row]) -> Option<Coverage> {
    coverage(rows.iter().filter_map(|r| r.outcome.as_ref()))
}

/// Whether a set's bound meets the judged sharpness: median radius90 ≤ 4 × median error + 0.05°.
pub fn sharp_enough(c: &Coverage) -> bool {
    c.median_radius90_deg <= 4.0 * c.median_angle_deg + 0.05
}

/// The mask kind of a mask name: the part before its amount (`rotated_15deg` → `rotated`);
/// the scene's own mask (`mask`) and `gt` are `gt`.
pub fn mask_kind(name: &str) -> String {
    let head = name.split('_').next().unwrap_or(name);
    match head {
        "mask" | "gt" => "gt".to_string(),
        other => other.to_string(),
    }
}

/// `reliability.csv` of several groups: one row per group and level.
pub fn reliability_csv_groups(groups: &[(String, Coverage)]) -> Vec<u8> {
    let mut csv = super::report::Csv::new(&["group", "level_percent", "observed", "scenes"]);
    for (name, c) in groups {
        for (k, level) in c.levels.iter().enumerate() {
            csv.row(vec![name.clone(), level.to_string(), format!("{:.4}", c.observed[k]), c.scenes.to_string()]);
        }
    }
    csv.into_bytes()
}

/// The report's section on the bound: the reliability diagram as a table, and sharpness.
pub fn markdown_section(c: &Coverage) -> String {
    let mut md = String::from("## Calibrated bound (uncertainty.radius50_deg … radius95_deg)\n\n");
    md += &format!(
        "The share of the {} scenes with a truth whose true light lies within each radius (`reliability.csv`, \
         `reliability.png`). A calibrated bound holds its level; the near-best region (`radius_deg`) is not an \
         error bar and is shown for comparison.\n\n",
        c.scenes
    );
    let mut t = super::report::Table::new(&["", ">50 %", ">68 %", ">90 %", ">95 %"]);
    let pct = |v: f64| format!("{:.0} %", 100.0 * v);
    t.row(std::iter::once("observed coverage".to_string()).chain(c.observed.iter().map(|v| pct(*v))).collect());
    md += &t.render();
    md += &format!(
        "\nMedian radius90 {:.3}°, median error {:.3}° (radius90 / error {:.2}; {} the judged 4 × error + 0.05°). \
         Near-best region: median radius {}, holds the truth in {}.\n\n",
        c.median_radius90_deg,
        c.median_angle_deg,
        c.sharpness,
        if sharp_enough(c) { "within" } else { "beyond" },
        c.median_near_best_radius_deg.map_or("–".into(), |r| format!("{r:.3}°")),
        c.near_best_coverage.map_or("–".into(), pct),
    );
    md
}

/// `reliability.csv`: nominal and observed coverage per level.
pub fn reliability_csv(c: &Coverage) -> Vec<u8> {
    let mut csv = super::report::Csv::new(&["level_percent", "observed", "scenes"]);
    for (k, level) in c.levels.iter().enumerate() {
        csv.row(vec![level.to_string(), format!("{:.4}", c.observed[k]), c.scenes.to_string()]);
    }
    csv.into_bytes()
}

/// The reliability diagram as a picture: nominal coverage across, observed up, the diagonal
/// where a calibrated bound lies; one series per labelled coverage.
pub fn reliability_png(title: &str, series: &[(String, Coverage)]) -> crate::Result<Vec<u8>> {
    use plotters::prelude::*;
    let mut img = image::RgbImage::new(560, 480);
    super::charts::draw(&mut img, "reliability diagram", |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.4f64..1.0, 0.0f64..1.0)?;
        chart.configure_mesh().x_desc("nominal coverage").y_desc("observed coverage").draw()?;
        chart.draw_series(LineSeries::new([(0.4, 0.4), (1.0, 1.0)], BLACK.mix(0.4)))?;
        for (k, (label, c)) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let points: Vec<(f64, f64)> =
                c.levels.iter().zip(c.observed).map(|(l, o)| (*l as f64 / 100.0, o)).collect();
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))?
                .label(format!("{label} (n {})", c.scenes))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2)));
            chart.draw_series(points.iter().map(|p| Circle::new(*p, 3, color.filled())))?;
        }
        if !series.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .draw()?;
        }
        Ok(())
    })?;
    crate::report::overlay::png_bytes(&img)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(angle: f64, radius90: f64) -> Outcome {
        let mut o: Outcome = serde_json::from_str(
            r#"{"mask_name":"gt","mask_pixels":1,"light":[0,0,1],"iou":1,"counts":[1,0,0],
                "initial_light":[0,0,1],"initial_iou":1,"initial_counts":[1,0,0],"truth":[0,0,1],
                "truth_kind":"gt","angle_deg":null,"initial_angle_deg":null,"truth_iou":null,
                "candidates":1,"evaluations":1,"seconds":0,"seconds_refine":0,"shadow_check":null,
                "overlay":null,"heatmap":null}"#,
        )
        .unwrap();
        o.angle_deg = Some(angle);
        o.radii_deg = Some([radius90 / 3.0, radius90 / 2.0, radius90, radius90 * 1.2]);
        o
    }

    #[test]
    fn coverage_counts_the_scenes_inside_each_radius() {
        // Errors 1..=10 with radius90 5.5: five inside at 90 %, three at 68 % (≤ 2.75), one at
        // 50 % (≤ 1.83), six at 95 % (≤ 6.6).
        let outcomes: Vec<Outcome> = (1..=10).map(|e| outcome(e as f64, 5.5)).collect();
        let c = coverage(&outcomes).unwrap();
        assert_eq!(c.scenes, 10);
        assert_eq!(c.observed, [0.1, 0.2, 0.5, 0.6]);
        assert_eq!(c.coverage90, 0.5);
        assert_eq!(c.median_radius90_deg, 5.5);
        assert!((c.sharpness - 1.0).abs() < 1e-12);
        assert!(sharp_enough(&c));
        let csv = String::from_utf8(reliability_csv(&c)).unwrap();
        assert!(csv.contains("90,0.5000,10"), "{csv}");
        // No truth: nothing to count.
        let mut blind = outcome(1.0, 1.0);
        blind.angle_deg = None;
        assert!(coverage([&blind]).is_none());
    }
}

//! Writers shared by the experiment reports: Markdown tables, CSV (RFC 4180 quoting), number
//! formats, summary statistics, and the thesis's figures the reports quote beside umbra's.
//! Every file is written atomically (`crate::base::write_atomic`).

use std::fmt::Write as _;

/// The thesis's figures (the thesis's Tables 4–6; shares, medians and Table 5's
/// maxima computed from the thesis's Tables 4 and 5, 16 scenes each).
pub mod thesis {
    /// Table 4: ground-truth shadow as input (α 30°, r 3, s 3, 129 × 513).
    pub const T4_MEAN_ANGLE: f64 = 0.407;
    pub const T4_MEDIAN_ANGLE: f64 = 0.267;
    pub const T4_MAX_ANGLE: f64 = 1.404;
    pub const T4_MEAN_IOU: f64 = 0.888;
    /// Scenes under 1° and 5°, of 16.
    pub const T4_UNDER_1: usize = 15;
    pub const T4_UNDER_5: usize = 16;
    /// Table 5a (ARShadowGAN shadow, solid background) and 5b (textured background).
    pub const T5A_MEAN_ANGLE: f64 = 11.7;
    pub const T5A_MEDIAN_ANGLE: f64 = 12.11;
    pub const T5A_MAX_ANGLE: f64 = 21.708;
    pub const T5A_MEAN_IOU: f64 = 0.562;
    pub const T5A_UNDER_1: usize = 1;
    pub const T5A_UNDER_5: usize = 3;
    pub const T5B_MEAN_ANGLE: f64 = 12.2;
    pub const T5B_MEDIAN_ANGLE: f64 = 12.92;
    pub const T5B_MAX_ANGLE: f64 = 26.348;
    pub const T5B_MEAN_IOU: f64 = 0.592;
    pub const T5B_UNDER_1: usize = 2;
    pub const T5B_UNDER_5: usize = 3;
    pub const SCENES: usize = 16;
    /// Table 6: seconds per 129 × 513 cap (66,177 rendered frames, about 5 ms each).
    pub const T6_SECONDS_PER_CAP: f64 = 337.0;
    pub const T6_MS_PER_DIRECTION: f64 = 5.0;
    /// Table 3 "Avg." rows (16 real scenes): per resolution, per α ∈ {5, 15, 30, 45}, the mean
    /// IoU and its mean % increase over the initial estimate.
    pub const T3_AVG: [(super::Resolution, [(f64, f64); 4]); 3] = [
        ((97, 449), [(0.583, 12.76), (0.623, 21.67), (0.635, 24.85), (0.638, 26.17)]),
        ((129, 513), [(0.583, 12.76), (0.625, 22.28), (0.638, 26.02), (0.638, 26.16)]),
        ((161, 577), [(0.583, 12.78), (0.626, 22.33), (0.638, 25.97), (0.638, 26.07)]),
    ];
}

/// A cap resolution (m, n).
pub type Resolution = (u32, u32);

/// Mean, median, max and shares under 1° and 5° of some values.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    pub count: usize,
    pub mean: Option<f64>,
    pub median: Option<f64>,
    pub max: Option<f64>,
    pub min: Option<f64>,
}

impl Stats {
    /// Statistics of `values` in the order given (the mean sums in that order, so a reader who
    /// recomputes it from the rows in the same order gets the same bits).
    pub fn of(values: &[f64]) -> Stats {
        if values.is_empty() {
            return Stats::default();
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let k = sorted.len();
        let median = if k % 2 == 1 { sorted[k / 2] } else { (sorted[k / 2 - 1] + sorted[k / 2]) / 2.0 };
        Stats {
            count: k,
            mean: Some(values.iter().sum::<f64>() / k as f64),
            median: Some(median),
            max: sorted.last().copied(),
            min: sorted.first().copied(),
        }
    }
}

/// Share of `values` strictly under `limit` (None when empty).
pub fn share_under(values: &[f64], limit: f64) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().filter(|&&v| v < limit).count() as f64 / values.len() as f64)
}

/// A Markdown table.
pub struct Table {
    header: Vec<String>,
    align_right: Vec<bool>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// Columns whose name starts with '>' are right-aligned (the '>' is dropped).
    pub fn new(columns: &[&str]) -> Table {
        Table {
            header: columns.iter().map(|c| c.trim_start_matches('>').to_string()).collect(),
            align_right: columns.iter().map(|c| c.starts_with('>')).collect(),
            rows: Vec::new(),
        }
    }
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }
    pub fn render(&self) -> String {
        let esc = |s: &str| s.replace('|', "\\|").replace('\n', " ");
        let mut out = String::new();
        let _ = writeln!(out, "| {} |", self.header.iter().map(|h| esc(h)).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(
            out,
            "|{}|",
            self.align_right.iter().map(|&r| if r { "---:" } else { ":---" }).collect::<Vec<_>>().join("|")
        );
        for row in &self.rows {
            let _ = writeln!(out, "| {} |", row.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | "));
        }
        out
    }
}

/// A CSV file built row by row.
#[derive(Default)]
pub struct Csv {
    text: String,
}

impl Csv {
    pub fn new(header: &[&str]) -> Csv {
        let mut c = Csv::default();
        c.row(header.iter().map(|s| s.to_string()).collect());
        c
    }
    pub fn row(&mut self, cells: Vec<String>) {
        let line: Vec<String> = cells
            .into_iter()
            .map(|c| if c.contains([',', '"', '\n', '\r']) { format!("\"{}\"", c.replace('"', "\"\"")) } else { c })
            .collect();
        self.text.push_str(&line.join(","));
        self.text.push('\n');
    }
    pub fn into_bytes(self) -> Vec<u8> {
        self.text.into_bytes()
    }
}

/// A number for CSV: Rust's shortest representation that parses back to the same f64, or empty.
pub fn csv_num(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}

/// `0.123°` with `digits` decimals, or `–`.
pub fn deg(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}°"))
}

/// A number with `digits` decimals, or `–`.
pub fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// A share as a percentage, or `–`.
pub fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{:.0} %", 100.0 * x))
}

/// Seconds, readable: `0.42 s`, `3 min 12 s`.
pub fn seconds(v: Option<f64>) -> String {
    match v {
        None => "–".into(),
        Some(s) if s < 60.0 => format!("{s:.2} s"),
        Some(s) => format!("{} min {:02.0} s", (s / 60.0).floor(), s % 60.0),
    }
}

/// The thesis's "percentage values represent how much each value improved upon the initial
/// estimation": IoU (v − v₀)/v₀, angle (θ₀ − θ)/θ₀, in percent (None where v₀ is 0).
pub fn improvement_pct(value: f64, initial: f64, lower_is_better: bool) -> Option<f64> {
    if initial == 0.0 || !initial.is_finite() || !value.is_finite() {
        return None;
    }
    Some(if lower_is_better { (initial - value) / initial } else { (value - initial) / initial } * 100.0)
}

/// `0.705 (35.93%)` as the thesis's tables write it.
pub fn with_change(value: Option<f64>, change: Option<f64>, digits: usize, unit: &str) -> String {
    match value {
        None => "–".into(),
        Some(v) => match change {
            Some(c) => format!("{v:.digits$}{unit} ({c:.2}%)"),
            None => format!("{v:.digits$}{unit}"),
        },
    }
}

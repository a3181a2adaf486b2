//! Drawing for the experiment pictures: plotters on an in-memory RGB buffer (the `image` crate
//! encodes the PNG; plotters' own encoder is off), text in the bundled DejaVu Sans (plotters'
//! `ab_glyph` backend needs no system fonts), and the tradeoff chart.

use std::sync::Once;

use image::{Rgb, RgbImage};
use plotters::backend::RGBPixel;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::{Error, Result};

/// The font every picture uses, registered under this family name.
pub const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the bundled font once.
pub fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled file is a valid font; if registering failed anyway, drawing text reports
        // FontUnavailable, which `draw` turns into an error.
        let _ = register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
}

/// The drawing area over an image.
pub type Area<'a> = DrawingArea<BitMapBackend<'a, RGBPixel>, Shift>;
pub type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// Runs `f` on a plotters drawing area over `img`; `what` names the picture in errors.
pub fn draw(img: &mut RgbImage, what: &str, f: impl FnOnce(&Area) -> DrawResult) -> Result<()> {
    ensure_font();
    let (w, h) = img.dimensions();
    let failed =
        |e: String| Error::Write { path: what.into(), error: std::io::Error::other(format!("drawing failed: {e}")) };
    let backend =
        BitMapBackend::<RGBPixel>::with_buffer_and_format(img.as_mut(), (w, h)).map_err(|e| failed(e.to_string()))?;
    let root = backend.into_drawing_area();
    f(&root).map_err(|e| failed(e.to_string()))?;
    root.present().map_err(|e| failed(e.to_string()))?;
    Ok(())
}

/// Text with its top-left corner at `pos`.
pub fn text(root: &Area, s: &str, pos: (i32, i32), size: f64, color: &RGBColor) -> DrawResult {
    root.draw_text(s, &TextStyle::from((FONT, size).into_font()).color(color), pos)?;
    Ok(())
}

/// One point of a tradeoff panel.
#[derive(Debug, Clone)]
pub struct ChartPoint {
    /// Time, seconds (drawn on a log axis).
    pub x: f64,
    pub y: f64,
    pub on_front: bool,
    /// Index into the legend's groups (the resolution m × n).
    pub group: usize,
    /// A preset's name, written beside the point.
    pub label: Option<String>,
}

/// One panel: y against time.
#[derive(Debug, Clone)]
pub struct ChartPanel {
    pub title: String,
    pub y_label: String,
    /// Draw y on a log axis (angles span decades).
    pub y_log: bool,
    pub points: Vec<ChartPoint>,
}

const GROUP_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];
const FRONT_COLOR: RGBColor = RGBColor(214, 39, 40);

/// The log10 range of the positive values, padded; `right` extra decades on the right leave
/// room for the presets' labels.
fn log10_range(values: impl Iterator<Item = f64>, right: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v.log10());
        hi = hi.max(v.log10());
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(0.05);
    (lo - pad, hi + pad + right)
}

fn linear_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

/// A number from a log10 axis position, with three significant digits.
fn from_log(v: f64) -> String {
    let x = 10f64.powf(v);
    if x >= 100.0 {
        format!("{x:.0}")
    } else if x >= 10.0 {
        format!("{x:.1}")
    } else if x >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{:.3}", x).trim_end_matches('0').to_string()
    }
}

/// The tradeoff chart: panels side by side, every configuration a point colored by its
/// resolution, the Pareto front joined and ringed in red, presets named.
pub fn tradeoff_chart(title: &str, x_label: &str, panels: &[ChartPanel], groups: &[String]) -> Result<RgbImage> {
    let (pw, ph) = (760u32, 620u32);
    let (w, h) = (pw * panels.len().max(1) as u32, ph + 70);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    draw(&mut img, "tradeoff chart", |root| {
        text(root, title, (12, 10), 20.0, &BLACK)?;
        // Legend: resolutions, then the front.
        let mut lx = 12;
        for (g, name) in groups.iter().enumerate() {
            let c = GROUP_COLORS[g % GROUP_COLORS.len()];
            root.draw(&Circle::new((lx + 6, 47), 5, c.filled()))?;
            text(root, name, (lx + 15, 39), 15.0, &BLACK)?;
            lx += 30 + 9 * name.chars().count() as i32;
        }
        root.draw(&Circle::new((lx + 6, 47), 7, FRONT_COLOR.stroke_width(2)))?;
        text(root, "Pareto front (no other point is both faster and better)", (lx + 18, 39), 15.0, &BLACK)?;

        let body = root.margin(66, 0, 0, 0);
        let areas = body.split_evenly((1, panels.len().max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            let (x0, x1) = log10_range(panel.points.iter().map(|p| p.x), 0.3);
            let ys = panel.points.iter().map(|p| p.y);
            let (y0, y1) = if panel.y_log { log10_range(ys, 0.0) } else { linear_range(ys) };
            let ty = |y: f64| if panel.y_log { y.max(1e-12).log10() } else { y };
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FONT, 18.0).into_font())
                .margin(14)
                .x_label_area_size(44)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            let y_log = panel.y_log;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(&panel.y_label)
                .x_label_formatter(&|v| from_log(*v))
                .y_label_formatter(&|v| if y_log { from_log(*v) } else { format!("{v:.3}") })
                .label_style((FONT, 13.0).into_font())
                .axis_desc_style((FONT, 14.0).into_font())
                .draw()?;
            let pts: Vec<(f64, f64, &ChartPoint)> = panel
                .points
                .iter()
                .filter(|p| p.x > 0.0 && p.y.is_finite() && (!y_log || p.y > 0.0))
                .map(|p| (p.x.log10(), ty(p.y), p))
                .collect();
            chart.draw_series(
                pts.iter()
                    .map(|(x, y, p)| Circle::new((*x, *y), 4, GROUP_COLORS[p.group % GROUP_COLORS.len()].filled())),
            )?;
            let mut front: Vec<(f64, f64)> =
                pts.iter().filter(|(_, _, p)| p.on_front).map(|(x, y, _)| (*x, *y)).collect();
            front.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart.draw_series(LineSeries::new(front.clone(), FRONT_COLOR.stroke_width(2)))?;
            chart.draw_series(front.iter().map(|&(x, y)| Circle::new((x, y), 7, FRONT_COLOR.stroke_width(2))))?;
            for (x, y, p) in &pts {
                if let Some(label) = &p.label {
                    let style = TextStyle::from((FONT, 15.0).into_font()).color(&BLACK);
                    let marker = EmptyElement::at((*x, *y))
                        + Circle::new((0, 0), 10, BLACK.stroke_width(2))
                        + Text::new(label.clone(), (12, -22), style);
                    chart.draw_series(std::iter::once(marker))?;
                }
            }
        }
        Ok(())
    })?;
    Ok(img)
}

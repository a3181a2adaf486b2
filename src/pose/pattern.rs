//! ARToolKit / AR.js pattern markers (`[marker] family = "artoolkit"`, `pattern = "hiro" |
//! "kanji" | "PATH.patt"`): a thick black square with a picture in its central part.
//!
//! Candidates are the quad finder's quads ([`super::quads`], the same as for AprilTags at the
//! middle split, keeping only quads of dark inside, light outside). Each quad's central
//! `pattern_ratio` part (0.5 by default, as ARToolKit) is unwarped by the quad's homography into
//! 16 × 16 cells, each the mean of 4 × 4 bilinear samples of the frame's stored values, and
//! matched against the pattern's four orientations by ARToolKit's confidence: the normalized
//! correlation of all 768 values (16 × 16 × 3) about one common mean (`arPattGetID.c`,
//! `pattern_match`). The best orientation says which quad corner is the printed image's
//! top-left. The corners are then refined on the outer square's edges like an AprilTag's.
//!
//! The `.patt` format (`assets/patterns/README.md`): 3072 integers, 4 orientations × 3 planes
//! (blue, green, red) × 16 rows (top first) × 16 columns; block k is block 0 turned k × 90°
//! counter-clockwise, and block 0 is the image as printed. The marker frame is ARToolKit's:
//! origin at the centre, x toward the printed image's right, y toward its top.

use std::path::Path;

use glam::{DMat3, DVec2, DVec3};

use super::quads::{LocalRange, QuadSearch};

use super::detect::{centre, Detected};
use super::refine::{refine_corners, GrayF};
use super::solve::homography;

/// Cells per side of a pattern.
pub const CELLS: usize = 16;

/// ARToolKit's acceptance threshold is 0.5 and AR.js's 0.6; the bundled patterns score
/// 0.8–0.87 on their own printed images (they were trained from camera images).
pub const MIN_CONFIDENCE: f64 = 0.6;

/// The black border's mean, stored values, at most this fraction of the picture's white (its
/// brightest tenth of cells). Printed markers measure 0.02–0.21 in the held-out webcam frames
/// (sRGB-encoded ink against paper: 0.24 for ink of 5 % reflectance on 85 % paper, sharp);
/// quads that only correlate (a letter on a sign, a blank or dark patch whose faint texture
/// the normalization amplifies) 0.43–1.
pub const MAX_BORDER_TO_WHITE: f64 = 1.0 / 3.0;

/// The picture's standard deviation (luminance of its cells) at least this fraction of the
/// border-to-white contrast: a printed picture is black and white in parts (0.2–0.3 of it in
/// those frames), a blank interior only noise and shading.
pub const MIN_PICTURE_SPREAD: f64 = 0.1;

/// Cells of the outer square the edge refinement divides the side into: its window is ±0.6 of
/// one, 10 % of the side, inside the black border (25 % of the side for ratio 0.5). Outside it
/// needs white for 10 % of the side: hiro.png prints 4.4 % of margin, and the paper around it
/// is white too (a marker cut out closer than that is measured on its cut edge).
pub const REFINE_CELLS: usize = 6;

/// A pattern: its four orientations, each 16 × 16 × RGB, row-major, values 0 (black)–255.
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    /// "hiro", "kanji" or the file's path.
    pub name: String,
    pub blocks: [Vec<f64>; 4],
}

const HIRO: &str = include_str!("../../assets/patterns/patt.hiro");
const KANJI: &str = include_str!("../../assets/patterns/patt.kanji");

impl Pattern {
    /// "hiro" and "kanji" are bundled; anything else is a `.patt` file's path (relative to
    /// `dir`, the scene's folder).
    pub fn named(name: &str, dir: &Path) -> Result<Pattern, String> {
        match name {
            "hiro" => Pattern::parse("hiro", HIRO),
            "kanji" => Pattern::parse("kanji", KANJI),
            path => {
                let full = dir.join(path);
                let text = std::fs::read_to_string(&full)
                    .map_err(|e| format!("cannot read the pattern file {}: {e}", full.display()))?;
                Pattern::parse(&full.display().to_string(), &text).map_err(|m| format!("{}: {m}", full.display()))
            }
        }
    }

    /// Parses a `.patt` file: 3072 integers 0–255 separated by white space.
    pub fn parse(name: &str, text: &str) -> Result<Pattern, String> {
        let values: Vec<f64> = text
            .split_whitespace()
            .map(|t| {
                t.parse::<u16>()
                    .ok()
                    .filter(|v| *v <= 255)
                    .map(f64::from)
                    .ok_or_else(|| format!("{t:?} is not a value 0–255"))
            })
            .collect::<Result<_, _>>()?;
        if values.len() != 4 * 3 * CELLS * CELLS {
            return Err(format!(
                "a .patt file holds 3072 values (4 orientations × 3 colours × 16 × 16), this one {}",
                values.len()
            ));
        }
        let plane = CELLS * CELLS;
        let block = |k: usize| -> Vec<f64> {
            let mut rgb = vec![0.0; 3 * plane];
            for (file_channel, rgb_channel) in [(0, 2), (1, 1), (2, 0)] {
                for i in 0..plane {
                    rgb[i * 3 + rgb_channel] = values[(k * 3 + file_channel) * plane + i];
                }
            }
            rgb
        };
        Ok(Pattern { name: name.to_string(), blocks: [block(0), block(1), block(2), block(3)] })
    }
}

/// ARToolKit's confidence: the correlation of `a` and `b` about their common mean.
pub fn confidence(a: &[f64], b: &[f64]) -> f64 {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ma, mb) = (mean(a), mean(b));
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        ab += dx * dy;
        aa += dx * dx;
        bb += dy * dy;
    }
    if aa <= 0.0 || bb <= 0.0 {
        return -1.0;
    }
    ab / (aa * bb).sqrt()
}

/// The 16 × 16 × RGB cells of the quad's central `ratio` part, for corners given as the printed
/// image's top-left, top-right, bottom-right, bottom-left. `None` if a sample falls outside.
pub fn sample_cells(rgb: &image::RgbImage, corners: [DVec2; 4], ratio: f64) -> Option<Vec<f64>> {
    let unit = [DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), DVec2::new(0.0, 1.0)];
    let h = homography(&unit, &corners)?;
    let map = |m: &DMat3, q: DVec2| -> DVec2 {
        let v = *m * DVec3::new(q.x, q.y, 1.0);
        DVec2::new(v.x / v.z, v.y / v.z)
    };
    let (w, hgt) = (rgb.width() as f64, rgb.height() as f64);
    let sample = |p: DVec2| -> Option<[f64; 3]> {
        let (x, y) = (p.x - 0.5, p.y - 0.5);
        if !(x >= 0.0 && y >= 0.0 && x <= w - 1.0 && y <= hgt - 1.0) {
            return None;
        }
        let (x0, y0) = ((x.floor() as u32).min(rgb.width() - 1), (y.floor() as u32).min(rgb.height() - 1));
        let (x1, y1) = ((x0 + 1).min(rgb.width() - 1), (y0 + 1).min(rgb.height() - 1));
        let (fx, fy) = (x - f64::from(x0), y - f64::from(y0));
        let at = |i: u32, j: u32, c: usize| f64::from(rgb.get_pixel(i, j).0[c]);
        Some(std::array::from_fn(|c| {
            at(x0, y0, c) * (1.0 - fx) * (1.0 - fy)
                + at(x1, y0, c) * fx * (1.0 - fy)
                + at(x0, y1, c) * (1.0 - fx) * fy
                + at(x1, y1, c) * fx * fy
        }))
    };
    const SUB: usize = 4;
    let start = (1.0 - ratio) / 2.0;
    let step = ratio / (CELLS * SUB) as f64;
    let mut out = vec![0.0; CELLS * CELLS * 3];
    for row in 0..CELLS {
        for column in 0..CELLS {
            let mut sum = [0.0; 3];
            for j in 0..SUB {
                for i in 0..SUB {
                    let u = start + ((column * SUB + i) as f64 + 0.5) * step;
                    let v = start + ((row * SUB + j) as f64 + 0.5) * step;
                    let s = sample(map(&h, DVec2::new(u, v)))?;
                    for c in 0..3 {
                        sum[c] += s[c];
                    }
                }
            }
            for c in 0..3 {
                out[(row * CELLS + column) * 3 + c] = sum[c] / (SUB * SUB) as f64;
            }
        }
    }
    Some(out)
}

/// Whether the quad (corners as for [`sample_cells`]) looks printed: a black border around a
/// picture of black and white parts. The confidence alone cannot say: it is a correlation
/// normalized by the cells' own spread, so a uniform patch's noise or a letter's outline can
/// reach 0.6–0.67, as much as a real, dim webcam marker. `cells` are the picture's
/// ([`sample_cells`] at `ratio`); the border is sampled in its middle half across (clear of the
/// blur of its two edges).
pub fn looks_printed(rgb: &image::RgbImage, corners: [DVec2; 4], ratio: f64, cells: &[f64]) -> bool {
    let luma: Vec<f64> = cells.chunks(3).map(|c| (c[0] + c[1] + c[2]) / 3.0).collect();
    let mut sorted = luma.clone();
    sorted.sort_by(f64::total_cmp);
    let white = sorted[sorted.len() * 9 / 10];
    let mean = luma.iter().sum::<f64>() / luma.len() as f64;
    let spread = (luma.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / luma.len() as f64).sqrt();
    let Some(border) = border_mean(rgb, corners, (1.0 - ratio) / 2.0) else { return false };
    border <= MAX_BORDER_TO_WHITE * white && spread >= MIN_PICTURE_SPREAD * (white - border)
}

/// Mean luminance (stored values) of the border of width `b` (fraction of the side) in its
/// middle half across: 16 samples along each side's middle 80 %, 3 across. `None` if a sample
/// falls outside the frame.
fn border_mean(rgb: &image::RgbImage, corners: [DVec2; 4], b: f64) -> Option<f64> {
    let unit = [DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), DVec2::new(0.0, 1.0)];
    let h = homography(&unit, &corners)?;
    let (mut sum, mut n) = (0.0, 0usize);
    for side in 0..4 {
        let (qa, qb) = (unit[side], unit[(side + 1) % 4]);
        let inward = (DVec2::splat(0.5) - (qa + qb) * 0.5).normalize();
        for i in 0..16 {
            let along = qa + (qb - qa) * (0.1 + 0.8 * (i as f64 + 0.5) / 16.0);
            for depth in [0.25, 0.5, 0.75] {
                let q = along + inward * (b * depth);
                let v = h * DVec3::new(q.x, q.y, 1.0);
                let (x, y) = (v.x / v.z, v.y / v.z);
                if !(x >= 0.0 && y >= 0.0 && x < f64::from(rgb.width()) && y < f64::from(rgb.height())) {
                    return None;
                }
                let p = rgb.get_pixel(x as u32, y as u32).0;
                sum += (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0;
                n += 1;
            }
        }
    }
    Some(sum / n as f64)
}

/// Quads of dark inside and light outside in `gray` (the threshold in the middle of each
/// tile's range), each as four corners clockwise in the image (y down). The pattern's black
/// square is at least 8 px wide (its 16 × 16 samples cover the central half).
pub fn quad_candidates(gray: &image::GrayImage) -> Result<Vec<[DVec2; 4]>, String> {
    let search = QuadSearch { min_width_cells: 8, normal: true, reversed: false };
    Ok(LocalRange::new(gray).quads(0.5, &search).iter().map(|q| q.corners).collect())
}

/// Finds `pattern` in the frame: `rgb` (stored values, as the pattern was trained on), `gray`
/// (its luminance, for the quads) and `linear` (linear light, for the edges). Each detection's
/// corners are in marker-frame order (−, −), (+, −), (+, +), (−, +): the printed image's
/// bottom-left, bottom-right, top-right, top-left. `decision_margin` holds the confidence.
pub fn detect_pattern(
    rgb: &image::RgbImage,
    gray: &image::GrayImage,
    linear: &GrayF,
    pattern: &Pattern,
    ratio: f64,
) -> Result<Vec<Detected>, String> {
    let mut out: Vec<Detected> = Vec::new();
    for quad in quad_candidates(gray)? {
        // Try each quad corner as the printed image's top-left, keeping the clockwise order.
        let mut best: Option<(f64, [DVec2; 4], Vec<f64>)> = None;
        for shift in 0..4 {
            let corners: [DVec2; 4] = std::array::from_fn(|i| quad[(i + shift) % 4]);
            let Some(cells) = sample_cells(rgb, corners, ratio) else { continue };
            let score = confidence(&cells, &pattern.blocks[0]);
            if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
                best = Some((score, corners, cells));
            }
        }
        let Some((score, corners, cells)) = best else { continue };
        if score < MIN_CONFIDENCE || !looks_printed(rgb, corners, ratio, &cells) {
            continue;
        }
        let [tl, tr, br, bl] = corners;
        let raw = [bl, br, tr, tl];
        let center = centre(&raw);
        // The same square found twice (a guard: two outlines of one square would give it twice).
        if let Some(i) = out.iter().position(|m| centre(&m.raw_corners).distance(center) < 0.1 * m.area_px.sqrt()) {
            if f64::from(out[i].decision_margin) >= score {
                continue;
            }
            out.remove(i);
        }
        let refined = refine_corners(linear, raw, REFINE_CELLS);
        out.push(Detected::new(crate::scene::ARTOOLKIT, 0, 0, score as f32, raw, refined));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_patterns_parse_and_their_blocks_are_turns_of_block_0() {
        for name in ["hiro", "kanji"] {
            let p = Pattern::named(name, Path::new(".")).unwrap();
            // Block k is block 0 turned k × 90° counter-clockwise: cell (r, c) of block 1 is
            // cell (c, 15 − r) of block 0.
            let at = |b: &Vec<f64>, r: usize, c: usize| b[(r * CELLS + c) * 3];
            let turned =
                (0..CELLS).all(|r| (0..CELLS).all(|c| at(&p.blocks[1], r, c) == at(&p.blocks[0], c, CELLS - 1 - r)));
            assert!(turned, "{name}");
            assert!(confidence(&p.blocks[0], &p.blocks[0]) > 0.999);
            assert!(confidence(&p.blocks[0], &p.blocks[2]) < 0.5, "{name}: 180° too similar");
        }
        let hiro = Pattern::named("hiro", Path::new(".")).unwrap();
        let kanji = Pattern::named("kanji", Path::new(".")).unwrap();
        assert!(confidence(&hiro.blocks[0], &kanji.blocks[0]) < 0.5);
        assert!(Pattern::parse("x", "1 2 3").unwrap_err().contains("3072"));
        assert!(Pattern::parse("x", &"300 ".repeat(3072)).unwrap_err().contains("0–255"));
        assert!(Pattern::named("missing.patt", Path::new("/nonexistent")).unwrap_err().contains("missing.patt"));
    }

    /// hiro.png with its square's parts repainted: `border` (None keeps the print) over the
    /// black border, and the picture, if `faint`, reduced to ±3 levels about 200 (the
    /// correlation is blind to contrast, so a faint copy scores as high as the print).
    fn repainted(border: Option<u8>, faint: bool) -> (image::RgbImage, [DVec2; 4]) {
        let mut img = image::load_from_memory(include_bytes!("../../assets/patterns/hiro.png")).unwrap().to_rgb8();
        let (a, b) = (81.0, 1919.0);
        let q = (b - a) / 4.0;
        for (x, y, p) in img.enumerate_pixels_mut() {
            let (x, y) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
            let inside = |m: f64| x > a + m && x < b - m && y > a + m && y < b - m;
            if inside(q) {
                if faint {
                    let v = if p.0[0] < 128 { 197 } else { 203 };
                    *p = image::Rgb([v; 3]);
                }
            } else if inside(0.0) {
                if let Some(v) = border {
                    *p = image::Rgb([v; 3]);
                }
            }
        }
        (img, [DVec2::new(a, a), DVec2::new(b, a), DVec2::new(b, b), DVec2::new(a, b)])
    }

    /// The acceptance beyond the confidence: the print passes; a blank white quad (white
    /// border, faint picture), a picture without its black border (a letter's outline on a
    /// sign) and a dark square (dark border, faint picture) are refused although their
    /// confidence passes.
    #[test]
    fn only_a_black_border_around_a_black_and_white_picture_is_a_marker() {
        let p = Pattern::named("hiro", Path::new(".")).unwrap();
        let judge = |border: Option<u8>, faint: bool| {
            let (img, corners) = repainted(border, faint);
            let cells = sample_cells(&img, corners, 0.5).unwrap();
            (confidence(&cells, &p.blocks[0]), looks_printed(&img, corners, 0.5, &cells))
        };
        let (score, printed) = judge(None, false);
        assert!(score > 0.8 && printed, "the print: {score}, {printed}");
        for (name, border, faint) in [
            ("blank white quad", Some(200), true),
            ("no black border", Some(200), false),
            ("dark square", Some(40), true),
        ] {
            let (score, printed) = judge(border, faint);
            assert!(score > MIN_CONFIDENCE, "{name}: confidence {score} (the case must pass the old test)");
            assert!(!printed, "{name}: taken for a printed marker");
        }
    }

    /// A frame of a blank white quad and of a dark square without a picture, each on white
    /// paper with the faint texture a camera adds: no hiro found.
    #[test]
    fn blank_and_dark_squares_are_not_hiro() {
        let p = Pattern::named("hiro", Path::new(".")).unwrap();
        let mut rng = crate::base::SplitMix64::new(3);
        for (name, fill) in [("blank", 235.0), ("dark", 30.0)] {
            let img = image::RgbImage::from_fn(320, 240, |x, y| {
                let (x, y) = (f64::from(x), f64::from(y));
                let square = (100.0..220.0).contains(&x) && (60.0..180.0).contains(&y);
                let ring = square && !((115.0..205.0).contains(&x) && (75.0..165.0).contains(&y));
                let base = if ring {
                    25.0
                } else if square {
                    fill
                } else {
                    240.0
                };
                // Shading and noise: what the confidence's normalization amplifies.
                let v = base + 4.0 * ((x * 0.21).sin() * (y * 0.17).cos()) + rng.range(-2.0, 2.0);
                image::Rgb([v.clamp(0.0, 255.0) as u8; 3])
            });
            let frame = image::DynamicImage::ImageRgb8(img.clone());
            let linear = GrayF::from_image(&frame, crate::base::images::Transfer::Srgb);
            let found = detect_pattern(&img, &frame.to_luma8(), &linear, &p, 0.5).unwrap();
            assert!(found.is_empty(), "{name}: {:?}", found.iter().map(|d| d.decision_margin).collect::<Vec<_>>());
        }
    }

    /// hiro.png, the printed marker, sampled as ARToolKit samples it: block 0, not turned.
    #[test]
    fn the_printed_hiro_image_matches_block_0_as_printed() {
        let img = image::load_from_memory(include_bytes!("../../assets/patterns/hiro.png")).unwrap().to_rgb8();
        // The black square spans pixels 81–1918 (outer edges at 81 and 1919).
        let (a, b) = (81.0, 1919.0);
        let corners = [DVec2::new(a, a), DVec2::new(b, a), DVec2::new(b, b), DVec2::new(a, b)];
        let cells = sample_cells(&img, corners, 0.5).unwrap();
        let p = Pattern::named("hiro", Path::new(".")).unwrap();
        let scores: Vec<f64> = p.blocks.iter().map(|block| confidence(&cells, block)).collect();
        assert!(scores[0] > 0.8, "{scores:?}");
        assert!(scores[1..].iter().all(|s| *s < 0.3), "{scores:?}");
    }
}

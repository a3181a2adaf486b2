//! The shadow mask taken from one photo alone (`--mask photo` without `[inputs] frame`): the
//! single route. With no second photo to compare with, nothing says which dark pixels are the
//! object's shadow and which are a dark ground — a threshold on darkness fails on dark textures.
//! The known geometry decides instead:
//!
//! 1. **The light, coarsely, from the photo itself.** For a candidate light the object's shadow
//!    outline is known (`ShadowGeometry::outline`); along it, the photo should be darker just
//!    inside than just outside. Each direction is scored by that contrast (log luminance, so a
//!    dark ground and a bright one count alike; each sample clamped, so one strong texture edge
//!    does not decide), summed along the outline and divided by the square root of the samples
//!    (a direction whose outline runs through the whole image is not favoured for its length).
//!    A grid over the sky at a wide sampling offset finds the candidates, a pattern search with a
//!    shrinking offset refines the best few to a fraction of a pixel.
//! 2. **The mask, from the photo near that outline.** Well inside the refined shadow the pixels
//!    are shadow, well outside they are not; in a band of [`BAND_PX`] around the outline each
//!    pixel is compared with the local lit and shadowed levels (means of log luminance over the
//!    pixels a few pixels outside and inside the outline, in a window around it) and is shadow
//!    below their midpoint in linear light — so the mask's edge lies where the photo's is, at the
//!    penumbra's middle, not where the coarse light put it. The soft mask is the fraction of
//!    shadow between the two levels, for umbra's confidence scoring.
//!
//! The marker's black cells (far darker than its white, lit or not) and the object's own image
//! and margin are not evidence; in the band they take their neighbours' decision, as in the pair
//! route.

use glam::{DVec2, DVec3};
use image::{GrayImage, Luma};
use rayon::prelude::*;

use super::photo::{fill_unmeasured, luminance, median, PhotoMask, PhotoReport};
use crate::base::images::LinearImage;

/// What the single route needs to know of the object's shadow: its outline and its pixels for
/// a light, in the photo's pixels (pixel (i, j) covers [i, i + 1) × [j, j + 1)).
pub trait ShadowGeometry: Sync {
    /// A polygon enclosing the shadow cast on the plane (exactly its outline for a convex
    /// object), clipped to the image; empty when there is no shadow in view.
    fn outline(&self, light: DVec3) -> Vec<DVec2>;
    /// The shadow cast on the plane as a row-major bitmap (the part the object hides included).
    fn cast(&self, light: DVec3) -> Vec<bool>;
}

/// The band around the refined outline, pixels, in which the photo decides pixel by pixel.
pub const BAND_PX: usize = 4;

/// Inside and outside samples for the local levels lie between these distances from the outline.
const LEVEL_NEAR_PX: usize = 5;
const LEVEL_FAR_PX: usize = 12;

/// The local levels are means over a window of this half-side, pixels.
const LEVEL_WINDOW_PX: usize = 14;

/// Log-luminance contrast per outline sample is clamped to this (a ratio of e^1.5 ≈ 4.5): a
/// sun shadow's contrast passes whole, a black-on-white print edge no more than it.
const CONTRAST_CLAMP: f32 = 1.5;

/// A direction needs this many usable outline samples to be scored.
const MIN_SAMPLES: usize = 24;

/// Candidate lights: elevations from this up (below it shadows leave any frame), degrees.
const MIN_ELEVATION_DEG: f64 = 3.0;

/// The coarse grid's spacing on the sky, degrees, the spacing of its samples along the
/// outline, pixels, and how many of its best local maxima are refined. Measured on 32 single
/// photos at 640 × 480 (`umbra synth` seeds 5 and 21, and the `single` photos of a `--photos
/// all` set): 1.5° finds the same lights at twice the cost; 2.5° misses one on a wood ground.
/// The samples are 3 px apart at 640 × 480 (2 px found the same lights at 1.5 times the cost),
/// closer in smaller photos, down to 2 px: at 320 × 240 samples 3 px apart (half as many along
/// the shorter outline) missed a light by 24°.
const GRID_DEG: f64 = 2.0;
const GRID_SAMPLE_PX: (f64, f64) = (2.0, 3.0);
const REFINED_CANDIDATES: usize = 8;

/// The median contrast along the found outline (log luminance) below which the photo is said to
/// show no shadow of the object: 0.1 is a tenth darker inside, a weak sun's shadow is darker by
/// a third or more.
const MIN_TYPICAL_CONTRAST: f32 = 0.1;

/// Marker pixels darker than this fraction of the marker's white are its black cells.
const MARKER_BLACK: f32 = 0.16;

/// The photo's log luminance, which pixels are evidence, and each pixel's albedo class: 1 for
/// the marker's black cells, 0 for everything else. A shadow scales every albedo by the same
/// ratio, so log-luminance differences within a class measure it; across the marker's
/// black-and-white edges they measure the print instead, and are never taken.
struct Evidence {
    w: usize,
    h: usize,
    log: Vec<f32>,
    valid: Vec<bool>,
    class: Vec<u8>,
    /// Per pixel (x, y): the class of the 2 × 2 block from (x, y) to (x + 1, y + 1) when all
    /// four pixels are evidence of that one class, else `MIXED`. The contrast search reads
    /// millions of bilinear samples; one byte decides each instead of eight.
    quad: Vec<u8>,
}

/// `Evidence::quad` of a block that mixes classes or holds a pixel that is no evidence.
const MIXED: u8 = u8::MAX;

impl Evidence {
    fn new(w: usize, h: usize, log: Vec<f32>, valid: Vec<bool>, class: Vec<u8>) -> Evidence {
        let quad = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if x + 1 >= w || y + 1 >= h {
                    return MIXED;
                }
                let block = [i, i + 1, i + w, i + w + 1];
                let c = class[i];
                if block.iter().all(|&k| valid[k] && class[k] == c) {
                    c
                } else {
                    MIXED
                }
            })
            .collect();
        Evidence { w, h, log, valid, class, quad }
    }

    /// Bilinear log luminance at continuous pixel coordinates and its class, when the four
    /// pixels around the point are all evidence of one class.
    fn at(&self, p: DVec2) -> Option<(f32, u8)> {
        let (u, v) = (p.x - 0.5, p.y - 0.5);
        if !(u >= 0.0 && v >= 0.0 && u < (self.w - 1) as f64 && v < (self.h - 1) as f64) {
            return None;
        }
        let (x0, y0) = (u as usize, v as usize);
        let (fx, fy) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
        let i = y0 * self.w + x0;
        let class = self.quad[i];
        if class == MIXED {
            return None;
        }
        let l = &self.log;
        let top = l[i] * (1.0 - fx) + l[i + 1] * fx;
        let bottom = l[i + self.w] * (1.0 - fx) + l[i + self.w + 1] * fx;
        Some((top * (1.0 - fy) + bottom * fy, class))
    }

    /// The outline contrast of `light`: Σ clamp(outside − inside) / √samples, samples every
    /// `step` pixels along the outline, `offset` pixels to either side. `None` with too few.
    fn contrast(&self, geometry: &dyn ShadowGeometry, light: DVec3, offset: f64, step: f64) -> Option<f64> {
        let (mut sum, mut count) = (0f64, 0usize);
        self.outline_samples(geometry, light, offset, step, |c| {
            sum += f64::from(c);
            count += 1;
        });
        (count >= MIN_SAMPLES).then(|| sum / (count as f64).sqrt())
    }

    /// Calls `f` with the clamped contrast (outside − inside, log luminance) of each usable
    /// sample along `light`'s shadow outline.
    fn outline_samples(
        &self,
        geometry: &dyn ShadowGeometry,
        light: DVec3,
        offset: f64,
        step: f64,
        mut f: impl FnMut(f32),
    ) {
        let outline = geometry.outline(light);
        if outline.len() < 3 {
            return;
        }
        // The outline's orientation in the image decides which side is outside.
        let area: f64 = (0..outline.len()).map(|k| outline[k].perp_dot(outline[(k + 1) % outline.len()])).sum();
        let outward_sign = if area > 0.0 { 1.0 } else { -1.0 };
        for k in 0..outline.len() {
            let (a, b) = (outline[k], outline[(k + 1) % outline.len()]);
            let edge = b - a;
            let length = edge.length();
            if length < 1e-9 {
                continue;
            }
            // For a polygon of positive signed area the outward normal of edge (ex, ey) is
            // (ey, −ex); the sign flips it for the other orientation.
            let normal = DVec2::new(edge.y, -edge.x) / length * outward_sign;
            let n = (length / step).ceil().max(1.0) as usize;
            for j in 0..n {
                let q = a + edge * ((j as f64 + 0.5) / n as f64);
                let (Some((outside, a)), Some((inside, b))) =
                    (self.at(q + normal * offset), self.at(q - normal * offset))
                else {
                    continue;
                };
                if a == b {
                    f((outside - inside).clamp(-CONTRAST_CLAMP, CONTRAST_CLAMP));
                }
            }
        }
    }
}

fn direction(az_deg: f64, el_deg: f64) -> DVec3 {
    let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
    DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
}

/// The light, coarsely, from the outline contrast: the grid, then a pattern search from each
/// of its best local maxima with the sampling offset shrinking to a pixel and a half.
fn find_light(evidence: &Evidence, geometry: &dyn ShadowGeometry) -> Option<(DVec3, f64)> {
    let mut grid: Vec<(f64, f64)> = Vec::new();
    let mut el = MIN_ELEVATION_DEG;
    while el < 89.9 {
        let step = GRID_DEG / el.to_radians().cos().max(0.05);
        let count = (360.0 / step).ceil() as usize;
        for k in 0..count {
            grid.push((k as f64 * 360.0 / count as f64, el));
        }
        el += GRID_DEG;
    }
    let coarse_offset = 6.0;
    let diagonal = (evidence.w as f64).hypot(evidence.h as f64);
    let sample_px = (GRID_SAMPLE_PX.1 * diagonal / 800.0).clamp(GRID_SAMPLE_PX.0, GRID_SAMPLE_PX.1);
    let scored: Vec<(f64, f64, f64)> = grid
        .par_iter()
        .filter_map(|&(az, el)| {
            evidence.contrast(geometry, direction(az, el), coarse_offset, sample_px).map(|s| (az, el, s))
        })
        .collect();
    if scored.is_empty() {
        return None;
    }
    // The best local maxima, at least 3 grid steps apart.
    let mut order: Vec<usize> = (0..scored.len()).collect();
    order.sort_by(|&a, &b| scored[b].2.total_cmp(&scored[a].2));
    let mut seeds: Vec<DVec3> = Vec::new();
    for &i in &order {
        let v = direction(scored[i].0, scored[i].1);
        if scored[i].2 <= 0.0 || seeds.len() >= REFINED_CANDIDATES {
            break;
        }
        if seeds.iter().all(|s| s.angle_between(v).to_degrees() > 3.0 * GRID_DEG) {
            seeds.push(v);
        }
    }
    // Every seed climbs the first stage; the best few go on to the narrow offsets.
    let angles = |v: DVec3| (v.y.atan2(v.x).to_degrees(), v.z.clamp(-1.0, 1.0).asin().to_degrees());
    let mut climbed: Vec<((f64, f64), f64)> =
        seeds.par_iter().filter_map(|&seed| climb(evidence, geometry, angles(seed), STAGES[0])).collect();
    climbed.sort_by(|a, b| b.1.total_cmp(&a.1));
    climbed.truncate(FINE_CANDIDATES);
    climbed
        .par_iter()
        .filter_map(|&(at, _)| {
            STAGES[1..].iter().try_fold((at, f64::NEG_INFINITY), |(at, _), &stage| climb(evidence, geometry, at, stage))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(at, score)| (direction(at.0, at.1), score))
}

/// One stage of the pattern search in azimuth and elevation: the sampling offset across the
/// outline and the spacing of the samples along it, pixels, and the step, degrees, from which it
/// halves to the end step. A wide offset sees a boundary a few pixels away, a narrow one places
/// it.
#[derive(Debug, Clone, Copy)]
struct Stage {
    offset_px: f64,
    sample_px: f64,
    start_step_deg: f64,
    end_step_deg: f64,
}

/// The stages every seed climbs (the first) and the best `FINE_CANDIDATES` go on through (the
/// rest). The light only places the band the mask is cut in (the estimate then refines the light
/// on the mask), so the last stage stops at a hundredth of a degree.
const STAGES: [Stage; 3] = [
    Stage { offset_px: 6.0, sample_px: 1.0, start_step_deg: 1.0, end_step_deg: 0.25 },
    Stage { offset_px: 3.0, sample_px: 1.0, start_step_deg: 0.25, end_step_deg: 0.05 },
    Stage { offset_px: 1.5, sample_px: 1.0, start_step_deg: 0.05, end_step_deg: 0.01 },
];
const FINE_CANDIDATES: usize = 3;

/// Climbs `stage` from (azimuth, elevation) `at`, degrees: the point reached and its score.
fn climb(
    evidence: &Evidence,
    geometry: &dyn ShadowGeometry,
    at: (f64, f64),
    stage: Stage,
) -> Option<((f64, f64), f64)> {
    let score = |az: f64, el: f64| -> f64 {
        if !(MIN_ELEVATION_DEG * 0.5..=89.99).contains(&el) {
            return f64::NEG_INFINITY;
        }
        evidence.contrast(geometry, direction(az, el), stage.offset_px, stage.sample_px).unwrap_or(f64::NEG_INFINITY)
    };
    let mut at = at;
    let mut best = score(at.0, at.1);
    let mut step = stage.start_step_deg;
    while step >= stage.end_step_deg {
        let az_step = step / at.1.to_radians().cos().max(0.05);
        let mut moved = false;
        for (da, de) in
            [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
        {
            let (az, el) = (at.0 + da * az_step, at.1 + de * step);
            let s = score(az, el);
            if s > best {
                (best, at, moved) = (s, (az, el), true);
            }
        }
        if !moved {
            step /= 2.0;
        }
    }
    best.is_finite().then_some((at, best))
}

/// Box sums over a (2r + 1)-square window of `values` where `keep`, with their counts, by
/// integral images.
fn window_means(values: &[f32], keep: &[bool], w: usize, h: usize, r: usize) -> (Vec<f32>, Vec<u32>) {
    let stride = w + 1;
    let mut sum = vec![0f64; stride * (h + 1)];
    let mut cnt = vec![0u32; stride * (h + 1)];
    for y in 0..h {
        let (mut row_sum, mut row_cnt) = (0f64, 0u32);
        for x in 0..w {
            let i = y * w + x;
            if keep[i] {
                row_sum += f64::from(values[i]);
                row_cnt += 1;
            }
            sum[(y + 1) * stride + x + 1] = sum[y * stride + x + 1] + row_sum;
            cnt[(y + 1) * stride + x + 1] = cnt[y * stride + x + 1] + row_cnt;
        }
    }
    let mut means = vec![0f32; w * h];
    let mut counts = vec![0u32; w * h];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            let s = sum[y1 * stride + x1] - sum[y0 * stride + x1] - sum[y1 * stride + x0] + sum[y0 * stride + x0];
            // The two positive corners first: A − B − C + D ≥ 0, but A − B − C alone may not be.
            let c = cnt[y1 * stride + x1] + cnt[y0 * stride + x0] - cnt[y0 * stride + x1] - cnt[y1 * stride + x0];
            counts[y * w + x] = c;
            means[y * w + x] = if c > 0 { (s / f64::from(c)) as f32 } else { 0.0 };
        }
    }
    (means, counts)
}

/// The outline of a bitmap as the midpoints between each set pixel and its unset 4-neighbours,
/// in pixel coordinates, bucketed in cells of `CELL` pixels for nearest-point queries.
struct Outline {
    points: Vec<DVec2>,
    cells: Vec<Vec<u32>>,
    columns: usize,
    rows: usize,
}

impl Outline {
    const CELL: usize = 8;

    fn of(pixels: &[bool], w: usize, h: usize) -> Outline {
        let (columns, rows) = (w.div_ceil(Self::CELL), h.div_ceil(Self::CELL));
        let mut out = Outline { points: Vec::new(), cells: vec![Vec::new(); columns * rows], columns, rows };
        for y in 0..h {
            for x in 0..w {
                if !pixels[y * w + x] {
                    continue;
                }
                let centre = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let neighbours = [(x > 0, -1i64, 0i64), (x + 1 < w, 1, 0), (y > 0, 0, -1), (y + 1 < h, 0, 1)];
                for (inside, dx, dy) in neighbours {
                    let j = (y as i64 + dy) as usize * w + (x as i64 + dx) as usize;
                    if inside && !pixels[j] {
                        let p = centre + DVec2::new(dx as f64, dy as f64) * 0.5;
                        let cell = (p.y as usize / Self::CELL).min(rows - 1) * columns
                            + (p.x as usize / Self::CELL).min(columns - 1);
                        out.cells[cell].push(out.points.len() as u32);
                        out.points.push(p);
                    }
                }
            }
        }
        out
    }

    /// The outline point nearest to `p` within a cell's reach.
    fn nearest(&self, p: DVec2) -> Option<DVec2> {
        let (cx, cy) = ((p.x as usize / Self::CELL) as i64, (p.y as usize / Self::CELL) as i64);
        let mut best: Option<(f64, DVec2)> = None;
        for gy in (cy - 1).max(0)..=(cy + 1).min(self.rows as i64 - 1) {
            for gx in (cx - 1).max(0)..=(cx + 1).min(self.columns as i64 - 1) {
                for &k in &self.cells[gy as usize * self.columns + gx as usize] {
                    let q = self.points[k as usize];
                    let d = q.distance_squared(p);
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, q));
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// The lit and shadowed levels of a band pixel read across the outline: a few pixels outside
/// and inside it along the line from the nearest outline point through the pixel, in the
/// pixel's albedo class. Unlike a window, this does not mix a paper's white with the ground
/// beside it where the shadow crosses from one to the other.
struct Across<'a> {
    outline: &'a Outline,
    cast: &'a [bool],
    valid: &'a [bool],
    class: &'a [u8],
    log: &'a [f32],
    w: usize,
    h: usize,
}

impl Across<'_> {
    fn levels(&self, i: usize) -> Option<(f32, f32)> {
        let p = DVec2::new((i % self.w) as f64 + 0.5, (i / self.w) as f64 + 0.5);
        let q = self.outline.nearest(p)?;
        let away = p - q;
        if away.length() < 1e-9 {
            return None;
        }
        let outward = if self.cast[i] { -away.normalize() } else { away.normalize() };
        let (mut lit, mut dark) = (Vec::new(), Vec::new());
        for t in LEVEL_NEAR_PX..=LEVEL_NEAR_PX + 4 {
            for (side, into) in [(1.0, &mut lit), (-1.0, &mut dark)] {
                let s = q + outward * (side * t as f64);
                if s.x < 0.0 || s.y < 0.0 || s.x >= self.w as f64 || s.y >= self.h as f64 {
                    continue;
                }
                let k = s.y as usize * self.w + s.x as usize;
                if self.valid[k] && self.class[k] == self.class[i] && self.cast[k] == (side < 0.0) {
                    into.push(self.log[k]);
                }
            }
        }
        if lit.len() < 2 || dark.len() < 2 {
            return None;
        }
        Some((median(&mut lit)?, median(&mut dark)?))
    }
}

/// The lit and shadowed levels (log luminance) of one albedo class: window means near each
/// pixel, with their sample counts, and the class's medians over the whole outline.
struct ClassLevels {
    lit_mean: Vec<f32>,
    lit_count: Vec<u32>,
    shadow_mean: Vec<f32>,
    shadow_count: Vec<u32>,
    global: Option<(f32, f32)>,
}

impl ClassLevels {
    /// The levels at pixel `i`: local where enough samples are near, else the class's own.
    fn at(&self, i: usize) -> Option<(f32, f32)> {
        let global = self.global;
        let lit = if self.lit_count[i] >= 8 { Some(self.lit_mean[i]) } else { global.map(|g| g.0) }?;
        let dark = if self.shadow_count[i] >= 8 { Some(self.shadow_mean[i]) } else { global.map(|g| g.1) }?;
        Some((lit, dark))
    }
}

/// How far around the cast shadow the mask's cutting reads: the far lit samples
/// (`LEVEL_FAR_PX`) and the windows their levels are averaged over (`LEVEL_WINDOW_PX`), and a
/// pixel to spare.
const CROP_PAD_PX: usize = LEVEL_FAR_PX + LEVEL_WINDOW_PX + 2;

/// A rectangle of the photo (whole pixels, clipped to it) and the copies into and out of it.
struct Crop {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
    full_w: usize,
    full_h: usize,
}

impl Crop {
    /// The bounding box of `a` ∪ `b` grown by `pad` pixels, its corner on the `Outline` cells'
    /// grid (so the nearest outline points are the ones the whole image gives); the whole image
    /// when both are empty.
    fn around(a: &[bool], b: &[bool], w: usize, h: usize, pad: usize) -> Crop {
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        for (i, _) in a.iter().zip(b).enumerate().filter(|(_, (&p, &q))| p || q) {
            let (x, y) = (i % w, i / w);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
        }
        if x1 <= x0 || y1 <= y0 {
            return Crop { x0: 0, y0: 0, w, h, full_w: w, full_h: h };
        }
        let cell = Outline::CELL;
        let (x0, y0) = (x0.saturating_sub(pad) / cell * cell, y0.saturating_sub(pad) / cell * cell);
        let (x1, y1) = ((x1 + pad).min(w), (y1 + pad).min(h));
        Crop { x0, y0, w: x1 - x0, h: y1 - y0, full_w: w, full_h: h }
    }

    fn take<T: Copy>(&self, full: &[T]) -> Vec<T> {
        (self.y0..self.y0 + self.h)
            .flat_map(|y| full[y * self.full_w + self.x0..y * self.full_w + self.x0 + self.w].iter().copied())
            .collect()
    }

    /// The whole image with `part` in the crop and `fill` elsewhere.
    fn put<T: Copy>(&self, part: &[T], fill: T) -> Vec<T> {
        let mut full = vec![fill; self.full_w * self.full_h];
        for (y, row) in part.chunks(self.w).enumerate() {
            let start = (self.y0 + y) * self.full_w + self.x0;
            full[start..start + self.w].copy_from_slice(row);
        }
        full
    }
}

/// `pixels` shrunk by `r` pixels (chessboard distance).
fn erode(pixels: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let outside: Vec<bool> = pixels.iter().map(|&p| !p).collect();
    super::dilate(&outside, w, h, r).into_iter().map(|o| !o).collect()
}

/// Extracts the shadow from `photo` (the frame with the object) alone. `object` marks the
/// object's own image, `margin` the band around it that is not evidence, `marker` the marker's
/// square (its black cells are found in it and not used), all row-major in the photo's pixels
/// (`marker` may be empty). Returns the masks and the light the photo's contrast pointed to.
pub fn extract_single(
    photo: &LinearImage,
    object: &[bool],
    margin: &[bool],
    marker: &[bool],
    geometry: &dyn ShadowGeometry,
) -> Result<(PhotoMask, DVec3), String> {
    extract_single_from(photo, object, margin, marker, geometry, None).map(|(mask, found)| (mask, found.light))
}

/// How the single route's light was found, and how clearly the photo shows its shadow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContrastLight {
    /// The light the outline contrast pointed to (toward the light, marker frame).
    pub light: DVec3,
    /// The median contrast (log luminance, outside − inside) along its outline.
    pub typical_contrast: f32,
    /// Whether the whole sky was searched: always without a seed, and with one whose
    /// neighbourhood shows no shadow (the light moved far, or the seed was wrong).
    pub global: bool,
}

/// [`extract_single`], climbing from `seed` when one is given (a video's previous light): the
/// pattern search alone, a few hundred outline evaluations instead of the sky's grid. When the
/// outline reached from the seed is not a shadow's, the whole sky is searched after all.
pub fn extract_single_from(
    photo: &LinearImage,
    object: &[bool],
    margin: &[bool],
    marker: &[bool],
    geometry: &dyn ShadowGeometry,
    seed: Option<DVec3>,
) -> Result<(PhotoMask, ContrastLight), String> {
    let (w, h) = (photo.width as usize, photo.height as usize);
    if w < 16 || h < 16 || object.len() != w * h || margin.len() != w * h {
        return Err(format!("the photo is too small ({w} × {h}) to find a shadow in"));
    }
    let lum: Vec<f32> = photo.pixels.par_iter().map(|&p| luminance(p)).collect();
    // The marker's black cells and the print's edges, which mix both albedos (within a pixel of
    // them nothing is evidence), found near the marker only.
    let (black, print_edge) = if marker.len() != w * h {
        (vec![false; w * h], vec![false; w * h])
    } else {
        let near = Crop::around(marker, marker, w, h, 4);
        let (lum, object, marker) = (near.take(&lum), near.take(object), near.take(marker));
        let black = marker_black(&lum, &object, &marker, near.w, near.h);
        let grown = super::dilate(&black, near.w, near.h, 1);
        let shrunk = erode(&black, near.w, near.h, 1);
        let edge: Vec<bool> = grown.iter().zip(&shrunk).map(|(&g, &s)| g && !s).collect();
        (near.put(&black, false), near.put(&edge, false))
    };
    // A clipped pixel (the sensor's white) is no measure of a ratio; it is lit.
    let clipped: Vec<bool> = photo.pixels.par_iter().map(|p| super::photo::is_clipped(*p)).collect();
    let valid: Vec<bool> = (0..w * h)
        .into_par_iter()
        .map(|i| !object[i] && !margin[i] && !print_edge[i] && !clipped[i] && lum[i] > 1e-5)
        .collect();
    let class: Vec<u8> = black.par_iter().map(|&b| u8::from(b)).collect();
    let log: Vec<f32> = lum.par_iter().map(|&v| v.max(1e-5).ln()).collect();
    let evidence = Evidence::new(w, h, log, valid, class);

    // The best outline must be a shadow's: darker inside along most of it, not a chance
    // alignment with the ground's pattern (a photo without the object's shadow still has a best).
    let typical_of = |light: DVec3| {
        let mut samples = Vec::new();
        evidence.outline_samples(geometry, light, 3.0, 1.0, |c| samples.push(c));
        median(&mut samples).unwrap_or(0.0)
    };
    let from_seed =
        seed.and_then(|s| climb_from(&evidence, geometry, s)).filter(|&l| typical_of(l) >= MIN_TYPICAL_CONTRAST);
    let (light, global) = match from_seed {
        Some(light) => (light, false),
        None => match find_light(&evidence, geometry) {
            Some((light, _)) => (light, true),
            None => {
                return Err(
                    "no shadow found: no light makes the object's shadow darker than the ground around it".into()
                )
            }
        },
    };
    let typical = typical_of(light);
    if typical < MIN_TYPICAL_CONTRAST {
        return Err(format!(
            "no shadow found: along the best outline of the object's shadow the photo is only {:.0} % darker inside \
             than outside (a shadow is darker by {:.0} % or more)",
            (1.0 - (-typical).exp()) * 100.0,
            (1.0 - (-MIN_TYPICAL_CONTRAST).exp()) * 100.0
        ));
    }
    let Evidence { log, valid, class, .. } = evidence;

    // 2. The mask near the refined outline. Everything it reads lies within `CROP_PAD_PX` of
    //    the cast shadow (and the object), so it works on that part of the image only: the
    //    same figures, a fraction of the time.
    let cast = geometry.cast(light);
    let (full_w, full_h) = (w, h);
    let crop = Crop::around(&cast, object, w, h, CROP_PAD_PX);
    let (w, h) = (crop.w, crop.h);
    let (cast, object, valid, class, log, lum, clipped) = (
        crop.take(&cast),
        crop.take(object),
        crop.take(&valid),
        crop.take(&class),
        crop.take(&log),
        crop.take(&lum),
        crop.take(&clipped),
    );
    let cast_visible: Vec<bool> = cast.iter().zip(&object).map(|(&c, &o)| c && !o).collect();
    let core = erode(&cast, w, h, BAND_PX);
    let reach = super::dilate(&cast, w, h, BAND_PX);
    let inner_near = erode(&cast, w, h, LEVEL_NEAR_PX);
    let inner_far = erode(&cast, w, h, LEVEL_FAR_PX);
    let outer_near = super::dilate(&cast, w, h, LEVEL_NEAR_PX);
    let outer_far = super::dilate(&cast, w, h, LEVEL_FAR_PX);
    let lit_sample: Vec<bool> = (0..w * h).map(|i| valid[i] && outer_far[i] && !outer_near[i]).collect();
    // A thin shadow (a pole's) has no pixel 5 px inside: its inside samples are its core then.
    let mut shadow_sample: Vec<bool> = (0..w * h).map(|i| valid[i] && inner_near[i] && !inner_far[i]).collect();
    if shadow_sample.iter().filter(|&&s| s).count() < 10 {
        let centre = erode(&cast, w, h, 1);
        shadow_sample = (0..w * h).map(|i| valid[i] && centre[i]).collect();
    }
    let pick = |keep: &[bool], c: u8| -> Vec<f32> {
        (0..w * h).filter(|&i| keep[i] && class[i] == c).map(|i| log[i]).collect()
    };
    let (Some(global_lit), Some(global_shadow)) =
        (median(&mut pick(&lit_sample, 0)), median(&mut pick(&shadow_sample, 0)))
    else {
        return Err("no shadow found: the object's shadow leaves too little ground in view to measure".into());
    };
    // The local levels of each class; the marker's black, where it has no level of its own
    // near a pixel, is left to its neighbours.
    let levels: Vec<ClassLevels> = (0..2u8)
        .map(|c| {
            let of = |keep: &[bool]| -> Vec<bool> { (0..w * h).map(|i| keep[i] && class[i] == c).collect() };
            let (lit_mean, lit_count) = window_means(&log, &of(&lit_sample), w, h, LEVEL_WINDOW_PX);
            let (shadow_mean, shadow_count) = window_means(&log, &of(&shadow_sample), w, h, LEVEL_WINDOW_PX);
            let global = if c == 0 {
                Some((global_lit, global_shadow))
            } else {
                median(&mut pick(&lit_sample, c)).zip(median(&mut pick(&shadow_sample, c)))
            };
            ClassLevels { lit_mean, lit_count, shadow_mean, shadow_count, global }
        })
        .collect();
    // Each band pixel is compared through a 3 × 3 mean of its measured neighbours of its class,
    // so a textured ground's single dark grain does not decide it; in linear light, where a box
    // filter keeps a straight edge's midpoint where the edge is.
    let smoothed: Vec<(Vec<f32>, Vec<u32>)> = (0..2u8)
        .map(|c| {
            let keep: Vec<bool> = (0..w * h).map(|i| valid[i] && class[i] == c).collect();
            window_means(&lum, &keep, w, h, 1)
        })
        .collect();

    let across =
        Across { outline: &Outline::of(&cast, w, h), cast: &cast, valid: &valid, class: &class, log: &log, w, h };

    let mut shadow: Vec<Option<bool>> = vec![Some(false); w * h];
    let mut fraction = vec![0f32; w * h];
    let mut unmeasured_px = 0;
    for i in 0..w * h {
        if object[i] || !reach[i] {
            continue;
        }
        if core[i] {
            shadow[i] = Some(true);
            fraction[i] = 1.0;
            continue;
        }
        if clipped[i] {
            continue;
        }
        let c = class[i] as usize;
        let (smooth, smooth_count) = (&smoothed[c].0, &smoothed[c].1);
        let level = across.levels(i).or_else(|| levels[c].at(i));
        let (Some((lit, dark)), true) = (level, valid[i] && smooth_count[i] > 0) else {
            shadow[i] = None;
            unmeasured_px += 1;
            continue;
        };
        let (lit, dark) = (lit.exp(), dark.exp());
        let value = smooth[i];
        if lit <= dark {
            shadow[i] = Some(cast_visible[i]);
            fraction[i] = if cast_visible[i] { 1.0 } else { 0.0 };
            continue;
        }
        shadow[i] = Some(value < (lit + dark) / 2.0);
        fraction[i] = ((lit - value) / (lit - dark)).clamp(0.0, 1.0);
    }
    fill_unmeasured(&mut shadow, &object, w, h);
    let ratio: Vec<f32> = (0..w * h)
        .map(|i| {
            let l = &levels[class[i] as usize];
            if valid[i] && l.lit_count[i] > 0 {
                (log[i] - l.lit_mean[i]).exp()
            } else {
                1.0
            }
        })
        .collect();
    // Back to the whole photo: outside the crop nothing is shadow and every ratio is 1.
    let (shadow, fraction, valid, ratio) =
        (crop.put(&shadow, Some(false)), crop.put(&fraction, 0.0), crop.put(&valid, false), crop.put(&ratio, 1.0));
    let (w, h) = (full_w, full_h);
    let binary = GrayImage::from_fn(w as u32, h as u32, |x, y| {
        Luma([if shadow[y as usize * w + x as usize] == Some(true) { 255 } else { 0 }])
    });
    let soft = GrayImage::from_fn(w as u32, h as u32, |x, y| {
        let i = y as usize * w + x as usize;
        let f = if valid[i] {
            fraction[i]
        } else if shadow[i] == Some(true) {
            1.0
        } else {
            0.0
        };
        Luma([(f * 255.0).round() as u8])
    });
    let umbra = (global_shadow - global_lit).exp();
    let shadow_px = shadow.iter().filter(|s| **s == Some(true)).count();
    let report = PhotoReport {
        route: "single",
        gain: [1.0; 3],
        shift: [0.0; 2],
        umbra_ratio: f64::from(umbra),
        threshold: f64::from((1.0 + umbra) / 2.0),
        shadow_px,
        unmeasured_px,
        contrast_light: Some(light.to_array()),
    };
    let found = ContrastLight { light, typical_contrast: typical, global };
    Ok((PhotoMask { binary, soft, ratio, report }, found))
}

/// The pattern search's stages from `seed` alone (no grid): the light a video's next frame
/// shows when the last frame's light is near it.
fn climb_from(evidence: &Evidence, geometry: &dyn ShadowGeometry, seed: DVec3) -> Option<DVec3> {
    if !(seed.is_finite() && seed.z > 0.0) {
        return None;
    }
    let seed = seed.normalize();
    let start = (seed.y.atan2(seed.x).to_degrees(), seed.z.clamp(-1.0, 1.0).asin().to_degrees().max(MIN_ELEVATION_DEG));
    STAGES
        .iter()
        .try_fold((start, f64::NEG_INFINITY), |(at, _), &stage| climb(evidence, geometry, at, stage))
        .map(|(at, _)| direction(at.0, at.1))
}

/// The marker's black cells: inside its square (grown by 2 px for the pose's error), pixels
/// darker than `MARKER_BLACK` of the square's white (its 95th percentile), grown by a pixel
/// for their anti-aliased edges.
fn marker_black(lum: &[f32], object: &[bool], marker: &[bool], w: usize, h: usize) -> Vec<bool> {
    if marker.len() != w * h {
        return vec![false; w * h];
    }
    let square = super::dilate(marker, w, h, 2);
    let mut inside: Vec<f32> = (0..w * h).filter(|&i| square[i] && !object[i]).map(|i| lum[i]).collect();
    if inside.len() < 16 {
        return vec![false; w * h];
    }
    let k = inside.len() * 95 / 100;
    let (_, white, _) = inside.select_nth_unstable_by(k, f32::total_cmp);
    let limit = *white * MARKER_BLACK;
    let black: Vec<bool> = (0..w * h).map(|i| square[i] && lum[i] < limit).collect();
    super::dilate(&black, w, h, 1)
}

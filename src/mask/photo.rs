//! The shadow mask taken from the photos themselves (`--mask photo`), pair route: the frame with
//! the real object and the frame without it, taken from the same place. What changed between them
//! is the object and its shadow; the shadow is where the light dropped.
//!
//! Everything happens in linear light (the caller decodes the frames, `base::images`):
//! 1. **Photometric alignment.** A per-channel gain fitted on the background (the object's image
//!    left out; a median, then a mean over the pixels within 15 % of it, so shadows, the
//!    object's and any other, do not pull it): exposure and white balance may change between
//!    two shots.
//! 2. **Geometric alignment.** The reference is registered to the photo by a translation: an
//!    integer search, then Gauss–Newton (Lucas–Kanade) to a hundredth of a pixel, on background
//!    pixels that did not change and whose texture stands out of the noise (measured in the
//!    photos), with the bias that interpolating a noisy reference adds taken out; a shift whose
//!    standard error exceeds [`MAX_SHIFT_SIGMA_PX`] (plain ground and noise) leaves the integer
//!    one. A shift over [`MAX_SHIFT_PX`] or a shift that differs between the image's quarters (a
//!    rotation, a zoom) is refused: the photos are not a pair then. So is a photo clipped over
//!    more than [`MAX_CLIPPED_FRACTION`] of its ground (overexposed).
//! 3. **The ratio image** R = photo / (gain · reference): 1 where nothing changed, the umbra
//!    ratio in the umbra. The umbra ratio is measured in this scene (the median of the shadowed
//!    pixels, refined twice), and the mask is R below the midpoint between lit (1) and it, so the
//!    mask's edge lies at the middle of the penumbra; the soft mask is the fraction of shadow,
//!    (1 − R) / (1 − umbra), for umbra's confidence scoring.
//! 4. Pixels too dark in the reference to measure a ratio (the marker's black), and the margin
//!    around the object's image (its outline may be off by the pose's error), take the decision of
//!    their measured neighbours, so a shadow that touches the object reaches it; the object's own
//!    image is never shadow.
//!
//! Other shadows present in both photos cancel in R; one that appears only in the photo is a
//! component of its own, which the object rule (`preprocess_near`) drops when it is far from the
//! object.

use image::{GrayImage, Luma};
use rayon::prelude::*;

use crate::base::images::LinearImage;

/// The largest camera shift between the two photos, pixels, that is still a pair (a tripod
/// nudged); beyond it the photos are refused.
pub const MAX_SHIFT_PX: f64 = 2.0;

/// How far the shift measured in one quarter of the image may differ from the whole image's
/// before the photos count as rotated or zoomed, pixels.
pub const MAX_QUARTER_DISAGREEMENT_PX: f64 = 0.5;

/// Reference pixels darker than this (linear luminance) give no ratio: the marker's black.
const DARK: f32 = 0.02;

/// A channel at or above this (linear, of 1) is taken as clipped by the sensor.
pub(super) const CLIPPED: f32 = 0.985;

/// The largest fraction of the photo (outside the object) that may be clipped; beyond it the
/// photo is refused as overexposed.
pub const MAX_CLIPPED_FRACTION: f64 = 0.8;

pub(super) fn is_clipped(p: [f32; 3]) -> bool {
    p.iter().any(|&v| v >= CLIPPED)
}

/// Ratios within this of the gain count as unchanged background when fitting gain and shift.
const UNCHANGED: f32 = 0.15;

/// Ratios below this count as shadow candidates when the umbra ratio is measured.
const SHADOW_CANDIDATE: f32 = 0.9;

/// The integer search for the shift covers ±this many pixels.
const SEARCH_PX: i32 = 6;

/// What the extraction measured, for the summary and the result file's `mask_preprocessing`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PhotoReport {
    /// "pair": the photo with the object against the one without it; "single": the photo with
    /// the object alone (`mask::photo_single`).
    pub route: &'static str,
    /// Per-channel gain (R, G, B) from the reference to the photo.
    pub gain: [f64; 3],
    /// Shift (x, y) of the photo relative to the reference, pixels.
    pub shift: [f64; 2],
    /// The ratio photo / reference in the umbra, measured in this scene.
    pub umbra_ratio: f64,
    /// The ratio below which a pixel is shadow: the midpoint between 1 and the umbra ratio.
    pub threshold: f64,
    /// Pixels marked shadow, before the components are chosen.
    pub shadow_px: usize,
    /// Pixels too dark in the reference to measure (they took their neighbours' decision).
    pub unmeasured_px: usize,
    /// The single route: the light the photo's contrast along the shadow's outline pointed to,
    /// from which the mask was cut (the estimate then refines it on the mask).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contrast_light: Option<[f64; 3]>,
}

impl PhotoReport {
    /// One line for summaries: the route and what it measured.
    pub fn describe(&self) -> String {
        match self.route {
            "single" => format!(
                "single route (frame_with_object alone): umbra ratio {:.3} (threshold {:.3}), {} px shadow, {} px not \
                 measurable took their neighbours'",
                self.umbra_ratio, self.threshold, self.shadow_px, self.unmeasured_px
            ),
            _ => format!(
                "pair route: gain {:.3} {:.3} {:.3}, shift {:+.3}, {:+.3} px, umbra ratio {:.3} (threshold {:.3}), {} px \
                 shadow, {} px too dark to measure took their neighbours'",
                self.gain[0],
                self.gain[1],
                self.gain[2],
                self.shift[0],
                self.shift[1],
                self.umbra_ratio,
                self.threshold,
                self.shadow_px,
                self.unmeasured_px
            ),
        }
    }
}

/// The masks extracted from a pair of photos, in the photos' pixels.
#[derive(Debug, Clone)]
pub struct PhotoMask {
    /// 255 where shadow, 0 elsewhere.
    pub binary: GrayImage,
    /// The fraction of shadow, 0–255.
    pub soft: GrayImage,
    /// The ratio image (row-major; 1 where unmeasured or the object).
    pub ratio: Vec<f32>,
    pub report: PhotoReport,
}

pub(super) fn luminance(p: [f32; 3]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

/// Bilinear sample of a row-major image at (x, y) in pixel-centre coordinates (pixel i's centre
/// at i); `None` outside.
fn sample(values: &[f32], w: usize, h: usize, x: f64, y: f64) -> Option<f32> {
    if x < 0.0 || y < 0.0 || x > (w - 1) as f64 || y > (h - 1) as f64 {
        return None;
    }
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let at = |xx: usize, yy: usize| values[yy * w + xx];
    let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
    let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
    Some(top * (1.0 - fy) + bottom * fy)
}

pub(super) fn median(values: &mut [f32]) -> Option<f32> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, f32::total_cmp);
    Some(*m)
}

/// A robust gain: the median ratio, then the mean of the ratios within `UNCHANGED` of it.
fn robust_gain(ratios: &mut [f32]) -> Option<f32> {
    let m = median(ratios)?;
    let near: Vec<f32> = ratios.iter().copied().filter(|r| (r / m - 1.0).abs() < UNCHANGED).collect();
    Some(if near.is_empty() { m } else { near.iter().sum::<f32>() / near.len() as f32 })
}

/// Extracts the shadow from `photo` (the frame with the object) against `reference` (the frame
/// without it). `object` marks the object's own image in the photos' pixels (never shadow),
/// `margin` a band around it whose pixels are not measured but filled from their neighbours
/// (the pose's uncertainty, the object's anti-aliased outline). An error says why the two photos
/// are not a usable pair.
pub fn extract_pair(
    photo: &LinearImage,
    reference: &LinearImage,
    object: &[bool],
    margin: &[bool],
) -> Result<PhotoMask, String> {
    if (photo.width, photo.height) != (reference.width, reference.height) {
        return Err(format!(
            "the photo is {} × {} but the reference frame is {} × {}",
            photo.width, photo.height, reference.width, reference.height
        ));
    }
    let (w, h) = (photo.width as usize, photo.height as usize);
    if w < 8 || h < 8 || object.len() != w * h || margin.len() != w * h {
        return Err(format!("the photos are too small ({w} × {h}) to compare"));
    }
    let photo_lum: Vec<f32> = photo.pixels.par_iter().map(|&p| luminance(p)).collect();
    let ref_lum: Vec<f32> = reference.pixels.par_iter().map(|&p| luminance(p)).collect();
    // A clipped value (the sensor's white) says only "at least this bright": no ratio, no
    // evidence of gain or shift. A pixel clipped in the photo with the object is lit (a shadow
    // halves the light; a clipped pixel is brighter than the reference's expectation of it).
    let photo_clipped: Vec<bool> = photo.pixels.par_iter().map(|p| is_clipped(*p)).collect();
    let clipped: Vec<bool> = photo_clipped.iter().zip(&reference.pixels).map(|(&a, &r)| a || is_clipped(r)).collect();
    // Where most of the ground is clipped, what is left to fit the gain on is mostly the shadow
    // itself, and the shadow would measure as no change: say so instead.
    let (ground, clipped_ground) = (0..w * h)
        .filter(|&i| !object[i] && !margin[i])
        .fold((0usize, 0usize), |(n, c), i| (n + 1, c + usize::from(photo_clipped[i])));
    if clipped_ground as f64 > MAX_CLIPPED_FRACTION * ground as f64 {
        return Err(format!(
            "the photo with the object is overexposed: {:.0} % of it outside the object is clipped to white (more than \
             {:.0} %), so the light its shadow takes away cannot be measured: retake it with less exposure, or give a mask \
             file",
            100.0 * clipped_ground as f64 / ground.max(1) as f64,
            100.0 * MAX_CLIPPED_FRACTION
        ));
    }
    let background: Vec<bool> =
        (0..w * h).into_par_iter().map(|i| !object[i] && !margin[i] && ref_lum[i] > DARK && !clipped[i]).collect();

    // 1. First per-channel gains, without a shift (sub-pixel shifts barely move a median); the
    //    alignment then compares the photo with the reference in the photo's colour balance, so
    //    an edge between two colours is not mistaken for a shift.
    //    The gains are medians: every other pixel of every other row is plenty, at a quarter of
    //    the time.
    let gain_pixels: Vec<usize> =
        (0..h).step_by(2).flat_map(|y| (0..w).step_by(2).map(move |x| y * w + x)).filter(|&i| background[i]).collect();
    let mut first_gain = [0f32; 3];
    for (c, g) in first_gain.iter_mut().enumerate() {
        let mut r: Vec<f32> = gain_pixels
            .iter()
            .copied()
            .filter(|&i| reference.pixels[i][c] > DARK / 4.0)
            .map(|i| photo.pixels[i][c] / reference.pixels[i][c])
            .collect();
        *g = robust_gain(&mut r).ok_or("the reference frame is black outside the object")?;
    }
    let balanced: Vec<f32> = reference
        .pixels
        .par_iter()
        .map(|p| luminance([first_gain[0] * p[0], first_gain[1] * p[1], first_gain[2] * p[2]]))
        .collect();
    let gain0 = luminance(first_gain);

    // 2. The shift: integer search on every 4th pixel, then Gauss–Newton on the unchanged pixels.
    let registration = Registration { photo: &photo_lum, reference: &balanced, w, h };
    let m = SEARCH_PX as usize;
    let grid: Vec<u32> = (m..h.saturating_sub(m))
        .step_by(4)
        .flat_map(|y| (m..w.saturating_sub(m)).step_by(4).map(move |x| y * w + x))
        .filter(|&i| background[i])
        .map(|i| i as u32)
        .collect();
    let start = integer_shift(&registration, &grid);
    // The sub-pixel shift is measured only where nothing changed: not in the object's shadow
    // (nor in any other new one), nor a few pixels around it. A pixel changed when the photo
    // lies outside the range of the reference's 3 × 3 neighbourhood at the integer shift (an edge
    // still a fraction of a pixel off stays inside it; a shadowed pixel does not), and the
    // change is grown so that shadowed dark print beside shadowed white is left out too.
    let changed = changed_pixels(&photo_lum, &balanced, w, h, start, &background);
    let unchanged: Vec<bool> = background.par_iter().zip(&changed).map(|(&b, &c)| b && !c).collect();
    let (evidence, noise) = shift_evidence(&registration, start, &grid, &unchanged);
    // Without texture that stands out of the noise there is nothing to register on: the camera
    // stays where the tripod put it (a few dozen noise pixels would otherwise walk it anywhere).
    let global = refine_shift(&registration, start, &evidence, noise);
    let shift = if global.sigma_px <= MAX_SHIFT_SIGMA_PX { global.shift } else { start };
    let moved = shift.0.hypot(shift.1);
    if moved > MAX_SHIFT_PX {
        return Err(format!(
            "the camera moved between the two photos (a shift of {moved:.1} px, more than {MAX_SHIFT_PX} px): retake them \
             from a tripod, or give a mask file"
        ));
    }
    let (hw, hh) = (w / 2, h / 2);
    let quarters = [
        Rect { x0: 0, y0: 0, x1: hw, y1: hh },
        Rect { x0: hw, y0: 0, x1: w, y1: hh },
        Rect { x0: 0, y0: hh, x1: hw, y1: h },
        Rect { x0: hw, y0: hh, x1: w, y1: h },
    ];
    let locals: Vec<Aligned> = quarters
        .par_iter()
        .map(|q| {
            let inside: Vec<u32> =
                evidence.iter().copied().filter(|&i| q.contains(i as usize % w, i as usize / w)).collect();
            refine_shift(&registration, shift, &inside, noise)
        })
        .collect();
    for local in locals {
        let off = (local.shift.0 - shift.0).hypot(local.shift.1 - shift.1);
        // A quarter speaks when its texture pins its shift (strength) and the disagreement is
        // far beyond its own standard error (a quarter of JPEG blocks and clipped sky pins
        // nothing, however many pixels it has).
        let significant = off > QUARTER_SIGMAS * local.sigma_px;
        if local.strength >= MIN_STRENGTH && off > MAX_QUARTER_DISAGREEMENT_PX && significant {
            return Err(format!(
                "the camera turned or zoomed between the two photos (one quarter of the image moved {off:.2} px more than \
                 the rest): retake them from a tripod, or give a mask file"
            ));
        }
    }

    // The reference moved onto the photo (NaN where it has no pixel).
    let shifted = shifted_image(&reference.pixels, w, h, shift);

    // 3. Per-channel gain on the aligned background, then the ratio image.
    let mut gain = [0f32; 3];
    for (c, g) in gain.iter_mut().enumerate() {
        let mut r: Vec<f32> = gain_pixels
            .iter()
            .copied()
            .filter(|&i| shifted[i][c] > DARK / 4.0)
            .map(|i| photo.pixels[i][c] / shifted[i][c])
            .collect();
        *g = robust_gain(&mut r).unwrap_or(gain0);
    }
    let (ratio, measured): (Vec<f32>, Vec<bool>) = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let s = shifted[i];
            let expected = luminance([gain[0] * s[0], gain[1] * s[1], gain[2] * s[2]]);
            if !object[i] && !margin[i] && !clipped[i] && expected.is_finite() && expected > DARK * gain0 {
                (photo_lum[i] / expected, true)
            } else {
                (1.0, false)
            }
        })
        .unzip();

    // The umbra ratio: the median of the shadowed pixels, refined twice with the midpoint.
    // Only the object's own shadow counts: the darker regions that touch the object's margin
    // (another shadow, darker or lighter, must not move the threshold the object's edge sits on).
    // The regions are those of the candidates (ratio below `SHADOW_CANDIDATE`), found once by
    // a flood from the margin (only the pixels reached are visited): the darker pixels the
    // refinements take lie inside them.
    let dark = |i: usize| (measured[i] && ratio[i] < SHADOW_CANDIDATE) || margin[i];
    let own: Vec<f32> = reached_from(margin, w, h, &dark)
        .into_iter()
        .filter(|&i| measured[i] && ratio[i] < SHADOW_CANDIDATE)
        .map(|i| ratio[i])
        .collect();
    let shadowed = |limit: f32| -> Vec<f32> { own.iter().copied().filter(|&r| r < limit).collect() };
    let mut candidates = shadowed(SHADOW_CANDIDATE);
    if candidates.len() < 10 {
        return Err(
            "no shadow found: nothing next to the object is darker in the photo with the object than in the reference"
                .into(),
        );
    }
    let mut umbra = median(&mut candidates).unwrap_or(0.0);
    for _ in 0..2 {
        let mut darker = shadowed((1.0 + umbra) / 2.0);
        if let Some(m) = median(&mut darker) {
            umbra = m;
        }
    }
    let umbra = umbra.clamp(0.0, 0.95);
    let threshold = (1.0 + umbra) / 2.0;

    // 4. The masks; unmeasured pixels take their measured neighbours' majority.
    let mut shadow: Vec<Option<bool>> = (0..w * h)
        .map(|i| match (measured[i], photo_clipped[i] && !object[i]) {
            (true, _) => Some(ratio[i] < threshold),
            (false, true) => Some(false),
            (false, false) => None,
        })
        .collect();
    let unmeasured_px = (0..w * h).filter(|&i| shadow[i].is_none() && !object[i] && !margin[i]).count();
    fill_unmeasured(&mut shadow, object, w, h);
    let binary = GrayImage::from_fn(w as u32, h as u32, |x, y| {
        Luma([if shadow[y as usize * w + x as usize] == Some(true) { 255 } else { 0 }])
    });
    let soft = GrayImage::from_fn(w as u32, h as u32, |x, y| {
        let i = y as usize * w + x as usize;
        let fraction = if measured[i] {
            ((1.0 - ratio[i]) / (1.0 - umbra)).clamp(0.0, 1.0)
        } else if shadow[i] == Some(true) {
            1.0
        } else {
            0.0
        };
        Luma([(fraction * 255.0).round() as u8])
    });
    let shadow_px = shadow.iter().filter(|s| **s == Some(true)).count();
    Ok(PhotoMask {
        binary,
        soft,
        ratio,
        report: PhotoReport {
            route: "pair",
            gain: gain.map(f64::from),
            shift: [shift.0, shift.1],
            umbra_ratio: f64::from(umbra),
            threshold: f64::from(threshold),
            shadow_px,
            unmeasured_px,
            contrast_light: None,
        },
    })
}

/// A part of the image, pixel ranges [x0, x1) × [y0, y1).
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Rect {
    fn contains(&self, x: usize, y: usize) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }
}

/// The two luminance images being registered, the reference already in the photo's colour
/// balance.
struct Registration<'a> {
    photo: &'a [f32],
    reference: &'a [f32],
    w: usize,
    h: usize,
}

/// The integer shift (reference sampled at x + d) with the least absolute difference on the
/// `grid` pixels (every 4th background pixel, at least `SEARCH_PX` from the border).
fn integer_shift(r: &Registration, grid: &[u32]) -> (f64, f64) {
    let Registration { photo, reference, w, .. } = *r;
    let offsets: Vec<(i32, i32)> =
        (-SEARCH_PX..=SEARCH_PX).flat_map(|dy| (-SEARCH_PX..=SEARCH_PX).map(move |dx| (dx, dy))).collect();
    let costs: Vec<f32> = offsets
        .par_iter()
        .map(|&(dx, dy)| {
            let offset = dy as isize * w as isize + dx as isize;
            // Robust to the shadow: a changed pixel counts at most 0.1.
            let sum: f32 = grid
                .iter()
                .map(|&i| (photo[i as usize] - reference[(i as isize + offset) as usize]).abs().min(0.1))
                .sum();
            if grid.is_empty() {
                f32::INFINITY
            } else {
                sum / grid.len() as f32
            }
        })
        .collect();
    let mut best = (f32::INFINITY, (0.0, 0.0));
    let mut still = f32::INFINITY;
    for (&(dx, dy), &cost) in offsets.iter().zip(&costs) {
        if cost < best.0 {
            best = (cost, (f64::from(dx), f64::from(dy)));
        }
        if (dx, dy) == (0, 0) {
            still = cost;
        }
    }
    // A plain ground under noise matches every shift about equally: the camera stays where a
    // tripod put it unless another shift is clearly better.
    if best.0 > still * (1.0 - INTEGER_SHIFT_MARGIN) {
        return (0.0, 0.0);
    }
    best.1
}

/// How much lower (relative) another integer shift's cost must be than no shift's to be taken.
const INTEGER_SHIFT_MARGIN: f32 = 0.05;

/// Pixels where `photo` left the range of `reference`'s 3 × 3 neighbourhood at the integer
/// shift `start` by more than `UNCHANGED`, grown by `CHANGE_GROWTH_PX` (see `extract_pair`).
fn changed_pixels(
    photo: &[f32],
    reference: &[f32],
    w: usize,
    h: usize,
    start: (f64, f64),
    background: &[bool],
) -> Vec<bool> {
    // The 3 × 3 range, separably: along the rows, then along the columns.
    let along_rows = |pick: fn(f32, f32) -> f32| -> Vec<f32> {
        let mut out = vec![0f32; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let line = &reference[y * w..(y + 1) * w];
            for x in 0..w {
                row[x] = line[x.saturating_sub(1)..(x + 2).min(w)].iter().copied().reduce(pick).unwrap_or(line[x]);
            }
        });
        out
    };
    let range = |rows: Vec<f32>, pick: fn(f32, f32) -> f32| -> Vec<f32> {
        let mut out = vec![0f32; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                *v = (y.saturating_sub(1)..(y + 2).min(h)).map(|ny| rows[ny * w + x]).reduce(pick).unwrap_or(0.0);
            }
        });
        out
    };
    let (lo, hi) = rayon::join(|| range(along_rows(f32::min), f32::min), || range(along_rows(f32::max), f32::max));
    let (dx, dy) = (start.0 as i64, start.1 as i64);
    let mut changed = vec![false; w * h];
    changed.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let cy = y as i64 + dy;
        if cy < 0 || cy >= h as i64 {
            return;
        }
        for (x, c) in row.iter_mut().enumerate() {
            let (i, cx) = (y * w + x, x as i64 + dx);
            // A pixel whose shifted neighbourhood's centre left the reference is not judged.
            if cx < 0 || cx >= w as i64 || !background[i] {
                continue;
            }
            let j = cy as usize * w + cx as usize;
            *c = photo[i] < lo[j] * (1.0 - UNCHANGED) || photo[i] > hi[j] * (1.0 + UNCHANGED);
        }
    });
    super::dilate(&changed, w, h, CHANGE_GROWTH_PX)
}

/// How far the changed pixels are grown before the shift is measured on the rest, pixels.
const CHANGE_GROWTH_PX: usize = 3;

/// The pixels the sub-pixel shift is measured on: the `grid`'s region at full density, where
/// `unchanged` holds and the reference has texture at the integer shift `start`. A pixel
/// without texture says nothing about a shift; under noise it says something false (its noisy
/// gradient pulls the estimate toward `start`), so the gradient must stand above the noise,
/// measured as the spread of photo − reference on the grid.
fn shift_evidence(r: &Registration, start: (f64, f64), grid: &[u32], unchanged: &[bool]) -> (Vec<u32>, f64) {
    let Registration { photo, reference, w, h } = *r;
    let (dx, dy) = (start.0 as isize, start.1 as isize);
    let offset = dy * w as isize + dx;
    let mut differences: Vec<f32> = grid
        .iter()
        .map(|&i| i as usize)
        .filter(|&i| unchanged[i])
        .map(|i| (photo[i] - reference[(i as isize + offset) as usize]).abs())
        .collect();
    // The noise: the spread of photo − reference (σ_diff = √2 σ, from the median absolute
    // difference). A central difference has σ_g = σ / √2 = σ_diff / 2; texture must stand three
    // of those above it.
    let spread = median(&mut differences).unwrap_or(0.0) * 1.4826;
    let least = (1.5 * spread).max(MIN_TEXTURE);
    let m = SEARCH_PX as usize + 1;
    let textured: Vec<u32> = (m..h.saturating_sub(m))
        .into_par_iter()
        .flat_map_iter(|y| {
            (m..w.saturating_sub(m)).filter_map(move |x| {
                let i = y * w + x;
                if !unchanged[i] {
                    return None;
                }
                // The photo's own gradient, from the neighbours only: its noise is independent
                // of the residual's (photo[i] and the reference), so choosing pixels by it
                // does not bias the shift, as choosing by the reference's noisy gradient would.
                let gx = (photo[i + 1] - photo[i - 1]) / 2.0;
                let gy = (photo[i + w] - photo[i - w]) / 2.0;
                (gx * gx + gy * gy > least * least).then_some(i as u32)
            })
        })
        .collect();
    // A textured ground gives hundreds of thousands; a spread of `MAX_EVIDENCE` of them fixes
    // the shift to well under a hundredth of a pixel in a fraction of the time.
    let step = textured.len().div_ceil(MAX_EVIDENCE).max(1);
    // The reference's own noise, from its high-pass h = r₀ − (r₋₁ + r₁) / 2 on the grid (var h
    // = 1.5 σ²; a texture smooth at the pixel scale adds little, and the median ignores edges).
    let mut high_pass: Vec<f32> = grid
        .iter()
        .map(|&i| (i as isize + offset) as usize)
        .filter(|&j| j >= 1 && j + 1 < reference.len())
        .map(|j| (reference[j] - (reference[j - 1] + reference[j + 1]) / 2.0).abs())
        .collect();
    let sigma = f64::from(median(&mut high_pass).unwrap_or(0.0)) * 1.4826 / 1.5f64.sqrt();
    (textured.into_iter().step_by(step).collect(), sigma * sigma)
}

/// The expected product of the noise in a bilinear sample's gradient (samples half a pixel
/// either side) and in the sample itself, per unit of the reference's noise variance, at the
/// fractional position `f` along that axis: the gradient and the value share source pixels
/// except at whole and half pixels. Uncorrected, it makes Gauss–Newton drift toward the nearest
/// half pixel wherever noise outweighs the texture (a plain ground under noise moved 0.6 px).
fn gradient_noise_correlation(f: f64) -> f64 {
    let f = f.rem_euclid(1.0);
    if f < 0.5 {
        3.0 * f * f - 1.5 * f
    } else {
        let g = 1.0 - f;
        -(3.0 * g * g - 1.5 * g)
    }
}

/// The variance of a bilinear sample of unit-variance independent noise at fractional
/// position `f` along one axis, relative to a pixel's.
fn interpolated_variance(f: f64) -> f64 {
    let f = f.rem_euclid(1.0);
    (1.0 - f) * (1.0 - f) + f * f
}

/// The most pixels the sub-pixel shift is measured on (every k-th textured pixel beyond it).
const MAX_EVIDENCE: usize = 20_000;

/// Texture below this linear-light gradient per pixel is no evidence of a shift even without
/// noise.
const MIN_TEXTURE: f32 = 1e-3;

/// Gauss–Newton refinement of the shift `start` on the `evidence` pixels; `noise` is the
/// reference's noise variance, whose correlation between a sample and its gradient is taken
/// out of the normal equations (see `gradient_noise_correlation`).
fn refine_shift(r: &Registration, start: (f64, f64), evidence: &[u32], noise: f64) -> Aligned {
    let Registration { photo, reference, w, h } = *r;
    let mut d = start;
    let mut strength = 0.0;
    let mut sigma_px = f64::INFINITY;
    for _ in 0..20 {
        let normal = |sums: [f64; 7], &i: &u32| -> [f64; 7] {
            let i = i as usize;
            let (sx, sy) = ((i % w) as f64 + d.0, (i / w) as f64 + d.1);
            let (Some(v), Some(vx0), Some(vx1), Some(vy0), Some(vy1)) = (
                sample(reference, w, h, sx, sy),
                sample(reference, w, h, sx - 0.5, sy),
                sample(reference, w, h, sx + 0.5, sy),
                sample(reference, w, h, sx, sy - 0.5),
                sample(reference, w, h, sx, sy + 0.5),
            ) else {
                return sums;
            };
            // Shadows and other changes are not alignment evidence; an edge still a fraction of
            // a pixel off is, so the tolerance scales with the brightest neighbour.
            let local = v.max(vx0).max(vx1).max(vy0).max(vy1);
            if v <= 0.0 || (photo[i] - v).abs() > UNCHANGED * local {
                return sums;
            }
            let (gx, gy) = (f64::from(vx1 - vx0), f64::from(vy1 - vy0));
            let e = f64::from(photo[i] - v);
            [
                sums[0] + gx * gx,
                sums[1] + gx * gy,
                sums[2] + gy * gy,
                sums[3] + gx * e,
                sums[4] + gy * e,
                sums[5] + e * e,
                sums[6] + 1.0,
            ]
        };
        let add = |a: [f64; 7], b: [f64; 7]| -> [f64; 7] { std::array::from_fn(|k| a[k] + b[k]) };
        // Chunks summed in parallel, then added in order: the same sums, to the last bit, on
        // every run whatever the threads did (a resumed eval compares results).
        let partial: Vec<[f64; 7]> =
            evidence.par_chunks(4096).map(|chunk| chunk.iter().fold([0.0; 7], normal)).collect();
        let [a11, a12, a22, b1, b2, ee, n] = partial.into_iter().fold([0.0; 7], add);
        // Σ g e holds n·σ²·E[g v] of noise alone (e = photo − v): taken out, the shift follows
        // the texture only.
        let (b1, b2) = (
            b1 + n * noise * gradient_noise_correlation(d.0) * interpolated_variance(d.1),
            b2 + n * noise * gradient_noise_correlation(d.1) * interpolated_variance(d.0),
        );
        let det = a11 * a22 - a12 * a12;
        // The smaller eigenvalue of the normal matrix: how well the part's texture pins the shift
        // in its weakest direction.
        strength = (a11 + a22) / 2.0 - (((a11 - a22) / 2.0).powi(2) + a12 * a12).sqrt();
        // The shift's standard error in that direction: the residuals' spread over √strength.
        sigma_px = if n > 2.0 && strength > 0.0 { (ee / (n - 2.0) / strength).sqrt() } else { f64::INFINITY };
        if det.abs() < 1e-12 {
            break;
        }
        let step = ((a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det);
        // A bounded step keeps a flat part from throwing the estimate far off.
        let step = (step.0.clamp(-1.0, 1.0), step.1.clamp(-1.0, 1.0));
        d = (d.0 + step.0, d.1 + step.1);
        if step.0.hypot(step.1) < 1e-3 {
            break;
        }
    }
    Aligned { shift: d, strength, sigma_px }
}

/// `pixels` (row-major, `w × h`) moved by the constant `shift`: pixel (x, y) takes the bilinear
/// value at (x + shift.0, y + shift.1), NaN where that falls outside (as `sample`, with the
/// weights computed once, since they are the same for every pixel).
fn shifted_image(pixels: &[[f32; 3]], w: usize, h: usize, shift: (f64, f64)) -> Vec<[f32; 3]> {
    // Per column and per row: the two source indices and the weight of the second, if inside.
    let taps = |n: usize, d: f64| -> Vec<Option<(usize, usize, f32)>> {
        (0..n)
            .map(|k| {
                let s = k as f64 + d;
                if s < 0.0 || s > (n - 1) as f64 {
                    return None;
                }
                let k0 = s.floor() as usize;
                Some((k0, (k0 + 1).min(n - 1), (s - k0 as f64) as f32))
            })
            .collect()
    };
    let (columns, rows) = (taps(w, shift.0), taps(h, shift.1));
    let mut out = vec![[f32::NAN; 3]; w * h];
    out.par_chunks_mut(w).zip(&rows).for_each(|(line, row)| {
        let Some((y0, y1, fy)) = *row else { return };
        for (value, column) in line.iter_mut().zip(&columns) {
            let Some((x0, x1, fx)) = *column else { continue };
            let (a, b, c, d) = (pixels[y0 * w + x0], pixels[y0 * w + x1], pixels[y1 * w + x0], pixels[y1 * w + x1]);
            for ch in 0..3 {
                let top = a[ch] * (1.0 - fx) + b[ch] * fx;
                let bottom = c[ch] * (1.0 - fx) + d[ch] * fx;
                value[ch] = top * (1.0 - fy) + bottom * fy;
            }
        }
    });
    out
}

/// A shift and how strongly the texture it was measured on pins it.
#[derive(Debug, Clone, Copy)]
struct Aligned {
    shift: (f64, f64),
    /// The normal matrix's smaller eigenvalue (squared linear-light gradient summed over pixels).
    strength: f64,
    /// The shift's standard error in its weakest direction, pixels (from the residuals at the
    /// last step).
    sigma_px: f64,
}

/// A quarter of the image pins its own shift only with this much texture (about 40 pixels of a
/// strong edge in its weakest direction); a plain quarter is not asked.
const MIN_STRENGTH: f64 = 1.0;

/// The sub-pixel shift is taken when its standard error is at most this, pixels; a less certain
/// one (an image of plain ground and noise) leaves the integer shift.
pub const MAX_SHIFT_SIGMA_PX: f64 = 0.1;

/// How many of its standard errors a quarter's shift must differ by to count as turned.
const QUARTER_SIGMAS: f64 = 5.0;

/// The pixels where `inside` holds that are 8-connected to a `seeds` pixel through such pixels
/// (the seeds themselves included when `inside` holds there), in the order reached.
pub(super) fn reached_from(seeds: &[bool], w: usize, h: usize, inside: &dyn Fn(usize) -> bool) -> Vec<usize> {
    let mut seen = vec![false; w * h];
    let mut order: Vec<usize> = (0..w * h).filter(|&i| seeds[i] && inside(i)).collect();
    for &i in &order {
        seen[i] = true;
    }
    let mut next = 0;
    while next < order.len() {
        let i = order[next];
        next += 1;
        let (x, y) = (i % w, i / w);
        for ny in y.saturating_sub(1)..(y + 2).min(h) {
            for nx in x.saturating_sub(1)..(x + 2).min(w) {
                let j = ny * w + nx;
                if !seen[j] && inside(j) {
                    seen[j] = true;
                    order.push(j);
                }
            }
        }
    }
    order
}

/// Gives each undecided pixel outside the object the majority decision of its decided
/// 8-neighbours, sweeping until every pixel is decided (ties and isolated pixels: not shadow);
/// the object's own pixels do not vote and end as not shadow.
pub(super) fn fill_unmeasured(shadow: &mut [Option<bool>], object: &[bool], w: usize, h: usize) {
    for _ in 0..w.max(h) {
        let mut changed = false;
        let snapshot = shadow.to_vec();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if snapshot[i].is_some() || object[i] {
                    continue;
                }
                let (mut yes, mut no) = (0, 0);
                for ny in y.saturating_sub(1)..(y + 2).min(h) {
                    for nx in x.saturating_sub(1)..(x + 2).min(w) {
                        match snapshot[ny * w + nx] {
                            Some(true) => yes += 1,
                            Some(false) => no += 1,
                            None => {}
                        }
                    }
                }
                if yes + no > 0 {
                    shadow[i] = Some(yes > no);
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    for (s, &inside) in shadow.iter_mut().zip(object) {
        if inside || s.is_none() {
            *s = Some(false);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::SplitMix64;

    /// A textured ground with a square shadow (ratio 0.4) and an object block; `shift` moves the
    /// photo's content, `gain` scales its channels.
    fn pair(shift: (f64, f64), gain: [f32; 3], noise: f32) -> (LinearImage, LinearImage, Vec<bool>, Vec<bool>) {
        let (w, h) = (96usize, 72usize);
        let ground = |x: f64, y: f64| -> [f32; 3] {
            let t = 0.45 + 0.2 * ((x * 0.37).sin() * (y * 0.23).cos()) as f32;
            [t, t * 0.9, t * 0.8]
        };
        let object = |x: usize, y: usize| (30..40).contains(&x) && (20..34).contains(&y);
        let in_shadow = |x: f64, y: f64| (40.0..60.0).contains(&x) && (24.0..40.0).contains(&y);
        let mut rng = SplitMix64::new(7);
        let mut reference = Vec::new();
        let mut photo = Vec::new();
        let mut truth = Vec::new();
        for y in 0..h {
            for x in 0..w {
                reference.push(ground(x as f64, y as f64));
                // The photo sees the world moved by −shift: its pixel x shows the reference's x + shift.
                let (sx, sy) = (x as f64 + shift.0, y as f64 + shift.1);
                let mut p = ground(sx, sy);
                if in_shadow(sx, sy) {
                    p = p.map(|v| v * 0.4);
                }
                if object(x, y) {
                    p = [0.8, 0.2, 0.2];
                }
                let n = |rng: &mut SplitMix64| noise * (rng.unit() as f32 - 0.5) * 2.0;
                photo.push([p[0] * gain[0] + n(&mut rng), p[1] * gain[1] + n(&mut rng), p[2] * gain[2] + n(&mut rng)]);
                truth.push(in_shadow(x as f64 + 0.5, y as f64 + 0.5) && !object(x, y));
            }
        }
        let strict: Vec<bool> = (0..w * h).map(|i| object(i % w, i / w)).collect();
        let image = |pixels| LinearImage { width: w as u32, height: h as u32, pixels };
        (image(photo), image(reference), strict, truth)
    }

    /// The band of 2 px around the object.
    fn margin(object: &[bool]) -> Vec<bool> {
        let (w, h) = (96i64, 72i64);
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                !object[i as usize]
                    && (-2..=2i64).any(|dy| {
                        (-2..=2i64).any(|dx| {
                            let (nx, ny) = (x + dx, y + dy);
                            nx >= 0 && ny >= 0 && nx < w && ny < h && object[(ny * w + nx) as usize]
                        })
                    })
            })
            .collect()
    }

    fn disagreement(mask: &GrayImage, truth: &[bool], object: &[bool]) -> usize {
        mask.pixels().zip(truth).zip(object).filter(|((p, &t), &o)| !o && (p.0[0] == 255) != t).count()
    }

    #[test]
    fn a_clean_pair_gives_the_shadow_and_its_umbra_ratio() {
        let (photo, reference, object, truth) = pair((0.0, 0.0), [1.0; 3], 0.0);
        let m = extract_pair(&photo, &reference, &object, &margin(&object)).unwrap();
        assert!((m.report.umbra_ratio - 0.4).abs() < 0.01, "{:?}", m.report);
        assert!(m.report.shift[0].abs() < 0.02 && m.report.shift[1].abs() < 0.02, "{:?}", m.report);
        assert_eq!(disagreement(&m.binary, &truth, &object), 0);
    }

    #[test]
    fn exposure_white_balance_noise_and_a_subpixel_shift_are_measured_and_undone() {
        let (photo, reference, object, truth) = pair((0.4, -0.3), [1.3, 1.2, 1.05], 0.01);
        let m = extract_pair(&photo, &reference, &object, &margin(&object)).unwrap();
        let r = &m.report;
        assert!((r.shift[0] - 0.4).abs() < 0.05 && (r.shift[1] + 0.3).abs() < 0.05, "{r:?}");
        assert!((r.gain[0] - 1.3).abs() < 0.02 && (r.gain[2] - 1.05).abs() < 0.02, "{r:?}");
        assert!((r.umbra_ratio - 0.4).abs() < 0.03, "{r:?}");
        // Only the shadow's outline may differ (its edges moved by a fraction of a pixel).
        let wrong = disagreement(&m.binary, &truth, &object);
        assert!(wrong <= 40, "{wrong} pixels wrong of {}", truth.iter().filter(|&&t| t).count());
    }

    #[test]
    fn a_shadow_across_a_black_and_white_print_is_not_taken_for_a_camera_that_turned() {
        // A checkered print (the marker's black and white) under the shadow, a rim of it lit: the
        // shadowed black beside shadowed white stays within the tolerance of an edge, and must
        // not count as evidence of where the reference lies.
        let (w, h) = (96usize, 72usize);
        let print = |x: usize, y: usize| -> f32 {
            if (38..66).contains(&x) && (22..46).contains(&y) {
                // Cells of 6 px, black or white at random (a periodic pattern would alias).
                if ((x / 6) * 7 + (y / 6) * 13 + (x / 6) * (y / 6)) % 5 < 2 {
                    0.05
                } else {
                    0.9
                }
            } else {
                0.5
            }
        };
        let object = |x: usize, y: usize| (30..40).contains(&x) && (20..34).contains(&y);
        // A triangle, so its edges cut the print's cells unevenly.
        let in_shadow = |x: usize, y: usize| x >= 40 && y >= 24 && (x - 40) + (y - 24) < 24;
        let (mut photo, mut reference) = (Vec::new(), Vec::new());
        for y in 0..h {
            for x in 0..w {
                let v = print(x, y);
                reference.push([v; 3]);
                let p = if object(x, y) {
                    [0.8, 0.2, 0.2]
                } else if in_shadow(x, y) {
                    [v * 0.45; 3]
                } else {
                    [v; 3]
                };
                photo.push(p);
            }
        }
        let strict: Vec<bool> = (0..w * h).map(|i| object(i % w, i / w)).collect();
        let image = |pixels| LinearImage { width: w as u32, height: h as u32, pixels };
        let m = extract_pair(&image(photo), &image(reference), &strict, &margin(&strict)).unwrap();
        assert!(m.report.shift[0].abs() < 0.02 && m.report.shift[1].abs() < 0.02, "{:?}", m.report);
        assert!((m.report.umbra_ratio - 0.45).abs() < 0.02, "{:?}", m.report);
    }

    #[test]
    fn a_camera_that_moved_is_refused() {
        let (photo, reference, object, _) = pair((4.0, 1.0), [1.0; 3], 0.0);
        let err = extract_pair(&photo, &reference, &object, &margin(&object)).unwrap_err();
        assert!(err.contains("camera moved"), "{err}");
    }

    #[test]
    fn strong_noise_on_a_textured_ground_does_not_pull_the_shift_toward_zero() {
        // Noise of ±0.06 (uniform, σ ≈ 0.035, as a phone's at ISO 1600) on a ground whose
        // texture is weaker than that in most pixels: the noisy gradients of the flat pixels
        // would shrink the estimate toward the integer start, were they taken as evidence.
        let (photo, reference, object, _) = pair((0.45, -0.35), [1.0; 3], 0.06);
        let m = extract_pair(&photo, &reference, &object, &margin(&object)).unwrap();
        let r = &m.report;
        assert!((r.shift[0] - 0.45).abs() < 0.05 && (r.shift[1] + 0.35).abs() < 0.05, "{r:?}");
    }

    #[test]
    fn an_overexposed_photo_is_refused_and_says_so() {
        // Gain 4 clips nearly all the ground (0.45 ± 0.2, × 4), not the whole shadow (× 0.4).
        let (photo, reference, object, _) = pair((0.0, 0.0), [4.0; 3], 0.0);
        let photo = LinearImage { pixels: photo.pixels.iter().map(|p| p.map(|v| v.min(1.0))).collect(), ..photo };
        let Err(err) = extract_pair(&photo, &reference, &object, &margin(&object)) else {
            panic!("an overexposed photo was measured");
        };
        assert!(err.contains("overexposed") && err.contains("clipped"), "{err}");
        // Less exposure than that is measured: a fifth clipped still gives the umbra ratio.
        let (photo, reference, object, _) = pair((0.0, 0.0), [1.6; 3], 0.0);
        let photo = LinearImage { pixels: photo.pixels.iter().map(|p| p.map(|v| v.min(1.0))).collect(), ..photo };
        let clipped = photo.pixels.iter().filter(|p| is_clipped(**p)).count() as f64 / photo.pixels.len() as f64;
        assert!(clipped > 0.05 && clipped < MAX_CLIPPED_FRACTION, "{clipped}");
        let m = extract_pair(&photo, &reference, &object, &margin(&object)).unwrap();
        assert!((m.report.umbra_ratio - 0.4).abs() < 0.03, "{:?}", m.report);
    }

    #[test]
    fn the_constant_shift_resampling_is_the_bilinear_sample_everywhere() {
        let (w, h) = (13usize, 9usize);
        let mut rng = SplitMix64::new(3);
        let pixels: Vec<[f32; 3]> =
            (0..w * h).map(|_| [rng.unit() as f32, rng.unit() as f32, rng.unit() as f32]).collect();
        for shift in [(0.0, 0.0), (0.37, -0.81), (-2.25, 1.5), (12.5, 0.0), (0.0, -9.0)] {
            let moved = shifted_image(&pixels, w, h, shift);
            for c in 0..3 {
                let plane: Vec<f32> = pixels.iter().map(|p| p[c]).collect();
                for i in 0..w * h {
                    let expected = sample(&plane, w, h, (i % w) as f64 + shift.0, (i / w) as f64 + shift.1);
                    match expected {
                        Some(v) => assert!((moved[i][c] - v).abs() < 1e-6, "{shift:?} pixel {i}"),
                        None => assert!(moved[i][c].is_nan(), "{shift:?} pixel {i}"),
                    }
                }
            }
        }
    }

    #[test]
    fn the_flood_reaches_exactly_the_pixels_connected_to_a_seed() {
        // Two blobs, one touching the seed diagonally, one apart.
        let (w, h) = (8usize, 5usize);
        let inside_at = |x: usize, y: usize| matches!((x, y), (1, 1) | (2, 2) | (3, 2) | (6, 0) | (6, 1) | (7, 4));
        let mut seeds = vec![false; w * h];
        seeds[w + 1] = true;
        let inside = |i: usize| inside_at(i % w, i / w);
        let mut reached = reached_from(&seeds, w, h, &inside);
        reached.sort();
        assert_eq!(reached, vec![w + 1, 2 * w + 2, 2 * w + 3]);
    }

    #[test]
    fn a_plain_ground_under_noise_in_both_photos_stays_where_the_tripod_put_it() {
        // Nothing but noise to register on (the marker hidden under the object and its shadow,
        // as in a real close-up): bilinear interpolation averages the reference's noise away
        // at half pixels, which drew Gauss–Newton 0.6 px off until it was taken out.
        let (w, h) = (160usize, 120usize);
        let object = |x: usize, y: usize| (60..80).contains(&x) && (40..68).contains(&y);
        let in_shadow = |x: usize, y: usize| (80..120).contains(&x) && (48..80).contains(&y);
        let mut rng = SplitMix64::new(11);
        let mut noisy = |v: f32| -> [f32; 3] {
            // The sum of four uniforms: close to Gaussian, σ ≈ 0.03.
            let n: f32 = (0..4).map(|_| rng.unit() as f32 - 0.5).sum::<f32>() * 0.052;
            [v + n, (v + n) * 0.95, (v + n) * 0.9]
        };
        let (mut photo, mut reference) = (Vec::new(), Vec::new());
        for y in 0..h {
            for x in 0..w {
                reference.push(noisy(0.5));
                let v = if object(x, y) {
                    0.15
                } else if in_shadow(x, y) {
                    0.2
                } else {
                    0.5
                };
                photo.push(noisy(v));
            }
        }
        let strict: Vec<bool> = (0..w * h).map(|i| object(i % w, i / w)).collect();
        let margin: Vec<bool> = {
            let grown = super::super::dilate(&strict, w, h, 2);
            grown.iter().zip(&strict).map(|(&g, &o)| g && !o).collect()
        };
        let image = |pixels| LinearImage { width: w as u32, height: h as u32, pixels };
        let m = extract_pair(&image(photo), &image(reference), &strict, &margin).unwrap();
        let r = &m.report;
        assert!(r.shift[0].hypot(r.shift[1]) < 0.1, "{r:?}");
        assert!((r.umbra_ratio - 0.4).abs() < 0.05, "{r:?}");
    }

    #[test]
    fn photos_without_a_shadow_are_refused() {
        let (_, reference, object, _) = pair((0.0, 0.0), [1.0; 3], 0.0);
        let err = extract_pair(&reference, &reference, &object, &margin(&object)).unwrap_err();
        assert!(err.contains("no shadow"), "{err}");
    }
}

//! Mask preprocessing (thesis 4.1.2): from a shadow estimator's gray confidence image to the
//! binary shadow mask M that every score is computed against.
//!
//! The pipeline is the thesis's: Otsu's threshold, Suzuki–Abe contours, keep the outer contour
//! whose filled region is brightest on average in the gray input (the estimator's most confident
//! shadow), and M = that contour filled. Everything else (noise blobs, weaker shadows) is dropped.

pub mod checks;
mod fill;
mod load;
mod object_region;
mod otsu;
pub mod photo;
pub mod photo_single;
#[cfg(test)]
mod tests;

use std::borrow::Cow;
use std::path::Path;

use image::GrayImage;
use imageproc::contours::{find_contours, BorderType};

use crate::error::{Error, Result};
use fill::FilledRegion;

pub use load::load_gray;
pub use object_region::{dilate, ObjectRegion};
pub use otsu::otsu_level;

/// Which pixel value marks shadow in the input mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Polarity {
    /// White (high values) is shadow: ARShadowGAN's convention and the default.
    #[default]
    White,
    /// Black (low values) is shadow; the image is inverted before anything else.
    Black,
}

impl Polarity {
    /// The name the scene file and `--mask-polarity` use.
    pub fn name(self) -> &'static str {
        match self {
            Polarity::White => "white",
            Polarity::Black => "black",
        }
    }

    /// The other polarity.
    pub fn other(self) -> Polarity {
        match self {
            Polarity::White => Polarity::Black,
            Polarity::Black => Polarity::White,
        }
    }

    /// `gray` with shadow as high values: as it is for white, inverted for black.
    pub fn corrected(self, gray: &GrayImage) -> Cow<'_, GrayImage> {
        match self {
            Polarity::White => Cow::Borrowed(gray),
            Polarity::Black => {
                let mut inverted = gray.clone();
                inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
                Cow::Owned(inverted)
            }
        }
    }
}

/// The preprocessed binary mask M (thesis 4.1.2), row-major, `true` = shadow.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowMask {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<bool>,
}

impl ShadowMask {
    /// Whether pixel (x, y) is shadow. Panics when (x, y) lies outside the mask, like slice
    /// indexing: callers iterate over the mask's own size.
    pub fn get(&self, x: u32, y: u32) -> bool {
        assert!(x < self.width && y < self.height, "pixel ({x}, {y}) outside the mask");
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Number of shadow pixels, |M|.
    pub fn count(&self) -> usize {
        self.pixels.iter().filter(|&&p| p).count()
    }

    /// M as an image: 255 for shadow, 0 elsewhere (for traces and overlays).
    pub fn to_image(&self) -> GrayImage {
        let raw = self.pixels.iter().map(|&p| if p { 255 } else { 0 }).collect();
        // The buffer has exactly width × height bytes by construction.
        GrayImage::from_raw(self.width, self.height, raw).unwrap_or_else(|| GrayImage::new(0, 0))
    }
}

/// What preprocessing did, for the trace and the summary.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PreprocessReport {
    /// Otsu's level; pixels above it (after the polarity correction) were foreground.
    pub otsu_level: u8,
    /// Outer contours found in the thresholded image.
    pub contours: usize,
    /// Mean gray value (polarity-corrected, 0..=255) of the kept contour's filled region.
    pub chosen_contour_mean: f64,
    /// |M|.
    pub shadow_pixels: usize,
    /// Filled regions that passed the object rule, other than M, largest first (pixels).
    pub survivors: Vec<usize>,
    /// Filled regions the object rule dropped (too far from the object, or specks), largest
    /// first (pixels).
    pub dropped: Vec<usize>,
    /// No component lay near the object: the largest was kept (`mask_far_from_object`).
    pub fallback_largest: bool,
    /// The rule that chose the components, in words with its numbers.
    pub rule: String,
    /// Fraction of the image in the thresholded shadow class (before any component is dropped).
    pub coverage: f64,
    /// Whether M touches all four borders of the image.
    pub touches_every_border: bool,
    /// The mask showed salt noise, and bumps of one or two thin pixels were removed before the
    /// components were chosen.
    pub salt_cleanup: bool,
    /// Fraction of pixels with mid-gray values (`MID_GRAY_LOW..=MID_GRAY_HIGH`).
    pub mid_gray: f64,
}

/// A preprocessed mask: M, what was done, and the other components that passed the object rule
/// (umbra's method keeps the sizeable ones beside M).
#[derive(Debug, Clone)]
pub struct Preprocessed {
    pub mask: ShadowMask,
    pub report: PreprocessReport,
    /// Every surviving filled region other than M, as row-major pixel indices, largest first.
    pub survivors: Vec<Vec<u32>>,
}

/// A mask with at least `SALT_MIN_SPECKS` components of at most `SALT_SPECK_MAX_PX` pixels
/// shows salt noise; its one- and two-pixel bumps are removed (see `preprocess_near`).
pub const SALT_MIN_SPECKS: usize = 5;
pub const SALT_SPECK_MAX_PX: usize = 4;
/// Thin runs of at most this many pixels are salt's bumps (see `remove_bumps`).
pub const SALT_BUMP_MAX_PX: usize = 2;

/// Gray values from here to `MID_GRAY_HIGH` are "mid-gray": a mask or an estimator's
/// confidence has them only along its edges and in soft parts; a photo has them nearly
/// everywhere.
pub const MID_GRAY_LOW: u8 = 32;
pub const MID_GRAY_HIGH: u8 = 223;

/// Thesis 4.1.2: polarity correction → Otsu threshold → Suzuki–Abe contours → keep the outer
/// contour whose filled region has the highest mean intensity → M = that filled region. No
/// object rule: see [`preprocess_near`] for the one estimates use.
pub fn preprocess(
    gray: &GrayImage,
    polarity: Polarity,
    file: &Path,
    field: &str,
) -> Result<(ShadowMask, PreprocessReport)> {
    preprocess_near(gray, polarity, None, file, field).map(|p| (p.mask, p.report))
}

/// Thesis 4.1.2 with the object rule first: polarity correction → Otsu threshold → Suzuki–Abe
/// contours → drop the filled regions that cannot be the object's shadow (`object_region`: not
/// within `reach_px` of the object's image or footprint; specks when a larger region is near)
/// → keep the brightest survivor → M = that filled region.
///
/// Details that the thesis leaves open, fixed here:
/// - Foreground is `pixel > level`, as imageproc's and OpenCV's binary thresholds do. An image
///   with one gray value gets level 0, so it is all foreground unless it is all black.
/// - Only outer contours compete (a hole border encloses background, not a shadow). The filled
///   region of a contour is the contour plus everything it encloses, holes and anything inside
///   them included, as OpenCV's `drawContours` with thickness −1 paints it.
/// - Means are compared exactly (as integer fractions). Ties go to the larger region, and only
///   between regions of equal mean and size to the first found (row-major order). The thesis
///   does not say; scan order alone let a 9-pixel speck above an exact mask's shadow win.
/// - With `object` given and no region near it, the largest region is kept and
///   `fallback_largest` is set (estimators do miss the footprint). Without `object` (or when the
///   object shows nowhere in the mask) every region competes.
///
/// `file` and `field` name the mask's source for errors: a mask with no foreground left after
/// thresholding (all black, or inverted by the wrong polarity) is an input error.
pub fn preprocess_near(
    gray: &GrayImage,
    polarity: Polarity,
    object: Option<&ObjectRegion>,
    file: &Path,
    field: &str,
) -> Result<Preprocessed> {
    let (width, height) = gray.dimensions();
    let no_shadow = |level: u8| {
        let hint = match polarity {
            Polarity::White => "shadow must be white; set mask_polarity = \"black\" if it is black",
            Polarity::Black => "shadow must be black with mask_polarity = \"black\"",
        };
        Error::input(
            file,
            field,
            format!("the mask has no shadow pixels after Otsu thresholding (level {level}; {hint})"),
        )
    };
    if width == 0 || height == 0 {
        return Err(no_shadow(0));
    }
    let object = object.filter(|o| !o.is_empty() && (o.width, o.height) == (width, height));

    let corrected = polarity.corrected(gray);
    let level = otsu_level(&corrected);

    // imageproc's border following never starts an outer border at x = 0 (it looks for a
    // background pixel to the left), so a region touching the left edge would come back as a
    // "hole". A one-pixel background frame avoids that and matches OpenCV, which treats the
    // outside of the image as background.
    let (Some(padded_w), Some(padded_h)) = (width.checked_add(2), height.checked_add(2)) else {
        return Err(Error::input(file, field, "the mask image is too large"));
    };
    let mut binary = GrayImage::new(padded_w, padded_h);
    let mut foreground = 0usize;
    let mut mid = 0usize;
    for (x, y, p) in corrected.enumerate_pixels() {
        let v = p.0[0];
        if v > level {
            binary.put_pixel(x + 1, y + 1, image::Luma([255]));
            foreground += 1;
        }
        mid += (MID_GRAY_LOW..=MID_GRAY_HIGH).contains(&v) as usize;
    }
    // Every outer contour's filled region. Contour points are foreground pixels, never in the
    // frame, so x, y ≥ 1 below.
    struct Candidate {
        pixels: Vec<u32>,
        sum: u64,
        near: bool,
    }
    let regions = |binary: &GrayImage| -> Vec<Candidate> {
        let contours = find_contours::<u32>(binary);
        let mut candidates = Vec::new();
        for contour in contours.iter().filter(|c| c.border_type == BorderType::Outer) {
            let points: Vec<(u32, u32)> = contour.points.iter().map(|p| (p.x - 1, p.y - 1)).collect();
            let Some(region) = FilledRegion::new(&points) else {
                continue;
            };
            let (sum, _) = region.intensity(&corrected);
            let pixels: Vec<u32> = region.pixels().map(|(x, y)| y * width + x).collect();
            let near = object.is_none_or(|o| pixels.iter().any(|&i| o.is_near(i as usize)));
            candidates.push(Candidate { pixels, sum, near });
        }
        candidates
    };
    let mut candidates = regions(&binary);
    // Salt noise: many specks of a few pixels. The same noise lands next to the shadow too, where
    // it joins the shadow as one-pixel bumps that bend its outline (one such pixel moved an
    // answer by 0.23° in a 256 × 256 mask). Where the mask shows salt, thin runs of one or two
    // pixels (in no 2 × 2 square of foreground) are removed; edges and corners down to right
    // angles, and longer thin slivers, stay as they are. (A full 2 × 2 opening took 23 pixels of
    // true shadow slivers from one mask.) A clean mask is left alone: its single tip pixels are
    // signal.
    let salt_specks = candidates.iter().filter(|c| c.pixels.len() <= SALT_SPECK_MAX_PX).count();
    let salt_cleanup = object.is_some() && salt_specks >= SALT_MIN_SPECKS;
    // The binary image is not needed after this: the cleanup works on it in place.
    if salt_cleanup && remove_bumps(&mut binary, object) > 0 {
        candidates = regions(&binary);
    }
    drop(binary);
    let outer_count = candidates.len();
    if candidates.is_empty() {
        return Err(no_shadow(level));
    }

    // The object rule: the near regions survive; among them, specks only when nothing larger is
    // near. With nothing near, the largest region alone.
    let mut survivor: Vec<bool> = candidates.iter().map(|c| c.near).collect();
    let mut fallback_largest = false;
    if let Some(o) = object {
        if !survivor.iter().any(|&s| s) {
            fallback_largest = true;
            let largest = (0..candidates.len()).max_by_key(|&i| (candidates[i].pixels.len(), usize::MAX - i));
            if let Some(i) = largest {
                survivor[i] = true;
            }
        } else if (0..candidates.len()).any(|i| survivor[i] && candidates[i].pixels.len() >= o.speck_px) {
            for (s, c) in survivor.iter_mut().zip(&candidates) {
                *s &= c.pixels.len() >= o.speck_px;
            }
        }
    }

    // The brightest survivor (exact mean), then the larger, then the first.
    let mut best: Option<usize> = None;
    for i in (0..candidates.len()).filter(|&i| survivor[i]) {
        let better = match best {
            None => true,
            Some(b) => {
                let (c, bc) = (&candidates[i], &candidates[b]);
                let lhs = c.sum as u128 * bc.pixels.len() as u128;
                let rhs = bc.sum as u128 * c.pixels.len() as u128;
                lhs > rhs || (lhs == rhs && c.pixels.len() > bc.pixels.len())
            }
        };
        if better {
            best = Some(i);
        }
    }
    let Some(best) = best else {
        return Err(no_shadow(level));
    };

    let mut pixels = vec![false; width as usize * height as usize];
    for &i in &candidates[best].pixels {
        pixels[i as usize] = true;
    }
    let touches_every_border = touches_every_border(&pixels, width as usize, height as usize);
    let mask = ShadowMask { width, height, pixels };
    let count = candidates[best].pixels.len();
    let chosen_sum = candidates[best].sum;
    let mut survivors_px: Vec<Vec<u32>> = Vec::new();
    let mut dropped = Vec::new();
    for (i, c) in candidates.into_iter().enumerate() {
        if i == best {
            continue;
        }
        if survivor[i] {
            survivors_px.push(c.pixels);
        } else {
            dropped.push(c.pixels.len());
        }
    }
    survivors_px.sort_by_key(|p| std::cmp::Reverse(p.len()));
    dropped.sort_by_key(|&n| std::cmp::Reverse(n));
    let mut rule = match object {
        Some(o) => o.rule(),
        None => "every component (no object in the mask to test against)".to_string(),
    };
    if salt_cleanup {
        rule = format!(
            "salt noise seen ({salt_specks} specks of at most {SALT_SPECK_MAX_PX} px): bumps of 1–2 thin pixels \
             removed; {rule}"
        );
    }
    let total = (width as usize * height as usize) as f64;
    let report = PreprocessReport {
        otsu_level: level,
        contours: outer_count,
        chosen_contour_mean: chosen_sum as f64 / count as f64,
        shadow_pixels: count,
        survivors: survivors_px.iter().map(|p| p.len()).collect(),
        dropped,
        fallback_largest,
        rule,
        coverage: foreground as f64 / total,
        touches_every_border,
        salt_cleanup,
        mid_gray: mid as f64 / total,
    };
    Ok(Preprocessed { mask, report, survivors: survivors_px })
}

/// Removes one- and two-pixel bumps from a binary image (0 or 255) in place: pixels in no
/// 2 × 2 square of foreground ("thin" pixels) whose 8-connected group of thin pixels has at most
/// `SALT_BUMP_MAX_PX` pixels. Longer thin runs (a shadow's sliver beside the object, a thin tip)
/// stay, and so do groups touching `keep` (the object region, in image pixels without the
/// binary image's one-pixel frame: the object's edge cuts true slivers of shadow). Returns the
/// foreground pixels left.
fn remove_bumps(binary: &mut GrayImage, keep: Option<&ObjectRegion>) -> usize {
    let (w, h) = (binary.width() as usize, binary.height() as usize);
    let raw: &mut [u8] = binary;
    // square[i]: the 2 × 2 square whose top-left pixel is i is all foreground.
    let mut square = vec![false; w * h];
    for y in 0..h.saturating_sub(1) {
        for x in 0..w.saturating_sub(1) {
            let i = y * w + x;
            square[i] = raw[i] != 0 && raw[i + 1] != 0 && raw[i + w] != 0 && raw[i + w + 1] != 0;
        }
    }
    let thin: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let held = square[i]
                || (x > 0 && square[i - 1])
                || (y > 0 && square[i - w])
                || (x > 0 && y > 0 && square[i - w - 1]);
            raw[i] != 0 && !held
        })
        .collect();
    let (labels, count) = component_labels(&thin, w);
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); count + 1];
    for (i, &label) in labels.iter().enumerate() {
        if label > 0 {
            groups[label as usize].push(i);
        }
    }
    for group in &groups[1..] {
        // Group pixels are in the padded frame: image pixel (x − 1, y − 1).
        let touches_kept = keep.is_some_and(|o| {
            let ow = o.width as usize;
            group.iter().any(|&i| {
                let (x, y) = (i % w, i / w);
                (y.saturating_sub(2)..(y + 1).min(o.height as usize))
                    .any(|iy| (x.saturating_sub(2)..(x + 1).min(ow)).any(|ix| o.pixels[iy * ow + ix]))
            })
        });
        if group.len() <= SALT_BUMP_MAX_PX && !touches_kept {
            for &i in group {
                raw[i] = 0;
            }
        }
    }
    raw.iter().filter(|&&v| v != 0).count()
}

/// 8-connected component labels of a row-major pixel set `width` wide (0 = not in the set,
/// 1..=count the components) and the component count: imageproc's labelling, on the set as an
/// image.
pub fn component_labels(pixels: &[bool], width: usize) -> (Vec<u32>, usize) {
    let height = pixels.len().checked_div(width).unwrap_or(0);
    if width == 0 || height == 0 {
        return (vec![0; pixels.len()], 0);
    }
    let image = GrayImage::from_fn(width as u32, height as u32, |x, y| {
        image::Luma([if pixels[y as usize * width + x as usize] { 255 } else { 0 }])
    });
    let labels = imageproc::region_labelling::connected_components(
        &image,
        imageproc::region_labelling::Connectivity::Eight,
        image::Luma([0u8]),
    )
    .into_raw();
    let count = labels.iter().copied().max().unwrap_or(0) as usize;
    (labels, count)
}

/// Whether the set touches the first and last row and the first and last column.
fn touches_every_border(pixels: &[bool], w: usize, h: usize) -> bool {
    let row = |y: usize| pixels[y * w..(y + 1) * w].iter().any(|&p| p);
    let col = |x: usize| (0..h).any(|y| pixels[y * w + x]);
    w > 0 && h > 0 && row(0) && row(h - 1) && col(0) && col(w - 1)
}

/// Components of the thresholded foreground smaller than this fraction of M are noise to
/// umbra's method; larger ones are kept (an object can split its own visible shadow).
pub const SIZEABLE_FRACTION: f64 = 0.05;

/// What a method kept of the preprocessed mask and what it left out (the result file's
/// `mask_preprocessing`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Selection {
    /// Pixels of each kept component, M first.
    pub kept: Vec<usize>,
    /// Pixels of each component left out, largest first.
    pub dropped: Vec<usize>,
    /// How the components were chosen, in words.
    pub rule: String,
    /// For a mask extracted from the photos (`--mask photo`): the route and what it measured
    /// (`route`, `gain`, `shift`, `umbra_ratio`, …), beside the keys above.
    #[serde(flatten)]
    pub photo: Option<photo::PhotoReport>,
}

impl Preprocessed {
    /// The thesis's method's selection: M alone.
    pub fn thesis_selection(&self) -> Selection {
        let mut dropped: Vec<usize> = self.report.survivors.iter().chain(&self.report.dropped).copied().collect();
        dropped.sort_by_key(|&n| std::cmp::Reverse(n));
        Selection {
            kept: vec![self.report.shadow_pixels],
            dropped,
            rule: format!("{}; then the brightest component (ties: the larger)", self.report.rule),
            photo: None,
        }
    }

    /// umbra's method's mask: M plus every other surviving component with at least
    /// `min_fraction` of M's pixels (an object can split its own visible shadow), and what it
    /// kept and left out.
    pub fn umbra_mask(&self, min_fraction: f64) -> (Vec<bool>, Selection) {
        let min_size = (self.mask.count() as f64 * min_fraction).ceil().max(1.0) as usize;
        let mut out = self.mask.pixels.clone();
        let mut kept = vec![self.report.shadow_pixels];
        let mut dropped = self.report.dropped.clone();
        for component in &self.survivors {
            if component.len() >= min_size {
                kept.push(component.len());
                for &i in component {
                    out[i as usize] = true;
                }
            } else {
                dropped.push(component.len());
            }
        }
        dropped.sort_by_key(|&n| std::cmp::Reverse(n));
        let rule = format!(
            "{}; then the brightest component and every other one of at least {:.0} % of its pixels",
            self.report.rule,
            min_fraction * 100.0
        );
        (out, Selection { kept, dropped, rule, photo: None })
    }
}

/// The estimator's confidence in [0, 1] per pixel (polarity-corrected gray / 255).
pub fn confidence(gray: &GrayImage, polarity: Polarity) -> Vec<f32> {
    gray.pixels()
        .map(|p| {
            let v = match polarity {
                Polarity::White => p.0[0],
                Polarity::Black => 255 - p.0[0],
            };
            v as f32 / 255.0
        })
        .collect()
}

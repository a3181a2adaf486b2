//! Mask preprocessing (thesis 4.1.2): from a shadow estimator's gray confidence image to the
//! binary shadow mask M that every score is computed against.
//!
//! The pipeline is the thesis's: Otsu's threshold, Suzuki–Abe contours, keep the outer contour
//! whose filled region is brightest on average in the gray input (the estimator's most confident
//! shadow), and M = that contour filled. Everything else (noise blobs, weaker shadows) is dropped.

mod fill;
mod load;
mod otsu;
#[cfg(test)]
mod tests;

use std::borrow::Cow;
use std::path::Path;

use image::GrayImage;
use imageproc::contours::{find_contours, BorderType};

use crate::error::{Error, Result};
use fill::FilledRegion;

pub use load::{image_size_error, load_gray, read_image, MAX_IMAGE_PIXELS};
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
}

/// Thesis 4.1.2: polarity correction → Otsu threshold → Suzuki–Abe contours → keep the outer
/// contour whose filled region has the highest mean intensity → M = that filled region.
///
/// Details that the thesis leaves open, fixed here:
/// - Foreground is `pixel > level`, as imageproc's and OpenCV's binary thresholds do. An image
///   with one gray value gets level 0, so it is all foreground unless it is all black.
/// - Only outer contours compete (a hole border encloses background, not a shadow). The filled
///   region of a contour is the contour plus everything it encloses, holes and anything inside
///   them included, as OpenCV's `drawContours` with thickness −1 paints it.
/// - Means are compared exactly (as integer fractions), and ties go to the first contour found,
///   i.e. the region whose first pixel comes first in row-major order.
///
/// `file` and `field` name the mask's source for errors: a mask with no foreground left after
/// thresholding (all black, or inverted by the wrong polarity) is an input error.
pub fn preprocess(
    gray: &GrayImage,
    polarity: Polarity,
    file: &Path,
    field: &str,
) -> Result<(ShadowMask, PreprocessReport)> {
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

    let corrected: Cow<GrayImage> = match polarity {
        Polarity::White => Cow::Borrowed(gray),
        Polarity::Black => {
            let mut inverted = gray.clone();
            inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
            Cow::Owned(inverted)
        }
    };
    let level = otsu_level(&corrected);

    // imageproc's border following never starts an outer border at x = 0 (it looks for a
    // background pixel to the left), so a region touching the left edge would come back as a
    // "hole". A one-pixel background frame avoids that and matches OpenCV, which treats the
    // outside of the image as background.
    let (Some(padded_w), Some(padded_h)) = (width.checked_add(2), height.checked_add(2)) else {
        return Err(Error::input(file, field, "the mask image is too large"));
    };
    let mut binary = GrayImage::new(padded_w, padded_h);
    for (x, y, p) in corrected.enumerate_pixels() {
        if p.0[0] > level {
            binary.put_pixel(x + 1, y + 1, image::Luma([255]));
        }
    }
    let contours = find_contours::<u32>(&binary);
    drop(binary);

    // Contour points are foreground pixels, never in the frame, so x, y ≥ 1 below.
    let mut outer_count = 0usize;
    let mut best: Option<(FilledRegion, u64, u64)> = None;
    for contour in contours.iter().filter(|c| c.border_type == BorderType::Outer) {
        outer_count += 1;
        let points: Vec<(u32, u32)> = contour.points.iter().map(|p| (p.x - 1, p.y - 1)).collect();
        let Some(region) = FilledRegion::new(&points) else {
            continue;
        };
        let (sum, count) = region.intensity(&corrected);
        // sum / count > best_sum / best_count, exactly; strict so the first contour wins ties.
        let better = match &best {
            None => true,
            Some((_, best_sum, best_count)) => sum as u128 * *best_count as u128 > *best_sum as u128 * count as u128,
        };
        if better {
            best = Some((region, sum, count));
        }
    }
    let Some((region, sum, count)) = best else {
        return Err(no_shadow(level));
    };

    let mut pixels = vec![false; width as usize * height as usize];
    for (x, y) in region.pixels() {
        pixels[y as usize * width as usize + x as usize] = true;
    }
    let mask = ShadowMask { width, height, pixels };
    let report = PreprocessReport {
        otsu_level: level,
        contours: outer_count,
        chosen_contour_mean: sum as f64 / count as f64,
        shadow_pixels: count as usize,
    };
    Ok((mask, report))
}

/// Components of the thresholded foreground smaller than this fraction of M are noise to
/// umbra's method; larger ones are kept (an object can split its own visible shadow).
pub const SIZEABLE_FRACTION: f64 = 0.05;

/// umbra's method's mask: the thesis's M plus every other 8-connected component of the Otsu
/// foreground with at least `min_fraction` of M's pixels. `gray` as loaded (polarity is
/// applied here), `level` the Otsu level preprocessing used.
pub fn with_sizeable_components(
    gray: &GrayImage,
    polarity: Polarity,
    level: u8,
    mask: &ShadowMask,
    min_fraction: f64,
) -> Vec<bool> {
    let (w, h) = (mask.width as usize, mask.height as usize);
    let fg: Vec<bool> = gray
        .pixels()
        .map(|p| match polarity {
            Polarity::White => p.0[0],
            Polarity::Black => 255 - p.0[0],
        } > level)
        .collect();
    let min_size = (mask.count() as f64 * min_fraction).ceil().max(1.0) as usize;
    let mut out = mask.pixels.clone();
    let mut seen = vec![false; w * h];
    let mut stack = Vec::new();
    let mut component = Vec::new();
    for start in 0..w * h {
        if !fg[start] || seen[start] {
            continue;
        }
        component.clear();
        seen[start] = true;
        stack.push(start);
        let mut touches_m = false;
        while let Some(i) = stack.pop() {
            component.push(i);
            touches_m |= mask.pixels[i];
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if fg[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if !touches_m && component.len() >= min_size {
            for &i in &component {
                out[i] = true;
            }
        }
    }
    out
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

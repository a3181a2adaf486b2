//! Otsu's threshold (thesis 4.1.2, reference 14).

use image::GrayImage;

/// Otsu's level of an 8-bit image: the threshold `t` that maximizes the between-class variance
/// of {v ≤ t} and {v > t}; pixels `> t` are foreground.
///
/// This is the same computation as `imageproc::contrast::otsu_level` (same candidate order, same
/// strict `>` so the lowest maximizing level wins, 0 for an image with one gray value), but with
/// 64-bit sums: imageproc accumulates `level * count` in `u32`, which overflows (a panic in debug
/// builds) once one gray value covers more than about 16.8 million pixels, and mask files are
/// user input. A test checks that both agree.
pub fn otsu_level(image: &GrayImage) -> u8 {
    let mut hist = [0u64; 256];
    for p in image.as_raw() {
        hist[*p as usize] += 1;
    }
    let total_weight: u64 = hist.iter().sum();
    let total_sum: f64 = hist.iter().enumerate().map(|(t, &h)| (t as u64 * h) as f64).sum();

    let mut background_weight = 0u64;
    let mut background_sum = 0f64;
    let mut largest_variance = 0f64;
    let mut best = 0u8;
    for (t, &count) in hist.iter().enumerate() {
        background_weight += count;
        if background_weight == 0 {
            continue;
        }
        let foreground_weight = total_weight - background_weight;
        if foreground_weight == 0 {
            break;
        }
        background_sum += (t as u64 * count) as f64;
        let background_mean = background_sum / background_weight as f64;
        let foreground_mean = (total_sum - background_sum) / foreground_weight as f64;
        let variance =
            background_weight as f64 * foreground_weight as f64 * (background_mean - foreground_mean).powi(2);
        if variance > largest_variance {
            largest_variance = variance;
            best = t as u8;
        }
    }
    best
}

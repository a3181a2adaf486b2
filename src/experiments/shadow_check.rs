//! The preprocessing check: how much of the scene's true visible shadow the kept mask holds.

use image::GrayImage;

use crate::mask::{self, Polarity, ShadowMask};
use crate::pipeline::Prepared;
use crate::scene::TruthKind;
use crate::Result;

use super::*;

/// The thresholded foreground of a gray mask, as preprocessing saw it before keeping one
/// contour (polarity-corrected value above Otsu's level).
pub fn foreground(gray: &GrayImage, black: bool, level: u8) -> Vec<bool> {
    gray.pixels().map(|p| if black { 255 - p.0[0] } else { p.0[0] } > level).collect()
}

/// Compares a true shadow (before preprocessing) with what preprocessing kept of it.
pub fn shadow_check(source: &str, shadow: &[bool], width: usize, kept: &ShadowMask) -> ShadowCheck {
    // 8-connectivity is how the contour tracing joins foreground pixels.
    let (labels, count) = mask::component_labels(shadow, width);
    let mut kept_labels = vec![false; count + 1];
    let (mut pixels, mut dropped, mut filled) = (0, 0, 0);
    for (i, (&s, &m)) in shadow.iter().zip(&kept.pixels).enumerate() {
        pixels += s as usize;
        match (s, m) {
            (true, true) => kept_labels[labels[i] as usize] = true,
            (true, false) => dropped += 1,
            (false, true) => filled += 1,
            (false, false) => {}
        }
    }
    let kept_components = kept_labels.iter().filter(|&&k| k).count();
    let mut parts = Vec::new();
    if kept_components < count {
        parts.push(format!("preprocessing keeps {kept_components} of {count} shadow components; {dropped} px dropped"));
    } else if dropped > 0 {
        parts.push(format!("preprocessing drops {dropped} px of the shadow"));
    }
    if filled > 0 {
        parts.push(format!("{filled} px of holes filled"));
    }
    ShadowCheck {
        source: source.to_string(),
        components: count,
        kept_components,
        pixels,
        dropped_pixels: dropped,
        filled_pixels: filled,
        note: if parts.is_empty() { None } else { Some(parts.join("; ")) },
    }
}

/// The check for a prepared scene: its `gt` mask when it lists one (the chosen mask's own
/// preprocessing when that is the gt), else the visible shadow of a known (gt) light. A gt
/// mask that cannot be read or preprocessed is reported in the check's note; it does not fail
/// the estimate, which may use another mask.
pub(super) fn check_truth_shadow(prepared: &Prepared) -> Option<ShadowCheck> {
    match try_check_truth_shadow(prepared) {
        Ok(check) => check,
        Err(e) => Some(ShadowCheck {
            source: "inputs.masks.gt".into(),
            components: 0,
            kept_components: 0,
            pixels: 0,
            dropped_pixels: 0,
            filled_pixels: 0,
            note: Some(format!("the gt mask cannot be checked: {e}")),
        }),
    }
}

pub(super) fn try_check_truth_shadow(prepared: &Prepared) -> Result<Option<ShadowCheck>> {
    let scene = &prepared.scene;
    let width = prepared.mask.width as usize;
    if let Some((_, path)) = scene.inputs.masks.iter().find(|(n, _)| n == "gt") {
        let field = "inputs.masks.gt";
        let gray = mask::load_gray(path, field)?;
        let black = scene.inputs.mask_black;
        let polarity = if black { Polarity::Black } else { Polarity::White };
        let (kept, report) = if *path == prepared.mask_path {
            (prepared.mask.clone(), prepared.preprocess.clone())
        } else {
            mask::preprocess(&gray, polarity, path, field)?
        };
        let shadow = foreground(&gray, black, report.otsu_level);
        return Ok(Some(shadow_check(field, &shadow, gray.width() as usize, &kept)));
    }
    match scene.truth {
        Some(t) if t.kind == TruthKind::Gt => {
            let shadow = prepared.scorer.visible_shadow(t.light);
            let gray = GrayImage::from_fn(prepared.mask.width, prepared.mask.height, |x, y| {
                image::Luma([if shadow[y as usize * width + x as usize] { 255 } else { 0 }])
            });
            let source = "visible shadow of the truth";
            match mask::preprocess(&gray, Polarity::White, &scene.path, "truth.light") {
                Ok((kept, _)) => Ok(Some(shadow_check(source, &shadow, width, &kept))),
                // The truth casts no visible shadow in the mask: nothing preprocessing could keep.
                Err(_) => Ok(Some(shadow_check(
                    source,
                    &shadow,
                    width,
                    &ShadowMask {
                        width: prepared.mask.width,
                        height: prepared.mask.height,
                        pixels: vec![false; shadow.len()],
                    },
                ))),
            }
        }
        _ => Ok(None),
    }
}

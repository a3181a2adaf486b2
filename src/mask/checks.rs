//! Plausibility checks on a mask, and the automatic polarity: is this image a shadow mask of
//! this object at all? Each failed check is a warning (docs/warnings.md), not an error: the
//! estimate still runs, and says loudly that its input cannot be trusted.

use image::GrayImage;

use super::{otsu_level, ObjectRegion, Polarity, PreprocessReport};
use crate::warning::{code, Warning};

/// The shadow class (Otsu's foreground after the polarity) covering more than this fraction of
/// the image is an inverted mask: a shadow that large leaves nothing lit to compare against.
pub const INVERTED_COVERAGE: f64 = 0.5;
/// More than this fraction of mid-gray pixels (`MID_GRAY_LOW..=MID_GRAY_HIGH`) is a photo: a
/// binary mask has none, a confidence map has them along its soft edges (the demo's
/// `mask_soft.png`: 2.5 %), a photo nearly everywhere (the demo's frame: 96 %).
pub const PHOTO_MID_GRAY: f64 = 0.5;

/// The warnings a preprocessed mask raises: `mask_inverted`, `mask_looks_like_photo`,
/// `mask_far_from_object`.
pub fn mask_warnings(report: &PreprocessReport, polarity: Polarity, mask_label: &str) -> Vec<Warning> {
    let mut out = Vec::new();
    let other = polarity.other().name();
    if report.coverage > INVERTED_COVERAGE {
        out.push(Warning::new(
            code::MASK_INVERTED,
            format!(
                "{mask_label}: the shadow class covers {:.0} % of the image (more than {:.0} %); is the mask \
                 inverted? Try --mask-polarity {other} or auto",
                report.coverage * 100.0,
                INVERTED_COVERAGE * 100.0
            ),
        ));
    } else if report.touches_every_border {
        out.push(Warning::new(
            code::MASK_INVERTED,
            format!(
                "{mask_label}: the kept shadow touches all four borders of the image; is the mask inverted? \
                 Try --mask-polarity {other} or auto"
            ),
        ));
    }
    if report.mid_gray > PHOTO_MID_GRAY {
        out.push(Warning::new(
            code::MASK_LOOKS_LIKE_PHOTO,
            format!(
                "{mask_label}: {:.0} % of its pixels are mid-gray (more than {:.0} %): this looks like a photo, \
                 not a shadow mask",
                report.mid_gray * 100.0,
                PHOTO_MID_GRAY * 100.0
            ),
        ));
    }
    if report.fallback_largest {
        out.push(Warning::new(
            code::MASK_FAR_FROM_OBJECT,
            format!(
                "{mask_label}: no component lies near the object's image or footprint; the largest ({} px) was \
                 kept anyway. Check the pose, the object's size and the mask",
                report.shadow_pixels
            ),
        ));
    }
    out
}

/// What `--mask-polarity auto` saw of one polarity.
#[derive(Debug, Clone, Copy)]
pub struct PolarityLook {
    pub polarity: Polarity,
    /// Fraction of the image in the shadow class.
    pub coverage: f64,
    /// Whether the shadow class comes within the rule's reach of the object.
    pub touches_object: bool,
}

/// `--mask-polarity auto`: the polarity whose shadow class touches the object and covers less
/// of the image (of two that both touch or both don't, the one covering less). Returns the
/// choice and both looks, white first.
pub fn choose_polarity(gray: &GrayImage, object: &ObjectRegion) -> (Polarity, [PolarityLook; 2]) {
    let look = |polarity: Polarity| {
        let corrected = polarity.corrected(gray);
        let level = otsu_level(&corrected);
        let (mut count, mut touches) = (0usize, false);
        for (i, &v) in corrected.as_raw().iter().enumerate() {
            if v > level {
                count += 1;
                touches |= object.is_near(i);
            }
        }
        let total = (gray.width() as usize * gray.height() as usize).max(1);
        // An empty class touches nothing, whatever the object.
        PolarityLook { polarity, coverage: count as f64 / total as f64, touches_object: touches && count > 0 }
    };
    let looks = [look(Polarity::White), look(Polarity::Black)];
    let [w, b] = looks;
    let pick_black = match (w.touches_object, b.touches_object) {
        (false, true) => true,
        (true, false) => false,
        _ => b.coverage < w.coverage && b.coverage > 0.0,
    };
    (if pick_black { Polarity::Black } else { Polarity::White }, looks)
}

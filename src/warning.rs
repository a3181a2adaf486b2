//! Warnings: an estimate finished, but something about its input or its answer says it may not
//! be trusted. Each has a fixed code (outside tools match on it) and a message for people. The
//! CLI prints them as `warning: CODE: message` on stderr; the result file lists them under
//! `warnings`; `--strict` turns any of them into exit status 3.

use serde::Serialize;

/// One warning: a fixed code and a sentence saying what was seen and what to do.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Warning {
    pub code: &'static str,
    pub message: String,
}

impl Warning {
    pub fn new(code: &'static str, message: impl Into<String>) -> Warning {
        Warning { code, message: message.into() }
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.code, self.message)
    }
}

/// The codes, one constant each so a typo cannot invent a new one. docs/warnings.md documents
/// each code's test and threshold.
pub mod code {
    /// The shadow class covers most of the image, or the kept shadow touches every border.
    pub const MASK_INVERTED: &str = "mask_inverted";
    /// The mask's gray values look like a photo's, not a mask's or a confidence map's.
    pub const MASK_LOOKS_LIKE_PHOTO: &str = "mask_looks_like_photo";
    /// No component of the mask lies near the object: the largest was kept anyway.
    pub const MASK_FAR_FROM_OBJECT: &str = "mask_far_from_object";
    /// The final IoU is low: the mask and the best shadow disagree.
    pub const LOW_IOU: &str = "low_iou";
    /// Most of the answer's shadow falls outside the image, so little of it was compared.
    pub const SHADOW_OUTSIDE_IMAGE: &str = "shadow_outside_image";
    /// Part of the object lies outside the image.
    pub const OBJECT_OUTSIDE_IMAGE: &str = "object_outside_image";
    /// Clicked edges and their shadows (`umbra egt --edge`) give lights further apart than
    /// their click precision allows.
    pub const EDGES_DISAGREE: &str = "edges_disagree";
    /// The camera's intrinsics come from the frame's EXIF focal length (no K, field of view or
    /// calibration in the scene): good to a few per cent, where a calibration is exact.
    pub const INTRINSICS_FROM_EXIF: &str = "intrinsics_from_exif";
    /// A marker side outside 5 mm – 2 m, or an object over 100 × the marker: most likely a unit
    /// slip (a bare number in a scene file is metres).
    pub const IMPLAUSIBLE_SIZE: &str = "implausible_size";
    /// The scene names no `[marker] family`, and a tag of another family than the chosen one's
    /// was read on the chosen tag's square: one of the two reads is a misread.
    pub const MARKER_FAMILY_AMBIGUOUS: &str = "marker_family_ambiguous";
    /// Every code, in the order docs/warnings.md lists them.
    pub const ALL: &[&str] = &[
        MASK_INVERTED,
        MASK_LOOKS_LIKE_PHOTO,
        MASK_FAR_FROM_OBJECT,
        LOW_IOU,
        SHADOW_OUTSIDE_IMAGE,
        OBJECT_OUTSIDE_IMAGE,
        EDGES_DISAGREE,
        INTRINSICS_FROM_EXIF,
        IMPLAUSIBLE_SIZE,
        MARKER_FAMILY_AMBIGUOUS,
    ];
}

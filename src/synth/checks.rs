//! The checks a scene must pass before it is written (the module's doc lists them): the
//! framing (everything in view with a margin, the marker large enough, object and shadow in the
//! crop region) and the masks (enough of the shadow visible, the ground truth unchanged by the
//! thesis's preprocessing). Each check says what failed, for the scene's rejection counts.

use std::path::Path;

use glam::DVec3;

use super::errors;
use super::marker;
use super::options::{CROP_SIZE, MARKER_SIZE};
use crate::mask::{self, Polarity};
use crate::scene::camera::Camera;
use crate::scene::Scene;

/// The crop region of `--crop256`: the largest square of the frame (side = the frame's smaller
/// side, as a center crop), moved as far toward the center of the object and its shadow (pixel
/// bounding box `bbox` = [x0, y0, x1, y1]) as the frame allows; resampled to 256 × 256 it is the
/// thesis's setting of 256 × 256 masks at reduced scale. `None` when object and shadow do not
/// fit inside it with a margin of 1.5 % of its side.
pub(super) fn crop_region(bbox: [f64; 4], w: u32, h: u32) -> Option<[f64; 4]> {
    let [x0, y0, x1, y1] = bbox;
    let side = w.min(h) as f64;
    let x = ((x0 + x1) / 2.0 - side / 2.0).round().clamp(0.0, w as f64 - side);
    let y = ((y0 + y1) / 2.0 - side / 2.0).round().clamp(0.0, h as f64 - side);
    let margin = 0.015 * side;
    let inside = x0 >= x + margin && y0 >= y + margin && x1 <= x + side - margin && y1 <= y + side - margin;
    inside.then_some([x, y, side, side])
}

/// The framing checks: `points` (the paper's corners first) in the frame with a margin, the
/// marker large enough, object and shadow fitting the crop. Returns the crop region.
pub(super) fn check_framing(cam: &Camera, points: &[DVec3]) -> std::result::Result<[f64; 4], &'static str> {
    let (w, h) = (cam.width as f64, cam.height as f64);
    let margin = 0.03 * w.min(h);
    let mut bbox = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for (i, p) in points.iter().enumerate() {
        let q = cam.project(*p).ok_or("out of the frame")?;
        if q.x < margin || q.y < margin || q.x > w - margin || q.y > h - margin {
            return Err("out of the frame");
        }
        if i >= 4 {
            bbox = [bbox[0].min(q.x), bbox[1].min(q.y), bbox[2].max(q.x), bbox[3].max(q.y)];
        }
    }
    let corners = marker::corners(MARKER_SIZE).map(|c| cam.project(c));
    let mut shortest = f64::INFINITY;
    for i in 0..4 {
        let (Some(a), Some(b)) = (corners[i], corners[(i + 1) % 4]) else { return Err("out of the frame") };
        shortest = shortest.min(a.distance(b));
    }
    if shortest < 0.06 * w.min(h) {
        return Err("marker too small");
    }
    crop_region(bbox, cam.width, cam.height).ok_or("too large for the crop")
}

/// The mask checks on the scene as read back: enough of the shadow visible and large enough,
/// and preprocessing leaves the ground truth unchanged in the full frame and in the crop.
/// Returns the visible fraction of the cast shadow, or what failed.
pub(super) fn check_masks(scene: &Scene, region: [f64; 4]) -> std::result::Result<f64, &'static str> {
    let cam = scene.camera;
    let light = scene.truth.map(|t| t.light).ok_or("no truth")?;
    let (w, h) = (cam.width as f64, cam.height as f64);
    let mut visible_fraction = 0.0;
    for (camera, full) in [(cam, true), (cam.cropped(region, (CROP_SIZE, CROP_SIZE)), false)] {
        let n = (camera.width * camera.height) as usize;
        let scorer = crate::shadow::CpuScorer::new(&camera, &scene.mesh, &vec![false; n]);
        let visible = scorer.visible_shadow(light);
        let count = visible.iter().filter(|&&v| v).count();
        if full {
            // The object's plan (its outline seen from straight above) hides its shadow from
            // every camera; what matters is how much of the rest the object hides.
            let cast = scorer.cast_shadow(light);
            let plan = scorer.cast_shadow(DVec3::Z);
            let outside = |m: &[bool]| m.iter().zip(&plan).filter(|(a, p)| **a && !**p).count();
            visible_fraction = outside(&visible) as f64 / outside(&cast).max(1) as f64;
            if visible_fraction < 0.5 {
                return Err("shadow mostly hidden");
            }
            if (count as f64) < (0.002 * w * h).max(150.0) {
                return Err("shadow too small");
            }
        } else if count < 100 {
            return Err("shadow too small in the crop");
        }
        let gray = errors::binary_image(&visible, camera.width, camera.height);
        match mask::preprocess(&gray, Polarity::White, Path::new("gt"), "gt") {
            Ok((m, _)) if m.pixels == visible => {}
            _ => return Err("preprocessing changes the gt mask"),
        }
    }
    Ok(visible_fraction)
}

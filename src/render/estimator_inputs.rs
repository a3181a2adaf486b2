//! The shadow estimator's inputs (thesis 4.1.1): the frame with the virtual object rendered in
//! with the solved pose (the composite), the object's mask, optionally their 256 × 256 crop
//! (what ARShadowGAN takes) with the matching `mask_region`, and a scene file that points at
//! the estimator's output, so `umbra estimate` runs on it without hand work.
//!
//! The object is ray cast per sub-pixel (2 × 2) through the scene's camera; where the scene
//! declares lens distortion, each sub-pixel is undistorted first, so the object lands where the
//! lens puts it in the photo. Shading is a headlight (ambient 0.35 + 0.65 |n · ray|) on a light
//! gray: the estimator needs the object's silhouette and some shading, not a light.

use std::path::Path;

use glam::{DVec2, DVec3};
use image::{GrayImage, RgbImage};
use rayon::prelude::*;

use crate::scene::mesh::Mesh;
use crate::scene::Scene;
use crate::{Error, Result};

/// Side of the estimator's crop.
pub const CROP: u32 = 256;
/// The file the estimator is expected to write its shadow mask to (in the output folder).
pub const SHADOW_MASK_FILE: &str = "shadow_mask.png";

/// What `umbra prepare` writes.
pub struct PreparedInputs {
    pub composite: RgbImage,
    /// White where the object covers a pixel center.
    pub object_mask: GrayImage,
    /// The 256 × 256 crop: composite, object mask and the frame rectangle [x, y, w, h].
    pub crop: Option<(RgbImage, GrayImage, [f64; 4])>,
    /// The scene file for the estimator's output.
    pub scene_toml: String,
}

/// Nearest triangle hit: the shade of the object there.
fn shade(mesh: &Mesh, origin: DVec3, dir: DVec3) -> Option<f64> {
    let mut best: Option<(f64, usize)> = None;
    for t in 0..mesh.triangles.len() {
        if let Some(d) = crate::render::hit_triangle(origin, dir, mesh.triangle(t)) {
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, t));
            }
        }
    }
    best.map(|(_, t)| {
        let [a, b, c] = mesh.triangle(t);
        let n = (b - a).cross(c - a).normalize_or_zero();
        0.35 + 0.65 * n.dot(dir).abs()
    })
}

/// Renders the composite and the object mask over `frame` (the scene's frame, full size).
pub fn composite(scene: &Scene, frame: &RgbImage) -> (RgbImage, GrayImage) {
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let k_inv = cam.k.inverse();
    let r_t = cam.r.transpose();
    let origin = cam.center();
    let ray = |px: DVec2| -> DVec3 {
        let p = match &scene.distortion {
            Some(d) => d.undistort_pixel(&cam.k, px),
            None => px,
        };
        (r_t * (k_inv * DVec3::new(p.x, p.y, 1.0))).normalize()
    };
    let (lo, hi) = scene.mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    // Pixels the object can cover: its bounding box's corners projected (with a margin for
    // distortion), so the rest of the frame is copied without casting rays.
    let corners: Vec<DVec2> = (0..8)
        .filter_map(|i| {
            let p = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            cam.project(p).map(|q| match &scene.distortion {
                Some(d) => d.distort_pixel(&cam.k, q),
                None => q,
            })
        })
        .collect();
    let margin = 4.0 + 0.05 * f64::from(w.max(h)) * f64::from(u8::from(scene.distortion.is_some()));
    let (bx0, by0, bx1, by1) = if corners.len() == 8 {
        let min = corners.iter().fold(DVec2::splat(f64::INFINITY), |m, c| m.min(*c)) - margin;
        let max = corners.iter().fold(DVec2::splat(f64::NEG_INFINITY), |m, c| m.max(*c)) + margin;
        (min.x.max(0.0), min.y.max(0.0), max.x.min(f64::from(w)), max.y.min(f64::from(h)))
    } else {
        (0.0, 0.0, f64::from(w), f64::from(h)) // part of the object behind the camera: cast all
    };
    let rows: Vec<(Vec<[u8; 3]>, Vec<u8>)> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut colors = Vec::with_capacity(w as usize);
            let mut mask = Vec::with_capacity(w as usize);
            for x in 0..w {
                let base = frame.get_pixel(x, y).0;
                let (fx, fy) = (f64::from(x), f64::from(y));
                if fx + 1.0 < bx0 || fx > bx1 || fy + 1.0 < by0 || fy > by1 {
                    colors.push(base);
                    mask.push(0);
                    continue;
                }
                let mut sum = [0.0; 3];
                for (ox, oy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    let c = match shade(&scene.mesh, origin, ray(DVec2::new(fx + ox, fy + oy))) {
                        Some(s) => [0.82 * s * 255.0; 3],
                        None => base.map(f64::from),
                    };
                    (0..3).for_each(|i| sum[i] += c[i] / 4.0);
                }
                colors.push(sum.map(|v| v.round().clamp(0.0, 255.0) as u8));
                let center = shade(&scene.mesh, origin, ray(DVec2::new(fx + 0.5, fy + 0.5)));
                mask.push(if center.is_some() { 255 } else { 0 });
            }
            (colors, mask)
        })
        .collect();
    let mut composite = RgbImage::new(w, h);
    let mut object = GrayImage::new(w, h);
    for (y, (colors, mask)) in rows.into_iter().enumerate() {
        for x in 0..w as usize {
            composite.put_pixel(x as u32, y as u32, image::Rgb(colors[x]));
            object.put_pixel(x as u32, y as u32, image::Luma([mask[x]]));
        }
    }
    (composite, object)
}

/// The square frame rectangle the estimator's crop covers: centered on the object's image,
/// 2.5 × its larger side or 1.5 × the marker paper's (the shadow falls around the object on
/// the plane, direction unknown), at least 256 pixels when the frame allows, inside the frame.
pub fn crop_region(scene: &Scene, object_mask: &GrayImage) -> [f64; 4] {
    let (w, h) = object_mask.dimensions();
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0u32, 0u32);
    for (x, y, p) in object_mask.enumerate_pixels() {
        if p.0[0] > 0 {
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
        }
    }
    let paper = scene.marker.size * (0.5 + 2.0 / 8.0);
    let marker_px: Vec<DVec2> = [(-paper, -paper), (paper, -paper), (paper, paper), (-paper, paper)]
        .iter()
        .filter_map(|&(x, y)| scene.camera.project(DVec3::new(x, y, 0.0)))
        .collect();
    let marker_side = if marker_px.len() == 4 {
        let min = marker_px.iter().fold(DVec2::splat(f64::INFINITY), |m, c| m.min(*c));
        let max = marker_px.iter().fold(DVec2::splat(f64::NEG_INFINITY), |m, c| m.max(*c));
        (max - min).max_element()
    } else {
        0.0
    };
    let (center, object_side) = if x1 > x0 {
        (DVec2::new(f64::from(x0 + x1) / 2.0, f64::from(y0 + y1) / 2.0), f64::from((x1 - x0).max(y1 - y0)))
    } else {
        (scene.camera.project(DVec3::ZERO).unwrap_or(DVec2::new(f64::from(w) / 2.0, f64::from(h) / 2.0)), 0.0)
    };
    let frame_side = f64::from(w.min(h));
    let side = (2.5 * object_side).max(1.5 * marker_side).max(f64::from(CROP)).min(frame_side).round();
    let x = (center.x - side / 2.0).round().clamp(0.0, f64::from(w) - side);
    let y = (center.y - side / 2.0).round().clamp(0.0, f64::from(h) - side);
    [x, y, side, side]
}

/// The crop `region` of `img` resampled to 256 × 256 (bilinear at the crop's pixel centers).
pub fn crop_rgb(img: &RgbImage, region: [f64; 4]) -> RgbImage {
    let [x0, y0, rw, rh] = region;
    let (w, h) = img.dimensions();
    RgbImage::from_fn(CROP, CROP, |i, j| {
        let p = DVec2::new(
            x0 + (f64::from(i) + 0.5) * rw / f64::from(CROP),
            y0 + (f64::from(j) + 0.5) * rh / f64::from(CROP),
        );
        let (fx, fy) = ((p.x - 0.5).clamp(0.0, f64::from(w - 1)), (p.y - 0.5).clamp(0.0, f64::from(h - 1)));
        let (ix, iy) = ((fx.floor() as u32).min(w.saturating_sub(2)), (fy.floor() as u32).min(h.saturating_sub(2)));
        let (ax, ay) = (fx - f64::from(ix), fy - f64::from(iy));
        let at = |x: u32, y: u32, c: usize| f64::from(img.get_pixel(x.min(w - 1), y.min(h - 1)).0[c]);
        image::Rgb([0, 1, 2].map(|c| {
            let v = at(ix, iy, c) * (1.0 - ax) * (1.0 - ay)
                + at(ix + 1, iy, c) * ax * (1.0 - ay)
                + at(ix, iy + 1, c) * (1.0 - ax) * ay
                + at(ix + 1, iy + 1, c) * ax * ay;
            v.round().clamp(0.0, 255.0) as u8
        }))
    })
}

/// The crop `region` of a mask resampled to 256 × 256 (nearest pixel to each crop pixel center).
pub fn crop_gray(img: &GrayImage, region: [f64; 4]) -> GrayImage {
    let [x0, y0, rw, rh] = region;
    let (w, h) = img.dimensions();
    GrayImage::from_fn(CROP, CROP, |i, j| {
        let x = (x0 + (f64::from(i) + 0.5) * rw / f64::from(CROP)).floor().clamp(0.0, f64::from(w - 1)) as u32;
        let y = (y0 + (f64::from(j) + 0.5) * rh / f64::from(CROP)).floor().clamp(0.0, f64::from(h - 1)) as u32;
        *img.get_pixel(x, y)
    })
}

/// Renders the estimator's inputs for `scene` (whose file text is `text`) and the scene file for
/// its output, to be written into `out_dir`: the original scene with its paths rewritten
/// relative to `out_dir`, `inputs.mask` = [`SHADOW_MASK_FILE`] there and, with `crop`, the
/// crop's `mask_region`. The pose stays as the original gives it: R and t where it has them,
/// else its marker, so a detected pose is detected again (and keeps its σ in the bound) rather
/// than frozen into R and t.
pub fn prepare_inputs(scene: &Scene, text: &str, crop: bool, out_dir: &Path) -> Result<PreparedInputs> {
    let frame_path = scene.inputs.frame.as_ref().ok_or_else(|| {
        Error::input(&scene.path, "inputs.frame", "missing: the camera frame to render the object into")
    })?;
    let frame = crate::base::images::read_image(frame_path, "inputs.frame")?.to_rgb8();
    if frame.dimensions() != (scene.camera.width, scene.camera.height) {
        return Err(Error::input(
            &scene.path,
            "inputs.frame",
            format!(
                "the frame is {} × {} pixels but camera.image_size is {} × {}",
                frame.width(),
                frame.height(),
                scene.camera.width,
                scene.camera.height
            ),
        ));
    }
    let (composite_img, object_mask) = composite(scene, &frame);
    let crop = crop.then(|| {
        let region = crop_region(scene, &object_mask);
        (crop_rgb(&composite_img, region), crop_gray(&object_mask, region), region)
    });

    // The scene file for the estimator's output.
    let mut table: toml::Table = toml::from_str(text)
        .map_err(|e| Error::input(&scene.path, "scene", format!("cannot re-read the scene file: {e}")))?;
    let vec_value = |v: &[f64]| toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect());
    let section = |table: &mut toml::Table, name: &str| -> Result<toml::Table> {
        match table.remove(name) {
            Some(toml::Value::Table(t)) => Ok(t),
            None => Ok(toml::Table::new()),
            Some(_) => Err(Error::input(&scene.path, name, "must be a table")),
        }
    };
    let path_value = |p: &Path| toml::Value::String(crate::scene::edit::relative_to(p, out_dir));
    let mut camera = section(&mut table, "camera")?;
    camera.insert(
        "image_size".into(),
        toml::Value::Array(vec![
            toml::Value::Integer(i64::from(scene.camera.width)),
            toml::Value::Integer(i64::from(scene.camera.height)),
        ]),
    );
    if let Some(toml::Value::String(c)) = camera.get("calibration").cloned() {
        camera.insert("calibration".into(), path_value(&scene.dir.join(c)));
    }
    table.insert("camera".into(), toml::Value::Table(camera));
    // A pattern file's path starts from the scene's folder too.
    let mut marker = section(&mut table, "marker")?;
    if let Some(toml::Value::String(p)) = marker.get("pattern").cloned() {
        if p.ends_with(".patt") {
            marker.insert("pattern".into(), path_value(&scene.dir.join(p)));
        }
    }
    table.insert("marker".into(), toml::Value::Table(marker));
    let mut object = section(&mut table, "object")?;
    if let Some(toml::Value::String(p)) = object.get("path").cloned() {
        object.insert("path".into(), path_value(&scene.dir.join(p)));
    }
    table.insert("object".into(), toml::Value::Table(object));
    let mut inputs = section(&mut table, "inputs")?;
    inputs.insert("mask".into(), toml::Value::String(SHADOW_MASK_FILE.into()));
    match &crop {
        Some((_, _, region)) => inputs.insert("mask_region".into(), vec_value(region)),
        None => inputs.remove("mask_region"),
    };
    inputs.remove("masks");
    // The photo variants' paths are relative to the original scene's folder, and the prepared
    // scene's mask is the estimator's, not one from photos.
    inputs.remove("photos");
    inputs.insert("frame".into(), path_value(frame_path));
    if let Some(p) = &scene.inputs.frame_with_object {
        inputs.insert("frame_with_object".into(), path_value(p));
    }
    table.insert("inputs".into(), toml::Value::Table(inputs));
    let body = toml::to_string(&table)
        .map_err(|e| Error::input(&scene.path, "scene", format!("cannot write the scene file: {e}")))?;
    let source = match &scene.pose {
        Some(p) => format!(
            "# Pose: solved from the marker when this scene loads, as for the original: {} ({}), \
             reprojection error {:.3} px.\n",
            match p.source {
                crate::scene::pose_report::PoseSource::Corners => "from [marker] corners".to_string(),
                crate::scene::pose_report::PoseSource::Detected => format!(
                    "detected {} id {}",
                    p.family.as_deref().unwrap_or("?"),
                    p.id.map_or("?".to_string(), |i| i.to_string())
                ),
            },
            p.chosen_by,
            p.reprojection_error_px
        ),
        None => "# Pose: R and t as the original scene file gives them.\n".to_string(),
    };
    let header = format!(
        "# Written by `umbra prepare` from {}.\n{source}# Give the shadow estimator {} and {}; save its shadow mask as {SHADOW_MASK_FILE}\n\
         # next to this file, then run `umbra estimate` on it.\n\n",
        crate::scene::edit::relative_to(&scene.path, out_dir),
        if crop.is_some() { "composite_256.png" } else { "composite.png" },
        if crop.is_some() { "object_mask_256.png" } else { "object_mask.png" },
    );
    Ok(PreparedInputs { composite: composite_img, object_mask, crop, scene_toml: header + &body })
}

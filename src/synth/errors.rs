//! Error models: estimated shadow masks that imitate a shadow estimator's failures (thesis
//! figures 9, 13, 15 and 16), made from a scene's true light so their error is known.
//!
//! Every model is defined on the marker plane, where the shadow lies, and then seen through the
//! mask's camera, so a disk is a disk on the ground and an ellipse in the image, as an
//! estimator's error would be. The steps, for one mask:
//!
//! 1. **Geometry** ([`ErrorModel::Rotated`], [`ErrorModel::Scaled`]): the true cast shadow (the
//!    object's shadow on the plane, before the object hides part of it) is moved by a plane
//!    transform T about the object's base center c. A pixel is shadow when its back-projected
//!    plane point q has T⁻¹(q) in the true cast shadow. Both transforms are exact as shadows
//!    of a transformed object: rotating the shadow by δ about c is the shadow of the object
//!    turned by δ about the vertical through c under the light turned by δ in azimuth; scaling
//!    the shadow by s along the shadow direction d from c is the shadow of the object scaled by
//!    s along d and in height (both from c). So the scorer's own rasterizer (pixel centers,
//!    top-left rule) draws them, and at δ = 0 or s = 1 they equal the ground truth bit for bit.
//! 2. **Shape** ([`ErrorModel::Blobs`]): disks on the plane centered on the visible outline of
//!    the cast shadow are added to it.
//! 3. **Hiding**: the pixels of the object's own image are taken out (the visible shadow of
//!    docs/conventions.md), as the estimator would not mark shadow on the object.
//! 4. **Shape** ([`ErrorModel::Holes`], [`ErrorModel::Missing`]): parts of the visible shadow are
//!    taken out.
//! 5. **Gray levels** ([`ErrorModel::Soft`]): the binary mask is blurred to gray edges, dimmed and
//!    sprinkled with noise, as an estimator's confidence map; every other model is written
//!    binary (0 and 255).
//!
//! Area fractions are fractions of the ground-truth mask's shadow pixels (|gt| in the mask's
//! own pixels), the figure a person sees in the mask. Each model has a severity t in [0, 1]
//! mapped to its amounts by [`ErrorKind::models`] (documented there); random choices (which
//! way a rotation turns, where blobs and holes go) come from the RNG handed in, so a mask is a
//! pure function of the scene, the model and the seed.

use glam::{DMat3, DVec2, DVec3};
use image::GrayImage;
use serde::Serialize;

use crate::base::SplitMix64;
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;
use crate::shadow::CpuScorer;

/// The families of error model, as `--models` names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ErrorKind {
    Rotated,
    Scaled,
    Soft,
    Blobs,
    Holes,
    Missing,
    /// Several faults at once, as a shadow network's mask has them (opt-in: not in `ALL`).
    Network,
    /// The outline moved out or in by whole pixels, as a soft shadow thresholded at another
    /// level or another renderer's rasterization (opt-in: not in `ALL`).
    Dilated,
}

impl ErrorKind {
    pub const ALL: [ErrorKind; 6] = [
        ErrorKind::Rotated,
        ErrorKind::Scaled,
        ErrorKind::Soft,
        ErrorKind::Blobs,
        ErrorKind::Holes,
        ErrorKind::Missing,
    ];

    /// The families only `--models` asks for: not in `ALL`, so default sets stay as they were.
    pub const OPT_IN: [ErrorKind; 2] = [ErrorKind::Network, ErrorKind::Dilated];

    pub fn name(self) -> &'static str {
        match self {
            ErrorKind::Network => "network",
            ErrorKind::Dilated => "dilated",
            ErrorKind::Rotated => "rotated",
            ErrorKind::Scaled => "scaled",
            ErrorKind::Soft => "soft",
            ErrorKind::Blobs => "blobs",
            ErrorKind::Holes => "holes",
            ErrorKind::Missing => "missing",
        }
    }

    pub fn parse(name: &str) -> Option<ErrorKind> {
        ErrorKind::ALL.into_iter().chain(ErrorKind::OPT_IN).find(|k| k.name() == name)
    }

    /// The models of this family at severity `t` (clamped to [0, 1]):
    ///
    /// - rotated: δ = 30° · t, turning counter-clockwise seen from above when `clockwise` is
    ///   false (the scene draws the sense);
    /// - scaled: two models, longer s = 1 + 0.5 · t and shorter s = 1 − 0.4 · t (figure 16's
    ///   failure), so t = 1 gives 1.5 and 0.6;
    /// - soft: blur σ = 6 px · t, peak 255 · (1 − 0.25 · t), noise ±25.5 · t gray levels;
    /// - blobs: 40 % · t of |gt| added in 2 + round(2t) disks;
    /// - holes: 20 % · t of |gt| taken out in 1 + round(2t) disks;
    /// - missing: 40 % · t of |gt| cut off at the far end;
    /// - network: all at once, twice: turned 20° · t, then stretched by 1 + 0.3 t or shrunk by
    ///   1 − 0.25 t, with 30 % · t of |gt| added in 2 blobs and 25 % · t cut off the far end;
    /// - dilated: the visible shadow dilated by 3 t px and eroded by 2 t px (two masks).
    pub fn models(self, t: f64, clockwise: bool) -> Vec<ErrorModel> {
        let t = t.clamp(0.0, 1.0);
        match self {
            ErrorKind::Rotated => {
                vec![ErrorModel::Rotated { delta_deg: if clockwise { -30.0 * t } else { 30.0 * t } }]
            }
            ErrorKind::Scaled => {
                vec![ErrorModel::Scaled { factor: 1.0 + 0.5 * t }, ErrorModel::Scaled { factor: 1.0 - 0.4 * t }]
            }
            ErrorKind::Soft => vec![ErrorModel::Soft { sigma_px: 6.0 * t, peak: 1.0 - 0.25 * t, noise: 0.1 * t }],
            ErrorKind::Blobs => {
                vec![ErrorModel::Blobs { area_fraction: 0.4 * t, count: 2 + (2.0 * t).round() as u32 }]
            }
            ErrorKind::Holes => {
                vec![ErrorModel::Holes { area_fraction: 0.2 * t, count: 1 + (2.0 * t).round() as u32 }]
            }
            ErrorKind::Missing => vec![ErrorModel::Missing { fraction: 0.4 * t }],
            ErrorKind::Dilated => vec![ErrorModel::Dilated { px: 3.0 * t }, ErrorModel::Dilated { px: -2.0 * t }],
            ErrorKind::Network => {
                let delta = if clockwise { -20.0 * t } else { 20.0 * t };
                [1.0 + 0.3 * t, 1.0 - 0.25 * t]
                    .into_iter()
                    .map(|factor| ErrorModel::Network {
                        delta_deg: delta,
                        factor,
                        blob_fraction: 0.3 * t,
                        missing_fraction: 0.25 * t,
                    })
                    .collect()
            }
        }
    }
}

/// One estimated-mask model with its amounts.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "model", rename_all = "lowercase")]
pub enum ErrorModel {
    /// The ground truth: the visible shadow of the true light.
    Exact,
    /// The cast shadow turned by `delta_deg` about the object's base center, counter-clockwise
    /// seen from above for positive angles (thesis figure 15: a shadow of the right shape and
    /// length pointing the wrong way). The shadow's principal axis on the plane turns by δ.
    Rotated { delta_deg: f64 },
    /// The cast shadow stretched by `factor` s along the shadow direction d = −(light.x,
    /// light.y)/|…| from the base center, its width across d unchanged (thesis figure 16: a
    /// shadow of the right direction and the wrong length). Its extent from the base center
    /// along d is multiplied by s. It is the true light's shadow of the object stretched by s
    /// along d and in height; the part under the object stretches too, so in general it is no
    /// light's shadow of the true object.
    Scaled { factor: f64 },
    /// Gray edges: the binary visible shadow times 255 · `peak`, blurred by a Gaussian of
    /// `sigma_px` mask pixels, plus uniform noise of ±255 · `noise` gray levels everywhere
    /// (an estimator's confidence map; the thesis's preprocessing thresholds it back).
    Soft { sigma_px: f64, peak: f64, noise: f64 },
    /// Concave extensions (thesis figure 13c, scene r09 of figure 9): `count` equal disks on
    /// the plane, centered on points of the shadow's visible outline spread by best-candidate
    /// sampling, are added to the cast shadow; their radius is chosen so that they add
    /// `area_fraction` · |gt| pixels. Where a disk meets the shadow's outline the mask turns
    /// concave.
    Blobs { area_fraction: f64, count: u32 },
    /// Holes: up to `count` disjoint disks strictly inside the visible shadow (never touching
    /// its outline, so the outer boundary is unchanged) are taken out, `area_fraction` · |gt|
    /// pixels in all when the shadow is wide enough (less, never more, when it is thin). The
    /// thesis's preprocessing fills holes, so these test that it does.
    Holes { area_fraction: f64, count: u32 },
    /// Missing part: the `fraction` · |gt| visible shadow pixels farthest from the base center
    /// along the shadow direction d are cut off, a straight cut across d on the plane (an
    /// estimator that loses the faint far end of a long shadow).
    Missing { fraction: f64 },
    /// A shadow network's kind of mask: the cast shadow turned by `delta_deg` and scaled by
    /// `factor` (as `Rotated` and `Scaled`, one after the other), `blob_fraction` · |gt| added
    /// in two blobs, and `missing_fraction` · |gt| cut off the far end.
    Network { delta_deg: f64, factor: f64, blob_fraction: f64, missing_fraction: f64 },
    /// The visible shadow dilated by `px` mask pixels (eroded for negative values): every
    /// pixel whose center lies within |px| of a shadow pixel's center is added (or every pixel
    /// that close to a non-shadow pixel is taken out); the object's image stays hidden.
    Dilated { px: f64 },
}

impl ErrorModel {
    /// The mask's name in `[inputs.masks]`: `gt`, `rotated_15deg`, `scaled_1.25`, `soft_3px`,
    /// `blobs_20pct`, `holes_10pct`, `missing_20pct`. Rotations are named by their size; the
    /// sense is in the scene's comments and set.json.
    pub fn name(&self) -> String {
        match self {
            ErrorModel::Exact => "gt".to_string(),
            ErrorModel::Rotated { delta_deg } => format!("rotated_{}deg", amount(delta_deg.abs())),
            ErrorModel::Scaled { factor } => format!("scaled_{}", amount(*factor)),
            ErrorModel::Soft { sigma_px, .. } => format!("soft_{}px", amount(*sigma_px)),
            ErrorModel::Blobs { area_fraction, .. } => format!("blobs_{}pct", amount(area_fraction * 100.0)),
            ErrorModel::Holes { area_fraction, .. } => format!("holes_{}pct", amount(area_fraction * 100.0)),
            ErrorModel::Missing { fraction } => format!("missing_{}pct", amount(fraction * 100.0)),
            ErrorModel::Network { delta_deg, factor, .. } => {
                format!("network_{}deg_{}", amount(delta_deg.abs()), amount(*factor))
            }
            ErrorModel::Dilated { px } if *px < 0.0 => format!("eroded_{}px", amount(-px)),
            ErrorModel::Dilated { px } => format!("dilated_{}px", amount(*px)),
        }
    }
}

/// A number for a name: at most two decimals, trailing zeros dropped (15, 1.25, 0.6, 7.5).
fn amount(v: f64) -> String {
    let s = format!("{:.2}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// What a mask is made of: the mask's camera (in the mask's pixels, see `Camera::cropped`),
/// the placed object, the true light and the object's base center on the plane.
#[derive(Debug, Clone, Copy)]
pub struct MaskSetting<'a> {
    pub camera: &'a Camera,
    pub mesh: &'a Mesh,
    pub light: DVec3,
    pub base_center: DVec2,
}

/// A rendered estimated mask and what went into it.
#[derive(Debug, Clone)]
pub struct EstimatedMask {
    /// The mask as written (binary 0/255, or gray for `Soft`).
    pub image: GrayImage,
    /// The estimated shadow on the plane as the camera sees it, before the object hides part
    /// of it (after step 2 of the module's steps), row-major.
    pub cast: Vec<bool>,
    /// The binary mask before gray levels (after step 4), row-major.
    pub visible: Vec<bool>,
    pub stats: MaskStats,
}

/// Figures of one mask, for set.json and tests.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MaskStats {
    /// Shadow pixels of the binary mask (`visible`).
    pub pixels: usize,
    /// Shadow pixels of the ground truth.
    pub gt_pixels: usize,
    /// IoU of the binary mask with the ground truth.
    pub iou_with_gt: f64,
    /// Pixels added (blobs) or taken out (holes, missing), as a fraction of |gt|.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_fraction: Option<f64>,
    /// Disk radius on the plane (blobs) or radii (holes), scene units.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub radii: Vec<f64>,
    /// Disk centers on the plane (blobs, holes).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub centers: Vec<[f64; 2]>,
}

/// Pixel centers of the mask's camera seen on the plane.
struct PlaneView {
    width: usize,
    height: usize,
    /// Per pixel, its center's plane point; `None` where the ray misses the plane.
    points: Vec<Option<DVec2>>,
    /// Per pixel, the smallest plane length of a one-pixel step (for distances in pixels).
    min_step: Vec<f64>,
    /// Per pixel, its area on the plane.
    area: Vec<f64>,
}

impl PlaneView {
    fn new(camera: &Camera) -> PlaneView {
        let (width, height) = (camera.width as usize, camera.height as usize);
        let k_inv = camera.k.inverse();
        let r_t: DMat3 = camera.r.transpose();
        let origin = camera.center();
        let at = |u: f64, v: f64| -> Option<DVec2> {
            let ray = r_t * (k_inv * DVec3::new(u, v, 1.0));
            if ray.z.abs() < 1e-300 {
                return None;
            }
            let lambda = -origin.z / ray.z;
            (lambda > 0.0).then(|| {
                let p = origin + ray * lambda;
                DVec2::new(p.x, p.y)
            })
        };
        let mut points = Vec::with_capacity(width * height);
        let mut min_step = Vec::with_capacity(width * height);
        let mut area = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let (u, v) = (x as f64 + 0.5, y as f64 + 0.5);
                let p = at(u, v);
                let (step, size) = match (p, at(u + 1.0, v), at(u, v + 1.0)) {
                    (Some(p), Some(px), Some(py)) => {
                        // Smallest singular value and determinant of the 2 × 2 Jacobian
                        // [px − p, py − p].
                        let (a, b) = (px - p, py - p);
                        let (e, f, g) = (a.length_squared(), a.dot(b), b.length_squared());
                        let mean = (e + g) / 2.0;
                        let spread = (((e - g) / 2.0).powi(2) + f * f).sqrt();
                        ((mean - spread).max(0.0).sqrt(), (a.x * b.y - a.y * b.x).abs())
                    }
                    _ => (0.0, 0.0),
                };
                points.push(p);
                min_step.push(step);
                area.push(size);
            }
        }
        PlaneView { width, height, points, min_step, area }
    }
}

/// The object's own image in the mask's camera (where its shadow is hidden).
pub fn object_image(camera: &Camera, mesh: &Mesh) -> Vec<bool> {
    let n = (camera.width * camera.height) as usize;
    CpuScorer::new(camera, mesh, &vec![false; n]).object_image().to_vec()
}

/// The cast shadow (not hidden by the object) of `mesh` under `light` in `camera`'s pixels.
fn cast_shadow(camera: &Camera, mesh: &Mesh, light: DVec3) -> Vec<bool> {
    let n = (camera.width * camera.height) as usize;
    CpuScorer::new(camera, mesh, &vec![false; n]).cast_shadow(light)
}

/// The shadow direction on the plane: from the base center away from the light.
pub fn shadow_direction(light: DVec3) -> DVec2 {
    let d = -DVec2::new(light.x, light.y);
    if d.length() > 1e-12 {
        d.normalize()
    } else {
        DVec2::X
    }
}

/// Mesh and light whose cast shadow is the true one moved by the model's plane transform (the
/// identity for models that are not geometric).
pub fn transformed_object(setting: &MaskSetting, model: &ErrorModel) -> (Mesh, DVec3) {
    let c = setting.base_center.extend(0.0);
    let mut mesh = setting.mesh.clone();
    match *model {
        ErrorModel::Rotated { delta_deg } => {
            let turn = DMat3::from_rotation_z(delta_deg.to_radians());
            for v in &mut mesh.vertices {
                *v = c + turn * (*v - c);
            }
            (mesh, turn * setting.light)
        }
        ErrorModel::Scaled { factor } => {
            let d = shadow_direction(setting.light).extend(0.0);
            for v in &mut mesh.vertices {
                let r = *v - c;
                let along = r.dot(d);
                let across = DVec3::new(r.x, r.y, 0.0) - d * along;
                *v = c + across + d * (along * factor) + DVec3::Z * (r.z * factor);
            }
            (mesh, setting.light)
        }
        ErrorModel::Network { delta_deg, factor, .. } => {
            let (turned, light) = transformed_object(setting, &ErrorModel::Rotated { delta_deg });
            let turned_setting = MaskSetting { mesh: &turned, light, ..*setting };
            transformed_object(&turned_setting, &ErrorModel::Scaled { factor })
        }
        _ => (mesh, setting.light),
    }
}

/// Renders the estimated mask of `model` for `setting`. `gt` is the ground-truth visible shadow
/// in the same pixels (for area fractions and statistics) and `hidden` the object's own image.
pub fn estimated_mask(
    setting: &MaskSetting,
    model: &ErrorModel,
    gt: &[bool],
    hidden: &[bool],
    rng: &mut SplitMix64,
) -> EstimatedMask {
    let (w, h) = (setting.camera.width, setting.camera.height);
    let n = w as usize * h as usize;
    let gt_pixels = gt.iter().filter(|&&g| g).count();
    let mut stats = MaskStats { gt_pixels, ..MaskStats::default() };

    // 1. Geometry.
    let (mesh, light) = transformed_object(setting, model);
    let mut cast = cast_shadow(setting.camera, &mesh, light);

    // 2. Blobs, 3. hiding, 4. holes and missing parts.
    let needs_plane = matches!(
        model,
        ErrorModel::Blobs { .. } | ErrorModel::Holes { .. } | ErrorModel::Missing { .. } | ErrorModel::Network { .. }
    );
    let view = needs_plane.then(|| PlaneView::new(setting.camera));
    match (model, &view) {
        (ErrorModel::Blobs { area_fraction, count }, Some(view)) => {
            add_blobs(view, &mut cast, hidden, *area_fraction * gt_pixels as f64, *count, rng, &mut stats);
        }
        (ErrorModel::Network { blob_fraction, .. }, Some(view)) if *blob_fraction > 0.0 => {
            add_blobs(view, &mut cast, hidden, *blob_fraction * gt_pixels as f64, 2, rng, &mut stats);
        }
        _ => {}
    }
    let mut visible: Vec<bool> = (0..n).map(|i| cast[i] && !hidden[i]).collect();
    match (model, &view) {
        (ErrorModel::Holes { area_fraction, count }, Some(view)) => {
            carve_holes(view, &mut visible, *area_fraction * gt_pixels as f64, *count, rng, &mut stats);
        }
        (ErrorModel::Missing { fraction }, Some(view))
        | (ErrorModel::Network { missing_fraction: fraction, .. }, Some(view)) => {
            let d = shadow_direction(setting.light);
            cut_far_end(
                view,
                &mut visible,
                setting.base_center,
                d,
                (*fraction * gt_pixels as f64).round() as usize,
                &mut stats,
            );
        }
        _ => {}
    }
    if let ErrorModel::Dilated { px } = *model {
        visible = morphology(&visible, w as usize, h as usize, px);
        for (v, hide) in visible.iter_mut().zip(hidden) {
            *v &= !hide;
        }
    }

    let pixels = visible.iter().filter(|&&v| v).count();
    let both = visible.iter().zip(gt).filter(|(a, b)| **a && **b).count();
    let union = pixels + gt_pixels - both;
    stats.pixels = pixels;
    stats.iou_with_gt = if union == 0 { 1.0 } else { both as f64 / union as f64 };

    // 5. Gray levels.
    let image = match *model {
        ErrorModel::Soft { sigma_px, peak, noise } => soft_image(&visible, w, h, sigma_px, peak, noise, rng),
        _ => binary_image(&visible, w, h),
    };
    EstimatedMask { image, cast, visible, stats }
}

/// `set` dilated by a disk of radius `px` (eroded for negative `px`), in pixel centers.
fn morphology(set: &[bool], w: usize, h: usize, px: f64) -> Vec<bool> {
    let r = px.abs();
    let reach = r.floor() as isize;
    let grow = px > 0.0;
    // Dilation: a pixel joins when a set pixel lies within r; erosion: it leaves when an unset
    // pixel (or the image's edge) does.
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            if set[i] == grow {
                return set[i];
            }
            let near = (-reach..=reach).any(|dy| {
                (-reach..=reach).any(|dx| {
                    if ((dx * dx + dy * dy) as f64) > r * r {
                        return false;
                    }
                    let (nx, ny) = (x + dx, y + dy);
                    let inside = nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h;
                    let value = inside && set[ny as usize * w + nx as usize];
                    value == grow
                })
            });
            if grow {
                near
            } else {
                !near
            }
        })
        .collect()
}

/// 255 where `mask` is set, 0 elsewhere.
pub fn binary_image(mask: &[bool], w: u32, h: u32) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| image::Luma([if mask[(y * w + x) as usize] { 255 } else { 0 }]))
}

/// Best-candidate sampling: `count` items of `candidates`, each the one of a few random tries
/// farthest (on the plane) from those already chosen.
fn spread_points(view: &PlaneView, candidates: &[usize], count: u32, rng: &mut SplitMix64) -> Vec<usize> {
    let mut chosen: Vec<usize> = Vec::new();
    for _ in 0..count {
        let mut best: Option<(f64, usize)> = None;
        for _ in 0..12 {
            let i = candidates[rng.below(candidates.len() as u64) as usize];
            let Some(q) = view.points[i] else { continue };
            let score =
                chosen.iter().filter_map(|&j| view.points[j].map(|p| p.distance(q))).fold(f64::INFINITY, f64::min);
            if best.is_none_or(|(s, _)| score > s) {
                best = Some((score, i));
            }
        }
        if let Some((_, i)) = best {
            if !chosen.contains(&i) {
                chosen.push(i);
            }
        }
    }
    chosen
}

/// The `k`-th smallest value (0-based) of `values`, or the largest when there are fewer.
fn kth_smallest(mut values: Vec<f64>, k: usize) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let k = k.min(values.len() - 1);
    values.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    Some(values[k])
}

fn add_blobs(
    view: &PlaneView,
    cast: &mut [bool],
    hidden: &[bool],
    target: f64,
    count: u32,
    rng: &mut SplitMix64,
    stats: &mut MaskStats,
) {
    let (w, h) = (view.width, view.height);
    let target = target.round() as usize;
    if target == 0 || count == 0 {
        stats.area_fraction = Some(0.0);
        return;
    }
    // The visible outline: shadow pixels not hidden, next to a pixel that is neither shadow
    // nor object.
    let outside = |x: usize, y: usize| {
        let i = y * w + x;
        !cast[i] && !hidden[i]
    };
    let outline: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let (x, y) = (i % w, i / w);
            cast[i]
                && !hidden[i]
                && view.points[i].is_some()
                && ((x > 0 && outside(x - 1, y))
                    || (x + 1 < w && outside(x + 1, y))
                    || (y > 0 && outside(x, y - 1))
                    || (y + 1 < h && outside(x, y + 1)))
        })
        .collect();
    if outline.is_empty() {
        stats.area_fraction = Some(0.0);
        return;
    }
    let centers: Vec<DVec2> =
        spread_points(view, &outline, count, rng).iter().filter_map(|&i| view.points[i]).collect();
    // Distance of every free pixel to the nearest center; the radius is the target-th smallest.
    let free: Vec<(usize, f64)> = (0..w * h)
        .filter(|&i| !cast[i] && !hidden[i])
        .filter_map(|i| {
            let q = view.points[i]?;
            Some((i, centers.iter().map(|c| c.distance(q)).fold(f64::INFINITY, f64::min)))
        })
        .collect();
    let Some(radius) = kth_smallest(free.iter().map(|f| f.1).collect(), target - 1) else { return };
    let mut added = 0usize;
    for &(i, d) in &free {
        if d <= radius {
            cast[i] = true;
            added += 1;
        }
    }
    stats.area_fraction = Some(added as f64 / stats.gt_pixels.max(1) as f64);
    stats.radii = vec![radius];
    stats.centers = centers.iter().map(|c| c.to_array()).collect();
}

/// Chamfer distance (3-4 weights, in pixels) from every pixel to the nearest pixel outside
/// `mask` (the image's border counts as outside).
fn distance_to_outside(mask: &[bool], w: usize, h: usize) -> Vec<f64> {
    let inf = f64::INFINITY;
    let mut d: Vec<f64> = mask.iter().map(|&m| if m { inf } else { 0.0 }).collect();
    let get = |d: &Vec<f64>, x: isize, y: isize| -> f64 {
        if x < 0 || y < 0 || x >= w as isize || y >= h as isize {
            0.0
        } else {
            d[y as usize * w + x as usize]
        }
    };
    for y in 0..h as isize {
        for x in 0..w as isize {
            let i = y as usize * w + x as usize;
            if d[i] == 0.0 {
                continue;
            }
            let m = (get(&d, x - 1, y) + 3.0)
                .min(get(&d, x, y - 1) + 3.0)
                .min(get(&d, x - 1, y - 1) + 4.0)
                .min(get(&d, x + 1, y - 1) + 4.0);
            d[i] = d[i].min(m);
        }
    }
    for y in (0..h as isize).rev() {
        for x in (0..w as isize).rev() {
            let i = y as usize * w + x as usize;
            if d[i] == 0.0 {
                continue;
            }
            let m = (get(&d, x + 1, y) + 3.0)
                .min(get(&d, x, y + 1) + 3.0)
                .min(get(&d, x + 1, y + 1) + 4.0)
                .min(get(&d, x - 1, y + 1) + 4.0);
            d[i] = d[i].min(m);
        }
    }
    d.iter().map(|v| v / 3.0).collect()
}

fn carve_holes(
    view: &PlaneView,
    visible: &mut [bool],
    target: f64,
    count: u32,
    rng: &mut SplitMix64,
    stats: &mut MaskStats,
) {
    let (w, h) = (view.width, view.height);
    let target = target.round() as usize;
    stats.area_fraction = Some(0.0);
    if target == 0 || count == 0 {
        return;
    }
    // Depth on the plane: pixels to the outside times the shortest plane step of a pixel, less
    // two pixels of margin so a hole never reaches the outline.
    let dist = distance_to_outside(visible, w, h);
    let depth: Vec<f64> = (0..w * h)
        .map(|i| if visible[i] && view.points[i].is_some() { (dist[i] - 2.0).max(0.0) * view.min_step[i] } else { 0.0 })
        .collect();
    // Holes of about equal size: none wider than 1.25 times the radius of `count` equal disks
    // of the target's plane area.
    let inside: Vec<usize> = (0..w * h).filter(|&i| visible[i]).collect();
    let mean_area = inside.iter().map(|&i| view.area[i]).sum::<f64>() / inside.len().max(1) as f64;
    let cap = 1.25 * (target as f64 * mean_area / (count as f64 * std::f64::consts::PI)).sqrt();
    // Centers: the deepest pixels, disjoint, a little randomized among the deep ones.
    let mut order: Vec<usize> = (0..w * h).filter(|&i| depth[i] > 0.0).collect();
    order.sort_by(|&a, &b| depth[b].total_cmp(&depth[a]).then(a.cmp(&b)));
    let deep = &order[..order.len().min(order.len() / 4 + 1)];
    let mut centers: Vec<(DVec2, f64)> = Vec::new();
    for _ in 0..count {
        let mut best: Option<(f64, usize)> = None;
        for _ in 0..24 {
            if deep.is_empty() {
                break;
            }
            let i = deep[rng.below(deep.len() as u64) as usize];
            let Some(q) = view.points[i] else { continue };
            // Room left for a hole here, away from the holes already placed.
            let room = centers.iter().fold(depth[i].min(cap), |r, (c, rc)| r.min(q.distance(*c) - rc));
            if room > 0.0 && best.is_none_or(|(b, _)| room > b) {
                best = Some((room, i));
            }
        }
        let Some((room, i)) = best else { break };
        let Some(q) = view.points[i] else { break };
        // Leave a gap between holes: at most 80 % of the room.
        centers.push((q, room * 0.8));
    }
    if centers.is_empty() {
        return;
    }
    // Every hole grows by one common factor λ ≤ 1 of its room until the target is reached.
    let rho: Vec<(usize, f64)> = (0..w * h)
        .filter(|&i| visible[i])
        .filter_map(|i| {
            let q = view.points[i]?;
            Some((i, centers.iter().map(|(c, r)| q.distance(*c) / r).fold(f64::INFINITY, f64::min)))
        })
        .collect();
    let Some(mut lambda) = kth_smallest(rho.iter().map(|r| r.1).collect(), target - 1) else { return };
    lambda = lambda.min(1.0);
    // The rooms are estimates: shrink until no hole pixel touches the outside.
    for _ in 0..20 {
        let hole = |i: usize| rho_of(&rho, i).is_some_and(|r| r <= lambda);
        let touches = rho.iter().filter(|(_, r)| *r <= lambda).any(|&(i, _)| {
            let (x, y) = (i % w, i / w);
            (x == 0 || y == 0 || x + 1 == w || y + 1 == h)
                || [
                    (x - 1, y),
                    (x + 1, y),
                    (x, y - 1),
                    (x, y + 1),
                    (x - 1, y - 1),
                    (x + 1, y - 1),
                    (x - 1, y + 1),
                    (x + 1, y + 1),
                ]
                .iter()
                .any(|&(a, b)| {
                    let j = b * w + a;
                    !visible[j] && !hole(j)
                })
        });
        if !touches {
            break;
        }
        lambda *= 0.85;
    }
    let mut removed = 0usize;
    for &(i, r) in &rho {
        if r <= lambda {
            visible[i] = false;
            removed += 1;
        }
    }
    stats.area_fraction = Some(removed as f64 / stats.gt_pixels.max(1) as f64);
    stats.radii = centers.iter().map(|(_, r)| r * lambda).collect();
    stats.centers = centers.iter().map(|(c, _)| c.to_array()).collect();
}

/// The normalized hole distance of pixel `i` (`rho` is sorted by pixel index).
fn rho_of(rho: &[(usize, f64)], i: usize) -> Option<f64> {
    rho.binary_search_by_key(&i, |r| r.0).ok().map(|k| rho[k].1)
}

fn cut_far_end(
    view: &PlaneView,
    visible: &mut [bool],
    base_center: DVec2,
    d: DVec2,
    remove: usize,
    stats: &mut MaskStats,
) {
    let mut along: Vec<(f64, usize)> = (0..visible.len())
        .filter(|&i| visible[i])
        .filter_map(|i| view.points[i].map(|q| ((q - base_center).dot(d), i)))
        .collect();
    along.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let remove = remove.min(along.len());
    for &(_, i) in &along[..remove] {
        visible[i] = false;
    }
    stats.area_fraction = Some(remove as f64 / stats.gt_pixels.max(1) as f64);
}

/// The soft model's gray image: binary × 255·peak, Gaussian blur of σ pixels, ± noise.
fn soft_image(mask: &[bool], w: u32, h: u32, sigma: f64, peak: f64, noise: f64, rng: &mut SplitMix64) -> GrayImage {
    let (wu, hu) = (w as usize, h as usize);
    let mut values: Vec<f64> = mask.iter().map(|&m| if m { 255.0 * peak } else { 0.0 }).collect();
    if sigma >= 0.05 {
        let radius = (3.0 * sigma).ceil() as isize;
        let kernel: Vec<f64> = (-radius..=radius).map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp()).collect();
        let total: f64 = kernel.iter().sum();
        let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
        // Separable, edges clamped.
        let mut tmp = vec![0.0; values.len()];
        for y in 0..hu {
            for x in 0..wu {
                let mut s = 0.0;
                for (k, weight) in kernel.iter().enumerate() {
                    let xx = (x as isize + k as isize - radius).clamp(0, wu as isize - 1) as usize;
                    s += weight * values[y * wu + xx];
                }
                tmp[y * wu + x] = s;
            }
        }
        for y in 0..hu {
            for x in 0..wu {
                let mut s = 0.0;
                for (k, weight) in kernel.iter().enumerate() {
                    let yy = (y as isize + k as isize - radius).clamp(0, hu as isize - 1) as usize;
                    s += weight * tmp[yy * wu + x];
                }
                values[y * wu + x] = s;
            }
        }
    }
    let amplitude = 255.0 * noise;
    GrayImage::from_fn(w, h, |x, y| {
        let v = values[(y * w + x) as usize];
        let jitter = if amplitude > 0.0 { rng.range(-amplitude, amplitude) } else { 0.0 };
        image::Luma([(v + jitter).round().clamp(0.0, 255.0) as u8])
    })
}

#[cfg(test)]
mod morphology_tests {
    use super::morphology;

    #[test]
    fn dilation_and_erosion_move_the_outline_by_the_radius() {
        // A 10 × 6 rectangle in a 20 × 16 image.
        let (w, h) = (20, 16);
        let rect: Vec<bool> = (0..w * h).map(|i| (5..15).contains(&(i % w)) && (5..11).contains(&(i / w))).collect();
        let count = |s: &[bool]| s.iter().filter(|&&v| v).count();
        // One pixel out: 12 × 8 without its 4 corners (the disk of radius 1 has no diagonals).
        assert_eq!(count(&morphology(&rect, w, h, 1.0)), 12 * 8 - 4);
        // One pixel in: 8 × 4.
        assert_eq!(count(&morphology(&rect, w, h, -1.0)), 8 * 4);
        // Below a pixel: nothing moves.
        assert_eq!(morphology(&rect, w, h, 0.5), rect);
        // Erosion counts the image's edge as outside.
        let full = vec![true; w * h];
        assert_eq!(count(&morphology(&full, w, h, -1.0)), (w - 2) * (h - 2));
    }
}

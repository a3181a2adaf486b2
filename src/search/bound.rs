//! A calibrated bound on the light's error: `radius50_deg` … `radius95_deg`, the angle around
//! the answer that holds the true light with that probability under umbra's error model.
//!
//! The near-best region (`uncertainty.rs`) says which directions score almost as well as the
//! answer; it is not an error bar. Its radius is too small when the mask is wrong in a way
//! another light explains well, and too large when part of the shadow is missing but the rest
//! still fixes the light. The bound instead predicts the error from what the estimate shows:
//!
//! - **how fast the score falls** around the answer (`slope_radius_deg`: how far a ray goes
//!   before the continuous IoU drops by `SLOPE_TOLERANCE`, median over the rays, and the widest
//!   ray against it — a shadow that fixes the light in one direction only);
//! - **how much the mask disagrees** with the answer's shadow (`disagreement` = 1 − integer IoU,
//!   0 for an exact mask; `gap` = 1 − continuous IoU);
//! - **what kind of disagreement** it is: a thin band along the shadow's outline (boundary
//!   error, which moves the answer) or whole parts missing or extra (`missing_fraction`,
//!   `extra_fraction`: pixels 2 px or more inside a disagreeing region, as a fraction of the
//!   answer's shadow), which mostly do not;
//! - **the shadow's size** in pixels (quantization), and the mask's against it.
//!
//! The model is empirical: the calibration estimates themselves (`umbra calibrate` on `umbra
//! synth` sets, committed in `assets/bound_model.json`). For a new estimate it takes the K
//! calibration estimates nearest in feature space, and the radius at probability p is the slope
//! radius times the p-quantile of their error / slope-radius ratios (each mask kind weighted
//! equally, the level raised by (K + 1) / K, as split-conformal calibration does). Near
//! neighbours share the kind of fault, so the bound is tight where the mask is exact and wide
//! where it is a network's guess, without a formula that must hold for both.
//!
//! The table holds umbra's answers, which sit at the continuous score's optimum. The thesis's
//! answer, a sample of its last cap, lies off that optimum by its discrete search's own error:
//! its features are measured at the optimum next to it, and the offset between the two is added
//! to the radii (the triangle inequality). A table of the thesis's own (`thesis`, empty as
//! shipped) would replace that.
//!
//! A mask that another light's shadow matches to within 1 % of its pixels while the light is
//! more than 1° off (a shadow turned about a cylinder's axis, a shadow of a scaled object) shows
//! no fault: no mask-only bound can hold for it, and such estimates are left out of the table.
//! Where the object's size is uncertain, declare it (below).
//!
//! What the mask cannot show is added from what the scene declares: the object's size
//! tolerance (`[object] size_tolerance`, the light that the largest allowed size change
//! implies, added in full) and the detected pose's rotation uncertainty (its quantile, added in
//! quadrature).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::uncertainty::{near_best_region, Uncertainty};
use crate::base::angle_between;
use crate::shadow::{CpuScorer, SoftScorer};

/// The continuous-IoU drop that defines `slope_radius_deg`.
pub const SLOPE_TOLERANCE: f64 = 0.02;
/// The probabilities the bound is given at, in percent.
pub const LEVELS: [u32; 4] = [50, 68, 90, 95];
/// Smallest error the model takes the logarithm of, degrees: errors below are quantization.
pub const ERROR_FLOOR_DEG: f64 = 1e-3;
/// Number of features the neighbours are found by.
pub const FEATURES: usize = 9;
/// Neighbours a bound is taken from.
pub const NEIGHBOURS: usize = 40;

fn unknown() -> f64 {
    f64::NAN
}

/// What the estimate shows about its own error (see the module's notes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundFeatures {
    /// 1 − the continuous IoU of the answer against umbra's mask.
    pub gap: f64,
    /// 1 − the integer IoU of the answer's visible shadow against M: 0 for an exact mask.
    #[serde(default = "unknown")]
    pub disagreement: f64,
    /// Median over rays of how far the continuous IoU stays within `SLOPE_TOLERANCE` of the
    /// answer's, degrees.
    pub slope_radius_deg: f64,
    /// The widest of those rays, degrees.
    pub slope_radius_max_deg: f64,
    /// Visible shadow pixels of the answer.
    pub shadow_pixels: f64,
    /// Mask-less shadow 2 px or more inside a region the mask lacks, over the shadow's pixels.
    pub missing_fraction: f64,
    /// Mask pixels 2 px or more inside a region the shadow lacks, over the shadow's pixels.
    pub extra_fraction: f64,
    /// Share of the disagreeing pixels within 1 px of the answer's shadow outline.
    pub band_share: f64,
    /// Pixels of M outside the object's image.
    pub mask_pixels: f64,
    /// 8-connected components of M.
    pub components: usize,
    /// Angle between the initial estimate (the candidates' best) and the answer, degrees: the
    /// two stages disagree when the mask fits no light well.
    pub initial_angle_deg: f64,
    /// Angle from the method's answer to the continuous optimum the features were measured at,
    /// degrees: 0 for umbra's answers, the thesis's discrete search's offset for its own. It is
    /// added to every radius (the triangle inequality).
    #[serde(default)]
    pub answer_offset_deg: f64,
}

impl BoundFeatures {
    /// The feature vector neighbours are found by (before scaling).
    pub fn vector(&self) -> [f64; FEATURES] {
        [
            (self.disagreement.max(0.0) + 1e-3).ln(),
            self.gap.max(1e-4).ln(),
            self.missing_fraction.min(1.0),
            self.extra_fraction.min(1.0),
            self.band_share,
            (self.slope_radius_max_deg.max(ERROR_FLOOR_DEG) / self.slope_radius_deg.max(ERROR_FLOOR_DEG)).ln(),
            self.shadow_pixels.max(1.0).ln(),
            (self.mask_pixels.max(1.0) / self.shadow_pixels.max(1.0)).ln(),
            self.unit_deg().ln(),
        ]
    }

    /// What the neighbours' errors are measured in: the slope radius, degrees.
    pub fn unit_deg(&self) -> f64 {
        self.slope_radius_deg.max(ERROR_FLOOR_DEG)
    }
}

/// One calibration estimate: its scaled features, ln(error / slope radius) and its weight
/// (1 / the number of estimates of its mask kind), as `[x…, t, w]`.
pub type CalibrationPoint = [f64; FEATURES + 2];

/// The fitted table of one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodModel {
    /// Features are divided by these before distances are taken.
    pub scale: [f64; FEATURES],
    pub neighbours: usize,
    pub points: Vec<CalibrationPoint>,
}

/// The bound model: constants per method, as `umbra calibrate` writes them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundModel {
    pub schema: u32,
    /// What it was fitted on (sets, seeds), for the reader.
    pub fitted_on: String,
    pub umbra: MethodModel,
    pub thesis: MethodModel,
}

/// The committed constants.
const BUNDLED_MODEL: &str = include_str!("../../assets/bound_model.json");

impl BoundModel {
    /// The model umbra ships (`assets/bound_model.json`); a test checks it parses.
    pub fn bundled() -> &'static BoundModel {
        static MODEL: std::sync::OnceLock<BoundModel> = std::sync::OnceLock::new();
        MODEL.get_or_init(|| serde_json::from_str(BUNDLED_MODEL).expect("assets/bound_model.json is a bound model"))
    }

    /// The table of `method`; umbra's where the method's own is empty (not calibrated yet).
    pub fn for_method(&self, method: super::Method) -> &MethodModel {
        match method {
            super::Method::Thesis if !self.thesis.points.is_empty() => &self.thesis,
            _ => &self.umbra,
        }
    }
}

impl MethodModel {
    /// The model's radii at `LEVELS`, degrees, from the mask alone.
    pub fn radii(&self, features: &BoundFeatures) -> [f64; 4] {
        let raw = features.vector();
        let mut x = [0.0; FEATURES];
        for i in 0..FEATURES {
            x[i] = raw[i] / self.scale[i];
        }
        let mut near: Vec<(f64, f64, f64)> = self
            .points
            .iter()
            .map(|p| {
                let d: f64 = (0..FEATURES).map(|i| (p[i] - x[i]).powi(2)).sum();
                (d, p[FEATURES], p[FEATURES + 1])
            })
            .collect();
        let k = self.neighbours.clamp(1, near.len().max(1));
        if near.is_empty() {
            return [180.0; 4];
        }
        near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
        near.truncate(k);
        near.sort_by(|a, b| a.1.total_cmp(&b.1));
        let total: f64 = near.iter().map(|n| n.2).sum();
        let mut out = [0.0; 4];
        for (slot, level) in out.iter_mut().zip(LEVELS) {
            let p = (level as f64 / 100.0 * (k as f64 + 1.0) / k as f64).min(1.0);
            let mut acc = 0.0;
            let mut t = near[k - 1].1;
            for n in &near {
                acc += n.2;
                if acc >= p * total - 1e-12 {
                    t = n.1;
                    break;
                }
            }
            *slot = (features.unit_deg() * t.min(20.0).exp() + features.answer_offset_deg).min(180.0);
        }
        out
    }
}

/// What the scene declares beyond the mask.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Declared {
    /// `[object] size_tolerance`: the largest relative error of the object's extents along its
    /// own x, y, z axes.
    pub size_tolerance: Option<DVec3>,
    /// The object's turn about z (its axes in the marker frame), degrees.
    pub yaw_deg: f64,
    /// The detected pose's rotation standard deviation, degrees.
    pub pose_rotation_sigma_deg: Option<f64>,
}

/// How the bound was made: the features, the model's radii and what the declarations added.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundReport {
    pub features: BoundFeatures,
    /// The model's radii at 50, 68, 90, 95 %, from the mask alone, degrees.
    pub mask_radii_deg: [f64; 4],
    /// The largest change of the light a size error within `size_tolerance` implies, degrees
    /// (0 without a tolerance).
    pub size_shift_deg: f64,
    /// The pose's rotation σ the bound includes, degrees (0 without a detected pose).
    pub pose_sigma_deg: f64,
    /// Directions scored to measure the features.
    pub evaluations: u64,
}

/// The calibrated radii at `LEVELS` (degrees) with how they were made.
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    pub radii_deg: [f64; 4],
    pub report: BoundReport,
}

/// The continuous IoU of one view as an objective over directions (−1 below the horizon): what
/// the slope, the thesis's nearby optimum and its near-best region are measured on.
pub fn continuous_score(soft: &SoftScorer) -> impl Fn(DVec3) -> f64 + Sync + '_ {
    |v: DVec3| if v.is_finite() && v.z > 1e-9 { soft.score(v).iou() } else { -1.0 }
}

/// The features of the answer `light` of a view: `mask` is M (row-major, the scorer's
/// pixels), `soft` the continuous scorer the slope is measured on.
pub fn features(
    scorer: &CpuScorer,
    soft: &SoftScorer,
    mask: &[bool],
    light: DVec3,
    initial: DVec3,
) -> (BoundFeatures, u64) {
    let (features, evaluations, _) = features_with_region(scorer, soft, mask, light, initial);
    (features, evaluations)
}

/// [`features`], and the region of directions within `SLOPE_TOLERANCE` of the score at
/// `light` that the slope features are measured on (a stream's frame reports it as its region,
/// instead of sweeping the rays a second time for the near-best region).
pub fn features_with_region(
    scorer: &CpuScorer,
    soft: &SoftScorer,
    mask: &[bool],
    light: DVec3,
    initial: DVec3,
) -> (BoundFeatures, u64, Uncertainty) {
    let f = continuous_score(soft);
    let score = f(light);
    let slope: Uncertainty = near_best_region(&f, light, score, SLOPE_TOLERANCE);
    let mut rays: Vec<f64> = slope.boundary.iter().map(|b| angle_between(*b, light).to_degrees()).collect();
    rays.sort_by(f64::total_cmp);
    let median = rays[rays.len() / 2];
    let widest = *rays.last().unwrap_or(&median);
    let shadow = scorer.visible_shadow(light);
    let object = scorer.object_image();
    let (w, h) = scorer.size();
    let d = disagreement(&shadow, mask, object, w as usize, h as usize);
    let shadow_pixels = shadow.iter().filter(|&&s| s).count() as f64;
    let per_shadow = |n: usize| n as f64 / shadow_pixels.max(1.0);
    (
        BoundFeatures {
            gap: (1.0 - score).max(0.0),
            disagreement: d.total as f64 / (shadow_pixels + d.extra_all as f64).max(1.0),
            slope_radius_deg: median,
            slope_radius_max_deg: widest,
            shadow_pixels,
            missing_fraction: per_shadow(d.thick_missing),
            extra_fraction: per_shadow(d.thick_extra),
            band_share: if d.total == 0 { 1.0 } else { d.band as f64 / d.total as f64 },
            mask_pixels: (0..mask.len()).filter(|&i| mask[i] && !object[i]).count() as f64,
            components: components(mask, w as usize, h as usize),
            initial_angle_deg: angle_between(initial, light).to_degrees(),
            answer_offset_deg: 0.0,
        },
        slope.evaluations + 1,
        slope,
    )
}

/// Counts of the pixels where the shadow S and the mask M disagree (outside the object).
#[derive(Debug, Default, PartialEq)]
struct Disagreement {
    total: usize,
    /// Within 1 px (8-neighbourhood) of S's outline.
    band: usize,
    /// S without M whose 5 × 5 neighbourhood is all S without M.
    thick_missing: usize,
    /// M without S whose 5 × 5 neighbourhood is all M without S.
    thick_extra: usize,
    /// All of M without S.
    extra_all: usize,
}

fn disagreement(shadow: &[bool], mask: &[bool], object: &[bool], w: usize, h: usize) -> Disagreement {
    let at = |x: isize, y: isize| -> Option<usize> {
        (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h).then(|| y as usize * w + x as usize)
    };
    let missing: Vec<bool> = (0..w * h).map(|i| shadow[i] && !mask[i] && !object[i]).collect();
    let extra: Vec<bool> = (0..w * h).map(|i| mask[i] && !shadow[i] && !object[i]).collect();
    let thick = |set: &[bool], x: usize, y: usize| {
        (-2..=2).all(|dy| (-2..=2).all(|dx| at(x as isize + dx, y as isize + dy).is_some_and(|j| set[j])))
    };
    let mut out = Disagreement::default();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if !(missing[i] || extra[i]) {
                continue;
            }
            out.total += 1;
            out.extra_all += extra[i] as usize;
            let near_outline = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| at(x as isize + dx, y as isize + dy).is_some_and(|j| shadow[j] != shadow[i]))
            });
            out.band += near_outline as usize;
            if missing[i] && thick(&missing, x, y) {
                out.thick_missing += 1;
            }
            if extra[i] && thick(&extra, x, y) {
                out.thick_extra += 1;
            }
        }
    }
    out
}

/// 8-connected components of `set` (row-major, `w` wide).
fn components(set: &[bool], w: usize, h: usize) -> usize {
    let mut seen = vec![false; set.len()];
    let mut stack = Vec::new();
    let mut count = 0;
    for start in 0..set.len() {
        if !set[start] || seen[start] {
            continue;
        }
        count += 1;
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                        let j = ny as usize * w + nx as usize;
                        if set[j] && !seen[j] {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
            }
        }
    }
    count
}

/// The largest angle between `light` and the light a size error within `tolerance` (relative,
/// per object axis, the axes turned by `yaw_deg` about z) implies. Scaling the object by S about
/// its base gives, under the light L, the scaled shadow of the declared object under S⁻¹L; for
/// a height error it is exactly that light's shadow, so the search would answer S⁻¹L.
pub fn size_shift_deg(light: DVec3, tolerance: DVec3, yaw_deg: f64) -> f64 {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    // Into the object's axes and back.
    let to_object = |v: DVec3| DVec3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z);
    let local = to_object(light);
    let mut worst: f64 = 0.0;
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let scale = DVec3::new(1.0 + sx * tolerance.x, 1.0 + sy * tolerance.y, 1.0 + sz * tolerance.z);
                if scale.min_element() <= 0.0 {
                    return 180.0;
                }
                worst = worst.max(angle_between(local, local / scale));
            }
        }
    }
    worst.to_degrees()
}

/// The 2-D Gaussian's radius quantiles at `LEVELS`, in σ: sqrt(−2 ln(1 − p)).
fn rayleigh_quantile(level_percent: u32) -> f64 {
    (-2.0 * (1.0 - level_percent as f64 / 100.0).ln()).sqrt()
}

/// The bound from the features, the model and the declarations.
pub fn bound(model: &MethodModel, features: BoundFeatures, light: DVec3, declared: &Declared) -> Bound {
    let mask_radii = model.radii(&features);
    let size_shift = declared.size_tolerance.map_or(0.0, |t| size_shift_deg(light, t, declared.yaw_deg));
    let pose_sigma = declared.pose_rotation_sigma_deg.filter(|s| s.is_finite()).unwrap_or(0.0);
    let mut radii = [0.0; 4];
    for (k, level) in LEVELS.iter().enumerate() {
        let pose = rayleigh_quantile(*level) * pose_sigma;
        radii[k] = ((mask_radii[k].powi(2) + pose.powi(2)).sqrt() + size_shift).min(180.0);
    }
    Bound {
        radii_deg: radii,
        report: BoundReport {
            features,
            mask_radii_deg: mask_radii,
            size_shift_deg: size_shift,
            pose_sigma_deg: pose_sigma,
            evaluations: 0,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taller_object_moves_the_light_by_the_declared_shift() {
        // The demo's case: the object 20 % taller than declared. Its shadow under L is the
        // declared object's under (Lx, Ly, Lz / 1.2), so that is what the search finds; 20 %
        // shorter gives Lz / 0.8, the larger of the two shifts.
        let light = DVec3::new(0.5, 0.3, 0.8).normalize();
        let taller = angle_between(light, DVec3::new(light.x, light.y, light.z / 1.2)).to_degrees();
        let shorter = angle_between(light, DVec3::new(light.x, light.y, light.z / 0.8)).to_degrees();
        assert!(shorter > taller);
        let expected = shorter;
        let shift = size_shift_deg(light, DVec3::new(0.0, 0.0, 0.2), 0.0);
        assert!((shift - expected).abs() < 1e-9, "{shift} vs {expected}");
        assert!(shift > 3.0, "{shift}");
        // A wider object on the axes, turned: never less than the height alone.
        assert!(size_shift_deg(light, DVec3::splat(0.2), 30.0) >= shift - 1e-9);
        assert_eq!(size_shift_deg(light, DVec3::ZERO, 0.0), 0.0);
        // No size may reach zero.
        assert_eq!(size_shift_deg(light, DVec3::new(0.0, 0.0, 1.0), 0.0), 180.0);
    }

    #[test]
    fn disagreement_tells_a_band_from_a_missing_part() {
        let (w, h) = (40, 30);
        let rect = |x0: usize, x1: usize| -> Vec<bool> {
            (0..w * h).map(|i| (5..25).contains(&(i / w)) && (x0..x1).contains(&(i % w))).collect()
        };
        let none = vec![false; w * h];
        let shadow = rect(5, 35);
        // The mask one column short on each side: all band, nothing thick.
        let band = disagreement(&shadow, &rect(6, 34), &none, w, h);
        assert_eq!(band.total, 2 * 20);
        assert_eq!(band.band, band.total);
        assert_eq!((band.thick_missing, band.thick_extra), (0, 0));
        // The mask lacking the right half: most of it thick, little of it band.
        let half = disagreement(&shadow, &rect(5, 20), &none, w, h);
        assert_eq!(half.total, 15 * 20);
        assert!(half.thick_missing > half.total / 2, "{half:?}");
        assert!(half.band < half.total / 4, "{half:?}");
        assert_eq!(half.thick_extra, 0);
        // Two rectangles and a diagonal pair of pixels: three components (8-connected).
        let mut two = rect(5, 10);
        two.iter_mut().zip(rect(20, 30)).for_each(|(a, b)| *a |= b);
        two[w * 27 + 2] = true;
        two[w * 28 + 3] = true;
        assert_eq!(components(&two, w, h), 3);
    }

    #[test]
    fn radii_grow_with_the_level_and_the_declarations() {
        // A table of two regimes: exact masks (errors 0.01 × the slope radius) and faulty ones
        // (5 ×), twenty points each, the ratios spread over a factor of e.
        let mut points = Vec::new();
        for k in 0..20 {
            let spread = k as f64 / 19.0 - 0.5;
            points.push([(1e-3f64).ln(), -4.0, 0.0, 0.0, 1.0, 0.2, 8.0 / 1.5, 0.0, 0.0, (0.01f64).ln() + spread, 1.0]);
            points.push([(0.3f64).ln(), -1.2, 0.0, 0.0, 0.3, 0.5, 8.0 / 1.5, 0.0, 0.0, (5.0f64).ln() + spread, 1.0]);
        }
        let scale = [1.0, 1.0, 0.1, 0.1, 0.3, 0.5, 1.5, 1e6, 1e6];
        let model = &MethodModel { scale, neighbours: 20, points };
        let features = BoundFeatures {
            gap: 0.3,
            disagreement: 0.3,
            slope_radius_deg: 0.5,
            slope_radius_max_deg: 1.0,
            shadow_pixels: 4000.0,
            missing_fraction: 0.0,
            extra_fraction: 0.0,
            band_share: 0.9,
            mask_pixels: 4200.0,
            components: 1,
            initial_angle_deg: 0.3,
            answer_offset_deg: 0.0,
        };
        let light = DVec3::new(0.3, 0.2, 0.9).normalize();
        let plain = bound(model, features, light, &Declared::default());
        assert!(plain.radii_deg.windows(2).all(|w| w[0] < w[1]), "{:?}", plain.radii_deg);
        // A faulty mask (30 % disagreement) is bounded by the faulty regime's errors: 5 × its
        // slope radius of 0.5° times e^(−0.5 … 0.5).
        assert!(plain.radii_deg[0] > 1.5 && plain.radii_deg[3] < 4.2, "{:?}", plain.radii_deg);
        let exact =
            bound(model, BoundFeatures { disagreement: 0.0, gap: 0.018, ..features }, light, &Declared::default());
        assert!(exact.radii_deg[3] < 0.01, "{:?}", exact.radii_deg);
        let declared =
            Declared { size_tolerance: Some(DVec3::splat(0.1)), yaw_deg: 0.0, pose_rotation_sigma_deg: Some(0.5) };
        let wider = bound(model, features, light, &declared);
        for k in 0..4 {
            assert!(wider.radii_deg[k] > plain.radii_deg[k] + wider.report.size_shift_deg - 1e-9);
        }
    }
}

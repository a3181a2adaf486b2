//! How sure an answer is: the region of directions whose score is within a tolerance of the
//! best, found along rays from the best direction in its tangent plane, summarized as an
//! angular radius and an azimuth/elevation ellipse, with its boundary for drawing.

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use super::cap::cap_frame;
use crate::base::angle_between;
use crate::base::azimuth_elevation_deg;

/// Rays cast from the best direction.
pub const RAYS: usize = 32;
/// Widest region searched (radians along a ray): beyond it the region is reported as this wide.
const MAX_RADIUS: f64 = 0.5;

/// The near-best region of a search.
#[derive(Debug, Clone, Serialize)]
pub struct Uncertainty {
    /// The best score (umbra's continuous IoU, combined over views and masks).
    pub score: f64,
    /// Directions scoring at least `score − tolerance` are in the region.
    pub tolerance: f64,
    /// Largest angle from the best direction to the region's boundary, degrees.
    pub radius_deg: f64,
    /// The region's ellipse in azimuth/elevation (same area moments as the boundary polygon).
    pub ellipse: Ellipse,
    /// The boundary: `RAYS` unit directions (marker frame) in counter-clockwise order.
    pub boundary: Vec<DVec3>,
    /// Directions scored to find the region.
    pub evaluations: u64,
    /// Calibrated bounds on the angle between the answer and the true light, degrees: the true
    /// light lies within `radius90_deg` with 90 % probability under umbra's error model
    /// (`bound.rs`). Unlike `radius_deg` (the near-best region), these are error bars. None
    /// until the pipeline attaches them.
    pub radius50_deg: Option<f64>,
    pub radius68_deg: Option<f64>,
    pub radius90_deg: Option<f64>,
    pub radius95_deg: Option<f64>,
    /// How the calibrated bounds were made.
    pub bound: Option<super::bound::BoundReport>,
}

/// An ellipse on the (azimuth, elevation) chart around the best direction.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Ellipse {
    pub center_azimuth_deg: f64,
    pub center_elevation_deg: f64,
    /// Half extent along azimuth, in degrees of azimuth.
    pub azimuth_half_deg: f64,
    /// Half extent along elevation, degrees.
    pub elevation_half_deg: f64,
    /// Semi-axes in degrees of arc (azimuth scaled by cos(elevation)), major first.
    pub semi_major_deg: f64,
    pub semi_minor_deg: f64,
    /// Angle of the major axis from the +azimuth direction toward +elevation, degrees.
    pub angle_deg: f64,
}

impl Uncertainty {
    /// Attaches the calibrated bound.
    pub fn with_bound(mut self, bound: super::bound::Bound) -> Uncertainty {
        let [r50, r68, r90, r95] = bound.radii_deg;
        (self.radius50_deg, self.radius68_deg, self.radius90_deg, self.radius95_deg) =
            (Some(r50), Some(r68), Some(r90), Some(r95));
        self.bound = Some(bound.report);
        self
    }

    /// Whether `v` lies inside the boundary (in the best direction's tangent plane).
    pub fn contains(&self, center: DVec3, v: DVec3) -> bool {
        let (i, j, k) = cap_frame(center);
        let chart = |d: DVec3| {
            let d = d.normalize();
            let z = d.dot(k);
            DVec2::new(d.dot(i), d.dot(j)) / z.max(1e-12)
        };
        if v.normalize().dot(k) <= 0.0 {
            return false;
        }
        let p = chart(v);
        let poly: Vec<DVec2> = self.boundary.iter().map(|b| chart(*b)).collect();
        let mut inside = false;
        for e in 0..poly.len() {
            let (a, b) = (poly[e], poly[(e + 1) % poly.len()]);
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                inside = !inside;
            }
        }
        inside
    }
}

/// The tangent-plane (gnomonic) chart around `center`: u ↦ normalize(center + u.x i + u.y j).
pub fn chart_direction(center: DVec3, u: DVec2) -> DVec3 {
    let (i, j, k) = cap_frame(center);
    (k + i * u.x + j * u.y).normalize()
}

/// Casts `RAYS` rays from `best` and finds on each where `score` first drops below
/// `best_score − tolerance` (doubling steps, then bisection).
pub fn near_best_region(
    score: &(dyn Fn(DVec3) -> f64 + Sync),
    best: DVec3,
    best_score: f64,
    tolerance: f64,
) -> Uncertainty {
    let threshold = best_score - tolerance;
    let (i, j, k) = cap_frame(best);
    let along = |theta: f64, rho: f64| {
        let (st, ct) = theta.sin_cos();
        let (sr, cr) = rho.sin_cos();
        (i * (sr * ct) + j * (sr * st) + k * cr).normalize()
    };
    let rays: Vec<(f64, u64)> = (0..RAYS)
        .into_par_iter()
        .map(|r| {
            let theta = std::f64::consts::TAU * r as f64 / RAYS as f64;
            let mut evals = 0u64;
            let mut inside = 0.0;
            let mut rho = 2e-5;
            let mut outside = None;
            while rho <= MAX_RADIUS {
                evals += 1;
                let v = along(theta, rho);
                if v.z <= 0.0 || score(v) < threshold {
                    outside = Some(rho);
                    break;
                }
                inside = rho;
                rho *= 2.0;
            }
            let Some(mut out) = outside else {
                return (MAX_RADIUS, evals);
            };
            for _ in 0..10 {
                let mid = 0.5 * (inside + out);
                evals += 1;
                let v = along(theta, mid);
                if v.z > 0.0 && score(v) >= threshold {
                    inside = mid;
                } else {
                    out = mid;
                }
            }
            (0.5 * (inside + out), evals)
        })
        .collect();
    let boundary: Vec<DVec3> = rays
        .iter()
        .enumerate()
        .map(|(r, &(rho, _))| along(std::f64::consts::TAU * r as f64 / RAYS as f64, rho))
        .collect();
    let radius_deg = boundary.iter().map(|b| angle_between(*b, best)).fold(0.0, f64::max).to_degrees();
    Uncertainty {
        score: best_score,
        tolerance,
        radius_deg,
        ellipse: ellipse(best, &boundary),
        boundary,
        evaluations: rays.iter().map(|r| r.1).sum(),
        radius50_deg: None,
        radius68_deg: None,
        radius90_deg: None,
        radius95_deg: None,
        bound: None,
    }
}

/// The ellipse with the boundary polygon's area moments on the local (azimuth · cos elevation,
/// elevation) chart, degrees.
fn ellipse(center: DVec3, boundary: &[DVec3]) -> Ellipse {
    let (az0, el0) = azimuth_elevation_deg(center);
    let c = el0.to_radians().cos().max(1e-9);
    let pts: Vec<DVec2> = boundary
        .iter()
        .map(|b| {
            let (az, el) = azimuth_elevation_deg(*b);
            let daz = (az - az0 + 540.0).rem_euclid(360.0) - 180.0;
            DVec2::new(daz * c, el - el0)
        })
        .collect();
    // Polygon area moments (Green's theorem).
    let (mut a, mut cx, mut cy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for e in 0..pts.len() {
        let (p, q) = (pts[e], pts[(e + 1) % pts.len()]);
        let cr = p.x * q.y - q.x * p.y;
        a += cr;
        cx += (p.x + q.x) * cr;
        cy += (p.y + q.y) * cr;
        sxx += (p.x * p.x + p.x * q.x + q.x * q.x) * cr;
        syy += (p.y * p.y + p.y * q.y + q.y * q.y) * cr;
        sxy += (p.x * q.y + 2.0 * p.x * p.y + 2.0 * q.x * q.y + q.x * p.y) * cr;
    }
    a *= 0.5;
    if a.abs() < 1e-30 {
        return Ellipse {
            center_azimuth_deg: az0,
            center_elevation_deg: el0,
            azimuth_half_deg: 0.0,
            elevation_half_deg: 0.0,
            semi_major_deg: 0.0,
            semi_minor_deg: 0.0,
            angle_deg: 0.0,
        };
    }
    let (mx, my) = (cx / (6.0 * a), cy / (6.0 * a));
    let vxx = sxx / (12.0 * a) - mx * mx;
    let vyy = syy / (12.0 * a) - my * my;
    let vxy = sxy / (24.0 * a) - mx * my;
    // A uniform ellipse with semi-axes (p, q) has variances p²/4 and q²/4.
    let tr = vxx + vyy;
    let det = vxx * vyy - vxy * vxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    let angle = 0.5 * (2.0 * vxy).atan2(vxx - vyy);
    Ellipse {
        center_azimuth_deg: (az0 + mx / c).rem_euclid(360.0),
        center_elevation_deg: el0 + my,
        azimuth_half_deg: 2.0 * vxx.max(0.0).sqrt() / c,
        elevation_half_deg: 2.0 * vyy.max(0.0).sqrt(),
        semi_major_deg: 2.0 * l1.sqrt(),
        semi_minor_deg: 2.0 * l2.sqrt(),
        angle_deg: angle.to_degrees(),
    }
}

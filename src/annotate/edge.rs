//! The light from vertical edges and their shadows (issue 14, part 6).
//!
//! A pole, a box's corner or a table leg stands vertically on the marker plane and casts a
//! shadow on it. Per edge a person clicks three pixels: the edge's **foot** on the plane (F),
//! its **top** (T) and the **tip** of the top's shadow (S). With the camera and the plane known:
//!
//! - the foot's ray meets the plane (z = 0) at F₃;
//! - the top T₃ lies on the vertical through F₃; its height h is that of the point of the
//!   vertical closest to the top click's ray (least squares: the two lines rarely meet exactly);
//! - the tip's ray meets the plane at S₃;
//! - the light (toward it, docs/conventions.md) is normalize(T₃ − S₃).
//!
//! Clicks are frame pixels in umbra's convention (pixel (i, j) covers [i, i+1) × [j, j+1), its
//! centre at (i + 0.5, j + 0.5): the app's viewport readout and `[marker] corners` use the
//! same). Where the scene declares lens distortion the clicks are undistorted first, so they are
//! positions in the photo as it is.
//!
//! **Uncertainty.** Each click coordinate is taken as off by a Gaussian error of
//! `click_sigma_px` (1 px by default), independent of the others. The Jacobian of an edge's light
//! over its 6 click coordinates (central differences) carries that to a 2 × 2 covariance on
//! the light's tangent plane, in radians², in the frame (e₁, e₂) = (normalize(z × l), l × e₁):
//! e₁ points toward growing azimuth, e₂ toward growing elevation. Several edges are combined by
//! inverse-covariance weighting on that plane (see [`light_from_edges`]), and the combined
//! covariance is the inverse of the summed weights. The reported **radius90_deg** is
//! √(χ²₂(0.9) · λ_max) = √(4.605 · λ_max): the radius of the circle around the light that holds
//! the 2-D Gaussian's 90 % ellipse, so the true light lies within it with probability at least
//! 90 % (exactly 90 % when the ellipse is a circle).

use glam::{DVec2, DVec3};
use serde::Serialize;

use crate::base::{angle_between, azimuth_elevation_deg};
use crate::scene::camera::Camera;
use crate::scene::lens::Distortion;
use crate::warning::{code, Warning};

/// The click precision assumed when none is given: one pixel (standard deviation) per coordinate.
pub const DEFAULT_CLICK_SIGMA_PX: f64 = 1.0;

/// χ² with 2 degrees of freedom at 0.9, −2 ln 0.1: the squared Mahalanobis radius of the 90 %
/// ellipse of a 2-D Gaussian.
pub const CHI2_2DOF_90: f64 = 4.605_170_185_988_091;

/// An edge whose own light lies more than this many of its standard deviations (Mahalanobis
/// distance) from the combined light raises the warning `edges_disagree`.
pub const DISAGREE_SIGMAS: f64 = 5.0;

/// A shadow tip closer to the foot than this, in frame pixels, coincides with it: the light's
/// direction along the plane is then not given by the clicks at all.
pub const MIN_SHADOW_PX: f64 = 1.0;

/// The step of the finite differences, frame pixels: small against a click's error, large
/// against rounding (the light moves by ~1e-3 px / 1000 px = 1e-6 rad, far above 1e-16).
const STEP_PX: f64 = 1e-3;

/// One of the three clicks of an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Click {
    Foot,
    Top,
    Tip,
}

impl Click {
    pub const ALL: [Click; 3] = [Click::Foot, Click::Top, Click::Tip];

    /// The name people read: "foot", "top", "shadow tip".
    pub fn name(self) -> &'static str {
        match self {
            Click::Foot => "foot",
            Click::Top => "top",
            Click::Tip => "shadow tip",
        }
    }
}

impl std::fmt::Display for Click {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The three clicks of one vertical edge, frame pixels (umbra's convention, as seen: distortion
/// is removed by [`light_from_edges`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EdgeClicks {
    /// Where the edge meets the marker plane.
    pub foot: DVec2,
    /// The edge's top.
    pub top: DVec2,
    /// Where the shadow of the top falls on the plane: the far end of the edge's shadow.
    pub tip: DVec2,
}

impl EdgeClicks {
    pub fn get(&self, click: Click) -> DVec2 {
        match click {
            Click::Foot => self.foot,
            Click::Top => self.top,
            Click::Tip => self.tip,
        }
    }

    fn coords(&self) -> [f64; 6] {
        [self.foot.x, self.foot.y, self.top.x, self.top.y, self.tip.x, self.tip.y]
    }

    fn from_coords(c: [f64; 6]) -> EdgeClicks {
        EdgeClicks { foot: DVec2::new(c[0], c[1]), top: DVec2::new(c[2], c[3]), tip: DVec2::new(c[4], c[5]) }
    }
}

/// Why one edge's clicks give no light.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EdgeProblem {
    #[error("the {0} click is not a finite pixel position")]
    NotFinite(Click),
    #[error(
        "the shadow tip is at the foot ({distance_px:.2} px apart, under {MIN_SHADOW_PX} px): the clicks say \
         nothing of the light's azimuth; click where the shadow of the edge's top ends"
    )]
    TipAtFoot { distance_px: f64 },
    #[error(
        "the {0} click's ray does not meet the marker plane (it looks at or above the horizon); the {0} must be \
         a point of the plane"
    )]
    MissesPlane(Click),
    #[error("the camera looks straight along the edge, so its top's height cannot be told from its foot")]
    AlongEdge,
    #[error("the top click's ray passes the edge's vertical behind the camera: click the edge's top")]
    TopBehind,
    #[error(
        "the top is not above the foot (height {height:.4} scene units): click the edge's top, above its foot \
         in the frame"
    )]
    NotAbove { height: f64 },
}

/// Why the clicks give no light.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EdgeError {
    #[error("no edge given: the light needs at least one edge (its foot, its top and the tip of its shadow)")]
    NoEdges,
    #[error("the click precision must be a positive number of pixels, not {0}")]
    ClickSigma(f64),
    /// `edge` counts from 0; the message counts from 1, as people do.
    #[error("edge {}: {problem}", .edge + 1)]
    Edge { edge: usize, problem: EdgeProblem },
}

/// What one edge gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EdgeEstimate {
    pub clicks: EdgeClicks,
    /// F₃, T₃ and S₃ in the marker frame.
    pub foot: DVec3,
    pub top: DVec3,
    pub tip: DVec3,
    /// The edge's height, scene units.
    pub height: f64,
    /// This edge's own light, normalize(T₃ − S₃).
    pub light: DVec3,
    /// Its covariance, radians², in its own tangent frame (see the module's documentation).
    pub covariance: [[f64; 2]; 2],
    /// Its own 90 % radius, degrees.
    pub radius90_deg: f64,
    /// The angle between this edge's light and the combined one, degrees.
    pub residual_deg: f64,
    /// That difference in this edge's standard deviations (Mahalanobis distance under its own
    /// covariance); above [`DISAGREE_SIGMAS`] the edges disagree.
    pub residual_sigmas: f64,
    /// ∂light/∂(foot.x, foot.y, top.x, top.y, tip.x, tip.y), per pixel.
    #[serde(skip)]
    jacobian: [DVec3; 6],
}

/// The light from one or more edges, with its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EdgeLight {
    /// Unit vector toward the light, marker frame, z > 0.
    pub light: DVec3,
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    /// The tangent frame of the covariance: e₁ toward growing azimuth, e₂ toward growing elevation.
    pub tangent: [DVec3; 2],
    /// Covariance of the light on its tangent plane, radians², in the frame `tangent`.
    pub covariance: [[f64; 2]; 2],
    /// Standard deviations along the covariance's major and minor axes, degrees.
    pub sigma_deg: [f64; 2],
    /// √(χ²₂(0.9) · λ_max), degrees: the true light lies within this angle with probability ≥ 90 %.
    pub radius90_deg: f64,
    /// The click precision the uncertainty assumes, pixels (standard deviation per coordinate).
    pub click_sigma_px: f64,
    pub edges: Vec<EdgeEstimate>,
    /// `edges_disagree` when an edge lies more than [`DISAGREE_SIGMAS`] from the combined light.
    pub warnings: Vec<Warning>,
}

impl EdgeLight {
    /// Standard deviations of azimuth and elevation, degrees (the azimuth's grows as 1 / cos
    /// elevation: near the zenith a small angle is a large turn of azimuth).
    pub fn sigma_azimuth_elevation_deg(&self) -> (f64, f64) {
        let cos_el = self.elevation_deg.to_radians().cos().max(1e-12);
        (self.covariance[0][0].sqrt().to_degrees() / cos_el, self.covariance[1][1].sqrt().to_degrees())
    }
}

/// The light cast along the vertical edges clicked in a frame of `camera`, with its
/// uncertainty for clicks off by `click_sigma_px` (standard deviation per coordinate).
/// `distortion` is the scene's lens distortion (`Scene::distortion`): the clicks are undistorted
/// first.
///
/// Several edges are combined by inverse-covariance weighting on the light's tangent plane:
/// the light l minimising Σᵢ rᵢᵀ Σᵢ⁻¹ rᵢ, rᵢ the tangent-plane offset of edge i's light from l
/// and Σᵢ its covariance, by Gauss–Newton from the first edge's light. Under the click model
/// this is the best linear unbiased combination; the simpler total least squares
/// (the direction minimising Σ|(T₃ − S₃) × l|²) weights an edge by its length alone, so a long
/// edge seen end-on, or one whose shadow is a few pixels long, would count as much as one seen
/// clearly. The inverse covariance knows how well each edge's clicks fix the light.
///
/// Errors name the edge (from 0 in [`EdgeError::Edge`], from 1 in the message) and the click.
pub fn light_from_edges(
    camera: &Camera,
    distortion: Option<&Distortion>,
    edges: &[EdgeClicks],
    click_sigma_px: f64,
) -> Result<EdgeLight, EdgeError> {
    if !(click_sigma_px.is_finite() && click_sigma_px > 0.0) {
        return Err(EdgeError::ClickSigma(click_sigma_px));
    }
    if edges.is_empty() {
        return Err(EdgeError::NoEdges);
    }
    let mut estimates = Vec::with_capacity(edges.len());
    for (i, clicks) in edges.iter().enumerate() {
        let e = edge_estimate(camera, distortion, clicks, click_sigma_px)
            .map_err(|problem| EdgeError::Edge { edge: i, problem })?;
        estimates.push(e);
    }

    // Gauss–Newton on the sphere: each step solves the weighted mean of the edges' offsets on
    // the tangent plane of the current light, then moves the light there. Exact clicks of one
    // light give offsets of zero, so the light is kept to the last bit.
    let variance = click_sigma_px * click_sigma_px;
    let mut light = estimates[0].light;
    for _ in 0..100 {
        let frame = tangent_frame(light);
        let (mut weight, mut rhs) = ([[0.0; 2]; 2], [0.0; 2]);
        for e in &estimates {
            let w = inverse2(regularized(project(&e.jacobian, frame, variance)));
            let r = log_map(light, frame, e.light);
            add2(&mut weight, w);
            rhs[0] += w[0][0] * r[0] + w[0][1] * r[1];
            rhs[1] += w[1][0] * r[0] + w[1][1] * r[1];
        }
        let c = inverse2(weight);
        let step = [c[0][0] * rhs[0] + c[0][1] * rhs[1], c[1][0] * rhs[0] + c[1][1] * rhs[1]];
        light = exp_map(light, frame, step);
        if step[0].hypot(step[1]) < 1e-15 {
            break;
        }
    }

    let frame = tangent_frame(light);
    let mut weight = [[0.0; 2]; 2];
    for e in &mut estimates {
        let own = regularized(project(&e.jacobian, frame, variance));
        add2(&mut weight, inverse2(own));
        let r = log_map(light, frame, e.light);
        let w = inverse2(own);
        let d2 = r[0] * (w[0][0] * r[0] + w[0][1] * r[1]) + r[1] * (w[1][0] * r[0] + w[1][1] * r[1]);
        e.residual_deg = angle_between(e.light, light).to_degrees();
        e.residual_sigmas = d2.max(0.0).sqrt();
    }
    let covariance = inverse2(weight);
    let (major, minor) = eigenvalues2(covariance);
    let (azimuth_deg, elevation_deg) = azimuth_elevation_deg(light);
    let mut warnings = Vec::new();
    if estimates.len() > 1 {
        let far: Vec<String> = estimates
            .iter()
            .enumerate()
            .filter(|(_, e)| e.residual_sigmas > DISAGREE_SIGMAS)
            .map(|(i, e)| format!("edge {} is {:.2}° ({:.1} σ) away", i + 1, e.residual_deg, e.residual_sigmas))
            .collect();
        if !far.is_empty() {
            warnings.push(Warning::new(
                code::EDGES_DISAGREE,
                format!(
                    "the edges disagree beyond {DISAGREE_SIGMAS} σ of their click precision ({}): a click may be \
                     off, an edge not vertical, or the shadows not cast by one light",
                    far.join(", ")
                ),
            ));
        }
    }
    Ok(EdgeLight {
        light,
        azimuth_deg,
        elevation_deg,
        tangent: frame,
        covariance,
        sigma_deg: [major.max(0.0).sqrt().to_degrees(), minor.max(0.0).sqrt().to_degrees()],
        radius90_deg: radius90_deg(covariance),
        click_sigma_px,
        edges: estimates,
        warnings,
    })
}

/// √(χ²₂(0.9) · λ_max) of a tangent-plane covariance (radians²), in degrees.
pub fn radius90_deg(covariance: [[f64; 2]; 2]) -> f64 {
    (CHI2_2DOF_90 * eigenvalues2(covariance).0.max(0.0)).sqrt().to_degrees()
}

/// The construction of one edge: F₃, T₃, S₃, the height and the light.
struct Construction {
    foot: DVec3,
    top: DVec3,
    tip: DVec3,
    height: f64,
    light: DVec3,
}

fn edge_estimate(
    camera: &Camera,
    distortion: Option<&Distortion>,
    clicks: &EdgeClicks,
    sigma: f64,
) -> Result<EdgeEstimate, EdgeProblem> {
    if let Some(c) = Click::ALL.into_iter().find(|c| !clicks.get(*c).is_finite()) {
        return Err(EdgeProblem::NotFinite(c));
    }
    let distance_px = clicks.tip.distance(clicks.foot);
    if distance_px < MIN_SHADOW_PX {
        return Err(EdgeProblem::TipAtFoot { distance_px });
    }
    let base = construct(camera, distortion, clicks)?;
    let mut jacobian = [DVec3::ZERO; 6];
    let coords = clicks.coords();
    for (k, column) in jacobian.iter_mut().enumerate() {
        let moved = |delta: f64| {
            let mut c = coords;
            c[k] += delta;
            construct(camera, distortion, &EdgeClicks::from_coords(c)).map(|c| c.light)
        };
        *column = (moved(STEP_PX)? - moved(-STEP_PX)?) / (2.0 * STEP_PX);
    }
    let covariance = project(&jacobian, tangent_frame(base.light), sigma * sigma);
    Ok(EdgeEstimate {
        clicks: *clicks,
        foot: base.foot,
        top: base.top,
        tip: base.tip,
        height: base.height,
        light: base.light,
        covariance,
        radius90_deg: radius90_deg(covariance),
        residual_deg: 0.0,
        residual_sigmas: 0.0,
        jacobian,
    })
}

fn construct(
    camera: &Camera,
    distortion: Option<&Distortion>,
    clicks: &EdgeClicks,
) -> Result<Construction, EdgeProblem> {
    // The pinhole pixel of a click: the camera's K is the pinhole part where distortion is declared.
    let pinhole = |c: Click| {
        let p = clicks.get(c);
        distortion.map_or(p, |d| d.undistort_pixel(&camera.k, p))
    };
    let on_plane = |c: Click| camera.back_project_to_plane(pinhole(c)).ok_or(EdgeProblem::MissesPlane(c));
    let foot = on_plane(Click::Foot)?;
    let tip = on_plane(Click::Tip)?;
    let t = pinhole(Click::Top);
    let dir = (camera.r.transpose() * (camera.k.inverse() * DVec3::new(t.x, t.y, 1.0))).normalize();
    let origin = camera.center();
    // The closest points of the ray origin + s·dir and the vertical foot + h·z: the normal
    // equations of |origin + s·dir − foot − h·z|² (both directions of unit length).
    let w0 = origin - foot;
    let b = dir.z;
    let denom = 1.0 - b * b;
    if denom.is_nan() || denom <= 1e-12 {
        return Err(EdgeProblem::AlongEdge);
    }
    let (d, e) = (dir.dot(w0), w0.z);
    let s = (b * e - d) / denom;
    let height = (e - b * d) / denom;
    if s.is_nan() || s <= 0.0 {
        return Err(EdgeProblem::TopBehind);
    }
    if height.is_nan() || height <= 0.0 {
        return Err(EdgeProblem::NotAbove { height });
    }
    let top = foot + DVec3::Z * height;
    // top.z > 0 = tip.z, so the light points above the plane.
    Ok(Construction { foot, top, tip, height, light: (top - tip).normalize() })
}

/// The tangent frame at `l`: e₁ = normalize(z × l) toward growing azimuth, e₂ = l × e₁ toward
/// growing elevation (the cap frame of docs/conventions.md; at the zenith e₁ = x).
fn tangent_frame(l: DVec3) -> [DVec3; 2] {
    let e1 = DVec3::Z.cross(l);
    let e1 = if e1.length() < 1e-12 { DVec3::X } else { e1.normalize() };
    [e1, l.cross(e1)]
}

/// σ² J Jᵀ projected onto `frame`: the 2 × 2 covariance of a light whose Jacobian over the
/// clicks is `jacobian`.
fn project(jacobian: &[DVec3; 6], frame: [DVec3; 2], variance: f64) -> [[f64; 2]; 2] {
    let mut c = [[0.0; 2]; 2];
    for j in jacobian {
        let p = [frame[0].dot(*j), frame[1].dot(*j)];
        for a in 0..2 {
            for b in 0..2 {
                c[a][b] += variance * p[a] * p[b];
            }
        }
    }
    c
}

/// A covariance kept invertible: an edge whose light did not move along one axis of the
/// plane would otherwise get an infinite weight there.
fn regularized(c: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let floor = 1e-12 * (c[0][0] + c[1][1]) + 1e-30;
    [[c[0][0] + floor, c[0][1]], [c[1][0], c[1][1] + floor]]
}

fn inverse2(m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]]
}

fn add2(sum: &mut [[f64; 2]; 2], m: [[f64; 2]; 2]) {
    for a in 0..2 {
        for b in 0..2 {
            sum[a][b] += m[a][b];
        }
    }
}

/// The eigenvalues of a symmetric 2 × 2 matrix, largest first.
fn eigenvalues2(m: [[f64; 2]; 2]) -> (f64, f64) {
    let mean = (m[0][0] + m[1][1]) / 2.0;
    let off = ((m[0][0] - m[1][1]) / 2.0).hypot((m[0][1] + m[1][0]) / 2.0);
    (mean + off, mean - off)
}

/// The offset of `v` from `l` on the tangent plane at `l` (the sphere's logarithm map), radians.
fn log_map(l: DVec3, frame: [DVec3; 2], v: DVec3) -> [f64; 2] {
    let perp = v - l * l.dot(v);
    let n = perp.length();
    if n < 1e-300 {
        return [0.0, 0.0];
    }
    let scale = angle_between(l, v) / n;
    [frame[0].dot(perp) * scale, frame[1].dot(perp) * scale]
}

/// The point `offset` (radians) away from `l` along the tangent plane (the exponential map).
fn exp_map(l: DVec3, frame: [DVec3; 2], offset: [f64; 2]) -> DVec3 {
    let t = frame[0] * offset[0] + frame[1] * offset[1];
    let a = t.length();
    if a < 1e-300 {
        return l;
    }
    (l * a.cos() + t * (a.sin() / a)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::mat3_from_rows;

    fn camera() -> Camera {
        let k = mat3_from_rows([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]]);
        Camera::look_at(DVec3::new(0.6, -0.9, 0.7), DVec3::new(0.0, 0.0, 0.1), k, 640, 480)
    }

    fn clicks_of(camera: &Camera, foot: DVec3, height: f64, light: DVec3) -> EdgeClicks {
        let top = foot + DVec3::Z * height;
        let tip = top - light * (top.z / light.z);
        EdgeClicks {
            foot: camera.project(foot).unwrap(),
            top: camera.project(top).unwrap(),
            tip: camera.project(tip).unwrap(),
        }
    }

    #[test]
    fn the_maps_of_the_sphere_invert_each_other() {
        let l = DVec3::new(0.3, -0.2, 0.9).normalize();
        let v = DVec3::new(0.25, -0.1, 0.95).normalize();
        let f = tangent_frame(l);
        assert!(angle_between(exp_map(l, f, log_map(l, f, v)), v) < 1e-14);
        // e₁ and e₂ follow azimuth and elevation.
        let (az, el) = azimuth_elevation_deg(l);
        let (az1, el1) = azimuth_elevation_deg(exp_map(l, f, [1e-4, 0.0]));
        let (az2, el2) = azimuth_elevation_deg(exp_map(l, f, [0.0, 1e-4]));
        assert!(az1 > az && (el1 - el).abs() < 1e-6 && el2 > el && (az2 - az).abs() < 1e-6);
    }

    #[test]
    fn one_edge_gives_its_light_and_height() {
        let cam = camera();
        let light = DVec3::new(0.5, 0.4, 0.75).normalize();
        let clicks = clicks_of(&cam, DVec3::new(0.05, 0.02, 0.0), 0.3, light);
        let got = light_from_edges(&cam, None, &[clicks], 1.0).unwrap();
        assert!(angle_between(got.light, light).to_degrees() < 1e-9);
        assert!((got.edges[0].height - 0.3).abs() < 1e-9);
        assert!(got.radius90_deg > 0.0 && got.warnings.is_empty());
        assert_eq!(got.edges[0].residual_deg, 0.0);
    }

    #[test]
    fn the_radius_scales_with_the_click_precision() {
        let cam = camera();
        let light = DVec3::new(-0.3, 0.6, 0.6).normalize();
        let clicks = clicks_of(&cam, DVec3::ZERO, 0.3, light);
        let one = light_from_edges(&cam, None, &[clicks], 1.0).unwrap().radius90_deg;
        let two = light_from_edges(&cam, None, &[clicks], 2.0).unwrap().radius90_deg;
        assert!((two / one - 2.0).abs() < 1e-6, "{one} {two}");
    }
}

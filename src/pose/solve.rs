//! Pose of a square planar target from its four corners: a homography start, the planar
//! two-fold ambiguity made explicit (IPPE, Collins & Bartoli 2014), and Levenberg–Marquardt on
//! the reprojection error for each of the two, in f64.
//!
//! IPPE's two solutions share the first-order (affine) image of the plane at the target's
//! center: with d the unit line of sight to the center and H = I − 2 d dᵀ, the second rotation
//! is H R diag(1, 1, −1) (the plane tilted the other way about the line of sight). Both are
//! refined to the least-squares minimum of the pixel reprojection error and the lower one wins;
//! its RMS error is reported with the other's, so a near tie (a marker seen head-on, where the
//! two are nearly the same pose, or a tiny marker, where noise can swap them) is visible.

use glam::{DMat3, DVec2, DVec3};

use crate::base::{orthonormalize, solve_n};

/// Why four corners give no pose.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("degenerate corners: {0}")]
    Degenerate(String),
    #[error("no pose puts the camera in front of the marker's upper side (corner order mirrored?)")]
    NoValidPose,
}

/// A solved pose: R, t map marker coordinates to camera coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquarePose {
    pub r: DMat3,
    pub t: DVec3,
    /// RMS distance, pixels, between the (undistorted) corners and the reprojected ones.
    pub reprojection_error_px: f64,
    /// The same for the other solution of the planar ambiguity (`None` if it was invalid).
    pub alternative_error_px: Option<f64>,
}

/// The marker's outer corners in the marker frame: (−, −), (+, −), (+, +), (−, +).
pub fn object_corners(size: f64) -> [DVec3; 4] {
    let h = size / 2.0;
    [DVec3::new(-h, -h, 0.0), DVec3::new(h, -h, 0.0), DVec3::new(h, h, 0.0), DVec3::new(-h, h, 0.0)]
}

/// Checks that four image points can be the corners of a square: finite, distinct, a convex
/// quadrilateral with sides of at least `min_side_px` and no three points collinear.
pub fn check_corners(corners: &[DVec2; 4], min_side_px: f64) -> Result<(), SolveError> {
    if corners.iter().any(|c| !c.is_finite()) {
        return Err(SolveError::Degenerate("coordinates must be finite".into()));
    }
    for i in 0..4 {
        let side = corners[(i + 1) % 4].distance(corners[i]);
        if side < min_side_px {
            return Err(SolveError::Degenerate(format!(
                "side {}–{} is {side:.2} px long (at least {min_side_px} px needed)",
                i + 1,
                (i + 1) % 4 + 1
            )));
        }
    }
    let cross: Vec<f64> = (0..4)
        .map(|i| {
            let (a, b, c) = (corners[i], corners[(i + 1) % 4], corners[(i + 2) % 4]);
            (b - a).perp_dot(c - b)
        })
        .collect();
    let scale = (0..4).map(|i| corners[(i + 1) % 4].distance(corners[i])).fold(0.0, f64::max).powi(2);
    if cross.iter().any(|c| c.abs() < 1e-3 * scale) {
        return Err(SolveError::Degenerate("three corners lie on one line".into()));
    }
    if !(cross.iter().all(|c| *c > 0.0) || cross.iter().all(|c| *c < 0.0)) {
        return Err(SolveError::Degenerate("the four corners do not form a convex quadrilateral".into()));
    }
    Ok(())
}

/// Solves the pose of a square of side `size` whose corners (marker-frame order, see
/// [`object_corners`]) are seen at the pinhole pixels `corners` of a camera with intrinsics `k`
/// (undistort them first when the lens has distortion).
pub fn solve_square(k: &DMat3, size: f64, corners: &[DVec2; 4]) -> Result<SquarePose, SolveError> {
    check_corners(corners, 2.0)?;
    if !(size.is_finite() && size > 0.0) {
        return Err(SolveError::Degenerate(format!("marker size must be positive, not {size}")));
    }
    let k_inv = k.inverse();
    let normalized: Vec<DVec2> = corners
        .iter()
        .map(|c| {
            let h = k_inv * DVec3::new(c.x, c.y, 1.0);
            DVec2::new(h.x / h.z, h.y / h.z)
        })
        .collect();
    let object = object_corners(size);
    let plane: Vec<DVec2> = object.iter().map(|p| DVec2::new(p.x, p.y)).collect();
    let h = homography(&plane, &normalized).ok_or_else(|| SolveError::Degenerate("no homography".into()))?;

    // Zhang's decomposition: [h1 h2 h3] ∝ [r1 r2 t], sign chosen so the marker is in front.
    let (h1, h2, h3) = (h.x_axis, h.y_axis, h.z_axis);
    let mut lambda = 2.0 / (h1.length() + h2.length());
    if h3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let (r1, r2) = (h1 * lambda, h2 * lambda);
    let r0 = DMat3::from_cols(r1, r2, r1.cross(r2));
    if r0.determinant() <= 1e-12 {
        return Err(SolveError::Degenerate("the corners' homography is singular".into()));
    }
    let r0 = orthonormalize(r0);
    let t0 = h3 * lambda;

    // IPPE's mirror about the line of sight to the marker center.
    let d = t0.normalize();
    let householder = DMat3::IDENTITY - 2.0 * DMat3::from_cols(d * d.x, d * d.y, d * d.z);
    let r_alt = orthonormalize(householder * r0 * DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0)));

    let mut solutions: Vec<SquarePose> = Vec::new();
    for (r, t) in [(r0, t0), (r_alt, t0)] {
        let (r, t) = refine_lm(k, &object, corners, r, t);
        let err = rms_error(k, &object, corners, &r, t);
        // Valid: every corner in front of the camera and the camera above the plane.
        let in_front = object.iter().all(|p| (r * *p + t).z > 0.0);
        let center_z = -(r.transpose() * t).z;
        if in_front && center_z > 0.0 && err.is_finite() {
            solutions.push(SquarePose { r, t, reprojection_error_px: err, alternative_error_px: None });
        }
    }
    solutions.sort_by(|a, b| a.reprojection_error_px.total_cmp(&b.reprojection_error_px));
    let mut best = *solutions.first().ok_or(SolveError::NoValidPose)?;
    best.alternative_error_px = solutions.get(1).map(|s| s.reprojection_error_px);
    Ok(best)
}

/// Pixel projection of a marker point.
fn project(k: &DMat3, r: &DMat3, t: DVec3, p: DVec3) -> DVec2 {
    let h = *k * (*r * p + t);
    DVec2::new(h.x / h.z, h.y / h.z)
}

/// RMS reprojection error over the corners, pixels.
pub fn rms_error(k: &DMat3, object: &[DVec3; 4], corners: &[DVec2; 4], r: &DMat3, t: DVec3) -> f64 {
    let sum: f64 = object.iter().zip(corners).map(|(p, c)| (project(k, r, t, *p) - *c).length_squared()).sum();
    (sum / 4.0).sqrt()
}

/// Rotation matrix of a rotation vector (Rodrigues).
pub fn rotation_from_vector(w: DVec3) -> DMat3 {
    let angle = w.length();
    if angle < 1e-300 {
        return DMat3::IDENTITY;
    }
    DMat3::from_axis_angle(w / angle, angle)
}

/// Levenberg–Marquardt on the 8 pixel residuals over (rotation increment, t), Jacobian by
/// central differences (6 parameters: cheap, and exact enough in f64).
fn refine_lm(k: &DMat3, object: &[DVec3; 4], corners: &[DVec2; 4], r: DMat3, t: DVec3) -> (DMat3, DVec3) {
    let residuals = |r: &DMat3, t: DVec3| -> [f64; 8] {
        let mut out = [0.0; 8];
        for i in 0..4 {
            let d = project(k, r, t, object[i]) - corners[i];
            out[2 * i] = d.x;
            out[2 * i + 1] = d.y;
        }
        out
    };
    let apply = |r: &DMat3, t: DVec3, x: &[f64; 6]| -> (DMat3, DVec3) {
        (rotation_from_vector(DVec3::new(x[0], x[1], x[2])) * *r, t + DVec3::new(x[3], x[4], x[5]))
    };
    let cost = |res: &[f64; 8]| res.iter().map(|v| v * v).sum::<f64>();
    let (mut r, mut t) = (r, t);
    let mut res = residuals(&r, t);
    let mut c = cost(&res);
    let mut mu = 1e-3;
    let scale_t = t.length().max(1e-12);
    for _ in 0..100 {
        // Jacobian, 8 × 6.
        let mut jac = [[0.0; 6]; 8];
        for j in 0..6 {
            let step = if j < 3 { 1e-7 } else { 1e-7 * scale_t };
            let mut x = [0.0; 6];
            x[j] = step;
            let (rp, tp) = apply(&r, t, &x);
            x[j] = -step;
            let (rm, tm) = apply(&r, t, &x);
            let (fp, fm) = (residuals(&rp, tp), residuals(&rm, tm));
            for i in 0..8 {
                jac[i][j] = (fp[i] - fm[i]) / (2.0 * step);
            }
        }
        let mut jtj = [[0.0; 6]; 6];
        let mut jtr = [0.0; 6];
        for a in 0..6 {
            for b in 0..6 {
                jtj[a][b] = (0..8).map(|i| jac[i][a] * jac[i][b]).sum();
            }
            jtr[a] = (0..8).map(|i| jac[i][a] * res[i]).sum();
        }
        let mut improved = false;
        for _ in 0..20 {
            let mut m = jtj;
            for a in 0..6 {
                m[a][a] += mu * jtj[a][a].max(1e-12);
            }
            let Some(dx) = solve_n(m, jtr.map(|v| -v)) else { break };
            let (rn, tn) = apply(&r, t, &dx);
            let rn = orthonormalize(rn);
            let resn = residuals(&rn, tn);
            let cn = cost(&resn);
            if cn.is_finite() && cn <= c {
                let gain = c - cn;
                (r, t, res, c) = (rn, tn, resn, cn);
                mu = (mu * 0.3).max(1e-12);
                improved = gain > 1e-20 * (1.0 + c);
                break;
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (r, t)
}

/// The homography (columns) mapping plane points `src` to image points `dst`, from four or
/// more correspondences (DLT with h33 = 1 on normalized coordinates, solved in least squares).
pub fn homography(src: &[DVec2], dst: &[DVec2]) -> Option<DMat3> {
    let norm = |pts: &[DVec2]| -> DMat3 {
        let c = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
        let s = pts.iter().map(|p| p.distance(c)).sum::<f64>() / pts.len() as f64;
        let s = if s > 1e-300 { std::f64::consts::SQRT_2 / s } else { 1.0 };
        DMat3::from_cols(DVec3::new(s, 0.0, 0.0), DVec3::new(0.0, s, 0.0), DVec3::new(-s * c.x, -s * c.y, 1.0))
    };
    let (ts, td) = (norm(src), norm(dst));
    let apply = |m: &DMat3, p: DVec2| {
        let h = *m * p.extend(1.0);
        DVec2::new(h.x / h.z, h.y / h.z)
    };
    // Normal equations of the 2n × 8 system.
    let mut ata = [[0.0; 8]; 8];
    let mut atb = [0.0; 8];
    for (s, d) in src.iter().zip(dst) {
        let (p, q) = (apply(&ts, *s), apply(&td, *d));
        let rows = [
            ([p.x, p.y, 1.0, 0.0, 0.0, 0.0, -q.x * p.x, -q.x * p.y], q.x),
            ([0.0, 0.0, 0.0, p.x, p.y, 1.0, -q.y * p.x, -q.y * p.y], q.y),
        ];
        for (a, b) in rows {
            for i in 0..8 {
                for j in 0..8 {
                    ata[i][j] += a[i] * a[j];
                }
                atb[i] += a[i] * b;
            }
        }
    }
    let h = solve_n(ata, atb)?;
    let hn = DMat3::from_cols(DVec3::new(h[0], h[3], h[6]), DVec3::new(h[1], h[4], h[7]), DVec3::new(h[2], h[5], 1.0));
    Some(td.inverse() * hn * ts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::camera::Camera;

    fn camera(elevation_deg: f64, azimuth_deg: f64, distance: f64) -> Camera {
        let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
        let eye = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin()) * distance;
        Camera::look_at(eye, DVec3::new(0.01, -0.02, 0.0), Camera::k_from_fov_y(45.0, 640, 480), 640, 480)
    }

    fn rotation_angle_deg(a: &DMat3, b: &DMat3) -> f64 {
        let m = a.transpose() * *b;
        ((m.x_axis.x + m.y_axis.y + m.z_axis.z - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
    }

    #[test]
    fn exact_corners_give_the_exact_pose_and_the_mirror_is_worse() {
        for (el, az) in [(35.0, 10.0), (62.0, 200.0), (89.0, 45.0), (20.0, 300.0)] {
            let cam = camera(el, az, 0.7);
            let corners = object_corners(0.1).map(|p| cam.project(p).unwrap());
            let pose = solve_square(&cam.k, 0.1, &corners).unwrap();
            assert!(pose.reprojection_error_px < 1e-8, "{el}: {}", pose.reprojection_error_px);
            assert!(rotation_angle_deg(&pose.r, &cam.r) < 1e-6, "{el} {az}");
            assert!((pose.t - cam.t).length() < 1e-9);
        }
    }

    #[test]
    fn perturbed_corners_keep_the_right_branch() {
        let cam = camera(50.0, 30.0, 0.8);
        let mut corners = object_corners(0.1).map(|p| cam.project(p).unwrap());
        corners[0].x += 0.05;
        corners[2].y -= 0.05;
        let pose = solve_square(&cam.k, 0.1, &corners).unwrap();
        assert!(rotation_angle_deg(&pose.r, &cam.r) < 0.5);
        assert!(pose.alternative_error_px.map_or(true, |e| e > pose.reprojection_error_px));
    }

    #[test]
    fn degenerate_corners_are_refused() {
        let k = Camera::k_from_fov_y(45.0, 640, 480);
        let line = [DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(20.0, 0.0), DVec2::new(30.0, 0.0)];
        assert!(matches!(solve_square(&k, 0.1, &line), Err(SolveError::Degenerate(_))));
        let same = [DVec2::new(5.0, 5.0); 4];
        assert!(matches!(solve_square(&k, 0.1, &same), Err(SolveError::Degenerate(_))));
        let bowtie = [DVec2::new(0.0, 0.0), DVec2::new(50.0, 50.0), DVec2::new(50.0, 0.0), DVec2::new(0.0, 50.0)];
        assert!(matches!(solve_square(&k, 0.1, &bowtie), Err(SolveError::Degenerate(_))));
    }

    #[test]
    fn mirrored_order_has_no_valid_pose() {
        let cam = camera(50.0, 30.0, 0.8);
        let mut corners = object_corners(0.1).map(|p| cam.project(p).unwrap());
        corners.reverse();
        assert!(solve_square(&cam.k, 0.1, &corners).is_err());
    }
}

//! How far the pose may be off: the corners' uncertainty carried through the pose solve.
//!
//! A detected marker's corners are intersections of four fitted edge lines, each with a
//! standard error of its offset and of its angle (`refine`): eight independent parameters.
//! Clicked corners are eight independent coordinates with the click's standard deviation.
//! Either way each parameter is moved by ±1σ, the pose is solved again, and the two poses'
//! half-difference is that parameter's contribution; the contributions' sum of outer products
//! is the pose's covariance (first-order propagation, with the solver itself as the Jacobian,
//! so the distortion model and the planar-ambiguity choice are included as they are used).

use glam::{DMat3, DVec2, DVec3};
use serde::Serialize;

use super::refine::{corners_of, EdgeLine};
use crate::scene::lens::Distortion;

/// Standard errors of a pose (first-order, from the corners').
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseSigma {
    /// RMS angle of the rotation's error, degrees: √(trace of the rotation vector's covariance).
    pub rotation_sigma_deg: f64,
    /// Standard error of t along each camera axis, in the marker's units (metres when `size` is).
    pub translation_sigma: [f64; 3],
    /// Each corner's standard error per image axis, pixels: √(trace of its covariance / 2).
    pub corner_sigma_px: [f64; 4],
}

/// The pose's uncertainty from the four refined edge lines.
pub fn from_lines(k: &DMat3, distortion: Option<&Distortion>, size: f64, lines: &[EdgeLine; 4]) -> Option<PoseSigma> {
    let mut moves = Vec::with_capacity(8);
    for i in 0..4 {
        for (offset, angle) in [(lines[i].offset_sigma_px, 0.0), (0.0, lines[i].angle_sigma)] {
            let moved = |sign: f64| {
                let mut l = *lines;
                l[i] = l[i].moved(sign * offset, sign * angle);
                corners_of(&l)
            };
            moves.push((moved(1.0)?, moved(-1.0)?));
        }
    }
    propagate(k, distortion, size, &moves)
}

/// The pose's uncertainty from corners clicked with `sigma_px` per coordinate.
pub fn from_clicks(
    k: &DMat3,
    distortion: Option<&Distortion>,
    size: f64,
    corners: &[[f64; 2]; 4],
    sigma_px: f64,
) -> Option<PoseSigma> {
    let base = corners.map(DVec2::from_array);
    let mut moves = Vec::with_capacity(8);
    for i in 0..4 {
        for axis in [DVec2::X, DVec2::Y] {
            let moved = |sign: f64| {
                let mut c = base;
                c[i] += axis * sign * sigma_px;
                c
            };
            moves.push((moved(1.0), moved(-1.0)));
        }
    }
    propagate(k, distortion, size, &moves)
}

/// The covariance of (rotation vector, t, corners) from pairs of corner sets at +1σ and −1σ
/// of each independent parameter.
fn propagate(
    k: &DMat3,
    distortion: Option<&Distortion>,
    size: f64,
    moves: &[([DVec2; 4], [DVec2; 4])],
) -> Option<PoseSigma> {
    let solve = |c: &[DVec2; 4]| super::pose_from_corners(k, distortion, size, &c.map(|v| v.to_array())).ok();
    let (mut rot, mut trans) = (DMat3::ZERO, DVec3::ZERO);
    let mut corner_var = [0.0f64; 4];
    for (plus, minus) in moves {
        let (a, b) = (solve(plus)?, solve(minus)?);
        let w = rotation_vector(a.r * b.r.transpose()) * 0.5;
        rot += outer(w, w);
        let dt = (a.t - b.t) * 0.5;
        trans += dt * dt;
        for (v, (p, m)) in corner_var.iter_mut().zip(plus.iter().zip(minus)) {
            *v += ((*p - *m) * 0.5).length_squared();
        }
    }
    let trace = rot.x_axis.x + rot.y_axis.y + rot.z_axis.z;
    Some(PoseSigma {
        rotation_sigma_deg: trace.sqrt().to_degrees(),
        translation_sigma: [trans.x.sqrt(), trans.y.sqrt(), trans.z.sqrt()],
        corner_sigma_px: corner_var.map(|v| (v / 2.0).sqrt()),
    })
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// The rotation vector (axis × angle, radians) of a rotation matrix.
pub fn rotation_vector(r: DMat3) -> DVec3 {
    // The skew part: sin θ × axis.
    let s = DVec3::new(r.y_axis.z - r.z_axis.y, r.z_axis.x - r.x_axis.z, r.x_axis.y - r.y_axis.x) * 0.5;
    let cos = ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
    let sin = s.length();
    if sin < 1e-12 {
        return s;
    }
    s / sin * sin.atan2(cos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::solve::rotation_from_vector;

    #[test]
    fn rotation_vector_inverts_rotation_from_vector() {
        for w in [DVec3::new(0.1, -0.2, 0.3), DVec3::new(1e-7, 0.0, 2e-7), DVec3::new(0.0, 2.5, 0.0)] {
            let back = rotation_vector(rotation_from_vector(w));
            assert!((back - w).length() < 1e-9, "{w} → {back}");
        }
    }

    /// Corners clicked with σ: the propagated corner σ is σ itself, and a larger σ or a smaller
    /// marker in the image gives a larger pose uncertainty in proportion.
    #[test]
    fn click_sigma_propagates_linearly() {
        let k =
            DMat3::from_cols(DVec3::new(600.0, 0.0, 0.0), DVec3::new(0.0, 600.0, 0.0), DVec3::new(320.0, 240.0, 1.0));
        let corners = [[250.0, 300.0], [390.0, 310.0], [380.0, 200.0], [260.0, 195.0]];
        let one = from_clicks(&k, None, 0.1, &corners, 0.5).expect("pose");
        let two = from_clicks(&k, None, 0.1, &corners, 1.0).expect("pose");
        for s in one.corner_sigma_px {
            assert!((s - 0.5).abs() < 1e-9, "corner σ {s}");
        }
        assert!(one.rotation_sigma_deg > 0.0 && one.translation_sigma.iter().all(|s| *s > 0.0));
        let ratio = two.rotation_sigma_deg / one.rotation_sigma_deg;
        assert!((ratio - 2.0).abs() < 0.05, "rotation σ ratio {ratio}");
        let ratio = two.translation_sigma[2] / one.translation_sigma[2];
        assert!((ratio - 2.0).abs() < 0.05, "depth σ ratio {ratio}");
    }
}

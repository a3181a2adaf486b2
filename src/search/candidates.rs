//! Thesis 4.1.3 and 4.2.1: the shadow points B (M's pixel centers back-projected onto the
//! marker plane) and the candidate directions normalize(a − b) for every object point a ∈ A
//! and shadow point b ∈ B.

use glam::{DVec2, DVec3};

use crate::scene::camera::Camera;

/// B: the plane points seen at the centers of M's shadow pixels, in row-major pixel order.
/// Pixels whose ray misses the plane (above the horizon) give no point.
pub fn shadow_points(camera: &Camera, mask: &[bool]) -> Vec<DVec3> {
    let w = camera.width as usize;
    mask.iter()
        .enumerate()
        .filter(|(_, &m)| m)
        .filter_map(|(i, _)| {
            let center = DVec2::new((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            camera.back_project_to_plane(center)
        })
        .collect()
}

/// The candidate directions in A × B order (a outer, b inner), dropping those with z ≤ 0,
/// which cast no shadow on the plane's upper side.
pub fn candidate_directions(a: &[DVec3], b: &[DVec3]) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(a.len() * b.len());
    for pa in a {
        for pb in b {
            let d = *pa - *pb;
            if d.z > 0.0 {
                out.push(d.normalize());
            }
        }
    }
    out
}

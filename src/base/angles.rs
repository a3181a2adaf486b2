//! Directions as people read them: azimuth and elevation (docs/conventions.md), and the angle
//! between two directions.

use glam::DVec3;

/// Azimuth in [0°, 360°) from +x toward +y, and elevation above the plane (docs/conventions.md).
pub fn azimuth_elevation_deg(v: glam::DVec3) -> (f64, f64) {
    let az = v.y.atan2(v.x).to_degrees().rem_euclid(360.0);
    let el = v.z.atan2(v.x.hypot(v.y)).to_degrees();
    (if az >= 360.0 { 0.0 } else { az }, el)
}

/// The angle between `a` and `b`, radians; accurate for tiny and for near-opposite angles, where
/// `acos` of the dot product is not.
pub fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn azimuth_and_elevation_follow_the_conventions() {
        let (az, el) = azimuth_elevation_deg(DVec3::new(0.0, -1.0, 1.0).normalize());
        assert!((az - 270.0).abs() < 1e-9 && (el - 45.0).abs() < 1e-9);
    }

    #[test]
    fn tiny_angles_keep_their_precision() {
        let a = DVec3::X;
        let b = DVec3::new(1.0, 1e-9, 0.0).normalize();
        assert!((angle_between(a, b) - 1e-9).abs() < 1e-18);
        assert!((angle_between(a, -a) - std::f64::consts::PI).abs() < 1e-15);
    }
}

//! The pinhole camera of docs/conventions.md: K in the pixel-center-at-(i+0.5) convention, R and t map
//! marker coordinates to camera coordinates (x right, y down, z forward).

use glam::{DMat3, DVec2, DVec3};

use crate::base::mat3_from_rows;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Intrinsics [fx 0 cx; 0 fy cy; 0 0 1], for an image of `width` × `height` pixels.
    pub k: DMat3,
    pub width: u32,
    pub height: u32,
    /// Rotation marker → camera (orthonormal, det +1).
    pub r: DMat3,
    /// Translation marker → camera.
    pub t: DVec3,
}

impl Camera {
    /// A camera at `eye` (marker coordinates) looking at `target`, with the marker's +z up in
    /// the image, intrinsics `k` and image size `width` × `height`.
    pub fn look_at(eye: DVec3, target: DVec3, k: DMat3, width: u32, height: u32) -> Camera {
        let forward = (target - eye).normalize();
        let mut right = forward.cross(DVec3::Z);
        if right.length_squared() < 1e-24 {
            right = DVec3::X; // looking straight down: any right vector
        }
        let right = right.normalize();
        let down = forward.cross(right);
        let r = DMat3::from_cols(right, down, forward).transpose();
        Camera { k, width, height, r, t: -(r * eye) }
    }

    /// Intrinsics for a vertical field of view with the principal point at the image center.
    pub fn k_from_fov_y(fov_y_deg: f64, width: u32, height: u32) -> DMat3 {
        let f = (height as f64 / 2.0) / (fov_y_deg.to_radians() / 2.0).tan();
        mat3_from_rows([[f, 0.0, width as f64 / 2.0], [0.0, f, height as f64 / 2.0], [0.0, 0.0, 1.0]])
    }

    /// A point in marker coordinates, in camera coordinates.
    pub fn to_camera(&self, p: DVec3) -> DVec3 {
        self.r * p + self.t
    }

    /// The camera center in marker coordinates.
    pub fn center(&self) -> DVec3 {
        -(self.r.transpose() * self.t)
    }

    /// Pixel coordinates of a marker-frame point; `None` when it is not in front of the camera.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        let h = self.k * self.to_camera(p);
        (h.z > 0.0).then(|| DVec2::new(h.x / h.z, h.y / h.z))
    }

    /// The point of the marker plane (z = 0) seen at pixel coordinates `pixel`; `None` when the
    /// pixel's ray runs parallel to the plane or meets it behind the camera.
    pub fn back_project_to_plane(&self, pixel: DVec2) -> Option<DVec3> {
        let ray_camera = self.k.inverse() * DVec3::new(pixel.x, pixel.y, 1.0);
        let ray = self.r.transpose() * ray_camera;
        let origin = self.center();
        if ray.z.abs() < 1e-300 {
            return None;
        }
        let lambda = -origin.z / ray.z;
        (lambda > 0.0).then(|| {
            let mut p = origin + ray * lambda;
            p.z = 0.0;
            p
        })
    }

    /// The homography from plane points (x, y, 1) to homogeneous pixels: K [r1 r2 t].
    pub fn plane_homography(&self) -> DMat3 {
        self.k * DMat3::from_cols(self.r.x_axis, self.r.y_axis, self.t)
    }

    /// The camera whose image is the rectangle `region` = [x, y, w, h] of this camera's image,
    /// resampled to `size` = (width, height) pixels. Pixel centers map linearly, so a mask that
    /// covers only part of the frame is scored in its own pixels.
    pub fn cropped(&self, region: [f64; 4], size: (u32, u32)) -> Camera {
        let [x, y, w, h] = region;
        let sx = size.0 as f64 / w;
        let sy = size.1 as f64 / h;
        // u_mask = (u - x) * sx, v_mask = (v - y) * sy.
        let s = mat3_from_rows([[sx, 0.0, -x * sx], [0.0, sy, -y * sy], [0.0, 0.0, 1.0]]);
        Camera { k: s * self.k, width: size.0, height: size.1, ..*self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::orthonormalize;

    fn demo_camera() -> Camera {
        Camera {
            k: mat3_from_rows([[483.149, 0.0, 126.268], [0.0, 483.149, 128.863], [0.0, 0.0, 1.0]]),
            width: 256,
            height: 256,
            r: orthonormalize(mat3_from_rows([
                [0.894427, 0.447214, 0.0],
                [0.249136, -0.498273, -0.830455],
                [-0.371391, 0.742781, -0.557086],
            ])),
            t: DVec3::new(-0.447214, 0.498273, 10.027548),
        }
    }

    #[test]
    fn back_projection_round_trips_through_the_camera() {
        let cam = demo_camera();
        for (u, v) in [(0.5, 0.5), (128.0, 100.25), (255.5, 255.5), (17.3, 201.9)] {
            let p = cam.back_project_to_plane(DVec2::new(u, v)).expect("plane in view");
            assert!(p.z.abs() < 1e-12);
            let q = cam.project(p).expect("in front");
            assert!((q - DVec2::new(u, v)).length() < 1e-9, "{q:?} vs {u},{v}");
        }
    }

    #[test]
    fn orthonormalize_gives_a_rotation() {
        let r = demo_camera().r;
        let err = (r.transpose() * r - DMat3::IDENTITY).to_cols_array().iter().map(|x| x.abs()).fold(0.0, f64::max);
        assert!(err < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn cropping_maps_pixel_centers_linearly() {
        let cam = demo_camera();
        let crop = cam.cropped([64.0, 32.0, 128.0, 128.0], (256, 256));
        let p = DVec3::new(0.3, -0.2, 0.4);
        let full = cam.project(p).unwrap();
        let small = crop.project(p).unwrap();
        assert!((small.x - (full.x - 64.0) * 2.0).abs() < 1e-9);
        assert!((small.y - (full.y - 32.0) * 2.0).abs() < 1e-9);
    }
}

//! What a scene draws at random, before any check: its generator (from the seed and the scene
//! number only), its look (the object, the ground, the marker's id, the colours, the sense of
//! the rotated error models), and the lights and cameras tried until one passes the checks.

use glam::{DMat3, DVec3};

use super::ground::Ground;
use super::marker::{self, TagPattern};
use super::objects::draw_object;
use super::options::{GroundChoice, SynthOptions, MARKER_SIZE};
use super::records::{CameraRecord, ObjectRecord};
use crate::base::{azimuth_elevation_deg, SplitMix64};
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;
use crate::Result;

/// Lights are drawn with elevations in this range, degrees.
pub const LIGHT_ELEVATION_DEG: (f64, f64) = (15.0, 80.0);
/// Cameras: elevation above the plane, vertical field of view, how much of the half field of
/// view the framed points' bounding sphere fills, roll about the optical axis (degrees).
pub const CAMERA_ELEVATION_DEG: (f64, f64) = (30.0, 70.0);
pub const CAMERA_FOV_Y_DEG: (f64, f64) = (35.0, 55.0);
pub const CAMERA_FILL: (f64, f64) = (0.6, 0.9);
pub const CAMERA_ROLL_DEG: f64 = 8.0;

/// A unit vector from azimuth and elevation in degrees (docs/conventions.md's convention).
pub fn from_azimuth_elevation(azimuth_deg: f64, elevation_deg: f64) -> DVec3 {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

/// The scene's generator: scene `index` of a set with `seed`.
pub(super) fn scene_rng(seed: u64, index: usize) -> SplitMix64 {
    let mut g = SplitMix64::new(seed);
    let a = g.next_u64();
    let mut g = SplitMix64::new(a ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
    g.next_u64();
    g
}

/// Everything drawn for one scene before the checks.
pub(super) struct Draw {
    pub(super) name: String,
    pub(super) object: ObjectRecord,
    pub(super) ground: Ground,
    pub(super) tag: TagPattern,
    pub(super) object_color: [f64; 3],
    pub(super) shadow_factor: f64,
    /// The sense the rotated error models turn the shadow (see `SynthOptions::error_models`).
    pub(super) clockwise: bool,
}

impl Draw {
    /// The look of scene `index`, drawn from its generator `root` (`scene_rng`).
    pub(super) fn random(options: &SynthOptions, index: usize, root: &SplitMix64) -> Result<Draw> {
        let mut rng = root.fork("draw");
        let kind = options.objects[index % options.objects.len()];
        let object = draw_object(kind, &mut rng);
        // Textures in turn over the textured scenes, so small sets hold each.
        let texture = match options.ground {
            GroundChoice::Solid => None,
            GroundChoice::Textured => Some(index),
            GroundChoice::Both => (index % 2 == 1).then_some(index / 2),
        };
        let ground = Ground::random(texture, &mut rng);
        let tag = TagPattern::tag36h11(rng.below(u64::from(marker::TAG36H11_IDS)) as u32)?;
        let hue = rng.range(0.0, 1.0);
        let object_color = {
            let a = std::f64::consts::TAU * hue;
            [0.55 + 0.35 * a.cos(), 0.55 + 0.35 * (a - 2.094).cos(), 0.55 + 0.35 * (a + 2.094).cos()]
        };
        let shadow_factor = rng.range(0.35, 0.6);
        let clockwise = rng.below(2) == 1;
        let name = format!("scene_{index:03}");
        Ok(Draw { name, object, ground, tag, object_color, shadow_factor, clockwise })
    }
}

/// A light over the band of elevations `LIGHT_ELEVATION_DEG`, any azimuth.
pub(super) fn draw_light(rng: &mut SplitMix64) -> DVec3 {
    let az = rng.range(0.0, 360.0);
    let el = rng.range(LIGHT_ELEVATION_DEG.0, LIGHT_ELEVATION_DEG.1);
    from_azimuth_elevation(az, el)
}

/// One camera candidate.
pub(super) struct Candidate {
    pub(super) camera: Camera,
    pub(super) light: DVec3,
    pub(super) record: CameraRecord,
    /// The crop region of `--crop256`, set once the framing checks pass.
    pub(super) region: [f64; 4],
}

/// Points that must be in view: the marker's paper, the object, its cast shadow's outline.
pub(super) fn framing_points(mesh: &Mesh, light: DVec3) -> Vec<DVec3> {
    let p = marker::paper_half_side(MARKER_SIZE);
    let mut points =
        vec![DVec3::new(-p, -p, 0.0), DVec3::new(p, -p, 0.0), DVec3::new(p, p, 0.0), DVec3::new(-p, p, 0.0)];
    points.extend(mesh.vertices.iter().copied());
    points.extend(
        mesh.vertices.iter().map(|v| DVec3::new(v.x - v.z / light.z * light.x, v.y - v.z / light.z * light.y, 0.0)),
    );
    points
}

/// Draws a camera framing `points` (see the module's constants).
pub(super) fn draw_camera(points: &[DVec3], light: DVec3, options: &SynthOptions, rng: &mut SplitMix64) -> Candidate {
    let (w, h) = (options.width, options.height);
    let (lo, hi) = points.iter().fold((points[0], points[0]), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let center = (lo + hi) * 0.5;
    let radius = points.iter().map(|p| p.distance(center)).fold(0.0, f64::max).max(1e-3);
    let azimuth = rng.range(0.0, 360.0);
    let elevation = rng.range(CAMERA_ELEVATION_DEG.0, CAMERA_ELEVATION_DEG.1);
    let fov_y = rng.range(CAMERA_FOV_Y_DEG.0, CAMERA_FOV_Y_DEG.1);
    let fill = rng.range(CAMERA_FILL.0, CAMERA_FILL.1);
    let roll = rng.range(-CAMERA_ROLL_DEG, CAMERA_ROLL_DEG);
    let half_y = (fov_y / 2.0).to_radians();
    let half_x = (half_y.tan() * w as f64 / h as f64).atan();
    let half = half_x.min(half_y);
    let distance = radius / (fill * half).sin();
    // Aim off center by up to half the slack the fill leaves.
    let slack = (distance * half.sin() - radius).max(0.0) * 0.5;
    let (ja, jr) = (rng.range(0.0, std::f64::consts::TAU), slack * rng.unit().sqrt());
    let target = center + DVec3::new(ja.cos() * jr, ja.sin() * jr, 0.0);
    let eye = target + from_azimuth_elevation(azimuth, elevation) * distance;
    let k = Camera::k_from_fov_y(fov_y, w, h);
    let mut camera = Camera::look_at(eye, target, k, w, h);
    let turn = DMat3::from_rotation_z(roll.to_radians());
    camera.r = turn * camera.r;
    camera.t = turn * camera.t;
    let (caz, cel) = azimuth_elevation_deg(eye);
    let record = CameraRecord {
        distance: eye.length(),
        azimuth_deg: caz,
        elevation_deg: cel,
        roll_deg: roll,
        fov_y_deg: fov_y,
        eye: eye.to_array(),
        target: target.to_array(),
    };
    Candidate { camera, light, record, region: [0.0; 4] }
}

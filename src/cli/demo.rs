//! `umbra make-demo DIR`: writes the bundled demo scene (assets/demo): a cube on the marker, a
//! known light, the frame without and with the object, the exact visible-shadow mask and a soft,
//! noisy mask like a shadow estimator's. Deterministic, so the assets can be rebuilt.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use glam::DVec3;
use image::{GrayImage, Luma};

use umbra::base::mat3_rows;
use umbra::base::write_atomic;
use umbra::render::{render_frame, FrameStyle};
use umbra::scene::camera::Camera;
use umbra::scene::object::box_mesh;
use umbra::shadow::CpuScorer;

#[derive(Debug, Args)]
pub struct MakeDemoArgs {
    /// Folder to write scene.toml and its images into.
    pub out: PathBuf,
}

fn png(img: &image::DynamicImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)?;
    Ok(out.into_inner())
}

/// Direction from azimuth and elevation in degrees.
fn from_az_el(az: f64, el: f64) -> DVec3 {
    let (a, e) = (az.to_radians(), el.to_radians());
    DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

pub fn run(args: MakeDemoArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)?;
    let (w, h) = (640u32, 480u32);
    let eye = from_az_el(-65.0, 38.0) * 6.0;
    let camera = Camera::look_at(eye, DVec3::new(0.4, -0.3, 0.2), Camera::k_from_fov_y(40.0, w, h), w, h);
    let light = from_az_el(35.0, 42.0);
    let mesh = box_mesh(DVec3::ONE);

    let frame =
        render_frame(&camera, &mesh, FrameStyle { with_object: false, marker_size: 1.0, light, sun_radius_deg: None });
    let with_object =
        render_frame(&camera, &mesh, FrameStyle { with_object: true, marker_size: 1.0, light, sun_radius_deg: None });
    let shadow = CpuScorer::new(&camera, &mesh, &vec![false; (w * h) as usize]).visible_shadow(light);
    let exact = GrayImage::from_fn(w, h, |x, y| Luma([if shadow[(y * w + x) as usize] { 255 } else { 0 }]));
    // An estimator-like mask: soft edges, and a dim false blob the preprocessing must drop.
    let blurred = image::imageops::blur(&exact, 3.0);
    let soft = GrayImage::from_fn(w, h, |x, y| {
        let blob = {
            let (dx, dy) = (x as f64 - 90.0, y as f64 - 400.0);
            if dx * dx + dy * dy < 900.0 {
                120.0
            } else {
                0.0
            }
        };
        Luma([(blurred.get_pixel(x, y).0[0] as f64 * 0.9).max(blob) as u8])
    });

    let out = &args.out;
    write_atomic(&out.join("frame.png"), &png(&frame.into())?)?;
    write_atomic(&out.join("frame_with_object.png"), &png(&with_object.into())?)?;
    write_atomic(&out.join("mask.png"), &png(&exact.into())?)?;
    write_atomic(&out.join("mask_soft.png"), &png(&soft.into())?)?;

    let row = |r: [f64; 3]| format!("[{:.12}, {:.12}, {:.12}]", r[0], r[1], r[2]);
    let k = mat3_rows(camera.k);
    let rot = mat3_rows(camera.r);
    let toml = format!(
        r#"# The umbra demo scene, written by `umbra make-demo` (deterministic).
# A unit cube on a 1-unit marker, lit from azimuth 35°, elevation 42°.

[camera]
image_size = [{w}, {h}]
transfer = "linear"                # umbra's renderer writes linear values
K = [{}, {}, {}]
R = [{}, {}, {}]
t = {}

[marker]
size = 1.0

[object]
kind = "box"
size = [1.0, 1.0, 1.0]

[inputs]
mask = "mask.png"
frame = "frame.png"
frame_with_object = "frame_with_object.png"

[inputs.masks]
gt = "mask.png"
soft = "mask_soft.png"

[truth]
light = {}
kind = "gt"
"#,
        row(k[0]),
        row(k[1]),
        row(k[2]),
        row(rot[0]),
        row(rot[1]),
        row(rot[2]),
        row(camera.t.to_array()),
        row(light.to_array())
    );
    write_atomic(&out.join("scene.toml"), toml.as_bytes())?;
    println!("wrote the demo scene to {}", out.join("scene.toml").display());
    Ok(())
}

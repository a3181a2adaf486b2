//! The scene file of a synthetic scene (`scene.toml`, docs/formats.md's format): its text, with
//! comments above `[camera]` that say how the scene was drawn and what each error model did.

use super::draw::{Candidate, Draw};
use super::errors::ErrorModel;
use super::marker;
use super::options::{ObjectKind, SynthOptions, CROP_SIZE, MARKER_SIZE};
use crate::base::{azimuth_elevation_deg, mat3_rows};

/// A mask's file name.
pub(super) fn mask_file(name: &str) -> String {
    if name == "gt" {
        "mask.png".to_string()
    } else {
        format!("mask_{name}.png")
    }
}

/// The scene file's text.
pub(super) fn scene_toml(
    draw: &Draw,
    cand: &Candidate,
    options: &SynthOptions,
    models: &[(ErrorModel, f64)],
) -> String {
    let k = mat3_rows(cand.camera.k);
    let r = mat3_rows(cand.camera.r);
    let (az, el) = azimuth_elevation_deg(cand.light);
    let o = &draw.object;
    let mut object = format!(
        "kind = \"{}\"\n",
        match o.kind {
            ObjectKind::Cube | ObjectKind::Box => "box",
            ObjectKind::Cylinder => "cylinder",
            ObjectKind::Sphere => "sphere",
            ObjectKind::Gltf => "gltf",
        }
    );
    if let Some(s) = o.size {
        object += &format!("size = {}\n", vec3(s));
    }
    if let Some(v) = o.radius {
        object += &format!("radius = {}\n", num(v));
    }
    if let Some(v) = o.height {
        object += &format!("height = {}\n", num(v));
    }
    if let Some(p) = &o.path {
        object += &format!("path = \"{p}\"\n");
    }
    object += &format!("yaw_deg = {}\n", num(o.yaw_deg));

    let mut mask_lines = String::from("gt = \"mask.png\"\n");
    let mut model_notes = String::new();
    for (model, t) in models {
        let name = model.name();
        mask_lines += &format!("\"{name}\" = \"{}\"\n", mask_file(&name));
        let what = match model {
            ErrorModel::Rotated { delta_deg } => format!(
                "turned {:.1}° {} about the base center",
                delta_deg.abs(),
                if *delta_deg < 0.0 { "clockwise" } else { "counter-clockwise" }
            ),
            ErrorModel::Scaled { factor } => format!("length × {factor} along the shadow direction"),
            ErrorModel::Soft { sigma_px, .. } => format!("blurred σ = {sigma_px} px, dimmed, noisy"),
            ErrorModel::Blobs { count, .. } => format!("{count} disks added on the outline"),
            ErrorModel::Holes { count, .. } => format!("up to {count} interior holes"),
            ErrorModel::Missing { .. } => "far end cut off".to_string(),
            ErrorModel::Exact => String::new(),
        };
        model_notes += &format!("#   {name}: {what} (severity {t})\n");
    }
    let region = if options.crop256 {
        let [x, y, w, h] = cand.region;
        format!(
            "mask_region = [{}, {}, {}, {}]   # masks are {CROP_SIZE} × {CROP_SIZE} over this square of the frame\n",
            num(x),
            num(y),
            num(w),
            num(h)
        )
    } else {
        String::new()
    };
    let c = &cand.record;
    format!(
        r#"# {name}: a synthetic scene written by `umbra synth` (seed {seed}); regenerate, don't edit.
# Light: azimuth {az:.2}°, elevation {el:.2}°. Camera: {dist:.3} from the marker, azimuth {caz:.1}°,
# elevation {cel:.1}°, roll {roll:.1}°, vertical field of view {fov:.1}°. Ground: {ground}.
# Masks other than gt imitate a shadow estimator's failures (src/synth/errors.rs):
{model_notes}
[camera]
image_size = [{w}, {h}]
K = [{k0}, {k1}, {k2}]
R = [{r0}, {r1}, {r2}]
t = {t}

[marker]
size = {size}
family = "{family}"
id = {id}

[object]
{object}
[inputs]
mask = "mask.png"
{region}frame = "frame.png"
frame_with_object = "frame_with_object.png"

[inputs.masks]
{mask_lines}
[truth]
light = {light}
kind = "gt"
"#,
        name = draw.name,
        seed = options.seed,
        dist = c.distance,
        caz = c.azimuth_deg,
        cel = c.elevation_deg,
        roll = c.roll_deg,
        fov = c.fov_y_deg,
        ground = draw.ground.name(),
        w = cand.camera.width,
        h = cand.camera.height,
        k0 = vec3(k[0]),
        k1 = vec3(k[1]),
        k2 = vec3(k[2]),
        r0 = vec3(r[0]),
        r1 = vec3(r[1]),
        r2 = vec3(r[2]),
        t = vec3(cand.camera.t.to_array()),
        size = num(MARKER_SIZE),
        family = marker::FAMILY,
        id = draw.tag.id,
        light = vec3(cand.light.to_array()),
    )
}

/// A TOML float that reads back as the same f64 (Rust's shortest round-trip form).
fn num(v: f64) -> String {
    let s = format!("{v:?}");
    if s == "-0.0" {
        "0.0".to_string()
    } else {
        s
    }
}

fn vec3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

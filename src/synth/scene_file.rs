//! The scene file of a synthetic scene (`scene.toml`, docs/formats.md's format), built as a
//! TOML document with toml_edit, so every string (names, paths) is quoted and escaped as TOML
//! requires. Comments above `[camera]` say how the scene was drawn and what each error model
//! did, and one after `mask_region` (with `--crop256`) says what it is. Layout, key order and
//! the text of numbers are those the scene files have always had.

use toml_edit::{value, Array, DocumentMut, Item, Key, Table, Value};

use super::draw::{Candidate, Draw};
use super::errors::ErrorModel;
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

/// The scene file's text: `[camera]` (with its pose, so no marker detection is needed),
/// `[marker]`, `[object]`, `[inputs]` with `[inputs.masks]` (the ground truth and every error
/// model's mask), and `[truth]` (the light).
pub(super) fn scene_toml(
    draw: &Draw,
    cand: &Candidate,
    options: &SynthOptions,
    models: &[(ErrorModel, f64)],
) -> String {
    let mut camera = Table::new();
    camera.decor_mut().set_prefix(header_comment(draw, cand, options, models));
    let image_size = [cand.camera.width, cand.camera.height].map(i64::from);
    camera.insert("image_size", value(Array::from_iter(image_size)));
    camera.insert("K", value(rows(mat3_rows(cand.camera.k))));
    camera.insert("R", value(rows(mat3_rows(cand.camera.r))));
    camera.insert("t", value(floats(cand.camera.t.to_array())));
    // The frames are stored sRGB-encoded, as a camera stores them (the marker's edges and the
    // photo masks are measured after decoding).
    camera.insert("transfer", value("srgb"));

    let mut marker = Table::new();
    marker.insert("size", value(float(MARKER_SIZE)));
    marker.insert("family", value(super::marker::FAMILY));
    marker.insert("id", value(i64::from(draw.tag.id)));

    let o = &draw.object;
    let mut object = Table::new();
    let kind = match o.kind {
        ObjectKind::Cube | ObjectKind::Box => "box",
        ObjectKind::Cylinder => "cylinder",
        ObjectKind::Sphere => "sphere",
        ObjectKind::Gltf => "gltf",
    };
    object.insert("kind", value(kind));
    if let Some(s) = o.size {
        object.insert("size", value(floats(s)));
    }
    if let Some(v) = o.radius {
        object.insert("radius", value(float(v)));
    }
    if let Some(v) = o.height {
        object.insert("height", value(float(v)));
    }
    if let Some(p) = &o.path {
        object.insert("path", value(p.as_str()));
    }
    object.insert("yaw_deg", value(float(o.yaw_deg)));

    let mut inputs = Table::new();
    inputs.insert("mask", value("mask.png"));
    if options.crop256 {
        let mut region = floats(cand.region);
        region
            .decor_mut()
            .set_suffix(format!("   # masks are {CROP_SIZE} × {CROP_SIZE} over this square of the frame"));
        inputs.insert("mask_region", value(region));
    }
    inputs.insert("frame", value("frame.png"));
    inputs.insert("frame_with_object", value("frame_with_object.png"));
    let mut masks = Table::new();
    masks.insert("gt", value("mask.png"));
    for (model, _) in models {
        let name = model.name();
        masks.insert_formatted(&quoted_key(&name), value(mask_file(&name)));
    }
    inputs.insert("masks", Item::Table(masks));
    if !options.photos.is_empty() {
        // [inputs.photos.NAME] for each variant (no [inputs.photos] header of its own).
        let mut photos = Table::new();
        photos.set_implicit(true);
        for kind in &options.photos {
            let (photo, frame, transfer) = kind.files();
            let mut t = Table::new();
            t.insert("frame_with_object", value(photo));
            if let Some(f) = frame {
                t.insert("frame", value(f));
            }
            if let Some(tr) = transfer {
                t.insert("transfer", value(transfer_name(tr)));
            }
            photos.insert(kind.name(), Item::Table(t));
        }
        inputs.insert("photos", Item::Table(photos));
    }

    let mut truth = Table::new();
    truth.insert("light", value(floats(cand.light.to_array())));
    truth.insert("kind", value("gt"));

    let mut doc = DocumentMut::new();
    for (name, table) in
        [("camera", camera), ("marker", marker), ("object", object), ("inputs", inputs), ("truth", truth)]
    {
        doc.insert(name, Item::Table(table));
    }
    doc.to_string()
}

/// The comment lines above `[camera]`, then the blank line before it: the scene's name and
/// seed, how light and camera were drawn, the ground, and what each error model did.
fn header_comment(draw: &Draw, cand: &Candidate, options: &SynthOptions, models: &[(ErrorModel, f64)]) -> String {
    let (az, el) = azimuth_elevation_deg(cand.light);
    let c = &cand.record;
    let mut text = format!(
        "# {name}: a synthetic scene written by `umbra synth` (seed {seed}); regenerate, don't edit.
# Light: azimuth {az:.2}°, elevation {el:.2}°. Camera: {dist:.3} from the marker, azimuth {caz:.1}°,
# elevation {cel:.1}°, roll {roll:.1}°, vertical field of view {fov:.1}°. Ground: {ground}.
# Masks other than gt imitate a shadow estimator's failures (src/synth/errors.rs):
",
        name = draw.name,
        seed = options.seed,
        dist = c.distance,
        caz = c.azimuth_deg,
        cel = c.elevation_deg,
        roll = c.roll_deg,
        fov = c.fov_y_deg,
        ground = draw.ground.name(),
    );
    for (model, t) in models {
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
            ErrorModel::Network { delta_deg, factor, blob_fraction, missing_fraction } => format!(
                "turned {:.1}° {}, length × {factor}, {:.0} % added in 2 disks, {:.0} % cut off the far end",
                delta_deg.abs(),
                if *delta_deg < 0.0 { "clockwise" } else { "counter-clockwise" },
                blob_fraction * 100.0,
                missing_fraction * 100.0
            ),
            ErrorModel::Dilated { px } if *px < 0.0 => format!("eroded by {} px", -px),
            ErrorModel::Dilated { px } => format!("dilated by {px} px"),
            ErrorModel::Exact => String::new(),
        };
        text += &format!("#   {}: {what} (severity {t})\n", model.name());
    }
    if !options.photos.is_empty() {
        let names: Vec<&str> = options.photos.iter().map(|k| k.name()).collect();
        text += "# Photo variants ([inputs.photos], --mask photo:NAME; the models in src/synth/photos.rs, what\n";
        text += &format!("# each drew in set.json): {}\n", names.join(", "));
    }
    text + "\n"
}

/// `[camera] transfer`'s spelling of a transfer.
fn transfer_name(t: crate::base::images::Transfer) -> &'static str {
    match t {
        crate::base::images::Transfer::Srgb => "srgb",
        crate::base::images::Transfer::Linear => "linear",
    }
}

/// A TOML float that reads back as the same f64, in Rust's shortest round-trip form (`{:?}`:
/// 1e-7, not toml_edit's 0.0000001), −0 written as 0.0. toml_edit keeps a value's text as
/// given, so the float is handed to it as that text.
fn float(v: f64) -> Value {
    let text = format!("{v:?}");
    let text = if text == "-0.0" { "0.0".to_string() } else { text };
    text.parse().unwrap_or_else(|_| Value::from(v)) // only NaN and infinities fail, toml_edit spells them
}

/// An inline array of floats.
fn floats<const N: usize>(values: [f64; N]) -> Value {
    Array::from_iter(values.map(float)).into()
}

/// A 3 × 3 matrix as an array of its rows.
fn rows(m: [[f64; 3]; 3]) -> Value {
    Array::from_iter(m.map(floats)).into()
}

/// `name` as a quoted key (`"scaled_1.25" = …`), as the scene files have always written the error
/// models' names even where a bare key would do: the name as a TOML string is a quoted key.
fn quoted_key(name: &str) -> Key {
    Value::from(name).to_string().parse().unwrap_or_else(|_| Key::new(name))
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::super::draw::{draw_camera, framing_points, scene_rng};
    use super::super::objects::{l_block_mesh, L_BLOCK_GLTF};
    use super::*;
    use crate::scene::Shape;

    /// Floats are written as before toml_edit wrote the file, and the error models' names
    /// stay quoted keys.
    #[test]
    fn floats_keep_the_shortest_round_trip_form() {
        assert_eq!(
            floats([1e-7, -0.0, 1.0, 1e16, 0.1 + 0.2]).to_string(),
            "[1e-7, 0.0, 1.0, 1e16, 0.30000000000000004]"
        );
        assert_eq!(quoted_key("scaled_1.25").to_string(), r#""scaled_1.25""#);
        assert_eq!(quoted_key("soft_3px").to_string(), r#""soft_3px""#);
    }

    /// A scene whose glTF path holds quotes (both kinds) and backslashes: the file must read
    /// back with the path as written, and the object must load from it.
    #[test]
    fn a_path_with_quotes_and_backslashes_round_trips() {
        let odd = r#"a "quoted" 'odd' \ folder\l_block.gltf"#;
        let dir = tempfile::tempdir().expect("temporary folder");
        std::fs::write(dir.path().join(odd), L_BLOCK_GLTF).expect("write the glTF");

        let options = SynthOptions { crop256: true, objects: vec![ObjectKind::Gltf], ..SynthOptions::default() };
        let root = scene_rng(options.seed, 0);
        let mut draw = Draw::random(&options, 0, &root).expect("draw");
        draw.object.path = Some(odd.to_string());
        let light = DVec3::new(0.3, -0.2, 0.9).normalize();
        let points = framing_points(&l_block_mesh(), light);
        let mut cand = draw_camera(&points, light, &options, &mut root.fork("camera"));
        cand.region = [80.0, 0.0, 480.0, 480.0];
        let models = options.error_models(draw.clockwise);
        let text = scene_toml(&draw, &cand, &options, &models);

        let file = dir.path().join("scene.toml");
        let scene = crate::pipeline::scene_from_toml_str(&text, &file).expect("the scene reads back");
        assert_eq!(scene.object.shape, Shape::Gltf { path: dir.path().join(odd) });
        assert_eq!(scene.inputs.masks.len(), models.len() + 1);
        assert_eq!(scene.inputs.mask_region, Some(cand.region));
    }
}

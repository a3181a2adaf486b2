//! Tests of loading a scene file: parsing and validation (`scene`), the `[search]` checks
//! (`search`) and the pose (`pose`), each failure named by file and field.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};

use crate::error::{Error, Result};
use crate::scene::*;

/// The example scene of docs/conventions.md, with the commented-out lines left out.
const EXAMPLE: &str = r#"
[camera]
image_size = [256, 256]            # width, height of the image that K refers to (= the mask's size)
K = [[483.149, 0, 126.268], [0, 483.149, 128.863], [0, 0, 1]]
R = [[0.894427, 0.447214, 0.0], [0.249136, -0.498273, -0.830455], [-0.371391, 0.742781, -0.557086]]
t = [-0.447214, 0.498273, 10.027548]   # R, t: marker -> camera; omit both to detect the marker

[marker]
size = 1.0                         # side of the marker's outer black square, scene units

[object]
kind = "box"                       # box | cylinder | sphere | gltf
size = [1.0, 1.0, 1.0]             # box: extents along x, y, z

[inputs]
mask = "mask.png"                  # the mask an estimate uses by default (gray or binary)

[truth]                            # optional
light = [-0.408248, -0.408248, 0.816497]   # marker frame, toward the light
kind = "gt"                        # "gt" (known) or "egt" (annotated by hand)

[search]                           # optional; these are the defaults
alpha_deg = 30
r = 3
s = 3
m = 129
n = 513
"#;

fn scene_path() -> PathBuf {
    PathBuf::from("scenes/demo/scene.toml")
}

fn load(text: &str) -> Result<Scene> {
    super::scene_from_toml_str(text, &scene_path())
}

/// Replaces the line of `EXAMPLE` that starts with `key` (the first one after `[section]`) by
/// `line`, or deletes it when `line` is empty.
fn edit(section: &str, key: &str, line: &str) -> String {
    let mut out = Vec::new();
    let mut current = String::new();
    let mut done = false;
    for l in EXAMPLE.lines() {
        if l.starts_with('[') {
            current = l.split(']').next().unwrap_or("").trim_start_matches('[').to_string();
        }
        if !done && current == section && l.split('=').next().map(str::trim) == Some(key) {
            done = true;
            if !line.is_empty() {
                out.push(line.to_string());
            }
            continue;
        }
        out.push(l.to_string());
    }
    assert!(done, "no {section}.{key} in the example");
    out.join("\n")
}

/// Asserts that `text` fails with an input error whose message names `field`, and returns
/// the message.
#[track_caller]
fn assert_input_error(text: &str, field: &str) -> String {
    match load(text) {
        Ok(_) => panic!("expected an error naming {field}"),
        Err(e) => {
            let message = e.to_string();
            assert!(matches!(e, Error::Input { .. }), "not an input error: {message}");
            assert!(message.contains(field), "{message:?} does not name {field}");
            assert!(message.contains("scene.toml"), "{message:?} does not name the file");
            message
        }
    }
}

fn max_abs(m: DMat3) -> f64 {
    m.to_cols_array().iter().fold(0.0, |a, x| a.max(x.abs()))
}

#[test]
fn the_design_example_loads() {
    let scene = load(EXAMPLE).expect("the example is valid");
    let cam = scene.camera;
    assert_eq!((cam.width, cam.height), (256, 256));
    assert_eq!(crate::base::mat3_rows(cam.k), [[483.149, 0.0, 126.268], [0.0, 483.149, 128.863], [0.0, 0.0, 1.0]]);
    assert!(max_abs(cam.r.transpose() * cam.r - DMat3::IDENTITY) < 1e-12);
    assert!((cam.r.determinant() - 1.0).abs() < 1e-12);
    let given = crate::base::mat3_from_rows([
        [0.894427, 0.447214, 0.0],
        [0.249136, -0.498273, -0.830455],
        [-0.371391, 0.742781, -0.557086],
    ]);
    assert!(max_abs(cam.r - given) < 1e-5, "orthonormalizing moved R too far");
    assert_eq!(cam.t, DVec3::new(-0.447214, 0.498273, 10.027548));
    assert!(cam.center().z > 0.0);

    assert_eq!(
        scene.marker,
        Marker {
            size: 1.0,
            family: None,
            id: None,
            corners: None,
            orientation: MarkerOrientation::AprilTag,
            pattern: None
        }
    );
    assert_eq!(scene.object.shape, Shape::Box { size: DVec3::ONE });
    assert_eq!(scene.mesh.vertices.len(), 8);
    assert_eq!(scene.mesh.triangles.len(), 12);

    assert_eq!(scene.path, scene_path());
    assert_eq!(scene.dir, Path::new("scenes/demo"));
    assert_eq!(scene.inputs.mask.as_deref(), Some(Path::new("scenes/demo/mask.png")));
    assert!(scene.inputs.masks.is_empty());
    assert!(!scene.inputs.mask_black);
    assert_eq!(scene.inputs.mask_region, None);

    let truth = scene.truth.expect("the example has a truth");
    assert_eq!(truth.kind, TruthKind::Gt);
    assert!((truth.light.length() - 1.0).abs() < 1e-15);
    assert!((truth.light - DVec3::new(-1.0, -1.0, 2.0).normalize()).length() < 1e-6);

    assert_eq!(
        scene.search,
        SearchSection { method: None, alpha_deg: Some(30.0), r: Some(3), s: Some(3), m: Some(129), n: Some(513) }
    );
}

#[test]
fn the_design_example_loads_from_a_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, EXAMPLE).expect("write");
    let scene = super::load_scene(&path).expect("loads");
    assert_eq!(scene.dir, dir.path());
    assert_eq!(scene.inputs.mask, Some(dir.path().join("mask.png")));
}

#[test]
fn a_missing_scene_file_is_a_read_error() {
    let err = super::load_scene(Path::new("/nonexistent/scene.toml")).unwrap_err();
    assert!(matches!(err, Error::Read { .. }), "{err}");
    assert!(err.is_input_error());
}

#[test]
fn optional_sections_and_fields_may_be_left_out() {
    let text = EXAMPLE.split("[truth]").next().unwrap_or("");
    let scene = load(text).expect("valid without truth and search");
    assert!(scene.truth.is_none());
    assert_eq!(scene.search, SearchSection::default());
}

#[test]
fn fov_puts_the_principal_point_at_the_image_center() {
    let text = edit("camera", "K", "fov_y_deg = 90").replace("[256, 256]", "[320, 240]");
    let cam = load(&text).expect("valid").camera;
    let k = crate::base::mat3_rows(cam.k);
    assert!((k[0][0] - 120.0).abs() < 1e-9 && (k[1][1] - 120.0).abs() < 1e-9);
    assert_eq!((k[0][2], k[1][2]), (160.0, 120.0));
    assert_eq!(k[2], [0.0, 0.0, 1.0]);
}

#[test]
fn inputs_are_resolved_and_masks_ordered_by_name() {
    let text = edit(
        "inputs",
        "mask",
        "mask = \"m/gt.png\"\nmask_region = [10, 20, 100, 50]\nmask_polarity = \"black\"\nframe = \"frame.png\"\n\
         frame_with_object = \"real.png\"\n[inputs.masks]\nzeta = \"z.png\"\ngt = \"m/gt.png\"\nalpha = \"a.png\"",
    );
    let scene = load(&text).expect("valid");
    let inputs = &scene.inputs;
    let names: Vec<&str> = inputs.masks.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["alpha", "gt", "zeta"]);
    assert_eq!(inputs.masks[2].1, Path::new("scenes/demo/z.png"));
    assert_eq!(inputs.mask_region, Some([10.0, 20.0, 100.0, 50.0]));
    assert!(inputs.mask_black);
    assert_eq!(inputs.frame.as_deref(), Some(Path::new("scenes/demo/frame.png")));
    assert_eq!(inputs.frame_with_object.as_deref(), Some(Path::new("scenes/demo/real.png")));

    // The default mask shows the name it is listed under.
    assert_eq!(scene.mask_path(None).expect("default"), ("gt".to_string(), PathBuf::from("scenes/demo/m/gt.png")));
    assert_eq!(scene.mask_path(Some("zeta")).expect("named"), ("zeta".to_string(), PathBuf::from("scenes/demo/z.png")));
}

#[test]
fn mask_path_falls_back_to_an_existing_file_then_fails_with_the_known_names() {
    let scene = load(EXAMPLE).expect("valid");
    assert_eq!(scene.mask_path(None).expect("default"), ("mask".to_string(), PathBuf::from("scenes/demo/mask.png")));

    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("other.png");
    std::fs::write(&file, b"").expect("write");
    let given = file.to_string_lossy().into_owned();
    assert_eq!(scene.mask_path(Some(&given)).expect("a path"), (given.clone(), file));

    let text = edit("inputs", "mask", "mask = \"mask.png\"\n[inputs.masks]\nb = \"b.png\"\na = \"a.png\"");
    let scene = load(&text).expect("valid");
    let err = scene.mask_path(Some("nope")).unwrap_err().to_string();
    assert!(err.contains("--mask"), "{err}");
    assert!(err.contains("no mask named nope in [inputs.masks] (known: a, b) and no such file"), "{err}");
}

#[test]
fn primitives_in_scene_files() {
    let cylinder = edit("object", "size", "radius = 0.5\nheight = 2\nposition = [1, 2]\nyaw_deg = 30")
        .replace("kind = \"box\"", "kind = \"cylinder\"");
    let scene = load(&cylinder).expect("valid");
    assert_eq!(scene.object.shape, Shape::Cylinder { radius: 0.5, height: 2.0 });
    assert_eq!(scene.object.yaw_deg, 30.0);
    let (lo, hi) = scene.mesh.bounds().expect("vertices");
    assert!((lo.z, hi.z) == (0.0, 2.0));
    assert!(((lo + hi) * 0.5 - DVec3::new(1.0, 2.0, 1.0)).length() < 1e-3);

    let sphere = edit("object", "size", "radius = 0.25").replace("kind = \"box\"", "kind = \"sphere\"");
    assert_eq!(load(&sphere).expect("valid").object.shape, Shape::Sphere { radius: 0.25 });
}

#[test]
fn a_gltf_object_is_loaded_relative_to_the_scene_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::create_dir(dir.path().join("models")).expect("mkdir");
    let mesh = object::box_mesh(DVec3::new(1.0, 2.0, 3.0));
    object::write_gltf(&mesh, &dir.path().join("models/box.gltf")).expect("write");
    let text = edit("object", "size", "path = \"models/box.gltf\"").replace("kind = \"box\"", "kind = \"gltf\"");
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, &text).expect("write");
    let scene = super::load_scene(&path).expect("valid");
    assert_eq!(scene.object.shape, Shape::Gltf { path: dir.path().join("models/box.gltf") });
    assert_eq!(scene.mesh.bounds(), mesh.bounds());

    std::fs::write(dir.path().join("models/box.gltf"), "{ not json").expect("write");
    let err = super::load_scene(&path).unwrap_err().to_string();
    assert!(err.contains("object.path") && err.contains("box.gltf"), "{err}");
    std::fs::remove_file(dir.path().join("models/box.gltf")).expect("rm");
    let err = super::load_scene(&path).unwrap_err().to_string();
    assert!(err.contains("object.path") && err.contains("cannot read"), "{err}");
}

// ---- Validation: every failure names its field. ----

#[test]
fn toml_syntax_errors_give_line_and_column() {
    let message = assert_input_error(&EXAMPLE.replace("size = 1.0 ", "size = = 1.0"), "toml");
    assert!(message.contains("line 9, column"), "{message}");
}

#[test]
fn unknown_keys_and_sections_are_errors() {
    assert_input_error(&edit("search", "alpha_deg", "alpha = 30"), "search.alpha");
    let message = assert_input_error(&edit("camera", "t", "t = [0, 0, 1]\nfocal = 3"), "camera.focal");
    assert!(message.contains("unknown field"), "{message}");
    assert_input_error(&format!("{EXAMPLE}\n[lights]\nsun = 1"), "lights");
    assert_input_error(&format!("{EXAMPLE}\n[inputs.masks]\ngt = 3"), "inputs.masks");
}

#[test]
fn wrong_types_name_the_key() {
    assert_input_error(&edit("marker", "size", "size = \"big\""), "marker.size");
    assert_input_error(&edit("camera", "K", "K = [[1, 0, 0], [0, 1, 0]]"), "camera.K");
    assert_input_error(&edit("object", "kind", "kind = \"cube\""), "object.kind");
    assert_input_error(&edit("truth", "kind", "kind = \"measured\""), "truth.kind");
    assert_input_error(&edit("inputs", "mask", "mask = \"m.png\"\nmask_polarity = \"grey\""), "inputs.mask_polarity");
}

#[test]
fn camera_validation() {
    assert_input_error(&edit("camera", "image_size", "image_size = [0, 256]"), "camera.image_size");
    assert_input_error(&edit("camera", "image_size", "image_size = [-3, 256]"), "camera.image_size");
    assert_input_error(&edit("camera", "image_size", ""), "camera.image_size");
    let bottom =
        assert_input_error(&edit("camera", "K", "K = [[483, 0, 126], [0, 483, 128], [0, 0.1, 1]]"), "camera.K");
    assert!(bottom.contains("[0, 0, 1]"), "{bottom}");
    assert_input_error(&edit("camera", "K", "K = [[-483, 0, 126], [0, 483, 128], [0, 0, 1]]"), "camera.K");
    assert_input_error(&edit("camera", "K", "K = [[nan, 0, 126], [0, 483, 128], [0, 0, 1]]"), "camera.K");
    assert_input_error(&edit("camera", "K", ""), "camera.K");
    assert_input_error(
        &edit("camera", "K", "K = [[483, 0, 126], [0, 483, 128], [0, 0, 1]]\nfov_y_deg = 40"),
        "camera.K",
    );
    assert_input_error(&edit("camera", "K", "fov_y_deg = 180"), "camera.fov_y_deg");
    // Skew is accepted.
    load(&edit("camera", "K", "K = [[483, 2, 126], [0, 483, 128], [0, 0, 1]]")).expect("skew is fine");

    let bad_r = assert_input_error(&edit("camera", "R", "R = [[1, 0.01, 0], [0, 1, 0], [0, 0, 1]]"), "camera.R");
    assert!(bad_r.contains("not a rotation"), "{bad_r}");
    // A reflection is orthogonal but not a rotation.
    assert_input_error(
        &edit(
            "camera",
            "R",
            "R = [[-0.894427, 0.447214, 0.0], [-0.249136, -0.498273, -0.830455], [0.371391, 0.742781, -0.557086]]",
        ),
        "camera.R",
    );
    assert_input_error(&edit("camera", "t", "t = [0, inf, 10]"), "camera.t");

    let missing_t = assert_input_error(&edit("camera", "t", ""), "camera.t");
    assert!(missing_t.contains("missing"), "{missing_t}");
    assert_input_error(&edit("camera", "R", ""), "camera.R");
    let no_pose =
        assert_input_error(&edit("camera", "R", "").replace("t = [-0.447214, 0.498273, 10.027548]", ""), "camera.R");
    assert!(no_pose.contains("no camera pose: give R and t, [marker] corners, or inputs.frame"), "{no_pose}");

    // Identity R: the camera looks along +z of the marker; with t.z > 0 it sees the plane
    // from below.
    let below = edit("camera", "R", "R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]");
    let message = assert_input_error(&below, "camera.t");
    assert!(message.contains("not above"), "{message}");
    // Above the plane, but looking up, away from the marker: the marker is behind the camera.
    let behind = below.replace("10.027548", "-10");
    let message = assert_input_error(&behind, "camera.t");
    assert!(message.contains("behind"), "{message}");

    // A calibration file that is not there is a read error naming it.
    let missing = load(&edit("camera", "K", "calibration = \"camera.yaml\"")).unwrap_err();
    assert!(matches!(&missing, Error::Read { path, .. } if path.ends_with("camera.yaml")), "{missing}");
    let both = assert_input_error(
        &edit("camera", "K", "K = [[483.149, 0, 126.268], [0, 483.149, 128.863], [0, 0, 1]]\nfov_y_deg = 30"),
        "camera.K",
    );
    assert!(both.contains("not both"), "{both}");
    let distortion = assert_input_error(
        &edit("camera", "t", "t = [-0.447214, 0.498273, 10.027548]\ndistortion = [0.1, 0, 0]"),
        "camera.distortion",
    );
    assert!(distortion.contains("k1, k2, p1, p2"), "{distortion}");
    let scene = load(&edit("camera", "t", "t = [-0.447214, 0.498273, 10.027548]\ndistortion = [0.1, 0, 0, 0, 0]"))
        .expect("distortion is accepted");
    assert_eq!(scene.distortion.map(|d| d.k1), Some(0.1));
    let zero = load(&edit("camera", "t", "t = [-0.447214, 0.498273, 10.027548]\ndistortion = [0, 0, 0, 0]")).unwrap();
    assert!(zero.distortion.is_none(), "all-zero distortion is no distortion");
}

#[test]
fn marker_validation() {
    assert_input_error(&edit("marker", "size", "size = -1"), "marker.size");
    assert_input_error(&edit("marker", "size", "size = 0"), "marker.size");
    assert_input_error(&edit("marker", "size", ""), "marker.size");
    assert_input_error(&edit("marker", "size", "size = 1\ncorners = [[0, 0], [1, 0], [1, 1]]"), "marker.corners");
    let scene = load(&edit(
        "marker",
        "size",
        "size = 2\nfamily = \"tag36h11\"\nid = 7\ncorners = [[0, 0], [1, 0], [1, 1], [0, 1]]",
    ))
    .expect("valid");
    assert_eq!(scene.marker.family.as_deref(), Some("tag36h11"));
    assert_eq!(scene.marker.id, Some(7));
    assert_eq!(scene.marker.corners.map(|c| c.len()), Some(4));
}

#[test]
fn object_validation() {
    assert_input_error(&edit("object", "size", "size = [1, -1, 1]"), "object.size");
    assert_input_error(&edit("object", "size", "size = [1, 1, nan]"), "object.size");
    assert_input_error(&edit("object", "size", ""), "object.size");
    assert_input_error(&edit("object", "kind", ""), "object.kind");
    let cylinder = edit("object", "kind", "kind = \"cylinder\"");
    let missing = assert_input_error(&cylinder.replace("size = [1.0, 1.0, 1.0]", "height = 1"), "object.radius");
    assert!(missing.contains("missing"), "{missing}");
    assert_input_error(&cylinder.replace("size = [1.0, 1.0, 1.0]", "radius = 1"), "object.height");
    assert_input_error(&cylinder.replace("size = [1.0, 1.0, 1.0]", "radius = 0\nheight = 1"), "object.radius");
    assert_input_error(&cylinder, "object.size"); // a box measurement on a cylinder
    let gltf = edit("object", "kind", "kind = \"gltf\"").replace("size = [1.0, 1.0, 1.0]", "");
    assert_input_error(&gltf, "object.path");
    assert_input_error(&edit("object", "size", "size = [1, 1, 1]\nposition = [0, inf]"), "object.position");
}

/// Lengths are metres or strings with a unit, converted on load; a bad unit names its key.
#[test]
fn lengths_take_a_unit() {
    let scene = load(&edit("marker", "size", "size = \"5.3cm\"")).expect("a marker size with a unit");
    assert!((scene.marker.size - 0.053).abs() < 1e-12);
    let text = edit("object", "size", "size = [\"20mm\", \"3cm\", 0.04]\nposition = [\"1cm\", \"-2mm\"]");
    let scene = load(&text).expect("object lengths with units");
    assert_eq!(scene.object.shape, Shape::Box { size: DVec3::new(0.02, 0.03, 0.04) });
    assert!((scene.object.position - glam::DVec2::new(0.01, -0.002)).length() < 1e-12);
    let cylinder = edit("object", "kind", "kind = \"cylinder\"")
        .replace("size = [1.0, 1.0, 1.0]", "radius = \"25 mm\"\nheight = \"0.1m\"");
    match load(&cylinder).expect("a cylinder with units").object.shape {
        Shape::Cylinder { radius, height } => assert!((radius - 0.025).abs() < 1e-12 && (height - 0.1).abs() < 1e-12),
        other => panic!("not a cylinder: {other:?}"),
    }
    let message = assert_input_error(&edit("marker", "size", "size = \"5.3 furlongs\""), "marker.size");
    assert!(message.contains("unknown unit"), "{message}");
    assert_input_error(&edit("marker", "size", "size = \"53\""), "marker.size"); // a string needs its unit
    assert_input_error(&edit("marker", "size", "size = \"-5cm\""), "marker.size");
    let message = assert_input_error(&edit("marker", "size", "size = true"), "marker.size");
    assert!(message.contains("5.3cm"), "the message shows what a length looks like: {message}");
    assert_input_error(&edit("object", "size", "size = [1, \"1ft\", 1]"), "object.size");
    assert_input_error(&edit("object", "size", "size = [1, 1, 1]\nposition = [0, \"x\"]"), "object.position");
}

/// A marker side that looks like a unit slip warns, naming the key and the spelling meant; a
/// plausible one, or one written with its unit in range, does not.
#[test]
fn implausible_sizes_warn_with_the_likely_unit() {
    let codes = |text: &str| {
        let scene = load(text).expect("loads: a warning is not an error");
        scene.warnings.iter().map(|w| (w.code, w.message.clone())).collect::<Vec<_>>()
    };
    assert!(codes(EXAMPLE).is_empty(), "{:?}", codes(EXAMPLE));
    let slip =
        codes(&edit("marker", "size", "size = 53").replace("size = [1.0, 1.0, 1.0]", "size = [0.05, 0.05, 0.05]"));
    assert_eq!(slip.len(), 1, "{slip:?}");
    assert_eq!(slip[0].0, crate::warning::code::IMPLAUSIBLE_SIZE);
    assert!(slip[0].1.contains("marker.size") && slip[0].1.contains("\"53mm\""), "{}", slip[0].1);
    let tiny = codes(
        &edit("marker", "size", "size = 0.001").replace("size = [1.0, 1.0, 1.0]", "size = [0.0005, 0.0005, 0.0005]"),
    );
    assert!(tiny.iter().any(|(_, m)| m.contains("marker.size") && m.contains("1 mm")), "{tiny:?}");
    // The marker in centimetres, the box's bare numbers meant as centimetres too: 5 m of box on a
    // 4 cm marker.
    let mixed = codes(&edit("marker", "size", "size = \"4cm\"").replace("size = [1.0, 1.0, 1.0]", "size = [5, 5, 5]"));
    assert_eq!(mixed.len(), 1, "{mixed:?}");
    assert!(mixed[0].1.contains("object.size") && mixed[0].1.contains("has a unit"), "{}", mixed[0].1);
    assert!(codes(
        &edit("marker", "size", "size = \"53mm\"")
            .replace("size = [1.0, 1.0, 1.0]", "size = [\"5cm\", \"5cm\", \"5cm\"]")
    )
    .is_empty());
}

/// A scene without `[inputs] mask` loads (the pose needs no mask); an estimate then takes the
/// mask from `--mask`, or says both ways to give one.
#[test]
fn a_scene_without_a_mask_loads_and_takes_one_from_the_command_line() {
    let scene = load(&edit("inputs", "mask", "")).expect("no mask is not an error on load");
    assert_eq!(scene.inputs.mask, None);
    let message = scene.mask_path(None).unwrap_err().to_string();
    assert!(message.contains("scene.toml") && message.contains("inputs.mask"), "{message}");
    assert!(message.contains("--mask PATH") && message.contains("[inputs] mask"), "{message}");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mine.png");
    std::fs::write(&file, b"").unwrap();
    let given = file.to_string_lossy().to_string();
    assert_eq!(scene.mask_path(Some(&given)).expect("a path on the command line"), (given.clone(), file));
}

#[test]
fn inputs_validation() {
    assert_input_error(&edit("inputs", "mask", "mask = \"\""), "inputs.mask");
    assert_input_error(&edit("inputs", "mask", "mask = \"m.png\"\nmask_region = [0, 0, 0, 10]"), "inputs.mask_region");
    assert_input_error(
        &edit("inputs", "mask", "mask = \"m.png\"\nmask_region = [0, nan, 5, 10]"),
        "inputs.mask_region",
    );
    // Without [inputs] (a stream's scene: umbra live brings the frames) the scene loads, and
    // what needs a mask says where one goes.
    let streamed = EXAMPLE.replace("[inputs]\nmask = \"mask.png\"", "");
    assert_ne!(streamed, EXAMPLE, "the example has the section");
    let scene = load(&streamed).expect("a scene without [inputs]");
    let e = scene.mask_path(None).expect_err("no mask").to_string();
    assert!(e.contains("--mask PATH") && e.contains("[inputs] mask"), "{e}");
}

#[test]
fn truth_validation() {
    let below = assert_input_error(&edit("truth", "light", "light = [0.5, 0.5, -0.1]"), "truth.light");
    assert!(below.contains("below the marker plane"), "{below}");
    assert_input_error(&edit("truth", "light", "light = [1, 0, 0]"), "truth.light");
    assert_input_error(&edit("truth", "light", "light = [0, 0, 0]"), "truth.light");
    assert_input_error(&edit("truth", "light", "light = [0, nan, 1]"), "truth.light");
    assert_input_error(&edit("truth", "kind", ""), "truth.kind");
    let egt = load(&edit("truth", "kind", "kind = \"egt\"")).expect("valid");
    assert_eq!(egt.truth.map(|t| t.kind), Some(TruthKind::Egt));
}

#[test]
fn search_validation() {
    assert_input_error(&edit("search", "alpha_deg", "alpha_deg = 0"), "search.alpha_deg");
    assert_input_error(&edit("search", "alpha_deg", "alpha_deg = 181"), "search.alpha_deg");
    load(&edit("search", "alpha_deg", "alpha_deg = 180")).expect("180 is allowed");
    assert_input_error(&edit("search", "m", "m = 0"), "search.m");
    assert_input_error(&edit("search", "n", "n = 0"), "search.n");
    assert_input_error(&edit("search", "r", "r = -1"), "search.r");
    let method = assert_input_error(&edit("search", "alpha_deg", "method = \"magic\""), "search.method");
    assert!(method.contains("known: umbra, thesis"), "{method}");
    let scene = load(&edit("search", "alpha_deg", "method = \"thesis\"\nalpha_deg = 5")).expect("valid");
    assert_eq!(scene.search.method.as_deref(), Some("thesis"));
    assert_eq!(scene.search.alpha_deg, Some(5.0));
    let zero = load(&edit("search", "r", "r = 0").replace("s = 3", "s = 0")).expect("r = 0 and s = 0 are allowed");
    assert_eq!((zero.search.r, zero.search.s), (Some(0), Some(0)));
}

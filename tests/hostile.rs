//! Issue 7, item 2: hostile files through the real binary. Each must end in a clear error that
//! names the file and the field, exit status 2, no panic, and nothing written (no result, trace
//! or overlay, no temporary file). Every case runs with both methods. tests/cli.rs covers the
//! first bad inputs (syntax error, unknown key and section, R not orthonormal or a reflection,
//! mask of the wrong size, all-black mask, missing mask, α, m, n, method, truth below the plane,
//! missing radius); these are the rest.

use std::ffi::OsString;
use std::path::Path;
use std::process::Command;

use serde_json::Value;

mod common;
use common::{demo_dir, demo_text, demo_with, TempScene};

const BIN: &str = env!("CARGO_BIN_EXE_umbra");
const SMALL: &[&str] = &["--m", "9", "--n", "17", "--r", "2"];
const METHODS: &[&str] = &["thesis", "umbra"];

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    written: Vec<OsString>,
    json: Option<Value>,
}

fn estimate(scene: &Path, method: &str, extra: &[&str]) -> Outcome {
    let out_dir = tempfile::tempdir().expect("tempdir");
    let json = out_dir.path().join("result.json");
    let mut args: Vec<OsString> = vec!["estimate".into(), scene.into(), "--method".into(), method.into()];
    // umbra's method refuses the thesis's grid flags: the small grid is for the thesis's runs.
    let extra: Vec<&str> = match extra.windows(SMALL.len()).position(|w| w == SMALL) {
        Some(at) if method == "umbra" => extra[..at].iter().chain(&extra[at + SMALL.len()..]).copied().collect(),
        _ => extra.to_vec(),
    };
    args.extend(extra.iter().map(OsString::from));
    for (flag, name) in [("--json", "result.json"), ("--trace", "trace.json"), ("--overlay", "overlay.png")] {
        args.push(flag.into());
        args.push(out_dir.path().join(name).into());
    }
    let out = Command::new(BIN).args(&args).current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("run umbra");
    let written = std::fs::read_dir(out_dir.path()).expect("out dir").map(|e| e.expect("entry").file_name()).collect();
    Outcome {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        written,
        json: std::fs::read_to_string(&json).ok().and_then(|t| serde_json::from_str(&t).ok()),
    }
}

/// Exit status 2, no panic, every needle in stderr, nothing on stdout, nothing written; with
/// both methods.
fn expect_error(scene: &Path, extra: &[&str], needles: &[&str]) -> String {
    let mut stderr = String::new();
    for method in METHODS {
        let run = estimate(scene, method, extra);
        let context = format!(
            "{} --method {method} {extra:?}\nstdout:\n{}\nstderr:\n{}",
            scene.display(),
            run.stdout,
            run.stderr
        );
        assert_eq!(run.code, Some(2), "expected exit status 2: {context}");
        assert!(!run.stderr.contains("panicked"), "panic: {context}");
        for needle in needles {
            assert!(run.stderr.contains(needle), "stderr does not name {needle:?}: {context}");
        }
        assert!(run.stdout.trim().is_empty(), "a summary was printed: {context}");
        assert!(run.written.is_empty(), "files written on bad input: {:?}: {context}", run.written);
        stderr = run.stderr;
    }
    stderr
}

/// The scene text `text` must fail with the needles (the scene file's name among them).
fn expect_scene_error(text: &str, needles: &[&str]) -> String {
    let scene = TempScene::new(text);
    let mut all = vec!["scene.toml"];
    all.extend_from_slice(needles);
    expect_error(&scene.path, SMALL, &all)
}

fn expect_ok(scene: &Path, method: &str) -> Value {
    let run = estimate(scene, method, SMALL);
    assert_eq!(run.code, Some(0), "umbra failed\nstdout:\n{}\nstderr:\n{}", run.stdout, run.stderr);
    run.json.expect("a result file")
}

// ---------------------------------------------------------------------------------------------
// Missing files

#[test]
fn missing_gltf_file() {
    let text = demo_with("kind = \"box\"\nsize = [1.0, 1.0, 1.0]", "kind = \"gltf\"\npath = \"chair.glb\"");
    expect_scene_error(&text, &["object.path", "chair.glb"]);
}

#[test]
fn missing_frame_for_marker_detection() {
    // No R and t: the pose comes from the frame, which is missing.
    let text = demo_text();
    let text: String =
        text.lines().filter(|l| !l.starts_with("R = ") && !l.starts_with("t = ")).collect::<Vec<_>>().join("\n");
    let text = text.replace("frame = \"frame.png\"", "frame = \"nope.png\"");
    let scene = TempScene::new(&text);
    expect_error(&scene.path, SMALL, &["inputs.frame", "nope.png"]);
}

#[test]
fn missing_calibration_file() {
    let text = demo_text();
    let k_line = text.lines().find(|l| l.starts_with("K = ")).unwrap();
    let text = text.replacen(k_line, "calibration = \"camera.yaml\"", 1);
    let scene = TempScene::new(&text);
    expect_error(&scene.path, SMALL, &["camera.yaml"]);
}

#[test]
fn scene_file_is_a_directory_or_binary() {
    let dir = tempfile::tempdir().unwrap();
    expect_error(dir.path(), SMALL, &[&dir.path().display().to_string()]);
    let bin = dir.path().join("scene.toml");
    std::fs::write(&bin, [0xff, 0xfe, 0x00, 0x01, 0x80]).unwrap();
    expect_error(&bin, SMALL, &["scene.toml"]);
}

// ---------------------------------------------------------------------------------------------
// Images

fn demo_mask_bytes() -> Vec<u8> {
    std::fs::read(demo_dir().join("mask.png")).unwrap()
}

#[test]
fn unknown_image_formats() {
    for (name, bytes) in [
        ("mask.txt", b"this is not an image".to_vec()),
        ("mask.gif", b"GIF89a\x01\x00\x01\x00\x00\x00\x00;".to_vec()),
        ("mask.bmp", b"BM\x1e\x00\x00\x00\x00\x00\x00\x00\x1a\x00\x00\x00".to_vec()),
        ("mask.png", b"\x00\x00\x00\x00".to_vec()),
    ] {
        let s = TempScene::with_mask(&format!("bad_{name}"), |p| std::fs::write(p, &bytes).unwrap());
        expect_error(&s.path, SMALL, &[&format!("bad_{name}"), "inputs.mask"]);
    }
}

#[test]
fn truncated_png_and_jpeg() {
    let png = demo_mask_bytes();
    for cut in [8, 33, 100, png.len() / 2, png.len() - 13] {
        let s = TempScene::with_mask("cut.png", |p| std::fs::write(p, &png[..cut]).unwrap());
        expect_error(&s.path, SMALL, &["cut.png", "inputs.mask"]);
    }
    let mask = image::open(demo_dir().join("mask.png")).unwrap().to_luma8();
    let mut jpeg = Vec::new();
    mask.write_to(&mut std::io::Cursor::new(&mut jpeg), image::ImageFormat::Jpeg).unwrap();
    for cut in [3, 20, jpeg.len() / 3] {
        let s = TempScene::with_mask("cut.jpg", |p| std::fs::write(p, &jpeg[..cut]).unwrap());
        expect_error(&s.path, SMALL, &["cut.jpg", "inputs.mask"]);
    }
    // A corrupt byte in the middle of the PNG's image data (the CRC no longer matches).
    let mut bad = png.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0x55;
    let s = TempScene::with_mask("flipped.png", |p| std::fs::write(p, &bad).unwrap());
    expect_error(&s.path, SMALL, &["flipped.png", "inputs.mask"]);
}

#[test]
fn empty_masks() {
    let s = TempScene::with_mask("empty.png", |p| std::fs::write(p, b"").unwrap());
    expect_error(&s.path, SMALL, &["empty.png", "inputs.mask"]);
    // A PNG header saying 0 × 0 pixels.
    let s = TempScene::with_mask("zero.png", |p| std::fs::write(p, png_header(0, 0)).unwrap());
    expect_error(&s.path, SMALL, &["zero.png", "inputs.mask"]);
}

/// CRC-32 (IEEE), for PNG chunks written by hand.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut out = (data.len() as u32).to_be_bytes().to_vec();
    let mut body = kind.to_vec();
    body.extend_from_slice(data);
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc32(&body).to_be_bytes());
    out
}

/// A PNG signature and IHDR for an 8-bit gray image of `w` × `h`, a tiny IDAT and IEND: the
/// header claims the size, the data does not hold it.
fn png_header(w: u32, h: u32) -> Vec<u8> {
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    out.extend(chunk(b"IHDR", &ihdr));
    out.extend(chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]));
    out.extend(chunk(b"IEND", &[]));
    out
}

#[test]
fn images_too_large_to_hold() {
    // Refused from the header, before any pixel is decoded or allocated.
    for (w, h) in [(100_000, 100_000), (2_000_000_000, 2), (7000, 6000)] {
        let s = TempScene::with_mask("huge.png", |p| std::fs::write(p, png_header(w, h)).unwrap());
        let err = expect_error(&s.path, SMALL, &["huge.png", "inputs.mask", "limit", "40000000 pixels"]);
        assert!(err.contains(&format!("{w} × {h}")), "{err}");
    }
    // camera.image_size beyond the limit (the mask would have to match it).
    let text = demo_with("image_size = [640, 480]", "image_size = [100000, 100000]");
    expect_scene_error(&text, &["camera.image_size", "limit"]);
    // A huge frame for marker detection.
    let text: String =
        demo_text().lines().filter(|l| !l.starts_with("R = ") && !l.starts_with("t = ")).collect::<Vec<_>>().join("\n");
    let scene = TempScene::new(&text);
    std::fs::write(scene.file("frame.png"), png_header(60_000, 60_000)).unwrap();
    expect_error(&scene.path, SMALL, &["frame.png", "inputs.frame", "limit"]);
}

#[test]
fn sixteen_bit_rgb_and_rgba_masks_are_accepted_and_converted() {
    let gray = image::open(demo_dir().join("mask.png")).unwrap().to_luma8();
    let reference = {
        let s = TempScene::new(&demo_text());
        expect_ok(&s.path, "thesis")
    };
    let variants: Vec<(&str, image::DynamicImage)> = vec![
        ("mask16.png", image::DynamicImage::ImageLuma8(gray.clone()).into_luma16().into()),
        ("mask_rgb.png", image::DynamicImage::ImageLuma8(gray.clone()).into_rgb8().into()),
        ("mask_rgba.png", image::DynamicImage::ImageLuma8(gray.clone()).into_rgba8().into()),
        ("mask_rgb16.png", image::DynamicImage::ImageLuma8(gray.clone()).into_rgb16().into()),
        ("mask_la.png", image::DynamicImage::ImageLuma8(gray.clone()).into_luma_alpha8().into()),
        ("mask_rgb.jpg", image::DynamicImage::ImageLuma8(gray.clone()).into_rgb8().into()),
    ];
    for (name, img) in variants {
        let s = TempScene::with_mask(name, |p| img.save(p).unwrap());
        let v = expect_ok(&s.path, "thesis");
        if !name.ends_with(".jpg") {
            assert_eq!(v["light"], reference["light"], "{name}: a converted mask gave another light");
            assert_eq!(v["iou"], reference["iou"], "{name}");
        }
        expect_ok(&s.path, "umbra");
    }
}

// ---------------------------------------------------------------------------------------------
// Numbers

const K_LINE: &str = "K = [[659.394580669109,";
const R_LINE: &str = "R = [[0.928144331750,";
const T_LINE: &str = "t = [-0.259591583176,";
const TRUTH_LINE: &str = "light = [0.608748602993,";

#[test]
fn nan_and_infinite_numbers() {
    for bad in ["nan", "inf", "-inf", "+nan"] {
        for (line, to, field) in [
            (K_LINE, format!("K = [[{bad},"), "camera.K"),
            (R_LINE, format!("R = [[{bad},"), "camera.R"),
            (T_LINE, format!("t = [{bad},"), "camera.t"),
            (TRUTH_LINE, format!("light = [{bad},"), "truth.light"),
        ] {
            let err = expect_scene_error(&demo_with(line, &to), &[field]);
            assert!(err.contains("finite"), "{err}");
        }
    }
    // Elsewhere: the marker size, fov, mask_region, position, yaw, alpha.
    for (from, to, field) in [
        ("[marker]\nsize = 1.0", "[marker]\nsize = nan", "marker.size"),
        ("[marker]\nsize = 1.0", "[marker]\nsize = inf", "marker.size"),
        ("size = [1.0, 1.0, 1.0]", "size = [1.0, inf, 1.0]", "object.size"),
        ("size = [1.0, 1.0, 1.0]", "size = [1.0, 1.0, 1.0]\nposition = [nan, 0.0]", "object.position"),
        ("size = [1.0, 1.0, 1.0]", "size = [1.0, 1.0, 1.0]\nyaw_deg = inf", "object.yaw_deg"),
        ("mask = \"mask.png\"", "mask = \"mask.png\"\nmask_region = [0, 0, inf, 480]", "inputs.mask_region"),
    ] {
        expect_scene_error(&demo_with(from, to), &[field]);
    }
    expect_scene_error(&format!("{}\n[search]\nalpha_deg = nan\n", demo_text()), &["search.alpha_deg"]);
    let scene = TempScene::new(&demo_text());
    expect_error(&scene.path, &["--alpha-deg", "1e-400"], &["--alpha-deg"]);
}

#[test]
fn numbers_of_the_wrong_type_or_shape() {
    for (from, to, field) in [
        ("image_size = [640, 480]", "image_size = [640.5, 480]", "camera.image_size"),
        ("image_size = [640, 480]", "image_size = [640]", "camera.image_size"),
        ("image_size = [640, 480]", "image_size = \"640x480\"", "camera.image_size"),
        (T_LINE, "t = [\"a\",", "camera.t"),
        ("[marker]\nsize = 1.0", "[marker]\nsize = 1.0\nid = -3", "marker.id"),
        ("[marker]\nsize = 1.0", "[marker]\nsize = 1.0\ncorners = [[1, 2], [3, 4]]", "marker.corners"),
    ] {
        expect_scene_error(&demo_with(from, to), &[field]);
    }
    for (key, value) in
        [("r", "-1"), ("s", "1.5"), ("m", "99999999999"), ("r", "100000"), ("s", "5000"), ("m", "100000")]
    {
        let extra = if key == "m" && value == "100000" { "\nn = 1000" } else { "" };
        let text = format!("{}\n[search]\n{key} = {value}{extra}\n", demo_text());
        expect_scene_error(&text, &[&format!("search.{key}")]);
    }
    // On the command line: clap's own errors exit with status 2 too.
    let scene = TempScene::new(&demo_text());
    for (flag, value) in [("--r", "-1"), ("--s", "4294967296"), ("--m", "x"), ("--r", "1001"), ("--s", "1001")] {
        expect_error(&scene.path, &[&format!("{flag}={value}")], &[flag]);
    }
}

#[test]
fn rotation_beyond_the_tolerance() {
    // Scaled by 1.01: |RᵀR − I| ≈ 0.02 > 1e-3.
    let text = demo_text();
    let r_line = text.lines().find(|l| l.starts_with("R = ")).unwrap();
    let scale = |s: f64| {
        let nums: Vec<f64> =
            r_line[4..].replace(['[', ']'], "").split(',').map(|x| x.trim().parse::<f64>().unwrap() * s).collect();
        format!(
            "R = [[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]]",
            nums[0], nums[1], nums[2], nums[3], nums[4], nums[5], nums[6], nums[7], nums[8]
        )
    };
    let err = expect_scene_error(&text.replacen(r_line, &scale(1.01), 1), &["camera.R", "not a rotation"]);
    assert!(err.contains("1e-3"), "{err}");
    expect_scene_error(&text.replacen(r_line, &scale(0.0), 1), &["camera.R"]);
    expect_scene_error(&text.replacen(r_line, "R = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]]", 1), &["camera.R"]);
    // Within the tolerance it is accepted and re-orthonormalized.
    let s = TempScene::new(&text.replacen(r_line, &scale(1.0004), 1));
    expect_ok(&s.path, "thesis");
}

#[test]
fn plane_behind_the_camera() {
    let t = demo_text();
    let t_line = t.lines().find(|l| l.starts_with("t = ")).unwrap();
    // The marker behind the camera; and the camera under the plane (t flipped and R turned
    // upside down about x keeps the marker in front but the camera below it).
    expect_scene_error(
        &t.replacen(t_line, "t = [-0.259591583176, -0.114596985591, -5.993286222169]", 1),
        &["camera.t"],
    );
    let text = demo_with(
        "R = [[0.928144331750, 0.372220498414, -0.000000000000], [0.234938870878, -0.585827976272, -0.775634778209], [-0.288707163732, 0.719901022903, -0.631181979173]]",
        "R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
    );
    let err = expect_scene_error(&text, &["camera.t"]);
    assert!(err.contains("not above the marker plane"), "{err}");
    // Camera exactly in the plane.
    let text = demo_with(
        "R = [[0.928144331750, 0.372220498414, -0.000000000000], [0.234938870878, -0.585827976272, -0.775634778209], [-0.288707163732, 0.719901022903, -0.631181979173]]",
        "R = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]",
    )
    .replacen(t_line, "t = [0.0, 0.0, 6.0]", 1);
    expect_scene_error(&text, &["camera.t"]);
}

#[test]
fn zero_or_negative_sizes() {
    for (from, to, field) in [
        ("[marker]\nsize = 1.0", "[marker]\nsize = 0.0", "marker.size"),
        ("[marker]\nsize = 1.0", "[marker]\nsize = -1.0", "marker.size"),
        ("size = [1.0, 1.0, 1.0]", "size = [1.0, 0.0, 1.0]", "object.size"),
        ("size = [1.0, 1.0, 1.0]", "size = [-1.0, 1.0, 1.0]", "object.size"),
        ("kind = \"box\"\nsize = [1.0, 1.0, 1.0]", "kind = \"sphere\"\nradius = 0", "object.radius"),
        ("kind = \"box\"\nsize = [1.0, 1.0, 1.0]", "kind = \"cylinder\"\nradius = -2\nheight = 1", "object.radius"),
        ("kind = \"box\"\nsize = [1.0, 1.0, 1.0]", "kind = \"cylinder\"\nradius = 0.5\nheight = 0", "object.height"),
        ("image_size = [640, 480]", "image_size = [0, 480]", "camera.image_size"),
        ("image_size = [640, 480]", "image_size = [640, -480]", "camera.image_size"),
        ("mask = \"mask.png\"", "mask = \"mask.png\"\nmask_region = [0, 0, 0, 480]", "inputs.mask_region"),
        ("mask = \"mask.png\"", "mask = \"mask.png\"\nmask_region = [0, 0, 640, -1]", "inputs.mask_region"),
        (K_LINE, "K = [[0.0,", "camera.K"),
        (K_LINE, "K = [[-659.394580669109,", "camera.K"),
    ] {
        expect_scene_error(&demo_with(from, to), &[field]);
    }
}

#[test]
fn unknown_keys_suggest_the_nearest_known_key() {
    for (text, field, suggestion) in [
        (format!("{}\n[search]\nalpha = 30\n", demo_text()), "search.alpha", "alpha_deg"),
        (demo_with("[marker]\nsize = 1.0", "[marker]\nsise = 1.0"), "marker.sise", "size"),
        (demo_with("image_size = [640, 480]", "image_sise = [640, 480]"), "camera.image_sise", "image_size"),
        (demo_with("kind = \"box\"", "knd = \"box\""), "object.knd", "kind"),
        (demo_with("[truth]", "[truht]"), "truht", "truth"),
        (
            demo_with("mask = \"mask.png\"", "mask = \"mask.png\"\nmask_polarty = \"black\""),
            "inputs.mask_polarty",
            "mask_polarity",
        ),
    ] {
        let err = expect_scene_error(&text, &[field]);
        assert!(err.contains(&format!("did you mean `{suggestion}`?")), "{err}");
    }
}

#[test]
fn truth_light_degenerate() {
    for (to, field) in [
        ("light = [0.0, 0.0, 0.0]", "truth.light"),
        ("light = [1.0, 0.0, 0.0]", "truth.light"),
        ("light = [0.0, 0.0, -1e-300]", "truth.light"),
        ("light = [1e-320, 0.0, 1e-320]", "truth.light"),
    ] {
        let text = demo_with("light = [0.608748602993, 0.426250360690, 0.669130606359]", to);
        expect_scene_error(&text, &[field]);
    }
    let text = demo_with("kind = \"gt\"", "kind = \"measured\"");
    expect_scene_error(&text, &["truth.kind"]);
}

// ---------------------------------------------------------------------------------------------
// glTF

/// A valid .gltf of a unit cube, as JSON to corrupt.
fn cube_gltf() -> Value {
    let mesh = umbra::scene::object::box_mesh(glam::DVec3::ONE);
    serde_json::from_str(&umbra::scene::object::gltf_document(&mesh, None).unwrap()).unwrap()
}

fn gltf_scene(write: impl FnOnce(&Path)) -> TempScene {
    let s = TempScene::new(&demo_with("kind = \"box\"\nsize = [1.0, 1.0, 1.0]", "kind = \"gltf\"\npath = \"m.gltf\""));
    write(&s.file("m.gltf"));
    s
}

fn expect_gltf_error(json: &Value, what: &str) {
    let s = gltf_scene(|p| std::fs::write(p, serde_json::to_string(json).unwrap()).unwrap());
    let err = expect_error(&s.path, SMALL, &["scene.toml", "object.path", "m.gltf"]);
    println!("{what}: {}", err.trim());
}

#[test]
fn gltf_files_without_meshes_or_with_corrupt_buffers() {
    // The valid file works.
    let s = gltf_scene(|p| std::fs::write(p, serde_json::to_string(&cube_gltf()).unwrap()).unwrap());
    expect_ok(&s.path, "thesis");

    expect_gltf_error(&serde_json::json!({ "asset": { "version": "2.0" } }), "no meshes");
    let mut g = cube_gltf();
    g["meshes"][0]["primitives"][0]["mode"] = 1.into(); // lines
    expect_gltf_error(&g, "lines only");
    let mut g = cube_gltf();
    g["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA".into();
    expect_gltf_error(&g, "buffer shorter than its byteLength");
    let mut g = cube_gltf();
    g["buffers"][0]["uri"] = "data:application/octet-stream;base64,!!!not base64!!!".into();
    expect_gltf_error(&g, "invalid base64");
    let mut g = cube_gltf();
    g["buffers"][0]["uri"] = "missing.bin".into();
    expect_gltf_error(&g, "missing buffer file");
    let mut g = cube_gltf();
    g["bufferViews"][0]["byteOffset"] = 1_000_000.into();
    expect_gltf_error(&g, "buffer view past the buffer");
    let mut g = cube_gltf();
    g["accessors"][0]["count"] = 4_000_000_000u64.into();
    expect_gltf_error(&g, "accessor count past the view");
    let mut g = cube_gltf();
    g["accessors"][1]["bufferView"] = 7.into();
    expect_gltf_error(&g, "accessor of a missing view");
    // Found by fuzzing: gltf-json's validation indexed the accessors with this unchecked and
    // panicked (caught, but "panicked at" reached stderr).
    let mut g = cube_gltf();
    g["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9.into();
    expect_gltf_error(&g, "POSITION accessor past the accessors");
    // Found by fuzzing: the gltf reader panicked (unreachable!) on float indices.
    let mut g = cube_gltf();
    g["accessors"][1]["componentType"] = 5126.into();
    expect_gltf_error(&g, "float indices");
    let mut g = cube_gltf();
    g["accessors"][0]["type"] = "VEC2".into();
    expect_gltf_error(&g, "2D positions");
    let mut g = cube_gltf();
    g["nodes"][0]["mesh"] = 3.into();
    expect_gltf_error(&g, "node of a missing mesh");
    // A node its own child (a cycle): the mesh is read once, a valid answer.
    let mut g = cube_gltf();
    g["nodes"][0]["children"] = serde_json::json!([0]);
    let s = gltf_scene(|p| std::fs::write(p, serde_json::to_string(&g).unwrap()).unwrap());
    expect_ok(&s.path, "thesis");
    let mut g = cube_gltf();
    g["nodes"][0]["matrix"] = serde_json::json!([0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]);
    expect_gltf_error(&g, "matrix collapsing the mesh");

    // Not JSON, a truncated .glb, random bytes.
    for (name, bytes) in [
        ("text", b"{ this is not json".to_vec()),
        ("glb header only", b"glTF\x02\x00\x00\x00\xff\xff\xff\x7f".to_vec()),
        ("random", (0..4096u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).collect()),
        ("empty", Vec::new()),
    ] {
        let s = gltf_scene(|p| std::fs::write(p, &bytes).unwrap());
        let err = expect_error(&s.path, SMALL, &["scene.toml", "object.path", "m.gltf"]);
        println!("{name}: {}", err.trim());
    }
}

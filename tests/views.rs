//! Several views in one file: `umbra estimate views.toml` (a file `views = ["a/scene.toml", …]`)
//! is the joint estimate of `estimate a/scene.toml --view b/scene.toml`, and a views file that
//! is malformed or whose views disagree on the marker, object or light is refused with an error
//! naming the file and the field.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::*;
use glam::DVec3;
use image::{GrayImage, Luma};
use serde_json::Value;
use umbra::base::mat3_rows;
use umbra::scene::camera::Camera;
use umbra::shadow::CpuScorer;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

fn umbra(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run umbra")
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

fn row(v: [f64; 3]) -> String {
    format!("[{:.15}, {:.15}, {:.15}]", v[0], v[1], v[2])
}

/// One view: its camera, the object `size` box, the light's exact visible-shadow mask.
fn write_view(dir: &Path, camera: &Camera, size: f64, light: DVec3) -> PathBuf {
    std::fs::create_dir_all(dir).expect("dir");
    let (k, r) = (mat3_rows(camera.k), mat3_rows(camera.r));
    let toml = format!(
        "[camera]\nimage_size = [{}, {}]\nK = [{}, {}, {}]\nR = [{}, {}, {}]\nt = {}\n\n[marker]\nsize = 1.0\n\n\
         [object]\nkind = \"box\"\nsize = [{size}, {size}, {size}]\n\n[inputs]\nmask = \"mask.png\"\n\n\
         [truth]\nlight = {}\nkind = \"gt\"\n",
        camera.width,
        camera.height,
        row(k[0]),
        row(k[1]),
        row(k[2]),
        row(r[0]),
        row(r[1]),
        row(r[2]),
        row(camera.t.to_array()),
        row(light.to_array())
    );
    let file = dir.join("scene.toml");
    std::fs::write(&file, toml).expect("scene.toml");
    let scene = umbra::pipeline::load_scene(&file).expect("scene loads");
    let (w, h) = (camera.width, camera.height);
    let shadow = CpuScorer::new(&scene.camera, &scene.mesh, &vec![false; (w * h) as usize]).visible_shadow(light);
    GrayImage::from_fn(w, h, |x, y| Luma([if shadow[(y * w + x) as usize] { 255 } else { 0 }]))
        .save(dir.join("mask.png"))
        .expect("mask.png");
    file
}

fn result(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("result")).expect("json")
}

fn run_ok(args: &[&str]) {
    let out = umbra(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_views_file_is_the_joint_estimate_of_its_views() {
    let tmp = tempfile::tempdir().expect("tmp");
    let root = tmp.path();
    let sun = light(130.0, 40.0);
    write_view(&root.join("a"), &orbit_camera(8.0, 45.0, 20.0, 34.0, 160, 120), 1.0, sun);
    write_view(&root.join("b"), &orbit_camera(8.0, 35.0, 75.0, 34.0, 160, 120), 1.0, sun);
    let views = root.join("views.toml");
    std::fs::write(&views, "# two frames of one scene\nviews = [\"a/scene.toml\", \"b/scene.toml\"]\n").expect("views");

    let (from_file, from_flags) = (root.join("file.json"), root.join("flags.json"));
    run_ok(&["estimate", p(&views), "--scorer", "cpu", "--json", p(&from_file)]);
    let a = root.join("a/scene.toml");
    let b = root.join("b/scene.toml");
    run_ok(&["estimate", p(&a), "--view", p(&b), "--scorer", "cpu", "--json", p(&from_flags)]);
    let (f, g) = (result(&from_file), result(&from_flags));
    assert_eq!(f["light"], g["light"]);
    assert_eq!(f["combine"], "mean");
    let listed: Vec<&str> =
        f["views"].as_array().expect("views").iter().map(|v| v["scene"].as_str().unwrap()).collect();
    assert_eq!(listed.len(), 2);
    assert!(listed[0].ends_with("scene.toml") && listed[0].contains('a'), "{listed:?}");
    assert!(f["angle_to_truth_deg"].as_f64().expect("angle") < 0.1, "{f}");
}

#[test]
fn bad_views_files_are_refused_by_file_and_field() {
    let tmp = tempfile::tempdir().expect("tmp");
    let root = tmp.path();
    let sun = light(200.0, 50.0);
    write_view(&root.join("a"), &orbit_camera(8.0, 45.0, 20.0, 34.0, 160, 120), 1.0, sun);
    write_view(&root.join("big"), &orbit_camera(8.0, 35.0, 75.0, 34.0, 160, 120), 1.2, sun);
    write_view(&root.join("other_light"), &orbit_camera(8.0, 35.0, 75.0, 34.0, 160, 120), 1.0, light(90.0, 30.0));
    for (text, field, says) in [
        ("views = []", "views", "is empty"),
        ("views = \"a/scene.toml\"", "views", "array of scene file paths"),
        ("views = [\"a/scene.toml\", 3]", "views[1]", "must be a path"),
        ("views = [\"a/scene.toml\", \"nope/scene.toml\"]", "views[1]", "no such scene file"),
        ("views = [\"a/scene.toml\", \"./a/scene.toml\"]", "views[1]", "listed twice"),
        ("views = [\"a/scene.toml\"]\n[search]\nr = 2", "search", "holds only"),
        ("views = [\"a/scene.toml\", \"big/scene.toml\"]", "views", "[object] differs"),
        ("views = [\"a/scene.toml\", \"other_light/scene.toml\"]", "views", "truth.light differs"),
    ] {
        let views = root.join("views.toml");
        std::fs::write(&views, text).expect("views");
        let out = umbra(&["estimate", p(&views), "--scorer", "cpu"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(&format!("views.toml: {field}: ")) && err.contains(says), "{text}: {err}");
    }
    let views = root.join("views.toml");
    std::fs::write(&views, "views = [\"a/scene.toml\", \"a/../big/scene.toml\"]").expect("views");
    let out = umbra(&["estimate", p(&views), "--method", "thesis", "--scorer", "cpu"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("need --method umbra"));
}

//! Honest output of `umbra estimate`: flags a method does not use are refused, output paths are
//! checked before any work, `--json -` and `--quiet`, the pose's source in the result, and
//! `--ensemble all` using each distinct mask file once.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

use common::demo_dir;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

fn demo_scene() -> PathBuf {
    demo_dir().join("scene.toml")
}

fn umbra(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN).args(args).output().expect("run umbra")
}

fn estimate(scene: &Path, extra: &[&str]) -> (Output, String, String) {
    let mut args: Vec<&std::ffi::OsStr> =
        vec!["estimate".as_ref(), scene.as_os_str(), "--scorer".as_ref(), "cpu".as_ref()];
    args.extend(extra.iter().map(|s| std::ffi::OsStr::new(*s)));
    let out = umbra(&args);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "panic:\n{stderr}");
    (out, stdout, stderr)
}

#[test]
fn thesis_only_flags_are_refused_in_an_umbra_run_and_unused_params_are_listed() {
    for flag in
        [&["--alpha-deg", "10"][..], &["--r", "2"], &["--s", "1"], &["--m", "9"], &["--n", "9"], &["--preset", "fast"]]
    {
        let (out, stdout, stderr) = estimate(&demo_scene(), flag);
        assert_eq!(out.status.code(), Some(2), "{flag:?}: {stderr}");
        assert!(stderr.contains(flag[0]) && stderr.contains("--method thesis"), "{flag:?}: {stderr}");
        assert!(stdout.is_empty());
    }
    // The same flags with the thesis's method run.
    let (out, _, stderr) = estimate(&demo_scene(), &["--method", "thesis", "--m", "9", "--n", "9", "--r", "1"]);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    // umbra's result keeps params' keys and says which it did not use; the summary omits them.
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("r.json");
    let (out, stdout, _) = estimate(&demo_scene(), &["--json", json.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    for key in ["alpha_deg", "r", "s", "m", "n", "scorer"] {
        assert!(r["params"].get(key).is_some(), "params.{key} missing");
    }
    let unused: Vec<&str> = r["params"]["unused"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(unused, ["alpha_deg", "r", "s", "m", "n"]);
    assert!(!stdout.contains("α"), "the summary presents unused parameters:\n{stdout}");
    assert_eq!(r["warnings"], Value::Array(vec![]));
    assert_eq!(r["pose"]["source"], "file");
    assert!(r["pose"]["reprojection_error_px"].is_null());
}

#[test]
fn output_paths_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let folder = dir.path().display().to_string();
    let under_file = file.join("r.json").display().to_string();
    let cases: [(&[&str], &str); 4] = [
        (&["--json", &folder], "--json"),
        (&["--json", &under_file], "--json"),
        (&["--overlay", "out.jpg"], "--overlay"),
        (&["--trace", &folder], "--trace"),
    ];
    for (args, flag) in cases {
        let (out, stdout, stderr) = estimate(&demo_scene(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(flag), "{args:?}: {stderr}");
        assert!(stdout.is_empty(), "work was done: {stdout}");
    }
    assert!(!Path::new("out.jpg").exists());
    // Missing folders are created.
    let deep = dir.path().join("new/deeper/r.json");
    let (out, _, stderr) = estimate(&demo_scene(), &["--json", deep.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(deep.is_file());
}

#[test]
fn json_to_stdout_and_quiet() {
    let (out, stdout, stderr) = estimate(&demo_scene(), &["--json", "-"]);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let r: Value = serde_json::from_str(&stdout).expect("stdout is the result file");
    assert_eq!(r["method"], "umbra");
    assert!(stderr.contains("light "), "the summary goes to stderr:\n{stderr}");
    let (out, stdout, stderr) = estimate(&demo_scene(), &["--quiet"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(stdout.is_empty() && stderr.is_empty(), "stdout: {stdout}\nstderr: {stderr}");
    // Warnings still print under --quiet.
    let dir = tempfile::tempdir().unwrap();
    let white = dir.path().join("white.png");
    image::GrayImage::from_pixel(640, 480, image::Luma([255])).save(&white).unwrap();
    let (out, stdout, stderr) = estimate(&demo_scene(), &["--quiet", "--mask", white.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    assert!(stdout.is_empty());
    assert!(stderr.contains("warning: mask_inverted: "), "{stderr}");
}

/// A job over the 2-million-direction mark makes `auto` look for a hardware GPU (loading the
/// Vulkan drivers, which complain about XDG_RUNTIME_DIR) before it settles on the CPU.
#[test]
fn scorer_auto_on_the_cpu_prints_nothing_on_stderr() {
    let scene = demo_scene();
    let args = ["estimate", scene.to_str().unwrap(), "--quiet", "--scorer", "auto", "--method", "thesis"];
    let out = Command::new(BIN)
        .args(args)
        .args(["--r", "8", "--m", "257", "--n", "1025"])
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "");
}

#[test]
fn a_folder_as_the_scene_points_to_eval() {
    let (out, _, stderr) = estimate(&demo_dir(), &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr.contains("umbra eval"), "{stderr}");
}

#[test]
fn a_detected_pose_is_reported_with_its_marker() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/samples/marker_pose/scene.toml");
    let (out, stdout, stderr) = estimate(&scene, &["--json", "-"]);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let r: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(r["pose"]["source"], "detected");
    assert_eq!(r["pose"]["family"], "tag36h11");
    assert_eq!(r["pose"]["id"], 459);
    let err = r["pose"]["reprojection_error_px"].as_f64().unwrap();
    assert!(err > 0.0 && err < 1.0, "reprojection error {err}");
    assert!(stderr.contains("detected in inputs.frame"), "{stderr}");
}

#[test]
fn ensemble_all_uses_each_mask_file_once() {
    // The demo's `mask` and `gt` are one file; `soft` is another.
    let (out, stdout, stderr) = estimate(&demo_scene(), &["--ensemble", "all", "--json", "-"]);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let r: Value = serde_json::from_str(&stdout).unwrap();
    let masks: Vec<&str> = r["views"].as_array().unwrap().iter().map(|v| v["mask"].as_str().unwrap()).collect();
    assert_eq!(masks.len(), 2, "{masks:?}");
    assert!(masks[0].ends_with("mask.png") && masks[1].ends_with("mask_soft.png"), "{masks:?}");
}

#[test]
fn eval_refuses_thesis_only_flags_for_umbra_but_compare_takes_them() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    let synth = Command::new(BIN)
        .args(["synth", set.to_str().unwrap(), "--count", "1", "--seed", "4", "--models", "none"])
        .output()
        .unwrap();
    assert_eq!(synth.status.code(), Some(0), "{}", String::from_utf8_lossy(&synth.stderr));
    let out = dir.path().join("out");
    let run = |extra: &[&str]| {
        Command::new(BIN)
            .args(["eval", set.to_str().unwrap(), "--out", out.to_str().unwrap(), "--scorer", "cpu", "--no-pictures"])
            .args(extra)
            .output()
            .unwrap()
    };
    let refused = run(&["--m", "9"]);
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("--m") && err.contains("--compare"), "{err}");
    assert!(!out.join("report.md").exists(), "work was done");
    let compared = run(&["--compare", "--m", "9", "--n", "17", "--r", "1"]);
    assert_eq!(compared.status.code(), Some(0), "{}", String::from_utf8_lossy(&compared.stderr));
}

/// `--gltf`: the object and a directional light whose node's −Z shines along −v (glTF axes are
/// the marker's (x, −z, y)), as the app exports it.
#[test]
fn gltf_export_holds_the_light_found() {
    let dir = tempfile::tempdir().unwrap();
    let gltf = dir.path().join("light.gltf");
    let (out, stdout, stderr) = estimate(&demo_scene(), &["--gltf", gltf.to_str().unwrap(), "--json", "-"]);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let r: Value = serde_json::from_str(&stdout).unwrap();
    let light: Vec<f64> = r["light"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let doc: Value = serde_json::from_slice(&std::fs::read(&gltf).unwrap()).unwrap();
    assert_eq!(doc["extensionsUsed"][0], "KHR_lights_punctual");
    let q: Vec<f64> = doc["nodes"][1]["rotation"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let shine = glam::DQuat::from_xyzw(q[0], q[1], q[2], q[3]) * glam::DVec3::NEG_Z;
    let shine_marker = glam::DVec3::new(shine.x, -shine.z, shine.y);
    let v = glam::DVec3::new(light[0], light[1], light[2]);
    assert!((shine_marker + v).length() < 1e-5, "{shine_marker} vs −{v}");
    let (out, _, stderr) = estimate(&demo_scene(), &["--gltf", "light.glb"]);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
}

#[test]
fn the_app_without_a_display_says_what_to_do() {
    let out = Command::new(BIN).env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY").output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("xvfb-run") && stderr.contains("umbra estimate"), "{stderr}");
    assert!(!stderr.contains("panicked"));
}

//! `umbra new`: a scene written for a photo, as a newcomer would make it, with the mistakes a
//! newcomer makes. The photo is a synthetic frame (`umbra synth`) whose true camera is known, so
//! the pose of the written scene can be checked against it; the calibration file is written the
//! way OpenCV writes one (its principal point half a pixel lower than umbra's).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn umbra(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_umbra")).args(args).current_dir(dir).output().expect("runs umbra")
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A synthetic view in `dir/photos/`: its frame, gt mask and true scene (K, R, t, tag id).
struct View {
    frame: PathBuf,
    mask: PathBuf,
    truth: toml::Table,
}

fn view(dir: &Path) -> View {
    let out = umbra(&["synth", "set", "--count", "1", "--seed", "11"], dir);
    assert!(out.status.success(), "synth failed: {:?}", text(&out));
    let photos = dir.join("photos");
    std::fs::rename(dir.join("set/scene_000"), &photos).unwrap();
    let truth: toml::Table = std::fs::read_to_string(photos.join("scene.toml")).unwrap().parse().unwrap();
    View { frame: photos.join("frame.png"), mask: photos.join("mask.png"), truth }
}

fn rows(t: &toml::Table, section: &str, key: &str) -> Vec<Vec<f64>> {
    let as_f = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).unwrap();
    match &t[section][key] {
        toml::Value::Array(a) if a.first().is_some_and(|v| v.is_array()) => {
            a.iter().map(|r| r.as_array().unwrap().iter().map(as_f).collect()).collect()
        }
        toml::Value::Array(a) => vec![a.iter().map(as_f).collect()],
        other => panic!("{section}.{key}: {other:?}"),
    }
}

/// The camera of the truth as OpenCV would calibrate it: cx, cy half a pixel less (OpenCV puts
/// pixel centres at integers, umbra at half-integers).
fn opencv_calibration(v: &View, path: &Path) {
    let k = rows(&v.truth, "camera", "K");
    let size = rows(&v.truth, "camera", "image_size")[0].clone();
    let json = serde_json::json!({
        "image_width": size[0] as u32,
        "image_height": size[1] as u32,
        "camera_matrix": { "rows": 3, "cols": 3, "data": [k[0][0], 0.0, k[0][2] - 0.5, 0.0, k[1][1], k[1][2] - 0.5, 0.0, 0.0, 1.0] },
        "distortion_coefficients": { "rows": 1, "cols": 5, "data": [0.0, 0.0, 0.0, 0.0, 0.0] }
    });
    std::fs::write(path, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
}

/// The pose `umbra pose --json` reports for `scene`: R rows and t.
fn pose_of(scene: &Path, dir: &Path) -> (Vec<Vec<f64>>, Vec<f64>) {
    let json = dir.join("pose.json");
    let out = umbra(&["pose", scene.to_str().unwrap(), "--json", json.to_str().unwrap()], dir);
    assert!(out.status.success(), "pose failed: {:?}", text(&out));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let report = &v;
    let r = report["R"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect();
    let t = report["t"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    (r, t)
}

#[test]
fn a_scene_for_a_photo_is_written_with_relative_paths_and_the_true_pose() {
    let dir = tempfile::tempdir().unwrap();
    let v = view(dir.path());
    opencv_calibration(&v, &dir.path().join("photos/camera.json"));
    std::fs::create_dir(dir.path().join("scenes")).unwrap();
    let out = umbra(
        &[
            "new",
            "scenes/mine.toml",
            "--frame",
            "photos/frame.png",
            "--calibration",
            "photos/camera.json",
            "--size",
            "100cm",
            "--object",
            "box:1m",
        ],
        dir.path(),
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let id = v.truth["marker"]["id"].as_integer().unwrap();
    assert!(stdout.contains(&format!("tag36h11 id {id}")), "{stdout}");
    let written = std::fs::read_to_string(dir.path().join("scenes/mine.toml")).unwrap();
    // Relative to the scene's own folder, so the two folders can move together.
    assert!(written.contains("frame = \"../photos/frame.png\""), "{written}");
    assert!(written.contains("calibration = \"../photos/camera.json\""), "{written}");
    assert!(!written.contains(dir.path().to_str().unwrap()), "an absolute path: {written}");
    assert!(written.contains(&format!("id = {id}")) && written.contains("size = \"100cm\""), "{written}");
    assert!(written.lines().filter(|l| l.contains('#')).count() >= 8, "the file explains itself: {written}");

    // The pose from the written scene is the true one within 1 %, as the reference pose
    // asks (the calibration file's half-pixel convention is tested with the calibration reader).
    let (r, t) = pose_of(&dir.path().join("scenes/mine.toml"), dir.path());
    let (true_r, true_t) = (rows(&v.truth, "camera", "R"), rows(&v.truth, "camera", "t")[0].clone());
    let distance = true_t.iter().map(|x| x * x).sum::<f64>().sqrt();
    let off = t.iter().zip(&true_t).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    assert!(off / distance < 0.01, "t {t:?} against {true_t:?}");
    let worst = r.iter().flatten().zip(true_r.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 0.01, "R {r:?} against {true_r:?}");

    // A mask given on the command line: the scene has no [inputs] mask.
    let mask = v.mask.to_str().unwrap().to_string();
    let out = umbra(&["estimate", "scenes/mine.toml", "--mask", &mask, "--quiet"], dir.path());
    assert!(out.status.success(), "estimate --mask PATH on a scene without a mask: {:?}", text(&out));
    let out = umbra(&["estimate", "scenes/mine.toml", "--quiet"], dir.path());
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--mask PATH") && stderr.contains("[inputs] mask"), "{stderr}");

    // Written once; again only with --force.
    let again = ["new", "scenes/mine.toml", "--frame", "photos/frame.png", "--fov", "40", "--size", "1m"];
    let out = umbra(&again, dir.path());
    assert_eq!(out.status.code(), Some(2), "{:?}", text(&out));
    assert!(text(&out).1.contains("--force"), "{:?}", text(&out));
    assert_eq!(std::fs::read_to_string(dir.path().join("scenes/mine.toml")).unwrap(), written, "the file was touched");
    let mut forced = again.to_vec();
    forced.push("--force");
    assert!(umbra(&forced, dir.path()).status.success());
    assert!(std::fs::read_to_string(dir.path().join("scenes/mine.toml")).unwrap().contains("fov_y_deg = 40"));
}

/// The natural mistakes stop with exit status 2, a message saying what to do, and no file.
#[test]
fn a_newcomers_mistakes_stop_with_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    let v = view(dir.path());
    let frame = v.frame.to_str().unwrap().to_string();
    let id = v.truth["marker"]["id"].as_integer().unwrap();
    let cases: Vec<(Vec<&str>, Vec<String>)> = vec![
        // No size: the markers found are listed and the flag is asked for.
        (vec!["--fov", "38"], vec!["--size".into(), format!("tag36h11 id {id}"), "5.3cm".into()]),
        // A size without its unit.
        (vec!["--fov", "38", "--size", "53"], vec!["--size".into(), "no unit".into()]),
        // A synthetic PNG has no EXIF: both ways to give K are named.
        (vec!["--size", "1m"], vec!["--calibration".into(), "--fov".into(), "EXIF".into()]),
        // A family that is not one.
        (vec!["--fov", "38", "--size", "1m", "--marker", "tag99h9"], vec!["--marker".into(), "tag36h11".into()]),
        // A tag that is not in the photo.
        (vec!["--fov", "38", "--size", "1m", "--marker", "tag36h11:586"], vec!["586".into()]),
        // An object without units.
        (vec!["--fov", "38", "--size", "1m", "--object", "box:5"], vec!["--object".into(), "no unit".into()]),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["new", "scene.toml", "--frame", frame.as_str()];
        args.extend(&extra);
        let out = umbra(&args, dir.path());
        let (_, stderr) = text(&out);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {stderr}");
        for e in &expected {
            assert!(stderr.contains(e.as_str()), "{extra:?}: {stderr:?} does not say {e:?}");
        }
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!dir.path().join("scene.toml").exists(), "{extra:?} wrote a scene");
    }
    // A size meant in millimetres written as metres: the scene is written (it is valid), with a
    // warning naming the key and the spelling meant.
    let out = umbra(&["new", "scene.toml", "--frame", &frame, "--fov", "38", "--size", "53m"], dir.path());
    let (_, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("implausible_size") && stderr.contains("marker.size"), "{stderr}");
    // The pose file lists it too.
    let out = umbra(&["pose", "scene.toml", "--json", "pose.json"], dir.path());
    assert!(out.status.success(), "{:?}", text(&out));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("pose.json")).unwrap()).unwrap();
    let codes: Vec<&str> =
        v["warnings"].as_array().expect("a warnings list").iter().filter_map(|w| w["code"].as_str()).collect();
    assert_eq!(codes, ["implausible_size"], "{v}");
}

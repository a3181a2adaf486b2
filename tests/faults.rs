//! Masks with the faults real estimators and hands produce, end to end through the binary, on
//! scenes from two sources (the demo's cube, the L-block sample's glTF from `umbra synth`):
//! irrelevant faults (a speck, a line and salt placed before the shadow in scan order, a small
//! far blob, an anti-aliased difference mask with specks on the object's outline) must leave
//! the clean mask's answer; faults that make the input untrustworthy (inverted, all white, the
//! frame as the mask, an object partly outside the image) must raise their warning on stderr
//! and in the result, and exit 3 under `--strict`.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;
use image::{GrayImage, Luma};
use serde_json::Value;

use common::demo_dir;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

fn samples(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join("samples").join(name)
}

/// A scene of `source` (the demo or a sample folder) copied into a temporary folder, so faulty
/// masks can be written beside it.
struct Fixture {
    dir: tempfile::TempDir,
    scene: PathBuf,
    clean: GrayImage,
}

impl Fixture {
    fn new(source: &Path) -> Fixture {
        let dir = tempfile::tempdir().expect("tempdir");
        for entry in std::fs::read_dir(source).expect("source folder") {
            let entry = entry.expect("entry");
            std::fs::copy(entry.path(), dir.path().join(entry.file_name())).expect("copy");
        }
        let scene = dir.path().join("scene.toml");
        let clean = image::open(dir.path().join("mask.png")).expect("mask").to_luma8();
        Fixture { dir, scene, clean }
    }
    fn write_mask(&self, name: &str, img: &GrayImage) -> String {
        let path = self.dir.path().join(name);
        img.save(&path).expect("save mask");
        path.display().to_string()
    }
    /// The scene loaded by the library, for its camera and object.
    fn loaded(&self) -> umbra::scene::Scene {
        umbra::pipeline::load_scene(&self.scene).expect("scene")
    }
}

struct Run {
    out: Output,
    stderr: String,
    stdout: String,
    result: Option<Value>,
    _dir: tempfile::TempDir,
}

impl Run {
    fn code(&self) -> Option<i32> {
        self.out.status.code()
    }
    fn result(&self) -> &Value {
        self.result.as_ref().unwrap_or_else(|| panic!("no result file\nstderr:\n{}", self.stderr))
    }
    fn light(&self) -> DVec3 {
        let l = &self.result()["light"];
        DVec3::new(l[0].as_f64().unwrap(), l[1].as_f64().unwrap(), l[2].as_f64().unwrap())
    }
    fn codes(&self) -> Vec<String> {
        self.result()["warnings"]
            .as_array()
            .expect("warnings is a list")
            .iter()
            .map(|w| w["code"].as_str().expect("code").to_string())
            .collect()
    }
}

fn estimate(scene: &Path, args: &[&str]) -> Run {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("result.json");
    let out = Command::new(BIN)
        .arg("estimate")
        .arg(scene)
        .args(args)
        .args(["--scorer", "cpu", "--json"])
        .arg(&json)
        .output()
        .expect("run umbra");
    let result = std::fs::read(&json).ok().map(|b| serde_json::from_slice(&b).expect("result JSON"));
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "panic:\n{stderr}");
    Run { stdout: String::from_utf8_lossy(&out.stdout).into_owned(), stderr, out, result, _dir: dir }
}

fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

/// The shadow's topmost row: faults placed above it come first in scan order.
fn shadow_top(mask: &GrayImage) -> u32 {
    mask.enumerate_pixels().find(|(_, _, p)| p.0[0] > 127).map(|(_, y, _)| y).expect("a shadow")
}

/// The faults that cannot be the object's shadow, each placed before the shadow in scan order
/// (or everywhere, for salt), with the number of components it adds at least.
fn irrelevant_faults(clean: &GrayImage) -> Vec<(&'static str, GrayImage)> {
    let (w, h) = clean.dimensions();
    let top = shadow_top(clean);
    assert!(top > 12, "the fixtures' shadows leave room above them");
    let mut speck = clean.clone();
    for y in 2..5 {
        for x in 10..13 {
            speck.put_pixel(x, y, Luma([255]));
        }
    }
    let mut line = clean.clone();
    for x in 20..w - 20 {
        line.put_pixel(x, 3, Luma([255]));
    }
    // Salt: a fixed pseudo-random 0.5 % of the pixels, anywhere.
    let mut salt = clean.clone();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    for _ in 0..(w * h / 200) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let (x, y) = ((state % w as u64) as u32, ((state >> 32) % h as u64) as u32);
        salt.put_pixel(x, y, Luma([255]));
    }
    let mut blob = clean.clone();
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x as f64 - (w as f64 - 30.0), y as f64 - 20.0);
            if dx * dx + dy * dy < 100.0 {
                blob.put_pixel(x, y, Luma([255]));
            }
        }
    }
    vec![("speck", speck), ("line", line), ("salt", salt), ("far_blob", blob)]
}

fn assert_same_answer(fixture: &Fixture, method_args: &[&str]) {
    let clean_path = fixture.write_mask("clean.png", &fixture.clean);
    let mut args = vec!["--mask", clean_path.as_str()];
    args.extend_from_slice(method_args);
    let clean = estimate(&fixture.scene, &args);
    assert_eq!(clean.code(), Some(0), "{}", clean.stderr);
    assert!(clean.codes().is_empty(), "clean mask warned: {:?}", clean.codes());
    for (name, img) in irrelevant_faults(&fixture.clean) {
        let path = fixture.write_mask(&format!("{name}.png"), &img);
        let mut args = vec!["--mask", path.as_str()];
        args.extend_from_slice(method_args);
        let run = estimate(&fixture.scene, &args);
        assert_eq!(run.code(), Some(0), "{name}: {}", run.stderr);
        let off = angle_deg(run.light(), clean.light());
        assert!(off < 0.01, "{name} {method_args:?}: {off:.4}° from the clean mask's answer");
        assert!(run.codes().is_empty(), "{name}: warned {:?}", run.codes());
        let dropped = run.result()["mask_preprocessing"]["dropped"].as_array().expect("dropped").len();
        assert!(dropped >= 1, "{name}: nothing reported dropped");
        assert!(run.stdout.contains("dropped"), "the summary does not say what was dropped:\n{}", run.stdout);
    }
}

#[test]
fn specks_lines_salt_and_far_blobs_leave_the_answer_umbra_demo() {
    assert_same_answer(&Fixture::new(&demo_dir()), &[]);
}

#[test]
fn specks_lines_salt_and_far_blobs_leave_the_answer_thesis_demo() {
    assert_same_answer(&Fixture::new(&demo_dir()), &["--method", "thesis"]);
}

#[test]
fn specks_lines_salt_and_far_blobs_leave_the_answer_umbra_l_block() {
    assert_same_answer(&Fixture::new(&samples("l_block")), &[]);
}

#[test]
fn specks_lines_salt_and_far_blobs_leave_the_answer_thesis_l_block() {
    assert_same_answer(&Fixture::new(&samples("l_block")), &["--method", "thesis", "--m", "65", "--n", "129"]);
}

/// A difference mask as a renderer's shadow pass gives it: the shadow anti-aliased (a 3 × 3
/// box blur) and six bright specks of 2 × 2 pixels on the object's outline, where the
/// anti-aliased edges of the object differ between the two renders. The specks are brighter
/// than the soft shadow's mean: the thesis's rule alone keeps one of them.
#[test]
fn an_anti_aliased_difference_mask_with_specks_keeps_the_shadow() {
    let f = Fixture::new(&demo_dir());
    let (w, h) = f.clean.dimensions();
    let blurred = GrayImage::from_fn(w, h, |x, y| {
        let mut sum = 0u32;
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (sx, sy) = ((x as i64 + dx).clamp(0, w as i64 - 1), (y as i64 + dy).clamp(0, h as i64 - 1));
                sum += f.clean.get_pixel(sx as u32, sy as u32).0[0] as u32;
            }
        }
        Luma([(sum as f64 * 0.9 / 9.0).round() as u8]) // a difference never reaches full scale
    });
    let scene = f.loaded();
    let scorer = umbra::shadow::CpuScorer::new(&scene.camera, &scene.mesh, &vec![false; (w * h) as usize]);
    let object = scorer.object_image();
    // Outline pixels of the object's image away from the shadow, spread along it.
    let outline: Vec<(u32, u32)> = (0..w * h)
        .map(|i| (i % w, i / w))
        .filter(|&(x, y)| {
            let inside = |x: i64, y: i64| {
                x >= 0 && y >= 0 && x < w as i64 && y < h as i64 && object[(y as u32 * w + x as u32) as usize]
            };
            !inside(x as i64, y as i64)
                && (inside(x as i64 + 1, y as i64) || inside(x as i64, y as i64 + 1))
                && blurred.get_pixel(x, y).0[0] == 0
                && x + 3 < w
                && y + 3 < h
        })
        .collect();
    assert!(outline.len() > 60, "the object's outline is visible");
    let mut diff = blurred.clone();
    for k in 0..6 {
        let (x, y) = outline[k * outline.len() / 6];
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            diff.put_pixel(x.saturating_sub(1) + dx, y.saturating_sub(1) + dy, Luma([255]));
        }
    }
    for method in [&[][..], &["--method", "thesis"][..]] {
        let clean_path = f.write_mask("aa.png", &blurred);
        let mut args = vec!["--mask", clean_path.as_str()];
        args.extend_from_slice(method);
        let clean = estimate(&f.scene, &args);
        let diff_path = f.write_mask("diff.png", &diff);
        let mut args = vec!["--mask", diff_path.as_str()];
        args.extend_from_slice(method);
        let run = estimate(&f.scene, &args);
        assert_eq!(run.code(), Some(0), "{}", run.stderr);
        let off = angle_deg(run.light(), clean.light());
        assert!(off < 0.01, "{method:?}: {off:.4}° from the anti-aliased mask's answer");
        let kept = run.result()["mask_preprocessing"]["kept"][0].as_u64().unwrap();
        assert!(kept > 5000, "{method:?}: kept only {kept} px");
        let truth = f.loaded().truth.expect("truth").light;
        assert!(angle_deg(run.light(), truth) < 0.2, "{method:?}: far from the truth");
    }
}

/// Inverted, all white, the frame as the mask: warned on stderr and in the result, exit 0, and
/// exit 3 under --strict with the result still written.
#[test]
fn untrustworthy_masks_are_flagged_by_both_methods() {
    let f = Fixture::new(&demo_dir());
    let (w, h) = f.clean.dimensions();
    let mut inverted = f.clean.clone();
    inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
    let white = GrayImage::from_pixel(w, h, Luma([255]));
    let frame = image::open(f.dir.path().join("frame.png")).expect("frame").to_luma8();
    let cases = [
        ("inverted", inverted, "mask_inverted"),
        ("white", white, "mask_inverted"),
        ("frame", frame, "mask_looks_like_photo"),
    ];
    for (name, img, code) in cases {
        let path = f.write_mask(&format!("{name}.png"), &img);
        for method in ["umbra", "thesis"] {
            // A small grid keeps the thesis's run on 300,000 shadow points short.
            let extra: &[&str] = if method == "thesis" { &["--m", "3", "--n", "5", "--r", "1"] } else { &[] };
            let mut args = vec!["--mask", path.as_str(), "--method", method];
            args.extend_from_slice(extra);
            let run = estimate(&f.scene, &args);
            assert_eq!(run.code(), Some(0), "{name} {method}: {}", run.stderr);
            assert!(run.codes().iter().any(|c| c == code), "{name} {method}: warnings {:?}", run.codes());
            assert!(run.stderr.contains(&format!("warning: {code}: ")), "{name} {method}: stderr\n{}", run.stderr);
            args.push("--strict");
            let strict = estimate(&f.scene, &args);
            assert_eq!(strict.code(), Some(3), "{name} {method} --strict: {}", strict.stderr);
            assert!(strict.result.is_some(), "--strict must still write the result");
        }
    }
}

#[test]
fn auto_polarity_reads_an_inverted_mask_right() {
    let f = Fixture::new(&demo_dir());
    let mut inverted = f.clean.clone();
    inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
    let clean_path = f.write_mask("clean.png", &f.clean);
    let path = f.write_mask("inverted.png", &inverted);
    let clean = estimate(&f.scene, &["--mask", &clean_path]);
    let auto = estimate(&f.scene, &["--mask", &path, "--mask-polarity", "auto"]);
    assert_eq!(auto.code(), Some(0), "{}", auto.stderr);
    assert!(angle_deg(auto.light(), clean.light()) < 0.01);
    assert!(auto.codes().is_empty(), "{:?}", auto.codes());
    assert!(auto.stdout.contains("auto chose black"), "{}", auto.stdout);
    let black = estimate(&f.scene, &["--mask", &path, "--mask-polarity", "black"]);
    assert!(angle_deg(black.light(), clean.light()) < 0.01);
    let bad = estimate(&f.scene, &["--mask", &path, "--mask-polarity", "grey"]);
    assert_eq!(bad.code(), Some(2));
}

/// The demo's camera turned so the cube stands at the image's right border, and the mask its
/// exact visible shadow there: the answer stays right, and the cut is reported.
#[test]
fn an_object_partly_outside_the_image_is_flagged() {
    let f = Fixture::new(&demo_dir());
    let text = std::fs::read_to_string(&f.scene).expect("scene");
    let moved = text.replace("320.000000000000]", "40.000000000000]");
    assert_ne!(moved, text, "the demo's K names cx = 320");
    std::fs::write(&f.scene, moved).expect("write scene");
    let scene = f.loaded();
    let truth = scene.truth.expect("truth").light;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let scorer = umbra::shadow::CpuScorer::new(&scene.camera, &scene.mesh, &vec![false; (w * h) as usize]);
    let shadow = scorer.visible_shadow(truth);
    let mask = GrayImage::from_fn(w, h, |x, y| Luma([if shadow[(y * w + x) as usize] { 255 } else { 0 }]));
    let path = f.write_mask("cut.png", &mask);
    let run = estimate(&f.scene, &["--mask", &path]);
    assert_eq!(run.code(), Some(0), "{}", run.stderr);
    assert!(run.codes().iter().any(|c| c == "object_outside_image"), "{:?}", run.codes());
    assert!(run.stderr.contains("warning: object_outside_image: "));
    let strict = estimate(&f.scene, &["--mask", &path, "--strict"]);
    assert_eq!(strict.code(), Some(3));
}

#[test]
fn min_iou_exits_3_and_still_writes_the_result() {
    let f = Fixture::new(&demo_dir());
    let clean = estimate(&f.scene, &["--min-iou", "0.99"]);
    assert_eq!(clean.code(), Some(0), "{}", clean.stderr);
    let mut dilated = f.clean.clone();
    let w = dilated.width();
    // Cut a third of the shadow away: the best IoU drops well below 0.99.
    let top = shadow_top(&f.clean);
    for y in top..top + 40 {
        for x in 0..w {
            dilated.put_pixel(x, y, Luma([0]));
        }
    }
    let path = f.write_mask("cut.png", &dilated);
    let run = estimate(&f.scene, &["--mask", &path, "--min-iou", "0.999"]);
    assert_eq!(run.code(), Some(3), "{}", run.stderr);
    assert!(run.result().get("iou").is_some());
    assert!(run.stderr.contains("--min-iou"), "{}", run.stderr);
    let bad = estimate(&f.scene, &["--min-iou", "2"]);
    assert_eq!(bad.code(), Some(2));
}

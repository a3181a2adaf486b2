//! Masks from the photos (`--mask photo`, `umbra mask`) on the demo scene's pair of frames, with
//! the faults real photo pairs have: an exposure and white-balance change, noise, a tripod that
//! moved a fraction of a pixel, other shadows (in both photos, or only in the one with the
//! object), a camera that moved, a scene with no mask file at all.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use image::{Rgb, RgbImage};

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

/// A copy of the demo scene in a temporary folder (its frames are linear: `transfer = "linear"`).
struct Demo {
    _dir: tempfile::TempDir,
    root: PathBuf,
}

impl Demo {
    fn new() -> Demo {
        let dir = tempfile::tempdir().expect("tmp");
        let root = dir.path().to_path_buf();
        for f in ["scene.toml", "frame.png", "frame_with_object.png", "mask.png", "mask_soft.png"] {
            std::fs::copy(common::demo_dir().join(f), root.join(f)).expect("copy");
        }
        Demo { _dir: dir, root }
    }
    fn scene(&self) -> PathBuf {
        self.root.join("scene.toml")
    }
    fn image(&self, name: &str) -> RgbImage {
        image::open(self.root.join(name)).expect("open").into_rgb8()
    }
    fn save(&self, name: &str, img: &RgbImage) {
        img.save(self.root.join(name)).expect("save");
    }
}

fn run(args: &[&str]) -> std::process::Output {
    Command::new(BIN).args(args).env("XDG_RUNTIME_DIR", std::env::temp_dir()).output().expect("run umbra")
}

/// `umbra estimate SCENE --mask photo --json`: the result file, or a panic with stderr.
fn estimate_photo(scene: &Path, extra: &[&str]) -> serde_json::Value {
    let json = scene.with_file_name("result.json");
    let s = scene.to_str().unwrap();
    let mut args =
        vec!["estimate", s, "--mask", "photo", "--scorer", "cpu", "--quiet", "--json", json.to_str().unwrap()];
    args.extend(extra);
    let out = run(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&std::fs::read(json).expect("result")).expect("json")
}

fn angle(result: &serde_json::Value) -> f64 {
    result["angle_to_truth_deg"].as_f64().expect("angle")
}

fn light(result: &serde_json::Value) -> [f64; 3] {
    let v = &result["light"];
    [0, 1, 2].map(|i| v[i].as_f64().unwrap())
}

fn degrees_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    dot.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Darkens a rectangle (another object's shadow) in an image.
fn darken(img: &mut RgbImage, x: std::ops::Range<u32>, y: std::ops::Range<u32>, factor: f32) {
    for yy in y {
        for xx in x.clone() {
            let p = img.get_pixel_mut(xx, yy);
            *p = Rgb(p.0.map(|v| (v as f32 * factor).round() as u8));
        }
    }
}

/// The image seen by a camera moved by (dx, dy) pixels (bilinear; the content moves by −d).
fn shifted(img: &RgbImage, dx: f64, dy: f64) -> RgbImage {
    let (w, h) = img.dimensions();
    RgbImage::from_fn(w, h, |x, y| {
        let (sx, sy) = ((x as f64 + dx).clamp(0.0, (w - 1) as f64), (y as f64 + dy).clamp(0.0, (h - 1) as f64));
        let (x0, y0) = (sx.floor() as u32, sy.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (sx - x0 as f64, sy - y0 as f64);
        let at = |xx, yy| img.get_pixel(xx, yy).0.map(f64::from);
        let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
        Rgb([0, 1, 2].map(|k| {
            let v = (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy;
            v.round().clamp(0.0, 255.0) as u8
        }))
    })
}

#[test]
fn a_clean_pair_gives_the_light_and_says_how() {
    let demo = Demo::new();
    let r = estimate_photo(&demo.scene(), &[]);
    assert!(angle(&r) < 0.1, "angle {}", angle(&r));
    let m = &r["mask_preprocessing"];
    assert_eq!(m["route"], "pair");
    assert!((m["umbra_ratio"].as_f64().unwrap() - 0.45).abs() < 0.05, "{m}");
    assert!(m["shift"][0].as_f64().unwrap().abs() < 0.02, "{m}");
    assert_eq!(r["mask"].as_str().map(|s| s.ends_with("frame_with_object.png")), Some(true));
}

#[test]
fn exposure_white_balance_noise_and_a_subpixel_shift_are_undone() {
    let clean = estimate_photo(&Demo::new().scene(), &[]);
    let demo = Demo::new();
    let mut photo = shifted(&demo.image("frame_with_object.png"), 0.3, -0.2);
    let mut rng = common::Rng::new(5);
    for p in photo.pixels_mut() {
        let gains = [0.8f64, 0.9, 1.05];
        *p = Rgb([0, 1, 2].map(|k| {
            let noise = (rng.unit() - 0.5) * 4.0;
            (p.0[k] as f64 * gains[k] + noise).round().clamp(0.0, 255.0) as u8
        }));
    }
    demo.save("frame_with_object.png", &photo);
    let r = estimate_photo(&demo.scene(), &[]);
    let m = &r["mask_preprocessing"];
    assert!((m["gain"][0].as_f64().unwrap() - 0.8).abs() < 0.03, "{m}");
    assert!((m["gain"][2].as_f64().unwrap() - 1.05).abs() < 0.03, "{m}");
    assert!((m["shift"][0].as_f64().unwrap() - 0.3).abs() < 0.05, "{m}");
    assert!((m["shift"][1].as_f64().unwrap() + 0.2).abs() < 0.05, "{m}");
    // The shift moved the shadow in the photo; the light is the same within a tenth of a degree.
    let moved = degrees_between(light(&r), light(&clean));
    assert!(moved < 0.15, "{moved}° from the clean pair's answer");
}

#[test]
fn other_shadows_cancel_when_in_both_photos_and_are_dropped_when_far_from_the_object() {
    let clean = estimate_photo(&Demo::new().scene(), &[]);
    // A shadow present in both photos (a pole outside the picture): the ratio cancels it.
    let both = Demo::new();
    for name in ["frame.png", "frame_with_object.png"] {
        let mut img = both.image(name);
        darken(&mut img, 520..600, 380..460, 0.5);
        both.save(name, &img);
    }
    let r = estimate_photo(&both.scene(), &[]);
    let moved = degrees_between(light(&r), light(&clean));
    assert!(moved < 0.01, "{moved}°: {}", r["mask_preprocessing"]);
    // A shadow only in the photo with the object (a person walked in), far from the object.
    let one = Demo::new();
    let mut img = one.image("frame_with_object.png");
    darken(&mut img, 520..600, 380..460, 0.5);
    one.save("frame_with_object.png", &img);
    let r = estimate_photo(&one.scene(), &[]);
    let moved = degrees_between(light(&r), light(&clean));
    assert!(moved < 0.01, "{moved}°: {}", r["mask_preprocessing"]);
    let dropped = r["mask_preprocessing"]["dropped"].as_array().expect("dropped");
    assert!(dropped.iter().any(|n| n.as_u64().unwrap() >= 80 * 80 - 10), "{dropped:?}");
}

#[test]
fn a_camera_that_moved_between_the_photos_is_refused() {
    let demo = Demo::new();
    let photo = shifted(&demo.image("frame_with_object.png"), 5.0, 0.0);
    demo.save("frame_with_object.png", &photo);
    let out = run(&["estimate", demo.scene().to_str().unwrap(), "--mask", "photo", "--scorer", "cpu"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("camera moved") && err.contains("inputs.frame_with_object"), "{err}");
}

#[test]
fn umbra_mask_writes_the_masks_in_the_frames_pixels() {
    let demo = Demo::new();
    let (out, soft) = (demo.root.join("m/mask.png"), demo.root.join("m/soft.png"));
    let s = demo.scene();
    let r = run(&["mask", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--soft", soft.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let mask = image::open(&out).expect("mask").into_luma8();
    let truth = image::open(demo.root.join("mask.png")).expect("gt").into_luma8();
    assert_eq!(mask.dimensions(), truth.dimensions());
    // The extracted mask is the true visible shadow but for edge pixels.
    let differ = mask.pixels().zip(truth.pixels()).filter(|(a, b)| (a.0[0] > 127) != (b.0[0] > 127)).count();
    let shadow = truth.pixels().filter(|p| p.0[0] > 127).count();
    assert!(shadow > 1000 && differ * 50 < shadow, "{differ} of {shadow} pixels differ");
    let soft = image::open(&soft).expect("soft").into_luma8();
    assert!(soft.pixels().any(|p| p.0[0] > 0 && p.0[0] < 255), "a soft mask has penumbra values");
}

#[test]
fn a_scene_of_two_photos_and_no_mask_loads_and_photo_is_reserved() {
    let demo = Demo::new();
    let text = std::fs::read_to_string(demo.scene()).unwrap();
    let no_mask: String = text.lines().filter(|l| !l.starts_with("mask = ")).collect::<Vec<_>>().join("\n");
    std::fs::write(demo.scene(), &no_mask).unwrap();
    let json = demo.root.join("r.json");
    let s = demo.scene();
    let out = run(&["estimate", s.to_str().unwrap(), "--scorer", "cpu", "--json", json.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(r["mask_preprocessing"]["route"], "pair");
    assert!(angle(&r) < 0.1);

    std::fs::write(demo.scene(), text.replace("[inputs.masks]", "[inputs.masks]\nphoto = \"mask.png\"")).unwrap();
    let out = run(&["estimate", s.to_str().unwrap(), "--scorer", "cpu"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("inputs.masks.photo"));
}

#[test]
fn eval_runs_a_synthetic_set_on_the_photo_masks() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (set, out) = (tmp.path().join("set"), tmp.path().join("out"));
    let (s, o) = (set.to_str().unwrap(), out.to_str().unwrap());
    let made = run(&["synth", s, "--count", "3", "--seed", "4", "--size", "320x240", "--models", "none"]);
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let r = run(&["eval", s, "--out", o, "--mask", "photo", "--scorer", "cpu", "--no-pictures"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(summary["mask"], "photo");
    assert_eq!(summary["failed"], 0, "{summary}");
    let mean = summary["mean_angle_deg"].as_f64().expect("angles");
    assert!(mean < 0.3, "mean angle {mean}° on clean synthetic pairs");
}

#[test]
fn umbra_egt_saves_the_photos_light_as_the_truth_keeping_the_file_and_guards_a_known_one() {
    let demo = Demo::new();
    let s = demo.scene();
    let before = std::fs::read_to_string(&s).unwrap();
    // The demo's truth is known (gt): writing over it needs --force, and the file is left as it was.
    let refused = run(&["egt", s.to_str().unwrap(), "--write", "--scorer", "cpu"]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("truth.kind"));
    assert_eq!(std::fs::read_to_string(&s).unwrap(), before);
    let forced = run(&["egt", s.to_str().unwrap(), "--write", "--force", "--scorer", "cpu"]);
    assert!(forced.status.success(), "{}", String::from_utf8_lossy(&forced.stderr));
    let after = std::fs::read_to_string(&s).unwrap();
    assert!(after.contains("kind = \"egt\""), "{after}");
    assert_eq!(after.lines().next(), before.lines().next(), "the file's comments stay");
    // The saved light is the photos' estimate: the old truth within a tenth of a degree.
    let reloaded = umbra::pipeline::load_scene(&s).expect("reloads");
    let truth = reloaded.truth.expect("truth");
    let old = estimate_photo(&Demo::new().scene(), &[]);
    let light = light(&old);
    assert!(degrees_between(truth.light.to_array(), light) < 1e-6);
    assert!(degrees_between(truth.light.to_array(), [0.608748602993, 0.426250360690, 0.669130606359]) < 0.1);
}

/// The demo scene as one photo: `[inputs] frame` removed, so `--mask photo` takes the single
/// route (the pose is in the scene file).
fn single_photo_demo() -> Demo {
    let demo = Demo::new();
    let text = std::fs::read_to_string(demo.scene()).unwrap();
    let one: String = text.lines().filter(|l| !l.starts_with("frame = ")).collect::<Vec<_>>().join("\n");
    std::fs::write(demo.scene(), one).unwrap();
    demo
}

#[test]
fn one_photo_alone_gives_the_light_on_the_single_route() {
    let pair = estimate_photo(&Demo::new().scene(), &[]);
    let demo = single_photo_demo();
    let r = estimate_photo(&demo.scene(), &[]);
    let m = &r["mask_preprocessing"];
    assert_eq!(m["route"], "single", "{m}");
    assert!(m.get("contrast_light").is_some(), "{m}");
    assert!((m["umbra_ratio"].as_f64().unwrap() - 0.45).abs() < 0.05, "{m}");
    assert!(angle(&r) < 0.06, "single route {}° (the pair route: {}°)", angle(&r), angle(&pair));
    // The mask it cut agrees with the pair route's almost everywhere.
    let (a, b) = (demo.root.join("single.png"), demo.root.join("pair.png"));
    let s = demo.scene();
    let out = run(&["mask", s.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("single"));
    let two = Demo::new();
    let out = run(&["mask", two.scene().to_str().unwrap(), "--out", b.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (a, b) = (image::open(a).unwrap().into_luma8(), image::open(b).unwrap().into_luma8());
    let shadow = b.pixels().filter(|p| p.0[0] > 127).count();
    let differ = a.pixels().zip(b.pixels()).filter(|(p, q)| (p.0[0] > 127) != (q.0[0] > 127)).count();
    assert!(shadow > 1000 && differ * 50 < shadow, "{differ} pixels differ of {shadow}");
}

#[test]
fn a_dark_striped_ground_and_another_shadow_do_not_fool_the_single_route() {
    // Dark stripes across the whole ground (as dark as the shadow: a threshold on darkness
    // would take them all), inside the shadow and out, and another object's shadow far away.
    let demo = single_photo_demo();
    let mut photo = demo.image("frame_with_object.png");
    let (w, h) = photo.dimensions();
    let object_color = |p: &Rgb<u8>| p.0[2] as i32 - p.0[0] as i32 > 60; // the demo's blue block
    for y in 0..h {
        for x in 0..w {
            let p = photo.get_pixel_mut(x, y);
            if (x + 2 * y) % 40 < 12 && !object_color(p) {
                *p = Rgb(p.0.map(|v| (v as f32 * 0.45).round() as u8));
            }
        }
    }
    darken(&mut photo, 20..120, 380..460, 0.45);
    demo.save("frame_with_object.png", &photo);
    let r = estimate_photo(&demo.scene(), &[]);
    assert_eq!(r["mask_preprocessing"]["route"], "single");
    assert!(angle(&r) < 0.3, "{}° on a striped ground", angle(&r));
}

#[test]
fn a_photo_without_the_objects_shadow_is_refused_on_the_single_route() {
    let demo = single_photo_demo();
    // The photo of the marker alone: nothing along any shadow outline is darker inside.
    std::fs::copy(demo.root.join("frame.png"), demo.root.join("frame_with_object.png")).unwrap();
    let s = demo.scene();
    let out = run(&["estimate", s.to_str().unwrap(), "--mask", "photo", "--scorer", "cpu"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stdout));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no shadow found") && err.contains("inputs.frame_with_object"), "{err}");
}

#[test]
fn a_shadow_across_the_marker_print_is_not_taken_for_a_camera_that_turned() {
    // Scene 10 of this set: a cube whose shadow covers the marker's black and white print on a
    // plain ground, the print the only texture in one quarter of the image. Shadowed black
    // beside shadowed white once passed as unchanged background and the pair was refused.
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tmp.path().join("set");
    let made = run(&["synth", set.to_str().unwrap(), "--count", "11", "--seed", "5", "--models", "none"]);
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let r = estimate_photo(&set.join("scene_010/scene.toml"), &[]);
    let m = &r["mask_preprocessing"];
    assert!(m["shift"][0].as_f64().unwrap().abs() < 0.02 && m["shift"][1].as_f64().unwrap().abs() < 0.02, "{m}");
    assert!(angle(&r) < 0.15, "{}°", angle(&r));
}

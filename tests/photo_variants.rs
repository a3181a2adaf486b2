//! Named photo variants: the scene format (`[inputs.photos.NAME]`, `--mask photo:NAME`), the photo
//! nuisances `umbra synth --photos` writes (each model doing what it says, checked against what
//! set.json records it drew), and `umbra eval --masks photos` reporting each variant as a mask
//! kind of its own.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use umbra::base::images::{LinearImage, Transfer};

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

fn run(args: &[&str]) -> std::process::Output {
    Command::new(BIN).args(args).env("XDG_RUNTIME_DIR", std::env::temp_dir()).output().expect("run umbra")
}

fn ok(out: std::process::Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn refused(out: std::process::Output) -> String {
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stdout));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A copy of the demo scene with `extra` appended to its scene file.
fn demo_with(extra: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tmp");
    for f in ["scene.toml", "frame.png", "frame_with_object.png", "mask.png", "mask_soft.png"] {
        std::fs::copy(common::demo_dir().join(f), dir.path().join(f)).expect("copy");
    }
    let scene = dir.path().join("scene.toml");
    let text = std::fs::read_to_string(&scene).expect("read") + extra;
    std::fs::write(&scene, text).expect("write");
    (dir, scene)
}

fn estimate(scene: &Path, mask: &str) -> std::process::Output {
    let json = scene.with_file_name("result.json");
    run(&["estimate", p(scene), "--mask", mask, "--scorer", "cpu", "--quiet", "--json", p(&json)])
}

#[test]
fn a_photo_variant_loads_and_is_chosen_with_photo_colon_name() {
    let (_dir, scene) = demo_with(
        "\n[inputs.photos.again]\nframe_with_object = \"frame_with_object.png\"\nframe = \"frame.png\"\n\
         \n[inputs.photos.alone]\nframe_with_object = \"frame_with_object.png\"\ntransfer = \"srgb\"\n",
    );
    let loaded = umbra::pipeline::load_scene(&scene).expect("loads");
    let names: Vec<&str> = loaded.inputs.photos.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["again", "alone"]);
    let again = &loaded.inputs.photos[0];
    assert_eq!(again.frame_with_object, scene.with_file_name("frame_with_object.png"));
    assert_eq!(again.frame.as_deref(), Some(scene.with_file_name("frame.png").as_path()));
    assert_eq!(again.transfer, None);
    assert_eq!(loaded.inputs.photos[1].frame, None);
    assert_eq!(loaded.inputs.photos[1].transfer, Some(Transfer::Srgb));
    let input = umbra::pipeline::photo_input(&loaded, "photo:again").expect("resolves");
    assert_eq!(input.transfer, loaded.transfer, "the camera's transfer by default");
    assert_eq!(input.photo_field, "inputs.photos.again.frame_with_object");

    // The same photos as `photo`: the same answer, named as the variant.
    ok(estimate(&scene, "photo"));
    let main = json(&scene.with_file_name("result.json"));
    ok(estimate(&scene, "photo:again"));
    let variant = json(&scene.with_file_name("result.json"));
    assert_eq!(main["light"], variant["light"]);
    assert_eq!(variant["mask_preprocessing"]["route"], "pair");
    assert!(variant["mask"].as_str().is_some_and(|m| m.ends_with("frame_with_object.png")), "{}", variant["mask"]);

    // `umbra mask` takes the variant too.
    let out = scene.with_file_name("m.png");
    let printed = ok(run(&["mask", p(&scene), "--mask", "photo:again", "--out", p(&out)]));
    assert!(printed.contains("against"), "{printed}");
}

#[test]
fn photo_variants_are_validated_with_their_fields() {
    for (extra, field) in [
        // A missing file is named with the variant's field when read.
        (
            "\n[inputs.photos.gone]\nframe_with_object = \"nowhere.png\"\nframe = \"frame.png\"\n",
            "inputs.photos.gone.frame_with_object",
        ),
        (
            "\n[inputs.photos.gone]\nframe_with_object = \"frame_with_object.png\"\nframe = \"nowhere.png\"\n",
            "inputs.photos.gone.frame",
        ),
        // Unknown keys and missing keys, named where they are.
        (
            "\n[inputs.photos.gone]\nframe_with_object = \"frame_with_object.png\"\nfram = \"frame.png\"\n",
            "inputs.photos.gone.fram",
        ),
        ("\n[inputs.photos.gone]\nframe = \"frame.png\"\n", "inputs.photos.gone.frame_with_object"),
        (
            "\n[inputs.photos.gone]\nframe_with_object = \"frame_with_object.png\"\ntransfer = \"log\"\n",
            "inputs.photos.gone.transfer",
        ),
        ("\n[inputs.photos.\"two words\"]\nframe_with_object = \"frame_with_object.png\"\n", "inputs.photos.two words"),
    ] {
        let (_dir, scene) = demo_with(extra);
        let err = refused(estimate(&scene, "photo:gone"));
        assert!(err.contains(field), "{extra}: {err}");
    }
}

#[test]
fn photo_names_are_reserved_in_masks_and_unknown_variants_are_listed() {
    for name in ["photo", "photo:x"] {
        let text = common::demo_text().replace("[inputs.masks]", &format!("[inputs.masks]\n\"{name}\" = \"mask.png\""));
        let dir = tempfile::tempdir().expect("tmp");
        let scene = dir.path().join("scene.toml");
        std::fs::write(&scene, text).expect("write");
        let err = umbra::scene::ParsedScene::load(&scene).expect_err("reserved").to_string();
        assert!(err.contains(&format!("inputs.masks.{name}")) && err.contains("reserved"), "{err}");
    }
    let (_dir, scene) = demo_with("\n[inputs.photos.b]\nframe_with_object = \"frame_with_object.png\"\n\n[inputs.photos.a]\nframe_with_object = \"frame_with_object.png\"\n");
    let err = refused(estimate(&scene, "photo:unknown"));
    assert!(err.contains("photo:unknown") || err.contains("\"unknown\""), "{err}");
    assert!(err.contains("known: photo:a, photo:b"), "{err}");
    // A variant without a reference takes the single route.
    let out = estimate(&scene, "photo:a");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

// ---------------------------------------------------------------------------------------------
// A small set with every photo variant.

/// The scene folders of a set, in order.
fn scenes(set: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(set)
        .expect("set")
        .map(|e| e.expect("entry").path())
        .filter(|d| d.join("scene.toml").is_file())
        .collect();
    dirs.sort();
    dirs
}

fn luminance(p: [f32; 3]) -> f64 {
    0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
}

fn read(path: &Path, transfer: Transfer) -> LinearImage {
    LinearImage::read(path, "test", transfer).unwrap_or_else(|e| panic!("{e}"))
}

/// What the extraction measures on variant `name` of a scene.
fn extraction(scene: &umbra::scene::Scene, name: &str) -> umbra::mask::photo::PhotoReport {
    let input = umbra::pipeline::photo_input(scene, &format!("photo:{name}")).expect("variant");
    umbra::pipeline::photo_mask_from(scene, &input).unwrap_or_else(|e| panic!("{name}: {e}")).report
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn synth_photo_variants_model_what_they_say_and_eval_reports_each() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tmp.path().join("set");
    ok(run(&[
        "synth",
        p(&set),
        "--count",
        "3",
        "--seed",
        "3",
        "--size",
        "320x240",
        "--ground",
        "textured",
        "--models",
        "none",
        "--objects",
        "cube,box,cylinder",
        "--photos",
        "all",
    ]));
    let record = json(&set.join("set.json"));
    let all = ["exposure", "white-balance", "noise", "jpeg", "shift", "distractor", "sun", "photo-like", "single"];
    assert_eq!(record["options"]["photos"], serde_json::json!(all));
    let mut checked_gain = 0;
    for (dir, scene_record) in scenes(&set).iter().zip(record["scenes"].as_array().expect("scenes")) {
        let scene = umbra::pipeline::load_scene(&dir.join("scene.toml")).expect("loads");
        let photos = scene_record["photos"].as_array().expect("photos");
        let by_name = |n: &str| photos.iter().find(|v| v["name"] == n).unwrap_or_else(|| panic!("{n} recorded"));
        // Every variant is declared as recorded, and its files load.
        let declared: Vec<&str> = scene.inputs.photos.iter().map(|v| v.name.as_str()).collect();
        let mut sorted = all.to_vec();
        sorted.sort();
        assert_eq!(declared, sorted);
        for v in photos {
            let name = v["name"].as_str().expect("name");
            let input = umbra::pipeline::photo_input(&scene, &format!("photo:{name}")).expect("declared");
            assert_eq!(input.photo, dir.join(v["frame_with_object"].as_str().expect("file")), "{name}");
            assert_eq!(
                input.reference.as_ref().map(|r| r.file_name().map(|f| f.to_owned())),
                v["frame"].as_str().map(|f| Some(f.into()))
            );
            // The frames are sRGB-encoded PNGs (the camera's transfer) unless a variant says otherwise.
            let transfer = if v["transfer"] == "linear" { Transfer::Linear } else { Transfer::Srgb };
            assert_eq!(input.transfer, transfer, "{name}");
            let photo = read(&input.photo, transfer);
            assert_eq!((photo.width, photo.height), (320, 240), "{name}");
            if let Some(r) = &input.reference {
                read(r, transfer);
            }
        }
        let clean = read(&dir.join("frame_with_object.png"), Transfer::Srgb);
        let frame = read(&dir.join("frame.png"), Transfer::Srgb);

        // exposure and white balance: the measured gain is the drawn one where nothing clipped.
        let e = by_name("exposure");
        if f(&e["clipped_fraction"]) == 0.0 {
            let g = f(&e["exposure"]);
            let gain = extraction(&scene, "exposure").gain;
            assert!(gain.iter().all(|m| (m / g - 1.0).abs() < 0.02), "exposure {g}: measured {gain:?}");
            checked_gain += 1;
        }
        let wb = by_name("white-balance");
        if f(&wb["clipped_fraction"]) == 0.0 {
            let gain = extraction(&scene, "white-balance").gain;
            for (c, m) in gain.iter().enumerate() {
                let g = f(&wb["white_balance"][c]);
                assert!((m / g - 1.0).abs() < 0.02, "white balance {c}: drawn {g}, measured {m}");
            }
        }

        // noise: the photo minus the clean one has the model's spread (σ² = a·v + b², and the
        // 8-bit sRGB steps' 1/12, in linear light: the step times the decoding's slope).
        let n = &by_name("noise")["noise"];
        let (a, b) = (f(&n["shot"]), f(&n["read"]));
        let noisy = read(&dir.join("photo_noise.png"), Transfer::Srgb);
        let step = |v: f64| {
            let e = umbra::base::images::srgb_encode(v);
            let up = |x: f64| f64::from(Transfer::Srgb.to_linear(x as f32));
            (up(e + 0.5 / 255.0) - up(e - 0.5 / 255.0)).abs()
        };
        let (mut measured, mut expected) = (0.0, 0.0);
        for (q, c) in noisy.pixels.iter().zip(&clean.pixels) {
            for k in 0..3 {
                let v = c[k] as f64;
                if v > 0.05 && v < 0.9 {
                    measured += (q[k] as f64 - v).powi(2);
                    expected += a * v + b * b + step(v).powi(2) / 12.0;
                }
            }
        }
        let ratio = (measured / expected).sqrt();
        assert!((ratio - 1.0).abs() < 0.1, "noise spread {ratio} × the model's");

        // jpeg: JPEG files, sRGB-encoded: decoded as sRGB they are the clean frames.
        let jpeg = dir.join("photo_jpeg.jpg");
        assert_eq!(&std::fs::read(&jpeg).expect("jpeg")[..2], &[0xff, 0xd8]);
        let decoded = read(&jpeg, Transfer::Srgb);
        let diffs: Vec<f64> =
            decoded.pixels.iter().zip(&clean.pixels).map(|(d, c)| luminance(*d) - luminance(*c)).collect();
        let bias = diffs.iter().sum::<f64>() / diffs.len() as f64;
        let spread = diffs.iter().map(|d| d.abs()).sum::<f64>() / diffs.len() as f64;
        eprintln!("jpeg q {}: bias {bias:.5}, mean |difference| {spread:.5}", by_name("jpeg")["jpeg_quality"]);
        assert!(bias.abs() < 0.003 && spread < 0.03, "JPEG decoded as sRGB: bias {bias}, mean |difference| {spread}");

        // shift: the extraction measures the drawn move of the principal point, same sign
        // (PhotoReport.shift: the photo's pixel x shows the reference's x + shift).
        let drawn = [f(&by_name("shift")["shift_px"][0]), f(&by_name("shift")["shift_px"][1])];
        let shift = extraction(&scene, "shift").shift;
        assert!(
            (shift[0] - drawn[0]).abs() < 0.05 && (shift[1] - drawn[1]).abs() < 0.05,
            "drawn {drawn:?}, measured {shift:?}"
        );

        // distractor: as many darker pixels as the record says it placed.
        let d = &by_name("distractor")["distractor"];
        if d["kind"] != "none" {
            let photo = read(&dir.join("photo_distractor.png"), Transfer::Srgb);
            let darker =
                photo.pixels.iter().zip(&clean.pixels).filter(|(p, c)| luminance(**p) < 0.9 * luminance(**c)).count();
            let recorded = f(&d["pixels"]);
            assert!((darker as f64 / recorded - 1.0).abs() < 0.25, "{darker} darker pixels, {recorded} recorded");
        }

        // sun: a penumbra. The sun photo differs from the point light's only along the shadow's
        // edge (a pixel with shadow and lit ground within two pixels), where it takes values
        // between the umbra's and the lit ground's: the fraction of the disk each point sees.
        let sun = read(&dir.join("photo_sun.png"), Transfer::Srgb);
        let (w, h) = (clean.width as i64, clean.height as i64);
        let ratio = |img: &LinearImage, i: usize| luminance(img.pixels[i]) / luminance(frame.pixels[i]).max(1e-3);
        let (mut differ, mut on_edge) = (0, 0);
        for i in 0..clean.pixels.len() {
            if (luminance(sun.pixels[i]) - luminance(clean.pixels[i])).abs() <= 2.0 / 255.0 {
                continue;
            }
            differ += 1;
            let (x, y) = (i as i64 % w, i as i64 / w);
            let near: Vec<f64> = (-2..=2)
                .flat_map(|dy| (-2..=2).map(move |dx| (x + dx, y + dy)))
                .filter(|&(xx, yy)| xx >= 0 && yy >= 0 && xx < w && yy < h)
                .map(|(xx, yy)| ratio(&clean, (yy * w + xx) as usize))
                .collect();
            let (lo, hi) = near.iter().fold((f64::MAX, f64::MIN), |(a, b), &r| (a.min(r), b.max(r)));
            let r = ratio(&sun, i);
            on_edge += (lo < 0.7 && hi > 0.95 && r > lo - 0.02 && r < hi + 0.02) as usize;
        }
        assert!(differ > 20, "the sun changed {differ} pixels");
        assert!(on_edge * 10 >= differ * 9, "{on_edge} of {differ} changed pixels are intermediate values on the edge");
    }
    assert!(checked_gain > 0, "no scene's exposure stayed unclipped: choose another seed");

    // eval: a row per variant, named photo:NAME, in folders without ':'.
    let out = tmp.path().join("eval");
    let printed =
        ok(run(&["eval", p(&set), "--out", p(&out), "--masks", "photos", "--scorer", "cpu", "--no-pictures"]));
    assert!(printed.contains("masks.md"), "{printed}");
    let table = common::read_csv(&out.join("masks.csv")).1;
    let names: Vec<&str> = table.iter().map(|r| r["mask"].as_str()).collect();
    let mut expected: Vec<String> = all.iter().map(|n| format!("photo:{n}")).collect();
    expected.sort();
    expected.insert(0, "photo".into());
    assert_eq!(names, expected);
    let summary = json(&out.join("masks.json"));
    assert_eq!(summary["masks"].as_array().expect("masks").len(), expected.len());
    for row in &table {
        assert!(!row["dir"].contains(':'), "{}", row["dir"]);
        assert!(out.join(&row["dir"]).join("summary.json").is_file(), "{}", row["dir"]);
        let mask = row["mask"].as_str();
        match mask {
            // The single route on the sun photo alone.
            "photo:single" => {
                assert_eq!(row["failed"], "0", "{row:?}");
                let max: f64 = row["max_angle_deg"].parse().expect("angle");
                assert!(max < 0.5, "single: max angle {max}°");
            }
            // Noise makes the marker's black cells (ratios of values near the extraction's
            // darkness limit) speckle into shadow beside the object, and photo-like adds clipping
            // of the white paper: on this set they are far off (70° and 47° at most, measured;
            // docs/measurements.md). Their rows are checked, not their angles.
            "photo:noise" | "photo:photo-like" => assert!(!row["scenes"].is_empty()),
            // The others measured at most 0.20° here (the clean pair 0.18°).
            _ => {
                assert_eq!(row["failed"], "0", "{mask}: {}", row["errors"]);
                let max: f64 = row["max_angle_deg"].parse().expect("angle");
                assert!(max < 0.3, "{mask}: max angle {max}°");
            }
        }
    }
    let md = std::fs::read_to_string(out.join("masks.md")).expect("masks.md");
    assert!(md.contains("[`photo:sun`](photo_sun/report.md)"), "{md}");
}

#[test]
fn eval_compare_takes_the_photo_variants_as_mask_kinds() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tmp.path().join("set");
    ok(run(&[
        "synth",
        p(&set),
        "--count",
        "2",
        "--seed",
        "3",
        "--size",
        "160x120",
        "--ground",
        "textured",
        "--models",
        "none",
        "--objects",
        "cube",
        "--photos",
        "sun",
    ]));
    // Only the second scene declares a variant `extra`: the first is left out of its runs.
    let second = scenes(&set)[1].join("scene.toml");
    let text = std::fs::read_to_string(&second).expect("read").replace(
        "[truth]",
        "[inputs.photos.extra]\nframe_with_object = \"frame_with_object.png\"\nframe = \"frame.png\"\n\n[truth]",
    );
    std::fs::write(&second, text).expect("write");
    let out = tmp.path().join("cmp");
    ok(run(&[
        "eval",
        p(&set),
        "--out",
        p(&out),
        "--compare",
        "--masks",
        "photos",
        "--m",
        "9",
        "--n",
        "17",
        "--scorer",
        "cpu",
        "--no-pictures",
    ]));
    let table = common::read_csv(&out.join("compare.csv")).1;
    let names: Vec<&str> = table.iter().map(|r| r["mask"].as_str()).collect();
    assert_eq!(names, ["photo", "photo:extra", "photo:sun"]);
    let counts: Vec<&str> = table.iter().map(|r| r["scenes"].as_str()).collect();
    assert_eq!(counts, ["2", "1", "2"], "a scene without the variant is left out of it");
    for r in &table {
        assert_eq!((r["thesis_failed"].as_str(), r["umbra_failed"].as_str()), ("0", "0"), "{r:?}");
    }
    assert!(out.join("photo_extra/umbra/summary.json").is_file());
}

#[test]
fn umbra_egt_takes_a_photo_variant_and_refuses_a_mask_file() {
    // The variant is the single photo: egt's light must be the single route's, saved as egt.
    let (_dir, scene) = demo_with("\n[inputs.photos.alone]\nframe_with_object = \"frame_with_object.png\"\n");
    let json_path = scene.with_file_name("egt.json");
    let text = ok(run(&[
        "egt",
        p(&scene),
        "--mask",
        "photo:alone",
        "--scorer",
        "cpu",
        "--json",
        p(&json_path),
        "--write",
        "--force",
    ]));
    assert!(text.contains("single route"), "{text}");
    let result = json(&json_path);
    assert_eq!(result["mask_preprocessing"]["route"], "single", "{result}");
    let after = std::fs::read_to_string(&scene).expect("read");
    assert!(after.contains("kind = \"egt\""), "{after}");
    // A mask that is not made from photos is refused, naming the flag.
    let err = refused(run(&["egt", p(&scene), "--mask", "gt", "--scorer", "cpu"]));
    assert!(err.contains("--mask") && err.contains("photo:NAME"), "{err}");
    // And the variant must exist.
    let err = refused(run(&["egt", p(&scene), "--mask", "photo:nowhere", "--scorer", "cpu"]));
    assert!(err.contains("nowhere"), "{err}");
}

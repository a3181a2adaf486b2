//! The calibrated bound (`uncertainty.radius50_deg` … `radius95_deg`) end to end, through the
//! real binary: it holds the truth and stays tight on an exact mask, widens on a faulty one,
//! takes in a declared size tolerance (which a mask alone cannot show), is refused with a clear
//! error when the tolerance is malformed, is reported by eval (coverage, reliability diagram)
//! and compare, and `umbra calibrate` refits and checks it on scenes it was not fitted on.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::*;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

fn umbra(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run umbra")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "umbra failed ({:?}):\n{}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `umbra estimate SCENE --json` with `extra` flags, parsed.
fn estimate(scene: &Path, extra: &[&str]) -> Value {
    let json = scene.with_file_name(format!("result_{}.json", extra.join("_").replace(['-', '/'], "")));
    let mut args = vec!["estimate", scene.to_str().unwrap(), "--json", json.to_str().unwrap(), "--quiet"];
    args.extend(extra);
    ok(&umbra(&args));
    serde_json::from_str(&std::fs::read_to_string(&json).expect("result file")).expect("result JSON")
}

fn radii(v: &Value) -> [f64; 4] {
    let u = &v["uncertainty"];
    ["radius50_deg", "radius68_deg", "radius90_deg", "radius95_deg"]
        .map(|k| u[k].as_f64().unwrap_or_else(|| panic!("uncertainty.{k} missing: {u}")))
}

fn angle(v: &Value) -> f64 {
    v["angle_to_truth_deg"].as_f64().expect("angle to truth")
}

#[test]
fn the_bound_holds_the_truth_tightly_on_an_exact_mask_and_widens_on_a_faulty_one() {
    let scene = TempScene::new(&demo_text());
    for method in ["umbra", "thesis"] {
        let exact = estimate(&scene.path, &["--method", method]);
        let r = radii(&exact);
        assert!(r.windows(2).all(|w| w[0] <= w[1]), "{method}: radii grow with the level: {r:?}");
        assert!(r[0] > 0.0, "{method}: {r:?}");
        assert!(angle(&exact) <= r[2], "{method}: the truth ({}°) within radius90 {}°", angle(&exact), r[2]);
        // Tight: the demo's exact mask pins the light to hundredths of a degree.
        assert!(r[2] < 0.1, "{method}: radius90 {}° on an exact mask", r[2]);
        // The near-best region keeps its keys and meaning beside the bound.
        let u = &exact["uncertainty"];
        for key in ["radius_deg", "ellipse", "boundary", "score", "tolerance", "bound"] {
            assert!(!u[key].is_null(), "{method}: uncertainty.{key}");
        }
        assert_eq!(u["bound"]["size_shift_deg"], 0.0);
        // The demo's soft mask (blurred, dimmed, noisy) is a faulty one: a wider bound that
        // still holds the truth.
        let soft = estimate(&scene.path, &["--method", method, "--mask", "soft"]);
        let rs = radii(&soft);
        assert!(rs[2] > 5.0 * r[2], "{method}: soft radius90 {}° vs exact {}°", rs[2], r[2]);
        assert!(angle(&soft) <= rs[2], "{method}: soft: the truth ({}°) within radius90 {}°", angle(&soft), rs[2]);
    }
    // The summary labels both.
    let out = ok(&umbra(&["estimate", scene.path.to_str().unwrap()]));
    assert!(out.contains("error bound  90 %: within"), "{out}");
    assert!(out.contains("near-best"), "{out}");
    assert!(out.contains("not an error bar"), "{out}");
}

#[test]
fn a_declared_size_tolerance_covers_an_object_of_the_wrong_size() {
    // The real object is 20 % taller than declared: the shadow is another light's exact shadow
    // of the declared object, so the mask shows no fault, and the answer is several degrees off.
    let shorter = demo_with("size = [1.0, 1.0, 1.0]", "size = [1.0, 1.0, 0.8333333333]");
    let scene = TempScene::new(&shorter);
    let plain = estimate(&scene.path, &[]);
    let error = angle(&plain);
    assert!(error > 3.0, "a 20 % taller object moves the answer by {error}°");
    assert!(radii(&plain)[2] < error, "without a declared tolerance, the mask alone cannot show it");

    let declared = TempScene::new(&shorter.replace(
        "size = [1.0, 1.0, 0.8333333333]",
        "size = [1.0, 1.0, 0.8333333333]\nsize_tolerance = [0.0, 0.0, 0.2]",
    ));
    let v = estimate(&declared.path, &[]);
    let r = radii(&v);
    let shift = v["uncertainty"]["bound"]["size_shift_deg"].as_f64().unwrap();
    assert!(shift > 3.0, "the declared tolerance allows a shift of {shift}°");
    assert!(angle(&v) <= r[2], "the truth ({}°) within radius90 {}°", angle(&v), r[2]);
    assert!(r[0] >= shift, "every level includes the size's shift: {r:?} vs {shift}");
    // One number applies to every axis.
    let all = TempScene::new(&demo_with("size = [1.0, 1.0, 1.0]", "size = [1.0, 1.0, 1.0]\nsize_tolerance = 0.1"));
    let v = estimate(&all.path, &[]);
    assert!(v["uncertainty"]["bound"]["size_shift_deg"].as_f64().unwrap() > 1.0);
}

#[test]
fn a_malformed_size_tolerance_is_refused_naming_the_file_and_the_field() {
    for bad in
        ["size_tolerance = 1.5", "size_tolerance = -0.1", "size_tolerance = [0.1, 0.1]", "size_tolerance = \"5%\""]
    {
        let scene = TempScene::new(&demo_with("size = [1.0, 1.0, 1.0]", &format!("size = [1.0, 1.0, 1.0]\n{bad}")));
        let json = scene.file("result.json");
        let out = umbra(&["estimate", scene.path.to_str().unwrap(), "--json", json.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("scene.toml"), "{bad}: {err}");
        assert!(err.contains("size_tolerance"), "{bad}: {err}");
        assert!(!json.exists(), "{bad}: nothing written");
    }
}

/// A small synthetic set: `count` scenes with the exact mask and the given error models.
fn synth(dir: &Path, count: &str, seed: &str, models: &str) {
    ok(&umbra(&[
        "synth",
        dir.to_str().unwrap(),
        "--count",
        count,
        "--seed",
        seed,
        "--size",
        "320x240",
        "--models",
        models,
        "--severity",
        "0.5,1",
        "--objects",
        "box,cylinder",
    ]));
}

#[test]
fn eval_and_compare_report_how_often_the_bound_holds() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    synth(&set, "3", "11", "missing");
    let out = tmp.path().join("eval");
    ok(&umbra(&["eval", set.to_str().unwrap(), "--out", out.to_str().unwrap(), "--masks", "all", "--no-pictures"]));
    // Per mask kind: coverage and the reliability diagram.
    let (header, rows) = read_csv(&out.join("masks.csv"));
    assert!(header.contains(&"coverage90".to_string()), "{header:?}");
    for r in &rows {
        let c: f64 = r["coverage90"].parse().expect("coverage90");
        assert!((0.0..=1.0).contains(&c));
        assert!(r["median_radius90_deg"].parse::<f64>().expect("median radius90") > 0.0);
    }
    let (_, levels) = read_csv(&out.join("reliability.csv"));
    let kinds: std::collections::BTreeSet<&str> = levels.iter().map(|r| r["group"].as_str()).collect();
    assert_eq!(kinds, ["gt", "missing"].into_iter().collect());
    assert_eq!(levels.len(), 8, "4 levels per kind");
    assert!(image::open(out.join("reliability.png")).is_ok());
    assert!(std::fs::read_to_string(out.join("masks.md")).unwrap().contains("within radius90"));
    // Each eval: its summary's coverage agrees with its per-scene rows.
    let gt = out.join("gt");
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(gt.join("summary.json")).unwrap()).unwrap();
    let (_, scenes) = read_csv(&gt.join("scenes.csv"));
    let inside = scenes
        .iter()
        .filter(|r| r["angle_deg"].parse::<f64>().unwrap() <= r["radius90_deg"].parse::<f64>().unwrap())
        .count();
    assert_eq!(summary["coverage"]["coverage90"].as_f64().unwrap(), inside as f64 / scenes.len() as f64);
    assert!(std::fs::read_to_string(gt.join("report.md")).unwrap().contains("Calibrated bound"));
    assert!(gt.join("reliability.png").exists());

    // compare: both methods' bounds side by side.
    let cmp = tmp.path().join("compare");
    ok(&umbra(&[
        "eval",
        set.to_str().unwrap(),
        "--out",
        cmp.to_str().unwrap(),
        "--compare",
        "--masks",
        "gt",
        "--no-pictures",
        "--m",
        "33",
        "--n",
        "65",
    ]));
    let md = std::fs::read_to_string(cmp.join("compare.md")).unwrap();
    assert!(md.contains("thesis: within radius90") && md.contains("umbra: within radius90"), "{md}");
}

#[test]
fn calibrate_refits_the_table_and_checks_it_on_other_scenes() {
    let tmp = tempfile::tempdir().unwrap();
    let (fit, check) = (tmp.path().join("fit"), tmp.path().join("check"));
    synth(&fit, "7", "21", "soft,missing,blobs");
    synth(&check, "2", "22", "soft,missing,blobs");
    let out = tmp.path().join("cal");
    let stdout = ok(&umbra(&[
        "calibrate",
        "--fit",
        fit.to_str().unwrap(),
        "--check",
        check.to_str().unwrap(),
        "--method",
        "umbra",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(stdout.contains("check: 90 % holds"), "{stdout}");
    // The refitted model is a bound model umbra reads, with a point per fitted estimate
    // (7 scenes × 8 masks: the 7 they list and the one extracted from their photos, less those
    // whose mask shows no fault).
    let model: umbra::search::bound::BoundModel =
        serde_json::from_str(&std::fs::read_to_string(out.join("bound_model.json")).unwrap()).expect("model");
    assert!((45..=56).contains(&model.umbra.points.len()), "{}", model.umbra.points.len());
    assert_eq!(model.thesis, umbra::search::bound::BoundModel::bundled().thesis, "thesis kept");
    let md = std::fs::read_to_string(out.join("calibration.md")).unwrap();
    for kind in ["| gt |", "| soft |", "| missing |", "| blobs |", "| photo |"] {
        assert!(md.contains(kind), "{kind} in\n{md}");
    }
    assert!(out.join("reliability_umbra.png").exists());
    // The set was evaluated under the output folder, resumably: a second run reuses the rows.
    assert!(out.join("eval").join("fit").join("umbra").join("gt").join("scenes").is_dir());

    // A folder that is neither a set nor eval results.
    let bad = umbra(&[
        "calibrate",
        "--fit",
        "/nonexistent/set",
        "--check",
        check.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("/nonexistent/set"));
}

//! The experiment commands end to end (`umbra eval`, `ablate`, `tradeoff`, `merge`): the real
//! binary on tiny sets written here (scene files plus exact visible-shadow masks from the CPU
//! scorer), small m × n for speed.
//!
//! - eval's summary equals the figures recomputed from its per-scene CSV rows;
//! - shard 1/2 + 2/2 merged equals one run (rows identical but for timing);
//! - a failing scene is a failed row, not a failed command; a split shadow is flagged;
//! - ablate's grid has the thesis's rows and columns; tradeoff's Pareto front is non-dominated;
//! - the pictures exist with sane sizes; a re-run resumes; Ctrl-C leaves only whole files.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::*;
use glam::DVec3;
use image::{GrayImage, Luma};
use serde_json::Value;
use umbra::base::mat3_rows;
use umbra::scene::camera::Camera;
use umbra::scene::mesh::Mesh;
use umbra::shadow::CpuScorer;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");
const SMALL: &[&str] = &["--m", "9", "--n", "17"];

fn umbra(args: &[&str]) -> Output {
    // These tests check the thesis's method's reports (caps, heatmaps); eval's default is
    // umbra's method now.
    let mut args: Vec<&str> = args.to_vec();
    if args.first() == Some(&"eval") && !args.contains(&"--method") {
        args.extend(["--method", "thesis"]);
    }
    Command::new(BIN).args(&args).output().expect("run umbra")
}

fn ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "umbra failed ({:?})\nstdout:\n{stdout}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

// ---------------------------------------------------------------------------------------------
// Tiny sets

/// One scene to write: camera, object, light; `mask` decides what goes into mask.png.
struct Spec {
    name: &'static str,
    camera: Camera,
    /// `[object]` lines.
    object: String,
    light: DVec3,
    kind: MaskKind,
}

enum MaskKind {
    /// The exact visible shadow of the light.
    Exact,
    /// All black: preprocessing finds no shadow, so the scene fails.
    Empty,
}

fn row(v: [f64; 3]) -> String {
    format!("[{:.15}, {:.15}, {:.15}]", v[0], v[1], v[2])
}

fn png(img: &GrayImage, path: &Path) {
    img.save(path).expect("write png");
}

/// Writes the scene folder: scene.toml, then the masks computed from the scene as umbra loads
/// it (so glTF placement is umbra's own): `mask.png` (also listed as `gt`) and `est.png`, the
/// exact mask shifted by 3 pixels (an estimator's error).
fn write_scene(set: &Path, spec: &Spec) {
    let dir = set.join(spec.name);
    std::fs::create_dir_all(&dir).expect("scene dir");
    let c = &spec.camera;
    let k = mat3_rows(c.k);
    let r = mat3_rows(c.r);
    let toml = format!(
        "[camera]\nimage_size = [{}, {}]\nK = [{}, {}, {}]\nR = [{}, {}, {}]\nt = {}\n\n[marker]\nsize = 1.0\n\n[object]\n{}\n\n\
         [inputs]\nmask = \"mask.png\"\n\n[inputs.masks]\ngt = \"mask.png\"\nest = \"est.png\"\n\n[truth]\nlight = {}\nkind = \"gt\"\n",
        c.width,
        c.height,
        row(k[0]),
        row(k[1]),
        row(k[2]),
        row(r[0]),
        row(r[1]),
        row(r[2]),
        row(c.t.to_array()),
        spec.object,
        row(spec.light.to_array())
    );
    std::fs::write(dir.join("scene.toml"), toml).expect("scene.toml");
    let scene = umbra::pipeline::load_scene(&dir.join("scene.toml")).expect("scene loads");
    let (w, h) = (c.width, c.height);
    let shadow = match spec.kind {
        MaskKind::Exact => {
            CpuScorer::new(&scene.camera, &scene.mesh, &vec![false; (w * h) as usize]).visible_shadow(spec.light)
        }
        MaskKind::Empty => vec![false; (w * h) as usize],
    };
    let at =
        |x: i64, y: i64| x >= 0 && y >= 0 && x < w as i64 && y < h as i64 && shadow[(y as u32 * w + x as u32) as usize];
    png(&GrayImage::from_fn(w, h, |x, y| Luma([if at(x as i64, y as i64) { 255 } else { 0 }])), &dir.join("mask.png"));
    png(
        &GrayImage::from_fn(w, h, |x, y| Luma([if at(x as i64 - 3, y as i64) { 255 } else { 0 }])),
        &dir.join("est.png"),
    );
}

const SIZE: u32 = 128;

fn cam(elevation: f64, azimuth: f64) -> Camera {
    orbit_camera(8.0, elevation, azimuth, 34.0, SIZE, SIZE)
}

fn cube() -> String {
    "kind = \"box\"\nsize = [1.0, 1.0, 1.0]".to_string()
}

/// Two boxes with a gap, as one glTF object: a shadow in two pieces.
fn twin_boxes(dir: &Path) -> String {
    let a = box_mesh(DVec3::new(0.4, 0.4, 0.8));
    let mut mesh = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    for dx in [-0.45, 0.45] {
        let base = mesh.vertices.len() as u32;
        mesh.vertices.extend(a.vertices.iter().map(|v| *v + DVec3::new(dx, 0.0, 0.0)));
        mesh.triangles.extend(a.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    std::fs::create_dir_all(dir).expect("dir");
    umbra::scene::object::write_gltf(&mesh, &dir.join("twin.gltf")).expect("write glTF");
    "kind = \"gltf\"\npath = \"twin.gltf\"".to_string()
}

/// Three exact cube scenes, a split-shadow scene and a scene whose mask is empty.
fn tiny_set(root: &Path) -> PathBuf {
    let set = root.join("set");
    let specs = [
        Spec {
            name: "a_cube",
            camera: cam(45.0, 20.0),
            object: cube(),
            light: light(140.0, 55.0),
            kind: MaskKind::Exact,
        },
        Spec {
            name: "b_cube",
            camera: cam(55.0, 200.0),
            object: cube(),
            light: light(330.0, 48.0),
            kind: MaskKind::Exact,
        },
        Spec {
            name: "c_cube",
            camera: cam(40.0, 100.0),
            object: cube(),
            light: light(230.0, 62.0),
            kind: MaskKind::Exact,
        },
        Spec {
            name: "d_twin",
            camera: cam(60.0, 0.0),
            object: twin_boxes(&set.join("d_twin")),
            light: light(270.0, 50.0),
            kind: MaskKind::Exact,
        },
        Spec {
            name: "e_empty",
            camera: cam(45.0, 60.0),
            object: cube(),
            light: light(200.0, 50.0),
            kind: MaskKind::Empty,
        },
    ];
    for s in &specs {
        write_scene(&set, s);
    }
    // Not a scene: ignored.
    std::fs::create_dir_all(set.join("notes")).expect("dir");
    set
}

// ---------------------------------------------------------------------------------------------
// Reading outputs

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A CSV file as its header and rows (`common::read_csv`).
fn csv(path: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    common::read_csv(path)
}

fn f(row: &BTreeMap<String, String>, col: &str) -> Option<f64> {
    row.get(col).filter(|s| !s.is_empty()).map(|s| s.parse().unwrap_or_else(|_| panic!("{col}: {s}")))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

fn png_size(path: &Path) -> (u32, u32) {
    image::image_dimensions(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Rows of an eval output by scene, timing removed.
fn rows_without_timing(out: &Path) -> BTreeMap<String, Value> {
    let mut rows = BTreeMap::new();
    for e in std::fs::read_dir(out.join("scenes")).expect("scenes/") {
        let path = e.expect("entry").path();
        let mut v = json(&path);
        if let Some(o) = v.get_mut("outcome").and_then(Value::as_object_mut) {
            o.remove("seconds");
            o.remove("seconds_refine");
        }
        rows.insert(path.file_name().expect("name").to_string_lossy().into_owned(), v);
    }
    rows
}

fn without(mut v: Value, keys: &[&str]) -> Value {
    if let Some(o) = v.as_object_mut() {
        for k in keys {
            o.remove(*k);
        }
    }
    v
}

// ---------------------------------------------------------------------------------------------
// eval

/// A temporary folder, or one kept for inspection.
enum KeepOrTemp {
    Temp(tempfile::TempDir),
    Kept(PathBuf),
}

impl KeepOrTemp {
    fn path(&self) -> &Path {
        match self {
            KeepOrTemp::Temp(t) => t.path(),
            KeepOrTemp::Kept(p) => p,
        }
    }
}

#[test]
fn eval_summary_equals_the_figures_of_its_rows() {
    let tmp = tempfile::tempdir().expect("tmp");
    // UMBRA_KEEP_OUTPUT=1 keeps the set and outputs for a look at the pictures.
    let tmp = if std::env::var_os("UMBRA_KEEP_OUTPUT").is_some() {
        let kept = tmp.keep();
        eprintln!("outputs kept in {}", kept.display());
        KeepOrTemp::Kept(kept)
    } else {
        KeepOrTemp::Temp(tmp)
    };
    let set = tiny_set(tmp.path());
    let out = tmp.path().join("eval");
    let stdout = ok(&umbra(&[&["eval", p(&set), "--out", p(&out)], SMALL].concat()));
    assert!(stdout.contains("5 scenes, 1 failed"), "{stdout}");

    let summary = json(&out.join("summary.json"));
    let (header, rows) = csv(&out.join("scenes.csv"));
    for col in ["scene", "iou_initial", "iou", "angle_initial_deg", "angle_deg", "evaluations", "seconds", "status"] {
        assert!(header.iter().any(|h| h == col), "column {col}");
    }
    let names: Vec<&str> = rows.iter().map(|r| r["scene"].as_str()).collect();
    assert_eq!(names, ["a_cube", "b_cube", "c_cube", "d_twin", "e_empty"], "sorted scenes, `notes` ignored");

    // The failed scene is a row with its error, and counted.
    let failed: Vec<_> = rows.iter().filter(|r| r["status"] == "failed").collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0]["scene"], "e_empty");
    assert!(failed[0]["error"].contains("no shadow pixels"), "{}", failed[0]["error"]);
    assert_eq!(summary["scenes"], 5);
    assert_eq!(summary["failed"], 1);

    // Every figure of the summary from the rows, in set order.
    let ok_rows: Vec<_> = rows.iter().filter(|r| r["status"] == "ok").collect();
    let angles: Vec<f64> = ok_rows.iter().filter_map(|r| f(r, "angle_deg")).collect();
    let ious: Vec<f64> = ok_rows.iter().filter_map(|r| f(r, "iou")).collect();
    assert_eq!(angles.len(), 4);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let mut sorted = angles.clone();
    sorted.sort_by(f64::total_cmp);
    let median = (sorted[1] + sorted[2]) / 2.0;
    let share = |lim: f64| angles.iter().filter(|&&a| a < lim).count() as f64 / angles.len() as f64;
    let figure = |k: &str| summary[k].as_f64().unwrap_or_else(|| panic!("summary.{k}: {}", summary[k]));
    assert!(close(figure("mean_angle_deg"), mean(&angles)), "mean angle");
    assert!(close(figure("median_angle_deg"), median), "median angle");
    assert!(close(figure("max_angle_deg"), sorted[3]), "max angle");
    assert!(close(figure("share_under_1deg"), share(1.0)));
    assert!(close(figure("share_under_5deg"), share(5.0)));
    assert!(close(figure("mean_iou"), mean(&ious)), "mean IoU");
    let initial: Vec<f64> = ok_rows.iter().filter_map(|r| f(r, "iou_initial")).collect();
    assert!(close(figure("mean_initial_iou"), mean(&initial)));
    let secs: Vec<f64> = ok_rows.iter().filter_map(|r| f(r, "seconds")).collect();
    assert!(close(figure("mean_seconds"), mean(&secs)));
    // Exact masks of cubes: the light comes back (tiny caps, so a loose bound).
    for r in &ok_rows {
        assert!(f(r, "angle_deg").unwrap_or(90.0) < 5.0, "{}: {:?}", r["scene"], r.get("angle_deg"));
    }

    // The split shadow is flagged in the row, the CSV and the report.
    let twin = rows.iter().find(|r| r["scene"] == "d_twin").expect("d_twin");
    assert_eq!(twin["shadow_components"], "2", "{twin:?}");
    assert_eq!(twin["shadow_components_kept"], "1");
    assert!(twin["preprocessing_note"].starts_with("preprocessing keeps 1 of 2 shadow components;"), "{twin:?}");
    let dropped: usize = twin["shadow_px_dropped"].parse().expect("px");
    assert!(dropped > 20, "{dropped}");
    assert_eq!(summary["preprocessing_flagged"], serde_json::json!(["d_twin"]));
    for r in rows.iter().filter(|r| r["scene"] != "d_twin" && r["status"] == "ok") {
        assert_eq!(r["shadow_components"], "1");
        assert_eq!(r["preprocessing_note"], "");
    }

    // The report quotes the thesis and has every scene.
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    for needle in [
        "0.407°",
        "0.267°",
        "1.404°",
        "0.888",
        "11.7°",
        "12.2°",
        "Table 4",
        "Table 5",
        "| a_cube |",
        "| e_empty |",
        "d_twin",
        "preprocessing keeps 1 of 2",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}");
    }

    // Pictures: the overlay has two mask-sized panels (scaled up), the heatmap one panel per cap.
    let (ow, oh) = png_size(&out.join("overlays/a_cube.png"));
    assert!(ow >= 2 * SIZE && oh >= SIZE && ow < 4000 && oh < 2000, "overlay {ow} × {oh}");
    let (hw, hh) = png_size(&out.join("heatmaps/a_cube.png"));
    assert!(hw >= 3 * 300 && hh >= 300 && hw < 3000 && hh < 1000, "heatmap {hw} × {hh} (3 caps)");
    assert!(!out.join("overlays/e_empty.png").exists());
    assert!(md.contains("](overlays/a_cube.png)") && md.contains("](heatmaps/a_cube.png)"));

    // A re-run resumes every finished scene and rewrites nothing but the reports; a changed
    // scene runs again.
    let before = std::fs::read(out.join("scenes/a_cube.json")).expect("row");
    let stdout = ok(&umbra(&[&["eval", p(&set), "--out", p(&out)], SMALL].concat()));
    assert!(stdout.contains("(4 resumed)"), "{stdout}");
    assert_eq!(std::fs::read(out.join("scenes/a_cube.json")).expect("row"), before);
    let scene = set.join("b_cube/scene.toml");
    let text = std::fs::read_to_string(&scene).expect("scene");
    std::fs::write(&scene, text.replace("kind = \"gt\"", "kind = \"egt\"")).expect("scene");
    let stdout = ok(&umbra(&[&["eval", p(&set), "--out", p(&out)], SMALL].concat()));
    assert!(stdout.contains("(3 resumed)"), "{stdout}");
    let b = json(&out.join("scenes/b_cube.json"));
    assert_eq!(b["outcome"]["truth_kind"], "egt");

    // Another mask by name.
    let est = tmp.path().join("eval_est");
    ok(&umbra(&[&["eval", p(&set), "--out", p(&est), "--mask", "est", "--no-pictures"], SMALL].concat()));
    let s = json(&est.join("summary.json"));
    assert_eq!(s["mask"], "est");
    assert!(!est.join("overlays").exists());
}

#[test]
fn eval_shards_merged_equal_one_run() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    let one = tmp.path().join("one");
    ok(&umbra(&[&["eval", p(&set), "--out", p(&one), "--r", "2"], SMALL].concat()));
    let (s1, s2, merged) = (tmp.path().join("s1"), tmp.path().join("s2"), tmp.path().join("merged"));
    let out1 = ok(&umbra(&[&["eval", p(&set), "--out", p(&s1), "--r", "2", "--shard", "1/2"], SMALL].concat()));
    assert!(out1.contains("shard 1/2"), "{out1}");
    assert!(!s1.join("summary.json").exists(), "a shard writes no reports");
    ok(&umbra(&[&["eval", p(&set), "--out", p(&s2), "--r", "2", "--shard", "2/2"], SMALL].concat()));
    // Scenes 1, 3, 5 in shard 1; 2, 4 in shard 2.
    assert_eq!(std::fs::read_dir(s1.join("scenes")).expect("s1").count(), 3);
    assert_eq!(std::fs::read_dir(s2.join("scenes")).expect("s2").count(), 2);

    // A merge with a shard missing is refused, naming it.
    let refused = umbra(&["merge", "--out", p(&merged), p(&s1)]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("shard 2/2 missing"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );

    ok(&umbra(&["merge", "--out", p(&merged), p(&s1), p(&s2)]));
    assert_eq!(rows_without_timing(&merged), rows_without_timing(&one));
    let timing = ["mean_seconds", "median_seconds", "total_seconds", "set"];
    assert_eq!(without(json(&merged.join("summary.json")), &timing), without(json(&one.join("summary.json")), &timing));
    let strip = |path: &Path| {
        let (_, rows) = csv(path);
        rows.into_iter()
            .map(|mut r| {
                r.remove("seconds");
                r
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(&merged.join("scenes.csv")), strip(&one.join("scenes.csv")));
    for name in ["a_cube", "b_cube", "c_cube", "d_twin"] {
        assert_eq!(
            std::fs::read(merged.join(format!("overlays/{name}.png"))).ok(),
            std::fs::read(one.join(format!("overlays/{name}.png"))).ok(),
            "{name}"
        );
        assert_eq!(
            std::fs::read(merged.join(format!("heatmaps/{name}.png"))).ok(),
            std::fs::read(one.join(format!("heatmaps/{name}.png"))).ok(),
            "{name}"
        );
    }

    // Parts of different experiments are refused.
    let other = tmp.path().join("other");
    ok(&umbra(&[&["eval", p(&set), "--out", p(&other), "--r", "1", "--shard", "2/2"], SMALL].concat()));
    let refused = umbra(&["merge", "--out", p(&tmp.path().join("bad")), p(&s1), p(&other)]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("not a part of the same experiment"));
}

// ---------------------------------------------------------------------------------------------
// ablate

#[test]
fn ablate_has_the_thesis_grid_and_shards_merge_in_one_folder() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    // Two scenes are enough here.
    for name in ["c_cube", "d_twin", "e_empty"] {
        std::fs::remove_dir_all(set.join(name)).expect("rm");
    }
    let out = tmp.path().join("ablate");
    let args = ["ablate", p(&set), "--out", p(&out), "--m", "9", "--n", "17", "--resolutions", "5x9,9x17"];
    ok(&umbra(&args));
    let (header, rows) = csv(&out.join("ablation.csv"));
    assert_eq!(
        header,
        ["scene", "alpha_deg", "r", "s", "m", "n", "iou", "iou_change_pct", "angle_deg", "angle_change_pct", "status"]
    );
    assert_eq!(rows.len(), 2 * 29);
    let rs = [(1, 0), (2, 1), (2, 2), (2, 3), (3, 1), (3, 2), (3, 3)];
    for (k, scene) in ["a_cube", "b_cube"].iter().enumerate() {
        let block = &rows[29 * k..29 * (k + 1)];
        assert_eq!((block[0]["alpha_deg"].as_str(), block[0]["r"].as_str(), block[0]["s"].as_str()), ("-", "0", "0"));
        assert_eq!(f(&block[0], "iou_change_pct"), Some(0.0));
        assert_eq!(f(&block[0], "angle_change_pct"), Some(0.0));
        let (iou0, angle0) = (f(&block[0], "iou").expect("iou"), f(&block[0], "angle_deg").expect("angle"));
        let mut line = 1;
        for alpha in ["5", "15", "30", "45"] {
            for (r, s) in rs {
                let row = &block[line];
                assert_eq!(row["scene"], *scene);
                assert_eq!(
                    (row["alpha_deg"].as_str(), row["r"].as_str(), row["s"].as_str()),
                    (alpha, r.to_string().as_str(), s.to_string().as_str())
                );
                assert_eq!(row["status"], "ok");
                let (iou, angle) = (f(row, "iou").expect("iou"), f(row, "angle_deg").expect("angle"));
                // The thesis's percentages: how much each value improved on the initial one.
                assert!(close(f(row, "iou_change_pct").expect("pct"), (iou - iou0) / iou0 * 100.0));
                assert!(close(f(row, "angle_change_pct").expect("pct"), (angle0 - angle) / angle0 * 100.0));
                line += 1;
            }
        }
    }
    // The resolution study: per α, the mean over the seven (r, s) pairs (how Table 3 relates
    // to Table 2 in the thesis).
    let (_, res) = csv(&out.join("resolution.csv"));
    assert_eq!(res.len(), 2 * (2 * 4 + 4));
    let cell = res.iter().find(|r| r["m"] == "9" && r["scene"] == "a_cube" && r["alpha_deg"] == "30").expect("cell");
    let grid: Vec<f64> = rows[..29].iter().filter(|r| r["alpha_deg"] == "30").filter_map(|r| f(r, "iou")).collect();
    assert!(close(f(cell, "iou").expect("iou"), grid.iter().sum::<f64>() / 7.0));
    let md = std::fs::read_to_string(out.join("ablation.md")).expect("ablation.md");
    for needle in [
        "## Table 2",
        "## Appendix A",
        "### a_cube",
        "## Table 3",
        "(a) Resolution 5 × 9",
        "(b) Resolution 9 × 17",
        "| - | 0 | 0 |",
        "(0.00%)",
        "**Avg.**",
        "Angle to GT",
    ] {
        assert!(md.contains(needle), "ablation.md lacks {needle:?}");
    }

    // Both shards into one folder, merged there: the same tables.
    let shared = tmp.path().join("shared");
    let shard = |k: &str| {
        ok(&umbra(&[
            "ablate",
            p(&set),
            "--out",
            p(&shared),
            "--m",
            "9",
            "--n",
            "17",
            "--resolutions",
            "5x9,9x17",
            "--shard",
            k,
        ]))
    };
    shard("2/2");
    shard("1/2");
    ok(&umbra(&["merge", "--out", p(&shared), p(&shared)]));
    let strip = |path: &Path| csv(path).1;
    assert_eq!(strip(&shared.join("ablation.csv")), strip(&out.join("ablation.csv")));
    assert_eq!(strip(&shared.join("resolution.csv")), strip(&out.join("resolution.csv")));
}

// ---------------------------------------------------------------------------------------------
// tradeoff

#[test]
fn tradeoff_front_is_non_dominated_and_presets_are_placed() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    for name in ["b_cube", "c_cube", "d_twin", "e_empty"] {
        std::fs::remove_dir_all(set.join(name)).expect("rm");
    }
    let out = tmp.path().join("tradeoff");
    let stdout = ok(&umbra(&[
        "tradeoff",
        p(&set),
        "--out",
        p(&out),
        "--mn",
        "5x9,9x17",
        "--alpha-deg",
        "15,30",
        "--r",
        "1,2",
        "--s",
        "1,3",
    ]));
    assert!(stdout.contains("preset       fast"), "{stdout}");
    let (_, rows) = csv(&out.join("tradeoff.csv"));
    // 2 resolutions × 2 α × (r 1 with one s + r 2 with two) + the three presets.
    assert_eq!(rows.len(), 2 * 2 * 3 + 3);
    for name in ["fast", "default", "precise"] {
        assert_eq!(rows.iter().filter(|r| r["preset"] == name).count(), 1, "preset {name}");
    }
    for (value, front) in [("mean_angle_deg", "pareto_angle"), ("mean_iou", "pareto_iou")] {
        let sign = if value == "mean_iou" { -1.0 } else { 1.0 };
        let pts: Vec<(f64, f64, bool)> = rows
            .iter()
            .map(|r| {
                (
                    f(r, "refine_seconds_per_scene").expect("time"),
                    sign * f(r, value).expect("value"),
                    r[front] == "true",
                )
            })
            .collect();
        let dominated =
            |i: usize| pts.iter().any(|q| q.0 <= pts[i].0 && q.1 <= pts[i].1 && (q.0 < pts[i].0 || q.1 < pts[i].1));
        assert!(pts.iter().any(|p| p.2), "{front} is empty");
        for (i, p) in pts.iter().enumerate() {
            assert_eq!(p.2, !dominated(i), "{front} of row {i}: {p:?}");
        }
    }
    let (w, h) = png_size(&out.join("tradeoff.png"));
    assert!((1000..4000).contains(&w) && (400..1500).contains(&h), "chart {w} × {h}");
    let md = std::fs::read_to_string(out.join("tradeoff.md")).expect("tradeoff.md");
    for needle in
        ["## Presets", "## Pareto front", "`fast`", "`default`", "`precise`", "![time against accuracy](tradeoff.png)"]
    {
        assert!(md.contains(needle), "tradeoff.md lacks {needle:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Cancelling

#[test]
fn ctrl_c_leaves_whole_rows_and_a_rerun_resumes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    let out = tmp.path().join("eval");
    // Big enough caps that the run is still going when the first row lands.
    let args = [
        "eval",
        p(&set),
        "--out",
        p(&out),
        "--m",
        "129",
        "--n",
        "1025",
        "--r",
        "4",
        "--no-pictures",
        "--method",
        "thesis",
    ];
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    let started = std::time::Instant::now();
    while !out.join("scenes/a_cube.json").exists() && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let status = child.wait().expect("wait");
    if status.success() {
        eprintln!("the run finished before the signal arrived; nothing to check");
        return;
    }
    assert_eq!(status.code(), Some(130), "exit status after Ctrl-C");
    assert!(!out.join("summary.json").exists(), "no summary of a cancelled run");
    let mut rows = 0;
    for e in std::fs::read_dir(out.join("scenes")).expect("scenes") {
        let path = e.expect("entry").path();
        let name = path.file_name().expect("name").to_string_lossy().into_owned();
        assert!(!name.starts_with('.'), "a temporary file was left: {name}");
        json(&path); // whole, parseable
        rows += 1;
    }
    assert!((1..5).contains(&rows), "{rows} rows");
    let stdout = ok(&umbra(&args));
    assert!(stdout.contains(&format!("({rows} resumed)")), "{stdout}");
}

// ---------------------------------------------------------------------------------------------
// The candidates scored once per scene

#[test]
fn replayed_candidates_give_the_same_estimates() {
    use std::sync::atomic::AtomicBool;
    use umbra::experiments::{search, CandidateMemo, MemoScorer};
    use umbra::pipeline::prepare;
    use umbra::search::Method;
    use umbra::search::SearchParams;

    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    let cancel = AtomicBool::new(false);
    for name in ["a_cube", "d_twin"] {
        let scene = umbra::pipeline::load_scene(&set.join(name).join("scene.toml")).expect("scene");
        let prepared = prepare(scene, Some("est")).expect("prepare");
        let memo = CandidateMemo::new(&prepared, &prepared.scorer, &cancel, &mut |_, _| {}).expect("memo");
        for params in [
            SearchParams { alpha_deg: 30.0, r: 0, s: 0, m: 9, n: 17 },
            SearchParams { alpha_deg: 15.0, r: 2, s: 3, m: 9, n: 17 },
            SearchParams { alpha_deg: 45.0, r: 3, s: 1, m: 17, n: 33 },
        ] {
            let plain =
                search(&prepared, &prepared.scorer, Method::Thesis, &params, &cancel, &mut |_| {}).expect("plain");
            let replay = MemoScorer::new(&prepared.scorer, &memo);
            let replayed = search(&prepared, &replay, Method::Thesis, &params, &cancel, &mut |_| {}).expect("replayed");
            assert_eq!(replayed.result, plain.result, "{name} {params:?}");
            assert_eq!(replayed.initial, plain.initial, "{name} {params:?}");
            assert_eq!(replayed.evaluations, plain.evaluations);
            assert_eq!(replayed.caps.len(), plain.caps.len());
            for (a, b) in replayed.caps.iter().zip(&plain.caps) {
                assert_eq!((a.center, a.best, &a.sectors), (b.center, b.best, &b.sectors));
            }
        }
    }
}

//! The `umbra estimate` command end to end: the real binary on the demo scene and on scenes
//! written into temporary folders. Checks the summary on stdout, the result file (docs/formats.md,
//! field for field and in order), the trace of every stage, the overlay PNG, the errors on bad
//! input (exit status 2, file and field named, nothing written) and the parameter extremes.
//!
//! Small m × n keep the file fast; the two runs that need the defaults (the accuracy on the
//! demo's exact mask, the `mask_region` crop) use them.

mod common;

use std::ffi::OsString;
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;
use serde::de::{Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde_json::Value;

use common::{demo_dir, demo_text, demo_with, TempScene};

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

/// The small grid most runs use.
const SMALL: &[&str] = &["--m", "17", "--n", "33"];

fn demo_scene() -> PathBuf {
    demo_dir().join("scene.toml")
}

// ---------------------------------------------------------------------------------------------
// Running the binary

/// One `umbra estimate` run with its outputs in a fresh folder.
struct Run {
    out: Output,
    stdout: String,
    stderr: String,
    /// Holds the output folder alive.
    _dir: tempfile::TempDir,
    out_dir: PathBuf,
    json: PathBuf,
    trace: PathBuf,
    overlay: PathBuf,
}

impl Run {
    fn code(&self) -> Option<i32> {
        self.out.status.code()
    }
    fn assert_ok(&self) {
        assert_eq!(self.code(), Some(0), "umbra failed\nstdout:\n{}\nstderr:\n{}", self.stdout, self.stderr);
        assert!(!self.stderr.contains("panicked"), "stderr: {}", self.stderr);
    }
    fn result(&self) -> Value {
        read_json(&self.json)
    }
    fn trace(&self) -> Value {
        read_json(&self.trace)
    }
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `umbra estimate SCENE EXTRA… --json … --trace … --overlay …` (the outputs only where
/// asked for) from the crate's root folder.
fn estimate_with(scene: &Path, extra: &[&str], json: bool, trace: bool, overlay: bool) -> Run {
    let dir = tempfile::tempdir().expect("tempdir");
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).expect("out dir");
    let (json_path, trace_path, overlay_path) =
        (out_dir.join("result.json"), out_dir.join("trace.json"), out_dir.join("overlay.png"));
    let mut args: Vec<OsString> = vec!["estimate".into(), scene.into()];
    args.extend(extra.iter().map(OsString::from));
    // These tests check the thesis's method and its parameters; umbra's (the default) has its
    // own test below and in tests/method.rs.
    if !extra.contains(&"--method") {
        args.push("--method".into());
        args.push("thesis".into());
    }
    for (wanted, flag, path) in
        [(json, "--json", &json_path), (trace, "--trace", &trace_path), (overlay, "--overlay", &overlay_path)]
    {
        if wanted {
            args.push(flag.into());
            args.push(path.into());
        }
    }
    let out = Command::new(BIN).args(&args).current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("run umbra");
    Run {
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        out,
        _dir: dir,
        out_dir,
        json: json_path,
        trace: trace_path,
        overlay: overlay_path,
    }
}

/// With all three outputs.
fn estimate(scene: &Path, extra: &[&str]) -> Run {
    estimate_with(scene, extra, true, true, true)
}

/// Bad input: exit status 2, every needle in stderr, no panic, nothing on stdout and nothing
/// at all in the output folder (no result, trace or overlay, no temporary file left behind).
fn expect_input_error(scene: &Path, extra: &[&str], needles: &[&str]) {
    let run = estimate(scene, extra);
    assert_eq!(
        run.code(),
        Some(2),
        "expected exit status 2 for {} {extra:?}\nstdout:\n{}\nstderr:\n{}",
        scene.display(),
        run.stdout,
        run.stderr
    );
    assert!(!run.stderr.contains("panicked"), "panic on bad input: {}", run.stderr);
    for needle in needles {
        assert!(run.stderr.contains(needle), "stderr does not name {needle:?}:\n{}", run.stderr);
    }
    assert!(run.stdout.trim().is_empty(), "a summary was printed on bad input:\n{}", run.stdout);
    let left: Vec<_> =
        std::fs::read_dir(&run.out_dir).expect("out dir").map(|e| e.expect("entry").file_name()).collect();
    assert!(left.is_empty(), "files written on bad input: {left:?}");
}

// ---------------------------------------------------------------------------------------------
// Scenes in temporary folders

fn write_gray_png(path: &Path, w: u32, h: u32, pixel: impl Fn(u32, u32) -> u8) {
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([pixel(x, y)])).save(path).expect("write png");
}

/// `[camera]` of the demo as numbers: K, R and t rows.
struct DemoCamera {
    k: [[f64; 3]; 3],
    r: [[f64; 3]; 3],
    t: [f64; 3],
    size: [u32; 2],
}

fn demo_camera() -> DemoCamera {
    let table: toml::Table = demo_text().parse().expect("demo toml");
    let cam = table["camera"].as_table().expect("[camera]");
    let rows = |key: &str| -> [[f64; 3]; 3] {
        let v: Vec<Vec<f64>> = cam[key].clone().try_into().expect("3 × 3 matrix");
        [0, 1, 2].map(|i| [0, 1, 2].map(|j| v[i][j]))
    };
    let t: Vec<f64> = cam["t"].clone().try_into().expect("t");
    let size: Vec<u32> = cam["image_size"].clone().try_into().expect("image_size");
    DemoCamera { k: rows("K"), r: rows("R"), t: [t[0], t[1], t[2]], size: [size[0], size[1]] }
}

fn mat_vec(m: &[[f64; 3]; 3], v: DVec3) -> DVec3 {
    DVec3::new(
        m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
        m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
        m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
    )
}

// ---------------------------------------------------------------------------------------------
// JSON helpers

/// A JSON value's structure with object keys in file order (serde_json's `Value` sorts them).
#[derive(Debug)]
enum Node {
    Object(Vec<(String, Node)>),
    Leaf,
}

impl Node {
    fn keys(&self) -> Vec<&str> {
        match self {
            Node::Object(entries) => entries.iter().map(|(k, _)| k.as_str()).collect(),
            Node::Leaf => Vec::new(),
        }
    }
    fn get(&self, key: &str) -> &Node {
        match self {
            Node::Object(entries) => {
                &entries.iter().find(|(k, _)| k == key).unwrap_or_else(|| panic!("no key {key}")).1
            }
            Node::Leaf => panic!("not an object looking up {key}"),
        }
    }
}

struct NodeVisitor;

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Node, A::Error> {
        let mut entries = Vec::new();
        while let Some((k, v)) = map.next_entry::<String, Node>()? {
            entries.push((k, v));
        }
        Ok(Node::Object(entries))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Node, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Node::Leaf)
    }
    fn visit_bool<E>(self, _: bool) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_str<E>(self, _: &str) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_unit<E>(self) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_none<E>(self) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Node, D::Error> {
        d.deserialize_any(NodeVisitor)
    }
}

fn vec3(v: &Value) -> DVec3 {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3, "not a 3-vector: {v}");
    DVec3::new(f(&a[0]), f(&a[1]), f(&a[2]))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not an unsigned integer: {v}"))
}

fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

fn assert_vec_close(a: DVec3, b: DVec3, tol: f64, what: &str) {
    assert!((a - b).abs().max_element() <= tol, "{what}: {a:?} vs {b:?} (tolerance {tol})");
}

/// The search parameters a run used.
#[derive(Debug, Clone, Copy)]
struct Params {
    alpha_deg: f64,
    r: u64,
    s: u64,
    m: u64,
    n: u64,
}

const DEFAULTS: Params = Params { alpha_deg: 30.0, r: 3, s: 3, m: 129, n: 513 };
const SMALL_PARAMS: Params = Params { m: 17, n: 33, ..DEFAULTS };

/// What every valid result must satisfy (docs/formats.md's result file), whatever the parameters.
fn check_result(run: &Run, scene: &Path, params: Params, r_rows: &[[f64; 3]; 3]) -> Value {
    run.assert_ok();
    let text = std::fs::read_to_string(&run.json).expect("result file");
    let order: Node = serde_json::from_str(&text).expect("result JSON");
    assert_eq!(
        order.keys(),
        [
            "schema",
            "umbra_version",
            "scene",
            "mask",
            "method",
            "light",
            "light_camera",
            "azimuth_deg",
            "elevation_deg",
            "iou",
            "initial",
            "truth",
            "angle_to_truth_deg",
            "initial_angle_to_truth_deg",
            "evaluations",
            "seconds",
            "params",
            "uncertainty",
            "warnings",
            "pose",
            "mask_preprocessing"
        ],
        "top-level keys of the result file"
    );
    assert_eq!(order.get("seconds").keys(), ["total", "preprocess", "candidates", "refine"]);
    assert_eq!(order.get("params").keys(), ["alpha_deg", "r", "s", "m", "n", "scorer", "unused"]);
    assert_eq!(order.get("mask_preprocessing").keys(), ["kept", "dropped", "rule"]);
    assert_eq!(order.get("pose").keys(), ["source", "family", "id", "reprojection_error_px"]);
    assert_eq!(order.get("initial").keys(), ["light", "iou"]);

    let v: Value = serde_json::from_str(&text).expect("result JSON");
    assert_eq!(v["schema"], 1);
    assert_eq!(v["umbra_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["scene"].as_str(), Some(scene.to_str().expect("utf-8 path")));
    assert_eq!(v["method"], "thesis");

    let light = vec3(&v["light"]);
    assert_close(light.length(), 1.0, 1e-9, "|light|");
    assert!(light.z > 0.0, "light below the plane: {light:?}");
    let iou = f(&v["iou"]);
    assert!((0.0..=1.0).contains(&iou), "iou {iou}");

    // Azimuth and elevation per docs/conventions.md.
    let az = f(&v["azimuth_deg"]);
    let el = f(&v["elevation_deg"]);
    assert!((0.0..360.0).contains(&az), "azimuth {az}");
    assert_close(az, light.y.atan2(light.x).to_degrees().rem_euclid(360.0), 1e-9, "azimuth_deg");
    assert_close(el, light.z.atan2(light.x.hypot(light.y)).to_degrees(), 1e-9, "elevation_deg");

    // light_camera = R · light with the scene's R (re-orthonormalized: the file's R is a
    // rotation to ~1e-12, so the difference stays far below the tolerance).
    assert_vec_close(vec3(&v["light_camera"]), mat_vec(r_rows, light), 1e-8, "light_camera");

    let initial = vec3(&v["initial"]["light"]);
    assert_close(initial.length(), 1.0, 1e-9, "|initial.light|");
    assert!(initial.z > 0.0, "initial light below the plane: {initial:?}");
    let initial_iou = f(&v["initial"]["iou"]);
    assert!((0.0..=1.0).contains(&initial_iou), "initial iou {initial_iou}");

    if v["truth"].is_null() {
        assert!(v["angle_to_truth_deg"].is_null());
        assert!(v["initial_angle_to_truth_deg"].is_null());
    } else {
        assert_eq!(order.get("truth").keys(), ["light", "kind"]);
        let truth = vec3(&v["truth"]["light"]);
        assert_close(truth.length(), 1.0, 1e-9, "|truth.light|");
        assert_close(f(&v["angle_to_truth_deg"]), angle_deg(light, truth), 1e-9, "angle_to_truth_deg");
        assert_close(
            f(&v["initial_angle_to_truth_deg"]),
            angle_deg(initial, truth),
            1e-9,
            "initial_angle_to_truth_deg",
        );
    }

    let p = &v["params"];
    assert_close(f(&p["alpha_deg"]), params.alpha_deg, 1e-12, "params.alpha_deg");
    assert_eq!(u(&p["r"]), params.r);
    assert_eq!(u(&p["s"]), params.s);
    assert_eq!(u(&p["m"]), params.m);
    assert_eq!(u(&p["n"]), params.n);
    assert_eq!(p["scorer"], "cpu");
    // The thesis's method uses every parameter.
    assert_eq!(p["unused"], Value::Array(vec![]));
    // The pose, the components kept (M's pixels first) and the warnings.
    assert!(["file", "detected", "corners"].contains(&v["pose"]["source"].as_str().unwrap_or("")));
    let kept = v["mask_preprocessing"]["kept"].as_array().expect("kept");
    assert_eq!(kept.len(), 1, "the thesis's method keeps one component");
    assert!(v["mask_preprocessing"]["rule"].as_str().is_some_and(|r| r.contains("brightest")));
    for w in v["warnings"].as_array().expect("warnings") {
        assert!(w["code"].is_string() && w["message"].is_string(), "warning {w}");
    }

    let s = &v["seconds"];
    let (total, pre, cand, refine) = (f(&s["total"]), f(&s["preprocess"]), f(&s["candidates"]), f(&s["refine"]));
    for x in [total, pre, cand, refine] {
        assert!(x.is_finite() && x >= 0.0, "seconds {s}");
    }
    // The stages are disjoint parts of the whole command.
    assert!(total >= pre + cand + refine - 1e-6, "seconds.total below the sum of the stages: {s}");

    // The summary on stdout.
    let out = &run.stdout;
    for word in ["azimuth", "elevation", "IoU", "evaluations", "preprocess", "candidates", "refine"] {
        assert!(out.contains(word), "stdout lacks {word:?}:\n{out}");
    }
    assert!(out.contains(&format!("azimuth {az:.3}°")), "stdout lacks the result's azimuth {az:.3}:\n{out}");
    assert!(out.contains(&format!("elevation {el:.3}°")), "stdout lacks the result's elevation {el:.3}:\n{out}");
    assert!(out.contains(&format!("{iou:.5}")), "stdout lacks the IoU {iou:.5}:\n{out}");
    assert!(out.contains(&format!("{}", u(&v["evaluations"]))), "stdout lacks the evaluations:\n{out}");
    assert!(
        out.contains(&format!("[{:.6}, {:.6}, {:.6}]", light.x, light.y, light.z)),
        "stdout lacks the light vector:\n{out}"
    );
    if !v["truth"].is_null() {
        let angle = f(&v["angle_to_truth_deg"]);
        assert!(out.contains(&format!("angle {angle:.4}°")), "stdout lacks the angle to the truth {angle:.4}:\n{out}");
    } else {
        assert!(!out.contains("angle"), "stdout shows an angle without truth:\n{out}");
    }
    v
}

/// A × B pairs with (a − b).z > 0, counted from the trace's points.
fn count_candidates(trace: &Value) -> u64 {
    let a: Vec<DVec3> = trace["points"]["a"].as_array().expect("points.a").iter().map(vec3).collect();
    let b: Vec<DVec3> = trace["points"]["b"].as_array().expect("points.b").iter().map(vec3).collect();
    a.iter().map(|pa| b.iter().filter(|pb| (*pa - **pb).z > 0.0).count() as u64).sum()
}

/// The cap sample direction at (φ, θ) around `center` per docs/conventions.md's frame, written here
/// independently of the library: i = normalize(z × v) (+x at the poles), j = v × i, k = v.
fn cap_direction(center: DVec3, phi: f64, theta: f64) -> DVec3 {
    let k = center.normalize();
    let zx = DVec3::Z.cross(k);
    let i = if zx.length() < 1e-12 { DVec3::X } else { zx.normalize() };
    let j = k.cross(i);
    i * (phi.sin() * theta.cos()) + j * (phi.sin() * theta.sin()) + k * phi.cos()
}

fn range(v: &Value) -> (u64, u64) {
    let a = v.as_array().expect("range");
    (u(&a[0]), u(&a[1]))
}

/// Checks the trace of one run against its result: points, candidates, caps and sectors.
fn check_trace(trace: &Value, result: &Value, params: Params, mask_pixels: usize) {
    assert_eq!(trace["schema"], 1);
    assert_eq!(trace["method"], "thesis");
    assert_eq!(u(&trace["params"]["r"]), params.r);
    assert_eq!(u(&trace["params"]["s"]), params.s);
    assert_eq!(u(&trace["params"]["m"]), params.m);
    assert_eq!(u(&trace["params"]["n"]), params.n);
    assert_close(f(&trace["params"]["alpha_deg"]), params.alpha_deg, 1e-12, "trace params.alpha_deg");
    assert_eq!(trace["mask"], result["mask"]);
    assert_eq!(trace["scene"], result["scene"]);
    assert_eq!(u(&trace["preprocess"]["shadow_pixels"]) as usize, mask_pixels);
    for key in ["total", "preprocess", "candidates", "refine"] {
        assert!(trace["seconds"][key].as_f64().is_some_and(|s| s >= 0.0), "trace seconds.{key}: {}", trace["seconds"]);
    }

    // Points: A is the cube's 38, B one point on the plane per shadow pixel of M.
    let a: Vec<DVec3> = trace["points"]["a"].as_array().expect("points.a").iter().map(vec3).collect();
    let b: Vec<DVec3> = trace["points"]["b"].as_array().expect("points.b").iter().map(vec3).collect();
    assert_eq!(a.len(), 38, "object points of the unit cube");
    assert!(a
        .iter()
        .all(|p| p.x.abs() <= 0.5 + 1e-12 && p.y.abs() <= 0.5 + 1e-12 && (-1e-12..=1.0 + 1e-12).contains(&p.z)));
    assert_eq!(b.len(), mask_pixels, "shadow points = shadow pixels of M");
    assert!(b.iter().all(|p| p.z == 0.0 && p.is_finite()), "B lies on the plane");

    // Candidates: an |A| × |B| IoU matrix, null exactly where the pair points below the plane.
    let c = &trace["candidates"];
    let rows = c["iou"].as_array().expect("candidates.iou");
    assert_eq!(rows.len(), a.len());
    let mut scored = 0u64;
    let mut max_iou = f64::NEG_INFINITY;
    for (ia, row) in rows.iter().enumerate() {
        let row = row.as_array().expect("candidates.iou row");
        assert_eq!(row.len(), b.len());
        for (ib, x) in row.iter().enumerate() {
            let up = (a[ia] - b[ib]).z > 0.0;
            assert_eq!(!x.is_null(), up, "candidate ({ia}, {ib}): null must mean z ≤ 0");
            if let Some(x) = x.as_f64() {
                assert!((0.0..=1.0).contains(&x));
                scored += 1;
                max_iou = max_iou.max(x);
            }
        }
    }
    assert_eq!(u(&c["count"]), scored);
    assert_eq!(count_candidates(trace), scored);
    let [pa, pb] = [0, 1].map(|k| u(&c["best_pair"][k]) as usize);
    assert_eq!(f(&rows[pa][pb]), max_iou, "the best pair has the highest IoU");
    let best = vec3(&c["best_light"]);
    assert_vec_close(best, (a[pa] - b[pb]).normalize(), 1e-12, "best candidate = normalize(a − b)");
    assert_vec_close(best, vec3(&result["initial"]["light"]), 0.0, "initial estimate = best candidate");

    // Evaluations: every candidate pointing up plus r caps of m × n.
    assert_eq!(u(&result["evaluations"]), scored + params.r * params.m * params.n, "evaluations");

    // Caps.
    let caps = trace["caps"].as_array().expect("caps");
    assert_eq!(caps.len() as u64, params.r, "one cap per sampling");
    let (m, n) = (params.m as usize, params.n as usize);
    let splits = 1 + params.s.max(1) as usize; // descent_splits in src/search/thesis.rs
    for (k, cap) in caps.iter().enumerate() {
        assert_eq!(u(&cap["index"]) as usize, k);
        assert_eq!(u(&cap["m"]) as usize, m);
        assert_eq!(u(&cap["n"]) as usize, n);
        let center = vec3(&cap["center"]);
        assert_close(center.length(), 1.0, 1e-9, "|cap center|");
        let alpha = f(&cap["alpha_deg"]);
        assert!(alpha.is_finite() && alpha > 0.0, "cap {k} alpha {alpha}");
        if k == 0 {
            assert_vec_close(center, best, 0.0, "the first cap is centered on the initial estimate");
            assert_close(alpha, params.alpha_deg, 1e-9, "the first cap's α");
        }
        let grid = cap["iou"].as_array().expect("cap iou");
        assert_eq!(grid.len(), m, "cap {k}: rings");
        let mut grid_max = f64::NEG_INFINITY;
        for row in grid {
            let row = row.as_array().expect("cap iou row");
            assert_eq!(row.len(), n, "cap {k}: columns");
            for x in row {
                let x = f(x);
                assert!((0.0..=1.0).contains(&x));
                grid_max = grid_max.max(x);
            }
        }
        let [bi, bj] = [0, 1].map(|q| u(&cap["best_sample"][q]) as usize);
        assert_eq!(f(&grid[bi][bj]), grid_max, "cap {k}: the best sample has the highest IoU");
        let counts = &cap["best_counts"];
        let (tp, fp, fn_) = (u(&counts["tp"]), u(&counts["fp"]), u(&counts["fn"]));
        assert_eq!(tp + fn_, mask_pixels as u64, "cap {k}: TP + FN = |M|");
        let iou = if tp + fp + fn_ == 0 { 0.0 } else { tp as f64 / (tp + fp + fn_) as f64 };
        // The grid holds f32 values, written in f32's shortest form.
        assert_eq!(iou as f32, grid_max as f32, "cap {k}: best counts match the grid");
        // The best sample is where the grid's indexing puts it.
        let rad = (alpha).to_radians();
        let sample = |a: usize, b: usize| {
            cap_direction(center, rad * (a + 1) as f64 / m as f64, std::f64::consts::TAU * (b + 1) as f64 / n as f64)
        };
        assert_vec_close(vec3(&cap["best_light"]), sample(bi, bj), 1e-9, "cap best_light vs best_sample");

        // Sectors: 1 + max(s, 1) levels, each nested in the one before, inside the grid.
        let sectors = cap["sectors"].as_array().expect("sectors");
        assert_eq!(sectors.len(), splits, "cap {k}: sector levels");
        let mut outer = ((0u64, m as u64), (0u64, n as u64));
        for (level, sector) in sectors.iter().enumerate() {
            let phi = range(&sector["sector"]["phi"]);
            let theta = range(&sector["sector"]["theta"]);
            assert!(phi.0 < phi.1 && theta.0 < theta.1, "cap {k} level {level}: empty sector {sector}");
            assert!(
                outer.0 .0 <= phi.0 && phi.1 <= outer.0 .1 && outer.1 .0 <= theta.0 && theta.1 <= outer.1 .1,
                "cap {k} level {level}: {sector} not inside {outer:?}"
            );
            let mean = f(&sector["mean_iou"]);
            assert!((0.0..=1.0 + 1e-12).contains(&mean), "mean IoU {mean}");
            outer = (phi, theta);
        }
        // The next cap is centered on the last sector's center sample.
        if let Some(next) = caps.get(k + 1) {
            let ((p0, p1), (t0, t1)) = outer;
            let (ca, cb) = (((p0 + p1 - 1) / 2) as usize, ((t0 + t1 - 1) / 2) as usize);
            assert_vec_close(
                vec3(&next["center"]),
                sample(ca, cb),
                1e-9,
                "next cap center = last sector's center sample",
            );
        }
    }

    // The result is the best sample of the last cap (or the initial estimate when r = 0).
    let result_light = vec3(&result["light"]);
    assert_vec_close(vec3(&trace["result_light"]), result_light, 0.0, "trace result_light");
    match caps.last() {
        Some(last) => assert_vec_close(vec3(&last["best_light"]), result_light, 0.0, "last cap's best sample = result"),
        None => assert_vec_close(result_light, best, 0.0, "r = 0: result = initial"),
    }
}

/// Shadow pixels of a mask PNG whose shadow is one blob without holes (the demo's masks).
fn white_pixels(path: &Path) -> usize {
    image::open(path).expect("mask").to_luma8().pixels().filter(|p| p.0[0] > 127).count()
}

fn demo_r() -> [[f64; 3]; 3] {
    demo_camera().r
}

// ---------------------------------------------------------------------------------------------
// 1. The demo scene

#[test]
fn demo_small_grid_gives_a_consistent_result_and_trace() {
    let scene = demo_scene();
    let run = estimate(&scene, SMALL);
    let v = check_result(&run, &scene, SMALL_PARAMS, &demo_r());
    assert!(v["mask"].as_str().unwrap().ends_with("mask.png"));
    assert_eq!(v["truth"]["kind"], "gt");
    // The demo's default mask is exact: the initial estimate is already close.
    assert!(f(&v["initial_angle_to_truth_deg"]) < 1.0, "{}", v["initial_angle_to_truth_deg"]);
    assert!(f(&v["iou"]) > 0.9, "{}", v["iou"]);
    assert!(run.stdout.contains("angle"), "stdout lacks the angle to the truth:\n{}", run.stdout);
    check_trace(&run.trace(), &v, SMALL_PARAMS, white_pixels(&demo_dir().join("mask.png")));
}

#[test]
fn demo_defaults_recover_the_light_within_a_tenth_of_a_degree() {
    let scene = demo_scene();
    let run = estimate(&scene, &[]);
    let v = check_result(&run, &scene, DEFAULTS, &demo_r());
    let angle = f(&v["angle_to_truth_deg"]);
    assert!(angle < 0.1, "angle to truth {angle}° with default parameters on the exact mask");
    assert!(f(&v["iou"]) > 0.99, "{}", v["iou"]);
    assert!(f(&v["iou"]) >= f(&v["initial"]["iou"]), "defaults on the exact mask end below the initial estimate");
    check_trace(&run.trace(), &v, DEFAULTS, white_pixels(&demo_dir().join("mask.png")));
}

#[test]
fn scene_search_section_sets_the_parameters_and_the_command_line_overrides_it() {
    let text = format!("{}\n[search]\nalpha_deg = 20\nr = 2\ns = 1\nm = 9\nn = 17\n", demo_text());
    let scene = TempScene::new(&text);
    let run = estimate_with(&scene.path, &[], true, false, false);
    check_result(&run, &scene.path, Params { alpha_deg: 20.0, r: 2, s: 1, m: 9, n: 17 }, &demo_r());
    let run = estimate_with(&scene.path, &["--r", "1", "--n", "5"], true, false, false);
    check_result(&run, &scene.path, Params { alpha_deg: 20.0, r: 1, s: 1, m: 9, n: 5 }, &demo_r());
}

#[test]
fn scene_without_truth_writes_null_truth_and_no_angle() {
    let text = demo_text();
    let cut = text.find("[truth]").expect("demo has [truth]");
    let scene = TempScene::new(&text[..cut]);
    let run = estimate_with(&scene.path, SMALL, true, false, false);
    let v = check_result(&run, &scene.path, SMALL_PARAMS, &demo_r());
    assert!(v["truth"].is_null());
    assert!(v.as_object().unwrap().contains_key("angle_to_truth_deg"), "the field stays, as null");
}

#[test]
fn no_output_flags_write_nothing_but_print_the_summary() {
    let run = estimate_with(&demo_scene(), &["--m", "5", "--n", "9"], false, false, false);
    run.assert_ok();
    assert!(run.stdout.contains("azimuth") && run.stdout.contains("IoU"));
    assert_eq!(std::fs::read_dir(&run.out_dir).unwrap().count(), 0);
}

// ---------------------------------------------------------------------------------------------
// 2. The trace at other depths

#[test]
fn trace_sector_levels_follow_s() {
    let scene = demo_scene();
    let mask_pixels = white_pixels(&demo_dir().join("mask.png"));
    for (s, r) in [("0", 2), ("2", 3), ("5", 2)] {
        let params = Params { alpha_deg: 30.0, r, s: s.parse().unwrap(), m: 9, n: 17 };
        let run = estimate(&scene, &["--m", "9", "--n", "17", "--s", s, "--r", &r.to_string()]);
        let v = check_result(&run, &scene, params, &demo_r());
        check_trace(&run.trace(), &v, params, mask_pixels);
    }
}

// ---------------------------------------------------------------------------------------------
// 3. The overlay

#[test]
fn overlay_has_the_mask_size_and_marks_true_positives_red() {
    let run = estimate(&demo_scene(), SMALL);
    run.assert_ok();
    let overlay = image::open(&run.overlay).expect("overlay PNG").to_rgb8();
    let mask = image::open(demo_dir().join("mask.png")).expect("mask").to_luma8();
    assert_eq!(overlay.dimensions(), mask.dimensions(), "overlay size = mask size");
    let frame = image::open(demo_dir().join("frame.png")).expect("frame").to_rgb8();
    assert_eq!(frame.dimensions(), mask.dimensions());
    let blend = |bg: &image::Rgb<u8>, c: [u8; 3]| -> [u8; 3] {
        [0, 1, 2].map(|i| ((bg.0[i] as u16 * 2 + c[i] as u16 * 3) / 5) as u8)
    };
    let tp_color = [230, 40, 40]; // TP red (src/report/overlay.rs)
    let mut red = 0usize;
    let mut red_in_mask = 0usize;
    let mut unchanged = 0usize;
    for (x, y, p) in overlay.enumerate_pixels() {
        let bg = frame.get_pixel(x, y);
        if p.0 == blend(bg, tp_color) && p.0 != bg.0 {
            red += 1;
            if mask.get_pixel(x, y).0[0] > 127 {
                red_in_mask += 1;
            }
        }
        if p == bg {
            unchanged += 1;
        }
    }
    let m = white_pixels(&demo_dir().join("mask.png"));
    let iou = f(&run.result()["iou"]);
    assert!(red > 0, "no red (TP) pixel in the overlay");
    assert_eq!(red, red_in_mask, "TP pixels lie in the mask");
    // The result's IoU is > 0.9, so most of M is TP.
    assert!(red as f64 >= 0.9 * m as f64 * iou, "{red} red pixels for {m} mask pixels at IoU {iou}");
    // Away from S ∪ M the frame shows through unchanged.
    let total = (overlay.width() * overlay.height()) as usize;
    assert!(unchanged >= total - 2 * m, "{unchanged} of {total} pixels unchanged");
}

// ---------------------------------------------------------------------------------------------
// 4. --mask

#[test]
fn mask_by_name_selects_that_mask() {
    let scene = demo_scene();
    let run = estimate_with(&scene, &["--mask", "soft", "--m", "9", "--n", "17"], true, false, false);
    let v = check_result(&run, &scene, Params { m: 9, n: 17, ..DEFAULTS }, &demo_r());
    let mask = v["mask"].as_str().unwrap();
    assert!(mask.ends_with("mask_soft.png"), "mask {mask}");
    assert!(run.stdout.contains("soft"), "stdout does not name the mask:\n{}", run.stdout);
}

#[test]
fn mask_by_path_selects_that_file() {
    let scene = demo_scene();
    let path = demo_dir().join("mask_soft.png");
    let run = estimate_with(&scene, &["--mask", path.to_str().unwrap(), "--m", "9", "--n", "17"], true, false, false);
    let v = check_result(&run, &scene, Params { m: 9, n: 17, ..DEFAULTS }, &demo_r());
    assert_eq!(v["mask"].as_str(), path.to_str());
}

#[test]
fn unknown_mask_name_is_an_input_error() {
    expect_input_error(&demo_scene(), &["--mask", "no_such_mask"], &["--mask", "no_such_mask", "scene.toml"]);
}

// ---------------------------------------------------------------------------------------------
// 5. Bad input

#[test]
fn bad_input_missing_scene_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing_scene.toml");
    expect_input_error(&missing, SMALL, &["missing_scene.toml"]);
}

#[test]
fn bad_input_toml_syntax_error() {
    let text = demo_with("[marker]\nsize = 1.0", "[marker]\nsize = = 1.0");
    let line = text.lines().position(|l| l == "size = = 1.0").unwrap() + 1;
    let scene = TempScene::new(&text);
    expect_input_error(&scene.path, SMALL, &["scene.toml", "toml", &format!("line {line}")]);
}

#[test]
fn bad_input_unknown_key() {
    let scene = TempScene::new(&demo_with("[marker]\nsize = 1.0", "[marker]\nsize = 1.0\ncolour = \"black\""));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "marker.colour"]);
}

#[test]
fn bad_input_unknown_section() {
    let scene = TempScene::new(&format!("{}\n[lights]\nmain = 1\n", demo_text()));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "lights"]);
}

#[test]
fn bad_input_rotation_not_orthonormal() {
    let scene = TempScene::new(&demo_with("R = [[0.928144331750,", "R = [[0.828144331750,"));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "camera.R"]);
}

#[test]
fn bad_input_rotation_is_a_reflection() {
    // Negating the first row keeps RᵀR = I and flips det R.
    let scene = TempScene::new(&demo_with(
        "R = [[0.928144331750, 0.372220498414, -0.000000000000]",
        "R = [[-0.928144331750, -0.372220498414, 0.000000000000]",
    ));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "camera.R"]);
}

#[test]
fn bad_input_mask_of_the_wrong_size() {
    let scene = TempScene::new(&demo_with("mask = \"mask.png\"", "mask = \"small.png\""));
    write_gray_png(&scene.file("small.png"), 256, 256, |x, y| {
        if (100..150).contains(&x) && (100..150).contains(&y) {
            255
        } else {
            0
        }
    });
    expect_input_error(&scene.path, SMALL, &["small.png", "inputs.mask"]);
}

#[test]
fn bad_input_all_black_mask() {
    let scene = TempScene::new(&demo_with("mask = \"mask.png\"", "mask = \"black.png\""));
    write_gray_png(&scene.file("black.png"), 640, 480, |_, _| 0);
    expect_input_error(&scene.path, SMALL, &["black.png", "inputs.mask"]);
}

#[test]
fn bad_input_all_black_named_mask() {
    let scene = TempScene::new(&demo_with("soft = \"mask_soft.png\"", "soft = \"black.png\""));
    write_gray_png(&scene.file("black.png"), 640, 480, |_, _| 0);
    expect_input_error(&scene.path, &["--mask", "soft", "--m", "5", "--n", "5"], &["black.png", "inputs.masks.soft"]);
}

#[test]
fn bad_input_missing_mask_file() {
    let scene = TempScene::new(&demo_with("mask = \"mask.png\"", "mask = \"nope.png\""));
    expect_input_error(&scene.path, SMALL, &["nope.png", "inputs.mask"]);
}

#[test]
fn bad_input_alpha_zero_on_the_command_line() {
    expect_input_error(&demo_scene(), &["--alpha-deg", "0", "--m", "5", "--n", "5"], &["--alpha-deg"]);
}

#[test]
fn bad_input_alpha_out_of_range_on_the_command_line() {
    for a in ["-1", "180.5", "NaN", "inf"] {
        expect_input_error(&demo_scene(), &[&format!("--alpha-deg={a}"), "--m", "5", "--n", "5"], &["--alpha-deg"]);
    }
}

#[test]
fn bad_input_alpha_zero_in_the_scene() {
    let scene = TempScene::new(&format!("{}\n[search]\nalpha_deg = 0\n", demo_text()));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "search.alpha_deg"]);
}

#[test]
fn bad_input_m_zero() {
    expect_input_error(&demo_scene(), &["--m", "0", "--n", "5"], &["--m"]);
}

#[test]
fn bad_input_n_zero() {
    expect_input_error(&demo_scene(), &["--m", "5", "--n", "0"], &["--n"]);
}

#[test]
fn bad_input_unknown_method() {
    expect_input_error(&demo_scene(), &["--method", "magic", "--m", "5", "--n", "5"], &["--method", "magic"]);
}

#[test]
fn bad_input_unknown_method_in_the_scene() {
    let scene = TempScene::new(&format!("{}\n[search]\nmethod = \"magic\"\n", demo_text()));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "search.method"]);
}

#[test]
fn bad_input_truth_below_the_plane() {
    let scene = TempScene::new(&demo_with("0.669130606359]", "-0.669130606359]"));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "truth.light"]);
}

#[test]
fn bad_input_cylinder_without_radius() {
    let scene =
        TempScene::new(&demo_with("kind = \"box\"\nsize = [1.0, 1.0, 1.0]", "kind = \"cylinder\"\nheight = 1.0"));
    expect_input_error(&scene.path, SMALL, &["scene.toml", "object.radius"]);
}

// ---------------------------------------------------------------------------------------------
// 6. mask_region: a mask that covers part of the frame at another scale

#[test]
fn mask_region_crop_at_reduced_scale_recovers_the_light() {
    use umbra::base::{mat3_from_rows, orthonormalize};
    use umbra::scene::camera::Camera;
    use umbra::shadow::CpuScorer;

    let cam = demo_camera();
    assert_eq!(cam.size, [640, 480]);
    let frame = Camera {
        k: mat3_from_rows(cam.k),
        width: cam.size[0],
        height: cam.size[1],
        r: orthonormalize(mat3_from_rows(cam.r)),
        t: DVec3::from_array(cam.t),
    };
    let region = [160.0, 80.0, 320.0, 320.0];
    let (w, h) = (256u32, 256u32);
    let crop = frame.cropped(region, (w, h));
    let mesh = common::box_mesh(DVec3::ONE);
    let truth = common::light(130.0, 50.0);
    let empty = CpuScorer::new(&crop, &mesh, &vec![false; (w * h) as usize]);
    let mask = empty.visible_shadow(truth);
    let cast = empty.cast_shadow(truth);
    let shadow_pixels = mask.iter().filter(|&&m| m).count();
    // The shadow must lie inside the crop, well away from its border, and be large.
    let on_border = (0..(w * h) as usize).any(|i| {
        let (x, y) = (i as u32 % w, i as u32 / w);
        cast[i] && (x < 2 || y < 2 || x >= w - 2 || y >= h - 2)
    });
    assert!(!on_border, "test setup: the shadow runs off the crop");
    assert!(shadow_pixels > 2000, "test setup: only {shadow_pixels} shadow pixels");
    // The mask in the full frame's pixels would be a different size: the region is what makes
    // it usable, so a wrong mapping would show as a large error.
    let text = format!(
        "[camera]\nimage_size = [{}, {}]\nK = {:?}\nR = {:?}\nt = {:?}\n\n[marker]\nsize = 1.0\n\n[object]\nkind = \"box\"\nsize = [1.0, 1.0, 1.0]\n\n\
         [inputs]\nmask = \"crop.png\"\nmask_region = [160, 80, 320, 320]\n\n[truth]\nlight = [{}, {}, {}]\nkind = \"gt\"\n",
        cam.size[0], cam.size[1], cam.k, cam.r, cam.t, truth.x, truth.y, truth.z
    );
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    write_gray_png(&dir.path().join("crop.png"), w, h, |x, y| if mask[(y * w + x) as usize] { 255 } else { 0 });

    let run = estimate(&scene, &[]);
    let v = check_result(&run, &scene, DEFAULTS, &cam.r);
    let angle = f(&v["angle_to_truth_deg"]);
    assert!(angle < 0.5, "angle to truth {angle}° on the exact crop mask");
    assert_close(angle, angle_deg(vec3(&v["light"]), truth), 1e-6, "angle to the truth written in the scene");
    assert!(f(&v["iou"]) > 0.97, "{}", v["iou"]);
    check_trace(&run.trace(), &v, DEFAULTS, shadow_pixels);
    // The overlay is in the mask's pixels (no frame: the dimmed mask as background).
    let overlay = image::open(&run.overlay).expect("overlay").to_rgb8();
    assert_eq!(overlay.dimensions(), (w, h));
}

// ---------------------------------------------------------------------------------------------
// 7. Parameter extremes

#[test]
fn extreme_r_zero_returns_the_initial_estimate() {
    let scene = demo_scene();
    let run = estimate(&scene, &["--r", "0", "--m", "17", "--n", "33"]);
    let params = Params { r: 0, ..SMALL_PARAMS };
    let v = check_result(&run, &scene, params, &demo_r());
    assert_eq!(v["light"], v["initial"]["light"]);
    assert_eq!(v["iou"], v["initial"]["iou"]);
    assert_eq!(v["angle_to_truth_deg"], v["initial_angle_to_truth_deg"]);
    let trace = run.trace();
    assert!(trace["caps"].as_array().unwrap().is_empty());
    check_trace(&trace, &v, params, white_pixels(&demo_dir().join("mask.png")));
}

#[test]
fn extreme_one_sample_per_cap() {
    let scene = demo_scene();
    let run = estimate(&scene, &["--m", "1", "--n", "1"]);
    let params = Params { m: 1, n: 1, ..DEFAULTS };
    let v = check_result(&run, &scene, params, &demo_r());
    check_trace(&run.trace(), &v, params, white_pixels(&demo_dir().join("mask.png")));
}

#[test]
fn extreme_s_zero_behaves_as_s_one() {
    let scene = demo_scene();
    let zero = estimate_with(&scene, &["--s", "0", "--m", "17", "--n", "33"], true, false, false);
    let one = estimate_with(&scene, &["--s", "1", "--m", "17", "--n", "33"], true, false, false);
    let v0 = check_result(&zero, &scene, Params { s: 0, ..SMALL_PARAMS }, &demo_r());
    let v1 = check_result(&one, &scene, Params { s: 1, ..SMALL_PARAMS }, &demo_r());
    assert_eq!(v0["light"], v1["light"]);
    assert_eq!(v0["iou"], v1["iou"]);
    assert_eq!(v0["evaluations"], v1["evaluations"]);
    // ... and differs from a deeper descent here, so the comparison means something.
    let three = estimate_with(&scene, &["--s", "3", "--m", "17", "--n", "33"], true, false, false);
    let v3 = check_result(&three, &scene, SMALL_PARAMS, &demo_r());
    assert_ne!(v0["light"], v3["light"], "s = 1 and s = 3 gave the same light: the test says nothing");
}

#[test]
fn extreme_s_deeper_than_the_grid() {
    let scene = demo_scene();
    let run = estimate(&scene, &["--s", "12", "--m", "17", "--n", "33"]);
    let params = Params { s: 12, ..SMALL_PARAMS };
    let v = check_result(&run, &scene, params, &demo_r());
    let trace = run.trace();
    check_trace(&trace, &v, params, white_pixels(&demo_dir().join("mask.png")));
    // Past the grid's depth the sector stops shrinking and stays as it is.
    for cap in trace["caps"].as_array().unwrap() {
        let sectors = cap["sectors"].as_array().unwrap();
        assert_eq!(sectors[11]["sector"], sectors[12]["sector"], "the descent still moves at level 12");
        let last = &sectors[12]["sector"];
        let (phi, theta) = (range(&last["phi"]), range(&last["theta"]));
        assert!(phi.1 - phi.0 <= 2 && theta.1 - theta.0 <= 2, "the deepest sector is still large: {last}");
    }
}

/// Once a sector is down to two samples on an axis, its halves are one sample each (docs/conventions.md:
/// "quadrants split the current index range in halves of both"), so a descent deeper than the
/// grid ends on one sample, the best of its last sector. With halves that share their middle
/// sample, a two-sample range [a, a+2) splits into [a, a+1) and [a, a+2) — itself — and the
/// descent can stop on two samples whose center, rounded down, is the worse of the two.
#[test]
fn deep_descent_ends_on_the_best_sample_of_its_sector() {
    let scene = demo_scene();
    let run = estimate_with(&scene, &["--s", "12", "--m", "17", "--n", "33"], false, true, false);
    run.assert_ok();
    let trace = run.trace();
    for (k, cap) in trace["caps"].as_array().unwrap().iter().enumerate() {
        let grid: Vec<Vec<f64>> =
            cap["iou"].as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(f).collect()).collect();
        let last = &cap["sectors"].as_array().unwrap()[12]["sector"];
        let (phi, theta) = (range(&last["phi"]), range(&last["theta"]));
        let center = (((phi.0 + phi.1 - 1) / 2) as usize, ((theta.0 + theta.1 - 1) / 2) as usize);
        let mut best = f64::NEG_INFINITY;
        for a in phi.0..phi.1 {
            for b in theta.0..theta.1 {
                best = best.max(grid[a as usize][b as usize]);
            }
        }
        assert_eq!(
            grid[center.0][center.1],
            best,
            "cap {k}: the deepest sector {last} is centered on sample {center:?} (IoU {}) but holds a better one (IoU {best})",
            grid[center.0][center.1]
        );
    }
}

#[test]
fn extreme_tiny_alpha_stays_at_the_initial_estimate() {
    let scene = demo_scene();
    let run = estimate_with(&scene, &["--alpha-deg", "0.001", "--m", "17", "--n", "33"], true, false, false);
    let v = check_result(&run, &scene, Params { alpha_deg: 0.001, ..SMALL_PARAMS }, &demo_r());
    let moved = angle_deg(vec3(&v["light"]), vec3(&v["initial"]["light"]));
    assert!(moved < 0.01, "a 0.001° cap moved the light {moved}°");
}

#[test]
fn extreme_alpha_180() {
    let scene = demo_scene();
    let run = estimate(&scene, &["--alpha-deg", "180", "--m", "17", "--n", "33"]);
    let params = Params { alpha_deg: 180.0, ..SMALL_PARAMS };
    let v = check_result(&run, &scene, params, &demo_r());
    check_trace(&run.trace(), &v, params, white_pixels(&demo_dir().join("mask.png")));
}

/// The extremes together: one sample per cap on a cap that reaches the antipode. The only
/// sample of the first cap is −v0, below the plane.
#[test]
fn extreme_alpha_180_with_one_sample_per_cap() {
    let scene = demo_scene();
    for r in ["1", "3"] {
        let run = estimate_with(&scene, &["--alpha-deg", "180", "--m", "1", "--n", "1", "--r", r], true, false, false);
        check_result(
            &run,
            &scene,
            Params { alpha_deg: 180.0, m: 1, n: 1, r: r.parse().unwrap(), ..DEFAULTS },
            &demo_r(),
        );
    }
}

/// A wide cap with one ring: samples at φ = α that dip below the plane for a light at 42°.
#[test]
fn extreme_wide_cap_with_one_ring_keeps_the_light_above_the_plane() {
    let scene = demo_scene();
    let run = estimate_with(&scene, &["--alpha-deg", "100", "--m", "1", "--n", "1", "--r", "1"], true, false, false);
    check_result(&run, &scene, Params { alpha_deg: 100.0, m: 1, n: 1, r: 1, ..DEFAULTS }, &demo_r());
}

#[test]
fn umbra_method_on_the_demo_reports_its_uncertainty() {
    let scene = demo_scene();
    let run = estimate_with(&scene, &["--method", "umbra"], true, false, false);
    run.assert_ok();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&run.json).expect("result")).expect("json");
    assert_eq!(v["method"], "umbra");
    let angle = f(&v["angle_to_truth_deg"]);
    assert!(angle < 0.05, "umbra's angle to truth {angle}°");
    let u = &v["uncertainty"];
    assert!(f(&u["radius_deg"]) > 0.0 && f(&u["radius_deg"]) < 1.0, "{u}");
    assert_eq!(u["boundary"].as_array().map(|b| b.len()), Some(32));
    for key in ["azimuth_half_deg", "elevation_half_deg", "semi_major_deg", "semi_minor_deg", "angle_deg"] {
        assert!(u["ellipse"][key].is_number(), "{key}");
    }
}

/// `umbra --version` names the version and the features built in (a newcomer's first check
/// that the install worked, and what a bug report should carry).
#[test]
fn version_names_the_version_and_the_features() {
    let out = Command::new(BIN).arg("--version").output().expect("run umbra");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with(&format!("umbra {}", env!("CARGO_PKG_VERSION"))), "{text}");
    assert!(text.contains("features:") && text.contains("cli"), "{text}");
}

/// A reader that stops early (`umbra estimate … | head -3`) ends umbra quietly with status 0,
/// as `ls | head` does, instead of a panic about a failed print.
#[test]
fn a_closed_pipe_ends_quietly_with_status_zero() {
    let mut child = Command::new(BIN)
        .args(["estimate", "assets/demo/scene.toml", "--method", "thesis", "--preset", "fast"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run umbra");
    // The read end closed before umbra writes its report: its first line meets a broken pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for umbra");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
}

/// Output paths that cannot be written (a read-only place such as /proc, a file where a folder
/// must be) stop before any work with exit status 2, naming the flag.
#[test]
fn unwritable_outputs_exit_2_before_work() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a_file");
    std::fs::write(&file, b"x").unwrap();
    let under_file = file.join("out.json");
    let under_file = under_file.to_str().unwrap();
    let file = file.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["pose", "assets/demo/scene.toml", "--json", "/proc/umbra.json"], "--json"),
        (vec!["estimate", "assets/demo/scene.toml", "--json", "/proc/umbra.json"], "--json"),
        (vec!["estimate", "assets/demo/scene.toml", "--json", under_file], "--json"),
        (vec!["synth", "/proc/umbra-set", "--count", "1"], "OUT"),
        (vec!["eval", "assets/demo", "--out", file], "--out"),
        (vec!["prepare", "assets/demo/scene.toml", "--out", "/proc/umbra-prep"], "--out"),
        (vec!["bench", "--markers", "--quick", "--json", "/proc/umbra.json"], "--json"),
    ];
    for (args, flag) in cases {
        let out = Command::new(BIN).args(&args).current_dir(root).output().expect("run umbra");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(flag), "{args:?}: {stderr:?} does not name {flag}");
        assert!(out.stdout.is_empty() || !String::from_utf8_lossy(&out.stdout).contains("wrote"), "{args:?} wrote");
    }
}

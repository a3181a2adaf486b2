//! `umbra eval --compare`: the thesis's method and umbra's side by side, per mask kind, with the
//! real binary on a tiny `umbra synth` set (small frames, small m × n for speed).
//!
//! - every figure of compare.csv / compare.json is the figure recomputed from the per-scene
//!   rows of each method's own run (no figure is written here);
//! - compare_scenes.csv is each run's per-scene rows;
//! - each run is an ordinary eval: the thesis's run equals a plain `eval --method thesis`;
//! - a re-run resumes every item; shards merged equal one run; bad flag combinations are
//!   refused.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");
const SMALL: &[&str] = &["--m", "9", "--n", "17", "--scorer", "cpu", "--no-pictures"];

fn umbra(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run umbra")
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

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A CSV file (RFC 4180 quoting) as rows of header → value.
fn csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    common::read_csv(path).1
}

fn f(row: &BTreeMap<String, String>, col: &str) -> Option<f64> {
    row.get(col).filter(|s| !s.is_empty()).map(|s| s.parse().unwrap_or_else(|_| panic!("{col}: {s}")))
}

fn close(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0),
        (None, None) => true,
        _ => false,
    }
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let k = s.len();
    (k > 0).then(|| if k % 2 == 1 { s[k / 2] } else { (s[k / 2 - 1] + s[k / 2]) / 2.0 })
}

fn max(v: &[f64]) -> Option<f64> {
    v.iter().copied().reduce(f64::max)
}

/// The rows of an eval run by scene, in scene order (file names sort as the scenes do here).
fn rows(run: &Path) -> Vec<Value> {
    let mut files: Vec<_> =
        std::fs::read_dir(run.join("scenes")).expect("scenes/").map(|e| e.expect("entry").path()).collect();
    files.sort();
    files.iter().map(|f| json(f)).collect()
}

fn outcome(row: &Value, key: &str) -> Option<f64> {
    row["outcome"][key].as_f64()
}

fn without_timing(mut rows: Vec<Value>) -> Vec<Value> {
    for r in &mut rows {
        if let Some(o) = r.get_mut("outcome").and_then(Value::as_object_mut) {
            o.remove("seconds");
            o.remove("seconds_refine");
        }
    }
    rows
}

/// A tiny synthetic set: cubes and boxes, 160 × 120, exact and two estimated masks.
fn tiny_set(root: &Path) -> std::path::PathBuf {
    let set = root.join("set");
    ok(&umbra(&[
        "synth",
        p(&set),
        "--count",
        "3",
        "--seed",
        "5",
        "--size",
        "160x120",
        "--models",
        "soft,rotated",
        "--severity",
        "1",
        "--objects",
        "cube,box",
    ]));
    set
}

#[test]
fn comparison_rows_are_the_figures_of_each_methods_rows() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    let out = tmp.path().join("cmp");
    let stdout = ok(&umbra(&[&["eval", p(&set), "--out", p(&out), "--compare", "--masks", "all"], SMALL].concat()));
    assert!(stdout.contains("compare.md"), "{stdout}");

    let summary = json(&out.join("compare.json"));
    let table = csv(&out.join("compare.csv"));
    let scenes = csv(&out.join("compare_scenes.csv"));
    let masks: Vec<String> = table.iter().map(|r| r["mask"].clone()).collect();
    // `all`: every [inputs.masks] name; the scenes' [inputs] mask is their gt, so not twice.
    assert_eq!(masks, ["gt", "rotated_30deg", "soft_6px"]); // gt first
    assert_eq!(summary["masks"].as_array().expect("masks").len(), masks.len());
    let md = std::fs::read_to_string(out.join("compare.md")).expect("compare.md");
    assert!(md.contains("Table 4 (GT shadow): 0.407°"), "the thesis's figures beside");

    for (i, row) in table.iter().enumerate() {
        let mask = &row["mask"];
        let js = &summary["masks"][i];
        assert_eq!(js["mask"].as_str(), Some(mask.as_str()));
        for method in ["thesis", "umbra"] {
            let run = out.join(mask).join(method);
            let plan = json(&run.join("plan.json"));
            assert_eq!(plan["method"].as_str(), Some(method));
            assert_eq!(plan["mask"].as_str(), Some(mask.as_str()));
            let rs = rows(&run);
            assert_eq!(rs.len(), 3);
            let angles: Vec<f64> = rs.iter().filter_map(|r| outcome(r, "angle_deg")).collect();
            let ious: Vec<f64> = rs.iter().filter_map(|r| outcome(r, "iou")).collect();
            let secs: Vec<f64> = rs.iter().filter_map(|r| outcome(r, "seconds")).collect();
            assert_eq!(angles.len(), 3);
            let key = if method == "thesis" { "baseline" } else { "umbra" };
            for (col, field, want) in [
                ("mean_angle_deg", "mean_angle_deg", mean(&angles)),
                ("median_angle_deg", "median_angle_deg", median(&angles)),
                ("max_angle_deg", "max_angle_deg", max(&angles)),
                ("mean_iou", "mean_iou", mean(&ious)),
                ("median_seconds", "median_seconds", median(&secs)),
                ("mean_seconds", "mean_seconds", mean(&secs)),
            ] {
                let got = f(row, &format!("{method}_{col}"));
                assert!(close(got, want), "{mask} {method} {col}: {got:?} vs {want:?}");
                assert!(close(js[key][field].as_f64(), want), "{mask} {method} compare.json {field}");
            }
            // The run's own summary agrees with the comparison.
            let own = json(&run.join("summary.json"));
            assert!(close(own["mean_angle_deg"].as_f64(), mean(&angles)));
            assert!(close(own["median_seconds"].as_f64(), median(&secs)));
        }
        // Per scene: each run's row.
        let (tr, ur) = (rows(&out.join(mask).join("thesis")), rows(&out.join(mask).join("umbra")));
        let mine: Vec<&BTreeMap<String, String>> = scenes.iter().filter(|s| s["mask"] == *mask).collect();
        assert_eq!(mine.len(), 3);
        let (mut closer_u, mut closer_t) = (0, 0);
        for ((s, t), u) in mine.iter().zip(&tr).zip(&ur) {
            assert_eq!(s["scene"].as_str(), t["scene"].as_str().expect("scene"));
            assert!(close(f(s, "thesis_angle_deg"), outcome(t, "angle_deg")));
            assert!(close(f(s, "umbra_angle_deg"), outcome(u, "angle_deg")));
            assert!(close(f(s, "thesis_iou"), outcome(t, "iou")));
            assert!(close(f(s, "umbra_iou"), outcome(u, "iou")));
            assert!(close(f(s, "thesis_seconds"), outcome(t, "seconds")));
            assert!(close(f(s, "umbra_seconds"), outcome(u, "seconds")));
            let (a, b) = (outcome(t, "angle_deg").expect("angle"), outcome(u, "angle_deg").expect("angle"));
            closer_u += (b < a - 1e-9) as usize;
            closer_t += (a < b - 1e-9) as usize;
        }
        assert_eq!(f(row, "umbra_closer"), Some(closer_u as f64));
        assert_eq!(f(row, "thesis_closer"), Some(closer_t as f64));
        // The verdict follows its rule from the means.
        let (b, u) = (f(row, "thesis_mean_angle_deg").expect("b"), f(row, "umbra_mean_angle_deg").expect("u"));
        let margin = (0.1 * b).max(0.005);
        let want = if u <= b - margin {
            "gain"
        } else if u >= b + margin {
            "worse"
        } else {
            "no gain"
        };
        assert_eq!(row["verdict"], want, "{mask}");
        assert!(row["verdict_text"].starts_with(want));
        assert_eq!(row["published"], if mask == "gt" { "table4" } else { "table5" });
    }

    // Each run is an ordinary eval: the thesis's equals a plain `eval --method thesis`.
    let plain = tmp.path().join("plain");
    ok(&umbra(&[&["eval", p(&set), "--out", p(&plain), "--method", "thesis", "--mask", "gt"], SMALL].concat()));
    assert_eq!(without_timing(rows(&plain)), without_timing(rows(&out.join("gt").join("thesis"))));

    // A re-run resumes every item (results are keyed by mask and method).
    let again = ok(&umbra(
        &[&["eval", p(&set), "--out", p(&out), "--method", "thesis,umbra", "--masks", "all"], SMALL].concat(),
    ));
    assert!(again.contains("(18 items resumed)"), "{again}");
}

#[test]
fn compared_shards_merge_into_one_comparison() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    let one = tmp.path().join("one");
    let masks = ["--masks", "gt,soft_6px"];
    ok(&umbra(&[&["eval", p(&set), "--out", p(&one), "--compare"], &masks[..], SMALL].concat()));
    let (s1, s2, merged) = (tmp.path().join("s1"), tmp.path().join("s2"), tmp.path().join("merged"));
    for (k, dir) in [("1/2", &s1), ("2/2", &s2)] {
        let out =
            ok(&umbra(&[&["eval", p(&set), "--out", p(dir), "--compare", "--shard", k], &masks[..], SMALL].concat()));
        assert!(out.contains("umbra merge"), "{out}");
        assert!(!dir.join("compare.csv").exists(), "a shard writes no comparison");
    }
    ok(&umbra(&["merge", "--out", p(&merged), p(&s1), p(&s2)]));
    let strip = |rows: Vec<BTreeMap<String, String>>| {
        rows.into_iter()
            .map(|r| r.into_iter().filter(|(k, _)| !k.contains("seconds")).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(csv(&merged.join("compare.csv"))), strip(csv(&one.join("compare.csv"))));
    assert_eq!(strip(csv(&merged.join("compare_scenes.csv"))), strip(csv(&one.join("compare_scenes.csv"))));
    for run in ["gt/thesis", "gt/umbra", "soft_6px/thesis", "soft_6px/umbra"] {
        assert_eq!(without_timing(rows(&merged.join(run))), without_timing(rows(&one.join(run))), "{run}");
    }
}

#[test]
fn comparison_flags_are_checked() {
    let tmp = tempfile::tempdir().expect("tmp");
    let set = tiny_set(tmp.path());
    let out = tmp.path().join("x");
    for (args, says) in [
        (vec!["--mask", "gt", "--masks", "gt"], "not both"),
        (vec!["--masks", "gt", "--shard", "1/2"], "shards one eval"),
        (vec!["--method", "thesis", "--confidence"], "option of umbra's method"),
        (vec!["--method", "umbra,nope"], "invalid value 'nope' for '--method"),
        (vec!["--method", "umbra,umbra"], "compares exactly umbra and thesis"),
        (vec!["--compare", "--mask", "gt", "--masks", "gt"], "not both"),
        (vec!["--compare", "--tolerance-gap=-1"], "must be ≥ 0"),
    ] {
        let r = umbra(&[&["eval", p(&set), "--out", p(&out)], &args[..], SMALL].concat());
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // umbra's options reach umbra's runs (and change their fingerprint, so they run again).
    ok(&umbra(&[&["eval", p(&set), "--out", p(&out), "--compare", "--masks", "soft_6px"], SMALL].concat()));
    let gap = ok(&umbra(
        &[&["eval", p(&set), "--out", p(&out), "--compare", "--masks", "soft_6px", "--tolerance-gap", "0.3"], SMALL]
            .concat(),
    ));
    assert!(gap.contains("(3 items resumed)"), "only the thesis's run resumes: {gap}");
    assert_eq!(json(&out.join("soft_6px/umbra/plan.json"))["tolerance_gap"].as_f64(), Some(0.3));
    assert_eq!(json(&out.join("compare.json"))["tolerance_gap"].as_f64(), Some(0.3));
}

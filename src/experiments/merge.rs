//! `umbra merge`: combines the outputs of shards (`--shard K/N`, in one folder or many) into
//! one output with the reports of a single run. The reports are written by the very functions
//! a single run uses, from the same rows, so the result is the same as one run's (the timings
//! aside, which were measured where each shard ran).
//!
//! Checks: every plan file describes the same experiment (kind, scenes, method, mask,
//! configurations, umbra version); shard counts agree and no shard is missing; every item has a
//! row; where two folders hold a row for the same item they agree (timing aside).

use std::path::{Path, PathBuf};

use super::{read_plan, read_row, write_json, Kind, Plan, Row};
use crate::base::write_atomic;
use crate::{Error, Result};

/// What a merge did.
#[derive(Debug, Clone)]
pub struct Merged {
    pub plan: Plan,
    /// Plan files read.
    pub plan_files: usize,
    /// Rows copied into the output (0 when the shards wrote there already).
    pub copied: usize,
    pub items: usize,
    pub failed: usize,
}

/// The plan files in `dir`: `plan.json` and `plan-K-of-N.json`.
pub fn plan_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|error| Error::Read { path: dir.to_path_buf(), error })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            name == "plan.json" || (name.starts_with("plan-") && name.ends_with(".json") && name.contains("-of-"))
        })
        .collect();
    files.sort();
    Ok(files)
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Merges the shard folders `inputs` into `out` and writes the reports there.
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<Merged> {
    if inputs.is_empty() {
        return Err(Error::input("command line", "DIR", "name at least one shard output folder"));
    }
    let mut plans: Vec<(PathBuf, Plan)> = Vec::new();
    for dir in inputs {
        let files = plan_files(dir)?;
        if files.is_empty() {
            return Err(Error::input(
                dir,
                "plan",
                "no plan.json or plan-K-of-N.json here: not the output of eval, ablate or tradeoff",
            ));
        }
        for f in files {
            let plan = read_plan(&f)?;
            plans.push((f, plan));
        }
    }
    let (first_file, first) = plans[0].clone();
    for (file, plan) in &plans[1..] {
        if !plan.same_experiment(&first) {
            let what = if plan.kind != first.kind {
                format!("a {} run, {} is a {} run", plan.kind.name(), first_file.display(), first.kind.name())
            } else if plan.scenes != first.scenes {
                format!("other scenes than {}", first_file.display())
            } else if plan.configs != first.configs {
                format!("other parameters than {}", first_file.display())
            } else {
                format!("another method, mask, picture setting or umbra version than {}", first_file.display())
            };
            return Err(Error::input(file, "plan", format!("not a part of the same experiment: {what}")));
        }
    }
    // Shard coverage (an unsharded plan among them covers everything by itself).
    if !plans.iter().any(|(_, p)| p.shard.is_none()) {
        let counts: Vec<u32> = plans.iter().filter_map(|(_, p)| p.shard.map(|s| s.count)).collect();
        let n = counts[0];
        if let Some((file, p)) = plans.iter().find(|(_, p)| p.shard.is_some_and(|s| s.count != n)) {
            let other = p.shard.map_or(0, |s| s.count);
            return Err(Error::input(
                file,
                "shard",
                format!("split into {other} shards, {} into {n}", first_file.display()),
            ));
        }
        let missing: Vec<String> = (1..=n)
            .filter(|k| !plans.iter().any(|(_, p)| p.shard.is_some_and(|s| s.index == *k)))
            .map(|k| format!("{k}/{n}"))
            .collect();
        if !missing.is_empty() {
            return Err(Error::input(
                &inputs[0],
                "shard",
                format!(
                    "shard {} missing (no plan file for it in the folders given); run it, or name its folder",
                    missing.join(", ")
                ),
            ));
        }
    }

    std::fs::create_dir_all(out).map_err(|error| Error::Write { path: out.to_path_buf(), error })?;
    let mut merged = Plan { shard: None, ..first.clone() };
    merged.set = first.set.clone();
    let mut copied = 0;
    let mut failed = 0;
    let mut missing = Vec::new();
    for i in 0..merged.items() {
        let (s, c) = merged.item(i);
        let rel = merged.row_path(&merged.scenes[s], &merged.configs[c].key);
        let found: Vec<(&PathBuf, Row)> =
            inputs.iter().filter_map(|d| read_row(&d.join(&rel)).map(|r| (d, r))).collect();
        let Some((src, row)) = found.first() else {
            missing.push(format!("{}/{}", merged.scenes[s], merged.configs[c].key));
            continue;
        };
        for (other, r) in &found[1..] {
            if r.without_timing() != row.without_timing() {
                return Err(Error::input(
                    other.join(&rel),
                    "row",
                    format!(
                        "differs from {} (the shards ran on different inputs or umbra versions)",
                        src.join(&rel).display()
                    ),
                ));
            }
        }
        failed += !row.ok() as usize;
        if !same_dir(src, out) {
            if let Some(o) = &row.outcome {
                for pic in [&o.overlay, &o.heatmap].into_iter().flatten() {
                    let from = src.join(pic);
                    let bytes = std::fs::read(&from).map_err(|error| Error::Read { path: from.clone(), error })?;
                    write_atomic(&out.join(pic), &bytes)?;
                }
            }
            write_json(&out.join(&rel), row)?;
            copied += 1;
        }
    }
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(5).map(String::as_str).collect();
        return Err(Error::input(
            &inputs[0],
            "rows",
            format!(
                "{} of {} results missing ({}{}): a shard did not finish; re-run it (it resumes) and merge again",
                missing.len(),
                merged.items(),
                shown.join(", "),
                if missing.len() > 5 { ", …" } else { "" }
            ),
        ));
    }
    write_json(&out.join(merged.file_name()), &merged)?;
    write_reports(out, &merged)?;
    Ok(Merged { plan: merged.clone(), plan_files: plans.len(), copied, items: merged.items(), failed })
}

/// The reports of a complete plan in `out`, by its kind.
pub fn write_reports(out: &Path, plan: &Plan) -> Result<()> {
    match plan.kind {
        Kind::Eval => super::eval::write_reports(out, plan).map(|_| ()),
        Kind::Ablate => super::ablate::write_reports(out, plan).map(|_| ()),
        Kind::Tradeoff => super::tradeoff::write_reports(out, plan).map(|_| ()),
    }
}

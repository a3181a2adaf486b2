//! Running a plan: the items without a valid row, one scene after another, each row written as
//! it finishes; progress and cancelling.

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::base::angle_between;
use crate::base::write_atomic;
use crate::pipeline::{self, Prepared};
use crate::scene::Scene;
use crate::search::Method;
use crate::search::SearchEvent;
use crate::shadow::{Counts, Scorer};
use crate::{Error, Result};

use super::*;

/// What a run reports as it goes (the CLI draws progress bars from these).
#[derive(Debug)]
pub enum Progress<'a> {
    /// Items this run (or shard) owns, and how many of them were already complete on disk.
    Planned { items: usize, resumed: usize },
    /// An item starts (`number` counts from 1 among the items that run).
    Started { scene: &'a str, config: &'a str, number: usize, of: usize },
    /// Directions scored in the current item (candidates, then caps).
    Directions { done: u64, total: u64 },
    /// An item's row is on disk.
    Finished { row: &'a Row },
}

/// What a run did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunCounts {
    /// Items this run owns.
    pub items: usize,
    /// Found complete on disk and skipped.
    pub resumed: usize,
    /// Run now.
    pub ran: usize,
    /// Of all owned items, those whose row is a failure.
    pub failed: usize,
}

/// Options of a run.
pub struct RunOptions<'a> {
    /// Recompute every item even where a matching row exists.
    pub force: bool,
    pub cancel: &'a AtomicBool,
}

/// Everything one scene's items share.
pub(super) struct SceneWork {
    /// The scene's index in the plan.
    index: usize,
    scene: Scene,
    digest: Fnv,
    seconds_load: f64,
    /// Choosing and opening the scorer (a GPU's start-up).
    seconds_scorer: f64,
    prepared: Option<std::result::Result<Prepared, String>>,
    memo: Option<CandidateMemo>,
    seconds_candidates: f64,
}

/// Runs the items of `plan` (its shard's, if any) that have no matching row under `out`, and
/// writes each row as it finishes. Cancelling leaves the rows finished so far; the item in
/// progress is dropped and `Error::Cancelled` returned.
pub fn run_plan(
    plan: &Plan,
    set: &SceneSet,
    out: &Path,
    options: &RunOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunCounts> {
    let method = plan.method()?;
    std::fs::create_dir_all(out).map_err(|error| Error::Write { path: out.to_path_buf(), error })?;
    write_json(&out.join(plan.file_name()), plan)?;

    let owned: Vec<usize> = (0..plan.items()).filter(|&i| plan.shard.is_none_or(|s| s.selects(i))).collect();
    // First pass: which owned items are already done (cheap: reads rows and scene files).
    let mut digests: HashMap<usize, std::result::Result<(Scene, Fnv, f64), String>> = HashMap::new();
    let mut todo = Vec::new();
    let mut counts = RunCounts { items: owned.len(), ..RunCounts::default() };
    for &i in &owned {
        let (s, c) = plan.item(i);
        let entry = digests.entry(s).or_insert_with(|| load_scene(set, &plan.scenes[s], plan));
        let done = match (entry, options.force) {
            (Ok((_, digest, _)), false) => {
                let fingerprint = item_fingerprint(*digest, &plan.configs[c].params);
                read_row(&out.join(plan.row_path(&plan.scenes[s], &plan.configs[c].key)))
                    .filter(|r| r.ok() && r.fingerprint == fingerprint && pictures_present(out, plan, r))
            }
            _ => None,
        };
        match done {
            Some(row) => {
                counts.resumed += 1;
                counts.failed += !row.ok() as usize;
            }
            None => todo.push(i),
        }
    }
    progress(&Progress::Planned { items: owned.len(), resumed: counts.resumed });

    let mut current: Option<(usize, SceneWork)> = None;
    for (number, &i) in todo.iter().enumerate() {
        if options.cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let (s, c) = plan.item(i);
        let config = &plan.configs[c];
        progress(&Progress::Started {
            scene: &plan.scenes[s],
            config: &config.key,
            number: number + 1,
            of: todo.len(),
        });
        if current.as_ref().map(|(cs, _)| *cs) != Some(s) {
            current = None;
            // Loaded again for timing: the per-scene time includes loading the scene file.
            match load_scene(set, &plan.scenes[s], plan) {
                Ok((scene, digest, seconds_load)) => {
                    current = Some((
                        s,
                        SceneWork {
                            index: s,
                            scene,
                            digest,
                            seconds_load,
                            seconds_scorer: 0.0,
                            prepared: None,
                            memo: None,
                            seconds_candidates: 0.0,
                        },
                    ));
                }
                Err(message) => {
                    let row = failed_row(plan, s, config, String::new(), message);
                    finish(out, plan, &row, &mut counts, progress)?;
                    continue;
                }
            }
        }
        let Some((_, work)) = current.as_mut() else { continue };
        let row = match run_item(plan, method, work, config, out, options.cancel, progress) {
            Ok(row) => row,
            Err(Error::Cancelled) => return Err(Error::Cancelled),
            // A file that cannot be written fails the run, not the scene.
            Err(e @ Error::Write { .. }) => return Err(e),
            Err(e) => failed_row(plan, s, config, item_fingerprint(work.digest, &config.params), e.to_string()),
        };
        finish(out, plan, &row, &mut counts, progress)?;
    }
    Ok(counts)
}

pub(super) fn finish(
    out: &Path,
    plan: &Plan,
    row: &Row,
    counts: &mut RunCounts,
    progress: &mut dyn FnMut(&Progress),
) -> Result<()> {
    write_json(&out.join(plan.row_path(&row.scene, &row.config)), row)?;
    counts.ran += 1;
    counts.failed += !row.ok() as usize;
    progress(&Progress::Finished { row });
    Ok(())
}

/// Whether a row's pictures are on disk, and there when the plan wants them.
pub(super) fn pictures_present(out: &Path, plan: &Plan, row: &Row) -> bool {
    let Some(o) = &row.outcome else { return true };
    let wanted = plan.kind == Kind::Eval && plan.pictures;
    (!wanted || o.overlay.is_some())
        && [&o.overlay, &o.heatmap].iter().all(|p| p.as_ref().is_none_or(|p| out.join(p).is_file()))
}

/// Loads the set's scene `name` and its digest; the error as text (it goes into a row). By name,
/// not by index: a plan may run on some of the set's scenes only (a photo variant that not
/// every scene declares).
pub(super) fn load_scene(set: &SceneSet, name: &str, plan: &Plan) -> std::result::Result<(Scene, Fnv, f64), String> {
    let started = Instant::now();
    let entry = set
        .scenes
        .iter()
        .find(|e| e.name == name)
        .ok_or_else(|| format!("{}: no scene {name} in the set", set.dir.display()))?;
    let bytes = std::fs::read(&entry.path).map_err(|e| format!("{}: cannot read: {e}", entry.path.display()))?;
    let scene = crate::pipeline::load_scene(&entry.path).map_err(|e| e.to_string())?;
    let digest = scene_digest(&scene, &bytes, plan);
    Ok((scene, digest, started.elapsed().as_secs_f64()))
}

pub(super) fn failed_row(plan: &Plan, s: usize, config: &ConfigSpec, fingerprint: String, error: String) -> Row {
    Row {
        schema: SCHEMA,
        scene: plan.scenes[s].clone(),
        config: config.key.clone(),
        params: config.params,
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        fingerprint,
        status: "failed".to_string(),
        error: Some(error),
        outcome: None,
    }
}

pub(super) fn counts3(c: Counts) -> [u32; 3] {
    [c.tp, c.fp, c.fn_]
}

/// Runs one item: prepares the scene on its first item, scores the candidates once, then the
/// configuration's search; eval also draws the pictures and checks the preprocessing.
pub(super) fn run_item(
    plan: &Plan,
    method: Method,
    work: &mut SceneWork,
    config: &ConfigSpec,
    out: &Path,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Row> {
    config.params.validate()?;
    if work.prepared.is_none() {
        let choice = plan.scorer_choice()?;
        let started = Instant::now();
        let prepared = pipeline::prepare(work.scene.clone(), plan.mask.as_deref()).and_then(|mut p| {
            // The scene's whole job decides `auto`: its candidates and every configuration here.
            let refine: u64 = plan.configs.iter().map(|c| c.params.refine_evaluations()).sum();
            p.use_scorer(choice, p.a.len() as u64 * p.b.len() as u64 + refine)?;
            Ok(p)
        });
        // Opening a GPU is part of the scene's time; preprocessing reports its own share.
        work.seconds_scorer =
            (started.elapsed().as_secs_f64() - prepared.as_ref().map_or(0.0, |p| p.seconds_preprocess)).max(0.0);
        work.prepared = Some(prepared.map_err(|e| e.to_string()));
    }
    let prepared = match work.prepared.as_ref() {
        Some(Ok(p)) => p,
        // The error as preprocessing gave it (it names the file and the field).
        Some(Err(message)) => {
            return Ok(failed_row(
                plan,
                work.index,
                config,
                item_fingerprint(work.digest, &config.params),
                message.clone(),
            ))
        }
        None => return Err(Error::input(&work.scene.path, "scene", "not prepared")),
    };
    let seconds_prepare = prepared.seconds_preprocess;
    // Eval runs one configuration per scene: it scores the candidates in the search itself.
    // Ablations and sweeps score them once per scene and replay them for every configuration.
    let replay = plan.kind != Kind::Eval;
    if replay && work.memo.is_none() {
        let started = Instant::now();
        let memo = CandidateMemo::new(prepared, prepared.search_scorer(), cancel, &mut |done, total| {
            progress(&Progress::Directions { done, total })
        })?;
        work.seconds_candidates = started.elapsed().as_secs_f64();
        work.memo = Some(memo);
    }
    let memo_scorer = work.memo.as_ref().filter(|_| replay).map(|memo| MemoScorer::new(prepared.search_scorer(), memo));
    let scorer: &dyn Scorer = match &memo_scorer {
        Some(m) => m,
        None => prepared.search_scorer(),
    };

    let mut caps = heatmap::CapCollector::default();
    let want_caps = plan.kind == Kind::Eval && plan.pictures;
    let umbra_options = plan.umbra_options();
    let estimate =
        search_with(prepared, scorer, method, &config.params, &umbra_options, cancel, &mut |event: &SearchEvent| {
            if let SearchEvent::Progress { done, total } = event {
                progress(&Progress::Directions { done: *done, total: *total });
            }
            if want_caps {
                caps.observe(event);
            }
        })?;
    // The estimate's wall time as one `umbra estimate` would spend it: loading, preprocessing,
    // the candidates (scored once per scene when replayed) and the refinement.
    let seconds_candidates = if replay { work.seconds_candidates } else { estimate.seconds_candidates };
    let seconds =
        work.seconds_load + work.seconds_scorer + seconds_prepare + seconds_candidates + estimate.seconds_refine;

    let truth = prepared.scene.truth;
    let mut outcome = Outcome {
        mask_name: prepared.mask_name.clone(),
        mask_pixels: prepared.mask.count(),
        light: estimate.result.light.to_array(),
        iou: estimate.result.counts.iou(),
        counts: counts3(estimate.result.counts),
        initial_light: estimate.initial.light.to_array(),
        initial_iou: estimate.initial.counts.iou(),
        initial_counts: counts3(estimate.initial.counts),
        truth: truth.map(|t| t.light.to_array()),
        truth_kind: truth.map(|t| t.kind.as_str().to_string()),
        angle_deg: truth.map(|t| angle_between(estimate.result.light, t.light).to_degrees()),
        initial_angle_deg: truth.map(|t| angle_between(estimate.initial.light, t.light).to_degrees()),
        truth_iou: truth.map(|t| prepared.scorer.score(t.light).iou()),
        candidates: estimate.candidates,
        scorer: scorer.name().to_string(),
        evaluations: estimate.evaluations,
        seconds,
        seconds_refine: estimate.seconds_refine,
        shadow_check: None,
        overlay: None,
        heatmap: None,
        warnings: crate::pipeline::warnings_after(prepared, estimate.result.light, estimate.result.counts.iou())
            .into_iter()
            .map(|w| RowWarning { code: w.code.to_string(), message: w.message })
            .collect(),
        radii_deg: estimate
            .uncertainty
            .as_ref()
            .and_then(|u| Some([u.radius50_deg?, u.radius68_deg?, u.radius90_deg?, u.radius95_deg?])),
        near_best_radius_deg: estimate.uncertainty.as_ref().map(|u| u.radius_deg),
        bound_features: estimate.uncertainty.as_ref().and_then(|u| u.bound.as_ref()).map(|b| b.features),
    };
    let scene_name = &plan.scenes[work.index];
    if plan.kind == Kind::Eval {
        outcome.shadow_check = check_truth_shadow(prepared);
        if plan.pictures {
            let overlay_rel = format!("overlays/{scene_name}.png");
            let png = eval::overlay_picture(prepared, &estimate, &outcome, scene_name)?;
            write_atomic(&out.join(&overlay_rel), &png)?;
            outcome.overlay = Some(overlay_rel);
            if !caps.caps.is_empty() {
                let heatmap_rel = format!("heatmaps/{scene_name}.png");
                let title = format!("{scene_name}: IoU over each cap (φ radial, θ around), chosen sectors by level");
                let img = heatmap::render(&caps.caps, truth.map(|t| t.light), &title)?;
                write_atomic(&out.join(&heatmap_rel), &crate::report::overlay::png_bytes(&img)?)?;
                outcome.heatmap = Some(heatmap_rel);
            }
        }
    }
    Ok(Row {
        schema: SCHEMA,
        scene: scene_name.clone(),
        config: config.key.clone(),
        params: config.params,
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        fingerprint: item_fingerprint(work.digest, &config.params),
        status: "ok".to_string(),
        error: None,
        outcome: Some(outcome),
    })
}

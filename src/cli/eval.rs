//! `umbra eval SET --out DIR`: the thesis's Tables 4/5 on a set of scenes; also the progress
//! display and the search options the other experiment commands share.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use umbra::experiments::compare::{self, ComparePlan};
use umbra::experiments::{self, eval, masks, Plan, Progress, RunCounts, RunOptions, SceneSet, Shard};
use umbra::pipeline::ScorerChoice;
use umbra::search::Method;
use umbra::Error;

use super::search_flags::{ParamFlags, SearchFlags, UmbraArgs};

/// Search options of an experiment. Every scene runs with the same parameters: the defaults,
/// then `--preset`, then the flags (a scene's `[search]` section is for `umbra estimate`).
#[derive(Debug, Args)]
pub struct SearchOptions {
    /// The method: "umbra" (umbra's own, the default) or "thesis" (the thesis's method
    /// exactly, the baseline); "umbra,thesis" is `--compare`.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "umbra")]
    pub method: Vec<Method>,
    #[command(flatten)]
    pub flags: SearchFlags,
    #[command(flatten)]
    pub params: ParamFlags,
}

impl SearchOptions {
    /// Whether `--method` names both methods ("umbra,thesis" or "thesis,umbra").
    pub fn both_methods(&self) -> Result<bool> {
        match self.method.as_slice() {
            [_] => Ok(false),
            [a, b] if a != b => Ok(true),
            _ => Err(Error::input(
                "command line",
                "--method",
                "a list of methods compares exactly umbra and thesis (\"umbra,thesis\")",
            )
            .into()),
        }
    }

    /// The one method of a run that compares none.
    pub fn method(&self) -> Result<Method> {
        match self.method.as_slice() {
            [one] => Ok(*one),
            _ => Err(Error::input("command line", "--method", "give one method (or --compare)").into()),
        }
    }
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The scene set: a folder whose subfolders each hold a scene.toml (taken in sorted order).
    pub set: PathBuf,
    /// Output folder: scenes/NAME.json per scene as it finishes, overlays/ and heatmaps/, then
    /// report.md, scenes.csv and summary.json. A re-run resumes: scenes already done with the
    /// same inputs and parameters are skipped.
    #[arg(long)]
    pub out: PathBuf,
    /// A mask named in each scene's [inputs.masks] (default: the scene's [inputs] mask), "photo"
    /// (the mask extracted from each scene's photos) or "photo:NAME" (from [inputs.photos.NAME]).
    #[arg(long)]
    pub mask: Option<String>,
    #[command(flatten)]
    pub search: SearchOptions,
    /// Run only part K of N of the scenes (for a cluster job array: `--shard $SLURM_ARRAY_TASK_ID/N`
    /// with `--array=1-N`); combine the parts with `umbra merge`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Recompute every scene, even those already done.
    #[arg(long)]
    pub force: bool,
    /// Skip the overlay and heatmap pictures.
    #[arg(long = "no-pictures")]
    pub no_pictures: bool,
    /// Run the thesis's method and umbra's on the same scenes, each an eval of its own in
    /// OUT/MASK/METHOD/, and compare them per mask kind: compare.md, compare.csv,
    /// compare_scenes.csv and compare.json in OUT (same as `--method umbra,thesis`).
    #[arg(long)]
    pub compare: bool,
    /// Several mask kinds, comma-separated: names from [inputs.masks], "mask" (each scene's
    /// [inputs] mask), "photo", "photo:NAME", "all" (every [inputs.masks] name each scene lists;
    /// no photo masks) and "photos" ("photo" and every photo:NAME a scene declares; a scene
    /// without a variant is left out of its eval). Each mask kind is an eval of its own in
    /// OUT/MASK/, side by side in OUT/masks.md, masks.csv and masks.json; with --compare, the
    /// kinds compared.
    #[arg(long, value_delimiter = ',')]
    pub masks: Vec<String>,
}

/// Sets umbra's options of a plan; an error where the plan runs the thesis's method.
pub fn apply_umbra_options(plan: &mut Plan, umbra: &UmbraArgs) -> Result<()> {
    if umbra.any() && plan.method != Method::Umbra.name() {
        return Err(Error::input(
            "command line",
            if umbra.confidence { "--confidence" } else { "--tolerance-gap" },
            "is an option of umbra's method (--method umbra, or --compare, where it applies to umbra's runs)",
        )
        .into());
    }
    plan.confidence = umbra.confidence;
    plan.tolerance_gap = umbra.gap()?;
    Ok(())
}

pub fn run(args: EvalArgs) -> Result<()> {
    super::check_output_dir(&args.out, "--out")?;
    let set = SceneSet::load(&args.set)?;
    if args.compare || args.search.both_methods()? {
        return run_compare(&args, &set);
    }
    if !args.masks.is_empty() {
        return run_masks(&args, &set);
    }
    if args.search.method()? == Method::Umbra {
        super::refuse_thesis_only(
            &args.search.params.thesis_only(),
            "--method thesis, or --compare, which passes it to the thesis's runs",
        )?;
    }
    let mut plan =
        eval::plan(&set, args.search.method()?, args.mask.as_deref(), args.search.params.params()?, !args.no_pictures);
    apply_umbra_options(&mut plan, &args.search.flags.umbra)?;
    let Some(counts) = run_plan(&mut plan, &set, &args.out, args.force, args.shard, args.search.flags.scorer)? else {
        return Ok(());
    };
    let s = eval::write_reports(&args.out, &plan)?;
    let deg = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.3}°"));
    println!("eval         {} scenes, {} failed ({} resumed)", s.scenes, s.failed, counts.resumed);
    if s.with_truth > 0 {
        println!(
            "angle        mean {}, median {}, max {}; under 1° {:.0} %, under 5° {:.0} %  (thesis Table 4: mean 0.407°, median 0.267°, max 1.404°)",
            deg(s.mean_angle_deg),
            deg(s.median_angle_deg),
            deg(s.max_angle_deg),
            100.0 * s.share_under_1deg.unwrap_or(0.0),
            100.0 * s.share_under_5deg.unwrap_or(0.0)
        );
    }
    println!(
        "IoU          mean {} (initial {})  (thesis Table 4: 0.888)",
        s.mean_iou.map_or("–".into(), |v| format!("{v:.4}")),
        s.mean_initial_iou.map_or("–".into(), |v| format!("{v:.4}"))
    );
    println!("time         {:.2} s per scene, {:.1} s in all", s.mean_seconds.unwrap_or(0.0), s.total_seconds);
    for name in &s.preprocessing_flagged {
        println!("note         {name}: preprocessing cannot keep the whole true shadow (see the report)");
    }
    for f in &s.failed_scenes {
        println!("failed       {}: {}", f.scene, f.error);
    }
    if !s.warned_scenes.is_empty() {
        println!(
            "warnings     {} of {} scenes flagged (what estimate --strict exits 3 on; see scenes.csv)",
            s.warned_scenes.len(),
            s.scenes
        );
        for w in s.warned_scenes.iter().take(10) {
            println!("warned       {}: {}", w.scene, w.codes.join(", "));
        }
    }
    println!("report       {}", args.out.join("report.md").display());
    Ok(())
}

/// `--masks` without `--compare`: the one method's eval on each mask kind, each in its own
/// folder, then the reports side by side (`umbra::experiments::masks`).
fn run_masks(args: &EvalArgs, set: &SceneSet) -> Result<()> {
    if args.mask.is_some() {
        return Err(Error::input("command line", "--masks", "give --mask or --masks, not both").into());
    }
    if args.shard.is_some() {
        return Err(Error::input(
            "command line",
            "--shard",
            "shards one eval: with --masks, shard each mask kind's eval (--mask NAME --out OUT/NAME) and merge them",
        )
        .into());
    }
    let method = args.search.method()?;
    if method == Method::Umbra {
        super::refuse_thesis_only(
            &args.search.params.thesis_only(),
            "--method thesis, or --compare, which passes it to the thesis's runs",
        )?;
    }
    let params = args.search.params.params()?;
    let kinds = masks::expand(set, &args.masks)?;
    let runs = masks::runs(&kinds);
    for (kind, run) in kinds.iter().zip(&runs) {
        let mut plan = eval::plan(set, method, kind.mask.as_deref(), params, !args.no_pictures);
        plan.scenes = kind.scenes.clone();
        apply_umbra_options(&mut plan, &args.search.flags.umbra)?;
        let dir = args.out.join(&run.dir);
        eprintln!("eval         {} on mask {} → {}", method.name(), masks::label(run.mask.as_deref()), dir.display());
        run_plan(&mut plan, set, &dir, args.force, None, args.search.flags.scorer)?;
        eval::write_reports(&dir, &plan)?;
    }
    let s = masks::write_reports(&args.out, set, &runs)?;
    let deg = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.3}°"));
    println!("eval         {} scenes, {} mask kinds, method {}", s.scenes, s.masks.len(), s.method);
    for m in &s.masks {
        println!(
            "{:20} {} scenes{}: angle mean {}, median {}, max {}",
            m.mask,
            m.scenes,
            if m.failed > 0 { format!(" ({} failed)", m.failed) } else { String::new() },
            deg(m.mean_angle_deg),
            deg(m.median_angle_deg),
            deg(m.max_angle_deg)
        );
    }
    println!("report       {}", args.out.join("masks.md").display());
    Ok(())
}

/// `--compare`: the eval of each method on each mask kind, then the comparison's reports.
fn run_compare(args: &EvalArgs, set: &SceneSet) -> Result<()> {
    if args.mask.is_some() && !args.masks.is_empty() {
        return Err(Error::input("command line", "--masks", "give --mask or --masks, not both").into());
    }
    let named: Vec<String> = if args.masks.is_empty() {
        vec![args.mask.clone().unwrap_or_else(|| "mask".into())]
    } else {
        args.masks.clone()
    };
    let kinds = masks::expand(set, &named)?;
    let masks: Vec<Option<String>> = kinds.iter().map(|k| k.mask.clone()).collect();
    let params = args.search.params.params()?;
    args.search.flags.umbra.gap()?;
    let cplan = ComparePlan::new(set, &masks);
    std::fs::create_dir_all(&args.out).map_err(|error| Error::Write { path: args.out.clone(), error })?;
    experiments::write_json(&args.out.join(compare::PLAN_FILE), &cplan)?;
    let mut runs = Vec::new();
    for run in &cplan.runs {
        let method = Method::parse(&run.method)
            .ok_or_else(|| Error::input("compare plan", "method", format!("unknown method {:?}", run.method)))?;
        let mut plan = eval::plan(set, method, run.mask.as_deref(), params, !args.no_pictures);
        // A mask kind runs on the scenes that have it (a photo variant some scenes lack).
        if let Some(kind) = kinds.iter().find(|k| k.mask == run.mask) {
            plan.scenes = kind.scenes.clone();
        }
        if method == Method::Umbra {
            apply_umbra_options(&mut plan, &args.search.flags.umbra)?;
        }
        runs.push((run.clone(), plan, args.out.join(&run.dir)));
    }
    let resumed = if args.shard.is_some() {
        // One shard of the comparison: each run's shard in turn; `umbra merge` makes the reports.
        for (run, plan, dir) in &mut runs {
            eprintln!(
                "compare      {} on mask {} → {}",
                run.method,
                compare::mask_label(run.mask.as_deref()),
                dir.display()
            );
            run_plan(plan, set, dir, args.force, args.shard, args.search.flags.scorer)?;
        }
        println!(
            "compare      shard done in {}; when every shard is done, merge the comparison's folders: umbra merge --out DIR {} …",
            args.out.display(),
            args.out.display()
        );
        return Ok(());
    } else {
        run_interleaved(&mut runs, set, args.force, args.search.flags.scorer)?
    };
    let s = compare::write_reports(&args.out, &cplan)?;
    println!(
        "compare      {} scenes, {} mask kinds, thesis vs umbra ({resumed} items resumed)",
        s.scenes,
        s.masks.len()
    );
    for m in &s.masks {
        let secs = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2} s"));
        println!(
            "{:12} {}; median time {} → {}",
            m.mask,
            m.verdict_text,
            secs(m.baseline.median_seconds),
            secs(m.umbra.median_seconds)
        );
    }
    println!("report       {}", args.out.join("compare.md").display());
    Ok(())
}

/// Runs a comparison's evals scene by scene: each scene with every run before the next
/// scene, the methods' order alternating from scene to scene, so that a change in the machine's
/// load (other work on shared cores) or a warm file cache favours neither method's times. Each
/// scene of a run is its one-scene shard (`--shard k/N`, N = the run's scenes, k the scene's
/// place among them: the round-robin deal gives shard k exactly scene k; a run without the
/// scene skips it); the shards' plan files are replaced by the run's `plan.json`, and each run's
/// reports are written at the end. Returns the number of items resumed.
fn run_interleaved(
    runs: &mut [(compare::CompareRun, Plan, PathBuf)],
    set: &SceneSet,
    force: bool,
    scorer: ScorerChoice,
) -> Result<usize> {
    let n = set.scenes.len() as u32;
    let items_total: u64 = runs.iter().map(|(_, plan, _)| plan.scenes.len() as u64).sum();
    for (_, plan, _) in runs.iter_mut() {
        for c in &plan.configs {
            c.params.validate()?;
        }
        plan.scorer = scorer.name().to_string();
        plan.scorer_choice()?;
    }
    let cancel = super::cancel_flag();
    let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
    let items = multi.add(ProgressBar::new(items_total));
    items.set_style(
        ProgressStyle::with_template("{prefix:9} [{bar:30}] {pos}/{len} items, {elapsed} ({eta} left)  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    items.set_prefix("compare");
    let dirs = multi.add(ProgressBar::new(0));
    dirs.set_style(
        ProgressStyle::with_template("{spinner:9} [{bar:30}] {human_pos}/{human_len} directions, {per_sec}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut resumed = 0;
    let mut outcome = Ok(());
    'scenes: for k in 1..=n {
        // Per mask kind the methods run in turn; which goes first alternates per scene.
        let mut order: Vec<usize> = (0..runs.len()).collect();
        if k % 2 == 0 {
            for pair in order.chunks_mut(2) {
                pair.reverse();
            }
        }
        let scene = &set.scenes[k as usize - 1].name;
        for i in order {
            let (run, plan, dir) = &runs[i];
            let Some(place) = plan.scenes.iter().position(|s| s == scene) else { continue };
            let shard = Shard { index: place as u32 + 1, count: plan.scenes.len() as u32 };
            let part = Plan { shard: Some(shard), ..plan.clone() };
            let label = format!("{} {}", compare::mask_label(run.mask.as_deref()), run.method);
            let result =
                experiments::run_plan(&part, set, dir, &RunOptions { force, cancel }, &mut |p: &Progress| match p {
                    Progress::Planned { resumed: r, .. } => {
                        resumed += *r;
                        items.inc(*r as u64);
                    }
                    Progress::Started { scene, .. } => {
                        items.set_message(format!("{scene} {label}"));
                        dirs.set_position(0);
                    }
                    Progress::Directions { done, total } => {
                        dirs.set_length(*total);
                        dirs.set_position(*done);
                    }
                    Progress::Finished { row } => {
                        items.inc(1);
                        if let Some(e) = &row.error {
                            items.println(format!("{} {label}: failed: {e}", row.scene));
                        }
                    }
                });
            let _ = std::fs::remove_file(dir.join(part.file_name()));
            if let Err(e) = result {
                outcome = Err(e);
                break 'scenes;
            }
        }
    }
    dirs.finish_and_clear();
    items.finish_and_clear();
    match outcome {
        Err(Error::Cancelled) => {
            eprintln!("umbra: cancelled: finished scenes are kept; run the same command again to resume");
            return Err(Error::Cancelled.into());
        }
        other => other?,
    }
    for (_, plan, dir) in runs.iter() {
        experiments::write_json(&dir.join(plan.file_name()), plan)?;
        eval::write_reports(dir, plan)?;
    }
    Ok(resumed)
}

/// What a shard prints when it is done.
/// The common run of eval, ablate and tradeoff: validates the plan's parameters, applies
/// `--shard` and `--scorer`, and runs it with progress. `None` when this was one shard of
/// several: its rows are written and `umbra merge` makes the reports.
pub fn run_plan(
    plan: &mut Plan,
    set: &SceneSet,
    out: &Path,
    force: bool,
    shard: Option<Shard>,
    scorer: ScorerChoice,
) -> Result<Option<RunCounts>> {
    for c in &plan.configs {
        c.params.validate()?;
    }
    plan.shard = shard;
    plan.scorer = scorer.name().to_string();
    plan.scorer_choice()?;
    let counts = run_with_progress(plan, set, out, force)?;
    if plan.shard.is_some() {
        print_shard_done(plan, &counts, out);
        return Ok(None);
    }
    Ok(Some(counts))
}

pub fn print_shard_done(plan: &Plan, counts: &RunCounts, out: &Path) {
    if let Some(shard) = plan.shard {
        println!(
            "shard {shard}: {} items ({} resumed, {} failed) in {}; when every shard is done: umbra merge --out DIR {} …",
            counts.items,
            counts.resumed,
            counts.failed,
            out.display(),
            out.display()
        );
    }
}

/// Runs a plan with two progress bars (items; directions of the current item) and Ctrl-C:
/// cancelling keeps every finished row and says how to resume.
pub fn run_with_progress(plan: &Plan, set: &SceneSet, out: &Path, force: bool) -> Result<RunCounts> {
    let cancel = super::cancel_flag();
    let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
    let items = multi.add(ProgressBar::new(0));
    items.set_style(
        ProgressStyle::with_template("{prefix:9} [{bar:30}] {pos}/{len} items, {elapsed} ({eta} left)  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    items.set_prefix(plan.kind.name());
    let dirs = multi.add(ProgressBar::new(0));
    dirs.set_style(
        ProgressStyle::with_template("{spinner:9} [{bar:30}] {human_pos}/{human_len} directions, {per_sec}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut finished = 0usize;
    let mut owned = 0usize;
    let outcome = experiments::run_plan(plan, set, out, &RunOptions { force, cancel }, &mut |p: &Progress| match p {
        Progress::Planned { items: n, resumed } => {
            owned = *n;
            finished = *resumed;
            items.set_length((*n - *resumed) as u64);
            if *resumed > 0 {
                items.println(format!("resuming: {resumed} of {n} items already done in {}", out.display()));
            }
        }
        Progress::Started { scene, config, .. } => {
            items.set_message(format!("{scene} {config}"));
            dirs.set_position(0);
        }
        Progress::Directions { done, total } => {
            dirs.set_length(*total);
            dirs.set_position(*done);
        }
        Progress::Finished { row } => {
            finished += 1;
            items.inc(1);
            if let Some(e) = &row.error {
                items.println(format!("{} {}: failed: {e}", row.scene, row.config));
            }
        }
    });
    dirs.finish_and_clear();
    items.finish_and_clear();
    match outcome {
        Err(Error::Cancelled) => {
            eprintln!(
                "umbra: cancelled: {finished} of {owned} items complete in {}; run the same command again to resume",
                out.display()
            );
            Err(Error::Cancelled.into())
        }
        other => Ok(other?),
    }
}

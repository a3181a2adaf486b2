//! `umbra estimate SCENE`: run the method on one scene, print a summary, write the result,
//! trace and overlay files on request.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use umbra::base::{azimuth_elevation_deg, write_atomic};
use umbra::pipeline;
use umbra::report::overlay::{background, overlay, png_bytes};
use umbra::report::result::ResultFile;
use umbra::report::trace::TraceRecorder;
use umbra::scene::Scene;
use umbra::search::Method;
use umbra::search::{SearchEvent, SearchParams};
use umbra::Error;

use super::search_flags::{ParamFlags, SearchFlags};

#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// The scene file (scene.toml), or a views file (`views = ["a/scene.toml", …]`: several
    /// views of one marker, object and light, the first the reference; docs/methods.md, "Several views and several masks").
    pub scene: PathBuf,
    /// The method: "umbra" (the default: global stage, continuous score and optimizer,
    /// uncertainty) or "thesis" (the thesis's method exactly, the baseline); default: the
    /// scene's [search] method, else umbra.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    #[command(flatten)]
    pub search: SearchFlags,
    /// umbra's method: further views of the same marker and light (scene files, each with its
    /// own pose and mask) for one joint estimate (docs/methods.md, "Several views and several masks").
    #[arg(long = "view")]
    pub views: Vec<PathBuf>,
    /// umbra's method: an ensemble of masks of this view (names from [inputs.masks] or paths,
    /// comma-separated; "all" = the scene's mask and every [inputs.masks] entry); scores combine
    /// by their median, so one bad mask of three or more cannot pull the answer.
    #[arg(long, value_delimiter = ',')]
    pub ensemble: Vec<String>,
    /// A mask named in [inputs.masks], a mask file, "photo" (the mask extracted from [inputs]
    /// frame_with_object, against frame when the scene has it) or "photo:NAME" (from the photos
    /// [inputs.photos.NAME]).
    #[arg(long)]
    pub mask: Option<String>,
    #[command(flatten)]
    pub params: ParamFlags,
    /// Which pixel value marks shadow in the mask: white, black, or auto (the polarity whose
    /// shadow class touches the object and covers less of the image). Overrides the scene's
    /// `[inputs] mask_polarity`.
    #[arg(long = "mask-polarity", value_enum)]
    pub mask_polarity: Option<pipeline::PolarityChoice>,
    /// Exit with status 3 when the estimate raised any warning (the result is still written).
    #[arg(long)]
    pub strict: bool,
    /// Exit with status 3 when the final IoU is below X (the result is still written).
    #[arg(long = "min-iou", value_name = "X")]
    pub min_iou: Option<f64>,
    /// Print only warnings and errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Write the result file (docs/formats.md); "-" writes it to stdout (the summary then goes
    /// to stderr).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the trace of every stage.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Write an overlay PNG (TP red, FN green, FP blue) over the frame.
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Write the object and the light found as glTF (a KHR_lights_punctual directional light),
    /// as the app's "Light glTF" export does, for Blender or three.js.
    #[arg(long)]
    pub gltf: Option<PathBuf>,
}

/// Search parameters: the defaults, then the scene's [search], then `--preset` (a command-line
/// choice beats the file), then the other flags.
pub fn resolve_params(scene: &Scene, args: &EstimateArgs) -> Result<SearchParams> {
    Ok(args.params.request().layered(scene)?)
}

fn fmt_vec(v: glam::DVec3) -> String {
    format!("[{:.6}, {:.6}, {:.6}]", v.x, v.y, v.z)
}

/// The search flags given on the command line, for refusing those a run's method does not use.
pub fn run(args: EstimateArgs) -> Result<()> {
    let started = Instant::now();
    let cancel = super::cancel_flag();
    if args.scene.is_dir() {
        return Err(Error::input(
            &args.scene,
            "SCENE",
            "is a folder; `umbra estimate` takes one scene file (scene.toml) or a views file. For a set of \
             scenes use `umbra eval FOLDER`",
        )
        .into());
    }
    if let Some(x) = args.min_iou {
        if !(x.is_finite() && (0.0..=1.0).contains(&x)) {
            return Err(Error::input("command line", "--min-iou", format!("must lie in [0, 1], got {x}")).into());
        }
    }
    // Output paths are checked before any work, so a typo costs no search.
    let json_to_stdout = args.json.as_deref() == Some(std::path::Path::new("-"));
    if let Some(p) = args.json.as_ref().filter(|_| !json_to_stdout) {
        super::check_output_path(p, "--json", None)?;
    }
    if let Some(p) = &args.trace {
        super::check_output_path(p, "--trace", None)?;
    }
    if let Some(p) = &args.overlay {
        super::check_output_path(p, "--overlay", Some("png"))?;
    }
    if let Some(p) = &args.gltf {
        super::check_output_path(p, "--gltf", Some("gltf"))?;
    }
    let polarity = args.mask_polarity.unwrap_or_default();
    let prepare_options = pipeline::PrepareOptions { polarity };
    // The summary goes to stderr when stdout carries the result, and nowhere with --quiet.
    let say = |line: String| match (args.quiet, json_to_stdout) {
        (true, _) => {}
        (false, true) => eprintln!("{line}"),
        (false, false) => println!("{line}"),
    };
    // A views file (docs/methods.md, "Several views and several masks") names the reference view's scene and the others.
    let (scene_path, view_paths, views_origin) = if umbra::scene::views::is_views_file(&args.scene) {
        let v = umbra::scene::views::load(&args.scene)?;
        let rest: Vec<PathBuf> = v.scenes[1..].iter().cloned().chain(args.views.iter().cloned()).collect();
        (v.scenes[0].clone(), rest, v.path)
    } else {
        (args.scene.clone(), args.views.clone(), PathBuf::from("command line"))
    };
    let scene = umbra::pipeline::load_scene(&scene_path)?;
    let method = pipeline::EstimateRequest { method: args.method, ..Default::default() }.method(&scene)?;
    let scorer_choice = args.search.scorer;
    let params = resolve_params(&scene, &args)?;
    params.validate()?;
    if method == Method::Umbra {
        super::refuse_thesis_only(&args.params.thesis_only(), "--method thesis")?;
    }
    let joint = !view_paths.is_empty() || !args.ensemble.is_empty();
    if joint && method != Method::Umbra {
        return Err(Error::input(
            "command line",
            "--method",
            "several views (--view, a views file) and --ensemble need --method umbra",
        )
        .into());
    }
    let mut view_scenes = Vec::new();
    for path in &view_paths {
        view_scenes.push(umbra::pipeline::load_scene(path)?);
    }
    if !view_scenes.is_empty() {
        let all: Vec<Scene> = std::iter::once(scene.clone()).chain(view_scenes.iter().cloned()).collect();
        umbra::scene::views::check_consistent(&views_origin, &all)?;
    }
    let mut umbra_options = args.search.umbra.options()?;
    // The ensemble's masks of this view, then the other views (each with its own mask).
    let ensemble: Vec<String> = if args.ensemble.iter().any(|e| e == "all") {
        // Each distinct mask file once (a scene often names its mask again as `gt`).
        let mut seen: Vec<PathBuf> = Vec::new();
        let canonical = |p: &std::path::Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
        let mut names = Vec::new();
        // (The photo mask is no file of the scene: `--ensemble photo,…` names it.)
        for (name, path) in scene
            .inputs
            .mask
            .iter()
            .map(|p| ("mask".to_string(), p.clone()))
            .chain(scene.inputs.masks.iter().map(|(n, p)| (n.clone(), p.clone())))
        {
            let c = canonical(&path);
            if !seen.contains(&c) {
                seen.push(c);
                names.push(name);
            }
        }
        names
    } else {
        args.ensemble.clone()
    };
    let mut others = Vec::new();
    for name in ensemble.iter().skip(usize::from(args.mask.is_none() && !ensemble.is_empty())) {
        let choice = if name == "mask" { None } else { Some(name.as_str()) };
        others.push(pipeline::prepare_with(scene.clone(), choice, &prepare_options)?);
    }
    if !ensemble.is_empty() {
        umbra_options.combine = umbra::search::Combine::Median;
    }
    for view in view_scenes {
        others.push(pipeline::prepare_with(view, None, &prepare_options)?);
    }
    let first_mask = match (&args.mask, ensemble.first()) {
        (Some(m), _) => Some(m.clone()),
        (None, Some(name)) if name != "mask" => Some(name.clone()),
        _ => None,
    };
    let mut prepared = pipeline::prepare_with(scene, first_mask.as_deref(), &prepare_options)?;
    let total = prepared.a.len() as u64 * prepared.b.len() as u64 + params.refine_evaluations();
    let scorer_name = prepared.use_scorer(scorer_choice, total)?;

    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg:10} [{bar:30}] {human_pos}/{human_len} directions, {per_sec}, {eta} left",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message("candidates");
    let mut recorder = args.trace.as_ref().map(|_| {
        TraceRecorder::new(
            &prepared.scene.path.display().to_string(),
            &prepared.mask_path.display().to_string(),
            method.name(),
            params,
        )
    });
    let mut observe = |event: &SearchEvent| {
        match event {
            SearchEvent::Progress { done, total } => {
                bar.set_length(*total);
                bar.set_position(*done);
            }
            SearchEvent::Candidates { .. } => bar.set_message("refine"),
            _ => {}
        }
        if let Some(r) = recorder.as_mut() {
            r.observe(event);
        }
    };
    let estimate = if joint {
        let all: Vec<&pipeline::Prepared> = std::iter::once(&prepared).chain(others.iter()).collect();
        pipeline::run_joint(&all, &umbra_options, cancel, &mut observe)
    } else {
        let scorer = prepared.search_scorer();
        pipeline::run_with(&prepared, scorer, method, &params, &umbra_options, cancel, &mut observe)
    };
    bar.finish_and_clear();
    let estimate = estimate?;
    let mut result =
        pipeline::result_file(&prepared, method, &params, scorer_name, &estimate, started.elapsed().as_secs_f64());
    if joint {
        result.views = Some(
            std::iter::once(&prepared)
                .chain(others.iter())
                .map(|p| umbra::report::result::ViewRef {
                    scene: p.scene.path.display().to_string(),
                    mask: p.mask_path.display().to_string(),
                })
                .collect(),
        );
        result.combine = Some(if ensemble.is_empty() { "mean" } else { "median" });
    }

    // Outputs are built in memory first so a failure leaves nothing half written.
    let overlay_png = match &args.overlay {
        Some(_) => {
            let shadow = prepared.scorer.visible_shadow(estimate.result.light);
            Some(png_bytes(&overlay(&shadow, &prepared.mask, background(&prepared.scene, &prepared.mask)?))?)
        }
        None => None,
    };
    let gltf_text = match &args.gltf {
        Some(path) => Some(
            umbra::scene::object::gltf_document(&prepared.scene.mesh, Some(estimate.result.light))
                .map_err(|m| Error::input(path, "--gltf", m))?,
        ),
        None => None,
    };
    if let (Some(path), Some(bytes)) = (&args.overlay, &overlay_png) {
        write_atomic(path, bytes)?;
    }
    if let (Some(path), Some(text)) = (&args.gltf, &gltf_text) {
        write_atomic(path, text.as_bytes())?;
    }
    if let (Some(path), Some(mut r)) = (&args.trace, recorder) {
        r.trace.preprocess = Some(prepared.preprocess.clone());
        r.trace.result_light = Some(estimate.result.light.to_array());
        r.trace.seconds = Some(result.seconds.clone());
        write_atomic(path, &serde_json::to_vec(&r.trace)?)?;
    }
    // The result's total time includes writing the other files.
    result.seconds.total = started.elapsed().as_secs_f64();
    if joint {
        // Every view's and mask's input warnings, each once.
        for p in &others {
            for w in &p.warnings {
                if !result.warnings.contains(w) {
                    result.warnings.push(w.clone());
                }
            }
        }
    }
    if json_to_stdout {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else if let Some(path) = &args.json {
        write_atomic(path, &serde_json::to_vec_pretty(&result)?)?;
    }
    for line in summary(&prepared, &params, &estimate, &result) {
        say(line);
    }
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    if args.strict && !result.warnings.is_empty() {
        return Err(super::Flagged(format!(
            "{} warning(s) under --strict ({}); the result was written",
            result.warnings.len(),
            result.warnings.iter().map(|w| w.code).collect::<Vec<_>>().join(", ")
        ))
        .into());
    }
    if let Some(x) = args.min_iou {
        if result.iou < x {
            return Err(super::Flagged(format!(
                "the final IoU {:.5} is below --min-iou {x}; the result was written",
                result.iou
            ))
            .into());
        }
    }
    Ok(())
}

/// The summary, line by line.
fn summary(
    prepared: &pipeline::Prepared,
    params: &SearchParams,
    est: &umbra::search::Estimate,
    result: &ResultFile,
) -> Vec<String> {
    let mut out = Vec::new();
    let (az, el) = azimuth_elevation_deg(est.result.light);
    let (iaz, iel) = azimuth_elevation_deg(est.initial.light);
    out.push(format!("scene        {}", prepared.scene.path.display()));
    out.push(format!(
        "mask         {} ({}), {} × {}, {} shadow pixels after preprocessing (Otsu level {}, {} contours)",
        prepared.mask_name,
        prepared.mask_path.display(),
        prepared.mask.width,
        prepared.mask.height,
        prepared.mask.count(),
        prepared.preprocess.otsu_level,
        prepared.preprocess.contours
    ));
    if let Some(note) = &prepared.polarity_note {
        out.push(format!("polarity     {note}"));
    }
    let sel = &result.mask_preprocessing;
    if let Some(photo) = &sel.photo {
        out.push(format!("photos       {}", photo.describe()));
    }
    let list = |v: &[usize]| {
        let shown: Vec<String> = v.iter().take(8).map(|n| n.to_string()).collect();
        let more = if v.len() > 8 { format!(", … {} more", v.len() - 8) } else { String::new() };
        format!("{}{more}", shown.join(", "))
    };
    out.push(format!(
        "components   kept {} ({} px); dropped {}{}",
        sel.kept.len(),
        list(&sel.kept),
        sel.dropped.len(),
        if sel.dropped.is_empty() { String::new() } else { format!(" ({} px)", list(&sel.dropped)) }
    ));
    out.push(format!("rule         {}", sel.rule));
    out.push(format!("pose         {}", result.pose.describe()));
    if result.method == "thesis" {
        out.push(format!(
            "method       thesis (α {}°, r {}, s {}, m × n {} × {}, scorer {})",
            params.alpha_deg, params.r, params.s, params.m, params.n, result.params.scorer
        ));
    } else {
        out.push(format!("method       {} (scorer {})", result.method, result.params.scorer));
    }
    out.push(format!("points       A {}, B {} → {} candidates", prepared.a.len(), prepared.b.len(), est.candidates));
    out.push(format!(
        "initial      {}  azimuth {:.3}°  elevation {:.3}°  IoU {:.5}",
        fmt_vec(est.initial.light),
        iaz,
        iel,
        est.initial.counts.iou()
    ));
    out.push(format!("light        {}  azimuth {:.3}°  elevation {:.3}°", fmt_vec(est.result.light), az, el));
    let c = est.result.counts;
    out.push(format!("IoU          {:.5}  (TP {}, FP {}, FN {})", c.iou(), c.tp, c.fp, c.fn_));
    if let Some(u) = &est.uncertainty {
        let e = &u.ellipse;
        if let (Some(r50), Some(r90), Some(r95)) = (u.radius50_deg, u.radius90_deg, u.radius95_deg) {
            let declared = u.bound.as_ref().map_or(String::new(), |b| {
                let mut parts = Vec::new();
                if b.size_shift_deg > 0.0 {
                    parts.push(format!("size tolerance {:.3}°", b.size_shift_deg));
                }
                if b.pose_sigma_deg > 0.0 {
                    parts.push(format!("pose σ {:.3}°", b.pose_sigma_deg));
                }
                if parts.is_empty() {
                    String::new()
                } else {
                    format!("; includes {}", parts.join(", "))
                }
            });
            out.push(format!(
                "error bound  90 %: within {r90:.3}° of the light (50 %: {r50:.3}°, 95 %: {r95:.3}°; calibrated{declared})"
            ));
        }
        out.push(format!(
            "near-best    radius {:.4}°, ellipse ±{:.4}° azimuth × ±{:.4}° elevation (directions scoring within {:.5} of \
             the best {:.5}; not an error bar)",
            u.radius_deg, e.azimuth_half_deg, e.elevation_half_deg, u.tolerance, u.score
        ));
    }
    if let (Some(t), Some(angle), Some(initial_angle)) =
        (&prepared.scene.truth, result.angle_to_truth_deg, result.initial_angle_to_truth_deg)
    {
        out.push(format!(
            "truth        {} ({})  angle {:.4}° (initial {:.4}°)",
            fmt_vec(t.light),
            t.kind.as_str(),
            angle,
            initial_angle
        ));
    }
    let s = &result.seconds;
    out.push(format!(
        "evaluations  {} in {:.3} s ({:.0} directions/s)",
        result.evaluations,
        s.total,
        result.evaluations as f64 / s.total.max(1e-9)
    ));
    out.push(format!(
        "stages       preprocess {:.3} s, candidates {:.3} s, refine {:.3} s",
        s.preprocess, s.candidates, s.refine
    ));
    out
}

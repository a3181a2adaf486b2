//! `umbra egt SCENE [--mask photo[:NAME]] [--write [--force]] [--json PATH]`: an objective estimated ground truth
//! (the thesis's EGT, 5.1.1) from the scene's own photos: the shadow extracted from
//! `frame_with_object` against `frame` (`--mask photo`), umbra's method on it, and, with
//! `--write`, the light saved as `[truth] light`, `kind = "egt"` in the scene file, its comments
//! and everything else kept. A known truth (`kind = "gt"`) is replaced only with `--force`.
//!
//! With `--edge "FX,FY TX,TY SX,SY"` (repeatable) the light comes instead from vertical edges
//! and their shadows clicked in the frame (`umbra::annotate::edge`): no mask and no second photo,
//! only the camera's pose. `--click-sigma PX` sets the click precision the uncertainty assumes;
//! `--write` also saves the 90 % radius as `[truth] radius90_deg`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use glam::DVec2;

use umbra::annotate::edge::{self, EdgeClicks, EdgeError, EdgeLight};
use umbra::base::{angle_between, azimuth_elevation_deg, write_atomic};
use umbra::pipeline::{self, EstimateRequest, PrepareOptions, ScorerChoice};
use umbra::scene::{TruthKind, PHOTO_MASK};
use umbra::search::Method;
use umbra::Error;

#[derive(Debug, Args)]
pub struct EgtArgs {
    /// The scene file (scene.toml) with `[inputs] frame_with_object`, and `frame` where there is
    /// one (with --edge: any scene with a camera pose).
    pub scene: PathBuf,
    /// A vertical edge clicked in the frame: its foot on the plane, its top and the tip of its
    /// shadow, frame pixels in umbra's convention (pixel (i, j)'s centre at (i + 0.5, j + 0.5)).
    /// Repeat for more edges. The light then comes from the edges, not from the photos.
    #[arg(long = "edge", value_name = "FX,FY TX,TY SX,SY", value_parser = parse_edge)]
    pub edges: Vec<EdgeClicks>,
    /// With --edge: the click precision, pixels (standard deviation per coordinate; default 1).
    #[arg(long, value_name = "PX")]
    pub click_sigma: Option<f64>,
    /// Save the light as the scene's `[truth]` (kind "egt").
    #[arg(long)]
    pub write: bool,
    /// With --write: replace a known truth (kind "gt") too.
    #[arg(long)]
    pub force: bool,
    /// Also write the estimate's result file (with --edge: the light, its uncertainty and the
    /// edges).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The scorer: cpu, gpu or auto (default auto; not with --edge).
    #[arg(long, value_enum)]
    pub scorer: Option<ScorerChoice>,
    /// Which photos: "photo" ([inputs] frame_with_object, against frame when the scene has it)
    /// or "photo:NAME" (the variant [inputs.photos.NAME]). Not with --edge.
    #[arg(long, default_value = PHOTO_MASK)]
    pub mask: String,
}

pub fn run(args: EgtArgs) -> Result<()> {
    if let Some(p) = &args.json {
        super::check_output_path(p, "--json", None)?;
    }
    if !args.edges.is_empty() {
        return run_edges(&args);
    }
    if args.click_sigma.is_some() {
        return Err(
            Error::input("command line", "--click-sigma", "applies only with --edge (the clicks' precision)").into()
        );
    }
    if !umbra::scene::is_photo_mask(&args.mask) {
        return Err(Error::input(
            "command line",
            "--mask",
            format!("umbra egt estimates from photos: \"photo\" or \"photo:NAME\", not {:?}", args.mask),
        )
        .into());
    }
    let scene = pipeline::load_scene(&args.scene)?;
    refuse_to_replace_a_known_truth(&args, &scene)?;
    let mut prepared = pipeline::prepare_with(scene, Some(&args.mask), &PrepareOptions::default())?;
    let scorer = args.scorer.unwrap_or(ScorerChoice::Auto);
    let request = EstimateRequest { method: Some(Method::Umbra), scorer, ..Default::default() };
    let result = pipeline::estimate_result(&mut prepared, &request, super::cancel_flag())?;
    if let Some(p) = &args.json {
        write_atomic(p, &serde_json::to_vec_pretty(&result)?)?;
    }
    for w in &result.warnings {
        eprintln!("warning: {}: {}", w.code, w.message);
    }
    let light = glam::DVec3::from_array(result.light);
    let (az, el) = azimuth_elevation_deg(light);
    println!("scene        {}", args.scene.display());
    if let Some(photo) = &result.mask_preprocessing.photo {
        println!("photos       {}", photo.describe());
    }
    println!(
        "light        [{:.6}, {:.6}, {:.6}]  azimuth {az:.3}°  elevation {el:.3}°  IoU {:.5}",
        light.x, light.y, light.z, result.iou
    );
    if let Some(u) = &result.uncertainty {
        println!("near-best    region radius {:.3}°", u.radius_deg);
    }
    if let (Some(t), Some(a)) = (&result.truth, result.angle_to_truth_deg) {
        println!("truth        {} given: {a:.4}° from it", t.kind);
    }
    if args.write {
        umbra::pipeline::edit_scene_file(&args.scene, |text, path| {
            umbra::scene::edit::with_truth(text, path, light, TruthKind::Egt)
        })?;
        println!("wrote        [truth] light and kind = \"egt\" into {}", args.scene.display());
    }
    Ok(())
}

/// `--edge "FX,FY TX,TY SX,SY"`: six finite numbers, the three points separated by spaces and
/// each point's coordinates by a comma (any mix of commas and spaces is read the same way).
fn parse_edge(text: &str) -> Result<EdgeClicks, String> {
    let parts: Vec<&str> = text.split(|c: char| c == ',' || c.is_whitespace()).filter(|p| !p.is_empty()).collect();
    if parts.len() != 6 {
        return Err(format!(
            "expected three points \"FX,FY TX,TY SX,SY\" (the foot, the top, the shadow tip: 6 numbers), got {} \
             number{}",
            parts.len(),
            if parts.len() == 1 { "" } else { "s" }
        ));
    }
    let mut v = [0.0; 6];
    for (slot, part) in v.iter_mut().zip(&parts) {
        *slot = match part.parse::<f64>() {
            Ok(x) if x.is_finite() => x,
            _ => return Err(format!("{part:?} is not a finite number (pixel coordinates)")),
        };
    }
    Ok(EdgeClicks { foot: DVec2::new(v[0], v[1]), top: DVec2::new(v[2], v[3]), tip: DVec2::new(v[4], v[5]) })
}

/// An edge as the command line gave it, for error messages.
fn edge_text(e: &EdgeClicks) -> String {
    format!("{},{} {},{} {},{}", e.foot.x, e.foot.y, e.top.x, e.top.y, e.tip.x, e.tip.y)
}

/// What `--json` writes with --edge: the scene, then the light with its uncertainty and edges.
#[derive(serde::Serialize)]
struct EdgeFile<'a> {
    scene: &'a Path,
    method: &'static str,
    #[serde(flatten)]
    result: &'a EdgeLight,
    angle_to_truth_deg: Option<f64>,
}

fn run_edges(args: &EgtArgs) -> Result<()> {
    if args.scorer.is_some() {
        return Err(
            Error::input("command line", "--scorer", "does not apply with --edge: the edges score no shadow").into()
        );
    }
    if args.mask != PHOTO_MASK {
        return Err(
            Error::input("command line", "--mask", "does not apply with --edge: the edges need no photos").into()
        );
    }
    let sigma = args.click_sigma.unwrap_or(edge::DEFAULT_CLICK_SIGMA_PX);
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(Error::input(
            "command line",
            "--click-sigma",
            format!("must be a positive number of pixels, not {sigma}"),
        )
        .into());
    }
    // The scene needs no mask here: only the camera and its pose.
    let text = std::fs::read_to_string(&args.scene).map_err(|error| Error::Read { path: args.scene.clone(), error })?;
    let scene = umbra::pipeline::scene_from_toml_str(&text, &args.scene)?;
    refuse_to_replace_a_known_truth(&args, &scene)?;
    let found =
        edge::light_from_edges(&scene.camera, scene.distortion.as_ref(), &args.edges, sigma).map_err(|e| match e {
            EdgeError::Edge { edge, problem } => Error::input(
                "command line",
                format!("--edge #{} ({})", edge + 1, edge_text(&args.edges[edge])),
                problem.to_string(),
            ),
            EdgeError::ClickSigma(_) => Error::input("command line", "--click-sigma", e.to_string()),
            EdgeError::NoEdges => Error::input("command line", "--edge", e.to_string()),
        })?;
    let angle_to_truth_deg = scene.truth.map(|t| angle_between(t.light, found.light).to_degrees());
    if let Some(p) = &args.json {
        let file = EdgeFile { scene: &args.scene, method: "edges", result: &found, angle_to_truth_deg };
        write_atomic(p, &serde_json::to_vec_pretty(&file)?)?;
    }
    for w in &found.warnings {
        eprintln!("warning: {}: {}", w.code, w.message);
    }
    println!("scene        {}", args.scene.display());
    println!(
        "edges        {}, clicks ± {} px (standard deviation per coordinate){}",
        found.edges.len(),
        found.click_sigma_px,
        if scene.distortion.is_some() { ", undistorted" } else { "" }
    );
    for (i, e) in found.edges.iter().enumerate() {
        let (az, el) = azimuth_elevation_deg(e.light);
        println!(
            "edge {:<7} height {:.4}  azimuth {az:.3}°  elevation {el:.3}°  radius90 {:.3}°  residual {:.3}° ({:.2} σ)",
            i + 1,
            e.height,
            e.radius90_deg,
            e.residual_deg,
            e.residual_sigmas
        );
    }
    let l = found.light;
    println!(
        "light        [{:.6}, {:.6}, {:.6}]  azimuth {:.3}°  elevation {:.3}°",
        l.x, l.y, l.z, found.azimuth_deg, found.elevation_deg
    );
    let (s_az, s_el) = found.sigma_azimuth_elevation_deg();
    println!(
        "uncertainty  radius90 {:.3}° (the light within it with ≥ 90 %)  σ major {:.3}°  minor {:.3}°  σ azimuth \
         {s_az:.3}°  elevation {s_el:.3}°",
        found.radius90_deg, found.sigma_deg[0], found.sigma_deg[1]
    );
    if let (Some(t), Some(a)) = (&scene.truth, angle_to_truth_deg) {
        println!("truth        {} given: {a:.4}° from it", t.kind.as_str());
    }
    if args.write {
        let edited =
            umbra::scene::edit::with_truth_radius(&text, &args.scene, l, TruthKind::Egt, Some(found.radius90_deg))?;
        // Saved only once the edited text loads as a scene.
        umbra::pipeline::scene_from_toml_str(&edited, &args.scene)?;
        write_atomic(&args.scene, edited.as_bytes())?;
        println!(
            "wrote        [truth] light, kind = \"egt\" and radius90_deg = {:.3} into {}",
            found.radius90_deg,
            args.scene.display()
        );
    }
    Ok(())
}

/// `--write` over a known truth (`kind = "gt"`) needs `--force`.
fn refuse_to_replace_a_known_truth(args: &EgtArgs, scene: &umbra::scene::Scene) -> Result<()> {
    if args.write && !args.force && scene.truth.is_some_and(|t| t.kind == TruthKind::Gt) {
        return Err(Error::input(
            &args.scene,
            "truth.kind",
            "the scene's truth is known (kind = \"gt\"); --force replaces it with the estimated one",
        )
        .into());
    }
    Ok(())
}

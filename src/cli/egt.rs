//! `umbra egt SCENE [--write [--force]] [--json PATH]`: an objective estimated ground truth
//! (the thesis's EGT, 5.1.1) from the scene's own photos: the shadow extracted from
//! `frame_with_object` against `frame` (`--mask photo`), umbra's method on it, and, with
//! `--write`, the light saved as `[truth] light`, `kind = "egt"` in the scene file, its comments
//! and everything else kept. A known truth (`kind = "gt"`) is replaced only with `--force`.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use umbra::base::{azimuth_elevation_deg, write_atomic};
use umbra::pipeline::{self, EstimateRequest, PrepareOptions, ScorerChoice};
use umbra::scene::{TruthKind, PHOTO_MASK};
use umbra::search::Method;
use umbra::Error;

#[derive(Debug, Args)]
pub struct EgtArgs {
    /// The scene file (scene.toml) with `[inputs] frame` and `frame_with_object`.
    pub scene: PathBuf,
    /// Save the light as the scene's `[truth]` (kind "egt").
    #[arg(long)]
    pub write: bool,
    /// With --write: replace a known truth (kind "gt") too.
    #[arg(long)]
    pub force: bool,
    /// Also write the estimate's result file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The scorer: cpu, gpu or auto.
    #[arg(long, value_enum, default_value_t = ScorerChoice::Auto)]
    pub scorer: ScorerChoice,
}

pub fn run(args: EgtArgs) -> Result<()> {
    if let Some(p) = &args.json {
        super::check_output_path(p, "--json", None)?;
    }
    let scene = pipeline::load_scene(&args.scene)?;
    if args.write && !args.force && scene.truth.is_some_and(|t| t.kind == TruthKind::Gt) {
        return Err(Error::input(
            &args.scene,
            "truth.kind",
            "the scene's truth is known (kind = \"gt\"); --force replaces it with the estimated one",
        )
        .into());
    }
    let mut prepared = pipeline::prepare_with(scene, Some(PHOTO_MASK), &PrepareOptions::default())?;
    let request = EstimateRequest { method: Some(Method::Umbra), scorer: args.scorer, ..Default::default() };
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

//! `umbra pose SCENE`: the camera pose from the marker (thesis 4.1.1) — from `[marker] corners`
//! when the scene gives them, else detected in `inputs.frame` — printed, and written as JSON
//! with `--json` (R, t marker → camera, the reprojection error, the marker's family, id and
//! corners). When the scene file also gives R and t, the difference to them is reported.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use umbra::base::write_atomic;
use umbra::pipeline;
use umbra::pose::{self, PoseReport};
use umbra::scene::Scene;
use umbra::Error;

#[derive(Debug, Args)]
pub struct PoseArgs {
    /// The scene file (scene.toml).
    pub scene: PathBuf,
    /// Write the pose as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Loads a scene for the pose tools (a scene of a photo may have no shadow mask yet: the pose
/// needs none). Returns the scene and the text it was read from.
pub fn load_scene(path: &Path) -> Result<(Scene, String)> {
    let text = std::fs::read_to_string(path).map_err(|error| Error::Read { path: path.to_path_buf(), error })?;
    let scene = umbra::pipeline::scene_from_toml_str(&text, path)?;
    Ok((scene, text))
}

pub fn run(args: PoseArgs) -> Result<()> {
    if let Some(p) = &args.json {
        super::check_output_path(p, "--json", None)?;
    }
    let (scene, _) = load_scene(&args.scene)?;
    for warning in &scene.warnings {
        eprintln!("warning: {warning}");
    }
    let file = pipeline::pose_file(&scene)?;
    if let Some(path) = &args.json {
        write_atomic(path, &serde_json::to_vec_pretty(&file)?)?;
    }
    print_summary(&scene, &file.report, file.scene_pose.as_ref());
    Ok(())
}

fn print_summary(scene: &Scene, r: &PoseReport, difference: Option<&pipeline::SceneDifference>) {
    println!("scene        {}", scene.path.display());
    let marker = match (&r.family, r.id) {
        (Some(f), None) if r.pattern.is_some() => format!(
            "{f} pattern {} (confidence {:.2})",
            r.pattern.as_deref().unwrap_or("?"),
            r.pattern_confidence.unwrap_or(f64::NAN)
        ),
        (Some(f), Some(id)) => format!("{f} id {id}"),
        (Some(f), None) => f.clone(),
        (None, Some(id)) => format!("id {id}"),
        (None, None) => "marker".to_string(),
    };
    let source = match r.source {
        pose::PoseSource::Corners => "scene corners",
        pose::PoseSource::Detected => "detected",
    };
    let side = umbra::base::units::describe_length(scene.marker.size);
    println!("marker       {marker} ({source}, {}), side {side}", r.chosen_by);
    if r.markers_found.len() > 1 {
        let all: Vec<String> = r.markers_found.iter().map(|m| format!("{} id {}", m.family, m.id)).collect();
        println!("found        {}", all.join(", "));
    }
    let c = r.corners.map(|c| format!("[{:.3}, {:.3}]", c[0], c[1]));
    println!("corners      {}", c.join(" "));
    let row = |i: usize| format!("[{:.6}, {:.6}, {:.6}]", r.r[i][0], r.r[i][1], r.r[i][2]);
    println!("R            {} {} {}", row(0), row(1), row(2));
    println!("t            [{:.6}, {:.6}, {:.6}]", r.t[0], r.t[1], r.t[2]);
    let alt = r.alternative_error_px.map_or("none".to_string(), |e| format!("{e:.4} px"));
    println!("reprojection {:.4} px RMS (other solution of the planar ambiguity: {alt})", r.reprojection_error_px);
    if let (Some(rot), Some(t), Some(c)) = (r.rotation_sigma_deg, r.translation_sigma, r.corner_sigma_px) {
        let distance = r.translation().length().max(f64::MIN_POSITIVE);
        let depth = t[2] / distance * 100.0;
        println!(
            "uncertainty  rotation σ {rot:.4}°, t σ [{:.5}, {:.5}, {:.5}] ({depth:.3} % of the distance in depth), \
             corner σ [{:.3}, {:.3}, {:.3}, {:.3}] px",
            t[0], t[1], t[2], c[0], c[1], c[2], c[3]
        );
    }
    let intrinsics = match r.intrinsics {
        pose::IntrinsicsSource::File => "K in the scene file",
        pose::IntrinsicsSource::Fov => "fov_y_deg in the scene file",
        pose::IntrinsicsSource::Calibration => "the calibration file",
        pose::IntrinsicsSource::Exif => "the frame's EXIF focal length (a calibration is better)",
    };
    println!("intrinsics   from {intrinsics}");
    if let Some(d) = difference {
        println!(
            "scene pose   rotation differs by {:.4}°, translation by {:.3} %",
            d.rotation_error_deg, d.translation_error_percent
        );
    }
}

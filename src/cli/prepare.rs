//! `umbra prepare SCENE --out DIR`: the shadow estimator's inputs (thesis 4.1.1). Renders the
//! virtual object into the frame with the solved pose (composite.png), writes the object's
//! mask (object_mask.png) and, with `--crop256`, the 256 × 256 crop an estimator such as
//! ARShadowGAN expects (composite_256.png, object_mask_256.png), plus a scene.toml whose mask
//! is the estimator's output (shadow_mask.png in DIR) with the matching `mask_region`, its paths
//! relative to DIR and its pose solved as the original's is (a detected marker stays detected).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use umbra::base::write_atomic;
use umbra::render::estimator_inputs::{prepare_inputs, SHADOW_MASK_FILE};

#[derive(Debug, Args)]
pub struct PrepareArgs {
    /// The scene file (scene.toml) of the photo: camera intrinsics, marker, object, frame.
    pub scene: PathBuf,
    /// Folder to write into (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the 256 × 256 crop (composite and object mask) and point the scene's
    /// mask_region at it.
    #[arg(long)]
    pub crop256: bool,
}

fn png(img: image::DynamicImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)?;
    Ok(out.into_inner())
}

pub fn run(args: PrepareArgs) -> Result<()> {
    super::check_output_dir(&args.out, "--out")?;
    let (scene, text) = super::pose::load_scene(&args.scene)?;
    // Said before the rendering: an object out of the frame gives an estimator a cut shadow.
    for warning in scene.warnings.iter().cloned().chain(umbra::pipeline::object_outside_image(&scene)) {
        eprintln!("warning: {warning}");
    }
    let prepared = prepare_inputs(&scene, &text, args.crop256, &args.out)?;
    // Everything is encoded before anything is written.
    let mut files = vec![
        ("composite.png", png(prepared.composite.into())?),
        ("object_mask.png", png(prepared.object_mask.into())?),
    ];
    if let Some((composite, mask, _)) = prepared.crop.clone() {
        files.push(("composite_256.png", png(composite.into())?));
        files.push(("object_mask_256.png", png(mask.into())?));
    }
    files.push(("scene.toml", prepared.scene_toml.into_bytes()));
    for (name, bytes) in &files {
        write_atomic(&args.out.join(name), bytes)?;
    }
    println!("scene        {}", scene.path.display());
    if let Some(p) = &scene.pose {
        println!("pose         {:?} ({}), reprojection error {:.4} px", p.source, p.chosen_by, p.reprojection_error_px);
    }
    for (name, _) in &files {
        println!("wrote        {}", args.out.join(name).display());
    }
    if let Some((_, _, r)) = &prepared.crop {
        println!("mask_region  [{}, {}, {}, {}]", r[0], r[1], r[2], r[3]);
    }
    println!(
        "next         run the shadow estimator, save its mask as {}, then `umbra estimate {}`",
        args.out.join(SHADOW_MASK_FILE).display(),
        args.out.join("scene.toml").display()
    );
    Ok(())
}

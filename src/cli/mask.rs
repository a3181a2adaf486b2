//! `umbra mask SCENE --out PATH [--soft PATH] [--ratio PATH]`: the shadow mask extracted from
//! the scene's photos (`[inputs] frame_with_object`, against `frame` when the scene has one: the
//! pair route; alone otherwise: the single route), written in the frame's
//! pixels so other tools can use it: 8-bit, white where shadow; the soft mask as the fraction of
//! shadow (0–255); the ratio image (photo / reference, 0–2 as 0–255).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use umbra::base::write_atomic;
use umbra::report::overlay::png_bytes_gray;

#[derive(Debug, Args)]
pub struct MaskArgs {
    /// The scene file (scene.toml) with `[inputs] frame_with_object`, and `frame` where there is
    /// one (without it, the shadow is cut from frame_with_object alone: the single route).
    pub scene: PathBuf,
    /// Where to write the mask (PNG, white = shadow).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the soft mask (PNG, the fraction of shadow).
    #[arg(long)]
    pub soft: Option<PathBuf>,
    /// Also write the ratio image (PNG, photo / reference: 128 = unchanged, 0 = black).
    #[arg(long)]
    pub ratio: Option<PathBuf>,
    /// Which photos: "photo" ([inputs] frame_with_object, against frame when the scene has it)
    /// or "photo:NAME" (the variant [inputs.photos.NAME]).
    #[arg(long, default_value = umbra::scene::PHOTO_MASK)]
    pub mask: String,
}

pub fn run(args: MaskArgs) -> Result<()> {
    for (path, flag) in [(Some(&args.out), "--out"), (args.soft.as_ref(), "--soft"), (args.ratio.as_ref(), "--ratio")] {
        if let Some(p) = path {
            super::check_output_path(p, flag, Some("png"))?;
        }
    }
    let scene = umbra::pipeline::load_scene(&args.scene)?;
    let started = std::time::Instant::now();
    if !umbra::scene::is_photo_mask(&args.mask) {
        return Err(umbra::Error::input(
            "command line",
            "--mask",
            format!("umbra mask extracts masks from photos: \"photo\" or \"photo:NAME\", not {:?}", args.mask),
        )
        .into());
    }
    let input = umbra::pipeline::photo_input(&scene, &args.mask)?;
    let photo = umbra::pipeline::photo_mask_from(&scene, &input)?;
    let seconds = started.elapsed().as_secs_f64();
    write_atomic(&args.out, &png_bytes_gray(&photo.binary)?)?;
    if let Some(p) = &args.soft {
        write_atomic(p, &png_bytes_gray(&photo.soft)?)?;
    }
    if let Some(p) = &args.ratio {
        let (w, h) = photo.binary.dimensions();
        let img = image::GrayImage::from_fn(w, h, |x, y| {
            let r = photo.ratio[(y * w + x) as usize];
            image::Luma([(r * 128.0).round().clamp(0.0, 255.0) as u8])
        });
        write_atomic(p, &png_bytes_gray(&img)?)?;
    }
    let r = &photo.report;
    println!("scene        {}", scene.path.display());
    let against = input.reference.as_ref().map_or(String::new(), |p| format!(" against {}", p.display()));
    println!("route        {} ({}{against}), {:.3} s", r.route, input.photo.display(), seconds);
    if let Some(l) = r.contrast_light {
        let (az, el) = umbra::base::azimuth_elevation_deg(glam::DVec3::from_array(l));
        println!("contrast     the shadow's outline is darkest inside for azimuth {az:.3}°, elevation {el:.3}°");
    } else {
        println!("gain         R {:.4}  G {:.4}  B {:.4}", r.gain[0], r.gain[1], r.gain[2]);
        println!("shift        {:+.3}, {:+.3} px", r.shift[0], r.shift[1]);
    }
    println!("umbra ratio  {:.3} (threshold {:.3})", r.umbra_ratio, r.threshold);
    let why = if r.route == "single" { "not measurable" } else { "too dark to measure" };
    println!("shadow       {} px ({} px {why} took their neighbours')", r.shadow_px, r.unmeasured_px);
    println!("wrote        {}", args.out.display());
    Ok(())
}

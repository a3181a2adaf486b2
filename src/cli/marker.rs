//! `umbra marker FAMILY:ID --size 10cm --out tag.svg|tag.png [--dpi N]`: a printable marker at
//! its exact size, with its quiet zone and a scale bar (`report::marker_sheet`).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use umbra::base::write_atomic;
use umbra::pose::tags::TagLayout;
use umbra::report::marker_sheet::{parse_length_mm, MarkerSheet};
use umbra::Error;

#[derive(Debug, Args)]
pub struct MarkerArgs {
    /// The tag: FAMILY:ID, e.g. tag36h11:0 (AprilTag's official layout).
    pub tag: String,
    /// Side of the black square as printed, with its unit: 10cm, 80mm, 4in. The scene's
    /// `[marker] size` is this length (in metres, as umbra's scenes use).
    #[arg(long)]
    pub size: String,
    /// Where to write it: a .svg (vector, millimetres) or a .png (at --dpi).
    #[arg(long)]
    pub out: PathBuf,
    /// Resolution of a PNG, dots per inch (written into the file).
    #[arg(long, default_value_t = 300.0)]
    pub dpi: f64,
}

pub fn run(args: MarkerArgs) -> Result<()> {
    let bad = |field: &str, message: String| Error::input("command line", field, message);
    let ext = args.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let svg = match ext.as_deref() {
        Some("svg") => true,
        Some("png") => false,
        _ => return Err(Error::input(&args.out, "--out", "must end in .svg or .png").into()),
    };
    super::check_output_path(&args.out, "--out", None)?;
    let (family, id) = args
        .tag
        .split_once(':')
        .ok_or_else(|| bad("FAMILY:ID", format!("{:?}: write the tag as FAMILY:ID, e.g. tag36h11:0", args.tag)))?;
    let id: u32 = id.trim().parse().map_err(|_| bad("FAMILY:ID", format!("{id:?} is not a tag id")))?;
    let tag = TagLayout::new(family.trim(), id).map_err(|m| bad("FAMILY:ID", m))?;
    let side_mm = parse_length_mm(&args.size).map_err(|m| bad("--size", m))?;
    if !(args.dpi.is_finite() && (72.0..=2400.0).contains(&args.dpi)) {
        return Err(bad("--dpi", format!("must lie between 72 and 2400, not {}", args.dpi)).into());
    }
    let sheet = MarkerSheet { tag, side_mm };
    let bytes = if svg { sheet.svg().into_bytes() } else { sheet.png(args.dpi).map_err(|m| bad("--dpi", m))? };
    write_atomic(&args.out, &bytes)?;
    let (w, h) = sheet.extent_mm();
    println!("wrote {} ({w:.1} × {h:.1} mm)", args.out.display());
    for line in sheet.caption() {
        println!("  {line}");
    }
    Ok(())
}

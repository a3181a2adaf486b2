//! `umbra new SCENE --frame PHOTO [--frame-with-object PHOTO] [--marker tag36h11:8] [--size 5.3cm]
//! [--object box:5cm] [--calibration FILE | --fov DEG]`: a short, commented scene for a photo of
//! your own. The markers in the photo are detected and listed, the pose is solved on the draft
//! (as `umbra pose` would), and only a scene that loads is written.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use umbra::base::write_atomic;
use umbra::pipeline::new_scene::{draft_new_scene, MarkerChoice, NewIntrinsics, NewObjectSpec, NewSceneRequest};
use umbra::Error;

#[derive(Debug, Args)]
pub struct NewArgs {
    /// The scene file to write (.toml); its folder is where its relative paths start.
    pub scene: PathBuf,
    /// The photo with the marker (without the object when --frame-with-object is given).
    #[arg(long)]
    pub frame: PathBuf,
    /// The same view with the real object on the marker: the shadow is then taken from the photos.
    #[arg(long)]
    pub frame_with_object: Option<PathBuf>,
    /// A shadow mask of the view you already have (white = shadow), written as `[inputs] mask`.
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// The marker the object stands on: FAMILY:ID (tag36h11:8), FAMILY (its largest tag in view) or
    /// artoolkit:hiro|kanji|FILE.patt. Without it: the largest tag of tag36h11, tag36h10, tag25h9.
    #[arg(long)]
    pub marker: Option<String>,
    /// Side of the marker's black square as printed, with its unit (5.3cm, 53mm, 2in). Without it the
    /// markers found are listed and nothing is written.
    #[arg(long)]
    pub size: Option<String>,
    /// The object on the marker, lengths with their units: box:5cm (a cube), box:4cm,6cm,12cm,
    /// cylinder:RADIUS,HEIGHT, sphere:RADIUS, or a .glb/.gltf file. Without it: a cube of the marker's side.
    #[arg(long)]
    pub object: Option<String>,
    /// The camera's OpenCV calibration file (YAML or JSON; its K is read with OpenCV's pixel
    /// convention turned into umbra's). Without it and --fov: the photo's EXIF focal length.
    #[arg(long, conflicts_with = "fov")]
    pub calibration: Option<PathBuf>,
    /// The camera's vertical field of view, degrees (the principal point at the centre).
    #[arg(long)]
    pub fov: Option<f64>,
    /// Replace SCENE if it exists.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: NewArgs) -> Result<()> {
    let bad = |flag: &str, message: String| Error::input("command line", flag, message);
    super::check_output_path(&args.scene, "SCENE", Some("toml"))?;
    if args.scene.exists() && !args.force {
        return Err(Error::input(&args.scene, "SCENE", "exists already: pass --force to replace it").into());
    }
    let marker = args.marker.as_deref().map(MarkerChoice::parse).transpose().map_err(|m| bad("--marker", m))?;
    let object = args.object.as_deref().map(NewObjectSpec::parse).transpose().map_err(|m| bad("--object", m))?;
    let intrinsics = match (&args.calibration, args.fov) {
        (Some(c), _) => NewIntrinsics::Calibration(c.clone()),
        (None, Some(f)) => NewIntrinsics::FovDeg(f),
        (None, None) => NewIntrinsics::Exif,
    };
    let request = NewSceneRequest {
        scene_path: args.scene.clone(),
        frame: args.frame.clone(),
        frame_with_object: args.frame_with_object.clone(),
        mask: args.mask.clone(),
        marker,
        size: args.size.clone(),
        object,
        intrinsics,
    };
    let draft = draft_new_scene(&request)?;
    write_atomic(&args.scene, draft.text.as_bytes())?;
    for warning in &draft.warnings {
        eprintln!("warning: {warning}");
    }
    let scene = &draft.scene;
    println!("wrote        {}", args.scene.display());
    if let Some(p) = &scene.pose {
        let marker = match (&p.family, p.id, &p.pattern) {
            (Some(f), _, Some(pattern)) => format!("{f} pattern {pattern}"),
            (Some(f), Some(id), None) => format!("{f} id {id}"),
            _ => "the marker".to_string(),
        };
        println!(
            "marker       {marker} ({}), side {}",
            p.chosen_by,
            umbra::base::units::describe_length(scene.marker.size)
        );
        if p.markers_found.len() > 1 {
            let all: Vec<String> = p.markers_found.iter().map(|m| format!("{} id {}", m.family, m.id)).collect();
            println!("found        {}", all.join(", "));
        }
        let t = p.translation();
        println!(
            "pose         reprojection {:.3} px RMS, camera {} from the marker",
            p.reprojection_error_px,
            umbra::base::units::describe_length(t.length())
        );
    }
    let shadow = if scene.inputs.frame_with_object.is_some() || scene.inputs.mask.is_some() {
        format!("umbra estimate {}", args.scene.display())
    } else {
        format!("umbra estimate {} --mask YOUR_MASK.png", args.scene.display())
    };
    println!("next         {shadow}");
    Ok(())
}

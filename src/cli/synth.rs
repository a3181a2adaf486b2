//! `umbra synth OUT`: writes a synthetic scene set (see `umbra::synth`): one folder per scene
//! with its scene.toml, frames, ground-truth and estimated masks, and set.json. A progress bar
//! on stderr; Ctrl-C stops after the scene in progress (exit status 130), leaving the finished
//! scenes and a set.json that lists them.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use umbra::synth::errors::ErrorKind;
use umbra::synth::photos::PhotoKind;
use umbra::synth::{generate_set, GroundChoice, ObjectKind, SynthOptions};
use umbra::Error;

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Folder to write the set into (created; must be empty unless --overwrite).
    pub out: PathBuf,
    /// Number of scenes.
    #[arg(long, default_value_t = 32)]
    pub count: usize,
    /// Seed: the same seed and options give byte-identical files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480")]
    pub size: String,
    /// The thesis's setting: masks of 256 × 256 at reduced scale, over the largest square of the
    /// frame moved toward object and shadow (written as mask_region), instead of full-frame masks.
    #[arg(long)]
    pub crop256: bool,
    /// Severities of the error models, comma-separated, each in [0, 1].
    #[arg(long, default_value = "0.5,1")]
    pub severity: String,
    /// Error model families, comma-separated: rotated, scaled, soft, blobs, holes, missing,
    /// and the opt-in network (all faults at once, as a shadow network's mask) and dilated
    /// (the outline moved out and in by whole pixels), or "none".
    #[arg(long, default_value = "rotated,scaled,soft,blobs,holes,missing")]
    pub models: String,
    /// Objects, used in turn, comma-separated: cube, box, cylinder, sphere, gltf.
    #[arg(long, default_value = "cube,box,cylinder,sphere,gltf")]
    pub objects: String,
    /// Ground: solid, textured, or both (solid and textured scenes alternate).
    #[arg(long, default_value = "both")]
    pub ground: String,
    /// Photo variants of every scene, comma-separated (or "all"): exposure, white-balance, noise,
    /// jpeg, shift, distractor, sun, photo-like, single; each declared as [inputs.photos.NAME]
    /// (--mask photo:NAME) with its drawn parameters in set.json; "none" adds none.
    #[arg(long, default_value = "none")]
    pub photos: String,
    /// Replace the scenes and set.json of a folder that already holds a set.
    #[arg(long)]
    pub overwrite: bool,
    /// A stream's frames instead of a set: --count frames of a camera path round a tag36h11
    /// marker with a box beside it, with scene.toml, frames/, truth.jsonl (umbra live's input).
    #[arg(long)]
    pub sequence: bool,
    /// The sequence's camera path: orbit, walk-in or static.
    #[arg(long, default_value = "orbit")]
    pub camera_path: String,
    /// The sequence's light path: steady, drift (0.05° a frame) or sudden (one jump halfway).
    #[arg(long, default_value = "steady")]
    pub light_path: String,
    /// The sequence without the hand's tremor.
    #[arg(long)]
    pub no_shake: bool,
    /// The sequence with motion blur.
    #[arg(long)]
    pub blur: bool,
    /// The sequence's frames as JPEG of this quality instead of PNG.
    #[arg(long)]
    pub jpeg: Option<u8>,
    /// Also encode the sequence as video.mp4 (H.264; needs ffmpeg).
    #[arg(long)]
    pub video: bool,
    /// The sequence's frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
}

/// `--sequence`: the frames of a stream (umbra::synth::sequence).
fn run_sequence(args: &SynthArgs) -> Result<()> {
    use umbra::synth::sequence::{write_sequence, CameraPath, LightPath, SequenceOptions};
    let bad = |flag: &str, message: String| Error::input("command line", flag, message);
    let (width, height) = parse_size(&args.size)?;
    let camera = CameraPath::parse(&args.camera_path).ok_or_else(|| {
        bad("--camera-path", format!("unknown {:?} (known: orbit, walk-in, static)", args.camera_path))
    })?;
    let light = LightPath::parse(&args.light_path)
        .ok_or_else(|| bad("--light-path", format!("unknown {:?} (known: steady, drift, sudden)", args.light_path)))?;
    if args.jpeg.is_some_and(|q| !(1..=100).contains(&q)) {
        return Err(bad("--jpeg", "a JPEG quality is 1 to 100".into()).into());
    }
    if args.out.join("truth.jsonl").exists() && !args.overwrite {
        return Err(
            Error::input(&args.out, "OUT", "already holds a sequence (truth.jsonl); --overwrite replaces it").into()
        );
    }
    let options = SequenceOptions {
        frames: args.count,
        width,
        height,
        fps: args.fps,
        camera,
        light,
        shake: !args.no_shake,
        blur: args.blur,
        jpeg_quality: args.jpeg,
        video: args.video,
        seed: args.seed,
    };
    let started = Instant::now();
    let bar = ProgressBar::new(options.frames as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} frames, {per_sec}, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let outcome =
        write_sequence(&args.out, &options, super::cancel_flag(), &mut |done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    let written = outcome?;
    println!(
        "wrote {} frames{} to {} (seed {}) in {:.2} s; follow them with: umbra live {} --source {} --no-window",
        written.frames.len(),
        if written.video.is_some() { " and video.mp4" } else { "" },
        args.out.display(),
        args.seed,
        started.elapsed().as_secs_f64(),
        written.scene.display(),
        args.out.join("frames").display()
    );
    Ok(())
}

fn parse_size(size: &str) -> Result<(u32, u32), Error> {
    size.split_once(['x', 'X', '×'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .ok_or_else(|| {
            Error::input("command line", "--size", format!("expected WIDTHxHEIGHT, like 640x480, not {size:?}"))
        })
}

fn list<T>(text: &str, flag: &str, known: &str, parse: impl Fn(&str) -> Option<T>) -> Result<Vec<T>, Error> {
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty() && *s != "none")
        .map(|s| parse(s).ok_or_else(|| Error::input("command line", flag, format!("unknown {s:?} (known: {known})"))))
        .collect()
}

/// The options the flags describe.
pub fn options(args: &SynthArgs) -> Result<SynthOptions, Error> {
    let bad = |flag: &str, message: String| Error::input("command line", flag, message);
    let (w, h) = parse_size(&args.size)?;
    let severities = list(&args.severity, "--severity", "numbers in [0, 1]", |s| s.parse::<f64>().ok())?;
    let models = list(
        &args.models,
        "--models",
        "rotated, scaled, soft, blobs, holes, missing, network, dilated, none",
        ErrorKind::parse,
    )?;
    let objects = list(&args.objects, "--objects", "cube, box, cylinder, sphere, gltf", ObjectKind::parse)?;
    let photo_names: Vec<&str> = PhotoKind::ALL.iter().map(|k| k.name()).collect();
    let mut photos: Vec<PhotoKind> = Vec::new();
    let known = format!("{}, all, none", photo_names.join(", "));
    for kind in list(&args.photos, "--photos", &known, |s| {
        if s == "all" {
            Some(PhotoKind::ALL.to_vec())
        } else {
            PhotoKind::parse(s).map(|k| vec![k])
        }
    })?
    .into_iter()
    .flatten()
    {
        if !photos.contains(&kind) {
            photos.push(kind);
        }
    }
    let ground = match args.ground.as_str() {
        "solid" => GroundChoice::Solid,
        "textured" => GroundChoice::Textured,
        "both" => GroundChoice::Both,
        other => return Err(bad("--ground", format!("unknown {other:?} (known: solid, textured, both)"))),
    };
    let options = SynthOptions {
        count: args.count,
        seed: args.seed,
        width: w,
        height: h,
        crop256: args.crop256,
        severities,
        models,
        objects,
        ground,
        photos,
    };
    options.validate()?;
    Ok(options)
}

pub fn run(args: SynthArgs) -> Result<()> {
    super::check_output_dir(&args.out, "OUT")?;
    if args.sequence {
        return run_sequence(&args);
    }
    let started = Instant::now();
    let cancel = super::cancel_flag();
    let options = options(&args)?;
    let bar = ProgressBar::new(options.count as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:10} [{bar:30}] {pos}/{len} scenes, {per_sec}, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let outcome = generate_set(&args.out, &options, args.overwrite, cancel, &mut |record| {
        bar.set_message(record.name.clone());
        bar.inc(1);
    });
    bar.finish_and_clear();
    let set = match outcome {
        Ok(set) => set,
        Err(Error::Cancelled) => {
            eprintln!("umbra: cancelled; the finished scenes and set.json are in {}", args.out.display());
            return Err(Error::Cancelled.into());
        }
        Err(e) => return Err(e.into()),
    };
    let masks = set.scenes.first().map_or(0, |s| s.masks.len());
    let photos = match set.options.photos.len() {
        0 => String::new(),
        n => format!(", {n} photo variants"),
    };
    println!(
        "wrote {} scenes ({} masks{photos} each) to {} (seed {}) in {:.2} s",
        set.scenes.len(),
        masks,
        args.out.display(),
        set.seed,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

//! The command line: a thin client of the library. Each subcommand is one file.

pub mod ablate;
pub mod app;
pub mod bench;
pub mod calibrate;
pub mod demo;
pub mod egt;
pub mod estimate;
pub mod eval;
pub mod live;
pub mod marker;
pub mod mask;
pub mod merge;
pub mod new;
pub mod pose;
pub mod prepare;
pub mod search_flags;
pub mod synth;
pub mod tradeoff;

use clap::{Parser, Subcommand};

/// `umbra --version`: the version and the cargo features built in.
#[cfg(feature = "app")]
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (features: app, cli)");
#[cfg(not(feature = "app"))]
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (features: cli)");

#[derive(Debug, Parser)]
#[command(
    name = "umbra",
    version = VERSION,
    about = "Recover the main directional light of a scene from a marker, a known object and a shadow mask"
)]
pub struct Cli {
    /// Without a command, the app opens on the bundled demo scene.
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open the desktop app on a scene (the bundled demo without one).
    App(app::AppArgs),
    /// Estimate the light of one scene and report it.
    Estimate(estimate::EstimateArgs),
    /// Measure the scorers' speed beside the thesis's Table 6.
    Bench(bench::BenchArgs),
    /// Write a synthetic scene set: scenes with frames, ground-truth and estimated masks.
    Synth(synth::SynthArgs),
    /// Evaluate a scene set: initial and final IoU and angle per scene, summary beside thesis Tables 4/5.
    Eval(eval::EvalArgs),
    /// Ablate a scene set over α, r, s (thesis Table 2, appendix A) and resolution (Table 3).
    Ablate(ablate::AblateArgs),
    /// Sweep m × n, α, r, s: time against accuracy, the Pareto front, the presets.
    Tradeoff(tradeoff::TradeoffArgs),
    /// Refit the calibrated bound (uncertainty.radius90_deg …) on scene sets and check it on others.
    Calibrate(calibrate::CalibrateArgs),
    /// Combine the outputs of `--shard K/N` runs of eval, ablate or tradeoff.
    Merge(merge::MergeArgs),
    /// Write a short, commented scene for a photo of your own: the marker detected, the pose checked.
    New(new::NewArgs),
    /// Solve the camera pose from the marker (detected in the frame, or clicked corners).
    Pose(pose::PoseArgs),
    /// Write a printable marker (SVG or PNG) at its exact size, with its quiet zone and a scale bar.
    Marker(marker::MarkerArgs),
    /// Extract the shadow mask from the scene's photos (frame_with_object, against frame when the scene has one).
    Mask(mask::MaskArgs),
    /// Estimate the light from the scene's photos (an objective EGT) and optionally save it as its truth.
    Egt(egt::EgtArgs),
    /// Render the shadow estimator's inputs (composite, object mask, 256 × 256 crop) and a scene for its output.
    Prepare(prepare::PrepareArgs),
    /// Follow the light of a camera, a video or an image sequence, frame by frame (JSON lines).
    Live(live::LiveArgs),
    /// Write the bundled demo scene (frame, mask, truth) into a folder.
    #[command(hide = true)]
    MakeDemo(demo::MakeDemoArgs),
}

/// Ctrl-C sets this; long work checks it between batches.
pub fn cancel_flag() -> &'static std::sync::atomic::AtomicBool {
    static CANCEL: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let _ = ctrlc::set_handler(|| CANCEL.store(true, std::sync::atomic::Ordering::Relaxed));
    });
    &CANCEL
}

/// Refuses thesis-only flags in a run of umbra's method alone; `hint` says where they do apply.
pub fn refuse_thesis_only(flags: &[String], hint: &str) -> Result<(), umbra::Error> {
    match flags.first() {
        None => Ok(()),
        Some(first) => Err(umbra::Error::input(
            "command line",
            first.as_str(),
            format!(
                "{} only applies to the thesis's method ({hint}); umbra's method has no cap grid",
                flags.join(", ")
            ),
        )),
    }
}

/// A finished run that `--strict` or `--min-iou` flags: exit status 3, the result written.
#[derive(Debug)]
pub struct Flagged(pub String);

impl std::fmt::Display for Flagged {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Flagged {}

/// Checks an output folder (`--out DIR`) before any work: not a file, and the folder or the
/// nearest existing one above it writable (it is created as needed).
pub fn check_output_dir(dir: &std::path::Path, flag: &str) -> Result<(), umbra::Error> {
    if dir.as_os_str().is_empty() {
        return Err(umbra::Error::input("command line", flag, "the path is empty"));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(umbra::Error::input(dir, flag, "is a file, not a folder"));
    }
    check_writable_folder(Some(dir), dir, flag)
}

/// The nearest existing folder at or above `start` must be a folder and accept a new file: a
/// file created there and removed at once is the only test that sees every reason it may not
/// (permissions, a read-only mount, /proc), where reading the permission bits does not.
fn check_writable_folder(
    start: Option<&std::path::Path>,
    path: &std::path::Path,
    flag: &str,
) -> Result<(), umbra::Error> {
    let err = |m: String| umbra::Error::input(path, flag, m);
    let mut folder = start;
    while let Some(p) = folder {
        let p = if p.as_os_str().is_empty() { std::path::Path::new(".") } else { p };
        if p.exists() {
            if !p.is_dir() {
                return Err(err(format!("{} is a file, not a folder", p.display())));
            }
            let probe = p.join(format!(".umbra-write-test-{}", std::process::id()));
            return match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
                Ok(_) => {
                    let _ = std::fs::remove_file(&probe);
                    Ok(())
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
                Err(e) => Err(err(format!("cannot write into {}: {e}", p.display()))),
            };
        }
        folder = p.parent();
    }
    Ok(())
}

/// Checks an output path before any work: not a folder, no regular file on the way to it, and
/// the extension `ext` where one is required. Missing folders are fine (they are created).
pub fn check_output_path(path: &std::path::Path, flag: &str, ext: Option<&str>) -> Result<(), umbra::Error> {
    let err = |m: String| umbra::Error::input(path, flag, m);
    if path.as_os_str().is_empty() {
        return Err(umbra::Error::input("command line", flag, "the path is empty"));
    }
    if path.is_dir() {
        return Err(err("is a folder; give a file name".into()));
    }
    if path.exists() && std::fs::OpenOptions::new().append(true).open(path).is_err() {
        return Err(err("exists and cannot be written (read-only?)".into()));
    }
    check_writable_folder(path.parent(), path, flag)?;
    if let Some(ext) = ext {
        let ok = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case(ext));
        if !ok {
            return Err(err(format!("must end in .{ext}")));
        }
    }
    Ok(())
}

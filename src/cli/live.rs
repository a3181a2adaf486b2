//! `umbra live SCENE --source SRC`: the light of every frame of a camera, a video or an image
//! sequence (`umbra::live`), one JSON line per frame (`--json-lines`), a status line on stderr.
//! Ctrl-C, the source ending early (a truncated video, a camera unplugged) or `--max-frames`
//! stop it; the lines of the frames done are kept in every case.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;

use umbra::live::record::{RecordTarget, Recorder};
use umbra::live::{run_stream, FrameLine, LiveEstimator, LiveOptions, SourceSpec};
use umbra::scene::ParsedScene;
use umbra::Error;

#[derive(Debug, Args)]
pub struct LiveArgs {
    /// The scene file: camera (K, image size), marker and object; its frame and mask are not
    /// needed (R and t, when given, hold for every frame: a fixed camera).
    pub scene: PathBuf,
    /// camera:N (/dev/videoN), a video file (mp4, mkv, webm, avi, …; needs ffmpeg), a folder of
    /// images or a pattern like "frames/*.png".
    #[arg(long)]
    pub source: String,
    /// Write one JSON object per frame and line (docs/formats.md); "-" for standard output.
    #[arg(long)]
    pub json_lines: Option<PathBuf>,
    /// Write the composite (the object drawn with the filtered light and its shadow) of every
    /// frame processed: a video for a name ending in .mp4, .mkv, .mov, .avi or .webm (needs
    /// ffmpeg; at --fps frames a second), else a folder of NNNNNN.png.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// No window: the stream is processed headless. Without it, a build with the app shows the
    /// stream in the app's live view.
    #[arg(long)]
    pub no_window: bool,
    /// Keep up with the source's clock, dropping frames that arrive while one is processed
    /// (counted); without it every frame is processed.
    #[arg(long)]
    pub realtime: bool,
    /// Stop after this many frames.
    #[arg(long)]
    pub max_frames: Option<u64>,
    /// A shadow mask per frame instead of the frame's own shadow: DIR/STEM.png for the image
    /// STEM.*, DIR/NNNNNN.png (frame index) for a video or a camera.
    #[arg(long)]
    pub masks: Option<PathBuf>,
    /// Frame rate of an image sequence, for its timestamps.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
}

pub fn run(args: LiveArgs) -> Result<()> {
    let to_stdout = args.json_lines.as_deref().is_some_and(|p| p.as_os_str() == "-");
    if let (Some(p), false) = (&args.json_lines, to_stdout) {
        super::check_output_path(p, "--json-lines", None)?;
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        return Err(Error::input("command line", "--fps", format!("{} is not a frame rate", args.fps)).into());
    }
    if args.max_frames == Some(0) {
        return Err(Error::input("command line", "--max-frames", "0 frames: nothing to do").into());
    }
    if let Some(p) = &args.record {
        if let RecordTarget::Video(_) = RecordTarget::of(p) {
            super::check_output_path(p, "--record", None)?;
        }
    }
    let scene = ParsedScene::load(&args.scene)?;
    if !args.no_window {
        // The window plays the stream itself; --json-lines and --record are headless outputs.
        #[cfg(feature = "app")]
        if super::app::has_display() && args.json_lines.is_none() && args.record.is_none() {
            return super::app::run_live(args.scene.clone(), args.source.clone());
        }
        eprintln!("umbra live: running headless (no display, no app in this build, or --json-lines/--record given)");
    }
    for warning in &scene.warnings {
        eprintln!("warning: {warning}");
    }
    let spec = SourceSpec::parse(&args.source)?;
    let options = LiveOptions {
        masks: args.masks.clone(),
        realtime: args.realtime,
        max_frames: args.max_frames,
        fps: args.fps,
        ..LiveOptions::default()
    };
    let (width, height) = (scene.width, scene.height);
    let mut estimator = LiveEstimator::new(scene, &options)?;
    let mut recorder = match &args.record {
        Some(p) => Some(Recorder::start(RecordTarget::of(p), width, height, args.fps)?),
        None => None,
    };
    let mut out = LinesOut::open(args.json_lines.as_deref(), to_stdout)?;
    let cancel = super::cancel_flag();
    eprintln!("umbra live: {} — Ctrl-C stops and keeps what was done", spec.describe());

    let mut status = Status::default();
    let mut write_error = None;
    let outcome = run_stream(&mut estimator, &spec, &options, cancel, &mut |line, frame, estimator| {
        if write_error.is_none() {
            let recorded = match &mut recorder {
                Some(r) => r.write_frame(line, &estimator.composite(frame)),
                None => Ok(()),
            };
            if let Err(e) = out.write(line).and(recorded) {
                write_error = Some(e);
                cancel.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        }
        status.update(line);
    });
    status.finish();
    // The lines and the recording so far are kept whatever ended the stream.
    let kept = out.finish();
    let recorded = recorder.map(Recorder::finish).transpose();
    if let Some(e) = write_error {
        return Err(e.into());
    }
    kept?;
    if let Some((path, frames)) = recorded? {
        eprintln!("umbra live: recorded {frames} frames to {}", path.display());
    }
    let summary = outcome?;
    eprintln!(
        "umbra live: {} frames read, {} processed, {} dropped; {}",
        summary.read,
        summary.processed,
        summary.dropped,
        status.summary()
    );
    if let Some(e) = summary.source_error {
        return Err(e.into());
    }
    if summary.cancelled {
        return Err(Error::Cancelled.into());
    }
    Ok(())
}

/// `--json-lines`: standard output, or a file written as `PATH.partial` line by line and
/// renamed to PATH when the stream ends (however it ends), so a reader of PATH never sees half
/// a run and nothing done is lost.
struct LinesOut {
    file: Option<(std::io::BufWriter<std::fs::File>, PathBuf, PathBuf)>,
    stdout: bool,
}

impl LinesOut {
    fn open(path: Option<&std::path::Path>, stdout: bool) -> Result<LinesOut, Error> {
        let file = match (path, stdout) {
            (Some(p), false) => {
                let mut partial = p.as_os_str().to_owned();
                partial.push(".partial");
                let partial = PathBuf::from(partial);
                if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|error| Error::Write { path: dir.to_path_buf(), error })?;
                }
                let f =
                    std::fs::File::create(&partial).map_err(|error| Error::Write { path: partial.clone(), error })?;
                Some((std::io::BufWriter::new(f), partial, p.to_path_buf()))
            }
            _ => None,
        };
        Ok(LinesOut { file, stdout })
    }

    fn write(&mut self, line: &FrameLine) -> Result<(), Error> {
        let text = serde_json::to_string(line).map_err(|e| Error::input("--json-lines", "line", e.to_string()))?;
        if self.stdout {
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{text}");
            let _ = out.flush();
        }
        if let Some((w, partial, _)) = &mut self.file {
            writeln!(w, "{text}")
                .and_then(|_| w.flush())
                .map_err(|error| Error::Write { path: partial.clone(), error })?;
        }
        Ok(())
    }

    fn finish(self) -> Result<(), Error> {
        if let Some((w, partial, path)) = self.file {
            let f = w.into_inner().map_err(|e| Error::Write { path: partial.clone(), error: e.into_error() })?;
            f.sync_all().map_err(|error| Error::Write { path: partial.clone(), error })?;
            std::fs::rename(&partial, &path).map_err(|error| Error::Write { path: path.clone(), error })?;
        }
        Ok(())
    }
}

/// The status line on stderr: frames, rate, latency, the pose's and the light's state, at most
/// twice a second.
#[derive(Default)]
struct Status {
    started: Option<Instant>,
    last_print: Option<Instant>,
    frames: u64,
    latencies: Vec<f64>,
    lost: u64,
    changes: u64,
    last: String,
}

impl Status {
    fn update(&mut self, line: &FrameLine) {
        let now = Instant::now();
        self.started.get_or_insert(now);
        self.frames += 1;
        self.latencies.push(line.latency_ms);
        self.lost += u64::from(line.status == "lost");
        let filtered = line.filtered.as_ref();
        self.changes += u64::from(filtered.is_some_and(|f| f.changed));
        let light = filtered.map_or("no light yet".to_string(), |f| {
            let (az, el) = umbra::base::azimuth_elevation_deg(glam::DVec3::from_array(f.light));
            format!("light az {az:.2}° el {el:.2}° ±{:.2}°", f.radius90_deg)
        });
        self.last = format!("frame {} {} {light} {:.0} ms", line.frame, line.status, line.latency_ms);
        if self.last_print.is_none_or(|t| now.duration_since(t).as_secs_f64() >= 0.5) {
            self.last_print = Some(now);
            eprint!("\r\x1b[2K{}", self.last);
        }
    }

    fn finish(&self) {
        if self.frames > 0 {
            eprintln!("\r\x1b[2K{}", self.last);
        }
    }

    fn summary(&self) -> String {
        let mut sorted = self.latencies.clone();
        sorted.sort_by(f64::total_cmp);
        let at = |q: f64| sorted.get(((sorted.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN);
        let seconds = self.started.map_or(0.0, |s| s.elapsed().as_secs_f64());
        format!(
            "latency median {:.1} ms, p95 {:.1} ms; {:.1} frames/s; {} lost, {} light changes",
            at(0.5),
            at(0.95),
            if seconds > 0.0 { self.frames as f64 / seconds } else { 0.0 },
            self.lost,
            self.changes
        )
    }
}

//! Where a stream's frames come from (`umbra live --source SRC`):
//!
//! - `camera:N`: the webcam `/dev/videoN` (V4L2), read through FFmpeg;
//! - a video file (mp4, mkv, webm, avi, mov, …), decoded by FFmpeg;
//! - a folder of images (every png/jpg/jpeg in it, by name) or a glob (`frames/*.png`).
//!
//! FFmpeg runs as a separate program (`ffmpeg-sidecar` drives it and parses its log): one
//! dependency that reads every codec and the V4L2 camera alike, with no C library to build
//! against. The webcam goes through FFmpeg's V4L2 input rather than a V4L2 crate for the same
//! reason: those crates generate their bindings with libclang at build time, and cameras deliver
//! MJPEG or YUYV that would need decoding anyway. FFmpeg is the Debian package `ffmpeg`.
//!
//! A source yields frames in order with their timestamps (the video's presentation times; an
//! image sequence's index over `--fps`). A damaged or truncated video, or a camera unplugged,
//! ends the stream with an error that says so: the frames read before it are kept.

use std::path::{Path, PathBuf};

use ffmpeg_sidecar::command::FfmpegCommand;
use ffmpeg_sidecar::event::{FfmpegEvent, LogLevel};
use image::RgbImage;

use crate::{Error, Result};

/// The command-line flag sources are named by, in messages.
const FIELD: &str = "--source";

/// A source as `--source` names it.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// `camera:N`.
    Camera(u32),
    /// A video file.
    Video(PathBuf),
    /// Image files, in order, and how they were named (a folder or a pattern).
    Images { named: String, files: Vec<PathBuf> },
}

/// Extensions read as images in a folder.
const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

impl SourceSpec {
    /// Parses `--source`: `camera:N`, an existing folder, a pattern with `*` or `?`, or a file
    /// (a video; a single image is a sequence of one).
    pub fn parse(text: &str) -> Result<SourceSpec> {
        let bad = |m: String| Error::input("command line", FIELD, m);
        if let Some(n) = text.strip_prefix("camera:") {
            let index = n
                .parse::<u32>()
                .map_err(|_| bad(format!("{text:?}: a camera is camera:N, N the number of /dev/videoN")))?;
            return Ok(SourceSpec::Camera(index));
        }
        let path = PathBuf::from(text);
        if path.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(&path)
                .map_err(|e| Error::input(&path, FIELD, format!("cannot list the folder: {e}")))?
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && is_image(p))
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(Error::input(&path, FIELD, "the folder holds no png or jpg image"));
            }
            return Ok(SourceSpec::Images { named: text.to_string(), files });
        }
        if text.contains(['*', '?', '[']) {
            let matches = glob::glob(text).map_err(|e| bad(format!("{text:?} is not a valid pattern: {e}")))?;
            let mut files: Vec<PathBuf> = matches.filter_map(|m| m.ok()).filter(|p| p.is_file()).collect();
            files.sort();
            if files.is_empty() {
                return Err(bad(format!("no file matches {text:?}")));
            }
            return Ok(SourceSpec::Images { named: text.to_string(), files });
        }
        if !path.exists() {
            return Err(Error::input(
                &path,
                FIELD,
                "does not exist (a source is camera:N, a video file, a folder of images or a pattern like frames/*.png)",
            ));
        }
        if is_image(&path) {
            return Ok(SourceSpec::Images { named: text.to_string(), files: vec![path] });
        }
        Ok(SourceSpec::Video(path))
    }

    /// The source as messages and the JSON lines name it.
    pub fn describe(&self) -> String {
        match self {
            SourceSpec::Camera(n) => format!("camera:{n} (/dev/video{n})"),
            SourceSpec::Video(p) => p.display().to_string(),
            SourceSpec::Images { named, files } => format!("{named} ({} images)", files.len()),
        }
    }

    /// Whether frames arrive at their own pace (a camera), not as fast as they are read.
    pub fn is_live(&self) -> bool {
        matches!(self, SourceSpec::Camera(_))
    }
}

fn is_image(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// One frame of a stream.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Position in the stream, from 0 (dropped frames keep their numbers).
    pub index: u64,
    /// The source's timestamp, seconds from the stream's start.
    pub time_s: f64,
    /// The frame's stored values (sRGB for cameras and most videos).
    pub image: RgbImage,
    /// The image file's stem, for an image sequence (per-frame masks are matched by it).
    pub stem: Option<String>,
}

/// An open source: frames in order until `Ok(None)`; an error ends the stream.
pub trait FrameSource: Send {
    fn next_frame(&mut self) -> Result<Option<Frame>>;
}

/// Opens `spec`. Image sequences are stamped at `fps` frames a second.
pub fn open(spec: &SourceSpec, fps: f64) -> Result<Box<dyn FrameSource>> {
    match spec {
        SourceSpec::Images { files, .. } => Ok(Box::new(ImageSequence { files: files.clone(), next: 0, fps })),
        SourceSpec::Video(path) => Ok(Box::new(FfmpegSource::spawn(path.clone(), None)?)),
        SourceSpec::Camera(n) => {
            let device = PathBuf::from(format!("/dev/video{n}"));
            if !device.exists() {
                return Err(Error::input(
                    &device,
                    FIELD,
                    format!("no camera {n}: {} does not exist", device.display()),
                ));
            }
            Ok(Box::new(FfmpegSource::spawn(device, Some("v4l2"))?))
        }
    }
}

struct ImageSequence {
    files: Vec<PathBuf>,
    next: usize,
    fps: f64,
}

impl FrameSource for ImageSequence {
    fn next_frame(&mut self) -> Result<Option<Frame>> {
        let Some(path) = self.files.get(self.next) else { return Ok(None) };
        let index = self.next as u64;
        self.next += 1;
        let image = crate::base::images::read_image(path, FIELD)?.to_rgb8();
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        Ok(Some(Frame { index, time_s: index as f64 / self.fps, image, stem }))
    }
}

/// Whether the `ffmpeg` program can be run.
pub fn ffmpeg_available() -> bool {
    ffmpeg_sidecar::command::ffmpeg_is_installed()
}

/// A video file or a camera, decoded by FFmpeg into RGB frames on its standard output.
struct FfmpegSource {
    path: PathBuf,
    events: ffmpeg_sidecar::iter::FfmpegIterator,
    child: ffmpeg_sidecar::child::FfmpegChild,
    /// FFmpeg's error lines so far (the reason a stream ended early).
    errors: Vec<String>,
    frames: u64,
    done: bool,
}

impl FfmpegSource {
    fn spawn(path: PathBuf, format: Option<&str>) -> Result<FfmpegSource> {
        if !ffmpeg_available() {
            return Err(Error::input(
                &path,
                FIELD,
                "reading a video or a camera needs the ffmpeg program (Debian and Ubuntu: apt-get install ffmpeg), \
                 or give a folder of images",
            ));
        }
        let mut command = FfmpegCommand::new();
        command.hide_banner();
        if let Some(f) = format {
            command.format(f);
        }
        // Every decoded frame as it is (no frame-rate conversion), RGB 8 bits.
        command.input(path.as_os_str()).args(["-fps_mode", "passthrough"]).rawvideo();
        let mut child = command.spawn().map_err(|e| Error::input(&path, FIELD, format!("cannot start ffmpeg: {e}")))?;
        let events =
            child.iter().map_err(|e| Error::input(&path, FIELD, format!("cannot read ffmpeg's output: {e}")))?;
        Ok(FfmpegSource { path, events, child, errors: Vec::new(), frames: 0, done: false })
    }
}

impl FrameSource for FfmpegSource {
    fn next_frame(&mut self) -> Result<Option<Frame>> {
        if self.done {
            return Ok(None);
        }
        for event in self.events.by_ref() {
            match event {
                FfmpegEvent::OutputFrame(f) => {
                    let Some(image) = RgbImage::from_raw(f.width, f.height, f.data) else {
                        continue;
                    };
                    let index = self.frames;
                    self.frames += 1;
                    return Ok(Some(Frame { index, time_s: f64::from(f.timestamp), image, stem: None }));
                }
                FfmpegEvent::Log(LogLevel::Error | LogLevel::Fatal, line) | FfmpegEvent::Error(line) => {
                    self.errors.push(line)
                }
                _ => {}
            }
        }
        self.done = true;
        let status = self.child.wait().ok();
        let failed = status.is_some_and(|s| !s.success());
        // FFmpeg reports a cut file as errors on the last packets and may still exit 0.
        let damaged = self.errors.iter().any(|e| {
            let e = e.to_ascii_lowercase();
            e.contains("invalid data")
                || e.contains("truncat")
                || e.contains("error while decoding")
                || e.contains("moov atom")
                || e.contains("no such device")
                || e.contains("no such file")
                || e.contains("input/output error")
        });
        if failed || damaged || (self.frames == 0 && !self.errors.is_empty()) {
            let last = self.errors.last().cloned().unwrap_or_else(|| "ffmpeg stopped with an error".into());
            let what = if self.frames == 0 {
                "no frame could be read".to_string()
            } else {
                format!("the stream ended early, after {} frames (damaged, truncated or unplugged)", self.frames)
            };
            return Err(Error::input(&self.path, FIELD, format!("{what}: {}", last.trim())));
        }
        Ok(None)
    }
}

impl Drop for FfmpegSource {
    fn drop(&mut self) {
        if !self.done {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_are_named_as_the_flag_says() {
        assert_eq!(SourceSpec::parse("camera:2").unwrap(), SourceSpec::Camera(2));
        let e = SourceSpec::parse("camera:front").unwrap_err().to_string();
        assert!(e.contains("--source") && e.contains("camera:N"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = SourceSpec::parse(dir.path().to_str().unwrap()).unwrap_err().to_string();
        assert!(e.contains("no png or jpg"), "{e}");
        for name in ["b.png", "a.jpg", "c.txt"] {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        match SourceSpec::parse(dir.path().to_str().unwrap()).unwrap() {
            SourceSpec::Images { files, .. } => {
                let names: Vec<_> =
                    files.iter().map(|f| f.file_name().unwrap().to_str().unwrap().to_string()).collect();
                assert_eq!(names, ["a.jpg", "b.png"]);
            }
            other => panic!("{other:?}"),
        }
        let pattern = format!("{}/*.png", dir.path().display());
        assert!(matches!(SourceSpec::parse(&pattern).unwrap(), SourceSpec::Images { files, .. } if files.len() == 1));
        let e = SourceSpec::parse(&format!("{}/*.webp", dir.path().display())).unwrap_err().to_string();
        assert!(e.contains("no file matches"), "{e}");
        let e = SourceSpec::parse(&format!("{}/none.mp4", dir.path().display())).unwrap_err().to_string();
        assert!(e.contains("does not exist") && e.contains("--source"), "{e}");
        std::fs::write(dir.path().join("v.mp4"), b"x").unwrap();
        assert!(matches!(SourceSpec::parse(&format!("{}/v.mp4", dir.path().display())).unwrap(), SourceSpec::Video(_)));
    }

    #[test]
    fn a_missing_camera_is_named() {
        let e = open(&SourceSpec::Camera(97), 30.0).err().expect("no /dev/video97 here").to_string();
        assert!(e.contains("/dev/video97"), "{e}");
    }

    #[test]
    fn an_image_sequence_is_stamped_at_its_rate_and_a_bad_file_named() {
        let dir = tempfile::tempdir().unwrap();
        for k in 0..3 {
            RgbImage::new(8, 6).save(dir.path().join(format!("f{k}.png"))).unwrap();
        }
        std::fs::write(dir.path().join("f3.png"), b"not a png").unwrap();
        let spec = SourceSpec::parse(dir.path().to_str().unwrap()).unwrap();
        let mut source = open(&spec, 20.0).unwrap();
        for k in 0..3u64 {
            let f = source.next_frame().unwrap().unwrap();
            assert_eq!((f.index, f.image.dimensions(), f.stem.as_deref()), (k, (8, 6), Some(format!("f{k}").as_str())));
            assert!((f.time_s - k as f64 / 20.0).abs() < 1e-12);
        }
        let e = source.next_frame().unwrap_err().to_string();
        assert!(e.contains("f3.png"), "{e}");
    }
}

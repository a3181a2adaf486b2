//! `--record PATH` and the app's Record button: the composite of every frame processed, as a
//! video (PATH ending in .mp4, .mkv, .mov, .avi or .webm, encoded by the `ffmpeg` program from
//! raw frames on its standard input) or as numbered PNG images in the folder PATH.
//!
//! Nothing half-written is left under the final name: a video is encoded to a `.partial` file
//! beside it and renamed when the recording ends (however the stream ended), and each image is
//! written atomically.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use image::RgbImage;

use crate::{Error, Result};

const FIELD: &str = "--record";

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordTarget {
    /// A video file, its container named by its extension.
    Video(PathBuf),
    /// A folder of `NNNNNN.png`, one per frame (the frame's index).
    Images(PathBuf),
}

impl RecordTarget {
    /// A path with a video extension is a video; anything else is a folder of images.
    pub fn of(path: &Path) -> RecordTarget {
        match video_codec(path) {
            Some(_) => RecordTarget::Video(path.to_path_buf()),
            None => RecordTarget::Images(path.to_path_buf()),
        }
    }

    pub fn path(&self) -> &Path {
        match self {
            RecordTarget::Video(p) | RecordTarget::Images(p) => p,
        }
    }
}

/// ffmpeg's muxer and encoder arguments for a video extension.
fn video_codec(path: &Path) -> Option<(&'static str, &'static [&'static str])> {
    const H264: &[&str] = &["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18", "-preset", "veryfast"];
    const VP9: &[&str] =
        &["-c:v", "libvpx-vp9", "-pix_fmt", "yuv420p", "-crf", "30", "-b:v", "0", "-deadline", "realtime"];
    let ext = path.extension()?.to_string_lossy().to_lowercase();
    match ext.as_str() {
        "mp4" => Some(("mp4", H264)),
        "mov" => Some(("mov", H264)),
        "mkv" => Some(("matroska", H264)),
        "avi" => Some(("avi", H264)),
        "webm" => Some(("webm", VP9)),
        _ => None,
    }
}

/// A recording in progress.
pub struct Recorder {
    target: RecordTarget,
    size: (u32, u32),
    written: u64,
    video: Option<VideoWriter>,
}

struct VideoWriter {
    child: Child,
    stdin: Option<ChildStdin>,
    partial: PathBuf,
}

impl Recorder {
    /// Starts a recording of `width` × `height` frames at `fps` (a video's frame rate). The
    /// folder of images is created if needed; a video needs the `ffmpeg` program.
    pub fn start(target: RecordTarget, width: u32, height: u32, fps: f64) -> Result<Recorder> {
        let path = target.path().to_path_buf();
        let odd = width == 0 || height == 0 || width % 2 == 1 || height % 2 == 1;
        if odd && matches!(target, RecordTarget::Video(_)) {
            return Err(Error::input(
                &path,
                FIELD,
                format!("a video needs even sides (yuv420p) but frames are {width} × {height}; record images instead"),
            ));
        }
        let video = match &target {
            RecordTarget::Images(dir) => {
                if dir.exists() && !dir.is_dir() {
                    return Err(Error::input(
                        dir,
                        FIELD,
                        "is a file; give a folder for images or a name ending in .mp4, .mkv, .mov, .avi or .webm",
                    ));
                }
                std::fs::create_dir_all(dir).map_err(|error| Error::Write { path: dir.clone(), error })?;
                None
            }
            RecordTarget::Video(file) => {
                if !super::source::ffmpeg_available() {
                    return Err(Error::input(
                        file,
                        FIELD,
                        "recording a video needs the ffmpeg program (apt-get install ffmpeg); give a folder to record images",
                    ));
                }
                if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|error| Error::Write { path: dir.to_path_buf(), error })?;
                }
                let Some((muxer, codec)) = video_codec(file) else {
                    return Err(Error::input(file, FIELD, "not a video extension"));
                };
                let mut partial = file.as_os_str().to_owned();
                partial.push(".partial");
                let partial = PathBuf::from(partial);
                let fps = if fps.is_finite() && fps > 0.0 { fps } else { 30.0 };
                let mut child = Command::new("ffmpeg")
                    .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s"])
                    .arg(format!("{width}x{height}"))
                    .arg("-framerate")
                    .arg(format!("{fps}"))
                    .args(["-i", "-"])
                    .args(codec)
                    .args(["-f", muxer])
                    .arg(&partial)
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .map_err(|e| Error::input(file, FIELD, format!("cannot start ffmpeg: {e}")))?;
                let stdin = child.stdin.take();
                Some(VideoWriter { child, stdin, partial })
            }
        };
        Ok(Recorder { target, size: (width, height), written: 0, video })
    }

    pub fn target(&self) -> &RecordTarget {
        &self.target
    }

    /// Frames written so far.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Appends a stream's frame: `composite` for `line`'s frame. A refused frame (of another
    /// size than the camera's) is not recorded.
    pub fn write_frame(&mut self, line: &super::FrameLine, composite: &RgbImage) -> Result<()> {
        if line.status == "refused" {
            return Ok(());
        }
        self.write(line.frame, composite)
    }

    /// Appends one frame (`index` names its image file).
    pub fn write(&mut self, index: u64, image: &RgbImage) -> Result<()> {
        let path = self.target.path().to_path_buf();
        if image.dimensions() != self.size {
            let (w, h) = image.dimensions();
            return Err(Error::input(
                &path,
                FIELD,
                format!("frame {index} is {w} × {h} but the recording is {} × {}", self.size.0, self.size.1),
            ));
        }
        match &mut self.video {
            None => {
                let file = path.join(format!("{index:06}.png"));
                let mut bytes = std::io::Cursor::new(Vec::new());
                image
                    .write_to(&mut bytes, image::ImageFormat::Png)
                    .map_err(|e| Error::Write { path: file.clone(), error: std::io::Error::other(e) })?;
                crate::base::write_atomic(&file, bytes.get_ref())?;
            }
            Some(video) => {
                let Some(stdin) = video.stdin.as_mut() else {
                    return Err(Error::Write { path, error: std::io::Error::other("the encoder has stopped") });
                };
                if let Err(error) = stdin.write_all(image.as_raw()) {
                    // The encoder died: its own message says why.
                    video.stdin = None;
                    let why = encoder_message(&mut video.child).unwrap_or_else(|| error.to_string());
                    return Err(Error::Write { path, error: std::io::Error::other(format!("ffmpeg: {why}")) });
                }
            }
        }
        self.written += 1;
        Ok(())
    }

    /// Ends the recording: a video is finished by the encoder and renamed to its name (a video
    /// of no frame is removed). Returns the path and the frames written.
    pub fn finish(self) -> Result<(PathBuf, u64)> {
        let path = self.target.path().to_path_buf();
        let Some(mut video) = self.video else { return Ok((path, self.written)) };
        drop(video.stdin.take());
        let status = video.child.wait().map_err(|error| Error::Write { path: path.clone(), error })?;
        if self.written == 0 {
            let _ = std::fs::remove_file(&video.partial);
            return Ok((path, 0));
        }
        if !status.success() {
            let why = encoder_message(&mut video.child).unwrap_or_else(|| format!("ffmpeg failed ({status})"));
            return Err(Error::Write { path, error: std::io::Error::other(why) });
        }
        std::fs::rename(&video.partial, &path).map_err(|error| Error::Write { path: path.clone(), error })?;
        Ok((path, self.written))
    }
}

/// The last line ffmpeg wrote on its error output.
fn encoder_message(child: &mut Child) -> Option<String> {
    let _ = child.wait();
    let mut text = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut()?, &mut text).ok()?;
    text.lines().rev().find(|l| !l.trim().is_empty()).map(|l| l.trim().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_are_named_by_extension() {
        assert_eq!(RecordTarget::of(Path::new("out/run.mp4")), RecordTarget::Video("out/run.mp4".into()));
        assert_eq!(RecordTarget::of(Path::new("run.WebM")), RecordTarget::Video("run.WebM".into()));
        assert_eq!(RecordTarget::of(Path::new("out/frames")), RecordTarget::Images("out/frames".into()));
    }

    #[test]
    fn images_are_written_one_per_frame_and_a_frame_of_another_size_is_refused() {
        let dir = tempfile::tempdir().expect("temp dir");
        let target = RecordTarget::of(&dir.path().join("rec"));
        let mut rec = Recorder::start(target, 8, 6, 30.0).expect("start");
        rec.write(3, &RgbImage::from_pixel(8, 6, image::Rgb([10, 20, 30]))).expect("write");
        let err = rec.write(4, &RgbImage::new(6, 6)).expect_err("another size");
        assert!(err.to_string().contains("--record") && err.to_string().contains("6 × 6"), "{err}");
        let (path, n) = rec.finish().expect("finish");
        assert_eq!(n, 1);
        let back = image::open(path.join("000003.png")).expect("image").to_rgb8();
        assert_eq!(back.get_pixel(7, 5).0, [10, 20, 30]);
    }

    #[test]
    fn a_file_where_a_folder_is_needed_and_odd_video_sides_are_refused() {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("taken");
        std::fs::write(&file, b"x").expect("write");
        let err = Recorder::start(RecordTarget::of(&file), 8, 6, 30.0).err().expect("a file");
        assert!(err.to_string().contains("is a file"), "{err}");
        let err = Recorder::start(RecordTarget::of(&dir.path().join("v.mp4")), 7, 6, 30.0).err().expect("odd");
        assert!(err.to_string().contains("even sides"), "{err}");
    }
}

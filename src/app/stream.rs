//! The live view (File → Open camera / Open video): a stream played through
//! `live::run_stream` on a worker thread. The worker sends each frame's line and keeps the
//! latest composite (the object drawn with the filtered light, `render::composite`, the same
//! image `umbra live --record` writes) in a slot the UI takes when it draws, so a slow UI
//! never queues frames and the stream's own pace decides what is shown.
//!
//! Pause stops reading the source (a video stops where it is), Step lets one frame through,
//! Record writes the composites from then on (a video or a folder of PNG), and closing the
//! stream cancels the worker and finishes any recording.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use glam::{DMat3, DVec3};

use super::viewport::Texture;
use crate::live::record::{RecordTarget, Recorder};
use crate::live::{run_stream, FrameLine, LiveEstimator, LiveOptions, Playback, SourceSpec};
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;
use crate::scene::ParsedScene;

/// Track points kept for the sky plot (about a minute at 30 frames a second).
const TRACK_KEEP: usize = 2000;
/// Frames the latency and frame-rate figures are taken over.
const RECENT: usize = 90;

/// What the worker tells the UI.
pub enum StreamMessage {
    /// A frame was processed (its composite is in the slot).
    Frame(Box<FrameLine>),
    /// A recording ended: its path and frames, or why it stopped.
    Recorded(Result<(PathBuf, u64), String>),
    /// The stream ended: a summary, and the error that ended it early if any.
    Ended { summary: String, error: Option<String> },
}

/// What the UI asks of the recording, taken by the worker at its next frame.
#[derive(Debug, Clone, PartialEq)]
enum RecordRequest {
    Start(PathBuf),
    Stop,
}

/// Shared between the UI and the worker.
struct Controls {
    playback: Playback,
    cancel: AtomicBool,
    record: Mutex<Option<RecordRequest>>,
    /// The latest composite and the frame it belongs to.
    latest: Mutex<Option<(u64, Texture)>>,
}

/// One point of the light's track.
#[derive(Debug, Clone, Copy)]
pub struct TrackPoint {
    pub frame: u64,
    /// The filtered light and its 90 % bound, degrees.
    pub filtered: DVec3,
    pub radius90_deg: f64,
    /// This frame's own estimate, when it had one.
    pub measured: Option<DVec3>,
    pub changed: bool,
}

/// An open stream and what the UI has seen of it.
pub struct StreamView {
    /// The source as the user gave it, and as umbra describes it.
    pub source: String,
    pub described: String,
    controls: Arc<Controls>,
    messages: Receiver<StreamMessage>,
    worker: Option<JoinHandle<()>>,
    /// The scene's camera intrinsics, object and marker side, for the overlays.
    pub k: DMat3,
    pub size: (u32, u32),
    pub mesh: Mesh,
    pub marker_size: f64,
    /// The composite shown now and its frame.
    pub frame: Option<(u64, Arc<Texture>)>,
    pub last: Option<FrameLine>,
    pub track: VecDeque<TrackPoint>,
    latencies: VecDeque<f64>,
    arrivals: VecDeque<Instant>,
    pub processed: u64,
    pub lost: u64,
    pub changes: u64,
    /// The recording in progress (as asked; the worker starts it at its next frame).
    pub recording: Option<PathBuf>,
    /// How the stream ended, once it has.
    pub ended: Option<(String, Option<String>)>,
}

impl StreamView {
    /// Opens `source` for the scene in `scene_text` (read as the file `scene_path`) and starts
    /// playing it. `repaint` wakes the UI after each frame.
    pub fn open(
        scene_text: &str,
        scene_path: &Path,
        source: &str,
        repaint: impl Fn() + Send + 'static,
    ) -> crate::Result<StreamView> {
        let scene = ParsedScene::from_toml_str(scene_text, scene_path)?;
        let spec = SourceSpec::parse(source)?;
        let playback = Playback::default();
        // A file plays at its own speed, or slower where a frame takes longer: every frame is
        // shown and searched. A camera runs on its own clock: frames that arrive while one is
        // processed are dropped and counted, as a live view of the present must.
        let options = LiveOptions {
            realtime: spec.is_live(),
            paced: true,
            playback: Some(playback.clone()),
            ..LiveOptions::default()
        };
        let (k, size, mesh, marker_size) =
            (scene.k, (scene.width, scene.height), scene.mesh.clone(), scene.marker.size);
        let estimator = LiveEstimator::new(scene, &options)?;
        let controls = Arc::new(Controls {
            playback,
            cancel: AtomicBool::new(false),
            record: Mutex::new(None),
            latest: Mutex::new(None),
        });
        let (tx, messages) = channel();
        let described = spec.describe();
        let worker = {
            let controls = Arc::clone(&controls);
            std::thread::spawn(move || play(estimator, spec, options, controls, tx, repaint))
        };
        Ok(StreamView {
            source: source.to_string(),
            described,
            controls,
            messages,
            worker: Some(worker),
            k,
            size,
            mesh,
            marker_size,
            frame: None,
            last: None,
            track: VecDeque::new(),
            latencies: VecDeque::new(),
            arrivals: VecDeque::new(),
            processed: 0,
            lost: 0,
            changes: 0,
            recording: None,
            ended: None,
        })
    }

    /// Takes the worker's messages and the latest composite; returns notices for the status
    /// strip (error or not, text).
    pub fn drain(&mut self) -> Vec<(bool, String)> {
        let mut notices = Vec::new();
        for m in self.messages.try_iter() {
            match m {
                StreamMessage::Frame(line) => {
                    self.processed += 1;
                    self.lost += u64::from(line.status == "lost");
                    if let Some(f) = &line.filtered {
                        self.changes += u64::from(f.changed);
                        self.track.push_back(TrackPoint {
                            frame: line.frame,
                            filtered: DVec3::from_array(f.light),
                            radius90_deg: f.radius90_deg,
                            measured: line.light.map(DVec3::from_array),
                            changed: f.changed,
                        });
                        if self.track.len() > TRACK_KEEP {
                            self.track.pop_front();
                        }
                    }
                    self.latencies.push_back(line.latency_ms);
                    self.arrivals.push_back(Instant::now());
                    while self.latencies.len() > RECENT {
                        self.latencies.pop_front();
                    }
                    while self.arrivals.len() > RECENT {
                        self.arrivals.pop_front();
                    }
                    self.last = Some(*line);
                }
                StreamMessage::Recorded(Ok((path, frames))) => {
                    notices.push((false, format!("recorded {frames} frames to {}", path.display())));
                    self.recording = None;
                }
                StreamMessage::Recorded(Err(e)) => {
                    notices.push((true, format!("recording stopped: {e}")));
                    self.recording = None;
                }
                StreamMessage::Ended { summary, error } => {
                    match &error {
                        Some(e) => notices.push((true, format!("stream ended: {e}"))),
                        None => notices.push((false, format!("stream ended: {summary}"))),
                    }
                    self.ended = Some((summary, error));
                }
            }
        }
        let latest = self.controls.latest.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some((frame, texture)) = latest {
            self.frame = Some((frame, Arc::new(texture)));
        }
        notices
    }

    /// The camera of the frame shown (None while its marker is lost).
    pub fn camera(&self) -> Option<Camera> {
        let pose = self.last.as_ref()?.pose.as_ref()?;
        let r = DMat3::from_cols_array_2d(&pose.r).transpose();
        Some(Camera { k: self.k, width: self.size.0, height: self.size.1, r, t: DVec3::from_array(pose.t) })
    }

    pub fn is_paused(&self) -> bool {
        self.controls.playback.paused.load(Ordering::Relaxed)
    }

    pub fn set_paused(&self, paused: bool) {
        self.controls.playback.paused.store(paused, Ordering::Relaxed);
    }

    /// One more frame while paused (pauses first when playing).
    pub fn step(&self) {
        self.set_paused(true);
        self.controls.playback.steps.fetch_add(1, Ordering::AcqRel);
    }

    pub fn is_running(&self) -> bool {
        self.ended.is_none()
    }

    /// Starts recording the composites to `path` (a video by its extension, else a folder).
    pub fn start_recording(&mut self, path: PathBuf) {
        *self.controls.record.lock().unwrap_or_else(|p| p.into_inner()) = Some(RecordRequest::Start(path.clone()));
        self.recording = Some(path);
    }

    pub fn stop_recording(&mut self) {
        *self.controls.record.lock().unwrap_or_else(|p| p.into_inner()) = Some(RecordRequest::Stop);
    }

    /// Median and 95th percentile of the recent frames' latency, milliseconds.
    pub fn latency_ms(&self) -> Option<(f64, f64)> {
        let mut v: Vec<f64> = self.latencies.iter().copied().collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Some((at(0.5), at(0.95)))
    }

    /// Frames processed a second over the recent frames.
    pub fn frame_rate(&self) -> Option<f64> {
        let (first, last) = (self.arrivals.front()?, self.arrivals.back()?);
        let span = last.duration_since(*first).as_secs_f64();
        (self.arrivals.len() > 1 && span > 0.0).then(|| (self.arrivals.len() - 1) as f64 / span)
    }

    /// Tells the worker to stop (a paused reader is let go so it sees it).
    fn stop(&self) {
        self.controls.cancel.store(true, Ordering::Relaxed);
        self.set_paused(false);
    }

    /// Stops the stream and waits for the worker (a recording is finished first).
    pub fn close(mut self) -> Vec<(bool, String)> {
        self.stop();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
        self.drain()
    }
}

impl Drop for StreamView {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The worker: plays the stream, keeps the latest composite, records when asked.
fn play(
    mut estimator: LiveEstimator,
    spec: SourceSpec,
    options: LiveOptions,
    controls: Arc<Controls>,
    tx: Sender<StreamMessage>,
    repaint: impl Fn(),
) {
    let (width, height) = (estimator.scene().width, estimator.scene().height);
    let mut recorder: Option<Recorder> = None;
    let finish = |r: Recorder| r.finish().map_err(|e| e.to_string());
    let outcome = run_stream(&mut estimator, &spec, &options, &controls.cancel, &mut |line, frame, estimator| {
        let request = controls.record.lock().unwrap_or_else(|p| p.into_inner()).take();
        match request {
            Some(RecordRequest::Start(path)) => {
                if let Some(r) = recorder.take() {
                    let _ = tx.send(StreamMessage::Recorded(finish(r)));
                }
                match Recorder::start(RecordTarget::of(&path), width, height, options.fps) {
                    Ok(r) => recorder = Some(r),
                    Err(e) => {
                        let _ = tx.send(StreamMessage::Recorded(Err(e.to_string())));
                    }
                }
            }
            Some(RecordRequest::Stop) => {
                if let Some(r) = recorder.take() {
                    let _ = tx.send(StreamMessage::Recorded(finish(r)));
                }
            }
            None => {}
        }
        let composite = estimator.composite(frame);
        if let Some(r) = &mut recorder {
            if let Err(e) = r.write_frame(line, &composite) {
                recorder = None;
                let _ = tx.send(StreamMessage::Recorded(Err(e.to_string())));
            }
        }
        let (w, h) = composite.dimensions();
        let rgba = image::DynamicImage::ImageRgb8(composite).into_rgba8().into_raw();
        let texture = Texture { id: super::document::next_texture_id(), width: w, height: h, rgba };
        *controls.latest.lock().unwrap_or_else(|p| p.into_inner()) = Some((frame.index, texture));
        let _ = tx.send(StreamMessage::Frame(Box::new(line.clone())));
        repaint();
    });
    if let Some(r) = recorder.take() {
        let _ = tx.send(StreamMessage::Recorded(finish(r)));
    }
    let message = match outcome {
        Ok(s) => {
            let summary = format!("{} frames read, {} processed, {} dropped", s.read, s.processed, s.dropped);
            let error = s.source_error.map(|e| e.to_string());
            StreamMessage::Ended { summary: if s.cancelled { format!("{summary} (closed)") } else { summary }, error }
        }
        Err(e) => StreamMessage::Ended { summary: "not opened".into(), error: Some(e.to_string()) },
    };
    let _ = tx.send(message);
    repaint();
}

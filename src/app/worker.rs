//! The search on a worker thread. The UI never waits on it: the worker sends owned copies of
//! the library's `SearchEvent`s over a channel and asks egui for a repaint after each, so the
//! candidates, every cap and every sector appear as they are computed. Cancel sets the same
//! flag the CLI's Ctrl-C sets. In step mode the worker pauses after each step until the UI
//! grants the next one (demo mode's "Next step").

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use glam::DVec3;

use crate::pipeline::{self, ScorerChoice};
use crate::scene::Scene;
use crate::search::cap::ChosenSector;
use crate::search::uncertainty::Uncertainty;
use crate::search::Method;
use crate::search::{Estimate, SearchEvent, SearchParams};
use crate::shadow::Counts;

/// What the worker reports, in the order it happens.
#[derive(Debug, Clone)]
pub enum Message {
    /// The scorer chosen and the directions planned.
    Started {
        scorer: &'static str,
        total: u64,
    },
    /// Object points A and shadow points B.
    Points {
        a: Vec<DVec3>,
        b: Vec<DVec3>,
    },
    /// Every candidate scored; `best` indexes the initial estimate.
    Candidates {
        directions: Vec<DVec3>,
        counts: Vec<Counts>,
        best: usize,
    },
    /// One cap sampled and scored.
    Cap(CapData),
    /// One level of the sector descent.
    Sector {
        cap: usize,
        level: usize,
        sector: ChosenSector,
    },
    Progress {
        done: u64,
        total: u64,
    },
    /// umbra's global stage: directions over the hemisphere and their IoU.
    Grid {
        samples: Vec<DVec3>,
        scores: Vec<f64>,
        best: usize,
    },
    /// umbra's local optimizer from seed `seed` is at `light` after `step` iterations.
    LocalStep {
        seed: usize,
        step: usize,
        light: DVec3,
    },
    /// umbra's near-best region around the answer.
    Region(Uncertainty),
    /// The search ended: its estimate, or why not (`cancelled` when the user stopped it).
    Finished {
        outcome: Result<Box<Estimate>, String>,
        cancelled: bool,
        seconds: f64,
    },
}

/// A scored cap, as the cap view draws it.
#[derive(Debug, Clone)]
pub struct CapData {
    pub cap: usize,
    pub center: DVec3,
    pub alpha_rad: f64,
    pub m: usize,
    pub n: usize,
    pub samples: Vec<DVec3>,
    pub counts: Vec<Counts>,
    pub best: usize,
}

/// What the step gate pauses on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepKind {
    CandidateBatch,
    Candidates,
    Cap,
    Sector,
    Grid,
    Local,
    Region,
}

/// Lets a search run one step at a time. Disabled, it never blocks.
#[derive(Debug, Default)]
pub struct StepGate {
    stepping: AtomicBool,
    permits: Mutex<u32>,
    wake: Condvar,
}

impl StepGate {
    pub fn new(stepping: bool) -> StepGate {
        StepGate { stepping: AtomicBool::new(stepping), ..Default::default() }
    }
    pub fn is_stepping(&self) -> bool {
        self.stepping.load(Ordering::Relaxed)
    }
    /// One more step may run.
    pub fn grant(&self) {
        *self.permits.lock().unwrap_or_else(|e| e.into_inner()) += 1;
        self.wake.notify_all();
    }
    /// Stop pausing (play to the end) or start pausing again.
    pub fn set_stepping(&self, stepping: bool) {
        self.stepping.store(stepping, Ordering::Relaxed);
        self.wake.notify_all();
    }
    /// Blocks until a step is granted, stepping is switched off, or `cancel` is set.
    fn wait(&self, cancel: &AtomicBool) {
        let mut permits = self.permits.lock().unwrap_or_else(|e| e.into_inner());
        while self.is_stepping() && *permits == 0 && !cancel.load(Ordering::Relaxed) {
            permits = self.wake.wait_timeout(permits, Duration::from_millis(50)).unwrap_or_else(|e| e.into_inner()).0;
        }
        *permits = permits.saturating_sub(1);
    }
}

/// A search running on its own thread.
pub struct SearchRun {
    pub messages: Receiver<Message>,
    pub cancel: Arc<AtomicBool>,
    pub gate: Arc<StepGate>,
    pub started: Instant,
    handle: Option<JoinHandle<()>>,
}

/// Everything a run needs; owned, so the worker shares nothing mutable with the UI.
#[derive(Debug, Clone)]
pub struct RunRequest {
    pub scene: Scene,
    pub mask: Option<String>,
    pub method: Method,
    pub params: SearchParams,
    pub scorer: ScorerChoice,
    pub stepping: bool,
}

impl SearchRun {
    /// Starts the search; `repaint` is called after every message (egui's request_repaint).
    pub fn start(request: RunRequest, repaint: impl Fn() + Send + 'static) -> SearchRun {
        let (tx, rx) = channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let gate = Arc::new(StepGate::new(request.stepping));
        let (c, g) = (cancel.clone(), gate.clone());
        let handle = std::thread::Builder::new()
            .name("umbra-search".into())
            .spawn(move || work(request, &tx, &c, &g, &repaint))
            .ok();
        SearchRun { messages: rx, cancel, gate, started: Instant::now(), handle }
    }

    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
        self.gate.set_stepping(false);
    }

    /// True once the worker thread has ended (its last message may still be queued).
    pub fn is_finished(&self) -> bool {
        self.handle.as_ref().is_none_or(|h| h.is_finished())
    }
}

impl Drop for SearchRun {
    fn drop(&mut self) {
        // A run dropped mid-search (a new scene opened, the app closed) stops promptly.
        self.cancel();
    }
}

fn work(request: RunRequest, tx: &Sender<Message>, cancel: &AtomicBool, gate: &StepGate, repaint: &dyn Fn()) {
    let started = Instant::now();
    let send = |m: Message| {
        let _ = tx.send(m);
        repaint();
    };
    // A panic in the library must not take the app down: it becomes a failed search.
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_search(&request, &send, cancel, gate)));
    let outcome = match outcome {
        Ok(result) => result,
        Err(panic) => {
            let text = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(crate::Error::input("search", "worker", format!("the search failed: {text}")))
        }
    };
    let cancelled = matches!(outcome, Err(crate::Error::Cancelled));
    send(Message::Finished {
        outcome: outcome.map(Box::new).map_err(|e| e.to_string()),
        cancelled,
        seconds: started.elapsed().as_secs_f64(),
    });
}

fn run_search(
    request: &RunRequest,
    send: &dyn Fn(Message),
    cancel: &AtomicBool,
    gate: &StepGate,
) -> crate::Result<Estimate> {
    request.params.validate()?;
    let mut prepared = pipeline::prepare(request.scene.clone(), request.mask.as_deref())?;
    let total = prepared.a.len() as u64 * prepared.b.len() as u64 + request.params.refine_evaluations();
    let scorer = prepared.use_scorer(request.scorer, total)?;
    send(Message::Started { scorer, total });
    let mut candidates_done = false;
    pipeline::run(&prepared, request.method, &request.params, cancel, &mut |event: &SearchEvent| {
        let (message, step) = match event {
            SearchEvent::Points { a, b } => (Message::Points { a: a.to_vec(), b: b.to_vec() }, None),
            SearchEvent::Candidates { directions, counts, best } => {
                candidates_done = true;
                (
                    Message::Candidates { directions: directions.to_vec(), counts: counts.to_vec(), best: *best },
                    Some(StepKind::Candidates),
                )
            }
            SearchEvent::CapScored { cap, center, alpha_rad, m, n, samples, counts, best } => (
                Message::Cap(CapData {
                    cap: *cap,
                    center: *center,
                    alpha_rad: *alpha_rad,
                    m: *m,
                    n: *n,
                    samples: samples.to_vec(),
                    counts: counts.to_vec(),
                    best: *best,
                }),
                Some(StepKind::Cap),
            ),
            SearchEvent::SectorChosen { cap, level, sector } => {
                (Message::Sector { cap: *cap, level: *level, sector: *sector }, Some(StepKind::Sector))
            }
            SearchEvent::Grid { samples, scores, best } => (
                Message::Grid { samples: samples.to_vec(), scores: scores.to_vec(), best: *best },
                Some(StepKind::Grid),
            ),
            SearchEvent::LocalStep { seed, step, light } => {
                (Message::LocalStep { seed: *seed, step: *step, light: *light }, Some(StepKind::Local))
            }
            SearchEvent::Region { region } => (Message::Region((*region).clone()), Some(StepKind::Region)),
            SearchEvent::Progress { done, total } => (
                Message::Progress { done: *done, total: *total },
                (!candidates_done && done < total).then_some(StepKind::CandidateBatch),
            ),
        };
        // The views index these arrays by `best`: an empty or inconsistent stage is not shown
        // rather than risk the UI thread.
        if is_consistent(&message) {
            send(message);
        }
        if step.is_some() {
            gate.wait(cancel);
        }
    })
}

/// Whether a stage's arrays agree with each other and with its `best` index.
fn is_consistent(message: &Message) -> bool {
    match message {
        Message::Candidates { directions, counts, best } => {
            *best < directions.len() && directions.len() == counts.len()
        }
        Message::Cap(c) => {
            c.best < c.samples.len() && c.samples.len() == c.counts.len() && c.m * c.n == c.samples.len()
        }
        Message::Grid { samples, scores, best } => *best < samples.len() && samples.len() == scores.len(),
        _ => true,
    }
}

//! What the app knows of the search in progress or just ended, built from the worker's
//! messages: progress, the candidates, every cap with its sectors, the best light so far, the
//! best IoU against evaluations, and a caption of the last step for demo mode.

use std::time::Instant;

use glam::DVec3;

use super::capview::CapPlot;
use super::worker::Message;
use crate::base::azimuth_elevation_deg;
use crate::search::uncertainty::Uncertainty;
use crate::search::Method;
use crate::search::{Estimate, SearchParams};
use crate::shadow::Counts;

/// The candidates, reduced to what the views draw.
pub struct CandidateSummary {
    pub count: usize,
    pub directions: Vec<DVec3>,
    pub ious: Vec<f64>,
    pub best: usize,
}

pub struct LiveSearch {
    pub method: Method,
    pub params: SearchParams,
    pub scorer: Option<&'static str>,
    pub started: Instant,
    pub done: u64,
    pub total: u64,
    pub points: Option<(usize, usize)>,
    pub candidates: Option<CandidateSummary>,
    pub caps: Vec<CapPlot>,
    /// (evaluations, best IoU so far) after each stage.
    pub curve: Vec<[f64; 2]>,
    /// The best light seen so far and its counts.
    pub best: Option<(DVec3, Counts)>,
    /// Light the search is looking at now (the candidate or the latest cap's best).
    pub current: Option<DVec3>,
    pub estimate: Option<Box<Estimate>>,
    pub error: Option<String>,
    pub cancelled: bool,
    pub seconds: Option<f64>,
    pub caption: String,
    pub steps: usize,
    /// umbra's global stage over the hemisphere.
    pub grid: Option<CandidateSummary>,
    /// umbra's local optimizer paths, one per seed.
    pub paths: Vec<Vec<DVec3>>,
    /// umbra's near-best region.
    pub region: Option<Uncertainty>,
    /// The finished answer's warnings (docs/warnings.md), shown in the status strip.
    pub warnings: Vec<crate::warning::Warning>,
}

impl LiveSearch {
    pub fn new(method: Method, params: SearchParams) -> LiveSearch {
        LiveSearch {
            warnings: Vec::new(),
            method,
            params,
            scorer: None,
            started: Instant::now(),
            done: 0,
            total: 0,
            points: None,
            candidates: None,
            caps: Vec::new(),
            curve: Vec::new(),
            best: None,
            current: None,
            estimate: None,
            error: None,
            cancelled: false,
            seconds: None,
            caption: "Preparing the mask and the points…".into(),
            steps: 0,
            grid: None,
            paths: Vec::new(),
            region: None,
        }
    }

    pub fn is_finished(&self) -> bool {
        self.seconds.is_some()
    }

    /// Directions per second so far.
    pub fn rate(&self) -> f64 {
        let t = self.seconds.unwrap_or_else(|| self.started.elapsed().as_secs_f64());
        if t > 0.0 {
            self.done as f64 / t
        } else {
            0.0
        }
    }

    /// Seconds left at the current rate.
    pub fn eta(&self) -> Option<f64> {
        let rate = self.rate();
        (rate > 0.0 && self.total > self.done && !self.is_finished()).then(|| (self.total - self.done) as f64 / rate)
    }

    fn offer_best(&mut self, light: DVec3, counts: Counts) {
        if self.best.is_none_or(|(_, b)| counts.beats(&b)) {
            self.best = Some((light, counts));
        }
    }

    pub fn apply(&mut self, message: Message) {
        match message {
            Message::Started { scorer, total } => {
                self.scorer = Some(scorer);
                self.total = total;
            }
            Message::Points { a, b } => {
                self.points = Some((a.len(), b.len()));
                self.caption = format!(
                    "Object points A: {} (vertices, edge midpoints, centroids). Shadow points B: {} mask pixels \
                     back-projected onto the marker plane. Each pair (a, b) gives a candidate light a − b.",
                    a.len(),
                    b.len()
                );
                self.steps += 1;
            }
            Message::Progress { done, total } => {
                self.done = done;
                self.total = total;
                if self.candidates.is_none() {
                    self.caption = format!("Scoring candidate directions: {done} of {total}.");
                }
            }
            Message::Candidates { directions, counts, best } => {
                let ious: Vec<f64> = counts.iter().map(|c| c.iou()).collect();
                let light = directions[best];
                self.offer_best(light, counts[best]);
                self.current = Some(light);
                self.curve.push([directions.len() as f64, counts[best].iou()]);
                let (az, el) = azimuth_elevation_deg(light);
                self.caption = format!(
                    "Scored all {} candidates. The best, IoU {:.4} at azimuth {az:.2}°, elevation {el:.2}°, is the \
                     initial estimate; the refinement caps are centered on it.",
                    directions.len(),
                    counts[best].iou()
                );
                self.candidates = Some(CandidateSummary { count: directions.len(), directions, ious, best });
                self.steps += 1;
            }
            Message::Cap(data) => {
                let best = data.best;
                let (light, counts) = (data.samples[best], data.counts[best]);
                self.offer_best(light, counts);
                self.current = Some(light);
                let spent = self.curve.last().map_or(0.0, |p| p[0]) + data.samples.len() as f64;
                let so_far = self.best.map_or(0.0, |(_, c)| c.iou());
                self.curve.push([spent, so_far]);
                self.caption = format!(
                    "Cap {} of {}: {} × {} = {} samples within {:.4}° of its center; best IoU {:.4}. The sector \
                     descent now looks for the region of highest mean IoU.",
                    data.cap + 1,
                    self.params.r,
                    data.m,
                    data.n,
                    data.samples.len(),
                    data.alpha_rad.to_degrees(),
                    counts.iou()
                );
                self.caps.push(CapPlot::new(data));
                self.steps += 1;
            }
            Message::Sector { cap, level, sector } => {
                if let Some(plot) = self.caps.iter_mut().find(|p| p.data.cap == cap) {
                    plot.sectors.push(sector);
                }
                let s = sector.sector;
                self.caption = format!(
                    "Cap {}, descent level {}: kept rings {}–{} and columns {}–{} (mean IoU {:.4}) of the four \
                     quadrants.",
                    cap + 1,
                    level + 1,
                    s.phi.0 + 1,
                    s.phi.1,
                    s.theta.0 + 1,
                    s.theta.1,
                    sector.mean_iou
                );
                self.steps += 1;
            }
            Message::Grid { samples, scores, best } => {
                let (az, el) = azimuth_elevation_deg(samples[best]);
                self.caption = format!(
                    "Global stage: {} directions spread over the whole sky; the best, IoU {:.4} at azimuth {az:.2}°, \
                     elevation {el:.2}°, seeds the optimizer with the best candidates, so no first cap can trap it.",
                    samples.len(),
                    scores[best]
                );
                self.grid = Some(CandidateSummary { count: samples.len(), directions: samples, ious: scores, best });
                self.steps += 1;
            }
            Message::LocalStep { seed, step, light } => {
                if self.paths.len() <= seed {
                    self.paths.resize(seed + 1, Vec::new());
                }
                self.paths[seed].push(light);
                self.current = Some(light);
                let (az, el) = azimuth_elevation_deg(light);
                self.caption = format!(
                    "Local optimizer from start {}: step {step}, at azimuth {az:.4}°, elevation {el:.4}°, on the \
                     continuous (fractional-coverage) IoU.",
                    seed + 1
                );
                self.steps += 1;
            }
            Message::Region(region) => {
                self.caption = format!(
                    "Near-best region: every direction within {:.5} of the best score lies within {:.4}° of the \
                     answer.",
                    region.tolerance, region.radius_deg
                );
                self.region = Some(region);
                self.steps += 1;
            }
            Message::Finished { outcome, cancelled, seconds } => {
                self.seconds = Some(seconds);
                // Methods plan differently; at the end the total is what was done.
                if !cancelled {
                    self.total = self.done.max(outcome.as_ref().map_or(0, |e| e.evaluations));
                    self.done = self.total;
                }
                self.cancelled = cancelled;
                match outcome {
                    Ok(estimate) => {
                        let light = estimate.result.light;
                        self.current = Some(light);
                        let (az, el) = azimuth_elevation_deg(light);
                        self.caption = format!(
                            "Done: light at azimuth {az:.3}°, elevation {el:.3}°, IoU {:.5}, after {} evaluations in \
                             {seconds:.2} s.",
                            estimate.result.counts.iou(),
                            estimate.evaluations
                        );
                        let final_point = [estimate.evaluations as f64, estimate.result.counts.iou()];
                        if self.curve.last().is_none_or(|p| *p != final_point) {
                            self.curve.push(final_point);
                        }
                        self.estimate = Some(estimate);
                    }
                    Err(e) if cancelled => {
                        self.caption = "Cancelled.".into();
                        self.error = Some(e);
                    }
                    Err(e) => {
                        self.caption = format!("The search failed: {e}");
                        self.error = Some(e);
                    }
                }
            }
        }
    }
}

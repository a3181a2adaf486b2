//! The thesis's method exactly (`--method thesis`, docs/conventions.md): the best candidate, then r cap
//! samplings, each followed by a sector descent of max(s, 1) levels that picks the next cap;
//! the result is the best sample of the last cap.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use super::candidates::candidate_directions;
use super::cap::{cap_samples, descend, next_cap, ChosenSector, IntegralImage};
use super::{Observer, SearchEvent, SearchParams};
use crate::shadow::{best_index, Counts, Scorer};
use crate::{Error, Result};

/// Directions per batch handed to the scorer: large enough for parallel scoring and a GPU
/// dispatch, small enough for live progress and a prompt cancel.
const BATCH: usize = 16_384;

/// A direction and its counts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScoredLight {
    pub light: DVec3,
    pub counts: Counts,
}

/// One refinement cap, as summarized in the result and trace.
#[derive(Debug, Clone, Serialize)]
pub struct CapReport {
    pub center: DVec3,
    pub alpha_deg: f64,
    pub best: ScoredLight,
    pub sectors: Vec<ChosenSector>,
    /// The center and radius the descent chose for the next cap.
    pub next_center: DVec3,
    pub next_alpha_deg: f64,
}

/// The outcome of a search.
#[derive(Debug, Clone, Serialize)]
pub struct Estimate {
    pub result: ScoredLight,
    pub initial: ScoredLight,
    pub caps: Vec<CapReport>,
    pub candidates: usize,
    pub evaluations: u64,
    pub seconds_candidates: f64,
    pub seconds_refine: f64,
    /// The near-best region (umbra's method; `None` for the thesis's).
    pub uncertainty: Option<super::uncertainty::Uncertainty>,
}

/// Quadrant splits per descent. The thesis text: "We partition the cap in sectors and pick the
/// one whose IoU integration per unit area is the highest. The sector is subdivided a number of
/// times equal to parameter s" — the partition, then s subdivision levels, at least one
/// (s = 0 behaves as s = 1, docs/conventions.md). Measured on exact masks (tests/recovery.rs) this
/// reading reproduces Table 4 (mean 0.39° against the thesis's 0.407°, max 1.40° against
/// 1.404°); s splits in all gave a mean of 0.55° and a max of 2.0°.
pub fn descent_splits(s: u32) -> usize {
    1 + s.max(1) as usize
}

/// The best sample with z > 0 (highest IoU, first in scan order on ties).
fn best_above_plane(samples: &[DVec3], counts: &[Counts]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, c) in counts.iter().enumerate() {
        if samples[i].z > 0.0 && best.is_none_or(|b| c.beats(&counts[b])) {
            best = Some(i);
        }
    }
    best
}

/// Scores `directions` in batches, reporting progress and honoring `cancel` between batches.
fn score_all(
    scorer: &dyn Scorer,
    directions: &[DVec3],
    done: &mut u64,
    total: u64,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Vec<Counts>> {
    let mut counts = Vec::with_capacity(directions.len());
    for chunk in directions.chunks(BATCH) {
        if cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        counts.extend(scorer.score_batch(chunk)?);
        *done += chunk.len() as u64;
        observe(&SearchEvent::Progress { done: *done, total });
    }
    Ok(counts)
}

/// Runs the thesis's method on object points `a` and shadow points `b`.
pub fn estimate_thesis(
    scorer: &dyn Scorer,
    a: &[DVec3],
    b: &[DVec3],
    params: &SearchParams,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    let started = Instant::now();
    observe(&SearchEvent::Points { a, b });
    let directions = candidate_directions(a, b);
    let total = directions.len() as u64 + params.refine_evaluations();
    let mut done = 0u64;
    let counts = score_all(scorer, &directions, &mut done, total, cancel, observe)?;
    let Some(best) = best_index(&counts) else {
        // No candidate points up: B is empty or the object has no point above the plane.
        return Err(Error::input(
            "object",
            "object",
            "no candidate light direction: no object point lies above a shadow point",
        ));
    };
    observe(&SearchEvent::Candidates { directions: &directions, counts: &counts, best });
    let initial = ScoredLight { light: directions[best], counts: counts[best] };
    let seconds_candidates = started.elapsed().as_secs_f64();

    let refine_started = Instant::now();
    let (m, n) = (params.m as usize, params.n as usize);
    let splits = descent_splits(params.s);
    let mut center = initial.light;
    let mut alpha = params.alpha_deg.to_radians();
    let mut result = initial;
    let mut caps = Vec::with_capacity(params.r as usize);
    // Algorithm 2 prints its recursion test inverted ("if r > 0 return"); the intent, and what
    // this loop does, is r samplings.
    for cap in 0..params.r as usize {
        let samples = cap_samples(center, alpha, m, n);
        let counts = score_all(scorer, &samples, &mut done, total, cancel, observe)?;
        // Samples at or below the horizon cast no shadow and are no light; a cap wide enough to
        // hold only such samples keeps the previous result.
        let best = best_above_plane(&samples, &counts);
        observe(&SearchEvent::CapScored {
            cap,
            center,
            alpha_rad: alpha,
            m,
            n,
            samples: &samples,
            counts: &counts,
            best: best.unwrap_or(0),
        });
        let ious: Vec<f64> = counts.iter().map(Counts::iou).collect();
        let table = IntegralImage::new(&ious, m, n);
        let sectors = descend(&table, splits);
        for (level, sector) in sectors.iter().enumerate() {
            observe(&SearchEvent::SectorChosen { cap, level, sector: *sector });
        }
        let last = sectors.last().map(|c| c.sector).unwrap_or(super::cap::Sector { phi: (0, m), theta: (0, n) });
        let (next_center, next_alpha) = next_cap(&samples, center, alpha, m, n, last);
        // The result is the best sample of the last cap, even when it scores below the
        // initial estimate (thesis text and tables); the early stop is off.
        if let Some(best) = best {
            result = ScoredLight { light: samples[best], counts: counts[best] };
        }
        caps.push(CapReport {
            center,
            alpha_deg: alpha.to_degrees(),
            best: result,
            sectors,
            next_center,
            next_alpha_deg: next_alpha.to_degrees(),
        });
        center = next_center;
        alpha = next_alpha;
    }
    Ok(Estimate {
        result,
        initial,
        caps,
        candidates: directions.len(),
        evaluations: done,
        seconds_candidates,
        seconds_refine: refine_started.elapsed().as_secs_f64(),
        uncertainty: None,
    })
}

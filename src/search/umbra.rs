//! umbra's own method (`--method umbra`, the default): the thesis's candidates, a global stage
//! over the whole upper hemisphere that the first cap cannot trap, and a continuous local
//! optimizer (Nelder–Mead on the sphere's tangent plane) on the fractional-coverage IoU of
//! `shadow::SoftScorer`; then the near-best region as the answer's uncertainty.
//!
//! One objective serves one view, several views of the same light (each with its own pose and
//! mask; scores averaged) and several masks of one view (an ensemble; the median score, so one
//! bad mask out of three or more cannot pull the answer).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use super::candidates::candidate_directions;
use super::uncertainty::{chart_direction, near_best_region};
use super::{Estimate, Observer, ScoredLight, SearchEvent};
use crate::base::angle_between;
use crate::shadow::{best_index, Counts, Scorer, SoftScorer};
use crate::{Error, Result};

/// How the scores of several views or masks combine into one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum Combine {
    /// The mean: views of one light, all trusted.
    #[default]
    Mean,
    /// The median: an ensemble of masks, robust to a minority of bad ones.
    Median,
}

/// umbra's method's options (the thesis's α, r, s, m, n do not apply to it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UmbraOptions {
    /// Directions of the global stage, spread evenly over the hemisphere above 1° elevation.
    pub grid: usize,
    /// Most candidates scored per view: B is thinned evenly (every k-th shadow point) beyond
    /// |A| · |B| = this. The candidates only seed the local stage beside the global one, and
    /// objects with many points (spheres, glTF) would otherwise spend most of the time here.
    pub max_candidates: usize,
    /// Starts of the local optimizer: the best candidate and the best separated grid maxima.
    pub seeds: usize,
    /// The uncertainty region holds directions scoring ≥ best − (tolerance_min +
    /// tolerance_gap · (1 − best)): the gap to a perfect score measures how much of the score
    /// is quantization and mask error.
    pub tolerance_min: f64,
    pub tolerance_gap: f64,
    /// Score the estimator's gray confidence instead of the thresholded mask.
    pub confidence: bool,
    /// How several views or masks combine.
    pub combine: Combine,
    /// After the local optimizer, move to the center of the plateau of the highest integer
    /// IoU around it (two zooming caps of `plateau_samples` directions each).
    pub plateau: bool,
    pub plateau_samples: (usize, usize),
}

impl Default for UmbraOptions {
    fn default() -> Self {
        UmbraOptions {
            grid: 8192,
            max_candidates: 65_536,
            seeds: 4,
            tolerance_min: 1e-4,
            tolerance_gap: 0.1,
            confidence: false,
            combine: Combine::Mean,
            plateau: true,
            plateau_samples: (64, 256),
        }
    }
}

/// One view (or one mask of a view) of the light.
pub struct UmbraView<'a> {
    /// The integer scorer of the thesis's mask M (candidates, global stage, the result's counts).
    pub scorer: &'a dyn Scorer,
    /// The continuous scorer of umbra's mask.
    pub soft: &'a SoftScorer,
    /// Object points A and shadow points B.
    pub a: &'a [DVec3],
    pub b: &'a [DVec3],
}

/// The combined continuous score of a direction (−1 below the horizon).
fn combined(views: &[UmbraView], combine: Combine, v: DVec3) -> f64 {
    if !(v.is_finite() && v.z > 1e-9) {
        return -1.0;
    }
    let mut s: Vec<f64> = views.iter().map(|w| w.soft.score(v).iou()).collect();
    reduce(&mut s, combine)
}

fn reduce(s: &mut [f64], combine: Combine) -> f64 {
    if s.is_empty() {
        return 0.0;
    }
    match combine {
        Combine::Mean => s.iter().sum::<f64>() / s.len() as f64,
        Combine::Median => {
            s.sort_unstable_by(f64::total_cmp);
            let n = s.len();
            if n % 2 == 1 {
                s[n / 2]
            } else {
                0.5 * (s[n / 2 - 1] + s[n / 2])
            }
        }
    }
}

/// `n` directions spread evenly (Fibonacci lattice) over the hemisphere above `min_el`.
pub fn hemisphere_grid(n: usize, min_el: f64) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let z0 = min_el.sin();
    (0..n)
        .map(|k| {
            let z = z0 + (1.0 - z0) * (k as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let t = golden * k as f64;
            DVec3::new(r * t.cos(), r * t.sin(), z)
        })
        .collect()
}

/// Nelder–Mead maximizing `f` over the tangent chart of `start`; returns the best direction,
/// its score, the evaluations and the best point after each iteration.
fn nelder_mead(
    f: &dyn Fn(DVec3) -> f64,
    start: DVec3,
    step: f64,
    tol: f64,
    max_evals: usize,
) -> (DVec3, f64, u64, Vec<DVec3>) {
    let at = |u: DVec2| chart_direction(start, u);
    let evals = std::cell::Cell::new(0u64);
    let eval = |u: DVec2| {
        evals.set(evals.get() + 1);
        -f(at(u))
    };
    let mut simplex = [DVec2::ZERO, DVec2::new(step, 0.0), DVec2::new(0.0, step)];
    let mut values = [eval(simplex[0]), eval(simplex[1]), eval(simplex[2])];
    let mut path = Vec::new();
    loop {
        // Order best (lowest) first.
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        simplex = idx.map(|i| simplex[i]);
        values = idx.map(|i| values[i]);
        path.push(at(simplex[0]));
        let size = (simplex[1] - simplex[0]).length().max((simplex[2] - simplex[0]).length());
        if size < tol || evals.get() as usize >= max_evals {
            break;
        }
        let centroid = (simplex[0] + simplex[1]) * 0.5;
        let reflected = centroid + (centroid - simplex[2]);
        let fr = eval(reflected);
        if fr < values[0] {
            let expanded = centroid + (centroid - simplex[2]) * 2.0;
            let fe = eval(expanded);
            if fe < fr {
                (simplex[2], values[2]) = (expanded, fe);
            } else {
                (simplex[2], values[2]) = (reflected, fr);
            }
        } else if fr < values[1] {
            (simplex[2], values[2]) = (reflected, fr);
        } else {
            let (towards, ft) = if fr < values[2] { (reflected, fr) } else { (simplex[2], values[2]) };
            let contracted = centroid + (towards - centroid) * 0.5;
            let fc = eval(contracted);
            if fc < ft {
                (simplex[2], values[2]) = (contracted, fc);
            } else {
                for k in 1..3 {
                    simplex[k] = simplex[0] + (simplex[k] - simplex[0]) * 0.5;
                    values[k] = eval(simplex[k]);
                }
            }
        }
    }
    (at(simplex[0]), -values[0], evals.get(), path)
}

/// Local optimization from `seed`: Nelder–Mead restarted at its own answer with a smaller
/// simplex until a restart gains nothing (a simplex can collapse on a kink of the
/// piecewise-linear score).
/// The continuous score's local optimum from `seed` (Nelder–Mead with a first step of `step`
/// radians, restarted on its own answer): the direction, its score and the evaluations spent.
pub fn local_optimum(f: &(dyn Fn(DVec3) -> f64 + Sync), seed: DVec3, step: f64) -> (DVec3, f64, u64) {
    let (v, s, e, _) = optimize(f, seed, step);
    (v, s, e)
}

fn optimize(f: &(dyn Fn(DVec3) -> f64 + Sync), seed: DVec3, step: f64) -> (DVec3, f64, u64, Vec<DVec3>) {
    let (mut best, mut value, mut evals, mut path) = nelder_mead(f, seed, step, 1e-7, 400);
    let mut step = step * 0.05;
    for _ in 0..4 {
        let (v, s, e, p) = nelder_mead(f, best, step.max(2e-5), 1e-7, 200);
        evals += e;
        path.extend(p);
        if s > value + 1e-12 {
            best = v;
            value = s;
        } else {
            break;
        }
        step *= 0.2;
    }
    (best, value, evals, path)
}

/// The center of the plateau of the highest combined integer IoU in the cap of opening
/// `alpha` around `center` (the center itself included): the area-weighted mean of the samples
/// that reach the highest score, and the largest angle from it to one of them.
fn plateau_center(
    views: &[UmbraView],
    combine: Combine,
    center: DVec3,
    alpha: f64,
    m: usize,
    n: usize,
) -> Result<(DVec3, f64, u64)> {
    let mut samples = super::cap::cap_samples(center, alpha, m, n);
    samples.push(center);
    let per_view: Vec<Vec<Counts>> = views.iter().map(|v| v.scorer.score_batch(&samples)).collect::<Result<_>>()?;
    let scores: Vec<f64> = (0..samples.len())
        .map(|k| {
            let mut s: Vec<f64> = per_view.iter().map(|c| c[k].iou()).collect();
            reduce(&mut s, combine)
        })
        .collect();
    let top = scores.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mut sum = DVec3::ZERO;
    for (k, v) in samples.iter().enumerate() {
        if scores[k] >= top - 1e-12 && v.z > 0.0 {
            // Rings are equally spaced in φ with n samples each: a sample stands for an area
            // proportional to sin φ (the center for the innermost half ring).
            let phi =
                if k + 1 == samples.len() { 0.25 * alpha / m as f64 } else { alpha * (k / n + 1) as f64 / m as f64 };
            sum += *v * phi.sin();
        }
    }
    let mid = if sum.length() > 0.0 { sum.normalize() } else { center };
    let radius = samples
        .iter()
        .zip(&scores)
        .filter(|(_, &s)| s >= top - 1e-12)
        .map(|(v, _)| angle_between(*v, mid))
        .fold(0.0, f64::max);
    Ok((mid, radius, (samples.len() * views.len()) as u64))
}

/// `light` moved to the centre of its plateau of highest integer IoU: two zooming caps of
/// `options.plateau_samples`, the first 0.2° wide, the second three times the first plateau's
/// radius. Returns the centre and the evaluations spent.
fn plateau_refined(
    views: &[UmbraView],
    options: &UmbraOptions,
    mut light: DVec3,
    cancel: &AtomicBool,
) -> Result<(DVec3, u64)> {
    let (m, n) = options.plateau_samples;
    let mut alpha = 0.2f64.to_radians();
    let mut evaluations = 0;
    for _ in 0..2 {
        if cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let (center, radius, evals) = plateau_center(views, options.combine, light, alpha, m.max(1), n.max(1))?;
        evaluations += evals;
        light = center;
        alpha = (3.0 * radius).max(alpha / 20.0);
    }
    Ok((light, evaluations))
}

/// Runs umbra's method on one or more views (the first is the reference for the candidates,
/// the initial estimate and the result's integer counts).
pub fn estimate_umbra(
    views: &[UmbraView],
    options: &UmbraOptions,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    let started = Instant::now();
    let Some(first) = views.first() else {
        return Err(Error::input("command line", "views", "no view to estimate from"));
    };
    let thin = |v: &UmbraView| -> Vec<DVec3> {
        let pairs = v.a.len().max(1) * v.b.len();
        let stride = pairs.div_ceil(options.max_candidates.max(1)).max(1);
        v.b.iter().step_by(stride).copied().collect()
    };
    let thinned: Vec<Vec<DVec3>> = views.iter().map(thin).collect();
    observe(&SearchEvent::Points { a: first.a, b: &thinned[0] });
    // Candidates of every view; the first view's best is the initial estimate.
    let mut seeds: Vec<DVec3> = Vec::new();
    let mut initial = None;
    let mut evaluations = 0u64;
    let mut candidates = 0usize;
    let grid = hemisphere_grid(options.grid, 1f64.to_radians());
    for (k, view) in views.iter().enumerate() {
        let directions = candidate_directions(view.a, &thinned[k]);
        let mut counts = Vec::with_capacity(directions.len());
        for chunk in directions.chunks(16_384) {
            if cancel.load(Ordering::Relaxed) {
                return Err(Error::Cancelled);
            }
            counts.extend(view.scorer.score_batch(chunk)?);
            evaluations += chunk.len() as u64;
            observe(&SearchEvent::Progress {
                done: evaluations,
                total: evaluations + (directions.len() - counts.len()) as u64 + grid.len() as u64,
            });
        }
        candidates += directions.len();
        if let Some(best) = best_index(&counts) {
            if k == 0 {
                observe(&SearchEvent::Candidates { directions: &directions, counts: &counts, best });
                initial = Some(ScoredLight { light: directions[best], counts: counts[best] });
            }
            seeds.push(directions[best]);
        }
    }
    let Some(initial) = initial else {
        return Err(Error::input(
            "object",
            "object",
            "no candidate light direction: no object point lies above a shadow point",
        ));
    };
    let seconds_candidates = started.elapsed().as_secs_f64();
    let refine_started = Instant::now();

    // Global stage: the integer IoU over the hemisphere, combined over views.
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let per_view: Vec<Vec<Counts>> = views.iter().map(|v| v.scorer.score_batch(&grid)).collect::<Result<_>>()?;
    evaluations += (grid.len() * views.len()) as u64;
    let grid_scores: Vec<f64> = (0..grid.len())
        .map(|g| {
            let mut s: Vec<f64> = per_view.iter().map(|c| c[g].iou()).collect();
            reduce(&mut s, options.combine)
        })
        .collect();
    let mut order: Vec<usize> = (0..grid.len()).collect();
    order.sort_by(|&a, &b| grid_scores[b].total_cmp(&grid_scores[a]).then(a.cmp(&b)));
    observe(&SearchEvent::Grid { samples: &grid, scores: &grid_scores, best: order[0] });
    observe(&SearchEvent::Progress { done: evaluations, total: evaluations });
    // Grid spacing: about sqrt(2π / n) radians; maxima closer than a few spacings are one basin.
    let spacing = (std::f64::consts::TAU / grid.len().max(1) as f64).sqrt();
    let mut picked: Vec<DVec3> = Vec::new();
    for &g in &order {
        if picked.len() >= options.seeds.saturating_sub(1).max(1) {
            break;
        }
        if picked.iter().all(|p| angle_between(*p, grid[g]) > 4.0 * spacing) {
            picked.push(grid[g]);
        }
    }
    seeds.extend(picked);

    // Local stage from every seed (in parallel), on the continuous score.
    let combine = options.combine;
    let f = |v: DVec3| combined(views, combine, v);
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let runs: Vec<(DVec3, f64, u64, Vec<DVec3>)> =
        seeds.par_iter().map(|s| optimize(&f, *s, (2.0 * spacing).max(0.2f64.to_radians()))).collect();
    let mut best = 0;
    for (k, run) in runs.iter().enumerate() {
        evaluations += run.2;
        if run.1 > runs[best].1 {
            best = k;
        }
        for (step, light) in run.3.iter().enumerate() {
            observe(&SearchEvent::LocalStep { seed: k, step, light: *light });
        }
    }
    let (mut light, mut score) = (runs[best].0, runs[best].1);
    if options.plateau {
        let (center, evals) = plateau_refined(views, options, light, cancel)?;
        evaluations += evals;
        light = center;
        score = f(light);
    }

    // Never worse than the initial estimate on the method's own score (the optimizer and the
    // plateau centre can only move away from it when that pays).
    let initial_score = f(initial.light);
    if initial_score > score {
        (light, score) = (initial.light, initial_score);
    }
    evaluations += 1;

    // The near-best region.
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let tolerance = options.tolerance_min + options.tolerance_gap * (1.0 - score).max(0.0);
    let region = near_best_region(&f, light, score, tolerance);
    evaluations += region.evaluations;
    observe(&SearchEvent::Region { region: &region });
    let counts = first.scorer.score_batch(&[light])?[0];
    evaluations += 1;
    Ok(Estimate {
        result: ScoredLight { light, counts },
        initial,
        caps: Vec::new(),
        candidates,
        evaluations,
        seconds_candidates,
        seconds_refine: refine_started.elapsed().as_secs_f64(),
        uncertainty: Some(region),
    })
}

/// umbra's method warm-started at `seed` (a video's predicted light): no candidates and no
/// global stage, the local optimizer from the seed with a first step of `step` radians, then
/// the plateau centre as in [`estimate_umbra`]; no near-best region (`uncertainty` is None). The initial estimate
/// is the seed itself, so the answer is never worse than the prediction on the method's score.
/// For frames whose light is known to be near the seed; a caller that doubts it runs
/// [`estimate_umbra`].
pub fn estimate_umbra_from(
    views: &[UmbraView],
    options: &UmbraOptions,
    seed: DVec3,
    step: f64,
    cancel: &AtomicBool,
) -> Result<Estimate> {
    let started = Instant::now();
    let Some(first) = views.first() else {
        return Err(Error::input("command line", "views", "no view to estimate from"));
    };
    if !(seed.is_finite() && seed.z > 1e-9) {
        return Err(Error::input("command line", "seed", "the warm start lies below the horizon"));
    }
    let seed = seed.normalize();
    let combine = options.combine;
    let f = |v: DVec3| combined(views, combine, v);
    let initial = ScoredLight { light: seed, counts: first.scorer.score_batch(&[seed])?[0] };
    // The simplex stops at a hundred-thousandth of a degree's size (2e-7 rad), a fraction of
    // what a frame's pixels can tell, with one restart on its answer.
    let (mut light, mut score, mut evaluations, _) = nelder_mead(&f, seed, step, 2e-7, WARM_MAX_EVALS);
    let (again, again_score, more, _) = nelder_mead(&f, light, (step * 0.05).max(2e-5), 2e-7, WARM_MAX_EVALS / 2);
    evaluations += more + 1;
    if again_score > score {
        (light, score) = (again, again_score);
    }
    if options.plateau {
        let (center, evals) = plateau_refined(views, options, light, cancel)?;
        evaluations += evals;
        light = center;
        score = f(light);
    }
    // Never worse than the prediction on the method's own score.
    if f(seed) > score {
        light = seed;
    }
    evaluations += 2;
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let counts = first.scorer.score_batch(&[light])?[0];
    evaluations += 1;
    // No near-best region: a stream's frame takes its bound's own (`pipeline::run_warm`).
    Ok(Estimate {
        result: ScoredLight { light, counts },
        initial,
        caps: Vec::new(),
        candidates: 0,
        evaluations,
        seconds_candidates: 0.0,
        seconds_refine: started.elapsed().as_secs_f64(),
        uncertainty: None,
    })
}

/// The warm start's simplex stops after this many evaluations (its restart after half as many).
const WARM_MAX_EVALS: usize = 200;

//! Scoring the candidates once per scene, so every configuration of an ablation or a sweep
//! reuses them.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use glam::DVec3;

use crate::pipeline::{self, Prepared};
use crate::search::candidates::candidate_directions;
use crate::search::Method;
use crate::search::{Estimate, Observer, SearchParams};
use crate::shadow::{best_index, Counts, Scorer};
use crate::{Error, Result};

/// The candidates of one scene, scored once so that every configuration of an ablation or a
/// sweep reuses them: they do not depend on α, r, s, m or n (thesis 4.2.1).
///
/// The thesis's method hands the scorer the candidates first, in order, and keeps only the best
/// of them, so the memo keeps only what that needs: per candidate a 64-bit digest of its
/// direction (to recognize the sequence), and the best candidate's index and counts (a sphere's
/// scene has tens of millions of candidates; a full memo would take gigabytes).
pub struct CandidateMemo {
    digests: Vec<u64>,
    best: usize,
    best_counts: Counts,
    /// What every other candidate answers: an empty shadow's counts (IoU 0, never a best).
    other: Counts,
}

pub(super) fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub(super) fn direction_digest(v: DVec3) -> u64 {
    mix(v.x.to_bits() ^ mix(v.y.to_bits() ^ mix(v.z.to_bits() ^ 0x9E37_79B9_7F4A_7C15)))
}

impl CandidateMemo {
    /// Scores the scene's candidates once with `scorer`.
    pub fn new(
        prepared: &Prepared,
        scorer: &dyn Scorer,
        cancel: &AtomicBool,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<CandidateMemo> {
        let directions = candidate_directions(&prepared.a, &prepared.b);
        let total = directions.len() as u64;
        let mut counts = Vec::with_capacity(directions.len());
        let mut done = 0u64;
        for chunk in directions.chunks(16_384) {
            if cancel.load(Ordering::Relaxed) {
                return Err(Error::Cancelled);
            }
            counts.extend(scorer.score_batch(chunk)?);
            done += chunk.len() as u64;
            progress(done, total);
        }
        let best = best_index(&counts).unwrap_or(0);
        Ok(CandidateMemo {
            digests: directions.iter().map(|d| direction_digest(*d)).collect(),
            best,
            best_counts: counts.get(best).copied().unwrap_or_default(),
            other: Counts { tp: 0, fp: 0, fn_: prepared.scorer.mask_pixels().max(1) },
        })
    }
}

/// A scorer that answers the scene's candidate sequence from a `CandidateMemo` and passes
/// everything else on. Candidates other than the best answer IoU 0 (with a non-empty union,
/// so the exact comparison `Counts::beats` ranks them below any IoU > 0): the search then
/// picks the same initial estimate with the same counts, first on ties. Observers of the
/// `Candidates` event see those stand-in counts; the experiments record only the result.
pub struct MemoScorer<'a> {
    pub inner: &'a dyn Scorer,
    pub memo: &'a CandidateMemo,
    /// How far into the candidate sequence the search has come.
    cursor: AtomicUsize,
}

impl<'a> MemoScorer<'a> {
    pub fn new(inner: &'a dyn Scorer, memo: &'a CandidateMemo) -> MemoScorer<'a> {
        MemoScorer { inner, memo, cursor: AtomicUsize::new(0) }
    }
}

impl Scorer for MemoScorer<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn score_batch(&self, directions: &[DVec3]) -> Result<Vec<Counts>> {
        let start = self.cursor.load(Ordering::Relaxed);
        let known = self.memo.digests.get(start..start + directions.len());
        if let Some(known) = known {
            if directions.iter().zip(known).all(|(d, k)| direction_digest(*d) == *k) {
                self.cursor.store(start + directions.len(), Ordering::Relaxed);
                return Ok((start..start + directions.len())
                    .map(|i| if i == self.memo.best { self.memo.best_counts } else { self.memo.other })
                    .collect());
            }
        }
        self.inner.score_batch(directions)
    }
}

/// The search of `method` with `scorer` (pipeline::run with a scorer of the caller's choice)
/// and umbra's default options.
pub fn search(
    prepared: &Prepared,
    scorer: &dyn Scorer,
    method: Method,
    params: &SearchParams,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    search_with(prepared, scorer, method, params, &crate::search::UmbraOptions::default(), cancel, observe)
}

/// `search` with umbra's options (the plan's `--confidence`, `--tolerance-gap`).
pub fn search_with(
    prepared: &Prepared,
    scorer: &dyn Scorer,
    method: Method,
    params: &SearchParams,
    umbra: &crate::search::UmbraOptions,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    pipeline::run_with(prepared, scorer, method, params, umbra, cancel, observe)
}

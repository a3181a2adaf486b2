//! Stage 3: scoring a light direction. For a direction v the visible shadow S(v) is rendered as
//! row spans of pixel centers and compared with the preprocessed mask M, giving exact integer
//! counts (TP, FP, FN) and IoU = TP / (TP + FP + FN) (docs/conventions.md, thesis eq. 4.1).
//!
//! Scoring is batched behind the `Scorer` trait so the search is one code path whatever scores
//! the directions (the CPU reference here; a GPU scorer later).

mod cpu;
mod gpu;
pub mod raster;
mod soft;

pub use cpu::CpuScorer;
pub use gpu::{GpuError, GpuScorer};
pub use soft::{SoftCounts, SoftScorer, DEFAULT_SUBROWS};

use glam::DVec3;
use serde::Serialize;

/// Pixel counts of one direction against M.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Counts {
    /// Shadow in both S(v) and M.
    pub tp: u32,
    /// In S(v), not in M.
    pub fp: u32,
    /// In M, not in S(v).
    #[serde(rename = "fn")]
    pub fn_: u32,
}

impl Counts {
    /// |S ∪ M|.
    pub fn union(&self) -> u64 {
        self.tp as u64 + self.fp as u64 + self.fn_ as u64
    }

    /// TP / (TP + FP + FN); 0 for an empty union (M is never empty after preprocessing).
    pub fn iou(&self) -> f64 {
        let u = self.union();
        if u == 0 {
            0.0
        } else {
            self.tp as f64 / u as f64
        }
    }

    /// Strictly higher IoU than `other`, compared exactly in integers (so ties are real ties
    /// and go to whichever came first in scan order).
    pub fn beats(&self, other: &Counts) -> bool {
        (self.tp as u128) * (other.union() as u128) > (other.tp as u128) * (self.union() as u128)
    }
}

/// Anything that scores many light directions at once.
pub trait Scorer: Sync {
    /// Which scorer this is, as written to the result's `params.scorer`.
    fn name(&self) -> &'static str;
    /// Counts for every direction, in order. Directions with z ≤ 0 cast no shadow on the
    /// plane's upper side and score as an empty S(v).
    /// A scorer that fails (a GPU lost mid-search) says so: a search never takes a failure's
    /// empty shadows for scores.
    fn score_batch(&self, directions: &[DVec3]) -> crate::Result<Vec<Counts>>;
}

/// The index of the best counts: highest IoU, the first one on ties.
pub fn best_index(counts: &[Counts]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, c) in counts.iter().enumerate() {
        match best {
            Some(b) if !c.beats(&counts[b]) => {}
            _ => best = Some(i),
        }
    }
    best
}

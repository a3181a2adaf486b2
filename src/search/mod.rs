//! Stage 4: the search for the light. Candidates from object and shadow points give the
//! initial estimate; the cap refinement improves it. Every step is reported as a
//! `SearchEvent`, which the CLI writes to a trace, the app draws live and tests inspect.

pub mod candidates;
pub mod cap;
pub mod presets;
mod thesis;
pub mod umbra;
pub mod uncertainty;

pub use thesis::{descent_splits, estimate_thesis, CapReport, Estimate, ScoredLight};
pub use umbra::{estimate_umbra, Combine, UmbraOptions, UmbraView};
pub use uncertainty::Uncertainty;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::shadow::Counts;

/// The search parameters (docs/conventions.md). α in degrees here, as in files and the UI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SearchParams {
    pub alpha_deg: f64,
    /// Cap samplings (0 = initial estimate only).
    pub r: u32,
    /// Subdivision levels of the sector descent per sampling (0 behaves as 1).
    pub s: u32,
    /// Rings (φ samples) per cap.
    pub m: u32,
    /// Columns (θ samples) per cap.
    pub n: u32,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams { alpha_deg: 30.0, r: 3, s: 3, m: 129, n: 513 }
    }
}

/// Most directions one cap may hold: beyond this a cap would not fit in memory comfortably
/// (each sample keeps a direction and its counts, about 40 bytes).
pub const MAX_CAP_SAMPLES: u64 = 50_000_000;

/// Most cap samplings (r). Each keeps a summary in the result and trace; past a few dozen the
/// cap has long stopped shrinking.
pub const MAX_SAMPLINGS: u32 = 1000;

/// Most subdivision levels (s). A cap of at most `MAX_CAP_SAMPLES` is down to one sample after
/// 26 levels, so deeper levels repeat the last sector; the limit keeps the trace (one entry per
/// level) and the descent bounded.
pub const MAX_DESCENT_LEVELS: u32 = 1000;

/// Most directions the refinement may score in all (r × m × n): about 8 minutes at the CPU
/// scorer's 2 million directions a second, so a mistyped parameter cannot start a search that
/// runs for days.
pub const MAX_REFINE_EVALUATIONS: u64 = 1_000_000_000;

impl SearchParams {
    /// Checks the ranges of docs/formats.md; the field names are the CLI's and the scene file's.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |field: &str, message: String| crate::Error::input("command line", field, message);
        if !(self.alpha_deg.is_finite() && self.alpha_deg > 0.0 && self.alpha_deg <= 180.0) {
            return Err(bad("--alpha-deg", format!("must be in (0°, 180°], got {}", self.alpha_deg)));
        }
        if self.m == 0 {
            return Err(bad("--m", "must be at least 1".into()));
        }
        if self.n == 0 {
            return Err(bad("--n", "must be at least 1".into()));
        }
        if self.r > MAX_SAMPLINGS {
            return Err(bad("--r", format!("must be at most {MAX_SAMPLINGS} cap samplings, got {}", self.r)));
        }
        if self.s > MAX_DESCENT_LEVELS {
            return Err(bad(
                "--s",
                format!(
                    "must be at most {MAX_DESCENT_LEVELS} subdivision levels, got {} (a cap is down to one sample \
                     after 26 levels; deeper ones change nothing)",
                    self.s
                ),
            ));
        }
        if self.m as u64 * self.n as u64 > MAX_CAP_SAMPLES {
            return Err(bad(
                "--m",
                format!(
                    "m × n = {} exceeds the limit of {MAX_CAP_SAMPLES} samples per cap",
                    self.m as u64 * self.n as u64
                ),
            ));
        }
        if self.refine_evaluations() > MAX_REFINE_EVALUATIONS {
            return Err(bad(
                "--r",
                format!(
                    "r × m × n = {} directions exceeds the limit of {MAX_REFINE_EVALUATIONS} for one search",
                    self.refine_evaluations()
                ),
            ));
        }
        Ok(())
    }

    /// Directions the search will score after the candidates.
    pub fn refine_evaluations(&self) -> u64 {
        self.r as u64 * self.m as u64 * self.n as u64
    }
}

/// What the search reports as it goes. Borrowed data: an observer that keeps it clones.
#[derive(Debug)]
pub enum SearchEvent<'a> {
    /// Object points A and shadow points B.
    Points { a: &'a [DVec3], b: &'a [DVec3] },
    /// Every candidate direction scored; `best` indexes the initial estimate.
    Candidates { directions: &'a [DVec3], counts: &'a [Counts], best: usize },
    /// A cap sampled and scored.
    CapScored {
        cap: usize,
        center: DVec3,
        alpha_rad: f64,
        m: usize,
        n: usize,
        samples: &'a [DVec3],
        counts: &'a [Counts],
        best: usize,
    },
    /// One level of the sector descent in a cap.
    SectorChosen { cap: usize, level: usize, sector: cap::ChosenSector },
    /// Directions scored so far out of the total planned.
    Progress { done: u64, total: u64 },
    /// umbra's method: the global stage's directions over the hemisphere and their (combined,
    /// integer) IoU; `best` indexes the highest.
    Grid { samples: &'a [DVec3], scores: &'a [f64], best: usize },
    /// umbra's method: the local optimizer from seed `seed` reached `light` after `step`
    /// iterations (its best vertex).
    LocalStep { seed: usize, step: usize, light: DVec3 },
    /// umbra's method: the near-best region around the answer.
    Region { region: &'a uncertainty::Uncertainty },
}

/// Receives search events; `|_| {}` ignores them.
pub type Observer<'o> = dyn FnMut(&SearchEvent) + 'o;

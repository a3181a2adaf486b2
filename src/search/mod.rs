//! Stage 4: the search for the light. Candidates from object and shadow points give the
//! initial estimate; the cap refinement improves it. Every step is reported as a
//! `SearchEvent`, which the CLI writes to a trace, the app draws live and tests inspect.

pub mod bound;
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

use crate::scene::SearchSection;
use crate::shadow::Counts;

/// Methods `--method` accepts, the default first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Method {
    /// umbra's own method (docs/methods.md, "umbra's method"): global stage, continuous score and
    /// optimizer, near-best region.
    #[default]
    Umbra,
    /// The thesis's method exactly (docs/conventions.md): the baseline.
    Thesis,
}

/// The names `--method` accepts, the default first.
pub const METHOD_NAMES: &[&str] = &["umbra", "thesis"];

impl Method {
    pub fn parse(name: &str) -> Option<Method> {
        match name {
            "thesis" => Some(Method::Thesis),
            "umbra" => Some(Method::Umbra),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Method::Thesis => "thesis",
            Method::Umbra => "umbra",
        }
    }
}

/// Checks the scene file's `[search]` (at `scene_file`): a known method and, for the parameters
/// it gives, the ranges the command line is held to. Errors name the file and `search.FIELD`.
pub fn check_section(section: &SearchSection, scene_file: &std::path::Path) -> crate::Result<()> {
    if let Some(name) = &section.method {
        if Method::parse(name).is_none() {
            return Err(crate::Error::input(
                scene_file,
                "search.method",
                format!("unknown method {name:?} (known: {})", METHOD_NAMES.join(", ")),
            ));
        }
    }
    let d = SearchParams::default();
    let cap = (section.m.unwrap_or(d.m), section.n.unwrap_or(d.n));
    check_ranges(section.alpha_deg, section.r, section.s, section.m, section.n, cap)
        .map_err(|e| crate::Error::input(scene_file, format!("search.{}", e.param), e.message))
}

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

/// A parameter outside its range: which one (its name in `[search]`) and why.
struct OutOfRange {
    param: &'static str,
    message: String,
}

/// The range checks of docs/formats.md for the parameters that are given, shared by the command
/// line and the scene file's `[search]` so both say the same. `cap` is the m × n a search would
/// use (given values or defaults).
fn check_ranges(
    alpha_deg: Option<f64>,
    r: Option<u32>,
    s: Option<u32>,
    m: Option<u32>,
    n: Option<u32>,
    cap: (u32, u32),
) -> std::result::Result<(), OutOfRange> {
    let bad = |param, message: String| Err(OutOfRange { param, message });
    if let Some(alpha) = alpha_deg.filter(|a| !(a.is_finite() && *a > 0.0 && *a <= 180.0)) {
        return bad("alpha_deg", format!("must be greater than 0 and at most 180 degrees, not {alpha}"));
    }
    for (param, value) in [("m", m), ("n", n)] {
        if value == Some(0) {
            return bad(param, "must be at least 1".into());
        }
    }
    if let Some(r) = r.filter(|&r| r > MAX_SAMPLINGS) {
        return bad("r", format!("must be at most {MAX_SAMPLINGS} cap samplings, not {r}"));
    }
    if let Some(s) = s.filter(|&s| s > MAX_DESCENT_LEVELS) {
        return bad(
            "s",
            format!(
                "must be at most {MAX_DESCENT_LEVELS} subdivision levels, not {s} (a cap is down to one sample after \
                 26 levels; deeper ones change nothing)"
            ),
        );
    }
    let samples = u64::from(cap.0) * u64::from(cap.1);
    if (m.is_some() || n.is_some()) && samples > MAX_CAP_SAMPLES {
        return bad("m", format!("m × n = {samples} exceeds the limit of {MAX_CAP_SAMPLES} samples per cap"));
    }
    Ok(())
}

impl SearchParams {
    /// The parameters `[search]` gives, the defaults of the search stage elsewhere.
    pub fn from_section(section: &SearchSection) -> SearchParams {
        let d = SearchParams::default();
        SearchParams {
            alpha_deg: section.alpha_deg.unwrap_or(d.alpha_deg),
            r: section.r.unwrap_or(d.r),
            s: section.s.unwrap_or(d.s),
            m: section.m.unwrap_or(d.m),
            n: section.n.unwrap_or(d.n),
        }
    }

    /// Checks the ranges of docs/formats.md; errors name the command-line flag.
    pub fn validate(&self) -> crate::Result<()> {
        let (a, r, s, m, n) = (self.alpha_deg, self.r, self.s, self.m, self.n);
        check_ranges(Some(a), Some(r), Some(s), Some(m), Some(n), (m, n)).map_err(|e| {
            let flag = if e.param == "alpha_deg" { "--alpha-deg".to_string() } else { format!("--{}", e.param) };
            crate::Error::input("command line", flag, e.message)
        })?;
        if self.refine_evaluations() > MAX_REFINE_EVALUATIONS {
            return Err(crate::Error::input(
                "command line",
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

//! The thesis's experiments (chapter 5) over a set of scenes: `eval` (Tables 4 and 5: per scene
//! the initial and final IoU and angle to the truth), `ablate` (Table 2, appendix A and the
//! resolution study of Table 3) and `tradeoff` (time per scene against accuracy, the presets).
//!
//! A *set* is a folder whose subfolders each hold a `scene.toml`, taken in sorted order. Every
//! experiment is a *plan*: scenes × parameter configurations, the *items*, in scene-major
//! order. Each item's outcome is one small JSON *row* file, written atomically as soon as the
//! item finishes, so an interrupted run leaves only complete rows and a re-run resumes (it
//! skips rows whose fingerprint — inputs, parameters, umbra version — still matches). The
//! reports (Markdown, CSV, JSON, charts) are always built from the rows as read back from
//! disk, by the same function for a single run and for `umbra merge` of shards: so shards
//! merged give exactly the reports of one run.
//!
//! A scene that fails (bad file, empty mask) is a row with its error, not a failed command.
//!
//! Scenes run one after another: the scorer already spreads each batch of directions over all
//! cores (rayon), and the per-scene time is the estimate's own wall time only when nothing else
//! competes for the cores.

pub mod ablate;
pub mod calibrate;
pub mod charts;
pub mod compare;
pub mod coverage;
pub mod eval;
pub mod heatmap;
pub mod masks;
pub mod merge;
pub mod report;
pub mod shard;
pub mod tradeoff;

mod fingerprint;
mod memo;
mod plan;
mod rows;
mod run;
mod set;
mod shadow_check;

pub use fingerprint::Fnv;
pub use memo::{search, search_with, CandidateMemo, MemoScorer};
pub use plan::{config_key, read_plan, AblateSpec, ConfigSpec, Kind, Plan, TradeoffSpec};
pub use rows::{load_complete_rows, load_rows, read_row, write_json, Outcome, Row, RowWarning, ShadowCheck};
pub use run::{run_plan, Progress, RunCounts, RunOptions};
pub use set::{SceneSet, SetScene};
pub use shadow_check::{foreground, shadow_check};
pub use shard::Shard;
// For the rooms of this module (they `use super::*`): helpers that are not part of its API.
use fingerprint::{item_fingerprint, scene_digest};
use shadow_check::check_truth_shadow;

/// Version of the plan and row files.
pub const SCHEMA: u32 = 1;

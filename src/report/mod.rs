//! Stage 5: what an estimate leaves behind: the result file (docs/formats.md), the trace of every
//! stage, and the overlay PNG. All files are written atomically.

pub mod marker_sheet;
pub mod overlay;
pub mod result;
pub mod trace;

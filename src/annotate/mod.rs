//! Stage 3: the light from what a person clicks in a frame, with the uncertainty the clicks
//! leave. Unlike the search (which scores shadows against a mask), these constructions need
//! only the camera: a few pixels and the geometry of the marker plane.
//!
//! - [`edge`]: vertical edges (poles, box corners, table legs) and the tips of their shadows
//!   on the marker plane (`umbra egt --edge`, the app's "From an edge and its shadow").

pub mod edge;

pub use edge::{light_from_edges, Click, EdgeClicks, EdgeError, EdgeEstimate, EdgeLight, EdgeProblem};

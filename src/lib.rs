//! umbra: recover the main directional light of a scene from one camera frame showing a marker,
//! a known virtual object standing on it, and a 2D shadow mask of that object.
//!
//! The data flow, one module per stage:
//! `scene` (scene file, camera, object) → `mask` (preprocessing to M) → `shadow` (the
//! visible-shadow scorer) → `search` (candidates and the cap refinement) → `report` (result
//! file, trace, overlay). `app` (cargo feature `app`) is the desktop UI on top of them; nothing below it knows of it. The
//! command line (feature `cli`) lives in the binary.

#[cfg(feature = "app")]
pub mod app;
pub mod base;
pub mod bench;
pub mod error;
pub mod mask;
pub mod scene;

pub use error::{Error, Result};
pub mod experiments;
pub mod pipeline;
pub mod pose;
pub mod render;
pub mod report;
pub mod search;
pub mod shadow;
pub mod synth;
pub mod warning;

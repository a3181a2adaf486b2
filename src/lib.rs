//! umbra: recover the main directional light of a scene from one camera frame showing a marker,
//! a known virtual object standing on it, and a 2D shadow mask of that object.
//!
//! The data flow, one module per stage, each using only the stages before it
//! (docs/architecture.md): `base` (files, images, angles, small matrices, the random generator)
//! → `scene` (scene file, camera, object) and `mask` (preprocessing to M) → `pose` (the camera
//! pose from the marker), `shadow` (the visible-shadow scorers), `render` (synthetic frames) and
//! `annotate` (the light from clicked vertical edges and their shadows) → `search` (the method:
//! candidates, caps, umbra's search) → `report` (result file, trace, overlay) → `pipeline` (one
//! estimate end to end, scene loading included) → `synth`, `experiments`, `live` (the light of
//! a stream, frame by frame: sources, tracker, filter) → `bench` and `app`
//! (cargo feature `app`: the desktop UI; nothing below it knows of it). The command line
//! (feature `cli`) lives in the binary.

pub mod annotate;
#[cfg(feature = "app")]
pub mod app;
pub mod base;
pub mod bench;
pub mod error;
pub mod experiments;
pub mod live;
pub mod mask;
pub mod pipeline;
pub mod pose;
pub mod render;
pub mod report;
pub mod scene;
pub mod search;
pub mod shadow;
pub mod synth;
pub mod warning;

pub use error::{Error, Result};

//! Stage 0: the scene file. Parses and validates `scene.toml` (DESIGN.md) into a `Scene`.

pub mod camera;
pub mod mesh;

//! What a set asks for: the options of `umbra synth` (how many scenes, the seed, the frame
//! size, the objects, the grounds, the error models and their severities), checked, and the
//! settings every set shares.

use serde::Serialize;

use super::errors::{ErrorKind, ErrorModel};
use super::photos::PhotoKind;
use crate::{Error, Result};

/// The objects a set can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectKind {
    /// The unit cube of the thesis.
    Cube,
    /// A box of other proportions.
    Box,
    Cylinder,
    Sphere,
    /// The non-convex L-shaped block of `assets/objects/l_block.gltf`.
    Gltf,
}

impl ObjectKind {
    pub const ALL: [ObjectKind; 5] =
        [ObjectKind::Cube, ObjectKind::Box, ObjectKind::Cylinder, ObjectKind::Sphere, ObjectKind::Gltf];

    pub fn name(self) -> &'static str {
        match self {
            ObjectKind::Cube => "cube",
            ObjectKind::Box => "box",
            ObjectKind::Cylinder => "cylinder",
            ObjectKind::Sphere => "sphere",
            ObjectKind::Gltf => "gltf",
        }
    }

    pub fn parse(name: &str) -> Option<ObjectKind> {
        ObjectKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Which grounds a set uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GroundChoice {
    Solid,
    Textured,
    /// Solid for even scene numbers, textured for odd ones.
    Both,
}

/// Options of a set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthOptions {
    pub count: usize,
    pub seed: u64,
    /// Frame size, pixels.
    pub width: u32,
    pub height: u32,
    /// Masks of 256 × 256 over the largest square of the frame, moved toward object and shadow
    /// (`mask_region`; the thesis's setting), instead of full-frame masks.
    pub crop256: bool,
    /// Severities of the error models, each in [0, 1]; one mask (two for `scaled`) per model
    /// family and severity.
    pub severities: Vec<f64>,
    pub models: Vec<ErrorKind>,
    /// Objects, used in turn: scene i holds `objects[i % len]`.
    pub objects: Vec<ObjectKind>,
    pub ground: GroundChoice,
    /// Photo variants of every scene (`--photos`, `photos`); none by default, and then set.json
    /// does not name them, so a set without them is the set it always was.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub photos: Vec<PhotoKind>,
}

impl Default for SynthOptions {
    fn default() -> SynthOptions {
        SynthOptions {
            count: 32,
            seed: 0,
            width: 640,
            height: 480,
            crop256: false,
            severities: vec![0.5, 1.0],
            models: ErrorKind::ALL.to_vec(),
            objects: ObjectKind::ALL.to_vec(),
            ground: GroundChoice::Both,
            photos: Vec::new(),
        }
    }
}

/// Side of the crop masks of `--crop256`.
pub const CROP_SIZE: u32 = 256;
/// The side of the marker's black square (scene units).
pub const MARKER_SIZE: f64 = 1.0;

impl SynthOptions {
    /// Checks the options; errors name the flag.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, message: String| Error::input("command line", field, message);
        if self.width < 64 || self.height < 64 || self.width > 8192 || self.height > 8192 {
            return Err(bad(
                "--size",
                format!("must be between 64x64 and 8192x8192, not {}x{}", self.width, self.height),
            ));
        }
        if self.crop256 && self.width.min(self.height) < CROP_SIZE {
            return Err(bad("--crop256", format!("needs frames of at least {CROP_SIZE} pixels each side")));
        }
        if let Some(s) = self.severities.iter().find(|s| !(s.is_finite() && (0.0..=1.0).contains(*s))) {
            return Err(bad("--severity", format!("severities lie in [0, 1], not {s}")));
        }
        if self.objects.is_empty() {
            return Err(bad("--objects", "name at least one object".into()));
        }
        Ok(())
    }

    /// The error models of every scene, with the severity each came from, in a fixed order
    /// (the rotation's sense is drawn per scene: `clockwise`).
    pub fn error_models(&self, clockwise: bool) -> Vec<(ErrorModel, f64)> {
        let mut out: Vec<(ErrorModel, f64)> = Vec::new();
        for kind in &self.models {
            for &t in &self.severities {
                for model in kind.models(t, clockwise) {
                    if !out.iter().any(|(m, _)| m.name() == model.name()) {
                        out.push((model, t));
                    }
                }
            }
        }
        out
    }
}

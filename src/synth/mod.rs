//! Synthetic scene sets (`umbra synth`): scenes like the thesis's synthetic sets (section
//! 5.1.2: a known object on a marker, a known light, solid and textured backgrounds), and wider:
//! several objects, lights over the whole upper hemisphere band, varied cameras, a tag36h11
//! marker drawn in the frame, the ground-truth mask and estimated masks from documented error
//! models (`errors`).
//!
//! A set is a folder with one subfolder per scene (`scene_000`, `scene_001`, …), each holding
//! a `scene.toml` in docs/formats.md's format with its images, and a `set.json` that lists the
//! scenes, the seed and the options. Scene `i` depends only on the seed, `i` and the options
//! (never on `count`), so a larger set extends a smaller one with the same seed.
//!
//! Every scene is checked before it is written; a camera (and after many tries a light) is
//! drawn again until it passes, in a bounded, deterministic loop:
//! - the marker's paper, the object and its whole cast shadow lie inside the frame with a
//!   margin, and the marker's black square is at least 6 % of the image's smaller side across;
//! - at least half of the cast shadow outside the object's plan (its outline seen from above,
//!   under it, which no camera sees) is visible: the object does not hide most of it;
//! - the thesis's preprocessing of the ground-truth mask gives the mask back unchanged (one
//!   region without holes), in the full frame and in the 256 × 256 crop, so an estimate on the
//!   ground truth sees exactly the true visible shadow;
//! - object and shadow fit the square crop region.
//!
//! The crop check always runs, so a set written with `--crop256` has the same scenes as one
//! written without.
//!
//! A scene's images are written into a hidden temporary folder, which is renamed to
//! `scene_NNN` when they are all there; then `scene.toml` is written into it, atomically. So an
//! interrupted run leaves only complete scenes (a folder is a scene once it has its scene
//! file), and Ctrl-C, checked between scenes, lets the scene in progress finish.
//!
//! The rooms, in the order data flows down:
//! - `set`: writing a whole set (its folder, scene after scene, progress, cancel, set.json);
//! - `scene`: generating one scene (the search for a light and camera, its frames and masks,
//!   its record);
//! - `draw`: what a scene draws at random (its generator, its look, lights, cameras);
//! - `checks`: the framing and mask checks above;
//! - `scene_file`: the scene file's text;
//! - `objects`: the objects' measurements, the shipped L-shaped block, their specification;
//! - `options` and `records`: what a set asks for, and what set.json records;
//! - `errors`, `ground`, `marker`: the error models of the estimated masks, the grounds, the
//!   tag36h11 marker;
//! - `photos`: the photo variants of `--photos` (exposure, noise, JPEG, a nudged tripod, another
//!   shadow, a sun disk, …), each a documented model applied to the rendered frames;
//! - `sequence`: a stream's frames instead of a set (`--sequence`): a camera path round the
//!   marker, a light path, the truth per frame.
//!
//! Everything public is re-exported here: users name `synth::X`.

pub mod errors;
pub mod ground;
pub mod marker;
pub mod photos;
pub mod sequence;

mod checks;
mod draw;
mod objects;
mod options;
mod records;
mod scene;
mod scene_file;
mod set;

pub use draw::{
    from_azimuth_elevation, CAMERA_ELEVATION_DEG, CAMERA_FILL, CAMERA_FOV_Y_DEG, CAMERA_ROLL_DEG, LIGHT_ELEVATION_DEG,
};
pub use objects::{l_block_mesh, L_BLOCK_FILE, L_BLOCK_GLTF};
pub use options::{GroundChoice, ObjectKind, SynthOptions, CROP_SIZE, MARKER_SIZE};
pub use records::{CameraRecord, MarkerRecord, MaskRecord, ObjectRecord, SceneRecord, SetRecord};
pub use scene::{generate_scene, GeneratedScene};
pub use set::{generate_set, prepare_folder};

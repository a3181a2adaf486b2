//! Loading a scene: parse and validate the file (`scene`), check its `[search]` (`search`), then
//! resolve the camera pose (`pose`). The scene stage does no computer vision itself; this is the
//! one place the three meet. Edits of a scene file go through here too, so an edited file is
//! saved only once it loads as a whole, pose included.

use std::path::Path;

use crate::base::write_atomic;
use crate::error::{Error, Result};
use crate::scene::edit::NewScene;
use crate::scene::{ParsedScene, Scene};

/// Reads the scene file at `path` and resolves its pose.
pub fn load_scene(path: &Path) -> Result<Scene> {
    resolve(ParsedScene::load(path)?)
}

/// The scene that `text` describes, read as if from `path` (named in errors; relative paths
/// start from its folder).
pub fn scene_from_toml_str(text: &str, path: &Path) -> Result<Scene> {
    resolve(ParsedScene::from_toml_str(text, path)?)
}

/// A parsed scene made whole: its `[search]` checked, then its pose resolved (only now, so no
/// marker is detected for a file that is wrong elsewhere).
pub fn resolve(parsed: ParsedScene) -> Result<Scene> {
    crate::search::check_section(&parsed.search, &parsed.path)?;
    crate::pose::resolve(parsed)
}

/// Applies `edit` (one of `scene::edit`'s functions) to the scene file at `path`, checks that
/// the result still loads as a scene, and replaces the file atomically. Returns the reloaded
/// scene; on any error the file is left as it was.
pub fn edit_scene_file(path: &Path, edit: impl FnOnce(&str, &Path) -> Result<String>) -> Result<Scene> {
    let text = std::fs::read_to_string(path).map_err(|error| Error::Read { path: path.to_path_buf(), error })?;
    let edited = edit(&text, path)?;
    let scene = scene_from_toml_str(&edited, path)?;
    write_atomic(path, edited.as_bytes())?;
    Ok(scene)
}

/// Validates a new scene as a scene file and writes it atomically at `scene_path`.
pub fn save_new_scene(new: &NewScene, scene_path: &Path) -> Result<Scene> {
    let text = new.to_toml(scene_path);
    let scene = scene_from_toml_str(&text, scene_path)?;
    write_atomic(scene_path, text.as_bytes())?;
    Ok(scene)
}

#[cfg(test)]
#[path = "load_tests.rs"]
mod tests;

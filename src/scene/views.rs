//! Several views of one scene in one file (docs/methods.md, "Several views and several masks"): a `views.toml` lists the
//! scene files of the frames of a moving camera, each with its own `[camera]` and mask, all
//! of the same marker, object and light:
//!
//! ```toml
//! views = ["frame1/scene.toml", "frame2/scene.toml"]   # relative to this file; the first is
//!                                                      # the reference view
//! ```
//!
//! `umbra estimate views.toml` is `umbra estimate frame1/scene.toml --view frame2/scene.toml`.
//! The views are checked to agree on what must be one: the marker's size, the object (its mesh
//! in the marker frame) and the truth, where more than one view gives it.

use std::path::{Path, PathBuf};

use super::Scene;
use crate::{Error, Result};

/// A views file, its paths resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Views {
    pub path: PathBuf,
    /// The scene files, the reference view first.
    pub scenes: Vec<PathBuf>,
}

/// Whether `path` is a views file: a TOML table with a top-level `views` key. Anything that is
/// not (a scene file, an unreadable or malformed file) is left to the scene loader, which says
/// what is wrong with it.
pub fn is_views_file(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|text| text.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("views"))
}

/// Reads a views file: `views`, a non-empty array of scene file paths (relative to the file),
/// and nothing else.
pub fn load(path: &Path) -> Result<Views> {
    let text = std::fs::read_to_string(path).map_err(|error| Error::Read { path: path.to_path_buf(), error })?;
    let table: toml::Table =
        text.parse().map_err(|e: toml::de::Error| Error::input(path, "views", format!("not TOML: {}", e.message())))?;
    if let Some(other) = table.keys().find(|k| *k != "views") {
        return Err(Error::input(
            path,
            other.as_str(),
            "a views file holds only `views = [\"scene.toml\", …]` (each view's settings go in its own scene file)",
        ));
    }
    let Some(toml::Value::Array(items)) = table.get("views") else {
        return Err(Error::input(path, "views", "must be an array of scene file paths"));
    };
    if items.is_empty() {
        return Err(Error::input(path, "views", "is empty: list at least one scene file"));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut scenes = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let field = format!("views[{i}]");
        let Some(rel) = item.as_str() else {
            return Err(Error::input(path, field, format!("must be a path (a string), got {}", item.type_str())));
        };
        let file = dir.join(rel);
        if !file.is_file() {
            return Err(Error::input(path, field, format!("{}: no such scene file", file.display())));
        }
        if scenes.iter().any(|s: &PathBuf| same_file(s, &file)) {
            return Err(Error::input(path, field, format!("{rel} is listed twice")));
        }
        if is_views_file(&file) {
            return Err(Error::input(path, field, format!("{rel} is a views file itself; list scene files")));
        }
        scenes.push(file);
    }
    Ok(Views { path: path.to_path_buf(), scenes })
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// Checks that the views' scenes show one marker, object and light: the same marker size,
/// the same mesh in the marker frame (to 1e-9) and, where two views give a truth, the same
/// light (to 1e-6). `origin` names the views file in errors.
pub fn check_consistent(origin: &Path, scenes: &[Scene]) -> Result<()> {
    let Some(first) = scenes.first() else { return Ok(()) };
    for s in &scenes[1..] {
        let name = s.path.display();
        if (s.marker.size - first.marker.size).abs() > 1e-9 * first.marker.size.abs().max(1.0) {
            return Err(Error::input(
                origin,
                "views",
                format!(
                    "{name}: marker.size {} differs from {}'s {}",
                    s.marker.size,
                    first.path.display(),
                    first.marker.size
                ),
            ));
        }
        let same_mesh = s.mesh.triangles == first.mesh.triangles
            && s.mesh.vertices.len() == first.mesh.vertices.len()
            && s.mesh.vertices.iter().zip(&first.mesh.vertices).all(|(a, b)| (*a - *b).length() <= 1e-9);
        if !same_mesh {
            return Err(Error::input(
                origin,
                "views",
                format!("{name}: [object] differs from {}'s (all views show one object)", first.path.display()),
            ));
        }
        if let (Some(a), Some(b)) = (s.truth, first.truth) {
            if (a.light - b.light).length() > 1e-6 {
                return Err(Error::input(
                    origin,
                    "views",
                    format!("{name}: truth.light differs from {}'s (all views share one light)", first.path.display()),
                ));
            }
        }
    }
    Ok(())
}

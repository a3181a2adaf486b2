//! Scene sets: a folder whose subfolders each hold a `scene.toml`, in sorted order.

use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// One scene of a set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SetScene {
    /// The subfolder's name: the scene's name in every report.
    pub name: String,
    /// Its `scene.toml`.
    pub path: PathBuf,
}

/// A folder of scene folders.
#[derive(Debug, Clone)]
pub struct SceneSet {
    pub dir: PathBuf,
    /// Sorted by name (byte order), which fixes every index, shard and report order.
    pub scenes: Vec<SetScene>,
}

impl SceneSet {
    /// The subfolders of `dir` that hold a `scene.toml`, sorted by name. A folder that is itself
    /// a scene (has a `scene.toml` and no scene subfolders) is a set of one.
    pub fn load(dir: &Path) -> Result<SceneSet> {
        let entries = std::fs::read_dir(dir).map_err(|error| Error::Read { path: dir.to_path_buf(), error })?;
        let mut scenes = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|error| Error::Read { path: dir.to_path_buf(), error })?;
            let path = entry.path();
            let file = path.join("scene.toml");
            if path.is_dir() && file.is_file() {
                scenes.push(SetScene { name: entry.file_name().to_string_lossy().into_owned(), path: file });
            }
        }
        if scenes.is_empty() {
            let file = dir.join("scene.toml");
            if file.is_file() {
                let name = dir
                    .canonicalize()
                    .ok()
                    .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .unwrap_or_else(|| "scene".to_string());
                scenes.push(SetScene { name, path: file });
            } else {
                return Err(Error::input(
                    dir,
                    "SET",
                    "no subfolder holds a scene.toml (a set is a folder of scene folders)",
                ));
            }
        }
        scenes.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(SceneSet { dir: dir.to_path_buf(), scenes })
    }
}

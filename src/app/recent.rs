//! Recently opened scenes, kept in `$XDG_CONFIG_HOME/umbra/recent.json` (or `~/.config/…`),
//! most recent first, written atomically.

use std::path::{Path, PathBuf};

/// How many scenes the list keeps.
const KEEP: usize = 10;

#[derive(Debug, Clone, Default)]
pub struct Recent {
    /// Where the list is stored; `None` keeps it in memory only (tests).
    file: Option<PathBuf>,
    pub scenes: Vec<PathBuf>,
}

impl Recent {
    /// The user's list, read from the config folder (an unreadable list starts empty).
    pub fn load_default() -> Recent {
        let dir = std::env::var_os("XDG_CONFIG_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")));
        let file = dir.map(|d| d.join("umbra").join("recent.json"));
        let scenes = file
            .as_ref()
            .and_then(|f| std::fs::read(f).ok())
            .and_then(|bytes| serde_json::from_slice::<Vec<PathBuf>>(&bytes).ok())
            .unwrap_or_default();
        Recent { file, scenes }
    }

    /// A list that is never written to disk.
    pub fn in_memory() -> Recent {
        Recent::default()
    }

    /// Puts `path` first and stores the list.
    pub fn add(&mut self, path: &Path) {
        let path = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.scenes.retain(|p| *p != path);
        self.scenes.insert(0, path);
        self.scenes.truncate(KEEP);
        if let (Some(file), Ok(bytes)) = (&self.file, serde_json::to_vec_pretty(&self.scenes)) {
            // The list is a convenience: failing to store it must not disturb the user.
            let _ = crate::base::write_atomic(file, &bytes);
        }
    }
}

//! The sample scenes shipped in `assets/` (demo mode's one-click scenes). When the binary runs
//! away from its source tree, the demo scene embedded in it is written to the user's cache
//! folder, so `umbra` with no arguments always has a scene to open.

use std::path::{Path, PathBuf};

use crate::base::write_atomic;
use crate::Result;

/// A sample scene: its name, a line about it, and its file.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub name: String,
    pub about: String,
    pub path: PathBuf,
}

/// The assets folder: `$UMBRA_ASSETS`, the source tree's, or `assets/` in the working folder.
pub fn assets_dir() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("UMBRA_ASSETS").map(PathBuf::from),
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")),
        Some(PathBuf::from("assets")),
    ];
    candidates.into_iter().flatten().find(|d| d.join("demo/scene.toml").is_file())
}

/// The bundled demo scene, written to the cache folder when no assets folder is found.
pub fn demo_scene() -> Result<PathBuf> {
    if let Some(dir) = assets_dir() {
        return Ok(dir.join("demo/scene.toml"));
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir)
        .join("umbra/demo");
    let files: [(&str, &[u8]); 5] = [
        ("scene.toml", include_bytes!("../../assets/demo/scene.toml")),
        ("frame.png", include_bytes!("../../assets/demo/frame.png")),
        ("frame_with_object.png", include_bytes!("../../assets/demo/frame_with_object.png")),
        ("mask.png", include_bytes!("../../assets/demo/mask.png")),
        ("mask_soft.png", include_bytes!("../../assets/demo/mask_soft.png")),
    ];
    for (name, bytes) in files {
        let path = cache.join(name);
        if std::fs::read(&path).ok().as_deref() != Some(bytes) {
            write_atomic(&path, bytes)?;
        }
    }
    Ok(cache.join("scene.toml"))
}

/// The demo and every `assets/samples/*/scene.toml`, each described by its first comment line.
pub fn samples() -> Vec<Sample> {
    let mut out = Vec::new();
    if let Ok(demo) = demo_scene() {
        out.push(sample("demo", &demo));
    }
    if let Some(dir) = assets_dir() {
        let mut found: Vec<PathBuf> = std::fs::read_dir(dir.join("samples"))
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path().join("scene.toml"))
            .filter(|p| p.is_file())
            .collect();
        found.sort();
        for path in found {
            let name = path.parent().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned());
            out.push(sample(&name.unwrap_or_default(), &path));
        }
    }
    out
}

fn sample(name: &str, path: &Path) -> Sample {
    let about = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| {
            t.lines().filter_map(|l| l.strip_prefix('#')).map(str::trim).find(|l| !l.is_empty()).map(str::to_string)
        })
        .unwrap_or_default();
    Sample { name: name.to_string(), about, path: path.to_path_buf() }
}

//! Writing a whole set: preparing its folder, generating the scenes one after another (each
//! into a hidden temporary folder, renamed when complete, its scene file written last), telling
//! of progress, stopping between scenes on cancel, and writing set.json.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use super::options::SynthOptions;
use super::records::{SceneRecord, SetRecord};
use super::scene::generate_scene;
use crate::base::write_atomic;
use crate::{Error, Result};

/// Whether `name` is a scene folder or a temporary one of this module.
fn is_scene_folder(name: &str) -> bool {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    match name.strip_prefix("scene_") {
        Some(rest) => digits(rest),
        None => name.strip_prefix(".scene_").and_then(|r| r.strip_suffix(".partial")).is_some_and(digits),
    }
}

/// Prepares the set's folder: creates it, or, when it holds files, refuses unless `overwrite`,
/// which removes earlier scene folders and set.json (nothing else).
pub fn prepare_folder(out: &Path, overwrite: bool) -> Result<()> {
    let write_err = |error| Error::Write { path: out.to_path_buf(), error };
    std::fs::create_dir_all(out).map_err(write_err)?;
    let entries: Vec<_> = std::fs::read_dir(out)
        .map_err(|error| Error::Read { path: out.to_path_buf(), error })?
        .filter_map(|e| e.ok())
        .collect();
    if entries.is_empty() {
        return Ok(());
    }
    if !overwrite {
        return Err(Error::input(out, "OUT", "the folder is not empty; pass --overwrite to replace the scenes in it"));
    }
    for entry in entries {
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if is_scene_folder(&name) && path.is_dir() {
            std::fs::remove_dir_all(&path).map_err(|error| Error::Write { path: path.clone(), error })?;
        } else if name == "set.json" {
            std::fs::remove_file(&path).map_err(|error| Error::Write { path: path.clone(), error })?;
        }
    }
    Ok(())
}

/// Writes the whole set into `out` (see `prepare_folder`), scene after scene; `progress` is told
/// of each finished scene. `cancel` is checked between scenes: on cancel the scenes finished so
/// far stay, set.json lists them with `complete: false`, and the result is `Error::Cancelled`.
pub fn generate_set(
    out: &Path,
    options: &SynthOptions,
    overwrite: bool,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&SceneRecord),
) -> Result<SetRecord> {
    options.validate()?;
    prepare_folder(out, overwrite)?;
    let mut set = SetRecord {
        schema: 1,
        generator: "umbra synth".to_string(),
        umbra_version: env!("CARGO_PKG_VERSION").to_string(),
        seed: options.seed,
        count: options.count,
        complete: false,
        options: options.clone(),
        scenes: Vec::new(),
    };
    let write_set = |set: &SetRecord| -> Result<()> {
        let text = serde_json::to_string_pretty(set)
            .map_err(|e| Error::Write { path: out.join("set.json"), error: std::io::Error::other(e.to_string()) })?;
        write_atomic(&out.join("set.json"), (text + "\n").as_bytes())
    };
    for index in 0..options.count {
        if cancel.load(Ordering::Relaxed) {
            write_set(&set)?;
            return Err(Error::Cancelled);
        }
        let name = format!("scene_{index:03}");
        let partial = out.join(format!(".{name}.partial"));
        let fail = |error| Error::Write { path: partial.clone(), error };
        if partial.exists() {
            std::fs::remove_dir_all(&partial).map_err(fail)?;
        }
        std::fs::create_dir_all(&partial).map_err(fail)?;
        let generated = match generate_scene(options, index, &partial) {
            Ok(g) => g,
            Err(e) => {
                let _ = std::fs::remove_dir_all(&partial);
                return Err(e);
            }
        };
        // The folder gets its name with every image in it, then becomes a scene when its
        // scene file arrives (atomically): no reader ever sees a scene with a missing file.
        let done = out.join(&name);
        std::fs::rename(&partial, &done).map_err(|error| Error::Write { path: done.clone(), error })?;
        write_atomic(&done.join("scene.toml"), generated.toml.as_bytes())?;
        let record = generated.record;
        progress(&record);
        set.scenes.push(record);
    }
    set.complete = true;
    write_set(&set)?;
    Ok(set)
}

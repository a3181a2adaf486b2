//! `umbra app [SCENE]` (and `umbra` alone): the desktop app.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

#[derive(Debug, Args)]
pub struct AppArgs {
    /// Scene file to open (default: the bundled demo scene).
    pub scene: Option<PathBuf>,
}

pub fn run(args: AppArgs) -> Result<()> {
    if let Some(path) = &args.scene {
        // A scene that does not load is reported here, with its file and field, before a
        // window opens; the app shows later errors itself.
        umbra::scene::Scene::load(path)?;
    }
    umbra::app::run(args.scene)
}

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
    run_app(args.scene)
}

#[cfg(feature = "app")]
fn run_app(scene: Option<PathBuf>) -> Result<()> {
    umbra::app::run(scene)
}

/// Built with `--no-default-features --features cli`: the command line without the desktop app.
#[cfg(not(feature = "app"))]
fn run_app(_scene: Option<PathBuf>) -> Result<()> {
    Err(umbra::Error::input(
        "command line",
        "app",
        "this umbra was built without the desktop app (cargo feature `app`); use `umbra estimate SCENE`",
    )
    .into())
}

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
        umbra::pipeline::load_scene(path)?;
    }
    run_app(args.scene)
}

/// What to do on a machine where the window cannot open.
#[cfg(feature = "app")]
const HEADLESS_HINT: &str = "run it under a virtual display (`apt-get install -y xvfb mesa-vulkan-drivers`, then \
     `xvfb-run umbra`), or use the headless command: `umbra estimate assets/demo/scene.toml --json out/result.json \
     --overlay out/overlay.png`";

#[cfg(feature = "app")]
fn run_app(scene: Option<PathBuf>) -> Result<()> {
    let has_display = ["DISPLAY", "WAYLAND_DISPLAY"].iter().any(|v| std::env::var_os(v).is_some_and(|d| !d.is_empty()));
    if cfg!(target_os = "linux") && !has_display {
        return Err(umbra::Error::input(
            "environment",
            "DISPLAY",
            format!(
                "no display to open the app's window on (neither DISPLAY nor WAYLAND_DISPLAY is set); {HEADLESS_HINT}"
            ),
        )
        .into());
    }
    umbra::app::run(scene).map_err(|e| e.context(format!("the app could not start; {HEADLESS_HINT}")))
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

/// Whether a window can open here (a display is set, or the platform needs none).
#[cfg(feature = "app")]
pub fn has_display() -> bool {
    !cfg!(target_os = "linux")
        || ["DISPLAY", "WAYLAND_DISPLAY"].iter().any(|v| std::env::var_os(v).is_some_and(|d| !d.is_empty()))
}

/// `umbra live SCENE --source SRC` with a window: the app's live view.
#[cfg(feature = "app")]
pub fn run_live(scene: PathBuf, source: String) -> Result<()> {
    umbra::app::run_live(scene, source).map_err(|e| e.context(format!("the app could not start; {HEADLESS_HINT}")))
}

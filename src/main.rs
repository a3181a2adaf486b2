//! The `umbra` binary: parses the command line and maps errors to exit statuses
//! (0 done, 1 internal error, 2 bad input or flags, 3 done but flagged by --strict or
//! --min-iou, 130 cancelled).

mod cli;

use clap::Parser;

fn main() {
    quiet_vulkan_loader();
    quiet_broken_pipe();
    let args = cli::Cli::parse();
    let outcome = match args.command.unwrap_or(cli::Command::App(cli::app::AppArgs { scene: None })) {
        cli::Command::App(a) => cli::app::run(a),
        cli::Command::Estimate(a) => cli::estimate::run(a),
        cli::Command::Bench(a) => cli::bench::run(a),
        cli::Command::MakeDemo(a) => cli::demo::run(a),
        cli::Command::Eval(a) => cli::eval::run(a),
        cli::Command::Ablate(a) => cli::ablate::run(a),
        cli::Command::Tradeoff(a) => cli::tradeoff::run(a),
        cli::Command::Merge(a) => cli::merge::run(a),
        cli::Command::Calibrate(a) => cli::calibrate::run(a),
        cli::Command::Synth(a) => cli::synth::run(a),
        cli::Command::New(a) => cli::new::run(a),
        cli::Command::Pose(a) => cli::pose::run(a),
        cli::Command::Marker(a) => cli::marker::run(a),
        cli::Command::Mask(a) => cli::mask::run(a),
        cli::Command::Egt(a) => cli::egt::run(a),
        cli::Command::Prepare(a) => cli::prepare::run(a),
        cli::Command::Live(a) => cli::live::run(a),
    };
    if let Err(err) = outcome {
        if let Some(flagged) = err.downcast_ref::<cli::Flagged>() {
            eprintln!("umbra: {flagged}");
            std::process::exit(3);
        }
        eprintln!("umbra: error: {err:#}");
        let status = match err.downcast_ref::<umbra::Error>() {
            Some(e) if e.is_input_error() => 2,
            Some(umbra::Error::Cancelled) => 130,
            _ => 1,
        };
        std::process::exit(status);
    }
}

/// A reader that stops early (`umbra pose scene.toml | head -3`) closes the pipe, and Rust's
/// `println!` then panics on the failed write. Like `ls | head`, umbra ends quietly instead:
/// status 0, nothing on stderr (what it had to say was no longer wanted). Every other panic
/// goes to the default hook.
fn quiet_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}

/// Mesa's Vulkan drivers print "XDG_RUNTIME_DIR is invalid or not set" on stderr when the
/// variable is missing or not a private folder, even when no window is ever opened (probing for
/// a GPU under `--scorer auto`). Give the process a private one before anything starts threads.
#[cfg(unix)]
fn quiet_vulkan_loader() {
    use std::os::unix::fs::PermissionsExt;
    let valid = std::env::var_os("XDG_RUNTIME_DIR")
        .is_some_and(|d| std::fs::metadata(&d).is_ok_and(|m| m.is_dir() && m.permissions().mode() & 0o077 == 0));
    if valid {
        return;
    }
    let dir = std::env::temp_dir().join(format!("umbra-runtime-{}", current_uid()));
    if std::fs::create_dir_all(&dir).is_ok()
        && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok()
    {
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

/// The user's id without libc: the owner of /proc/self.
#[cfg(unix)]
fn current_uid() -> u32 {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").map(|m| m.uid()).unwrap_or(0)
}

#[cfg(not(unix))]
fn quiet_vulkan_loader() {}

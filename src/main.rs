//! The `umbra` binary: parses the command line and maps errors to exit statuses
//! (2 for bad input, 130 when cancelled, 1 otherwise).

mod cli;

use clap::Parser;

fn main() {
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
        cli::Command::Synth(a) => cli::synth::run(a),
        cli::Command::Pose(a) => cli::pose::run(a),
        cli::Command::Prepare(a) => cli::prepare::run(a),
    };
    if let Err(err) = outcome {
        eprintln!("umbra: error: {err:#}");
        let status = match err.downcast_ref::<umbra::Error>() {
            Some(e) if e.is_input_error() => 2,
            Some(umbra::Error::Cancelled) => 130,
            _ => 1,
        };
        std::process::exit(status);
    }
}

//! `umbra merge --out DIR SHARD_DIR…`: combines the outputs of `--shard K/N` runs of eval,
//! ablate or tradeoff into the reports of one run.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use umbra::experiments::merge;

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' output folders (one folder may hold several shards).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged rows and reports go (may be one of the shard folders).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: MergeArgs) -> Result<()> {
    super::check_output_dir(&args.out, "--out")?;
    if let Some((plan, runs)) = umbra::experiments::compare::merge(&args.out, &args.dirs)? {
        let items: usize = runs.iter().map(|m| m.items).sum();
        let failed: usize = runs.iter().map(|m| m.failed).sum();
        println!(
            "merge        comparison of {} runs, {items} items ({failed} failed); compare.md in {}",
            plan.runs.len(),
            args.out.display()
        );
        return Ok(());
    }
    let m = merge::merge(&args.out, &args.dirs)?;
    println!(
        "merge        {} plan files, {} items ({} failed), {} rows copied; {} reports in {}",
        m.plan_files,
        m.items,
        m.failed,
        m.copied,
        m.plan.kind.name(),
        args.out.display()
    );
    Ok(())
}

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

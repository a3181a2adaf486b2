//! `umbra tradeoff SET --out DIR`: time per scene against accuracy over a sweep of m × n, α, r
//! and s; the Pareto fronts, a chart, and where the presets lie.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use umbra::experiments::{tradeoff, SceneSet, Shard, TradeoffSpec};
use umbra::search::Method;
use umbra::Error;

#[derive(Debug, Args)]
pub struct TradeoffArgs {
    /// The scene set: a folder whose subfolders each hold a scene.toml.
    pub set: PathBuf,
    /// Output folder: runs/SCENE/CONFIG.json as each finishes, then tradeoff.md, tradeoff.csv,
    /// tradeoff.png and tradeoff.json. A re-run resumes.
    #[arg(long)]
    pub out: PathBuf,
    /// A mask named in each scene's [inputs.masks] (default: the scene's [inputs] mask).
    #[arg(long)]
    pub mask: Option<String>,
    /// The method: "thesis" (the thesis's method exactly; its α, r, s are what this varies) or
    /// "umbra" (umbra's own).
    // The values' own descriptions (umbra::search::Method) call umbra "the default", which it is
    // not here: they stay out of this help, the text above names both values.
    #[arg(long, value_enum, default_value = "thesis", hide_possible_values = true)]
    pub method: Method,
    #[command(flatten)]
    pub search: super::search_flags::SearchFlags,
    /// Cap resolutions m × n, comma-separated; the presets' configurations always run too
    /// [default: 17x65,33x129,65x257,129x513].
    // This default and the three below are written by hand, where clap would print its own,
    // because an absent flag means `tradeoff::default_spec()`: keep them equal to it (docs/cli.md
    // lists them as the defaults).
    #[arg(long = "mn")]
    pub resolutions: Option<String>,
    /// Cap openings α in degrees, comma-separated [default: 15,30,45].
    #[arg(long = "alpha-deg", value_delimiter = ',')]
    pub alphas: Option<Vec<f64>>,
    /// Cap samplings r, comma-separated [default: 1,2,3,4].
    #[arg(long = "r", value_delimiter = ',')]
    pub rs: Option<Vec<u32>>,
    /// Subdivision levels s, comma-separated [default: 1,2,3].
    #[arg(long = "s", value_delimiter = ',')]
    pub ss: Option<Vec<u32>>,
    /// Run only part K of N of the items (scene × configuration); combine with `umbra merge`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Recompute every item, even those already done.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: TradeoffArgs) -> Result<()> {
    super::check_output_dir(&args.out, "--out")?;
    let set = SceneSet::load(&args.set)?;
    let method = args.method;
    let d = tradeoff::default_spec();
    let spec = TradeoffSpec {
        resolutions: match &args.resolutions {
            Some(text) => super::ablate::parse_resolutions(text, "--mn")?,
            None => d.resolutions,
        },
        alphas: args.alphas.clone().unwrap_or(d.alphas),
        rs: args.rs.clone().unwrap_or(d.rs),
        ss: args.ss.clone().unwrap_or(d.ss),
    };
    if spec.resolutions.is_empty() || spec.alphas.is_empty() || spec.rs.is_empty() || spec.ss.is_empty() {
        return Err(Error::input("command line", "--mn", "every axis of the sweep needs at least one value").into());
    }
    let mut plan = tradeoff::plan(&set, method, args.mask.as_deref(), spec);
    super::eval::apply_umbra_options(&mut plan, &args.search.umbra)?;
    let Some(counts) = super::eval::run_plan(&mut plan, &set, &args.out, args.force, args.shard, args.search.scorer)?
    else {
        return Ok(());
    };
    let s = tradeoff::write_reports(&args.out, &plan)?;
    println!("tradeoff     {} scenes, {} configurations, {} resumed", s.scenes, s.points.len(), counts.resumed);
    let front = s.points.iter().filter(|p| if s.measure == "angle" { p.front_angle } else { p.front_iou }).count();
    println!("front        {front} configurations on the Pareto front ({})", s.measure);
    for g in &s.suggestions {
        println!(
            "preset       {:8} shipped: {}; this run suggests: {}",
            g.preset,
            g.shipped,
            g.suggested.clone().unwrap_or_else(|| "–".into())
        );
    }
    println!("report       {}", args.out.join("tradeoff.md").display());
    Ok(())
}

//! `umbra ablate SET --out DIR`: the thesis's ablation (Table 2, appendix A) and resolution
//! study (Table 3) on a set.

use std::path::PathBuf;
use std::str::FromStr;

use anyhow::Result;
use clap::Args;

use umbra::experiments::{ablate, AblateSpec, SceneSet, Shard};
use umbra::search::Method;
use umbra::Error;

/// `M×N` (or `MxN`): a cap resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolution(pub u32, pub u32);

impl FromStr for Resolution {
    type Err = String;
    fn from_str(s: &str) -> Result<Resolution, String> {
        let bad = || format!("expected M×N such as 129x513, got {s:?}");
        let (m, n) = s.split_once(['x', 'X', '×']).ok_or_else(bad)?;
        let (m, n): (u32, u32) = (m.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if m == 0 || n == 0 {
            return Err(bad());
        }
        Ok(Resolution(m, n))
    }
}

#[derive(Debug, Args)]
pub struct AblateArgs {
    /// The scene set: a folder whose subfolders each hold a scene.toml.
    pub set: PathBuf,
    /// Output folder: runs/SCENE/CONFIG.json as each finishes, then ablation.md, ablation.csv,
    /// resolution.csv and ablation.json. A re-run resumes.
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
    /// Rings per cap of the α × (r, s) grid (the thesis: 129).
    #[arg(long, default_value_t = 129)]
    pub m: u32,
    /// Columns per cap of the grid (the thesis: 513).
    #[arg(long, default_value_t = 513)]
    pub n: u32,
    /// Resolutions of the Table 3 study, comma-separated, or "none".
    #[arg(long, default_value = "97x449,129x513,161x577")]
    pub resolutions: String,
    /// Run only part K of N of the items (scene × configuration); combine with `umbra merge`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Recompute every item, even those already done.
    #[arg(long)]
    pub force: bool,
}

/// A comma-separated list of resolutions ("none" or empty: no study).
pub fn parse_resolutions(text: &str, flag: &str) -> Result<Vec<(u32, u32)>> {
    if text.trim().is_empty() || text.trim() == "none" {
        return Ok(Vec::new());
    }
    text.split(',')
        .map(|t| t.parse::<Resolution>().map(|r| (r.0, r.1)).map_err(|e| Error::input("command line", flag, e).into()))
        .collect()
}

pub fn run(args: AblateArgs) -> Result<()> {
    super::check_output_dir(&args.out, "--out")?;
    let set = SceneSet::load(&args.set)?;
    let method = args.method;
    let spec = AblateSpec {
        alphas: ablate::ALPHAS.to_vec(),
        rs: ablate::RS.to_vec(),
        m: args.m,
        n: args.n,
        resolutions: parse_resolutions(&args.resolutions, "--resolutions")?,
    };
    let mut plan = ablate::plan(&set, method, args.mask.as_deref(), spec);
    super::eval::apply_umbra_options(&mut plan, &args.search.umbra)?;
    let Some(counts) = super::eval::run_plan(&mut plan, &set, &args.out, args.force, args.shard, args.search.scorer)?
    else {
        return Ok(());
    };
    let s = ablate::write_reports(&args.out, &plan)?;
    println!(
        "ablate       {} scenes ({} failed), {} configurations, {} resumed",
        s.scenes,
        s.failed,
        plan.configs.len(),
        counts.resumed
    );
    if let Some((_, c)) = s.grid_average.iter().find(|(l, _)| l.alpha_deg == Some(30.0) && l.r == 3 && l.s == 3) {
        println!(
            "α 30 r 3 s 3 mean IoU {} ({:+.2} %), mean angle {}",
            c.iou.map_or("–".into(), |v| format!("{v:.4}")),
            c.iou_change_pct.unwrap_or(0.0),
            c.angle_deg.map_or("–".into(), |v| format!("{v:.3}°"))
        );
    }
    println!("report       {}", args.out.join("ablation.md").display());
    Ok(())
}

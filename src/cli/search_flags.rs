//! The search flags that estimate, eval, ablate and tradeoff share, declared once and flattened
//! into each command: umbra's options and the scorer (all four), and the parameters by value
//! with a preset (estimate and eval; ablate and tradeoff sweep them over lists of their own).

use anyhow::Result;
use clap::Args;
use umbra::pipeline::{EstimateRequest, ScorerChoice};
use umbra::search::presets::{self, PRESET_NAMES};
use umbra::search::SearchParams;
use umbra::Error;

/// umbra's own options, shared by estimate and the experiments (eval, ablate, tradeoff).
#[derive(Debug, Clone, Default, Args)]
pub struct UmbraArgs {
    /// umbra's method: score against the estimator's gray confidence instead of the
    /// thresholded mask.
    #[arg(long)]
    pub confidence: bool,
    /// umbra's method: the uncertainty region holds directions scoring at least
    /// best − (1e-4 + GAP · (1 − best)) (default 0.1).
    #[arg(long = "tolerance-gap")]
    pub tolerance_gap: Option<f64>,
}

impl UmbraArgs {
    /// Whether any of umbra's options was given.
    pub fn any(&self) -> bool {
        self.confidence || self.tolerance_gap.is_some()
    }

    /// The tolerance gap, checked.
    pub fn gap(&self) -> Result<Option<f64>> {
        match self.tolerance_gap {
            Some(gap) if !(gap.is_finite() && gap >= 0.0) => {
                Err(Error::input("command line", "--tolerance-gap", format!("must be ≥ 0, got {gap}")).into())
            }
            other => Ok(other),
        }
    }

    /// umbra's search options with these flags.
    pub fn options(&self) -> Result<umbra::search::UmbraOptions> {
        let mut o = umbra::search::UmbraOptions { confidence: self.confidence, ..Default::default() };
        if let Some(gap) = self.gap()? {
            o.tolerance_gap = gap;
        }
        Ok(o)
    }
}

/// umbra's options and the scorer.
#[derive(Debug, Clone, Args)]
pub struct SearchFlags {
    #[command(flatten)]
    pub umbra: UmbraArgs,
    /// The scorer: cpu, gpu (any adapter, software too) or auto (a hardware GPU when there is
    /// one and the job has over 2 million directions, else the CPU).
    #[arg(long, value_enum, default_value_t = ScorerChoice::Auto)]
    pub scorer: ScorerChoice,
}

/// The search parameters by value: a preset, then single values over it.
#[derive(Debug, Clone, Default, Args)]
pub struct ParamFlags {
    /// The thesis's method: parameter preset, fast, default or precise (see `umbra tradeoff`);
    /// the flags below override its values, and it overrides a scene's [search] (`umbra estimate`).
    #[arg(long, value_parser = PRESET_NAMES)]
    pub preset: Option<String>,
    /// The thesis's method: cap opening α in degrees (default 30).
    #[arg(long = "alpha-deg")]
    pub alpha_deg: Option<f64>,
    /// The thesis's method: cap samplings (default 3).
    #[arg(long)]
    pub r: Option<u32>,
    /// The thesis's method: subdivision levels of the sector descent (default 3).
    #[arg(long)]
    pub s: Option<u32>,
    /// The thesis's method: rings per cap (default 129).
    #[arg(long)]
    pub m: Option<u32>,
    /// The thesis's method: columns per cap (default 513).
    #[arg(long)]
    pub n: Option<u32>,
}

impl ParamFlags {
    /// These flags as the library's request (the method, scorer and polarity left to the caller).
    pub fn request(&self) -> EstimateRequest {
        EstimateRequest {
            preset: self.preset.clone(),
            alpha_deg: self.alpha_deg,
            r: self.r,
            s: self.s,
            m: self.m,
            n: self.n,
            ..Default::default()
        }
    }

    /// The thesis-only flags given, as the command line spells them (`--alpha-deg`, …).
    pub fn thesis_only(&self) -> Vec<String> {
        self.request().thesis_only_given().iter().map(|name| format!("--{}", name.replace('_', "-"))).collect()
    }

    /// The parameters of a run over a set: the defaults, then the preset, then the flags (a
    /// scene's `[search]` is for `umbra estimate` only), checked.
    pub fn params(&self) -> Result<SearchParams> {
        let base = self.preset.as_deref().and_then(presets::by_name).map_or_else(SearchParams::default, |p| p.params);
        let p = SearchParams {
            alpha_deg: self.alpha_deg.unwrap_or(base.alpha_deg),
            r: self.r.unwrap_or(base.r),
            s: self.s.unwrap_or(base.s),
            m: self.m.unwrap_or(base.m),
            n: self.n.unwrap_or(base.n),
        };
        p.validate()?;
        Ok(p)
    }
}

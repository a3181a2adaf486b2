//! Plans: which experiment, which scenes, which parameter configurations, and the plan file
//! that `umbra merge` and a resumed run read back.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::pipeline::ScorerChoice;
use crate::search::Method;
use crate::search::SearchParams;
use crate::{Error, Result};

use super::*;

/// Which experiment a plan is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Eval,
    Ablate,
    Tradeoff,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Eval => "eval",
            Kind::Ablate => "ablate",
            Kind::Tradeoff => "tradeoff",
        }
    }
}

pub(super) fn default_scorer() -> String {
    "auto".to_string()
}

/// One parameter configuration of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConfigSpec {
    /// Unique within the plan; names the row files (`config_key`).
    pub key: String,
    pub params: SearchParams,
}

impl ConfigSpec {
    pub fn new(params: SearchParams) -> ConfigSpec {
        ConfigSpec { key: config_key(&params), params }
    }
}

/// The key of a configuration: `initial` for r = 0 (the initial estimate does not depend on
/// α, s, m or n), else `a30_r3_s3_m129_n513`.
pub fn config_key(p: &SearchParams) -> String {
    if p.r == 0 {
        "initial".to_string()
    } else {
        format!("a{}_r{}_s{}_m{}_n{}", p.alpha_deg, p.r, p.s, p.m, p.n)
    }
}

/// Axes of the ablation (thesis Table 2, appendix A, Table 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AblateSpec {
    pub alphas: Vec<f64>,
    pub rs: Vec<(u32, u32)>,
    /// The grid's resolution (Table 2, appendix A).
    pub m: u32,
    pub n: u32,
    /// The resolutions of the Table 3 study.
    pub resolutions: Vec<(u32, u32)>,
}

/// Axes of the tradeoff sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TradeoffSpec {
    pub resolutions: Vec<(u32, u32)>,
    pub alphas: Vec<f64>,
    pub rs: Vec<u32>,
    pub ss: Vec<u32>,
}

/// What an experiment runs: every scene of the set with every configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub schema: u32,
    pub kind: Kind,
    pub umbra_version: String,
    /// The set's folder as given (informative: shards may see it under other paths).
    pub set: String,
    /// Scene names in set order.
    pub scenes: Vec<String>,
    pub method: String,
    /// `--mask` (None: each scene's `[inputs] mask`).
    pub mask: Option<String>,
    /// Whether eval draws the per-scene overlay and heatmap.
    pub pictures: bool,
    /// `--scorer`: cpu, gpu or auto (see `pipeline::ScorerChoice`).
    #[serde(default = "default_scorer")]
    pub scorer: String,
    pub configs: Vec<ConfigSpec>,
    pub ablate: Option<AblateSpec>,
    pub tradeoff: Option<TradeoffSpec>,
    /// This run's part of a sharded plan (None: the whole plan).
    pub shard: Option<Shard>,
    /// umbra's method: `--confidence` (score the estimator's gray confidence).
    #[serde(default)]
    pub confidence: bool,
    /// umbra's method: `--tolerance-gap` (None: the default, 0.1).
    #[serde(default)]
    pub tolerance_gap: Option<f64>,
}

impl Plan {
    /// A plan of `kind` over `set` with `configs` (unsharded).
    pub fn new(kind: Kind, set: &SceneSet, method: Method, mask: Option<&str>, configs: Vec<ConfigSpec>) -> Plan {
        Plan {
            schema: SCHEMA,
            kind,
            umbra_version: env!("CARGO_PKG_VERSION").to_string(),
            set: set.dir.display().to_string(),
            scenes: set.scenes.iter().map(|s| s.name.clone()).collect(),
            method: method.name().to_string(),
            mask: mask.map(str::to_string),
            pictures: false,
            scorer: "auto".to_string(),
            configs,
            ablate: None,
            tradeoff: None,
            shard: None,
            confidence: false,
            tolerance_gap: None,
        }
    }

    /// umbra's options as this plan sets them (the thesis's method ignores them).
    pub fn umbra_options(&self) -> crate::search::UmbraOptions {
        let mut o = crate::search::UmbraOptions { confidence: self.confidence, ..Default::default() };
        if let Some(gap) = self.tolerance_gap {
            o.tolerance_gap = gap;
        }
        o
    }

    /// Number of items (scenes × configurations).
    pub fn items(&self) -> usize {
        self.scenes.len() * self.configs.len()
    }

    /// The scene and configuration indices of item `i` (scene-major).
    pub fn item(&self, i: usize) -> (usize, usize) {
        (i / self.configs.len().max(1), i % self.configs.len().max(1))
    }

    /// The configuration called `key`.
    pub fn config(&self, key: &str) -> Option<&ConfigSpec> {
        self.configs.iter().find(|c| c.key == key)
    }

    /// Where item (scene, config) keeps its row, relative to the output folder.
    pub fn row_path(&self, scene: &str, config: &str) -> PathBuf {
        match self.kind {
            Kind::Eval => PathBuf::from("scenes").join(format!("{scene}.json")),
            _ => PathBuf::from("runs").join(scene).join(format!("{config}.json")),
        }
    }

    /// The plan file's name: `plan.json`, or `plan-K-of-N.json` for a shard.
    pub fn file_name(&self) -> String {
        shard::plan_file_name(self.shard)
    }

    /// Equal plans up to the set's path and the shard: parts of one experiment.
    pub fn same_experiment(&self, other: &Plan) -> bool {
        let strip = |p: &Plan| Plan { set: String::new(), shard: None, ..p.clone() };
        strip(self) == strip(other)
    }

    /// The scorer choice, parsed.
    pub fn scorer_choice(&self) -> Result<ScorerChoice> {
        ScorerChoice::parse(&self.scorer).ok_or_else(|| {
            Error::input(
                "command line",
                "--scorer",
                format!("unknown scorer {:?} (known: cpu, gpu, auto)", self.scorer),
            )
        })
    }

    /// The method, parsed.
    pub fn method(&self) -> Result<Method> {
        Method::parse(&self.method)
            .ok_or_else(|| Error::input("plan", "method", format!("unknown method {:?}", self.method)))
    }
}

/// Reads a plan file.
pub fn read_plan(path: &Path) -> Result<Plan> {
    let bytes = std::fs::read(path).map_err(|error| Error::Read { path: path.to_path_buf(), error })?;
    let plan: Plan = serde_json::from_slice(&bytes)
        .map_err(|e| Error::input(path, "plan", format!("not an umbra plan file: {e}")))?;
    if plan.schema != SCHEMA {
        return Err(Error::input(path, "schema", format!("plan schema {} (this umbra reads {SCHEMA})", plan.schema)));
    }
    Ok(plan)
}

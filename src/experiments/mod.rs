//! The thesis's experiments (chapter 5) over a set of scenes: `eval` (Tables 4 and 5: per scene
//! the initial and final IoU and angle to the truth), `ablate` (Table 2, appendix A and the
//! resolution study of Table 3) and `tradeoff` (time per scene against accuracy, the presets).
//!
//! A *set* is a folder whose subfolders each hold a `scene.toml`, taken in sorted order. Every
//! experiment is a *plan*: scenes × parameter configurations, the *items*, in scene-major
//! order. Each item's outcome is one small JSON *row* file, written atomically as soon as the
//! item finishes, so an interrupted run leaves only complete rows and a re-run resumes (it
//! skips rows whose fingerprint — inputs, parameters, umbra version — still matches). The
//! reports (Markdown, CSV, JSON, charts) are always built from the rows as read back from
//! disk, by the same function for a single run and for `umbra merge` of shards: so shards
//! merged give exactly the reports of one run.
//!
//! A scene that fails (bad file, empty mask) is a row with its error, not a failed command.
//!
//! Scenes run one after another: the scorer already spreads each batch of directions over all
//! cores (rayon), and the per-scene time is the estimate's own wall time only when nothing else
//! competes for the cores.

pub mod ablate;
pub mod charts;
pub mod compare;
pub mod eval;
pub mod heatmap;
pub mod merge;
pub mod report;
pub mod shard;
pub mod tradeoff;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use glam::DVec3;
use image::GrayImage;
use serde::{Deserialize, Serialize};

use crate::mask::{self, Polarity, ShadowMask};
use crate::pipeline::{self, Method, Prepared, ScorerChoice};
use crate::report::write_atomic;
use crate::scene::{Scene, TruthKind};
use crate::search::candidates::candidate_directions;
use crate::search::cap::angle_between;
use crate::search::{Estimate, Observer, SearchEvent, SearchParams};
use crate::shadow::{best_index, Counts, Scorer};
use crate::{Error, Result};

pub use shard::Shard;

/// Version of the plan and row files.
pub const SCHEMA: u32 = 1;

// ---------------------------------------------------------------------------------------------
// Sets

/// One scene of a set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SetScene {
    /// The subfolder's name: the scene's name in every report.
    pub name: String,
    /// Its `scene.toml`.
    pub path: PathBuf,
}

/// A folder of scene folders.
#[derive(Debug, Clone)]
pub struct SceneSet {
    pub dir: PathBuf,
    /// Sorted by name (byte order), which fixes every index, shard and report order.
    pub scenes: Vec<SetScene>,
}

impl SceneSet {
    /// The subfolders of `dir` that hold a `scene.toml`, sorted by name. A folder that is itself
    /// a scene (has a `scene.toml` and no scene subfolders) is a set of one.
    pub fn load(dir: &Path) -> Result<SceneSet> {
        let entries = std::fs::read_dir(dir).map_err(|error| Error::Read { path: dir.to_path_buf(), error })?;
        let mut scenes = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|error| Error::Read { path: dir.to_path_buf(), error })?;
            let path = entry.path();
            let file = path.join("scene.toml");
            if path.is_dir() && file.is_file() {
                scenes.push(SetScene { name: entry.file_name().to_string_lossy().into_owned(), path: file });
            }
        }
        if scenes.is_empty() {
            let file = dir.join("scene.toml");
            if file.is_file() {
                let name = dir
                    .canonicalize()
                    .ok()
                    .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .unwrap_or_else(|| "scene".to_string());
                scenes.push(SetScene { name, path: file });
            } else {
                return Err(Error::input(
                    dir,
                    "SET",
                    "no subfolder holds a scene.toml (a set is a folder of scene folders)",
                ));
            }
        }
        scenes.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(SceneSet { dir: dir.to_path_buf(), scenes })
    }
}

// ---------------------------------------------------------------------------------------------
// Plans, configurations and rows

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

fn default_scorer() -> String {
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

/// How preprocessing treated the scene's true visible shadow: the thesis keeps one contour, so
/// a shadow in several pieces (an object that splits its own shadow, say) loses pieces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShadowCheck {
    /// What was checked: `inputs.masks.gt`, or `visible shadow of the truth` when the scene has
    /// no gt mask but a known light.
    pub source: String,
    /// 8-connected components of the thresholded shadow.
    pub components: usize,
    /// Components with at least one pixel in the preprocessed mask M.
    pub kept_components: usize,
    /// Shadow pixels before preprocessing.
    pub pixels: usize,
    /// Shadow pixels that are not in M.
    pub dropped_pixels: usize,
    /// Pixels of M that were not shadow (holes the contour fill closed).
    pub filled_pixels: usize,
    /// What a reader should know, when anything was lost or added.
    pub note: Option<String>,
}

/// The outcome of one item that ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The mask used, by name (`gt`, `mask`, …) and its size after preprocessing.
    pub mask_name: String,
    pub mask_pixels: usize,
    pub light: [f64; 3],
    pub iou: f64,
    /// TP, FP, FN of the result against M.
    pub counts: [u32; 3],
    pub initial_light: [f64; 3],
    pub initial_iou: f64,
    pub initial_counts: [u32; 3],
    pub truth: Option<[f64; 3]>,
    /// `gt` or `egt`.
    pub truth_kind: Option<String>,
    pub angle_deg: Option<f64>,
    pub initial_angle_deg: Option<f64>,
    /// IoU of the true light's visible shadow against M: what a perfect search would score.
    pub truth_iou: Option<f64>,
    pub candidates: usize,
    /// The scorer that scored the directions (`cpu` or `gpu`).
    #[serde(default)]
    pub scorer: String,
    /// Directions handed to a scorer (`evaluations`, docs/conventions.md).
    pub evaluations: u64,
    /// Time per scene: the estimate's wall time (loading, preprocessing, candidates, refine).
    pub seconds: f64,
    pub seconds_refine: f64,
    /// Eval only: the preprocessing check of the true visible shadow.
    pub shadow_check: Option<ShadowCheck>,
    /// Eval only: the pictures, relative to the output folder.
    pub overlay: Option<String>,
    pub heatmap: Option<String>,
    /// What says this answer may not be trusted (docs/warnings.md), as in the result file.
    #[serde(default)]
    pub warnings: Vec<RowWarning>,
}

/// A warning as a row stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowWarning {
    pub code: String,
    pub message: String,
}

/// One item's row file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub schema: u32,
    pub scene: String,
    pub config: String,
    pub params: SearchParams,
    pub method: String,
    pub mask: Option<String>,
    /// Digest of everything the outcome depends on; a re-run skips rows whose digest matches.
    pub fingerprint: String,
    /// `ok` or `failed`.
    pub status: String,
    pub error: Option<String>,
    pub outcome: Option<Outcome>,
}

impl Row {
    pub fn ok(&self) -> bool {
        self.status == "ok" && self.outcome.is_some()
    }
    /// The row with its timing zeroed: what must agree between runs.
    pub fn without_timing(&self) -> Row {
        let mut r = self.clone();
        if let Some(o) = r.outcome.as_mut() {
            o.seconds = 0.0;
            o.seconds_refine = 0.0;
        }
        r
    }
}

/// Reads the row at `path`; None when it is missing or unreadable (then the item runs again).
pub fn read_row(path: &Path) -> Option<Row> {
    let bytes = std::fs::read(path).ok()?;
    let row: Row = serde_json::from_slice(&bytes).ok()?;
    (row.schema == SCHEMA).then_some(row)
}

/// The rows of every item of `plan` found under `out`, in item order (None where missing).
pub fn load_rows(out: &Path, plan: &Plan) -> Vec<Option<Row>> {
    (0..plan.items())
        .map(|i| {
            let (s, c) = plan.item(i);
            let (scene, config) = (&plan.scenes[s], &plan.configs[c].key);
            read_row(&out.join(plan.row_path(scene, config))).filter(|r| r.scene == *scene && r.config == *config)
        })
        .collect()
}

/// Like `load_rows`, but every row must be there: for the reports.
pub fn load_complete_rows(out: &Path, plan: &Plan) -> Result<Vec<Row>> {
    let rows = load_rows(out, plan);
    let missing: Vec<String> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_none())
        .map(|(i, _)| {
            let (s, c) = plan.item(i);
            format!("{}/{}", plan.scenes[s], plan.configs[c].key)
        })
        .collect();
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(5).map(String::as_str).collect();
        return Err(Error::input(
            out,
            "rows",
            format!(
                "{} of {} results missing ({}{}); run the missing shards (they resume) and merge again",
                missing.len(),
                rows.len(),
                shown.join(", "),
                if missing.len() > 5 { ", …" } else { "" }
            ),
        ));
    }
    Ok(rows.into_iter().flatten().collect())
}

/// Writes `value` as pretty JSON to `path`, atomically, creating its folder.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::Write { path: path.to_path_buf(), error: std::io::Error::other(e) })?;
    write_file(path, &bytes)
}

/// Writes bytes atomically, creating the folder first.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|error| Error::Write { path: dir.to_path_buf(), error })?;
        }
    }
    write_atomic(path, bytes)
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

// ---------------------------------------------------------------------------------------------
// Fingerprints

/// FNV-1a, 64 bits: a stable digest (std's hasher may change between Rust versions).
#[derive(Debug, Clone, Copy)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    pub fn bytes(mut self, bytes: &[u8]) -> Fnv {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        // Length-delimited, so ("ab", "c") and ("a", "bc") differ.
        for b in (bytes.len() as u64).to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    pub fn hex(self) -> String {
        format!("{:016x}", self.0)
    }
}

/// Digest of a scene's inputs as an item sees them: the scene file, the chosen mask's bytes,
/// the method, the mask choice and umbra's version (a glTF file the scene names is not
/// included). Parameters are added per item.
fn scene_digest(scene: &Scene, scene_bytes: &[u8], plan: &Plan) -> Fnv {
    let mut h = Fnv::default()
        .bytes(env!("CARGO_PKG_VERSION").as_bytes())
        .bytes(plan.method.as_bytes())
        .bytes(plan.mask.as_deref().unwrap_or("").as_bytes())
        .bytes(plan.scorer.as_bytes())
        .bytes(scene_bytes);
    // umbra's options only where set, so rows written before they existed still match.
    if plan.confidence || plan.tolerance_gap.is_some() {
        h = h.bytes(format!("confidence {} tolerance_gap {:?}", plan.confidence, plan.tolerance_gap).as_bytes());
    }
    if let Ok((_, path)) = scene.mask_path(plan.mask.as_deref()) {
        h = h.bytes(&std::fs::read(path).unwrap_or_default());
    }
    h
}

fn item_fingerprint(base: Fnv, params: &SearchParams) -> String {
    base.bytes(format!("{} {} {} {} {}", params.alpha_deg, params.r, params.s, params.m, params.n).as_bytes()).hex()
}

// ---------------------------------------------------------------------------------------------
// Scoring: the candidates once per scene

/// The candidates of one scene, scored once so that every configuration of an ablation or a
/// sweep reuses them: they do not depend on α, r, s, m or n (thesis 4.2.1).
///
/// The thesis's method hands the scorer the candidates first, in order, and keeps only the best
/// of them, so the memo keeps only what that needs: per candidate a 64-bit digest of its
/// direction (to recognize the sequence), and the best candidate's index and counts (a sphere's
/// scene has tens of millions of candidates; a full memo would take gigabytes).
pub struct CandidateMemo {
    digests: Vec<u64>,
    best: usize,
    best_counts: Counts,
    /// What every other candidate answers: an empty shadow's counts (IoU 0, never a best).
    other: Counts,
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn direction_digest(v: DVec3) -> u64 {
    mix(v.x.to_bits() ^ mix(v.y.to_bits() ^ mix(v.z.to_bits() ^ 0x9E37_79B9_7F4A_7C15)))
}

impl CandidateMemo {
    /// Scores the scene's candidates once with `scorer`.
    pub fn new(
        prepared: &Prepared,
        scorer: &dyn Scorer,
        cancel: &AtomicBool,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<CandidateMemo> {
        let directions = candidate_directions(&prepared.a, &prepared.b);
        let total = directions.len() as u64;
        let mut counts = Vec::with_capacity(directions.len());
        let mut done = 0u64;
        for chunk in directions.chunks(16_384) {
            if cancel.load(Ordering::Relaxed) {
                return Err(Error::Cancelled);
            }
            counts.extend(scorer.score_batch(chunk)?);
            done += chunk.len() as u64;
            progress(done, total);
        }
        let best = best_index(&counts).unwrap_or(0);
        Ok(CandidateMemo {
            digests: directions.iter().map(|d| direction_digest(*d)).collect(),
            best,
            best_counts: counts.get(best).copied().unwrap_or_default(),
            other: Counts { tp: 0, fp: 0, fn_: prepared.scorer.mask_pixels().max(1) },
        })
    }
}

/// A scorer that answers the scene's candidate sequence from a `CandidateMemo` and passes
/// everything else on. Candidates other than the best answer IoU 0 (with a non-empty union,
/// so the exact comparison `Counts::beats` ranks them below any IoU > 0): the search then
/// picks the same initial estimate with the same counts, first on ties. Observers of the
/// `Candidates` event see those stand-in counts; the experiments record only the result.
pub struct MemoScorer<'a> {
    pub inner: &'a dyn Scorer,
    pub memo: &'a CandidateMemo,
    /// How far into the candidate sequence the search has come.
    cursor: AtomicUsize,
}

impl<'a> MemoScorer<'a> {
    pub fn new(inner: &'a dyn Scorer, memo: &'a CandidateMemo) -> MemoScorer<'a> {
        MemoScorer { inner, memo, cursor: AtomicUsize::new(0) }
    }
}

impl Scorer for MemoScorer<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn score_batch(&self, directions: &[DVec3]) -> Result<Vec<Counts>> {
        let start = self.cursor.load(Ordering::Relaxed);
        let known = self.memo.digests.get(start..start + directions.len());
        if let Some(known) = known {
            if directions.iter().zip(known).all(|(d, k)| direction_digest(*d) == *k) {
                self.cursor.store(start + directions.len(), Ordering::Relaxed);
                return Ok((start..start + directions.len())
                    .map(|i| if i == self.memo.best { self.memo.best_counts } else { self.memo.other })
                    .collect());
            }
        }
        self.inner.score_batch(directions)
    }
}

/// The search of `method` with `scorer` (pipeline::run with a scorer of the caller's choice)
/// and umbra's default options.
pub fn search(
    prepared: &Prepared,
    scorer: &dyn Scorer,
    method: Method,
    params: &SearchParams,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    search_with(prepared, scorer, method, params, &crate::search::UmbraOptions::default(), cancel, observe)
}

/// `search` with umbra's options (the plan's `--confidence`, `--tolerance-gap`).
pub fn search_with(
    prepared: &Prepared,
    scorer: &dyn Scorer,
    method: Method,
    params: &SearchParams,
    umbra: &crate::search::UmbraOptions,
    cancel: &AtomicBool,
    observe: &mut Observer,
) -> Result<Estimate> {
    pipeline::run_with(prepared, scorer, method, params, umbra, cancel, observe)
}

// ---------------------------------------------------------------------------------------------
// The preprocessing check

/// The thresholded foreground of a gray mask, as preprocessing saw it before keeping one
/// contour (polarity-corrected value above Otsu's level).
pub fn foreground(gray: &GrayImage, black: bool, level: u8) -> Vec<bool> {
    gray.pixels().map(|p| if black { 255 - p.0[0] } else { p.0[0] } > level).collect()
}

/// 8-connected component labels (0 = background, 1.. = components) and the component count;
/// 8-connectivity is how the contour tracing joins foreground pixels.
pub fn components(pixels: &[bool], width: usize) -> (Vec<u32>, usize) {
    let height = pixels.len().checked_div(width).unwrap_or(0);
    let mut label = vec![0u32; pixels.len()];
    let mut count = 0u32;
    let mut stack = Vec::new();
    for start in 0..pixels.len() {
        if !pixels[start] || label[start] != 0 {
            continue;
        }
        count += 1;
        label[start] = count;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = ((i % width) as i64, (i / width) as i64);
            for dy in -1..=1i64 {
                for dx in -1..=1i64 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= width as i64 || ny >= height as i64 {
                        continue;
                    }
                    let j = ny as usize * width + nx as usize;
                    if pixels[j] && label[j] == 0 {
                        label[j] = count;
                        stack.push(j);
                    }
                }
            }
        }
    }
    (label, count as usize)
}

/// Compares a true shadow (before preprocessing) with what preprocessing kept of it.
pub fn shadow_check(source: &str, shadow: &[bool], width: usize, kept: &ShadowMask) -> ShadowCheck {
    let (labels, count) = components(shadow, width);
    let mut kept_labels = vec![false; count + 1];
    let (mut pixels, mut dropped, mut filled) = (0, 0, 0);
    for (i, (&s, &m)) in shadow.iter().zip(&kept.pixels).enumerate() {
        pixels += s as usize;
        match (s, m) {
            (true, true) => kept_labels[labels[i] as usize] = true,
            (true, false) => dropped += 1,
            (false, true) => filled += 1,
            (false, false) => {}
        }
    }
    let kept_components = kept_labels.iter().filter(|&&k| k).count();
    let mut parts = Vec::new();
    if kept_components < count {
        parts.push(format!("preprocessing keeps {kept_components} of {count} shadow components; {dropped} px dropped"));
    } else if dropped > 0 {
        parts.push(format!("preprocessing drops {dropped} px of the shadow"));
    }
    if filled > 0 {
        parts.push(format!("{filled} px of holes filled"));
    }
    ShadowCheck {
        source: source.to_string(),
        components: count,
        kept_components,
        pixels,
        dropped_pixels: dropped,
        filled_pixels: filled,
        note: if parts.is_empty() { None } else { Some(parts.join("; ")) },
    }
}

/// The check for a prepared scene: its `gt` mask when it lists one (the chosen mask's own
/// preprocessing when that is the gt), else the visible shadow of a known (gt) light. A gt
/// mask that cannot be read or preprocessed is reported in the check's note; it does not fail
/// the estimate, which may use another mask.
fn check_truth_shadow(prepared: &Prepared) -> Option<ShadowCheck> {
    match try_check_truth_shadow(prepared) {
        Ok(check) => check,
        Err(e) => Some(ShadowCheck {
            source: "inputs.masks.gt".into(),
            components: 0,
            kept_components: 0,
            pixels: 0,
            dropped_pixels: 0,
            filled_pixels: 0,
            note: Some(format!("the gt mask cannot be checked: {e}")),
        }),
    }
}

fn try_check_truth_shadow(prepared: &Prepared) -> Result<Option<ShadowCheck>> {
    let scene = &prepared.scene;
    let width = prepared.mask.width as usize;
    if let Some((_, path)) = scene.inputs.masks.iter().find(|(n, _)| n == "gt") {
        let field = "inputs.masks.gt";
        let gray = mask::load_gray(path, field)?;
        let black = scene.inputs.mask_black;
        let polarity = if black { Polarity::Black } else { Polarity::White };
        let (kept, report) = if *path == prepared.mask_path {
            (prepared.mask.clone(), prepared.preprocess.clone())
        } else {
            mask::preprocess(&gray, polarity, path, field)?
        };
        let shadow = foreground(&gray, black, report.otsu_level);
        return Ok(Some(shadow_check(field, &shadow, gray.width() as usize, &kept)));
    }
    match scene.truth {
        Some(t) if t.kind == TruthKind::Gt => {
            let shadow = prepared.scorer.visible_shadow(t.light);
            let gray = GrayImage::from_fn(prepared.mask.width, prepared.mask.height, |x, y| {
                image::Luma([if shadow[y as usize * width + x as usize] { 255 } else { 0 }])
            });
            let source = "visible shadow of the truth";
            match mask::preprocess(&gray, Polarity::White, &scene.path, "truth.light") {
                Ok((kept, _)) => Ok(Some(shadow_check(source, &shadow, width, &kept))),
                // The truth casts no visible shadow in the mask: nothing preprocessing could keep.
                Err(_) => Ok(Some(shadow_check(
                    source,
                    &shadow,
                    width,
                    &ShadowMask {
                        width: prepared.mask.width,
                        height: prepared.mask.height,
                        pixels: vec![false; shadow.len()],
                    },
                ))),
            }
        }
        _ => Ok(None),
    }
}

// ---------------------------------------------------------------------------------------------
// Running a plan

/// What a run reports as it goes (the CLI draws progress bars from these).
#[derive(Debug)]
pub enum Progress<'a> {
    /// Items this run (or shard) owns, and how many of them were already complete on disk.
    Planned { items: usize, resumed: usize },
    /// An item starts (`number` counts from 1 among the items that run).
    Started { scene: &'a str, config: &'a str, number: usize, of: usize },
    /// Directions scored in the current item (candidates, then caps).
    Directions { done: u64, total: u64 },
    /// An item's row is on disk.
    Finished { row: &'a Row },
}

/// What a run did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunCounts {
    /// Items this run owns.
    pub items: usize,
    /// Found complete on disk and skipped.
    pub resumed: usize,
    /// Run now.
    pub ran: usize,
    /// Of all owned items, those whose row is a failure.
    pub failed: usize,
}

/// Options of a run.
pub struct RunOptions<'a> {
    /// Recompute every item even where a matching row exists.
    pub force: bool,
    pub cancel: &'a AtomicBool,
}

/// Everything one scene's items share.
struct SceneWork {
    /// The scene's index in the plan.
    index: usize,
    scene: Scene,
    digest: Fnv,
    seconds_load: f64,
    /// Choosing and opening the scorer (a GPU's start-up).
    seconds_scorer: f64,
    prepared: Option<std::result::Result<Prepared, String>>,
    memo: Option<CandidateMemo>,
    seconds_candidates: f64,
}

/// Runs the items of `plan` (its shard's, if any) that have no matching row under `out`, and
/// writes each row as it finishes. Cancelling leaves the rows finished so far; the item in
/// progress is dropped and `Error::Cancelled` returned.
pub fn run_plan(
    plan: &Plan,
    set: &SceneSet,
    out: &Path,
    options: &RunOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunCounts> {
    let method = plan.method()?;
    std::fs::create_dir_all(out).map_err(|error| Error::Write { path: out.to_path_buf(), error })?;
    write_json(&out.join(plan.file_name()), plan)?;

    let owned: Vec<usize> = (0..plan.items()).filter(|&i| plan.shard.is_none_or(|s| s.selects(i))).collect();
    // First pass: which owned items are already done (cheap: reads rows and scene files).
    let mut digests: HashMap<usize, std::result::Result<(Scene, Fnv, f64), String>> = HashMap::new();
    let mut todo = Vec::new();
    let mut counts = RunCounts { items: owned.len(), ..RunCounts::default() };
    for &i in &owned {
        let (s, c) = plan.item(i);
        let entry = digests.entry(s).or_insert_with(|| load_scene(&set.scenes[s], plan));
        let done = match (entry, options.force) {
            (Ok((_, digest, _)), false) => {
                let fingerprint = item_fingerprint(*digest, &plan.configs[c].params);
                read_row(&out.join(plan.row_path(&plan.scenes[s], &plan.configs[c].key)))
                    .filter(|r| r.ok() && r.fingerprint == fingerprint && pictures_present(out, plan, r))
            }
            _ => None,
        };
        match done {
            Some(row) => {
                counts.resumed += 1;
                counts.failed += !row.ok() as usize;
            }
            None => todo.push(i),
        }
    }
    progress(&Progress::Planned { items: owned.len(), resumed: counts.resumed });

    let mut current: Option<(usize, SceneWork)> = None;
    for (number, &i) in todo.iter().enumerate() {
        if options.cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let (s, c) = plan.item(i);
        let config = &plan.configs[c];
        progress(&Progress::Started {
            scene: &plan.scenes[s],
            config: &config.key,
            number: number + 1,
            of: todo.len(),
        });
        if current.as_ref().map(|(cs, _)| *cs) != Some(s) {
            current = None;
            // Loaded again for timing: the per-scene time includes loading the scene file.
            match load_scene(&set.scenes[s], plan) {
                Ok((scene, digest, seconds_load)) => {
                    current = Some((
                        s,
                        SceneWork {
                            index: s,
                            scene,
                            digest,
                            seconds_load,
                            seconds_scorer: 0.0,
                            prepared: None,
                            memo: None,
                            seconds_candidates: 0.0,
                        },
                    ));
                }
                Err(message) => {
                    let row = failed_row(plan, s, config, String::new(), message);
                    finish(out, plan, &row, &mut counts, progress)?;
                    continue;
                }
            }
        }
        let Some((_, work)) = current.as_mut() else { continue };
        let row = match run_item(plan, method, work, config, out, options.cancel, progress) {
            Ok(row) => row,
            Err(Error::Cancelled) => return Err(Error::Cancelled),
            // A file that cannot be written fails the run, not the scene.
            Err(e @ Error::Write { .. }) => return Err(e),
            Err(e) => failed_row(plan, s, config, item_fingerprint(work.digest, &config.params), e.to_string()),
        };
        finish(out, plan, &row, &mut counts, progress)?;
    }
    Ok(counts)
}

fn finish(
    out: &Path,
    plan: &Plan,
    row: &Row,
    counts: &mut RunCounts,
    progress: &mut dyn FnMut(&Progress),
) -> Result<()> {
    write_json(&out.join(plan.row_path(&row.scene, &row.config)), row)?;
    counts.ran += 1;
    counts.failed += !row.ok() as usize;
    progress(&Progress::Finished { row });
    Ok(())
}

/// Whether a row's pictures are on disk, and there when the plan wants them.
fn pictures_present(out: &Path, plan: &Plan, row: &Row) -> bool {
    let Some(o) = &row.outcome else { return true };
    let wanted = plan.kind == Kind::Eval && plan.pictures;
    (!wanted || o.overlay.is_some())
        && [&o.overlay, &o.heatmap].iter().all(|p| p.as_ref().is_none_or(|p| out.join(p).is_file()))
}

/// Loads a scene and its digest; the error as text (it goes into a row).
fn load_scene(entry: &SetScene, plan: &Plan) -> std::result::Result<(Scene, Fnv, f64), String> {
    let started = Instant::now();
    let bytes = std::fs::read(&entry.path).map_err(|e| format!("{}: cannot read: {e}", entry.path.display()))?;
    let scene = Scene::load(&entry.path).map_err(|e| e.to_string())?;
    let digest = scene_digest(&scene, &bytes, plan);
    Ok((scene, digest, started.elapsed().as_secs_f64()))
}

fn failed_row(plan: &Plan, s: usize, config: &ConfigSpec, fingerprint: String, error: String) -> Row {
    Row {
        schema: SCHEMA,
        scene: plan.scenes[s].clone(),
        config: config.key.clone(),
        params: config.params,
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        fingerprint,
        status: "failed".to_string(),
        error: Some(error),
        outcome: None,
    }
}

fn counts3(c: Counts) -> [u32; 3] {
    [c.tp, c.fp, c.fn_]
}

/// Runs one item: prepares the scene on its first item, scores the candidates once, then the
/// configuration's search; eval also draws the pictures and checks the preprocessing.
fn run_item(
    plan: &Plan,
    method: Method,
    work: &mut SceneWork,
    config: &ConfigSpec,
    out: &Path,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Row> {
    config.params.validate()?;
    if work.prepared.is_none() {
        let choice = plan.scorer_choice()?;
        let started = Instant::now();
        let prepared = pipeline::prepare(work.scene.clone(), plan.mask.as_deref()).and_then(|mut p| {
            // The scene's whole job decides `auto`: its candidates and every configuration here.
            let refine: u64 = plan.configs.iter().map(|c| c.params.refine_evaluations()).sum();
            p.use_scorer(choice, p.a.len() as u64 * p.b.len() as u64 + refine)?;
            Ok(p)
        });
        // Opening a GPU is part of the scene's time; preprocessing reports its own share.
        work.seconds_scorer =
            (started.elapsed().as_secs_f64() - prepared.as_ref().map_or(0.0, |p| p.seconds_preprocess)).max(0.0);
        work.prepared = Some(prepared.map_err(|e| e.to_string()));
    }
    let prepared = match work.prepared.as_ref() {
        Some(Ok(p)) => p,
        // The error as preprocessing gave it (it names the file and the field).
        Some(Err(message)) => {
            return Ok(failed_row(
                plan,
                work.index,
                config,
                item_fingerprint(work.digest, &config.params),
                message.clone(),
            ))
        }
        None => return Err(Error::input(&work.scene.path, "scene", "not prepared")),
    };
    let seconds_prepare = prepared.seconds_preprocess;
    // Eval runs one configuration per scene: it scores the candidates in the search itself.
    // Ablations and sweeps score them once per scene and replay them for every configuration.
    let replay = plan.kind != Kind::Eval;
    if replay && work.memo.is_none() {
        let started = Instant::now();
        let memo = CandidateMemo::new(prepared, prepared.search_scorer(), cancel, &mut |done, total| {
            progress(&Progress::Directions { done, total })
        })?;
        work.seconds_candidates = started.elapsed().as_secs_f64();
        work.memo = Some(memo);
    }
    let memo_scorer = work.memo.as_ref().filter(|_| replay).map(|memo| MemoScorer::new(prepared.search_scorer(), memo));
    let scorer: &dyn Scorer = match &memo_scorer {
        Some(m) => m,
        None => prepared.search_scorer(),
    };

    let mut caps = heatmap::CapCollector::default();
    let want_caps = plan.kind == Kind::Eval && plan.pictures;
    let umbra_options = plan.umbra_options();
    let estimate =
        search_with(prepared, scorer, method, &config.params, &umbra_options, cancel, &mut |event: &SearchEvent| {
            if let SearchEvent::Progress { done, total } = event {
                progress(&Progress::Directions { done: *done, total: *total });
            }
            if want_caps {
                caps.observe(event);
            }
        })?;
    // The estimate's wall time as one `umbra estimate` would spend it: loading, preprocessing,
    // the candidates (scored once per scene when replayed) and the refinement.
    let seconds_candidates = if replay { work.seconds_candidates } else { estimate.seconds_candidates };
    let seconds =
        work.seconds_load + work.seconds_scorer + seconds_prepare + seconds_candidates + estimate.seconds_refine;

    let truth = prepared.scene.truth;
    let mut outcome = Outcome {
        mask_name: prepared.mask_name.clone(),
        mask_pixels: prepared.mask.count(),
        light: estimate.result.light.to_array(),
        iou: estimate.result.counts.iou(),
        counts: counts3(estimate.result.counts),
        initial_light: estimate.initial.light.to_array(),
        initial_iou: estimate.initial.counts.iou(),
        initial_counts: counts3(estimate.initial.counts),
        truth: truth.map(|t| t.light.to_array()),
        truth_kind: truth.map(|t| t.kind.as_str().to_string()),
        angle_deg: truth.map(|t| angle_between(estimate.result.light, t.light).to_degrees()),
        initial_angle_deg: truth.map(|t| angle_between(estimate.initial.light, t.light).to_degrees()),
        truth_iou: truth.map(|t| prepared.scorer.score(t.light).iou()),
        candidates: estimate.candidates,
        scorer: scorer.name().to_string(),
        evaluations: estimate.evaluations,
        seconds,
        seconds_refine: estimate.seconds_refine,
        shadow_check: None,
        overlay: None,
        heatmap: None,
        warnings: crate::pipeline::warnings_after(prepared, estimate.result.light, estimate.result.counts.iou())
            .into_iter()
            .map(|w| RowWarning { code: w.code.to_string(), message: w.message })
            .collect(),
    };
    let scene_name = &plan.scenes[work.index];
    if plan.kind == Kind::Eval {
        outcome.shadow_check = check_truth_shadow(prepared);
        if plan.pictures {
            let overlay_rel = format!("overlays/{scene_name}.png");
            let png = eval::overlay_picture(prepared, &estimate, &outcome, scene_name)?;
            write_file(&out.join(&overlay_rel), &png)?;
            outcome.overlay = Some(overlay_rel);
            if !caps.caps.is_empty() {
                let heatmap_rel = format!("heatmaps/{scene_name}.png");
                let title = format!("{scene_name}: IoU over each cap (φ radial, θ around), chosen sectors by level");
                let img = heatmap::render(&caps.caps, truth.map(|t| t.light), &title)?;
                write_file(&out.join(&heatmap_rel), &crate::report::overlay::png_bytes(&img)?)?;
                outcome.heatmap = Some(heatmap_rel);
            }
        }
    }
    Ok(Row {
        schema: SCHEMA,
        scene: scene_name.clone(),
        config: config.key.clone(),
        params: config.params,
        method: plan.method.clone(),
        mask: plan.mask.clone(),
        fingerprint: item_fingerprint(work.digest, &config.params),
        status: "ok".to_string(),
        error: None,
        outcome: Some(outcome),
    })
}

//! The trace of one estimate: every stage's inputs and outputs (A and B, every candidate's
//! IoU, each cap's center, α and m × n IoU grid, each chosen sector, timings), for the app and
//! the reports. Built from the search's events by `TraceRecorder`.

use glam::DVec3;
use serde::Serialize;

use crate::mask::PreprocessReport;
use crate::search::cap::ChosenSector;
use crate::search::{SearchEvent, SearchParams};
use crate::shadow::Counts;

#[derive(Debug, Clone, Serialize)]
pub struct TracePoints {
    pub a: Vec<[f64; 3]>,
    pub b: Vec<[f64; 3]>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TraceCandidates {
    /// Directions scored (A × B pairs with z > 0).
    pub count: usize,
    /// IoU of normalize(a − b) as `iou[a][b]`; null where the pair points below the plane.
    pub iou: Vec<Vec<Option<f32>>>,
    /// Index into A and B of the best pair, its direction and counts.
    pub best_pair: [usize; 2],
    pub best_light: [f64; 3],
    pub best_counts: Counts,
}

#[derive(Debug, Clone, Serialize)]
pub struct TraceCap {
    pub index: usize,
    pub center: [f64; 3],
    pub alpha_deg: f64,
    pub m: usize,
    pub n: usize,
    /// IoU per sample, `iou[ring][column]`: ring i at φ = (i+1)α/m, column j at θ = 2π(j+1)/n.
    pub iou: Vec<Vec<f32>>,
    /// The best sample's ring and column, direction and counts.
    pub best_sample: [usize; 2],
    pub best_light: [f64; 3],
    pub best_counts: Counts,
    /// The sector descent, level by level (half-open sample ranges).
    pub sectors: Vec<ChosenSector>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Trace {
    pub schema: u32,
    pub scene: String,
    pub mask: String,
    pub method: String,
    pub params: SearchParams,
    pub preprocess: Option<PreprocessReport>,
    pub points: Option<TracePoints>,
    pub candidates: Option<TraceCandidates>,
    pub caps: Vec<TraceCap>,
    pub result_light: Option<[f64; 3]>,
    pub seconds: Option<crate::report::result::Seconds>,
    /// umbra's method only (absent for the thesis's): its global stage, local optimizer paths
    /// and near-best region.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub umbra: Option<TraceUmbra>,
}

/// What umbra's method did, for the trace.
#[derive(Debug, Clone, Serialize, Default)]
pub struct TraceUmbra {
    /// The global stage's directions and their integer IoU (combined over views).
    pub grid: Vec<[f64; 3]>,
    pub grid_scores: Vec<f32>,
    pub grid_best: usize,
    /// The local optimizer's best vertex after each iteration, per seed.
    pub paths: Vec<Vec<[f64; 3]>>,
    pub region: Option<crate::search::Uncertainty>,
}

/// Collects search events into a `Trace`.
pub struct TraceRecorder {
    pub trace: Trace,
    a: Vec<DVec3>,
    b: Vec<DVec3>,
}

impl TraceRecorder {
    pub fn new(scene: &str, mask: &str, method: &str, params: SearchParams) -> TraceRecorder {
        TraceRecorder {
            trace: Trace {
                schema: 1,
                scene: scene.to_string(),
                mask: mask.to_string(),
                method: method.to_string(),
                params,
                preprocess: None,
                points: None,
                candidates: None,
                caps: Vec::new(),
                result_light: None,
                seconds: None,
                umbra: None,
            },
            a: Vec::new(),
            b: Vec::new(),
        }
    }

    pub fn observe(&mut self, event: &SearchEvent) {
        match event {
            SearchEvent::Points { a, b } => {
                self.a = a.to_vec();
                self.b = b.to_vec();
                self.trace.points = Some(TracePoints {
                    a: a.iter().map(|p| p.to_array()).collect(),
                    b: b.iter().map(|p| p.to_array()).collect(),
                });
            }
            SearchEvent::Candidates { counts, best, directions } => {
                // Candidates come in A × B order with z ≤ 0 pairs dropped: walk the same order.
                let mut next = counts.iter();
                let mut best_pair = [0, 0];
                let mut k = 0;
                let iou = self
                    .a
                    .iter()
                    .enumerate()
                    .map(|(ia, pa)| {
                        self.b
                            .iter()
                            .enumerate()
                            .map(|(ib, pb)| {
                                if (*pa - *pb).z > 0.0 {
                                    if k == *best {
                                        best_pair = [ia, ib];
                                    }
                                    k += 1;
                                    next.next().map(|c| c.iou() as f32)
                                } else {
                                    None
                                }
                            })
                            .collect()
                    })
                    .collect();
                self.trace.candidates = Some(TraceCandidates {
                    count: counts.len(),
                    iou,
                    best_pair,
                    best_light: directions[*best].to_array(),
                    best_counts: counts[*best],
                });
            }
            SearchEvent::CapScored { cap, center, alpha_rad, m, n, samples, counts, best } => {
                self.trace.caps.push(TraceCap {
                    index: *cap,
                    center: center.to_array(),
                    alpha_deg: alpha_rad.to_degrees(),
                    m: *m,
                    n: *n,
                    iou: counts.chunks(*n).map(|row| row.iter().map(|c| c.iou() as f32).collect()).collect(),
                    best_sample: [best / n, best % n],
                    best_light: samples[*best].to_array(),
                    best_counts: counts[*best],
                    sectors: Vec::new(),
                });
            }
            SearchEvent::SectorChosen { cap, sector, .. } => {
                if let Some(c) = self.trace.caps.iter_mut().find(|c| c.index == *cap) {
                    c.sectors.push(*sector);
                }
            }
            SearchEvent::Progress { .. } => {}
            SearchEvent::Grid { samples, scores, best } => {
                let u = self.trace.umbra.get_or_insert_with(TraceUmbra::default);
                u.grid = samples.iter().map(|v| v.to_array()).collect();
                u.grid_scores = scores.iter().map(|&s| s as f32).collect();
                u.grid_best = *best;
            }
            SearchEvent::LocalStep { seed, light, .. } => {
                let u = self.trace.umbra.get_or_insert_with(TraceUmbra::default);
                if u.paths.len() <= *seed {
                    u.paths.resize(*seed + 1, Vec::new());
                }
                u.paths[*seed].push(light.to_array());
            }
            SearchEvent::Region { region } => {
                self.trace.umbra.get_or_insert_with(TraceUmbra::default).region = Some((*region).clone());
            }
        }
    }
}

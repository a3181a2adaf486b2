//! `umbra bench`: how fast each scorer is, on scenes built here so every machine measures the
//! same work: a unit cube and the synthetic sets' non-convex L-shaped block, with 256 × 256 masks (the thesis's
//! setting) and 1280 × 960 masks. Beside it, the thesis's Table 6 (one rendered frame per
//! direction, about 5 ms each).

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;
use crate::scene::object::box_mesh;
use crate::search::cap::cap_samples;
use crate::search::{candidates::shadow_points, estimate_thesis, SearchParams};
use crate::shadow::{CpuScorer, Scorer};
use crate::Result;

/// The thesis's Table 6: m × n, rendered frames, average time of one loop (seconds).
pub const THESIS_TABLE6: [(u32, u32, u64, f64); 5] = [
    (10, 36, 360, 2.0),
    (97, 449, 43_553, 228.0),
    (129, 513, 66_177, 337.0),
    (161, 577, 92_897, 487.0),
    (257, 1025, 263_425, 1447.0),
];

/// The objects benchmarked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BenchObject {
    Cube,
    NonConvex,
}

impl BenchObject {
    pub fn name(self) -> &'static str {
        match self {
            BenchObject::Cube => "cube",
            BenchObject::NonConvex => "non-convex",
        }
    }

    pub fn mesh(self) -> Mesh {
        match self {
            BenchObject::Cube => box_mesh(DVec3::ONE),
            // The non-convex object the synthetic sets ship (assets/objects/l_block.gltf).
            BenchObject::NonConvex => crate::synth::l_block_mesh(),
        }
    }
}

/// A benchmark scene: the thesis's viewing setup (camera about 10 units away, 35° up, a field
/// of view that shows the 1-unit object at about 50 pixels in 256 × 256), scaled to the size.
pub struct BenchScene {
    pub object: BenchObject,
    pub camera: Camera,
    pub mesh: Mesh,
    pub light: DVec3,
    pub mask: Vec<bool>,
}

pub fn bench_scene(object: BenchObject, width: u32, height: u32) -> BenchScene {
    // The thesis's K: f = 483.149 for 256 pixels, the same field of view at every size.
    let fov_y = 2.0 * (128.0f64 / 483.149).atan().to_degrees();
    let k = Camera::k_from_fov_y(fov_y, width, height);
    let (ce, ca) = (35f64.to_radians(), 250f64.to_radians());
    let eye = DVec3::new(ce.cos() * ca.cos(), ce.cos() * ca.sin(), ce.sin()) * 10.0;
    let camera = Camera::look_at(eye, DVec3::new(0.3, 0.3, 0.0), k, width, height);
    let (le, la) = (50f64.to_radians(), 20f64.to_radians());
    let light = DVec3::new(le.cos() * la.cos(), le.cos() * la.sin(), le.sin());
    let mesh = object.mesh();
    let mask = CpuScorer::new(&camera, &mesh, &vec![false; (width * height) as usize]).visible_shadow(light);
    BenchScene { object, camera, mesh, light, mask }
}

/// One scorer on one scene.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    pub scorer: String,
    pub object: &'static str,
    pub width: u32,
    pub height: u32,
    pub mask_pixels: usize,
    pub directions_per_second: f64,
    pub seconds_per_cap_129x513: f64,
    pub default_search_seconds: f64,
    pub default_search_evaluations: u64,
    pub peak_memory_mib: f64,
}

/// Peak resident memory of this process so far (Linux), MiB.
pub fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Best of `repeats` wall times of `f`.
fn best_time(repeats: usize, mut f: impl FnMut()) -> f64 {
    (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Measures `scorer` on `scene`: a 129 × 513 cap around a direction 3° off the truth (the
/// realistic load of a refinement), and the default search end to end (candidates included).
pub fn measure(scorer: &dyn Scorer, scene: &BenchScene, repeats: usize) -> Result<BenchRow> {
    let off = (scene.light + DVec3::new(0.04, -0.03, 0.0)).normalize();
    let cap = cap_samples(off, 30f64.to_radians(), 129, 513);
    // A failing scorer stops the benchmark instead of timing its failure.
    scorer.score_batch(&cap)?;
    let cap_seconds = best_time(repeats, || {
        let _ = std::hint::black_box(scorer.score_batch(&cap));
    });
    let a = scene.mesh.object_points();
    let b = shadow_points(&scene.camera, &scene.mask);
    let params = SearchParams::default();
    let mut evaluations = 0;
    let mut failure = None;
    let search_seconds =
        best_time(repeats, || match estimate_thesis(scorer, &a, &b, &params, &AtomicBool::new(false), &mut |_| {}) {
            Ok(e) => evaluations = e.evaluations,
            Err(e) => failure = Some(e),
        });
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(BenchRow {
        scorer: scorer.name().to_string(),
        object: scene.object.name(),
        width: scene.camera.width,
        height: scene.camera.height,
        mask_pixels: scene.mask.iter().filter(|&&m| m).count(),
        directions_per_second: cap.len() as f64 / cap_seconds,
        seconds_per_cap_129x513: cap_seconds,
        default_search_seconds: search_seconds,
        default_search_evaluations: evaluations,
        peak_memory_mib: peak_memory_mib(),
    })
}

/// One row of the comparison with Table 6: one cap of m × n scored (r = 1, s = 0, as the
/// thesis timed it).
#[derive(Debug, Clone, Serialize)]
pub struct Table6Row {
    pub m: u32,
    pub n: u32,
    pub frames: u64,
    pub thesis_seconds: f64,
    pub umbra_seconds: f64,
    pub speedup: f64,
}

pub fn table6(scorer: &dyn Scorer, scene: &BenchScene, repeats: usize) -> Result<Vec<Table6Row>> {
    THESIS_TABLE6
        .iter()
        .map(|&(m, n, frames, thesis_seconds)| {
            let cap = cap_samples(scene.light, 30f64.to_radians(), m as usize, n as usize);
            // A failing scorer stops the benchmark instead of timing its failure.
            scorer.score_batch(&cap)?;
            let umbra_seconds = best_time(repeats, || {
                let _ = std::hint::black_box(scorer.score_batch(&cap));
            });
            Ok(Table6Row { m, n, frames, thesis_seconds, umbra_seconds, speedup: thesis_seconds / umbra_seconds })
        })
        .collect()
}

/// Times `umbra estimate`'s whole work on a scene written to `dir` (loading included), as
/// `evaluations / seconds.total` reads it.
pub fn whole_command(dir: &Path, scene: &BenchScene) -> Result<(u64, f64)> {
    use crate::base::write_atomic;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let img =
        image::GrayImage::from_fn(w, h, |x, y| image::Luma([if scene.mask[(y * w + x) as usize] { 255 } else { 0 }]));
    write_atomic(&dir.join("mask.png"), &crate::report::overlay::png_bytes_gray(&img)?)?;
    let rows = crate::base::mat3_rows;
    let fmt = |r: [f64; 3]| format!("[{}, {}, {}]", r[0], r[1], r[2]);
    let (k, r) = (rows(scene.camera.k), rows(scene.camera.r));
    let toml = format!(
        "[camera]\nimage_size = [{w}, {h}]\nK = [{}, {}, {}]\nR = [{}, {}, {}]\nt = {}\n\n[marker]\nsize = 1.0\n\n[object]\nkind = \"box\"\nsize = [1.0, 1.0, 1.0]\n\n[inputs]\nmask = \"mask.png\"\n",
        fmt(k[0]), fmt(k[1]), fmt(k[2]), fmt(r[0]), fmt(r[1]), fmt(r[2]), fmt(scene.camera.t.to_array())
    );
    let path = dir.join("scene.toml");
    write_atomic(&path, toml.as_bytes())?;
    let started = Instant::now();
    let estimate = estimate_from_file(&path, None, crate::search::Method::Thesis)?;
    Ok((estimate.evaluations, started.elapsed().as_secs_f64()))
}

/// What `umbra estimate SCENE [--mask MASK] --method METHOD` computes with default parameters,
/// from the scene file: loading, preparing and the search, not cancelled, unobserved.
fn estimate_from_file(
    path: &Path,
    mask: Option<&str>,
    method: crate::search::Method,
) -> Result<crate::search::Estimate> {
    let prepared = crate::pipeline::prepare(crate::pipeline::load_scene(path)?, mask)?;
    crate::pipeline::run(&prepared, method, &SearchParams::default(), &AtomicBool::new(false), &mut |_| {})
}

/// The photo masks' figures (`--mask photo`): one route on one rendered scene.
#[derive(Debug, Clone, Serialize)]
pub struct PhotoBenchRow {
    /// "pair" or "single".
    pub route: &'static str,
    pub width: u32,
    pub height: u32,
    /// Median seconds to extract the mask from the photos (reading them included).
    pub extraction_seconds: f64,
    /// Median seconds of the whole `umbra estimate --mask photo --scorer cpu` work (loading the
    /// scene, extracting, preparing, umbra's search).
    pub estimate_seconds: f64,
    /// The estimate's angle to the rendered light, degrees.
    pub angle_deg: f64,
    pub repeats: usize,
}

/// Renders a photo pair of the unit cube at `width × height` (the bench camera, the marker,
/// a plain ground) into `dir`, and times both photo routes on it: the mask's extraction and the
/// whole estimate, `repeats` times each (medians).
pub fn photo_masks(dir: &Path, width: u32, height: u32, repeats: usize) -> Result<Vec<PhotoBenchRow>> {
    use crate::base::write_atomic;
    let scene = bench_scene(BenchObject::Cube, width, height);
    let marker_size = 1.6;
    for (file, with_object) in [("frame.png", false), ("frame_with_object.png", true)] {
        let style = crate::render::FrameStyle { with_object, marker_size, light: scene.light, sun_radius_deg: None };
        let img = crate::render::render_frame(&scene.camera, &scene.mesh, style);
        write_atomic(&dir.join(file), &crate::report::overlay::png_bytes(&img)?)?;
    }
    let rows = crate::base::mat3_rows;
    let fmt = |r: [f64; 3]| format!("[{}, {}, {}]", r[0], r[1], r[2]);
    let (k, r) = (rows(scene.camera.k), rows(scene.camera.r));
    let l = scene.light;
    let scene_text = |frame: &str| {
        format!(
            "[camera]\nimage_size = [{width}, {height}]\nK = [{}, {}, {}]\nR = [{}, {}, {}]\nt = {}\ntransfer = \"linear\"\n\n\
             [marker]\nsize = {marker_size}\n\n[object]\nkind = \"box\"\nsize = [1.0, 1.0, 1.0]\n\n\
             [inputs]\n{frame}frame_with_object = \"frame_with_object.png\"\n\n[truth]\nlight = [{}, {}, {}]\nkind = \"gt\"\n",
            fmt(k[0]),
            fmt(k[1]),
            fmt(k[2]),
            fmt(r[0]),
            fmt(r[1]),
            fmt(r[2]),
            fmt(scene.camera.t.to_array()),
            l.x,
            l.y,
            l.z
        )
    };
    let mut out = Vec::new();
    for (route, frame) in [("pair", "frame = \"frame.png\"\n"), ("single", "")] {
        let path = dir.join(format!("scene_{route}.toml"));
        write_atomic(&path, scene_text(frame).as_bytes())?;
        let loaded = crate::pipeline::load_scene(&path)?;
        let mut extraction = Vec::new();
        let mut whole = Vec::new();
        let mut angle_deg = f64::NAN;
        for _ in 0..repeats.max(1) {
            let started = Instant::now();
            crate::pipeline::photo_mask(&loaded)?;
            extraction.push(started.elapsed().as_secs_f64());
            let started = Instant::now();
            let estimate = estimate_from_file(&path, Some(crate::scene::PHOTO_MASK), crate::search::Method::Umbra)?;
            whole.push(started.elapsed().as_secs_f64());
            angle_deg = crate::base::angle_between(estimate.result.light, l).to_degrees();
        }
        out.push(PhotoBenchRow {
            route,
            width,
            height,
            extraction_seconds: median_of(&mut extraction),
            estimate_seconds: median_of(&mut whole),
            angle_deg,
            repeats: repeats.max(1),
        });
    }
    Ok(out)
}

/// The marker detector's figures: one rendered frame of a tag.
#[derive(Debug, Clone, Serialize)]
pub struct MarkerBenchRow {
    pub width: u32,
    pub height: u32,
    /// The tag's black square, its longest side in pixels.
    pub marker_px: f64,
    /// Median seconds of `pose::detect::detect` (every threshold pass on both images, the
    /// codes read, the corners refined).
    pub detect_seconds: f64,
    /// Tags found (1 when all is well).
    pub found: usize,
    /// Median seconds of `pose::detect::track`: the tag found again from corners 3 px off the
    /// detected ones (the motion between two video frames), in a window around them.
    pub track_seconds: f64,
    /// Whether the tracker found the tag (the same id, corners within 0.5 px of detection's).
    pub tracked: bool,
    /// Mean distance of the refined corners from the true ones, pixels.
    pub corner_error_px: f64,
    pub repeats: usize,
}

/// Renders a 10 cm tag36h11 (id 17) on white paper seen from 0.7 m at 45° elevation on a textured floor at
/// `width × height` (50° vertical field of view, linear values) and times the detector and the
/// tracker on it. With `save`, the frame is written there too (PNG), for other detectors.
pub fn marker_detection(
    width: u32,
    height: u32,
    repeats: usize,
    save: Option<&std::path::Path>,
) -> Result<MarkerBenchRow> {
    use crate::pose::refine::GrayF;
    let size = 0.1;
    let tag = crate::synth::marker::TagPattern::tag36h11(17)?;
    let (e, a) = (45f64.to_radians(), 30f64.to_radians());
    let eye = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin()) * 0.7;
    let camera = Camera::look_at(eye, DVec3::ZERO, Camera::k_from_fov_y(50.0, width, height), width, height);
    let ground = |q: glam::DVec2| {
        tag.color_at(q, size).unwrap_or_else(|| {
            // The printed paper: a white margin of two cells around the tag.
            if q.x.abs() < 0.75 * size && q.y.abs() < 0.75 * size {
                return [0.85; 3];
            }
            let g = 0.45 + 0.05 * ((q.x * 90.0).sin() * (q.y * 70.0).cos());
            [g, g * 0.95, g * 0.9]
        })
    };
    let scenery = crate::render::Scenery { ground: &ground, object_color: [0.5; 3], shadow_factor: 0.5, sky: [0.6; 3] };
    let empty = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    let style =
        crate::render::FrameStyle { with_object: false, marker_size: size, light: DVec3::Z, sun_radius_deg: None };
    let frame = image::DynamicImage::ImageRgb8(crate::render::render_frame_with(&camera, &empty, style, &scenery));
    let gray = frame.to_luma8();
    if let Some(path) = save {
        crate::base::write_atomic(path, &crate::report::overlay::png_bytes_gray(&gray)?)?;
    }
    let linear = GrayF::from_image(&frame, crate::base::images::Transfer::Linear);
    let truth = crate::pose::solve::object_corners(size).map(|p| camera.project(p).unwrap_or_default());
    let marker_px = (0..4).map(|i| truth[i].distance(truth[(i + 1) % 4])).fold(0.0, f64::max);
    // A first, untimed call builds the family's code table, which is kept for the process.
    crate::pose::detect::detect(&gray, &linear, &["tag36h11"])
        .map_err(|e| crate::Error::input("umbra bench", "marker.family", e))?;
    let (detect_seconds, found) = timed(repeats, || {
        crate::pose::detect::detect(&gray, &linear, &["tag36h11"])
            .map_err(|e| crate::Error::input("umbra bench", "marker.family", e))
    })?;
    let tag17 = found.iter().find(|m| m.id == 17);
    let corner_error_px =
        tag17.map_or(f64::NAN, |m| m.corners().iter().zip(&truth).map(|(c, t)| c.distance(*t)).sum::<f64>() / 4.0);
    // The tracker, from the corners moved 3 px as by the motion between two frames.
    let previous = tag17.map_or(truth, |m| m.corners()).map(|c| c + glam::DVec2::new(3.0, -2.0));
    let (track_seconds, again) = timed(repeats, || {
        crate::pose::detect::track(&gray, &linear, "tag36h11", 17, &previous)
            .map_err(|e| crate::Error::input("umbra bench", "marker.family", e))
    })?;
    let tracked = match (again, tag17) {
        (Some(t), Some(d)) => t.corners().iter().zip(d.corners()).all(|(a, b)| a.distance(b) < 0.5),
        _ => false,
    };
    Ok(MarkerBenchRow {
        width,
        height,
        marker_px,
        detect_seconds,
        found: found.len(),
        track_seconds,
        tracked,
        corner_error_px,
        repeats: repeats.max(1),
    })
}

/// The marker detector on a frame of the user's own.
#[derive(Debug, Clone, Serialize)]
pub struct FrameBenchRow {
    /// The file, as given.
    pub frame: String,
    pub width: u32,
    pub height: u32,
    /// Median seconds of `pose::detect::detect` for `family`.
    pub detect_seconds: f64,
    /// Markers found (whole ones: those cut by the frame's edge are not counted).
    pub found: usize,
    pub repeats: usize,
}

/// Times the detector of `family` on the image at `path` (its stored values taken as sRGB, as a
/// photo's), after one untimed call.
pub fn marker_detection_in(path: &Path, family: &str, repeats: usize) -> Result<FrameBenchRow> {
    use crate::pose::refine::GrayF;
    let img = crate::base::images::read_image(path, "frame")?;
    let gray = img.to_luma8();
    let linear = GrayF::from_image(&img, crate::base::images::Transfer::Srgb);
    let run = || {
        crate::pose::detect::detect(&gray, &linear, &[family])
            .map_err(|e| crate::Error::input("umbra bench", "--family", e))
    };
    run()?;
    let (detect_seconds, found) = timed(repeats, run)?;
    Ok(FrameBenchRow {
        frame: path.display().to_string(),
        width: gray.width(),
        height: gray.height(),
        detect_seconds,
        found: found.len(),
        repeats: repeats.max(1),
    })
}

/// `work` run `repeats` times (at least once): the median seconds of a run and the last result.
fn timed<T>(repeats: usize, mut work: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let started = Instant::now();
        last = Some(work()?);
        times.push(started.elapsed().as_secs_f64());
    }
    let last = last.ok_or_else(|| crate::Error::input("umbra bench", "--repeats", "no run"))?;
    Ok((median_of(&mut times), last))
}

fn median_of(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

/// A stream's figures (`umbra bench --live`): per stage, the median and 95th percentile over
/// the frames, milliseconds, and the filtered light's accuracy.
#[derive(Debug, Clone, Serialize)]
pub struct LiveBenchRow {
    pub width: u32,
    pub height: u32,
    pub frames: usize,
    /// Frames whose pose came from tracking, and whose light from the warm start.
    pub tracked: usize,
    pub warm: usize,
    /// (stage, median ms, p95 ms): decode, pose, evidence, search, filter, latency.
    pub stages: Vec<(&'static str, f64, f64)>,
    /// Mean angle of the filtered light to the truth over the second half, degrees, and the
    /// mean frame-to-frame change there.
    pub filtered_error_deg: f64,
    pub jitter_deg: f64,
}

/// Renders a `frames`-frame orbit under a steady sun (`synth::sequence`) into `dir` and runs
/// the stream's estimator over it, frame by frame, as `umbra live` does.
pub fn live_stream(dir: &Path, width: u32, height: u32, frames: usize) -> Result<LiveBenchRow> {
    use crate::synth::sequence::{write_sequence, SequenceOptions};
    let options = SequenceOptions { frames, width, height, ..SequenceOptions::default() };
    let never = std::sync::atomic::AtomicBool::new(false);
    let written = write_sequence(dir, &options, &never, &mut |_, _| {})?;
    let scene = crate::scene::ParsedScene::load(&written.scene)?;
    let live = crate::live::LiveOptions::default();
    let mut estimator = crate::live::LiveEstimator::new(scene, &live)?;
    let spec = crate::live::SourceSpec::parse(&dir.join("frames").to_string_lossy())?;
    let mut lines = Vec::new();
    crate::live::run_stream(&mut estimator, &spec, &live, &never, &mut |line, _, _| lines.push(line.clone()))?;
    let stage = |name: &'static str, f: &dyn Fn(&crate::live::FrameLine) -> f64| {
        let mut v: Vec<f64> = lines.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v.get(((v.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN);
        (name, at(0.5), at(0.95))
    };
    let stages = vec![
        stage("decode", &|l| l.stages_ms.decode),
        stage("pose", &|l| l.stages_ms.pose),
        stage("evidence", &|l| l.stages_ms.evidence),
        stage("search", &|l| l.stages_ms.search),
        stage("filter", &|l| l.stages_ms.filter),
        stage("latency", &|l| l.latency_ms),
    ];
    let second_half: Vec<(glam::DVec3, glam::DVec3)> = lines
        .iter()
        .zip(&written.truth)
        .skip(frames / 2)
        .filter_map(|(l, t)| {
            Some((glam::DVec3::from_array(l.filtered.as_ref()?.light), glam::DVec3::from_array(t.light)))
        })
        .collect();
    let n = second_half.len().max(1) as f64;
    let filtered_error_deg =
        second_half.iter().map(|(f, t)| crate::base::angle_between(*f, *t).to_degrees()).sum::<f64>() / n;
    let jitter_deg =
        second_half.windows(2).map(|w| crate::base::angle_between(w[0].0, w[1].0).to_degrees()).sum::<f64>()
            / (n - 1.0).max(1.0);
    Ok(LiveBenchRow {
        width,
        height,
        frames: lines.len(),
        tracked: lines.iter().filter(|l| l.status == "tracked").count(),
        warm: lines.iter().filter(|l| l.search == Some("warm")).count(),
        stages,
        filtered_error_deg,
        jitter_deg,
    })
}

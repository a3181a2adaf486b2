//! `umbra bench [SCENE…] [--json PATH]`: directions per second, time per 129 × 513 cap, time
//! of the default search and peak memory for each scorer, on built-in scenes (cube and
//! non-convex block, 256 × 256 and 1280 × 960) and any scene files given; and the thesis's
//! Table 6 side by side with umbra's times.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use umbra::base::write_atomic;
use umbra::bench::{
    bench_scene, marker_detection, measure, photo_masks, table6, whole_command, BenchObject, BenchRow, BenchScene,
    MarkerBenchRow, PhotoBenchRow, Table6Row,
};
use umbra::shadow::{CpuScorer, GpuScorer, Scorer};

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Scene files to measure besides the built-in scenes.
    pub scenes: Vec<PathBuf>,
    /// Write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the Markdown report to a file as well as stdout.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Timed repetitions per figure (the best is kept).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Skip the 1280 × 960 scenes.
    #[arg(long)]
    pub quick: bool,
    /// Measure only the marker detector and tracker (and OpenCV's ArUco detector beside them,
    /// when Python with cv2 is installed).
    #[arg(long)]
    pub markers: bool,
    /// With `--markers`: photos or frames of your own to time the detector on as well (stored
    /// values taken as sRGB), with OpenCV's detector beside it where it has the family.
    #[arg(long = "frame", value_name = "PATH")]
    pub frames: Vec<PathBuf>,
    /// With `--frame`: the marker family to look for in them.
    #[arg(long, default_value = "tag36h11")]
    pub family: String,
    /// Measure only the stream's path (umbra live): a rendered 640 × 480 orbit under a steady
    /// sun, per stage (decode, pose, shadow evidence, search, filter) and the whole latency.
    #[arg(long)]
    pub live: bool,
    /// With `--live`: frames of the orbit.
    #[arg(long, default_value_t = 60)]
    pub live_frames: usize,
    /// Scorers to measure: cpu, gpu (any adapter, software ones too), or auto (the CPU, and
    /// the GPU when it is a hardware one).
    #[arg(long, default_value = "auto")]
    pub scorer: String,
}

#[derive(Debug, Serialize)]
struct BenchReport {
    machine: String,
    rows: Vec<BenchRow>,
    table6: Vec<Table6Row>,
    whole_command: WholeCommand,
    /// The photo masks (`--mask photo`) at 640 × 480, both routes.
    photo_masks: Vec<PhotoBenchRow>,
    /// The marker detector on a rendered tag, 640 × 480 (and 1280 × 960 without `--quick`).
    marker_detection: Vec<MarkerBenchRow>,
    /// OpenCV's ArUco detector on the same frames, where Python with cv2 is installed.
    opencv: Option<OpenCvFigures>,
}

/// OpenCV's figures beside umbra's marker rows.
#[derive(Debug, Serialize)]
struct OpenCvFigures {
    version: String,
    /// What was run.
    detector: &'static str,
    /// One per marker row, in its order: median seconds and markers found.
    rows: Vec<OpenCvRow>,
}

#[derive(Debug, Serialize, serde::Deserialize)]
struct OpenCvRow {
    seconds: f64,
    found: usize,
}

/// The detector OpenCV's figures are of: its ArUco detector with AprilTag's dictionary of the
/// family and sub-pixel corner refinement, on the very frames umbra's rows time.
const OPENCV_DETECTOR: &str = "cv2.aruco.ArucoDetector, DICT_APRILTAG_*, CORNER_REFINE_SUBPIX";

/// OpenCV's name of the dictionary of an AprilTag family, where it has one.
fn opencv_dictionary(family: &str) -> Option<&'static str> {
    match umbra::pose::detect::family_by_name(family)?.name {
        "tag16h5" => Some("DICT_APRILTAG_16h5"),
        "tag25h9" => Some("DICT_APRILTAG_25h9"),
        "tag36h10" => Some("DICT_APRILTAG_36h10"),
        "tag36h11" => Some("DICT_APRILTAG_36h11"),
        _ => None,
    }
}

const OPENCV_SCRIPT: &str = r#"
import json, sys, time
import cv2
params = cv2.aruco.DetectorParameters()
params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, sys.argv[2]))
detector = cv2.aruco.ArucoDetector(dictionary, params)
repeats = int(sys.argv[1])
rows = []
for path in sys.argv[3:]:
    image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    detector.detectMarkers(image)  # a first, untimed call, as umbra's tables are built once
    times, found = [], 0
    for _ in range(repeats):
        started = time.perf_counter()
        corners, ids, _ = detector.detectMarkers(image)
        times.append(time.perf_counter() - started)
        found = 0 if ids is None else len(ids)
    times.sort()
    rows.append({"seconds": times[len(times) // 2], "found": found})
print(json.dumps({"version": cv2.__version__, "rows": rows}))
"#;

/// OpenCV's detector for `family` timed on `frames` by `python3` (or `$UMBRA_PYTHON`); `None`, with a note,
/// where Python or cv2 is missing or the script fails.
fn opencv_figures(frames: &[PathBuf], repeats: usize, family: &str) -> Option<OpenCvFigures> {
    let Some(dictionary) = opencv_dictionary(family) else {
        eprintln!("bench: no OpenCV figures (OpenCV has no dictionary of {family})");
        return None;
    };
    if frames.is_empty() {
        return None;
    }
    let python = std::env::var("UMBRA_PYTHON").unwrap_or_else(|_| "python3".into());
    let output = std::process::Command::new(&python)
        .arg("-c")
        .arg(OPENCV_SCRIPT)
        .arg(repeats.to_string())
        .arg(dictionary)
        .args(frames)
        .output();
    let output = match output {
        Ok(o) if o.status.success() => o,
        Ok(o) => {
            let why = String::from_utf8_lossy(&o.stderr);
            eprintln!("bench: no OpenCV figures ({})", why.lines().last().unwrap_or("the script failed"));
            return None;
        }
        Err(e) => {
            eprintln!("bench: no OpenCV figures ({python}: {e})");
            return None;
        }
    };
    #[derive(serde::Deserialize)]
    struct Printed {
        version: String,
        rows: Vec<OpenCvRow>,
    }
    let printed: Printed = serde_json::from_slice(&output.stdout).ok()?;
    Some(OpenCvFigures { version: printed.version, detector: OPENCV_DETECTOR, rows: printed.rows })
}

/// The marker rows at `sizes`, each frame saved in `dir` for OpenCV's run beside them.
fn marker_rows(
    sizes: &[(u32, u32)],
    repeats: usize,
    dir: &std::path::Path,
) -> Result<(Vec<MarkerBenchRow>, Option<OpenCvFigures>)> {
    eprintln!("bench: marker detection …");
    let mut rows = Vec::new();
    let mut frames = Vec::new();
    for &(w, h) in sizes {
        let frame = dir.join(format!("marker_{w}x{h}.png"));
        rows.push(marker_detection(w, h, repeats, Some(&frame))?);
        frames.push(frame);
    }
    let opencv = opencv_figures(&frames, repeats, "tag36h11");
    Ok((rows, opencv))
}

/// umbra's detector on frames of the user's own, one row each (name, size, median seconds,
/// markers found), and OpenCV's beside them.
fn frame_rows(
    frames: &[PathBuf],
    family: &str,
    repeats: usize,
) -> Result<(Vec<umbra::bench::FrameBenchRow>, Option<OpenCvFigures>)> {
    let mut rows = Vec::new();
    for path in frames {
        eprintln!("bench: markers in {} …", path.display());
        rows.push(umbra::bench::marker_detection_in(path, family, repeats)?);
    }
    Ok((rows, opencv_figures(frames, repeats, family)))
}

#[derive(Debug, Serialize)]
struct WholeCommand {
    description: &'static str,
    evaluations: u64,
    seconds_total: f64,
    directions_per_second: f64,
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cpu}, {} threads", rayon::current_num_threads())
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GpuWanted {
    No,
    Yes,
    HardwareOnly,
}

pub fn run(args: BenchArgs) -> Result<()> {
    if let Some(p) = &args.json {
        super::check_output_path(p, "--json", None)?;
    }
    if let Some(p) = &args.markdown {
        super::check_output_path(p, "--markdown", None)?;
    }
    let cancel = super::cancel_flag();
    let (want_cpu, want_gpu) = match args.scorer.as_str() {
        "cpu" => (true, GpuWanted::No),
        "gpu" => (false, GpuWanted::Yes),
        "auto" => (true, GpuWanted::HardwareOnly),
        other => {
            return Err(umbra::Error::input(
                "command line",
                "--scorer",
                format!("unknown scorer {other:?} (known: cpu, gpu, auto)"),
            )
            .into())
        }
    };
    let marker_sizes: &[(u32, u32)] = if args.quick { &[(640, 480)] } else { &[(640, 480), (1280, 960)] };
    if args.live {
        return run_live(&args);
    }
    if args.markers {
        let dir = tempfile_dir()?;
        let rows = marker_rows(marker_sizes, args.repeats.max(5), &dir);
        let _ = std::fs::remove_dir_all(&dir);
        let (rows, opencv) = rows?;
        let (frames, frames_opencv) = frame_rows(&args.frames, &args.family, args.repeats.max(5))?;
        let mut md = String::new();
        marker_markdown(&mut md, &rows, opencv.as_ref());
        frames_markdown(&mut md, &frames, frames_opencv.as_ref(), &args.family);
        print!("{md}");
        if let Some(path) = &args.markdown {
            write_atomic(path, md.as_bytes())?;
        }
        if let Some(path) = &args.json {
            let json = serde_json::json!({
                "machine": machine(),
                "marker_detection": rows,
                "opencv": opencv,
                "frames": frames,
                "frames_opencv": frames_opencv,
            });
            write_atomic(path, serde_json::to_string_pretty(&json)?.as_bytes())?;
        }
        return Ok(());
    }
    let mut sizes = vec![(256, 256)];
    if !args.quick {
        sizes.push((1280, 960));
    }
    let mut rows = Vec::new();
    let mut cube_256: Option<BenchScene> = None;
    for &(w, h) in &sizes {
        for object in [BenchObject::Cube, BenchObject::NonConvex] {
            if cancel.load(std::sync::atomic::Ordering::Relaxed) {
                return Err(umbra::Error::Cancelled.into());
            }
            eprintln!("bench: {} {w} × {h} …", object.name());
            let scene = bench_scene(object, w, h);
            if want_cpu {
                let cpu = CpuScorer::new(&scene.camera, &scene.mesh, &scene.mask);
                rows.push(measure(&cpu, &scene, args.repeats)?);
            }
            if want_gpu != GpuWanted::No {
                match GpuScorer::new(&scene.camera, &scene.mesh, &scene.mask, want_gpu == GpuWanted::HardwareOnly) {
                    Ok(gpu) => {
                        let mut row = measure(&gpu, &scene, args.repeats)?;
                        row.scorer = format!("gpu: {}", gpu.adapter_name());
                        rows.push(row);
                    }
                    Err(e) if want_gpu == GpuWanted::Yes => return Err(e.into()),
                    Err(e) => eprintln!("bench: no GPU row ({e})"),
                }
            }
            if object == BenchObject::Cube && w == 256 {
                cube_256 = Some(scene);
            }
        }
    }
    for path in &args.scenes {
        eprintln!("bench: {} …", path.display());
        let scene = umbra::pipeline::load_scene(path)?;
        let prepared = umbra::pipeline::prepare(scene, None)?;
        let s = BenchScene {
            object: BenchObject::Cube,
            camera: prepared.camera,
            mesh: prepared.scene.mesh.clone(),
            light: prepared.scene.truth.as_ref().map_or(glam::DVec3::new(0.3, 0.3, 0.9).normalize(), |t| t.light),
            mask: prepared.mask.pixels.clone(),
        };
        let mut row = measure(&prepared.scorer, &s, args.repeats)?;
        row.object = "scene file";
        rows.push(row);
    }
    let cube = cube_256.unwrap_or_else(|| bench_scene(BenchObject::Cube, 256, 256));
    let cpu = CpuScorer::new(&cube.camera, &cube.mesh, &cube.mask);
    let t6 = table6(&cpu, &cube, args.repeats)?;
    let dir = tempfile_dir()?;
    let (evaluations, seconds_total) = (0..args.repeats.max(1))
        .map(|_| whole_command(&dir, &cube))
        .collect::<umbra::Result<Vec<_>>>()?
        .into_iter()
        .fold((0, f64::INFINITY), |best, r| if r.1 < best.1 { r } else { best });
    eprintln!("bench: photo masks 640 × 480 …");
    let photo = photo_masks(&dir, 640, 480, args.repeats.max(5));
    let markers = marker_rows(marker_sizes, args.repeats.max(5), &dir);
    let _ = std::fs::remove_dir_all(&dir);
    let (markers, opencv) = markers?;
    let report = BenchReport {
        machine: machine(),
        rows,
        table6: t6,
        whole_command: WholeCommand {
            description: "cube, 256 × 256 exact mask, --method thesis, default parameters, from the scene file (loading included)",
            evaluations,
            seconds_total,
            directions_per_second: evaluations as f64 / seconds_total,
        },
        photo_masks: photo?,
        marker_detection: markers,
        opencv,
    };
    let md = markdown(&report, cpu.name());
    print!("{md}");
    if let Some(path) = &args.markdown {
        write_atomic(path, md.as_bytes())?;
    }
    if let Some(path) = &args.json {
        write_atomic(path, &serde_json::to_vec_pretty(&report)?)?;
    }
    Ok(())
}

fn tempfile_dir() -> Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("umbra-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

fn markdown(r: &BenchReport, table6_scorer: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# umbra bench\n\nMachine: {}\n", r.machine);
    let _ = writeln!(s, "| scorer | object | mask | shadow px | directions/s | 129 × 513 cap | default search (evaluations) | peak memory |");
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|");
    for row in &r.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} × {} | {} | {:.0} | {:.1} ms | {:.3} s ({}) | {:.0} MiB |",
            row.scorer,
            row.object,
            row.width,
            row.height,
            row.mask_pixels,
            row.directions_per_second,
            row.seconds_per_cap_129x513 * 1e3,
            row.default_search_seconds,
            row.default_search_evaluations,
            row.peak_memory_mib
        );
    }
    let w = &r.whole_command;
    let _ = writeln!(
        s,
        "\nWhole command ({}): {} evaluations in {:.3} s = {:.0} directions/s.\n",
        w.description, w.evaluations, w.seconds_total, w.directions_per_second
    );
    let _ = writeln!(s, "## Photo masks (`--mask photo`, cube, 640 × 480, CPU scorer, medians)\n");
    let _ = writeln!(s, "| route | extraction | whole estimate | angle to the truth | repeats |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|");
    for p in &r.photo_masks {
        let _ = writeln!(
            s,
            "| {} | {:.1} ms | {:.3} s | {:.4}° | {} |",
            p.route,
            p.extraction_seconds * 1e3,
            p.estimate_seconds,
            p.angle_deg,
            p.repeats
        );
    }
    let _ = writeln!(s);
    marker_markdown(&mut s, &r.marker_detection, r.opencv.as_ref());
    let _ = writeln!(
        s,
        "## Thesis Table 6 beside umbra ({table6_scorer} scorer, cube, 256 × 256, one cap as the thesis timed it)\n"
    );
    let _ = writeln!(s, "| m × n | frames | thesis | umbra | speed-up |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|");
    for t in &r.table6 {
        let thesis = format!("{:02}:{:02}", (t.thesis_seconds / 60.0) as u64, (t.thesis_seconds % 60.0) as u64);
        let _ = writeln!(
            s,
            "| {} × {} | {} | {} | {:.2} ms | {:.0}× |",
            t.m,
            t.n,
            t.frames,
            thesis,
            t.umbra_seconds * 1e3,
            t.speedup
        );
    }
    s
}

/// The marker rows as Markdown, OpenCV's figures beside them where measured.
fn marker_markdown(s: &mut String, rows: &[MarkerBenchRow], opencv: Option<&OpenCvFigures>) {
    let _ = writeln!(s, "## Marker detection (a 10 cm tag36h11 at 0.7 m, 45° elevation, rendered, medians)\n");
    let _ = writeln!(s, "| frame | marker | detection | tracking | OpenCV | tags found | corner error | repeats |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|");
    for (i, m) in rows.iter().enumerate() {
        let cv = opencv
            .and_then(|o| o.rows.get(i))
            .map_or("–".to_string(), |c| format!("{:.1} ms ({} found)", c.seconds * 1e3, c.found));
        let track = if m.tracked { format!("{:.2} ms", m.track_seconds * 1e3) } else { "lost".to_string() };
        let _ = writeln!(
            s,
            "| {} × {} | {:.0} px | {:.1} ms | {} | {} | {} | {:.3} px | {} |",
            m.width,
            m.height,
            m.marker_px,
            m.detect_seconds * 1e3,
            track,
            cv,
            m.found,
            m.corner_error_px,
            m.repeats
        );
    }
    let _ = writeln!(s);
    if let Some(o) = opencv {
        let _ = writeln!(s, "OpenCV {}: {} on the same frames.\n", o.version, o.detector);
    }
}

/// The user's frames as Markdown, OpenCV's figures beside them where measured.
fn frames_markdown(s: &mut String, rows: &[umbra::bench::FrameBenchRow], opencv: Option<&OpenCvFigures>, family: &str) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Marker detection in the given frames ({family}, medians)\n");
    let _ = writeln!(s, "| frame | size | umbra | found | OpenCV | found | repeats |");
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|");
    for (i, r) in rows.iter().enumerate() {
        let cv = opencv.and_then(|o| o.rows.get(i));
        let _ = writeln!(
            s,
            "| {} | {} × {} | {:.1} ms | {} | {} | {} | {} |",
            r.frame,
            r.width,
            r.height,
            r.detect_seconds * 1e3,
            r.found,
            cv.map_or("–".to_string(), |c| format!("{:.1} ms", c.seconds * 1e3)),
            cv.map_or("–".to_string(), |c| c.found.to_string()),
            r.repeats
        );
    }
    let _ = writeln!(s);
}

/// `--live`: the stream's stages on a rendered orbit.
fn run_live(args: &BenchArgs) -> Result<()> {
    if args.live_frames < 2 {
        return Err(umbra::Error::input("command line", "--live-frames", "a stream needs 2 frames or more").into());
    }
    let dir = tempfile_dir()?;
    eprintln!("bench: rendering and following a {}-frame orbit at 640 × 480 …", args.live_frames);
    let row = umbra::bench::live_stream(&dir, 640, 480, args.live_frames);
    let _ = std::fs::remove_dir_all(&dir);
    let row = row?;
    let mut md = String::new();
    let _ = writeln!(md, "## The stream (umbra live), {} × {}, {} frames\n", row.width, row.height, row.frames);
    let _ = writeln!(
        md,
        "{} frames tracked, {} warm-started; filtered light over the second half: {:.3}° from the truth, {:.4}° frame to frame.\n",
        row.tracked, row.warm, row.filtered_error_deg, row.jitter_deg
    );
    let _ = writeln!(md, "| stage | median | p95 |\n|---|---:|---:|");
    for (stage, median, p95) in &row.stages {
        let _ = writeln!(md, "| {stage} | {median:.1} ms | {p95:.1} ms |");
    }
    let _ = writeln!(md, "\nmachine: {}", machine());
    print!("{md}");
    if let Some(path) = &args.markdown {
        write_atomic(path, md.as_bytes())?;
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({ "machine": machine(), "live": row });
        write_atomic(path, serde_json::to_string_pretty(&json)?.as_bytes())?;
    }
    Ok(())
}

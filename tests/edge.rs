//! The light from vertical edges and their shadows (`umbra::annotate::edge`, `umbra egt
//! --edge`): a pole (1 × 1 cm × 30 cm) and a box (20 × 14 × 10 cm) rendered by umbra's own ray
//! caster under known lights and cameras. The clicks are the projections of the true feet, tops
//! and shadow tips (tip = T₃ − (T₃.z / l.z) · l). Checked: exact clicks give the light to
//! 1e-6°, with lens distortion too; clicks off by 1 px give errors the 90 % radius describes,
//! and the radius shrinks with more edges; the projected tip sits where the rendered shadow ends
//! (the construction matches what a person sees); the error cases; the command line.

mod common;

use std::path::Path;
use std::process::Command;

use glam::{DVec2, DVec3};
use image::RgbImage;

use umbra::annotate::edge::{light_from_edges, Click, EdgeClicks, EdgeError, EdgeProblem};
use umbra::base::{angle_between, SplitMix64};
use umbra::render::{render_frame_with, FrameStyle, Scenery};
use umbra::scene::camera::Camera;
use umbra::scene::lens::Distortion;
use umbra::scene::mesh::Mesh;

use common::light;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

/// The pole: 1 × 1 cm, 30 cm tall, centred at (0.12, −0.05). Scene units are metres.
const POLE_CENTRE: DVec2 = DVec2::new(0.12, -0.05);
const POLE_SIDE: f64 = 0.01;
const POLE_HEIGHT: f64 = 0.3;
/// The box: 20 × 14 × 10 cm, centred at (−0.1, 0.12).
const BOX_CENTRE: DVec2 = DVec2::new(-0.1, 0.12);
const BOX_SIZE: DVec3 = DVec3::new(0.2, 0.14, 0.1);

/// An axis-aligned box standing on the plane, centred over `centre`.
fn placed_box(centre: DVec2, size: DVec3) -> Mesh {
    let mut m = common::box_mesh(size);
    for v in &mut m.vertices {
        *v += centre.extend(0.0);
    }
    m
}

/// The pole and the box as one mesh (the renderer takes one).
fn scene_mesh() -> Mesh {
    let mut mesh = placed_box(POLE_CENTRE, DVec3::new(POLE_SIDE, POLE_SIDE, POLE_HEIGHT));
    let other = placed_box(BOX_CENTRE, BOX_SIZE);
    let base = mesh.vertices.len() as u32;
    mesh.vertices.extend(other.vertices);
    mesh.triangles.extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
    mesh
}

/// A vertical edge: its foot on the plane and its height.
#[derive(Clone, Copy)]
struct Edge {
    foot: DVec3,
    height: f64,
}

impl Edge {
    fn top(&self) -> DVec3 {
        self.foot + DVec3::Z * self.height
    }
    /// Where the top's shadow falls: T₃ − (T₃.z / l.z) · l.
    fn tip(&self, light: DVec3) -> DVec3 {
        let top = self.top();
        top - light * (top.z / light.z)
    }
}

/// The corners of a footprint of `size` centred at `centre`, as vertical edges `height` tall.
fn corner_edges(centre: DVec2, size: DVec2, height: f64) -> Vec<Edge> {
    let h = size / 2.0;
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|(sx, sy)| Edge { foot: DVec3::new(centre.x + sx * h.x, centre.y + sy * h.y, 0.0), height })
        .collect()
}

/// The four edges of the pole, then the four of the box.
fn all_edges() -> Vec<Edge> {
    let mut e = corner_edges(POLE_CENTRE, DVec2::splat(POLE_SIDE), POLE_HEIGHT);
    e.extend(corner_edges(BOX_CENTRE, BOX_SIZE.truncate(), BOX_SIZE.z));
    e
}

fn k_matrix(fov_y_deg: f64, width: u32, height: u32) -> glam::DMat3 {
    Camera::k_from_fov_y(fov_y_deg, width, height)
}

/// Cameras around the objects, looking a little down at them.
fn cameras() -> Vec<Camera> {
    let target = DVec3::new(0.0, 0.0, 0.08);
    vec![
        Camera::look_at(DVec3::new(0.5, -0.7, 0.6), target, k_matrix(50.0, 800, 600), 800, 600),
        Camera::look_at(DVec3::new(-0.8, -0.3, 0.45), target, k_matrix(45.0, 640, 480), 640, 480),
        Camera::look_at(DVec3::new(0.2, 0.9, 0.9), target, k_matrix(60.0, 1024, 768), 1024, 768),
    ]
}

/// The exact clicks of `edge` under `light` seen by `camera` (and `lens`, when given: the
/// photo's pixels are distorted).
fn clicks(camera: &Camera, lens: Option<&Distortion>, edge: Edge, light: DVec3) -> EdgeClicks {
    let seen = |p: DVec3| {
        let q = camera.project(p).expect("in front of the camera");
        lens.map_or(q, |d| d.distort_pixel(&camera.k, q))
    };
    EdgeClicks { foot: seen(edge.foot), top: seen(edge.top()), tip: seen(edge.tip(light)) }
}

fn degrees(a: DVec3, b: DVec3) -> f64 {
    angle_between(a, b).to_degrees()
}

// ---------------------------------------------------------------------------------------------
// (a) Exact clicks give the light

#[test]
fn exact_clicks_give_the_light_and_the_heights() {
    let lights = [light(30.0, 40.0), light(225.0, 25.0), light(110.0, 65.0), light(300.0, 15.0)];
    for (c, camera) in cameras().iter().enumerate() {
        for l in lights {
            let edges = all_edges();
            let all: Vec<EdgeClicks> = edges.iter().map(|e| clicks(camera, None, *e, l)).collect();
            let got = light_from_edges(camera, None, &all, 1.0).unwrap();
            assert!(degrees(got.light, l) < 1e-6, "camera {c}: {} vs {l}", got.light);
            assert!(got.warnings.is_empty(), "{:?}", got.warnings);
            for (e, est) in edges.iter().zip(&got.edges) {
                assert!(degrees(est.light, l) < 1e-6);
                assert!((est.height - e.height).abs() < 1e-9, "height {} vs {}", est.height, e.height);
                assert!((est.foot - e.foot).length() < 1e-9 && (est.tip - e.tip(l)).length() < 1e-9);
                assert!(est.residual_deg < 1e-6);
            }
            // One edge alone too.
            let one = light_from_edges(camera, None, &all[..1], 1.0).unwrap();
            assert!(degrees(one.light, l) < 1e-6);
        }
    }
}

#[test]
fn clicks_in_a_distorted_photo_are_undistorted_first() {
    let lens = Distortion { k1: -0.28, k2: 0.09, p1: 0.001, p2: -0.0007, k3: 0.0 };
    let camera = cameras()[0];
    let l = light(30.0, 40.0);
    let all: Vec<EdgeClicks> = all_edges().iter().map(|e| clicks(&camera, Some(&lens), *e, l)).collect();
    let got = light_from_edges(&camera, Some(&lens), &all, 1.0).unwrap();
    assert!(degrees(got.light, l) < 1e-6, "{} vs {l}", got.light);
    // Taken as pinhole pixels, the same clicks give another light: the undistortion matters.
    let pinhole = light_from_edges(&camera, None, &all, 1.0).unwrap();
    assert!(degrees(pinhole.light, l) > 0.05, "{}", degrees(pinhole.light, l));
}

// ---------------------------------------------------------------------------------------------
// (b) Clicks off by a pixel: the errors the radius describes

/// A standard normal draw (Box–Muller).
fn gauss(rng: &mut SplitMix64) -> f64 {
    let u = rng.unit().max(1e-300);
    let v = rng.unit();
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

fn jittered(c: EdgeClicks, rng: &mut SplitMix64, sigma: f64) -> EdgeClicks {
    let mut j = |p: DVec2| p + DVec2::new(gauss(rng), gauss(rng)) * sigma;
    EdgeClicks { foot: j(c.foot), top: j(c.top), tip: j(c.tip) }
}

#[test]
fn clicks_off_by_a_pixel_give_errors_within_the_radius_and_more_edges_shrink_it() {
    let camera = cameras()[0];
    let l = light(30.0, 40.0);
    let exact: Vec<EdgeClicks> = all_edges().iter().map(|e| clicks(&camera, None, *e, l)).collect();
    // The pole's four edges and the box's first two: six edges, 1, 2, 4 and 6 of them.
    let subsets: [&[usize]; 4] = [&[0], &[0, 4], &[0, 2, 4, 6], &[0, 1, 2, 4, 5, 6]];
    let mut radii = Vec::new();
    let mut rng = SplitMix64::new(14_06);
    for subset in subsets {
        let chosen: Vec<EdgeClicks> = subset.iter().map(|&i| exact[i]).collect();
        let predicted = light_from_edges(&camera, None, &chosen, 1.0).unwrap();
        let trace = predicted.covariance[0][0] + predicted.covariance[1][1];
        let trials = 400;
        let (mut inside, mut worst, mut sum_sq) = (0, 0.0f64, 0.0);
        for _ in 0..trials {
            let noisy: Vec<EdgeClicks> = chosen.iter().map(|c| jittered(*c, &mut rng, 1.0)).collect();
            let got = light_from_edges(&camera, None, &noisy, 1.0).unwrap();
            let error = degrees(got.light, l);
            inside += usize::from(error <= got.radius90_deg);
            worst = worst.max(error / got.radius90_deg);
            sum_sq += angle_between(got.light, l).powi(2);
        }
        let coverage = inside as f64 / trials as f64;
        let mse_ratio = sum_sq / trials as f64 / trace;
        println!(
            "{} edges: radius90 {:.4}°, coverage {coverage:.3}, worst error {worst:.2} radius90, mean squared error \
             / predicted {mse_ratio:.3}",
            subset.len(),
            predicted.radius90_deg
        );
        // The circle holds the 90 % ellipse, so at least 90 % of the answers (less 3 standard
        // errors of 400 trials).
        assert!(coverage >= 0.86, "{} edges: coverage {coverage}", subset.len());
        assert!(worst < 3.0, "{} edges: an error of {worst} radius90", subset.len());
        // The covariance is the errors' own, not just an upper bound.
        assert!((0.8..1.25).contains(&mse_ratio), "{} edges: mean squared error / predicted {mse_ratio}", subset.len());
        radii.push(predicted.radius90_deg);
    }
    assert!(radii.windows(2).all(|w| w[1] < w[0]), "radius90 per edge count: {radii:?}");
    assert!(radii[3] < 0.6 * radii[0], "{radii:?}");
}

// ---------------------------------------------------------------------------------------------
// (c) The projected tip is where the rendered shadow ends

const GROUND: f64 = 0.8;
const SHADOW_FACTOR: f64 = 0.45;

fn render(camera: &Camera, light: DVec3) -> RgbImage {
    let ground = |_: DVec2| [GROUND; 3];
    let scenery =
        Scenery { ground: &ground, object_color: [0.85, 0.55, 0.25], shadow_factor: SHADOW_FACTOR, sky: [0.5; 3] };
    render_frame_with(
        camera,
        &scene_mesh(),
        FrameStyle { with_object: true, marker_size: 0.1, light, sun_radius_deg: None },
        &scenery,
    )
}

/// The red value of the pixel that holds the image point `p`.
fn value_at(img: &RgbImage, p: DVec2) -> u8 {
    let inside = p.x >= 0.0 && p.y >= 0.0 && p.x < img.width() as f64 && p.y < img.height() as f64;
    assert!(inside, "{p} lies outside the {} × {} frame", img.width(), img.height());
    img.get_pixel(p.x.floor() as u32, p.y.floor() as u32)[0]
}

/// Of a footprint's top corners, the one whose shadow is the shadow's far end: the farthest
/// along the shadow's direction on the plane.
fn far_corner(edges: &[Edge], light: DVec3) -> Edge {
    let along = -light.truncate().normalize();
    *edges.iter().max_by(|a, b| along.dot(a.foot.truncate()).total_cmp(&along.dot(b.foot.truncate()))).unwrap()
}

#[test]
fn the_projected_tip_sits_where_the_rendered_shadow_ends() {
    let lit = (GROUND * 255.0).round() as u8;
    let dark = (GROUND * SHADOW_FACTOR * 255.0).round() as u8;
    // The shadows run along the footprints' diagonals, so the far end is a right-angled corner
    // seen symmetrically, and 3 px from it stay 2 px from its sides.
    for (camera, l) in
        [(cameras()[0], light(45.0, 40.0)), (cameras()[0], light(225.0, 30.0)), (cameras()[1], light(45.0, 40.0))]
    {
        let img = render(&camera, l);
        let pole = corner_edges(POLE_CENTRE, DVec2::splat(POLE_SIDE), POLE_HEIGHT);
        let boxed = corner_edges(BOX_CENTRE, BOX_SIZE.truncate(), BOX_SIZE.z);
        let mut user = Vec::new();
        for (name, footprint) in [("pole", pole), ("box", boxed)] {
            let edge = far_corner(&footprint, l);
            let tip = edge.tip(l);
            let along = -l.truncate().normalize().extend(0.0);
            let at = |d: f64| camera.project(tip + along * d).unwrap();
            // The plane distance that moves the image point by 3 px along the shadow.
            let step = 3.0 / ((at(1e-4) - at(0.0)).length() / 1e-4);
            let (before, beyond) = (value_at(&img, at(-step)), value_at(&img, at(step)));
            assert!(before.abs_diff(dark) <= 1, "{name}: 3 px before the tip {before}, not shadow ({dark})");
            assert!(beyond.abs_diff(lit) <= 1, "{name}: 3 px beyond the tip {beyond}, not lit ({lit})");
            // Walking along the shadow, the last pixel in full shadow and the first fully lit one
            // bracket the projected tip within 2 px.
            let samples: Vec<(f64, u8)> =
                (-40..=40).map(|i| (i as f64 * 0.1, value_at(&img, at(i as f64 * 0.1 * step / 3.0)))).collect();
            let last_dark = samples.iter().filter(|s| s.1.abs_diff(dark) <= 1).map(|s| s.0).fold(f64::MIN, f64::max);
            let first_lit = samples.iter().filter(|s| s.1.abs_diff(lit) <= 1).map(|s| s.0).fold(f64::MAX, f64::min);
            assert!((-2.0..=0.5).contains(&last_dark), "{name}: shadow ends {last_dark} px from the tip");
            assert!((-0.5..=2.0).contains(&first_lit), "{name}: light starts {first_lit} px from the tip");
            user.push(clicks(&camera, None, edge, l));
        }
        // Those clicks, as a person would place them on this frame, give the light.
        let got = light_from_edges(&camera, None, &user, 1.0).unwrap();
        assert!(degrees(got.light, l) < 1e-6);
    }
}

// ---------------------------------------------------------------------------------------------
// (d) Clicks that give no light

fn problem(result: Result<umbra::annotate::EdgeLight, EdgeError>) -> (usize, EdgeProblem) {
    match result {
        Err(EdgeError::Edge { edge, problem }) => (edge, problem),
        other => panic!("expected an edge's problem, got {other:?}"),
    }
}

#[test]
fn clicks_that_give_no_light_are_refused_naming_the_edge_and_the_click() {
    let camera = cameras()[0];
    let l = light(30.0, 40.0);
    let good = clicks(&camera, None, all_edges()[0], l);
    let run = |bad: EdgeClicks| light_from_edges(&camera, None, &[good, bad], 1.0);

    assert_eq!(light_from_edges(&camera, None, &[], 1.0).unwrap_err(), EdgeError::NoEdges);
    for sigma in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(light_from_edges(&camera, None, &[good], sigma), Err(EdgeError::ClickSigma(_))));
    }
    // The top below the foot in the frame.
    let below = EdgeClicks { top: good.foot + (good.foot - good.top), ..good };
    let (edge, p) = problem(run(below));
    assert_eq!(edge, 1);
    assert!(matches!(p, EdgeProblem::NotAbove { height } if height < 0.0), "{p:?}");
    let message = run(below).unwrap_err().to_string();
    assert!(message.starts_with("edge 2: the top is not above the foot"), "{message}");
    // The tip on the foot.
    let (_, p) = problem(run(EdgeClicks { tip: good.foot + DVec2::new(0.3, 0.4), ..good }));
    assert!(matches!(p, EdgeProblem::TipAtFoot { distance_px } if (distance_px - 0.5).abs() < 1e-9), "{p:?}");
    // A click that is not a number.
    let (_, p) = problem(run(EdgeClicks { top: DVec2::new(f64::NAN, 3.0), ..good }));
    assert_eq!(p, EdgeProblem::NotFinite(Click::Top));

    // A camera that sees the horizon: clicks above it miss the plane.
    let level =
        Camera::look_at(DVec3::new(0.6, -0.8, 0.25), DVec3::new(0.0, 0.0, 0.2), k_matrix(50.0, 800, 600), 800, 600);
    let good = clicks(&level, None, all_edges()[0], l);
    let sky = DVec2::new(400.0, 5.0);
    assert!(level.back_project_to_plane(sky).is_none(), "the top row looks above the horizon");
    let (_, p) = problem(light_from_edges(&level, None, &[EdgeClicks { foot: sky, ..good }], 1.0));
    assert_eq!(p, EdgeProblem::MissesPlane(Click::Foot));
    let (_, p) = problem(light_from_edges(&level, None, &[EdgeClicks { tip: sky, ..good }], 1.0));
    assert_eq!(p, EdgeProblem::MissesPlane(Click::Tip));
    let message = light_from_edges(&level, None, &[EdgeClicks { tip: sky, ..good }], 1.0).unwrap_err().to_string();
    assert!(message.contains("shadow tip click's ray does not meet the marker plane"), "{message}");
    // The top may lie above the horizon: only its height along the edge counts.
    let tall = Edge { foot: DVec3::new(0.0, 0.0, 0.0), height: 1.5 };
    let c = clicks(&level, None, tall, l);
    assert!(level.back_project_to_plane(c.top).is_none());
    assert!(degrees(light_from_edges(&level, None, &[c], 1.0).unwrap().light, l) < 1e-6);

    // Looking straight down the edge: the top hides behind the foot.
    let down = Camera::look_at(DVec3::new(0.0, 0.0, 1.0), DVec3::ZERO, k_matrix(50.0, 800, 600), 800, 600);
    let straight =
        EdgeClicks { foot: DVec2::new(400.0, 300.0), top: DVec2::new(400.0, 300.0), tip: DVec2::new(450.0, 320.0) };
    let (_, p) = problem(light_from_edges(&down, None, &[straight], 1.0));
    assert_eq!(p, EdgeProblem::AlongEdge);
}

#[test]
fn edges_that_disagree_are_warned_about_not_refused() {
    let camera = cameras()[0];
    let edges = all_edges();
    let one = clicks(&camera, None, edges[0], light(30.0, 40.0));
    let other = clicks(&camera, None, edges[4], light(60.0, 40.0));
    let got = light_from_edges(&camera, None, &[one, other], 1.0).unwrap();
    assert_eq!(got.warnings.len(), 1);
    assert_eq!(got.warnings[0].code, "edges_disagree");
    assert!(got.edges.iter().any(|e| e.residual_sigmas > 5.0));
    // Edges that agree within their clicks raise nothing.
    let mut rng = SplitMix64::new(7);
    let l = light(30.0, 40.0);
    let noisy: Vec<EdgeClicks> = edges.iter().map(|e| jittered(clicks(&camera, None, *e, l), &mut rng, 0.5)).collect();
    assert!(light_from_edges(&camera, None, &noisy, 1.0).unwrap().warnings.is_empty());
}

// ---------------------------------------------------------------------------------------------
// The command line: `umbra egt SCENE --edge …`

/// A scene of the demo's camera, pose and marker with no mask and no photos: the edges need none.
fn bare_scene(dir: &Path) -> std::path::PathBuf {
    let demo = std::fs::read_to_string(common::demo_dir().join("scene.toml")).unwrap();
    let camera: String = demo
        .lines()
        .skip_while(|l| !l.starts_with("[camera]"))
        .take_while(|l| !l.starts_with("[object]"))
        .map(|l| format!("{l}\n"))
        .collect();
    let text = format!(
        "# an edge scene\n{camera}[object]\nkind = \"box\"\nsize = [1.0, 1.0, 1.0]\n\n[inputs]\n\n[truth]\nlight = [0.608748602993, 0.426250360690, 0.669130606359]\nkind = \"gt\"\n"
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The demo cube's vertical edges clicked under the demo's light, as `--edge` texts.
fn cube_edge_flags() -> Vec<String> {
    let demo = umbra::pipeline::load_scene(&common::demo_dir().join("scene.toml")).unwrap();
    let l = demo.truth.unwrap().light;
    corner_edges(DVec2::ZERO, DVec2::ONE, 1.0)
        .iter()
        .take(3)
        .map(|e| {
            let c = clicks(&demo.camera, None, *e, l);
            format!("{:.4},{:.4} {:.4},{:.4} {:.4},{:.4}", c.foot.x, c.foot.y, c.top.x, c.top.y, c.tip.x, c.tip.y)
        })
        .collect()
}

fn umbra(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(BIN).args(args).output().expect("run umbra");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn umbra_egt_with_edges_prints_writes_and_saves_the_light() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bare_scene(dir.path());
    let s = scene.to_str().unwrap();
    let flags = cube_edge_flags();
    let json = dir.path().join("edges.json");
    let mut args = vec!["egt", s, "--json", json.to_str().unwrap()];
    for f in &flags {
        args.extend(["--edge", f.as_str()]);
    }
    let (code, stdout, stderr) = umbra(&args);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("edges        3, clicks ± 1 px"), "{stdout}");
    assert!(stdout.contains("azimuth 35.000°  elevation 42.000°"), "{stdout}");
    assert!(stdout.contains("radius90"), "{stdout}");
    assert!(stdout.contains("truth        gt given: 0.000"), "{stdout}");
    assert!(stdout.lines().filter(|l| l.starts_with("edge ") && l.contains("height 1.0000")).count() == 3, "{stdout}");
    let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(file["method"], "edges");
    assert_eq!(file["edges"].as_array().unwrap().len(), 3);
    let radius = file["radius90_deg"].as_f64().unwrap();
    assert!(radius > 0.0 && radius < 1.0, "{radius}");
    assert!(file["covariance"][0][0].as_f64().unwrap() > 0.0);
    assert!(file["angle_to_truth_deg"].as_f64().unwrap() < 1e-3);
    let l: Vec<f64> = file["light"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(degrees(DVec3::new(l[0], l[1], l[2]), light(35.0, 42.0)) < 1e-3);

    // A known truth is replaced only with --force; then kind egt and the radius are saved, the
    // file's comment kept.
    let before = std::fs::read_to_string(&scene).unwrap();
    let mut write = vec!["egt", s, "--edge", flags[0].as_str(), "--click-sigma", "2", "--write"];
    let (code, _, stderr) = umbra(&write);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("truth.kind"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), before);
    write.push("--force");
    let (code, stdout, stderr) = umbra(&write);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    let after = std::fs::read_to_string(&scene).unwrap();
    assert!(after.starts_with("# an edge scene\n") && after.contains("kind = \"egt\""), "{after}");
    let parsed =
        umbra::scene::ParsedScene::from_toml_str(&after.replace("[inputs]", "[inputs]\nmask = \"m.png\""), &scene)
            .unwrap();
    let truth = parsed.truth.unwrap();
    assert!(degrees(truth.light, light(35.0, 42.0)) < 1e-3);
    let saved = truth.radius90_deg.expect("radius90_deg saved");
    assert!(saved > radius, "one edge at 2 px: {saved} against three at 1 px: {radius}");
}

#[test]
fn umbra_egt_refuses_bad_edges_naming_the_flag_and_the_text() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bare_scene(dir.path());
    let s = scene.to_str().unwrap();
    let flags = cube_edge_flags();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--edge", "1,2 3,4 5"], "--edge"),
        (vec!["--edge", "1,2 3,x 5,6"], "\"x\" is not a finite number"),
        (vec!["--edge", "1,2 3,4 5,inf"], "\"inf\" is not a finite number"),
        (vec!["--edge", flags[0].as_str(), "--click-sigma", "0"], "--click-sigma"),
        (vec!["--edge", flags[0].as_str(), "--scorer", "cpu"], "--scorer"),
        (vec!["--click-sigma", "2"], "--click-sigma"),
        (
            vec!["--edge", flags[0].as_str(), "--edge", "300,200 300,300 400,250"],
            "--edge #2 (300,200 300,300 400,250): the top is not above the foot",
        ),
        (vec!["--edge", "300,200 300,100 300.2,200.3"], "the shadow tip is at the foot"),
        (vec!["--edge", "300,200 300,100 300,-5000"], "shadow tip click's ray does not meet the marker plane"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["egt", s];
        args.extend(extra.iter().copied());
        let (code, stdout, stderr) = umbra(&args);
        assert_eq!(code, Some(2), "{extra:?}: {stdout}\n{stderr}");
        assert!(stderr.contains(needle), "{extra:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let (_, _, stderr) = umbra(&["egt", s, "--edge", "1,2 3,4 5"]);
    assert!(stderr.contains("1,2 3,4 5"), "the bad text is named: {stderr}");
}

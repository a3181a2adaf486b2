//! The pose stage on rendered frames with known poses: a 10 cm tag36h11 marker at 640 × 480,
//! seen from 0.5–0.9 m at 35–62° elevation, sharp and blurred, clean and noisy (the setting the
//! issue is judged in); the manual-corners path; the error cases; a distortion round trip; and
//! the light estimated with the detected pose against the light with the true pose.
//!
//! Bounds (stated here and in docs/methods.md "Marker pose"): over the sweep, median rotation error
//! ≤ 0.13° and median translation error ≤ 0.55 % of the distance (the judged thresholds), max
//! rotation error ≤ 0.6°, max translation error ≤ 2 %, median corner error ≤ 0.1 px.
//! `cargo test --release --test pose -- --nocapture` prints the measured figures.

mod common;

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec2, DVec3};
use image::{GrayImage, RgbImage};
use umbra::base::images::{srgb_encode, Transfer};
use umbra::base::mat3_rows;
use umbra::pose::refine::GrayF;
use umbra::pose::{self, detect};
use umbra::render::{render_frame_with, render_linear, FrameStyle, Scenery};
use umbra::scene::camera::Camera;
use umbra::scene::lens::Distortion;
use umbra::scene::mesh::Mesh;
use umbra::scene::Scene;
use umbra::synth::marker::TagPattern;

const W: u32 = 640;
const H: u32 = 480;
const SIZE: f64 = 0.1;

fn angle_deg(a: &DMat3, b: &DMat3) -> f64 {
    let m = a.transpose() * *b;
    // Angle of the relative rotation from its axis–angle form, without acos of a near-1 value.
    let axis = DVec3::new(m.y_axis.z - m.z_axis.y, m.z_axis.x - m.x_axis.z, m.x_axis.y - m.y_axis.x);
    let trace = m.x_axis.x + m.y_axis.y + m.z_axis.z;
    (axis.length()).atan2(trace - 1.0).to_degrees()
}

fn camera(distance: f64, elevation_deg: f64, azimuth_deg: f64, fov_y_deg: f64, aim: DVec3) -> Camera {
    let eye = common::light(azimuth_deg, elevation_deg) * distance;
    Camera::look_at(eye, aim, Camera::k_from_fov_y(fov_y_deg, W, H), W, H)
}

/// A frame of the tag on a mid-gray floor with a faint texture, stored as a camera stores it:
/// rendered in linear light, blurred there (`blur`: Gaussian σ, px, the lens), then sRGB-encoded
/// to 8 bits with Gaussian noise of σ `noise` gray levels.
fn render(cam: &Camera, tag: &TagPattern, blur: f32, noise: f64, seed: u64) -> RgbImage {
    render_sampled(cam, tag, blur, noise, seed, 2)
}

/// [`render`] with `samples` × `samples` coverage samples a pixel (the renderer's antialiasing).
fn render_sampled(cam: &Camera, tag: &TagPattern, blur: f32, noise: f64, seed: u64, samples: u32) -> RgbImage {
    let ground = |q: DVec2| {
        tag.color_at(q, SIZE).unwrap_or_else(|| {
            let g = 0.45 + 0.05 * ((q.x * 90.0).sin() * (q.y * 70.0).cos());
            [g, g * 0.95, g * 0.9]
        })
    };
    let scenery = Scenery { ground: &ground, object_color: [0.8, 0.5, 0.3], shadow_factor: 0.5, sky: [0.6, 0.7, 0.8] };
    let empty = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    let style = FrameStyle { with_object: false, marker_size: SIZE, light: DVec3::Z, sun_radius_deg: None };
    let linear = render_linear(cam, &empty, style, &scenery, samples);
    let mut light =
        image::Rgb32FImage::from_fn(W, H, |x, y| image::Rgb(linear.pixels[(y * W + x) as usize].map(|v| v as f32)));
    if blur > 0.0 {
        light = imageproc::filter::gaussian_blur_f32(&light, blur);
    }
    let mut rng = common::Rng::new(seed);
    RgbImage::from_fn(W, H, |x, y| {
        let n = if noise > 0.0 { gaussian(&mut rng) * noise } else { 0.0 };
        image::Rgb(
            light.get_pixel(x, y).0.map(|v| (srgb_encode(f64::from(v)) * 255.0 + n).round().clamp(0.0, 255.0) as u8),
        )
    })
}

fn gaussian(rng: &mut common::Rng) -> f64 {
    let (u1, u2) = (rng.range(1e-12, 1.0), rng.range(0.0, 1.0));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn true_corners(cam: &Camera) -> [DVec2; 4] {
    pose::solve::object_corners(SIZE).map(|p| cam.project(p).unwrap())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// One frame's errors: rotation (deg), translation (% of distance), mean corner error of the
/// refined and of the detector's quad corners (px).
struct FrameErrors {
    rot: f64,
    trans: f64,
    corner: f64,
    raw_corner: f64,
    raw_rot: f64,
    raw_trans: f64,
    /// The reported σ: rotation (deg) and the translation's (% of distance, length of the 3 σ's).
    rot_sigma: f64,
    trans_sigma: f64,
}

fn measure(cam: &Camera, img: &RgbImage, id: u32) -> FrameErrors {
    let frame = image::DynamicImage::ImageRgb8(img.clone());
    let gray: GrayImage = frame.to_luma8();
    let found =
        detect::detect(&gray, &GrayF::from_image(&frame, Transfer::Srgb), &["tag36h11"]).expect("detector runs");
    let m = found.iter().find(|m| m.id == id).unwrap_or_else(|| panic!("tag {id} not found ({} found)", found.len()));
    // One tag in the frame: anything else is a false detection (on a textured floor).
    assert!(
        found.iter().all(|f| f.id == id),
        "false detections: {:?}",
        found.iter().map(|f| (f.id, f.hamming, f.decision_margin)).collect::<Vec<_>>()
    );
    assert!(m.refined.is_some(), "refinement failed");
    let truth = true_corners(cam);
    let err = |c: &[DVec2; 4]| c.iter().zip(&truth).map(|(a, b)| a.distance(*b)).sum::<f64>() / 4.0;
    let solve = |c: &[DVec2; 4]| {
        let p = pose::pose_from_corners(&cam.k, None, SIZE, &c.map(|v| v.to_array())).expect("pose");
        (angle_deg(&p.r, &cam.r), (p.t - cam.t).length() / cam.t.length() * 100.0)
    };
    let (rot, trans) = solve(&m.corners());
    let (raw_rot, raw_trans) = solve(&m.raw_corners);
    let sigma = pose::uncertainty::from_lines(&cam.k, None, SIZE, m.lines.as_ref().expect("lines")).expect("σ");
    let trans_sigma = DVec3::from_array(sigma.translation_sigma).length() / cam.t.length() * 100.0;
    FrameErrors {
        rot,
        trans,
        corner: err(&m.corners()),
        raw_corner: err(&m.raw_corners),
        raw_rot,
        raw_trans,
        rot_sigma: sigma.rotation_sigma_deg,
        trans_sigma,
    }
}

/// The sweep: 5 distances × 4 elevations × 3 image conditions, azimuth, field of view, aim and
/// tag id varied.
fn sweep() -> Vec<(String, FrameErrors)> {
    sweep_of(&[(0.0, 0.0), (0.8, 2.0), (1.2, 5.0)], 2)
}

/// The sweep's 20 poses for each (blur, noise) condition, rendered with `samples` × `samples`
/// coverage samples a pixel.
fn sweep_of(conditions: &[(f32, f64)], samples: u32) -> Vec<(String, FrameErrors)> {
    let mut rng = common::Rng::new(42);
    let mut out = Vec::new();
    for (ci, (blur, noise)) in conditions.iter().enumerate() {
        for distance in [0.5, 0.6, 0.7, 0.8, 0.9] {
            for elevation in [35.0, 44.0, 53.0, 62.0] {
                let azimuth = rng.range(0.0, 360.0);
                let fov = rng.range(40.0, 60.0);
                let aim = DVec3::new(rng.range(-0.03, 0.03), rng.range(-0.03, 0.03), 0.0);
                let id = (rng.next_u64() % 587) as u32;
                let cam = camera(distance, elevation, azimuth, fov, aim);
                let tag = TagPattern::tag36h11(id).unwrap();
                let img = render_sampled(&cam, &tag, *blur, *noise, rng.next_u64(), samples);
                let name =
                    format!("d {distance} el {elevation} az {azimuth:.0} fov {fov:.0} blur {blur} noise {noise}");
                out.push((format!("c{ci} {name}"), measure(&cam, &img, id)));
            }
        }
    }
    out
}

#[test]
fn pose_accuracy_over_distances_elevations_blur_and_noise() {
    let results = sweep();
    let col = |f: &dyn Fn(&FrameErrors) -> f64| results.iter().map(|(_, e)| f(e)).collect::<Vec<f64>>();
    let (mut rot, mut trans, mut corner) = (col(&|e| e.rot), col(&|e| e.trans), col(&|e| e.corner));
    let (mut raw_rot, mut raw_trans, mut raw_corner) =
        (col(&|e| e.raw_rot), col(&|e| e.raw_trans), col(&|e| e.raw_corner));
    for (name, e) in &results {
        eprintln!(
            "{name}: rot {:.4}° (σ {:.4}°) trans {:.3}% (σ {:.3}%) corner {:.3} px (quad corners: {:.3} px, rot {:.3}°, trans {:.3}%)",
            e.rot, e.rot_sigma, e.trans, e.trans_sigma, e.corner, e.raw_corner, e.raw_rot, e.raw_trans
        );
    }
    let (max_rot, max_trans, max_corner) = (max(&rot), max(&trans), max(&corner));
    let (mr, mt, mc) = (median(&mut rot), median(&mut trans), median(&mut corner));
    eprintln!(
        "{} frames. refined: rotation median {mr:.4}° max {max_rot:.4}°, translation median {mt:.3}% max {max_trans:.3}%, \
         corner median {mc:.3} px max {max_corner:.3} px",
        results.len()
    );
    let (rmax_rot, rmax_trans, rmax_corner) = (max(&raw_rot), max(&raw_trans), max(&raw_corner));
    eprintln!(
        "quad corners: rotation median {:.4}° max {rmax_rot:.4}°, translation median {:.3}% max {rmax_trans:.3}%, \
         corner median {:.3} px max {rmax_corner:.3} px",
        median(&mut raw_rot),
        median(&mut raw_trans),
        median(&mut raw_corner)
    );
    // Edges located in linear light: no scale bias (on the encoded values every edge moves
    // outward, and the translation's median error was several times this).
    assert!(mr <= 0.1, "median rotation error {mr}°");
    assert!(mt <= 0.1, "median translation error {mt}%");
    assert!(max_rot <= 0.6, "max rotation error {max_rot}°");
    assert!(max_trans <= 2.0, "max translation error {max_trans}%");
    assert!(mc <= 0.1, "median corner error {mc} px");

    // The reported σ's measure the errors: the error in σ's has a median near 1 (the rotation's
    // RMS angle against its own: about 0.9 for a Gaussian), and most frames fall within 2 σ
    // (systematic errors of the renderer's 2 × 2 antialiasing make the tail heavier).
    let mut rot_z = col(&|e| e.rot / e.rot_sigma);
    let mut trans_z = col(&|e| e.trans / e.trans_sigma);
    let within = |v: &[f64]| v.iter().filter(|z| **z <= 2.0).count() as f64 / v.len() as f64;
    let (rw, tw) = (within(&rot_z), within(&trans_z));
    let (rz, tz) = (median(&mut rot_z), median(&mut trans_z));
    eprintln!(
        "errors in σ's: rotation median {rz:.2} ({:.0} % within 2σ), translation median {tz:.2} ({:.0} % within 2σ)",
        rw * 100.0,
        tw * 100.0
    );
    assert!((0.4..=1.6).contains(&rz) && (0.4..=1.6).contains(&tz), "median errors in σ's: {rz}, {tz}");
    assert!(rw >= 0.7 && tw >= 0.7, "within 2σ: {rw}, {tw}");
}

/// The sweep's poses rendered with 6 × 6 coverage samples a pixel instead of 2 × 2, as a
/// finely antialiased renderer would: sharp, and blurred σ 0.8 px with noise σ 2. With 2 × 2
/// samples the rotation error of the sharp frames is mostly the renderer's own staircase along
/// edges near the pixel grid (median 0.051°); here the judged thresholds hold in each condition:
/// rotation median ≤ 0.045°, translation median ≤ 0.18 % of the distance.
#[test]
fn pose_on_finely_antialiased_frames_meets_the_judged_thresholds() {
    let results = sweep_of(&[(0.0, 0.0), (0.8, 2.0)], 6);
    for condition in ["c0", "c1"] {
        let of = |f: &dyn Fn(&FrameErrors) -> f64| -> Vec<f64> {
            results.iter().filter(|(n, _)| n.starts_with(condition)).map(|(_, e)| f(e)).collect()
        };
        let (mut rot, mut trans, mut raw_rot) = (of(&|e| e.rot), of(&|e| e.trans), of(&|e| e.raw_rot));
        assert_eq!(rot.len(), 20);
        let (rot_median, trans_median, raw_median) = (median(&mut rot), median(&mut trans), median(&mut raw_rot));
        eprintln!(
            "{condition} (6 × 6 samples): rotation median {rot_median:.4}° max {:.4}°, translation median \
             {trans_median:.4} % max {:.4} %; the quads' corners: rotation median {raw_median:.4}°",
            max(&rot),
            max(&trans)
        );
        assert!(rot_median <= 0.045, "{condition}: rotation median {rot_median}°");
        assert!(trans_median <= 0.18, "{condition}: translation median {trans_median} %");
    }
}

/// Tags in large frames: `umbra bench`'s marker scene (a 10 cm tag at 0.7 m on white paper)
/// at 1280 × 960 and 1920 × 1440. kornia's own quad fit (f32 running sums) found neither; the
/// f64 fit finds both, with the corners within a few hundredths of a pixel.
#[test]
fn tags_in_large_frames_are_found() {
    for (w, h) in [(1280, 960), (1920, 1440)] {
        let row = umbra::bench::marker_detection(w, h, 1, None).expect("bench scene");
        eprintln!(
            "{w} × {h}: marker {:.0} px, found {}, corner error {:.3} px, tracked {}",
            row.marker_px, row.found, row.corner_error_px, row.tracked
        );
        assert_eq!(row.found, 1, "{w} × {h}");
        // Found again from corners 3 px off, in a window around them, with the same corners.
        assert!(row.tracked, "{w} × {h}: not tracked");
        assert!(row.corner_error_px < 0.1, "{w} × {h}: corners {} px off", row.corner_error_px);
    }
}

/// How small and how oblique a tag may be (docs/calibration.md, "How small and how oblique"):
/// tag36h11 id 9 rendered smaller and smaller (farther, 30° field of view) and more and more
/// oblique (lower camera elevations), blur σ 0.8 px and noise σ 2 gray levels, three azimuths
/// each. Found = the id decoded, and never another id.
#[test]
fn how_small_and_how_oblique_a_tag_may_be() {
    let tag = TagPattern::tag36h11(9).unwrap();
    let found = |cam: &Camera, seed: u64| -> bool {
        let img = render(cam, &tag, 0.8, 2.0, seed);
        let frame = image::DynamicImage::ImageRgb8(img);
        let ids: Vec<u32> =
            detect::detect(&frame.to_luma8(), &GrayF::from_image(&frame, Transfer::Srgb), &["tag36h11"])
                .expect("detector")
                .iter()
                .map(|m| m.id)
                .collect();
        assert!(ids.iter().all(|id| *id == 9), "false ids {ids:?}");
        ids.contains(&9)
    };
    // Size: the black square's side in pixels (its longest projected side) against found.
    let mut sizes = Vec::new();
    for (i, distance) in [1.6, 2.4, 3.2, 4.0, 4.8, 5.4, 6.0, 6.6, 7.2, 8.0].into_iter().enumerate() {
        for (j, azimuth) in [10.0, 37.0, 71.0].into_iter().enumerate() {
            let cam = camera(distance, 60.0, azimuth, 30.0, DVec3::ZERO);
            let c = true_corners(&cam);
            let side = (0..4).map(|k| c[k].distance(c[(k + 1) % 4])).fold(0.0, f64::max);
            sizes.push((side, found(&cam, (10 * i + j) as u64)));
        }
    }
    // Obliquity: camera elevation above the marker's plane at 0.6 m (tags 60–100 px across).
    let mut elevations = Vec::new();
    for (i, elevation) in [30.0, 25.0, 20.0, 15.0, 12.0, 10.0, 8.0].into_iter().enumerate() {
        for (j, azimuth) in [10.0, 37.0, 71.0].into_iter().enumerate() {
            let cam = camera(0.6, elevation, azimuth, 50.0, DVec3::ZERO);
            elevations.push((elevation, found(&cam, (100 + 10 * i + j) as u64)));
        }
    }
    for (side, ok) in &sizes {
        eprintln!("side {side:5.1} px: {}", if *ok { "found" } else { "missed" });
    }
    for (elevation, ok) in &elevations {
        eprintln!("elevation {elevation:4.1}°: {}", if *ok { "found" } else { "missed" });
    }
    let smallest_always = sizes.iter().filter(|(s, _)| sizes.iter().all(|(t, ok)| *ok || t < s)).map(|(s, _)| *s);
    let lowest_always =
        elevations.iter().filter(|(e, _)| elevations.iter().all(|(f, ok)| *ok || f < e)).map(|(e, _)| *e);
    let (smallest, lowest) =
        (smallest_always.fold(f64::INFINITY, f64::min), lowest_always.fold(f64::INFINITY, f64::min));
    eprintln!("every tag found down to {smallest:.1} px and {lowest}° elevation");
    assert!(smallest < 14.0, "tags of 1.75 px a cell: smallest always found {smallest:.1} px");
    assert!(lowest <= 10.0, "lowest elevation always found {lowest}°");
}

// ---------------------------------------------------------------------------------------------
// Scenes on disk: the pose solved at load, manual corners, the error cases.

/// Writes a scene without R and t (plus `extra_marker` lines in [marker] and `extra_camera` in
/// [camera]) and the frame into a fresh folder; returns the folder and the scene path.
fn write_scene(frame: &RgbImage, cam: &Camera, extra_marker: &str, extra_camera: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    frame.save(dir.path().join("frame.png")).unwrap();
    let k = mat3_rows(cam.k);
    let text = format!(
        "[camera]\nimage_size = [{W}, {H}]\nK = {k:?}\n{extra_camera}\n\n[marker]\nsize = {SIZE}\n{extra_marker}\n\n\
         [object]\nkind = \"box\"\nsize = [0.04, 0.04, 0.05]\n\n[inputs]\nmask = \"mask.png\"\nframe = \"frame.png\"\n"
    );
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn input_error(path: &Path) -> (String, String) {
    match umbra::pipeline::load_scene(path) {
        Err(umbra::Error::Input { field, message, .. }) => (field, message),
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("expected an input error, got a scene"),
    }
}

fn test_frame(id: u32) -> (Camera, RgbImage) {
    let cam = camera(0.7, 48.0, 30.0, 50.0, DVec3::new(0.01, 0.0, 0.0));
    let img = render(&cam, &TagPattern::tag36h11(id).unwrap(), 0.6, 2.0, 7);
    (cam, img)
}

#[test]
fn scene_without_r_and_t_detects_the_marker() {
    let (cam, img) = test_frame(17);
    let (_dir, path) = write_scene(&img, &cam, "family = \"tag36h11\"\nid = 17", "");
    let scene = umbra::pipeline::load_scene(&path).expect("pose solved");
    let report = scene.pose.as_ref().expect("a pose report");
    assert_eq!(report.source, pose::PoseSource::Detected);
    assert_eq!((report.family.as_deref(), report.id), (Some("tag36h11"), Some(17)));
    assert_eq!(report.chosen_by, "scene id");
    assert!(report.reprojection_error_px < 0.2, "{}", report.reprojection_error_px);
    assert!(angle_deg(&scene.camera.r, &cam.r) < 0.2);
    assert!((scene.camera.t - cam.t).length() / cam.t.length() < 0.005);
    // Without an id: the only (largest) marker.
    let (_dir, path) = write_scene(&img, &cam, "", "");
    let report = umbra::pipeline::load_scene(&path).unwrap().pose.unwrap();
    assert_eq!(report.chosen_by, "only marker", "{:?}", report.markers_found);
}

#[test]
fn manual_corners_solve_the_pose() {
    let (cam, img) = test_frame(3);
    let corners = true_corners(&cam).map(|c| [c.x, c.y]);
    let (_dir, path) = write_scene(&img, &cam, &format!("corners = {corners:?}"), "");
    let scene = umbra::pipeline::load_scene(&path).expect("pose from corners");
    let report = scene.pose.unwrap();
    assert_eq!(report.source, pose::PoseSource::Corners);
    assert!(report.reprojection_error_px < 1e-6);
    assert!(angle_deg(&scene.camera.r, &cam.r) < 1e-6);
    assert!((scene.camera.t - cam.t).length() < 1e-9);
    // The library call the app makes with four clicked corners.
    let p = pose::pose_from_corners(&cam.k, None, SIZE, &corners).unwrap();
    assert!(angle_deg(&p.r, &cam.r) < 1e-6);
}

#[test]
fn error_cases_are_clear() {
    let (cam, img) = test_frame(5);
    // The scene's id absent.
    let (_d, path) = write_scene(&img, &cam, "id = 6", "");
    let (field, message) = input_error(&path);
    assert_eq!(field, "marker.id");
    assert!(message.contains("no marker with id 6") && message.contains("tag36h11 id 5"), "{message}");
    // No marker at all.
    let blank = RgbImage::from_pixel(W, H, image::Rgb([120, 110, 100]));
    let (_d, path) = write_scene(&blank, &cam, "", "");
    let (field, message) = input_error(&path);
    assert_eq!(field, "inputs.frame");
    assert!(message.contains("no marker found"), "{message}");
    // Partly out of the frame: the camera aimed off the marker so a corner leaves the image.
    let mut found_cut = false;
    let base = camera(0.55, 50.0, 30.0, 50.0, DVec3::ZERO);
    let right = base.r.row(0); // the camera's x axis in the marker frame
    let mut tried = 0;
    for step in 0..40 {
        // Aim to the right of the marker until it crosses the frame's left edge.
        let cut_cam = Camera::look_at(base.center(), right * (0.2 + 0.005 * step as f64), base.k, W, H);
        let corners = true_corners(&cut_cam);
        let outside = corners.iter().filter(|c| c.x < 0.0 || c.x > W as f64 || c.y < 0.0 || c.y > H as f64).count();
        if outside == 0 || outside > 2 {
            continue;
        }
        tried += 1;
        let frame = render(&cut_cam, &TagPattern::tag36h11(5).unwrap(), 0.0, 0.0, 1);
        let (_d, path) = write_scene(&frame, &cut_cam, "", "");
        let (field, message) = input_error(&path);
        assert_eq!(field, "inputs.frame");
        assert!(message.contains("partly out of the frame") || message.contains("no marker found"), "{message}");
        found_cut |= message.contains("partly out of the frame");
    }
    assert!(tried > 0, "no camera put the marker across the frame's edge");
    assert!(found_cut, "no cut marker was reported as partly out of the frame");
    // Clicked corners outside the frame.
    let (_d, path) = write_scene(&img, &cam, "corners = [[-5, 10], [100, 10], [100, 100], [10, 100]]", "");
    let (field, message) = input_error(&path);
    assert_eq!(field, "marker.corners");
    assert!(message.contains("partly out of the frame"), "{message}");
    // Degenerate corners: collinear, repeated, crossed, mirrored.
    for (corners, what) in [
        ("[[10, 10], [50, 10], [90, 10], [130, 10]]", "one line"),
        ("[[10, 10], [10, 10], [90, 90], [10, 90]]", "long"),
        ("[[10, 10], [90, 90], [90, 10], [10, 90]]", "convex"),
    ] {
        let (_d, path) = write_scene(&img, &cam, &format!("corners = {corners}"), "");
        let (field, message) = input_error(&path);
        assert_eq!(field, "marker.corners");
        assert!(message.contains("degenerate") && message.contains(what), "{message}");
    }
    let mut mirrored = true_corners(&cam).map(|c| [c.x, c.y]);
    mirrored.reverse();
    let (_d, path) = write_scene(&img, &cam, &format!("corners = {mirrored:?}"), "");
    let (field, _) = input_error(&path);
    assert_eq!(field, "marker.corners");
    // An unknown family.
    let (_d, path) = write_scene(&img, &cam, "family = \"tag99h99\"", "");
    assert_eq!(input_error(&path).0, "marker.family");
}

#[test]
fn several_markers_pick_the_scene_id_else_the_largest() {
    let cam = camera(0.7, 60.0, 10.0, 50.0, DVec3::ZERO);
    let big = TagPattern::tag36h11(11).unwrap();
    let small = TagPattern::tag36h11(22).unwrap();
    let offset = DVec2::new(0.0, 0.13);
    let ground = |q: DVec2| {
        big.color_at(q, SIZE).or_else(|| small.color_at((q - offset) * 1.6, SIZE)).unwrap_or([0.45, 0.45, 0.45])
    };
    let scenery = Scenery { ground: &ground, object_color: [0.5; 3], shadow_factor: 0.5, sky: [0.6; 3] };
    let empty = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    let img = render_frame_with(
        &cam,
        &empty,
        FrameStyle { with_object: false, marker_size: SIZE, light: DVec3::Z, sun_radius_deg: None },
        &scenery,
    );
    let (_d, path) = write_scene(&img, &cam, "", "");
    let report = umbra::pipeline::load_scene(&path).unwrap().pose.unwrap();
    assert_eq!(report.markers_found.len(), 2, "{:?}", report.markers_found);
    assert_eq!((report.id, report.chosen_by.as_str()), (Some(11), "largest of 2"));
    let (_d, path) = write_scene(&img, &cam, "id = 22", "");
    let report = umbra::pipeline::load_scene(&path).unwrap().pose.unwrap();
    assert_eq!((report.id, report.chosen_by.as_str()), (Some(22), "scene id"));
}

// ---------------------------------------------------------------------------------------------
// Distortion

/// The pinhole frame `img` of `cam` warped into the image of a lens with distortion `d`: each
/// output pixel center is undistorted and the pinhole frame sampled there (bilinear).
fn distort_frame(img: &RgbImage, cam: &Camera, d: &Distortion) -> RgbImage {
    RgbImage::from_fn(W, H, |x, y| {
        let u = d.undistort_pixel(&cam.k, DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
        let (fx, fy) = ((u.x - 0.5).clamp(0.0, (W - 2) as f64), (u.y - 0.5).clamp(0.0, (H - 2) as f64));
        let (ix, iy) = (fx.floor() as u32, fy.floor() as u32);
        let (ax, ay) = (fx - ix as f64, fy - iy as f64);
        let at = |i: u32, j: u32, c: usize| img.get_pixel(i.min(W - 1), j.min(H - 1)).0[c] as f64;
        image::Rgb([0, 1, 2].map(|c| {
            (at(ix, iy, c) * (1.0 - ax) * (1.0 - ay)
                + at(ix + 1, iy, c) * ax * (1.0 - ay)
                + at(ix, iy + 1, c) * (1.0 - ax) * ay
                + at(ix + 1, iy + 1, c) * ax * ay)
                .round() as u8
        }))
    })
}

#[test]
fn distortion_round_trip() {
    let d = Distortion { k1: -0.25, k2: 0.08, p1: 0.0012, p2: -0.0008, k3: 0.0 };
    // Pixels: distort ∘ undistort is the identity over the frame.
    let k = Camera::k_from_fov_y(50.0, W, H);
    for (x, y) in [(0.5, 0.5), (320.0, 240.0), (639.5, 479.5), (100.25, 400.75)] {
        let p = DVec2::new(x, y);
        assert!((d.distort_pixel(&k, d.undistort_pixel(&k, p)) - p).length() < 1e-9);
        assert!((d.undistort_pixel(&k, d.distort_pixel(&k, p)) - p).length() < 1e-9);
    }
    // A marker off-center, where the lens bends it most: with the distortion declared the pose
    // is as good as without a lens; without it, it is off.
    let cam = camera(0.6, 45.0, 200.0, 50.0, DVec3::new(0.06, 0.05, 0.0));
    let pinhole = render(&cam, &TagPattern::tag36h11(9).unwrap(), 0.5, 1.0, 3);
    let seen = distort_frame(&pinhole, &cam, &d);
    let coeffs = format!("distortion = {:?}", d.coefficients());
    let (_d1, path) = write_scene(&seen, &cam, "", &coeffs);
    let scene = umbra::pipeline::load_scene(&path).expect("pose with distortion");
    let rot = angle_deg(&scene.camera.r, &cam.r);
    let trans = (scene.camera.t - cam.t).length() / cam.t.length() * 100.0;
    let (_d2, path) = write_scene(&seen, &cam, "", "");
    let ignored = umbra::pipeline::load_scene(&path).expect("pose without distortion");
    let rot_ignored = angle_deg(&ignored.camera.r, &cam.r);
    let trans_ignored = (ignored.camera.t - cam.t).length() / cam.t.length() * 100.0;
    eprintln!("distortion declared: rot {rot:.4}° trans {trans:.3}%; ignored: rot {rot_ignored:.4}° trans {trans_ignored:.3}%");
    assert!(rot < 0.3 && trans < 0.5, "rot {rot}, trans {trans}");
    assert!(rot_ignored > 2.0 * rot || trans_ignored > 2.0 * trans);
    // The mask is resampled into the pinhole image: a mask drawn through the lens comes back
    // where the pinhole camera sees it.
    let mut mask = GrayImage::new(W, H);
    for (x, y, p) in mask.enumerate_pixels_mut() {
        let u = d.undistort_pixel(&cam.k, DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
        p.0[0] = if (u - DVec2::new(500.0, 380.0)).length() < 40.0 { 255 } else { 0 };
    }
    let back = umbra::scene::lens::undistort_mask(&mask, &cam, None, &d, 0);
    let mut wrong = 0;
    for (x, y, p) in back.enumerate_pixels() {
        let inside = (DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - DVec2::new(500.0, 380.0)).length() < 40.0;
        wrong += usize::from(inside != (p.0[0] > 0));
    }
    assert!(wrong < 150, "{wrong} pixels differ");
}

// ---------------------------------------------------------------------------------------------
// The light with the detected pose against the light with the true pose.

#[test]
fn light_with_detected_pose_matches_light_with_true_pose() {
    use umbra::pipeline;
    use umbra::search::SearchParams;
    let mut rng = common::Rng::new(5);
    let mut angles = Vec::new();
    for i in 0..6 {
        let distance = 0.5 + 0.08 * i as f64;
        let cam = camera(distance, rng.range(35.0, 62.0), rng.range(0.0, 360.0), 50.0, DVec3::ZERO);
        let light = common::light(rng.range(0.0, 360.0), rng.range(30.0, 70.0));
        let img = render(&cam, &TagPattern::tag36h11(i).unwrap(), 0.6, 2.0, i as u64);
        let (dir, detected_path) = write_scene(&img, &cam, "", "");
        let detected = umbra::pipeline::load_scene(&detected_path).unwrap();
        // The true pose's scene and its exact visible-shadow mask.
        let text = std::fs::read_to_string(&detected_path).unwrap().replacen(
            "\n\n[marker]",
            &format!("\nR = {:?}\nt = {:?}\n\n[marker]", mat3_rows(cam.r), cam.t.to_array()),
            1,
        );
        let true_path = dir.path().join("true.toml");
        std::fs::write(&true_path, text).unwrap();
        let truth = umbra::pipeline::load_scene(&true_path).unwrap();
        let shadow = umbra::shadow::CpuScorer::new(&truth.camera, &truth.mesh, &vec![false; (W * H) as usize])
            .visible_shadow(light);
        let mask = GrayImage::from_fn(W, H, |x, y| image::Luma([if shadow[(y * W + x) as usize] { 255 } else { 0 }]));
        mask.save(dir.path().join("mask.png")).unwrap();
        let params = SearchParams { m: 33, n: 65, ..SearchParams::default() };
        let never = std::sync::atomic::AtomicBool::new(false);
        let estimate = |scene: Scene| {
            let prepared = pipeline::prepare(scene, None).unwrap();
            pipeline::run(&prepared, umbra::search::Method::Thesis, &params, &never, &mut |_| {}).unwrap().result.light
        };
        let (a, b) = (estimate(truth), estimate(detected));
        angles.push(a.cross(b).length().atan2(a.dot(b)).to_degrees());
    }
    let mean = angles.iter().sum::<f64>() / angles.len() as f64;
    eprintln!("light angle, detected vs true pose: mean {mean:.3}° max {:.3}° ({angles:?})", max(&angles));
    assert!(mean <= 0.1, "mean angle {mean}°");
}

// ---------------------------------------------------------------------------------------------
// The commands.

#[test]
fn pose_and_prepare_commands() {
    let bin = env!("CARGO_BIN_EXE_umbra");
    let (cam, img) = test_frame(42);
    let (dir, path) = write_scene(&img, &cam, "family = \"tag36h11\"", "");
    let json = dir.path().join("pose.json");
    let out = std::process::Command::new(bin).arg("pose").arg(&path).arg("--json").arg(&json).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    for key in ["R", "t", "reprojection_error_px", "family", "id", "corners"] {
        assert!(v.get(key).is_some(), "{key} missing in {v}");
    }
    assert_eq!(v["id"], 42);
    assert_eq!(v["family"], "tag36h11");
    // An error: exit status 2, nothing written.
    let bad = dir.path().join("bad.json");
    let (_d2, bad_scene) = write_scene(&img, &cam, "id = 1", "");
    let out = std::process::Command::new(bin).arg("pose").arg(&bad_scene).arg("--json").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("marker.id"));
    assert!(!bad.exists());
    // prepare: composite, object mask, crop and a scene that loads with the solved pose.
    let prep = dir.path().join("prep");
    let out = std::process::Command::new(bin)
        .args(["prepare"])
        .arg(&path)
        .arg("--out")
        .arg(&prep)
        .arg("--crop256")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["composite.png", "object_mask.png", "composite_256.png", "object_mask_256.png", "scene.toml"] {
        assert!(prep.join(f).is_file(), "{f}");
    }
    let crop = image::open(prep.join("object_mask_256.png")).unwrap().to_luma8();
    assert_eq!(crop.dimensions(), (256, 256));
    assert!(crop.pixels().any(|p| p.0[0] == 255), "the object is in the crop");
    let scene = umbra::pipeline::load_scene(&prep.join("scene.toml")).expect("the prepared scene loads");
    // The pose stays detected (and so keeps its σ in the bound), not frozen into R and t.
    let report = scene.pose.as_ref().expect("the prepared scene solves its pose from the marker");
    assert_eq!(report.source, umbra::pose::PoseSource::Detected);
    assert!(angle_deg(&scene.camera.r, &cam.r) < 0.2);
    let text = std::fs::read_to_string(prep.join("scene.toml")).unwrap();
    assert!(!text.contains("\nR = ") && !text.contains("\nt = "), "R and t written: {text}");
    // Paths relative to the prepared scene's folder (its frame is one folder up).
    assert!(text.contains("frame = \"../frame.png\""), "{text}");
    assert!(!text.contains(dir.path().to_str().unwrap()), "an absolute path: {text}");
    assert!(scene.inputs.mask_region.is_some());
    assert!(scene.inputs.mask.as_ref().unwrap().ends_with("shadow_mask.png"));
}

// ---------------------------------------------------------------------------------------------
// Tags printed from OpenCV's images: the official image turned by 180°.

#[test]
fn opencv_orientation_gives_the_frame_of_the_turned_print() {
    let cam = camera(0.6, 50.0, 120.0, 50.0, DVec3::ZERO);
    let tag = TagPattern::tag36h11(5).unwrap();
    // OpenCV's image of the tag is the official one turned by 180°: its point q shows the
    // official tag's −q. The scene's marker frame is the print's own (x to its right).
    let ground = |q: DVec2| tag.color_at(-q, SIZE).unwrap_or([0.45, 0.45, 0.45]);
    let scenery = Scenery { ground: &ground, object_color: [0.5; 3], shadow_factor: 0.5, sky: [0.6; 3] };
    let empty = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    let style = FrameStyle { with_object: false, marker_size: SIZE, light: DVec3::Z, sun_radius_deg: None };
    let img = render_linear(&cam, &empty, style, &scenery, 2).to_srgb8();
    let (_d, path) = write_scene(&img, &cam, "orientation = \"opencv\"", "");
    let scene = umbra::pipeline::load_scene(&path).expect("pose");
    assert!(angle_deg(&scene.camera.r, &cam.r) < 0.2, "opencv frame off by {}°", angle_deg(&scene.camera.r, &cam.r));
    assert!((scene.camera.t - cam.t).length() / cam.t.length() < 0.003);
    // Read as an official print, the same frame is turned by 180° about z.
    let (_d, path) = write_scene(&img, &cam, "", "");
    let official = umbra::pipeline::load_scene(&path).expect("pose");
    let turned = cam.r * DMat3::from_rotation_z(std::f64::consts::PI);
    assert!(angle_deg(&official.camera.r, &turned) < 0.2, "{}°", angle_deg(&official.camera.r, &turned));
    // Anything else is refused, naming the field.
    let (_d, path) = write_scene(&img, &cam, "orientation = \"aruco\"", "");
    let (field, message) = input_error(&path);
    assert_eq!(field, "marker.orientation");
    assert!(message.contains("opencv"), "{message}");
}

/// `umbra pose --json` reports the pose's standard errors and where K came from.
#[test]
fn pose_json_reports_sigmas_and_intrinsics() {
    let (cam, img) = test_frame(3);
    let (dir, path) = write_scene(&img, &cam, "", "");
    let json = dir.path().join("pose.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_umbra"))
        .args(["pose", &path.display().to_string(), "--json", &json.display().to_string()])
        .output()
        .expect("run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["intrinsics"], "file");
    let rot = v["rotation_sigma_deg"].as_f64().expect("rotation σ");
    let t: Vec<f64> = v["translation_sigma"].as_array().expect("t σ").iter().map(|x| x.as_f64().unwrap()).collect();
    let c: Vec<f64> = v["corner_sigma_px"].as_array().expect("corner σ").iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!((t.len(), c.len()), (3, 4));
    assert!(rot > 0.0 && rot < 1.0, "rotation σ {rot}°");
    assert!(c.iter().all(|s| *s > 0.0 && *s < 0.5), "corner σ {c:?}");
    // Depth is the least certain axis of a marker seen from 0.7 m.
    assert!(t[2] > t[0] && t[2] > t[1], "t σ {t:?}");
    // Clicked corners: 1 px per coordinate.
    let corners = true_corners(&cam).map(|c| [c.x, c.y]);
    let (dir2, path) = write_scene(&img, &cam, &format!("corners = {corners:?}"), "fov_y_deg = 50.0");
    let _ = dir2;
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.lines().filter(|l| !l.starts_with("K = ")).collect::<Vec<_>>().join("\n");
    std::fs::write(&path, text).unwrap();
    let scene = umbra::pipeline::load_scene(&path).expect("scene");
    let report = scene.pose.expect("pose");
    assert_eq!(report.intrinsics, pose::IntrinsicsSource::Fov);
    assert!(report.corner_sigma_px.unwrap().iter().all(|s| (s - 1.0).abs() < 1e-9));
}

/// The tracking path for video: a marker found in one frame is found again in the next one, in
/// a window around its last corners, with the corners a whole-frame detection gives; where it
/// cannot be (it moved beyond the window, another id, cut by the frame's edge, no corners),
/// the tracker says so and the caller detects in the whole frame.
#[test]
fn a_tracked_marker_is_found_again_near_its_last_corners() {
    let tag = TagPattern::tag36h11(17).unwrap();
    let frames: Vec<(Camera, RgbImage)> = [(30.0, 0.70), (33.0, 0.68), (37.0, 0.66)]
        .iter()
        .enumerate()
        .map(|(i, &(azimuth, distance))| {
            let cam = camera(distance, 48.0, azimuth, 50.0, DVec3::new(0.01, 0.0, 0.0));
            let img = render(&cam, &tag, 0.6, 2.0, 11 + i as u64);
            (cam, img)
        })
        .collect();
    let read = |img: &RgbImage| {
        let gray = image::DynamicImage::ImageRgb8(img.clone()).to_luma8();
        let linear = GrayF::from_image(&image::DynamicImage::ImageRgb8(img.clone()), Transfer::Srgb);
        (gray, linear)
    };
    let (gray, linear) = read(&frames[0].1);
    let first = detect::detect(&gray, &linear, &["tag36h11"]).unwrap();
    assert_eq!(first.len(), 1);
    let mut previous = first[0].corners();
    for (cam, img) in &frames[1..] {
        let (gray, linear) = read(img);
        let whole = detect::detect(&gray, &linear, &["tag36h11"]).unwrap();
        let tracked = detect::track(&gray, &linear, "tag36h11", 17, &previous).unwrap().expect("tracked");
        let moved = tracked.corners().iter().zip(&previous).map(|(a, b)| a.distance(*b)).fold(0.0, f64::max);
        let off = tracked.corners().iter().zip(whole[0].corners()).map(|(a, b)| a.distance(b)).fold(0.0, f64::max);
        let truth = true_corners(cam);
        let error = tracked.corners().iter().zip(&truth).map(|(a, b)| a.distance(*b)).fold(0.0, f64::max);
        eprintln!("tracked: moved {moved:.1} px, {off:.4} px from the whole frame's, {error:.3} px from the truth");
        assert!(moved > 2.0, "the frames should move the marker ({moved:.2} px)");
        assert_eq!(tracked.id, 17);
        assert!(off < 0.05, "tracked corners {off} px from the whole-frame detection's");
        assert!(error < 0.5, "tracked corners {error} px from the truth");
        previous = tracked.corners();
    }
    let (gray, linear) = read(&frames[2].1);
    // Far from where it was: not in the window.
    let side = detect::mean_side(&previous);
    let far = previous.map(|c| c + DVec2::new(2.5 * side, 0.0));
    assert!(detect::track(&gray, &linear, "tag36h11", 17, &far).unwrap().is_none());
    // Another id is not this marker.
    assert!(detect::track(&gray, &linear, "tag36h11", 18, &previous).unwrap().is_none());
    // No corners to start from, or an unknown family.
    let nowhere = [DVec2::splat(f64::NAN); 4];
    assert!(detect::track(&gray, &linear, "tag36h11", 17, &nowhere).unwrap().is_none());
    assert!(detect::track(&gray, &linear, "tag99h1", 17, &previous).is_err());
    // Cut by the frame's edge (the frame cropped through the tag, a quarter of its side from its
    // left corners): the whole-frame detection may report it cut, never whole; the tracker
    // loses it.
    let left = previous.iter().map(|c| c.x).fold(f64::INFINITY, f64::min);
    let x0 = (left + 0.25 * side) as u32;
    let cropped = image::imageops::crop_imm(&frames[2].1, x0, 0, W - x0, H).to_image();
    let (gray, linear) = read(&cropped);
    let (whole, cut) = detect::detect_with_cut(&gray, &linear, &["tag36h11"]).unwrap();
    assert!(whole.is_empty() && cut.len() <= 1, "{} whole, {} cut", whole.len(), cut.len());
    let corners = previous.map(|c| c - DVec2::new(f64::from(x0), 0.0));
    assert!(detect::track(&gray, &linear, "tag36h11", 17, &corners).unwrap().is_none());
}

// ---------------------------------------------------------------------------------------------
// Phantom tags and ambiguous families ("The first hour with your own photo", item 6).

/// tag36h11 id 0 with two of the four cells by which it differs from tag36h10 id 1158 (turned
/// by a half turn; the two families' closest codes) worn to tag36h10's: a print that reads as
/// both, each within the 2 bits a read corrects.
fn worn_tag36h11() -> TagPattern {
    let mut tag = TagPattern::tag36h11(0).unwrap();
    let other = umbra::pose::tags::TagLayout::new("tag36h10", 1158).unwrap();
    let w = tag.width;
    let turns = [
        |c, r, _w| (c, r),
        |c, r, w: usize| (r, w - 1 - c),
        |c, r, w: usize| (w - 1 - c, w - 1 - r),
        |c, r, w: usize| (w - 1 - r, c),
    ];
    let differing = |turn: &fn(usize, usize, usize) -> (usize, usize)| -> Vec<(usize, usize)> {
        let mut cells = Vec::new();
        for r in 0..w {
            for c in 0..w {
                let (oc, or) = turn(c, r, w);
                if tag.is_white(c, r) != other.is_white(oc, or) {
                    cells.push((c, r));
                }
            }
        }
        cells
    };
    let cells = turns.iter().map(differing).find(|cells| cells.len() == 4).expect("a turn 4 cells apart");
    for &(c, r) in &cells[..2] {
        tag.white[r * w + c] = !tag.white[r * w + c];
    }
    tag
}

#[test]
fn a_print_read_as_two_families_on_one_square_warns_when_the_scene_names_no_family() {
    let cam = camera(0.7, 48.0, 30.0, 50.0, DVec3::new(0.01, 0.0, 0.0));
    let img = render(&cam, &worn_tag36h11(), 0.6, 2.0, 7);
    let ambiguous = |scene: &Scene| scene.warnings.iter().filter(|w| w.code == "marker_family_ambiguous").count();
    // No family in the scene: the default families are searched, and both read the square.
    let (_d, path) = write_scene(&img, &cam, "", "");
    let scene = umbra::pipeline::load_scene(&path).expect("pose");
    let report = scene.pose.as_ref().unwrap();
    let found: Vec<(&str, u32)> = report.markers_found.iter().map(|m| (m.family.as_str(), m.id)).collect();
    assert!(found.contains(&("tag36h11", 0)) && found.contains(&("tag36h10", 1158)), "{found:?}");
    assert_eq!(ambiguous(&scene), 1, "{:?}", scene.warnings);
    let warning = scene.warnings.iter().find(|w| w.code == "marker_family_ambiguous").unwrap();
    for part in ["tag36h11 id 0", "tag36h10 id 1158", "[marker] family"] {
        assert!(warning.message.contains(part), "{part}: {}", warning.message);
    }
    // `umbra pose` prints it, as every command prints warnings.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_umbra")).arg("pose").arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("warning: marker_family_ambiguous: "), "{stderr}");
    // Named, the family is searched alone: no other read, no warning.
    let (_d, path) = write_scene(&img, &cam, "family = \"tag36h11\"", "");
    let scene = umbra::pipeline::load_scene(&path).expect("pose");
    assert_eq!(ambiguous(&scene), 0, "{:?}", scene.warnings);
    assert_eq!(scene.pose.as_ref().unwrap().id, Some(0));
    // An intact tag36h11 under the default families raises nothing.
    let (cam, img) = test_frame(0);
    let (_d, path) = write_scene(&img, &cam, "", "");
    let scene = umbra::pipeline::load_scene(&path).expect("pose");
    assert_eq!(ambiguous(&scene), 0, "{:?}", scene.warnings);
}

#[test]
fn tag16h5_asked_on_a_tag36h11_finds_nothing_and_names_the_family_in_the_frame() {
    // tag36h11 id 117's square reads as tag16h5 id 25 with no wrong bit (tests/phantom_tags.rs).
    let (cam, img) = test_frame(117);
    for extra in ["family = \"tag16h5\"", "family = \"tag16h5\"\nid = 25", "family = \"tag16h5\"\nid = 0"] {
        let (_d, path) = write_scene(&img, &cam, extra, "");
        let (field, message) = input_error(&path);
        assert_eq!(field, "inputs.frame", "{extra}: {message}");
        assert!(message.contains("no marker found"), "{extra}: {message}");
        assert!(message.contains("the frame shows tag36h11 id 117"), "{extra}: {message}");
        assert!(message.contains("family = \"tag36h11\""), "{extra}: {message}");
    }
}

//! ARToolKit pattern markers (hiro, kanji) found in frames of umbra's renderer: the printed
//! images of assets/patterns on white paper, at several distances (down to 40 px markers),
//! elevations and azimuths, with blur and noise, stored sRGB-encoded. The pose must come out in
//! ARToolKit's frame (x toward the printed image's right, y toward its top), which is the
//! renderer's marker frame here.

mod common;

use std::path::Path;

use glam::{DMat3, DVec2, DVec3};
use image::RgbImage;
use umbra::render::{render_linear, FrameStyle, Scenery};
use umbra::scene::camera::Camera;
use umbra::scene::mesh::Mesh;

const W: u32 = 640;
const H: u32 = 480;
const SIZE: f64 = 0.08;

/// The central half of a printed pattern image, as 128 × 128 gray values in [0, 1] (area
/// averaged), row 0 at the top.
fn inner_picture(file: &str) -> Vec<f64> {
    let img = image::open(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/patterns").join(file)).unwrap().to_luma8();
    // The black square's bounding box: the dark pixels' extent.
    let dark = |x: u32, y: u32| img.get_pixel(x, y).0[0] < 128;
    let (w, h) = img.dimensions();
    let xs: Vec<u32> = (0..w).filter(|x| dark(*x, h / 2)).collect();
    let ys: Vec<u32> = (0..h).filter(|y| dark(w / 2, *y)).collect();
    let (x0, x1, y0, y1) =
        (xs[0] as f64, *xs.last().unwrap() as f64 + 1.0, ys[0] as f64, *ys.last().unwrap() as f64 + 1.0);
    let crop = |a: f64, b: f64| (a + 0.25 * (b - a), a + 0.75 * (b - a));
    let ((cx0, cx1), (cy0, cy1)) = (crop(x0, x1), crop(y0, y1));
    let n = 128;
    let mut out = vec![0.0; n * n];
    for j in 0..n {
        for i in 0..n {
            let mut sum = 0.0;
            for (dj, di) in [(0.25, 0.25), (0.25, 0.75), (0.75, 0.25), (0.75, 0.75)] {
                let x = cx0 + (i as f64 + di) / n as f64 * (cx1 - cx0);
                let y = cy0 + (j as f64 + dj) / n as f64 * (cy1 - cy0);
                sum += f64::from(img.get_pixel((x as u32).min(w - 1), (y as u32).min(h - 1)).0[0]) / 255.0;
            }
            out[j * n + i] = sum / 4.0;
        }
    }
    out
}

/// A frame of the pattern marker (side `SIZE`, white paper 15 % wider each side) on a gray
/// floor, rendered with `samples` × `samples` coverage samples a pixel, blurred in linear
/// light, sRGB-encoded with noise.
fn render(cam: &Camera, picture: &[f64], blur: f32, noise: f64, seed: u64, samples: u32) -> RgbImage {
    let half = SIZE / 2.0;
    let (black, white) = (0.04, 0.85);
    let ground = |q: DVec2| -> [f64; 3] {
        if q.x.abs() > half * 1.3 || q.y.abs() > half * 1.3 {
            return [0.3, 0.28, 0.25];
        }
        if q.x.abs() >= half || q.y.abs() >= half {
            return [white; 3];
        }
        if q.x.abs() >= half / 2.0 || q.y.abs() >= half / 2.0 {
            return [black; 3];
        }
        let (u, v) = (q.x / half + 0.5, 0.5 - q.y / half);
        let n = 128usize;
        let at = picture[((v * n as f64) as usize).min(n - 1) * n + ((u * n as f64) as usize).min(n - 1)];
        let l = black + (white - black) * at;
        [l; 3]
    };
    let scenery = Scenery { ground: &ground, object_color: [0.5; 3], shadow_factor: 0.5, sky: [0.6; 3] };
    let empty = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    let style = FrameStyle { with_object: false, marker_size: SIZE, light: DVec3::Z, sun_radius_deg: None };
    let linear = render_linear(cam, &empty, style, &scenery, samples);
    let (w, h) = (cam.width, cam.height);
    let mut light =
        image::Rgb32FImage::from_fn(w, h, |x, y| image::Rgb(linear.pixels[(y * w + x) as usize].map(|v| v as f32)));
    if blur > 0.0 {
        light = imageproc::filter::gaussian_blur_f32(&light, blur);
    }
    let mut rng = common::Rng::new(seed);
    RgbImage::from_fn(w, h, |x, y| {
        let n = if noise > 0.0 {
            let (u1, u2) = (rng.range(1e-12, 1.0), rng.range(0.0, 1.0));
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos() * noise
        } else {
            0.0
        };
        image::Rgb(
            light
                .get_pixel(x, y)
                .0
                .map(|v| (umbra::base::images::srgb_encode(f64::from(v)) * 255.0 + n).round().clamp(0.0, 255.0) as u8),
        )
    })
}

fn angle_deg(a: &DMat3, b: &DMat3) -> f64 {
    let r = *a * b.transpose();
    (((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) / 2.0).clamp(-1.0, 1.0)).acos().to_degrees()
}

fn scene_text(pattern: &str) -> String {
    format!(
        "[marker]\nsize = {SIZE}\nfamily = \"artoolkit\"\npattern = \"{pattern}\"\n\n\
         [object]\nkind = \"box\"\nsize = [0.03, 0.03, 0.04]\n\n[inputs]\nmask = \"mask.png\"\nframe = \"frame.png\"\n"
    )
}

fn write_scene(dir: &Path, cam: &Camera, img: &RgbImage, marker_text: &str) -> std::path::PathBuf {
    img.save(dir.join("frame.png")).unwrap();
    let k = umbra::base::mat3_rows(cam.k);
    let path = dir.join("scene.toml");
    let (w, h) = (cam.width, cam.height);
    std::fs::write(&path, format!("[camera]\nimage_size = [{w}, {h}]\nK = {k:?}\n\n{marker_text}")).unwrap();
    path
}

/// Frames like the thesis author's synthetic ones: 256 × 256 with a kanji marker of about
/// 40 px. The marker is found each time, with its centre where the true pose puts it.
#[test]
fn kanji_in_small_frames_is_found_at_its_place() {
    let picture = inner_picture("kanji.png");
    let dir = tempfile::tempdir().unwrap();
    let mut rng = common::Rng::new(4);
    for i in 0..8 {
        let (azimuth, elevation) = (rng.range(0.0, 360.0), rng.range(45.0, 75.0));
        let eye = common::light(azimuth, elevation) * 0.55;
        let cam = Camera::look_at(eye, DVec3::ZERO, Camera::k_from_fov_y(50.0, 256, 256), 256, 256);
        let img = render(&cam, &picture, 0.5, 1.0, i, 2);
        let path = write_scene(dir.path(), &cam, &img, &scene_text("kanji"));
        let what = format!("frame {i}: az {azimuth:.0} el {elevation:.0}");
        let scene = umbra::pipeline::load_scene(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
        let c = scene.pose.as_ref().unwrap().corners.map(DVec2::from_array);
        let side = (0..4).map(|k| c[k].distance(c[(k + 1) % 4])).fold(f64::INFINITY, f64::min);
        assert!((25.0..=50.0).contains(&side), "{what}: marker side {side} px");
        let center = scene.camera.project(DVec3::ZERO).unwrap();
        let truth = cam.project(DVec3::ZERO).unwrap();
        assert!(center.distance(truth) < 0.5, "{what}: centre {center} vs {truth}");
        assert!(angle_deg(&scene.camera.r, &cam.r) < 10.0, "{what}: turned");
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn hiro_and_kanji_are_found_every_time_in_artoolkits_frame() {
    let mut rng = common::Rng::new(11);
    let dir = tempfile::tempdir().unwrap();
    for (pattern, file) in [("hiro", "hiro.png"), ("kanji", "kanji.png")] {
        let picture = inner_picture(file);
        let (mut rotation, mut translation, mut sides) = (Vec::new(), Vec::new(), Vec::new());
        for (blur, noise) in [(0.0f32, 0.0), (0.8, 3.0)] {
            for distance in [0.45, 0.7, 1.0, 1.3] {
                for elevation in [40.0, 55.0, 70.0] {
                    let azimuth = rng.range(0.0, 360.0);
                    let eye = common::light(azimuth, elevation) * distance;
                    let aim = DVec3::new(rng.range(-0.02, 0.02), rng.range(-0.02, 0.02), 0.0);
                    let cam = Camera::look_at(eye, aim, Camera::k_from_fov_y(50.0, W, H), W, H);
                    // 6 × 6 samples, a finely antialiased renderer: with 2 × 2 the renderer's own
                    // staircase along edges near the pixel grid doubles the rotation error
                    // (kanji's median 0.10° against 0.043°).
                    let img = render(&cam, &picture, blur, noise, rng.next_u64(), 6);
                    let path = write_scene(dir.path(), &cam, &img, &scene_text(pattern));
                    let what = format!("{pattern} d {distance} el {elevation} az {azimuth:.0} blur {blur}");
                    let scene = umbra::pipeline::load_scene(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
                    let report = scene.pose.as_ref().unwrap();
                    assert_eq!(report.family.as_deref(), Some("artoolkit"));
                    assert_eq!((report.id, report.pattern.as_deref()), (None, Some(pattern)));
                    let confidence = report.pattern_confidence.unwrap();
                    let r = angle_deg(&scene.camera.r, &cam.r);
                    // The frame itself: a wrong orientation is off by 90° or more.
                    assert!(r < 10.0, "{what}: rotation off by {r}° (confidence {confidence:.2})");
                    assert!(report.edge_rms_px.is_some(), "{what}: edges not refined");
                    let c = report.corners.map(DVec2::from_array);
                    let side = (0..4).map(|i| c[i].distance(c[(i + 1) % 4])).fold(f64::INFINITY, f64::min);
                    let t = (scene.camera.t - cam.t).length() / cam.t.length() * 100.0;
                    eprintln!(
                        "{what}: side {side:.0} px, rotation {r:.3}°, translation {t:.3} %, confidence {confidence:.2}"
                    );
                    sides.push(side);
                    // Accuracy on markers of 50 px and more; smaller ones must be found, in the
                    // right frame, but four corners 40 px apart fix the rotation to a few tenths.
                    if side >= 50.0 {
                        rotation.push(r);
                        translation.push(t);
                    }
                }
            }
        }
        let smallest = sides.iter().copied().fold(f64::INFINITY, f64::min);
        let (rm, tm) = (median(&mut rotation), median(&mut translation));
        eprintln!(
            "{pattern}: {} frames found; {} of 50 px or more: rotation median {rm:.4}° max {:.3}°, translation \
             median {tm:.3} % max {:.3} %; smallest marker {smallest:.0} px",
            sides.len(),
            rotation.len(),
            rotation.last().unwrap(),
            translation.last().unwrap()
        );
        assert!(smallest < 45.0, "the sweep should reach markers of about 40 px, not {smallest}");
        // Measured: hiro 0.021°, kanji 0.043° (half the frames blurred σ 0.8 px with noise σ 3);
        // the judged thresholds are 0.1° and 0.5 %.
        assert!(rm <= 0.1, "{pattern}: rotation median {rm}°");
        assert!(tm <= 0.5, "{pattern}: translation median {tm} %");
    }
}

#[test]
fn the_wrong_pattern_is_not_found_and_errors_name_the_field() {
    let eye = common::light(30.0, 60.0) * 0.6;
    let cam = Camera::look_at(eye, DVec3::ZERO, Camera::k_from_fov_y(50.0, W, H), W, H);
    let img = render(&cam, &inner_picture("hiro.png"), 0.5, 1.0, 3, 2);
    let dir = tempfile::tempdir().unwrap();
    let input_error = |path: &Path| match umbra::pipeline::load_scene(path) {
        Err(umbra::Error::Input { field, message, .. }) => (field, message),
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("expected an input error"),
    };
    // A kanji marker is looked for in a frame of hiro: not found, and the message says how to go on.
    let path = write_scene(dir.path(), &cam, &img, &scene_text("kanji"));
    let (field, message) = input_error(&path);
    assert_eq!(field, "inputs.frame");
    assert!(message.contains("kanji") && message.contains("corners"), "{message}");
    // A .patt file of the scene's folder: the bundled hiro, copied.
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/patterns/patt.hiro"),
        dir.path().join("mine.patt"),
    )
    .unwrap();
    let path = write_scene(dir.path(), &cam, &img, &scene_text("mine.patt"));
    let scene = umbra::pipeline::load_scene(&path).expect("custom pattern");
    assert!(angle_deg(&scene.camera.r, &cam.r) < 1.0);
    // Bad files and fields.
    std::fs::write(dir.path().join("bad.patt"), "12 34").unwrap();
    let path = write_scene(dir.path(), &cam, &img, &scene_text("bad.patt"));
    let (field, message) = input_error(&path);
    assert_eq!(field, "marker.pattern");
    assert!(message.contains("bad.patt") && message.contains("3072"), "{message}");
    let path = write_scene(dir.path(), &cam, &img, &scene_text("hiro").replace("pattern = \"hiro\"\n", ""));
    assert_eq!(input_error(&path).0, "marker.pattern");
    let path = write_scene(dir.path(), &cam, &img, &scene_text("hiro").replace("family = \"artoolkit\"\n", ""));
    assert_eq!(input_error(&path).0, "marker.pattern");
    let path = write_scene(
        dir.path(),
        &cam,
        &img,
        &scene_text("hiro").replace("pattern = \"hiro\"", "pattern = \"hiro\"\npattern_ratio = 1.5"),
    );
    assert_eq!(input_error(&path).0, "marker.pattern_ratio");
}

//! Issue 7, item 1: parameters and scenes at the extremes. Every case goes through the library
//! as the CLI does (`Scene::from_toml_str` → `pipeline::prepare` → `pipeline::run`) and must end
//! in a sensible answer or, where no answer exists, in a clear input error:
//!
//! - the light is finite, of unit length and above the plane (z > 0);
//! - every IoU lies in [0, 1] and the counts agree with the mask (TP + FN = |M|);
//! - samples at or below the horizon score nothing (no TP, no FP): they cast no shadow;
//! - `--method thesis`: the result is the best sample above the plane of the last cap scored
//!   and lies within that cap (docs/conventions.md: the thesis's result may score below the initial
//!   estimate, as its tables show, so "never worse than the initial estimate" is asserted
//!   where the method promises it: r = 0 returns the initial estimate, and umbra's method);
//! - `--method umbra` (which ignores α, r, s, m, n) gives a valid answer never worse than the
//!   initial estimate, or the same clear error.
//!
//! The thesis's parameters are tested on one small scene each; umbra's method once per scene.

mod common;

use std::sync::atomic::AtomicBool;

use common::{light, orbit_camera, Rng};
use glam::{DVec2, DVec3};
use image::{GrayImage, Luma};
use umbra::base::angle_between;
use umbra::base::mat3_rows;
use umbra::pipeline::{self, Prepared};
use umbra::scene::camera::Camera;
use umbra::scene::mesh::Mesh;
use umbra::scene::Scene;
use umbra::search::cap::cap_samples;
use umbra::search::Method;
use umbra::search::{Estimate, SearchEvent, SearchParams};
use umbra::shadow::{Counts, CpuScorer};
use umbra::Error;

const W: u32 = 160;
const H: u32 = 120;

/// A small grid for the thesis's method where the case is not about m × n.
fn small() -> SearchParams {
    SearchParams { alpha_deg: 30.0, r: 3, s: 3, m: 17, n: 33 }
}

// ---------------------------------------------------------------------------------------------
// Building scenes

/// What the scene's mask is.
enum MaskSpec {
    /// The exact visible shadow of this light (computed with the scene's own mesh and camera).
    Exact(DVec3),
    /// A given image.
    Image(GrayImage),
}

struct Fixture {
    _dir: tempfile::TempDir,
    scene: Scene,
}

fn camera_toml(c: &Camera) -> String {
    let k = mat3_rows(c.k);
    let r = mat3_rows(c.r);
    format!(
        "[camera]\nimage_size = [{}, {}]\nK = {k:?}\nR = {r:?}\nt = {:?}\n\n[marker]\nsize = 1.0\n\n",
        c.width,
        c.height,
        c.t.to_array()
    )
}

/// Writes a scene with `camera`, the `[object]` table `object` (glTF files it names go in
/// `files`), the mask `mask`, and loads it. `truth` goes to `[truth]` when given.
fn fixture(camera: &Camera, object: &str, meshes: &[(&str, &Mesh)], mask: MaskSpec, truth: Option<DVec3>) -> Fixture {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, mesh) in meshes {
        umbra::scene::object::write_gltf(mesh, &dir.path().join(name)).expect("write gltf");
    }
    let mut text = camera_toml(camera);
    text += &format!("[object]\n{object}\n\n[inputs]\nmask = \"mask.png\"\n");
    if let Some(t) = truth {
        text += &format!("\n[truth]\nlight = {:?}\nkind = \"gt\"\n", t.to_array());
    }
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, &text).expect("write scene");
    let scene = umbra::pipeline::load_scene(&path).unwrap_or_else(|e| panic!("scene does not load: {e}\n{text}"));
    let image = match mask {
        MaskSpec::Exact(v) => {
            let (w, h) = (scene.camera.width, scene.camera.height);
            let empty = CpuScorer::new(&scene.camera, &scene.mesh, &vec![false; (w * h) as usize]);
            let shadow = empty.visible_shadow(v);
            GrayImage::from_fn(w, h, |x, y| Luma([if shadow[(y * w + x) as usize] { 255 } else { 0 }]))
        }
        MaskSpec::Image(image) => image,
    };
    image.save(dir.path().join("mask.png")).expect("write mask");
    Fixture { _dir: dir, scene }
}

fn base_camera() -> Camera {
    orbit_camera(6.0, 45.0, 30.0, 40.0, W, H)
}

const CUBE: &str = "kind = \"box\"\nsize = [1.0, 1.0, 1.0]";

/// The base scene: a unit cube, its exact visible shadow of a light at azimuth 200°, 40°.
fn base() -> Fixture {
    let truth = light(200.0, 40.0);
    fixture(&base_camera(), CUBE, &[], MaskSpec::Exact(truth), Some(truth))
}

// ---------------------------------------------------------------------------------------------
// Checking answers

fn assert_sensible_light(v: DVec3, what: &str) {
    assert!(v.is_finite(), "{what}: light not finite: {v}");
    assert!((v.length() - 1.0).abs() < 1e-9, "{what}: light not of unit length: {v} ({})", v.length());
    assert!(v.z > 0.0, "{what}: light not above the plane: {v}");
}

fn assert_counts(c: &Counts, mask_pixels: usize, what: &str) {
    let iou = c.iou();
    assert!((0.0..=1.0).contains(&iou), "{what}: IoU {iou} outside [0, 1]");
    assert_eq!(c.tp as usize + c.fn_ as usize, mask_pixels, "{what}: TP + FN is not |M|");
}

/// The last cap the thesis's method scored, as its events report it.
#[derive(Default)]
struct LastCap {
    center: DVec3,
    alpha: f64,
    samples: Vec<DVec3>,
    counts: Vec<Counts>,
    caps: usize,
}

/// Runs `method` with `params` and checks the answer; returns it (or the input error, which
/// must name something and say why).
fn run(p: &Prepared, method: Method, params: SearchParams, what: &str) -> Result<Estimate, Error> {
    let mut last = LastCap::default();
    let mut observe = |e: &SearchEvent| {
        if let SearchEvent::CapScored { center, alpha_rad, samples, counts, .. } = e {
            // Samples at or below the horizon cast no shadow on the plane and score nothing.
            for (s, c) in samples.iter().zip(counts.iter()) {
                assert!(s.is_finite() && (s.length() - 1.0).abs() < 1e-9, "{what}: cap sample {s}");
                if s.z <= 0.0 {
                    assert_eq!((c.tp, c.fp), (0, 0), "{what}: a sample below the horizon scored {c:?}");
                }
            }
            if method == Method::Thesis {
                last = LastCap {
                    center: *center,
                    alpha: *alpha_rad,
                    samples: samples.to_vec(),
                    counts: counts.to_vec(),
                    caps: last.caps + 1,
                };
            }
        }
    };
    let est = match pipeline::run(p, method, &params, &AtomicBool::new(false), &mut observe) {
        Ok(est) => est,
        Err(e) => {
            assert_clear(&e, what);
            return Err(e);
        }
    };
    let mask_pixels = p.mask.count();
    assert_sensible_light(est.result.light, what);
    assert_sensible_light(est.initial.light, &format!("{what} (initial)"));
    assert_counts(&est.result.counts, mask_pixels, what);
    assert_counts(&est.initial.counts, mask_pixels, &format!("{what} (initial)"));
    assert_eq!(p.scorer.score(est.result.light), est.result.counts, "{what}: reported counts are not the light's");
    match method {
        Method::Thesis => {
            assert_eq!(last.caps, params.r as usize, "{what}: caps scored");
            if params.r == 0 {
                assert_eq!(est.result, est.initial, "{what}: r = 0 must return the initial estimate");
            } else {
                // Within the cap that was searched, and its best sample above the plane.
                let off = angle_between(est.result.light, last.center);
                assert!(off <= last.alpha + 1e-9, "{what}: result {off} rad from the last cap's center");
                let above: Vec<usize> = (0..last.samples.len()).filter(|&i| last.samples[i].z > 0.0).collect();
                if above.is_empty() {
                    // A cap of samples all below the horizon keeps the previous result.
                } else {
                    let best = above.iter().find(|&&i| last.samples[i] == est.result.light);
                    assert!(best.is_some(), "{what}: the result is not a sample of the last cap");
                    for &i in &above {
                        assert!(!last.counts[i].beats(&est.result.counts), "{what}: a sample of the last cap beats it");
                    }
                }
            }
        }
        Method::Umbra => {
            // umbra's method maximizes its own continuous score (M plus the foreground's
            // sizeable components, pixels under the object don't-care; docs/methods.md), then centers
            // the answer on the plateau of the highest integer IoU: never worse than the
            // initial estimate on the first, or else not on the second. (Against M alone its
            // integer IoU can fall below the initial's: an object filling the image gave 0.047
            // against 0.759, the pixels under the object being don't-care for umbra.)
            let (result, initial) = (p.soft.score(est.result.light).iou(), p.soft.score(est.initial.light).iou());
            assert!(
                result >= initial - 1e-12 || !est.initial.counts.beats(&est.result.counts),
                "{what}: umbra's result scores {result} below the initial estimate's {initial} (integer IoU {} vs {})",
                est.result.counts.iou(),
                est.initial.counts.iou()
            );
        }
    }
    Ok(est)
}

/// An input error that names a field and says something.
fn assert_clear(e: &Error, what: &str) {
    match e {
        Error::Input { field, message, .. } => {
            assert!(!field.is_empty() && message.len() > 10, "{what}: unclear error: {e}");
        }
        other => panic!("{what}: expected an answer or an input error, got {other}"),
    }
}

/// The thesis's method with `params` must answer; umbra's method must answer too.
fn answers(f: &Fixture, params: SearchParams, what: &str) -> Estimate {
    let p = prepare(f, what).unwrap_or_else(|e| panic!("{what}: prepare failed: {e}"));
    let est = run(&p, Method::Thesis, params, what).unwrap_or_else(|e| panic!("{what}: {e}"));
    run(&p, Method::Umbra, SearchParams::default(), &format!("{what} (umbra)"))
        .unwrap_or_else(|e| panic!("{what} (umbra): {e}"));
    est
}

/// Either both methods answer sensibly, or the preparation or the search ends in a clear input
/// error (for cases such as a mask with no usable shadow).
fn answers_or_says_why(f: &Fixture, what: &str) -> Option<Estimate> {
    let p = match prepare(f, what) {
        Ok(p) => p,
        Err(e) => {
            assert_clear(&e, what);
            println!("{what}: {e}");
            return None;
        }
    };
    let thesis = run(&p, Method::Thesis, small(), what);
    let umbra = run(&p, Method::Umbra, SearchParams::default(), &format!("{what} (umbra)"));
    if let Err(e) = &umbra {
        println!("{what} (umbra): {e}");
    }
    match thesis {
        Ok(est) => Some(est),
        Err(e) => {
            println!("{what}: {e}");
            None
        }
    }
}

fn prepare(f: &Fixture, _what: &str) -> umbra::Result<Prepared> {
    pipeline::prepare(f.scene.clone(), None)
}

// ---------------------------------------------------------------------------------------------
// Light directions

/// A mushroom (a thin post under a wide slab, as a glTF mesh): at the zenith its shadow is the
/// slab's square around the post, part of it visible under the slab's edge.
fn mushroom() -> Mesh {
    let post = common::box_mesh(DVec3::new(0.2, 0.2, 1.0));
    let mut slab = common::box_mesh(DVec3::new(1.6, 1.6, 0.2));
    for v in &mut slab.vertices {
        v.z += 1.0;
    }
    join(&[post, slab])
}

fn join(meshes: &[Mesh]) -> Mesh {
    let mut out = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    for m in meshes {
        let base = out.vertices.len() as u32;
        out.vertices.extend(&m.vertices);
        out.triangles.extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    out
}

#[test]
fn light_within_a_microradian_of_the_zenith() {
    let mesh = mushroom();
    let camera = orbit_camera(7.0, 30.0, 30.0, 40.0, W, H);
    for (truth, name) in
        [(DVec3::new(1e-7, 0.0, 1.0).normalize(), "1e-7 rad off the zenith"), (DVec3::Z, "exactly at the zenith")]
    {
        assert!(angle_between(truth, DVec3::Z) < 1e-6);
        let f =
            fixture(&camera, "kind = \"gltf\"\npath = \"m.gltf\"", &[("m.gltf", &mesh)], MaskSpec::Exact(truth), None);
        let est = answers(&f, small(), name);
        // The exact mask is matched well by lights close to the zenith.
        let err = angle_between(est.result.light, truth).to_degrees();
        assert!(est.result.counts.iou() > 0.5, "{name}: IoU {}", est.result.counts.iou());
        assert!(err < 10.0, "{name}: {err}° from the truth");
    }
}

#[test]
fn caps_at_the_zenith_and_tiny_alpha_keep_distinct_unit_samples() {
    // Where f64 is required: at α = 1e-4° with m = 129 the rings lie 1.35e-8 rad apart, below
    // f32's resolution of unit vectors (about 6e-8), so f32 samples collapse into one another.
    for center in [DVec3::Z, DVec3::new(1e-7, 0.0, 1.0).normalize(), DVec3::new(0.0, 1e-300, 1.0), DVec3::X] {
        for alpha_deg in [1e-4, 0.01, 90.0, 179.0, 180.0] {
            let alpha = f64::to_radians(alpha_deg);
            let s = cap_samples(center, alpha, 129, 8);
            for (k, v) in s.iter().enumerate() {
                assert!(v.is_finite() && (v.length() - 1.0).abs() < 1e-12, "{center} α {alpha_deg}: {v}");
                let phi = alpha * (k / 8 + 1) as f64 / 129.0;
                let got = angle_between(*v, center.normalize());
                assert!((got - phi).abs() < 1e-12 + 1e-9 * phi, "{center} α {alpha_deg}: φ {got} vs {phi}");
            }
            // Consecutive rings along one column stay apart in f64.
            for k in 0..128 {
                assert!(s[k * 8] != s[(k + 1) * 8], "{center} α {alpha_deg}: rings {k} and {} coincide", k + 1);
            }
        }
    }
    let s = cap_samples(DVec3::new(0.3, 0.2, 0.9).normalize(), 1e-4f64.to_radians(), 129, 8);
    let f32_rings: std::collections::HashSet<[u32; 3]> =
        (0..129).map(|k| s[k * 8].as_vec3().to_array().map(f32::to_bits)).collect();
    assert!(f32_rings.len() < 129, "f32 would keep the rings apart ({} distinct)", f32_rings.len());
}

#[test]
fn light_at_half_a_degree_of_elevation() {
    // The shadow runs about 115 object heights away, far beyond the image.
    let truth = light(250.0, 0.5);
    let camera = orbit_camera(8.0, 50.0, 30.0, 40.0, W, H);
    let f = fixture(&camera, CUBE, &[], MaskSpec::Exact(truth), Some(truth));
    let est = answers(&f, small(), "0.5° elevation");
    assert!(est.result.counts.iou() > 0.3, "IoU {}", est.result.counts.iou());
}

// ---------------------------------------------------------------------------------------------
// Search parameters (the thesis's method; umbra's ignores them)

#[test]
fn alpha_at_the_extremes() {
    let f = base();
    for alpha_deg in [1e-4, 0.01, 90.0, 179.0, 180.0] {
        let what = format!("α {alpha_deg}°");
        let params = SearchParams { alpha_deg, ..small() };
        let est = answers(&f, params, &what);
        if alpha_deg < 0.1 {
            // Tiny caps stay next to the initial estimate: each cap is centered on a sample of
            // the one before, so r caps reach at most r · α from it.
            let off = angle_between(est.result.light, est.initial.light).to_degrees();
            let reach: f64 = est.caps.iter().map(|c| c.alpha_deg).sum();
            assert!(reach <= 3.0 * alpha_deg + 1e-12, "{what}: caps grew: {reach}°");
            assert!(off <= reach + 1e-9, "{what}: moved {off}° from the initial estimate");
        }
    }
    // Wide caps with the default grid, more samplings.
    for alpha_deg in [90.0, 179.0] {
        answers(&f, SearchParams { alpha_deg, r: 4, ..SearchParams::default() }, &format!("α {alpha_deg}°, 129 × 513"));
    }
}

#[test]
fn grid_sizes_at_the_extremes() {
    let f = base();
    for (m, n) in [(1, 1), (1, 2), (17, 2), (2, 1), (1, 513), (257, 1)] {
        answers(&f, SearchParams { m, n, ..small() }, &format!("m × n = {m} × {n}"));
    }
}

#[test]
fn descent_deeper_than_the_grid() {
    let f = base();
    for (s, m, n) in [(20, 5, 5), (64, 17, 33), (0, 17, 33), (1000, 3, 3), (1000, 129, 513)] {
        let est = answers(&f, SearchParams { s, m, n, ..small() }, &format!("s = {s}, {m} × {n}"));
        assert!(est.caps.iter().all(|c| c.sectors.len() == 1 + s.max(1) as usize));
    }
    // Past the limit (once an out-of-memory abort: the descent reserved a level per s): the
    // clear error.
    let p = prepare(&f, "s huge").unwrap();
    for (params, field) in [
        (SearchParams { s: u32::MAX, ..small() }, "--s"),
        (SearchParams { s: 1001, ..small() }, "--s"),
        (SearchParams { r: u32::MAX, ..small() }, "--r"),
        (SearchParams { r: 1000, m: 50_000, n: 1000, ..small() }, "--r"),
    ] {
        match run(&p, Method::Thesis, params, "limits") {
            Err(Error::Input { field: f, .. }) => assert_eq!(f, field, "{params:?}"),
            other => panic!("{params:?}: expected an input error, got {:?}", other.map(|e| e.result)),
        }
    }
}

#[test]
fn samplings_zero_and_ten() {
    let f = base();
    let est = answers(&f, SearchParams { r: 0, ..small() }, "r = 0");
    assert_eq!(est.result, est.initial);
    answers(&f, SearchParams { r: 10, ..SearchParams::default() }, "r = 10, defaults");
    answers(&f, SearchParams { r: 10, alpha_deg: 1e-4, ..SearchParams::default() }, "r = 10, α 1e-4°");
    answers(&f, SearchParams { r: 10, s: 20, m: 1, n: 1, alpha_deg: 179.0 }, "r = 10, s = 20, 1 × 1, α 179°");
}

// ---------------------------------------------------------------------------------------------
// Masks

fn mask_image(mut pixel: impl FnMut(u32, u32) -> u8) -> GrayImage {
    GrayImage::from_fn(W, H, |x, y| Luma([pixel(x, y)]))
}

fn with_mask(image: GrayImage) -> Fixture {
    fixture(&base_camera(), CUBE, &[], MaskSpec::Image(image), None)
}

#[test]
fn full_mask() {
    let est = answers(&with_mask(mask_image(|_, _| 255)), small(), "full mask");
    assert!(est.result.counts.iou() > 0.0);
}

#[test]
fn single_pixel_mask() {
    // A pixel of the exact shadow, so it sees the plane away from the object.
    let f = base();
    let shadow: Vec<bool> = {
        let s = CpuScorer::new(&f.scene.camera, &f.scene.mesh, &vec![false; (W * H) as usize]);
        s.visible_shadow(light(200.0, 40.0))
    };
    let at = shadow.iter().position(|&s| s).expect("some shadow");
    let (px, py) = (at as u32 % W, at as u32 / W);
    let est = answers(&with_mask(mask_image(|x, y| if (x, y) == (px, py) { 255 } else { 0 })), small(), "one pixel");
    assert_eq!(est.result.counts.tp + est.result.counts.fn_, 1);
    // A corner pixel too (it may not see the plane: then a clear error).
    answers_or_says_why(&with_mask(mask_image(|x, y| if (x, y) == (0, 0) { 255 } else { 0 })), "corner pixel");
}

#[test]
fn ring_mask() {
    let ring = mask_image(|x, y| {
        let d = DVec2::new(x as f64 - 50.0, y as f64 - 80.0).length();
        if (15.0..20.0).contains(&d) {
            255
        } else {
            0
        }
    });
    answers(&with_mask(ring), small(), "ring");
}

#[test]
fn many_components_mask() {
    let dots = mask_image(|x, y| if x % 8 < 3 && y % 8 < 3 { 255 } else { 0 });
    answers(&with_mask(dots), small(), "many components");
}

#[test]
fn noise_masks() {
    let mut rng = Rng::new(77);
    let noise = mask_image(|_, _| (rng.next_u64() & 0xff) as u8);
    answers(&with_mask(noise), small(), "uniform noise");
    let mut rng = Rng::new(78);
    let salt = mask_image(|_, _| if rng.next_u64() % 50 == 0 { 255 } else { 0 });
    answers(&with_mask(salt), small(), "salt noise");
    // One gray value everywhere: either an answer (all foreground) or the clear error for a
    // mask without shadow.
    answers_or_says_why(&with_mask(mask_image(|_, _| 128)), "all mid-gray");
    answers_or_says_why(&with_mask(mask_image(|_, _| 1)), "all 1");
    // All black: the clear error.
    match prepare(&with_mask(mask_image(|_, _| 0)), "all black") {
        Err(e @ Error::Input { .. }) => assert!(e.to_string().contains("no shadow pixels"), "{e}"),
        Err(e) => panic!("all black: {e}"),
        Ok(_) => panic!("all black: expected an error"),
    }
}

// ---------------------------------------------------------------------------------------------
// Cameras and objects

#[test]
fn camera_almost_parallel_to_the_plane() {
    // At 0.3° elevation the camera looks slightly up at the cube: the upper part of the image
    // sees no plane (rays that miss it).
    for elevation in [2.0, 0.3] {
        let camera = orbit_camera(6.0, elevation, 30.0, 40.0, W, H);
        assert!(camera.back_project_to_plane(DVec2::new(80.0, 0.5)).is_none(), "the top row should miss the plane");
        let truth = light(150.0, 35.0);
        let f = fixture(&camera, CUBE, &[], MaskSpec::Exact(truth), Some(truth));
        answers_or_says_why(&f, &format!("camera at {elevation}°"));
        // A full mask: most of its pixels see no plane.
        let f = fixture(&camera, CUBE, &[], MaskSpec::Image(mask_image(|_, _| 255)), None);
        answers_or_says_why(&f, &format!("camera at {elevation}°, full mask"));
    }
}

#[test]
fn object_larger_than_the_image_or_partly_out_of_it() {
    let camera = orbit_camera(6.0, 60.0, 30.0, 40.0, W, H);
    let band = mask_image(|_, y| if y > H - 15 { 255 } else { 0 });
    let f = fixture(&camera, "kind = \"box\"\nsize = [8.0, 8.0, 1.0]", &[], MaskSpec::Image(band), None);
    answers_or_says_why(&f, "object larger than the image");
    let truth = light(120.0, 45.0);
    let f = fixture(&camera, "kind = \"box\"\nsize = [4.0, 4.0, 1.0]", &[], MaskSpec::Exact(truth), Some(truth));
    answers_or_says_why(&f, "object filling the image");
    for position in ["[2.0, 0.0]", "[0.0, -2.5]", "[40.0, 40.0]"] {
        let object = format!("{CUBE}\nposition = {position}");
        let f = fixture(&camera, &object, &[], MaskSpec::Exact(truth), Some(truth));
        answers_or_says_why(&f, &format!("object at {position}"));
    }
}

// ---------------------------------------------------------------------------------------------
// Degenerate meshes (glTF)

fn gltf_case(mesh: &Mesh, what: &str) -> Option<Estimate> {
    let truth = light(200.0, 40.0);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.gltf");
    // A mesh the library refuses to write is not a case for the loader.
    umbra::scene::object::write_gltf(mesh, &path).ok()?;
    let mut text = camera_toml(&base_camera());
    text += "[object]\nkind = \"gltf\"\npath = \"m.gltf\"\n\n[inputs]\nmask = \"mask.png\"\n";
    let scene_path = dir.path().join("scene.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let scene = match umbra::pipeline::load_scene(&scene_path) {
        Ok(s) => s,
        Err(e) => {
            assert_clear(&e, what);
            assert!(e.to_string().contains("object.path"), "{what}: {e}");
            println!("{what}: {e}");
            return None;
        }
    };
    // The exact mask of the unit cube (what the degenerate variants stand for), so the mask is
    // never empty.
    let cube = umbra::scene::object::box_mesh(DVec3::ONE);
    let shadow = CpuScorer::new(&scene.camera, &cube, &vec![false; (W * H) as usize]).visible_shadow(truth);
    let image = mask_image(|x, y| if shadow[(y * W + x) as usize] { 255 } else { 0 });
    image.save(dir.path().join("mask.png")).unwrap();
    let f = Fixture { _dir: dir, scene };
    answers_or_says_why(&f, what)
}

fn cube() -> Mesh {
    common::box_mesh(DVec3::ONE)
}

#[test]
fn degenerate_meshes() {
    // Zero-area triangles: collinear corners and repeated corners, beside the cube.
    let mut m = cube();
    m.vertices.extend([DVec3::new(0.0, 0.0, 0.2), DVec3::new(0.0, 0.0, 0.6), DVec3::new(0.0, 0.0, 0.9)]);
    m.triangles.extend([[8, 9, 10], [0, 0, 1], [3, 3, 3], [8, 10, 9]]);
    let est = gltf_case(&m, "zero-area triangles").expect("zero-area triangles: an answer");
    assert!(est.result.counts.iou() > 0.8, "IoU {}", est.result.counts.iou());

    // Duplicated vertices: every triangle with its own corners, and every triangle twice.
    let c = cube();
    let mut m = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    for t in 0..c.triangles.len() {
        let base = m.vertices.len() as u32;
        m.vertices.extend(c.triangle(t));
        m.triangles.push([base, base + 1, base + 2]);
        m.triangles.push([base, base + 1, base + 2]);
    }
    let est = gltf_case(&m, "duplicated vertices").expect("duplicated vertices: an answer");
    assert!(est.result.counts.iou() > 0.8, "IoU {}", est.result.counts.iou());

    // Non-manifold: two cubes sharing one edge, a fin (a lone triangle) on top, an open box.
    let mut other = cube();
    for v in &mut other.vertices {
        *v += DVec3::new(1.0, 1.0, 0.0);
    }
    let mut m = join(&[cube(), other]);
    let top = m.vertices.len() as u32;
    m.vertices.extend([DVec3::new(-0.5, -0.5, 1.0), DVec3::new(0.5, 0.5, 1.0), DVec3::new(0.0, 0.0, 1.8)]);
    m.triangles.push([top, top + 1, top + 2]);
    gltf_case(&m, "non-manifold").expect("non-manifold: an answer");
    let mut open = cube();
    open.triangles.truncate(10);
    gltf_case(&open, "open box").expect("open box: an answer");

    // Only a flat quad on the plane: no object point above the plane, so no candidate light.
    let flat = Mesh {
        vertices: vec![DVec3::new(-0.5, -0.5, 0.0), DVec3::new(0.5, -0.5, 0.0), DVec3::new(0.5, 0.5, 0.0)],
        triangles: vec![[0, 1, 2]],
    };
    gltf_case(&flat, "flat triangle");
    // Every triangle of zero area.
    let needle = Mesh {
        vertices: vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.0, 0.0, 1.0)],
        triangles: vec![[0, 1, 2], [2, 1, 0]],
    };
    gltf_case(&needle, "needle (all triangles of zero area)");

    // Huge coordinates: a cube of side 1e6 and 1e15 (the object covers everything), and a unit
    // cube 1e7 units from the origin (f32 positions in the file: the loader recenters it).
    for scale in [1e6, 1e15, 1e30] {
        let mut m = cube();
        m.vertices.iter_mut().for_each(|v| *v *= scale);
        gltf_case(&m, &format!("cube of side {scale:e}"));
    }
    let mut far = cube();
    far.vertices.iter_mut().for_each(|v| *v += DVec3::new(1e7, -1e7, 3e7));
    gltf_case(&far, "unit cube at 1e7");
    let mut tiny = cube();
    tiny.vertices.iter_mut().for_each(|v| *v *= 1e-12);
    gltf_case(&tiny, "cube of side 1e-12");
}

#[test]
fn huge_meshes_keep_distinct_object_points() {
    // Object points of a cube of side 1e15 must not merge (a saturating integer key once
    // merged every point beyond 9.2e9 units into one).
    let mut m = umbra::scene::object::box_mesh(DVec3::ONE);
    m.vertices.iter_mut().for_each(|v| *v *= 1e15);
    assert_eq!(m.object_points().len(), 38);
}

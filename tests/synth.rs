//! `umbra synth`: scene sets and the error models of estimated masks.

use std::path::{Path, PathBuf};

use umbra::scene::object::write_gltf;
use umbra::synth::l_block_mesh;

fn asset(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The shipped L-shaped block is `l_block_mesh()` written by `write_gltf`. With
/// `UMBRA_WRITE_ASSETS=1` the test (re)writes the asset instead.
#[test]
fn shipped_l_block_is_l_block_mesh() {
    let shipped = asset("assets/objects/l_block.gltf");
    if std::env::var("UMBRA_WRITE_ASSETS").is_ok_and(|v| v == "1") {
        write_gltf(&l_block_mesh(), &shipped).expect("write the asset");
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let fresh = dir.path().join("l_block.gltf");
    write_gltf(&l_block_mesh(), &fresh).expect("write");
    assert_eq!(std::fs::read(&fresh).expect("read"), std::fs::read(&shipped).expect("read the asset"));
}

// ---------------------------------------------------------------------------------------------
// The error models, on a camera looking straight down (pixels are equal squares on the plane,
// so pixel statistics are plane statistics).

use glam::{DVec2, DVec3};
use umbra::base::SplitMix64;
use umbra::scene::camera::Camera;
use umbra::scene::mesh::Mesh;
use umbra::scene::object::box_mesh;
use umbra::shadow::CpuScorer;
use umbra::synth::errors::{self, ErrorKind, ErrorModel, MaskSetting};
use umbra::synth::from_azimuth_elevation;

const SIDE: u32 = 800;

/// A camera 20 units above the marker looking straight down, ±5 units in view: 80 px a unit.
fn nadir_camera() -> Camera {
    let fov = 2.0 * (5.0f64 / 20.0).atan().to_degrees();
    Camera::look_at(DVec3::new(0.0, 0.0, 20.0), DVec3::ZERO, Camera::k_from_fov_y(fov, SIDE, SIDE), SIDE, SIDE)
}

struct Fixture {
    camera: Camera,
    mesh: Mesh,
    light: DVec3,
    hidden: Vec<bool>,
    gt: Vec<bool>,
}

impl Fixture {
    fn new(mesh: Mesh, light: DVec3) -> Fixture {
        let camera = nadir_camera();
        let hidden = errors::object_image(&camera, &mesh);
        let gt = CpuScorer::new(&camera, &mesh, &vec![false; (SIDE * SIDE) as usize]).visible_shadow(light);
        Fixture { camera, mesh, light, hidden, gt }
    }

    fn box_fixture() -> Fixture {
        Fixture::new(box_mesh(DVec3::new(1.0, 0.6, 0.8)), from_azimuth_elevation(30.0, 35.0))
    }

    fn setting(&self) -> MaskSetting<'_> {
        MaskSetting { camera: &self.camera, mesh: &self.mesh, light: self.light, base_center: DVec2::ZERO }
    }

    fn mask(&self, model: &ErrorModel, seed: u64) -> errors::EstimatedMask {
        errors::estimated_mask(&self.setting(), model, &self.gt, &self.hidden, &mut SplitMix64::new(seed))
    }

    /// Plane points of the set pixels of `mask`.
    fn points(&self, mask: &[bool]) -> Vec<DVec2> {
        (0..mask.len())
            .filter(|&i| mask[i])
            .filter_map(|i| {
                let (x, y) = ((i as u32 % SIDE) as f64 + 0.5, (i as u32 / SIDE) as f64 + 0.5);
                self.camera.back_project_to_plane(DVec2::new(x, y)).map(|p| DVec2::new(p.x, p.y))
            })
            .collect()
    }
}

fn count(mask: &[bool]) -> usize {
    mask.iter().filter(|&&m| m).count()
}

/// Direction of the principal axis of `points`, radians in (−π/2, π/2].
fn principal_axis(points: &[DVec2]) -> f64 {
    let n = points.len() as f64;
    let mean = points.iter().fold(DVec2::ZERO, |s, p| s + *p) / n;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = *p - mean;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    0.5 * (2.0 * sxy).atan2(sxx - syy)
}

/// Difference of two axis directions, degrees, in (−90°, 90°].
fn axis_difference_deg(a: f64, b: f64) -> f64 {
    let mut d = (a - b).to_degrees();
    while d > 90.0 {
        d -= 180.0;
    }
    while d <= -90.0 {
        d += 180.0;
    }
    d
}

#[test]
fn every_model_at_severity_zero_is_the_ground_truth() {
    let f = Fixture::box_fixture();
    for kind in ErrorKind::ALL.into_iter().chain(ErrorKind::OPT_IN) {
        for model in kind.models(0.0, false) {
            let m = f.mask(&model, 7);
            assert_eq!(m.visible, f.gt, "{}", model.name());
            let binary: Vec<bool> = m.image.pixels().map(|p| p.0[0] >= 128).collect();
            assert_eq!(binary, f.gt, "{} image", model.name());
        }
    }
}

#[test]
fn the_network_model_combines_every_fault_and_dilation_moves_the_outline() {
    let f = Fixture::box_fixture();
    let gt = count(&f.gt);
    let iou = |m: &[bool]| {
        let both = m.iter().zip(&f.gt).filter(|(a, b)| **a && **b).count();
        both as f64 / (count(m) + gt - both) as f64
    };
    // Severity 1: turned 20°, resized, blobs added, far end cut. Both variants are far from the
    // truth (a shadow network's masks score about 0.56), and differ from each other.
    let models = ErrorKind::Network.models(1.0, false);
    assert_eq!(models.len(), 2);
    let masks: Vec<Vec<bool>> = models.iter().map(|m| f.mask(m, 3).visible).collect();
    for (m, model) in masks.iter().zip(&models) {
        let v = iou(m);
        assert!((0.1..0.8).contains(&v), "{}: IoU {v}", model.name());
        assert!(model.name().starts_with("network_20deg_"), "{}", model.name());
    }
    assert_ne!(masks[0], masks[1]);
    // Its principal axis is turned (by the rotation, the blobs and the cut together).
    let turned = axis_difference_deg(principal_axis(&f.points(&masks[0])), principal_axis(&f.points(&f.gt)));
    assert!(turned.abs() > 5.0, "{turned}°");
    // Dilation adds a band around the outline, erosion takes one out; neither leaves it.
    let [dilated, eroded] = [3.0, -2.0].map(|px| f.mask(&ErrorModel::Dilated { px }, 1).visible);
    assert!(count(&dilated) > gt && count(&eroded) < gt);
    assert!(f.gt.iter().zip(&dilated).all(|(g, d)| !g || *d), "dilation keeps every shadow pixel");
    assert!(eroded.iter().zip(&f.gt).all(|(e, g)| !e || *g), "erosion adds none");
    assert!(dilated.iter().zip(&f.hidden).all(|(d, h)| !(*d && *h)), "the object stays hidden");
    assert_eq!(ErrorModel::Dilated { px: -2.0 }.name(), "eroded_2px");
}

#[test]
fn rotation_turns_the_principal_axis_by_delta() {
    let f = Fixture::box_fixture();
    let gt_cast = f.mask(&ErrorModel::Exact, 0).cast;
    let base = principal_axis(&f.points(&gt_cast));
    for delta in [20.0, -12.0, 30.0] {
        let m = f.mask(&ErrorModel::Rotated { delta_deg: delta }, 0);
        let turned = axis_difference_deg(principal_axis(&f.points(&m.cast)), base);
        assert!((turned - delta).abs() < 0.3, "δ = {delta}: the axis turned {turned}°");
        // A rigid motion: the area stays (up to pixels on the outline).
        let (a, b) = (count(&m.cast) as f64, count(&gt_cast) as f64);
        assert!((a / b - 1.0).abs() < 0.01, "area {a} vs {b}");
    }
}

#[test]
fn length_scale_scales_the_extent_from_the_base_center_along_the_shadow() {
    let f = Fixture::box_fixture();
    let d = errors::shadow_direction(f.light);
    let across = DVec2::new(-d.y, d.x);
    let extent = |points: &[DVec2]| points.iter().map(|p| p.dot(d)).fold(f64::NEG_INFINITY, f64::max);
    let width = |points: &[DVec2]| {
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.dot(across)), hi.max(p.dot(across))));
        hi - lo
    };
    let gt = f.points(&f.mask(&ErrorModel::Exact, 0).cast);
    let pixel = 1.0 / 80.0;
    for s in [1.3, 0.7, 1.5, 0.6] {
        let m = f.points(&f.mask(&ErrorModel::Scaled { factor: s }, 0).cast);
        let (e0, e1) = (extent(&gt), extent(&m));
        assert!((e1 - s * e0).abs() < 2.0 * pixel, "s = {s}: extent {e1} vs {}", s * e0);
        let (w0, w1) = (width(&gt), width(&m));
        assert!((w1 - w0).abs() < 2.0 * pixel, "s = {s}: width {w1} vs {w0}");
    }
}

#[test]
fn soft_edges_are_gray_and_threshold_back_to_the_shadow() {
    let f = Fixture::box_fixture();
    let mut grays = Vec::new();
    for t in [0.5, 1.0] {
        let model = ErrorKind::Soft.models(t, false).remove(0);
        let m = f.mask(&model, 3);
        assert_eq!(m.visible, f.gt, "the binary part is the ground truth");
        let gray = m.image.pixels().filter(|p| (40..=200).contains(&p.0[0])).count();
        grays.push(gray);
        let (pre, _) = umbra::mask::preprocess(&m.image, umbra::mask::Polarity::White, Path::new("soft"), "soft")
            .expect("preprocess");
        let both = pre.pixels.iter().zip(&f.gt).filter(|(a, b)| **a && **b).count();
        let union = count(&pre.pixels) + count(&f.gt) - both;
        let floor = if t < 0.75 { 0.95 } else { 0.9 };
        assert!(
            both as f64 / union as f64 > floor,
            "{}: IoU after preprocessing {}",
            model.name(),
            both as f64 / union as f64
        );
        let max = m.image.pixels().map(|p| p.0[0]).max().unwrap_or(0);
        assert!(max < 255, "dimmed: the brightest pixel is {max}");
    }
    assert!(grays[0] > 500 && grays[1] > grays[0], "gray edge pixels grow with σ: {grays:?}");
}

#[test]
fn blobs_add_concave_extensions_on_the_outline() {
    let f = Fixture::box_fixture();
    let gt_n = count(&f.gt);
    for t in [0.5, 1.0] {
        let model = ErrorKind::Blobs.models(t, false).remove(0);
        let ErrorModel::Blobs { area_fraction, count: disks } = model else { unreachable!() };
        let m = f.mask(&model, 11);
        assert!(f.gt.iter().zip(&m.visible).all(|(g, v)| !*g || *v), "the shadow is kept");
        let added = count(&m.visible) - gt_n;
        let want = area_fraction * gt_n as f64;
        assert!((added as f64 - want).abs() <= 0.01 * want + 2.0, "added {added}, wanted {want}");
        assert_eq!(m.stats.centers.len(), disks as usize);
        // Centers lie on the shadow's outline, and every added pixel within the radius of one.
        let gt_points = f.points(&f.gt);
        let radius = m.stats.radii[0];
        for c in &m.stats.centers {
            let c = DVec2::from_array(*c);
            let nearest = gt_points.iter().map(|p| p.distance(c)).fold(f64::INFINITY, f64::min);
            assert!(nearest < 2.0 / 80.0, "center {c} is {nearest} from the shadow");
        }
        let extra: Vec<bool> = m.visible.iter().zip(&f.gt).map(|(v, g)| *v && !*g).collect();
        for p in f.points(&extra) {
            let d = m.stats.centers.iter().map(|c| p.distance(DVec2::from_array(*c))).fold(f64::INFINITY, f64::min);
            assert!(d <= radius + 1e-9, "an added pixel lies {d} from every center (radius {radius})");
        }
        // One region: preprocessing keeps all of it.
        let (pre, _) =
            umbra::mask::preprocess(&m.image, umbra::mask::Polarity::White, Path::new("b"), "b").expect("preprocess");
        assert_eq!(pre.pixels, m.visible);
    }
}

#[test]
fn holes_reduce_the_area_and_keep_the_outer_boundary() {
    let f = Fixture::box_fixture();
    let gt_n = count(&f.gt);
    for t in [0.5, 1.0] {
        let model = ErrorKind::Holes.models(t, false).remove(0);
        let ErrorModel::Holes { area_fraction, .. } = model else { unreachable!() };
        let m = f.mask(&model, 5);
        assert!(m.visible.iter().zip(&f.gt).all(|(v, g)| !*v || *g), "holes only take away");
        let removed = gt_n - count(&m.visible);
        assert!(removed > 0);
        assert!(
            removed as f64 <= area_fraction * gt_n as f64 + 1.0,
            "removed {removed} > {}",
            area_fraction * gt_n as f64
        );
        assert!(
            removed as f64 >= 0.5 * area_fraction * gt_n as f64,
            "removed only {removed} of {}",
            area_fraction * gt_n as f64
        );
        // Filling the outer contour gives the ground truth back: the outline is untouched.
        let (pre, _) =
            umbra::mask::preprocess(&m.image, umbra::mask::Polarity::White, Path::new("h"), "h").expect("preprocess");
        assert_eq!(pre.pixels, f.gt, "{}", model.name());
    }
}

#[test]
fn missing_part_is_cut_from_the_far_end() {
    let f = Fixture::box_fixture();
    let gt_n = count(&f.gt);
    let d = errors::shadow_direction(f.light);
    for t in [0.5, 1.0] {
        let model = ErrorKind::Missing.models(t, false).remove(0);
        let ErrorModel::Missing { fraction } = model else { unreachable!() };
        let m = f.mask(&model, 5);
        assert!(m.visible.iter().zip(&f.gt).all(|(v, g)| !*v || *g));
        assert_eq!(gt_n - count(&m.visible), (fraction * gt_n as f64).round() as usize);
        let cut: Vec<bool> = m.visible.iter().zip(&f.gt).map(|(v, g)| *g && !*v).collect();
        let nearest_cut = f.points(&cut).iter().map(|p| p.dot(d)).fold(f64::INFINITY, f64::min);
        let farthest_kept = f.points(&m.visible).iter().map(|p| p.dot(d)).fold(f64::NEG_INFINITY, f64::max);
        assert!(nearest_cut >= farthest_kept, "cut {nearest_cut} vs kept {farthest_kept}");
    }
}

#[test]
fn models_are_named_by_their_amounts() {
    let names: Vec<String> = ErrorKind::ALL.iter().flat_map(|k| k.models(0.5, true)).map(|m| m.name()).collect();
    assert_eq!(
        names,
        ["rotated_15deg", "scaled_1.25", "scaled_0.8", "soft_3px", "blobs_20pct", "holes_10pct", "missing_20pct"]
    );
    assert_eq!(ErrorKind::Rotated.models(1.0, true), vec![ErrorModel::Rotated { delta_deg: -30.0 }]);
}

// ---------------------------------------------------------------------------------------------
// Sets: files, determinism, the scene format, cancellation.

use std::collections::BTreeMap;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};

use kornia_apriltag::family::TagFamily;
use umbra::synth::marker::TagPattern;
use umbra::synth::{generate_set, SynthOptions};

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

/// Small frames and few masks keep sets fast.
fn small_options(count: usize) -> SynthOptions {
    SynthOptions { count, seed: 11, width: 400, height: 300, severities: vec![1.0], ..SynthOptions::default() }
}

/// Every file under `dir` (relative path → bytes).
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("read dir") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).expect("prefix").to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&path).expect("read"));
            }
        }
    }
    out
}

fn synth(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["synth".to_string(), out.display().to_string()];
    args.extend(extra.iter().map(|s| s.to_string()));
    // Defaults for the flags `extra` leaves out.
    for (flag, value) in [("--count", "5"), ("--seed", "3"), ("--size", "400x300"), ("--severity", "1")] {
        if !extra.contains(&flag) {
            args.extend([flag.to_string(), value.to_string()]);
        }
    }
    Command::new(BIN).args(&args).output().expect("run umbra")
}

fn gray_mask(path: &Path) -> (u32, u32, Vec<bool>) {
    let img = image::open(path).expect("mask").into_luma8();
    let (w, h) = img.dimensions();
    (w, h, img.pixels().map(|p| p.0[0] >= 128).collect())
}

#[test]
fn synth_is_deterministic_and_every_scene_loads_with_its_exact_mask() {
    let (a, b) = (tempfile::tempdir().expect("dir"), tempfile::tempdir().expect("dir"));
    for dir in [&a, &b] {
        let out = synth(dir.path(), &[]);
        assert!(out.status.success(), "umbra synth failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let (ta, tb) = (tree(a.path()), tree(b.path()));
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
    for (name, bytes) in &ta {
        assert!(bytes == &tb[name], "{name} differs between two runs with the same seed");
    }
    assert!(!ta.keys().any(|k| k.contains(".partial") || k.contains(".tmp")), "temporary files left");

    let set: serde_json::Value = serde_json::from_slice(&ta["set.json"]).expect("set.json");
    assert_eq!(set["complete"], true);
    assert_eq!(set["seed"], 3);
    let scenes = set["scenes"].as_array().expect("scenes");
    assert_eq!(scenes.len(), 5);
    let kinds: Vec<&str> = scenes.iter().map(|s| s["object"]["kind"].as_str().unwrap_or("")).collect();
    assert_eq!(kinds, ["cube", "box", "cylinder", "sphere", "gltf"]);
    for (i, record) in scenes.iter().enumerate() {
        let scene =
            umbra::pipeline::load_scene(&a.path().join(format!("scene_{i:03}/scene.toml"))).expect("the scene loads");
        let truth = scene.truth.expect("truth");
        assert_eq!(scene.marker.family.as_deref(), Some("tag36h11"));
        assert_eq!(scene.marker.id.map(u64::from), record["marker"]["id"].as_u64());
        let (deg_az, deg_el) = umbra::base::azimuth_elevation_deg(truth.light);
        assert!((15.0..=80.0).contains(&deg_el), "elevation {deg_el}");
        assert!((deg_az - record["light_azimuth_deg"].as_f64().unwrap_or(-1.0)).abs() < 1e-9);
        // [inputs] mask is the ground truth, listed as gt, and is exactly the visible shadow.
        let (name, path) = scene.mask_path(Some("gt")).expect("gt");
        assert_eq!((name.as_str(), Some(&path)), ("gt", scene.inputs.mask.as_ref()));
        let (w, h, gt) = gray_mask(&path);
        assert_eq!((w, h), (400, 300));
        let exact =
            CpuScorer::new(&scene.camera, &scene.mesh, &vec![false; (w * h) as usize]).visible_shadow(truth.light);
        assert_eq!(gt, exact, "scene {i}: the gt mask is the truth's visible shadow");
        // Every listed mask exists, has the mask's size, and is named as set.json says.
        let names: Vec<&str> =
            record["masks"].as_array().expect("masks").iter().filter_map(|m| m["name"].as_str()).collect();
        assert_eq!(names.len(), scene.inputs.masks.len());
        for (name, path) in &scene.inputs.masks {
            assert!(names.contains(&name.as_str()), "{name} not in set.json");
            let (mw, mh, _) = gray_mask(path);
            assert_eq!((mw, mh), (400, 300), "{name}");
        }
        for frame in [scene.inputs.frame.as_ref(), scene.inputs.frame_with_object.as_ref()] {
            let img = image::open(frame.expect("frame")).expect("frame loads");
            assert_eq!((img.width(), img.height()), (400, 300));
        }
    }
    assert!(names_of(&a.path().join("scene_000/scene.toml")).contains(&"rotated_30deg".to_string()));
}

fn names_of(scene: &Path) -> Vec<String> {
    umbra::pipeline::load_scene(scene).expect("scene").inputs.masks.iter().map(|(n, _)| n.clone()).collect()
}

#[test]
fn crop256_writes_square_256_masks_of_the_same_scenes() {
    let (full, crop) = (tempfile::tempdir().expect("dir"), tempfile::tempdir().expect("dir"));
    let never = AtomicBool::new(false);
    let options = SynthOptions { models: vec![ErrorKind::Rotated], ..small_options(3) };
    generate_set(full.path(), &options, false, &never, &mut |_| {}).expect("full set");
    let cropped = SynthOptions { crop256: true, ..options.clone() };
    generate_set(crop.path(), &cropped, false, &never, &mut |_| {}).expect("crop set");
    for i in 0..3 {
        let a = umbra::pipeline::load_scene(&full.path().join(format!("scene_{i:03}/scene.toml"))).expect("full");
        let b = umbra::pipeline::load_scene(&crop.path().join(format!("scene_{i:03}/scene.toml"))).expect("crop");
        assert_eq!(a.camera, b.camera, "the same camera with and without --crop256");
        assert_eq!(a.truth, b.truth);
        assert_eq!(a.inputs.mask_region, None);
        let [x, y, w, h] = b.inputs.mask_region.expect("mask_region");
        assert_eq!(w, h, "square");
        assert!(w >= 256.0 && x >= 0.0 && y >= 0.0 && x + w <= 400.0 && y + h <= 300.0, "{:?}", [x, y, w, h]);
        let camera = b.camera.cropped([x, y, w, h], (256, 256));
        let light = b.truth.expect("truth").light;
        let exact = CpuScorer::new(&camera, &b.mesh, &vec![false; 256 * 256]).visible_shadow(light);
        for (name, path) in &b.inputs.masks {
            let (mw, mh, m) = gray_mask(path);
            assert_eq!((mw, mh), (256, 256), "{name}");
            if name == "gt" {
                assert_eq!(m, exact, "scene {i}: the crop's gt is the visible shadow in the crop");
            }
        }
        // The whole visible shadow of the full frame lies inside the region.
        let (fw, _, fg) = gray_mask(a.inputs.mask.as_ref().unwrap());
        for (k, _) in fg.iter().enumerate().filter(|(_, g)| **g) {
            let (px, py) = ((k as u32 % fw) as f64 + 0.5, (k as u32 / fw) as f64 + 0.5);
            assert!(px > x && px < x + w && py > y && py < y + h, "shadow pixel ({px}, {py}) outside the crop");
        }
    }
}

#[test]
fn the_drawn_tag_has_the_family_code_in_the_decoders_bit_order() {
    let family = TagFamily::tag36_h11().expect("family");
    for id in [0u32, 1, 17, 586] {
        let tag = TagPattern::tag36h11(id).expect("tag");
        // The black border.
        for k in 0..8 {
            for (c, r) in [(k, 0), (k, 7), (0, k), (7, k)] {
                assert!(!tag.is_white(c, r), "border cell ({c}, {r}) is white");
            }
        }
        // Read back as kornia-apriltag's decoder reads: bit i at (bit_x[i], bit_y[i]), most
        // significant first, white = 1.
        let code = (0..family.nbits).fold(0usize, |code, i| {
            (code << 1) | tag.is_white(family.bit_x[i] as usize, family.bit_y[i] as usize) as usize
        });
        assert_eq!(code, family.code_data[id as usize]);
        let decoded = family.quick_decode.decode(code, &family.code_data).expect("decodes");
        assert_eq!((decoded.id as u32, decoded.hamming), (id, 0));
    }
    assert_eq!(family.code_data.len(), umbra::synth::marker::TAG36H11_IDS as usize);
    assert!(TagPattern::tag36h11(umbra::synth::marker::TAG36H11_IDS).is_err());
}

#[test]
fn the_tag_in_a_rendered_frame_reads_back_as_its_id() {
    let dir = tempfile::tempdir().expect("dir");
    let never = AtomicBool::new(false);
    let options = SynthOptions { models: vec![], ..small_options(4) };
    generate_set(dir.path(), &options, false, &never, &mut |_| {}).expect("set");
    let family = TagFamily::tag36_h11().expect("family");
    for i in 0..4 {
        let scene = umbra::pipeline::load_scene(&dir.path().join(format!("scene_{i:03}/scene.toml"))).expect("scene");
        let frame = image::open(scene.inputs.frame.as_ref().expect("frame")).expect("frame").into_luma8();
        let id = scene.marker.id.expect("id");
        let tag = TagPattern::tag36h11(id).expect("tag");
        // Sample every cell's center in the frame (no object there: the object is virtual).
        let code = (0..family.nbits).fold(0usize, |code, b| {
            let (cx, cy) = (family.bit_x[b] as usize, family.bit_y[b] as usize);
            let q = tag.cell_center(scene.marker.size, cx, cy);
            let p = scene.camera.project(q.extend(0.0)).expect("in front");
            let v = frame.get_pixel(p.x as u32, p.y as u32).0[0];
            (code << 1) | (v > 128) as usize
        });
        let decoded = family.quick_decode.decode(code, &family.code_data).expect("decodes");
        assert_eq!(decoded.id as u32, id, "scene {i}");
        assert_eq!(decoded.hamming, 0, "scene {i}: every bit reads back");
    }
}

#[test]
fn cancelling_leaves_only_complete_scenes() {
    let dir = tempfile::tempdir().expect("dir");
    let cancel = AtomicBool::new(false);
    let options = SynthOptions { models: vec![ErrorKind::Missing], ..small_options(3) };
    let mut seen = 0;
    let result = generate_set(dir.path(), &options, false, &cancel, &mut |_| {
        seen += 1;
        cancel.store(true, Ordering::Relaxed); // Ctrl-C during the first scene
    });
    assert!(matches!(result, Err(umbra::Error::Cancelled)), "{result:?}");
    assert_eq!(seen, 1);
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("e").file_name().to_string_lossy().into_owned())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(names, ["scene_000", "set.json"]);
    umbra::pipeline::load_scene(&dir.path().join("scene_000/scene.toml")).expect("the finished scene is complete");
    let set: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("set.json")).expect("set")).expect("json");
    assert_eq!(set["complete"], false);
    assert_eq!(set["scenes"].as_array().map(Vec::len), Some(1));
}

#[test]
fn a_folder_with_files_is_refused_unless_overwrite() {
    let dir = tempfile::tempdir().expect("dir");
    std::fs::write(dir.path().join("notes.txt"), "mine").expect("write");
    let out = synth(dir.path(), &["--count", "1"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--overwrite"));
    let out = synth(dir.path(), &["--count", "1", "--overwrite", "--models", "none"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.path().join("scene_000/scene.toml").is_file());
    assert_eq!(std::fs::read_to_string(dir.path().join("notes.txt")).expect("kept"), "mine");
    // Bad flags name themselves.
    for (flag, value) in [("--size", "640"), ("--severity", "2"), ("--models", "wobbly"), ("--objects", "teapot")] {
        let out = synth(dir.path(), &["--overwrite", flag, value]);
        assert_eq!(out.status.code(), Some(2));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(flag),
            "{flag}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn the_l_block_is_closed_outward_and_not_convex() {
    let mesh = l_block_mesh();
    assert!(!mesh.is_convex());
    let mut edges = std::collections::HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    assert!(edges.iter().all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)), "closed, consistently wound");
    let volume: f64 = (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.triangle(t);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    // Slab 1.0 × 0.6 × 0.4 plus column 0.4 × 0.6 × 0.6.
    assert!((volume - (0.24 + 0.144)).abs() < 1e-12, "volume {volume}");
}

#[test]
fn the_demo_frames_are_unchanged_by_the_faster_renderer() {
    let dir = tempfile::tempdir().expect("dir");
    let out = Command::new(BIN).args(["make-demo", &dir.path().display().to_string()]).output().expect("run");
    assert!(out.status.success());
    for file in ["frame.png", "frame_with_object.png"] {
        let fresh = image::open(dir.path().join(file)).expect("fresh").into_rgb8();
        let shipped = image::open(asset(&format!("assets/demo/{file}"))).expect("shipped").into_rgb8();
        assert!(fresh == shipped, "{file} differs from assets/demo");
    }
}

/// Pixels within `r` (Chebyshev) of a set pixel of `mask`.
fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let mut out = vec![false; mask.len()];
    for y in 0..h {
        for x in 0..w {
            if mask[y * w + x] {
                for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                    for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                        out[yy * w + xx] = true;
                    }
                }
            }
        }
    }
    out
}

/// The frames show what the masks say: with the object, the ground is darker exactly where the
/// ground-truth mask has shadow (the renderer casts rays toward the light, independently of the
/// scorer) and unchanged elsewhere away from the object.
#[test]
fn the_frame_with_the_object_is_shadowed_where_the_gt_mask_says() {
    let dir = tempfile::tempdir().expect("dir");
    let never = AtomicBool::new(false);
    let options = SynthOptions { models: vec![], ..small_options(5) };
    generate_set(dir.path(), &options, false, &never, &mut |_| {}).expect("set");
    for i in 0..5 {
        let scene = umbra::pipeline::load_scene(&dir.path().join(format!("scene_{i:03}/scene.toml"))).expect("scene");
        let plain = image::open(scene.inputs.frame.as_ref().expect("frame")).expect("frame").into_rgb8();
        let with = image::open(scene.inputs.frame_with_object.as_ref().expect("frame")).expect("frame").into_rgb8();
        let (w, h) = (plain.width() as usize, plain.height() as usize);
        let (_, _, gt) = gray_mask(scene.inputs.mask.as_ref().unwrap());
        let object = errors::object_image(&scene.camera, &scene.mesh);
        let not_gt: Vec<bool> = gt.iter().map(|g| !g).collect();
        let near_edge = dilate(&not_gt, w, h, 1);
        let near_shadow = dilate(&gt, w, h, 1);
        let near_object = dilate(&object, w, h, 1);
        let (mut inside, mut outside) = (0, 0);
        for k in 0..w * h {
            let (x, y) = ((k % w) as u32, (k / w) as u32);
            let (a, b) = (plain.get_pixel(x, y).0, with.get_pixel(x, y).0);
            if gt[k] && !near_edge[k] {
                inside += 1;
                // The frames are sRGB-encoded: shadow darkens the light, so compare decoded values.
                let light =
                    |v: u8| f64::from(umbra::base::images::Transfer::Srgb.to_linear(f32::from(v) / 255.0)) * 255.0;
                for c in 0..3 {
                    assert!(
                        light(b[c]) <= light(a[c]) * 0.62 + 2.0,
                        "scene {i}: ({x}, {y}) in the mask is not in shadow: {a:?} vs {b:?}"
                    );
                }
            } else if !near_shadow[k] && !near_object[k] {
                outside += 1;
                assert_eq!(a, b, "scene {i}: ({x}, {y}) outside shadow and object changed");
            }
        }
        assert!(inside > 100 && outside > 10_000, "scene {i}: {inside} / {outside} pixels checked");
    }
}

//! umbra's method against the thesis's on exact masks (recovery-style scenes at 640 × 480),
//! its uncertainty region, the ensemble of masks and the joint estimate from several views.
//!
//! `UMBRA_SCENES=N cargo test --release --test method -- --nocapture` prints the comparison on N
//! scenes (docs/methods.md, "umbra's method").

mod common;
use common::*;
use glam::DVec3;
use std::sync::atomic::AtomicBool;
use std::time::Instant;
use umbra::base::angle_between;
use umbra::scene::camera::Camera;
use umbra::scene::mesh::Mesh;
use umbra::search::{
    candidates::shadow_points, estimate_thesis, estimate_umbra, Combine, SearchParams, UmbraOptions, UmbraView,
};
use umbra::shadow::{CpuScorer, SoftScorer, DEFAULT_SUBROWS};

/// One exact-mask scene: camera, truth, mask.
struct Case {
    camera: Camera,
    mesh: Mesh,
    truth: DVec3,
    mask: Vec<bool>,
}

/// Recovery-style scenes (tests/recovery.rs) at `w × h`: shadow inside the frame and mostly
/// visible.
fn cases(seed: u64, count: usize, w: u32, h: u32, mesh: &Mesh) -> Vec<Case> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    while out.len() < count {
        let camera_azimuth = rng.range(0.0, 360.0);
        let camera = orbit_camera(rng.range(7.0, 11.0), rng.range(30.0, 65.0), camera_azimuth, 30.0, w, h);
        let truth = light(camera_azimuth + rng.range(60.0, 300.0), rng.range(25.0, 75.0));
        let empty = CpuScorer::new(&camera, mesh, &vec![false; (w * h) as usize]);
        let mask = empty.visible_shadow(truth);
        let visible = mask.iter().filter(|&&m| m).count();
        let cast_image = empty.cast_shadow(truth);
        let cast = cast_image.iter().filter(|&&m| m).count();
        let on_border = (0..(w * h) as usize).any(|i| {
            let (x, y) = (i as u32 % w, i as u32 / w);
            cast_image[i] && (x == 0 || y == 0 || x == w - 1 || y == h - 1)
        });
        if on_border || visible < 2 * cast / 3 {
            continue;
        }
        out.push(Case { camera, mesh: mesh.clone(), truth, mask });
    }
    out
}

struct Prepared {
    scorer: CpuScorer,
    soft: SoftScorer,
    a: Vec<DVec3>,
    b: Vec<DVec3>,
}

fn prepare(camera: &Camera, mesh: &Mesh, mask: &[bool]) -> Prepared {
    let scorer = CpuScorer::new(camera, mesh, mask);
    let weights: Vec<f32> = mask.iter().map(|&m| m as u8 as f32).collect();
    let soft = SoftScorer::new(&scorer, mesh, &weights, DEFAULT_SUBROWS);
    Prepared { scorer, soft, a: mesh.object_points(), b: shadow_points(camera, mask) }
}

fn view(p: &Prepared) -> UmbraView<'_> {
    UmbraView { scorer: &p.scorer, soft: &p.soft, a: &p.a, b: &p.b }
}

fn stats(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (s.iter().sum::<f64>() / s.len() as f64, s[s.len() / 2], s[s.len() - 1])
}

/// Runs both methods on `cases`; returns (thesis errors, umbra errors, thesis s, umbra s,
/// region contains truth count).
fn compare(cases: &[Case], verbose: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, usize) {
    let cancel = AtomicBool::new(false);
    let (mut te, mut ue, mut tt, mut ut, mut inside) = (vec![], vec![], vec![], vec![], 0);
    for (k, c) in cases.iter().enumerate() {
        let p = prepare(&c.camera, &c.mesh, &c.mask);
        let t0 = Instant::now();
        let thesis = estimate_thesis(&p.scorer, &p.a, &p.b, &SearchParams::default(), &cancel, &mut |_| {}).unwrap();
        tt.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let umbra = estimate_umbra(&[view(&p)], &UmbraOptions::default(), &cancel, &mut |_| {}).unwrap();
        ut.push(t0.elapsed().as_secs_f64());
        let e_t = angle_between(thesis.result.light, c.truth).to_degrees();
        let e_u = angle_between(umbra.result.light, c.truth).to_degrees();
        let region = umbra.uncertainty.as_ref().unwrap();
        let contains = region.contains(umbra.result.light, c.truth);
        inside += contains as usize;
        if verbose {
            println!(
                "scene {k}: thesis {e_t:.4}° umbra {e_u:.4}° (initial {:.4}°), radius {:.4}° contains {contains}, \
                 score {:.5} truth score {:.5}, {} evals",
                angle_between(umbra.initial.light, c.truth).to_degrees(),
                region.radius_deg,
                region.score,
                p.soft.score(c.truth).iou(),
                umbra.evaluations
            );
        }
        te.push(e_t);
        ue.push(e_u);
    }
    (te, ue, tt, ut, inside)
}

fn report(label: &str, cases: &[Case]) -> (f64, f64, usize) {
    let verbose = std::env::var("UMBRA_VERBOSE").is_ok();
    let (te, ue, tt, ut, inside) = compare(cases, verbose);
    let (tm, tmed, tmax) = stats(&te);
    let (um, umed, umax) = stats(&ue);
    let (_, ttm, _) = stats(&tt);
    let (_, utm, _) = stats(&ut);
    println!(
        "{label}: {} scenes; thesis mean {tm:.4}° median {tmed:.4}° max {tmax:.4}°, median {ttm:.3} s; \
         umbra mean {um:.4}° median {umed:.4}° max {umax:.4}°, median {utm:.3} s; region holds truth {inside}/{}",
        cases.len(),
        cases.len()
    );
    (tm, um, inside)
}

fn scene_count(default: usize) -> usize {
    std::env::var("UMBRA_SCENES").ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

#[test]
fn umbra_is_the_default_method() {
    assert_eq!(umbra::search::Method::default(), umbra::search::Method::Umbra);
    assert_eq!(umbra::search::Method::parse("thesis"), Some(umbra::search::Method::Thesis));
}

#[test]
fn umbra_beats_the_thesis_on_exact_cube_masks_at_640x480() {
    let cases = cases(2024, scene_count(6), 640, 480, &box_mesh(DVec3::ONE));
    let (thesis, umbra, inside) = report("cube 640×480", &cases);
    assert!(umbra <= 0.05, "umbra mean error {umbra}°");
    assert!(umbra <= thesis / 3.0, "umbra mean {umbra}° against thesis {thesis}°");
    assert_eq!(inside, cases.len(), "the region holds the truth on exact masks");
}

#[test]
fn umbra_beats_the_thesis_on_a_non_convex_object() {
    let cases = cases(7, scene_count(4), 640, 480, &l_prism());
    let (thesis, umbra, inside) = report("L prism 640×480", &cases);
    assert!(umbra <= 0.05, "umbra mean error {umbra}°");
    assert!(umbra <= thesis / 3.0, "umbra mean {umbra}° against thesis {thesis}°");
    assert_eq!(inside, cases.len());
}

#[test]
fn an_ensemble_of_masks_is_robust_to_one_bad_mask() {
    let case = &cases(11, 1, 640, 480, &box_mesh(DVec3::ONE))[0];
    let empty = CpuScorer::new(&case.camera, &case.mesh, &vec![false; 640 * 480]);
    // A bad mask: the shadow of a light 15° of azimuth away.
    let (az, el) = umbra::base::azimuth_elevation_deg(case.truth);
    let bad_mask = empty.visible_shadow(light(az + 15.0, el));
    // A second good mask: the exact one less its pixels on one row out of ten (estimator noise).
    let mut thinned = case.mask.clone();
    for (i, m) in thinned.iter_mut().enumerate() {
        if (i / 640) % 10 == 3 {
            *m = false;
        }
    }
    let masks = [&case.mask, &bad_mask, &thinned];
    let prepared: Vec<Prepared> = masks.iter().map(|m| prepare(&case.camera, &case.mesh, m)).collect();
    let views: Vec<UmbraView> = prepared.iter().map(view).collect();
    let cancel = AtomicBool::new(false);
    let options = UmbraOptions { combine: Combine::Median, ..Default::default() };
    let joint = estimate_umbra(&views, &options, &cancel, &mut |_| {}).unwrap();
    let err = angle_between(joint.result.light, case.truth).to_degrees();
    let bad = estimate_umbra(&views[1..2], &UmbraOptions::default(), &cancel, &mut |_| {}).unwrap();
    let bad_err = angle_between(bad.result.light, case.truth).to_degrees();
    // The mean, for contrast, is pulled toward the bad mask.
    let mean = estimate_umbra(&views, &UmbraOptions::default(), &cancel, &mut |_| {}).unwrap();
    let mean_err = angle_between(mean.result.light, case.truth).to_degrees();
    println!("ensemble median {err:.4}°, mean {mean_err:.4}°, bad mask alone {bad_err:.3}°");
    assert!(bad_err > 5.0, "the bad mask alone is far off ({bad_err}°)");
    assert!(err < 0.05, "the median ensemble ignores the bad mask ({err}°)");
}

#[test]
fn several_views_give_one_joint_estimate() {
    let mesh = box_mesh(DVec3::ONE);
    let truth = light(200.0, 40.0);
    let cameras = [orbit_camera(8.0, 45.0, 20.0, 30.0, 640, 480), orbit_camera(9.0, 35.0, 300.0, 30.0, 640, 480)];
    let mut prepared = Vec::new();
    let cancel = AtomicBool::new(false);
    for camera in &cameras {
        let empty = CpuScorer::new(camera, &mesh, &vec![false; 640 * 480]);
        let mask = empty.visible_shadow(truth);
        assert!(mask.iter().any(|&m| m));
        prepared.push(prepare(camera, &mesh, &mask));
    }
    let views: Vec<UmbraView> = prepared.iter().map(view).collect();
    let joint = estimate_umbra(&views, &UmbraOptions::default(), &cancel, &mut |_| {}).unwrap();
    let err = angle_between(joint.result.light, truth).to_degrees();
    let region = joint.uncertainty.as_ref().unwrap();
    let single = estimate_umbra(&views[..1], &UmbraOptions::default(), &cancel, &mut |_| {}).unwrap();
    let single_region = single.uncertainty.as_ref().unwrap();
    println!(
        "joint {err:.4}° radius {:.4}°; first view alone {:.4}° radius {:.4}°",
        region.radius_deg,
        angle_between(single.result.light, truth).to_degrees(),
        single_region.radius_deg
    );
    assert!(err < 0.05, "joint error {err}°");
    assert!(region.contains(joint.result.light, truth));
}

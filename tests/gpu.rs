//! The GPU scorer against the CPU reference, on the software Vulkan adapter in CI (lavapipe):
//! counts agree except for pixel centers within a hair of a shadow edge, and a search returns
//! the same direction with either scorer.

mod common;
use common::*;
use glam::DVec3;
use std::sync::atomic::AtomicBool;
use umbra::base::angle_between;
use umbra::scene::mesh::Mesh;
use umbra::search::{candidates::shadow_points, estimate_thesis, SearchParams};
use umbra::shadow::{Counts, CpuScorer, GpuScorer, Scorer};

/// The GPU scorer on any adapter (software included), or None where the machine has none: the
/// test is then skipped with a note, except under `CI=true`, where a missing adapter fails.
fn gpu(camera: &umbra::scene::camera::Camera, mesh: &Mesh, mask: &[bool]) -> Option<GpuScorer> {
    match GpuScorer::new(camera, mesh, mask, false) {
        Ok(g) => Some(g),
        Err(e) if std::env::var("CI").as_deref() != Ok("true") => {
            eprintln!(
                "skipped: no wgpu adapter on this machine ({e}); `apt-get install -y mesa-vulkan-drivers` \
                 brings lavapipe, a software one"
            );
            None
        }
        Err(e) => panic!("CI=true and no wgpu adapter (install mesa-vulkan-drivers for lavapipe): {e}"),
    }
}

/// Pixels that differ between two counts of the same direction (a bound on the pixels whose
/// classification changed).
fn pixel_difference(a: &Counts, b: &Counts) -> u32 {
    a.tp.abs_diff(b.tp) + a.fp.abs_diff(b.fp)
}

fn random_mask(rng: &mut Rng, w: u32, h: u32) -> Vec<bool> {
    let disks: Vec<(f64, f64, f64)> =
        (0..6).map(|_| (rng.range(0.0, w as f64), rng.range(0.0, h as f64), rng.range(10.0, 70.0))).collect();
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            disks.iter().any(|&(cx, cy, r)| (x - cx).powi(2) + (y - cy).powi(2) < r * r)
        })
        .collect()
}

/// Compares the scorers over random scenes; returns (directions, total differing pixels,
/// worst direction's difference).
fn agreement(mesh: &Mesh, light_of: impl Fn(&mut Rng) -> DVec3, seed: u64, scenes: usize) -> Option<(usize, u64, u32)> {
    let mut rng = Rng::new(seed);
    let (mut dirs_total, mut diff_total, mut worst) = (0usize, 0u64, 0u32);
    for _ in 0..scenes {
        let (w, h) = (200, 150);
        let camera = orbit_camera(rng.range(3.0, 8.0), rng.range(25.0, 75.0), rng.range(0.0, 360.0), 50.0, w, h);
        let mask = random_mask(&mut rng, w, h);
        let cpu = CpuScorer::new(&camera, mesh, &mask);
        let gpu = gpu(&camera, mesh, &mask)?;
        let dirs: Vec<DVec3> = (0..400).map(|_| light_of(&mut rng)).collect();
        let a = cpu.score_batch(&dirs).expect("CPU scoring");
        let b = gpu.try_score_batch(&dirs).expect("GPU scoring");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.tp + x.fn_, y.tp + y.fn_, "|M| is the same");
            let d = pixel_difference(x, y);
            diff_total += d as u64;
            worst = worst.max(d);
        }
        dirs_total += dirs.len();
    }
    Some((dirs_total, diff_total, worst))
}

/// Checks an agreement run (None: skipped, no adapter).
fn check(name: &str, run: Option<(usize, u64, u32)>) {
    let Some((dirs, total, worst)) = run else { return };
    println!("{name}: {dirs} directions, {total} pixels differ in all, worst direction {worst}");
    // Edge ties: a pixel center within ~1e-4 px of an edge may flip in f32. Over hundreds of
    // directions a handful of pixels, never a systematic difference.
    assert!(worst <= 3, "{name}: a direction differs by {worst} pixels");
    assert!((total as f64) / (dirs as f64) < 0.05, "{name}: {total} pixels over {dirs} directions");
}

#[test]
fn cube_counts_agree() {
    check("cube", agreement(&box_mesh(DVec3::ONE), |r| light(r.range(0.0, 360.0), r.range(5.0, 88.0)), 21, 4));
}

#[test]
fn non_convex_counts_agree() {
    check("non-convex", agreement(&l_prism(), |r| light(r.range(0.0, 360.0), r.range(5.0, 88.0)), 22, 4));
}

#[test]
fn grazing_and_zenith_lights_agree() {
    check("grazing", agreement(&box_mesh(DVec3::ONE), |r| light(r.range(0.0, 360.0), r.range(0.05, 2.0)), 23, 3));
    check("zenith", agreement(&box_mesh(DVec3::ONE), |r| light(r.range(0.0, 360.0), r.range(89.5, 90.0)), 24, 2));
    check("non-convex grazing", agreement(&l_prism(), |r| light(r.range(0.0, 360.0), r.range(0.05, 2.0)), 25, 2));
}

#[test]
fn lights_below_the_plane_and_off_image_shadows_agree() {
    // Far cameras and long shadows run off the image; lights below the plane cast nothing.
    check(
        "below",
        agreement(
            &box_mesh(DVec3::ONE),
            |r| DVec3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.0, 0.0)),
            26,
            2,
        ),
    );
}

#[test]
fn a_search_returns_the_same_direction_with_either_scorer() {
    let mut rng = Rng::new(27);
    let mesh = box_mesh(DVec3::ONE);
    let a = mesh.object_points();
    for _ in 0..2 {
        let camera = orbit_camera(9.0, rng.range(30.0, 60.0), 0.0, 30.0, 256, 256);
        let truth = light(rng.range(90.0, 270.0), rng.range(30.0, 70.0));
        let mask = CpuScorer::new(&camera, &mesh, &vec![false; 256 * 256]).visible_shadow(truth);
        let cpu = CpuScorer::new(&camera, &mesh, &mask);
        let Some(gpu) = gpu(&camera, &mesh, &mask) else { return };
        let b = shadow_points(&camera, &mask);
        let params = SearchParams { m: 33, n: 129, ..SearchParams::default() };
        let never = AtomicBool::new(false);
        let x = estimate_thesis(&cpu, &a, &b, &params, &never, &mut |_| {}).unwrap();
        let y = estimate_thesis(&gpu, &a, &b, &params, &never, &mut |_| {}).unwrap();
        let angle = angle_between(x.result.light, y.result.light).to_degrees();
        assert!(angle < 0.01, "CPU and GPU searches differ by {angle}°");
        assert_eq!(x.evaluations, y.evaluations);
    }
}

//! The CPU scorer's counts equal a brute-force per-pixel rasterizer for random lights, convex
//! and non-convex meshes, grazing lights and lights near the zenith.

mod common;
use common::*;
use glam::DVec3;
use umbra::shadow::{Counts, CpuScorer, Scorer};

/// Counts of `shadow` against `mask`.
fn counts(shadow: &[bool], mask: &[bool]) -> Counts {
    let mut c = Counts::default();
    for (&s, &m) in shadow.iter().zip(mask) {
        match (s, m) {
            (true, true) => c.tp += 1,
            (true, false) => c.fp += 1,
            (false, true) => c.fn_ += 1,
            _ => {}
        }
    }
    c
}

/// A mask to score against: a blob of random disks, so TP, FP and FN are all nonzero.
fn random_mask(rng: &mut Rng, w: u32, h: u32) -> Vec<bool> {
    let disks: Vec<(f64, f64, f64)> =
        (0..6).map(|_| (rng.range(0.0, w as f64), rng.range(0.0, h as f64), rng.range(10.0, 60.0))).collect();
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            disks.iter().any(|&(cx, cy, r)| (x - cx).powi(2) + (y - cy).powi(2) < r * r)
        })
        .collect()
}

/// Differences between scorer and brute force, in pixels, over many random cases.
fn compare(mesh: &umbra::scene::mesh::Mesh, lights: impl Fn(&mut Rng) -> DVec3, seed: u64, cases: usize) {
    let mut rng = Rng::new(seed);
    for case in 0..cases {
        let (w, h) = (160, 120);
        let camera = orbit_camera(rng.range(3.0, 6.0), rng.range(25.0, 75.0), rng.range(0.0, 360.0), 50.0, w, h);
        let mask = random_mask(&mut rng, w, h);
        let scorer = CpuScorer::new(&camera, mesh, &mask);
        let dirs: Vec<DVec3> = (0..8).map(|_| lights(&mut rng)).collect();
        let batch = scorer.score_batch(&dirs).expect("CPU scoring");
        for (v, got) in dirs.iter().zip(&batch) {
            let brute = brute_force_visible_shadow(&camera, mesh, *v);
            let want = counts(&brute, &mask);
            assert_eq!(*got, want, "case {case}, light {v:?}");
            assert_eq!(scorer.visible_shadow(*v), brute, "bitmap, case {case}");
        }
    }
}

#[test]
fn cube_counts_equal_brute_force() {
    compare(&box_mesh(DVec3::ONE), |r| light(r.range(0.0, 360.0), r.range(10.0, 85.0)), 1, 12);
}

#[test]
fn flat_box_counts_equal_brute_force() {
    compare(&box_mesh(DVec3::new(1.4, 0.5, 0.3)), |r| light(r.range(0.0, 360.0), r.range(10.0, 85.0)), 2, 8);
}

#[test]
fn non_convex_counts_equal_brute_force() {
    let mesh = l_prism();
    assert!(!mesh.is_convex());
    compare(&mesh, |r| light(r.range(0.0, 360.0), r.range(10.0, 85.0)), 3, 12);
}

#[test]
fn grazing_lights_equal_brute_force() {
    // The shadow runs far past the image and toward the horizon.
    compare(&box_mesh(DVec3::ONE), |r| light(r.range(0.0, 360.0), r.range(0.05, 3.0)), 4, 8);
    compare(&l_prism(), |r| light(r.range(0.0, 360.0), r.range(0.05, 3.0)), 5, 6);
}

#[test]
fn lights_near_the_zenith_equal_brute_force() {
    compare(&box_mesh(DVec3::ONE), |r| light(r.range(0.0, 360.0), r.range(89.0, 90.0)), 6, 6);
    compare(&l_prism(), |_| DVec3::Z, 7, 2);
}

#[test]
fn light_below_the_plane_casts_nothing() {
    let camera = orbit_camera(4.0, 45.0, 30.0, 50.0, 64, 48);
    let mask = vec![true; 64 * 48];
    let scorer = CpuScorer::new(&camera, &box_mesh(DVec3::ONE), &mask);
    for v in [DVec3::new(0.3, 0.2, -0.5), DVec3::new(1.0, 0.0, 0.0), DVec3::splat(f64::NAN)] {
        let c = scorer.score(v);
        assert_eq!((c.tp, c.fp), (0, 0));
        assert_eq!(c.fn_, scorer.mask_pixels());
    }
}

#[test]
fn the_object_hides_its_own_shadow() {
    // Camera on the +x side, 30° up; light from +x at 40°: the cube's shadow runs 1/tan 40° =
    // 1.19 units toward −x, all of it inside the 1/tan 30° = 1.73 units of ground the cube
    // hides from the camera. From −x the shadow runs toward the camera and is all visible.
    let camera = orbit_camera(4.0, 30.0, 0.0, 50.0, 160, 120);
    let mesh = box_mesh(DVec3::ONE);
    let scorer = CpuScorer::new(&camera, &mesh, &vec![false; 160 * 120]);
    let hidden = scorer.visible_shadow(light(0.0, 40.0));
    let seen = scorer.visible_shadow(light(180.0, 40.0));
    assert_eq!(hidden.iter().filter(|&&b| b).count(), 0);
    assert!(seen.iter().filter(|&&b| b).count() > 100);
    assert!(seen.iter().zip(scorer.object_image()).all(|(&s, &o)| !(s && o)));
}

#[test]
fn many_vertex_convex_meshes_equal_brute_force() {
    // Spheres and cylinders take the outline path instead of a hull of every vertex.
    let sphere = umbra::scene::object::sphere_mesh(0.5);
    assert!(sphere.vertices.len() > 32 && sphere.is_convex());
    compare(&sphere, |r| light(r.range(0.0, 360.0), r.range(10.0, 85.0)), 8, 4);
    compare(&sphere, |r| light(r.range(0.0, 360.0), r.range(0.05, 3.0)), 9, 3);
    let cylinder = umbra::scene::object::cylinder_mesh(0.4, 0.9);
    compare(&cylinder, |r| light(r.range(0.0, 360.0), r.range(10.0, 85.0)), 10, 4);
}

//! Property tests (proptest): cap sampling against its definition, the integral image against
//! brute-force sums, and the CPU scorer against the brute-force rasterizer of tests/common.

mod common;

use common::{box_mesh, brute_force_visible_shadow, l_prism, light, orbit_camera};
use glam::DVec3;
use proptest::prelude::*;
use umbra::base::angle_between;
use umbra::search::cap::{cap_frame, cap_samples, descend, IntegralImage, Sector};
use umbra::shadow::{Counts, CpuScorer, Scorer};

/// A unit vector anywhere on the sphere, the poles and the horizon included.
fn unit() -> impl Strategy<Value = DVec3> {
    prop_oneof![
        (0.0..360.0f64, -90.0..=90.0f64).prop_map(|(a, e)| light(a, e)),
        Just(DVec3::Z),
        Just(-DVec3::Z),
        (0.0..360.0f64, 0.0..1e-6f64).prop_map(|(a, d)| light(a, 90.0 - d)),
        (0.0..360.0f64).prop_map(|a| light(a, 0.0)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Sample (a, b) lies at φ = (a + 1)α/m from the center and θ = 2π(b + 1)/n from the frame's
    /// i toward j; all are unit vectors; the frame is right-handed and orthonormal.
    #[test]
    fn cap_samples_follow_algorithm_1(center in unit(), alpha in 1e-9..=std::f64::consts::PI, m in 1usize..24, n in 1usize..40) {
        let (i, j, k) = cap_frame(center);
        prop_assert!((i.length() - 1.0).abs() < 1e-12 && (j.length() - 1.0).abs() < 1e-12);
        prop_assert!(i.dot(j).abs() < 1e-12 && i.dot(k).abs() < 1e-12 && j.dot(k).abs() < 1e-12);
        prop_assert!((i.cross(j) - k).length() < 1e-12);
        let samples = cap_samples(center, alpha, m, n);
        prop_assert_eq!(samples.len(), m * n);
        for (idx, s) in samples.iter().enumerate() {
            let (a, b) = (idx / n, idx % n);
            prop_assert!(s.is_finite() && (s.length() - 1.0).abs() < 1e-12);
            let phi = alpha * (a + 1) as f64 / m as f64;
            prop_assert!((angle_between(*s, k) - phi).abs() < 1e-9, "φ of sample {}", idx);
            if phi > 1e-6 && phi < std::f64::consts::PI - 1e-6 {
                let theta = std::f64::consts::TAU * (b + 1) as f64 / n as f64;
                let got = s.dot(j).atan2(s.dot(i)).rem_euclid(std::f64::consts::TAU);
                let d = (got - theta.rem_euclid(std::f64::consts::TAU)).abs();
                prop_assert!(d.min(std::f64::consts::TAU - d) < 1e-6, "θ of sample {}: {} vs {}", idx, got, theta);
            }
        }
    }

    /// Every sector sum (and every wrapped sum) equals the brute-force sum of its values.
    #[test]
    fn integral_image_sums_equal_brute_force(
        (m, n, values) in (1usize..20, 1usize..20).prop_flat_map(|(m, n)| (Just(m), Just(n), prop::collection::vec(0.0..1.0f64, m * n))),
        picks in prop::collection::vec((0usize..100, 0usize..100, 0usize..100, 0usize..100), 8),
    ) {
        let table = IntegralImage::new(&values, m, n);
        let brute = |phi: (usize, usize), cols: &[usize]| -> f64 {
            (phi.0..phi.1).map(|a| cols.iter().map(|&b| values[a * n + b]).sum::<f64>()).sum()
        };
        for (p0, p1, t0, t1) in picks {
            let (a0, a1) = { let (x, y) = (p0 % (m + 1), p1 % (m + 1)); (x.min(y), x.max(y)) };
            let (b0, b1) = { let (x, y) = (t0 % (n + 1), t1 % (n + 1)); (x.min(y), x.max(y)) };
            let cols: Vec<usize> = (b0..b1).collect();
            let want = brute((a0, a1), &cols);
            let got = table.sum(Sector { phi: (a0, a1), theta: (b0, b1) });
            prop_assert!((got - want).abs() < 1e-9);
            // A wrapped sector: `len` columns from `start`, past the last column back to 0.
            let (start, len) = (t0 % n, t1 % (n + 1));
            let cols: Vec<usize> = (0..len).map(|c| (start + c) % n).collect();
            prop_assert!((table.sum_wrapping((a0, a1), start, len) - brute((a0, a1), &cols)).abs() < 1e-9);
        }
        // The descent's chosen sectors nest, stay in the grid, and report their mean.
        let chosen = descend(&table, 8);
        prop_assert_eq!(chosen.len(), 8);
        let mut outer = Sector { phi: (0, m), theta: (0, n) };
        for c in chosen {
            let s = c.sector;
            prop_assert!(s.area() > 0);
            prop_assert!(outer.phi.0 <= s.phi.0 && s.phi.1 <= outer.phi.1 && outer.theta.0 <= s.theta.0 && s.theta.1 <= outer.theta.1);
            let cols: Vec<usize> = (s.theta.0..s.theta.1).collect();
            prop_assert!((c.mean_iou - brute(s.phi, &cols) / s.area() as f64).abs() < 1e-9);
            outer = s;
        }
    }
}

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

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The CPU scorer's counts and bitmap equal the brute-force rasterizer's, for convex and
    /// non-convex objects, lights from grazing to the zenith and below the horizon, and masks
    /// of random rectangles.
    #[test]
    fn scorer_equals_brute_force(
        convex in any::<bool>(),
        distance in 3.0..8.0f64, cam_el in 20.0..80.0f64, cam_az in 0.0..360.0f64,
        lights in prop::collection::vec((0.0..360.0f64, prop_oneof![-10.0..0.0f64, 0.3..5.0f64, 5.0..89.9f64, 89.9..90.0f64]), 4),
        rects in prop::collection::vec((0u32..64, 0u32..48, 1u32..40, 1u32..30), 1..4),
    ) {
        let (w, h) = (64, 48);
        let mesh = if convex { box_mesh(DVec3::new(1.0, 0.7, 0.9)) } else { l_prism() };
        let camera = orbit_camera(distance, cam_el, cam_az, 50.0, w, h);
        let mask: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                rects.iter().any(|&(rx, ry, rw, rh)| x >= rx && x < rx + rw && y >= ry && y < ry + rh)
            })
            .collect();
        let scorer = CpuScorer::new(&camera, &mesh, &mask);
        let dirs: Vec<DVec3> = lights.iter().map(|&(a, e)| light(a, e)).collect();
        let batch = scorer.score_batch(&dirs).expect("CPU scoring");
        for (v, got) in dirs.iter().zip(&batch) {
            if v.z <= 0.0 {
                // Below the horizon: no shadow on the plane, so S is empty.
                prop_assert_eq!(got.tp + got.fp, 0);
                prop_assert_eq!(got.fn_ as usize, mask.iter().filter(|&&m| m).count());
                continue;
            }
            let brute = brute_force_visible_shadow(&camera, &mesh, *v);
            prop_assert_eq!(*got, counts(&brute, &mask), "light {}", v);
            prop_assert_eq!(scorer.score(*v), *got);
        }
    }
}

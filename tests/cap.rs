//! Cap sampling, the polar integral image and the sector descent against independent
//! computations.

mod common;
use common::Rng;
use glam::DVec3;
use umbra::base::angle_between;
use umbra::search::cap::*;

fn check_samples(center: DVec3, alpha: f64, m: usize, n: usize) {
    let samples = cap_samples(center, alpha, m, n);
    assert_eq!(samples.len(), m * n);
    let (i, j, k) = cap_frame(center);
    // Right-handed orthonormal frame with k = v.
    assert!((i.dot(j)).abs() < 1e-12 && (i.dot(k)).abs() < 1e-12 && (j.dot(k)).abs() < 1e-12);
    assert!((i.cross(j) - k).length() < 1e-12);
    for a in 0..m {
        for b in 0..n {
            let s = samples[a * n + b];
            assert!((s.length() - 1.0).abs() < 1e-12);
            let phi = alpha * (a + 1) as f64 / m as f64;
            assert!((angle_between(s, center) - phi).abs() < 1e-9, "φ of ({a},{b})");
            // θ measured from i toward j in the plane perpendicular to v.
            let theta = (s.dot(j)).atan2(s.dot(i)).rem_euclid(std::f64::consts::TAU);
            let want = (std::f64::consts::TAU * (b + 1) as f64 / n as f64).rem_euclid(std::f64::consts::TAU);
            let diff = (theta - want).abs();
            assert!(diff < 1e-9 || (diff - std::f64::consts::TAU).abs() < 1e-9, "θ of ({a},{b}): {theta} vs {want}");
        }
    }
}

#[test]
fn cap_samples_are_unit_vectors_at_the_stated_angles() {
    let mut rng = Rng::new(11);
    for _ in 0..20 {
        let v = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.05, 1.0)).normalize();
        check_samples(v, rng.range(0.001, 1.2), 1 + (rng.next_u64() % 9) as usize, 1 + (rng.next_u64() % 17) as usize);
    }
}

#[test]
fn cap_samples_at_the_poles_use_x_as_i() {
    for v in [DVec3::Z, -DVec3::Z] {
        check_samples(v, 0.5, 5, 12);
        let (i, _, _) = cap_frame(v);
        assert_eq!(i, DVec3::X);
    }
    // Last column θ = 2π lies along i.
    let s = cap_samples(DVec3::Z, 0.3, 1, 4);
    assert!((s[3] - DVec3::new(0.3f64.sin(), 0.0, 0.3f64.cos())).length() < 1e-12);
}

fn brute_sum(values: &[f64], n: usize, phi: (usize, usize), theta_start: usize, len: usize) -> f64 {
    let mut total = 0.0;
    for a in phi.0..phi.1 {
        for k in 0..len {
            total += values[a * n + (theta_start + k) % n];
        }
    }
    total
}

#[test]
fn integral_image_sums_equal_brute_force_also_across_two_pi() {
    let mut rng = Rng::new(12);
    for _ in 0..50 {
        let m = 1 + (rng.next_u64() % 20) as usize;
        let n = 1 + (rng.next_u64() % 40) as usize;
        let values: Vec<f64> = (0..m * n).map(|_| rng.range(0.0, 1.0)).collect();
        let table = IntegralImage::new(&values, m, n);
        for _ in 0..30 {
            let a0 = (rng.next_u64() % m as u64) as usize;
            let a1 = a0 + 1 + (rng.next_u64() % (m - a0) as u64) as usize;
            let start = (rng.next_u64() % n as u64) as usize;
            let len = 1 + (rng.next_u64() % n as u64) as usize;
            let want = brute_sum(&values, n, (a0, a1), start, len);
            let got = table.sum_wrapping((a0, a1), start, len);
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
            if start + len <= n {
                let s = Sector { phi: (a0, a1), theta: (start, start + len) };
                assert!((table.sum(s) - want).abs() < 1e-9);
            }
        }
        // A sector that crosses θ = 2π explicitly: last column plus first column.
        if n >= 2 {
            let want = brute_sum(&values, n, (0, m), n - 1, 2);
            assert!((table.sum_wrapping((0, m), n - 1, 2) - want).abs() < 1e-9);
        }
    }
}

#[test]
fn descent_follows_the_densest_quadrant() {
    // A grid with one bright blob: the descent must close in on it level by level.
    let (m, n) = (33, 65);
    let target = (27usize, 10usize);
    let values: Vec<f64> = (0..m * n)
        .map(|i| {
            let (a, b) = (i / n, i % n);
            let d2 = (a as f64 - target.0 as f64).powi(2) + (b as f64 - target.1 as f64).powi(2);
            (-d2 / 20.0).exp()
        })
        .collect();
    let table = IntegralImage::new(&values, m, n);
    let chosen = descend(&table, 4);
    assert_eq!(chosen.len(), 4);
    let mut previous = Sector { phi: (0, m), theta: (0, n) };
    for c in &chosen {
        let s = c.sector;
        // Nested, about a quarter of the parent, and holding the target.
        assert!(s.phi.0 >= previous.phi.0 && s.phi.1 <= previous.phi.1);
        assert!(s.theta.0 >= previous.theta.0 && s.theta.1 <= previous.theta.1);
        assert!((s.phi.0..s.phi.1).contains(&target.0) && (s.theta.0..s.theta.1).contains(&target.1), "{s:?}");
        // The reported mean is the sector's own mean.
        let mean = brute_sum(&values, n, s.phi, s.theta.0, s.theta.1 - s.theta.0) / s.area() as f64;
        assert!((c.mean_iou - mean).abs() < 1e-12);
        previous = s;
    }
}

#[test]
fn descent_deeper_than_the_grid_stops_at_one_sample() {
    let values = vec![0.5; 3 * 3];
    let table = IntegralImage::new(&values, 3, 3);
    let chosen = descend(&table, 10);
    assert_eq!(chosen.len(), 10);
    let last = chosen.last().unwrap().sector;
    assert_eq!(last.area(), 1);
    // m = n = 1: the only sector is the only sample.
    let one = descend(&IntegralImage::new(&[0.7], 1, 1), 3);
    assert!(one.iter().all(|c| c.sector == Sector { phi: (0, 1), theta: (0, 1) }));
}

#[test]
fn next_cap_covers_the_chosen_sector() {
    let center = DVec3::new(0.3, -0.2, 0.9).normalize();
    let (m, n) = (17, 33);
    let samples = cap_samples(center, 0.4, m, n);
    let sector = Sector { phi: (4, 12), theta: (8, 20) };
    let (c, alpha) = next_cap(&samples, center, 0.4, m, n, sector);
    assert_eq!(c, samples[7 * n + 13]); // middle of samples 4..=11 and 8..=19
    for a in sector.phi.0..sector.phi.1 {
        for b in sector.theta.0..sector.theta.1 {
            assert!(angle_between(c, samples[a * n + b]) <= alpha + 1e-12);
        }
    }
    // A sector from ring 0 reaches the cap's center, which is not a sample.
    let inner = Sector { phi: (0, 4), theta: (0, 8) };
    let (c, alpha) = next_cap(&samples, center, 0.4, m, n, inner);
    assert!(angle_between(c, center) <= alpha + 1e-12);
}

//! The spherical cap of the refinement (thesis 4.3.1–4.3.2): sampling (Algorithm 1), the polar
//! integral image of the samples' IoU (Algorithm 2), and the sector descent (Algorithm 4).

use glam::DVec3;
use serde::Serialize;

use crate::base::angle_between;

/// The cap's local frame (docs/conventions.md): i = normalize(z × v), j = v × i, k = v; at the poles,
/// where z × v vanishes, i = +x.
pub fn cap_frame(center: DVec3) -> (DVec3, DVec3, DVec3) {
    let k = center.normalize();
    let zx = DVec3::Z.cross(k);
    let i = if zx.length() < 1e-12 { DVec3::X } else { zx.normalize() };
    let j = k.cross(i);
    (i, j, k)
}

/// The m × n cap samples around `center` with opening `alpha` (radians), ring by ring:
/// sample (a, b) for a in 0..m, b in 0..n sits at φ = (a + 1)·α/m from the center and
/// θ = 2π(b + 1)/n from i (so the last column, θ = 2π, lies along i). The center itself is not
/// a sample, as in the thesis.
pub fn cap_samples(center: DVec3, alpha: f64, m: usize, n: usize) -> Vec<DVec3> {
    let (i, j, k) = cap_frame(center);
    let thetas: Vec<(f64, f64)> = (1..=n)
        .map(|b| {
            let theta = std::f64::consts::TAU * b as f64 / n as f64;
            (theta.cos(), theta.sin())
        })
        .collect();
    let mut out = Vec::with_capacity(m * n);
    for a in 1..=m {
        let phi = alpha * a as f64 / m as f64;
        let (sp, cp) = phi.sin_cos();
        for &(ct, st) in &thetas {
            out.push(i * (sp * ct) + j * (sp * st) + k * cp);
        }
    }
    out
}

/// A rectangle of the (φ, θ) sample grid: rings `phi.0..phi.1`, columns `theta.0..theta.1`
/// (half-open, in sample indices).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Sector {
    pub phi: (usize, usize),
    pub theta: (usize, usize),
}

impl Sector {
    pub fn area(&self) -> usize {
        (self.phi.1 - self.phi.0) * (self.theta.1 - self.theta.0)
    }
    /// The sample at the sector's center, floor of the mean of its first and last sample
    /// indices (Algorithm 4's floor((φ1+φ2)/2)); exact for the odd counts of 2^k + 1 grids.
    pub fn center(&self) -> (usize, usize) {
        ((self.phi.0 + self.phi.1 - 1) / 2, (self.theta.0 + self.theta.1 - 1) / 2)
    }
}

/// Summed-area table of an m × n grid: t[a][b] = Σ values over rings < a and columns < b, with
/// a zero first row and column. (Algorithm 2 prints this as a difference of q values; it is the
/// running sum t(i,j) = q(i,j) + t(i−1,j) + t(i,j−1) − t(i−1,j−1).)
#[derive(Debug, Clone)]
pub struct IntegralImage {
    m: usize,
    n: usize,
    t: Vec<f64>,
}

impl IntegralImage {
    pub fn new(values: &[f64], m: usize, n: usize) -> IntegralImage {
        assert_eq!(values.len(), m * n);
        let stride = n + 1;
        let mut t = vec![0.0; (m + 1) * stride];
        for a in 0..m {
            let mut row = 0.0;
            for b in 0..n {
                row += values[a * n + b];
                t[(a + 1) * stride + b + 1] = t[a * stride + b + 1] + row;
            }
        }
        IntegralImage { m, n, t }
    }

    pub fn dims(&self) -> (usize, usize) {
        (self.m, self.n)
    }

    fn at(&self, a: usize, b: usize) -> f64 {
        self.t[a * (self.n + 1) + b]
    }

    /// Sum over rings `phi.0..phi.1` and columns `theta.0..theta.1`, both within the grid.
    pub fn sum(&self, sector: Sector) -> f64 {
        let (a0, a1) = sector.phi;
        let (b0, b1) = sector.theta;
        self.at(a1, b1) - self.at(a0, b1) - self.at(a1, b0) + self.at(a0, b0)
    }

    /// Sum over rings `phi.0..phi.1` and `len` columns starting at `theta_start`, wrapping past
    /// θ = 2π back to the first column: summed in two parts (thesis 2.2.1).
    pub fn sum_wrapping(&self, phi: (usize, usize), theta_start: usize, len: usize) -> f64 {
        let start = theta_start % self.n;
        let len = len.min(self.n);
        let first = len.min(self.n - start);
        let mut total = self.sum(Sector { phi, theta: (start, start + first) });
        if len > first {
            total += self.sum(Sector { phi, theta: (0, len - first) });
        }
        total
    }
}

/// One level of the sector descent: the quadrant chosen and its mean IoU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChosenSector {
    pub sector: Sector,
    pub mean_iou: f64,
}

/// Algorithm 4: `splits` times, split the current sample range in halves of both φ and θ and
/// keep the quadrant with the highest mean IoU (each quadrant's sum over its own sample count:
/// the printed algorithm divides every quadrant by the first one's area). Ties go to the first
/// quadrant in the order b0, b1, b2, b3. A range of one sample splits into itself, so splits
/// deeper than the grid allows leave the sector as it is.
pub fn descend(table: &IntegralImage, splits: usize) -> Vec<ChosenSector> {
    let (m, n) = table.dims();
    let mut current = Sector { phi: (0, m), theta: (0, n) };
    let mut chosen = Vec::with_capacity(splits);
    for _ in 0..splits {
        let (phi_lo, phi_hi) = halves(current.phi);
        let (theta_lo, theta_hi) = halves(current.theta);
        let quadrants = [
            Sector { phi: phi_lo, theta: theta_lo },
            Sector { phi: phi_hi, theta: theta_lo },
            Sector { phi: phi_lo, theta: theta_hi },
            Sector { phi: phi_hi, theta: theta_hi },
        ];
        let mut best: Option<ChosenSector> = None;
        for q in quadrants {
            if q.area() == 0 {
                continue;
            }
            let mean = table.sum(q) / q.area() as f64;
            if best.is_none_or(|b| mean > b.mean_iou) {
                best = Some(ChosenSector { sector: q, mean_iou: mean });
            }
        }
        // The last quadrant is never empty for a non-empty range, so `best` is set.
        if let Some(b) = best {
            current = b.sector;
            chosen.push(b);
        }
    }
    chosen
}

/// The direction at angles (φ, θ) of the cap around `center` (θ from the frame's i toward j).
pub fn cap_direction(center: DVec3, phi: f64, theta: f64) -> DVec3 {
    let (i, j, k) = cap_frame(center);
    let (sp, cp) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    i * (sp * ct) + j * (sp * st) + k * cp
}

/// The two halves of a sample range. An odd count (the 2^k + 1 grids the thesis chose) shares
/// its middle sample, so every sector keeps an odd count and its center is a sample (thesis
/// 5.2.1); an even count splits in two disjoint halves; a single sample is its own half.
fn halves((lo, hi): (usize, usize)) -> ((usize, usize), (usize, usize)) {
    let count = hi - lo;
    if count <= 1 {
        ((lo, hi), (lo, hi))
    } else if count % 2 == 1 {
        let mid = lo + count / 2;
        ((lo, mid + 1), (mid, hi))
    } else {
        let mid = lo + count / 2;
        ((lo, mid), (mid, hi))
    }
}

/// The next cap from the chosen sector (thesis 4.3.2): centered at the sector's center sample,
/// with radius α' the largest angle from it to the sector's vertices, "so the new cap
/// encompasses the previous section". The vertices are the sector's boundaries in the
/// thesis's indexing, where boundary index b means φ = b·α/m and θ = 2π·b/n (Algorithm 1's
/// row 0 is the cap center): a sector that starts at ring 0 reaches to the center, which no
/// sample covers, and its next cap must too. Using the corner samples instead would leave a
/// light that lies within α/m of the center outside every later cap.
pub fn next_cap(samples: &[DVec3], cap_center: DVec3, alpha: f64, m: usize, n: usize, sector: Sector) -> (DVec3, f64) {
    let (ca, cb) = sector.center();
    let center = samples[ca * n + cb];
    let phi = |b: usize| alpha * b as f64 / m as f64;
    let theta = |b: usize| std::f64::consts::TAU * b as f64 / n as f64;
    let mut radius: f64 = 0.0;
    for pb in [sector.phi.0, sector.phi.1] {
        for tb in [sector.theta.0, sector.theta.1] {
            radius = radius.max(angle_between(center, cap_direction(cap_center, phi(pb), theta(tb))));
        }
    }
    (center, radius)
}

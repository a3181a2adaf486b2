//! Small dense matrices: 3 × 3 rows as files write them, the nearest rotation, and an N × N
//! linear solve for the normal equations of the pose's fits.

use glam::DMat3;

/// A 3 × 3 matrix from its rows (files write matrices row by row; glam stores columns).
pub fn mat3_from_rows(rows: [[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols_array_2d(&rows).transpose()
}

/// The rows of a 3 × 3 matrix, for writing it to a file.
pub fn mat3_rows(m: DMat3) -> [[f64; 3]; 3] {
    m.transpose().to_cols_array_2d()
}

/// The nearest rotation to `m` (polar decomposition by Newton iteration), used to clean up
/// rotations read from files that are orthonormal only to a few digits.
pub fn orthonormalize(m: DMat3) -> DMat3 {
    let mut q = m;
    for _ in 0..30 {
        let inv_t = q.inverse().transpose();
        let next = (q + inv_t) * 0.5;
        let change = (next - q).to_cols_array().iter().map(|x| x.abs()).fold(0.0, f64::max);
        q = next;
        if change < 1e-15 {
            break;
        }
    }
    q
}

/// Solves the N × N system `m x = b` by Gaussian elimination with partial pivoting; `None`
/// when `m` is singular (to working precision) or the solution is not finite.
pub fn solve_n<const N: usize>(mut m: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let pivot = (col..N).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[pivot][col].abs() < 1e-300 {
            return None;
        }
        m.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..N {
            let f = m[row][col] / m[col][col];
            for k in col..N {
                m[row][k] -= f * m[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| m[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / m[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Solves `a x = b` for a symmetric positive definite `n × n` matrix `a` (row-major) by
/// Cholesky factorization; `None` when `a` is not positive definite to working precision.
///
/// The factor keeps `a`'s envelope (row i's first nonzero column), so only the products inside
/// it are formed: a least-squares system over a grid's cells couples each cell with its
/// neighbours only, and there this costs a fraction of the dense factorization (7 × less for
/// the 10 × 10 cells of `pose::decode`'s fitted read), with the same result (the terms left out
/// are exact zeros).
pub fn solve_spd(mut a: Vec<f64>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    if a.len() != n * n {
        return None;
    }
    // Row i's first nonzero column (i itself for a row with nothing left of the diagonal).
    let first: Vec<usize> = (0..n).map(|i| (0..i).find(|&k| a[i * n + k] != 0.0).unwrap_or(i)).collect();
    // a = L Lᵀ, L stored in the lower triangle; L[i][k] = 0 left of first[i].
    for j in 0..n {
        let d = a[j * n + j] - (first[j]..j).map(|k| a[j * n + k] * a[j * n + k]).sum::<f64>();
        if !(d > 1e-300) {
            return None;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            if first[i] > j {
                continue;
            }
            let s = a[i * n + j] - (first[i].max(first[j])..j).map(|k| a[i * n + k] * a[j * n + k]).sum::<f64>();
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        b[i] = (b[i] - (first[i]..i).map(|k| a[i * n + k] * b[k]).sum::<f64>()) / a[i * n + i];
    }
    for i in (0..n).rev() {
        let coupled = (i + 1..n).filter(|&k| first[k] <= i);
        b[i] = (b[i] - coupled.map(|k| a[k * n + i] * b[k]).sum::<f64>()) / a[i * n + i];
    }
    b.iter().all(|v| v.is_finite()).then_some(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_and_solve_inverts() {
        let rows = [[2.0, 1.0, 0.0], [0.0, 3.0, 1.0], [1.0, 0.0, 4.0]];
        assert_eq!(mat3_rows(mat3_from_rows(rows)), rows);
        let x = solve_n(rows, [3.0, 4.0, 5.0]).unwrap();
        for (row, b) in rows.iter().zip([3.0, 4.0, 5.0]) {
            let lhs: f64 = row.iter().zip(x).map(|(a, x)| a * x).sum();
            assert!((lhs - b).abs() < 1e-12);
        }
        assert!(solve_n([[1.0, 2.0], [2.0, 4.0]], [1.0, 2.0]).is_none());
    }

    #[test]
    fn orthonormalize_returns_a_rotation() {
        let r = mat3_from_rows([[1.0, 1e-4, 0.0], [0.0, 1.0, 2e-4], [0.0, 0.0, 1.0001]]);
        let q = orthonormalize(r);
        let off = (q.transpose() * q - DMat3::IDENTITY).to_cols_array().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(off < 1e-12 && (q.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn spd_solve_matches_elimination_and_refuses_indefinite() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let b = [1.0, -2.0, 0.5];
        let x = solve_spd(m.iter().flatten().copied().collect(), b.to_vec()).unwrap();
        let y = solve_n(m, b).unwrap();
        for i in 0..3 {
            assert!((x[i] - y[i]).abs() < 1e-12, "{x:?} {y:?}");
        }
        assert!(solve_spd(vec![1.0, 2.0, 2.0, 1.0], vec![1.0, 1.0]).is_none());
        // A grid's least squares: each of 4 × 3 cells coupled to its neighbours only (a banded
        // matrix with zeros inside the band), and one cell coupled to nothing.
        const N: usize = 12;
        let mut m = [[0.0; N]; N];
        for i in 0..N {
            m[i][i] = 4.5;
            for j in [i + 1, i + 4] {
                if j < N && i != 7 && j != 7 && !(j == i + 1 && i % 4 == 3) {
                    (m[i][j], m[j][i]) = (-1.0 - 0.1 * i as f64, -1.0 - 0.1 * i as f64);
                }
            }
        }
        let b: [f64; N] = std::array::from_fn(|i| (i as f64 * 0.7).sin());
        let x = solve_spd(m.iter().flatten().copied().collect(), b.to_vec()).unwrap();
        let y = solve_n(m, b).unwrap();
        for i in 0..N {
            assert!((x[i] - y[i]).abs() < 1e-12, "{i}: {} against {}", x[i], y[i]);
        }
        assert!(solve_spd(vec![1.0], vec![1.0, 2.0]).is_none());
    }
}

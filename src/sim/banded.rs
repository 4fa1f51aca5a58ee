//! A symmetric banded matrix on a flat array and its in-place Cholesky solve.
//!
//! The rod's Hessian couples node i with nodes i-2..i+2 (bending spans three
//! nodes), so with 3 degrees of freedom per node the scalar half-bandwidth is
//! 3 * 2 + 2 = 8. Factorisation costs O(N p^2), the solve O(N p).

use nalgebra::Matrix3;

/// Symmetric positive-definite matrix stored by its lower band: entry (i, j)
/// with 0 <= i - j <= `half_bandwidth` lives at `data[i * (p + 1) + (i - j)]`.
#[derive(Clone, Debug, Default)]
pub struct BandedMatrix {
    dim: usize,
    p: usize,
    data: Vec<f64>,
}

/// The factorisation met a pivot that is not positive: the matrix is not
/// (numerically) positive definite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotPositiveDefinite {
    /// Row of the failing pivot.
    pub row: usize,
}

impl BandedMatrix {
    /// Resizes to `dim` x `dim` with half-bandwidth `p` and zeroes every entry;
    /// reuses the allocation when it is large enough.
    pub fn reset(&mut self, dim: usize, p: usize) {
        self.dim = dim;
        self.p = p;
        self.data.clear();
        self.data.resize(dim * (p + 1), 0.0);
    }

    /// Dimension N of the matrix.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Half-bandwidth p.
    pub fn half_bandwidth(&self) -> usize {
        self.p
    }

    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(i >= j && i - j <= self.p && i < self.dim);
        i * (self.p + 1) + (i - j)
    }

    /// Entry (i, j) of the symmetric matrix (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > self.p {
            0.0
        } else {
            self.data[self.idx(i, j)]
        }
    }

    /// Adds `v` to entry (i, j) with i >= j.
    #[inline]
    pub fn add_lower(&mut self, i: usize, j: usize, v: f64) {
        let k = self.idx(i, j);
        self.data[k] += v;
    }

    /// Adds the 3x3 block `b` at block position (bi, bj) of the symmetric
    /// matrix, i.e. b to A[bi, bj] and b^T to A[bj, bi]. For bi == bj the
    /// block must be symmetric and only its lower half is used.
    pub fn add_block(&mut self, bi: usize, bj: usize, b: &Matrix3<f64>) {
        if bi == bj {
            for r in 0..3 {
                for c in 0..=r {
                    self.add_lower(3 * bi + r, 3 * bi + c, b[(r, c)]);
                }
            }
        } else if bi > bj {
            for r in 0..3 {
                for c in 0..3 {
                    self.add_lower(3 * bi + r, 3 * bj + c, b[(r, c)]);
                }
            }
        } else {
            for r in 0..3 {
                for c in 0..3 {
                    self.add_lower(3 * bj + c, 3 * bi + r, b[(r, c)]);
                }
            }
        }
    }

    /// Replaces row and column `i` by those of the identity (pins a degree
    /// of freedom).
    pub fn pin(&mut self, i: usize) {
        let lo = i.saturating_sub(self.p);
        for j in lo..i {
            let k = self.idx(i, j);
            self.data[k] = 0.0;
        }
        let hi = (i + self.p).min(self.dim - 1);
        for r in (i + 1)..=hi {
            let k = self.idx(r, i);
            self.data[k] = 0.0;
        }
        let k = self.idx(i, i);
        self.data[k] = 1.0;
    }

    /// Adds `shift` to every diagonal entry (A + shift I).
    pub fn add_identity(&mut self, shift: f64) {
        for i in 0..self.dim {
            let k = self.idx(i, i);
            self.data[k] += shift;
        }
    }

    /// Copies `other` into `self` (same shape afterwards), reusing storage.
    pub fn copy_from(&mut self, other: &BandedMatrix) {
        self.dim = other.dim;
        self.p = other.p;
        self.data.clear();
        self.data.extend_from_slice(&other.data);
    }

    /// Matrix-vector product y = A x (for tests and residual checks).
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate().take(self.dim) {
            let lo = i.saturating_sub(self.p);
            let hi = (i + self.p).min(self.dim - 1);
            let mut s = 0.0;
            for (j, xj) in x.iter().enumerate().take(hi + 1).skip(lo) {
                s += self.get(i, j) * xj;
            }
            *yi = s;
        }
    }

    /// Overwrites the lower band with the Cholesky factor L (A = L L^T).
    /// Fails, leaving the contents unspecified, on a pivot that is not
    /// positive beyond `rel_eps` times the original diagonal entry.
    pub fn cholesky_in_place(&mut self, rel_eps: f64) -> Result<(), NotPositiveDefinite> {
        let p = self.p;
        let w = p + 1;
        for i in 0..self.dim {
            let lo = i.saturating_sub(p);
            for j in lo..=i {
                // L(i,k) L(j,k) over the columns k both rows have in the band.
                let k_lo = lo.max(j.saturating_sub(p));
                let mut s = self.data[i * w + (i - j)];
                for k in k_lo..j {
                    s -= self.data[i * w + (i - k)] * self.data[j * w + (j - k)];
                }
                if i == j {
                    let orig = self.data[i * w];
                    if !(s > rel_eps * orig.abs()) || !s.is_finite() {
                        return Err(NotPositiveDefinite { row: i });
                    }
                    self.data[i * w] = s.sqrt();
                } else {
                    self.data[i * w + (i - j)] = s / self.data[j * w];
                }
            }
        }
        Ok(())
    }

    /// Solves L L^T x = b in place (`b` becomes x), after
    /// [`cholesky_in_place`](Self::cholesky_in_place).
    pub fn cholesky_solve(&self, b: &mut [f64]) {
        let p = self.p;
        let w = p + 1;
        let n = self.dim;
        for i in 0..n {
            let lo = i.saturating_sub(p);
            let mut s = b[i];
            for (k, bk) in b.iter().enumerate().take(i).skip(lo) {
                s -= self.data[i * w + (i - k)] * bk;
            }
            b[i] = s / self.data[i * w];
        }
        for i in (0..n).rev() {
            let hi = (i + p).min(n - 1);
            let mut s = b[i];
            for (r, br) in b.iter().enumerate().take(hi + 1).skip(i + 1) {
                s -= self.data[r * w + (r - i)] * br;
            }
            b[i] = s / self.data[i * w];
        }
    }
}

// Dense matrix code in the tests reads clearer with explicit indices.
#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// A dense reference: Gaussian elimination with partial pivoting.
    fn dense_solve(a: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
        let n = b.len();
        let mut m: Vec<Vec<f64>> = a.iter().zip(b).map(|(r, &bi)| [r.clone(), vec![bi]].concat()).collect();
        for c in 0..n {
            let piv = (c..n).max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs())).unwrap_or(c);
            m.swap(c, piv);
            for r in (c + 1)..n {
                let f = m[r][c] / m[c][c];
                for k in c..=n {
                    m[r][k] -= f * m[c][k];
                }
            }
        }
        let mut x = vec![0.0; n];
        for r in (0..n).rev() {
            let s: f64 = ((r + 1)..n).map(|k| m[r][k] * x[k]).sum();
            x[r] = (m[r][n] - s) / m[r][r];
        }
        x
    }

    #[test]
    fn banded_cholesky_matches_dense_elimination() {
        let n = 27;
        let p = 8;
        let mut a = BandedMatrix::default();
        a.reset(n, p);
        let mut dense = vec![vec![0.0; n]; n];
        // A deterministic SPD band: diagonally dominant with varied entries.
        for i in 0..n {
            for j in i.saturating_sub(p)..i {
                let v = ((i * 7 + j * 13) % 11) as f64 / 11.0 - 0.5;
                a.add_lower(i, j, v);
                dense[i][j] = v;
                dense[j][i] = v;
            }
        }
        for i in 0..n {
            let v = 10.0 + (i % 3) as f64;
            a.add_lower(i, i, v);
            dense[i][i] = v;
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let reference = dense_solve(&dense, &b);
        let mut ax = vec![0.0; n];
        a.mul_vec(&reference, &mut ax);
        for i in 0..n {
            assert!((ax[i] - b[i]).abs() < 1e-12);
        }
        a.cholesky_in_place(1e-14).expect("SPD");
        let mut x = b.clone();
        a.cholesky_solve(&mut x);
        for i in 0..n {
            assert!((x[i] - reference[i]).abs() < 1e-12, "{i}: {} vs {}", x[i], reference[i]);
        }
    }

    #[test]
    fn indefinite_matrix_is_reported() {
        let mut a = BandedMatrix::default();
        a.reset(3, 1);
        a.add_lower(0, 0, 1.0);
        a.add_lower(1, 0, 2.0);
        a.add_lower(1, 1, 1.0);
        a.add_lower(2, 2, 1.0);
        assert_eq!(a.cholesky_in_place(1e-14), Err(NotPositiveDefinite { row: 1 }));
    }
}

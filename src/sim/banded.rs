//! The rod's Hessian as a symmetric block-banded matrix of 3x3 blocks and
//! its Cholesky solve.
//!
//! Bending couples node i with nodes i-2..i+2, so with 3 degrees of freedom
//! per node the matrix is block-pentadiagonal: per block row a diagonal
//! block and the two blocks to its left. Storing and factorising it by
//! blocks (fixed-size 3x3 arithmetic, no index bookkeeping per entry) costs
//! O(N) with a small constant: about 10 3x3 products per node.

use nalgebra::{Matrix3, Vector3};

/// Symmetric matrix of n x n blocks of 3x3, zero beyond the second block
/// off the diagonal. Block row i keeps its diagonal block (full, symmetric)
/// and the blocks (i, i-1) and (i, i-2); the upper half is their transpose.
/// After [`cholesky_in_place`](Self::cholesky_in_place) the same storage
/// holds the lower block factor L: its off-diagonal blocks, and the
/// inverses of its (lower triangular) diagonal blocks.
#[derive(Clone, Debug, Default)]
pub struct BandedMatrix {
    diag: Vec<Matrix3<f64>>,
    sub1: Vec<Matrix3<f64>>,
    sub2: Vec<Matrix3<f64>>,
}

/// The factorisation met a pivot that is not positive: the matrix is not
/// (numerically) positive definite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotPositiveDefinite {
    /// Row of the failing pivot.
    pub row: usize,
}

/// The inverse of the lower Cholesky factor of a symmetric 3x3 block, or
/// the row of the first pivot that is not positive beyond `rel_eps` times
/// its original diagonal entry `orig`. The factorisation and the solves use
/// only this inverse: products instead of divisions, which would chain
/// their latency through every block row.
fn chol3_inverse(a: &Matrix3<f64>, orig: &Vector3<f64>, rel_eps: f64) -> Result<Matrix3<f64>, usize> {
    let pivot = |s: f64, i: usize| -> Result<f64, usize> {
        if s > rel_eps * orig[i].abs() && s.is_finite() {
            Ok(s.sqrt())
        } else {
            Err(i)
        }
    };
    let l00 = pivot(a[(0, 0)], 0)?;
    let i00 = 1.0 / l00;
    let l10 = a[(1, 0)] * i00;
    let l20 = a[(2, 0)] * i00;
    let l11 = pivot(a[(1, 1)] - l10 * l10, 1)?;
    let i11 = 1.0 / l11;
    let l21 = (a[(2, 1)] - l20 * l10) * i11;
    let l22 = pivot(a[(2, 2)] - l20 * l20 - l21 * l21, 2)?;
    let i22 = 1.0 / l22;
    let i10 = -l10 * i00 * i11;
    let i21 = -l21 * i11 * i22;
    let i20 = -(l20 * i00 + l21 * i10) * i22;
    Ok(Matrix3::new(i00, 0.0, 0.0, i10, i11, 0.0, i20, i21, i22))
}

impl BandedMatrix {
    /// Resizes to `dim` x `dim` (a multiple of 3: blocks of one node) and
    /// zeroes every entry; reuses the allocation. `half_bandwidth` must be
    /// the 8 of block-pentadiagonal 3x3 blocks (3 * 2 + 2).
    pub fn reset(&mut self, dim: usize, half_bandwidth: usize) {
        assert!(dim % 3 == 0 && half_bandwidth == 8, "3x3 blocks, two off the diagonal");
        let n = dim / 3;
        for v in [&mut self.diag, &mut self.sub1, &mut self.sub2] {
            v.clear();
            v.resize(n, Matrix3::zeros());
        }
    }

    /// Dimension N of the matrix.
    pub fn dim(&self) -> usize {
        3 * self.diag.len()
    }

    /// Half-bandwidth in scalar entries.
    pub fn half_bandwidth(&self) -> usize {
        8
    }

    /// Entry (i, j) of the symmetric matrix (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        let (bi, bj) = (i / 3, j / 3);
        match bi - bj {
            0 => self.diag[bi][(i % 3, j % 3)],
            1 => self.sub1[bi][(i % 3, j % 3)],
            2 => self.sub2[bi][(i % 3, j % 3)],
            _ => 0.0,
        }
    }

    /// Adds `v` to entry (i, j) (and (j, i)) of the symmetric matrix, i >= j.
    pub fn add_lower(&mut self, i: usize, j: usize, v: f64) {
        let (bi, bj) = (i / 3, j / 3);
        let (ri, rj) = (i % 3, j % 3);
        match bi - bj {
            0 => {
                self.diag[bi][(ri, rj)] += v;
                if ri != rj {
                    self.diag[bi][(rj, ri)] += v;
                }
            }
            1 => self.sub1[bi][(ri, rj)] += v,
            2 => self.sub2[bi][(ri, rj)] += v,
            _ => panic!("entry ({i}, {j}) outside the band"),
        }
    }

    /// Adds the 3x3 block `b` at block position (bi, bj) of the symmetric
    /// matrix, i.e. b to A[bi, bj] and b^T to A[bj, bi]. For bi == bj the
    /// block must be symmetric.
    pub fn add_block(&mut self, bi: usize, bj: usize, b: &Matrix3<f64>) {
        if bi == bj {
            self.diag[bi] += b;
        } else if bi > bj {
            match bi - bj {
                1 => self.sub1[bi] += b,
                2 => self.sub2[bi] += b,
                _ => panic!("block ({bi}, {bj}) outside the band"),
            }
        } else {
            match bj - bi {
                1 => self.sub1[bj] += b.transpose(),
                2 => self.sub2[bj] += b.transpose(),
                _ => panic!("block ({bi}, {bj}) outside the band"),
            }
        }
    }

    /// Adds the Hessian of a term of the two edge vectors a = x_i - x_{i-1}
    /// and b = x_{i+1} - x_i (blocks d2E/da2, d2E/da db, d2E/db2) to the
    /// node blocks of i-1, i, i+1.
    pub fn add_edge_pair(&mut self, i: usize, haa: &Matrix3<f64>, hab: &Matrix3<f64>, hbb: &Matrix3<f64>) {
        let hba = hab.transpose();
        self.diag[i - 1] += haa;
        self.sub1[i] += hba - haa;
        self.sub2[i + 1] -= hba;
        self.diag[i] += haa - hab - hba + hbb;
        self.sub1[i + 1] += hba - hbb;
        self.diag[i + 1] += hbb;
    }

    /// Adds the Hessian `h` of a term of one edge vector e = x_{j+1} - x_j
    /// to the node blocks of j and j + 1.
    pub fn add_edge(&mut self, j: usize, h: &Matrix3<f64>) {
        self.diag[j] += h;
        self.diag[j + 1] += h;
        self.sub1[j + 1] -= h;
    }

    /// Replaces row and column `i` by those of the identity (pins a degree
    /// of freedom).
    pub fn pin(&mut self, i: usize) {
        let (b, r) = (i / 3, i % 3);
        let n = self.diag.len();
        for c in 0..3 {
            self.diag[b][(r, c)] = 0.0;
            self.diag[b][(c, r)] = 0.0;
            self.sub1[b][(r, c)] = 0.0;
            self.sub2[b][(r, c)] = 0.0;
            if b + 1 < n {
                self.sub1[b + 1][(c, r)] = 0.0;
            }
            if b + 2 < n {
                self.sub2[b + 2][(c, r)] = 0.0;
            }
        }
        self.diag[b][(r, r)] = 1.0;
    }

    /// Adds `shift` to every diagonal entry (A + shift I).
    pub fn add_identity(&mut self, shift: f64) {
        for d in &mut self.diag {
            for k in 0..3 {
                d[(k, k)] += shift;
            }
        }
    }

    /// Copies `other` into `self`, reusing storage.
    pub fn copy_from(&mut self, other: &BandedMatrix) {
        self.diag.clone_from(&other.diag);
        self.sub1.clone_from(&other.sub1);
        self.sub2.clone_from(&other.sub2);
    }

    /// Matrix-vector product y = A x (for tests and residual checks).
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        let n = self.diag.len();
        let v = |k: usize| Vector3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]);
        for i in 0..n {
            let mut s = self.diag[i] * v(i);
            if i >= 1 {
                s += self.sub1[i] * v(i - 1);
            }
            if i >= 2 {
                s += self.sub2[i] * v(i - 2);
            }
            if i + 1 < n {
                s += self.sub1[i + 1].tr_mul(&v(i + 1));
            }
            if i + 2 < n {
                s += self.sub2[i + 2].tr_mul(&v(i + 2));
            }
            y[3 * i..3 * i + 3].copy_from_slice(s.as_slice());
        }
    }

    /// Overwrites the storage with the block Cholesky factor L (A = L L^T;
    /// diagonal blocks stored inverted). Fails, leaving the contents
    /// unspecified, on a pivot that is not positive beyond `rel_eps` times
    /// the original diagonal entry.
    pub fn cholesky_in_place(&mut self, rel_eps: f64) -> Result<(), NotPositiveDefinite> {
        let n = self.diag.len();
        for i in 0..n {
            // L(i,i-2) = A(i,i-2) L(i-2,i-2)^-T
            if i >= 2 {
                self.sub2[i] *= self.diag[i - 2].transpose();
            }
            // L(i,i-1) = (A(i,i-1) - L(i,i-2) L(i-1,i-2)^T) L(i-1,i-1)^-T
            if i >= 1 {
                let mut y = self.sub1[i];
                if i >= 2 {
                    y -= self.sub2[i] * self.sub1[i - 1].transpose();
                }
                self.sub1[i] = y * self.diag[i - 1].transpose();
            }
            let orig = self.diag[i].diagonal();
            let mut a = self.diag[i];
            if i >= 1 {
                a -= self.sub1[i] * self.sub1[i].transpose();
            }
            if i >= 2 {
                a -= self.sub2[i] * self.sub2[i].transpose();
            }
            self.diag[i] =
                chol3_inverse(&a, &orig, rel_eps).map_err(|r| NotPositiveDefinite { row: 3 * i + r })?;
        }
        Ok(())
    }

    /// Solves L L^T x = b in place (`b` becomes x), after
    /// [`cholesky_in_place`](Self::cholesky_in_place).
    pub fn cholesky_solve(&self, b: &mut [f64]) {
        let n = self.diag.len();
        let get = |b: &[f64], k: usize| Vector3::new(b[3 * k], b[3 * k + 1], b[3 * k + 2]);
        for i in 0..n {
            let mut s = get(b, i);
            if i >= 1 {
                s -= self.sub1[i] * get(b, i - 1);
            }
            if i >= 2 {
                s -= self.sub2[i] * get(b, i - 2);
            }
            let y = self.diag[i] * s;
            b[3 * i..3 * i + 3].copy_from_slice(y.as_slice());
        }
        for i in (0..n).rev() {
            let mut s = get(b, i);
            if i + 1 < n {
                s -= self.sub1[i + 1].tr_mul(&get(b, i + 1));
            }
            if i + 2 < n {
                s -= self.sub2[i + 2].tr_mul(&get(b, i + 2));
            }
            let x = self.diag[i].tr_mul(&s);
            b[3 * i..3 * i + 3].copy_from_slice(x.as_slice());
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
        // A deterministic SPD block band (3x3 blocks, two off the
        // diagonal): diagonally dominant with varied entries.
        for i in 0..n {
            for j in (i.saturating_sub(p)..i).filter(|j| i / 3 - j / 3 <= 2) {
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
        for i in 0..n {
            for j in 0..n {
                assert_eq!(a.get(i, j), dense[i][j], "({i}, {j})");
            }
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
        a.reset(6, 8);
        a.add_lower(0, 0, 1.0);
        a.add_lower(1, 0, 2.0);
        a.add_lower(1, 1, 1.0);
        for i in 2..6 {
            a.add_lower(i, i, 1.0);
        }
        assert_eq!(a.cholesky_in_place(1e-14), Err(NotPositiveDefinite { row: 1 }));
    }
}

//! Cholesky factor of a symmetric positive definite matrix that is a
//! diagonal plus a semiseparable part of rank `R`, in O(n R^2):
//!
//! `A_jl = u_j . w_l` for `j > l` (and symmetric), `A_jj = d_j + u_j . w_j`.
//!
//! The factor keeps the structure, `L_jl = u_j . g_l` for `j > l`, with
//! `g_l = (w_l - S_l u_l) / L_ll` and `S_l = sum_{k<l} g_k g_k^T`, so it is
//! stored as the `g_l` and the diagonal: O(n R) memory, O(n R) per solve.
//! Hand-written: no maintained crate offers this structured factor.

/// The factor of one matrix; reuse it across steps to keep its buffers.
#[derive(Debug, Clone, Default)]
pub(super) struct SemiseparableCholesky<const R: usize> {
    u: Vec<[f64; R]>,
    g: Vec<[f64; R]>,
    diag: Vec<f64>,
}

fn dot<const R: usize>(a: &[f64; R], b: &[f64; R]) -> f64 {
    let mut s = 0.0;
    for k in 0..R {
        s += a[k] * b[k];
    }
    s
}

impl<const R: usize> SemiseparableCholesky<R> {
    /// Factors the matrix of diagonal `d` and generators `u`, `w` (equal
    /// lengths). `None` when it is not positive definite.
    pub(super) fn factor(&mut self, d: &[f64], u: &[[f64; R]], w: &[[f64; R]]) -> Option<()> {
        let n = d.len();
        self.u.clear();
        self.u.extend_from_slice(&u[..n]);
        self.g.resize(n, [0.0; R]);
        self.diag.resize(n, 0.0);
        let mut s = [[0.0; R]; R];
        for l in 0..n {
            let ul = &u[l];
            let mut su = [0.0; R];
            for (r, row) in s.iter().enumerate() {
                su[r] = dot(row, ul);
            }
            let pivot = d[l] + dot(ul, &w[l]) - dot(ul, &su);
            if !(pivot > 0.0) || !pivot.is_finite() {
                return None;
            }
            let dl = pivot.sqrt();
            let inv = 1.0 / dl;
            let mut g = [0.0; R];
            for k in 0..R {
                g[k] = (w[l][k] - su[k]) * inv;
            }
            for r in 0..R {
                for c in 0..R {
                    s[r][c] += g[r] * g[c];
                }
            }
            self.g[l] = g;
            self.diag[l] = dl;
        }
        Some(())
    }

    /// Solves `A x = b` in place with the last factor.
    #[cfg(test)]
    pub(super) fn solve(&self, b: &mut [f64]) {
        self.solve_many([b]);
    }

    /// Solves `A x = b` in place for each of `M` right-hand sides at once:
    /// each one's arithmetic is [`Self::solve`]'s, in the same order, but
    /// their recurrences interleave (one alone waits on its own latency).
    pub(super) fn solve_many<const M: usize>(&self, mut bs: [&mut [f64]; M]) {
        let n = self.diag.len();
        let mut t = [[0.0; R]; M];
        for j in 0..n {
            let (u, g, dj) = (&self.u[j], &self.g[j], self.diag[j]);
            for (b, t) in bs.iter_mut().zip(&mut t) {
                let y = (b[j] - dot(u, t)) / dj;
                b[j] = y;
                for k in 0..R {
                    t[k] += g[k] * y;
                }
            }
        }
        let mut v = [[0.0; R]; M];
        for l in (0..n).rev() {
            let (u, g, dl) = (&self.u[l], &self.g[l], self.diag[l]);
            for (b, v) in bs.iter_mut().zip(&mut v) {
                let x = (b[l] - dot(g, v)) / dl;
                b[l] = x;
                for k in 0..R {
                    v[k] += u[k] * x;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_a_dense_solve() {
        let mut rng = fastrand::Rng::with_seed(3);
        for n in [1usize, 2, 5, 40, 200] {
            let u: Vec<[f64; 3]> = (0..n).map(|_| [rng.f64(), rng.f64(), rng.f64()]).collect();
            let d: Vec<f64> = (0..n).map(|_| 1.0 + rng.f64()).collect();
            // A = D + sym(u u^T) is SPD; w = u.
            let mut a = vec![0.0; n * n];
            for j in 0..n {
                for l in 0..n {
                    a[j * n + l] = dot(&u[j], &u[l]) + if j == l { d[j] } else { 0.0 };
                }
            }
            let mut f = SemiseparableCholesky::<3>::default();
            f.factor(&d, &u, &u).unwrap();
            let x: Vec<f64> = (0..n).map(|_| rng.f64() - 0.5).collect();
            let mut b: Vec<f64> = (0..n)
                .map(|j| (0..n).map(|l| a[j * n + l] * x[l]).sum())
                .collect();
            f.solve(&mut b);
            for (p, q) in b.iter().zip(&x) {
                assert!((p - q).abs() < 1e-10, "{p} {q}");
            }
        }
    }
}

//! Jacobi-preconditioned conjugate gradients against an operator interface, so that the same
//! solver runs serial or distributed: the operator does its own halo exchange, and `dot` is a
//! global reduction.

/// A symmetric positive definite operator on the owned entries of a rank.
pub trait Operator {
    /// Number of owned entries.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `y = A x` on owned entries.
    fn apply(&mut self, x: &[f64], y: &mut [f64]);
    /// Global dot product of two owned vectors.
    fn dot(&self, a: &[f64], b: &[f64]) -> f64;
}

/// Outcome of a solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgResult {
    pub iterations: usize,
    /// Final `||r|| / ||b||`.
    pub relative_residual: f64,
    pub converged: bool,
}

/// Reusable work vectors (no allocation per solve once sized).
#[derive(Default, Debug)]
pub struct CgWork {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

/// Solves `A x = b` from the initial guess in `x` to `||r|| <= tol ||b||`.
pub fn pcg<O: Operator>(
    op: &mut O,
    inv_diag: &[f64],
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iterations: usize,
    w: &mut CgWork,
) -> CgResult {
    let n = op.len();
    for v in [&mut w.r, &mut w.z, &mut w.p, &mut w.q] {
        v.resize(n, 0.0);
    }
    let bnorm = op.dot(b, b).sqrt();
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return CgResult {
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
    }
    op.apply(x, &mut w.q);
    for i in 0..n {
        w.r[i] = b[i] - w.q[i];
        w.z[i] = inv_diag[i] * w.r[i];
        w.p[i] = w.z[i];
    }
    let mut rz = op.dot(&w.r, &w.z);
    let mut rel = op.dot(&w.r, &w.r).sqrt() / bnorm;
    let mut it = 0;
    while rel > tol && it < max_iterations {
        op.apply(&w.p, &mut w.q);
        let pq = op.dot(&w.p, &w.q);
        let alpha = rz / pq;
        for i in 0..n {
            x[i] += alpha * w.p[i];
            w.r[i] -= alpha * w.q[i];
            w.z[i] = inv_diag[i] * w.r[i];
        }
        let rz_new = op.dot(&w.r, &w.z);
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            w.p[i] = w.z[i] + beta * w.p[i];
        }
        rel = op.dot(&w.r, &w.r).sqrt() / bnorm;
        it += 1;
    }
    CgResult {
        iterations: it,
        relative_residual: rel,
        converged: rel <= tol,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1-D Laplacian with Dirichlet ends, tridiagonal [-1, 2, -1].
    struct Lap(usize);
    impl Operator for Lap {
        fn len(&self) -> usize {
            self.0
        }
        fn apply(&mut self, x: &[f64], y: &mut [f64]) {
            for i in 0..self.0 {
                let l = if i > 0 { x[i - 1] } else { 0.0 };
                let r = if i + 1 < self.0 { x[i + 1] } else { 0.0 };
                y[i] = 2.0 * x[i] - l - r;
            }
        }
        fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
            a.iter().zip(b).map(|(a, b)| a * b).sum()
        }
    }

    #[test]
    fn solves_laplacian() {
        let n = 50;
        let mut op = Lap(n);
        // exact solution x_i = i+1 gives b = 0 except b_{n-1} = n + 1
        let mut b = vec![0.0; n];
        b[n - 1] = (n + 1) as f64;
        let mut x = vec![0.0; n];
        let res = pcg(
            &mut op,
            &vec![0.5; n],
            &b,
            &mut x,
            1e-12,
            1000,
            &mut CgWork::default(),
        );
        assert!(res.converged);
        assert!(res.iterations <= n + 1);
        for (i, v) in x.iter().enumerate() {
            assert!((v - (i + 1) as f64).abs() < 1e-9);
        }
    }
}

//! Anderson acceleration of the damage passes' fixed point (`mechanics.damage_acceleration`).
//!
//! At one load level the Newton equilibrium (`newton::settle_damage`) iterates a fixed point
//! of the joint damage: a pass solves the equilibrium at frozen damage `x`, the joint law then
//! gives `G(x) = max(x, D(u(x)))` from the converged positions. Plain passes take
//! `x <- G(x)`: the damage grows monotonically towards the smallest fixed point, and near it
//! contracts slowly (by ~0.8-0.97 per pass, measured in BENCHMARKS.md). Anderson acceleration
//! (type II, Walker and Ni 2011; used on the alternating minimisation of phase-field fracture
//! by Storvik et al. 2021) mixes the last `DEPTH` passes: with `f = G(x) - x`,
//! `gamma = argmin |f_k - dF gamma|_2` over the differences of the residuals, and
//! `x_{k+1} = G(x_k) - dG gamma`. Safeguards keep the plain passes' character: per unbroken
//! joint the mixed damage stays in `[G(x_k), G(x_k) + REACH f_k]` (monotone, no healing, a
//! joint that did not grow is not moved, and the extrapolation of a contracting joint reaches
//! at most a contraction rate of `REACH / (1 + REACH)`) and below `CAP` (breakage is left to
//! the law); a pass that broke a joint, or whose largest growth exceeds the last pass's,
//! starts the history afresh. The settle test is the plain one, on `G(x) - x`.
//!
//! What it changes (measured, BENCHMARKS.md): 30-70% fewer passes; the fixed point reached is
//! a neighbour of the plain passes' one, not the same (softening equilibria are not unique,
//! and an overshoot of the mixing is kept by irreversibility): on the softening test plate
//! the total damage lands within 1% of the plain passes' at a tight tolerance; the main scene
//! at 1,382 triangles and the cooled wellbore at 2,942 broke the same joints, the main scene at
//! 358 triangles one more (28 against 27). Off by default.
//!
//! Dot products are over owned joints (one global reduction of a few numbers); the mixing
//! coefficients are then the same on every rank, and every rank applies them to its owned
//! and ghost joints alike, so shared joints keep one damage. Memory: `2 DEPTH + 2` vectors of
//! the joint count. Cost per pass: O(DEPTH * joints), beside a Newton solve.

use crate::comm::Comm;
use nalgebra::{DMatrix, DVector};
use std::collections::VecDeque;

/// Passes mixed (the history's length).
pub const DEPTH: usize = 4;

/// Largest damage the mixing may give a joint: the breakage itself is left to the law.
const CAP: f64 = 0.999;

/// Largest mixed move of a joint's damage beyond the law's, in units of its last growth.
const REACH: f64 = 20.0;

/// The mixing's state over the passes of one load level.
pub struct DamageMixing {
    /// The last pass's `G(x)` and residual `f = G(x) - x`.
    last: Option<(Vec<f64>, Vec<f64>)>,
    /// Differences of consecutive residuals and of consecutive `G(x)`, newest last.
    d_f: VecDeque<Vec<f64>>,
    d_g: VecDeque<Vec<f64>>,
}

impl Default for DamageMixing {
    fn default() -> Self {
        Self::new()
    }
}

impl DamageMixing {
    /// An empty history.
    pub fn new() -> Self {
        DamageMixing {
            last: None,
            d_f: VecDeque::new(),
            d_g: VecDeque::new(),
        }
    }

    /// Forgets the passes so far (after a breakage).
    pub fn reset(&mut self) {
        self.last = None;
        self.d_f.clear();
        self.d_g.clear();
    }

    /// The damage for the next pass (collective): `x` the damage the pass was solved with,
    /// `g` the law's damage from its equilibrium, `broken` the joints broken for good, `owned`
    /// the joints whose first triangle this rank owns (the dot products' terms). None while
    /// the history holds a single pass (the next pass takes `g`).
    pub fn mix(
        &mut self,
        comm: &Comm,
        (x, g): (&[f64], &[f64]),
        broken: &[bool],
        owned: &[bool],
    ) -> Option<Vec<f64>> {
        let f: Vec<f64> = g.iter().zip(x).map(|(a, b)| a - b).collect();
        let (g_last, f_last) = self.last.replace((g.to_vec(), f.clone()))?;
        self.d_f
            .push_back(f.iter().zip(&f_last).map(|(a, b)| a - b).collect());
        self.d_g
            .push_back(g.iter().zip(&g_last).map(|(a, b)| a - b).collect());
        if self.d_f.len() > DEPTH {
            self.d_f.pop_front();
            self.d_g.pop_front();
        }
        let m = self.d_f.len();
        // the normal equations' entries (upper triangle) and right-hand side, one reduction
        let mut dots = vec![0.0; m * (m + 1) / 2 + m];
        let dot = |a: &[f64], b: &[f64]| -> f64 {
            a.iter()
                .zip(b)
                .zip(owned)
                .filter(|(_, &o)| o)
                .map(|((u, v), _)| u * v)
                .sum()
        };
        let mut k = 0;
        for i in 0..m {
            for j in i..m {
                dots[k] = dot(&self.d_f[i], &self.d_f[j]);
                k += 1;
            }
        }
        for i in 0..m {
            dots[k + i] = dot(&self.d_f[i], &f);
        }
        comm.sum_slice(&mut dots);
        let mut a = DMatrix::<f64>::zeros(m, m);
        let mut k = 0;
        for i in 0..m {
            for j in i..m {
                a[(i, j)] = dots[k];
                a[(j, i)] = dots[k];
                k += 1;
            }
        }
        let b = DVector::from_column_slice(&dots[k..k + m]);
        let scale = (0..m).map(|i| a[(i, i)]).fold(0.0f64, f64::max);
        if scale <= 0.0 || !scale.is_finite() {
            return None;
        }
        // least squares by the pseudo-inverse (drops directions the history repeats)
        let gamma = a.svd(true, true).solve(&b, 1e-12 * scale).ok()?;
        let mut next = g.to_vec();
        for (i, dg) in self.d_g.iter().enumerate() {
            let c = gamma[i];
            for (v, d) in next.iter_mut().zip(dg) {
                *v -= c * d;
            }
        }
        for (j, v) in next.iter_mut().enumerate() {
            let reach = (g[j] + REACH * (g[j] - x[j]).max(0.0)).min(CAP);
            *v = if broken[j] || reach <= g[j] {
                g[j]
            } else {
                v.clamp(g[j], reach)
            };
        }
        Some(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A coupled, monotone contraction like the damage passes' (`G(x) = max(x, T + A (x -
    /// T))`, rates 0.8-0.97): the plain iteration settles (no growth above 1e-6) in 94 passes,
    /// the mixed one in a few, and its fixed point is a neighbour (an overshoot is kept by the
    /// max, as irreversibility keeps it).
    #[test]
    fn mixing_settles_a_slow_coupled_contraction_in_few_passes() {
        let comm = Comm::Serial;
        let n = 6;
        let rho = [0.97, 0.9, 0.8, 0.95, 0.85, 0.93];
        let target = [0.3, 0.5, 0.1, 0.4, 0.2, 0.6];
        let w = |i: usize, j: usize| 1.0 + ((i * 7 + j * 3) % 5) as f64;
        let map = |x: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    let row: f64 = (0..n).map(|j| w(i, j)).sum();
                    let ax: f64 = (0..n).map(|j| w(i, j) * (x[j] - target[j])).sum();
                    x[i].max(target[i] + rho[i] * ax / row)
                })
                .collect()
        };
        let settle = |mixing: Option<&mut DamageMixing>| {
            let mut mixing = mixing;
            let mut x = vec![0.0; n];
            for pass in 1..1000 {
                let g = map(&x);
                if (0..n).all(|i| g[i] - x[i] < 1e-6) {
                    return (pass, x);
                }
                let next = mixing
                    .as_deref_mut()
                    .and_then(|m| m.mix(&comm, (&x, &g), &vec![false; n], &vec![true; n]));
                x = next.unwrap_or(g);
            }
            panic!("no settling in 1000 passes");
        };
        let err = |x: &[f64]| (0..n).map(|i| (x[i] - target[i]).abs()).fold(0.0, f64::max);
        let (plain, xp) = settle(None);
        let mut m = DamageMixing::new();
        let (mixed, xm) = settle(Some(&mut m));
        assert!(plain > 80, "{plain} plain passes");
        assert!(err(&xp) < 1e-4, "plain error {}", err(&xp));
        assert!(
            3 * mixed < plain,
            "{mixed} mixed passes against {plain} plain"
        );
        assert!(err(&xm) < 0.03, "mixed error {}", err(&xm));
    }

    /// The mixed damage stays between the law's and its reach, below the cap; a joint that
    /// did not grow and a broken joint keep the law's value.
    #[test]
    fn mixing_is_monotone_and_bounded() {
        let comm = Comm::Serial;
        let mut mixing = DamageMixing::new();
        // a growing joint 0, one that settled (1), a broken one (2), one near breakage (3)
        let x1 = [0.2, 0.3, 0.5, 0.9];
        let g1 = [0.3, 0.3, 1.0, 0.95];
        assert!(mixing
            .mix(&comm, (&x1, &g1), &[false, false, true, false], &[true; 4])
            .is_none());
        let x2 = g1;
        let g2 = [0.35, 0.3, 1.0, 0.99];
        let next = mixing
            .mix(&comm, (&x2, &g2), &[false, false, true, false], &[true; 4])
            .expect("two passes mix");
        assert!(
            next[0] >= 0.35 && next[0] <= 0.35 + REACH * 0.05,
            "{next:?}"
        );
        assert_eq!(next[1], 0.3);
        assert_eq!(next[2], 1.0);
        assert!(next[3] >= 0.99 && next[3] <= CAP, "{next:?}");
    }
}

//! Thermal stress in a hollow cylinder with free surfaces (reference sheet 2.4, Timoshenko):
//! the integral form for any radial temperature, the closed forms of the two steady log
//! profiles (inner hot, outer hot) and the boundary temperature at which the tensile hoop
//! stress reaches a strength.
//!
//! Temperatures are rises above the stress-free temperature. `m` is the thermal modulus:
//! `alpha E` in plane stress, `alpha E / (1 - nu)` in plane strain.

use crate::mechanics::material::PlaneMode;

/// The thermal modulus `alpha E` (plane stress) or `alpha E / (1 - nu)` (plane strain).
pub fn thermal_modulus(young: f64, poisson: f64, alpha: f64, plane: PlaneMode) -> f64 {
    match plane {
        PlaneMode::Stress => alpha * young,
        PlaneMode::Strain => alpha * young / (1.0 - poisson),
    }
}

/// `int_a^r T(s) s ds` by composite 8-point Gauss-Legendre on `n` equal intervals.
fn moment(temp: &dyn Fn(f64) -> f64, a: f64, r: f64, n: usize) -> f64 {
    const X: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let dl = (r - a) / n as f64;
    let mut s = 0.0;
    for i in 0..n {
        let c = a + (i as f64 + 0.5) * dl;
        for (x, w) in X.iter().zip(W) {
            for sign in [-1.0, 1.0] {
                let p = c + sign * x * 0.5 * dl;
                s += w * 0.5 * dl * temp(p) * p;
            }
        }
    }
    s
}

/// Sheet 2.4, integral form: `(sigma_r, sigma_theta)` at radius `r` for any radial temperature
/// rise `temp(r)`, free surfaces at `a` and `b`:
/// `sigma_r = m [ (r^2 - a^2)/((b^2 - a^2) r^2) I(b) - I(r)/r^2 ]`,
/// `sigma_theta = m [ (r^2 + a^2)/((b^2 - a^2) r^2) I(b) + I(r)/r^2 - T(r) ]`,
/// `I(r) = int_a^r T(s) s ds` (integrated numerically).
pub fn stress_integral(r: f64, a: f64, b: f64, m: f64, temp: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let ib = moment(temp, a, b, 400);
    let ir = moment(temp, a, r, 400);
    let d = (b * b - a * a) * r * r;
    (
        m * ((r * r - a * a) / d * ib - ir / (r * r)),
        m * ((r * r + a * a) / d * ib + ir / (r * r) - temp(r)),
    )
}

/// Steady profile heated inside, `T = ti ln(b/r) / ln(b/a)` (outer surface at the stress-free
/// temperature), closed form (sheet 2.4): with `k = m ti / (2 ln(b/a))`,
/// `sigma_r = k [ -ln(b/r) - a^2/(b^2-a^2) (1 - b^2/r^2) ln(b/a) ]`,
/// `sigma_theta = k [ 1 - ln(b/r) - a^2/(b^2-a^2) (1 + b^2/r^2) ln(b/a) ]`.
pub fn inner_hot(r: f64, a: f64, b: f64, m: f64, ti: f64) -> (f64, f64) {
    let l = (b / a).ln();
    let k = m * ti / (2.0 * l);
    let c = a * a / (b * b - a * a) * l;
    let q = b * b / (r * r);
    (
        k * (-(b / r).ln() - c * (1.0 - q)),
        k * (1.0 - (b / r).ln() - c * (1.0 + q)),
    )
}

/// Steady profile heated outside, `T = to ln(r/a) / ln(b/a)` (inner surface at the stress-free
/// temperature). Since `ln(r/a) = ln(b/a) - ln(b/r)`, `T = to - to ln(b/r)/ln(b/a)`: a uniform
/// rise (no stress in a free cylinder) minus the inner-hot profile of `ti = to`, so with
/// `k = m to / (2 ln(b/a))`:
/// `sigma_r = k [ ln(b/r) + a^2/(b^2-a^2) (1 - b^2/r^2) ln(b/a) ]`,
/// `sigma_theta = k [ ln(b/r) - 1 + a^2/(b^2-a^2) (1 + b^2/r^2) ln(b/a) ]`;
/// at the inner surface `sigma_theta(a) = k [ 2 b^2/(b^2-a^2) ln(b/a) - 1 ]` (tension).
pub fn outer_hot(r: f64, a: f64, b: f64, m: f64, to: f64) -> (f64, f64) {
    let l = (b / a).ln();
    let k = m * to / (2.0 * l);
    let c = a * a / (b * b - a * a) * l;
    let q = b * b / (r * r);
    (
        k * ((b / r).ln() + c * (1.0 - q)),
        k * ((b / r).ln() - 1.0 + c * (1.0 + q)),
    )
}

/// The surface temperature rise at which the tensile hoop stress of the steady profile reaches
/// `strength`: heated inside, at the outer surface `r = b`; heated outside, at the inner surface
/// `r = a` (the stresses are linear in the temperature).
pub fn cracking_temperature(heated_inside: bool, a: f64, b: f64, m: f64, strength: f64) -> f64 {
    let per_kelvin = if heated_inside {
        inner_hot(b, a, b, m, 1.0).1
    } else {
        outer_hot(a, a, b, m, 1.0).1
    };
    strength / per_kelvin
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: f64 = 0.05;
    const B: f64 = 0.1;

    fn m_sheet() -> f64 {
        thermal_modulus(50e9, 0.25, 1e-5, PlaneMode::Strain)
    }

    #[test]
    fn sheet_values() {
        // reference sheet 2.4: -40.80 MPa at r = a, +25.87 MPa at r = b (plane strain)
        let m = m_sheet();
        let (ra, ta) = inner_hot(A, A, B, m, 100.0);
        let (rb, tb) = inner_hot(B, A, B, m, 100.0);
        assert!((ta / 1e6 + 40.80).abs() < 0.005, "{}", ta / 1e6);
        assert!((tb / 1e6 - 25.87).abs() < 0.005, "{}", tb / 1e6);
        assert!(ra.abs() < 1e-6 && rb.abs() < 1e-6, "{ra} {rb}");
        // outer hot: the same magnitudes with opposite signs
        let (_, oa) = outer_hot(A, A, B, m, 100.0);
        let (_, ob) = outer_hot(B, A, B, m, 100.0);
        assert!((oa / 1e6 - 40.80).abs() < 0.005 && (ob / 1e6 + 25.87).abs() < 0.005);
        // plane stress: alpha E instead of alpha E / (1 - nu)
        let ms = thermal_modulus(50e9, 0.25, 1e-5, PlaneMode::Stress);
        assert!((ms / m - 0.75).abs() < 1e-15);
    }

    #[test]
    fn closed_forms_match_the_integral_form() {
        let m = m_sheet();
        let l = (B / A).ln();
        let tin = |r: f64| 100.0 * (B / r).ln() / l;
        let tout = |r: f64| 70.0 * (r / A).ln() / l;
        for i in 0..=20 {
            let r = A + (B - A) * i as f64 / 20.0;
            let (ri, ti) = inner_hot(r, A, B, m, 100.0);
            let (rn, tn) = stress_integral(r, A, B, m, &tin);
            assert!((ri - rn).abs() < 1e-6 * 4e7 && (ti - tn).abs() < 1e-6 * 4e7);
            let (ro, to) = outer_hot(r, A, B, m, 70.0);
            let (rn, tn) = stress_integral(r, A, B, m, &tout);
            assert!(
                (ro - rn).abs() < 1e-6 * 4e7 && (to - tn).abs() < 1e-6 * 4e7,
                "r = {r}: {ro} {rn} / {to} {tn}"
            );
        }
        // the inner-surface formula of the outer-hot case
        let k = m * 70.0 / (2.0 * l);
        let sa = k * (2.0 * B * B / (B * B - A * A) * l - 1.0);
        assert!((outer_hot(A, A, B, m, 70.0).1 - sa).abs() < 1e-6);
    }

    #[test]
    fn equilibrium_and_free_surfaces() {
        // d sigma_r / dr + (sigma_r - sigma_theta) / r = 0, sigma_r(a) = sigma_r(b) = 0
        let m = m_sheet();
        for f in [inner_hot, outer_hot] {
            assert!(f(A, A, B, m, 50.0).0.abs() < 1e-6 && f(B, A, B, m, 50.0).0.abs() < 1e-6);
            for i in 1..10 {
                let r = A + (B - A) * i as f64 / 10.0;
                let d = 1e-7;
                let dsr = (f(r + d, A, B, m, 50.0).0 - f(r - d, A, B, m, 50.0).0) / (2.0 * d);
                let (sr, st) = f(r, A, B, m, 50.0);
                assert!((dsr + (sr - st) / r).abs() < 1e-4 * 4e7 / (B - A), "{r}");
            }
        }
    }

    #[test]
    fn cracking_temperatures() {
        let m = m_sheet();
        // 5 MPa: 100 K x 5 / 25.87 inside-heated, 100 K x 5 / 40.80 outside-heated
        let ti = cracking_temperature(true, A, B, m, 5e6);
        let to = cracking_temperature(false, A, B, m, 5e6);
        assert!((ti - 19.329).abs() < 0.01, "{ti}");
        assert!((to - 12.255).abs() < 0.01, "{to}");
        assert!((inner_hot(B, A, B, m, ti).1 - 5e6).abs() < 1e-3);
        assert!((outer_hot(A, A, B, m, to).1 - 5e6).abs() < 1e-3);
    }
}

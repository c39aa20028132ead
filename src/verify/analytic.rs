//! Closed forms of the verification cases (reference sheet, sections 1 and 2): heat in a
//! strip and an annulus, thermal stress of a uniformly heated body, uniaxial stress, and
//! (re-exported) Timoshenko's hollow cylinder; the observed order of convergence.

pub use super::mech_cylinder::analytic::{inner_hot, thermal_modulus};
use crate::mechanics::material::PlaneMode;
use crate::thermal::{BoundaryCondition, TimeFunction};
use std::f64::consts::PI;

/// Steady strip: `T1 + (T2 - T1) x / L`.
pub fn strip_steady(x: f64, l: f64, t1: f64, t2: f64) -> f64 {
    t1 + (t2 - t1) * x / l
}

/// Steady annulus: `Ta + (Tb - Ta) ln(r/a) / ln(b/a)`.
pub fn annulus_steady(r: f64, a: f64, b: f64, ta: f64, tb: f64) -> f64 {
    ta + (tb - ta) * (r / a).ln() / (b / a).ln()
}

/// Transient strip, ends held at `t1`, `t2` from t = 0, initial `tinit`, diffusivity `kappa`:
/// `T1 + (T2-T1) x/L + sum b_n sin(n pi x/L) exp(-kappa n^2 pi^2 t/L^2)`,
/// `b_n = 2/(n pi) [(Tinit - T1)(1 - cos n pi) + (T2 - T1) cos n pi]`. Terms are summed until
/// they fall below 1e-16 of the temperature scale (at most 100000).
pub fn strip_transient(x: f64, t: f64, l: f64, kappa: f64, t1: f64, t2: f64, tinit: f64) -> f64 {
    let mut s = t1 + (t2 - t1) * x / l;
    let scale = t1.abs().max(t2.abs()).max(tinit.abs()).max(1e-300);
    for n in 1..=100_000u32 {
        let nf = n as f64;
        let cos = if n % 2 == 0 { 1.0 } else { -1.0 };
        let bn = 2.0 / (nf * PI) * ((tinit - t1) * (1.0 - cos) + (t2 - t1) * cos);
        let decay = (-kappa * nf * nf * PI * PI * t / (l * l)).exp();
        let term = bn * (nf * PI * x / l).sin() * decay;
        s += term;
        if (bn * decay).abs() < 1e-16 * scale {
            break;
        }
    }
    s
}

/// In-plane stress of a fully restrained body heated by `dt` (both in-plane components):
/// `-E alpha dT / (1 - nu)` (plane stress), `-E alpha dT / (1 - 2 nu)` (plane strain).
pub fn restrained_stress(e: f64, nu: f64, alpha: f64, dt: f64, plane: PlaneMode) -> f64 {
    match plane {
        PlaneMode::Stress => -e * alpha * dt / (1.0 - nu),
        PlaneMode::Strain => -e * alpha * dt / (1.0 - 2.0 * nu),
    }
}

/// In-plane strain of a free body heated by `dt`: `alpha dT` (plane stress),
/// `(1 + nu) alpha dT` (plane strain, `eps_zz = 0`).
pub fn free_strain(nu: f64, alpha: f64, dt: f64, plane: PlaneMode) -> f64 {
    match plane {
        PlaneMode::Stress => alpha * dt,
        PlaneMode::Strain => (1.0 + nu) * alpha * dt,
    }
}

/// The in-plane modulus of uniaxial stress (`sigma_yy = 0`): `E` (plane stress),
/// `E / (1 - nu^2)` (plane strain).
pub fn uniaxial_modulus(e: f64, nu: f64, plane: PlaneMode) -> f64 {
    match plane {
        PlaneMode::Stress => e,
        PlaneMode::Strain => e / (1.0 - nu * nu),
    }
}

/// The in-plane Poisson ratio of uniaxial stress, `-eps_yy / eps_xx`: `nu` (plane
/// stress), `nu / (1 - nu)` (plane strain).
pub fn uniaxial_poisson(nu: f64, plane: PlaneMode) -> f64 {
    match plane {
        PlaneMode::Stress => nu,
        PlaneMode::Strain => nu / (1.0 - nu),
    }
}

/// The steady linear profile `T = a + b x` of a strip of length `l` and conductivity `k`
/// with a fixed temperature, flux (into the body) or convection at each end.
pub fn linear_profile(
    left: BoundaryCondition,
    right: BoundaryCondition,
    l: f64,
    k: f64,
) -> Option<(f64, f64)> {
    // each end gives one row of [ca, cb] . [a, b] = r
    let row = |c: BoundaryCondition, x: f64, outward: f64| -> Option<[f64; 3]> {
        Some(match c {
            BoundaryCondition::Temperature(TimeFunction::Constant(t)) => [1.0, x, t],
            // heat in = -(-k T') . n = k b n
            BoundaryCondition::Flux(q) => [0.0, k * outward, q],
            // k b n = h (T_inf - a - b x)
            BoundaryCondition::Convection { h, ambient } => [h, k * outward + h * x, h * ambient],
            _ => return None,
        })
    };
    let (r0, r1) = (row(left, 0.0, -1.0)?, row(right, l, 1.0)?);
    let det = r0[0] * r1[1] - r0[1] * r1[0];
    if det.abs() < 1e-300 {
        return None;
    }
    Some((
        (r0[2] * r1[1] - r0[1] * r1[2]) / det,
        (r0[0] * r1[2] - r0[2] * r1[0]) / det,
    ))
}

/// Observed order of convergence: least-squares slope of log(error) against log(h).
pub fn observed_order(h: &[f64], e: &[f64]) -> f64 {
    let n = h.len() as f64;
    let lx: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = e.iter().map(|v| v.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transient_strip_limits() {
        // long times: the steady line; t = 0: the initial value inside
        let v = strip_transient(0.3, 1e6, 1.0, 1.0, 100.0, 0.0, 0.0);
        assert!((v - 70.0).abs() < 1e-9);
        let v0 = strip_transient(0.5, 1e-7, 1.0, 1.0, 100.0, 0.0, 20.0);
        assert!((v0 - 20.0).abs() < 1e-3, "{v0}");
    }

    #[test]
    fn order_of_a_power_law() {
        let h = [0.1, 0.05, 0.025];
        let e: Vec<f64> = h.iter().map(|x: &f64| 3.0 * x.powi(2)).collect();
        assert!((observed_order(&h, &e) - 2.0).abs() < 1e-12);
        assert!((annulus_steady(0.05, 0.05, 0.1, 100.0, 0.0) - 100.0).abs() < 1e-12);
        assert!((strip_steady(0.25, 1.0, 4.0, 0.0) - 3.0).abs() < 1e-15);
    }

    const E: f64 = 50e9;
    const NU: f64 = 0.25;
    const A: f64 = 1e-5;

    /// Plane strain in-plane law `s = lambda tr(e) I + 2 mu e - 3 K alpha dT I`.
    fn plane_strain_stress(exx: f64, eyy: f64, dt: f64) -> [f64; 2] {
        let lam = E * NU / ((1.0 + NU) * (1.0 - 2.0 * NU));
        let mu = E / (2.0 * (1.0 + NU));
        let k = E / (3.0 * (1.0 - 2.0 * NU));
        let tr = exx + eyy;
        [
            lam * tr + 2.0 * mu * exx - 3.0 * k * A * dt,
            lam * tr + 2.0 * mu * eyy - 3.0 * k * A * dt,
        ]
    }

    /// Plane stress law with `K* = E / (3 (1 - nu))` (the sheet's FLAC form).
    fn plane_stress_stress(exx: f64, eyy: f64, dt: f64) -> [f64; 2] {
        let c = E / (1.0 - NU * NU);
        let ks = E / (3.0 * (1.0 - NU));
        [
            c * (exx + NU * eyy) - 3.0 * ks * A * dt,
            c * (eyy + NU * exx) - 3.0 * ks * A * dt,
        ]
    }

    #[test]
    fn restrained_matches_the_constitutive_law_at_zero_strain() {
        let dt = 100.0;
        let s = plane_stress_stress(0.0, 0.0, dt);
        let r = restrained_stress(E, NU, A, dt, PlaneMode::Stress);
        assert!((s[0] - r).abs() < 1e-6 * r.abs() && (s[1] - r).abs() < 1e-6 * r.abs());
        let s = plane_strain_stress(0.0, 0.0, dt);
        let r = restrained_stress(E, NU, A, dt, PlaneMode::Strain);
        assert!((s[0] - r).abs() < 1e-6 * r.abs() && (s[1] - r).abs() < 1e-6 * r.abs());
        // the sheet's example numbers: -66.7 MPa (stress), -100 MPa (strain)
        assert!((restrained_stress(E, NU, A, dt, PlaneMode::Stress) + 66.6667e6).abs() < 1e3);
        assert!((restrained_stress(E, NU, A, dt, PlaneMode::Strain) + 100e6).abs() < 1e-3);
    }

    #[test]
    fn free_strain_is_stress_free() {
        let dt = 100.0;
        let e = free_strain(NU, A, dt, PlaneMode::Stress);
        let s = plane_stress_stress(e, e, dt);
        assert!(s[0].abs() < 1e-6 && s[1].abs() < 1e-6);
        let e = free_strain(NU, A, dt, PlaneMode::Strain);
        let s = plane_strain_stress(e, e, dt);
        assert!(s[0].abs() < 1e-6 && s[1].abs() < 1e-6);
    }

    #[test]
    fn uniaxial_stress_state() {
        let sx = 10e6;
        for plane in [PlaneMode::Stress, PlaneMode::Strain] {
            let exx = sx / uniaxial_modulus(E, NU, plane);
            let eyy = -uniaxial_poisson(NU, plane) * exx;
            let s = match plane {
                PlaneMode::Stress => plane_stress_stress(exx, eyy, 0.0),
                PlaneMode::Strain => plane_strain_stress(exx, eyy, 0.0),
            };
            assert!((s[0] - sx).abs() < 1e-6 * sx, "{plane:?} {s:?}");
            assert!(s[1].abs() < 1e-6 * sx, "{plane:?} {s:?}");
        }
    }
}

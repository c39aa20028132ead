//! Analytic solutions of the verification cases (reference sheet, section 2).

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
}

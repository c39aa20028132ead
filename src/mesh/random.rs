//! Seeded random numbers for the stochastic geometry of the mesh generators (grain seeds,
//! fracture sets): a splitmix64 stream and the few distributions they draw from (uniform,
//! Poisson counts, von Mises angles, truncated power-law lengths). No crates, the same numbers
//! on every machine and rank for the same seed. Nothing here knows about meshes.

use std::f64::consts::PI;

/// splitmix64 (Steele, Lea & Flood 2014): a 64-bit state, one multiply-xorshift per draw.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A stream for `seed`; `stream` separates independent streams of one seed (set number).
    pub fn new(seed: u64, stream: u64) -> Rng {
        let mut r = Rng(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
        r.next_u64();
        r
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1) (never 0 or 1: safe under `ln`).
    pub fn open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Uniform in (a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.open01()
    }

    /// Uniform integer in [0, n) (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.open01() * n as f64) as usize).min(n - 1)
    }

    /// A Poisson count of mean `lambda` (>= 0): unit-rate exponential gaps counted up to
    /// `lambda` (exact; time in proportion to `lambda`).
    pub fn poisson(&mut self, lambda: f64) -> usize {
        let mut n = 0;
        let mut t = -self.open01().ln();
        while t <= lambda {
            n += 1;
            t -= self.open01().ln();
        }
        n
    }

    /// An angle (rad) of the von Mises distribution (the circle's Fisher distribution) of mean
    /// `mu` and concentration `kappa` >= 0: Best & Fisher (1979), Appl. Stat. 28, 152-157.
    /// `kappa` = 0 is uniform; above 1e6 the normal limit of variance `1 / kappa`.
    pub fn von_mises(&mut self, mu: f64, kappa: f64) -> f64 {
        if kappa < 1e-8 {
            return mu + self.uniform(-PI, PI);
        }
        if kappa > 1e6 {
            let (u1, u2) = (self.open01(), self.open01());
            return mu + (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos() / kappa.sqrt();
        }
        let a = 1.0 + (1.0 + 4.0 * kappa * kappa).sqrt();
        let b = (a - (2.0 * a).sqrt()) / (2.0 * kappa);
        let r = (1.0 + b * b) / (2.0 * b);
        loop {
            let (u1, u2, u3) = (self.open01(), self.open01(), self.open01());
            let z = (PI * u1).cos();
            let f = (1.0 + r * z) / (r + z);
            let c = kappa * (r - f);
            if c * (2.0 - c) - u2 > 0.0 || (c / u2).ln() + 1.0 - c >= 0.0 {
                let t = f.clamp(-1.0, 1.0).acos();
                return if u3 > 0.5 { mu + t } else { mu - t };
            }
        }
    }
}

/// The truncated power law of fracture lengths: density `p(l) ~ l^-a` on `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerLaw {
    pub min: f64,
    pub max: f64,
    /// The exponent `a` (> 0; `a` = 1 is log-uniform).
    pub exponent: f64,
}

impl PowerLaw {
    /// A length by inversion of the distribution function.
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        let u = rng.open01();
        let (lo, hi, a) = (self.min, self.max, self.exponent);
        if lo == hi {
            return lo;
        }
        let l = if (a - 1.0).abs() < 1e-12 {
            lo * (hi / lo).powf(u)
        } else {
            let (p, q) = (lo.powf(1.0 - a), hi.powf(1.0 - a));
            (p + u * (q - p)).powf(1.0 / (1.0 - a))
        };
        l.clamp(lo, hi)
    }

    /// The mean length, `int l p(l) dl`.
    pub fn mean(&self) -> f64 {
        let (lo, hi, a) = (self.min, self.max, self.exponent);
        if lo == hi {
            return lo;
        }
        // int_lo^hi l^(k - a) dl
        let moment = |k: f64| {
            let e = k + 1.0 - a;
            if e.abs() < 1e-12 {
                (hi / lo).ln()
            } else {
                (hi.powf(e) - lo.powf(e)) / e
            }
        };
        moment(1.0) / moment(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| Rng::new(7, 0).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(Rng::new(7, 0).next_u64(), Rng::new(7, 1).next_u64());
        assert_ne!(Rng::new(7, 0).next_u64(), Rng::new(8, 0).next_u64());
    }

    #[test]
    fn poisson_mean_and_variance() {
        let mut r = Rng::new(3, 0);
        let n = 20_000;
        let s: Vec<f64> = (0..n).map(|_| r.poisson(12.5) as f64).collect();
        let m = s.iter().sum::<f64>() / n as f64;
        let v = s.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!((m - 12.5).abs() < 0.1, "mean {m}");
        assert!((v - 12.5).abs() < 0.5, "variance {v}");
    }

    #[test]
    fn power_law_mean_matches_quadrature() {
        for a in [0.5, 1.0, 1.5, 2.0, 2.7, 3.0] {
            let p = PowerLaw {
                min: 0.1,
                max: 2.0,
                exponent: a,
            };
            // midpoint rule on a log grid
            let (mut num, mut den) = (0.0, 0.0);
            let k = 200_000;
            for i in 0..k {
                let l0 = 0.1 * 20f64.powf(i as f64 / k as f64);
                let l1 = 0.1 * 20f64.powf((i + 1) as f64 / k as f64);
                let l = 0.5 * (l0 + l1);
                num += l * l.powf(-a) * (l1 - l0);
                den += l.powf(-a) * (l1 - l0);
            }
            assert!(
                (p.mean() - num / den).abs() < 1e-6 * p.mean(),
                "a = {a}: {} vs {}",
                p.mean(),
                num / den
            );
        }
    }
}

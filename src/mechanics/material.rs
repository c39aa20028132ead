//! Material data of the mechanical part: the linear elastic, thermally expanding rock of the
//! constant-strain triangles (`ElasticMaterial`, reduced to the 2-D constants of one
//! `PlaneMode` by `ElasticMaterial::constants`) and the Munjiza/Yan joint (`JointMaterial`).
//!
//! Thermal stress follows the FLAC form used by Yan & Zheng (2017): `sigma_th = -3 K* alpha dT I`
//! with `K* = K` in plane strain and `K* = E / (3 (1 - nu))` in plane stress (reference sheet,
//! section 1). `Assignment` maps elements to materials (one for all, or a table and an index per
//! element) without copying the constants per element.
//!
//! All quantities are SI and per unit thickness (2-D): stresses and moduli in Pa, densities in
//! kg/m^3, fracture energies in J/m^2, angles in radians.

/// 2-D reduction of the 3-D elastic body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlaneMode {
    /// Thin plate, `sigma_zz = 0`.
    Stress,
    /// Long body, `eps_zz = 0`.
    Strain,
}

/// Isotropic linear elastic, thermally expanding solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticMaterial {
    /// Young's modulus E (Pa), > 0.
    pub young: f64,
    /// Poisson's ratio nu, in (-1, 0.5).
    pub poisson: f64,
    /// Mass density rho (kg/m^3), > 0.
    pub density: f64,
    /// Linear thermal expansion coefficient alpha (1/K), any finite value.
    pub expansion: f64,
}

impl ElasticMaterial {
    /// Checks the properties; the error names the offending one.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.young.is_finite() && self.young > 0.0) {
            return Err(format!(
                "Young's modulus must be positive and finite, got {}",
                self.young
            ));
        }
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(format!(
                "Poisson's ratio must lie in (-1, 0.5), got {}",
                self.poisson
            ));
        }
        if !(self.density.is_finite() && self.density > 0.0) {
            return Err(format!(
                "density must be positive and finite, got {}",
                self.density
            ));
        }
        if !self.expansion.is_finite() {
            return Err(format!(
                "thermal expansion coefficient must be finite, got {}",
                self.expansion
            ));
        }
        Ok(())
    }

    /// Shear modulus `G = mu = E / (2 (1 + nu))`.
    pub fn shear_modulus(&self) -> f64 {
        self.young / (2.0 * (1.0 + self.poisson))
    }

    /// 3-D Lamé constant `lambda = E nu / ((1 + nu) (1 - 2 nu))`.
    pub fn lame_lambda(&self) -> f64 {
        self.young * self.poisson / ((1.0 + self.poisson) * (1.0 - 2.0 * self.poisson))
    }

    /// 3-D bulk modulus `K = E / (3 (1 - 2 nu))`.
    pub fn bulk_modulus(&self) -> f64 {
        self.young / (3.0 * (1.0 - 2.0 * self.poisson))
    }

    /// `K*` of the thermal stress: `K` (plane strain), `E / (3 (1 - nu))` (plane stress).
    pub fn thermal_bulk_modulus(&self, mode: PlaneMode) -> f64 {
        match mode {
            PlaneMode::Strain => self.bulk_modulus(),
            PlaneMode::Stress => self.young / (3.0 * (1.0 - self.poisson)),
        }
    }

    /// The 2-D constants for `mode`, after validation.
    pub fn constants(&self, mode: PlaneMode) -> Result<ElasticConstants, String> {
        self.validate()?;
        let mu = self.shear_modulus();
        let lambda = self.lame_lambda();
        let lambda_2d = match mode {
            PlaneMode::Strain => lambda,
            PlaneMode::Stress => 2.0 * lambda * mu / (lambda + 2.0 * mu),
        };
        Ok(ElasticConstants {
            mode,
            young: self.young,
            poisson: self.poisson,
            density: self.density,
            lambda_2d,
            mu,
            lambda_3d: lambda,
            beta: 3.0 * self.thermal_bulk_modulus(mode) * self.expansion,
        })
    }
}

/// The in-plane constants the triangle kernels use (from `ElasticMaterial::constants`).
///
/// In-plane stress of an in-plane strain `eps`: `sigma = lambda_2d tr(eps) I + 2 mu eps
/// - beta dT I`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticConstants {
    pub mode: PlaneMode,
    pub young: f64,
    pub poisson: f64,
    pub density: f64,
    /// In-plane Lamé constant: `lambda` (plane strain), `2 lambda mu / (lambda + 2 mu)` (plane
    /// stress).
    pub lambda_2d: f64,
    /// Shear modulus.
    pub mu: f64,
    /// 3-D Lamé constant (out-of-plane stress in plane strain).
    pub lambda_3d: f64,
    /// Thermal stress per kelvin, `3 K* alpha` (Pa/K).
    pub beta: f64,
}

impl ElasticConstants {
    /// P-wave (constrained) modulus of the 2-D body, `lambda_2d + 2 mu`: `E / (1 - nu^2)` in
    /// plane stress, `E (1 - nu) / ((1 + nu) (1 - 2 nu))` in plane strain. This is the `E_eff` of
    /// the time step estimate.
    pub fn wave_modulus(&self) -> f64 {
        self.lambda_2d + 2.0 * self.mu
    }

    /// Isotropic in-plane strain of free thermal expansion per kelvin (stress-free state):
    /// `alpha` (plane stress), `(1 + nu) alpha` (plane strain).
    pub fn free_thermal_strain(&self) -> f64 {
        self.beta / (2.0 * (self.lambda_2d + self.mu))
    }
}

/// Munjiza/Yan joint (cohesive crack element) properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMaterial {
    /// Normal penalty `p_n` (Pa), > 0; about 10-100 E.
    pub normal_penalty: f64,
    /// Tangential penalty `p_t` (Pa), > 0.
    pub tangential_penalty: f64,
    /// Tensile strength `f_t` (Pa), > 0.
    pub tensile_strength: f64,
    /// Cohesion `c` (Pa), > 0.
    pub cohesion: f64,
    /// Internal friction angle `phi` (rad), in [0, pi/2).
    pub friction_angle: f64,
    /// Mode-I fracture energy `G_I` (J/m^2), > 0.
    pub gf_mode1: f64,
    /// Mode-II fracture energy `G_II` (J/m^2), > 0.
    pub gf_mode2: f64,
}

/// `int_0^1 f(D) dD` of the Munjiza softening curve (reference sheet).
pub const SOFTENING_AREA: f64 = 0.38631;

impl JointMaterial {
    /// Checks the properties; the error names the offending one.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("joint normal penalty", self.normal_penalty),
            ("joint tangential penalty", self.tangential_penalty),
            ("joint tensile strength", self.tensile_strength),
            ("joint cohesion", self.cohesion),
            ("joint mode-I fracture energy", self.gf_mode1),
            ("joint mode-II fracture energy", self.gf_mode2),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be positive and finite, got {v}"));
            }
        }
        let phi = self.friction_angle;
        if !(phi.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&phi)) {
            return Err(format!(
                "joint friction angle must lie in [0, pi/2) rad, got {phi}"
            ));
        }
        Ok(())
    }

    /// Peak opening `o_t = 2 h f_t / p_n` for element size `h`.
    pub fn peak_opening(&self, h: f64) -> f64 {
        2.0 * h * self.tensile_strength / self.normal_penalty
    }

    /// Opening of full breakage in mode I, `o_r = o_t + G_I / (0.38631 f_t)`.
    pub fn residual_opening(&self, h: f64) -> f64 {
        self.peak_opening(h) + self.gf_mode1 / (SOFTENING_AREA * self.tensile_strength)
    }

    /// Shear strength `f_s = c + sigma_n tan(phi)`, `sigma_n` the normal stress positive in
    /// compression (negative values count as zero: no friction in tension).
    pub fn shear_strength(&self, sigma_n: f64) -> f64 {
        if sigma_n > 0.0 {
            self.cohesion + sigma_n * self.friction_angle.tan()
        } else {
            self.cohesion
        }
    }

    /// Peak slip `s_p = 2 h f_s / p_t`.
    pub fn peak_slip(&self, h: f64, fs: f64) -> f64 {
        2.0 * h * fs / self.tangential_penalty
    }

    /// Slip of full breakage in mode II, `s_r = s_p + G_II / (0.38631 f_s)`.
    pub fn residual_slip(&self, h: f64, fs: f64) -> f64 {
        self.peak_slip(h, fs) + self.gf_mode2 / (SOFTENING_AREA * fs)
    }
}

/// Which material each element uses: one for all, or a table plus one index per element.
pub struct Assignment<'a, M> {
    table: &'a [M],
    index: Option<&'a [u32]>,
}

impl<M> Clone for Assignment<'_, M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Assignment<'_, M> {}

impl<'a, M> Assignment<'a, M> {
    /// Every element uses `m`.
    pub fn uniform(m: &'a M) -> Self {
        Assignment {
            table: std::slice::from_ref(m),
            index: None,
        }
    }

    /// Element `e` uses `table[index[e]]`; fails if an index is out of range.
    pub fn indexed(table: &'a [M], index: &'a [u32]) -> Result<Self, String> {
        if let Some((e, &i)) = index
            .iter()
            .enumerate()
            .find(|(_, &i)| i as usize >= table.len())
        {
            return Err(format!(
                "element {e} uses material {i}, but only {} are defined",
                table.len()
            ));
        }
        Ok(Assignment {
            table,
            index: Some(index),
        })
    }

    /// Number of elements covered (`None` when uniform: any number).
    pub fn n_elements(&self) -> Option<usize> {
        self.index.map(|i| i.len())
    }

    /// The material table.
    pub fn table(&self) -> &'a [M] {
        self.table
    }

    /// Material of element `e`.
    #[inline]
    pub fn get(&self, e: usize) -> &'a M {
        match self.index {
            None => &self.table[0],
            Some(i) => &self.table[i[e] as usize],
        }
    }

    /// Panics unless the assignment covers `n` elements.
    pub(crate) fn check_len(&self, n: usize, what: &str) {
        if let Some(l) = self.n_elements() {
            assert_eq!(
                l, n,
                "{what}: material index has {l} entries for {n} elements"
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn granite() -> ElasticMaterial {
        ElasticMaterial {
            young: 50e9,
            poisson: 0.25,
            density: 2700.0,
            expansion: 1e-5,
        }
    }

    #[test]
    fn lame_and_thermal_constants() {
        let m = granite();
        let (e, nu) = (m.young, m.poisson);
        let c = m.constants(PlaneMode::Strain).unwrap();
        assert!((c.mu - 20e9).abs() < 1.0);
        assert!((c.lambda_2d - 20e9).abs() < 1.0);
        assert!((c.beta - e * 1e-5 / (1.0 - 2.0 * nu)).abs() < 1e-6);
        assert!((c.free_thermal_strain() - (1.0 + nu) * 1e-5).abs() < 1e-18);
        let s = m.constants(PlaneMode::Stress).unwrap();
        assert!((s.wave_modulus() - e / (1.0 - nu * nu)).abs() < 1e-3);
        assert!((s.beta - e * 1e-5 / (1.0 - nu)).abs() < 1e-6);
        assert!((s.free_thermal_strain() - 1e-5).abs() < 1e-18);
        // K* in plane stress equals 6 K G / (3 K + 4 G).
        let (k, g) = (m.bulk_modulus(), m.shear_modulus());
        let ks = m.thermal_bulk_modulus(PlaneMode::Stress);
        assert!((ks - 6.0 * k * g / (3.0 * k + 4.0 * g)).abs() < 1e-3);
    }

    #[test]
    fn validation_names_the_property() {
        let mut m = granite();
        m.young = -1.0;
        assert!(m.validate().unwrap_err().contains("Young"));
        let mut m = granite();
        m.poisson = 0.5;
        assert!(m.validate().unwrap_err().contains("Poisson"));
        m.poisson = -1.0;
        assert!(m.validate().unwrap_err().contains("Poisson"));
        let mut m = granite();
        m.density = 0.0;
        assert!(m.validate().unwrap_err().contains("density"));
        let j = JointMaterial {
            normal_penalty: 500e9,
            tangential_penalty: 500e9,
            tensile_strength: 10e6,
            cohesion: 30e6,
            friction_angle: 0.6,
            gf_mode1: 30.0,
            gf_mode2: 150.0,
        };
        assert!(j.validate().is_ok());
        let mut b = j;
        b.gf_mode2 = 0.0;
        assert!(b.validate().unwrap_err().contains("mode-II"));
        let mut b = j;
        b.friction_angle = 2.0;
        assert!(b.validate().unwrap_err().contains("friction"));
        let mut b = j;
        b.normal_penalty = f64::NAN;
        assert!(b.validate().unwrap_err().contains("normal penalty"));
    }

    #[test]
    fn assignment_indexing() {
        let t = [1.0, 2.0];
        let a = Assignment::indexed(&t, &[1, 0, 1]).unwrap();
        assert_eq!(*a.get(0), 2.0);
        assert_eq!(*a.get(1), 1.0);
        assert!(Assignment::indexed(&t, &[2]).is_err());
        let u = Assignment::uniform(&t[0]);
        assert_eq!(*u.get(17), 1.0);
    }
}

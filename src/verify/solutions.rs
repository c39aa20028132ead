//! The registry of closed-form solutions a field case names (`[verify] solution = "..."`):
//! each is built from the run's own scene (geometry, material, conditions), so a run that
//! changes the plane mode or a temperature compares against its own closed form. The formulas
//! are in `analytic` (unit-tested); this file reads their parameters from the scene.
//!
//! | name | field | parameters from the scene |
//! |---|---|---|
//! | `strip_steady` | T linear in x | rectangle width, the left / right conditions (temperature, flux, convection), conductivity |
//! | `annulus_steady` | T in ln r | annulus radii, constant temperatures on inner / outer |
//! | `strip_transient` | T series in x, t | rectangle width, diffusivity, left / right temperatures, initial temperature |
//! | `restrained_heating` | uniform stress -E a dT/(1-nu) or /(1-2nu) | material, initial minus reference temperature, plane |
//! | `free_heating` | zero stress, strain a dT or (1+nu) a dT | the same |
//! | `gravity_column` | syy = -rho g (H - y), sxx = 0 | rectangle height, density, gravity |
//! | `pressure_block` | sxx = -p, syy = 0 | the pressure condition |
//! | `cylinder_thermal_stress` | Timoshenko's steady (sigma_r, sigma_theta) | annulus radii, thermal modulus, inner minus outer temperature |
//! | `uniaxial_bar` | modulus E or E/(1-nu^2), Poisson nu or nu/(1-nu) | material, plane, traction on the loaded end |

use super::analytic as an;
use crate::case::{MeshSource, Scene};
use crate::mechanics::problem::MechanicalCondition;
use crate::mesh::generate::Shape;
use crate::thermal::{BoundaryCondition, TimeFunction};

/// A closed form with its parameters.
#[derive(Clone, Copy, Debug)]
pub enum Solution {
    StripSteady {
        l: f64,
        t1: f64,
        t2: f64,
    },
    AnnulusSteady {
        a: f64,
        b: f64,
        ta: f64,
        tb: f64,
    },
    StripTransient {
        l: f64,
        kappa: f64,
        t1: f64,
        t2: f64,
        tinit: f64,
    },
    /// Uniform heating by `dt`: the restrained stress `s` of both in-plane components, the free
    /// strain `eps`, and the stress scale `E alpha |dT|`.
    Heating {
        restrained: bool,
        dt: f64,
        s: f64,
        eps: f64,
        e_alpha_dt: f64,
    },
    Gravity {
        rho_g: f64,
        height: f64,
    },
    Pressure {
        p: f64,
    },
    Cylinder {
        a: f64,
        b: f64,
        m: f64,
        dt: f64,
    },
    Bar {
        modulus: f64,
        poisson: f64,
        traction: f64,
    },
}

impl Solution {
    /// The solution `name` for `scene`.
    pub fn build(name: &str, scene: &Scene) -> Result<Solution, String> {
        let f = scene.file.display();
        Ok(match name {
            "strip_steady" => {
                let l = rectangle(scene)?[0];
                let k = scene.materials[0].conductivity.unwrap_or(0.0);
                let (a, b) = an::linear_profile(condition(scene, "left")?, condition(scene, "right")?, l, k)
                    .ok_or_else(|| format!("{f}: strip_steady: the end conditions do not determine a profile"))?;
                Solution::StripSteady { l, t1: a, t2: a + b * l }
            }
            "annulus_steady" => {
                let [a, b] = annulus(scene)?;
                Solution::AnnulusSteady { a, b, ta: fixed(scene, "inner")?, tb: fixed(scene, "outer")? }
            }
            "strip_transient" => {
                let m = &scene.materials[0];
                Solution::StripTransient {
                    l: rectangle(scene)?[0],
                    kappa: m.conductivity.unwrap_or(0.0) / (m.density * m.specific_heat.unwrap_or(1.0)),
                    t1: fixed(scene, "left")?,
                    t2: fixed(scene, "right")?,
                    tinit: thermal(scene)?.initial_temperature,
                }
            }
            "restrained_heating" | "free_heating" => {
                let (e, nu, alpha) = elastic(scene)?;
                let me = scene.mechanics.as_ref().ok_or_else(|| format!("{f}: {name} needs mechanics"))?;
                let t0 = scene.materials[0].initial_temperature.unwrap_or(thermal(scene)?.initial_temperature);
                let dt = t0 - me.reference_temperature;
                if dt == 0.0 || alpha == 0.0 {
                    return Err(format!(
                        "{f}: {name} needs a temperature rise (initial minus reference temperature) and a thermal expansion"
                    ));
                }
                Solution::Heating {
                    restrained: name == "restrained_heating",
                    dt,
                    s: an::restrained_stress(e, nu, alpha, dt, me.plane),
                    eps: an::free_strain(nu, alpha, dt, me.plane),
                    e_alpha_dt: e * alpha * dt.abs(),
                }
            }
            "gravity_column" => {
                let me = scene.mechanics.as_ref().ok_or_else(|| format!("{f}: {name} needs mechanics"))?;
                Solution::Gravity { rho_g: scene.materials[0].density * me.gravity[1].abs(), height: rectangle(scene)?[1] }
            }
            "pressure_block" => {
                let me = scene.mechanics.as_ref().ok_or_else(|| format!("{f}: {name} needs mechanics"))?;
                let p = me.conditions.iter().find_map(|(_, c)| match c {
                    MechanicalCondition::Pressure(p) => Some(*p),
                    _ => None,
                });
                Solution::Pressure { p: p.ok_or_else(|| format!("{f}: pressure_block needs a pressure boundary"))? }
            }
            "cylinder_thermal_stress" => {
                let [a, b] = annulus(scene)?;
                let (e, nu, alpha) = elastic(scene)?;
                let me = scene.mechanics.as_ref().ok_or_else(|| format!("{f}: {name} needs mechanics"))?;
                if !me.conditions.is_empty() || me.gravity != [0.0; 2] || me.initial_stress != [0.0; 3] {
                    return Err(format!(
                        "{f}: the analytic solution is for free surfaces: no mechanical conditions, gravity or initial stress"
                    ));
                }
                // a uniform rise stresses nothing: only the difference drives the stress
                let dt = fixed(scene, "inner")? - fixed(scene, "outer")?;
                Solution::Cylinder { a, b, m: an::thermal_modulus(e, nu, alpha, me.plane), dt }
            }
            "uniaxial_bar" => {
                let (e, nu, _) = elastic(scene)?;
                let me = scene.mechanics.as_ref().ok_or_else(|| format!("{f}: {name} needs mechanics"))?;
                let traction = me.conditions.iter().find_map(|(_, c)| match c {
                    MechanicalCondition::Traction { tx, ty } if *ty == 0.0 => Some(*tx),
                    _ => None,
                });
                Solution::Bar {
                    modulus: an::uniaxial_modulus(e, nu, me.plane),
                    poisson: an::uniaxial_poisson(nu, me.plane),
                    traction: traction.ok_or_else(|| format!("{f}: uniaxial_bar needs a traction (tx, ty = 0)"))?,
                }
            }
            other => {
                return Err(format!(
                    "{f}: verify.solution = '{other}' is unknown (strip_steady, annulus_steady, strip_transient, \
                     restrained_heating, free_heating, gravity_column, pressure_block, cylinder_thermal_stress, uniaxial_bar)"
                ))
            }
        })
    }

    /// The temperature at (x, y) and time t, where the solution is a heat field.
    pub fn temperature(&self, x: f64, y: f64, t: f64) -> Option<f64> {
        match *self {
            Solution::StripSteady { l, t1, t2 } => Some(an::strip_steady(x, l, t1, t2)),
            Solution::AnnulusSteady { a, b, ta, tb } => {
                Some(an::annulus_steady(x.hypot(y), a, b, ta, tb))
            }
            Solution::StripTransient {
                l,
                kappa,
                t1,
                t2,
                tinit,
            } => Some(an::strip_transient(x, t, l, kappa, t1, t2, tinit)),
            _ => None,
        }
    }

    /// Stress component `c` at (x, y), where the solution is a stress field.
    pub fn stress(&self, x: f64, y: f64, c: Component) -> Option<f64> {
        let cart = match *self {
            Solution::Heating { restrained, s, .. } => match restrained {
                true => [s, s, 0.0],
                false => [0.0; 3],
            },
            Solution::Gravity { rho_g, height } => [0.0, -rho_g * (height - y), 0.0],
            Solution::Pressure { p } => [-p, 0.0, 0.0],
            Solution::Cylinder { a, b, m, dt } => {
                let (srr, stt) = an::inner_hot(x.hypot(y), a, b, m, dt);
                match c {
                    Component::Rr => return Some(srr),
                    Component::Tt => return Some(stt),
                    _ => {
                        let r = x.hypot(y);
                        let (cs, sn) = (x / r, y / r);
                        [
                            srr * cs * cs + stt * sn * sn,
                            srr * sn * sn + stt * cs * cs,
                            (srr - stt) * sn * cs,
                        ]
                    }
                }
            }
            _ => return None,
        };
        Some(c.of(cart, x, y))
    }

    /// The uniform in-plane strain of a free heating.
    pub fn strain(&self) -> Option<f64> {
        match *self {
            Solution::Heating {
                restrained: false,
                eps,
                ..
            } => Some(eps),
            _ => None,
        }
    }

    /// The uniform temperature rise of a heating.
    pub fn rise(&self) -> Option<f64> {
        match *self {
            Solution::Heating { dt, .. } => Some(dt),
            _ => None,
        }
    }

    /// A named scale errors are divided by (`verify.check.scale`).
    pub fn scale(&self, name: &str) -> Result<f64, String> {
        let v = match (*self, name) {
            (Solution::StripSteady { t1, t2, .. }, "range") => (t2 - t1).abs(),
            (Solution::Heating { s, .. }, "restrained") => s.abs(),
            (Solution::Heating { e_alpha_dt, .. }, "e_alpha_dt") => e_alpha_dt,
            (Solution::Gravity { rho_g, height }, "rho_g_h") => rho_g * height,
            (Solution::Pressure { p }, "p") => p,
            (Solution::Cylinder { a, b, m, dt }, "peak_hoop") => an::inner_hot(a, a, b, m, dt)
                .1
                .abs()
                .max(an::inner_hot(b, a, b, m, dt).1.abs()),
            (s, n) => return Err(format!("the solution {s:?} has no scale '{n}'")),
        };
        Ok(v)
    }

    /// The apparent-modulus reference (modulus, Poisson ratio, traction) of a bar.
    pub fn bar(&self) -> Option<(f64, f64, f64)> {
        match *self {
            Solution::Bar {
                modulus,
                poisson,
                traction,
            } => Some((modulus, poisson, traction)),
            _ => None,
        }
    }
}

fn thermal(scene: &Scene) -> Result<&crate::case::ThermalSetup, String> {
    scene
        .thermal
        .as_ref()
        .ok_or_else(|| format!("{}: the solution needs [thermal]", scene.file.display()))
}

/// Width and height of a generated rectangle.
fn rectangle(scene: &Scene) -> Result<[f64; 2], String> {
    match &scene.mesh {
        MeshSource::Generated {
            shape: Shape::Rectangle { width, height },
            ..
        } => Ok([*width, *height]),
        _ => Err(format!(
            "{}: the solution needs a rectangle mesh",
            scene.file.display()
        )),
    }
}

/// Inner and outer radius of a generated annulus.
fn annulus(scene: &Scene) -> Result<[f64; 2], String> {
    match &scene.mesh {
        MeshSource::Generated {
            shape:
                Shape::Annulus {
                    inner_radius,
                    outer_radius,
                },
            ..
        } => Ok([*inner_radius, *outer_radius]),
        _ => Err(format!(
            "{}: the solution needs an annulus mesh",
            scene.file.display()
        )),
    }
}

fn condition(scene: &Scene, name: &str) -> Result<BoundaryCondition, String> {
    thermal(scene)?
        .conditions
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, c)| *c)
        .ok_or_else(|| {
            format!(
                "{}: the solution needs a heat condition on '{name}'",
                scene.file.display()
            )
        })
}

fn fixed(scene: &Scene, name: &str) -> Result<f64, String> {
    match condition(scene, name)? {
        BoundaryCondition::Temperature(TimeFunction::Constant(v)) => Ok(v),
        _ => Err(format!(
            "{}: the solution needs a constant temperature on '{name}'",
            scene.file.display()
        )),
    }
}

/// Young's modulus, Poisson ratio and expansion of the (single) material.
fn elastic(scene: &Scene) -> Result<(f64, f64, f64), String> {
    let f = scene.file.display();
    if scene.materials.len() != 1 {
        return Err(format!(
            "{f}: the solution is for one (homogeneous) material"
        ));
    }
    let m = &scene.materials[0];
    match (m.young_modulus, m.poisson_ratio) {
        (Some(e), Some(nu)) => Ok((e, nu, m.thermal_expansion.unwrap_or(0.0))),
        _ => Err(format!(
            "{f}: the material needs young_modulus and poisson_ratio"
        )),
    }
}

/// A stress component: Cartesian, or polar about the origin (`rr` radial, `tt` hoop).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    Xx,
    Yy,
    Xy,
    Rr,
    Tt,
}

impl Component {
    pub fn parse(s: &str) -> Option<Component> {
        Some(match s {
            "xx" => Component::Xx,
            "yy" => Component::Yy,
            "xy" => Component::Xy,
            "rr" => Component::Rr,
            "tt" => Component::Tt,
            _ => return None,
        })
    }

    /// The component of the Cartesian stress `[sxx, syy, sxy]` at (x, y).
    pub fn of(self, [sxx, syy, sxy]: [f64; 3], x: f64, y: f64) -> f64 {
        let polar = |radial: bool| {
            let r = x.hypot(y);
            let (c, s) = (x / r, y / r);
            match radial {
                true => sxx * c * c + syy * s * s + 2.0 * sxy * s * c,
                false => sxx * s * s + syy * c * c - 2.0 * sxy * s * c,
            }
        };
        match self {
            Component::Xx => sxx,
            Component::Yy => syy,
            Component::Xy => sxy,
            Component::Rr => polar(true),
            Component::Tt => polar(false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_stress_rotates_back_to_polar() {
        let s = Solution::Cylinder {
            a: 0.05,
            b: 0.1,
            m: 1e6,
            dt: 100.0,
        };
        let (x, y) = (0.05, 0.04);
        let cart =
            [Component::Xx, Component::Yy, Component::Xy].map(|c| s.stress(x, y, c).unwrap());
        let (srr, stt) = (Component::Rr.of(cart, x, y), Component::Tt.of(cart, x, y));
        let (er, et) = an::inner_hot(x.hypot(y), 0.05, 0.1, 1e6, 100.0);
        assert!((srr - er).abs() < 1e-6 * et.abs() && (stt - et).abs() < 1e-6 * et.abs());
        assert_eq!(s.stress(x, y, Component::Tt), Some(et));
        // free surfaces: no radial stress at a and b
        assert!(an::inner_hot(0.05, 0.05, 0.1, 1e6, 100.0).0.abs() < 1e-6);
        assert!(s.scale("peak_hoop").unwrap() > 0.0 && s.scale("range").is_err());
        let g = Solution::Gravity {
            rho_g: 2e4,
            height: 1.0,
        };
        assert_eq!(g.stress(0.3, 0.25, Component::Yy), Some(-2e4 * 0.75));
    }
}

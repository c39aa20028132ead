//! Explicit time integration of the nodes, damping, time step and energies.
//!
//! Scheme (reference sheet, section 1): central difference with viscous damping `C = mu I`,
//!
//! `v(t + dt/2) = v(t - dt/2) + (F(t) - mu v(t - dt/2)) dt / m`,
//! `x(t + dt)   = x(t) + v(t + dt/2) dt`,
//!
//! i.e. the sheet's `v(t+dt) = v(t) + F dt / m`, `x(t+dt) = x(t) + v(t+dt) dt` with the damping
//! force `-mu v` evaluated with the velocity before the update (explicit damping). Velocities
//! live at half steps; without damping the scheme is the symplectic leapfrog (second order,
//! energy bounded, stable for `dt < 2 / omega_max`). With damping it also needs
//! `mu dt / m < 2` (for `mu dt / m > 1` the velocity flips sign each step: use less damping or
//! a smaller step). A node with infinite mass does not move (fixed).
//!
//! Kinetic energy at a whole step `t` uses the synchronised velocity
//! `v(t) = v(t - dt/2) + (F(t) - mu v(t - dt/2)) dt / (2m)` (`kinetic_energy_at_step`); with it
//! the energy error of an undamped run is O(dt^2). `kinetic_energy` takes the stored velocities
//! as they are.
//!
//! Critical damping `mu_c = 2 h sqrt(rho E)` (units kg/(m s): a force per unit thickness per
//! velocity). Time step `dt = safety h_min / sqrt(max(E_eff, p) / rho)` with `E_eff` the P-wave
//! modulus of the plane mode, `p` the largest joint penalty, `h_min` the smallest triangle
//! altitude; see `stable_time_step` for the measured margin.

use super::cst::{self, Coords, CstGeometry};
use super::joint::{self, JointGeometry, JointState};
use super::material::{Assignment, ElasticConstants, JointMaterial};

/// Node positions and (half-step) velocities, all of the same length.
#[derive(Debug)]
pub struct Motion<'a> {
    pub x: &'a mut [f64],
    pub y: &'a mut [f64],
    pub vx: &'a mut [f64],
    pub vy: &'a mut [f64],
}

/// One central-difference step: `v += (f - mu v) dt / m`, then `x += v dt`, for every node.
/// `fx`, `fy` are the total forces at the current positions (without damping).
pub fn central_difference_step(
    mass: &[f64],
    fx: &[f64],
    fy: &[f64],
    motion: Motion<'_>,
    mu: f64,
    dt: f64,
) {
    let n = mass.len();
    assert!(
        fx.len() == n
            && fy.len() == n
            && motion.x.len() == n
            && motion.y.len() == n
            && motion.vx.len() == n
            && motion.vy.len() == n,
        "central_difference_step: all node arrays must have {n} entries"
    );
    for i in 0..n {
        let k = dt / mass[i];
        let vx = motion.vx[i] + (fx[i] - mu * motion.vx[i]) * k;
        let vy = motion.vy[i] + (fy[i] - mu * motion.vy[i]) * k;
        motion.vx[i] = vx;
        motion.vy[i] = vy;
        motion.x[i] += vx * dt;
        motion.y[i] += vy * dt;
    }
}

/// `sum m |v|^2 / 2` of the stored velocities (nodes with infinite mass are skipped).
pub fn kinetic_energy(mass: &[f64], vx: &[f64], vy: &[f64]) -> f64 {
    assert!(vx.len() == mass.len() && vy.len() == mass.len());
    mass.iter()
        .zip(vx.iter().zip(vy))
        .filter(|(m, _)| m.is_finite())
        .map(|(m, (a, b))| 0.5 * m * (a * a + b * b))
        .sum()
}

/// Kinetic energy at the whole step, from the half-step velocities before the update and the
/// forces at the current positions (see the module comment).
pub fn kinetic_energy_at_step(
    mass: &[f64],
    vx: &[f64],
    vy: &[f64],
    fx: &[f64],
    fy: &[f64],
    mu: f64,
    dt: f64,
) -> f64 {
    let n = mass.len();
    assert!(vx.len() == n && vy.len() == n && fx.len() == n && fy.len() == n);
    let mut e = 0.0;
    for i in 0..n {
        if !mass[i].is_finite() {
            continue;
        }
        let k = 0.5 * dt / mass[i];
        let a = vx[i] + (fx[i] - mu * vx[i]) * k;
        let b = vy[i] + (fy[i] - mu * vy[i]) * k;
        e += 0.5 * mass[i] * (a * a + b * b);
    }
    e
}

/// Critical damping coefficient `mu_c = 2 h sqrt(rho E)` (h: element edge length).
pub fn critical_damping(h: f64, density: f64, young: f64) -> f64 {
    2.0 * h * (density * young).sqrt()
}

/// `dt = safety h / sqrt(max(modulus, penalty) / rho)`.
///
/// With `safety = 1` this is close to the stability limit `2 / omega_max` itself: measured on a
/// two-triangle pair (equilateral, bonded by one joint, `h` = smallest altitude) the limit is
/// 0.86-0.88 times the `safety = 1` value, i.e. `safety = 1` is NOT stable. Use
/// `safety` <= 0.5 (room for worse-shaped triangles, contact and the damping term).
pub fn time_step(h: f64, modulus: f64, penalty: f64, density: f64, safety: f64) -> f64 {
    safety * h / (modulus.max(penalty) / density).sqrt()
}

/// The smallest `time_step` over all triangles: `h` = the triangle's smallest altitude,
/// `modulus` = its P-wave modulus, `penalty` = the largest penalty of the joints (0 if none).
pub fn stable_time_step(
    geom: &CstGeometry,
    mats: Assignment<'_, ElasticConstants>,
    penalty: f64,
    safety: f64,
) -> f64 {
    mats.check_len(geom.len(), "stable_time_step");
    (0..geom.len())
        .map(|t| {
            let m = mats.get(t);
            time_step(geom.size[t], m.wave_modulus(), penalty, m.density, safety)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The largest normal or tangential penalty in `table` (for `stable_time_step`).
pub fn max_penalty(table: &[JointMaterial]) -> f64 {
    table
        .iter()
        .map(|m| m.normal_penalty.max(m.tangential_penalty))
        .fold(0.0, f64::max)
}

/// Elastic energy of every triangle (see `cst`), written into `energy`; returns the sum.
pub fn elastic_energy(
    geom: &CstGeometry,
    mats: Assignment<'_, ElasticConstants>,
    pos: Coords<'_>,
    delta_t: Option<&[f64]>,
    energy: &mut [f64],
) -> f64 {
    cst::triangle_energies(geom, mats, pos, delta_t, energy)
}

/// Recoverable energy of every joint at its stored damage (see `joint`), written into `energy`;
/// returns the sum.
pub fn joint_energy(
    geom: &JointGeometry,
    mats: Assignment<'_, JointMaterial>,
    pos: Coords<'_>,
    state: &JointState,
    energy: &mut [f64],
) -> f64 {
    joint::joint_energies(geom, mats, pos, state, energy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::cst::{triangle_forces, Forces};
    use crate::mechanics::joint::joint_forces;
    use crate::mechanics::material::{ElasticMaterial, PlaneMode};

    fn unit_mat() -> ElasticConstants {
        ElasticMaterial {
            young: 1.0,
            poisson: 0.25,
            density: 1.0,
            expansion: 0.0,
        }
        .constants(PlaneMode::Stress)
        .unwrap()
    }

    /// One triangle, node 0 tied by a spring `k` to an anchor 0.2 to the left of its initial
    /// position, released from rest. Returns (energy drift max |E - E0| / E0, final / initial
    /// total energy).
    fn spring_run(dt: f64, t_end: f64, mu: f64) -> (f64, f64) {
        let mat = unit_mat();
        let (x0, y0) = ([0.0, 1.0, 0.2], [0.0, 0.1, 0.9]);
        let g = CstGeometry::new(&x0, &y0, Assignment::uniform(&mat)).unwrap();
        let mut mass = [0.0; 3];
        g.node_masses(&mut mass);
        let (mut x, mut y) = (x0, y0);
        let (mut vx, mut vy) = ([0.0; 3], [0.0; 3]);
        let (k, anchor) = (0.5, [-0.2, 0.0]);
        let mut en = [0.0];
        let mut e0 = None;
        let mut drift: f64 = 0.0;
        let mut last = 0.0;
        let steps = (t_end / dt).round() as usize;
        for _ in 0..=steps {
            let (mut fx, mut fy) = ([0.0; 3], [0.0; 3]);
            triangle_forces(
                &g,
                Assignment::uniform(&mat),
                Coords { x: &x, y: &y },
                None,
                Forces {
                    fx: &mut fx,
                    fy: &mut fy,
                },
                None,
            );
            let (sx, sy) = (x[0] - anchor[0], y[0] - anchor[1]);
            fx[0] -= k * sx;
            fy[0] -= k * sy;
            let pe = elastic_energy(
                &g,
                Assignment::uniform(&mat),
                Coords { x: &x, y: &y },
                None,
                &mut en,
            ) + 0.5 * k * (sx * sx + sy * sy);
            let e = pe + kinetic_energy_at_step(&mass, &vx, &vy, &fx, &fy, mu, dt);
            let e0v = *e0.get_or_insert(e);
            drift = drift.max((e - e0v).abs() / e0v);
            last = e / e0v;
            central_difference_step(
                &mass,
                &fx,
                &fy,
                Motion {
                    x: &mut x,
                    y: &mut y,
                    vx: &mut vx,
                    vy: &mut vy,
                },
                mu,
                dt,
            );
        }
        (drift, last)
    }

    #[test]
    fn undamped_energy_error_is_second_order() {
        let (d1, _) = spring_run(0.02, 20.0, 0.0);
        let (d2, _) = spring_run(0.01, 20.0, 0.0);
        let (d3, _) = spring_run(0.005, 20.0, 0.0);
        eprintln!("max relative energy error at dt = 0.02, 0.01, 0.005: {d1:e} {d2:e} {d3:e}");
        assert!(d1 < 1e-2, "drift {d1}");
        let (r1, r2) = (d1 / d2, d2 / d3);
        assert!(
            (3.3..4.7).contains(&r1) && (3.3..4.7).contains(&r2),
            "{d1} {d2} {d3}"
        );
    }

    #[test]
    fn damped_run_loses_energy() {
        let mu = 0.2 * critical_damping(1.0, 1.0, 1.0);
        let (_, last) = spring_run(0.01, 40.0, mu);
        eprintln!("damped (0.2 mu_c): energy left after t = 40: {last:e}");
        assert!(last < 0.05, "energy left {last}");
        let (_, undamped) = spring_run(0.01, 40.0, 0.0);
        assert!((undamped - 1.0).abs() < 1e-3);
    }

    #[test]
    fn fixed_node_does_not_move() {
        let mass = [f64::INFINITY, 1.0];
        let (mut x, mut y, mut vx, mut vy) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        central_difference_step(
            &mass,
            &[5.0, 1.0],
            &[5.0, 0.0],
            Motion {
                x: &mut x,
                y: &mut y,
                vx: &mut vx,
                vy: &mut vy,
            },
            0.5,
            0.1,
        );
        assert_eq!((x[0], y[0]), (0.0, 0.0));
        assert!((vx[1] - 0.1).abs() < 1e-15 && (x[1] - 0.01).abs() < 1e-15);
        assert!((kinetic_energy(&mass, &vx, &vy) - 0.005).abs() < 1e-15);
    }

    /// The time step estimate against the true stability limit `2 / omega_max` of a
    /// two-triangle pair bonded by a joint (eigenvalues of the linearised system).
    #[test]
    fn time_step_estimate_is_below_the_stability_limit() {
        use nalgebra::DMatrix;
        let mat = ElasticMaterial {
            young: 50e9,
            poisson: 0.25,
            density: 2700.0,
            expansion: 0.0,
        }
        .constants(PlaneMode::Strain)
        .unwrap();
        let h = 0.01;
        let x0 = vec![0.0, h, 0.5 * h, 0.0, 0.5 * h, h];
        let y0 = vec![0.0, 0.0, 0.866 * h, 0.0, -0.866 * h, 0.0];
        let g = CstGeometry::new(&x0, &y0, Assignment::uniform(&mat)).unwrap();
        let jg = JointGeometry::new([([0, 1], [0, 2])], &x0, &y0).unwrap();
        for pe in [10.0, 100.0] {
            let jm = JointMaterial {
                normal_penalty: pe * 50e9,
                tangential_penalty: pe * 50e9,
                tensile_strength: 10e6,
                cohesion: 30e6,
                friction_angle: 0.5,
                gf_mode1: 30.0,
                gf_mode2: 150.0,
            };
            let mut mass = vec![0.0; 6];
            g.node_masses(&mut mass);
            let force = |x: &[f64], y: &[f64]| {
                let (mut fx, mut fy) = (vec![0.0; 6], vec![0.0; 6]);
                triangle_forces(
                    &g,
                    Assignment::uniform(&mat),
                    Coords { x, y },
                    None,
                    Forces {
                        fx: &mut fx,
                        fy: &mut fy,
                    },
                    None,
                );
                let mut st = JointState::new(1);
                joint_forces(
                    &jg,
                    Assignment::uniform(&jm),
                    Coords { x, y },
                    &mut st,
                    0.0,
                    Forces {
                        fx: &mut fx,
                        fy: &mut fy,
                    },
                    &mut Vec::new(),
                );
                let mut f = fx;
                f.extend(fy);
                f
            };
            // Stiffness K = -df/du by central differences (perturbation well inside the linear
            // range of the joint).
            let eps = 1e-3 * jm.peak_opening(h);
            let mut k = DMatrix::<f64>::zeros(12, 12);
            for c in 0..12 {
                let (mut xp, mut yp, mut xm, mut ym) =
                    (x0.clone(), y0.clone(), x0.clone(), y0.clone());
                if c < 6 {
                    xp[c] += eps;
                    xm[c] -= eps;
                } else {
                    yp[c - 6] += eps;
                    ym[c - 6] -= eps;
                }
                let (fp, fm) = (force(&xp, &yp), force(&xm, &ym));
                for r in 0..12 {
                    k[(r, c)] = -(fp[r] - fm[r]) / (2.0 * eps);
                }
            }
            let minv: Vec<f64> = (0..12).map(|i| 1.0 / mass[i % 6].sqrt()).collect();
            let a = DMatrix::from_fn(12, 12, |r, c| {
                0.5 * (k[(r, c)] + k[(c, r)]) * minv[r] * minv[c]
            });
            let omega_max = a
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .fold(0.0f64, |m, &v| m.max(v))
                .sqrt();
            let dt_crit = 2.0 / omega_max;
            let est = stable_time_step(&g, Assignment::uniform(&mat), max_penalty(&[jm]), 1.0);
            let ratio = dt_crit / est;
            eprintln!(
                "p = {pe} E: dt_crit = {dt_crit:e}, estimate(safety 1) = {est:e}, ratio {ratio}"
            );
            // The estimate is of the right size, and safety 0.5 is stable with margin.
            assert!((0.6..1.5).contains(&ratio), "ratio {ratio}");
            assert!(0.5 * est < 0.8 * dt_crit);
            // Penalty stiffening matters: without it the estimate would be unstable.
            let no_p = stable_time_step(&g, Assignment::uniform(&mat), 0.0, 1.0);
            assert!(no_p > dt_crit);
        }
    }
}

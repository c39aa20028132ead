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
//! a smaller step). A prescribed component moves at its velocity.
//!
//! Kinetic energy at a whole step `t` uses the synchronised velocity
//! `v(t) = v(t - dt/2) + (F(t) - mu v(t - dt/2)) dt / (2m)` (`kinetic_energy_at_step`); with it
//! the energy error of an undamped run is O(dt^2). `kinetic_energy` takes the stored velocities
//! as they are.
//!
//! Critical damping `mu_c = 2 h sqrt(rho E)` (units kg/(m s): a force per unit thickness per
//! velocity). Time step: `stable_time_step`, the one estimate the code uses.

use super::conditions::NodeConditions;
use super::cst::CstGeometry;
use super::material::{Assignment, ElasticConstants};

/// Node positions and (half-step) velocities, all of the same length.
#[derive(Debug)]
pub struct Motion<'a> {
    pub x: &'a mut [f64],
    pub y: &'a mut [f64],
    pub vx: &'a mut [f64],
    pub vy: &'a mut [f64],
}

/// What the update reads: the nodes of triangles `first ..` (the same node range as the
/// `Motion` it moves).
#[derive(Clone, Copy, Debug)]
pub struct UpdateInputs<'a> {
    /// First triangle of the range.
    pub first: usize,
    /// Triangle masses (all triangles; a node carries a third).
    pub tri_mass: &'a [f64],
    /// Loads (for their work) and supports (all triangles).
    pub conditions: &'a NodeConditions,
    /// Total forces at the current positions (without damping), the range's nodes.
    pub fx: &'a [f64],
    pub fy: &'a [f64],
    /// Contact forces (part of `fx`, `fy`), for their work, where contact runs.
    pub contact: Option<(&'a [f64], &'a [f64])>,
}

/// One central-difference step of the nodes of `motion`: a free component
/// `v += (f - mu v) dt / m`, a prescribed one `v = v_fixed`; then `x += v dt`. Returns the work
/// of the step `[external loads, damping (dissipated), contact]`, with the free components'
/// mid-step velocity; on a prescribed component the loads and the support together do minus
/// the internal force's work.
pub fn central_difference_update(
    inp: &UpdateInputs<'_>,
    motion: Motion<'_>,
    mu: f64,
    dt: f64,
) -> [f64; 3] {
    let n = motion.x.len();
    assert!(
        [
            inp.fx.len(),
            inp.fy.len(),
            motion.y.len(),
            motion.vx.len(),
            motion.vy.len()
        ]
        .iter()
        .all(|&l| l == n)
            && n.is_multiple_of(3)
            && inp.first + n / 3 <= inp.tri_mass.len(),
        "central_difference_update: all node arrays must have {n} entries, whole triangles"
    );
    let (mut work, mut damp, mut cwork) = (0.0, 0.0, 0.0);
    let zero = [0.0; 2];
    let cond = inp.conditions;
    let simple = !cond.has_gravity() && inp.contact.is_none();
    let damped = mu != 0.0;
    for k in 0..n / 3 {
        let t = inp.first + k;
        let m = inp.tri_mass[t] / 3.0;
        let row = cond.of_triangle(t);
        if simple && row.is_none() {
            // free and unloaded: no work of loads or contacts; undamped, no work at all (the
            // damping's terms would add +0; without their serial sum the six components are
            // independent)
            for i in 3 * k..3 * k + 3 {
                for (v, f, x) in [
                    (&mut motion.vx[i], inp.fx[i], &mut motion.x[i]),
                    (&mut motion.vy[i], inp.fy[i], &mut motion.y[i]),
                ] {
                    let v_old = *v;
                    *v += (f - mu * *v) * dt / m;
                    if damped {
                        let vm = 0.5 * (v_old + *v);
                        damp += mu * vm * vm * dt;
                    }
                    *x += *v * dt;
                }
            }
            continue;
        }
        for c in 0..3 {
            let i = 3 * k + c;
            let (ext, fixed) = match row {
                Some(r) => (r.ext[c], r.fixed[c]),
                None => (cond.gravity_force(m), [f64::NAN; 2]),
            };
            let fc = inp.contact.map_or(zero, |(cx, cy)| [cx[i], cy[i]]);
            for (v, f, fixed, x, ext, fc) in [
                (
                    &mut motion.vx[i],
                    inp.fx[i],
                    fixed[0],
                    &mut motion.x[i],
                    ext[0],
                    fc[0],
                ),
                (
                    &mut motion.vy[i],
                    inp.fy[i],
                    fixed[1],
                    &mut motion.y[i],
                    ext[1],
                    fc[1],
                ),
            ] {
                if fixed.is_nan() {
                    let v_old = *v;
                    *v += (f - mu * *v) * dt / m;
                    let vm = 0.5 * (v_old + *v);
                    work += ext * vm * dt;
                    damp += mu * vm * vm * dt;
                    cwork += fc * vm * dt;
                } else {
                    *v = fixed;
                    work -= (f - ext) * fixed * dt;
                    cwork += fc * fixed * dt;
                }
                *x += *v * dt;
            }
        }
    }
    [work, damp, cwork]
}

/// `sum m |v|^2 / 2` of the stored velocities, a node's mass a third of its triangle's
/// (`tri_mass`, one per three nodes).
pub fn kinetic_energy(tri_mass: &[f64], vx: &[f64], vy: &[f64]) -> f64 {
    assert!(vx.len() == 3 * tri_mass.len() && vy.len() == vx.len());
    (0..vx.len())
        .map(|i| 0.5 * (tri_mass[i / 3] / 3.0) * (vx[i] * vx[i] + vy[i] * vy[i]))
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

/// The largest stable step of the central difference (without safety) over the triangles of
/// `geom`: `0.85 h / sqrt((M + p) / rho)` (h: the triangle's smallest altitude, M: its P-wave
/// modulus, p: the largest penalty acting at a node, joints' and contacts' together), and with
/// damping `mu` also `2 m_min / mu` (`m_min`: the smallest node mass). The element's and the
/// penalties' stiffness add at a node; measured against the true limit `2 / omega_max`, the
/// estimate is 0.73-0.90 of it on the verification meshes (and on a bonded pair: tested).
pub fn stable_time_step(
    geom: &CstGeometry,
    mats: Assignment<'_, ElasticConstants>,
    penalty: f64,
    min_node_mass: f64,
    mu: f64,
) -> f64 {
    mats.check_len(geom.len(), "stable_time_step");
    let mut dt = (0..geom.len())
        .map(|t| {
            let m = mats.get(t);
            0.85 * geom.size[t] / ((m.wave_modulus() + penalty) / m.density).sqrt()
        })
        .fold(f64::INFINITY, f64::min);
    if mu > 0.0 {
        dt = dt.min(2.0 * min_node_mass / mu);
    }
    dt
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::cst::{triangle_energies, triangle_forces, Coords, Forces};
    use crate::mechanics::forces::TriangleInputs;
    use crate::mechanics::forces::{edge_slot_refs, joint_pass, triangle_pass, JointInputs};
    use crate::mechanics::joint::{IntactConstants, JointGeometry, JointState};
    use crate::mechanics::material::{ElasticMaterial, JointMaterial, PlaneMode};

    /// One production update of every node (triangle masses `tri_mass`, no loads, no
    /// contact, the prescribed components of `fixed`).
    fn update(
        tri_mass: &[f64],
        f: (&[f64], &[f64]),
        fixed: (&[f64], &[f64]),
        motion: Motion<'_>,
        mu: f64,
        dt: f64,
    ) -> [f64; 3] {
        let n = 3 * tri_mass.len();
        let dense = |v: &[f64]| v.to_vec();
        let (fxd, fyd) = (dense(fixed.0), dense(fixed.1));
        let fixed: Vec<[f64; 2]> = (0..n).map(|i| [fxd[i], fyd[i]]).collect();
        let boundary: Vec<u32> = fixed
            .iter()
            .map(|v| {
                if v.iter().any(|c| !c.is_nan()) {
                    0
                } else {
                    u32::MAX
                }
            })
            .collect();
        let zero = vec![[0.0; 2]; n];
        let conditions = NodeConditions::from_dense(&zero, &fixed, &boundary, &zero, [0.0; 2]);
        let inp = UpdateInputs {
            first: 0,
            tri_mass,
            conditions: &conditions,
            fx: f.0,
            fy: f.1,
            contact: None,
        };
        central_difference_update(&inp, motion, mu, dt)
    }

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
            let pe = triangle_energies(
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
            let free = [f64::NAN; 3];
            update(
                &g.mass,
                (&fx, &fy),
                (&free, &free),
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
    fn prescribed_components_move_at_their_velocity() {
        // one triangle of 3 kg: 1 kg per node
        let mass = [3.0];
        let (mut x, mut y, mut vx, mut vy) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        // node 0: x fixed at rest, y prescribed at 3 m/s; nodes 1 and 2 free (2 unloaded)
        let free = f64::NAN;
        let w = update(
            &mass,
            (&[5.0, 1.0, 0.0], &[5.0, 0.0, 0.0]),
            (&[0.0, free, free], &[3.0, free, free]),
            Motion {
                x: &mut x,
                y: &mut y,
                vx: &mut vx,
                vy: &mut vy,
            },
            0.5,
            0.1,
        );
        assert_eq!((x[0], vx[0]), (0.0, 0.0));
        assert!((vy[0] - 3.0).abs() < 1e-15 && (y[0] - 0.3).abs() < 1e-15);
        assert!((vx[1] - 0.1).abs() < 1e-15 && (x[1] - 0.01).abs() < 1e-15);
        assert!((kinetic_energy(&mass, &vx, &vy) - (4.5 + 0.005)).abs() < 1e-12);
        // the prescribed y does -(f - 0) v dt = -5 * 3 * 0.1; damping on node 1's x only
        assert!((w[0] + 1.5).abs() < 1e-12, "{w:?}");
        assert!((w[1] - 0.5 * 0.05 * 0.05 * 0.1).abs() < 1e-15, "{w:?}");
        assert_eq!(w[2], 0.0);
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
            let mut mass_free = vec![0.0; 6];
            g.node_masses(&mut mass_free);
            let jk = IntactConstants::of(&jm);
            let free = NodeConditions {
                row: vec![crate::mechanics::conditions::NONE; 2],
                ..Default::default()
            };
            // the step's own passes: joints into their slots, then the triangle pass
            let force = |x: &[f64], y: &[f64]| {
                let mut slots = vec![[0.0; 4]; 2];
                let mut st = JointState::new(1);
                let jin = JointInputs {
                    geom: &jg,
                    mats: Assignment::uniform(&jm),
                    intact: Assignment::uniform(&jk),
                    x,
                    y,
                    frozen_sigma_n: None,
                    ties: None,
                };
                let (d, b) = (&mut st.damage, &mut st.broken);
                joint_pass(&jin, 0..1, d, b, &mut slots[..1], &mut Vec::new());
                let mats = [mat];
                let tin = TriangleInputs {
                    geom: &g,
                    mats: &mats,
                    tri_mat: &[0, 0],
                    delta_t: &[0.0, 0.0],
                    x,
                    y,
                    tri_mass: &g.mass,
                    conditions: &free,
                    slots: &slots,
                    edge_slot: &edge_slot_refs(&jg, 2),
                    contact: None,
                };
                let (mut fx, mut fy) = (vec![0.0; 6], vec![0.0; 6]);
                triangle_pass(&tin, 0, &mut fx, &mut fy);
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
            let penalty = jm.normal_penalty.max(jm.tangential_penalty);
            let est = stable_time_step(&g, Assignment::uniform(&mat), penalty, mass[0], 0.0);
            let ratio = est / dt_crit;
            eprintln!("p = {pe} E: dt_crit = {dt_crit:e}, estimate = {est:e}, ratio {ratio}");
            // The estimate is stable and close: 0.73-0.90 of the limit on the verification
            // meshes.
            assert!((0.6..1.0).contains(&ratio), "ratio {ratio}");
            // Penalty stiffening matters: without it the estimate would be unstable.
            let no_p = stable_time_step(&g, Assignment::uniform(&mat), 0.0, mass[0], 0.0);
            assert!(no_p > dt_crit);
            // Damping limits the step to 2 m / mu.
            let damped = stable_time_step(&g, Assignment::uniform(&mat), penalty, 1.0, 1e9);
            assert_eq!(damped, 2e-9);
            assert_eq!(mass_free, mass);
        }
    }
}

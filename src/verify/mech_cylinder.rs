//! The hollow-cylinder thermal-cracking verification case (reference sheet 2.4;
//! `thermal_cracking_cylinder`): the inner (`verify.params.heated = "inner"`) or outer surface
//! heated slowly until the first joints break (the run stops there). Checks: the joint that
//! reaches the peak first and a breakage of the first breaking step lie at the opposite
//! surface; the heated-surface temperature of that step is within `tolerance` of the one
//! where the steady analytic hoop stress there reaches the tensile strength; the breakage
//! follows the peak closely; the relaxations before it converged; the heat field is
//! quasi-steady. (The cylinder's thermal stress itself is a field case:
//! `cases/verify/hollow_cylinder_stress.toml`.)
//!
//! Analytic formulas (with unit tests) live in `mech_cylinder_analytic.rs`; ignored tests in
//! `diag` reproduce the studies behind the case files. `FDEMTM_VERIFY_TRACE=1` prints the
//! state at every output of the cracking case.

#[path = "mech_cylinder_analytic.rs"]
pub mod analytic;

use super::analytic::annulus_steady;
use super::mech_common::{all_events, param_f64, param_str, run_mech};
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{Coupling, MeshSource, Scene, VerifySpec};
use crate::comm::Comm;
use crate::coupled::RunError;
use crate::mechanics::joint::{joint_response, with_offset, BreakMode};
use crate::mechanics::material::Assignment;
use crate::mechanics::problem::MechanicalProblem;
use crate::mesh::generate::Shape;
use crate::solver::Overrides;
use crate::thermal::problem::ThermalProblem;
use crate::thermal::{BoundaryCondition, TimeFunction};
use analytic::{cracking_temperature, thermal_modulus};
use std::time::Instant;

/// Runs the case of `spec.kind`.
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    thermal_cracking(comm, scene, spec, opts)
}

// ----------------------------------------------------------------------------------------
// shared set-up

/// Geometry and material of a hollow-cylinder case.
#[derive(Clone, Copy, Debug)]
struct Cylinder {
    a: f64,
    b: f64,
    /// Nominal element size (the case's `element_size`).
    h: f64,
    /// Thermal modulus `alpha E` (plane stress) or `alpha E / (1 - nu)` (plane strain).
    m: f64,
}

fn cylinder(scene: &Scene) -> Result<Cylinder, String> {
    let file = scene.file.display();
    let (a, b, h) = match &scene.mesh {
        MeshSource::Generated {
            shape:
                Shape::Annulus {
                    inner_radius,
                    outer_radius,
                },
            element_size,
            ..
        } => (*inner_radius, *outer_radius, *element_size),
        _ => {
            return Err(format!(
                "{file}: a hollow-cylinder case needs an annulus mesh"
            ))
        }
    };
    let me = scene
        .mechanics
        .as_ref()
        .ok_or_else(|| format!("{file}: a hollow-cylinder case needs mechanics"))?;
    if me.coupling != Coupling::QuasiStatic {
        return Err(format!(
            "{file}: a hollow-cylinder case needs quasi_static coupling"
        ));
    }
    if !me.conditions.is_empty() {
        return Err(format!(
            "{file}: the analytic solution is for free surfaces: no mechanical boundary conditions"
        ));
    }
    if me.gravity != [0.0; 2] || me.initial_stress != [0.0; 3] {
        return Err(format!("{file}: no gravity or initial stress in this case"));
    }
    let mat = &scene.materials[0];
    if scene.materials.len() != 1 {
        return Err(format!("{file}: one (homogeneous) material expected"));
    }
    let need = |k: &str, v: Option<f64>| v.ok_or_else(|| format!("{file}: material.{k} needed"));
    let e = need("young_modulus", mat.young_modulus)?;
    let nu = need("poisson_ratio", mat.poisson_ratio)?;
    let alpha = need("thermal_expansion", mat.thermal_expansion)?;
    Ok(Cylinder {
        a,
        b,
        h,
        m: thermal_modulus(e, nu, alpha, me.plane),
    })
}

/// The temperature time function of a boundary.
fn temperature_on(scene: &Scene, name: &str) -> Result<TimeFunction, String> {
    let th = scene.thermal.as_ref().ok_or("no thermal set-up")?;
    th.conditions
        .iter()
        .find_map(|(n, c)| match (n == name, c) {
            (true, BoundaryCondition::Temperature(f)) => Some(*f),
            _ => None,
        })
        .ok_or_else(|| {
            format!(
                "{}: a hollow-cylinder case needs a temperature condition on '{name}'",
                scene.file.display()
            )
        })
}

/// Signed area of owned triangle `t` (initial coordinates) and its centroid.
fn area_centroid(mech: &MechanicalProblem, t: usize) -> (f64, f64, f64) {
    let (x, y) = (&mech.x0[3 * t..3 * t + 3], &mech.y0[3 * t..3 * t + 3]);
    let area = 0.5 * ((x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]));
    (area, (x[0] + x[1] + x[2]) / 3.0, (y[0] + y[1] + y[2]) / 3.0)
}

// ----------------------------------------------------------------------------------------
// thermal_cracking_cylinder

/// Sentinel error that stops a run once the first breakage has been seen.
const STOP: &str = "\u{0}stop after the first breakage";

/// The most loaded joint before the peak: the largest utilisation `sigma / f_t = g(o / o_t)`
/// (`g(u) = 2u - u^2`, the pre-peak branch of the law) over the Gauss points of the intact,
/// undamaged joints, global (ties: lowest joint id). Returns (utilisation, joint id, x, y).
fn most_loaded_joint(comm: &Comm, mech: &mut MechanicalProblem) -> (f64, u64, f64, f64) {
    const XI: [f64; 2] = [0.211_324_865_405_187_1, 0.788_675_134_594_812_9];
    // adaptive joints: a tied joint's utilisation is the continuum's normal traction over
    // the strength (what activates it); an activated one starts from its offset
    let tractions = mech.ties.is_some().then(|| mech.continuum_tractions(comm));
    let mech = &*mech;
    let mats = Assignment::indexed(mech.joint_materials().0, mech.joint_materials().1)
        .expect("joint materials");
    let mut best = (0.0f64, u64::MAX, 0.0, 0.0);
    for j in 0..mech.joints.len() {
        if (mech.joint_tri[j][0] as usize) >= mech.n_tri
            || mech.state.broken[j]
            || mech.state.damage[j] > 0.0
        {
            continue;
        }
        let p = mech.joints.nodes[j].map(|i| [mech.x[i as usize], mech.y[i as usize]]);
        let m = mats.get(j);
        let h = mech.joints.h[j];
        let (tied, off) = match &mech.ties {
            Some(t) => (t.tied[j], t.offset[j]),
            None => (false, [0.0; 2]),
        };
        let q = with_offset(p, mech.joints.orient[j], off);
        let r = joint_response(m, h, mech.joints.orient[j], 0.0, q);
        let ot = m.peak_opening(h);
        for xi in XI {
            let u = ((1.0 - xi) * r.opening[0] + xi * r.opening[1]) / ot;
            let g = match (tied, &tractions) {
                (true, Some(tr)) => (tr[j][0] / m.tensile_strength).clamp(0.0, 1.0),
                _ if u >= 1.0 => 1.0,
                _ => u * (2.0 - u),
            };
            let gid = mech.joint_gid[j];
            if g > best.0 || (g == best.0 && gid < best.1) {
                let x = 0.25 * p.iter().map(|q| q[0]).sum::<f64>();
                let y = 0.25 * p.iter().map(|q| q[1]).sum::<f64>();
                best = (g, gid, x, y);
            }
        }
    }
    let all = comm.all_gather(&[best.0, best.1 as f64, best.2, best.3]);
    all.chunks_exact(4)
        .map(|c| (c[0], c[1] as u64, c[2], c[3]))
        .fold((0.0, u64::MAX, 0.0, 0.0), |a, b| {
            if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                b
            } else {
                a
            }
        })
}

/// The state at one output time.
#[derive(Clone, Copy, Debug)]
struct CrackOutput {
    time: f64,
    /// Driving boundary temperature difference (heated minus the other surface).
    dt: f64,
    /// Largest joint damage.
    damage: f64,
    /// The most loaded intact, undamaged joint: (utilisation, joint id, x, y).
    loaded: (f64, u64, f64, f64),
    /// Mean temperature rise over the steady one of the same boundary values, minus 1.
    lag: f64,
    /// Relative residual of the last force evaluation (the relaxation's end).
    residual: f64,
}

/// The first heat step with breakages.
#[derive(Clone, Debug)]
struct FirstBreaks {
    time: f64,
    /// (joint id, radius, tensile) of every breakage of that step.
    joints: Vec<(u64, f64, bool)>,
}

/// Whether tracing of the cracking case is on (`FDEMTM_VERIFY_TRACE` set).
fn trace() -> bool {
    std::env::var_os("FDEMTM_VERIFY_TRACE").is_some()
}

/// A hollow cylinder heated slowly inside (or outside) until the first joints break.
///
/// In quasi-static coupling every breakage of one relaxation carries the time of its heat step,
/// so the order of the breakages inside the step is lost (`all_events` sorts them by joint id:
/// its first event is merely the lowest id, which in the inner-heated case lies at the inner
/// surface although the crack starts outside, see `diag::first_breakages_in_order`). The
/// initiation site is therefore the most loaded joint at the last output before any damage
/// (the next to reach the peak), and the crack of the first breaking step must reach the
/// surface too. The peak temperature is that output's temperature over that joint's
/// utilisation (stress proportional to the load before the peak).
fn thermal_cracking(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let file = scene.file.display();
    let c = cylinder(scene)?;
    if scene.fracture.is_none() {
        return Err(format!(
            "{file}: thermal_cracking_cylinder needs physics.fracture"
        ));
    }
    if scene
        .fracture
        .as_ref()
        .and_then(|f| f.weibull_modulus)
        .is_some()
    {
        return Err(format!(
            "{file}: thermal_cracking_cylinder compares with a uniform strength: no Weibull"
        ));
    }
    let heated_inside = match param_str(scene, spec, "heated", "")?.as_str() {
        "inner" => true,
        "outer" => false,
        _ => {
            return Err(format!(
                "{file}: verify.params.heated must be \"inner\" or \"outer\""
            ))
        }
    };
    let (hot, cold) = if heated_inside {
        ("inner", "outer")
    } else {
        ("outer", "inner")
    };
    let f_hot = temperature_on(scene, hot)?;
    let f_cold = temperature_on(scene, cold)?;
    if !matches!(f_cold, TimeFunction::Constant(_)) {
        return Err(format!(
            "{file}: the '{cold}' surface must be held at a constant temperature"
        ));
    }
    let ft = scene.materials[0]
        .tensile_strength
        .ok_or_else(|| format!("{file}: material.tensile_strength needed"))?;
    let max_distance = param_f64(scene, spec, "max_distance", 1.5)?;
    let max_excess = param_f64(scene, spec, "max_excess", 0.05)?;
    let max_lag = param_f64(scene, spec, "max_lag", 0.01)?;
    let tolerance = scene
        .mechanics
        .as_ref()
        .map(|m| m.residual_tolerance)
        .unwrap_or(0.0);
    let t_crit = cracking_temperature(heated_inside, c.a, c.b, c.m, ft);
    // only the difference of the surface temperatures stresses the free cylinder
    let drive = |t: f64| f_hot.at(t) - f_cold.at(t);

    let mut outputs: Vec<CrackOutput> = Vec::new();
    let mut first: Option<FirstBreaks> = None;
    let res = run_mech(
        comm,
        scene,
        &Overrides::default(),
        &mut |time, _, th, mech| {
            let th: &ThermalProblem = th.ok_or("thermal_cracking_cylinder needs heat")?;
            let (ti, to) = if heated_inside {
                (f_hot.at(time), f_cold.at(time))
            } else {
                (f_cold.at(time), f_hot.at(time))
            };
            // mean temperature rise against the steady profile of the same boundary values: the
            // hoop stress at a free surface is m (mean rise - surface rise), so this is the
            // relative shortfall of the driving stress against the steady formula
            let cold_t = f_cold.at(time);
            let temps = th.corner_temperatures();
            let mut s = [0.0; 2];
            for t in 0..mech.n_tri {
                let w = area_centroid(mech, t).0.abs() / 3.0;
                for k in 0..3 {
                    let i = 3 * t + k;
                    let r = mech.x0[i].hypot(mech.y0[i]);
                    s[0] += w * (temps[i] - cold_t);
                    s[1] += w * (annulus_steady(r, c.a, c.b, ti, to) - cold_t);
                }
            }
            comm.sum_slice(&mut s);
            let lag = if s[1] != 0.0 { s[0] / s[1] - 1.0 } else { 0.0 };
            let dmg_local = (0..mech.joints.len())
                .filter(|&j| (mech.joint_tri[j][0] as usize) < mech.n_tri)
                .map(|j| mech.state.damage[j])
                .fold(0.0, f64::max);
            outputs.push(CrackOutput {
                time,
                dt: drive(time),
                damage: comm.max(dmg_local),
                loaded: most_loaded_joint(comm, mech),
                lag,
                residual: mech.relative_residual(comm),
            });
            let ev = all_events(comm, mech);
            if let Some(e0) = ev.first() {
                first = Some(FirstBreaks {
                    time: e0.time,
                    joints: ev
                        .iter()
                        .filter(|e| e.time == e0.time)
                        .map(|e| (e.joint as u64, e.x.hypot(e.y), e.mode == BreakMode::Tensile))
                        .collect(),
                });
                return Err(STOP.into());
            }
            Ok(())
        },
    );
    match res {
        Ok(_) => {}
        // the observer's own stop (its sentinel, passed through as an observer error)
        Err(RunError::Other(e)) if e == STOP => {}
        Err(e) => return Err(e.into()),
    }
    let wall = start.elapsed().as_secs_f64();
    if trace() && comm.is_root() {
        for o in &outputs {
            eprintln!(
                "{}: t = {:.4e} s  dT = {:.4} K  damage {:.3e}  most loaded joint {} at r = {:.4} m: {:.5e}  heat lag {:.2e}  residual {:.2e}",
                scene.name,
                o.time,
                o.dt,
                o.damage,
                o.loaded.1,
                o.loaded.2.hypot(o.loaded.3),
                o.loaded.0,
                o.lag,
                o.residual
            );
        }
        eprintln!(
            "{}: first breaking step {first:?}; analytic {t_crit:.4} K",
            scene.name
        );
    }
    let Some(fb) = first else {
        return Ok(vec![Row::new(
            &scene.name,
            "a joint breaks before the end of the run (1 = yes)",
            0.0,
            1.0,
            Check::AtLeast,
            wall,
        )]);
    };
    let t_break = drive(fb.time);
    // the last output before any joint softens: its most loaded joint is the initiation site
    // (the next to reach the peak), and the peak temperature follows from its utilisation
    // (stress proportional to the load)
    let last = outputs
        .iter()
        .rev()
        .find(|o| o.time < fb.time && o.damage == 0.0)
        .copied()
        .ok_or("no output before the first damage: heat more slowly")?;
    let (u, _, x, y) = last.loaded;
    let r_init = x.hypot(y);
    let distance = if heated_inside {
        c.b - r_init
    } else {
        r_init - c.a
    };
    // the crack of the first breaking step reaches the surface that should crack
    let target = if heated_inside { c.b } else { c.a };
    let at_surface = fb
        .joints
        .iter()
        .any(|j| j.2 && (j.1 - target).abs() <= max_distance * c.h);
    let t_peak = if u > 0.0 { last.dt / u } else { f64::NAN };
    let surface = if heated_inside { "outer" } else { "inner" };
    Ok(vec![
        Row::new(
            &scene.name,
            &format!("initiation (most loaded joint before damage): distance from the {surface} surface / h"),
            distance / c.h,
            max_distance,
            Check::AtMost,
            wall,
        ),
        Row::new(
            &scene.name,
            &format!(
                "first breaking step: a tensile breakage within {max_distance} h of the {surface} surface (1 = yes; {} breakages)",
                fb.joints.len()
            ),
            at_surface as u8 as f64,
            1.0,
            Check::AtLeast,
            wall,
        ),
        Row::new(
            &scene.name,
            &format!("breakage temperature {t_break:.3} K vs analytic {t_crit:.3} K (relative)"),
            (t_break - t_crit).abs() / t_crit,
            spec.tolerance,
            Check::AtMost,
            wall,
        ),
        Row::new(
            &scene.name,
            &format!("breakage over peak temperature {t_peak:.3} K, minus 1"),
            t_break / t_peak - 1.0,
            max_excess,
            Check::AtMost,
            wall,
        ),
        Row::new(
            &scene.name,
            "largest relative residual of the relaxations before breakage",
            outputs
                .iter()
                .filter(|o| o.time < fb.time && o.dt != 0.0)
                .map(|o| o.residual)
                .fold(0.0, f64::max),
            tolerance,
            Check::AtMost,
            wall,
        ),
        Row::new(
            &scene.name,
            "heat lag before damage: |mean rise / steady mean rise - 1|",
            last.lag.abs(),
            max_lag,
            Check::AtMost,
            wall,
        ),
    ])
}

/// Diagnostics behind the numbers of the case files (ignored tests, run by hand):
/// `DIAG_CASE=cases/verify/thermal_cracking_inner_heated.toml cargo test --lib
/// mech_cylinder::diag -- --ignored --nocapture`. They load the steady log profile of the
/// case (scaled step by step) straight into the mechanical problem, without heat.
#[cfg(test)]
mod diag {
    use super::cylinder;
    use crate::case::MechanicsSetup;
    use crate::comm::Comm;
    use crate::coupled::assemble_mechanics;
    use crate::mechanics::problem::MechanicalProblem;
    use crate::model::distribute;

    fn env_f64(key: &str, default: f64) -> f64 {
        std::env::var(key)
            .map(|s| s.parse().expect(key))
            .unwrap_or(default)
    }

    /// The problem of `DIAG_CASE`, its relaxation step and tolerance, and the steady profile
    /// per triangle (1 at the heated surface, 0 at the other; `DIAG_OUTER` heats outside).
    fn setup() -> (MechanicalProblem, f64, MechanicsSetup, Vec<f64>) {
        let comm = Comm::Serial;
        let path = std::env::var("DIAG_CASE").unwrap_or_else(|_| {
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/cases/verify/thermal_cracking_inner_heated.toml"
            )
            .into()
        });
        let scene = crate::case::load(std::path::Path::new(&path)).unwrap();
        let c = cylinder(&scene).unwrap();
        let me = scene.mechanics.as_ref().unwrap();
        let (sub, _) = distribute(&comm, &scene, None).unwrap();
        let mut mech = assemble_mechanics(&comm, &scene, &sub).unwrap();
        let dt = me.safety / 0.85 * mech.stable_time_step(&comm);
        mech.settings.damping *= env_f64("DIAG_DAMP", 1.0);
        let outer = std::env::var_os("DIAG_OUTER").is_some();
        let prof = (0..mech.n_tri)
            .map(|t| {
                let (_, x, y) = super::area_centroid(&mech, t);
                let l = (x.hypot(y) / c.a).ln() / (c.b / c.a).ln();
                if outer {
                    l
                } else {
                    1.0 - l
                }
            })
            .collect();
        (mech, dt, me.clone(), prof)
    }

    /// Relaxes until the relative residual is below `tol` (the run's relaxation,
    /// `coupled::relax`); calls `each` after every force evaluation. Returns the steps.
    fn relax(
        mech: &mut MechanicalProblem,
        (me, dt, tol): (&MechanicsSetup, f64, f64),
        time: f64,
        each: &mut dyn FnMut(&MechanicalProblem, u64),
    ) -> u64 {
        let me = MechanicsSetup {
            residual_tolerance: tol,
            ..me.clone()
        };
        crate::coupled::relax_alone(&Comm::Serial, mech, &me, (time, dt), 200_000, each)
            .map_err(String::from)
            .expect("relaxation")
    }

    /// Relaxation steps per equal load increment (2 K each): they stay near the count of
    /// the first relaxation from rest, since the relaxation restarts from the previous state;
    /// `DIAG_PRED=1` extrapolates the positions linearly from the two previous equilibria
    /// first (a predictor the coupled loop does not have).
    #[test]
    #[ignore]
    fn relaxation_steps_per_increment() {
        let (mut mech, dt, me, prof) = setup();
        let tol = env_f64("DIAG_TOL", me.residual_tolerance);
        let pred = std::env::var_os("DIAG_PRED").is_some();
        let mut prev: Option<(Vec<f64>, Vec<f64>)> = None;
        for inc in 1..=6 {
            let cur = (mech.x.clone(), mech.y.clone());
            if let (true, Some((px, py))) = (pred, &prev) {
                for i in 0..3 * mech.n_tri {
                    mech.x[i] += cur.0[i] - px[i];
                    mech.y[i] += cur.1[i] - py[i];
                }
            }
            prev = Some(cur);
            for (d, p) in mech.delta_t.iter_mut().zip(&prof) {
                *d = 2.0 * inc as f64 * p;
            }
            let k = relax(&mut mech, (&me, dt, tol), 0.0, &mut |_, _| {});
            println!("increment {inc}: {k} steps");
        }
    }

    /// Chronological order of the first breakages (the coupled loop stamps every breakage of
    /// one relaxation with the time of its heat step): from `DIAG_FROM` K in steps of
    /// `DIAG_STEP` K, relaxed after each, until joints break.
    #[test]
    #[ignore]
    fn first_breakages_in_order() {
        let (mut mech, dt, me, prof) = setup();
        let tol = me.residual_tolerance;
        let (from, step) = (env_f64("DIAG_FROM", 10.0), env_f64("DIAG_STEP", 0.25));
        let mut temps: Vec<f64> = (1..=from as usize).map(|k| k as f64).collect();
        let mut t = from;
        while t < 3.0 * from {
            t += step;
            temps.push(t);
        }
        let mut damaged = false;
        for ti in temps {
            for (d, p) in mech.delta_t.iter_mut().zip(&prof) {
                *d = ti * p;
            }
            let mut seen = 0;
            let k = relax(&mut mech, (&me, dt, tol), ti, &mut |m, k| {
                for e in &m.events[seen..] {
                    println!(
                        "T = {ti:.3} K, step {k}: joint {} breaks at r = {:.4} m ({:?})",
                        e.joint,
                        e.x.hypot(e.y),
                        e.mode
                    );
                }
                seen = m.events.len();
                if !damaged {
                    if let Some(j) = (0..m.joints.len()).find(|&j| m.state.damage[j] > 0.0) {
                        let nd = m.joints.nodes[j];
                        let x = 0.25 * nd.iter().map(|&i| m.x[i as usize]).sum::<f64>();
                        let y = 0.25 * nd.iter().map(|&i| m.y[i as usize]).sum::<f64>();
                        println!(
                            "T = {ti:.3} K, step {k}: first damage, joint {} at r = {:.4} m",
                            m.joint_gid[j],
                            x.hypot(y)
                        );
                        damaged = true;
                    }
                }
            });
            if !mech.events.is_empty() {
                println!("T = {ti:.3} K: {k} steps, {} breakages", mech.events.len());
                return;
            }
        }
    }
}

//! The snap-back map (issue 12 item 3, "where the methods fail"): the quasi-static Newton
//! equilibrium on a bar with one softening joint, pulled under displacement control (a
//! `velocity` boundary: in the quasi-static coupling the prescribed components move by their
//! velocity times the heat step, so every heat step is one load step), and the fallback to
//! the damped relaxation taking over where Newton finds no equilibrium.
//!
//! Theory (Bazant & Cedolin, Stability of Structures, ch. 12; Carpinteri's brittleness
//! number): the elastic bar (compliance `C` per unit thickness, `E / L` per unit area for a
//! uniform bar) in series with the joint's law `sigma(w)` has the end displacement
//! `u(w) = C H sigma(w) + w` (H: the joint line's length). Where `C H |d sigma / d w| > 1`
//! on the softening branch, `u` falls while the joint opens: the equilibrium path snaps back,
//! and under displacement control no equilibrium is near the last one once `u` passes the
//! turning point. For a uniform bar that happens at `L > L_crit = E / max |d sigma / d w|`,
//! with Munjiza's law `max |d sigma / d w| = 0.38631 f_t^2 max |f'(D)| / G_I`
//! (`max |f'| = 2.040` at `D = 0.145`; `f'(0) = 0`). The brittleness `L / L_crit`
//! (`verify.params.brittleness`, a list) is set through `G_I` at the mesh's bar length `L`
//! (the same number as a longer bar at the case's `G_I`: `L / L_crit` is `L f_t^2 / (E G)`
//! up to the law's constant).
//!
//! Asserted: below 1 (say 0.3) every equilibrium converges by Newton with no fallback and
//! the work of the loads to breakage, `int F du`, equals what the joint's law dissipates,
//! `H (G_I + 2/3 f_t o_t)` (the softening area and the hardening parabola's); above 1 (say 3)
//! Newton finds no equilibrium at some step, the fallback is counted (`fallbacks > 0` in the
//! run summary; `fdemtm run` warns about it), no equilibrium is left unconverged, the joint
//! ends broken, and the work of the loads exceeds the joint's by about the energy the
//! snap-back releases into the relaxation's damping: `C H^2 (sigma_1^2 - sigma_2^2) / 2 -
//! H int_{w_1}^{w_2} sigma dw` from the turning point `w_1` to the state `w_2` at the same
//! `u` on the far branch (the series model with the bar's compliance measured before the
//! peak).
//!
//! The interface joints and their mean opening are `mech_fracture`'s `interface_joints` /
//! `mean_gap`; the boundary mean displacement is `probes`'.

use super::mech_common::{boundary, param, param_f64, run_mech};
use super::mech_fracture::{interface_joints, law_on_opening, mean_gap};
use super::probes::boundary_mean_displacement_of;
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{Scene, VerifySpec};
use crate::comm::Comm;
use crate::coupled::CoupledSummary;
use crate::mechanics::joint::softening;
use crate::mechanics::material::SOFTENING_AREA;
use crate::mechanics::problem::MechanicalCondition;
use crate::model::distribute;
use crate::solver::Overrides;
use std::time::Instant;

/// `max |f'(D)|` of Munjiza's softening curve and where (central differences on 20,000
/// intervals; `f'(0) = 0`, the steepest fall at `D = 0.145`).
pub fn steepest_softening() -> (f64, f64) {
    let n = 20_000;
    let d = 1.0 / n as f64;
    (1..n)
        .map(|i| {
            let x = i as f64 * d;
            (((softening(x + d) - softening(x - d)) / (2.0 * d)).abs(), x)
        })
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The energy a snap-back releases beyond the joint's law (per unit thickness) in the series
/// model `u(w) = c sigma(w) + w` (`c = C H`: the bar's compliance times the joint length) of
/// a joint line of length `h_len`: from the first turning point `w_1` of `u` on the softening
/// branch to `w_2 > w_1` with `u(w_2) = u(w_1)`; 0 without a turning point.
pub fn snap_back_loss(c: f64, h_len: f64, o_t: f64, o_r: f64, f_t: f64) -> f64 {
    let n = 200_000;
    let dw = (o_r - o_t) / n as f64;
    let u = |w: f64| c * law_on_opening(w, o_t, o_r, f_t) + w;
    let Some(i1) = (1..n).find(|&i| u(o_t + (i + 1) as f64 * dw) < u(o_t + i as f64 * dw)) else {
        return 0.0;
    };
    let w1 = o_t + i1 as f64 * dw;
    let u1 = u(w1);
    let i2 = (i1 + 1..=n)
        .find(|&i| u(o_t + i as f64 * dw) >= u1)
        .unwrap_or(n);
    let w2 = o_t + i2 as f64 * dw;
    let (s1, s2) = (
        law_on_opening(w1, o_t, o_r, f_t),
        law_on_opening(w2, o_t, o_r, f_t),
    );
    let joint: f64 = (i1..i2)
        .map(|i| law_on_opening(o_t + (i as f64 + 0.5) * dw, o_t, o_r, f_t) * dw)
        .sum();
    h_len * (c * (s1 * s1 - s2 * s2) / 2.0 - joint)
}

/// Runs the snap-back map of the case.
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let file = scene.file.display().to_string();
    let ratios: Vec<f64> = match param(spec, "brittleness") {
        Some(v) => v
            .as_array()
            .and_then(|a| {
                a.iter()
                    .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
                    .collect()
            })
            .ok_or_else(|| {
                format!(
                    "{file}: verify.params.brittleness must be an array of numbers (L / L_crit)"
                )
            })?,
        None => vec![0.3, 3.0],
    };
    if ratios.is_empty() || ratios.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(format!(
            "{file}: verify.params.brittleness must hold positive values of L / L_crit, got \
             {ratios:?}"
        ));
    }
    let fallback_passes = param_f64(scene, spec, "fallback_passes", 10.0)?;
    if fallback_passes.is_nan() || fallback_passes < 1.0 {
        return Err(format!(
            "{file}: verify.params.fallback_passes must be at least 1 (mechanics.max_damage_passes \
             of the brittle bar's second run)"
        ));
    }
    let mut rows = Vec::new();
    for r in ratios {
        rows.extend(one_bar(comm, scene, spec, r, None)?);
        if r > 1.0 {
            rows.extend(one_bar(
                comm,
                scene,
                spec,
                r,
                Some(fallback_passes as usize),
            )?);
        }
    }
    Ok(rows)
}

/// What one bar's run measured.
struct Bar {
    /// (prescribed end displacement, reaction per unit thickness, mean joint opening).
    samples: Vec<(f64, f64, f64)>,
    summary: CoupledSummary,
    /// Interface joints (number, total length, how many broke).
    joints: u64,
    length: f64,
    broken: u64,
}

/// One bar at brittleness `ratio`; `passes`: its `mechanics.max_damage_passes` (the case's
/// where `None`).
fn one_bar(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    ratio: f64,
    passes: Option<usize>,
) -> Result<Vec<Row>, String> {
    let file = scene.file.display().to_string();
    let start = Instant::now();
    let string = |key: &str, default: &str| -> Result<String, String> {
        match param(spec, key) {
            None => Ok(default.to_string()),
            Some(v) => v
                .as_str()
                .map(str::to_string)
                .ok_or_else(|| format!("{file}: verify.params.{key} must be a string, got {v}")),
        }
    };
    let loaded = string("loaded", "right")?;
    let fixed = string("fixed", "left")?;
    let x_i = param_f64(scene, spec, "interface_x", 0.0)?;
    let steps = param_f64(scene, spec, "steps", 200.0)?;
    let reach = param_f64(scene, spec, "reach", 1.25)?;
    let m = scene
        .materials
        .first()
        .ok_or_else(|| format!("{file}: no [[material]]"))?;
    let need = |key: &str, v: Option<f64>| {
        v.ok_or_else(|| {
            format!("{file}: the snap-back map needs `{key}` in the first [[material]]")
        })
    };
    let e = need("young_modulus", m.young_modulus)?;
    let f_t = need("tensile_strength", m.tensile_strength)?;
    let p_n = m.normal_penalty.unwrap_or(100.0 * e);
    let me = scene
        .mechanics
        .as_ref()
        .ok_or_else(|| format!("{file}: the snap-back map needs mechanics"))?;
    let vx = me
        .conditions
        .iter()
        .find_map(|(n, c)| match (n == &loaded, c) {
            (true, MechanicalCondition::Velocity { vx: Some(v), .. }) if *v > 0.0 => Some(*v),
            _ => None,
        })
        .ok_or_else(|| {
            format!(
                "{file}: the snap-back map pulls boundary '{loaded}' (verify.params.loaded) by a \
                 velocity vx > 0: none there"
            )
        })?;
    if scene.thermal.is_none() || me.coupling != crate::case::Coupling::QuasiStatic {
        return Err(format!(
            "{file}: the snap-back map is a quasi-static case: it needs thermal physics and \
             mechanics.coupling = \"quasi_static\""
        ));
    }
    // the bar's length from the mesh, G_I from the brittleness
    let (sub, _) = distribute(comm, scene, None)?;
    let (lo, hi) = sub
        .node_xy
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[0]), hi.max(p[0]))
        });
    let bar = comm.max(hi) - comm.min(lo);
    drop(sub);
    let (fp, _) = steepest_softening();
    let l_crit = bar / ratio;
    let g = SOFTENING_AREA * f_t * f_t * fp * l_crit / e;
    let o_span = g / (SOFTENING_AREA * f_t);
    let u_end = reach * (f_t * bar / e + o_span);
    let dt = u_end / (vx * steps);
    let mut s = scene.clone();
    for mat in &mut s.materials {
        mat.fracture_energy_mode1 = Some(g);
    }
    if let Some(th) = s.thermal.as_mut() {
        th.time_step = Some(dt);
        th.adaptive = None;
    }
    if let (Some(n), Some(me)) = (passes, s.mechanics.as_mut()) {
        me.max_damage_passes = n;
    }
    let damage_tolerance = me.damage_tolerance;
    let max_passes = passes.unwrap_or(me.max_damage_passes);
    s.end_time = u_end / vx;
    s.output.interval = Some(dt);
    s.output.times.clear();

    let b = run_bar(comm, &s, &loaded, &fixed, x_i).map_err(|e| format!("{file}: {e}"))?;
    let wall = start.elapsed().as_secs_f64();
    if b.length <= 0.0 {
        return Err(format!(
            "{file}: no joints on the line x = {x_i} (verify.params.interface_x)"
        ));
    }
    // the joint's dissipation to breakage: the softening area and the parabola's 2/3 f_t o_t
    // (each joint's o_t from its own length: here the mean)
    let h_joint = b.length / b.joints as f64;
    let o_t = 2.0 * h_joint * f_t / p_n;
    let o_r = o_t + o_span;
    let dissipated = b.length * (g + 2.0 / 3.0 * f_t * o_t);
    let work: f64 = b
        .samples
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    let peak = b.samples.iter().map(|s| s.1).fold(0.0, f64::max);
    // the bar's compliance per unit thickness from the elastic stretch before the peak:
    // (u - w) / F at the first sample above half the peak load
    let c_bar = b
        .samples
        .iter()
        .find(|s| s.1 > 0.5 * peak)
        .map(|s| (s.0 - s.2) / s.1)
        .unwrap_or(f64::NAN);
    let steepest = SOFTENING_AREA * f_t * f_t * fp / g;
    let brittleness = c_bar * b.length * steepest;
    let loss = snap_back_loss(c_bar * b.length, b.length, o_t, o_r, f_t);
    let sm = &b.summary;
    let case = scene.name.as_str();
    let tag = format!(
        "L = {ratio} L_crit (G_I = {g:.4} J/m^2; measured C H max|dsigma/dw| = {brittleness:.3}), \
         max_damage_passes = {max_passes}"
    );
    let counts = format!(
        "{} equilibria, {} Newton iterations, {} damage passes, {} cascade rounds, {} \
         fallbacks ({} handed back), {} relaxation steps",
        sm.equilibria,
        sm.newton_iterations,
        sm.damage_passes,
        sm.cascade_rounds,
        sm.fallbacks,
        sm.handbacks,
        sm.mechanical_steps
    );
    let work_tol = param_f64(scene, spec, "work_tolerance", spec.tolerance)?;
    let loss_tol = param_f64(scene, spec, "loss_tolerance", 0.25)?;
    let mut rows = vec![
        Row::new(
            case,
            &format!("{tag}: interface joints left unbroken (of {})", b.joints),
            (b.joints - b.broken) as f64,
            0.0,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            &format!("{tag}: equilibria that missed the tolerance, unreported or not ({counts})"),
            sm.unconverged_relaxations as f64,
            0.0,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            &format!(
                "{tag}: peak stress / f_t - 1 (theory: at most damage_tolerance (o_r - o_t) / o_t \
                 = {:.3e}, the frozen secant's reach past the damage it reports)",
                damage_tolerance * o_span / o_t
            ),
            peak / b.length / f_t - 1.0,
            damage_tolerance * o_span / o_t,
            Check::AtMost,
            wall,
        ),
    ];
    let excess = work / dissipated - 1.0;
    let loss_row = |rows: &mut Vec<Row>| {
        rows.push(Row::new(
            case,
            &format!(
                "{tag}: |(work of the loads - joint dissipation) / energy the series model \
                 releases in the snap {loss:.4e} J/m - 1| (theory: 0; the work exceeds the \
                 joint's by {excess:.3e} of it)"
            ),
            ((work - dissipated) / loss - 1.0).abs(),
            loss_tol,
            Check::AtMost,
            wall,
        ));
    };
    if ratio < 1.0 {
        rows.push(Row::new(
            case,
            &format!(
                "{tag}: Newton fallbacks to the relaxation + cascade rounds (theory: 0, a stable \
                 path: every load step's passes settle)"
            ),
            (sm.fallbacks + sm.cascade_rounds) as f64,
            0.0,
            Check::AtMost,
            wall,
        ));
        rows.push(Row::new(
            case,
            &format!(
                "{tag}: |work of the loads / joint dissipation H (G_I + 2/3 f_t o_t) - 1| \
                 (theory: 0)"
            ),
            excess.abs(),
            work_tol,
            Check::AtMost,
            wall,
        ));
    } else if passes.is_none() {
        // the damage passes carry the snap at a constant load, as a crack cascade
        rows.push(Row::new(
            case,
            &format!(
                "{tag}: cascade rounds (theory: >= 1, the snap-back is unstable growth at a \
                 constant load: more than max_damage_passes passes at one load step)"
            ),
            sm.cascade_rounds as f64,
            1.0,
            Check::AtLeast,
            wall,
        ));
        loss_row(&mut rows);
    } else {
        rows.push(Row::new(
            case,
            &format!(
                "{tag}: Newton fallbacks to the relaxation (theory: >= 1, the passes cannot \
                 carry the snap in 5 rounds of {max_passes})"
            ),
            sm.fallbacks as f64,
            1.0,
            Check::AtLeast,
            wall,
        ));
        loss_row(&mut rows);
    }
    Ok(rows)
}

/// Runs one bar, sampling (u, F, w) at every load step.
fn run_bar(comm: &Comm, scene: &Scene, loaded: &str, fixed: &str, x_i: f64) -> Result<Bar, String> {
    let mut samples = Vec::new();
    let mut joints: Option<Vec<(usize, f64, f64)>> = None;
    let (mut n, mut length, mut broken) = (0u64, 0.0, 0u64);
    let (_, summary) = run_mech(
        comm,
        scene,
        &Overrides::default(),
        &mut |_, sub, _, mech| {
            let (bl, bf) = (boundary(sub, loaded)?, boundary(sub, fixed)?);
            if joints.is_none() {
                let ext = sub
                    .node_xy
                    .iter()
                    .fold(0.0f64, |a, p| a.max(p[0].abs()).max(p[1].abs()));
                let js = interface_joints(mech, x_i, 1e-9 * comm.max(ext));
                n = comm.sum_u64(js.len() as u64);
                length = comm.sum(js.iter().map(|j| j.1).sum());
                joints = Some(js);
            }
            let js = joints.as_ref().expect("interface joints");
            let u = boundary_mean_displacement_of(comm, sub, mech, bl)[0]
                - boundary_mean_displacement_of(comm, sub, mech, bf)[0];
            let f = mech.boundary_reaction(comm, bl)[0];
            let w = mean_gap(comm, mech, js, 0).0;
            broken = comm.sum_u64(js.iter().filter(|j| mech.state.broken[j.0]).count() as u64);
            samples.push((u, f, w));
            Ok(())
        },
    )
    .map_err(|e| e.to_string())?;
    Ok(Bar {
        samples,
        summary,
        joints: n,
        length,
        broken,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steepest_fall_of_the_softening_curve() {
        let (fp, d) = steepest_softening();
        assert!((fp - 2.040).abs() < 1e-3, "{fp}");
        assert!((d - 0.145).abs() < 1e-3, "{d}");
    }

    #[test]
    fn no_loss_without_a_turning_point_and_some_with() {
        let (f_t, o_t, o_r) = (5e6, 2e-8, 2.6e-5);
        let steepest = f_t * 2.040 / (o_r - o_t);
        // c = 0.3 / steepest: stable; 3 / steepest: snaps back
        assert_eq!(snap_back_loss(0.3 / steepest, 0.01, o_t, o_r, f_t), 0.0);
        let loss = snap_back_loss(3.0 / steepest, 0.01, o_t, o_r, f_t);
        assert!(loss > 0.0, "{loss}");
        // at most the elastic energy stored at the peak
        assert!(loss < 0.01 * 3.0 / steepest * f_t * f_t / 2.0, "{loss}");
    }
}

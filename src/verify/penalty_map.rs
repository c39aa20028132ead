//! The penalty map (issue 12 item 3, "where the methods fail"): the joint penalty and the
//! contact penalty swept from 1 E to 10^4 E (`verify.params.penalty_factors`, multiples of
//! the first material's Young modulus), each measure against what the theory predicts.
//!
//! - `penalty = "joint"` (a jointed bar in tension on rollers, as `bar_modulus`): at every
//!   joint penalty `p` (normal and tangential) the apparent modulus `E_app = t / (axial
//!   strain from the end displacements)` and the central difference's stable step. The
//!   system is linear (unbreakable joints stay on their penalty line), so
//!   `E / E_app - 1 = c1 E / p + O((E / p)^2)`: the log-log slope of the deficit against `p`
//!   over the largest penalties is -1 (the `O(E / p)` correction to the slope is below 1e-3
//!   there) and `E_app -> E`. The measured critical step `2 / omega_max` (power iteration on
//!   the linearised mass-scaled stiffness) falls as `p^(-1/2)` once the joints dominate
//!   (`omega_max^2 = a p + b E + O(E^2 / p)`), and the code's estimate
//!   (`MechanicalProblem::stable_time_step`, the step above which a run is refused; the
//!   automatic step is `safety / 0.85` of it) never exceeds it.
//! - `penalty = "contact"` (blocks resting on a base under gravity, as `contact_stack`): at
//!   every contact penalty `p_c` the deepest penetration and the force across each interface.
//!   The contact pressure is set by the weight, the overlap by pressure over stiffness, so the
//!   penetration falls as `1 / p_c` (slope -1) and the interface force equals the weight above
//!   at every penalty. A contact penalty that would make the explicit step more than 10 times
//!   shorter than the elements and joints need is refused at the start, naming
//!   `contact.penalty` (`verify.params.refused_factor` at the joint penalty
//!   `refused_joint_factor`).
//!
//! With `verify.params.penalty_factor` (one value) the case runs that one penalty and reports
//! the measure `verify.params.measure` as the row `map value: ...` (the points of its
//! `[study]` chart); without it, the whole map and its verdicts.
//!
//! Owns nothing of the physics: it runs the scene through `mech_common::run_mech` and reads
//! the mechanical problem; the boundary mean displacement is `probes`', the weight and
//! contact force across each interface `mech_contact::interface_loads`, a pair's penetration
//! `contact::set::pair_penetration`.

use super::mech_common::{boundary, param, param_f64, param_str, run_mech};
use super::mech_contact::{centroid_y, interface_loads};
use super::probes::boundary_mean_displacement_of;
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{Scene, VerifySpec};
use crate::comm::Comm;
use crate::contact::set::pair_penetration;
use crate::coupled::{assemble_mechanics, mean_size, RunError};
use crate::mechanics::problem::{MechanicalCondition, MechanicalProblem};
use crate::model::distribute;
use crate::solver::Overrides;
use crate::subdomain::Subdomain;
use std::time::Instant;

/// Runs the penalty map of the case (`verify.params.penalty`: `joint` or `contact`).
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let file = scene.file.display().to_string();
    let target = param_str(scene, spec, "penalty", "joint")?;
    let e = young(scene)?;
    let single = match param(spec, "penalty_factor") {
        Some(_) => Some(param_f64(scene, spec, "penalty_factor", 1.0)?),
        None => None,
    };
    let factors = match single {
        Some(f) => vec![f],
        None => param_list(scene, spec, "penalty_factors")?,
    };
    if factors.is_empty() || factors.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(format!(
            "{file}: verify.params.penalty_factors must be positive multiples of E, got {factors:?}"
        ));
    }
    if single.is_none() && factors.len() < 3 {
        return Err(format!(
            "{file}: verify.params.penalty_factors needs at least three penalties (the slopes \
             are taken over the largest)"
        ));
    }
    match target.as_str() {
        "joint" => {
            let points = factors
                .iter()
                .map(|&f| joint_point(comm, scene, spec, e, f))
                .collect::<Result<Vec<_>, _>>()?;
            match single {
                Some(_) => joint_value(scene, spec, &points[0]),
                None => joint_rows(scene, spec, &points),
            }
        }
        "contact" => {
            let points = factors
                .iter()
                .map(|&f| contact_point(comm, scene, spec, e, f))
                .collect::<Result<Vec<_>, _>>()?;
            match single {
                Some(_) => contact_value(scene, spec, &points[0]),
                None => contact_rows(scene, spec, &points),
            }
        }
        other => Err(format!(
            "{file}: verify.params.penalty = '{other}' is unknown (joint or contact)"
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// parameters

fn param_list(scene: &Scene, spec: &VerifySpec, key: &str) -> Result<Vec<f64>, String> {
    let bad = || {
        format!(
            "{}: verify.params.{key} must be an array of numbers",
            scene.file.display()
        )
    };
    match param(spec, key) {
        None => Err(format!(
            "{}: the penalty map needs verify.params.{key} (or penalty_factor, one point)",
            scene.file.display()
        )),
        Some(v) => v
            .as_array()
            .ok_or_else(bad)?
            .iter()
            .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(bad),
    }
}

/// The first material's Young modulus (the penalties' unit).
fn young(scene: &Scene) -> Result<f64, String> {
    scene
        .materials
        .first()
        .and_then(|m| m.young_modulus)
        .ok_or_else(|| {
            format!(
                "{}: the penalty map needs `young_modulus` in the first [[material]]",
                scene.file.display()
            )
        })
}

/// The least-squares slope of `ln y` against `ln x`.
pub fn log_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|&(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// Global x extent of the initial mesh.
fn x_extent(comm: &Comm, sub: &Subdomain) -> f64 {
    let (lo, hi) = sub
        .node_xy
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[0]), hi.max(p[0]))
        });
    comm.max(hi) - comm.min(lo)
}

// ---------------------------------------------------------------------------------------------
// joint penalty: the bar's apparent modulus and the stable step

/// One joint penalty of the map.
struct JointPoint {
    factor: f64,
    /// `E_app / E`.
    modulus: f64,
    /// The code's estimate (the refusal threshold), the automatic step, the measured limit.
    estimate: f64,
    automatic: f64,
    limit: f64,
    /// The smallest triangle altitude over the P-wave speed: the limit without joints' scale.
    element_step: f64,
    unconverged: u64,
    wall: f64,
}

fn joint_point(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    e: f64,
    f: f64,
) -> Result<JointPoint, String> {
    let file = scene.file.display().to_string();
    let start = Instant::now();
    let fixed_x = param_str(scene, spec, "fixed_x", "left")?;
    let loaded = param_str(scene, spec, "loaded", "right")?;
    let iterations = param_f64(scene, spec, "iterations", 3000.0)? as usize;
    let me = scene
        .mechanics
        .as_ref()
        .ok_or_else(|| format!("{file}: the joint penalty map needs mechanics"))?;
    let traction = me
        .conditions
        .iter()
        .find_map(|(n, c)| match (n == &loaded, c) {
            (true, MechanicalCondition::Traction { tx, ty }) if *ty == 0.0 => Some(*tx),
            _ => None,
        })
        .ok_or_else(|| {
            format!(
                "{file}: the joint penalty map needs a traction (tx, ty = 0) on boundary \
                 '{loaded}' (verify.params.loaded)"
            )
        })?;
    let mut s = scene.clone();
    for m in &mut s.materials {
        let em = m.young_modulus.unwrap_or(e);
        m.normal_penalty = Some(f * em);
        m.tangential_penalty = Some(f * em);
    }
    // the stable step, undamped (the damping only lowers the estimate: 2 m / mu)
    let mut undamped = s.clone();
    if let Some(me) = undamped.mechanics.as_mut() {
        me.damping = Some(0.0);
    }
    let (sub, _) = distribute(comm, &undamped, None)?;
    let mut mech = assemble_mechanics(comm, &undamped, &sub)?;
    let estimate = mech.stable_time_step(comm);
    let element_step = {
        // the estimate without penalties, over its 0.85
        let mats = mech.mats.clone();
        let hmin = comm.min(mech.geom.size.iter().copied().fold(f64::INFINITY, f64::min));
        let m = mats
            .iter()
            .map(|m| (m.wave_modulus() / m.density).sqrt())
            .fold(0.0, f64::max);
        hmin / m
    };
    let limit = 2.0 / super::mech_fracture::omega_max_squared(comm, &mut mech, iterations).sqrt();
    drop(mech);
    // the apparent modulus: the quasi-static equilibrium under the traction
    let mut modulus = f64::NAN;
    let end = s.end_time;
    let (_, summary) = run_mech(comm, &s, &Overrides::default(), &mut |t, sub, _, mech| {
        if t < end {
            return Ok(());
        }
        let a = boundary_mean_displacement_of(comm, sub, mech, boundary(sub, &fixed_x)?);
        let b = boundary_mean_displacement_of(comm, sub, mech, boundary(sub, &loaded)?);
        let strain = (b[0] - a[0]) / x_extent(comm, sub);
        modulus = traction / strain / e;
        Ok(())
    })
    .map_err(|e| format!("{file}: joint penalty {f} E: {e}"))?;
    Ok(JointPoint {
        factor: f,
        modulus,
        estimate,
        automatic: me.safety / 0.85 * estimate,
        limit,
        element_step,
        unconverged: summary.unconverged_relaxations,
        wall: start.elapsed().as_secs_f64(),
    })
}

/// One point of the study: the measure `verify.params.measure` (`modulus`: E / E_app - 1;
/// `limit`: 2 / omega_max over h_min / c; `estimate`: the estimate over 2 / omega_max).
fn joint_value(scene: &Scene, spec: &VerifySpec, p: &JointPoint) -> Result<Vec<Row>, String> {
    let measure = param_str(scene, spec, "measure", "modulus")?;
    let f = p.factor;
    let (value, what) = match measure.as_str() {
        "modulus" => (1.0 / p.modulus - 1.0, "E / E_app - 1"),
        "limit" => (
            p.limit / p.element_step,
            "measured limit 2/omega_max over h_min / c",
        ),
        "estimate" => (
            p.estimate / p.limit,
            "estimate / measured limit 2/omega_max",
        ),
        other => {
            return Err(format!(
                "{}: verify.params.measure = '{other}' is unknown for the joint map (modulus, \
                 limit, estimate)",
                scene.file.display()
            ))
        }
    };
    Ok(vec![
        Row::new(
            &scene.name,
            &format!("map value: p = {f} E: {what}"),
            value,
            f64::INFINITY,
            Check::AtMost,
            p.wall,
        ),
        Row::new(
            &scene.name,
            &format!("p = {f} E: estimate / measured limit 2/omega_max (theory: <= 1)"),
            p.estimate / p.limit,
            1.0,
            Check::AtMost,
            p.wall,
        ),
        Row::new(
            &scene.name,
            &format!("p = {f} E: equilibria that missed the tolerance"),
            p.unconverged as f64,
            0.0,
            Check::AtMost,
            p.wall,
        ),
    ])
}

fn joint_rows(scene: &Scene, spec: &VerifySpec, points: &[JointPoint]) -> Result<Vec<Row>, String> {
    let case = scene.name.as_str();
    let slope_tol = param_f64(scene, spec, "slope_tolerance", spec.tolerance)?;
    let modulus_tol = param_f64(scene, spec, "modulus_tolerance", 1e-3)?;
    let wall: f64 = points.iter().map(|p| p.wall).sum();
    let mut rows = Vec::new();
    for p in points {
        let f = p.factor;
        rows.push(Row::new(
            case,
            &format!(
                "p = {f} E: E / E_app - 1 (measured; E_app / E = {:.6})",
                p.modulus
            ),
            1.0 / p.modulus - 1.0,
            f64::INFINITY,
            Check::AtMost,
            p.wall,
        ));
        rows.push(Row::new(
            case,
            &format!(
                "p = {f} E: measured limit 2/omega_max {:.4e} s (measured; h_min / c = {:.4e} s)",
                p.limit, p.element_step
            ),
            p.limit,
            f64::INFINITY,
            Check::AtMost,
            p.wall,
        ));
        rows.push(Row::new(
            case,
            &format!(
                "p = {f} E: estimate {:.4e} s (automatic step {:.4e} s) / measured limit \
                 (theory: <= 1, the guard is safe)",
                p.estimate, p.automatic
            ),
            p.estimate / p.limit,
            1.0,
            Check::AtMost,
            p.wall,
        ));
        rows.push(Row::new(
            case,
            &format!("p = {f} E: equilibria that missed the tolerance"),
            p.unconverged as f64,
            0.0,
            Check::AtMost,
            p.wall,
        ));
    }
    // the slopes over the largest penalties
    let mut by_p: Vec<&JointPoint> = points.iter().collect();
    by_p.sort_by(|a, b| a.factor.total_cmp(&b.factor));
    // the deficit's slope over the largest penalties whose deficit the solver resolves
    // (`modulus_slope_max`: at 10^4 E the deficit, 1.8e-4, is within a few times the error
    // a relative residual of 1e-6 leaves in E_app, 3e-6 to 4e-5 with the rank count)
    let resolved_max = param_f64(scene, spec, "modulus_slope_max", f64::INFINITY)?;
    let resolved: Vec<&JointPoint> = by_p
        .iter()
        .copied()
        .filter(|p| p.factor <= resolved_max)
        .collect();
    if resolved.len() < 3 {
        return Err(format!(
            "{}: verify.params.modulus_slope_max leaves fewer than three penalties for the \
             modulus slope",
            scene.file.display()
        ));
    }
    let span_of =
        |pts: &[&JointPoint]| format!("{} E .. {} E", pts[0].factor, pts[pts.len() - 1].factor);
    for k in [2, 3] {
        let pts = &resolved[resolved.len() - k..];
        let span = span_of(pts);
        let d: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.factor, 1.0 / p.modulus - 1.0))
            .collect();
        let slope = log_slope(&d);
        rows.push(Row::new(
            case,
            &format!(
                "log-log slope of E / E_app - 1 against p over {span}: {slope:.5}, |slope + 1| \
                 (theory: -1)"
            ),
            (slope + 1.0).abs(),
            slope_tol,
            Check::AtMost,
            wall,
        ));
        let pts = &by_p[by_p.len() - k..];
        let span = span_of(pts);
        let l: Vec<(f64, f64)> = pts.iter().map(|p| (p.factor, p.limit)).collect();
        let slope = log_slope(&l);
        rows.push(Row::new(
            case,
            &format!(
                "log-log slope of the measured limit 2/omega_max against p over {span}: \
                 {slope:.5}, |slope + 1/2| (theory: -1/2)"
            ),
            (slope + 0.5).abs(),
            slope_tol,
            Check::AtMost,
            wall,
        ));
    }
    let top = by_p[by_p.len() - 1];
    rows.push(Row::new(
        case,
        &format!(
            "p = {} E (the largest): |E_app / E - 1| (theory: -> 0 as E / p)",
            top.factor
        ),
        (top.modulus - 1.0).abs(),
        modulus_tol,
        Check::AtMost,
        wall,
    ));
    Ok(rows)
}

// ---------------------------------------------------------------------------------------------
// contact penalty: penetration and interface forces of a stack at rest

struct ContactPoint {
    factor: f64,
    /// The run was refused at the start for the step the penalty needs, and the guard's rule
    /// predicts it: the stable step with the contact over the one without,
    /// `sqrt((M + p_j + 5 p_c) / (M + p_j))`, above 10.
    refused: bool,
    step_ratio: f64,
    /// Deepest penetration over the mean element size.
    penetration: f64,
    /// The pairs' deepest penetrations weighted by their forces, over the mean element size.
    mean_penetration: f64,
    /// The mean approach of the two faces of each interface over the length they share
    /// (lower face's mean y displacement minus the upper's), the mean over the interfaces,
    /// over the mean element size.
    closure: f64,
    /// `|force / weight above - 1|` per interface.
    force_error: Vec<f64>,
    unconverged: u64,
    wall: f64,
}

fn contact_point(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    e: f64,
    f: f64,
) -> Result<ContactPoint, String> {
    let file = scene.file.display().to_string();
    let start = Instant::now();
    let me = scene
        .mechanics
        .as_ref()
        .ok_or_else(|| format!("{file}: the contact penalty map needs mechanics"))?;
    let g = me.gravity[1].abs();
    let rho = scene.materials[0].density;
    let levels = param_list(scene, spec, "interfaces")?;
    if levels.is_empty() {
        return Err(format!(
            "{file}: the contact penalty map needs verify.params.interfaces (y of each \
             interface)"
        ));
    }
    let mut s = scene.clone();
    let c = s
        .contact
        .as_mut()
        .ok_or_else(|| format!("{file}: the contact penalty map needs physics.contact = true"))?;
    c.penalty = Some(f * e);
    c.tangential_penalty = None;
    // the guard's rule from the materials: P-wave modulus and the largest joint penalty
    let (sub, _) = distribute(comm, &s, None)?;
    let wave = assemble_mechanics(comm, &s, &sub)?
        .mats
        .iter()
        .map(|m| m.wave_modulus())
        .fold(0.0, f64::max);
    drop(sub);
    let p_j = s
        .materials
        .iter()
        .map(|m| {
            let pn = m
                .normal_penalty
                .unwrap_or(100.0 * m.young_modulus.unwrap_or(e));
            pn.max(m.tangential_penalty.unwrap_or(pn))
        })
        .fold(0.0, f64::max);
    let step_ratio = ((wave + p_j + 5.0 * f * e) / (wave + p_j)).sqrt();
    let mut forces = vec![0.0; levels.len()];
    let mut weights = vec![0.0; levels.len()];
    let mut depth = 0.0;
    let mut mean_depth = 0.0;
    let mut closure = 0.0;
    let faces = match (param(spec, "lower_faces"), param(spec, "upper_faces")) {
        (Some(l), Some(u)) => {
            let names = |v: &toml::Value| -> Option<Vec<String>> {
                v.as_array()?
                    .iter()
                    .map(|x| x.as_str().map(str::to_string))
                    .collect()
            };
            match (names(l), names(u)) {
                (Some(l), Some(u)) if l.len() == u.len() && !l.is_empty() => {
                    l.into_iter().zip(u).collect::<Vec<_>>()
                }
                _ => {
                    return Err(format!(
                        "{file}: verify.params.lower_faces and upper_faces must be arrays of \
                         boundary names of one length (the two faces of each interface)"
                    ))
                }
            }
        }
        _ => {
            return Err(format!(
                "{file}: the contact penalty map needs verify.params.lower_faces and \
                 upper_faces (the boundaries on either side of each interface)"
            ))
        }
    };
    let mut h = 0.0;
    // the weight above each interface and the contact force across it
    let run = run_mech(comm, &s, &Overrides::default(), &mut |_, sub, _, m| {
        h = mean_size(comm, sub);
        (weights, forces) = interface_loads(comm, sub, m, &levels, rho * g);
        let mut d = 0.0;
        let mut weighted = [0.0; 2];
        if let Some(c) = &m.contact {
            // pairs across an interface only: triangles of one block that touch at a corner
            // overlap by the joints' compliance, not the contact's
            for (p, &[a, b]) in c.pairs.iter().enumerate() {
                let (ya, yb) = (centroid_y(m, a), centroid_y(m, b));
                let across = levels.iter().any(|&y| (ya - y) * (yb - y) < 0.0);
                if c.touching[p] && across {
                    let f = c.pair_force(p);
                    let f = f[0].hypot(f[1]);
                    let dp = pair_penetration([a, b], &m.x, &m.y);
                    weighted[0] += f * dp;
                    weighted[1] += f;
                    d = f64::max(d, dp);
                }
            }
        }
        comm.sum_slice(&mut weighted);
        mean_depth = weighted[0] / weighted[1];
        let mut c = 0.0;
        for (lo, up) in &faces {
            let (bl, bu) = (boundary(sub, lo)?, boundary(sub, up)?);
            let (a, b) = (face_range(comm, sub, bl), face_range(comm, sub, bu));
            let range = [a[0].max(b[0]), a[1].min(b[1])];
            c += face_mean_uy(comm, sub, m, bl, range) - face_mean_uy(comm, sub, m, bu, range);
        }
        closure = c / faces.len() as f64;
        depth = comm.max(d);
        Ok(())
    });
    let (refused, summary) = match run {
        Ok((_, summary)) => (false, summary),
        Err(RunError::Other(m)) if m.contains("lower contact.penalty") => {
            (true, Default::default())
        }
        Err(e) => return Err(format!("{file}: contact penalty {f} E: {e}")),
    };
    Ok(ContactPoint {
        factor: f,
        refused,
        step_ratio,
        penetration: depth / h,
        mean_penetration: mean_depth / h,
        closure: closure / h,
        force_error: forces
            .iter()
            .zip(&weights)
            .map(|(f, w)| (f / w - 1.0).abs())
            .collect(),
        unconverged: summary.unconverged_relaxations,
        wall: start.elapsed().as_secs_f64(),
    })
}

/// The x range of boundary `b`'s nodes, global.
fn face_range(comm: &Comm, sub: &Subdomain, b: usize) -> [f64; 2] {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for e in sub
        .boundary_edges
        .iter()
        .filter(|e| e.boundary as usize == b)
    {
        let t = e.tri as usize;
        for k in [e.edge as usize, (e.edge as usize + 1) % 3] {
            lo = lo.min(sub.node_xy[3 * t + k][0]);
            hi = hi.max(sub.node_xy[3 * t + k][0]);
        }
    }
    [comm.min(lo), comm.max(hi)]
}

/// Length-weighted mean y displacement of boundary `b` over its part within the x range
/// `r` (edges clipped to it), global.
fn face_mean_uy(comm: &Comm, sub: &Subdomain, m: &MechanicalProblem, b: usize, r: [f64; 2]) -> f64 {
    let mut s = [0.0; 2];
    for e in sub
        .boundary_edges
        .iter()
        .filter(|e| e.boundary as usize == b)
    {
        let t = e.tri as usize;
        let (i, j) = (3 * t + e.edge as usize, 3 * t + (e.edge as usize + 1) % 3);
        let (xi, xj) = (m.x0[i], m.x0[j]);
        let (ui, uj) = (m.y[i] - m.y0[i], m.y[j] - m.y0[j]);
        // the clipped part of the edge, u linear along it
        let (a, b) = (xi.min(xj).max(r[0]), xi.max(xj).min(r[1]));
        if b <= a || xj == xi {
            continue;
        }
        let u = |x: f64| ui + (uj - ui) * (x - xi) / (xj - xi);
        s[0] += (b - a) * 0.5 * (u(a) + u(b));
        s[1] += b - a;
    }
    comm.sum_slice(&mut s);
    s[0] / s[1]
}

fn contact_point_rows(case: &str, tol: f64, p: &ContactPoint, rows: &mut Vec<Row>) {
    let f = p.factor;
    let predicted = p.step_ratio > 10.0;
    rows.push(Row::new(
        case,
        &format!(
            "p_c = {f} E: refused at the start naming contact.penalty: {} (the rule: stable \
             step without / with the contact sqrt((M + p_j + 5 p_c) / (M + p_j)) = {:.2} > 10: \
             {}); 1 = they differ",
            if p.refused { "yes" } else { "no" },
            p.step_ratio,
            if predicted { "yes" } else { "no" }
        ),
        (p.refused != predicted) as u8 as f64,
        0.0,
        Check::AtMost,
        p.wall,
    ));
    if p.refused {
        return;
    }
    let worst = p.force_error.iter().copied().fold(0.0, f64::max);
    rows.push(Row::new(
        case,
        &format!(
            "p_c = {f} E: largest |interface force / weight above - 1| of {} interfaces \
             (theory: 0)",
            p.force_error.len()
        ),
        worst,
        tol,
        Check::AtMost,
        p.wall,
    ));
    rows.push(Row::new(
        case,
        &format!("p_c = {f} E: equilibria that missed the tolerance"),
        p.unconverged as f64,
        0.0,
        Check::AtMost,
        p.wall,
    ));
}

/// One point of the study: `measure = "penetration"` (deepest penetration / h) or `"force"`
/// (the largest interface force error).
fn contact_value(scene: &Scene, spec: &VerifySpec, p: &ContactPoint) -> Result<Vec<Row>, String> {
    let measure = param_str(scene, spec, "measure", "penetration")?;
    let value = match measure.as_str() {
        "penetration" => p.penetration,
        "mean_penetration" => p.mean_penetration,
        "closure" => p.closure,
        "force" => p.force_error.iter().copied().fold(0.0, f64::max),
        other => {
            return Err(format!(
                "{}: verify.params.measure = '{other}' is unknown for the contact map \
                 (penetration, mean_penetration, closure, force)",
                scene.file.display()
            ))
        }
    };
    let mut rows = vec![Row::new(
        &scene.name,
        &format!(
            "map value: p_c = {} E: {}",
            p.factor,
            if measure == "force" {
                "|interface force / weight - 1|"
            } else {
                "max penetration / h"
            }
        ),
        value,
        f64::INFINITY,
        Check::AtMost,
        p.wall,
    )];
    contact_point_rows(&scene.name, spec.tolerance, p, &mut rows);
    Ok(rows)
}

fn contact_rows(
    scene: &Scene,
    spec: &VerifySpec,
    points: &[ContactPoint],
) -> Result<Vec<Row>, String> {
    let case = scene.name.as_str();
    let slope_tol = param_f64(scene, spec, "slope_tolerance", 0.03)?;
    let wall: f64 = points.iter().map(|p| p.wall).sum();
    let mut rows = Vec::new();
    for p in points {
        contact_point_rows(case, spec.tolerance, p, &mut rows);
        if p.refused {
            continue;
        }
        rows.push(Row::new(
            case,
            &format!("p_c = {} E: max penetration / h (measured)", p.factor),
            p.penetration,
            f64::INFINITY,
            Check::AtMost,
            p.wall,
        ));
        rows.push(Row::new(
            case,
            &format!(
                "p_c = {} E: force-weighted mean penetration / h (measured)",
                p.factor
            ),
            p.mean_penetration,
            f64::INFINITY,
            Check::AtMost,
            p.wall,
        ));
        rows.push(Row::new(
            case,
            &format!(
                "p_c = {} E: mean closure of the interfaces / h (measured)",
                p.factor
            ),
            p.closure,
            f64::INFINITY,
            Check::AtMost,
            p.wall,
        ));
    }
    let mut by_p: Vec<&ContactPoint> = points.iter().filter(|p| !p.refused).collect();
    by_p.sort_by(|a, b| a.factor.total_cmp(&b.factor));
    if by_p.len() < 2 {
        return Err(format!(
            "{}: fewer than two contact penalties ran (the others refused): no slope",
            scene.file.display()
        ));
    }
    // asserted over every penalty that ran (the closure's 1 / p_c holds while the faces touch
    // everywhere: from ~10 E on the bodies' own elastic mismatch, where the faces lift, is a
    // few % of it); over the two largest measured only
    let n = by_p.len();
    let ks = if n > 2 { vec![2, n] } else { vec![n] };
    for k in ks {
        let pts = &by_p[n - k..];
        // the closure is the interface's mean overlap, the mean pressure over the contact's
        // stiffness: 1 / p_c while the faces touch everywhere; the deepest vertex sits at a
        // corner where the bodies' own deformation shares in the overlap (measured only)
        type Get = fn(&ContactPoint) -> f64;
        for (what, get, tol) in [
            (
                "mean closure of the interfaces",
                (|p: &ContactPoint| p.closure) as Get,
                if k == n { slope_tol } else { f64::INFINITY },
            ),
            (
                "max penetration (measured)",
                |p: &ContactPoint| p.penetration,
                f64::INFINITY,
            ),
            (
                "force-weighted mean penetration (measured)",
                |p: &ContactPoint| p.mean_penetration,
                f64::INFINITY,
            ),
        ] {
            let d: Vec<(f64, f64)> = pts.iter().map(|p| (p.factor, get(p))).collect();
            let slope = log_slope(&d);
            rows.push(Row::new(
                case,
                &format!(
                    "log-log slope of the {what} against p_c over {} E .. {} E: {slope:.5}, \
                     |slope + 1| (theory: -1)",
                    pts[0].factor,
                    pts[k - 1].factor
                ),
                (slope + 1.0).abs(),
                tol,
                Check::AtMost,
                wall,
            ));
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law() {
        let p: Vec<(f64, f64)> = [1.0, 10.0, 100.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(-0.5)))
            .collect();
        assert!((log_slope(&p) + 0.5).abs() < 1e-12);
        assert!((log_slope(&p[1..]) + 0.5).abs() < 1e-12);
    }
}

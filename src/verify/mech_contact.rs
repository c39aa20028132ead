//! Contact verification cases (Munjiza potential contact, Coulomb friction):
//!
//! - `contact_collision`: two free elastic blocks fly at each other (no damping, no
//!   friction): the total energy (kinetic + elastic + joints) after they separate against the
//!   energy before, the energy balance during the impact (stored minus the work of the
//!   contact forces), the momentum (round-off), and the restitution (an elastic impact
//!   reverses the relative velocity).
//! - `contact_incline`: a block on a fixed plane under gravity tilted by the slope angle:
//!   the acceleration along the slope against `g (sin t - mu cos t)` (a fit of the block's
//!   velocity), and, with a friction coefficient above `tan t`, a block that stays put.
//! - `contact_stack`: blocks stacked on a fixed base under gravity, relaxed to rest: the
//!   contact force across each interface against the weight above it, and the penetration
//!   against the element size.
//! - `contact_brazilian`: a Brazilian disk loaded past failure with contact on: at no output
//!   does any pair of triangles overlap by more than a set fraction of the element size.
//! - `contact_heat`: a plate with a pre-existing crack between walls, hot on one side: pressed
//!   closed (heated above its stress-free temperature) the crack conducts with the contact
//!   conductance (series solution), pulled open (cooled) it insulates.

use super::mech_common::{param, param_f64, run_mech, unconverged_row};
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{MeshSource, Scene, VerifySpec};
use crate::comm::Comm;
use crate::coupled::mean_size;
use crate::mechanics::problem::MechanicalProblem;
use crate::solver::Overrides;
use crate::subdomain::Subdomain;
use std::time::Instant;

/// Runs the case of `spec.kind`.
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    if scene.contact.is_none() {
        return Err(format!(
            "{}: a contact case needs physics.contact = true",
            scene.file.display()
        ));
    }
    match spec.kind.as_str() {
        "contact_collision" => collision(comm, scene, spec),
        "contact_incline" => incline(comm, scene, spec),
        "contact_stack" => stack(comm, scene, spec),
        "contact_brazilian" => brazilian(comm, scene, spec),
        "contact_heat" => heat(comm, scene, spec),
        other => Err(format!(
            "{}: verify.kind = '{other}' is not a contact case (contact_collision, \
             contact_incline, contact_stack, contact_brazilian, contact_heat)",
            scene.file.display()
        )),
    }
}

/// Region index by name.
fn region(sub: &Subdomain, name: &str) -> Result<u32, String> {
    sub.region_names
        .iter()
        .position(|n| n == name)
        .map(|r| r as u32)
        .ok_or_else(|| format!("the mesh has no region '{name}'"))
}

/// Global mass, momentum and mass-weighted mean displacement of the nodes of region `r`
/// (`None`: every region): `[m, px, py, m ux, m uy]`.
fn region_motion(comm: &Comm, sub: &Subdomain, m: &MechanicalProblem, r: Option<u32>) -> [f64; 5] {
    let mut s = [0.0; 5];
    for t in 0..m.n_tri {
        if r.is_some_and(|r| sub.tri_region[t] != r) {
            continue;
        }
        for c in 0..3 {
            let i = 3 * t + c;
            let mi = m.node_mass(i);
            s[0] += mi;
            s[1] += mi * m.vx[i];
            s[2] += mi * m.vy[i];
            s[3] += mi * (m.x[i] - m.x0[i]);
            s[4] += mi * (m.y[i] - m.y0[i]);
        }
    }
    comm.sum_slice(&mut s);
    s
}

/// Global count of touching pairs and the deepest penetration (m).
fn contact_state(comm: &Comm, m: &MechanicalProblem) -> (u64, f64) {
    match &m.contact {
        Some(c) => (
            comm.sum_u64(c.stats.touching as u64),
            comm.max(c.max_penetration(&m.x, &m.y)),
        ),
        None => (0, 0.0),
    }
}

fn collision(comm: &Comm, scene: &Scene, spec: &VerifySpec) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    // per output: t, stored energy, contact work, px, py, v_left, v_right, gap
    let mut rec: Vec<[f64; 8]> = Vec::new();
    let mut scale = 0.0;
    let (_, summary) = run_mech(comm, scene, &Overrides::default(), &mut |t, sub, _, m| {
        let e = m.energies(comm);
        let all = region_motion(comm, sub, m, None);
        let l = region_motion(comm, sub, m, Some(region(sub, "left_block")?));
        let r = region_motion(comm, sub, m, Some(region(sub, "right_block")?));
        if rec.is_empty() {
            // momentum scale: sum of |m v| at the start
            scale = l[1].abs() + r[1].abs();
        }
        // the gap between the blocks: right block's smallest x minus left block's largest
        let (rl, rr) = (region(sub, "left_block")?, region(sub, "right_block")?);
        let (mut xl, mut xr) = (f64::NEG_INFINITY, f64::INFINITY);
        for t in 0..m.n_tri {
            for c in 0..3 {
                let x = m.x[3 * t + c];
                if sub.tri_region[t] == rl {
                    xl = xl.max(x);
                } else if sub.tri_region[t] == rr {
                    xr = xr.min(x);
                }
            }
        }
        let gap = comm.min(xr) - comm.max(xl);
        rec.push([
            t,
            e.kinetic + e.elastic + e.joint,
            e.contact_work,
            all[1],
            all[2],
            l[1] / l[0],
            r[1] / r[0],
            gap,
        ]);
        Ok(())
    })?;
    let wall = start.elapsed().as_secs_f64();
    let case = &scene.name;
    let first = rec.first().ok_or("no output")?;
    let last = rec.last().ok_or("no output")?;
    let e0 = first[1];
    let touched = rec.iter().any(|r| r[7] < 0.0);
    let separated = last[7] > 0.0;
    let balance = rec
        .iter()
        .map(|r| (r[1] - r[2] - e0).abs() / e0)
        .fold(0.0, f64::max);
    let momentum = rec
        .iter()
        .map(|r| (r[3] - first[3]).hypot(r[4] - first[4]) / scale)
        .fold(0.0, f64::max);
    let restitution = -(last[5] - last[6]) / (first[5] - first[6]);
    Ok(vec![
        Row::new(
            case,
            "blocks overlapped in contact, then separated (1 = yes)",
            (touched && separated) as u8 as f64,
            1.0,
            Check::AtLeast,
            wall,
        ),
        Row::new(
            case,
            "|E_after - E_before| / E_before (kinetic + elastic + joints)",
            (last[1] - e0).abs() / e0,
            spec.tolerance,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            "max over the impact |E - W_contact - E_before| / E_before",
            balance,
            spec.tolerance,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            "max |P - P_0| / sum |m v_0| (momentum)",
            momentum,
            param_f64(scene, spec, "momentum_tolerance", 1e-10)?,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            &format!(
                "restitution -(v_l - v_r)_after / (v_l - v_r)_before ({} steps)",
                summary.mechanical_steps
            ),
            restitution,
            param_f64(scene, spec, "min_restitution", 0.95)?,
            Check::AtLeast,
            wall,
        ),
    ])
}

/// Least-squares slope of `v(t)`.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (st, sv) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mt, mv) = (st / n, sv / n);
    let (mut num, mut den) = (0.0, 0.0);
    for p in points {
        num += (p.0 - mt) * (p.1 - mv);
        den += (p.0 - mt) * (p.0 - mt);
    }
    num / den
}

/// One incline run: the block's (t, vx, ux) at every output.
fn incline_run(comm: &Comm, scene: &Scene) -> Result<(Vec<[f64; 3]>, u64), String> {
    let mut rec = Vec::new();
    let (_, s) = run_mech(comm, scene, &Overrides::default(), &mut |t, sub, _, m| {
        let b = region_motion(comm, sub, m, Some(region(sub, "block")?));
        rec.push([t, b[1] / b[0], b[3] / b[0]]);
        Ok(())
    })?;
    Ok((rec, s.mechanical_steps))
}

fn incline(comm: &Comm, scene: &Scene, spec: &VerifySpec) -> Result<Vec<Row>, String> {
    let me = scene.mechanics.as_ref().ok_or("needs mechanics")?;
    let [gx, gy] = me.gravity;
    let c = scene.contact.as_ref().ok_or("needs contact")?;
    let mu = c.friction.ok_or_else(|| {
        format!(
            "{}: contact_incline needs contact.friction",
            scene.file.display()
        )
    })?;
    let angle = gx.atan2(-gy).to_degrees();
    let exact = gx - mu * gy.abs();
    let fit_from = param_f64(scene, spec, "fit_from", 0.0)?;
    // the sliding run at every penalty of verify.params.penalties (default the case's)
    let penalties: Vec<Option<f64>> = match param(spec, "penalties") {
        Some(v) => v
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_float()).map(Some).collect())
            .unwrap_or_default(),
        None => vec![None],
    };
    let case = &scene.name;
    let mut rows = Vec::new();
    for pen in penalties {
        let t0 = Instant::now();
        let mut s = scene.clone();
        if let (Some(p), Some(c)) = (pen, s.contact.as_mut()) {
            c.penalty = Some(p);
        }
        let (rec, steps) = incline_run(comm, &s)?;
        let pts: Vec<(f64, f64)> = rec
            .iter()
            .filter(|r| r[0] >= fit_from)
            .map(|r| (r[0], r[1]))
            .collect();
        if pts.len() < 3 {
            return Err(format!(
                "{}: too few outputs after verify.params.fit_from",
                scene.file.display()
            ));
        }
        let a = slope(&pts);
        let label = pen.map_or(String::new(), |p| format!("penalty {p:.1e} Pa, "));
        rows.push(Row::new(
            case,
            &format!(
                "sliding ({label}slope {angle:.1} deg, mu {mu}): |a / (g (sin - mu cos)) - 1|, \
                 a = {a:.4} m/s^2 ({steps} steps)"
            ),
            (a / exact - 1.0).abs(),
            spec.tolerance,
            Check::AtMost,
            t0.elapsed().as_secs_f64(),
        ));
    }
    // below the friction angle: the same block stays put
    let stick = param_f64(scene, spec, "stick_friction", 0.0)?;
    if stick > 0.0 {
        if stick <= gx / gy.abs() {
            return Err(format!(
                "{}: verify.params.stick_friction must exceed tan(slope) = {:.4}",
                scene.file.display(),
                gx / gy.abs()
            ));
        }
        let t1 = Instant::now();
        let mut s = scene.clone();
        if let Some(c) = s.contact.as_mut() {
            c.friction = Some(stick);
        }
        let (rec, _) = incline_run(comm, &s)?;
        let last = rec.last().ok_or("no output")?;
        let free = 0.5 * gx * last[0] * last[0];
        let moved = rec.iter().map(|r| r[2].abs()).fold(0.0, f64::max);
        rows.push(Row::new(
            case,
            &format!(
                "at rest (mu {stick} > tan {angle:.1} deg): max |u_slope| / (g sin t T^2 / 2)"
            ),
            moved / free,
            param_f64(scene, spec, "stick_tolerance", 1e-3)?,
            Check::AtMost,
            t1.elapsed().as_secs_f64(),
        ));
    }
    Ok(rows)
}

fn stack(comm: &Comm, scene: &Scene, spec: &VerifySpec) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let me = scene.mechanics.as_ref().ok_or("needs mechanics")?;
    let g = me.gravity[1].abs();
    let rho = scene.materials[0].density;
    let levels: Vec<f64> = match param(spec, "interfaces") {
        Some(v) => v
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_float()).collect())
            .unwrap_or_default(),
        None => Vec::new(),
    };
    if levels.is_empty() {
        return Err(format!(
            "{}: contact_stack needs verify.params.interfaces (y of each interface)",
            scene.file.display()
        ));
    }
    let mut forces = vec![0.0; levels.len()];
    let mut weights = vec![0.0; levels.len()];
    let mut depth = 0.0;
    let mut h = 0.0;
    let (_, summary) = run_mech(comm, scene, &Overrides::default(), &mut |_, sub, _, m| {
        h = mean_size(comm, sub);
        (weights, forces) = interface_loads(comm, sub, m, &levels, rho * g);
        depth = contact_state(comm, m).1;
        Ok(())
    })?;
    let wall = start.elapsed().as_secs_f64();
    let case = &scene.name;
    let mut rows = Vec::new();
    for (k, &y) in levels.iter().enumerate() {
        rows.push(Row::new(
            case,
            &format!("interface y = {y}: |contact force / weight above - 1|"),
            (forces[k] / weights[k] - 1.0).abs(),
            spec.tolerance,
            Check::AtMost,
            wall,
        ));
    }
    rows.push(Row::new(
        case,
        "max penetration / element size",
        depth / h,
        param_f64(scene, spec, "max_penetration", 0.01)?,
        Check::AtMost,
        wall,
    ));
    rows.push(unconverged_row(case, &summary, wall));
    Ok(rows)
}

/// The weight above each interface `levels` (y; initial areas times `rho_g`) and the contact
/// force across it (the y forces on the upper triangles of the touching pairs that straddle
/// it), global (collective). Shared with the contact penalty map.
pub fn interface_loads(
    comm: &Comm,
    sub: &Subdomain,
    m: &MechanicalProblem,
    levels: &[f64],
    rho_g: f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut w = vec![0.0; levels.len()];
    for t in 0..m.n_tri {
        let p = &sub.node_xy[3 * t..3 * t + 3];
        let yc = (p[0][1] + p[1][1] + p[2][1]) / 3.0;
        for (k, &y) in levels.iter().enumerate() {
            if yc > y {
                w[k] += rho_g * sub.triangle_area(t);
            }
        }
    }
    comm.sum_slice(&mut w);
    let mut f = vec![0.0; levels.len()];
    if let Some(c) = &m.contact {
        for (p, &[a, b]) in c.pairs.iter().enumerate() {
            if !c.touching[p] {
                continue;
            }
            let (ya, yb) = (centroid_y(m, a), centroid_y(m, b));
            let fa = c.pair_force(p);
            for (k, &y) in levels.iter().enumerate() {
                if ya > y && yb < y {
                    f[k] += fa[1];
                } else if yb > y && ya < y {
                    f[k] -= fa[1];
                }
            }
        }
    }
    comm.sum_slice(&mut f);
    (w, f)
}

/// The current y of triangle `t`'s centroid.
pub fn centroid_y(m: &MechanicalProblem, t: u32) -> f64 {
    let i = 3 * t as usize;
    (m.y[i] + m.y[i + 1] + m.y[i + 2]) / 3.0
}

fn brazilian(comm: &Comm, scene: &Scene, spec: &VerifySpec) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let mut worst = 0.0f64;
    let mut h = 0.0;
    let mut share = 0.0;
    let mut pairs_max = 0u64;
    let (_, summary) = run_mech(comm, scene, &Overrides::default(), &mut |_, sub, _, m| {
        if h == 0.0 {
            h = mean_size(comm, sub);
        }
        let (touch, d) = contact_state(comm, m);
        pairs_max = pairs_max.max(touch);
        worst = worst.max(d);
        if let Some(c) = &m.contact {
            share =
                comm.sum_u64(c.participants.len() as u64) as f64 / sub.n_triangles_global as f64;
        }
        Ok(())
    })?;
    let wall = start.elapsed().as_secs_f64();
    let case = &scene.name;
    let label = match &scene.mesh {
        MeshSource::Gmsh(p) => p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        _ => "mesh".into(),
    };
    Ok(vec![
        Row::new(
            case,
            &format!("{label}: joints broken (past failure)"),
            summary.broken_joints as f64,
            param_f64(scene, spec, "min_broken", 10.0)?,
            Check::AtLeast,
            wall,
        ),
        Row::new(
            case,
            &format!(
                "{label}: max overlap / h at any output ({pairs_max} touching pairs at most, \
                 {:.0}% of triangles in contact search at the end)",
                100.0 * share
            ),
            worst / h,
            spec.tolerance,
            Check::AtMost,
            wall,
        ),
    ])
}

/// One run of the crack-conduction plate: the largest error against the exact steady field
/// (over the temperature difference) and the fraction of crack corners conducting.
fn heat_run(comm: &Comm, scene: &Scene, crack_x: f64, closed: bool) -> Result<(f64, f64), String> {
    let th = scene.thermal.as_ref().ok_or("contact_heat needs heat")?;
    let value = |name: &str| -> Result<f64, String> {
        th.conditions
            .iter()
            .find(|(n, _)| n == name)
            .and_then(|(_, c)| match c {
                crate::thermal::BoundaryCondition::Temperature(f) => Some(f.at(0.0)),
                _ => None,
            })
            .ok_or_else(|| format!("{}: needs a temperature on {name}", scene.file.display()))
    };
    let (t1, t2) = (value("rock_left")?, value("rock_right")?);
    let k = scene.materials[0]
        .conductivity
        .ok_or("needs a conductivity")?;
    let h = scene
        .contact
        .as_ref()
        .and_then(|c| c.conductance)
        .ok_or("needs contact.conductance")?;
    let mut worst = 0.0f64;
    let mut conducting = 0.0;
    let mut length = 0.0f64;
    run_mech(comm, scene, &Overrides::default(), &mut |_, sub, th, _| {
        let th = th.ok_or("no heat state")?;
        let xmax = sub.node_xy.iter().map(|p| p[0]).fold(0.0, f64::max);
        length = comm.max(xmax);
        let l = length;
        let q = (t1 - t2) / (l / k + 1.0 / h);
        let temps = th.corner_temperatures();
        let mut w = 0.0f64;
        for (c, &t) in temps.iter().enumerate() {
            let tri = c / 3;
            let [x, _] = sub.node_xy[c];
            let cx: f64 = (0..3).map(|m| sub.node_xy[3 * tri + m][0]).sum::<f64>() / 3.0;
            let left = cx < crack_x;
            let exact = match (closed, left) {
                (true, true) => t1 - q * x / k,
                (true, false) => t2 + q * (l - x) / k,
                (false, true) => t1,
                (false, false) => t2,
            };
            w = w.max((t - exact).abs() / (t1 - t2).abs());
        }
        worst = comm.max(w);
        let mut n = [
            th.gap_coef.iter().filter(|&&c| c > 0.0).count() as f64,
            th.gap_coef.len() as f64,
        ];
        comm.sum_slice(&mut n);
        conducting = if n[1] > 0.0 { n[0] / n[1] } else { f64::NAN };
        Ok(())
    })?;
    Ok((worst, conducting))
}

fn heat(comm: &Comm, scene: &Scene, spec: &VerifySpec) -> Result<Vec<Row>, String> {
    let crack_x = param_f64(scene, spec, "crack_x", 0.0)?;
    let t_open = param_f64(scene, spec, "open_reference_temperature", f64::NAN)?;
    if t_open.is_nan() {
        return Err(format!(
            "{}: contact_heat needs verify.params.open_reference_temperature",
            scene.file.display()
        ));
    }
    let case = &scene.name;
    let mut rows = Vec::new();
    for closed in [true, false] {
        let start = Instant::now();
        let mut s = scene.clone();
        if !closed {
            if let Some(m) = s.mechanics.as_mut() {
                m.reference_temperature = t_open;
            }
        }
        let (err, frac) = heat_run(comm, &s, crack_x, closed)?;
        let wall = start.elapsed().as_secs_f64();
        let state = if closed {
            "closed (pressed)"
        } else {
            "open (pulled)"
        };
        rows.push(Row::new(
            case,
            &format!("{state}: fraction of crack corners conducting"),
            if closed { 1.0 - frac } else { frac },
            0.0,
            Check::AtMost,
            wall,
        ));
        rows.push(Row::new(
            case,
            &format!(
                "{state}: max |T - T_exact| / dT ({})",
                if closed {
                    "series conduction through the contact"
                } else {
                    "insulated halves"
                }
            ),
            err,
            spec.tolerance,
            Check::AtMost,
            wall,
        ));
    }
    Ok(rows)
}

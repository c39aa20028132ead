//! Heat-conduction verification cases: steady strip (exact for linear triangles), steady
//! annulus (error and observed order in h), transient strip against the series solution
//! (explicit and implicit, error at several times, order in h).

use super::analytic::{annulus_steady, observed_order, strip_steady, strip_transient};
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{MeshSource, Scene, Scheme, VerifySpec};
use crate::comm::Comm;
use crate::io::{plot_profiles, Series, SeriesStyle};
use crate::mesh::generate::Shape;
use crate::model::distribute;
use crate::solver::{run_thermal, Overrides, RunSummary};
use crate::subdomain::Subdomain;
use crate::thermal::{BoundaryCondition, TimeFunction};
use std::time::Instant;

/// Error norms of corner temperatures against an analytic field.
#[derive(Clone, Copy, Debug, Default)]
struct Errors {
    /// Largest absolute error.
    max_abs: f64,
    /// Area-weighted relative L2 error.
    rel_l2: f64,
}

fn errors(comm: &Comm, sub: &Subdomain, temps: &[f64], exact: &dyn Fn(f64, f64) -> f64) -> Errors {
    let (mut num, mut den, mut max) = (0.0, 0.0, 0.0f64);
    for t in 0..sub.n_triangles() {
        let p = &sub.node_xy[3 * t..3 * t + 3];
        let area = sub.triangle_area(t);
        for k in 0..3 {
            let e = exact(p[k][0], p[k][1]);
            let d = temps[3 * t + k] - e;
            num += area / 3.0 * d * d;
            den += area / 3.0 * e * e;
            max = max.max(d.abs());
        }
    }
    let mut s = [num, den];
    comm.sum_slice(&mut s);
    Errors {
        max_abs: comm.max(max),
        rel_l2: (s[0] / s[1]).sqrt(),
    }
}

/// Equivalent equilateral edge length of the mesh: `sqrt(4 A / (sqrt 3 N))`.
fn mesh_h(comm: &Comm, sub: &Subdomain) -> f64 {
    let mut a = 0.0;
    for t in 0..sub.n_triangles() {
        a += sub.triangle_area(t);
    }
    let a = comm.sum(a);
    (4.0 * a / (3f64.sqrt() * sub.n_triangles_global as f64)).sqrt()
}

fn fixed_value(scene: &Scene, boundary: &str) -> Result<f64, String> {
    let th = scene.thermal.as_ref().ok_or("no thermal set-up")?;
    th.conditions
        .iter()
        .find_map(|(n, c)| match (n == boundary, c) {
            (true, BoundaryCondition::Temperature(TimeFunction::Constant(v))) => Some(*v),
            _ => None,
        })
        .ok_or_else(|| {
            format!(
                "{}: verification needs a constant temperature on boundary '{boundary}'",
                scene.file.display()
            )
        })
}

/// The scene with a generated mesh of element size `h` (convergence studies).
pub(super) fn with_size(scene: &Scene, h: f64) -> Scene {
    let mut s = scene.clone();
    if let MeshSource::Generated { element_size, .. } = &mut s.mesh {
        *element_size = h;
    }
    s
}

/// Material diffusivity k / (rho c) of the first material.
fn diffusivity(scene: &Scene) -> f64 {
    let m = &scene.materials[0];
    m.conductivity.unwrap_or(0.0) / (m.density * m.specific_heat.unwrap_or(1.0))
}

/// Called with (time, subdomain, corner temperatures) at every output time.
type CornerObserver<'a> = dyn FnMut(f64, &Subdomain, &[f64]) -> Result<(), String> + 'a;

/// Errors at the check times, the mesh size, and the run summary.
type TransientErrors = (Vec<(f64, f64)>, f64, RunSummary);

/// Runs a scene and calls `at(time, sub, corner temperatures)` at every output time.
fn run_and_observe(
    comm: &Comm,
    scene: &Scene,
    overrides: &Overrides,
    times: &[f64],
    at: &mut CornerObserver,
) -> Result<(Subdomain, RunSummary), String> {
    let (sub, _) = distribute(comm, scene, None)?;
    let (summary, _) = run_thermal(comm, scene, &sub, overrides, times, false, &mut |t, p| {
        at(t, &sub, &p.corner_temperatures())
    })?;
    Ok((sub, summary))
}

fn maybe_plot(
    comm: &Comm,
    opts: &VerifyOptions,
    name: &str,
    x_label: &str,
    points: &[f64],
    exact: &dyn Fn(f64) -> f64,
) -> Result<(), String> {
    let Some(dir) = &opts.plots else {
        return Ok(());
    };
    if let Some(all) = comm.gather_to_root(points) {
        let pts: Vec<(f64, f64)> = all.chunks_exact(2).map(|c| (c[0], c[1])).collect();
        let lo = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        let line: Vec<(f64, f64)> = (0..=200)
            .map(|i| {
                let x = lo + (hi - lo) * i as f64 / 200.0;
                (x, exact(x))
            })
            .collect();
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join(format!("{name}.png"));
        plot_profiles(
            &path,
            name,
            x_label,
            "temperature (K)",
            &[
                Series {
                    label: "fdemtm (nodes)".into(),
                    points: pts,
                    style: SeriesStyle::Markers,
                },
                Series {
                    label: "analytic".into(),
                    points: line,
                    style: SeriesStyle::Line,
                },
            ],
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn balance_row(case: &str, summary: &RunSummary, wall: f64) -> Row {
    Row::new(
        case,
        "heat balance (relative)",
        summary.heat_imbalance,
        1e-6,
        Check::AtMost,
        wall,
    )
}

/// The steady linear profile `T = a + b x` of a strip of length `l` and conductivity `k`
/// with a fixed temperature, flux (into the body) or convection at each end.
fn linear_profile(
    left: BoundaryCondition,
    right: BoundaryCondition,
    l: f64,
    k: f64,
) -> Option<(f64, f64)> {
    // each end gives one row of [ca, cb] . [a, b] = r
    let row = |c: BoundaryCondition, x: f64, outward: f64| -> Option<[f64; 3]> {
        Some(match c {
            BoundaryCondition::Temperature(TimeFunction::Constant(t)) => [1.0, x, t],
            // heat in = -(-k T') . n = k b n
            BoundaryCondition::Flux(q) => [0.0, k * outward, q],
            // k b n = h (T_inf - a - b x)
            BoundaryCondition::Convection { h, ambient } => [h, k * outward + h * x, h * ambient],
            _ => return None,
        })
    };
    let (r0, r1) = (row(left, 0.0, -1.0)?, row(right, l, 1.0)?);
    let det = r0[0] * r1[1] - r0[1] * r1[0];
    if det.abs() < 1e-300 {
        return None;
    }
    Some((
        (r0[2] * r1[1] - r0[1] * r1[2]) / det,
        (r0[0] * r1[2] - r0[2] * r1[0]) / det,
    ))
}

/// Steady strip: linear triangles reproduce the linear profile to round-off, whatever the end
/// conditions (fixed temperature, flux, convection).
pub fn steady_strip(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let l = match &scene.mesh {
        MeshSource::Generated {
            shape: Shape::Rectangle { width, .. },
            ..
        } => *width,
        _ => {
            return Err(format!(
                "{}: steady_strip needs a rectangle mesh",
                scene.file.display()
            ))
        }
    };
    let cond = |name: &str| -> Result<BoundaryCondition, String> {
        let th = scene.thermal.as_ref().ok_or("no thermal set-up")?;
        th.conditions
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| *c)
            .ok_or_else(|| {
                format!(
                    "{}: steady_strip needs a condition on '{name}'",
                    scene.file.display()
                )
            })
    };
    let k = scene.materials[0].conductivity.unwrap_or(0.0);
    let (a, b) = linear_profile(cond("left")?, cond("right")?, l, k).ok_or_else(|| {
        format!(
            "{}: steady_strip: the end conditions do not determine a profile",
            scene.file.display()
        )
    })?;
    let (t1, t2) = (a, a + b * l);
    let exact = |x: f64, _y: f64| strip_steady(x, l, t1, t2);
    let mut err = Errors::default();
    let mut pts = Vec::new();
    let (_, summary) =
        run_and_observe(comm, scene, &Overrides::default(), &[], &mut |_, sub, t| {
            err = errors(comm, sub, t, &exact);
            pts = sub
                .node_xy
                .iter()
                .zip(t)
                .flat_map(|(p, v)| [p[0], *v])
                .collect();
            Ok(())
        })?;
    maybe_plot(comm, opts, &scene.name, "x (m)", &pts, &|x| exact(x, 0.0))?;
    let wall = start.elapsed().as_secs_f64();
    Ok(vec![
        Row::new(
            &scene.name,
            "max error / |T(0)-T(L)|",
            err.max_abs / (t2 - t1).abs(),
            spec.tolerance,
            Check::AtMost,
            wall,
        ),
        balance_row(&scene.name, &summary, wall),
    ])
}

/// Steady annulus: relative L2 error at the default mesh and the observed order in h.
pub fn steady_annulus(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let (a, b) = match &scene.mesh {
        MeshSource::Generated {
            shape:
                Shape::Annulus {
                    inner_radius,
                    outer_radius,
                },
            ..
        } => (*inner_radius, *outer_radius),
        _ => {
            return Err(format!(
                "{}: steady_annulus needs an annulus mesh",
                scene.file.display()
            ))
        }
    };
    let (ta, tb) = (fixed_value(scene, "inner")?, fixed_value(scene, "outer")?);
    let exact = |x: f64, y: f64| annulus_steady((x * x + y * y).sqrt(), a, b, ta, tb);
    let solve = |s: &Scene, pts: Option<&mut Vec<f64>>| -> Result<(f64, f64, RunSummary), String> {
        let mut err = Errors::default();
        let mut h = 0.0;
        let mut p_out = Vec::new();
        let (_, summary) =
            run_and_observe(comm, s, &Overrides::default(), &[], &mut |_, sub, t| {
                err = errors(comm, sub, t, &exact);
                h = mesh_h(comm, sub);
                p_out = sub
                    .node_xy
                    .iter()
                    .zip(t)
                    .flat_map(|(p, v)| [(p[0] * p[0] + p[1] * p[1]).sqrt(), *v])
                    .collect();
                Ok(())
            })?;
        if let Some(p) = pts {
            *p = p_out;
        }
        Ok((err.rel_l2, h, summary))
    };
    let mut pts = Vec::new();
    let (e0, _, summary) = solve(scene, Some(&mut pts))?;
    maybe_plot(comm, opts, &scene.name, "r (m)", &pts, &|r| {
        annulus_steady(r, a, b, ta, tb)
    })?;
    let wall0 = start.elapsed().as_secs_f64();
    let mut rows = vec![
        Row::new(
            &scene.name,
            "relative L2 error",
            e0,
            spec.tolerance,
            Check::AtMost,
            wall0,
        ),
        balance_row(&scene.name, &summary, wall0),
    ];
    if let Some(sizes) = &spec.convergence_sizes {
        let t1 = Instant::now();
        let (mut hs, mut es) = (Vec::new(), Vec::new());
        for &h in sizes {
            let (e, hm, _) = solve(&with_size(scene, h), None)?;
            hs.push(hm);
            es.push(e);
        }
        rows.push(Row::new(
            &scene.name,
            &format!("observed order in h ({} meshes)", sizes.len()),
            observed_order(&hs, &es),
            spec.min_order.unwrap_or(1.8),
            Check::AtLeast,
            t1.elapsed().as_secs_f64(),
        ));
    }
    Ok(rows)
}

/// Transient strip against the series solution: relative L2 error at every check time for
/// every scheme, and the observed order in h (explicit, step from the stable limit).
pub fn transient_strip(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let l = match &scene.mesh {
        MeshSource::Generated {
            shape: Shape::Rectangle { width, .. },
            ..
        } => *width,
        _ => {
            return Err(format!(
                "{}: transient_strip needs a rectangle mesh",
                scene.file.display()
            ))
        }
    };
    let (t1, t2) = (fixed_value(scene, "left")?, fixed_value(scene, "right")?);
    let th = scene.thermal.as_ref().ok_or("no thermal set-up")?;
    let tinit = th.initial_temperature;
    let kappa = diffusivity(scene);
    let times = spec.times.clone().ok_or_else(|| {
        format!(
            "{}: verify.times is required for transient_strip",
            scene.file.display()
        )
    })?;
    let exact_at = |t: f64| move |x: f64, _y: f64| strip_transient(x, t, l, kappa, t1, t2, tinit);
    let schemes: Vec<Scheme> = match &spec.schemes {
        Some(v) => v
            .iter()
            .map(|s| {
                Scheme::parse(s).ok_or_else(|| {
                    format!(
                        "{}: verify.schemes: unknown scheme '{s}'",
                        scene.file.display()
                    )
                })
            })
            .collect::<Result<_, _>>()?,
        None => vec![th.scheme],
    };
    // errors at the check times (max over them is the case's convergence measure)
    let solve = |s: &Scene,
                 scheme: Scheme,
                 adaptive: bool,
                 pts: Option<&mut Vec<f64>>|
     -> Result<TransientErrors, String> {
        let mut out = Vec::new();
        let mut h = 0.0;
        let mut last = Vec::new();
        let ov = Overrides {
            scheme: Some(scheme),
            time_step: None,
            automatic_step: scheme == Scheme::Explicit,
            fixed_step: !adaptive,
        };
        let (_, summary) = run_and_observe(comm, s, &ov, &times, &mut |t, sub, temps| {
            if times.iter().any(|&c| (c - t).abs() <= 1e-9 * t.max(1.0)) {
                let e = errors(comm, sub, temps, &exact_at(t));
                out.push((t, e.rel_l2));
                h = mesh_h(comm, sub);
                last = sub
                    .node_xy
                    .iter()
                    .zip(temps)
                    .flat_map(|(p, v)| [p[0], *v])
                    .collect();
            }
            Ok(())
        })?;
        if let Some(p) = pts {
            *p = last;
        }
        Ok((out, h, summary))
    };
    // every scheme at its fixed step; the implicit ones also with the case's adaptive steps
    let mut runs: Vec<(Scheme, bool)> = schemes.iter().map(|&s| (s, false)).collect();
    if th.adaptive.is_some() {
        runs.extend(
            schemes
                .iter()
                .filter(|&&s| s != Scheme::Explicit)
                .map(|&s| (s, true)),
        );
    }
    let mut rows = Vec::new();
    for &(scheme, adaptive) in &runs {
        let start = Instant::now();
        let mut pts = Vec::new();
        let (errs, _, summary) = solve(scene, scheme, adaptive, Some(&mut pts))?;
        let label = match adaptive {
            true => format!("{} adaptive", scheme.name()),
            false => scheme.name().to_string(),
        };
        if errs.len() != times.len() {
            return Err(format!(
                "{}: verify.times must lie in [0, time.end]",
                scene.file.display()
            ));
        }
        let wall = start.elapsed().as_secs_f64();
        for (t, e) in errs {
            rows.push(Row::new(
                &scene.name,
                &format!("{label} relative L2 error at t = {t} s"),
                e,
                spec.tolerance,
                Check::AtMost,
                wall,
            ));
        }
        rows.push(Row::new(
            &scene.name,
            &format!("{label} heat balance (relative)"),
            summary.heat_imbalance,
            1e-6,
            Check::AtMost,
            wall,
        ));
        if let (true, Some(dt)) = (adaptive, th.time_step) {
            // the controller must reach the tolerance in fewer steps than the fixed step
            let log = summary
                .adaptive
                .as_ref()
                .ok_or("adaptive run without its log")?;
            rows.push(Row::new(
                &scene.name,
                &format!(
                    "{label}: heat steps taken ({} rejected; fixed step {dt} s takes {})",
                    log.rejected,
                    (scene.end_time / dt).ceil()
                ),
                summary.steps as f64,
                (scene.end_time / dt).ceil(),
                Check::AtMost,
                wall,
            ));
        }
        let tl = *times.last().unwrap();
        maybe_plot(
            comm,
            opts,
            &format!("{}_{}", scene.name, label.replace(' ', "_")),
            "x (m)",
            &pts,
            &|x| strip_transient(x, tl, l, kappa, t1, t2, tinit),
        )?;
    }
    if let Some(sizes) = &spec.convergence_sizes {
        let start = Instant::now();
        let (mut hs, mut es) = (Vec::new(), Vec::new());
        for &h in sizes {
            let (errs, hm, _) = solve(&with_size(scene, h), Scheme::Explicit, false, None)?;
            hs.push(hm);
            es.push(errs.iter().map(|e| e.1).fold(0.0, f64::max));
        }
        rows.push(Row::new(
            &scene.name,
            &format!("explicit observed order in h ({} meshes)", sizes.len()),
            observed_order(&hs, &es),
            spec.min_order.unwrap_or(1.8),
            Check::AtLeast,
            start.elapsed().as_secs_f64(),
        ));
    }
    Ok(rows)
}

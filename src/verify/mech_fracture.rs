//! Fracture and stability verification cases of the mechanics:
//!
//! - `joint_separation` (reference sheet 2.6): a joint line opened (mode I) or sheared
//!   (mode II) by a prescribed motion; the work of separation after the peak,
//!   `int F do` from the peak to breakage, against `G L`, and the peak stress against the
//!   strength (`f_t`, or the cohesion `c` with `sigma_n = 0`).
//! - `brazilian_disk` (reference sheet 2.7): a disk squeezed between two platens (prescribed
//!   velocity patches); the crack runs along the loaded diameter and the peak load gives the
//!   tensile strength `2 P / (pi D)`, at two mesh sizes.
//! - `stability`: the central-difference step just below the stable limit stays bounded over
//!   many steps (energy balance, no growth), a step above it is refused, and a step well above
//!   it without the check is stopped by the energy guard. Also measures the true limit
//!   `2 / omega_max` (power iteration on the linearised mass-scaled stiffness) against
//!   `MechanicalProblem::stable_time_step`.

use super::mech_common::{all_events, boundary, param, param_f64, param_str, run_mech};
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{MeshSource, Scene, VerifySpec};
use crate::comm::Comm;
use crate::coupled::{assemble_mechanics, RunError};
use crate::io::{plot_profiles, Series, SeriesStyle};
use crate::mechanics::joint::{softening, BreakMode};
use crate::mechanics::material::SOFTENING_AREA;
use crate::mechanics::problem::MechanicalProblem;
use crate::model::distribute;
use crate::solver::Overrides;
use std::time::Instant;

/// Runs the case of `spec.kind`.
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    match spec.kind.as_str() {
        "joint_separation" => joint_separation(comm, scene, spec, opts),
        "brazilian_disk" => brazilian_disk(comm, scene, spec, opts),
        "stability" => stability(comm, scene, spec, opts),
        other => Err(format!(
            "{}: verify.kind = '{other}' is not a fracture case (joint_separation, \
             brazilian_disk, stability)",
            scene.file.display()
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// parameters

fn material_value(scene: &Scene, key: &str, v: Option<f64>) -> Result<f64, String> {
    v.ok_or_else(|| {
        format!(
            "{}: the first [[material]] needs `{key}` for this verification",
            scene.file.display()
        )
    })
}

// ---------------------------------------------------------------------------------------------
// analytic pieces

/// Work of the joint law from the peak to breakage per unit length, by quadrature of the
/// softening curve: `f_peak (u_r - u_p) int_0^1 f(D) dD` (= G by the choice of `u_r`).
pub fn softening_work(strength: f64, span: f64) -> f64 {
    // Simpson on 2000 intervals of f(D)
    let n = 2000;
    let mut s = softening(0.0) + softening(1.0);
    for i in 1..n {
        let d = i as f64 / n as f64;
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * softening(d);
    }
    strength * span * s / (3.0 * n as f64)
}

/// Trapezoidal `int F du` over samples `(u, F)` from index `from` on.
pub fn work_from(samples: &[(f64, f64)], from: usize) -> f64 {
    samples[from..]
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum()
}

// ---------------------------------------------------------------------------------------------
// joint separation

/// Joints on the line `x = interface_x` (initial midpoint within `tol`), owned by this rank:
/// (local joint, length, sign): sign +1 when the joint's triangle `a` lies at `x < x_i`.
pub(super) fn interface_joints(
    mech: &MechanicalProblem,
    x_i: f64,
    tol: f64,
) -> Vec<(usize, f64, f64)> {
    let mut v = Vec::new();
    for j in 0..mech.joints.len() {
        let [ta, _] = mech.joint_tri[j];
        if ta as usize >= mech.n_tri {
            continue; // owned by the other rank
        }
        let n = mech.joints.nodes[j];
        let xm = 0.5 * (mech.x0[n[0] as usize] + mech.x0[n[1] as usize]);
        if (xm - x_i).abs() > tol {
            continue;
        }
        let ta = 3 * ta as usize;
        let xc = (mech.x0[ta] + mech.x0[ta + 1] + mech.x0[ta + 2]) / 3.0;
        v.push((j, mech.joints.h[j], if xc < x_i { 1.0 } else { -1.0 }));
    }
    v
}

/// Length-weighted mean gap of the interface joints (face B minus face A, A at x < x_i) in
/// component `dir` (0: x, 1: y), global; and the total length.
pub(super) fn mean_gap(
    comm: &Comm,
    mech: &MechanicalProblem,
    joints: &[(usize, f64, f64)],
    dir: usize,
) -> (f64, f64) {
    let c = if dir == 0 { &mech.x } else { &mech.y };
    let mut s = [0.0, 0.0];
    for &(j, h, sign) in joints {
        let n = mech.joints.nodes[j].map(|v| v as usize);
        let g = 0.5 * ((c[n[2]] - c[n[0]]) + (c[n[3]] - c[n[1]]));
        s[0] += h * sign * g;
        s[1] += h;
    }
    comm.sum_slice(&mut s);
    (if s[1] > 0.0 { s[0] / s[1] } else { 0.0 }, s[1])
}

fn joint_separation(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let mode = param_str(scene, spec, "mode", "I")?;
    let (dir, ii) = match mode.as_str() {
        "I" => (0usize, false),
        "II" => (1usize, true),
        other => {
            return Err(format!(
                "{}: verify.params.mode must be \"I\" or \"II\", got '{other}'",
                scene.file.display()
            ))
        }
    };
    let loaded = param_str(scene, spec, "loaded", "right")?;
    let x_i = param_f64(scene, spec, "interface_x", 0.0)?;
    let peak_tol = param_f64(scene, spec, "peak_tolerance", spec.tolerance)?;
    let m = &scene.materials[0];
    let (strength, g) = if ii {
        (
            material_value(scene, "cohesion", m.cohesion)?,
            material_value(scene, "fracture_energy_mode2", m.fracture_energy_mode2)?,
        )
    } else {
        (
            material_value(scene, "tensile_strength", m.tensile_strength)?,
            material_value(scene, "fracture_energy_mode1", m.fracture_energy_mode1)?,
        )
    };
    let young = material_value(scene, "young_modulus", m.young_modulus)?;
    let pn = m.normal_penalty.unwrap_or(100.0 * young);
    let penalty = if ii {
        m.tangential_penalty.unwrap_or(pn)
    } else {
        pn
    };
    let end = scene.end_time;

    // samples (opening, force) at every output time, identical on every rank
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let mut lengths: Vec<f64> = Vec::new();
    let mut n_interface = 0u64;
    let mut broken_interface = 0u64;
    let mut wrong_mode = 0usize;
    let mut n_events = 0usize;
    let mut joints: Option<Vec<(usize, f64, f64)>> = None;
    let mut b_loaded = None;
    let mut all_broken = false;
    run_mech(
        comm,
        scene,
        &Overrides::default(),
        &mut |t, sub, _, mech| {
            let b = match b_loaded {
                Some(b) => b,
                None => *b_loaded.insert(boundary(sub, &loaded)?),
            };
            if joints.is_none() {
                // tolerance on the line: 1e-9 of the mesh extent
                let ext = sub
                    .node_xy
                    .iter()
                    .fold(0.0f64, |a, p| a.max(p[0].abs()).max(p[1].abs()));
                let js = interface_joints(mech, x_i, 1e-9 * comm.max(ext));
                let local: Vec<f64> = js.iter().map(|j| j.1).collect();
                lengths = comm.all_gather(&local);
                joints = Some(js);
            }
            let js = joints.as_ref().expect("interface joints");
            let (o, _) = mean_gap(comm, mech, js, dir);
            let f = mech.boundary_reaction(comm, b)[dir];
            n_interface = comm.sum_u64(js.len() as u64);
            broken_interface =
                comm.sum_u64(js.iter().filter(|j| mech.state.broken[j.0]).count() as u64);
            // up to the first sample with every interface joint broken (after breakage the
            // reaction is only damping and inertia)
            if samples.is_empty() || !all_broken {
                samples.push((o, f));
            }
            all_broken = n_interface > 0 && broken_interface == n_interface;
            if t >= end * (1.0 - 1e-12) {
                let ev = all_events(comm, mech);
                let want = if ii {
                    BreakMode::Shear
                } else {
                    BreakMode::Tensile
                };
                n_events = ev.len();
                wrong_mode = ev.iter().filter(|e| e.mode != want).count();
            }
            Ok(())
        },
    )?;
    let length: f64 = lengths.iter().sum();
    if length <= 0.0 {
        return Err(format!(
            "{}: no joints on the line x = {x_i} (verify.params.interface_x)",
            scene.file.display()
        ));
    }
    let (i_peak, f_peak) = samples
        .iter()
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |a, (i, s)| {
                if s.1 > a.1 {
                    (i, s.1)
                } else {
                    a
                }
            },
        );
    let work = work_from(&samples, i_peak);
    let expected = g * length;
    let wall = start.elapsed().as_secs_f64();
    let case = scene.name.as_str();
    let what = if ii { "G_II L" } else { "G_I L" };
    let sname = if ii { "c" } else { "f_t" };
    let mode_name = if ii { "shear" } else { "tensile" };
    if let Some(dir) = &opts.plots {
        if comm.rank() == 0 {
            let curve = |o: f64| -> f64 {
                lengths
                    .iter()
                    .map(|&h| h * law_stress(o, h, strength, g, penalty))
                    .sum()
            };
            plot_curve(
                dir,
                case,
                if ii { "slip (m)" } else { "opening (m)" },
                "reaction per unit thickness (N/m)",
                &samples,
                &curve,
            )?;
        }
    }
    Ok(vec![
        Row::new(
            case,
            &format!("work after the peak vs {what}, rel. error"),
            (work / expected - 1.0).abs(),
            spec.tolerance,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            &format!("peak stress (max F / L) vs {sname}, rel. error"),
            (f_peak / length / strength - 1.0).abs(),
            peak_tol,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            "interface joints left unbroken",
            (n_interface - broken_interface) as f64,
            0.0,
            Check::AtMost,
            wall,
        ),
        Row::new(
            case,
            &format!("breakages not {mode_name} (of {n_events})"),
            if n_events == 0 {
                f64::INFINITY
            } else {
                wrong_mode as f64
            },
            0.0,
            Check::AtMost,
            wall,
        ),
    ])
}

/// The joint law of the reference sheet on monotonic loading (one component, the other zero):
/// parabola to the peak at `u_p = 2 h f / p`, softening `f f(D)` to `u_r = u_p + G / (0.38631
/// f)`, zero beyond.
pub fn law_stress(u: f64, h: f64, strength: f64, g: f64, penalty: f64) -> f64 {
    let up = 2.0 * h * strength / penalty;
    let ur = up + g / (SOFTENING_AREA * strength);
    law_on_opening(u, up, ur, strength)
}

/// The joint law on monotonic opening `u` with its peak opening `up` and residual opening
/// `ur` given: the parabola to `up`, `strength f(D)` to `ur`, 0 beyond.
pub fn law_on_opening(u: f64, up: f64, ur: f64, strength: f64) -> f64 {
    if u <= 0.0 {
        0.0
    } else if u < up {
        let r = u / up;
        strength * (2.0 * r - r * r)
    } else if u < ur {
        strength * softening((u - up) / (ur - up))
    } else {
        0.0
    }
}

/// Draws computed samples (markers) against an analytic curve into `dir/name.png`.
fn plot_curve(
    dir: &std::path::Path,
    name: &str,
    x_label: &str,
    y_label: &str,
    samples: &[(f64, f64)],
    exact: &dyn Fn(f64) -> f64,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let (lo, hi) = samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s.0), b.max(s.0))
        });
    let line: Vec<(f64, f64)> = (0..=400)
        .map(|i| {
            let x = lo + (hi - lo) * i as f64 / 400.0;
            (x, exact(x))
        })
        .collect();
    let step = (samples.len() / 300).max(1);
    let pts: Vec<(f64, f64)> = samples.iter().step_by(step).copied().collect();
    plot_profiles(
        &dir.join(format!("{name}.png")),
        name,
        x_label,
        y_label,
        &[
            Series {
                label: "fdemtm".into(),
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
    .map_err(|e| e.to_string())
}

// ---------------------------------------------------------------------------------------------
// Brazilian disk

/// What an observer returns to end a run early (caught by the case).
const STOP: &str = "verification: enough seen, stop here";

/// One Brazilian run at one mesh size.
#[derive(Clone, Debug, Default)]
struct BrazilianRun {
    /// (time, load on top, load on bottom) per unit thickness, positive in compression.
    loads: Vec<(f64, f64, f64)>,
    /// Breakage positions (x, y), modes and times, in time order.
    events: Vec<(f64, f64, BreakMode, f64)>,
    triangles: usize,
    /// Disk radius: the largest node distance from the origin.
    radius: f64,
}

fn brazilian_run(comm: &Comm, scene: &Scene, stop_drop: f64) -> Result<BrazilianRun, String> {
    let mut r = BrazilianRun::default();
    let mut b = None;
    let mut peak = 0.0f64;
    let res = run_mech(
        comm,
        scene,
        &Overrides::default(),
        &mut |t, sub, _, mech| {
            let [bt, bb] = match b {
                Some(b) => b,
                None => *b.insert([boundary(sub, "top")?, boundary(sub, "bottom")?]),
            };
            let pt = -mech.boundary_reaction(comm, bt)[1];
            let pb = mech.boundary_reaction(comm, bb)[1];
            r.loads.push((t, pt, pb));
            if r.triangles == 0 {
                r.triangles = sub.n_triangles_global as usize;
                let rl = sub
                    .node_xy
                    .iter()
                    .map(|p| p[0].hypot(p[1]))
                    .fold(0.0, f64::max);
                r.radius = comm.max(rl);
            }
            peak = peak.max(pt);
            let done = pt < (1.0 - stop_drop) * peak && comm.sum_u64(mech.events.len() as u64) > 0;
            if done || t >= scene.end_time * (1.0 - 1e-12) {
                r.events = all_events(comm, mech)
                    .iter()
                    .map(|e| (e.x, e.y, e.mode, e.time))
                    .collect();
            }
            if done {
                return Err(STOP.into());
            }
            Ok(())
        },
    );
    match res {
        Ok(_) => Ok(r),
        // the observer's own stop (its sentinel, passed through as an observer error)
        Err(RunError::Other(e)) if e == STOP => Ok(r),
        Err(e) => Err(e.into()),
    }
}

fn brazilian_disk(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let m = &scene.materials[0];
    let ft = material_value(scene, "tensile_strength", m.tensile_strength)?;
    let n_first = param_f64(scene, spec, "first_events", 10.0)? as usize;
    let band = param_f64(scene, spec, "band", 0.1)?;
    let min_fraction = param_f64(scene, spec, "min_fraction", 0.8)?;
    let stop_drop = param_f64(scene, spec, "stop_drop", 0.2)?;
    // the meshes: verify.params.meshes (Gmsh files, relative to the case file), else the
    // generator at every convergence size, else the case's own mesh
    let mut variants: Vec<(String, Scene)> = Vec::new();
    if let Some(list) = param(spec, "meshes") {
        let files = list.as_array().ok_or_else(|| {
            format!(
                "{}: verify.params.meshes must be an array of file names",
                scene.file.display()
            )
        })?;
        let dir = scene.file.parent().unwrap_or(std::path::Path::new("."));
        for f in files {
            let f = f.as_str().ok_or_else(|| {
                format!(
                    "{}: verify.params.meshes must hold strings",
                    scene.file.display()
                )
            })?;
            let mut s = scene.clone();
            s.mesh = MeshSource::Gmsh(dir.join(f));
            let stem = std::path::Path::new(f)
                .file_stem()
                .map(|x| x.to_string_lossy().into_owned())
                .unwrap_or_else(|| f.to_string());
            variants.push((stem, s));
        }
    } else if let (Some(sizes), MeshSource::Generated { .. }) =
        (&spec.convergence_sizes, &scene.mesh)
    {
        for &h in sizes {
            let mut s = scene.clone();
            if let MeshSource::Generated { element_size, .. } = &mut s.mesh {
                *element_size = h;
            }
            variants.push((format!("h = {h:.3e} m"), s));
        }
    } else {
        variants.push(("mesh".into(), scene.clone()));
    }
    let mut rows = Vec::new();
    for (label, s) in &variants {
        let start = Instant::now();
        let run = brazilian_run(comm, s, stop_drop)?;
        let radius = run.radius;
        let d = 2.0 * radius;
        let wall = start.elapsed().as_secs_f64();
        let p = run.loads.iter().map(|l| l.1).fold(0.0, f64::max);
        let sigma = 2.0 * p / (std::f64::consts::PI * d);
        let label = format!("{label} ({} triangles)", run.triangles);
        let first: Vec<&(f64, f64, BreakMode, f64)> = run.events.iter().take(n_first).collect();
        let near = first.iter().filter(|e| e.0.abs() < band * radius).count();
        let fraction = if first.is_empty() {
            0.0
        } else {
            near as f64 / first.len() as f64
        };
        rows.push(Row::new(
            &scene.name,
            &format!("{label}: 2 P / (pi D) vs f_t, rel. error"),
            (sigma / ft - 1.0).abs(),
            spec.tolerance,
            Check::AtMost,
            wall,
        ));
        rows.push(Row::new(
            &scene.name,
            &format!(
                "{label}: first {} breakages within |x| < {band} R, fraction",
                first.len()
            ),
            fraction,
            min_fraction,
            Check::AtLeast,
            wall,
        ));
        if let Some(dir) = &opts.plots {
            if comm.rank() == 0 {
                plot_loads(
                    dir,
                    &format!(
                        "{}_{}",
                        scene.name,
                        label
                            .split(" (")
                            .next()
                            .unwrap_or("")
                            .replace([' ', '='], "")
                    ),
                    &run,
                )?;
            }
        }
    }
    Ok(rows)
}

fn plot_loads(dir: &std::path::Path, name: &str, run: &BrazilianRun) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    plot_profiles(
        &dir.join(format!("{name}.png")),
        name,
        "time (s)",
        "platen load per unit thickness (N/m)",
        &[
            Series {
                label: "top".into(),
                points: run.loads.iter().map(|l| (l.0, l.1)).collect(),
                style: SeriesStyle::Line,
            },
            Series {
                label: "bottom".into(),
                points: run.loads.iter().map(|l| (l.0, l.2)).collect(),
                style: SeriesStyle::Markers,
            },
        ],
    )
    .map_err(|e| e.to_string())
}

// ---------------------------------------------------------------------------------------------
// stability of the central difference

/// `omega_max^2` of the linearised undamped problem about its initial state: the largest
/// eigenvalue of `M^-1 K` on the free components, by power iteration (`K u` from force
/// differences at amplitude `1e-7 h_min`); returns the Rayleigh quotient of the last iterate.
/// Collective; leaves `mech` at its initial state.
pub fn omega_max_squared(comm: &Comm, mech: &mut MechanicalProblem, iterations: usize) -> f64 {
    let n = 3 * mech.n_tri;
    let free: Vec<[bool; 2]> = (0..n)
        .map(|i| {
            [
                mech.fixed_velocity(i)[0].is_nan(),
                mech.fixed_velocity(i)[1].is_nan(),
            ]
        })
        .collect();
    let hmin = comm.min(mech.geom.size.iter().copied().fold(f64::INFINITY, f64::min));
    let (x0, y0) = (mech.x[..n].to_vec(), mech.y[..n].to_vec());
    mech.compute_forces(comm, 0.0);
    let (f0x, f0y) = (mech.fx.clone(), mech.fy.clone());
    // K u = -(f(x0 + eps u) - f(x0)) / eps
    let apply = |mech: &mut MechanicalProblem, u: &[[f64; 2]]| -> Vec<[f64; 2]> {
        let umax = comm.max(
            u.iter()
                .map(|v| v[0].abs().max(v[1].abs()))
                .fold(0.0, f64::max),
        );
        let eps = 1e-7 * hmin / umax;
        for i in 0..n {
            mech.x[i] = x0[i] + eps * u[i][0];
            mech.y[i] = y0[i] + eps * u[i][1];
        }
        mech.compute_forces(comm, 0.0);
        (0..n)
            .map(|i| {
                [
                    if free[i][0] {
                        -(mech.fx[i] - f0x[i]) / eps
                    } else {
                        0.0
                    },
                    if free[i][1] {
                        -(mech.fy[i] - f0y[i]) / eps
                    } else {
                        0.0
                    },
                ]
            })
            .collect()
    };
    // a deterministic start with every component (no global ids needed: the iteration forgets it)
    let mut u: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = (mech.x0[i] * 7.3e3).sin() + (mech.y0[i] * 5.1e3).cos();
            let b = (mech.y0[i] * 6.7e3).sin() - (mech.x0[i] * 4.3e3).cos();
            [
                if free[i][0] { a } else { 0.0 },
                if free[i][1] { b } else { 0.0 },
            ]
        })
        .collect();
    let mut rq = 0.0;
    for _ in 0..iterations {
        let ku = apply(mech, &u);
        // Rayleigh quotient u.K u / u.M u, next iterate M^-1 K u
        let mut s = [0.0, 0.0];
        for i in 0..n {
            s[0] += u[i][0] * ku[i][0] + u[i][1] * ku[i][1];
            s[1] += mech.node_mass(i) * (u[i][0] * u[i][0] + u[i][1] * u[i][1]);
        }
        comm.sum_slice(&mut s);
        rq = s[0] / s[1];
        // normalised (the iterate grows like omega^2 per step)
        let scale = 1.0 / (rq * s[1].sqrt());
        for i in 0..n {
            u[i] = [
                scale * ku[i][0] / mech.node_mass(i),
                scale * ku[i][1] / mech.node_mass(i),
            ];
        }
    }
    mech.x[..n].copy_from_slice(&x0);
    mech.y[..n].copy_from_slice(&y0);
    mech.compute_forces(comm, 0.0);
    rq
}

/// One undamped run of `steps` steps of `dt` (the case's loads), energies at 200 output times.
struct StabilityRun {
    /// Why the run stopped, where it did.
    error: Option<RunError>,
    /// (time, kinetic + elastic + joint, work of the loads).
    energy: Vec<(f64, f64, f64, f64)>,
}

fn stability_run(comm: &Comm, scene: &Scene, dt: f64, steps: u64, check: bool) -> StabilityRun {
    let mut s = scene.clone();
    if let Some(me) = s.mechanics.as_mut() {
        me.time_step = Some(dt);
        me.check_time_step = check;
    }
    s.end_time = dt * steps as f64;
    s.output.interval = Some(s.end_time / 200.0);
    s.output.times.clear();
    let mut energy = Vec::new();
    let r = run_mech(comm, &s, &Overrides::default(), &mut |t, _, _, mech| {
        let e = mech.energies(comm);
        // the work of the loads less what the damping dissipated (the energy a stable run
        // holds at most)
        energy.push((
            t,
            e.kinetic + e.elastic + e.joint,
            e.external_work - e.damping,
            e.external_work,
        ));
        Ok(())
    });
    StabilityRun {
        error: r.err(),
        energy,
    }
}

impl StabilityRun {
    /// Largest energy in the last quarter over the largest in the first quarter (infinite when
    /// the run failed).
    fn growth(&self) -> f64 {
        let n = self.energy.len();
        if self.error.is_some() || n < 8 {
            return f64::INFINITY;
        }
        let max = |r: &[(f64, f64, f64, f64)]| r.iter().map(|e| e.1).fold(0.0, f64::max);
        max(&self.energy[3 * n / 4..]) / max(&self.energy[..n / 4])
    }

    /// Largest |energy - (work - dissipated)| over the largest of the latter.
    fn balance(&self) -> f64 {
        if self.error.is_some() {
            return f64::INFINITY;
        }
        let w = self.energy.iter().map(|e| e.2.abs()).fold(0.0, f64::max);
        let d = self
            .energy
            .iter()
            .map(|e| (e.1 - e.2).abs())
            .fold(0.0, f64::max);
        d / w
    }

    /// The largest mechanical energy over the largest work of the loads (at most 1 in a stable
    /// run, damped or not, up to the scheme's O(dt^2); infinite when the run failed or the
    /// energy is not finite).
    fn excess(&self) -> f64 {
        if self.error.is_some() || self.energy.iter().any(|e| !e.1.is_finite()) {
            return f64::INFINITY;
        }
        let e = self.energy.iter().map(|e| e.1).fold(0.0, f64::max);
        let w = self.energy.iter().map(|e| e.3.abs()).fold(0.0, f64::max);
        e / w
    }

    /// How far the run diverged: the energy balance error over the work (>> 1: diverged),
    /// infinite when the energy guard stopped it, NaN on any other failure.
    fn divergence(&self) -> f64 {
        match &self.error {
            None => self.balance(),
            Some(_) if self.stopped() => f64::INFINITY,
            Some(_) => f64::NAN,
        }
    }

    /// The run was stopped by the energy guard.
    fn stopped(&self) -> bool {
        matches!(self.error, Some(RunError::Energy { .. }))
    }
}

/// The central difference's limit with explicit damping `a = mu / m` (the velocity before
/// the update: `v += (f - mu v) dt / m`), over the undamped `2 / omega`: the roots of
/// `z^2 - (2 - a dt - omega^2 dt^2) z + (1 - a dt)` stay in the unit circle while
/// `omega^2 dt^2 < 4 - 2 a dt`, i.e. `dt omega / 2 < sqrt(1 + zeta^2) - zeta` with
/// `zeta = a / (2 omega)` (and `a dt < 2`, which this implies). Exact per mode where the
/// damping is proportional to the mass (equal node masses); the highest mode binds.
pub fn damped_limit_factor(zeta: f64) -> f64 {
    (1.0 + zeta * zeta).sqrt() - zeta
}

/// A point of the central difference's stability map (`verify.params.map_factor` set): the
/// step at `map_factor` times the undamped measured limit `2 / omega_max`, damped at
/// `verify.params.damping_ratio` (zeta at omega_max, by `mu = 2 zeta omega_max m`) with the
/// step check off; the energy growth against the theory's verdict: bounded below 0.98 of the
/// damped limit, diverging above 1.02 of it (equal node masses: a structured mesh), no
/// verdict otherwise.
fn stability_map(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    factor: f64,
) -> Result<Vec<Row>, String> {
    let zeta = param_f64(scene, spec, "damping_ratio", 0.0)?;
    let steps = param_f64(scene, spec, "map_steps", 2e4)? as u64;
    let iterations = param_f64(scene, spec, "iterations", 3000.0)? as usize;
    let diverged = param_f64(scene, spec, "diverged", 10.0)?;
    if factor.is_nan() || factor <= 0.0 || zeta.is_nan() || zeta < 0.0 {
        return Err(format!(
            "{}: verify.params.map_factor must be > 0 and damping_ratio >= 0",
            scene.file.display()
        ));
    }
    let start = Instant::now();
    // the critical damping coefficient of the case's rule, to turn zeta into its fraction
    let mut unit = scene.clone();
    if let Some(me) = unit.mechanics.as_mut() {
        me.damping = Some(1.0);
    }
    let (sub, _) = distribute(comm, &unit, None)?;
    let mut mech = assemble_mechanics(comm, &unit, &sub)?;
    let mu_c = mech.settings.damping;
    let w = omega_max_squared(comm, &mut mech, iterations).sqrt();
    let n = 3 * mech.n_tri;
    let free = (0..n).filter(|&i| mech.fixed_velocity(i).iter().any(|v| v.is_nan()));
    let (m_lo, m_hi) = free.fold((f64::INFINITY, 0.0f64), |(lo, hi), i| {
        let m = mech.node_mass(i);
        (lo.min(m), hi.max(m))
    });
    let (m_lo, m_hi) = (comm.min(m_lo), comm.max(m_hi));
    drop(mech);
    let uniform = m_hi <= m_lo * (1.0 + 1e-9);
    let mut s = scene.clone();
    if let Some(me) = s.mechanics.as_mut() {
        me.damping = Some(2.0 * zeta * w * m_lo / mu_c);
    }
    let limit = 2.0 / w;
    let predicted = damped_limit_factor(zeta);
    let run = stability_run(comm, &s, factor * limit, steps, false);
    let verdict = match (uniform || zeta == 0.0, factor / predicted) {
        (true, r) if r <= 0.98 => Some(true),
        (true, r) if r >= 1.02 => Some(false),
        _ => None,
    };
    // the largest energy over the largest work of the loads: at most 1 while stable (plus the
    // scheme's O(dt^2)), >> 1 once a mode grows (a diverging damped run can blow up and decay
    // again: a balance at the end would miss it)
    let measure = run.excess();
    let balance_tol = param_f64(scene, spec, "balance_tolerance", 0.05)?;
    let (tolerance, how, name) = match verdict {
        Some(true) => (1.0 + balance_tol, Check::AtMost, "bounded"),
        Some(false) => (diverged, Check::AtLeast, "diverges"),
        None => (
            f64::INFINITY,
            Check::AtMost,
            "no verdict within 2 % of the limit",
        ),
    };
    Ok(vec![Row::new(
        &scene.name,
        &format!(
            "dt = {factor} x 2/omega_max ({limit:.3e} s), damping ratio {zeta} at omega_max \
             (predicted limit {predicted:.4} x), {steps} steps: largest energy over \
             the largest work of the loads (inf: stopped by the guard) (theory: {name})"
        ),
        measure,
        tolerance,
        how,
        start.elapsed().as_secs_f64(),
    )])
}

fn stability(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    if param(spec, "map_factor").is_some() {
        let f = param_f64(scene, spec, "map_factor", 1.0)?;
        return stability_map(comm, scene, spec, f);
    }
    let below = param_f64(scene, spec, "below", 0.95)?;
    let steps = param_f64(scene, spec, "steps", 1e5)? as u64;
    let refused = param_f64(scene, spec, "refused", 1.05)?;
    let far = param_f64(scene, spec, "far", 3.0)?;
    let balance_tol = param_f64(scene, spec, "balance_tolerance", 0.05)?;
    let sharp = param_f64(scene, spec, "sharp", 0.02)?;
    let sharp_steps = param_f64(scene, spec, "sharp_steps", 2e4)? as u64;
    let diverged = param_f64(scene, spec, "diverged", 10.0)?;
    let iterations = param_f64(scene, spec, "iterations", 3000.0)? as usize;
    let case = scene.name.as_str();
    let mut rows = Vec::new();

    // the estimate and the measured limit
    let start = Instant::now();
    let (sub, _) = distribute(comm, scene, None)?;
    let mut mech = assemble_mechanics(comm, scene, &sub)?;
    let estimate = mech.stable_time_step(comm);
    let w2 = omega_max_squared(comm, &mut mech, iterations);
    let measured = 2.0 / w2.sqrt();
    drop(mech);
    rows.push(Row::new(
        case,
        &format!("estimate {estimate:.4e} s / measured limit 2/omega_max {measured:.4e} s"),
        estimate / measured,
        1.0,
        Check::AtMost,
        start.elapsed().as_secs_f64(),
    ));

    // (a) just below the estimate, many steps
    let start = Instant::now();
    let a = stability_run(comm, scene, below * estimate, steps, true);
    let wall = start.elapsed().as_secs_f64();
    let tag = format!("(a) dt = {below} x estimate, {steps} steps");
    rows.push(Row::new(
        case,
        &format!("{tag}: energy growth (last / first quarter)"),
        a.growth(),
        spec.tolerance,
        Check::AtMost,
        wall,
    ));
    rows.push(Row::new(
        case,
        &format!("{tag}: |energy - work of the loads| / work"),
        a.balance(),
        balance_tol,
        Check::AtMost,
        wall,
    ));

    // (b) above the estimate: refused, the message names the limit
    let start = Instant::now();
    let b = stability_run(comm, scene, refused * estimate, 10, true);
    // refused for the step, naming the estimate (as printed: 7 digits)
    let ok = matches!(b.error, Some(RunError::StepAboveLimit { limit, .. })
        if format!("{limit:.6e}") == format!("{estimate:.6e}"));
    rows.push(Row::new(
        case,
        &format!("(b) dt = {refused} x estimate refused, naming the limit (1 = yes)"),
        ok as u8 as f64,
        1.0,
        Check::AtLeast,
        start.elapsed().as_secs_f64(),
    ));

    // (c) far above without the check: the energy guard stops the run
    let start = Instant::now();
    let c = stability_run(comm, scene, far * estimate, sharp_steps, false);
    rows.push(Row::new(
        case,
        &format!(
            "(c) dt = {far} x estimate unchecked, {sharp_steps} steps: stopped by the energy guard \
             (1 = yes)"
        ),
        c.stopped() as u8 as f64,
        1.0,
        Check::AtLeast,
        start.elapsed().as_secs_f64(),
    ));

    // (d) the measured limit is sharp
    let start = Instant::now();
    let lo = stability_run(comm, scene, (1.0 - sharp) * measured, sharp_steps, false);
    rows.push(Row::new(
        case,
        &format!("(d) dt = {} x measured limit: energy growth", 1.0 - sharp),
        lo.growth(),
        spec.tolerance,
        Check::AtMost,
        start.elapsed().as_secs_f64(),
    ));
    let start = Instant::now();
    let hi = stability_run(comm, scene, (1.0 + sharp) * measured, sharp_steps, false);
    rows.push(Row::new(
        case,
        &format!(
            "(d) dt = {} x measured limit: diverges (|energy - work| / work; inf: stopped)",
            1.0 + sharp
        ),
        hi.divergence(),
        diverged,
        Check::AtLeast,
        start.elapsed().as_secs_f64(),
    ));
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damped_limit_is_the_roots_in_the_unit_circle() {
        // at the predicted step the characteristic roots of the highest mode reach |z| = 1
        let w = 1.0;
        for zeta in [0.0, 0.25, 1.0, 3.0] {
            let a = 2.0 * zeta * w;
            let dt = damped_limit_factor(zeta) * 2.0 / w;
            let (b, c) = (2.0 - a * dt - w * w * dt * dt, 1.0 - a * dt);
            // z^2 - b z + c: a root at -1 (b = -(1 + c))
            assert!((b + 1.0 + c).abs() < 1e-12, "{zeta}: {b} {c}");
        }
        assert_eq!(damped_limit_factor(0.0), 1.0);
    }

    #[test]
    fn softening_work_is_g() {
        // u_r - u_p = G / (0.38631 f): the area is G to the precision of 0.38631
        let (f, g) = (5e6, 50.0);
        let w = softening_work(f, g / (SOFTENING_AREA * f));
        assert!((w / g - 1.0).abs() < 1e-4, "{w}");
    }

    #[test]
    fn trapezoid_work_of_a_line() {
        let s: Vec<(f64, f64)> = (0..=10).map(|i| (i as f64, 10.0 - i as f64)).collect();
        assert!((work_from(&s, 0) - 50.0).abs() < 1e-12);
        assert!((work_from(&s, 5) - 12.5).abs() < 1e-12);
    }

    /// The joint cases (fast) pass on a serial communicator.
    #[test]
    fn joint_cases_pass() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/verify");
        for name in [
            "joint_separation_mode1",
            "joint_separation_mode2",
            "joint_separation_block",
        ] {
            let scene = crate::case::load(&dir.join(format!("{name}.toml"))).expect("case");
            let spec = scene.verify.clone().expect("verify table");
            let rows = run(&Comm::Serial, &scene, &spec, &VerifyOptions::default()).expect(name);
            assert_eq!(rows.len(), 4, "{name}");
            for r in &rows {
                assert!(r.pass, "{name}: {r:?}");
            }
        }
    }

    #[test]
    fn law_peak_and_area() {
        let (f, g, h, p) = (5e6, 50.0, 0.01, 5e12);
        let up = 2.0 * h * f / p;
        assert!((law_stress(up, h, f, g, p) - f).abs() < 1e-6 * f);
        let ur = up + g / (SOFTENING_AREA * f);
        let n = 20000;
        let a: f64 = (0..n)
            .map(|i| {
                let u = up + (ur - up) * (i as f64 + 0.5) / n as f64;
                law_stress(u, h, f, g, p) * (ur - up) / n as f64
            })
            .sum();
        assert!((a / g - 1.0).abs() < 1e-3, "{a}");
    }
}

//! The one comparer of every field-against-closed-form case (`[verify] kind = "field"`): the
//! case file names its closed form (`solution`, from `solutions.rs`), the runs (`[[verify.run]]`:
//! the case with dotted keys set or removed, as a study's points), the checks
//! (`[[verify.check]]`: a measure from `probes.rs`, its scale, times, tolerance and the value
//! it gave when it was last accepted) and an observed order over element sizes
//! (`[verify.order]`). Every measure is reduced over ranks, so all ranks report the same rows.
//!
//! ```toml
//! [verify]
//! kind = "field"
//! solution = "strip_transient"
//! tolerance = 1e-2                      # the checks' default
//! plot = "x"                            # --plots: the field against x or r
//! [[verify.run]]
//! label = "explicit"
//! set = { "thermal.scheme" = "explicit" }
//! remove = ["thermal.time_step"]
//! [[verify.check]]
//! label = "relative L2 error"
//! measure = "temperature_l2_error"
//! times = [300.0, 1000.0]
//! accepted = [1.0e-4, 1.8e-5]           # one per run and time, run by run
//! [verify.order]
//! sizes = [0.01, 0.005]
//! check = "relative L2 error"           # its largest value over the times, per mesh
//! run = "explicit"
//! min = 1.8
//! accepted = 2.89
//! ```
//!
//! Cost: one run per `[[verify.run]]` (one when there is none) and one per order size.

use super::probes::{self, Measure, State};
use super::report::{Check, Row};
use super::solutions::Solution;
use super::VerifyOptions;
use crate::case::{self, Scene, VerifySpec};
use crate::comm::Comm;
use crate::solver::Overrides;
use crate::study::keys;
use serde::Deserialize;
use std::time::Instant;

/// One `[[verify.run]]`: the case with these dotted keys changed.
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    pub label: String,
    #[serde(default)]
    pub set: toml::Table,
    #[serde(default)]
    pub remove: Vec<String>,
}

/// One `[[verify.check]]`: a measure (`probes.rs`) with its parameters.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct CheckSpec {
    pub label: String,
    pub measure: Measure,
    /// A named scale of the solution the error is divided by; `exact`: relative to the exact
    /// value (`|m / exact - 1|`).
    pub scale: Option<String>,
    /// Stress components (`xx`, `yy`, `xy`, `rr`, `tt`).
    #[serde(default)]
    pub components: Vec<String>,
    /// Triangles with centroid `y` between these fractions of the mesh's height.
    pub y_band: Option<[f64; 2]>,
    /// Triangles with centroid in the `inner`, `mid` or `outer` band of an annulus, of width
    /// `band_width` element sizes (default 0.5).
    pub r_band: Option<String>,
    pub band_width: Option<f64>,
    /// Triangle means weighted by `area` (default) or `count`.
    pub weight: Option<String>,
    /// Boundaries whose mean displacements give a strain: `[from, to]` along `axis`; or the
    /// bar's `[fixed_x, loaded, fixed_y, side]`.
    #[serde(default)]
    pub boundaries: Vec<String>,
    pub axis: Option<String>,
    /// Times of comparison (heat runs); default: the run's last output.
    pub times: Option<Vec<f64>>,
    /// Default `verify.tolerance`.
    pub tolerance: Option<f64>,
    /// Only in the runs whose label contains this.
    pub runs: Option<String>,
    /// The values when the case was last accepted: one per run and time, run by run.
    #[serde(default)]
    pub accepted: Vec<f64>,
}

/// `[verify.order]`: the observed order in h of a check over element sizes.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct OrderSpec {
    pub sizes: Vec<f64>,
    pub check: String,
    pub run: Option<String>,
    pub min: f64,
    pub accepted: Option<f64>,
    /// Checks at the finest mesh: the largest value of the checks whose label contains
    /// `check`, against `tolerance`.
    #[serde(default)]
    pub finest: Vec<FinestSpec>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct FinestSpec {
    pub label: String,
    pub check: String,
    pub tolerance: f64,
    pub accepted: Option<f64>,
}

/// Marks a driver case's rows with the values its `verify.accepted` list gives, one per row
/// in the order the driver reports them; a list of another length is stale: it marks none and
/// says so (rank 0).
pub fn mark_accepted(comm: &Comm, scene: &Scene, spec: &VerifySpec, rows: &mut [Row]) {
    if spec.kind == "field" || spec.accepted.is_empty() {
        return;
    }
    if spec.accepted.len() != rows.len() {
        if comm.is_root() {
            eprintln!(
                "warning: {}: verify.accepted holds {} values for the {} checks reported: stale, record them again (scripts/accept-verification)",
                scene.file.display(),
                spec.accepted.len(),
                rows.len()
            );
        }
        return;
    }
    for (r, v) in rows.iter_mut().zip(&spec.accepted) {
        r.accepted = Some(*v);
    }
}

/// The scene of a run: the case's text with the run's keys set and removed, re-validated.
fn run_scene(scene: &Scene, run: &RunSpec, size: Option<f64>) -> Result<Scene, String> {
    let file = scene.file.display().to_string();
    let mut doc: toml::Table = toml::from_str(&scene.text).map_err(|e| format!("{file}: {e}"))?;
    for k in &run.remove {
        keys::remove(&mut doc, k)
            .map_err(|e| format!("{file}: verify.run '{}': {e}", run.label))?;
    }
    for (k, v) in &run.set {
        keys::set(&mut doc, k, v.clone())
            .map_err(|e| format!("{file}: verify.run '{}': {e}", run.label))?;
    }
    if let Some(h) = size {
        keys::set(&mut doc, "mesh.element_size", toml::Value::Float(h))
            .map_err(|e| format!("{file}: {e}"))?;
    }
    let text = toml::to_string(&doc).map_err(|e| format!("{file}: {e}"))?;
    let s = case::load_str(&text, &scene.file)
        .map_err(|e| format!("verify.run '{}': {e}", run.label))?;
    Ok(s)
}

/// What one run measured: per check of the case (by index; empty where not measured), (time,
/// value) pairs; the mesh size; the points of `--plots`.
struct Measured {
    values: Vec<Vec<(f64, f64)>>,
    h: f64,
    points: Vec<f64>,
}

/// Runs `scene` and evaluates `checks` at their times.
fn measure(
    comm: &Comm,
    scene: &Scene,
    sol: &Solution,
    all: &[CheckSpec],
    idx: &[usize],
    plot: Option<&str>,
) -> Result<Measured, String> {
    let checks: Vec<&CheckSpec> = idx.iter().map(|&k| &all[k]).collect();
    let mut out = Measured {
        values: vec![Vec::new(); all.len()],
        h: 0.0,
        points: Vec::new(),
    };
    let end = scene.end_time;
    let at = |c: &CheckSpec, t: f64| match &c.times {
        Some(ts) => ts.iter().any(|&c| (c - t).abs() <= 1e-9 * t.max(1.0)),
        None => true,
    };
    let times: Vec<f64> = checks
        .iter()
        .flat_map(|c| c.times.clone().unwrap_or_default())
        .collect();
    let mut eval = |st: &mut State| -> Result<(), String> {
        for (k, c) in checks.iter().enumerate() {
            if at(c, st.time) && !c.measure.is_summary() {
                let v = probes::evaluate(comm, st, sol, c)?;
                let slot = &mut out.values[idx[k]];
                // without times the last output counts
                if c.times.is_none() {
                    slot.clear();
                }
                slot.push((st.time, v));
            }
        }
        out.h = probes::mesh_h(comm, st.sub);
        if let Some(axis) = plot {
            out.points = probes::plot_points(st, axis);
        }
        Ok(())
    };
    let summary = if scene.mechanics.is_some() {
        let (_, s) = super::mech_common::run_mech(
            comm,
            scene,
            &Overrides::default(),
            &mut |t, sub, th, m| {
                if t < end && times.is_empty() {
                    return Ok(());
                }
                m.update_fields();
                let temps = th.map(|p| p.corner_temperatures());
                eval(&mut State {
                    time: t,
                    scene,
                    sub,
                    temps,
                    mech: Some(m),
                })
            },
        )?;
        probes::Summary::Coupled(Box::new(s))
    } else {
        let (sub, _) = crate::model::distribute(comm, scene, None)?;
        let (s, _) = crate::solver::run_thermal(
            comm,
            scene,
            &sub,
            &Overrides::default(),
            &times,
            false,
            &mut |t, p| {
                eval(&mut State {
                    time: t,
                    scene,
                    sub: &sub,
                    temps: Some(p.corner_temperatures()),
                    mech: None,
                })
            },
        )?;
        probes::Summary::Heat(Box::new(s))
    };
    for (&k, c) in idx.iter().zip(&checks) {
        if c.measure.is_summary() {
            out.values[k] = vec![(end, probes::from_summary(&summary, c.measure)?)];
        } else if let Some(ts) = &c.times {
            if out.values[k].len() != ts.len() {
                return Err(format!(
                    "{}: verify.check '{}': its times must lie in [0, time.end]",
                    scene.file.display(),
                    c.label
                ));
            }
        } else if out.values[k].is_empty() {
            return Err(format!(
                "{}: the run produced no output at its end time",
                scene.file.display()
            ));
        }
    }
    Ok(out)
}

/// Runs the field case.
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let file = scene.file.display();
    let name = spec
        .solution
        .as_deref()
        .ok_or_else(|| format!("{file}: a field case names its verify.solution"))?;
    if spec.checks.is_empty() {
        return Err(format!(
            "{file}: a field case needs [[verify.check]] tables"
        ));
    }
    let runs = match spec.runs.is_empty() {
        true => vec![RunSpec::default()],
        false => spec.runs.clone(),
    };
    let mut rows = Vec::new();
    let mut accepted_at = vec![0usize; spec.checks.len()];
    let mut measured = Vec::new();
    for run in &runs {
        let start = Instant::now();
        let s = run_scene(scene, run, None)?;
        let sol = Solution::build(name, &s)?;
        let idx: Vec<usize> = (0..spec.checks.len())
            .filter(|&k| {
                spec.checks[k]
                    .runs
                    .as_ref()
                    .is_none_or(|r| run.label.contains(r.as_str()))
            })
            .collect();
        let plot = opts.plots.as_ref().and(spec.plot.as_deref());
        let m = measure(comm, &s, &sol, &spec.checks, &idx, plot)?;
        let wall = start.elapsed().as_secs_f64();
        for &k in &idx {
            let c = &spec.checks[k];
            let tol = match (c.tolerance, &c.measure) {
                (Some(t), _) => t,
                (None, Measure::HeatSteps) => probes::fixed_steps(&s)?,
                (None, _) => spec.tolerance,
            };
            for &(t, v) in &m.values[k] {
                let mut text = match run.label.is_empty() {
                    true => c.label.clone(),
                    false => format!("{} {}", run.label, c.label),
                };
                if c.times.is_some() {
                    text += &format!(" at t = {t} s");
                }
                let how = if c.measure.at_least() {
                    Check::AtLeast
                } else {
                    Check::AtMost
                };
                let acc = c.accepted.get(accepted_at[k]).copied();
                accepted_at[k] += 1;
                rows.push(Row::new(&scene.name, &text, v, tol, how, wall).with_accepted(acc));
            }
        }
        if let (Some(dir), Some(axis)) = (&opts.plots, spec.plot.as_deref()) {
            let label = if run.label.is_empty() {
                String::new()
            } else {
                format!("_{}", run.label.replace(' ', "_"))
            };
            probes::plot(
                comm,
                dir,
                &format!("{}{label}", scene.name),
                axis,
                &m.points,
                &sol,
                &s,
            )?;
        }
        measured.push(m);
    }
    // a check whose accepted values do not match its rows (changed runs or times) is stale
    for (k, c) in spec.checks.iter().enumerate() {
        if c.accepted.len() != accepted_at[k] {
            let label = &c.label;
            for r in rows.iter_mut().filter(|r| r.check.contains(label.as_str())) {
                r.accepted = None;
            }
        }
    }
    if let Some(order) = &spec.order {
        rows.extend(order_rows(
            comm, scene, spec, order, &runs, &measured, name,
        )?);
    }
    Ok(rows)
}

/// The observed order in h of `order.check` (its largest value over its times) and the
/// checks at the finest mesh.
fn order_rows(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    order: &OrderSpec,
    runs: &[RunSpec],
    measured: &[Measured],
    name: &str,
) -> Result<Vec<Row>, String> {
    let file = scene.file.display();
    let start = Instant::now();
    let r = match &order.run {
        Some(l) => runs
            .iter()
            .position(|r| &r.label == l)
            .ok_or_else(|| format!("{file}: verify.order.run '{l}' is not a run"))?,
        None => 0,
    };
    let main = spec.checks.iter().position(|c| c.label == order.check);
    let main = main.ok_or_else(|| {
        format!(
            "{file}: verify.order.check '{}' is not a check's label",
            order.check
        )
    })?;
    let mut idx = vec![main];
    for f in &order.finest {
        idx.extend((0..spec.checks.len()).filter(|&k| spec.checks[k].label.contains(&f.check)));
    }
    let nominal = match &scene.mesh {
        case::MeshSource::Generated { element_size, .. } => Some(*element_size),
        _ => None,
    };
    let mut hs = Vec::new();
    let mut at_sizes = Vec::new();
    for &h in &order.sizes {
        // the run at the case's own size is the one measured already
        let own_size = !runs[r].set.contains_key("mesh.element_size");
        let reuse = own_size
            && nominal.is_some_and(|n| (n - h).abs() <= 1e-12 * n)
            && idx.iter().all(|&k| !measured[r].values[k].is_empty());
        let m = match reuse {
            true => None,
            false => {
                let s = run_scene(scene, &runs[r], Some(h))?;
                Some(measure(
                    comm,
                    &s,
                    &Solution::build(name, &s)?,
                    &spec.checks,
                    &idx,
                    None,
                )?)
            }
        };
        let m = m.as_ref().unwrap_or(&measured[r]);
        hs.push(m.h);
        at_sizes.push(
            idx.iter()
                .map(|&k| m.values[k].iter().map(|v| v.1).fold(0.0, f64::max))
                .collect::<Vec<f64>>(),
        );
    }
    let wall = start.elapsed().as_secs_f64();
    let es: Vec<f64> = at_sizes.iter().map(|v| v[0]).collect();
    let label = format!(
        "{} observed order in h of the {} ({} meshes)",
        runs[r].label,
        order.check,
        order.sizes.len()
    );
    let mut rows = vec![Row::new(
        &scene.name,
        label.trim_start(),
        super::analytic::observed_order(&hs, &es),
        order.min,
        Check::AtLeast,
        wall,
    )
    .with_accepted(order.accepted)];
    let Some(finest) = (0..hs.len()).min_by(|&a, &b| hs[a].total_cmp(&hs[b])) else {
        return Ok(rows);
    };
    for f in &order.finest {
        let v = idx
            .iter()
            .enumerate()
            .filter(|(_, &k)| spec.checks[k].label.contains(&f.check))
            .map(|(j, _)| at_sizes[finest][j])
            .fold(0.0, f64::max);
        let text = format!("{} at the finest mesh (h = {:.2e} m)", f.label, hs[finest]);
        rows.push(
            Row::new(&scene.name, &text, v, f.tolerance, Check::AtMost, wall)
                .with_accepted(f.accepted),
        );
    }
    Ok(rows)
}

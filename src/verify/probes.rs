//! The measures of the field comparer (`field.rs`): what a check reads from a run's state at
//! one output (node temperatures, triangle stresses and strains over a region, boundary
//! displacements, unbalanced forces) or from its summary (heat balance, unconverged
//! equilibria, heat steps), compared with the closed form and reduced to one number over all
//! ranks. Also the mesh size of the order studies and the `--plots` profiles.

use super::field::CheckSpec;
use super::solutions::{Component, Solution};
use crate::case::{MeshSource, Scene};
use crate::comm::Comm;
use crate::coupled::CoupledSummary;
use crate::io::{plot_profiles, Series, SeriesStyle};
use crate::mechanics::problem::MechanicalProblem;
use crate::solver::RunSummary;
use crate::subdomain::Subdomain;
use serde::Deserialize;
use std::path::Path;

/// What a check measures.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Largest |T - T_exact| at the triangle corners over `scale`.
    TemperatureMaxError,
    /// Area-weighted relative L2 error of the corner temperatures.
    TemperatureL2Error,
    /// |mean stress - mean exact| of one component over a region, over `scale` (or relative).
    StressMeanError,
    /// Largest |stress - exact| of any triangle over the components, over `scale`.
    StressMaxError,
    /// Area-weighted L2 error over the components, over `scale`.
    StressL2Error,
    /// |mean triangle strain (exx + eyy) / 2 / exact - 1|.
    StrainMeanError,
    /// |(mean displacement of `to` - of `from`) along `axis` / extent / exact strain - 1|.
    BoundaryStrainError,
    /// |E_app / E - 1| of a bar from its boundaries' displacements.
    ApparentModulusError,
    /// |nu_app / nu - 1| of a bar.
    ApparentPoissonError,
    /// Largest |dT - dT_exact| / |dT_exact| of any triangle (a uniform heating stays uniform).
    UniformTemperature,
    /// Largest unbalanced force on a free node component over (`scale` x mean element size).
    UnbalancedForce,
    /// The heat balance's relative imbalance (summary).
    HeatBalance,
    /// Equilibria (relaxations or Newton) that missed their tolerance (summary).
    Unconverged,
    /// Newton equilibria handed to the damped relaxation (summary).
    Fallbacks,
    /// Heat steps taken; tolerance: the fixed step's count (summary).
    HeatSteps,
}

impl Measure {
    /// Read from the run's summary, not from a state.
    pub fn is_summary(self) -> bool {
        matches!(
            self,
            Measure::HeatBalance | Measure::Unconverged | Measure::Fallbacks | Measure::HeatSteps
        )
    }

    /// Passes at or above its tolerance (none of these; orders are `[verify.order]`).
    pub fn at_least(self) -> bool {
        false
    }
}

/// A run's state at one output.
pub struct State<'a> {
    pub time: f64,
    pub scene: &'a Scene,
    pub sub: &'a Subdomain,
    /// Corner temperatures.
    pub temps: Option<Vec<f64>>,
    pub mech: Option<&'a mut MechanicalProblem>,
}

/// A run's summary.
pub enum Summary {
    Heat(Box<RunSummary>),
    Coupled(Box<CoupledSummary>),
}

fn need<'a, T>(v: Option<&'a T>, what: &str, c: &CheckSpec) -> Result<&'a T, String> {
    v.ok_or_else(|| format!("verify.check '{}': the run has no {what}", c.label))
}

/// The check's value at this state (collective).
pub fn evaluate(comm: &Comm, st: &mut State, sol: &Solution, c: &CheckSpec) -> Result<f64, String> {
    let sub = st.sub;
    let scale = |name: &Option<String>| -> Result<f64, String> {
        match name.as_deref() {
            None | Some("exact") => Ok(1.0),
            Some(n) => sol.scale(n),
        }
    };
    let components = || -> Result<Vec<Component>, String> {
        c.components
            .iter()
            .map(|s| {
                Component::parse(s).ok_or_else(|| {
                    format!(
                        "verify.check '{}': unknown component '{s}' (xx, yy, xy, rr, tt)",
                        c.label
                    )
                })
            })
            .collect()
    };
    let no_closed_form = || {
        format!(
            "verify.check '{}': the solution has no closed form for this measure",
            c.label
        )
    };
    Ok(match c.measure {
        Measure::TemperatureMaxError | Measure::TemperatureL2Error => {
            let temps = need(st.temps.as_ref(), "temperatures", c)?;
            let (mut num, mut den, mut max) = (0.0, 0.0, 0.0f64);
            for t in 0..sub.n_triangles() {
                let p = &sub.node_xy[3 * t..3 * t + 3];
                let area = sub.triangle_area(t);
                for k in 0..3 {
                    let e = sol
                        .temperature(p[k][0], p[k][1], st.time)
                        .ok_or_else(no_closed_form)?;
                    let d = temps[3 * t + k] - e;
                    num += area / 3.0 * d * d;
                    den += area / 3.0 * e * e;
                    max = max.max(d.abs());
                }
            }
            let mut s = [num, den];
            comm.sum_slice(&mut s);
            match c.measure {
                Measure::TemperatureMaxError => comm.max(max) / scale(&c.scale)?,
                _ => (s[0] / s[1]).sqrt(),
            }
        }
        Measure::StressMeanError | Measure::StressMaxError | Measure::StressL2Error => {
            let m = need(st.mech.as_deref(), "mechanics", c)?;
            let comps = components()?;
            let region = Region::of(comm, st.scene, sub, sol, c)?;
            let count = c.weight.as_deref() == Some("count");
            // sums: weight, numerical, exact (the first component's means), squared error, area
            let (mut s, mut max) = ([0.0; 5], 0.0f64);
            for t in 0..sub.n_triangles() {
                let (x, y) = centroid(sub, t);
                if !region.holds(x, y) {
                    continue;
                }
                let area = sub.triangle_area(t);
                let cart = [m.stress[0][t], m.stress[1][t], m.stress[2][t]];
                let mut sq = 0.0;
                for (k, &comp) in comps.iter().enumerate() {
                    let (v, e) = (
                        comp.of(cart, x, y),
                        sol.stress(x, y, comp).ok_or_else(no_closed_form)?,
                    );
                    if k == 0 {
                        let w = if count { 1.0 } else { area };
                        s[0] += w;
                        s[1] += w * v;
                        s[2] += w * e;
                    }
                    sq += (v - e).powi(2);
                    max = max.max((v - e).abs());
                }
                s[3] += area * sq;
                s[4] += area;
            }
            comm.sum_slice(&mut s);
            let sc = scale(&c.scale)?;
            match c.measure {
                _ if s[0] <= 0.0 => {
                    return Err(format!(
                        "{}: verify.check '{}': no triangle centroid in its region: widen it",
                        st.scene.file.display(),
                        c.label
                    ))
                }
                Measure::StressMeanError if c.scale.as_deref() == Some("exact") => {
                    (s[1] / s[2] - 1.0).abs()
                }
                Measure::StressMeanError => ((s[1] - s[2]) / s[0]).abs() / sc,
                Measure::StressMaxError => comm.max(max) / sc,
                _ => (s[3] / s[4]).sqrt() / sc,
            }
        }
        Measure::StrainMeanError => {
            let m = need(st.mech.as_deref(), "mechanics", c)?;
            let eps = sol.strain().ok_or_else(no_closed_form)?;
            let mean = |f: &[f64]| {
                let mut s = [0.0, 0.0];
                for (t, v) in f.iter().enumerate().take(sub.n_triangles()) {
                    let a = sub.triangle_area(t);
                    s[0] += a * v;
                    s[1] += a;
                }
                comm.sum_slice(&mut s);
                s[0] / s[1]
            };
            (0.5 * (mean(&m.strain[0]) + mean(&m.strain[1])) / eps - 1.0).abs()
        }
        Measure::BoundaryStrainError
        | Measure::ApparentModulusError
        | Measure::ApparentPoissonError => {
            let m = need(st.mech.as_deref(), "mechanics", c)?;
            let b = extent(comm, sub);
            let size = [b[1] - b[0], b[3] - b[2]];
            let mut d = Vec::new();
            for name in &c.boundaries {
                d.push(boundary_mean_displacement(comm, sub, m, name)?);
            }
            let want = if c.measure == Measure::ApparentPoissonError {
                4
            } else {
                2
            };
            if d.len() != want {
                return Err(format!(
                    "verify.check '{}': give {want} boundaries",
                    c.label
                ));
            }
            let exx = (d[1][0] - d[0][0]) / size[0];
            match c.measure {
                Measure::BoundaryStrainError => {
                    let eps = sol.strain().ok_or_else(no_closed_form)?;
                    let strain = match c.axis.as_deref() {
                        Some("y") => (d[1][1] - d[0][1]) / size[1],
                        _ => exx,
                    };
                    (strain / eps - 1.0).abs()
                }
                Measure::ApparentModulusError => {
                    let (e, _, traction) = sol.bar().ok_or_else(no_closed_form)?;
                    (traction / exx / e - 1.0).abs()
                }
                _ => {
                    let (_, nu, _) = sol.bar().ok_or_else(no_closed_form)?;
                    let eyy = (d[3][1] - d[2][1]) / size[1];
                    (-eyy / exx / nu - 1.0).abs()
                }
            }
        }
        Measure::UniformTemperature => {
            let m = need(st.mech.as_deref(), "mechanics", c)?;
            let dt = sol.rise().ok_or_else(no_closed_form)?;
            let dev = (0..sub.n_triangles())
                .map(|t| (m.delta_t[t] - dt).abs())
                .fold(0.0, f64::max);
            comm.max(dev) / dt.abs()
        }
        Measure::UnbalancedForce => {
            let m = need(st.mech.as_deref(), "mechanics", c)?;
            let mut unb = 0.0f64;
            for i in 0..3 * sub.n_triangles() {
                let fixed = m.fixed_velocity(i);
                if fixed[0].is_nan() {
                    unb = unb.max(m.fx[i].abs());
                }
                if fixed[1].is_nan() {
                    unb = unb.max(m.fy[i].abs());
                }
            }
            let area: f64 = comm.sum((0..sub.n_triangles()).map(|t| sub.triangle_area(t)).sum());
            let h = (2.0 * area / sub.n_triangles_global as f64).sqrt();
            comm.max(unb) / (scale(&c.scale)? * h)
        }
        Measure::HeatBalance | Measure::Unconverged | Measure::Fallbacks | Measure::HeatSteps => {
            unreachable!("summary measures")
        }
    })
}

/// A summary measure.
pub fn from_summary(s: &Summary, m: Measure) -> Result<f64, String> {
    Ok(match (m, s) {
        (Measure::HeatBalance, Summary::Heat(s)) => s.heat_imbalance,
        (Measure::HeatSteps, Summary::Heat(s)) => s.steps as f64,
        (Measure::Unconverged, Summary::Coupled(s)) => s.unconverged_relaxations as f64,
        (Measure::Fallbacks, Summary::Coupled(s)) => s.fallbacks as f64,
        (m, _) => return Err(format!("the measure {m:?} does not apply to this run")),
    })
}

/// The fixed step's count of steps, `ceil(end / thermal.time_step)`.
pub fn fixed_steps(scene: &Scene) -> Result<f64, String> {
    let dt = scene.thermal.as_ref().and_then(|t| t.time_step);
    let dt = dt.ok_or_else(|| {
        format!(
            "{}: heat_steps needs thermal.time_step",
            scene.file.display()
        )
    })?;
    Ok((scene.end_time / dt).ceil())
}

/// Where a check's triangles lie.
enum Region {
    All,
    Y(f64, f64),
    R(f64, f64),
}

impl Region {
    fn of(
        comm: &Comm,
        scene: &Scene,
        sub: &Subdomain,
        sol: &Solution,
        c: &CheckSpec,
    ) -> Result<Region, String> {
        if let Some([f0, f1]) = c.y_band {
            let b = extent(comm, sub);
            return Ok(Region::Y(
                b[2] + f0 * (b[3] - b[2]),
                b[2] + f1 * (b[3] - b[2]),
            ));
        }
        let Some(band) = &c.r_band else {
            return Ok(Region::All);
        };
        let Solution::Cylinder { a, b, .. } = *sol else {
            return Err(format!(
                "verify.check '{}': r_band needs an annulus solution",
                c.label
            ));
        };
        let h = match &scene.mesh {
            MeshSource::Generated { element_size, .. } => *element_size,
            _ => {
                return Err(format!(
                    "verify.check '{}': r_band needs a generated mesh",
                    c.label
                ))
            }
        };
        let w = c.band_width.unwrap_or(0.5) * h;
        let mid = 0.5 * (a + b);
        Ok(match band.as_str() {
            "inner" => Region::R(a, a + w),
            "mid" => Region::R(mid - 0.5 * w, mid + 0.5 * w),
            "outer" => Region::R(b - w, b),
            o => {
                return Err(format!(
                    "verify.check '{}': r_band '{o}': inner, mid or outer",
                    c.label
                ))
            }
        })
    }

    fn holds(&self, x: f64, y: f64) -> bool {
        match *self {
            Region::All => true,
            Region::Y(lo, hi) => y >= lo && y <= hi,
            Region::R(lo, hi) => (lo..=hi).contains(&x.hypot(y)),
        }
    }
}

fn centroid(sub: &Subdomain, t: usize) -> (f64, f64) {
    let p = &sub.node_xy[3 * t..3 * t + 3];
    (
        (p[0][0] + p[1][0] + p[2][0]) / 3.0,
        (p[0][1] + p[1][1] + p[2][1]) / 3.0,
    )
}

/// Equivalent equilateral edge length of the mesh, `sqrt(4 A / (sqrt 3 N))` (global).
pub fn mesh_h(comm: &Comm, sub: &Subdomain) -> f64 {
    let a = comm.sum((0..sub.n_triangles()).map(|t| sub.triangle_area(t)).sum());
    (4.0 * a / (3f64.sqrt() * sub.n_triangles_global as f64)).sqrt()
}

/// Global bounding box `[x_min, x_max, y_min, y_max]` of the initial mesh.
fn extent(comm: &Comm, sub: &Subdomain) -> [f64; 4] {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &sub.node_xy {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    [
        comm.min(lo[0]),
        comm.max(hi[0]),
        comm.min(lo[1]),
        comm.max(hi[1]),
    ]
}

/// Length-weighted mean displacement `[ux, uy]` of a boundary (edge midpoints).
fn boundary_mean_displacement(
    comm: &Comm,
    sub: &Subdomain,
    m: &MechanicalProblem,
    name: &str,
) -> Result<[f64; 2], String> {
    let b = super::mech_common::boundary(sub, name)?;
    Ok(boundary_mean_displacement_of(comm, sub, m, b))
}

/// Length-weighted mean displacement `[ux, uy]` of boundary `b` (edge midpoints; global,
/// collective).
pub fn boundary_mean_displacement_of(
    comm: &Comm,
    sub: &Subdomain,
    m: &MechanicalProblem,
    b: usize,
) -> [f64; 2] {
    let mut s = [0.0; 3];
    for e in sub
        .boundary_edges
        .iter()
        .filter(|e| e.boundary as usize == b)
    {
        let t = e.tri as usize;
        let (i, j) = (3 * t + e.edge as usize, 3 * t + (e.edge as usize + 1) % 3);
        let len = (m.x0[j] - m.x0[i]).hypot(m.y0[j] - m.y0[i]);
        s[0] += len * 0.5 * ((m.x[i] - m.x0[i]) + (m.x[j] - m.x0[j]));
        s[1] += len * 0.5 * ((m.y[i] - m.y0[i]) + (m.y[j] - m.y0[j]));
        s[2] += len;
    }
    comm.sum_slice(&mut s);
    [s[0] / s[2], s[1] / s[2]]
}

/// (axis value, temperature or hoop stress, radial stress) of this rank's corners or
/// triangles, for `--plots`.
pub fn plot_points(st: &State, axis: &str) -> Vec<f64> {
    let sub = st.sub;
    let along = |x: f64, y: f64| if axis == "r" { x.hypot(y) } else { x };
    match (&st.temps, &st.mech) {
        (Some(t), None) => sub
            .node_xy
            .iter()
            .zip(t)
            .flat_map(|(p, v)| [along(p[0], p[1]), *v, 0.0])
            .collect(),
        (_, Some(m)) => (0..sub.n_triangles())
            .flat_map(|t| {
                let (x, y) = centroid(sub, t);
                let cart = [m.stress[0][t], m.stress[1][t], m.stress[2][t]];
                [
                    along(x, y),
                    Component::Tt.of(cart, x, y),
                    Component::Rr.of(cart, x, y),
                ]
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// Draws the computed points against the closed form (root writes `DIR/NAME.png`).
pub fn plot(
    comm: &Comm,
    dir: &Path,
    name: &str,
    axis: &str,
    points: &[f64],
    sol: &Solution,
    scene: &Scene,
) -> Result<(), String> {
    let Some(all) = comm.gather_to_root(points) else {
        return Ok(());
    };
    let pts: Vec<[f64; 3]> = all.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let lo = pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let hi = pts.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let at = |i: usize| lo + (hi - lo) * i as f64 / 200.0;
    // along y = 0 (x axis) or the x axis as a radius
    let heat = scene.mechanics.is_none();
    let line = |k: usize| -> Vec<(f64, f64)> {
        (0..=200)
            .filter_map(|i| {
                let x = at(i);
                let v = match (heat, k) {
                    (true, _) => sol.temperature(x, 0.0, scene.end_time),
                    (false, 1) => sol.stress(x, 0.0, Component::Tt).map(|v| v * 1e-6),
                    (false, _) => sol.stress(x, 0.0, Component::Rr).map(|v| v * 1e-6),
                };
                v.map(|v| (x, v))
            })
            .collect()
    };
    let marks = |k: usize, f: f64| pts.iter().map(|p| (p[0], p[k] * f)).collect::<Vec<_>>();
    let series = |label: &str, points, style| Series {
        label: label.into(),
        points,
        style,
    };
    let (y_label, list) = match heat {
        true => (
            "temperature (K)",
            vec![
                series("fdemtm (nodes)", marks(1, 1.0), SeriesStyle::Markers),
                series("analytic", line(1), SeriesStyle::Line),
            ],
        ),
        false => (
            "stress (MPa)",
            vec![
                series(
                    "hoop, fdemtm (triangles)",
                    marks(1, 1e-6),
                    SeriesStyle::Markers,
                ),
                series(
                    "radial, fdemtm (triangles)",
                    marks(2, 1e-6),
                    SeriesStyle::Markers,
                ),
                series("hoop, analytic", line(1), SeriesStyle::Line),
                series("radial, analytic", line(2), SeriesStyle::Line),
            ],
        ),
    };
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    plot_profiles(
        &dir.join(format!("{name}.png")),
        name,
        &format!("{axis} (m)"),
        y_label,
        &list,
    )
    .map_err(|e| e.to_string())
}

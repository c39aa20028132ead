//! Elastic mechanics verification cases (reference sheet sections 1 and 2.5):
//!
//! - `heated_block`: a square heated uniformly by `dT` (insulated, so the heat solver keeps it
//!   uniform). `[verify.params] restraint = "restrained"`: every boundary fixed, the mean
//!   stresses `sxx`, `syy` against `-E alpha dT / (1 - nu)` (plane stress) and
//!   `-E alpha dT / (1 - 2 nu)` (plane strain), plus the largest deviation of any triangle.
//!   `restraint = "free"`: roller supports only (boundary names in the params), the strain
//!   measured from the boundary displacements and the mean triangle strain against `alpha dT`
//!   (plane stress) and `(1 + nu) alpha dT` (plane strain), and the largest stress of any
//!   triangle against `E alpha dT`. `planes = ["stress", "strain"]` runs both plane modes on
//!   the same scene.
//! - `bar_modulus`: a bar on rollers (one end fixed in x, one side fixed in y) pulled at the
//!   other end by a traction; the apparent modulus `E_app = t / (axial strain from the end
//!   displacement)` against `E` (plane stress; `E / (1 - nu^2)` plane strain) for several joint
//!   penalties `p = f E` (`penalty_factors`, each with its own tolerance), and the apparent
//!   Poisson ratio from the lateral contraction.
//!
//! The analytic values are in `analytic` (unit-tested); every measurement is reduced over
//! ranks, so all ranks report the same rows.

use super::mech_common::{boundary, run_mech};
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{Scene, VerifySpec};
use crate::comm::Comm;
use crate::mechanics::material::PlaneMode;
use crate::mechanics::problem::{MechanicalCondition, MechanicalProblem};
use crate::solver::Overrides;
use crate::subdomain::Subdomain;
use std::time::Instant;

/// Closed forms of the reference sheet (section 1, "Thermal stress"; uniaxial stress).
pub mod analytic {
    use crate::mechanics::material::PlaneMode;

    /// In-plane stress of a fully restrained body heated by `dt` (both in-plane components):
    /// `-E alpha dT / (1 - nu)` (plane stress), `-E alpha dT / (1 - 2 nu)` (plane strain).
    pub fn restrained_stress(e: f64, nu: f64, alpha: f64, dt: f64, plane: PlaneMode) -> f64 {
        match plane {
            PlaneMode::Stress => -e * alpha * dt / (1.0 - nu),
            PlaneMode::Strain => -e * alpha * dt / (1.0 - 2.0 * nu),
        }
    }

    /// In-plane strain of a free body heated by `dt`: `alpha dT` (plane stress),
    /// `(1 + nu) alpha dT` (plane strain, `eps_zz = 0`).
    pub fn free_strain(nu: f64, alpha: f64, dt: f64, plane: PlaneMode) -> f64 {
        match plane {
            PlaneMode::Stress => alpha * dt,
            PlaneMode::Strain => (1.0 + nu) * alpha * dt,
        }
    }

    /// The in-plane modulus of uniaxial stress (`sigma_yy = 0`): `E` (plane stress),
    /// `E / (1 - nu^2)` (plane strain).
    pub fn uniaxial_modulus(e: f64, nu: f64, plane: PlaneMode) -> f64 {
        match plane {
            PlaneMode::Stress => e,
            PlaneMode::Strain => e / (1.0 - nu * nu),
        }
    }

    /// The in-plane Poisson ratio of uniaxial stress, `-eps_yy / eps_xx`: `nu` (plane
    /// stress), `nu / (1 - nu)` (plane strain).
    pub fn uniaxial_poisson(nu: f64, plane: PlaneMode) -> f64 {
        match plane {
            PlaneMode::Stress => nu,
            PlaneMode::Strain => nu / (1.0 - nu),
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        const E: f64 = 50e9;
        const NU: f64 = 0.25;
        const A: f64 = 1e-5;

        /// Plane strain in-plane law `s = lambda tr(e) I + 2 mu e - 3 K alpha dT I`.
        fn plane_strain_stress(exx: f64, eyy: f64, dt: f64) -> [f64; 2] {
            let lam = E * NU / ((1.0 + NU) * (1.0 - 2.0 * NU));
            let mu = E / (2.0 * (1.0 + NU));
            let k = E / (3.0 * (1.0 - 2.0 * NU));
            let tr = exx + eyy;
            [
                lam * tr + 2.0 * mu * exx - 3.0 * k * A * dt,
                lam * tr + 2.0 * mu * eyy - 3.0 * k * A * dt,
            ]
        }

        /// Plane stress law with `K* = E / (3 (1 - nu))` (the sheet's FLAC form).
        fn plane_stress_stress(exx: f64, eyy: f64, dt: f64) -> [f64; 2] {
            let c = E / (1.0 - NU * NU);
            let ks = E / (3.0 * (1.0 - NU));
            [
                c * (exx + NU * eyy) - 3.0 * ks * A * dt,
                c * (eyy + NU * exx) - 3.0 * ks * A * dt,
            ]
        }

        #[test]
        fn restrained_matches_the_constitutive_law_at_zero_strain() {
            let dt = 100.0;
            let s = plane_stress_stress(0.0, 0.0, dt);
            let r = restrained_stress(E, NU, A, dt, PlaneMode::Stress);
            assert!((s[0] - r).abs() < 1e-6 * r.abs() && (s[1] - r).abs() < 1e-6 * r.abs());
            let s = plane_strain_stress(0.0, 0.0, dt);
            let r = restrained_stress(E, NU, A, dt, PlaneMode::Strain);
            assert!((s[0] - r).abs() < 1e-6 * r.abs() && (s[1] - r).abs() < 1e-6 * r.abs());
            // the sheet's example numbers: -66.7 MPa (stress), -100 MPa (strain)
            assert!((restrained_stress(E, NU, A, dt, PlaneMode::Stress) + 66.6667e6).abs() < 1e3);
            assert!((restrained_stress(E, NU, A, dt, PlaneMode::Strain) + 100e6).abs() < 1e-3);
        }

        #[test]
        fn free_strain_is_stress_free() {
            let dt = 100.0;
            let e = free_strain(NU, A, dt, PlaneMode::Stress);
            let s = plane_stress_stress(e, e, dt);
            assert!(s[0].abs() < 1e-6 && s[1].abs() < 1e-6);
            let e = free_strain(NU, A, dt, PlaneMode::Strain);
            let s = plane_strain_stress(e, e, dt);
            assert!(s[0].abs() < 1e-6 && s[1].abs() < 1e-6);
        }

        #[test]
        fn uniaxial_stress_state() {
            let sx = 10e6;
            for plane in [PlaneMode::Stress, PlaneMode::Strain] {
                let exx = sx / uniaxial_modulus(E, NU, plane);
                let eyy = -uniaxial_poisson(NU, plane) * exx;
                let s = match plane {
                    PlaneMode::Stress => plane_stress_stress(exx, eyy, 0.0),
                    PlaneMode::Strain => plane_strain_stress(exx, eyy, 0.0),
                };
                assert!((s[0] - sx).abs() < 1e-6 * sx, "{plane:?} {s:?}");
                assert!(s[1].abs() < 1e-6 * sx, "{plane:?} {s:?}");
            }
        }
    }
}

/// Runs the case `spec.kind` of this module.
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let _ = opts;
    match spec.kind.as_str() {
        "heated_block" => heated_block(comm, scene, spec),
        "bar_modulus" => bar_modulus(comm, scene, spec),
        other => Err(format!(
            "{}: verify.kind = '{other}' is not a case of mech_elastic (heated_block, bar_modulus)",
            scene.file.display()
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// parameters

fn params(spec: &VerifySpec) -> toml::Table {
    spec.params.clone().unwrap_or_default()
}

fn param_str(scene: &Scene, p: &toml::Table, key: &str, default: &str) -> Result<String, String> {
    match p.get(key) {
        None => Ok(default.to_string()),
        Some(toml::Value::String(s)) => Ok(s.clone()),
        Some(v) => Err(format!(
            "{}: verify.params.{key} must be a string, got {v}",
            scene.file.display()
        )),
    }
}

fn param_f64_list(scene: &Scene, p: &toml::Table, key: &str) -> Result<Option<Vec<f64>>, String> {
    let Some(v) = p.get(key) else {
        return Ok(None);
    };
    let bad = || {
        format!(
            "{}: verify.params.{key} must be an array of numbers",
            scene.file.display()
        )
    };
    let a = v.as_array().ok_or_else(bad)?;
    a.iter()
        .map(|x| {
            x.as_float()
                .or_else(|| x.as_integer().map(|i| i as f64))
                .ok_or_else(bad)
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// The plane modes to run: `params.planes` (names) or the case's own.
fn planes(scene: &Scene, p: &toml::Table) -> Result<Vec<PlaneMode>, String> {
    let me = scene.mechanics.as_ref().ok_or_else(|| {
        format!(
            "{}: this verification needs [mechanics]",
            scene.file.display()
        )
    })?;
    let Some(v) = p.get("planes") else {
        return Ok(vec![me.plane]);
    };
    let bad = || {
        format!(
            "{}: verify.params.planes must be an array of \"stress\" / \"strain\"",
            scene.file.display()
        )
    };
    v.as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|x| match x.as_str() {
            Some("stress") => Ok(PlaneMode::Stress),
            Some("strain") => Ok(PlaneMode::Strain),
            _ => Err(bad()),
        })
        .collect()
}

fn plane_name(p: PlaneMode) -> &'static str {
    match p {
        PlaneMode::Stress => "plane stress",
        PlaneMode::Strain => "plane strain",
    }
}

/// Young's modulus, Poisson ratio and expansion of the (single) material.
fn elastic_props(scene: &Scene) -> Result<(f64, f64, f64), String> {
    if scene.materials.len() != 1 {
        return Err(format!(
            "{}: this verification expects one material",
            scene.file.display()
        ));
    }
    let m = &scene.materials[0];
    match (m.young_modulus, m.poisson_ratio) {
        (Some(e), Some(nu)) => Ok((e, nu, m.thermal_expansion.unwrap_or(0.0))),
        _ => Err(format!(
            "{}: the material needs young_modulus and poisson_ratio",
            scene.file.display()
        )),
    }
}

fn with_plane(scene: &Scene, plane: PlaneMode) -> Scene {
    let mut s = scene.clone();
    if let Some(me) = s.mechanics.as_mut() {
        me.plane = plane;
    }
    s
}

// ---------------------------------------------------------------------------------------------
// measurements (all global)

/// Area-weighted mean of a per-triangle field.
fn area_mean(comm: &Comm, sub: &Subdomain, f: &[f64]) -> f64 {
    let mut s = [0.0, 0.0];
    for (t, v) in f.iter().enumerate().take(sub.n_triangles()) {
        let a = sub.triangle_area(t);
        s[0] += a * v;
        s[1] += a;
    }
    comm.sum_slice(&mut s);
    s[0] / s[1]
}

/// Length-weighted mean displacement `[ux, uy]` of a boundary (edge midpoints) and its
/// length.
fn boundary_mean_displacement(
    comm: &Comm,
    sub: &Subdomain,
    mech: &MechanicalProblem,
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
        let len = (mech.x0[j] - mech.x0[i]).hypot(mech.y0[j] - mech.y0[i]);
        s[0] += len * 0.5 * ((mech.x[i] - mech.x0[i]) + (mech.x[j] - mech.x0[j]));
        s[1] += len * 0.5 * ((mech.y[i] - mech.y0[i]) + (mech.y[j] - mech.y0[j]));
        s[2] += len;
    }
    comm.sum_slice(&mut s);
    [s[0] / s[2], s[1] / s[2]]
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

/// The state a case inspects at the end of its run.
struct EndState {
    time: f64,
    mean: [f64; 5],
    max_dev: [f64; 3],
    max_dt_dev: f64,
    disp: Vec<[f64; 2]>,
    /// Width and height of the initial mesh's bounding box.
    size: [f64; 2],
    /// Largest unbalanced force on a free node component (N/m).
    unbalanced: f64,
    /// Mean element size `sqrt(2 A_mean)`.
    h_mean: f64,
}

/// Runs `scene` and, at its last output, measures the area-weighted mean of `sxx, syy, sxy,
/// exx, eyy`, the largest `|sxx - s_ref|, |syy - s_ref|, |sxy|` of any triangle, the largest
/// `|dT - dt_ref|` and the mean displacement of each boundary in `bnames`.
fn run_and_measure(
    comm: &Comm,
    scene: &Scene,
    s_ref: f64,
    dt_ref: f64,
    bnames: &[&str],
) -> Result<(EndState, crate::coupled::CoupledSummary), String> {
    let end = scene.end_time;
    let mut state: Option<EndState> = None;
    let (sub, summary) = run_mech(
        comm,
        scene,
        &Overrides::default(),
        &mut |time, sub, _, mech| {
            if time < end {
                return Ok(());
            }
            mech.update_fields();
            let n = sub.n_triangles();
            let mut mean = [0.0; 5];
            for (k, f) in [
                &mech.stress[0],
                &mech.stress[1],
                &mech.stress[2],
                &mech.strain[0],
                &mech.strain[1],
            ]
            .into_iter()
            .enumerate()
            {
                mean[k] = area_mean(comm, sub, f);
            }
            let mut dev = [0.0f64; 3];
            let mut ddt = 0.0f64;
            for t in 0..n {
                dev[0] = dev[0].max((mech.stress[0][t] - s_ref).abs());
                dev[1] = dev[1].max((mech.stress[1][t] - s_ref).abs());
                dev[2] = dev[2].max(mech.stress[2][t].abs());
                ddt = ddt.max((mech.delta_t[t] - dt_ref).abs());
            }
            let mut unb = 0.0f64;
            for i in 0..3 * n {
                if mech.fixed_velocity(i)[0].is_nan() {
                    unb = unb.max(mech.fx[i].abs());
                }
                if mech.fixed_velocity(i)[1].is_nan() {
                    unb = unb.max(mech.fy[i].abs());
                }
            }
            let area: f64 = comm.sum((0..n).map(|t| sub.triangle_area(t)).sum());
            let mut disp = Vec::new();
            for name in bnames {
                disp.push(boundary_mean_displacement(
                    comm,
                    sub,
                    mech,
                    boundary(sub, name)?,
                ));
            }
            state = Some(EndState {
                time,
                mean,
                max_dev: [comm.max(dev[0]), comm.max(dev[1]), comm.max(dev[2])],
                max_dt_dev: comm.max(ddt),
                disp,
                size: [0.0; 2],
                unbalanced: comm.max(unb),
                h_mean: (2.0 * area / sub.n_triangles_global as f64).sqrt(),
            });
            Ok(())
        },
    )?;
    let mut s = state.ok_or("the run produced no output at its end time")?;
    let b = extent(comm, &sub);
    s.size = [b[1] - b[0], b[3] - b[2]];
    Ok((s, summary))
}

// ---------------------------------------------------------------------------------------------
// heated block

fn heated_block(comm: &Comm, scene: &Scene, spec: &VerifySpec) -> Result<Vec<Row>, String> {
    let p = params(spec);
    let restraint = param_str(scene, &p, "restraint", "restrained")?;
    let (e, nu, alpha) = elastic_props(scene)?;
    let me = scene.mechanics.as_ref().ok_or("no mechanics")?;
    let th = scene.thermal.as_ref().ok_or_else(|| {
        format!(
            "{}: heated_block needs thermal physics",
            scene.file.display()
        )
    })?;
    let t_init = scene.materials[0]
        .initial_temperature
        .unwrap_or(th.initial_temperature);
    let dt = t_init - me.reference_temperature;
    if dt == 0.0 || alpha == 0.0 {
        return Err(format!(
            "{}: heated_block needs a temperature rise (initial minus reference temperature) \
             and a thermal expansion",
            scene.file.display()
        ));
    }
    let pen = scene.materials[0].normal_penalty.unwrap_or(100.0 * e) / e;
    let tol = spec.tolerance;
    let name = scene.name.as_str();
    let mut rows = Vec::new();
    for plane in planes(scene, &p)? {
        let s = with_plane(scene, plane);
        let pn = plane_name(plane);
        let start = Instant::now();
        match restraint.as_str() {
            "restrained" => {
                let s_ref = analytic::restrained_stress(e, nu, alpha, dt, plane);
                let (st, sum) = run_and_measure(comm, &s, s_ref, dt, &[])?;
                let w = start.elapsed().as_secs_f64();
                let dev_tol = p.get("max_deviation").and_then(|v| v.as_float());
                rows.push(Row::new(
                    name,
                    &format!(
                        "{pn}: |mean sxx / (-E a dT/(1-{}nu)) - 1|, p = {pen:.0} E (t = {:.3e} s)",
                        if plane == PlaneMode::Strain { "2 " } else { "" },
                        st.time
                    ),
                    (st.mean[0] / s_ref - 1.0).abs(),
                    tol,
                    Check::AtMost,
                    w,
                ));
                rows.push(Row::new(
                    name,
                    &format!("{pn}: |mean syy / s_restrained - 1|, p = {pen:.0} E"),
                    (st.mean[1] / s_ref - 1.0).abs(),
                    tol,
                    Check::AtMost,
                    w,
                ));
                rows.push(Row::new(
                    name,
                    &format!(
                        "{pn}: largest |sxx, syy - s_restrained| / |s_restrained| of any triangle"
                    ),
                    st.max_dev[0].max(st.max_dev[1]) / s_ref.abs(),
                    dev_tol.unwrap_or(tol),
                    Check::AtMost,
                    w,
                ));
                rows.push(Row::new(
                    name,
                    &format!("{pn}: largest |sxy| / |s_restrained| of any triangle"),
                    st.max_dev[2] / s_ref.abs(),
                    dev_tol.unwrap_or(tol),
                    Check::AtMost,
                    w,
                ));
                rows.extend(common_rows(name, pn, &st, &sum, dt, Equilibrium::Core, w));
            }
            "free" => {
                let fixed_x = param_str(scene, &p, "fixed_x", "left")?;
                let fixed_y = param_str(scene, &p, "fixed_y", "bottom")?;
                let free_x = param_str(scene, &p, "free_x", "right")?;
                let free_y = param_str(scene, &p, "free_y", "top")?;
                let (st, sum) =
                    run_and_measure(comm, &s, 0.0, dt, &[&fixed_x, &free_x, &fixed_y, &free_y])?;
                let w = start.elapsed().as_secs_f64();
                let eps = analytic::free_strain(nu, alpha, dt, plane);
                let [sub_w, sub_h] = st.size;
                let ex = (st.disp[1][0] - st.disp[0][0]) / sub_w;
                let ey = (st.disp[3][1] - st.disp[2][1]) / sub_h;
                let dstr = if plane == PlaneMode::Strain {
                    "(1+nu) a dT"
                } else {
                    "a dT"
                };
                rows.push(Row::new(
                    name,
                    &format!(
                        "{pn}: |width change / width / ({dstr}) - 1| ({free_x} - {fixed_x}, t = {:.3e} s)",
                        st.time
                    ),
                    (ex / eps - 1.0).abs(),
                    tol,
                    Check::AtMost,
                    w,
                ));
                rows.push(Row::new(
                    name,
                    &format!(
                        "{pn}: |height change / height / ({dstr}) - 1| ({free_y} - {fixed_y})"
                    ),
                    (ey / eps - 1.0).abs(),
                    tol,
                    Check::AtMost,
                    w,
                ));
                rows.push(Row::new(
                    name,
                    &format!("{pn}: |mean triangle strain (exx + eyy) / 2 / ({dstr}) - 1|"),
                    (0.5 * (st.mean[3] + st.mean[4]) / eps - 1.0).abs(),
                    tol,
                    Check::AtMost,
                    w,
                ));
                let s_scale = e * alpha * dt.abs();
                let stress_tol = p
                    .get("stress_tolerance")
                    .and_then(|v| v.as_float())
                    .unwrap_or(tol);
                rows.push(Row::new(
                    name,
                    &format!("{pn}: largest |sxx|, |syy|, |sxy| of any triangle / (E a dT)"),
                    st.max_dev[0].max(st.max_dev[1]).max(st.max_dev[2]) / s_scale,
                    stress_tol,
                    Check::AtMost,
                    w,
                ));
                let eq = Equilibrium::LoadScale {
                    s_ref: analytic::restrained_stress(e, nu, alpha, dt, plane),
                    tolerance: me.residual_tolerance,
                };
                rows.extend(common_rows(name, pn, &st, &sum, dt, eq, w));
            }
            other => {
                return Err(format!(
                    "{}: verify.params.restraint = '{other}': expected restrained or free",
                    scene.file.display()
                ))
            }
        }
    }
    Ok(rows)
}

/// How a heated-block run's equilibrium is checked.
enum Equilibrium {
    /// The core's relaxation criterion (every relaxation reached `residual_tolerance`).
    Core,
    /// Our own: the largest unbalanced free-node force over the thermal load scale
    /// `|s_restrained| h` below the tolerance. For a stress-free equilibrium (free expansion)
    /// the core's relative residual (unbalanced over internal force) is round-off over
    /// round-off and never converges, so the relaxation runs to `max_relaxation_steps`.
    LoadScale { s_ref: f64, tolerance: f64 },
}

/// Rows every heated-block run reports: the temperature stayed uniform, and equilibrium.
fn common_rows(
    name: &str,
    pn: &str,
    st: &EndState,
    sum: &crate::coupled::CoupledSummary,
    dt: f64,
    eq: Equilibrium,
    w: f64,
) -> Vec<Row> {
    let mut rows = vec![Row::new(
        name,
        &format!("{pn}: temperature stays uniform, largest |T - T0 - dT| / dT"),
        st.max_dt_dev / dt.abs(),
        1e-9,
        Check::AtMost,
        w,
    )];
    rows.push(match eq {
        Equilibrium::Core => Row::new(
            name,
            &format!(
                "{pn}: relaxations that missed the residual tolerance ({} mechanical steps)",
                sum.mechanical_steps
            ),
            sum.unconverged_relaxations as f64,
            0.0,
            Check::AtMost,
            w,
        ),
        Equilibrium::LoadScale { s_ref, tolerance } => Row::new(
            name,
            &format!(
                "{pn}: largest unbalanced free-node force / (|s_restrained| h) ({} mechanical steps)",
                sum.mechanical_steps
            ),
            st.unbalanced / (s_ref.abs() * st.h_mean),
            tolerance,
            Check::AtMost,
            w,
        ),
    });
    rows
}

// ---------------------------------------------------------------------------------------------
// bar modulus

fn bar_modulus(comm: &Comm, scene: &Scene, spec: &VerifySpec) -> Result<Vec<Row>, String> {
    let p = params(spec);
    let (e, nu, _) = elastic_props(scene)?;
    let me = scene.mechanics.as_ref().ok_or("no mechanics")?;
    let fixed_x = param_str(scene, &p, "fixed_x", "left")?;
    let loaded = param_str(scene, &p, "loaded", "right")?;
    let fixed_y = param_str(scene, &p, "fixed_y", "bottom")?;
    let side = param_str(scene, &p, "side", "top")?;
    let traction = me
        .conditions
        .iter()
        .find_map(|(n, c)| match (n == &loaded, c) {
            (true, MechanicalCondition::Traction { tx, ty }) if *ty == 0.0 => Some(*tx),
            _ => None,
        })
        .ok_or_else(|| {
            format!(
                "{}: bar_modulus needs a traction (tx, ty = 0) on boundary '{loaded}'",
                scene.file.display()
            )
        })?;
    let factors = param_f64_list(scene, &p, "penalty_factors")?.unwrap_or(vec![100.0]);
    let tols = param_f64_list(scene, &p, "tolerances")?.unwrap_or(vec![spec.tolerance]);
    if tols.len() != factors.len() {
        return Err(format!(
            "{}: verify.params.tolerances needs one value per penalty factor",
            scene.file.display()
        ));
    }
    let e_ref = analytic::uniaxial_modulus(e, nu, me.plane);
    let nu_ref = analytic::uniaxial_poisson(nu, me.plane);
    let pn = plane_name(me.plane);
    let name = scene.name.as_str();
    let mut rows = Vec::new();
    for (&f, &tol) in factors.iter().zip(&tols) {
        let mut s = scene.clone();
        s.materials[0].normal_penalty = Some(f * e);
        s.materials[0].tangential_penalty = Some(f * e);
        let start = Instant::now();
        let (st, sum) = run_and_measure(comm, &s, 0.0, 0.0, &[&fixed_x, &loaded, &fixed_y, &side])?;
        let w = start.elapsed().as_secs_f64();
        let [len, hgt] = st.size;
        let exx = (st.disp[1][0] - st.disp[0][0]) / len;
        let eyy = (st.disp[3][1] - st.disp[2][1]) / hgt;
        let e_app = traction / exx;
        rows.push(Row::new(
            name,
            &format!(
                "{pn}, p = {f} E: |E_app / E - 1| (E_app / E = {:.4}, {} steps)",
                e_app / e_ref,
                sum.mechanical_steps
            ),
            (e_app / e_ref - 1.0).abs(),
            tol,
            Check::AtMost,
            w,
        ));
        let nu_app = -eyy / exx;
        rows.push(Row::new(
            name,
            &format!("{pn}, p = {f} E: |nu_app / nu - 1| (nu_app = {nu_app:.4})"),
            (nu_app / nu_ref - 1.0).abs(),
            tol,
            Check::AtMost,
            w,
        ));
        rows.push(Row::new(
            name,
            &format!("{pn}, p = {f} E: relaxations that missed the residual tolerance"),
            sum.unconverged_relaxations as f64,
            0.0,
            Check::AtMost,
            w,
        ));
    }
    Ok(rows)
}

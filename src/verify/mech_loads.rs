//! Load verification cases: body forces and surface loads reach equilibrium with the right
//! stress.
//!
//! - `gravity_column`: a column on rollers (bottom fixed in y, left fixed in x) under gravity
//!   `g` (y): `sigma_yy = -rho |g| (H - y)`, `sigma_xx = 0` (plane stress, free right side),
//!   compared in three horizontal bands as a fraction of `rho |g| H`.
//! - `pressure_block`: a block on rollers with a pressure `p` on its right edge: the mean
//!   `sigma_xx` against `-p`, `sigma_yy` against 0.
//!
//! Both relax to equilibrium through the quasi-static loop (a uniform, trivial heat problem
//! switches it on: no thermal load).

use super::mech_common::{run_mech, unconverged_row};
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{Scene, VerifySpec};
use crate::comm::Comm;
use crate::mechanics::problem::MechanicalCondition;
use crate::solver::Overrides;
use std::time::Instant;

/// Runs the case of `spec.kind`.
pub fn run(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let me = scene
        .mechanics
        .as_ref()
        .ok_or("a load case needs mechanics")?;
    let mat = &scene.materials[0];
    let height = match &scene.mesh {
        crate::case::MeshSource::Generated {
            shape: crate::mesh::generate::Shape::Rectangle { height, .. },
            ..
        } => *height,
        _ => {
            return Err(format!(
                "{}: a load case needs a rectangle",
                scene.file.display()
            ))
        }
    };
    // centroid y and stresses of every owned triangle at the last output
    let mut cells: Vec<[f64; 4]> = Vec::new();
    let (_, summary) = run_mech(comm, scene, &Overrides::default(), &mut |_, sub, _, m| {
        m.update_fields();
        cells = (0..sub.n_triangles())
            .map(|t| {
                let p = &sub.node_xy[3 * t..3 * t + 3];
                let a = sub.triangle_area(t);
                [
                    (p[0][1] + p[1][1] + p[2][1]) / 3.0,
                    a,
                    m.stress[0][t],
                    m.stress[1][t],
                ]
            })
            .collect();
        Ok(())
    })?;
    let wall = start.elapsed().as_secs_f64();
    let case = &scene.name;
    let mut rows = Vec::new();
    // area-weighted mean of (sxx, syy) over cells in [y0, y1], global
    let band = |y0: f64, y1: f64| -> (f64, f64, f64) {
        let mut s = [0.0; 4];
        for c in cells.iter().filter(|c| c[0] >= y0 && c[0] <= y1) {
            s[0] += c[1];
            s[1] += c[1] * c[2];
            s[2] += c[1] * c[3];
            s[3] += c[1] * c[0];
        }
        comm.sum_slice(&mut s);
        (s[1] / s[0], s[2] / s[0], s[3] / s[0])
    };
    match spec.kind.as_str() {
        "gravity_column" => {
            let g = me.gravity[1].abs();
            let scale = mat.density * g * height;
            for (name, y0, y1) in [
                ("lower quarter", 0.15 * height, 0.35 * height),
                ("mid-height", 0.4 * height, 0.6 * height),
                ("upper quarter", 0.65 * height, 0.85 * height),
            ] {
                let (sxx, syy, yc) = band(y0, y1);
                let exact = -mat.density * g * (height - yc);
                rows.push(Row::new(
                    case,
                    &format!("{name}: |syy - (-rho g (H - y))| / (rho g H)"),
                    (syy - exact).abs() / scale,
                    spec.tolerance,
                    Check::AtMost,
                    wall,
                ));
                rows.push(Row::new(
                    case,
                    &format!("{name}: |sxx| / (rho g H)"),
                    sxx.abs() / scale,
                    spec.tolerance,
                    Check::AtMost,
                    wall,
                ));
            }
        }
        "pressure_block" => {
            let p = me
                .conditions
                .iter()
                .find_map(|(_, c)| match c {
                    MechanicalCondition::Pressure(p) => Some(*p),
                    _ => None,
                })
                .ok_or_else(|| {
                    format!(
                        "{}: pressure_block needs a pressure boundary",
                        scene.file.display()
                    )
                })?;
            let (sxx, syy, _) = band(f64::NEG_INFINITY, f64::INFINITY);
            rows.push(Row::new(
                case,
                "|mean sxx / (-p) - 1|",
                (sxx / -p - 1.0).abs(),
                spec.tolerance,
                Check::AtMost,
                wall,
            ));
            rows.push(Row::new(
                case,
                "|mean syy| / p",
                syy.abs() / p,
                spec.tolerance,
                Check::AtMost,
                wall,
            ));
        }
        other => {
            return Err(format!(
                "{}: verify.kind = '{other}' is not a load case",
                scene.file.display()
            ))
        }
    }
    rows.push(unconverged_row(case, &summary, wall));
    Ok(rows)
}

//! Shared pieces of the mechanics verification cases: run a coupled scene and observe the
//! state at every output time, gather the crack events, find boundaries by name.

use super::report::{Check, Row};
use crate::case::{Scene, VerifySpec};
use crate::comm::Comm;
use crate::coupled::{run_coupled, RunError};
use crate::mechanics::joint::BreakEvent;
use crate::mechanics::problem::MechanicalProblem;
use crate::model::distribute;
use crate::solver::Overrides;
use crate::subdomain::Subdomain;
use crate::thermal::problem::ThermalProblem;

/// Called at every output time with (time, subdomain, heat state, mechanical state).
pub type MechObserver<'a> = dyn FnMut(f64, &Subdomain, Option<&ThermalProblem>, &mut MechanicalProblem) -> Result<(), String>
    + 'a;

/// Runs a coupled scene on this rank's subdomain, calling `at` at every output time.
/// Returns the subdomain and the run summary, or why the run stopped.
pub fn run_mech(
    comm: &Comm,
    scene: &Scene,
    overrides: &Overrides,
    at: &mut MechObserver,
) -> Result<(Subdomain, crate::coupled::CoupledSummary), RunError> {
    let (sub, _) = distribute(comm, scene, None)?;
    let s = run_coupled(
        comm,
        scene,
        &sub,
        overrides,
        false,
        &mut |t, th, m| at(t, &sub, th, m),
        &mut Default::default(),
    )?;
    Ok((sub, s))
}

/// Index of a boundary of the subdomain by name.
pub fn boundary(sub: &Subdomain, name: &str) -> Result<usize, String> {
    sub.boundary_names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| format!("the mesh has no boundary '{name}'"))
}

/// All ranks' crack events so far, sorted by (time, joint), on every rank.
pub fn all_events(comm: &Comm, mech: &MechanicalProblem) -> Vec<BreakEvent> {
    crate::coupled::gather_events(comm, mech)
}

/// A `[verify.params]` value.
pub fn param<'a>(spec: &'a VerifySpec, key: &str) -> Option<&'a toml::Value> {
    spec.params.as_ref().and_then(|p| p.get(key))
}

/// A numeric `[verify.params]` value, or `default` when absent.
pub fn param_f64(scene: &Scene, spec: &VerifySpec, key: &str, default: f64) -> Result<f64, String> {
    match param(spec, key) {
        None => Ok(default),
        Some(v) => v
            .as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .ok_or_else(|| {
                format!(
                    "{}: verify.params.{key} must be a number, got {v}",
                    scene.file.display()
                )
            }),
    }
}

/// A string `[verify.params]` value, or `default` when absent.
pub fn param_str(
    scene: &Scene,
    spec: &VerifySpec,
    key: &str,
    default: &str,
) -> Result<String, String> {
    match param(spec, key) {
        None => Ok(default.to_string()),
        Some(v) => v.as_str().map(str::to_string).ok_or_else(|| {
            format!(
                "{}: verify.params.{key} must be a string, got {v}",
                scene.file.display()
            )
        }),
    }
}

/// The row that fails a case whose relaxations did not all reach the tolerance.
pub fn unconverged_row(case: &str, summary: &crate::coupled::CoupledSummary, wall: f64) -> Row {
    Row::new(
        case,
        &format!(
            "relaxations not converged ({} mechanical steps)",
            summary.mechanical_steps
        ),
        summary.unconverged_relaxations as f64,
        0.0,
        Check::AtMost,
        wall,
    )
}

//! Shared pieces of the mechanics verification cases: run a coupled scene and observe the
//! state at every output time, gather the crack events, find boundaries by name.

use crate::case::Scene;
use crate::comm::Comm;
use crate::coupled::run_coupled;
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
/// Returns the subdomain and the run summary (failures become errors).
pub fn run_mech(
    comm: &Comm,
    scene: &Scene,
    overrides: &Overrides,
    at: &mut MechObserver,
) -> Result<(Subdomain, crate::coupled::CoupledSummary), String> {
    let (sub, info) = distribute(comm, scene, None)?;
    let s = run_coupled(
        comm,
        scene,
        &sub,
        info.as_ref(),
        overrides,
        false,
        &mut |t, th, m| at(t, &sub, th, m),
    )
    .map_err(|f| f.msg)?;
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

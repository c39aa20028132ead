//! Shared pieces of the mechanics verification cases: run a coupled scene and observe the
//! state at every output time, gather the crack events, find boundaries by name.

use crate::case::Scene;
use crate::comm::Comm;
use crate::coupled::run_coupled;
use crate::mechanics::joint::{BreakEvent, BreakMode};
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
    let (sub, _) = distribute(comm, scene, None)?;
    let s = run_coupled(comm, scene, &sub, overrides, false, &mut |t, th, m| {
        at(t, &sub, th, m)
    })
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
    let local: Vec<f64> = mech
        .events
        .iter()
        .flat_map(|e| {
            [
                e.joint as f64,
                e.time,
                e.x,
                e.y,
                match e.mode {
                    BreakMode::Tensile => 0.0,
                    BreakMode::Shear => 1.0,
                    BreakMode::Mixed => 2.0,
                },
                e.d_mode1,
                e.d_mode2,
            ]
        })
        .collect();
    let all = comm.all_gather(&local);
    let mut v: Vec<BreakEvent> = all
        .chunks_exact(7)
        .map(|c| BreakEvent {
            joint: c[0] as usize,
            time: c[1],
            x: c[2],
            y: c[3],
            mode: match c[4] as u8 {
                0 => BreakMode::Tensile,
                1 => BreakMode::Shear,
                _ => BreakMode::Mixed,
            },
            d_mode1: c[5],
            d_mode2: c[6],
        })
        .collect();
    v.sort_by(|a, b| a.time.total_cmp(&b.time).then(a.joint.cmp(&b.joint)));
    v
}

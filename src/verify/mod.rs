//! Verification: runs the case files of `cases/verify/` (each with a `[verify]` table naming the
//! analytic solution and tolerances), compares the fields with the analytic solutions and
//! reports rows of (case, check, measured value, tolerance, pass). Works on any rank count:
//! errors are reduced across ranks.

pub mod analytic;
pub mod field;
pub mod mech_common;
pub mod mech_contact;
pub mod mech_cylinder;
pub mod mech_fracture;
pub mod penalty_map;
pub mod probes;
pub mod report;
pub mod snap_back;
pub mod solutions;
pub mod thermal_stability;

pub use report::{Check, Row};

use crate::case::{self, Scene};
use crate::comm::Comm;
use std::path::{Path, PathBuf};

/// Options of a verification run.
#[derive(Clone, Debug, Default)]
pub struct VerifyOptions {
    /// Directory of PNG plots (None: no plots).
    pub plots: Option<PathBuf>,
    /// Run only cases whose name contains this.
    pub only: Option<String>,
}

/// The verification case files of a directory, sorted by name.
pub fn case_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let rd = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: cannot read the verification cases: {e}", dir.display()))?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// Runs every case of `dir` and returns the rows (on every rank).
pub fn run_all(comm: &Comm, dir: &Path, opts: &VerifyOptions) -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    for f in case_files(dir)? {
        let scene = case::load(&f).map_err(|e| e.to_string())?;
        if let Some(o) = &opts.only {
            if !scene.name.contains(o.as_str()) {
                continue;
            }
        }
        rows.extend(run_case(comm, &scene, opts)?);
    }
    Ok(rows)
}

/// Runs one verification case.
pub fn run_case(comm: &Comm, scene: &Scene, opts: &VerifyOptions) -> Result<Vec<Row>, String> {
    let spec = scene.verify.as_ref().ok_or_else(|| {
        format!(
            "{}: no [verify] table: not a verification case",
            scene.file.display()
        )
    })?;
    let mut rows = match spec.kind.as_str() {
        "field" => field::run(comm, scene, spec, opts),
        "heat_stability" => thermal_stability::heat_stability(comm, scene, spec, opts),
        "thermal_cracking_cylinder" => mech_cylinder::run(comm, scene, spec, opts),
        "joint_separation" | "brazilian_disk" | "stability" => {
            mech_fracture::run(comm, scene, spec, opts)
        }
        "contact_collision" | "contact_incline" | "contact_stack" | "contact_brazilian"
        | "contact_heat" => {
            mech_contact::run(comm, scene, spec, opts)
        }
        "penalty_map" => penalty_map::run(comm, scene, spec, opts),
        "snap_back" => snap_back::run(comm, scene, spec, opts),
        other => Err(format!(
            "{}: verify.kind = '{other}' is unknown (field, heat_stability, thermal_cracking_cylinder, joint_separation, \
             brazilian_disk, stability, contact_collision, contact_incline, contact_stack, contact_brazilian, contact_heat, penalty_map, snap_back)",
            scene.file.display()
        )),
    }?;
    field::mark_accepted(comm, scene, spec, &mut rows);
    Ok(rows)
}

//! Validation of the mechanics part of a case: the `[mechanics]` table, its boundary
//! conditions, and the mechanical and strength properties of materials (checked before any
//! step runs).

use super::scene::{CaseError, ThermalSetup, Validator};
use super::schema::{MaterialTable, MechanicsBoundaryTable, MechanicsTable};
use crate::mechanics::material::PlaneMode;
use crate::mechanics::problem::MechanicalCondition;

/// How mechanics and heat advance together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coupling {
    /// Heat with its own step; the mechanics relaxed to equilibrium after each heat step.
    QuasiStatic,
    /// One shared step (waves resolved: thermal shock, impact, dynamic loading).
    Dynamic,
}

/// Which linear solver Newton's steps use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinearSolver {
    /// Direct below `crate::mechanics::newton::DIRECT_LIMIT` global unknowns, Krylov above.
    Auto,
    /// Sparse LU (MUMPS) for every step.
    Direct,
    /// GMRES + GAMG, the rest of an equilibrium direct after a Krylov failure.
    Krylov,
}

/// How a quasi-static step finds equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Equilibrium {
    /// Newton (PETSc: MUMPS or GMRES + GAMG, `linear_solver`), damage frozen per pass.
    Newton,
    /// Damped explicit steps (dynamic relaxation).
    Relaxation,
}

pub use crate::mechanics::newton::TangentReuse;

/// Whether the damage passes are Anderson-accelerated unless a case says
/// (`mechanics.damage_acceleration`).
pub const DEFAULT_DAMAGE_ACCELERATION: bool = false;

/// The validated mechanics set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct MechanicsSetup {
    pub plane: PlaneMode,
    pub coupling: Coupling,
    pub reference_temperature: f64,
    /// Damping as a fraction of the paper's critical `mu_c = 2 h sqrt(rho E)`; `None`: for
    /// quasi-static relaxation the value critical for the slowest (domain-size) mode, for
    /// dynamic runs none.
    pub damping: Option<f64>,
    pub time_step: Option<f64>,
    pub safety: f64,
    pub residual_tolerance: f64,
    pub max_relaxation_steps: usize,
    pub equilibrium: Equilibrium,
    pub linear_solver: LinearSolver,
    pub max_newton_iterations: usize,
    pub damage_tolerance: f64,
    pub max_damage_passes: usize,
    /// Newton: when iterations may solve with an earlier iterate's tangent (`reuse_tangent`).
    pub reuse_tangent: TangentReuse,
    /// Newton: Anderson acceleration of the damage passes (`damage_acceleration`).
    pub damage_acceleration: bool,
    pub gravity: [f64; 2],
    pub initial_stress: [f64; 3],
    pub check_time_step: bool,
    /// Conditions by boundary name, in case-file order.
    pub conditions: Vec<(String, MechanicalCondition)>,
}

/// Checks a material's mechanical keys (and strengths when joints may break).
pub(super) fn check_material(
    v: &Validator<'_>,
    m: &MaterialTable,
    fracture: bool,
) -> Result<(), CaseError> {
    let req = |key: &str, x: Option<f64>| -> Result<f64, CaseError> {
        x.ok_or_else(|| {
            v.err(
                key,
                &format!(
                    "missing: required when mechanics runs (material of region '{}')",
                    m.region
                ),
            )
        })
    };
    let e = req("young_modulus", m.young_modulus)?;
    v.positive("young_modulus", e)?;
    let nu = req("poisson_ratio", m.poisson_ratio)?;
    if !(nu > -1.0 && nu < 0.5) {
        return Err(v.err("poisson_ratio", &format!("must lie in (-1, 0.5), got {nu}")));
    }
    v.positive("density", m.density)?;
    if let Some(a) = m.thermal_expansion {
        if !a.is_finite() {
            return Err(v.err("thermal_expansion", "must be finite"));
        }
    }
    for (k, x) in [
        ("normal_penalty", m.normal_penalty),
        ("tangential_penalty", m.tangential_penalty),
    ] {
        v.positive_opt(k, x)?;
    }
    if fracture {
        for (k, x) in [
            ("tensile_strength", m.tensile_strength),
            ("cohesion", m.cohesion),
            ("fracture_energy_mode1", m.fracture_energy_mode1),
            ("fracture_energy_mode2", m.fracture_energy_mode2),
        ] {
            let x = x.ok_or_else(|| {
                v.err(
                    k,
                    &format!(
                        "missing: joints may break (physics.fracture), so the material of region '{}' needs it",
                        m.region
                    ),
                )
            })?;
            v.positive(k, x)?;
        }
        let phi = req("friction_angle", m.friction_angle)?;
        if !(0.0..90.0).contains(&phi) {
            return Err(v.err(
                "friction_angle",
                &format!("must lie in [0, 90) degrees, got {phi}"),
            ));
        }
    }
    Ok(())
}

/// Validates the `[mechanics]` table.
pub(super) fn setup(
    v: &Validator<'_>,
    m: &MechanicsTable,
    thermal: Option<&ThermalSetup>,
) -> Result<MechanicsSetup, CaseError> {
    let plane = match m.plane.as_str() {
        "stress" => PlaneMode::Stress,
        "strain" => PlaneMode::Strain,
        other => {
            return Err(v.err(
                "plane",
                &format!("unknown plane mode '{other}': expected stress or strain"),
            ))
        }
    };
    let coupling = v.keyword(
        "coupling",
        m.coupling.as_deref(),
        match thermal {
            Some(_) => Coupling::QuasiStatic,
            None => Coupling::Dynamic,
        },
        &[
            ("quasi_static", Coupling::QuasiStatic),
            ("dynamic", Coupling::Dynamic),
        ],
    )?;
    if coupling == Coupling::QuasiStatic && thermal.is_none() {
        return Err(v.err(
            "coupling",
            "quasi_static coupling relaxes the mechanics after each heat step: it needs thermal \
             physics (a purely mechanical scene is dynamic, with damping for slow loading)",
        ));
    }
    if coupling == Coupling::Dynamic && thermal.is_some_and(|t| t.adaptive.is_some()) {
        return Err(v.err(
            "coupling",
            "dynamic coupling shares the mechanical step with the heat: [thermal.adaptive] \
             needs quasi_static coupling (or remove it)",
        ));
    }
    let damping = m.damping;
    if let Some(d) = damping {
        v.non_negative("damping", d)?;
    }
    v.positive_opt("time_step", m.time_step)?;
    if !(m.safety > 0.0 && m.safety <= 1.0) {
        return Err(v.err("safety", "must be in (0, 1]"));
    }
    v.fraction("residual_tolerance", m.residual_tolerance)?;
    v.at_least_one("max_relaxation_steps", m.max_relaxation_steps as u64)?;
    let equilibrium = v.keyword(
        "equilibrium",
        m.equilibrium.as_deref(),
        Equilibrium::Newton,
        &[
            ("newton", Equilibrium::Newton),
            ("relaxation", Equilibrium::Relaxation),
        ],
    )?;
    let linear_solver = v.keyword(
        "linear_solver",
        m.linear_solver.as_deref(),
        LinearSolver::Auto,
        &[
            ("auto", LinearSolver::Auto),
            ("direct", LinearSolver::Direct),
            ("krylov", LinearSolver::Krylov),
        ],
    )?;
    v.at_least_one("max_newton_iterations", m.max_newton_iterations as u64)?;
    v.at_least_one("max_damage_passes", m.max_damage_passes as u64)?;
    if !(m.damage_tolerance > 0.0 && m.damage_tolerance < 1.0) {
        return Err(v.err("damage_tolerance", "must be in (0, 1)"));
    }
    let reuse_tangent = v.keyword(
        "reuse_tangent",
        m.reuse_tangent.as_deref(),
        TangentReuse::Intact,
        &[
            ("intact", TangentReuse::Intact),
            ("always", TangentReuse::Always),
            ("never", TangentReuse::Never),
        ],
    )?;
    let damage_acceleration = v.keyword(
        "damage_acceleration",
        m.damage_acceleration.as_deref(),
        DEFAULT_DAMAGE_ACCELERATION,
        &[("anderson", true), ("none", false)],
    )?;
    if let Some(t) = m.reference_temperature {
        v.temperature("reference_temperature", t)?;
    }
    let reference_temperature = m
        .reference_temperature
        .or(thermal.map(|t| t.initial_temperature))
        .unwrap_or(0.0);
    let mut conditions = Vec::new();
    for (i, b) in m.boundaries.iter().enumerate() {
        let v = &v.within("mechanics.boundary", i);
        v.text_name("name", &b.name)?;
        if conditions
            .iter()
            .any(|(n, _): &(String, MechanicalCondition)| *n == b.name)
        {
            return Err(v.err_at_value(
                "name",
                &b.name,
                "this boundary has two mechanical conditions",
            ));
        }
        if let Some(c) = condition(v, b)? {
            conditions.push((b.name.clone(), c));
        }
    }
    Ok(MechanicsSetup {
        plane,
        coupling,
        reference_temperature,
        damping,
        time_step: m.time_step,
        safety: m.safety,
        residual_tolerance: m.residual_tolerance,
        max_relaxation_steps: m.max_relaxation_steps,
        equilibrium,
        linear_solver,
        max_newton_iterations: m.max_newton_iterations,
        damage_tolerance: m.damage_tolerance,
        max_damage_passes: m.max_damage_passes,
        reuse_tangent,
        damage_acceleration,
        gravity: m.gravity.unwrap_or([0.0, 0.0]),
        initial_stress: m.initial_stress.unwrap_or([0.0; 3]),
        check_time_step: m.check_time_step,
        conditions,
    })
}

fn condition(
    v: &Validator<'_>,
    b: &MechanicsBoundaryTable,
) -> Result<Option<MechanicalCondition>, CaseError> {
    let need = |key: &str, x: Option<f64>, what: &str| {
        x.ok_or_else(|| {
            v.err_at_value(
                "name",
                &b.name,
                &format!("boundary '{}': `{key}` is required for {what}", b.name),
            )
        })
    };
    Ok(match b.kind.as_str() {
        "free" => None,
        "fixed" => {
            let (x, y) = match b.components.as_deref().unwrap_or("both") {
                "x" => (true, false),
                "y" => (false, true),
                "both" => (true, true),
                other => {
                    return Err(v.err(
                        "components",
                        &format!("unknown components '{other}': expected x, y or both"),
                    ))
                }
            };
            Some(MechanicalCondition::Velocity {
                vx: x.then_some(0.0),
                vy: y.then_some(0.0),
            })
        }
        "velocity" => {
            if b.vx.is_none() && b.vy.is_none() {
                return Err(v.err_at_value(
                    "name",
                    &b.name,
                    &format!("boundary '{}': a velocity condition needs vx and/or vy", b.name),
                ));
            }
            Some(MechanicalCondition::Velocity { vx: b.vx, vy: b.vy })
        }
        "traction" => Some(MechanicalCondition::Traction {
            tx: b.tx.unwrap_or(0.0),
            ty: b.ty.unwrap_or(0.0),
        }),
        "pressure" => Some(MechanicalCondition::Pressure(need("value", b.value, "a pressure")?)),
        other => {
            return Err(v.err_at_value(
                "type",
                other,
                &format!(
                    "unknown mechanical boundary type '{other}': expected fixed, velocity, traction, pressure or free"
                ),
            ))
        }
    })
}
